//! Recording and reading back: every message kind survives bit for bit under every
//! compression, non-finite numbers stay readable, ROS 2 CDR round-trips and decodes files
//! from other writers, a file cut anywhere reads without panicking (flagged truncated), and
//! errors name the file, the channel and the message index.

use std::io::Cursor;

use collisense_log::ros2::{decode_joint_state, encode_joint_state, encode_wrench_stamped};
use collisense_log::*;

fn names(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("joint_{i}")).collect()
}

/// A small deterministic generator (no extra dependency).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn vec(&mut self, n: usize, scale: f64) -> Vec<f64> {
        (0..n).map(|_| scale * self.next()).collect()
    }
    fn v3(&mut self) -> [f64; 3] {
        [self.next(), self.next(), self.next()]
    }
}

fn joint_state(k: usize, n: usize, g: &mut Lcg) -> JointStateMsg {
    let t = 0.25 + k as f64 * 1e-3;
    JointStateMsg {
        timestamp: Stamp::from_secs(t),
        t: Some(t),
        q: g.vec(n, 3.0),
        qd: g.vec(n, 2.0),
        theta: g.vec(n, 3.0),
        theta_dot: g.vec(n, 2.0),
        tau_m: g.vec(n, 100.0),
        tau_j: g.vec(n, 100.0),
    }
}

fn monitor(k: usize, n: usize, g: &mut Lcg) -> MonitorMsg {
    let t = 0.25 + k as f64 * 1e-3;
    MonitorMsg {
        timestamp: Stamp::from_secs(t),
        residual: g.vec(n, 10.0),
        contact: k % 3 == 0,
        collision: k > 5,
        collision_joints: (0..n).map(|i| (i + k) % 2 == 0).collect(),
        collision_time: (k > 5).then_some(0.256),
        contact_link: (k > 5).then(|| "link_4".to_owned()),
        consistent: k % 2 == 0,
        wrench: (k > 5).then(|| WrenchMsg {
            link: "link_4".into(),
            force: g.v3(),
            moment: g.v3(),
            force_bound: g.v3(),
            moment_bound: g.v3(),
            rank: 3,
            condition: 12.5,
        }),
        push: (k > 5).then(|| g.v3()),
        pull: (k > 6).then(|| g.v3()),
    }
}

fn ground_truth(k: usize, n: usize, g: &mut Lcg) -> GroundTruthMsg {
    GroundTruthMsg {
        timestamp: Stamp::from_secs(0.25 + k as f64 * 1e-3),
        tau_ext: g.vec(n, 10.0),
        q: g.vec(n, 3.0),
        qd: g.vec(n, 2.0),
        contacts: if k % 4 == 0 {
            vec![ContactMsg {
                link: "link_4".into(),
                point: g.v3(),
                force: g.v3(),
            }]
        } else {
            vec![]
        },
    }
}

struct Written {
    bytes: Vec<u8>,
    js: Vec<JointStateMsg>,
    mons: Vec<MonitorMsg>,
    gt: Vec<GroundTruthMsg>,
    ev: Vec<EventMsg>,
}

fn write(n: usize, samples: usize, options: &RecordOptions) -> Written {
    let mut g = Lcg(42);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("w.mcap");
    let mut rec = Recorder::create(&path, &names(n), options).unwrap();
    let (mut js, mut mons, mut gt, mut ev) = (vec![], vec![], vec![], vec![]);
    for k in 0..samples {
        let a = joint_state(k, n, &mut g);
        let b = monitor(k, n, &mut g);
        let c = ground_truth(k, n, &mut g);
        rec.joint_state(&a).unwrap();
        rec.monitor("mo", &b).unwrap();
        rec.ground_truth(&c).unwrap();
        if k == 6 {
            let e = EventMsg {
                timestamp: b.timestamp,
                kind: "collision".into(),
                monitor: Some("mo".into()),
                text: "joints 2, 4".into(),
            };
            rec.event(&e).unwrap();
            ev.push(e);
        }
        js.push(a);
        mons.push(b);
        gt.push(c);
    }
    rec.finish().unwrap();
    Written {
        bytes: std::fs::read(&path).unwrap(),
        js,
        mons,
        gt,
        ev,
    }
}

/// A file from another writer: one channel `topic` of schema `(name, encoding, text)` and
/// message encoding `encoding`, holding `messages` as `(log time [ns], data)`.
fn foreign_file(
    path: &std::path::Path,
    options: mcap::WriteOptions,
    topic: &str,
    (name, schema_encoding, text): (&str, &str, &[u8]),
    encoding: &str,
    messages: &[(u64, Vec<u8>)],
) {
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = options.create(f).unwrap();
    let s = w.add_schema(name, schema_encoding, text).unwrap();
    let c = w
        .add_channel(s, topic, encoding, &Default::default())
        .unwrap();
    for (k, (t, data)) in messages.iter().enumerate() {
        let h = mcap::records::MessageHeader {
            channel_id: c,
            sequence: k as u32,
            log_time: *t,
            publish_time: *t,
        };
        w.write_to_known_channel(&h, data).unwrap();
    }
    w.finish().unwrap();
}

/// A ROS 2 bag: `sensor_msgs/msg/JointState` CDR messages (log time, data) on `topic`.
fn ros_bag(path: &std::path::Path, topic: &str, messages: &[(u64, Vec<u8>)]) {
    foreign_file(
        path,
        mcap::WriteOptions::new(),
        topic,
        (
            "sensor_msgs/msg/JointState",
            "ros2msg",
            ros2::JOINT_STATE_SCHEMA.as_bytes(),
        ),
        "cdr",
        messages,
    );
}

#[test]
fn a_recorder_writes_to_any_seekable_writer() {
    let mut g = Lcg(1);
    let mut rec = Recorder::new(
        Cursor::new(Vec::new()),
        "mem",
        &names(2),
        &RecordOptions::default(),
    )
    .unwrap();
    rec.joint_state(&joint_state(0, 2, &mut g)).unwrap();
    rec.finish().unwrap();
}

#[test]
fn every_message_kind_round_trips_exactly_under_every_compression() {
    for compression in [Compression::Zstd, Compression::Lz4, Compression::None] {
        for (ros2, joint_state_encoding) in [
            (false, JointStateEncoding::Json),
            (true, JointStateEncoding::Json),
            (false, JointStateEncoding::Cdr),
        ] {
            let w = write(
                7,
                300,
                &RecordOptions {
                    compression,
                    ros2,
                    robot: None,
                    joint_state_encoding,
                },
            );
            let r = read_bytes(&w.bytes, "w.mcap").unwrap();
            assert!(!r.truncated);
            assert_eq!(r.joint_names, names(7));
            assert_eq!(r.joint_states, w.js, "{compression:?} ros2={ros2}");
            assert_eq!(r.monitors["mo"], w.mons);
            assert_eq!(r.ground_truth, w.gt);
            assert_eq!(r.events, w.ev);
            let topics: Vec<&str> = r.channels.iter().map(|(t, _)| t.as_str()).collect();
            for t in [JOINT_STATE, GROUND_TRUTH, EVENTS, "/monitor/mo"] {
                assert!(topics.contains(&t), "{t} in {topics:?}");
            }
            assert_eq!(topics.contains(&ROS2_JOINT_STATES), ros2);
            assert_eq!(topics.contains(&"/wrench/mo"), ros2);
        }
    }
}

#[test]
fn exact_sample_time_survives_where_the_stamp_rounds() {
    let w = write(3, 50, &RecordOptions::default());
    let r = read_bytes(&w.bytes, "w.mcap").unwrap();
    for (a, b) in r.joint_states.iter().zip(&w.js) {
        assert_eq!(a.time().to_bits(), b.t.unwrap().to_bits());
    }
    // the stamp alone is within half a nanosecond
    for m in &r.joint_states {
        assert!((m.timestamp.secs() - m.time()).abs() <= 0.6e-9);
    }
}

#[test]
fn floats_round_trip_bit_for_bit_and_non_finite_reads_back_as_nan() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.mcap");
    let hard = vec![
        0.1 + 0.2,
        1e-310,
        f64::MAX,
        -f64::MIN_POSITIVE,
        1.0 / 3.0,
        -0.0,
        123_456_789.123_456_79,
    ];
    let n = hard.len();
    let mut rec = Recorder::create(&path, &names(n), &RecordOptions::default()).unwrap();
    let mut js = JointStateMsg {
        timestamp: Stamp::from_secs(1.0),
        t: Some(1.0),
        ..Default::default()
    };
    js.q = hard.clone();
    js.qd = vec![
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        1.0,
        2.0,
        3.0,
    ];
    js.theta = hard.clone();
    js.theta_dot = hard.clone();
    js.tau_m = hard.clone();
    js.tau_j = hard.clone();
    rec.joint_state(&js).unwrap();
    let mon = MonitorMsg {
        timestamp: Stamp::from_secs(1.0),
        residual: vec![f64::NAN; n],
        wrench: Some(WrenchMsg {
            condition: f64::INFINITY,
            force: [f64::NAN, 1.0, 2.0],
            ..Default::default()
        }),
        push: Some([f64::NAN, 0.0, 1.0]),
        ..Default::default()
    };
    rec.monitor("nan", &mon).unwrap();
    rec.finish().unwrap();
    let r = read(&path).unwrap();
    let got = &r.joint_states[0];
    for (a, b) in got.q.iter().zip(&hard) {
        assert_eq!(a.to_bits(), b.to_bits(), "{b:e}");
    }
    assert!(got.qd[0].is_nan() && got.qd[1].is_nan() && got.qd[2].is_nan());
    assert_eq!(&got.qd[3..], &[0.0, 1.0, 2.0, 3.0]);
    let m = &r.monitors["nan"][0];
    assert!(m.residual.iter().all(|x| x.is_nan()));
    let w = m.wrench.as_ref().unwrap();
    assert!(w.condition.is_nan() && w.force[0].is_nan() && w.force[1] == 1.0);
    assert!(m.push.unwrap()[0].is_nan());
}

#[test]
fn every_schema_is_json_and_names_its_message() {
    for (s, title) in [
        (joint_state_schema(), "collisense.JointState"),
        (monitor_schema(), "collisense.Monitor"),
        (ground_truth_schema(), "collisense.GroundTruth"),
        (event_schema(), "collisense.Event"),
    ] {
        let v: serde_json::Value =
            serde_json::from_str(&s).unwrap_or_else(|e| panic!("{title}: {e}\n{s}"));
        assert_eq!(v["title"], title);
        assert_eq!(v["type"], "object");
    }
}

#[test]
fn ros2_joint_state_cdr_round_trips_with_any_name_lengths() {
    // names of every length mod 4 exercise the CDR alignment
    let names: Vec<String> = ["a", "bb", "ccc", "dddd", "eeeee", "ffffff", "ggggggg"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut g = Lcg(7);
    for n in 0..=names.len() {
        let (p, v, e) = (g.vec(n, 2.0), g.vec(n, 1.0), g.vec(n, 50.0));
        let t = 1_700_000_000.123_456_8;
        let buf = encode_joint_state(t, &names[..n], &p, &v, &e);
        let m = decode_joint_state(&buf).unwrap();
        assert_eq!(m.name, names[..n]);
        assert_eq!((m.position, m.velocity, m.effort), (p, v, e));
        assert!((m.t - t).abs() < 1e-6, "{} vs {t}", m.t);
    }
    // empty velocity/effort arrays (allowed by the message) decode as empty
    let buf = encode_joint_state(2.5, &names[..2], &[1.0, 2.0], &[], &[]);
    let m = decode_joint_state(&buf).unwrap();
    assert_eq!(
        (m.t, m.position.len(), m.velocity.len(), m.effort.len()),
        (2.5, 2, 0, 0)
    );
}

#[test]
fn ros2_decoder_never_panics_on_garbage_and_cut_messages() {
    let buf = encode_joint_state(3.0, &names(7), &[0.5; 7], &[0.1; 7], &[2.0; 7]);
    for cut in 0..buf.len() {
        assert!(
            decode_joint_state(&buf[..cut]).is_err(),
            "cut at {cut} decoded"
        );
    }
    let mut g = Lcg(99);
    for len in 0..300 {
        let mut junk: Vec<u8> = (0..len).map(|_| ((g.next() + 1.0) * 127.0) as u8).collect();
        if junk.len() > 1 {
            junk[1] = 1; // claim little-endian CDR to get past the header check
        }
        let _ = decode_joint_state(&junk);
    }
    // huge counts in the message do not allocate gigabytes
    let mut big = buf.clone();
    let count_at: usize = 4 + 8 + 4 + 1; // header stamp, empty frame_id string (len 1, "\0")
    let count_at = count_at.div_ceil(4) * 4;
    big[count_at..count_at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(decode_joint_state(&big).is_err());
    // a wrench encodes to a header and six aligned doubles
    let w = encode_wrench_stamped(1.0, "link_4", [1.0, 2.0, 3.0], [4.0, 5.0, 6.0]);
    assert_eq!(&w[w.len() - 8..], &6.0f64.to_le_bytes());
}

#[test]
fn the_robot_travels_with_the_recording_even_when_it_is_cut() {
    let robot = RobotSource {
        name: "/robots/arm.urdf".into(),
        urdf: "<robot name=\"arm\"><link name=\"base\"/></robot>".into(),
        profile: Some("[joints.j1]\nstiffness = 1.0\n".into()),
        scenario: Some("name = \"s\"\nrigid = true\n".into()),
    };
    let w = write(
        7,
        400,
        &RecordOptions {
            robot: Some(robot.clone()),
            ..Default::default()
        },
    );
    assert_eq!(
        read_bytes(&w.bytes, "w.mcap").unwrap().robot,
        Some(robot.clone())
    );
    // Half a file (no summary, no footer) still has the channel record before the messages.
    let cut = read_bytes(&w.bytes[..w.bytes.len() / 2], "cut.mcap").unwrap();
    assert!(cut.truncated && !cut.joint_states.is_empty());
    assert_eq!(cut.robot, Some(robot));
    // Without one, none.
    let w = write(7, 10, &RecordOptions::default());
    assert_eq!(read_bytes(&w.bytes, "w.mcap").unwrap().robot, None);
}

#[test]
fn a_file_cut_anywhere_reads_its_prefix_without_panicking() {
    let w = write(7, 400, &RecordOptions::default());
    let full = read_bytes(&w.bytes, "w.mcap").unwrap();
    let step = (w.bytes.len() / 97).max(1);
    let mut seen_partial = false;
    for cut in (0..w.bytes.len()).step_by(step) {
        match read_bytes(&w.bytes[..cut], "cut.mcap") {
            Ok(r) => {
                assert!(r.truncated, "cut at {cut} of {} not flagged", w.bytes.len());
                assert!(r.joint_states.len() <= full.joint_states.len());
                assert_eq!(
                    r.joint_states[..],
                    full.joint_states[..r.joint_states.len()]
                );
                seen_partial |= !r.joint_states.is_empty();
            }
            Err(e) => {
                let s = e.to_string();
                assert!(s.contains("cut.mcap"), "{s}");
            }
        }
    }
    assert!(
        seen_partial || w.bytes.len() < 4096,
        "no cut kept any message"
    );
}

#[test]
fn flushed_chunks_survive_a_killed_recorder() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    let mut g = Lcg(5);
    let mut rec = Recorder::create(&path, &names(7), &RecordOptions::default()).unwrap();
    let mut sent = Vec::new();
    for k in 0..500 {
        let m = joint_state(k, 7, &mut g);
        rec.joint_state(&m).unwrap();
        sent.push(m);
    }
    rec.flush().unwrap();
    // the process dies here: no finish, no drop; the file holds what was flushed
    let bytes = std::fs::read(&path).unwrap();
    std::mem::forget(rec);
    let r = read_bytes(&bytes, "killed.mcap").unwrap();
    assert!(r.truncated);
    assert_eq!(r.joint_states, sent);
}

#[test]
fn errors_name_the_file_the_channel_and_the_index() {
    let dir = tempfile::tempdir().unwrap();
    // time going back on a channel
    let path = dir.path().join("back.mcap");
    let mut rec = Recorder::create(&path, &names(2), &RecordOptions::default()).unwrap();
    for (k, t) in [0.0, 0.001, 0.002, 0.0015].iter().enumerate() {
        let m = JointStateMsg {
            timestamp: Stamp::from_secs(*t),
            t: Some(*t),
            q: vec![k as f64; 2],
            qd: vec![0.0; 2],
            theta: vec![0.0; 2],
            theta_dot: vec![0.0; 2],
            tau_m: vec![0.0; 2],
            tau_j: vec![0.0; 2],
        };
        rec.joint_state(&m).unwrap();
    }
    rec.finish().unwrap();
    let e = read(&path).unwrap_err().to_string();
    assert!(
        e.contains("back.mcap")
            && e.contains("/joint_state")
            && e.contains("message 3")
            && e.contains("time goes back"),
        "{e}"
    );

    // a message that is not what its channel says
    let path = dir.path().join("schema.mcap");
    let good = serde_json::to_vec(&JointStateMsg {
        q: vec![0.0],
        qd: vec![0.0],
        theta: vec![0.0],
        theta_dot: vec![0.0],
        tau_m: vec![0.0],
        tau_j: vec![0.0],
        ..Default::default()
    })
    .unwrap();
    let schema = joint_state_schema();
    foreign_file(
        &path,
        mcap::WriteOptions::new(),
        JOINT_STATE,
        ("collisense.JointState", "jsonschema", schema.as_bytes()),
        "json",
        &[(0, good), (1, b"{\"q\": \"not numbers\"}".to_vec())],
    );
    let e = read(&path).unwrap_err().to_string();
    assert!(
        e.contains("schema.mcap") && e.contains("/joint_state") && e.contains("message 1"),
        "{e}"
    );

    // not an MCAP file; a missing file
    let path = dir.path().join("junk.mcap");
    std::fs::write(&path, b"definitely not mcap").unwrap();
    assert!(read(&path).unwrap_err().to_string().contains("junk.mcap"));
    let e = read(&dir.path().join("missing.mcap"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.mcap"), "{e}");
}

#[test]
fn a_ros2_only_file_reads_as_joint_states_and_mismatched_counts_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bag.mcap");
    let write_bag = |rows: &[(f64, Vec<f64>)], n_names: usize| {
        let messages: Vec<(u64, Vec<u8>)> = rows
            .iter()
            .map(|(t, q)| {
                let ns = (t * 1e9).round() as u64;
                (ns, encode_joint_state(*t, &names(n_names), q, q, q))
            })
            .collect();
        ros_bag(&path, "/robot/joint_states", &messages);
    };
    let rows: Vec<(f64, Vec<f64>)> = (0..100)
        .map(|k| (10.0 + k as f64 * 1e-3, vec![k as f64 * 0.01; 3]))
        .collect();
    write_bag(&rows, 3);
    let r = read(&path).unwrap();
    assert_eq!(r.joint_names, names(3));
    assert_eq!(r.joint_states.len(), 100);
    for (m, (t, q)) in r.joint_states.iter().zip(&rows) {
        assert!((m.time() - t).abs() < 1e-9);
        assert_eq!((&m.q, &m.qd, &m.tau_j, &m.tau_m, &m.theta), (q, q, q, q, q));
    }
    let mut bad = rows.clone();
    bad[40].1 = vec![0.0; 2];
    write_bag(&bad, 3);
    let e = read(&path).unwrap_err().to_string();
    assert!(
        e.contains("bag.mcap") && e.contains("40") && e.contains("3 names but 2 positions"),
        "{e}"
    );
}

/// A bag without efforts (or velocities) reads with those arrays empty, and the conversion
/// to a core sample names what is missing instead of reading it as zeros (a zero torque
/// against a moving arm made a collision that was not there). What can stand in does:
/// `q` for `theta`, `qd` for `theta_dot`, one torque for the other.
#[test]
fn arrays_a_bag_leaves_out_stay_absent_and_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bag.mcap");
    let q = vec![0.1, 0.2, 0.3];
    let messages: Vec<(u64, Vec<u8>)> = (0..10)
        .map(|k| {
            let t = 1.0 + k as f64 * 1e-3;
            let effort: &[f64] = if k < 5 { &[] } else { &q };
            (
                (t * 1e9).round() as u64,
                encode_joint_state(t, &names(3), &q, &q, effort),
            )
        })
        .collect();
    ros_bag(&path, "/joint_states", &messages);
    let r = read(&path).unwrap();
    assert!(r.joint_states[0].tau_m.is_empty() && r.joint_states[0].tau_j.is_empty());
    let e = r.joint_states[0].to_joint_state::<3>(3).unwrap_err();
    assert!(
        e.contains("1.000000 s") && e.contains("lacks a torque"),
        "{e}"
    );
    let s = r.joint_states[5].to_joint_state::<3>(3).unwrap();
    assert_eq!((s.tau_j[2], s.tau_m[2], s.theta[1]), (0.3, 0.3, 0.2));
    let mut m = r.joint_states[5].clone();
    (m.q, m.qd, m.tau_j, m.tau_m) = (vec![], vec![], vec![], vec![1.0; 3]);
    let e = m.to_joint_state::<3>(3).unwrap_err();
    assert!(e.ends_with("lacks q and qd (ROS velocity)"), "{e}");
    m.q = q.clone();
    m.qd = q.clone();
    let s = m.to_joint_state::<3>(3).unwrap();
    assert_eq!((s.tau_j[0], s.theta_dot[2]), (1.0, 0.3));
}

/// Reads through [`JointStateStream`], collecting what it hands out.
fn streamed(path: &std::path::Path) -> Result<Vec<JointStateMsg>, LogError> {
    let s = JointStateStream::open(path)?;
    let mut out = Vec::new();
    let n = s.for_each(|k, m| {
        assert_eq!(k, out.len());
        out.push(m.clone());
        true
    })?;
    assert_eq!(n, out.len());
    Ok(out)
}

#[test]
fn the_indexed_the_linear_and_the_streamed_reading_agree() {
    for (compression, joint_state_encoding) in [
        (Compression::Zstd, JointStateEncoding::Json),
        (Compression::Lz4, JointStateEncoding::Json),
        (Compression::None, JointStateEncoding::Json),
        (Compression::Zstd, JointStateEncoding::Cdr),
        (Compression::None, JointStateEncoding::Cdr),
    ] {
        let w = write(
            7,
            3000,
            &RecordOptions {
                compression,
                joint_state_encoding,
                ..Default::default()
            },
        );
        // A finished file goes through its summary, in parallel; without its last byte it is
        // read record by record. Both give every message, in order.
        let indexed = read_bytes(&w.bytes, "w.mcap").unwrap();
        let linear = read_bytes(&w.bytes[..w.bytes.len() - 1], "w.mcap").unwrap();
        assert!(!indexed.truncated && linear.truncated);
        for r in [&indexed, &linear] {
            assert_eq!(r.joint_states, w.js);
            assert_eq!(r.monitors["mo"], w.mons);
            assert_eq!(r.ground_truth, w.gt);
            assert_eq!(r.events, w.ev);
        }
        assert_eq!(indexed.channels, linear.channels);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.mcap");
        std::fs::write(&path, &w.bytes).unwrap();
        let only = read_joint_states(&path).unwrap();
        assert_eq!(only.joint_states, w.js);
        assert!(only.monitors.is_empty() && only.ground_truth.is_empty());
        assert_eq!(read(&path).unwrap().monitors["mo"], w.mons);
        // The stream hands out the same states, and its header carries the joint names.
        assert_eq!(streamed(&path).unwrap(), w.js);
        assert_eq!(
            JointStateStream::open(&path).unwrap().info.joint_names,
            names(7)
        );
        assert_eq!(JointStateStream::open(&path).unwrap().len, 3000);
        // A cut file streams what the whole-file reader keeps.
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &w.bytes[..w.bytes.len() * 2 / 3]).unwrap();
        let kept = read_joint_states(&cut).unwrap();
        assert!(kept.truncated && !kept.joint_states.is_empty());
        assert_eq!(streamed(&cut).unwrap(), kept.joint_states);
        assert!(JointStateStream::open(&cut).unwrap().info.truncated);
    }
}

/// A cut recording streams record by record, not read whole: for cuts anywhere (inside a
/// chunk, just after one before its message index, inside the index) and with zeros after
/// the cut, the stream hands out exactly what the whole-file reader keeps, and `len` counts
/// it beforehand.
#[test]
fn a_cut_file_streams_what_the_whole_file_reader_keeps_and_counts_it() {
    for compression in [Compression::Zstd, Compression::None] {
        let w = write(
            3,
            3000,
            &RecordOptions {
                compression,
                ..Default::default()
            },
        );
        let (_, chunks) = joint_state_chunks(&w.bytes);
        let end = |c: &mcap::records::ChunkIndex| (c.chunk_start_offset + c.chunk_length) as usize;
        let mut cuts: Vec<usize> = (1..40).map(|k| w.bytes.len() * k / 40).collect();
        for c in &chunks[..3] {
            cuts.extend([end(c) - 1, end(c), end(c) + 1, end(c) + 20]);
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cut.mcap");
        let mut kept = 0;
        for cut in cuts {
            for zeros in [0, 5000] {
                let mut bytes = w.bytes[..cut].to_vec();
                bytes.extend(std::iter::repeat_n(0u8, zeros));
                std::fs::write(&path, &bytes).unwrap();
                let whole = read_joint_states(&path).unwrap();
                let s = JointStateStream::open(&path).unwrap();
                assert!(whole.truncated && s.info.truncated, "cut at {cut}");
                assert_eq!(s.len, whole.joint_states.len(), "cut at {cut}");
                if !whole.joint_states.is_empty() {
                    assert_eq!(s.info.joint_names, names(3));
                }
                assert_eq!(streamed(&path).unwrap(), whole.joint_states, "cut at {cut}");
                kept += usize::from(!whole.joint_states.is_empty());
            }
        }
        assert!(kept > 60, "{kept} cuts kept joint states");
    }
}

/// A byte flipped in a chunk of a cut file is an error that names the file and the channel
/// when streamed, as when read whole: never a wrong joint angle.
#[test]
fn a_damaged_chunk_of_a_cut_file_is_an_error_when_streamed() {
    let (_dir, path) = cut_file_damaged_mid_chunk("flipped.mcap", |bytes, c| {
        bytes[(c.chunk_start_offset + c.chunk_length / 2) as usize] ^= 0x01;
    });
    let e = streamed(&path).unwrap_err().to_string();
    assert!(
        e.contains("flipped.mcap") && e.contains("/joint_state") && e.contains("CRC"),
        "{e}"
    );
    assert!(read_joint_states(&path).is_err());
}

/// An uncompressed recording cut at 90 % of its bytes, with `damage` done to the joint-state
/// chunk in the middle of it, written as `name` in a temporary directory (kept alive by the
/// first value).
fn cut_file_damaged_mid_chunk(
    name: &str,
    damage: impl FnOnce(&mut Vec<u8>, &mcap::records::ChunkIndex),
) -> (tempfile::TempDir, std::path::PathBuf) {
    let w = write(
        7,
        2000,
        &RecordOptions {
            compression: Compression::None,
            ..Default::default()
        },
    );
    let (_, chunks) = joint_state_chunks(&w.bytes);
    let mut bytes = w.bytes[..w.bytes.len() * 9 / 10].to_vec();
    damage(&mut bytes, &chunks[chunks.len() / 2]);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, &bytes).unwrap();
    (dir, path)
}

/// The `/joint_state` channel id of a finished file and the chunks holding it, in file order.
fn joint_state_chunks(bytes: &[u8]) -> (u16, Vec<mcap::records::ChunkIndex>) {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let js = summary
        .channels
        .values()
        .find(|c| c.topic == JOINT_STATE)
        .unwrap()
        .id;
    let mut chunks: Vec<_> = summary
        .chunk_indexes
        .into_iter()
        .filter(|c| c.message_index_offsets.contains_key(&js))
        .collect();
    chunks.sort_by_key(|c| c.chunk_start_offset);
    (js, chunks)
}

#[test]
fn joint_states_sit_in_chunks_of_their_own() {
    let w = write(7, 2000, &RecordOptions::default());
    let (js, with_js) = joint_state_chunks(&w.bytes);
    assert!(with_js.len() > 1);
    for c in with_js {
        let ids: Vec<u16> = c.message_index_offsets.keys().copied().collect();
        assert_eq!(ids, vec![js], "{c:?}");
    }
}

#[test]
fn a_file_with_messages_outside_chunks_still_reads_whole() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flat.mcap");
    let mut g = Lcg(5);
    let sent: Vec<JointStateMsg> = (0..50).map(|k| joint_state(k, 3, &mut g)).collect();
    let messages: Vec<(u64, Vec<u8>)> = sent
        .iter()
        .map(|m| (m.timestamp.nanos(), serde_json::to_vec(m).unwrap()))
        .collect();
    let schema = joint_state_schema();
    foreign_file(
        &path,
        mcap::WriteOptions::new().use_chunks(false),
        JOINT_STATE,
        ("collisense.JointState", "jsonschema", schema.as_bytes()),
        "json",
        &messages,
    );
    assert_eq!(read(&path).unwrap().joint_states, sent);
    assert_eq!(read_joint_states(&path).unwrap().joint_states, sent);
    assert_eq!(streamed(&path).unwrap(), sent);
}

#[test]
fn the_stream_names_a_bad_message_and_can_stop_early() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("back.mcap");
    let mut rec = Recorder::create(&path, &names(2), &RecordOptions::default()).unwrap();
    let mut g = Lcg(9);
    for k in 0..5000 {
        let mut m = joint_state(k, 2, &mut g);
        if k == 4321 {
            m.timestamp = Stamp::from_secs(0.1);
            m.t = Some(0.1);
        }
        rec.joint_state(&m).unwrap();
    }
    rec.finish().unwrap();
    let e = streamed(&path).unwrap_err().to_string();
    assert!(
        e.contains("back.mcap")
            && e.contains("/joint_state")
            && e.contains("message 4321")
            && e.contains("time goes back"),
        "{e}"
    );
    let mut seen = 0;
    let n = JointStateStream::open(&path)
        .unwrap()
        .for_each(|_, _| {
            seen += 1;
            seen < 100
        })
        .unwrap();
    assert_eq!((n, seen), (100, 100));
}

#[test]
fn cdr_joint_states_round_trip_bit_for_bit_and_bad_ones_are_named() {
    let mut g = Lcg(77);
    let mut m = joint_state(3, 7, &mut g);
    m.q[2] = f64::NAN;
    m.qd[0] = f64::INFINITY;
    m.theta[1] = -0.0;
    m.timestamp.sec = u32::MAX;
    let bytes = ros2::encode_collisense_joint_state(&m);
    let back = ros2::decode_collisense_joint_state(&bytes).unwrap();
    let bits = |m: &JointStateMsg| {
        m.arrays()
            .iter()
            .flat_map(|v| v.iter().map(|x| x.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&back), bits(&m));
    assert_eq!((back.timestamp, back.t), (m.timestamp, m.t));
    // Unknown exact time reads back as unknown.
    m.t = None;
    let back = ros2::decode_collisense_joint_state(&ros2::encode_collisense_joint_state(&m));
    assert_eq!(back.unwrap().t, None);
    // Every cut, and a trailing byte, is refused without a panic.
    for k in 0..bytes.len() {
        assert!(ros2::decode_collisense_joint_state(&bytes[..k]).is_err());
    }
    let mut long = bytes.clone();
    long.push(0);
    assert!(ros2::decode_collisense_joint_state(&long).is_err());
    // A bad message in a file is named by channel and index.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cdr.mcap");
    foreign_file(
        &path,
        mcap::WriteOptions::new(),
        JOINT_STATE,
        (
            ros2::COLLISENSE_JOINT_STATE,
            "ros2msg",
            ros2::COLLISENSE_JOINT_STATE_SCHEMA.as_bytes(),
        ),
        "cdr",
        &[
            (0, bytes.clone()),
            (1, bytes.clone()),
            (2, bytes[..20].to_vec()),
        ],
    );
    for e in [
        read(&path).unwrap_err().to_string(),
        streamed(&path).unwrap_err().to_string(),
    ] {
        assert!(
            e.contains("cdr.mcap")
                && e.contains("/joint_state")
                && e.contains("message 2")
                && e.contains("collisense_msgs/msg/JointState"),
            "{e}"
        );
    }
}

#[test]
fn a_damaged_joint_state_chunk_is_an_error_naming_the_channel_never_a_panic() {
    let w = write(7, 2000, &RecordOptions::default());
    let (_, chunks) = joint_state_chunks(&w.bytes);
    let c = &chunks[chunks.len() / 2];
    let dir = tempfile::tempdir().unwrap();
    // Compressed bytes scrambled in the middle of a chunk, and the summary's chunk index
    // claiming a chunk length far beyond the file.
    let mut scrambled = w.bytes.clone();
    let mid = (c.chunk_start_offset + c.chunk_length / 2) as usize;
    for b in &mut scrambled[mid..mid + 64] {
        *b ^= 0x5a;
    }
    let mut huge = w.bytes.clone();
    let mut key = c.chunk_start_offset.to_le_bytes().to_vec();
    key.extend_from_slice(&c.chunk_length.to_le_bytes());
    let at = huge
        .windows(16)
        .rposition(|x| x == key.as_slice())
        .expect("the chunk index record")
        + 8;
    huge[at..at + 8].copy_from_slice(&(u64::MAX / 2).to_le_bytes());
    for (name, bytes) in [("scrambled.mcap", scrambled), ("huge.mcap", huge)] {
        let path = dir.path().join(name);
        std::fs::write(&path, &bytes).unwrap();
        let whole = read_joint_states(&path);
        let e = match streamed(&path) {
            Ok(_) => panic!("{name}: streamed without an error"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(name) && e.contains("/joint_state"), "{e}");
        // The whole-file reader refuses it too, or keeps what comes before the damage.
        if let Ok(r) = whole {
            assert!(r.joint_states.len() < 2000 || r.joint_states == w.js);
        }
    }
}

/// A damaged chunk is never read as data: a digit flipped in an uncompressed joint-state
/// chunk (its CRC fails) used to come back, through the linear reading the indexed one falls
/// back to, as a silently wrong joint angle; it is now an error. A crashed recording whose
/// tail after the cut is zeros lost every sample; it now reads the exact prefix, flagged
/// `truncated`.
#[test]
fn a_damaged_chunk_is_an_error_and_a_zero_tail_keeps_the_exact_prefix() {
    let w = write(
        7,
        2000,
        &RecordOptions {
            compression: collisense_log::Compression::None,
            ..Default::default()
        },
    );
    let (_, chunks) = joint_state_chunks(&w.bytes);
    let c = &chunks[chunks.len() / 2];
    let mid = (c.chunk_start_offset + c.chunk_length / 2) as usize;
    let dir = tempfile::tempdir().unwrap();
    // One byte in the middle of the chunk's records (uncompressed: it is the data itself).
    let mut flipped = w.bytes.clone();
    flipped[mid] ^= 0x01;
    let path = dir.path().join("flipped.mcap");
    std::fs::write(&path, &flipped).unwrap();
    match read(&path) {
        Err(e) => assert!(e.to_string().contains("flipped.mcap"), "{e}"),
        Ok(r) => panic!(
            "read {} joint states from a damaged chunk",
            r.joint_states.len()
        ),
    }
    // Cut in the middle of that chunk and padded with zeros, as a crash may leave it.
    let mut zeros = w.bytes[..mid].to_vec();
    zeros.extend(std::iter::repeat_n(0u8, 8192));
    let path = dir.path().join("zeros.mcap");
    std::fs::write(&path, &zeros).unwrap();
    let r = read(&path).unwrap_or_else(|e| panic!("{e}"));
    let k = r.joint_states.len();
    println!("zeros.mcap: {k} of 2000 joint states kept");
    assert!(r.truncated && k > 0 && k < 2000, "{k} joint states");
    assert!(r.joint_states[..] == w.js[..k], "the prefix is exact");
}

/// `select_joints` hands out the joints asked for, in that order, from a finished file (read
/// chunk by chunk) and from a cut one (read whole) alike; a recording's extra joints are left
/// out, an empty array stays empty, and a joint the recording lacks or an array of the wrong
/// length is an error that names it.
#[test]
fn streamed_joint_states_come_in_the_order_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let recorded: Vec<String> = ["wrist", "gripper", "shoulder", "elbow"]
        .map(String::from)
        .to_vec();
    let wanted: Vec<String> = ["shoulder", "elbow", "wrist"].map(String::from).to_vec();
    let mut g = Lcg(11);
    let finished = dir.path().join("finished.mcap");
    let mut rec = Recorder::create(&finished, &recorded, &RecordOptions::default()).unwrap();
    let mut sent = Vec::new();
    for k in 0..3000 {
        let mut m = joint_state(k, 4, &mut g);
        if k % 7 == 0 {
            m.tau_m.clear();
        }
        rec.joint_state(&m).unwrap();
        sent.push(m);
    }
    rec.flush().unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, std::fs::read(&finished).unwrap()).unwrap();
    rec.finish().unwrap();
    let pick = |v: &Vec<f64>| {
        if v.is_empty() {
            vec![]
        } else {
            vec![v[2], v[3], v[0]]
        }
    };
    for path in [&finished, &cut] {
        let mut s = JointStateStream::open(path).unwrap();
        s.select_joints(&wanted).unwrap();
        assert_eq!(s.info.joint_names, wanted);
        let mut seen = 0;
        s.for_each(|k, m| {
            let e = &sent[k];
            assert_eq!(m.timestamp, e.timestamp);
            for (a, b) in m.arrays().into_iter().zip(e.arrays()) {
                assert_eq!(*a, pick(b), "{}: message {k}", path.display());
            }
            seen += 1;
            true
        })
        .unwrap();
        assert!(seen > 0, "{}: no message", path.display());
        let mut s = JointStateStream::open(path).unwrap();
        let e = s
            .select_joints(&["shoulder".into(), "hip".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"hip\"") && e.contains("gripper"), "{e}");
    }
    // The same order as the recording's: every joint as it was.
    let mut s = JointStateStream::open(&finished).unwrap();
    s.select_joints(&recorded).unwrap();
    let n = s.for_each(|k, m| *m == sent[k]).unwrap();
    assert_eq!(n, sent.len());
    // A message with three velocities for four joints.
    let short = dir.path().join("short.mcap");
    let mut rec = Recorder::create(&short, &recorded, &RecordOptions::default()).unwrap();
    for (k, m) in sent.iter().take(10).enumerate() {
        let mut m = m.clone();
        if k == 4 {
            m.qd.pop();
        }
        rec.joint_state(&m).unwrap();
    }
    rec.finish().unwrap();
    // in another order, or in the recording's own
    for names in [&wanted, &recorded] {
        let mut s = JointStateStream::open(&short).unwrap();
        s.select_joints(names).unwrap();
        let e = s.for_each(|_, _| true).unwrap_err().to_string();
        assert!(
            e.contains("message 4") && e.contains("qd has 3 values for the recording's 4 joints"),
            "{e}"
        );
    }
    // A second selection is made against the recording's names, not the first selection's.
    let mut s = JointStateStream::open(&finished).unwrap();
    s.select_joints(&wanted).unwrap();
    s.select_joints(&["elbow".into(), "wrist".into()]).unwrap();
    s.for_each(|k, m| {
        assert_eq!(m.q, vec![sent[k].q[3], sent[k].q[0]]);
        true
    })
    .unwrap();
    // A joint recorded twice is ambiguous.
    let twice = dir.path().join("twice.mcap");
    let doubled: Vec<String> = ["wrist", "elbow", "wrist"].map(String::from).to_vec();
    let mut rec = Recorder::create(&twice, &doubled, &RecordOptions::default()).unwrap();
    rec.joint_state(&joint_state(0, 3, &mut g)).unwrap();
    rec.finish().unwrap();
    let mut s = JointStateStream::open(&twice).unwrap();
    let e = s
        .select_joints(&["elbow".into(), "wrist".into()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("joint \"wrist\" appears twice"), "{e}");
}

/// A cut file whose chunk header is damaged before the cut (its records' length, which no
/// CRC covers) is an error when streamed: the scan used to take it for the cut and stop
/// there, dropping every later chunk without a word.
#[test]
fn a_damaged_chunk_header_before_the_cut_is_an_error_when_streamed() {
    let (_dir, path) = cut_file_damaged_mid_chunk("header.mcap", |bytes, c| {
        // opcode (1), record length (8), start and end times (16), uncompressed size (8),
        // CRC (4), compression "" (4), then the records' length (8).
        let at = c.chunk_start_offset as usize + 1 + 8 + 16 + 8 + 4 + 4;
        let len = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap());
        bytes[at..at + 8].copy_from_slice(&(len + 1000).to_le_bytes());
    });
    let e = streamed(&path).unwrap_err().to_string();
    assert!(e.contains("header.mcap") && e.contains("damaged"), "{e}");
    let e = read_joint_states(&path).unwrap_err().to_string();
    assert!(e.contains("header.mcap") && e.contains("damaged"), "{e}");
}
