//! One test per URDF and profile error: each message must name the file, the element and
//! what is wrong.

use collisense_model::{LoadError, Profile, Robot, robot_from_urdf_str};

const INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>"#;

fn link(name: &str) -> String {
    format!(r#"<link name="{name}">{INERTIAL}</link>"#)
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, axis: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><axis xyz="{axis}"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>"#
    )
}

fn robot(body: &str) -> String {
    format!("<robot name=\"t\">\n<link name=\"base\"/>\n{body}\n</robot>")
}

fn load(text: &str) -> Result<Robot<8>, LoadError> {
    robot_from_urdf_str::<8>(text, "test.urdf", None)
}

fn err(text: &str) -> String {
    let e = load(text).expect_err("must fail");
    let s = e.to_string();
    assert!(s.starts_with("test.urdf"), "names the file: {s}");
    s
}

#[test]
fn a_good_two_link_arm_loads() {
    let text = robot(&format!(
        "{}{}{}{}",
        link("l1"),
        link("l2"),
        joint("j1", "revolute", "base", "l1", "0 0 1"),
        joint("j2", "continuous", "l1", "l2", "0 1 0")
    ));
    let r = load(&text).expect("loads");
    assert_eq!(r.joint_names, ["j1", "j2"]);
    assert_eq!(r.model.dof(), 2);
    assert!(r.link("base").expect("base").body.is_none());
}

#[test]
fn missing_inertial_on_a_movable_leaf_is_named() {
    let text = robot(&format!(
        "{}<link name=\"l2\"/>{}{}",
        link("l1"),
        joint("j1", "revolute", "base", "l1", "0 0 1"),
        joint("j2", "revolute", "l1", "l2", "0 0 1")
    ));
    let s = err(&text);
    assert!(
        s.contains("<link name=\"l2\">") && s.contains("missing <inertial>"),
        "{s}"
    );
}

#[test]
fn non_positive_mass_is_named() {
    let text = robot(&format!(
        r#"<link name="l1"><inertial><mass value="-2"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>{}"#,
        joint("j1", "revolute", "base", "l1", "0 0 1")
    ));
    let s = err(&text);
    assert!(
        s.contains("<link name=\"l1\"> <inertial>") && s.contains("mass -2"),
        "{s}"
    );
    let zero = text.replace("value=\"-2\"", "value=\"0\"");
    assert!(err(&zero).contains("mass 0"));
}

#[test]
fn a_negative_principal_moment_is_named() {
    let text = robot(&format!(
        r#"<link name="l1"><inertial><mass value="1"/><inertia ixx="1" iyy="-1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>{}"#,
        joint("j1", "revolute", "base", "l1", "0 0 1")
    ));
    let s = err(&text);
    assert!(
        s.contains("<link name=\"l1\">") && s.contains("negative principal moment"),
        "{s}"
    );
}

/// A link given as a point mass (zero inertia about its centre of mass) is physical, as
/// in the core and in Pinocchio: one 2 kg point 0.5 m out on a revolute joint has
/// `M = m r^2 = 0.5`.
#[test]
fn a_point_mass_link_loads() {
    let text = robot(&format!(
        r#"<link name="l1"><inertial><origin xyz="0.5 0 0"/><mass value="2"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>{}"#,
        joint("j1", "revolute", "base", "l1", "0 0 1")
    ));
    let r = load(&text).expect("a point mass loads");
    let mut ws = collisense_core::Workspace::<8>::new();
    let q = collisense_core::JointVector::<8>::zeros();
    let m = collisense_core::dynamics::crba(&r.model, &mut ws, &q);
    assert!((m[(0, 0)] - 0.5).abs() < 1e-15, "{}", m[(0, 0)]);
}

/// Point masses on the last joint's axis leave that joint nothing to accelerate: `M(q)` is
/// singular at every `q`, and the joint is named.
#[test]
fn a_joint_that_moves_no_inertia_is_named() {
    let text = robot(&format!(
        r#"{}<link name="l2"><inertial><origin xyz="0 0 0.3"/><mass value="1"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>{}{}"#,
        link("l1"),
        joint("j1", "revolute", "base", "l1", "0 1 0"),
        joint("j2", "revolute", "l1", "l2", "0 0 1")
    ));
    let s = err(&text);
    assert!(
        s.contains("<joint name=\"j2\">") && s.contains("M(q) is singular"),
        "{s}"
    );
    // Off the axis the same point mass is fine.
    let off = text.replace("xyz=\"0 0 0.3\"", "xyz=\"0.1 0 0.3\"");
    load(&off).expect("off the axis it loads");
}

#[test]
fn triangle_inequality_violation_is_named() {
    let text = robot(&format!(
        r#"<link name="l1"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>{}"#,
        joint("j1", "revolute", "base", "l1", "0 0 1")
    ));
    let s = err(&text);
    assert!(
        s.contains("<link name=\"l1\">") && s.contains("triangle inequality"),
        "{s}"
    );
}

#[test]
fn unknown_joint_type_is_named() {
    let text = robot(&format!(
        "{}{}",
        link("l1"),
        joint("j1", "hinge", "base", "l1", "0 0 1")
    ));
    let s = err(&text);
    assert!(
        s.contains("<joint name=\"j1\">") && s.contains("unknown joint type 'hinge'"),
        "{s}"
    );
    let floating = robot(&format!(
        "{}{}",
        link("l1"),
        joint("j1", "floating", "base", "l1", "0 0 1")
    ));
    assert!(err(&floating).contains("not supported"));
}

#[test]
fn zero_axis_is_named() {
    let text = robot(&format!(
        "{}{}",
        link("l1"),
        joint("j1", "revolute", "base", "l1", "0 0 0")
    ));
    let s = err(&text);
    assert!(
        s.contains("<joint name=\"j1\">") && s.contains("axis"),
        "{s}"
    );
}

#[test]
fn a_loop_is_named() {
    let text = robot(&format!(
        "{}{}{}{}{}",
        link("l1"),
        link("l2"),
        joint("j1", "revolute", "base", "l1", "0 0 1"),
        joint("j2", "revolute", "l1", "l2", "0 0 1"),
        joint("j3", "revolute", "l2", "l1", "0 0 1")
    ));
    let s = err(&text);
    assert!(
        s.contains("<joint name=\"j3\">") && s.contains("loop"),
        "{s}"
    );
}

#[test]
fn a_second_root_is_named() {
    let text = robot(&format!(
        "{}{}{}",
        link("l1"),
        link("island"),
        joint("j1", "revolute", "base", "l1", "0 0 1")
    ));
    let s = err(&text);
    assert!(s.contains("second root") && s.contains("island"), "{s}");
}

#[test]
fn more_movable_joints_than_the_capacity() {
    let mut body = String::new();
    let mut parent = "base".to_owned();
    for i in 0..9 {
        body += &link(&format!("l{i}"));
        body += &joint(
            &format!("j{i}"),
            "revolute",
            &parent,
            &format!("l{i}"),
            "0 0 1",
        );
        parent = format!("l{i}");
    }
    let s = err(&robot(&body));
    assert!(
        s.contains("9 movable joints exceed the capacity of 8"),
        "{s}"
    );
}

#[test]
fn malformed_xml_gives_a_line() {
    let e = load("<robot name=\"t\">\n<link name=\"a\">\n</robot>").expect_err("bad xml");
    assert!(e.line.is_some(), "{e}");
}

#[test]
fn a_revolute_joint_without_limit_is_named() {
    let text = robot(&format!(
        r#"{}<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint>"#,
        link("l1")
    ));
    let s = err(&text);
    assert!(
        s.contains("<joint name=\"j1\">") && s.contains("<limit>"),
        "{s}"
    );
}

#[test]
fn fixed_joints_are_merged_and_children_ordered_by_name() {
    // Pinocchio (urdfdom) visits child joints by joint name: "a_j" before "z_j".
    let text = robot(&format!(
        "{}{}{}{}{}{}",
        link("l1"),
        link("l2"),
        link("tool"),
        joint("z_j", "revolute", "base", "l1", "0 0 1"),
        joint("a_j", "revolute", "base", "l2", "1 0 0"),
        r#"<joint name="f" type="fixed"><parent link="l1"/><child link="tool"/><origin xyz="0 0 0.5"/></joint>"#
    ));
    let r = load(&text).expect("loads");
    assert_eq!(r.joint_names, ["a_j", "z_j"]);
    let tool = r.link("tool").expect("tool");
    assert_eq!(tool.body, Some(1));
    assert!(
        (r.model.inertia(1).mass - 2.0).abs() < 1e-12,
        "fixed child merged"
    );
}

fn profile(text: &str) -> Result<Profile, LoadError> {
    Profile::from_str_named(text, "p.toml", &["j1".to_owned(), "j2".to_owned()])
}

#[test]
fn unknown_profile_key_is_named() {
    let e = profile("[joints.j1]\nstifness = 3.0\n").expect_err("typo");
    let s = e.to_string();
    assert!(s.starts_with("p.toml:") && s.contains("stifness"), "{s}");
    let e = profile("[sensorz]\nx = 1\n").expect_err("unknown table");
    assert!(e.to_string().contains("sensorz"), "{e}");
}

#[test]
fn profile_joint_not_in_the_urdf_is_named() {
    let e = profile("[joints.elbow]\nstiffness = 3.0\nmotor_inertia = 1.0\n")
        .expect_err("unknown joint");
    let s = e.to_string();
    assert!(
        s.contains("[joints.elbow]") && s.contains("not a movable joint") && s.contains("j1"),
        "{s}"
    );
}

#[test]
fn profile_values_are_validated() {
    let e = profile("[defaults]\nstiffness = -1.0\n").expect_err("negative");
    assert!(
        e.to_string().contains("[defaults]") && e.to_string().contains("stiffness"),
        "{e}"
    );
    let e = profile("[joints.j2]\nstiffness = 100.0\n").expect_err("no motor inertia");
    assert!(
        e.to_string().contains("[joints.j2]") && e.to_string().contains("motor_inertia"),
        "{e}"
    );
    let e = profile("[joints.j1.motor_friction]\ncoulomb = -0.1\n").expect_err("negative friction");
    assert!(e.to_string().contains("motor_friction"), "{e}");
    // A delay is held as a line of samples: an hour of it would be an allocation, not a sensor.
    let e = profile("[sensors]\njoint_torque_delay = 3600.0\n").expect_err("an hour of delay");
    assert!(
        e.to_string().contains("[sensors]") && e.to_string().contains("joint_torque_delay"),
        "{e}"
    );
    assert!(profile("[sensors]\nposition_delay = 1.0\n").is_ok());
}

/// Joint damping D_J is the elastic joint's (13): on a rigid joint it was accepted and
/// ignored. A stiffness on some joints only made the robot elastic and dropped the motor
/// inertia of the others, silently.
#[test]
fn rigid_joint_damping_and_mixed_elastic_and_rigid_joints_are_refused() {
    let e = profile("[joints.j1]\ndamping = 50.0\n").expect_err("rigid damping");
    let s = e.to_string();
    assert!(
        s.contains("[joints.j1]") && s.contains("needs `stiffness` > 0") && s.contains("viscous"),
        "{s}"
    );
    let e = profile("[defaults]\ndamping = 2.0\n").expect_err("rigid default damping");
    assert!(e.to_string().contains("[defaults]"), "{e}");
    let e = profile(
        "[joints.j1]\nstiffness = 100.0\nmotor_inertia = 1.0\n[joints.j2]\nmotor_inertia = 1.0\n",
    )
    .expect_err("mixed");
    let s = e.to_string();
    assert!(
        s.contains("[joints.j2]") && s.contains("1 of 2 joints have a `stiffness`"),
        "{s}"
    );
    assert!(
        profile("[defaults]\nstiffness = 100.0\nmotor_inertia = 1.0\ndamping = 0.5\n").is_ok(),
        "all elastic, with damping"
    );
}

/// A bad value is named where it is written, with its line: a default under `[defaults]`
/// (for the joint that takes it; it used to be reported under the joint's own table, with no
/// line), a joint's own value under its table, a friction sub-table at its header.
#[test]
fn profile_errors_name_the_table_and_line_the_value_comes_from() {
    let e = profile(
        "[defaults]
gear_ratio = 100.0
stiffness = -1.0

[joints.j1]
damping = 0.1
",
    )
    .expect_err("a negative default");
    assert_eq!((e.element.as_str(), e.line), ("[defaults]", Some(3)), "{e}");
    assert!(e.message.contains("(for joint 'j1')"), "{e}");
    let e = profile(
        "[defaults]
stiffness = 100.0
motor_inertia = 1.0

[joints.j2]

stiffness = 50.0
damping = -2.0
",
    )
    .expect_err("a negative damping of j2");
    assert_eq!(
        (e.element.as_str(), e.line),
        ("[joints.j2]", Some(8)),
        "{e}"
    );
    assert!(!e.message.contains("for joint"), "{e}");
    let e = profile(
        "[joints.j2]
gear_ratio = 0.0
",
    )
    .expect_err("a zero gear ratio");
    assert_eq!(
        (e.element.as_str(), e.line),
        ("[joints.j2]", Some(2)),
        "{e}"
    );
    // The stiffness asks for the motor inertia: named where the stiffness is.
    let e = profile(
        "[defaults]
stiffness = 100.0
[joints.j1]
motor_inertia = 1.0
",
    )
    .expect_err("j2 has no motor inertia");
    assert_eq!((e.element.as_str(), e.line), ("[defaults]", Some(2)), "{e}");
    assert!(e.message.contains("(for joint 'j2')"), "{e}");
    let e = profile(
        "[joints.j1]
gear_ratio = 100.0

[joints.j1.motor_friction]
coulomb = -0.1
",
    )
    .expect_err("negative friction");
    assert_eq!(e.line, Some(4), "{e}");
    let e = profile(
        "[defaults]
link_friction = { coulomb = 0.2, viscous = -1.0 }
",
    )
    .expect_err("negative viscous friction");
    assert_eq!(e.line, Some(2), "{e}");
    assert!(e.element.starts_with("[defaults]"), "{e}");
    // Friction fills key by key: a bad default under a joint that sets another key of the
    // same table is the default's (it used to be named at the joint's table).
    let e = profile(
        "[defaults.link_friction]\nviscous = -1.0\n\n[joints.j1.link_friction]\ncoulomb = 0.1\n",
    )
    .expect_err("a negative default viscous friction");
    assert_eq!(
        (e.element.as_str(), e.line),
        ("[defaults].link_friction", Some(1)),
        "{e}"
    );
    assert!(
        e.message.contains("`viscous`") && e.message.contains("(for joint 'j1')"),
        "{e}"
    );
    let e = profile("[joints.j2]\nmotor_friction = { stribeck_torque = 1.0 }\n")
        .expect_err("a Stribeck torque without its velocity");
    assert_eq!(
        (e.element.as_str(), e.line),
        ("[joints.j2].motor_friction", Some(2)),
        "{e}"
    );
}

#[test]
fn profile_defaults_are_overridden_per_joint() {
    let p = profile(
        "[defaults]\nstiffness = 10.0\nmotor_inertia = 1.0\n[joints.j2]\nstiffness = 20.0\n",
    )
    .expect("valid");
    assert_eq!(p.joints[0].stiffness, 10.0);
    assert_eq!(p.joints[1].stiffness, 20.0);
    assert_eq!(p.joints[1].motor_inertia, 1.0);
    assert!(p.is_flexible());
}

/// A joint's friction table fills from `[defaults]` key by key, as every other key does (a
/// joint that set only `viscous` used to lose the defaults' Coulomb level).
#[test]
fn profile_friction_fills_from_the_defaults_key_by_key() {
    let p = profile(
        "[defaults.motor_friction]\ncoulomb = 3.0\nstribeck_torque = 1.0\nstribeck_velocity = 0.05\n\
         [joints.j1.motor_friction]\nviscous = 7.0\n[joints.j2.motor_friction]\ncoulomb = 1.0\n",
    )
    .expect("valid");
    let (f1, f2) = (p.joints[0].motor_friction, p.joints[1].motor_friction);
    assert_eq!(
        (
            f1.coulomb,
            f1.viscous,
            f1.stribeck_torque,
            f1.stribeck_velocity
        ),
        (3.0, 7.0, 1.0, 0.05)
    );
    assert_eq!(
        (f2.coulomb, f2.viscous, f2.stribeck_torque),
        (1.0, 0.0, 1.0)
    );
}

/// Numbers urdf-rs would read loosely are refused at their line: a unit suffix or an extra
/// token in a vector (`0 0 100 mm` loaded as a 100 m offset, `0 0 90 deg` as 90 rad), a
/// negative or nan effort or velocity limit (read as "unlimited"), a nan or negative radius,
/// and unexpanded xacro (its macros were silently missing).
#[test]
fn loosely_written_numbers_and_xacro_are_refused_at_their_line() {
    let arm = |j: &str| {
        robot(&format!(
            "{}{}",
            link("l1"),
            j.replace("<axis", "<origin xyz=\"0 0 0.1\" rpy=\"0 0 0\"/><axis")
        ))
    };
    let good = joint("j1", "revolute", "base", "l1", "0 0 1");
    load(&arm(&good)).expect("the arm loads");
    for (from, to, needle) in [
        (
            "xyz=\"0 0 0.1\"",
            "xyz=\"0 0 100 mm\"",
            "<origin xyz=\"0 0 100 mm\">",
        ),
        (
            "rpy=\"0 0 0\"",
            "rpy=\"0 0 90 deg\"",
            "<origin rpy=\"0 0 90 deg\">",
        ),
        (
            "rpy=\"0 0 0\"",
            "rpy=\"0 0\"",
            "expected three finite numbers",
        ),
        (
            "effort=\"10\"",
            "effort=\"-10\"",
            "<limit effort=\"-10\">: must be >= 0",
        ),
        (
            "velocity=\"1\"",
            "velocity=\"nan\"",
            "<limit velocity=\"nan\">",
        ),
        (
            "effort=\"10\"",
            "effort=\"10Nm\"",
            "expected a finite number",
        ),
        (
            "xyz=\"0 0 0.1\"",
            "xyz=\"0 0 ${l}\"",
            "unexpanded xacro expression",
        ),
    ] {
        // Each `from` is written once in the arm.
        let text = arm(&good).replace(from, to);
        let s = err(&text);
        assert!(s.contains(needle) && s.contains("test.urdf:3"), "{to}: {s}");
    }
    let sphere = robot(&format!(
        "<link name=\"l1\">{INERTIAL}<collision><geometry><sphere radius=\"-0.1\"/></geometry></collision></link>{good}"
    ));
    assert!(err(&sphere).contains("<sphere radius=\"-0.1\">: must be >= 0"));
    // A capsule's length and a box's size are extents too (they used to pass unchecked).
    for (shape, needle) in [
        (
            "<capsule radius=\"0.1\" length=\"nan\"/>",
            "<capsule length=\"nan\">",
        ),
        (
            "<box size=\"0.1 -0.2 0.1\"/>",
            "<box size=\"0.1 -0.2 0.1\">: must be >= 0",
        ),
    ] {
        let text = robot(&format!(
            "<link name=\"l1\">{INERTIAL}<collision><geometry>{shape}</geometry></collision></link>{good}"
        ));
        let s = err(&text);
        assert!(s.contains(needle), "{shape}: {s}");
    }
    let xacro = "<robot name=\"t\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\n<link name=\"base\"/>\n<xacro:arm parent=\"base\"/>\n</robot>";
    let s = err(xacro);
    assert!(
        s.contains("<xacro:arm>") && s.contains("unexpanded xacro"),
        "{s}"
    );
}

/// A frame link whose `<inertial>` is zero mass and zero inertia (`world`, `tool0`) is no
/// inertial at all, as Pinocchio reads it; it was refused as a non-physical mass.
#[test]
fn an_empty_inertial_is_no_inertial() {
    let empty = r#"<inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>"#;
    let text = format!(
        "<robot name=\"t\">\n<link name=\"world\">{empty}</link>\n<link name=\"base\"/>{}{}<link name=\"tool0\">{empty}</link>{}\n</robot>",
        link("l1"),
        joint("fix", "fixed", "world", "base", "0 0 1"),
        joint("j1", "revolute", "base", "l1", "0 0 1")
    )
    .replace("</robot>", &format!("{}\n</robot>", joint("tool", "fixed", "l1", "tool0", "0 0 1")));
    let r = load(&text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(r.model.dof(), 1);
    // A movable leaf with only an empty inertial is still refused: it would have no mass.
    let text = robot(&format!(
        "<link name=\"l1\">{empty}</link>{}",
        joint("j1", "revolute", "base", "l1", "0 0 1")
    ));
    assert!(err(&text).contains("missing <inertial>"));
}

/// Links in a loop of their own, away from the root (`a -> b -> a`), used to be dropped with
/// their joints and masses: the walk from the root never reached them. They are an error
/// naming a link of the loop.
#[test]
fn links_not_connected_to_the_root_are_an_error() {
    let text = robot(&format!(
        "{}{}{}{}{}",
        link("l1"),
        link("a"),
        link("b"),
        joint("j1", "revolute", "base", "l1", "0 0 1"),
        joint("ja", "revolute", "a", "b", "0 0 1"),
    ));
    let text = text.replace(
        "</robot>",
        r#"<joint name="jb" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#,
    );
    let s = err(&text);
    assert!(s.contains("not connected to the root link 'base'"), "{s}");
    assert!(s.contains("part of a loop"), "{s}");
}

/// A `<limit>` without `lower` and `upper` reads as 0 and 0 (and some exporters write
/// that): an unknown range, like zero velocity and effort, not a joint locked at zero whose
/// every sample beyond 0.5 rad would be refused.
#[test]
fn a_limit_without_a_range_is_no_range() {
    let text = robot(&format!(
        "{}{}",
        link("l1"),
        r#"<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/><limit effort="87" velocity="2"/></joint>"#
    ));
    let r = load(&text).unwrap_or_else(|e| panic!("{e}"));
    let l = r.model.limits(0);
    assert_eq!((l.lower, l.upper), (f64::NEG_INFINITY, f64::INFINITY));
    assert_eq!((l.velocity, l.effort), (2.0, 87.0));
}

/// A rigid profile's motor inertia B reaches the model as armature, `(M(q) + B) qdd + ...`,
/// as the simulator's rigid model has it: replaying a rigid geared robot's recording used
/// to run its monitors on a model without it. A flexible profile's B stays motor-side.
#[test]
fn a_rigid_profiles_motor_inertia_is_the_models_armature() {
    let text = robot(&format!(
        "{}{}{}{}",
        link("l1"),
        link("l2"),
        joint("j1", "revolute", "base", "l1", "0 0 1"),
        joint("j2", "revolute", "l1", "l2", "0 1 0")
    ));
    let with = |stiffness: f64| {
        let mut r = load(&text).unwrap();
        let p = profile(&format!(
            "[defaults]\nstiffness = {stiffness:?}\nmotor_inertia = 2.0\n[joints.j2]\nmotor_inertia = 0.5\n"
        ))
        .unwrap_or_else(|e| panic!("{e}"));
        r.apply_profile(p, "p.toml")
            .unwrap_or_else(|e| panic!("{e}"));
        r
    };
    let rigid = with(0.0);
    assert_eq!(
        (rigid.model.armature(0), rigid.model.armature(1)),
        (2.0, 0.5)
    );
    let bare = load(&text).unwrap();
    let mut ws = collisense_core::Workspace::<8>::new();
    let q = collisense_core::JointVector::<8>::from_fn(|i, _| if i < 2 { 0.3 } else { 0.0 });
    let m0 = *collisense_core::dynamics::crba(&bare.model, &mut ws, &q);
    let m1 = *collisense_core::dynamics::crba(&rigid.model, &mut ws, &q);
    assert!(
        (m1[(0, 0)] - m0[(0, 0)] - 2.0).abs() < 1e-12
            && (m1[(1, 1)] - m0[(1, 1)] - 0.5).abs() < 1e-12
    );
    let flexible = with(1000.0);
    assert_eq!(
        (flexible.model.armature(0), flexible.model.armature(1)),
        (0.0, 0.0)
    );
    // A flexible profile applied over the rigid one takes its armature away (it used to stay).
    let mut again = with(0.0);
    let p = profile("[defaults]\nstiffness = 1000.0\nmotor_inertia = 2.0\n").unwrap();
    again.apply_profile(p, "p.toml").unwrap();
    assert_eq!(
        (again.model.armature(0), again.model.armature(1)),
        (0.0, 0.0)
    );
}

/// urdf-rs refuses a joint `<limit>` without `velocity` (the URDF spec requires it) with no
/// line; the loader names the element and its line.
#[test]
fn a_limit_without_velocity_is_named_at_its_line() {
    let j = r#"<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="10"/></joint>"#;
    let text = robot(&format!("{}{}", link("l1"), j));
    let e = load(&text).expect_err("must fail");
    assert_eq!(e.line, Some(4), "{e}");
    assert!(e.to_string().contains("<limit>") && e.to_string().contains("missing `velocity`"));
    // URDF 1.2 makes it optional: unlimited.
    let v12 = text.replacen("<robot name=", "<robot version=\"1.2\" name=", 1);
    assert!(v12.contains("version=\"1.2\""), "{v12}");
    let r = load(&v12).expect("URDF 1.2 without velocity");
    assert_eq!(r.model.limits(0).velocity, f64::INFINITY);
}

/// Without a profile, what the URDF says is not lost: the effort limit is the torque limit
/// (so thresholds can be a fraction of it) and `<dynamics>` is the link-side friction. A
/// profile's link friction replaces `<dynamics>` (where it sets none the URDF's stays), and a
/// torque limit it leaves unknown is the effort limit.
#[test]
fn without_a_profile_the_urdf_gives_torque_limits_and_friction() {
    let j1 = r#"<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="40" velocity="2"/><dynamics damping="0.1" friction="0.3"/></joint>"#;
    let j2 = r#"<joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/><axis xyz="0 1 0"/></joint>"#;
    let text = robot(&format!("{}{}{}{}", link("l1"), link("l2"), j1, j2));
    let mut r = load(&text).expect("loads");
    let p = r.profile_or_rigid();
    assert_eq!(p.joints[0].torque_limit, 40.0);
    assert_eq!(p.joints[0].link_friction.coulomb, 0.3);
    assert_eq!(p.joints[0].link_friction.viscous, 0.1);
    assert_eq!(p.joints[1].torque_limit, 0.0, "no effort limit: unknown");
    assert_eq!(p.joints[1].link_friction.coulomb, 0.0);
    let prof = Profile::from_str_named(
        "[defaults]\ngear_ratio = 1.0\n[joints.j2]\ntorque_limit = 5.0\n",
        "p.toml",
        &r.joint_names,
    )
    .expect("profile");
    r.apply_profile(prof, "p.toml").expect("applies");
    let p = r.profile_or_rigid();
    assert_eq!(
        p.joints[0].torque_limit, 40.0,
        "unknown in the profile: the URDF's"
    );
    assert_eq!(p.joints[1].torque_limit, 5.0);
    // A profile that says nothing of link friction keeps the URDF's, as it keeps its effort
    // limit (placing such a profile beside the URDF used to drop the friction); one that sets
    // it, in the joint's table or in [defaults], replaces it.
    assert_eq!(
        p.joints[0].link_friction.coulomb, 0.3,
        "not in the profile: the URDF's"
    );
    assert_eq!(p.joints[0].link_friction.viscous, 0.1);
    for text in [
        "[joints.j1.link_friction]\ncoulomb = 0.0\n",
        "[defaults.link_friction]\nviscous = 0.0\n",
    ] {
        let mut r =
            load(&robot(&format!("{}{}{}{}", link("l1"), link("l2"), j1, j2))).expect("loads");
        let prof = Profile::from_str_named(text, "p.toml", &r.joint_names).expect("profile");
        r.apply_profile(prof, "p.toml").expect("applies");
        let f = r.profile_or_rigid().joints[0].link_friction;
        assert_eq!(
            (f.coulomb, f.viscous),
            (0.0, 0.0),
            "{text}: the profile's friction"
        );
    }
    // A profile built in code keeps the friction it was given.
    let mut r = load(&robot(&format!("{}{}{}{}", link("l1"), link("l2"), j1, j2))).expect("loads");
    let mut prof = Profile::rigid(2);
    prof.joints[0].link_friction.coulomb = 1.5;
    r.apply_profile(prof, "code").expect("applies");
    assert_eq!(r.profile_or_rigid().joints[0].link_friction.coulomb, 1.5);

    let bad = text.replace(r#"friction="0.3""#, r#"friction="-0.3""#);
    let s = err(&bad);
    assert!(
        s.contains(r#"<dynamics friction="-0.3">"#) && s.contains(">= 0"),
        "{s}"
    );
}

/// A `<mimic>` joint is a joint of its own, as in Pinocchio's default parser and in the
/// `joint_states` a ROS driver publishes; the coupling is not imposed.
#[test]
fn a_mimic_joint_loads_as_a_joint_of_its_own() {
    let mimic = joint("j2", "prismatic", "l1", "l2", "1 0 0").replace(
        "</joint>",
        r#"<mimic joint="j1" multiplier="0.5"/></joint>"#,
    );
    let text = robot(&format!(
        "{}{}{}{}",
        link("l1"),
        link("l2"),
        joint("j1", "prismatic", "base", "l1", "1 0 0"),
        mimic
    ));
    let r = load(&text).expect("loads");
    assert_eq!(r.joint_names, ["j1", "j2"]);
}
