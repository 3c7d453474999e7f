"""Heavy optional dependencies imported when they are first used.

``import crane_control`` should cost little more than ``import control``:
cvxpy and Clarabel (design and certificate solves) are needed only once a
design is asked for.  :class:`LazyModule` stands in for such a module at
module level and imports it on the first attribute access, so
``cp.Variable(...)`` in a function body works as with ``import cvxpy as cp``.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

__all__ = ["LazyModule", "cvxpy", "clarabel"]


class LazyModule:
    """A module that is imported on the first access to one of its attributes.

    Parameters
    ----------
    name : str
        The absolute module name, e.g. ``"cvxpy"``.

    Notes
    -----
    Unlike :class:`importlib.util.LazyLoader`, nothing is put into
    :data:`sys.modules` before the first use, so ``"cvxpy" in sys.modules``
    says whether cvxpy was really loaded.  An ``ImportError`` (the module is
    not installed) is raised at that first use.

    Examples
    --------
    >>> from crane_control._lazy import LazyModule
    >>> colorsys = LazyModule("colorsys")           # nothing imported yet
    >>> colorsys.rgb_to_hsv(1.0, 0.0, 0.0)          # imported here
    (0.0, 1.0, 1.0)
    """

    __slots__ = ("_name", "_module")

    def __init__(self, name: str) -> None:
        self._name = name
        self._module: ModuleType | None = None

    def load(self) -> ModuleType:
        """Import the module (once) and return it."""
        if self._module is None:
            self._module = importlib.import_module(self._name)
        return self._module

    def __getattr__(self, attr: str) -> Any:
        # Called only for names that are not slots: every attribute of the real module.
        return getattr(self.load(), attr)

    def __dir__(self) -> list[str]:
        return dir(self.load())

    def __repr__(self) -> str:
        state = "loaded" if self._module is not None else "not loaded yet"
        return f"<lazy module {self._name!r} ({state})>"


#: cvxpy, imported on first use (the cvxpy backend of the LMI problems).
cvxpy = LazyModule("cvxpy")
#: Clarabel, imported on first use (the direct backend of the LMI problems).
clarabel = LazyModule("clarabel")
