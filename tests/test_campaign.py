"""Robustness campaigns: LHS design, executors, checkpoints and resume, failures, paired statistics, CLI."""

from __future__ import annotations

import importlib
import math
import pickle

import numpy as np
import pandas as pd
import pandas.testing as pd_testing  # noqa: E402
import pytest
import scipy.stats

from crane_control import campaign as cmp
from crane_control.campaign import (
    FACTOR_COLUMNS,
    FACTORS,
    TABLE_COLUMNS,
    UncertaintyRanges,
    latin_hypercube,
    paired_statistics,
    run_campaign,
    sample_scenario,
)
from crane_control.metrics import METRIC_NAMES
from crane_control.scenario import paper_scenario

# A short horizon keeps every run cheap on either engine; 4 samples in 2 chunks of 2.
N, SEED, CHUNK = 4, 11, 2


@pytest.fixture(scope="module")
def base():
    return paper_scenario(horizon=1.0, n_points=101)


@pytest.fixture(scope="module")
def serial(base):
    """The reference: the serial, in-process campaign."""
    return run_campaign(N, SEED, scenario=base, chunk_size=CHUNK, workers=1, progress=False)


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
    assert nominal.params.f_s == row["f_s"] and nominal.params.m_p == row["m_p"]
    assert nominal.rope.l_end == row["l_end"] and nominal.r_final == row["r_final"]
    assert nominal.nominal_params == base.nominal_params
    per = sample_scenario(base, row, "per_sample")
    assert per.nominal_params == per.params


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
    real = cmp.run_samples

    def spy(samples, *args):
        calls.append(samples["sample"].tolist())
        return real(samples, *args)

    mp = pytest.MonkeyPatch()
    mp.setattr(cmp, "run_samples", spy)
    try:
        resumed = run_campaign(N, SEED, scenario=base, chunk_size=CHUNK, out_dir=out, resume=True, progress=False)
    finally:
        mp.undo()
    assert calls == [[2, 3]], "the chunk on disk must not be recomputed"
    assert_same(resumed, serial)
    # a damaged checkpoint is recomputed, not trusted
    (out / "chunks" / "chunk_000001.pkl").write_bytes(b"garbage")
    again = run_campaign(N, SEED, scenario=base, chunk_size=CHUNK, out_dir=out, resume=True, progress=False)
    assert_same(again, serial)
    with open(out / "chunks" / "chunk_000001.pkl", "rb") as fh:
        assert_same(pickle.load(fh), serial.iloc[4:].reset_index(drop=True))


# --------------------------------------------------------------------------- failures
def test_failing_samples_are_recorded(base, monkeypatch):
    samples = latin_hypercube(3, 2)
    samples.loc[1, "l_end"] = 0.05  # leaves the polytope [0.1, 0.7]: the realisation is invalid
    sim = importlib.import_module("crane_control.simulate")  # the package name `simulate` is the function
    real = sim.simulate

    def flaky(scenario, method="proposed", *args, **kwargs):
        if method == "proposed" and scenario.r_final == samples.loc[2, "r_final"]:
            from crane_control.hybrid import HybridSimulationError

            raise HybridSimulationError("injected divergence")
        return real(scenario, method, *args, **kwargs)

    monkeypatch.setattr(sim, "simulate", flaky)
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
    assert (stats["n_pairs"] == 1).all() and (stats["n_failed"] == 2).all()


def test_infeasible_per_sample_design_is_recorded(base, monkeypatch):
    from crane_control.lmi import LMIError

    samples = latin_hypercube(2, 4)
    original = type(base).designs

    def designs(self):
        if self.nominal_params.m_p == samples.loc[0, "m_p"]:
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
    assert ise["n_pairs"] == 8
    assert ise["median_diff"] == pytest.approx(np.median(p - c))
    assert ise["median_conventional"] == pytest.approx(np.median(c))
    assert ise["median_proposed"] == pytest.approx(np.median(p))
    assert ise["win_rate"] == pytest.approx(5 / 8)  # five negative differences: proposed lower
    assert ise["tie_rate"] == pytest.approx(1 / 8)
    assert ise["wilcoxon_p"] == pytest.approx(scipy.stats.wilcoxon(p - c).pvalue)
    rng = np.random.default_rng(3)
    boot = np.median(d[rng.integers(0, 8, size=(500, 8))], axis=1)
    assert ise["ci_low"] == pytest.approx(np.quantile(boot, 0.025))
    assert ise["ci_high"] == pytest.approx(np.quantile(boot, 0.975))
    assert ise["ci_low"] <= ise["median_diff"] <= ise["ci_high"]
    # all-zero differences: no evidence either way, no error
    ov = stats.loc["overshoot"]
    assert ov["median_diff"] == 0 and ov["win_rate"] == 0 and ov["wilcoxon_p"] == 1.0
    assert ov["ci_low"] == ov["ci_high"] == 0
    # inf vs inf is a tie; inf vs finite is a (large) difference
    st = stats.loc["settling_time"]
    assert st["tie_rate"] == pytest.approx(6 / 8) and st["win_rate"] == pytest.approx(1 / 8)  # inf -> 3 s wins
    assert np.isfinite(st["wilcoxon_p"])
    # deterministic in the seed
    pd_testing.assert_frame_equal(paired_statistics(table, ["ise"], n_boot=500, seed=3),
                                  paired_statistics(table, ["ise"], n_boot=500, seed=3))


def test_plots_return_figures(serial, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for fig in (cmp.plot_distributions(serial), cmp.plot_paired(serial), cmp.plot_worst_cases(serial, "ise", 2)):
        assert isinstance(fig, matplotlib.figure.Figure)
        plt.close(fig)
    paths = cmp.save_campaign(serial, tmp_path)
    assert {"csv", "statistics_csv", "statistics_md", "distributions", "paired", "worst_cases"} <= set(paths)
    assert all(p.exists() for p in paths.values())
    back = pd.read_csv(paths["csv"], keep_default_na=False, na_values=[""])
    assert len(back) == len(serial)
    if "parquet" in paths:
        pd_testing.assert_frame_equal(pd.read_parquet(paths["parquet"])[list(METRIC_NAMES)],
                                      serial[list(METRIC_NAMES)])
    assert "| ise |" in paths["statistics_md"].read_text()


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
