"""The package uses only python-control's public API, and exports what it documents."""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import control as ct
import pytest

import crane_control as cc

PACKAGE = Path(cc.__file__).parent


def _private_control_names() -> set[str]:
    """Every private (single-underscore) member of python-control's system and response classes."""
    classes = (ct.InputOutputSystem, ct.NonlinearIOSystem, ct.InterconnectedSystem, ct.StateSpace,
               ct.TransferFunction, ct.TimeResponseData, ct.FrequencyResponseData, ct.ControlPlot)
    names = {n for cls in classes for n in dir(cls) if n.startswith("_") and not n.startswith("__")}
    # IPython's display protocol (_repr_html_, ...) is public by convention.
    return {n for n in names if not re.fullmatch(r"_repr_\w+_", n)}


def _sources():
    return sorted(PACKAGE.rglob("*.py"))


def test_the_private_name_list_is_not_empty():
    # Guards the test below against passing vacuously after a python-control rename.
    names = _private_control_names()
    assert {"_rhs", "_out", "_update_params"} <= names


def test_no_private_python_control_name_is_used():
    private = _private_control_names()
    offences = []
    for path in _sources():
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute):
                if node.attr in private:
                    offences.append(f"{path.name}:{node.lineno}: .{node.attr}")
                if isinstance(node.value, ast.Name) and node.value.id in ("ct", "control") \
                        and node.attr.startswith("_"):
                    offences.append(f"{path.name}:{node.lineno}: {node.value.id}.{node.attr}")
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "control":
                offences += [f"{path.name}:{node.lineno}: from {node.module} import {a.name}"
                             for a in node.names if a.name.startswith("_")]
                if any(part.startswith("_") for part in node.module.split(".")):
                    offences.append(f"{path.name}:{node.lineno}: from {node.module}")
    assert not offences, "python-control private API used:\n" + "\n".join(offences)


def _private_uses(tree: ast.AST, where: str) -> list[str]:
    private = _private_control_names()
    hits = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr in private:
            hits.append(f"{where}:{node.lineno}: .{node.attr}")
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in ("control",
                                                                                            "crane_control"):
            hits += [f"{where}:{node.lineno}: from {node.module} import {a.name}"
                     for a in node.names if a.name.startswith("_")]
    return hits


def test_notebooks_use_no_private_names():
    import nbformat

    offences = []
    for path in sorted((PACKAGE.parent / "notebooks").glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        for k, cell in enumerate(c for c in nb.cells if c.cell_type == "code"):
            source = "\n".join(line for line in cell.source.splitlines() if not line.lstrip().startswith(("%", "!")))
            offences += _private_uses(ast.parse(source), f"{path.name}[{k}]")
    assert not offences, offences


def test_the_scan_finds_a_private_use():
    # The scanner itself must be able to fail.
    tree = ast.parse("sys._rhs(t, x, u)\nfrom crane_control.hinf import _servo\n")
    assert len(_private_uses(tree, "example")) == 2


def test_nothing_points_outside_the_repository():
    # The package, its docs and notebooks explain themselves from the repository's own files.
    root = PACKAGE.parent
    files = _sources() + sorted((root / "docs").glob("*.md")) + sorted((root / "notebooks").glob("*.ipynb"))
    files += [root / "README.md"]
    pattern = re.compile(r"DESIGN\.md|\.\./shared|/work/")
    offences = [f"{p.relative_to(root)}:{i}" for p in files if p.exists()
                for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert not offences, offences


def test_every_exported_name_exists():
    missing = [name for name in cc.__all__ if not hasattr(cc, name)]
    assert not missing
    assert len(set(cc.__all__)) == len(cc.__all__)


# --- the top-level namespace and the cost of `import crane_control` ---------------------------------------

#: Internals that are not top-level names; each stays importable from its module.
INTERNALS = {
    "blocks": ("BasisMatrix", "current_summer", "servo_augmentation"),
    "methods": ("CLOSED_LOOP_OUTPUTS", "closed_loop_outputs"),
    "campaign": ("UncertaintyRanges", "latin_hypercube", "sample_scenario", "run_campaign", "paired_table",
                 "paired_statistics", "compare_methods", "plot_distributions", "plot_paired", "plot_worst_cases"),
}

#: Imported only when first needed: a design or certificate solve (cvxpy, Clarabel), a compiled kernel run
#: (numba), a campaign (pandas, dask), the cranebench adapter.
DEFERRED = ("cvxpy", "clarabel", "numba", "llvmlite", "pandas", "dask", "distributed", "cranebench")


def test_internals_are_not_top_level_names():
    import importlib

    for module, names in INTERNALS.items():
        mod = importlib.import_module(f"crane_control.{module}")
        for name in names:
            assert name not in cc.__all__ and name not in vars(cc), name
            assert callable(getattr(mod, name)) or getattr(mod, name) is not None


def test_campaign_is_a_lazy_subpackage():
    assert cc.campaign.run_campaign is __import__("crane_control.campaign", fromlist=["x"]).run_campaign
    assert "campaign" in dir(cc)
    with pytest.raises(AttributeError, match="no attribute 'run_campaign'"):
        cc.run_campaign  # noqa: B018


def _fresh_python(code: str) -> dict:
    """Run ``code`` in a fresh interpreter with this checkout first on the path; its last line is JSON."""
    env = dict(os.environ, PYTHONPATH=str(PACKAGE.parent) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True,
                         check=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_loads_no_heavy_dependency():
    # A behaviour test, not a timing one: what `import crane_control` pulls into sys.modules.
    seen = _fresh_python("""
        import json, sys
        import control
        by_control = set(sys.modules)
        import crane_control
        print(json.dumps({"file": crane_control.__file__, "by_control": sorted(by_control),
                          "added": sorted(set(sys.modules) - by_control)}))
    """)
    assert seen["file"] == cc.__file__
    added = {m.split(".")[0] for m in seen["added"]} - set(sys.stdlib_module_names) - {"crane_control"}
    added = {m for m in added if not m.startswith("_")}  # CPython's own extension modules
    loaded = [m for m in DEFERRED if m in added or m in seen["by_control"]]
    assert not loaded, f"`import crane_control` loaded {loaded}"
    # python-control 0.10 imports matplotlib.pyplot itself; the package adds no plotting module of its own
    assert not any(m.split(".")[0] in ("matplotlib", "mpl_toolkits") for m in seen["added"]), seen["added"]
    assert not added, f"`import crane_control` adds third-party modules {sorted(added)}"


def test_eager_modules_import_no_heavy_module_at_module_level():
    # matplotlib is loaded by python-control today, so the test above cannot see it: this one reads the
    # sources of every module that `import crane_control` runs, for a module-level import of a heavy
    # dependency (one under `if TYPE_CHECKING:` is for type checkers only).
    eager = _fresh_python("""
        import json, sys
        import crane_control
        print(json.dumps(sorted(m for m in sys.modules if m == "crane_control" or m.startswith("crane_control."))))
    """)
    heavy = set(DEFERRED) | {"matplotlib", "mpl_toolkits"}
    paths = {".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__"): p
             for p in PACKAGE.rglob("*.py")}
    offences = []
    for name in eager:
        tree = ast.parse(paths[name].read_text())
        for node in tree.body:  # module level only: imports in function bodies run on first use
            mods = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else []
            offences += [f"{name}:{node.lineno}: {m}" for m in mods if m.split(".")[0] in heavy]
    assert "crane_control.equations" in eager and "crane_control.plotting" in eager
    assert not offences, offences


@pytest.mark.skipif(os.environ.get("CRANE_CONTROL_NO_NUMBA", "") not in ("", "0"), reason="numba disabled")
def test_numba_is_imported_and_compiles_on_first_call():
    pytest.importorskip("numba")
    seen = _fresh_python("""
        import json, sys
        import numpy as np
        import crane_control
        from crane_control import equations as eq
        from crane_control.kernel import loop
        before = "numba" in sys.modules
        lazy = type(eq.position_reference).__name__
        value = eq.position_reference(0.6, 8.33, 1.5)
        plain = eq.position_reference.py_func(0.6, 8.33, 1.5)
        print(json.dumps({"before": before, "lazy": lazy, "after": "numba" in sys.modules,
                          "equations": type(eq.position_reference).__name__,
                          "kernel": type(loop.loop_rhs).__name__, "same": bool(np.array_equal(value, plain))}))
    """)
    assert seen == {"before": False, "lazy": "LazyDispatcher", "after": True, "equations": "CPUDispatcher",
                    "kernel": "CPUDispatcher", "same": True}
