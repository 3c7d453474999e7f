"""A sampled (zero-order-hold) controller with quantised encoders around the hybrid crane.

:func:`simulate_sampled` runs the "proposed" (constant H∞ gain + MRAC) and
the "scheduled" (``K(l)`` + MRAC with ``P(l)``) methods as a digital
controller: the trolley current is computed every ``Ts`` seconds from
encoder readings and held constant in between, while the crane with exact
stick-slip friction (and its continuous hoist drive) is integrated by
:func:`~crane_control.hybrid.simulate_hybrid` from sample to sample.

Notes
-----
Measurements: trolley position and swing angle from encoders of ``counts``
per revolution (one count for both, or ``(trolley, swing)``), floored to the
count (:func:`encoder_reading`); the rope length exactly.  Velocities: the steady-state Kalman filter
:class:`VelocityObserver` of the frozen-``l`` model (eq. (9)) with a matched
disturbance current, backward differences through a low-pass, or the
plant's own (``velocity=``).  Per sample the reference model (eq. (21)) is
advanced by its exact zero-order hold at the sample's ``l``, the servo
integrator (eq. (10)) exactly for the held error, and the adaptive law
(eq. (22), with the dead zone of
:func:`~crane_control.equations.dead_zone_weight` for "scheduled") by a
semi-implicit step: the weights are updated with the current sample's error
before the current is computed (``adaptation_step="semi-implicit"``), the
leakage implicitly; ``"explicit"`` uses the previous weights.  The study of
these choices (why the explicit step chatters, the runs on encoders) is in
``docs/implementation.md``.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import control as ct
import numpy as np
import scipy.linalg as sla
import scipy.signal as sig

from . import equations as eq
from ._validation import crane_parameters
from .blocks import hoist_servo, reference_generator
from .hybrid import StateBounds, hybrid_spec, simulate_hybrid
from .linear import check_l_range, servo_matrices, tracked_swing_weight
from .lpv import LpvDesign
from .methods import method_setup
from .parameters import CraneParameters
from .plant import jib_crane
from .response import CraneResponse
from .scenario import Scenario, paper_scenario
from .scheduled_mrac import ScheduledMracDesign
from .stopping import PulseStopping, design_pulse_stopping, new_stopping_state, stopping_step

#: Encoder counts per revolution: one for both axes, None (exact), or ``(trolley, swing)``.
Counts = int | None | tuple[int | None, int | None]

__all__ = ["encoder_resolution", "encoder_reading", "VelocityObserver", "design_velocity_observer",
           "simulate_sampled", "SAMPLED_OUTPUTS", "VELOCITY_ESTIMATES", "ADAPTATION_STEPS", "SAMPLED_ENGINES",
           "ADAPTATIONS", "check_sampling_options", "noise_aware_mrac", "adaptive_error_noise",
           "sampled_designs"]

_PLANT_OUTPUTS = ["xi", "gamma", "l", "xi_dot", "gamma_dot", "l_dot", "x_p", "r", "l_ref", "F_total", "F_n"]
#: Outputs of :func:`simulate_sampled`, at the sample times: the true plant signals, the held current,
#: the controller's velocity estimates, its adaptive weights and the terminal mode
#: (:data:`~crane_control.stopping.STOP_MODE_NAMES` by index; NaN without one).
SAMPLED_OUTPUTS = ("x_p", "xi", "gamma", "l", "xi_dot", "gamma_dot", "l_dot", "I_t", "r", "l_ref",
                   "xi_dot_hat", "gamma_dot_hat", "W_hat1", "W_hat2", "W_hat3", "stop_mode")
#: The terminal modes :func:`simulate_sampled` offers (or a :class:`~crane_control.stopping.PulseStopping`).
STOPPING_RULES = ("pulse", None)
#: The velocity estimates :func:`simulate_sampled` offers.
VELOCITY_ESTIMATES = ("observer", "difference", "exact")
#: The steps of the discrete adaptive law :func:`simulate_sampled` offers.
ADAPTATION_STEPS = ("semi-implicit", "explicit")
#: The engines of :func:`simulate_sampled`: the compiled loop and the Python one.
SAMPLED_ENGINES = ("fast", "python")

#: Default time [s] in which the friction may change by its static value (sizes the observer's force noise).
DEFAULT_FORCE_TIME = 1.0
#: Default swing-acceleration noise of the observer, as a multiple of ``(g / l_mid)^{3/2}`` [rad²/s³]: the
#: pendulum's model (with the hoisting term) is trusted, the quantisation is the noise.
DEFAULT_SWING_NOISE_FACTOR = 1e-8
#: How :func:`simulate_sampled` sizes a default MRAC: for the encoders' noise (:func:`noise_aware_mrac`), or
#: the scenario's continuous-time design.
ADAPTATIONS = ("noise-aware", "continuous")
#: :func:`noise_aware_mrac`: the dead zone is at least this many noise standard deviations of ``‖e_t‖_P``.
DEFAULT_NOISE_MARGIN = 3.0
#: :func:`noise_aware_mrac`: the adaptation is at least this many time constants of the observer's slowest mode.
DEFAULT_OBSERVER_RATIO = 2.0


def encoder_resolution(crane: CraneParameters, counts: Counts = 4096) -> tuple[float, float]:
    """``(Δξ [m], Δγ [rad])`` of encoders with ``counts`` per revolution (trolley on the pinion of radius r_jp).

    Parameters
    ----------
    crane : CraneParameters
        The crane (its pinion radius ``r_jp``).
    counts : int, None or (int or None, int or None)
        Counts per revolution of both encoders, or ``(trolley, swing)``
        per axis; None reads that axis exactly (resolution 0).

    Raises
    ------
    ValueError
        When a count is not an integer >= 2 (or None), or ``counts`` is a
        sequence of other than two entries.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.sampled import encoder_resolution
    >>> d_xi, d_gamma = encoder_resolution(cc.CraneParameters(), counts=4096)
    >>> print(f"{1e6 * d_xi:.2f} um per count, {1e3 * d_gamma:.3f} mrad per count")
    9.74 um per count, 1.534 mrad per count
    >>> d_xi, d_gamma = encoder_resolution(cc.CraneParameters(), counts=(65536, None))  # per axis
    >>> print(f"{1e6 * d_xi:.3f} um per count, swing {d_gamma}")
    0.609 um per count, swing 0.0
    >>> encoder_resolution(cc.CraneParameters(), counts=1)
    Traceback (most recent call last):
        ...
    ValueError: counts = 1 is invalid: an encoder needs an integer >= 2 counts per revolution (or None: exact)
    """
    trolley, swing = _axis_counts(counts)
    d_xi = 0.0 if trolley is None else 2.0 * math.pi * crane.r_jp / trolley
    d_gamma = 0.0 if swing is None else 2.0 * math.pi / swing
    return d_xi, d_gamma


def _axis_counts(counts: Counts) -> tuple[int | None, int | None]:
    """``(trolley, swing)`` counts per revolution from one count, None, or a pair (each checked)."""
    if counts is None or not isinstance(counts, (tuple, list, np.ndarray)):
        counts = (counts, counts)
    elif len(counts) != 2:
        raise ValueError(f"counts = {counts!r} is invalid: one count, None, or a (trolley, swing) pair")
    out = []
    for c in counts:
        if c is not None and (isinstance(c, bool) or not isinstance(c, (int, float, np.integer, np.floating))
                              or not float(c).is_integer() or int(c) < 2):
            raise ValueError(f"counts = {c!r} is invalid: an encoder needs an integer >= 2 counts per revolution "
                             "(or None: exact)")
        out.append(None if c is None else int(c))
    return out[0], out[1]


def encoder_reading(value: float, resolution: float) -> float:
    """The reading of an incremental encoder: ``value`` floored to the count, ``Δ floor(value / Δ)``.

    ``resolution`` 0 reads exactly.  The reading lies in ``(value - Δ, value]``:
    a mean bias of ``-Δ/2`` and, for a moving axis, an error of variance
    ``Δ²/12`` (uniform), the measurement noise the observer assumes.

    Examples
    --------
    >>> from crane_control.sampled import encoder_reading
    >>> encoder_reading(0.0123, 0.001)  # floored to the count
    0.012
    >>> encoder_reading(-1e-4, 0.001), encoder_reading(0.0123, 0.0)  # (value - Δ, value]; Δ = 0 reads exactly
    (-0.001, 0.0123)
    """
    if resolution < 0 or not math.isfinite(resolution):
        raise ValueError(f"resolution = {resolution!r} is invalid: it must be finite and >= 0")
    return float(eq.encoder_floor(float(value), float(resolution)))


# ---------------------------------------------------------------------------------------------
# the velocity observer
# ---------------------------------------------------------------------------------------------


def _observer_model(crane: CraneParameters, l: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous ``(A, B, C)`` of ``[ξ, γ, ξ', γ', d]``: eq. (9) at frozen ``l`` plus a constant current ``d``.

    Inputs: the motor current and a known angular acceleration of the swing (the hoisting term
    ``-2 l' γ' / l`` the frozen-``l`` model leaves out, :meth:`VelocityObserver.predict`).
    """
    A_s, B_s, _, _ = servo_matrices(crane, l)
    A = np.zeros((5, 5))
    A[:4, :4] = A_s[:4, :4]
    A[:4, 4] = B_s[:4, 0]
    B = np.zeros((5, 2))
    B[:4, 0] = B_s[:4, 0]
    B[3, 1] = 1.0
    C = np.zeros((2, 5))
    C[0, 0] = C[1, 1] = 1.0
    return A, B, C


@dataclass(frozen=True, eq=False)
class VelocityObserver:
    """Steady-state Kalman filter of the trolley and swing, scheduled on the rope length.

    State ``z = [ξ, γ, ξ', γ', d]``: eq. (9)'s trolley/pendulum at frozen
    ``l`` with a matched disturbance current ``d`` [A] (the friction force
    over ``k_tj``, which enters where the motor current does), discretised
    with a zero-order hold of the applied current: ``z⁺ = Φ(l) z + Γ(l) u``.
    Measurement ``y = [ξ, γ]`` (encoder readings).  Per sample
    :meth:`correct` gives the filtered estimate
    ``ẑ_k|k = ẑ_k|k-1 + M(l)(y_k - C ẑ_k|k-1)`` and :meth:`predict`
    ``ẑ_k+1|k = Φ(l) ẑ_k|k + Γ(l) u_k``.

    Attributes
    ----------
    Ts : float
        Sampling period [s].
    lengths : ndarray
        Rope lengths [m] of the grid the matrices were designed on (uniform
        in ``1/l``, increasing); between them they are interpolated linearly
        in ``1/l`` (the model's entries are affine in ``1/l``), outside it
        held at the ends.
    Phi, Gam, M, P : ndarray
        Stacks over ``lengths``: ``Φ`` (5x5), ``Γ`` (5x2: the current and
        a swing acceleration, both held over the sample), the filter gain
        ``M = P Cᵀ (C P Cᵀ + R)⁻¹`` (5x2) and the prediction covariance ``P``
        (the DARE solution, ``scipy.linalg.solve_discrete_are``).
    QN, RN : ndarray
        Process noise covariance per sample (2x2, on ``d`` and on ``γ''``) and
        measurement noise covariance (2x2, ``diag(Δξ², Δγ²)/12``).
    resolution : tuple of float
        ``(Δξ, Δγ)`` the measurement noise was sized for.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.sampled import design_velocity_observer
    >>> observer = design_velocity_observer(n_lengths=5)
    >>> observer.Ts, observer.M.shape  # one 5x2 filter gain per rope length of the grid
    (0.001, (5, 5, 2))

    One sample: correct the prediction with the readings ``[xi, gamma]``,
    then predict with the current held over the sample:

    >>> z = observer.correct(np.zeros(5), [0.001, 0.0], 0.4)
    >>> z_next = observer.predict(z, 0.5, 0.4)
    >>> z_next.shape
    (5,)
    >>> rates = np.sort(np.abs(np.log(observer.poles(0.4)))) / observer.Ts  # [rad/s]
    >>> np.round(rates, -1)
    array([ 10.,  10., 280., 280., 280.])
    """

    Ts: float
    lengths: np.ndarray
    Phi: np.ndarray
    Gam: np.ndarray
    M: np.ndarray
    P: np.ndarray
    QN: np.ndarray
    RN: np.ndarray
    resolution: tuple[float, float]
    C: np.ndarray = field(repr=False)

    def _weights(self, l: float) -> tuple[int, float]:
        ls = self.lengths
        x = min(max(float(l), ls[0]), ls[-1])
        i = min(int(np.searchsorted(ls, x, side="right")) - 1, ls.size - 2)
        # linear in 1/l, in which the model (eq. (9)) is affine
        return i, (1.0 / x - 1.0 / ls[i]) / (1.0 / ls[i + 1] - 1.0 / ls[i])

    def matrices(self, l: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Φ, Γ, M)`` at rope length ``l`` (interpolated on :attr:`lengths`)."""
        i, w = self._weights(l)
        return tuple((1.0 - w) * a[i] + w * a[i + 1] for a in (self.Phi, self.Gam, self.M))

    def filtered_covariance(self, l: float) -> np.ndarray:
        """Stationary covariance of the filtered estimation error at ``l``: ``(I - M C) P`` (5x5).

        ``P`` (the prediction covariance) and ``M`` interpolated on :attr:`lengths` as :meth:`matrices`.
        """
        i, w = self._weights(l)
        P = (1.0 - w) * self.P[i] + w * self.P[i + 1]
        M = (1.0 - w) * self.M[i] + w * self.M[i + 1]
        return (np.eye(5) - M @ self.C) @ P

    def slowest_rate(self) -> float:
        """The slowest decay rate [1/s] of the estimation error over the grid: ``min -ln|z| / Ts``."""
        rates = [float((-np.log(np.abs(np.linalg.eigvals((np.eye(5) - M @ self.C) @ Phi)))).min()) / self.Ts
                 for Phi, M in zip(self.Phi, self.M, strict=True)]
        return min(rates)

    def poles(self, l: float) -> np.ndarray:
        """Eigenvalues of the estimation error dynamics ``(I - M C) Φ`` at ``l`` (z-plane)."""
        Phi, _, M = self.matrices(l)
        return np.linalg.eigvals((np.eye(5) - M @ self.C) @ Phi)

    def correct(self, z_pred: np.ndarray, y: np.ndarray, l: float) -> np.ndarray:
        """``ẑ_k|k`` from the prediction and the readings ``y = [ξ, γ]``."""
        M = self.matrices(l)[2]
        return z_pred + M @ (np.asarray(y, dtype=float) - self.C @ z_pred)

    def predict(self, z: np.ndarray, u: float, l: float, l_dot: float = 0.0) -> np.ndarray:
        """``ẑ_k+1|k`` from ``ẑ_k|k``, the current ``u`` held over the sample and the rope's rate ``l_dot``.

        The hoisting term of the swing, ``γ'' ∋ -2 l' γ' / l`` (eq. (2) with a
        moving rope), enters as a known angular acceleration held over the
        sample, from the filtered ``γ'`` and the measured ``l'``: the
        frozen-``l`` model would otherwise mistake it for noise.
        """
        Phi, Gam, _ = self.matrices(l)
        swing_accel = -2.0 * float(l_dot) * float(z[3]) / float(l)
        return Phi @ z + Gam[:, 0] * float(u) + Gam[:, 1] * swing_accel


def design_velocity_observer(crane: CraneParameters | None = None, l_range=(0.1, 0.7), Ts: float = 1e-3,
                             resolution: tuple[float, float] | None = None, *, force_noise: float | None = None,
                             swing_noise: float | None = None, n_lengths: int = 31) -> VelocityObserver:
    """Design the :class:`VelocityObserver` on a grid of rope lengths.

    Parameters
    ----------
    crane : CraneParameters, optional
        The design crane (defaults).
    l_range : (float, float)
        Rope lengths [m] to schedule over.
    Ts : float
        Sampling period [s].
    resolution : (float, float), optional
        ``(Δξ [m], Δγ [rad])``; default a 4096-count encoder
        (:func:`encoder_resolution`).
    force_noise : float, optional
        Intensity [A²/s] of the random walk of the disturbance current.
        Default ``(f_s / k_tj)² / 1 s`` (:data:`DEFAULT_FORCE_TIME`).
    swing_noise : float, optional
        Intensity [rad²/s³] of a white angular acceleration on the swing
        (what the model of the pendulum leaves out: its prediction carries the
        hoisting term, :meth:`VelocityObserver.predict`).  Default
        ``1e-8 (g / l_mid)^{3/2}`` (:data:`DEFAULT_SWING_NOISE_FACTOR`).
    n_lengths : int
        Grid size (>= 2).

    Returns
    -------
    VelocityObserver

    Notes
    -----
    The gain is the stationary Kalman filter of the ZOH model
    (``scipy.signal.cont2discrete``) with process noise ``QN = Ts diag(q_d,
    q_γ)`` and measurement noise ``RN = diag(Δξ², Δγ²) / 12`` (the variance
    of a uniform quantisation error): ``P`` solves the discrete algebraic
    Riccati equation of the filter (``scipy.linalg.solve_discrete_are``,
    whose residual on this badly scaled problem — metres, radians and
    amperes, ``R`` of order 1e-11 — is 1e-11 relative, against 1e-6 for
    ``control.dlqe``'s SLICOT solver), ``M = P Cᵀ (C P Cᵀ + R)⁻¹``.

    The default noise intensities were chosen by paired campaigns on
    encoders (``benchmarks/bench_sampled.py --observer-sweep N``): process noise
    a hundred times below the former defaults on the friction and ten
    thousand times below on the swing cut the noise the gain turns into
    current by an order of magnitude; docs/implementation.md has the table.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.sampled import design_velocity_observer, encoder_resolution
    >>> crane = cc.CraneParameters()
    >>> observer = design_velocity_observer(crane, (0.1, 0.7), Ts=1e-3, resolution=encoder_resolution(crane, 2048),
    ...                                     n_lengths=5)
    >>> observer.lengths.round(3)  # uniform in 1/l
    array([0.1  , 0.127, 0.175, 0.28 , 0.7  ])
    >>> bool(max(abs(observer.poles(0.3))) < 1.0)  # a stable estimation error
    True
    """
    p = crane_parameters(crane, "crane")
    lo, hi = check_l_range(l_range)
    Ts = float(Ts)
    if not (math.isfinite(Ts) and Ts > 0):
        raise ValueError(f"Ts = {Ts!r} is invalid: it must be finite and > 0")
    dxi, dgam = encoder_resolution(p, 4096) if resolution is None else (float(v) for v in resolution)
    if not (math.isfinite(dxi) and math.isfinite(dgam) and dxi > 0 and dgam > 0):
        raise ValueError(f"resolution = {resolution!r} is invalid: (Δξ, Δγ) must be finite and > 0 "
                         "(an exact measurement has no quantisation noise to filter; use velocity='exact')")
    q_d = (p.f_s / p.k_tj) ** 2 / DEFAULT_FORCE_TIME if force_noise is None else float(force_noise)
    l_mid = 0.5 * (lo + hi)
    q_g = DEFAULT_SWING_NOISE_FACTOR * (p.g / l_mid) ** 1.5 if swing_noise is None else float(swing_noise)
    for name, v in (("force_noise", q_d), ("swing_noise", q_g)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r} is invalid: it must be finite and > 0")
    n = int(n_lengths)
    if n < 2:
        raise ValueError(f"n_lengths = {n_lengths!r} is invalid: it must be >= 2")
    lengths = 1.0 / np.linspace(1.0 / lo, 1.0 / hi, n)  # increasing, uniform in 1/l
    lengths[0], lengths[-1] = lo, hi
    G = np.zeros((5, 2))
    G[4, 0] = 1.0
    G[3, 1] = 1.0
    QN = Ts * np.diag([q_d, q_g])
    RN = np.diag([dxi**2, dgam**2]) / 12.0
    Phis, Gams, Ms, Ps = [], [], [], []
    for l in lengths:
        A, B, C = _observer_model(p, l)
        Phi, Gam, *_ = sig.cont2discrete((A, B, C, np.zeros((2, 2))), Ts, method="zoh")
        P = sla.solve_discrete_are(Phi.T, C.T, G @ QN @ G.T, RN)  # the filter DARE (dual of the LQR one)
        Ms.append(P @ C.T @ np.linalg.inv(C @ P @ C.T + RN))
        Phis.append(Phi)
        Gams.append(Gam)
        Ps.append(P)
    return VelocityObserver(Ts=Ts, lengths=lengths, Phi=np.array(Phis), Gam=np.array(Gams), M=np.array(Ms),
                            P=np.array(Ps), QN=QN, RN=RN, resolution=(dxi, dgam), C=C)


def adaptive_error_noise(mrac: Any, observer: VelocityObserver) -> float:
    """The largest standard deviation over the rope grid of ``‖e_t‖_P`` that the observer's error alone causes.

    ``e_t = x_r - x̂_s`` carries the estimation error of ``x̂_s``; with its
    stationary covariance ``Σ(l)`` (:meth:`VelocityObserver.filtered_covariance`,
    the positions and velocities; the integrator's share is negligible)
    ``E ‖e_t‖²_P = tr(P(l) Σ(l))``, with the adaptive law's ``P`` (constant,
    or ``P(l)`` of a scheduled MRAC).

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.sampled import adaptive_error_noise, design_velocity_observer
    >>> hinf, mrac = cc.paper_scenario().designs()
    >>> noise = adaptive_error_noise(mrac, design_velocity_observer(n_lengths=5))
    >>> bool(0.0 < noise < 0.1)
    True
    """
    worst = 0.0
    for l in observer.lengths:
        S = np.zeros((5, 5))
        S[:4, :4] = observer.filtered_covariance(float(l))[:4, :4]
        P = mrac.P(float(l)) if callable(mrac.P) else np.asarray(mrac.P, dtype=float)
        worst = max(worst, math.sqrt(max(float(np.trace(P @ S)), 0.0)))
    return worst


def noise_aware_mrac(design: Any, observer: VelocityObserver, *, crane: CraneParameters | None = None,
                     noise_margin: float = DEFAULT_NOISE_MARGIN, observer_ratio: float = DEFAULT_OBSERVER_RATIO):
    """The MRAC around ``design`` for a controller on encoders: adaptation slower than the observer, above its noise.

    Parameters
    ----------
    design : HinfDesign or LpvDesign
        The gain: a constant one gets :func:`~crane_control.design_mrac`, a
        scheduled one :func:`~crane_control.design_scheduled_mrac`.
    observer : VelocityObserver
        The velocity observer the controller reads its state from.
    crane : CraneParameters, optional
        The design crane (default the design's).
    noise_margin : float
        The scheduled law's dead zone ``e_0`` is at least this many standard
        deviations of the observer's noise in ``‖e_t‖_P``
        (:func:`adaptive_error_noise`).
    observer_ratio : float
        The adaptation time is at least this many time constants
        ``1 / slowest_rate`` of the observer (:meth:`VelocityObserver.slowest_rate`).

    Returns
    -------
    MracDesign or ScheduledMracDesign
        Designed with the larger of the default adaptation time and
        ``observer_ratio / observer.slowest_rate()``, and (scheduled) the larger
        of the default dead zone and ``noise_margin`` times the noise; its
        certificate (Theorem 2) is that of the law as shipped.

    Notes
    -----
    The adaptive law of eq. (22) integrates ``φ s`` with ``s = e_tᵀ P B_s``;
    on encoders ``e_t`` holds the observer's estimation error, a coloured
    noise of bandwidth about the observer's slowest rate.  A weight/error loop
    faster than that adapts on the noise (Ioannou & Sun, *Robust Adaptive
    Control*, 1996, sec. 8.4: the parameter drift), so its time is bounded by
    the observer's; a dead zone below the noise level adapts on it at every
    sample, so it is bounded by the noise (sec. 8.5.4).  Γ enters the
    certificates of Theorem 2 only through the cancellation of the weight
    error's terms, and the dead zone's law is the one the scheduled
    certificate covers, so each design's own certificate holds for what is
    shipped.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.sampled import design_velocity_observer, noise_aware_mrac
    >>> hinf, mrac = cc.paper_scenario().designs()
    >>> observer = design_velocity_observer(n_lengths=5)
    >>> sampled = noise_aware_mrac(hinf, observer)
    >>> bool(sampled.adaptation_time >= 2.0 / observer.slowest_rate()), sampled.check().passed
    (True, True)
    """
    from .mrac import DEFAULT_ADAPTATION_TIME, design_mrac
    from .scheduled_mrac import design_scheduled_mrac

    if not isinstance(observer, VelocityObserver):
        raise TypeError(f"observer must be a VelocityObserver (design_velocity_observer), "
                        f"got {type(observer).__name__}")
    for name, v in (("noise_margin", noise_margin), ("observer_ratio", observer_ratio)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r} is invalid: it must be finite and > 0")
    tau = max(DEFAULT_ADAPTATION_TIME, float(observer_ratio) / observer.slowest_rate())
    if isinstance(design, LpvDesign):
        mrac = design_scheduled_mrac(design, crane, adaptation_time=tau)
        floor = float(noise_margin) * adaptive_error_noise(mrac, observer)
        if mrac.dead_zone < floor:
            mrac = design_scheduled_mrac(design, crane, adaptation_time=tau, dead_zone=floor)
        return mrac
    return design_mrac(design, crane, adaptation_time=tau)


# ---------------------------------------------------------------------------------------------
# the discrete controller
# ---------------------------------------------------------------------------------------------


def _plant(scenario) -> ct.InterconnectedSystem:
    blocks = [jib_crane(scenario.crane, friction=scenario.friction, name="crane", v_band=scenario.v_band,
                        v_smooth=scenario.v_smooth),
              reference_generator(scenario.position_reference, scenario.rope),
              # last: its integral state (with integral action) follows the crane's, as in pack_held_plant
              hoist_servo(scenario.nominal_crane, omega=scenario.hoist_omega, zeta=scenario.hoist_zeta,
                          omega_i=scenario.hoist_omega_i)]
    return ct.interconnect(blocks, inplist=["crane.I_t"], inputs=["I_t"], outlist=list(_PLANT_OUTPUTS),
                           outputs=list(_PLANT_OUTPUTS), name="sampled_plant", warn_duplicate=False)


class _Controller:
    """The discrete controller: gain, reference model (exact ZOH) and σ-modified adaptive law (dead zone)."""

    def __init__(self, method: str, design: Any, mrac: Any, crane, Ts: float) -> None:
        self.method = method
        self.p = crane
        self.Ts = Ts
        self.k_tj = float(crane.k_tj)
        if method == "scheduled":
            if not isinstance(mrac, ScheduledMracDesign) or not isinstance(design, LpvDesign):
                raise TypeError("method 'scheduled' needs an LpvDesign and a ScheduledMracDesign")
            lo, hi = design.l_range
            self.K = lambda l: design.K(min(max(l, lo), hi))[0]
            self.P = lambda l: mrac.P(min(max(l, lo), hi))
            self.dead_zone, self.sigma_zone = mrac.dead_zone, mrac.sigma_zone
        elif method == "proposed":
            if mrac is None or isinstance(mrac, ScheduledMracDesign) or isinstance(design, LpvDesign):
                raise TypeError("method 'proposed' needs a constant-gain design (HinfDesign) and its MracDesign")
            K = np.asarray(design.K, dtype=float).reshape(5)
            P = np.asarray(mrac.P, dtype=float)
            self.K = lambda l: K
            self.P = lambda l: P
            self.dead_zone, self.sigma_zone = 0.0, 0.0
        else:
            raise ValueError(f"method = {method!r} is invalid: 'proposed' or 'scheduled'")
        # the position the servo integrator integrates, xi - w l gamma (w = 1: the load, eq. (10); 0: the trolley)
        self.tracked = design.tracked if hasattr(design, "tracked") else "load"
        self.swing_weight = tracked_swing_weight(self.tracked)
        self.g = np.diag(np.asarray(mrac.Gamma, dtype=float)).copy()
        self.sigma, self.f_cv = float(mrac.sigma), float(mrac.f_cv)
        self._ref_l, self._ref_F = math.nan, np.eye(6)

    def phi(self, x_s: np.ndarray) -> np.ndarray:
        return np.array(eq.basis_functions(self.f_cv, self.k_tj, x_s[4], x_s[2]))

    def current(self, x_s: np.ndarray, W: np.ndarray, l: float) -> float:
        return float(self.K(l) @ x_s) - float(W @ self.phi(x_s))

    def adapt(self, x_s: np.ndarray, x_r: np.ndarray, W: np.ndarray, l: float) -> np.ndarray:
        """The weights one sample later: the gradient term explicit in ``e_t``, the leakage implicit."""
        e = x_r - x_s
        P = self.P(l)
        mu = eq.dead_zone_weight(float(e @ P @ e), self.dead_zone) if self.dead_zone > 0 else 1.0
        B = servo_matrices(self.p, l)[1][:, 0]
        s = float(e @ P @ B)
        leak = mu * self.sigma + (1.0 - mu) * self.sigma_zone
        return (W - self.Ts * mu * self.g * self.phi(x_s) * s) / (1.0 + self.Ts * leak)

    def reference_step(self, x_r: np.ndarray, r: float, l: float) -> np.ndarray:
        """Exact ZOH step of ``x_r' = A_rm(l) x_r + e5 r`` with ``l`` and ``r`` held over the sample.

        The transition is recomputed when the rope has moved (:func:`~crane_control.equations.rope_schedule_moved`).
        """
        if eq.rope_schedule_moved(l, self._ref_l):  # one expm per part-per-million of rope length
            A_s, B_s, _, _ = servo_matrices(self.p, l, self.tracked)
            aug = np.zeros((6, 6))
            aug[:5, :5] = A_s + np.outer(B_s[:, 0], self.K(l))
            aug[4, 5] = 1.0
            self._ref_l, self._ref_F = l, sla.expm(aug * self.Ts)
        F = self._ref_F
        return F[:5, :5] @ x_r + F[:5, 5] * r


class _VelocityEstimate:
    """The controller's positions and velocities from the encoder readings, by one of :data:`VELOCITY_ESTIMATES`.

    ``"exact"``: the quantised positions and the plant's own velocities;
    ``"difference"``: backward differences of the readings through a
    first-order low-pass of time constant ``tau_v``; ``"observer"``: the
    filtered estimate of a :class:`VelocityObserver` (corrected by each
    reading, predicted with the applied current to the next sample).
    """

    def __init__(self, kind: str, Ts: float, tau_v: float, observer: VelocityObserver | None) -> None:
        self.kind = kind
        self.Ts = Ts
        self.a_v = Ts / (tau_v + Ts) if tau_v > 0 else 1.0
        self.observer = observer
        self.prev: np.ndarray | None = None
        self.v = np.zeros(2)
        self.z: np.ndarray | None = None  # the observer's prediction ẑ_k|k-1
        self.zf: np.ndarray | None = None  # its filtered estimate ẑ_k|k

    def read(self, q: np.ndarray, y: np.ndarray, l: float) -> tuple[np.ndarray, np.ndarray]:
        """``(positions, velocities)`` at a sample from the readings ``q`` (``y``: the plant's outputs)."""
        if self.kind == "exact":
            return q, np.array([float(y[3]), float(y[4])])
        if self.kind == "difference":
            if self.prev is not None:
                self.v = self.v + self.a_v * ((q - self.prev) / self.Ts - self.v)
            self.prev = q
            return q, self.v
        if self.z is None:  # at rest at the first reading
            self.z = np.array([q[0], q[1], 0.0, 0.0, 0.0])
        self.zf = self.observer.correct(self.z, q, l)
        return self.zf[:2], self.zf[2:4]

    def advance(self, I_t: float, l: float, l_dot: float) -> None:
        """Carry the estimate to the next sample under the held current ``I_t`` (the rope at rate ``l_dot``)."""
        if self.kind == "observer":
            self.z = self.observer.predict(self.zf, I_t, l, l_dot)


@functools.lru_cache(maxsize=32)
def _default_observer(crane: CraneParameters, l_range: tuple[float, float], Ts: float,
                      resolution: tuple[float, float]) -> VelocityObserver:
    """:func:`design_velocity_observer` remembered by its (immutable) arguments: a campaign designs it once."""
    return design_velocity_observer(crane, l_range, Ts, resolution)


def sampled_designs(scenario: Scenario | None = None, method: str = "scheduled", design: Any = None, mrac: Any = None,
                    *, Ts: float = 1e-3, counts: Counts = 4096, velocity: str = "observer",
                    observer: VelocityObserver | None = None, adaptation: str = "noise-aware"):
    """The designs :func:`simulate_sampled` runs with these options: ``(MethodSetup, observer or None)``.

    The gain and MRAC default as in :func:`simulate_sampled` (for the
    observer and ``adaptation="noise-aware"``, :func:`noise_aware_mrac`), and
    the observer is the given one or the default for the encoders.  Both are
    remembered, so calling this once before a campaign's workers start
    designs them once (a forked worker inherits them).

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.sampled import sampled_designs
    >>> setup, observer = sampled_designs(cc.paper_scenario(), "proposed")
    >>> type(setup.mrac).__name__, observer.Ts
    ('MracDesign', 0.001)
    >>> bool(setup.mrac.adaptation_time > cc.paper_scenario().designs()[1].adaptation_time)  # slower than 10 ms
    True
    """
    scenario = paper_scenario() if scenario is None else scenario
    if method not in ("proposed", "scheduled"):
        raise ValueError(f"method = {method!r} is invalid: 'proposed' or 'scheduled'")
    if adaptation not in ADAPTATIONS:
        raise ValueError(f"adaptation = {adaptation!r} is invalid: one of {ADAPTATIONS}")
    setup = method_setup(scenario, method, hinf=design, mrac=mrac)
    if velocity != "observer":
        return setup, None
    observer = _sampling_observer(scenario, float(Ts), encoder_resolution(scenario.crane, counts), observer)
    if mrac is None and adaptation == "noise-aware":
        setup = method_setup(scenario, method, hinf=setup.hinf, mrac=_noise_aware_default(setup.hinf, observer, None))
    return setup, observer


def _noise_aware_default(design: Any, observer: VelocityObserver, crane: CraneParameters | None):
    """:func:`noise_aware_mrac`, remembered per design, observer and crane (a campaign sizes it once)."""
    key = (id(design), id(observer), crane)
    hit = _NOISE_AWARE.get(key)
    if hit is not None and hit[0] is design and hit[1] is observer:
        return hit[2]
    mrac = noise_aware_mrac(design, observer, crane=crane)
    if len(_NOISE_AWARE) >= 16:
        _NOISE_AWARE.pop(next(iter(_NOISE_AWARE)))
    _NOISE_AWARE[key] = (design, observer, mrac)  # the objects themselves: an id is reused only once freed
    return mrac


_NOISE_AWARE: dict[tuple, tuple] = {}


def _sampling_observer(scenario, Ts: float, resolution: tuple[float, float],
                       observer: VelocityObserver | None) -> VelocityObserver:
    """The given observer (checked against ``Ts``) or the default one for the scenario's encoders.

    An axis read exactly (resolution 0) gets the measurement noise of a 4096-count encoder, which keeps the
    Kalman filter's measurement covariance positive definite.
    """
    if observer is None:
        default = encoder_resolution(scenario.nominal_crane, 4096)
        res = tuple(r if r > 0 else d for r, d in zip(resolution, default, strict=True))
        return _default_observer(scenario.nominal_crane, tuple(float(v) for v in scenario.l_range), Ts, res)
    if not isinstance(observer, VelocityObserver):
        raise TypeError(f"observer must be a VelocityObserver (design_velocity_observer), "
                        f"got {type(observer).__name__}")
    if not math.isclose(observer.Ts, Ts, rel_tol=1e-12):
        raise ValueError(f"the observer was designed for Ts = {observer.Ts:g} s, the loop samples at {Ts:g} s")
    return observer


def simulate_sampled(scenario: Scenario | None = None, method: str = "scheduled", design: Any = None,
                     mrac: Any = None, *, Ts: float = 1e-3, counts: Counts = 4096, velocity: str = "observer",
                     tau_v: float = 2e-3, observer: VelocityObserver | None = None,
                     adaptation_step: str = "semi-implicit", engine: str = "fast",
                     adaptation: str = "noise-aware", delay: int = 0, noise: Any = None,
                     seed: int = 0, stopping: str | PulseStopping | None = "pulse") -> CraneResponse:
    """Simulate the loop with the controller sampled every ``Ts`` (zero-order hold) and quantised encoders.

    Parameters
    ----------
    scenario : Scenario, optional
        Plant, references, friction law and horizon (default
        :func:`~crane_control.paper_scenario`).
    method : {"scheduled", "proposed"}
    design : HinfDesign or LpvDesign, optional
        The gain (constant or scheduled); default the scenario's, as in
        :func:`~crane_control.simulate` (:func:`~crane_control.methods.method_setup`).
    mrac : MracDesign or ScheduledMracDesign, optional
        Default: with the observer and ``adaptation="noise-aware"``, the MRAC
        around the gain sized for the encoders' noise
        (:func:`noise_aware_mrac`); otherwise the scenario's, or for a given
        scheduled ``design`` the scheduled MRAC around it.  A given ``mrac`` is
        used as it is.
    Ts : float
        Sampling period [s], > 0.
    counts : int, None or (int or None, int or None)
        Encoder counts per revolution (>= 2) of both axes, or ``(trolley,
        swing)`` per axis; None reads an axis exactly.
    velocity : {"observer", "difference", "exact"}
        How the controller gets the velocities (module docstring).
    tau_v : float
        Time constant [s] of the backward difference's low-pass (``velocity="difference"``; 0: none).
    observer : VelocityObserver, optional
        For ``velocity="observer"``; default :func:`design_velocity_observer`
        on the scenario's design crane and ``l_range`` at ``Ts`` for the
        encoders' resolution (an axis read exactly: that of 4096 counts).
    adaptation_step : {"semi-implicit", "explicit"}
        Order of the adaptive law's step (module docstring).
    adaptation : {"noise-aware", "continuous"}
        How the default ``mrac`` is sized (:data:`ADAPTATIONS`): for the
        observer's noise, or the scenario's continuous-time design (its
        adaptation time of 10 ms adapts on the quantisation noise).
    delay : int
        Samples by which the encoders' readings lag the plant (0: read at
        the sample; 1: the positions one sample old, as a sensor read at the
        end of the previous period).  The observer does not know of it.
    noise : None, float or (float, float)
        Standard deviations ``(σ_ξ [m], σ_γ [rad])`` of a white Gaussian
        noise added to the positions before the encoders count them (one
        value for both); None: none.  Drawn once per run from ``seed``, the
        same on both engines.
    seed : int
        Seed of ``noise`` (``numpy.random.default_rng``).
    stopping : {"pulse", None} or PulseStopping
        The terminal mode for precise stopping under stick-slip
        (:mod:`crane_control.stopping`): ``"pulse"`` (default) the rule of
        :func:`~crane_control.stopping.design_pulse_stopping` for the nominal
        crane and the encoders, or a given rule; None: the servo law
        throughout (its integrator breaks a stuck trolley free in a burst).
    engine : {"fast", "python"}
        ``"fast"`` runs the whole loop compiled
        (:func:`~crane_control.kernel.sampled_loop.run_sampled`: the
        controller, and the plant's hold intervals on the fused kernel's
        event-driven integrator); ``"python"`` steps the controller in
        Python and integrates each hold interval with
        :func:`~crane_control.simulate_hybrid` on the ``ct.interconnect``
        plant.  The two give the same samples and switches (pinned by the
        tests to ``|Δx_p| <= 1e-9`` m); the fast engine needs the
        scenario's solver to be ``"RK45"`` or ``"DOP853"``.

    Returns
    -------
    CraneResponse
        Outputs :data:`SAMPLED_OUTPUTS` (the true plant signals, the held
        current ``I_t``, the controller's velocity estimates and weights
        ``Ŵ`` used for that sample's current) at the sample times, ready for
        :func:`~crane_control.metrics.metrics`; ``friction_mode`` at the
        samples (NaN for a regularised friction law, which has no modes);
        ``switch_times`` holds the stick/slip switches inside the
        hold intervals (events of :func:`~crane_control.simulate_hybrid`)
        and those at the samples (the mode decided from the state differs
        from the one the previous interval ended in).  A run that leaves the physical bounds of the
        scenario (:class:`~crane_control.hybrid.StateBounds`) or whose
        controller state stops being finite ends with ``success=False``, a
        ``message`` saying when and why, and NaN after that sample.  ``engine``
        is ``"sampled"`` (the Python path) or ``"sampled_fast"``.

    Raises
    ------
    ValueError
        For a bad ``Ts``, ``counts``, ``velocity``, ``tau_v``,
        ``adaptation_step``, ``engine`` or ``method``, or an observer designed for another ``Ts``.
    TypeError
        For designs that do not fit ``method``.

    Examples
    --------
    A short run of the proposed controller at 100 Hz on 4096-count encoders,
    its velocities from a filtered backward difference:

    >>> import crane_control as cc
    >>> from crane_control.sampled import simulate_sampled
    >>> scenario = cc.paper_scenario(horizon=0.2, n_points=11)
    >>> hinf, mrac = scenario.designs()
    >>> resp = simulate_sampled(scenario, "proposed", hinf, mrac, Ts=0.01, velocity="difference")
    >>> resp.engine, resp.success, resp.outputs.shape
    ('sampled_fast', True, (16, 21))
    >>> resp.output_labels[-6:]
    ['xi_dot_hat', 'gamma_dot_hat', 'W_hat1', 'W_hat2', 'W_hat3', 'stop_mode']

    The scenario's own designs by default, here the scheduled method with a
    finer trolley encoder than the swing's:

    >>> resp = simulate_sampled(scenario, Ts=0.01, counts=(65536, 4096))
    >>> resp.method, type(resp.hinf).__name__, type(resp.mrac).__name__
    ('scheduled', 'LpvDesign', 'ScheduledMracDesign')

    The Python path gives the same run:

    >>> slow = simulate_sampled(scenario, Ts=0.01, counts=(65536, 4096), engine="python")
    >>> x_p = resp.output_labels.index("x_p")
    >>> bool(abs(slow.outputs[x_p] - resp.outputs[x_p]).max() < 1e-9)
    True
    """
    Ts, tau_v = _check_sampling(Ts, tau_v, velocity, adaptation_step)
    if engine not in SAMPLED_ENGINES:
        raise ValueError(f"engine = {engine!r} is invalid: one of {SAMPLED_ENGINES}")
    if adaptation not in ADAPTATIONS:
        raise ValueError(f"adaptation = {adaptation!r} is invalid: one of {ADAPTATIONS}")
    scenario = paper_scenario() if scenario is None else scenario
    if method not in ("proposed", "scheduled"):
        raise ValueError(f"method = {method!r} is invalid: 'proposed' or 'scheduled'")
    setup, observer = sampled_designs(scenario, method, design, mrac, Ts=Ts, counts=counts, velocity=velocity,
                                      observer=observer, adaptation=adaptation)
    n = int(round(float(scenario.timepts[-1]) / Ts))
    delay, noise_k = _measurement_model(delay, noise, seed, n)
    dxi, dgam = encoder_resolution(scenario.crane, counts)
    stop_sp = _stopping_rule(stopping, scenario.nominal_crane, (dxi, dgam), Ts)
    design, mrac = setup.hinf, setup.mrac
    ctrl = _Controller(method, design, mrac, scenario.nominal_crane, Ts)
    semi_implicit = adaptation_step == "semi-implicit"
    title = f"sampled {method}, Ts = {Ts:g} s, counts = {counts}, velocity = {velocity}"
    if engine == "fast":
        return _simulate_sampled_fast(scenario, method, setup, ctrl, Ts, (dxi, dgam), velocity, tau_v, observer,
                                      semi_implicit, title, delay, noise_k, stop_sp)
    return _simulate_sampled_python(scenario, method, setup, ctrl, Ts, (dxi, dgam), velocity, tau_v, observer,
                                    semi_implicit, title, delay, noise_k, stop_sp)


def _simulate_sampled_python(scenario, method: str, setup, ctrl: _Controller, Ts: float,
                             resolution: tuple[float, float], velocity: str, tau_v: float,
                             observer: VelocityObserver | None, semi_implicit: bool, title: str, delay: int,
                             noise_k: np.ndarray, stop_sp: np.ndarray | None) -> CraneResponse:
    """:func:`simulate_sampled` with the controller stepped in Python (``engine="python"``)."""
    dxi, dgam = resolution
    design, mrac = setup.hinf, setup.mrac
    n = int(round(float(scenario.timepts[-1]) / Ts))
    estimate = _VelocityEstimate(velocity, Ts, tau_v, observer)
    stop_ss = new_stopping_state()
    pos, v = np.zeros(2), np.zeros(2)

    plant = _plant(scenario)
    spec = hybrid_spec(plant)
    bounds = StateBounds.from_scenario(scenario)
    x = np.zeros(plant.nstates)
    x[plant.find_state("crane_l")] = scenario.rope.value(0.0)[0]
    trace = _SampledTrace(n, Ts)
    x_e, x_r, W = 0.0, np.zeros(5), np.zeros(3)
    success, message = True, ""
    y = plant.output(0.0, x, [0.0])
    t0 = time.perf_counter()
    for k in range(n + 1):
        t = k * Ts
        xi, gam, l = float(y[0]), float(y[1]), float(y[2])
        j = k - delay if k >= delay else 0
        if j != k:  # the true positions delay samples ago (their trace; the first sample's until then)
            xi, gam = float(trace.rows["xi"][j]), float(trace.rows["gamma"][j])
        q = np.array([encoder_reading(xi + noise_k[k, 0], dxi), encoder_reading(gam + noise_k[k, 1], dgam)])
        active, I_stop = False, 0.0
        if stop_sp is not None:  # the terminal mode (stopping.py) holds the current: the servo stands still
            # the swing estimate of the previous sample times a shaped pair
            active, I_stop = stopping_step(stop_ss, stop_sp, k, float(q[0]), float(y[7]), l, float(y[5]),
                                           float(pos[1]), float(v[1]))
        pos, v = estimate.read(q, y, l)
        x_s = np.array([pos[0], pos[1], v[0], v[1], x_e])
        if semi_implicit and not active:
            W = ctrl.adapt(x_s, x_r, W, l)
        I_t = float(I_stop) if active else ctrl.current(x_s, W, l)
        trace.record(k, y, I_t, v, W, stop_ss[0] if stop_sp is not None else math.nan)
        if k == n:
            trace.close(k)
            break
        if not (math.isfinite(I_t) and np.all(np.isfinite(W)) and np.all(np.isfinite(x_r))):
            success = False
            message = (f"sampled {method}: the controller's state is not finite at t = {t:.6g} s "
                       f"(I_t = {I_t!r} A, W_hat = {W}); run stopped")
            break
        r = float(y[7])
        if not semi_implicit and not active:
            W = ctrl.adapt(x_s, x_r, W, l)
        x_r = ctrl.reference_step(x_r, r, l)
        if not active:
            x_e += Ts * (r - (pos[0] - ctrl.swing_weight * l * math.sin(pos[1])))
        estimate.advance(I_t, l, float(y[5]))  # the rope's rate, measured with its length
        seg = simulate_hybrid(plant, [t, t + Ts], np.array([I_t]), x, method=scenario.method, rtol=scenario.rtol,
                              atol=scenario.atol, max_step=Ts, spec=spec, bounds=bounds)
        if not seg.success:
            trace.nfev += int(seg.nfev or 0)
            success = False
            message = f"sampled {method}: {seg.message}"
            break
        x, y = trace.hold_interval(k, t, seg)
    wall = time.perf_counter() - t0
    return trace.response(
        wall_time=wall, engine="sampled", scenario=scenario, method=method, friction=scenario.friction,
        hinf=design, mrac=mrac, success=success, message=message,
        title=title, sysname="sampled_" + str(method),
    )


def _stopping_rule(stopping: Any, crane: CraneParameters, resolution: tuple[float, float],
                   Ts: float) -> np.ndarray | None:
    """The terminal mode's parameter array for ``stopping`` (:data:`STOPPING_RULES` or a rule), or None."""
    if stopping is None:
        return None
    if isinstance(stopping, PulseStopping):
        return stopping.array(Ts)
    if stopping == "pulse":
        # an axis read exactly has no count to wait for: the rule of a 4096-count encoder there
        default = encoder_resolution(crane, 4096)
        res = tuple(r if r > 0 else d for r, d in zip(resolution, default, strict=True))
        return design_pulse_stopping(crane, res, Ts).array(Ts)
    raise ValueError(f"stopping = {stopping!r} is invalid: 'pulse', None or a PulseStopping")


def _measurement_model(delay: Any, noise: Any, seed: Any, n: int) -> tuple[int, np.ndarray]:
    """``(delay, noise)``: the readings' lag in samples and the noise on each sample's positions, ``(n + 1, 2)``."""
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
        raise ValueError(f"delay = {delay!r} is invalid: a number of samples, an integer >= 0")
    out = np.zeros((n + 1, 2))
    if noise is None:
        return int(delay), out
    why = f"noise = {noise!r} is invalid: None, a standard deviation >= 0, or (sigma_xi [m], sigma_gamma [rad])"
    try:
        sigma = np.asarray(noise, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(why) from None
    if sigma.ndim > 1 or sigma.size not in (1, 2) or not np.all(np.isfinite(sigma)) or np.any(sigma < 0):
        raise ValueError(why)
    sigma = np.broadcast_to(sigma.reshape(-1), (2,))
    out[:] = np.random.default_rng(seed).standard_normal((n + 1, 2)) * sigma
    return int(delay), out


def check_sampling_options(Ts: float = 1e-3, counts: Counts = 4096, velocity: str = "observer", tau_v: float = 2e-3,
                           adaptation_step: str = "semi-implicit", engine: str = "fast",
                           adaptation: str = "noise-aware", delay: int = 0, noise: Any = None, seed: int = 0,
                           stopping: Any = "pulse") -> None:
    """Check options of :func:`simulate_sampled` without running it (a campaign checks them up front).

    Raises
    ------
    ValueError
        The error :func:`simulate_sampled` would raise for the same options.

    Examples
    --------
    >>> from crane_control.sampled import check_sampling_options
    >>> check_sampling_options(Ts=1e-3, counts=(4096, None))
    >>> check_sampling_options(engine="blocks")
    Traceback (most recent call last):
        ...
    ValueError: engine = 'blocks' is invalid: one of ('fast', 'python')
    """
    _check_sampling(Ts, tau_v, velocity, adaptation_step)
    _axis_counts(counts)
    if engine not in SAMPLED_ENGINES:
        raise ValueError(f"engine = {engine!r} is invalid: one of {SAMPLED_ENGINES}")
    if adaptation not in ADAPTATIONS:
        raise ValueError(f"adaptation = {adaptation!r} is invalid: one of {ADAPTATIONS}")
    _measurement_model(delay, noise, seed, 0)
    if not (stopping is None or isinstance(stopping, PulseStopping) or stopping == "pulse"):
        raise ValueError(f"stopping = {stopping!r} is invalid: 'pulse', None or a PulseStopping")


def _check_sampling(Ts: float, tau_v: float, velocity: str, adaptation_step: str) -> tuple[float, float]:
    """``(Ts, tau_v)`` as floats, after checking the sampling options of :func:`simulate_sampled`."""
    Ts = float(Ts)
    if not (math.isfinite(Ts) and Ts > 0):
        raise ValueError(f"Ts = {Ts!r} is invalid: it must be finite and > 0")
    tau_v = float(tau_v)
    if not (math.isfinite(tau_v) and tau_v >= 0):
        raise ValueError(f"tau_v = {tau_v!r} is invalid: it must be finite and >= 0")
    if velocity not in VELOCITY_ESTIMATES:
        raise ValueError(f"velocity = {velocity!r} is invalid: one of {VELOCITY_ESTIMATES}")
    if adaptation_step not in ADAPTATION_STEPS:
        raise ValueError(f"adaptation_step = {adaptation_step!r} is invalid: one of {ADAPTATION_STEPS}")
    return Ts, tau_v


class _SampledTrace:
    """What a sampled run records: outputs and friction mode at each sample, the switches, the evaluations."""

    def __init__(self, n: int, Ts: float) -> None:
        self.rows = {k: np.full(n + 1, np.nan) for k in SAMPLED_OUTPUTS}
        self.plant_row = {k: _PLANT_OUTPUTS.index(k) for k in SAMPLED_OUTPUTS if k in _PLANT_OUTPUTS}
        self.mode = np.full(n + 1, np.nan)
        self.t_axis = np.arange(n + 1) * Ts
        self.switches: list[float] = []
        self.switch_modes: list[int] = []
        self.prev_mode = None
        self.nfev = 0

    def record(self, k: int, y: np.ndarray, I_t: float, v, W: np.ndarray, stop_mode: float) -> None:
        """The plant's outputs at sample ``k``, the current held from it, the estimates, weights and mode."""
        rows = self.rows
        for key, row in self.plant_row.items():
            rows[key][k] = float(y[row])
        rows["I_t"][k] = I_t
        rows["xi_dot_hat"][k], rows["gamma_dot_hat"][k] = v
        rows["W_hat1"][k], rows["W_hat2"][k], rows["W_hat3"][k] = W
        rows["stop_mode"][k] = stop_mode

    def close(self, k: int) -> None:
        """The last sample: its mode is the one the last hold interval ended in."""
        self.mode[k] = self.prev_mode if self.prev_mode is not None else np.nan

    def hold_interval(self, k: int, t: float, seg: CraneResponse) -> tuple[np.ndarray, np.ndarray]:
        """Record the hold interval from sample ``k`` (modes, switches); the plant's state and outputs at its end."""
        self.nfev += int(seg.nfev or 0)
        modes = np.asarray(seg.friction_mode)
        self.mode[k] = modes[0]
        if self.prev_mode is not None and math.isfinite(modes[0]) and modes[0] != self.prev_mode:
            self.switches.append(t)  # decided from the state at the sample (equations.mode_from_state)
            self.switch_modes.append(int(modes[0]))
        self.switches += [float(s) for s in seg.switch_times]
        self.switch_modes += [int(m) for m in seg.switch_modes]
        self.prev_mode = modes[-1]
        return np.asarray(seg.states)[:, -1], np.asarray(seg.outputs)[:, -1]

    def response(self, **provenance: Any) -> CraneResponse:
        """The run as a :class:`~crane_control.CraneResponse` at the sample times."""
        labels = list(SAMPLED_OUTPUTS)
        rows = self.rows
        return CraneResponse(
            self.t_axis, np.array([rows[k] for k in labels]), output_labels=labels, friction_mode=self.mode,
            switch_times=self.switches, switch_modes=self.switch_modes, nfev=self.nfev,
            l_bounds=(float(np.nanmin(rows["l"])), float(np.nanmax(rows["l"]))), **provenance,
        )


def _controller_arrays(method: str, setup, ctrl: _Controller) -> dict[str, Any]:
    """The controller of :class:`_Controller` as the flat arrays of the compiled loop (``run_sampled``)."""
    from .blocks import ScheduledGain
    from .kernel.packing import pack_schedule

    mrac = setup.mrac
    p = ctrl.p
    C = np.zeros(12)
    C[0], C[1], C[2] = ctrl.sigma, ctrl.sigma_zone, ctrl.dead_zone
    C[3], C[4] = ctrl.f_cv, ctrl.k_tj
    C[5] = eq.servo_input_gain(eq.pack_parameters(p))  # b0 of B_s(l) = b0 [0, 0, 1, 1/l, 0], nominal crane
    C[6:9] = ctrl.g
    C[11] = ctrl.swing_weight
    K, P = np.zeros(5), np.zeros((5, 5))
    GX, GY, GP = np.zeros((1, 5, 5)), np.zeros((1, 5)), np.zeros(1)
    PX, PP = np.zeros((1, 5, 5)), np.zeros(1)
    if method == "scheduled":
        GX, GY, GP, (C[9], C[10]) = pack_schedule(setup.gain)
        # P(l) = X(l)^-1 of the design the MRAC was built around (method_setup: the same LpvDesign)
        schedule = setup.gain if mrac.lpv is setup.hinf else ScheduledGain.from_design(mrac.lpv)
        PX, _, PP, _ = pack_schedule(schedule)
    else:
        K = np.array(ctrl.K(0.0), dtype=float, copy=True)
        P = np.array(ctrl.P(0.0), dtype=float, copy=True)
    return {"K": K, "GX": GX, "GY": GY, "GP": GP, "PX": PX, "PP": PP, "P": P, "C": C,
            "Pn": eq.pack_parameters(p)}


def _simulate_sampled_fast(scenario, method: str, setup, ctrl: _Controller, Ts: float,
                           resolution: tuple[float, float], velocity: str, tau_v: float,
                           observer: VelocityObserver | None, semi_implicit: bool, title: str, delay: int,
                           noise_k: np.ndarray, stop_sp: np.ndarray | None) -> CraneResponse:
    """:func:`simulate_sampled` on the compiled loop (``engine="fast"``)."""
    from .kernel import ERROR_MESSAGES, SOLVERS, default_max_steps, sampled_loop
    from .kernel.loop import model_outputs
    from .kernel.packing import S_IHOLD, pack_held_plant
    from .kernel.rk import new_work, tableau

    solver = scenario.method
    if solver not in SOLVERS:
        raise ValueError(f"engine 'fast' integrates with {sorted(SOLVERS)}; the scenario's solver is "
                         f"{solver!r} (use engine='python')")
    plant = pack_held_plant(scenario)
    args = plant.args()
    n = int(round(float(scenario.timepts[-1]) / Ts))
    st = sampled_loop.new_sampled_state(plant.nstates, n, plant.noutputs)
    x, y = st["x"], st["y"]
    x[2] = scenario.rope.value(0.0)[0]
    plant.S[S_IHOLD] = 0.0
    if not model_outputs(0.0, x, eq.MODE_STICK, args, y):
        raise ValueError(f"the rope length at t = 0 is {x[2]!r} m: the model needs l > 0")
    c = _controller_arrays(method, setup, ctrl)
    if velocity == "observer":
        lengths, Phi, Gam, M = observer.lengths, observer.Phi, observer.Gam, observer.M
    else:
        lengths, Phi, Gam, M = np.array([1.0, 2.0]), np.zeros((2, 5, 5)), np.zeros((2, 5, 2)), np.zeros((2, 5, 2))
    a_v = Ts / (tau_v + Ts) if tau_v > 0 else 1.0
    exact = plant.friction == eq.FRICTION_EXACT
    xi_max = float(StateBounds.from_scenario(scenario).xi_max)
    tab = tableau(solver)
    work = new_work(plant.nstates)
    max_steps = default_max_steps(Ts, Ts)
    t0 = time.perf_counter()
    k = 0
    while True:
        code, k = sampled_loop.run_sampled(
            k, n, Ts, args, tab, work, scenario.rtol, scenario.atol, xi_max, max_steps, exact, plant.f_s,
            sampled_loop.METHOD_CODES[method], sampled_loop.VELOCITY_CODES[velocity], semi_implicit,
            c["K"], c["GX"], c["GY"], c["GP"], c["PX"], c["PP"], c["P"], c["C"], c["Pn"], a_v,
            np.ascontiguousarray(lengths), np.ascontiguousarray(Phi), np.ascontiguousarray(Gam),
            np.ascontiguousarray(M), float(resolution[0]), float(resolution[1]), delay, noise_k,
            stop_sp is not None, stop_sp if stop_sp is not None else np.zeros(15), st["ss"], st["cs"], x,
            st["f"], y,
            st["rows"], st["mode"], st["sw_t"], st["sw_m"], st["seg_t"], st["seg_m"], st["T2"], st["X2"],
            st["modes2"], st["ist"], st["fst"], st["W58"], st["F"], st["expm"], st["xs"], st["info"],
            st["scratch"])
        if code != sampled_loop.SAMPLED_PAUSED:
            break
        st["sw_t"] = np.concatenate([st["sw_t"], np.zeros(st["sw_t"].size)])
        st["sw_m"] = np.concatenate([st["sw_m"], np.zeros(st["sw_m"].size, dtype=np.int64)])
    wall = time.perf_counter() - t0
    success, message = True, ""
    cs = st["cs"]
    if code == sampled_loop.SAMPLED_CONTROLLER_NONFINITE:
        success = False
        W = cs[sampled_loop.C_W:sampled_loop.C_W + 3]
        message = (f"sampled {method}: the controller's state is not finite at t = {k * Ts:.6g} s "
                   f"(I_t = {float(cs[sampled_loop.C_IT])!r} A, W_hat = {W}); run stopped")
    elif code == sampled_loop.SAMPLED_PLANT_FAILED:
        success = False
        why = ERROR_MESSAGES.get(int(st["info"][2]), f"error {int(st['info'][2])}")
        message = (f"sampled {method}: run stopped in the hold interval from t = {k * Ts:.6g} s: {why} "
                   f"(xi = {x[0]:.4g} m, gamma = {x[1]:.4g} rad, l = {x[2]:.4g} m)")
    nsw = int(st["info"][0])
    rows = st["rows"]
    labels = list(SAMPLED_OUTPUTS)
    l_row = rows[labels.index("l")]
    return CraneResponse(
        np.arange(n + 1) * Ts, rows, output_labels=labels, friction_mode=st["mode"],
        switch_times=st["sw_t"][:nsw].copy(), switch_modes=st["sw_m"][:nsw].astype(int).tolist(),
        nfev=int(st["info"][1]), l_bounds=(float(np.nanmin(l_row)), float(np.nanmax(l_row))),
        wall_time=wall, engine="sampled_fast", scenario=scenario, method=method, friction=scenario.friction,
        hinf=setup.hinf, mrac=setup.mrac, success=success, message=message, title=title,
        sysname="sampled_" + str(method),
    )
