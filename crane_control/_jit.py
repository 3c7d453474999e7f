"""Optional numba compilation of the scalar equations.

The equations in :mod:`crane_control.equations` are written once, as plain
scalar Python that numba can compile.  When numba is installed (the ``fast``
extra) and ``CRANE_CONTROL_NO_NUMBA`` is not set, :func:`njit` compiles them;
otherwise it returns the function unchanged, so the same source runs as plain
Python.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

__all__ = ["njit", "NUMBA_AVAILABLE", "NUMBA_ENABLED"]

try:  # pragma: no cover - depends on the environment
    import numba as _numba

    NUMBA_AVAILABLE = True
except ImportError:  # pragma: no cover
    _numba = None
    NUMBA_AVAILABLE = False

NUMBA_ENABLED = NUMBA_AVAILABLE and os.environ.get("CRANE_CONTROL_NO_NUMBA", "") in ("", "0")


def njit(func: Callable[..., Any]) -> Callable[..., Any]:
    """Compile ``func`` with ``numba.njit(cache=True)`` when enabled.

    The original Python function stays reachable as ``func.py_func`` in both
    cases, so tests can pin the compiled and the plain path to each other.
    """
    if NUMBA_ENABLED:
        compiled = _numba.njit(cache=True, fastmath=False)(func)
        return compiled
    func.py_func = func  # type: ignore[attr-defined]
    return func
