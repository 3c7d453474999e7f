"""What a campaign shows: plots (``control.ControlPlot``), files, and the ``crane-control campaign`` report."""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import control as ct
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..metrics import METRIC_NAMES, METRIC_UNITS
from ..plotting import STYLES
from ..scenario import Scenario, paper_scenario
from ..simulate import simulate
from .runner import default_engine, run_campaign
from .sampling import sample_scenario
from .statistics import compare_methods, paired_differences, paired_statistics, paired_table, statistics_markdown
from .table import METHOD_ORDER, table_methods

__all__ = ["plot_distributions", "plot_paired", "plot_worst_cases", "save_campaign", "campaign_report"]


def _grid(k: int, width: float = 3.0, height: float = 2.6):
    ncols = min(k, 5)
    nrows = int(math.ceil(k / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows), squeeze=False)
    for ax in axes.flat[k:]:
        ax.set_visible(False)
    return fig, axes


def _control_plot(fig, axes: np.ndarray, legend=None) -> ct.ControlPlot:
    lines = np.empty(axes.shape, dtype=object)
    for idx, ax in np.ndenumerate(axes):
        lines[idx] = list(ax.get_lines())
    return ct.ControlPlot(lines, axes=axes, figure=fig, legend=legend)


def _style(method: str, index: int) -> dict[str, Any]:
    """The method's plotting style (the paper's pair), else a colour of the default cycle."""
    return STYLES.get(method, {"color": f"C{index + 2}", "linestyle": "-."})


def _table_statistics(table: pd.DataFrame) -> pd.DataFrame:
    """The pair's :func:`paired_statistics`, or :func:`compare_methods` when the table holds more methods."""
    if table_methods(table) == METHOD_ORDER:
        return paired_statistics(table)
    return compare_methods(table)


def _names(metrics: Iterable[str] | None) -> list[str]:
    names = list(metrics) if metrics is not None else list(METRIC_NAMES)
    unknown = [m for m in names if m not in METRIC_NAMES]
    if unknown:
        raise KeyError(f"unknown metric(s) {unknown}; valid: {list(METRIC_NAMES)}")
    return names


def plot_distributions(table: pd.DataFrame, metrics: Iterable[str] | None = None, **kwargs) -> ct.ControlPlot:
    """Box plots of each metric per method (successful runs with a finite value).

    Censored (``inf``) and missing (NaN) values are not drawn; their count
    is written in the panel.  ``kwargs`` go to
    :meth:`matplotlib.axes.Axes.boxplot`.  Returns a ``control.ControlPlot``
    (one panel per metric; ``.lines`` holds each panel's box lines).

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False)
    >>> cplt = cc.campaign.plot_distributions(table, ["ise", "final_error"])
    >>> type(cplt).__name__, cplt.axes.shape
    ('ControlPlot', (1, 2))
    >>> cplt.axes[0, 0].get_title()
    'ise [m^2 s]'
    >>> plt.close(cplt.figure)
    """
    names = _names(metrics)
    fig, axes = _grid(len(names))
    ok = table[table["status"] == "ok"]
    methods = table_methods(table)
    for ax, name in zip(axes.flat, names, strict=False):
        values = [ok.loc[ok["method"] == m, name].to_numpy(dtype=float) for m in methods]
        n_out = [int(np.sum(~np.isfinite(v))) for v in values]
        if any(n_out):
            text = (f"{n_out[0]} conv., {n_out[1]} prop." if methods == METHOD_ORDER
                    else ", ".join(f"{n} {m}" for m, n in zip(methods, n_out, strict=True) if n))
            ax.text(0.5, 0.97, f"inf/NaN (not shown): {text}",
                    transform=ax.transAxes, ha="center", va="top", fontsize=7)
        bp = ax.boxplot([v[np.isfinite(v)] for v in values], patch_artist=True, **kwargs)
        ax.set_xticks(list(range(1, len(methods) + 1)), list(methods),
                      rotation=0 if len(methods) <= 2 else 45)
        for i, (patch, method) in enumerate(zip(bp["boxes"], methods, strict=True)):
            patch.set_facecolor(_style(method, i)["color"])
            patch.set_alpha(0.4)
        ax.set_title(f"{name} [{METRIC_UNITS[name]}]", fontsize=9)
        ax.tick_params(labelsize=8)
    fig.suptitle(f"metric distributions ({table['sample'].nunique()} samples)")
    fig.tight_layout()
    return _control_plot(fig, axes)


def plot_paired(table: pd.DataFrame, metrics: Iterable[str] | None = None, **kwargs) -> ct.ControlPlot:
    """Paired scatter, conventional (x) against proposed (y), with the diagonal.

    Points below the diagonal are samples where the proposed method is
    better.  Pairs with a censored value are counted in the panel.
    ``kwargs`` go to :meth:`matplotlib.axes.Axes.scatter`.  Returns a
    ``control.ControlPlot``.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False)
    >>> cplt = cc.campaign.plot_paired(table, ["ise"])
    >>> cplt.axes.shape, cplt.axes[0, 0].get_xlabel(), cplt.axes[0, 0].get_ylabel()
    ((1, 1), 'conventional', 'proposed')
    >>> plt.close(cplt.figure)
    """
    names = _names(metrics)
    style = {"s": 12, "color": "tab:purple", "alpha": 0.8, **kwargs}
    fig, axes = _grid(len(names), 2.8, 2.8)
    for ax, name in zip(axes.flat, names, strict=False):
        _, c, p, _ = paired_differences(table, name)
        fin = np.isfinite(c) & np.isfinite(p)
        ax.scatter(c[fin], p[fin], **style)
        if (~fin).any():
            ax.text(0.5, 0.97, f"{int((~fin).sum())} pair(s) with an inf value", transform=ax.transAxes,
                    ha="center", va="top", fontsize=7)
        if fin.any():
            lo = float(min(c[fin].min(), p[fin].min()))
            hi = float(max(c[fin].max(), p[fin].max()))
            pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1e-12) * 0.05
            ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k:", lw=1)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("conventional", fontsize=8)
        ax.set_ylabel("proposed", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.suptitle("paired results (below the diagonal: proposed better)")
    fig.tight_layout()
    return _control_plot(fig, axes)


def worst_cases(table: pd.DataFrame, metric: str = "ise", k: int = 3) -> pd.DataFrame:
    """The ``k`` pairs where the proposed method does worst on ``metric``: largest proposed − conventional.

    Returns the paired-table rows with the column ``change`` (proposed −
    conventional; negative: even these samples improved), sorted by
    decreasing change, ties by sample.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.campaign import worst_cases
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False)
    >>> worst = worst_cases(table, "ise", k=1)
    >>> len(worst), "change" in worst.columns
    (1, True)
    """
    _names([metric])
    samples, _, _, d = paired_differences(table, metric)
    wide = paired_table(table).set_index("sample").loc[samples].reset_index()
    wide["change"] = d
    return wide.sort_values(["change", "sample"], ascending=[False, True], kind="stable").head(k)


def plot_worst_cases(
    table: pd.DataFrame,
    metric: str = "ise",
    k: int = 3,
    *,
    scenario: Scenario | None = None,
    resimulate: bool = False,
    design: str = "nominal",
    engine: str | None = None,
    **kwargs,
) -> ct.ControlPlot:
    """The ``k`` samples where the proposed method does worst on ``metric`` (:func:`worst_cases`).

    Left: a bar chart of both methods' values (``kwargs`` go to
    :meth:`matplotlib.axes.Axes.bar`); the title says whether these worst
    samples got worse or only improved least.  With ``resimulate=True``
    (and the campaign's base ``scenario`` and ``design``), right: the load
    position ``x_p`` of those samples re-simulated for both methods.
    Returns a ``control.ControlPlot``; its ``worst_samples`` lists the
    sample indices and ``worst_changes`` their differences proposed −
    conventional.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False)
    >>> cplt = cc.campaign.plot_worst_cases(table, "ise", k=1)
    >>> type(cplt).__name__, cplt.axes.shape, len(cplt.worst_samples)
    ('ControlPlot', (1, 1), 1)
    >>> plt.close(cplt.figure)
    """
    worst = worst_cases(table, metric, k)
    ncols = 2 if resimulate else 1
    fig, axes = plt.subplots(1, ncols, figsize=(5.5 * ncols, 3.6), squeeze=False)
    ax = axes[0, 0]
    x = np.arange(len(worst))
    for j, method in enumerate(METHOD_ORDER):
        vals = worst[f"{metric}_{method}"].to_numpy(float)
        ax.bar(x + (j - 0.5) * 0.38, np.where(np.isfinite(vals), vals, np.nan), width=0.38,
               color=STYLES[method]["color"], label=method, **kwargs)
    ax.set_xticks(x, [f"#{s}" for s in worst["sample"]])
    ax.set_ylabel(f"{metric} [{METRIC_UNITS[metric]}]")
    changes = worst["change"].to_numpy(float)
    verdict = "smallest improvements" if changes.size and np.all(changes < 0) else "largest degradations"
    ax.set_title(f"{len(worst)} worst samples for proposed: {verdict}\n"
                 f"(largest {metric} proposed − conventional)", fontsize=9)
    ax.legend(fontsize=8)
    if resimulate:
        base = scenario if scenario is not None else paper_scenario()
        eng = engine if engine is not None else default_engine()
        ax2 = axes[0, 1]
        for i, (_, rec) in enumerate(worst.iterrows()):
            sc = sample_scenario(base, rec, design)
            ax2.plot(sc.timepts, sc.position_reference(sc.timepts), ":", color=f"C{i}", lw=1)
            for method in METHOD_ORDER:
                resp = simulate(sc, method=method, engine=eng, on_polytope_exit="ignore")
                ax2.plot(resp.time, np.asarray(resp.outputs["x_p"]), linestyle=STYLES[method]["linestyle"],
                         color=f"C{i}", label=f"#{int(rec['sample'])} {method}")
        ax2.set_xlabel("t [s]")
        ax2.set_ylabel("x_p [m]")
        ax2.set_title("load position (dotted: reference)", fontsize=10)
        ax2.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    cplt = _control_plot(fig, axes)
    cplt.worst_samples = [int(s) for s in worst["sample"]]
    cplt.worst_changes = [float(v) for v in changes]
    return cplt


def save_campaign(table: pd.DataFrame, out_dir: str | Path, *, stats: pd.DataFrame | None = None,
                  plots: bool = True, worst_metric: str = "ise", k_worst: int = 3) -> dict[str, Path]:
    """Write the table (CSV, and Parquet when pyarrow is there), the statistics (CSV, Markdown) and the figures.

    Files in ``out_dir``: ``campaign.csv``, ``campaign.parquet``,
    ``statistics.csv``, ``statistics.md``, ``distributions.png``,
    ``paired.png``, ``worst_cases.png``.  Returns their paths by name.

    Examples
    --------
    >>> import tempfile
    >>> import crane_control as cc
    >>> from crane_control.campaign import save_campaign
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False)
    >>> out = tempfile.TemporaryDirectory()
    >>> paths = save_campaign(table, out.name, plots=False)
    >>> sorted(p.name for p in paths.values() if p.suffix != ".parquet")
    ['campaign.csv', 'statistics.csv', 'statistics.md']
    >>> out.cleanup()
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    paths["csv"] = out_dir / "campaign.csv"
    table.to_csv(paths["csv"], index=False)
    try:
        import pyarrow  # noqa: F401  (optional: Parquet only when installed)
    except ImportError:  # pragma: no cover - depends on the environment
        pass
    else:
        paths["parquet"] = out_dir / "campaign.parquet"
        table.to_parquet(paths["parquet"], index=False)
    stats = stats if stats is not None else _table_statistics(table)
    paths["statistics_csv"] = out_dir / "statistics.csv"
    stats.to_csv(paths["statistics_csv"], index=False)
    paths["statistics_md"] = out_dir / "statistics.md"
    paths["statistics_md"].write_text(statistics_markdown(stats))
    if plots:
        figures = [("distributions", plot_distributions)]
        if set(METHOD_ORDER) <= set(table_methods(table)):  # the pair's scatter and worst cases
            figures += [("paired", plot_paired), ("worst_cases", lambda t: plot_worst_cases(t, worst_metric, k_worst))]
        for name, cplt in ((name, make(table)) for name, make in figures):
            paths[name] = out_dir / f"{name}.png"
            cplt.figure.savefig(paths[name], dpi=110)
            plt.close(cplt.figure)
    return paths


def campaign_report(
    out: str | Path,
    n: int,
    seed: int = 0,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    chunk_size: int = 4,
    design: str = "nominal",
    horizon: float | None = None,
    engine: str | None = None,
    progress: bool = True,
    quiet: bool = False,
    methods: Any = METHOD_ORDER,
    **run_options: Any,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run a campaign on the paper scenario and write everything into ``out`` (the CLI's ``campaign``).

    ``horizon`` shortens or lengthens the paper's 10 s with its 5 ms output
    spacing.  Writes the checkpoints (``out/chunks``, ``out/campaign.json``)
    and the files of :func:`save_campaign`; prints a summary (failed
    samples, recomputed damaged checkpoints) and the statistics.  Other
    keywords go to :func:`~crane_control.campaign.run_campaign`.  With
    methods beyond the paper's pair the statistics are
    :func:`~crane_control.campaign.compare_methods` (every method against
    "proposed").  Returns ``(table, stats)``.

    Examples
    --------
    Drawing the figures of every metric takes a while; the command line
    is ``crane-control campaign --n 2 --horizon 2 --out OUT``:

    >>> import tempfile
    >>> from pathlib import Path
    >>> from crane_control.campaign import campaign_report
    >>> out = tempfile.TemporaryDirectory()
    >>> table, stats = campaign_report(out.name, 2, seed=0, horizon=2.0, quiet=True)  # doctest: +SKIP
    >>> sorted(p.name for p in Path(out.name).iterdir() if p.suffix != ".parquet")  # doctest: +SKIP
    ['campaign.csv', 'campaign.json', 'chunks', 'distributions.png', 'paired.png', 'statistics.csv',
     'statistics.md', 'worst_cases.png']

    A bad horizon is refused before anything runs or is written:

    >>> campaign_report(out.name, 2, horizon=-1.0, quiet=True)
    Traceback (most recent call last):
        ...
    ValueError: horizon = -1.0 s must be finite and > 0
    >>> out.cleanup()
    """
    say = (lambda *a: None) if quiet else print
    base = paper_scenario()
    if horizon is not None:
        if not (math.isfinite(horizon) and horizon > 0):
            raise ValueError(f"horizon = {horizon!r} s must be finite and > 0")
        base = base.replace(horizon=float(horizon), n_points=int(round(horizon / 0.005)) + 1)
    table = run_campaign(n, seed, scenario=base, design=design, engine=engine, chunk_size=chunk_size,
                         workers=workers, scheduler=scheduler, out_dir=out, resume=resume,
                         progress=progress and not quiet, methods=methods, **run_options)
    stats = _table_statistics(table)
    paths = save_campaign(table, out, stats=stats)
    n_err = int(table.loc[table["status"] != "ok", "sample"].nunique())
    say(f"{n} samples x {len(table_methods(table))} methods (seed {seed}, design {design}, engine "
        f"{table.attrs['engine']}, horizon {base.horizon:g} s); {n_err} sample(s) with a failed run; "
        f"{table.attrs['recomputed_chunks']} damaged checkpoint(s) recomputed")
    say(statistics_markdown(stats))
    say(f"wrote {', '.join(sorted(p.name for p in paths.values()))} to {out}")
    return table, stats
