//! Collision monitoring methods (Sections III, V and VI, Tables I and II): each a struct with
//! `new`, `reset` and `step`, consuming one [`JointState`] and returning its monitoring
//! signal `mu` (a joint vector or a scalar).
//!
//! Every `step` validates its input first: a non-finite value or an out-of-range sample
//! returns a [`SampleError`] and leaves the monitor untouched; so does, for the monitors with
//! a state, a time that does not advance, and a sample whose terms overflow
//! ([`SampleError::Overflow`]: finite values far beyond any physical range, where a model
//! limit is infinite). After `new` or `reset`, the first accepted sample initialises a
//! monitor with a state and yields `mu = 0` (the direct estimation with a differentiated
//! acceleration gives 0 too, having no acceleration yet). Time comes from `JointState::t`, so
//! irregular sampling integrates over the real interval.
//!
//! The memoryless [`AbsoluteTorque`] and [`InverseDynamics`] read each sample alone: they do
//! not check time, and their first sample already gives its `mu`, as does that of
//! [`DirectEstimation`] with a measured acceleration.

mod absolute_torque;
mod direct_estimation;
mod energy_observer;
mod friction_correction;
mod friction_fit;
mod inverse_dynamics;
mod link_state;
mod momentum_observer;
mod motor_friction_observer;
mod residual;
mod torque_change;
mod torque_tube;
mod total_momentum_observer;
mod velocity_observer;

pub use absolute_torque::AbsoluteTorque;
pub use direct_estimation::{Acceleration, DirectEstimation};
pub use energy_observer::{EnergyForm, EnergyObserver};
pub use friction_correction::FrictionCorrection;
pub use friction_fit::{FrictionFit, FrictionParameters};
pub use inverse_dynamics::InverseDynamics;
pub use link_state::{LinkStateEstimator, estimate_joint_torque, estimate_link_position};
pub use momentum_observer::MomentumObserver;
pub use motor_friction_observer::MotorFrictionObserver;
pub use residual::{FirstOrderResidual, Integration};
pub use torque_change::TorqueChange;
pub use torque_tube::{TorqueTube, TubeSample};
pub use total_momentum_observer::TotalMomentumObserver;
pub use velocity_observer::VelocityObserver;

use crate::error::SampleError;
use crate::model::{JointVector, Model};

/// One sample of a robot's proprioceptive signals. Each method reads only the fields it
/// needs (its docs say which); the others may stay zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState<const N: usize> {
    /// Sample time \[s\] (monotonic).
    pub t: f64,
    /// Link position `q` (measured, or `q^ = theta - K_J^-1 tau_J` (25)).
    pub q: JointVector<N>,
    /// Link velocity `qd`.
    pub qd: JointVector<N>,
    /// Link acceleration `qdd` (only for the direct estimation (31)).
    pub qdd: JointVector<N>,
    /// Motor position `theta` (reflected through the gear).
    pub theta: JointVector<N>,
    /// Motor velocity `theta_dot`.
    pub theta_dot: JointVector<N>,
    /// Motor torque `tau_m` (commanded, `K_i i_m`).
    pub tau_m: JointVector<N>,
    /// Joint torque `tau_J` (torque sensors after the gear, (14)).
    pub tau_j: JointVector<N>,
    /// A friction estimate `tau_F^` to subtract from the driving torque (zero if unknown).
    pub tau_f: JointVector<N>,
    /// Desired position `q_d` (for the inverse dynamics method (33)).
    pub q_des: JointVector<N>,
    /// Desired velocity `qd_d`.
    pub qd_des: JointVector<N>,
    /// Desired acceleration `qdd_d`.
    pub qdd_des: JointVector<N>,
}

impl<const N: usize> Default for JointState<N> {
    fn default() -> Self {
        let z = JointVector::zeros();
        JointState {
            t: 0.0,
            q: z,
            qd: z,
            qdd: z,
            theta: z,
            theta_dot: z,
            tau_m: z,
            tau_j: z,
            tau_f: z,
            q_des: z,
            qd_des: z,
            qdd_des: z,
        }
    }
}

impl<const N: usize> JointState<N> {
    /// A rigid-robot sample: time, link position and velocity, motor torque.
    pub fn rigid(t: f64, q: JointVector<N>, qd: JointVector<N>, tau_m: JointVector<N>) -> Self {
        JointState {
            t,
            q,
            qd,
            tau_m,
            ..Default::default()
        }
    }

    /// The driving torque of the link dynamics: `tau_m` for rigid robots (5), `tau_J` for
    /// flexible joints (16), minus the friction estimate.
    #[inline]
    pub fn driving_torque(&self, source: TorqueSource, i: usize) -> f64 {
        match source {
            TorqueSource::Motor => self.tau_m[i] - self.tau_f[i],
            TorqueSource::Joint => self.tau_j[i] - self.tau_f[i],
        }
    }
}

/// Which torque drives the link dynamics: `tau_m` (rigid robots, Table I) or `tau_J`
/// (flexible joints with torque sensing, Table II: "substitute tau_m with tau_J").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TorqueSource {
    /// Motor torque `tau_m`.
    #[default]
    Motor,
    /// Joint torque `tau_J`.
    Joint,
}

/// Which fields of a [`JointState`] a method reads (for validation).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Fields {
    pub q: bool,
    pub qd: bool,
    pub qdd: bool,
    pub theta_dot: bool,
    pub tau_m: bool,
    pub tau_j: bool,
    pub desired: bool,
    /// The method does not subtract `tau_F^` (the motor friction observer): its range is
    /// not checked (its finiteness still is).
    pub ignores_tau_f: bool,
}

// Out of range means physically impossible (a corrupted sample), never merely large: a
// monitor must not go blind during the very impact it exists for, when a light link's
// velocity and the joint torques spike far beyond their nominal limits.

/// Positions may exceed the model limits by this much before a sample is refused [rad or m].
pub const POSITION_TOLERANCE: f64 = 0.5;
/// Velocities may reach this multiple of the velocity limit before a sample is refused.
pub const VELOCITY_FACTOR: f64 = 10.0;
/// Torques may reach this multiple of the effort limit before a sample is refused.
pub const TORQUE_FACTOR: f64 = 10.0;

fn finite<const N: usize>(
    v: &JointVector<N>,
    n: usize,
    what: &'static str,
) -> Result<(), SampleError> {
    for i in 0..n {
        if !v[i].is_finite() {
            return Err(SampleError::NonFinite { what, joint: i });
        }
    }
    Ok(())
}

/// `Ok` if `|v_i| <= bound(i)` on the first `n` joints.
#[inline(always)]
fn within<const N: usize>(
    v: &JointVector<N>,
    n: usize,
    what: &'static str,
    bound: impl Fn(usize) -> f64,
) -> Result<(), SampleError> {
    match (0..n).find(|&i| v[i].abs() > bound(i)) {
        Some(i) => Err(SampleError::OutOfRange {
            what,
            joint: i,
            value: v[i],
        }),
        None => Ok(()),
    }
}

/// Checks the fields a method uses: finite, positions within limits (plus
/// [`POSITION_TOLERANCE`]), velocities (`qd`, `theta_dot`) within [`VELOCITY_FACTOR`] x and
/// torques (`tau_m`, `tau_J`, `tau_F^`) within [`TORQUE_FACTOR`] x the limits, a finite time.
pub(crate) fn validate<const N: usize>(
    model: &Model<N>,
    s: &JointState<N>,
    f: Fields,
) -> Result<(), SampleError> {
    let n = model.dof();
    if !s.t.is_finite() {
        return Err(SampleError::BadTime { dt: s.t });
    }
    let velocity = |i: usize| VELOCITY_FACTOR * model.limits(i).velocity;
    let effort = |i: usize| TORQUE_FACTOR * model.limits(i).effort;
    finite(&s.tau_f, n, "tau_f")?;
    if !f.ignores_tau_f {
        // A friction estimate is a torque like the others: beyond the range a joint can
        // drive, it is corrupt.
        within(&s.tau_f, n, "tau_f", effort)?;
    }
    if f.q {
        finite(&s.q, n, "q")?;
        for i in 0..n {
            let l = model.limits(i);
            if s.q[i] < l.lower - POSITION_TOLERANCE || s.q[i] > l.upper + POSITION_TOLERANCE {
                return Err(SampleError::OutOfRange {
                    what: "q",
                    joint: i,
                    value: s.q[i],
                });
            }
        }
    }
    if f.qd {
        finite(&s.qd, n, "qd")?;
        within(&s.qd, n, "qd", velocity)?;
    }
    if f.qdd {
        finite(&s.qdd, n, "qdd")?;
    }
    if f.theta_dot {
        // The motor velocity reflected through the gear: limited as the link's.
        finite(&s.theta_dot, n, "theta_dot")?;
        within(&s.theta_dot, n, "theta_dot", velocity)?;
    }
    for (used, v, what) in [(f.tau_m, &s.tau_m, "tau_m"), (f.tau_j, &s.tau_j, "tau_j")] {
        if used {
            finite(v, n, what)?;
            within(v, n, what, effort)?;
        }
    }
    if f.desired {
        finite(&s.q_des, n, "q_des")?;
        finite(&s.qd_des, n, "qd_des")?;
        finite(&s.qdd_des, n, "qdd_des")?;
    }
    Ok(())
}

/// `Ok` if the first `n` entries of a computed term are finite: finite samples far beyond any
/// physical range (where a limit of the model is infinite) can overflow `n(q, qd)` or the
/// state, and a stored inf or nan would stay for every later sample.
pub(crate) fn finite_terms<const N: usize>(
    v: &JointVector<N>,
    n: usize,
    what: &'static str,
) -> Result<(), SampleError> {
    match (0..n).find(|&i| !v[i].is_finite()) {
        Some(joint) => Err(SampleError::Overflow { what, joint }),
        None => Ok(()),
    }
}

/// The fields read by a method that uses `source` as driving torque plus `q` and `qd`.
pub(crate) fn link_fields(source: TorqueSource) -> Fields {
    Fields {
        q: true,
        qd: true,
        tau_m: source == TorqueSource::Motor,
        tau_j: source == TorqueSource::Joint,
        ..Fields::default()
    }
}

/// The largest observer gain \[1/s\]: a time constant of 1 ns, far beyond any sample rate;
/// a larger one (1e306, say) overflows the velocity observer's `K^1/2 M^-1 K^1/2`.
pub const MAX_GAIN: f64 = 1e9;

/// The shortest time step a monitor takes \[s\]: samples closer than 1 ns do not advance
/// (the observers divide by the step; below 5.6e-309 s its inverse is infinite, and one such
/// sample would turn their state into nan for good).
pub const MIN_TIME_STEP: f64 = 1e-9;

/// Checks a per-joint gain vector: finite, > 0 and at most [`MAX_GAIN`] on the first `n`
/// joints.
pub(crate) fn check_gain<const N: usize>(
    gain: &JointVector<N>,
    n: usize,
) -> Result<(), SampleError> {
    for i in 0..n {
        if !(gain[i] > 0.0 && gain[i] <= MAX_GAIN) {
            return Err(SampleError::BadParameter {
                what: "gain must be > 0 and at most 1e9 1/s on every joint",
            });
        }
    }
    Ok(())
}

/// Time step from the previous accepted sample; refuses time that does not advance by at
/// least [`MIN_TIME_STEP`].
#[inline]
pub(crate) fn time_step(t_prev: f64, t: f64) -> Result<f64, SampleError> {
    let dt = t - t_prev;
    if dt >= MIN_TIME_STEP && dt.is_finite() {
        Ok(dt)
    } else {
        Err(SampleError::BadTime { dt })
    }
}
