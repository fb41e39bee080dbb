//! Friction `tau_F(v) = (F_c + F_s exp(-(v/v_s)^2)) sgn(v) + F_v v` (Coulomb, Stribeck,
//! viscous), set-valued at rest (stiction: `|tau_F(0)| <= F_c + F_s`).
//!
//! The simulator does not put friction into its RK4 stages. A Coulomb law on a light link
//! is far stiffer than any step the joint springs allow (0.5 N m on the LWR's 9e-5 kg m^2
//! wrist, smoothed over 1e-3 rad/s, is a 1e-7 s time constant), and explicit stages then
//! make the link chatter. Instead each step ends with a backward-Euler friction impulse
//! ([`implicit_impulse`]), which holds a link that should stick exactly at rest.

use collisense_model::Friction;

/// A friction law for one joint side.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrictionModel {
    /// Coulomb level [N m].
    pub coulomb: f64,
    /// Viscous coefficient [N m s/rad].
    pub viscous: f64,
    /// Stribeck excess [N m].
    pub stribeck_torque: f64,
    /// Stribeck velocity [rad/s].
    pub stribeck_velocity: f64,
}

impl From<Friction> for FrictionModel {
    fn from(f: Friction) -> Self {
        FrictionModel {
            coulomb: f.coulomb,
            viscous: f.viscous,
            stribeck_torque: f.stribeck_torque,
            stribeck_velocity: f.stribeck_velocity,
        }
    }
}

impl FrictionModel {
    /// Pure Coulomb friction of level `c` (the survey's link-side 0.5 N m, VII-B 6).
    pub fn coulomb(c: f64) -> Self {
        FrictionModel {
            coulomb: c,
            ..Default::default()
        }
    }

    /// True if it is identically zero.
    pub fn is_zero(&self) -> bool {
        self.coulomb == 0.0 && self.viscous == 0.0 && self.stribeck_torque == 0.0
    }

    /// The level of the sliding friction at speed `|v|`: `F_c + F_s exp(-(v/v_s)^2)` (at
    /// `v = 0`, the largest torque stiction holds).
    pub fn level(&self, v: f64) -> f64 {
        let stribeck = if self.stribeck_torque > 0.0 && self.stribeck_velocity > 0.0 {
            self.stribeck_torque * (-(v / self.stribeck_velocity).powi(2)).exp()
        } else {
            0.0
        };
        self.coulomb + stribeck
    }

    /// The largest torque stiction holds, `F_c + F_s`: [`FrictionModel::level`] at rest,
    /// without its exponential.
    pub fn hold(&self) -> f64 {
        if self.stribeck_torque > 0.0 && self.stribeck_velocity > 0.0 {
            self.coulomb + self.stribeck_torque
        } else {
            self.coulomb
        }
    }
}

/// The backward-Euler friction impulse of the law `f` on one velocity: with `v_free` the
/// velocity the rest of the dynamics would give and `w` its inverse inertia, returns
/// `lambda = h tau_F(v)` for `v = v_free - w lambda`. Set-valued at rest: `v = 0` whenever
/// stiction can stop it, `|v_free| <= w h (F_c + F_s)`, whatever the step; otherwise it
/// slides against `F_c + F_s exp(-(v_free/v_s)^2)` (the Stribeck excess taken at `v_free`)
/// and `F_v v`.
pub fn implicit_impulse(v_free: f64, w: f64, h: f64, f: &FrictionModel) -> f64 {
    if !(w > 0.0) || v_free.abs() <= w * h * f.hold() {
        return if w > 0.0 { v_free / w } else { 0.0 };
    }
    let slide = w * h * f.level(v_free);
    let v = (v_free - slide * v_free.signum()) / (1.0 + w * h * f.viscous);
    (v_free - v) / w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impulse_sticks_below_the_level_and_slides_above() {
        // 1 kg m^2, h = 1 ms, 0.5 N m: up to 5e-4 rad/s is stopped exactly.
        let c = FrictionModel::coulomb(0.5);
        let l = implicit_impulse(4e-4, 1.0, 1e-3, &c);
        assert!((4e-4 - l).abs() < 1e-18);
        let l = implicit_impulse(-1e-2, 1.0, 1e-3, &c);
        assert!((l + 5e-4).abs() < 1e-15);
        // Viscous part implicit: v = (v_free - w h c) / (1 + w h F_v).
        let cv = FrictionModel { viscous: 10.0, ..c };
        let l = implicit_impulse(1.0, 2.0, 1e-3, &cv);
        let v = 1.0 - 2.0 * l;
        assert!((v - (1.0 - 1e-3) / 1.02).abs() < 1e-15);
        // Dissipative: the impulse never reverses the velocity.
        for &vf in &[1e-6, -3e-3, 0.2, -7.0] {
            let l = implicit_impulse(vf, 11_000.0, 3e-4, &c);
            let v = vf - 11_000.0 * l;
            assert!(v * vf >= 0.0 && v.abs() <= vf.abs());
        }
    }

    /// Stiction holds up to `F_c + F_s` at any step: with the Stribeck excess taken at
    /// `v_free` instead, a 4 N m torque on 3 + 1.5 N m of friction broke away once `w h tau`
    /// passed `v_s` (here 0.4 rad/s against 0.05), although the motor should stay at rest.
    #[test]
    fn stiction_holds_up_to_the_breakaway_torque_at_any_step() {
        let f = FrictionModel {
            coulomb: 3.0,
            viscous: 0.0,
            stribeck_torque: 1.5,
            stribeck_velocity: 0.05,
        };
        assert_eq!(f.hold(), f.level(0.0));
        let (w, h) = (100.0, 1e-3);
        for tau in [4.0, 4.5, -4.5] {
            let v_free = w * h * tau;
            let v = v_free - w * implicit_impulse(v_free, w, h, &f);
            // Stopped: v_free - w (v_free / w), zero to rounding.
            assert!(v.abs() < 1e-16, "{tau} N m: {v}");
        }
        // Beyond it, sliding against the Stribeck curve at v_free (3 N m here).
        let v_free = w * h * 4.6;
        let v = v_free - w * implicit_impulse(v_free, w, h, &f);
        assert!((v - w * h * (4.6 - f.level(v_free))).abs() < 1e-15, "{v}");
    }
}
