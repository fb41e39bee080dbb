//! The service configuration's `thresholds_file` from `collisense calibrate`: the monitor's
//! thresholds and, when the file has one, its fitted friction correction.

use collisense_model::monitors::{PerJoint, ThresholdSpec};
use collisense_service::config::ServeConfig;

const SEVEN: &str = "[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]";

const SERVE: &str = "robot = \"robots/lwr4.urdf\"\nthresholds_file = \"cal.toml\"\n\
                     [monitor]\nname = \"momentum\"\nmethod = \"momentum_observer\"\ntorque = \"joint\"\n";

#[test]
fn thresholds_file_brings_thresholds_and_friction_correction() {
    let dir = tempfile::tempdir().expect("tmp");
    let base = dir.path();
    std::fs::write(
        base.join("cal.toml"),
        "[thresholds]\nmomentum = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]\n\
         [friction_correction.momentum]\ncoulomb = [0.5, 0.5, 0.5, 0.5, 0.4, 0.4, 0.4]\nviscous = 0.1\n",
    )
    .expect("write");
    let c = ServeConfig::from_str_named(SERVE, "serve.toml", base).expect("config");
    let m = c.monitor_config("serve.toml", 7).expect("monitor");
    assert_eq!(
        m.thresholds,
        Some(ThresholdSpec::Values(PerJoint::List(vec![
            1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0
        ])))
    );
    let f = m.friction_correction.expect("friction correction applied");
    assert_eq!(
        f.coulomb,
        PerJoint::List(vec![0.5, 0.5, 0.5, 0.5, 0.4, 0.4, 0.4])
    );
    assert_eq!(f.viscous, PerJoint::Scalar(0.1));
    // A file without a friction table leaves the monitor's own (none here).
    std::fs::write(
        base.join("cal.toml"),
        format!("[thresholds]\nmomentum = {SEVEN}\n"),
    )
    .expect("write");
    let m = c.monitor_config("serve.toml", 7).expect("monitor");
    assert!(m.friction_correction.is_none());
    // A typo in the file's tables is an error naming the file and the table.
    std::fs::write(
        base.join("cal.toml"),
        format!("[thresholds]\nmomentum = {SEVEN}\n[friction]\n"),
    )
    .expect("write");
    let e = c
        .monitor_config("serve.toml", 7)
        .expect_err("unknown table")
        .to_string();
    assert!(e.contains("cal.toml") && e.contains("friction"), "{e}");
    // An entry for another robot's joint count is an error naming the calibration file and
    // the table, not the service's configuration.
    for (text, table) in [
        ("[thresholds]\nmomentum = [1.0, 2.0]\n", "[thresholds]"),
        (
            "[thresholds]\nmomentum = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n\
             [friction_correction.momentum]\ncoulomb = 0.5\nviscous = [0.1, 0.1]\n",
            "[friction_correction.momentum]",
        ),
    ] {
        std::fs::write(base.join("cal.toml"), text).expect("write");
        let e = c
            .monitor_config("serve.toml", 7)
            .expect_err("wrong joint count");
        assert!(
            e.file.ends_with("cal.toml")
                && e.element == table
                && e.message.contains("has 2 entries, the robot has 7 joints"),
            "{e:?}"
        );
    }
    // No entry for the monitor: the error lists what the file has.
    std::fs::write(base.join("cal.toml"), "[thresholds]\nother = [1.0]\n").expect("write");
    let e = c
        .monitor_config("serve.toml", 7)
        .expect_err("no entry")
        .to_string();
    assert!(
        e.contains("no thresholds for monitor \"momentum\"") && e.contains("other"),
        "{e}"
    );
}

/// A service restarted with the same `record` path keeps the recording it finds there (the
/// one an incident is in) as `stem.N.ext`, instead of truncating it.
#[test]
fn a_recording_already_there_is_kept_aside() {
    use collisense_service::serve::keep_previous;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("serve.mcap");
    assert_eq!(keep_previous(&path).unwrap(), None, "nothing there");
    for k in 1..=3 {
        std::fs::write(&path, format!("run {k}")).unwrap();
        let aside = keep_previous(&path).unwrap().expect("kept");
        assert_eq!(aside, dir.path().join(format!("serve.{k}.mcap")));
        assert_eq!(std::fs::read_to_string(&aside).unwrap(), format!("run {k}"));
        assert!(!path.exists());
    }
}
