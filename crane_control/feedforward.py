"""Two-degree-of-freedom reference feedforward: a model-consistent nominal trajectory.

Without feedforward the reference enters the servo loop only through the
integrator ``x_e' = r - x_p`` (eq. (10)), so the load lags it.  This module
builds a nominal trajectory ``(x_s*(t), u*(t))`` that the crane's equations
of motion admit, along which the load follows a smoothed reference exactly,
and the control law

    u = u* + K(l) (x_s - x_s*)        (package sign convention, eq. (14))

written as ``I_t = K(l) x_s + u_ff`` with ``u_ff = u* - K(l) x_s*``, so that
the gain block stays as it is (:func:`reference_feedforward`, the block
``nominal`` of ``closed_loop(..., feedforward=...)``).

Notes
-----
The load position is a flat output of the first two rows of the equations
of motion (``docs/model.md``), linearised in the swing angle but exact in
the prescribed rope length ``l(t)``:
``(m_j - m_p) ξ'' + m_p x_p'' = k_tj u - F_n``, ``x_p'' = (g - l'') γ``, so

    γ* = x_p*'' / (g - l''),   ξ* = x_p* + l γ*,   u* = (m_j x_p*'' + (m_j - m_p) (l γ*)'') / k_tj

(:func:`nominal_point`; at ``l' = l'' = 0`` the frozen-l model (9)).  ``u*``
needs four derivatives of ``x_p*``, so the load follows ``x_p* = r_s``, the
reference (eq. (29), only C² at ``t = 0``) through the critically damped
prefilter ``(ω/(s + ω))⁴`` (:func:`reference_filter_rhs`), and the rope's
derivatives come from :func:`rope_derivatives`.  Friction is left out of
``u*`` by default (block parameters ``nominal_f_c``, ``nominal_f_v``): the
design treats it as the matched disturbance the loop rejects.  With MRAC the
nominal replaces the reference model of eq. (21), ``x_r = x_s*``; the error
dynamics are those of Theorem 2, so the certificate of
:class:`~crane_control.scheduled_mrac.ScheduledMracCertificate` holds
unchanged.  The derivation (why the integrator does not wind up, the
prefilter's delay ``4 r_f/ω``) and the measured runs are in
``docs/implementation.md``.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np
from scipy.integrate import solve_ivp

from . import equations as eq
from ._params import BlockParams
from ._validation import crane_parameters, positive_real
from .blocks import REFMODEL_SIGNALS, ScheduledGain
from .equations import nominal_friction_current
from .gains import ServoGain
from .linear import check_tracked
from .parameters import CraneParameters
from .references import RopeProfile, TransferReference

__all__ = [
    "reference_feedforward",
    "check_feedforward",
    "FEEDFORWARD_OPTIONS",
    "nominal_point",
    "nominal_trajectory",
    "NominalTrajectory",
    "rope_derivatives",
    "reference_filter_rhs",
    "default_filter_bandwidth",
    "FEEDFORWARD_STATES",
    "FEEDFORWARD_PREFIX",
    "FILTER_BANDWIDTH_FACTOR",
    "nominal_friction_current",
    "nominal_settings",
    "transfer_peaks",
    "plan_transfer",
    "DEFAULT_PLAN_MARGIN",
    "DEFAULT_SWING_LIMIT",
    "DEFAULT_PLAN_GRID",
    "DEFAULT_CURRENT_LIMIT",
    "default_current_limit",
    "nominal_peak_current",
    "drive_limited_bandwidth",
    "resolve_feedforward",
]

#: Prefix of the feedforward block's parameters.
FEEDFORWARD_PREFIX = "nominal_"
#: States of the feedforward block: the prefilter ``r_s`` to ``r_s'''`` and the nominal integrator ``x_e*``.
FEEDFORWARD_STATES = ("r_s", "r_s_dot", "r_s_ddot", "r_s_dddot", "x_e_star")
#: Default prefilter bandwidth in units of the fastest pendulum frequency ``sqrt(g / l_min)``.
FILTER_BANDWIDTH_FACTOR = 1.0
#: Default velocity scale [m/s] of the optional nominal Coulomb term ``f_c tanh(ξ'*/v)``.
DEFAULT_NOMINAL_V_BAND = 1e-2


def default_filter_bandwidth(crane: CraneParameters | None = None, l_range=(0.1, 0.7)) -> float:
    """Default prefilter bandwidth ω [rad/s]: ``FILTER_BANDWIDTH_FACTOR · sqrt(g / l_min)``.

    Scaled by the fastest swing mode of the design range, so that a crane of
    tens of metres gets a proportionally slower nominal transfer.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.feedforward import default_filter_bandwidth
    >>> round(default_filter_bandwidth(), 3)                 # sqrt(g / 0.1 m) [rad/s]
    9.905
    >>> round(default_filter_bandwidth(None, (1.0, 7.0)), 3)
    3.132
    """
    p = crane_parameters(crane, "crane")
    lo = float(l_range[0])
    if not (math.isfinite(lo) and lo > 0):
        raise ValueError(f"l_range = {tuple(l_range)!r}: l_min must be finite and > 0 [m]")
    return FILTER_BANDWIDTH_FACTOR * math.sqrt(p.g / lo)


def reference_filter_rhs(omega: float, z, r: float) -> np.ndarray:
    """Right-hand side of the prefilter ``(ω/(s+ω))⁴`` in the states ``z = [r_s, r_s', r_s'', r_s''']``.

    Returns ``[r_s', r_s'', r_s''', r_s⁽⁴⁾]``; the last entry is the fourth
    derivative the nominal current needs.

    Examples
    --------
    >>> from crane_control.feedforward import reference_filter_rhs
    >>> reference_filter_rhs(2.0, [0.0, 0.0, 0.0, 0.0], 1.0).tolist()   # r_s⁽⁴⁾ = ω⁴ r at rest
    [0.0, 0.0, 0.0, 16.0]
    >>> reference_filter_rhs(2.0, [1.0, 0.0, 0.0, 0.0], 1.0).tolist()   # settled on r
    [0.0, 0.0, 0.0, 0.0]
    """
    z0, z1, z2, z3 = (float(v) for v in z)
    return np.array([z1, z2, z3, eq.prefilter_fourth_derivative(float(omega), z0, z1, z2, z3, float(r))])


def rope_derivatives(rope: RopeProfile, t: float) -> tuple[float, float, float, float, float]:
    """``(l, l', l'', l''', l⁽⁴⁾)`` of the cycloidal rope profile at time ``t``.

    Notes
    -----
    ``l = l_0 + Δ(τ - sin(2πτ)/(2π))``, ``τ = (t - t_0)/T``: inside the ramp
    ``l''' = Δ (2π)² cos(2πτ) / T³`` and ``l⁽⁴⁾ = -Δ (2π)³ sin(2πτ) / T⁴``;
    outside it both are zero (``l'''`` jumps at the ends, see the module notes).

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.feedforward import rope_derivatives
    >>> rope = cc.RopeProfile()
    >>> l, l1, l2, l3, l4 = rope_derivatives(rope, 0.25)
    >>> round(l, 3), round(l3, 3), round(l4, 3)
    (0.595, -1.396, 4.385)
    >>> h = 1e-5
    >>> round((rope.value(0.25 + h)[2] - rope.value(0.25 - h)[2]) / (2 * h), 3)   # the third derivative by differences
    -1.396
    """
    if not isinstance(rope, RopeProfile):
        raise TypeError(f"rope must be a RopeProfile, got {type(rope).__name__}")
    l, ld, ldd = rope.value(t)
    return (l, ld, ldd, *eq.rope_profile_jerk(rope.l_start, rope.l_end, rope.t_start, rope.duration, float(t)))


def nominal_point(crane: CraneParameters, xp, rope) -> tuple[np.ndarray, float]:
    """The nominal trolley state and current for given load and rope derivatives.

    Parameters
    ----------
    crane : CraneParameters
        The nominal crane.
    xp : sequence of 5 floats
        ``(x_p, x_p', x_p'', x_p''', x_p⁽⁴⁾)`` of the load's nominal position.
    rope : sequence of 5 floats
        ``(l, l', l'', l''', l⁽⁴⁾)`` of the rope length.

    Returns
    -------
    x : ndarray (4,)
        ``[ξ*, γ*, ξ'*, γ'*]``.
    u : float
        ``u*`` [A], friction-free.

    Notes
    -----
    ``γ = N/D`` with ``N = x_p''``, ``D = g - l''`` (see the module notes);
    ``γ' = N'/D - N D'/D²``, ``γ'' = N''/D - 2N'D'/D² - N D''/D² + 2N D'²/D³``,
    ``ξ = x_p + lγ``, ``ξ' = x_p' + l'γ + lγ'``,
    ``u = (m_j N + (m_j - m_p)(l''γ + 2l'γ' + lγ''))/k_tj``.

    Examples
    --------
    Accelerating the load at 1 m/s² with a fixed rope needs the swing
    ``γ = x_p'' / g`` and the current ``m_j x_p'' / k_tj``:

    >>> import crane_control as cc
    >>> from crane_control.feedforward import nominal_point
    >>> crane = cc.CraneParameters()
    >>> x, u = nominal_point(crane, (0.6, 0.0, 1.0, 0.0, 0.0), (0.4, 0.0, 0.0, 0.0, 0.0))
    >>> round(float(x[1]), 4), round(1 / crane.g, 4)
    (0.1019, 0.1019)
    >>> round(u, 3), round(crane.m_j / crane.k_tj, 3)
    (0.586, 0.586)
    """
    return _nominal(eq.pack_parameters(crane_parameters(crane, "crane")), xp, rope)


def _nominal(P: np.ndarray, xp, rope) -> tuple[np.ndarray, float]:
    """:func:`nominal_point` on a packed crane (:func:`crane_control.equations.nominal_point_sc`), validated."""
    l, l2 = float(rope[0]), float(rope[2])
    if not (math.isfinite(l) and l > 0):
        raise ValueError(f"rope length l = {l!r} m is invalid: it must be finite and > 0")
    if not P[eq.P_G] - l2 > 0:
        raise ValueError(f"rope acceleration l'' = {l2!r} m/s^2 >= g: the load is in free fall, no nominal swing "
                         "exists")
    *x, u = eq.nominal_point_sc(P, *(float(v) for v in xp), *(float(v) for v in rope))
    return np.array(x), float(u)


#: Keys a ``feedforward=`` dict of :func:`~crane_control.simulate` may set: the keywords of
#: :func:`reference_feedforward`, and ``current_limit`` [A] of :func:`drive_limited_bandwidth`.
FEEDFORWARD_OPTIONS = ("omega", "f_c", "f_v", "v_band", "current_limit")

#: Trolley drive current limit [A] of the laboratory crane (:func:`default_current_limit` scales it).
DEFAULT_CURRENT_LIMIT = 3.0


def default_current_limit(crane: CraneParameters | None = None) -> float:
    """Default drive current limit [A]: the laboratory drive's 3 A, scaled to the same trolley acceleration.

    ``I_max = 3 A · (m_j / k_tj) / (m_j / k_tj)_lab``, so that the default
    drive of any crane accelerates its trolley as hard (``k_tj I_max / m_j``)
    as the laboratory drive does; exactly 3 A for the laboratory crane.
    Pass the real drive's limit where it is known.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.feedforward import default_current_limit
    >>> default_current_limit()
    3.0
    >>> heavy = cc.CraneParameters(m_t=2 * cc.CraneParameters().m_t)   # a heavier trolley on the same motor
    >>> default_current_limit(heavy) > default_current_limit()
    True
    """
    p = crane_parameters(crane, "crane")
    lab = CraneParameters()
    return DEFAULT_CURRENT_LIMIT * (float(p.m_j) / float(p.k_tj)) / (float(lab.m_j) / float(lab.k_tj))


def nominal_peak_current(position: Any, omega: float, rope: RopeProfile | None = None,
                         crane: CraneParameters | None = None, *, f_c: float | None = None,
                         f_v: float | None = None, v_band: float = DEFAULT_NOMINAL_V_BAND, horizon: float = 10.0,
                         dt: float = 5e-3) -> float:
    """Peak current [A] of the nominal of a prefiltered reference, with the crane's friction added.

    Parameters
    ----------
    position : PositionReference or any object with ``value(t)``
        The position reference the prefilter ``(ω/(s+ω))⁴`` smooths (eq. (29) by default in a scenario).
    omega : float
        Prefilter bandwidth [rad/s], > 0.
    rope : RopeProfile, optional
        The hoisting the nominal swing follows (default :class:`RopeProfile`).
    crane : CraneParameters, optional
        The nominal crane (default the laboratory crane).
    f_c, f_v : float, optional
        Coulomb [N] and viscous [N s/m] friction added along the nominal
        trolley velocity (default the crane's own): the loop has to supply
        that current too, whether the nominal carries it or the feedback.
    v_band : float
        Velocity scale [m/s] of the Coulomb term's ``tanh``.
    horizon : float
        End [s] of the grid the peak is taken on: ``0, dt, 2 dt, ...`` up to
        the first point at or after ``horizon``.
    dt : float
        Grid step [s], > 0 (a fixed step, so that a longer horizon only adds
        points after the shorter one's).

    Returns
    -------
    float
        ``max |u* + (f_c tanh(ξ'*/v) + f_v ξ'*) / k_tj|`` on the grid.

    Notes
    -----
    The prefilter is linear, so its states on the grid are its exact
    discretisation with the reference interpolated linearly between grid
    points (``scipy.signal.lsim``); ``r_s⁽⁴⁾`` and the nominal are then the
    package's own laws (:func:`~crane_control.equations.prefilter_fourth_derivative`,
    :func:`nominal_point`, :func:`nominal_friction_current`).  A simulation
    integrates the same prefilter with the loop, so its nominal agrees to
    the grid's interpolation error, which falls with the grid step squared:
    on the default grid (5 ms) the peak of eq. (29)'s nominal is
    low by about 4e-4 of its value, and the two grid intervals around the
    largest sample are resolved 50 times finer.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.feedforward import nominal_peak_current
    >>> ref = cc.PositionReference()
    >>> print(f"{nominal_peak_current(ref, 8.0):.2f} A < {nominal_peak_current(ref, 9.905):.2f} A")
    2.77 A < 3.35 A
    """
    import scipy.signal as sig

    p = crane_parameters(crane, "crane")
    rope = rope if rope is not None else RopeProfile()
    if not isinstance(rope, RopeProfile):
        raise TypeError(f"rope must be a RopeProfile, got {type(rope).__name__}")
    if not callable(getattr(position, "value", None)):
        raise TypeError(f"position must have a value(t) method, got {position!r}")
    w = positive_real(omega, "omega [rad/s]")
    end = positive_real(horizon, "horizon [s]")
    step = positive_real(dt, "dt [s]")
    friction = _nominal_friction(p, f_c, f_v, v_band)
    A = np.zeros((4, 4))
    A[0, 1] = A[1, 2] = A[2, 3] = 1.0
    A[3] = [-w**4, -4.0 * w**3, -6.0 * w**2, -4.0 * w]
    filt = (A, np.array([[0.0], [0.0], [0.0], [w**4]]), np.eye(4), np.zeros((4, 1)))
    P = eq.pack_parameters(p)
    T = step * np.arange(max(math.ceil(end / step - 1e-9), 2) + 1)
    r = np.array([position.value(float(t)) for t in T])
    _, _, Z = sig.lsim(filt, r, T, interp=True)
    currents = _nominal_currents(P, w, T, Z, r, rope, friction)
    # the grid's largest sample misses the peak by O(dt^2): resolve the two intervals around it 50 times finer
    k = int(np.argmax(currents))
    a, b = max(k - 1, 0), min(k + 1, T.size - 1)
    fine = np.linspace(T[a], T[b], 101)
    r_fine = np.array([position.value(float(t)) for t in fine])
    _, _, Z_fine = sig.lsim(filt, r_fine, fine - fine[0], X0=Z[a], interp=True)
    return float(max(currents.max(), _nominal_currents(P, w, fine, Z_fine, r_fine, rope, friction).max()))


def _nominal_currents(P: np.ndarray, omega: float, T: np.ndarray, Z: np.ndarray, r: np.ndarray, rope: RopeProfile,
                      friction: tuple[float, float, float]) -> np.ndarray:
    """``|u* + friction current|`` at the prefilter states ``Z`` (one row per time of ``T``)."""
    fc, fv, band = friction
    k_tj = float(P[eq.P_KTJ])
    out = np.empty(T.size)
    for i, t in enumerate(T):
        z0, z1, z2, z3 = (float(v) for v in Z[i])
        load = (z0, z1, z2, z3, eq.prefilter_fourth_derivative(omega, z0, z1, z2, z3, float(r[i])))
        x, u = _nominal(P, load, rope_derivatives(rope, float(t)))
        out[i] = abs(u + nominal_friction_current(float(x[2]), fc, fv, band, k_tj))
    return out


def drive_limited_bandwidth(position: Any, rope: RopeProfile | None = None, crane: CraneParameters | None = None,
                            *, l_range=(0.1, 0.7), current_limit: float | None = None, horizon: float = 10.0,
                            rtol: float = 1e-3) -> float:
    """The prefilter bandwidth of a 2-DOF run: ``sqrt(g/l_min)``, or less where the drive needs it.

    Parameters
    ----------
    position : PositionReference or any object with ``value(t)``
        The prefiltered position reference.
    rope : RopeProfile, optional
        The hoisting (default :class:`RopeProfile`).
    crane : CraneParameters, optional
        The nominal crane (default the laboratory crane); its friction is
        counted (:func:`nominal_peak_current`).
    l_range : (float, float)
        Design range (its lower end sets :func:`default_filter_bandwidth`).
    current_limit : float, optional
        Drive current limit [A] (default :func:`default_current_limit`).
    horizon : float
        Time [s] over which the nominal is evaluated.
    rtol : float
        Relative width of the bisection's final bracket, in (0, 0.1].

    Returns
    -------
    float
        ``ω = default_filter_bandwidth(crane, l_range)`` when its nominal
        current (friction included) stays within ``current_limit``, else the
        largest ``ω`` found whose nominal does (the bracket's feasible end).

    Raises
    ------
    ValueError
        For a limit or ``rtol`` out of range, or a limit that even a
        bandwidth 1000 times below the default exceeds (the friction current
        alone, for instance).

    Notes
    -----
    A slower prefilter stretches the nominal transfer, and its current
    falls with it; the bisection assumes that, as for :func:`plan_transfer`,
    and checks the bandwidth it returns.  The limit is given to the
    nominal whole: the feedback's share of the run's current is measured by
    the run (``metrics(...)["peak_current"]``), not bounded here.  Results
    are cached per distinct argument set (references, ropes and cranes are
    frozen dataclasses), so a campaign evaluates it once per nominal.

    Examples
    --------
    The paper's eq. (29) on the laboratory crane: ``sqrt(g/0.1) = 9.9`` rad/s
    would ask for 3.36 A.

    >>> import crane_control as cc
    >>> from crane_control.feedforward import drive_limited_bandwidth, nominal_peak_current
    >>> w = drive_limited_bandwidth(cc.PositionReference())
    >>> print(f"omega = {w:.2f} rad/s: {nominal_peak_current(cc.PositionReference(), w):.2f} A")
    omega = 8.72 rad/s: 3.00 A
    """
    p = crane_parameters(crane, "crane")
    limit = default_current_limit(p) if current_limit is None else positive_real(current_limit, "current_limit [A]")
    tol = positive_real(rtol, "rtol")
    if tol > 0.1:
        raise ValueError(f"rtol = {rtol!r} is invalid: it must lie in (0, 0.1]")
    rope = rope if rope is not None else RopeProfile()
    key = (position, rope, p, (float(l_range[0]), float(l_range[1])), limit, float(horizon), tol)
    try:
        return _drive_bandwidth_cached(*key)
    except TypeError:  # an unhashable reference of the user's: evaluated every time
        return _drive_bandwidth(*key)


def _drive_bandwidth(position: Any, rope: RopeProfile, p: CraneParameters, l_range: tuple[float, float],
                     limit: float, horizon: float, tol: float) -> float:
    hi = default_filter_bandwidth(p, l_range)

    def feasible(omega: float) -> bool:
        return nominal_peak_current(position, omega, rope, p, horizon=horizon) <= limit

    if feasible(hi):
        return hi
    lo = 0.5 * hi
    while not feasible(lo):
        hi, lo = lo, 0.5 * lo
        if lo < 1e-3 * default_filter_bandwidth(p, l_range):
            raise ValueError(f"drive_limited_bandwidth: the nominal of this reference needs more than "
                             f"current_limit = {limit:g} A even at omega = {lo:g} rad/s; raise the limit or give "
                             "feedforward={'omega': ...}")
    return _bisect_boundary(feasible, lo, hi, tol)


def _bisect_boundary(feasible, good: float, bad: float, rtol: float) -> float:
    """Halve ``[good, bad]`` (either order) until its width is ``rtol`` of its larger end; the feasible end."""
    while abs(bad - good) > rtol * max(abs(good), abs(bad)):
        mid = 0.5 * (good + bad)
        if feasible(mid):
            good = mid
        else:
            bad = mid
    return good


_drive_bandwidth_cached = functools.lru_cache(maxsize=64)(_drive_bandwidth)


def resolve_feedforward(two_dof: dict[str, Any] | None, position: Any, rope: RopeProfile,
                        crane: CraneParameters, l_range, horizon: float) -> dict[str, Any] | None:
    """The :func:`reference_feedforward` keywords of a run, with the prefilter bandwidth made explicit.

    ``two_dof`` is what :func:`check_feedforward` returned.  Without an
    ``omega`` a prefiltered reference gets :func:`drive_limited_bandwidth`
    (with the run's ``current_limit``, if given); a
    :class:`~crane_control.TransferReference` has no prefilter, so nothing
    is added.  ``current_limit`` is consumed here.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.feedforward import resolve_feedforward
    >>> s = cc.paper_scenario()
    >>> ff = resolve_feedforward({}, s.position_reference, s.rope, s.crane, s.l_range, s.horizon)
    >>> round(ff["omega"], 2)
    8.72
    >>> resolve_feedforward({"omega": 8.0, "current_limit": 2.0}, s.position_reference, s.rope, s.crane,
    ...                     s.l_range, s.horizon)
    {'omega': 8.0}
    """
    if two_dof is None:
        return None
    out = dict(two_dof)
    limit = out.pop("current_limit", None)
    if "omega" not in out and not isinstance(position, TransferReference):
        out["omega"] = drive_limited_bandwidth(position, rope, crane, l_range=l_range, current_limit=limit,
                                               horizon=horizon)
    return out
#: Methods whose loop cannot take the reference feedforward (their own ``u_ff``).
_NO_FEEDFORWARD = ("coulomb_ff",)


def check_feedforward(feedforward: Any, method: str) -> dict[str, Any] | None:
    """Normalise the ``feedforward=`` argument of the simulators: None (off) or the block's keywords.

    Parameters
    ----------
    feedforward : None, bool or mapping
        None or False: no feedforward; True: the defaults of
        :func:`reference_feedforward`; a mapping: some of
        :data:`FEEDFORWARD_OPTIONS`.
    method : str
        The loop's method (``"coulomb_ff"`` is refused: it has its own ``u_ff``).

    Raises
    ------
    ValueError
        For an unknown option, a method that cannot take it, or a value of another kind.

    Examples
    --------
    >>> from crane_control.feedforward import check_feedforward
    >>> check_feedforward(None, "scheduled") is None, check_feedforward(True, "scheduled")
    (True, {})
    >>> check_feedforward({"omega": 5.0}, "scheduled")
    {'omega': 5.0}
    >>> check_feedforward({"bandwidth": 5.0}, "scheduled")
    Traceback (most recent call last):
        ...
    ValueError: feedforward has unknown option(s) ['bandwidth']; valid: ['omega', 'f_c', ..., 'current_limit']
    """
    if feedforward is None or feedforward is False:
        return None
    if method in _NO_FEEDFORWARD:
        raise ValueError(f"feedforward is not available for method {method!r} (it has its own u_ff); use it with "
                         "a state-feedback method such as 'scheduled_hinf' or 'scheduled'")
    if feedforward is True:
        return {}
    if isinstance(feedforward, Mapping):
        unknown = sorted(set(feedforward) - set(FEEDFORWARD_OPTIONS))
        if unknown:
            raise ValueError(f"feedforward has unknown option(s) {unknown}; valid: {list(FEEDFORWARD_OPTIONS)}")
        return dict(feedforward)
    raise ValueError(f"feedforward = {feedforward!r} is invalid: give None/False (off), True (defaults) or a dict "
                     f"of {list(FEEDFORWARD_OPTIONS)}")


def nominal_settings(omega: float, f_c: float, f_v: float, v_band: float,
                     name: str = "nominal") -> tuple[float, float, float, float]:
    """The feedforward's ``(omega, f_c, f_v, v_band)`` validated: ``omega``, ``v_band`` > 0, the friction >= 0.

    The one check of :func:`reference_feedforward`'s block parameters and of the fast kernel's packing.

    Examples
    --------
    >>> from crane_control.feedforward import nominal_settings
    >>> nominal_settings(9.9, 0.0, 0.0, 1e-2)
    (9.9, 0.0, 0.0, 0.01)
    >>> nominal_settings(-1.0, 0.0, 0.0, 1e-2)
    Traceback (most recent call last):
        ...
    ValueError: nominal: nominal_omega [rad/s] = -1.0 is invalid: it must be finite and > 0
    """
    return (positive_real(omega, f"{name}: nominal_omega [rad/s]"),
            positive_real(f_c, f"{name}: nominal_f_c [N]", allow_zero=True),
            positive_real(f_v, f"{name}: nominal_f_v [N s/m]", allow_zero=True),
            positive_real(v_band, f"{name}: nominal_v_band [m/s]"))


def _gain_at(gain: Any):
    if isinstance(gain, ScheduledGain):
        return gain.K
    if isinstance(gain, ServoGain):
        return gain.K_at
    raise TypeError(f"gain must be a ServoGain or ScheduledGain (package convention u = K x_s), got "
                    f"{type(gain).__name__}")


def reference_feedforward(
    gain: Any,
    crane: CraneParameters | None = None,
    rope: RopeProfile | None = None,
    omega: float | None = None,
    *,
    f_c: float = 0.0,
    f_v: float = 0.0,
    v_band: float = DEFAULT_NOMINAL_V_BAND,
    l_range=(0.1, 0.7),
    name: str = "nominal",
    position: TransferReference | None = None,
    tracked: str = "load",
) -> ct.NonlinearIOSystem:
    """The two-degree-of-freedom feedforward block: nominal trajectory and ``u_ff = u* - K(l) x_s*``.

    Parameters
    ----------
    gain : ServoGain or ScheduledGain
        The feedback of the loop, package convention ``u_rc = K(l) x_s``.
    crane : CraneParameters, optional
        The nominal crane (default: the default crane).
    rope : RopeProfile, optional
        The hoist reference ``l(t)`` the nominal swing is computed along
        (default :class:`~crane_control.RopeProfile`).
    omega : float, optional
        Prefilter bandwidth [rad/s] (default :func:`default_filter_bandwidth`
        of ``crane`` and ``l_range``).  Block parameter ``nominal_omega``.
    f_c, f_v : float
        Nominal Coulomb [N] and viscous [N s/m] friction added to ``u*`` along
        the nominal velocity (default 0: friction is left to the loop).
        Block parameters ``nominal_f_c``, ``nominal_f_v``.
    v_band : float
        Velocity scale [m/s] of ``tanh(ξ'*/v)`` in the Coulomb term.  Block
        parameter ``nominal_v_band``.
    l_range : (float, float)
        Design range, only for the default ``omega``.
    position : TransferReference, optional
        The position reference the block's input ``r`` carries, when it is a
        :class:`~crane_control.TransferReference`: the nominal load then
        follows it exactly, ``x_p* = r``, with its own four derivatives
        (the transfer is C⁴), instead of the prefiltered ``r_s`` (the
        prefilter exists because eq. (29) is only C²; its states are kept,
        but unused).  Default None: the prefilter.
    tracked : {"load", "trolley"}
        The position the loop's servo integrator tracks
        (:func:`~crane_control.linear.servo_matrices`), and so the nominal
        integrator's: ``x_e*' = r - x_p*`` (the paper's, default) or
        ``x_e*' = r - ξ*``.  The nominal ``(ξ*, γ*, ξ'*, γ'*, u*)`` is the
        same; only the integrator that ``x_s*`` carries follows the loop's.
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        States :data:`FEEDFORWARD_STATES` (all zero at rest); inputs ``r``
        (the position reference) and ``l`` (measured rope length, for
        ``K(l)``); outputs ``u_ff`` [A] (to be added to ``u_rc``),
        ``x_r[0..4]`` (the nominal servo state ``x_s*``: the reference
        trajectory of an adaptive law) and ``u_star`` [A].  Block
        parameters with prefix ``nominal_`` (declared in ``sys.params``);
        another ``nominal_*`` key raises ``KeyError``.

    Raises
    ------
    TypeError
        For a gain that is not a ServoGain or ScheduledGain (a bare array is
        ambiguous about its sign), or a wrong crane/rope type.
    ValueError
        For a non-finite or non-positive ``omega`` or ``v_band``, or negative
        friction coefficients.

    Notes
    -----
    The nominal is :func:`nominal_point` of the prefiltered reference
    (:func:`reference_filter_rhs`) along ``rope`` (:func:`rope_derivatives`);
    ``x_e*' = r - r_s``.  See the module notes for why this does not wind
    up the integrator, and for the MRAC reference model.

    Examples
    --------
    The block on its own, driven by python-control: its nominal trolley position
    follows the filtered reference.

    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> ff = cc.reference_feedforward(cc.lqr_integral_gain())
    >>> ff.input_labels, ff.output_labels[:2], ff.nstates
    (['r', 'l'], ['u_ff', 'x_r[0]'], 5)
    >>> T = np.linspace(0.0, 2.0, 101)
    >>> resp = ct.input_output_response(ff, T, [0.6 * np.ones_like(T), 0.4 * np.ones_like(T)])
    >>> round(float(resp.outputs[1, -1]), 2)                  # xi* [m]
    0.6
    """
    K_at = _gain_at(gain)
    p = crane_parameters(crane, "crane")
    rope = rope if rope is not None else RopeProfile()
    if not isinstance(rope, RopeProfile):
        raise TypeError(f"rope must be a RopeProfile, got {type(rope).__name__}")
    if position is not None and not isinstance(position, TransferReference):
        raise TypeError(f"position must be a TransferReference (or None for the prefilter), got "
                        f"{type(position).__name__}")
    trolley = check_tracked(tracked) == "trolley"
    omega = default_filter_bandwidth(p, l_range) if omega is None else omega
    defaults = {"nominal_omega": omega, "nominal_f_c": f_c, "nominal_f_v": f_v, "nominal_v_band": v_band}

    def parse(values: Mapping[str, Any]) -> tuple[float, float, float, float]:
        return nominal_settings(values["nominal_omega"], values["nominal_f_c"], values["nominal_f_v"],
                                values["nominal_v_band"], name)

    try:
        settings = BlockParams(FEEDFORWARD_PREFIX, defaults, name, parse)
    except ValueError as exc:
        raise ValueError(f"reference_feedforward: {exc}") from None
    k_tj = float(p.k_tj)
    P = eq.pack_parameters(p)

    def load(t, x, u, w):
        # the nominal load x_p* and its four derivatives: the transfer's own, or the prefilter's states
        if position is not None:
            return position.derivatives(float(t))
        dz = reference_filter_rhs(w, x[:4], float(u[0]))
        return (x[0], x[1], x[2], x[3], dz[3])

    def updfcn(t, x, u, params):
        w = settings(params)[0]
        dz = reference_filter_rhs(w, x[:4], float(u[0]))
        if trolley:  # the trolley's nominal xi*, the first entry of the nominal point
            tracked_position = float(_nominal(P, load(t, x, u, w), rope_derivatives(rope, float(t)))[0][0])
        else:
            tracked_position = position.value(float(t)) if position is not None else float(x[0])
        return np.array([dz[0], dz[1], dz[2], dz[3], float(u[0]) - tracked_position])

    def outfcn(t, x, u, params):
        w, fc, fv, band = settings(params)
        xs4, ustar = _nominal(P, load(t, x, u, w), rope_derivatives(rope, float(t)))
        if fc or fv:
            ustar += nominal_friction_current(float(xs4[2]), fc, fv, band, k_tj)
        l = float(u[1])
        if not math.isfinite(l):
            raise ValueError(f"{name}: rope length l = {l!r} is not finite; K(l) needs a real l")
        xs = np.array([xs4[0], xs4[1], xs4[2], xs4[3], float(x[4])])
        uff = ustar - float((K_at(l) @ xs)[0])
        return np.concatenate([[uff], xs, [ustar]])

    sys = ct.nlsys(updfcn, outfcn, name=name, states=list(FEEDFORWARD_STATES), inputs=["r", "l"],
                   outputs=["u_ff"] + list(REFMODEL_SIGNALS) + ["u_star"], params=dict(settings.defaults))
    sys.gain = gain
    sys.crane_params = p
    sys.rope_profile = rope
    sys.position_reference = position
    sys.tracked = tracked
    return sys


@dataclass(frozen=True, eq=False)
class NominalTrajectory:
    """The nominal trajectory of a reference, sampled: ``x_s*(t)``, ``u*(t)`` and the filtered reference.

    Attributes
    ----------
    time : ndarray (n,)
    states : ndarray (5, n)
        ``x_s* = [ξ*, γ*, ξ'*, γ'*, x_e*]``.
    current : ndarray (n,)
        ``u*`` [A] (friction-free).
    load : ndarray (5, n)
        ``x_p*`` and its first four derivatives (the filtered reference).
    rope : ndarray (5, n)
        ``l`` and its first four derivatives.
    reference : ndarray (n,)
        The unfiltered reference ``r``.
    omega : float
        The prefilter bandwidth [rad/s].

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> traj = cc.nominal_trajectory(cc.PositionReference(), timepts=np.linspace(0.0, 2.0, 201), max_step=1e-2)
    >>> traj.time.shape, traj.states.shape, traj.load.shape, traj.rope.shape
    ((201,), (5, 201), (5, 201), (5, 201))
    >>> round(traj.omega, 3)
    9.905
    """

    time: np.ndarray
    states: np.ndarray
    current: np.ndarray
    load: np.ndarray
    rope: np.ndarray
    reference: np.ndarray
    omega: float


def nominal_trajectory(position: Any, rope: RopeProfile | None = None, crane: CraneParameters | None = None,
                       timepts=None, omega: float | None = None, *, l_range=(0.1, 0.7), rtol: float = 1e-10,
                       atol: float = 1e-12, max_step: float = 1e-3) -> NominalTrajectory:
    """The nominal trajectory of :func:`reference_feedforward`, computed offline.

    Parameters
    ----------
    position : PositionReference or any object with ``value(t)``
    rope : RopeProfile, optional
    crane : CraneParameters, optional
    timepts : array_like, optional
        Output times (default 0 to 10 s, 2001 points); must start at 0 and increase.
    omega : float, optional
        Prefilter bandwidth (default :func:`default_filter_bandwidth`).
    l_range, rtol, atol, max_step
        Design range for the default ``omega``; integration settings of the prefilter.

    Returns
    -------
    NominalTrajectory

    Examples
    --------
    The nominal transfer of the paper's reference along the default hoisting:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> traj = cc.nominal_trajectory(cc.PositionReference(), timepts=np.linspace(0.0, 2.0, 201), max_step=1e-2)
    >>> round(float(traj.states[0, -1]), 2)                  # trolley position at 2 s [m]
    0.6
    >>> round(float(np.abs(traj.current).max()), 2)           # peak friction-free current [A]
    1.41
    """
    if not callable(getattr(position, "value", None)):
        raise TypeError(f"position must have a value(t) method, got {position!r}")
    p = crane_parameters(crane, "crane")
    rope = rope if rope is not None else RopeProfile()
    w = default_filter_bandwidth(p, l_range) if omega is None else positive_real(omega, "omega [rad/s]")
    T = np.linspace(0.0, 10.0, 2001) if timepts is None else np.asarray(timepts, dtype=float)
    if T.ndim != 1 or T.size < 2 or T[0] != 0.0 or not np.all(np.diff(T) > 0):
        raise ValueError("timepts must be increasing times starting at 0 s")

    def rhs(t, z):
        dz = reference_filter_rhs(w, z[:4], position.value(t))
        return [dz[0], dz[1], dz[2], dz[3], position.value(t) - z[0]]

    sol = solve_ivp(rhs, (0.0, float(T[-1])), np.zeros(5), t_eval=T, rtol=rtol, atol=atol, max_step=max_step,
                    method="DOP853")
    if not sol.success:
        raise RuntimeError(f"nominal_trajectory: the prefilter integration failed: {sol.message}")
    Z = sol.y
    r = np.array([position.value(t) for t in T])
    load = np.vstack([Z[:4], [reference_filter_rhs(w, Z[:4, i], r[i])[3] for i in range(T.size)]])
    ropes = np.array([rope_derivatives(rope, t) for t in T]).T
    states = np.zeros((5, T.size))
    cur = np.zeros(T.size)
    for i in range(T.size):
        states[:4, i], cur[i] = nominal_point(p, load[:, i], ropes[:, i])
    states[4] = Z[4]
    return NominalTrajectory(T, states, cur, load, ropes, r, w)


#: Default fraction of each limit that a planned transfer's nominal leaves to the feedback (:func:`plan_transfer`).
DEFAULT_PLAN_MARGIN = 0.1
#: Default swing-angle limit of a planned transfer [rad] (11.5°: sin γ = γ within 0.7 %, as the nominal assumes).
DEFAULT_SWING_LIMIT = 0.2
#: Default number of grid points over the transfer on which :func:`transfer_peaks` evaluates the nominal.
DEFAULT_PLAN_GRID = 801


def _transfer_of(reference: Any) -> TransferReference:
    if not isinstance(reference, TransferReference):
        raise TypeError(f"reference must be a TransferReference, got {type(reference).__name__}")
    return reference


def _nominal_friction(p: CraneParameters, f_c: float | None, f_v: float | None,
                      v_band: float) -> tuple[float, float, float]:
    fc = float(p.f_c) if f_c is None else positive_real(f_c, "f_c [N]", allow_zero=True)
    fv = float(p.f_v) if f_v is None else positive_real(f_v, "f_v [N s/m]", allow_zero=True)
    return fc, fv, positive_real(v_band, "v_band [m/s]")


def _nominal_grid(reference: TransferReference, rope: RopeProfile, n_grid: int) -> np.ndarray:
    if isinstance(n_grid, bool) or not isinstance(n_grid, (int, np.integer)) or n_grid < 3:
        raise ValueError(f"n_grid = {n_grid!r} must be an integer >= 3")
    T = np.linspace(reference.t_start, reference.t_end, int(n_grid))
    # l''' jumps at the ends of the hoisting ramp (rope_derivatives), and with it gamma*' and u*: both sides
    nudge = 1e-9 * max(1.0, reference.t_end)
    ends = [t + s * nudge for t in (rope.t_start, rope.t_start + rope.duration) for s in (-1.0, 1.0)]
    inside = [t for t in ends if reference.t_start < t < reference.t_end]
    return np.union1d(T, inside)


def _peaks(p: CraneParameters, reference: TransferReference, rope: RopeProfile, friction: tuple[float, float, float],
           times: np.ndarray) -> tuple[float, float]:
    fc, fv, band = friction
    k_tj = float(p.k_tj)
    peak_u = peak_gamma = 0.0
    for t in times:
        x, u = nominal_point(p, reference.derivatives(t), rope_derivatives(rope, float(t)))
        if fc or fv:
            u += nominal_friction_current(float(x[2]), fc, fv, band, k_tj)
        peak_u, peak_gamma = max(peak_u, abs(u)), max(peak_gamma, abs(float(x[1])))
    return peak_u, peak_gamma


def transfer_peaks(reference: TransferReference, *, crane: CraneParameters | None = None,
                   rope: RopeProfile | None = None, f_c: float | None = None, f_v: float | None = None,
                   v_band: float = DEFAULT_NOMINAL_V_BAND, n_grid: int = DEFAULT_PLAN_GRID) -> tuple[float, float]:
    """Peak nominal current ``max |u*|`` [A] and swing ``max |γ*|`` [rad] of a transfer along a rope profile.

    Parameters
    ----------
    reference : TransferReference
        The load's nominal position ``x_p* = r`` (its own four derivatives, no prefilter).
    crane : CraneParameters, optional
        The nominal crane (default the laboratory crane).
    rope : RopeProfile, optional
        The hoisting the transfer runs along, in absolute time (default :class:`RopeProfile`).
    f_c, f_v : float, optional
        Nominal Coulomb [N] and viscous [N s/m] friction added to ``u*``
        (:func:`nominal_friction_current`); default the crane's.
    v_band : float
        Velocity scale [m/s] of the Coulomb term's ``tanh``.
    n_grid : int
        Uniform grid points over ``[t_start, t_end]`` (the rope ramp's ends,
        where ``u*`` jumps with ``l'''``, are added on both sides).

    Returns
    -------
    (float, float)
        ``max |u*|`` and ``max |γ*|`` on the grid; outside the transfer both
        are zero.  Where the rope ramp ends inside the transfer ``u*`` has an
        impulse (see :func:`plan_transfer`); the peak is that of the bounded part.

    Notes
    -----
    The nominal is the flat-output one of the module notes
    (:func:`nominal_point`): ``γ* = x_p*'' / (g - l'')``,
    ``ξ* = x_p* + l γ*``, ``u* = (m_j x_p*'' + (m_j - m_p)(l γ*)'')/k_tj``
    plus the friction current along ``ξ'*``.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.feedforward import transfer_peaks
    >>> current, swing = transfer_peaks(cc.TransferReference(0.6, 2.0))
    >>> print(f"{current:.2f} A, {swing:.3f} rad")
    2.08 A, 0.152 rad
    """
    ref = _transfer_of(reference)
    p = crane_parameters(crane, "crane")
    rope = rope if rope is not None else RopeProfile()
    if not isinstance(rope, RopeProfile):
        raise TypeError(f"rope must be a RopeProfile, got {type(rope).__name__}")
    return _peaks(p, ref, rope, _nominal_friction(p, f_c, f_v, v_band), _nominal_grid(ref, rope, n_grid))


def plan_transfer(
    distance: float,
    *,
    crane: CraneParameters | None = None,
    rope: RopeProfile | None = None,
    current_limit: float = 3.0,
    swing_limit: float = DEFAULT_SWING_LIMIT,
    margin: float = DEFAULT_PLAN_MARGIN,
    t_start: float = 0.0,
    f_c: float | None = None,
    f_v: float | None = None,
    v_band: float = DEFAULT_NOMINAL_V_BAND,
    n_grid: int = DEFAULT_PLAN_GRID,
    rtol: float = 1e-4,
) -> TransferReference:
    """The shortest rest-to-rest transfer whose model-consistent nominal respects the drive and the swing limit.

    Parameters
    ----------
    distance : float
        Transfer distance [m], finite and nonzero (negative moves back).
    crane : CraneParameters, optional
        The nominal crane (default the laboratory crane).
    rope : RopeProfile, optional
        The hoisting the transfer runs along, in absolute time (default :class:`RopeProfile`).
    current_limit : float
        Trolley drive current limit [A] (default 3 A), > 0.
    swing_limit : float
        Swing-angle limit [rad] of the nominal, in (0, π/2) (default :data:`DEFAULT_SWING_LIMIT`).
    margin : float
        Fraction of each limit left to the feedback, in [0, 1) (default
        :data:`DEFAULT_PLAN_MARGIN`, 10 %): the nominal keeps
        ``|u*| <= (1 - margin) current_limit`` and
        ``|γ*| <= (1 - margin) swing_limit``.
    t_start : float
        Start of the transfer [s], >= 0.
    f_c, f_v, v_band : float, optional
        Nominal friction in ``u*`` (default the crane's ``f_c`` and ``f_v``;
        see :func:`transfer_peaks`).
    n_grid : int
        Grid of :func:`transfer_peaks`.
    rtol : float
        Relative width of the final bisection bracket, in (0, 0.1].

    Returns
    -------
    TransferReference
        The shortest feasible duration found, to ``rtol`` (the bracket's feasible end).

    Raises
    ------
    TypeError
        For a crane, rope or number of the wrong kind.
    ValueError
        For a zero or non-finite distance, a limit or margin out of range,
        or no feasible duration below 10⁴ s.

    Notes
    -----
    The load position is a flat output of the trolley and swing equations
    (module notes): along ``x_p* = D s(τ)`` the nominal is
    ``γ* = x_p*''/(g - l'')``, ``ξ* = x_p* + l γ*`` and
    ``u* = (m_j x_p*'' + (m_j - m_p)(l γ*)'')/k_tj`` (:func:`nominal_point`),
    plus the nominal Coulomb and viscous friction current
    (:func:`nominal_friction_current`), so ``u*`` is the current the
    equations of motion need for the load to follow the transfer exactly.
    Its peaks are evaluated by :func:`transfer_peaks` along the rope profile.

    The duration is found by bisection: a starting guess from the frozen
    rope (``|x_p''| <= 9.372 D/T²``, ``u ≈ m_j x_p''/k_tj``,
    ``γ ≈ x_p''/g``), doubled or halved until it brackets the boundary of
    feasibility, then halved to ``rtol``.  For a fixed rope every
    derivative scales with a power of ``1/T`` and feasibility is monotone
    in ``T``; along a hoisting in absolute time the bisection finds a
    boundary, and the returned duration is checked, not every shorter one.
    The margin leaves the feedback room for what the nominal does not know:
    breakaway above the Coulomb level (``f_s > f_c``), the model's errors.

    The cycloidal rope profile is only C² (its ``l'''`` jumps at the ends of
    the ramp), so where a ramp end falls inside the transfer ``γ*'`` jumps
    and the nominal trolley velocity steps by ``l x_p'' [l'''] / g²``
    (``l'' = 0`` there): ``u*`` then holds an impulse besides the bounded
    part the limits constrain.  A ``UserWarning`` says so, with the step's
    size, when the planned transfer has one.

    Examples
    --------
    A 0.6 m transfer during the default hoisting, 3 A and 0.2 rad (90 % of
    each for the nominal): the swing limit binds.

    >>> import crane_control as cc
    >>> from crane_control.feedforward import plan_transfer, transfer_peaks
    >>> ref = plan_transfer(0.6)
    >>> print(f"T = {ref.duration:.3f} s")
    T = 1.828 s
    >>> current, swing = transfer_peaks(ref)
    >>> print(f"{current:.2f} A <= 2.7 A, {swing:.3f} rad <= 0.18 rad")
    2.04 A <= 2.7 A, 0.180 rad <= 0.18 rad

    It is a scenario's reference on both engines:

    >>> scenario = cc.paper_scenario(position_reference=ref, horizon=3.0, n_points=301)
    >>> resp = cc.simulate(scenario, "conventional")
    >>> resp.success, float(resp.outputs[resp.output_labels.index("r"), -1])
    (True, 0.6)
    >>> plan_transfer(0.0)
    Traceback (most recent call last):
        ...
    ValueError: distance = 0.0 m is invalid: a transfer must move (finite and nonzero)
    """
    if isinstance(distance, bool) or not isinstance(distance, (int, float, np.integer, np.floating)):
        raise TypeError(f"distance must be a real number [m], got {type(distance).__name__} {distance!r}")
    D = float(distance)
    if not math.isfinite(D) or D == 0.0:
        raise ValueError(f"distance = {distance!r} m is invalid: a transfer must move (finite and nonzero)")
    p = crane_parameters(crane, "crane")
    rope = rope if rope is not None else RopeProfile()
    if not isinstance(rope, RopeProfile):
        raise TypeError(f"rope must be a RopeProfile, got {type(rope).__name__}")
    i_max = positive_real(current_limit, "current_limit [A]")
    g_max = positive_real(swing_limit, "swing_limit [rad]")
    if g_max >= 0.5 * math.pi:
        raise ValueError(f"swing_limit = {swing_limit!r} rad is invalid: it must lie in (0, pi/2)")
    share = positive_real(margin, "margin", allow_zero=True)
    if share >= 1.0:
        raise ValueError(f"margin = {margin!r} is invalid: it must lie in [0, 1) (the fraction left to the feedback)")
    rtol = positive_real(rtol, "rtol")
    if rtol > 0.1:
        raise ValueError(f"rtol = {rtol!r} is invalid: it must lie in (0, 0.1]")
    TransferReference(D, 1.0, t_start)  # validates t_start with the reference's own message
    friction = _nominal_friction(p, f_c, f_v, v_band)
    i_cap, g_cap = (1.0 - share) * i_max, (1.0 - share) * g_max

    def feasible(duration: float) -> bool:
        ref = TransferReference(D, duration, t_start)
        current, swing = _peaks(p, ref, rope, friction, _nominal_grid(ref, rope, n_grid))
        return current <= i_cap and swing <= g_cap

    # frozen-rope guess: the peak acceleration 9.372 |D| / T^2 against the tighter of the two limits
    accel = min(i_cap * float(p.k_tj) / float(p.m_j), g_cap * float(p.g))
    hi = math.sqrt(9.372 * abs(D) / accel)
    lo = hi
    longest = 1e4
    if feasible(hi):
        lo = 0.5 * hi
        while feasible(lo):
            hi, lo = lo, 0.5 * lo
            if lo < 1e-6:
                raise ValueError(f"plan_transfer: a {D:g} m transfer is feasible at {hi:g} s and shorter; the limits "
                                 "do not bound the duration")
    else:
        while not feasible(hi):
            lo, hi = hi, 2.0 * hi
            if hi > longest:
                raise ValueError(f"plan_transfer: no transfer of {D:g} m up to {longest:g} s keeps |u*| <= "
                                 f"{i_cap:g} A and |gamma*| <= {g_cap:g} rad along this rope profile")
    planned = TransferReference(D, _bisect_boundary(feasible, hi, lo, rtol), t_start)
    _warn_rope_kinks(p, planned, rope)
    return planned


def _warn_rope_kinks(p: CraneParameters, reference: TransferReference, rope: RopeProfile) -> None:
    # gamma*' = x_p'''/D + x_p'' l'''/D^2 jumps where the cycloid's l''' does, so xi*' = x_p' + l' gamma + l gamma'
    # steps by l x_p'' [l''']/D^2 there (l'' = 0 at the ramp's ends): a current impulse no limit bounds. Said.
    jump = abs(rope.l_end - rope.l_start) * (2.0 * math.pi) ** 2 / rope.duration**3  # |[l''']| at either end
    for t_kink in (rope.t_start, rope.t_start + rope.duration):
        if not reference.t_start < t_kink < reference.t_end:
            continue
        l = rope.value(t_kink)[0]
        step = l * abs(reference.derivatives(t_kink)[2]) * jump / float(p.g) ** 2
        if step > 1e-6:
            warnings.warn(f"plan_transfer: the rope ramp ends at t = {t_kink:g} s inside the transfer "
                          f"[{reference.t_start:g}, {reference.t_end:g}] s, where its l''' jumps: the nominal trolley "
                          f"velocity steps by {step:.2g} m/s there (an impulse of current the limits do not see); "
                          "start the transfer after the hoisting or hoist over a longer time", UserWarning,
                          stacklevel=3)
