#!/usr/bin/env python3
"""Reference latency of a C++ tracker on walkgen-client next to the Rust fake robot's, in one run.

    python3 scripts/client_latency.py [--duration-s 20] [--profile release] [--tracker-fifo P]

Builds `walkgen` and `libwalkgen_client.a` with cargo (--profile), the CMake package and
examples/cpp_tracker against it (under $CARGO_TARGET_DIR/cpp_tracker_latency/), then runs on
an iceoryx2 domain of its own: `walkgen daemon` (the shipped config/walkgen.toml), `walkgen
fake-robot` (it closes the loop, as in the demo), the C++ tracker reading only (--no-state)
and `walkgen teleop --vx 0.2` for --duration-s. Both trackers measure the same thing for every
reference they take: CLOCK_MONOTONIC at the take minus the reference's stamp_ns (the daemon's
tick wake-up; the fake robot's `reference_delivery_us`). It prints median, p99 and max of
each, and the command that reproduces the run. The fake robot runs under the config's
[fake_robot_rt] (SCHED_FIFO 49 when allowed); the C++ tracker under SCHED_OTHER unless
--tracker-fifo P (chrt -f P). Prints numbers, gates nothing; exit status 1 when a process
fails. stdlib only; reuses scripts/live.py's helpers.
"""

import argparse
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from live import Failure, log, nearest_rank, terminate  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


def run(cmd, **kw):
    log("$ " + shlex.join(str(c) for c in cmd))
    if subprocess.run(cmd, **kw).returncode:
        raise Failure(f"{cmd[0]} failed")


def build(profile):
    """walkgen and the C++ tracker of `profile`; returns their paths."""
    target = Path(os.environ.get("CARGO_TARGET_DIR") or REPO / "target")
    out_dir = target / ("debug" if profile == "dev" else profile)
    run(["cargo", "build", "--profile", profile, "-p", "walkgen", "-p", "walkgen-client"], cwd=REPO)
    work = target / "cpp_tracker_latency"
    client, prefix, tracker = work / "client", work / "prefix", work / "tracker"
    archive = out_dir / "libwalkgen_client.a"
    run(["cmake", "-S", REPO / "client", "-B", client, f"-DWALKGEN_CLIENT_LIBRARY={archive}"],
        stdout=subprocess.DEVNULL)
    run(["cmake", "--build", client], stdout=subprocess.DEVNULL)
    run(["cmake", "--install", client, "--prefix", prefix], stdout=subprocess.DEVNULL)
    run(["cmake", "-S", REPO / "examples/cpp_tracker", "-B", tracker, "-DCMAKE_BUILD_TYPE=Release",
         f"-DCMAKE_PREFIX_PATH={prefix}"], stdout=subprocess.DEVNULL)
    run(["cmake", "--build", tracker], stdout=subprocess.DEVNULL)
    return out_dir / "walkgen", tracker / "cpp_tracker"


def percentiles_us(samples_us):
    s = sorted(samples_us)
    n = len(s)
    if n == 0:
        raise Failure("no latency samples")
    return {"n": n, "p50": s[nearest_rank(n, 50) - 1], "p99": s[nearest_rank(n, 99) - 1],
            "max": s[-1]}


def measure(walkgen, tracker, duration_s, tracker_fifo):
    domain = f"wglat{os.getpid()}_"
    work = Path(tempfile.mkdtemp(prefix=domain))
    common = ["--config", str(REPO / "config/walkgen.toml"), "--domain", domain,
              "--ipc-root", str(work / "iox")]
    procs = {}

    def spawn(name, cmd, **kw):
        log(f"start {name}: " + shlex.join(str(c) for c in cmd))
        procs[name] = subprocess.Popen(cmd, stdin=subprocess.DEVNULL,
                                       stderr=open(work / f"{name}.log", "w"), **kw)

    try:
        spawn("daemon", [walkgen, "daemon", *common], stdout=subprocess.DEVNULL)
        spawn("fake-robot", [walkgen, "fake-robot", *common, "--report", work / "fake_robot.json"],
              stdout=subprocess.DEVNULL)
        chrt = ["chrt", "-f", str(tracker_fifo)] if tracker_fifo else []
        spawn("cpp_tracker", [*chrt, tracker, "--no-state", "--timeout-s", "10", "--domain", domain,
                              "--ipc-root", work / "iox", "--latency-out", work / "cpp.txt"],
              stdout=open(work / "cpp_tracker.out", "w"))
        time.sleep(1.0)
        spawn("teleop", [walkgen, "teleop", *common, "--vx", "0.2", "--duration-s", str(duration_s)],
              stdout=subprocess.DEVNULL)
        procs["teleop"].wait(duration_s + 30)
        # The trackers stop first, then the daemon (it steps to a stop), the fake robot last.
        for name in ["cpp_tracker", "daemon", "fake-robot"]:
            status = terminate(procs[name], 15)
            if status != 0:
                raise Failure(f"{name} exited with {status}; log: {work / (name + '.log')}")
        rust = json.loads((work / "fake_robot.json").read_text())
        cpp = [int(line) / 1e3 for line in (work / "cpp.txt").read_text().split()]
        summary = (work / "cpp_tracker.out").read_text().strip().splitlines()[-1]
        return rust, percentiles_us(cpp), summary
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
        for f in Path("/dev/shm").glob(domain + "*"):
            f.unlink(missing_ok=True)
        shutil.rmtree(work, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration-s", type=float, default=20.0)
    ap.add_argument("--profile", default="release", help="cargo profile (default release)")
    ap.add_argument("--tracker-fifo", type=int, help="run the C++ tracker under chrt -f P")
    args = ap.parse_args()
    try:
        walkgen, tracker = build(args.profile)
        rust, cpp, summary = measure(walkgen, tracker, args.duration_s, args.tracker_fifo)
    except Failure as e:
        print(f"client_latency: {e}", file=sys.stderr)
        return 1
    delivery = rust["reference_delivery_us"]
    fifo = f"SCHED_FIFO {args.tracker_fifo}" if args.tracker_fifo else "SCHED_OTHER"
    print("\nreference stamp_ns -> take, µs (one run, the same references)")
    print("| tracker | references | p50 | p99 | max |")
    print("|---|---:|---:|---:|---:|")
    print(f"| walkgen fake-robot (Rust, [fake_robot_rt]) | {rust['references']} | "
          f"{delivery['p50']:.1f} | {delivery['p99']:.1f} | {delivery['max']:.1f} |")
    print(f"| examples/cpp_tracker (C++, walkgen-client, {fifo}) | {cpp['n']} | "
          f"{cpp['p50']:.1f} | {cpp['p99']:.1f} | {cpp['max']:.1f} |")
    print(f"\ncpp_tracker {summary}")
    argv = ["python3", "scripts/client_latency.py", "--duration-s", f"{args.duration_s:g}",
            "--profile", args.profile]
    if args.tracker_fifo:
        argv += ["--tracker-fifo", str(args.tracker_fifo)]
    print("reproduce: " + shlex.join(argv))
    return 0


if __name__ == "__main__":
    sys.exit(main())
