"""Optional numba compilation of the scalar equations, on first call.

The equations in :mod:`crane_control.equations` are written once, as plain
scalar Python that numba can compile.  When numba is installed (the ``fast``
extra) and ``CRANE_CONTROL_NO_NUMBA`` is not set, :func:`njit` compiles them;
otherwise it returns the function unchanged, so the same source runs as plain
Python.

numba itself is imported when the first such function is called (a compiled
kernel run, or a block evaluating an equation), not by ``import
crane_control``: until then :func:`njit` returns a :class:`LazyDispatcher`.
"""

from __future__ import annotations

import functools
import importlib.util
import os
import sys
import threading
import warnings
from collections.abc import Callable
from typing import Any

__all__ = ["njit", "LazyDispatcher", "NUMBA_AVAILABLE", "NUMBA_ENABLED"]

#: Whether numba is installed (looked up without importing it).
NUMBA_AVAILABLE = importlib.util.find_spec("numba") is not None

#: Whether :func:`njit` compiles (numba installed and ``CRANE_CONTROL_NO_NUMBA`` unset or ``0``).
NUMBA_ENABLED = NUMBA_AVAILABLE and os.environ.get("CRANE_CONTROL_NO_NUMBA", "") in ("", "0")

# ``_nrt=False`` is not part of numba's documented options: use it only on the
# releases it was measured and tested on, and compile with numba's defaults on
# any other, so a numba upgrade costs speed, never correctness.
_NRT_TESTED = ((0, 58), (0, 68))

_numba: Any = None  # the numba module, once imported
_options: dict[str, Any] = {}
_pending: list[LazyDispatcher] = []  # declared before numba was imported
_lock = threading.RLock()


def _compile_options(numba: Any) -> dict[str, Any]:
    options: dict[str, Any] = {"cache": True, "fastmath": False, "error_model": "numpy"}
    version = tuple(int(v) for v in numba.__version__.split(".")[:2])
    if _NRT_TESTED[0] <= version <= _NRT_TESTED[1]:
        options["_nrt"] = False
    return options


def _dispatch(func: Callable[..., Any], inline: bool) -> Any:
    """numba's dispatcher of ``func`` (numba imported)."""
    return _numba.njit(inline="always" if inline else "never", **_options)(func)


def _load_numba() -> None:
    """Import numba and turn every declared function into its numba dispatcher.

    Each :class:`LazyDispatcher` held as a global of a ``crane_control``
    module is replaced by its dispatcher there, so that numba, compiling a
    function that calls it, sees a dispatcher (and inlines it when declared
    ``inline=True``) exactly as if it had been compiled at import.
    """
    global _numba, _options
    with _lock:
        if _numba is not None or not _pending:
            return
        try:
            import numba
        except ImportError as exc:  # pragma: no cover - a broken numba installation
            warnings.warn(f"numba is installed but cannot be imported ({exc}); the equations run as plain "
                          "Python", RuntimeWarning, stacklevel=3)
            for lazy in _pending:
                lazy._dispatcher = lazy.py_func
            _pending.clear()
            return
        _options = _compile_options(numba)
        _numba = numba
        for lazy in _pending:
            lazy._dispatcher = _dispatch(lazy.py_func, lazy.inline)
        _pending.clear()
        for name, module in list(sys.modules.items()):
            if module is None or not (name == "crane_control" or name.startswith("crane_control.")):
                continue
            for attr, value in list(vars(module).items()):
                if isinstance(value, LazyDispatcher):
                    setattr(module, attr, value._dispatcher)


class LazyDispatcher:
    """A function that numba compiles when it is first called.

    Calling it (or asking for any attribute of a numba dispatcher, e.g.
    ``signatures``) imports numba, replaces every pending function by its
    ``numba.njit`` dispatcher, and forwards to it.  ``py_func`` is the
    Python function, as on a numba dispatcher.

    Parameters
    ----------
    func : callable
        The plain-Python function.
    inline : bool
        Inline the function into its compiled callers (``inline="always"``).

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> law = eq.coulomb_ff_current
    >>> callable(law), callable(law.py_func)
    (True, True)
    """

    def __init__(self, func: Callable[..., Any], inline: bool) -> None:
        self._dispatcher: Any = None
        functools.update_wrapper(self, func)
        self.py_func = func
        self.inline = inline
        _pending.append(self)

    @property
    def dispatcher(self) -> Any:
        """The numba dispatcher (importing numba on first use)."""
        if self._dispatcher is None:
            _load_numba()
        return self._dispatcher

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.dispatcher(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        # Only names the instance does not have, e.g. numba's ``signatures`` or ``_numba_type_``
        # (how numba types this object when a compiled function is handed it).
        if name.startswith("__") or name == "_dispatcher":
            raise AttributeError(name)
        return getattr(self.dispatcher, name)

    def __repr__(self) -> str:
        return f"<LazyDispatcher {self.__module__}.{self.__qualname__}>"


def njit(func: Callable[..., Any] | None = None, *, inline: bool = False) -> Any:
    """Compile ``func`` with ``numba.njit(cache=True)`` when enabled.

    With ``inline=True`` (used as ``@njit(inline=True)``) numba inlines the
    function's body into every compiled caller (``inline="always"``, at the
    level of numba's IR) instead of calling it: a call between two compiled
    functions passes every array as seven or more machine words, which for
    the closed loop's right-hand side (a dozen arrays) cost more than its
    arithmetic.  Called from Python, such a function still compiles and
    runs on its own.

    Until numba has been imported the function is returned as a
    :class:`LazyDispatcher`, which imports numba and compiles on its first
    call; afterwards ``numba.njit``'s dispatcher is returned directly.

    The compiler keeps IEEE semantics (no fastmath), and division by zero follows IEEE (NumPy's error model)
    instead of raising, so the compiled arithmetic is that of the
    plain-Python source.

    On the numba releases it was tested with (0.58 to 0.68) the compiled
    functions are built without numba's runtime (``_nrt=False``):
    none of them allocates (an allocation would be a compile error), and
    without the runtime no call pays atomic reference counts on the arrays
    it passes.

    ``cache=True`` keeps the machine code on disk (``__pycache__``), so a
    second process, e.g. a warm ``crane-control reproduce``, does not
    recompile.  numba invalidates a cached function when its own source file
    changes, not when a function it calls in another module does: after
    editing :mod:`crane_control.equations` in a development checkout, delete
    the ``*.nbi``/``*.nbc`` files (installed packages are not affected).

    The original Python function stays reachable as ``func.py_func`` in every
    case, so tests can pin the compiled and the plain path to each other.

    Examples
    --------
    The package's scalar laws are compiled this way; each keeps its plain source as ``py_func``:

    >>> from crane_control import equations as eq
    >>> mu = eq.dead_zone_weight(4.0, 1.0)                 # compiled on this first call (numba installed)
    >>> float(mu), float(eq.dead_zone_weight.py_func(4.0, 1.0))
    (1.0, 1.0)
    """
    if func is None:
        return lambda f: njit(f, inline=inline)
    if not NUMBA_ENABLED:
        func.py_func = func  # type: ignore[attr-defined]
        return func
    with _lock:
        if _numba is not None:
            return _dispatch(func, inline)
        return LazyDispatcher(func, inline)
