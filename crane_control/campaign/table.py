"""The layout of a campaign table, shared by the runner, the statistics and the report.

ONE ROW PER (SAMPLE, METHOD), sorted by ``sample`` then ``method``
(``"conventional"`` before ``"proposed"``), with the columns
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

from ..metrics import METRIC_NAMES
from .sampling import FACTOR_COLUMNS

__all__ = ["METHOD_ORDER", "TABLE_COLUMNS", "empty_row", "table_frame", "sort_table"]

#: Methods of every pair, in table order.
METHOD_ORDER = ("conventional", "proposed")
#: Columns of the campaign table, in order.
TABLE_COLUMNS = ("sample", "method", "status", "error", "warning", *FACTOR_COLUMNS, *METRIC_NAMES)


def empty_row(sample_row: dict[str, Any], method: str) -> dict[str, Any]:
    """The row of one (sample, method) before it runs: status ok, metrics NaN."""
    row: dict[str, Any] = {"sample": int(sample_row["sample"]), "method": method, "status": "ok",
                           "error": "", "warning": ""}
    row.update({k: float(sample_row[k]) for k in FACTOR_COLUMNS})
    row.update({k: math.nan for k in METRIC_NAMES})
    return row


def table_frame(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """Rows as a table with the dtypes of :data:`TABLE_COLUMNS` (int sample, str labels, float values)."""
    df = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    df["sample"] = df["sample"].astype(np.int64)
    for col in ("method", "status", "error", "warning"):
        df[col] = df[col].astype(object)
    for col in (*FACTOR_COLUMNS, *METRIC_NAMES):
        df[col] = df[col].astype(np.float64)
    return df


def sort_table(table: pd.DataFrame) -> pd.DataFrame:
    """Sort by sample, then by method in :data:`METHOD_ORDER`."""
    order = table["method"].map({m: i for i, m in enumerate(METHOD_ORDER)})
    idx = np.lexsort((order.to_numpy(), table["sample"].to_numpy()))
    return table.iloc[idx].reset_index(drop=True)
