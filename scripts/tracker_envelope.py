#!/usr/bin/env python3
"""How much CoP lag does the walk survive against the realistic tracker plant? On a scenario
(default the thesis' 2.3.1, its duration extended by --extend-s so that the daemon's ramp-down
of the command ends before the run does), for three modes of the daemon and its robot

    model feedback, stabilizer on / measured feedback, stabilizer on / measured, stabilizer off

and three configurations

    before:      no CoP lead, no velocity unfiltering (tracker_cop_lag_s = 0,
                 state_velocity_filter = 0), stabilizer placed at mc_rtc's rate
                 ([plant.stabilizer] zmp_lag_rate_s = 10)
    lead = lag:  the defaults (the daemon's lead is the plant's lag, its velocity filter is
                 undone, the stabilizer's realistic rate 20 /s)
    lead 0.05:   as lead = lag but tracker_cop_lag_s = 0.05 whatever the plant's lag

bisects the largest `[plant] cop_lag_s` in [0, --max-lag-s] (to --resolution-s) that
`walkgen sim --plant tracker` survives: `fell_at_s` null, no QP failure, and no
`cop_violations` nor `unreachable_steps` in its `tracker` summary. The bisection assumes that
every lag below a survived one is survived; to not overclaim, each cell also runs a coarse grid
0, --grid-s, ... up to the bisected maximum and lists the lags of it that failed ("holes").
Then, at the realistic lag (--lag-s, 0.05) with the defaults, per mode: steps, tracking error
RMS and max, CoP saturations and guard faults.

    scripts/tracker_envelope.py [--scenario scenarios/thesis-2.3.1.toml] [--extend-s 3]
                                [--max-lag-s 0.3] [--resolution-s 0.0025] [--grid-s 0.01]
                                [--lag-s 0.05] [--out out/tracker_envelope]
                                [--walkgen target/release/walkgen]

The scenario's robot file is used (resolved as `walkgen sim` does). Writes OUT/envelope.csv
(`mode,config,max_lag_s,holes`) and OUT/at_lag.csv, and prints both tables as Markdown and
the command that reproduces them. Runs with equal inputs are cached (one run per distinct
scenario text).

Exit status: 0 on success, 1 if a run fails (the message of walkgen is printed), 2 on a usage
error.
"""

import argparse
import csv
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
import tomllib

MODES = [  # (label, feedback, stabilizer enabled)
    ("model feedback, stabilizer on", "model", True),
    ("measured feedback, stabilizer on", "measured", True),
    ("measured feedback, stabilizer off", "measured", False),
]
CONFIGS = [  # (label, top-level keys, [plant.stabilizer] keys besides `enabled`)
    ("before this work", {"tracker_cop_lag_s": 0.0, "state_velocity_filter": 0.0},
     {"zmp_lag_rate_s": 10.0}),
    ("after, lead = lag", {}, {}),
    ("after, lead fixed 0.05", {"tracker_cop_lag_s": 0.05}, {}),
]


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="scenarios/thesis-2.3.1.toml")
    p.add_argument("--extend-s", type=float, default=3.0,
                   help="seconds added to the scenario's duration_s")
    p.add_argument("--max-lag-s", type=float, default=0.3, help="largest lag tried, s")
    p.add_argument("--resolution-s", type=float, default=0.0025)
    p.add_argument("--grid-s", type=float, default=0.01, help="step of the hole check, s")
    p.add_argument("--lag-s", type=float, default=0.05, help="lag of the second table, s")
    p.add_argument("--out", default="out/tracker_envelope")
    p.add_argument("--walkgen", default=os.path.join(
        os.environ.get("CARGO_TARGET_DIR", "target"), "release", "walkgen"))
    return p.parse_args()


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(float(v))


class Runner:
    def __init__(self, args, base_text, duration_s, robot, workdir):
        self.args, self.base_text, self.robot, self.workdir = args, base_text, robot, workdir
        self.duration_s = duration_s
        self.runs, self.cache = 0, {}

    def text(self, lag, feedback, stabilizer, top, stab_keys):
        head = f"duration_s = {toml_value(self.duration_s)}\nfeedback = {toml_value(feedback)}\n"
        head += "".join(f"{k} = {toml_value(v)}\n" for k, v in top.items())
        tail = f"\n[plant]\ncop_lag_s = {lag:.6f}\n\n[plant.stabilizer]\n"
        tail += f"enabled = {toml_value(stabilizer)}\n"
        tail += "".join(f"{k} = {toml_value(v)}\n" for k, v in stab_keys.items())
        return head + self.base_text + tail

    def run(self, lag, feedback, stabilizer, top, stab_keys):
        """Runs the scenario against the tracker plant; returns summary.json."""
        text = self.text(lag, feedback, stabilizer, top, stab_keys)
        if text in self.cache:
            return self.cache[text]
        self.runs += 1
        tag = f"run{self.runs}"
        scenario = os.path.join(self.workdir, f"{tag}.toml")
        out = os.path.join(self.workdir, tag)
        with open(scenario, "w") as f:
            f.write(text)
        cmd = [self.args.walkgen, "sim", "--scenario", scenario, "--robot", self.robot,
               "--out", out, "--plant", "tracker", "--feedback", feedback]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            sys.stderr.write(done.stderr)
            sys.stderr.write(f"scenario:\n{text}\n")
            raise SystemExit(f"tracker_envelope: walkgen sim failed: {shlex.join(cmd)}")
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        if "tracker" not in summary:
            raise SystemExit(f"tracker_envelope: no `tracker` in the summary of {shlex.join(cmd)}")
        self.cache[text] = summary
        return summary


def survives(s):
    t = s["tracker"]
    return (s["fell_at_s"] is None and s["qp_failures"] == 0 and t["cop_violations"] == 0
            and t["unreachable_steps"] == 0)


def why(s):
    t = s["tracker"]
    parts = []
    if s["fell_at_s"] is not None:
        parts.append(f"fell at {s['fell_at_s']:.2f} s ({t.get('fall_reason')})")
    if s["qp_failures"]:
        parts.append(f"{s['qp_failures']} QP failures")
    if t["cop_violations"]:
        parts.append(f"{t['cop_violations']} CoP violations")
    if t["unreachable_steps"]:
        parts.append(f"{t['unreachable_steps']} unreachable steps")
    return ", ".join(parts)


def main():
    args = parse_args()
    if (args.max_lag_s <= 0 or args.resolution_s <= 0 or args.grid_s <= 0 or args.lag_s < 0
            or args.extend_s < 0):
        print("tracker_envelope: --max-lag-s, --resolution-s, --grid-s must be positive, "
              "--lag-s and --extend-s >= 0", file=sys.stderr)
        return 2
    if not os.path.exists(args.walkgen):
        print(f"tracker_envelope: no walkgen binary at {args.walkgen} "
              "(cargo build --release first, or pass --walkgen)", file=sys.stderr)
        return 2
    with open(args.scenario, "rb") as f:
        raw = f.read().decode()
    scenario = tomllib.loads(raw)
    for key in ("feedback", "tracker_cop_lag_s", "state_velocity_filter", "plant"):
        if key in scenario:
            print(f"tracker_envelope: the scenario sets `{key}` itself", file=sys.stderr)
            return 2
    duration_s = scenario["duration_s"] + args.extend_s
    # As `walkgen sim` resolves it: as given, then beside the scenario, then one level up.
    robot = scenario.get("robot", "robots/hrp2.toml")
    if not os.path.isabs(robot) and not os.path.exists(robot):
        here = os.path.dirname(args.scenario)
        candidates = [os.path.join(here, robot), os.path.join(here, "..", robot)]
        robot = next((c for c in candidates if os.path.exists(c)), robot)
    # The robot goes on the command line and duration_s at the top: drop the scenario's own.
    base = re.sub(r"(?m)^\s*(robot|duration_s)\s*=.*$", "", raw)
    os.makedirs(args.out, exist_ok=True)
    started = time.monotonic()
    envelope, at_lag = [], []
    with tempfile.TemporaryDirectory() as workdir:
        runner = Runner(args, base, duration_s, robot, workdir)
        for mode, feedback, stab in MODES:
            for config, top, stab_keys in CONFIGS:
                run = lambda lag: runner.run(lag, feedback, stab, top, stab_keys)
                grid = [round(k * args.grid_s, 6)
                        for k in range(int(args.max_lag_s / args.grid_s + 1e-9) + 1)]
                grid_ok = {lag: survives(run(lag)) for lag in grid}
                s0 = run(0.0)
                anchor = next((lag for lag in grid if grid_ok[lag]), None)
                lowest, best, note, low_note, fail_above = None, None, "", "", None
                if anchor is not None:
                    # Largest: bisected between the anchor (survived) and the top of the range.
                    lo, hi = anchor, args.max_lag_s
                    s_hi = run(hi)
                    if survives(s_hi):
                        lo = hi
                    else:
                        while hi - lo > args.resolution_s:
                            mid = 0.5 * (lo + hi)
                            s = run(mid)
                            if survives(s):
                                lo = mid
                            else:
                                hi, s_hi = mid, s
                        note = f"at {hi:.4f} s: {why(s_hi)}"
                        fail_above = hi
                    # A grid lag between the bisected maximum and the failure above it refines it.
                    best = max([lo] + [lag for lag in grid if lo < lag < (fail_above or 0)
                                       and grid_ok[lag]])
                    # Smallest: 0 if 0 survives, else bisected between the failed grid lag
                    # below the anchor and the anchor.
                    if anchor == 0.0:
                        lowest = 0.0
                    else:
                        lo, hi = round(anchor - args.grid_s, 6), anchor
                        s_lo = run(lo)
                        while hi - lo > args.resolution_s:
                            mid = 0.5 * (lo + hi)
                            s = run(mid)
                            if survives(s):
                                hi = mid
                            else:
                                lo, s_lo = mid, s
                        lowest = hi
                        low_note = f"at {lo:.4f} s: {why(s_lo)}"
                holes = [lag for lag in grid
                         if best is not None and lowest < lag < best and not grid_ok[lag]]
                # Survived grid lags above the failure that bounds the range: not monotone.
                islands = [lag for lag in grid if grid_ok[lag] and (
                    best is None or (fail_above is not None and lag > fail_above))]
                if not survives(s0):
                    low_note = f"at 0: {why(s0)}" + (f"; {low_note}" if low_note else "")
                note = {"above": note, "below": low_note, "islands": islands}
                envelope.append((mode, config, lowest, best, holes, note))
                best_s = "none survives" if best is None else f"{lowest:.4f}-{best:.4f} s"
                print(f"  {mode} / {config}: {best_s}, holes {holes or 'none'}, islands "
                      f"{islands or 'none'} "
                      f"[{runner.runs} runs, {time.monotonic() - started:.0f} s]",
                      file=sys.stderr)
        for mode, feedback, stab in MODES:
            config, top, stab_keys = CONFIGS[1]
            s = runner.run(args.lag_s, feedback, stab, top, stab_keys)
            t = s["tracker"]
            at_lag.append((mode, s, t))
    elapsed = time.monotonic() - started
    with open(os.path.join(args.out, "envelope.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["mode", "config", "min_lag_s", "max_lag_s", "holes", "islands_above",
                    "failure_below", "failure_above"])
        for mode, config, lowest, best, holes, note in envelope:
            w.writerow([mode, config, "" if lowest is None else f"{lowest:.4f}",
                        "" if best is None else f"{best:.4f}",
                        " ".join(f"{h:.2f}" for h in holes),
                        " ".join(f"{h:.2f}" for h in note["islands"]), note["below"],
                        note["above"]])
    with open(os.path.join(args.out, "at_lag.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["mode", "steps", "fell_at_s", "tracking_rms_mm", "tracking_max_mm",
                    "cop_saturations", "guard_faults", "cop_violations", "unreachable_steps"])
        for mode, s, t in at_lag:
            w.writerow([mode, s["steps"], "" if s["fell_at_s"] is None else s["fell_at_s"],
                        f"{1000 * t['tracking_error']['rms_m']:.2f}",
                        f"{1000 * t['tracking_error']['max_m']:.2f}", t["cop_saturations"],
                        t["guard_faults"], t["cop_violations"], t["unreachable_steps"]])

    def cell(lowest, best):
        if best is None:
            return f"none (no grid lag survives)"
        top = f">= {best:.4f}" if best >= args.max_lag_s else f"{best:.4f}"
        if lowest == 0.0:
            return top
        return f"fails at 0; survives {lowest:.4f} to {top}"

    print(f"Largest `[plant] cop_lag_s` survived, s, and the smallest where lag 0 fails "
          f"(bisected in [0, {args.max_lag_s}] to "
          f"{args.resolution_s} s; {args.scenario}, duration {duration_s} s; "
          f"{runner.runs} runs, {elapsed:.0f} s)\n")
    print("| mode | " + " | ".join(c for c, _, _ in CONFIGS) + " | holes (" +
          " / ".join(c for c, _, _ in CONFIGS) + ") |")
    print("|---|" + "---|" * len(CONFIGS) + "---|")
    for mode, _, _ in MODES:
        cells = [e for e in envelope if e[0] == mode]
        holes = " / ".join(", ".join(f"{h:.2f}" for h in e[4]) or "none" for e in cells)
        print(f"| {mode} | " + " | ".join(cell(e[2], e[3]) for e in cells) + f" | {holes} |")
    print(f"\nHoles: lags of the grid 0, {args.grid_s}, ... strictly inside the survived range "
          "that failed. Failures bounding each range, and grid lags above the maximum that "
          "survive (islands):\n")
    for mode, config, lowest, best, holes, note in envelope:
        parts = []
        if note["below"]:
            parts.append(f"below: {note['below']}")
        parts.append(f"above: {note['above'] or 'none up to the top of the range'}"
                     if best is not None else "no grid lag survives")
        if note["islands"]:
            parts.append("islands: " + ", ".join(f"{h:.2f}" for h in note["islands"]))
        print(f"- {mode} / {config}: " + "; ".join(parts))
    print(f"\nAt `[plant] cop_lag_s = {args.lag_s}` with the defaults (after, lead = lag):\n")
    print("| mode | steps | fell at | tracking error RMS (mm) | tracking error max (mm) | "
          "cop_saturations | guard_faults |")
    print("|---|---|---|---|---|---|---|")
    for mode, s, t in at_lag:
        fell = "-" if s["fell_at_s"] is None else f"{s['fell_at_s']:.2f} s"
        print(f"| {mode} | {s['steps']} | {fell} | {1000 * t['tracking_error']['rms_m']:.2f} | "
              f"{1000 * t['tracking_error']['max_m']:.2f} | {t['cop_saturations']} | "
              f"{t['guard_faults']} |")
    print(f"\nwrote {os.path.join(args.out, 'envelope.csv')} and "
          f"{os.path.join(args.out, 'at_lag.csv')}")
    print("reproduce: " + shlex.join([sys.argv[0]] + sys.argv[1:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
