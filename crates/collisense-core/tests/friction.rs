//! The friction correction tau_F^ (Sec. V) and its least-squares fit from a collision-free
//! run: the law through the velocity low pass, recovery of known parameters, and input
//! refusal that leaves the state untouched.

use collisense_core::JointVector;
use collisense_core::SampleError;
use collisense_core::monitor::{FrictionCorrection, FrictionFit};

fn v3(a: f64, b: f64, c: f64) -> JointVector<3> {
    JointVector::<3>::new(a, b, c)
}

/// Deterministic zero-mean "noise" in [-1, 1] (a low-discrepancy sequence).
fn noise(k: usize) -> f64 {
    2.0 * ((k as f64 * 0.618_033_988_749_895).fract()) - 1.0
}

/// At a held velocity the correction is the law `F_c tanh(v / v_s) + F_v v` (odd in v,
/// zero at rest); a velocity step reaches it through the low pass: 63 % after
/// `1 / (2 pi f)`.
#[test]
fn follows_the_law_through_the_low_pass() {
    let (fc, fv) = (v3(0.5, 1.0, 0.0), v3(0.2, 0.0, 3.0));
    let mut c = FrictionCorrection::new(3, fc, fv, 0.02, 5.0).unwrap();
    let qd = v3(0.1, -0.01, 0.0);
    let mut t = 0.0;
    for _ in 0..2000 {
        c.step(t, &qd).unwrap();
        t += 1e-3;
    }
    let out = *c.step(t, &qd).unwrap();
    let law = |i: usize| fc[i] * (qd[i] / 0.02).tanh() + fv[i] * qd[i];
    for i in 0..3 {
        assert!(
            (out[i] - law(i)).abs() < 1e-12,
            "joint {i}: {} vs {}",
            out[i],
            law(i)
        );
    }
    assert!(out[1] < 0.0 && out[2] == 0.0);
    // Step response of the velocity from 0 to 1 rad/s on a purely viscous joint.
    let mut c =
        FrictionCorrection::new(3, v3(0.0, 0.0, 0.0), v3(1.0, 1.0, 1.0), 0.02, 5.0).unwrap();
    c.step(0.0, &v3(0.0, 0.0, 0.0)).unwrap();
    let tau = 1.0 / (core::f64::consts::TAU * 5.0);
    let steps = (tau / 1e-4).round() as usize;
    let mut out = 0.0;
    for k in 1..=steps {
        out = c.step(k as f64 * 1e-4, &v3(1.0, 1.0, 1.0)).unwrap()[0];
    }
    assert!(
        (out - (1.0 - (-1.0f64).exp())).abs() < 2e-3,
        "63 % point: {out}"
    );
}

/// Bad parameters are refused at construction; a NaN velocity or a time that does not
/// advance is refused and leaves the filter as it was.
#[test]
fn refuses_bad_input_and_keeps_its_state() {
    let z = v3(0.0, 0.0, 0.0);
    let o = v3(0.5, 0.5, 0.5);
    assert!(FrictionCorrection::new(3, v3(0.5, -0.1, 0.5), z, 0.02, 5.0).is_err());
    assert!(FrictionCorrection::new(3, o, v3(f64::NAN, 0.0, 0.0), 0.02, 5.0).is_err());
    assert!(FrictionCorrection::new(3, o, z, 0.0, 5.0).is_err());
    assert!(FrictionCorrection::new(3, o, z, 0.02, f64::INFINITY).is_err());
    assert!(FrictionCorrection::new(4, o, z, 0.02, 5.0).is_err());
    let mut c = FrictionCorrection::new(3, o, z, 0.02, 5.0).unwrap();
    c.step(0.0, &v3(0.1, 0.1, 0.1)).unwrap();
    c.step(1e-3, &v3(0.2, 0.2, 0.2)).unwrap();
    let mut twin = c.clone();
    assert!(matches!(
        c.step(2e-3, &v3(0.1, f64::NAN, 0.1)),
        Err(SampleError::NonFinite { joint: 1, .. })
    ));
    assert!(matches!(
        c.step(1e-3, &v3(0.1, 0.1, 0.1)),
        Err(SampleError::BadTime { .. })
    ));
    let a = *c.step(2e-3, &v3(0.3, 0.3, 0.3)).unwrap();
    let b = *twin.step(2e-3, &v3(0.3, 0.3, 0.3)).unwrap();
    assert_eq!(a, b);
    assert!(
        FrictionCorrection::new(3, o, z, 0.02, 5.0)
            .unwrap()
            .step(f64::NAN, &z)
            .is_err()
    );
}

/// On a residual `mu = -(F_c sgn(v) + F_v v) + e` from sinusoidal motion, the fit returns
/// `F_c` and `F_v` and the rms of `e`: joint 1 Coulomb and viscous, joint 2 Coulomb
/// alone, joint 3 never moving (no sample, zero friction).
#[test]
fn recovers_coulomb_and_viscous_friction() {
    let (fc, fv) = ([0.5, 1.2, 0.7], [0.3, 0.0, 0.0]);
    let mut fit = FrictionFit::<3>::new(3, 0.05, 50.0).unwrap();
    let dt = 1e-3;
    for k in 0..20000 {
        let t = k as f64 * dt;
        let qd = v3(0.4 * (1.3 * t).cos(), 0.3 * (0.7 * t).sin(), 0.0);
        let mu = JointVector::<3>::from_fn(|i, _| {
            -(fc[i] * qd[i].signum() + fv[i] * qd[i]) + 0.01 * noise(3 * k + i)
        });
        // The residual of a real run is taken against the velocity the fit filters; here
        // the law is exact on the unfiltered one, so filter fast (50 Hz) and skip little.
        fit.push(t, &qd, &mu).unwrap();
    }
    let p = fit.solve();

    assert!((p.coulomb[0] - 0.5).abs() < 5e-3 && (p.viscous[0] - 0.3).abs() < 2e-2);
    assert!((p.coulomb[1] - 1.2).abs() < 5e-3 && p.viscous[1] < 2e-2);
    assert_eq!((p.coulomb[2], p.viscous[2], p.samples[2]), (0.0, 0.0, 0));
    assert!(p.samples[0] > 15000 && p.samples[1] > 15000);
    // The uniform e of half-width 0.01 has rms 0.01 / sqrt(3); the filter's lag adds a
    // little near the sign changes.
    for i in 0..2 {
        assert!(p.rms[i] > 0.005 && p.rms[i] < 0.02, "rms {}", p.rms[i]);
    }
}

/// One speed only: the two regressors are collinear and the fit keeps the Coulomb level
/// (the mean of `-mu sgn(v)`); a negative fit is clamped at 0 (friction dissipates).
#[test]
fn constant_speed_gives_coulomb_only_and_negative_is_clamped() {
    let mut fit = FrictionFit::<3>::new(2, 0.05, 5.0).unwrap();
    for k in 0..1000 {
        let t = k as f64 * 1e-3;
        fit.push(t, &v3(0.2, 0.2, 9.0), &v3(-0.6, 0.4, 0.0))
            .unwrap();
    }
    let p = fit.solve();
    assert!((p.coulomb[0] - 0.6).abs() < 1e-12 && p.viscous[0] == 0.0);
    assert_eq!(p.coulomb[1], 0.0);
    assert_eq!(p.samples[2], 0, "beyond n");
}

/// Bad parameters are refused; a NaN sample or a repeated time leaves the sums untouched.
#[test]
fn refuses_bad_input_and_keeps_its_sums() {
    assert!(FrictionFit::<3>::new(3, 0.0, 5.0).is_err());
    assert!(FrictionFit::<3>::new(3, 0.05, -1.0).is_err());
    assert!(FrictionFit::<3>::new(5, 0.05, 5.0).is_err());
    let mut fit = FrictionFit::<3>::new(3, 0.05, 5.0).unwrap();
    fit.push(0.0, &v3(0.2, 0.2, 0.2), &v3(-0.5, -0.5, -0.5))
        .unwrap();
    let before = fit.solve();
    assert!(
        fit.push(1e-3, &v3(0.2, 0.2, 0.2), &v3(-0.5, f64::NAN, -0.5))
            .is_err()
    );
    assert!(
        fit.push(1e-3, &v3(f64::INFINITY, 0.2, 0.2), &v3(-0.5, -0.5, -0.5))
            .is_err()
    );
    assert!(
        fit.push(0.0, &v3(0.2, 0.2, 0.2), &v3(-0.5, -0.5, -0.5))
            .is_err()
    );
    assert_eq!(fit.solve(), before);
}

/// Two runs through `new_run` (time restarting at 0) make the fit of their samples together:
/// each half of a motion alone recovers only what it excites, both together recover both.
#[test]
fn runs_add_up_after_new_run() {
    let (fc, fv) = (0.4, 0.25);
    let mu_of = |v: f64| -(fc * v.signum() + fv * v);
    let mut fit = FrictionFit::<3>::new(1, 0.05, 50.0).expect("new");
    // Run 1: slow (0.1 rad/s) forwards; run 2: fast (0.4 rad/s) backwards, time from 0 again.
    for (speed, run) in [(0.1, 0), (-0.4, 1)] {
        if run == 1 {
            assert!(
                fit.push(0.0, &v3(speed, 0.0, 0.0), &v3(mu_of(speed), 0.0, 0.0))
                    .is_err()
            );
            fit.new_run();
        }
        for k in 0..2000 {
            let t = k as f64 * 1e-3;
            fit.push(t, &v3(speed, 0.0, 0.0), &v3(mu_of(speed), 0.0, 0.0))
                .expect("push");
        }
    }
    let p = fit.solve();
    // Both speeds and signs seen: exact up to the filter's start (it starts at the sample).
    assert!((p.coulomb[0] - fc).abs() < 1e-9, "{p:?}");
    assert!((p.viscous[0] - fv).abs() < 1e-9, "{p:?}");
    assert_eq!(p.samples[0], 4000);
}

/// The bound F_v >= 0 is met by the least squares under it, not by clipping the free
/// solution: residuals 0.6 N m at 0.1 rad/s and 0.4 N m at 0.3 rad/s fit F_c = 0.7,
/// F_v = -1 freely; with F_v = 0 the best Coulomb level is their mean, 0.5 (rms 0.1), where
/// clipping would keep 0.7 (rms 0.22). Speeds that hardly vary (0.5 +- 0.001 rad/s, a
/// regressor spread far below 10 %) give the Coulomb level alone, not a noise-driven F_v.
#[test]
fn bounded_fit_is_the_constrained_least_squares() {
    let mut fit = FrictionFit::<3>::new(2, 0.05, 1000.0).expect("new");
    for k in 0..4000 {
        let t = k as f64 * 1e-3;
        let v0 = if k < 2000 { 0.1 } else { 0.3 };
        let y0 = if k < 2000 { 0.6 } else { 0.4 };
        let v1 = 0.5 + 0.001 * noise(k);
        let y1 = 0.45 + 0.05 * noise(7 * k + 3);
        fit.push(t, &v3(v0, v1, 0.0), &v3(-y0, -y1, 0.0))
            .expect("push");
    }
    let p = fit.solve();
    // The 1 kHz filter at 1 kHz sampling smears the speed step over a few samples.
    assert!((p.coulomb[0] - 0.5).abs() < 2e-3, "{p:?}");
    assert_eq!(p.viscous[0], 0.0);
    assert!((p.rms[0] - 0.1).abs() < 2e-3, "{p:?}");
    assert_eq!(p.viscous[1], 0.0, "{p:?}");
    assert!((p.coulomb[1] - 0.45).abs() < 5e-3, "{p:?}");
}
