#!/usr/bin/env bash
# Live benchmark of the whole system on this machine: the daemon's 5 ms loop next to a
# cyclictest baseline measured at the same time, period and priority.
#
#   scripts/live_bench.sh [SECONDS]                    (default 30)
#   scripts/live_bench.sh --no-cyclictest [SECONDS]    (machines without rt-tests)
#
# On an iceoryx2 domain of its own (removed at exit, with its root dir), it runs
#   walkgen daemon --report, walkgen fake-robot --report,
#   walkgen teleop --vx 0.2 --duration-s SECONDS   (walking the whole time), and at the same time
#   cyclictest -m -i 5000 -l SECONDS*200 -q -h 20000 [-p PRIO]
# where PRIO is the daemon's `rt.fifo_priority` (50 by default; `false` = SCHED_OTHER, no -p).
# Then it SIGTERMs the teleop, the daemon (which stops the robot, exits 0 and writes its
# report) and the fake robot, and prints a table: wake-up lateness of the daemon vs
# cyclictest and their ratios, tick CPU time, QP solve time, IPC latencies, overruns, the
# rt_setup outcome, SCHED_FIFO / VmLck / RSS of the daemon observed while it ran, the machine,
# and the command that reproduces the run. Everything also goes to out/live_bench/result.json
# (logs and raw reports next to it).
#
# Environment: CONFIG (default config/walkgen.toml), OUT (default out/live_bench),
# CARGO_TARGET_DIR (default ./target).
#
# Prints numbers, gates nothing: never use it in CI as a pass/fail check. It exits non-zero
# only if a process fails (exits early, does not stop, writes no report). On a VM the tail is
# the host's (see the real-time notes).
set -euo pipefail

usage() {
    echo "usage: $0 [--no-cyclictest] [SECONDS]   (SECONDS: positive integer, default 30)" >&2
    exit 2
}

USE_CYCLICTEST=1
SECONDS_ARG=""
for arg in "$@"; do
    case $arg in
        --no-cyclictest) USE_CYCLICTEST=0 ;;
        -h | --help) usage ;;
        *)
            [[ -z $SECONDS_ARG && $arg =~ ^[1-9][0-9]*$ ]] || usage
            SECONDS_ARG=$arg
            ;;
    esac
done
DURATION=${SECONDS_ARG:-30}

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$REPO"
CONFIG=${CONFIG:-config/walkgen.toml}
OUT=${OUT:-out/live_bench}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$REPO/target}
# Plain logs (tracing-subscriber writes ANSI colours into files otherwise).
export NO_COLOR=1
WALKGEN=$CARGO_TARGET_DIR/release/walkgen
HIST_US=20000
LOOPS=$((DURATION * 200))
# How long the daemon may take to come up, and to exit after SIGTERM (it first stops the
# robot, bounded by daemon.stop_timeout_s, 10 s by default).
START_TIMEOUT_S=20
EXIT_TIMEOUT_S=20

reproduce="scripts/live_bench.sh"
[[ $USE_CYCLICTEST -eq 0 ]] && reproduce+=" --no-cyclictest"
reproduce+=" $DURATION"
[[ $CONFIG != config/walkgen.toml ]] && reproduce="CONFIG=$CONFIG $reproduce"

log() { echo "live_bench: $*" >&2; }

# --- build -------------------------------------------------------------------------------
log "cargo build --release (a no-op when up to date)"
cargo build --release --quiet

mkdir -p "$OUT"
rm -f "$OUT"/*.log "$OUT"/*.json "$OUT"/cyclictest.out "$OUT"/samples.tsv

# --- the daemon's priority ---------------------------------------------------------------
PRIO=$(python3 - "$CONFIG" <<'EOF'
import sys, tomllib
with open(sys.argv[1], "rb") as f:
    rt = tomllib.load(f).get("rt", {})
p = rt.get("fifo_priority", 50)
print(0 if p is False else int(p))
EOF
)

# --- cyclictest availability -------------------------------------------------------------
CT_SKIP_REASON=""
if [[ $USE_CYCLICTEST -eq 1 ]] && ! command -v cyclictest >/dev/null 2>&1; then
    if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null 2>&1; then
        log "cyclictest not found; installing the Debian package rt-tests"
        apt-get install -y -qq rt-tests >/dev/null 2>&1 ||
            { apt-get update -qq && apt-get install -y -qq rt-tests >/dev/null; } ||
            true
    fi
    if ! command -v cyclictest >/dev/null 2>&1; then
        CT_SKIP_REASON="cyclictest not found and not installable here (not root or no apt-get);\
 install rt-tests (sudo apt-get install rt-tests) for the daemon/cyclictest ratio"
        USE_CYCLICTEST=0
    fi
elif [[ $USE_CYCLICTEST -eq 0 ]]; then
    CT_SKIP_REASON="--no-cyclictest given"
fi
[[ -n $CT_SKIP_REASON ]] && log "cyclictest skipped: $CT_SKIP_REASON"
CT_CMD=(cyclictest -m -i 5000 -l "$LOOPS" -q -h "$HIST_US")
[[ $PRIO -ne 0 ]] && CT_CMD+=(-p "$PRIO")

# --- isolated domain, children, cleanup --------------------------------------------------
DOMAIN="walkgen_bench_$$_$(date +%s)_"
ROOT="${TMPDIR:-/tmp}/${DOMAIN}root"
COMMON=(--config "$CONFIG" --domain "$DOMAIN" --ipc-root "$ROOT")
declare -A PIDS=()

cleanup() {
    local rc=$?
    trap - EXIT INT TERM
    local name pid
    for name in "${!PIDS[@]}"; do
        pid=${PIDS[$name]}
        kill -0 "$pid" 2>/dev/null && kill -TERM "$pid" 2>/dev/null || true
    done
    for name in "${!PIDS[@]}"; do
        pid=${PIDS[$name]}
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        if kill -0 "$pid" 2>/dev/null; then
            log "$name (pid $pid) still running after SIGTERM; killing it"
            kill -KILL "$pid" 2>/dev/null || true
        fi
        wait "$pid" 2>/dev/null || true
    done
    rm -f /dev/shm/"${DOMAIN}"*
    rm -rf "$ROOT"
    exit "$rc"
}
trap cleanup EXIT
trap 'log "interrupted"; exit 130' INT TERM

tail_log() {
    echo "----- last lines of $1 -----" >&2
    tail -n 25 "$1" >&2 || true
    echo "-----" >&2
}

# Fails the run if a child has exited; $1 = name, optional $2 = "ok-if-exit-0".
check_alive() {
    local name=$1 pid=${PIDS[$1]} rc
    kill -0 "$pid" 2>/dev/null && return 0
    rc=0
    wait "$pid" || rc=$?
    unset "PIDS[$name]"
    if [[ ${2:-} == ok-if-exit-0 && $rc -eq 0 ]]; then
        return 1
    fi
    log "$name exited early with status $rc"
    tail_log "$OUT/$name.log"
    exit 1
}

# Sends SIGTERM to child $1 and waits up to EXIT_TIMEOUT_S; sets EXIT_CODE (124 = killed).
terminate() {
    local name=$1 pid=${PIDS[$1]:-} i
    EXIT_CODE=0
    [[ -z $pid ]] && return 0
    kill -TERM "$pid" 2>/dev/null || true
    for ((i = 0; i < EXIT_TIMEOUT_S * 10; i++)); do
        kill -0 "$pid" 2>/dev/null || break
        sleep 0.1
    done
    if kill -0 "$pid" 2>/dev/null; then
        log "$name did not exit within ${EXIT_TIMEOUT_S} s of SIGTERM; killing it"
        kill -KILL "$pid" 2>/dev/null || true
        wait "$pid" 2>/dev/null || true
        EXIT_CODE=124
    else
        wait "$pid" || EXIT_CODE=$?
    fi
    unset "PIDS[$name]"
}

# One sample of the daemon: seconds since start, RSS (ps, KiB), VmLck (KiB), policy.
sample_daemon() {
    local pid=${PIDS[daemon]} rss vmlck cls
    rss=$(ps -o rss= -p "$pid" 2>/dev/null | tr -d ' ') || rss=""
    vmlck=$(awk '/^VmLck:/ {print $2}' "/proc/$pid/status" 2>/dev/null) || vmlck=""
    cls=$(ps -o cls= -p "$pid" 2>/dev/null | tr -d ' ') || cls=""
    printf '%s\t%s\t%s\t%s\n' "$(($(date +%s) - T0))" "${rss:-?}" "${vmlck:-?}" "${cls:-?}" \
        >>"$OUT/samples.tsv"
}

LOAD_START=$(cut -d' ' -f1-3 /proc/loadavg)
T0=$(date +%s)

log "domain $DOMAIN, ${DURATION} s, daemon FIFO priority ${PRIO} (0 = SCHED_OTHER), logs in $OUT"
"$WALKGEN" daemon --report "$OUT/daemon-report.json" "${COMMON[@]}" \
    </dev/null >/dev/null 2>"$OUT/daemon.log" &
PIDS[daemon]=$!
"$WALKGEN" fake-robot --report "$OUT/fake-robot-report.json" "${COMMON[@]}" \
    </dev/null >/dev/null 2>"$OUT/fake-robot.log" &
PIDS[fake-robot]=$!

# Wait until both say they run.
for ((i = 0; ; i++)); do
    check_alive daemon
    check_alive fake-robot
    if grep -q "walkgen daemon running" "$OUT/daemon.log" &&
        grep -q "walkgen fake-robot running" "$OUT/fake-robot.log"; then
        break
    fi
    if ((i > START_TIMEOUT_S * 10)); then
        log "the daemon and the fake robot did not both start within ${START_TIMEOUT_S} s"
        tail_log "$OUT/daemon.log"
        tail_log "$OUT/fake-robot.log"
        exit 1
    fi
    sleep 0.1
done
sleep 1 # a few hundred ticks standing, so the robot has sent states

DAEMON_PID=${PIDS[daemon]}
"$WALKGEN" teleop --vx 0.2 --duration-s "$DURATION" "${COMMON[@]}" \
    </dev/null >/dev/null 2>"$OUT/teleop.log" &
PIDS[teleop]=$!
if [[ $USE_CYCLICTEST -eq 1 ]]; then
    "${CT_CMD[@]}" </dev/null >"$OUT/cyclictest.out" 2>"$OUT/cyclictest.log" &
    PIDS[cyclictest]=$!
fi
T_WALK=$(date +%s)

# What the kernel says about the daemon, early in the run.
sleep 1
CHRT_OUT=$(chrt -p "$DAEMON_PID" 2>&1 || true)
THREADS_OUT=$(ps -L -o tid=,cls=,rtprio=,comm= -p "$DAEMON_PID" 2>&1 || true)
ROBOT_POLICY=$(ps -o cls=,rtprio= -p "${PIDS[fake-robot]}" 2>/dev/null | xargs || true)
VMLCK_START=$(awk '/^VmLck:/ {print $2 " " $3}' "/proc/$DAEMON_PID/status" 2>/dev/null || true)
RSS_START=$(ps -o rss= -p "$DAEMON_PID" | tr -d ' ')
sample_daemon

# Run until the teleop and cyclictest finish; the daemon and the robot must stay up.
running=(teleop)
[[ $USE_CYCLICTEST -eq 1 ]] && running+=(cyclictest)
deadline=$((T_WALK + DURATION + 30))
while ((${#running[@]} > 0)); do
    sleep 1
    check_alive daemon
    check_alive fake-robot
    sample_daemon
    still=()
    for name in "${running[@]}"; do
        if check_alive "$name" ok-if-exit-0; then still+=("$name"); fi
    done
    running=("${still[@]+"${still[@]}"}")
    if (($(date +%s) > deadline)); then
        log "still running ${DURATION}+30 s after the start: ${running[*]}"
        for name in "${running[@]}"; do tail_log "$OUT/$name.log"; done
        exit 1
    fi
done
RSS_END=$(ps -o rss= -p "$DAEMON_PID" | tr -d ' ')
VMLCK_END=$(awk '/^VmLck:/ {print $2 " " $3}' "/proc/$DAEMON_PID/status" 2>/dev/null || true)
LOAD_END=$(cut -d' ' -f1-3 /proc/loadavg)

# Stop: teleop (already done), then the daemon (stops the robot), then the fake robot.
terminate teleop
terminate daemon
DAEMON_EXIT=$EXIT_CODE
terminate fake-robot
ROBOT_EXIT=$EXIT_CODE
failed=0
if [[ $DAEMON_EXIT -ne 0 ]]; then
    log "the daemon exited with status $DAEMON_EXIT after SIGTERM (0 expected)"
    tail_log "$OUT/daemon.log"
    failed=1
fi
if [[ $ROBOT_EXIT -ne 0 ]]; then
    log "the fake robot exited with status $ROBOT_EXIT after SIGTERM (0 expected)"
    tail_log "$OUT/fake-robot.log"
    failed=1
fi
for f in daemon-report.json fake-robot-report.json; do
    if [[ ! -s $OUT/$f ]]; then
        log "no $OUT/$f written"
        failed=1
    fi
done
[[ $failed -eq 0 ]] || exit 1

# --- table and result.json ---------------------------------------------------------------
export OUT DURATION PRIO HIST_US DOMAIN CONFIG reproduce CT_SKIP_REASON CHRT_OUT THREADS_OUT \
    ROBOT_POLICY VMLCK_START VMLCK_END RSS_START RSS_END LOAD_START LOAD_END DAEMON_EXIT ROBOT_EXIT
export CT_CMD_STR=""
[[ $USE_CYCLICTEST -eq 1 ]] && CT_CMD_STR="${CT_CMD[*]}"
export DAEMON_CMD="walkgen daemon --report FILE --config $CONFIG --domain D --ipc-root R"
python3 - <<'EOF'
import json, math, os, platform, re, subprocess

env = os.environ
out = env["OUT"]
hist_us = int(env["HIST_US"])
daemon = json.load(open(f"{out}/daemon-report.json"))
robot = json.load(open(f"{out}/fake-robot-report.json"))


def cyclictest_summary(path):
    """min/avg/p50/p99/max in µs from cyclictest's 1 µs histogram (nearest rank; overflows
    count as beyond every bin), plus late wakes, like scripts/cyclictest_baseline.sh."""
    count, n, over = {}, 0, 0
    head = {}
    for line in open(path):
        m = re.match(r"# (Min|Avg|Max) Latencies:\s+(\d+)", line)
        if m:
            head[m.group(1).lower()] = int(m.group(2))
        m = re.match(r"# Histogram Overflows:\s+(\d+)", line)
        if m:
            over = int(m.group(1))
        m = re.match(r"^(\d+)\s+(\d+)\s*$", line)
        if m:
            us, c = int(m.group(1)), int(m.group(2))
            count[us] = count.get(us, 0) + c
            n += c
    total = n + over
    if total == 0:
        return None

    def pct(p):
        rank = max(1, math.ceil(p * total / 100))
        seen = 0
        for us in sorted(count):
            seen += count[us]
            if seen >= rank:
                return float(us)
        return float(head.get("max", hist_us))  # in the overflow: report the exact max

    late1 = sum(c for us, c in count.items() if us >= 1000) + over
    late5 = sum(c for us, c in count.items() if us >= 5000) + over
    return {
        "samples": total,
        "overflows": over,
        "min": float(head.get("min", 0)),
        "avg": float(head.get("avg", 0)),
        "p50": pct(50),
        "p99": pct(99),
        "max": float(head.get("max", 0)),
        "late_ge_1ms": late1,
        "late_ge_5ms": late5,
    }


ct = None
if env["CT_CMD_STR"]:
    ct = cyclictest_summary(f"{out}/cyclictest.out")
    if ct is None:
        print("live_bench: no samples parsed from cyclictest output")


def ratio(a, b):
    return round(a / b, 2) if b else None


lat = daemon["tick_lateness_us"]
ratios = {k: ratio(lat[k], ct[k]) for k in ("p50", "p99", "max")} if ct else None

samples = []
for line in open(f"{out}/samples.tsv"):
    t, rss, lck, cls = line.rstrip("\n").split("\t")
    samples.append({"t_s": int(t), "rss_kib": int(rss) if rss.isdigit() else None,
                    "vmlck_kib": int(lck) if lck.isdigit() else None, "policy": cls})
rss_values = [s["rss_kib"] for s in samples if s["rss_kib"] is not None]


def cpu_model():
    for line in open("/proc/cpuinfo"):
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


machine = {
    "nproc": os.cpu_count(),
    "model": cpu_model(),
    "kernel": platform.release(),
    "kernel_version": platform.version(),
    "loadavg_start": env["LOAD_START"],
    "loadavg_end": env["LOAD_END"],
}
result = {
    "seconds": int(env["DURATION"]),
    "domain": env["DOMAIN"],
    "config": env["CONFIG"],
    "reproduce": env["reproduce"],
    "commands": {
        "daemon": env["DAEMON_CMD"],
        "teleop": f"walkgen teleop --vx 0.2 --duration-s {env['DURATION']}",
        "cyclictest": env["CT_CMD_STR"] or None,
    },
    "daemon_fifo_priority": int(env["PRIO"]),
    "tick_lateness_us": lat,
    "cyclictest_us": ct,
    "cyclictest_skipped": env["CT_SKIP_REASON"] or None,
    "lateness_ratio_daemon_over_cyclictest": ratios,
    "tick_time_us": daemon["tick_time_us"],
    "solve_us": daemon["solve_us"],
    "reference_delivery_us": robot["reference_delivery_us"],
    "state_to_reference_us": robot["ipc_latency_us"],
    "overruns": daemon["overruns"],
    "ticks": daemon["ticks"],
    "rt_setup": daemon["rt_setup"],
    "daemon_exit": daemon["exit"],
    "daemon_exit_status": int(env["DAEMON_EXIT"]),
    "fake_robot_exit_status": int(env["ROBOT_EXIT"]),
    "observed": {
        "chrt": env["CHRT_OUT"],
        "threads": env["THREADS_OUT"].splitlines(),
        "fake_robot_policy": env["ROBOT_POLICY"],
        "vmlck_start": env["VMLCK_START"],
        "vmlck_end": env["VMLCK_END"],
        "rss_kib_start": int(env["RSS_START"]),
        "rss_kib_end": int(env["RSS_END"]),
        "rss_kib_min": min(rss_values) if rss_values else None,
        "rss_kib_max": max(rss_values) if rss_values else None,
        "samples": samples,
    },
    "daemon_report": daemon,
    "fake_robot_report": robot,
    "machine": machine,
}
with open(f"{out}/result.json", "w") as f:
    json.dump(result, f, indent=2)
    f.write("\n")


def f(v):
    return "-" if v is None else (f"{v:.1f}" if isinstance(v, float) else str(v))


def row(name, p):
    print(f"  {name:<44} {f(p['p50']):>9} {f(p['p99']):>9} {f(p['max']):>9}")


prio = int(env["PRIO"])
pol = f"SCHED_FIFO {prio}" if prio else "SCHED_OTHER"
print()
print(f"walkgen live bench: {env['DURATION']} s walking at vx 0.2 m/s, 5 ms period, {pol}")
print(f"  {'':<44} {'p50':>9} {'p99':>9} {'max':>9}   (µs)")
row("daemon tick wake-up lateness", lat)
if ct:
    row("cyclictest, same period/priority, same time", ct)
    print(f"  {'ratio daemon / cyclictest':<44} {f(ratios['p50']):>9} {f(ratios['p99']):>9} "
          f"{f(ratios['max']):>9}")
    print(f"  cyclictest: {ct['samples']} wakes, min {ct['min']:.0f} avg {ct['avg']:.0f}, "
          f"late >= 1 ms {ct['late_ge_1ms']}, >= 5 ms {ct['late_ge_5ms']} "
          f"(histogram overflows >= {hist_us} us: {ct['overflows']})")
else:
    print(f"  cyclictest skipped: {env['CT_SKIP_REASON']}; no ratio")
row("whole-tick CPU time (read/replan/interp/pub)", daemon["tick_time_us"])
row("QP solve time", daemon["solve_us"])
row("IPC reference delivery (wake -> robot)", robot["reference_delivery_us"])
print(f"    (the fake robot runs as {env['ROBOT_POLICY'] or '?'} (ps cls rtprio): on a loaded "
      "machine its own wake-up dominates the delivery tail)")
row("IPC state -> reference loop latency", robot["ipc_latency_us"])
print(f"  overruns {daemon['overruns']}, ticks {daemon['ticks']} (the daemon's figures include "
      f"~2 s standing before and the stop after the walk), daemon exit: {daemon['exit']}")
print(f"  qp_failures {daemon['qp_failures']}, fallbacks {daemon['fallbacks']}, "
      f"ipc_errors {daemon['ipc_errors']}, steps {daemon['steps']}; fake robot: "
      f"violations {robot['violations']}, fallen {robot['fallen']}, "
      f"reference_gaps {robot['reference_gaps']}")
print(f"  rt_setup: {'; '.join(daemon['rt_setup'])}")
print(f"  observed: {env['CHRT_OUT'].replace(chr(10), ' / ')}")
print(f"  threads (tid cls rtprio comm): "
      f"{' | '.join(' '.join(l.split()) for l in env['THREADS_OUT'].splitlines())}")
print(f"  VmLck start {env['VMLCK_START'] or '?'}, end {env['VMLCK_END'] or '?'}; "
      f"RSS (ps) start {env['RSS_START']} KiB, end {env['RSS_END']} KiB "
      f"(min {f(result['observed']['rss_kib_min'])}, max {f(result['observed']['rss_kib_max'])} "
      f"over {len(samples)} samples)")
print(f"  machine: {machine['nproc']} CPUs, {machine['model']}, kernel {machine['kernel']}, "
      f"load average {machine['loadavg_start']} (start) / {machine['loadavg_end']} (end)")
print(f"  reproduce: {env['reproduce']}")
if env["CT_CMD_STR"]:
    print(f"    (runs: {env['CT_CMD_STR']} alongside the daemon)")
print(f"  wrote {out}/result.json")
EOF
