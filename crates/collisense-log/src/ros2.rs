//! ROS 2 messages in CDR (little endian), for files that ROS 2 tools read and for replaying
//! files from other writers: `sensor_msgs/msg/JointState` and `geometry_msgs/msg/WrenchStamped`.

/// `ros2msg` schema text of sensor_msgs/msg/JointState.
pub const JOINT_STATE_SCHEMA: &str = "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n================================================================================\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

/// `ros2msg` schema text of geometry_msgs/msg/WrenchStamped.
pub const WRENCH_STAMPED_SCHEMA: &str = "std_msgs/Header header\nWrench wrench\n================================================================================\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n================================================================================\nMSG: geometry_msgs/Wrench\nVector3 force\nVector3 torque\n================================================================================\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";

struct Out {
    buf: Vec<u8>,
}

impl Out {
    fn new() -> Self {
        // Encapsulation header: CDR little endian.
        Out {
            buf: vec![0x00, 0x01, 0x00, 0x00],
        }
    }
    fn align(&mut self, n: usize) {
        while (self.buf.len() - 4) % n != 0 {
            self.buf.push(0);
        }
    }
    fn u32(&mut self, x: u32) {
        self.align(4);
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    fn i32(&mut self, x: i32) {
        self.align(4);
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    fn f64(&mut self, x: f64) {
        self.align(8);
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    fn f64s(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        for &x in v {
            self.f64(x);
        }
    }
}

fn header(o: &mut Out, t: f64, frame: &str) {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    o.i32((ns / 1_000_000_000) as i32);
    o.u32((ns % 1_000_000_000) as u32);
    o.string(frame);
}

/// CDR of a sensor_msgs/JointState.
pub fn encode_joint_state(
    t: f64,
    names: &[String],
    position: &[f64],
    velocity: &[f64],
    effort: &[f64],
) -> Vec<u8> {
    let mut o = Out::new();
    header(&mut o, t, "");
    o.u32(names.len() as u32);
    for n in names {
        o.string(n);
    }
    o.f64s(position);
    o.f64s(velocity);
    o.f64s(effort);
    o.buf
}

/// CDR of a geometry_msgs/WrenchStamped.
pub fn encode_wrench_stamped(t: f64, frame: &str, force: [f64; 3], torque: [f64; 3]) -> Vec<u8> {
    let mut o = Out::new();
    header(&mut o, t, frame);
    for x in force.iter().chain(torque.iter()) {
        o.f64(*x);
    }
    o.buf
}

/// A decoded sensor_msgs/JointState.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosJointState {
    /// Header stamp \[s\].
    pub t: f64,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions.
    pub position: Vec<f64>,
    /// Velocities.
    pub velocity: Vec<f64>,
    /// Efforts.
    pub effort: Vec<f64>,
}

struct In<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl In<'_> {
    fn align(&mut self, n: usize) {
        while (self.pos - 4) % n != 0 {
            self.pos += 1;
        }
    }
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let end = self.pos.checked_add(n).ok_or("overflow")?;
        let s = self
            .buf
            .get(self.pos..end)
            .ok_or_else(|| format!("truncated at byte {}", self.pos))?;
        self.pos = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, String> {
        self.align(4);
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn f64(&mut self) -> Result<f64, String> {
        self.align(8);
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }
    fn string(&mut self) -> Result<String, String> {
        let n = self.u32()? as usize;
        if n > self.buf.len() {
            return Err("string length beyond the message".into());
        }
        let b = self.take(n)?;
        Ok(String::from_utf8_lossy(b.strip_suffix(&[0]).unwrap_or(b)).into_owned())
    }
    fn f64s(&mut self) -> Result<Vec<f64>, String> {
        let mut v = Vec::new();
        self.f64s_into(&mut v)?;
        Ok(v)
    }
    /// A float64 sequence into `v` (cleared first).
    fn f64s_into(&mut self, v: &mut Vec<f64>) -> Result<(), String> {
        let n = self.u32()? as usize;
        v.clear();
        if n == 0 {
            return Ok(());
        }
        self.align(8);
        let b = self
            .take(n.checked_mul(8).ok_or("array length beyond the message")?)
            .map_err(|_| "array length beyond the message".to_owned())?;
        v.extend(
            b.chunks_exact(8)
                .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]])),
        );
        Ok(())
    }
}

/// Decodes a CDR sensor_msgs/JointState (little-endian encapsulation only).
pub fn decode_joint_state(buf: &[u8]) -> Result<RosJointState, String> {
    if buf.len() < 4 || buf[1] != 0x01 {
        return Err("not little-endian CDR".into());
    }
    let mut i = In { buf, pos: 4 };
    let sec = i.u32()? as i32;
    let nsec = i.u32()?;
    let _frame = i.string()?;
    let n = i.u32()? as usize;
    if n > buf.len() {
        return Err("name count beyond the message".into());
    }
    let name = (0..n).map(|_| i.string()).collect::<Result<Vec<_>, _>>()?;
    Ok(RosJointState {
        t: sec as f64 + nsec as f64 * 1e-9,
        name,
        position: i.f64s()?,
        velocity: i.f64s()?,
        effort: i.f64s()?,
    })
}

/// `ros2msg` schema text of `collisense_msgs/msg/JointState`: the `/joint_state` sample in
/// CDR, for recordings asked for it ([`crate::JointStateEncoding::Cdr`]). Foxglove and ROS 2
/// tools decode it from this text; it is about half the size of the JSON and reads about
/// twenty times faster. `t` is NaN where the sample time is unknown.
pub const COLLISENSE_JOINT_STATE_SCHEMA: &str = "builtin_interfaces/Time timestamp\nfloat64 t\nfloat64[] q\nfloat64[] qd\nfloat64[] theta\nfloat64[] theta_dot\nfloat64[] tau_m\nfloat64[] tau_j\n================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

/// Schema name of [`COLLISENSE_JOINT_STATE_SCHEMA`].
pub const COLLISENSE_JOINT_STATE: &str = "collisense_msgs/msg/JointState";

/// CDR of a joint state as `collisense_msgs/msg/JointState`.
pub fn encode_collisense_joint_state(m: &crate::JointStateMsg) -> Vec<u8> {
    let mut o = Out::new();
    // The stamp's seconds keep their bits through ROS's int32.
    o.i32(m.timestamp.sec as i32);
    o.u32(m.timestamp.nsec);
    o.f64(m.t.unwrap_or(f64::NAN));
    for v in m.arrays() {
        o.f64s(v);
    }
    o.buf
}

/// Decodes a CDR `collisense_msgs/msg/JointState` (little-endian encapsulation only).
pub fn decode_collisense_joint_state(buf: &[u8]) -> Result<crate::JointStateMsg, String> {
    let mut m = crate::JointStateMsg::default();
    decode_collisense_joint_state_into(buf, &mut m)?;
    Ok(m)
}

/// [`decode_collisense_joint_state`] into `m`, reusing its vectors.
pub fn decode_collisense_joint_state_into(
    buf: &[u8],
    m: &mut crate::JointStateMsg,
) -> Result<(), String> {
    if buf.len() < 4 || buf[1] != 0x01 {
        return Err("not little-endian CDR".into());
    }
    let mut i = In { buf, pos: 4 };
    let sec = i.u32()?;
    let nsec = i.u32()?;
    let t = i.f64()?;
    m.timestamp = crate::Stamp { sec, nsec };
    m.t = (!t.is_nan()).then_some(t);
    for v in m.arrays_mut() {
        i.f64s_into(v)?;
    }
    if i.pos != buf.len() {
        return Err(format!("{} bytes after the message", buf.len() - i.pos));
    }
    Ok(())
}
