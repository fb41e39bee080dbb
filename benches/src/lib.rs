//! The one fixture every bench uses: the asset robots and generated chains, with
//! deterministic random states.

use std::path::PathBuf;

use collisense_core::fixtures::Rng;
use collisense_core::monitor::JointState;
use collisense_core::{JointVector, Model, Workspace, dynamics};
use collisense_model::Robot;

/// `assets/robots` of the repository.
pub fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("assets")
        .join("robots")
}

/// An asset robot (`"panda"`, `"lwr4"`, `"ur5"`, ...) as a core model of capacity `N`.
pub fn asset_model<const N: usize>(name: &str) -> Model<N> {
    let urdf = assets().join(format!("{name}.urdf"));
    match Robot::<N>::from_urdf(&urdf, None) {
        Ok(r) => r.model,
        Err(e) => panic!("bench fixture {name}: {e}"),
    }
}

/// A random serial chain of `n` joints (arbitrary axes), capacity `N`.
pub fn chain<const N: usize>(n: usize) -> Model<N> {
    match collisense_core::fixtures::random_chain::<N>(42, n) {
        Ok(m) => m,
        Err(e) => panic!("bench fixture chain {n}: {e}"),
    }
}

/// The states of `robot` from `$COLLISENSE_BENCH_STATES/<robot>.states.bin` when the
/// comparison script wrote them (the very states Pinocchio is timed on), else [`states`].
/// File: little-endian int64 K, int64 n, then K records of f64 `q[n]`, `qd[n]`, `qdd[n]`.
pub fn robot_states<const N: usize>(
    robot: &str,
    n: usize,
    count: usize,
) -> Vec<[JointVector<N>; 3]> {
    let Some(dir) = std::env::var_os("COLLISENSE_BENCH_STATES") else {
        return states(n, count);
    };
    let path = PathBuf::from(dir).join(format!("{robot}.states.bin"));
    let Ok(bytes) = std::fs::read(&path) else {
        return states(n, count);
    };
    let word = |k: usize| -> [u8; 8] {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[8 * k..8 * k + 8]);
        b
    };
    let (k, nv) = (
        i64::from_le_bytes(word(0)) as usize,
        i64::from_le_bytes(word(1)) as usize,
    );
    assert_eq!(nv, n, "{}: {nv} joints, the model has {n}", path.display());
    assert_eq!(
        bytes.len(),
        16 + k * 3 * n * 8,
        "{}: truncated",
        path.display()
    );
    (0..k)
        .map(|r| {
            let v = |c: usize| {
                JointVector::<N>::from_fn(|i, _| {
                    if i < n {
                        f64::from_le_bytes(word(2 + (r * 3 + c) * n + i))
                    } else {
                        0.0
                    }
                })
            };
            [v(0), v(1), v(2)]
        })
        .collect()
}

/// `count` random states (q, qd, qdd) for an n-joint model.
pub fn states<const N: usize>(n: usize, count: usize) -> Vec<[JointVector<N>; 3]> {
    let mut rng = Rng::new(7);
    (0..count)
        .map(|_| {
            [
                rng.joint_vector(n),
                rng.joint_vector(n),
                rng.joint_vector(n),
            ]
        })
        .collect()
}

/// An asset robot (URDF only) of capacity `N`.
pub fn robot<const N: usize>(name: &str) -> Robot<N> {
    let urdf = assets().join(format!("{name}.urdf"));
    match Robot::<N>::from_urdf(&urdf, None) {
        Ok(r) => r,
        Err(e) => panic!("bench fixture {name}: {e}"),
    }
}

/// `count` samples of a smooth periodic motion inside the joint limits, 1 ms apart (time
/// left for the caller), with the torques of the model's inverse dynamics minus a constant
/// external torque `tau_ext` on joint 4: what a monitor sees from a real arm.
pub fn monitor_states<const N: usize>(
    model: &Model<N>,
    count: usize,
    tau_ext: f64,
) -> Vec<JointState<N>> {
    let n = model.dof();
    let mut ws = Workspace::<N>::new();
    let period = count as f64 * 1e-3;
    let w = core::f64::consts::TAU / period;
    (0..count)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let mut q = JointVector::<N>::zeros();
            let mut qd = JointVector::<N>::zeros();
            let mut qdd = JointVector::<N>::zeros();
            for i in 0..n {
                let l = model.limits(i);
                let (mid, half) = if l.lower.is_finite() && l.upper.is_finite() {
                    (0.5 * (l.lower + l.upper), 0.25 * (l.upper - l.lower))
                } else {
                    (0.0, 1.0)
                };
                let a = half.min(1.0) * 0.5;
                let ph = 0.9 * i as f64;
                q[i] = mid + a * (w * t + ph).sin();
                qd[i] = a * w * (w * t + ph).cos();
                qdd[i] = -a * w * w * (w * t + ph).sin();
            }
            let mut tau = *dynamics::rnea(model, &mut ws, &q, &qd, &qdd);
            if n > 3 {
                tau[3] -= tau_ext;
            }
            JointState {
                t,
                q,
                qd,
                qdd,
                theta: q,
                theta_dot: qd,
                tau_m: tau,
                tau_j: tau,
                q_des: q,
                qd_des: qd,
                qdd_des: qdd,
                ..JointState::default()
            }
        })
        .collect()
}
