"""Robustness campaigns: LHS design, executors, checkpoints and resume, failures, paired statistics, CLI."""

from __future__ import annotations

import math
import os
import pickle
import signal
import subprocess
import sys
import threading
import time
import warnings
from concurrent.futures import Executor, Future
from pathlib import Path

import numpy as np
import pandas as pd
import pandas.testing as pd_testing
import pytest
import scipy.stats

import crane_control
from crane_control import campaign as cmp
from crane_control.campaign import (
    FACTOR_COLUMNS,
    FACTORS,
    TABLE_COLUMNS,
    UncertaintyRanges,
    latin_hypercube,
    paired_statistics,
    run_campaign,
    runner,
    sample_scenario,
)
from crane_control.cli import main as cli_main
from crane_control.metrics import METRIC_NAMES, metrics
from crane_control.scenario import paper_scenario

# A short horizon keeps every run cheap on either engine; 4 samples in 2 chunks of 2.
N, SEED, CHUNK = 4, 11, 2


@pytest.fixture(scope="module")
def base():
    return paper_scenario(horizon=1.0, n_points=101)


@pytest.fixture(scope="module")
def serial(base):
    """The reference: the serial, in-process campaign on the fast engine (shared by the module)."""
    return run_campaign(N, SEED, scenario=base, engine="fast", chunk_size=CHUNK, workers=1, progress=False)


@pytest.fixture(scope="module")
def paper_campaign():
    """Four samples on the paper's full 10 s horizon: every conventional run stays stuck off target."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # the campaign and its statistics raise none
        table = run_campaign(4, 0, engine="fast", chunk_size=4, progress=False)
        stats = paired_statistics(table)
    return table, stats


def assert_same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd_testing.assert_frame_equal(a, b, check_exact=True)


# --------------------------------------------------------------------------- LHS design
def test_lhs_stratified_within_bounds_and_deterministic():
    ranges = UncertaintyRanges()
    n = 17
    s = latin_hypercube(n, 5, ranges)
    assert list(s.columns) == ["sample", *FACTOR_COLUMNS]
    assert s["sample"].tolist() == list(range(n))
    for f in FACTORS:
        lo, hi = getattr(ranges, f)
        v = s[f].to_numpy()
        assert np.all((v >= lo) & (v <= hi)), f
        strata = np.floor((v - lo) / (hi - lo) * n).astype(int)
        assert sorted(strata) == list(range(n)), f"{f} is not one sample per stratum"
    assert np.all(s["f_s"] >= s["f_c"])
    np.testing.assert_allclose(s["f_s"], s["f_s_ratio"] * s["f_c"])
    pd_testing.assert_frame_equal(s, latin_hypercube(n, 5, ranges))
    assert not np.allclose(s[list(FACTORS)].to_numpy(), latin_hypercube(n, 6, ranges)[list(FACTORS)].to_numpy())


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"f_c": (3.0, 1.5)}, "f_c.*low > high"),
        ({"f_s_ratio": (0.9, 1.2)}, "f_s_ratio.*f_s < f_c"),
        ({"l_start": (0.45, 0.69)}, "l_start.*polytope"),
        ({"l_end": (0.05, 0.3)}, "l_end.*polytope"),
        ({"m_p": (0.0, 0.5)}, "m_p"),
        ({"duration": (0.0, 1.0)}, "duration"),
        ({"t_start": (-1.0, 1.0)}, "t_start"),
        ({"r_final": (0.3, math.inf)}, "r_final.*finite"),
        ({"f_v": "abc"}, "f_v"),
    ],
)
def test_bad_ranges_raise_naming_the_factor(kwargs, match):
    with pytest.raises(ValueError, match=match):
        UncertaintyRanges(**kwargs)


def test_ranges_checked_against_the_scenario_polytope(base):
    narrow = base.replace(l_range=(0.3, 0.7), rope=base.rope.__class__(0.6, 0.4))
    with pytest.raises(ValueError, match="l_end.*polytope"):
        run_campaign(2, 0, scenario=narrow, ranges=UncertaintyRanges(), progress=False)
    with pytest.raises(ValueError, match="design"):
        run_campaign(2, 0, scenario=base, design="both", progress=False)
    with pytest.raises(ValueError, match="chunk_size"):
        run_campaign(2, 0, scenario=base, chunk_size=0, progress=False)


def test_sample_scenario_realisation(base):
    row = latin_hypercube(3, 1).iloc[2]
    nominal = sample_scenario(base, row, "nominal")
    assert nominal.crane.f_s == row["f_s"] and nominal.crane.m_p == row["m_p"]
    assert nominal.rope.l_end == row["l_end"] and nominal.r_final == row["r_final"]
    assert nominal.nominal_crane == base.nominal_crane
    per = sample_scenario(base, row, "per_sample")
    assert per.nominal_crane == per.crane


# --------------------------------------------------------------------------- executors
def test_serial_table_layout(serial):
    assert list(serial.columns) == list(TABLE_COLUMNS)
    assert len(serial) == 2 * N
    assert serial["sample"].tolist() == [i for i in range(N) for _ in range(2)]
    assert serial["method"].tolist() == ["conventional", "proposed"] * N
    assert (serial["status"] == "ok").all(), serial["error"].tolist()
    assert np.isfinite(serial[["ise", "effort", "peak_current"]].to_numpy()).all()
    # both methods of a sample ran on the same realisation
    for col in FACTOR_COLUMNS:
        assert (serial.groupby("sample")[col].nunique() == 1).all()
    pd_testing.assert_frame_equal(serial[["sample", *FACTOR_COLUMNS]].iloc[::2].reset_index(drop=True),
                                  latin_hypercube(N, SEED))
    assert serial.attrs["complete"] is True


@pytest.mark.slow
def test_process_pool_matches_serial(base, serial):
    table = run_campaign(N, SEED, scenario=base, chunk_size=CHUNK, workers=2, progress=False)
    assert_same(table, serial)


@pytest.mark.slow
def test_dask_local_cluster_matches_serial(base, serial):
    import distributed
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        table = run_campaign(N, SEED, scenario=base, chunk_size=1, client=client, progress=False)
    # chunk_size does not change the table either
    assert_same(table, serial)


def _hold_chunks():
    """A function for ``client.run(f, gate)``: on a worker, every chunk but the first waits (up to 60 s) for ``gate``.

    Made inside a function so that cloudpickle sends it by value (the workers need not import the tests).
    The task is pickled by name, so the worker runs the wrapper in place of ``run_samples``.
    """

    def hold(gate: str) -> int:
        import os
        import time
        from pathlib import Path

        from crane_control.campaign import runner as worker_runner

        real = worker_runner.run_samples

        def gated(samples, *args):
            deadline = time.monotonic() + 60
            while samples["sample"].iloc[0] != 0 and not Path(gate).exists() and time.monotonic() < deadline:
                time.sleep(0.01)
            return real(samples, *args)

        worker_runner.run_samples = gated
        return os.getpid()

    return hold


@pytest.mark.slow
# Dask's default allowed-failures (3): the scheduler moves the dead worker's chunks. The runner's own
# resubmission of a chunk Dask gives up on (allowed-failures 0 here) is the fake-executor test's above; the
# same LocalCluster run with 0 passes too, at another 20-30 s of the suite.
@pytest.mark.parametrize("allowed_failures", [3], ids=["dask_reschedules"])
def test_campaign_survives_a_killed_dask_worker(base, serial, tmp_path, allowed_failures):
    """SIGKILL of one of two LocalCluster workers while chunks run on it: the campaign ends with the serial table.

    Every chunk after the first waits at a gate that opens only once the scheduler has dropped the killed
    worker, so the kill lands mid-campaign however fast the machine is.  With Dask's default allowed-failures
    (3) the scheduler moves the dead worker's chunks itself; with 0 it gives up on them (``KilledWorker``)
    and the runner submits them again.
    """
    import distributed

    out, gate = tmp_path / "camp", tmp_path / "gate"
    seen: dict = {}
    submitted: list[int] = []
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, scheduler_kwargs={"allowed_failures": allowed_failures},
                                  ) as cluster, distributed.Client(cluster) as client:
        pids = client.run(_hold_chunks(), str(gate))
        real_get_executor = client.get_executor

        def counting_executor(**kwargs):  # which chunks the runner submits, resubmissions included
            executor = real_get_executor(**kwargs)
            real_submit = executor.submit

            def submit(fn, samples, *args, **kw):
                submitted.append(int(samples["sample"].iloc[0]))
                return real_submit(fn, samples, *args, **kw)

            executor.submit = submit
            return executor

        client.get_executor = counting_executor

        def kill_a_busy_worker() -> None:
            try:
                deadline = time.monotonic() + 120
                while not (out / "chunks" / "chunk_000000.pkl").exists():
                    assert time.monotonic() < deadline, "the first chunk never finished"
                    time.sleep(0.01)
                busy = {w: keys for w, keys in client.processing().items() if keys}
                victim = min(busy)
                seen.update(saved=len(list((out / "chunks").glob("chunk_*.pkl"))), in_flight=len(busy[victim]))
                os.kill(pids[victim], signal.SIGKILL)
                while victim in client.scheduler_info()["workers"]:
                    assert time.monotonic() < deadline, "the scheduler never noticed the killed worker"
                    time.sleep(0.01)
                seen["lost"] = victim
            except BaseException as exc:  # reported by the test's thread below
                seen["error"] = exc
            finally:
                gate.write_text("open")

        killer = threading.Thread(target=kill_a_busy_worker, daemon=True)
        killer.start()
        try:
            table = run_campaign(N, SEED, scenario=base, chunk_size=1, client=client, out_dir=out, progress=False)
        finally:
            gate.write_text("open")
            killer.join(timeout=30)
    assert "error" not in seen, seen["error"]
    # the kill landed mid-campaign: one chunk saved of N, a chunk in flight on the worker the scheduler lost
    assert seen["saved"] == 1 and seen["in_flight"] >= 1 and seen["lost"] in pids, seen
    assert_same(table, serial)
    if allowed_failures:
        assert sorted(submitted) == list(range(N)), "Dask moves the chunks; the runner submits each once"
    else:
        assert len(submitted) > N and sorted(set(submitted)) == list(range(N)), submitted
    # the checkpoints are whole and intact: a resume reads every chunk and computes nothing
    assert not list(out.rglob("*.tmp*"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", cmp.CheckpointWarning)
        resumed = run_campaign(N, SEED, scenario=base, chunk_size=1, out_dir=out, resume=True, max_chunks=0,
                               progress=False)
    assert_same(resumed, serial)


class _Lost(Exception):
    """Stands for Dask's KilledWorker in the executor below."""


class _LosingExecutor(Executor):
    """Fails the first ``losses[sample]`` submissions of a chunk with ``_Lost``, else returns its first sample."""

    def __init__(self, losses: dict[int, int], error: type[Exception] = _Lost) -> None:
        self.losses, self.error, self.submitted = dict(losses), error, []

    def submit(self, fn, samples, *args):
        k = int(samples["sample"].iloc[0])
        self.submitted.append(k)
        fut: Future = Future()
        if self.losses.get(k, 0) > 0:
            self.losses[k] -= 1
            fut.set_exception(self.error(f"worker running chunk {k} died"))
        else:
            fut.set_result(k)
        return fut


def test_lost_chunks_are_resubmitted_a_bounded_number_of_times_then_named():
    chunks = [pd.DataFrame({"sample": [2 * k, 2 * k + 1]}) for k in range(3)]

    def run(executor, retries):
        finished: dict[int, object] = {}
        runner._execute(executor, 3, chunks, [0, 1, 2], (), finished.__setitem__, runner._Interrupts(),
                        (_Lost,), retries)
        return finished

    # chunk 1 (samples 2, 3) lost twice: submitted again each time, finished once
    executor = _LosingExecutor({2: 2})
    assert run(executor, 2) == {0: 0, 1: 2, 2: 4}
    assert sorted(executor.submitted) == [0, 2, 2, 2, 4]
    # lost once more than the retries allow: the error names the chunk, its samples and the cause
    with pytest.raises(RuntimeError, match=r"chunk 1 \(samples 2\.\.3\) was lost 3 times \(_Lost: worker running "
                                           r"chunk 2 died\).*resume=True") as info:
        run(_LosingExecutor({2: 3}), 2)
    assert isinstance(info.value.__cause__, _Lost)
    # a chunk that fails for another reason is not run again: its error propagates as it is
    executor = _LosingExecutor({2: 1}, error=KeyError)
    with pytest.raises(KeyError, match="chunk 2 died"):
        run(executor, 2)
    assert executor.submitted.count(2) == 1


# --------------------------------------------------------------------------- checkpoints
@pytest.mark.slow
def test_interrupted_campaign_resumes_to_the_same_table(base, serial, tmp_path):
    out = tmp_path / "camp"
    partial = run_campaign(N, SEED, scenario=base, chunk_size=CHUNK, out_dir=out, max_chunks=1, progress=False)
    assert partial.attrs["complete"] is False
    assert len(partial) == 2 * CHUNK
    assert sorted(p.name for p in (out / "chunks").iterdir()) == ["chunk_000000.pkl"]
    with pytest.raises(ValueError, match="resume"):
        run_campaign(N, SEED, scenario=base, chunk_size=CHUNK, out_dir=out, progress=False)
    with pytest.raises(ValueError, match="another configuration.*seed"):
        run_campaign(N, SEED + 1, scenario=base, chunk_size=CHUNK, out_dir=out, resume=True, progress=False)

    calls = []
    real = runner.run_samples

    def spy(samples, *args):
        calls.append(samples["sample"].tolist())
        return real(samples, *args)

    mp = pytest.MonkeyPatch()
    mp.setattr(runner, "run_samples", spy)
    try:
        resumed = run_campaign(N, SEED, scenario=base, chunk_size=CHUNK, out_dir=out, resume=True, progress=False)
    finally:
        mp.undo()
    assert calls == [[2, 3]], "the chunk on disk must not be recomputed"
    assert_same(resumed, serial)
    # a damaged checkpoint is recomputed, not trusted
    (out / "chunks" / "chunk_000001.pkl").write_bytes(b"garbage")
    with pytest.warns(cmp.CheckpointWarning, match="chunk_000001.*recomputing chunk 1"):
        again = run_campaign(N, SEED, scenario=base, chunk_size=CHUNK, out_dir=out, resume=True, progress=False)
    assert_same(again, serial)
    assert again.attrs["recomputed_chunks"] == 1 and resumed.attrs["recomputed_chunks"] == 0
    with open(out / "chunks" / "chunk_000001.pkl", "rb") as fh:
        assert_same(pickle.load(fh)["table"], serial.iloc[4:].reset_index(drop=True))


def test_resume_refuses_a_missing_or_foreign_manifest_and_foreign_chunks(base, tmp_path):
    """Deleting campaign.json of a seed-3 run, then resuming with seed 4, must not reuse seed-3 chunks."""
    kw = dict(scenario=base, chunk_size=1, progress=False)
    out = tmp_path / "seed3"
    run_campaign(2, 3, out_dir=out, **kw)
    (out / "campaign.json").unlink()
    with pytest.raises(ValueError, match="2 chunk.*no manifest campaign.json"):
        run_campaign(2, 4, out_dir=out, resume=True, **kw)
    with pytest.raises(ValueError, match="already holds a campaign"):
        run_campaign(2, 4, out_dir=out, **kw)
    # a folder of seed 4 (manifest, no chunk yet) with a seed-3 chunk copied in: the chunk is refused
    other = tmp_path / "seed4"
    run_campaign(2, 4, out_dir=other, max_chunks=0, **kw)
    (other / "chunks" / "chunk_000000.pkl").write_bytes((out / "chunks" / "chunk_000000.pkl").read_bytes())
    with pytest.raises(ValueError, match="chunk_000000.pkl belongs to another campaign"):
        run_campaign(2, 4, out_dir=other, resume=True, **kw)
    # an unreadable manifest is named, not a JSONDecodeError traceback
    (other / "campaign.json").write_text("{not json")
    with pytest.raises(ValueError, match="manifest .*campaign.json is not readable.*JSONDecodeError"):
        run_campaign(2, 4, out_dir=other, resume=True, **kw)
    # every chunk carries the fingerprint of its campaign
    with open(out / "chunks" / "chunk_000001.pkl", "rb") as fh:
        record = pickle.load(fh)
    assert record["chunk"] == 1 and record["samples"] == [1] and len(record["fingerprint"]) == 64


def test_out_dir_must_be_a_writable_folder(base, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ValueError, match="is a file, not a folder"):
        run_campaign(1, 0, scenario=base, out_dir=blocker, progress=False)
    with pytest.raises(ValueError, match="cannot create the folder"):
        run_campaign(1, 0, scenario=base, out_dir=blocker / "sub", progress=False)


def test_size_is_checked_before_allocating():
    with pytest.raises(ValueError, match=r"n = 100000000000 samples would need .* GiB"):
        run_campaign(100_000_000_000, 0, progress=False)
    with pytest.raises(ValueError, match="GiB"):
        latin_hypercube(100_000_000_000, 0)


def test_unreachable_scheduler_fails_fast_and_writes_nothing(base, tmp_path):
    out = tmp_path / "never"
    start = time.monotonic()
    with pytest.raises(ConnectionError, match="cannot reach the Dask scheduler.*nothing was run or written"):
        run_campaign(2, 0, scenario=base, scheduler="tcp://127.0.0.1:9", out_dir=out, connect_timeout=2.0,
                     progress=False)
    assert time.monotonic() - start < 30  # bounded by the timeout, not a hang
    assert not out.exists()


def _children(pid: int) -> set[int]:
    """Every descendant of ``pid`` (from /proc: this test runs on Linux)."""
    found, todo = set(), [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                kids = {int(k) for k in (task / "children").read_text().split()}
            except OSError:
                continue
            todo.extend(kids - found)
            found |= kids
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_killed_campaign_leaves_no_worker_and_consistent_checkpoints(tmp_path, signum):
    out = tmp_path / "killed"
    # long enough (about 2 s on two workers) that the signal lands mid-campaign: with 12 samples of 2 s the
    # whole campaign once ended between two polls of this loop
    n = 200
    cmd = [sys.executable, "-m", "crane_control.cli", "campaign", "--n", str(n), "--workers", "2", "--chunk-size",
           "1", "--horizon", "2", "--out", str(out), "--no-progress"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    workers: set[int] = set()
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        workers |= _children(proc.pid)
        if len(workers) >= 2 and list((out / "chunks").glob("chunk_*.pkl")):
            break
        time.sleep(0.1)
    assert proc.poll() is None, f"the campaign ended before it could be interrupted: {proc.communicate()}"
    workers |= _children(proc.pid)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "interrupted" in err and "--resume" in err, err
    time.sleep(0.5)
    assert not [w for w in workers if _alive(w)], "a worker process outlived the campaign"
    assert not list(out.rglob("*.tmp*")), "a half-written checkpoint was left behind"
    saved = sorted(out.glob("chunks/chunk_*.pkl"))
    assert 1 <= len(saved) < n
    with warnings.catch_warnings():
        warnings.simplefilter("error", cmp.CheckpointWarning)  # every saved chunk is intact
        table = run_campaign(n, 0, scenario=paper_scenario(horizon=2.0, n_points=401), chunk_size=1,
                             out_dir=out, resume=True, max_chunks=0, progress=False)
    assert len(table) == 2 * len(saved) and table.attrs["recomputed_chunks"] == 0


# --------------------------------------------------------------------------- failures
def test_failing_samples_are_recorded(base, monkeypatch):
    samples = latin_hypercube(3, 2)
    samples.loc[1, "l_end"] = 0.05  # leaves the polytope [0.1, 0.7]: the realisation is invalid
    real = runner.simulate

    def flaky(scenario, method="proposed", *args, **kwargs):
        if method == "proposed" and scenario.r_final == samples.loc[2, "r_final"]:
            from crane_control.hybrid import HybridSimulationError

            raise HybridSimulationError("injected divergence")
        return real(scenario, method, *args, **kwargs)

    monkeypatch.setattr(runner, "simulate", flaky)
    table = run_campaign(3, 0, samples=samples, scenario=base.replace(on_polytope_exit="raise"), chunk_size=2,
                         progress=False)
    assert table["status"].tolist() == ["ok", "ok", "error", "error", "ok", "error"]
    assert "ValueError" in table.loc[2, "error"] and "polytope" in table.loc[2, "error"]
    assert table.loc[5, "error"] == "HybridSimulationError: injected divergence"
    assert table.loc[table["status"] == "error", list(METRIC_NAMES)].isna().all().all()
    assert (table.loc[table["status"] == "ok", "error"] == "").all()
    good = table[table["status"] == "ok"]
    assert np.isfinite(good[["ise", "effort"]].to_numpy()).all()
    # the intact rows equal a clean run of the same samples
    clean = run_campaign(1, 0, samples=samples.iloc[[0]], scenario=base, progress=False)
    assert_same(table.iloc[:2].reset_index(drop=True), clean)
    stats = paired_statistics(table)
    assert (stats["n_pairs"] + stats["n_missing"] == 1).all() and (stats["n_failed"] == 2).all()


def test_a_response_that_failed_is_recorded_as_an_error(base, monkeypatch):
    """simulate() may return success=False instead of raising: the row is an error with NaN metrics."""
    from crane_control.response import CraneResponse

    real = runner.simulate

    def failing(scenario, method="proposed", *args, **kwargs):
        if method == "conventional":
            good = real(scenario, method, *args, **kwargs)
            return CraneResponse(good.time, good.outputs, output_labels=list(good.output_labels), success=False,
                                 message="solver gave up at t = 0.3 s")
        return real(scenario, method, *args, **kwargs)

    monkeypatch.setattr(runner, "simulate", failing)
    table = run_campaign(1, 0, scenario=base, progress=False)
    assert table["status"].tolist() == ["error", "ok"]
    assert table.loc[0, "error"] == "SimulationFailed: solver gave up at t = 0.3 s"
    assert table.loc[0, list(METRIC_NAMES)].isna().all()


def test_infeasible_per_sample_design_is_recorded(base, monkeypatch):
    from crane_control.lmi import LMIError

    samples = latin_hypercube(2, 4)
    original = type(base).designs

    def designs(self):
        if self.nominal_crane.m_p == samples.loc[0, "m_p"]:
            raise LMIError("injected infeasible design")
        return original(self)

    monkeypatch.setattr(type(base), "designs", designs)
    table = run_campaign(2, 4, samples=samples, scenario=base, design="per_sample", progress=False)
    assert table["status"].tolist() == ["error", "error", "ok", "ok"]
    assert table.loc[0, "error"] == "LMIError: injected infeasible design"


# --------------------------------------------------------------------------- statistics
def _hand_table(conv: dict[str, list[float]], prop: dict[str, list[float]]) -> pd.DataFrame:
    n = len(next(iter(conv.values())))
    rows = []
    for i in range(n):
        for method, vals in (("conventional", conv), ("proposed", prop)):
            row = {"sample": i, "method": method, "status": "ok", "error": "", "warning": ""}
            row.update({f: 1.0 for f in FACTOR_COLUMNS})
            row.update({m: float(vals[m][i]) if m in vals else 0.0 for m in METRIC_NAMES})
            rows.append(row)
    return pd.DataFrame(rows, columns=list(TABLE_COLUMNS))


def test_paired_statistics_against_direct_computation():
    c = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0])
    d = np.array([-0.5, 0.2, -1.3, -0.7, 0.0, -2.1, 0.4, -0.9])
    p = c + d
    table = _hand_table({"ise": c, "overshoot": [0.1] * 8, "settling_time": [1.0, math.inf, math.inf] + [2.0] * 5},
                        {"ise": p, "overshoot": [0.1] * 8, "settling_time": [2.0, math.inf, 3.0] + [2.0] * 5})
    stats = paired_statistics(table, ["ise", "overshoot", "settling_time"], n_boot=500, seed=3).set_index("metric")
    ise = stats.loc["ise"]
    assert ise["n_pairs"] == 8 and ise["note"] == ""
    assert ise["median_diff"] == pytest.approx(np.median(p - c))
    assert ise["median_conventional"] == pytest.approx(np.median(c))
    assert ise["median_proposed"] == pytest.approx(np.median(p))
    assert ise["win_rate"] == pytest.approx(5 / 8)  # five negative differences: proposed lower
    assert ise["tie_rate"] == pytest.approx(1 / 8)
    assert ise["wilcoxon_p"] == pytest.approx(scipy.stats.wilcoxon(p - c).pvalue)
    # the percentile bootstrap of the median difference, resampling pairs, written out by hand
    rng = np.random.default_rng(3)
    boot = np.median(d[rng.integers(0, 8, size=(500, 8))], axis=1)
    assert ise["ci_low"] == pytest.approx(np.quantile(boot, 0.025))
    assert ise["ci_high"] == pytest.approx(np.quantile(boot, 0.975))
    assert ise["ci_low"] <= ise["median_diff"] <= ise["ci_high"]
    # all-zero differences: no evidence either way, no error
    ov = stats.loc["overshoot"]
    assert ov["median_diff"] == 0 and ov["win_rate"] == 0 and ov["wilcoxon_p"] == 1.0
    assert ov["ci_low"] == ov["ci_high"] == 0
    # inf vs inf is a tie; inf vs finite is an order, not a number
    st = stats.loc["settling_time"]
    assert st["tie_rate"] == pytest.approx(6 / 8) and st["win_rate"] == pytest.approx(1 / 8)  # inf -> 3 s wins
    assert st["n_censored_conventional"] == 2 and st["n_censored_proposed"] == 1
    assert st["median_diff"] == 0.0  # the middle pairs are ties (2 s vs 2 s)
    assert math.isnan(st["ci_low"]) and math.isnan(st["ci_high"]) and "censored" in st["note"]
    assert np.isfinite(st["wilcoxon_p"]) and "ranks the censored" in st["note"]
    # deterministic in the seed
    pd_testing.assert_frame_equal(paired_statistics(table, ["ise"], n_boot=500, seed=3),
                                  paired_statistics(table, ["ise"], n_boot=500, seed=3))


def test_statistics_of_runs_that_never_settle_are_censored_not_numbers():
    """Every conventional run never settles: no -inf median, no NaN interval without a reason."""
    n = 9
    conv = {"settling_time": [math.inf] * n, "ise": np.arange(1.0, n + 1)}
    prop = {"settling_time": np.linspace(3.0, 5.0, n), "ise": np.arange(1.0, n + 1) - 0.5}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "invalid value encountered in subtract" from inf - inf
        stats = paired_statistics(_hand_table(conv, prop), ["settling_time", "ise"]).set_index("metric")
    st = stats.loc["settling_time"]
    assert st["median_conventional"] == math.inf  # "more than the horizon", the censored median
    assert st["median_proposed"] == pytest.approx(4.0)
    assert math.isnan(st["median_diff"]) and math.isnan(st["ci_low"]) and math.isnan(st["ci_high"])
    assert st["win_rate"] == 1.0 and st["n_censored_conventional"] == n and st["n_censored_proposed"] == 0
    assert "not defined" in st["note"] and "no bootstrap interval" in st["note"]
    # a fully defined metric next to it has a number and an interval and no note
    ise = stats.loc["ise"]
    assert ise["median_diff"] == -0.5 and ise["ci_low"] == ise["ci_high"] == -0.5 and ise["note"] == ""
    md = cmp.statistics_markdown(stats.reset_index())
    assert "censored conventional" in md and "- settling_time:" in md


def test_paper_campaign_has_censored_settling_and_no_runtime_warning(paper_campaign):
    table, stats = paper_campaign
    conv = table[table["method"] == "conventional"]
    assert np.isinf(conv["settling_time"]).all(), "the premise: conventional runs stay stuck off target"
    st = stats.set_index("metric").loc["settling_time"]
    assert math.isnan(st["ci_low"]) and st["note"] and st["n_censored_conventional"] == 4
    assert np.isfinite(stats.set_index("metric").loc["ise", ["ci_low", "ci_high"]].astype(float)).all()
    # the after-settling metrics exist only for runs that settled
    settled = np.isfinite(table["settling_time"])
    assert table.loc[settled, "switches_after_settling"].notna().all()
    assert table.loc[~settled, "current_rms_after_settling"].isna().all()


def test_campaign_rope_rms_is_the_hoist_servos_offset_for_an_off_design_load(paper_campaign):
    """The hoist servo compensates the design load's weight and closes a PD loop on l, so a sampled load
    m_p leaves the steady offset l - l_ref = (m_p - m_p,design) g / (m_l,design omega^2): millimetres,
    against well under a micrometre on the design crane."""
    table, _ = paper_campaign
    p = paper_scenario().nominal_crane
    omega = 20.0  # the hoist servo's default natural frequency [rad/s]
    offset = np.abs(table["m_p"] - p.m_p) * p.g / (p.m_l * omega**2)
    np.testing.assert_allclose(table["rope_rms"], offset, rtol=0.05)
    nominal = crane_control.metrics(crane_control.simulate(paper_scenario(), "conventional", engine="fast"))
    assert nominal["rope_rms"] < 1e-5


def test_plots_return_control_plots(serial, tmp_path):
    import control as ct
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dist = cmp.plot_distributions(serial, ["ise", "effort"], widths=0.3)
    paired = cmp.plot_paired(serial, ["ise"], marker="x")
    worst = cmp.plot_worst_cases(serial, "ise", 2, alpha=0.5)
    for cplt in (dist, paired, worst):
        assert isinstance(cplt, ct.ControlPlot) and isinstance(cplt.figure, matplotlib.figure.Figure)
        assert cplt.lines.shape == cplt.axes.shape
    assert dist.axes.size == 2 and len(dist.lines[0, 0]) > 0  # the box plots' lines
    assert all(bar.get_alpha() == 0.5 for bar in worst.axes[0, 0].patches)  # kwargs reach matplotlib
    for cplt in (dist, paired, worst):
        plt.close(cplt.figure)
    paths = cmp.save_campaign(serial, tmp_path)
    assert {"csv", "statistics_csv", "statistics_md", "distributions", "paired", "worst_cases"} <= set(paths)
    assert all(p.exists() for p in paths.values())
    back = pd.read_csv(paths["csv"], keep_default_na=False, na_values=[""])
    assert len(back) == len(serial)
    if "parquet" in paths:
        pd_testing.assert_frame_equal(pd.read_parquet(paths["parquet"])[list(METRIC_NAMES)],
                                      serial[list(METRIC_NAMES)])
    assert "| ise |" in paths["statistics_md"].read_text()


def test_worst_cases_are_the_largest_changes_and_the_title_says_which():
    """The worst samples for the proposed method are the largest proposed - conventional; when even they
    improved the title must say "smallest improvements", when one got worse "largest degradations"."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = np.array([5.0, 5.0, 5.0, 5.0, 5.0])
    improved = _hand_table({"ise": c}, {"ise": c - np.array([1.0, 0.1, 2.0, 0.3, 0.2])})
    cplt = cmp.plot_worst_cases(improved, "ise", 2)
    assert cplt.worst_samples == [1, 4] and cplt.worst_changes == pytest.approx([-0.1, -0.2])
    assert "smallest improvements" in cplt.axes[0, 0].get_title()
    plt.close(cplt.figure)
    worse = _hand_table({"ise": c}, {"ise": c + np.array([-1.0, 0.4, -2.0, 0.0, 0.2])})
    cplt = cmp.plot_worst_cases(worse, "ise", 3)
    assert cplt.worst_samples == [1, 4, 3] and cplt.worst_changes == pytest.approx([0.4, 0.2, 0.0])
    assert "largest degradations" in cplt.axes[0, 0].get_title()
    plt.close(cplt.figure)


# --------------------------------------------------------------------------- CLI
def test_cli_errors(tmp_path, capsys):
    from crane_control.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["campaign", "--n", "2", "--out", str(tmp_path), "--workers", "2", "--scheduler", "tcp://x:1"])
    assert exc.value.code == 2
    assert "not allowed with" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["campaign", "--n", "0", "--out", str(tmp_path)])
    assert main(["campaign", "--n", "2", "--out", str(tmp_path), "--engine", "warp", "--quiet"]) == 1
    assert "engine" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_campaign_writes_everything(tmp_path, capsys):
    from crane_control.cli import main

    out = tmp_path / "c"
    args = ["campaign", "--n", "2", "--seed", "1", "--out", str(out), "--horizon", "1.0", "--chunk-size", "1",
            "--no-progress"]
    assert main(args) == 0
    names = {p.name for p in out.iterdir()}
    assert {"campaign.csv", "statistics.csv", "statistics.md", "distributions.png", "paired.png",
            "worst_cases.png", "campaign.json", "chunks"} <= names
    assert "wilcoxon_p" in capsys.readouterr().out
    assert main(args) == 1  # the folder holds a campaign: --resume is needed
    assert "--resume" in capsys.readouterr().err
    assert main([*args, "--resume", "--quiet"]) == 0


# --------------------------------------------------------------------------- baselines in a campaign
ALL_METHODS = ("conventional", "proposed", "lqr", "zvd", "coulomb_ff", "scheduled_hinf")


@pytest.fixture(scope="module")
def every_method(base):
    return run_campaign(N, SEED, scenario=base, engine="fast", chunk_size=CHUNK, progress=False,
                        methods=("scheduled_hinf", "lqr", "proposed", "conventional", "coulomb_ff", "zvd"))


def test_campaign_with_every_method_runs_them_on_the_same_samples(base, serial, every_method):
    table = every_method
    assert table["method"].tolist() == list(ALL_METHODS) * N  # table order, whatever the order asked
    assert (table["status"] == "ok").all(), table["error"].tolist()
    for col in FACTOR_COLUMNS:
        assert (table.groupby("sample")[col].nunique() == 1).all()
    # the pair's rows are the pair campaign's, bit for bit
    pair = table[table["method"].isin(["conventional", "proposed"])].reset_index(drop=True)
    assert_same(pair, serial)
    # each baseline's row is a plain simulation of that method on the sampled scenario
    rec = table[(table["sample"] == 1) & (table["method"] == "lqr")].iloc[0]
    sc = sample_scenario(base, rec)
    resp = crane_control.simulate(sc, method="lqr", on_polytope_exit="ignore")
    assert rec["ise"] == metrics(resp, sc)["ise"]
    assert table.attrs["methods"] == list(ALL_METHODS)


def test_compare_methods_pairs_every_method_with_proposed(every_method):
    stats = cmp.compare_methods(every_method, ["ise", "overshoot"], n_boot=200, seed=1)
    assert list(stats.columns) == list(cmp.COMPARISON_COLUMNS)
    assert stats["method"].tolist() == [m for m in ALL_METHODS if m != "proposed" for _ in range(2)]
    for method in ("conventional", "lqr", "scheduled_hinf"):
        row = stats[(stats["method"] == method) & (stats["metric"] == "ise")].iloc[0]
        wide = cmp.paired_table(every_method)
        d = wide["ise_proposed"].to_numpy() - wide[f"ise_{method}"].to_numpy()
        assert row["median_diff"] == pytest.approx(np.median(d))
        assert row["median_method"] == pytest.approx(np.median(wide[f"ise_{method}"]))
        assert row["win_rate"] == pytest.approx(np.mean(d < 0))
    # the conventional rows are paired_statistics of the pair
    conv = stats[stats["method"] == "conventional"].drop(columns="method").reset_index(drop=True)
    direct = paired_statistics(every_method, ["ise", "overshoot"], n_boot=200, seed=1)
    assert conv.to_numpy().tolist() == direct.to_numpy().tolist()
    assert "| method |" in cmp.statistics_markdown(stats)
    with pytest.raises(ValueError, match="no runs of method 'lqr'"):
        paired_statistics(every_method[every_method["method"] != "lqr"], method="lqr")


def test_methods_are_checked(base):
    with pytest.raises(ValueError, match="distinct names from"):
        run_campaign(2, 0, scenario=base, methods=("proposed", "pid"), progress=False)
    with pytest.raises(ValueError, match="distinct names from"):
        run_campaign(2, 0, scenario=base, methods=(), progress=False)
    assert cmp.check_methods("lqr") == ("lqr",)


def test_cli_campaign_with_methods(tmp_path, capsys):
    out = tmp_path / "camp"
    args = ["campaign", "--n", "2", "--horizon", "0.5", "--chunk-size", "2", "--no-progress", "--quiet",
            "--out", str(out), "--methods", "proposed,lqr,zvd"]
    assert cli_main(args) == 0
    table = pd.read_csv(out / "campaign.csv")
    assert table["method"].tolist() == ["proposed", "lqr", "zvd"] * 2
    stats = pd.read_csv(out / "statistics.csv")
    assert set(stats["method"]) == {"lqr", "zvd"}
    assert (out / "distributions.png").exists() and not (out / "paired.png").exists()
    with pytest.raises(SystemExit) as exit_info:
        cli_main([*args[:-1], "proposed,pid"])
    assert exit_info.value.code == 2 and "distinct names" in capsys.readouterr().err


# --------------------------------------------------------------------------- the scheduled method in a campaign
THREE_METHODS = ("conventional", "proposed", "scheduled")
N_SCHEDULED = 3


@pytest.fixture(scope="module")
def with_scheduled(base):
    """A tiny campaign of the three methods on the first samples of the ``serial`` fixture's design."""
    samples = latin_hypercube(N, SEED).head(N_SCHEDULED)
    return run_campaign(N_SCHEDULED, SEED, samples=samples, scenario=base, engine="fast", chunk_size=CHUNK,
                        progress=False, methods=("scheduled", "proposed", "conventional"))


def test_campaign_runs_the_scheduled_method_as_a_plain_simulation_of_each_sample(base, serial, with_scheduled):
    table = with_scheduled
    assert table["method"].tolist() == list(THREE_METHODS) * N_SCHEDULED  # table order, whatever the order asked
    assert (table["status"] == "ok").all(), table["error"].tolist()
    assert table.attrs["methods"] == list(THREE_METHODS)
    for col in FACTOR_COLUMNS:
        assert (table.groupby("sample")[col].nunique() == 1).all()
    # the pair's rows are the pair campaign's, bit for bit
    pair = table[table["method"].isin(["conventional", "proposed"])].reset_index(drop=True)
    assert_same(pair, serial.head(2 * N_SCHEDULED))
    # every scheduled row is a plain simulate(method="scheduled") of that sample's scenario, all metrics
    rows = table[table["method"] == "scheduled"]
    for _, rec in rows.iterrows():
        sc = sample_scenario(base, rec)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the campaign records warnings; here only the numbers matter
            resp = crane_control.simulate(sc, method="scheduled", engine="fast", on_polytope_exit="ignore")
        assert resp.method == "scheduled"
        expected = metrics(resp, sc)
        np.testing.assert_array_equal(rec[list(METRIC_NAMES)].to_numpy(float),
                                      [expected[m] for m in METRIC_NAMES], err_msg=f"sample {rec['sample']}")
    # not a copy of another method's rows
    assert not np.array_equal(rows["ise"].to_numpy(float),
                              table.loc[table["method"] == "proposed", "ise"].to_numpy(float))


def test_statistics_and_report_of_three_methods(with_scheduled, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = with_scheduled
    stats = cmp.compare_methods(table, ["ise", "overshoot"], n_boot=200, seed=1)
    assert list(stats.columns) == list(cmp.COMPARISON_COLUMNS)
    assert stats["method"].tolist() == ["conventional", "conventional", "scheduled", "scheduled"]
    wide = cmp.paired_table(table)
    for method in ("conventional", "scheduled"):
        row = stats[(stats["method"] == method) & (stats["metric"] == "ise")].iloc[0]
        d = wide["ise_proposed"].to_numpy() - wide[f"ise_{method}"].to_numpy()
        assert row["median_diff"] == pytest.approx(np.median(d))
        assert row["median_method"] == pytest.approx(np.median(wide[f"ise_{method}"]))
        assert row["win_rate"] == pytest.approx(np.mean(d < 0))
        direct = paired_statistics(table, ["ise", "overshoot"], n_boot=200, seed=1, method=method)
        mine = stats[stats["method"] == method].drop(columns="method").reset_index(drop=True)
        assert mine.to_numpy().tolist() == direct.to_numpy().tolist()
    assert "scheduled" in cmp.statistics_markdown(stats)
    # the report: the written statistics are those, and the distributions show a box per method
    paths = cmp.save_campaign(table, tmp_path / "rep", stats=stats, plots=False)
    written = pd.read_csv(paths["statistics_csv"])
    assert written["method"].tolist() == stats["method"].tolist()
    np.testing.assert_allclose(written["median_diff"], stats["median_diff"], rtol=1e-12)
    assert paths["statistics_md"].read_text() == cmp.statistics_markdown(stats)
    cplt = cmp.plot_distributions(table, ["ise", "overshoot"])
    for ax in cplt.axes.flat[:2]:
        assert [t.get_text() for t in ax.get_xticklabels()] == list(THREE_METHODS)
    plt.close(cplt.figure)


def test_table_frame_equals_the_frame_of_its_row_dicts():
    """table_frame (column arrays) equals pandas' frame of the same row dicts cast to the declared dtypes."""
    from crane_control.campaign.table import TABLE_COLUMNS, empty_row, table_frame

    rows = [empty_row({"sample": k, **{c: 0.1 * k + i for i, c in enumerate(cmp.FACTOR_COLUMNS)}}, m)
            for k in range(3) for m in ("conventional", "proposed")]
    rows[1].update(status="error", error="SimulationFailed: x", warning="w | v")
    rows[2]["settling_time"] = math.inf
    rows[3]["overshoot"] = 1e-3
    for got_rows in (rows, []):
        want = pd.DataFrame(got_rows, columns=list(TABLE_COLUMNS))
        want["sample"] = want["sample"].astype(np.int64)
        for col in ("method", "status", "error", "warning"):
            want[col] = want[col].astype(object)
        for col in TABLE_COLUMNS[5:]:
            want[col] = want[col].astype(np.float64)
        pd_testing.assert_frame_equal(table_frame(got_rows), want)


def test_sample_records_are_pandas_records():
    """The runner's records of a chunk are exactly pandas' to_dict("records") (values and Python types)."""
    from crane_control.campaign.runner import _records

    drawn = latin_hypercube(37, 5)
    odd = drawn.assign(sample=drawn["sample"].astype(object))  # not a numeric frame: pandas' own path
    big = drawn.assign(sample=drawn["sample"] + 2**60)  # integers beyond float64's exact range
    for frame in (drawn, drawn.iloc[4:8].reset_index(drop=True), drawn.iloc[:0], odd, big):
        want = frame.to_dict("records")
        got = _records(frame)
        assert got == want
        assert [[type(v) for v in r.values()] for r in got] == [[type(v) for v in r.values()] for r in want]


# --- campaigns of sampled runs on encoders (run_campaign(sampled=...)) -----------------------------------------


def test_a_sampled_campaign_row_is_the_sampled_run_of_its_realisation(tmp_path):
    from crane_control.sampled import simulate_sampled

    base = paper_scenario(horizon=1.5, n_points=151)
    options = {"Ts": 2e-3, "counts": (4096, 16384)}
    table = run_campaign(2, seed=3, scenario=base, methods=("scheduled",), sampled=options, progress=False,
                         out_dir=tmp_path / "c")
    assert table.attrs["sampled"] == options and list(table["method"]) == ["scheduled", "scheduled"]
    samples = cmp.latin_hypercube(2, seed=3, ranges=cmp.UncertaintyRanges(l_range=base.l_range))
    realisation = cmp.sample_scenario(base, samples.to_dict("records")[1], "nominal")
    expected = metrics(simulate_sampled(realisation, "scheduled", **options), realisation)
    row = table[table["sample"] == 1].iloc[0]
    assert row["status"] == "ok"
    for name in METRIC_NAMES:
        assert row[name] == pytest.approx(expected[name], rel=1e-12, abs=1e-15, nan_ok=True), name
    # the options are part of the campaign's identity: another resolution is another campaign
    with pytest.raises(ValueError, match="differing"):
        run_campaign(2, seed=3, scenario=base, methods=("scheduled",), sampled={"Ts": 2e-3}, progress=False,
                     out_dir=tmp_path / "c", resume=True)
    # the terminal mode is an option like the others: off, the row is the run without it
    off = run_campaign(2, seed=3, scenario=base, methods=("scheduled",), sampled={**options, "stopping": None},
                       progress=False)
    expected_off = metrics(simulate_sampled(realisation, "scheduled", **options, stopping=None), realisation)
    assert off[off["sample"] == 1].iloc[0]["final_error"] == pytest.approx(expected_off["final_error"], rel=1e-12)


def test_a_sampled_campaign_refuses_what_simulate_sampled_cannot_run():
    with pytest.raises(ValueError, match="not \\['conventional'\\]"):
        run_campaign(2, sampled=True, progress=False)
    with pytest.raises(ValueError, match="unknown option"):
        run_campaign(2, methods=("proposed",), sampled={"Ts": 1e-3, "quantiser": "round"}, progress=False)
    with pytest.raises(ValueError, match="counts"):
        run_campaign(2, methods=("proposed",), sampled={"counts": 1}, progress=False)
    with pytest.raises(ValueError, match="stopping"):
        run_campaign(2, methods=("proposed",), sampled={"stopping": "creep"}, progress=False)
    with pytest.raises(TypeError, match="sampled must be"):
        run_campaign(2, methods=("proposed",), sampled="encoders", progress=False)


# --------------------------------------------------------------------------- two-degree-of-freedom variants
def test_a_two_dof_variant_is_its_method_with_the_feedforward(base, serial):
    table = run_campaign(N, SEED, scenario=base, engine="fast", chunk_size=CHUNK, progress=False,
                         methods=("proposed_2dof", "conventional", "proposed"))
    assert table["method"].tolist() == ["conventional", "proposed", "proposed_2dof"] * N
    assert (table["status"] == "ok").all(), table["error"].tolist()
    # the paper's pair as it was, bit for bit
    assert_same(table[table["method"] != "proposed_2dof"].reset_index(drop=True), serial)
    for _, rec in table[table["method"] == "proposed_2dof"].iterrows():
        sc = sample_scenario(base, rec)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            resp = crane_control.simulate(sc, "proposed", feedforward=True, on_polytope_exit="ignore")
        expected = metrics(resp, sc)
        np.testing.assert_array_equal(rec[list(METRIC_NAMES)].to_numpy(float),
                                      [expected[m] for m in METRIC_NAMES], err_msg=f"sample {rec['sample']}")
    assert cmp.check_methods(["scheduled_2dof", "scheduled"]) == ("scheduled", "scheduled_2dof")
    with pytest.raises(ValueError, match="two-degree-of-freedom variant"):
        cmp.check_methods(["coulomb_ff_2dof"])
    with pytest.raises(ValueError, match="a sampled campaign runs"):
        run_campaign(2, 0, scenario=base, methods=("proposed_2dof",), sampled=True, progress=False)
