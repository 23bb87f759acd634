"""The walkgen wire messages and services for Python, over the official iceoryx2 bindings.

The ctypes structures mirror docs/messages.md byte for byte (the asserts at the end check
sizes and offsets; tests/physics/msg_layout.rs checks every class, field, type and offset
against the Rust messages); `open_node`, `Topic` and `Writer` open the walkgen
services with the settings of `Topic::capacity` in src/ipc/mod.rs. Used by
scripts/tracker_client.py and scripts/visual_servo.py.

    pip install iceoryx2==0.10.0
"""

import ctypes
import os
import sys
import time

try:
    import iceoryx2 as iox2
except ImportError:  # pragma: no cover - reported to the user
    sys.exit("the iceoryx2 Python bindings are missing: python3 -m pip install iceoryx2==0.10.0")


# The layout version this client understands (walkgen::msg::MESSAGE_VERSION).
MESSAGE_VERSION = 6
MAX_PLANNED_FOOTSTEPS = 8
MAX_FOOTHOLDS = 32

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
    1 << 11: "REACH_RELAXED",
}
PHASES = {0: "STANDING", 1: "STARTING", 2: "SINGLE", 3: "DOUBLE"}
FEET = {0: "BOTH", 1: "LEFT", 2: "RIGHT"}
MODES = {0: "STANDING", 1: "WALKING", 2: "STOPPING", 3: "PLAN_STALE", 4: "FAULT"}
# DaemonStatus.fault_reason values.
FAULT_REASONS = {0: "NONE", 1: "CAPTURE_POINT_UNREACHABLE", 2: "REPLANS_FAILING",
                 3: "STATE_DIVERGED", 4: "ROBOT_FALLEN"}
# DaemonStatus.command_source values.
COMMAND_SOURCES = {0: "VELOCITY", 1: "PLAN", 2: "GOAL"}
# DaemonStatus.plan_rejection values.
PLAN_REJECTIONS = {
    0: "NONE", 1: "EMPTY", 2: "TOO_MANY", 3: "NON_FINITE", 4: "WRONG_FIRST_FOOT",
    5: "NOT_ALTERNATING", 6: "CROSSING_FEET", 7: "OUTSIDE_STEP_POLYGON", 8: "FEET_ANGLE",
    9: "IN_THE_PAST", 10: "AHEAD", 11: "BAD_FOOT", 12: "BAD_FRAME", 13: "BAD_END",
    14: "HEIGHT_UNSUPPORTED", 15: "DURATION_UNSUPPORTED", 16: "GOAL_UNREACHABLE", 17: "STALE",
    18: "OUT_OF_SEQUENCE", 19: "VERSION", 20: "BAD_FLAGS", 21: "STOP_IN_FORCE", 22: "SUPERSEDED",
    23: "UNWALKABLE", 24: "CONTROLLER_UNSUPPORTED",
}
# VelocityCommand.flags bits.
COMMAND_RESET_FAULT = 1 << 0
COMMAND_OVERRIDE_PLAN = 1 << 1
# FootstepPlan.frame / GoalPose.frame and FootstepPlan.end values.
PLAN_FRAME_WORLD = 0
PLAN_FRAME_SUPPORT = 1
PLAN_END_STOP = 0
PLAN_END_CONTINUE = 1
RT_STEPS = ("SCHED_FIFO", "mlockall", "CPU affinity", "timer slack")
RT_CODES = {0: "skipped", 1: "applied", 2: "refused", 3: "?"}

# Topic capacities of the walkgen services (Topic::capacity in src/ipc/mod.rs): the same
# settings as the Rust side, so whichever process creates a service the others can open it.
REFERENCE_CAPACITY = dict(history=1, buffer=4, publishers=2, subscribers=8)
STATUS_CAPACITY = dict(history=1, buffer=4, publishers=2, subscribers=8)
ROBOT_CAPACITY = dict(history=1, buffer=4, publishers=2, subscribers=8)
COMMAND_CAPACITY = dict(history=1, buffer=16, publishers=4, subscribers=4)
COM_STATE_CAPACITY = dict(history=1, buffer=4, publishers=2, subscribers=4)
PUSH_CAPACITY = dict(history=0, buffer=16, publishers=4, subscribers=4)
PLAN_CAPACITY = dict(history=1, buffer=8, publishers=4, subscribers=4)
GOAL_CAPACITY = dict(history=1, buffer=8, publishers=4, subscribers=4)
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
        ("com_mean_velocity_m_s", ctypes.c_double * 2),
        ("com_sway_velocity_m_s", ctypes.c_double * 2),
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
        ("plans_accepted", ctypes.c_uint64),
        ("plans_rejected", ctypes.c_uint64),
        ("goals_accepted", ctypes.c_uint64),
        ("goals_rejected", ctypes.c_uint64),
        ("plan_rejection", ctypes.c_uint32),
        ("plan_rejection_index", ctypes.c_uint32),
        ("command_source", ctypes.c_uint32),
        ("record_dropped", ctypes.c_uint32),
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




class VelocityCommand(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("vx_m_s", ctypes.c_double),
        ("vy_m_s", ctypes.c_double),
        ("wz_rad_s", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "walkgen::VelocityCommand"


class Push(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("delta_velocity_m_s", ctypes.c_double * 2),
    ]

    @staticmethod
    def type_name() -> str:
        return "walkgen::Push"


class ComState(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("position_m", ctypes.c_double * 3),
        ("velocity_m_s", ctypes.c_double * 3),
        ("acceleration_m_s2", ctypes.c_double * 3),
    ]

    @staticmethod
    def type_name() -> str:
        return "walkgen::ComState"


class Foothold(ctypes.Structure):
    _fields_ = [
        ("position_m", ctypes.c_double * 3),
        ("yaw_rad", ctypes.c_double),
        ("step_duration_s", ctypes.c_double),
        ("foot", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "walkgen::Foothold"


class FootstepPlan(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("frame", ctypes.c_uint32),
        ("end", ctypes.c_uint32),
        ("first_step", ctypes.c_uint64),
        ("count", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("footholds", Foothold * MAX_FOOTHOLDS),
    ]

    @staticmethod
    def type_name() -> str:
        return "walkgen::FootstepPlan"


class GoalPose(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("frame", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("position_m", ctypes.c_double * 2),
        ("yaw_rad", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "walkgen::GoalPose"


# The sizes and offsets of docs/messages.md (checked there against the Rust structs).
assert ctypes.sizeof(FootReference) == 64 and ctypes.alignment(FootReference) == 8
assert ctypes.sizeof(PlannedFootstep) == 40 and ctypes.alignment(PlannedFootstep) == 8
assert ctypes.sizeof(WalkingReference) == 656 and ctypes.alignment(WalkingReference) == 8
assert WalkingReference.left_foot.offset == 160 and WalkingReference.phase.offset == 288
assert WalkingReference.footsteps.offset == 304
assert WalkingReference.com_sway_velocity_m_s.offset == 640
assert ctypes.sizeof(WindowStats) == 24
assert ctypes.sizeof(DaemonStatus) == 320 and ctypes.alignment(DaemonStatus) == 8
assert DaemonStatus.plans_accepted.offset == 272 and DaemonStatus.command_source.offset == 312
assert ctypes.sizeof(Foothold) == 48 and ctypes.sizeof(FootstepPlan) == 1584
assert FootstepPlan.footholds.offset == 48 and ctypes.sizeof(GoalPose) == 56
assert DaemonStatus.guard_faults.offset == 248
assert DaemonStatus.rt_setup.offset == 208 and DaemonStatus.command.offset == 224
assert ctypes.sizeof(RobotDescription) == 176 and ctypes.alignment(RobotDescription) == 8
assert RobotDescription.sole_center_m.offset == 88
assert ctypes.sizeof(VelocityCommand) == 48 and ctypes.sizeof(ComState) == 96
assert ctypes.sizeof(Push) == 40


class VersionError(Exception):
    pass


def check_version(kind: str, msg) -> None:
    if msg.version != MESSAGE_VERSION:
        raise VersionError(
            f"refusing a {kind} with version {msg.version} (seq {msg.seq}): this client "
            f"knows message version {MESSAGE_VERSION} only; update scripts/walkgen_msgs.py "
            f"to the walkgen that publishes it")




def default_root_path() -> str:
    """walkgen's default iceoryx2 root path (src/ipc/root.rs): $RUNTIME_DIRECTORY/iceoryx2
    (systemd's RuntimeDirectory=), else $XDG_RUNTIME_DIR/walkgen, else /tmp/walkgen-UID."""
    runtime = os.environ.get("RUNTIME_DIRECTORY", "").split(":")[0]
    if runtime.startswith("/") and len(runtime) > 1:
        return os.path.join(runtime, "iceoryx2")
    xdg = os.environ.get("XDG_RUNTIME_DIR", "")
    if xdg.startswith("/") and len(xdg) > 1:
        return os.path.join(xdg, "walkgen")
    return f"/tmp/walkgen-{os.geteuid()}"


def open_node(name: str, domain: str, ipc_root=None):
    """An iceoryx2 node on `domain` (and `ipc_root`, the root path; walkgen's default
    without it), with the built-in defaults, never an iceoryx2.toml from the working
    directory (walkgen does the same)."""
    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    cfg = iox2.config.default()
    cfg.global_cfg.prefix = iox2.FileName.new(domain)
    ipc_root = ipc_root or default_root_path()
    # Created 0700 when missing, as walkgen does (src/ipc/root.rs checks it).
    os.makedirs(ipc_root, mode=0o700, exist_ok=True)
    root = ipc_root if ipc_root.endswith("/") else ipc_root + "/"
    cfg.global_cfg.root_path = iox2.Path.new(root)
    return (iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(name))
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .config(cfg)
            .create(iox2.ServiceType.Ipc))


def add_ipc_arguments(parser) -> None:
    """`--domain`, `--ipc-root` and `--service-prefix`, as `walkgen` takes them."""
    parser.add_argument("--domain", default="iox2_",
                        help="iceoryx2 domain (global prefix), as `ipc.domain` / "
                             "`walkgen --domain` (default iox2_)")
    parser.add_argument("--ipc-root", default=None,
                        help="iceoryx2 root path, as `ipc.root_path` / `walkgen --ipc-root` "
                             "(default: walkgen's, $RUNTIME_DIRECTORY/iceoryx2, "
                             "$XDG_RUNTIME_DIR/walkgen or /tmp/walkgen-UID)")
    parser.add_argument("--service-prefix", default="walkgen",
                        help="first part of the service names (default walkgen)")


def monotonic_ns() -> int:
    """CLOCK_MONOTONIC in ns, the clock of every `stamp_ns`."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)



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


def open_services(node, name: str, payload, cap: dict):
    """The publish-subscribe service `name` with the walkgen settings `cap`, and the event
    service of the same name."""
    service_name = iox2.ServiceName.new(name)
    service = retry(name, lambda: (
        node.service_builder(service_name)
        .publish_subscribe(payload)
        .history_size(cap["history"])
        .subscriber_max_buffer_size(cap["buffer"])
        .max_publishers(cap["publishers"])
        .max_subscribers(cap["subscribers"])
        .max_nodes(MAX_NODES)
        .enable_safe_overflow(True)
        .open_or_create()))
    event = retry(f"{name} (event)", lambda: (
        node.service_builder(service_name).event().max_nodes(MAX_NODES).open_or_create()))
    return service, event


class Topic:
    """A subscriber and a listener on one walkgen topic."""

    def __init__(self, node, name: str, payload, cap: dict):
        self.service, self.event = open_services(node, name, payload, cap)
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


class Writer:
    """A publisher and a notifier on one walkgen topic: `send` publishes a copy of a payload
    and wakes the topic's listeners."""

    def __init__(self, node, name: str, payload, cap: dict):
        self.service, self.event = open_services(node, name, payload, cap)
        self.publisher = retry(f"{name} publisher",
                               lambda: self.service.publisher_builder().create())
        self.notifier = retry(f"{name} notifier",
                              lambda: self.event.notifier_builder().create())

    def send(self, value) -> None:
        self.publisher.send_copy(value)
        self.notifier.notify()
