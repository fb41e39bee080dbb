//! Desired joint trajectories: rest-to-rest quintic (VII-E), per-joint sinusoids (VII-B),
//! waypoint lists (quintic segments, or straight segments with blended velocity steps).

use collisense_core::JointVector;

/// A desired joint trajectory `(q_d, qd_d, qdd_d)(t)`.
pub trait Trajectory<const N: usize> {
    /// Position, velocity and acceleration at time `t`.
    fn sample(&self, t: f64) -> (JointVector<N>, JointVector<N>, JointVector<N>);
}

/// Normalised quintic `s(u) = 10u^3 - 15u^4 + 6u^5` with zero velocity and acceleration at both ends.
fn quintic(u: f64) -> (f64, f64, f64) {
    let u = u.clamp(0.0, 1.0);
    let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    let ds = 30.0 * u * u * (1.0 - u) * (1.0 - u);
    let dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u);
    (s, ds, dds)
}

/// Rest-to-rest fifth-order polynomial from `q0` at `t0` to `q1` at `t0 + duration`.
#[derive(Clone, Debug)]
pub struct Quintic<const N: usize> {
    /// Start.
    pub q0: JointVector<N>,
    /// Goal.
    pub q1: JointVector<N>,
    /// Start time \[s\].
    pub t0: f64,
    /// Duration \[s\] (> 0; otherwise a step to `q1` at `t0`).
    pub duration: f64,
}

impl<const N: usize> Trajectory<N> for Quintic<N> {
    fn sample(&self, t: f64) -> (JointVector<N>, JointVector<N>, JointVector<N>) {
        let zero = JointVector::zeros();
        if !(self.duration > 0.0) {
            // No time to move: a step at t0 (never the NaN of 0/0).
            let q = if t < self.t0 { self.q0 } else { self.q1 };
            return (q, zero, zero);
        }
        let u = (t - self.t0) / self.duration;
        let (s, ds, dds) = quintic(u);
        let d = self.q1 - self.q0;
        let inside = (0.0..=1.0).contains(&u);
        let (ds, dds) = if inside {
            (ds / self.duration, dds / (self.duration * self.duration))
        } else {
            (0.0, 0.0)
        };
        (self.q0 + d * s, d * ds, d * dds)
    }
}

impl<const N: usize> Quintic<N> {
    /// Peak joint speed of the profile per joint: `1.875 |q1 - q0| / T`.
    pub fn peak_speed(&self) -> JointVector<N> {
        (self.q1 - self.q0).abs() * (1.875 / self.duration)
    }
}

/// Sinusoids from `q0`: `q_d = q0 + a (sin(w t + phase) - sin(phase))` per joint.
#[derive(Clone, Debug)]
pub struct Sinusoid<const N: usize> {
    /// Start, `q_d(0)` (the centre of the swing only when `phase` is 0).
    pub q0: JointVector<N>,
    /// Amplitude \[rad\].
    pub amplitude: JointVector<N>,
    /// Angular frequency [rad/s].
    pub omega: JointVector<N>,
    /// Phase \[rad\].
    pub phase: JointVector<N>,
}

impl<const N: usize> Trajectory<N> for Sinusoid<N> {
    fn sample(&self, t: f64) -> (JointVector<N>, JointVector<N>, JointVector<N>) {
        let mut q = self.q0;
        let mut qd = JointVector::<N>::zeros();
        let mut qdd = JointVector::<N>::zeros();
        for i in 0..N {
            let (a, w, p) = (self.amplitude[i], self.omega[i], self.phase[i]);
            q[i] += a * ((w * t + p).sin() - p.sin());
            qd[i] = a * w * (w * t + p).cos();
            qdd[i] = -a * w * w * (w * t + p).sin();
        }
        (q, qd, qdd)
    }
}

/// Waypoints `(t_k, q_k)`, held after the last.
///
/// With `blend = 0` they are joined by rest-to-rest quintic segments: the arm stops at each.
/// With `blend = b > 0` the arm moves at constant joint velocity `v_k = (q_k+1 - q_k) /
/// (t_k+1 - t_k)` along each segment and never stops on the way: each velocity step happens
/// over the `b` seconds after `t_k`, as `v = v_k-1 + (v_k - v_k-1) s(u)` with the quintic step
/// `s(u) = 10u^3 - 15u^4 + 6u^5`, `u = (t - t_k) / b` (acceleration and jerk continuous). The
/// path is then the straight one delayed by `b/2`: it cuts each corner and comes to rest at the
/// last point at `t_last + b`. `b` must not exceed the shortest segment.
#[derive(Clone, Debug)]
pub struct Waypoints<const N: usize> {
    /// Strictly increasing times with their positions.
    pub points: Vec<(f64, JointVector<N>)>,
    /// Blend time of the velocity steps \[s\]; 0 for rest-to-rest segments.
    pub blend: f64,
}

/// What is wrong with a waypoint list ([`Waypoints::new`]).
#[derive(Clone, Debug, PartialEq)]
pub enum WaypointsError {
    /// No point at all: there is nothing to hold.
    Empty,
    /// Point `index` has a time or position that is nan or infinite.
    NotFinite {
        /// Index of the point.
        index: usize,
    },
    /// Point `index` is not later than the one before.
    TimesNotIncreasing {
        /// Index of the point.
        index: usize,
    },
    /// The blend time is negative, not finite, or longer than the shortest segment.
    Blend {
        /// The shortest segment \[s\].
        shortest: f64,
    },
}

impl core::fmt::Display for WaypointsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            WaypointsError::Empty => write!(f, "no waypoint"),
            WaypointsError::NotFinite { index } => {
                write!(f, "waypoint {index}: time and position must be finite")
            }
            WaypointsError::TimesNotIncreasing { index } => {
                write!(f, "waypoint {index}: times must increase")
            }
            WaypointsError::Blend { shortest } => {
                write!(
                    f,
                    "must be >= 0 and at most the shortest segment ({shortest} s)"
                )
            }
        }
    }
}

impl std::error::Error for WaypointsError {}

/// `S(u) = int_0^u s`, for the quintic step `s`: `2.5u^4 - 3u^5 + u^6` (`S(1) = 1/2`).
fn quintic_step_integral(u: f64) -> f64 {
    u * u * u * u * (2.5 - 3.0 * u + u * u)
}

impl<const N: usize> Waypoints<N> {
    /// A checked waypoint list: at least one point, finite, times strictly increasing, and
    /// `0 <= blend <=` the shortest segment (the fields are public; a list built by hand that
    /// breaks these is sampled as best it can, an empty one as `q = 0`).
    pub fn new(points: Vec<(f64, JointVector<N>)>, blend: f64) -> Result<Self, WaypointsError> {
        if points.is_empty() {
            return Err(WaypointsError::Empty);
        }
        if let Some(index) = points
            .iter()
            .position(|(t, q)| !(t.is_finite() && q.iter().all(|x| x.is_finite())))
        {
            return Err(WaypointsError::NotFinite { index });
        }
        if let Some(k) = points.windows(2).position(|w| !(w[1].0 > w[0].0)) {
            return Err(WaypointsError::TimesNotIncreasing { index: k + 1 });
        }
        let shortest = points
            .windows(2)
            .map(|w| w[1].0 - w[0].0)
            .fold(f64::INFINITY, f64::min);
        if !(blend >= 0.0 && blend <= shortest) {
            return Err(WaypointsError::Blend { shortest });
        }
        Ok(Waypoints { points, blend })
    }

    /// The velocity of the straight segment that starts at point `k` (zero before the first
    /// and after the last).
    fn segment_velocity(&self, k: isize) -> JointVector<N> {
        let pts = &self.points;
        if k < 0 || k as usize + 1 >= pts.len() {
            return JointVector::<N>::zeros();
        }
        let ((ta, qa), (tb, qb)) = (pts[k as usize], pts[k as usize + 1]);
        (qb - qa) / (tb - ta)
    }

    /// The blended straight path (`blend > 0`).
    fn sample_blended(&self, t: f64) -> (JointVector<N>, JointVector<N>, JointVector<N>) {
        let (b, pts) = (self.blend, &self.points);
        let z = JointVector::<N>::zeros();
        // The corner at or before t: k with t_k <= t (k = -1 before the first point).
        let k = pts
            .iter()
            .rposition(|p| p.0 <= t)
            .map_or(-1, |k| k as isize);
        if k < 0 {
            return (pts[0].1, z, z);
        }
        let (tk, qk) = pts[k as usize];
        let (va, vb) = (self.segment_velocity(k - 1), self.segment_velocity(k));
        let u = (t - tk) / b;
        if u < 1.0 {
            // Inside the blend: the straight path delayed by b/2 starts it at qk - va b/2.
            let (s, ds, _) = quintic(u);
            let q = qk - va * (0.5 * b) + (va * u + (vb - va) * quintic_step_integral(u)) * b;
            (q, va + (vb - va) * s, (vb - va) * (ds / b))
        } else {
            (qk + vb * (t - tk - 0.5 * b), vb, z)
        }
    }
}

impl<const N: usize> Trajectory<N> for Waypoints<N> {
    fn sample(&self, t: f64) -> (JointVector<N>, JointVector<N>, JointVector<N>) {
        let z = JointVector::<N>::zeros();
        match self.points.as_slice() {
            [] => (z, z, z),
            [(_, q)] => (*q, z, z),
            _ if self.blend > 0.0 => self.sample_blended(t),
            pts => {
                if t <= pts[0].0 {
                    return (pts[0].1, z, z);
                }
                for w in pts.windows(2) {
                    let ((ta, qa), (tb, qb)) = (w[0], w[1]);
                    if t <= tb {
                        return Quintic {
                            q0: qa,
                            q1: qb,
                            t0: ta,
                            duration: tb - ta,
                        }
                        .sample(t);
                    }
                }
                (pts[pts.len() - 1].1, z, z)
            }
        }
    }
}
