"""Reference signals: the load-position reference (29), a smooth rest-to-rest transfer and the rope-length profile."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import equations as eq

__all__ = ["PositionReference", "TransferReference", "RopeProfile"]


@dataclass(frozen=True)
class PositionReference:
    """Soft-start load-position reference ``y_ref = r (1 - exp(-a t^3))``, eq. (29).

    Attributes
    ----------
    r_final : float
        Final target position of the load [m] (paper: 0.6).
    rate : float
        The coefficient ``a`` [1/s^3] (paper: 8.33).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> ref = cc.PositionReference()          # the paper's eq. (29): 0.6 m, a = 8.33
    >>> np.round(ref([0.0, 0.5, 2.0]), 3).tolist()
    [0.0, 0.388, 0.6]
    >>> round(ref.value(0.5), 3)
    0.388
    """

    r_final: float = 0.6
    rate: float = 8.33

    def __post_init__(self) -> None:
        if not math.isfinite(self.r_final):
            raise ValueError(f"r_final must be finite, got {self.r_final!r}")
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise ValueError(f"rate must be finite and > 0, got {self.rate!r}")

    def __call__(self, t):
        """Reference position at time(s) ``t`` (zero before t = 0)."""
        t = np.maximum(np.asarray(t, dtype=float), 0.0)
        return self.r_final * (1.0 - np.exp(-self.rate * t**3))

    def value(self, t: float) -> float:
        """Scalar version of ``__call__`` (cheap, for right-hand sides)."""
        return eq.position_reference(self.r_final, self.rate, float(t))


def _finite_number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"TransferReference.{name} must be a real number, got {type(value).__name__} {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"TransferReference.{name} = {value!r} must be finite")
    return v


@dataclass(frozen=True)
class TransferReference:
    """A smooth rest-to-rest load transfer: ``r(t) = D s((t - t_0)/T)``, ``s`` a 9th-order polynomial.

    The load starts at 0 (as with eq. (29)) and reaches ``distance`` at
    ``t_start + duration``, with zero velocity, acceleration, jerk and snap
    at both ends.  Unlike eq. (29), which is only C² at ``t = 0`` and never
    reaches its target exactly, the transfer is C⁴ and finishes in finite
    time, so the flat-output nominal of
    :mod:`crane_control.feedforward` (which needs four derivatives of the
    load position) can be evaluated on it directly;
    :func:`~crane_control.feedforward.plan_transfer` picks the shortest
    duration the drive and the swing limit allow.

    Attributes
    ----------
    distance : float
        Transfer distance ``D`` [m] (the final position; negative moves back).
    duration : float
        Transfer time ``T`` [s], > 0.
    t_start : float
        Start of the transfer [s], >= 0 (zero before it).

    Notes
    -----
    ``s(τ) = τ⁵ (126 - 420 τ + 540 τ² - 315 τ³ + 70 τ⁴)`` on ``τ ∈ [0, 1]``:
    the polynomial of least degree with ``s(0) = 0``, ``s(1) = 1`` and
    ``s⁽ᵏ⁾(0) = s⁽ᵏ⁾(1) = 0`` for ``k = 1..4`` (its derivative is
    ``630 τ⁴ (1 - τ)⁴``).  Peaks: ``|r'| ≤ 2.461 D/T`` (at ``τ = 1/2``),
    ``|r''| ≤ 9.372 D/T²``.  The scalar laws are
    :func:`crane_control.equations.transfer_reference` and its rate and
    derivatives, which the fused kernel evaluates too.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> ref = cc.TransferReference(distance=0.6, duration=2.0)
    >>> np.round(ref([0.0, 1.0, 2.0, 3.0]), 3).tolist()
    [0.0, 0.3, 0.6, 0.6]
    >>> ref.r_final, ref.t_end
    (0.6, 2.0)
    >>> r, r1, r2, r3, r4 = ref.derivatives(1.0)       # mid-transfer: peak velocity, no acceleration
    >>> round(r1, 4), r2
    (0.7383, 0.0)
    >>> cc.TransferReference(0.6, duration=0.0)
    Traceback (most recent call last):
        ...
    ValueError: TransferReference.duration = 0.0 s must be > 0
    """

    distance: float = 0.6
    duration: float = 2.0
    t_start: float = 0.0

    def __post_init__(self) -> None:
        distance = _finite_number(self.distance, "distance")
        duration = _finite_number(self.duration, "duration")
        t_start = _finite_number(self.t_start, "t_start")
        if duration <= 0.0:
            raise ValueError(f"TransferReference.duration = {self.duration!r} s must be > 0")
        if t_start < 0.0:
            raise ValueError(f"TransferReference.t_start = {self.t_start!r} s must be >= 0")
        # plain floats: the kernel packs them, and asdict() of a scenario must be JSON data
        object.__setattr__(self, "distance", distance)
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "t_start", t_start)

    @property
    def r_final(self) -> float:
        """Final position of the load [m] (the distance: the transfer starts at 0)."""
        return self.distance

    @property
    def t_end(self) -> float:
        """End of the transfer [s]."""
        return self.t_start + self.duration

    def value(self, t: float) -> float:
        """Reference position at a scalar time ``t`` [m]."""
        return eq.transfer_reference(self.distance, self.duration, self.t_start, float(t))

    def rate(self, t: float) -> float:
        """Reference velocity at a scalar time ``t`` [m/s]."""
        return eq.transfer_reference_rate(self.distance, self.duration, self.t_start, float(t))

    def derivatives(self, t: float) -> tuple[float, float, float, float, float]:
        """``(r, r', r'', r''', r'''')`` at a scalar time ``t`` (see Notes)."""
        return eq.transfer_reference_derivatives(self.distance, self.duration, self.t_start, float(t))

    def __call__(self, t):
        """Reference position at time(s) ``t`` (vectorised; zero before ``t_start``)."""
        # through the scalar law, so that the samples are the floats the engines evaluate
        return np.vectorize(self.value, otypes=[float])(np.asarray(t, dtype=float))


@dataclass(frozen=True)
class RopeProfile:
    """Cycloidal rope-length ramp from ``l_start`` to ``l_end``.

    ``l(t) = l_start + (l_end - l_start) (tau - sin(2 pi tau)/(2 pi))`` with
    ``tau = (t - t_start)/duration`` clipped to [0, 1]: velocity and
    acceleration are continuous and zero at both ends.

    Attributes
    ----------
    l_start, l_end : float
        Rope length before and after the hoisting [m] (defaults 0.6 and 0.2:
        the load is lifted during the transfer, as in the paper's Fig. 2).
    t_start, duration : float
        Start and length of the ramp [s] (defaults 0 s and 2 s: the hoisting
        spans the trolley transfer, which is over by about 1.2 s, and the
        settling after it).

    Examples
    --------
    >>> import crane_control as cc
    >>> rope = cc.RopeProfile()               # 0.6 m to 0.2 m in 2 s
    >>> l, l_dot, l_ddot = rope.value(1.0)    # half way
    >>> round(l, 3), round(l_dot, 3)
    (0.4, -0.4)
    >>> rope.bounds
    (0.2, 0.6)
    """

    l_start: float = 0.6
    l_end: float = 0.2
    t_start: float = 0.0
    duration: float = 2.0

    def __post_init__(self) -> None:
        for name in ("l_start", "l_end"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"RopeProfile.{name} = {v!r} m must be finite and > 0")
        if not math.isfinite(self.t_start) or self.t_start < 0:
            raise ValueError(f"RopeProfile.t_start = {self.t_start!r} s must be finite and >= 0")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"RopeProfile.duration = {self.duration!r} s must be finite and > 0")

    def value(self, t: float) -> tuple[float, float, float]:
        """``(l, l', l'')`` at a scalar time ``t``."""
        return eq.rope_profile(self.l_start, self.l_end, self.t_start, self.duration, float(t))

    def __call__(self, t):
        """Vectorised ``(l, l', l'')`` at times ``t``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.array([self.value(ti) for ti in t]).T
        return out[0], out[1], out[2]

    @property
    def bounds(self) -> tuple[float, float]:
        """Smallest and largest rope length along the profile [m]."""
        return min(self.l_start, self.l_end), max(self.l_start, self.l_end)
