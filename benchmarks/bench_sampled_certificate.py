"""The largest sampling period the sampled-data certificate proves for the default designs.

For the paper scenario's constant H∞ gain (``scenario.designs()``) and the scheduled ``LpvDesign`` of
``methods.method_setup(scenario, "scheduled")`` it records

* ``max_certified_period`` with ``P(l) = P0 + l P1`` at the design's rate bound (0.42 m/s), with a constant
  ``P`` (any rate) and, for the scheduled design, with ``P(l) = Pm1/l + P0 + l P1`` (0.42 m/s), relative
  resolution 1 %;
* the frozen limit: the largest period with every frozen ZOH loop Schur stable on 400 lengths (a bound no
  certificate can beat, bisected to 0.1 %);
* the certificate's own figures at 1 ms (the shipped controller's period), when it exists;

and writes the table to ``benchmarks/sampled_certificate.md``.

Usage::

    python benchmarks/bench_sampled_certificate.py [--rtol 0.01]
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from pathlib import Path

import numpy as np

import crane_control as cc
from crane_control.lmi import LMIError, LMISolverWarning
from crane_control.lpv import default_rate_bound
from crane_control.methods import method_setup
from crane_control.sampled_certificate import (
    RATIONAL_BASIS,
    certify_sampled,
    max_certified_period,
    sampled_loop_matrix,
)

OUT = Path(__file__).resolve().parent / "sampled_certificate.md"


def frozen_limit(design, l_range, rtol: float = 1e-3) -> float:
    """The largest Ts with every frozen sampled loop Schur stable on 400 lengths (bisection)."""
    ls = np.linspace(*l_range, 400)

    def stable(Ts):
        return all(max(abs(np.linalg.eigvals(sampled_loop_matrix(design, l, Ts)))) < 1 for l in ls)

    ok, bad = 1e-4, 1e-4
    while stable(bad):
        ok, bad = bad, 2 * bad
    while bad - ok > rtol * ok:
        mid = math.sqrt(ok * bad)
        ok, bad = (mid, bad) if stable(mid) else (ok, mid)
    return ok


def row(name, design, basis, rtol):
    t0 = time.perf_counter()
    try:
        Ts = max_certified_period(design, basis=basis, rtol=rtol)
        best = f"{1e3 * Ts:.1f} ms"
    except (ValueError, LMIError) as exc:
        Ts, best = math.nan, f"none at 1 ms ({type(exc).__name__})"
    wall = time.perf_counter() - t0
    try:
        at_1ms = certify_sampled(design, 1e-3, basis=basis).certificate
        figures = f"decay {at_1ms.decay:.3g} 1/s, cond {at_1ms.condition:.3g}"
    except LMIError as exc:
        figures = f"{type(exc).__name__}"
    # the rate bound certify_sampled uses by default: a scheduled design's own, else the package default
    rate = f"{getattr(design, 'rate_bound', default_rate_bound(design.l_range)):g} m/s"
    form = {("1", "l"): f"P0 + l P1, {rate}", ("1",): "constant P, any rate",
            RATIONAL_BASIS: f"Pm1/l + P0 + l P1, {rate}"}[tuple(basis)]
    return f"| {name} | {form} | {best} | {figures} | {wall:.1f} s |", Ts


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rtol", type=float, default=0.01)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore", LMISolverWarning)
    scenario = cc.paper_scenario()
    hinf, _ = scenario.designs()
    lpv = method_setup(scenario, "scheduled").hinf
    lines = ["# The sampled-data certificate: largest certified period", "",
             "`python benchmarks/bench_sampled_certificate.py` (paper scenario, l in [0.1, 0.7] m, ZOH, the "
             f"controller's integrator step; resolution {100 * args.rtol:g} %).", "",
             "| design | P(l) | largest certified Ts | certificate at 1 ms | time |", "|---|---|---|---|---|"]
    cases = [("H∞ (proposed)", hinf, ("1", "l")), ("H∞ (proposed)", hinf, ("1",)),
             ("scheduled LpvDesign", lpv, ("1", "l")), ("scheduled LpvDesign", lpv, ("1",)),
             ("scheduled LpvDesign", lpv, RATIONAL_BASIS)]
    for name, design, basis in cases:
        text, _ = row(name, design, basis, args.rtol)
        lines.append(text)
        print(text, flush=True)
    lines += ["", "Frozen limit (every frozen ZOH loop Schur stable, 400 lengths, 0.1 %): "
              f"H∞ {1e3 * frozen_limit(hinf, hinf.l_range):.1f} ms, "
              f"scheduled {1e3 * frozen_limit(lpv, lpv.l_range):.1f} ms."]
    print(lines[-1])
    OUT.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
