"""Execute every notebook headless and check what it shows."""

from pathlib import Path

import nbclient
import nbformat
import pytest

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"

# notebook -> (strings its printed output must contain, minimum number of figures)
EXPECTED = {
    "01_reproduce_paper.ipynb": (["friction switches", "max |x_p smooth - x_p exact|"], 4),
    "02_hinf_design.ipynb": (["PASSED", "||K|| ="], 3),
    "03_campaign.ipynb": (["Dask table == resumed process-pool table: PASSED",
                           "failure recorded, other rows intact: PASSED", "every factor stratified",
                           "worst samples for the proposed method",
                           "the pair's rows are the pair campaign's: PASSED",
                           "baselines beating proposed on ise (win_rate < 0.5): ['lqr', 'scheduled_hinf']"], 3),
    "04_gain_scheduling.ipynb": (["certified gamma, common X", "passed", "switches_after_settling"], 6),
}


def _execute(path: Path):
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=600,
                                     resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    text = "".join(o.get("text", "") for o in outputs)
    text += "".join(o.get("data", {}).get("text/plain", "") for o in outputs)
    images = sum(1 for o in outputs if "image/png" in o.get("data", {}))
    return text, images


# longest first (minutes for 04, about a minute for 01): under pytest-xdist the first ones start at once
EXECUTION_ORDER = ["04_gain_scheduling.ipynb", "01_reproduce_paper.ipynb", "03_campaign.ipynb",
                   "02_hinf_design.ipynb"]


def test_every_notebook_is_tested():
    assert sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")) == sorted(EXPECTED)
    assert sorted(EXECUTION_ORDER) == sorted(EXPECTED)  # and executed


@pytest.mark.slow
@pytest.mark.parametrize("name", EXECUTION_ORDER)
def test_notebook_executes(name, monkeypatch):
    # CI exports MPLBACKEND=Agg for the package's own figures; a notebook kernel shows its figures
    # inline, as for a reader, so that the figures it makes are counted.
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    text, images = _execute(NOTEBOOKS / name)
    strings, min_images = EXPECTED[name]
    for s in strings:
        assert s in text, f"{name}: {s!r} not in its output"
    assert images >= min_images, f"{name}: {images} figures, expected >= {min_images}"


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_notebook_is_stored_executed(name):
    # A reader of the repository page sees the figures without running anything.
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(c.get("execution_count") for c in code), f"{name}: cells stored without execution"
    images = sum(1 for c in code for o in c.get("outputs", []) if "image/png" in o.get("data", {}))
    assert images >= EXPECTED[name][1], f"{name}: {images} stored figures"
