#!/usr/bin/env python3
"""A whole-body-tracker-side subscriber of walkgen, over the official iceoryx2 Python bindings.

Subscribes to `<service-prefix>/reference` (a `walkgen::WalkingReference` every 5 ms tick) and
prints each reference, as one JSON object per line (`--json`) or as a human-readable line.
It sleeps on the topic's event service (the daemon notifies after each sample) and drains the
subscriber when woken. With `--status` it also prints the daemon's `walkgen::DaemonStatus`,
with `--robot` the `walkgen::RobotDescription` of topic `robot` once.

The message contract (fields, offsets, units, service settings) is docs/messages.md; the
ctypes structures below mirror it byte for byte.

    pip install iceoryx2==0.10.0
    python3 scripts/tracker_client.py --domain iox2_ --count 10 --json

Exit status: 0 after --count references (or on SIGINT/SIGTERM), 2 when no reference arrived
for --timeout-s, 3 when a message with an unknown version arrived, 1 on an iceoryx2 error.
"""

import argparse
import ctypes
import json
import signal
import sys
import time

try:
    import iceoryx2 as iox2
except ImportError:  # pragma: no cover - reported to the user
    sys.exit("tracker_client.py: the iceoryx2 Python bindings are missing: "
             "python3 -m pip install iceoryx2==0.10.0")

# The layout version this client understands (walkgen::msg::MESSAGE_VERSION).
MESSAGE_VERSION = 4
MAX_PLANNED_FOOTSTEPS = 8

# WalkingReference.flags bits.
REFERENCE_FLAGS = {
    1 << 0: "REPLANNED",
    1 << 1: "PLAN_STALE",
    1 << 2: "FROM_MODEL",
    1 << 3: "STOPPING",
    1 << 4: "FELL_BACK",
    1 << 5: "COMMAND_TIMEOUT",
    1 << 6: "STATE_LOST",
    1 << 7: "COP_CORRECTED",
    1 << 8: "FAULT_STOP",
    1 << 9: "PLAN_EXPIRED",
    1 << 10: "FAULT",
}
PHASES = {0: "STANDING", 1: "STARTING", 2: "SINGLE", 3: "DOUBLE"}
FEET = {0: "BOTH", 1: "LEFT", 2: "RIGHT"}
MODES = {0: "STANDING", 1: "WALKING", 2: "STOPPING", 3: "PLAN_STALE", 4: "FAULT"}
# DaemonStatus.fault_reason values.
FAULT_REASONS = {0: "NONE", 1: "CAPTURE_POINT_UNREACHABLE", 2: "REPLANS_FAILING",
                 3: "STATE_DIVERGED", 4: "ROBOT_FALLEN"}
RT_STEPS = ("SCHED_FIFO", "mlockall", "CPU affinity", "timer slack")
RT_CODES = {0: "skipped", 1: "applied", 2: "refused", 3: "?"}

# Topic capacities of the walkgen services (Topic::capacity in src/ipc/mod.rs): the same
# settings as the Rust side, so whichever process creates a service the others can open it.
REFERENCE_CAPACITY = dict(history=1, buffer=4, publishers=2, subscribers=8)
STATUS_CAPACITY = dict(history=1, buffer=4, publishers=2, subscribers=8)
ROBOT_CAPACITY = dict(history=1, buffer=4, publishers=2, subscribers=8)
MAX_NODES = 16


class FootReference(ctypes.Structure):
    _fields_ = [
        ("position_m", ctypes.c_double * 3),
        ("yaw_rad", ctypes.c_double),
        ("velocity_m_s", ctypes.c_double * 3),
        ("reserved", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "walkgen::FootReference"


class PlannedFootstep(ctypes.Structure):
    _fields_ = [
        ("position_m", ctypes.c_double * 2),
        ("yaw_rad", ctypes.c_double),
        ("touchdown_in_s", ctypes.c_double),
        ("foot", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "walkgen::PlannedFootstep"


class WalkingReference(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("tick", ctypes.c_uint64),
        ("state_stamp_ns", ctypes.c_uint64),
        ("state_seq", ctypes.c_uint64),
        ("solve_us", ctypes.c_double),
        ("com_position_m", ctypes.c_double * 3),
        ("com_velocity_m_s", ctypes.c_double * 3),
        ("com_acceleration_m_s2", ctypes.c_double * 3),
        ("cop_m", ctypes.c_double * 2),
        ("trunk_yaw_rad", ctypes.c_double),
        ("trunk_yaw_rate_rad_s", ctypes.c_double),
        ("left_foot", FootReference),
        ("right_foot", FootReference),
        ("phase", ctypes.c_uint32),
        ("support", ctypes.c_uint32),
        ("step_index", ctypes.c_uint32),
        ("footstep_count", ctypes.c_uint32),
        ("footsteps", PlannedFootstep * MAX_PLANNED_FOOTSTEPS),
    ]

    @staticmethod
    def type_name() -> str:
        return "walkgen::WalkingReference"


class WindowStats(ctypes.Structure):
    _fields_ = [
        ("p50_us", ctypes.c_double),
        ("p99_us", ctypes.c_double),
        ("max_us", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "walkgen::WindowStats"


class DaemonStatus(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint32),
        ("mode", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("ticks", ctypes.c_uint64),
        ("overruns", ctypes.c_uint64),
        ("qp_failures", ctypes.c_uint64),
        ("fallbacks", ctypes.c_uint64),
        ("commands_rejected", ctypes.c_uint64),
        ("commands_clamped", ctypes.c_uint64),
        ("commands_ignored", ctypes.c_uint64),
        ("command_timeouts", ctypes.c_uint64),
        ("states_rejected", ctypes.c_uint64),
        ("states_jumped", ctypes.c_uint64),
        ("states_stale", ctypes.c_uint64),
        ("state_timeouts", ctypes.c_uint64),
        ("cop_corrections", ctypes.c_uint64),
        ("fault_stops", ctypes.c_uint64),
        ("solve_time", WindowStats),
        ("tick_time", WindowStats),
        ("tick_lateness", WindowStats),
        ("rt_setup", ctypes.c_uint32),
        ("last_error", ctypes.c_uint32),
        ("reference_flags", ctypes.c_uint32),
        ("fault_reason", ctypes.c_uint32),
        ("command", ctypes.c_double * 3),
        ("guard_faults", ctypes.c_uint64),
        ("references_rejected", ctypes.c_uint64),
        ("clock_fallback_ticks", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "walkgen::DaemonStatus"


class RobotDescription(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("gravity_m_s2", ctypes.c_double),
        ("com_height_m", ctypes.c_double),
        ("control_period_s", ctypes.c_double),
        ("sample_period_s", ctypes.c_double),
        ("single_support_s", ctypes.c_double),
        ("double_support_s", ctypes.c_double),
        ("sole_length_m", ctypes.c_double),
        ("sole_width_m", ctypes.c_double),
        ("sole_center_m", ctypes.c_double * 2),
        ("cop_margin_m", ctypes.c_double),
        ("max_feet_angle_rad", ctypes.c_double),
        ("max_feet_opening_rad", ctypes.c_double),
        ("max_forward_m_s", ctypes.c_double),
        ("max_backward_m_s", ctypes.c_double),
        ("max_lateral_m_s", ctypes.c_double),
        ("max_yaw_rate_rad_s", ctypes.c_double),
        ("linear_acceleration_m_s2", ctypes.c_double),
        ("yaw_acceleration_rad_s2", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "walkgen::RobotDescription"


def robot_dict(d: RobotDescription) -> dict:
    out = {"type": "robot"}
    for name, _ in RobotDescription._fields_:
        value = getattr(d, name)
        out[name] = list(value) if name == "sole_center_m" else value
    return out


# The sizes and offsets of docs/messages.md (checked there against the Rust structs).
assert ctypes.sizeof(FootReference) == 64 and ctypes.alignment(FootReference) == 8
assert ctypes.sizeof(PlannedFootstep) == 40 and ctypes.alignment(PlannedFootstep) == 8
assert ctypes.sizeof(WalkingReference) == 624 and ctypes.alignment(WalkingReference) == 8
assert WalkingReference.left_foot.offset == 160 and WalkingReference.phase.offset == 288
assert WalkingReference.footsteps.offset == 304
assert ctypes.sizeof(WindowStats) == 24
assert ctypes.sizeof(DaemonStatus) == 272 and ctypes.alignment(DaemonStatus) == 8
assert DaemonStatus.guard_faults.offset == 248
assert DaemonStatus.rt_setup.offset == 208 and DaemonStatus.command.offset == 224
assert ctypes.sizeof(RobotDescription) == 176 and ctypes.alignment(RobotDescription) == 8
assert RobotDescription.sole_center_m.offset == 88


class VersionError(Exception):
    pass


def check_version(kind: str, msg) -> None:
    if msg.version != MESSAGE_VERSION:
        raise VersionError(
            f"refusing a {kind} with version {msg.version} (seq {msg.seq}): this client "
            f"knows message version {MESSAGE_VERSION} only; update scripts/tracker_client.py "
            f"to the walkgen that publishes it")


def flag_names(flags: int) -> list:
    names = [n for bit, n in REFERENCE_FLAGS.items() if flags & bit]
    unknown = flags & ~sum(REFERENCE_FLAGS)
    if unknown:
        names.append(f"0x{unknown:x}")
    return names


def reference_dict(r: WalkingReference) -> dict:
    count = int(r.footstep_count)
    first = None
    if count > 0:
        f = r.footsteps[0]
        first = {
            "position_m": list(f.position_m),
            "yaw_rad": f.yaw_rad,
            "touchdown_in_s": f.touchdown_in_s,
            "foot": int(f.foot),
            "foot_name": FEET.get(f.foot, str(f.foot)),
        }
    return {
        "type": "reference",
        "version": int(r.version),
        "seq": int(r.seq),
        "tick": int(r.tick),
        "stamp_ns": int(r.stamp_ns),
        "state_seq": int(r.state_seq),
        "com_position_m": list(r.com_position_m),
        "com_velocity_m_s": list(r.com_velocity_m_s),
        "cop_m": list(r.cop_m),
        "trunk_yaw_rad": r.trunk_yaw_rad,
        "left_foot_m": list(r.left_foot.position_m),
        "right_foot_m": list(r.right_foot.position_m),
        "phase": int(r.phase),
        "phase_name": PHASES.get(r.phase, str(r.phase)),
        "support": int(r.support),
        "support_name": FEET.get(r.support, str(r.support)),
        "step_index": int(r.step_index),
        "footstep_count": count,
        "first_footstep": first,
        "flags": int(r.flags),
        "flag_names": flag_names(r.flags),
        "solve_us": r.solve_us,
    }


def reference_line(d: dict) -> str:
    x, y, z = d["com_position_m"]
    cx, cy = d["cop_m"]
    line = (f"ref seq {d['seq']:>6} tick {d['tick']:>6}  com ({x:+.4f}, {y:+.4f}, {z:.3f}) m"
            f"  cop ({cx:+.4f}, {cy:+.4f}) m  {d['phase_name']:<8} support "
            f"{d['support_name']:<5} steps {d['footstep_count']}")
    f = d["first_footstep"]
    if f is not None:
        fx, fy = f["position_m"]
        line += f" next {f['foot_name']} ({fx:+.3f}, {fy:+.3f}) in {f['touchdown_in_s']:.3f} s"
    line += f"  solve {d['solve_us']:.0f} us"
    if d["flag_names"]:
        line += "  [" + " ".join(d["flag_names"]) + "]"
    return line


def rt_setup_names(bits: int) -> dict:
    return {step: RT_CODES[(bits >> (2 * i)) & 0b11] for i, step in enumerate(RT_STEPS)}


def status_dict(s: DaemonStatus) -> dict:
    def stats(w):
        return {"p50_us": w.p50_us, "p99_us": w.p99_us, "max_us": w.max_us}

    return {
        "type": "status",
        "version": int(s.version),
        "seq": int(s.seq),
        "stamp_ns": int(s.stamp_ns),
        "mode": int(s.mode),
        "mode_name": MODES.get(s.mode, str(s.mode)),
        "ticks": int(s.ticks),
        "overruns": int(s.overruns),
        "qp_failures": int(s.qp_failures),
        "fallbacks": int(s.fallbacks),
        "commands_rejected": int(s.commands_rejected),
        "commands_clamped": int(s.commands_clamped),
        "commands_ignored": int(s.commands_ignored),
        "command_timeouts": int(s.command_timeouts),
        "states_rejected": int(s.states_rejected),
        "states_jumped": int(s.states_jumped),
        "states_stale": int(s.states_stale),
        "state_timeouts": int(s.state_timeouts),
        "cop_corrections": int(s.cop_corrections),
        "fault_stops": int(s.fault_stops),
        "solve_time": stats(s.solve_time),
        "tick_time": stats(s.tick_time),
        "tick_lateness": stats(s.tick_lateness),
        "rt_setup": int(s.rt_setup),
        "rt_setup_steps": rt_setup_names(s.rt_setup),
        "last_error": int(s.last_error),
        "reference_flags": int(s.reference_flags),
        "fault_reason": int(s.fault_reason),
        "fault_reason_name": FAULT_REASONS.get(s.fault_reason, str(s.fault_reason)),
        "command": list(s.command),
        "guard_faults": int(s.guard_faults),
        "references_rejected": int(s.references_rejected),
        "clock_fallback_ticks": int(s.clock_fallback_ticks),
    }


def status_line(d: dict) -> str:
    rt = ", ".join(f"{k} {v}" for k, v in d["rt_setup_steps"].items())
    return (f"status seq {d['seq']} {d['mode_name']} ticks {d['ticks']} overruns "
            f"{d['overruns']} qp_failures {d['qp_failures']} solve p99 "
            f"{d['solve_time']['p99_us']:.0f} us tick p99 {d['tick_time']['p99_us']:.0f} us "
            f"lateness p99 {d['tick_lateness']['p99_us']:.0f} us  rt: {rt}  "
            f"last_error {d['last_error']} fault_reason {d['fault_reason_name']}")


def retry(what: str, attempt, deadline_s: float = 2.0):
    """Runs `attempt` until it succeeds or `deadline_s` passed: another process may be
    creating the same service at this moment."""
    end = time.monotonic() + deadline_s
    while True:
        try:
            return attempt()
        except Exception as e:  # iceoryx2 errors are plain Exception subclasses
            if time.monotonic() > end:
                raise RuntimeError(f"{what}: {type(e).__name__}: {e}") from e
            time.sleep(0.01)


class Topic:
    """A subscriber and a listener on one walkgen topic."""

    def __init__(self, node, name: str, payload, cap: dict):
        service_name = iox2.ServiceName.new(name)
        self.service = retry(name, lambda: (
            node.service_builder(service_name)
            .publish_subscribe(payload)
            .history_size(cap["history"])
            .subscriber_max_buffer_size(cap["buffer"])
            .max_publishers(cap["publishers"])
            .max_subscribers(cap["subscribers"])
            .max_nodes(MAX_NODES)
            .enable_safe_overflow(True)
            .open_or_create()))
        self.event = retry(f"{name} (event)", lambda: (
            node.service_builder(service_name).event().max_nodes(MAX_NODES).open_or_create()))
        self.subscriber = retry(f"{name} subscriber",
                                lambda: self.service.subscriber_builder().create())
        self.listener = retry(f"{name} listener",
                              lambda: self.event.listener_builder().create())

    def drain(self):
        """Yields a copy of every queued payload, oldest first. Clears pending wake-ups
        first, so a sample that arrives during the drain wakes the next wait."""
        self.listener.try_wait()
        while True:
            sample = self.subscriber.receive()
            if sample is None:
                return
            # Copy out of shared memory and release the sample at once.
            payload = type(sample.payload().contents).from_buffer_copy(sample.payload().contents)
            del sample
            yield payload


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--domain", default="iox2_",
                   help="iceoryx2 domain (global prefix), as `ipc.domain` / `walkgen --domain`"
                        " (default iox2_)")
    p.add_argument("--ipc-root", default=None,
                   help="iceoryx2 root path, as `ipc.root_path` / `walkgen --ipc-root` "
                        "(default: the iceoryx2 default, /tmp/iceoryx2/)")
    p.add_argument("--service-prefix", default="walkgen",
                   help="first part of the service names (default walkgen)")
    p.add_argument("--count", type=int, default=0,
                   help="stop after this many references (default 0: until SIGINT/SIGTERM)")
    p.add_argument("--timeout-s", type=float, default=5.0,
                   help="exit with status 2 when no reference arrives for this long "
                        "(default 5)")
    p.add_argument("--json", action="store_true",
                   help="one JSON object per reference per line")
    p.add_argument("--status", action="store_true",
                   help="also print the daemon status (JSON objects with \"type\": \"status\")")
    p.add_argument("--robot", action="store_true",
                   help="also print the robot description of topic `robot` once, when it "
                        "arrives (a JSON object with \"type\": \"robot\")")
    args = p.parse_args(argv)

    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))

    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    # The built-in defaults, never an iceoryx2.toml from the working directory (walkgen does
    # the same), with the domain and the root path set.
    cfg = iox2.config.default()
    cfg.global_cfg.prefix = iox2.FileName.new(args.domain)
    if args.ipc_root:
        root = args.ipc_root if args.ipc_root.endswith("/") else args.ipc_root + "/"
        cfg.global_cfg.root_path = iox2.Path.new(root)
    node = (iox2.NodeBuilder.new()
            .name(iox2.NodeName.new("walkgen-tracker-py"))
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .config(cfg)
            .create(iox2.ServiceType.Ipc))

    reference = Topic(node, f"{args.service_prefix}/reference", WalkingReference,
                      REFERENCE_CAPACITY)
    status = None
    if args.status:
        status = Topic(node, f"{args.service_prefix}/status", DaemonStatus, STATUS_CAPACITY)

    robot = None
    if args.robot:
        robot = Topic(node, f"{args.service_prefix}/robot", RobotDescription, ROBOT_CAPACITY)

    received = 0
    last_ref = time.monotonic()
    out = sys.stdout
    try:
        while not stop:
            try:
                reference.listener.timed_wait(iox2.Duration.from_millis(100))
            except iox2.ListenerWaitError as e:
                # SIGINT/SIGTERM interrupt the wait (InterruptSignal): end the run like our
                # handler does; anything else is a real error.
                if stop or "Interrupt" in str(e):
                    break
                raise
            # Drain even without a wake-up: the history sample of a late join, and the status
            # topic, arrive without a notification of the reference topic.
            for r in reference.drain():
                check_version("walkgen::WalkingReference", r)
                d = reference_dict(r)
                out.write((json.dumps(d) if args.json else reference_line(d)) + "\n")
                received += 1
                last_ref = time.monotonic()
                if args.count and received >= args.count:
                    out.flush()
                    return 0
            if robot is not None:
                for d in robot.drain():
                    check_version("walkgen::RobotDescription", d)
                    out.write(json.dumps(robot_dict(d)) + "\n")
                    robot = None
                    break
            if status is not None:
                for s in status.drain():
                    check_version("walkgen::DaemonStatus", s)
                    d = status_dict(s)
                    out.write((json.dumps(d) if args.json else status_line(d)) + "\n")
            out.flush()
            if time.monotonic() - last_ref > args.timeout_s:
                print(f"tracker_client.py: no reference on {args.service_prefix}/reference "
                      f"(domain {args.domain}) for {args.timeout_s} s; {received} received",
                      file=sys.stderr)
                return 2
    except VersionError as e:
        print(f"tracker_client.py: {e}", file=sys.stderr)
        return 3
    except BrokenPipeError:
        return 0
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except RuntimeError as e:
        print(f"tracker_client.py: iceoryx2: {e}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        sys.exit(0)
