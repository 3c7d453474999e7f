"""Robustness campaigns: seeded Latin-hypercube samples, paired runs, statistics, plots.

A campaign draws ``n`` uncertain realisations of the crane and its task
(friction, masses, rope profile, target) from a seeded Latin hypercube, runs
the conventional (H∞ only) and the proposed (H∞ + MRAC) method — and, on
request (``methods=``), the standard baselines and the scheduled gain — on
every realisation, and compares them pairwise with "proposed".

* :mod:`~crane_control.campaign.sampling`: :class:`UncertaintyRanges` (a
  validated ``(low, high)`` range per factor), :func:`latin_hypercube` (the
  samples, drawn up front from the seed) and :func:`sample_scenario` (one
  sample as a :class:`~crane_control.Scenario`).
* :mod:`~crane_control.campaign.runner`: :func:`run_campaign` runs the
  samples in chunks on one ``concurrent.futures`` executor (in-process, a
  process pool, or a Dask client's executor), checkpoints every chunk
  (:class:`CampaignCheckpoint`), resumes, and stops cleanly on SIGINT/SIGTERM.
  The same seed gives the same table whatever the executor and worker count.
* :mod:`~crane_control.campaign.statistics`: :func:`paired_table` and
  :func:`paired_statistics` (median paired difference with a percentile
  bootstrap interval, win rate, Wilcoxon signed-rank p-value), with runs that
  never settle treated as censored.
* :mod:`~crane_control.campaign.report`: :func:`plot_distributions`,
  :func:`plot_paired`, :func:`plot_worst_cases` (``control.ControlPlot``),
  :func:`save_campaign` and :func:`campaign_report` (the CLI's ``campaign``).

The table layout is described in :mod:`~crane_control.campaign.table`.
"""

from .report import campaign_report, plot_distributions, plot_paired, plot_worst_cases, save_campaign, worst_cases
from .runner import (
    CONNECT_TIMEOUT,
    RECORDED_ERRORS,
    CampaignCheckpoint,
    CampaignInterrupted,
    CheckpointWarning,
    default_engine,
    run_campaign,
    run_samples,
)
from .sampling import (
    FACTOR_COLUMNS,
    FACTORS,
    UncertaintyRanges,
    check_sample_count,
    latin_hypercube,
    sample_scenario,
)
from .statistics import (
    COMPARISON_COLUMNS,
    LOWER_IS_BETTER,
    STATISTICS_COLUMNS,
    compare_methods,
    paired_differences,
    paired_statistics,
    paired_table,
    statistics_markdown,
)
from .table import METHOD_ORDER, TABLE_COLUMNS, TABLE_METHOD_ORDER, TWO_DOF_METHODS, TWO_DOF_SUFFIX, check_methods

__all__ = [
    "UncertaintyRanges",
    "FACTORS",
    "FACTOR_COLUMNS",
    "TABLE_COLUMNS",
    "METHOD_ORDER",
    "TABLE_METHOD_ORDER",
    "TWO_DOF_SUFFIX",
    "TWO_DOF_METHODS",
    "check_methods",
    "COMPARISON_COLUMNS",
    "compare_methods",
    "LOWER_IS_BETTER",
    "STATISTICS_COLUMNS",
    "RECORDED_ERRORS",
    "CONNECT_TIMEOUT",
    "CampaignCheckpoint",
    "CampaignInterrupted",
    "CheckpointWarning",
    "default_engine",
    "check_sample_count",
    "latin_hypercube",
    "sample_scenario",
    "run_samples",
    "run_campaign",
    "paired_table",
    "paired_differences",
    "paired_statistics",
    "statistics_markdown",
    "plot_distributions",
    "plot_paired",
    "plot_worst_cases",
    "worst_cases",
    "save_campaign",
    "campaign_report",
]
