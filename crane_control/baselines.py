"""Standard baselines on the package's jib crane: LQR servo, ZVD input shaping, Coulomb feedforward.

Each is designed as a practitioner would on the same model and with the same
scales as the package's H∞ design, with its tuning stated:

* :func:`lqr_integral_gain` — LQR with integral action on the servo model
  (10) at the middle rope length, Bryson's rule on the same "acceptable
  sizes" as the H∞ weights plus the velocities (:func:`lqr_weights`);
* :func:`zvd_shaper` and :class:`ShapedReference` — the zero-vibration-
  derivative shaper (Singer & Seering 1990) tuned to ``sqrt(g/l)`` at the
  middle rope length, applied to the position reference of the conventional
  (H∞-only) servo;
* :func:`coulomb_feedforward` and :func:`coulomb_ff_current` — the static
  Coulomb friction feedforward ``I_ff = (f_c/k_tj) sign(·)`` (the block lives
  in :mod:`crane_control.blocks` with every controller block, the scalar law
  in :mod:`crane_control.equations`; both are re-exported here).

Each is a method of :func:`~crane_control.closed_loop` and
:func:`~crane_control.simulate`: ``"lqr"``, ``"zvd"`` and ``"coulomb_ff"``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np

from . import equations as eq
from ._validation import crane_parameters
from .blocks import DEFAULT_FF_V_BAND, coulomb_feedforward
from .equations import coulomb_ff_current
from .gains import ServoGain
from .hinf import default_weights
from .linear import check_rope_length, servo_ss
from .parameters import CraneParameters
from .references import PositionReference, TransferReference

__all__ = [
    "DEFAULT_L_RANGE",
    "DEFAULT_FF_V_BAND",
    "lqr_weights",
    "lqr_integral_gain",
    "zvd_shaper",
    "ShapedReference",
    "zvd_reference",
    "coulomb_ff_current",
    "coulomb_feedforward",
    "reference_rate",
]

#: The package's default design range of the rope length [m] (the paper's section 4).
DEFAULT_L_RANGE = (0.1, 0.7)



def _mid(l_range: Sequence[float]) -> float:
    lo, hi = (float(v) for v in l_range)
    if not (0.0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"l_range = {tuple(l_range)!r} is invalid: need 0 < l_min < l_max")
    return 0.5 * (lo + hi)


# ---------------------------------------------------------------------------------------------
# LQR with integral action
# ---------------------------------------------------------------------------------------------


def lqr_weights(crane: CraneParameters | None = None,
                l_range: Sequence[float] = DEFAULT_L_RANGE) -> tuple[np.ndarray, np.ndarray]:
    """Default LQR weights ``(Q, R)``: Bryson's rule on the H∞ design's scales plus the velocities.

    ``Q = C_zᵀ C_z + diag(0, 0, 1/v_ξ², 1/v_γ², 0)`` and ``R = D_zᵀ D_z``
    with ``(C_z, D_z)`` from :func:`~crane_control.hinf.default_weights`
    (acceptable sizes 5 cm trolley position, 0.05 rad swing, 2 cm s
    integrated error, 1 A current for the laboratory crane) and acceptable
    velocities ``v_ξ = 0.1 m/s`` and ``v_γ = 0.05 rad/s`` for the
    laboratory crane (scaled as lengths over times, ``sqrt(s)`` and
    ``1/sqrt(s)`` with ``s = l_max / 0.7``, like ``default_weights``).

    Notes
    -----
    Why the velocity weights: without them (``Q = C_zᵀ C_z``) the gain
    designed at the middle rope length 0.4 m is unstable for ropes shorter
    than about 0.3 m (frozen poles at +3.8 ± 19j at 0.2 m, inside the
    paper's hoisting from 0.6 to 0.2 m), whatever ``R``; weighting the
    swing rate as strictly as the swing angle makes it stable over the
    whole range 0.1-0.7 m (slowest frozen pole real part about -0.58 1/s).

    Examples
    --------
    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.baselines import lqr_weights
    >>> Q, R = lqr_weights()
    >>> np.diag(Q).tolist(), R.tolist()
    ([400.0, 400.0, 100.0, 400.0, 2500.0], [[1.0]])
    >>> sys = cc.servo_ss(l=0.4)
    >>> K, _, _ = ct.lqr(sys.A, sys.B[:, :1], Q, R)
    >>> K.shape
    (1, 5)
    """
    p = crane_parameters(crane, "crane")
    lr = tuple(float(v) for v in l_range)
    Cz, Dz = default_weights(p, lr)
    s = lr[1] / 0.7
    Q = Cz.T @ Cz
    Q[2, 2] += 1.0 / (0.1 * math.sqrt(s)) ** 2
    Q[3, 3] += 1.0 / (0.05 / math.sqrt(s)) ** 2
    return Q, Dz.T @ Dz


def lqr_integral_gain(crane: CraneParameters | None = None, l: float | None = None,
                      Q: np.ndarray | None = None, R: np.ndarray | None = None,
                      l_range: Sequence[float] = DEFAULT_L_RANGE, *, tracked: str = "load") -> ServoGain:
    """LQR servo gain with integral action, by :func:`control.lqr` on the servo model (10).

    Parameters
    ----------
    crane : CraneParameters, optional
        Design crane (defaults when None).
    l : float, optional
        Rope length of the design model [m]; default the middle of ``l_range``.
    Q, R : array_like, optional
        Weights of ``∫ x_sᵀ Q x_s + u_rcᵀ R u_rc dt`` on
        ``x_s = [ξ, γ, ξ', γ', x_e]``; default :func:`lqr_weights`.
    l_range : (float, float)
        Rope range the default ``l`` and weights are taken from.
    tracked : {"load", "trolley"}
        The servo integrator of the design model
        (:func:`~crane_control.linear.servo_matrices`), recorded on the gain.

    Returns
    -------
    ServoGain
        ``ServoGain.from_python_control(K)``: ``u_rc = -K_ct x_s``.

    Notes
    -----
    ``K_ct, _, _ = ct.lqr(A_s, B_s, Q, R)`` with ``(A_s, B_s)`` the ``u_rc``
    channel of :func:`~crane_control.linear.servo_ss` (eq. (10),
    ``x_e' = r - y``).  The gain is designed at one rope length and is not
    robustified over the range; its frozen-l stability elsewhere must be
    checked (the tests do so over the default range).

    Examples
    --------
    Designed at 0.4 m, the gain keeps the frozen loops stable over the range:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> gain = cc.lqr_integral_gain()
    >>> gain.name
    'LQR servo at l = 0.4 m'
    >>> def max_real_pole(l):
    ...     A_s, B_s = cc.servo_matrices(None, l)[:2]
    ...     return float(np.linalg.eigvals(A_s + B_s @ gain.K).real.max())
    >>> [round(max_real_pole(l), 2) for l in (0.1, 0.4, 0.7)]
    [-1.26, -1.17, -0.58]
    """
    p = crane_parameters(crane, "crane")
    l_design = _mid(l_range) if l is None else check_rope_length(l, "l")
    Qd, Rd = lqr_weights(p, l_range)
    Q = Qd if Q is None else np.atleast_2d(np.asarray(Q, dtype=float))
    R = Rd if R is None else np.atleast_2d(np.asarray(R, dtype=float))
    if Q.shape != (5, 5) or R.shape != (1, 1):
        raise ValueError(f"Q must be 5x5 and R 1x1 (one input u_rc); got Q {Q.shape} and R {R.shape}")
    sys = servo_ss(p, l_design, tracked=tracked)
    A = sys.A
    B = sys.B[:, [sys.input_index["u_rc"]]]
    K, _, _ = ct.lqr(A, B, Q, R)
    return ServoGain.from_python_control(K, name=f"LQR servo at l = {l_design:g} m", tracked=tracked)


# ---------------------------------------------------------------------------------------------
# ZVD input shaping
# ---------------------------------------------------------------------------------------------


def zvd_shaper(omega: float, zeta: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Zero-vibration-derivative shaper ``(amplitudes, times)``.

    Parameters
    ----------
    omega : float
        Undamped natural frequency of the mode [rad/s], > 0.
    zeta : float
        Its damping ratio, ``0 <= zeta < 1``.

    Returns
    -------
    amplitudes : ndarray (3,)
        ``[1, 2K, K²] / (1 + K)²`` with ``K = exp(-ζπ/sqrt(1-ζ²))``; they sum to 1.
    times : ndarray (3,)
        ``[0, T_d/2, T_d]`` with ``T_d = 2π / (ω sqrt(1-ζ²))``.

    Notes
    -----
    Singer & Seering (1990), "Preshaping command inputs to reduce system
    vibration", ASME J. Dyn. Syst. Meas. Control 112(1): the residual
    vibration of the mode and its derivative with respect to ω vanish.

    Examples
    --------
    Tuned to the pendulum at 0.4 m, the three impulses leave no residual swing:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> omega = np.sqrt(9.81 / 0.4)
    >>> amplitudes, times = cc.zvd_shaper(omega)
    >>> amplitudes.tolist(), round(float(times[-1]), 3)
    ([0.25, 0.5, 0.25], 1.269)
    >>> bool(abs(np.sum(amplitudes * np.exp(1j * omega * times))) < 1e-12)
    True
    """
    omega = float(omega)
    zeta = float(zeta)
    if not (math.isfinite(omega) and omega > 0):
        raise ValueError(f"omega = {omega!r} rad/s is invalid: it must be finite and > 0")
    if not (math.isfinite(zeta) and 0.0 <= zeta < 1.0):
        raise ValueError(f"zeta = {zeta!r} is invalid: it must lie in [0, 1)")
    root = math.sqrt(1.0 - zeta * zeta)
    K = math.exp(-zeta * math.pi / root)
    amplitudes = np.array([1.0, 2.0 * K, K * K]) / (1.0 + K) ** 2
    T_d = 2.0 * math.pi / (omega * root)
    times = np.array([0.0, 0.5 * T_d, T_d])
    return amplitudes, times


@dataclass(frozen=True)
class ShapedReference:
    """A position reference convolved with an impulse sequence: ``Σ A_i r(t - t_i)``.

    Usable wherever a :class:`~crane_control.references.PositionReference`
    is (``value(t)``, vectorised ``__call__(t)``, ``r_final``).

    Attributes
    ----------
    base : PositionReference or any object with ``value(t)`` and ``r_final``
        The unshaped reference; it must be zero for ``t <= 0`` (eq. (29) is).
    amplitudes, times : tuple of float
        The shaper's impulses (e.g. :func:`zvd_shaper`); amplitudes summing
        to 1 keep the final value.

    Examples
    --------
    >>> import crane_control as cc
    >>> ref = cc.ShapedReference(cc.PositionReference(), (0.5, 0.5), (0.0, 1.0))
    >>> ref.r_final, round(ref.value(0.5), 3), round(ref.value(5.0), 3)
    (0.6, 0.194, 0.6)
    """

    base: Any
    amplitudes: tuple[float, ...]
    times: tuple[float, ...]

    def __post_init__(self) -> None:
        a = tuple(float(v) for v in np.ravel(self.amplitudes))
        t = tuple(float(v) for v in np.ravel(self.times))
        if len(a) != len(t) or not a:
            raise ValueError(f"amplitudes and times must be non-empty and of equal length, got {len(a)} and {len(t)}")
        if not all(math.isfinite(v) for v in a + t) or min(t) < 0:
            raise ValueError(f"amplitudes must be finite and times finite and >= 0, got {a} and {t}")
        if not callable(getattr(self.base, "value", None)):
            raise TypeError(f"base must have a value(t) method (a PositionReference), got {type(self.base).__name__}")
        object.__setattr__(self, "amplitudes", a)
        object.__setattr__(self, "times", t)

    @property
    def r_final(self) -> float:
        """Final value ``Σ A_i · r_final`` of the shaped reference [m]."""
        return float(sum(self.amplitudes)) * float(self.base.r_final)

    def value(self, t: float) -> float:
        """Shaped reference at a scalar time ``t``."""
        t = float(t)
        return float(sum(a * self.base.value(t - ti) for a, ti in zip(self.amplitudes, self.times, strict=True)))

    def __call__(self, t):
        """Vectorised shaped reference at times ``t``."""
        t = np.asarray(t, dtype=float)
        out = np.zeros_like(t)
        for a, ti in zip(self.amplitudes, self.times, strict=True):
            out = out + a * np.vectorize(self.base.value, otypes=[float])(t - ti)
        return out


def zvd_reference(base: PositionReference | None = None, crane: CraneParameters | None = None,
                  l: float | None = None, zeta: float = 0.0,
                  l_range: Sequence[float] = DEFAULT_L_RANGE) -> ShapedReference:
    """The ZVD-shaped position reference for the conventional servo.

    The shaper is tuned to the pendulum frequency ``sqrt(g / l)`` at ``l``
    (default the middle of ``l_range``, 0.4 m for the paper's range) with
    ``zeta`` (default 0: the model has no swing damping).  ``base`` defaults
    to the paper's eq. (29).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> ref = cc.zvd_reference()                     # eq. (29) shaped at sqrt(g / 0.4 m)
    >>> ref.amplitudes, round(ref.r_final, 3)
    ((0.25, 0.5, 0.25), 0.6)
    >>> np.round(ref([0.5, 3.0]), 3).tolist()
    [0.097, 0.6]
    """
    p = crane_parameters(crane, "crane")
    l_design = _mid(l_range) if l is None else check_rope_length(l, "l")
    amps, times = zvd_shaper(math.sqrt(p.g / l_design), zeta)
    return ShapedReference(PositionReference() if base is None else base, tuple(amps), tuple(times))


def reference_rate(reference: Any, h: float | None = None) -> Callable[[float], float]:
    """``r'(t)`` of a position reference: exact for eq. (29) and a transfer, else a central difference.

    For a :class:`PositionReference` ``r(1 - exp(-a t³))``:
    ``r' = 3 a r t² exp(-a t³)`` (0 for ``t <= 0``).  For another reference
    with ``value(t)`` (e.g. a :class:`ShapedReference` of eq. (29), whose
    rate is the same combination of shifted rates) the rate is exact when
    every component is eq. (29), else a central difference with step ``h``
    (default 1e-4 s).  A :class:`~crane_control.TransferReference` has its
    own exact rate (:meth:`~crane_control.TransferReference.rate`).

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.baselines import reference_rate
    >>> round(reference_rate(cc.PositionReference())(0.6), 3)
    0.893
    >>> round(reference_rate(cc.zvd_reference())(0.6), 3)   # only the first impulse has started
    0.223
    """
    if isinstance(reference, PositionReference):
        r, a = reference.r_final, reference.rate

        def rate(t: float) -> float:
            return eq.position_reference_rate(r, a, float(t))

        return rate
    if isinstance(reference, TransferReference):
        return reference.rate
    if isinstance(reference, ShapedReference):
        inner = reference_rate(reference.base, h)
        pairs = tuple(zip(reference.amplitudes, reference.times, strict=True))
        return lambda t: float(sum(a * inner(float(t) - ti) for a, ti in pairs))
    step = 1e-4 if h is None else float(h)
    return lambda t: (reference.value(float(t) + step) - reference.value(float(t) - step)) / (2.0 * step)
