"""Benchmark of the designs, uncached: Theorem 1 + eq. (23) P + Theorem 2, design_lpv, the scheduled MRAC.

Measures, in fresh processes pinned to one core (``taskset -c 0``, single-threaded BLAS), the wall time
(and the process CPU time) of

* ``design_hinf(grid=False)`` followed by ``design_mrac(design)``;
* ``design_lpv()`` with its certificate (``certify_lpv``);
* the scheduled MRAC design as ``methods.scheduled_mrac_design`` makes it: ``design_lpv(crane, l_range)``
  (certificate included) then ``design_scheduled_mrac(lpv, crane)``;

for

* "before": the package at a given git revision (``--before``), checked out into a temporary
  worktree, with its defaults;
* "after, default": this tree with its default (``backend="auto"``: the LMIs compiled straight into
  Clarabel's matrices);
* "after, backend='cvxpy'": this tree through cvxpy (the reference the fast path is pinned to).

In the same runs it measures the floor: the time Clarabel itself spends (constructor, i.e. its setup,
plus ``solve``) on the problems of the design, read by wrapping ``clarabel.DefaultSolver``; and the
default ``design_hinf()`` (with its 200-point ``control.linfnorm`` grid check) + ``design_mrac``.
It also records γ∞, K and the largest eigenvalue of the printed LMI (15) at the vertices evaluated from
the design's physical X, Y and γ, and writes everything to ``benchmarks/RESULTS_design.md``.

Usage::

    python benchmarks/bench_design.py [--before REV] [--repeat N] [--rounds R] [--lpv-repeat M]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from machine_info import describe, load_average

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

PROBE = r"""
import json, sys, time
import clarabel
import numpy as np
_orig = clarabel.DefaultSolver
calls = []
class _Timed:
    def __init__(self, *args):
        t, c = time.perf_counter(), time.process_time()
        self._s = _orig(*args)
        self._setup, self._setup_cpu = time.perf_counter() - t, time.process_time() - c
        self._rows = args[2].shape[0]
    def solve(self):
        t, c = time.perf_counter(), time.process_time()
        sol = self._s.solve()
        dt, dc = time.perf_counter() - t, time.process_time() - c
        calls.append({"rows": self._rows, "status": str(sol.status), "setup": self._setup, "solve": dt,
                      "cpu": self._setup_cpu + dc, "iterations": int(sol.iterations)})
        return sol
def _floor_cpu():
    return sum(c["cpu"] for c in calls if c["status"] == "Solved")
clarabel.DefaultSolver = _Timed
import crane_control as cc
backend = sys.argv[1]
repeat = int(sys.argv[2])
kw = {} if backend == "none" else {"backend": backend}
cc.design_mrac(cc.design_hinf(grid=False, **kw), **kw)  # warm-up: imports, numba, solver start
times_h, times_m, floor, wasted, ncalls, cpu, floor_cpu = [], [], [], [], [], [], []
for _ in range(repeat):
    calls.clear()
    c0 = time.process_time()
    t0 = time.perf_counter()
    d = cc.design_hinf(grid=False, **kw)
    t1 = time.perf_counter()
    m = cc.design_mrac(d, **kw)
    t2 = time.perf_counter()
    cpu.append(time.process_time() - c0)
    times_h.append(t1 - t0)
    times_m.append(t2 - t1)
    floor.append(sum(c["setup"] + c["solve"] for c in calls if c["status"] == "Solved"))
    floor_cpu.append(_floor_cpu())
    wasted.append(sum(c["setup"] + c["solve"] for c in calls if c["status"] != "Solved"))
    ncalls.append(len(calls))
last_calls = list(calls)
times_g = []
for _ in range(repeat):
    t0 = time.perf_counter()
    cc.design_mrac(cc.design_hinf(**kw), **kw)  # the default 200-point grid check included
    times_g.append(time.perf_counter() - t0)
# the printed LMI (15) at every vertex from the physical X, Y, gamma (matrices written out here)
p = d.crane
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
# design_lpv with its certificate, and the scheduled MRAC design (as methods.scheduled_mrac_design)
from crane_control import lpv as _lpv
from crane_control import scheduled_mrac as _sm
lrep = int(sys.argv[3])
lkw = {} if backend == "none" else {"backend": backend}
crane, l_range = cc.CraneParameters(), (0.1, 0.7)
_lpv.design_lpv(crane, l_range, **lkw)  # warm-up
lpv_t, lpv_cpu, lpv_floor, sm_t, sm_cpu, sm_floor = [], [], [], [], [], []
lpv_floor_cpu, sm_floor_cpu = [], []
for _ in range(lrep):
    calls.clear()
    t0, c0 = time.perf_counter(), time.process_time()
    ld = _lpv.design_lpv(crane, l_range, **lkw)
    lpv_t.append(time.perf_counter() - t0); lpv_cpu.append(time.process_time() - c0)
    lpv_floor.append(sum(c["setup"] + c["solve"] for c in calls if c["status"] == "Solved"))
    lpv_floor_cpu.append(_floor_cpu())
    lpv_calls = list(calls)
    calls.clear()
    t0, c0 = time.perf_counter(), time.process_time()
    sd = _sm.design_scheduled_mrac(_lpv.design_lpv(crane, l_range, **lkw), crane, **lkw)
    sm_t.append(time.perf_counter() - t0); sm_cpu.append(time.process_time() - c0)
    sm_floor.append(sum(c["setup"] + c["solve"] for c in calls if c["status"] == "Solved"))
    sm_floor_cpu.append(_floor_cpu())
lgrid = np.linspace(*l_range, 15)
print(json.dumps({"hinf": times_h, "mrac": times_m, "floor": floor, "wasted": wasted, "calls": last_calls,
                  "cpu": cpu, "floor_cpu": floor_cpu, "lpv_floor_cpu": lpv_floor_cpu, "sm_floor_cpu": sm_floor_cpu,
                  "lpv": lpv_t, "lpv_cpu": lpv_cpu, "lpv_floor": lpv_floor, "lpv_calls": lpv_calls,
                  "lpv_gamma": ld.certificate.gamma, "lpv_h2": ld.h2_bound,
                  "lpv_K": [ld.K(l).ravel().tolist() for l in lgrid],
                  "sm": sm_t, "sm_cpu": sm_cpu, "sm_floor": sm_floor, "sm_decay_sos": sd.certificate.decay_sos,
                  "sm_decay": sd.certificate.decay,
                  "with_grid": times_g, "gamma": d.gamma, "K": d.K.ravel().tolist(),
                  "vertex_max_eig": eig, "mrac_ok": bool(m.certificate.check().passed),
                  "lmi_margin": float(m.certificate.lmi_margin), "P": np.asarray(m.P).ravel().tolist(),
                  "cert_text": str(m.certificate)}))
"""


#: Measured once by profiling the stored Clarabel problems (not by this script); appended to the results.
NOTES = """### Where Clarabel's time goes (profiled separately on this machine, default crane)

| problem | variables | cones | rows | iterations | Clarabel CPU |
|---|---|---|---|---|---|
| Theorem 1: 4 vertices × (bounded-real 10×10, decay 5×5, cone 10×10, speed 10×10), X ⪰ εI | 21 | 1 nonneg, 17 PSD (5 of 5×5, 12 of 10×10) | 736 | 20 | 43–47 ms (≈ 2.2 ms an iteration) |
| eq. (23) P | 16 | 6 PSD 5×5 | 90 | 15 | ≈ 3 ms |
| Theorem 2 vertex LMI, before (X̂ free, 32 vertices) | 37 | 34 PSD 8×8 | 1224 | 10 | 45–55 ms (≈ 5 ms an iteration) |
| Theorem 2 vertex LMI, after (sign symmetry: X̂ = blkdiag(X̂11, diag), 4 vertices) | 19 | 6 nonneg, 2 PSD 5×5, 4 PSD 8×8 | 180 | 11 | 6–7 ms |
| design_lpv synthesis (Gram/SOS) | 986 | zero 435; PSD 4 of 15×15, 4 of 10×10, 18×18, 9×9 | 1351 | 21 | 0.30–0.35 s |
| certify_lpv of the scheduled gain | 1100 | zero 450; nonneg 3; PSD 2 of 27×27, 2 of 18×18 | 1551 | 17 | 0.35–0.42 s |

`perf record` over 40 solves of each stored problem: QDLDL's factorisation takes 21–31 % of the process,
its triangular solves 10–11 % and the KKT matrix–vector products 9–13 % (both from iterative refinement),
the PSD cone scalings 2–3 %: an iteration costs the LDL factorisation of the KKT matrix with the dense
Hessian block of every PSD cone. The direct compilation gives Clarabel the same problem as cvxpy (Theorem 1,
eq. (23) and Theorem 2: the same matrices bit for bit; the LPV problems: the same sizes and nonzeros, in
another variable order), so Clarabel's time is the floor of each path.

Clarabel settings measured on the stored problems (CPU time, best of 5–9; change of the solution against the
default):

- Theorem 1: `presolve_enable=False`, `max_threads=1`: identical iterates, no gain. `direct_solve_method="faer"`:
  K moves 5e-8, no gain. `iterative_refinement_enable=False`: 35 % faster but K moves 3.2e-6 (> 1e-6,
  rejected); refinement tolerances 1e-10: K moves 6.5e-5 (rejected); `equilibrate_enable=False`: the solution
  moves 3e-5 (rejected; it is the third attempt of the retry chain). The optimum is flat: any last-bit change
  of the data moves K by 1e-6–1e-4, so no reformulation of Theorem 1 (which would change its data) was made.
- Theorem 2 (reduced): `chordal_decomposition_enable=False`, `presolve_enable=False`, faer: no gain;
  equilibration off moves X by 5e-2.
- LPV: faer, chordal decomposition off: no gain beyond the noise; iterative refinement off halves the time
  but moves the solution by 1e-2 (rejected).

Theorem 2's reduction is exact: with `D = blkdiag(I_5, S)`, `S = diag(±1, ±1, ±1)`, `D Ā(θ, φ) D = Ā(θ, Sφ)`,
so the block-diagonal average of any feasible X̂ is feasible with the same margin, and for it the
inequalities at `Sφ` are congruent to the one at `φ`. The margin agrees with the full problem to the solver's
tolerance (test `test_theorem2_symmetry_reduction_keeps_the_margin`), the returned X is re-checked with NumPy
at all 32 θ × Φ vertices, K and P do not change; of the printed certificate only cond(X) moves (6.21e+05 →
6.2e+05).
"""  # noqa: E501


def _pinned() -> list[str]:
    if hasattr(os, "sched_setaffinity") and subprocess.run(["which", "taskset"], capture_output=True).returncode == 0:
        return ["taskset", "-c", "0"]
    return []


def _run(tree: Path, backend: str, repeat: int, lpv_repeat: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1", RAYON_NUM_THREADS="1")
    cmd = _pinned() + [sys.executable, "-c", PROBE, backend, str(repeat), str(lpv_repeat)]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd=tempfile.gettempdir())
    return json.loads(out.stdout.strip().splitlines()[-1])


def _merge(runs: list[dict]) -> dict:
    """Pool the timings of several processes of one configuration; medians and minima."""
    r = dict(runs[-1])
    timed = ("cpu", "floor_cpu", "lpv", "lpv_cpu", "lpv_floor", "lpv_floor_cpu", "sm", "sm_cpu", "sm_floor",
             "sm_floor_cpu")
    keys = ("hinf", "mrac", "floor", "wasted", "with_grid") + timed
    for key in keys:
        r[key] = [v for run in runs for v in run[key]]
    total = [a + b for a, b in zip(r["hinf"], r["mrac"], strict=True)]
    med = statistics.median
    out = {**r, "hinf": med(r["hinf"]), "mrac": med(r["mrac"]), "total": med(total), "total_min": min(total),
           "floor": med(r["floor"]), "floor_min": min(r["floor"]), "wasted": med(r["wasted"]),
           "with_grid": med(r["with_grid"]), "n": len(total)}
    for key in timed:
        out[key] = med(r[key])
        out[key + "_min"] = min(r[key])
    out["lpv_n"] = len(r["lpv"])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="d235b8d", help="git revision measured as 'before'")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per process")
    ap.add_argument("--rounds", type=int, default=3, help="processes per configuration, interleaved")
    ap.add_argument("--lpv-repeat", type=int, default=2, help="timed design_lpv / scheduled MRAC runs per process")
    args = ap.parse_args()
    load0 = load_average()
    names = [f"before ({args.before}), its default", "after, default (backend='auto': direct)",
             "after, backend='cvxpy'"]
    runs: dict[str, list[dict]] = {n: [] for n in names}
    with tempfile.TemporaryDirectory() as tmp:
        before_tree = Path(tmp) / "before"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(before_tree), args.before],
                       check=True, capture_output=True)
        try:
            # rounds interleave the configurations so that a change of the machine's load hits all alike
            for _ in range(args.rounds):
                runs[names[0]].append(_run(before_tree, "none", args.repeat, args.lpv_repeat))
                runs[names[1]].append(_run(ROOT, "none", args.repeat, args.lpv_repeat))
                runs[names[2]].append(_run(ROOT, "cvxpy", args.repeat, args.lpv_repeat))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(before_tree)],
                           check=False, capture_output=True)
    rows = {n: _merge(runs[n]) for n in names}
    load1 = load_average()
    ref = next(iter(rows.values()))
    target = 0.1
    fast = rows["after, default (backend='auto': direct)"]

    def calls_text(calls):
        return "; ".join(f"{c['rows']} rows, {c['status']}, {c['iterations']} it, setup {c['setup'] * 1e3:.1f} ms, "
                         f"solve {c['solve'] * 1e3:.1f} ms" for c in calls)

    lines = [
        "## Designs, uncached: Theorem 1 + eq. (23) P + Theorem 2; design_lpv; the scheduled MRAC",
        "",
        f"Machine: {describe(('numpy', 'cvxpy', 'clarabel'))}.",
        f"One core (`taskset -c 0`, single-threaded BLAS); {args.rounds} fresh processes per configuration, "
        f"interleaved, {args.repeat} timed runs each (design_lpv and the scheduled MRAC: {args.lpv_repeat}) after "
        "one warm-up: medians (and minima) over the processes; wall time, and the process's CPU time, which the "
        f"other jobs of the shared machine disturb less (load average {load0} before and {load1} after).",
        f"Command: `python benchmarks/bench_design.py --before {args.before} --repeat {args.repeat} "
        f"--rounds {args.rounds} --lpv-repeat {args.lpv_repeat}`",
        "",
        "### Theorem 1 + eq. (23) P + Theorem 2",
        "",
        "`design_hinf(grid=False)` then `design_mrac(design)`. Floor: time Clarabel itself spends (its setup "
        "and solve) on the solves that succeed; 'wasted': on attempts that end inaccurate and are retried. "
        "'with grid': the default `design_hinf()` (200-point `control.linfnorm` check) + `design_mrac`.",
        "",
        "| code | design_hinf [s] | design_mrac [s] | total [s] (min) | Clarabel floor [s] | wasted [s] | rest [s] | "
        "CPU [s] (min) | Clarabel CPU [s] | with grid [s] | γ∞ | max rel. K change | max rel. P change | "
        "max eig of printed LMI (15) | Theorem 2 margin m |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        dk = max(abs(a / b - 1) for a, b in zip(r["K"], ref["K"], strict=True))
        dp = max(abs(a - b) for a, b in zip(r["P"], ref["P"], strict=True)) / max(abs(b) for b in ref["P"])
        rest = r["total"] - r["floor"] - r["wasted"]
        lines.append(f"| {name} | {r['hinf']:.3f} | {r['mrac']:.3f} | {r['total']:.3f} ({r['total_min']:.3f}) | "
                     f"{r['floor']:.3f} | {r['wasted']:.3f} | {rest:.3f} | {r['cpu']:.3f} ({r['cpu_min']:.3f}) | "
                     f"{r['floor_cpu']:.3f} | {r['with_grid']:.3f} | {r['gamma']:.8g} | {dk:.1e} | {dp:.1e} | "
                     f"{max(r['vertex_max_eig']):+.2e} | {r['lmi_margin']:.9f} |")
    same_text = fast["cert_text"] == ref["cert_text"]
    lines += [
        "",
        f"Target {target:g} s: the default is at {fast['total']:.3f} s wall (best run {fast['total_min']:.3f} s), "
        f"{fast['cpu']:.3f} s CPU (best {fast['cpu_min']:.3f} s); Clarabel alone needs {fast['floor']:.3f} s wall "
        f"(best {fast['floor_min']:.3f} s), {fast['floor_cpu']:.3f} s CPU, for the three problems; the package's "
        f"own work is {fast['total'] - fast['floor'] - fast['wasted']:.3f} s wall, "
        f"{fast['cpu'] - fast['floor_cpu']:.3f} s CPU.",
        "",
        "Printed MRAC certificate (`str(design.certificate)`) of the default "
        + ("identical to before." if same_text else "differs from before in:"),
    ]
    if not same_text:
        lines += ["", "```"] + [f"before: {a}\nafter:  {b}" for a, b in
                                zip(ref["cert_text"].splitlines(), fast["cert_text"].splitlines(), strict=False)
                                if a != b] + ["```"]
    lines += [
        "",
        "Clarabel calls of the default (last run): " + calls_text(fast["calls"]),
        "",
        "Clarabel calls before (last run): " + calls_text(ref["calls"]),
        "",
        "K (before): [" + ", ".join(f"{v:.6f}" for v in ref["K"]) + "]",
        "",
        "### design_lpv with its certificate; the scheduled MRAC design",
        "",
        "`design_lpv(crane, (0.1, 0.7))` (synthesis + `certify_lpv`); scheduled MRAC: that again followed by "
        "`design_scheduled_mrac(lpv, crane)` (its SOS decay LMI), as `methods.scheduled_mrac_design` makes it "
        "uncached. Floor: Clarabel's setup + solve of the solves that succeed. K(l) change: largest "
        "|ΔK| on 15 rope lengths over the largest |K| there.",
        "",
        "| code | design_lpv [s] (min) | Clarabel floor [s] | CPU [s] (min) | Clarabel CPU [s] | "
        "γ∞ of the certificate | H2 bound | max rel. K(l) change | scheduled MRAC [s] (min) | Clarabel floor [s] | "
        "CPU [s] | Clarabel CPU [s] | SOS decay [1/s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        Kr = [v for row in ref["lpv_K"] for v in row]
        Ka = [v for row in r["lpv_K"] for v in row]
        dk = max(abs(a - b) for a, b in zip(Ka, Kr, strict=True)) / max(abs(b) for b in Kr)
        lines.append(f"| {name} | {r['lpv']:.3f} ({r['lpv_min']:.3f}) | {r['lpv_floor']:.3f} | "
                     f"{r['lpv_cpu']:.3f} ({r['lpv_cpu_min']:.3f}) | {r['lpv_floor_cpu']:.3f} | {r['lpv_gamma']:.9g} | "
                     f"{r['lpv_h2']:.9g} | {dk:.1e} | {r['sm']:.3f} ({r['sm_min']:.3f}) | {r['sm_floor']:.3f} | "
                     f"{r['sm_cpu']:.3f} | {r['sm_floor_cpu']:.3f} | {r['sm_decay_sos']:.7g} |")
    lines += [
        "",
        f"Target 1 s for design_lpv: the default is at {fast['lpv']:.3f} s wall (best {fast['lpv_min']:.3f} s), "
        f"{fast['lpv_cpu']:.3f} s CPU (best {fast['lpv_cpu_min']:.3f} s); Clarabel alone needs "
        f"{fast['lpv_floor']:.3f} s wall (best {fast['lpv_floor_min']:.3f} s), {fast['lpv_floor_cpu']:.3f} s CPU; "
        f"the package's own work is {fast['lpv'] - fast['lpv_floor']:.3f} s wall, "
        f"{fast['lpv_cpu'] - fast['lpv_floor_cpu']:.3f} s CPU.",
        "",
        "Clarabel calls of the default design_lpv (last run): " + calls_text(fast["lpv_calls"]),
        "",
    ]
    lines.append(NOTES)
    (HERE / "RESULTS_design.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
