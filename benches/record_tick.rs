//! The cost of recording on the daemon's tick: two daemon cycles on real iceoryx2 ports, one
//! recording (`--record`: the ring and a real logger thread writing MCAP with zstd) and one
//! not, run alternately tick by tick on the same thread over the same 60 s walk (start, walk,
//! turn, stop), so that both see the same machine at the same moments. Prints the tick's CPU
//! time (thread CPU clock, the daemon's `tick_time`) for each, median / p99 / max and the
//! ratios, the entries dropped, and the recording's size per minute of walk.
//!
//! `cargo bench --bench record_tick` (informative only: timing never gates CI).

use std::num::NonZeroU64;
use std::path::PathBuf;

use walkgen::controller::TrunkVelocity;
use walkgen::daemon::{CoreSettings, DaemonCore, DaemonCycle, DaemonPorts, Feedback};
use walkgen::fake_robot::TrackedReference;
use walkgen::ipc::{Ipc, IpcSettings, Receiver, Sender, Waking, remove_domain};
use walkgen::msg;
use walkgen::qp::SolverKind;
use walkgen::robot::Robot;
use walkgen::rt::{PeriodicSchedule, thread_cpu_now_ns};

const TICKS: u64 = 12_000; // 60 s at 5 ms

struct Rig {
    _ipc: Ipc,
    _peer: Ipc,
    settings: IpcSettings,
    cycle: DaemonCycle,
    commands: Sender<msg::VelocityCommand>,
    states: Sender<msg::ComState>,
    references: Receiver<msg::WalkingReference>,
    schedule: PeriodicSchedule,
    cpu_ns: Vec<u64>,
}

fn rig(robot: &Robot, name: &str) -> Rig {
    let settings = IpcSettings {
        domain: format!("wgb{}{name}_", std::process::id()),
        service_prefix: "walkgen".into(),
        root_path: Some(std::env::temp_dir().join(format!("wgb{}{name}_root", std::process::id()))),
    };
    let ipc = Ipc::join(&settings, "daemon").unwrap();
    let peer = Ipc::join(&settings, "peer").unwrap();
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(robot, robot.timing.horizon_samples);
    let core = DaemonCore::new(
        robot,
        CoreSettings {
            feedback: Feedback::Measured,
            ..CoreSettings::defaults(robot)
        },
    );
    let mut cycle = DaemonCycle::new(
        core,
        SolverKind::ActiveSet.build(variables, rows),
        DaemonPorts::open(&ipc, Waking::Polled).unwrap(),
        20,
    );
    cycle.set_robot_description(msg::RobotDescription::of(robot));
    Rig {
        commands: peer.command_sender().unwrap(),
        states: peer.state_sender().unwrap(),
        references: peer.reference_receiver().unwrap(),
        _ipc: ipc,
        _peer: peer,
        settings,
        cycle,
        schedule: PeriodicSchedule::new(NonZeroU64::new(5_000_000).unwrap(), 1_000_000_000),
        cpu_ns: Vec::with_capacity(TICKS as usize),
    }
}

fn command_at(t_s: f64) -> TrunkVelocity {
    TrunkVelocity {
        vx_m_s: if (0.5..50.0).contains(&t_s) {
            0.25
        } else {
            0.0
        },
        vy_m_s: 0.0,
        wz_rad_s: if (20.0..30.0).contains(&t_s) {
            0.2
        } else {
            0.0
        },
    }
}

impl Rig {
    fn tick(&mut self, k: u64) {
        let now_ns = 1_000_000_000 + k * 5_000_000;
        if k.is_multiple_of(4) {
            let c = msg::VelocityCommand::new(k + 1, now_ns, command_at(k as f64 * 0.005));
            self.commands.send(&c).unwrap();
        }
        if let Some(r) = self.references.latest().unwrap() {
            let com = TrackedReference::from(&r).com.unwrap();
            let s = msg::ComState::new(k + 1, now_ns, msg::COM_STATE_VALID, &com, 0.814);
            self.states.send(&s).unwrap();
        }
        let wake = self.schedule.on_wake(self.schedule.next_target_ns());
        let mut start = 0;
        let mut first = true;
        let mut spent = 0;
        let mut clock = || {
            let t = thread_cpu_now_ns();
            if first {
                start = t;
                first = false;
            } else {
                spent = t - start;
            }
            t
        };
        self.cycle.run(&wake, now_ns, &mut clock);
        self.cpu_ns.push(spent);
    }
}

fn row(name: &str, v: &mut [u64]) -> [f64; 3] {
    v.sort_unstable();
    let at = |q: f64| v[((v.len() as f64 * q).ceil() as usize).clamp(1, v.len()) - 1] as f64 * 1e-3;
    let p = [at(0.5), at(0.99), *v.last().unwrap() as f64 * 1e-3];
    println!("| {name} | {:.1} | {:.1} | {:.1} |", p[0], p[1], p[2]);
    p
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let robot = Robot::load(&root.join("robots/hrp2.toml")).unwrap();
    let dir = std::env::temp_dir().join(format!("wgb{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config_path = root.join("config/walkgen.toml");
    let config = walkgen::config::WalkgenConfig::load(&config_path).unwrap();
    let session = walkgen::record::Session::read(
        &config_path,
        &config.robot,
        config.daemon.solver,
        None,
        msg::RobotDescription::of(&robot),
        5_000_000,
    )
    .unwrap();
    let mcap = dir.join("bench.mcap");
    let (_, rows) = walkgen::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
    let mut on = rig(&robot, "on");
    let mut off = rig(&robot, "off");
    let (sink, handle) = walkgen::record::writer::start(&mcap, &config.record, session).unwrap();
    on.cycle.record_into(sink, rows);
    // The daemon's pace is 5 ms; the bench runs faster, so the logger gets a 5 ms tick's
    // share of time only if it has one: sleep 1 ms every 10 ticks to let it drain.
    for k in 0..TICKS {
        if k.is_multiple_of(2) {
            on.tick(k);
            off.tick(k);
        } else {
            off.tick(k);
            on.tick(k);
        }
        if k % 10 == 9 {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }
    let drops = on.cycle.record_drops();
    let report = handle.finish();
    println!(
        "tick CPU time over {TICKS} ticks (60 s of walk), recording on and off alternately, µs"
    );
    println!();
    println!("| recording | p50 | p99 | max |");
    println!("|---|---|---|---|");
    let a = row("off", &mut off.cpu_ns);
    let b = row("on", &mut on.cpu_ns);
    println!(
        "| ratio on/off | {:.2} | {:.2} | {:.2} |",
        b[0] / a[0],
        b[1] / a[1],
        b[2] / a[2]
    );
    println!();
    println!(
        "recording: {} entries, {} dropped, {} segment(s), {:.2} MB for 60 s of walk = {:.2} MB per minute (zstd)",
        report.entries,
        drops,
        report.segments.len(),
        report.bytes as f64 * 1e-6,
        report.bytes as f64 * 1e-6
    );
    let domains = [on.settings.clone(), off.settings.clone()];
    drop((on, off));
    for d in &domains {
        remove_domain(d);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
