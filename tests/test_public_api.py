"""The package uses only python-control's public API, and exports what it documents."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import control as ct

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
