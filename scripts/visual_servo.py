#!/usr/bin/env python3
"""A visual servo driving walkgen, with and without the sway correction of the thesis (2.10).

A simulated camera rides on the robot's CoM (position from `com_state`, the robot's estimate;
yaw from the reference's trunk yaw, which the tracker realizes) and looks at a fixed target
of pose (x, y, yaw) in the world. Its visual features are the target's position in the camera
frame and its yaw relative to the camera, s = (p_x, p_y, psi); the desired features put the
target `--distance-m` straight ahead, facing it: s* = (d, 0, 0). With the camera velocity
k = (v_x, v_y, w) in the camera (trunk) frame, the features move by (2.64) s' = L k with

    L = [[-1, 0, p_y], [0, -1, -p_x], [0, 0, -1]],

and the control law (2.65) k = -lambda L^+ e, e = s - s*, has the closed form
L^-1 = -[[1, 0, p_y], [0, 1, -p_x], [0, 0, 1]]: v_x = lambda (e_x + p_y e_psi),
v_y = lambda (e_y - p_x e_psi), w = lambda e_psi. The velocity is scaled down uniformly to the
robot's command limits (topic `robot`) and sent on `cmd_vel` at `--rate-hz`.

Sway correction (2.70)-(2.71), `--sway-correction` (the default; `--no-sway-correction` is the
classical law): the daemon publishes the sway velocity of its plan (`com_sway_velocity_m_s`,
world frame: the CoM velocity minus its mean over the horizon). The client integrates its
effect on the features, I = int L b_k dt, with b_k the sway velocity in the camera frame (the
sway has no yaw, so L b_k = -b_k), and removes its mean over one sway period T (two steps):
e_bar = e - (I - E), E the mean of I over the last T. The thesis writes E as the integral of I
over the window, without the 1/T that makes it the mean. The law then serves e_bar, the error
of a virtual camera without sway, so the command does not chase the walk's oscillation.

Integral action, `--integral-gain KAPPA` (ours, not the thesis'; default 0.5 1/s, 0 for the
pure law): the law serves e_bar + KAPPA int e_bar dt. The generator has a dead zone in lateral
speed: with the thesis' instantaneous-velocity cost (2.26) and the feet at the step polygon's
smallest lateral distance, a sideways command below about 0.05 m/s moves the CoM by nothing on
average (`walkgen sim`, ideal plant: 0.03 m/s -> 0.0000, 0.06 -> 0.0068, 0.1 -> 0.019 m/s), so
the proportional law alone stops short laterally by (dead zone) / lambda, about 7 cm. The
integral grows until the command leaves the dead zone; it grows only while the command is within the
robot's limits (anti-windup by conditional integration).

Stop: once the mean of the served error over the last sway period is within `--tolerance-m`
and `--tolerance-deg` for `--hold-s` (`converged_at_s`, the time to converge), the client sends
zero commands until the daemon reports STANDING and the CoM has settled. The stop moves the
CoM over the feet, which the law does not see; if the error standing is more than twice the
tolerance, the client serves again from there (`approaches` counts them). Standing within it,
the client prints one JSON summary line (also written to `--summary FILE`) and exits 0.
`--csv FILE` writes the time series. `--self-check` checks (2.64) and (2.65) numerically for
this interaction matrix and exits (tests/processes/visual_servo.rs runs it).

    pip install iceoryx2==0.10.0
    python3 scripts/visual_servo.py --domain iox2_ --target 1.2 0.3 0.3

Exit status: 0 standing at the target, 2 no daemon or robot answering, 4 not standing at the
target within `--timeout-s`, 3 a message of an unknown version, 1 an iceoryx2 error.
"""

import argparse
import collections
import json
import math
import signal
import sys
import time

from walkgen_msgs import (
    COM_STATE_CAPACITY, COMMAND_CAPACITY, MESSAGE_VERSION, MODES, REFERENCE_CAPACITY,
    ROBOT_CAPACITY, STATUS_CAPACITY, ComState, DaemonStatus, RobotDescription, Topic,
    VelocityCommand, VersionError, WalkingReference, Writer, add_ipc_arguments, check_version,
    monotonic_ns, open_node)

STANDING = 0
# Standing, the CoM counts as settled below this speed, m/s, for this long, s.
SETTLED_M_S = 0.003
SETTLE_HOLD_S = 0.5


def features(com_xy, yaw, target):
    """The target's position in the camera frame and its yaw relative to the camera."""
    dx, dy = target[0] - com_xy[0], target[1] - com_xy[1]
    c, s = math.cos(yaw), math.sin(yaw)
    psi = math.atan2(math.sin(target[2] - yaw), math.cos(target[2] - yaw))
    return (c * dx + s * dy, -s * dx + c * dy, psi)


def control_law(p, e, gain):
    """k = -lambda L^-1 e for the interaction matrix L of the features p (module docstring)."""
    return (gain * (e[0] + p[1] * e[2]), gain * (e[1] - p[0] * e[2]), gain * e[2])


def saturate(k, robot):
    """`k` scaled down uniformly so that every component is within the robot's limits."""
    vx_max = robot.max_forward_m_s if k[0] >= 0 else robot.max_backward_m_s
    ratios = [abs(k[0]) / vx_max, abs(k[1]) / robot.max_lateral_m_s,
              abs(k[2]) / robot.max_yaw_rate_rad_s]
    scale = max(1.0, *ratios)
    return tuple(v / scale for v in k)


class SwayIntegral:
    """I = int L b_k dt over the references, and E, its mean over the last sway period."""

    def __init__(self, period_s: float):
        self.period_s = period_s
        self.value = [0.0, 0.0]
        self.window = collections.deque()
        self.window_sum = [0.0, 0.0]
        self.last_tick = None

    def add(self, r: WalkingReference, dt_s: float) -> None:
        if self.last_tick is not None and r.tick > self.last_tick:
            step_s = (r.tick - self.last_tick) * dt_s
            c, s = math.cos(r.trunk_yaw_rad), math.sin(r.trunk_yaw_rad)
            bx, by = r.com_sway_velocity_m_s
            # L b_k with b_k = R(-yaw) b: the sway moves the features against it.
            self.value[0] -= (c * bx + s * by) * step_s
            self.value[1] -= (-s * bx + c * by) * step_s
        self.last_tick = r.tick
        t = r.tick * dt_s
        self.window.append((t, tuple(self.value)))
        self.window_sum = [self.window_sum[i] + self.value[i] for i in range(2)]
        while self.window and self.window[0][0] < t - self.period_s:
            _, old = self.window.popleft()
            self.window_sum = [self.window_sum[i] - old[i] for i in range(2)]

    def oscillation(self):
        """I - E: the sway's part of the features now."""
        n = max(len(self.window), 1)
        return (self.value[0] - self.window_sum[0] / n, self.value[1] - self.window_sum[1] / n)


class Window:
    """Samples of the last `period_s` seconds."""

    def __init__(self, period_s: float):
        self.period_s = period_s
        self.samples = collections.deque()

    def add(self, t: float, value) -> None:
        self.samples.append((t, value))
        while self.samples[0][0] < t - self.period_s:
            self.samples.popleft()

    def full(self, t: float) -> bool:
        return bool(self.samples) and self.samples[0][0] <= t - 0.95 * self.period_s

    def mean(self):
        n = len(self.samples)
        return [sum(v[i] for _, v in self.samples) / n for i in range(len(self.samples[0][1]))]

    def peak_to_peak(self, i: int) -> float:
        values = [v[i] for _, v in self.samples]
        return max(values) - min(values)


def place_target(args, com_xy, yaw):
    """The target in the world frame: as given, or (--relative) moved into the frame of the
    robot's pose `com_xy`, `yaw`."""
    x, y, heading = args.target
    if not args.relative:
        return (x, y, heading)
    c, s = math.cos(yaw), math.sin(yaw)
    return (com_xy[0] + c * x - s * y, com_xy[1] + s * x + c * y, yaw + heading)


def self_check() -> int:
    """Checks, on seeded random poses, targets and velocities, that (2.64) holds for the
    interaction matrix of the module docstring (the features' finite difference over a short
    motion of the camera at velocity k is L k) and that the law's closed form is (2.65)
    (L k = -lambda e). Prints the largest errors; 0 when both are below their tolerances."""
    import random
    rng = random.Random(20261218)
    worst_rate, worst_law = 0.0, 0.0
    dt = 1e-6
    for _ in range(1000):
        com = (rng.uniform(-2, 2), rng.uniform(-2, 2))
        yaw = rng.uniform(-3, 3)
        target = (rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-3, 3))
        k = (rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 0.5))
        p = features(com, yaw, target)
        # The camera moves at k, given in its own frame, for dt.
        c, s = math.cos(yaw), math.sin(yaw)
        moved = (com[0] + (c * k[0] - s * k[1]) * dt, com[1] + (s * k[0] + c * k[1]) * dt)
        q = features(moved, yaw + k[2] * dt, target)
        rate = [(q[i] - p[i]) / dt for i in range(3)]
        lk = (-k[0] + p[1] * k[2], -k[1] - p[0] * k[2], -k[2])
        worst_rate = max(worst_rate, max(abs(rate[i] - lk[i]) for i in range(3)))
        e = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1))
        gain = rng.uniform(0.1, 2.0)
        v = control_law(p, e, gain)
        lv = (-v[0] + p[1] * v[2], -v[1] - p[0] * v[2], -v[2])
        worst_law = max(worst_law, max(abs(lv[i] + gain * e[i]) for i in range(3)))
    ok = worst_rate < 1e-4 and worst_law < 1e-12
    print(json.dumps({"type": "self_check", "ok": ok,
                      "interaction_matrix_max_error": worst_rate,
                      "law_max_error": worst_law}))
    return 0 if ok else 1


def wait_for_robot(robot_topic, args, stop):
    """The robot description, which the daemon publishes with every status (10 Hz)."""
    end = time.monotonic() + args.startup_timeout_s
    while not stop and time.monotonic() < end:
        for d in robot_topic.drain():
            check_version("walkgen::RobotDescription", d)
            return d
        time.sleep(0.02)
    return None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_ipc_arguments(p)
    p.add_argument("--target", type=float, nargs=3, default=[1.2, 0.3, 0.3],
                   metavar=("X_M", "Y_M", "YAW_RAD"),
                   help="the target's pose in the world frame, or with --relative in the "
                        "robot's frame at start (default 1.2 0.3 0.3)")
    p.add_argument("--relative", action="store_true",
                   help="--target is relative to the robot's pose when the client starts")
    p.add_argument("--distance-m", type=float, default=0.4,
                   help="where the target should end, straight ahead of the camera "
                        "(default 0.4)")
    p.add_argument("--gain", type=float, default=0.6, help="lambda of (2.65), 1/s (default 0.6)")
    p.add_argument("--integral-gain", type=float, default=0.5,
                   help="integral action on the served error, 1/s (default 0.5; 0: the pure "
                        "law (2.65))")
    p.add_argument("--sway-correction", action=argparse.BooleanOptionalAction, default=True,
                   help="serve the sway-free error of (2.71) (default on)")
    p.add_argument("--rate-hz", type=float, default=50.0,
                   help="camera and command rate (default 50)")
    p.add_argument("--tolerance-m", type=float, default=0.02,
                   help="convergence: position error, m (default 0.02)")
    p.add_argument("--tolerance-deg", type=float, default=2.0,
                   help="convergence: yaw error, degrees (default 2)")
    p.add_argument("--hold-s", type=float, default=0.5,
                   help="convergence must hold this long (default 0.5)")
    p.add_argument("--timeout-s", type=float, default=60.0,
                   help="give up (exit 4) when not standing at the target after this long "
                        "(default 60)")
    p.add_argument("--startup-timeout-s", type=float, default=5.0,
                   help="exit 2 when no daemon or robot answers within this long (default 5)")
    p.add_argument("--summary", default=None, help="also write the JSON summary here")
    p.add_argument("--csv", default=None, help="write the time series here")
    p.add_argument("--self-check", action="store_true",
                   help="check the interaction matrix and the law numerically, then exit "
                        "(0 when they hold); no daemon needed")
    args = p.parse_args(argv)
    if args.self_check:
        return self_check()
    for name in ("gain", "rate_hz", "tolerance_m", "tolerance_deg", "distance_m"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            p.error(f"--{name.replace('_', '-')} must be a positive number, got {value}")
    if not (math.isfinite(args.integral_gain) and args.integral_gain >= 0):
        p.error(f"--integral-gain must be a number >= 0, got {args.integral_gain}")
    if not all(math.isfinite(v) for v in args.target):
        p.error(f"--target must be finite, got {args.target}")

    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))

    node = open_node("walkgen-visual-servo-py", args.domain, args.ipc_root)
    prefix = args.service_prefix
    robot_topic = Topic(node, f"{prefix}/robot", RobotDescription, ROBOT_CAPACITY)
    reference = Topic(node, f"{prefix}/reference", WalkingReference, REFERENCE_CAPACITY)
    state = Topic(node, f"{prefix}/com_state", ComState, COM_STATE_CAPACITY)
    status = Topic(node, f"{prefix}/status", DaemonStatus, STATUS_CAPACITY)
    commands = Writer(node, f"{prefix}/cmd_vel", VelocityCommand, COMMAND_CAPACITY)

    robot = wait_for_robot(robot_topic, args, stop)
    if robot is None:
        print(f"visual_servo.py: no robot description on {prefix}/robot (domain "
              f"{args.domain}) within {args.startup_timeout_s} s: is the daemon running?",
              file=sys.stderr)
        return 2
    sway_period_s = 2.0 * (robot.single_support_s + robot.double_support_s)
    servo = Servo(args, robot, sway_period_s)
    seq = 0

    def send(k):
        nonlocal seq
        seq += 1
        commands.send(VelocityCommand(version=MESSAGE_VERSION, flags=0, seq=seq,
                                      stamp_ns=monotonic_ns(), vx_m_s=k[0], vy_m_s=k[1],
                                      wz_rad_s=k[2]))

    period_s = 1.0 / args.rate_hz
    start = time.monotonic()
    next_wake = start
    while not stop:
        now = time.monotonic()
        t = now - start
        for r in reference.drain():
            check_version("walkgen::WalkingReference", r)
            servo.on_reference(r)
        for s in state.drain():
            check_version("walkgen::ComState", s)
            servo.com_xy = (s.position_m[0], s.position_m[1])
            servo.com_speed_m_s = math.hypot(s.velocity_m_s[0], s.velocity_m_s[1])
        for s in status.drain():
            check_version("walkgen::DaemonStatus", s)
            servo.mode = int(s.mode)
        if servo.target is None and servo.com_xy is not None and servo.yaw is not None:
            servo.target = place_target(args, servo.com_xy, servo.yaw)
        if servo.target is None:
            if t > args.startup_timeout_s:
                print(f"visual_servo.py: no CoM state on {prefix}/com_state or no reference "
                      f"on {prefix}/reference within {args.startup_timeout_s} s",
                      file=sys.stderr)
                return 2
        else:
            send(servo.step(t))
            if servo.finished():
                break
        if t > args.timeout_s:
            print(f"visual_servo.py: not standing at the target within {args.timeout_s} s: "
                  f"{json.dumps(servo.summary())}", file=sys.stderr)
            servo.write_csv(args.csv)
            return 4
        next_wake += period_s
        time.sleep(max(0.0, next_wake - time.monotonic()))
    if stop:
        return 0
    summary = servo.summary()
    line = json.dumps(summary)
    print(line)
    if args.summary:
        with open(args.summary, "w") as f:
            f.write(line + "\n")
    servo.write_csv(args.csv)
    return 0


class Servo:
    """The camera, the control law and the measurements of one run."""

    def __init__(self, args, robot, sway_period_s):
        self.args = args
        self.robot = robot
        self.sway = SwayIntegral(sway_period_s)
        self.error_window = Window(sway_period_s)
        self.corrected_window = Window(sway_period_s)
        self.command_window = Window(sway_period_s)
        self.target = None
        self.serving = True
        self.done = False
        self.approaches = 1
        self.settled_since_s = None
        self.integral = [0.0, 0.0, 0.0]
        self.last_t = None
        self.com_xy = None
        self.com_speed_m_s = None
        self.yaw = None
        self.mode = None
        self.within_since_s = None
        self.converged_at_s = None
        self.residual = None
        self.rows = []

    def on_reference(self, r):
        self.yaw = r.trunk_yaw_rad
        self.sway.add(r, self.robot.control_period_s)

    def step(self, t):
        """The command at time `t` from the newest camera image."""
        p = features(self.com_xy, self.yaw, self.target)
        e = (p[0] - self.args.distance_m, p[1], p[2])
        b = self.sway.oscillation()
        corrected = (e[0] - b[0], e[1] - b[1], e[2])
        served = corrected if self.args.sway_correction else e
        dt = 0.0 if self.last_t is None else t - self.last_t
        self.last_t = t
        if self.serving:
            k = self.command(p, served, dt)
        else:
            k = (0.0, 0.0, 0.0)
            self.check_standing(t, e)
        self.error_window.add(t, e)
        self.corrected_window.add(t, corrected)
        self.command_window.add(t, k)
        self.rows.append((t, *e, *corrected, *k, self.mode if self.mode is not None else -1))
        if self.serving:
            self.check_convergence(t)
        return k

    def command(self, p, served, dt):
        """The law on served + KAPPA int served dt, saturated. Anti-windup by conditional
        integration: the integral only grows while the command it gives is within the
        limits."""
        kappa = self.args.integral_gain
        grown = [self.integral[i] + served[i] * dt for i in range(3)]
        k = control_law(p, [served[i] + kappa * grown[i] for i in range(3)], self.args.gain)
        limited = saturate(k, self.robot)
        if limited == k or kappa == 0.0:
            self.integral = grown
            return limited
        k = control_law(p, [served[i] + kappa * self.integral[i] for i in range(3)],
                        self.args.gain)
        return saturate(k, self.robot)

    def check_convergence(self, t):
        window = self.corrected_window if self.args.sway_correction else self.error_window
        if not window.full(t):
            return
        mean = window.mean()
        within = (math.hypot(mean[0], mean[1]) <= self.args.tolerance_m
                  and abs(mean[2]) <= math.radians(self.args.tolerance_deg))
        if not within:
            self.within_since_s = None
            return
        if self.within_since_s is None:
            self.within_since_s = t
        if t - self.within_since_s < self.args.hold_s:
            return
        self.serving = False
        self.settled_since_s = None
        if self.converged_at_s is None:
            self.converged_at_s = t
            # The residual oscillation over the last sway period while the law was serving.
            self.residual = {
                "error_peak_to_peak_m": [self.error_window.peak_to_peak(i) for i in range(2)],
                "corrected_error_peak_to_peak_m": [
                    self.corrected_window.peak_to_peak(i) for i in range(2)],
                "command_peak_to_peak_m_s": [self.command_window.peak_to_peak(i)
                                             for i in range(2)],
            }

    def check_standing(self, t, e):
        """After a convergence: once the robot stands with its CoM settled, done if the
        error is within twice the tolerance, else another approach (the stop itself moves
        the CoM over the feet, which the law no longer sees)."""
        settled = (self.mode == STANDING and self.com_speed_m_s is not None
                   and self.com_speed_m_s < SETTLED_M_S)
        if not settled:
            self.settled_since_s = None
            return
        if self.settled_since_s is None:
            self.settled_since_s = t
        if t - self.settled_since_s < SETTLE_HOLD_S:
            return
        if (math.hypot(e[0], e[1]) <= 2.0 * self.args.tolerance_m
                and abs(e[2]) <= math.radians(2.0 * self.args.tolerance_deg)):
            self.done = True
            return
        self.approaches += 1
        self.serving = True
        self.within_since_s = None
        self.integral = [0.0, 0.0, 0.0]
        self.corrected_window.samples.clear()
        self.error_window.samples.clear()

    def finished(self):
        return self.done

    def summary(self):
        final = None
        if self.target is not None and self.com_xy is not None and self.yaw is not None:
            p = features(self.com_xy, self.yaw, self.target)
            final = {"position_m": math.hypot(p[0] - self.args.distance_m, p[1]),
                     "yaw_deg": math.degrees(abs(p[2])),
                     "features": list(p)}
        return {
            "type": "visual_servo",
            "sway_correction": self.args.sway_correction,
            "gain": self.args.gain,
            "integral_gain": self.args.integral_gain,
            "target": list(self.target) if self.target is not None else None,
            "distance_m": self.args.distance_m,
            "converged_at_s": self.converged_at_s,
            "approaches": self.approaches,
            "standing_at_s": self.rows[-1][0] if self.done else None,
            "residual": self.residual,
            "final_error_standing": final,
            "mode": MODES.get(self.mode, self.mode),
        }

    def write_csv(self, path):
        if not path:
            return
        with open(path, "w") as f:
            f.write("t_s,e_x_m,e_y_m,e_yaw_rad,ebar_x_m,ebar_y_m,ebar_yaw_rad,"
                    "vx_m_s,vy_m_s,wz_rad_s,daemon_mode\n")
            for row in self.rows:
                f.write(",".join(f"{v:.6g}" if isinstance(v, float) else str(v)
                                 for v in row) + "\n")


if __name__ == "__main__":
    try:
        sys.exit(main())
    except VersionError as e:
        print(f"visual_servo.py: {e}", file=sys.stderr)
        sys.exit(3)
    except RuntimeError as e:
        print(f"visual_servo.py: iceoryx2: {e}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        sys.exit(0)
