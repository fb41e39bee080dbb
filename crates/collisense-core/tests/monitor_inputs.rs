//! Every monitoring method refuses bad samples with an error value and leaves its state
//! untouched: after a refused sample it continues exactly as a twin that never saw it.

use collisense_core::monitor::*;
use collisense_core::{
    JointState, JointVector, Model, SampleError, TorqueSource, Workspace, fixtures,
};

const N: usize = 7;
type V = JointVector<N>;

fn model() -> Model<N> {
    fixtures::seven_dof_arm::<N>().expect("fixture")
}

fn sample(k: usize) -> JointState<N> {
    let t = k as f64 * 1e-3;
    let f = |a: f64| V::from_fn(|i, _| a * ((i + 1) as f64 * t * 3.0).sin());
    JointState {
        t,
        q: f(0.5),
        qd: f(0.3),
        qdd: f(0.2),
        theta: f(0.5),
        theta_dot: f(0.3),
        tau_m: f(20.0),
        tau_j: f(18.0),
        q_des: f(0.5),
        qd_des: f(0.3),
        qdd_des: f(0.1),
        ..Default::default()
    }
}

/// The bad variants of sample `k`: NaN, infinity and out-of-range values in each field a
/// method may read, and a time that does not advance.
fn bad_samples(k: usize) -> Vec<(&'static str, JointState<N>)> {
    // Between two good samples, so that an accepted one (a field the method does not read)
    // is a valid sample for it.
    let mut s = sample(k);
    s.t -= 0.5e-3;
    let mut out = Vec::new();
    let mut push = |what, f: &dyn Fn(&mut JointState<N>)| {
        let mut b = s;
        f(&mut b);
        out.push((what, b));
    };
    push("q nan", &|b| b.q[2] = f64::NAN);
    push("q out of range", &|b| b.q[1] = 10.0);
    push("qd inf", &|b| b.qd[0] = f64::INFINITY);
    push("qd out of range", &|b| b.qd[3] = 100.0);
    push("qdd nan", &|b| b.qdd[4] = f64::NAN);
    push("theta_dot nan", &|b| b.theta_dot[5] = f64::NAN);
    push("tau_m nan", &|b| b.tau_m[6] = f64::NAN);
    push("tau_m out of range", &|b| b.tau_m[6] = 1e6);
    push("tau_j nan", &|b| b.tau_j[0] = f64::NAN);
    push("tau_f nan", &|b| b.tau_f[0] = f64::NAN);
    push("tau_f out of range", &|b| b.tau_f[2] = -1e6);
    push("theta_dot out of range", &|b| b.theta_dot[1] = 100.0);
    push("q_des nan", &|b| b.q_des[1] = f64::NAN);
    push("time repeats", &|b| b.t -= 0.5e-3);
    push("time nan", &|b| b.t = f64::NAN);
    out
}

/// Runs `step` on a monitor and a twin; the monitor also sees every bad sample between the
/// good ones (the twin only those the monitor accepted). Those in `must_refuse` must be
/// refused, and the outputs of the two must stay bit-identical.
fn check<M: Clone>(
    name: &str,
    must_refuse: &[&str],
    m: M,
    step: impl FnMut(&mut M, &Model<N>, &mut Workspace<N>, &JointState<N>) -> Result<V, SampleError>,
) {
    check_with(name, must_refuse, model(), bad_samples, m, step);
}

/// [`check`] on `model` with the bad samples `bad`; the outputs of the good samples must
/// also stay finite.
fn check_with<M: Clone>(
    name: &str,
    must_refuse: &[&str],
    model: Model<N>,
    bad: fn(usize) -> Vec<(&'static str, JointState<N>)>,
    mut m: M,
    mut step: impl FnMut(&mut M, &Model<N>, &mut Workspace<N>, &JointState<N>) -> Result<V, SampleError>,
) {
    let mut ws = Workspace::<N>::new();
    let mut twin = m.clone();
    let mut refused = 0;
    for k in 0..20 {
        if k > 2 {
            for (what, b) in bad(k) {
                match step(&mut m, &model, &mut ws, &b) {
                    Err(_) => refused += 1,
                    Ok(_) => {
                        assert!(
                            !must_refuse.contains(&what) && what != "time nan",
                            "{name}: accepted a sample with {what}"
                        );
                        step(&mut twin, &model, &mut ws, &b).expect("twin accepts it too");
                    }
                }
            }
        }
        let s = sample(k);
        let a = step(&mut m, &model, &mut ws, &s)
            .unwrap_or_else(|e| panic!("{name}: good sample refused: {e}"));
        let b = step(&mut twin, &model, &mut ws, &s).expect("twin");
        assert_eq!(a, b, "{name}: state changed by a refused sample");
        assert!(
            a.iter().all(|x| x.is_finite()),
            "{name}: a sample poisoned the state: {a}"
        );
    }
    assert!(refused > 0, "{name}: refused nothing");
}

const LINK_M: &[&str] = &[
    "q nan",
    "q out of range",
    "qd inf",
    "qd out of range",
    "tau_m nan",
    "tau_m out of range",
    "tau_f nan",
    "time repeats",
];
const LINK_J: &[&str] = &[
    "q nan",
    "q out of range",
    "qd inf",
    "qd out of range",
    "tau_j nan",
    "tau_f nan",
    "time repeats",
];
const TOTAL: &[&str] = &[
    "q nan",
    "qd inf",
    "theta_dot nan",
    "tau_m nan",
    "tau_f nan",
    "time repeats",
];
const MOTOR: &[&str] = &["theta_dot nan", "tau_m nan", "tau_j nan", "time repeats"];
const DIRECT: &[&str] = &["q nan", "qd inf", "qdd nan", "tau_m nan", "tau_f nan"];
const INVERSE: &[&str] = &["q_des nan", "tau_m nan", "tau_f nan"];
const TORQUE_M: &[&str] = &["tau_m nan", "tau_m out of range", "tau_f nan"];
const TORQUE_J: &[&str] = &["tau_j nan", "tau_f nan", "time repeats"];

fn v1(x: f64) -> V {
    V::from_element(x)
}

#[test]
fn momentum_observers_refuse_bad_samples() {
    let m = model();
    check(
        "MomentumObserver",
        LINK_M,
        MomentumObserver::new(&m, v1(50.0), TorqueSource::Motor).expect("new"),
        |o, m, ws, s| o.step(m, ws, s).copied(),
    );
    check(
        "LinkMomentumObserver",
        LINK_J,
        MomentumObserver::new(&m, v1(50.0), TorqueSource::Joint).expect("new"),
        |o, m, ws, s| o.step(m, ws, s).copied(),
    );
    check(
        "TotalMomentumObserver",
        TOTAL,
        TotalMomentumObserver::new(&m, v1(50.0), v1(2.0)).expect("new"),
        |o, m, ws, s| o.step(m, ws, s).copied(),
    );
    check(
        "MotorFrictionObserver",
        MOTOR,
        MotorFrictionObserver::new(&m, v1(50.0), v1(2.0)).expect("new"),
        |o, m, _ws, s| o.step(m, s).copied(),
    );
}

#[test]
fn other_observers_refuse_bad_samples() {
    let m = model();
    check(
        "VelocityObserver",
        LINK_M,
        VelocityObserver::new(&m, v1(15.0), TorqueSource::Motor).expect("new"),
        |o, m, ws, s| o.step(m, ws, s).copied(),
    );
    for form in [EnergyForm::Total, EnergyForm::Kinetic] {
        check(
            "EnergyObserver",
            LINK_J,
            EnergyObserver::<N>::new(25.0, form, TorqueSource::Joint).expect("new"),
            |o, m, ws, s| o.step(m, ws, s).map(V::from_element),
        );
    }
    check(
        "DirectEstimation/measured",
        DIRECT,
        DirectEstimation::new(TorqueSource::Motor, Acceleration::Measured).expect("new"),
        |o, m, ws, s| o.step(m, ws, s).copied(),
    );
    check(
        "DirectEstimation/differentiated",
        LINK_M,
        DirectEstimation::new(
            TorqueSource::Motor,
            Acceleration::Differentiated { cutoff_hz: 50.0 },
        )
        .expect("new"),
        |o, m, ws, s| o.step(m, ws, s).copied(),
    );
    check(
        "InverseDynamics",
        INVERSE,
        InverseDynamics::new(TorqueSource::Motor),
        |o, m, ws, s| o.step(m, ws, s).copied(),
    );
    check(
        "AbsoluteTorque",
        TORQUE_M,
        AbsoluteTorque::new(TorqueSource::Motor),
        |o, m, _ws, s| o.step(m, s).copied(),
    );
    check(
        "TorqueChange",
        TORQUE_J,
        TorqueChange::new(TorqueSource::Joint, 100.0).expect("new"),
        |o, m, _ws, s| o.step(m, s).copied(),
    );
}

#[test]
fn torque_tube_refuses_bad_samples() {
    let m = model();
    let mut tube = TorqueTube::new(TorqueSource::Motor, vec![TubeSample::<N>::default(); 64]);
    tube.start_run();
    for k in 0..20 {
        tube.record(&m, &sample(k)).expect("record");
    }
    tube.finish_run();
    assert!(
        tube.record(&m, &bad_samples(3)[6].1).is_err(),
        "tau_m nan refused while recording"
    );
    tube.start_run();
    check("TorqueTube", TORQUE_M, tube, |o, m, _ws, s| {
        o.step(m, s).copied()
    });
}

#[test]
fn bad_parameters_are_refused() {
    let m = model();
    assert!(MomentumObserver::new(&m, v1(0.0), TorqueSource::Motor).is_err());
    assert!(MomentumObserver::new(&m, v1(f64::NAN), TorqueSource::Motor).is_err());
    assert!(VelocityObserver::new(&m, v1(-1.0), TorqueSource::Motor).is_err());
    assert!(EnergyObserver::<N>::new(0.0, EnergyForm::Total, TorqueSource::Motor).is_err());
    assert!(TotalMomentumObserver::new(&m, v1(10.0), v1(0.0)).is_err());
    assert!(TorqueChange::<N>::new(TorqueSource::Motor, -1.0).is_err());
    let mut full = TorqueTube::new(TorqueSource::Motor, [TubeSample::<N>::default(); 2]);
    full.start_run();
    full.record(&m, &sample(0)).expect("1");
    full.record(&m, &sample(1)).expect("2");
    assert!(full.record(&m, &sample(2)).is_err(), "a full tube refuses");
}

/// Finite values far beyond any physical range, on a model without limits (a URDF without
/// `effort` or `velocity`): the range checks cannot refuse them, and the terms a monitor
/// computes from them overflow.
fn huge_samples(k: usize) -> Vec<(&'static str, JointState<N>)> {
    let mut s = sample(k);
    s.t -= 0.5e-3;
    let mut out = Vec::new();
    let mut push = |what, f: &dyn Fn(&mut JointState<N>)| {
        let mut b = s;
        f(&mut b);
        out.push((what, b));
    };
    push("qd 1e160", &|b| b.qd[1] = 1e160);
    push("qdd 1e308", &|b| b.qdd[2] = 1e308);
    push("theta_dot 1e306", &|b| b.theta_dot[3] = 1e306);
    push("tau_m 1.7e308", &|b| b.tau_m[4] = 1.7e308);
    push("tau_j -1.7e308", &|b| b.tau_j[5] = -1.7e308);
    push("tau_f -1.5e308", &|b| b.tau_f[0] = -1.5e308);
    push("time repeats", &|b| b.t -= 0.5e-3);
    out
}

#[test]
fn huge_finite_samples_never_poison_a_monitor() {
    let m = fixtures::random_chain::<N>(7, N).expect("chain without limits");
    let chain = || fixtures::random_chain::<N>(7, N).expect("chain");
    check_with(
        "MomentumObserver",
        &[],
        chain(),
        huge_samples,
        MomentumObserver::new(&m, v1(50.0), TorqueSource::Motor).expect("new"),
        |o, m, ws, s| o.step(m, ws, s).copied(),
    );
    check_with(
        "LinkMomentumObserver",
        &[],
        chain(),
        huge_samples,
        MomentumObserver::new(&m, v1(50.0), TorqueSource::Joint).expect("new"),
        |o, m, ws, s| o.step(m, ws, s).copied(),
    );
    check_with(
        "TotalMomentumObserver",
        &[],
        chain(),
        huge_samples,
        TotalMomentumObserver::new(&m, v1(50.0), v1(2.0)).expect("new"),
        |o, m, ws, s| o.step(m, ws, s).copied(),
    );
    check_with(
        "MotorFrictionObserver",
        &[],
        chain(),
        huge_samples,
        MotorFrictionObserver::new(&m, v1(50.0), v1(2.0)).expect("new"),
        |o, m, _ws, s| o.step(m, s).copied(),
    );
    check_with(
        "VelocityObserver",
        &[],
        chain(),
        huge_samples,
        VelocityObserver::new(&m, v1(15.0), TorqueSource::Motor).expect("new"),
        |o, m, ws, s| o.step(m, ws, s).copied(),
    );
    for form in [EnergyForm::Total, EnergyForm::Kinetic] {
        check_with(
            "EnergyObserver",
            &[],
            chain(),
            huge_samples,
            EnergyObserver::<N>::new(25.0, form, TorqueSource::Joint).expect("new"),
            |o, m, ws, s| o.step(m, ws, s).map(V::from_element),
        );
    }
    check_with(
        "DirectEstimation/differentiated",
        &[],
        chain(),
        huge_samples,
        DirectEstimation::new(
            TorqueSource::Motor,
            Acceleration::Differentiated { cutoff_hz: 50.0 },
        )
        .expect("new"),
        |o, m, ws, s| o.step(m, ws, s).copied(),
    );
    check_with(
        "TorqueChange",
        &[],
        chain(),
        huge_samples,
        TorqueChange::new(TorqueSource::Joint, 100.0).expect("new"),
        |o, m, _ws, s| o.step(m, s).copied(),
    );
}
