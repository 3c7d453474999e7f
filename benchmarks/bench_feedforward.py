"""The two-degree-of-freedom reference feedforward on the paper scenario (the table of docs/implementation.md).

Run from the repository root::

    python benchmarks/bench_feedforward.py              # every row, 10 s each, exact stick-slip friction
    python benchmarks/bench_feedforward.py --horizon 2  # a quick look
    python benchmarks/bench_feedforward.py --engine fast             # the same rows on the fused kernel
    python benchmarks/bench_feedforward.py --cost --repeat 7         # what the 2-DOF costs on the fast kernel

Each row is ``simulate(paper_scenario(), method, engine="blocks", feedforward=ff)`` and
:func:`crane_control.metrics`.  The "naive" rows of the page (``x_s* = [r, 0, r', 0, 0]``, ``u* = 0``) are the
prototype built by ``tests/test_feedforward.py`` and are not rerun here.
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

import numpy as np
from machine_info import describe

import crane_control as cc

#: (method, label, feedforward: its keywords, True for its defaults, None for none)
CASES = (
    ("scheduled_hinf", "none", None),
    ("scheduled_hinf", "nominal, ω = 8", {"omega": 8.0}),
    ("scheduled_hinf", "nominal, ω = 9.90", True),
    ("scheduled_hinf", "nominal, ω = 15", {"omega": 15.0}),
    ("scheduled_hinf", "nominal, ω = 20", {"omega": 20.0}),
    ("scheduled_hinf", "nominal + friction", {"f_c": 2.2, "f_v": 6.2}),
    ("scheduled", "none", None),
    ("scheduled", "nominal, ω = 8", {"omega": 8.0}),
    ("scheduled", "nominal, ω = 9.90", True),
    ("scheduled", "nominal, ω = 15", {"omega": 15.0}),
    ("scheduled", "nominal + friction", {"f_c": 2.2, "f_v": 6.2}),
)

HEADER = (f"{'method':<15} {'feedforward':<20} {'settle [s]':>10} {'overshoot [mm]':>14} {'res. swing [rad]':>16} "
          f"{'final err [mm]':>14} {'peak I [A]':>10} {'switches':>8} {'peak after [A]':>14} {'wall [s]':>8}")


def row(method: str, label: str, feedforward: dict | bool | None, scenario: cc.Scenario,
        engine: str = "blocks") -> str:
    """One run and its metrics, formatted as a table row."""
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", cc.PolytopeExitWarning)
        warnings.simplefilter("ignore", cc.RateBoundWarning)
        resp = cc.simulate(scenario, method, engine=engine, feedforward=feedforward)
    wall = time.perf_counter() - start
    m = cc.metrics(resp, scenario)
    after = m["peak_current_after_settling"]
    return (f"{method:<15} {label:<20} {m['settling_time']:>10.3f} {1e3 * m['overshoot']:>14.2f} "
            f"{m['residual_swing']:>16.5f} {1e3 * m['final_error']:>14.4f} {m['peak_current']:>10.2f} "
            f"{m['switches_after_settling']:>8.0f} {after if math.isfinite(after) else math.nan:>14.2f} {wall:>8.1f}")


#: Methods whose fast-kernel cost is measured with and without the feedforward (``--cost``).
COST_METHODS = ("conventional", "proposed", "scheduled_hinf", "scheduled")


def _median_wall(scenario: cc.Scenario, method: str, feedforward, repeat: int) -> tuple[float, int]:
    """Median wall time [s] of ``repeat`` fast-kernel runs (after one that compiles), and the run's steps."""
    walls = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", cc.RateBoundWarning)
        resp = cc.simulate(scenario, method, feedforward=feedforward)
        for _ in range(repeat):
            start = time.perf_counter()
            cc.simulate(scenario, method, feedforward=feedforward)
            walls.append(time.perf_counter() - start)
    return float(np.median(walls)), int(resp.nsteps)


def cost(scenario: cc.Scenario, repeat: int) -> None:
    """The fast kernel's run time with the 2-DOF feedforward against the same method without it."""
    print(f"Machine: {describe()}")
    print(f"{'method':<15} {'without [ms]':>12} {'steps':>6} {'2-DOF [ms]':>10} {'steps':>6} {'ratio':>6}")
    for method in COST_METHODS:
        plain, n_plain = _median_wall(scenario, method, None, repeat)
        two_dof, n_two = _median_wall(scenario, method, True, repeat)
        print(f"{method:<15} {1e3 * plain:>12.1f} {n_plain:>6d} {1e3 * two_dof:>10.1f} {n_two:>6d} "
              f"{two_dof / plain:>6.2f}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=float, default=10.0, help="simulated time [s] (the page's table: 10)")
    ap.add_argument("--engine", choices=("blocks", "fast"), default="blocks",
                    help="the engine of the metric rows (the page's table: blocks)")
    ap.add_argument("--cost", action="store_true", help="measure the 2-DOF's cost on the fast kernel instead")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per case with --cost (the median is shown)")
    args = ap.parse_args()
    scenario = cc.paper_scenario(horizon=args.horizon, n_points=int(round(200 * args.horizon)) + 1)
    if args.cost:
        cost(scenario, args.repeat)
        return
    print(HEADER, flush=True)
    for method, label, feedforward in CASES:
        print(row(method, label, feedforward, scenario, args.engine), flush=True)


if __name__ == "__main__":
    main()
