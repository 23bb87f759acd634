#!/usr/bin/env python3
"""DAQP's own solve time on the QP sequences walkgen's LMPC produces: the external reference
for the active-set solver (issue: warm-started active-set QP solver).

Usage:
    WALKGEN_EXPORT_QPS=out/qps cargo bench --bench qp_replan   # writes out/qps/*.jsonl
    pip install daqp==0.11.0 numpy
    python3 scripts/daqp_reference.py out/qps

Each .jsonl line is one QP (n, m, H_colmajor, f, A_rowmajor, b) of: minimize 1/2 x'Hx + f'x
subject to A x <= b. DAQP is called cold on each (its Python API has no warm start), and its
internal `solve_time` is reported (p50 / p99 / max, microseconds) with its iteration count,
then its `solve_time + setup_time` (p50 / p99): the setup (the factor of H, the rows of A in
its metric, their normalization) is not in `solve_time`, while walkgen's cold time includes
everything but the factorization of a Hessian its cache has seen.

Cold solves against DAQP in one run (issue 14, item 3):
    cargo bench --bench qp_replan --no-run        # prints the bench binary's path
    python3 scripts/daqp_reference.py --against target/release/deps/qp_replan-HASH \
        [--against ANOTHER_BUILD ...] [--rounds 4] out/qps

alternates, ROUNDS times, each binary's cold active-set solves (`qp_replan cold`: the thesis and
rotation tick sequences, 3 passes each, as the LMPC writes them and in jrl-walkgen's form with
every variable bounded by +-1e8) and DAQP cold on the same QPs (the first round exports them;
in the bounded form DAQP gets the +-1e8 as its simple bounds, its fastest form). Each round
prints both p50 / p99 / max (microseconds; DAQP's internal `solve_time`) and the ratios, then
the median ratio over the rounds; rounds 2, 4, ... start with DAQP.
"""
import argparse
import json
import math
import os
import pathlib
import statistics
import subprocess
import sys

try:
    import numpy as np
    import daqp
except ImportError as e:  # pragma: no cover - depends on the machine
    sys.exit(f"daqp_reference: {e}; install with `pip install daqp==0.11.0 numpy`")


def quantile(values, p):
    v = sorted(values)
    rank = min(max(math.ceil(p * len(v)), 1), len(v))
    return v[rank - 1]


def load(path):
    """The QPs of a .jsonl file as (H, f, A, b) numpy arrays."""
    problems = []
    for line in path.read_text().splitlines():
        qp = json.loads(line)
        n, m = qp["n"], qp["m"]
        H = np.array(qp["H_colmajor"], dtype=np.float64).reshape((n, n), order="F")
        f = np.array(qp["f"], dtype=np.float64)
        A = np.array(qp["A_rowmajor"], dtype=np.float64).reshape((m, n))
        b = np.array(qp["b"], dtype=np.float64)
        problems.append((H, f, A, b))
    return problems


def run_daqp(problems, bound=None):
    """DAQP cold on each QP: (solve_time us, solve_time + setup_time us, iterations, fails).
    With `bound`, every variable also gets -bound <= x_j <= bound, as DAQP's simple bounds."""
    times, totals, iters, fails = [], [], [], 0
    for H, f, A, b in problems:
        m, n = A.shape
        upper, lower = b, np.full(m, -1e30)
        if bound is not None:
            upper = np.concatenate([np.full(n, bound), b])
            lower = np.concatenate([np.full(n, -bound), lower])
        sense = np.zeros(len(upper), dtype=np.int32)
        x, fval, exitflag, info = daqp.solve(H, f, A, upper, lower, sense)
        if exitflag < 1:
            fails += 1
            continue
        times.append(info["solve_time"] * 1e6)
        totals.append((info["solve_time"] + info["setup_time"]) * 1e6)
        iters.append(info["iterations"])
    return times, totals, iters, fails


def reference(folder):
    files = sorted(folder.glob("*.jsonl"))
    if not files:
        sys.exit(f"daqp_reference: no .jsonl files in {folder}")
    print("# DAQP", getattr(daqp, "__version__", "0.11.0"), "cold, internal solve_time, microseconds")
    print(
        f"{'sequence':<28} {'QPs':>6} {'fail':>5} {'p50_us':>9} {'p99_us':>9} {'max_us':>9} {'iter':>7}"
        f" {'+setup_p50':>11} {'+setup_p99':>11}"
    )
    for path in files:
        times, totals, iters, fails = run_daqp(load(path))
        if not times:
            print(f"{path.stem:<28} {0:>6} {fails:>5}")
            continue
        print(
            f"{path.stem:<28} {len(times) + fails:>6} {fails:>5} {quantile(times, 0.5):>9.1f} "
            f"{quantile(times, 0.99):>9.1f} {max(times):>9.1f} {sum(iters) / len(iters):>7.1f}"
            f" {quantile(totals, 0.5):>11.1f} {quantile(totals, 0.99):>11.1f}"
        )


BOUNDED = "-bounds1e8"


def run_bench(binary, folder, export):
    """The bench's `cold` lines: {sequence: (QPs, fails, p50, p99, max, iterations)}."""
    env = dict(os.environ)
    env.pop("WALKGEN_EXPORT_QPS", None)
    if export:
        env["WALKGEN_EXPORT_QPS"] = str(folder)
    out = subprocess.run(
        [binary, "cold"], env=env, check=True, capture_output=True, text=True
    ).stdout
    rows = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 8 and parts[0] == "cold":
            qps, fails = int(parts[2]), int(parts[3])
            rows[parts[1]] = (qps, fails, *map(float, parts[4:]))
    if not rows:
        sys.exit(f"daqp_reference: no `cold` lines from {binary}:\n{out}")
    return rows


def against(binaries, folder, rounds):
    print("# cold solves, walkgen active set (`qp_replan cold`) against DAQP",
          getattr(daqp, "__version__", "0.11.0"), "cold `solve_time`, same QPs, same run")
    command = " ".join(f"--against {b}" for b in binaries)
    print(f"# command: python3 scripts/daqp_reference.py {command} --rounds {rounds} {folder}")
    for k, b in enumerate(binaries):
        print(f"# binary {k}: {b}")
    print(f"# load average at start: {os.getloadavg()}")
    print(
        f"{'round':>5} {'bin':>3} {'sequence':<30} {'QPs':>5} {'walkgen p50/p99/max':>22} "
        f"{'DAQP p50/p99/max':>22} {'p50 ratio':>9} {'p99 ratio':>9}"
    )
    ratios = {}
    problems = None
    for r in range(rounds):
        daqp_rows, ours = {}, []

        def daqp_round(names):
            for name in names:
                plain = name[: -len(BOUNDED)] if name.endswith(BOUNDED) else name
                times, _, _, fails = run_daqp(
                    problems[plain], 1e8 if name.endswith(BOUNDED) else None
                )
                daqp_rows[name] = (fails, quantile(times, 0.5), quantile(times, 0.99), max(times))

        if r == 0:
            first = run_bench(binaries[0], folder, export=True)
            problems = {n: load(folder / f"{n}.jsonl") for n in first if not n.endswith(BOUNDED)}
            ours = [first] + [run_bench(b, folder, export=False) for b in binaries[1:]]
            daqp_round(first)
        elif r % 2 == 1:
            daqp_round(problems_names)
            ours = [run_bench(b, folder, export=False) for b in binaries]
        else:
            ours = [run_bench(b, folder, export=False) for b in binaries]
            daqp_round(problems_names)
        problems_names = list(ours[0])
        for k, rows in enumerate(ours):
            for name, (qps, fails, p50, p99, mx, _) in rows.items():
                dfails, d50, d99, dmx = daqp_rows[name]
                ratios.setdefault((k, name), []).append((p50 / d50, p99 / d99))
                print(
                    f"{r + 1:>5} {k:>3} {name:<30} {qps:>5} {f'{p50:.1f} / {p99:.1f} / {mx:.0f}':>22} "
                    f"{f'{d50:.1f} / {d99:.1f} / {dmx:.0f}':>22} {p50 / d50:>9.2f} {p99 / d99:>9.2f}"
                    + (f"  (fails: walkgen {fails}, DAQP {dfails})" if fails or dfails else "")
                )
    print(f"# load average at end: {os.getloadavg()}")
    for (k, name), rs in ratios.items():
        print(
            f"median over {rounds} rounds, binary {k}, {name}: walkgen / DAQP p50 "
            f"{statistics.median(r[0] for r in rs):.2f}, p99 {statistics.median(r[1] for r in rs):.2f}"
        )


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=pathlib.Path, help="the .jsonl QP sequences")
    parser.add_argument(
        "--against", metavar="BENCH_BIN", action="append",
        help="a qp_replan bench binary (repeat to compare builds in the same rounds)",
    )
    parser.add_argument("--rounds", type=int, default=4, help="rounds with --against (default 4)")
    args = parser.parse_args()
    if args.rounds < 1:
        sys.exit(f"daqp_reference: --rounds must be at least 1, got {args.rounds}")
    if args.against:
        args.folder.mkdir(parents=True, exist_ok=True)
        against(args.against, args.folder, args.rounds)
    else:
        reference(args.folder)


if __name__ == "__main__":
    main()
