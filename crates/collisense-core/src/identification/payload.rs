use crate::linalg::symmetric_eigen;
use crate::spatial::{Mat3, Vec3, skew};

use super::WrenchEstimate;

/// Mass and centre of mass of a payload at the TCP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PayloadEstimate {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass in the TCP frame \[m\] (its components along gravity become observable
    /// only once the TCP has taken several orientations; see `com_rank`).
    pub com: Vec3,
    /// Number of observable COM directions (0..3).
    pub com_rank: usize,
    /// Samples used.
    pub samples: u64,
}

/// Payload estimation at the TCP (the 2.4 kg experiment of Fig. 17): from TCP wrenches
/// `F = (f, m)` identified by (65)/(66) while the payload is the only external load,
/// `m_p = f . g0 / |g0|^2` and the centre of mass `c` (TCP frame) from `m = (R c) x f`,
/// accumulated in fixed-size normal equations over any number of samples (quasi-static:
/// the payload's own inertial force is neglected).
#[derive(Clone, Debug)]
pub struct PayloadEstimator {
    gravity: Vec3,
    mass_sum: f64,
    normal: Mat3,
    rhs: Vec3,
    samples: u64,
}

impl PayloadEstimator {
    /// For gravity `g0` (world frame).
    pub fn new(gravity: Vec3) -> Self {
        PayloadEstimator {
            gravity,
            mass_sum: 0.0,
            normal: Mat3::zeros(),
            rhs: Vec3::zeros(),
            samples: 0,
        }
    }

    /// Forgets every sample.
    pub fn reset(&mut self) {
        *self = Self::new(self.gravity);
    }

    /// Adds one TCP wrench (world-aligned, about the TCP) with the TCP rotation `tcp_rot`
    /// (TCP axes in the world). Non-finite input is refused (`false`).
    pub fn add(&mut self, wrench: &WrenchEstimate, tcp_rot: &Mat3) -> bool {
        let ok = wrench
            .force
            .iter()
            .chain(wrench.moment.iter())
            .chain(tcp_rot.iter())
            .all(|x| x.is_finite());
        let g2 = self.gravity.norm_squared();
        if !ok || !(g2 > 0.0) {
            return false;
        }
        self.mass_sum += wrench.force.dot(&self.gravity) / g2;
        // m = (R c) x f = -S(f) R c  =>  A = -S(f) R, A^T A c = A^T m
        let a = -skew(&wrench.force) * tcp_rot;
        self.normal += a.transpose() * a;
        self.rhs += a.transpose() * wrench.moment;
        self.samples += 1;
        true
    }

    /// The current estimate (`None` before the first sample).
    pub fn estimate(&self) -> Option<PayloadEstimate> {
        if self.samples == 0 {
            return None;
        }
        let mass = self.mass_sum / self.samples as f64;
        let mut a = self.normal;
        let (w, v) = symmetric_eigen(&mut a, 3);
        let wmax = w.iter().fold(0.0f64, |a, &b| a.max(b));
        let mut com = Vec3::zeros();
        let mut rank = 0;
        for k in 0..3 {
            if w[k] > 1e-9 * wmax && w[k] > 0.0 {
                rank += 1;
                let vk = Vec3::new(v[(0, k)], v[(1, k)], v[(2, k)]);
                com += vk * (vk.dot(&self.rhs) / w[k]);
            }
        }
        Some(PayloadEstimate {
            mass,
            com,
            com_rank: rank,
            samples: self.samples,
        })
    }
}
