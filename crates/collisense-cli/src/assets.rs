//! The robot assets and scenarios compiled into the binary, so that `collisense demo` and
//! `collisense figures` run anywhere.

use collisense_model::{LoadError, Profile, Robot, robot_from_urdf_str};
use collisense_sim::Scenario;
use collisense_sim::experiments::ScenarioSource;

/// (name, URDF text, profile text) of every built-in robot.
pub const ROBOTS: &[(&str, &str, &str)] = &[
    (
        "lwr4",
        include_str!("../../../assets/robots/lwr4.urdf"),
        include_str!("../../../assets/robots/lwr4.profile.toml"),
    ),
    (
        "panda",
        include_str!("../../../assets/robots/panda.urdf"),
        include_str!("../../../assets/robots/panda.profile.toml"),
    ),
    (
        "panda_hand",
        include_str!("../../../assets/robots/panda_hand.urdf"),
        include_str!("../../../assets/robots/panda_hand.profile.toml"),
    ),
    (
        "ur5",
        include_str!("../../../assets/robots/ur5.urdf"),
        include_str!("../../../assets/robots/ur5.profile.toml"),
    ),
    (
        "planar_2r",
        include_str!("../../../assets/robots/planar_2r.urdf"),
        include_str!("../../../assets/robots/planar_2r.profile.toml"),
    ),
    (
        "planar_3r",
        include_str!("../../../assets/robots/planar_3r.urdf"),
        include_str!("../../../assets/robots/planar_3r.profile.toml"),
    ),
];

/// (name, text) of every built-in scenario.
pub const SCENARIOS: &[(&str, &str)] = &[
    (
        "fig06_observer_dynamics",
        include_str!("../../../assets/scenarios/fig06_observer_dynamics.toml"),
    ),
    (
        "fig07_observer_errors",
        include_str!("../../../assets/scenarios/fig07_observer_errors.toml"),
    ),
    (
        "fig08_single_effects",
        include_str!("../../../assets/scenarios/fig08_single_effects.toml"),
    ),
    (
        "fig10_head_impact",
        include_str!("../../../assets/scenarios/fig10_head_impact.toml"),
    ),
    (
        "fig13_energy_observer",
        include_str!("../../../assets/scenarios/fig13_energy_observer.toml"),
    ),
    (
        "fig15_16_collision_stop",
        include_str!("../../../assets/scenarios/fig15_16_collision_stop.toml"),
    ),
    (
        "fig17_friction_calibration",
        include_str!("../../../assets/scenarios/fig17_friction_calibration.toml"),
    ),
    (
        "fig17_payload",
        include_str!("../../../assets/scenarios/fig17_payload.toml"),
    ),
    (
        "fig19_contact_point",
        include_str!("../../../assets/scenarios/fig19_contact_point.toml"),
    ),
    ("demo", include_str!("../../../assets/scenarios/demo.toml")),
];

fn not_found(kind: &str, name: &str, known: Vec<&str>) -> LoadError {
    LoadError {
        file: format!("<builtin {name}>"),
        line: None,
        element: String::new(),
        message: format!("no built-in {kind} '{name}' (known: {})", known.join(", ")),
    }
}

/// A built-in robot with its profile.
pub fn builtin<const N: usize>(name: &str) -> Result<Robot<N>, LoadError> {
    let Some((_, urdf, profile)) = ROBOTS.iter().find(|r| r.0 == name) else {
        return Err(not_found(
            "robot",
            name,
            ROBOTS.iter().map(|r| r.0).collect(),
        ));
    };
    let file = format!("<builtin {name}.urdf>");
    let mut robot = robot_from_urdf_str::<N>(urdf, &file, None)?;
    let pfile = format!("<builtin {name}.profile.toml>");
    let p = Profile::from_str_named(profile, &pfile, &robot.joint_names)?;
    robot.apply_profile(p, &pfile)?;
    Ok(robot)
}

/// The TOML text of a built-in scenario.
pub fn scenario_text(name: &str) -> Option<&'static str> {
    SCENARIOS.iter().find(|s| s.0 == name).map(|s| s.1)
}

/// A built-in scenario by name.
pub fn scenario(name: &str) -> Result<Scenario, LoadError> {
    let Some((_, text)) = SCENARIOS.iter().find(|s| s.0 == name) else {
        return Err(not_found(
            "scenario",
            name,
            SCENARIOS.iter().map(|s| s.0).collect(),
        ));
    };
    Scenario::from_str_named(text, &format!("<builtin {name}.toml>"))
}

/// The robot a built-in scenario names (`../robots/lwr4.urdf` -> `lwr4`).
pub fn scenario_robot<const N: usize>(sc: &Scenario) -> Result<Robot<N>, LoadError> {
    let stem = std::path::Path::new(&sc.robot)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or(&sc.robot);
    builtin(stem)
}

/// The URDF and profile text of the robot the built-in scenario `scenario` names, and the
/// scenario's own text, for recordings.
pub fn scenario_robot_source(scenario: &str, sc: &Scenario) -> Option<collisense_log::RobotSource> {
    let stem = std::path::Path::new(&sc.robot).file_stem()?.to_str()?;
    let (name, urdf, profile) = ROBOTS.iter().find(|r| r.0 == stem)?;
    Some(collisense_log::RobotSource {
        name: format!("<builtin {name}.urdf>"),
        urdf: (*urdf).to_owned(),
        profile: Some((*profile).to_owned()),
        scenario: scenario_text(scenario).map(str::to_owned),
    })
}

/// The built-in scenarios as a source for the experiments.
pub struct Embedded;

impl ScenarioSource for Embedded {
    fn load(&self, name: &str) -> Result<(Scenario, Robot<7>, String), LoadError> {
        let sc = scenario(name)?;
        let robot = scenario_robot::<7>(&sc)?;
        Ok((sc, robot, format!("<builtin {name}.toml>")))
    }
}
