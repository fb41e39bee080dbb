//! Zero heap allocations in the hot paths: a counting `#[global_allocator]` around the
//! calls. The count is per thread: the test harness's own main thread allocates
//! (bookkeeping for the running test) while the test runs, and on a loaded 2-core
//! machine those allocations used to land inside a measured window.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use collisense_core::detection::{
    Calibration, Detector, FilterBank, HighPassResidual, ThresholdPolicy, detect,
};
use collisense_core::identification::{
    DampingConfig, PayloadEstimator, external_wrench, virtual_wrist_sensor,
};
use collisense_core::isolation::{LinkSurface, Surface, isolate};
use collisense_core::monitor::*;
use collisense_core::spatial::{Transform, Vec3};
use collisense_core::{JointState, JointVector, TorqueSource, Workspace, dynamics, fixtures};

struct Counting;

thread_local! {
    // `const` with a `Cell<usize>`: no lazy initialisation, no destructor, so reading it
    // inside the allocator never allocates itself.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = allocations();
    let r = f();
    (allocations() - before, r)
}

#[test]
fn dynamics_hot_paths_do_not_allocate() {
    let model = fixtures::seven_dof_arm::<7>().expect("fixture");
    let tree = fixtures::random_tree::<7>(3, 7).expect("fixture");
    let mut ws = Workspace::<7>::new();
    let q = JointVector::<7>::from_element(0.4);
    let qd = JointVector::<7>::from_element(-0.3);
    let qdd = JointVector::<7>::from_element(0.2);
    let point = Vec3::new(0.0, 0.0, 0.05);
    for m in [&model, &tree] {
        let (n, _) = count(|| *dynamics::observer_terms(m, &mut ws, &q, &qd).p);
        assert_eq!(n, 0, "fused pass allocated");
        let (n, _) = count(|| *dynamics::rnea(m, &mut ws, &q, &qd, &qdd));
        assert_eq!(n, 0, "rnea allocated");
        let (n, _) = count(|| *dynamics::crba(m, &mut ws, &q));
        assert_eq!(n, 0, "crba allocated");
        let (n, _) = count(|| *dynamics::aba(m, &mut ws, &q, &qd, &qdd));
        assert_eq!(n, 0, "aba allocated");
        let (n, _) = count(|| dynamics::jacobian(m, &mut ws, &q, 6, &point).copied());
        assert_eq!(n, 0, "jacobian allocated");
        let (n, _) = count(|| *dynamics::beta(m, &mut ws, &q, &qd));
        assert_eq!(n, 0, "beta allocated");
        let (n, _) = count(|| *dynamics::coriolis_matrix(m, &mut ws, &q, &qd));
        assert_eq!(n, 0, "coriolis_matrix allocated");
        let (n, _) = count(|| {
            *dynamics::modified_newton_euler(m, &mut ws, &Vec3::zeros(), &q, &qd, &qd, &qdd)
        });
        assert_eq!(n, 0, "mne allocated");
    }

    // Every monitor's step(), detection, isolation and identification.
    let m = &model;
    let g = JointVector::<7>::from_element(50.0);
    let b = JointVector::<7>::from_element(2.0);
    let mut mo = MomentumObserver::new(m, g, TorqueSource::Motor).expect("new");
    let mut lmo = MomentumObserver::new(m, g, TorqueSource::Joint).expect("new");
    let mut tmo = TotalMomentumObserver::new(m, g, b).expect("new");
    let mut mfo = MotorFrictionObserver::new(m, g, b).expect("new");
    let mut vo = VelocityObserver::new(m, g, TorqueSource::Motor).expect("new");
    let mut eo =
        EnergyObserver::<7>::new(25.0, EnergyForm::Total, TorqueSource::Motor).expect("new");
    let mut eok =
        EnergyObserver::<7>::new(25.0, EnergyForm::Kinetic, TorqueSource::Motor).expect("new");
    let mut de = DirectEstimation::new(
        TorqueSource::Motor,
        Acceleration::Differentiated { cutoff_hz: 50.0 },
    )
    .expect("new");
    let mut id = InverseDynamics::new(TorqueSource::Motor);
    let mut at = AbsoluteTorque::new(TorqueSource::Motor);
    let mut tc = TorqueChange::new(TorqueSource::Motor, 100.0).expect("new");
    let mut tube = TorqueTube::new(TorqueSource::Motor, [TubeSample::<7>::default(); 16]);
    let mut ls =
        LinkStateEstimator::new(7, JointVector::<7>::from_element(1e4), 300.0).expect("new");
    let mut fc = FrictionCorrection::new(
        7,
        JointVector::<7>::from_element(0.5),
        JointVector::<7>::from_element(0.1),
        0.02,
        5.0,
    )
    .expect("new");
    let mut fit = FrictionFit::<7>::new(7, 0.05, 5.0).expect("new");
    let thresholds = JointVector::<7>::from_element(0.5);
    let mut detector = Detector::new(
        7,
        ThresholdPolicy::two_level(thresholds * 0.5, thresholds),
        2,
    );
    let mut calibration = Calibration::<7>::new(7);
    let mut high_pass = HighPassResidual::<7>::new();
    let mut bank = FilterBank::<7, 3>::new([(0.1, 5.0), (5.0, 50.0), (50.0, 400.0)]);
    let mut payload = PayloadEstimator::new(*model.gravity());
    let surfaces = [LinkSurface {
        body: 6,
        surface: Surface::Capsule {
            a: Vec3::zeros(),
            b: Vec3::new(0.0, 0.0, 0.1),
            radius: 0.06,
        },
    }];
    let cfg = DampingConfig::default();
    tube.start_run();
    for k in 0..8 {
        let s = JointState {
            t: k as f64 * 1e-3,
            q,
            qd,
            qdd,
            tau_m: qdd * 10.0,
            tau_j: qdd * 9.0,
            q_des: q,
            qd_des: qd,
            qdd_des: qdd,
            theta_dot: qd,
            ..Default::default()
        };
        tube.record(m, &s).expect("record");
    }
    tube.finish_run();
    tube.start_run();
    for k in 0..8 {
        let s = JointState {
            t: k as f64 * 1e-3,
            q,
            qd,
            qdd,
            tau_m: qdd * (10.0 + k as f64),
            tau_j: qdd * 9.0,
            q_des: q,
            qd_des: qd,
            qdd_des: qdd,
            theta_dot: qd,
            ..Default::default()
        };
        let (n, _) = count(|| {
            let r = *mo.step(m, &mut ws, &s).expect("mo");
            lmo.step(m, &mut ws, &s).expect("lmo");
            tmo.step(m, &mut ws, &s).expect("tmo");
            mfo.step(m, &s).expect("mfo");
            vo.step(m, &mut ws, &s).expect("vo");
            eo.step(m, &mut ws, &s).expect("eo");
            eok.step(m, &mut ws, &s).expect("eok");
            de.step(m, &mut ws, &s).expect("de");
            id.step(m, &mut ws, &s).expect("id");
            at.step(m, &s).expect("at");
            tc.step(m, &s).expect("tc");
            tube.step(m, &s).expect("tube");
            ls.step(s.t, &s.q, &s.qd, &s.tau_j).expect("ls");
            fc.step(s.t, &s.qd).expect("fc");
            fit.push(s.t, &s.qd, &r).expect("fit");
            let _ = fit.solve();
            detector.step(s.t, &r, &s.qd, &s.qdd);
            calibration.add(&r);
            let _ = detect(7, &r, &thresholds);
            high_pass.step(7, &r, mo.gain(), 1e-3);
            bank.step(7, &r, 1e-3);
            let iso =
                isolate(m, &mut ws, &s.q, &s.tau_m, &thresholds, &surfaces, &cfg).expect("isolate");
            let w = external_wrench(
                m,
                &mut ws,
                &s.q,
                6,
                &point,
                &s.tau_m,
                Some(&thresholds),
                &cfg,
            )
            .expect("wrench");
            let (_, local) = virtual_wrist_sensor(
                m,
                &mut ws,
                &s.q,
                6,
                &Transform::IDENTITY,
                &s.tau_m,
                None,
                &cfg,
            )
            .expect("vs");
            payload.add(&w, &ws.body_poses()[6].rot);
            (
                iso.link.body,
                local.rank,
                payload.estimate().map(|p| p.mass),
            )
        });
        assert_eq!(
            n, 0,
            "a monitor step, detection, isolation or identification allocated"
        );
    }

    // The counter itself works.
    let (n, v) = count(|| vec![1u8; 16]);
    assert!(n >= 1 && v.len() == 16);
}
