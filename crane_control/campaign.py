"""Robustness campaigns: seeded Latin-hypercube samples, paired runs, statistics, plots (DESIGN.md section 6).

A campaign draws ``n`` uncertain realisations of the crane and its task
(friction, masses, rope profile, target) from a seeded Latin hypercube, runs
the conventional (H∞ only) and the proposed (H∞ + MRAC) method on every
realisation, and compares them pairwise.

* :class:`UncertaintyRanges` holds a validated ``(low, high)`` range per
  factor, :func:`latin_hypercube` draws the samples up front from the seed
  and :func:`sample_scenario` turns one sample into a
  :class:`~crane_control.Scenario`.
* :func:`run_campaign` runs the samples in chunks (``chunk_size`` samples per
  task) in-process, on a :class:`concurrent.futures.ProcessPoolExecutor`, or
  on ``dask.distributed`` (a ``Client`` or a scheduler address); it writes a
  checkpoint after every chunk and resumes from them.  The same seed gives
  the same table whatever the executor and the worker count.
* :func:`paired_statistics` gives the median paired difference with a
  bootstrap confidence interval, the win rate and the Wilcoxon signed-rank
  p-value per metric; :func:`plot_distributions`, :func:`plot_paired` and
  :func:`plot_worst_cases` return matplotlib figures;
  :func:`save_campaign` writes table, statistics and figures.

The table (:func:`run_campaign`) has ONE ROW PER (SAMPLE, METHOD), sorted by
``sample`` then ``method`` (``"conventional"`` before ``"proposed"``), with
the columns :data:`TABLE_COLUMNS`: ``sample``, ``method``, ``status``
(``"ok"`` or ``"error"``), ``error`` (``"Type: message"``, empty when ok),
``warning`` (warnings the run raised, ``" | "``-joined, empty if none),
the factors :data:`FACTOR_COLUMNS`, and the metrics
:data:`~crane_control.metrics.METRIC_NAMES` (NaN for a failed run).
:func:`paired_table` pivots it to one row per sample.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import pickle
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .hybrid import HybridSimulationError
from .lmi import LMIError
from .metrics import METRIC_NAMES, METRIC_UNITS
from .references import PositionReference, RopeProfile
from .scenario import Scenario, paper_scenario

__all__ = [
    "UncertaintyRanges",
    "FACTORS",
    "FACTOR_COLUMNS",
    "TABLE_COLUMNS",
    "METHOD_ORDER",
    "LOWER_IS_BETTER",
    "RECORDED_ERRORS",
    "default_engine",
    "latin_hypercube",
    "sample_scenario",
    "run_samples",
    "run_campaign",
    "paired_table",
    "paired_statistics",
    "statistics_markdown",
    "plot_distributions",
    "plot_paired",
    "plot_worst_cases",
    "save_campaign",
    "campaign_report",
]

#: The Latin-hypercube dimensions, in this order (``f_s`` is ``f_s_ratio * f_c``).
FACTORS = ("f_c", "f_s_ratio", "f_v", "m_p", "m_t", "l_start", "l_end", "t_start", "duration", "r_final")
#: Factor columns of the sample and result tables (the LHS dimensions plus the derived ``f_s``).
FACTOR_COLUMNS = ("f_s", *FACTORS)
#: Methods of every pair, in table order.
METHOD_ORDER = ("conventional", "proposed")
#: Columns of the campaign table, in order.
TABLE_COLUMNS = ("sample", "method", "status", "error", "warning", *FACTOR_COLUMNS, *METRIC_NAMES)
#: Every metric of section 5 is an error, a cost or a duration: lower is better.
LOWER_IS_BETTER = {name: True for name in METRIC_NAMES}
#: Exceptions a sample may raise that are recorded in the table instead of stopping the campaign:
#: an infeasible design (:class:`~crane_control.LMIError`), a diverging or failed integration
#: (:class:`~crane_control.HybridSimulationError`, the fast kernel's error, ``RuntimeError``),
#: an invalid realisation or a polytope exit with ``on_polytope_exit="raise"`` (``ValueError``,
#: including ``numpy.linalg.LinAlgError``) and floating-point trouble (``ArithmeticError``).
RECORDED_ERRORS: tuple[type[BaseException], ...] = (
    LMIError, HybridSimulationError, ValueError, RuntimeError, ArithmeticError,
)

_UNITS = {"f_c": "N", "f_s_ratio": "-", "f_v": "N s/m", "m_p": "kg", "m_t": "kg", "l_start": "m",
          "l_end": "m", "t_start": "s", "duration": "s", "r_final": "m"}


def default_engine() -> str:
    """``"fast"`` when :data:`crane_control.simulate.ENGINES` has it, else ``"blocks"``."""
    from .simulate import ENGINES

    return "fast" if "fast" in ENGINES else "blocks"


# --------------------------------------------------------------------------- uncertainty design
def _pair(name: str, value: Any) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"UncertaintyRanges.{name} = {value!r} must be a (low, high) pair of numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"UncertaintyRanges.{name} = ({lo!r}, {hi!r}) must be finite")
    if lo > hi:
        raise ValueError(f"UncertaintyRanges.{name} = ({lo!r}, {hi!r}) has low > high; give (low, high) "
                         "with low <= high")
    return lo, hi


@dataclass(frozen=True)
class UncertaintyRanges:
    """Ranges ``(low, high)`` of the uncertain factors of a campaign, around the paper's values.

    Every factor is drawn uniformly within its range (stratified by the
    Latin hypercube); ``low == high`` fixes a factor.

    Attributes
    ----------
    f_c : (float, float)
        Coulomb friction [N]; default (1.5, 3.0) around the paper's 2.2 N.
    f_s_ratio : (float, float)
        Static over Coulomb friction, ``f_s = f_s_ratio * f_c`` [-]; default
        (1.0, 1.3) around the paper's 2.3/2.2.  ``low >= 1`` so that
        ``f_s >= f_c`` always.
    f_v : (float, float)
        Viscous friction [N s/m]; default (3, 10) around the paper's 6.2.
    m_p : (float, float)
        Load mass [kg]; default (0.3, 0.8) around 0.5 kg.
    m_t : (float, float)
        Trolley mass [kg]; default (0.8, 1.3) around 1.0 kg.
    l_start, l_end : (float, float)
        Rope length before and after hoisting [m]; defaults (0.45, 0.65) and
        (0.15, 0.35) around the default profile 0.6 -> 0.2 m.  Both must lie
        inside ``l_range`` shrunk by ``l_margin`` on each side.
    t_start : (float, float)
        Start of the hoisting ramp [s]; default (0, 1), ``low >= 0``.
    duration : (float, float)
        Length of the hoisting ramp [s]; default (1, 3), ``low > 0``.
    r_final : (float, float)
        Target load position [m]; default (0.3, 0.8) around 0.6 m.
    l_range : (float, float)
        The design polytope of the rope length [m] (the scenario's, (0.1, 0.7)).
    l_margin : float
        Distance the rope ranges keep from the polytope's faces [m]
        (default 0.02), so that the servo's small rope-tracking error cannot
        leave the polytope the H∞ certificate covers.

    Raises
    ------
    ValueError
        Naming the factor: a range with ``low > high`` or non-finite ends,
        ``f_s_ratio`` below 1 (``f_s < f_c`` possible), non-positive friction,
        masses or durations, a negative ``t_start``, or rope ranges outside
        the polytope with its margin.
    """

    f_c: tuple[float, float] = (1.5, 3.0)
    f_s_ratio: tuple[float, float] = (1.0, 1.3)
    f_v: tuple[float, float] = (3.0, 10.0)
    m_p: tuple[float, float] = (0.3, 0.8)
    m_t: tuple[float, float] = (0.8, 1.3)
    l_start: tuple[float, float] = (0.45, 0.65)
    l_end: tuple[float, float] = (0.15, 0.35)
    t_start: tuple[float, float] = (0.0, 1.0)
    duration: tuple[float, float] = (1.0, 3.0)
    r_final: tuple[float, float] = (0.3, 0.8)
    l_range: tuple[float, float] = (0.1, 0.7)
    l_margin: float = 0.02

    def __post_init__(self) -> None:
        for name in FACTORS:
            object.__setattr__(self, name, _pair(name, getattr(self, name)))
        lr = _pair("l_range", self.l_range)
        if not lr[0] > 0 or not lr[0] < lr[1]:
            raise ValueError(f"UncertaintyRanges.l_range = {lr!r} must be (l_min, l_max) with 0 < l_min < l_max")
        object.__setattr__(self, "l_range", lr)
        if not (math.isfinite(self.l_margin) and self.l_margin >= 0):
            raise ValueError(f"UncertaintyRanges.l_margin = {self.l_margin!r} m must be finite and >= 0")
        object.__setattr__(self, "l_margin", float(self.l_margin))
        if self.f_s_ratio[0] < 1.0:
            raise ValueError(
                f"UncertaintyRanges.f_s_ratio = {self.f_s_ratio!r}: a ratio below 1 makes f_s < f_c possible; "
                "the static friction must be >= the Coulomb friction, so use low >= 1.0"
            )
        for name in ("f_c", "m_p", "m_t", "duration"):
            lo = getattr(self, name)[0]
            if lo <= 0:
                raise ValueError(f"UncertaintyRanges.{name} = {getattr(self, name)!r} [{_UNITS[name]}]: "
                                 "the low end must be > 0")
        if self.f_v[0] < 0:
            raise ValueError(f"UncertaintyRanges.f_v = {self.f_v!r} N s/m: the low end must be >= 0")
        if self.t_start[0] < 0:
            raise ValueError(f"UncertaintyRanges.t_start = {self.t_start!r} s: the low end must be >= 0")
        self.check_polytope(self.l_range)

    def check_polytope(self, l_range: Sequence[float]) -> None:
        """Raise ``ValueError`` unless both rope ranges lie in ``l_range`` shrunk by ``l_margin``."""
        lo, hi = float(l_range[0]) + self.l_margin, float(l_range[1]) - self.l_margin
        for name in ("l_start", "l_end"):
            a, b = getattr(self, name)
            if a < lo - 1e-12 or b > hi + 1e-12:
                raise ValueError(
                    f"UncertaintyRanges.{name} = ({a!r}, {b!r}) m leaves the design polytope "
                    f"l_range = ({l_range[0]:g}, {l_range[1]:g}) m with margin {self.l_margin:g} m; "
                    f"valid: within [{lo:g}, {hi:g}] m"
                )

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds in the order of :data:`FACTORS`."""
        return (np.array([getattr(self, f)[0] for f in FACTORS]),
                np.array([getattr(self, f)[1] for f in FACTORS]))

    def as_dict(self) -> dict[str, Any]:
        """Plain data (for the checkpoint manifest and reports)."""
        return {f.name: (list(v) if isinstance(v, tuple) else v)
                for f in dataclasses.fields(self) for v in [getattr(self, f.name)]}


def latin_hypercube(n: int, seed: int, ranges: UncertaintyRanges | None = None) -> pd.DataFrame:
    """Seeded Latin-hypercube samples of the uncertain factors.

    Parameters
    ----------
    n : int
        Number of samples (>= 1).
    seed : int
        Seed of :class:`scipy.stats.qmc.LatinHypercube`; the same seed and
        ``n`` give the same samples.
    ranges : UncertaintyRanges, optional
        Default :class:`UncertaintyRanges`.

    Returns
    -------
    pandas.DataFrame
        One row per sample: ``sample`` (0..n-1) and :data:`FACTOR_COLUMNS`
        (``f_s = f_s_ratio * f_c``).

    Notes
    -----
    Latin hypercube sampling (McKay, Beckman and Conover, 1979): each
    factor's range is cut into ``n`` equal strata and every stratum holds
    exactly one sample; the strata are paired at random across factors.
    Points are scrambled inside their strata (scipy's default).
    """
    from scipy.stats import qmc

    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n = {n!r} must be an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed = {seed!r} must be an integer >= 0")
    ranges = ranges if ranges is not None else UncertaintyRanges()
    unit = qmc.LatinHypercube(d=len(FACTORS), rng=np.random.default_rng(int(seed))).random(int(n))
    lo, hi = ranges.bounds()
    values = lo + unit * (hi - lo)
    df = pd.DataFrame(values, columns=list(FACTORS))
    df.insert(0, "f_s", df["f_s_ratio"] * df["f_c"])
    df.insert(0, "sample", np.arange(int(n), dtype=np.int64))
    return df


def sample_scenario(base: Scenario, sample: dict[str, Any] | pd.Series, design: str = "nominal") -> Scenario:
    """The scenario of one sample: the sampled crane, friction, rope profile and target.

    Parameters
    ----------
    base : Scenario
        Everything that is not sampled (other crane fields, polytope,
        designs' options, solver settings, ``on_polytope_exit``).
    sample : mapping
        Values of :data:`FACTOR_COLUMNS` (``f_s`` is used as given).
    design : {"nominal", "per_sample"}
        ``"nominal"``: the controllers are designed for ``base.nominal_params``
        (one design for the whole campaign, the robustness question);
        ``"per_sample"``: for the sampled crane.

    Raises
    ------
    ValueError
        An invalid realisation (e.g. a rope outside the polytope) or design option.
    """
    if design not in ("nominal", "per_sample"):
        raise ValueError(f"design = {design!r}; valid: 'nominal', 'per_sample'")
    s = {k: float(sample[k]) for k in ("f_s", "f_c", "f_v", "m_p", "m_t", "l_start", "l_end", "t_start",
                                        "duration", "r_final")}
    params = base.params.replace(f_s=s["f_s"], f_c=s["f_c"], f_v=s["f_v"], m_p=s["m_p"], m_t=s["m_t"])
    return base.replace(
        params=params,
        design_params=base.nominal_params if design == "nominal" else None,
        rope=RopeProfile(s["l_start"], s["l_end"], s["t_start"], s["duration"]),
        position_reference=PositionReference(s["r_final"], base.position_reference.rate),
    )


# --------------------------------------------------------------------------- running
def _scenario_state(scenario: Scenario) -> dict[str, Any]:
    """Picklable fields of a scenario (its option mappings are read-only proxies)."""
    state = {f.name: getattr(scenario, f.name) for f in dataclasses.fields(scenario)}
    state["hinf_options"] = dict(scenario.hinf_options)
    state["mrac_options"] = dict(scenario.mrac_options)
    return state


def _empty_row(sample_row: dict[str, Any], method: str) -> dict[str, Any]:
    row: dict[str, Any] = {"sample": int(sample_row["sample"]), "method": method, "status": "ok",
                           "error": "", "warning": ""}
    row.update({k: float(sample_row[k]) for k in FACTOR_COLUMNS})
    row.update({k: math.nan for k in METRIC_NAMES})
    return row


def _describe_error(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}".replace("\n", " ")


def _frame(rows: list[dict[str, Any]]) -> pd.DataFrame:
    df = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    df["sample"] = df["sample"].astype(np.int64)
    for col in ("method", "status", "error", "warning"):
        df[col] = df[col].astype(object)
    for col in (*FACTOR_COLUMNS, *METRIC_NAMES):
        df[col] = df[col].astype(np.float64)
    return df


def run_samples(samples: pd.DataFrame, scenario_state: dict[str, Any], design: str, engine: str) -> pd.DataFrame:
    """Run both methods on every sample of ``samples``; the task of one chunk.

    A failure in :data:`RECORDED_ERRORS` (while building the scenario,
    designing or simulating) is recorded in that row's ``status`` and
    ``error``; with ``design="per_sample"`` or an invalid realisation it
    marks both methods of the sample.  Warnings are recorded in ``warning``.
    Deterministic: no random numbers are drawn here.

    Returns
    -------
    pandas.DataFrame
        Rows in the layout of :data:`TABLE_COLUMNS`.
    """
    from .metrics import metrics
    from .simulate import simulate

    base = Scenario(**scenario_state)
    rows: list[dict[str, Any]] = []
    for rec in samples.to_dict("records"):
        pair = {m: _empty_row(rec, m) for m in METHOD_ORDER}
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                scenario = sample_scenario(base, rec, design)
                hinf, mrac = scenario.designs()
            except RECORDED_ERRORS as exc:
                for row in pair.values():
                    row.update(status="error", error=_describe_error(exc))
                scenario = None
            setup_warnings = [str(w.message) for w in caught]
        for method in METHOD_ORDER:
            row = pair[method]
            if scenario is None:
                row["warning"] = " | ".join(dict.fromkeys(setup_warnings))
                continue
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    resp = simulate(scenario, method=method, engine=engine, hinf=hinf, mrac=mrac)
                    row.update(metrics(resp, scenario))
                except RECORDED_ERRORS as exc:
                    row.update(status="error", error=_describe_error(exc))
                    row.update({k: math.nan for k in METRIC_NAMES})
            row["warning"] = " | ".join(dict.fromkeys(setup_warnings + [str(w.message) for w in caught]))
        rows.extend(pair.values())
    return _frame(rows)


def _fingerprint(config: dict[str, Any], samples: pd.DataFrame) -> str:
    h = hashlib.sha256(json.dumps(config, sort_keys=True, default=repr).encode())
    h.update(pd.util.hash_pandas_object(samples, index=False).to_numpy().tobytes())
    return h.hexdigest()


def _write_atomic(path: Path, write: Callable[[Path], None]) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    write(tmp)
    os.replace(tmp, path)


def _chunk_path(chunk_dir: Path, k: int) -> Path:
    return chunk_dir / f"chunk_{k:06d}.pkl"


def _load_chunk(path: Path, expected: np.ndarray) -> pd.DataFrame | None:
    try:
        with open(path, "rb") as fh:
            df = pickle.load(fh)
    except Exception:  # a damaged checkpoint is recomputed, never trusted
        return None
    if (not isinstance(df, pd.DataFrame) or list(df.columns) != list(TABLE_COLUMNS)
            or not np.array_equal(np.unique(df["sample"].to_numpy()), expected)):
        return None
    return df


def _resolve_client(client: Any, scheduler: str | None):
    if client is not None and scheduler is not None:
        raise ValueError("give either client= or scheduler=, not both")
    if client is None and scheduler is None:
        return None, False
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("running a campaign on Dask needs dask.distributed: "
                          "pip install 'crane_control[campaign]'") from exc
    if client is not None:
        return client, False
    return distributed.Client(scheduler), True


def run_campaign(
    n: int,
    seed: int = 0,
    *,
    ranges: UncertaintyRanges | None = None,
    scenario: Scenario | None = None,
    design: str = "nominal",
    engine: str | None = None,
    chunk_size: int = 4,
    workers: int = 1,
    client: Any = None,
    scheduler: str | None = None,
    out_dir: str | Path | None = None,
    resume: bool = False,
    progress: bool = True,
    max_chunks: int | None = None,
    samples: pd.DataFrame | None = None,
    mp_context: str | None = None,
) -> pd.DataFrame:
    """Run a paired robustness campaign (conventional vs proposed on the same realisations).

    Parameters
    ----------
    n : int
        Number of samples (each runs both methods).
    seed : int
        Seed of the Latin hypercube (:func:`latin_hypercube`); the only
        randomness of a campaign.
    ranges : UncertaintyRanges, optional
        Factor ranges (default :class:`UncertaintyRanges`); checked against
        the scenario's polytope.
    scenario : Scenario, optional
        The base scenario (default :func:`~crane_control.paper_scenario`);
        its non-sampled fields hold for every sample.
    design : {"nominal", "per_sample"}
        Design the controllers once for the nominal crane
        (``scenario.nominal_params``), or for each sampled crane.
    engine : {"fast", "blocks"}, optional
        Simulation engine (default :func:`default_engine`).
    chunk_size : int
        Samples per task (and per checkpoint).
    workers : int
        Processes of a local ``ProcessPoolExecutor``; 1 runs in-process.
    client : distributed.Client, optional
        Run the chunks on this Dask client.
    scheduler : str, optional
        Address of a Dask scheduler to connect to (a client is opened and
        closed here).  Exclusive with ``client`` and ``workers > 1``.
    out_dir : path, optional
        Folder of the checkpoints: ``out_dir/campaign.json`` (the
        configuration) and ``out_dir/chunks/chunk_NNNNNN.pkl`` (one per
        chunk, written atomically when the chunk finishes).  None: no
        checkpoints.
    resume : bool
        Reuse the chunks already in ``out_dir`` (the configuration must be
        the same); without it an ``out_dir`` holding a campaign is refused.
    progress : bool
        Show a tqdm progress bar (over samples).
    max_chunks : int, optional
        Compute at most this many new chunks, then return the partial table
        (for time-boxed runs; resume later).  ``table.attrs["complete"]``
        tells whether the table is whole.
    samples : pandas.DataFrame, optional
        Samples to run instead of the Latin hypercube (columns ``sample`` and
        :data:`FACTOR_COLUMNS`), e.g. to re-run chosen cases; ``n`` must be
        their number.
    mp_context : str, optional
        Start method of the process pool ("fork", "spawn", "forkserver");
        default the platform's.

    Returns
    -------
    pandas.DataFrame
        One row per (sample, method), sorted by sample then method, columns
        :data:`TABLE_COLUMNS` (see the module docstring); ``attrs`` hold
        ``seed``, ``n``, ``design``, ``engine`` and ``complete``.

    Raises
    ------
    ValueError
        Invalid options, ranges outside the scenario's polytope, or an
        ``out_dir`` whose checkpoints belong to another configuration.
    LMIError
        With ``design="nominal"``, when the nominal design is infeasible
        (designed once, up front; per-sample design failures are recorded).

    Notes
    -----
    Samples are generated up front from the seed and every task is a pure
    function of its samples, so the table does not depend on the executor,
    the worker count, the completion order or interruptions.  A failing
    sample (see :data:`RECORDED_ERRORS`) is recorded with its error.
    Give Dask workers one thread each (``threads_per_worker=1``): the runs
    hold the GIL, and the warnings a run records are process-global state.
    """
    scenario = scenario if scenario is not None else paper_scenario()
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    ranges = ranges if ranges is not None else UncertaintyRanges(l_range=scenario.l_range)
    ranges.check_polytope(scenario.l_range)
    if design not in ("nominal", "per_sample"):
        raise ValueError(f"design = {design!r}; valid: 'nominal', 'per_sample'")
    engine = engine if engine is not None else default_engine()
    from .simulate import ENGINES

    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r}; valid (available): {list(ENGINES)}")
    for name, v, lo in (("chunk_size", chunk_size, 1), ("workers", workers, 1)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"{name} = {v!r} must be an integer >= {lo}")
    if max_chunks is not None and (not isinstance(max_chunks, (int, np.integer)) or max_chunks < 0):
        raise ValueError(f"max_chunks = {max_chunks!r} must be None or an integer >= 0")
    if (client is not None or scheduler is not None) and workers > 1:
        raise ValueError("workers > 1 runs a local process pool; give it or a Dask client/scheduler, not both")
    if samples is None:
        samples = latin_hypercube(n, seed, ranges)
    else:
        missing = [c for c in ("sample", *FACTOR_COLUMNS) if c not in samples.columns]
        if missing:
            raise ValueError(f"samples lacks the column(s) {missing}; needed: {['sample', *FACTOR_COLUMNS]}")
        if len(samples) != n:
            raise ValueError(f"n = {n!r} but samples has {len(samples)} rows")
        samples = samples[["sample", *FACTOR_COLUMNS]].reset_index(drop=True)
        if samples["sample"].duplicated().any():
            raise ValueError("samples has duplicate 'sample' indices")
        samples = samples.sort_values("sample", kind="stable").reset_index(drop=True)

    if design == "nominal":
        # one design serves every sample: design it here, so that an infeasible nominal design stops the
        # campaign at once (instead of failing every sample) and forked workers inherit the cached design
        scenario.designs()
    state = _scenario_state(scenario)
    chunks = [samples.iloc[i:i + chunk_size].reset_index(drop=True) for i in range(0, len(samples), chunk_size)]
    config = {"n": int(n), "seed": int(seed), "design": design, "engine": engine, "chunk_size": int(chunk_size),
              "ranges": ranges.as_dict(), "scenario": repr(sorted(state.items()))}
    fingerprint = _fingerprint(config, samples)

    results: dict[int, pd.DataFrame] = {}
    chunk_dir = None
    if out_dir is not None:
        out_dir = Path(out_dir)
        chunk_dir = out_dir / "chunks"
        manifest = out_dir / "campaign.json"
        if manifest.exists():
            old = json.loads(manifest.read_text())
            if not resume:
                raise ValueError(f"{out_dir} already holds a campaign ({manifest}); pass resume=True "
                                 "(--resume) to continue it, or choose another folder")
            if old.get("fingerprint") != fingerprint:
                diff = sorted(k for k in config if k != "scenario" and old.get("config", {}).get(k) != config[k])
                raise ValueError(
                    f"cannot resume {out_dir}: its checkpoints belong to another configuration "
                    f"(differing: {diff or ['scenario or samples']}); use the same n, seed, design, engine, "
                    "chunk_size, ranges and scenario, or another folder"
                )
        chunk_dir.mkdir(parents=True, exist_ok=True)
        _write_atomic(manifest, lambda p: p.write_text(json.dumps(
            {"fingerprint": fingerprint, "config": config}, indent=2, default=repr)))
        if resume:
            for k, chunk in enumerate(chunks):
                path = _chunk_path(chunk_dir, k)
                if path.exists():
                    df = _load_chunk(path, chunk["sample"].to_numpy())
                    if df is not None:
                        results[k] = df

    pending = [k for k in range(len(chunks)) if k not in results]
    if max_chunks is not None:
        pending = pending[:max_chunks]

    bar = None
    if progress:
        from tqdm import tqdm

        done = sum(len(chunks[k]) for k in results)
        bar = tqdm(total=len(samples), initial=done, unit="sample", desc="campaign")

    def finish(k: int, df: pd.DataFrame) -> None:
        results[k] = df
        if chunk_dir is not None:
            def dump(p: Path) -> None:
                with open(p, "wb") as fh:
                    pickle.dump(df, fh, protocol=pickle.HIGHEST_PROTOCOL)

            _write_atomic(_chunk_path(chunk_dir, k), dump)
        if bar is not None:
            bar.update(len(chunks[k]))

    try:
        dask_client, own_client = _resolve_client(client, scheduler)
        try:
            if not pending:
                pass
            elif dask_client is not None:
                _run_dask(dask_client, chunks, pending, state, design, engine, finish)
            elif workers == 1:
                for k in pending:
                    finish(k, run_samples(chunks[k], state, design, engine))
            else:
                _run_pool(workers, mp_context, chunks, pending, state, design, engine, finish)
        finally:
            if own_client:
                dask_client.close()
    finally:
        if bar is not None:
            bar.close()

    parts = [results[k] for k in sorted(results)]
    table = pd.concat(parts, ignore_index=True) if parts else _frame([])
    table = _sort(table)
    table.attrs.update(seed=int(seed), n=int(n), design=design, engine=engine,
                       complete=len(results) == len(chunks))
    return table


def _sort(table: pd.DataFrame) -> pd.DataFrame:
    order = table["method"].map({m: i for i, m in enumerate(METHOD_ORDER)})
    idx = np.lexsort((order.to_numpy(), table["sample"].to_numpy()))
    return table.iloc[idx].reset_index(drop=True)


def _run_pool(workers, mp_context, chunks, pending, state, design, engine, finish) -> None:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = multiprocessing.get_context(mp_context) if mp_context else None
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = {pool.submit(run_samples, chunks[k], state, design, engine): k for k in pending}
        try:
            remaining = set(futures)
            while remaining:
                done, remaining = wait(remaining, return_when=FIRST_COMPLETED)
                for fut in done:
                    finish(futures[fut], fut.result())
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise


def _run_dask(client, chunks, pending, state, design, engine, finish) -> None:
    from distributed import as_completed

    futures = {}
    for k in pending:
        fut = client.submit(run_samples, chunks[k], state, design, engine, pure=False)
        futures[fut.key] = (k, fut)
    try:
        for fut, df in as_completed([f for _, f in futures.values()], with_results=True):
            finish(futures[fut.key][0], df)
    except BaseException:
        client.cancel([f for _, f in futures.values()])
        raise


# --------------------------------------------------------------------------- statistics
def paired_table(table: pd.DataFrame) -> pd.DataFrame:
    """One row per sample: the factors, ``status_<method>``, ``error_<method>`` and ``<metric>_<method>``."""
    factors = table.drop_duplicates("sample").set_index("sample")[list(FACTOR_COLUMNS)]
    parts = [factors]
    for method in METHOD_ORDER:
        sub = table[table["method"] == method].set_index("sample")
        cols = ["status", "error", *[m for m in METRIC_NAMES if m in sub.columns]]
        parts.append(sub[cols].add_suffix(f"_{method}"))
    return pd.concat(parts, axis=1).sort_index().reset_index()


def _differences(table: pd.DataFrame, metric: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    wide = paired_table(table)
    c = wide[f"{metric}_conventional"].to_numpy(dtype=float)
    p = wide[f"{metric}_proposed"].to_numpy(dtype=float)
    ok = ((wide["status_conventional"] == "ok") & (wide["status_proposed"] == "ok")).to_numpy(dtype=bool)
    ok = ok & ~(np.isnan(c) | np.isnan(p))
    c, p = c[ok], p[ok]
    with np.errstate(invalid="ignore"):
        d = np.where(c == p, 0.0, p - c)  # inf == inf counts as a tie, not NaN
    return c, p, d


def _finite_for_ranks(d: np.ndarray) -> np.ndarray:
    """Replace +-inf by a finite value beyond every finite |d| (ranks, hence Wilcoxon, unchanged)."""
    if np.all(np.isfinite(d)):
        return d
    finite = np.abs(d[np.isfinite(d)])
    big = 2.0 * (finite.max() if finite.size else 1.0) + 1.0
    return np.where(np.isinf(d), np.sign(d) * big, d)


def paired_statistics(
    table: pd.DataFrame,
    metrics: Iterable[str] | None = None,
    *,
    n_boot: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> pd.DataFrame:
    """Paired comparison of the methods per metric (differences proposed − conventional).

    Only samples where both methods succeeded and the metric is not NaN
    enter the pairs.

    Parameters
    ----------
    table : pandas.DataFrame
        A campaign table (:func:`run_campaign`).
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
        One row per metric: ``metric``, ``unit``, ``n_pairs``, ``n_failed``
        (samples with a failed run), ``median_conventional``,
        ``median_proposed``, ``median_diff``, ``ci_low``, ``ci_high``,
        ``win_rate`` (share of pairs where the proposed value is better:
        lower, see :data:`LOWER_IS_BETTER`), ``tie_rate`` and
        ``wilcoxon_p`` (two-sided; 1.0 when every difference is zero, NaN
        without pairs).

    Notes
    -----
    The interval is the percentile bootstrap (Efron, 1979) of the median
    difference, resampling pairs.  The p-value is the Wilcoxon (1945)
    signed-rank test of :func:`scipy.stats.wilcoxon` (zero differences
    dropped, ``zero_method="wilcox"``); infinite differences (e.g. a
    settling time of ``inf`` against a finite one) are ranked above every
    finite one.  An ``inf`` on both sides is a tie.
    """
    from scipy.stats import wilcoxon

    if not 0 < confidence < 1:
        raise ValueError(f"confidence = {confidence!r} must lie in (0, 1)")
    if isinstance(n_boot, bool) or not isinstance(n_boot, (int, np.integer)) or n_boot < 1:
        raise ValueError(f"n_boot = {n_boot!r} must be an integer >= 1")
    names = list(metrics) if metrics is not None else list(METRIC_NAMES)
    unknown = [m for m in names if m not in table.columns]
    if unknown:
        raise KeyError(f"unknown metric(s) {unknown}; the table has {list(METRIC_NAMES)}")
    wide = paired_table(table)
    n_failed = int(((wide["status_conventional"] != "ok") | (wide["status_proposed"] != "ok")).sum())
    rng = np.random.default_rng(seed)
    alpha = 1.0 - confidence
    rows = []
    for name in names:
        c, p, d = _differences(table, name)
        m = d.size
        lower = LOWER_IS_BETTER.get(name, True)
        row = {"metric": name, "unit": METRIC_UNITS.get(name, ""), "n_pairs": m, "n_failed": n_failed}
        if m == 0:
            row.update(median_conventional=math.nan, median_proposed=math.nan, median_diff=math.nan,
                       ci_low=math.nan, ci_high=math.nan, win_rate=math.nan, tie_rate=math.nan,
                       wilcoxon_p=math.nan)
            rows.append(row)
            continue
        boot = np.median(d[rng.integers(0, m, size=(n_boot, m))], axis=1)
        better = (p < c) if lower else (p > c)
        nonzero = d != 0
        if not nonzero.any():
            pval = 1.0
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                pval = float(wilcoxon(_finite_for_ranks(d)).pvalue)
        row.update(
            median_conventional=float(np.median(c)),
            median_proposed=float(np.median(p)),
            median_diff=float(np.median(d)),
            ci_low=float(np.quantile(boot, alpha / 2)),
            ci_high=float(np.quantile(boot, 1 - alpha / 2)),
            win_rate=float(np.mean(better)),
            tie_rate=float(np.mean(~nonzero)),
            wilcoxon_p=pval,
        )
        rows.append(row)
    return pd.DataFrame(rows)


def statistics_markdown(stats: pd.DataFrame) -> str:
    """The statistics of :func:`paired_statistics` as a Markdown table."""

    def fmt(v: Any) -> str:
        if isinstance(v, (float, np.floating)):
            return str(v) if not math.isfinite(v) else f"{v:.4g}"
        return str(v)

    cols = ["metric", "unit", "n_pairs", "median_conventional", "median_proposed", "median_diff", "ci_low",
            "ci_high", "win_rate", "wilcoxon_p"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join(["---"] * 2 + ["---:"] * (len(cols) - 2)) + "|"]
    for _, r in stats.iterrows():
        lines.append("| " + " | ".join(fmt(r[c]) for c in cols) + " |")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- plots
def _grid(k: int, width: float = 3.0, height: float = 2.6):
    import matplotlib.pyplot as plt

    ncols = min(k, 5)
    nrows = int(math.ceil(k / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows), squeeze=False)
    for ax in axes.flat[k:]:
        ax.set_visible(False)
    return fig, axes.flat


def plot_distributions(table: pd.DataFrame, metrics: Iterable[str] | None = None):
    """Box plots of each metric per method (successful, finite runs); returns the figure."""
    from .plotting import STYLES

    names = list(metrics) if metrics is not None else list(METRIC_NAMES)
    fig, axes = _grid(len(names))
    ok = table[table["status"] == "ok"]
    for ax, name in zip(axes, names, strict=False):
        data = []
        for method in METHOD_ORDER:
            v = ok.loc[ok["method"] == method, name].to_numpy(dtype=float)
            data.append(v[np.isfinite(v)])
        n_inf = [int(np.sum(~np.isfinite(ok.loc[ok["method"] == m, name].to_numpy(dtype=float))))
                 for m in METHOD_ORDER]
        if any(n_inf):
            ax.text(0.5, 0.97, f"non-finite (not shown): {n_inf[0]} conv., {n_inf[1]} prop.",
                    transform=ax.transAxes, ha="center", va="top", fontsize=7)
        bp = ax.boxplot(data, patch_artist=True)
        ax.set_xticks([1, 2], list(METHOD_ORDER))
        for patch, method in zip(bp["boxes"], METHOD_ORDER, strict=True):
            patch.set_facecolor(STYLES[method]["color"])
            patch.set_alpha(0.4)
        ax.set_title(f"{name} [{METRIC_UNITS.get(name, '')}]", fontsize=9)
        ax.tick_params(labelsize=8)
    fig.suptitle(f"metric distributions ({table['sample'].nunique()} samples)")
    fig.tight_layout()
    return fig


def plot_paired(table: pd.DataFrame, metrics: Iterable[str] | None = None):
    """Paired scatter, conventional (x) against proposed (y), with the diagonal; returns the figure.

    Points below the diagonal are samples where the proposed method is better.
    """
    names = list(metrics) if metrics is not None else list(METRIC_NAMES)
    fig, axes = _grid(len(names), 2.8, 2.8)
    for ax, name in zip(axes, names, strict=False):
        c, p, _ = _differences(table, name)
        fin = np.isfinite(c) & np.isfinite(p)
        ax.scatter(c[fin], p[fin], s=12, color="tab:purple", alpha=0.8)
        if (~fin).any():
            ax.text(0.5, 0.97, f"{int((~fin).sum())} pair(s) with a non-finite value", transform=ax.transAxes,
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
    return fig


def plot_worst_cases(
    table: pd.DataFrame,
    metric: str = "ise",
    k: int = 3,
    *,
    scenario: Scenario | None = None,
    resimulate: bool = False,
    design: str = "nominal",
    engine: str | None = None,
):
    """The ``k`` samples where the proposed method degrades ``metric`` most (largest proposed − conventional).

    Left: a bar chart of both methods' values.  With ``resimulate=True``
    (and the campaign's base ``scenario`` and ``design``), right: the load
    position ``x_p`` of those samples re-simulated for both methods.
    Returns the figure; ``fig.worst_samples`` lists the sample indices and
    ``fig.worst_changes`` their differences (negative: even the worst
    samples improved).
    """
    import matplotlib.pyplot as plt

    from .plotting import STYLES

    if metric not in METRIC_NAMES:
        raise KeyError(f"unknown metric {metric!r}; valid: {list(METRIC_NAMES)}")
    wide = paired_table(table)
    ok = (wide["status_conventional"] == "ok") & (wide["status_proposed"] == "ok")
    wide = wide[ok].copy()
    with np.errstate(invalid="ignore"):
        c = wide[f"{metric}_conventional"].to_numpy(float)
        p = wide[f"{metric}_proposed"].to_numpy(float)
        wide["_deg"] = np.where(c == p, 0.0, p - c)
    wide = wide[~wide["_deg"].isna()]
    worst = wide.sort_values(["_deg", "sample"], ascending=[False, True], kind="stable").head(k)
    ncols = 2 if resimulate else 1
    fig, axes = plt.subplots(1, ncols, figsize=(5.5 * ncols, 3.6), squeeze=False)
    ax = axes[0, 0]
    x = np.arange(len(worst))
    for j, method in enumerate(METHOD_ORDER):
        vals = worst[f"{metric}_{method}"].to_numpy(float)
        ax.bar(x + (j - 0.5) * 0.38, np.where(np.isfinite(vals), vals, np.nan), width=0.38,
               color=STYLES[method]["color"], label=method)
    ax.set_xticks(x, [f"#{s}" for s in worst["sample"]])
    ax.set_ylabel(f"{metric} [{METRIC_UNITS[metric]}]")
    ax.set_title(f"largest {metric} change, proposed − conventional", fontsize=10)
    ax.legend(fontsize=8)
    if resimulate:
        from .simulate import simulate

        base = scenario if scenario is not None else paper_scenario()
        eng = engine if engine is not None else default_engine()
        ax2 = axes[0, 1]
        for i, (_, rec) in enumerate(worst.iterrows()):
            sc = sample_scenario(base, rec, design)
            ax2.plot(sc.timepts, sc.position_reference(sc.timepts), ":", color=f"C{i}", lw=1)
            for method in METHOD_ORDER:
                resp = simulate(sc, method=method, engine=eng, on_polytope_exit="ignore")
                xp = resp.outputs[list(resp.output_labels).index("x_p")]
                st = STYLES[method]
                ax2.plot(resp.time, xp, linestyle=st["linestyle"], color=f"C{i}",
                         label=f"#{int(rec['sample'])} {method}")
        ax2.set_xlabel("t [s]")
        ax2.set_ylabel("x_p [m]")
        ax2.set_title("load position (dotted: reference)", fontsize=10)
        ax2.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.worst_samples = [int(s) for s in worst["sample"]]
    fig.worst_changes = [float(v) for v in worst["_deg"]]
    return fig


def save_campaign(table: pd.DataFrame, out_dir: str | Path, *, stats: pd.DataFrame | None = None,
                  plots: bool = True, worst_metric: str = "ise", k_worst: int = 3) -> dict[str, Path]:
    """Write the table (CSV, and Parquet when pyarrow is there), the statistics (CSV, Markdown) and the figures.

    Files in ``out_dir``: ``campaign.csv``, ``campaign.parquet``,
    ``statistics.csv``, ``statistics.md``, ``distributions.png``,
    ``paired.png``, ``worst_cases.png``.  Returns their paths by name.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    paths["csv"] = out_dir / "campaign.csv"
    table.to_csv(paths["csv"], index=False)
    try:
        import pyarrow  # noqa: F401
    except ImportError:  # pragma: no cover - depends on the environment
        pass
    else:
        paths["parquet"] = out_dir / "campaign.parquet"
        table.to_parquet(paths["parquet"], index=False)
    stats = stats if stats is not None else paired_statistics(table)
    paths["statistics_csv"] = out_dir / "statistics.csv"
    stats.to_csv(paths["statistics_csv"], index=False)
    paths["statistics_md"] = out_dir / "statistics.md"
    paths["statistics_md"].write_text(statistics_markdown(stats))
    if plots:
        import matplotlib.pyplot as plt

        for name, fig in (("distributions", plot_distributions(table)), ("paired", plot_paired(table)),
                          ("worst_cases", plot_worst_cases(table, worst_metric, k_worst))):
            paths[name] = out_dir / f"{name}.png"
            fig.savefig(paths[name], dpi=110)
            plt.close(fig)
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
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run a campaign on the paper scenario and write everything into ``out`` (the CLI's ``campaign``).

    ``horizon`` shortens or lengthens the paper's 10 s with its 5 ms output
    spacing.  Writes the checkpoints (``out/chunks``, ``out/campaign.json``)
    and the files of :func:`save_campaign`.  Returns ``(table, stats)``.
    """
    say = (lambda *a: None) if quiet else print
    base = paper_scenario()
    if horizon is not None:
        if not (math.isfinite(horizon) and horizon > 0):
            raise ValueError(f"horizon = {horizon!r} s must be finite and > 0")
        base = base.replace(horizon=float(horizon), n_points=int(round(horizon / 0.005)) + 1)
    table = run_campaign(n, seed, scenario=base, design=design, engine=engine, chunk_size=chunk_size,
                         workers=workers, scheduler=scheduler, out_dir=out, resume=resume,
                         progress=progress and not quiet)
    stats = paired_statistics(table)
    paths = save_campaign(table, out, stats=stats)
    n_err = int(table.loc[table["status"] != "ok", "sample"].nunique())
    say(f"{n} samples x {len(METHOD_ORDER)} methods (seed {seed}, design {design}, engine "
        f"{table.attrs['engine']}, horizon {base.horizon:g} s); {n_err} sample(s) with a failed run")
    say(statistics_markdown(stats))
    say(f"wrote {', '.join(sorted(p.name for p in paths.values()))} to {out}")
    return table, stats
