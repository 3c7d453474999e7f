"""End-to-end test of the ``crane-control`` command line."""

import contextlib
import csv
import io
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from crane_control import cli, paper_scenario, simulate
from crane_control.cli import _fmt, main, reproduce
from crane_control.methods import scheduled_design, scheduled_mrac_design
from crane_control.metrics import METRIC_NAMES, metrics


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    """One ``crane-control reproduce`` for the module: its folder, its stdout and what ``reproduce`` returned."""
    out = tmp_path_factory.mktemp("reproduce") / "run"
    printed = io.StringIO()
    returned = []

    def recording(*args, **kwargs):
        returned.append(reproduce(*args, **kwargs))
        return returned[-1]

    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(printed):
        mp.setattr(cli, "reproduce", recording)
        status = main(["reproduce", "--out", str(out)])
    assert status == 0 and len(returned) == 1
    return out, printed.getvalue(), returned[0]


@pytest.fixture(scope="module")
def independent_metrics():
    """The four columns' metrics from ``simulate`` itself, not through the command line."""
    scenario = paper_scenario()
    table = {m: metrics(simulate(scenario, method=m), scenario) for m in ("conventional", "proposed", "scheduled")}
    table["scheduled_2dof"] = metrics(simulate(scenario, method="scheduled", feedforward=True), scenario)
    return table


def _csv_table(out):
    with open(out / "metrics.csv") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
@pytest.mark.xdist_group("reproduce")  # one reproduce run for the three
def test_reproduce_end_to_end(reproduced):
    out, printed, _ = reproduced
    assert "H-infinity certificate" in printed and "| final_error |" in printed
    assert "LpvCertificate: gamma" in printed and "ScheduledMracCertificate" in printed
    assert printed.count("on the fast engine") == 4  # its three methods and the 2-DOF variant, on the fast engine
    for name in ("fig2_rope_length.png", "fig3_load_position.png", "fig4_swing_angle.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    with open(out / "metrics.csv") as fh:
        assert next(csv.reader(fh)) == ["metric", "unit", "conventional", "proposed", "scheduled", "scheduled_2dof"]
    rows = _csv_table(out)
    assert [r["metric"] for r in rows] == list(METRIC_NAMES)
    table = {r["metric"]: (float(r["conventional"]), float(r["proposed"])) for r in rows}
    assert table["final_error"][1] < table["final_error"][0]
    md = (out / "metrics.md").read_text().splitlines()
    assert md[0] == "| metric | unit | conventional | proposed | scheduled | scheduled_2dof |"
    assert md[1] == "|---|---|---:|---:|---:|---:|"
    assert len(md) == len(METRIC_NAMES) + 2 and all(line.count("|") == 7 for line in md)
    design = json.loads((out / "design.json").read_text())
    assert len(design["hinf"]["K"][0]) == 5 and design["hinf"]["gamma"] > 0
    assert len(design["mrac"]["P"]) == 5
    assert design["scenario"]["horizon"] == 10.0


@pytest.mark.slow
@pytest.mark.xdist_group("reproduce")  # one reproduce run for the three
def test_reproduce_scheduled_column_is_the_scheduled_simulation(reproduced, independent_metrics):
    """Every column of metrics.csv / metrics.md is ``metrics(simulate(paper_scenario(), method=m))``."""
    out, _, _ = reproduced
    rows = {r["metric"]: r for r in _csv_table(out)}
    md = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[3:7]]
          for line in (out / "metrics.md").read_text().splitlines()[2:]}
    for k, method in enumerate(("conventional", "proposed", "scheduled", "scheduled_2dof")):
        expected = independent_metrics[method]
        # repr() in the CSV round-trips the float; the simulation is deterministic
        np.testing.assert_array_equal([float(rows[n][method]) for n in METRIC_NAMES],
                                      [expected[n] for n in METRIC_NAMES], err_msg=method)
        assert [md[n][k] for n in METRIC_NAMES] == [_fmt(expected[n]) for n in METRIC_NAMES], method
    # the columns differ: the scheduled one is not a copy of another method's, nor its 2-DOF variant
    assert rows["settling_time"]["scheduled"] != rows["settling_time"]["proposed"]
    assert rows["settling_time"]["scheduled_2dof"] != rows["settling_time"]["scheduled"]


@pytest.mark.slow
@pytest.mark.xdist_group("reproduce")  # one reproduce run for the three
def test_reproduce_returns_its_columns_and_describes_the_scheduled_design(reproduced, independent_metrics):
    out, _, table = reproduced
    scenario = paper_scenario()
    lpv, _ = scheduled_design(scenario)
    smrac = scheduled_mrac_design(scenario)
    assert list(table) == ["conventional", "proposed", "scheduled", "scheduled_2dof"]
    for method, values in table.items():
        np.testing.assert_array_equal([values[n] for n in METRIC_NAMES],
                                      [independent_metrics[method][n] for n in METRIC_NAMES], err_msg=method)
    sched = json.loads((out / "design.json").read_text())["scheduled"]
    # what the design objects say, computed here from them (not from the command line)
    assert sched["lpv"]["gamma"] == lpv.certificate.gamma and sched["lpv"]["rate_bound"] == lpv.rate_bound
    assert sched["lpv"]["decay"] == lpv.decay and sched["lpv"]["effort_weight"] == lpv.effort_weight
    ls = np.linspace(*lpv.l_range, 1001)
    worst = max(np.linalg.norm(lpv.K(l)) for l in ls)
    assert sched["lpv"]["max_gain_norm"] == pytest.approx(worst, rel=1e-3)
    np.testing.assert_allclose(sched["lpv"]["K_at_l_min"], lpv.K(lpv.l_range[0]), rtol=1e-12)
    assert sched["lpv"]["certificate"].startswith("LpvCertificate: gamma")
    assert "passed" in sched["lpv"]["grid_check"] and sched["mrac"]["grid_check"]["passed"] is True
    assert sched["mrac"]["certificate"] == str(smrac.certificate)
    assert sched["mrac"]["dead_zone"] == smrac.dead_zone and sched["mrac"]["sigma"] == smrac.sigma
    # the paper scenario's hoisting stays inside the certified rate bound
    rope = scenario.rope
    peak_rate = 2.0 * abs(rope.l_end - rope.l_start) / rope.duration  # the cycloid's peak |l'|, analytically
    assert np.max(np.abs(rope(np.linspace(0.0, scenario.horizon, 2001))[1])) == pytest.approx(peak_rate, rel=1e-6)
    assert peak_rate <= sched["lpv"]["rate_bound"] * (1 + 1e-12)


def test_help_and_bad_arguments(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--help"])
    assert exc.value.code == 0
    assert "--out" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["reproduce"])  # --out is required
    assert exc.value.code == 2
    assert "--out" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--out", str(tmp_path), "--polytope", "square"])
    assert exc.value.code == 2
    assert main([]) == 2
    # a folder that cannot be created: clean message, non-zero status
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["reproduce", "--out", str(blocker / "sub"), "--quiet"]) == 1
    assert "error" in capsys.readouterr().err


def test_reproduce_prints_progress_for_slow_steps(monkeypatch, capsys):
    """A step running longer than PROGRESS_AFTER announces itself on stderr, a quick one does not."""
    from crane_control import cli

    with cli._progress("a slow step", quiet=False, after=0.05):
        time.sleep(0.3)
    with cli._progress("a quick step", quiet=False, after=5.0):
        pass
    with cli._progress("a quiet step", quiet=True, after=0.05):
        time.sleep(0.2)
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "crane-control reproduce: a slow step ..."
    assert err[1].startswith("crane-control reproduce: a slow step done in 0.")
    assert len(err) == 2


def _campaign(tmp_path, *extra):
    return ["campaign", "--n", "2", "--horizon", "0.5", "--chunk-size", "1", "--no-progress", "--quiet", *extra]


def test_campaign_errors_are_messages_not_tracebacks(tmp_path, capsys):
    out = tmp_path / "c"
    assert main([*_campaign(tmp_path), "--out", str(out), "--seed", "3"]) == 0
    capsys.readouterr()
    # a corrupt manifest
    (out / "campaign.json").write_text('{"fingerprint": ')
    assert main([*_campaign(tmp_path), "--out", str(out), "--seed", "3", "--resume"]) == 1
    err = capsys.readouterr().err
    assert "campaign.json is not readable" in err and "JSONDecodeError" in err and "Traceback" not in err
    # a missing manifest: the chunks of seed 3 are not reused for seed 4
    (out / "campaign.json").unlink()
    assert main([*_campaign(tmp_path), "--out", str(out), "--seed", "4", "--resume"]) == 1
    assert "no manifest" in capsys.readouterr().err
    # --out is a file, or lies under one
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main([*_campaign(tmp_path), "--out", str(blocker)]) == 1
    assert "is a file, not a folder" in capsys.readouterr().err
    assert main([*_campaign(tmp_path), "--out", str(blocker / "sub")]) == 1
    assert "is a file" in capsys.readouterr().err
    assert main([*_campaign(tmp_path), "--out", "/proc/crane_control_campaign"]) == 1  # unwritable, even for root
    err = capsys.readouterr().err
    assert "cannot" in err and "'/proc/crane_control_campaign'" in err and "Traceback" not in err
    # too many samples: refused before anything is allocated
    big = ["campaign", "--n", "100000000000", "--out", str(tmp_path / "big"), "--quiet"]
    assert main(big) == 1
    assert "GiB" in capsys.readouterr().err and not (tmp_path / "big").exists()


def test_unreachable_scheduler_fails_fast_and_leaves_nothing(tmp_path, capsys):
    out = tmp_path / "d"
    start = time.monotonic()
    assert main([*_campaign(tmp_path), "--out", str(out), "--scheduler", "tcp://127.0.0.1:9",
                 "--connect-timeout", "2"]) == 1
    assert time.monotonic() - start < 30
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler 'tcp://127.0.0.1:9'" in err and "Traceback" not in err
    assert not out.exists()


def test_console_script_is_installed():
    """The entry point itself, installed next to this interpreter, not a ``python -m`` stand-in."""
    bindir = Path(sys.executable).parent
    exe = shutil.which("crane-control", path=str(bindir))
    assert exe is not None, f"no crane-control console script in {bindir}: pip install -e . first"
    assert Path(exe).parent == bindir
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    res = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=120, env=env)
    assert res.returncode == 0, res.stderr
    assert "reproduce" in res.stdout and "campaign" in res.stdout
    res = subprocess.run([exe, "campaign", "--n", "0", "--out", "x"], capture_output=True, text=True, timeout=120,
                         env=env)
    assert res.returncode == 2 and "must be finite and > 0" in res.stderr
