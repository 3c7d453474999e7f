"""The layout of a campaign table, shared by the runner, the statistics and the report.

ONE ROW PER (SAMPLE, METHOD), sorted by ``sample`` then ``method`` (in the
order of :data:`TABLE_METHOD_ORDER`: ``"conventional"`` before
``"proposed"``, then the baselines, then their two-degree-of-freedom variants), with the columns
:data:`TABLE_COLUMNS`: ``sample``, ``method``, ``status`` (``"ok"`` or
``"error"``), ``error`` (``"Type: message"``, empty when ok), ``warning``
(warnings the run raised, ``" | "``-joined, empty if none), the factors
:data:`~crane_control.campaign.sampling.FACTOR_COLUMNS`, and the metrics
:data:`~crane_control.metrics.METRIC_NAMES` (NaN for a failed run).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from ..methods import METHODS
from ..metrics import METRIC_NAMES
from .sampling import FACTOR_COLUMNS

__all__ = ["METHOD_ORDER", "TABLE_METHOD_ORDER", "TABLE_COLUMNS", "empty_row", "table_frame", "sort_table",
           "check_methods", "table_methods", "TWO_DOF_SUFFIX", "TWO_DOF_METHODS", "split_method"]

#: The methods a campaign runs by default (the paper's pair), in table order.
METHOD_ORDER = ("conventional", "proposed")
#: The suffix of a method's two-degree-of-freedom variant in a campaign (``"scheduled_2dof"``): the method run
#: with ``simulate(..., feedforward=True)``, an extra row beside the method as the paper prints it.
TWO_DOF_SUFFIX = "_2dof"
#: Every method, in table order: the paper's pair first, then the others of ``METHODS``.
TABLE_METHOD_ORDER = METHOD_ORDER + tuple(m for m in METHODS if m not in METHOD_ORDER)
#: The 2-DOF variants, in table order after every method: those of the methods that take the reference
#: feedforward (all but ``"coulomb_ff"``, which has its own).
TWO_DOF_METHODS = tuple(m + TWO_DOF_SUFFIX for m in TABLE_METHOD_ORDER if m != "coulomb_ff")
_ROW_ORDER = TABLE_METHOD_ORDER + TWO_DOF_METHODS


def split_method(name: str) -> tuple[str, bool]:
    """``(method, two_dof)`` of a campaign's method name: the method of ``METHODS`` and whether it is its 2-DOF variant.

    Examples
    --------
    >>> from crane_control.campaign.table import split_method
    >>> split_method("scheduled_2dof"), split_method("scheduled")
    (('scheduled', True), ('scheduled', False))
    """
    if name.endswith(TWO_DOF_SUFFIX):
        return name[:-len(TWO_DOF_SUFFIX)], True
    return name, False


def check_methods(methods: Any) -> tuple[str, ...]:
    """The methods of a campaign, validated, in table order (each of :data:`~crane_control.methods.METHODS`).

    Examples
    --------
    >>> from crane_control.campaign import check_methods
    >>> check_methods(["lqr", "proposed", "conventional"])  # in table order
    ('conventional', 'proposed', 'lqr')
    >>> check_methods(["scheduled_2dof", "scheduled"])  # a method and its two-degree-of-freedom variant
    ('scheduled', 'scheduled_2dof')
    >>> check_methods(["proposed", "pid"])
    Traceback (most recent call last):
        ...
    ValueError: methods = ('proposed', 'pid') is invalid: give distinct names from [...], or a method's
    two-degree-of-freedom variant (its name + '_2dof', not for 'coulomb_ff')
    """
    if isinstance(methods, str):
        methods = (methods,)
    try:
        given = tuple(methods)
    except TypeError:
        raise TypeError(f"methods must be a sequence of method names, got {methods!r}") from None
    unknown = [m for m in given if m not in _ROW_ORDER]
    if unknown or not given or len(set(given)) != len(given):
        raise ValueError(f"methods = {given!r} is invalid: give distinct names from {list(METHODS)}, or a "
                         f"method's two-degree-of-freedom variant (its name + {TWO_DOF_SUFFIX!r}, not for "
                         f"'coulomb_ff')")
    return tuple(m for m in _ROW_ORDER if m in given)


def table_methods(table: pd.DataFrame) -> tuple[str, ...]:
    """The methods a campaign table holds, in table order.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.campaign.table import table_methods
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False)
    >>> table_methods(table)
    ('conventional', 'proposed')
    """
    present = set(table["method"].unique()) if len(table) else set(METHOD_ORDER)
    return tuple(m for m in _ROW_ORDER if m in present)
#: Columns of the campaign table, in order.
TABLE_COLUMNS = ("sample", "method", "status", "error", "warning", *FACTOR_COLUMNS, *METRIC_NAMES)


def empty_row(sample_row: dict[str, Any], method: str) -> dict[str, Any]:
    """The row of one (sample, method) before it runs: status ok, metrics NaN.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.campaign.table import empty_row
    >>> row = empty_row(cc.campaign.latin_hypercube(1, seed=0).iloc[0], "proposed")
    >>> row["sample"], row["method"], row["status"], row["ise"]
    (0, 'proposed', 'ok', nan)
    """
    row: dict[str, Any] = {"sample": int(sample_row["sample"]), "method": method, "status": "ok",
                           "error": "", "warning": ""}
    row.update({k: float(sample_row[k]) for k in FACTOR_COLUMNS})
    row.update({k: math.nan for k in METRIC_NAMES})
    return row


_LABEL_COLUMNS = ("method", "status", "error", "warning")


def table_frame(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """Rows as a table with the dtypes of :data:`TABLE_COLUMNS` (int sample, str labels, float values).

    Built column by column from arrays of the final dtypes (a missing entry
    is NaN, an empty label), which for a chunk of a few rows costs a tenth
    of building the frame from the row dicts and converting each column.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.campaign import TABLE_COLUMNS
    >>> from crane_control.campaign.table import empty_row, table_frame
    >>> sample = cc.campaign.latin_hypercube(1, seed=0).iloc[0]
    >>> table = table_frame([empty_row(sample, "conventional"), empty_row(sample, "proposed")])
    >>> table.shape, tuple(table.columns) == TABLE_COLUMNS
    ((2, 29), True)
    >>> str(table["sample"].dtype), str(table["ise"].dtype)
    ('int64', 'float64')
    """
    columns: dict[str, Any] = {"sample": np.array([r["sample"] for r in rows], dtype=np.int64)}
    for col in _LABEL_COLUMNS:
        columns[col] = pd.Series([r.get(col, "") for r in rows], dtype=object)
    for col in (*FACTOR_COLUMNS, *METRIC_NAMES):
        columns[col] = np.array([r.get(col, math.nan) for r in rows], dtype=np.float64)
    return pd.DataFrame(columns, columns=list(TABLE_COLUMNS))


def sort_table(table: pd.DataFrame) -> pd.DataFrame:
    """Sort by sample, then by method in :data:`TABLE_METHOD_ORDER`, the 2-DOF variants last (:data:`TWO_DOF_METHODS`).

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.campaign.table import empty_row, sort_table, table_frame
    >>> samples = cc.campaign.latin_hypercube(2, seed=0)
    >>> rows = [empty_row(samples.iloc[i], m) for m in ("lqr", "proposed", "conventional") for i in (1, 0)]
    >>> sort_table(table_frame(rows))[["sample", "method"]].values.tolist()
    [[0, 'conventional'], [0, 'proposed'], [0, 'lqr'], [1, 'conventional'], [1, 'proposed'], [1, 'lqr']]
    """
    order = table["method"].map({m: i for i, m in enumerate(_ROW_ORDER)})
    idx = np.lexsort((order.to_numpy(), table["sample"].to_numpy()))
    return table.iloc[idx].reset_index(drop=True)
