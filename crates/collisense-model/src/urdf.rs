//! URDF -> core [`Model`]: movable joints numbered depth first in URDF tree order, child
//! joints visited by name as Pinocchio's `buildModelFromUrdf` (through urdfdom) does,
//! fixed joints merged into their parent body. A `<mimic>` joint is loaded as a joint of its
//! own, as Pinocchio's default parser does (and as `joint_states` publishes it); the coupling
//! is not imposed.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use collisense_core::spatial::{Inertia, Mat3, Transform, Vec3};
use collisense_core::{Joint, JointType, Limits, Model, ModelError, STANDARD_GRAVITY};
use nalgebra::SymmetricEigen;

use crate::error::LoadError;
use crate::geometry::{CollisionShape, Shape};
use crate::{Friction, LinkFrame, Robot};

/// Where each element sits in the file (urdf-rs carries no positions).
struct Positions<'a> {
    links: HashMap<&'a str, (u32, bool)>,
    joints: HashMap<&'a str, u32>,
}

fn pos_line(doc: &roxmltree::Document, node: roxmltree::Node) -> u32 {
    doc.text_pos_at(node.range().start).row
}

/// Attributes that hold three numbers, by element.
const VECTOR_ATTRIBUTES: [(&str, &str); 5] = [
    ("origin", "xyz"),
    ("origin", "rpy"),
    ("axis", "xyz"),
    ("box", "size"),
    ("mesh", "scale"),
];

/// Attributes that hold one number, by element, and whether it must be >= 0.
const NUMBER_ATTRIBUTES: [(&str, &str, bool); 18] = [
    // Its sign is checked with the inertia, naming the link.
    ("mass", "value", false),
    ("inertia", "ixx", false),
    ("inertia", "ixy", false),
    ("inertia", "ixz", false),
    ("inertia", "iyy", false),
    ("inertia", "iyz", false),
    ("inertia", "izz", false),
    ("limit", "lower", false),
    ("limit", "upper", false),
    ("limit", "effort", true),
    ("limit", "velocity", true),
    ("cylinder", "radius", true),
    ("cylinder", "length", true),
    ("sphere", "radius", true),
    ("capsule", "radius", true),
    ("capsule", "length", true),
    ("dynamics", "damping", true),
    ("dynamics", "friction", true),
];

/// Checks every element's numbers where urdf-rs would read them loosely: its vector reader
/// drops what does not parse (`xyz="0 0 100 mm"` read as 100 m, `rpy="0 0 90 deg"` as 90
/// rad), and a negative or nan limit became "unlimited". Unexpanded xacro is refused too: its
/// macros would silently be missing from the robot.
fn check_attributes(doc: &roxmltree::Document, file: &str) -> Result<(), LoadError> {
    // URDF 1.2 makes a limit's `velocity` optional (unlimited when omitted).
    let version = doc.root_element().attribute("version").and_then(|v| {
        let (major, minor) = v.trim().split_once('.')?;
        Some((major.parse::<u32>().ok()?, minor.parse::<u32>().ok()?))
    });
    let velocity_optional = version.is_some_and(|v| v >= (1, 2));
    for node in doc.root_element().descendants().filter(|n| n.is_element()) {
        let tag = node.tag_name().name();
        let at = |attr: &str, value: &str, what: &str| {
            LoadError::new(
                file,
                Some(pos_line(doc, node)),
                format!("<{tag} {attr}=\"{value}\">"),
                what.to_owned(),
            )
        };
        if node
            .tag_name()
            .namespace()
            .is_some_and(|ns| ns.contains("xacro"))
        {
            return Err(LoadError::new(
                file,
                Some(pos_line(doc, node)),
                format!("<xacro:{tag}>"),
                "unexpanded xacro: run `xacro` on the file first",
            ));
        }
        for a in node.attributes() {
            if a.value().contains("${") || a.value().contains("$(") {
                return Err(at(
                    a.name(),
                    a.value(),
                    "unexpanded xacro expression: run `xacro` on the file first",
                ));
            }
        }
        // The URDF spec before 1.2 requires a joint limit's `velocity` (and `effort`);
        // urdf-rs reports a missing one without a line. Zero is how a file says "unknown".
        if tag == "limit"
            && !velocity_optional
            && node
                .parent_element()
                .is_some_and(|p| p.has_tag_name("joint"))
            && node.attribute("velocity").is_none()
        {
            return Err(LoadError::new(
                file,
                Some(pos_line(doc, node)),
                "<limit>",
                "missing `velocity` (the URDF spec before version 1.2 requires it; write velocity=\"0\" if unknown)",
            ));
        }
        for (_, attr) in VECTOR_ATTRIBUTES.iter().filter(|(t, _)| *t == tag) {
            let Some(v) = node.attribute(*attr) else {
                continue;
            };
            let numbers: Vec<Option<f64>> = v.split_whitespace().map(|x| x.parse().ok()).collect();
            if numbers.len() != 3 || numbers.iter().any(|x| !x.is_some_and(f64::is_finite)) {
                return Err(at(
                    attr,
                    v,
                    "expected three finite numbers (in m and rad, no units)",
                ));
            }
            // A box's size is its extents (a mesh's scale may be negative: a mirror).
            if tag == "box" && numbers.iter().any(|x| x.is_some_and(|x| x < 0.0)) {
                return Err(at(attr, v, "must be >= 0"));
            }
        }
        for (_, attr, nonneg) in NUMBER_ATTRIBUTES.iter().filter(|(t, _, _)| *t == tag) {
            let Some(v) = node.attribute(*attr) else {
                continue;
            };
            match v.trim().parse::<f64>() {
                Ok(x) if x.is_finite() && (!nonneg || x >= 0.0) => {}
                Ok(x) if x.is_finite() => return Err(at(attr, v, "must be >= 0")),
                _ => {
                    return Err(at(
                        attr,
                        v,
                        "expected a finite number (SI units, no suffix)",
                    ));
                }
            }
        }
    }
    Ok(())
}

/// A link's `<inertial>` of zero mass and zero inertia: no inertial at all (a frame such as
/// `world` or `tool0`, as Pinocchio reads it).
fn empty_inertial(inertial: roxmltree::Node) -> bool {
    let zero = |tag: &str, attrs: &[&str]| {
        inertial
            .children()
            .find(|c| c.has_tag_name(tag))
            .is_some_and(|c| {
                attrs.iter().all(|a| {
                    c.attribute(*a)
                        .is_none_or(|v| v.trim().parse::<f64>() == Ok(0.0))
                })
            })
    };
    zero("mass", &["value"]) && zero("inertia", &["ixx", "ixy", "ixz", "iyy", "iyz", "izz"])
}

/// First pass with roxmltree: checks the file's structure and remembers line numbers and
/// the presence of elements that urdf-rs fills with silent defaults.
fn check_structure<'a>(
    doc: &'a roxmltree::Document<'a>,
    file: &str,
) -> Result<Positions<'a>, LoadError> {
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(LoadError::new(
            file,
            Some(pos_line(doc, root)),
            format!("<{}>", root.tag_name().name()),
            "the root element must be <robot>",
        ));
    }
    check_attributes(doc, file)?;
    let mut links = HashMap::new();
    let mut joints = HashMap::new();
    for node in root.children().filter(|n| n.is_element()) {
        let line = pos_line(doc, node);
        match node.tag_name().name() {
            "link" => {
                let name = node.attribute("name").ok_or_else(|| {
                    LoadError::new(file, Some(line), "<link>", "missing attribute `name`")
                })?;
                let has_inertial = node
                    .children()
                    .any(|c| c.has_tag_name("inertial") && !empty_inertial(c));
                if let Some(inertial) = node.children().find(|c| c.has_tag_name("inertial")) {
                    let iline = pos_line(doc, inertial);
                    let el = format!("<link name=\"{name}\"> <inertial>");
                    if !inertial.children().any(|c| c.has_tag_name("mass")) {
                        return Err(LoadError::new(file, Some(iline), el, "missing <mass>"));
                    }
                    if !inertial.children().any(|c| c.has_tag_name("inertia")) {
                        return Err(LoadError::new(file, Some(iline), el, "missing <inertia>"));
                    }
                }
                if links.insert(name, (line, has_inertial)).is_some() {
                    return Err(LoadError::new(
                        file,
                        Some(line),
                        format!("<link name=\"{name}\">"),
                        "duplicate link name",
                    ));
                }
            }
            "joint" => {
                let name = node.attribute("name").ok_or_else(|| {
                    LoadError::new(file, Some(line), "<joint>", "missing attribute `name`")
                })?;
                let el = format!("<joint name=\"{name}\">");
                let kind = node.attribute("type").unwrap_or("");
                match kind {
                    "revolute" | "continuous" | "prismatic" | "fixed" => {}
                    "floating" | "planar" | "spherical" => {
                        return Err(LoadError::new(
                            file,
                            Some(line),
                            el,
                            format!(
                                "joint type '{kind}' is not supported (fixed-base trees of revolute, continuous, prismatic and fixed joints)"
                            ),
                        ));
                    }
                    other => {
                        return Err(LoadError::new(
                            file,
                            Some(line),
                            el,
                            format!("unknown joint type '{other}'"),
                        ));
                    }
                }
                for tag in ["parent", "child"] {
                    match node.children().find(|c| c.has_tag_name(tag)) {
                        Some(c) if c.attribute("link").is_some() => {}
                        _ => {
                            return Err(LoadError::new(
                                file,
                                Some(line),
                                el,
                                format!("missing <{tag} link=\"...\"/>"),
                            ));
                        }
                    }
                }
                if matches!(kind, "revolute" | "prismatic")
                    && !node.children().any(|c| c.has_tag_name("limit"))
                {
                    return Err(LoadError::new(
                        file,
                        Some(line),
                        el,
                        format!("a {kind} joint needs a <limit> element"),
                    ));
                }
                if joints.insert(name, line).is_some() {
                    return Err(LoadError::new(file, Some(line), el, "duplicate joint name"));
                }
            }
            _ => {}
        }
    }
    Ok(Positions { links, joints })
}

fn pose(p: &urdf_rs::Pose) -> Transform {
    Transform::from_xyz_rpy(Vec3::from(p.xyz.0), Vec3::from(p.rpy.0))
}

/// Link inertia (origin form, link frame) after validating it; `None` for a massless link.
fn link_inertia(
    link: &urdf_rs::Link,
    has_inertial: bool,
    file: &str,
    line: u32,
) -> Result<Option<Inertia>, LoadError> {
    if !has_inertial {
        return Ok(None);
    }
    let el = format!("<link name=\"{}\"> <inertial>", link.name);
    let m = link.inertial.mass.value;
    let t = &link.inertial.inertia;
    let values = [m, t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    if values.iter().any(|v| !v.is_finite()) {
        return Err(LoadError::new(
            file,
            Some(line),
            el,
            "mass and inertia must be finite",
        ));
    }
    if m <= 0.0 {
        return Err(LoadError::new(
            file,
            Some(line),
            el,
            format!("non-physical mass {m} (must be > 0)"),
        ));
    }
    let i = Mat3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let e = SymmetricEigen::new(i).eigenvalues;
    let scale = i.abs().max().max(f64::MIN_POSITIVE);
    let tol = 1e-9 * scale;
    // Zero principal moments are a point mass (or a rod): physical, as in the core. Whether
    // M(q) stays invertible is the whole model's question, checked once it is built.
    if e.iter().any(|&x| x < -tol) {
        return Err(LoadError::new(
            file,
            Some(line),
            el,
            format!(
                "inertia has a negative principal moment ({:.6e}, {:.6e}, {:.6e})",
                e[0], e[1], e[2]
            ),
        ));
    }
    if e[0] + e[1] < e[2] - tol || e[0] + e[2] < e[1] - tol || e[1] + e[2] < e[0] - tol {
        return Err(LoadError::new(
            file,
            Some(line),
            el,
            format!(
                "principal moments {:.6e}, {:.6e}, {:.6e} violate the triangle inequality (each must be at most the sum of the other two)",
                e[0], e[1], e[2]
            ),
        ));
    }
    // Inertia given about the COM, axes rotated by the inertial origin rpy.
    let frame = pose(&link.inertial.origin);
    let i_com = frame.rot * i * frame.rot.transpose();
    Ok(Some(Inertia::from_com(m, frame.trans, i_com)))
}

/// Resolves a mesh file name: `package://pkg/rest` by searching upwards from the URDF's
/// directory for a folder named `pkg`; relative paths against the URDF's directory.
fn resolve_mesh(filename: &str, base: Option<&Path>) -> Option<PathBuf> {
    let base = base?;
    if let Some(rest) = filename.strip_prefix("package://") {
        let (pkg, tail) = rest.split_once('/')?;
        let mut dir = Some(base);
        while let Some(d) = dir {
            let candidate = d.join(pkg).join(tail);
            if candidate.exists() {
                return Some(candidate);
            }
            if d.file_name().is_some_and(|n| n == pkg) && d.join(tail).exists() {
                return Some(d.join(tail));
            }
            dir = d.parent();
        }
        None
    } else {
        let p = Path::new(filename.strip_prefix("file://").unwrap_or(filename));
        let candidate = if p.is_absolute() {
            p.to_path_buf()
        } else {
            base.join(p)
        };
        candidate.exists().then_some(candidate)
    }
}

fn shape(g: &urdf_rs::Geometry, base: Option<&Path>) -> Shape {
    match g {
        urdf_rs::Geometry::Box { size } => Shape::Box {
            half_extents: Vec3::from(size.0) * 0.5,
        },
        urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
        urdf_rs::Geometry::Mesh { filename, scale } => Shape::Mesh {
            filename: filename.clone(),
            path: resolve_mesh(filename, base),
            scale: scale
                .as_ref()
                .map(|s| Vec3::from(s.0))
                .unwrap_or_else(|| Vec3::new(1.0, 1.0, 1.0)),
        },
    }
}

/// Parses URDF text into a [`Robot`]; `file` names it in errors and `base` is the directory
/// for mesh paths.
pub fn robot_from_urdf_str<const N: usize>(
    text: &str,
    file: &str,
    base: Option<&Path>,
) -> Result<Robot<N>, LoadError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let pos = e.pos();
        LoadError::new(file, Some(pos.row), "", format!("XML error: {e}"))
    })?;
    let positions = check_structure(&doc, file)?;
    let urdf = urdf_rs::read_from_string(text)
        .map_err(|e| LoadError::new(file, None, "<robot>", format!("URDF error: {e}")))?;

    let links: HashMap<&str, &urdf_rs::Link> =
        urdf.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    let mut children: BTreeMap<&str, Vec<&urdf_rs::Joint>> = BTreeMap::new();
    for j in &urdf.joints {
        let line = positions.joints.get(j.name.as_str()).copied();
        let el = format!("<joint name=\"{}\">", j.name);
        for l in [&j.parent.link, &j.child.link] {
            if !links.contains_key(l.as_str()) {
                return Err(LoadError::new(
                    file,
                    line,
                    &el,
                    format!("refers to link '{l}', which does not exist"),
                ));
            }
        }
        if j.parent.link == j.child.link {
            return Err(LoadError::new(
                file,
                line,
                &el,
                "parent and child are the same link (a loop)",
            ));
        }
        if let Some(other) = parent_joint.insert(j.child.link.as_str(), j) {
            return Err(LoadError::new(
                file,
                line,
                &el,
                format!(
                    "link '{}' already has parent joint '{}' (a loop: URDF must be a tree)",
                    j.child.link, other.name
                ),
            ));
        }
        children.entry(j.parent.link.as_str()).or_default().push(j);
    }
    for list in children.values_mut() {
        list.sort_by(|a, b| a.name.cmp(&b.name));
    }
    let roots: Vec<&str> = urdf
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !parent_joint.contains_key(l))
        .collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(LoadError::new(
                file,
                None,
                "<robot>",
                "no root link: the joints form a loop",
            ));
        }
        [a, b, ..] => {
            let line = positions.links.get(b).map(|p| p.0);
            return Err(LoadError::new(
                file,
                line,
                format!("<link name=\"{b}\">"),
                format!(
                    "a second root link (besides '{a}'): every link but one must be the child of a joint"
                ),
            ));
        }
    };

    // Depth-first walk: body of each link and its placement in that body's frame. A
    // movable joint gets its index when it is visited (pre-order), not when it is queued.
    enum Visit<'a> {
        Link {
            link: &'a str,
            body: Option<usize>,
            placement: Transform,
        },
        Joint {
            joint: &'a urdf_rs::Joint,
            parent: Option<usize>,
            origin: Transform,
        },
    }
    let mut stack = vec![Visit::Link {
        link: root,
        body: None,
        placement: Transform::IDENTITY,
    }];
    let mut frames = Vec::new();
    let mut joints: Vec<Joint> = Vec::new();
    let mut joint_names = Vec::new();
    let mut joint_friction = Vec::new();
    let mut joint_lines = Vec::new();
    let mut body_links = Vec::new();
    let mut body_mass_known: Vec<bool> = Vec::new();
    let mut base_inertia = Inertia::ZERO;
    let mut collisions = Vec::new();
    while let Some(visit) = stack.pop() {
        let (link, body, placement) = match visit {
            Visit::Link {
                link,
                body,
                placement,
            } => (link, body, placement),
            Visit::Joint {
                joint: j,
                parent,
                origin,
            } => {
                let jline = positions.joints.get(j.name.as_str()).copied();
                let el = format!("<joint name=\"{}\">", j.name);
                let kind = match j.joint_type {
                    urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                        JointType::Revolute
                    }
                    urdf_rs::JointType::Prismatic => JointType::Prismatic,
                    urdf_rs::JointType::Fixed => {
                        stack.push(Visit::Link {
                            link: j.child.link.as_str(),
                            body: parent,
                            placement: origin,
                        });
                        continue;
                    }
                    _ => return Err(LoadError::new(file, jline, el, "unsupported joint type")),
                };
                let axis = Vec3::from(j.axis.xyz.0);
                if !(axis.iter().all(|x| x.is_finite()) && axis.norm() > 1e-12) {
                    return Err(LoadError::new(
                        file,
                        jline,
                        el,
                        "<axis> is zero or not finite",
                    ));
                }
                let lim = &j.limit;
                let unknown_as_inf = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
                let limits = if j.joint_type == urdf_rs::JointType::Continuous {
                    Limits {
                        velocity: unknown_as_inf(lim.velocity),
                        effort: unknown_as_inf(lim.effort),
                        ..Limits::NONE
                    }
                } else {
                    if !(lim.lower <= lim.upper) {
                        return Err(LoadError::new(
                            file,
                            jline,
                            el,
                            format!("<limit> lower {} is above upper {}", lim.lower, lim.upper),
                        ));
                    }
                    // `lower = upper = 0` is what a <limit> without a range reads as (and
                    // some exporters write): an unknown range, as zero velocity and effort
                    // are unknown. Taken literally, every sample 0.5 rad off zero would be
                    // refused.
                    let (lower, upper) = if lim.lower == 0.0 && lim.upper == 0.0 {
                        (f64::NEG_INFINITY, f64::INFINITY)
                    } else {
                        (lim.lower, lim.upper)
                    };
                    Limits {
                        lower,
                        upper,
                        velocity: unknown_as_inf(lim.velocity),
                        effort: unknown_as_inf(lim.effort),
                    }
                };
                if joints.len() == N {
                    let count = urdf
                        .joints
                        .iter()
                        .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
                        .count();
                    return Err(LoadError::new(
                        file,
                        None,
                        "<robot>",
                        format!("{count} movable joints exceed the capacity of {N}"),
                    ));
                }
                let b = joints.len();
                joints.push(Joint {
                    parent,
                    kind,
                    axis,
                    placement: origin,
                    inertia: Inertia::ZERO,
                    limits,
                });
                joint_names.push(j.name.clone());
                joint_friction.push(j.dynamics.as_ref().map_or_else(Friction::default, |d| {
                    Friction {
                        coulomb: d.friction,
                        viscous: d.damping,
                        ..Friction::default()
                    }
                }));
                joint_lines.push(jline);
                body_links.push(j.child.link.clone());
                body_mass_known.push(false);
                (j.child.link.as_str(), Some(b), Transform::IDENTITY)
            }
        };
        let l = links[link];
        let (line, has_inertial) = positions.links.get(link).copied().unwrap_or((0, false));
        if let Some(inertia) = link_inertia(l, has_inertial, file, line)? {
            let inertia = inertia.transformed(&placement);
            match body {
                Some(b) => {
                    joints[b].inertia += inertia;
                    body_mass_known[b] = true;
                }
                None => base_inertia += inertia,
            }
        }
        for c in &l.collision {
            collisions.push(CollisionShape {
                link: link.to_owned(),
                body,
                placement: placement * pose(&c.origin),
                shape: shape(&c.geometry, base),
            });
        }
        frames.push(LinkFrame {
            name: link.to_owned(),
            body,
            placement,
        });
        if let Some(list) = children.get(link) {
            // Push in reverse so the first child (by name) is visited first.
            for j in list.iter().rev() {
                stack.push(Visit::Joint {
                    joint: j,
                    parent: body,
                    origin: placement * pose(&j.origin),
                });
            }
        }
    }
    // Links the walk from the root never reached hang in a loop of joints of their own
    // (a -> b -> a): they, their joints and their masses would be dropped without a word.
    if frames.len() != urdf.links.len() {
        if let Some(l) = urdf
            .links
            .iter()
            .find(|l| !frames.iter().any(|f| f.name == l.name))
        {
            let line = positions.links.get(l.name.as_str()).map(|p| p.0);
            let via = parent_joint
                .get(l.name.as_str())
                .map_or(String::new(), |j| {
                    format!(" (its parent joint '{}' is part of a loop)", j.name)
                });
            return Err(LoadError::new(
                file,
                line,
                format!("<link name=\"{}\">", l.name),
                format!("not connected to the root link '{root}'{via}"),
            ));
        }
    }
    if joints.is_empty() {
        return Err(LoadError::new(
            file,
            None,
            "<robot>",
            "no movable joint (revolute, continuous or prismatic)",
        ));
    }
    // A movable body with no mass anywhere in its subtree makes M(q) singular.
    let n = joints.len();
    let mut subtree_massive = body_mass_known.clone();
    for b in (0..n).rev() {
        if let Some(p) = joints[b].parent {
            subtree_massive[p] = subtree_massive[p] || subtree_massive[b];
        }
    }
    for b in 0..n {
        if !subtree_massive[b] {
            let link = &body_links[b];
            let line = positions.links.get(link.as_str()).map(|p| p.0);
            return Err(LoadError::new(
                file,
                line,
                format!("<link name=\"{link}\">"),
                format!(
                    "missing <inertial>: moved by joint '{}', it and everything it carries would be massless",
                    joint_names[b]
                ),
            ));
        }
    }
    let model = Model::<N>::new(&joints, STANDARD_GRAVITY).map_err(|e| {
        let (j, msg) = describe(&e);
        let (line, el) = match j {
            Some(j) if j < n => (
                joint_lines[j],
                format!("<joint name=\"{}\">", joint_names[j]),
            ),
            _ => (None, "<robot>".to_owned()),
        };
        LoadError::new(file, line, el, msg)
    })?;
    if let Some(j) = singular_joint(&model) {
        return Err(LoadError::new(
            file,
            joint_lines[j],
            format!("<joint name=\"{}\">", joint_names[j]),
            "M(q) is singular: the bodies this joint moves have no inertia along its motion (point masses on its axis?), so no torque determines its acceleration",
        ));
    }
    Ok(Robot {
        name: urdf.name.clone(),
        model,
        joint_names,
        body_links,
        links: frames,
        collisions,
        base_inertia,
        urdf_friction: joint_friction,
        profile: None,
    })
}

/// The first joint whose pivot in the Cholesky factor of `M(q)` vanishes (relative to the
/// largest diagonal entry), at a configuration inside the limits that no robot is built to be
/// singular in: a model whose `M` is singular there is singular everywhere but on a set of
/// measure zero, i.e. structurally (a point mass on a joint axis with nothing else beyond it).
fn singular_joint<const N: usize>(model: &Model<N>) -> Option<usize> {
    let n = model.dof();
    let q = collisense_core::JointVector::<N>::from_fn(|i, _| {
        if i >= n {
            return 0.0;
        }
        let l = model.limits(i);
        // Irrational fractions of the range (or of a turn, for continuous joints).
        let f = (0.5 + 0.618_034 * (i as f64 + 1.0)).fract() * 0.8 + 0.1;
        if l.lower.is_finite() && l.upper.is_finite() {
            l.lower + f * (l.upper - l.lower)
        } else {
            (f - 0.5) * core::f64::consts::TAU
        }
    });
    let mut ws = collisense_core::Workspace::<N>::new();
    let mut m = *collisense_core::dynamics::crba(model, &mut ws, &q);
    let scale = (0..n).map(|i| m[(i, i)].abs()).fold(0.0, f64::max);
    collisense_core::linalg::cholesky_above(&mut m, n, 1e-12 * scale).err()
}

fn describe(e: &ModelError) -> (Option<usize>, String) {
    let joint = match *e {
        ModelError::ParentNotBefore { joint, .. }
        | ModelError::NotDepthFirst { joint }
        | ModelError::ZeroAxis { joint }
        | ModelError::NonFinite { joint, .. }
        | ModelError::NotARotation { joint }
        | ModelError::NonPhysicalMass { joint, .. }
        | ModelError::InertiaNotPositive { joint }
        | ModelError::TriangleInequality { joint }
        | ModelError::BadLimits { joint } => Some(joint),
        _ => None,
    };
    let msg = e.to_string();
    let msg = match msg.split_once(": ") {
        Some((head, rest)) if head.starts_with("joint ") => rest.to_owned(),
        _ => msg,
    };
    (joint, msg)
}
