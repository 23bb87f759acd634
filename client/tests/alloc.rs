//! After `walkgen_open`, the C API allocates nothing of its own: taking a reference, a status
//! and a robot description (with and without a sample queued), waiting for a reference
//! (arriving, and timing out) and naming a code allocate nothing; publishing a CoM state, a
//! velocity command, a footstep plan or a goal allocates exactly once each, iceoryx2 0.10's
//! `Rc` per loaned sample (freed at the send; the daemon's own allocation test counts it the
//! same way, see `tests/alloc/daemon_alloc.rs`). Counted with the counting allocator of `tests/alloc/` on the
//! calling thread, against a stand-in daemon (walkgen's own ports) on a private domain.

#[path = "../../tests/alloc/alloc_counter.rs"]
mod alloc_counter;

use std::ffi::CString;

use walkgen::ipc::{Ipc, IpcSettings, remove_domain};
use walkgen::msg::{
    ComState, DaemonStatus, FootstepPlan, GoalPose, MESSAGE_VERSION, RobotDescription,
    VelocityCommand, WalkingReference,
};
use walkgen_client::abi::*;
use walkgen_client::client::Ports;
use walkgen_client::error::Code;

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

/// The domain of this test, removed on drop.
struct Domain(IpcSettings);

impl Drop for Domain {
    fn drop(&mut self) {
        remove_domain(&self.0);
    }
}

fn zeroed<T>() -> T {
    // SAFETY: the messages are plain integers and floats; all zero is a value.
    unsafe { std::mem::zeroed() }
}

#[test]
fn after_open_reads_allocate_nothing_and_a_publish_only_iceoryx2s_loan() {
    let name = format!("wgca{}_", std::process::id());
    let domain = Domain(IpcSettings {
        root_path: Some(std::env::temp_dir().join(format!("{name}root"))),
        domain: name,
        service_prefix: "walkgen".into(),
    });
    let daemon = Ipc::join(&domain.0, "daemon").unwrap();
    let references = daemon.reference_sender().unwrap();
    let statuses = daemon.status_sender().unwrap();
    let robots = daemon.robot_sender().unwrap();
    let states = daemon.state_receiver().unwrap();
    let commands = daemon.command_receiver().unwrap();
    let plans = daemon.plan_receiver().unwrap();
    let goals = daemon.goal_receiver().unwrap();

    let c_domain = CString::new(domain.0.domain.clone()).unwrap();
    let c_root = CString::new(domain.0.root_path.as_ref().unwrap().to_str().unwrap()).unwrap();
    let mut client = std::ptr::null_mut();
    // SAFETY: valid strings and out pointer.
    let opened = unsafe {
        walkgen_open(
            c_domain.as_ptr(),
            c_root.as_ptr(),
            std::ptr::null(),
            Ports::TRACKER | Ports::CMD_VEL | Ports::FOOTSTEP_PLAN | Ports::GOAL,
            &mut client,
        )
    };
    assert_eq!(opened, Code::Ok as i32);

    let mut reference = WalkingReference {
        version: MESSAGE_VERSION,
        ..zeroed()
    };
    let status = DaemonStatus {
        version: MESSAGE_VERSION,
        ..zeroed()
    };
    let robot = RobotDescription {
        version: MESSAGE_VERSION,
        ..zeroed()
    };
    let state: ComState = zeroed();
    let command: VelocityCommand = zeroed();
    let plan: FootstepPlan = zeroed();
    let goal: GoalPose = zeroed();
    let (mut r_out, mut s_out, mut d_out) = (zeroed(), zeroed(), zeroed());

    // One round: the stand-in daemon publishes (not counted), then every call of the client,
    // counted; returns the codes and the allocations of the reads and of the publishes.
    let mut round = |seq: u64| {
        reference.seq = seq;
        references.send(&reference).unwrap();
        statuses.send(&status).unwrap();
        robots.send(&robot).unwrap();
        // SAFETY (both blocks): an open client and valid pointers.
        let (reads, read_allocations) = alloc_counter::armed(|| unsafe {
            [
                walkgen_take_reference(client, &mut r_out),
                walkgen_take_reference(client, &mut r_out),
                walkgen_take_status(client, &mut s_out),
                walkgen_take_robot(client, &mut d_out),
                walkgen_wait_reference(client, 1_000_000, &mut r_out),
                walkgen_error_name(Code::NoData as i32).is_null().into(),
            ]
        });
        let (publishes, publish_allocations) = alloc_counter::armed(|| unsafe {
            [
                walkgen_publish_com_state(client, &state),
                walkgen_publish_velocity_command(client, &command),
                walkgen_publish_footstep_plan(client, &plan),
                walkgen_publish_goal(client, &goal),
            ]
        });
        states.drain(|_| {}).unwrap();
        commands.drain(|_| {}).unwrap();
        plans.drain(|_| {}).unwrap();
        goals.drain(|_| {}).unwrap();
        ((reads, publishes), (read_allocations, publish_allocations))
    };
    let expected = ([0, 1, 0, 0, 2, 0], [0, 0, 0, 0]);
    assert_eq!(round(1).0, expected);
    for seq in 2..200 {
        let (codes, allocations) = round(seq);
        assert_eq!(codes, expected, "round {seq}");
        assert_eq!(allocations, (0, 4), "round {seq}: (reads, publishes)");
    }
    assert_eq!(r_out.seq, 199);
    // SAFETY: open, closed once.
    unsafe { walkgen_close(client) };
}
