"""Benchmark of the simulation paths of crane_control, written to benchmarks/RESULTS.md.

Times, on one machine in one run:

(a) ``ct.input_output_response`` on the karnopp-regularised closed loop
    (``v_band = 1e-4``, LSODA) over a short horizon, extrapolated to 10 s;
(b) the block-path exact simulator, ``simulate(engine="blocks")``;
(c) the fused kernel with numba (cold in a fresh process without a cache,
    cold with the on-disk cache, warm);
(d) the fused kernel as plain Python (``CRANE_CONTROL_NO_NUMBA=1``, subprocess);
(e) ``scipy.integrate.solve_ivp`` with events, segment by segment, over the same
    compiled right-hand side (the middle baseline between (b) and (c));
(f) with ``--baseline DIR``: the fast path of another checkout (e.g. the
    commit before a change), in a fresh process, in the same run;

plus right-hand-side evaluation counts, the floor (evaluations x cost of one
compiled evaluation), accuracy against a tight-tolerance reference, peak
memory, the LMI design time and a 10,000-run projection on the campaign path
(``simulate(engine="fast")`` plus ``metrics``).

Only the simulation sections of the output file are rewritten; sections from
"## Campaign throughput" on are kept.

Usage::

    python benchmarks/bench_simulation.py [--quick] [--baseline DIR] [--out benchmarks/RESULTS.md]
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from machine_info import cpu_model

HERE = Path(__file__).resolve().parent

_CHILD = r"""
import json, os, sys, time
t0 = time.perf_counter()
import numpy as np
from crane_control import kernel as kn
from crane_control.scenario import paper_scenario
t_import = time.perf_counter() - t0
sc = paper_scenario()
t0 = time.perf_counter(); sc.designs(); t_design = time.perf_counter() - t0
reps = int(sys.argv[1])
import crane_control
out = {"compiled": kn.NUMBA_ENABLED, "import": t_import, "design": t_design, "package": crane_control.__file__}
for method in ("proposed", "conventional"):
    t0 = time.perf_counter(); r = kn.simulate_fast(sc, method); first = time.perf_counter() - t0
    ts, cs = [], []
    for _ in range(reps):
        c0 = time.process_time(); t0 = time.perf_counter(); r = kn.simulate_fast(sc, method)
        ts.append(time.perf_counter() - t0); cs.append(time.process_time() - c0)
    out[method] = {"first": first, "times": ts, "cpu": cs, "nfev": r.nfev,
                   "x_p": r.outputs[0].tolist(), "gamma": r.outputs[2].tolist()}
n_mc = int(sys.argv[2]) if len(sys.argv) > 2 else 0
if n_mc:
    from crane_control.metrics import metrics
    from crane_control.parameters import CraneParameters
    from crane_control.simulate import simulate
    import warnings
    warnings.simplefilter("ignore")
    rng = np.random.default_rng(1)
    base = CraneParameters()
    cs, ts = [], []
    for _ in range(n_mc):
        f_c = base.f_c * rng.uniform(0.9, 1.1)
        p = base.replace(m_p=base.m_p * rng.uniform(0.9, 1.1), m_t=base.m_t * rng.uniform(0.9, 1.1),
                         f_c=f_c, f_s=max(f_c, base.f_s * rng.uniform(0.9, 1.1)),
                         f_v=base.f_v * rng.uniform(0.9, 1.1))
        c0 = time.process_time(); t0 = time.perf_counter()
        s_ = sc.replace(crane=p, design_crane=base)
        metrics(simulate(s_, "proposed", engine="fast"), s_)
        ts.append(time.perf_counter() - t0); cs.append(time.process_time() - c0)
    out["campaign_path"] = {"n": n_mc, "wall_mean": float(np.mean(ts)), "cpu_mean": float(np.mean(cs))}
print(json.dumps(out))
"""


_KARNOPP_CHILD = r"""
import json, sys, time, warnings
import numpy as np
import control as ct
from crane_control.simulate import closed_loop
from crane_control.scenario import paper_scenario
from crane_control.simulate import initial_state
warnings.simplefilter("ignore")
method, horizon = sys.argv[1], float(sys.argv[2])
sc = paper_scenario(friction="karnopp", v_band=1e-4)
sc.designs()
sys_ = closed_loop(sc, method, friction="karnopp")
T = np.linspace(0.0, horizon, int(round(horizon / 0.005)) + 1)
t0 = time.perf_counter()
r = ct.input_output_response(sys_, T, 0.0, initial_state(sys_, sc), solve_ivp_method="LSODA",
                             solve_ivp_kwargs={"rtol": sc.rtol, "atol": sc.atol, "max_step": sc.max_step})
print(json.dumps({"wall": time.perf_counter() - t0, "success": bool(r.success)}))
"""


def karnopp_full(method: str, horizon: float, timeout: float) -> dict[str, Any]:
    """The karnopp loop over the full horizon in a subprocess, abandoned after ``timeout`` seconds."""
    try:
        proc = subprocess.run([sys.executable, "-c", _KARNOPP_CHILD, method, str(horizon)], capture_output=True,
                              text=True, check=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"finished": False, "timeout": timeout}
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    res["finished"] = True
    return res


def machine() -> dict[str, Any]:
    """CPU model, core counts, versions and the date."""
    import control
    import scipy

    cpu = cpu_model()
    try:
        import numba

        numba_v = numba.__version__
    except ImportError:  # pragma: no cover
        numba_v = "not installed"
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        affinity = os.cpu_count()
    try:
        nproc = subprocess.run(["nproc"], capture_output=True, text=True, check=True).stdout.strip()
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):  # pragma: no cover
        nproc, lscpu = "?", []
    keep = ("Architecture", "Model name", "CPU(s):", "Thread(s) per core", "Core(s) per socket",
            "Hypervisor vendor", "L1d cache", "L2 cache", "L3 cache", "CPU max MHz")
    lscpu = [" ".join(line.split()) for line in lscpu if line.strip().startswith(keep)]
    return {
        "nproc": nproc, "lscpu": lscpu,
        "cpu": cpu, "logical_cores": os.cpu_count(), "usable_cores": affinity,
        "platform": platform.platform(), "python": platform.python_version(), "numpy": np.__version__,
        "numba": numba_v, "scipy": scipy.__version__, "control": control.__version__,
        "date": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        "loadavg": os.getloadavg(),
    }


def _timed(fn, reps: int) -> tuple[list[float], Any, list[float]]:
    """Wall times, the last result and the process CPU times of ``reps`` calls."""
    ts, cs = [], []
    res = None
    for _ in range(reps):
        c0 = time.process_time()
        t0 = time.perf_counter()
        res = fn()
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    return ts, res, cs


def _child(env_extra: dict[str, str], reps: int, n_mc: int = 0, cwd: str | None = None) -> dict[str, Any]:
    """Run ``_CHILD`` in a fresh process; ``cwd`` first on its path (``python -c`` imports from there)."""
    env = dict(os.environ, **env_extra)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", _CHILD, str(reps), str(n_mc)], env=env, capture_output=True,
                          text=True, check=True, timeout=1800, cwd=cwd or str(HERE.parent))
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    res["process_wall"] = time.perf_counter() - t0
    return res


def design_time(reps: int) -> dict[str, float]:
    """Wall time of design_hinf (affine polytope) and design_mrac (incl. Theorem 2), uncached."""
    from crane_control.hinf import design_hinf
    from crane_control.mrac import design_mrac
    from crane_control.parameters import CraneParameters

    p = CraneParameters()
    th, tm = [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        h = design_hinf(p, l_range=(0.1, 0.7), polytope="affine")
        t1 = time.perf_counter()
        design_mrac(h, p, theorem2_lmi=True)
        t2 = time.perf_counter()
        th.append(t1 - t0)
        tm.append(t2 - t1)
    return {"hinf": statistics.median(th), "mrac": statistics.median(tm),
            "total": statistics.median([a + b for a, b in zip(th, tm, strict=True)])}


def _maxdiff(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


def _y(r, label):
    return r.outputs[r.output_labels.index(label)]


def monte_carlo(n: int, seed: int = 1) -> dict[str, float]:
    """``n`` runs of the proposed method on plants with ±10 % masses and friction (fixed nominal design)."""
    from crane_control import kernel as kn
    from crane_control.parameters import CraneParameters
    from crane_control.scenario import paper_scenario

    rng = np.random.default_rng(seed)
    base = CraneParameters()
    nominal = paper_scenario()
    nominal.designs()
    times, cpus, nfevs, nsw = [], [], [], []
    for _ in range(n):
        f_c = base.f_c * rng.uniform(0.9, 1.1)
        p = base.replace(m_p=base.m_p * rng.uniform(0.9, 1.1), m_t=base.m_t * rng.uniform(0.9, 1.1),
                         f_c=f_c, f_s=max(f_c, base.f_s * rng.uniform(0.9, 1.1)),
                         f_v=base.f_v * rng.uniform(0.9, 1.1))
        c0 = time.process_time()
        t0 = time.perf_counter()
        sc = nominal.replace(crane=p, design_crane=base)
        r = kn.simulate_fast(sc, "proposed")
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        nfevs.append(r.nfev)
        nsw.append(r.switch_times.size)
    t = np.array(times)
    return {"n": n, "mean": float(t.mean()), "median": float(np.median(t)), "p95": float(np.percentile(t, 95)),
            "max": float(t.max()), "projection_10k": float(t.mean() * 10_000),
            "projection_10k_median": float(np.median(t) * 10_000),
            "cpu_mean": float(np.mean(cpus)), "projection_10k_cpu": float(np.mean(cpus) * 10_000),
            "nfev_mean": float(np.mean(nfevs)),
            "switches_mean": float(np.mean(nsw)), "switches_max": int(np.max(nsw))}


def solve_ivp_events(sc, method: str) -> dict[str, Any]:
    """(e) ``solve_ivp`` (DOP853, events) over the compiled fused right-hand side, mode by mode.

    The same segment logic as :func:`~crane_control.simulate_hybrid` (and the
    same decisions of :mod:`crane_control.equations`), but every right-hand
    side and event evaluation is one call from Python into the compiled
    ``loop_rhs``; outputs by the compiled ``loop_outputs``.
    """
    from scipy.integrate import solve_ivp

    from crane_control import equations as eq
    from crane_control import kernel as kn

    packed = kn.pack_loop(sc, method)
    args = packed.args()
    f_s = packed.f_s
    n = packed.nstates
    T = sc.timepts
    scratch = np.empty(n)
    x = np.zeros(n)
    x[2] = sc.rope.l_start
    nfev = [0]
    t0 = time.perf_counter()
    F0, _ = kn.loop_rhs(0.0, x, eq.MODE_STICK, *args, scratch, True)
    mode = eq.mode_from_state(f_s, x[3], F0)
    X = np.empty((n, T.size))
    modes = np.empty(T.size, dtype=np.int64)
    t, k, switches = float(T[0]), 0, []
    while True:
        m = mode

        def rhs(tt, yy, m=m):
            nfev[0] += 1
            dx = np.empty(n)
            kn.loop_rhs(tt, yy, m, *args, dx, True)
            return dx

        if m == eq.MODE_STICK:
            def ev(tt, yy):
                return abs(kn.loop_rhs(tt, yy, eq.MODE_STICK, *args, scratch, True)[0]) - f_s
            ev.direction = 1.0
        else:
            def ev(tt, yy):
                return yy[3]
            ev.direction = -1.0 if m == eq.MODE_SLIP_POS else 1.0
        ev.terminal = True
        sol = solve_ivp(rhs, (t, T[-1]), x, method="DOP853", t_eval=T[k:][T[k:] >= t], events=[ev],
                        rtol=sc.rtol, atol=sc.atol, max_step=sc.max_step)
        j = len(sol.t)
        X[:, k:k + j] = sol.y
        modes[k:k + j] = m
        k += j
        if sol.status != 1:
            break
        te = float(sol.t_events[0][0])
        xe = np.array(sol.y_events[0][0])
        if m == eq.MODE_STICK:
            mode = eq.mode_at_breakaway(kn.loop_rhs(te, xe, eq.MODE_STICK, *args, scratch, True)[0])
        else:
            xe[3] = 0.0
            mode = eq.mode_at_rest(f_s, kn.loop_rhs(te, xe, eq.MODE_STICK, *args, scratch, True)[0])
        switches.append(te)
        t, x = te, xe
    Y = np.empty((packed.noutputs, T.size))
    for i in range(T.size):
        kn.loop_outputs(T[i], X[:, i].copy(), modes[i], *args, Y[:, i])
    return {"wall": time.perf_counter() - t0, "nfev": nfev[0], "x_p": Y[0], "switches": len(switches),
            "complete": k == T.size}


def step_analysis(sc, method: str = "proposed") -> dict[str, Any]:
    """Where the fast path's steps go: step sizes, the sharp basis term, the loop's fastest eigenvalue.

    The compiled integrator is run one step per call (it resumes bit for bit),
    so every accepted step's time is seen. For each step: is the argument of
    the sharp basis term ``tanh(f_cv k_tj x_e)`` inside ``|.| < 5`` (where
    the term is not saturated)? At a few times, the largest ``|lambda|`` of a
    central-difference Jacobian of the fused rhs: ``h |lambda|`` near the
    method's stability limit means the step is limited by stability, not by
    accuracy.
    """
    from crane_control import kernel as kn
    from crane_control.kernel import driver, rk

    packed = kn.pack_loop(sc, method)
    T = sc.timepts
    n = packed.nstates
    y = np.zeros(n)
    y[2] = sc.rope.l_start
    f = np.zeros(n)
    ist, fst = rk.new_state(0.0, driver._initial_mode(packed, 0.0, y))
    X = np.full((n, T.size), np.nan)
    modes = np.zeros(T.size, dtype=np.int64)
    sw_t = np.zeros(4096)
    sw_m = np.zeros(4096, dtype=np.int64)
    ts, xe = [0.0], [y[6]]
    while rk.run_chunk(T, y, f, ist, fst, packed.args(), rk.tableau(sc.method), rk.new_work(n), sc.rtol, sc.atol,
                       sc.max_step, 100_000, 10**7, 1, np.inf, X, modes, sw_t, sw_m) == rk.PAUSED:
        ts.append(fst[rk.F_T])
        xe.append(y[6])
    ts.append(fst[rk.F_T])  # the last step, which ended the run
    xe.append(y[6])
    h = np.diff(ts)
    arg = np.abs(packed.S[kn.S_KTJ] * packed.S[kn.packing.S_FCV] * np.asarray(xe[1:])) if packed.adaptive \
        else np.full(h.size, np.inf)
    lam = {}
    for t in (1.0, 3.0, 6.0, 9.5):
        k = int(np.searchsorted(T, t))
        x, mode = X[:, k], int(modes[k])
        J = np.empty((n, n))
        for j in range(n):
            d = 1e-7 * max(1.0, abs(x[j]))
            e = np.zeros(n)
            e[j] = d
            J[:, j] = (kn.fused_rhs(packed, t, x + e, mode)[0] - kn.fused_rhs(packed, t, x - e, mode)[0]) / (2 * d)
        lam[t] = float(np.max(np.abs(np.linalg.eigvals(J))))
        i = min(int(np.searchsorted(ts, t)), h.size - 1)
        lam[t] = (lam[t], float(h[i]))
    return {"nsteps": int(h.size), "median_h": float(np.median(h)), "max_step": sc.max_step,
            "sharp_steps": int(np.sum(arg < 5.0)), "lambda": lam}


def rhs_cost(sc, method: str, reps: int = 200) -> float:
    """Cost of one compiled fused right-hand-side evaluation [s], over the states of a run.

    A compiled loop evaluates ``loop_rhs`` at every output state of the run
    (in its friction mode), ``reps`` times; no integrator work is included.
    """
    import numba

    from crane_control import kernel as kn
    from crane_control.kernel.loop import model_rhs_inline

    r = kn.simulate_fast(sc, method)
    X = np.ascontiguousarray(r.states)
    modes = r.friction_mode.astype(np.int64)
    args = kn.pack_loop(sc, method).args()

    @numba.njit(_nrt=False)  # as the kernel is compiled (crane_control._jit), the rhs inlined as in its stages
    def sweep(T, X, modes, args, dx, x, reps):
        acc = 0.0
        for _ in range(reps):
            for k in range(T.size):
                for i in range(x.size):
                    x[i] = X[i, k]
                F, ok = model_rhs_inline(T[k], x, modes[k], args, dx)
                acc += dx[3] + F
        return acc

    n = X.shape[0]
    sweep(r.time, X, modes, args, np.empty(n), np.empty(n), 1)
    c0 = time.process_time()
    sweep(r.time, X, modes, args, np.empty(n), np.empty(n), reps)
    return (time.process_time() - c0) / (reps * r.time.size)


def run(quick: bool = False, baseline: str | None = None) -> dict[str, Any]:
    import control as ct

    from crane_control import kernel as kn
    from crane_control.scenario import PolytopeExitWarning, paper_scenario
    from crane_control.simulate import closed_loop, initial_state, simulate

    warnings.simplefilter("ignore", PolytopeExitWarning)
    reps_fast = 5 if quick else 21
    out: dict[str, Any] = {"machine": machine(), "quick": quick, "reps_fast": reps_fast}
    sc = paper_scenario()

    # -- LMI design time (uncached)
    out["design"] = design_time(1 if quick else 3)
    hinf, mrac = sc.designs()

    # -- (c) fast path: cold without cache (fresh process, empty NUMBA_CACHE_DIR), cold with cache, warm
    with tempfile.TemporaryDirectory() as cache:
        out["fast_cold_nocache"] = _child({"NUMBA_CACHE_DIR": cache}, 1)
    n_mc = 50 if quick else 200
    out["fast_cold_cache"] = _child({}, reps_fast, n_mc)
    if baseline:
        where = str(Path(baseline).resolve())
        out["baseline"] = _child({"PYTHONPATH": where}, reps_fast, n_mc, cwd=where)
        out["baseline"]["path"] = str(baseline)
        with tempfile.TemporaryDirectory() as cache:
            out["baseline_cold_nocache"] = _child({"PYTHONPATH": where, "NUMBA_CACHE_DIR": cache}, 1, cwd=where)
    fast = {}
    for method in ("proposed", "conventional"):
        kn.simulate_fast(sc, method)
        ts, r, cs = _timed(lambda m=method: kn.simulate_fast(sc, m), reps_fast)
        x0 = np.zeros(len(r.state_labels))
        x0[2] = sc.rope.l_start
        raw = kn.run_packed(kn.pack_loop(sc, method), sc.timepts, x0, rtol=sc.rtol, atol=sc.atol,
                            max_step=sc.max_step)
        fast[method] = {"median": statistics.median(ts), "min": min(ts), "cpu_median": statistics.median(cs),
                        "nfev": r.nfev, "nsteps": r.nsteps, "rhs_cost": rhs_cost(sc, method),
                        "nrejected": raw.nrejected, "switches": r.switch_times.size,
                        "switch_modes": r.switch_modes.tolist(), "switch_times": r.switch_times.tolist(),
                        "resp": r}
    out["fast"] = fast

    out["steps"] = {m: step_analysis(sc, m) for m in ("proposed", "conventional")}

    # -- (e) solve_ivp with events over the same compiled rhs
    ivp = {}
    for method in ("proposed", "conventional"):
        solve_ivp_events(sc, method)  # warm the dispatchers
        e = solve_ivp_events(sc, method)
        e["dx_p_vs_fast"] = _maxdiff(e.pop("x_p"), _y(fast[method]["resp"], "x_p"))
        ivp[method] = e
    out["solve_ivp"] = ivp

    # -- (d) plain Python kernel
    out["fast_plain"] = _child({"CRANE_CONTROL_NO_NUMBA": "1"}, 1 if quick else 2)

    # -- tight reference (fast kernel, rtol 1e-11) and accuracy
    acc = {}
    for method in ("proposed", "conventional"):
        ref = kn.simulate_fast(sc, method, rtol=1e-11, atol=1e-13)
        acc[method] = {"ref": ref, "ref_nfev": ref.nfev, "ref_switch_modes": ref.switch_modes.tolist()}
    out["accuracy"] = acc

    # -- (b) block path, exact friction
    blocks = {}
    for method in ("proposed", "conventional"):
        ts, r, cs = _timed(lambda m=method: simulate(sc, m, engine="blocks"), 1)
        blocks[method] = {"median": statistics.median(ts), "cpu_median": statistics.median(cs), "nfev": r.nfev,
                          "switches": r.switch_times.size,
                          "resp": r}
    out["blocks"] = blocks

    # -- (a) karnopp loop in ct.input_output_response (LSODA), short horizon
    horizon_a = 0.5 if quick else 1.0
    karnopp = {}
    for method in ("proposed", "conventional"):
        sk = sc.replace(friction="karnopp", v_band=1e-4)
        sysk = closed_loop(sk, method, friction="karnopp")
        x0 = initial_state(sysk, sk)
        T = np.linspace(0.0, horizon_a, int(round(horizon_a / 0.005)) + 1)
        nfev = [0]
        rhs = sysk._rhs

        def counting(t, x, u, _rhs=rhs, _n=nfev):
            _n[0] += 1
            return _rhs(t, x, u)

        sysk._rhs = counting
        t0 = time.perf_counter()
        rk = ct.input_output_response(sysk, T, 0.0, x0, solve_ivp_method="LSODA",
                                      solve_ivp_kwargs={"rtol": sc.rtol, "atol": sc.atol, "max_step": sc.max_step})
        wall = time.perf_counter() - t0
        ref = acc[method]["ref"]
        n = T.size
        karnopp[method] = {"horizon": horizon_a, "wall": wall, "per_10s": wall * 10.0 / horizon_a,
                           "nfev": nfev[0], "success": bool(rk.success),
                           "dx_p_vs_exact": _maxdiff(rk.outputs[0], _y(ref, "x_p")[:n]),
                           "dgamma_vs_exact": _maxdiff(rk.outputs[2], _y(ref, "gamma")[:n])}
    out["karnopp"] = karnopp
    timeout = 30.0 if quick else 120.0
    out["karnopp_full"] = {m: karnopp_full(m, sc.horizon, timeout) for m in ("proposed", "conventional")}

    for method in ("proposed", "conventional"):
        ref = acc[method]["ref"]
        for key, r in (("fast", fast[method]["resp"]), ("blocks", blocks[method]["resp"])):
            same = r.switch_modes.tolist() == ref.switch_modes.tolist()
            acc[method][key] = {
                "dx_p": _maxdiff(_y(r, "x_p"), _y(ref, "x_p")), "dgamma": _maxdiff(_y(r, "gamma"), _y(ref, "gamma")),
                "same_switching": same,
                "dswitch": _maxdiff(r.switch_times, ref.switch_times) if same else float("nan"),
            }
        fb = fast[method]["resp"]
        bb = blocks[method]["resp"]
        acc[method]["fast_vs_blocks"] = {
            "dx_p": _maxdiff(_y(fb, "x_p"), _y(bb, "x_p")), "dgamma": _maxdiff(_y(fb, "gamma"), _y(bb, "gamma")),
            "same_switching": fb.switch_modes.tolist() == bb.switch_modes.tolist(),
            "dswitch": (_maxdiff(fb.switch_times, bb.switch_times)
                        if fb.switch_modes.tolist() == bb.switch_modes.tolist() else float("nan")),
        }
        plain = out["fast_plain"][method]
        acc[method]["plain_vs_numba"] = {"dx_p": _maxdiff(plain["x_p"], _y(fb, "x_p")),
                                         "dgamma": _maxdiff(plain["gamma"], _y(fb, "gamma")),
                                         "nfev_equal": plain["nfev"] == fb.nfev}

    # -- peak memory
    mem = {}
    for method in ("proposed", "conventional"):
        tracemalloc.start()
        kn.simulate_fast(sc, method)
        mem[f"fast_{method}"] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    tracemalloc.start()
    simulate(sc.replace(horizon=2.0, n_points=401), "conventional", engine="blocks")
    mem["blocks_conventional_2s"] = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    mem["process_maxrss"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    out["memory"] = mem

    # -- 10,000-run projection (fast kernel alone; the campaign path is measured in the child above)
    out["monte_carlo"] = monte_carlo(n_mc)
    for d in (fast, blocks):
        for v in d.values():
            v.pop("resp", None)
    for v in acc.values():
        v.pop("ref", None)
    return out


def _ms(s: float) -> str:
    return f"{s * 1e3:.2f} ms" if s < 1.0 else f"{s:.2f} s"


def _full(r: dict[str, Any]) -> str:
    if not r["finished"]:
        return f"did not finish within {r['timeout']:g} s"
    return f"finished in {_ms(r['wall'])}" + ("" if r.get("success") else " (solver reported failure)")


def _cpu_median(child: dict[str, Any], method: str) -> float:
    return statistics.median(child[method].get("cpu", child[method]["times"]))


def _before_after(res: dict[str, Any]) -> list[str]:
    f = res["fast"]
    new = res["fast_cold_cache"]
    lines = ["## Floor of the fast path", ""]
    for method in ("proposed", "conventional"):
        c = f[method]["rhs_cost"]
        lines.append(f"- {method}: {f[method]['nfev']} rhs evaluations × {c * 1e9:.0f} ns (one compiled fused rhs "
                     f"evaluation at the run's states, CPU time) = **{_ms(f[method]['nfev'] * c)}** floor, against "
                     f"{_ms(f[method]['cpu_median'])} CPU for the whole run ({f[method]['nsteps']} steps, "
                     f"{f[method]['nrejected']} rejected): "
                     f"{f[method]['cpu_median'] / (f[method]['nfev'] * c):.2f}× the floor")
    st = res.get("steps")
    if st:
        p, c = st["proposed"], st["conventional"]
        lam = "; ".join(f"t = {t:g} s: |λ|max {v[0]:.0f} 1/s, h {v[1] * 1e3:.2f} ms, h|λ| {v[0] * v[1]:.1f}"
                        for t, v in p["lambda"].items())
        lines += [
            "",
            f"Where the steps go: the proposed loop takes {p['nsteps']} steps (median h "
            f"{p['median_h'] * 1e3:.2f} ms), the conventional {c['nsteps']} (median h {c['median_h'] * 1e3:.2f} ms, "
            f"max_step {c['max_step'] * 1e3:g} ms). Only {p['sharp_steps']} of the proposed steps have the sharp "
            "basis term tanh(f_cv k_tj x_e) unsaturated (|argument| < 5): it does not set the step. The largest "
            f"eigenvalue of the fused rhs's Jacobian does — {lam} — h|λ| sits at DOP853's stability limit "
            "(about 4-6 along the imaginary axis): the adaptive loop (Γ1 · φ1², φ1 = -|x_e| tanh(...)) is "
            "stiff, so an explicit method's step is bounded by stability, not accuracy. Fewer evaluations "
            "would need an implicit (or Rosenbrock) method: a different integrator, whose trajectories would no "
            "longer match the block path to rounding. The floor above is therefore evaluations × cost with "
            "the model and the pinned step control as they are.",
        ]
    lines += [""]
    b = res.get("baseline")
    if not b:
        return lines
    lines += [
        f"## Before / after (same run, fresh processes; before = `{b['path']}`, package "
        f"`{b.get('package', '?')}`; after `{new.get('package', '?')}`)",
        "",
        "| | before | after | ratio |",
        "|---|---|---|---|",
    ]
    for method in ("proposed", "conventional"):
        bb, aa = _cpu_median(b, method), _cpu_median(new, method)
        lines.append(f"| fast path, {method}, warm, CPU median of {len(b[method]['times'])} | {_ms(bb)} | "
                     f"{_ms(aa)} | {bb / aa:.2f}× |")
    bc, ac = b.get("campaign_path"), new.get("campaign_path")
    if bc and ac:
        lines.append(f"| campaign path (`simulate(engine=\"fast\")` + `metrics`), proposed, {ac['n']} runs "
                     f"±10 % plants, mean CPU per run | {_ms(bc['cpu_mean'])} | {_ms(ac['cpu_mean'])} | "
                     f"{bc['cpu_mean'] / ac['cpu_mean']:.2f}× |")
        lines.append(f"| → 10,000 proposed runs on one core (CPU) | {bc['cpu_mean'] * 1e4:.0f} s | "
                     f"{ac['cpu_mean'] * 1e4:.0f} s | |")
        lines.append(f"| → same from the mean wall time | {bc['wall_mean'] * 1e4:.0f} s | "
                     f"{ac['wall_mean'] * 1e4:.0f} s | |")
    bn = res.get("baseline_cold_nocache")
    if bn:
        lines.append(f"| first call, empty numba cache (compiles), proposed | {_ms(bn['proposed']['first'])} | "
                     f"{_ms(res['fast_cold_nocache']['proposed']['first'])} | |")
    lines.append(f"| first call, warm on-disk cache, proposed | {_ms(b['proposed']['first'])} | "
                 f"{_ms(new['proposed']['first'])} | |")
    lines += ["", "Same rhs evaluations before and after: "
              f"{b['proposed']['nfev']} / {new['proposed']['nfev']} (proposed), "
              f"{b['conventional']['nfev']} / {new['conventional']['nfev']} (conventional); max |Δx_p| "
              f"{_maxdiff(b['proposed']['x_p'], new['proposed']['x_p']):.1e} m (proposed), "
              f"{_maxdiff(b['conventional']['x_p'], new['conventional']['x_p']):.1e} m (conventional).", ""]
    return lines


def report(res: dict[str, Any]) -> str:
    m = res["machine"]
    f, b, a, k = res["fast"], res["blocks"], res["accuracy"], res["karnopp"]
    plain = res["fast_plain"]
    cold_nc, cold_c = res["fast_cold_nocache"], res["fast_cold_cache"]
    d, mc, mem = res["design"], res["monte_carlo"], res["memory"]
    both_fast = f["proposed"]["median"] + f["conventional"]["median"]
    lines = [
        "# Simulation benchmark",
        "",
        "Written by `benchmarks/bench_simulation.py`" + (" (`--quick`)" if res["quick"] else "") + ".",
        "",
        "## Machine",
        "",
        f"- CPU: {m['cpu']} ({m['logical_cores']} logical cores, {m['usable_cores']} usable, `nproc` = "
        f"{m.get('nproc', '?')}); every timing is single-threaded, one core",
        "- `lscpu`: " + "; ".join(m.get("lscpu", [])),
        f"- {m['platform']}",
        f"- Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}, scipy {m['scipy']}, "
        f"control {m['control']}",
        f"- date: {m['date']}; load average at start {', '.join(f'{v:.2f}' for v in m['loadavg'])} "
        "(the machine is shared: other jobs may run during the benchmark, which shows in means and maxima)",
        "",
        "## Paper scenario, exact stick-slip, 10 s, 2001 output points, DOP853 rtol 1e-8 atol 1e-10 max_step 0.02",
        "",
        "| path | proposed | conventional | rhs evals (prop. / conv.) |",
        "|---|---|---|---|",
        f"| (a) karnopp loop, `ct.input_output_response` LSODA, {k['proposed']['horizon']:g} s run "
        f"→ extrapolated ×{10 / k['proposed']['horizon']:g} to 10 s | {_ms(k['proposed']['per_10s'])} "
        f"({_ms(k['proposed']['wall'])} measured) | {_ms(k['conventional']['per_10s'])} "
        f"({_ms(k['conventional']['wall'])} measured) | {k['proposed']['nfev']} / {k['conventional']['nfev']} "
        f"(in {k['proposed']['horizon']:g} s) |",
        f"| (b) block path, `simulate(engine=\"blocks\")` | {_ms(b['proposed']['median'])} | "
        f"{_ms(b['conventional']['median'])} | {b['proposed']['nfev']} / {b['conventional']['nfev']} |",
        f"| (c) fused kernel, numba, warm (median of {res['reps_fast']} runs; fastest; CPU time) | "
        f"{_ms(f['proposed']['median'])}; {_ms(f['proposed']['min'])}; {_ms(f['proposed']['cpu_median'])} | "
        f"{_ms(f['conventional']['median'])}; {_ms(f['conventional']['min'])}; "
        f"{_ms(f['conventional']['cpu_median'])} | {f['proposed']['nfev']} / {f['conventional']['nfev']} |",
        f"| (c) fused kernel, numba, first call in a fresh process, on-disk cache | "
        f"{_ms(cold_c['proposed']['first'])} | {_ms(cold_c['conventional']['first'])} | |",
        f"| (c) fused kernel, numba, first call, empty cache (compiles) | {_ms(cold_nc['proposed']['first'])} | "
        f"{_ms(cold_nc['conventional']['first'])} | |",
        f"| (e) `solve_ivp` DOP853 with events over the compiled fused rhs | "
        f"{_ms(res['solve_ivp']['proposed']['wall'])} | {_ms(res['solve_ivp']['conventional']['wall'])} | "
        f"{res['solve_ivp']['proposed']['nfev']} / "
        f"{res['solve_ivp']['conventional']['nfev']} |",
        f"| (d) fused kernel, plain Python (`CRANE_CONTROL_NO_NUMBA=1`) | "
        f"{_ms(statistics.median(plain['proposed']['times']))} | "
        f"{_ms(statistics.median(plain['conventional']['times']))} | {plain['proposed']['nfev']} / "
        f"{plain['conventional']['nfev']} |",
        "",
        f"Both methods with the fast path: **{_ms(both_fast)}** (target < 100 ms).",
        "",
        "Ratios (proposed / conventional):",
        "",
        f"- block path / fast: {b['proposed']['median'] / f['proposed']['median']:.0f}× / "
        f"{b['conventional']['median'] / f['conventional']['median']:.0f}×",
        f"- karnopp LSODA (extrapolated) / fast: {k['proposed']['per_10s'] / f['proposed']['median']:.0f}× / "
        f"{k['conventional']['per_10s'] / f['conventional']['median']:.0f}×",
        f"- solve_ivp with events over the compiled rhs / fast: "
        f"{res['solve_ivp']['proposed']['wall'] / f['proposed']['median']:.0f}× / "
        f"{res['solve_ivp']['conventional']['wall'] / f['conventional']['median']:.0f}× (its trajectory differs "
        f"from the kernel's by max |Δx_p| {res['solve_ivp']['proposed']['dx_p_vs_fast']:.1e} / "
        f"{res['solve_ivp']['conventional']['dx_p_vs_fast']:.1e} m)",
        f"- plain Python / numba: {statistics.median(plain['proposed']['times']) / f['proposed']['median']:.0f}× / "
        f"{statistics.median(plain['conventional']['times']) / f['conventional']['median']:.0f}×",
        f"- per rhs evaluation: block path {b['proposed']['median'] / b['proposed']['nfev'] * 1e6:.0f} µs, "
        f"fast {f['proposed']['median'] / f['proposed']['nfev'] * 1e9:.0f} ns (proposed, including the "
        "integrator's own work)",
        "",
        "The karnopp extrapolation is linear in the horizon and is not a measurement. The full 10 s karnopp "
        f"run, attempted in a subprocess: {_full(res['karnopp_full']['proposed'])} (proposed), "
        f"{_full(res['karnopp_full']['conventional'])} (conventional) — the late sticking phases inside the "
        "1e-4 m/s band are where LSODA crawls, so the linear extrapolation can badly underestimate. "
        "Steps/rejections of the fast path (proposed / conventional): "
        f"{f['proposed']['nsteps']}/{f['proposed']['nrejected']}, "
        f"{f['conventional']['nsteps']}/{f['conventional']['nrejected']}; switches "
        f"{f['proposed']['switches']} / {f['conventional']['switches']}.",
        "",
        "Fresh-process cost: import "
        f"{_ms(cold_c['import'])}, designs {_ms(cold_c['design'])} (cached), whole process "
        f"{_ms(cold_c['process_wall'])}; with an empty numba cache the first call compiles the kernel "
        f"(whole process {_ms(cold_nc['process_wall'])}).",
        "",
        *_before_after(res),
        "## Accuracy",
        "",
        "Against a tight reference (fused kernel, DOP853 rtol 1e-11, atol 1e-13) at the 2001 output points:",
        "",
        "| method | path | max abs Δx_p [m] | max abs Δγ [rad] | same switching | max abs Δt_switch [s] |",
        "|---|---|---|---|---|---|",
    ]
    for method in ("proposed", "conventional"):
        for key in ("fast", "blocks"):
            e = a[method][key]
            lines.append(f"| {method} | {key} | {e['dx_p']:.2e} | {e['dgamma']:.2e} | {e['same_switching']} | "
                         f"{e['dswitch']:.2e} |")
    lines += [
        "",
        "Fast vs block path at the default tolerances (same solver, same step-size control):",
        "",
    ]
    for method in ("proposed", "conventional"):
        e = a[method]["fast_vs_blocks"]
        p = a[method]["plain_vs_numba"]
        lines.append(f"- {method}: max |Δx_p| {e['dx_p']:.2e} m, max |Δγ| {e['dgamma']:.2e} rad, same switching "
                     f"{e['same_switching']}, max |Δt_switch| {e['dswitch']:.2e} s; plain Python vs numba: "
                     f"|Δx_p| {p['dx_p']:.1e}, |Δγ| {p['dgamma']:.1e}, same nfev {p['nfev_equal']}")
    lines += [
        "",
        "The karnopp loop (a) is a different friction model (a 1e-4 m/s stick band), so its distance to the "
        "exact reference over its short horizon is a modelling difference, not a solver error: "
        f"proposed |Δx_p| {k['proposed']['dx_p_vs_exact']:.2e} m, |Δγ| {k['proposed']['dgamma_vs_exact']:.2e} rad; "
        f"conventional |Δx_p| {k['conventional']['dx_p_vs_exact']:.2e} m, "
        f"|Δγ| {k['conventional']['dgamma_vs_exact']:.2e} rad.",
        "",
        "## Memory",
        "",
        f"- peak traced allocation (tracemalloc), one fast run: proposed {mem['fast_proposed'] / 1e6:.2f} MB, "
        f"conventional {mem['fast_conventional'] / 1e6:.2f} MB",
        f"- block path, conventional, 2 s horizon: {mem['blocks_conventional_2s'] / 1e6:.2f} MB",
        f"- peak resident set of the benchmark process: {mem['process_maxrss'] / 1e6:.0f} MB",
        "",
        "## LMI design time",
        "",
        f"- `design_hinf` (affine polytope): {_ms(d['hinf'])}; `design_mrac` (incl. Theorem 2 LMI): "
        f"{_ms(d['mrac'])}; together **{_ms(d['total'])}** (target < 0.5 s; median, uncached)",
        "",
        "## 10,000 runs of the proposed method",
        "",
        f"{mc['n']} runs on plants with masses and friction drawn within ±10 % of Table 1 (nominal design, "
        f"scenario construction included): mean {_ms(mc['mean'])}, median {_ms(mc['median'])}, "
        f"p95 {_ms(mc['p95'])}, max {_ms(mc['max'])}; {mc['nfev_mean']:.0f} rhs evaluations and "
        f"{mc['switches_mean']:.1f} switches (max {mc['switches_max']}) on average.",
        "",
        f"Projection: 10,000 runs ≈ **{mc['projection_10k']:.0f} s** on one core from the mean wall time "
        f"({mc['projection_10k_median']:.0f} s from the median, {mc['projection_10k_cpu']:.0f} s from the mean "
        "process CPU time, which other jobs on the shared machine do not inflate; target < 180 s).",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions and a shorter karnopp horizon")
    ap.add_argument("--out", default=str(HERE / "RESULTS.md"))
    ap.add_argument("--json", default=None, help="also write the raw numbers to this file")
    ap.add_argument("--baseline", default=None,
                    help="a checkout of crane_control to measure as 'before' (e.g. a git worktree of an older commit)")
    args = ap.parse_args(argv)
    res = run(quick=args.quick, baseline=args.baseline)
    text = report(res)
    out = Path(args.out)
    old = out.read_text() if out.exists() else ""
    # the targets table above this benchmark's section and the campaign sections below it are kept
    head = old.find("# Simulation benchmark")
    keep = old.find("\n## Campaign throughput")
    out.write_text((old[:head] if head > 0 else "") + text + (old[keep:] if keep >= 0 else ""))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2, default=float))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
