"""End-to-end test of the ``crane-control`` command line."""

import csv
import json
import shutil
import subprocess
import sys

import pytest

from crane_control.cli import main
from crane_control.metrics import METRIC_NAMES


@pytest.mark.slow
def test_reproduce_end_to_end(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["reproduce", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "H-infinity certificate" in printed and "| final_error |" in printed
    for name in ("fig2_rope_length.png", "fig3_load_position.png", "fig4_swing_angle.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    with open(out / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["metric"] for r in rows] == list(METRIC_NAMES)
    table = {r["metric"]: (float(r["conventional"]), float(r["proposed"])) for r in rows}
    assert table["final_error"][1] < table["final_error"][0]
    md = (out / "metrics.md").read_text()
    assert md.startswith("| metric |") and md.count("\n") == len(METRIC_NAMES) + 2
    design = json.loads((out / "design.json").read_text())
    assert len(design["hinf"]["K"][0]) == 5 and design["hinf"]["gamma"] > 0
    assert len(design["mrac"]["P"]) == 5
    assert design["scenario"]["horizon"] == 10.0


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


def test_console_script_is_installed():
    exe = shutil.which("crane-control")
    if exe is None:  # running from a source tree without the entry point on PATH
        exe_cmd = [sys.executable, "-m", "crane_control.cli"]
    else:
        exe_cmd = [exe]
    res = subprocess.run(exe_cmd + ["--help"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and "reproduce" in res.stdout
