"""Execute notebooks/01_reproduce_paper.ipynb headless."""

from pathlib import Path

import nbclient
import nbformat
import pytest

NB = Path(__file__).resolve().parents[1] / "notebooks" / "01_reproduce_paper.ipynb"


@pytest.mark.slow
def test_notebook_01_executes():
    nb = nbformat.read(NB, as_version=4)
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=600,
                                     resources={"metadata": {"path": str(NB.parent)}})
    client.execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "friction switches" in text
    assert "max |x_p smooth - x_p exact|" in text
    images = sum(1 for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
                 if "image/png" in o.get("data", {}))
    assert images >= 4
