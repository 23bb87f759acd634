#!/usr/bin/env python3
"""A whole-body-tracker-side subscriber of walkgen, over the official iceoryx2 Python bindings.

Subscribes to `<service-prefix>/reference` (a `walkgen::WalkingReference` every 5 ms tick) and
prints each reference, as one JSON object per line (`--json`) or as a human-readable line.
It sleeps on the topic's event service (the daemon notifies after each sample) and drains the
subscriber when woken. With `--status` it also prints the daemon's `walkgen::DaemonStatus`,
with `--robot` the `walkgen::RobotDescription` of topic `robot` once.

The message contract (fields, offsets, units, service settings) is docs/messages.md; the
ctypes structures of scripts/walkgen_msgs.py mirror it byte for byte.

    pip install iceoryx2==0.10.0
    python3 scripts/tracker_client.py --domain iox2_ --count 10 --json

Exit status: 0 after --count references (or on SIGINT/SIGTERM), 2 when no reference arrived
for --timeout-s, 3 when a message with an unknown version arrived, 1 on an iceoryx2 error.
"""

import argparse
import json
import signal
import sys
import time

from walkgen_msgs import (
    COMMAND_SOURCES, FAULT_REASONS, FEET, MODES, PHASES, PLAN_REJECTIONS, REFERENCE_CAPACITY,
    REFERENCE_FLAGS, ROBOT_CAPACITY, RT_CODES, RT_STEPS, STATUS_CAPACITY, DaemonStatus,
    RobotDescription, Topic, VersionError, WalkingReference, add_ipc_arguments, check_version,
    iox2, open_node)


def robot_dict(d: RobotDescription) -> dict:
    out = {"type": "robot"}
    for name, _ in RobotDescription._fields_:
        value = getattr(d, name)
        out[name] = list(value) if name == "sole_center_m" else value
    return out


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
        "com_mean_velocity_m_s": list(r.com_mean_velocity_m_s),
        "com_sway_velocity_m_s": list(r.com_sway_velocity_m_s),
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
        "plans_accepted": int(s.plans_accepted),
        "plans_rejected": int(s.plans_rejected),
        "goals_accepted": int(s.goals_accepted),
        "goals_rejected": int(s.goals_rejected),
        "plan_rejection": int(s.plan_rejection),
        "plan_rejection_name": PLAN_REJECTIONS.get(s.plan_rejection, str(s.plan_rejection)),
        "plan_rejection_index": int(s.plan_rejection_index),
        "command_source": int(s.command_source),
        "command_source_name": COMMAND_SOURCES.get(s.command_source, str(s.command_source)),
    }


def status_line(d: dict) -> str:
    rt = ", ".join(f"{k} {v}" for k, v in d["rt_setup_steps"].items())
    return (f"status seq {d['seq']} {d['mode_name']} ticks {d['ticks']} overruns "
            f"{d['overruns']} qp_failures {d['qp_failures']} solve p99 "
            f"{d['solve_time']['p99_us']:.0f} us tick p99 {d['tick_time']['p99_us']:.0f} us "
            f"lateness p99 {d['tick_lateness']['p99_us']:.0f} us  rt: {rt}  "
            f"last_error {d['last_error']} fault_reason {d['fault_reason_name']}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_ipc_arguments(p)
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

    node = open_node("walkgen-tracker-py", args.domain, args.ipc_root)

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
