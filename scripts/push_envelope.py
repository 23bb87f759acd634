#!/usr/bin/env python3
"""How hard can the robot be pushed at one instant of a scenario? For each of DIRECTIONS
directions (world frame, 0 = +x, counter-clockwise), bisects the largest CoM velocity increment
at T_S seconds that `walkgen sim` survives (no fall: `fell_at_s` null in summary.json, and no
QP failure), and says how the largest one was taken: by the ankles (every footstep within
1 cm of the push-free run) or by stepping (the largest footstep change).

    scripts/push_envelope.py [--scenario scenarios/thesis-2.3.1.toml] [--t-s 2.4]
                             [--directions 8] [--max-m-s 1.0] [--resolution-m-s 0.005]
                             [--out out/push_envelope] [--walkgen target/release/walkgen]
                             [--plant ideal|tracker] [--feedback measured|model]

The scenario's own pushes are dropped; its robot file is used. Writes OUT/envelope.csv
(`direction_deg,max_push_m_s,largest_step_change_m,fell_at_s_above`, where the last column is
when the robot fell at the smallest failing push tried) and prints the table and the command
that reproduces it. Each bisection step is one `walkgen sim` run (which also runs the four
simulations of `push_response`); the default, 73 runs on the thesis scenario, took 17 s on a
2-core machine. The bisection assumes that, in one direction, every push smaller than one
the robot survives is survived too (it does not check that).

--plant and --feedback are passed to `walkgen sim` (left out when not given, so that the
scenario decides, as `walkgen sim` does). Against the tracker plant (the summary then has a
`tracker` object) surviving also requires no `cop_violations` and no `unreachable_steps`.

Exit status: 0 on success, 1 if a run fails (the message of walkgen is printed), 2 on a usage
error.
"""

import argparse
import csv
import json
import math
import os
import re
import shlex
import subprocess
import sys
import tempfile
import tomllib


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="scenarios/thesis-2.3.1.toml")
    p.add_argument("--t-s", type=float, default=2.4, help="push time, seconds")
    p.add_argument("--directions", type=int, default=8)
    p.add_argument("--max-m-s", type=float, default=1.0, help="largest push tried, m/s")
    p.add_argument("--resolution-m-s", type=float, default=0.005)
    p.add_argument("--out", default="out/push_envelope")
    p.add_argument("--walkgen", default=os.path.join(
        os.environ.get("CARGO_TARGET_DIR", "target"), "release", "walkgen"))
    p.add_argument("--plant", choices=["ideal", "tracker"],
                   help="passed to walkgen sim (default: as walkgen sim decides)")
    p.add_argument("--feedback", choices=["measured", "model"],
                   help="passed to walkgen sim (tracker plant only)")
    return p.parse_args()


def without_pushes(text):
    """The scenario text with every [[push]] table removed (they are the last tables of a
    scenario file, or followed by another [[...]] / [...] header)."""
    out, skipping = [], False
    for line in text.splitlines():
        if re.match(r"\s*\[", line):
            skipping = re.match(r"\s*\[\[\s*push\s*\]\]\s*(#.*)?$", line) is not None
        if not skipping:
            out.append(line)
    return "\n".join(out) + "\n"


class Runner:
    def __init__(self, args, base_text, robot, workdir):
        self.args, self.base_text, self.robot, self.workdir = args, base_text, robot, workdir
        self.runs = 0

    def run(self, dvx, dvy):
        """Runs the scenario with one push; returns (summary, footsteps)."""
        self.runs += 1
        tag = f"run{self.runs}"
        scenario = os.path.join(self.workdir, f"{tag}.toml")
        out = os.path.join(self.workdir, tag)
        text = self.base_text
        if dvx or dvy:
            text += f"\n[[push]]\nt_s = {self.args.t_s}\ndvx = {dvx:.6f}\ndvy = {dvy:.6f}\n"
        with open(scenario, "w") as f:
            f.write(text)
        cmd = [self.args.walkgen, "sim", "--scenario", scenario, "--robot", self.robot,
               "--out", out]
        if self.args.plant is not None:
            cmd += ["--plant", self.args.plant]
        if self.args.feedback is not None:
            cmd += ["--feedback", self.args.feedback]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            sys.stderr.write(done.stderr)
            raise SystemExit(f"push_envelope: walkgen sim failed: {shlex.join(cmd)}")
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        with open(os.path.join(out, "footsteps.csv")) as f:
            steps = [(float(r["x"]), float(r["y"])) for r in csv.DictReader(f)]
        return summary, steps


def survives(summary):
    if summary["fell_at_s"] is not None or summary["qp_failures"] != 0:
        return False
    tracker = summary.get("tracker")
    return tracker is None or (tracker["cop_violations"] == 0
                               and tracker["unreachable_steps"] == 0)


def main():
    args = parse_args()
    if args.directions < 1 or args.max_m_s <= 0 or args.resolution_m_s <= 0:
        print("push_envelope: --directions, --max-m-s and --resolution-m-s must be positive",
              file=sys.stderr)
        return 2
    if not os.path.exists(args.walkgen):
        print(f"push_envelope: no walkgen binary at {args.walkgen} "
              "(cargo build --release first, or pass --walkgen)", file=sys.stderr)
        return 2
    with open(args.scenario, "rb") as f:
        raw = f.read()
    scenario = tomllib.loads(raw.decode())
    if not 0 <= args.t_s <= scenario["duration_s"]:
        print(f"push_envelope: --t-s {args.t_s} is outside the scenario's "
              f"[0, {scenario['duration_s']}] s", file=sys.stderr)
        return 2
    # As `walkgen sim` resolves it: as given, then beside the scenario, then one level up.
    robot = scenario.get("robot", "robots/hrp2.toml")
    if not os.path.isabs(robot) and not os.path.exists(robot):
        here = os.path.dirname(args.scenario)
        candidates = [os.path.join(here, robot), os.path.join(here, "..", robot)]
        robot = next((c for c in candidates if os.path.exists(c)), robot)
    # The robot goes on the command line: drop the scenario's own key.
    base = re.sub(r"(?m)^\s*robot\s*=.*$", "", without_pushes(raw.decode()))
    os.makedirs(args.out, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as workdir:
        runner = Runner(args, base, robot, workdir)
        summary, nominal = runner.run(0.0, 0.0)
        if not survives(summary):
            raise SystemExit("push_envelope: the scenario fails without a push")
        for k in range(args.directions):
            angle = 2 * math.pi * k / args.directions
            ux, uy = math.cos(angle), math.sin(angle)
            lo, hi = 0.0, args.max_m_s
            lo_steps, hi_fell = nominal, None
            top, top_steps = runner.run(hi * ux, hi * uy)
            if survives(top):
                lo, lo_steps = hi, top_steps
            else:
                hi_fell = top["fell_at_s"]
                while hi - lo > args.resolution_m_s:
                    mid = 0.5 * (lo + hi)
                    s, steps = runner.run(mid * ux, mid * uy)
                    if survives(s):
                        lo, lo_steps = mid, steps
                    else:
                        hi, hi_fell = mid, s["fell_at_s"]
            change = max((math.hypot(a[0] - b[0], a[1] - b[1])
                          for a, b in zip(nominal, lo_steps)), default=0.0)
            rows.append((round(math.degrees(angle)), lo, change, hi_fell))
            how = "stepping" if change > 0.01 else "ankles"
            print(f"  {math.degrees(angle):5.0f} deg: survives {lo:.3f} m/s ({how}, largest "
                  f"footstep change {change:.3f} m)", file=sys.stderr)
    path = os.path.join(args.out, "envelope.csv")
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["direction_deg", "max_push_m_s", "largest_step_change_m",
                    "fell_at_s_above"])
        for d, m, c, fell in rows:
            w.writerow([d, f"{m:.4f}", f"{c:.4f}", "" if fell is None else fell])
    print(f"push envelope of {args.scenario} at t = {args.t_s} s "
          f"(resolution {args.resolution_m_s} m/s, {runner.runs} runs)")
    print("direction  max push  taken by   largest footstep change  fell at (above)")
    for d, m, c, fell in rows:
        how = "stepping" if c > 0.01 else "ankles"
        fell_s = "-" if fell is None else f"{fell:.3f} s"
        print(f"{d:6d} deg  {m:.3f} m/s  {how:9s}  {c:.3f} m                  {fell_s}")
    print(f"wrote {path}")
    print("reproduce: " + shlex.join([sys.argv[0]] + sys.argv[1:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
