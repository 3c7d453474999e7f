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
from crane_control.blocks import (
    CLOSED_LOOP_OUTPUTS,
    closed_loop,
    current_summer,
    hoist_servo,
    reference_generator,
    servo_augmentation,
)
from crane_control.hybrid import simulate_hybrid
from crane_control.metrics import metrics
from crane_control.mrac import design_mrac
from crane_control.plant import jib_crane
from crane_control.sampled import simulate_sampled
from crane_control.scheduled_mrac import design_scheduled_mrac, scheduled_loop
from crane_control.simulate import initial_state

REPEAT = 3


def gain_only_loop(scenario, design, friction="exact"):
    """The paper loop with the scheduled gain alone (no MRAC), wired as blocks.closed_loop does."""
    nominal = scenario.nominal_params
    blocks = [
        jib_crane(scenario.params, friction=friction, name="crane", v_band=scenario.v_band,
                  v_smooth=scenario.v_smooth),
        servo_augmentation(),
        lpv.scheduled_gain_block(design, name="hinf"),
        hoist_servo(nominal, omega=scenario.hoist_omega, zeta=scenario.hoist_zeta),
        reference_generator(scenario.position_reference, scenario.rope),
        current_summer(adaptive=False),
    ]
    outputs = list(CLOSED_LOOP_OUTPUTS)
    outlist = ["servo.x_s[4]" if s == "x_e" else s for s in outputs]
    return ct.interconnect(blocks, inplist=[], outlist=outlist, outputs=outputs, name="lpv_loop",
                           warn_duplicate=False)


def run_scenario(design, scenario=None):
    scenario = scenario or cc.paper_scenario()
    sys = gain_only_loop(scenario, design)
    x0 = initial_state(sys, scenario)
    t0 = time.perf_counter()
    resp = simulate_hybrid(sys, scenario.timepts, None, x0, method=scenario.method, rtol=scenario.rtol,
                           atol=scenario.atol, max_step=scenario.max_step)
    wall = time.perf_counter() - t0
    resp.scenario = scenario
    m = metrics(resp, scenario)
    l_dot = np.asarray(resp.outputs[list(resp.output_labels).index("l_dot")])
    m["peak_l_dot"] = float(np.max(np.abs(l_dot)))
    m["wall_time"] = wall
    return m


def _after_settling(t, current, switch_times, ts):
    after = t >= ts
    return {"switches_after_settling": int(np.sum(np.asarray(switch_times) > ts)),
            "peak_current_after_settling": float(np.abs(current[after]).max()) if after.any() else float("nan"),
            "rms_current_after_settling": float(np.sqrt(np.mean(current[after] ** 2))) if after.any() else float("nan"),
            "peak_current_transfer": float(np.abs(current[~after]).max())}


def run_method(sys, scenario, repeat=2):
    """One block-path run with exact friction: metrics, after-settling figures, wall time (best of ``repeat``)."""
    x0 = initial_state(sys, scenario)
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        resp = simulate_hybrid(sys, scenario.timepts, None, x0, method=scenario.method, rtol=scenario.rtol,
                               atol=scenario.atol, max_step=scenario.max_step)
        walls.append(time.perf_counter() - t0)
    resp.scenario = scenario
    m = metrics(resp, scenario)
    labels = list(resp.output_labels)
    m.update(_after_settling(resp.time, np.asarray(resp.outputs[labels.index("I_t")]), resp.switch_times,
                             m["settling_time"]))
    m["peak_l_dot"] = float(np.max(np.abs(resp.outputs[labels.index("l_dot")])))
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
                try:
                    run = simulate_sampled(scenario, method, design, mrac, counts=counts,
                                           tau_v=0.0 if counts is None else 2e-3)
                except Exception as exc:  # a diverging loop is a figure too
                    print(f"sampled 1 kHz, {method}, counts {counts}, adaptation_time {tau}: FAILED ({exc})"[:300])
                    continue
                m = metrics(run.response, scenario)
                r = run.response
                m.update(_after_settling(r.time, np.asarray(r.outputs[list(r.output_labels).index("I_t")]),
                                         run.switch_times, m["settling_time"]))
                print(f"sampled 1 kHz, {method}, counts {counts}, adaptation_time {tau}: "
                      + ", ".join(f"{k} {v:.4g}" for k, v in m.items()) + f", wall {run.wall_time:.1f} s")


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
