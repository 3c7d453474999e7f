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

# ``_nrt=False`` is not part of numba's documented options: use it only on the
# releases it was measured and tested on, and compile with numba's defaults on
# any other, so a numba upgrade costs speed, never correctness.
_NRT_TESTED = ((0, 58), (0, 68))


def _compile_options() -> dict[str, Any]:
    options: dict[str, Any] = {"cache": True, "fastmath": False, "error_model": "numpy"}
    if NUMBA_AVAILABLE:
        version = tuple(int(v) for v in _numba.__version__.split(".")[:2])
        if _NRT_TESTED[0] <= version <= _NRT_TESTED[1]:
            options["_nrt"] = False
    return options


_OPTIONS = _compile_options() if NUMBA_ENABLED else {}


def njit(func: Callable[..., Any] | None = None, *, inline: bool = False) -> Any:
    """Compile ``func`` with ``numba.njit(cache=True)`` when enabled.

    With ``inline=True`` (used as ``@njit(inline=True)``) numba inlines the
    function's body into every compiled caller (``inline="always"``, at the
    level of numba's IR) instead of calling it: a call between two compiled
    functions passes every array as seven or more machine words, which for
    the closed loop's right-hand side (a dozen arrays) cost more than its
    arithmetic.  Called from Python, such a function still compiles and
    runs on its own.

    The compiler keeps IEEE semantics (no fastmath), and division by zero follows IEEE (NumPy's error model)
    instead of raising, so the compiled arithmetic is that of the
    plain-Python source.

    On the numba releases it was tested with (0.58 to 0.68) the compiled
    functions are built without numba's runtime (``_nrt=False``):
    none of them allocates (an allocation would be a compile error), and
    without the runtime no call pays atomic reference counts on the arrays
    it passes, which were a quarter of the kernel's time.

    ``cache=True`` keeps the machine code on disk (``__pycache__``), so a
    second process, e.g. a warm ``crane-control reproduce``, does not
    recompile.  numba invalidates a cached function when its own source file
    changes, not when a function it calls in another module does: after
    editing :mod:`crane_control.equations` in a development checkout, delete
    the ``*.nbi``/``*.nbc`` files (installed packages are not affected).

    The original Python function stays reachable as ``func.py_func`` in both
    cases, so tests can pin the compiled and the plain path to each other.
    """
    if func is None:
        return lambda f: njit(f, inline=inline)
    if NUMBA_ENABLED:
        return _numba.njit(inline="always" if inline else "never", **_OPTIONS)(func)
    func.py_func = func  # type: ignore[attr-defined]
    return func
