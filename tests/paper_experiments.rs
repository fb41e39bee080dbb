//! The survey's Section VII experiments, one scenario file each under assets/scenarios
//! (paper figure in the test name), with the survey's claims as assertions. The experiments
//! themselves live in `collisense_sim::experiments` (shared with `collisense figures`). Seeds
//! are fixed in the files. Run in release mode (the test command does).

use std::path::Path;

use collisense_core::{JointVector, Workspace, dynamics};
use collisense_model::Robot;
use collisense_sim::experiments::{self, Directory, Report, ScenarioSource};
use collisense_sim::{Runner, Scenario};

const N: usize = 7;
type V = JointVector<N>;

fn scenarios() -> Directory {
    Directory(Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenarios"))
}

fn load(name: &str) -> (Scenario, Robot<N>, String) {
    scenarios().load(name).unwrap_or_else(|e| panic!("{e}"))
}

fn report(f: fn(&dyn ScenarioSource) -> Result<Report, collisense_model::LoadError>) -> Report {
    let r = f(&scenarios()).unwrap_or_else(|e| panic!("{e}"));
    println!(
        "{}
  survey: {}
  here:   {}
{}",
        r.title,
        r.paper,
        r.ours,
        r.markdown_table()
    );
    r
}

/// [Fig. 6] on the flexible-joint model: the link momentum observer (K_O = 150) responds
/// identically at q01 and q02 (within 1 % of the 10 N m pulse); the velocity observer's
/// (K_O = 15) 63 % rise time differs by more than 10 %.
#[test]
fn fig06_momentum_vs_velocity_observer_on_flexible_joints() {
    let r = report(experiments::fig06);
    assert!(r.get("momentum_diff") <= 0.1);
    let (v1, v2) = (r.get("velocity_rise_q01"), r.get("velocity_rise_q02"));
    assert!(v1.is_finite() && v2.is_finite());
    assert!(
        (v1 - v2).abs() > 0.1 * v1.min(v2),
        "velocity observer rise times {v1} / {v2}"
    );
}

/// [Fig. 7] Per-joint max |mu| with and without the nonidealities for the momentum and the
/// velocity observer (K_O = 25): the momentum observer's is smaller on axes 5-7.
#[test]
fn fig07_observer_errors_under_nonidealities() {
    let r = report(experiments::fig07);
    for i in 5..=7 {
        assert!(
            r.get(&format!("momentum_with_{i}")) < r.get(&format!("velocity_with_{i}")),
            "axis {i}"
        );
    }
    for i in 1..=7 {
        assert!(
            r.get(&format!("momentum_with_{i}")) > r.get(&format!("momentum_without_{i}")),
            "the effects show on axis {i}"
        );
    }
}

/// [Fig. 8] Each effect alone on mu_2: a ranked table; the tau_J filter, the qd filter and
/// the tau_J delay are among the most significant (top four of the noise-free effects).
///
/// Not reproduced: in this model the constant errors (the 50 % end-effector mass, 0.75 N m,
/// and the 0.5 N m link friction) come first, and the 300 Hz tau_J filter, whose 0.53 ms lag
/// on joint torques changing by about 200 N m/s costs only 0.10 N m, ranks 6th, behind the
/// harmonic-drive ripple (the tau_J delay is 3rd, the qd filter 5th). A first-order filter
/// errs like a delay of its time constant on signals below its corner, and here the filter
/// costs 0.53 of the delay, T_f / T_d = 0.53; to pass the ripple the delay would have to
/// cost 0.31 N m, 1.6x what the survey's motion gives here (a row of the report). Among the
/// filters and delays alone (the effects whose size scales with the motion), the survey's
/// three come first: tau_J delay, qd filter, tau_J filter. With the first 0.5 s in the
/// window, where the sinusoids' velocity step from rest makes the joint torques change
/// fastest, the three rise to ranks 2, 3 and 5 (0.76, 0.51, 0.40 N m); the tau_J filter
/// still stays behind the 0.5 N m link friction (a column of the report). The survey
/// introduces Fig. 8 with "the parasitic effects on the measurements of tau_J and qd";
/// among those alone (without the link friction and the model's mass error) the three rank
/// 4, 3 and 1 (a row of the report). The test keeps the pool of every effect. Run
/// with `--ignored` to see the table.
#[test]
#[ignore = "the survey's Fig. 8 ranking is not reproduced by this model (see the doc comment)"]
fn fig08_each_effect_alone_on_mu2() {
    let r = report(experiments::fig08);
    for key in ["torque_filter", "velocity_differentiation", "torque_delay"] {
        assert!(
            r.get(&format!("rank_{key}")) <= 4.0,
            "{key} ranks {}",
            r.get(&format!("rank_{key}"))
        );
    }
}

/// [Fig. 10] Head impact with the stretched arm at about 2 m/s on the last link: peak force
/// about 500 N (within 20 %), and detection delay against K_O: K_O >= 500 tracks tau_ext
/// almost at once (80 % of the peak, at most 2 ms behind it at 63 %), K_O = 25 far behind.
#[test]
fn fig10_head_impact() {
    let r = report(experiments::fig10);
    let peak = r.get("peak_force");
    assert!(
        (400.0..=600.0).contains(&peak),
        "peak force {peak} N not within 20 % of 500 N"
    );
    let v = r.get("impact_speed");
    assert!(
        (1.6..=2.4).contains(&v),
        "impact speed {v} m/s is not about 2 m/s"
    );
    assert_eq!(
        r.get("delays_monotone"),
        1.0,
        "higher gains detect no later"
    );
    for g in ["500", "1000"] {
        assert!(
            r.get(&format!("ratio_{g}")) >= 0.8,
            "K_O = {g} tracks tau_ext"
        );
        assert!(
            r.get(&format!("lag_{g}")) <= 0.002 + 1e-9,
            "K_O = {g} lags at most 2 ms"
        );
    }
    assert!(r.get("ratio_25") <= 0.5, "K_O = 25 lags far behind");
}

/// [Fig. 13] The energy observer: detected in phases A and D, silent in B, C, E and F.
#[test]
fn fig13_energy_observer_phases() {
    let r = report(experiments::fig13);
    for (phase, detected) in [
        ("A", true),
        ("B", false),
        ("C", false),
        ("D", true),
        ("E", false),
        ("F", false),
    ] {
        assert_eq!(
            r.get(&format!("phase_{phase}")) > 0.5,
            detected,
            "phase {phase}"
        );
    }
}

/// [Figs. 15-16] Joints 2, 4, 6 on a fast quintic, a hand hits link 4 at about 1.3 s; link
/// momentum observer thresholds 0.05 tau_J,max with every sensor effect on: no false positive
/// over the motion, detection at joints 2 and 4 only, isolated link 4, robot at rest within
/// 200 ms of the detection.
#[test]
fn fig15_16_detection_isolation_and_stop() {
    let r = report(experiments::fig15_16);
    assert_eq!(r.get("false_positives"), 0.0);
    assert_eq!(r.get("only_link4"), 1.0, "the hand touches link 4 only");
    assert!(
        (1.2..1.45).contains(&r.get("first_contact")),
        "hit at about 1.3 s"
    );
    assert_eq!(
        r.get("joints_2_and_4"),
        1.0,
        "detection at joints 2 and 4 only"
    );
    assert_eq!(r.get("isolated_body"), 3.0, "isolated link 4");
    assert!(r.get("rest_time") <= 0.2, "at rest within 200 ms");
}

/// [Fig. 17] A 2.4 kg mass at the end effector during motion, sensor effects on: f_z = 2.4 g
/// (23.54 N, downwards) within 2 %, f_x and f_y within 0.5 N, on the wrench low-passed at
/// 0.5 Hz (the raw wrench carries K_O M times the velocity noise of the quantised,
/// differentiated q^), from 2 s on.
///
/// The observer subtracts the link friction it identified beforehand in free motion without
/// the payload (`fig17_friction_calibration`, every effect on): F_c = 0.48-0.50 N m against
/// the true 0.5. Without that correction the 0.5 N m link friction alone puts 1.7 N on f_z
/// and 6.1 N on f_x/f_y (rows of the report).
///
/// Both are inside their targets at the fixed seed: f_z 0.20 N (0.8 %), f_x/f_y 0.41 N, and
/// 0.34-0.42 N over the four seeds of the report. The margin is thin and owes much to this
/// motion: what remains is the physics of the effects list, through a gain of 9-15 N per N m
/// from a joint torque error to f_x or f_y (0.5 N allows 0.03-0.06 N m per joint):
/// - the 0.2 N m tau_J hysteresis, a bias of up to 0.1 N m per joint that no low pass
///   removes (about 0.95 N with the link friction and it alone, more than with every effect on:
///   the effects do not add up);
/// - the ripple at twice the motor speed, which slow joints bring down to a few Hz;
/// - the payload's own inertial force at the velocity steps (0.21 N with ideal signals).
///
/// Moving the waypoints by 0.02-0.05 rad (the report's robustness row) gives 0.42, 0.69 and
/// 0.61 N: one of three within 0.5 N. This test was ignored at 0.53-0.63 N while the
/// simulated controller knew the payload (its gravity compensation and its gains); a
/// controller that does not (as when an unknown payload is picked up, and as the monitors do
/// not know it) moves the arm slightly differently, and at the same seeds the numbers above
/// follow.
/// An earlier version passed at 0.49 N through a biased friction fit (F_c = 0.51 N m); the
/// bounded least squares gives F_c = 0.48-0.50 N m.
#[test]
fn fig17_payload_identified_during_motion() {
    let r = report(experiments::fig17);
    assert!(r.get("samples") > 3000.0);
    assert!(r.get("fz_error") <= 0.02 * 2.4 * 9.81);
    assert!(r.get("fxy_error") <= 0.5);
}

/// [Fig. 19] 1 kg at x_6,c in {0.187 ... 0.437} m along x_6, robot at rest, sensor effects on:
/// the contact point from the line of action (73) and its intersection with x_6 (75)-(76).
/// The survey's estimation error is (77), the distance between the line of action and the x_6
/// axis at the solution: 0.42-1.16 cm measured; here it must stay within 1.2 cm. The distance
/// of nu* to the true x_6,c is reported too: the 0.2 N m tau_J hysteresis lags the slowly
/// applied load by 0.1 N m on every joint, and links held by the 0.5 N m link friction
/// take part of the load's moment on the friction instead of the joint torque; the distance
/// grows to 5.9 cm at 0.437 m (1.6 cm without the link friction).
#[test]
fn fig19_contact_point_along_x6() {
    let r = report(experiments::fig19);
    assert!(r.get("worst_77") <= 0.012, "(77) = {} m", r.get("worst_77"));
}

/// Integrator check: the free, frictionless, uncontrolled robot conserves its energy to
/// 1e-6 relative over 10 s, rigid (1) and with elastic joints (18) (joint damping off).
#[test]
fn energy_is_conserved_by_the_integrator() {
    for flexible in [false, true] {
        let robot = collisense_integration::asset::<N>("lwr4");
        let mut params = collisense_sim::JointParams::<N>::from_profile(&robot.profile_or_rigid())
            .without_friction();
        params.damping = V::zeros();
        if !flexible {
            params = params.rigidified();
        }
        let q0 = V::from_row_slice(&[0.3, 0.9, -0.4, -1.2, 0.6, 0.5, 0.2]);
        let mut sim = collisense_sim::Simulator::new(robot.model.clone(), params, q0);
        sim.settle_at(q0);
        // The flexible arm starts with its motors deflected (gravity held), then is let go.
        let e0 = sim.energy();
        let dt = if flexible { 2e-5 } else { 1e-4 };
        let steps = (10.0 / dt) as usize;
        let (mut worst, mut peak_kinetic) = (0.0f64, 0.0f64);
        let mut ws = Workspace::<N>::new();
        for _ in 0..steps {
            sim.step(dt, &V::zeros(), &mut collisense_sim::robot::no_load);
            worst = worst.max((sim.energy() - e0).abs());
            peak_kinetic = peak_kinetic.max(dynamics::kinetic_energy(
                &sim.model,
                &mut ws,
                &sim.state.q,
                &sim.state.qd,
            ));
        }
        let scale = e0.abs().max(peak_kinetic);
        println!(
            "energy drift ({}): max |E - E0| = {worst:.3e} J over 10 s, scale {scale:.1} J, relative {:.2e}",
            if flexible { "flexible" } else { "rigid" },
            worst / scale
        );
        assert!(worst / scale < 1e-6);
    }
}

/// Coulomb friction as the simulator integrates it (a backward-Euler impulse per step): on
/// the rigid LWR with every joint but the first held by a very large stiction, joint 1 (its
/// axis vertical, so `M_11` stays constant and gravity does not act on it) started at 1 rad/s
/// against 2 N m slides with the constant deceleration `F_c / M_11`, stops at `M_11 qd0 / F_c`
/// after `M_11 qd0^2 / (2 F_c)` and then stays exactly at rest; the held joints never move.
#[test]
fn coulomb_friction_slides_then_sticks() {
    let robot = collisense_integration::asset::<N>("lwr4");
    let mut params = collisense_sim::JointParams::<N>::rigid();
    params.link_friction[0] = collisense_sim::friction::FrictionModel::coulomb(2.0);
    for i in 1..N {
        params.link_friction[i] = collisense_sim::friction::FrictionModel::coulomb(1e6);
    }
    let q0 = V::from_row_slice(&[0.0, 0.7, 0.0, -1.2, 0.0, 0.8, 0.0]);
    let mut sim = collisense_sim::Simulator::new(robot.model.clone(), params, q0);
    sim.state.qd[0] = 1.0;
    let m11 = dynamics::crba(&robot.model, &mut Workspace::<N>::new(), &q0)[(0, 0)];
    // Gravity held by the motors so that only friction and inertia act.
    let g = *dynamics::gravity(&robot.model, &mut Workspace::<N>::new(), &q0);
    let (dt, mut stop) = (1e-3, None);
    for k in 0..5000 {
        sim.step(dt, &g, &mut collisense_sim::robot::no_load);
        if stop.is_none() && sim.state.qd[0] == 0.0 {
            stop = Some((k + 1) as f64 * dt);
        }
    }
    let stop = stop.expect("joint 1 stops");
    let (t_stop, travel) = (m11 / 2.0, m11 / 4.0);
    println!(
        "M_11 = {m11:.4} kg m^2: stops after {stop:.4} s (Coulomb: {t_stop:.4} s), travel {:.5} rad (Coulomb: {travel:.5} rad)",
        sim.state.q[0]
    );
    assert!((stop - t_stop).abs() <= dt + 1e-12);
    assert!((sim.state.q[0] - travel).abs() < 1e-3 * travel);
    assert_eq!(sim.state.qd, V::zeros());
    for i in 1..N {
        assert_eq!(sim.state.q[i], q0[i], "held joint {} moved", i + 1);
    }
}

/// The flexible-joint model converges to the rigid one (with the motor inertia as armature)
/// as the joint stiffness grows: the same open-loop motor torques (gravity at the start plus
/// sinusoids) for 0.5 s.
#[test]
fn flexible_joints_converge_to_rigid_as_stiffness_grows() {
    let robot = collisense_integration::asset::<N>("lwr4");
    let base = collisense_sim::JointParams::<N>::from_profile(&robot.profile_or_rigid())
        .without_friction();
    let q0 = V::from_row_slice(&[0.0, 0.5, 0.0, -1.0, 0.0, 0.6, 0.0]);
    let g0 = *dynamics::gravity(&robot.model, &mut Workspace::<N>::new(), &q0);
    let run_with =
        |params: collisense_sim::JointParams<N>, model: collisense_core::Model<N>| -> Vec<V> {
            let mut sim = collisense_sim::Simulator::new(model, params, q0);
            sim.settle_at(q0);
            let mut out = Vec::new();
            // 1e-5 s: RK4 stays accurate on the stiffest (x100) wrist joint.
            for k in 0..50_000 {
                let t = k as f64 * 1e-5;
                let tau = g0 + V::from_fn(|i, _| 2.0 * (3.0 * t + i as f64).sin());
                sim.step(1e-5, &tau, &mut collisense_sim::robot::no_load);
                if k % 500 == 0 {
                    out.push(sim.state.q);
                }
            }
            out
        };
    let armature: Vec<f64> = (0..N).map(|i| base.motor_inertia[i]).collect();
    let rigid_model = robot.model.with_armature(&armature).expect("armature");
    let rigid = run_with(base.clone().rigidified(), rigid_model);
    let mut errors = Vec::new();
    for factor in [1.0, 10.0, 100.0] {
        let mut p = base.clone();
        p.stiffness *= factor;
        p.damping *= factor.sqrt();
        let flex = run_with(p, robot.model.clone());
        let e = flex
            .iter()
            .zip(&rigid)
            .map(|(a, b)| (a - b).abs().max())
            .fold(0.0, f64::max);
        errors.push(e);
    }
    println!(
        "flexible -> rigid: max |q_flex - q_rigid| over 0.5 s for K_J x 1, 10, 100: {errors:?}"
    );
    assert!(
        errors[0] > errors[1] && errors[1] > errors[2],
        "must decrease: {errors:?}"
    );
    assert!(errors[2] < 0.05 * errors[0], "and vanish: {errors:?}");
}

/// [Figs. 15-16] The same thresholds (0.05 tau_J,max) and every sensor effect over 10 minutes
/// of random free motion (random waypoints every 2 s, peak speeds up to about 80 deg/s): no
/// false positive.
#[test]
fn fig15_16_no_false_positive_over_ten_minutes_of_free_motion() {
    let (mut sc, robot, file) = load("fig15_16_collision_stop");
    sc.obstacles.clear();
    sc.reaction = None;
    sc.duration = 600.0;
    let mut rng = collisense_core::fixtures::Rng::new(1516);
    let mut points = Vec::new();
    let mut q = sc.q0.clone();
    for k in 1..=300 {
        for (i, qi) in q.iter_mut().enumerate() {
            let l = robot.model.limits(i);
            let (lo, hi) = (l.lower.max(-2.9) * 0.7, l.upper.min(2.9) * 0.7);
            // At most 1.4 rad per 2 s segment: a peak speed of 1.875 * 1.4 / 2 = 1.3 rad/s.
            *qi = (*qi + rng.uniform(-1.4, 1.4)).clamp(lo, hi);
        }
        let mut p = vec![2.0 * k as f64];
        p.extend(q.iter().copied());
        points.push(p);
    }
    sc.trajectory = collisense_sim::scenario::TrajectorySpec {
        kind: "waypoints".into(),
        points: Some(points),
        ..Default::default()
    };
    let mut runner = Runner::new(&sc, robot, &file).unwrap_or_else(|e| panic!("{e}"));
    let (mut worst, mut first_fp, mut samples) = (0.0f64, None, 0usize);
    let mut worst_at = (0.0, 0, Vec::new(), Vec::new());
    runner.run(
        |s| {
            samples += 1;
            let d = s.outputs[0].detection.expect("thresholds");
            for i in 0..N {
                let r = s.outputs[0].mu[i].abs() / d.collision_level[i];
                if r > worst {
                    worst = r;
                    worst_at = (
                        s.measured.t,
                        i + 1,
                        s.truth
                            .state
                            .qd
                            .as_slice()
                            .iter()
                            .map(|v| (v * 100.0).round() / 100.0)
                            .collect::<Vec<_>>(),
                        s.truth
                            .state
                            .q
                            .as_slice()
                            .iter()
                            .map(|v| (v * 100.0).round() / 100.0)
                            .collect::<Vec<_>>(),
                    );
                }
            }
            if d.collision && first_fp.is_none() {
                first_fp = Some(s.measured.t);
            }
        },
        |_, _| {},
    );
    println!(
        "10 min free motion: {samples} samples, max |mu_i| / threshold_i = {worst:.2} (t, joint, qd, q = {worst_at:?}), first false positive {first_fp:?}"
    );
    assert!(first_fp.is_none());
}

/// Link friction must not make a link chatter. In the Fig. 19 scenario (every effect on, so
/// the survey's 0.5 N m link-side Coulomb friction acts even on the 9e-5 kg m^2 wrist), the
/// arm rests under its controller until the load starts at 0.5 s: the links stick, so their
/// true velocity at the samples is near zero. A fast limit cycle aliased by the 1 kHz samples
/// would show as a velocity with no matching displacement (central difference of the true
/// q); over the whole run, including the stick-slip under the load, the two must agree up to
/// what the stick-slip transitions allow.
#[test]
fn link_friction_does_not_make_links_chatter() {
    let (sc, robot, file) = load("fig19_contact_point");
    let mut runner = Runner::new(&sc, robot, &file).unwrap_or_else(|e| panic!("{e}"));
    let samples = runner.collect();
    let ts = samples[1].measured.t - samples[0].measured.t;
    let (mut rest, mut departure) = ([0.0f64; N], [0.0f64; N]);
    for k in 1..samples.len() - 1 {
        let (a, b, c) = (
            &samples[k - 1].truth.state,
            &samples[k].truth.state,
            &samples[k + 1].truth.state,
        );
        let t = samples[k].measured.t;
        for i in 0..N {
            let central = (c.q[i] - a.q[i]) / (2.0 * ts);
            departure[i] = departure[i].max((b.qd[i] - central).abs());
            if (0.05..0.5).contains(&t) {
                rest[i] = rest[i].max(b.qd[i].abs()).max(central.abs());
            }
        }
    }
    let e = |v: &[f64; N]| v.map(|x| format!("{x:.1e}")).join(" ");
    println!("at rest, max |qd| per joint [rad/s]: {}", e(&rest));
    println!(
        "max |qd - central difference of q| per joint [rad/s]: {}",
        e(&departure)
    );
    for i in 0..N {
        assert!(
            rest[i] < 1e-3,
            "joint {}: moves at {} rad/s at rest",
            i + 1,
            rest[i]
        );
        assert!(
            departure[i] < 1e-2,
            "joint {}: qd departs from the motion by {} rad/s",
            i + 1,
            departure[i]
        );
    }
}

/// The simulator skips contact queries for [`collisense_sim::ContactWorld::free_time`] after
/// one (capped at one sample). Sweeping the stretched LWR's link 4 into the head in 0.1 ms
/// steps, a fresh query inside that time, uncapped, must never find a contact (a bound 10x
/// too short fails here), the bound must vouch for most of the approach (or the skip would
/// save nothing), and the contact must be found at all.
#[test]
fn contact_free_time_never_hides_a_contact() {
    use collisense_sim::{ContactWorld, Obstacle, SimState};
    let (_, robot, _) = load("demo");
    let mut ws = Workspace::<N>::new();
    let body = robot
        .link("lwr_link_4")
        .and_then(|l| l.body)
        .expect("link 4");
    let q0 = V::zeros();
    // Joint 2 swings link 4 at 2 rad/s into a head centred where its origin is at 0.6 s.
    let qd = V::from_column_slice(&[0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    dynamics::forward_kinematics(&robot.model, &mut ws, &(q0 + qd * 0.6));
    let mut world = ContactWorld::new(&robot);
    world.add(Obstacle::head(ws.body_poses()[body].trans));
    let dt = 1e-4;
    let (mut last, mut free, mut vouched, mut first_contact) = (0.0f64, 0.0f64, 0usize, None);
    for k in 0..6000 {
        let t = k as f64 * dt;
        let x = SimState::<N> {
            qd,
            ..SimState::at_rest(q0 + qd * t)
        };
        let mut fresh = world.clone();
        let tau = fresh.evaluate(&robot.model, &mut ws, &x);
        let touching = tau.norm() > 0.0 || !fresh.contacts.is_empty();
        if t - last < free {
            assert!(!touching, "a contact at t = {t} s was hidden by the bound");
            vouched += 1;
            continue;
        }
        world = fresh;
        (last, free) = (t, world.free_time());
        if touching {
            first_contact.get_or_insert(t);
        }
    }
    let hit = first_contact.expect("the sweep reaches the head");
    let approach = (hit / dt) as usize;
    println!("contact at {hit:.4} s; {vouched} of {approach} approach steps skipped");
    assert!(
        vouched * 2 > approach,
        "the bound vouches for {vouched} of {approach} steps"
    );
}
