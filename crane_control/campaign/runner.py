"""Running a campaign: chunks of samples on one ``concurrent.futures`` executor, with checkpoints.

Every chunk is a pure function of its samples (:func:`run_samples`), so the
table does not depend on the executor, the worker count, the completion
order or interruptions.  The executor is one of

* an in-process executor (``workers=1``), which runs each chunk as it is
  submitted;
* :class:`concurrent.futures.ProcessPoolExecutor` (``workers > 1``);
* the ``concurrent.futures`` executor of a ``dask.distributed`` client
  (:meth:`distributed.Client.get_executor`),

and one loop (:func:`_execute`) drives all three.  :class:`CampaignCheckpoint`
owns the folder of a campaign: the manifest ``campaign.json`` and one pickle
per chunk, each carrying the campaign's fingerprint.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import multiprocessing
import os
import pickle
import signal
import threading
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, CancelledError, Executor, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..hybrid import HybridSimulationError
from ..lmi import LMIError
from ..methods import method_setup
from ..metrics import metrics
from ..scenario import Scenario, paper_scenario
from ..simulate import ENGINES, simulate
from .sampling import FACTOR_COLUMNS, UncertaintyRanges, check_sample_count, latin_hypercube, sample_scenario
from .table import METHOD_ORDER, TABLE_COLUMNS, check_methods, empty_row, sort_table, split_method, table_frame

__all__ = [
    "RECORDED_ERRORS",
    "CampaignCheckpoint",
    "CampaignInterrupted",
    "CheckpointWarning",
    "default_engine",
    "check_sampled",
    "SAMPLED_METHODS",
    "SAMPLED_OPTIONS",
    "run_samples",
    "run_campaign",
]

#: Exceptions a sample may raise that are recorded in the table instead of stopping the campaign:
#: an infeasible design (:class:`~crane_control.LMIError`), a diverging or failed integration
#: (:class:`~crane_control.HybridSimulationError`, the fast kernel's error, ``RuntimeError``),
#: an invalid realisation or a polytope exit with ``on_polytope_exit="raise"`` (``ValueError``,
#: including ``numpy.linalg.LinAlgError``) and floating-point trouble (``ArithmeticError``).
RECORDED_ERRORS: tuple[type[BaseException], ...] = (
    LMIError, HybridSimulationError, ValueError, RuntimeError, ArithmeticError,
)

#: Seconds to wait for a Dask scheduler given by address before giving up.
CONNECT_TIMEOUT = 10.0

#: Times a chunk is submitted again when its Dask task is lost (``KilledWorker``: the workers running it
#: died more often than ``distributed.scheduler.allowed-failures``; or the task was cancelled) before the
#: campaign stops with an error naming the chunk.
LOST_CHUNK_RETRIES = 2


class CheckpointWarning(UserWarning):
    """A checkpoint on disk could not be read and its chunk is recomputed.

    Examples
    --------
    A damaged checkpoint is recomputed on resume, with this warning:

    >>> import tempfile
    >>> import warnings
    >>> from pathlib import Path
    >>> import crane_control as cc
    >>> from crane_control.campaign import CheckpointWarning
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> out = tempfile.TemporaryDirectory()
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, out_dir=out.name, progress=False)
    >>> _ = (Path(out.name) / "chunks" / "chunk_000000.pkl").write_bytes(b"damaged")
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     again = cc.campaign.run_campaign(2, seed=0, scenario=scenario,
    ...                                    out_dir=out.name, resume=True, progress=False)
    >>> [w.category.__name__ for w in caught], again.attrs["recomputed_chunks"]
    (['CheckpointWarning'], 1)
    >>> again.equals(table)
    True
    >>> out.cleanup()
    """


class CampaignInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a campaign; the finished chunks are on disk (``signum`` says which).

    Examples
    --------
    >>> import signal
    >>> from crane_control.campaign import CampaignInterrupted
    >>> exc = CampaignInterrupted(signal.SIGTERM, saved=3, total=5)
    >>> str(exc), exc.saved, isinstance(exc, KeyboardInterrupt)
    ('campaign interrupted by SIGTERM', 3, True)
    """

    def __init__(self, signum: int, saved: int = 0, total: int = 0) -> None:
        super().__init__(f"campaign interrupted by {signal.Signals(signum).name}")
        self.signum = signum
        self.saved = saved
        self.total = total


def default_engine() -> str:
    """``"fast"`` when :data:`crane_control.simulate.ENGINES` has it, else ``"blocks"``.

    Examples
    --------
    >>> from crane_control.campaign import default_engine
    >>> default_engine()
    'fast'
    """
    return "fast" if "fast" in ENGINES else "blocks"


# --------------------------------------------------------------------------- one chunk
def _scenario_state(scenario: Scenario) -> dict[str, Any]:
    """Picklable fields of a scenario (its option mappings are read-only proxies)."""
    state = {f.name: getattr(scenario, f.name) for f in dataclasses.fields(scenario)}
    state["hinf_options"] = dict(scenario.hinf_options)
    state["mrac_options"] = dict(scenario.mrac_options)
    return state


def _describe_error(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}".replace("\n", " ")


def _joined(messages: list[str]) -> str:
    return " | ".join(dict.fromkeys(messages))


#: The methods a campaign of sampled runs (``run_campaign(sampled=...)``) may run: those of ``simulate_sampled``.
SAMPLED_METHODS = ("proposed", "scheduled")
#: The keywords of :func:`~crane_control.sampled.simulate_sampled` a campaign's ``sampled`` dict may set.
SAMPLED_OPTIONS = ("Ts", "counts", "velocity", "tau_v", "adaptation_step", "engine", "adaptation", "delay", "noise",
                   "seed", "stopping")


def check_sampled(sampled: Any, methods: tuple[str, ...]) -> dict[str, Any] | None:
    """The ``sampled`` option of a campaign, checked: None, or keywords of ``simulate_sampled``.

    ``True`` is ``{}`` (its defaults: 1 kHz, 4096-count encoders, the
    observer, the compiled loop); a dict may set :data:`SAMPLED_OPTIONS`.
    Every method must be one of :data:`SAMPLED_METHODS`.  The values are
    checked by a zero-length run's validation, here, before any sample runs.

    Examples
    --------
    >>> from crane_control.campaign.runner import check_sampled
    >>> check_sampled({"counts": (4096, 16384)}, ("proposed", "scheduled"))
    {'counts': (4096, 16384)}
    >>> check_sampled(True, ("conventional", "proposed"))
    Traceback (most recent call last):
        ...
    ValueError: a sampled campaign runs ('proposed', 'scheduled'), not ['conventional']
    """
    if sampled is None or sampled is False:
        return None
    options = {} if sampled is True else sampled
    if not isinstance(options, dict):
        raise TypeError(f"sampled must be None, True or a dict of simulate_sampled keywords, got {sampled!r}")
    unknown = sorted(set(options) - set(SAMPLED_OPTIONS))
    if unknown:
        raise ValueError(f"sampled: unknown option(s) {unknown}; valid: {list(SAMPLED_OPTIONS)}")
    if not set(methods) <= set(SAMPLED_METHODS):
        others = [m for m in methods if m not in SAMPLED_METHODS]
        raise ValueError(f"a sampled campaign runs {SAMPLED_METHODS}, not {others}")
    from ..sampled import check_sampling_options

    check_sampling_options(**options)
    return dict(options)


def _run_method(scenario: Scenario, method: str, engine: str, hinf: Any, mrac: Any, row: dict[str, Any],
                sampled: dict[str, Any] | None = None) -> None:
    """Simulate one method (or its 2-DOF variant, ``split_method``) and fill its row (metrics, or status/error)."""
    method, two_dof = split_method(method)
    try:
        if sampled is not None:
            from ..sampled import simulate_sampled

            resp = simulate_sampled(scenario, method, hinf, mrac, **sampled)
        else:
            resp = simulate(scenario, method=method, engine=engine, hinf=hinf, mrac=mrac,
                            feedforward=True if two_dof else None)
    except RECORDED_ERRORS as exc:
        row.update(status="error", error=_describe_error(exc))
        return
    if getattr(resp, "success", True) is False:
        row.update(status="error", error=f"SimulationFailed: {getattr(resp, 'message', '')}".replace("\n", " "))
        return
    row.update(metrics(resp, scenario))


def _records(samples: pd.DataFrame) -> list[dict[str, Any]]:
    """``samples.to_dict("records")``, the same Python scalars, without pandas' per-row boxing.

    For the numeric frames of 64-bit columns a campaign draws (an eighth of
    the cost for a chunk of four samples); any other frame goes through
    pandas.
    """
    dtypes = list(samples.dtypes)
    if not all(isinstance(dt, np.dtype) and dt.kind in "iuf" and dt.itemsize == 8 for dt in dtypes):
        return samples.to_dict("records")
    columns = list(samples.columns)
    records = [dict(zip(columns, row, strict=True)) for row in samples.to_numpy(dtype=np.float64).tolist()]
    for col, dt in zip(columns, dtypes, strict=True):
        if dt.kind in "iu":  # integers exactly, not through float64
            for rec, v in zip(records, samples[col].to_numpy().tolist(), strict=True):
                rec[col] = v
    return records


def run_samples(samples: pd.DataFrame, scenario_state: dict[str, Any], design: str, engine: str,
                methods: tuple[str, ...] = METHOD_ORDER, sampled: dict[str, Any] | None = None) -> pd.DataFrame:
    """Run ``methods`` (default conventional and proposed) on every sample of ``samples``; one chunk's task.

    The conventional and proposed methods share the scenario's H∞ and MRAC
    designs; each baseline is designed by
    :func:`~crane_control.methods.method_setup` on the same (nominal or
    sampled) crane.

    A failure in :data:`RECORDED_ERRORS` (while building the scenario,
    designing or simulating) or a response with ``success=False`` is
    recorded in that row's ``status`` and ``error`` (metrics NaN); with
    ``design="per_sample"`` or an invalid realisation it marks both methods
    of the sample.  Warnings are recorded in ``warning``.  Deterministic: no
    random numbers are drawn here.  With ``sampled`` (keywords of
    :func:`~crane_control.sampled.simulate_sampled`) each method runs as the
    digital controller on encoders instead of in continuous time.

    Returns
    -------
    pandas.DataFrame
        Rows in the layout of :data:`~crane_control.campaign.TABLE_COLUMNS`.

    Examples
    --------
    One chunk's task, as an executor runs it:

    >>> import dataclasses
    >>> import crane_control as cc
    >>> from crane_control.campaign import run_samples
    >>> base = cc.paper_scenario(horizon=2.0, n_points=201)
    >>> state = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
    >>> chunk = run_samples(cc.campaign.latin_hypercube(2, seed=0), state, "nominal", "fast")
    >>> chunk[["sample", "method", "status"]].values.tolist()
    [[0, 'conventional', 'ok'], [0, 'proposed', 'ok'], [1, 'conventional', 'ok'], [1, 'proposed', 'ok']]
    """
    base = Scenario(**scenario_state)
    rows: list[dict[str, Any]] = []
    for rec in _records(samples):
        pair = {m: empty_row(rec, m) for m in methods}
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
        for method, row in pair.items():
            if scenario is None:
                row["warning"] = _joined(setup_warnings)
                continue
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                shared = split_method(method)[0] in METHOD_ORDER  # the baselines design their own (method_setup)
                # a sampled run sizes its own MRAC for the encoders' noise (simulate_sampled's default)
                _run_method(scenario, method, engine, hinf if shared else None,
                            mrac if shared and sampled is None else None, row, sampled)
            row["warning"] = _joined(setup_warnings + [str(w.message) for w in caught])
        rows.extend(pair.values())
    return table_frame(rows)


# --------------------------------------------------------------------------- checkpoints
def _fingerprint(config: dict[str, Any], samples: pd.DataFrame) -> str:
    h = hashlib.sha256(json.dumps(config, sort_keys=True, default=repr).encode())
    h.update(pd.util.hash_pandas_object(samples, index=False).to_numpy().tobytes())
    return h.hexdigest()


def _write_atomic(path: Path, write: Callable[[Path], None]) -> None:
    """Write through a temporary file and rename it, so a reader sees the old file or the new one."""
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _check_out_dir(out_dir: Path) -> None:
    """Refuse a file, or a missing folder whose nearest existing parent is not a writable folder (creates nothing)."""
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"out_dir = {str(out_dir)!r} is a file, not a folder; give a folder (created if missing)")
    parent = out_dir
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"cannot create the folder out_dir = {str(out_dir)!r}: {str(parent)!r} is a file")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"cannot write to out_dir = {str(out_dir)!r}: {str(parent)!r} is not writable")


def _writable_folder(out_dir: Path) -> None:
    """Raise ``ValueError`` unless ``out_dir`` is (or can be made) a writable folder."""
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"out_dir = {str(out_dir)!r} is a file, not a folder; give a folder (created if missing)")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"cannot create the folder out_dir = {str(out_dir)!r}: {exc.strerror or exc}") from None
    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise ValueError(f"out_dir = {str(out_dir)!r} is not writable")


class CampaignCheckpoint:
    """The checkpoint folder of one campaign: ``campaign.json`` and ``chunks/chunk_NNNNNN.pkl``.

    The manifest holds the campaign's ``fingerprint`` (a SHA-256 of the
    configuration: ``n``, ``seed``, ``ranges``, ``design``, ``engine``,
    ``chunk_size``, the base scenario, and of the samples) and its
    ``config``.  Every chunk file holds ``{"fingerprint", "chunk",
    "samples", "table"}``: a chunk is reused only by the campaign whose
    fingerprint it carries.

    Parameters
    ----------
    out_dir : path
        The folder (created when missing).
    fingerprint : str
        Of the campaign to run.
    config : dict
        Its configuration (JSON-able), written to the manifest and used to
        name what differs when a resume is refused.
    resume : bool
        Continue the campaign in ``out_dir``.

    Raises
    ------
    ValueError
        ``out_dir`` is a file or not writable; without ``resume``, the
        folder already holds a campaign (a manifest or chunks); with
        ``resume``, the manifest is missing, unreadable or belongs to
        another configuration.

    Notes
    -----
    Files are written atomically (a temporary file renamed over the
    target); an unreadable chunk is recomputed with a
    :class:`CheckpointWarning` and counted in :attr:`recomputed`; a chunk of
    another campaign (fingerprint mismatch) is refused with ``ValueError``.

    Examples
    --------
    >>> import tempfile
    >>> from crane_control.campaign import CampaignCheckpoint
    >>> out = tempfile.TemporaryDirectory()
    >>> checkpoint = CampaignCheckpoint(out.name, "0123abcd", {"n": 2, "seed": 0}, resume=False)
    >>> checkpoint.manifest.name, checkpoint.path(3).relative_to(out.name).as_posix()
    ('campaign.json', 'chunks/chunk_000003.pkl')
    >>> CampaignCheckpoint(out.name, "0123abcd", {"n": 2, "seed": 0}, resume=False)
    Traceback (most recent call last):
        ...
    ValueError: ... already holds a campaign (campaign.json or chunks/); pass resume=True (--resume) to continue it, ...
    >>> out.cleanup()
    """

    MANIFEST = "campaign.json"

    def __init__(self, out_dir: str | Path, fingerprint: str, config: dict[str, Any], *, resume: bool) -> None:
        self.out_dir = Path(out_dir)
        self.chunk_dir = self.out_dir / "chunks"
        self.manifest = self.out_dir / self.MANIFEST
        self.fingerprint = fingerprint
        self.config = config
        self.recomputed: list[int] = []
        _writable_folder(self.out_dir)
        existing = sorted(self.chunk_dir.glob("chunk_*.pkl")) if self.chunk_dir.is_dir() else []
        if not resume:
            if self.manifest.exists() or existing:
                raise ValueError(f"{self.out_dir} already holds a campaign ({self.manifest.name} or chunks/); "
                                 "pass resume=True (--resume) to continue it, or choose another folder")
        else:
            self._check_manifest(existing)
        self.chunk_dir.mkdir(exist_ok=True)
        _write_atomic(self.manifest, lambda p: p.write_text(json.dumps(
            {"fingerprint": fingerprint, "config": config}, indent=2, default=repr)))

    def _check_manifest(self, existing: list[Path]) -> None:
        if not self.manifest.exists():
            what = f"{len(existing)} chunk(s) but no" if existing else "no"
            raise ValueError(f"cannot resume {self.out_dir}: it holds {what} manifest {self.manifest.name}, so "
                             "nothing says which campaign its checkpoints belong to; run without resume in a "
                             "new folder")
        try:
            old = json.loads(self.manifest.read_text())
            old_fingerprint, old_config = old["fingerprint"], old.get("config", {})
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ValueError(f"cannot resume {self.out_dir}: its manifest {self.manifest} is not readable "
                             f"({type(exc).__name__}: {exc}); delete the folder or choose another") from None
        if old_fingerprint != self.fingerprint:
            diff = sorted(k for k in self.config if k != "scenario" and old_config.get(k) != self.config[k])
            raise ValueError(
                f"cannot resume {self.out_dir}: its checkpoints belong to another configuration "
                f"(differing: {diff or ['scenario or samples']}); use the same n, seed, design, engine, "
                "chunk_size, ranges and scenario, or another folder"
            )

    def path(self, k: int) -> Path:
        """File of chunk ``k``."""
        return self.chunk_dir / f"chunk_{k:06d}.pkl"

    def load(self, k: int, samples: pd.DataFrame) -> pd.DataFrame | None:
        """The table of chunk ``k`` if it is on disk and intact, else None (recompute it)."""
        path = self.path(k)
        if not path.exists():
            return None
        try:
            with open(path, "rb") as fh:
                record = pickle.load(fh)
            fingerprint, table = record["fingerprint"], record["table"]
            ok = (record["chunk"] == k and isinstance(table, pd.DataFrame)
                  and list(table.columns) == list(TABLE_COLUMNS)
                  and np.array_equal(np.unique(table["sample"].to_numpy()), samples["sample"].to_numpy()))
        except Exception as exc:  # an unreadable checkpoint is recomputed, never trusted
            reason = f"{type(exc).__name__}: {exc}"
        else:
            if fingerprint != self.fingerprint:
                raise ValueError(f"chunk file {path} belongs to another campaign (fingerprint {str(fingerprint)[:12]} "
                                 f"!= {self.fingerprint[:12]}); remove it or resume in the folder it came from")
            if ok:
                return table
            reason = "its samples or columns do not match"
        warnings.warn(f"checkpoint {path} is damaged ({reason}); recomputing chunk {k}", CheckpointWarning,
                      stacklevel=3)
        self.recomputed.append(k)
        return None

    def save(self, k: int, samples: pd.DataFrame, table: pd.DataFrame) -> None:
        """Write chunk ``k`` atomically, with the campaign's fingerprint."""
        record = {"fingerprint": self.fingerprint, "chunk": k, "samples": samples["sample"].tolist(),
                  "table": table}

        def dump(p: Path) -> None:
            with open(p, "wb") as fh:
                pickle.dump(record, fh, protocol=pickle.HIGHEST_PROTOCOL)

        _write_atomic(self.path(k), dump)


# --------------------------------------------------------------------------- executors
class _InProcessExecutor(Executor):
    """Runs each call in the calling process as it is submitted (``workers=1``)."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            if not isinstance(exc, Exception):
                raise
            fut.set_exception(exc)
        return fut


def _ignore_sigint() -> None:
    """Pool-worker initializer: Ctrl-C reaches the whole process group; only the parent acts on it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class _Interrupts:
    """SIGINT/SIGTERM raise :class:`CampaignInterrupted` in the main thread, but never inside :meth:`critical`.

    A checkpoint being written when the signal arrives is finished first, so
    the folder stays consistent.  Outside the main thread nothing is
    installed (Python allows signal handlers only there).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.pending: int | None = None
        self.in_critical = False
        self.previous: dict[int, Any] = {}

    def _handler(self, signum, frame) -> None:
        if self.in_critical:
            self.pending = signum
        else:
            raise CampaignInterrupted(signum)

    def __enter__(self) -> _Interrupts:
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self.previous[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self.previous.items():
            signal.signal(sig, old)

    @contextlib.contextmanager
    def critical(self) -> Iterator[None]:
        self.in_critical = True
        try:
            yield
        finally:
            self.in_critical = False
        if self.pending is not None:
            raise CampaignInterrupted(self.pending)


def _connect(client: Any, scheduler: str | None, timeout: float):
    """The Dask client to use and whether it is ours to close (None without Dask)."""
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
    try:
        return distributed.Client(scheduler, timeout=timeout, set_as_default=False), True
    except (OSError, TimeoutError) as exc:
        raise ConnectionError(f"cannot reach the Dask scheduler {scheduler!r} within {timeout:g} s "
                              f"({type(exc).__name__}: {exc}); nothing was run or written") from None


def _terminate(processes: list[multiprocessing.Process]) -> None:
    for proc in processes:
        proc.terminate()
    for proc in processes:
        proc.join(timeout=5)
        if proc.is_alive():  # pragma: no cover - a worker that ignores SIGTERM
            proc.kill()
            proc.join(timeout=5)


def _execute(executor: Executor, window: int, chunks: list[pd.DataFrame], pending: list[int],
             task: tuple[Any, ...], finish: Callable[[int, pd.DataFrame], None],
             interrupts: _Interrupts, lost: tuple[type[BaseException], ...] = (), retries: int = 0) -> None:
    """Submit the pending chunks, at most ``window`` at a time, and finish each as it completes.

    A chunk whose future raises one of ``lost`` (the executor lost the task,
    not the chunk failing) is submitted again, at most ``retries`` times;
    then a ``RuntimeError`` names it.  Any other exception propagates.
    """
    queue = list(pending)
    running: dict[Future, int] = {}
    losses: dict[int, int] = {}
    while queue or running:
        while queue and len(running) < window:
            k = queue.pop(0)
            running[executor.submit(run_samples, chunks[k], *task)] = k
        done, _ = wait(running, return_when=FIRST_COMPLETED)
        for fut in sorted(done, key=running.get):
            k = running.pop(fut)
            try:
                table = fut.result()
            except lost as exc:
                # every chunk is a pure function of its samples: running it again gives the same rows
                losses[k] = losses.get(k, 0) + 1
                if losses[k] > retries:
                    samples = chunks[k]["sample"]
                    raise RuntimeError(
                        f"chunk {k} (samples {samples.iloc[0]}..{samples.iloc[-1]}) was lost {losses[k]} times "
                        f"({_describe_error(exc)}); the chunks finished so far are in out_dir, if given, and "
                        "resume=True continues") from exc
                queue.insert(0, k)
                continue
            with interrupts.critical():
                finish(k, table)


def _shutdown(executor: Executor, pool_processes: list[multiprocessing.Process], interrupted: bool) -> None:
    """Stop the executor; on an interruption cancel what is queued and stop what runs."""
    if isinstance(executor, ProcessPoolExecutor):
        if interrupted:
            executor.shutdown(wait=False, cancel_futures=True)
            _terminate(pool_processes)
        executor.shutdown(wait=True)
    else:  # the in-process executor, or Dask's (its shutdown(wait=False) cancels the running futures)
        executor.shutdown(wait=not interrupted)


# --------------------------------------------------------------------------- the campaign
def _check_options(n, scenario, ranges, design, engine, chunk_size, workers, max_chunks, client, scheduler,
                   out_dir):
    check_sample_count(n)
    if out_dir is not None:
        _check_out_dir(Path(out_dir))
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    ranges.check_polytope(scenario.l_range)
    if design not in ("nominal", "per_sample"):
        raise ValueError(f"design = {design!r}; valid: 'nominal', 'per_sample'")
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r}; valid (available): {list(ENGINES)}")
    for name, v, lo in (("chunk_size", chunk_size, 1), ("workers", workers, 1)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"{name} = {v!r} must be an integer >= {lo}")
    if max_chunks is not None and (not isinstance(max_chunks, (int, np.integer)) or max_chunks < 0):
        raise ValueError(f"max_chunks = {max_chunks!r} must be None or an integer >= 0")
    if (client is not None or scheduler is not None) and workers > 1:
        raise ValueError("workers > 1 runs a local process pool; give it or a Dask client/scheduler, not both")


def _given_samples(samples: pd.DataFrame, n: int) -> pd.DataFrame:
    missing = [c for c in ("sample", *FACTOR_COLUMNS) if c not in samples.columns]
    if missing:
        raise ValueError(f"samples lacks the column(s) {missing}; needed: {['sample', *FACTOR_COLUMNS]}")
    if len(samples) != n:
        raise ValueError(f"n = {n!r} but samples has {len(samples)} rows")
    samples = samples[["sample", *FACTOR_COLUMNS]].reset_index(drop=True)
    if samples["sample"].duplicated().any():
        raise ValueError("samples has duplicate 'sample' indices")
    return samples.sort_values("sample", kind="stable").reset_index(drop=True)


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
    connect_timeout: float = CONNECT_TIMEOUT,
    methods: Any = METHOD_ORDER,
    sampled: Any = None,
) -> pd.DataFrame:
    """Run a paired robustness campaign (conventional vs proposed, and any baselines, on the same realisations).

    Parameters
    ----------
    n : int
        Number of samples (each runs every method).
    seed : int
        Seed of the Latin hypercube (:func:`~crane_control.campaign.latin_hypercube`);
        the only randomness of a campaign.
    ranges : UncertaintyRanges, optional
        Factor ranges (default :class:`UncertaintyRanges`); checked against
        the scenario's polytope.
    scenario : Scenario, optional
        The base scenario (default :func:`~crane_control.paper_scenario`);
        its non-sampled fields hold for every sample.
    design : {"nominal", "per_sample"}
        Design the controllers once for the nominal crane
        (``scenario.nominal_crane``), or for each sampled crane.
    engine : {"fast", "blocks"}, optional
        Simulation engine (default :func:`default_engine`).
    chunk_size : int
        Samples per task (and per checkpoint).
    workers : int
        Processes of a local ``ProcessPoolExecutor``; 1 runs in-process.
    client : distributed.Client, optional
        Run the chunks on this Dask client (through its
        ``concurrent.futures`` executor, ``client.get_executor()``).  A
        worker that dies is survived: Dask runs its tasks elsewhere, and a
        chunk whose task Dask gives up on (``KilledWorker``) or cancels is
        submitted again, up to
        :data:`~crane_control.campaign.runner.LOST_CHUNK_RETRIES` times.
    scheduler : str, optional
        Address of a Dask scheduler to connect to (a client is opened and
        closed here).  Exclusive with ``client`` and ``workers > 1``.
    out_dir : path, optional
        Folder of the checkpoints (:class:`CampaignCheckpoint`).  None: no
        checkpoints.
    resume : bool
        Reuse the chunks already in ``out_dir`` (its manifest must exist
        and name the same configuration); without it an ``out_dir`` holding
        a campaign is refused.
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
    connect_timeout : float
        Seconds to wait for ``scheduler`` (default :data:`CONNECT_TIMEOUT`).
    methods : sequence of str
        Methods of :data:`~crane_control.methods.METHODS` to run on every
        sample (default :data:`~crane_control.campaign.METHOD_ORDER`, the
        paper's pair; e.g. add ``"lqr", "zvd", "coulomb_ff",
        "scheduled_hinf"``), or their two-degree-of-freedom variants, the
        method's name with the suffix ``"_2dof"`` (``"scheduled_2dof"``:
        ``simulate(..., feedforward=True)``; continuous-time campaigns only).
        The default keeps the pair's campaigns as they were (tables,
        checkpoints) and their cost: ``"scheduled_hinf"`` adds a
        semidefinite design per crane, i.e. per sample with
        ``design="per_sample"``.
    sampled : None, True or dict, optional
        Run each method as the digital controller of
        :func:`~crane_control.sampled.simulate_sampled` (zero-order hold,
        quantised encoders, the velocity observer) instead of in continuous
        time: ``True`` for its defaults (1 kHz, 4096 counts, the compiled
        loop) or a dict of :data:`SAMPLED_OPTIONS` (e.g. ``{"counts": (4096,
        16384)}``).  The methods must be among :data:`SAMPLED_METHODS`; the
        metrics are those of the true plant state at the samples.

    Returns
    -------
    pandas.DataFrame
        One row per (sample, method), sorted by sample then method, columns
        :data:`~crane_control.campaign.TABLE_COLUMNS`; ``attrs`` hold
        ``seed``, ``n``, ``design``, ``engine``, ``complete`` and
        ``recomputed_chunks`` (damaged checkpoints that were recomputed).

    Raises
    ------
    ValueError
        Invalid options (including an ``n`` too large for the machine's
        memory), ranges outside the scenario's polytope, or an ``out_dir``
        that is a file, is not writable, or whose checkpoints do not belong
        to this campaign.
    ConnectionError
        ``scheduler`` cannot be reached within ``connect_timeout``; nothing
        is written.
    LMIError
        With ``design="nominal"``, when the nominal design is infeasible
        (designed once, up front; per-sample design failures are recorded).
    RuntimeError
        On Dask, a chunk whose task was lost more than
        :data:`~crane_control.campaign.runner.LOST_CHUNK_RETRIES` times (the
        message names the chunk and its samples); the chunks finished before
        are in ``out_dir``.
    CampaignInterrupted
        On SIGINT or SIGTERM: the pool's workers (or the Dask tasks) are
        stopped, the finished chunks are on disk, and ``resume=True``
        continues.

    Notes
    -----
    Samples are generated up front from the seed and every task is a pure
    function of its samples.  A failing sample (see :data:`RECORDED_ERRORS`)
    is recorded with its error.  Give Dask workers one thread each
    (``threads_per_worker=1``): the runs hold the GIL, and the warnings a run
    records are process-global state.

    Examples
    --------
    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario(horizon=2.0, n_points=201)  # a short horizon keeps the example quick
    >>> methods = ("conventional", "proposed", "lqr")
    >>> table = cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False, methods=methods)
    >>> table[["sample", "method", "status"]].values.tolist()[:3]
    [[0, 'conventional', 'ok'], [0, 'proposed', 'ok'], [0, 'lqr', 'ok']]
    >>> table.attrs["seed"], table.attrs["engine"], table.attrs["complete"]
    (0, 'fast', True)

    The same seed gives the same table:

    >>> table.equals(cc.campaign.run_campaign(2, seed=0, scenario=scenario, progress=False, methods=methods))
    True
    """
    # --- options and samples (nothing is touched on disk or on a cluster before they are valid)
    scenario = scenario if scenario is not None else paper_scenario()
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    ranges = ranges if ranges is not None else UncertaintyRanges(l_range=scenario.l_range)
    engine = engine if engine is not None else default_engine()
    _check_options(n, scenario, ranges, design, engine, chunk_size, workers, max_chunks, client, scheduler,
                   out_dir)
    methods = check_methods(methods)
    sampled = check_sampled(sampled, methods)
    samples = latin_hypercube(n, seed, ranges) if samples is None else _given_samples(samples, n)

    # --- the executor's cluster first: an unreachable scheduler fails before anything is written
    dask_client, own_client = _connect(client, scheduler, connect_timeout)
    try:
        if design == "nominal":
            # one design serves every sample: design it here, so that an infeasible nominal design stops the
            # campaign at once (instead of failing every sample) and forked workers inherit the cached design
            scenario.designs()
            for method in methods:
                method_setup(scenario, split_method(method)[0])
                if sampled is not None:
                    # the observer and the noise-aware MRAC too: a forked worker must not start a solver (its
                    # thread pool was started here, and a fork keeps its locks but not its threads)
                    from ..sampled import sampled_designs

                    sampled_designs(scenario, method, **{k: v for k, v in sampled.items()
                                                         if k in ("Ts", "counts", "velocity", "adaptation")})
        state = _scenario_state(scenario)
        chunks = [samples.iloc[i:i + chunk_size].reset_index(drop=True)
                  for i in range(0, len(samples), chunk_size)]
        config = {"n": int(n), "seed": int(seed), "design": design, "engine": engine,
                  "chunk_size": int(chunk_size), "ranges": ranges.as_dict(), "scenario": repr(sorted(state.items()))}
        if methods != METHOD_ORDER:  # the pair's checkpoints keep their fingerprint
            config["methods"] = list(methods)
        if sampled is not None:
            config["sampled"] = repr(sorted(sampled.items()))

        # --- checkpoints: the manifest, and the chunks a resume reuses
        checkpoint = None
        results: dict[int, pd.DataFrame] = {}
        if out_dir is not None:
            checkpoint = CampaignCheckpoint(out_dir, _fingerprint(config, samples), config, resume=resume)
            if resume:
                for k, chunk in enumerate(chunks):
                    table = checkpoint.load(k, chunk)
                    if table is not None:
                        results[k] = table
        pending = [k for k in range(len(chunks)) if k not in results]
        if max_chunks is not None:
            pending = pending[:max_chunks]

        # --- run the pending chunks on one executor
        _run_pending(chunks, pending, results, checkpoint, (state, design, engine, methods, sampled), workers,
                     dask_client, mp_context, progress, len(samples))
    finally:
        if own_client:
            dask_client.close()

    # --- the table
    parts = [results[k] for k in sorted(results)]
    table = sort_table(pd.concat(parts, ignore_index=True) if parts else table_frame([]))
    table.attrs.update(seed=int(seed), n=int(n), design=design, engine=engine, methods=list(methods), sampled=sampled,
                       complete=len(results) == len(chunks),
                       recomputed_chunks=len(checkpoint.recomputed) if checkpoint is not None else 0)
    return table


def _run_pending(chunks, pending, results, checkpoint, task, workers, dask_client, mp_context, progress,
                 n_samples) -> None:
    """Run ``pending`` chunks into ``results`` (and the checkpoint), stopping cleanly on SIGINT/SIGTERM."""
    if not pending:
        return
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_samples, initial=sum(len(chunks[k]) for k in results), unit="sample",
                   desc="campaign")

    def finish(k: int, table: pd.DataFrame) -> None:
        if checkpoint is not None:
            checkpoint.save(k, chunks[k], table)
        results[k] = table
        if bar is not None:
            bar.update(len(chunks[k]))

    before = set(multiprocessing.active_children())
    lost: tuple[type[BaseException], ...] = ()
    if dask_client is not None:
        from distributed import KilledWorker

        executor: Executor = dask_client.get_executor(pure=False)
        window = len(pending)
        # distributed moves the tasks of a dead worker to the others by itself, but only up to
        # distributed.scheduler.allowed-failures deaths per task; past that (KilledWorker), or when a task is
        # cancelled, the chunk is most likely fine (something else killed its workers) and is submitted
        # again, a bounded number of times so that a chunk that kills its workers itself cannot loop forever
        lost = (KilledWorker, CancelledError)
    elif workers == 1:
        executor, window = _InProcessExecutor(), 1
    else:
        ctx = multiprocessing.get_context(mp_context) if mp_context else None
        executor = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_ignore_sigint)
        window = 2 * workers
    interrupted = False
    try:
        with _Interrupts() as interrupts:
            try:
                _execute(executor, window, chunks, pending, task, finish, interrupts, lost, LOST_CHUNK_RETRIES)
            except BaseException:
                interrupted = True
                raise
            finally:
                pool_processes = [p for p in multiprocessing.active_children() if p not in before]
                _shutdown(executor, pool_processes, interrupted)
    except CampaignInterrupted as exc:
        exc.saved, exc.total = len(results), len(chunks)
        raise
    finally:
        if bar is not None:
            bar.close()

