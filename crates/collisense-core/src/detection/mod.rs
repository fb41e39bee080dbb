//! Collision detection (Sec. IV-A): the detection function `cd(mu)` with per-joint
//! symmetric thresholds (54), thresholds calibrated from collision-free data, the
//! high-pass (55) and difference (56) variants, a small filter bank, and a two-level
//! latched detector with motion-dependent thresholds.

mod calibration;
mod detector;
mod filters;

pub use calibration::Calibration;
pub use detector::{Detection, Detector, JointMask, ThresholdPolicy};
pub use filters::{
    BandPass, FilterBank, FilterKind, FirstOrderFilter, HighPassResidual, difference_residual,
};

use crate::model::JointVector;

/// `cd(mu)` (54): TRUE if `|mu_i| > threshold_i` for some of the first `n` joints. A nan
/// `mu_i` or threshold counts as a crossing (`!(|mu_i| <= threshold_i)`): a broken signal
/// never hides a collision.
pub fn detect<const N: usize>(n: usize, mu: &JointVector<N>, threshold: &JointVector<N>) -> bool {
    (0..n.min(N)).any(|i| !(mu[i].abs() <= threshold[i]))
}

/// The joints with `|mu_i| > threshold_i` (54), as a mask (nan crosses, as in [`detect`]).
pub fn crossing_joints<const N: usize>(
    n: usize,
    mu: &JointVector<N>,
    threshold: &JointVector<N>,
) -> JointMask<N> {
    let mut m = [false; N];
    for i in 0..n.min(N) {
        m[i] = !(mu[i].abs() <= threshold[i]);
    }
    m
}
