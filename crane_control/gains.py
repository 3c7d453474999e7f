"""The one sign convention of the package's state-feedback gains.

The paper writes the servo feedback as ``u_rc = K x_s`` (eq. (14)), and so
does this package: :attr:`HinfDesign.K <crane_control.HinfDesign>` is in
that convention.  python-control's :func:`control.lqr`, :func:`control.place`
and :func:`control.create_statefbk_iosystem` use ``u = -K x``.  A bare array
cannot say which it means, so wherever a gain is expected the package takes
a design object or a :class:`ServoGain`, and refuses a bare array with a
message that names both conventions.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .linear import check_tracked

__all__ = ["ServoGain", "servo_gain", "GAIN_CONVENTION"]

N_SERVO = 5

#: The convention, stated once; error messages quote it.
GAIN_CONVENTION = (
    "the package's gains act as u = K x_s (the paper's eq. (14)), x_s = [xi, gamma, xi_dot, gamma_dot, x_e]; "
    "python-control's ct.lqr / ct.place gains act as u = -K x. Pass a design (HinfDesign, LpvDesign), "
    "ServoGain(K) for a gain in the package's convention, or ServoGain.from_python_control(K) for a "
    "ct.lqr / ct.place gain"
)


def _as_row(K: Any, what: str) -> np.ndarray:
    try:
        arr = np.array(K, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{what} must be {N_SERVO} real numbers (a 1x{N_SERVO} gain on x_s), got {K!r}") from None
    if arr.size != N_SERVO:
        raise ValueError(f"{what} must have {N_SERVO} entries (a 1x{N_SERVO} gain on x_s), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite, got {arr.reshape(-1)}")
    arr = arr.reshape(1, N_SERVO)
    arr.setflags(write=False)
    return arr


class ServoGain:
    """A constant servo gain in the package's convention, ``u_rc = K x_s``.

    Parameters
    ----------
    K : array_like, shape (1, 5) or (5,)
        Gain [A per unit of each servo state] in the convention
        ``u_rc = K x_s``.
    name : str, optional
        What the gain is (shown in reprs and error messages).
    tracked : {"load", "trolley"}, optional
        The servo integrator the gain was designed for
        (:func:`~crane_control.linear.servo_matrices`): ``"load"`` (default,
        the paper) or ``"trolley"``.  The closed loop and the reference model
        built around the gain use it.

    Notes
    -----
    The closed loop is ``A_s + B_s K`` (eq. (14)).  A python-control gain
    ``K_ct`` gives the same loop as ``ServoGain(-K_ct)``.

    Examples
    --------
    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> sys = cc.servo_ss(l=0.4)
    >>> B = sys.B[:, [sys.input_index["u_rc"]]]
    >>> K_ct, _, _ = ct.lqr(sys.A, B, np.eye(5), np.eye(1))
    >>> gain = cc.ServoGain.from_python_control(K_ct)
    >>> bool(np.allclose(gain.K, -K_ct))
    True
    >>> bool(np.allclose(sys.A + B @ gain.K, sys.A - B @ K_ct))    # the same closed loop
    True
    """

    def __init__(self, K: Any, name: str = "gain", *, tracked: str = "load") -> None:
        self.K = _as_row(K, "K")
        self.name = str(name)
        self.tracked = check_tracked(tracked)

    @classmethod
    def from_python_control(cls, K: Any, name: str = "python-control gain", *, tracked: str = "load") -> ServoGain:
        """A gain from :func:`control.lqr` or :func:`control.place` (``u = -K x``)."""
        return cls(-np.asarray(K, dtype=float), name=name, tracked=tracked)

    @property
    def python_control(self) -> np.ndarray:
        """The same gain in python-control's convention (``u = -K x``)."""
        return -self.K

    def K_at(self, l: float) -> np.ndarray:
        """The gain at rope length ``l`` (constant)."""
        return self.K

    def __repr__(self) -> str:
        tracked = "" if self.tracked == "load" else f", tracked={self.tracked!r}"
        return f"ServoGain({np.array2string(self.K.reshape(-1), precision=4)}, name={self.name!r}{tracked})"


def servo_gain(obj: Any, what: str = "gain") -> ServoGain:
    """The :class:`ServoGain` of a design or gain object; a bare array is refused.

    Parameters
    ----------
    obj : HinfDesign, ServoGain, or any object with a ``K`` attribute of 5 entries
        The gain's source; its ``tracked`` (the servo integrator it was
        designed for, ``"load"`` when it has none) is kept.
    what : str
        The argument's name, for the message.

    Raises
    ------
    TypeError
        For a bare array or list (ambiguous sign), naming the convention.

    Examples
    --------
    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> lqr = cc.lqr_integral_gain()          # a ServoGain, u_rc = K x_s
    >>> cc.servo_gain(lqr) is lqr
    True
    >>> sys = cc.servo_ss(l=0.4)
    >>> K_ct, _, _ = ct.lqr(sys.A, sys.B[:, :1], np.eye(5), np.eye(1))
    >>> cc.servo_gain(K_ct)
    Traceback (most recent call last):
        ...
    TypeError: gain: a bare array is ambiguous about its sign; ...
    >>> cc.servo_gain(cc.ServoGain.from_python_control(K_ct)).K.shape
    (1, 5)
    """
    if isinstance(obj, ServoGain):
        return obj
    if isinstance(obj, (np.ndarray, list, tuple)) or np.isscalar(obj):
        raise TypeError(f"{what}: a bare array is ambiguous about its sign; {GAIN_CONVENTION}")
    K = getattr(obj, "K", None)
    if K is None or callable(K):
        raise TypeError(f"{what}: expected a design or ServoGain, got {type(obj).__name__}; {GAIN_CONVENTION}")
    return ServoGain(K, name=type(obj).__name__, tracked=getattr(obj, "tracked", "load"))
