use nalgebra::ComplexField;

use crate::error::SampleError;
use crate::model::JointVector;

use super::friction_correction::FrictionVelocity;

/// Identifies the parameters of a [`super::FrictionCorrection`] from a collision-free run.
///
/// In free motion an observer's residual converges to the unmodelled joint torques; with
/// no correction those are the friction, `mu -> -tau_F` (the residual dynamics (47) with the
/// friction as the disturbance, as in (52)-(53), with `tau_ext = 0`; the sign is that of (5),
/// where the survey's (52) writes `+tau_F`). Per joint this fits, by least squares,
///
/// `-mu_i = F_c,i sgn(v_i) + F_v,i v_i`
///
/// over the samples where the link velocity `v` (low-passed at `velocity_filter_hz`, as the
/// correction sees it) is at least `min_speed`; slower samples are skipped, since the sign
/// is uncertain there and stiction may hold any torque. The sums are accumulated in place:
/// fixed cost per sample, no allocation, any run length.
#[derive(Clone, Debug)]
pub struct FrictionFit<const N: usize> {
    n: usize,
    min_speed: f64,
    velocity: FrictionVelocity<N>,
    // Per joint: sum 1, sum |v| (= sum sgn(v) v), sum v^2, sum -mu sgn(v), sum -mu v, sum mu^2.
    count: [usize; N],
    s_abs: [f64; N],
    s_vv: [f64; N],
    b_c: [f64; N],
    b_v: [f64; N],
    s_yy: [f64; N],
}

/// The fitted friction per joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionParameters<const N: usize> {
    /// Coulomb levels `F_c` [N m] (>= 0: the least squares under that bound).
    pub coulomb: JointVector<N>,
    /// Viscous coefficients `F_v` [N m s/rad] (>= 0, likewise).
    pub viscous: JointVector<N>,
    /// Samples used per joint.
    pub samples: [usize; N],
    /// Root mean square of the fit's residual per joint [N m] (what the model does not
    /// explain: sensor effects, model errors, stiction transients).
    pub rms: JointVector<N>,
}

impl<const N: usize> FrictionFit<N> {
    /// For `n` joints, skipping samples slower than `min_speed` [rad/s] (> 0), with the
    /// velocity low-passed at `velocity_filter_hz` (> 0).
    pub fn new(n: usize, min_speed: f64, velocity_filter_hz: f64) -> Result<Self, SampleError> {
        let velocity = FrictionVelocity::new(n, velocity_filter_hz)?;
        if !(min_speed.is_finite() && min_speed > 0.0) {
            return Err(SampleError::BadParameter {
                what: "friction fit minimum speed must be finite and > 0",
            });
        }
        Ok(FrictionFit {
            n,
            min_speed,
            velocity,
            count: [0; N],
            s_abs: [0.0; N],
            s_vv: [0.0; N],
            b_c: [0.0; N],
            b_v: [0.0; N],
            s_yy: [0.0; N],
        })
    }

    /// Starts another run (a new recording): forgets the velocity filter and the last time,
    /// keeps the sums, so that several collision-free runs make one fit.
    pub fn new_run(&mut self) {
        self.velocity.reset();
    }

    /// Adds one sample: time, link velocity `qd` and the residual `mu` of an observer run
    /// without friction correction. Non-finite values or a time that does not advance are
    /// refused and leave the fit untouched.
    pub fn push(
        &mut self,
        t: f64,
        qd: &JointVector<N>,
        mu: &JointVector<N>,
    ) -> Result<(), SampleError> {
        let n = self.n;
        for i in 0..n {
            if !qd[i].is_finite() {
                return Err(SampleError::NonFinite {
                    what: "qd",
                    joint: i,
                });
            }
            if !mu[i].is_finite() {
                return Err(SampleError::NonFinite {
                    what: "mu",
                    joint: i,
                });
            }
        }
        // The new sums are committed only when finite: a finite mu far beyond any physical
        // range (1e200, say) would overflow sum mu^2 and leave every later fit nan.
        let mut velocity = self.velocity.clone();
        let v = velocity.step(n, t, qd)?;
        let mut next = (self.s_abs, self.s_vv, self.b_c, self.b_v, self.s_yy);
        let mut used = [false; N];
        for i in 0..n {
            if v[i].abs() < self.min_speed {
                continue;
            }
            let (sgn, y) = (v[i].signum(), -mu[i]);
            used[i] = true;
            next.0[i] += v[i].abs();
            next.1[i] += v[i] * v[i];
            next.2[i] += y * sgn;
            next.3[i] += y * v[i];
            next.4[i] += y * y;
            let sums = [next.0[i], next.1[i], next.2[i], next.3[i], next.4[i]];
            if !sums.iter().all(|x| x.is_finite()) {
                return Err(SampleError::Overflow {
                    what: "friction fit sums",
                    joint: i,
                });
            }
        }
        self.velocity = velocity;
        (self.s_abs, self.s_vv, self.b_c, self.b_v, self.s_yy) = next;
        for i in 0..n {
            if used[i] {
                self.count[i] = self.count[i].saturating_add(1);
            }
        }
        Ok(())
    }

    /// Solves the fit, with `F_c, F_v >= 0` (friction dissipates). A joint with no usable
    /// sample gets zero friction; one whose speeds hardly varied (spread of `|v|` below 10 %
    /// of its rms: the two regressors nearly collinear) gets a Coulomb level only.
    pub fn solve(&self) -> FrictionParameters<N> {
        let mut p = FrictionParameters {
            coulomb: JointVector::zeros(),
            viscous: JointVector::zeros(),
            samples: self.count,
            rms: JointVector::zeros(),
        };
        for i in 0..self.n {
            let k = self.count[i] as f64;
            if self.count[i] == 0 {
                continue;
            }
            // sum (y - fc sgn - fv v)^2 from the sums.
            let sq = |fc: f64, fv: f64| {
                self.s_yy[i] - 2.0 * (fc * self.b_c[i] + fv * self.b_v[i])
                    + fc * fc * k
                    + 2.0 * fc * fv * self.s_abs[i]
                    + fv * fv * self.s_vv[i]
            };
            let coulomb_only = ((self.b_c[i] / k).max(0.0), 0.0);
            // Normal equations [[k, s_abs], [s_abs, s_vv]] (F_c, F_v) = (b_c, b_v). Their
            // determinant over k s_vv is var|v| / mean v^2: below 1 % the speeds hardly vary
            // and F_v is not determined (noise would set it), so fit the Coulomb level alone.
            let det = k * self.s_vv[i] - self.s_abs[i] * self.s_abs[i];
            let (fc, fv) = if det > 1e-2 * k * self.s_vv[i] {
                let free = (
                    (self.s_vv[i] * self.b_c[i] - self.s_abs[i] * self.b_v[i]) / det,
                    (k * self.b_v[i] - self.s_abs[i] * self.b_c[i]) / det,
                );
                if free.0 >= 0.0 && free.1 >= 0.0 {
                    free
                } else {
                    // The least squares with F_c, F_v >= 0: the objective is convex, so its
                    // minimum lies on an edge: F_v = 0, or F_c = 0, or both.
                    let viscous_only = (0.0, (self.b_v[i] / self.s_vv[i]).max(0.0));
                    let mut best = (0.0, 0.0);
                    for c in [coulomb_only, viscous_only] {
                        if sq(c.0, c.1) < sq(best.0, best.1) {
                            best = c;
                        }
                    }
                    best
                }
            } else {
                coulomb_only
            };
            p.coulomb[i] = fc;
            p.viscous[i] = fv;
            let sq = sq(fc, fv);
            p.rms[i] = ComplexField::sqrt(sq.max(0.0) / k);
        }
        p
    }
}
