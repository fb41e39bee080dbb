use nalgebra::ComplexField;

use super::finite_terms;
use crate::error::SampleError;
use crate::model::JointVector;

/// How the known input `u` is integrated over a sample interval.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Integration {
    /// Trapezoid rule over the two samples: for torques that vary continuously (joint
    /// torque sensors, fast control loops). Second-order accurate.
    #[default]
    Trapezoid,
    /// The previous sample's input was held over the interval (a motor torque commanded at
    /// the previous sample, zero-order hold): exact for such torques.
    ZeroOrderHold,
}

/// The exact discretisation of a first-order residual `r = K (y - int (u + r) dt - y(0))`
/// (the common form of (26), (28), (46), (67), (70)), so that `rdot = K (d - r)` (27), (47):
///
/// `r_k = phi r_{k-1} + (1 - phi) ((y_k - y_{k-1}) - U_k) / T`, `phi = exp(-K T)`,
///
/// with `U_k` the integral of `u` over the interval. Exact when the disturbance `d` is
/// constant over the interval; stable and accurate for any gain and sample time (forward
/// Euler diverges past `K T = 2`).
#[derive(Clone, Copy, Debug)]
pub struct FirstOrderResidual<const N: usize> {
    r: JointVector<N>,
    y_prev: JointVector<N>,
    u_prev: JointVector<N>,
    bias_prev: JointVector<N>,
    t_prev: f64,
    initialized: bool,
    /// `phi` for the last `(dt, gain, n)`, reused while the sampling is regular.
    phi: JointVector<N>,
    phi_dt: f64,
    phi_gain: JointVector<N>,
    phi_n: usize,
}

impl<const N: usize> Default for FirstOrderResidual<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> FirstOrderResidual<N> {
    /// A residual waiting for its first sample.
    pub fn new() -> Self {
        let z = JointVector::zeros();
        FirstOrderResidual {
            r: z,
            y_prev: z,
            u_prev: z,
            bias_prev: z,
            t_prev: 0.0,
            initialized: false,
            phi: z,
            phi_dt: f64::NAN,
            phi_gain: z,
            phi_n: 0,
        }
    }

    /// Forgets all state; the next update initialises.
    pub fn reset(&mut self) {
        *self = Self::new();
    }

    /// True once a first sample was taken.
    pub fn is_initialized(&self) -> bool {
        self.initialized
    }

    /// Time of the last accepted sample.
    pub fn last_time(&self) -> f64 {
        self.t_prev
    }

    /// The current residual.
    pub fn residual(&self) -> &JointVector<N> {
        &self.r
    }

    /// Takes sample `(t, y)` with a driving input `tau` integrated as `integration` says and a
    /// bias `bias` (continuous, trapezoid) on the first `n` components (at most `N`): the
    /// interval average of the known input is `U_k / T = tau-part - (bias_{k-1} + bias_k) / 2`.
    /// The first sample after `new`/`reset` initialises with `r = 0`.
    ///
    /// Refused, with the state left as it was: a step `dt` (the caller's `t - t_prev`) that is
    /// not positive and finite ([`SampleError::BadTime`]), and a sample whose `y`, `tau` or
    /// `bias` is not finite or whose new residual overflows ([`SampleError::Overflow`]): finite
    /// inputs far beyond any physical range, where a limit of the model is infinite. Once
    /// stored, such a value would keep `r` at inf or nan for every later sample.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        n: usize,
        gain: &JointVector<N>,
        integration: Integration,
        t: f64,
        dt: f64,
        y: &JointVector<N>,
        tau: &JointVector<N>,
        bias: &JointVector<N>,
    ) -> Result<&JointVector<N>, SampleError> {
        // Only the first n entries are touched: the cost is that of n joints at any capacity.
        let n = n.min(N);
        if let Some(i) = (0..n).find(|&i| !(y[i] + tau[i] + bias[i]).is_finite()) {
            // One test per joint on the sum (a sum of finite terms that overflows is as far
            // beyond any physical range); name the term that is not finite, if one is.
            let what = [(y, "y"), (tau, "tau"), (bias, "bias")]
                .iter()
                .find(|(v, _)| !v[i].is_finite())
                .map_or("y + tau + bias", |(_, w)| *w);
            return Err(SampleError::Overflow { what, joint: i });
        }
        let (r, fresh) = self.next(n, gain, dt, y, |i| {
            let tau_part = match integration {
                Integration::Trapezoid => 0.5 * self.u_prev[i] + 0.5 * tau[i],
                Integration::ZeroOrderHold => self.u_prev[i],
            };
            tau_part - (0.5 * self.bias_prev[i] + 0.5 * bias[i])
        })?;
        for i in 0..n {
            self.u_prev[i] = tau[i];
            self.bias_prev[i] = bias[i];
        }
        Ok(self.commit(n, t, y, &r, fresh))
    }

    /// Takes sample `(t, y)` with the interval average of the known input already computed by
    /// the caller (`avg = U_k / T`; ignored on the initialising sample). Refuses what
    /// [`FirstOrderResidual::update`] refuses, with the state left as it was.
    #[inline]
    pub fn update_average(
        &mut self,
        n: usize,
        gain: &JointVector<N>,
        t: f64,
        dt: f64,
        y: &JointVector<N>,
        avg: &JointVector<N>,
    ) -> Result<&JointVector<N>, SampleError> {
        let n = n.min(N);
        finite_terms(y, n, "y")?;
        if self.initialized {
            finite_terms(avg, n, "avg")?;
        }
        let (r, fresh) = self.next(n, gain, dt, y, |i| avg[i])?;
        Ok(self.commit(n, t, y, &r, fresh))
    }

    /// The new residual `r_k = phi r_{k-1} + (1 - phi) ((y_k - y_{k-1}) / T - avg_k)` (zero
    /// on the initialising sample) and the `phi` to cache with it, or the reason to refuse
    /// the sample; nothing is stored.
    #[inline]
    fn next(
        &self,
        n: usize,
        gain: &JointVector<N>,
        dt: f64,
        y: &JointVector<N>,
        avg: impl Fn(usize) -> f64,
    ) -> Result<(JointVector<N>, Option<PhiCache<N>>), SampleError> {
        let mut r = JointVector::<N>::zeros();
        if !self.initialized {
            return Ok((r, None));
        }
        check_step(dt)?;
        let fresh = self.phi_for(n, gain, dt);
        let phi = fresh.as_ref().map_or(&self.phi, |c| &c.phi);
        let inv_dt = 1.0 / dt;
        for i in 0..n {
            let p = phi[i];
            r[i] = p * self.r[i] + (1.0 - p) * ((y[i] - self.y_prev[i]) * inv_dt - avg(i));
        }
        finite_terms(&r, n, "r")?;
        Ok((r, fresh))
    }

    /// Stores an accepted sample: its residual `r`, `y`, the time and a new `phi`.
    #[inline]
    fn commit(
        &mut self,
        n: usize,
        t: f64,
        y: &JointVector<N>,
        r: &JointVector<N>,
        fresh: Option<PhiCache<N>>,
    ) -> &JointVector<N> {
        if let Some(c) = fresh {
            (self.phi, self.phi_dt, self.phi_gain, self.phi_n) = (c.phi, c.dt, c.gain, c.n);
        }
        self.initialized = true;
        for i in 0..n {
            self.r[i] = r[i];
            self.y_prev[i] = y[i];
        }
        self.t_prev = t;
        &self.r
    }

    /// `phi = exp(-K T)`, recomputed when the gain or the number of joints changes, and when
    /// the sample time changes by more than 1e-9 of itself: timestamps of a steady clock
    /// differ by a rounding error from sample to sample (`(t + T) - t != T`), and a cached
    /// `phi` is then off by at most 1e-9 K T. `None` while the cached one holds; a new one is
    /// computed aside and kept only with an accepted sample.
    #[inline]
    fn phi_for(&self, n: usize, gain: &JointVector<N>, dt: f64) -> Option<PhiCache<N>> {
        let same_gain = n == self.phi_n && (0..n).all(|i| gain[i] == self.phi_gain[i]);
        if same_gain && (dt - self.phi_dt).abs() <= 1e-9 * dt {
            return None;
        }
        let mut c = PhiCache {
            phi: self.phi,
            dt,
            gain: self.phi_gain,
            n,
        };
        for i in 0..n {
            c.phi[i] = ComplexField::exp(-gain[i] * dt);
            c.gain[i] = gain[i];
        }
        Some(c)
    }
}

/// `phi` and the `(dt, gain, n)` it was computed for.
#[derive(Clone, Copy)]
struct PhiCache<const N: usize> {
    phi: JointVector<N>,
    dt: f64,
    gain: JointVector<N>,
    n: usize,
}

/// `Ok` for a step that is positive and finite.
fn check_step(dt: f64) -> Result<(), SampleError> {
    if dt > 0.0 && dt.is_finite() {
        Ok(())
    } else {
        Err(SampleError::BadTime { dt })
    }
}
