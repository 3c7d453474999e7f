"""Execute notebooks/02_hinf_design.ipynb headless."""

from __future__ import annotations

from pathlib import Path

import nbclient  # noqa: E402
import nbformat  # noqa: E402
import pytest

NB = Path(__file__).resolve().parents[1] / "notebooks" / "02_hinf_design.ipynb"


@pytest.mark.slow
def test_notebook_02_executes():
    nb = nbformat.read(NB, as_version=4)
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=300,
                                     resources={"metadata": {"path": str(NB.parent)}})
    client.execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "PASSED" in text
    assert "||K|| =" in text
