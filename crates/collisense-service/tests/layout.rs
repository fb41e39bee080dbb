//! `docs/collisense_service.h` is the layout the Rust messages have: a C compiler builds a
//! program that prints every field's offset and each struct's size and alignment, and they
//! must equal `offset_of!`/`size_of`/`align_of` of the Rust structs.

use std::mem::{align_of, offset_of, size_of};
use std::path::Path;
use std::process::Command;

use collisense_service::messages::{JointStateMsg, MonitorMsg};

macro_rules! rust_layout {
    ($t:ty, $c:literal, [$($f:ident),* $(,)?]) => {{
        let mut v = vec![
            format!("{} size {}", $c, size_of::<$t>()),
            format!("{} align {}", $c, align_of::<$t>()),
        ];
        $(v.push(format!("{} {} {}", $c, stringify!($f), offset_of!($t, $f)));)*
        v
    }};
}

macro_rules! c_layout {
    ($c:literal, [$($f:ident),* $(,)?]) => {{
        let mut s = format!(
            "printf(\"{0} size %zu\\n\", sizeof({0}));\nprintf(\"{0} align %zu\\n\", _Alignof({0}));\n",
            $c
        );
        $(s += &format!("printf(\"{0} {1} %zu\\n\", offsetof({0}, {1}));\n", $c, stringify!($f));)*
        s
    }};
}

macro_rules! both {
    ($t:ty, $c:literal, [$($f:ident),* $(,)?]) => {
        (rust_layout!($t, $c, [$($f),*]), c_layout!($c, [$($f),*]))
    };
}

#[test]
fn the_c_header_matches_the_rust_structs() {
    let (js_rust, js_c) = both!(
        JointStateMsg,
        "collisense_joint_state_t",
        [
            seq, stamp_ns, dof, fields, q, qd, qdd, theta, theta_dot, tau_m, tau_j
        ]
    );
    let (mo_rust, mo_c) = both!(
        MonitorMsg,
        "collisense_monitor_t",
        [
            seq,
            stamp_ns,
            sent_ns,
            collision_stamp_ns,
            gap,
            received,
            refused,
            missed,
            status,
            dof,
            collision_joints,
            contact_joints,
            collision,
            new_collision,
            contact,
            consistent,
            has_wrench,
            has_point,
            scalar,
            _reserved0,
            contact_body,
            _reserved1,
            residual,
            force,
            moment,
            point,
            contact_link
        ]
    );
    let header = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/collisense_service.h");
    assert!(header.exists(), "{}", header.display());
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("layout.c");
    let exe = dir.path().join("layout");
    std::fs::write(
        &src,
        format!(
            "#include <stdio.h>\n#include <stddef.h>\n#include \"{}\"\nint main(void) {{\n{js_c}{mo_c}return 0;\n}}\n",
            header.display()
        ),
    )
    .unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Werror", "-o"])
        .arg(&exe)
        .arg(&src)
        .output()
        .unwrap_or_else(|e| panic!("the layout check needs a C compiler ({cc}): {e}"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(&exe).output().unwrap();
    let c_lines: Vec<String> = String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect();
    let rust_lines: Vec<String> = js_rust.into_iter().chain(mo_rust).collect();
    assert_eq!(c_lines, rust_lines);
    // the sizes the header's comments state
    assert_eq!(size_of::<JointStateMsg>(), 920);
    assert_eq!(size_of::<MonitorMsg>(), 344);
}

#[test]
fn the_header_lists_every_status_and_field_bit() {
    use collisense_service::messages::{fields, status};
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/collisense_service.h"),
    )
    .unwrap();
    let value = |name: &str| -> u32 {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("#define {name} ")))
            .unwrap_or_else(|| panic!("{name} missing"));
        let shift: u32 = line
            .split("<< ")
            .nth(1)
            .unwrap()
            .split(')')
            .next()
            .unwrap()
            .trim()
            .parse()
            .unwrap();
        1 << shift
    };
    for (name, v) in [
        ("NON_FINITE", status::NON_FINITE),
        ("OUT_OF_RANGE", status::OUT_OF_RANGE),
        ("WRONG_DOF", status::WRONG_DOF),
        ("BAD_TIME", status::BAD_TIME),
        ("GAP", status::GAP),
        ("DUPLICATE", status::DUPLICATE),
        ("REORDERED", status::REORDERED),
        ("RESTARTED", status::RESTARTED),
        ("RECORDING_DROPPED", status::RECORDING_DROPPED),
        ("MISSING_FIELDS", status::MISSING_FIELDS),
        ("REPLACED", status::REPLACED),
    ] {
        assert_eq!(value(&format!("COLLISENSE_STATUS_{name}")), v, "{name}");
    }
    for (name, v) in [
        ("Q", fields::Q),
        ("QD", fields::QD),
        ("THETA", fields::THETA),
        ("THETA_DOT", fields::THETA_DOT),
        ("TAU_M", fields::TAU_M),
        ("TAU_J", fields::TAU_J),
        ("QDD", fields::QDD),
    ] {
        assert_eq!(value(&format!("COLLISENSE_FIELD_{name}")), v, "{name}");
    }
}
