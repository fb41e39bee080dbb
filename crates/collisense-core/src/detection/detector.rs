use crate::model::JointVector;

/// One flag per joint.
pub type JointMask<const N: usize> = [bool; N];

/// Detection thresholds that may depend on the motion: base levels for steady motion,
/// another set while accelerating (any `|qdd_i|` above its level), and a term that grows
/// with joint speed, `level_i + speed_gain_i |qd_i|`. Two levels as Franka has them: a lower
/// one that flags contact and an upper one that flags a collision.
#[derive(Clone, Debug, PartialEq)]
pub struct ThresholdPolicy<const N: usize> {
    /// Lower (contact) level for steady motion (54).
    pub contact: JointVector<N>,
    /// Upper (collision) level for steady motion (54).
    pub collision: JointVector<N>,
    /// `(contact, collision)` levels used while accelerating, if any.
    pub accelerating: Option<(JointVector<N>, JointVector<N>)>,
    /// `|qdd_i|` above which the robot counts as accelerating.
    pub acceleration_level: JointVector<N>,
    /// Added to both levels per unit joint speed [N m s/rad].
    pub speed_gain: JointVector<N>,
}

impl<const N: usize> ThresholdPolicy<N> {
    /// Constant symmetric thresholds (54), the same for both levels.
    pub fn constant(threshold: JointVector<N>) -> Self {
        Self::two_level(threshold, threshold)
    }

    /// Constant contact and collision levels.
    pub fn two_level(contact: JointVector<N>, collision: JointVector<N>) -> Self {
        ThresholdPolicy {
            contact,
            collision,
            accelerating: None,
            acceleration_level: JointVector::from_element(f64::INFINITY),
            speed_gain: JointVector::zeros(),
        }
    }

    /// The `(contact, collision)` levels for the current `qd` and `qdd`.
    pub fn levels(
        &self,
        n: usize,
        qd: &JointVector<N>,
        qdd: &JointVector<N>,
    ) -> (JointVector<N>, JointVector<N>) {
        let n = n.min(N);
        let accelerating = (0..n).any(|i| qdd[i].abs() > self.acceleration_level[i]);
        let (mut lo, mut hi) = match (&self.accelerating, accelerating) {
            (Some((lo, hi)), true) => (*lo, *hi),
            _ => (self.contact, self.collision),
        };
        for i in 0..n {
            // Only a speed-dependent level reads qd: 0 * inf would make it nan.
            if self.speed_gain[i] != 0.0 {
                let extra = self.speed_gain[i] * qd[i].abs();
                lo[i] += extra;
                hi[i] += extra;
            }
        }
        (lo, hi)
    }
}

/// The state of a [`Detector`] after a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection<const N: usize> {
    /// Some joint is above its contact level now.
    pub contact: bool,
    /// Joints above their contact level now.
    pub contact_joints: JointMask<N>,
    /// Time the current contact episode began.
    pub contact_since: Option<f64>,
    /// A collision was detected and is latched until [`Detector::reset`].
    pub collision: bool,
    /// The collision was detected at this step (rising edge).
    pub new_collision: bool,
    /// Joints that crossed the collision level since the latch.
    pub collision_joints: JointMask<N>,
    /// Time of the first crossing that set the latch.
    pub collision_time: Option<f64>,
    /// Levels used at this step.
    pub contact_level: JointVector<N>,
    /// Levels used at this step.
    pub collision_level: JointVector<N>,
}

impl<const N: usize> Default for Detection<N> {
    fn default() -> Self {
        Detection {
            contact: false,
            contact_joints: [false; N],
            contact_since: None,
            collision: false,
            new_collision: false,
            collision_joints: [false; N],
            collision_time: None,
            contact_level: JointVector::zeros(),
            collision_level: JointVector::zeros(),
        }
    }
}

/// Two-level collision detection with debounce and latch (IV-A): `cd(mu)` (54) on the
/// collision level, TRUE after `debounce` consecutive samples above it on some joint, then
/// held until reset, with the time of first crossing and the joints that crossed.
#[derive(Clone, Debug)]
pub struct Detector<const N: usize> {
    n: usize,
    policy: ThresholdPolicy<N>,
    debounce: u32,
    above: [u32; N],
    first_above: [f64; N],
    state: Detection<N>,
}

impl<const N: usize> Detector<N> {
    /// A detector for `n` joints; `debounce >= 1` consecutive samples confirm a collision.
    pub fn new(n: usize, policy: ThresholdPolicy<N>, debounce: u32) -> Self {
        Detector {
            n: n.min(N),
            policy,
            debounce: debounce.max(1),
            above: [0; N],
            first_above: [0.0; N],
            state: Detection::default(),
        }
    }

    /// The threshold policy.
    pub fn policy(&self) -> &ThresholdPolicy<N> {
        &self.policy
    }

    /// Clears the latch and every counter.
    pub fn reset(&mut self) {
        self.above = [0; N];
        self.state = Detection::default();
    }

    /// The last state.
    pub fn state(&self) -> &Detection<N> {
        &self.state
    }

    /// One sample of the monitoring signal `mu` at time `t` with the robot's `qd` and `qdd`
    /// (used by motion-dependent thresholds; pass zeros otherwise). Non-finite `mu` entries
    /// count as crossings: a broken signal must not hide a collision.
    pub fn step(
        &mut self,
        t: f64,
        mu: &JointVector<N>,
        qd: &JointVector<N>,
        qdd: &JointVector<N>,
    ) -> &Detection<N> {
        let n = self.n;
        let (lo, hi) = self.policy.levels(n, qd, qdd);
        let st = &mut self.state;
        st.new_collision = false;
        st.contact = false;
        for i in 0..n {
            let m = mu[i].abs();
            let c = !(m <= lo[i]);
            st.contact_joints[i] = c;
            st.contact |= c;
            if !(m <= hi[i]) {
                if self.above[i] == 0 {
                    self.first_above[i] = t;
                }
                self.above[i] = self.above[i].saturating_add(1);
            } else {
                self.above[i] = 0;
            }
        }
        st.contact_since = if st.contact {
            st.contact_since.or(Some(t))
        } else {
            None
        };
        let mut first: Option<f64> = None;
        for i in 0..n {
            if self.above[i] >= self.debounce {
                st.collision_joints[i] = true;
                if !st.collision {
                    first = Some(
                        first.map_or(self.first_above[i], |f: f64| f.min(self.first_above[i])),
                    );
                }
            }
        }
        if let (false, Some(t0)) = (st.collision, first) {
            st.collision = true;
            st.new_collision = true;
            st.collision_time = Some(t0);
        }
        st.contact_level = lo;
        st.collision_level = hi;
        &self.state
    }
}
