//! The shared-memory messages: fixed size, `#[repr(C)]`, no pointers, so a C, C++ or Python
//! peer maps them byte for byte. `docs/collisense_service.h` is the same layout as a C
//! header; a test compiles it and compares every offset with these structs.
//!
//! Every field is naturally aligned and the structs have no hidden padding: explicit
//! `_reserved` fields fill the gaps, so the layout is the same under every C compiler.

use iceoryx2::prelude::ZeroCopySend;

/// Joints per message. Robots with fewer joints fill the first `dof` entries.
pub const MAX_DOF: usize = 16;
/// Bytes of the isolated link's name, NUL-terminated.
pub const LINK_NAME_LEN: usize = 48;

/// `fields` bits of [`JointStateMsg`]: which arrays the sender filled.
pub mod fields {
    /// Link position `q` (required).
    pub const Q: u32 = 1 << 0;
    /// Link velocity `qd` (required).
    pub const QD: u32 = 1 << 1;
    /// Motor position `theta` (link side). Missing: `q` is used.
    pub const THETA: u32 = 1 << 2;
    /// Motor velocity `theta_dot`. Missing: `qd` is used.
    pub const THETA_DOT: u32 = 1 << 3;
    /// Motor torque `tau_m`. Missing: `tau_j` is used.
    pub const TAU_M: u32 = 1 << 4;
    /// Joint torque `tau_J`. Missing: `tau_m` is used.
    pub const TAU_J: u32 = 1 << 5;
    /// Link acceleration `qdd` (only the direct estimation (31) with a measured qdd uses it).
    pub const QDD: u32 = 1 << 6;
    /// Every array.
    pub const ALL: u32 = Q | QD | THETA | THETA_DOT | TAU_M | TAU_J | QDD;
}

/// Service `<prefix>/joint_state`: one proprioceptive sample from the controller.
///
/// `seq` counts the controller's cycles (+1 per cycle, gaps are missed cycles); `stamp_ns`
/// is the sample's time on a monotonic clock (CLOCK_MONOTONIC) in nanoseconds: the
/// observers integrate over the real time between samples.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("collisense::JointState")]
#[repr(C)]
pub struct JointStateMsg {
    /// Cycle counter of the sender.
    pub seq: u64,
    /// Monotonic time of the sample \[ns\].
    pub stamp_ns: u64,
    /// Number of joints filled (must equal the model's).
    pub dof: u32,
    /// Which arrays are filled ([`fields`] bits).
    pub fields: u32,
    /// Link position q \[rad\].
    pub q: [f64; MAX_DOF],
    /// Link velocity qd [rad/s].
    pub qd: [f64; MAX_DOF],
    /// Link acceleration qdd [rad/s^2].
    pub qdd: [f64; MAX_DOF],
    /// Motor position theta, link side \[rad\].
    pub theta: [f64; MAX_DOF],
    /// Motor velocity [rad/s].
    pub theta_dot: [f64; MAX_DOF],
    /// Motor torque tau_m [N m].
    pub tau_m: [f64; MAX_DOF],
    /// Joint torque tau_J [N m].
    pub tau_j: [f64; MAX_DOF],
}

impl Default for JointStateMsg {
    fn default() -> Self {
        JointStateMsg {
            seq: 0,
            stamp_ns: 0,
            dof: 0,
            fields: 0,
            q: [0.0; MAX_DOF],
            qd: [0.0; MAX_DOF],
            qdd: [0.0; MAX_DOF],
            theta: [0.0; MAX_DOF],
            theta_dot: [0.0; MAX_DOF],
            tau_m: [0.0; MAX_DOF],
            tau_j: [0.0; MAX_DOF],
        }
    }
}

/// `status` bits of [`MonitorMsg`]: what happened to the answered sample (0: all well).
pub mod status {
    /// The sample was refused: a value is NaN or infinite (the observer kept its state).
    pub const NON_FINITE: u32 = 1 << 0;
    /// The sample was refused: a value is outside its physical range.
    pub const OUT_OF_RANGE: u32 = 1 << 1;
    /// The sample was refused: `dof` is not the model's joint count.
    pub const WRONG_DOF: u32 = 1 << 2;
    /// The sample was refused: its time does not advance past the previous sample's, or it
    /// jumps by more than `max_gap_ms` and no second sample has confirmed the new time yet.
    pub const BAD_TIME: u32 = 1 << 3;
    /// Cycles were missed before this sample (`gap` of them): the observer integrated over
    /// the real time since the last sample.
    pub const GAP: u32 = 1 << 4;
    /// Same `seq` as the previous sample: answered, not processed again.
    pub const DUPLICATE: u32 = 1 << 5;
    /// Older than the previous sample: answered, not processed.
    pub const REORDERED: u32 = 1 << 6;
    /// The stream started again on this sample, and the observer was re-initialised: a new
    /// publisher took over, `seq` went back while time went on, or time jumped by more than
    /// `max_gap_ms` either way since the last sample taken (a silence, a clock set) and this
    /// sample confirmed it. A refused sample starts nothing. A latched collision stays
    /// latched, with its stamp.
    pub const RESTARTED: u32 = 1 << 7;
    /// The MCAP recorder could not keep up and dropped samples (the loop never waits for it).
    pub const RECORDING_DROPPED: u32 = 1 << 8;
    /// The sample lacks a required array (`q`, `qd`, or a torque).
    pub const MISSING_FIELDS: u32 = 1 << 9;
    /// The sample comes from a publisher a newer one replaced (a controller being
    /// restarted briefly runs twice): answered, not processed.
    pub const REPLACED: u32 = 1 << 10;
    /// The answer is not a fresh estimate (any of the refusals above): its residual is NaN,
    /// `has_wrench` and `has_point` are 0, and its detection fields are the last good
    /// answer's.
    pub const REFUSED: u32 = NON_FINITE
        | OUT_OF_RANGE
        | WRONG_DOF
        | BAD_TIME
        | DUPLICATE
        | REORDERED
        | MISSING_FIELDS
        | REPLACED;

    /// Names of the set bits, for logs.
    pub fn names(s: u32) -> Vec<&'static str> {
        const ALL: [(u32, &str); 11] = [
            (NON_FINITE, "non_finite"),
            (OUT_OF_RANGE, "out_of_range"),
            (WRONG_DOF, "wrong_dof"),
            (BAD_TIME, "bad_time"),
            (GAP, "gap"),
            (DUPLICATE, "duplicate"),
            (REORDERED, "reordered"),
            (RESTARTED, "restarted"),
            (RECORDING_DROPPED, "recording_dropped"),
            (MISSING_FIELDS, "missing_fields"),
            (REPLACED, "replaced"),
        ];
        ALL.iter()
            .filter(|(b, _)| s & b != 0)
            .map(|(_, n)| *n)
            .collect()
    }
}

/// Service `<prefix>/monitor`: the answer to one joint state.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("collisense::MonitorOutput")]
#[repr(C)]
pub struct MonitorMsg {
    /// `seq` of the answered joint state.
    pub seq: u64,
    /// `stamp_ns` of the answered joint state.
    pub stamp_ns: u64,
    /// Monotonic time the answer was sent \[ns\].
    pub sent_ns: u64,
    /// Time of the first threshold crossing of the latched collision \[ns\], 0 if none.
    pub collision_stamp_ns: u64,
    /// Cycles missed right before this sample.
    pub gap: u64,
    /// Samples received since the service started.
    pub received: u64,
    /// Samples refused since the service started.
    pub refused: u64,
    /// Cycles missed since the service started.
    pub missed: u64,
    /// What happened to this sample ([`status`] bits).
    pub status: u32,
    /// Joints in `residual` (the model's).
    pub dof: u32,
    /// Bit i: joint i crossed its collision threshold since the latch.
    pub collision_joints: u32,
    /// Bit i: joint i is above its contact level now.
    pub contact_joints: u32,
    /// 1 while a collision is latched.
    pub collision: u8,
    /// 1 on the sample that detected it (the event fires with it).
    pub new_collision: u8,
    /// 1 while some joint is above its contact level.
    pub contact: u8,
    /// 1 if the flagged joints are consistent with one contact link (58).
    pub consistent: u8,
    /// 1 if `force`/`moment` hold an estimate.
    pub has_wrench: u8,
    /// 1 if `point` holds a contact point candidate.
    pub has_point: u8,
    /// 1 for scalar methods (energy observers): only `residual[0]` is meaningful.
    pub scalar: u8,
    /// Padding (zero).
    pub _reserved0: u8,
    /// Index of the isolated contact link among the moving bodies (0 = first joint's
    /// child), -1 if none.
    pub contact_body: i32,
    /// Padding (zero).
    pub _reserved1: u32,
    /// The monitoring signal mu (N m, or W for energy observers); NaN on a refused sample.
    pub residual: [f64; MAX_DOF],
    /// Estimated contact force (world) \[N\].
    pub force: [f64; 3],
    /// Estimated moment at the link frame (world-aligned) [N m].
    pub moment: [f64; 3],
    /// Contact point candidate (where the force pushes the link surface, world) \[m\].
    pub point: [f64; 3],
    /// Name of the isolated link (URDF), NUL-terminated.
    pub contact_link: [u8; LINK_NAME_LEN],
}

impl Default for MonitorMsg {
    fn default() -> Self {
        MonitorMsg {
            seq: 0,
            stamp_ns: 0,
            sent_ns: 0,
            collision_stamp_ns: 0,
            gap: 0,
            received: 0,
            refused: 0,
            missed: 0,
            status: 0,
            dof: 0,
            collision_joints: 0,
            contact_joints: 0,
            collision: 0,
            new_collision: 0,
            contact: 0,
            consistent: 0,
            has_wrench: 0,
            has_point: 0,
            scalar: 0,
            _reserved0: 0,
            contact_body: -1,
            _reserved1: 0,
            residual: [0.0; MAX_DOF],
            force: [0.0; 3],
            moment: [0.0; 3],
            point: [0.0; 3],
            contact_link: [0; LINK_NAME_LEN],
        }
    }
}

impl MonitorMsg {
    /// The isolated link's name ("" if none).
    pub fn contact_link_name(&self) -> &str {
        let end = self
            .contact_link
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(LINK_NAME_LEN);
        core::str::from_utf8(&self.contact_link[..end]).unwrap_or("")
    }

    /// Sets the link name (cut to fit, at a character boundary).
    pub fn set_contact_link_name(&mut self, name: &str) {
        self.contact_link = [0; LINK_NAME_LEN];
        let mut end = name.len().min(LINK_NAME_LEN - 1);
        while !name.is_char_boundary(end) {
            end -= 1;
        }
        self.contact_link[..end].copy_from_slice(&name.as_bytes()[..end]);
    }
}

/// Event ids on `<prefix>/detection`.
pub mod event {
    /// A new collision was detected: read the latest `<prefix>/monitor` sample for details.
    pub const COLLISION: usize = 1;
}
