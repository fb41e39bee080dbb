//! Estimates of what is not measured. The velocity observer's acceleration estimate
//! `qdd^ = M^-1 (tau - n + r)` (37): on a smooth motion under a constant external torque,
//! once `r` has converged to `tau_ext`, it follows the true link acceleration without
//! differentiating `qd`. The joint torque of a series elastic joint from its two encoders,
//! `tau_J^ = K_J (theta - q)` (Sec. VI), which inverts the link position estimate (25).

use collisense_core::dynamics::newton_euler;
use collisense_core::monitor::{
    LinkStateEstimator, VelocityObserver, estimate_joint_torque, estimate_link_position,
};
use collisense_core::{JointState, JointVector, Model, TorqueSource, Workspace, fixtures};

const N: usize = 7;
type V = JointVector<N>;

#[test]
fn the_velocity_observer_estimates_the_acceleration() {
    let model: Model<N> = fixtures::seven_dof_arm::<N>().expect("fixture");
    let mut ws = Workspace::<N>::new();
    let mut vo = VelocityObserver::new(&model, V::from_element(50.0), TorqueSource::Motor).unwrap();
    let tau_ext = V::from_fn(|i, _| 2.0 - 0.5 * i as f64);
    let g0 = *model.gravity();
    let dt = 1e-3;
    let mut worst = 0.0f64;
    let mut scale = 0.0f64;
    for k in 0..3000 {
        let t = k as f64 * dt;
        let w = |i: usize| 0.8 + 0.2 * i as f64;
        let q = V::from_fn(|i, _| 0.3 + 0.4 * (w(i) * t).sin());
        let qd = V::from_fn(|i, _| 0.4 * w(i) * (w(i) * t).cos());
        let qdd = V::from_fn(|i, _| -0.4 * w(i) * w(i) * (w(i) * t).sin());
        // M qdd + n = tau + tau_ext
        let tau = *newton_euler(&model, &mut ws, &g0, &q, &qd, &qdd) - tau_ext;
        let s = JointState {
            t,
            q,
            qd,
            tau_m: tau,
            ..Default::default()
        };
        vo.step(&model, &mut ws, &s).unwrap();
        if k == 0 {
            assert_eq!(
                *vo.acceleration(),
                V::zeros(),
                "zero until the second sample"
            );
        }
        if t >= 1.0 {
            worst = worst.max((vo.acceleration() - qdd).amax());
            scale = scale.max(qdd.amax());
        }
    }
    eprintln!("acceleration error {worst:.2e} rad/s^2, max |qdd| {scale:.2}");
    assert!(
        worst < 0.01 * scale,
        "acceleration error {worst} rad/s^2 against {scale}"
    );
    vo.reset();
    assert_eq!(*vo.acceleration(), V::zeros());
}

#[test]
fn the_joint_torque_of_a_series_elastic_joint_inverts_the_link_position() {
    let k = V::from_fn(|i, _| 200.0 + 150.0 * i as f64);
    let theta = V::from_fn(|i, _| 0.1 * i as f64 - 0.3);
    let tau = V::from_fn(|i, _| 12.0 - 3.5 * i as f64);
    let q = estimate_link_position(N, &theta, &tau, &k);
    let back = estimate_joint_torque(N, &theta, &q, &k);
    assert!((back - tau).amax() < 1e-12, "{}", (back - tau).amax());
    let est = LinkStateEstimator::new(N, k, 0.0).unwrap();
    assert_eq!(est.joint_torque(&theta, &q), back);
    // only the first n joints
    let three = estimate_joint_torque(3, &theta, &q, &k);
    assert!(three.iter().skip(3).all(|&x| x == 0.0));
}
