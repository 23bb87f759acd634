//! The C++ route end to end: `client/` is configured, built and installed with CMake (the
//! prebuilt `libwalkgen_client.a` of this profile), `examples/cpp_tracker/` is built against
//! the installed package with `find_package(walkgen-client)` and g++, and runs against the real
//! `walkgen daemon` (no fake robot) while `walkgen teleop --vx 0.2` commands a walk: the
//! tracker integrates its LIPM under the referenced CoP and publishes its CoM state through
//! the library. Checked: the robot walks; the references are contiguous (at most
//! [`MAX_GAP`] references lost in a row and [`MAX_LOST_PER_MILLE`] per mille in all: the
//! tracker's subscriber buffer holds 4, so only a stall of the tracker over 20 ms loses one);
//! the daemon accepts every state (`states_rejected`, `states_jumped`, `states_stale` 0) and
//! plans from them (references computed from the tracker's states, no `REFERENCE_FROM_MODEL`
//! while walking).
//!
//! The package also builds by `add_subdirectory(client)` (a second, smaller test).
//!
//! Needs `cmake` and `g++` (`.ci/run` installs them) and fails, never skips, without them. The
//! library archive comes from this cargo profile's build of `walkgen-client`, which
//! `cargo test --workspace` makes; alone, build it first:
//! `cargo build --profile test-opt -p walkgen-client`.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use walkgen::ipc::Ipc;
use walkgen::msg;

use crate::live::{Live, repo, scratch};

/// References the tracker follows before it exits (6 s).
const COUNT: u64 = 1200;
/// Most references lost in a row.
const MAX_GAP: u64 = 3;
/// Most references lost in all, per mille of those received.
const MAX_LOST_PER_MILLE: u64 = 10;
/// The configuration: the tracker has no CoP lag and does not filter its velocity.
const CONFIG: &str = "[daemon]\ntracker_cop_lag_s = 0.0\nstate_velocity_filter = 0.0\n";

/// Runs `program args` in `dir`; panics with its output when it fails or cannot start.
fn run(program: &str, args: &[&str], dir: &Path) {
    let out = Command::new(program)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {program}: {e}"));
    assert!(
        out.status.success(),
        "{program} {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Fails with the install line when a tool the test needs is missing.
fn require(tool: &str) {
    let found = Command::new(tool)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        found,
        "{tool} is missing: this test builds examples/cpp_tracker with cmake and g++; \
         install them (Debian: apt-get install cmake g++; .ci/run does)"
    );
}

/// The newest `libwalkgen_client.a` of this profile (uplifted, or in `deps/` after a test
/// build).
fn client_archive() -> PathBuf {
    let profile_dir = Path::new(env!("CARGO_BIN_EXE_walkgen")).parent().unwrap();
    let candidates = [
        profile_dir.join("libwalkgen_client.a"),
        profile_dir.join("deps/libwalkgen_client.a"),
    ];
    candidates
        .iter()
        .filter_map(|p| Some((std::fs::metadata(p).ok()?.modified().ok()?, p)))
        .max()
        .map(|(_, p)| p.clone())
        .unwrap_or_else(|| {
            panic!(
                "no libwalkgen_client.a under {}: build it with this profile first \
                 (cargo build -p walkgen-client --profile ...; cargo test --workspace does)",
                profile_dir.display()
            )
        })
}

/// Builds and installs the package, then the example against it; returns the binary.
fn build_tracker() -> PathBuf {
    require("cmake");
    require("g++");
    let dir = scratch("cpp_tracker");
    let s = |p: &Path| p.display().to_string();
    let (client_build, prefix, tracker_build) =
        (dir.join("client"), dir.join("prefix"), dir.join("tracker"));
    run(
        "cmake",
        &[
            "-S",
            &s(&repo().join("client")),
            "-B",
            &s(&client_build),
            &format!("-DWALKGEN_CLIENT_LIBRARY={}", s(&client_archive())),
        ],
        &dir,
    );
    run("cmake", &["--build", &s(&client_build)], &dir);
    run(
        "cmake",
        &["--install", &s(&client_build), "--prefix", &s(&prefix)],
        &dir,
    );
    run(
        "cmake",
        &[
            "-S",
            &s(&repo().join("examples/cpp_tracker")),
            "-B",
            &s(&tracker_build),
            "-DCMAKE_BUILD_TYPE=Release",
            &format!("-DCMAKE_PREFIX_PATH={}", s(&prefix)),
        ],
        &dir,
    );
    run("cmake", &["--build", &s(&tracker_build)], &dir);
    tracker_build.join("cpp_tracker")
}

/// `key=value` of the tracker's summary line.
fn summary_value(summary: &str, key: &str) -> f64 {
    summary
        .split_whitespace()
        .find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no {key} in {summary:?}"))
}

#[test]
fn the_cpp_tracker_walks_the_daemon_with_its_own_states() {
    let tracker = build_tracker();
    let mut live = Live::new("cpp");
    live.use_config(CONFIG);
    let daemon = live.start(&["daemon"], "daemon");
    let ipc = Ipc::join(&live.settings, "test").unwrap();
    let status = ipc
        .polled_receiver::<msg::DaemonStatus>(walkgen::ipc::Topic::Status)
        .unwrap();

    let log = std::fs::File::create(live.dir.join("cpp_tracker.log")).unwrap();
    let mut child = Command::new(&tracker)
        .args([
            "--count",
            &COUNT.to_string(),
            "--timeout-s",
            "10",
            "--domain",
        ])
        .arg(&live.settings.domain)
        .arg("--ipc-root")
        .arg(live.settings.root_path.as_ref().unwrap())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(log)
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(800));
    live.start(&["teleop", "--vx", "0.2", "--duration-s", "12"], "teleop");

    // The statuses while the tracker runs.
    let mut statuses = Vec::new();
    let start = Instant::now();
    let exit = loop {
        status.drain(|s| statuses.push(*s)).unwrap();
        if let Some(exit) = child.try_wait().unwrap() {
            break exit;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the tracker did not finish"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let exit_ns = walkgen::rt::monotonic_now_ns();
    let mut stdout = String::new();
    std::io::Read::read_to_string(&mut child.stdout.take().unwrap(), &mut stdout).unwrap();
    let logs = format!(
        "--- tracker stdout ---\n{stdout}--- tracker stderr ---\n{}--- daemon ---\n{}",
        live.log("cpp_tracker"),
        live.log("daemon")
    );
    assert!(exit.success(), "cpp_tracker exited with {exit}\n{logs}");
    let summary = stdout
        .lines()
        .find(|l| l.starts_with("summary "))
        .unwrap_or_else(|| panic!("no summary line\n{logs}"));
    eprintln!("cpp_tracker {summary}");
    let value = |key| summary_value(summary, key);

    // It walked, on contiguous references.
    assert_eq!(value("references"), COUNT as f64, "{logs}");
    assert!(value("max_gap") <= MAX_GAP as f64, "{summary}");
    assert!(
        value("gaps") * 1000.0 <= (MAX_LOST_PER_MILLE * COUNT) as f64,
        "{summary}"
    );
    assert!(
        value("com_x_m") > 0.4 && value("com_y_m").abs() < 0.1,
        "{summary}"
    );
    assert!(value("steps") >= 4.0, "{summary}");
    // The daemon planned from its states: all but the references before its first state.
    assert_eq!(value("published"), COUNT as f64, "{summary}");
    assert!(value("from_own_state") >= (COUNT - 5) as f64, "{summary}");

    // ... and accepted every one of them. The last status assembled while the tracker still
    // published (a state goes stale 20 ms after its stamp) was walking on a measured state.
    let last = statuses
        .last()
        .unwrap_or_else(|| panic!("no status\n{logs}"));
    assert_eq!(
        (last.states_rejected, last.states_jumped, last.states_stale),
        (0, 0, 0),
        "{last:?}"
    );
    let walking = statuses
        .iter()
        .rev()
        .find(|s| s.stamp_ns + 150_000_000 < exit_ns)
        .unwrap_or_else(|| panic!("no status before the end\n{logs}"));
    assert_eq!(walking.mode, msg::mode::WALKING, "{walking:?}");
    assert_eq!(
        walking.reference_flags & msg::REFERENCE_FROM_MODEL,
        0,
        "{walking:?}"
    );
    let status = live.terminate(daemon, Duration::from_secs(15));
    assert!(status.success(), "daemon: {status}\n{logs}");
}

#[test]
fn the_package_also_builds_by_add_subdirectory() {
    require("cmake");
    require("g++");
    let dir = scratch("cpp_tracker_subdirectory");
    let s = |p: &Path| p.display().to_string();
    std::fs::write(
        dir.join("CMakeLists.txt"),
        format!(
            "cmake_minimum_required(VERSION 3.16)\nproject(uses_walkgen LANGUAGES CXX)\n\
             set(CMAKE_CXX_STANDARD 17)\nadd_subdirectory({} walkgen-client)\n\
             add_executable(cpp_tracker {})\n\
             target_link_libraries(cpp_tracker PRIVATE walkgen-client::walkgen-client)\n",
            s(&repo().join("client")),
            s(&repo().join("examples/cpp_tracker/main.cpp"))
        ),
    )
    .unwrap();
    let build = dir.join("build");
    run(
        "cmake",
        &[
            "-S",
            &s(&dir),
            "-B",
            &s(&build),
            &format!("-DWALKGEN_CLIENT_LIBRARY={}", s(&client_archive())),
        ],
        &dir,
    );
    run("cmake", &["--build", &s(&build)], &dir);
    // It links and runs: without a daemon it gives up waiting for the robot description.
    let settings = walkgen::ipc::IpcSettings {
        domain: format!("wgsub{}_", std::process::id()),
        service_prefix: "walkgen".into(),
        root_path: Some(dir.join("iox")),
    };
    let out = Command::new(build.join("cpp_tracker"))
        .args([
            "--timeout-s",
            "0.3",
            "--domain",
            &settings.domain,
            "--ipc-root",
        ])
        .arg(settings.root_path.as_ref().unwrap())
        .output()
        .unwrap();
    walkgen::ipc::remove_domain(&settings);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("no robot description within 0.3 s"),
        "{stderr}"
    );
}
