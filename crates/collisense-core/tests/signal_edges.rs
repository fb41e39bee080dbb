//! Edge cases of the signal path around the monitors: a broken value in a filter, the
//! detection function or the detector shows once and never stays; a residual follows a
//! changed gain; a torque tube restarted during its first recording goes on; a friction fit
//! refuses a sample that would overflow its sums.

use collisense_core::detection::{
    Detector, FilterKind, FirstOrderFilter, ThresholdPolicy, crossing_joints, detect,
};
use collisense_core::monitor::{
    FirstOrderResidual, FrictionFit, Integration, TorqueTube, TubeSample,
};
use collisense_core::{JointState, JointVector, SampleError, TorqueSource, fixtures};

type V3 = JointVector<3>;

#[test]
fn a_nan_crosses_in_the_detection_function() {
    let th = V3::from_element(1.0);
    let mu = V3::new(0.1, f64::NAN, 0.2);
    assert!(
        detect(3, &mu, &th),
        "a nan residual must count as a crossing"
    );
    assert_eq!(crossing_joints(3, &mu, &th), [false, true, false]);
    let nan_th = V3::new(1.0, 1.0, f64::NAN);
    assert!(
        detect(3, &V3::zeros(), &nan_th),
        "a nan threshold must count as a crossing"
    );
    assert!(!detect(3, &V3::from_element(0.5), &th));
}

#[test]
fn a_broken_sample_passes_a_filter_once_and_does_not_stay() {
    for kind in [FilterKind::LowPass, FilterKind::HighPass] {
        let mut f = FirstOrderFilter::<3>::new(kind, 20.0);
        let mut twin = f.clone();
        let x = |k: usize| V3::from_fn(|i, _| ((i + 1) as f64 * k as f64 * 0.01).sin());
        for k in 0..50 {
            if k == 10 {
                let mut bad = x(k);
                bad[1] = f64::NAN;
                bad[2] = f64::INFINITY;
                let out = *f.step(3, &bad, 1e-3);
                assert!(out[1].is_nan() && out[2].is_infinite(), "{kind:?}: {out}");
                // The twin never saw it: the good joint 0 is filtered alike; joints 1 and 2
                // simply miss one sample.
                twin.step(3, &V3::new(bad[0], x(k - 1)[1], x(k - 1)[2]), 1e-3);
                continue;
            }
            let a = *f.step(3, &x(k), 1e-3);
            assert!(
                a.iter().all(|v| v.is_finite()),
                "{kind:?}: stayed broken at {k}: {a}"
            );
            if k < 10 {
                twin.step(3, &x(k), 1e-3);
            }
        }
        // A first sample that is broken initialises nothing.
        let mut g = FirstOrderFilter::<3>::new(kind, 20.0);
        g.step(3, &V3::new(f64::NAN, 1.0, 1.0), 1e-3);
        let out = *g.step(3, &V3::new(2.0, 1.0, 1.0), 1e-3);
        let expect = if kind == FilterKind::LowPass {
            2.0
        } else {
            0.0
        };
        assert_eq!(
            out[0], expect,
            "{kind:?}: the first finite input initialises"
        );
    }
}

#[test]
fn a_detector_without_speed_gain_ignores_a_broken_velocity() {
    let mut d = Detector::new(3, ThresholdPolicy::constant(V3::from_element(1.0)), 1);
    let qd = V3::new(f64::INFINITY, f64::NAN, 0.0);
    let s = d.step(0.0, &V3::from_element(0.1), &qd, &V3::zeros());
    assert!(
        !s.contact && !s.collision,
        "0 * inf made a level nan: {s:?}"
    );
    assert!(s.collision_level.iter().all(|l| *l == 1.0));
}

#[test]
fn a_residual_follows_a_changed_gain_and_more_joints() {
    let (dt, y, u, b) = (1e-3, V3::zeros(), V3::from_element(1.0), V3::zeros());
    let run = |gains: &[f64], ns: &[usize]| {
        let mut r = FirstOrderResidual::<3>::new();
        let mut out = V3::zeros();
        for (k, (&g, &n)) in gains.iter().zip(ns).enumerate() {
            out = *r
                .update(
                    n,
                    &V3::from_element(g),
                    Integration::Trapezoid,
                    k as f64 * dt,
                    dt,
                    &y,
                    &u,
                    &b,
                )
                .expect("update");
        }
        out
    };
    // Same samples, the gain raised at the third: its phi is that of the new gain.
    let changed = run(&[10.0, 10.0, 500.0], &[3, 3, 3]);
    let phi10 = (-10.0f64 * dt).exp();
    let phi500 = (-500.0f64 * dt).exp();
    // r1 = (1 - phi10)(-1); r2 = phi500 r1 + (1 - phi500)(-1).
    let r1 = -(1.0 - phi10);
    let r2 = phi500 * r1 - (1.0 - phi500);
    assert!((changed[0] - r2).abs() < 1e-15, "{} vs {r2}", changed[0]);
    // A joint added later is filtered with its own phi, not with phi = 0 (its held input
    // starts at 0: the average over its first interval is 0.5).
    let grown = run(&[10.0, 10.0, 10.0], &[1, 1, 3]);
    let first = -0.5 * (1.0 - phi10);
    assert!((grown[2] - first).abs() < 1e-15, "{grown} vs {first}");
}

#[test]
fn a_residual_refuses_a_bad_step_and_an_overflow_untouched() {
    let mut r = FirstOrderResidual::<3>::new();
    let (g, y, u) = (V3::from_element(10.0), V3::zeros(), V3::from_element(1.0));
    r.update(3, &g, Integration::Trapezoid, 0.0, 0.0, &y, &u, &u)
        .expect("first");
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        let e = r.update(3, &g, Integration::Trapezoid, 1e-3, dt, &y, &u, &u);
        assert!(
            matches!(e, Err(SampleError::BadTime { .. })),
            "dt {dt}: {e:?}"
        );
    }
    let huge = V3::from_element(1.7e308);
    r.update(
        3,
        &g,
        Integration::Trapezoid,
        1e-3,
        1e-3,
        &y,
        &huge,
        &(-huge),
    )
    .ok();
    let e = r.update(
        3,
        &g,
        Integration::Trapezoid,
        2e-3,
        1e-3,
        &(huge),
        &huge,
        &(-huge),
    );
    assert!(matches!(e, Err(SampleError::Overflow { .. })), "{e:?}");
    assert!(r.residual().iter().all(|x| x.is_finite()));
    // More joints than the capacity are clamped, not a panic.
    r.update(9, &g, Integration::Trapezoid, 3e-3, 1e-3, &y, &u, &u)
        .ok();
}

#[test]
fn a_torque_tube_restarted_during_its_first_recording_goes_on() {
    let m = fixtures::seven_dof_arm::<7>().expect("fixture");
    let mut tube = TorqueTube::new(TorqueSource::Motor, vec![TubeSample::<7>::default(); 64]);
    let s = |t: f64, tau: f64| JointState::<7> {
        t,
        tau_m: JointVector::from_element(tau),
        ..Default::default()
    };
    tube.start_run();
    for k in 0..10 {
        tube.record(&m, &s(k as f64 * 1e-3, 1.0))
            .expect("first run");
    }
    // Started again without finish_run: the first run ends, the second widens the band.
    tube.start_run();
    for k in 0..10 {
        tube.record(&m, &s(5.0 + k as f64 * 1e-3, 3.0))
            .expect("second run");
    }
    tube.finish_run();
    assert_eq!(tube.runs(), 2);
    tube.start_run();
    let mu = *tube.step(&m, &s(9.0, 2.0)).expect("monitor");
    assert!(mu.iter().all(|x| *x == 0.0), "centre of [1, 3] is 2: {mu}");
    assert!(tube.half_width().iter().all(|x| *x == 1.0));
}

#[test]
fn a_friction_fit_refuses_a_sample_that_overflows_its_sums() {
    let mut fit = FrictionFit::<3>::new(3, 0.01, 50.0).expect("fit");
    let qd = V3::from_element(0.5);
    for k in 0..20 {
        fit.push(k as f64 * 1e-3, &qd, &V3::from_element(-2.0))
            .expect("push");
    }
    let before = fit.solve();
    let e = fit.push(0.02, &qd, &V3::new(-2.0, -1e200, -2.0));
    assert!(
        matches!(e, Err(SampleError::Overflow { joint: 1, .. })),
        "{e:?}"
    );
    let after = fit.solve();
    assert_eq!(before, after, "a refused sample changed the fit");
    fit.push(0.021, &qd, &V3::from_element(-2.0))
        .expect("the fit goes on");
    assert!(fit.solve().rms.iter().all(|x| x.is_finite()));
}
