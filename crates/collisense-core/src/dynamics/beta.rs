use crate::model::{JointMatrix, JointVector, Model};
use crate::spatial::Vec3;
use crate::workspace::Workspace;

use super::{crba, gravity, modified_newton_euler, newton_euler, observer_terms};

/// `beta(q, qd) = g(q) - C(q, qd)^T qd` (43), exact and O(n), by the fused pass.
pub fn beta<'w, const N: usize>(
    model: &Model<N>,
    ws: &'w mut Workspace<N>,
    q: &JointVector<N>,
    qd: &JointVector<N>,
) -> &'w JointVector<N> {
    observer_terms(model, ws, q, qd);
    for i in 0..model.dof() {
        ws.beta[i] = ws.g[i] - ws.ct_qd[i];
    }
    &ws.beta
}

/// `beta` by the survey's third route (Sec. III-F): `g = NE_g0(q, 0, 0)` and
/// `C^T qd = [MNE_0(q, qd, e_1, 0) ... MNE_0(q, qd, e_n, 0)]^T qd`: exact, O(n^2). The survey
/// (and its Table I) prints the first term as `NE_g0(q, qd, 0)`, which is `g + C qd`, not the
/// `g` that (43) needs; this is the corrected form.
pub fn beta_mne<'w, const N: usize>(
    model: &Model<N>,
    ws: &'w mut Workspace<N>,
    q: &JointVector<N>,
    qd: &JointVector<N>,
) -> &'w JointVector<N> {
    let n = model.dof();
    let zero = JointVector::<N>::zeros();
    let mut e = JointVector::<N>::zeros();
    for i in 0..n {
        e[i] = 1.0;
        // Column i of C(q, qd); (C^T qd)_i = qd . C e_i
        let column = modified_newton_euler(model, ws, &Vec3::zeros(), q, qd, &e, &zero);
        let mut ct = 0.0;
        for j in 0..n {
            ct += column[j] * qd[j];
        }
        ws.ct_qd[i] = ct;
        e[i] = 0.0;
    }
    gravity(model, ws, q);
    for i in 0..n {
        ws.beta[i] = ws.g[i] - ws.ct_qd[i];
    }
    &ws.beta
}

/// `beta` by the survey's first route (Sec. III-F): `NE_g0(q, qd, 0) - (M_k - M_{k-1}) / Ts qd`,
/// the inertia derivative taken numerically between consecutive samples. O(n) per sample in
/// the survey's count (O(n^2) here because M is formed); its error is O(Ts).
#[derive(Clone, Debug)]
pub struct NumericalBeta<const N: usize> {
    previous: JointMatrix<N>,
    has_previous: bool,
    beta: JointVector<N>,
}

impl<const N: usize> Default for NumericalBeta<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> NumericalBeta<N> {
    /// A fresh estimator without a previous sample.
    pub fn new() -> Self {
        NumericalBeta {
            previous: JointMatrix::zeros(),
            has_previous: false,
            beta: JointVector::zeros(),
        }
    }

    /// Forgets the previous sample.
    pub fn reset(&mut self) {
        self.has_previous = false;
    }

    /// Consumes a sample `dt` after the previous one; `None` on the first sample (no Mdot yet)
    /// and, leaving the estimator as it was, when `dt` is not positive or `q` not finite.
    pub fn update<'a>(
        &'a mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        q: &JointVector<N>,
        qd: &JointVector<N>,
        dt: f64,
    ) -> Option<&'a JointVector<N>> {
        let n = model.dof();
        let zero = JointVector::<N>::zeros();
        let g0 = *model.gravity();
        // A sample it refuses leaves the estimator as it was: a non-finite q would poison
        // the next difference, a repeated or backward time would take the wrong previous M.
        let valid_dt = dt > 0.0 && dt.is_finite();
        if !q.iter().take(n).all(|x| x.is_finite()) || (self.has_previous && !valid_dt) {
            return None;
        }
        let m = *crba(model, ws, q);
        let had = self.has_previous;
        let previous = self.previous;
        self.previous = m;
        self.has_previous = true;
        if !had {
            return None;
        }
        let bias = newton_euler(model, ws, &g0, q, qd, &zero);
        for i in 0..n {
            let mut mdot_qd = 0.0;
            for j in 0..n {
                mdot_qd += (m[(i, j)] - previous[(i, j)]) / dt * qd[j];
            }
            self.beta[i] = bias[i] - mdot_qd;
        }
        Some(&self.beta)
    }
}
