//! The iceoryx2 edge within one process: every topic carries its message unchanged, late
//! subscribers get the newest sample (history), and domains do not see each other.

use std::sync::atomic::{AtomicU32, Ordering};

use walkgen::controller;
use walkgen::ipc::{Ipc, IpcSettings, remove_domain};
use walkgen::msg::{ComState, MESSAGE_VERSION, VelocityCommand};

static N: AtomicU32 = AtomicU32::new(0);

/// A domain of its own, removed on drop.
struct Domain(IpcSettings);

impl Domain {
    fn new() -> Self {
        let domain = format!(
            "wgt{}_{}_",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        );
        let root = std::env::temp_dir().join(format!("{domain}root"));
        Domain(IpcSettings {
            domain,
            service_prefix: "walkgen".into(),
            root_path: Some(root),
        })
    }
}

impl Drop for Domain {
    fn drop(&mut self) {
        remove_domain(&self.0);
    }
}

#[test]
fn a_command_crosses_unchanged_and_late_subscribers_get_the_newest() {
    let d = Domain::new();
    let a = Ipc::join(&d.0, "teleop").unwrap();
    let b = Ipc::join(&d.0, "daemon").unwrap();
    let tx = a.command_sender().unwrap();
    let early = b.command_receiver().unwrap();
    let cmd = |seq| {
        VelocityCommand::new(
            seq,
            seq * 10,
            controller::TrunkVelocity {
                vx_m_s: 0.1 * seq as f64,
                vy_m_s: -0.05,
                wz_rad_s: 0.2,
            },
        )
    };
    for seq in 1..=3 {
        assert_eq!(tx.send(&cmd(seq)).unwrap(), 1);
    }
    let mut seen = Vec::new();
    assert_eq!(early.drain(|c| seen.push(*c)).unwrap(), 3);
    assert_eq!(seen, vec![cmd(1), cmd(2), cmd(3)]);
    assert_eq!(seen[0].version, MESSAGE_VERSION);
    // iceoryx2 has no background thread: the history reaches a late subscriber with the
    // publisher's next send.
    let late = b.command_receiver().unwrap();
    tx.send(&cmd(4)).unwrap();
    let mut late_seen = Vec::new();
    late.drain(|c| late_seen.push(*c)).unwrap();
    assert_eq!(late_seen, vec![cmd(3), cmd(4)]);
    assert_eq!(late.latest().unwrap(), None);
}

#[test]
fn domains_are_isolated() {
    let (d1, d2) = (Domain::new(), Domain::new());
    let a = Ipc::join(&d1.0, "robot").unwrap();
    let b = Ipc::join(&d2.0, "daemon").unwrap();
    let tx = a.state_sender().unwrap();
    let rx = b.state_receiver().unwrap();
    let state = ComState::new(1, 5, 1, &controller::LipmState::at_rest(0.1, 0.0), 0.8);
    assert_eq!(tx.send(&state).unwrap(), 0);
    assert_eq!(rx.latest().unwrap(), None);
}

#[test]
fn a_state_notification_ends_a_wait_until_a_deadline_and_only_once() {
    let d = Domain::new();
    let robot = Ipc::join(&d.0, "robot").unwrap();
    let daemon = Ipc::join(&d.0, "daemon").unwrap();
    let tx = robot.state_sender().unwrap();
    let rx = daemon.state_receiver().unwrap();
    let now = walkgen::rt::monotonic_now_ns;
    // Nothing sent: the wait ends at the deadline, not before.
    let deadline = now() + 2_000_000;
    assert!(!rx.wait_until_ns(deadline));
    assert!(now() >= deadline);
    // A state sent before the wait ends it at once, and the sample stays queued.
    let state = ComState::new(1, 5, 1, &controller::LipmState::at_rest(0.1, 0.0), 0.8);
    tx.send(&state).unwrap();
    assert!(rx.wait_until_ns(now() + 10_000_000_000));
    // Its notification is consumed: the next wait runs to its deadline.
    assert!(!rx.wait_until_ns(now() + 1_000_000));
    // Forgotten notifications end no wait; the samples stay for the tick to drain.
    tx.send(&state).unwrap();
    rx.forget_notifications();
    assert!(!rx.wait_until_ns(now() + 1_000_000));
    let mut seen = 0;
    rx.drain(|s| {
        assert_eq!(*s, state);
        seen += 1;
    })
    .unwrap();
    assert_eq!(seen, 2);
}

#[test]
fn a_polled_receiver_gets_every_sample_and_never_sleeps_on_notifications() {
    let d = Domain::new();
    let robot = Ipc::join(&d.0, "robot").unwrap();
    let daemon = Ipc::join(&d.0, "daemon").unwrap();
    let tx = robot.state_sender().unwrap();
    let polled = daemon
        .polled_receiver::<ComState>(walkgen::ipc::Topic::ComState)
        .unwrap();
    let notified = daemon.state_receiver().unwrap();
    let state = |seq| ComState::new(seq, 5, 1, &controller::LipmState::at_rest(0.1, 0.0), 0.8);
    for seq in 1..=3 {
        assert_eq!(tx.send(&state(seq)).unwrap(), 2);
    }
    // The notified one wakes; the polled one has no listener, so its wait is a short poll
    // (POLL_PERIOD, not the 10 s asked) that reports no notification.
    assert!(notified.wait(std::time::Duration::from_secs(10)));
    assert!(!polled.wait(std::time::Duration::from_secs(10)));
    assert!(!polled.wait_until_ns(walkgen::rt::monotonic_now_ns() + 10_000_000_000));
    let mut seen = Vec::new();
    assert_eq!(polled.drain(|s| seen.push(s.seq)).unwrap(), 3);
    assert_eq!(seen, vec![1, 2, 3]);
    assert_eq!(notified.latest().unwrap().map(|s| s.seq), Some(3));
}
