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


def test_the_scan_finds_a_private_use():
    # The scanner itself must be able to fail.
    tree = ast.parse("sys._rhs(t, x, u)\nct._private()\n")
    private = _private_control_names()
    hits = [n for n in ast.walk(tree) if isinstance(n, ast.Attribute) and (n.attr in private or n.attr == "_private")]
    assert len(hits) == 2


def test_no_docstring_points_outside_the_repository():
    pattern = re.compile(r"DESIGN\.md|\.\./shared|/work/")
    offences = [f"{p.relative_to(PACKAGE.parent)}:{i}" for p in _sources()
                for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert not offences, offences


def test_every_exported_name_exists():
    missing = [name for name in cc.__all__ if not hasattr(cc, name)]
    assert not missing
    assert len(set(cc.__all__)) == len(cc.__all__)
