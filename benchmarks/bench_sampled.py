"""The sampled loop on encoders: the compiled engine's cost, and a paired campaign on encoders.

Run from the repository root::

    python benchmarks/bench_sampled.py                 # both parts (the Python engine's run takes minutes)
    python benchmarks/bench_sampled.py --no-python     # without the Python engine's reference run
    python benchmarks/bench_sampled.py --n 200 --workers 2
    python benchmarks/bench_sampled.py --no-python --observer-sweep 100   # and the observer's noise settings

Part 1 times, on the paper scenario (10 s, exact stick-slip), a continuous fast run (``simulate``), a sampled
run on the compiled loop (``simulate_sampled(engine="fast")``) and, once, the same sampled run on the Python
path (``engine="python"``): 1 kHz, 4096-count encoders on both axes, the velocity observer.  The medians of
``--repeat`` warm runs, process CPU time and wall time.

Part 2 runs a paired campaign of ``--n`` samples (masses, friction, payload as in the continuous campaigns,
``run_campaign(sampled=True)``) and counts, per method, the samples that meet every bound of the "must" column
below (from the true plant state at the samples), with the terminal mode for precise stopping (the default) and
without it.  It writes both parts to ``benchmarks/RESULTS_sampled_engine.md``
with the failing samples of the scheduled method.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from machine_info import describe, load_average

import crane_control as cc
from crane_control.sampled import simulate_sampled


def must_bounds(crane: cc.CraneParameters, method: str = "scheduled") -> dict[str, float]:
    """The bounds a sampled run on 4096-count encoders must meet; the breakaway current is f_s / k_tj.

    "scheduled": settling, overshoot, residual swing, final error, peak current, switches and current after
    settling; "proposed" (the paper's method): settling 4.5 s, peak 3 A, 10 switches, final error 0.5 mm.
    """
    if method == "proposed":
        return {"settling_time": 4.5, "final_error": 5e-4, "peak_current": 3.0, "switches_after_settling": 10}
    return {"settling_time": 2.5, "overshoot": 0.010, "residual_swing": 0.003, "final_error": 3e-4,
            "peak_current": 3.0, "switches_after_settling": 10, "current_rms_after_settling": crane.f_s / crane.k_tj}


def _meets(rows, bounds) -> tuple[dict, np.ndarray]:
    ok = rows["status"] == "ok"
    meets = {k: ((rows[k] <= v) & ok).to_numpy() for k, v in bounds.items()}
    return meets, np.logical_and.reduce(list(meets.values()))


def _timed(fn, repeat: int) -> tuple[float, float, object]:
    fn()  # warm: compiled, designs cached
    cpu, wall, out = [], [], None
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        out = fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(cpu), statistics.median(wall), out


def engine_costs(repeat: int, python: bool) -> list[str]:
    scenario = cc.paper_scenario()
    lines = ["| method | continuous fast run | sampled, compiled loop | ratio | sampled, Python path | "
             "compiled vs Python | sampled run |",
             "|---|---|---|---|---|---|---|"]
    for method in ("scheduled", "proposed"):
        c_cpu, c_wall, _ = _timed(lambda m=method: cc.simulate(scenario, m), repeat)
        s_cpu, s_wall, run = _timed(lambda m=method: simulate_sampled(scenario, m, counts=4096), repeat)
        py = "not run"
        vs = ""
        if python:
            c0, w0 = time.process_time(), time.perf_counter()
            slow = simulate_sampled(scenario, method, counts=4096, engine="python")
            p_cpu, p_wall = time.process_time() - c0, time.perf_counter() - w0
            py = f"{p_cpu:.1f} s CPU ({p_wall:.1f} s wall)"
            vs = f"{p_cpu / s_cpu:.0f} ×"
            assert slow.success == run.success
        status = "ok" if run.success else f"stops at {np.flatnonzero(np.isfinite(run.outputs['x_p']))[-1] * 1e-3:.2f} s"
        lines.append(f"| {method} | {1e3 * c_cpu:.1f} ms CPU ({1e3 * c_wall:.1f} ms wall) | "
                     f"{1e3 * s_cpu:.1f} ms CPU ({1e3 * s_wall:.1f} ms wall) | {s_cpu / c_cpu:.1f} × | {py} | {vs} | "
                     f"{status}, {run.switch_times.size} switches |")
    return lines


PAPER_METRICS = ("settling_time", "overshoot", "residual_swing", "final_error", "peak_current",
                 "switches_after_settling", "current_rms_after_settling")


def paper_runs() -> list[str]:
    """The paper scenario on encoders, both methods, with and without the terminal mode (``stopping=``)."""
    lines = ["| method | stopping | " + " | ".join(PAPER_METRICS) + " |", "|---|---|" + "---|" * len(PAPER_METRICS)]
    for method in ("scheduled", "proposed"):
        for stopping in ("pulse", None):
            m = cc.metrics(simulate_sampled(None, method, stopping=stopping))
            cells = [f"{m[k]:.0f}" if k == "switches_after_settling" else f"{m[k]:.4g}" for k in PAPER_METRICS]
            lines.append(f"| {method} | {stopping} | " + " | ".join(cells) + " |")
    return lines


def encoder_campaign(n: int, seed: int, workers: int, stopping: str | None = "pulse") -> tuple[list[str], float]:
    scenario = cc.paper_scenario()
    c0, w0 = time.perf_counter(), time.process_time()
    table = cc.campaign.run_campaign(n, seed, methods=("proposed", "scheduled"), sampled={"stopping": stopping},
                                     workers=workers, progress=False)
    wall = time.perf_counter() - c0
    lines = [f"Campaign: `run_campaign({n}, seed={seed}, methods=('proposed', 'scheduled'), "
             f"sampled={{'stopping': {stopping!r}}}, workers={workers})`: {wall:.1f} s wall (designs included; "
             f"{time.process_time() - w0:.1f} s CPU in the parent process). Each method's own bounds; a cell counts "
             "the samples within that bound.", ""]
    failing = {}
    for method in ("proposed", "scheduled"):
        bounds = must_bounds(scenario.nominal_crane, method)
        rows = table[table["method"] == method]
        meets, every = _meets(rows, bounds)
        failing[method] = rows[~every]
        lines += ["| method | runs ok | meet every bound | " + " | ".join(f"{k} ≤ {v:g}" for k, v in bounds.items())
                  + " |", "|---|---|---|" + "---|" * len(bounds),
                  f"| {method} | {int((rows['status'] == 'ok').sum())}/{len(rows)} | {int(every.sum())} "
                  f"({100 * every.mean():.1f} %) | " + " | ".join(f"{int(m.sum())}" for m in meets.values()) + " |", ""]
    fail = failing["scheduled"]
    lines += ["", f"Scheduled samples that miss a bound: {len(fail)} of {n}; the first 20 "
              "(masses [kg], friction [N], payload, and the metrics):", "",
              "| sample | m_t | m_p | f_s | f_c | l_end | status | settling [s] | residual swing [rad] | "
              "final error [m] | peak [A] | switches after settling |", "|" + "---|" * 12]
    for _, r in fail.head(20).iterrows():
        lines.append(f"| {int(r['sample'])} | {r['m_t']:.3g} | {r['m_p']:.3g} | {r['f_s']:.3g} | {r['f_c']:.3g} | "
                     f"{r['l_end']:.3g} | {r['status']} | "
                     f"{r['settling_time']:.3f} | {r['residual_swing']:.4f} | {r['final_error']:.2e} | "
                     f"{r['peak_current']:.2f} | {r['switches_after_settling']:.0f} |")
    return lines, wall


TRANSFER_BOUNDS = ("settling_time", "overshoot", "peak_current")


def continuous_comparison(n: int, seed: int, workers: int) -> list[str]:
    """The scheduled method's bounds on the same samples, continuous with exact sensors and sampled on encoders.

    Counts the samples that meet every bound, and those that miss a bound of the transfer itself
    (:data:`TRANSFER_BOUNDS`) in each loop and in both.
    """
    bounds = must_bounds(cc.paper_scenario().nominal_crane)
    runs = {"continuous, exact sensors": {}, "sampled, encoders, terminal mode": {"sampled": True}}
    lines = [f"The scheduled method on the same {n} samples (seed {seed}), continuous with exact sensors and "
             "sampled on encoders:", "",
             "| loop | meet every bound | miss a transfer bound (settling, overshoot, peak) | "
             + " | ".join(bounds) + " |", "|---|---|---|" + "---|" * len(bounds)]
    transfer_fail = {}
    for label, kw in runs.items():
        table = cc.campaign.run_campaign(n, seed, methods=("scheduled",), workers=workers, progress=False, **kw)
        meets, every = _meets(table, bounds)
        transfer_fail[label] = np.logical_or.reduce([~meets[k] for k in TRANSFER_BOUNDS])
        lines.append(f"| {label} | {int(every.sum())} | {int(transfer_fail[label].sum())} | "
                     + " | ".join(str(int(m.sum())) for m in meets.values()) + " |")
    both = np.logical_and.reduce(list(transfer_fail.values()))
    lines += ["", f"Samples that miss a transfer bound in both loops: {int(both.sum())}."]
    return lines


def observer_sweep(n: int, seed: int) -> list[str]:
    """The scheduled method on encoders for observer noise settings and adaptation times, on ``n`` realisations."""
    import pandas as pd

    from crane_control import campaign as cmp
    from crane_control.methods import method_setup
    from crane_control.sampled import design_velocity_observer, encoder_resolution
    from crane_control.scheduled_mrac import design_scheduled_mrac

    base = cc.paper_scenario()
    p = base.nominal_crane
    lo, hi = base.l_range
    lpv = method_setup(base, "scheduled").hinf
    bounds = must_bounds(p)
    recs = cmp.latin_hypercube(n, seed, cmp.UncertaintyRanges(l_range=base.l_range)).to_dict("records")
    scenarios = [cmp.sample_scenario(base, rec, "nominal") for rec in recs]
    lines = [f"Observer noise and adaptation, the scheduled method on {n} realisations (seed {seed}): the force "
             "noise `(f_s/k_tj)^2 / force_time`, the swing noise `factor (g/l_mid)^1.5`, the MRAC's adaptation "
             "time; each cell the share of samples within that bound.", "",
             "| force_time [s] | swing factor | adaptation [s] | every bound | "
             + " | ".join(bounds) + " |", "|---|---|---|---|" + "---|" * len(bounds)]
    for force_time, swing, tau in ((0.01, 1e-4, 0.01), (1.0, 1e-6, 0.01), (1.0, 1e-6, 0.2), (1.0, 1e-7, 0.2),
                                   (1.0, 1e-8, 0.01), (1.0, 1e-8, 0.2), (1.0, 1e-9, 0.2), (0.1, 1e-8, 0.2),
                                   (10.0, 1e-8, 0.2)):
        obs = design_velocity_observer(p, base.l_range, 1e-3, encoder_resolution(p, 4096),
                                       force_noise=(p.f_s / p.k_tj) ** 2 / force_time,
                                       swing_noise=swing * (p.g / (0.5 * (lo + hi))) ** 1.5)
        mrac = design_scheduled_mrac(lpv, adaptation_time=tau)
        rows = []
        for sc in scenarios:
            r = simulate_sampled(sc, "scheduled", lpv, mrac, counts=4096, observer=obs)
            m = cc.metrics(r, sc) if r.success else {k: np.inf for k in bounds}
            rows.append({"status": "ok" if r.success else "error", **{k: m[k] for k in bounds}})
        meets, every = _meets(pd.DataFrame(rows), bounds)
        lines.append(f"| {force_time:g} | {swing:g} | {tau:g} | {100 * every.mean():.0f} % | "
                     + " | ".join(f"{100 * v.mean():.0f} %" for v in meets.values()) + " |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-python", action="store_true", help="skip the Python engine's reference run")
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="benchmarks/RESULTS_sampled_engine.md")
    ap.add_argument("--observer-sweep", type=int, default=0, metavar="N",
                    help="also sweep the observer's noise settings and the adaptation time on N realisations")
    args = ap.parse_args()
    load0 = load_average()
    costs = engine_costs(args.repeat, not args.no_python)
    campaign, _ = encoder_campaign(args.n, args.seed, args.workers)
    without, _ = encoder_campaign(args.n, args.seed, args.workers, stopping=None)
    campaign += ["", "Without the terminal mode (the servo law throughout):", "", *without[:10]]
    campaign += ["", *continuous_comparison(args.n, args.seed, args.workers)]
    if args.observer_sweep:
        campaign += ["", *observer_sweep(args.observer_sweep, args.seed)]
    text = ["## The sampled loop on encoders: engine cost and a campaign", "",
            f"Machine: {describe()}; load average {load0} before and {load_average()} after.",
            f"Command: `python benchmarks/bench_sampled.py --repeat {args.repeat} --n {args.n} --seed {args.seed} "
            f"--workers {args.workers}{' --no-python' if args.no_python else ''}"
            f"{f' --observer-sweep {args.observer_sweep}' if args.observer_sweep else ''}`.", "",
            "Paper scenario, 10 s, exact stick-slip friction; sampled: Ts = 1 ms, zero-order hold, 4096 counts per "
            "revolution on the trolley pinion and the swing axis, the velocity observer. Medians of "
            f"{args.repeat} warm runs.", "", *costs, "",
            "The paper scenario on encoders, with the terminal mode for precise stopping (`stopping=\"pulse\"`, "
            "the default) and without it:", "", *paper_runs(), "", *campaign, ""]
    Path(args.out).write_text("\n".join(text), encoding="utf-8")
    print("\n".join(text))


if __name__ == "__main__":
    main()
