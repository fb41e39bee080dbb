use nalgebra::ComplexField;

use crate::model::JointVector;

/// First-order filter kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterKind {
    /// `1 / (1 + s / w_c)`.
    LowPass,
    /// `(s / w_c) / (1 + s / w_c)`, the complement of the low pass.
    HighPass,
}

/// A per-joint first-order filter, discretised exactly for a piecewise-constant input
/// (`a = exp(-2 pi f_c T)`), so any sample time is stable; irregular `dt` is allowed.
#[derive(Clone, Debug)]
pub struct FirstOrderFilter<const N: usize> {
    kind: FilterKind,
    cutoff_hz: f64,
    low: JointVector<N>,
    out: JointVector<N>,
    /// Per joint: its low-pass state holds a first finite input.
    ready: [bool; N],
}

impl<const N: usize> FirstOrderFilter<N> {
    /// A filter with cut-off `cutoff_hz` (> 0; invalid values are clamped to a tiny positive cut-off).
    pub fn new(kind: FilterKind, cutoff_hz: f64) -> Self {
        let cutoff_hz = if cutoff_hz.is_finite() && cutoff_hz > 0.0 {
            cutoff_hz
        } else {
            f64::MIN_POSITIVE
        };
        FirstOrderFilter {
            kind,
            cutoff_hz,
            low: JointVector::zeros(),
            out: JointVector::zeros(),
            ready: [false; N],
        }
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.ready = [false; N];
    }

    /// Filters one sample taken `dt` after the previous one; a joint's first finite input
    /// initialises its low-pass state to the input (no start-up transient). A nan or
    /// infinite input is passed to the output as it is and leaves that joint's state
    /// untouched: a broken sample shows (and crosses any threshold), but does not stay.
    pub fn step(&mut self, n: usize, x: &JointVector<N>, dt: f64) -> &JointVector<N> {
        let n = n.min(N);
        let a = if dt > 0.0 && dt.is_finite() {
            Some(ComplexField::exp(
                -core::f64::consts::TAU * self.cutoff_hz * dt,
            ))
        } else {
            None
        };
        for i in 0..n {
            if !x[i].is_finite() {
                self.out[i] = x[i];
                continue;
            }
            if !self.ready[i] {
                self.low[i] = x[i];
                self.ready[i] = true;
            } else if let Some(a) = a {
                self.low[i] = a * self.low[i] + (1.0 - a) * x[i];
            }
            self.out[i] = match self.kind {
                FilterKind::LowPass => self.low[i],
                FilterKind::HighPass => x[i] - self.low[i],
            };
        }
        &self.out
    }
}

/// A band pass: a first-order high pass at `low_hz` followed by a first-order low pass at
/// `high_hz`.
#[derive(Clone, Debug)]
pub struct BandPass<const N: usize> {
    high_pass: FirstOrderFilter<N>,
    low_pass: FirstOrderFilter<N>,
}

impl<const N: usize> BandPass<N> {
    /// Pass band `[low_hz, high_hz]`.
    pub fn new(low_hz: f64, high_hz: f64) -> Self {
        BandPass {
            high_pass: FirstOrderFilter::new(FilterKind::HighPass, low_hz),
            low_pass: FirstOrderFilter::new(FilterKind::LowPass, high_hz),
        }
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.high_pass.reset();
        self.low_pass.reset();
    }

    /// Filters one sample.
    pub fn step(&mut self, n: usize, x: &JointVector<N>, dt: f64) -> &JointVector<N> {
        let h = *self.high_pass.step(n, x, dt);
        self.low_pass.step(n, &h, dt)
    }
}

/// A fixed bank of `M` band passes over the monitoring signal, for the impact frequency
/// analysis the survey suggests after (55).
#[derive(Clone, Debug)]
pub struct FilterBank<const N: usize, const M: usize> {
    bands: [BandPass<N>; M],
    out: [JointVector<N>; M],
}

impl<const N: usize, const M: usize> FilterBank<N, M> {
    /// Bands given as `(low_hz, high_hz)` pairs.
    pub fn new(bands: [(f64, f64); M]) -> Self {
        FilterBank {
            bands: bands.map(|(lo, hi)| BandPass::new(lo, hi)),
            out: [JointVector::zeros(); M],
        }
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        for b in &mut self.bands {
            b.reset();
        }
    }

    /// Filters one sample through every band.
    pub fn step(&mut self, n: usize, x: &JointVector<N>, dt: f64) -> &[JointVector<N>; M] {
        for (b, o) in self.bands.iter_mut().zip(self.out.iter_mut()) {
            *o = *b.step(n, x, dt);
        }
        &self.out
    }
}

/// The high-pass variant of the monitoring signal (55): `mu' = T_O s mu = s / (s + k_O) tau_ext`.
/// For the exactly discretised residual `mu_k = phi mu_{k-1} + (1 - phi) tau_ext`, this is
/// `mu'_k = tau_ext - mu_k = phi / (1 - phi) (mu_k - mu_{k-1})`, `phi = exp(-k_O T)`.
#[derive(Clone, Debug)]
pub struct HighPassResidual<const N: usize> {
    prev: JointVector<N>,
    out: JointVector<N>,
    initialized: bool,
}

impl<const N: usize> Default for HighPassResidual<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> HighPassResidual<N> {
    /// A fresh stage.
    pub fn new() -> Self {
        HighPassResidual {
            prev: JointVector::zeros(),
            out: JointVector::zeros(),
            initialized: false,
        }
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.initialized = false;
    }

    /// `mu'` from the residual `mu` of an observer with gains `gain`, `dt` after the previous sample.
    pub fn step(
        &mut self,
        n: usize,
        mu: &JointVector<N>,
        gain: &JointVector<N>,
        dt: f64,
    ) -> &JointVector<N> {
        let n = n.min(N);
        if self.initialized && dt > 0.0 && dt.is_finite() {
            for i in 0..n {
                // phi / (1 - phi) = 1 / (e^{kT} - 1)
                let scale = 1.0 / ComplexField::exp_m1(gain[i] * dt);
                self.out[i] = scale * (mu[i] - self.prev[i]);
            }
        } else {
            self.out = JointVector::zeros();
        }
        self.initialized = true;
        self.prev = *mu;
        &self.out
    }
}

/// The difference variant (56): `mu'' = tau_ext^(34) - mu`, the inverse-dynamics estimate
/// minus the observer residual, a high-passed `tau_ext` under tight tracking (32).
pub fn difference_residual<const N: usize>(
    n: usize,
    inverse_dynamics: &JointVector<N>,
    mu: &JointVector<N>,
) -> JointVector<N> {
    let mut d = JointVector::<N>::zeros();
    for i in 0..n.min(N) {
        d[i] = inverse_dynamics[i] - mu[i];
    }
    d
}
