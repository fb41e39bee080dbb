//! The simulator's components one at a time, through the crate's public API on the real
//! LWR asset (`assets/robots/lwr4.urdf` with its profile): the controllers, the retract
//! reflex, the trajectories, the friction curve, each obstacle kind, simultaneous contacts and
//! the ground truth they produce, scenario loading errors and seeded noise. No mocks: every
//! test runs the real simulator, contact world or loader. Run in release mode.

mod common;
use common::{lwr4, robots};

use collisense_core::spatial::{Inertia, Mat3, Vec3};
use collisense_core::{JointVector, Model, Workspace, dynamics};
use collisense_model::{LoadError, Robot};
use collisense_sim::friction::FrictionModel;
use collisense_sim::{
    ContactInfo, ContactWorld, JointParams, Obstacle, Quintic, RunSample, Runner, Scenario,
    SimState, Simulator, Sinusoid, Trajectory, Waypoints, WaypointsError,
};

const N: usize = 7;
type V = JointVector<N>;

/// Name the inline scenarios report in their errors.
const FILE: &str = "<components>";

/// An inline scenario on the LWR: `body` is everything after the robot line.
fn scenario(body: &str) -> Scenario {
    let text = format!("name = \"components\"\nrobot = \"../robots/lwr4.urdf\"\n{body}");
    Scenario::from_str_named(&text, FILE).unwrap_or_else(|e| panic!("inline scenario: {e}"))
}

fn runner(body: &str) -> Runner<N> {
    Runner::new(&scenario(body), lwr4(), FILE).unwrap_or_else(|e| panic!("runner: {e}"))
}

/// The error an inline scenario gives, from parsing or from preparing it.
fn load_error(body: &str) -> LoadError {
    let text = format!("name = \"components\"\nrobot = \"../robots/lwr4.urdf\"\n{body}");
    let sc = match Scenario::from_str_named(&text, FILE) {
        Ok(sc) => sc,
        Err(e) => return e,
    };
    match Runner::new(&sc, lwr4(), FILE) {
        Ok(_) => panic!("the scenario loads, but it should not:\n{body}"),
        Err(e) => e,
    }
}

fn v(x: [f64; N]) -> V {
    V::from_column_slice(&x)
}

fn toml_list(x: &V) -> String {
    let s: Vec<String> = x.iter().map(|v| format!("{v:?}")).collect();
    format!("[{}]", s.join(", "))
}

fn body_of(robot: &Robot<N>, link: &str) -> usize {
    robot
        .link(link)
        .and_then(|l| l.body)
        .unwrap_or_else(|| panic!("{link} is a movable link of the LWR"))
}

/// World position of `point` (body frame) of `body` at `q`.
fn point_at(model: &Model<N>, q: &V, body: usize, point: &Vec3) -> Vec3 {
    let mut ws = Workspace::<N>::new();
    dynamics::forward_kinematics(model, &mut ws, q);
    ws.body_poses()[body].act_point(point)
}

/// `sum_c J_c(q)^T f_c` over the contacts, each Jacobian computed afresh (6).
fn sum_jt_f(model: &Model<N>, q: &V, contacts: &[ContactInfo]) -> V {
    let mut ws = Workspace::<N>::new();
    let mut tau = V::zeros();
    for c in contacts {
        let j = *dynamics::jacobian(model, &mut ws, q, c.body, &c.point_local)
            .expect("the contact body is on the model");
        let w = nalgebra::SVector::<f64, 6>::new(c.force.x, c.force.y, c.force.z, 0.0, 0.0, 0.0);
        tau += j.transpose() * w;
    }
    tau
}

/// A bent LWR pose away from singularities (the start of Figs. 17 and 19).
const BENT: [f64; N] = [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0];

// --- Controllers -------------------------------------------------------------------------

/// Computed torque `tau = M(q) (qdd_d + K_d e_dot + K_p e) + C qd + g` with the exact model
/// linearises and decouples the arm: started 0.03-0.05 rad off a held pose, every joint's
/// error follows the critically damped `e(t) = e0 (1 + w t) exp(-w t)` (w = 20 rad/s), with
/// no cross-coupling through the inertia matrix.
#[test]
fn computed_torque_gives_linear_decoupled_error_dynamics() {
    let q0 = v(BENT);
    let mut r = runner(&format!(
        "rigid = true\nfrictionless = true\nduration = 0.5\nq0 = {}\n\
         [controller]\nkind = \"computed_torque\"\nomega = 20.0\nzeta = 1.0\n",
        toml_list(&q0)
    ));
    let e0 = v([0.05, -0.04, 0.03, 0.05, -0.05, 0.04, 0.03]);
    r.sim.state = SimState::at_rest(q0 + e0);
    let w = 20.0;
    let mut worst = 0.0f64;
    for s in r.collect() {
        let t = s.measured.t;
        let expected = e0 * ((1.0 + w * t) * (-w * t).exp());
        let e = s.truth.state.q - q0;
        worst = worst.max(((e - expected).abs().component_div(&e0.abs())).max());
    }
    println!("computed torque: max |e - e0 (1 + w t) exp(-w t)| / |e0| = {worst:.2e}");
    // The only departure from the continuous law is the zero-order hold of the 1 kHz
    // controller: the torque lags the state by half a period T on average, an error of order
    // w T / 2 = 1 % of the response; cross-coupling through M(q) or a wrong term would show
    // at the size of e0 itself.
    assert!(worst < 0.01, "relative departure {worst}");
}

/// The worst tracking error `max |q - q_d|` of the joint impedance and of PD + gravity (same
/// gains, 30 rad/s, critically damped) on a 1 s quintic from the bent pose (peak 1.9 rad/s
/// on joint 2), frictionless, ideal sensors; `head` is prepended to the scenario.
fn fast_quintic_tracking(head: &str) -> (f64, f64) {
    let q0 = v(BENT);
    let q1 = q0 + v([0.6, 1.0, -0.5, 0.8, 0.7, -0.6, 0.9]);
    let track = |kind: &str| {
        let mut r = runner(&format!(
            "{head}frictionless = true\nduration = 1.4\nq0 = {}\n\
             [controller]\nkind = \"{kind}\"\nomega = 30.0\nzeta = 1.0\n\
             [trajectory]\nkind = \"quintic\"\nq1 = {}\nt0 = 0.1\nduration = 1.0\n",
            toml_list(&q0),
            toml_list(&q1)
        ));
        r.collect()
            .iter()
            .map(|s| (s.truth.state.q - s.measured.q_des).amax())
            .fold(0.0, f64::max)
    };
    (track("joint_impedance"), track("pd_gravity"))
}

/// Joint impedance with dynamics feedforward `tau = K e + D e_dot + g(q) + [NE(q_d, qd_d,
/// qdd_d) - g(q_d)]`: the exact feedforward makes `q = q_d` a solution, so a fast 1 s quintic
/// (peak 1.9 rad/s on joint 2) is tracked within the zero-order hold's error, at least 20x
/// better than the same gains without the feedforward (PD + gravity).
#[test]
fn joint_impedance_feedforward_tracks_a_fast_quintic() {
    let (ji, pd) = fast_quintic_tracking("rigid = true\n");
    println!("max |q - q_d|: joint impedance {ji:.3e} rad, PD + gravity {pd:.3e} rad");
    // Zero-order hold: qdd_d of the quintic moves by its jerk (60 |dq| / T^3 = 60 rad/s^3
    // at most) times T = 1 ms within a period, a torque error of M jerk T / 2 that the
    // K = M w^2 spring turns into jerk T / (2 w^2) = 3e-5 rad; 1e-4 rad leaves room for the
    // armature-dominated joints' coupling.
    assert!(ji < 1e-4, "joint impedance tracking error {ji} rad");
    assert!(ji * 20.0 < pd, "the feedforward must matter: {ji} vs {pd}");
}

/// On the flexible-joint LWR the feedforward is the reduced model's (13)-(15): the motor is
/// sent to `theta_d = q_d + K_J^-1 tau_J,d` with `tau_J,d = NE(q_d, qd_d, qdd_d)` and its
/// own `B qdd_d`. A 1 s quintic (peak 1.9 rad/s on joint 2) with the LWR's torque feedback.
#[test]
fn joint_impedance_feedforward_tracks_on_flexible_joints() {
    let (ji, pd) = fast_quintic_tracking("");
    println!("flexible: max |q - q_d|: joint impedance {ji:.3e} rad, PD + gravity {pd:.3e} rad");
    // Measured 5.9e-4 against 7.1e-3 rad. The law used to send the motor to q_d + K_J^-1 g
    // and leave out B qdd_d: 6.5e-3 rad, the feedforward all but lost. What is left is the
    // dropped K_J^-1 tau_J,d rates in theta_d's velocity and acceleration.
    assert!(ji < 1e-3, "joint impedance tracking error {ji} rad");
    assert!(ji * 10.0 < pd, "the feedforward must matter: {ji} vs {pd}");
}

/// On flexible joints the joint impedance takes the LWR's joint torque feedback on its whole
/// output, feedforward included: `s u + (1 - s) tau_J - D_s tau_J_dot`, with `tau_J` and its
/// rate from the measured motor and link sides (14).
#[test]
fn joint_impedance_torque_feedback_on_flexible_joints() {
    use collisense_sim::{Controller, JointImpedance};
    let robot = lwr4();
    let k = JointParams::<N>::from_profile(&robot.profile_or_rigid()).stiffness;
    let model = robot.model.clone();
    let b = JointParams::<N>::from_profile(&robot.profile_or_rigid()).motor_inertia;
    let law = |feedback: (f64, f64), b: V| JointImpedance::<N> {
        stiffness: V::from_element(800.0),
        damping: V::from_element(40.0),
        flexible: Some(k),
        motor_inertia: b,
        torque_feedback: feedback,
    };
    let q = v(BENT);
    let x = SimState {
        q,
        qd: v([0.1, -0.2, 0.3, 0.1, -0.1, 0.2, 0.3]),
        theta: q + V::from_element(2e-3),
        theta_dot: v([0.2, -0.1, 0.3, 0.0, -0.2, 0.1, 0.4]),
    };
    let desired = (
        q + V::from_element(0.01),
        V::from_element(0.1),
        V::from_element(0.5),
    );
    let mut ws = Workspace::<N>::new();
    // The law without the motor's own inertia feedforward, then with it: `(B / s) qdd_d`
    // inside `u`, so that `s u` carries the whole `B qdd_d` the motor needs.
    let u = law((1.0, 0.0), V::zeros()).torque(&model, &mut ws, 0.0, &x, &desired);
    let fed = law((4.0, 0.05), b).torque(&model, &mut ws, 0.0, &x, &desired);
    let tau_j = (x.theta - x.q).component_mul(&k);
    let tau_j_dot = (x.theta_dot - x.qd).component_mul(&k);
    let expected = u * 4.0 + b.component_mul(&desired.2) - tau_j * 3.0 - tau_j_dot * 0.05;
    let diff = (fed - expected).amax() / expected.amax();
    println!("joint impedance torque feedback: {diff:.1e} relative");
    // The same arithmetic in another order: rounding only.
    assert!(diff < 1e-12, "torque feedback off by {diff} relative");
}

/// Joint impedance is a joint-space spring: a constant external joint torque (a scripted
/// load) deflects the arm at rest by exactly `K^-1 tau_ext` per joint, gravity being
/// compensated at the actual `q` and the feedforward vanishing at rest.
#[test]
fn joint_impedance_deflects_by_k_inverse_tau_ext() {
    let q0 = v(BENT);
    let k = v([2000.0, 2000.0, 1000.0, 1000.0, 300.0, 300.0, 300.0]);
    // Damping for zeta ~ 1 on the rigid LWR, whose inertia is dominated by the armature B
    // (16, 16, 8, 8, 2, 2, 2 kg m^2): d = 2 sqrt(K (M_ii + B_i)).
    let robot = lwr4();
    let b = JointParams::<N>::from_profile(&robot.profile_or_rigid()).motor_inertia;
    let m = *dynamics::crba(&robot.model, &mut Workspace::<N>::new(), &q0);
    let d = V::from_fn(|i, _| 2.0 * (k[i] * (m[(i, i)] + b[i])).sqrt());
    let tau = v([6.0, -8.0, 3.0, 4.0, -1.5, 1.2, 0.9]);
    let mut r = runner(&format!(
        "rigid = true\nfrictionless = true\nduration = 2.5\nq0 = {}\n\
         [controller]\nkind = \"joint_impedance\"\nkp = {}\nkd = {}\n\
         [[loads]]\ntorque = {}\nstart = 0.1\nend = 10.0\nramp = 0.2\n",
        toml_list(&q0),
        toml_list(&k),
        toml_list(&d),
        toml_list(&tau)
    ));
    let samples = r.collect();
    let last = samples.last().expect("samples");
    assert!((last.truth.tau_ext - tau).amax() < 1e-12, "the load is on");
    let deflection = last.truth.state.q - q0;
    let expected = tau.component_div(&k);
    let err = (deflection - expected)
        .abs()
        .component_div(&expected.abs())
        .max();
    println!(
        "deflection {:?}\nK^-1 tau  {:?}\nworst relative error {err:.2e}, |qd| {:.1e}",
        deflection.as_slice(),
        expected.as_slice(),
        last.truth.state.qd.amax()
    );
    // At rest the law is exactly K (q_d - q) + tau_ext = 0; what is left is the transient,
    // critically damped at >= 10 rad/s (the slowest joint, sqrt(1000 / (8 + M_33))): after
    // 2.2 s it is below 23 exp(-22) = 6e-9 of the deflection; 1e-6 relative leaves room for
    // the coupled modes being only near critical, and any error in K, g(q) or the
    // feedforward would show at 1e-2 or more.
    assert!(err < 1e-6, "deflection off by {err} relative");
}

/// Cartesian impedance (Fig. 13): the controlled point follows a straight-line target
/// (5 cm in x, -3 cm in z over 0.5 s) to its end, and a constant force at the point then
/// displaces it by `K_x^-1 F` per world axis with the orientation held, since with a
/// full-rank Jacobian the static balance `J^T ([K_x (x_d - x) + F; K_r e_R]) = 0` leaves no
/// other solution.
#[test]
fn cartesian_impedance_reaches_its_target_and_yields_k_inverse_f() {
    let robot = lwr4();
    let flange = robot.link("lwr_flange").expect("flange").clone();
    let body = flange.body.expect("flange on a movable body");
    let point = flange.placement.trans;
    let q0 = v(BENT);
    // The rigid LWR carries the reflected motor inertia as armature: the Cartesian inertia
    // Lambda = (J M^-1 J^T)^-1 at the flange is 261 kg along x here (41-51 kg along y, z;
    // 3.8-5.2 kg m^2 in rotation). Critical damping per axis, D = 2 sqrt(K Lambda_ii).
    let b = JointParams::<N>::from_profile(&robot.profile_or_rigid()).motor_inertia;
    let model = robot.model.with_armature(b.as_slice()).expect("armature");
    let lambda = {
        let mut ws = Workspace::<N>::new();
        let m = *dynamics::crba(&model, &mut ws, &q0);
        let j = *dynamics::jacobian(&model, &mut ws, &q0, body, &point).expect("J");
        (j * m.try_inverse().expect("M > 0") * j.transpose())
            .try_inverse()
            .expect("J of full rank")
    };
    let kx = Vec3::new(4000.0, 2500.0, 3000.0);
    let damping = Vec3::from_fn(|i, _| 2.0 * (kx[i] * lambda[(i, i)]).sqrt());
    let kr = 150.0;
    let dr = 2.0 * (kr * (3..6).map(|i| lambda[(i, i)]).fold(0.0, f64::max)).sqrt();
    let (force, dx) = (Vec3::new(10.0, -8.0, 12.0), Vec3::new(0.05, 0.0, -0.03));
    let vec3 = |x: &Vec3| format!("[{:?}, {:?}, {:?}]", x.x, x.y, x.z);
    let mut r = runner(&format!(
        "rigid = true\nfrictionless = true\nduration = 6.0\nq0 = {}\n\
         [controller]\nkind = \"cartesian_impedance\"\nlink = \"lwr_flange\"\n\
         stiffness = {}\ndamping = {}\nrotational = [{kr:?}, {dr:?}]\nnull_damping = 5.0\n\
         [trajectory]\nkind = \"cartesian\"\npoints = [[0.1, 0.6, {:?}, {:?}, {:?}]]\n\
         [[loads]]\nlink = \"lwr_flange\"\nforce = {}\nstart = 3.0\nend = 10.0\n",
        toml_list(&q0),
        vec3(&kx),
        vec3(&damping),
        dx.x,
        dx.y,
        dx.z,
        vec3(&force),
    ));
    let model = r.sim.model.clone();
    let pose = |q: &V| {
        let mut ws = Workspace::<N>::new();
        dynamics::forward_kinematics(&model, &mut ws, q);
        ws.body_poses()[body]
    };
    let (x0, rot0) = (pose(&q0).act_point(&point), pose(&q0).rot);
    let samples = r.collect();
    let before = samples
        .iter()
        .rev()
        .find(|s| s.measured.t < 3.0 - 1e-9)
        .expect("a sample before the force");
    let reached = pose(&before.truth.state.q).act_point(&point) - x0;
    let last = samples.last().expect("samples");
    let yielded = pose(&last.truth.state.q).act_point(&point) - x0 - dx;
    let expected = force.component_div(&kx);
    let tilt = |q: &V| {
        (0.5 * ((rot0.transpose() * pose(q).rot).trace() - 1.0))
            .clamp(-1.0, 1.0)
            .acos()
    };
    let (tilt_before, tilt_after) = (tilt(&before.truth.state.q), tilt(&last.truth.state.q));
    let err = (yielded - expected)
        .abs()
        .component_div(&expected.abs())
        .max();
    println!(
        "damping {:?}, rotational {dr:.1}\nreached {:?} (target {:?}), yielded {:?} (K^-1 F {:?}), \
         worst {err:.2e} relative; orientation change {tilt_before:.1e} / {tilt_after:.1e} rad; \
         final |qd| {:.1e} rad/s",
        damping.as_slice(),
        reached.as_slice(),
        dx.as_slice(),
        yielded.as_slice(),
        expected.as_slice(),
        last.truth.state.qd.amax(),
    );
    // The slowest task mode (x: 4000 N/m on 261 kg, 3.9 rad/s, critically damped) decays as
    // (1 + w t) exp(-w t): 9e-4 after the 2.4 s to the force, 1e-4 after the 3 s to the end,
    // of the 5 cm move and the 3-4 mm deflections. The null space (one direction of the
    // 7-joint arm) has no stiffness and only the 5 N m s/rad joint damping against up to
    // 16 kg m^2 of armature: its slow drift keeps the point a few um off the static balance
    // (2e-5 m on the move and 0.2 % on the deflections when measured). 0.1 mm and 1 % (40 um)
    // hold that with a margin, where a wrong stiffness or an uncompensated gravity would miss
    // by the deflection itself.
    assert!(
        (reached - dx).amax() < 1e-4,
        "target not reached: {reached:?}"
    );
    assert!(err < 0.01, "deflection off by {err} relative");
    // The rotational spring holds the flange's orientation: K_r e_R = 0 at rest (1e-3 rad
    // is what the residual transient leaves; an unheld orientation drifts by 1e-2 rad).
    assert!(
        tilt_before < 1e-3 && tilt_after < 1e-3,
        "orientation changed"
    );
}

/// The default PD gains scale with each joint's inertia at `q0`: `K_p,i = (M_ii(q0) + B_i)
/// w^2`, with the motor's `B_i` counted once (the rigid model carries it as armature; it was
/// counted twice, 1.9x the stiffness on joint 1). Read off the first held torque: started at
/// rest `e0` off `q0`, the arm accelerates by `M^-1 K_p e0` over the first 1 ms, before the
/// damping or the gravity's change act.
#[test]
fn pd_gains_scale_with_the_joint_inertia_once() {
    let q0 = v(BENT);
    let w = 10.0;
    let mut r = runner(&format!(
        "rigid = true\nfrictionless = true\nduration = 0.002\nq0 = {}\n\
         [controller]\nkind = \"pd_gravity\"\nomega = {w:?}\nzeta = 0.9\n",
        toml_list(&q0)
    ));
    let e0 = v([0.01, 0.01, -0.01, 0.01, 0.01, -0.01, 0.01]);
    r.sim.state = SimState::at_rest(q0 - e0);
    let model = r.sim.model.clone();
    let samples = r.collect();
    let mut ws = Workspace::<N>::new();
    let m0 = *dynamics::crba(&model, &mut ws, &q0);
    let m = *dynamics::crba(&model, &mut ws, &(q0 - e0));
    let qdd = samples[1].truth.state.qd / 1e-3;
    let kp = (m * qdd).component_div(&e0);
    let mut worst = 0.0f64;
    for i in 0..N {
        let expected = m0[(i, i)] * w * w;
        worst = worst.max((kp[i] / expected - 1.0).abs());
        println!(
            "joint {}: K_p {:.1}, (M_ii + B_i) w^2 {expected:.1}",
            i + 1,
            kp[i]
        );
    }
    // Within the first period the held torque is K_p e0 + g(q0 - e0); what moves it is the
    // change of g and of M over a displacement of qdd T^2 / 2 ~ 1e-6 rad, and the Coriolis
    // terms of qd ~ 1e-4 rad/s: 1e-3 relative bounds them, where B counted twice is 90 %.
    assert!(worst < 1e-3, "gains off by {worst} relative");
}

/// The Cartesian impedance's default damping is sized from the Cartesian inertia at `q0`,
/// `D_i = 2 zeta sqrt(K_i Lambda_ii)`: with only the link given, a 5 cm move in x settles on
/// the target without ringing. (The former fixed 80 N s/m left the 261 kg of the rigid LWR's
/// x axis at zeta = 0.06, a 2.6 s period that rang for seconds.)
#[test]
fn cartesian_impedance_defaults_are_damped() {
    let robot = lwr4();
    let flange = robot.link("lwr_flange").expect("flange").clone();
    let body = flange.body.expect("flange on a movable body");
    let point = flange.placement.trans;
    let q0 = v(BENT);
    let mut r = runner(&format!(
        "rigid = true\nfrictionless = true\nduration = 4.0\nq0 = {}\n\
         [controller]\nkind = \"cartesian_impedance\"\nlink = \"lwr_flange\"\nnull_damping = 5.0\n\
         [trajectory]\nkind = \"cartesian\"\npoints = [[0.1, 0.6, 0.05, 0.0, 0.0]]\n",
        toml_list(&q0)
    ));
    let model = r.sim.model.clone();
    let x0 = point_at(&model, &q0, body, &point);
    let samples = r.collect();
    let dx: Vec<(f64, f64)> = samples
        .iter()
        .map(|s| {
            (
                s.measured.t,
                point_at(&model, &s.truth.state.q, body, &point).x - x0.x,
            )
        })
        .collect();
    let overshoot = dx.iter().map(|p| p.1 - 0.05).fold(0.0, f64::max);
    let late = dx
        .iter()
        .filter(|p| p.0 >= 3.0)
        .map(|p| (p.1 - 0.05).abs())
        .fold(0.0, f64::max);
    println!("default damping: overshoot {overshoot:.2e} m, |error| after 3 s {late:.2e} m");
    // Per axis, zeta = 0.8 (the default) would overshoot a step by 1.5 %; the off-diagonal
    // terms of Lambda and the stiffness-free null space couple the axes, and the move
    // overshoots by 3.4 mm (6.7 %) and is 0.19 mm off after 3 s (measured; the 80 N s/m
    // default: 22.7 mm, 45 %, and 10.7 mm). The x axis (sqrt(1500 / 261) = 2.4 rad/s)
    // decays by exp(-zeta w t) = 1 % by then, 0.5 mm of the move. 10 % and 1 mm separate a
    // damped default from a ringing one.
    assert!(overshoot < 5e-3, "overshoot {overshoot} m");
    assert!(late < 1e-3, "still {late} m off after 3 s");
}

/// The default Cartesian damping is the same whatever the joint capacity `N` of the build
/// (the command line runs 16): a run of the 7-joint LWR in a 16-joint runner follows the
/// 7-joint one. (The capacity's unused joints had made `M` singular, and the defaults fell
/// back to a 1 kg guess.)
#[test]
fn cartesian_impedance_defaults_do_not_depend_on_the_capacity() {
    let body = format!(
        "rigid = true\nfrictionless = true\nduration = 1.0\nq0 = {}\n\
         [controller]\nkind = \"cartesian_impedance\"\nlink = \"lwr_flange\"\nnull_damping = 5.0\n\
         [trajectory]\nkind = \"cartesian\"\npoints = [[0.1, 0.6, 0.05, 0.0, 0.0]]\n",
        toml_list(&v(BENT))
    );
    let seven = runner(&body).collect();
    let dir = robots();
    let profile = dir.join("lwr4.profile.toml");
    let robot16 = Robot::<16>::from_urdf(dir.join("lwr4.urdf"), Some(profile.as_path()))
        .expect("the LWR in a 16-joint build");
    let sixteen = Runner::<16>::new(&scenario(&body), robot16, FILE)
        .unwrap_or_else(|e| panic!("runner: {e}"))
        .collect();
    assert_eq!(seven.len(), sixteen.len());
    let mut worst = 0.0f64;
    for (a, b) in seven.iter().zip(&sixteen) {
        for i in 0..N {
            worst = worst.max((a.truth.state.q[i] - b.truth.state.q[i]).abs());
        }
    }
    println!("7- vs 16-joint build: max |q_7 - q_16| = {worst:.1e} rad");
    // The same arithmetic up to the order of sums over the padded joints (zeros): rounding
    // only, 1e-12 rad; a different damping moves q by 1e-3 rad within the run.
    assert!(worst < 1e-12, "the builds differ by {worst} rad");
}

/// At a singular pose (the LWR stretched upright, q0 = 0, where the Cartesian inertia is
/// unbounded along z) and on an arm with fewer than six joints, the default damping stays
/// within what the 1 ms sampled loop can take: the arm moves 5 cm and settles, with no
/// blow-up. (Uncapped critical damping on `Lambda_ii` made the 2R arm diverge to 3e24 rad/s.)
#[test]
fn cartesian_impedance_defaults_are_stable_at_a_singularity() {
    let mut r = runner(
        "rigid = true\nfrictionless = true\nduration = 3.0\nq0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\
         [controller]\nkind = \"cartesian_impedance\"\nlink = \"lwr_flange\"\n\
         [trajectory]\nkind = \"cartesian\"\npoints = [[0.1, 0.6, 0.05, 0.0, 0.0]]\n",
    );
    let samples = r.collect();
    let peak = samples
        .iter()
        .map(|s| s.truth.state.qd.amax())
        .fold(0.0, f64::max);
    let last = samples.last().expect("samples");
    println!(
        "stretched LWR: peak |qd| {peak:.3} rad/s, final |qd| {:.1e} rad/s",
        last.truth.state.qd.amax()
    );
    // A 5 cm quintic move over 0.5 s of a 1.2 m arm asks for about 0.15 rad/s; an unstable
    // loop grows without bound (or to NaN).
    assert!(
        peak.is_finite() && peak < 1.0,
        "peak joint speed {peak} rad/s"
    );
    assert!(last.truth.state.qd.amax() < 1e-2, "not settled");

    let dir = robots();
    let robot = Robot::<N>::from_urdf(
        dir.join("planar_2r.urdf"),
        Some(dir.join("planar_2r.profile.toml").as_path()),
    )
    .expect("planar 2R");
    let tip = "tip";
    let text = format!(
        "name = \"planar\"\nrobot = \"../robots/planar_2r.urdf\"\nrigid = true\nfrictionless = true\n\
         duration = 3.0\nq0 = [0.3, 0.9]\n\
         [controller]\nkind = \"cartesian_impedance\"\nlink = \"{tip}\"\nnull_damping = 0.5\n\
         [trajectory]\nkind = \"cartesian\"\npoints = [[0.1, 0.6, 0.05, 0.0, 0.0]]\n"
    );
    let sc = Scenario::from_str_named(&text, FILE).unwrap_or_else(|e| panic!("{e}"));
    let samples = Runner::new(&sc, robot, FILE)
        .unwrap_or_else(|e| panic!("runner: {e}"))
        .collect();
    let peak = samples
        .iter()
        .map(|s| s.truth.state.qd.amax())
        .fold(0.0, f64::max);
    println!("planar 2R: peak |qd| {peak:.3} rad/s");
    assert!(
        peak.is_finite() && peak < 2.0,
        "planar 2R: peak joint speed {peak} rad/s"
    );
}

/// On flexible joints the Cartesian impedance acts on the motor side (Ott, Albu-Schaeffer):
/// its law on `(theta, theta_dot)` is the rigid law on the gravity-corrected motor position
/// `q_bar = theta - K_J^-1 g(q_bar)` and `theta_dot`, and it does not read the link side. At
/// rest `q_bar` is the link position `q`, so the two laws agree there whatever the measured
/// link side says; in closed loop the flexible LWR reaches the target with its link side.
#[test]
fn cartesian_impedance_on_flexible_joints_acts_on_the_motor_side() {
    use collisense_sim::{CartesianImpedance, Controller};
    let robot = lwr4();
    let flange = robot.link("lwr_flange").expect("flange").clone();
    let body = flange.body.expect("flange on a movable body");
    let point = flange.placement.trans;
    let k = JointParams::<N>::from_profile(&robot.profile_or_rigid()).stiffness;
    let model = robot.model.clone();
    let law = |flexible: Option<V>| CartesianImpedance::<N> {
        body,
        point,
        stiffness: Vec3::new(2000.0, 2000.0, 2000.0),
        damping: Vec3::new(300.0, 200.0, 200.0),
        rotational: (100.0, 10.0),
        rotation: Mat3::identity(),
        null_damping: 2.0,
        target: Box::new(|_| (Vec3::new(0.3, 0.1, 0.5), Vec3::zeros())),
        flexible,
        torque_feedback: (1.0, 0.0),
    };
    let mut ws = Workspace::<N>::new();
    let q = v(BENT);
    let g = *dynamics::gravity(&model, &mut ws, &q);
    let theta = q + g.component_div(&k);
    let theta_dot = v([0.1, -0.2, 0.3, 0.1, -0.1, 0.2, 0.3]);
    let desired = (q, V::zeros(), V::zeros());
    // The link side deliberately wrong: the flexible law must not read it.
    let flexible = law(Some(k)).torque(
        &model,
        &mut ws,
        0.0,
        &SimState {
            q: q + V::from_element(0.3),
            qd: V::from_element(9.0),
            theta,
            theta_dot,
        },
        &desired,
    );
    let rigid = law(None).torque(
        &model,
        &mut ws,
        0.0,
        &SimState {
            q,
            qd: theta_dot,
            theta,
            theta_dot,
        },
        &desired,
    );
    let diff = (flexible - rigid).amax() / rigid.amax();
    println!("flexible law vs rigid law at q_bar = q: {diff:.1e} relative");
    // Four fixed-point steps leave (|dg/dq| / K_J)^4 ~ 1e-8 of K_J^-1 g ~ 1e-3 rad in q_bar.
    assert!(diff < 1e-8, "the laws differ by {diff} relative");
    // With the LWR's joint torque feedback (s, D_s) the output u becomes
    // s u + (1 - s) tau_J - D_s tau_J_dot, tau_J and its rate from the measured sides (14).
    let link_side = SimState {
        q: q - V::from_element(1e-3),
        qd: theta_dot * 0.5,
        theta,
        theta_dot,
    };
    let u = law(Some(k)).torque(&model, &mut ws, 0.0, &link_side, &desired);
    let mut with_feedback = law(Some(k));
    with_feedback.torque_feedback = (4.0, 0.05);
    let fed = with_feedback.torque(&model, &mut ws, 0.0, &link_side, &desired);
    let tau_j = (theta - link_side.q).component_mul(&k);
    let tau_j_dot = (theta_dot - link_side.qd).component_mul(&k);
    let expected = u * 4.0 - tau_j * 3.0 - tau_j_dot * 0.05;
    let diff = (fed - expected).amax() / expected.amax();
    println!("torque feedback: {diff:.1e} relative");
    assert!(diff < 1e-12, "torque feedback off by {diff} relative");

    // Closed loop on the flexible arm: 4 cm in x, 2 cm in z over 0.5 s, held to 6 s.
    let mut r = runner(&format!(
        "frictionless = true\nduration = 6.0\nq0 = {}\n\
         [controller]\nkind = \"cartesian_impedance\"\nlink = \"lwr_flange\"\n\
         stiffness = [2000.0, 2000.0, 2000.0]\ndamping = [1400.0, 600.0, 600.0]\n\
         rotational = [150.0, 30.0]\nnull_damping = 5.0\n\
         [trajectory]\nkind = \"cartesian\"\npoints = [[0.1, 0.6, 0.04, 0.0, 0.02]]\n",
        toml_list(&q)
    ));
    let x0 = point_at(&r.sim.model.clone(), &q, body, &point);
    let model = r.sim.model.clone();
    let last = r.collect().pop().expect("samples");
    let reached = point_at(&model, &last.truth.state.q, body, &point) - x0;
    println!(
        "flexible closed loop: reached {:?}, final |qd| {:.1e}",
        reached.as_slice(),
        last.truth.state.qd.amax()
    );
    // At rest q_bar = q, so the link-side point sits on the target. The slowest mode is
    // still 0.12 mm off at 3 s and 0.6 um at 6 s (measured); 10 um leaves it room, where the
    // law on the uncorrected theta would leave the point off by J K_J^-1 g (about 1 mm).
    assert!(
        (reached - Vec3::new(0.04, 0.0, 0.02)).amax() < 1e-5,
        "target not reached: {reached:?}"
    );
}

// --- Reaction ----------------------------------------------------------------------------

/// The retract reflex (the `[reaction]` alternative to Fig. 15's stop): on detection the
/// robot moves the isolated link's origin `distance` (5 cm) along the contact force estimated
/// there (61), away from the obstacle: the contact ends and stays ended, and the link's origin
/// ends 5 cm along the estimate. The arm swings into a wall; the survey's thresholds
/// (0.05 tau_J,max, Sec. VII-E).
#[test]
fn retract_moves_the_link_away_along_the_estimated_force() {
    let mut r = runner(&wall_swing(SURVEY_THRESHOLDS, RETRACT));
    let samples = r.collect();
    let t_det = r.reaction_time.expect("the wall contact is detected");
    let first_contact = samples
        .iter()
        .find(|s| !s.truth.contacts.is_empty())
        .map(|s| s.measured.t)
        .expect("the arm hits the wall");
    let fired = samples
        .iter()
        .find(|s| (s.measured.t - t_det).abs() < 1e-9)
        .expect("the sample that fired");
    let iso = fired.outputs[0].isolation.expect("isolation on detection");
    let link = iso.link.body.expect("an isolated link");
    let f_hat = iso.wrench.expect("an estimated wrench").force;
    let f_true: Vec3 = fired.truth.contacts.iter().map(|c| c.force).sum();
    let cos = f_hat.dot(&f_true) / (f_hat.norm() * f_true.norm());
    let model = &r.sim.model;
    let start = point_at(model, &fired.truth.state.q, link, &Vec3::zeros());
    let last = samples.last().expect("samples");
    let moved = point_at(model, &last.truth.state.q, link, &Vec3::zeros()) - start;
    let last_contact = samples
        .iter()
        .rev()
        .find(|s| !s.truth.contacts.is_empty())
        .map(|s| s.measured.t)
        .unwrap_or(0.0);
    println!(
        "contact {first_contact:.3} s, detected {t_det:.3} s, isolated body {link}, F^ {:?}, \
         F {:?}, cos = {cos:.3}; moved {:?} ({:.4} m); last contact {last_contact:.3} s, \
         final |qd| {:.1e}",
        f_hat.as_slice(),
        f_true.as_slice(),
        moved.as_slice(),
        moved.norm(),
        last.truth.state.qd.amax()
    );
    assert!(t_det - first_contact < 0.01, "detected late");
    // The estimate points the way the wall pushes (the wall's normal, +x): the observer's
    // residual grows along J^T F while the contact builds up; cos > 0.9 (25 deg) allows the
    // minimum-norm wrench at a link that sees only 4 of the 7 joints.
    assert!(cos > 0.9, "estimated force direction off: cos = {cos}");
    // Away: no contact after the retraction has had 0.15 s (half its duration) to act.
    assert!(
        last_contact < t_det + 0.15,
        "still touching at {last_contact} s"
    );
    // Along the estimate, by the distance: the damped least squares (lambda^2 = 1e-4 against
    // J J^T eigenvalues > 0.04 m^2 here) shortens the step by < 0.3 %, and link 4's origin
    // can move in the x-z plane only on its circle about joint 2, at 3.6 deg from F^ here
    // (cos 0.998): the step along F^ is 0.95-1.02 of 5 cm and the link ends within 6 deg of
    // F^'s line (PD + gravity without friction ends exactly on its goal).
    let along = moved.dot(&f_hat) / f_hat.norm();
    let across = (moved - f_hat * (along / f_hat.norm())).norm();
    println!("along F^ {along:.4} m, across {across:.4} m");
    assert!(
        (0.95 * 0.05..=1.02 * 0.05).contains(&along),
        "moved {along} m along F^, planned 0.05 m"
    );
    assert!(across < 0.1 * along, "moved {across} m across F^");
    assert!(moved.dot(&f_true) > 0.0, "moved into the wall");
}

/// On a rigid robot with ideal sensors the monitors see the torque that acts: on every sample,
/// the detecting one included, the measured `tau_m` is the ground truth's joint torque (the
/// command held until the next sample). The reaction starts on the next sample: the runner
/// used to recompute the detecting sample's command after the monitors had stepped with it,
/// and the truth carried the previous sample's command.
#[test]
fn the_monitors_see_the_torque_that_acts_and_the_reaction_follows_the_detection() {
    let mut r = runner(&wall_swing(SURVEY_THRESHOLDS, RETRACT));
    let samples = r.collect();
    let t_det = r.reaction_time.expect("the wall contact is detected");
    for s in &samples {
        assert_eq!(s.truth.tau_j, s.measured.tau_m, "at {} s", s.measured.t);
    }
    let k = samples
        .iter()
        .position(|s| (s.measured.t - t_det).abs() < 1e-9)
        .expect("the sample that fired");
    // The retraction's quintic starts at the detection: the next sample's desired position
    // has left the swing's (this holds for either timing; the loop above is what tells them
    // apart).
    let swing = Quintic::<N> {
        q0: v([0.0, -0.3, 0.0, 0.0, 0.0, 0.0, 0.0]),
        q1: v([0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0]),
        t0: 0.0,
        duration: 1.5,
    };
    let on_swing =
        |s: &RunSample<N>| (s.measured.q_des - swing.sample(s.measured.t).0).amax() < 1e-12;
    assert!(
        on_swing(&samples[k]),
        "the detecting sample follows the swing"
    );
    assert!(
        !on_swing(&samples[k + 1]),
        "the reaction acts from the next sample"
    );
}

/// The retract reflex also works where the force cannot be estimated at the isolated link.
/// With 5 N m thresholds (any of 4-10 N m) the wall impact of [`wall_swing`] is detected at
/// its first sample with only joint 2 above threshold, so (58) isolates link 2, whose origin lies on the axes
/// of joints 1 and 2: its linear Jacobian is zero and so is the force estimated there. The
/// step along the force would be `dq = 0` (it was, and the arm stayed pressed on the wall
/// with 9 N); the step along `mu` moves the contact point with `J_c J_c^T F_ext`, away from
/// the wall, and the contact ends within the retraction's first half.
#[test]
fn retract_isolated_on_link_2_still_retracts() {
    let mut r = runner(&wall_swing("5.0", RETRACT));
    let samples = r.collect();
    let t_det = r.reaction_time.expect("detected");
    let fired = samples
        .iter()
        .find(|s| (s.measured.t - t_det).abs() < 1e-9)
        .expect("the sample that fired");
    let iso = fired.outputs[0].isolation.expect("isolation");
    println!(
        "detected {t_det:.3} s, isolated body {:?}, F^ {:?}",
        iso.link.body,
        iso.wrench.map(|w| w.force)
    );
    assert_eq!(iso.link.body, Some(1), "this case isolates link 2 (body 1)");
    // The step is scaled to the farthest point: the contact point, on a link beyond the
    // isolated one, moves away by at most the 5 cm distance (plus what the PD's tracking
    // error adds, 1 % here) and by most of it (link 7 carries the farthest shape).
    let model = r.sim.model.clone();
    let last = samples.last().expect("samples");
    let mut moved_max = 0.0f64;
    for c in &fired.truth.contacts {
        let before = point_at(&model, &fired.truth.state.q, c.body, &c.point_local);
        let after = point_at(&model, &last.truth.state.q, c.body, &c.point_local);
        let moved = after - before;
        println!(
            "contact on body {}: moved {:.4} m, {:.4} m along the wall's push",
            c.body,
            moved.norm(),
            moved.dot(&c.force) / c.force.norm()
        );
        assert!(moved.dot(&c.force) > 0.0, "moved into the wall");
        moved_max = moved_max.max(moved.norm());
    }
    assert!(
        (0.8 * 0.05..=1.01 * 0.05).contains(&moved_max),
        "the contact point moved {moved_max} m on a 5 cm retraction"
    );
    let last_contact = samples
        .iter()
        .rev()
        .find(|s| !s.truth.contacts.is_empty())
        .map_or(0.0, |s| s.measured.t);
    println!("last contact {last_contact:.3} s");
    assert!(
        last_contact < t_det + 0.15,
        "still touching at {last_contact} s"
    );
    let last = samples.last().expect("samples");
    assert!(
        last.truth.contacts.is_empty(),
        "still pressing the wall with {:?} N at the end",
        last.truth
            .contacts
            .iter()
            .map(|c| c.force.norm())
            .collect::<Vec<_>>()
    );
}

/// The survey's thresholds (Sec. VII-E): 0.05 tau_J,max per joint.
const SURVEY_THRESHOLDS: &str = "{ fraction_of_torque_limit = 0.05 }";

/// A 5 cm retraction over 0.3 s on the first detection of the monitor `momentum`.
const RETRACT: &str =
    "[reaction]\nkind = \"retract\"\nmonitor = \"momentum\"\ndistance = 0.05\nduration = 0.3\n";

/// The arm swinging joint 2 (upright, from -0.3 to 0.5 rad over 1.5 s, PD + gravity, rigid
/// and frictionless, ideal sensors) into a wall whose face is the plane x = -0.3 m, with a link
/// momentum observer (K_O = 50, the given thresholds, isolation on), and `extra` appended.
fn wall_swing(thresholds: &str, extra: &str) -> String {
    format!(
        "rigid = true\nfrictionless = true\nduration = 1.6\n\
         q0 = [0.0, -0.3, 0.0, 0.0, 0.0, 0.0, 0.0]\n\
         [controller]\nkind = \"pd_gravity\"\nomega = 30.0\nzeta = 0.9\n\
         [trajectory]\nkind = \"quintic\"\nq1 = [0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0]\nt0 = 0.0\nduration = 1.5\n\
         [[obstacles]]\nkind = \"wall\"\nposition = [{WALL_X}, 0.0, 0.9]\nhalf_extents = [0.02, 0.5, 0.5]\n\
         [[monitor]]\nname = \"momentum\"\nmethod = \"momentum_observer\"\ntorque = \"joint\"\n\
         gain = 50.0\nthresholds = {thresholds}\nisolation = true\n{extra}"
    )
}

/// Centre of the [`wall_swing`] wall (its face at x = -0.30 m).
const WALL_X: f64 = -0.32;

// --- Trajectories ------------------------------------------------------------------------

/// The rest-to-rest quintic (Sec. VII-E) starts at `q0` and ends at `q1` with zero velocity
/// and acceleration at both ends, holds outside `[t0, t0 + T]`, peaks at `1.875 |dq| / T`
/// mid-way, and its velocity and acceleration are the derivatives of its position.
#[test]
fn quintic_is_rest_to_rest() {
    let q = Quintic::<N> {
        q0: v(BENT),
        q1: v(BENT) + v([0.6, 1.0, -0.5, 0.8, 0.7, -0.6, 0.9]),
        t0: 0.3,
        duration: 1.7,
    };
    let end = q.t0 + q.duration;
    let exact = |a: &V, b: &V| (a - b).amax();
    for (t, goal) in [(q.t0, q.q0), (end, q.q1), (0.0, q.q0), (end + 1.0, q.q1)] {
        let (p, pd, pdd) = q.sample(t);
        // Endpoints to rounding (|q| ~ 2 rad: 1e-15 is a few ulp).
        assert!(exact(&p, &goal) < 1e-15, "q({t}) = {p:?}");
        assert!(pd.amax() < 1e-15 && pdd.amax() < 1e-15, "moving at {t}");
    }
    // Mid-way: half the move at the peak speed 1.875 |dq| / T and zero acceleration.
    let (p, pd, pdd) = q.sample(q.t0 + 0.5 * q.duration);
    assert!(exact(&p, &((q.q0 + q.q1) * 0.5)) < 1e-15);
    assert!(exact(&pd.abs(), &q.peak_speed()) < 1e-14);
    assert!(pdd.amax() < 1e-13);
    assert_derivatives_consistent(&q, q.t0 + 0.01, end - 0.01);
}

/// `Waypoints::new` refuses what the sampler could only guess at: no point (it used to hold
/// q = 0), a nan, times that do not increase, a blend longer than a segment.
#[test]
fn waypoints_new_checks_its_points() {
    let p = v(BENT);
    assert_eq!(
        Waypoints::<N>::new(vec![], 0.0).unwrap_err(),
        WaypointsError::Empty
    );
    let mut nan = p;
    nan[3] = f64::NAN;
    assert_eq!(
        Waypoints::new(vec![(0.0, p), (1.0, nan)], 0.0).unwrap_err(),
        WaypointsError::NotFinite { index: 1 }
    );
    let e = Waypoints::new(vec![(0.0, p), (1.0, p), (1.0, p)], 0.0).unwrap_err();
    assert_eq!(e, WaypointsError::TimesNotIncreasing { index: 2 });
    assert_eq!(e.to_string(), "waypoint 2: times must increase");
    assert_eq!(
        Waypoints::new(vec![(0.0, p), (0.5, p), (2.0, p)], 0.6).unwrap_err(),
        WaypointsError::Blend { shortest: 0.5 }
    );
    assert!(Waypoints::new(vec![(0.0, p), (0.5, p)], f64::NAN).is_err());
    let w = Waypoints::new(vec![(0.0, p), (0.5, p)], 0.5).expect("a blend of one segment");
    assert_eq!(w.sample(3.0).0, p);
    assert!(
        Waypoints::new(vec![(2.0, p)], 0.0).is_ok(),
        "one point: held"
    );
}

/// Waypoints pass through every point at its time, at rest there (each segment a
/// rest-to-rest quintic), hold the first point before it and the last after it, and are
/// continuous. Through a scenario as well: the desired position streamed at the waypoint
/// sample times is the waypoint itself.
#[test]
fn waypoints_pass_through_their_points() {
    let pts = vec![
        (0.0, v(BENT)),
        (0.4, v([0.3, 0.6, 0.0, -1.0, 0.2, 0.6, 0.0])),
        (1.0, v([0.3, 0.8, -0.4, -1.0, 0.2, 0.4, 0.5])),
        (1.3, v([-0.2, 0.7, 0.0, -1.4, 0.0, 0.7, 0.0])),
    ];
    let w = Waypoints::<N> {
        points: pts.clone(),
        blend: 0.0,
    };
    for (t, p) in &pts {
        let (q, qd, qdd) = w.sample(*t);
        assert!((q - p).amax() < 1e-15, "q({t}) = {q:?}, waypoint {p:?}");
        assert!(
            qd.amax() < 1e-14 && qdd.amax() < 1e-12,
            "not at rest at {t}"
        );
    }
    assert_eq!(w.sample(-1.0).0, pts[0].1);
    assert_eq!(w.sample(5.0), (pts[3].1, V::zeros(), V::zeros()));
    // Continuous across the joins: at rest there, each quintic moves by 10 |dq| (h / T)^3
    // within h = 1e-5 s of its ends (< 1e-12 rad here); taking the wrong segment would jump
    // by the waypoint spacing (0.2-0.5 rad).
    for (t, _) in &pts[1..3] {
        let jump = (w.sample(t - 1e-5).0 - w.sample(t + 1e-5).0).amax();
        assert!(jump < 1e-8, "jump {jump} at {t}");
    }
    for seg in pts.windows(2) {
        assert_derivatives_consistent(&w, seg[0].0 + 0.01, seg[1].0 - 0.01);
    }
    // The same waypoints from a scenario (the runner adds q0 at t = 0).
    let points: Vec<String> = pts[1..]
        .iter()
        .map(|(t, q)| {
            let mut row = vec![format!("{t:?}")];
            row.extend(q.iter().map(|x| format!("{x:?}")));
            format!("[{}]", row.join(", "))
        })
        .collect();
    let mut r = runner(&format!(
        "rigid = true\nfrictionless = true\nduration = 1.4\nq0 = {}\n\
         [controller]\nkind = \"pd_gravity\"\n\
         [trajectory]\nkind = \"waypoints\"\npoints = [{}]\n",
        toml_list(&pts[0].1),
        points.join(", ")
    ));
    let samples = r.collect();
    for (t, p) in &pts {
        let s = samples
            .iter()
            .find(|s| (s.measured.t - t).abs() < 1e-9)
            .expect("a sample at the waypoint time");
        assert!(
            (s.measured.q_des - p).amax() < 1e-15,
            "scenario q_d({t}) = {:?}",
            s.measured.q_des
        );
        assert!(s.measured.qd_des.amax() < 1e-14, "scenario at rest at {t}");
    }
}

/// The per-joint sinusoid starts at `q0` at t = 0 and its velocity and acceleration are the
/// derivatives of its position.
#[test]
fn sinusoid_starts_at_q0_with_consistent_derivatives() {
    let s = Sinusoid::<N> {
        q0: v(BENT),
        amplitude: v([0.3, 0.2, 0.4, 0.25, 0.5, 0.3, 0.6]),
        omega: v([1.0, 2.0, 3.0, 1.5, 2.5, 4.0, 5.0]),
        phase: v([0.0, 0.5, 1.0, -0.7, 2.0, 0.1, -1.2]),
    };
    assert!((s.sample(0.0).0 - s.q0).amax() < 1e-15);
    assert_derivatives_consistent(&s, 0.0, 3.0);
}

/// Waypoints with a blend: constant joint velocity `(q_k+1 - q_k) / (t_k+1 - t_k)` along
/// each segment, the straight path delayed by `b/2` there, each velocity change inside the
/// `b` seconds after its waypoint and monotone between the two velocities, never at rest on
/// the way, at rest on the last point from `t_last + b`, and `(q, qd, qdd)` consistent and
/// continuous throughout (blend edges included).
#[test]
fn blended_waypoints_keep_moving_at_constant_velocity() {
    let b = 0.3;
    let pts = vec![
        (0.0, v(BENT)),
        (1.0, v([0.2, 0.7, 0.1, -1.0, 0.2, 0.6, 0.3])),
        (2.0, v([0.3, 0.9, 0.1, -0.8, 0.4, 0.5, 0.7])),
        (2.5, v([0.2, 1.0, 0.0, -0.8, 0.5, 0.5, 0.9])),
    ];
    let w = Waypoints::<N> {
        points: pts.clone(),
        blend: b,
    };
    let vel = |k: usize| (pts[k + 1].1 - pts[k].1) / (pts[k + 1].0 - pts[k].0);
    for k in 0..3 {
        let (ta, tb) = (pts[k].0 + b, pts[k + 1].0);
        for u in [0.0, 0.3, 0.7, 1.0] {
            let t = ta + u * (tb - ta);
            let (q, qd, qdd) = w.sample(t);
            let straight = pts[k].1 + vel(k) * (t - pts[k].0 - 0.5 * b);
            assert!(
                (qd - vel(k)).amax() < 1e-14,
                "segment {k} at {t}: qd {qd:?}"
            );
            assert!(qdd.amax() < 1e-14, "segment {k} at {t}: qdd {qdd:?}");
            assert!(
                (q - straight).amax() < 1e-14,
                "segment {k} off the line at {t}"
            );
        }
    }
    // Inside each blend the velocity moves monotonically from the one before to the one after.
    for (k, (tk, _)) in pts.iter().enumerate() {
        let before = if k == 0 { V::zeros() } else { vel(k - 1) };
        let after = if k == 3 { V::zeros() } else { vel(k) };
        let mut prev = before;
        for j in 0..=100 {
            let qd = w.sample(tk + b * j as f64 / 100.0).1;
            for i in 0..N {
                let (lo, hi) = (before[i].min(after[i]), before[i].max(after[i]));
                assert!(
                    qd[i] >= lo - 1e-14 && qd[i] <= hi + 1e-14,
                    "blend {k} joint {i}"
                );
                assert!(
                    (qd[i] - prev[i]) * (after[i] - before[i]) >= -1e-14,
                    "not monotone"
                );
            }
            prev = qd;
        }
        assert!((prev - after).amax() < 1e-14);
    }
    // At rest on the last point from t_last + b; before the first point, at q0.
    let end = w.sample(2.5 + b);
    assert!((end.0 - pts[3].1).amax() < 1e-14 && end.1.amax() < 1e-14);
    assert_eq!(w.sample(9.0), (pts[3].1, V::zeros(), V::zeros()));
    assert_eq!(w.sample(-1.0), (pts[0].1, V::zeros(), V::zeros()));
    assert_derivatives_consistent(&w, 0.0, 2.5 + b);
    // Continuous across the blend edges (a wrong segment or offset would jump by ~0.1 rad).
    for (t, _) in &pts {
        for edge in [*t, *t + b] {
            let (a, c) = (w.sample(edge - 1e-9), w.sample(edge + 1e-9));
            assert!(
                (a.0 - c.0).amax() < 1e-8 && (a.1 - c.1).amax() < 1e-6,
                "jump at {edge}"
            );
        }
    }
}

/// Central differences of `q` and `qd` over `[a, b]` against `qd` and `qdd`. With h = 1e-5 s
/// the truncation error is `h^2 / 6` times the next derivative (at most 1.1e3 rad/s^3 and
/// 2.2e4 rad/s^4, on the 0.3 s waypoint segment): < 4e-7; rounding adds `eps |q| / h`
/// ~ 1e-10. 1e-6 then separates a consistent triple from a wrong factor anywhere.
fn assert_derivatives_consistent(tr: &dyn Trajectory<N>, a: f64, b: f64) {
    let h = 1e-5;
    for k in 0..=50 {
        let t = a + (b - a) * k as f64 / 50.0;
        let (p0, v0, _) = tr.sample(t - h);
        let (_, vm, am) = tr.sample(t);
        let (p1, v1, _) = tr.sample(t + h);
        let dv = ((p1 - p0) / (2.0 * h) - vm).amax();
        let da = ((v1 - v0) / (2.0 * h) - am).amax();
        assert!(dv < 1e-6, "qd off by {dv} at {t}");
        assert!(da < 1e-6 * (1.0 + am.amax()), "qdd off by {da} at {t}");
    }
}

// --- Friction ----------------------------------------------------------------------------

/// The Stribeck-viscous friction law `tau_F(v) = (F_c + F_s exp(-(v/v_s)^2)) sgn(v) + F_v v`:
/// the level is `F_c + F_s` at rest, `F_c + F_s / e` at `v_s`, falls monotonically to `F_c`,
/// and is even in `v`. Simulated on the LWR's joint 1 (vertical axis, the other joints held
/// by stiction), a constant torque below the breakaway `F_c + F_s` does not move the joint,
/// one above it does, and the joint then slides at the velocity where the drive balances
/// the whole law, Stribeck term included.
#[test]
fn stribeck_viscous_friction_curve() {
    let f = FrictionModel {
        coulomb: 2.0,
        viscous: 5.0,
        stribeck_torque: 1.0,
        stribeck_velocity: 0.5,
    };
    assert_eq!(f.level(0.0), 3.0);
    assert!((f.level(0.5) - (2.0 + (-1.0f64).exp())).abs() < 1e-15);
    assert!((f.level(50.0) - 2.0).abs() < 1e-15);
    let mut prev = f.level(0.0);
    for k in 1..=100 {
        let v = 0.02 * k as f64;
        assert_eq!(f.level(v), f.level(-v));
        assert!(f.level(v) < prev, "not decreasing at {v}");
        prev = f.level(v);
    }
    assert!(FrictionModel::coulomb(0.5).level(1.0) == 0.5);

    let robot = lwr4();
    let q0 = v([0.0, 0.7, 0.0, -1.2, 0.0, 0.8, 0.0]);
    // Gravity held by the motors (joint 1's axis is vertical: gravity and M do not depend on
    // q_1), plus `tau1` on joint 1. Returns the final (q, qd) and qd 0.5 s before the end.
    let drive = |tau1: f64| {
        let mut tau = *dynamics::gravity(&robot.model, &mut Workspace::<N>::new(), &q0);
        tau[0] += tau1;
        tau
    };
    let run = |tau1: f64, dt: f64, seconds: f64| -> (V, V, V) {
        let mut params = JointParams::<N>::rigid();
        params.link_friction[0] = f;
        for i in 1..N {
            params.link_friction[i] = FrictionModel::coulomb(1e6);
        }
        let mut sim = Simulator::new(robot.model.clone(), params, q0);
        let tau = drive(tau1);
        let steps = (seconds / dt).round() as usize;
        let mut earlier = V::zeros();
        for k in 0..steps {
            if k == steps - (0.5 / dt).round() as usize {
                earlier = sim.state.qd;
            }
            sim.step(dt, &tau, &mut collisense_sim::robot::no_load);
        }
        (sim.state.q, sim.state.qd, earlier)
    };
    // 2.9 N m < F_c + F_s = 3 N m: stiction holds it exactly.
    let (q, qd, _) = run(2.9, 1e-3, 0.5);
    assert_eq!(q, q0, "moved below the breakaway torque");
    assert_eq!(qd, V::zeros());
    // 4.5 N m: slides; steady where 2 + exp(-(v/0.5)^2) + 5 v = 4.5.
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f.level(mid) + f.viscous * mid < 4.5 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let v_star = 0.5 * (lo + hi);
    let h = 1e-4;
    let (_, qd, qd_earlier) = run(4.5, h, 5.0);
    // The simulator takes the Stribeck level at its estimate of the velocity before the
    // step's friction, v* = v_after + h tau_carried,1 / M_11 (robot.rs: the RK4 stages carry
    // the last step's friction torque, the estimate adds it back along the diagonal). In
    // steady sliding v_after is the sliding velocity and the carried torque the friction
    // itself, 4.5 N m against the drive, so v* exceeds the sliding velocity by h 4.5 / M_11
    // (2.8e-4 rad/s at h = 1e-4 s; M_11 = 1.58 kg m^2).
    // The level is then low by |dF_s/dv| h 4.5 / M_11, and the velocity high by that over
    // the law's slope: a first-order error, 1.5e-4 rad/s here. (With the whole friction as
    // an impulse after friction-free stages, v* exceeded it by h a_free, a_free = (M^-1
    // tau)_1 = 17 rad/s^2 with the light joints 3, 5 and 7 near joint 1's axis: 8.8e-4.)
    let m11 = dynamics::crba(&robot.model, &mut Workspace::<N>::new(), &q0)[(0, 0)];
    let stribeck_slope = 2.0 * v_star / 0.25 * (-(v_star / 0.5f64).powi(2)).exp();
    let law_slope = f.viscous - stribeck_slope;
    let predicted = stribeck_slope * h * (4.5 / m11) / law_slope;
    println!(
        "steady sliding {:.7} rad/s, law {v_star:.7} rad/s (Coulomb + viscous alone: 0.5): \
         off by {:.3e}, first-order prediction {predicted:.3e} (M_11 {m11:.3} kg m^2)",
        qd[0],
        qd[0] - v_star,
    );
    // Steady: the transient from rest (time constant M_11 / 3.3 = 0.48 s) is down to
    // exp(-10.4) of 0.39 rad/s, 1e-5 rad/s, after 5 s; the last 0.5 s show it.
    assert!((qd[0] - qd_earlier[0]).abs() < 2e-5, "not steady yet");
    // The departure from the law is the predicted first-order one, to its own second order
    // and the coupling of the held joints, whose stuck holds are carried too: 10 %.
    assert!(
        ((qd[0] - v_star) - predicted).abs() < 0.1 * predicted,
        "slides at {} rad/s, the law says {v_star} + {predicted}",
        qd[0]
    );
    // And the Stribeck term shows: without it the joint would slide at 0.5 rad/s.
    assert!((qd[0] - 0.5).abs() > 0.05);
    for i in 1..N {
        assert_eq!(qd[i], 0.0, "held joint {} moved", i + 1);
    }
}

// --- Obstacles and contacts --------------------------------------------------------------

/// A wall (static box) pushes back along its face normal with the compliant contact law
/// `f_n = max(0, K delta + D delta_dot)`: the flange's end cap pressed 2 mm into it, at rest,
/// moving into it and moving out of it, with `tau_ext = J_c^T f` (eq. (6) of Haddadin et al.
/// 2017). The wall does not move.
#[test]
fn wall_pushes_back_along_its_normal() {
    let robot = lwr4();
    let q = v(BENT);
    let flange = body_of(&robot, "lwr_flange");
    let mut ws = Workspace::<N>::new();
    dynamics::forward_kinematics(&robot.model, &mut ws, &q);
    let pose = ws.body_poses()[flange];
    // The flange's collision capsule: radius 0.045 m along the body's z, its segment from
    // 0.078 to 0.138 m; the end cap's centre, and the world axis closest to the capsule's axis.
    let (radius, cap) = (0.045, pose.act_point(&Vec3::new(0.0, 0.0, 0.138)));
    let axis = pose.rot * Vec3::z();
    let n = [
        Vec3::x(),
        Vec3::y(),
        Vec3::z(),
        -Vec3::x(),
        -Vec3::y(),
        -Vec3::z(),
    ]
    .into_iter()
    .max_by(|a, b| a.dot(&axis).total_cmp(&b.dot(&axis)))
    .expect("six directions");
    // The cap's extreme point along n is `cap + r n`: a face 2 mm short of it.
    let (depth, half) = (2e-3, Vec3::new(0.05, 0.05, 0.05) - n.abs() * 0.04);
    let wall_centre = cap + n * (radius - depth + n.abs().dot(&half));
    let wall = Obstacle::wall(wall_centre, Mat3::identity(), half);
    let (k, d) = (wall.stiffness, wall.damping);
    let mut world = ContactWorld::new(&robot);
    world.add(wall);
    // A joint velocity that moves the cap's extreme point along n at 0.1 m/s (least squares).
    let tip = pose.inv_act_point(&(cap + n * radius));
    let jac = *dynamics::jacobian(&robot.model, &mut ws, &q, flange, &tip).expect("J");
    let jl = jac.fixed_rows::<3>(0).into_owned();
    let qd_in = jl.transpose() * (jl * jl.transpose()).try_inverse().expect("J J^T") * (n * 0.1);
    for (qd, rate) in [
        (V::zeros(), 0.0),
        (qd_in, 0.1),
        (-qd_in, -0.1),
        (-qd_in * 20.0, -2.0),
    ] {
        let x = SimState {
            qd,
            ..SimState::at_rest(q)
        };
        let tau = world.evaluate(&robot.model, &mut ws, &x);
        let contacts = world.contacts.clone();
        assert_eq!(
            contacts.len(),
            1,
            "one contact, on the flange: {contacts:?}"
        );
        let c = contacts[0];
        assert_eq!((c.obstacle, c.body), (0, flange));
        // Separating at 2 m/s, faster than K delta / D = 1 m/s: no pull (max(0, ...)).
        let fn_expected = (k * depth + d * rate).max(0.0);
        println!(
            "n {:?}, rate {rate} m/s: depth {:.6e} m, force {:?} N, expected {fn_expected} N along -n",
            n.as_slice(),
            c.depth,
            c.force.as_slice()
        );
        // A sphere cap against a box face: parry's depth and normal are exact to rounding.
        // The contact point (mid-way between the surfaces, on the line through the cap's
        // centre along n) moves along n at the tip's normal speed, up to parry's iterative
        // contact point (3e-9 relative on D delta_dot when measured): 1e-6 of K delta + D
        // |delta_dot|.
        assert!((c.depth - depth).abs() < 1e-12, "depth {}", c.depth);
        assert!(
            (c.force + n * fn_expected).norm() < 1e-6 * (k * depth + d * rate.abs()),
            "force {:?}",
            c.force
        );
        let j_tau = sum_jt_f(&robot.model, &q, &[c]);
        assert!(
            (tau - j_tau).amax() < 1e-12 * (1.0 + tau.amax()),
            "tau_ext != J^T f"
        );
    }
    world.advance(1e-3);
    assert_eq!(world.obstacles[0].position, wall_centre, "a wall is static");
    assert_eq!(world.obstacles[0].velocity, Vec3::zeros());
}

/// A hand held out on an arm spring (`kind = "hand"`): pressed by the arm at rest, it gives
/// way until its spring carries the contact force, `k_arm (p_anchor - p) = F_robot`, and the
/// contact law `|F| = K delta` holds at rest. Here the hand is put overlapping the flange's
/// end cap by 1.5 cm while PD + gravity holds the arm.
#[test]
fn hand_gives_way_until_its_arm_spring_carries_the_push() {
    let robot = lwr4();
    let flange = body_of(&robot, "lwr_flange");
    let q0 = v(BENT);
    // The hand's centre on the flange axis, 3 cm beyond the flange face: the flange
    // capsule's cap (0.045 m) and the hand (0.05 m) overlap by 1.5 cm at the start, less
    // after the arm spring gives.
    let tip = point_at(
        &robot.model,
        &q0,
        flange,
        &Vec3::new(0.0, 0.0, 0.078 + 0.06 + 0.03),
    );
    let mut r = runner(&format!(
        "rigid = true\nfrictionless = true\nduration = 1.5\nq0 = {}\n\
         [controller]\nkind = \"pd_gravity\"\nomega = 30.0\nzeta = 1.0\n\
         [[obstacles]]\nkind = \"hand\"\nposition = [{}, {}, {}]\nanchor = [3000.0, 120.0]\n",
        toml_list(&q0),
        tip.x,
        tip.y,
        tip.z
    ));
    let samples = r.collect();
    let last = samples.last().expect("samples");
    let hand = &r.world().obstacles[0];
    let (k_contact, pos, vel) = (hand.stiffness, hand.position, hand.velocity);
    let f: Vec3 = last.truth.contacts.iter().map(|c| c.force).sum();
    let depth = last
        .truth
        .contacts
        .iter()
        .map(|c| c.depth)
        .fold(0.0, f64::max);
    let spring = (tip - pos) * 3000.0;
    println!(
        "hand moved {:?} m at {:.1e} m/s; contact force {:?} N, arm spring {:?} N, depth {depth:.3e} m (|F|/K {:.3e})",
        (pos - tip).as_slice(),
        vel.norm(),
        f.as_slice(),
        spring.as_slice(),
        f.norm() / k_contact
    );
    assert!(!last.truth.contacts.is_empty(), "still pressed");
    assert!(
        last.truth
            .contacts
            .iter()
            .all(|c| c.obstacle == 0 && c.body == flange),
        "the hand touches the flange only"
    );
    // Quasi-static after 1.5 s (hand: 0.6 kg on the 3000 N/m arm spring and the 2e4 N/m
    // contact, damped by 120 + 30 N s/m, a decay rate of about 125 1/s; the arm's PD settles
    // at 30 rad/s): the residual imbalance, the hand's m a, is far below 1e-4 of the push
    // (5e-8 measured), while a wrong arm stiffness or a missing contact force would miss by
    // the push itself.
    assert!(vel.norm() < 1e-4, "the hand still moves");
    assert!(
        (spring - f).norm() < 1e-4 * f.norm(),
        "spring {spring:?} vs push {f:?}"
    );
    // At rest the contact damping has nothing to act on: |F| = K delta.
    assert!((depth - f.norm() / k_contact).abs() < 1e-4 * depth);
    // The hand really gave way: the stiff PD holds the flange, so the hand is pushed out
    // until its arm spring carries the push (5 cm for 160 N).
    assert!((pos - tip).norm() > 1e-2);
}

/// A payload hanging from a link on a rope (`kind = "payload"`, Fig. 17's unknown mass):
/// at rest the rope pulls the link down with the payload's weight `m g`, and `tau_ext` is the
/// change of the gravity torque that the same point mass on the body would cause,
/// `tau_ext = -(g_with(q) - g(q)) = J^T m g` (one algorithm against another: the Jacobian
/// against the recursive gravity of a model with the mass added).
/// A payload's `stiffness` and `damping` are its rope's (they used to set an unused contact
/// law and leave the rope at 2e4 N/m, 80 N s/m), and the rope starts stretched by `m g / k`.
#[test]
fn a_payload_rope_takes_the_stiffness_and_damping_given() {
    let q0 = v(BENT);
    let mut r = runner(&format!(
        "rigid = true\nfrictionless = true\nduration = 0.01\nq0 = {}\n\
         [controller]\nkind = \"pd_gravity\"\nomega = 30.0\nzeta = 1.0\n\
         [trajectory]\nkind = \"hold\"\n\
         [[obstacles]]\nkind = \"payload\"\nlink = \"lwr_flange\"\nmass = 2.0\nstiffness = 5000.0\ndamping = 7.0\n",
        toml_list(&q0),
    ));
    let o = &r.world().obstacles[0];
    match o.motion {
        collisense_sim::contact::Motion::Hanging {
            stiffness, damping, ..
        } => assert_eq!((stiffness, damping), (5000.0, 7.0)),
        ref m => panic!("not hanging: {m:?}"),
    }
    let weight = *r.sim.model.gravity() * 2.0;
    let samples = r.collect();
    let c = samples[0].truth.contacts[0];
    assert!((c.force - weight).norm() < 1e-9, "rope force {:?}", c.force);
}

#[test]
fn hanging_payload_pulls_with_its_weight() {
    let robot = lwr4();
    let flange = robot.link("lwr_flange").expect("flange").clone();
    let body = flange.body.expect("movable");
    let mass = 1.7;
    let local = [0.0, 0.0, 0.05];
    let point = flange.placement.act_point(&Vec3::from(local));
    let q0 = v(BENT);
    let mut r = runner(&format!(
        "rigid = true\nfrictionless = true\nduration = 1.2\nq0 = {}\n\
         [controller]\nkind = \"pd_gravity\"\nomega = 30.0\nzeta = 1.0\n\
         [trajectory]\nkind = \"quintic\"\nq1 = {}\nt0 = 0.0\nduration = 0.6\n\
         [[obstacles]]\nkind = \"payload\"\nlink = \"lwr_flange\"\npoint = [{}, {}, {}]\nmass = {mass}\n",
        toml_list(&q0),
        toml_list(&(q0 + v([0.3, -0.2, 0.0, 0.2, 0.0, 0.0, 0.0]))),
        local[0],
        local[1],
        local[2]
    ));
    let model = r.sim.model.clone();
    let gravity = *model.gravity();
    let weight = gravity * mass;
    let with_mass = model
        .with_inertia(
            body,
            *model.inertia(body) + Inertia::from_com(mass, point, Mat3::zeros()),
        )
        .expect("add the point mass");
    let samples = r.collect();
    let mut ws = Workspace::<N>::new();
    for s in [&samples[0], samples.last().expect("samples")] {
        let q = s.truth.state.q;
        assert_eq!(s.truth.contacts.len(), 1, "the rope is one attachment");
        let c = s.truth.contacts[0];
        assert_eq!((c.body, c.depth), (body, 0.0));
        assert!((c.point_local - point).norm() < 1e-15);
        let dg =
            *dynamics::gravity(&with_mass, &mut ws, &q) - *dynamics::gravity(&model, &mut ws, &q);
        println!(
            "t = {:.1} s: rope force {:?} N (m g = {:?}), |tau_ext + dg| = {:.2e} N m",
            s.measured.t,
            c.force.as_slice(),
            weight.as_slice(),
            (s.truth.tau_ext + dg).amax()
        );
        // At t = 0 the rope starts stretched by exactly m g / k: the weight to rounding. At
        // the end, 0.6 s after the 0.6 s move, the payload's bounce on the rope (2e4 N/m,
        // 80 N s/m: a rate of 80 / (2 m) = 24 1/s) has decayed to exp(-14) of the ~ 2 N
        // swing; with the arm's own settling 2e-5 N was measured: 1e-3 N, against the 17 N
        // weight.
        let tol = if s.measured.t == 0.0 { 1e-9 } else { 1e-3 };
        assert!((c.force - weight).norm() < tol, "rope force {:?}", c.force);
        assert!(
            (s.truth.tau_ext + dg).amax() < tol * 2.0,
            "tau_ext {:?} vs -dg {:?}",
            s.truth.tau_ext,
            -dg
        );
    }
}

/// Two obstacles touching two different links at once (a hand at the side of link 4, another
/// at the side of the flange, each held by a stiff arm spring): both contacts appear in the
/// ground truth at every sample, each on its own link, and `tau_ext = sum_c J_c^T F_c`
/// (eq. (6) of Haddadin et al. 2017) over both.
#[test]
fn two_contacts_on_two_links_sum_in_tau_ext() {
    let robot = lwr4();
    let q0 = v(BENT);
    let (link4, flange) = (body_of(&robot, "lwr_link_4"), body_of(&robot, "lwr_flange"));
    let mut ws = Workspace::<N>::new();
    dynamics::forward_kinematics(&robot.model, &mut ws, &q0);
    let poses = *ws.body_poses();
    let axis = |b: usize| poses[b].rot * Vec3::z();
    // Outside the bend at each joint: away from the previous link's axis.
    let outside = |b: usize, prev: usize| {
        let (a, p) = (axis(b), axis(prev));
        let u = p - a * p.dot(&a);
        u / u.norm()
    };
    let depth = 5e-3;
    // Link 4's capsule (radius 0.06) at mid-length; the flange's (0.045) 6 cm out; hands 0.05.
    let c4 = poses[link4].act_point(&Vec3::new(0.0, 0.0, 0.1))
        + outside(link4, body_of(&robot, "lwr_link_3")) * (0.06 + 0.05 - depth);
    let cf = poses[flange].act_point(&Vec3::new(0.0, 0.0, 0.078 + 0.06))
        + outside(flange, body_of(&robot, "lwr_link_5")) * (0.045 + 0.05 - depth);
    let hand = |c: Vec3| {
        format!(
            "[[obstacles]]\nkind = \"hand\"\nposition = [{}, {}, {}]\nanchor = [20000.0, 300.0]\n",
            c.x, c.y, c.z
        )
    };
    let mut r = runner(&format!(
        "rigid = true\nfrictionless = true\nduration = 0.5\nq0 = {}\n\
         [controller]\nkind = \"pd_gravity\"\nomega = 30.0\nzeta = 1.0\n{}{}",
        toml_list(&q0),
        hand(c4),
        hand(cf)
    ));
    let model = r.sim.model.clone();
    let samples = r.collect();
    let mut worst = 0.0f64;
    for s in &samples {
        let mut on: Vec<(usize, usize)> = s
            .truth
            .contacts
            .iter()
            .map(|c| (c.obstacle, c.body))
            .collect();
        on.sort();
        on.dedup();
        assert_eq!(on, vec![(0, link4), (1, flange)], "at {} s", s.measured.t);
        let j_tau = sum_jt_f(&model, &s.truth.state.q, &s.truth.contacts);
        worst = worst.max((s.truth.tau_ext - j_tau).amax() / (1.0 + j_tau.amax()));
        // Each contact carries a force (40-50 N at the end), so both terms of the sum count.
        for c in &s.truth.contacts {
            assert!(c.force.norm() > 1.0, "contact {c:?} carries no force");
        }
    }
    let last = samples.last().expect("samples");
    println!(
        "{} samples, both contacts throughout; last forces {:?}; max |tau_ext - sum J^T F| / (1 + |tau|) = {worst:.1e}",
        samples.len(),
        last.truth
            .contacts
            .iter()
            .map(|c| c.force.norm())
            .collect::<Vec<_>>()
    );
    // The same sum computed twice (Jacobians from poses there, afresh here): rounding only.
    assert!(worst < 1e-12, "{worst}");
}

/// Ground truth consistency over a run with impacts: at every sample, `tau_ext = sum_c
/// J_c^T F_c` (6) over the contacts the sample reports, and those contacts are exactly the
/// ones a fresh contact query at the sample's true state finds (the runner's skipping of
/// queries while no contact can begin never hides one at a sample).
#[test]
fn ground_truth_tau_ext_is_the_sum_over_contacts_at_every_sample() {
    let robot = lwr4();
    let mut r = runner(&wall_swing(SURVEY_THRESHOLDS, ""));
    let model = r.sim.model.clone();
    let mut fresh = ContactWorld::new(&robot);
    fresh.add(Obstacle::wall(
        Vec3::new(WALL_X, 0.0, 0.9),
        Mat3::identity(),
        Vec3::new(0.02, 0.5, 0.5),
    ));
    let mut ws = Workspace::<N>::new();
    let (mut touching, mut worst, mut peak) = (0usize, 0.0f64, 0.0f64);
    r.run(
        |s: &RunSample<N>| {
            let q = s.truth.state.q;
            let j_tau = sum_jt_f(&model, &q, &s.truth.contacts);
            worst = worst.max((s.truth.tau_ext - j_tau).amax() / (1.0 + j_tau.amax()));
            let tau = fresh.evaluate(&model, &mut ws, &s.truth.state);
            assert_eq!(
                fresh.contacts, s.truth.contacts,
                "at {} s the sample's contacts differ from a fresh query",
                s.measured.t
            );
            assert_eq!(tau, s.truth.tau_ext);
            if !s.truth.contacts.is_empty() {
                touching += 1;
                peak = peak.max(s.truth.contacts.iter().map(|c| c.force.norm()).sum());
            }
        },
        |_, _| {},
    );
    println!(
        "{touching} samples in contact, peak force {peak:.1} N, max |tau_ext - sum J^T F| / (1 + |tau|) = {worst:.1e}"
    );
    assert!(touching > 100, "the arm must press the wall for a while");
    assert!(worst < 1e-12, "{worst}");
}

/// Contacts are found at any sample rate. The arm stands upright on a soft PD (omega = 2
/// rad/s), pushed by 150 N at the flange from rest towards a wall it meets after about 35 ms.
/// The contact query's quiet window used to be capped only by the sample period: from rest
/// the bound on the closing speed says nothing, so at 20 Hz the arm ran through the wall
/// unqueried until the first sample at 50 ms, and rebounded differently (12 mm off the
/// 1 kHz path at 0.15 s). The window is now capped at 1 ms, and the 20 Hz run follows the
/// 1 kHz one: within 0.83 mm at every 20 Hz sample (the control held over 50 ms accounts for
/// that), asserted within 2 mm.
#[test]
fn contacts_are_found_at_any_sample_rate() {
    let flange_x = |rate: f64| {
        let mut r = runner(&format!(
            "duration = 0.3\nsample_rate = {rate}\nrigid = true\nfrictionless = true\n\
             q0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\
             [controller]\nkind = \"pd_gravity\"\nomega = 2.0\n\
             [[obstacles]]\nkind = \"wall\"\nposition = [0.085, 0.0, 1.0]\nhalf_extents = [0.02, 0.5, 0.5]\n\
             [[loads]]\nlink = \"lwr_flange\"\nforce = [150.0, 0.0, 0.0]\nstart = 0.0\nend = 1.0\n"
        ));
        let flange = r.sim.model.clone();
        let body = lwr4()
            .link("lwr_flange")
            .and_then(|f| f.body)
            .expect("flange");
        let samples = r.collect();
        assert!(
            samples.iter().any(|s| !s.truth.contacts.is_empty()),
            "{rate} Hz: the arm never touches the wall"
        );
        samples
            .iter()
            .map(|s| {
                let x = point_at(&flange, &s.truth.state.q, body, &Vec3::zeros())[0];
                (s.measured.t, x)
            })
            .collect::<Vec<_>>()
    };
    let fast = flange_x(1000.0);
    let slow = flange_x(20.0);
    let mut worst = 0.0f64;
    for (t, x) in &slow {
        let (_, x_fast) = fast
            .iter()
            .find(|(tf, _)| (tf - t).abs() < 1e-9)
            .expect("a 1 kHz sample at every 20 Hz sample");
        println!(
            "t = {t:.2} s: flange x {:.2} mm at 20 Hz, {:.2} mm at 1 kHz",
            x * 1e3,
            x_fast * 1e3
        );
        worst = worst.max((x - x_fast).abs());
    }
    assert!(
        worst < 2e-3,
        "the 20 Hz run is {worst} m off the 1 kHz path"
    );
}

// --- Scenario loading errors -------------------------------------------------------------

/// Scenario errors name what is wrong: the offending key or table (`element`) and the bad
/// value or the expectation (`message`), for an unknown controller kind, a vector of the
/// wrong length, an unknown effect, unknown link names, a missing required key and an unknown
/// key.
#[test]
fn scenario_errors_name_the_offending_key() {
    let base = "duration = 0.1\nq0 = [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]\n";
    let ctl = "[controller]\nkind = \"pd_gravity\"\n";
    let cases: Vec<(String, &str, &str)> = vec![
        (
            format!("{base}[controller]\nkind = \"fuzzy\"\n"),
            "[controller] kind",
            "\"fuzzy\"",
        ),
        (
            format!("duration = 0.1\nq0 = [0.0, 0.6, 0.0]\n{ctl}"),
            "q0",
            "3 entries, the robot has 7 joints",
        ),
        (
            format!("{base}[controller]\nkind = \"pd_gravity\"\nkp = [100.0, 100.0]\n"),
            "[controller] kp",
            "2 entries",
        ),
        (
            format!(
                "{base}{ctl}[trajectory]\nkind = \"quintic\"\nq1 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\nduration = 1.0\n"
            ),
            "[trajectory] q1",
            "8 entries",
        ),
        (
            format!(
                "{base}[controller]\nkind = \"cartesian_impedance\"\nlink = \"lwr_flange\"\nstiffness = [1000.0, -5.0, 1000.0]\n"
            ),
            "[controller] stiffness",
            "must be finite and >= 0",
        ),
        (
            format!("{base}[controller]\nkind = \"pd_gravity\"\nkd = [-1.0]\n"),
            "[controller] kd",
            "must be >= 0",
        ),
        (
            format!(
                "{base}[controller]\nkind = \"cartesian_impedance\"\nlink = \"lwr_flange\"\nzeta = nan\n"
            ),
            "[controller] zeta",
            "must be finite and >= 0",
        ),
        (
            format!("{base}[controller]\nkind = \"pd_gravity\"\nomega = -3.0\n"),
            "[controller] omega",
            "must be finite and >= 0",
        ),
        (
            format!("sample_rate = 1e9\n{base}{ctl}"),
            "sample_rate",
            "at most 64000 Hz",
        ),
        (
            format!("{base}[controller]\nkind = \"pd_gravity\"\ntorque_feedback = 0.5\n"),
            "[controller] torque_feedback",
            "must be >= 1",
        ),
        (
            format!("{base}{ctl}[effects]\ntorque_noize = true\n"),
            "[effects]",
            "unknown effect `torque_noize`",
        ),
        (
            format!("{base}[controller]\nkind = \"cartesian_impedance\"\nlink = \"lwr_link_9\"\n"),
            "[controller] link",
            "no link \"lwr_link_9\"",
        ),
        (
            format!("{base}{ctl}[[obstacles]]\nkind = \"payload\"\nlink = \"gripper\"\n"),
            "[[obstacles]] #1",
            "no link \"gripper\"",
        ),
        (
            format!(
                "{base}{ctl}[[loads]]\nlink = \"lwr_link_8\"\nforce = [1.0, 0.0, 0.0]\nstart = 0.0\nend = 1.0\n"
            ),
            "[[loads]] #1",
            "no link \"lwr_link_8\"",
        ),
        (
            format!("{base}{ctl}[tool]\nlink = \"wrist\"\nmass = 1.0\n"),
            "[tool] link",
            "no link \"wrist\"",
        ),
        (
            format!(
                "{base}{ctl}[trajectory]\nkind = \"waypoints\"\nblend = 0.6\npoints = [[0.5, 0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0], [1.0, 0.1, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]]\n"
            ),
            "[trajectory] blend",
            "at most the shortest segment (0.5 s)",
        ),
        (
            format!(
                "{base}{ctl}[trajectory]\nkind = \"waypoints\"\npoints = [[0.5, 0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0], [0.5, 0.1, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]]\n"
            ),
            "[trajectory] points",
            "point 2 is not after the one before",
        ),
        (
            format!(
                "{base}{ctl}[trajectory]\nkind = \"waypoints\"\nblend = -0.1\npoints = [[0.5, 0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]]\n"
            ),
            "[trajectory] blend",
            "must be >= 0",
        ),
        (
            format!(
                "{base}{ctl}[[monitor]]\nmethod = \"momentum_observer\"\nfriction_correction = {{ coulomb = [0.5, -0.5, 0.5, 0.5, 0.5, 0.5, 0.5] }}\n"
            ),
            "[[monitor]] #1",
            "Coulomb friction must be finite and >= 0",
        ),
        (
            format!(
                "{base}{ctl}[[monitor]]\nmethod = \"momentum_observer\"\nfriction_correction = {{ coulomb = 0.5, smoothing = 0.0 }}\n"
            ),
            "[[monitor]] #1",
            "smoothing velocity must be finite and > 0",
        ),
        (
            format!(
                "{base}{ctl}[[monitor]]\nmethod = \"momentum_observer\"\nfriction_correction = {{ coulomb = [0.5, 0.5] }}\n"
            ),
            "[[monitor]] #1",
            "`friction_correction.coulomb` has 2 entries",
        ),
        (
            format!(
                "{base}{ctl}[[monitor]]\nmethod = \"motor_friction_observer\"\nfriction_correction = {{ coulomb = 0.5 }}\n"
            ),
            "[[monitor]] #1",
            "does not apply to the motor friction observer",
        ),
        (
            format!("{base}{ctl}[[obstacles]]\nkind = \"wal\"\n"),
            "[[obstacles]] #1",
            "\"wal\"",
        ),
        (
            format!("{base}{ctl}[reaction]\nkind = \"retract\"\nmonitor = \"nobody\"\n"),
            "[reaction] monitor",
            "\"nobody\"",
        ),
        // TOML has nan and inf: the numbers nothing else bounds are refused by name (a nan
        // start time made the whole run nan; a massless head divided by zero and silently
        // took no contact).
        (
            format!(
                "{base}{ctl}[trajectory]\nkind = \"quintic\"\nq1 = [0.0]\nt0 = nan\nduration = 1.0\n"
            ),
            "[trajectory] t0",
            "must be finite",
        ),
        (
            format!(
                "{base}{ctl}[trajectory]\nkind = \"waypoints\"\npoints = [[inf, 0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]]\n"
            ),
            "[trajectory] points",
            "must be finite",
        ),
        (
            format!("{base}{ctl}[effects]\nall = true\nwindow = [nan, 4.0]\n"),
            "[effects] window",
            "must be finite",
        ),
        (
            format!("{base}{ctl}[[obstacles]]\nkind = \"head\"\nmass = 0.0\n"),
            "[[obstacles]] #1 mass",
            "must be > 0",
        ),
        (
            format!(
                "{base}{ctl}[[obstacles]]\nkind = \"wall\"\n[[obstacles]]\nkind = \"head\"\nposition = [0.5, nan, 0.5]\n"
            ),
            "[[obstacles]] #2 position",
            "must be finite",
        ),
        (
            format!("{base}{ctl}[[obstacles]]\nkind = \"hand\"\ndamping = -1.0\n"),
            "[[obstacles]] #1 damping",
            "must be >= 0",
        ),
        (
            format!("{base}{ctl}[[obstacles]]\nkind = \"hand\"\nanchor = [100.0, -1.0]\n"),
            "[[obstacles]] #1 anchor",
            "must be >= 0",
        ),
        (
            format!("{base}{ctl}[[obstacles]]\nkind = \"wall\"\nhalf_extents = [0.5, 0.5, 0.0]\n"),
            "[[obstacles]] #1 half_extents",
            "must be > 0",
        ),
        // Keys the kind does not use: a wall's velocity only fed the contact damping (750 N
        // instead of 250 N at one depth) while the wall stayed put.
        (
            format!("{base}{ctl}[[obstacles]]\nkind = \"wall\"\nvelocity = [-5.0, 0.0, 0.0]\n"),
            "[[obstacles]] #1 velocity",
            "a wall does not use `velocity`",
        ),
        (
            format!("{base}{ctl}[[obstacles]]\nkind = \"wall\"\nmass = 1000.0\n"),
            "[[obstacles]] #1 mass",
            "a wall does not use `mass`",
        ),
        (
            format!(
                "{base}{ctl}[[obstacles]]\nkind = \"payload\"\nlink = \"lwr_flange\"\nanchor = [100.0, 1.0]\n"
            ),
            "[[obstacles]] #1 anchor",
            "a payload does not use `anchor`",
        ),
        (
            format!(
                "{base}{ctl}[[obstacles]]\nkind = \"payload\"\nlink = \"lwr_flange\"\nstiffness = 0.0\n"
            ),
            "[[obstacles]] #1 stiffness",
            "rope needs a stiffness > 0",
        ),
        (
            format!("{base}{ctl}[[obstacles]]\nkind = \"head\"\npoint = [0.0, 0.0, 0.1]\n"),
            "[[obstacles]] #1 point",
            "a head does not use `point`",
        ),
        (
            format!(
                "{base}{ctl}[[loads]]\nlink = \"lwr_link_4\"\nforce = [nan, 0.0, 0.0]\nstart = 0.0\nend = inf\n"
            ),
            "[[loads]] #1 force",
            "must be finite",
        ),
        (format!("q0 = [0.0]\n{ctl}"), "", "missing field `duration`"),
        (
            format!("{base}[controller]\nkp = [1.0]\n"),
            "[controller]",
            "missing field `kind`",
        ),
        (
            format!("{base}[controller]\nkind = \"pd_gravity\"\ngain = 3.0\n"),
            "[controller]",
            "unknown field `gain`",
        ),
        (
            format!("{base}{ctl}[effects]\nall = true\nwindow = [5.0, 9.0]\n"),
            "[effects] window",
            "lies outside the run [0, 0.1]",
        ),
        (
            format!(
                "{base}{ctl}[[loads]]\ntorque = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\npoint = [0.0, 0.0, 0.1]\nstart = 0.0\nend = 1.0\n"
            ),
            "[[loads]] #1 point",
            "has no point",
        ),
        // An energy observer's threshold is one power: of seven entries only the first was
        // used. A total momentum observer reads both torques: `torque` was ignored.
        (
            format!(
                "{base}{ctl}[[monitor]]\nmethod = \"energy_observer\"\nthresholds = [1000.0, 0.001, 0.001, 0.001, 0.001, 0.001, 0.001]\n"
            ),
            "[[monitor]] #1",
            "is one power [W], not 7 entries",
        ),
        (
            format!(
                "{base}{ctl}[[monitor]]\nmethod = \"total_momentum_observer\"\ntorque = \"joint\"\n"
            ),
            "[[monitor]] #1",
            "`torque` does not apply to the total momentum observer",
        ),
        // Controller and trajectory keys the kind does not use, and keys a kind needs.
        (
            format!(
                "{base}[controller]\nkind = \"cartesian_impedance\"\nlink = \"lwr_flange\"\nkp = [1e9]\n"
            ),
            "[controller] kp",
            "cartesian_impedance does not use `kp`",
        ),
        (
            format!("{base}[controller]\nkind = \"pd_gravity\"\nlink = \"no_such_link\"\n"),
            "[controller] link",
            "pd_gravity does not use `link`",
        ),
        (
            format!(
                "rigid = true\n{base}[controller]\nkind = \"pd_gravity\"\ntorque_feedback = 4.0\n"
            ),
            "[controller] torque_feedback",
            "acts on elastic joints",
        ),
        (
            format!("{base}{ctl}[trajectory]\nkind = \"sinusoid\"\nomega = [1.0]\n"),
            "[trajectory]",
            "a sinusoid trajectory needs `amplitude`",
        ),
        (
            format!("{base}{ctl}[trajectory]\nkind = \"waypoints\"\n"),
            "[trajectory]",
            "a waypoints trajectory needs `points`",
        ),
        (
            format!(
                "{base}{ctl}[trajectory]\nkind = \"quintic\"\nq1 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\nduration = 1.0\namplitude = [0.1]\n"
            ),
            "[trajectory] amplitude",
            "a quintic trajectory does not use `amplitude`",
        ),
        (
            format!(
                "{base}{ctl}[trajectory]\nkind = \"quintic\"\nq1 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\nduration = 1.0\nt0 = -5.0\n"
            ),
            "[trajectory] t0",
            "must be >= 0",
        ),
        // A reaction that could never fire (its monitor has no thresholds), and a retract
        // without the force estimate it moves along (it was a plain hold).
        (
            format!(
                "{base}{ctl}[[monitor]]\nname = \"m\"\nmethod = \"momentum_observer\"\n\
                 [reaction]\nkind = \"stop\"\nmonitor = \"m\"\n"
            ),
            "[reaction] monitor",
            "has no `thresholds`, so it never detects",
        ),
        (
            format!(
                "{base}{ctl}[[monitor]]\nname = \"m\"\nmethod = \"momentum_observer\"\n\
                 thresholds = {{ fraction_of_torque_limit = 0.05 }}\n\
                 [reaction]\nkind = \"retract\"\nmonitor = \"m\"\n"
            ),
            "[reaction] monitor",
            "needs `isolation = true`",
        ),
        (
            format!(
                "{base}{ctl}[[monitor]]\nname = \"m\"\nmethod = \"momentum_observer\"\n\
                 thresholds = {{ fraction_of_torque_limit = 0.05 }}\n\
                 [reaction]\nkind = \"stop\"\nmonitor = \"m\"\ndistance = 0.1\n"
            ),
            "[reaction] distance",
            "a stop reaction does not use `distance`",
        ),
        // A retract of no time (0/0 in the quintic) or no distance, and a reaction the
        // Cartesian controller would never carry out.
        (
            format!(
                "{base}{ctl}[[monitor]]\nname = \"m\"\nmethod = \"momentum_observer\"\n\
                 thresholds = {{ fraction_of_torque_limit = 0.05 }}\nisolation = true\n\
                 [reaction]\nkind = \"retract\"\nmonitor = \"m\"\nduration = 0.0\n"
            ),
            "[reaction] duration",
            "must be finite and > 0",
        ),
        (
            format!(
                "{base}{ctl}[[monitor]]\nname = \"m\"\nmethod = \"momentum_observer\"\n\
                 thresholds = {{ fraction_of_torque_limit = 0.05 }}\nisolation = true\n\
                 [reaction]\nkind = \"retract\"\nmonitor = \"m\"\ndistance = nan\n"
            ),
            "[reaction] distance",
            "must be finite and > 0",
        ),
        (
            format!(
                "{base}[controller]\nkind = \"cartesian_impedance\"\nlink = \"lwr_flange\"\n\
                 [[monitor]]\nname = \"m\"\nmethod = \"momentum_observer\"\n\
                 thresholds = {{ fraction_of_torque_limit = 0.05 }}\nisolation = true\n\
                 [reaction]\nkind = \"stop\"\nmonitor = \"m\"\n"
            ),
            "[reaction] kind",
            "needs a joint-space controller",
        ),
        (
            format!(
                "{base}[controller]\nkind = \"cartesian_impedance\"\nlink = \"lwr_flange\"\n\
                 [trajectory]\nkind = \"cartesian\"\npoints = [[0.1, 0.6, nan, 0.0, 0.0]]\n"
            ),
            "[trajectory] points",
            "must be finite",
        ),
        // An empty effects window, and trajectories the controller would not follow.
        (
            format!("{base}{ctl}[effects]\nall = true\nwindow = [2.0, 2.0]\n"),
            "[effects] window",
            "the end must be after the start",
        ),
        (
            format!(
                "{base}{ctl}[trajectory]\nkind = \"cartesian\"\npoints = [[0.1, 0.6, 0.1, 0.0, 0.0]]\n"
            ),
            "[trajectory] kind",
            "needs cartesian_impedance",
        ),
        (
            format!(
                "{base}[controller]\nkind = \"cartesian_impedance\"\nlink = \"lwr_flange\"\n\
                 [trajectory]\nkind = \"sinusoid\"\namplitude = [0.2]\nomega = [3.0]\n"
            ),
            "[trajectory] kind",
            "follows only a cartesian one",
        ),
        // The rigid law on elastic joints (the LWR's profile is flexible).
        (
            format!("{base}[controller]\nkind = \"computed_torque\"\n"),
            "[controller] kind",
            "elastic joints",
        ),
        // Effects named on their own that would change nothing (they used to run as ideal).
        (
            format!("rigid = true\n{base}{ctl}[effects]\ntorque_noise = true\n"),
            "[effects] torque_noise",
            "a rigid robot has no joint torque sensor",
        ),
        (
            format!("{base}{ctl}[effects]\nmotor_torque_noise = true\n"),
            "[effects] motor_torque_noise",
            "`[sensors] motor_torque_noise` is 0",
        ),
        (
            format!("sample_rate = 200.0\n{base}{ctl}[effects]\ndelays = true\n"),
            "[effects] delays",
            "rounds to no sample of 0.005 s",
        ),
        // On a rigid robot only the theta delay can act: too short, both are inert.
        (
            format!("rigid = true\nsample_rate = 200.0\n{base}{ctl}[effects]\ndelays = true\n"),
            "[effects] delays",
            "no joint torque sensor",
        ),
        // Two monitors of one name interleaved their outputs on one channel.
        (
            format!(
                "{base}{ctl}[[monitor]]\nname = \"m\"\nmethod = \"momentum_observer\"\ngain = 25.0\n\
                 [[monitor]]\nname = \"m\"\nmethod = \"momentum_observer\"\ngain = 50.0\n"
            ),
            "[[monitor]] #2",
            "a second monitor named \"m\"",
        ),
    ];
    for (body, element, needle) in &cases {
        let e = load_error(body);
        println!("{e}");
        assert_eq!(e.file, FILE, "{e}");
        assert_eq!(&e.element, element, "{e}");
        assert!(e.message.contains(needle), "`{needle}` not in: {e}");
    }
    // A parse error inside a line is located on it (line 3: after `name` and `robot`).
    let e = load_error(&format!("duration = \"fast\"\nq0 = [0.0]\n{ctl}"));
    println!("{e}");
    assert_eq!(e.line, Some(3), "{e}");
    assert!(e.message.contains("invalid type"), "{e}");
}

/// A profile that gives some joints a stiffness and others none is refused: the reduced
/// flexible-joint model (13)-(17) needs all or none (a zero next to an elastic joint would
/// divide by zero in the motor reference).
#[test]
fn a_partly_elastic_arm_is_an_error() {
    let mut robot = lwr4();
    let profile = robot.profile.as_mut().expect("the LWR's profile");
    profile.joints[3].stiffness = 0.0;
    let sc = scenario("duration = 0.1\nq0 = [0.0]\n[controller]\nkind = \"pd_gravity\"\n");
    let e = match Runner::new(&sc, robot, FILE) {
        Ok(_) => panic!("a partly elastic arm loads"),
        Err(e) => e,
    };
    println!("{e}");
    assert_eq!(e.element, "robot", "{e}");
    assert!(e.message.contains("6 of 7 joints"), "{e}");
    // As a rigid arm the stiffness is not used, and it loads.
    let mut robot = lwr4();
    robot.profile.as_mut().expect("profile").joints[3].stiffness = 0.0;
    let sc =
        scenario("rigid = true\nduration = 0.1\nq0 = [0.0]\n[controller]\nkind = \"pd_gravity\"\n");
    assert!(Runner::new(&sc, robot, FILE).is_ok(), "a rigid run of it");
}

/// A parse error whose span starts at the beginning of a line (an unknown key, a table
/// missing a key) is reported on that line: the unknown key `gain` is on line 7 and the
/// `[controller]` table that lacks `kind` starts on line 5. (Counting `text[..start].lines()`
/// had put them on lines 6 and 4.)
#[test]
fn scenario_error_at_the_start_of_a_line_names_that_line() {
    let base = "duration = 0.1\nq0 = [0.0]\n";
    let e = load_error(&format!(
        "{base}[controller]\nkind = \"pd_gravity\"\ngain = 3.0\n"
    ));
    println!("{e}");
    assert_eq!(e.line, Some(7), "{e}");
    let e = load_error(&format!("{base}[controller]\nkp = [1.0]\n"));
    println!("{e}");
    assert_eq!(e.line, Some(5), "{e}");
}

// --- Seeded noise ------------------------------------------------------------------------

/// The sensor noise is seeded: the same seed gives bit-identical measured signals (every
/// Sec. VII-B effect on, closed loop), another seed other noise. With the tau_J noise alone
/// (it does not feed back: the LWR's joint PD uses theta and q), the measured tau_J is the true
/// one plus a uniform noise within the profile's +-0.3 N m, with the uniform's standard
/// deviation 0.3 / sqrt(3), and the true motion does not depend on the seed.
#[test]
fn sensor_noise_is_reproducible_from_the_seed() {
    let body = |seed: u64, effects: &str| {
        format!(
            "duration = 0.4\nseed = {seed}\nq0 = [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]\n\
             [controller]\nkind = \"pd_gravity\"\nomega = 20.0\nzeta = 0.9\n\
             [trajectory]\nkind = \"sinusoid\"\namplitude = [0.2]\nomega = [3.0]\n\
             [effects]\n{effects}\n"
        )
    };
    let bits = |s: &RunSample<N>| -> Vec<u64> {
        let m = &s.measured;
        [m.q, m.qd, m.theta, m.theta_dot, m.tau_j, m.tau_m]
            .iter()
            .flat_map(|x| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            .collect()
    };
    let all_a = runner(&body(7, "all = true")).collect();
    let all_b = runner(&body(7, "all = true")).collect();
    let all_c = runner(&body(8, "all = true")).collect();
    assert_eq!(all_a.len(), all_b.len());
    for (a, b) in all_a.iter().zip(&all_b) {
        assert_eq!(
            bits(a),
            bits(b),
            "seed 7 twice differs at {} s",
            a.measured.t
        );
    }
    let differ = all_a
        .iter()
        .zip(&all_c)
        .filter(|(a, c)| a.measured.tau_j != c.measured.tau_j)
        .count();
    println!(
        "seeds 7 and 8, every effect: tau_J differs at {differ} of {} samples",
        all_a.len()
    );
    // Almost every sample: the 12-bit quantum (0.024-0.098 N m) can absorb a noise
    // difference only on a joint or two at a time, never on all seven.
    assert!(differ * 10 > all_a.len() * 9);

    let noise_a = runner(&body(1, "torque_noise = true")).collect();
    let noise_b = runner(&body(2, "torque_noise = true")).collect();
    let (mut sum2, mut count, mut peak) = (0.0, 0usize, 0.0f64);
    for (a, b) in noise_a.iter().zip(&noise_b) {
        assert_eq!(a.truth.state, b.truth.state, "the seed changed the motion");
        let (ea, eb) = (
            a.measured.tau_j - a.truth.tau_j,
            b.measured.tau_j - b.truth.tau_j,
        );
        assert_ne!(
            ea, eb,
            "seeds 1 and 2 gave the same noise at {} s",
            a.measured.t
        );
        for e in ea.iter().chain(eb.iter()) {
            sum2 += e * e;
            count += 1;
            peak = peak.max(e.abs());
        }
    }
    let std = (sum2 / count as f64).sqrt();
    println!(
        "tau_J noise: {count} draws, peak {peak:.4} N m, std {std:.4} N m (uniform: {:.4})",
        0.3 / 3f64.sqrt()
    );
    // Bounded by the profile's amplitude (1e-12: rounding of tau_J + noise - tau_J) ...
    assert!(peak <= 0.3 + 1e-12);
    // ... and filling it: with 5600 draws the largest is within 0.3 / 5600 of the bound
    // (with 1e-3 chance beyond 7x that), and the standard deviation of a uniform on +-0.3 is
    // 0.1732, estimated to 0.6 % (its relative error is 0.45 / sqrt(count)); 3 % is 5 sigma,
    // while a Gaussian or a wrong amplitude would be off by 10 % or more.
    assert!(peak > 0.3 * (1.0 - 7.0 / count as f64), "peak {peak}");
    assert!((std / (0.3 / 3f64.sqrt()) - 1.0).abs() < 0.03, "std {std}");
}

/// The link-side Coulomb friction of a sliding joint reaches the sampled joint torque in
/// full, also on the LWR's wrist, whose link (9e-5 kg m^2 on 2000 N m/rad, a 750 Hz mode) the
/// default step resolves only at `omega_J h = 2`: joints 1 and 7 slide at 0.1 rad/s against
/// 0.5 N m, and the link momentum observer, which sees exactly the unmodelled torques, reads
/// `mu = -0.5 N m` on both. (Applied as an impulse after the RK4 stages, the friction reached
/// tau_J at only 0.38 N m on joint 7; the stages now carry the last step's friction torque.)
#[test]
fn sliding_link_friction_reaches_the_joint_torque_on_a_light_wrist() {
    let mut q1 = BENT;
    q1[0] += 0.4;
    q1[6] += 0.4;
    let body = format!(
        "duration = 3.5\nq0 = {}\n\
         [controller]\nkind = \"pd_gravity\"\nomega = 20.0\nzeta = 0.9\n\
         [trajectory]\nkind = \"waypoints\"\nblend = 0.5\npoints = [[4.0, {}]]\n\
         [effects]\nlink_friction = true\n\
         [[monitor]]\nmethod = \"momentum_observer\"\ntorque = \"joint\"\ngain = 25.0\n",
        toml_list(&v(BENT)),
        toml_list(&v(q1))[1..].trim_end_matches(']'),
    );
    let samples = runner(&body).collect();
    // The same in the command line's 16-joint build: the unused joints must not change the
    // friction (an unpadded M there was singular, and the carried friction was counted twice).
    let dir = robots();
    let profile = dir.join("lwr4.profile.toml");
    let robot16 = Robot::<16>::from_urdf(dir.join("lwr4.urdf"), Some(profile.as_path()))
        .expect("the LWR in a 16-joint build");
    let sixteen = Runner::<16>::new(&scenario(&body), robot16, FILE)
        .unwrap_or_else(|e| panic!("runner: {e}"))
        .collect();
    let mut build_gap = 0.0f64;
    for (a, b) in samples.iter().zip(&sixteen) {
        for i in 0..N {
            build_gap = build_gap.max((a.outputs[0].mu[i] - b.outputs[0].mu[i]).abs());
        }
    }
    println!("7- vs 16-joint build: max |mu_7 - mu_16| = {build_gap:.1e} N m");
    assert_eq!(samples.len(), sixteen.len());
    // Rounding only (sums over padded zeros in another order).
    assert!(build_gap < 1e-9, "the builds differ by {build_gap} N m");
    let (mut worst, mut speed) = ([0.0f64; 2], [f64::INFINITY; 2]);
    for x in samples.iter().filter(|x| x.measured.t >= 1.5) {
        for (k, i) in [0usize, 6].into_iter().enumerate() {
            worst[k] = worst[k].max((x.outputs[0].mu[i] + 0.5).abs());
            speed[k] = speed[k].min(x.truth.state.qd[i]);
        }
    }
    println!("|mu + 0.5| on joints 1, 7: {worst:?} N m; slowest speed {speed:?} rad/s");
    for k in 0..2 {
        assert!(speed[k] > 0.09, "joint slides at {} rad/s", speed[k]);
        // At constant speed nothing else is unmodelled: 3e-6 N m on joint 1, 6e-9 on joint 7.
        assert!(worst[k] < 1e-4, "mu off the friction by {} N m", worst[k]);
    }
}

/// A stuck joint stays stuck at every step the simulator accepts. The LWR's wrist link 7,
/// stuck by 0.5 N m of link friction while its motor presses 0.1 N m through the spring
/// (the joint torque then swings over 0.2 N m, inside what the friction holds), is stepped
/// at `omega_J h` from 1 to 2 for 2 s: the link does not move. At `omega_J h = 1` the joint
/// torque stays within the physical 0.2 N m of gravity; coarser steps exaggerate its swing
/// (by 51 % at 2). Beyond `omega_J h = 2` RK4 distorts the 4700 rad/s mode further and
/// the friction impulse pumps energy into the motor (at 2.3 the joint torque reached
/// 1.4 N m, at 2.6 the link broke away, carrying the hold or not), so a scenario `dt` that
/// large is refused, with the largest step it could have.
#[test]
fn a_stuck_wrist_stays_stuck_at_every_step_the_simulator_takes() {
    let robot = lwr4();
    let q0 = v(BENT);
    let mut params = JointParams::<N>::from_profile(&robot.profile_or_rigid());
    for i in 0..N {
        params.motor_friction[i] = FrictionModel::default();
        params.link_friction[i] = FrictionModel::coulomb(0.5);
    }
    // The joints' modes K_J (1/B + (M^-1)_ii); joint 7's is the fastest.
    let m = *dynamics::crba(&robot.model, &mut Workspace::<N>::new(), &q0);
    let minv = m.try_inverse().expect("M invertible");
    let modes: Vec<f64> = (0..N)
        .map(|i| (params.stiffness[i] * (1.0 / params.motor_inertia[i] + minv[(i, i)])).sqrt())
        .collect();
    let omega = modes[6];
    assert!(modes.iter().all(|w| *w <= omega));
    let g = *dynamics::gravity(&robot.model, &mut Workspace::<N>::new(), &q0);
    let mut tau = g;
    tau[6] += 0.1;
    let mut swings = Vec::new();
    for omega_h in [1.0, 1.5, 1.75, 2.0] {
        let h = omega_h / omega;
        let mut sim = Simulator::new(robot.model.clone(), params.clone(), q0);
        sim.settle_at(q0);
        let (mut drift, mut swing) = (0.0f64, 0.0f64);
        for _ in 0..(2.0 / h).round() as usize {
            sim.step(h, &tau, &mut collisense_sim::robot::no_load);
            drift = drift.max((sim.state.q[6] - q0[6]).abs());
            let tau_j = params.stiffness[6] * (sim.state.theta[6] - sim.state.q[6]);
            swing = swing.max((tau_j - g[6]).abs());
        }
        println!(
            "omega_J h = {omega_h} (h = {h:.2e} s, omega_J = {omega:.0} rad/s): link 7 drift \
             {drift:.1e} rad, joint torque up to {swing:.3} N m off gravity"
        );
        assert_eq!(drift, 0.0, "omega_J h = {omega_h}: the stuck link moved");
        assert_eq!(
            sim.state.qd[6], 0.0,
            "omega_J h = {omega_h}: the stuck link slides"
        );
        swings.push(swing);
    }
    // Resolved (omega_J h = 1): twice the push, and the spring's own damping: 0.2 N m, 1 %.
    assert!(
        swings[0] <= 0.202,
        "joint torque {} N m off gravity",
        swings[0]
    );
    // Coarser steps exaggerate the swing of the motor on the stuck link's spring, though the
    // link holds: measured 0.216, 0.238 and 0.302 N m at 1.5, 1.75 and 2 (the LWR's default
    // step is at 1.57). Growing with the step, never below the physical 0.2.
    assert!(
        swings.windows(2).all(|w| w[1] >= w[0]) && swings[3] < 0.35,
        "{swings:?}"
    );
    // A scenario step beyond the bound is refused, naming the bound.
    let e = load_error(&format!(
        "duration = 0.1\ndt = 5.0e-4\nq0 = {}\n[controller]\nkind = \"pd_gravity\"\n",
        toml_list(&q0)
    ));
    println!("{e}");
    assert_eq!(e.element, "dt", "{e}");
    assert!(e.message.contains("omega_J dt must be <= 2"), "{e}");
    // The steps are never longer than asked: 0.45 ms cuts a 1 ms sample into 3 (it used to
    // round to 2 steps of 0.5 ms), an exact divisor into exactly that many.
    let rigid = |dt: &str, extra: &str| {
        format!(
            "rigid = true\nduration = 0.01\ndt = {dt}\nq0 = {}\n[controller]\nkind = \"pd_gravity\"\n{extra}",
            toml_list(&q0)
        )
    };
    assert_eq!(runner(&rigid("4.5e-4", "")).substeps, 3);
    assert_eq!(runner(&rigid("2.5e-4", "")).substeps, 4);
    assert_eq!(runner(&rigid("1.0e-3", "")).substeps, 1);
    // A step the stiffest contact would not survive is refused (a 1e8 N/m wall on a 0.3 kg
    // link rings at 18 krad/s: RK4 needs dt <= 1.1e-4 s).
    let e = load_error(&rigid(
        "2.5e-4",
        "[[obstacles]]\nkind = \"wall\"\nstiffness = 1.0e8\n",
    ));
    println!("{e}");
    assert_eq!(e.element, "dt", "{e}");
    assert!(e.message.contains("omega_c dt must be <= 2"), "{e}");
    assert!(
        runner(&rigid(
            "1.0e-4",
            "[[obstacles]]\nkind = \"wall\"\nstiffness = 1.0e8\n"
        ))
        .substeps
            == 10
    );
}

/// The profile's `motor_torque_noise` reaches the measured motor torque of the runner: the
/// noise is drawn on the command the controller gives at that sample (it used to be added
/// to the previous command, then overwritten by the clean new one, so it never showed). The
/// motion itself does not change: only what the monitors read.
#[test]
fn motor_torque_noise_reaches_the_measured_motor_torque() {
    let body = |on: bool| {
        format!(
            "duration = 0.3\nq0 = [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]\n\
             [controller]\nkind = \"pd_gravity\"\n\
             [trajectory]\nkind = \"sinusoid\"\namplitude = [0.2]\nomega = [3.0]\n\
             [effects]\nmotor_torque_noise = {on}\n"
        )
    };
    let mut robot = lwr4();
    robot.profile.as_mut().unwrap().sensors.motor_torque_noise = 0.4;
    let run = |on: bool| {
        Runner::new(&scenario(&body(on)), robot.clone(), FILE)
            .unwrap()
            .collect()
    };
    let (clean, noisy) = (run(false), run(true));
    let mut worst = 0.0f64;
    let mut sum2 = 0.0;
    let mut count = 0;
    for (a, b) in clean.iter().zip(&noisy) {
        assert_eq!(a.truth.state, b.truth.state, "the noise moved the arm");
        let d = b.measured.tau_m - a.measured.tau_m;
        worst = worst.max(d.amax());
        sum2 += d.norm_squared();
        count += N;
    }
    let rms = (sum2 / count as f64).sqrt();
    println!("motor torque noise: max {worst:.3} N m, rms {rms:.3} N m (uniform +-0.4: 0.231)");
    assert!(worst <= 0.4 && worst > 0.35, "max {worst}");
    assert!((rms - 0.4 / 3f64.sqrt()).abs() < 0.02, "rms {rms}");
}

/// Computed torque takes the gains it is given (acceleration gains, 1/s^2 and 1/s): with
/// `kp = 100`, `kd = 20` the error follows `e0 (1 + 10 t) exp(-10 t)`, not the default
/// bandwidth's (they used to be ignored).
#[test]
fn computed_torque_takes_explicit_gains() {
    let q0 = v(BENT);
    let mut r = runner(&format!(
        "rigid = true\nfrictionless = true\nduration = 0.5\nq0 = {}\n\
         [controller]\nkind = \"computed_torque\"\nkp = [100.0]\nkd = [20.0]\n",
        toml_list(&q0)
    ));
    let e0 = v([0.05, -0.04, 0.03, 0.05, -0.05, 0.04, 0.03]);
    r.sim.state = SimState::at_rest(q0 + e0);
    let mut worst = 0.0f64;
    for s in r.collect() {
        let t = s.measured.t;
        let expected = e0 * ((1.0 + 10.0 * t) * (-10.0 * t).exp());
        let e = s.truth.state.q - q0;
        worst = worst.max(((e - expected).abs().component_div(&e0.abs())).max());
    }
    println!("computed torque, kp = 100, kd = 20: max relative departure {worst:.2e}");
    assert!(worst < 0.01, "relative departure {worst}");
}

/// A quintic of no duration is a step at its start, never the NaN of 0/0.
#[test]
fn a_quintic_of_no_duration_is_a_step() {
    let q = Quintic::<N> {
        q0: v([0.0; N]),
        q1: v([1.0; N]),
        t0: 1.0,
        duration: 0.0,
    };
    let zero = V::zeros();
    assert_eq!(q.sample(0.5), (v([0.0; N]), zero, zero));
    assert_eq!(q.sample(1.0), (v([1.0; N]), zero, zero));
    assert_eq!(q.sample(2.0), (v([1.0; N]), zero, zero));
}

/// Outside the effects window the monitors have the model they know, the robot without the
/// payload: the unknown payload is an external torque there as inside (it used to be in the
/// monitors' model outside the window, and vanish from their residual).
#[test]
fn the_payload_is_unknown_to_the_monitors_outside_the_window_too() {
    let mut r = runner(
        "duration = 3.0\nq0 = [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]\n\
         [controller]\nkind = \"pd_gravity\"\n\
         [effects]\nwindow = [1.0, 2.0]\n\
         [payload]\nlink = \"lwr_flange\"\nmass = 2.0\ncom = [0.0, 0.0, 0.03]\n\
         [[monitor]]\nname = \"m\"\nmethod = \"momentum_observer\"\ngain = 50.0\n",
    );
    let samples = r.collect();
    let mu = |t: f64| {
        let s = samples
            .iter()
            .find(|s| s.measured.t >= t)
            .expect("a sample at that time");
        s.outputs[0].mu
    };
    for t in [0.9, 1.9, 2.9] {
        let mu = mu(t);
        println!("t = {t} s: max |mu_i| = {:.3} N m", mu.amax());
        // The payload's weight on the shoulder at this pose: about 2 kg x 9.81 x 0.5 m.
        assert!(
            mu.amax() > 5.0,
            "the payload is in the monitors' model at {t} s"
        );
    }
}

/// A link whose collision geometry is all meshes cannot be touched (the simulator loads
/// primitives only): with an obstacle in the scene that is an error naming the link, where a
/// wall used to pass through it without a word. Free motion and payloads still run.
#[test]
fn mesh_only_links_are_named_when_an_obstacle_could_touch_them() {
    let mut robot = lwr4();
    for c in robot
        .collisions
        .iter_mut()
        .filter(|c| c.link == "lwr_link_4")
    {
        c.shape = collisense_model::Shape::Mesh {
            filename: "package://lwr/link4.stl".into(),
            path: None,
            scale: Vec3::new(1.0, 1.0, 1.0),
        };
    }
    assert_eq!(robot.mesh_only_links(), vec!["lwr_link_4".to_string()]);
    let body = "duration = 0.01\nq0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\
                [controller]\nkind = \"pd_gravity\"\nomega = 30.0\nzeta = 1.0\n\
                [trajectory]\nkind = \"hold\"\n";
    let wall = format!("{body}[[obstacles]]\nkind = \"wall\"\nposition = [0.3, 0.0, 0.6]\n");
    let e = match Runner::new(&scenario(&wall), robot.clone(), FILE) {
        Ok(_) => panic!("a wall that cannot touch lwr_link_4 loaded"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("lwr_link_4") && e.contains("mesh"), "{e}");
    Runner::new(&scenario(body), robot, FILE).expect("free motion needs no contact geometry");
}

/// An energy observer's one threshold may be written as a number or a one-entry list (the
/// list form used to be refused as "1 entries, the robot has 7 joints").
#[test]
fn an_energy_observer_takes_one_threshold_in_either_form() {
    for th in ["5.0", "[5.0]"] {
        runner(&format!(
            "duration = 0.01\nq0 = [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]\n\
             [controller]\nkind = \"pd_gravity\"\n\
             [[monitor]]\nmethod = \"energy_observer\"\ntorque = \"joint\"\nthresholds = {th}\n"
        ));
    }
}
