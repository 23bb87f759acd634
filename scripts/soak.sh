#!/usr/bin/env bash
# Soak test of the whole system: `walkgen demo` (daemon, fake robot, scripted teleop on an
# iceoryx2 domain of their own) on a random scenario of SECONDS, while the resident memory of
# the daemon and of the fake robot is sampled.
#
#   scripts/soak.sh [SECONDS]        (default 600; at least 10)
#
# The scenario (OUT/scenario.toml) is drawn from SEED: after ~1 s of rest, a new command every
# 2-6 s (vx in [-0.1, 0.3] m/s, vy in [-0.1, 0.1] m/s, wz in [-0.3, 0.3] rad/s, sometimes zero
# so the robot stops and starts again), a zero command at least 4 s before the end, and a small
# push (|dv| <= 0.05 m/s, random direction) every 8-15 s, never within 1 s of a command change.
# VmRSS of the daemon and of the fake robot is read from /proc every ~1 s into OUT/rss.csv
# (t_s,daemon_rss_kb,fake_robot_rss_kb; t_s from the demo's start).
#
# At the end it prints a table: steps, fallen, violations, QP failures, overruns, reference gaps
# (missing_reference_ticks), tick lateness and tick time (with the daemon's rt_setup and the
# load average, which they depend on), and RSS of both processes after a 5 s
# warm-up and at the end of the scenario, with a verdict on growth (none if the end is within
# max(1 MiB, 2 %) of the warm-up value). The same figures go to OUT/soak.json; the demo's own
# files (summary.json, CSVs, plots, daemon.log, fake-robot.log, teleop.log) and its output
# (demo.log) are in OUT.
#
# Environment: SEED (default: the current time), OUT (default out/soak), CONFIG (default
# config/walkgen.toml), CARGO_TARGET_DIR (default ./target).
#
# Exits 0 if the demo succeeded, the robot did not fall and no RSS grew; 1 otherwise (2 on a
# usage error, 130 when interrupted). Ctrl-C stops the demo and its children.
set -euo pipefail

usage() {
    echo "usage: $0 [SECONDS]   (SECONDS: integer >= 10, default 600)" >&2
    exit 2
}

SECONDS_ARG=""
for arg in "$@"; do
    case $arg in
        -h | --help) usage ;;
        *)
            [[ -z $SECONDS_ARG && $arg =~ ^[1-9][0-9]*$ ]] || usage
            SECONDS_ARG=$arg
            ;;
    esac
done
DURATION=${SECONDS_ARG:-600}
((DURATION >= 10)) || usage

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$REPO"
CONFIG=${CONFIG:-config/walkgen.toml}
OUT=${OUT:-out/soak}
SEED=${SEED:-$(date +%s)}
[[ $SEED =~ ^[0-9]+$ ]] || { echo "soak: SEED must be a non-negative integer, got '$SEED'" >&2; exit 2; }
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$REPO/target}
# Plain logs (tracing-subscriber writes ANSI colours into files otherwise).
export NO_COLOR=1
WALKGEN=$CARGO_TARGET_DIR/release/walkgen
# Warm-up before the reference RSS sample, s.
WARMUP_S=5
# How long to wait for the demo's children to appear.
START_TIMEOUT_S=20
# How long the demo may run past SECONDS (start, settling, stop) before it is killed.
OVERTIME_S=120

reproduce="SEED=$SEED scripts/soak.sh $DURATION"
[[ $OUT != out/soak ]] && reproduce="OUT=$OUT $reproduce"
[[ $CONFIG != config/walkgen.toml ]] && reproduce="CONFIG=$CONFIG $reproduce"

log() { echo "soak: $*" >&2; }

# --- build -------------------------------------------------------------------------------
log "CARGO_TARGET_DIR=$CARGO_TARGET_DIR cargo build --release (a no-op when up to date)"
cargo build --release --quiet

mkdir -p "$OUT"
# The files of an earlier run (only those this script and the demo write).
for f in scenario.toml demo.log daemon.log fake-robot.log teleop.log rss.csv soak.json \
    summary.json daemon-report.json fake-robot-report.json trajectory.csv footsteps.csv \
    top_view.svg top_view.png speed.svg speed.png cop.svg cop.png; do
    rm -f "${OUT:?}/$f"
done

# --- random scenario ---------------------------------------------------------------------
log "seed $SEED (reproduce: $reproduce)"
python3 - "$SEED" "$DURATION" "$OUT/scenario.toml" <<'EOF'
import math, random, sys

seed, duration, path = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
rng = random.Random(seed)
STOP_BEFORE_END_S = 4.0    # the last (zero) command comes at least this long before the end
PUSH_CLEAR_S = 1.0         # no push within this of a command change

commands = [(0.0, 0.0, 0.0, 0.0)]  # rest first
t = round(rng.uniform(0.8, 1.2), 2)
stop_t = duration - STOP_BEFORE_END_S
previous_zero = True
while True:
    # Sometimes stop (never twice in a row); otherwise a random command, with each component
    # sometimes zero so that pure forward, sideways and turning walks all occur.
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
    # Move the push past any command change closer than PUSH_CLEAR_S.
    moved = True
    while moved:
        moved = False
        for c in changes:
            if abs(t - c) < PUSH_CLEAR_S:
                t = c + PUSH_CLEAR_S + rng.uniform(0.05, 0.5)
                moved = True
    if t > duration - 2.0:
        break
    magnitude = rng.uniform(0.02, 0.0495)
    angle = rng.uniform(0.0, 2.0 * math.pi)
    pushes.append((round(t, 2), round(magnitude * math.cos(angle), 4),
                   round(magnitude * math.sin(angle), 4)))
    t += rng.uniform(8.0, 15.0)

for t, _, _ in pushes:  # the rounding must not bring a push closer than allowed
    assert all(abs(t - c) >= PUSH_CLEAR_S - 1e-9 for c in changes), (t, changes)

with open(path, "w") as f:
    f.write(f"# Random soak scenario, seed {seed}: scripts/soak.sh (SEED={seed}).\n")
    f.write(f"duration_s = {duration:.1f}\n")
    for t, vx, vy, wz in commands:
        f.write(f"\n[[command]]\nt_s = {t:.2f}\nvx = {vx}\nvy = {vy}\nwz = {wz}\n")
    for t, dvx, dvy in pushes:
        f.write(f"\n[[push]]\nt_s = {t:.2f}\ndvx = {dvx}\ndvy = {dvy}\n")
stops = sum(1 for c in commands[1:] if c[1:] == (0.0, 0.0, 0.0))
print(f"soak: scenario {path}: {duration:.0f} s, {len(commands) - 1} command changes "
      f"({stops} of them stops), {len(pushes)} pushes, final stop at {commands[-1][0]:.2f} s",
      file=sys.stderr)
EOF

# --- the demo, its children, cleanup -------------------------------------------------------
DEMO_PID=""
DAEMON_PID=""
ROBOT_PID=""
TELEOP_PID=""

# argv[1] of a process (the walkgen subcommand), empty if it is gone.
subcommand_of() {
    { tr '\0' '\n' <"/proc/$1/cmdline" | sed -n 2p; } 2>/dev/null || true
}

# Kills a leftover child of the demo (SIGTERM, then SIGKILL); $1 = pid, $2 = subcommand.
kill_leftover() {
    local pid=$1 sub=$2 i
    [[ -n $pid && $(subcommand_of "$pid") == "$sub" ]] || return 0
    log "walkgen $sub (pid $pid) outlived the demo; stopping it"
    kill -TERM "$pid" 2>/dev/null || true
    for ((i = 0; i < 100; i++)); do
        [[ $(subcommand_of "$pid") == "$sub" ]] || return 0
        sleep 0.1
    done
    kill -KILL "$pid" 2>/dev/null || true
}

cleanup() {
    local rc=$? i
    trap - EXIT INT TERM HUP
    if [[ -n $DEMO_PID ]] && kill -0 "$DEMO_PID" 2>/dev/null; then
        # One SIGTERM: the demo stops its children and removes its shared memory.
        kill -TERM "$DEMO_PID" 2>/dev/null || true
        for ((i = 0; i < 200; i++)); do
            kill -0 "$DEMO_PID" 2>/dev/null || break
            sleep 0.1
        done
        if kill -0 "$DEMO_PID" 2>/dev/null; then
            log "the demo (pid $DEMO_PID) did not exit within 20 s of SIGTERM; killing it"
            kill -KILL "$DEMO_PID" 2>/dev/null || true
        fi
        wait "$DEMO_PID" 2>/dev/null || true
    fi
    kill_leftover "$TELEOP_PID" teleop
    kill_leftover "$DAEMON_PID" daemon
    kill_leftover "$ROBOT_PID" fake-robot
    if [[ -n $DEMO_PID ]]; then
        # Only left behind if the demo was killed; removing them is harmless otherwise.
        rm -f /dev/shm/walkgen_demo_"${DEMO_PID}"_* 2>/dev/null || true
        rm -rf "${TMPDIR:-/tmp}/walkgen_demo_${DEMO_PID}_root" 2>/dev/null || true
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'log "interrupted"; exit 130' INT TERM HUP

tail_log() {
    [[ -f $1 ]] || return 0
    echo "----- last lines of $1 -----" >&2
    tail -n 25 "$1" >&2 || true
    echo "-----" >&2
}

now() { echo "$EPOCHREALTIME"; }
# Seconds since $1 (both EPOCHREALTIME), one decimal.
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }

rss_of() {
    [[ -n $1 ]] || return 0
    awk '/^VmRSS:/ { print $2 }' "/proc/$1/status" 2>/dev/null || true
}

log "running $WALKGEN demo --config $CONFIG --scenario $OUT/scenario.toml --out $OUT"
T0=$(now)
LOAD_START=$(cut -d' ' -f1-3 /proc/loadavg)
# In a session of its own, so that a Ctrl-C on the terminal reaches only this script, which
# then sends the demo exactly one SIGTERM (a second signal makes walkgen exit at once, without
# stopping its children).
setsid "$WALKGEN" demo --config "$CONFIG" --scenario "$OUT/scenario.toml" --out "$OUT" \
    </dev/null >"$OUT/demo.log" 2>&1 &
DEMO_PID=$!
sleep 0.2
if kill -0 "$DEMO_PID" 2>/dev/null && [[ $(subcommand_of "$DEMO_PID") != demo ]]; then
    log "pid $DEMO_PID is not the demo (setsid forked?): $(tr '\0' ' ' <"/proc/$DEMO_PID/cmdline")"
    exit 1
fi

# Find the daemon and the fake robot among the demo's children.
deadline=$(($(date +%s) + START_TIMEOUT_S))
while [[ -z $DAEMON_PID || -z $ROBOT_PID ]]; do
    if ! kill -0 "$DEMO_PID" 2>/dev/null; then
        rc=0
        wait "$DEMO_PID" || rc=$?
        DEMO_PID=""
        log "the demo exited at start with status $rc"
        tail_log "$OUT/demo.log"
        tail_log "$OUT/daemon.log"
        tail_log "$OUT/fake-robot.log"
        exit 1
    fi
    for pid in $(pgrep -P "$DEMO_PID" || true); do
        case $(subcommand_of "$pid") in
            daemon) DAEMON_PID=$pid ;;
            fake-robot) ROBOT_PID=$pid ;;
        esac
    done
    if (($(date +%s) > deadline)); then
        log "no daemon and fake robot under the demo (pid $DEMO_PID) within ${START_TIMEOUT_S} s"
        tail_log "$OUT/demo.log"
        exit 1
    fi
    sleep 0.1
done
log "demo pid $DEMO_PID, daemon pid $DAEMON_PID, fake robot pid $ROBOT_PID"

# Sample RSS every second until the demo ends; remember when the teleop (the scenario) ran.
echo "t_s,daemon_rss_kb,fake_robot_rss_kb" >"$OUT/rss.csv"
T_TELEOP_START=""
T_TELEOP_END=""
last_progress=0
limit=$((DURATION + OVERTIME_S))
n=0
while kill -0 "$DEMO_PID" 2>/dev/null; do
    t=$(since "$T0")
    if [[ -z $TELEOP_PID ]]; then
        for pid in $(pgrep -P "$DEMO_PID" || true); do
            if [[ $(subcommand_of "$pid") == teleop ]]; then
                TELEOP_PID=$pid
                T_TELEOP_START=$t
            fi
        done
    elif [[ -z $T_TELEOP_END && $(subcommand_of "$TELEOP_PID") != teleop ]]; then
        T_TELEOP_END=$t
    fi
    d=$(rss_of "$DAEMON_PID")
    r=$(rss_of "$ROBOT_PID")
    echo "$t,$d,$r" >>"$OUT/rss.csv"
    secs=${t%.*}
    if ((secs >= last_progress + 10)); then
        last_progress=$((secs / 10 * 10))
        log "${secs}/${DURATION} s, daemon RSS ${d:-?} kB, fake robot RSS ${r:-?} kB"
    fi
    if ((secs > limit)); then
        log "the demo still runs ${OVERTIME_S} s past the scenario's ${DURATION} s; stopping it"
        tail_log "$OUT/demo.log"
        exit 1
    fi
    n=$((n + 1))
    # Next sample at T0 + n seconds (no drift from the time the sampling itself takes).
    sleep "$(awk -v t0="$T0" -v n="$n" -v now="$(now)" \
        'BEGIN { s = t0 + n - now; printf "%.3f", (s > 0.05 ? s : 0.05) }')"
done
LOAD_END=$(cut -d' ' -f1-3 /proc/loadavg)
DEMO_RC=0
wait "$DEMO_PID" || DEMO_RC=$?
DEMO_PID=""
[[ -z $T_TELEOP_END ]] && T_TELEOP_END=$(since "$T0")
if [[ $DEMO_RC -ne 0 ]]; then
    log "the demo failed with status $DEMO_RC"
    tail_log "$OUT/demo.log"
    tail_log "$OUT/daemon.log"
    tail_log "$OUT/fake-robot.log"
    tail_log "$OUT/teleop.log"
fi

# --- table and soak.json -----------------------------------------------------------------
export OUT DURATION SEED CONFIG reproduce DEMO_RC WARMUP_S T_TELEOP_START T_TELEOP_END \
    LOAD_START LOAD_END
set +e
python3 - <<'EOF'
import json, os, sys

env = os.environ
out = env["OUT"]
warmup_s = float(env["WARMUP_S"])
t_teleop_end = float(env["T_TELEOP_END"])
demo_rc = int(env["DEMO_RC"])

summary = None
try:
    with open(f"{out}/summary.json") as f:
        summary = json.load(f)
except (OSError, ValueError) as e:
    print(f"soak: no usable {out}/summary.json: {e}", file=sys.stderr)

rows = []
with open(f"{out}/rss.csv") as f:
    next(f)
    for line in f:
        t, d, r = line.strip().split(",")
        rows.append((float(t), int(d) if d else None, int(r) if r else None))


def series(col):
    return [(t, row[col]) for row in rows for t in [row[0]] if row[col] is not None]


def rss_figures(col):
    s = series(col)
    after = [(t, v) for t, v in s if t >= warmup_s]
    during = [(t, v) for t, v in after if t <= t_teleop_end]
    if not after:
        return None
    start_t, start = after[0]
    end_t, end = (during or after)[-1]
    slope = None
    pts = during or after
    if len(pts) >= 10 and pts[-1][0] > pts[0][0]:
        n = len(pts)
        mt = sum(t for t, _ in pts) / n
        mv = sum(v for _, v in pts) / n
        var = sum((t - mt) ** 2 for t, _ in pts)
        slope = sum((t - mt) * (v - mv) for t, v in pts) / var * 60.0
    tolerance = max(1024, 0.02 * start)
    return {
        "start_kb": start, "start_t_s": start_t,
        "end_kb": end, "end_t_s": end_t,
        "diff_kb": end - start,
        "min_kb": min(v for _, v in s), "max_kb": max(v for _, v in s),
        "trend_kb_per_min": None if slope is None else round(slope, 2),
        "tolerance_kb": round(tolerance),
        "grew": end - start > tolerance,
    }


rss = {"daemon": rss_figures(1), "fake_robot": rss_figures(2)}
grown = [name for name, v in rss.items() if v and v["grew"]]
missing = [name for name, v in rss.items() if v is None]
if grown:
    verdict = "; ".join(f"RSS grew by {rss[n]['diff_kb']} kB ({n.replace('_', ' ')}, "
                        f"tolerance {rss[n]['tolerance_kb']} kB)" for n in grown)
elif missing:
    verdict = f"RSS growth: unknown (no sample after the {warmup_s:.0f} s warm-up: " \
              f"{', '.join(missing)})"
else:
    verdict = "RSS growth: none"

s = summary or {}
def get(*keys):
    v = s
    for k in keys:
        if not isinstance(v, dict) or k not in v:
            return None
        v = v[k]
    return v

fallen = get("fallen")
failures = []
if demo_rc != 0:
    failures.append(f"the demo failed (status {demo_rc})")
if summary is None:
    failures.append("no summary.json")
if fallen:
    failures.append("the robot fell")
if grown:
    failures.append("RSS grew")
if missing:
    failures.append("no RSS sample after the warm-up")

result = {
    "seconds": int(env["DURATION"]),
    "seed": int(env["SEED"]),
    "config": env["CONFIG"],
    "scenario": f"{out}/scenario.toml",
    "reproduce": env["reproduce"],
    "demo_exit_status": demo_rc,
    # When the teleop (the scenario) ran, s from the demo's start.
    "scenario_ran_s": [float(env["T_TELEOP_START"]) if env["T_TELEOP_START"] else None,
                       t_teleop_end],
    "steps": get("steps"),
    "fallen": fallen,
    "violations": get("violations"),
    "pushes": get("pushes"),
    "qp_failures": get("qp_failures"),
    "fallbacks": get("fallbacks"),
    "overruns": get("overruns"),
    "missing_reference_ticks": get("missing_reference_ticks"),
    "tick_lateness_us": get("tick_lateness_us"),
    "tick_time_us": get("tick_time_us"),
    "ipc_latency_us": get("ipc_latency_us"),
    "min_cop_margin_m": get("min_cop_margin_m"),
    "rt_setup": get("rt_setup"),
    # The tick figures depend on what else runs on the machine.
    "machine": {"nproc": os.cpu_count(), "loadavg_start": env["LOAD_START"],
                "loadavg_end": env["LOAD_END"]},
    "rss_warmup_s": warmup_s,
    "rss": rss,
    "verdict": verdict,
    "ok": not failures,
    "failures": failures,
}
with open(f"{out}/soak.json", "w") as f:
    json.dump(result, f, indent=2)
    f.write("\n")


def fmt(v):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.0f}" if abs(v) >= 100 else f"{v:.1f}"
    return str(v)


def pct(key):
    p = result[key] or {}
    return " / ".join(fmt(p.get(k)) for k in ("p50", "p99", "max"))


def rss_row(label, v):
    if v is None:
        return f"  {label:<34} -"
    trend = "" if v["trend_kb_per_min"] is None else f", trend {v['trend_kb_per_min']:+.1f} kB/min"
    return (f"  {label:<34} {v['start_kb']} kB at {v['start_t_s']:.0f} s -> {v['end_kb']} kB at "
            f"{v['end_t_s']:.0f} s: {v['diff_kb']:+d} kB (max {v['max_kb']}{trend})")


print()
print(f"walkgen soak: {result['seconds']} s random commands and pushes, seed {result['seed']}")
print(f"  {'seconds':<34} {result['seconds']}")
print(f"  {'seed':<34} {result['seed']}")
print(f"  {'steps':<34} {fmt(result['steps'])}")
print(f"  {'pushes applied':<34} {fmt(result['pushes'])}")
print(f"  {'fallen':<34} {fmt(result['fallen'])}")
print(f"  {'violations':<34} {fmt(result['violations'])}")
print(f"  {'qp_failures (fallbacks)':<34} {fmt(result['qp_failures'])} ({fmt(result['fallbacks'])})")
print(f"  {'overruns':<34} {fmt(result['overruns'])}")
print(f"  {'reference gaps (missing ticks)':<34} {fmt(result['missing_reference_ticks'])}")
print(f"  {'tick lateness p50 / p99 / max':<34} {pct('tick_lateness_us')} us")
print(f"  {'tick time p50 / p99 / max':<34} {pct('tick_time_us')} us")
print(f"  {'rt_setup':<34} {'; '.join(result['rt_setup'] or []) or '-'}")
print(f"  {'machine':<34} {os.cpu_count()} CPUs, load average {env['LOAD_START']} (start) / "
      f"{env['LOAD_END']} (end)")
print(rss_row("daemon RSS (warm-up -> end)", rss["daemon"]))
print(rss_row("fake robot RSS (warm-up -> end)", rss["fake_robot"]))
print(f"  {verdict}")
print(f"  demo exit status {demo_rc}; {'OK' if not failures else 'FAILED: ' + ', '.join(failures)}")
print(f"  wrote {out}/soak.json, {out}/rss.csv (logs: {out}/*.log)")
print(f"  reproduce: {env['reproduce']}")
sys.exit(0 if not failures else 1)
EOF
status=$?
set -e
exit "$status"
