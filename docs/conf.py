"""Sphinx configuration for the crane_control documentation.

Build from the repository root (warnings are errors)::

    python -m sphinx -W -b html docs docs/_build/html

The site has the pages of ``docs/``, the notebooks of ``notebooks/`` rendered from their stored outputs (they are
not executed), and an API reference generated from the docstrings: one page per public module, listing the
module's ``__all__``. The list of modules is read from the installed package, so a module added or moved appears
without editing this file.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # document the checkout, not another installed copy

import crane_control  # noqa: E402

project = "crane_control"
author = "crane_control contributors"
copyright = "crane_control contributors, MIT licence"
release = version = crane_control.__version__

extensions = [
    "myst_nb",  # MyST markdown (docs/*.md) and notebooks
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
]

exclude_patterns = ["_build", "**/.ipynb_checkpoints", "Thumbs.db", ".DS_Store"]
root_doc = "index"
html_theme = "alabaster"
html_title = f"crane_control {release}"
html_theme_options = {"page_width": "1240px", "sidebar_width": "260px"}  # the code is 120 columns wide
html_static_path: list[str] = []

# --- notebooks: rendered from the outputs stored in them, never executed here ---------------------------------
nb_execution_mode = "off"
myst_enable_extensions = ["dollarmath"]  # the notebooks write $f_c$ for inline math
myst_heading_anchors = 3

# --- API reference -------------------------------------------------------------------------------------------
autosummary_generate = False  # the module pages are written by _write_module_pages below
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # numpydoc's Parameters/Returns give the types; the signatures stay readable
numpydoc_show_class_members = False  # autoclass :members: documents them once
numpydoc_class_members_toctree = False


def _is_public(modname: str) -> bool:
    return not any(part.startswith("_") for part in modname.split("."))


def _public_modules(package: ModuleType) -> list[str]:
    """The package and every submodule whose dotted name has no ``_``-prefixed part, in import order."""
    names = [package.__name__]
    for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
        if _is_public(info.name):
            names.append(info.name)
    return names


def _top_level_definitions(module: ModuleType) -> set[str]:
    """Names that ``module``'s own source binds at top level (def, class, assignment), not by import."""
    try:
        tree = ast.parse(inspect.getsource(module))
    except (OSError, TypeError):
        return set()
    names: set[str] = set()

    def visit(body):
        for node in body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                names.add(node.name)
            elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                for target in targets:
                    names.update(n.id for n in ast.walk(target) if isinstance(n, ast.Name))
            elif isinstance(node, (ast.If, ast.Try)):  # guarded definitions
                visit(node.body)
                visit(node.orelse)
                for handler in getattr(node, "handlers", []):
                    visit(handler.body)

    visit(tree.body)
    return names


def _kind(obj) -> str:
    if inspect.isclass(obj):
        return "exceptions" if issubclass(obj, BaseException) else "classes"
    if callable(obj):
        return "functions"
    return "data"


def _api(modnames: list[str]) -> tuple[dict, dict[str, str]]:
    """Per module: its submodules and its ``__all__`` split into what it defines and what it re-exports.

    A name is documented once, in the public module that defines it; every other module whose ``__all__``
    lists it links there. Returns that table and the map from each re-exported dotted name to the documented
    one (used to resolve cross-references such as ``:func:`crane_control.design_hinf```).
    """
    modules = {name: importlib.import_module(name) for name in modnames}
    defined = {name: _top_level_definitions(mod) for name, mod in modules.items()}
    exported = {name: list(getattr(mod, "__all__", [])) for name, mod in modules.items()}

    def home(obj, modname: str, attr: str) -> str | None:
        """The dotted name where ``obj`` is documented, if a public module other than ``modname`` does."""
        candidates = []
        owner, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        if isinstance(owner, str) and isinstance(qualname, str):
            candidates.append((owner, qualname))
        candidates += [(m, n) for m in modnames for n in exported[m] if n == attr or n == qualname]
        for owner, name in candidates:
            if (owner != modname and owner in modules and name in exported[owner] and name in defined[owner]
                    and getattr(modules[owner], name, None) is obj):
                return f"{owner}.{name}"
        return None

    table, aliases = {}, {}
    for modname, mod in modules.items():
        entry = {"modules": [], "reexported": [], "functions": [], "classes": [], "exceptions": [], "data": []}
        if hasattr(mod, "__path__"):
            entry["modules"] = [m.rpartition(".")[2] for m in modnames if m.rpartition(".")[0] == modname]
        for attr in exported[modname]:
            obj = getattr(mod, attr)
            if inspect.ismodule(obj):
                continue
            target = None if attr in defined[modname] else home(obj, modname, attr)
            if target is None:
                entry[_kind(obj)].append(attr)
            else:
                entry["reexported"].append(target.removeprefix(modname + "."))
                aliases[f"{modname}.{attr}"] = target
        table[modname] = entry
    return table, aliases


CRANE_API, CRANE_ALIASES = _api(_public_modules(crane_control))
GENERATED = Path(__file__).parent / "generated"


def _summary(modname: str) -> str:
    """The first line of a module's docstring (its one-line summary)."""
    doc = inspect.getdoc(sys.modules[modname]) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


def _table(title: str, names: list[str]) -> list[str]:
    if not names:
        return []
    return [f".. rubric:: {title}", "", ".. autosummary::", "", *(f"   {name}" for name in names), ""]


def _module_page(modname: str, entry: dict) -> str:
    """The reST of one module's page: docstring, submodules, re-exported names, then the module's own names.

    Written here, not by autosummary's stub generator: that one resolves ``crane_control.simulate`` to the
    function the package re-exports under the module's name, not to the module.
    """
    lines = [modname, "=" * len(modname), "", f".. automodule:: {modname}", ""]
    if entry["modules"]:
        lines += [".. rubric:: Modules", "", ".. list-table::", "   :widths: 30 70", ""]
        for sub in entry["modules"]:
            lines += [f"   * - :mod:`~{modname}.{sub}`", f"     - {_summary(f'{modname}.{sub}')}"]
        lines += ["", ".. toctree::", "   :hidden:", "", *(f"   {modname}.{sub}" for sub in entry["modules"]), ""]
    # relative to the page's module: autosummary refuses names that repeat it
    lines += _table("Exported from other modules", [f"~{name}" for name in entry["reexported"]])
    documenters = [("functions", "Functions", "autofunction", []),
                   ("classes", "Classes", "autoclass", [":members:"]),
                   ("exceptions", "Exceptions and warnings", "autoexception", []),
                   ("data", "Constants", "autodata", [":no-value:"])]
    for kind, title, directive, options in documenters:
        lines += _table(title, entry[kind])
        for name in entry[kind]:
            lines += [f".. {directive}:: {name}", *(f"   {option}" for option in options), ""]
    return "\n".join(lines)


def _write_module_pages(app) -> None:
    """Write ``generated/<module>.rst`` for every public module (only files whose text changed)."""
    GENERATED.mkdir(exist_ok=True)
    wanted = {f"{modname}.rst": _module_page(modname, entry) for modname, entry in CRANE_API.items()}
    for stale in set(p.name for p in GENERATED.glob("*.rst")) - set(wanted):
        (GENERATED / stale).unlink()  # a module that was moved or removed
    for name, text in wanted.items():
        path = GENERATED / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)


# where each documented function and class is, by identity: a docstring may name an object by any path that
# reaches it (``crane_control.simulate``, or ``CraneParameters`` in a module that imports it)
DOCUMENTED = {
    id(getattr(sys.modules[modname], name)): f"{modname}.{name}"
    for modname, entry in CRANE_API.items()
    for kind in ("functions", "classes", "exceptions")
    for name in entry[kind]
}


def _documented_name(dotted: str) -> str | None:
    """The documented dotted name of the object that ``dotted`` reaches, keeping any trailing attribute path."""
    parts = dotted.split(".")
    for split in range(len(parts), 0, -1):  # the longest prefix that is an imported module
        module = sys.modules.get(".".join(parts[:split]))
        if module is not None:
            break
    else:
        return None
    obj, found = module, None
    for i, part in enumerate(parts[split:], start=split):
        obj = getattr(obj, part, None)
        if obj is None:
            break
        if id(obj) in DOCUMENTED:
            found = ".".join([DOCUMENTED[id(obj)], *parts[i + 1:]])
    if found is None:
        for alias, documented in CRANE_ALIASES.items():  # constants have no identity worth trusting
            if dotted == alias or dotted.startswith(alias + "."):
                found = documented + dotted[len(alias):]
    return found


def _resolve_documented(app, env, node, contnode):
    """Resolve a reference that names an object by another path than its page's (a re-export, an import)."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "").lstrip("~.")
    modname, classname = node.get("py:module"), node.get("py:class")
    candidates = [f"{modname}.{classname}.{target}"] if modname and classname else []
    candidates += [f"{modname}.{target}"] if modname else []
    candidates.append(target)
    domain = env.domains["py"]
    for documented in filter(None, map(_documented_name, candidates)):
        resolved = domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], documented, node, contnode)
        if resolved is not None:
            return resolved
    return None


def _compile_numpydoc_template_once() -> None:
    """Let numpydoc compile its docstring template once per build instead of once per docstring.

    numpydoc builds a fresh Jinja environment, and so compiles the same template, for every docstring and every
    signature it formats: about a fifth of this build's time. The template does not change during a build.
    If numpydoc's internals differ (another version), this does nothing.
    """
    from numpydoc import docscrape_sphinx

    environment = getattr(docscrape_sphinx, "SandboxedEnvironment", None)
    if environment is None or getattr(environment, "_compiles_once", False):
        return
    compiled = {}

    class CompilesOnce(environment):
        _compiles_once = True

        def get_template(self, name, *args, **kwargs):
            key = (name, type(self.loader))
            if key not in compiled:
                compiled[key] = super().get_template(name, *args, **kwargs)
            return compiled[key]

    docscrape_sphinx.SandboxedEnvironment = CompilesOnce


def setup(app):
    app.connect("builder-inited", _write_module_pages)
    app.connect("missing-reference", _resolve_documented)
    _compile_numpydoc_template_once()
