//! `collisense serve` beside `collisense robot` over iceoryx2 shared memory, as an integrator
//! runs them: every sample answered, the detection as an event, the hit link isolated; and
//! the faults of real systems (NaN, a wrong joint count, gaps, duplicates, a publisher killed
//! and restarted, a reader that never reads) survived and reported.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use collisense_service::config::ServeConfig;
use collisense_service::ipc::{self, JointStatePublisher, MonitorSubscriber, Names};
use collisense_service::messages::{MonitorMsg, status};

const EXE: &str = env!("CARGO_BIN_EXE_collisense");

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn config() -> PathBuf {
    root().join("assets/service/lwr4_demo.toml")
}

fn prefix(tag: &str) -> String {
    format!("cs_test_{}_{tag}", std::process::id())
}

struct Serve {
    child: Child,
    stderr: PathBuf,
}

fn start_serve(service: &str, dir: &Path, extra: &[&str]) -> Serve {
    let stderr = dir.join(format!("{service}.stderr"));
    let mut child = Command::new(EXE)
        .args(["--json", "serve", "--config"])
        .arg(config())
        .args(["--service", service])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(&stderr).unwrap())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    // With --json the ready line is JSON like the summary after it: stdout is a JSON stream.
    assert!(
        serde_json::from_str::<serde_json::Value>(&line).is_ok_and(|v| v["ready"].is_string()),
        "serve said {line:?}; stderr: {}",
        std::fs::read_to_string(&stderr).unwrap_or_default()
    );
    Serve { child, stderr }
}

fn terminate(child: &mut Child) {
    // SAFETY: a signal to our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
}

impl Serve {
    /// SIGTERM, then the exit status and the JSON summary.
    fn stop(mut self) -> (serde_json::Value, String) {
        terminate(&mut self.child);
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            if let Some(st) = self.child.try_wait().unwrap() {
                assert!(st.success(), "serve exited with {st}");
                break;
            }
            assert!(Instant::now() < deadline, "serve did not stop on SIGTERM");
            std::thread::sleep(Duration::from_millis(20));
        }
        let mut out = String::new();
        self.child
            .stdout
            .take()
            .unwrap()
            .read_to_string(&mut out)
            .unwrap();
        let json = out
            .lines()
            .last()
            .map(|l| serde_json::from_str(l).unwrap())
            .unwrap_or(serde_json::Value::Null);
        (json, std::fs::read_to_string(&self.stderr).unwrap())
    }

    fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }
}

fn robot(service: &str) -> Child {
    Command::new(EXE)
        .args([
            "--quiet",
            "--json",
            "robot",
            "--scenario",
            "demo",
            "--service",
            service,
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap()
}

/// Reads answers (and detection events) until `done` says so.
fn collect(
    sub: &MonitorSubscriber,
    answers: &mut Vec<MonitorMsg>,
    events: &mut Vec<(usize, u64)>,
    mut done: impl FnMut(&[MonitorMsg]) -> bool,
    timeout: Duration,
) {
    let deadline = Instant::now() + timeout;
    while !done(answers) {
        assert!(
            Instant::now() < deadline,
            "timed out with {} answers",
            answers.len()
        );
        let k = sub.wait_detection(Duration::from_millis(1)).unwrap();
        while let Some(a) = sub.receive().unwrap() {
            answers.push(a);
        }
        if k > 0 {
            // the event fires after its answer was sent: it is among those read
            events.push((answers.len(), k));
        }
    }
}

#[test]
#[allow(clippy::zombie_processes)] // the robot is reaped by try_wait in the loop
fn serve_answers_every_sample_of_a_robot_and_isolates_the_hit_link() {
    let dir = tempfile::tempdir().unwrap();
    let service = prefix("robot");
    let mcap = dir.path().join("serve.mcap");
    let serve = start_serve(&service, dir.path(), &["--record", mcap.to_str().unwrap()]);
    let node = ipc::node("cs-test-client").unwrap();
    let sub = MonitorSubscriber::open(&node, &Names::new(&service)).unwrap();
    let mut robot = robot(&service);
    let mut answers = Vec::new();
    let mut events = Vec::new();
    let mut robot_out = None;
    collect(
        &sub,
        &mut answers,
        &mut events,
        |_| {
            if robot_out.is_none() {
                if let Some(st) = robot.try_wait().unwrap() {
                    assert!(st.success());
                    let mut s = String::new();
                    robot.stdout.take().unwrap().read_to_string(&mut s).unwrap();
                    robot_out = Some((
                        serde_json::from_str::<serde_json::Value>(s.trim()).unwrap(),
                        Instant::now(),
                    ));
                }
            }
            robot_out
                .as_ref()
                .is_some_and(|(_, t)| t.elapsed() > Duration::from_millis(300))
        },
        Duration::from_secs(60),
    );
    let (r, _) = robot_out.unwrap();
    let published = r["published"].as_u64().unwrap();
    assert_eq!(published, 2601);
    // every sample answered, once, in order, without complaint
    let seqs: Vec<u64> = answers.iter().map(|a| a.seq).collect();
    assert_eq!(seqs, (0..published).collect::<Vec<_>>());
    let flagged: Vec<_> = answers
        .iter()
        .filter(|a| a.status != 0)
        .map(|a| (a.seq, status::names(a.status)))
        .collect();
    assert!(flagged.is_empty(), "{flagged:?}");
    // one detection, as an event, after the first contact
    let first_contact = r["first_contact_seq"].as_u64().unwrap();
    assert_eq!(r["contact_link"], "lwr_link_4");
    let det: Vec<&MonitorMsg> = answers.iter().filter(|a| a.new_collision != 0).collect();
    assert_eq!(det.len(), 1);
    let td = det[0].seq;
    assert!(
        td >= first_contact && td < first_contact + 30,
        "detected at {td}, contact at {first_contact}"
    );
    assert!(
        answers
            .iter()
            .filter(|a| a.seq < td)
            .all(|a| a.collision == 0)
    );
    assert!(
        answers
            .iter()
            .filter(|a| a.seq >= td)
            .all(|a| a.collision == 1)
    );
    assert_eq!(events.iter().map(|e| e.1).sum::<u64>(), 1, "{events:?}");
    let (seen, _) = events[0];
    assert!(seen as u64 > td, "the event came before its answer");
    // the isolated link over the 50 ms after detection: link 4
    let mut votes = std::collections::BTreeMap::<String, usize>::new();
    for a in answers.iter().filter(|a| a.seq >= td && a.seq < td + 50) {
        *votes.entry(a.contact_link_name().to_owned()).or_default() += 1;
    }
    let best = votes.iter().max_by_key(|(_, v)| **v).unwrap().0.clone();
    assert_eq!(best, "lwr_link_4", "{votes:?}");
    assert!(det[0].collision_stamp_ns > 0);
    // the service's own account
    let (summary, log) = serve.stop();
    assert_eq!(summary["received"], published);
    assert_eq!(summary["answered"], published);
    assert_eq!(summary["detections"], 1);
    assert!(log.contains("collision at seq"), "{log}");
    // and its recording
    let rec = collisense_log::read(&mcap).unwrap();
    assert!(!rec.truncated);
    assert_eq!(rec.joint_states.len() as u64, published);
    assert_eq!(rec.monitors["momentum_observer"].len() as u64, published);
    assert!(rec.events.iter().any(|e| e.kind == "collision"));
}

#[test]
fn serve_survives_bad_samples_gaps_and_a_killed_publisher() {
    let dir = tempfile::tempdir().unwrap();
    let service = prefix("faults");
    let mcap = dir.path().join("faults.mcap");
    let mut serve = start_serve(&service, dir.path(), &["--record", mcap.to_str().unwrap()]);
    let names = Names::new(&service);
    let node = ipc::node("cs-test-faults").unwrap();
    let sub = MonitorSubscriber::open(&node, &names).unwrap();
    // a reader that never reads: it must not slow the service down
    let _lagging = MonitorSubscriber::open(&node, &names).unwrap();
    let publisher = JointStatePublisher::open(&node, &names).unwrap();
    let cfg = ServeConfig::from_file(&config()).unwrap();
    let traj = collisense_service::latency::trajectory(&cfg.load_robot().unwrap(), 1000.0, 2.0);
    let t0 = ipc::monotonic_ns();
    let send =
        |seq: u64, k: u64, edit: &dyn Fn(&mut collisense_service::messages::JointStateMsg)| {
            let mut m = traj[k as usize % traj.len()];
            m.seq = seq;
            m.stamp_ns = t0 + k * 1_000_000;
            edit(&mut m);
            publisher.publish(&m).unwrap();
            std::thread::sleep(Duration::from_micros(300));
        };
    for k in 0..100 {
        send(k, k, &|_| {});
    }
    send(100, 100, &|m| m.q[2] = f64::NAN);
    send(101, 101, &|m| m.dof = 6);
    send(102, 102, &|m| m.tau_j[0] = 1e9);
    // cycles 103..=107 never arrive
    send(108, 108, &|_| {});
    send(108, 108, &|_| {});
    send(104, 104, &|_| {});
    for k in 109..200 {
        send(k, k, &|_| {});
    }
    // a sample stamped 10 s ahead: held back (no second sample confirms its time)
    send(200, 10_000, &|_| {});
    let mut answers = Vec::new();
    let mut events = Vec::new();
    collect(
        &sub,
        &mut answers,
        &mut events,
        |a| a.len() >= 198,
        Duration::from_secs(10),
    );
    let by = |seq: u64| -> Vec<u32> {
        answers
            .iter()
            .filter(|a| a.seq == seq)
            .map(|a| a.status)
            .collect()
    };
    assert_eq!(by(99), vec![0]);
    assert_eq!(by(100), vec![status::NON_FINITE]);
    assert_eq!(by(101), vec![status::WRONG_DOF]);
    assert_eq!(by(102), vec![status::OUT_OF_RANGE]);
    assert_eq!(by(108), vec![status::GAP, status::DUPLICATE]);
    assert_eq!(answers.iter().find(|a| a.seq == 108).unwrap().gap, 5);
    assert_eq!(by(104), vec![status::REORDERED]);
    assert_eq!(by(199), vec![0]);
    assert_eq!(by(200), vec![status::BAD_TIME]);
    assert!(
        answers
            .iter()
            .filter(|a| a.status & status::REFUSED != 0)
            .all(|a| a.residual.iter().all(|x| x.is_nan()))
    );
    let clean: Vec<&MonitorMsg> = answers
        .iter()
        .filter(|a| a.status == 0 && a.seq > 110)
        .collect();
    assert!(
        clean.iter().all(|a| a.residual[..7]
            .iter()
            .all(|x| x.is_finite() && x.abs() < 1.0)),
        "the observer was disturbed"
    );
    assert!(
        answers.iter().all(|a| a.collision == 0),
        "a fault was taken for a collision"
    );
    // a publisher process killed mid-run, and a new one
    for kill in [true, false] {
        let mut r = robot(&service);
        let n0 = answers.len();
        collect(
            &sub,
            &mut answers,
            &mut events,
            |a| a.len() >= n0 + 300,
            Duration::from_secs(20),
        );
        if kill {
            r.kill().unwrap(); // SIGKILL: no clean-up of its iceoryx2 resources
        } else {
            terminate(&mut r);
        }
        r.wait().unwrap();
        let first = answers[n0];
        assert_eq!(first.seq, 0);
        assert_eq!(
            first.status & status::RESTARTED,
            status::RESTARTED,
            "{:?}",
            status::names(first.status)
        );
        assert!(serve.alive(), "serve died with its publisher");
        std::thread::sleep(Duration::from_millis(200));
        while let Some(a) = sub.receive().unwrap() {
            answers.push(a);
        }
    }
    let (summary, log) = serve.stop();
    assert!(summary["restarts"].as_u64().unwrap() >= 2, "{summary}");
    // 3 bad + duplicate + reordered + the stamp 10 s ahead
    assert_eq!(
        summary["refused"].as_u64().unwrap(),
        3 + 1 + 1 + 1,
        "{summary}"
    );
    assert_eq!(summary["missed"], 5);
    assert_eq!(summary["received"], summary["answered"]);
    for word in [
        "non_finite",
        "wrong_dof",
        "out_of_range",
        "gap",
        "duplicate",
        "reordered",
        "restarted",
    ] {
        assert!(log.contains(word), "the log does not say {word}:\n{log}");
    }
    // The recording reads back (its time never goes back): the samples the monitor took,
    // but for those older than the last recorded (a robot's first ones, if it stamped them
    // before the test's last hand-sent one), which a note counts; an event for each kind of
    // refusal and for each restart.
    let rec = collisense_log::read(&mcap).unwrap();
    assert!(!rec.truncated);
    assert_eq!(summary["recording_dropped"], 0, "{summary}");
    let of = |kind: &str| -> Vec<&str> {
        rec.events
            .iter()
            .filter(|e| e.kind == kind)
            .map(|e| e.text.as_str())
            .collect()
    };
    let notes = of("note");
    assert!(
        notes[0].starts_with("time 0 is CLOCK_MONOTONIC "),
        "{notes:?}"
    );
    let skipped: u64 = match notes.get(1) {
        Some(n) => {
            assert!(n.contains(" older than the last recorded one "), "{n}");
            n.split(' ')
                .next()
                .and_then(|n| n.parse().ok())
                .expect("a count")
        }
        None => 0,
    };
    let refused = of("refused");
    assert_eq!(refused.len(), 6, "one of each kind: {refused:?}");
    for (seq, kind) in [
        (100, "non_finite"),
        (101, "wrong_dof"),
        (102, "out_of_range"),
        (108, "duplicate"),
        (104, "reordered"),
        (200, "bad_time"),
    ] {
        assert!(
            refused
                .iter()
                .any(|t| t.starts_with(&format!("seq {seq}: {kind}"))),
            "{seq} {kind}: {refused:?}"
        );
    }
    assert_eq!(
        of("restart").len() as u64,
        summary["restarts"].as_u64().unwrap()
    );
    assert_eq!(
        rec.joint_states.len() as u64 + skipped + refused.len() as u64,
        summary["received"].as_u64().unwrap()
    );
}

#[test]
fn bad_service_configurations_exit_2_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "robot = \"nope.urdf\"\n[monitor]\nmethod = \"momentum_observer\"\nthresholds = 1.0\n",
    )
    .unwrap();
    let out = Command::new(EXE)
        .args(["serve", "--config"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.urdf"));
    std::fs::write(
        &bad,
        format!(
            "robot = \"{}\"\n[monitor]\nmethod = \"inverse_dynamics\"\nthresholds = 1.0\n",
            root().join("assets/robots/lwr4.urdf").display()
        ),
    )
    .unwrap();
    let out = Command::new(EXE)
        .args(["serve", "--config"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        e.contains("bad.toml") && e.contains("inverse_dynamics"),
        "{e}"
    );
    std::fs::write(
        &bad,
        "robot = \"x.urdf\"\nunknown_key = 3\n[monitor]\nmethod = \"momentum_observer\"\n",
    )
    .unwrap();
    let out = Command::new(EXE)
        .args(["serve", "--config"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown_key"));
}

/// The demo service configuration with `record = "dir/kept.mcap"`, where a user's recording
/// already is: (configuration, recording).
fn recording_config(dir: &Path) -> (PathBuf, PathBuf) {
    let kept = dir.join("kept.mcap");
    std::fs::write(&kept, b"the user's recording").unwrap();
    let assets = root().join("assets");
    let cfg = dir.join("recording.toml");
    std::fs::write(
        &cfg,
        std::fs::read_to_string(config())
            .unwrap()
            .replace(
                "\"../robots/lwr4.urdf\"",
                &format!("\"{}\"", assets.join("robots/lwr4.urdf").display()),
            )
            .replace(
                "\"lwr4_demo_thresholds.toml\"",
                &format!(
                    "\"{}\"\nrecord = \"{}\"",
                    assets.join("service/lwr4_demo_thresholds.toml").display(),
                    kept.display()
                ),
            ),
    )
    .unwrap();
    assert!(std::fs::read_to_string(&cfg).unwrap().contains("record = "));
    (cfg, kept)
}

/// `serve --no-record` records nothing whatever the configuration says, and cannot be given
/// with `--record`.
#[test]
fn serve_no_record_leaves_the_configured_recording_alone() {
    let dir = tempfile::tempdir().unwrap();
    let (cfg, kept) = recording_config(dir.path());
    let service = prefix("norecord");
    let mut child = Command::new(EXE)
        .args(["--json", "serve", "--config"])
        .arg(&cfg)
        .args(["--service", &service, "--no-record"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    assert!(line.starts_with("{\"ready\":"), "{line:?}");
    terminate(&mut child);
    assert!(child.wait().unwrap().success());
    let mut rest = String::new();
    out.read_to_string(&mut rest).unwrap();
    let summary: serde_json::Value = serde_json::from_str(rest.trim()).unwrap();
    assert_eq!(summary["recording"], serde_json::Value::Null, "{summary}");
    assert_eq!(std::fs::read(&kept).unwrap(), b"the user's recording");
    let o = Command::new(EXE)
        .args(["serve", "--config"])
        .arg(&cfg)
        .args(["--record", "x.mcap", "--no-record"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--no-record"));
}

#[test]
fn latency_runs_echo_and_serve_and_the_rate_ramp() {
    let dir = tempfile::tempdir().unwrap();
    // A configuration that records: latency measures without the recorder, and leaves the
    // recording alone.
    let (cfg, kept) = recording_config(dir.path());
    let out = Command::new(EXE)
        .args(["--quiet", "--json", "latency", "--config"])
        .arg(&cfg)
        .args([
            "--seconds",
            "2",
            "--rates",
            "1000,2000",
            "--rate-seconds",
            "1",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim()).unwrap();
    for run in ["echo", "serve"] {
        assert_eq!(j[run]["published"], 2000, "{j}");
        assert_eq!(j[run]["lost"], 0, "{run}: {j}");
        assert_eq!(j[run]["flagged"], 0, "{run}: {j}");
        assert!(j[run]["p50_us"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(j["ramp"].as_array().unwrap().len(), 2);
    assert!(dir.path().join("latency.png").exists());
    assert!(
        std::fs::read_to_string(dir.path().join("latency.md"))
            .unwrap()
            .contains("bare iceoryx2 echo")
    );
    assert_eq!(std::fs::read(&kept).unwrap(), b"the user's recording");
    // Runs that cannot end, or would not fit in memory, are refused before any starts.
    for args in [["--seconds", "inf"], ["--rate", "nan"], ["--rate", "1e9"]] {
        let o = Command::new(EXE)
            .args(["latency", "--config"])
            .arg(config())
            .args(args)
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(
            e.contains("--seconds") || e.contains("at most"),
            "{args:?}: {e}"
        );
    }
}

/// `serve --record` records the joint state the monitor stepped on: the arrays a controller
/// leaves out are recorded as the monitor filled them in (not as the zeros or stale values
/// in the message), so the recording replays to the answers the service gave; a refused
/// sample is an event saying why.
#[test]
fn serve_records_what_the_monitor_took() {
    let dir = tempfile::tempdir().unwrap();
    let service = prefix("fed");
    let mcap = dir.path().join("fed.mcap");
    let serve = start_serve(&service, dir.path(), &["--record", mcap.to_str().unwrap()]);
    let names = Names::new(&service);
    let node = ipc::node("cs-test-fed").unwrap();
    let sub = MonitorSubscriber::open(&node, &names).unwrap();
    let publisher = JointStatePublisher::open(&node, &names).unwrap();
    let cfg = ServeConfig::from_file(&config()).unwrap();
    let robot = cfg.load_robot().unwrap();
    let traj = collisense_service::latency::trajectory(&robot, 1000.0, 2.0);
    let t0 = ipc::monotonic_ns();
    for k in 0..300u64 {
        let mut m = traj[k as usize % traj.len()];
        m.seq = k;
        m.stamp_ns = t0 + k * 1_000_000;
        // a rigid arm's controller: no motor side
        m.fields = collisense_service::messages::fields::Q
            | collisense_service::messages::fields::QD
            | collisense_service::messages::fields::TAU_J;
        m.theta = [99.0; 16];
        m.theta_dot = [99.0; 16];
        m.tau_m = [99.0; 16];
        // the very first sample refused: the recording's time is from the first one taken,
        // as the stream's is
        if k == 0 || k == 100 {
            m.q[1] = f64::NAN;
        }
        if k == 200 {
            m.dof = 3;
        }
        publisher.publish(&m).unwrap();
        std::thread::sleep(Duration::from_micros(300));
    }
    let mut answers = Vec::new();
    collect(
        &sub,
        &mut answers,
        &mut Vec::new(),
        |a| a.len() >= 300,
        Duration::from_secs(10),
    );
    let (summary, _) = serve.stop();
    assert_eq!(summary["refused"], 3, "{summary}");
    let rec = collisense_log::read(&mcap).unwrap();
    assert_eq!(rec.joint_states.len(), 297);
    for s in &rec.joint_states {
        assert_eq!(s.theta, s.q);
        assert_eq!(s.theta_dot, s.qd);
        assert_eq!(s.tau_m, s.tau_j);
    }
    let refused: Vec<&str> = rec
        .events
        .iter()
        .filter(|e| e.kind == "refused")
        .map(|e| e.text.as_str())
        .collect();
    assert_eq!(refused.len(), 2, "{:?}", rec.events);
    assert_eq!(
        rec.joint_states[0].time(),
        0.0,
        "times from the first sample"
    );
    assert!(
        refused[0].starts_with("seq 0: non_finite"),
        "{}",
        refused[0]
    );
    assert!(
        refused[1].starts_with("seq 200: wrong_dof"),
        "{}",
        refused[1]
    );
    // Replayed through the same monitor, the recording gives the service's answers.
    let file = config().display().to_string();
    let mcfg = cfg.monitor_config(&file, robot.model.dof()).unwrap();
    let mut mon = collisense_model::monitors::Monitor::new(&robot, &mcfg, &file, 0).unwrap();
    let mut ws = collisense_core::Workspace::new();
    let surfaces = robot.link_surfaces(true);
    let live = &rec.monitors["momentum_observer"];
    assert_eq!(live.len(), 297);
    let n = robot.model.dof();
    for (s, l) in rec.joint_states.iter().zip(live) {
        let v = |x: &Vec<f64>| {
            collisense_core::JointVector::<16>::from_fn(|i, _| if i < n { x[i] } else { 0.0 })
        };
        let st = collisense_core::monitor::JointState {
            t: s.time(),
            q: v(&s.q),
            qd: v(&s.qd),
            theta: v(&s.theta),
            theta_dot: v(&s.theta_dot),
            tau_m: v(&s.tau_m),
            tau_j: v(&s.tau_j),
            ..Default::default()
        };
        let o = mon.step(&robot, &mut ws, &st, &surfaces).unwrap();
        for (a, b) in o.mu.as_slice()[..n].iter().zip(&l.residual) {
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "t = {}: {a} replayed, {b} live",
                s.time()
            );
        }
    }
}
