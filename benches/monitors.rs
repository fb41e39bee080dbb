//! One criterion bench per monitoring method's `step()` on the Panda (a 1 kHz stream of valid
//! samples, time advancing), the whole pipeline (momentum observer + detection + isolation +
//! identification) free and during a latched collision, and the momentum observer at the
//! capacity the Python bindings use (64), which must cost what the 7-joint one does.

use std::hint::black_box;

use collisense_benches::{asset_model, monitor_states, robot};
use collisense_core::monitor::{
    AbsoluteTorque, Acceleration, DirectEstimation, EnergyForm, EnergyObserver, InverseDynamics,
    JointState, MomentumObserver, MotorFrictionObserver, TorqueChange, TorqueTube,
    TotalMomentumObserver, TubeSample, VelocityObserver,
};
use collisense_core::{JointVector, Model, TorqueSource, Workspace};
use collisense_model::monitors::{Method, Monitor, MonitorConfig, PerJoint, ThresholdSpec};
use criterion::{Criterion, criterion_group, criterion_main};

const DT: f64 = 1e-3;

/// Cycles through `states`, advancing time by DT at every call.
struct Stream<const N: usize> {
    states: Vec<JointState<N>>,
    k: usize,
    t: f64,
}

impl<const N: usize> Stream<N> {
    fn new(model: &Model<N>, tau_ext: f64) -> Self {
        Stream {
            states: monitor_states(model, 1000, tau_ext),
            k: 0,
            t: 0.0,
        }
    }
    /// The next sample, in place (no copy of the state: at capacity 64 it is 6 KB).
    #[inline]
    fn next(&mut self) -> &JointState<N> {
        self.k = (self.k + 1) % self.states.len();
        self.t += DT;
        let s = &mut self.states[self.k];
        s.t = self.t;
        s
    }
}

fn gains<const N: usize>(k: f64) -> JointVector<N> {
    JointVector::from_element(k)
}

fn monitors(c: &mut Criterion) {
    let model = asset_model::<7>("panda");
    let mut ws = Workspace::<7>::new();
    let b = gains::<7>(0.05);
    let mut g = c.benchmark_group("panda_monitor");
    macro_rules! bench {
        ($name:literal, $mon:expr, |$m:ident, $s:ident| $call:expr) => {{
            let mut $m = $mon;
            let mut stream = Stream::new(&model, 0.0);
            g.bench_function($name, |bch| {
                bch.iter(|| {
                    let $s = black_box(stream.next());
                    black_box($call)
                })
            });
        }};
    }
    bench!(
        "momentum_observer",
        MomentumObserver::new(&model, gains(50.0), TorqueSource::Joint).unwrap(),
        |m, s| m.step(&model, &mut ws, s).map(|r| r[0])
    );
    bench!(
        "velocity_observer",
        VelocityObserver::new(&model, gains(50.0), TorqueSource::Joint).unwrap(),
        |m, s| m.step(&model, &mut ws, s).map(|r| r[0])
    );
    bench!(
        "total_momentum_observer",
        TotalMomentumObserver::new(&model, gains(50.0), b).unwrap(),
        |m, s| m.step(&model, &mut ws, s).map(|r| r[0])
    );
    bench!(
        "energy_observer",
        EnergyObserver::<7>::new(25.0, EnergyForm::Kinetic, TorqueSource::Joint).unwrap(),
        |m, s| m.step(&model, &mut ws, s)
    );
    bench!(
        "energy_observer_total",
        EnergyObserver::<7>::new(25.0, EnergyForm::Total, TorqueSource::Joint).unwrap(),
        |m, s| m.step(&model, &mut ws, s)
    );
    bench!(
        "direct_estimation",
        DirectEstimation::<7>::new(
            TorqueSource::Joint,
            Acceleration::Differentiated { cutoff_hz: 30.0 }
        )
        .unwrap(),
        |m, s| m.step(&model, &mut ws, s).map(|r| r[0])
    );
    bench!(
        "inverse_dynamics",
        InverseDynamics::<7>::new(TorqueSource::Joint),
        |m, s| m.step(&model, &mut ws, s).map(|r| r[0])
    );
    bench!(
        "absolute_torque",
        AbsoluteTorque::<7>::new(TorqueSource::Joint),
        |m, s| m.step(&model, s).map(|r| r[0])
    );
    bench!(
        "torque_change",
        TorqueChange::<7>::new(TorqueSource::Joint, 30.0).unwrap(),
        |m, s| m.step(&model, s).map(|r| r[0])
    );
    bench!(
        "motor_friction_observer",
        MotorFrictionObserver::new(&model, gains(50.0), b).unwrap(),
        |m, s| m.step(&model, s).map(|r| r[0])
    );
    // The tube after one recorded run of the stream.
    let mut tube = TorqueTube::new(TorqueSource::Joint, vec![TubeSample::<7>::default(); 1024]);
    let mut rec = Stream::new(&model, 0.0);
    tube.start_run();
    for _ in 0..1000 {
        let s = rec.next();
        tube.record(&model, s).unwrap();
    }
    tube.finish_run();
    bench!("torque_tube", tube, |m, s| m.step(&model, s).map(|r| r[0]));
    g.finish();
}

fn config(isolation: bool, wrench: bool, threshold: f64) -> MonitorConfig {
    MonitorConfig {
        name: Some("mo".into()),
        method: Method::MomentumObserver,
        gain: PerJoint::Scalar(50.0),
        torque: "joint".into(),
        integration: "trapezoid".into(),
        thresholds: Some(ThresholdSpec::Values(PerJoint::Scalar(threshold))),
        contact_thresholds: None,
        debounce: 1,
        isolation,
        wrench_link: wrench.then(|| "panda_link8".into()),
        cutoff_hz: 0.0,
        friction_correction: None,
    }
}

fn pipeline(c: &mut Criterion) {
    let r = robot::<7>("panda");
    let surfaces = r.link_surfaces(true);
    let mut ws = Workspace::<7>::new();
    let mut g = c.benchmark_group("panda_pipeline");
    for (name, tau_ext, threshold) in [("free", 0.0, 1e3), ("collision", 5.0, 1.0)] {
        let mut m = Monitor::new(&r, &config(true, true, threshold), "bench", 0).unwrap();
        let mut stream = Stream::new(&r.model, tau_ext);
        // Let the residual converge (and the collision latch).
        for _ in 0..200 {
            let s = stream.next();
            m.step(&r, &mut ws, s, &surfaces).unwrap();
        }
        g.bench_function(name, |b| {
            b.iter(|| {
                let s = black_box(stream.next());
                black_box(m.step(&r, &mut ws, s, &surfaces).map(|o| o.mu[0]))
            })
        });
    }
    g.finish();
}

fn capacity(c: &mut Criterion) {
    // The same Panda at the bindings' capacity: only the first 7 entries may be touched.
    let m64 = asset_model::<64>("panda");
    let mut ws = Workspace::<64>::new();
    let mut mo = MomentumObserver::new(&m64, gains(50.0), TorqueSource::Joint).unwrap();
    let mut stream = Stream::new(&m64, 0.0);
    c.bench_function("panda_monitor_capacity64/momentum_observer", |b| {
        b.iter(|| {
            let s = black_box(stream.next());
            black_box(mo.step(&m64, &mut ws, s).map(|r| r[0]))
        })
    });
}

criterion_group!(benches, monitors, pipeline, capacity);
criterion_main!(benches);
