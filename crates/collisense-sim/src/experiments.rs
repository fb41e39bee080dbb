//! The survey's Section VII experiments, each from its scenario file, as reports: the numbers
//! the tests check, a table, the paper's number beside ours, and time series to plot. The
//! tests (`tests/paper_experiments.rs`) and `collisense figures` both call these.

use std::collections::BTreeMap;

use collisense_core::identification::{DampingConfig, virtual_wrist_sensor};
use collisense_core::isolation::{Surface, contact_on_axis, line_of_action, wrench_at_link};
use collisense_core::monitor::{FrictionFit, FrictionParameters};
use collisense_core::spatial::Vec3;
use collisense_core::{JointVector, Workspace, dynamics};
use collisense_model::monitors::{FrictionCorrectionConfig, PerJoint};
use collisense_model::{LoadError, Robot};

use crate::scenario::{LINK_COULOMB_FRICTION, RunSample, Runner, Scenario};
use crate::sensors::Effects;
use crate::trajectory::{Quintic, Trajectory};

const N: usize = 7;
type V = JointVector<N>;

/// Loads a scenario by name (`fig10_head_impact`) with its robot: from files or built in.
pub trait ScenarioSource {
    /// The scenario, its robot (profile loaded) and the name that errors use.
    fn load(&self, name: &str) -> Result<(Scenario, Robot<N>, String), LoadError>;
}

/// Scenarios from a directory of files (`assets/scenarios`), robots relative to them.
pub struct Directory(pub std::path::PathBuf);

impl ScenarioSource for Directory {
    fn load(&self, name: &str) -> Result<(Scenario, Robot<N>, String), LoadError> {
        let path = self.0.join(format!("{name}.toml"));
        let sc = Scenario::from_file(&path)?;
        let (urdf, profile) = sc.robot_paths(&self.0);
        sc.check_profile(&self.0, &path.display().to_string())?;
        let robot = Robot::<N>::from_urdf(&urdf, profile.as_deref())?;
        Ok((sc, robot, path.display().to_string()))
    }
}

/// One time series.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend.
    pub name: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
}

/// One panel of a figure.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Title.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// Series.
    pub series: Vec<Series>,
}

/// What an experiment shows.
#[derive(Clone, Debug, Default)]
pub struct Report {
    /// Short id (`fig10`).
    pub id: String,
    /// Title.
    pub title: String,
    /// What the survey reports.
    pub paper: String,
    /// What this run shows, in one line.
    pub ours: String,
    /// A table, first row the header.
    pub table: Vec<Vec<String>>,
    /// Panels of the figure.
    pub panels: Vec<Panel>,
    /// Named numbers (for the tests).
    pub metrics: BTreeMap<String, f64>,
    /// Whether the survey's claim is reproduced here (set by the experiment).
    pub reproduced: bool,
}

impl Report {
    fn metric(&mut self, k: &str, v: f64) {
        self.metrics.insert(k.to_owned(), v);
    }

    /// A named number.
    pub fn get(&self, k: &str) -> f64 {
        self.metrics.get(k).copied().unwrap_or(f64::NAN)
    }

    /// The table as Markdown.
    pub fn markdown_table(&self) -> String {
        let mut s = String::new();
        for (i, row) in self.table.iter().enumerate() {
            s += &format!("| {} |\n", row.join(" | "));
            if i == 0 {
                s += &format!(
                    "|{}|\n",
                    row.iter().map(|_| "---").collect::<Vec<_>>().join("|")
                );
            }
        }
        s
    }
}

fn run(
    sc: &Scenario,
    robot: Robot<N>,
    file: &str,
) -> Result<(Runner<N>, Vec<RunSample<N>>), LoadError> {
    let mut r = Runner::new(sc, robot, file)?;
    let s = r.collect();
    Ok((r, s))
}

fn max_abs_over(
    samples: &[RunSample<N>],
    from: f64,
    to: f64,
    f: impl Fn(&RunSample<N>) -> f64,
) -> f64 {
    samples
        .iter()
        .filter(|s| s.measured.t >= from && s.measured.t < to)
        .map(|s| f(s).abs())
        .fold(0.0, f64::max)
}

fn series(name: &str, samples: &[RunSample<N>], f: impl Fn(&RunSample<N>) -> f64) -> Series {
    Series {
        name: name.to_owned(),
        points: samples.iter().map(|s| (s.measured.t, f(s))).collect(),
    }
}

fn row(cells: &[String]) -> Vec<String> {
    cells.to_vec()
}

/// [Fig. 6] tau_ext,3 = 10 N m for 10-80 ms at q01 and q02 on the flexible-joint arm.
pub fn fig06(src: &dyn ScenarioSource) -> Result<Report, LoadError> {
    let run_at = |q0: [f64; 7]| -> Result<Vec<RunSample<N>>, LoadError> {
        let (mut sc, robot, file) = src.load("fig06_observer_dynamics")?;
        sc.q0 = q0.to_vec();
        Ok(run(&sc, robot, &file)?.1)
    };
    let a = run_at([0.0; 7])?;
    let b = run_at([0.0, 1.3, 0.0, 1.3, 0.0, 1.0, 0.0])?;
    let diff = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x.outputs[0].mu[2] - y.outputs[0].mu[2]).abs())
        .fold(0.0, f64::max);
    let rise = |s: &[RunSample<N>], m: usize| {
        s.iter()
            .find(|x| x.measured.t >= 0.010 && x.outputs[m].mu[2] >= 0.632 * 10.0)
            .map(|x| x.measured.t - 0.010)
            .unwrap_or(f64::INFINITY)
    };
    let (m1, m2, v1, v2) = (rise(&a, 0), rise(&b, 0), rise(&a, 1), rise(&b, 1));
    let mut r = Report {
        id: "fig06".into(),
        title: "Fig. 6: momentum vs velocity observer, tau_ext,3 = 10 N m pulse".into(),
        paper: "momentum observer (K_O = 150) identical at q01 and q02; velocity observer (K_O = 15) configuration dependent".into(),
        ours: format!(
            "momentum: max |mu3(q01) - mu3(q02)| = {diff:.3} N m, 63 % rise {:.0}/{:.0} ms; velocity: 63 % rise {:.0} ms at q01, {:.0} ms at q02",
            m1 * 1e3,
            m2 * 1e3,
            v1 * 1e3,
            v2 * 1e3
        ),
        ..Default::default()
    };
    r.table = vec![
        row(&[
            "observer".into(),
            "63 % rise at q01 [ms]".into(),
            "63 % rise at q02 [ms]".into(),
        ]),
        row(&[
            "momentum, K_O = 150".into(),
            format!("{:.0}", m1 * 1e3),
            format!("{:.0}", m2 * 1e3),
        ]),
        row(&[
            "velocity, K_O = 15".into(),
            format!("{:.0}", v1 * 1e3),
            format!("{:.0}", v2 * 1e3),
        ]),
    ];
    let pulse = |s: &RunSample<N>| {
        if (0.010..0.080).contains(&s.measured.t) {
            10.0
        } else {
            0.0
        }
    };
    for (title, m) in [
        ("velocity observer (K_O = 15)", 1),
        ("momentum observer (K_O = 150)", 0),
    ] {
        r.panels.push(Panel {
            title: title.into(),
            x_label: "t [s]".into(),
            y_label: "mu_3 [N m]".into(),
            series: vec![
                series("tau_ext,3", &a, pulse),
                series("q01", &a, |s| s.outputs[m].mu[2]),
                series("q02", &b, |s| s.outputs[m].mu[2]),
            ],
        });
    }
    r.metric("momentum_diff", diff);
    r.metric("velocity_rise_q01", v1);
    r.metric("velocity_rise_q02", v2);
    r.reproduced = diff <= 0.1 && (v1 - v2).abs() > 0.1 * v1.min(v2);
    Ok(r)
}

/// [Fig. 7] Per-joint max |mu| with and without the Sec. VII-B effects, K_O = 25.
pub fn fig07(src: &dyn ScenarioSource) -> Result<Report, LoadError> {
    let (sc, robot, file) = src.load("fig07_observer_errors")?;
    let (_, s) = run(&sc, robot, &file)?;
    let with = |m: usize, i: usize| max_abs_over(&s, 1.2, 4.0, |x| x.outputs[m].mu[i]);
    let without = |m: usize, i: usize| {
        max_abs_over(&s, 0.2, 1.0, |x| x.outputs[m].mu[i])
            .max(max_abs_over(&s, 4.2, 5.0, |x| x.outputs[m].mu[i]))
    };
    let mut r = Report {
        id: "fig07".into(),
        title: "Fig. 7: observer errors during sinusoidal motion, effects on for 1 s < t < 4 s".into(),
        paper: "both fine under ideal conditions; under realistic ones comparable on axes 3-4, the velocity observer slightly better on axes 1-2, and the momentum observer allowing much smaller thresholds on axes 5-7 (the claim checked)".into(),
        ..Default::default()
    };
    r.table.push(row(&[
        "joint".into(),
        "momentum ideal".into(),
        "momentum with effects".into(),
        "velocity ideal".into(),
        "velocity with effects".into(),
    ]));
    let mut smaller = true;
    for i in 0..N {
        r.table.push(row(&[
            format!("{}", i + 1),
            format!("{:.3}", without(0, i)),
            format!("{:.3}", with(0, i)),
            format!("{:.3}", without(1, i)),
            format!("{:.3}", with(1, i)),
        ]));
        r.metric(&format!("momentum_with_{}", i + 1), with(0, i));
        r.metric(&format!("momentum_without_{}", i + 1), without(0, i));
        r.metric(&format!("velocity_with_{}", i + 1), with(1, i));
        if i >= 4 {
            smaller &= with(0, i) < with(1, i);
        }
    }
    let axes = |m: usize, r: core::ops::Range<usize>| {
        r.map(|i| format!("{:.2}", with(m, i)))
            .collect::<Vec<_>>()
            .join("/")
    };
    // The survey's other observations, checked the same way: "slightly better" as smaller
    // on both axes, "comparable" as within 25 % of each other.
    let velocity_smaller_12 = (0..2).all(|i| with(1, i) < with(0, i));
    let comparable_34 = (2..4).all(|i| (0.8..=1.25).contains(&(with(0, i) / with(1, i))));
    r.ours = format!(
        "with effects, momentum vs velocity observer: axes 5-7 {} vs {} N m; axes 1-2 {} vs {} N m ({}); axes 3-4 {} vs {} N m ({})",
        axes(0, 4..7),
        axes(1, 4..7),
        axes(0, 0..2),
        axes(1, 0..2),
        if velocity_smaller_12 {
            "the velocity observer smaller, as in the survey"
        } else {
            "not the velocity observer smaller, as in the survey"
        },
        axes(0, 2..4),
        axes(1, 2..4),
        if comparable_34 {
            "comparable, as in the survey"
        } else {
            "not both within 25 % of each other; the survey finds them comparable"
        }
    );
    for i in 0..N {
        r.panels.push(Panel {
            title: format!("axis {}", i + 1),
            x_label: "t [s]".into(),
            y_label: "mu [N m]".into(),
            series: vec![
                series("momentum", &s, |x| x.outputs[0].mu[i]),
                series("velocity", &s, |x| x.outputs[1].mu[i]),
            ],
        });
    }
    r.reproduced = smaller;
    Ok(r)
}

/// The value of effect `key` in a list of `(effect, max |mu_2|)` (0 if absent).
fn effect_value(list: &[(&str, f64)], key: &str) -> f64 {
    list.iter().find(|r| r.0 == key).map_or(0.0, |r| r.1)
}

/// The 1-based rank of effect `key` in a list sorted by decreasing size, leaving out the
/// effects `left_out`; 99 if absent.
fn rank_without(list: &[(&str, f64)], key: &str, left_out: &[&str]) -> f64 {
    list.iter()
        .filter(|r| !left_out.contains(&r.0))
        .position(|r| r.0 == key)
        .map_or(99.0, |p| (p + 1) as f64)
}

/// The 1-based rank of effect `key` among the noise-free effects (Fig. 8 is simulated
/// without noise); 99 if absent.
fn noise_free_rank(list: &[(&str, f64)], key: &str) -> f64 {
    rank_without(list, key, &["torque_noise"])
}

/// [Fig. 8] Each effect alone on mu_2.
pub fn fig08(src: &dyn ScenarioSource) -> Result<Report, LoadError> {
    let mut ranked = Vec::new();
    let mut from_start = Vec::new();
    let mut traces = Vec::new();
    for name in Effects::NAMES {
        let (mut sc, robot, file) = src.load("fig08_single_effects")?;
        sc.effects
            .each
            .insert(name.to_string(), toml::Value::Boolean(true));
        let (_, s) = run(&sc, robot, &file)?;
        ranked.push((name, max_abs_over(&s, 0.5, 4.0, |x| x.outputs[0].mu[1])));
        // The same with the start of the motion, where the sinusoids' velocity step from rest
        // makes the joint torques change fastest.
        from_start.push((name, max_abs_over(&s, 0.0, 4.0, |x| x.outputs[0].mu[1])));
        traces.push(series(name, &s, |x| x.outputs[0].mu[1]));
    }
    let (sc, robot, file) = src.load("fig08_single_effects")?;
    let spec = robot.profile_or_rigid().sensors;
    let ideal_run = run(&sc, robot, &file)?.1;
    let ideal = max_abs_over(&ideal_run, 0.5, 4.0, |x| x.outputs[0].mu[1]);
    let ideal_from_start = max_abs_over(&ideal_run, 0.0, 4.0, |x| x.outputs[0].mu[1]);
    ranked.sort_by(|a, b| b.1.total_cmp(&a.1));
    from_start.sort_by(|a, b| b.1.total_cmp(&a.1));
    let start_of = |key: &str| effect_value(&from_start, key);
    let start_rank_of = |key: &str| noise_free_rank(&from_start, key);
    let mut r = Report {
        id: "fig08".into(),
        title: "Fig. 8: each nonideality alone on mu_2 (link momentum observer, K_O = 25)".into(),
        paper: "f_tauJ, f_qd and t_d,tauJ have the most significant influence".into(),
        ..Default::default()
    };
    r.table.push(row(&[
        "rank".into(),
        "effect".into(),
        "max |mu_2|, 0.5-4 s [N m]".into(),
        "max |mu_2|, 0-4 s [N m] (rank)".into(),
    ]));
    for (k, (n, v)) in ranked.iter().enumerate() {
        r.table.push(row(&[
            format!("{}", k + 1),
            (*n).to_owned(),
            format!("{v:.4}"),
            format!(
                "{:.4} ({})",
                start_of(n),
                if *n == "torque_noise" {
                    "-".to_owned()
                } else {
                    format!("{}", start_rank_of(n))
                }
            ),
        ]));
        r.metric(n, *v);
        r.metric(&format!("from_start_{n}"), start_of(n));
    }
    r.table.push(row(&[
        "-".into(),
        "none (ideal signals and model)".into(),
        format!("{ideal:.4}"),
        format!("{ideal_from_start:.4}"),
    ]));
    r.metric("ideal", ideal);
    // A first-order filter of time constant T_f errs like a delay of T_f on signals well
    // below its corner, so the tau_J filter follows the tau_J delay at about T_f / T_d of its
    // size; it passes the ripple only if the delay costs that much more.
    let value = |key: &str| effect_value(&ranked, key);
    let (filter, delay) = (value("torque_filter"), value("torque_delay"));
    let t_ratio =
        1.0 / (core::f64::consts::TAU * spec.joint_torque_filter_hz * spec.joint_torque_delay);
    let ripple = value("harmonic_drive_ripple");
    r.metric("filter_over_delay", filter / delay);
    r.metric("delay_needed", ripple * delay / filter);
    r.table.push(row(&[
        "-".into(),
        format!(
            "torque_filter / torque_delay (T_f / T_d = {t_ratio:.2}); the delay the filter would need to pass the ripple"
        ),
        format!("{:.2}; {:.3}", filter / delay, ripple * delay / filter),
        format!(
            "{:.2}",
            start_of("torque_filter") / start_of("torque_delay")
        ),
    ]));
    let rank_of = |key: &str| noise_free_rank(&ranked, key);
    for key in ["torque_filter", "velocity_differentiation", "torque_delay"] {
        r.metric(&format!("rank_{key}"), rank_of(key));
        r.metric(&format!("from_start_rank_{key}"), start_rank_of(key));
    }
    // The effects whose size scales with the motion's rates (filters and delays), apart from
    // the fixed-size ones (ripple, hysteresis, quantisation, noise) and the model errors.
    let rate_dependent: Vec<&str> = ranked
        .iter()
        .map(|r| r.0)
        .filter(|n| {
            [
                "torque_filter",
                "velocity_differentiation",
                "torque_delay",
                "position_filter",
                "position_delay",
            ]
            .contains(n)
        })
        .collect();
    r.table.push(row(&[
        "-".into(),
        format!(
            "the filters and delays alone, ranked: {}",
            rate_dependent.join(", ")
        ),
        "-".into(),
        "-".into(),
    ]));
    // The survey introduces Fig. 8 with "the parasitic effects on the measurements of tau_J
    // and qd": the measurement effects ranked apart from the link friction and the model's
    // mass error (items 6 and 7 of Sec. VII-B), noise-free as the survey's.
    let not_measurement = ["torque_noise", "link_friction", "payload_model_error"];
    let measurement: Vec<&str> = ranked
        .iter()
        .map(|r| r.0)
        .filter(|n| !not_measurement.contains(n))
        .collect();
    let measurement_rank = |key: &str| rank_without(&ranked, key, &not_measurement);
    r.table.push(row(&[
        "-".into(),
        format!(
            "the measurement effects alone (not link_friction, not payload_model_error), ranked: {}",
            measurement.join(", ")
        ),
        "-".into(),
        "-".into(),
    ]));
    for key in ["torque_filter", "velocity_differentiation", "torque_delay"] {
        r.metric(&format!("measurement_rank_{key}"), measurement_rank(key));
    }
    r.ours = format!(
        "ranks among the noise-free effects: tau_J filter {}, qd filter {}, tau_J delay {} (first: {} {:.3} N m); with the start of the motion: {}, {}, {}; among the measurement effects alone: {}, {}, {}",
        rank_of("torque_filter"),
        rank_of("velocity_differentiation"),
        rank_of("torque_delay"),
        ranked[0].0,
        ranked[0].1,
        start_rank_of("torque_filter"),
        start_rank_of("velocity_differentiation"),
        start_rank_of("torque_delay"),
        measurement_rank("torque_filter"),
        measurement_rank("velocity_differentiation"),
        measurement_rank("torque_delay"),
    );
    r.reproduced = ["torque_filter", "velocity_differentiation", "torque_delay"]
        .iter()
        .all(|k| rank_of(k) <= 4.0);
    r.panels.push(Panel {
        title: "mu_2 with one effect at a time".into(),
        x_label: "t [s]".into(),
        y_label: "mu_2 [N m]".into(),
        series: traces,
    });
    Ok(r)
}

/// [Fig. 10] Head impact at about 2 m/s on the last link, K_O from 25 to 1000.
pub fn fig10(src: &dyn ScenarioSource) -> Result<Report, LoadError> {
    let (sc, robot, file) = src.load("fig10_head_impact")?;
    // Put the head in front of the last link at q = 0, 5 mm away, along the tip's motion, on
    // the tool flange 5 cm beyond the mechanical flange (clear of the wrist housing).
    let bad = |m: &str| LoadError {
        file: file.clone(),
        line: None,
        element: String::new(),
        message: m.to_owned(),
    };
    let flange = robot
        .link("lwr_flange")
        .ok_or_else(|| bad("no lwr_flange"))?
        .clone();
    let body = flange
        .body
        .ok_or_else(|| bad("lwr_flange is on the base"))?;
    let mut ws = Workspace::<N>::new();
    let zero = V::zeros();
    dynamics::forward_kinematics(&robot.model, &mut ws, &zero);
    let p_local = flange.placement.act_point(&Vec3::new(0.0, 0.0, 0.05));
    let p = ws.body_poses()[body].act_point(&p_local);
    let j = *dynamics::jacobian(&robot.model, &mut ws, &zero, body, &p_local)
        .map_err(|e| bad(&e.to_string()))?;
    let u = Vec3::new(j[(0, 1)], j[(1, 1)], j[(2, 1)]).normalize();
    let radius = robot
        .link_surfaces(true)
        .iter()
        .filter(|s| s.body == body)
        .map(|s| match s.surface {
            Surface::Capsule { radius, .. } => radius,
            _ => 0.0,
        })
        .fold(0.0, f64::max);
    let centre = p + u * (0.1 + radius + 0.005);
    file_agrees(sc.obstacles.first().map(|o| o.position), 0, centre, &file)?;
    let (runner, samples) = run(&sc, robot, &file)?;
    let contact: Vec<&RunSample<N>> = samples
        .iter()
        .filter(|s| !s.truth.contacts.is_empty())
        .collect();
    let Some(first) = contact.first() else {
        return Err(bad("the arm never hits the head"));
    };
    let t_contact = first.measured.t;
    let peak = contact
        .iter()
        .map(|s| s.truth.contacts.iter().map(|c| c.force.norm()).sum::<f64>())
        .fold(0.0, f64::max);
    let before = samples
        .iter()
        .rev()
        .find(|s| s.measured.t < t_contact)
        .ok_or_else(|| bad("contact at the first sample"))?;
    let jb = *dynamics::jacobian(
        &runner.robot.model,
        &mut ws,
        &before.truth.state.q,
        body,
        &p_local,
    )
    .map_err(|e| bad(&e.to_string()))?;
    let v = jb * before.truth.state.qd;
    let impact_speed = Vec3::new(v[0], v[1], v[2]).dot(&u);
    let gains = [25.0, 50.0, 75.0, 150.0, 500.0, 1000.0];
    let window: Vec<usize> = (0..samples.len())
        .filter(|&k| {
            samples[k].measured.t >= t_contact - 1e-9 && samples[k].measured.t <= t_contact + 0.04
        })
        .collect();
    let max_in = |f: &dyn Fn(usize) -> f64| window.iter().map(|&k| f(k).abs()).fold(0.0, f64::max);
    let peak2 = max_in(&|k| samples[k].truth.tau_ext[1]);
    let tau_rise = window
        .iter()
        .find(|&&k| samples[k].truth.tau_ext[1].abs() >= 0.632 * peak2)
        .map(|&k| samples[k].measured.t - t_contact)
        .unwrap_or(f64::INFINITY);
    let mut r = Report {
        id: "fig10".into(),
        title: "Fig. 10: head impact (4.5 kg, 1e5 N/m) with the stretched arm at about 2 m/s"
            .into(),
        paper: "peak force about 500 N; K_O >= 500 makes mu follow tau_ext almost at once".into(),
        ..Default::default()
    };
    r.table.push(row(&[
        "K_O".into(),
        "detection delay at 0.05 tau_J,max [ms]".into(),
        "lag of mu_2 at 63 % of the peak [ms]".into(),
        "max|mu_2| / max|tau_ext,2|".into(),
        "max|mu_4| / max|tau_ext,4|".into(),
    ]));
    let mut ratios = Vec::new();
    let mut delays = Vec::new();
    let mut lags = Vec::new();
    for (m, &gain) in gains.iter().enumerate() {
        let delay = samples
            .iter()
            .find_map(|s| s.outputs[m].detection.and_then(|d| d.collision_time))
            .map(|t| t - t_contact)
            .unwrap_or(f64::INFINITY);
        let r2 = max_in(&|k| samples[k].outputs[m].mu[1]) / peak2;
        let r4 =
            max_in(&|k| samples[k].outputs[m].mu[3]) / max_in(&|k| samples[k].truth.tau_ext[3]);
        let rise = window
            .iter()
            .find(|&&k| samples[k].outputs[m].mu[1].abs() >= 0.632 * peak2)
            .map(|&k| samples[k].measured.t - t_contact)
            .unwrap_or(f64::INFINITY);
        let lag = if rise.is_finite() {
            format!("{:.1}", (rise - tau_rise) * 1e3)
        } else {
            "never (peak below 63 %)".into()
        };
        r.table.push(row(&[
            format!("{gain}"),
            format!("{:.1}", delay * 1e3),
            lag,
            format!("{r2:.2}"),
            format!("{r4:.2}"),
        ]));
        ratios.push(r2.min(r4));
        delays.push(delay);
        lags.push(rise - tau_rise);
        r.metric(&format!("ratio_{gain}"), r2.min(r4));
        r.metric(&format!("delay_{gain}"), delay);
        r.metric(&format!("lag_{gain}"), rise - tau_rise);
    }
    r.metric("peak_force", peak);
    r.metric("impact_speed", impact_speed);
    r.metric(
        "delays_monotone",
        if delays.windows(2).all(|w| w[1] <= w[0] + 1e-9) {
            1.0
        } else {
            0.0
        },
    );
    r.ours = format!(
        "impact at {impact_speed:.2} m/s, peak force {peak:.0} N; max|mu|/max|tau_ext|: {:.2} at K_O = 25 ... {:.2} at K_O = 1000",
        ratios[0], ratios[5]
    );
    let zoom: Vec<RunSample<N>> = samples
        .iter()
        .filter(|s| s.measured.t >= t_contact - 0.005 && s.measured.t <= t_contact + 0.04)
        .cloned()
        .collect();
    for (title, i) in [("joint 2", 1usize), ("joint 4", 3)] {
        let mut ss = vec![series("tau_ext", &zoom, |s| s.truth.tau_ext[i])];
        for (m, &g) in gains.iter().enumerate() {
            ss.push(series(&format!("K_O = {g}"), &zoom, |s| s.outputs[m].mu[i]));
        }
        r.panels.push(Panel {
            title: format!("{title}: tau_ext and mu"),
            x_label: "t [s]".into(),
            y_label: "[N m]".into(),
            series: ss,
        });
    }
    r.panels.push(Panel {
        title: "contact force".into(),
        x_label: "t [s]".into(),
        y_label: "|f| [N]".into(),
        series: vec![series("|f_ext|", &zoom, |s| {
            s.truth.contacts.iter().map(|c| c.force.norm()).sum()
        })],
    });
    r.reproduced =
        (400.0..=600.0).contains(&peak) && ratios[4] >= 0.8 && ratios[5] >= 0.8 && ratios[0] <= 0.5;
    Ok(r)
}

/// [Fig. 13] Energy observer phases A-F.
pub fn fig13(src: &dyn ScenarioSource) -> Result<Report, LoadError> {
    let (sc, robot, file) = src.load("fig13_energy_observer")?;
    let (_, s) = run(&sc, robot, &file)?;
    let phases = [
        ("A", 0.5, 1.5, true),
        ("B", 1.5, 2.5, false),
        ("C", 2.5, 3.5, false),
        ("D", 3.5, 4.5, true),
        ("E", 4.5, 5.5, false),
        ("F", 5.5, 6.5, false),
    ];
    let threshold = 0.5;
    let mut r = Report {
        id: "fig13".into(),
        title: "Fig. 13: energy observer, phases A-F".into(),
        paper: "detected in A and D; silent in B (rest), C (force at rest), E (z force at rest), F (force orthogonal to the motion)".into(),
        ..Default::default()
    };
    r.table.push(row(&[
        "phase".into(),
        "max |r| [W]".into(),
        "max |f_ext . xdot| [W]".into(),
        "detected (> 0.5 W)".into(),
        "survey".into(),
    ]));
    let mut ok = true;
    for (name, a, b, expect) in phases {
        // From 0.15 s into the phase: the previous phase's response has decayed by then.
        let v = max_abs_over(&s, a + 0.15, b, |x| x.outputs[0].mu[0]);
        let p = max_abs_over(&s, a + 0.15, b, |x| x.measured.qd.dot(&x.truth.tau_ext));
        r.table.push(row(&[
            name.into(),
            format!("{v:.3}"),
            format!("{p:.3}"),
            format!("{}", v > threshold),
            (if expect { "detected" } else { "silent" }).to_string(),
        ]));
        r.metric(&format!("phase_{name}"), v);
        ok &= (v > threshold) == expect;
    }
    r.ours = format!(
        "detected: {}",
        r.table
            .iter()
            .skip(1)
            .filter(|row| row[3] == "true")
            .map(|row| row[0].clone())
            .collect::<Vec<_>>()
            .join(", ")
    );
    r.panels.push(Panel {
        title: "energy observer r and external power".into(),
        x_label: "t [s]".into(),
        y_label: "[W]".into(),
        series: vec![
            series("f_ext . xdot", &s, |x| x.measured.qd.dot(&x.truth.tau_ext)),
            series("r (28)", &s, |x| x.outputs[0].mu[0]),
            series("threshold", &s, |_| threshold),
        ],
    });
    r.reproduced = ok;
    Ok(r)
}

/// Checks that obstacle `index` of the scenario file, written at `written`, sits at `at`, the
/// position the experiment derives from the robot and the trajectory (so that the file, run
/// on its own, is the experiment), to 1 nm.
fn file_agrees(
    written: Option<[f64; 3]>,
    index: usize,
    at: Vec3,
    file: &str,
) -> Result<(), LoadError> {
    let written = written.map(Vec3::from);
    match written {
        Some(w) if (w - at).amax() <= 1e-9 => Ok(()),
        _ => Err(LoadError {
            file: file.to_owned(),
            line: None,
            element: format!("[[obstacles]] #{}", index + 1),
            message: format!(
                "position = {:?}, but the experiment derives [{:?}, {:?}, {:?}]: write that in the file",
                written.map(|w| [w.x, w.y, w.z]),
                at.x,
                at.y,
                at.z
            ),
        }),
    }
}

/// Puts obstacle `index` of `sc` where the point `p_local` of `body` passes at time `t` along
/// the scenario's quintic, `clearance` (m) ahead along the point's motion.
#[allow(clippy::too_many_arguments)]
pub fn place_on_path<const M: usize>(
    sc: &mut Scenario,
    robot: &Robot<M>,
    index: usize,
    body: usize,
    p_local: Vec3,
    t: f64,
    clearance: f64,
    file: &str,
) -> Result<(), LoadError> {
    let bad = |m: &str| LoadError {
        file: file.to_owned(),
        line: None,
        element: String::new(),
        message: m.to_owned(),
    };
    let q1 = sc
        .trajectory
        .q1
        .clone()
        .ok_or_else(|| bad("needs a quintic trajectory"))?;
    let n = robot.model.dof();
    if sc.q0.len() != n || q1.len() != n {
        return Err(bad("q0 and q1 must have one entry per joint"));
    }
    let pad = |v: &[f64]| JointVector::<M>::from_fn(|i, _| v.get(i).copied().unwrap_or(0.0));
    let traj = Quintic {
        q0: pad(&sc.q0),
        q1: pad(&q1),
        t0: sc.trajectory.t0,
        duration: sc.trajectory.duration.unwrap_or(2.0),
    };
    let (q, qd, _) = traj.sample(t);
    let mut ws = Workspace::<M>::new();
    let j = *dynamics::jacobian(&robot.model, &mut ws, &q, body, &p_local)
        .map_err(|e| bad(&e.to_string()))?;
    let p = ws.body_poses()[body].act_point(&p_local);
    let v = j * qd;
    let u = Vec3::new(v[0], v[1], v[2]).normalize();
    let at = p + u * clearance;
    let o = sc
        .obstacles
        .get_mut(index)
        .ok_or_else(|| bad("no such obstacle"))?;
    o.position = [at.x, at.y, at.z];
    Ok(())
}

/// [Figs. 15-16] Collision on link 4 during a fast motion: detection, isolation, stop.
pub fn fig15_16(src: &dyn ScenarioSource) -> Result<Report, LoadError> {
    let (mut sc, robot, file) = src.load("fig15_16_collision_stop")?;
    let bad = |m: &str| LoadError {
        file: file.clone(),
        line: None,
        element: String::new(),
        message: m.to_owned(),
    };
    // The hand is where the far end of link 4 passes at 1.3 s, 2 cm in front along its
    // motion (link radius 0.06 m, hand radius 0.05 m).
    let written = sc.obstacles.first().map(|o| o.position);
    place_on_path(
        &mut sc,
        &robot,
        0,
        3,
        Vec3::new(0.0, 0.0, 0.17),
        1.3,
        0.06 + 0.05 + 0.02,
        &file,
    )?;
    file_agrees(written, 0, Vec3::from(sc.obstacles[0].position), &file)?;
    let mut free = sc.clone();
    free.obstacles.clear();
    free.reaction = None;
    let (_, s_free) = run(&free, robot.clone(), &file)?;
    let false_positives = s_free
        .iter()
        .filter(|s| s.outputs[0].detection.is_some_and(|d| d.new_collision))
        .count();
    let margin = s_free
        .iter()
        .filter_map(|s| {
            s.outputs[0].detection.map(|d| {
                (0..N)
                    .map(|i| s.outputs[0].mu[i].abs() / d.collision_level[i])
                    .fold(0.0, f64::max)
            })
        })
        .fold(0.0, f64::max);
    let (_, s) = run(&sc, robot, &file)?;
    let first_contact = s
        .iter()
        .find(|x| !x.truth.contacts.is_empty())
        .map(|x| x.measured.t)
        .ok_or_else(|| bad("the hand is never hit"))?;
    let mut contact_bodies: Vec<usize> = s
        .iter()
        .flat_map(|x| x.truth.contacts.iter().map(|c| c.body))
        .collect();
    contact_bodies.sort();
    contact_bodies.dedup();
    let det = s
        .iter()
        .find_map(|x| x.outputs[0].detection.filter(|d| d.collision));
    let t_det = det.and_then(|d| d.collision_time).unwrap_or(f64::INFINITY);
    let last = s
        .last()
        .and_then(|x| x.outputs[0].detection)
        .unwrap_or_default();
    let joints: Vec<usize> = (0..N)
        .filter(|&i| last.collision_joints[i])
        .map(|i| i + 1)
        .collect();
    let mut votes = [0usize; N];
    for x in s
        .iter()
        .filter(|x| x.measured.t >= t_det && x.measured.t < t_det + 0.05)
    {
        if let Some(b) = x.outputs[0].isolation.and_then(|i| i.link.body) {
            votes[b] += 1;
        }
    }
    let isolated = (0..N).max_by_key(|&b| votes[b]).filter(|&b| votes[b] > 0);
    // At rest: the moving joints 2, 4, 6 below 0.05 rad/s (3 deg/s) from then on.
    let moving = |x: &RunSample<N>| {
        [1usize, 3, 5]
            .iter()
            .map(|&i| x.truth.state.qd[i].abs())
            .fold(0.0, f64::max)
    };
    let mut rest_from = None;
    for x in s.iter().rev() {
        if x.measured.t <= t_det || moving(x) >= 0.05 {
            break;
        }
        rest_from = Some(x.measured.t);
    }
    let rest = rest_from.map(|t| t - t_det).unwrap_or(f64::INFINITY);
    let mut r = Report {
        id: "fig15_16".into(),
        title: "Figs. 15-16: a hand hits link 4 during a fast motion; detection, isolation, stop".into(),
        paper: "no false positive at 0.05 tau_J,max; joints 2 and 4 detect; (58) gives link 4; robot at rest in about 200 ms".into(),
        ours: format!(
            "free motion peak {margin:.2}x threshold, {false_positives} false positives; hit {first_contact:.3} s, detected after {:.0} ms at joints {joints:?}; isolated link {}; at rest {:.0} ms after detection",
            (t_det - first_contact) * 1e3,
            isolated.map_or("none".into(), |b| format!("{}", b + 1)),
            rest * 1e3
        ),
        ..Default::default()
    };
    r.table = vec![
        row(&["quantity".into(), "survey".into(), "here".into()]),
        row(&[
            "false positives over the motion".into(),
            "0".into(),
            format!("{false_positives} (peak {margin:.2}x threshold)"),
        ]),
        row(&[
            "joints that detect".into(),
            "2, 4".into(),
            format!("{joints:?}"),
        ]),
        row(&[
            "isolated link (58)".into(),
            "4".into(),
            isolated.map_or("none".into(), |b| format!("{}", b + 1)),
        ]),
        row(&[
            "time to rest after detection".into(),
            "about 200 ms".into(),
            format!("{:.0} ms", rest * 1e3),
        ]),
        row(&[
            "detection delay after first contact".into(),
            "-".into(),
            format!("{:.0} ms", (t_det - first_contact) * 1e3),
        ]),
    ];
    r.metric("false_positives", false_positives as f64);
    r.metric("margin", margin);
    r.metric("first_contact", first_contact);
    r.metric("detection_time", t_det);
    r.metric("isolated_body", isolated.map_or(-1.0, |b| b as f64));
    r.metric("rest_time", rest);
    r.metric("only_link4", if contact_bodies == [3] { 1.0 } else { 0.0 });
    r.metric("joints_2_and_4", if joints == [2, 4] { 1.0 } else { 0.0 });
    for (i, name) in [(1usize, "joint 2"), (3, "joint 4"), (5, "joint 6")] {
        r.panels.push(Panel {
            title: format!("{name}: mu, threshold, velocity"),
            x_label: "t [s]".into(),
            y_label: "[N m], [rad/s]".into(),
            series: vec![
                series("mu", &s, |x| x.outputs[0].mu[i]),
                series("+threshold", &s, |x| {
                    x.outputs[0].detection.map_or(0.0, |d| d.collision_level[i])
                }),
                series("-threshold", &s, |x| {
                    -x.outputs[0].detection.map_or(0.0, |d| d.collision_level[i])
                }),
                series("qd x 10", &s, |x| 10.0 * x.truth.state.qd[i]),
            ],
        });
    }
    r.reproduced = false_positives == 0 && joints == [2, 4] && isolated == Some(3) && rest <= 0.2;
    Ok(r)
}

/// The slowest filtered link speed the friction fit of Fig. 17 uses [rad/s]: where the
/// correction's `tanh(v / v_s)` is within 1.3 % of the sign at the default `v_s`.
const FRICTION_FIT_MIN_SPEED: f64 = 0.05;

/// Errors of the wrench identified at the flange against the payload's weight, from 2 s on:
/// (max |f_z - f_z,true|, max |f_x|, |f_y|) low-passed at 0.5 Hz, the same raw, the samples
/// used, and the series `(t, low-passed, raw)`.
struct PayloadErrors {
    z: f64,
    xy: f64,
    raw_z: f64,
    raw_xy: f64,
    samples: usize,
    series: Vec<(f64, Vec3, Vec3)>,
}

fn payload_errors(s: &[RunSample<N>], fz: f64) -> PayloadErrors {
    // The identified wrench low-passed at 0.5 Hz, as one reads a constant force.
    let a = (-core::f64::consts::TAU * 0.5 * 1e-3f64).exp();
    let mut f: Option<Vec3> = None;
    let mut e = PayloadErrors {
        z: 0.0,
        xy: 0.0,
        raw_z: 0.0,
        raw_xy: 0.0,
        samples: 0,
        series: Vec::new(),
    };
    for x in s {
        let Some(w) = x.outputs[0].wrench else {
            continue;
        };
        let ff = f.map_or(w.force, |f| f * a + w.force * (1.0 - a));
        f = Some(ff);
        e.series.push((x.measured.t, ff, w.force));
        if x.measured.t >= 2.0 {
            e.z = e.z.max((ff.z - fz).abs());
            e.xy = e.xy.max(ff.x.abs()).max(ff.y.abs());
            e.raw_z = e.raw_z.max((w.force.z - fz).abs());
            e.raw_xy = e.raw_xy.max(w.force.x.abs()).max(w.force.y.abs());
            e.samples += 1;
        }
    }
    e
}

/// Fig. 17's other noise seeds (the files' seeds plus 1, 2, ...), run for the report's spread.
const FIG17_EXTRA_SEEDS: u64 = 3;

/// Fig. 17: the waypoint moves \[rad\] of the report's robustness rows.
const FIG17_WAYPOINT_MOVES: [f64; 3] = [0.02, -0.03, 0.05];

/// Fig. 17, step 1: the link friction fitted to the residual of `fig17_friction_calibration`
/// (free motion, no payload) from 1 s on, with its noise seed raised by `seed_offset`.
fn identify_link_friction(
    src: &dyn ScenarioSource,
    seed_offset: u64,
    velocity_filter_hz: f64,
) -> Result<FrictionParameters<N>, LoadError> {
    let (mut cal, robot, file) = src.load("fig17_friction_calibration")?;
    cal.seed += seed_offset;
    let bad = |m: String| first_monitor_error(&file, m);
    let n = robot.model.dof();
    let (_, cs) = run(&cal, robot, &file)?;
    let mut fit = FrictionFit::<N>::new(n, FRICTION_FIT_MIN_SPEED, velocity_filter_hz)
        .map_err(|e| bad(e.to_string()))?;
    for x in cs.iter().filter(|x| x.measured.t >= 1.0) {
        fit.push(x.measured.t, &x.measured.qd, &x.outputs[0].mu)
            .map_err(|e| bad(e.to_string()))?;
    }
    Ok(fit.solve())
}

/// An error about the first `[[monitor]]` of the scenario `file`.
fn first_monitor_error(file: &str, message: String) -> LoadError {
    LoadError {
        file: file.to_owned(),
        line: None,
        element: "[[monitor]] #1".into(),
        message,
    }
}

/// `sc` with its first monitor's friction correction set to the fitted `f` (the other
/// settings of `correction` kept).
fn with_friction_correction(
    sc: &Scenario,
    correction: &FrictionCorrectionConfig,
    f: &FrictionParameters<N>,
    n: usize,
) -> Scenario {
    let mut u = sc.clone();
    u.monitor[0].friction_correction = Some(FrictionCorrectionConfig {
        coulomb: PerJoint::List(f.coulomb.iter().take(n).copied().collect()),
        viscous: PerJoint::List(f.viscous.iter().take(n).copied().collect()),
        ..correction.clone()
    });
    u
}

/// [Fig. 17] The 2.4 kg payload identified during motion with the sensor effects on. First
/// the link friction is identified in free motion without the payload
/// (`fig17_friction_calibration`, [`collisense_core::monitor::FrictionFit`]); the observer
/// of `fig17_payload` then subtracts it (Sec. V's friction correction).
pub fn fig17(src: &dyn ScenarioSource) -> Result<Report, LoadError> {
    let fz = -2.4 * 9.81;
    let (mut sc, robot, file) = src.load("fig17_payload")?;
    let bad = |m: String| first_monitor_error(&file, m);
    let n = robot.model.dof();
    let correction = sc.monitor[0]
        .friction_correction
        .clone()
        .ok_or_else(|| bad("Fig. 17 needs a `friction_correction` to fill in".into()))?;
    // 1) Identify the link friction in free motion, before the payload is mounted.
    let friction = identify_link_friction(src, 0, correction.velocity_filter_hz)?;
    // 2) The payload run with the identified correction, without it, and on ideal signals
    //    without friction (what the motion itself leaves: the payload's inertial force).
    let flange = robot.link("lwr_flange").cloned();
    let model = robot.model.clone();
    let uncorrected = {
        let mut u = sc.clone();
        u.monitor[0].friction_correction = None;
        payload_errors(&run(&u, robot.clone(), &file)?.1, fz)
    };
    let ideal = {
        let mut u = sc.clone();
        u.monitor[0].friction_correction = None;
        u.effects.all = false;
        u.effects.each.clear();
        u.frictionless = true;
        payload_errors(&run(&u, robot.clone(), &file)?.1, fz)
    };
    // The same two steps with other noise seeds, for the spread.
    let mut spread = Vec::new();
    for k in 1..=FIG17_EXTRA_SEEDS {
        let f = identify_link_friction(src, k, correction.velocity_filter_hz)?;
        let mut u = with_friction_correction(&sc, &correction, &f, n);
        u.seed += k;
        spread.push(payload_errors(&run(&u, robot.clone(), &file)?.1, fz));
    }
    sc = with_friction_correction(&sc, &correction, &friction, n);
    // How much the result owes to this motion in particular: the same run with each waypoint
    // joint moved by `d sin(7k + j)` (k the point, j the joint), the same friction fit.
    let mut moved = Vec::new();
    for d in FIG17_WAYPOINT_MOVES {
        let mut u = sc.clone();
        if let Some(points) = u.trajectory.points.as_mut() {
            for (k, p) in points.iter_mut().enumerate() {
                for (j, x) in p.iter_mut().enumerate().skip(1) {
                    *x += d * ((7 * k + j) as f64).sin();
                }
            }
        }
        moved.push(payload_errors(&run(&u, robot.clone(), &file)?.1, fz));
    }
    let (_, s) = run(&sc, robot, &file)?;
    let e = payload_errors(&s, fz);
    // The floor the unmodelled link friction sets without a correction: its torque on the
    // sliding joints alone, against the true motion, through the same virtual wrist sensor
    // (61)/(66). With it, the gain from joint torque errors to the force: sum_j |P_kj| per axis.
    let mut ws = Workspace::<N>::new();
    let ones = JointVector::<N>::from_element(1.0);
    let mut floor = |x: &RunSample<N>| -> Option<(Vec3, Vec3)> {
        let f = flange.as_ref()?;
        let tau_f = x.truth.state.qd.map(|v| {
            if v.abs() > 1e-4 {
                -LINK_COULOMB_FRICTION * v.signum()
            } else {
                0.0
            }
        });
        let cfg = DampingConfig::default();
        let w = virtual_wrist_sensor(
            &model,
            &mut ws,
            &x.measured.q,
            f.body?,
            &f.placement,
            &tau_f,
            Some(&ones),
            &cfg,
        )
        .ok()?;
        Some((w.0.force, w.0.force_bound))
    };
    let a = (-core::f64::consts::TAU * 0.5 * 1e-3f64).exp();
    let (mut floor_f, mut floor_xy, mut floor_z): (Option<Vec3>, f64, f64) = (None, 0.0, 0.0);
    let (mut gain_lo, mut gain_hi) = (f64::INFINITY, 0.0f64);
    let mut flange_speed = 0.0f64;
    let mut ws_speed = Workspace::<N>::new();
    for x in &s {
        if let Some((err, gain)) = floor(x) {
            let fl = floor_f.map_or(err, |f| f * a + err * (1.0 - a));
            floor_f = Some(fl);
            if x.measured.t >= 2.0 {
                floor_xy = floor_xy.max(fl.x.abs()).max(fl.y.abs());
                floor_z = floor_z.max(fl.z.abs());
                gain_lo = gain_lo.min(gain.x.max(gain.y));
                gain_hi = gain_hi.max(gain.x.max(gain.y));
            }
        }
        if let Some(f) = &flange {
            if let (Some(b), true) = (f.body, x.measured.t >= 2.0) {
                if let Ok(j) = dynamics::jacobian(
                    &model,
                    &mut ws_speed,
                    &x.truth.state.q,
                    b,
                    &f.placement.trans,
                ) {
                    // Linear rows first (3).
                    let v = (j * x.truth.state.qd).fixed_rows::<3>(0).norm();
                    flange_speed = flange_speed.max(v);
                }
            }
        }
    }
    let joints = |v: &JointVector<N>| {
        (0..n)
            .map(|i| format!("{:.3}", v[i]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut r = Report {
        id: "fig17".into(),
        title: "Fig. 17: a 2.4 kg payload identified at the flange during motion".into(),
        paper: "f_ext,x = 0, f_ext,y = 0 and f_ext,z = 2.4 g = 23.54 N correctly reconstructed during motion (here the base frame's z is up, so the weight is f_z = -23.54 N)".into(),
        ours: format!(
            "0.5 Hz low-passed, link friction identified and corrected: max |f_z + 23.54 N| = {:.2} N ({:.1} %), max |f_x|, |f_y| = {:.2} N ({:.2}-{:.2} N over {} seeds, {} of them within 0.5 N; {:.2}-{:.2} N with the waypoints moved by up to {} rad, {} of {} within 0.5 N); uncorrected: {:.2} N, {:.2} N",
            e.z,
            100.0 * e.z / fz.abs(),
            e.xy,
            spread.iter().map(|x| x.xy).fold(e.xy, f64::min),
            spread.iter().map(|x| x.xy).fold(e.xy, f64::max),
            spread.len() + 1,
            spread.iter().map(|x| x.xy).chain([e.xy]).filter(|x| *x <= 0.5).count(),
            moved.iter().map(|x| x.xy).fold(f64::INFINITY, f64::min),
            moved.iter().map(|x| x.xy).fold(0.0, f64::max),
            FIG17_WAYPOINT_MOVES.iter().fold(0.0f64, |a, d| a.max(d.abs())),
            moved.iter().filter(|x| x.xy <= 0.5).count(),
            moved.len(),
            uncorrected.z,
            uncorrected.xy
        ),
        ..Default::default()
    };
    r.table = vec![
        row(&[
            "quantity".into(),
            "target".into(),
            "here (0.5 Hz low pass)".into(),
            "here (raw)".into(),
        ]),
        row(&[
            "max |f_z + 23.54| [N]".into(),
            "<= 0.47 (2 %)".into(),
            format!("{:.3}", e.z),
            format!("{:.2}", e.raw_z),
        ]),
        row(&[
            "max |f_x|, |f_y| [N]".into(),
            "<= 0.5".into(),
            format!("{:.3}", e.xy),
            format!("{:.2}", e.raw_xy),
        ]),
        row(&[
            "without the friction correction: f_z / f_x, f_y [N]".into(),
            "-".into(),
            format!("{:.3} / {:.3}", uncorrected.z, uncorrected.xy),
            format!("{:.2} / {:.2}", uncorrected.raw_z, uncorrected.raw_xy),
        ]),
        row(&[
            "ideal signals, no friction (the payload's own inertial force in this motion): f_z / f_x, f_y [N]".into(),
            "-".into(),
            format!("{:.3} / {:.3}", ideal.z, ideal.xy),
            format!("{:.2} / {:.2}", ideal.raw_z, ideal.raw_xy),
        ]),
        row(&[
            format!("identified link Coulomb friction F_c per joint [N m] (true {LINK_COULOMB_FRICTION})"),
            "-".into(),
            joints(&friction.coulomb),
            format!("fit rms {} N m", joints(&friction.rms)),
        ]),
        row(&[
            "identified viscous friction F_v per joint [N m s/rad] (true 0)".into(),
            "-".into(),
            joints(&friction.viscous),
            "-".into(),
        ]),
        row(&[
            format!(
                "floor from the {LINK_COULOMB_FRICTION} N m link friction alone if uncorrected, f_z / f_x, f_y [N]"
            ),
            "-".into(),
            format!("{floor_z:.3} / {floor_xy:.3}"),
            "-".into(),
        ]),
        row(&[
            "gain from joint torque errors to f_x or f_y, max_k sum_j |P_kj| [N per N m]".into(),
            "-".into(),
            format!("{gain_lo:.1} ... {gain_hi:.1}"),
            format!(
                "0.5 N allows {:.3}-{:.3} N m per joint",
                0.5 / gain_hi,
                0.5 / gain_lo
            ),
        ]),
        row(&[
            format!("other noise seeds (+1 ... +{FIG17_EXTRA_SEEDS}, calibration too): f_z / f_x, f_y [N]"),
            "-".into(),
            spread
                .iter()
                .map(|x| format!("{:.3} / {:.3}", x.z, x.xy))
                .collect::<Vec<_>>()
                .join("; "),
            "-".into(),
        ]),
        row(&[
            format!(
                "the waypoints moved by {} rad (d sin(7k + j) on joint j of point k; same fit and seed): f_z / f_x, f_y [N]",
                FIG17_WAYPOINT_MOVES.map(|d| format!("{d}")).join(", ")
            ),
            "-".into(),
            moved
                .iter()
                .map(|x| format!("{:.3} / {:.3}", x.z, x.xy))
                .collect::<Vec<_>>()
                .join("; "),
            "-".into(),
        ]),
        row(&[
            "peak flange speed [m/s]".into(),
            "-".into(),
            format!("{flange_speed:.3}"),
            "-".into(),
        ]),
    ];
    r.metric("gain_xy_min", gain_lo);
    r.metric("gain_xy_max", gain_hi);
    r.metric("friction_floor_z", floor_z);
    r.metric("friction_floor_xy", floor_xy);
    r.metric("samples", e.samples as f64);
    r.metric("fz_error", e.z);
    r.metric("fxy_error", e.xy);
    r.metric(
        "fxy_error_moved_max",
        moved.iter().map(|x| x.xy).fold(0.0, f64::max),
    );
    r.metric("uncorrected_fz_error", uncorrected.z);
    r.metric("uncorrected_fxy_error", uncorrected.xy);
    r.metric("ideal_fz_error", ideal.z);
    r.metric("ideal_fxy_error", ideal.xy);
    r.metric("flange_speed", flange_speed);
    r.metric(
        "seeds_fxy_max",
        spread.iter().map(|x| x.xy).fold(e.xy, f64::max),
    );
    r.metric(
        "seeds_fz_max",
        spread.iter().map(|x| x.z).fold(e.z, f64::max),
    );
    for i in 0..n {
        r.metric(&format!("coulomb_{}", i + 1), friction.coulomb[i]);
        r.metric(&format!("viscous_{}", i + 1), friction.viscous[i]);
    }
    for (k, name) in [(0usize, "f_x"), (1, "f_y"), (2, "f_z")] {
        r.panels.push(Panel {
            title: format!("{name} at the flange, low-passed at 0.5 Hz"),
            x_label: "t [s]".into(),
            y_label: "[N]".into(),
            series: vec![
                Series {
                    name: "friction corrected".into(),
                    points: e.series.iter().map(|(t, f, _)| (*t, f[k])).collect(),
                },
                Series {
                    name: "uncorrected".into(),
                    points: uncorrected
                        .series
                        .iter()
                        .map(|(t, f, _)| (*t, f[k]))
                        .collect(),
                },
                Series {
                    name: "truth (the weight)".into(),
                    points: e
                        .series
                        .iter()
                        .map(|(t, _, _)| (*t, if k == 2 { fz } else { 0.0 }))
                        .collect(),
                },
            ],
        });
    }
    r.panels.push(Panel {
        title: "raw identified force, friction corrected (before the low pass)".into(),
        x_label: "t [s]".into(),
        y_label: "[N]".into(),
        series: vec![
            Series {
                name: "f_z + 23.54".into(),
                points: e.series.iter().map(|(t, _, w)| (*t, w.z - fz)).collect(),
            },
            Series {
                name: "f_x".into(),
                points: e.series.iter().map(|(t, _, w)| (*t, w.x)).collect(),
            },
            Series {
                name: "f_y".into(),
                points: e.series.iter().map(|(t, _, w)| (*t, w.y)).collect(),
            },
        ],
    });
    r.reproduced = e.samples > 3000 && e.z <= 0.02 * fz.abs() && e.xy <= 0.5;
    Ok(r)
}

/// [Fig. 19] Contact point along the x_6 axis for a 1 kg mass, robot at rest.
pub fn fig19(src: &dyn ScenarioSource) -> Result<Report, LoadError> {
    let mut r = Report {
        id: "fig19".into(),
        title: "Fig. 19: contact point along x_6 from the wrench at frame 6".into(),
        paper: "estimation error (77) between 0.42 and 1.16 cm".into(),
        ..Default::default()
    };
    r.table.push(row(&[
        "x_6,c [m]".into(),
        "estimated nu* [m]".into(),
        "(77) [cm]".into(),
        "|nu* - x_6,c| [cm]".into(),
        "f_z [N]".into(),
    ]));
    let (mut worst77, mut worst_true) = (0.0f64, 0.0f64);
    let mut est = Vec::new();
    for x6c in [0.187, 0.237, 0.287, 0.337, 0.387, 0.437] {
        let (mut sc, robot, file) = src.load("fig19_contact_point")?;
        let bad = |m: &str| LoadError {
            file: file.clone(),
            line: None,
            element: String::new(),
            message: m.to_owned(),
        };
        sc.loads[0].point = [x6c, 0.0, 0.0];
        let (runner, s) = run(&sc, robot, &file)?;
        let m = &runner.monitor_robot.model;
        let mut ws = Workspace::<N>::new();
        // Average mu over the last second (robot at rest) and identify at frame 6 (72).
        let tail: Vec<&RunSample<N>> = s.iter().filter(|x| x.measured.t >= 1.0).collect();
        let mu = tail
            .iter()
            .map(|x| x.outputs[0].mu)
            .fold(V::zeros(), |a, b| a + b)
            / tail.len() as f64;
        let q = tail
            .iter()
            .map(|x| x.measured.q)
            .fold(V::zeros(), |a, b| a + b)
            / tail.len() as f64;
        let frame6 = 5;
        let w = wrench_at_link(m, &mut ws, &q, frame6, &mu, None, &DampingConfig::default())
            .map_err(|e| bad(&e.to_string()))?;
        let line = line_of_action(&w.force, &w.moment).ok_or_else(|| bad("no force"))?;
        // (75)-(77): the point nu e_x6 on the link's x_6 axis closest to the line of action.
        let ex6 = ws.body_poses()[frame6].rot * Vec3::x();
        let c = contact_on_axis(&line, &ex6).ok_or_else(|| bad("line parallel to x_6"))?;
        let (nu, e77) = (c.nu, c.error);
        let error = (nu - x6c).abs();
        worst77 = worst77.max(e77);
        worst_true = worst_true.max(error);
        est.push((x6c, nu));
        r.table.push(row(&[
            format!("{x6c:.3}"),
            format!("{nu:.4}"),
            format!("{:.3}", e77 * 100.0),
            format!("{:.3}", error * 100.0),
            format!("{:.3}", w.force.z),
        ]));
    }
    r.metric("worst_77", worst77);
    r.metric("worst_true", worst_true);
    r.ours = format!(
        "(77) at most {:.2} cm; distance of nu* to the true point at most {:.2} cm",
        worst77 * 100.0,
        worst_true * 100.0
    );
    r.panels.push(Panel {
        title: "estimated vs actual distance from axis 6".into(),
        x_label: "x_6,c [m]".into(),
        y_label: "[m]".into(),
        series: vec![
            Series {
                name: "actual".into(),
                points: est.iter().map(|(x, _)| (*x, *x)).collect(),
            },
            Series {
                name: "estimated".into(),
                points: est.clone(),
            },
        ],
    });
    r.reproduced = worst77 <= 0.012;
    Ok(r)
}

/// Every experiment, in the survey's order.
pub const ALL: [(&str, fn(&dyn ScenarioSource) -> Result<Report, LoadError>); 8] = [
    ("fig06", fig06),
    ("fig07", fig07),
    ("fig08", fig08),
    ("fig10", fig10),
    ("fig13", fig13),
    ("fig15_16", fig15_16),
    ("fig17", fig17),
    ("fig19", fig19),
];
