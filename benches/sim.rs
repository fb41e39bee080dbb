//! Simulation speed: the flexible-joint LWR-like arm of `collisense demo` (every Sec. VII-B
//! effect on, the 4.5 kg head in its path, RK4 with the step chosen for the joint and
//! contact stiffness), with no monitor, with the momentum observer, and with every monitor
//! of the demo (residuals only: the scenario sets no thresholds). Each iteration plays the whole 2.6 s scenario; the real-time factor is
//! 2.6 s divided by the median printed.

use std::hint::black_box;
use std::path::PathBuf;

use collisense_model::Robot;
use collisense_sim::{Runner, Scenario};
use criterion::{Criterion, criterion_group, criterion_main};

const N: usize = 7;

fn demo() -> (Scenario, Robot<N>, String) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/scenarios/demo.toml");
    let sc = Scenario::from_file(&path).expect("demo scenario");
    let (urdf, profile) = sc.robot_paths(path.parent().expect("dir"));
    let robot = Robot::<N>::from_urdf(&urdf, profile.as_deref()).expect("lwr4");
    (sc, robot, path.display().to_string())
}

fn bench_sim(c: &mut Criterion) {
    let (sc, robot, file) = demo();
    let mut g = c.benchmark_group("sim_demo_2.6s");
    g.sample_size(10);
    for (name, keep) in [
        ("no_monitor", 0),
        ("momentum_observer", 1),
        ("every_monitor", usize::MAX),
    ] {
        let mut s = sc.clone();
        s.monitor.truncate(keep);
        if keep == 0 {
            s.reaction = None;
        }
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut runner = Runner::new(&s, robot.clone(), &file).expect("runner");
                let mut acc = 0.0;
                runner.run(|x| acc += x.truth.tau_ext[1], |_, _| {});
                black_box(acc)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_sim);
criterion_main!(benches);
