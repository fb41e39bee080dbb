//! Runs and replays into MCAP: conversions from the core's types to the log's messages.

use collisense_core::JointState;
use collisense_log::{
    ContactMsg, EventMsg, GroundTruthMsg, JointStateMsg, MonitorMsg, Stamp, WrenchMsg,
};
use collisense_model::Robot;
use collisense_model::monitors::MonitorOutput;
use collisense_sim::Truth;

/// Joint capacity of the command line (every built-in robot fits).
pub const N: usize = 16;

fn first<const M: usize>(v: &collisense_core::JointVector<M>, n: usize) -> Vec<f64> {
    v.as_slice()[..n].to_vec()
}

/// A joint state message.
pub fn joint_state(s: &JointState<N>, n: usize) -> JointStateMsg {
    JointStateMsg {
        timestamp: Stamp::from_secs(s.t),
        t: Some(s.t),
        q: first(&s.q, n),
        qd: first(&s.qd, n),
        theta: first(&s.theta, n),
        theta_dot: first(&s.theta_dot, n),
        tau_m: first(&s.tau_m, n),
        tau_j: first(&s.tau_j, n),
    }
}

/// A monitor message.
pub fn monitor(t: f64, o: &MonitorOutput<N>, robot: &Robot<N>) -> MonitorMsg {
    let n = robot.model.dof();
    let dims = if o.scalar { 1 } else { n };
    let d = o.detection.unwrap_or_default();
    let iso = o.isolation;
    let link = iso
        .and_then(|i| i.link.body)
        .map(|b| robot.body_links[b].clone());
    let wrench = iso
        .and_then(|i| i.wrench)
        .map(|w| (link.clone().unwrap_or_default(), w))
        .or_else(|| o.wrench.map(|w| (String::from("wrench_link"), w)));
    MonitorMsg {
        timestamp: Stamp::from_secs(t),
        residual: o.mu.as_slice()[..dims].to_vec(),
        contact: d.contact,
        collision: d.collision,
        collision_joints: d.collision_joints[..dims].to_vec(),
        collision_time: d.collision_time,
        contact_link: link,
        consistent: iso.is_none_or(|i| i.link.consistent),
        wrench: wrench.map(|(link, w)| WrenchMsg {
            link,
            force: w.force.into(),
            moment: w.moment.into(),
            force_bound: w.force_bound.into(),
            moment_bound: w.moment_bound.into(),
            rank: w.rank as u32,
            condition: w.condition,
        }),
        push: iso.and_then(|i| i.push).map(Into::into),
        pull: iso.and_then(|i| i.pull).map(Into::into),
    }
}

/// A ground-truth message.
pub fn truth(t: f64, x: &Truth<N>, robot: &Robot<N>) -> GroundTruthMsg {
    let n = robot.model.dof();
    GroundTruthMsg {
        timestamp: Stamp::from_secs(t),
        tau_ext: first(&x.tau_ext, n),
        q: first(&x.state.q, n),
        qd: first(&x.state.qd, n),
        contacts: x
            .contacts
            .iter()
            .map(|c| ContactMsg {
                link: robot.body_links[c.body].clone(),
                point: c.point.into(),
                force: c.force.into(),
            })
            .collect(),
    }
}

/// An event message.
pub fn event(t: f64, kind: &str, monitor: Option<&str>, text: String) -> EventMsg {
    EventMsg {
        timestamp: Stamp::from_secs(t),
        kind: kind.to_owned(),
        monitor: monitor.map(str::to_owned),
        text,
    }
}
