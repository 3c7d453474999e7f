"""Benchmark of the designs: Theorem 1 (design_hinf), eq. (23) P and Theorem 2 (design_mrac), uncached.

Measures, in fresh processes pinned to one core when possible, the wall time of
``design_hinf(grid=False)`` followed by ``design_mrac(design)`` for

* "before": the package at a given git revision (default: the commit this
  branch started from), checked out into a temporary worktree;
* "after, cvxpy": this tree, default backend;
* "after, direct": this tree, ``backend="direct"`` (LMIs compiled straight
  into Clarabel's matrices).

It also records γ∞, K and the largest eigenvalue of the printed LMI (15)
at the vertices evaluated from the design's physical X, Y and γ, and writes
everything to ``benchmarks/RESULTS_design.md``.

Usage::

    python benchmarks/bench_design.py [--before REV] [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

PROBE = r"""
import json, statistics, sys, time
import numpy as np
import crane_control as cc
from crane_control.linear import servo_matrices
backend = sys.argv[1]
repeat = int(sys.argv[2])
kw = {} if backend == "none" else {"backend": backend}
cc.design_hinf(grid=False, **kw)  # warm-up: imports, numba, solver start
times_h, times_m = [], []
for _ in range(repeat):
    t0 = time.perf_counter()
    d = cc.design_hinf(grid=False, **kw)
    t1 = time.perf_counter()
    m = cc.design_mrac(d, **kw)
    t2 = time.perf_counter()
    times_h.append(t1 - t0)
    times_m.append(t2 - t1)
# the printed LMI (15) at every vertex from the physical X, Y, gamma (matrices written out here)
p = d.params
dm = p.m_j - p.m_p
eig = []
for l, rho in d.vertices:
    A = np.zeros((5, 5)); A[0, 2] = A[1, 3] = 1.0
    A[2, 1] = -p.m_p * p.g / dm; A[3, 1] = -p.m_j * p.g / dm * rho; A[4, 0] = -1.0; A[4, 1] = l
    B = p.k_tj / dm * np.array([[0.0], [0.0], [1.0], [rho], [0.0]]); Be = B / p.k_tj
    X, Y, g = d.X, d.Y, d.gamma
    M = d.Cz @ X + d.Dz @ Y; nz = M.shape[0]; H = A @ X + B @ Y
    L = np.block([[H + H.T, Be, M.T], [Be.T, -np.eye(1), np.zeros((1, nz))],
                  [M, np.zeros((nz, 1)), -g**2 * np.eye(nz)]])
    eig.append(float(np.linalg.eigvalsh((L + L.T) / 2).max()))
print(json.dumps({"hinf": statistics.median(times_h), "mrac": statistics.median(times_m),
                  "total": statistics.median([a + b for a, b in zip(times_h, times_m)]),
                  "gamma": d.gamma, "K": d.K.ravel().tolist(), "vertex_max_eig": eig,
                  "mrac_ok": bool(m.certificate.ok)}))
"""


def _run(tree: Path, backend: str, repeat: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1", RAYON_NUM_THREADS="1")
    cmd = [sys.executable, "-c", PROBE, backend, str(repeat)]
    if hasattr(os, "sched_setaffinity") and subprocess.run(["which", "taskset"], capture_output=True).returncode == 0:
        cmd = ["taskset", "-c", "0"] + cmd
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd=tempfile.gettempdir())
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="b72805b", help="git revision measured as 'before'")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        before_tree = Path(tmp) / "before"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(before_tree), args.before],
                       check=True, capture_output=True)
        try:
            rows = {"before (" + args.before + ")": _run(before_tree, "none", args.repeat)}
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(before_tree)],
                           check=False, capture_output=True)
    rows["after, backend='cvxpy' (default)"] = _run(ROOT, "cvxpy", args.repeat)
    rows["after, backend='direct'"] = _run(ROOT, "direct", args.repeat)
    ref = next(iter(rows.values()))["K"]
    lines = [
        "## Designs: Theorem 1 + eq. (23) P + Theorem 2, uncached",
        "",
        f"Machine: {platform.machine()}, {platform.processor() or platform.platform()}, "
        f"Python {platform.python_version()}, one core (taskset -c 0, single-threaded BLAS); "
        f"median of {args.repeat} runs after one warm-up, shared machine (other jobs running).",
        f"Command: `python benchmarks/bench_design.py --before {args.before} --repeat {args.repeat}`",
        "",
        "| code | design_hinf [s] | design_mrac [s] | total [s] | γ∞ | max rel. K change | "
        "max eig of printed LMI (15) at the vertices |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        dk = max(abs(a / b - 1) for a, b in zip(r["K"], ref, strict=True))
        lines.append(f"| {name} | {r['hinf']:.3f} | {r['mrac']:.3f} | {r['total']:.3f} | {r['gamma']:.8g} | "
                     f"{dk:.1e} | {max(r['vertex_max_eig']):+.2e} |")
    lines += ["", "K (before): [" + ", ".join(f"{v:.6f}" for v in ref) + "]", ""]
    (HERE / "RESULTS_design.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
