"""The package's methods against cranebench's five baselines, on cranebench's own bench.

Runs cranebench's PD, LQR, ZVD, SMC and HSMC (their published default
tuning) and the package's conventional (H∞), proposed (H∞ + MRAC),
scheduled (K(l) + MRAC with P(l)) and tracking (2-DOF trolley tracking, the
recommended one) methods
(:mod:`crane_control.cranebench_adapter`) over the SAME paired
Latin-hypercube realisations with cranebench's runner
(:func:`cranebench.run_campaign`) and its frozen metric module, on two
manoeuvres: cranebench's default (20 m in 20 s, no hoisting) and the same
with the payload lowered by a third of the nominal rope.

Writes ``cranebench_results.md`` (medians with bootstrap CIs, the paired
comparison against the best baseline per metric from cranebench's
``paired_summary``, the swing-bound count, the metric hash) and
``cranebench.png`` and the raw per-realisation metrics ``cranebench_metrics.json``
to the output directory (default: this folder).

Usage::

    PYTHONPATH=$PWD python benchmarks/bench_cranebench.py            # 8 realisations, 2 workers
    PYTHONPATH=$PWD python benchmarks/bench_cranebench.py --n 100 --workers 2
    # only the scheduled method; every other controller's metrics from the earlier run's JSON
    PYTHONPATH=$PWD python benchmarks/bench_cranebench.py --controllers scheduled \
        --reuse benchmarks/cranebench_metrics.json

With ``--reuse`` the earlier run must have the same design (``--n``,
``--seed``), ``--hoist-fraction`` and cranebench metric hash (checked); the
report says which controllers were reused.  The figure's trajectories
(realisation 0) are re-simulated for every controller.

One run takes about 2 s (cranebench's scalar runner) on an idle machine;
the default 8 realisations x 8 controllers x 2 manoeuvres take several
minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import cranebench  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from cranebench import METRIC_HASH, lhs_design, run_campaign, run_single  # noqa: E402
from cranebench.controllers import BASELINES  # noqa: E402
from cranebench.reference import Manoeuvre  # noqa: E402
from cranebench.runner import Campaign  # noqa: E402
from cranebench.stats import BOOTSTRAP, bound_sensitivity, clopper_pearson, paired_summary  # noqa: E402
from machine_info import describe  # noqa: E402
from scipy import stats as sps  # noqa: E402

from crane_control.cranebench_adapter import (  # noqa: E402
    BENCH_ADAPTATION_TIME,
    all_controllers,
    design_for_bench,
    hoisting_manoeuvre,
    peak_hoist_rate,
)

HERE = Path(__file__).resolve().parent
OURS = ("conventional", "proposed", "scheduled", "tracking")
METRICS = ("ise_pos", "final_pos_err", "peak_swing", "residual_swing", "effort", "chatter")
UNITS = {"ise_pos": "m² s", "final_pos_err": "m", "peak_swing": "deg", "residual_swing": "deg",
         "effort": "N² s", "chatter": "N"}
SWING_BOUND = Campaign().swing_bound_deg


def manoeuvres(hoist_fraction: float) -> dict[str, Manoeuvre]:
    return {"default": Manoeuvre(), "hoisting": hoisting_manoeuvre(hoist_fraction)}


@functools.lru_cache(maxsize=1)
def _controllers(hoist_fraction: float):
    designs = design_for_bench(manoeuvres=list(manoeuvres(hoist_fraction).values()))
    # a diverging controller is recorded (its run stopped as cranebench stops a diverging plant), not fatal
    return designs, all_controllers(designs, on_divergence="record")


def _campaign_job(tag: str, cname: str, n: int, seed: int, hoist_fraction: float, outdir: str):
    """One controller on one manoeuvre over the whole design, by cranebench's runner."""
    _, ctrls = _controllers(hoist_fraction)
    ctrl = ctrls[cname]
    camp = Campaign(name=f"{tag}_{cname}", manoeuvre=manoeuvres(hoist_fraction)[tag],
                    controllers={cname: ctrl})
    seen, first_run = len(getattr(ctrl, "divergences", ())), getattr(ctrl, "_run", -1) + 1
    t0 = time.perf_counter()
    packed = run_campaign(camp, lhs_design(n=n, seed=seed), outdir=outdir, progress=False)
    wall = time.perf_counter() - t0
    ledger = json.loads((Path(outdir) / f"{tag}_{cname}_ledger.json").read_text(encoding="utf-8"))
    # (realisation, time) of the runs in which our controller's own state became non-finite
    diverged = [(run - first_run, t) for run, t in getattr(ctrl, "divergences", [])[seen:]]
    return tag, cname, packed[cname], wall, ledger, diverged


def _trajectory_job(tag: str, cname: str, seed: int, hoist_fraction: float):
    """Realisation 0 of the design, for the figure."""
    _, ctrls = _controllers(hoist_fraction)
    design = lhs_design(n=1, seed=seed)
    camp = Campaign(manoeuvre=manoeuvres(hoist_fraction)[tag])
    _, (t, X, _) = run_single(ctrls[cname], camp, design.as_dicts()[0], int(design.wind_seeds[0]))
    return tag, cname, t[::10], np.degrees(X[::10, 2])


def _slowest_pole(designs) -> float:
    ls = np.linspace(*designs.l_range, 61)
    return float(max(designs.hinf.poles(l).real.max() for l in ls))


def median_ci(x: np.ndarray) -> tuple[float, float, float]:
    x = x[np.isfinite(x)]
    if x.size < 2 or np.ptp(x) == 0:
        m = float(np.median(x)) if x.size else float("nan")
        return m, m, m
    res = sps.bootstrap((x,), np.median, n_resamples=BOOTSTRAP["resamples"], method="percentile",
                        random_state=np.random.default_rng(BOOTSTRAP["seed"]))
    return float(np.median(x)), float(res.confidence_interval.low), float(res.confidence_interval.high)


def fmt(v: float) -> str:
    if not np.isfinite(v):
        return "nan"
    a = abs(v)
    if a != 0 and (a >= 1e4 or a < 1e-2):
        return f"{v:.2e}"
    return f"{v:.3g}"


def _scheduled_line(designs, hoist_fraction: float) -> list[str]:
    lpv, smrac = designs.lpv, designs.scheduled_mrac
    if lpv is None:
        return []
    ls = np.linspace(*lpv.l_range, 61)
    slowest = float(max(lpv.poles(l).real.max() for l in ls))
    peak_rate = peak_hoist_rate(list(manoeuvres(hoist_fraction).values()))
    return [
        f"  `scheduled` = K(l) = Y(l) X(l)^-1 of `design_lpv` with the package's defaults scaled to l_max = "
        f"{lpv.l_range[1]:g} m: rate bound {lpv.rate_bound:.4g} m/s (the hoisting manoeuvre's peak is "
        f"{peak_rate:.3g} m/s), decay {lpv.decay:.4g} 1/s, effort weight "
        f"{lpv.effort_weight:g}; γ∞ = {lpv.gamma:.4g}, max ‖K(l)‖ = {lpv.max_gain_norm():.3g} N per SI unit "
        f"(‖K‖ of the constant H∞ gain: {np.linalg.norm(designs.hinf.K):.3g}), slowest frozen pole Re s = "
        f"{slowest:.3f} 1/s; plus MRAC with P(l) = X(l)^-1 (σ-modification, τ_ad = {BENCH_ADAPTATION_TIME:g} s, "
        f"dead zone e_0 = {smrac.dead_zone:g}: the default is sized by static friction, which the bench's drive "
        "does not have). Not tuned for the bench.",
    ]


def _tracking_line(designs) -> list[str]:
    d = designs.tracking
    if d is None:
        return []
    return [
        f"  `tracking` (the README's recommendation, `cranebench_adapter.RECOMMENDED`) = 2-DOF "
        "u = u*(t) + K (x_s − x_s*(t)) with the trolley integrator and the nominal from the bench's trajectory "
        f"(`TrackingController`); K = {np.array2string(d.gain.K.ravel(), precision=4)} from `design_tracking` "
        f"(LQR at l = {d.l_design:.4g} m, Bryson's rule on tolerance {d.tolerance:g} m, swing "
        f"{np.degrees(d.swing_limit):.3g} deg, speed {d.speed:.4g} m/s, force {d.force_limit:.4g} N; no pole "
        "region); slowest frozen pole Re s = "
        f"{d.slowest_pole:.4f} 1/s, largest ZOH spectral radius at {d.control_period * 1e3:g} ms "
        f"{d.sampled_radius:.6f}. The tolerance is the knob of `cranebench_pareto.md`; the design uses the "
        "nominal crane only (cranebench's LQR is re-linearised on each realisation's true plant).",
    ]


def report(results, walls, ledgers, n, seed, hoist_fraction, total_wall, designs, reused=(),
           divergences=None) -> str:
    divergences = divergences or {}
    ours_all = [c for c in OURS if c in next(iter(results.values()))]
    run_note = (f"this run simulated {', '.join(f'`{c}`' for c in _run_names(results, reused))} in {total_wall:.0f} s; "
                f"the metrics of {', '.join(f'`{c}`' for c in reused)} are reused from the earlier run's "
                "`cranebench_metrics.json` (same design, seeds and metric hash; checked), their wall column shows "
                "that run's time where recorded" if reused else f"total wall time {total_wall:.0f} s")
    lines = [
        "# The package's methods on cranebench",
        "",
        "Generated by `benchmarks/bench_cranebench.py` "
        f"(`--n {n} --hoist-fraction {hoist_fraction:.4g}"
        + (f" --controllers {','.join(_run_names(results, reused))} --reuse cranebench_metrics.json" if reused else "")
        + f"`), cranebench {cranebench.__version__}, "
        f"frozen metric module `METRIC_HASH = {METRIC_HASH}`.",
        "",
        f"* Design: cranebench's paired Latin hypercube `lhs_design(n={n}, seed={seed})` (payload mass, "
        "rope length, swing damping, drive damping, mean wind), Kaimal wind, RK4 at "
        f"{Campaign().dt * 1e3:g} ms, control period {Campaign().control_dt * 1e3:g} ms, swing bound "
        f"{SWING_BOUND:g} deg; the same realisations for every controller.",
        "* Baselines: cranebench's PD, LQR, ZVD, SMC, HSMC with their default tuning.",
        f"* Ours (designed once on the nominal crane, rope range {designs.l_range[0]:g}-{designs.l_range[1]:g} m, "
        f"pole region scaled by κ = {designs.scale:.4f}): `conventional` = H∞ servo, "
        f"`proposed` = H∞ + MRAC (σ-modification, τ_ad = {BENCH_ADAPTATION_TIME:g} s)"
        + (", `scheduled` (below)." if designs.lpv is not None else "."),
        f"  K = {np.array2string(designs.hinf.K.ravel(), precision=4)} (u = K x_s, N per SI unit), "
        f"γ∞ = {designs.hinf.gamma:.4g}.",
        f"  Slowest frozen closed-loop pole over the rope range: Re s = {_slowest_pole(designs):.3f} 1/s "
        "(the pole region's decay bound scaled from the laboratory crane); the servo acts on the "
        "integrated load-position error only, with no reference feedforward, so it lags the 20 s transfer.",
        *_scheduled_line(designs, hoist_fraction),
        *_tracking_line(designs),
        f"* Machine: {describe(('cranebench', 'control', 'numpy', 'scipy'))}; "
        f"{run_note}.",
        "",
    ]
    lines += ["## Summary", ""]
    for tag, per in results.items():
        ok = {c: (int(np.nansum(per[c]["bound_ok"])), int(np.isfinite(per[c]["bound_ok"]).sum())) for c in per}
        over = [f"{c} {n - k}/{n}" for c, (k, n) in ok.items() if k < n]
        wins = {c: [m for m in METRICS
                    if all(np.nanmedian(per[c][m]) <= np.nanmedian(per[b][m]) for b in BASELINES)] for c in ours_all}
        lines.append(
            f"* `{tag}`: our methods stay inside the {SWING_BOUND:g} deg swing bound on "
            + ", ".join(f"{ok[c][0]}/{ok[c][1]} (`{c}`)" for c in ours_all)
            + " realisations; realisations over the bound: " + (", ".join(over) if over else "none") + ". "
            + " ".join(f"`{c}` has the lowest median of all controllers on {', '.join(w) if w else 'no metric'};"
                       for c, w in wins.items())
            + " on every other metric at least one baseline is better (listed per manoeuvre below).")
    lines.append("")
    for tag, per in results.items():
        man = manoeuvres(hoist_fraction)[tag]
        lines += [f"## Manoeuvre `{tag}` (distance {man.distance:g} m, hoist {man.hoist:g} m)", "",
                  "Median [95 % bootstrap CI of the median] over the realisations; lower is better.", ""]
        names = list(per)
        lines.append("| controller | " + " | ".join(f"{m} [{UNITS[m]}]" for m in METRICS)
                     + " | within swing bound | wall [s] |")
        lines.append("|---" * (len(METRICS) + 3) + "|")
        for c in names:
            cells = []
            for m in METRICS:
                med, lo, hi = median_ci(per[c][m])
                cells.append(f"{fmt(med)} [{fmt(lo)}, {fmt(hi)}]")
            ok = per[c]["bound_ok"]
            k = int(np.nansum(ok))
            nn = int(np.isfinite(ok).sum())
            lo, hi = clopper_pearson(k, nn) if nn else (float("nan"), float("nan"))
            diverged = int(np.sum(~np.isfinite(per[c]["ise_pos"])))
            note = f" ({diverged} diverged)" if diverged else ""
            stopped = divergences.get((tag, c), [])
            if stopped:
                note += (f" ({len(stopped)} stopped: controller state non-finite at "
                         + ", ".join(f"t = {t:.2f} s in #{i}" for i, t in stopped)
                         + "; cranebench scores a run up to the instant it diverges)")
            cells.append(f"{k}/{nn} [{lo:.2f}, {hi:.2f}]{note}")
            wall = walls.get((tag, c), float("nan"))
            cells.append(f"{wall:.0f}" if np.isfinite(wall) else "–")
            lines.append(f"| {c} | " + " | ".join(cells) + " |")
        lines += ["", "Paired comparison with the best baseline per metric (lowest median), cranebench "
                  "`paired_summary(ours, best)`: mean difference ours − best [95 % percentile bootstrap CI], "
                  "win rate = fraction of realisations where ours is lower, Wilcoxon p.", "",
                  "| method | metric | best baseline | mean diff [CI] | win rate | Wilcoxon p |",
                  "|---|---|---|---|---|---|"]
        losses = []
        for ours in ours_all:
            for m in METRICS:
                best = min(BASELINES, key=lambda b, m=m: np.nanmedian(per[b][m]))
                s = paired_summary(per[ours][m], per[best][m])
                lines.append(f"| {ours} | {m} | {best} | {fmt(s['mean_diff'])} [{fmt(s['ci_low'])}, "
                             f"{fmt(s['ci_high'])}] | {s['win_rate']:.2f} | {fmt(s['wilcoxon_p'])} |")
                beaten_by = [b for b in BASELINES if np.nanmedian(per[b][m]) < np.nanmedian(per[ours][m])]
                if beaten_by:
                    losses.append(f"* `{ours}` on `{m}`: beaten (lower median) by {', '.join(beaten_by)}.")
        sens = {c: bound_sensitivity(per[c]["peak_swing"]) for c in ours_all}
        lines += ["", "Swing-bound sensitivity (realisations with peak swing <= threshold [deg]): "
                  + "; ".join(f"`{c}` {sens[c]}" for c in ours_all), "", "Where a baseline beats our methods:", ""]
        lines += losses or ["* nowhere."]
        lines.append("")
    lines += ["## Ledgers", "", "cranebench wrote one ledger per (manoeuvre, controller) run here; all record "
              f"`metric_hash = {sorted({lg['metric_hash'] for lg in ledgers.values()})}`, "
              f"design seed {seed}, wind seeds {ledgers[next(iter(ledgers))]['wind_seeds']}.", ""]
    return "\n".join(lines)


def _run_names(results, reused) -> list[str]:
    return [c for c in next(iter(results.values())) if c not in reused]


def load_reused(path: Path, n: int, seed: int, hoist_fraction: float, names) -> tuple[dict, dict]:
    """Metrics (and walls, where recorded) of ``names`` from an earlier run's JSON, checked to be comparable."""
    raw = json.loads(Path(path).read_text(encoding="utf-8"))
    mine = {"metric_hash": METRIC_HASH, "n": n, "seed": seed}
    for key, value in mine.items():
        if raw.get(key) != value:
            raise SystemExit(f"--reuse {path}: its {key} is {raw.get(key)!r}, this run's is {value!r}")
    if not math.isclose(float(raw.get("hoist_fraction", math.nan)), hoist_fraction, rel_tol=1e-12):
        raise SystemExit(f"--reuse {path}: its hoist_fraction is {raw.get('hoist_fraction')!r}, "
                         f"this run's is {hoist_fraction!r}")
    results, walls = {}, {}
    for tag, by_ctrl in raw["metrics"].items():
        missing = [c for c in names if c not in by_ctrl]
        if missing:
            raise SystemExit(f"--reuse {path}: no metrics of {missing} for manoeuvre {tag!r}")
        results[tag] = {c: {m: np.array([np.nan if v is None else v for v in arr], dtype=float)
                            for m, arr in by_ctrl[c].items()} for c in names}
        for c in names:
            wall = raw.get("walls", {}).get(tag, {}).get(c)
            walls[(tag, c)] = float("nan") if wall is None else float(wall)
    return results, walls


def figure(results, trajectories, path: Path) -> None:
    tags = list(results)
    fig, axes = plt.subplots(2, len(tags) + 1, figsize=(5.0 * (len(tags) + 1), 8.0), squeeze=False)
    for j, tag in enumerate(tags):
        ax = axes[0, j]
        for cname, (t, sw) in trajectories[tag].items():
            lw = 2.0 if cname in OURS else 1.0
            ax.plot(t, sw, lw=lw, label=cname)
        for s in (SWING_BOUND, -SWING_BOUND):
            ax.axhline(s, color="k", ls="--", lw=0.8)
        ax.set(title=f"{tag}: swing of realisation 0", xlabel="t [s]", ylabel="θ [deg]")
        ax.legend(fontsize=7, ncol=2)
    names = list(next(iter(results.values())))
    for j, m in enumerate(("peak_swing", "ise_pos", "final_pos_err")):
        ax = axes[1, j] if j < len(tags) + 1 else None
        if ax is None:
            break
        for k, tag in enumerate(tags):
            for i, c in enumerate(names):
                v = results[tag][c][m]
                ax.scatter(np.full(v.size, i + 0.2 * (2 * k - 1)), v, s=10,
                           color=f"C{k}", label=tag if i == 0 else None, alpha=0.7)
        if m == "peak_swing":
            ax.axhline(SWING_BOUND, color="k", ls="--", lw=0.8)
        else:
            ax.set_yscale("log")
        ax.set_xticks(range(len(names)), names, rotation=30, fontsize=8)
        ax.set(title=m, ylabel=UNITS[m])
        ax.legend(fontsize=7)
    ax = axes[0, len(tags)]
    for k, tag in enumerate(tags):
        for i, c in enumerate(names):
            v = results[tag][c]["residual_swing"]
            ax.scatter(np.full(v.size, i + 0.2 * (2 * k - 1)), v, s=10, color=f"C{k}",
                       label=tag if i == 0 else None, alpha=0.7)
    ax.set_xticks(range(len(names)), names, rotation=30, fontsize=8)
    ax.set(title="residual_swing (last 5 s)", ylabel="deg")
    ax.legend(fontsize=7)
    for extra in axes[1, 3:]:
        extra.axis("off")
    fig.suptitle(f"cranebench {cranebench.__version__}, METRIC_HASH {METRIC_HASH}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8, help="realisations of the paired design (default 8)")
    ap.add_argument("--seed", type=int, default=lhs_design(n=1).seed, help="design seed (cranebench's default)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--hoist-fraction", type=float, default=1.0 / 3.0,
                    help="payload lowered by this fraction of the nominal rope in the hoisting manoeuvre")
    ap.add_argument("--controllers", default=None,
                    help="comma-separated controllers to simulate (default all: the five baselines and ours)")
    ap.add_argument("--reuse", type=Path, default=None,
                    help="an earlier run's cranebench_metrics.json: the controllers not simulated now are taken "
                         "from it (same --n, --seed, --hoist-fraction and metric hash)")
    ap.add_argument("--out", type=Path, default=HERE)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    designs, ctrls = _controllers(args.hoist_fraction)
    everyone = list(ctrls)
    run = everyone if args.controllers is None else [c.strip() for c in args.controllers.split(",") if c.strip()]
    unknown = [c for c in run if c not in ctrls]
    if unknown or not run:
        ap.error(f"--controllers {args.controllers!r}: unknown {unknown}; valid: {','.join(everyone)}")
    reused = [c for c in everyone if c not in run]
    if reused and args.reuse is None:
        ap.error(f"--controllers leaves out {reused}: give --reuse with an earlier run's metrics for them")
    tags = list(manoeuvres(args.hoist_fraction))
    results = {tag: {} for tag in tags}
    trajectories = {tag: {} for tag in tags}
    walls, ledgers = {}, {}
    if reused:
        old, old_walls = load_reused(args.reuse, args.n, args.seed, args.hoist_fraction, reused)
        walls.update(old_walls)
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(args.workers) as pool:
        jobs = [pool.submit(_campaign_job, tag, c, args.n, args.seed, args.hoist_fraction, tmp)
                for tag in tags for c in run]
        traj = [pool.submit(_trajectory_job, tag, c, args.seed, args.hoist_fraction) for tag in tags
                for c in everyone]
        fresh, divergences = {}, {}
        for f in jobs:
            tag, c, packed, wall, ledger, diverged = f.result()
            fresh[(tag, c)] = packed
            walls[(tag, c)] = wall
            ledgers[(tag, c)] = ledger
            divergences[(tag, c)] = diverged
            print(f"{tag:9s} {c:13s} {wall:6.1f} s", flush=True)
        for f in traj:
            tag, c, t, sw = f.result()
            trajectories[tag][c] = (t, sw)
    for tag in tags:  # the table's order: every controller as all_controllers lists them
        for c in everyone:
            results[tag][c] = fresh[(tag, c)] if c in run else old[tag][c]
    total = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    md = report(results, walls, ledgers, args.n, args.seed, args.hoist_fraction, total, designs, reused,
                divergences)
    (args.out / "cranebench_results.md").write_text(md, encoding="utf-8")
    figure(results, trajectories, args.out / "cranebench.png")
    raw = {"metric_hash": METRIC_HASH, "n": args.n, "seed": args.seed, "hoist_fraction": args.hoist_fraction,
           "metrics": {tag: {c: {m: [None if not np.isfinite(v) else float(v) for v in arr]
                                 for m, arr in per.items()} for c, per in by_ctrl.items()}
                       for tag, by_ctrl in results.items()},
           "walls": {tag: {c: (None if not np.isfinite(walls.get((tag, c), math.nan)) else walls[(tag, c)])
                           for c in everyone} for tag in tags},
           "divergences": {tag: {c: divergences.get((tag, c), []) for c in run} for tag in tags},
           "simulated": run, "reused": reused}
    (args.out / "cranebench_metrics.json").write_text(json.dumps(raw, indent=1), encoding="utf-8")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
