//! Collision isolation (Sec. IV-B): the contact link by (58) generalised to trees, the
//! wrench at the contact link's frame (61), the line of action of a pure contact force
//! (62)-(64), and its intersection with the link surface: the push (A) and pull (B)
//! candidates of Fig. 5; or, where the contact lies on a known axis of the link, the point on
//! it (75)-(77).

mod contact_link;
mod contact_on_axis;
mod line_of_action;
mod surface;

pub use contact_link::{ContactLink, contact_link};
pub use contact_on_axis::{AxisContact, contact_on_axis};
pub use line_of_action::{LineOfAction, line_of_action};
pub use surface::{ConvexPolytope, LinkSurface, MAX_PLANES, Surface};

use crate::error::SampleError;
use crate::identification::{DampingConfig, WrenchEstimate, external_wrench};
use crate::model::{JointVector, Model};
use crate::spatial::Vec3;
use crate::workspace::Workspace;

/// Everything isolation can say about a single contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Isolation<const N: usize> {
    /// The contact link (58) and whether the flagged joints were consistent.
    pub link: ContactLink<N>,
    /// The wrench at the frame of the contact link (61), world-aligned.
    pub wrench: Option<WrenchEstimate>,
    /// Line of action of the force (63)-(64), world coordinates (only from a full-rank
    /// wrench estimate).
    pub line: Option<LineOfAction>,
    /// Candidate contact point A where the force pushes the link (world).
    pub push: Option<Vec3>,
    /// Candidate contact point B where the force pulls the link (world).
    pub pull: Option<Vec3>,
}

/// The wrench at the frame of `body` (61): `F_i^ = (J_i^T)^# mu`, `J_i` the Jacobian of the
/// body frame's origin.
pub fn wrench_at_link<const N: usize>(
    model: &Model<N>,
    ws: &mut Workspace<N>,
    q: &JointVector<N>,
    body: usize,
    mu: &JointVector<N>,
    mu_bound: Option<&JointVector<N>>,
    cfg: &DampingConfig,
) -> Result<WrenchEstimate, SampleError> {
    external_wrench(model, ws, q, body, &Vec3::zeros(), mu, mu_bound, cfg)
}

/// The whole isolation pipeline for one sample: (58), (61), (63)-(64) and the intersection
/// of the line with the surfaces of the contact link among `surfaces` (body frame). The
/// pull/push candidates are the last exit and first entry of the line along the force.
/// The line needs the whole wrench: where the estimate (61) has fewer than 6 independent
/// directions (a link carried by fewer than 6 joints, or a singular pose), the wrench is the
/// minimum-norm one and no line or point is given.
#[allow(clippy::too_many_arguments)]
pub fn isolate<const N: usize>(
    model: &Model<N>,
    ws: &mut Workspace<N>,
    q: &JointVector<N>,
    mu: &JointVector<N>,
    threshold: &JointVector<N>,
    surfaces: &[LinkSurface],
    cfg: &DampingConfig,
) -> Result<Isolation<N>, SampleError> {
    let link = contact_link(model, mu, threshold);
    let mut out = Isolation {
        link,
        wrench: None,
        line: None,
        push: None,
        pull: None,
    };
    let Some(body) = link.body else {
        return Ok(out);
    };
    let w = wrench_at_link(model, ws, q, body, mu, Some(threshold), cfg)?;
    out.wrench = Some(w);
    // (61) loses no information only with J_i of full row rank; the minimum-norm wrench of a
    // rank-deficient J_i has a line of action centimetres to metres off.
    if w.rank < 6 {
        return Ok(out);
    }
    // r_d is relative to the frame origin (world-aligned): shift to world coordinates.
    let Some(rel) = line_of_action(&w.force, &w.moment) else {
        return Ok(out);
    };
    let line = LineOfAction {
        point: rel.point + w.point,
        direction: rel.direction,
    };
    out.line = Some(line);
    let pose = ws.o_m_i[body];
    let origin = pose.inv_act_point(&line.point);
    let dir = pose.rot.tr_mul(&line.direction);
    let mut entry = f64::INFINITY;
    let mut exit = f64::NEG_INFINITY;
    for s in surfaces.iter().filter(|s| s.body == body) {
        if let Some((a, b)) = s.surface.intersect_line(&origin, &dir) {
            entry = entry.min(a);
            exit = exit.max(b);
        }
    }
    if entry.is_finite() && exit.is_finite() {
        out.push = Some(line.point + line.direction * entry);
        out.pull = Some(line.point + line.direction * exit);
    }
    Ok(out)
}
