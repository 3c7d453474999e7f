"""The package's structure: no private names cross a module boundary, and the layers import downwards only.

The layers (see ``docs/design.md``): the model (parameters, equations with every law, friction, the plant, the
linear models), the designs (the LMI tools and every design with its certificate) and the simulation (blocks,
closed loops, engines, campaigns, the command line, plots). A model module imports no design or simulation
module; a design module imports no simulation module. Only imports that run count: one under
``if TYPE_CHECKING:`` is for type checkers and does not couple the modules at run time. The simulation layer,
the top, is not constrained.

Both scans read the sources with :mod:`ast`; the tests are parametrized per module, so a report names every
module that breaks a rule and every offending line.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

import crane_control

PACKAGE = Path(crane_control.__file__).parent
ROOT_NAME = "crane_control"

#: The layers by module (the first component below ``crane_control``; ``kernel`` and ``campaign`` are packages).
MODEL = ("parameters", "equations", "friction", "plant", "linear", "references", "_params", "_validation", "gains",
         "stopping", "_jit", "_lazy")
DESIGN = ("lmi", "sos", "riccati", "hinf", "mrac", "lpv", "scheduled_mrac", "certificates", "analysis",
          "sampled_certificate")
SIMULATION = ("blocks", "methods", "scenario", "hybrid", "kernel", "sampled", "simulate", "baselines", "feedforward",
              "response", "metrics", "plotting", "campaign", "cli", "cranebench_adapter")
#: What each constrained layer must not import.
FORBIDDEN = {"model": DESIGN + SIMULATION, "design": SIMULATION}


def _where(module: str) -> str:
    path = SOURCES[module]
    return str(path.relative_to(PACKAGE.parent)) if path.is_relative_to(PACKAGE.parent) else str(path)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


SOURCES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _resolve(importer: str, is_package: bool, module: str | None, level: int) -> str | None:
    """The absolute module named by ``from <level dots><module> import ...`` in ``importer``."""
    if level == 0:
        return module
    base = importer.split(".")
    if not is_package:
        base = base[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def _type_checking_nodes(tree: ast.Module) -> set[int]:
    """ids of the nodes inside ``if TYPE_CHECKING:`` bodies (imports for type checkers only)."""
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else test.attr if isinstance(test, ast.Attribute) else ""
            if name == "TYPE_CHECKING":
                skipped |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return skipped


@dataclass(frozen=True)
class Import:
    """One imported name: ``target`` is the package module it comes from, ``name`` the name imported."""

    line: int
    target: str
    name: str | None  # None for ``import crane_control.x``
    bound: str  # the local name it is bound to


def _imports(module: str) -> list[Import]:
    """Every run-time import of a package module by ``module`` (module level and inside functions)."""
    path = SOURCES[module]
    tree = ast.parse(path.read_text(), filename=str(path))
    skipped = _type_checking_nodes(tree)
    found = []
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.ImportFrom):
            target = _resolve(module, _is_package(path), node.module, node.level)
            if target and (target == ROOT_NAME or target.startswith(ROOT_NAME + ".")):
                found += [Import(node.lineno, target, a.name, a.asname or a.name) for a in node.names]
        elif isinstance(node, ast.Import):
            found += [Import(node.lineno, a.name, None, a.asname or a.name.split(".")[0]) for a in node.names
                      if a.name == ROOT_NAME or a.name.startswith(ROOT_NAME + ".")]
    return sorted(found, key=lambda imp: imp.line)


def _dependencies(module: str) -> dict[tuple[int, str], list[str]]:
    """``{(line, module): names}`` for every package module that ``module`` imports.

    ``from . import x`` depends on the module ``x``; ``from .x import a, b`` on ``x``, for ``a`` and ``b``.
    """
    deps: dict[tuple[int, str], list[str]] = {}
    for imp in _imports(module):
        sub = f"{imp.target}.{imp.name}" if imp.name else None
        key = (imp.line, sub) if sub in SOURCES else (imp.line, imp.target)
        deps.setdefault(key, [])
        if imp.name and sub not in SOURCES:
            deps[key].append(imp.name)
    return deps


def _layer_of(module: str) -> str | None:
    parts = module.split(".")
    if len(parts) < 2:
        return None
    top = parts[1]
    return "model" if top in MODEL else "design" if top in DESIGN else "simulation" if top in SIMULATION else None


def layering_violations(module: str) -> list[str]:
    """The imports of ``module`` that reach into a layer above its own."""
    layer = _layer_of(module)
    if layer not in FORBIDDEN:
        return []
    out = []
    for (line, dep), names in _dependencies(module).items():
        if _layer_of(dep) is not None and dep.split(".")[1] in FORBIDDEN[layer]:
            what = f" ({', '.join(names)})" if names else ""
            out.append(f"{_where(module)}:{line}: the {layer} module {module} imports the {_layer_of(dep)} "
                       f"module {dep}{what}")
    return out


def _module_aliases(module: str) -> dict[str, str]:
    """Local names bound to a package module (``from . import equations as eq``, ``import crane_control.x``)."""
    aliases = {}
    for imp in _imports(module):
        if imp.name is None:
            aliases[imp.bound] = imp.target if imp.bound != ROOT_NAME else ROOT_NAME
        elif f"{imp.target}.{imp.name}" in SOURCES:
            aliases[imp.bound] = f"{imp.target}.{imp.name}"
    return aliases


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def private_imports(module: str) -> list[str]:
    """Private names of another package module that ``module`` imports or reads as ``mod._name``.

    Importing a private *module* (``_params``, ``_validation``, ``_jit``) and its public names is fine.
    """
    where = _where(module)
    out = []
    for imp in _imports(module):
        if imp.name and _private(imp.name) and f"{imp.target}.{imp.name}" not in SOURCES:
            out.append(f"{where}:{imp.line}: from {imp.target} import {imp.name}")
    aliases = _module_aliases(module)
    tree = ast.parse(SOURCES[module].read_text())
    for node in sorted(ast.walk(tree), key=lambda n: getattr(n, "lineno", 0)):
        if not (isinstance(node, ast.Attribute) and _private(node.attr)):
            continue
        owner = _module_of(node.value, aliases)
        if owner is not None and owner != module and f"{owner}.{node.attr}" not in SOURCES:
            out.append(f"{where}:{node.lineno}: {ast.unparse(node)} (a private name of {owner})")
    return out


def _module_of(node: ast.expr, aliases: dict[str, str]) -> str | None:
    """The package module that ``node`` (``eq`` or ``crane_control.kernel.loop``) names, if any."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name) or node.id not in aliases:
        return None
    name = ".".join([aliases[node.id], *reversed(parts)])
    return name if name in SOURCES else None


def _cases(modules):
    return [pytest.param(m, id=m.removeprefix(ROOT_NAME + ".") or ROOT_NAME) for m in modules]


LAYERED = [m for m in SOURCES if _layer_of(m) in FORBIDDEN]


def test_every_module_is_scanned():
    # Guards the parametrized tests below against passing vacuously (a moved package, a renamed layer).
    layered = {m.split(".")[1] for m in LAYERED}
    assert set(MODEL) <= layered and set(DESIGN) <= layered


@pytest.mark.parametrize("module", _cases(LAYERED))
def test_layers_import_downwards(module):
    violations = layering_violations(module)
    assert not violations, "imports against the layering:\n" + "\n".join(violations)


@pytest.mark.parametrize("module", _cases(list(SOURCES)))
def test_no_private_cross_module_imports(module):
    offences = private_imports(module)
    assert not offences, "private names used across modules:\n" + "\n".join(offences)


# --- the scanners themselves can fail ------------------------------------------------------------------------


def _probe(tmp_path: Path, monkeypatch, name: str, source: str) -> str:
    """Register ``source`` as the package module ``crane_control.<name>`` for the scanners."""
    assert not (PACKAGE / f"{name}.py").exists()
    path = tmp_path / f"{name}.py"
    path.write_text(source)
    module = f"{ROOT_NAME}.{name}"
    monkeypatch.setitem(SOURCES, module, path)
    return module


def test_the_private_scan_finds_each_kind(tmp_path, monkeypatch):
    module = _probe(tmp_path, monkeypatch, "zz_probe_private", (
        "from .mrac import _gamma_diag\n"
        "from crane_control.lpv import _check\n"
        "from . import equations as eq\n"
        "from ._params import BlockParams\n"
        "from . import _validation\n"
        "import crane_control.kernel.loop\n"
        "def f():\n"
        "    return eq._hidden, eq.public, _validation.positive_real, eq.__name__\n"
        "def g():\n"
        "    return crane_control.kernel.loop._step, crane_control.kernel.loop\n"))
    offences = private_imports(module)
    expected = ["import _gamma_diag", "import _check", "eq._hidden", "crane_control.kernel.loop._step"]
    assert len(offences) == len(expected) and all(e in o for e, o in zip(expected, offences, strict=True)), offences


def test_the_layering_scan_finds_an_upward_import(tmp_path, monkeypatch):
    module = _probe(tmp_path, monkeypatch, "zz_probe_layer", (
        "from typing import TYPE_CHECKING\n"
        "from .linear import servo_ss\n"
        "if TYPE_CHECKING:\n"
        "    from .scenario import Scenario\n"
        "def f():\n"
        "    from .simulate import simulate\n"
        "    from . import blocks, lmi\n"))
    monkeypatch.setitem(globals(), "MODEL", MODEL + ("zz_probe_layer",))
    violations = layering_violations(module)
    assert [v.split(" module ")[-1] for v in violations] == [
        "crane_control.simulate (simulate)", "crane_control.blocks", "crane_control.lmi"], violations


# --- function size ----------------------------------------------------------------------------------------------

#: The compiled step loop of the fast kernel: one numba function each, kept whole so that the compiler sees the
#: step's data flow (a call between compiled functions passes every array as several machine words).
LONG_FUNCTIONS_ALLOWED = {("crane_control.kernel.rk", "run_chunk"), ("crane_control.kernel.rk", "take_step")}
MAX_CODE_LINES = 80


def code_lines(source_lines: list[str], node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines of code of a function: its lines less the docstring, blank lines and comment lines."""
    skip: set[int] = set()
    first = node.body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
        skip = set(range(first.lineno, first.end_lineno + 1))
    return sum(1 for n in range(node.lineno, node.end_lineno + 1)
               if n not in skip and source_lines[n - 1].strip() and not source_lines[n - 1].strip().startswith("#"))


def test_code_lines_counts_code_only():
    src = 'def f(x):\n    """Doc.\n\n    More.\n    """\n    # why\n\n    y = x\n    return y\n'
    node = ast.parse(src).body[0]
    assert code_lines(src.splitlines(), node) == 3


@pytest.mark.parametrize("module", sorted(SOURCES), ids=lambda m: m.removeprefix(ROOT_NAME + "."))
def test_no_function_body_over_80_lines_of_code(module):
    text = SOURCES[module].read_text()
    lines = text.splitlines()
    too_long = [f"{node.name} (line {node.lineno}): {code_lines(lines, node)} lines of code"
                for node in ast.walk(ast.parse(text))
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
                and (module, node.name) not in LONG_FUNCTIONS_ALLOWED
                and code_lines(lines, node) > MAX_CODE_LINES]
    assert not too_long, f"{module}: split these functions: {too_long}"
