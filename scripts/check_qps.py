#!/usr/bin/env python3
"""Checks walkgen's QP solutions with an independent solver: every QP that
`walkgen sim --export-qps DIR` wrote into DIR/qps.jsonl (docs/formats.md, "QP export") is
solved again with DAQP, and our point is compared with DAQP's; our KKT certificate is
recomputed here from the exported data, with numpy, as docs/formats.md defines it.

Usage:
    python3 -m pip install daqp==0.11.0 numpy
    walkgen sim --scenario scenarios/thesis-2.3.1.toml --out out/thesis --export-qps out/qps
    python3 scripts/check_qps.py out/qps [--tolerance 1e-6]

Prints one line per check and, last, one JSON object with the worst values:
  qps, solved (QPs our solver solved), daqp_failures, worst_x_relative
  (max |x - x_daqp| / max(1, |x_daqp|), infinity norms), worst_objective_relative,
  active_set_mismatches (QPs where DAQP's non-zero multipliers are not among our active rows),
  and worst_certificate (the four residuals, recomputed).
Exits with status 1 when a QP DAQP solves differs from ours by more than the tolerance or a
recomputed certificate exceeds 1e-9, 2 on a usage or import error.
"""
import argparse
import json
import pathlib
import sys

try:
    import numpy as np
    import daqp
except ImportError as e:  # pragma: no cover - depends on the machine
    print(f"check_qps: {e}; install with `python3 -m pip install daqp==0.11.0 numpy`",
          file=sys.stderr)
    sys.exit(2)

CERTIFIED = 1e-9


def relative(numerator, scale):
    return 0.0 if numerator == 0.0 else numerator / scale


def certificate(H, f, A, b, x, lam):
    """The scale-free KKT residuals of docs/formats.md ("certificate")."""
    x_norm = np.max(np.abs(x), initial=0.0)
    h_norm = np.max(np.sum(np.abs(H), axis=1), initial=0.0)
    q_norm = np.max(np.abs(f), initial=0.0)
    residual = H @ x + f + A.T @ lam
    mult_norm = np.max(np.abs(A).T @ np.abs(lam), initial=0.0)
    g = h_norm * x_norm + q_norm + mult_norm
    s = A @ x - b
    a_norm = np.sum(np.abs(A), axis=1)
    row_scale = a_norm * x_norm + np.abs(b)
    e = h_norm * x_norm ** 2 + q_norm * x_norm + np.sum(np.abs(lam) * row_scale)
    primal = max((relative(max(si, 0.0), ri) for si, ri in zip(s, row_scale)), default=0.0)
    return {
        "stationarity": relative(np.max(np.abs(residual), initial=0.0), g),
        "primal_infeasibility": primal,
        "complementarity": relative(np.max(np.abs(lam * s), initial=0.0), e),
        "negative_multiplier": relative(np.max(np.maximum(-lam, 0.0) * a_norm, initial=0.0), g),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=pathlib.Path)
    parser.add_argument("--tolerance", type=float, default=1e-6)
    args = parser.parse_args()
    path = args.folder / "qps.jsonl"
    if not path.is_file():
        print(f"check_qps: no {path}", file=sys.stderr)
        sys.exit(2)
    worst = {"qps": 0, "solved": 0, "daqp_failures": 0, "worst_x_relative": 0.0,
             "worst_objective_relative": 0.0, "active_set_mismatches": 0,
             "worst_certificate": {}}
    bad = []
    with path.open() as lines:
        for line in lines:
            qp = json.loads(line)
            worst["qps"] += 1
            if "x" not in qp:
                continue
            worst["solved"] += 1
            n, m = qp["n"], qp["m"]
            H = np.array(qp["H_colmajor"], dtype=np.float64).reshape((n, n), order="F")
            f = np.array(qp["f"], dtype=np.float64)
            A = np.array(qp["A_rowmajor"], dtype=np.float64).reshape((m, n))
            b = np.array(qp["b"], dtype=np.float64)
            x = np.array(qp["x"], dtype=np.float64)
            if "multipliers" in qp:
                lam = np.array(qp["multipliers"], dtype=np.float64)
                c = certificate(H, f, A, b, x, lam)
                for key, value in c.items():
                    worst["worst_certificate"][key] = max(worst["worst_certificate"].get(key, 0.0),
                                                          value)
                if max(c.values()) > CERTIFIED:
                    bad.append(f"QP {qp['index']}: certificate {c}")
            x_ref, f_ref, exitflag, info = daqp.solve(
                H, f, A, b, np.full(m, -1e30), np.zeros(m, dtype=np.int32), primal_tol=1e-10)
            if exitflag < 1:
                worst["daqp_failures"] += 1
                print(f"QP {qp['index']}: DAQP exit flag {exitflag}", file=sys.stderr)
                continue
            dx = np.max(np.abs(x - x_ref)) / max(1.0, np.max(np.abs(x_ref)))
            objective = 0.5 * x @ H @ x + f @ x
            df = abs(objective - f_ref) / max(1.0, abs(f_ref))
            worst["worst_x_relative"] = max(worst["worst_x_relative"], float(dx))
            worst["worst_objective_relative"] = max(worst["worst_objective_relative"], float(df))
            if dx > args.tolerance:
                bad.append(f"QP {qp['index']}: x differs from DAQP's by {dx:.3e} (relative)")
            # (an interior-point solution, Clarabel's or a fallback's, has no active set)
            if qp["solver"] == "active-set" and not qp["fell_back"]:
                theirs = set(np.flatnonzero(info["lam"] > 0.0).tolist())
                if not theirs <= set(qp["active"]):
                    worst["active_set_mismatches"] += 1
    print(f"{path}: {worst['qps']} QPs, {worst['solved']} solved, "
          f"DAQP failed {worst['daqp_failures']}, worst x {worst['worst_x_relative']:.3e}, "
          f"objective {worst['worst_objective_relative']:.3e} (relative)")
    for line in bad[:20]:
        print(line, file=sys.stderr)
    print(json.dumps(worst))
    sys.exit(1 if bad or worst["solved"] == 0 else 0)


if __name__ == "__main__":
    main()
