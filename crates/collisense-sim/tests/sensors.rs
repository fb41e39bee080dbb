//! The sensor front end of the survey's Sec. VII-B, one nonideality at a time, through the
//! crate's public API on the real LWR asset (`assets/robots/lwr4.urdf` with its profile,
//! whose `[sensors]` table gives every value): the motor encoder and its filter (1), the
//! tau_J noise, hysteresis, 12-bit quantisation and filter (2), the harmonic-drive ripple
//! (3), the link position estimate (4), the differentiated and filtered link velocity (5),
//! the link-side Coulomb friction (6), the monitors' 50 % end-effector mass (7) and the 1 ms
//! delays (8). The sensor effects are driven through [`SensorChain`] directly with known
//! signals, the way the runner drives it (`measure` at each sample, `advance` at each
//! simulation step); the effects the runner applies (6, 7) and the wiring of the profile
//! into the runner's chain go through a [`Runner`] scenario with `[effects]`. Every tolerance
//! is derived from the discretisation or from rounding; the tests print what they measured.
//! Run in release mode.

mod common;
use common::lwr4;

use std::f64::consts::{E, FRAC_1_SQRT_2, FRAC_PI_4, PI, TAU};
use std::sync::OnceLock;

use collisense_core::spatial::Inertia;
use collisense_core::{JointState, JointVector, Workspace, dynamics};
use collisense_model::Sensors;
use collisense_sim::friction::FrictionModel;
use collisense_sim::robot::no_load;
use collisense_sim::scenario::LINK_COULOMB_FRICTION;
use collisense_sim::{Effects, JointParams, Runner, Scenario, SensorChain, SimState};

const N: usize = 7;
type V = JointVector<N>;

/// Name the inline scenarios report in their errors.
const FILE: &str = "<sensors>";

/// A commanded motor torque that every effect must pass through untouched.
const TAU_M: [f64; N] = [1.5, -2.5, 3.5, -4.5, 0.25, -0.75, 0.125];

/// A bent LWR pose away from singularities.
const BENT: [f64; N] = [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0];

/// The time constant of the profile's 300 Hz first-order filters, `1 / (2 pi 300 Hz)`.
fn tau_300() -> f64 {
    1.0 / (TAU * 300.0)
}

/// What the runner hands the LWR's sensor chain: the profile's `[sensors]`, `K_J`, the gear
/// ratios and the torque sensor ranges.
struct Lwr {
    spec: Sensors,
    stiffness: V,
    gear: V,
    range: V,
}

fn lwr() -> &'static Lwr {
    static LWR: OnceLock<Lwr> = OnceLock::new();
    LWR.get_or_init(|| {
        let robot = lwr4();
        let profile = robot.profile.clone().expect("lwr4.profile.toml is loaded");
        let params = JointParams::<N>::from_profile(&profile);
        let range = V::from_fn(|i, _| profile.joints[i].torque_sensor_range);
        assert!(
            range.min() > 0.0,
            "every LWR joint has a torque sensor range"
        );
        Lwr {
            spec: profile.sensors,
            stiffness: params.stiffness,
            gear: params.gear_ratio,
            range,
        }
    })
}

/// The spec values the tests check against (the survey's Sec. VII-B list): reading them
/// from the profile once, here, makes a changed profile fail loudly rather than silently
/// move every expectation.
#[test]
fn the_profile_carries_the_sec_vii_b_values() {
    let s = lwr().spec;
    assert_eq!(s.motor_encoder_increments, 400);
    assert_eq!(s.position_filter_hz, 300.0);
    assert_eq!(s.joint_torque_noise, 0.3);
    assert_eq!(s.joint_torque_hysteresis, 0.2);
    assert_eq!(s.joint_torque_bits, 12);
    assert_eq!(s.joint_torque_filter_hz, 300.0);
    assert_eq!(s.velocity_filter_hz, 300.0);
    assert_eq!(s.harmonic_drive_ripple, 0.2);
    assert_eq!(s.position_delay, 0.001);
    assert_eq!(s.joint_torque_delay, 0.001);
    assert_eq!(LINK_COULOMB_FRICTION, 0.5);
    assert_eq!(
        lwr().gear.as_slice(),
        &[160.0, 160.0, 160.0, 160.0, 100.0, 100.0, 100.0]
    );
    assert_eq!(
        lwr().range.as_slice(),
        &[200.0, 200.0, 100.0, 100.0, 50.0, 50.0, 50.0]
    );
}

/// The LWR's chain with `effects`, sampled every `dt`, as the runner builds it.
fn chain(effects: Effects, dt: f64) -> SensorChain<N> {
    let l = lwr();
    SensorChain::new(N, effects, l.spec, l.stiffness, l.gear, l.range, dt, 7)
}

fn only(name: &str) -> Effects {
    Effects::only(name).unwrap_or_else(|| panic!("{name} is a Sec. VII-B effect"))
}

fn v(x: [f64; N]) -> V {
    V::from_column_slice(&x)
}

/// A state with the link and motor at `q` and `theta` and the velocities given.
fn state(q: V, qd: V, theta: V, theta_dot: V) -> SimState<N> {
    SimState {
        q,
        qd,
        theta,
        theta_dot,
    }
}

/// One sample: the time, what was true and what the chain measured.
struct Rec {
    t: f64,
    x: SimState<N>,
    tau_j: V,
    m: JointState<N>,
}

/// Plays `signal(t) -> (true state, true tau_J)` through `chain` the way the runner does:
/// `measure` at every sample `t_k = k dt`, then `substeps` calls of `advance` up to `t_{k+1}`.
fn drive(
    chain: &mut SensorChain<N>,
    dt: f64,
    substeps: usize,
    samples: usize,
    signal: impl Fn(f64) -> (SimState<N>, V),
) -> Vec<Rec> {
    let h = dt / substeps as f64;
    let tau_m = v(TAU_M);
    let mut out = Vec::with_capacity(samples);
    for k in 0..samples {
        let t = (k * substeps) as f64 * h;
        let (x, tau_j) = signal(t);
        let mut m = chain.measure(t, &x, &tau_j, &tau_m);
        // As the runner does: the command's noise once the controller has given it.
        m.tau_m = chain.motor_torque(&tau_m);
        out.push(Rec { t, x, tau_j, m });
        for s in 1..=substeps {
            let (x, tau) = signal((k * substeps + s) as f64 * h);
            chain.advance(h, &x, &tau);
        }
    }
    out
}

/// A moving arm: smooth link motion, a joint deflection that is not `K_J^-1 tau_J` (so the
/// estimate (25) differs from the true q), a tau_J of a few N m that reverses.
fn moving(t: f64) -> (SimState<N>, V) {
    let k = lwr().stiffness;
    let q = V::from_fn(|i, _| 0.1 * i as f64 + 0.4 * (3.0 * t + i as f64).sin());
    let qd = V::from_fn(|i, _| 1.2 * (3.0 * t + i as f64).cos());
    let tau = V::from_fn(|i, _| 1.0 + 5.0 * (7.0 * t + 0.5 * i as f64).sin());
    let tau_dot = V::from_fn(|i, _| 35.0 * (7.0 * t + 0.5 * i as f64).cos());
    let theta = V::from_fn(|i, _| q[i] + tau[i] / k[i] + 1e-3 * (1.0 + (5.0 * t).sin()));
    let theta_dot = V::from_fn(|i, _| qd[i] + tau_dot[i] / k[i] + 5e-3 * (5.0 * t).cos());
    (state(q, qd, theta, theta_dot), tau)
}

/// An inline scenario on the LWR: `body` is everything after the robot line.
fn scenario(body: &str) -> Scenario {
    let text = format!("name = \"sensors\"\nrobot = \"../robots/lwr4.urdf\"\n{body}");
    Scenario::from_str_named(&text, FILE).unwrap_or_else(|e| panic!("inline scenario: {e}"))
}

fn runner(body: &str) -> Runner<N> {
    Runner::new(&scenario(body), lwr4(), FILE).unwrap_or_else(|e| panic!("runner: {e}"))
}

/// A short closed-loop LWR run (joint PD + gravity on the measured state, a sinusoid on
/// every joint) at `rate` Hz with the `[effects]` lines `effects`.
fn lwr_run(rate: f64, duration: f64, effects: &str) -> Runner<N> {
    runner(&format!(
        "duration = {duration}\nsample_rate = {rate}\nseed = 3\n\
         q0 = [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]\n\
         [controller]\nkind = \"pd_gravity\"\nomega = 20.0\nzeta = 0.9\n\
         [trajectory]\nkind = \"sinusoid\"\namplitude = [0.1]\nomega = [4.0]\n\
         [effects]\n{effects}\n"
    ))
}

/// Least-squares amplitude and phase of `y = A sin(w t + phi)` over whole periods of
/// uniformly spaced samples (the discrete sines and cosines are then exactly orthogonal).
fn fit_sine(y: &[f64], phase: impl Fn(usize) -> f64) -> (f64, f64) {
    let m = y.len() as f64;
    let (mut s, mut c) = (0.0, 0.0);
    for (k, yk) in y.iter().enumerate() {
        let (sk, ck) = phase(k).sin_cos();
        s += yk * sk;
        c += yk * ck;
    }
    let (a_s, a_c) = (2.0 * s / m, 2.0 * c / m);
    (a_s.hypot(a_c), a_c.atan2(a_s))
}

// --- No effect ---------------------------------------------------------------------------

/// With no Sec. VII-B effect on, the chain passes the true signals through bit for bit (q,
/// qd, theta, theta_dot, tau_J, tau_m, t), both fed directly with a moving arm (at the runner's
/// pattern of `advance` sub-steps) and in a closed-loop runner; the two effects the runner
/// applies itself (6 link friction, 7 model mass) leave the chain ideal as well.
#[test]
fn with_no_effect_the_measured_signals_are_the_true_ones() {
    for effects in [
        Effects::default(),
        only("link_friction"),
        only("payload_model_error"),
    ] {
        let mut c = chain(effects, 1e-3);
        for r in drive(&mut c, 1e-3, 3, 300, moving) {
            let m = &r.m;
            assert_eq!(m.t, r.t);
            assert_eq!(m.q, r.x.q, "{effects:?} q at {} s", r.t);
            assert_eq!(m.qd, r.x.qd, "{effects:?} qd at {} s", r.t);
            assert_eq!(m.theta, r.x.theta, "{effects:?} theta at {} s", r.t);
            assert_eq!(m.theta_dot, r.x.theta_dot, "{effects:?} theta_dot");
            assert_eq!(m.tau_j, r.tau_j, "{effects:?} tau_J at {} s", r.t);
            assert_eq!(m.tau_m, v(TAU_M), "{effects:?} tau_m");
        }
    }
    let samples = lwr_run(1000.0, 0.1, "").collect();
    for s in &samples {
        let (m, x) = (&s.measured, &s.truth.state);
        assert_eq!(
            (m.q, m.qd, m.theta, m.theta_dot),
            (x.q, x.qd, x.theta, x.theta_dot),
            "runner, no effect, at {} s",
            m.t
        );
        assert_eq!(m.tau_j, s.truth.tau_j, "runner tau_J at {} s", m.t);
    }
    println!("ideal: {} runner samples, all bit-identical", samples.len());
}

/// Each effect alone changes only the signals it models and leaves the others bit-identical
/// (Sec. VII-B 1-8): theta effects (encoder, filter, delay) touch theta and the theta_dot
/// differentiated from it; tau_J effects (noise, hysteresis, 12 bits, filter, ripple, delay)
/// touch tau_J only (the tau_J noise leaves theta untouched); (25) touches q only, the
/// differentiated velocity qd only, and the runner's effects (6, 7) nothing here.
#[test]
fn each_effect_changes_only_its_own_signals() {
    // Expected change of (q, qd, theta, theta_dot, tau_J).
    let theta = [false, false, true, true, false];
    let tau = [false, false, false, false, true];
    let expected: [(&str, [bool; 5]); 13] = [
        ("encoder_quantization", theta),
        ("position_filter", theta),
        ("torque_noise", tau),
        ("torque_hysteresis", tau),
        ("torque_quantization", tau),
        ("torque_filter", tau),
        ("harmonic_drive_ripple", tau),
        ("link_position_estimate", [true, false, false, false, false]),
        (
            "velocity_differentiation",
            [false, true, false, false, false],
        ),
        ("link_friction", [false; 5]),
        ("payload_model_error", [false; 5]),
        ("position_delay", theta),
        ("torque_delay", tau),
    ];
    assert_eq!(
        expected.map(|(n, _)| n),
        Effects::NAMES,
        "one row per effect, in the survey's order"
    );
    for (name, want) in expected {
        let mut c = chain(only(name), 1e-3);
        let mut changed = [false; 5];
        for r in drive(&mut c, 1e-3, 3, 300, moving) {
            let m = &r.m;
            let pairs = [
                (m.q, r.x.q),
                (m.qd, r.x.qd),
                (m.theta, r.x.theta),
                (m.theta_dot, r.x.theta_dot),
                (m.tau_j, r.tau_j),
            ];
            for (c, (a, b)) in changed.iter_mut().zip(pairs) {
                *c |= a != b;
            }
            assert_eq!(m.tau_m, v(TAU_M), "{name} changed tau_m");
            assert_eq!(m.t, r.t, "{name} changed t");
        }
        println!("{name:26} changes (q, qd, theta, theta_dot, tau_J) = {changed:?}");
        assert_eq!(changed, want, "{name}");
    }
}

// --- 1) Motor encoder and theta filter ---------------------------------------------------

/// Sec. VII-B 1, encoder: theta is read by a 400-increment-per-revolution encoder on the
/// motor shaft, i.e. before the gear: the link-side quantum is `2 pi / (400 N)` (9.8e-5 rad
/// for N = 160, 1.6e-4 rad for N = 100), every reading is a whole number of increments of
/// the motor angle `N theta`, consecutive levels are exactly one quantum apart and the error
/// is at most half a quantum (and reaches it).
#[test]
fn encoder_rounds_the_motor_angle_to_400_increments_per_motor_revolution() {
    let l = lwr();
    let quantum = V::from_fn(|i, _| TAU / (400.0 * l.gear[i]));
    let samples = 2000;
    // 60 quanta swept per joint, 0.03 quantum per sample, from an offset off the grid.
    let rate = quantum * (60.0 / samples as f64 / 1e-3);
    let signal = |t: f64| {
        let theta = V::from_fn(|i, _| 0.3 + 0.1 * i as f64 + rate[i] * t);
        (state(theta, rate, theta, rate), V::zeros())
    };
    let mut c = chain(only("encoder_quantization"), 1e-3);
    let recs = drive(&mut c, 1e-3, 1, samples, signal);
    let mut worst_err = V::zeros();
    let mut worst_frac = 0.0f64;
    let mut steps = vec![Vec::new(); N];
    for (k, r) in recs.iter().enumerate() {
        for i in 0..N {
            let increments = r.m.theta[i] * l.gear[i] / (TAU / 400.0);
            worst_frac = worst_frac.max((increments - increments.round()).abs());
            worst_err[i] = worst_err[i].max((r.m.theta[i] - r.x.theta[i]).abs());
            if k > 0 && r.m.theta[i] != recs[k - 1].m.theta[i] {
                steps[i].push(r.m.theta[i] - recs[k - 1].m.theta[i]);
            }
        }
    }
    println!("link-side quanta  {:?}", quantum.as_slice());
    println!(
        "max |theta^ - theta| / quantum {:?}",
        worst_err.component_div(&quantum).as_slice()
    );
    println!("max distance of N theta^ from a whole increment: {worst_frac:.1e} increments");
    // The reading is round(N theta / q_m) q_m / N: its distance from a whole number of
    // increments is the rounding of |N theta / q_m| <= 3e4 increments, 3e4 eps = 7e-12.
    assert!(worst_frac < 1e-9, "{worst_frac}");
    for i in 0..N {
        // Half a quantum, plus the rounding of theta (~1 rad, 2e-16) on a 1e-4 rad quantum.
        assert!(
            worst_err[i] <= 0.5 * quantum[i] * (1.0 + 1e-9),
            "joint {i}: error {} > half the quantum {}",
            worst_err[i],
            0.5 * quantum[i]
        );
        // The sweep moves 0.03 quantum per sample, so some sample lands within 0.03 quantum
        // of a rounding threshold: the quantum is not finer than 2 pi / (400 N).
        assert!(
            worst_err[i] >= 0.47 * quantum[i],
            "joint {i}: {}",
            worst_err[i]
        );
        assert_eq!(steps[i].len(), 60, "joint {i}: one level per quantum swept");
        for s in &steps[i] {
            assert!(
                (s / quantum[i] - 1.0).abs() < 1e-9,
                "joint {i}: level step {s} vs quantum {}",
                quantum[i]
            );
        }
    }
}

/// The step response and the 300 Hz sine response of the first-order filter switched on by
/// `effect` (Sec. VII-B 1 and 2), fed through `feed(u)` and read by `read`: joint i sees
/// `(i + 1) u`. The filter is the continuous one, exact for an input linear across each step
/// (first-order hold). Checks the response to a unit step taken over one step, `y(t) = 1 -
/// (tau / h)(exp(h / tau) - 1) exp(-t / tau)` (which tends to `1 - exp(-t / tau)`, `1 - 1/e`
/// at `tau = 1 / (2 pi 300 Hz)`, as `h -> 0`), at any step length; a ramp lag of exactly
/// tau at the runner's step; and the gain `1/sqrt(2)` and phase `-pi/4` at 300 Hz within the
/// interpolation's error.
fn check_first_order_300hz(
    effect: &str,
    feed: impl Fn(V) -> (SimState<N>, V),
    read: impl Fn(&JointState<N>) -> V,
) {
    let tau = tau_300();
    let scale = V::from_fn(|i, _| i as f64 + 1.0);
    let tau_m = v(TAU_M);
    let (x0, t0) = feed(V::zeros());
    let (x1, t1) = feed(scale);
    // Step: the state starts at 0, the input is 0 at t = 0 and 1 from t = h on, linear in
    // between; the first-order-hold recursion is then exact at every step for any h: tau /
    // 100 (so y(tau) lands on a step) and 0.1 ms.
    for (h, steps) in [(tau / 100.0, 300), (1e-4, 30)] {
        let mut c = chain(only(effect), 1e-3);
        for _ in 0..3 {
            c.advance(h, &x0, &t0);
        }
        let mut worst = 0.0f64;
        let mut at_tau = None;
        for k in 1..=steps {
            c.advance(h, &x1, &t1);
            let y = read(&c.measure(k as f64 * h, &x1, &t1, &tau_m)).component_div(&scale);
            let expected = 1.0 - (tau / h) * (h / tau).exp_m1() * (-(k as f64) * h / tau).exp();
            worst = worst.max((y.add_scalar(-expected)).amax());
            if (k as f64 * h - tau).abs() < 1e-3 * h {
                at_tau = Some(y);
            }
        }
        println!(
            "{effect}: step response at h = {h:.3e} s, max |y - (1 - exp(-t/tau))| = {worst:.1e}"
        );
        if let Some(y) = at_tau {
            println!(
                "{effect}: y(tau) = {:.15} (1 - 1/e = {:.15}, h / (2 e tau) below it)",
                y[0],
                1.0 - 1.0 / E
            );
        }
        // Exact recursion: only rounding, about one ulp per step over <= 300 steps.
        assert!(
            worst < 1e-13,
            "{effect}: step response off by {worst} at h = {h}"
        );
    }

    // Ramp at the runner's LWR step (1 kHz / 3 sub-steps): the continuous filter lags a
    // ramp by tau, and so does the first-order hold, exact for a ramp. (Taking the input as
    // held at the step's end lags it by h / (exp(h / tau) - 1), 0.38 ms for tau = 0.53 ms
    // at h = 0.33 ms: 28 % short.)
    let h = 1e-3 / 3.0;
    let lag_expected = tau;
    let mut c = chain(only(effect), 1e-3);
    let mut lag = 0.0;
    for k in 0..200 {
        let t = k as f64 * h;
        let (x, tj) = feed(scale * t);
        c.advance(h, &x, &tj);
        // After 40 tau (e^-40) the start is gone.
        if t > 40.0 * tau {
            let y = read(&c.measure(t, &x, &tj, &tau_m)).component_div(&scale);
            lag = y.map(|yi| t - yi).amax();
            let spread = y.map(|yi| (t - yi - lag_expected).abs()).amax();
            // Rounding of t and y (<= 7e-2 s) over the differences: 1e-17 s.
            assert!(spread < 1e-15, "{effect}: ramp lag off by {spread} s");
        }
    }
    println!("{effect}: ramp lag at h = {h:.3e} s: {lag:.6e} s (tau = {tau:.6e} s)");

    // 300 Hz sine: 3000 steps a period, 6 periods to settle (20 ms = 38 tau: the transient is
    // e^-38 = 3e-17), amplitude and phase fitted over the next 4.
    let per = 3000;
    let w = TAU * 300.0;
    let h = 1.0 / (300.0 * per as f64);
    let mut c = chain(only(effect), 1e-3);
    c.advance(h, &x0, &t0);
    let mut y: Vec<Vec<f64>> = (0..N).map(|_| Vec::with_capacity(4 * per)).collect();
    for k in 1..=10 * per {
        let u = (w * k as f64 * h).sin();
        let (x, tj) = feed(scale * u);
        c.advance(h, &x, &tj);
        if k > 6 * per {
            let out = read(&c.measure(k as f64 * h, &x, &tj, &tau_m));
            for (i, yi) in y.iter_mut().enumerate() {
                yi.push(out[i] / scale[i]);
            }
        }
    }
    let x = w * h;
    for (i, yi) in y.iter().enumerate() {
        let (gain, phase) = fit_sine(yi, |k| w * (k + 6 * per + 1) as f64 * h);
        if i == 0 {
            println!(
                "{effect}: at 300 Hz gain {gain:.12} (1/sqrt 2 = {FRAC_1_SQRT_2:.12}), phase \
                 {:.3e} rad from -pi/4, w h = {x:.2e}",
                phase + FRAC_PI_4
            );
        }
        // The filter is exact for the linearly interpolated input, whose 300 Hz component is
        // the sine's times sinc^2(w h / 2) = 1 - (w h)^2 / 12 + ..., with no phase: so the
        // gain is sinc^2(w h / 2) / sqrt 2 (0.7071065227, 3.7e-7 below 1/sqrt 2) and the phase
        // -pi/4. The interpolation's images, sampled back onto 300 Hz, are below 1e-10; the
        // bounds are 1e-9 and 1e-8 rad, where a corner off by 1 % would move the gain by 5e-3.
        let sinc = (0.5 * x).sin() / (0.5 * x);
        let expected = FRAC_1_SQRT_2 * sinc * sinc;
        assert!(
            (gain - expected).abs() <= 1e-9,
            "{effect} joint {i}: gain {gain} at 300 Hz, expected {expected}"
        );
        assert!(
            (phase + FRAC_PI_4).abs() <= 1e-8,
            "{effect} joint {i}: phase {phase} at 300 Hz"
        );
    }
}

/// Sec. VII-B 1, theta filter: a first-order low-pass at 300 Hz: the step response is
/// `1 - exp(-t / tau)`, `1 - 1/e` at `tau = 1 / (2 pi 300 Hz) = 0.53 ms`, and the gain at
/// 300 Hz is `1/sqrt(2)` with a phase of -45 degrees, within the discretisation's error.
#[test]
fn position_filter_is_first_order_at_300_hz() {
    check_first_order_300hz(
        "position_filter",
        |u| (state(V::zeros(), V::zeros(), u, V::zeros()), V::zeros()),
        |m| m.theta,
    );
}

// --- 2) tau_J: noise, hysteresis, 12 bits, filter ----------------------------------------

/// Sec. VII-B 2, noise: the tau_J noise is uniform on +-0.3 N m, zero mean, of standard
/// deviation 0.3 / sqrt(3), white and independent between joints (140 000 draws), and it
/// leaves theta, q and qd untouched.
#[test]
fn torque_noise_is_uniform_within_0_3_nm() {
    let a = 0.3;
    let samples = 20_000;
    let mut c = chain(only("torque_noise"), 1e-3);
    let recs = drive(&mut c, 1e-3, 1, samples, moving);
    let noise: Vec<V> = recs.iter().map(|r| r.m.tau_j - r.tau_j).collect();
    for r in &recs {
        assert_eq!((r.m.q, r.m.qd, r.m.theta), (r.x.q, r.x.qd, r.x.theta));
    }
    let all: Vec<f64> = noise.iter().flat_map(|n| n.iter().copied()).collect();
    let count = all.len() as f64;
    let peak = all.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mean = all.iter().sum::<f64>() / count;
    let std = (all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / count).sqrt();
    let mut bins = [0usize; 10];
    for x in &all {
        bins[(((x + a) / (2.0 * a) * 10.0) as usize).min(9)] += 1;
    }
    let lag1 = (0..N)
        .map(|i| {
            let num: f64 = noise.windows(2).map(|w| w[0][i] * w[1][i]).sum();
            let den: f64 = noise.iter().map(|n| n[i] * n[i]).sum();
            num / den
        })
        .fold(0.0f64, |m, r| m.max(r.abs()));
    let cross = {
        let num: f64 = noise.iter().map(|n| n[0] * n[1]).sum();
        let den: f64 = noise.iter().map(|n| n[0] * n[0]).sum();
        num / den
    };
    println!(
        "noise: {} draws, peak {peak:.6}, mean {mean:.2e}, std {std:.5} (0.3/sqrt 3 = {:.5}), \
         bins {bins:?}, max lag-1 corr {lag1:.1e}, joint 1-2 corr {cross:.1e}",
        all.len(),
        a / 3f64.sqrt()
    );
    // Within +-0.3 (plus the rounding of tau_J + n - tau_J on |tau_J| <= 6 N m, 1e-15)...
    assert!(peak <= a + 1e-14, "peak {peak}");
    // ... and filling it: P(all 140 000 draws below 0.3 (1 - 1e-4)) = e^-14.
    assert!(peak >= a * (1.0 - 1e-4), "peak {peak}");
    // Five standard errors: mean 5 sigma / sqrt(n) = 2.3e-3; the sample std's relative
    // standard error is sqrt(4/45) * 3 / (2 sqrt n) = 1.2e-3, five of them 6e-3; a bin of
    // 14 000 expected has sqrt(14 000 * 0.9) = 112, five of them 561; correlations 1/sqrt(20 000)
    // = 7e-3, five of them 0.035.
    assert!(
        mean.abs() < 5.0 * a / 3f64.sqrt() / count.sqrt(),
        "mean {mean}"
    );
    assert!((std / (a / 3f64.sqrt()) - 1.0).abs() < 6e-3, "std {std}");
    for b in bins {
        assert!((b as f64 - count / 10.0).abs() < 561.0, "bins {bins:?}");
    }
    assert!(lag1 < 0.035 && cross.abs() < 0.035, "{lag1} {cross}");
}

/// Sec. VII-B 2, hysteresis: a play of width 0.2 N m: on a rising tau_J the reading is 0.1 N m
/// (half the width) below it, on a falling tau_J 0.1 N m above, so at a reversal the reading
/// holds until tau_J has come back by the full 0.2 N m; the two branches are 0.2 N m apart.
#[test]
fn torque_hysteresis_is_a_play_of_width_0_2_nm() {
    let half = 0.5 * 0.2;
    let base = v([5.0, -3.0, 1.0, 0.5, -0.25, 2.0, 0.0]);
    // Up by 1 N m (1000 samples of 1e-3), down by 2, up by 1: r(k) in N m.
    let r = |k: usize| -> f64 {
        let k = k as f64;
        if k <= 1000.0 {
            k * 1e-3
        } else if k <= 3000.0 {
            1.0 - (k - 1000.0) * 1e-3
        } else {
            -1.0 + (k - 3000.0) * 1e-3
        }
    };
    let signal = |t: f64| {
        let k = (t / 1e-3).round() as usize;
        let x = SimState::at_rest(v(BENT));
        (x, base.add_scalar(r(k)))
    };
    let mut c = chain(only("torque_hysteresis"), 1e-3);
    let recs = drive(&mut c, 1e-3, 1, 4001, signal);
    let (mut rising, mut falling) = (0.0f64, 0.0f64);
    for (k, rec) in recs.iter().enumerate() {
        let (out, input) = (rec.m.tau_j, rec.tau_j);
        // Away from the 0.2 N m after each reversal (and the 0.1 after the start).
        if (102..=1000).contains(&k) || (3202..=4000).contains(&k) {
            rising = rising.max((out - input.add_scalar(-half)).amax());
        }
        if (1202..=3000).contains(&k) {
            falling = falling.max((out - input.add_scalar(half)).amax());
        }
    }
    // The reading held after the top reversal: how far tau_J travelled back meanwhile.
    let top = recs[1000].m.tau_j;
    let held = recs[1001..].iter().take_while(|r| r.m.tau_j == top).count();
    // The branches at the same tau_J = base: on the way down (k = 2000) and up (k = 4000).
    let width = (recs[2000].m.tau_j - recs[4000].m.tau_j)
        .add_scalar(-0.2)
        .amax();
    println!(
        "hysteresis: |out - (in - 0.1)| rising {rising:.1e}, |out - (in + 0.1)| falling \
         {falling:.1e}; held for {:.3} N m after the reversal; branch gap - 0.2 = {width:.1e}",
        held as f64 * 1e-3
    );
    // The play is a clamp: tau -+ 0.1 exactly, up to the rounding of base + r(k) (~1e-15).
    assert!(rising < 1e-12 && falling < 1e-12, "{rising} {falling}");
    assert!(width < 1e-12, "branch gap {width}");
    // Whole samples of 1e-3 N m: the reading held for `held` samples and moved on the next,
    // so the input's travel back before it moved, the dead band, is within one sample of it.
    let travel = held as f64 * 1e-3;
    assert!(
        travel <= 0.2 + 1e-12 && 0.2 <= travel + 1e-3 + 1e-12,
        "held for {held} samples"
    );
    for rec in &recs {
        assert_eq!(rec.m.theta, rec.x.theta);
        assert_eq!(rec.m.q, rec.x.q);
    }
}

/// Sec. VII-B 2, 12 bits: tau_J is quantised with 2^12 steps over the sensor's +-range
/// (+-200, 100, 50 N m from the profile): the step is 2 R / 4096 (0.098, 0.049, 0.024 N m),
/// every reading is a whole number of steps, the error is at most half a step over the
/// 12-bit codes' span [-R, R - step] (and reaches it), and below -R the reading is -R.
#[test]
fn torque_quantization_has_12_bit_steps_over_the_sensor_range() {
    let l = lwr();
    let step = V::from_fn(|i, _| 2.0 * l.range[i] / 4096.0);
    let samples = 40_000;
    // Samples 0..10 sit 3 N m below -R, then a sweep of [-R, R - step].
    let signal = |t: f64| {
        let k = (t / 1e-3).round() as usize;
        let tau = V::from_fn(|i, _| {
            if k < 10 {
                -l.range[i] - 3.0
            } else {
                let s = (k - 10) as f64 / (samples - 11) as f64;
                -l.range[i] + s * (2.0 * l.range[i] - step[i])
            }
        });
        (SimState::at_rest(v(BENT)), tau)
    };
    let mut c = chain(only("torque_quantization"), 1e-3);
    let recs = drive(&mut c, 1e-3, 1, samples, signal);
    let mut worst = V::zeros();
    for (k, r) in recs.iter().enumerate() {
        for i in 0..N {
            let codes = r.m.tau_j[i] / step[i];
            // 2 R / 4096 = 25/256, 25/512, 25/1024: whole multiples are exact in binary.
            assert_eq!(codes, codes.round(), "joint {i}: {} N m", r.m.tau_j[i]);
            if k < 10 {
                assert_eq!(r.m.tau_j[i], -l.range[i], "joint {i} below the range");
            } else {
                worst[i] = worst[i].max((r.m.tau_j[i] - r.tau_j[i]).abs());
            }
        }
    }
    println!("12-bit steps {:?} N m", step.as_slice());
    println!(
        "max error / step {:?}",
        worst.component_div(&step).as_slice()
    );
    let sweep = V::from_fn(|i, _| 2.0 * l.range[i] / (samples - 11) as f64);
    for i in 0..N {
        // Half a step plus the rounding of tau_J (|tau| <= 200 N m: 3e-14).
        assert!(worst[i] <= 0.5 * step[i] + 1e-13, "joint {i}: {}", worst[i]);
        // The sweep advances 0.1 step per sample, so it comes within that of a threshold.
        assert!(
            worst[i] >= 0.5 * step[i] - sweep[i],
            "joint {i}: {}",
            worst[i]
        );
    }
}

/// Sec. VII-B 2, 12 bits: a 12-bit converter has 2^12 = 4096 codes, so over +-R with the
/// step 2 R / 4096 it reads at most 4096 distinct levels, -R to R - step, and saturates at
/// R - step above the range.
#[test]
fn torque_quantization_has_at_most_4096_levels() {
    let l = lwr();
    let step = V::from_fn(|i, _| 2.0 * l.range[i] / 4096.0);
    let samples = 40_000;
    let signal = |t: f64| {
        let s = (t / 1e-3).round() / (samples - 1) as f64;
        let tau = V::from_fn(|i, _| (2.0 * s - 1.0) * (l.range[i] + 3.0));
        (SimState::at_rest(v(BENT)), tau)
    };
    let mut c = chain(only("torque_quantization"), 1e-3);
    let recs = drive(&mut c, 1e-3, 1, samples, signal);
    for i in 0..N {
        let mut levels: Vec<f64> = recs.iter().map(|r| r.m.tau_j[i]).collect();
        levels.dedup();
        let top = levels.iter().fold(f64::MIN, |m, x| m.max(*x));
        println!("joint {i}: {} levels, top {top} N m", levels.len());
        assert!(levels.len() <= 4096, "joint {i}: {} levels", levels.len());
        assert_eq!(top, l.range[i] - step[i], "joint {i}: saturation level");
    }
}

/// Sec. VII-B 2, tau_J filter: a first-order low-pass at 300 Hz: the step response is
/// `1 - exp(-t / tau)`, `1 - 1/e` at `tau = 1 / (2 pi 300 Hz)`, and the gain at 300 Hz is
/// `1/sqrt(2)` with a phase of -45 degrees, within the discretisation's error.
#[test]
fn torque_filter_is_first_order_at_300_hz() {
    check_first_order_300hz(
        "torque_filter",
        |u| (SimState::at_rest(v(BENT)), u),
        |m| m.tau_j,
    );
}

// --- 3) Harmonic-drive ripple ------------------------------------------------------------

/// Sec. VII-B 3: the harmonic-drive ripple on the measured tau_J is a sinusoid of 0.2 N m in
/// the motor shaft angle `N theta` with period pi, i.e. at twice the motor's rotation
/// frequency (the wave generator's two lobes): with each motor turning at 1 rev/s (link
/// side 2 pi / N rad/s) the ripple has all its content at 2 Hz, none at 1, 3 or 4 Hz, it
/// repeats after half a motor turn and flips sign after a quarter; theta is untouched.
#[test]
fn harmonic_drive_ripple_is_0_2_nm_at_twice_the_motor_frequency() {
    let l = lwr();
    let speed = V::from_fn(|i, _| TAU / l.gear[i]);
    let signal = |t: f64| {
        let theta = V::from_fn(|i, _| 0.2 + 0.3 * i as f64 + speed[i] * t);
        let tau = V::from_fn(|i, _| 3.0 * (2.0 * t + i as f64).sin());
        (state(theta, speed, theta, speed), tau)
    };
    // 1 kHz for one motor revolution: 1000 samples, two ripple periods.
    let mut c = chain(only("harmonic_drive_ripple"), 1e-3);
    let recs = drive(&mut c, 1e-3, 1, 1000, signal);
    for r in &recs {
        assert_eq!(r.m.theta, r.x.theta);
    }
    for i in 0..N {
        let ripple: Vec<f64> = recs.iter().map(|r| r.m.tau_j[i] - r.tau_j[i]).collect();
        let harmonic = |m: f64| fit_sine(&ripple, |k| m * TAU * k as f64 / 1000.0).0;
        let (a1, a2, a3, a4) = (harmonic(1.0), harmonic(2.0), harmonic(3.0), harmonic(4.0));
        let mean = ripple.iter().sum::<f64>() / ripple.len() as f64;
        let (mut period, mut flip) = (0.0f64, 0.0f64);
        for k in 0..500 {
            period = period.max((ripple[k + 500] - ripple[k]).abs());
            if k < 250 {
                flip = flip.max((ripple[k + 250] + ripple[k]).abs());
            }
        }
        let peak = ripple.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        println!(
            "joint {i} (N = {}): ripple harmonics per motor rev 1: {a1:.1e}, 2: {a2:.15}, 3: \
             {a3:.1e}, 4: {a4:.1e}; mean {mean:.1e}; peak {peak:.6}; |r(+pi) - r| {period:.1e}, \
             |r(+pi/2) + r| {flip:.1e}",
            l.gear[i]
        );
        // The argument 2 N theta reaches ~2e3 rad, whose rounding (2e3 eps = 5e-13 rad) moves
        // the 0.2 N m sine by 1e-13; tau_J + r - tau_J adds 1e-15.
        assert!((a2 - 0.2).abs() < 1e-12, "joint {i}: amplitude {a2}");
        assert!(a1.max(a3).max(a4).max(mean.abs()) < 1e-12, "joint {i}");
        assert!(period < 1e-12 && flip < 1e-12, "joint {i}: {period} {flip}");
        // Sampled 500 times a ripple period, the peak is within 1 - cos(pi / 500) = 2e-5.
        assert!((0.2 * (1.0 - 2e-5)..=0.2 + 1e-12).contains(&peak), "{peak}");
    }
}

// --- 4) Link position estimate -----------------------------------------------------------

/// Sec. VII-B 4: the link position is estimated by (25), `q^ = theta - K_J^-1 tau_J`, from
/// the measured signals: alone, it equals theta - tau_J / K_J of the true signals bit for bit
/// and, on a state with `tau_J = K_J (theta - q)`, the true q to rounding; with every effect
/// on it is still exactly the measured theta minus the measured tau_J over K_J; with the
/// tau_J noise it is off by at most 0.3 N m / K_J (3e-5 to 1.5e-4 rad).
#[test]
fn link_position_estimate_is_theta_minus_tau_over_k() {
    let k = lwr().stiffness;
    let estimate = |m: &JointState<N>| V::from_fn(|i, _| m.theta[i] - m.tau_j[i] / k[i]);
    let mut c = chain(only("link_position_estimate"), 1e-3);
    for r in drive(&mut c, 1e-3, 3, 300, moving) {
        let expected = V::from_fn(|i, _| r.x.theta[i] - r.tau_j[i] / k[i]);
        assert_eq!(r.m.q, expected, "at {} s", r.t);
        assert_ne!(r.m.q, r.x.q, "moving() deflects by more than K_J^-1 tau_J");
    }
    // A consistent spring: tau_J = K_J (theta - q) exactly as the simulator computes it.
    let spring = |t: f64| {
        let (x, _) = moving(t);
        let tau = V::from_fn(|i, _| k[i] * (x.theta[i] - x.q[i]));
        (x, tau)
    };
    let mut c = chain(only("link_position_estimate"), 1e-3);
    let worst = drive(&mut c, 1e-3, 1, 300, spring)
        .iter()
        .map(|r| (r.m.q - r.x.q).amax())
        .fold(0.0, f64::max);
    println!("q^ - q on a consistent spring: {worst:.1e} rad");
    // theta - (K (theta - q)) / K: three roundings on |theta|, |q| <= 1.2 rad, 3 * 1.3e-16.
    assert!(worst <= 4.0 * f64::EPSILON * 1.2, "{worst}");

    let mut c = chain(Effects::all(), 1e-3);
    for r in drive(&mut c, 1e-3, 3, 300, moving) {
        assert_eq!(r.m.q, estimate(&r.m), "every effect, at {} s", r.t);
    }

    let mut e = only("link_position_estimate");
    e.torque_noise = true;
    let mut c = chain(e, 1e-3);
    let mut worst = V::zeros();
    for r in drive(&mut c, 1e-3, 1, 2000, spring) {
        assert_eq!(r.m.q, estimate(&r.m));
        worst = worst.zip_map(&(r.m.q - r.x.q).abs(), f64::max);
    }
    let bound = k.map(|ki| 0.3 / ki);
    println!(
        "with the noise, max |q^ - q| K_J / 0.3 N m = {:?}",
        worst.component_div(&bound).as_slice()
    );
    for i in 0..N {
        // The noise over K_J, plus the rounding above (5e-16 rad).
        assert!(worst[i] <= bound[i] + 1e-15, "joint {i}: {}", worst[i]);
        // P(2000 draws all below 0.99 of the bound) = 0.99^2000 = 2e-9.
        assert!(worst[i] >= 0.99 * bound[i], "joint {i}: {}", worst[i]);
    }
}

// --- 5) Link velocity by differentiation -------------------------------------------------

/// The LWR's link velocity estimate for the link path `q(t)` (its qd given as `qd(t)`, used
/// only at the first sample), sampled every `h`.
fn velocity_estimate(h: f64, samples: usize, q: impl Fn(f64) -> (V, V)) -> Vec<(f64, V)> {
    let mut c = chain(only("velocity_differentiation"), h);
    drive(&mut c, h, 1, samples, |t| {
        let (q, qd) = q(t);
        (state(q, qd, q, qd), V::zeros())
    })
    .iter()
    .map(|r| (r.t, r.m.qd))
    .collect()
}

/// Sec. VII-B 5, velocity step: the link velocity is the difference quotient of q filtered
/// at 300 Hz, so a link that starts moving at `v` at a sample `t0` is estimated at
/// `v (1 - exp(-(t - t0) / tau))` at every sample, exactly: the difference quotient is the
/// exact mean velocity over the sample and the filter's recursion is exact for a velocity
/// held over it. At 1 kHz that is 0.848 v one sample after the start; sampled at tau / 10 it
/// passes `1 - 1/e` at `tau = 1 / (2 pi 300 Hz)`.
#[test]
fn velocity_estimate_of_a_velocity_step_is_the_300_hz_step_response() {
    let tau = tau_300();
    let vel = v([0.5, -1.0, 0.25, 2.0, -0.75, 1.5, -0.1]);
    let q0 = v(BENT).add_scalar(0.1);
    for (h, samples) in [(1e-3, 40), (tau / 10.0, 60)] {
        let t0 = 5.0 * h;
        let est = velocity_estimate(h, samples, |t| {
            if t <= t0 * (1.0 + 1e-12) {
                (q0, V::zeros())
            } else {
                (q0 + vel * (t - t0), vel)
            }
        });
        let mut worst = 0.0f64;
        for (k, (t, qd)) in est.iter().enumerate() {
            let expected = if k <= 5 {
                0.0
            } else {
                1.0 - (-(t - t0) / tau).exp()
            };
            worst = worst.max((qd - vel * expected).amax());
            if k == 6 || (t - t0 - tau).abs() < 1e-3 * h {
                println!(
                    "h = {h:.3e} s: qd^ / v at t - t0 = {:.4e} s: {:.12} (1 - exp(-(t - t0)/tau) = \
                     {expected:.12})",
                    t - t0,
                    qd[0] / vel[0]
                );
            }
        }
        println!("h = {h:.3e} s: max |qd^ - v (1 - exp(-(t - t0)/tau))| = {worst:.1e} rad/s");
        // The differences of q (|q| <= 1.3 rad, rounding 2.9e-16 each) over h: 2.9e-16 / h
        // rad/s per sample, 5.5e-12 at h = tau / 10; the filter's DC gain is 1.
        assert!(worst <= 2.0 * 2.9e-16 / h, "max error {worst} at h = {h}");
    }
}

/// Sec. VII-B 5, frequency and lag: the velocity estimate of `q = sin(2 pi 300 t)` sampled
/// finely has the gain `1/sqrt(2)` of the 300 Hz corner (the difference quotient's and the
/// filter's discretisation errors are each (w h)^2 / 24); on a constant acceleration it lags
/// the true velocity by `L = h/2 + h / (exp(h / tau) - 1)`: the difference quotient's half
/// sample plus the filter, `L = tau (1 + (h / tau)^2 / 12 - ...)`, tau = 0.53 ms as h -> 0 and
/// 0.68 ms at the LWR's 1 kHz, where the 300 Hz corner is 0.6 of Nyquist.
#[test]
fn velocity_estimate_has_the_300_hz_gain_and_lag() {
    let tau = tau_300();
    let w = TAU * 300.0;
    let per = 3000;
    let h = 1.0 / (300.0 * per as f64);
    let amp = V::from_fn(|i, _| 0.01 * (i as f64 + 1.0));
    let est = velocity_estimate(h, 10 * per + 1, |t| {
        let (s, c) = (w * t).sin_cos();
        (v(BENT) + amp * s, amp * (w * c))
    });
    let x = w * h;
    for i in 0..N {
        let y: Vec<f64> = est[6 * per + 1..]
            .iter()
            .map(|(_, qd)| qd[i] / (amp[i] * w))
            .collect();
        let (gain, phase) = fit_sine(&y, |k| w * (k + 6 * per + 1) as f64 * h + PI / 2.0);
        if i == 0 {
            println!(
                "velocity at 300 Hz, h = {h:.2e} s: gain {gain:.12}, phase {:.5} deg",
                phase.to_degrees()
            );
        }
        // Each discretisation error is (w h)^2 / 24 = 1.8e-7 relative (they cancel at leading
        // order: measured 1e-13); rounding of the differences (2e-16 / (A w h)) averages out.
        assert!(
            (gain - FRAC_1_SQRT_2).abs() <= FRAC_1_SQRT_2 * x * x / 24.0,
            "joint {i}: gain {gain}"
        );
        // Half a step of the difference quotient lags, the filter's input alignment leads.
        assert!((phase + FRAC_PI_4).abs() <= x, "joint {i}: phase {phase}");
    }

    let acc = v([2.0, -1.0, 0.5, 3.0, -2.0, 1.0, 4.0]);
    for (h, samples) in [(1e-3, 100), (tau / 20.0, 1000)] {
        let est = velocity_estimate(h, samples, |t| (v(BENT) + acc * (0.5 * t * t), acc * t));
        let lag_expected = 0.5 * h + h / ((h / tau).exp() - 1.0);
        let mut worst = 0.0f64;
        // After 40 tau (0.15^40 = 1e-33 at 1 kHz, e^-40 = 4e-18 at tau / 20) the filter's
        // start is gone.
        let settled = (40.0 * tau / h).ceil() as usize;
        for (t, qd) in &est[settled..] {
            for i in 0..N {
                let lag = t - qd[i] / acc[i];
                worst = worst.max((lag - lag_expected).abs());
            }
        }
        println!(
            "constant acceleration, h = {h:.3e} s: lag {:.6e} s (expected {lag_expected:.6e}, \
             tau = {tau:.6e}), max deviation {worst:.1e} s",
            est[samples - 1].0 - est[samples - 1].1[0] / acc[0]
        );
        // Differences of q (|q| <= 1.3 rad: 2.9e-16 rad) over h and |acc| >= 0.5 rad/s^2:
        // 2.9e-16 / (0.5 h) s, 2.2e-11 s at h = tau / 20.
        assert!(
            worst <= 2.0 * 2.9e-16 / (0.5 * h),
            "lag off by {worst} s at h = {h}"
        );
        // The lag's departure from tau is the sampling's, tau (h/tau)^2 / 12 at most.
        let x = h / tau;
        assert!(
            lag_expected >= tau && lag_expected - tau <= tau * x * x / 12.0,
            "{lag_expected} vs {tau}"
        );
    }
}

// --- 6) Link friction (runner) -----------------------------------------------------------

/// Sec. VII-B 6: `link_friction` puts a pure Coulomb friction of 0.5 N m on every link
/// (not the motors) of the simulated robot, none otherwise: from the same sliding state
/// (|qd| = 1 rad/s, alternating signs), the link accelerations with and without it differ by
/// exactly `-M(q)^-1 0.5 sgn(qd)`, the motor side not at all; and the measured signals stay
/// the true ones (it is physics, not a sensor effect).
#[test]
fn link_friction_is_coulomb_0_5_nm_against_the_link_velocity() {
    let body = |effects: &str| {
        format!(
            "duration = 0.05\nfrictionless = true\nq0 = [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]\n\
             [controller]\nkind = \"pd_gravity\"\nomega = 20.0\nzeta = 0.9\n\
             [effects]\n{effects}\n"
        )
    };
    let mut with = runner(&body("link_friction = true"));
    let without = runner(&body(""));
    for i in 0..N {
        assert_eq!(
            with.sim.params.link_friction[i],
            FrictionModel::coulomb(0.5)
        );
        assert!(without.sim.params.link_friction[i].is_zero());
        assert!(with.sim.params.motor_friction[i].is_zero(), "frictionless");
    }
    let sign = v([1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0]);
    let start = |sim: &mut collisense_sim::Simulator<N>| {
        sim.settle_at(v(BENT));
        sim.state.qd = sign;
        sim.state.theta_dot = sign;
    };
    let (mut a, mut b) = (with.sim.clone(), without.sim.clone());
    start(&mut a);
    start(&mut b);
    // A step short enough that no link stops: the impulse h M^-1 0.5 is < 0.1 rad/s.
    let h = 1e-6;
    let tau_m = v(TAU_M);
    let qdd_a = a.step(h, &tau_m, &mut no_load::<N>);
    let qdd_b = b.step(h, &tau_m, &mut no_load::<N>);
    assert_eq!(
        a.state.theta_dot, b.state.theta_dot,
        "the motors feel no link friction"
    );
    assert!(
        (0..N).all(|i| a.state.qd[i] * sign[i] > 0.9),
        "every link still slides: {:?}",
        a.state.qd.as_slice()
    );
    let m = *dynamics::crba(&a.model, &mut Workspace::<N>::new(), &v(BENT));
    let tau_f = m * (qdd_b - qdd_a);
    let err = (tau_f - sign * 0.5).amax();
    // The impulse h 0.5 sgn(qd) is recovered from momenta M qd through a Cholesky solve,
    // whose backward error is about n eps |M| |qd| per row; over h that is the bound.
    let scale = (m.abs() * sign.abs()).amax();
    let bound = 2.0 * N as f64 * f64::EPSILON * scale / h;
    println!(
        "link friction torque M (qdd_without - qdd_with) = {:?}, max |. - 0.5 sgn qd| = \
         {err:.1e} (bound {bound:.1e})",
        tau_f.as_slice()
    );
    assert!(err < bound, "{err}");

    for s in with.collect() {
        assert_eq!(s.measured.q, s.truth.state.q);
        assert_eq!(s.measured.tau_j, s.truth.tau_j);
    }
    assert_eq!(
        with.sim.params.link_friction,
        [FrictionModel::coulomb(0.5); N]
    );
}

// --- 7) Model end-effector mass (runner) -------------------------------------------------

/// Sec. VII-B 7: with `payload_model_error` the monitors' model carries 50 % of the true
/// end-effector (the last body's mass, first moment and rotational inertia, so the same
/// centre of mass), every other body and the true robot unchanged; its gravity torque is the
/// true one minus half the last body's weight torque `J_c^T m g0`.
#[test]
fn payload_model_error_halves_the_end_effector_in_the_monitor_model() {
    let r = lwr_run(1000.0, 0.002, "payload_model_error = true");
    let ideal = lwr_run(1000.0, 0.002, "");
    let last = N - 1;
    let truth = *ideal.robot.model.inertia(last);
    let half = *r.monitor_robot.model.inertia(last);
    println!(
        "end effector: true {:.4} kg, monitor model {:.4} kg",
        truth.mass, half.mass
    );
    assert!(truth.mass > 0.0);
    assert_eq!(
        half,
        Inertia {
            mass: 0.5 * truth.mass,
            h: truth.h * 0.5,
            ibar: truth.ibar * 0.5
        }
    );
    for i in 0..last {
        assert_eq!(
            r.monitor_robot.model.inertia(i),
            ideal.robot.model.inertia(i)
        );
    }
    for i in 0..N {
        assert_eq!(
            r.robot.model.inertia(i),
            ideal.robot.model.inertia(i),
            "true robot"
        );
        assert_eq!(
            ideal.monitor_robot.model.inertia(i),
            ideal.robot.model.inertia(i)
        );
    }
    let q = v(BENT);
    let mut ws = Workspace::<N>::new();
    let g_true = *dynamics::gravity(&r.robot.model, &mut ws, &q);
    let g_model = *dynamics::gravity(&r.monitor_robot.model, &mut ws, &q);
    let com = truth.h / truth.mass;
    let j = *dynamics::jacobian(&r.robot.model, &mut ws, &q, last, &com)
        .expect("the last body is on the model");
    let weight = *r.robot.model.gravity() * truth.mass;
    let jt_w = V::from_fn(|c, _| (0..3).map(|k| j[(k, c)] * weight[k]).sum());
    let err = (g_model - g_true - jt_w * 0.5).amax();
    println!(
        "g_model - g_true - J_c^T m g0 / 2: {err:.1e} N m (|g| <= {:.1})",
        g_true.amax()
    );
    // Three gravity sums of |g| <= 60 N m, a few roundings each: 1e-13 N m.
    assert!(err < 1e-12, "{err}");
}

// --- 8) Delays ---------------------------------------------------------------------------

/// Sec. VII-B 8: the theta and tau_J delays shift the signal by exactly 1 ms, whatever the
/// sample rate divides it into (1, 3 or 4 samples at 1, 3 and 4 kHz): the reading at t is
/// the true value at t - 1 ms, bit for bit (the first value before that), and each delay
/// leaves the other signal alone.
#[test]
fn delays_shift_theta_and_tau_j_by_exactly_1_ms() {
    for (dt, d) in [(1e-3, 1usize), (1.0 / 3000.0, 3), (2.5e-4, 4)] {
        assert!((d as f64 * dt - 1e-3).abs() < 1e-15);
        for name in ["position_delay", "torque_delay"] {
            let mut c = chain(only(name), dt);
            let recs = drive(&mut c, dt, 2, 200, moving);
            for (k, r) in recs.iter().enumerate() {
                let before = &recs[k.saturating_sub(d)];
                if name == "position_delay" {
                    assert_eq!(r.m.theta, before.x.theta, "{name} at {} s, dt {dt}", r.t);
                    assert_eq!(r.m.tau_j, r.tau_j, "{name} moved tau_J");
                } else {
                    assert_eq!(r.m.tau_j, before.tau_j, "{name} at {} s, dt {dt}", r.t);
                    assert_eq!(r.m.theta, r.x.theta, "{name} moved theta");
                }
            }
            // And not by one sample more or less: the neighbours differ (moving() moves).
            let k = 100;
            let (got, off) = if name == "position_delay" {
                (
                    recs[k].m.theta,
                    [recs[k - d - 1].x.theta, recs[k - d + 1].x.theta],
                )
            } else {
                (
                    recs[k].m.tau_j,
                    [recs[k - d - 1].tau_j, recs[k - d + 1].tau_j],
                )
            };
            assert!(off.iter().all(|o| *o != got), "{name} at dt {dt}");
        }
        println!("dt = {dt:.4e} s: both delays are {d} samples = 1 ms");
    }
}

/// A profile delay of zero with the delay effects on shifts nothing (it used to read one
/// sample late) and leaves theta_dot the true one, and a delay rounds to the nearest whole
/// sample.
#[test]
fn delays_round_to_whole_samples_including_none() {
    let l = lwr();
    for (delay, d) in [(0.0, 0usize), (0.4e-3, 0), (0.6e-3, 1), (2.2e-3, 2)] {
        let mut spec = l.spec;
        spec.position_delay = delay;
        spec.joint_torque_delay = delay;
        let mut effects = only("position_delay");
        effects.torque_delay = true;
        let mut c = SensorChain::new(N, effects, spec, l.stiffness, l.gear, l.range, 1e-3, 7);
        let recs = drive(&mut c, 1e-3, 2, 50, moving);
        for (k, r) in recs.iter().enumerate() {
            let before = &recs[k.saturating_sub(d)];
            assert_eq!(
                r.m.theta, before.x.theta,
                "theta, delay {delay} s at {} s",
                r.t
            );
            assert_eq!(
                r.m.tau_j, before.tau_j,
                "tau_J, delay {delay} s at {} s",
                r.t
            );
            if d == 0 {
                // No delay acts: theta_dot is the true one, not differentiated.
                assert_eq!(r.m.theta_dot, r.x.theta_dot, "theta_dot at {} s", r.t);
            }
        }
    }
}

// --- The profile through the runner ------------------------------------------------------

/// The runner builds its chain from the profile (Sec. VII-B 1, 2 and 8 in a closed loop):
/// per joint the encoder quantum `2 pi / (400 N)` with that joint's gear and the 12-bit step
/// `2 R / 4096` with that joint's sensor range, and delays of 1 ms at 1 and 4 kHz (one and
/// four samples of the true signals).
#[test]
fn the_runner_applies_the_profile_values_per_joint() {
    let l = lwr();
    let mut r = lwr_run(1000.0, 0.05, "encoder_quantization = true");
    println!(
        "runner: {} simulation steps a sample, h = {:.3e} s",
        r.substeps,
        r.sample_period / r.substeps as f64
    );
    let samples = r.collect();
    let mut worst = 0.0f64;
    for s in &samples {
        for i in 0..N {
            let increments = s.measured.theta[i] * l.gear[i] / (TAU / 400.0);
            assert!((increments - increments.round()).abs() < 1e-9, "joint {i}");
            let quantum = TAU / (400.0 * l.gear[i]);
            let err = (s.measured.theta[i] - s.truth.state.theta[i]).abs() / quantum;
            worst = worst.max(err);
        }
    }
    println!("runner encoder: max |theta^ - theta| = {worst:.4} quantum");
    assert!(worst <= 0.5 * (1.0 + 1e-9), "{worst}");

    let mut peak = 0.0f64;
    for s in lwr_run(1000.0, 0.05, "torque_quantization = true").collect() {
        peak = peak.max(s.truth.tau_j.component_div(&l.range).amax());
        for i in 0..N {
            let step = 2.0 * l.range[i] / 4096.0;
            let codes = s.measured.tau_j[i] / step;
            assert_eq!(codes, codes.round(), "joint {i}");
            // Inside the range, half a step.
            assert!(
                s.truth.tau_j[i].abs() < l.range[i],
                "joint {i} left the range"
            );
            let err = (s.measured.tau_j[i] - s.truth.tau_j[i]).abs();
            assert!(
                err <= 0.5 * step + 1e-13,
                "joint {i} at {} s: {err}",
                s.measured.t
            );
        }
    }
    println!("runner 12 bits: max |tau_J| / R = {peak:.3}");

    for (rate, d) in [(1000.0, 1usize), (4000.0, 4)] {
        let samples = lwr_run(rate, 0.03, "delays = true").collect();
        for (k, s) in samples.iter().enumerate().skip(d) {
            let before = &samples[k - d].truth;
            assert_eq!(
                s.measured.theta, before.state.theta,
                "{rate} Hz, sample {k}"
            );
            assert_eq!(s.measured.tau_j, before.tau_j, "{rate} Hz, sample {k}");
        }
        println!("runner at {rate} Hz: theta and tau_J are the truth of {d} samples before");
    }
}

/// Beyond the survey's list, `motor_torque_noise`: uniform noise on the measured motor
/// torque within +- the profile's amplitude (0.4 N m here; the LWR profile gives none), on
/// its own generator, so switching it on leaves every other measured signal, the tau_J noise
/// included, as it was.
#[test]
fn motor_torque_noise_is_uniform_and_leaves_the_other_signals_alone() {
    let l = lwr();
    assert_eq!(l.spec.motor_torque_noise, 0.0, "the LWR profile has none");
    let a = 0.4;
    let spec = Sensors {
        motor_torque_noise: a,
        ..l.spec
    };
    let chain_with = |spec: Sensors, effects: Effects| {
        SensorChain::<N>::new(N, effects, spec, l.stiffness, l.gear, l.range, 1e-3, 7)
    };
    let samples = 5000;
    let alone = drive(
        &mut chain_with(spec, only("motor_torque_noise")),
        1e-3,
        1,
        samples,
        moving,
    );
    let noise: Vec<f64> = alone
        .iter()
        .flat_map(|r| (0..N).map(move |i| r.m.tau_m[i] - TAU_M[i]))
        .collect();
    for r in &alone {
        assert_eq!(
            (r.m.q, r.m.qd, r.m.theta, r.m.theta_dot, r.m.tau_j),
            (r.x.q, r.x.qd, r.x.theta, r.x.theta_dot, r.tau_j)
        );
    }
    let peak = noise.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mean = noise.iter().sum::<f64>() / noise.len() as f64;
    println!("motor torque noise: peak {peak:.5}, mean {mean:.1e}");
    // Within +-0.4 (plus the rounding of tau_m + n - tau_m, 1e-15) and filling it:
    // P(35 000 draws all below 0.4 (1 - 1e-3)) = e^-35; the mean within five standard
    // errors, 5 (0.4 / sqrt 3) / sqrt(35 000) = 6.2e-3.
    assert!(peak <= a + 1e-14 && peak >= a * (1.0 - 1e-3), "peak {peak}");
    assert!(mean.abs() < 6.2e-3, "mean {mean}");
    // With every effect on, the motor noise changes tau_m and nothing else.
    let run = |spec: Sensors| drive(&mut chain_with(spec, Effects::all()), 1e-3, 3, 500, moving);
    let (quiet, noisy) = (run(l.spec), run(spec));
    for (a, b) in quiet.iter().zip(&noisy) {
        assert_eq!(
            (a.m.q, a.m.qd, a.m.theta, a.m.theta_dot, a.m.tau_j),
            (b.m.q, b.m.qd, b.m.theta, b.m.theta_dot, b.m.tau_j)
        );
        assert_eq!(
            a.m.tau_m,
            V::from_column_slice(&TAU_M),
            "no motor noise in the profile"
        );
        assert!(b.m.tau_m != a.m.tau_m);
    }
}

/// A rigid robot's only position sensor is its motor encoder: the measured link position is
/// the encoder's reading of `q` (through the gear), with its 400 increments, 300 Hz filter and
/// 1 ms delay, and `theta` reads the same. Before, a rigid chain read the encoder off the
/// simulator's copy `theta` (which its friction step lets drift from `q`) and passed the true
/// `q` to the monitors whatever the encoder effects.
#[test]
fn a_rigid_robots_link_position_is_its_encoders() {
    let l = lwr();
    let quantum = V::from_fn(|i, _| TAU / (400.0 * l.gear[i]));
    let rigid = |effects: Effects| {
        SensorChain::new(N, effects, l.spec, V::zeros(), l.gear, l.range, 1e-3, 7)
    };
    // theta deliberately 0.5 rad off q: a rigid chain must not read it.
    let at = |t: f64| {
        let q = V::from_fn(|i, _| 0.3 + 0.1 * i as f64 + 0.2 * t);
        let qd = V::from_element(0.2);
        (state(q, qd, q.add_scalar(0.5), qd * 2.0), V::zeros())
    };
    let mut c = rigid(only("encoder_quantization"));
    let recs = drive(&mut c, 1e-3, 1, 50, at);
    for r in &recs {
        assert_eq!(r.m.q, r.m.theta, "q is the encoder's reading");
        for i in 0..N {
            let increments = r.m.q[i] / quantum[i];
            assert!(
                (increments - increments.round()).abs() < 1e-6,
                "q on the encoder grid"
            );
            assert!(
                (r.m.q[i] - r.x.q[i]).abs() <= 0.5 * quantum[i] * (1.0 + 1e-9),
                "reads q"
            );
        }
        assert_eq!(r.m.qd, r.x.qd, "no velocity effect on");
    }
    // The delay reaches q too: one sample late at 1 kHz.
    let mut c = rigid(only("position_delay"));
    let recs = drive(&mut c, 1e-3, 1, 10, at);
    for k in 1..recs.len() {
        assert!(
            (recs[k].m.q - recs[k - 1].x.q).amax() < 1e-15,
            "q delayed by 1 ms at {k}"
        );
    }
    // With no effect, the truth (theta read as q, theta_dot as qd).
    let mut c = rigid(Effects::default());
    for r in drive(&mut c, 1e-3, 1, 5, at) {
        assert_eq!(
            (r.m.q, r.m.theta, r.m.qd, r.m.theta_dot),
            (r.x.q, r.x.q, r.x.qd, r.x.qd)
        );
    }
}

/// `Effects::inert` says an effect would change nothing only when nothing of it acts: the
/// pair `delays` acts if either delay does (a rigid robot's tau_J delay never does), and
/// the tau_J quantisation acts on every joint that has a full scale.
#[test]
fn an_effect_is_inert_only_when_none_of_it_acts() {
    let spec = Sensors {
        position_delay: 1e-3,
        joint_torque_delay: 0.0,
        joint_torque_bits: 12,
        ..lwr().spec
    };
    let ranges = [0.0, 100.0, 0.0];
    assert_eq!(Effects::inert("delays", &spec, true, &ranges, 1e-3), None);
    assert_eq!(Effects::inert("delays", &spec, false, &ranges, 1e-3), None);
    assert!(Effects::inert("torque_delay", &spec, true, &ranges, 1e-3).is_some());
    assert!(Effects::inert("delays", &spec, true, &ranges, 5e-3).is_some());
    assert_eq!(
        Effects::inert("torque_quantization", &spec, true, &ranges, 1e-3),
        None
    );
    assert!(Effects::inert("torque_quantization", &spec, true, &[0.0; 3], 1e-3).is_some());
    assert!(Effects::inert("torque_quantization", &spec, false, &ranges, 1e-3).is_some());
    for name in Effects::NAMES {
        assert_eq!(
            Effects::inert(name, &lwr().spec, true, lwr().range.as_slice(), 1e-3),
            None,
            "{name} acts on the LWR"
        );
    }
}
