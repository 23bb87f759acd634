//! The core crate stands alone: `walkgen-core` depends on nalgebra, clarabel, urdf-rs, serde,
//! toml and thiserror and on nothing of the edge (no IPC, plotting, command-line or logging
//! crate), and it builds on its own, with only its own features (not those the edge crate
//! unifies into a workspace build). Someone embedding the LMPC in a control loop of their own
//! depends on it alone.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

/// The crates the core may depend on directly (the issue that split the crates names them).
const DIRECT: [&str; 6] = [
    "clarabel",
    "nalgebra",
    "serde",
    "thiserror",
    "toml",
    "urdf-rs",
];
/// Crates of the edge that must appear nowhere below the core.
const EDGE: [&str; 9] = [
    "walkgen",
    "iceoryx2",
    "plotters",
    "clap",
    "tracing",
    "tracing-subscriber",
    "libc",
    "core_affinity",
    "ab_glyph",
];

fn manifest() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("Cargo.toml")
        .display()
        .to_string()
}

/// The crate names `cargo tree` prints for the core (normal dependencies, offline: the lock
/// file already resolves them).
fn core_tree(extra: &[&str]) -> BTreeSet<String> {
    let manifest = manifest();
    let mut args = vec![
        "tree",
        "--offline",
        "--manifest-path",
        &manifest,
        "-p",
        "walkgen-core",
        "-e",
        "normal",
        "--prefix",
        "none",
    ];
    args.extend_from_slice(extra);
    let out = Command::new(env!("CARGO"))
        .args(&args)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo tree failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(str::to_string)
        .collect()
}

#[test]
fn the_core_depends_on_its_six_crates_and_no_edge_crate() {
    let direct = core_tree(&["--depth", "1"]);
    let expected: BTreeSet<String> = DIRECT
        .iter()
        .map(|s| s.to_string())
        .chain(["walkgen-core".to_string()])
        .collect();
    assert_eq!(direct, expected, "direct dependencies of walkgen-core");
    let all = core_tree(&[]);
    for edge in EDGE {
        assert!(
            !all.contains(edge),
            "walkgen-core depends on the edge crate {edge}: {all:?}"
        );
    }
}

#[test]
fn the_core_builds_alone() {
    // A target dir of its own, kept between runs, so that only the first run compiles the
    // core's dependencies; a check, since linking is not what could fail.
    let target = Path::new(env!("CARGO_TARGET_TMPDIR")).join("core-alone");
    let out = Command::new(env!("CARGO"))
        .args(["check", "--offline", "--quiet", "--manifest-path"])
        .arg(manifest())
        .args(["-p", "walkgen-core", "--lib", "--target-dir"])
        .arg(&target)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "walkgen-core does not build on its own:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
