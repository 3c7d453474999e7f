"""Paired statistics of a campaign, with runs that never settle treated as censored.

A settling time of ``inf`` says "did not settle within the horizon": the
value is *censored* (known only to exceed the horizon), not a number to
subtract.  :func:`paired_statistics` therefore counts censored values per
method, compares them by order only (a finite time beats ``inf``, two
``inf`` tie), and gives a median difference and its bootstrap interval only
where they are defined, with a ``note`` saying why where they are not.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable
from typing import Any

import numpy as np
import pandas as pd
from scipy.stats import bootstrap, wilcoxon

from ..metrics import METRIC_NAMES, METRIC_UNITS
from .sampling import FACTOR_COLUMNS
from .table import table_methods

__all__ = ["LOWER_IS_BETTER", "STATISTICS_COLUMNS", "COMPARISON_COLUMNS", "paired_table", "paired_differences",
           "paired_statistics", "compare_methods", "statistics_markdown"]

#: Every metric is an error, a cost, a duration or a count: lower is better.
LOWER_IS_BETTER = {name: True for name in METRIC_NAMES}
#: Columns of :func:`paired_statistics`, in order.
STATISTICS_COLUMNS = ("metric", "unit", "n_pairs", "n_failed", "n_missing", "n_censored_conventional",
                      "n_censored_proposed", "median_conventional", "median_proposed", "median_diff", "ci_low",
                      "ci_high", "win_rate", "tie_rate", "wilcoxon_p", "note")
#: Columns of :func:`compare_methods`: ``method`` is the method compared with "proposed".
COMPARISON_COLUMNS = ("method",) + tuple(c.replace("_conventional", "_method") for c in STATISTICS_COLUMNS)


def paired_table(table: pd.DataFrame) -> pd.DataFrame:
    """One row per sample: the factors, ``status_<method>``, ``error_<method>`` and ``<metric>_<method>``.

    Examples
    --------
    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False)
    >>> table.shape
    (4, 29)
    >>> wide = cc.campaign.paired_table(table)
    >>> len(wide), [c for c in wide.columns if c.startswith("ise")]
    (2, ['ise_conventional', 'ise_proposed'])
    """
    factors = table.drop_duplicates("sample").set_index("sample")[list(FACTOR_COLUMNS)]
    parts = [factors]
    for method in table_methods(table):
        sub = table[table["method"] == method].set_index("sample")
        cols = ["status", "error", *[m for m in METRIC_NAMES if m in sub.columns]]
        parts.append(sub[cols].add_suffix(f"_{method}"))
    return pd.concat(parts, axis=1).sort_index().copy().reset_index()  # copy: one block per dtype


def _check_pair(table: pd.DataFrame, method: str) -> None:
    present = table_methods(table)
    for m in ("proposed", method):
        if m not in present:
            raise ValueError(f"the table has no runs of method {m!r}; it has {list(present)}")
    if method == "proposed":
        raise ValueError("compare 'proposed' with another method, not with itself")


def paired_differences(table: pd.DataFrame, metric: str, method: str = "conventional",
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Values of ``method`` and "proposed" on the samples where both succeeded and neither value is NaN.

    Returns
    -------
    samples, other, proposed, difference : numpy.ndarray
        ``difference = proposed - other`` (``other`` the values of
        ``method``, default "conventional"), except that two equal values
        (including ``inf`` and ``inf``: both censored) give 0, never
        ``inf - inf = NaN``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.campaign import paired_differences
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False)
    >>> samples, conventional, proposed, difference = paired_differences(table, "ise")
    >>> samples.tolist(), bool(np.all(difference == proposed - conventional))
    ([0, 1], True)
    """
    _check_pair(table, method)
    wide = paired_table(table)
    c = wide[f"{metric}_{method}"].to_numpy(dtype=float)
    p = wide[f"{metric}_proposed"].to_numpy(dtype=float)
    ok = ((wide[f"status_{method}"] == "ok") & (wide["status_proposed"] == "ok")).to_numpy(dtype=bool)
    ok = ok & ~(np.isnan(c) | np.isnan(p))
    c, p = c[ok], p[ok]
    d = np.zeros_like(c)
    differ = c != p
    d[differ] = p[differ] - c[differ]
    return wide["sample"].to_numpy()[ok], c, p, d


def _middle(x: np.ndarray) -> tuple[float, float]:
    s = np.sort(x)
    return float(s[(s.size - 1) // 2]), float(s[s.size // 2])


def _censored_median(x: np.ndarray) -> float:
    """Sample median of values that may be ``+inf`` (censored): ``inf`` when the middle reaches a censored value."""
    lo, hi = _middle(x)
    if math.isinf(hi):
        return hi if lo == hi or math.isfinite(lo) else math.nan
    return 0.5 * (lo + hi)


def _finite_for_ranks(d: np.ndarray) -> np.ndarray:
    """Replace +-inf by a finite value beyond every finite |d| (ranks, hence Wilcoxon, unchanged)."""
    if np.all(np.isfinite(d)):
        return d
    finite = np.abs(d[np.isfinite(d)])
    big = 2.0 * (finite.max() if finite.size else 1.0) + 1.0
    return np.where(np.isinf(d), np.sign(d) * big, d)


def _median_axis(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.median(x, axis=axis)


def _one_metric(name: str, c: np.ndarray, p: np.ndarray, d: np.ndarray, n_boot: int, confidence: float,
                seed: int, n_missing: int) -> dict[str, Any]:
    """The statistics of one metric from its pairs (see :func:`paired_statistics`)."""
    m = d.size
    nan = math.nan
    row: dict[str, Any] = {"n_censored_conventional": int(np.isinf(c).sum()),
                           "n_censored_proposed": int(np.isinf(p).sum())}
    if m == 0:
        row.update(median_conventional=nan, median_proposed=nan, median_diff=nan, ci_low=nan, ci_high=nan,
                   win_rate=nan, tie_rate=nan, wilcoxon_p=nan,
                   note=f"no pair with both values ({n_missing} sample(s) ran but have no value, e.g. a run "
                        "that never settles has no after-settling value)")
        return row
    notes = []
    lower = LOWER_IS_BETTER.get(name, True)
    better = (p < c) if lower else (p > c)  # a finite value beats inf; inf against inf is a tie
    n_censored_diff = int(np.isinf(d).sum())
    lo, hi = _middle(d)
    median_diff = 0.5 * (lo + hi) if math.isfinite(lo) and math.isfinite(hi) else nan
    if n_censored_diff:
        notes.append(f"{n_censored_diff} of {m} pair(s) compare a censored value (inf: never within the horizon) "
                     "with a finite one; their difference is only an order")
        if math.isnan(median_diff):
            notes.append("the median difference falls on such a pair: not defined")
        notes.append("no bootstrap interval (the resampled medians would reach inf)")
        ci = (nan, nan)
    elif m < 2:
        notes.append("one pair: no bootstrap interval")
        ci = (nan, nan)
    elif np.all(d == d[0]):
        ci = (float(d[0]), float(d[0]))  # every resample has this median
    else:
        res = bootstrap((d,), _median_axis, n_resamples=n_boot, confidence_level=confidence, method="percentile",
                        vectorized=True, rng=np.random.default_rng(seed))
        ci = (float(res.confidence_interval.low), float(res.confidence_interval.high))
    nonzero = d != 0
    if not nonzero.any():
        pval = 1.0
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # small samples: scipy warns that the p-value is exact or approximate
            pval = float(wilcoxon(_finite_for_ranks(d)).pvalue)
        if n_censored_diff:
            notes.append("wilcoxon_p ranks the censored differences above every finite one")
    row.update(
        median_conventional=_censored_median(c),
        median_proposed=_censored_median(p),
        median_diff=median_diff,
        ci_low=ci[0],
        ci_high=ci[1],
        win_rate=float(np.mean(better)),
        tie_rate=float(np.mean(~nonzero)),
        wilcoxon_p=pval,
        note="; ".join(notes),
    )
    return row


def paired_statistics(
    table: pd.DataFrame,
    metrics: Iterable[str] | None = None,
    *,
    n_boot: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
    method: str = "conventional",
) -> pd.DataFrame:
    """Paired comparison of the methods per metric (differences proposed − conventional).

    Only samples where both methods succeeded and the metric is not NaN
    enter the pairs.  ``method`` names the method compared with "proposed"
    (default "conventional"; the columns keep the names ``*_conventional``
    whichever it is — :func:`compare_methods` gives every method of a
    table, with a ``method`` column).

    Parameters
    ----------
    table : pandas.DataFrame
        A campaign table (:func:`~crane_control.campaign.run_campaign`).
    metrics : iterable of str, optional
        Default :data:`~crane_control.metrics.METRIC_NAMES`.
    n_boot : int
        Bootstrap resamples.
    confidence : float
        Level of the bootstrap interval.
    seed : int
        Seed of the bootstrap (``numpy.random.default_rng``).

    Returns
    -------
    pandas.DataFrame
        One row per metric, columns :data:`STATISTICS_COLUMNS`: ``metric``,
        ``unit``, ``n_pairs``, ``n_failed`` (samples with a failed run),
        ``n_missing`` (samples where both ran but the metric is NaN, e.g.
        the after-settling metrics of a run that never settles),
        ``n_censored_conventional`` and ``n_censored_proposed`` (pairs whose
        value is ``inf``), ``median_conventional`` and ``median_proposed``
        (``inf`` when the middle of the sample is censored),
        ``median_diff`` and its interval ``ci_low``, ``ci_high`` (NaN where
        not defined), ``win_rate`` (share of pairs where the proposed value
        is better: lower, see :data:`LOWER_IS_BETTER`; a finite value beats
        ``inf``), ``tie_rate`` (equal values, ``inf`` against ``inf``
        included), ``wilcoxon_p`` (two-sided; 1.0 when every difference is
        zero, NaN without pairs) and ``note`` (why a value is NaN or how
        censored pairs entered; empty when nothing needs saying).

    Notes
    -----
    The interval is the percentile bootstrap (Efron, 1979) of the median
    difference, resampling pairs (:func:`scipy.stats.bootstrap`,
    ``method="percentile"``).  It is given only when every difference is
    finite: a pair with a censored value (``inf``) against a finite one has
    no numeric difference, and the resampled medians would reach ``inf``.
    The median difference is the sample median when the two middle order
    statistics are finite.  The p-value is the Wilcoxon (1945) signed-rank
    test of :func:`scipy.stats.wilcoxon` (zero differences dropped); a
    censored difference is ranked above every finite one, which is what
    its order says.

    Examples
    --------
    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False)
    >>> stats = cc.campaign.paired_statistics(table, ["ise", "settling_time"], n_boot=200)
    >>> stats["metric"].tolist(), stats["n_pairs"].tolist()
    (['ise', 'settling_time'], [2, 2])

    Within 2 s neither method settles: the settling times are censored
    (``inf``), and tie:

    >>> censored = stats.set_index("metric").loc["settling_time"]
    >>> print(censored["n_censored_conventional"], censored["n_censored_proposed"], censored["tie_rate"])
    2 2 1.0
    """
    if not 0 < confidence < 1:
        raise ValueError(f"confidence = {confidence!r} must lie in (0, 1)")
    if isinstance(n_boot, bool) or not isinstance(n_boot, (int, np.integer)) or n_boot < 1:
        raise ValueError(f"n_boot = {n_boot!r} must be an integer >= 1")
    names = list(metrics) if metrics is not None else list(METRIC_NAMES)
    unknown = [m for m in names if m not in table.columns]
    if unknown:
        raise KeyError(f"unknown metric(s) {unknown}; the table has {[m for m in METRIC_NAMES if m in table]}")
    _check_pair(table, method)
    wide = paired_table(table)
    both_ok = (wide[f"status_{method}"] == "ok") & (wide["status_proposed"] == "ok")
    n_failed = int((~both_ok).sum())
    rows = []
    for name in names:
        _, c, p, d = paired_differences(table, name, method)
        n_missing = int(both_ok.sum()) - int(d.size)
        row = {"metric": name, "unit": METRIC_UNITS.get(name, ""), "n_pairs": int(d.size), "n_failed": n_failed,
               "n_missing": n_missing}
        row.update(_one_metric(name, c, p, d, n_boot, confidence, seed, n_missing))
        rows.append(row)
    return pd.DataFrame(rows, columns=list(STATISTICS_COLUMNS))


def compare_methods(
    table: pd.DataFrame,
    metrics: Iterable[str] | None = None,
    methods: Iterable[str] | None = None,
    **options: Any,
) -> pd.DataFrame:
    """Every method of a campaign against "proposed", paired by sample.

    Parameters
    ----------
    table : pandas.DataFrame
        A campaign table holding "proposed" and at least one other method.
    metrics : iterable of str, optional
        Default :data:`~crane_control.metrics.METRIC_NAMES`.
    methods : iterable of str, optional
        The methods compared with "proposed" (default every other method of
        the table, in table order).
    **options
        ``n_boot``, ``confidence``, ``seed`` of :func:`paired_statistics`.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COMPARISON_COLUMNS`: ``method`` and the columns of
        :func:`paired_statistics` for "proposed" against it, with
        ``*_conventional`` named ``*_method``; differences are proposed −
        method and ``win_rate`` is the share of samples where proposed is
        better, so a ``win_rate`` below 0.5 says the method beats proposed.

    Examples
    --------
    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False,
    ...                         methods=("conventional", "proposed", "lqr"))
    >>> comparison = cc.campaign.compare_methods(table, ["ise"], n_boot=200)
    >>> comparison["method"].tolist(), comparison["n_pairs"].tolist()
    (['conventional', 'lqr'], [2, 2])
    >>> list(comparison.columns[:3])
    ['method', 'metric', 'unit']
    """
    present = table_methods(table)
    others = [m for m in present if m != "proposed"] if methods is None else list(methods)
    if not others:
        raise ValueError(f"the table holds no method besides 'proposed' to compare: {list(present)}")
    frames = []
    for m in others:
        st = paired_statistics(table, metrics, method=m, **options)
        st = st.rename(columns=lambda c: c.replace("_conventional", "_method"))
        st.insert(0, "method", m)
        frames.append(st)
    return pd.concat(frames, ignore_index=True)[list(COMPARISON_COLUMNS)]


def _fmt(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return str(v) if not math.isfinite(v) else f"{v:.4g}"
    return str(v)


def statistics_markdown(stats: pd.DataFrame) -> str:
    """The statistics of :func:`paired_statistics` (or :func:`compare_methods`) as Markdown, notes below it.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.campaign import statistics_markdown
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False)
    >>> text = statistics_markdown(cc.campaign.paired_statistics(table, ["ise"], n_boot=200))
    >>> print(text.splitlines()[0])
    | metric | unit | n_pairs | censored conventional | censored proposed | median_conventional | ...
    >>> text.splitlines()[2].startswith("| ise | m^2 s | 2 |")
    True
    """
    cols = ["metric", "unit", "n_pairs", "n_censored_conventional", "n_censored_proposed", "median_conventional",
            "median_proposed", "median_diff", "ci_low", "ci_high", "win_rate", "wilcoxon_p"]
    if "method" in stats.columns:
        cols = ["method"] + [c.replace("_conventional", "_method") for c in cols]
    head = [c.replace("n_censored_", "censored ") for c in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * 2 + ["---:"] * (len(cols) - 2)) + "|"]
    for _, r in stats.iterrows():
        lines.append("| " + " | ".join(_fmt(r[c]) for c in cols) + " |")
    notes = [f"- {r['method'] + ' ' if 'method' in stats.columns else ''}{r['metric']}: {r['note']}"
             for _, r in stats.iterrows() if r.get("note")]
    if notes:
        lines += ["", "Notes (censored: the value is inf, e.g. never settled within the horizon):", *notes]
    return "\n".join(lines) + "\n"
