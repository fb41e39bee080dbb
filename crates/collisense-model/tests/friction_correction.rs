//! A monitor's `friction_correction`: the configured law is subtracted from the driving
//! torque, so a joint sliding against exactly that friction leaves no residual, while the
//! same monitor without it reads the friction; a refused sample leaves the correction's
//! state untouched.

use std::path::Path;

use collisense_core::{JointState, JointVector, Workspace, dynamics};
use collisense_model::Robot;
use collisense_model::monitors::{CalibrationFile, Monitor, MonitorsFile};

const N: usize = 2;

fn robot() -> Robot<N> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots");
    Robot::<N>::from_urdf(
        dir.join("planar_2r.urdf"),
        Some(&dir.join("planar_2r.profile.toml")),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn monitor(robot: &Robot<N>, extra: &str) -> Monitor<N> {
    let text = format!("[[monitor]]\nmethod = \"momentum_observer\"\ngain = 50.0\n{extra}");
    let f = MonitorsFile::from_str_named(&text, "inline").unwrap_or_else(|e| panic!("{e}"));
    Monitor::new(robot, &f.monitor[0], "inline", 0).unwrap_or_else(|e| panic!("{e}"))
}

/// Constant joint velocities (0.3, -0.2 rad/s) driven by `rnea(q, qd, 0)` plus the friction
/// `0.5 sgn(qd) + 0.1 qd`: the corrected residual stays at zero, the uncorrected one settles
/// at minus the friction.
#[test]
fn corrected_residual_ignores_the_modelled_friction() {
    let r = robot();
    let law = "friction_correction = { coulomb = 0.5, viscous = 0.1, smoothing = 0.001 }\n";
    let (mut with, mut without) = (monitor(&r, law), monitor(&r, ""));
    let qd = JointVector::<N>::new(0.3, -0.2);
    let friction = qd.map(|v| 0.5 * v.signum() + 0.1 * v);
    let mut ws = Workspace::<N>::new();
    let (mut a, mut b) = (JointVector::<N>::zeros(), JointVector::<N>::zeros());
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        let q = JointVector::<N>::new(0.1, 0.4) + qd * t;
        let tau = *dynamics::rnea(&r.model, &mut ws, &q, &qd, &JointVector::zeros()) + friction;
        let s = JointState::rigid(t, q, qd, tau);
        a = with.step(&r, &mut ws, &s, &[]).unwrap().mu;
        b = without.step(&r, &mut ws, &s, &[]).unwrap().mu;
    }
    // The velocity low pass starts at the first sample, so the law holds exactly from there;
    // the trapezoidal integration of the smooth motion leaves 1e-6.
    assert!(a.amax() < 1e-5, "corrected residual {a:?}");
    assert!(
        (b + friction).amax() < 1e-5,
        "uncorrected {b:?}, friction {friction:?}"
    );
    assert!(with.friction_correction().is_some() && without.friction_correction().is_none());
    // A refused sample (NaN torque) does not advance the correction: the next good sample
    // gives what a twin that never saw the bad one gives.
    let mut twin = monitor(&r, law);
    let q = JointVector::<N>::new(0.1, 0.4);
    let good = |t: f64| {
        let q = q + qd * t;
        let tau = *dynamics::rnea(
            &r.model,
            &mut Workspace::<N>::new(),
            &q,
            &qd,
            &JointVector::zeros(),
        ) + friction;
        JointState::rigid(t, q, qd, tau)
    };
    let mut m = monitor(&r, law);
    for mon in [&mut m, &mut twin] {
        mon.step(&r, &mut ws, &good(0.0), &[]).unwrap();
    }
    let mut bad = good(1e-3);
    bad.qd[1] = 0.9;
    bad.tau_m[0] = f64::NAN;
    assert!(m.step(&r, &mut ws, &bad, &[]).is_err());
    let x = m.step(&r, &mut ws, &good(1e-3), &[]).unwrap().mu;
    let y = twin.step(&r, &mut ws, &good(1e-3), &[]).unwrap().mu;
    assert_eq!(x, y);
}

/// A calibration file reads back what it wrote, to the bit (names that need quoting and
/// escaping, and values below 1e-6, included), applies
/// the thresholds and the friction correction by monitor name, and refuses unknown tables
/// with the file and line.
#[test]
fn calibration_file_round_trip_and_apply() {
    use collisense_model::monitors::{
        CalibrationFile, FrictionCorrectionConfig, PerJoint, ThresholdSpec,
    };
    let mut f = CalibrationFile::default();
    f.thresholds.insert("momentum".into(), vec![1.5, 2.25]);
    f.thresholds
        .insert("my monitor.v2 \"x\"\u{1b}\u{301}".into(), vec![0.5, 0.75]);
    f.friction_correction.insert(
        "momentum".into(),
        FrictionCorrectionConfig {
            coulomb: PerJoint::List(vec![0.5, 0.25]),
            viscous: PerJoint::Scalar(4.000000000000001e-7),
            smoothing: 0.01,
            velocity_filter_hz: 5.0,
        },
    );
    let text = f.to_toml("test");
    let back = CalibrationFile::from_str_named(&text, "cal.toml")
        .unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(back, f, "{text}");
    let r = robot();
    let mut m = MonitorsFile::from_str_named(
        "[[monitor]]\nname = \"momentum\"\nmethod = \"momentum_observer\"\n",
        "inline",
    )
    .unwrap_or_else(|e| panic!("{e}"))
    .monitor
    .remove(0);
    let dof = r.model.dof();
    assert_eq!(dof, 2);
    assert!(
        back.apply("momentum", &mut m, dof, "cal.toml")
            .unwrap_or_else(|e| panic!("{e}"))
    );
    assert_eq!(
        m.thresholds,
        Some(ThresholdSpec::Values(PerJoint::List(vec![1.5, 2.25])))
    );
    assert_eq!(
        m.friction_correction,
        f.friction_correction.get("momentum").cloned()
    );
    let built = Monitor::new(&r, &m, "inline", 0).unwrap_or_else(|e| panic!("{e}"));
    let fc = built.friction_correction().expect("applied");
    assert_eq!(
        (fc.coulomb()[1], fc.viscous()[0]),
        (0.25, 4.000000000000001e-7)
    );
    assert!(
        !back
            .apply("other", &mut m, dof, "cal.toml")
            .unwrap_or_else(|e| panic!("{e}")),
        "no thresholds for another name"
    );
    // For a robot of another joint count: an error naming the file and the table, with a
    // name that needs quoting written as in the file.
    let e = back
        .apply("momentum", &mut m, 3, "cal.toml")
        .expect_err("two entries for three joints");
    assert_eq!(
        (e.file.as_str(), e.element.as_str()),
        ("cal.toml", "[friction_correction.momentum]"),
        "{e}"
    );
    assert!(
        e.message
            .contains("`coulomb` has 2 entries, the robot has 3 joints"),
        "{e}"
    );
    let odd = "my monitor.v2 \"x\"\u{1b}\u{301}";
    let e = back
        .apply(odd, &mut m, 3, "cal.toml")
        .expect_err("two entries for three joints");
    assert_eq!(e.element, "[thresholds]");
    assert!(
        e.message.contains(&format!(
            "`{}` has 2 entries",
            toml::Value::String(odd.into())
        )),
        "{e}"
    );
    let e = CalibrationFile::from_str_named(
        "[thresholds]\nmomentum = [1.0]\n[frictions]\n",
        "cal.toml",
    )
    .expect_err("unknown table");
    let s = e.to_string();
    assert!(s.contains("cal.toml") && s.contains("frictions"), "{s}");
}

/// A monitor's `contact_thresholds` (the lower level) may not exceed its `thresholds` (the
/// collision level) on any joint: the contact flag would then miss what the collision flag
/// saw. Equal levels are one level.
#[test]
fn contact_thresholds_may_not_exceed_the_collision_thresholds() {
    let r = robot();
    let build = |contact: &str| {
        let text = format!(
            "[[monitor]]\nname = \"m\"\nmethod = \"momentum_observer\"\nthresholds = [1.0, 2.0]\ncontact_thresholds = {contact}\n"
        );
        let f = MonitorsFile::from_str_named(&text, "inline").unwrap_or_else(|e| panic!("{e}"));
        Monitor::<N>::new(&r, &f.monitor[0], "inline", 0).map(|_| ())
    };
    build("[0.5, 2.0]").unwrap_or_else(|e| panic!("{e}"));
    let e = build("[0.5, 2.5]").expect_err("contact above collision on joint 2");
    assert!(
        e.message
            .contains("`contact_thresholds` must not exceed `thresholds`: 2.5 > 2 on joint"),
        "{e}"
    );
}

/// A threshold that is not a positive number flags a collision on every sample (the
/// detector's test is `!(|mu| <= threshold)`): negative, zero, NaN and negative fractions
/// are refused, in a monitors file and in a calibration file alike.
#[test]
fn thresholds_must_be_positive_numbers() {
    let r = robot();
    let build = |t: &str| {
        let text = format!("[[monitor]]\nname = \"m\"\nmethod = \"momentum_observer\"\n{t}\n");
        let f = MonitorsFile::from_str_named(&text, "inline").unwrap_or_else(|e| panic!("{e}"));
        Monitor::<N>::new(&r, &f.monitor[0], "inline", 0).map(|_| ())
    };
    build("thresholds = [1.0, 2.0]").unwrap_or_else(|e| panic!("{e}"));
    for (t, needle) in [
        (
            "thresholds = -1.0",
            "`thresholds` must be finite and > 0: -1",
        ),
        (
            "thresholds = [1.0, 0.0]",
            "`thresholds` must be finite and > 0: 0",
        ),
        ("thresholds = nan", "`thresholds` must be finite"),
        (
            "thresholds = { fraction_of_torque_limit = -0.05 }",
            "`thresholds` must be finite and > 0",
        ),
        (
            "thresholds = [1.0, 2.0]\ncontact_thresholds = [-0.5, 1.0]",
            "`contact_thresholds` must be finite and > 0",
        ),
    ] {
        let e = build(t).expect_err(t);
        assert!(e.message.contains(needle), "{t}: {e}");
    }
    let cal = CalibrationFile::from_str_named("[thresholds]\nm = [1.0, nan]\n", "cal.toml")
        .unwrap_or_else(|e| panic!("{e}"));
    let text = "[[monitor]]\nname = \"m\"\nmethod = \"momentum_observer\"\n";
    let mut f = MonitorsFile::from_str_named(text, "inline").unwrap_or_else(|e| panic!("{e}"));
    let e = cal
        .apply("m", &mut f.monitor[0], 2, "cal.toml")
        .expect_err("a NaN threshold");
    let s = e.to_string();
    assert!(
        s.contains("cal.toml") && s.contains("must be finite and > 0"),
        "{s}"
    );
}

/// A rigid geared robot's model carries B as armature: the motor-side observers, which add
/// `B theta_dot` to the link momentum, would count it twice, and are refused.
#[test]
fn motor_side_observers_are_refused_on_a_model_with_armature() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots");
    let mut lwr =
        Robot::<7>::from_urdf(dir.join("lwr4.urdf"), Some(&dir.join("lwr4.profile.toml")))
            .unwrap_or_else(|e| panic!("{e}"));
    let b: Vec<f64> = (0..7)
        .map(|i| lwr.profile.as_ref().unwrap().joints[i].motor_inertia)
        .collect();
    lwr.model = lwr.model.with_armature(&b).unwrap();
    for method in ["total_momentum_observer", "motor_friction_observer"] {
        let text = format!("[[monitor]]\nmethod = \"{method}\"\ngain = 25.0\n");
        let f = MonitorsFile::from_str_named(&text, "inline").unwrap_or_else(|e| panic!("{e}"));
        let e = Monitor::<7>::new(&lwr, &f.monitor[0], "inline", 0)
            .map(|_| ())
            .expect_err("B counted twice");
        assert!(
            e.to_string()
                .contains("carries the motor inertia B as armature"),
            "{e}"
        );
    }
}

/// The motor-side observers report a bad gain as a bad gain; only a profile without the
/// motor inertia B is reported as one.
#[test]
fn a_bad_gain_is_not_reported_as_a_missing_motor_inertia() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots");
    let text = "[[monitor]]\nmethod = \"total_momentum_observer\"\ngain = -1.0\n";
    let f = MonitorsFile::from_str_named(text, "inline").unwrap_or_else(|e| panic!("{e}"));
    let lwr = Robot::<7>::from_urdf(dir.join("lwr4.urdf"), Some(&dir.join("lwr4.profile.toml")))
        .unwrap_or_else(|e| panic!("{e}"));
    let e = Monitor::<7>::new(&lwr, &f.monitor[0], "inline", 0)
        .map(|_| ())
        .expect_err("a negative gain");
    assert!(!e.message.contains("motor_inertia"), "{e}");
    assert!(e.message.contains("gain"), "{e}");
    // Without B in the profile (the planar arm's has none), that is what it says.
    let e = Monitor::<N>::new(&robot(), &f.monitor[0], "inline", 0)
        .map(|_| ())
        .expect_err("no motor inertia");
    assert!(e.message.contains("needs motor_inertia > 0"), "{e}");
}

/// An energy observer has one gain and a threshold in W: a list of gains (all but the first
/// used to be dropped) and a fraction of a torque limit are refused; a one-entry list is
/// that one number.
#[test]
fn an_energy_observer_takes_one_gain_and_a_power_threshold() {
    let r = robot();
    let build = |extra: &str| {
        let text = format!("[[monitor]]\nname = \"e\"\nmethod = \"energy_observer\"\n{extra}\n");
        let f = MonitorsFile::from_str_named(&text, "inline").unwrap_or_else(|e| panic!("{e}"));
        Monitor::<N>::new(&r, &f.monitor[0], "inline", 0).map(|_| ())
    };
    build("gain = [25.0]\nthresholds = 0.5").unwrap_or_else(|e| panic!("{e}"));
    build("gain = 25.0\nthresholds = 0.5").unwrap_or_else(|e| panic!("{e}"));
    let e = build("gain = [25.0, 50.0]").expect_err("two gains");
    assert!(e.message.contains("one number, not 2 entries"), "{e}");
    let e = build("thresholds = { fraction_of_torque_limit = 0.05 }").expect_err("a fraction");
    assert!(e.message.contains("a power [W]"), "{e}");
}
