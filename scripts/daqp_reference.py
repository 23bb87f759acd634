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
"""
import json
import math
import pathlib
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


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    folder = pathlib.Path(sys.argv[1])
    files = sorted(folder.glob("*.jsonl"))
    if not files:
        sys.exit(f"daqp_reference: no .jsonl files in {folder}")
    print("# DAQP", getattr(daqp, "__version__", "0.11.0"), "cold, internal solve_time, microseconds")
    print(
        f"{'sequence':<28} {'QPs':>6} {'fail':>5} {'p50_us':>9} {'p99_us':>9} {'max_us':>9} {'iter':>7}"
        f" {'+setup_p50':>11} {'+setup_p99':>11}"
    )
    for path in files:
        times, totals, iters, fails = [], [], [], 0
        for line in path.read_text().splitlines():
            qp = json.loads(line)
            n, m = qp["n"], qp["m"]
            H = np.array(qp["H_colmajor"], dtype=np.float64).reshape((n, n), order="F")
            f = np.array(qp["f"], dtype=np.float64)
            A = np.array(qp["A_rowmajor"], dtype=np.float64).reshape((m, n))
            b = np.array(qp["b"], dtype=np.float64)
            blower = np.full(m, -1e30)
            sense = np.zeros(m, dtype=np.int32)
            x, fval, exitflag, info = daqp.solve(H, f, A, b, blower, sense)
            if exitflag < 1:
                fails += 1
                continue
            times.append(info["solve_time"] * 1e6)
            totals.append((info["solve_time"] + info["setup_time"]) * 1e6)
            iters.append(info["iterations"])
        if not times:
            print(f"{path.stem:<28} {0:>6} {fails:>5}")
            continue
        print(
            f"{path.stem:<28} {len(times) + fails:>6} {fails:>5} {quantile(times, 0.5):>9.1f} "
            f"{quantile(times, 0.99):>9.1f} {max(times):>9.1f} {sum(iters) / len(iters):>7.1f}"
            f" {quantile(totals, 0.5):>11.1f} {quantile(totals, 0.99):>11.1f}"
        )


if __name__ == "__main__":
    main()
