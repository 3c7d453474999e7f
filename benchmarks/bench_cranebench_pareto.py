"""The tracking-to-sway family of the 2-DOF trolley tracking on cranebench, against its five baselines.

Sweeps the one knob of :func:`crane_control.cranebench_adapter.design_tracking`, the trolley tracking
tolerance, and runs each design (:class:`~crane_control.cranebench_adapter.TrackingController`) and
cranebench's PD, LQR, ZVD, SMC and HSMC over the same paired Latin-hypercube realisations, on both
manoeuvres (cranebench's default 20 m in 20 s, and the same lowering the payload by a third of the rope),
with cranebench's runner (``run_single``) and its frozen metric module.

Every controller is wrapped in a counter of the commands that cranebench's force slew limit changes
(the runner's own ``slew`` rule replayed on the horizontal channel), so "no step limited by the slew
limit" is measured, not assumed.

Writes ``cranebench_pareto.md`` (every controller's medians, the swing-bound count, divergences and
slew-limited steps), ``cranebench_pareto.png`` (median ISE against median peak swing, the family as a
curve and the baselines as points, one panel per manoeuvre) and ``cranebench_pareto.json`` (the
per-realisation metrics); with a ``--seed`` other than cranebench's default the names end in
``_seed<seed>``.

Usage::

    PYTHONPATH=$PWD python benchmarks/bench_cranebench_pareto.py              # n = 16, 2 workers
    PYTHONPATH=$PWD python benchmarks/bench_cranebench_pareto.py --n 4 --tolerances 0.05,0.5
    # the recommended point and the baselines on another design seed (out of sample)
    PYTHONPATH=$PWD python benchmarks/bench_cranebench_pareto.py --seed 7 --tolerances 0.2

One run takes 3-6 s (cranebench's scalar RK4 at 2 ms); the default family of six designs and five
baselines over 16 realisations and two manoeuvres takes about 15 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import cranebench  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from cranebench import METRIC_HASH, lhs_design, run_single  # noqa: E402
from cranebench.controllers import BASELINES, Controller  # noqa: E402
from cranebench.integrate import slew  # noqa: E402
from cranebench.reference import Manoeuvre  # noqa: E402
from cranebench.runner import Campaign  # noqa: E402
from machine_info import describe, load_average  # noqa: E402

from crane_control.cranebench_adapter import (  # noqa: E402
    DEFAULT_TRACKING_TOLERANCE,
    RECOMMENDED,
    TrackingController,
    crane_parameters,
    design_tracking,
    hoisting_manoeuvre,
)

HERE = Path(__file__).resolve().parent
TOLERANCES = (0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
SWING_BOUND = Campaign().swing_bound_deg
METRICS = ("ise_pos", "final_pos_err", "peak_swing", "residual_swing", "chatter")
UNITS = {"ise_pos": "m² s", "final_pos_err": "m", "peak_swing": "deg", "residual_swing": "deg", "chatter": "N"}


class SlewCounter(Controller):
    """Passes ``inner``'s commands through and counts those the runner's slew limit changes (channel 0)."""

    def __init__(self, inner: Controller) -> None:
        self.inner = inner
        self.name = inner.name

    def reset(self, plant, manoeuvre) -> None:
        super().reset(plant, manoeuvre)
        self.inner.reset(plant, manoeuvre)
        self.limited = 0
        self._u: np.ndarray | None = None
        self._rate = getattr(plant.p, "u_rate", None)

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        cmd = np.asarray(self.inner(t, x), dtype=float)
        if self._u is None or self._rate is None:  # the runner's first command is applied as it is
            self._u = cmd.copy()
            return cmd
        applied = slew(cmd, self._u, self._rate, Campaign().control_dt)
        self.limited += int(abs(applied[0] - cmd[0]) > 1e-9 * max(1.0, abs(cmd[0])))
        self._u = applied
        return cmd


def manoeuvres() -> dict[str, Manoeuvre]:
    return {"default": Manoeuvre(), "hoisting": hoisting_manoeuvre()}


def controller(name: str) -> Controller:
    if name in BASELINES:
        return BASELINES[name]()
    tol = float(name.split("=", 1)[1])
    return TrackingController(design_tracking(tolerance=tol), crane_parameters(), name=name,
                              on_divergence="record")


def job(args):
    """One controller on one realisation of one manoeuvre."""
    cname, tag, i, n, seed = args
    design = lhs_design(n=n, seed=seed)
    counter = SlewCounter(controller(cname))
    t0 = time.perf_counter()
    metrics, (t, _, _) = run_single(counter, Campaign(manoeuvre=manoeuvres()[tag]), design.as_dicts()[i],
                                    int(design.wind_seeds[i]))
    diverged = bool(getattr(counter.inner, "divergences", [])) or metrics is None
    horizon = manoeuvres()[tag].t_total
    if metrics is None or t[-1] < horizon - 0.1:  # cranebench stops a run at a non-finite state
        diverged = True
    return cname, tag, i, metrics, counter.limited, diverged, time.perf_counter() - t0


def median(values) -> float:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    return float(np.median(v)) if v.size else math.nan


def fmt(v: float) -> str:
    if not np.isfinite(v):
        return "nan"
    a = abs(v)
    return f"{v:.2e}" if a != 0 and (a >= 1e4 or a < 1e-2) else f"{v:.3g}"


def summarise(rows: dict) -> dict:
    """Per manoeuvre and controller: medians, bound count, divergences, slew-limited steps."""
    out: dict = {}
    for (cname, tag), runs in rows.items():
        ms = [r[0] for r in runs]
        s = {m: median([x[m] if x else math.nan for x in ms]) for m in METRICS}
        s["within_bound"] = sum(1 for x in ms if x and x["peak_swing"] <= SWING_BOUND)
        s["in_bound"] = [bool(x and x["peak_swing"] <= SWING_BOUND) for x in ms]
        s["diverged"] = sum(1 for r in runs if r[2])
        s["slew_limited"] = sum(r[1] for r in runs)
        s["n"] = len(runs)
        out.setdefault(tag, {})[cname] = s
    return out


def report(summary: dict, names: list[str], n: int, seed: int, wall: float) -> str:
    lqr_ok = {tag: summary[tag]["LQR"]["in_bound"] for tag in summary}
    lines = [
        "# The tracking-to-sway family on cranebench",
        "",
        f"Generated by `benchmarks/bench_cranebench_pareto.py` (`--n {n} --seed {seed}`), cranebench "
        f"{cranebench.__version__}, frozen metric module `METRIC_HASH = {METRIC_HASH}`.",
        "",
        f"* Family: `design_tracking(tolerance=e)` for e in {', '.join(f'{t:g}' for t in TOLERANCES)} m, each run "
        "by `TrackingController` (u = u*(t) + K (x_s − x_s*(t)), trolley integrator, nominal from the bench's "
        "trajectory, damped nominal swing ζ* = 0.7). The designs use the nominal crane only; every realisation's "
        "true parameters and wind are unknown to them. cranebench's LQR is re-linearised on each realisation's "
        "true plant.",
        f"* `{RECOMMENDED}` (the README's recommendation, `cranebench_adapter.RECOMMENDED`) is the family's "
        f"default point, e = {DEFAULT_TRACKING_TOLERANCE:g} m.",
        f"* Design: cranebench's paired Latin hypercube `lhs_design(n={n}, seed={seed})`, Kaimal wind, RK4 at "
        f"2 ms, control period 10 ms, swing bound {SWING_BOUND:g} deg; the same realisations for every controller.",
        "* \"slew-limited steps\": commands of the horizontal channel that cranebench's force slew limit "
        "(1.6e5 N/s) changed, summed over the realisations (the runner's `slew` rule replayed).",
        f"* Machine: {describe(('numpy', 'scipy', 'control', 'cranebench'))}; load average before the run "
        f"{load_average()}; {wall:.0f} s on 2 workers.",
        "",
    ]
    for tag, by_c in summary.items():
        lines += [f"## Manoeuvre `{tag}`", "",
                  "Medians over the realisations; lower is better.", "",
                  "| controller | " + " | ".join(f"{m} [{UNITS[m]}]" for m in METRICS)
                  + " | within swing bound | where LQR is within it | diverged | slew-limited steps |",
                  "|---" * (len(METRICS) + 5) + "|"]
        for cname in names:
            s = by_c[cname]
            kept = sum(1 for ok, lq in zip(s["in_bound"], lqr_ok[tag], strict=True) if ok or not lq)
            label = f"**{cname}**" if cname == f"e={DEFAULT_TRACKING_TOLERANCE:g}" else cname
            lines.append(f"| {label} | " + " | ".join(fmt(s[m]) for m in METRICS)
                         + f" | {s['within_bound']}/{s['n']} | {kept}/{s['n']} | {s['diverged']} | "
                         f"{s['slew_limited']} |")
        lines.append("")
    return "\n".join(lines)


def figure(summary: dict, names: list[str], path: Path) -> None:
    tags = list(summary)
    fig, axes = plt.subplots(1, len(tags), figsize=(6.0 * len(tags), 4.6), squeeze=False)
    family = [c for c in names if c.startswith("e=")]
    for ax, tag in zip(axes[0], tags, strict=True):
        by_c = summary[tag]
        xs = [by_c[c]["peak_swing"] for c in family]
        ys = [by_c[c]["ise_pos"] for c in family]
        ax.plot(xs, ys, "o-", color="C3", lw=2, label="tracking family (design_tracking)")
        for c, x, y in zip(family, xs, ys, strict=True):
            ax.annotate(c, (x, y), textcoords="offset points", xytext=(5, 4), fontsize=7)
        rec = f"e={DEFAULT_TRACKING_TOLERANCE:g}"
        ax.plot(by_c[rec]["peak_swing"], by_c[rec]["ise_pos"], "*", color="C3", ms=14,
                label=f"{RECOMMENDED} (recommended, {rec} m)")
        for k, c in enumerate(c for c in names if c in BASELINES):
            ax.plot(by_c[c]["peak_swing"], by_c[c]["ise_pos"], "s", color=f"C{k}", ms=7, label=c)
        ax.axvline(SWING_BOUND, color="k", ls="--", lw=0.8)
        ax.set_yscale("log")
        ax.set(title=f"cranebench `{tag}`: medians over the realisations", xlabel="median peak swing [deg]",
               ylabel="median ISE of the trolley position [m² s]")
        ax.legend(fontsize=7)
    fig.suptitle(f"cranebench {cranebench.__version__}, METRIC_HASH {METRIC_HASH}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16, help="realisations of the paired design (default 16)")
    ap.add_argument("--seed", type=int, default=lhs_design(n=1).seed, help="design seed (cranebench's default)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--tolerances", default=None, help="comma-separated tolerances [m] (default the family)")
    ap.add_argument("--out", type=Path, default=HERE)
    args = ap.parse_args(argv)
    global TOLERANCES
    if args.tolerances:
        TOLERANCES = tuple(float(v) for v in args.tolerances.split(","))
    if DEFAULT_TRACKING_TOLERANCE not in TOLERANCES:
        TOLERANCES = tuple(sorted((*TOLERANCES, DEFAULT_TRACKING_TOLERANCE)))
    names = list(BASELINES) + [f"e={t:g}" for t in TOLERANCES]
    t0 = time.perf_counter()
    rows: dict = {}
    jobs = [(c, tag, i, args.n, args.seed) for tag in manoeuvres() for c in names for i in range(args.n)]
    with ProcessPoolExecutor(args.workers) as pool:
        for cname, tag, i, metrics, limited, diverged, wall in pool.map(job, jobs):
            rows.setdefault((cname, tag), []).append((metrics, limited, diverged))
            print(f"{tag:9s} {cname:8s} #{i:2d} {wall:5.1f} s", flush=True)
    wall = time.perf_counter() - t0
    summary = summarise(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    md = report(summary, names, args.n, args.seed, wall)
    # cranebench's default design seed writes the README's files; another seed gets its own
    stem = "cranebench_pareto" + ("" if args.seed == lhs_design(n=1).seed else f"_seed{args.seed}")
    (args.out / f"{stem}.md").write_text(md, encoding="utf-8")
    figure(summary, names, args.out / f"{stem}.png")
    raw = {"metric_hash": METRIC_HASH, "n": args.n, "seed": args.seed, "tolerances": list(TOLERANCES),
           "runs": {tag: {c: [{"metrics": m, "slew_limited": lim, "diverged": d} for m, lim, d in rows[(c, tag)]]
                          for c in names} for tag in manoeuvres()}}
    (args.out / f"{stem}.json").write_text(json.dumps(raw, indent=1), encoding="utf-8")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
