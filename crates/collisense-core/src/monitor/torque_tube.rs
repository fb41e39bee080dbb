use crate::error::SampleError;
use crate::model::{JointVector, Model};

use super::{Fields, JointState, TorqueSource, time_step, validate};

/// One point of a recorded torque tube: time since the start of the trajectory and the
/// band of torques seen there over the recorded runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TubeSample<const N: usize> {
    /// Time since the start of the run \[s\].
    pub t: f64,
    /// Lowest torque recorded at `t`.
    pub lower: JointVector<N>,
    /// Highest torque recorded at `t`.
    pub upper: JointVector<N>,
}

impl<const N: usize> Default for TubeSample<N> {
    fn default() -> Self {
        TubeSample {
            t: 0.0,
            lower: JointVector::zeros(),
            upper: JointVector::zeros(),
        }
    }
}

/// Motor (or joint) torque tube of Table I (Table II for the joint torque): the torques recorded (possibly repeatedly) along
/// one trajectory form a time-dependent reference band; during later runs
/// `mu = tau_ref(t) - tau` (Table I's `tau_ext^ = tau_m,ref - tau_m`) with `tau_ref` the band's
/// centre, and [`TorqueTube::half_width`] plus a margin is the threshold.
///
/// The reference lives in caller-provided fixed-capacity storage `S` (an array on a
/// microcontroller, a `Vec` on a PC); recording into a full buffer is refused.
#[derive(Clone, Debug)]
pub struct TorqueTube<const N: usize, S> {
    torque: TorqueSource,
    buffer: S,
    len: usize,
    runs: usize,
    t0: Option<f64>,
    /// The run time of the run's last accepted sample.
    last_t: Option<f64>,
    mu: JointVector<N>,
    half_width: JointVector<N>,
}

impl<const N: usize, S: AsMut<[TubeSample<N>]> + AsRef<[TubeSample<N>]>> TorqueTube<N, S> {
    /// An empty tube over `buffer` (its length is the capacity).
    pub fn new(torque: TorqueSource, buffer: S) -> Self {
        let z = JointVector::zeros();
        TorqueTube {
            torque,
            buffer,
            len: 0,
            runs: 0,
            t0: None,
            last_t: None,
            mu: z,
            half_width: z,
        }
    }

    /// Number of recorded reference points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// How many reference points the storage holds.
    pub fn capacity(&self) -> usize {
        self.buffer.as_ref().len()
    }

    /// Moves the recorded points into `buffer` and returns the old storage, so a host with an
    /// allocator can grow the tube as it records. Refused, with `buffer` handed back, if it
    /// cannot hold the [`TorqueTube::len`] points recorded.
    pub fn replace_buffer(&mut self, mut buffer: S) -> Result<S, S> {
        let len = self.len;
        match (
            buffer.as_mut().get_mut(..len),
            self.buffer.as_ref().get(..len),
        ) {
            (Some(to), Some(from)) => to.copy_from_slice(from),
            _ => return Err(buffer),
        }
        Ok(core::mem::replace(&mut self.buffer, buffer))
    }

    /// True if nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of recorded runs.
    pub fn runs(&self) -> usize {
        self.runs
    }

    /// Starts a run (recording or monitoring): the next sample is the trajectory's start.
    /// Called during the first recording, it ends that recording as
    /// [`TorqueTube::finish_run`] would (the first run's points are the tube's times; a
    /// second run started over them widens the band).
    pub fn start_run(&mut self) {
        if self.runs == 0 && self.len > 0 {
            self.runs = 1;
        }
        self.t0 = None;
        self.last_t = None;
    }

    /// The time of a sample at `t` since the run's start, if it comes after the run's last
    /// sample (time must advance within a run, as for every monitor).
    fn run_time(&self, t: f64) -> Result<f64, SampleError> {
        let t = t - self.t0.unwrap_or(t);
        if let Some(last) = self.last_t {
            time_step(last, t)?;
        }
        Ok(t)
    }

    /// Takes a sample at `t` of run time `run_t` as the run's last.
    fn accept(&mut self, t: f64, run_t: f64) {
        self.t0.get_or_insert(t);
        self.last_t = Some(run_t);
    }

    /// The recorded points.
    fn points(&self) -> &[TubeSample<N>] {
        self.buffer.as_ref().get(..self.len).unwrap_or(&[])
    }

    /// The last point at or before `t` (the first if none): where the segment holding `t`
    /// starts. A binary search: at most log2 of the capacity steps, however far time jumps.
    fn segment(&self, t: f64) -> usize {
        self.points()
            .partition_point(|p| p.t <= t)
            .saturating_sub(1)
    }

    /// The point nearest to `t` (the later one of two as near).
    fn nearest(&self, t: f64) -> usize {
        let k = self.segment(t);
        let buf = self.points();
        match (buf.get(k), buf.get(k + 1)) {
            (Some(a), Some(b)) if (b.t - t).abs() <= (a.t - t).abs() => k + 1,
            _ => k,
        }
    }

    /// Records one sample of a reference run. The first run appends points; later runs widen
    /// the band at the nearest recorded time. Refused when the buffer is full, or when time
    /// does not advance within the run.
    pub fn record(&mut self, model: &Model<N>, s: &JointState<N>) -> Result<(), SampleError> {
        validate(model, s, self.fields())?;
        let t = self.run_time(s.t)?;
        let n = model.dof();
        if self.runs == 0 {
            if self.len >= self.capacity() {
                return Err(SampleError::BadParameter {
                    what: "torque tube buffer is full",
                });
            }
            // Points stay in time order.
            if let Some(last) = self.points().last().filter(|p| !(t > p.t)) {
                return Err(SampleError::BadTime { dt: t - last.t });
            }
            let mut p = TubeSample {
                t,
                ..Default::default()
            };
            for i in 0..n {
                let tau = s.driving_torque(self.torque, i);
                p.lower[i] = tau;
                p.upper[i] = tau;
            }
            let len = self.len;
            self.buffer.as_mut()[len] = p;
            self.len += 1;
        } else {
            if self.len == 0 {
                return Err(SampleError::BadParameter {
                    what: "torque tube is empty",
                });
            }
            let k = self.nearest(t);
            let torque = self.torque;
            let p = &mut self.buffer.as_mut()[k];
            for i in 0..n {
                let tau = s.driving_torque(torque, i);
                p.lower[i] = p.lower[i].min(tau);
                p.upper[i] = p.upper[i].max(tau);
            }
        }
        self.accept(s.t, t);
        Ok(())
    }

    /// Ends a recorded run.
    pub fn finish_run(&mut self) {
        if self.len > 0 {
            self.runs += 1;
        }
        self.start_run();
    }

    /// The band's half width at the last monitored sample (add a margin for the threshold).
    pub fn half_width(&self) -> &JointVector<N> {
        &self.half_width
    }

    /// Monitors one sample of a run: `mu = tau_ref(t) - tau`, the band's centre linearly
    /// interpolated at the time since the run's start (held past the ends). Time must advance
    /// within the run.
    pub fn step(
        &mut self,
        model: &Model<N>,
        s: &JointState<N>,
    ) -> Result<&JointVector<N>, SampleError> {
        validate(model, s, self.fields())?;
        if self.len == 0 || self.runs == 0 {
            return Err(SampleError::BadParameter {
                what: "torque tube has no recorded run",
            });
        }
        let t = self.run_time(s.t)?;
        let k = self.segment(t);
        self.accept(s.t, t);
        let buf = self.buffer.as_ref();
        let a = &buf[k];
        let (b, w) = if k + 1 < self.len && t > a.t {
            let b = &buf[k + 1];
            (b, ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0))
        } else {
            (a, 0.0)
        };
        for i in 0..model.dof() {
            let lo = a.lower[i] + w * (b.lower[i] - a.lower[i]);
            let hi = a.upper[i] + w * (b.upper[i] - a.upper[i]);
            self.mu[i] = 0.5 * (lo + hi) - s.driving_torque(self.torque, i);
            self.half_width[i] = 0.5 * (hi - lo);
        }
        Ok(&self.mu)
    }

    fn fields(&self) -> Fields {
        Fields {
            tau_m: self.torque == TorqueSource::Motor,
            tau_j: self.torque == TorqueSource::Joint,
            ..Fields::default()
        }
    }
}
