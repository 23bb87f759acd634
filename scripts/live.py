#!/usr/bin/env python3
"""Live runs of the whole walkgen system on this machine (stdlib only, Python >= 3.11).

    scripts/live.py soak  [SECONDS] [--seed N] [--strict]   random commands and pushes, RSS
    scripts/live.py bench [SECONDS] [--no-cyclictest]       tick lateness next to cyclictest
    scripts/live.py cyclictest [SECONDS] [--prio P] [-- CYCLICTEST ARGS]   the machine alone

`soak` and `bench` run `walkgen demo` (daemon, fake robot and scripted teleop on an iceoryx2
domain of their own, stopped in order and cleaned up by the demo) on a scenario they write,
find the demo's children in /proc and sample them every second, then read the demo's reports
and print a table, the same figures as JSON in --out, and the command that reproduces the run.
Common options: --walkgen BIN (default: `cargo build --release`, then
$CARGO_TARGET_DIR/release/walkgen), --no-build, --config FILE, --out DIR.

Prints numbers, gates nothing: the exit status is 1 only when a process fails (the demo, a
report missing, cyclictest), 2 on a usage error, 130 when interrupted; `soak --strict` also
exits 1 on a fall or on RSS growth. docs/live-runs.md explains the options and the outputs.
"""

import argparse
import json
import math
import os
import platform
import random
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CALLER_CWD = Path.cwd()
PERIOD_US = 5000          # the daemon's period, and cyclictest's -i
HIST_US = 20000           # cyclictest's histogram (1 µs bins); beyond it, overflows
START_TIMEOUT_S = 20      # for the daemon and the fake robot to appear under the demo
OVERTIME_S = 120          # how long the demo may run past the scenario before it is stopped
WARMUP_S = 5.0            # soak: RSS reference sample after this, s from the demo's start
# bench: the daemon report's `tick_stages_us` keys, in tick order, with their row names.
STAGES = [("commands", "stage: read the commands"), ("states", "stage: read the states"),
          ("plans", "stage: read the footstep plans"), ("goals", "stage: read the goals"),
          ("core", "stage: core tick (replan, QP, interp)"),
          ("reference", "stage: publish the reference"), ("notify", "stage: notify its listeners"),
          ("after_publish", "stage: after the publish (record, stats)"),
          ("status", "stage: status + robot (ticks with one)")]
SNAPSHOT_AFTER_S = 1.0    # bench: scheduling/VmLck/RSS snapshot this long into the walk
DEMO_FILES = ("scenario.toml demo.log daemon.log fake-robot.log teleop.log summary.json "
              "daemon-report.json fake-robot-report.json trajectory.csv footsteps.csv "
              "top_view.svg top_view.png speed.svg speed.png cop.svg cop.png samples.csv "
              "soak.json result.json cyclictest.out cyclictest.log").split()


class Failure(Exception):
    """A process failed: exit status 1."""


class Interrupted(Exception):
    """SIGINT / SIGTERM / SIGHUP: exit status 130."""


def log(msg):
    print(f"live: {msg}", file=sys.stderr, flush=True)


def tail_log(path, lines=25):
    try:
        text = Path(path).read_text(errors="replace").splitlines()[-lines:]
    except OSError:
        return
    print(f"----- last lines of {path} -----", *text, "-----", sep="\n", file=sys.stderr)


# --- percentiles: one definition, the nearest rank of src/rt/stats.rs -------------------------

def nearest_rank(n, percent):
    """1-based rank of the percent-th percentile of n >= 1 samples: ceil(percent * n / 100)."""
    return min(max(-(-percent * n // 100), 1), n)


def percentile(counts, percent, overflows=0, overflow_value=None):
    """Nearest-rank percentile of samples given as {value: count}; `overflows` more samples lie
    above every value and read as `overflow_value` (cyclictest's exact max)."""
    rank = nearest_rank(sum(counts.values()) + overflows, percent)
    seen = 0
    for value in sorted(counts):
        seen += counts[value]
        if seen >= rank:
            return value
    return overflow_value


# --- processes, from /proc ------------------------------------------------------------------

POLICY = {0: ("SCHED_OTHER", "TS"), 1: ("SCHED_FIFO", "FF"), 2: ("SCHED_RR", "RR"),
          3: ("SCHED_BATCH", "B"), 5: ("SCHED_IDLE", "IDL"), 6: ("SCHED_DEADLINE", "DLN")}


def argv_of(pid):
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[:-1]
    except OSError:
        return []


def subcommand_of(pid):
    """argv[1] of a process (the walkgen subcommand), None if it is gone."""
    argv = argv_of(pid)
    return argv[1].decode(errors="replace") if len(argv) > 1 else None


def children_of(ppid):
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == ppid:
                pids.append(int(entry))
    return pids


def status_kb(pid, key):
    """A `kB` field of /proc/PID/status (VmRSS, VmLck), None if the process is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1])
    except (OSError, ValueError):
        pass
    return None


def policy_of(pid):
    """(policy name, ps cls, rtprio) of a process or thread, None if it is gone."""
    try:
        name, cls = POLICY.get(os.sched_getscheduler(pid), ("?", "?"))
        return name, cls, os.sched_getparam(pid).sched_priority
    except OSError:
        return None


def threads_of(pid):
    """`tid cls rtprio comm` of each thread, as `ps -L -o tid,cls,rtprio,comm` prints them."""
    rows = []
    try:
        tids = sorted(int(t) for t in os.listdir(f"/proc/{pid}/task"))
    except OSError:
        return rows
    for tid in tids:
        p = policy_of(tid)
        try:
            comm = Path(f"/proc/{pid}/task/{tid}/comm").read_text().strip()
        except OSError:
            continue
        if p:
            rows.append(f"{tid} {p[1]} {p[2] if p[1] in ('FF', 'RR') else '-'} {comm}")
    return rows


def loadavg():
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def machine(load_start, load_end):
    model = platform.processor() or "unknown"
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            model = line.split(":", 1)[1].strip()
            break
    return {"nproc": os.cpu_count(), "model": model, "kernel": platform.release(),
            "kernel_version": platform.version(), "loadavg_start": load_start,
            "loadavg_end": load_end}


def terminate(proc, timeout_s):
    """SIGTERM, then SIGKILL after timeout_s; returns the exit status."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            log(f"pid {proc.pid} did not exit within {timeout_s} s of SIGTERM; killing it")
            proc.kill()
    return proc.wait()


# --- `walkgen demo` under watch ------------------------------------------------------------

class Demo:
    """`walkgen demo` in a session of its own (a Ctrl-C reaches only this script, which then
    sends the demo exactly one SIGTERM: a second signal would make it exit at once without
    stopping its children), with its children found in /proc."""

    def __init__(self, walkgen, config, scenario, out):
        self.cmd = [str(walkgen), "demo", "--config", str(config), "--scenario", str(scenario),
                    "--out", str(out)]
        self.out = Path(out)
        self.proc = None
        self.pids = {}            # daemon, fake-robot, teleop
        self.argv = {}            # their command lines
        self.teleop_ran = [None, None]   # s from the start
        self.t0 = None

    def t(self):
        return time.monotonic() - self.t0

    def start(self):
        log("running " + shlex.join(self.cmd))
        with open(self.out / "demo.log", "w") as f:
            self.t0 = time.monotonic()
            self.proc = subprocess.Popen(self.cmd, stdin=subprocess.DEVNULL, stdout=f,
                                         stderr=subprocess.STDOUT, start_new_session=True,
                                         env={**os.environ, "NO_COLOR": "1"})

    def poll(self):
        """Looks for new children and the teleop's end; the demo's exit status or None."""
        rc = self.proc.poll()
        if rc is None and len(self.pids) < 3:
            for pid in children_of(self.proc.pid):
                sub = subcommand_of(pid)
                if sub in ("daemon", "fake-robot", "teleop") and sub not in self.pids:
                    self.pids[sub] = pid
                    self.argv[sub] = shlex.join(a.decode(errors="replace") for a in argv_of(pid))
                    if sub == "teleop":
                        self.teleop_ran[0] = round(self.t(), 1)
        if ("teleop" in self.pids and self.teleop_ran[1] is None
                and subcommand_of(self.pids["teleop"]) != "teleop"):
            self.teleop_ran[1] = round(self.t(), 1)
        return rc

    def tail_logs(self):
        for name in ("demo", "daemon", "fake-robot", "teleop"):
            tail_log(self.out / f"{name}.log")

    def failed(self, why):
        self.tail_logs()
        return Failure(why)

    def wait_started(self):
        while "daemon" not in self.pids or "fake-robot" not in self.pids:
            rc = self.poll()
            if rc is not None:
                raise self.failed(f"the demo exited at start with status {rc}")
            if self.t() > START_TIMEOUT_S:
                raise self.failed(f"no daemon and fake robot under the demo (pid "
                                  f"{self.proc.pid}) within {START_TIMEOUT_S} s")
            time.sleep(0.1)
        log(f"demo pid {self.proc.pid}, daemon pid {self.pids['daemon']}, fake robot pid "
            f"{self.pids['fake-robot']}")

    def watch(self, limit_s, on_poll, on_sample):
        """Until the demo exits: on_poll() every 0.1 s, on_sample(t) at t0 + n s (no drift);
        returns the demo's exit status."""
        n = math.ceil(self.t())
        while (rc := self.poll()) is None:
            on_poll()
            if time.monotonic() >= self.t0 + n:
                on_sample(round(self.t(), 1))
                n = max(n + 1, math.ceil(self.t()))
            if self.t() > limit_s:
                raise self.failed(f"the demo still runs {limit_s:.0f} s after its start; "
                                  "stopping it")
            time.sleep(max(0.01, min(0.1, self.t0 + n - time.monotonic())))
        return rc

    def stop(self):
        """Stops the demo if it still runs, then any child it left, and its shared memory."""
        if self.proc is None:
            return
        if self.proc.poll() is None:
            terminate(self.proc, 20)
        for sub in ("teleop", "daemon", "fake-robot"):
            pid = self.pids.get(sub)
            if pid is None or subcommand_of(pid) != sub:
                continue
            log(f"walkgen {sub} (pid {pid}) outlived the demo; stopping it")
            os.kill(pid, signal.SIGTERM)
            for _ in range(100):
                if subcommand_of(pid) != sub:
                    break
                time.sleep(0.1)
            else:
                os.kill(pid, signal.SIGKILL)
        # Only left behind if the demo was killed; removing them is harmless otherwise.
        prefix = f"walkgen_demo_{self.proc.pid}_"
        for f in Path("/dev/shm").glob(prefix + "*"):
            f.unlink(missing_ok=True)
        shutil.rmtree(Path(os.environ.get("TMPDIR", "/tmp")) / f"{prefix}root",
                      ignore_errors=True)


def sample(demo):
    """One row of samples.csv."""
    d, r = demo.pids.get("daemon"), demo.pids.get("fake-robot")
    p = policy_of(d) if d else None
    return {"daemon_rss_kb": d and status_kb(d, "VmRSS"),
            "daemon_vmlck_kb": d and status_kb(d, "VmLck"),
            "daemon_policy": p[1] if p else None,
            "fake_robot_rss_kb": r and status_kb(r, "VmRSS")}


def write_samples(out, samples):
    keys = ["t_s", "daemon_rss_kb", "daemon_vmlck_kb", "daemon_policy", "fake_robot_rss_kb"]
    with open(out / "samples.csv", "w") as f:
        f.write(",".join(keys) + "\n")
        for s in samples:
            f.write(",".join("" if s[k] is None else str(s[k]) for k in keys) + "\n")


# --- cyclictest -----------------------------------------------------------------------------

def find_cyclictest():
    """cyclictest's path (installing rt-tests when root with apt-get), or None."""
    if not shutil.which("cyclictest") and os.geteuid() == 0 and shutil.which("apt-get"):
        log("cyclictest not found; installing the Debian package rt-tests")
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
        if subprocess.run(["apt-get", "install", "-y", "-qq", "rt-tests"], **quiet).returncode:
            subprocess.run(["apt-get", "update", "-qq"], **quiet)
            subprocess.run(["apt-get", "install", "-y", "-qq", "rt-tests"], **quiet)
    return shutil.which("cyclictest")


def cyclictest_cmd(seconds, prio, extra=()):
    cmd = ["cyclictest", "-m", "-i", str(PERIOD_US), "-l", str(seconds * 1_000_000 // PERIOD_US),
           "-q", "-h", str(HIST_US)]
    return cmd + (["-p", str(prio)] if prio else []) + list(extra)


def cyclictest_summary(path):
    """samples, overflows, min/avg/p50/p99/max µs and late wakes from cyclictest's histogram;
    overflows count as beyond every bin (and as late), their percentile is the exact max."""
    counts, head, overflows = {}, {}, 0
    for line in Path(path).read_text().splitlines():
        if m := re.match(r"# (Min|Avg|Max) Latencies:\s+(\d+)", line):
            head[m.group(1).lower()] = float(m.group(2))
        elif m := re.match(r"# Histogram Overflows:\s+(\d+)", line):
            overflows = int(m.group(1))
        elif m := re.match(r"(\d+)\s+(\d+)\s*$", line):
            counts[int(m.group(1))] = counts.get(int(m.group(1)), 0) + int(m.group(2))
    total = sum(counts.values()) + overflows
    if total == 0:
        return None
    late = {ms: sum(c for us, c in counts.items() if us >= ms * 1000) + overflows for ms in (1, 5)}
    top = head.get("max", float(HIST_US))
    return {"samples": total, "overflows": overflows, "min": head.get("min", 0.0),
            "avg": head.get("avg", 0.0),
            "p50": float(percentile(counts, 50, overflows, top)),
            "p99": float(percentile(counts, 99, overflows, top)),
            "max": head.get("max", 0.0), "late_ge_1ms": late[1], "late_ge_5ms": late[5]}


# --- scenarios ------------------------------------------------------------------------------

def soak_scenario(seed, duration, path, reproduce):
    """A random scenario: after ~1 s of rest, a new command every 2-6 s (sometimes a stop), a
    zero command >= 4 s before the end, a push of <= 0.05 m/s every 8-15 s, never within 1 s of
    a command change. A seed gives the scenario it gave the shell soak script this replaces."""
    rng = random.Random(seed)
    stop_before_end_s, push_clear_s = 4.0, 1.0
    commands = [(0.0, 0.0, 0.0, 0.0)]
    t = round(rng.uniform(0.8, 1.2), 2)
    stop_t = duration - stop_before_end_s
    previous_zero = True
    while True:
        if not previous_zero and rng.random() < 0.2:
            vx = vy = wz = 0.0
        else:
            vx = round(rng.uniform(-0.1, 0.3), 3) if rng.random() < 0.8 else 0.0
            vy = round(rng.uniform(-0.1, 0.1), 3) if rng.random() < 0.6 else 0.0
            wz = round(rng.uniform(-0.3, 0.3), 3) if rng.random() < 0.6 else 0.0
            if vx == vy == wz == 0.0:
                vx = round(rng.uniform(0.05, 0.3), 3)
        commands.append((t, vx, vy, wz))
        previous_zero = vx == vy == wz == 0.0
        nxt = round(t + rng.uniform(2.0, 6.0), 2)
        if nxt > stop_t - 2.0:  # no room for another command of 2 s before the final stop
            commands.append((round(min(nxt, stop_t), 2), 0.0, 0.0, 0.0))
            break
        t = nxt
    changes = [c[0] for c in commands[1:]]
    pushes = []
    t = rng.uniform(8.0, 15.0)
    while t <= duration - 2.0:
        moved = True
        while moved:  # move the push past any command change closer than push_clear_s
            moved = False
            for c in changes:
                if abs(t - c) < push_clear_s:
                    t = c + push_clear_s + rng.uniform(0.05, 0.5)
                    moved = True
        if t > duration - 2.0:
            break
        magnitude, angle = rng.uniform(0.02, 0.0495), rng.uniform(0.0, 2.0 * math.pi)
        pushes.append((round(t, 2), round(magnitude * math.cos(angle), 4),
                       round(magnitude * math.sin(angle), 4)))
        t += rng.uniform(8.0, 15.0)
    for t, _, _ in pushes:  # the rounding must not bring a push closer than allowed
        assert all(abs(t - c) >= push_clear_s - 1e-9 for c in changes), (t, changes)
    with open(path, "w") as f:
        f.write(f"# Random soak scenario, seed {seed}: {reproduce}\nduration_s = {duration:.1f}\n")
        for t, vx, vy, wz in commands:
            f.write(f"\n[[command]]\nt_s = {t:.2f}\nvx = {vx}\nvy = {vy}\nwz = {wz}\n")
        for t, dvx, dvy in pushes:
            f.write(f"\n[[push]]\nt_s = {t:.2f}\ndvx = {dvx}\ndvy = {dvy}\n")
    stops = sum(1 for c in commands[1:] if c[1:] == (0.0, 0.0, 0.0))
    log(f"scenario {path}: {duration:.0f} s, {len(commands) - 1} command changes ({stops} of "
        f"them stops), {len(pushes)} pushes, final stop at {commands[-1][0]:.2f} s")


def bench_scenario(duration, path, reproduce):
    """0.2 m/s forward from the teleop's start for `duration` s (then teleop sends zero)."""
    Path(path).write_text(f"# Live bench scenario: {reproduce}\nduration_s = {duration:.1f}\n\n"
                          "[[command]]\nt_s = 0.0\nvx = 0.2\nvy = 0.0\nwz = 0.0\n")


# --- formatting -----------------------------------------------------------------------------

def fmt(v):
    """One decimal below 100, none above (the soak table)."""
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.0f}" if abs(v) >= 100 else f"{v:.1f}"
    return str(v)


def f1(v):
    return "-" if v is None else (f"{v:.1f}" if isinstance(v, float) else str(v))


def write_json(path, data):
    with open(path, "w") as f:
        json.dump(data, f, indent=2)
        f.write("\n")


def load_json(path):
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        log(f"no usable {path}: {e}")
        return None


def shown(path):
    """A path as the commands print it: relative to the repository when inside it."""
    path = Path(path)
    try:
        return str(path.relative_to(REPO))
    except ValueError:
        return str(path)


def reproduce_cmd(args, positional, defaults):
    parts = ["scripts/live.py", args.command, *positional]
    if args.command != "cyclictest":  # the options that run walkgen
        if args.walkgen:
            parts += ["--walkgen", shown(args.walkgen)]
        elif args.no_build:
            parts.append("--no-build")
        if shown(args.config) != "config/walkgen.toml":
            parts += ["--config", shown(args.config)]
    if shown(args.out) != defaults["out"]:
        parts += ["--out", shown(args.out)]
    return shlex.join(parts + defaults.get("extra", []))


def walkgen_binary(args):
    if args.walkgen:
        return args.walkgen
    target = Path(os.environ.get("CARGO_TARGET_DIR") or REPO / "target")
    binary = target / "release" / "walkgen"
    if not args.no_build:
        log(f"CARGO_TARGET_DIR={target} cargo build --release (a no-op when up to date)")
        if subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=REPO).returncode:
            raise Failure("cargo build --release failed")
    if not binary.is_file():
        raise Failure(f"{binary} not found (build it, or pass --walkgen)")
    return binary


def prepare_out(out):
    out.mkdir(parents=True, exist_ok=True)
    for name in DEMO_FILES:  # only the files of an earlier run of this script or the demo
        (out / name).unlink(missing_ok=True)


# --- soak -----------------------------------------------------------------------------------

def rss_figures(samples, key, t_end):
    """RSS after the warm-up and at the end of the scenario, its trend, and whether it grew
    (by more than max(1 MiB, 2 %))."""
    s = [(x["t_s"], x[key]) for x in samples if x[key] is not None]
    after = [(t, v) for t, v in s if t >= WARMUP_S]
    during = [(t, v) for t, v in after if t <= t_end]
    if not after:
        return None
    (start_t, start), (end_t, end) = after[0], (during or after)[-1]
    pts, slope = during or after, None
    if len(pts) >= 10 and pts[-1][0] > pts[0][0]:
        mt, mv = sum(t for t, _ in pts) / len(pts), sum(v for _, v in pts) / len(pts)
        slope = (sum((t - mt) * (v - mv) for t, v in pts)
                 / sum((t - mt) ** 2 for t, _ in pts) * 60.0)
    tolerance = max(1024, 0.02 * start)
    return {"start_kb": start, "start_t_s": start_t, "end_kb": end, "end_t_s": end_t,
            "diff_kb": end - start, "min_kb": min(v for _, v in s),
            "max_kb": max(v for _, v in s),
            "trend_kb_per_min": None if slope is None else round(slope, 2),
            "tolerance_kb": round(tolerance), "grew": end - start > tolerance}


def soak(args, walkgen):
    out, seconds = args.out, args.seconds
    seed = args.seed if args.seed is not None else int(time.time())
    reproduce = reproduce_cmd(args, [str(seconds)], {"out": "out/soak",
                                                     "extra": ["--seed", str(seed)]})
    prepare_out(out)
    log(f"seed {seed} (reproduce: {reproduce})")
    soak_scenario(seed, float(seconds), out / "scenario.toml", reproduce)
    demo = Demo(walkgen, shown(args.config), shown(out / "scenario.toml"), shown(out))
    samples, progress = [], [0]

    def on_sample(t):
        samples.append({"t_s": t, **sample(demo)})
        if int(t) >= progress[0] + 10:
            progress[0] = int(t) // 10 * 10
            s = samples[-1]
            log(f"{int(t)}/{seconds} s, daemon RSS {s['daemon_rss_kb'] or '?'} kB, fake robot "
                f"RSS {s['fake_robot_rss_kb'] or '?'} kB")

    load_start = loadavg()
    try:
        demo.start()
        demo.wait_started()
        rc = demo.watch(seconds + OVERTIME_S, lambda: None, on_sample)
    finally:
        demo.stop()
        write_samples(out, samples)
    load_end = loadavg()
    t_end = demo.teleop_ran[1] if demo.teleop_ran[1] is not None else round(demo.t(), 1)
    if rc != 0:
        log(f"the demo failed with status {rc}")
        demo.tail_logs()

    summary = load_json(out / "summary.json")
    s = summary or {}
    rss = {"daemon": rss_figures(samples, "daemon_rss_kb", t_end),
           "fake_robot": rss_figures(samples, "fake_robot_rss_kb", t_end)}
    grown = [n for n, v in rss.items() if v and v["grew"]]
    missing = [n for n, v in rss.items() if v is None]
    if grown:
        verdict = "; ".join(f"RSS grew by {rss[n]['diff_kb']} kB ({n.replace('_', ' ')}, "
                            f"tolerance {rss[n]['tolerance_kb']} kB)" for n in grown)
    elif missing:
        verdict = (f"RSS growth: unknown (no sample after the {WARMUP_S:.0f} s warm-up: "
                   f"{', '.join(missing)})")
    else:
        verdict = "RSS growth: none"
    process_failures = ([f"the demo failed (status {rc})"] if rc != 0 else []) + \
        (["no summary.json"] if summary is None else [])
    findings = (["the robot fell"] if s.get("fallen") else []) + \
        (["RSS grew"] if grown else []) + \
        (["no RSS sample after the warm-up"] if missing else [])
    keys = ("steps fallen violations pushes qp_failures fallbacks overruns "
            "missing_reference_ticks tick_lateness_us tick_time_us ipc_latency_us "
            "min_cop_margin_m rt_setup").split()
    result = {
        "seconds": seconds, "seed": seed, "config": shown(args.config),
        "scenario": shown(out / "scenario.toml"), "reproduce": reproduce,
        "demo_command": shlex.join(demo.cmd), "demo_exit_status": rc,
        "scenario_ran_s": demo.teleop_ran[:1] + [t_end],
        **{k: s.get(k) for k in keys},
        "machine": {"nproc": os.cpu_count(), "loadavg_start": load_start,
                    "loadavg_end": load_end},
        "rss_warmup_s": WARMUP_S, "rss": rss, "verdict": verdict,
        "ok": not (process_failures or findings),
        "process_failures": process_failures, "failures": process_failures + findings,
    }
    write_json(out / "soak.json", result)

    def pct(key):
        p = result[key] or {}
        return " / ".join(fmt(p.get(k)) for k in ("p50", "p99", "max"))

    def rss_row(label, v):
        if v is None:
            return f"  {label:<34} -"
        trend = ("" if v["trend_kb_per_min"] is None
                 else f", trend {v['trend_kb_per_min']:+.1f} kB/min")
        return (f"  {label:<34} {v['start_kb']} kB at {v['start_t_s']:.0f} s -> {v['end_kb']} kB "
                f"at {v['end_t_s']:.0f} s: {v['diff_kb']:+d} kB (max {v['max_kb']}{trend})")

    r = result
    print(f"\nwalkgen soak: {seconds} s random commands and pushes, seed {seed}")
    for label, value in [
            ("seconds", seconds), ("seed", seed), ("steps", fmt(r["steps"])),
            ("pushes applied", fmt(r["pushes"])), ("fallen", fmt(r["fallen"])),
            ("violations", fmt(r["violations"])),
            ("qp_failures (fallbacks)", f"{fmt(r['qp_failures'])} ({fmt(r['fallbacks'])})"),
            ("overruns", fmt(r["overruns"])),
            ("reference gaps (missing ticks)", fmt(r["missing_reference_ticks"])),
            ("tick lateness p50 / p99 / max", pct("tick_lateness_us") + " us"),
            ("tick time p50 / p99 / max", pct("tick_time_us") + " us"),
            ("IPC state -> reference p50/p99/max", pct("ipc_latency_us") + " us"),
            ("rt_setup", "; ".join(r["rt_setup"] or []) or "-"),
            ("machine", f"{os.cpu_count()} CPUs, load average {load_start} (start) / "
                        f"{load_end} (end)")]:
        print(f"  {label:<34} {value}")
    print(rss_row("daemon RSS (warm-up -> end)", rss["daemon"]))
    print(rss_row("fake robot RSS (warm-up -> end)", rss["fake_robot"]))
    print(f"  {verdict}")
    print(f"  demo exit status {rc}; "
          f"{'OK' if r['ok'] else 'NOT OK: ' + ', '.join(r['failures'])}")
    print(f"  wrote {shown(out)}/soak.json, {shown(out)}/samples.csv "
          f"(logs: {shown(out)}/*.log)")
    print(f"  reproduce: {reproduce}")
    return 1 if process_failures or (args.strict and findings) else 0


# --- bench ----------------------------------------------------------------------------------

def bench(args, walkgen):
    out, seconds = args.out, args.seconds
    reproduce = reproduce_cmd(args, [str(seconds)] + (["--no-cyclictest"] if args.no_cyclictest
                                                      else []), {"out": "out/live_bench"})
    with open(args.config, "rb") as f:
        p = tomllib.load(f).get("rt", {}).get("fifo_priority", 50)
    prio = 0 if p is False else int(p)
    skipped = "--no-cyclictest given" if args.no_cyclictest else None
    if not skipped and not find_cyclictest():
        skipped = ("cyclictest not found and not installable here (not root or no apt-get); "
                   "install rt-tests (sudo apt-get install rt-tests) for the daemon/cyclictest "
                   "ratio")
    if skipped:
        log(f"cyclictest skipped: {skipped}")
    ct_cmd = None if skipped else cyclictest_cmd(seconds, prio)
    prepare_out(out)
    bench_scenario(seconds, out / "scenario.toml", reproduce)
    demo = Demo(walkgen, shown(args.config), shown(out / "scenario.toml"), shown(out))
    st = {"ct": None, "walk": None, "observed": None, "end": None, "ct_rc": None}
    samples = []

    def observe():
        d, r = demo.pids["daemon"], demo.pids["fake-robot"]
        dp, rp = policy_of(d), policy_of(r)
        return {"daemon_policy": f"{dp[0]} {dp[2]}" if dp else None,
                "threads": threads_of(d),
                "fake_robot_policy": f"{rp[1]} {rp[2] if rp[1] in ('FF', 'RR') else '-'}"
                if rp else None,
                "vmlck_kib": status_kb(d, "VmLck"), "rss_kib": status_kb(d, "VmRSS"),
                "loadavg": loadavg(), "t_s": round(demo.t(), 1)}

    def on_poll():
        if demo.teleop_ran[0] is not None and st["walk"] is None:
            st["walk"] = time.monotonic()  # the walk starts: so does cyclictest
            log(f"teleop pid {demo.pids['teleop']} walks for {seconds} s" +
                (f"; running {shlex.join(ct_cmd)}" if ct_cmd else ""))
            if ct_cmd:
                with open(out / "cyclictest.out", "w") as o, \
                        open(out / "cyclictest.log", "w") as e:
                    st["ct"] = subprocess.Popen(ct_cmd, stdin=subprocess.DEVNULL, stdout=o,
                                                stderr=e, start_new_session=True)
        if st["walk"] and not st["observed"] and time.monotonic() > st["walk"] + SNAPSHOT_AFTER_S:
            st["observed"] = observe()
        if st["ct"] and st["ct_rc"] is None and (rc := st["ct"].poll()) is not None:
            st["ct_rc"] = rc
            if rc != 0:
                tail_log(out / "cyclictest.log")
                raise Failure(f"cyclictest exited with status {rc}")
        if (st["observed"] and not st["end"] and demo.teleop_ran[1] is not None
                and (not st["ct"] or st["ct_rc"] is not None)):
            st["end"] = observe()  # the walk and cyclictest are over; the daemon still runs

    load_start = loadavg()
    try:
        demo.start()
        demo.wait_started()
        rc = demo.watch(seconds + OVERTIME_S, on_poll,
                        lambda t: samples.append({"t_s": t, **sample(demo)}))
        if st["ct"] and st["ct_rc"] is None:
            try:
                st["ct_rc"] = st["ct"].wait(30)
            except subprocess.TimeoutExpired:
                raise Failure("cyclictest still runs 30 s after the demo's end")
            if st["ct_rc"] != 0:
                raise Failure(f"cyclictest exited with status {st['ct_rc']}")
    finally:
        if st["ct"]:
            terminate(st["ct"], 5)
        demo.stop()
        write_samples(out, samples)
    if rc != 0:
        raise demo.failed(f"the demo failed with status {rc}")
    if st["walk"] is None or st["observed"] is None:
        raise demo.failed("the demo ended before the walk had run for "
                          f"{SNAPSHOT_AFTER_S:.0f} s")
    daemon = load_json(out / "daemon-report.json")
    robot = load_json(out / "fake-robot-report.json")
    if daemon is None or robot is None:
        raise demo.failed("a report is missing")
    summary = load_json(out / "summary.json") or {}
    obs, end = st["observed"], st["end"]
    if end is None and samples:  # the daemon was gone before the walk's end was seen
        end = {"rss_kib": samples[-1]["daemon_rss_kb"],
               "vmlck_kib": samples[-1]["daemon_vmlck_kb"], "loadavg": loadavg()}
    ct = cyclictest_summary(out / "cyclictest.out") if ct_cmd else None
    if ct_cmd and ct is None:
        log("no samples parsed from cyclictest output")
    lat = daemon["tick_lateness_us"]
    ratios = ({k: round(lat[k] / ct[k], 2) if ct[k] else None for k in ("p50", "p99", "max")}
              if ct else None)
    walk = [x for x in samples if demo.teleop_ran[0] <= x["t_s"] <= (demo.teleop_ran[1] or 1e9)]
    rss = [v for v in [obs["rss_kib"], end and end["rss_kib"]] +
           [x["daemon_rss_kb"] for x in walk] if v is not None]
    cmds = demo.argv
    m = re.search(r"--domain (\S+)", cmds.get("daemon") or "")
    domain = m.group(1) if m else None
    mach = machine(load_start, end.get("loadavg") if end else loadavg())
    result = {
        "seconds": seconds, "domain": domain, "config": shown(args.config),
        "reproduce": reproduce,
        "commands": {"demo": shlex.join(demo.cmd), "daemon": cmds.get("daemon"),
                     "fake_robot": cmds.get("fake-robot"), "teleop": cmds.get("teleop"),
                     "cyclictest": shlex.join(ct_cmd) if ct_cmd else None},
        "walk_s": demo.teleop_ran,
        "daemon_fifo_priority": prio,
        "tick_lateness_us": lat, "cyclictest_us": ct, "cyclictest_skipped": skipped,
        "lateness_ratio_daemon_over_cyclictest": ratios,
        "tick_time_us": daemon["tick_time_us"], "solve_us": daemon["solve_us"],
        "tick_stages_us": daemon.get("tick_stages_us"),
        "reference_delivery_us": robot["reference_delivery_us"],
        "state_to_reference_us": robot["ipc_latency_us"],
        "overruns": daemon["overruns"], "ticks": daemon["ticks"],
        "tick": daemon.get("tick"), "clock_fallback_ticks": daemon.get("clock_fallback_ticks"),
        "missing_reference_ticks": summary.get("missing_reference_ticks"),
        "rt_setup": daemon["rt_setup"], "daemon_exit": daemon["exit"],
        "demo_exit_status": rc,
        "observed": {
            "daemon_policy": obs["daemon_policy"], "threads": obs["threads"],
            "fake_robot_policy": obs["fake_robot_policy"],
            "vmlck_kib_start": obs["vmlck_kib"], "vmlck_kib_end": end and end["vmlck_kib"],
            "rss_kib_start": obs["rss_kib"], "rss_kib_end": end and end["rss_kib"],
            "rss_kib_min": min(rss) if rss else None, "rss_kib_max": max(rss) if rss else None,
            "samples": samples},
        "daemon_report": daemon, "fake_robot_report": robot, "machine": mach,
    }
    write_json(out / "result.json", result)

    def row(name, p):
        print(f"  {name:<44} {f1(p['p50']):>9} {f1(p['p99']):>9} {f1(p['max']):>9}")

    pol = f"SCHED_FIFO {prio}" if prio else "SCHED_OTHER"
    print(f"\nwalkgen live bench: {seconds} s walking at vx 0.2 m/s, 5 ms period, {pol}, "
          f"tick on the {daemon.get('tick', 'clock')} "
          f"({f1(daemon.get('clock_fallback_ticks'))} ticks on the clock for want of a state)")
    print(f"  {'':<44} {'p50':>9} {'p99':>9} {'max':>9}   (µs)")
    row("daemon tick wake-up lateness", lat)
    if ct:
        row("cyclictest, same period/priority, same time", ct)
        row("ratio daemon / cyclictest", ratios)
        print(f"  cyclictest: {ct['samples']} wakes, min {ct['min']:.0f} avg {ct['avg']:.0f}, "
              f"late >= 1 ms {ct['late_ge_1ms']}, >= 5 ms {ct['late_ge_5ms']} "
              f"(histogram overflows >= {HIST_US} us: {ct['overflows']})")
    else:
        print(f"  cyclictest skipped: {skipped or 'no samples'}; no ratio")
    row("whole-tick CPU time (read/replan/interp/pub)", daemon["tick_time_us"])
    row("QP solve time", daemon["solve_us"])
    stages = daemon.get("tick_stages_us")
    if stages:
        row("whole-tick wall time (with the status)", stages["wall"])
        for key, name in STAGES:
            row(f"  {name}", stages[key])
    row("IPC reference delivery (wake -> robot)", robot["reference_delivery_us"])
    print(f"    (the fake robot runs as {obs['fake_robot_policy'] or '?'} (cls rtprio): on a "
          "loaded machine its own wake-up dominates the delivery tail)")
    row("IPC state -> reference loop latency", robot["ipc_latency_us"])
    walk_s = f"{demo.teleop_ran[0]:.1f}-{(demo.teleop_ran[1] or 0):.1f} s"
    print(f"  overruns {daemon['overruns']}, ticks {daemon['ticks']} (the daemon's figures "
          f"include the start before the walk at {walk_s} and the stop after it), daemon exit: "
          f"{daemon['exit']}")
    print(f"  qp_failures {daemon['qp_failures']}, fallbacks {daemon['fallbacks']}, "
          f"ipc_errors {daemon['ipc_errors']}, steps {daemon['steps']}; fake robot: "
          f"violations {robot['violations']}, fallen {robot['fallen']}, "
          f"reference_gaps {robot['reference_gaps']}; demo: missing reference ticks "
          f"{f1(summary.get('missing_reference_ticks'))}")
    print(f"  rt_setup: {'; '.join(daemon['rt_setup'])}")
    print(f"  observed: daemon {obs['daemon_policy'] or '?'}; threads (tid cls rtprio comm): "
          f"{' | '.join(obs['threads'])}")
    kib = lambda v: "?" if v is None else f"{v} KiB"  # noqa: E731
    print(f"  VmLck start {kib(obs['vmlck_kib'])}, end {kib(end and end['vmlck_kib'])}; "
          f"RSS start {kib(obs['rss_kib'])}, end {kib(end and end['rss_kib'])} "
          f"(min {f1(result['observed']['rss_kib_min'])}, "
          f"max {f1(result['observed']['rss_kib_max'])} over {len(rss)} samples)")
    print(f"  machine: {mach['nproc']} CPUs, {mach['model']}, kernel {mach['kernel']}, "
          f"load average {mach['loadavg_start']} (start) / {mach['loadavg_end']} (end)")
    print(f"  reproduce: {reproduce}")
    print(f"    (runs: {result['commands']['demo']}" +
          (f", and {result['commands']['cyclictest']} during the walk)" if ct_cmd else ")"))
    print(f"  wrote {shown(out)}/result.json")
    return 0


# --- cyclictest alone -----------------------------------------------------------------------

def baseline(args, _walkgen):
    extra = args.cyclictest_args
    cmd = cyclictest_cmd(args.seconds, args.prio, extra)
    reproduce = reproduce_cmd(args, [str(args.seconds)] +
                              ([] if args.prio == 80 else ["--prio", str(args.prio)]),
                              {"out": "out/cyclictest", "extra": ["--", *extra] if extra else []})
    if not find_cyclictest():
        raise Failure("cyclictest not found. Install it with: sudo apt-get install rt-tests")
    if os.geteuid() != 0:
        log("note: not root; -m and -p need CAP_IPC_LOCK / CAP_SYS_NICE or memlock / rtprio "
            "limits (limits.conf), or run with sudo")
    args.out.mkdir(parents=True, exist_ok=True)
    load_start = loadavg()
    log(f"running: {shlex.join(cmd)}  (about {args.seconds} s)")
    with open(args.out / "cyclictest.out", "w") as o:
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=o, start_new_session=True)
        try:
            rc = proc.wait()
        finally:
            terminate(proc, 5)
    if rc != 0:
        raise Failure(f"cyclictest exited with status {rc}")
    ct = cyclictest_summary(args.out / "cyclictest.out")
    if ct is None:
        raise Failure("no samples parsed from cyclictest output")
    mach = machine(load_start, loadavg())
    write_json(args.out / "result.json", {"seconds": args.seconds, "prio": args.prio,
                                          "command": shlex.join(cmd), "reproduce": reproduce,
                                          "cyclictest_us": ct, "machine": mach})
    print(f"\ncyclictest alone: {args.seconds} s, 5 ms period, "
          f"{f'SCHED_FIFO {args.prio}' if args.prio else 'SCHED_OTHER'}")
    print(f"  samples {ct['samples']} (overflows >= {HIST_US} us: {ct['overflows']})")
    print(f"  latency us: min {ct['min']:.0f}  p50 {ct['p50']:.0f}  p99 {ct['p99']:.0f}  "
          f"max {ct['max']:.0f}  (avg {ct['avg']:.0f})")
    print(f"  late wakes: >= 1 ms {ct['late_ge_1ms']}, >= 5 ms {ct['late_ge_5ms']}")
    print(f"  machine: {mach['nproc']} CPUs, {mach['model']}, kernel {mach['kernel']}, "
          f"load average {mach['loadavg_start']} (start) / {mach['loadavg_end']} (end)")
    print(f"  reproduce: {reproduce}\n    (runs: {shlex.join(cmd)})")
    print(f"  wrote {shown(args.out)}/result.json")
    return 0


# --- command line ---------------------------------------------------------------------------

def seconds_arg(minimum):
    def parse(text):
        if not re.fullmatch(r"[1-9][0-9]*", text) or not minimum <= int(text) <= 3600:
            raise argparse.ArgumentTypeError(f"an integer in [{minimum}, 3600], got {text!r}")
        return int(text)
    return parse


def path_arg(text):
    """Relative to the caller's directory (the script then works from the repository)."""
    return Path(os.path.abspath(CALLER_CWD / text))


def main():
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--walkgen", type=path_arg, metavar="BIN",
                        help="walkgen binary (default: cargo build --release, then "
                             "$CARGO_TARGET_DIR/release/walkgen, target/ by default)")
    common.add_argument("--no-build", action="store_true",
                        help="use the default binary as it is, without cargo build")
    common.add_argument("--config", type=path_arg, default=REPO / "config/walkgen.toml",
                        metavar="FILE", help="walkgen configuration (default "
                                             "config/walkgen.toml)")
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog="See docs/live-runs.md.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("soak", parents=[common], help="walkgen demo on a random scenario of "
                       "SECONDS, sampling the RSS of the daemon and the fake robot")
    p.add_argument("seconds", nargs="?", type=seconds_arg(10), default=600,
                   help="scenario length, s (10-3600, default 600)")
    p.add_argument("--seed", type=int, help="scenario seed (default: the current time)")
    p.add_argument("--strict", action="store_true",
                   help="also exit 1 if the robot fell or an RSS grew")
    p.add_argument("--out", type=path_arg, default=REPO / "out/soak", metavar="DIR")
    p = sub.add_parser("bench", parents=[common], help="walkgen demo walking at 0.2 m/s for "
                       "SECONDS next to cyclictest at the daemon's period and priority")
    p.add_argument("seconds", nargs="?", type=seconds_arg(1), default=30,
                   help="walk length, s (default 30)")
    p.add_argument("--no-cyclictest", action="store_true", help="skip the cyclictest baseline")
    p.add_argument("--out", type=path_arg, default=REPO / "out/live_bench", metavar="DIR")
    p = sub.add_parser("cyclictest", help="cyclictest alone at the daemon's 5 ms period")
    p.add_argument("seconds", nargs="?", type=seconds_arg(1), default=30,
                   help="length, s (default 30: 6000 loops)")
    p.add_argument("--prio", type=int, default=80,
                   help="SCHED_FIFO priority (default 80; 0 = SCHED_OTHER, no -p)")
    p.add_argument("--out", type=path_arg, default=REPO / "out/cyclictest", metavar="DIR")
    p.set_defaults(walkgen=None, no_build=True, config=REPO / "config/walkgen.toml")
    p.epilog = ("Arguments after -- go to cyclictest, e.g. `scripts/live.py cyclictest -- -a 1` "
                "to pin it to CPU 1.")
    argv = sys.argv[1:]
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    args = parser.parse_args(argv[:argv.index("--")] if "--" in argv else argv)
    if "--" in argv and args.command != "cyclictest":
        parser.error("arguments after -- are for `cyclictest` only")
    args.cyclictest_args = extra
    if args.command == "soak" and args.seed is not None and args.seed < 0:
        parser.error(f"--seed must be a non-negative integer, got {args.seed}")

    def interrupted(signum, _frame):
        for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(s, signal.SIG_IGN)  # let the cleanup run to its end
        raise Interrupted(signal.Signals(signum).name)

    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, interrupted)
    os.chdir(REPO)
    sys.stdout.reconfigure(line_buffering=True)
    try:
        run = {"soak": soak, "bench": bench, "cyclictest": baseline}[args.command]
        return run(args, None if args.command == "cyclictest" else walkgen_binary(args))
    except Failure as e:
        if str(e):
            log(str(e))
        return 1
    except Interrupted as e:
        log(f"interrupted ({e})")
        return 130


if __name__ == "__main__":
    sys.exit(main())
