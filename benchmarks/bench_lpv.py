"""Timings and figures of the gain-scheduled design (crane_control.lpv).

Run from the repository root::

    python benchmarks/bench_lpv.py            # certificates and designs
    python benchmarks/bench_lpv.py --scenario  # plus the paper scenario with the scheduled gain alone
    python benchmarks/bench_lpv.py --scheduled # the "scheduled" method (K(l) + MRAC with P(l)) vs "proposed"
    python benchmarks/bench_lpv.py --sampled   # both methods sampled at 1 kHz with 4096-count encoders

Prints the certified γ of the default constant gain (rate-bounded, frozen,
constant P), the wall times, the scheduled designs' γ, max ||K(l)||, frozen
poles and, with ``--scenario``, the paper-scenario metrics with exact
stick-slip friction.
"""

from __future__ import annotations

import argparse
import time

import control as ct
import numpy as np

import crane_control as cc
from crane_control import lpv
from crane_control.hybrid import StateBounds, simulate_hybrid
from crane_control.metrics import metrics
from crane_control.mrac import design_mrac
from crane_control.sampled import simulate_sampled
from crane_control.scheduled_mrac import design_scheduled_mrac, scheduled_loop
from crane_control.simulate import closed_loop, initial_state

REPEAT = 3


def gain_only_loop(scenario, design, friction="exact"):
    """The paper loop with a gain alone (no MRAC): scheduled (LpvDesign) or constant."""
    if isinstance(design, lpv.LpvDesign):
        return scheduled_loop(scenario, design, friction=friction, adaptive=False)
    return closed_loop(scenario, method="conventional", friction=friction, hinf=design)


def _hybrid(sys, scenario):
    return simulate_hybrid(sys, scenario.timepts, None, initial_state(sys, scenario), method=scenario.method,
                           rtol=scenario.rtol, atol=scenario.atol, max_step=scenario.max_step,
                           bounds=StateBounds.from_scenario(scenario))


def run_scenario(design, scenario=None):
    scenario = scenario or cc.paper_scenario()
    sys = gain_only_loop(scenario, design)
    t0 = time.perf_counter()
    resp = _hybrid(sys, scenario)
    wall = time.perf_counter() - t0
    m = metrics(resp, scenario)
    m["peak_l_dot"] = float(np.max(np.abs(resp.outputs["l_dot"])))
    m["wall_time"] = wall
    return m


def run_method(sys, scenario, repeat=2):
    """One block-path run with exact friction: metrics (hunting ones included), wall time (best of ``repeat``)."""
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        resp = _hybrid(sys, scenario)
        walls.append(time.perf_counter() - t0)
    m = metrics(resp, scenario)
    m["peak_l_dot"] = float(np.max(np.abs(resp.outputs["l_dot"])))
    m["wall_time"] = min(walls)
    return m


def scheduled_method(lpv_design=None):
    scenario = cc.paper_scenario()
    lpv_design = lpv_design or lpv.design_lpv(scenario.nominal_params)
    t0 = time.perf_counter()
    smrac = design_scheduled_mrac(lpv_design, scenario.nominal_params)
    print(f"design_scheduled_mrac: {time.perf_counter() - t0:.3f} s; dead zone {smrac.dead_zone:.4g}, "
          f"certified decay {smrac.certificate.decay:g} 1/s (SOS max {smrac.certificate.decay_sos:.4g}), "
          f"re-check {smrac.certificate.check()}")
    for label, mrac, repeat in (("scheduled (dead zone)", smrac, 2),
                                ("scheduled, plain eq. (22)", design_scheduled_mrac(lpv_design, dead_zone=None), 1)):
        m = run_method(scheduled_loop(scenario, lpv_design, mrac), scenario, repeat)
        print(f"paper scenario, {label}: " + ", ".join(f"{k} {v:.4g}" for k, v in m.items()))
    m = run_method(closed_loop(scenario, method="proposed", friction="exact"), scenario)
    print("paper scenario, proposed (block path): " + ", ".join(f"{k} {v:.4g}" for k, v in m.items()))


def sampled_methods():
    scenario = cc.paper_scenario()
    lpv_design = lpv.design_lpv(scenario.nominal_params, certify=False)
    hinf, _ = scenario.designs()
    for tau in (0.01, 0.1):
        for counts in (None, 4096):
            for method, design, mrac in (
                    ("scheduled", lpv_design, design_scheduled_mrac(lpv_design, adaptation_time=tau)),
                    ("proposed", hinf, design_mrac(hinf, scenario.nominal_params, adaptation_time=tau))):
                run = simulate_sampled(scenario, method, design, mrac, counts=counts,
                                       tau_v=0.0 if counts is None else 2e-3)
                head = f"sampled 1 kHz, {method}, counts {counts}, adaptation_time {tau}: "
                if not run.success:  # a diverging loop is a figure too
                    print(head + f"FAILED ({run.message})"[:300])
                    continue
                m = metrics(run, scenario)
                print(head + ", ".join(f"{k} {v:.4g}" for k, v in m.items()) + f", wall {run.wall_time:.1f} s")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", action="store_true")
    ap.add_argument("--scheduled", action="store_true")
    ap.add_argument("--sampled", action="store_true")
    args = ap.parse_args()
    if args.scheduled or args.sampled:
        if args.scheduled:
            scheduled_method()
        if args.sampled:
            sampled_methods()
        if not args.scenario:
            return
    d = cc.design_hinf()
    print("default constant gain K =", np.round(d.K, 4))
    for rho, basis in ((0.4, ("1/l", "1", "l")), (1e-6, ("1/l", "1", "l")), (0.4, ("1",))):
        walls = []
        for _ in range(REPEAT):
            t = time.perf_counter()
            c = lpv.certify_lpv(d, rate_bound=rho, basis=basis)
            walls.append(time.perf_counter() - t)
        print(f"certify_lpv(rate_bound={rho:g}, basis={basis}): gamma = {c.gamma:.5g}  "
              f"(best of {REPEAT}: solve {c.solve_time:.3f} s, total with 400-point re-check {min(walls):.3f} s)")
    ls = np.linspace(0.1, 0.7, 400)
    worst = max(ct.linfnorm(ct.ss(*_gzw(d, l)))[0] for l in ls)
    print(f"frozen-grid worst ||G_zw||_inf (ct.linfnorm, 400 lengths): {worst:.5g}")
    designs = []
    for ew, decay in ((1.0, 2.0), (0.3, 2.0), (0.1, 2.0)):
        walls = []
        for _ in range(REPEAT):
            t = time.perf_counter()
            D = lpv.design_lpv(effort_weight=ew, decay=decay)
            walls.append(time.perf_counter() - t)
        wall = min(walls)
        poles = np.concatenate([D.poles(l) for l in ls[::20]])
        print(f"design_lpv(effort_weight={ew:g}, decay={decay:g}): gamma = {D.gamma:.4g}, "
              f"max||K(l)|| = {D.max_gain_norm():.4g} ({D.max_gain_norm() / np.linalg.norm(d.K):.0f}x today's), "
              f"slowest frozen pole Re {poles.real.max():.3f}, fastest |s| {np.abs(poles).max():.1f}; "
              f"synthesis {D.solve_time:.3f} s, total with certificate {wall:.3f} s (best of {REPEAT})")
        designs.append(((ew, decay), D))
    if args.scenario:
        for (ew, decay), D in designs:
            m = run_scenario(D)
            print(f"paper scenario, scheduled gain alone (effort_weight={ew:g}, decay={decay:g}): "
                  + ", ".join(f"{k} {v:.4g}" for k, v in m.items()))
        m = run_scenario(d)
        print("paper scenario, default constant gain through the same block: "
              + ", ".join(f"{k} {v:.4g}" for k, v in m.items()))


def _gzw(d, l):
    A_s, B_s, B_ef, _ = cc.servo_matrices(d.params, l)
    return A_s + B_s @ d.K, B_ef, d.Cz + d.Dz @ d.K, np.zeros((d.Cz.shape[0], 1))


if __name__ == "__main__":
    main()
