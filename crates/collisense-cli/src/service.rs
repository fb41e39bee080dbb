//! `serve`, `robot` and `latency`: the shared-memory service beside a controller, a simulated
//! robot publishing in real time, and the round-trip measurement against a bare echo.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use collisense_service::config::ServeConfig;
use collisense_service::ipc::{self, JointStatePublisher, Names};
use collisense_service::latency::{self, Stats};
use collisense_service::messages::{JointStateMsg, MAX_DOF, fields};
use collisense_service::serve::{self, Mode};
use collisense_sim::Runner;
use collisense_sim::experiments::{Panel, Series};

use crate::{Failure, Ui, load_scenario, runtime, stop_flag, usage};

/// Where `serve` records: as its configuration says, to another file, or nowhere.
#[derive(Clone, Copy, Debug)]
pub enum Recording<'a> {
    /// The configuration's `record`.
    AsConfigured,
    /// This file.
    To(&'a Path),
    /// Nowhere.
    Off,
}

impl<'a> Recording<'a> {
    /// From `--record FILE` and `--no-record`.
    pub fn from_args(record: Option<&'a Path>, no_record: bool) -> Self {
        match (record, no_record) {
            (_, true) => Recording::Off,
            (Some(p), false) => Recording::To(p),
            (None, false) => Recording::AsConfigured,
        }
    }
}

fn load_config(
    path: &Path,
    service: Option<&str>,
    record: Recording,
) -> Result<(ServeConfig, String), Failure> {
    let mut cfg = ServeConfig::from_file(path)?;
    if let Some(s) = service {
        // The same rule as the configuration file's `service`.
        if s.is_empty() || s.len() > 200 {
            return Err(usage("--service: 1 to 200 characters"));
        }
        cfg.service = s.to_owned();
    }
    match record {
        Recording::AsConfigured => {}
        Recording::To(p) => cfg.record = Some(p.to_owned()),
        Recording::Off => cfg.record = None,
    }
    Ok((cfg, path.display().to_string()))
}

/// `collisense serve`: answers every joint state until SIGINT/SIGTERM.
pub fn serve(
    ui: &Ui,
    config: &Path,
    service: Option<&str>,
    record: Recording,
    echo: bool,
) -> Result<serde_json::Value, Failure> {
    let (cfg, file) = load_config(config, service, record)?;
    let stop = stop_flag();
    let quiet = ui.quiet;
    let mut log = |s: &str| {
        if !quiet {
            eprintln!("collisense serve: {s}");
        }
    };
    let json = ui.json;
    let mut ready = |n: &Names| {
        // One line on stdout for whoever started us: the services exist now. With --json it
        // is a JSON object too, so stdout stays a stream of JSON values (the summary follows).
        if json {
            crate::out(&serde_json::json!({ "ready": n.joint_state }).to_string());
        } else {
            crate::out(&format!("ready {}", n.joint_state));
        }
    };
    let mode = if echo { Mode::Echo } else { Mode::Monitor };
    let s = serve::run(&cfg, &file, mode, &stop, &mut ready, &mut log).map_err(|e| match e {
        serve::ServeError::Load(e) => Failure::from(e),
        other => runtime(other.to_string()),
    })?;
    let summary = serde_json::json!({
        "service": cfg.service,
        "mode": if echo { "echo" } else { "monitor" },
        "seconds": s.seconds,
        "received": s.counters.received,
        "answered": s.answered,
        "refused": s.counters.refused,
        "missed": s.counters.missed,
        "restarts": s.counters.restarts,
        "duplicates": s.counters.duplicates,
        "reordered": s.counters.reordered,
        "detections": s.counters.detections,
        "send_errors": s.send_errors,
        "recording_dropped": s.recording_dropped,
        "recording": s.recording.map(|p| p.display().to_string()),
        "recording_error": s.recording_error,
    });
    match &s.recording_error {
        // The run's summary still goes out; the exit status says the recording failed.
        Some(e) => {
            if ui.json {
                crate::print_json(&summary);
            }
            Err(runtime(format!("serve: recording: {e}")))
        }
        None => Ok(summary),
    }
}

/// `collisense robot`: plays a scenario in real time and publishes its measured joint states.
pub fn robot(
    ui: &Ui,
    scenario: &str,
    service: &str,
    speed: f64,
    wait_s: f64,
) -> Result<serde_json::Value, Failure> {
    if !(speed.is_finite() && speed > 0.0) {
        return Err(usage(format!("--speed: must be > 0, got {speed}")));
    }
    if !(wait_s.is_finite() && wait_s >= 0.0) {
        return Err(usage(format!(
            "--wait: must be finite and >= 0 s, got {wait_s}"
        )));
    }
    // The rule `serve` holds its --service to, so the two always meet.
    if service.is_empty() || service.len() > 200 {
        return Err(usage("--service: 1 to 200 characters"));
    }
    let (sc, robot, file) = load_scenario(scenario)?;
    let mut runner = Runner::new(&sc, robot.clone(), &file)?;
    let names = Names::new(service);
    let node = ipc::node(&format!("collisense-robot-{}", std::process::id()))
        .map_err(|e| runtime(e.to_string()))?;
    let publisher = JointStatePublisher::open(&node, &names).map_err(|e| runtime(e.to_string()))?;
    let stop = stop_flag();
    // Wait (a while) for the service, so the first samples are not published into the void.
    let t_wait = Instant::now();
    while publisher.subscribers() == 0
        && t_wait.elapsed().as_secs_f64() < wait_s
        && !stop.load(Ordering::Relaxed)
    {
        std::thread::sleep(Duration::from_millis(5));
    }
    let waited_for_service = publisher.subscribers() > 0;
    ui.say(&format!(
        "collisense robot: {} on {} at {speed}x real time{}",
        sc.name,
        names.joint_state,
        if waited_for_service {
            ""
        } else {
            " (no service listening yet)"
        }
    ));
    let n = robot.model.dof();
    let bar = ui.bar(runner.samples(), &sc.name);
    let start_ns = ipc::monotonic_ns() + 2_000_000;
    let mut seq = 0u64;
    let mut late = 0u64;
    let mut error: Option<String> = None;
    let mut first_contact: Option<(f64, String)> = None;
    let mut stopped = false;
    runner.run(
        |s| {
            if error.is_some() || stopped {
                return;
            }
            if stop.load(Ordering::Relaxed) {
                stopped = true;
                return;
            }
            if first_contact.is_none() {
                if let Some(c) = s.truth.contacts.first() {
                    first_contact = Some((
                        s.measured.t,
                        robot.body_links.get(c.body).cloned().unwrap_or_default(),
                    ));
                }
            }
            // The sample's time on the monotonic clock, and when it is due (at `speed`).
            let stamp_ns = start_ns + (s.measured.t * 1e9).round() as u64;
            let due = start_ns + (s.measured.t / speed * 1e9).round() as u64;
            loop {
                let now = ipc::monotonic_ns();
                if now >= due {
                    if now > due + 1_000_000 {
                        late += 1;
                    }
                    break;
                }
                if due - now > 200_000 {
                    std::thread::sleep(Duration::from_nanos(due - now - 150_000));
                } else {
                    std::hint::spin_loop();
                }
            }
            let mut m = JointStateMsg {
                seq,
                stamp_ns,
                dof: n as u32,
                fields: fields::ALL,
                ..Default::default()
            };
            for i in 0..n.min(MAX_DOF) {
                m.q[i] = s.measured.q[i];
                m.qd[i] = s.measured.qd[i];
                m.qdd[i] = s.measured.qdd[i];
                m.theta[i] = s.measured.theta[i];
                m.theta_dot[i] = s.measured.theta_dot[i];
                m.tau_m[i] = s.measured.tau_m[i];
                m.tau_j[i] = s.measured.tau_j[i];
            }
            if let Err(e) = publisher.publish(&m) {
                error = Some(e.to_string());
            }
            seq += 1;
        },
        |k, _| {
            if k % 100 == 0 {
                bar.set_position(k as u64);
            }
        },
    );
    bar.finish_and_clear();
    if let Some(e) = error {
        return Err(runtime(e));
    }
    if stopped {
        // As simulate, demo and latency: a run stopped by a signal exits 130.
        return Err(crate::Failure {
            code: crate::INTERRUPTED,
            message: format!("robot interrupted after publishing {seq} samples"),
        });
    }
    Ok(serde_json::json!({
        "scenario": sc.name,
        "service": service,
        "published": seq,
        "late": late,
        "first_contact_s": first_contact.as_ref().map(|c| c.0),
        "first_contact_seq": first_contact.as_ref().map(|c| (c.0 * sc.sample_rate).round() as u64),
        "contact_link": first_contact.map(|c| c.1),
        "waited_for_service": waited_for_service,
    }))
}

struct ServeChild {
    child: Child,
    /// Kept open: the child prints its summary there when it stops.
    stdout: BufReader<std::process::ChildStdout>,
}

impl ServeChild {
    /// Starts `collisense serve` (this binary) and waits for its "ready" line.
    fn start(config: &Path, service: &str, echo: bool) -> Result<Self, Failure> {
        let exe = std::env::current_exe().map_err(|e| runtime(e.to_string()))?;
        let mut cmd = Command::new(exe);
        // Measured without a recorder, and never over the configuration's recording.
        cmd.args(["--quiet", "--json", "serve", "--config"])
            .arg(config)
            .args(["--service", service, "--no-record"]);
        if echo {
            cmd.arg("--echo");
        }
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| runtime(format!("starting serve: {e}")))?;
        let out = child
            .stdout
            .take()
            .ok_or_else(|| runtime("serve: no stdout"))?;
        let mut stdout = BufReader::new(out);
        let mut line = String::new();
        stdout
            .read_line(&mut line)
            .map_err(|e| runtime(e.to_string()))?;
        let ready = serde_json::from_str::<serde_json::Value>(&line)
            .is_ok_and(|v| v.get("ready").is_some());
        if !ready {
            let _ = child.kill();
            return Err(runtime(format!("serve did not start: {line:?}")));
        }
        Ok(ServeChild { child, stdout })
    }

    fn stop(mut self) -> Result<(), Failure> {
        // SAFETY: sending SIGTERM to our own child process.
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        let mut rest = String::new();
        let _ = std::io::Read::read_to_string(&mut self.stdout, &mut rest);
        let st = self.child.wait().map_err(|e| runtime(e.to_string()))?;
        if !st.success() {
            return Err(runtime(format!("serve exited with {st}")));
        }
        Ok(())
    }
}

impl Drop for ServeChild {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn row(s: &Stats, what: &str) -> String {
    format!(
        "| {what} | {:.0} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} |",
        s.rate_hz, s.published, s.lost, s.late, s.p50_us, s.p99_us, s.p999_us, s.max_us
    )
}

/// The most samples one latency run may send (16 bytes of bookkeeping each).
const MAX_LATENCY_SAMPLES: f64 = 1e8;

/// The fastest rate `latency` runs at [Hz]: a 10 us period, ten times any robot's, and the
/// publisher's 2 s trajectory at it is 184 MB.
const MAX_LATENCY_RATE_HZ: f64 = 1e5;

/// `collisense latency`: the round trip of `serve` against a bare iceoryx2 echo, in one run;
/// then the rates it holds with zero loss.
pub fn latency(
    ui: &Ui,
    config: &Path,
    seconds: f64,
    rate: f64,
    rates: &[f64],
    rate_seconds: f64,
    out: Option<&Path>,
) -> Result<serde_json::Value, Failure> {
    if let Some(dir) = out {
        crate::output_dir(dir)?;
    }
    let ok = |x: f64| x.is_finite() && x > 0.0;
    if !(ok(seconds) && ok(rate) && ok(rate_seconds) && rates.iter().all(|r| ok(*r))) {
        return Err(usage(
            "--seconds, --rate, --rates and --rate-seconds must be finite and > 0",
        ));
    }
    // The publisher holds 2 s of trajectory (920 B a message) in memory: 2e9 Hz aborted on
    // a 3.7 TB allocation and left the serve child running.
    let fastest = rates.iter().fold(rate, |m, &r| m.max(r));
    if fastest > MAX_LATENCY_RATE_HZ {
        return Err(usage(format!(
            "--rate and --rates: at most {MAX_LATENCY_RATE_HZ:.0e} Hz, got {fastest:.3e}"
        )));
    }
    // Each run keeps two numbers per sample.
    let longest = (seconds * rate).max(rates.iter().fold(0.0, |m, r| m.max(r * rate_seconds)));
    if longest > MAX_LATENCY_SAMPLES {
        return Err(usage(format!(
            "a run of {longest:.3e} samples (--seconds x --rate, --rate-seconds x --rates): at most {MAX_LATENCY_SAMPLES:.0e}"
        )));
    }
    let (cfg, _) = load_config(config, None, Recording::Off)?;
    let robot = cfg.load_robot()?;
    let stop = stop_flag();
    let prefix = format!("collisense_latency_{}", std::process::id());
    let run = |echo: bool, rate: f64, secs: f64, tag: &str| -> Result<(Stats, Vec<f64>), Failure> {
        let service = format!("{prefix}_{tag}");
        // Built before the child starts: nothing that fails here can leave it running.
        let traj = latency::trajectory(&robot, rate, 2.0);
        let child = ServeChild::start(config, &service, echo)?;
        let bar = ui.bar(1000, &format!("{tag} {rate:.0} Hz"));
        let r = latency::measure(&Names::new(&service), &traj, rate, secs, &stop, &mut |f| {
            bar.set_position((f * 1000.0) as u64)
        });
        bar.finish_and_clear();
        child.stop()?;
        r.map_err(|e| runtime(e.to_string()))
    };
    let (echo, echo_rtt) = run(true, rate, seconds, "echo")?;
    let (mon, mon_rtt) = run(false, rate, seconds, "serve")?;
    let mut ramp = Vec::new();
    for &r in rates {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let (s, _) = run(false, r, rate_seconds, &format!("rate{r:.0}"))?;
        ramp.push(s);
    }
    // Zero loss: every published sample answered (late publishes are the client's, not the
    // service's, and are reported beside).
    let best = ramp
        .iter()
        .take_while(|s| s.lost == 0)
        .map(|s| s.rate_hz)
        .fold(f64::NAN, f64::max);
    let mut table = vec![
        "| run | rate [Hz] | published | lost | late publishes | p50 [us] | p99 [us] | p99.9 [us] | max [us] |".to_owned(),
        "|---|---|---|---|---|---|---|---|---|".to_owned(),
        row(&echo, "bare iceoryx2 echo"),
        row(&mon, &format!("serve ({})", cfg.monitor_name())),
    ];
    for s in &ramp {
        table.push(row(s, "serve, rate ramp"));
    }
    let ratio50 = mon.p50_us / echo.p50_us;
    let ratio99 = mon.p99_us / echo.p99_us;
    let text = format!(
        "{}\n\nserve / echo: p50 {ratio50:.2}x, p99 {ratio99:.2}x; highest rate with zero loss: {best:.0} Hz\n",
        table.join("\n")
    );
    ui.say(&text);
    if stop.load(Ordering::Relaxed) {
        // The runs cut short measured nothing worth a report: keep the one there.
        return Err(Failure {
            code: crate::INTERRUPTED,
            message: "latency interrupted: no report written".into(),
        });
    }
    if let Some(dir) = out {
        std::fs::create_dir_all(dir).map_err(|e| runtime(format!("{}: {e}", dir.display())))?;
        write_report(dir, &cfg, &text, &echo_rtt, &mon_rtt, rate)?;
    }
    let js = |s: &Stats| serde_json::json!({"rate_hz": s.rate_hz, "published": s.published, "answered": s.answered, "lost": s.lost, "late": s.late, "flagged": s.flagged, "p50_us": s.p50_us, "p99_us": s.p99_us, "p999_us": s.p999_us, "max_us": s.max_us, "mean_us": s.mean_us});
    Ok(serde_json::json!({
        "echo": js(&echo),
        "serve": js(&mon),
        "ratio_p50": ratio50,
        "ratio_p99": ratio99,
        "ramp": ramp.iter().map(js).collect::<Vec<_>>(),
        "max_zero_loss_rate_hz": if best.is_finite() { serde_json::json!(best) } else { serde_json::Value::Null },
    }))
}

fn write_report(
    dir: &Path,
    cfg: &ServeConfig,
    text: &str,
    echo: &[f64],
    mon: &[f64],
    rate: f64,
) -> Result<(), Failure> {
    let cdf = |v: &[f64], name: &str| {
        let mut s: Vec<f64> = v
            .iter()
            .copied()
            .filter(|x| x.is_finite() && *x > 0.0)
            .collect();
        s.sort_by(f64::total_cmp);
        let n = s.len().max(1) as f64;
        let step = (s.len() / 2000).max(1);
        let mut pts: Vec<(f64, f64)> = s
            .iter()
            .enumerate()
            .step_by(step)
            .map(|(i, x)| (x.log10(), (i + 1) as f64 / n))
            .collect();
        if let Some(&x) = s.last() {
            pts.push((x.log10(), 1.0));
        }
        Series {
            name: name.into(),
            points: pts,
        }
    };
    // Per second of the run: a percentile of the round trips in that second (log10 us).
    let per_second = |v: &[f64], p: f64, name: &str| {
        let per = rate.round().max(1.0) as usize;
        let points = v
            .chunks(per)
            .enumerate()
            .filter_map(|(k, c)| {
                let mut s: Vec<f64> = c
                    .iter()
                    .copied()
                    .filter(|x| x.is_finite() && *x > 0.0)
                    .collect();
                s.sort_by(f64::total_cmp);
                let i = ((p / 100.0) * (s.len().max(1) - 1) as f64).round() as usize;
                s.get(i).map(|x| (k as f64 + 0.5, x.log10()))
            })
            .collect();
        Series {
            name: name.into(),
            points,
        }
    };
    let panels = vec![
        Panel {
            title: "round trip, cumulative distribution".into(),
            x_label: "log10 round trip [us]".into(),
            y_label: "fraction of samples".into(),
            series: vec![
                cdf(echo, "bare iceoryx2 echo"),
                cdf(mon, &format!("serve ({})", cfg.monitor_name())),
            ],
        },
        Panel {
            title: "round trip over the run, per second".into(),
            x_label: "t [s]".into(),
            y_label: "log10 round trip [us]".into(),
            series: vec![
                per_second(echo, 50.0, "echo p50"),
                per_second(mon, 50.0, "serve p50"),
                per_second(echo, 99.0, "echo p99"),
                per_second(mon, 99.0, "serve p99"),
                per_second(echo, 100.0, "echo max"),
                per_second(mon, 100.0, "serve max"),
            ],
        },
    ];
    let png = dir.join("latency.png");
    crate::plot::write_png(
        &png,
        &format!("collisense serve vs a bare iceoryx2 echo at {rate:.0} Hz"),
        &panels,
    )
    .map_err(runtime)?;
    let md = format!(
        "# Round-trip latency of `collisense serve`\n\nGenerated by `collisense latency`: a client publishes joint states at a fixed rate and times each answer; the same client and message sizes against `serve --echo` (no computation) give the transport's own figures, measured in the same run.\n\n{text}\n![latency](latency.png)\n"
    );
    std::fs::write(dir.join("latency.md"), md).map_err(|e| runtime(e.to_string()))?;
    Ok(())
}

/// The default latency rates.
pub fn default_rates() -> Vec<f64> {
    vec![1000.0, 2000.0, 4000.0, 8000.0, 16000.0]
}
