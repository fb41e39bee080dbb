//! Round-trip latency and loss of a running service, measured from the controller's side:
//! publish a joint state at a fixed rate, time until its answer arrives.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use collisense_core::{JointVector, Workspace, dynamics};
use collisense_model::Robot;

use crate::ipc::{self, IpcError, JointStatePublisher, MonitorSubscriber, Names};
use crate::messages::{JointStateMsg, MAX_DOF, fields};

/// Latency figures of one run \[us\], and the loss.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    /// Rate asked for \[Hz\].
    pub rate_hz: f64,
    /// Samples published.
    pub published: u64,
    /// Distinct samples answered.
    pub answered: u64,
    /// Published but never answered.
    pub lost: u64,
    /// Answers with a status other than 0.
    pub flagged: u64,
    /// Publishes more than one period behind schedule (the client could not keep the rate).
    pub late: u64,
    /// Median round trip \[us\].
    pub p50_us: f64,
    /// 99th percentile \[us\].
    pub p99_us: f64,
    /// 99.9th percentile \[us\].
    pub p999_us: f64,
    /// Maximum \[us\].
    pub max_us: f64,
    /// Mean \[us\].
    pub mean_us: f64,
}

/// One period of a smooth motion of every joint at `rate_hz`, with the torques of the
/// robot's own inverse dynamics (so the monitor's residual stays near zero), repeating
/// without a jump.
pub fn trajectory(robot: &Robot<MAX_DOF>, rate_hz: f64, period_s: f64) -> Vec<JointStateMsg> {
    let m = &robot.model;
    let n = m.dof();
    let mut ws = Workspace::<MAX_DOF>::new();
    let samples = (period_s * rate_hz).round().max(1.0) as usize;
    let w = core::f64::consts::TAU / period_s;
    (0..samples)
        .map(|k| {
            let t = k as f64 / rate_hz;
            let mut q = JointVector::<MAX_DOF>::zeros();
            let mut qd = JointVector::<MAX_DOF>::zeros();
            let mut qdd = JointVector::<MAX_DOF>::zeros();
            for i in 0..n {
                let l = m.limits(i);
                let mid = if l.lower.is_finite() && l.upper.is_finite() && l.upper > l.lower {
                    0.5 * (l.lower + l.upper)
                } else {
                    0.0
                };
                let a = 0.3 / (1.0 + i as f64 * 0.2);
                let ph = 0.7 * i as f64;
                q[i] = mid + 0.2 + a * (w * t + ph).sin();
                qd[i] = a * w * (w * t + ph).cos();
                qdd[i] = -a * w * w * (w * t + ph).sin();
            }
            let tau = *dynamics::rnea(m, &mut ws, &q, &qd, &qdd);
            let mut s = JointStateMsg {
                dof: n as u32,
                fields: fields::ALL,
                ..Default::default()
            };
            for i in 0..n {
                s.q[i] = q[i];
                s.qd[i] = qd[i];
                s.qdd[i] = qdd[i];
                s.theta[i] = q[i];
                s.theta_dot[i] = qd[i];
                s.tau_m[i] = tau[i];
                s.tau_j[i] = tau[i];
            }
            s
        })
        .collect()
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

/// Publishes `trajectory` (cycled) on the names at `rate_hz` for `seconds` and times every
/// answer. Returns the figures and every round trip \[us\] (NaN for lost samples).
pub fn measure(
    names: &Names,
    trajectory: &[JointStateMsg],
    rate_hz: f64,
    seconds: f64,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(f64),
) -> Result<(Stats, Vec<f64>), IpcError> {
    let node = ipc::node(&format!("collisense-latency-{}", std::process::id()))?;
    let publisher = JointStatePublisher::open(&node, names)?;
    let answers = MonitorSubscriber::open(&node, names)?;
    // Wait for the service to be there.
    let t_wait = ipc::monotonic_ns();
    while publisher.subscribers() == 0 {
        if ipc::monotonic_ns() - t_wait > 5_000_000_000 || stop.load(Ordering::Relaxed) {
            return Err(IpcError(format!(
                "no service subscribed to {} within 5 s",
                names.joint_state
            )));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let total = (seconds * rate_hz).round() as usize;
    let period = (1e9 / rate_hz) as u64;
    let mut sent_at = vec![0u64; total];
    let mut rtt = vec![f64::NAN; total];
    let mut stats = Stats {
        rate_hz,
        ..Default::default()
    };
    let drain = |rtt: &mut [f64], sent_at: &[u64], stats: &mut Stats| -> Result<bool, IpcError> {
        let mut got = false;
        while let Some(a) = answers.receive()? {
            let now = ipc::monotonic_ns();
            let k = a.seq as usize;
            if k < rtt.len() && rtt[k].is_nan() && sent_at[k] != 0 {
                rtt[k] = (now - sent_at[k]) as f64 * 1e-3;
                stats.answered += 1;
                if a.status != 0 {
                    stats.flagged += 1;
                }
            }
            got = true;
        }
        Ok(got)
    };
    let start = ipc::monotonic_ns() + 1_000_000;
    for k in 0..total {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let due = start + k as u64 * period;
        // Until the sample is due: read answers, sleep when there is time to.
        loop {
            drain(&mut rtt, &sent_at, &mut stats)?;
            let now = ipc::monotonic_ns();
            if now >= due {
                if now > due + period {
                    stats.late += 1;
                }
                break;
            }
            if due - now > 150_000 {
                std::thread::sleep(Duration::from_nanos(due - now - 100_000));
            } else {
                std::hint::spin_loop();
            }
        }
        let mut s = trajectory[k % trajectory.len()];
        s.seq = k as u64;
        s.stamp_ns = start + k as u64 * period;
        sent_at[k] = ipc::monotonic_ns();
        publisher.publish(&s)?;
        stats.published += 1;
        // Spin for the answer (at most until the next sample is due).
        let next = due + period;
        while rtt[k].is_nan() && ipc::monotonic_ns() < next {
            if !drain(&mut rtt, &sent_at, &mut stats)? {
                std::hint::spin_loop();
            }
        }
        if k % 1000 == 0 {
            progress(k as f64 / total as f64);
        }
    }
    // The last answers.
    let end = ipc::monotonic_ns() + 200_000_000;
    while ipc::monotonic_ns() < end && stats.answered < stats.published {
        if !drain(&mut rtt, &sent_at, &mut stats)? {
            std::thread::sleep(Duration::from_micros(200));
        }
    }
    progress(1.0);
    stats.lost = stats.published - stats.answered;
    let mut v: Vec<f64> = rtt[..stats.published as usize]
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    v.sort_by(f64::total_cmp);
    stats.p50_us = percentile(&v, 50.0);
    stats.p99_us = percentile(&v, 99.0);
    stats.p999_us = percentile(&v, 99.9);
    stats.max_us = v.last().copied().unwrap_or(f64::NAN);
    stats.mean_us = if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    };
    rtt.truncate(stats.published as usize);
    Ok((stats, rtt))
}
