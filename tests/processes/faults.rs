//! The fault-injection suite: a real `walkgen daemon` and `walkgen fake-robot` on a private
//! iceoryx2 domain, driven by command and state publishers of this test process, with every
//! input and fault of the reliability contract injected in turn (README, "Faults and
//! reactions"). Each phase waits (bounded) for the reaction it expects; at the end the whole
//! recorded reference stream is checked (no lost reference, short of those that this test
//! process dropped itself while stalled, tick gaps only where the daemon counted overruns,
//! every CoP inside its support polygon, the robot never fallen) and the
//! daemon's status counters are compared with what was injected. A table of inputs tried,
//! faults injected and reactions seen is printed (`cargo test --profile test-opt --test
//! processes faults:: -- --nocapture`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::live::{self, Live, signal, wait_for};
use walkgen::controller::{self, LipmState};
use walkgen::geometry::{Pose2, Vec2};
use walkgen::ipc::{Ipc, IpcSettings, Topic};
use walkgen::msg::convert::foot_from_code;
use walkgen::msg::{self, DaemonStatus, WalkingReference};
use walkgen::robot::Robot;
use walkgen::rt::monotonic_now_ns;
use walkgen::support::SupportPolygon;

/// The daemon settings of the suite: the defaults, with longer staleness limits so that only
/// the injected stale states and commands are stale on a loaded test machine, and the robot's
/// last state and the teleop's commands from before the 100 ms overrun are still fresh after
/// it (not a borderline case: at the default 100 ms one of those commands was rejected).
const CONFIG: &str = "[daemon]\nstate_stale_ms = 200\nstate_timeout_ms = 400\n\
                      command_timeout_ms = 500\ncommand_stale_ms = 200\nqp_fault_stop_ms = 200\n";
/// The injected QP failures: solves from this index (4 s after the daemon started, a few
/// steps into the first walk; the phase runs first so that no timing of the others matters)
/// ...
const QP_FAULT_FROM: u64 = 800;
/// ... this many in a row (400 ms, more than `qp_fault_stop_ms`).
const QP_FAULT_COUNT: u64 = 80;
/// The forward speed commanded while walking, m/s.
const WALK_M_S: f64 = 0.2;
/// A pause of the recorder between two drains of the reference queue shorter than this cannot
/// have overflowed it: the queue holds `Topic::Reference.capacity().buffer` samples (4), and
/// the daemon publishes the 5th that overflows it no sooner than 4 periods (20 ms) after the
/// 1st, less at most one period of wake-up lateness.
const RECORDER_STALL: Duration = Duration::from_millis(15);

// ---------------------------------------------------------------------------------------
// What the test process records: every reference and status, and whether the robot fell.

#[derive(Default)]
struct Record {
    references: Vec<WalkingReference>,
    /// `stamp_ns` of each reference that the recorder drained first after its own queue
    /// overflowed: the references missing right before it were dropped by this test process,
    /// not lost by the daemon (see [`Recorder::start`]).
    recorder_overflows: Vec<u64>,
    statuses: Vec<DaemonStatus>,
    fallen: bool,
}

struct Recorder {
    record: Arc<Mutex<Record>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Recorder {
    fn start(settings: &IpcSettings) -> Self {
        let record = Arc::new(Mutex::new(Record::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = mpsc::channel();
        let thread = {
            let (record, stop, settings) = (record.clone(), stop.clone(), settings.clone());
            std::thread::spawn(move || {
                // The reference topic queues 4 samples (20 ms): the recorder must not fall
                // behind a loaded machine, so it runs at a real-time priority below the
                // daemon's when it may (root), and never waits for the lock while draining.
                let param = libc::sched_param { sched_priority: 40 };
                // SAFETY: sched_setscheduler on the calling thread with a valid parameter.
                let _ = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
                let ipc = Ipc::join(&settings, "fault-recorder").unwrap();
                let references = ipc.reference_receiver().unwrap();
                let statuses = ipc.status_receiver().unwrap();
                let states = ipc.state_receiver().unwrap();
                ready_tx.send(()).unwrap();
                let (mut refs, mut stats, mut overflows) = (Vec::new(), Vec::new(), Vec::new());
                let queue = Topic::Reference.capacity().buffer;
                let mut drained_at = Instant::now();
                while !stop.load(Ordering::Relaxed) {
                    references.wait(Duration::from_millis(2));
                    // Even so, a stall of the whole process (a loaded host can stop it for
                    // 100 ms) overflows the queue, which then drops its oldest samples. Such a loss has a
                    // signature of its own: the recorder paused longer than the queue lasts,
                    // and the drain after the pause finds the queue full. The references
                    // missing right before that drain are then the recorder's loss, not the
                    // daemon's; a gap anywhere else still fails the test.
                    let start = Instant::now();
                    let first = refs.len();
                    let n = references.drain(|x| refs.push(*x)).unwrap();
                    if n >= queue && start - drained_at > RECORDER_STALL {
                        overflows.push(refs[first].stamp_ns);
                    }
                    drained_at = Instant::now();
                    statuses.drain(|x| stats.push(*x)).unwrap();
                    let mut fallen = false;
                    states
                        .drain(|s| fallen |= s.flags & msg::COM_STATE_FALLEN != 0)
                        .unwrap();
                    if let Ok(mut r) = record.try_lock() {
                        r.references.append(&mut refs);
                        r.recorder_overflows.append(&mut overflows);
                        r.statuses.append(&mut stats);
                        r.fallen |= fallen;
                    } else if fallen {
                        record.lock().unwrap().fallen = true;
                    }
                }
            })
        };
        ready_rx.recv().unwrap();
        Self {
            record,
            stop,
            thread: Some(thread),
        }
    }

    /// Waits up to `timeout` until `done` holds on the record; returns whether it did.
    fn wait(&self, timeout: Duration, mut done: impl FnMut(&Record) -> bool) -> bool {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if done(&self.record.lock().unwrap()) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        false
    }

    /// The CoM x of the newest reference.
    fn last_x_m(&self) -> f64 {
        let r = self.record.lock().unwrap();
        r.references.last().expect("no reference").com_position_m[0]
    }

    /// Number of references recorded so far.
    fn len(&self) -> usize {
        self.record.lock().unwrap().references.len()
    }

    /// Waits until a status assembled after now arrives, and returns it.
    fn fresh_status(&self) -> DaemonStatus {
        let now = monotonic_now_ns();
        let mut out = None;
        assert!(
            self.wait(Duration::from_secs(2), |r| {
                out = r.statuses.last().copied().filter(|s| s.stamp_ns > now);
                out.is_some()
            }),
            "no status"
        );
        out.unwrap()
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// References recorded from index `from` on.
fn since(rec: &Record, from: usize) -> &[WalkingReference] {
    &rec.references[from.min(rec.references.len())..]
}

// ---------------------------------------------------------------------------------------
// The command publisher "teleop A" (50 Hz, its own sequence), steered from the test.

enum Order {
    Velocity(f64, f64, f64),
    Pause(bool),
    /// Send this many commands with a NaN or infinite field.
    NonFinite(u64),
    /// Send this many out of range.
    OutOfRange(u64),
    /// Send this many with a repeated or older sequence number.
    OutOfSequence(u64),
    /// Send this many stamped 1 s in the past.
    Stale(u64),
    Quit,
}

struct Teleop {
    orders: mpsc::Sender<Order>,
    done: mpsc::Receiver<()>,
    thread: Option<JoinHandle<()>>,
}

impl Teleop {
    fn start(settings: &IpcSettings) -> Self {
        let (orders, rx) = mpsc::channel();
        let (done_tx, done) = mpsc::channel();
        let settings = settings.clone();
        let thread = std::thread::spawn(move || {
            let ipc = Ipc::join(&settings, "fault-teleop").unwrap();
            let tx = ipc.command_sender().unwrap();
            let (mut v, mut paused, mut seq) = ((0.0, 0.0, 0.0), false, 0u64);
            let send_stamped = |seq: u64, stamp_ns: u64, v: (f64, f64, f64)| {
                let c = controller::TrunkVelocity {
                    vx_m_s: v.0,
                    vy_m_s: v.1,
                    wz_rad_s: v.2,
                };
                tx.send(&msg::VelocityCommand::new(seq, stamp_ns, c))
                    .unwrap();
            };
            let send = |seq: u64, v: (f64, f64, f64)| send_stamped(seq, monotonic_now_ns(), v);
            loop {
                match rx.recv_timeout(Duration::from_millis(20)) {
                    Ok(Order::Velocity(x, y, z)) => v = (x, y, z),
                    Ok(Order::Pause(p)) => paused = p,
                    Ok(Order::NonFinite(n)) => {
                        let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
                        for i in 0..n {
                            seq += 1;
                            send(seq, (bad[i as usize % 3], v.1, v.2));
                            std::thread::sleep(Duration::from_millis(20));
                        }
                        done_tx.send(()).unwrap();
                    }
                    Ok(Order::OutOfRange(n)) => {
                        for i in 0..n {
                            seq += 1;
                            let huge = [(5.0, v.1, v.2), (v.0, -3.0, v.2), (v.0, v.1, 1e9)];
                            send(seq, huge[i as usize % 3]);
                            std::thread::sleep(Duration::from_millis(20));
                        }
                        done_tx.send(()).unwrap();
                    }
                    Ok(Order::OutOfSequence(n)) => {
                        // Repeats of the last number, then older ones, with a different
                        // speed that must never be taken.
                        for i in 0..n {
                            let s = if i % 2 == 0 {
                                seq
                            } else {
                                seq.saturating_sub(1 + i)
                            };
                            send(s, (0.0, 0.15, 0.0));
                            std::thread::sleep(Duration::from_millis(20));
                        }
                        done_tx.send(()).unwrap();
                    }
                    Ok(Order::Stale(n)) => {
                        // Alone at their ticks (the periodic command paused meanwhile), with
                        // a speed that must never be taken.
                        for _ in 0..n {
                            seq += 1;
                            let old_ns = monotonic_now_ns().saturating_sub(1_000_000_000);
                            send_stamped(seq, old_ns, (0.0, 0.15, 0.0));
                            std::thread::sleep(Duration::from_millis(20));
                        }
                        done_tx.send(()).unwrap();
                    }
                    Ok(Order::Quit) | Err(mpsc::RecvTimeoutError::Disconnected) => return,
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                }
                if !paused {
                    seq += 1;
                    send(seq, v);
                }
            }
        });
        Self {
            orders,
            done,
            thread: Some(thread),
        }
    }

    fn order(&self, o: Order) {
        self.orders.send(o).unwrap();
    }

    /// Sends an injection order and waits until it was sent.
    fn inject(&self, o: Order) {
        self.order(o);
        self.done.recv_timeout(Duration::from_secs(10)).unwrap();
    }
}

impl Drop for Teleop {
    fn drop(&mut self) {
        let _ = self.orders.send(Order::Quit);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A second command publisher flooding `vx` for `duration` as fast as it can (aiming at
/// 10 kHz); returns how many commands it sent.
fn flood(settings: &IpcSettings, vx: f64, duration: Duration) -> JoinHandle<u64> {
    let settings = settings.clone();
    std::thread::spawn(move || {
        let ipc = Ipc::join(&settings, "fault-flood").unwrap();
        let tx = ipc.command_sender().unwrap();
        let c = controller::TrunkVelocity {
            vx_m_s: vx,
            ..Default::default()
        };
        let start = Instant::now();
        let mut seq = 0;
        while start.elapsed() < duration {
            seq += 1;
            tx.send(&msg::VelocityCommand::new(seq, monotonic_now_ns(), c))
                .unwrap();
            let next = start + Duration::from_micros(100 * seq);
            if let Some(wait) = next.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        seq
    })
}

// ---------------------------------------------------------------------------------------
// Independent checks of a reference stream.

/// Signed distance of the CoP to the real support polygon of `r` (positive inside): the
/// stance sole, or the hull of both soles in double support, built by `support` (the core's
/// [`SupportPolygon`] of the real soles).
fn cop_margin_m(support: &mut SupportPolygon, r: &WalkingReference) -> f64 {
    let pose = |foot: &msg::FootReference| {
        Pose2::new(foot.position_m[0], foot.position_m[1], foot.yaw_rad)
    };
    let stance = foot_from_code(r.support);
    support
        .set(stance, &[pose(&r.left_foot), pose(&r.right_foot)])
        .signed_distance(Vec2::new(r.cop_m[0], r.cop_m[1]))
}

/// What a stream of one daemon's references shows.
#[derive(Debug, Default)]
struct StreamCheck {
    references: usize,
    /// References the daemon numbered but that never arrived, other than those below.
    seq_gaps: u64,
    /// Tick after the first lost reference.
    first_gap_at: Option<u64>,
    /// References dropped by the recorder's own queue overflowing (not a loss of the daemon).
    recorder_lost: u64,
    /// Ticks the daemon skipped (overruns): tick gaps less the references missing in them.
    skipped_ticks: u64,
    min_cop_margin_m: f64,
    /// Largest distance between a reference's CoM and where the previous reference carries
    /// it, over the whole stream (a measured state re-bases the plan: the robot really was
    /// elsewhere), m.
    largest_com_step_m: f64,
    /// The same across tick gaps only (overruns): the reference must stay continuous there.
    largest_com_step_over_gap_m: f64,
    /// Tick and flags before and after the largest step.
    largest_step_at: (u64, u32, u32),
    /// The two references around the largest step over a gap.
    over_gap_pair: Option<Box<(WalkingReference, WalkingReference)>>,
}

/// Checks `refs`, one daemon's references in order; `recorder_overflows` as in [`Record`].
fn check_stream(
    robot: &Robot,
    refs: &[WalkingReference],
    recorder_overflows: &[u64],
) -> StreamCheck {
    let mut c = StreamCheck {
        references: refs.len(),
        min_cop_margin_m: f64::INFINITY,
        ..Default::default()
    };
    let mut support = SupportPolygon::of_soles(robot, 0.0);
    for r in refs {
        c.min_cop_margin_m = c.min_cop_margin_m.min(cop_margin_m(&mut support, r));
    }
    for w in refs.windows(2) {
        let missing = w[1].seq - w[0].seq - 1;
        if missing > 0 && recorder_overflows.contains(&w[1].stamp_ns) {
            c.recorder_lost += missing;
        } else if missing > 0 {
            c.seq_gaps += missing;
            c.first_gap_at.get_or_insert(w[1].tick);
        }
        let ticks = w[1].tick - w[0].tick;
        // Every tick publishes one reference: the ticks of the missing ones ran.
        let skipped = (ticks - 1).saturating_sub(missing);
        c.skipped_ticks += skipped;
        // Continuity: the CoM lands where the previous reference's position, velocity and
        // acceleration carry it over the gap (the jerk and the feedback of a measured state
        // account for the rest).
        let dt_s = ticks as f64 * 0.005;
        let carried = |i: usize| {
            let (p, v, a) = (
                w[0].com_position_m[i],
                w[0].com_velocity_m_s[i],
                w[0].com_acceleration_m_s2[i],
            );
            w[1].com_position_m[i] - (p + v * dt_s + 0.5 * a * dt_s * dt_s)
        };
        let step = carried(0).hypot(carried(1));
        if skipped > 0 && step >= c.largest_com_step_over_gap_m {
            c.largest_com_step_over_gap_m = step;
            c.over_gap_pair = Some(Box::new((w[0], w[1])));
        }
        if step > c.largest_com_step_m {
            c.largest_com_step_m = step;
            c.largest_step_at = (w[1].tick, w[0].flags, w[1].flags);
        }
    }
    c
}

// ---------------------------------------------------------------------------------------

struct Row {
    input: &'static str,
    injected: String,
    reaction: String,
}

fn print_table(rows: &[Row]) {
    let w0 = rows.iter().map(|r| r.input.len()).max().unwrap_or(0);
    let w1 = rows.iter().map(|r| r.injected.len()).max().unwrap_or(0);
    eprintln!("\nfault-injection suite");
    eprintln!(
        "{:w0$} | {:w1$} | reaction seen",
        "input / fault", "injected"
    );
    eprintln!(
        "{}-+-{}-+-{}",
        "-".repeat(w0),
        "-".repeat(w1),
        "-".repeat(40)
    );
    for r in rows {
        eprintln!("{:w0$} | {:w1$} | {}", r.input, r.injected, r.reaction);
    }
    eprintln!();
}

fn has_flag(refs: &[WalkingReference], bit: u32) -> usize {
    refs.iter().filter(|r| r.flags & bit != 0).count()
}

fn state_at(x_m: f64, stamp_ns: u64, seq: u64) -> msg::ComState {
    msg::ComState::new(
        seq,
        stamp_ns,
        msg::COM_STATE_VALID,
        &LipmState::at_rest(x_m, 0.0),
        0.814,
    )
}

#[test]
fn every_injected_fault_gets_its_reaction_and_nothing_is_lost() {
    let robot = Robot::load(&live::repo().join("robots/hrp2.toml")).unwrap();
    let mut live = Live::alone("faults");
    live.use_config(CONFIG);
    let settings = live.settings.clone();
    let mut rows = Vec::new();
    let rec = Recorder::start(&settings);

    // The robot first (it publishes its state while idle), then the daemon.
    let mut robot_proc = live.start(&["fake-robot"], "robot1");
    std::thread::sleep(Duration::from_millis(300));
    let faults = format!("{QP_FAULT_FROM}:{QP_FAULT_COUNT}");
    let daemon = live.start(&["daemon", "--fail-qp-solves", &faults], "daemon1");
    assert!(
        rec.wait(Duration::from_secs(20), |r| r.references.len() > 20),
        "the daemon publishes nothing\n{}",
        live.log("daemon1")
    );
    let teleop = Teleop::start(&settings);
    teleop.order(Order::Velocity(WALK_M_S, 0.0, 0.0));
    let walking = |rec: &Recorder, from: usize, steps: u32| {
        rec.wait(Duration::from_secs(15), |r| {
            let s = since(r, from);
            s.first()
                .is_some_and(|a| s.last().unwrap().step_index >= a.step_index + steps)
        })
    };
    assert!(walking(&rec, 0, 2), "not walking\n{}", live.log("daemon1"));
    // --- QP failures (injected in the daemon): the shifted plan, then a stop, then on.
    let from = 0;
    let failed = rec.wait(Duration::from_secs(20), |r| {
        let s = since(r, from);
        has_flag(s, msg::REFERENCE_PLAN_STALE) as u64 >= QP_FAULT_COUNT
            && s.last()
                .is_some_and(|x| x.flags & msg::REFERENCE_PLAN_STALE == 0)
    });
    assert!(
        failed,
        "the injected QP failures never came\n{}",
        live.log("daemon1")
    );
    let stood = rec.wait(Duration::from_secs(10), |r| {
        since(r, from)
            .iter()
            .any(|x| x.phase == msg::phase::STANDING)
    });
    assert!(stood, "no stop after the failing replans");
    assert!(walking(&rec, rec.len(), 2), "no walk after the QP faults");
    let s = rec.fresh_status();
    assert_eq!((s.qp_failures, s.fault_stops), (QP_FAULT_COUNT, 1), "{s:?}");
    {
        // The failures began while walking.
        let r = rec.record.lock().unwrap();
        let first = r
            .references
            .iter()
            .find(|x| x.flags & msg::REFERENCE_PLAN_STALE != 0);
        assert!(first.is_some_and(|x| x.step_index >= 1), "{first:?}");
    }
    {
        let r = rec.record.lock().unwrap();
        let refs = since(&r, from);
        rows.push(Row {
            input: "QP infeasible",
            injected: format!("{QP_FAULT_COUNT} solves fail (400 ms)"),
            reaction: format!(
                "{} refs from the shifted plan, fault stop {} ({} refs FAULT_STOP), stood, walked on; CoP corrections {}",
                has_flag(refs, msg::REFERENCE_PLAN_STALE),
                s.fault_stops,
                has_flag(refs, msg::REFERENCE_FAULT_STOP),
                s.cop_corrections
            ),
        });
    }

    // The command ramps back to the walking speed.
    assert!(rec.wait(Duration::from_secs(5), |r| {
        r.statuses
            .last()
            .is_some_and(|s| (s.command[0] - WALK_M_S).abs() < 1e-9)
    }));

    // --- Commands with NaN / infinite fields: rejected, the last valid one kept.
    teleop.inject(Order::NonFinite(6));
    let s = rec.fresh_status();
    assert_eq!(s.commands_rejected, 6, "{s:?}");
    assert!((s.command[0] - WALK_M_S).abs() < 1e-9, "{s:?}");
    rows.push(Row {
        input: "command with NaN/inf",
        injected: "6 commands".into(),
        reaction: format!(
            "rejected {}, command in force still {:.2} m/s",
            s.commands_rejected, s.command[0]
        ),
    });

    // --- Out of range: clamped.
    teleop.inject(Order::OutOfRange(9));
    let s = rec.fresh_status();
    assert_eq!(s.commands_clamped, 9, "{s:?}");
    let l = robot.command_limits;
    let peak = {
        let r = rec.record.lock().unwrap();
        r.statuses
            .iter()
            .map(|s| (s.command[0], s.command[1].abs(), s.command[2].abs()))
            .fold((0.0f64, 0.0f64, 0.0f64), |a, b| {
                (a.0.max(b.0), a.1.max(b.1), a.2.max(b.2))
            })
    };
    assert!(
        peak.0 <= l.max_forward_m_s + 1e-9
            && peak.1 <= l.max_lateral_m_s + 1e-9
            && peak.2 <= l.max_yaw_rate_rad_s + 1e-9,
        "{peak:?}"
    );
    rows.push(Row {
        input: "command out of range",
        injected: "9 commands (vx 5, vy -3, wz 1e9)".into(),
        reaction: format!(
            "clamped {}, command in force at most ({:.3}, {:.3}, {:.3}), ramped",
            s.commands_clamped, peak.0, peak.1, peak.2
        ),
    });

    // --- Repeated and older sequence numbers: ignored.
    teleop.inject(Order::OutOfSequence(8));
    let s = rec.fresh_status();
    assert_eq!(s.commands_ignored, 8, "{s:?}");
    assert!(
        s.command[1].abs() < 1e-9,
        "an out-of-sequence command was taken: {s:?}"
    );
    rows.push(Row {
        input: "command seq repeated/old",
        injected: "8 commands (vy 0.15)".into(),
        reaction: format!(
            "ignored {}, lateral command in force {:.3}",
            s.commands_ignored, s.command[1]
        ),
    });
    assert!(rec.wait(Duration::from_secs(5), |r| {
        r.statuses
            .last()
            .is_some_and(|s| (s.command[0] - WALK_M_S).abs() < 1e-9)
    }));

    // --- Commands stamped 1 s ago: rejected as stale, the last valid one kept.
    teleop.order(Order::Pause(true));
    teleop.inject(Order::Stale(5));
    let s = rec.fresh_status();
    teleop.order(Order::Pause(false));
    assert_eq!(s.commands_rejected, 6 + 5, "{s:?}");
    assert_eq!(s.last_error, msg::error_code::COMMAND_STALE, "{s:?}");
    assert!(
        s.command[1].abs() < 1e-9 && (s.command[0] - WALK_M_S).abs() < 1e-9,
        "a stale command was taken: {s:?}"
    );
    rows.push(Row {
        input: "command stamped 1 s ago",
        injected: "5 commands (vy 0.15), alone".into(),
        reaction: format!(
            "rejected {} in all, command in force still ({:.2}, {:.3}) m/s",
            s.commands_rejected, s.command[0], s.command[1]
        ),
    });

    // --- A second publisher flooding at 10 kHz: the newest command wins, nothing is lost.
    let from = rec.len();
    let flooder = flood(&settings, 0.1, Duration::from_millis(1500));
    let sent = flooder.join().unwrap();
    let s = rec.fresh_status();
    assert!(
        s.command[0] < 0.15,
        "the flood's newer commands did not win: {s:?}"
    );
    {
        let r = rec.record.lock().unwrap();
        let c = check_stream(&robot, since(&r, from), &r.recorder_overflows);
        assert_eq!(c.seq_gaps, 0, "references lost during the flood: {c:?}");
        rows.push(Row {
            input: "second publisher, flood",
            injected: format!("{sent} commands in 1.5 s ({:.1} kHz)", sent as f64 / 1500.0),
            reaction: format!(
                "newest wins (vx in force {:.3}); {} references, 0 lost, {} ticks skipped",
                s.command[0], c.references, c.skipped_ticks
            ),
        });
    }

    // --- No command for longer than command_timeout_ms: stop and stand; resume after.
    let from = rec.len();
    teleop.order(Order::Pause(true));
    let stood = rec.wait(Duration::from_secs(10), |r| {
        since(r, from).last().is_some_and(|x| {
            x.phase == msg::phase::STANDING && x.flags & msg::REFERENCE_COMMAND_TIMEOUT != 0
        })
    });
    assert!(stood, "no stop on the command timeout");
    teleop.order(Order::Pause(false));
    let from_resume = rec.len();
    assert!(walking(&rec, from_resume, 2), "no walk after the timeout");
    let s = rec.fresh_status();
    assert_eq!(s.command_timeouts, 1, "{s:?}");
    rows.push(Row {
        input: "no command",
        injected: "silence until standing".into(),
        reaction: format!(
            "timeout {}, COMMAND_TIMEOUT flag, stood in double support, walked again",
            s.command_timeouts
        ),
    });

    // --- CoM states: NaN, stale, jump (from a second state publisher).
    {
        let ipc = Ipc::join(&settings, "fault-states").unwrap();
        let tx = ipc.state_sender().unwrap();
        let x = rec.last_x_m();
        for i in 0..3 {
            let mut nan = state_at(x, monotonic_now_ns(), 100 + i);
            nan.velocity_m_s[0] = f64::NAN;
            tx.send(&nan).unwrap();
            std::thread::sleep(Duration::from_millis(20));
            tx.send(&state_at(x, monotonic_now_ns() - 1_000_000_000, 200 + i))
                .unwrap();
            std::thread::sleep(Duration::from_millis(20));
            tx.send(&state_at(x + 0.5, monotonic_now_ns(), 300 + i))
                .unwrap();
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let s = rec.fresh_status();
    assert_eq!(
        (s.states_rejected, s.states_stale, s.states_jumped),
        (3, 3, 3),
        "{s:?}"
    );
    rows.push(Row {
        input: "CoM state NaN / stale / jump",
        injected: "3 + 3 + 3 states".into(),
        reaction: format!(
            "rejected {}, stale {}, jumped {}; walking on (mode {})",
            s.states_rejected, s.states_stale, s.states_jumped, s.mode
        ),
    });

    // --- The fake robot killed (SIGKILL) and restarted after the state timeout.
    let from = rec.len();
    live.kill(robot_proc);
    assert!(
        rec.wait(Duration::from_secs(5), |r| has_flag(
            since(r, from),
            msg::REFERENCE_STATE_LOST
        ) > 0),
        "no state timeout"
    );
    std::thread::sleep(Duration::from_millis(300));
    robot_proc = live.start(
        &["fake-robot", "--report", &live.path("robot2.json")],
        "robot2",
    );
    let back = rec.wait(Duration::from_secs(10), |r| {
        since(r, from).last().is_some_and(|x| {
            x.flags & (msg::REFERENCE_STATE_LOST | msg::REFERENCE_FROM_MODEL) == 0
                && x.state_seq > 0
        })
    });
    assert!(
        back,
        "states not taken again after the restart\n{}",
        live.log("robot2")
    );
    assert!(
        live.log("robot2")
            .contains("starting from its newest reference"),
        "the restarted robot did not take the history\n{}",
        live.log("robot2")
    );
    assert!(walking(&rec, rec.len(), 2), "no walk after the restart");
    let s = rec.fresh_status();
    assert_eq!(s.state_timeouts, 1, "{s:?}");
    {
        let r = rec.record.lock().unwrap();
        let refs = since(&r, from);
        rows.push(Row {
            input: "fake robot SIGKILL + restart",
            injected: "kill, 0.3 s after the state timeout restart".into(),
            reaction: format!(
                "{} refs from the model, {} with STATE_LOST (timeout {}), restarted robot resynced, walked on",
                has_flag(refs, msg::REFERENCE_FROM_MODEL),
                has_flag(refs, msg::REFERENCE_STATE_LOST),
                s.state_timeouts
            ),
        });
    }
    // --- An overrun: the daemon stopped for 100 ms (SIGSTOP / SIGCONT).
    let before = rec.fresh_status();
    signal(&live.children[daemon], libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(100));
    signal(&live.children[daemon], libc::SIGCONT);
    std::thread::sleep(Duration::from_millis(300));
    let s = rec.fresh_status();
    assert!(s.overruns >= before.overruns + 15, "{before:?}\n{s:?}");
    rows.push(Row {
        input: "tick overrun",
        injected: "daemon stopped 100 ms".into(),
        reaction: format!(
            "skipped ahead, overruns {} -> {}, reference continuous (checked below)",
            before.overruns, s.overruns
        ),
    });

    // --- Stop, then the whole stream of the first daemon against its counters.
    teleop.order(Order::Velocity(0.0, 0.0, 0.0));
    assert!(rec.wait(Duration::from_secs(10), |r| {
        r.statuses
            .last()
            .is_some_and(|s| s.mode == msg::mode::STANDING && s.command[0] == 0.0)
    }));
    let last = rec.fresh_status();
    let kill_index = rec.len();
    {
        let r = rec.record.lock().unwrap();
        let upto: Vec<WalkingReference> = r
            .references
            .iter()
            .filter(|x| x.stamp_ns <= last.stamp_ns)
            .copied()
            .collect();
        let c = check_stream(&robot, &upto, &r.recorder_overflows);
        assert_eq!(c.seq_gaps, 0, "references lost: {c:?}");
        assert_eq!(
            c.skipped_ticks, last.overruns,
            "tick gaps not counted as overruns: {c:?}"
        );
        assert!(
            c.min_cop_margin_m > -1e-6,
            "a CoP outside its polygon: {c:?}"
        );
        assert!(
            c.largest_com_step_over_gap_m < 5e-3,
            "the reference jumped over an overrun: {c:?}"
        );
        assert!(!r.fallen, "the robot fell");
        eprintln!("first daemon: {c:?}\nfinal status: {last:?}");
    }
    assert_eq!(
        (
            last.commands_rejected,
            last.commands_clamped,
            last.commands_ignored,
            last.command_timeouts
        ),
        (11, 9, 8, 1),
        "{last:?}"
    );
    assert_eq!(
        (
            last.states_rejected,
            last.states_stale,
            last.states_jumped,
            last.state_timeouts
        ),
        (3, 3, 3, 1),
        "{last:?}"
    );
    assert_eq!((last.qp_failures, last.fault_stops), (QP_FAULT_COUNT, 1));
    // The planner itself never put a CoP outside: the guard had nothing to correct.
    assert_eq!(last.cop_corrections, 0, "{last:?}");

    // --- The daemon killed (SIGKILL) and restarted: publishing within a second, standing
    // where the robot stands.
    let robot_x = rec.last_x_m();
    live.kill(daemon);
    let killed_at = monotonic_now_ns();
    std::thread::sleep(Duration::from_millis(200));
    let started = Instant::now();
    let daemon2 = live.start(&["daemon"], "daemon2");
    let mut first: Option<WalkingReference> = None;
    let published = rec.wait(Duration::from_secs(5), |r| {
        first = r.references[kill_index..]
            .iter()
            .find(|x| x.stamp_ns > killed_at)
            .copied();
        first.is_some()
    });
    let startup = started.elapsed();
    assert!(
        published,
        "the restarted daemon publishes nothing\n{}",
        live.log("daemon2")
    );
    let first = first.unwrap();
    assert!(
        startup < Duration::from_secs(1),
        "first reference after {startup:?}"
    );
    assert_eq!(
        (first.tick, first.phase),
        (0, msg::phase::STANDING),
        "{first:?}"
    );
    assert!(
        (first.com_position_m[0] - robot_x).abs() < 0.05,
        "{first:?} vs x {robot_x}"
    );
    teleop.order(Order::Velocity(WALK_M_S, 0.0, 0.0));
    let restart_index = rec.len();
    assert!(
        walking(&rec, restart_index, 3),
        "the restarted daemon does not walk\n{}",
        live.log("daemon2")
    );
    rows.push(Row {
        input: "daemon SIGKILL + restart",
        injected: "kill, restart 0.2 s later".into(),
        reaction: format!(
            "first reference {:.0} ms after the start, tick 0, standing at x {:.3} (robot at {:.3}), walked",
            startup.as_secs_f64() * 1e3,
            first.com_position_m[0],
            robot_x
        ),
    });

    // --- SIGTERM twice while walking: exit at once with 130.
    signal(&live.children[daemon2], libc::SIGTERM);
    std::thread::sleep(Duration::from_millis(100));
    let t = Instant::now();
    signal(&live.children[daemon2], libc::SIGTERM);
    let status = wait_for(&mut live.children[daemon2], Duration::from_secs(5));
    assert_eq!(
        status.code(),
        Some(130),
        "{status}\n{}",
        live.log("daemon2")
    );
    rows.push(Row {
        input: "SIGTERM twice",
        injected: "while walking".into(),
        reaction: format!("exit 130 after {:.0} ms", t.elapsed().as_secs_f64() * 1e3),
    });

    // --- The robot side: never fallen, no violation; no process panicked.
    drop(teleop);
    assert!(
        live.terminate(robot_proc, Duration::from_secs(10))
            .success()
    );
    let report = live.report("robot2.json");
    assert_eq!(report["fallen"], false, "{report}");
    assert_eq!(report["violations"], 0, "{report}");
    {
        let r = rec.record.lock().unwrap();
        assert!(!r.fallen, "the robot fell");
        let c = check_stream(
            &robot,
            &r.references[restart_index..],
            &r.recorder_overflows,
        );
        assert!(c.min_cop_margin_m > -1e-6, "{c:?}");
        assert_eq!(c.seq_gaps, 0, "{c:?}");
    }
    for log in ["daemon1", "daemon2", "robot1", "robot2"] {
        assert!(
            !live.log(log).contains("panicked"),
            "{log}: {}",
            live.log(log)
        );
    }
    print_table(&rows);
}
