use nalgebra::ComplexField;

use crate::detection::{FilterKind, FirstOrderFilter};
use crate::error::SampleError;
use crate::model::JointVector;

use super::time_step;

/// The friction correction `tau_F^` that the survey leaves to the implementation (Sec. V:
/// "depending on the quality of a possibly implemented friction correction tau_F^ ...
/// monitoring performance can be improved equally over all the affected methods"): the
/// Coulomb and viscous part of `tau_F` in (1),
///
/// `tau_F,i^ = F_c,i tanh(v_i / v_s) + F_v,i v_i`,
///
/// at the link velocity `v` low-passed at `velocity_filter_hz`. The low pass keeps the sign
/// of slow joints out of the velocity estimate's noise (differentiating `q^ = theta -
/// K_J^-1 tau_J` (25) at 1 kHz turns 0.3 N m of `tau_J` noise into about 0.1 rad/s on a
/// 2000 N m/rad joint); the `tanh` with smoothing velocity `v_s` fades the Coulomb term out
/// where the sign is unknown (at rest, where stiction may hold any torque up to the
/// breakaway level). Fill [`super::JointState::tau_f`] with the result, and every method that
/// reads a driving torque (`tau_m` or `tau_J`) subtracts it; the motor friction observer,
/// which estimates the motor side's friction itself, does not read it. Fixed cost, no
/// allocation.
#[derive(Clone, Debug)]
pub struct FrictionCorrection<const N: usize> {
    n: usize,
    coulomb: JointVector<N>,
    viscous: JointVector<N>,
    smoothing: f64,
    velocity: FrictionVelocity<N>,
    out: JointVector<N>,
}

/// The link velocity as the friction correction (and its fit) read it: low-passed, with the
/// clock of the samples. Shared so that the fit sees exactly what the correction will.
#[derive(Clone, Debug)]
pub(super) struct FrictionVelocity<const N: usize> {
    filter: FirstOrderFilter<N>,
    last_t: Option<f64>,
}

impl<const N: usize> FrictionVelocity<N> {
    /// For `n <= N` joints and a low pass at `hz` (finite, > 0).
    pub(super) fn new(n: usize, hz: f64) -> Result<Self, SampleError> {
        if n > N {
            return Err(SampleError::BadParameter {
                what: "more joints than the capacity",
            });
        }
        if !(hz.is_finite() && hz > 0.0) {
            return Err(SampleError::BadParameter {
                what: "friction velocity filter must be finite and > 0 Hz",
            });
        }
        Ok(FrictionVelocity {
            filter: FirstOrderFilter::new(FilterKind::LowPass, hz),
            last_t: None,
        })
    }

    /// Forgets the filter and the clock.
    pub(super) fn reset(&mut self) {
        self.filter.reset();
        self.last_t = None;
    }

    /// The low-passed velocity after `qd` at `t` (checked finite by the caller). A time that
    /// does not advance is refused and changes nothing.
    pub(super) fn step(
        &mut self,
        n: usize,
        t: f64,
        qd: &JointVector<N>,
    ) -> Result<JointVector<N>, SampleError> {
        let dt = match self.last_t {
            Some(t0) => time_step(t0, t)?,
            None if t.is_finite() => 0.0,
            None => return Err(SampleError::BadTime { dt: t }),
        };
        self.last_t = Some(t);
        Ok(*self.filter.step(n, qd, dt))
    }
}

impl<const N: usize> FrictionCorrection<N> {
    /// For `n` joints with Coulomb levels `F_c` [N m] and viscous coefficients `F_v`
    /// [N m s/rad] (finite and >= 0: friction dissipates, `tau_F qd >= 0` in (1)), the
    /// smoothing velocity `v_s` [rad/s] (> 0) and the velocity low pass \[Hz\] (> 0).
    pub fn new(
        n: usize,
        coulomb: JointVector<N>,
        viscous: JointVector<N>,
        smoothing: f64,
        velocity_filter_hz: f64,
    ) -> Result<Self, SampleError> {
        let velocity = FrictionVelocity::new(n, velocity_filter_hz)?;
        for i in 0..n {
            if !(coulomb[i].is_finite() && coulomb[i] >= 0.0) {
                return Err(SampleError::BadParameter {
                    what: "Coulomb friction must be finite and >= 0",
                });
            }
            if !(viscous[i].is_finite() && viscous[i] >= 0.0) {
                return Err(SampleError::BadParameter {
                    what: "viscous friction must be finite and >= 0",
                });
            }
        }
        if !(smoothing.is_finite() && smoothing > 0.0) {
            return Err(SampleError::BadParameter {
                what: "friction smoothing velocity must be finite and > 0",
            });
        }
        Ok(FrictionCorrection {
            n,
            coulomb,
            viscous,
            smoothing,
            velocity,
            out: JointVector::zeros(),
        })
    }

    /// The Coulomb levels `F_c`.
    pub fn coulomb(&self) -> &JointVector<N> {
        &self.coulomb
    }

    /// The viscous coefficients `F_v`.
    pub fn viscous(&self) -> &JointVector<N> {
        &self.viscous
    }

    /// Forgets the velocity filter (the next sample initialises it).
    pub fn reset(&mut self) {
        self.velocity.reset();
    }

    /// Consumes the link velocity `qd` at time `t` and returns `tau_F^`. A non-finite
    /// velocity or a time that does not advance is refused and leaves the state untouched.
    pub fn step(&mut self, t: f64, qd: &JointVector<N>) -> Result<&JointVector<N>, SampleError> {
        let n = self.n;
        for i in 0..n {
            if !qd[i].is_finite() {
                return Err(SampleError::NonFinite {
                    what: "qd",
                    joint: i,
                });
            }
        }
        let v = self.velocity.step(n, t, qd)?;
        for i in 0..n {
            self.out[i] = self.coulomb[i] * ComplexField::tanh(v[i] / self.smoothing)
                + self.viscous[i] * v[i];
        }
        Ok(&self.out)
    }
}
