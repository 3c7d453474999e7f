"""Reference signals: the load-position reference (29) and the rope-length profile."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import equations as eq

__all__ = ["PositionReference", "RopeProfile"]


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
