"""Timings and figures of the gain-scheduled design (crane_control.lpv).

Run from the repository root::

    python benchmarks/bench_lpv.py            # certificates and designs
    python benchmarks/bench_lpv.py --scenario  # plus the paper scenario with the scheduled gain alone
    python benchmarks/bench_lpv.py --scheduled # the "scheduled" method (K(l) + MRAC with P(l)) vs "proposed"
    python benchmarks/bench_lpv.py --sampled   # both methods sampled at 1 kHz with 4096-count encoders
                                               # (writes benchmarks/RESULTS_sampled.md)
    python benchmarks/bench_lpv.py --sampled-eig  # why the explicit adaptive step chatters (linearised)

Prints the certified γ of the default constant gain (rate-bounded, frozen,
constant P), the wall times, the scheduled designs' γ, max ||K(l)||, frozen
poles and, with ``--scenario``, the paper-scenario metrics with exact
stick-slip friction.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import time

import control as ct
import numpy as np
import scipy.linalg
from machine_info import describe

import crane_control as cc
from crane_control import lpv
from crane_control.hybrid import StateBounds, simulate_hybrid
from crane_control.metrics import metrics
from crane_control.sampled import simulate_sampled
from crane_control.scheduled_mrac import design_scheduled_mrac
from crane_control.simulate import closed_loop, initial_state

REPEAT = 3


def gain_only_loop(scenario, design, friction="exact"):
    """The paper loop with a gain alone (no MRAC): scheduled (LpvDesign) or constant."""
    if isinstance(design, lpv.LpvDesign):
        return closed_loop(scenario, "scheduled_hinf", friction=friction, hinf=design)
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
    lpv_design = lpv_design or lpv.design_lpv(scenario.nominal_crane)
    t0 = time.perf_counter()
    smrac = design_scheduled_mrac(lpv_design, scenario.nominal_crane)
    print(f"design_scheduled_mrac: {time.perf_counter() - t0:.3f} s; dead zone {smrac.dead_zone:.4g}, "
          f"certified decay {smrac.certificate.decay:g} 1/s (SOS max {smrac.certificate.decay_sos:.4g}), "
          f"re-check {smrac.certificate.check()}")
    for label, mrac, repeat in (("scheduled (dead zone)", smrac, 2),
                                ("scheduled, plain eq. (22)", design_scheduled_mrac(lpv_design, dead_zone=None), 1)):
        m = run_method(closed_loop(scenario, "scheduled", hinf=lpv_design, mrac=mrac), scenario, repeat)
        print(f"paper scenario, {label}: " + ", ".join(f"{k} {v:.4g}" for k, v in m.items()))
    m = run_method(closed_loop(scenario, method="proposed", friction="exact"), scenario)
    print("paper scenario, proposed (block path): " + ", ".join(f"{k} {v:.4g}" for k, v in m.items()))


SAMPLED_CASES = (
    # (label, method, k_max, counts, velocity, adaptation_step, horizon), in the order they are run
    ("scheduled", "scheduled", None, None, "exact", "semi-implicit", 10.0),
    ("scheduled", "scheduled", None, 4096, "observer", "semi-implicit", 10.0),
    ("proposed", "proposed", None, None, "exact", "semi-implicit", 10.0),
    ("proposed", "proposed", None, 4096, "observer", "semi-implicit", 10.0),
    ("scheduled, k_max 200", "scheduled", 200.0, 4096, "observer", "semi-implicit", 10.0),
    ("scheduled, k_max 200", "scheduled", 200.0, None, "exact", "semi-implicit", 10.0),
    ("scheduled, k_max 300", "scheduled", 300.0, 4096, "observer", "semi-implicit", 10.0),
    ("scheduled, k_max 300", "scheduled", 300.0, None, "exact", "semi-implicit", 10.0),
    # the old discretisation and the naive velocity, for comparison (short: they break early)
    ("scheduled, explicit step", "scheduled", None, None, "exact", "explicit", 1.2),
    ("scheduled, finite difference", "scheduled", None, 4096, "difference", "semi-implicit", 1.2),
)
SAMPLED_COLUMNS = ("settling_time", "overshoot", "residual_swing", "final_error", "peak_current",
                   "switches_after_settling", "peak_current_after_settling")


def sampled_case(case):
    """One sampled run of :data:`SAMPLED_CASES` (in a worker process): its metrics, max ||K(l)||, wall time."""
    label, method, k_max, counts, velocity, step, horizon = case
    scenario = cc.paper_scenario(horizon=horizon)
    if method == "scheduled":
        lpv_design = lpv.design_lpv(scenario.nominal_crane, scenario.l_range, certify=False, k_max=k_max)
        design, mrac = lpv_design, design_scheduled_mrac(lpv_design, scenario.nominal_crane)
        gain = lpv_design.max_gain_norm()
    else:
        design, mrac = scenario.designs()
        gain = float(np.linalg.norm(design.K))
    run = simulate_sampled(scenario, method, design, mrac, counts=counts, velocity=velocity, adaptation_step=step)
    m = metrics(run, scenario)
    if not run.success:  # a diverging loop is a figure too: its peak current before it stopped
        m["peak_current"] = float(np.nanmax(np.abs(run.outputs["I_t"])))
    return {"case": case, "metrics": m, "gain": gain, "success": run.success, "message": run.message,
            "wall": run.wall_time, "peak_I_first_3s": float(np.nanmax(np.abs(run.outputs["I_t"][run.time <= 3.0])))}


def sampled_eigenvalues(Ts_list=(2.5e-4, 5e-4, 1e-3, 2e-3)):
    """Growth rates of the sampled loop linearised at frozen l and φ, explicit vs semi-implicit adaptive step.

    State ``[x_s, x_r, Ŵ]``; plant ZOH, reference model exact, ``Ŵ`` stepped
    with the error of the sample (semi-implicit: the current uses the updated
    weights; explicit: the previous ones).  ``φ = (x_e², 1, 0.3)`` frozen.
    Prints ``max Re(ln z) / Ts`` over the modes that move (the two weight
    directions orthogonal to φ stay at z = 1) and the continuous loop's.
    """
    scenario = cc.paper_scenario()
    p = scenario.nominal_crane
    hinf, mrac = scenario.designs()
    d = lpv.design_lpv(p, scenario.l_range, certify=False)
    smrac = design_scheduled_mrac(d, p)
    cases = (("proposed", lambda l: hinf.K, lambda l: mrac.P, mrac.Gamma),
             ("scheduled", lambda l: d.K(l), smrac.P, smrac.Gamma))
    for name, K_of, P_of, G in cases:
        for l in (0.1, 0.4, 0.7):
            A, B, _, _ = cc.servo_matrices(p, l)
            K, P = K_of(l), P_of(l)
            for x_e in (0.05, 0.3, 0.5):
                phi = np.array([x_e * x_e, 1.0, 0.3])
                q = (G @ phi)[:, None] @ (B.T @ P)
                Ac = np.zeros((13, 13))
                Ac[:5, :5] = A + B @ K
                Ac[:5, 10:] = -B @ phi[None, :]
                Ac[5:10, 5:10] = A + B @ K
                Ac[10:, :5], Ac[10:, 5:10] = q, -q
                ev = np.linalg.eigvals(Ac)
                cont = ev[np.abs(ev) > 1e-7].real.max()
                rates = {}
                for step in ("explicit", "semi-implicit"):
                    out = []
                    for Ts in Ts_list:
                        F = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, 6))]]) * Ts)
                        Phi, Gam = F[:5, :5], F[:5, 5:]
                        Ad = np.zeros((13, 13))
                        Ad[5:10, 5:10] = scipy.linalg.expm((A + B @ K) * Ts)
                        Ad[10:, 10:] = np.eye(3)
                        Ad[10:, :5], Ad[10:, 5:10] = Ts * q, -Ts * q
                        Ad[:5, :5] = Phi + Gam @ K
                        if step == "explicit":
                            Ad[:5, 10:] = -Gam @ phi[None, :]
                        else:
                            Ad[:5, :] += -Gam @ phi[None, :] @ Ad[10:, :]
                        z = np.linalg.eigvals(Ad)
                        z = z[np.abs(z - 1) > 1e-7]
                        out.append(float((np.log(z.astype(complex)) / Ts).real.max()))
                    rates[step] = out
                print(f"{name:9s} l={l:.1f} x_e={x_e:.2f}: continuous {cont:6.2f} 1/s | Ts {list(Ts_list)} s: "
                      f"explicit {np.round(rates['explicit'], 1)}, semi-implicit {np.round(rates['semi-implicit'], 1)}")


def _sampled_row(res):
    label, method, k_max, counts, velocity, step, horizon = res["case"]
    m = res["metrics"]
    sensing = "exact" if counts is None else f"{counts} counts, {velocity}"
    status = "ok" if res["success"] else "FAILED: " + res["message"][:100].replace("|", "/")
    cells = [f"{m[c]:.4g}" if c != "switches_after_settling" else f"{m[c]:.0f}" for c in SAMPLED_COLUMNS]
    return (f"| {label} | {sensing} | {step} | {horizon:g} | {res['gain']:.0f} | " + " | ".join(cells)
            + f" | {res['wall']:.0f} | {status} |")


def _write_sampled_table(out, results, workers, load0, load1):
    machine = describe(("control", "numpy", "scipy"))
    head = ("| method | measurements | adaptive step | horizon [s] | max ‖K‖ | settling [s] | overshoot [m] | "
            "residual swing [rad] | final error [m] | peak current [A] | switches after settling | "
            "peak current after settling [A] | wall [s] | run |")
    rows = [_sampled_row(results[c]) for c in SAMPLED_CASES if c in results]
    text = "\n".join([
        "## Sampled at 1 kHz with encoders: the paper scenario, exact stick-slip friction",
        "",
        f"Machine: {machine}; {workers} runs at a time, load average {load0[0]:.2f} before and "
        f"{load1[0]:.2f} after (a shared machine: wall times are indicative only).",
        "Command: `python benchmarks/bench_lpv.py --sampled` (metrics from `crane_control.metrics`; "
        f"{len(rows)} of {len(SAMPLED_CASES)} cases).",
        "",
        "Ts = 1 ms, zero-order hold.  Encoders: 4096 counts per revolution on the trolley pinion and the swing "
        "axis, floored to the count.  'observer': the velocity observer (`design_velocity_observer` defaults); "
        "'difference': backward differences through a 2 ms low-pass; 'exact': the plant's own velocities.  "
        "'semi-implicit': the weights are updated with the sample's error before the current is computed; "
        "'explicit': the current uses the previous weights.  The paper's adaptive gain (adaptation_time "
        "0.01 s) everywhere.  max ‖K‖: of K(l) over the rope range (constant K for proposed).  A run that stops "
        "early has NaN metrics and the peak current before it stopped.",
        "",
        head,
        "|" + "---|" * 14,
        *rows,
        "",
    ])
    with open(out, "w", encoding="utf-8") as f:
        f.write(text)


def sampled_methods(out="benchmarks/RESULTS_sampled.md", workers=2):
    """The paper scenario sampled at 1 kHz: exact measurements vs 4096-count encoders, the k_max sweep.

    The table is rewritten after every finished run, so an interrupted benchmark leaves what it measured.
    """
    load0 = os.getloadavg()
    results = {}
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(sampled_case, case): case for case in SAMPLED_CASES}
        for fut in concurrent.futures.as_completed(futures):
            res = fut.result()
            results[futures[fut]] = res
            print(_sampled_row(res), flush=True)
            _write_sampled_table(out, results, workers, load0, os.getloadavg())
    print(f"written {out}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", action="store_true")
    ap.add_argument("--scheduled", action="store_true")
    ap.add_argument("--sampled", action="store_true")
    ap.add_argument("--sampled-eig", action="store_true")
    ap.add_argument("--workers", type=int, default=2, help="parallel runs of --sampled")
    args = ap.parse_args()
    if args.scheduled or args.sampled or args.sampled_eig:
        if args.scheduled:
            scheduled_method()
        if args.sampled_eig:
            sampled_eigenvalues()
        if args.sampled:
            sampled_methods(workers=args.workers)
        if not args.scenario:
            return
    d = cc.design_hinf()
    print("default constant gain K =", np.round(d.K, 4))
    for rho, basis in ((0.4, ("1/l", "1", "l")), (1e-6, ("1/l", "1", "l")), (0.4, ("1",))):
        walls = []
        for _ in range(REPEAT):
            t = time.perf_counter()
            c = lpv.certify_lpv(d, rate_bound=rho, basis=basis).certificate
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
    A_s, B_s, B_ef, _ = cc.servo_matrices(d.crane, l)
    return A_s + B_s @ d.K, B_ef, d.Cz + d.Dz @ d.K, np.zeros((d.Cz.shape[0], 1))


if __name__ == "__main__":
    main()
