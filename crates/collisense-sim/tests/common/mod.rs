//! What the simulator's test files share: the robot assets.

use std::path::{Path, PathBuf};

use collisense_model::Robot;

/// `assets/robots` of the repository.
pub fn robots() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots")
}

/// The LWR asset with its profile (flexible joints, motor friction, sensor specs).
pub fn lwr4() -> Robot<7> {
    let dir = robots();
    let profile = dir.join("lwr4.profile.toml");
    Robot::<7>::from_urdf(dir.join("lwr4.urdf"), Some(profile.as_path()))
        .expect("assets/robots/lwr4.urdf and its profile load")
}
