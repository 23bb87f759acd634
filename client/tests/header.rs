//! `include/walkgen.h` cannot drift from the Rust types: it is the generator's output
//! (`WALKGEN_BLESS=1` rewrites it), `gcc` compiles a program that prints every struct's
//! `sizeof`/`alignof`, every field's `offsetof`/`sizeof`, every constant and result code from
//! the header, and its output must equal the same lines from `size_of`/`offset_of!` and the
//! Rust constants; a C program linked with the static library calls every function through
//! the header's prototypes, and a C++17 one every method of `walkgen.hpp` (what it publishes
//! arrives, with the version the library set); and every
//! constant docs/messages.md lists is in the header. Without `gcc`/`g++` the tests fail
//! (`.ci/run` installs them).

use std::path::{Path, PathBuf};
use std::process::Command;

use walkgen_client::header;

fn include_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("include")
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs a compiler; panics with its output when it fails or is missing.
fn compile(compiler: &str, args: &[&str], dir: &Path) {
    let out = Command::new(compiler)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run {compiler} ({e}); install it: apt-get install gcc g++")
        });
    assert!(
        out.status.success(),
        "{compiler} {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_header_is_the_generators_output() {
    let path = include_dir().join("walkgen.h");
    let text = header::render();
    if std::env::var_os("WALKGEN_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, &text).unwrap();
        eprintln!("WALKGEN_BLESS=1: wrote {}", path.display());
        return;
    }
    let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        on_disk == text,
        "{} is not the generator's output; regenerate it: \
         WALKGEN_BLESS=1 cargo test -p walkgen-client --test header",
        path.display()
    );
}

#[test]
fn gcc_sees_the_rust_layout_of_every_struct_field_and_constant() {
    let dir = scratch("header_probe");
    std::fs::write(dir.join("probe.c"), header::probe_program()).unwrap();
    let include = format!("-I{}", include_dir().display());
    compile(
        "gcc",
        &[
            "-std=c11",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            &include,
            "probe.c",
            "-o",
            "probe",
        ],
        &dir,
    );
    let out = Command::new(dir.join("probe")).output().unwrap();
    assert!(out.status.success());
    let printed = String::from_utf8(out.stdout).unwrap();
    let expected = header::probe_expected();
    for (c, rust) in printed.lines().zip(expected.lines()) {
        assert_eq!(c, rust, "C (left) and Rust (right) disagree");
    }
    assert_eq!(printed.lines().count(), expected.lines().count());
}

/// A C++ program over `walkgen.hpp`: every method of the wrapper.
const CPP_CALLS: &str = r#"#include <cstdio>
#include "walkgen.hpp"
int main(int argc, char **argv) {
    if (argc != 3) return 2;
    walkgen::Client::Options invalid;
    invalid.domain = "no/domain";
    auto bad = walkgen::Client::open(invalid);
    if (bad || bad.error().code != WALKGEN_ERR_INVALID_ARGUMENT || bad.error().message.empty())
        return 3;
    walkgen::Client::Options options;
    options.domain = argv[1];
    options.root_path = argv[2];
    options.ports = WALKGEN_PORTS_TRACKER | WALKGEN_PORT_CMD_VEL | WALKGEN_PORT_FOOTSTEP_PLAN |
                    WALKGEN_PORT_GOAL;
    auto opened = walkgen::Client::open(options);
    if (!opened) {
        std::printf("%s: %s\n", opened.error().name(), opened.error().message.c_str());
        return 4;
    }
    walkgen::Client client = std::move(*opened);
    auto r = client.take_reference();
    auto w = client.wait_reference(std::chrono::milliseconds(1));
    auto s = client.take_status();
    auto d = client.take_robot();
    if (!r || *r || !w || *w || !s || *s || !d || *d) return 5;
    walkgen::ComState state{};
    state.seq = 7;
    state.stamp_ns = walkgen::monotonic_now_ns();
    walkgen::VelocityCommand command{};
    command.seq = 8;
    command.vx_m_s = 0.1;
    walkgen::FootstepPlan plan{};
    plan.seq = 9;
    plan.count = 1;
    plan.footholds[0].foot = WALKGEN_FOOT_LEFT;
    walkgen::GoalPose goal{};
    goal.seq = 10;
    goal.yaw_rad = 0.5;
    if (!client.publish(state) || !client.publish(command) || !client.publish(plan) ||
        !client.publish(goal))
        return 6;
    // The samples live in this process's shared memory: stay until the reader has them.
    while (std::getchar() != EOF) {
    }
    walkgen::Client moved = std::move(client);  // closed once, by `moved`
    std::puts("ok");
    return 0;
}
"#;

#[test]
fn a_cpp17_program_uses_every_method_of_the_wrapper() {
    let exe = std::env::current_exe().unwrap();
    let archive = exe.parent().unwrap().join("libwalkgen_client.a");
    let dir = scratch("header_cpp");
    std::fs::write(dir.join("use.cpp"), CPP_CALLS).unwrap();
    let include = format!("-I{}", include_dir().display());
    let archive = archive.display().to_string();
    compile(
        "g++",
        &[
            "-std=c++17",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            &include,
            "use.cpp",
            &archive,
            "-lpthread",
            "-ldl",
            "-lm",
            "-lrt",
            "-lutil",
            "-o",
            "use",
        ],
        &dir,
    );
    // A stand-in daemon reads what the program publishes.
    let settings = walkgen::ipc::IpcSettings {
        domain: format!("wgcx{}_", std::process::id()),
        service_prefix: "walkgen".into(),
        root_path: Some(dir.join("iox")),
    };
    let daemon = walkgen::ipc::Ipc::join(&settings, "daemon").unwrap();
    let states = daemon.state_receiver().unwrap();
    let commands = daemon.command_receiver().unwrap();
    let plans = daemon.plan_receiver().unwrap();
    let goals = daemon.goal_receiver().unwrap();
    let mut child = Command::new(dir.join("use"))
        .arg(&settings.domain)
        .arg(settings.root_path.as_ref().unwrap())
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (mut state, mut command, mut plan, mut goal) = (None, None, None, None);
    let start = std::time::Instant::now();
    while (state.is_none() || command.is_none() || plan.is_none() || goal.is_none())
        && start.elapsed().as_secs() < 10
    {
        states.wait(std::time::Duration::from_millis(10));
        state = state.or(states.latest().unwrap());
        command = command.or(commands.latest().unwrap());
        plan = plan.or(plans.latest().unwrap());
        goal = goal.or(goals.latest().unwrap());
        if child.try_wait().unwrap().is_some() {
            break;
        }
    }
    drop(child.stdin.take());
    let out = child.wait_with_output().unwrap();
    drop((states, commands, plans, goals, daemon));
    walkgen::ipc::remove_domain(&settings);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}\n{stdout}", out.status);
    assert_eq!(stdout, "ok\n");
    // The library set the version of each.
    let (state, command) = (state.expect("a state"), command.expect("a command"));
    let (plan, goal) = (plan.expect("a plan"), goal.expect("a goal"));
    let version = walkgen::msg::MESSAGE_VERSION;
    assert_eq!((state.version, state.seq), (version, 7));
    assert_eq!(
        (command.version, command.seq, command.vx_m_s),
        (version, 8, 0.1)
    );
    assert_eq!(
        (plan.version, plan.seq, plan.count, plan.footholds[0].foot),
        (version, 9, 1, walkgen::msg::foot::LEFT)
    );
    assert_eq!((goal.version, goal.seq, goal.yaw_rad), (version, 10, 0.5));
}

#[test]
fn every_documented_constant_is_in_the_header() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/messages.md");
    let text = std::fs::read_to_string(&docs).unwrap();
    let section = text
        .split("\n## Constants")
        .nth(1)
        .expect("docs/messages.md has a Constants section");
    let constants = header::constants();
    let mut documented = 0;
    for line in section.lines().filter(|l| l.starts_with("| `")) {
        let mut cells = line.split('|').map(str::trim);
        let name = cells.nth(1).unwrap().trim_matches('`');
        let value: u64 = cells.next().unwrap().parse().unwrap();
        let c = constants
            .iter()
            .find(|c| c.rust_path == name)
            .unwrap_or_else(|| panic!("{name} (docs/messages.md) is not in the header's table"));
        assert_eq!(c.value, value, "{name}");
        documented += 1;
    }
    assert_eq!(
        documented,
        constants.len(),
        "the header has constants the docs lack"
    );
}

/// A C program over the real ABI: every function, through the header's prototypes.
const C_CALLS: &str = r#"#include <stdio.h>
#include <string.h>
#include "walkgen.h"
#define CHECK(call, want) do { int32_t rc_ = (call); if (rc_ != (want)) { \
    char m_[256]; walkgen_last_error_message(m_, sizeof m_); \
    printf("%s: %s, want %s (%s)\n", #call, walkgen_error_name(rc_), #want, m_); return 1; } \
    } while (0)
int main(int argc, char **argv) {
    WalkgenClient *c = NULL;
    WalkgenWalkingReference r;
    WalkgenDaemonStatus s;
    WalkgenRobotDescription d;
    WalkgenComState state;
    WalkgenVelocityCommand command;
    WalkgenFootstepPlan plan;
    WalkgenGoalPose goal;
    memset(&state, 0, sizeof state);
    memset(&command, 0, sizeof command);
    memset(&plan, 0, sizeof plan);
    memset(&goal, 0, sizeof goal);
    if (argc != 3) return 2;
    CHECK(walkgen_open("no/domain", NULL, NULL, WALKGEN_PORTS_TRACKER, &c),
          WALKGEN_ERR_INVALID_ARGUMENT);
    if (walkgen_last_error_message(NULL, 0) == 0) return 3;
    CHECK(walkgen_take_reference(NULL, &r), WALKGEN_ERR_NULL_ARGUMENT);
    CHECK(walkgen_open(argv[1], argv[2], NULL, WALKGEN_PORT_REFERENCE | WALKGEN_PORT_STATUS |
                       WALKGEN_PORT_ROBOT | WALKGEN_PORT_COM_STATE, &c), WALKGEN_OK);
    CHECK(walkgen_take_reference(c, &r), WALKGEN_NO_DATA);
    CHECK(walkgen_wait_reference(c, 1000000, &r), WALKGEN_TIMEOUT);
    CHECK(walkgen_take_status(c, &s), WALKGEN_NO_DATA);
    CHECK(walkgen_take_robot(c, &d), WALKGEN_NO_DATA);
    state.seq = 1;
    state.stamp_ns = walkgen_monotonic_now_ns();
    CHECK(walkgen_publish_com_state(c, &state), WALKGEN_OK);
    CHECK(walkgen_publish_velocity_command(c, &command), WALKGEN_ERR_PORT_NOT_OPEN);
    CHECK(walkgen_publish_footstep_plan(c, &plan), WALKGEN_ERR_PORT_NOT_OPEN);
    CHECK(walkgen_publish_goal(c, &goal), WALKGEN_ERR_PORT_NOT_OPEN);
    walkgen_close(c);
    CHECK(walkgen_open(argv[1], argv[2], NULL, WALKGEN_PORT_CMD_VEL | WALKGEN_PORT_FOOTSTEP_PLAN |
                       WALKGEN_PORT_GOAL, &c), WALKGEN_OK);
    CHECK(walkgen_publish_velocity_command(c, &command), WALKGEN_OK);
    CHECK(walkgen_publish_footstep_plan(c, &plan), WALKGEN_OK);
    CHECK(walkgen_publish_goal(c, &goal), WALKGEN_OK);
    CHECK(walkgen_publish_goal(c, NULL), WALKGEN_ERR_NULL_ARGUMENT);
    walkgen_close(c);
    walkgen_close(NULL);
    printf("%s\n", walkgen_error_name(WALKGEN_ERR_PANIC));
    return 0;
}
"#;

#[test]
fn a_c_program_calls_every_function_through_the_header() {
    // The static library of this build, beside this test binary in `deps/`.
    let exe = std::env::current_exe().unwrap();
    let archive = exe.parent().unwrap().join("libwalkgen_client.a");
    assert!(archive.is_file(), "no {}", archive.display());
    let dir = scratch("header_calls");
    std::fs::write(dir.join("calls.c"), C_CALLS).unwrap();
    let include = format!("-I{}", include_dir().display());
    let archive = archive.display().to_string();
    compile(
        "gcc",
        &[
            "-std=c11",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            &include,
            "calls.c",
            &archive,
            "-lpthread",
            "-ldl",
            "-lm",
            "-lrt",
            "-lutil",
            "-o",
            "calls",
        ],
        &dir,
    );
    let domain = format!("wgch{}_", std::process::id());
    let root = dir.join("iox");
    let out = Command::new(dir.join("calls"))
        .arg(&domain)
        .arg(&root)
        .output()
        .unwrap();
    walkgen::ipc::remove_domain(&walkgen::ipc::IpcSettings {
        domain,
        service_prefix: "walkgen".into(),
        root_path: Some(root),
    });
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}\n{stdout}", out.status);
    assert_eq!(stdout, "WALKGEN_ERR_PANIC\n");
}
