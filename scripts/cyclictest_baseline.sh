#!/usr/bin/env bash
# Wake-up latency baseline of this machine at the daemon's 5 ms period, measured by cyclictest.
#
# Runs `cyclictest -m -i 5000 -l $LOOPS -q -h 20000 -p $PRIO` (one SCHED_FIFO thread, memory
# locked, absolute clock_nanosleep like the daemon's loop) and prints min / p50 / p99 / max in
# µs, read from cyclictest's 1 µs histogram (percentiles are nearest-rank; samples beyond the
# 20 ms histogram count as overflows above every bin), the late wakes (>= 1 ms, >= 5 ms = a
# missed tick), and the command that reproduces the run.
#
#   LOOPS=6000 (30 s)   PRIO=80 (0 = SCHED_OTHER, no -p)   extra arguments go to cyclictest,
#   e.g. `scripts/cyclictest_baseline.sh -a 1` to pin to CPU 1.
#
# Prints numbers, gates nothing: never use it in CI as a pass/fail check. On a VM the tail is
# the host's (see the real-time notes); run it on the robot PC for numbers that mean something.
set -euo pipefail

LOOPS=${LOOPS:-6000}
PRIO=${PRIO:-80}
HIST_US=20000

if ! command -v cyclictest >/dev/null 2>&1; then
    if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null 2>&1; then
        echo "cyclictest not found; installing the Debian package rt-tests" >&2
        apt-get install -y -qq rt-tests >/dev/null 2>&1 ||
            { apt-get update -qq && apt-get install -y -qq rt-tests >/dev/null; }
    else
        echo "cyclictest not found. Install it with: sudo apt-get install rt-tests" >&2
        exit 1
    fi
fi

cmd=(cyclictest -m -i 5000 -l "$LOOPS" -q -h "$HIST_US")
if [[ $PRIO -ne 0 ]]; then
    cmd+=(-p "$PRIO")
fi
cmd+=("$@")

if [[ $(id -u) -ne 0 ]]; then
    echo "note: not root; -m and -p need CAP_IPC_LOCK / CAP_SYS_NICE or memlock / rtprio" \
        "limits (limits.conf), or run with sudo" >&2
fi

out=$(mktemp)
trap 'rm -f "$out"' EXIT
echo "running: ${cmd[*]}  (about $((LOOPS * 5 / 1000)) s)" >&2
"${cmd[@]}" >"$out"

awk -v hist_us="$HIST_US" '
    /^# Min Latencies:/ { min = $4 + 0 }
    /^# Avg Latencies:/ { avg = $4 + 0 }
    /^# Max Latencies:/ { max = $4 + 0 }
    /^# Histogram Overflows:/ { over = $4 + 0 }
    /^[0-9]+[ \t]+[0-9]+/ {
        us = $1 + 0; c = $2 + 0
        count[us] += c; n += c
        if (us >= 1000) late1 += c
        if (us >= 5000) late5 += c
    }
    function pct(p,    rank, seen, us) {
        rank = int(p * total / 100); if (rank < p * total / 100) rank++
        if (rank < 1) rank = 1
        seen = 0
        for (us = 0; us < hist_us; us++) {
            seen += count[us]
            if (seen >= rank) return us
        }
        return ">=" hist_us
    }
    END {
        total = n + over
        if (total == 0) { print "no samples parsed from cyclictest output" > "/dev/stderr"; exit 1 }
        printf "samples %d (overflows >= %d us: %d)\n", total, hist_us, over
        printf "latency us: min %d  p50 %s  p99 %s  max %d  (avg %d)\n", min, pct(50), pct(99), max, avg
        printf "late wakes: >= 1 ms %d, >= 5 ms %d\n", late1 + over, late5 + over
    }
' "$out"
echo "reproduce: ${cmd[*]}"
