//! What the service does with one joint state, apart from the transport: sequence and time
//! bookkeeping (gaps, duplicates, reordering, restarts), input checks, the monitor step,
//! and the answer. Pure and allocation-free per sample, so every fault is unit-tested
//! without shared memory.

use collisense_core::isolation::LinkSurface;
use collisense_core::monitor::JointState;
use collisense_core::{JointVector, SampleError, Workspace};
use collisense_model::monitors::{Monitor, MonitorConfig};
use collisense_model::{LoadError, Robot};

use crate::messages::{JointStateMsg, MAX_DOF, MonitorMsg, fields, status};

/// A refused answer: no residual, wrench or point; the detection fields as they were.
fn refuse(answer: &mut MonitorMsg) {
    answer.residual = [f64::NAN; MAX_DOF];
    answer.new_collision = 0;
    answer.has_wrench = 0;
    answer.has_point = 0;
}

/// `seq` going back by more than this is a restarted publisher, not a reordered sample.
pub const REORDER_WINDOW: u64 = 64;

/// Counters since the start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Samples received.
    pub received: u64,
    /// Samples refused (any refusal status).
    pub refused: u64,
    /// Cycles missed (sequence gaps).
    pub missed: u64,
    /// Restarts seen.
    pub restarts: u64,
    /// Duplicates.
    pub duplicates: u64,
    /// Reordered samples.
    pub reordered: u64,
    /// New collisions detected.
    pub detections: u64,
}

/// One processed sample: the answer, why it was refused (for the log), and the joint state
/// the monitor took (for the recording).
#[derive(Clone, Copy, Debug)]
pub struct Answer {
    /// The message to publish.
    pub msg: MonitorMsg,
    /// The monitor's refusal, if it refused the sample.
    pub error: Option<SampleError>,
    /// The joint state the monitor stepped on, missing arrays filled in as the `fields` bits
    /// say; `None` for a refused sample.
    pub state: Option<JointState<MAX_DOF>>,
}

/// The monitor with the sequence and time bookkeeping of a stream of joint states.
pub struct Processor {
    robot: Robot<MAX_DOF>,
    ws: Workspace<MAX_DOF>,
    monitor: Monitor<MAX_DOF>,
    surfaces: Vec<LinkSurface>,
    last_seq: Option<u64>,
    /// The stamp of the last sample received in order (taken or not), for telling a publisher
    /// that counts again from a reordered sample.
    last_in_order_ns: u64,
    /// A sample whose time jumped beyond max_gap, held back until a second one confirms it.
    pending_jump_ns: Option<u64>,
    epoch_ns: u64,
    max_gap_ns: u64,
    last_answer: MonitorMsg,
    /// Counters since the start.
    pub counters: Counters,
}

impl Processor {
    /// A processor for `robot` running the monitor `config`; a jump of time longer than
    /// `max_gap_ms` (confirmed by a second sample) re-initialises the observer.
    pub fn new(
        robot: Robot<MAX_DOF>,
        config: &MonitorConfig,
        file: &str,
        max_gap_ms: f64,
    ) -> Result<Self, LoadError> {
        let monitor = Monitor::new(&robot, config, file, 0)?;
        let surfaces = robot.link_surfaces(true);
        let mut last_answer = MonitorMsg {
            dof: robot.model.dof() as u32,
            scalar: monitor.is_scalar() as u8,
            ..Default::default()
        };
        last_answer.residual = [f64::NAN; MAX_DOF];
        Ok(Processor {
            robot,
            ws: Workspace::new(),
            monitor,
            surfaces,
            last_seq: None,
            last_in_order_ns: 0,
            pending_jump_ns: None,
            epoch_ns: 0,
            max_gap_ns: (max_gap_ms * 1e6) as u64,
            last_answer,
            counters: Counters::default(),
        })
    }

    /// The robot.
    pub fn robot(&self) -> &Robot<MAX_DOF> {
        &self.robot
    }

    /// The monitor.
    pub fn monitor(&self) -> &Monitor<MAX_DOF> {
        &self.monitor
    }

    /// Clears the latched collision (the `<prefix>/reset` event).
    pub fn reset_detection(&mut self) {
        self.monitor.reset_detection();
        self.last_answer.collision = 0;
        self.last_answer.collision_joints = 0;
        self.last_answer.collision_stamp_ns = 0;
    }

    /// Forgets the stream: the next sample starts a new one (a publisher that went away).
    pub fn restart(&mut self) {
        self.last_seq = None;
    }

    /// Answers one joint state. `new_publisher` is true when the sample comes from a publisher
    /// that is to take the stream over ([`Publishers`]): it restarts the stream, unless the
    /// sample is refused, which leaves the stream as it was.
    pub fn process(&mut self, m: &JointStateMsg, new_publisher: bool) -> Answer {
        self.counters.received += 1;
        let n = self.robot.model.dof();
        let mut st = 0u32;
        let mut gap = 0u64;
        // The sequence: duplicates and reordered samples are answered but not processed; a new
        // publisher, a big step back of seq, or seq counting again while time goes on is a
        // restart. So is a jump of time beyond max_gap either way (a silence, a clock set, a
        // bad stamp), measured against the last sample the monitor took, once a second
        // sample confirms the new time: the first is held back (BAD_TIME), so one bad stamp
        // costs that sample and nothing else.
        let restart = match self.last_seq {
            None => true,
            Some(last) => {
                // The last answer is that of the last sample the monitor took.
                let jumped = m.stamp_ns.abs_diff(self.last_answer.stamp_ns) > self.max_gap_ns;
                let recounted = m.seq < last && m.stamp_ns > self.last_in_order_ns;
                let far_back = m.seq < last && last - m.seq > REORDER_WINDOW;
                if new_publisher || far_back || recounted {
                    true
                } else if m.seq == last {
                    st |= status::DUPLICATE;
                    self.counters.duplicates += 1;
                    false
                } else if m.seq < last {
                    st |= status::REORDERED;
                    self.counters.reordered += 1;
                    false
                } else if jumped {
                    let confirmed = self
                        .pending_jump_ns
                        .is_some_and(|p| m.stamp_ns > p && m.stamp_ns - p <= self.max_gap_ns);
                    if !confirmed {
                        self.pending_jump_ns = Some(m.stamp_ns);
                        st |= status::BAD_TIME;
                    }
                    confirmed
                } else {
                    gap = m.seq - last - 1;
                    false
                }
            }
        };
        // The stream as it was, for a restart that the sample's refusal undoes.
        let before = (self.last_seq, self.last_in_order_ns, self.epoch_ns);
        if restart {
            if self.last_seq.is_some() {
                st |= status::RESTARTED;
            }
            self.epoch_ns = m.stamp_ns;
        } else if gap > 0 {
            st |= status::GAP;
            self.counters.missed = self.counters.missed.saturating_add(gap);
        }
        if m.dof as usize != n {
            st |= status::WRONG_DOF;
        }
        let need = fields::Q | fields::QD;
        if m.fields & need != need || m.fields & (fields::TAU_M | fields::TAU_J) == 0 {
            st |= status::MISSING_FIELDS;
        }
        // The sequence advances with every sample received in order, valid or not: a gap
        // counts cycles that never arrived.
        if st & (status::DUPLICATE | status::REORDERED) == 0 {
            self.last_seq = Some(m.seq);
            self.last_in_order_ns = m.stamp_ns;
        }
        let mut error = None;
        let mut answer = self.last_answer;
        let mut state = None;
        if st & status::REFUSED == 0 {
            let s = self.joint_state(m, n);
            state = Some(s);
            let (robot, ws, surfaces) = (&self.robot, &mut self.ws, &self.surfaces);
            let out = if restart {
                // The observer starts again on `s`, unless the monitor refuses it.
                self.monitor.restart_step(robot, ws, &s, surfaces)
            } else {
                self.monitor.step(robot, ws, &s, surfaces)
            };
            match out {
                Ok(out) => self.fill(&mut answer, &out, n),
                Err(e) => {
                    st |= match e {
                        SampleError::NonFinite { .. } => status::NON_FINITE,
                        SampleError::OutOfRange { .. } | SampleError::Overflow { .. } => {
                            status::OUT_OF_RANGE
                        }
                        _ => status::BAD_TIME,
                    };
                    error = Some(e);
                }
            }
        }
        if restart && st & status::REFUSED != 0 {
            if before.0.is_some() {
                // A refused sample starts nothing: the stream goes on as it was.
                (self.last_seq, self.last_in_order_ns, self.epoch_ns) = before;
                st &= !status::RESTARTED;
            } else {
                // Nothing valid yet in this stream: the next sample starts it.
                self.last_seq = None;
            }
        }
        if st & status::REFUSED != 0 {
            self.counters.refused += 1;
            refuse(&mut answer);
            state = None;
        } else {
            if st & status::RESTARTED != 0 {
                self.counters.restarts += 1;
            }
            self.pending_jump_ns = None;
        }
        self.stamp(&mut answer, m, gap, st);
        if answer.new_collision != 0 {
            self.counters.detections += 1;
        }
        if st & status::REFUSED == 0 {
            self.last_answer = answer;
        }
        Answer {
            msg: answer,
            error,
            state,
        }
    }

    /// Answers a sample of a publisher a newer one replaced ([`status::REPLACED`]) without
    /// processing it or counting it in the stream's sequence.
    pub fn replaced(&mut self, m: &JointStateMsg) -> Answer {
        self.counters.received += 1;
        self.counters.refused += 1;
        let mut answer = self.last_answer;
        refuse(&mut answer);
        self.stamp(&mut answer, m, 0, status::REPLACED);
        Answer {
            msg: answer,
            error: None,
            state: None,
        }
    }

    /// The answer's sample, status and counters.
    fn stamp(&self, answer: &mut MonitorMsg, m: &JointStateMsg, gap: u64, st: u32) {
        answer.seq = m.seq;
        answer.stamp_ns = m.stamp_ns;
        answer.gap = gap;
        answer.status = st;
        answer.received = self.counters.received;
        answer.refused = self.counters.refused;
        answer.missed = self.counters.missed;
    }

    fn joint_state(&self, m: &JointStateMsg, n: usize) -> JointState<MAX_DOF> {
        let v = |a: &[f64; MAX_DOF]| {
            JointVector::<MAX_DOF>::from_fn(|i, _| if i < n { a[i] } else { 0.0 })
        };
        let has = |f: u32| m.fields & f != 0;
        let q = v(&m.q);
        let qd = v(&m.qd);
        let tau_m = if has(fields::TAU_M) {
            v(&m.tau_m)
        } else {
            v(&m.tau_j)
        };
        let tau_j = if has(fields::TAU_J) {
            v(&m.tau_j)
        } else {
            v(&m.tau_m)
        };
        JointState {
            // Seconds since the stream began: full f64 precision at any uptime.
            t: m.stamp_ns.wrapping_sub(self.epoch_ns) as i64 as f64 * 1e-9,
            q,
            qd,
            qdd: if has(fields::QDD) {
                v(&m.qdd)
            } else {
                JointVector::zeros()
            },
            theta: if has(fields::THETA) { v(&m.theta) } else { q },
            theta_dot: if has(fields::THETA_DOT) {
                v(&m.theta_dot)
            } else {
                qd
            },
            tau_m,
            tau_j,
            ..JointState::default()
        }
    }

    fn fill(
        &self,
        a: &mut MonitorMsg,
        out: &collisense_model::monitors::MonitorOutput<MAX_DOF>,
        n: usize,
    ) {
        a.dof = n as u32;
        a.scalar = out.scalar as u8;
        a.residual = [f64::NAN; MAX_DOF];
        let k = if out.scalar { 1 } else { n };
        a.residual[..k].copy_from_slice(&out.mu.as_slice()[..k]);
        let mask = |b: &[bool; MAX_DOF]| {
            b.iter()
                .take(n)
                .enumerate()
                .fold(0u32, |m, (i, &x)| m | ((x as u32) << i))
        };
        match &out.detection {
            Some(d) => {
                a.collision = d.collision as u8;
                a.new_collision = d.new_collision as u8;
                a.contact = d.contact as u8;
                a.collision_joints = mask(&d.collision_joints);
                a.contact_joints = mask(&d.contact_joints);
                // `a` starts as the last answer: a latched collision keeps its stamp on the
                // monotonic clock however often a restart has moved the stream's epoch.
                a.collision_stamp_ns = match d.collision_time {
                    Some(_) if a.collision_stamp_ns != 0 => a.collision_stamp_ns,
                    Some(t) => self.epoch_ns.wrapping_add((t * 1e9).round() as i64 as u64),
                    None => 0,
                };
            }
            None => {
                a.collision = 0;
                a.new_collision = 0;
                a.contact = 0;
                a.collision_joints = 0;
                a.contact_joints = 0;
                a.collision_stamp_ns = 0;
            }
        }
        a.has_wrench = 0;
        a.has_point = 0;
        if a.collision == 0 {
            a.contact_body = -1;
            a.consistent = 0;
            a.set_contact_link_name("");
        }
        if let Some(iso) = &out.isolation {
            a.consistent = iso.link.consistent as u8;
            match iso.link.body {
                Some(b) => {
                    a.contact_body = b as i32;
                    let name = self
                        .robot
                        .body_links
                        .get(b)
                        .map(String::as_str)
                        .unwrap_or("");
                    a.set_contact_link_name(name);
                }
                None => {
                    a.contact_body = -1;
                    a.set_contact_link_name("");
                }
            }
            if let Some(w) = &iso.wrench {
                a.has_wrench = 1;
                a.force = [w.force.x, w.force.y, w.force.z];
                a.moment = [w.moment.x, w.moment.y, w.moment.z];
            }
            if let Some(p) = &iso.push {
                a.has_point = 1;
                a.point = [p.x, p.y, p.z];
            }
        }
        // The wrench at `wrench_link`, unless isolation gave the contact link's.
        if let (Some(w), 0) = (&out.wrench, a.has_wrench) {
            a.has_wrench = 1;
            a.force = [w.force.x, w.force.y, w.force.z];
            a.moment = [w.moment.x, w.moment.y, w.moment.z];
        }
    }
}

/// Publishers a [`Publishers`] remembers as replaced.
pub const REPLACED_PUBLISHERS: usize = 8;

/// Where a sample comes from, as [`Publishers::classify`] sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// The publisher the stream follows.
    Current,
    /// A publisher not seen before (or the first one): it takes the stream over.
    New,
    /// A publisher a newer one replaced while it keeps publishing (a controller that is
    /// being restarted briefly runs twice): its sample is answered, not processed.
    Replaced,
}

/// Which publisher the stream follows: the newest whose sample the monitor took. A new
/// publisher takes the stream over with its first sample the monitor takes (a stray one whose
/// samples are all refused never does); a replaced one takes it back once its successor has
/// been silent longer than max_gap, by the samples' stamps.
#[derive(Clone, Debug)]
pub struct Publishers<Id> {
    current: Option<(Id, u64)>,
    replaced: [Option<Id>; REPLACED_PUBLISHERS],
    next: usize,
    max_gap_ns: u64,
}

impl<Id: Copy + PartialEq> Publishers<Id> {
    /// No publisher yet; `max_gap_ms` as the service's.
    pub fn new(max_gap_ms: f64) -> Self {
        Publishers {
            current: None,
            replaced: [None; REPLACED_PUBLISHERS],
            next: 0,
            max_gap_ns: (max_gap_ms * 1e6) as u64,
        }
    }

    /// Classifies a sample of publisher `id` stamped `stamp_ns`.
    pub fn classify(&self, id: Id, stamp_ns: u64) -> Source {
        match self.current {
            Some((c, _)) if c == id => Source::Current,
            Some((_, last)) => {
                let silent = stamp_ns.saturating_sub(last) > self.max_gap_ns;
                if self.replaced.contains(&Some(id)) && !silent {
                    Source::Replaced
                } else {
                    Source::New
                }
            }
            None => Source::New,
        }
    }

    /// The monitor took a sample of `id` stamped `stamp_ns`: `id` has the stream.
    pub fn took(&mut self, id: Id, stamp_ns: u64) {
        match self.current {
            Some((c, _)) if c == id => {}
            Some((c, _)) => {
                self.replaced.iter_mut().for_each(|r| {
                    if *r == Some(id) {
                        *r = None;
                    }
                });
                self.replaced[self.next] = Some(c);
                self.next = (self.next + 1) % REPLACED_PUBLISHERS;
            }
            None => {}
        }
        self.current = Some((id, stamp_ns));
    }
}
