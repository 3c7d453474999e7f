"""Argument checks shared by the package's public functions.

Each check returns the value in the form the caller computes with, or raises
an error that names the argument, the value given and what would be valid:
``TypeError`` when the value is not of a usable kind, ``ValueError`` when it
is of the right kind but outside the valid range.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .parameters import CraneParameters

__all__ = ["positive_real", "gamma_diagonal", "crane_parameters"]


def positive_real(value: Any, what: str, *, allow_zero: bool = False, allow_none: bool = False) -> float | None:
    """``float(value)`` if it is a finite real number ``> 0`` (``>= 0`` with ``allow_zero``).

    Parameters
    ----------
    value : object
        The argument to check.  A ``bool`` is refused: ``True`` is not a rate.
    what : str
        The argument's name (with its unit where it has one), used in the message.
    allow_zero : bool
        Accept 0.
    allow_none : bool
        Accept ``None`` and return it.

    Raises
    ------
    TypeError
        ``value`` is not a real number.
    ValueError
        It is not finite, or negative, or zero without ``allow_zero``.

    Examples
    --------
    >>> from crane_control._validation import positive_real
    >>> positive_real(0.05, "sigma [1/s]")
    0.05
    >>> positive_real(0, "sigma [1/s]", allow_zero=True)
    0.0
    >>> positive_real(-1.0, "decay [1/s]")
    Traceback (most recent call last):
        ...
    ValueError: decay [1/s] = -1.0 is invalid: it must be finite and > 0
    """
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        arr = np.asarray(value) if isinstance(value, np.ndarray) else None
        if arr is None or arr.ndim != 0 or not np.issubdtype(arr.dtype, np.number) or arr.dtype == bool:
            raise TypeError(f"{what} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{what} = {value!r} is invalid: it must be finite and {bound}")
    return v


def gamma_diagonal(Gamma: Any, what: str = "Gamma") -> np.ndarray:
    """The diagonal ``(γ_s1, γ_s2, γ_s3)`` of a positive-definite diagonal adaptive gain.

    Parameters
    ----------
    Gamma : float, array_like (3,) or (3, 3)
        A scalar (the same gain on every weight), the diagonal, or a diagonal matrix.
    what : str
        The argument's name, used in the message.

    Notes
    -----
    The adaptive gain of the paper's eq. (22) is ``Γ = diag(γ_s1, γ_s2, γ_s3)``.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control._validation import gamma_diagonal
    >>> gamma_diagonal(2.0).tolist()
    [2.0, 2.0, 2.0]
    >>> gamma_diagonal(np.diag([1.0, 20.0, 300.0])).tolist()
    [1.0, 20.0, 300.0]
    >>> gamma_diagonal([1.0, -1.0, 1.0])
    Traceback (most recent call last):
        ...
    ValueError: Gamma = [1.0, -1.0, 1.0] is not positive definite: every γ_si must be finite and > 0
    """
    arr = np.asarray(Gamma, dtype=float)
    if arr.ndim == 0:
        d = np.full(3, float(arr))
    elif arr.shape == (3,):
        d = arr.copy()
    elif arr.shape == (3, 3):
        off = arr - np.diag(np.diag(arr))
        if np.any(off != 0.0):
            raise ValueError(
                f"{what} must be diagonal (Γ = diag(γ_s1, γ_s2, γ_s3), eq. (22)); got off-diagonal "
                f"entries {arr.tolist()}"
            )
        d = np.diag(arr).copy()
    else:
        raise ValueError(
            f"{what} must be a scalar, a 3-vector (the diagonal) or a diagonal 3x3 matrix; "
            f"got shape {arr.shape}"
        )
    if not np.all(np.isfinite(d)) or np.any(d <= 0.0):
        raise ValueError(
            f"{what} = {d.tolist()} is not positive definite: every γ_si must be finite and > 0"
        )
    return d


def crane_parameters(value: Any, what: str = "crane") -> CraneParameters:
    """``value`` if it is a :class:`~crane_control.CraneParameters`, the laboratory crane for ``None``.

    Raises
    ------
    TypeError
        ``value`` is neither ``None`` nor a ``CraneParameters``.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control._validation import crane_parameters
    >>> crane_parameters(None) == cc.CraneParameters()
    True
    >>> crane_parameters(cc.CraneParameters(m_p=2.0)).m_p
    2.0
    >>> crane_parameters({"m_p": 2.0})
    Traceback (most recent call last):
        ...
    TypeError: crane must be a CraneParameters or None, got dict
    """
    if value is None:
        return CraneParameters()
    if not isinstance(value, CraneParameters):
        raise TypeError(f"{what} must be a CraneParameters or None, got {type(value).__name__}")
    return value
