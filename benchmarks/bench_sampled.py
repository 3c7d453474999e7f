"""The sampled loop on encoders: the compiled engine's cost, and a paired campaign on encoders.

Run from the repository root::

    python benchmarks/bench_sampled.py                 # both parts (the Python engine's run takes minutes)
    python benchmarks/bench_sampled.py --no-python     # without the Python engine's reference run
    python benchmarks/bench_sampled.py --n 200 --workers 2

Part 1 times, on the paper scenario (10 s, exact stick-slip), a continuous fast run (``simulate``), a sampled
run on the compiled loop (``simulate_sampled(engine="fast")``) and, once, the same sampled run on the Python
path (``engine="python"``): 1 kHz, 4096-count encoders on both axes, the velocity observer.  The medians of
``--repeat`` warm runs, process CPU time and wall time.

Part 2 runs a paired campaign of ``--n`` samples (masses, friction, payload as in the continuous campaigns,
``run_campaign(sampled=True)``) and counts, per method, the samples that meet every bound of the "must" column
below (from the true plant state at the samples).  It writes both parts to ``benchmarks/RESULTS_sampled_engine.md``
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


def must_bounds(crane: cc.CraneParameters) -> dict[str, float]:
    """The bounds a sampled scheduled run on 4096-count encoders must meet; the breakaway current is f_s / k_tj."""
    return {"settling_time": 2.5, "overshoot": 0.010, "residual_swing": 0.003, "final_error": 3e-4,
            "peak_current": 3.0, "switches_after_settling": 10, "current_rms_after_settling": crane.f_s / crane.k_tj}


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


def encoder_campaign(n: int, seed: int, workers: int) -> tuple[list[str], float]:
    scenario = cc.paper_scenario()
    bounds = must_bounds(scenario.nominal_crane)
    c0, w0 = time.perf_counter(), time.process_time()
    table = cc.campaign.run_campaign(n, seed, methods=("proposed", "scheduled"), sampled=True, workers=workers,
                                     progress=False)
    wall = time.perf_counter() - c0
    lines = [f"Campaign: `run_campaign({n}, seed={seed}, methods=('proposed', 'scheduled'), sampled=True, "
             f"workers={workers})`: {wall:.1f} s wall (designs included; {time.process_time() - w0:.1f} s CPU in "
             "the parent process).", "",
             "| method | runs ok | meet every bound | " + " | ".join(f"{k} ≤ {v:g}" for k, v in bounds.items())
             + " |", "|---|---|---|" + "---|" * len(bounds)]
    failing = {}
    for method in ("proposed", "scheduled"):
        rows = table[table["method"] == method]
        ok = rows["status"] == "ok"
        meets = {k: (rows[k] <= v) & ok for k, v in bounds.items()}
        every = np.logical_and.reduce([m.to_numpy() for m in meets.values()])
        failing[method] = rows[~every]
        lines.append(f"| {method} | {int(ok.sum())}/{len(rows)} | {int(every.sum())} ({100 * every.mean():.1f} %) | "
                     + " | ".join(f"{int(m.sum())}" for m in meets.values()) + " |")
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-python", action="store_true", help="skip the Python engine's reference run")
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="benchmarks/RESULTS_sampled_engine.md")
    args = ap.parse_args()
    load0 = load_average()
    costs = engine_costs(args.repeat, not args.no_python)
    campaign, _ = encoder_campaign(args.n, args.seed, args.workers)
    text = ["## The sampled loop on encoders: engine cost and a campaign", "",
            f"Machine: {describe()}; load average {load0} before and {load_average()} after.",
            f"Command: `python benchmarks/bench_sampled.py --repeat {args.repeat} --n {args.n} --seed {args.seed} "
            f"--workers {args.workers}{' --no-python' if args.no_python else ''}`.", "",
            "Paper scenario, 10 s, exact stick-slip friction; sampled: Ts = 1 ms, zero-order hold, 4096 counts per "
            "revolution on the trolley pinion and the swing axis, the velocity observer. Medians of "
            f"{args.repeat} warm runs.", "", *costs, "", *campaign, ""]
    Path(args.out).write_text("\n".join(text), encoding="utf-8")
    print("\n".join(text))


if __name__ == "__main__":
    main()
