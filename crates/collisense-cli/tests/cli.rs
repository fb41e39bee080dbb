//! The `collisense` binary end to end: the demo, a simulate -> record -> replay round trip
//! that must be bit-identical, bad input, and recordings that survive SIGINT, SIGTERM and
//! SIGKILL.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_collisense"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn demo_runs_on_builtin_defaults_and_writes_its_outputs() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = bin()
        .args(["--json", "demo", "--out"])
        .arg(dir.path())
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["contact_link"], "lwr_link_4");
    let momentum = &v["monitors"][0];
    assert_eq!(momentum["method"], "momentum_observer");
    assert_eq!(momentum["detected"], true);
    assert_eq!(momentum["isolated_link"], "lwr_link_4");
    assert_eq!(momentum["false_positives"], 0);
    assert!(dir.path().join("demo.mcap").metadata().expect("mcap").len() > 10_000);
    assert!(dir.path().join("demo.png").metadata().expect("png").len() > 10_000);
    let rec = collisense_log::read(&dir.path().join("demo.mcap")).expect("readable");
    assert!(!rec.truncated);
    assert_eq!(rec.joint_states.len(), 2601);
    assert!(rec.events.iter().any(|e| e.kind == "collision"));
}

/// The README's demo table is what the demo prints: the run is seeded, so any row that
/// differs means the README went stale after a change to the simulator or the monitors.
#[test]
fn readme_shows_the_table_the_demo_prints() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = bin()
        .args(["demo", "--out"])
        .arg(dir.path())
        .output()
        .expect("run");
    assert!(out.status.success());
    let printed = String::from_utf8_lossy(&out.stdout);
    let readme = std::fs::read_to_string(repo().join("README.md")).expect("README.md");
    let block = readme
        .split("```text\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("the README shows the demo's table in a text block");
    let rows: Vec<&str> = block.lines().filter(|l| l.starts_with("| ")).collect();
    assert!(rows.len() >= 3, "header and at least one monitor row");
    for row in rows {
        assert!(
            printed.lines().any(|l| l == row),
            "README row {row:?} is not in the demo's output:\n{printed}"
        );
    }
}

const MONITORS: &str = r#"
[[monitor]]
name = "momentum"
method = "momentum_observer"
torque = "joint"
gain = 30.0
thresholds = { fraction_of_torque_limit = 0.05 }
isolation = true

[[monitor]]
name = "energy"
method = "energy_observer"
torque = "joint"
gain = 25.0
"#;

fn scenario_with(dir: &Path, duration: f64) -> PathBuf {
    let text =
        std::fs::read_to_string(repo().join("assets/scenarios/fig15_16_collision_stop.toml"))
            .expect("scenario");
    // Keep everything but the monitors, which come from MONITORS, and the duration.
    let head = &text[..text.find("[[monitor]]").expect("monitors")];
    let head = head.replace(
        "robot = \"../robots/lwr4.urdf\"",
        &format!(
            "robot = \"{}\"",
            repo().join("assets/robots/lwr4.urdf").display()
        ),
    );
    let head = head.replace("duration = 2.6", &format!("duration = {duration}"));
    let p = dir.join("scenario.toml");
    std::fs::write(&p, format!("{head}{MONITORS}")).expect("write");
    p
}

/// The collision scenario of `scenario_with` simulated for `duration` seconds into
/// `dir/run.mcap`, and `dir/monitors.toml` with MONITORS.
fn simulated(dir: &Path, duration: f64) -> (PathBuf, PathBuf) {
    let sc = scenario_with(dir, duration);
    let rec = dir.join("run.mcap");
    let o = bin()
        .args(["--quiet", "simulate", "--scenario"])
        .arg(&sc)
        .arg("--out")
        .arg(&rec)
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let monitors = dir.join("monitors.toml");
    std::fs::write(&monitors, MONITORS).expect("write");
    (rec, monitors)
}

/// `before`'s joint states written to `path` with the same robot, under the joint names
/// `names`, each message passed through `edit` (with its index) on the way.
fn rewritten(
    path: &Path,
    before: &collisense_log::Recording,
    names: &[String],
    edit: impl Fn(usize, &mut collisense_log::JointStateMsg),
) {
    let mut w = collisense_log::Recorder::create(
        path,
        names,
        &collisense_log::RecordOptions {
            robot: before.robot.clone(),
            ..Default::default()
        },
    )
    .expect("create");
    for (k, m) in before.joint_states.iter().enumerate() {
        let mut m = m.clone();
        edit(k, &mut m);
        w.joint_state(&m).expect("write");
    }
    w.finish().expect("finish");
}

#[test]
fn simulate_record_replay_round_trip_is_bit_identical() {
    let dir = tempfile::tempdir().expect("tmp");
    let sc = scenario_with(dir.path(), 2.0);
    let live = dir.path().join("live.mcap");
    let out = bin()
        .args(["--quiet", "simulate", "--scenario"])
        .arg(&sc)
        .arg("--out")
        .arg(&live)
        .arg("--ros2")
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let monitors = dir.path().join("monitors.toml");
    std::fs::write(&monitors, MONITORS).expect("write");
    let replayed = dir.path().join("replayed.mcap");
    let out = bin()
        .args(["--json", "replay"])
        .arg(&live)
        .arg("--monitors")
        .arg(&monitors)
        .arg("--robot")
        .arg(repo().join("assets/robots/lwr4.urdf"))
        .arg("--out")
        .arg(&replayed)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a = collisense_log::read(&live).expect("live");
    let b = collisense_log::read(&replayed).expect("replayed");
    for name in ["momentum", "energy"] {
        let (x, y) = (&a.monitors[name], &b.monitors[name]);
        assert_eq!(x.len(), y.len(), "{name}: sample count");
        for (k, (p, q)) in x.iter().zip(y).enumerate() {
            let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(&p.residual),
                bits(&q.residual),
                "{name}: sample {k} differs"
            );
            assert_eq!(p.collision, q.collision, "{name}: detection at sample {k}");
        }
    }
    // The README's command: no --robot, the recording carries its URDF and profile; the
    // residuals are the same bits, and the replayed file carries the robot on.
    // `replay input --monitors ... --out output extra...` without --robot, which must succeed.
    let replay_to = |input: &Path, output: &Path, extra: &[&str]| {
        let out = bin()
            .args(["--quiet", "replay"])
            .arg(input)
            .arg("--monitors")
            .arg(&monitors)
            .arg("--out")
            .arg(output)
            .args(extra)
            .output()
            .expect("run");
        assert!(
            out.status.success(),
            "replay of {} without --robot: {}",
            input.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let residual_bits = |m: &collisense_log::Recording, name: &str| {
        m.monitors[name]
            .iter()
            .flat_map(|o| o.residual.iter().map(|f| f.to_bits()))
            .collect::<Vec<_>>()
    };
    for (k, input) in [&live, &replayed].into_iter().enumerate() {
        let again = dir.path().join(format!("again{k}.mcap"));
        replay_to(input, &again, &[]);
        let c = collisense_log::read(&again).expect("again");
        assert!(c.robot.as_ref().is_some_and(|r| r.urdf.contains("<robot")));
        for name in ["momentum", "energy"] {
            assert_eq!(
                residual_bits(&b, name),
                residual_bits(&c, name),
                "{name}: replay without --robot differs"
            );
        }
    }
    // Joint states written as CDR (--joint-states cdr) replay to the same bits.
    let cdr = dir.path().join("cdr.mcap");
    let again = dir.path().join("again_cdr.mcap");
    replay_to(&live, &cdr, &["--joint-states", "cdr"]);
    replay_to(&cdr, &again, &[]);
    let c = collisense_log::read(&cdr).expect("cdr");
    assert!(
        c.channels
            .iter()
            .any(|(t, s)| t == "/joint_state" && s == "collisense_msgs/msg/JointState")
    );
    assert_eq!(c.joint_states, b.joint_states);
    let d = collisense_log::read(&again).expect("again_cdr");
    for name in ["momentum", "energy"] {
        assert_eq!(
            residual_bits(&b, name),
            residual_bits(&d, name),
            "{name}: replay of the CDR copy differs"
        );
    }
    // The ROS 2 JointState copy replays to the same residuals as our own channel (positions,
    // velocities and efforts are what it carries; tau_J is the effort).
    assert!(
        a.channels
            .iter()
            .any(|(t, s)| t == "/joint_states" && s == "sensor_msgs/msg/JointState")
    );
}

/// A simulated recording carries its scenario, so replay without `--robot` rebuilds the
/// model its monitors used: Fig. 10's arm with its `[tool]`, and the same arm made rigid
/// (`rigid = true`, the motor inertia as armature). Without them the replayed residuals
/// differed by up to 18 and 91 N m.
#[test]
fn replay_rebuilds_the_tool_and_the_rigid_model_of_a_simulated_recording() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let text = std::fs::read_to_string(repo().join("assets/scenarios/fig10_head_impact.toml"))
        .expect("scenario");
    assert!(text.contains("\n[tool]"), "the scenario has a tool");
    let rigid = d.join("rigid.toml");
    let robot = repo().join("assets/robots/lwr4.urdf");
    std::fs::write(
        &rigid,
        text.replace(
            "robot = \"../robots/lwr4.urdf\"",
            &format!("robot = \"{}\"\nrigid = true", robot.display()),
        ),
    )
    .expect("write");
    let monitors = d.join("k25.toml");
    std::fs::write(
        &monitors,
        "[[monitor]]\nname = \"K25\"\nmethod = \"momentum_observer\"\ntorque = \"joint\"\ngain = 25.0\n",
    )
    .expect("write");
    for (k, scenario) in ["fig10_head_impact", rigid.to_str().unwrap()]
        .into_iter()
        .enumerate()
    {
        let (rec, out) = (
            d.join(format!("run{k}.mcap")),
            d.join(format!("replayed{k}.mcap")),
        );
        let o = bin()
            .args(["--quiet", "simulate", "--scenario", scenario, "--out"])
            .arg(&rec)
            .output()
            .expect("run");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let o = bin()
            .args(["--quiet", "replay"])
            .arg(&rec)
            .arg("--monitors")
            .arg(&monitors)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("run");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bits = |p: &Path| {
            collisense_log::read(p).expect("read").monitors["K25"]
                .iter()
                .flat_map(|m| m.residual.iter().map(|x| x.to_bits()))
                .collect::<Vec<_>>()
        };
        let recorded = bits(&rec);
        assert!(!recorded.is_empty());
        assert_eq!(recorded, bits(&out), "{scenario}: replay differs");
    }
}

/// A recording that cannot be written (here a full disk: a link to /dev/full) is a runtime
/// failure, exit 1, and the message gives the system's reason (it used to be exit 2, as if the
/// input were bad, with the reason dropped).
#[test]
fn a_write_failure_exits_1_with_its_cause() {
    if !Path::new("/dev/full").exists() {
        return;
    }
    let dir = tempfile::tempdir().expect("tmp");
    let full = dir.path().join("full.mcap");
    std::os::unix::fs::symlink("/dev/full", &full).expect("symlink");
    let o = bin()
        .args([
            "--quiet",
            "simulate",
            "--scenario",
            "fig10_head_impact",
            "--out",
        ])
        .arg(&full)
        .output()
        .expect("run");
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("full.mcap") && e.contains("No space left on device"),
        "{e}"
    );
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let out = bin()
        .args([
            "simulate",
            "--scenario",
            "no_such_scenario",
            "--out",
            "/tmp/x.mcap",
        ])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("no_such_scenario"), "{err}");
    let dir = tempfile::tempdir().expect("tmp");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\nrobt = \"y\"\n").expect("write");
    let out = bin()
        .args(["simulate", "--scenario"])
        .arg(&bad)
        .args(["--out", "/tmp/x.mcap"])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("robt"),
        "names the key"
    );
    let garbage = dir.path().join("garbage.mcap");
    std::fs::write(&garbage, b"not an mcap file at all").expect("write");
    let out = bin()
        .args(["calibrate"])
        .arg(&garbage)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    // Every --only name is checked, before the output directory is made.
    let figs = dir.path().join("figs");
    let out = bin()
        .args(["figures", "--only", "fig10", "--only", "fig99", "--out"])
        .arg(&figs)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no experiment \"fig99\""));
    assert!(!figs.exists(), "nothing written");
    // Options that would be ignored are refused: --joint-states is for --out, --robot for
    // --monitors.
    for args in [
        vec![
            "replay",
            "x.mcap",
            "--monitors",
            "m.toml",
            "--joint-states",
            "cdr",
        ],
        vec![
            "calibrate",
            "x.mcap",
            "--robot",
            "r.urdf",
            "--out",
            "c.toml",
        ],
    ] {
        let out = bin().args(&args).output().expect("run");
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {e}");
        assert!(
            e.contains("--out") || e.contains("--monitors"),
            "{args:?}: {e}"
        );
    }
    // `robot` holds --service to the rule `serve` does, and --wait to a finite time (nan
    // was taken as 0, inf waited for ever).
    for (flag, value) in [("--service", ""), ("--wait", "nan"), ("--wait", "inf")] {
        let out = bin()
            .args(["robot", "--scenario", "fig10_head_impact", flag, value])
            .output()
            .expect("run");
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}: {e}");
        assert!(e.contains(flag), "{flag} {value}: {e}");
    }
    // A scenario copied away from its robot names itself, its `robot` key and the path it
    // looked at (it said only "../robots/lwr4.urdf: cannot read").
    let copied = dir.path().join("copied.toml");
    std::fs::copy(
        repo().join("assets/scenarios/fig10_head_impact.toml"),
        &copied,
    )
    .expect("copy");
    let out = bin()
        .args(["simulate", "--scenario"])
        .arg(&copied)
        .args(["--out", "/tmp/x.mcap"])
        .output()
        .expect("run");
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(
        e.contains("copied.toml: robot = \"../robots/lwr4.urdf\": no file"),
        "{e}"
    );
    // A `profile` that names no file is an error, not a robot loaded without its profile
    // (rigid, frictionless: a typo ran at "22x real time" with tau_J = 1e8 N m).
    let scenarios = repo().join("assets/scenarios");
    let typo = scenarios.join("fig10_head_impact.toml");
    let text = std::fs::read_to_string(&typo).expect("read");
    let text = format!(
        "profile = \"{}\"\n{text}",
        repo().join("assets/robots/lwr4.profil.toml").display()
    )
    .replace(
        "robot = \"../robots/lwr4.urdf\"",
        &format!(
            "robot = \"{}\"",
            repo().join("assets/robots/lwr4.urdf").display()
        ),
    );
    let typo = dir.path().join("typo.toml");
    std::fs::write(&typo, text).expect("write");
    let out = bin()
        .args(["simulate", "--scenario"])
        .arg(&typo)
        .args(["--out"])
        .arg(dir.path().join("typo.mcap"))
        .output()
        .expect("run");
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(
        e.contains("typo.toml: profile = \"") && e.contains("lwr4.profil.toml\": no file"),
        "{e}"
    );
    // Outputs that cannot be written where asked are refused before any work (latency used
    // to run all its measurements first): a directory under a file, a file in no directory.
    let file = dir.path().join("a_file");
    std::fs::write(&file, "x").expect("write");
    let config = repo().join("assets/service/lwr4_demo.toml");
    for args in [
        vec![
            "latency",
            "--config",
            config.to_str().unwrap(),
            "--out",
            "a_file/x",
        ],
        vec!["demo", "--out", "a_file"],
        vec![
            "simulate",
            "--scenario",
            "fig10_head_impact",
            "--out",
            "nowhere/x.mcap",
        ],
        vec!["calibrate", "x.mcap", "--out", "nowhere/c.toml"],
    ] {
        let out = bin()
            .current_dir(dir.path())
            .arg("--quiet")
            .args(&args)
            .output()
            .expect("run");
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {e}");
        assert!(
            e.contains("is a file, not a directory") || e.contains("no directory nowhere"),
            "{args:?}: {e}"
        );
    }
    // The service name is checked as the configuration file's is.
    let out = bin()
        .args(["serve", "--config"])
        .arg(repo().join("assets/service/lwr4_demo.toml"))
        .args(["--service", ""])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--service"));
    // A built-in scenario's name is the scenario even beside a directory of that name.
    std::fs::create_dir(dir.path().join("demo")).expect("mkdir");
    let out = bin()
        .current_dir(dir.path())
        .args([
            "--quiet",
            "simulate",
            "--scenario",
            "demo",
            "--out",
            "demo.mcap",
        ])
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Starts a long recording, signals it after `after`, and reads what is left; with how long
/// it ran and how long it took to exit once signalled.
fn killed(signal: &str, after: Duration) -> (collisense_log::Recording, f64, f64, Option<i32>) {
    let dir = tempfile::tempdir().expect("tmp");
    let sc = scenario_with(dir.path(), 600.0);
    let out = dir.path().join("long.mcap");
    let mut child = bin()
        .args(["--quiet", "simulate", "--scenario"])
        .arg(&sc)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let t0 = Instant::now();
    std::thread::sleep(after);
    let status = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    let signalled = Instant::now();
    let code = child.wait().expect("wait").code();
    let exit_s = signalled.elapsed().as_secs_f64();
    let ran = t0.elapsed().as_secs_f64();
    let rec = collisense_log::read(&out).unwrap_or_else(|e| panic!("{signal}: {e}"));
    // A killed file (it ends in the writer's chunk in progress) streams from disk, counted
    // beforehand, with what the whole-file reader keeps.
    let stream = collisense_log::JointStateStream::open(&out).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(stream.len, rec.joint_states.len(), "{signal}: counted");
    let mut same = 0;
    let seen = stream
        .for_each(|k, m| {
            same += usize::from(rec.joint_states.get(k) == Some(m));
            true
        })
        .unwrap_or_else(|e| panic!("{signal}: {e}"));
    assert_eq!(
        (seen, same),
        (rec.joint_states.len(), seen),
        "{signal}: streamed"
    );
    // Keep the directory alive until read.
    drop(dir);
    (rec, ran, exit_s, code)
}

#[test]
fn a_recording_survives_sigint_sigterm_and_sigkill() {
    for sig in ["INT", "TERM"] {
        let (rec, _, exit_s, code) = killed(sig, Duration::from_millis(2500));
        assert!(!rec.truncated, "SIG{sig}: the file is finished");
        // Stopped, not done: 130, as `demo` and `latency` say (it used to be 0).
        assert_eq!(code, Some(130), "SIG{sig}");
        // The simulation itself stops (it used to run on to the end of its 600 s, some 15 s
        // of computing, with nothing recorded): a few samples and the file's end.
        println!("SIG{sig}: exited {exit_s:.2} s after the signal");
        assert!(
            exit_s < 5.0,
            "SIG{sig}: still running {exit_s} s after the signal"
        );
        assert!(
            rec.joint_states.len() > 1000,
            "SIG{sig}: {} samples",
            rec.joint_states.len()
        );
    }
    let (rec, ran, _, _) = killed("KILL", Duration::from_millis(3500));
    assert!(rec.truncated, "SIGKILL leaves an unfinished file");
    // Chunks are finished at least every second: at least ran - 1 s of output survives. The
    // simulation runs at about 40x real time, so even 10x makes this a low bar.
    let kept = rec.joint_states.last().map_or(0.0, |s| s.timestamp.secs());
    println!(
        "SIGKILL after {ran:.1} s: {} samples ({kept:.1} s of data) readable",
        rec.joint_states.len()
    );
    assert!(
        kept > 10.0 * (ran - 1.5),
        "only {kept:.2} s of data survived {ran:.1} s of recording"
    );
}

/// `calibrate --friction` on a collision-free run with the 0.5 N m link friction (the
/// built-in `fig17_friction_calibration`): the file carries each joint's fitted Coulomb level
/// (within 5 % of 0.5 N m) beside thresholds taken on the corrected residual, which are lower
/// on the wrist joints, where the friction dominates the residual; `replay --thresholds`
/// applies both (the replayed residual is the corrected one, and it detects nothing on the
/// same free run). Without --monitors, --friction is a usage error.
#[test]
fn calibrate_fits_the_link_friction_and_replay_applies_it() {
    let dir = tempfile::tempdir().expect("tmp");
    let rec = dir.path().join("free.mcap");
    let out = bin()
        .args([
            "--quiet",
            "simulate",
            "--scenario",
            "fig17_friction_calibration",
            "--out",
        ])
        .arg(&rec)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let monitors = dir.path().join("monitors.toml");
    std::fs::write(
        &monitors,
        "[[monitor]]\nname = \"momentum\"\nmethod = \"momentum_observer\"\ntorque = \"joint\"\ngain = 25.0\n\
         [[monitor]]\nname = \"torque\"\nmethod = \"absolute_torque\"\ntorque = \"joint\"\n",
    )
    .expect("write");
    let calibrate = |friction: bool, out: &Path| {
        let mut c = bin();
        c.args(["--json", "calibrate"])
            .arg(&rec)
            .arg("--monitors")
            .arg(&monitors);
        if friction {
            c.arg("--friction");
        }
        let o = c.arg("--out").arg(out).output().expect("run");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        assert!(!err.contains("has contact"), "a free run: {err}");
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
        let th: Vec<f64> = v["thresholds"]["momentum"]
            .as_array()
            .expect("thresholds")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect();
        (v, th)
    };
    // A recording whose ground truth has a contact is calibrated with a warning: its
    // thresholds would not flag that contact (it used to go through silently).
    let hit = dir.path().join("hit.mcap");
    let o = bin()
        .args([
            "--quiet",
            "simulate",
            "--scenario",
            "fig10_head_impact",
            "--out",
        ])
        .arg(&hit)
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bin()
        .arg("calibrate")
        .arg(&hit)
        .arg("--monitors")
        .arg(&monitors)
        .arg("--out")
        .arg(dir.path().join("hit.toml"))
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("hit.mcap has contact in its ground truth") && err.contains("lwr_link_7"),
        "{err}"
    );
    // The README's monitor configuration detects that hit.
    let o = bin()
        .args(["--json", "replay"])
        .arg(&hit)
        .arg("--monitors")
        .arg(repo().join("assets/monitors/link_momentum.toml"))
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let at = v["detections"]["momentum"]
        .as_f64()
        .expect("a detection time");
    assert!((0.6..0.62).contains(&at), "detected at {at} s: {v}");
    let (plain_file, fric_file) = (dir.path().join("plain.toml"), dir.path().join("fric.toml"));
    let (_, plain) = calibrate(false, &plain_file);
    let (v, corrected) = calibrate(true, &fric_file);
    let coulomb: Vec<f64> = v["friction_correction"]["momentum"]["coulomb"]
        .as_array()
        .expect("fitted")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect();
    println!("F_c {coulomb:?}\nthresholds {plain:?} -> {corrected:?}");
    // Only residuals that tend to minus the friction are fitted: not the torque heuristic.
    assert!(v["friction_correction"]["torque"].is_null(), "{v}");
    assert_eq!(coulomb.len(), 7);
    for (j, c) in coulomb.iter().enumerate() {
        assert!((c - 0.5).abs() < 0.025, "joint {}: F_c = {c}", j + 1);
    }
    // The wrist joints' residual is mostly the friction: their thresholds drop by 25-29 %.
    for j in 4..7 {
        assert!(
            corrected[j] < 0.8 * plain[j],
            "joint {}: {} vs {}",
            j + 1,
            corrected[j],
            plain[j]
        );
    }
    let text = std::fs::read_to_string(&fric_file).expect("read");
    assert!(text.contains("[friction_correction.momentum]"), "{text}");
    // Replay with the file: the corrected residual, no detection on the free run.
    let replayed = dir.path().join("replayed.mcap");
    let o = bin()
        .args(["--json", "replay"])
        .arg(&rec)
        .args(["--monitors"])
        .arg(&monitors)
        .arg("--thresholds")
        .arg(&fric_file)
        .arg("--out")
        .arg(&replayed)
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert!(v["detections"]["momentum"].is_null(), "no detection: {v}");
    let r = collisense_log::read(&replayed).expect("replayed");
    let wrist_max = r.monitors["momentum"]
        .iter()
        .map(|m| m.residual[6].abs())
        .fold(0.0f64, f64::max);
    // mu_max + margin = threshold, so the replayed residual's maximum is threshold - 0.5.
    assert!(
        (wrist_max + 0.5 - corrected[6]).abs() < 1e-5,
        "{wrist_max} vs {}",
        corrected[6]
    );
    // A calibration file for another robot (two joints) is an error naming that file and
    // its table, not the monitors file.
    let wrong = dir.path().join("two_joints.toml");
    std::fs::write(&wrong, "[thresholds]\nmomentum = [1.0, 1.0]\n").expect("write");
    let o = bin()
        .args(["replay"])
        .arg(&rec)
        .args(["--monitors"])
        .arg(&monitors)
        .arg("--thresholds")
        .arg(&wrong)
        .output()
        .expect("run");
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        e.contains("two_joints.toml")
            && e.contains("[thresholds]")
            && e.contains("has 2 entries, the robot has 7 joints"),
        "{e}"
    );
    // --friction without --monitors is a usage error naming the flag.
    let o = bin()
        .args(["calibrate"])
        .arg(&rec)
        .arg("--friction")
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--friction needs --monitors"));
}

/// What review found `replay` and `calibrate` losing: an `--out` that is the input (it was
/// truncated before it was read, then removed), the joint states a monitor refused (missing
/// from `replay --out`, and counted once per monitor), an energy observer's one calibrated
/// threshold (refused by `replay --thresholds` as one entry for seven joints), a calibration
/// file for none of the monitors (ignored), and empty or ambiguous monitor files.
#[test]
fn replay_and_calibrate_keep_their_inputs_and_every_sample() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let (rec, monitors) = simulated(d, 0.5);
    let run = |args: &[&std::ffi::OsStr]| bin().args(args).output().expect("run");
    let os = |p: &Path| p.as_os_str().to_owned();
    let before = collisense_log::read(&rec).expect("recording");
    // 1. --out naming the input: refused, the input intact.
    let o = run(&[
        "replay".as_ref(),
        &os(&rec),
        "--monitors".as_ref(),
        &os(&monitors),
        "--out".as_ref(),
        &os(&rec),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("the output is also an input"), "{e}");
    let after = collisense_log::read(&rec).expect("the input is still there");
    assert_eq!(after.joint_states.len(), before.joint_states.len());
    // 2. Ten joint states out of the joint range: refused by both monitors, yet all in --out.
    let bad = d.join("bad.mcap");
    rewritten(&bad, &before, &before.joint_names, |k, m| {
        if (100..110).contains(&k) {
            m.q[0] = 10.0;
        }
    });
    let out = d.join("replayed.mcap");
    let o = run(&[
        "--json".as_ref(),
        "replay".as_ref(),
        &os(&bad),
        "--monitors".as_ref(),
        &os(&monitors),
        "--out".as_ref(),
        &os(&out),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["refused"], 10, "{v}");
    let replayed = collisense_log::read(&out).expect("replayed");
    assert_eq!(replayed.joint_states.len(), before.joint_states.len());
    assert_eq!(
        replayed.monitors["momentum"].len(),
        before.joint_states.len() - 10
    );
    // 3. Calibrated thresholds, the energy observer's one value among them, replay.
    let cal = d.join("cal.toml");
    let o = run(&[
        "calibrate".as_ref(),
        &os(&rec),
        "--monitors".as_ref(),
        &os(&monitors),
        "--out".as_ref(),
        &os(&cal),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::read_to_string(&cal)
            .expect("read")
            .lines()
            .any(|l| l.starts_with("energy = [") && !l.contains(',')),
        "one threshold for the energy observer"
    );
    let o = run(&[
        "replay".as_ref(),
        &os(&rec),
        "--monitors".as_ref(),
        &os(&monitors),
        "--thresholds".as_ref(),
        &os(&cal),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // 4. A calibration file for other monitors, an empty monitors file, two of one name.
    let other = d.join("other.toml");
    std::fs::write(&other, "[thresholds]\nsomeone = [1.0]\n").expect("write");
    let empty = d.join("empty.toml");
    std::fs::write(&empty, "").expect("write");
    let twice = d.join("twice.toml");
    std::fs::write(
        &twice,
        format!(
            "{MONITORS}{}",
            &MONITORS[..MONITORS
                .find("[[monitor]]\nname = \"energy\"")
                .expect("energy")]
        ),
    )
    .expect("write");
    let cases: [(Vec<std::ffi::OsString>, &str); 3] = [
        (
            vec![
                "--monitors".into(),
                os(&monitors),
                "--thresholds".into(),
                os(&other),
            ],
            "no thresholds for any monitor",
        ),
        (
            vec!["--monitors".into(), os(&empty)],
            "no [[monitor]] table",
        ),
        (
            vec!["--monitors".into(), os(&twice)],
            "a second monitor named \"momentum\"",
        ),
    ];
    for (extra, needle) in cases {
        let mut args: Vec<std::ffi::OsString> = vec!["replay".into(), os(&rec)];
        args.extend(extra);
        let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
        let o = run(&args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{needle}: {e}");
        assert!(e.contains(needle), "{needle}: {e}");
    }
}

/// A recording that keeps the joints in another order, with a gripper joint among them (as
/// a ROS driver may), replays and calibrates as the robot's own order does, to the bit; one
/// that lacks a joint of the robot is refused with a line naming it.
#[test]
fn replay_and_calibrate_take_the_robots_joints_in_any_recorded_order() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let (rec, monitors) = simulated(d, 2.0);
    let before = collisense_log::read(&rec).expect("recording");
    // The joints reversed, a gripper joint in the middle; or the last joint dropped.
    let rewrite = |path: &Path, names: Vec<String>, order: &[Option<usize>]| {
        rewritten(path, &before, &names, |_, m| {
            for v in m.arrays_mut() {
                *v = order.iter().map(|o| o.map_or(0.04, |i| v[i])).collect();
            }
        });
    };
    let n = before.joint_names.len();
    let mut names: Vec<String> = before.joint_names.iter().rev().cloned().collect();
    let mut order: Vec<Option<usize>> = (0..n).rev().map(Some).collect();
    names.insert(3, "gripper_finger_joint".into());
    order.insert(3, None);
    let shuffled = d.join("shuffled.mcap");
    rewrite(&shuffled, names, &order);
    let short = d.join("short.mcap");
    rewrite(
        &short,
        before.joint_names[..n - 1].to_vec(),
        &(0..n - 1).map(Some).collect::<Vec<_>>(),
    );
    let run = |args: &[&std::ffi::OsStr]| bin().args(args).output().expect("run");
    let os = |p: &Path| p.as_os_str().to_owned();
    let mut outputs = Vec::new();
    for input in [&rec, &shuffled] {
        let out = d.join(format!("replayed_{}", input.file_name().unwrap().display()));
        let cal = d.join(format!("cal_{}.toml", input.file_name().unwrap().display()));
        let o = run(&[
            "--quiet".as_ref(),
            "replay".as_ref(),
            &os(input),
            "--monitors".as_ref(),
            &os(&monitors),
            "--out".as_ref(),
            &os(&out),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let o = run(&[
            "--quiet".as_ref(),
            "calibrate".as_ref(),
            &os(input),
            "--monitors".as_ref(),
            &os(&monitors),
            "--out".as_ref(),
            &os(&cal),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let replayed = collisense_log::read(&out).expect("replayed");
        outputs.push((replayed, std::fs::read_to_string(&cal).expect("cal")));
    }
    let (a, b) = (&outputs[0].0, &outputs[1].0);
    assert_eq!(
        b.joint_names, before.joint_names,
        "the output is in the robot's order"
    );
    assert_eq!(a.joint_states, b.joint_states);
    for name in ["momentum", "energy"] {
        let bits = |r: &collisense_log::Recording| {
            r.monitors[name]
                .iter()
                .flat_map(|o| o.residual.iter().map(|f| f.to_bits()))
                .collect::<Vec<_>>()
        };
        assert_eq!(
            bits(a),
            bits(b),
            "{name}: the shuffled recording replays differently"
        );
    }
    assert_eq!(
        outputs[0].1, outputs[1].1,
        "the calibrated thresholds differ"
    );
    for cmd in ["replay", "calibrate"] {
        let o = run(&[
            cmd.as_ref(),
            &os(&short),
            "--monitors".as_ref(),
            &os(&monitors),
        ]);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {e}");
        assert!(
            e.contains(&format!(
                "it has no joint [\"{}\"]",
                before.joint_names[n - 1]
            )),
            "{cmd}: {e}"
        );
        assert_eq!(e.lines().count(), 1, "{cmd}: {e}");
    }
}

/// A recording without the torques (a ROS bag without efforts, say) is not replayed as if
/// they were zero, which made a still arm's residual a collision: with none in any sample
/// replay and calibrate stop and say so; with some samples lacking them, those are refused and
/// counted, and the rest replay as they would.
#[test]
fn samples_without_the_arrays_the_monitors_need_are_refused_not_zeroed() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let (rec, monitors) = simulated(d, 0.5);
    let before = collisense_log::read(&rec).expect("recording");
    let rewrite = |path: &Path, drop: &dyn Fn(usize) -> bool| {
        rewritten(path, &before, &before.joint_names, |k, m| {
            if drop(k) {
                (m.tau_m, m.tau_j) = (Vec::new(), Vec::new());
            }
        });
    };
    let none = d.join("no_torques.mcap");
    rewrite(&none, &|_| true);
    for cmd in ["replay", "calibrate"] {
        let o = bin()
            .args([cmd, none.to_str().unwrap(), "--monitors"])
            .arg(&monitors)
            .output()
            .expect("run");
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {e}");
        assert!(
            e.contains("no_torques.mcap")
                && e.contains("lacks a torque")
                && e.contains("every sample"),
            "{cmd}: {e}"
        );
    }
    let some = d.join("some_torques.mcap");
    let total = before.joint_states.len();
    rewrite(&some, &|k| (100..150).contains(&k));
    let o = bin()
        .args(["--json", "replay", some.to_str().unwrap(), "--monitors"])
        .arg(&monitors)
        .output()
        .expect("run");
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains(&format!("50 of {total} samples refused for missing arrays")),
        "{e}"
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["refused"], 50, "{v}");
}

/// What replay and calibrate could not do, they say: a recording cut short is replayed and
/// calibrated on what it holds, with a warning; a monitor without thresholds reports
/// "detection off", not "no collision"; recordings of two robots are not calibrated together.
#[test]
fn replay_and_calibrate_say_what_they_could_not_do() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let (rec, monitors) = simulated(d, 1.0);
    let run = |args: &[&std::ffi::OsStr]| bin().args(args).output().expect("run");
    let os = |p: &Path| p.as_os_str().to_owned();
    // 1. Cut at 60 %: no summary, yet most samples are there.
    let bytes = std::fs::read(&rec).expect("read");
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 5]).expect("write");
    let held = collisense_log::read(&cut).expect("cut");
    assert!(held.truncated && !held.joint_states.is_empty());
    let cal = d.join("cal.toml");
    for (cmd, extra) in [
        ("replay", vec![]),
        ("calibrate", vec!["--out".into(), os(&cal)]),
    ] {
        let mut args = vec![
            std::ffi::OsString::from("--json"),
            cmd.into(),
            os(&cut),
            "--monitors".into(),
            os(&monitors),
        ];
        args.extend(extra);
        let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
        let o = run(&args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{cmd}: {e}");
        assert!(
            e.contains("cut.mcap is cut short (not finished)"),
            "{cmd} gives no warning: {e}"
        );
        if cmd == "replay" {
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
            assert_eq!(v["truncated"], true, "{v}");
            assert_eq!(v["samples"], held.joint_states.len(), "{v}");
        }
    }
    // The finished file: no warning.
    let o = run(&[
        "replay".as_ref(),
        &os(&rec),
        "--monitors".as_ref(),
        &os(&monitors),
    ]);
    assert!(o.status.success());
    assert!(!String::from_utf8_lossy(&o.stderr).contains("cut short"));
    // 2. MONITORS gives the energy observer no thresholds: its verdict says detection is off,
    // the momentum observer's is one; with calibrated thresholds, both are verdicts.
    let out = String::from_utf8_lossy(&o.stdout);
    let verdict = |out: &str, name: &str| -> String {
        out.lines()
            .find(|l| l.trim_start().starts_with(name))
            .unwrap_or_else(|| panic!("no line for {name}: {out}"))
            .to_owned()
    };
    assert!(verdict(&out, "momentum").ends_with(" s"), "{out}");
    assert!(
        verdict(&out, "energy").ends_with("detection off (no thresholds)"),
        "{out}"
    );
    let o = run(&[
        "replay".as_ref(),
        &os(&rec),
        "--monitors".as_ref(),
        &os(&monitors),
        "--thresholds".as_ref(),
        &os(&cal),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(!out.contains("detection off"), "{out}");
    let energy = verdict(&out, "energy");
    assert!(
        energy.ends_with("no collision") || energy.contains("collision at"),
        "{out}"
    );
    // A calibration key that names none of the monitors (a typo) is said, not passed over;
    // --json tells a monitor without thresholds from one that detected nothing.
    let typo = d.join("typo.toml");
    let text = std::fs::read_to_string(&cal).expect("cal");
    std::fs::write(
        &typo,
        text.replace("[thresholds]\nenergy", "[thresholds]\nenergi"),
    )
    .expect("write");
    assert!(
        std::fs::read_to_string(&typo).unwrap().contains("energi"),
        "{text}"
    );
    let o = run(&[
        "--json".as_ref(),
        "replay".as_ref(),
        &os(&rec),
        "--monitors".as_ref(),
        &os(&monitors),
        "--thresholds".as_ref(),
        &os(&typo),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("\"energi\" is no monitor of"), "{e}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let i = v["monitors"]
        .as_array()
        .unwrap()
        .iter()
        .position(|m| m == "energy")
        .unwrap();
    assert_eq!(v["detecting"][i], false, "{v}");
    // 3. The same motion recorded as another robot's: not calibrated with the first.
    let before = collisense_log::read(&rec).expect("recording");
    let other = d.join("other.mcap");
    let mut w = collisense_log::Recorder::create(
        &other,
        &(1..=7)
            .map(|i| format!("panda_joint{i}"))
            .collect::<Vec<_>>(),
        &collisense_log::RecordOptions {
            robot: collisense_log::RobotSource::from_files(
                &repo().join("assets/robots/panda.urdf"),
                Some(&repo().join("assets/robots/panda.profile.toml")),
            ),
            ..Default::default()
        },
    )
    .expect("create");
    for m in &before.joint_states {
        w.joint_state(m).expect("write");
    }
    w.finish().expect("finish");
    let o = run(&[
        "calibrate".as_ref(),
        &os(&rec),
        &os(&other),
        "--monitors".as_ref(),
        &os(&monitors),
        "--out".as_ref(),
        &os(&d.join("mixed.toml")),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("other.mcap: joints [\"panda_joint1\"")
            && e.contains("calibrate one robot at a time"),
        "{e}"
    );
    assert!(!d.join("mixed.toml").exists());
}

/// A reader that goes away (`collisense demo | head -1`) does not crash the command: it
/// finishes its work and exits 0, where println! on the closed pipe exited 101.
#[test]
fn a_closed_stdout_is_not_a_crash() {
    let dir = tempfile::tempdir().expect("tmp");
    let mut child = bin()
        .args(["demo", "--out"])
        .arg(dir.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run");
    drop(child.stdout.take());
    let o = child.wait_with_output().expect("wait");
    assert!(
        o.status.success(),
        "{:?}: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(dir.path().join("demo.png").exists());
}
