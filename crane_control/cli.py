"""Command-line interface ``crane-control``: ``reproduce`` and ``campaign``.

``crane-control reproduce --out DIR`` designs the paper's controllers and the
gain-scheduled one, simulates the load transfer and writes figures 2-4, the
metrics and the designs; ``crane-control campaign --n N --out DIR`` runs a
seeded robustness campaign and writes its table, statistics and plots.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import json
import math
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .campaign import CONNECT_TIMEOUT, METHOD_ORDER, CampaignInterrupted, campaign_report, check_methods
from .campaign.table import split_method
from .methods import METHODS, scheduled_design, scheduled_mrac_design
from .metrics import METRIC_NAMES, METRIC_UNITS, metrics
from .plotting import plot_load_position, plot_rope_length, plot_swing_angle
from .scenario import paper_scenario
from .simulate import simulate

__all__ = ["main", "reproduce", "REPRODUCE_METHODS", "REPRODUCE_VARIANTS"]


def _jsonable(obj: Any, depth: int = 0) -> Any:
    if depth > 8:
        return repr(obj)
    if isinstance(obj, (str, bool)) or obj is None:
        return obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else str(v)
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist(), depth + 1)
    if isinstance(obj, dict) or hasattr(obj, "items"):
        return {str(k): _jsonable(v, depth + 1) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v, depth + 1) for v in obj]
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _jsonable(getattr(obj, f.name), depth + 1) for f in dataclasses.fields(obj)
                if f.name not in ("hinf", "crane")}
    return repr(obj)


def _fmt(v: float) -> str:
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return f"{v:.4g}"


#: A step of ``reproduce`` running longer than this [s] gets a progress line on stderr.
PROGRESS_AFTER = 1.0


@contextlib.contextmanager
def _progress(what: str, quiet: bool, after: float = PROGRESS_AFTER) -> Iterator[None]:
    """Print ``what ...`` on stderr once the step has run ``after`` seconds, and its time when it ends."""
    started = time.perf_counter()
    shown = threading.Event()

    def announce() -> None:
        shown.set()
        print(f"crane-control reproduce: {what} ...", file=sys.stderr, flush=True)

    timer = threading.Timer(after, announce)
    timer.daemon = True
    if not quiet:
        timer.start()
    try:
        yield
    finally:
        timer.cancel()
        if shown.is_set():
            print(f"crane-control reproduce: {what} done in {time.perf_counter() - started:.1f} s",
                  file=sys.stderr, flush=True)


#: The methods ``reproduce`` simulates, in the order of the table's columns and the figures' lines.
REPRODUCE_METHODS = ("conventional", "proposed", "scheduled")
#: The two-degree-of-freedom variants ``reproduce`` adds after them, as extra columns and lines:
#: ``simulate(..., feedforward=True)`` of the method before the suffix (the campaigns' names).
REPRODUCE_VARIANTS = ("scheduled_2dof",)


def _check_json(check: Any) -> dict[str, Any]:
    """A :class:`~crane_control.Check` as design.json records it: the verdict, the worst value and where."""
    return {"passed": check.passed, "worst": check.worst, "where": check.where, "summary": check.summary}


def _scheduled_json(lpv: Any, smrac: Any, lpv_check: Any, mrac_check: Any) -> dict[str, Any]:
    """What design.json records of the scheduled method: the LPV gain and its MRAC, certificates, re-checks."""
    lo, hi = lpv.l_range
    return {
        "lpv": {"gamma": lpv.gamma, "rate_bound": lpv.rate_bound, "decay": lpv.decay,
                "effort_weight": lpv.effort_weight, "reference_weight": lpv.reference_weight, "k_max": lpv.k_max,
                "basis": list(lpv.basis), "l_range": lpv.l_range, "h2_bound": lpv.h2_bound,
                "max_gain_norm": lpv.max_gain_norm(), "K_at_l_min": lpv.K(lo), "K_at_l_max": lpv.K(hi),
                "certificate": str(lpv.certificate), "grid_check": _check_json(lpv_check)},
        "mrac": {"Gamma": smrac.Gamma, "sigma": smrac.sigma, "f_cv": smrac.f_cv, "dead_zone": smrac.dead_zone,
                 "sigma_zone": smrac.sigma_zone, "decay": smrac.certificate.decay,
                 "certificate": str(smrac.certificate), "grid_check": _check_json(mrac_check)},
    }


def reproduce(out: str | Path, *, polytope: str = "affine", quiet: bool = False,
              engine: str = "fast") -> dict[str, dict[str, float]]:
    """Reproduce the paper's section 4, with the scheduled method next to the paper's two.

    Designs the H∞ controller (Theorem 1) and the MRAC law (Theorem 2) of
    the paper, and the gain-scheduled H∞ ``K(l)`` with its MRAC (method
    ``"scheduled"``, :func:`~crane_control.methods.scheduled_design`),
    simulates :data:`REPRODUCE_METHODS` and the two-degree-of-freedom
    variants :data:`REPRODUCE_VARIANTS` on the paper scenario and writes
    into ``out``: ``fig2_rope_length.png``, ``fig3_load_position.png``,
    ``fig4_swing_angle.png`` (one line per method), ``metrics.csv`` and
    ``metrics.md`` (one column per method, in that order) and
    ``design.json`` (keys ``hinf``, ``mrac``, ``scheduled``, ``scenario``).
    Simulates on the fast engine by default.  Every step running longer
    than :data:`PROGRESS_AFTER` seconds prints a progress line on stderr
    (unless ``quiet``).

    Parameters
    ----------
    out : str or Path
        Output folder (created if missing).
    polytope : {"affine", "paper"}
        Rope-length polytope of the constant-gain designs; the scheduled
        design is exact in ``l`` and does not use one.
    quiet : bool
        Print nothing.
    engine : {"fast", "blocks"}
        Simulation engine.

    Returns
    -------
    dict
        ``{method: metrics}`` for each of :data:`REPRODUCE_METHODS` and :data:`REPRODUCE_VARIANTS`
        (:func:`~crane_control.metrics.metrics`).

    Examples
    --------
    The whole reproduction takes a while (designs, three simulations, three
    figures); its command line is ``crane-control reproduce --out OUT``:

    >>> from pathlib import Path
    >>> from crane_control.cli import REPRODUCE_METHODS, reproduce
    >>> REPRODUCE_METHODS
    ('conventional', 'proposed', 'scheduled')
    >>> table = reproduce("paper_reproduction", quiet=True)  # doctest: +SKIP
    >>> sorted(p.name for p in Path("paper_reproduction").iterdir())  # doctest: +SKIP
    ['design.json', 'fig2_rope_length.png', 'fig3_load_position.png', 'fig4_swing_angle.png', 'metrics.csv',
     'metrics.md']
    >>> print(f"{1e3 * table['proposed']['final_error']:.1f} mm")  # doctest: +SKIP
    0.1 mm

    A bad choice is refused before anything is designed:

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as out:
    ...     reproduce(out, polytope="square", quiet=True)
    Traceback (most recent call last):
        ...
    ValueError: Scenario.polytope = 'square'; valid: [...]
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    say = (lambda *a: None) if quiet else print
    scenario = paper_scenario(polytope=polytope)
    t0 = time.perf_counter()
    with _progress("designing the H∞ controller and the MRAC law", quiet):
        hinf, mrac = scenario.designs()
    say(f"designs in {time.perf_counter() - t0:.2f} s")
    say(str(hinf.certificate))
    say(str(mrac.certificate))
    t0 = time.perf_counter()
    with _progress("designing the scheduled H∞ gain K(l) and its MRAC with P(l)", quiet):
        lpv, _ = scheduled_design(scenario)  # cached per scenario: simulate(method="scheduled") reuses them
        smrac = scheduled_mrac_design(scenario)
        lpv_check, mrac_check = lpv.certificate.check(), smrac.certificate.check()  # NumPy, dense grid
    say(f"scheduled designs in {time.perf_counter() - t0:.2f} s")
    say(str(lpv))
    say(f"  {lpv_check}")
    say(str(smrac))
    say(f"  NumPy re-check: {mrac_check}")
    responses = {}
    for name in REPRODUCE_METHODS + REPRODUCE_VARIANTS:
        method, two_dof = split_method(name)
        t1 = time.perf_counter()
        with _progress(f"simulating the {name} method ({engine} engine)", quiet):
            responses[name] = simulate(scenario, method=method, engine=engine, feedforward=True if two_dof else None)
        say(f"simulated {name} on the {responses[name].engine} engine in {time.perf_counter() - t1:.2f} s "
            f"({len(responses[name].switch_times)} friction switches)")
    conv, prop, sched = (responses[m] for m in REPRODUCE_METHODS)
    extra = {name: responses[name] for name in REPRODUCE_VARIANTS}
    figs = {
        "fig2_rope_length.png": plot_rope_length(conv, prop, scheduled=sched, responses=extra),
        "fig3_load_position.png": plot_load_position(conv, prop, scheduled=sched, responses=extra),
        "fig4_swing_angle.png": plot_swing_angle(conv, prop, scheduled=sched, responses=extra),
    }
    columns = REPRODUCE_METHODS + REPRODUCE_VARIANTS
    import matplotlib.pyplot as plt  # on first use: the figures are written

    with _progress("writing the figures", quiet):
        for fname, cplt in figs.items():
            cplt.figure.savefig(out / fname, dpi=130)
            plt.close(cplt.figure)
    table = {m: metrics(responses[m], scenario) for m in columns}
    with open(out / "metrics.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["metric", "unit", *columns])
        for name in METRIC_NAMES:
            w.writerow([name, METRIC_UNITS[name], *(repr(table[m][name]) for m in columns)])
    lines = ["| metric | unit | " + " | ".join(columns) + " |", "|---|---|" + "---:|" * len(columns)]
    for name in METRIC_NAMES:
        lines.append(f"| {name} | {METRIC_UNITS[name]} | " + " | ".join(_fmt(table[m][name]) for m in columns) + " |")
    (out / "metrics.md").write_text("\n".join(lines) + "\n")
    design = {
        "hinf": {"K": hinf.K, "gamma": hinf.gamma, "polytope": hinf.polytope, "l_range": hinf.l_range,
                 "vertices": hinf.vertices, "certificate": str(hinf.certificate)},
        "mrac": {"P": mrac.P, "Gamma": mrac.Gamma, "sigma": mrac.sigma, "f_cv": mrac.f_cv,
                 "certificate": str(mrac.certificate)},
        "scheduled": _scheduled_json(lpv, smrac, lpv_check, mrac_check),
        "scenario": scenario.describe(),
    }
    (out / "design.json").write_text(json.dumps(_jsonable(design), indent=2))
    say("\n".join(lines))
    say(f"wrote {', '.join(sorted(p.name for p in out.iterdir()))} to {out}")
    return table


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="crane-control",
        description="Robust H∞ + MRAC control of a jib crane with rope hoisting (python-control extension).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    rep = sub.add_parser(
        "reproduce",
        help="reproduce the paper's load transfer: designs, figures 2-4, metrics",
        description=(
            "Design the robust H∞ controller (Theorem 1), the MRAC law (Theorem 2) and the gain-scheduled "
            "H∞ K(l) with its MRAC, print their certificates, simulate the paper's load transfer with exact "
            "stick-slip friction for the conventional (H∞ only), proposed (H∞ + MRAC) and scheduled "
            "(K(l) + MRAC with P(l)) methods and the scheduled one with the two-degree-of-freedom reference "
            "feedforward (scheduled_2dof), and write fig2/fig3/fig4 as PNG, the metrics as CSV and "
            "Markdown (one column per method) and the designs as JSON into --out."
        ),
    )
    rep.add_argument("--out", required=True, help="output folder (created if missing)")
    rep.add_argument("--polytope", choices=("affine", "paper"), default="affine",
                     help=("rope-length polytope of the constant-gain designs (default: affine, a sound proof "
                           "over l); the scheduled design is exact in l"))
    rep.add_argument("--engine", choices=("fast", "blocks"), default="fast",
                     help="simulation engine (default: fast, the fused kernel pinned to the blocks)")
    rep.add_argument("--quiet", action="store_true", help="print nothing but errors")
    _add_campaign_parser(sub)
    return parser


def _number_type(kind: type, minimum: float, strict: bool):
    """An argparse ``type=`` that parses ``kind`` and requires ``> minimum`` (strict) or ``>= minimum``."""
    what = "an integer" if kind is int else "a number"
    bound = f"{'>' if strict else '>='} {minimum:g}"

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
        if not math.isfinite(value) or (value <= minimum if strict else value < minimum):
            raise argparse.ArgumentTypeError(f"{value} must be finite and {bound}")
        return value

    return parse


def _method_list(text: str) -> tuple[str, ...]:
    """An argparse ``type=`` for ``--methods``: comma-separated names of METHODS."""
    names = tuple(m.strip() for m in text.split(",") if m.strip())
    try:
        return check_methods(names)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


_positive_int = _number_type(int, 0, strict=True)
_nonnegative_int = _number_type(int, 0, strict=False)
_positive_float = _number_type(float, 0.0, strict=True)


def _add_campaign_parser(sub) -> None:
    camp = sub.add_parser(
        "campaign",
        help="robustness campaign: seeded Latin-hypercube samples, paired runs, statistics, plots",
        description=(
            "Draw N seeded Latin-hypercube samples of friction, masses, rope profile and target, run the "
            "conventional and the proposed method (or --methods) on each, and write the table (campaign.csv, "
            "campaign.parquet), the paired statistics (statistics.csv, statistics.md) and the plots "
            "(distributions.png, paired.png, worst_cases.png) into --out, with a checkpoint per chunk "
            "(--resume continues an interrupted campaign)."
        ),
    )
    camp.add_argument("--n", type=_positive_int, required=True, help="number of samples")
    camp.add_argument("--seed", type=_nonnegative_int, default=0, help="seed of the Latin hypercube (default 0)")
    camp.add_argument("--out", required=True, help="output folder (created if missing)")
    where = camp.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_int, default=1,
                       help="local worker processes (default 1: in-process)")
    where.add_argument("--scheduler", default=None, help="address of a dask.distributed scheduler")
    camp.add_argument("--connect-timeout", type=_positive_float, default=CONNECT_TIMEOUT,
                      help=f"seconds to wait for --scheduler before giving up (default {CONNECT_TIMEOUT:g})")
    camp.add_argument("--resume", action="store_true", help="continue the campaign already in --out")
    camp.add_argument("--chunk-size", type=_positive_int, default=4, help="samples per task and checkpoint")
    camp.add_argument("--design", choices=("nominal", "per_sample"), default="nominal",
                      help="design once for the nominal crane (default) or for each sampled crane")
    camp.add_argument("--horizon", type=_positive_float, default=None,
                      help="simulated time [s] (default the paper's 10 s)")
    camp.add_argument("--engine", default=None,
                      help="simulation engine (default 'fast' when available, else 'blocks')")
    camp.add_argument("--methods", type=_method_list, default=METHOD_ORDER,
                      help=("comma-separated methods to run on every sample (default conventional,proposed); "
                            f"any of {','.join(METHODS)}; every method is compared with proposed"))
    camp.add_argument("--no-progress", action="store_true", help="no progress bar")
    camp.add_argument("--quiet", action="store_true", help="print nothing but errors")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``crane-control`` console script; returns the exit status.

    Examples
    --------
    >>> from crane_control.cli import main
    >>> try:
    ...     main(["campaign", "--help"])
    ... except SystemExit as exc:
    ...     print("exit status", exc.code)
    usage: crane-control campaign ...
    ...
    exit status 0

    Failures are a message on stderr and a non-zero status, not a traceback:

    >>> import tempfile
    >>> with tempfile.NamedTemporaryFile() as not_a_folder:
    ...     main(["reproduce", "--out", not_a_folder.name, "--quiet"])
    1
    >>> main([])  # no command: the usage on stderr
    2
    """
    parser = _build_parser()
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")  # a command line writes files; it never opens windows
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        if args.command == "reproduce":
            out = Path(args.out)
            if out.exists() and not out.is_dir():
                raise ValueError(f"--out {str(out)!r} is a file; give a folder (created if missing)")
            reproduce(out, polytope=args.polytope, quiet=args.quiet, engine=args.engine)
            return 0
        if args.command == "campaign":
            campaign_report(args.out, args.n, args.seed, workers=args.workers, scheduler=args.scheduler,
                            resume=args.resume, chunk_size=args.chunk_size, design=args.design,
                            horizon=args.horizon, engine=args.engine, progress=not args.no_progress,
                            quiet=args.quiet, connect_timeout=args.connect_timeout, methods=args.methods)
            return 0
    except CampaignInterrupted as exc:
        print(f"crane-control {args.command}: interrupted by {signal.Signals(exc.signum).name}: {exc.saved} of "
              f"{exc.total} chunk(s) saved in {args.out}; continue with --resume", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print(f"crane-control {args.command}: interrupted", file=sys.stderr)
        return 128 + signal.SIGINT
    except Exception as exc:  # the CLI reports every failure as a message and a non-zero status
        print(f"crane-control {args.command}: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    parser.error(f"unknown command {args.command!r}")
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
