//! `sin` and `cos` of joint angles together, branch-free for every realistic angle (the
//! platform routine branches on the argument's size; this costs the same for every joint).
//!
//! Cody-Waite reduction by pi/2 in three exact steps (valid for |x| < 2^20 pi/2), then the
//! fdlibm minimax kernels on [-pi/4, pi/4] (errors below one ulp), then the quadrant by
//! arithmetic selects. Larger or non-finite angles take the platform `sin_cos`.

// The kernel coefficients are written with every digit of their published decimal form, so
// that a reader can check them against the source; the compiler rounds them to the same f64.
#![allow(clippy::excessive_precision)]

/// Above this |x| the reduction is no longer exact: fall back to the platform routine.
const LIMIT: f64 = 1.0e6;

// pi/2 split so that n * PIO2_k is exact for |n| < 2^20 (fdlibm's pio2_1, pio2_2, pio2_3).
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
const PIO2_3T: f64 = 8.478_427_660_368_899_569_97e-32;

// fdlibm __kernel_sin / __kernel_cos coefficients.
const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// 1.5 * 2^52: adding and subtracting it rounds to the nearest integer (|v| < 2^51).
const ROUND: f64 = 6_755_399_441_055_744.0;

#[inline(always)]
fn kernel(x: f64) -> (f64, f64) {
    // n = round(x 2/pi); the low bits of t's mantissa hold n mod 4 (two's complement).
    let t = x * core::f64::consts::FRAC_2_PI + ROUND;
    let n = t - ROUND;
    let k = t.to_bits() & 3;
    // Each product is exact (33-bit constants, |n| < 2^20); the differences lose nothing
    // that matters for |r| > 1e-16.
    let r = ((x - n * PIO2_1) - n * PIO2_2) - (n * PIO2_3 + n * PIO2_3T);
    let z = r * r;
    let s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    let cr = z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + cr);
    // Quadrant k: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s): a swap when k is odd,
    // sign flips by bits, no branch.
    let swap = 0u64.wrapping_sub(k & 1);
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let sw = (sb & !swap) | (cb & swap);
    let cw = (cb & !swap) | (sb & swap);
    let sin_flip = (k & 2) << 62;
    let cos_flip = ((k + 1) & 2) << 62;
    (f64::from_bits(sw ^ sin_flip), f64::from_bits(cw ^ cos_flip))
}

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() < LIMIT {
        kernel(x)
    } else {
        nalgebra::ComplexField::sin_cos(x)
    }
}

/// `sin` and `cos` of every entry of `q` into `s` and `c`.
#[inline]
pub fn sin_cos_slice(q: &[f64], s: &mut [f64], c: &mut [f64]) {
    const LANES: usize = 8;
    if q.len() <= LANES {
        // A fixed block of lanes, so that the kernel runs on vector registers.
        // Lane by lane over the fixed block: a slice copy of a few entries would be a call
        // to memcpy.
        let x: [f64; LANES] = core::array::from_fn(|k| q.get(k).copied().unwrap_or(0.0));
        let (mut sb, mut cb) = ([0.0; LANES], [0.0; LANES]);
        for k in 0..LANES {
            (sb[k], cb[k]) = kernel(x[k]);
        }
        for k in 0..LANES {
            if let (Some(sk), Some(ck)) = (s.get_mut(k), c.get_mut(k)) {
                if k < q.len() {
                    *sk = sb[k];
                    *ck = cb[k];
                }
            }
        }
    } else {
        for ((x, s), c) in q.iter().zip(s.iter_mut()).zip(c.iter_mut()) {
            (*s, *c) = kernel(*x);
        }
    }
    for ((x, s), c) in q.iter().zip(s.iter_mut()).zip(c.iter_mut()) {
        if !(x.abs() < LIMIT) {
            (*s, *c) = nalgebra::ComplexField::sin_cos(*x);
        }
    }
}
