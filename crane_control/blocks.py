"""The controller blocks of the crane's closed loop (paper sections 3 and 4).

Every block is a python-control system with named signals, so the closed
loop (:func:`~crane_control.closed_loop`) is assembled by ``ct.interconnect``
from the signal names alone:

=============  ======================================  =======================
block          inputs                                  outputs
=============  ======================================  =======================
crane          I_t, I_h                                xi ... l_dot, x_p, F_n, F_total
servo          r, xi, gamma, xi_dot, gamma_dot, x_p    x_s[0..4]
hinf           x_s[0..4] (and l, scheduled gain)       u_rc
ff             xi_dot, r_dot                           u_ff (Coulomb feedforward)
refmodel       r, l                                    x_r[0..4]
mrac           x_s[0..4], x_r[0..4], l                 u_ad, W_hat[0..2]
current        u_rc, u_ad or u_ff                      I_t = u_rc - u_ad (+ u_ff)
hoist          l, l_dot, l_ref, l_ref_dot, l_ref_ddot  I_h
ref            (time)                                  r, l_ref, l_ref_dot, l_ref_ddot (, r_dot)
=============  ======================================  =======================

Each block reads the block parameters with its own prefix (``servo_``,
``hinf_``, ``refmodel_``, ``mrac_``, ``hoist_``, ``ref_``, ``ff_``; the crane reads
``crane_``) from the one ``params`` dict python-control hands to every block
of an interconnection, declares them with their defaults in ``sys.params``,
raises ``KeyError`` for an unknown key with its own prefix (naming the valid
ones) and ignores the keys of other blocks, a user's blocks included.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np

from . import equations as eq
from ._params import BlockParams
from ._validation import crane_parameters, gamma_diagonal, positive_real
from .gains import servo_gain
from .linear import BASIS_POWERS, check_tracked, tracked_of, tracked_swing_weight
from .mrac import DEFAULT_PROJ_EPS, DEFAULT_SIGMA_E
from .parameters import CraneParameters
from .references import PositionReference, RopeProfile

__all__ = [
    "servo_augmentation",
    "hinf_gain",
    "scheduled_gain",
    "BasisMatrix",
    "ScheduledGain",
    "coulomb_feedforward",
    "DEFAULT_FF_V_BAND",
    "hoist_servo",
    "reference_generator",
    "reference_model",
    "adaptive_law",
    "scheduled_reference_model",
    "scheduled_adaptive_law",
    "current_summer",
    "BASIS_POWERS",
    "SERVO_SIGNALS",
    "REFMODEL_SIGNALS",
    "WEIGHT_SIGNALS",
]

#: Default velocity band [m/s] inside which the feedforward follows the reference direction.
DEFAULT_FF_V_BAND = 1e-3

#: The servo state vector x_s = [xi, gamma, xi_dot, gamma_dot, x_e] as signals.
SERVO_SIGNALS = tuple(f"x_s[{i}]" for i in range(5))
#: The reference-model state x_r as signals.
REFMODEL_SIGNALS = tuple(f"x_r[{i}]" for i in range(5))
#: The adaptive weights Ŵ as signals.
WEIGHT_SIGNALS = tuple(f"W_hat[{i}]" for i in range(3))


def _no_params(prefix: str, name: str) -> BlockParams:
    """The parameter view of a block that reads none: it only refuses keys with its prefix."""
    return BlockParams(prefix, {}, name, lambda values: None)


def servo_augmentation(name: str = "servo", *, tracked: str = "load") -> ct.NonlinearIOSystem:
    """Servo augmentation: the integrator ``x_e' = r - x_p`` (or ``r - xi``) and the servo state vector.

    Parameters
    ----------
    name : str
        System name.
    tracked : {"load", "trolley"}
        The position whose error is integrated: ``"load"`` (default, the
        paper), ``x_e' = r - x_p``, or ``"trolley"``, ``x_e' = r - xi``; the
        servo model of the design (:func:`~crane_control.linear.servo_matrices`).
        The inputs are the same either way (``x_p`` is then unused), so the
        loop is connected alike.

    Returns
    -------
    control.NonlinearIOSystem
        State ``x_e`` [m s]; inputs ``r``, ``xi``, ``gamma``, ``xi_dot``,
        ``gamma_dot``, ``x_p``; outputs ``x_s[0..4] = [xi, gamma, xi_dot,
        gamma_dot, x_e]``.  It reads no block parameters (a ``servo_*`` key
        raises ``KeyError``).

    Notes
    -----
    Section 3.1: ``e = r - y``, ``x_e = int e dt``.  The block integrates the
    error of the true load position ``x_p = xi - l sin(gamma)``; the linear
    design model (10) uses its linearisation ``xi - l gamma``.  With
    ``tracked="trolley"`` it integrates ``r - xi``, which the linear model
    has exactly.

    Examples
    --------
    >>> import control as ct
    >>> import crane_control as cc
    >>> servo = cc.blocks.servo_augmentation()
    >>> servo.input_labels
    ['r', 'xi', 'gamma', 'xi_dot', 'gamma_dot', 'x_p']
    >>> servo.state_labels, servo.output_labels
    (['x_e'], ['x_s[0]', 'x_s[1]', 'x_s[2]', 'x_s[3]', 'x_s[4]'])

    With the static gain it is the servo controller of Theorem 1, from the
    measurements to the current (connected by signal name):

    >>> hinf, _ = cc.paper_scenario().designs()
    >>> ctrl = ct.interconnect([servo, cc.hinf_gain(hinf)], inplist=servo.input_labels,
    ...                        inputs=servo.input_labels, outlist=["u_rc"], outputs=["u_rc"])
    >>> ctrl.ninputs, ctrl.nstates, ctrl.output_labels
    (6, 1, ['u_rc'])

    The trolley integrator ignores the load position:

    >>> trolley = cc.blocks.servo_augmentation(tracked="trolley")
    >>> float(trolley.dynamics(0.0, [0.0], [0.6, 0.5, 0.1, 0.0, 0.0, 0.45])[0])   # r - xi
    0.1
    """
    check = _no_params("servo_", name)
    # the input index of the tracked position: x_p (the paper) or xi
    pos = 5 if check_tracked(tracked) == "load" else 1

    def updfcn(t, x, u, params):
        check(params)
        return np.array([u[0] - u[pos]])

    def outfcn(t, x, u, params):
        return np.array([u[1], u[2], u[3], u[4], x[0]])

    sys = ct.nlsys(updfcn, outfcn, name=name, states=["x_e"],
                   inputs=["r", "xi", "gamma", "xi_dot", "gamma_dot", "x_p"], outputs=list(SERVO_SIGNALS))
    sys.tracked = tracked
    return sys


def hinf_gain(gain: Any, name: str = "hinf") -> ct.StateSpace:
    """Static state feedback ``u_rc = K x_s`` (Theorem 1, eq. (14)) as a ``ct.StateSpace``.

    Parameters
    ----------
    gain : HinfDesign or ServoGain
        The gain in the package's convention ``u_rc = K x_s``: a design
        (``HinfDesign``), ``ServoGain(K)``, or
        ``ServoGain.from_python_control(K)`` for a ``ct.lqr``/``ct.place``
        gain (``u = -K x``).  A bare array is refused (its sign is ambiguous).
    name : str
        System name.

    Returns
    -------
    control.StateSpace
        No states; inputs ``x_s[0..4]``; output ``u_rc`` [A].

    Raises
    ------
    TypeError
        For a bare array, naming the gain convention.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> hinf, _ = cc.paper_scenario().designs()
    >>> K = cc.hinf_gain(hinf)
    >>> K.input_labels, K.output_labels, K.nstates
    (['x_s[0]', 'x_s[1]', 'x_s[2]', 'x_s[3]', 'x_s[4]'], ['u_rc'], 0)

    A ``ct.lqr``/``ct.place`` gain (``u = -K x``) enters through
    :class:`~crane_control.ServoGain`; a bare array is refused:

    >>> gain = cc.ServoGain.from_python_control(np.array([[1.0, 2.0, 3.0, 4.0, 5.0]]))
    >>> cc.hinf_gain(gain).D
    array([[-1., -2., -3., -4., -5.]])
    >>> cc.hinf_gain(np.ones((1, 5)))
    Traceback (most recent call last):
        ...
    TypeError: hinf_gain: a bare array is ambiguous about its sign; ...
    """
    K = servo_gain(gain, "hinf_gain").K
    return ct.ss(np.zeros((0, 0)), np.zeros((0, 5)), np.zeros((1, 0)), np.array(K),
                 inputs=list(SERVO_SIGNALS), outputs=["u_rc"], name=name)


def current_summer(adaptive: bool = True, name: str = "current", feedforward: bool = False
                   ) -> ct.InputOutputSystem:
    """Trolley current ``I_t = u_rc - u_ad`` (eq. (18)); ``I_t = u_rc`` without adaptation.

    Parameters
    ----------
    adaptive : bool
        Whether the adaptive signal ``u_ad`` is subtracted.
    name : str
        System name.
    feedforward : bool
        Whether a feedforward current ``u_ff`` is added (``I_t = u_rc + u_ff``
        without adaptation).

    Returns
    -------
    control.InputOutputSystem
        A ``ct.summing_junction`` with inputs ``u_rc`` (and ``u_ad``, ``u_ff``)
        [A] and output ``I_t`` [A] (positive drives the trolley towards
        positive xi).

    Examples
    --------
    >>> import crane_control as cc
    >>> summer = cc.blocks.current_summer()
    >>> summer.input_labels, summer.output_labels
    (['u_rc', 'u_ad'], ['I_t'])
    >>> summer.output(0.0, [], [1.0, 0.25])  # I_t = u_rc - u_ad
    array([0.75])
    >>> cc.blocks.current_summer(adaptive=False, feedforward=True).input_labels
    ['u_rc', 'u_ff']
    """
    inputs = ["u_rc", "-u_ad"] if adaptive else ["u_rc"]
    if feedforward:
        inputs.append("u_ff")
    return ct.summing_junction(inputs=inputs, output="I_t", name=name)


def hoist_servo(
    crane: CraneParameters | None = None,
    omega: float = 20.0,
    zeta: float = 1.0,
    omega_i: float = 0.0,
    name: str = "hoist",
) -> ct.NonlinearIOSystem:
    """Hoist servo: gravity compensation, acceleration feedforward and PD (or PID) on the rope length.

    ``I_h = (m_l (l_ref'' + k_d e' + k_p e + k_i ∫e) - m_p g) / k_tl`` with
    ``e = l_ref - l``, ``k_p = omega² + 2 zeta omega omega_i``,
    ``k_d = 2 zeta omega + omega_i`` and ``k_i = omega² omega_i``
    (:func:`crane_control.equations.hoist_gains`).

    Parameters
    ----------
    crane : CraneParameters, optional
        Nominal crane parameters the servo is designed with.
    omega : float
        Natural frequency of the rope-length error dynamics [rad/s]
        (default 20 rad/s: ten times faster than the slowest swing mode at
        the longest rope, so the rope follows its profile closely, while the
        hoist current stays near 1 A).  Block parameter ``hoist_omega``.
    zeta : float
        Damping ratio (default 1, no overshoot).  Block parameter ``hoist_zeta``.
    omega_i : float
        Integral action: the third pole ``-omega_i`` [rad/s] of the error
        dynamics.  0 (the default) is the PD servo, without a state; > 0
        gives the servo the state ``e_int = ∫(l_ref - l) dt``, so that a load
        other than the nominal one leaves no rope-length offset.  With the
        state, block parameter ``hoist_omega_i`` (finite, >= 0).
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``l``, ``l_dot``, ``l_ref``, ``l_ref_dot``, ``l_ref_ddot``;
        output ``I_h`` [A]; no states, or ``e_int`` when ``omega_i > 0``.
        Sign of ``I_h``: a positive current pays rope out (it adds
        ``k_tl I_h / m_l`` to ``l''``, row 3 of the equations, lowering the
        load); holding the load at rest needs ``I_h = -m_p g / k_tl < 0``.
        Block parameters ``hoist_omega`` and ``hoist_zeta`` (finite, > 0),
        declared in ``sys.params``.

    Notes
    -----
    The paper controls the rope by "a typical servo controller" (section 2)
    and omits its design.  With ``gamma = 0`` and a held trolley, row 3 of the
    equations gives ``m_l l'' = k_tl I_h + m_p g``, so this law makes the
    rope-length error obey ``e'' + k_d e' + k_p e + k_i ∫e = (m̂_p - m_p) g / m_l``,
    with ``m̂_p`` the nominal load the servo compensates: the PD servo
    leaves the offset ``(m̂_p - m_p) g / (m_l omega²)``, the PID servo none.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> crane = cc.CraneParameters()
    >>> hoist = cc.hoist_servo(crane)
    >>> hoist.input_labels, hoist.output_labels
    (['l', 'l_dot', 'l_ref', 'l_ref_dot', 'l_ref_ddot'], ['I_h'])
    >>> hoist.params
    {'hoist_omega': 20.0, 'hoist_zeta': 1.0}

    On its profile and at rest the servo holds the load against gravity,
    ``I_h = -m_p g / k_tl``, whatever the PD tuning (a block parameter):

    >>> I_h = hoist.output(0.0, [], [0.6, 0.0, 0.6, 0.0, 0.0], params={"hoist_omega": 15.0})
    >>> bool(np.isclose(I_h[0], -crane.m_p * crane.g / crane.k_tl))
    True

    With integral action the servo has a state, the integral of the rope-length error:

    >>> pid = cc.hoist_servo(crane, omega_i=5.0)
    >>> pid.state_labels, pid.params["hoist_omega_i"]
    (['e_int'], 5.0)
    >>> pid.dynamics(0.0, [0.0], [0.59, 0.0, 0.6, 0.0, 0.0])  # e_int' = l_ref - l
    array([0.01])
    """
    P = eq.pack_parameters(crane_parameters(crane, "hoist_servo: crane"))
    integral = _hoist_integral(omega_i)
    defaults = {"hoist_omega": omega, "hoist_zeta": zeta}
    if integral:
        defaults["hoist_omega_i"] = omega_i

    def parse(values):
        for label, v in values.items():
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) \
                    or not (math.isfinite(v) and (v >= 0 if label == "hoist_omega_i" else v > 0)):
                valid = ">= 0" if label == "hoist_omega_i" else "> 0"
                raise ValueError(f"{name}: {label} must be a finite number {valid}, got {v!r}")
        return float(values["hoist_omega"]), float(values["hoist_zeta"]), float(values.get("hoist_omega_i", 0.0))

    try:
        settings = BlockParams("hoist_", defaults, name, parse)
    except ValueError as exc:
        raise ValueError(f"hoist_servo: {exc}") from None

    inputs = ["l", "l_dot", "l_ref", "l_ref_dot", "l_ref_ddot"]
    if not integral:
        def outfcn(t, x, u, params):
            w, z, _ = settings(params)
            return np.array([eq.hoist_current(P, w, z, u[0], u[1], u[2], u[3], u[4])])

        return ct.nlsys(None, outfcn, name=name, inputs=inputs, outputs=["I_h"], params=dict(settings.defaults))

    def updfcn(t, x, u, params):
        return np.array([u[2] - u[0]])

    def outfcn_pid(t, x, u, params):
        w, z, wi = settings(params)
        return np.array([eq.hoist_current(P, w, z, u[0], u[1], u[2], u[3], u[4], wi, x[0])])

    return ct.nlsys(updfcn, outfcn_pid, name=name, inputs=inputs, outputs=["I_h"], states=["e_int"],
                    params=dict(settings.defaults))


def _hoist_integral(omega_i) -> bool:
    """True for integral action (``omega_i > 0``); refuses what is not a finite number >= 0."""
    if isinstance(omega_i, bool) or not isinstance(omega_i, (int, float, np.floating, np.integer)) \
            or not (math.isfinite(omega_i) and omega_i >= 0):
        raise ValueError(f"hoist_servo: omega_i must be a finite number >= 0 [rad/s] (0: no integral action), "
                         f"got {omega_i!r}")
    return omega_i > 0


def reference_generator(
    position: Any = None,
    rope: RopeProfile | None = None,
    name: str = "ref",
    rate: Callable[[float], float] | None = None,
) -> ct.NonlinearIOSystem:
    """Reference generators: load position (29) and rope-length profile.

    Parameters
    ----------
    position : PositionReference or ShapedReference, optional
        Load-position reference (default: the paper's eq. (29)); any object
        with ``value(t)`` (e.g. a ZVD-shaped eq. (29)).
    rope : RopeProfile, optional
        Rope-length profile (default: the package's cycloidal hoist).
    name : str
        System name.
    rate : callable, optional
        ``r'(t)`` of the position reference (e.g.
        :func:`~crane_control.baselines.reference_rate`); when given, the
        block has the extra output ``r_dot`` [m/s].

    Returns
    -------
    control.NonlinearIOSystem
        No states or inputs; outputs ``r`` (= y_ref, eq. (29)) [m],
        ``l_ref`` [m], ``l_ref_dot`` [m/s], ``l_ref_ddot`` [m/s^2] (and
        ``r_dot``).  It reads no block parameters (a ``ref_*`` key raises
        ``KeyError``).  The references are kept as ``position_reference`` and
        ``rope_profile``.

    Examples
    --------
    >>> import crane_control as cc
    >>> ref = cc.reference_generator()
    >>> ref.ninputs, ref.output_labels
    (0, ['r', 'l_ref', 'l_ref_dot', 'l_ref_ddot'])
    >>> r, l_ref, l_ref_dot, _ = ref.output(1.0, [], [])
    >>> print(f"r = {r:.3f} m, l_ref = {l_ref:.2f} m, l_ref_dot = {l_ref_dot:.2f} m/s")
    r = 0.600 m, l_ref = 0.40 m, l_ref_dot = -0.40 m/s
    """
    position = position if position is not None else PositionReference()
    if not callable(getattr(position, "value", None)):
        raise TypeError(f"reference_generator: position must have a value(t) method, got {position!r}")
    rope = rope or RopeProfile()
    check = _no_params("ref_", name)
    outputs = ["r", "l_ref", "l_ref_dot", "l_ref_ddot"]

    if rate is None:
        def outfcn(t, x, u, params):
            check(params)
            l, ld, ldd = rope.value(float(t))
            return np.array([position.value(float(t)), l, ld, ldd])
    else:
        outputs.append("r_dot")

        def outfcn(t, x, u, params):
            check(params)
            l, ld, ldd = rope.value(float(t))
            return np.array([position.value(float(t)), l, ld, ldd, rate(float(t))])

    sys = ct.nlsys(None, outfcn, name=name, inputs=[], outputs=outputs)
    sys.position_reference = position
    sys.rope_profile = rope
    return sys


def _bad_l(name: str, l: float, t: float) -> ValueError:
    return ValueError(
        f"{name}: rope length input l = {l!r} m at t = {t!r} is invalid; it must be finite and > 0"
    )


def reference_model(design: Any, crane: CraneParameters | None = None, name: str = "refmodel", *,
                    tracked: str | None = None) -> ct.NonlinearIOSystem:
    """Reference model (21) as a ``NonlinearIOSystem``.

    Parameters
    ----------
    design : HinfDesign, MracDesign, ServoGain or ScheduledGain
        Supplies the gain K of ``A_rm = A_s + B_s K`` in the package's
        convention ``u_rc = K x_s`` (a bare array is refused); a
        :class:`ScheduledGain` gives ``A_rm(l) = A_s(l) + B_s(l) K(l)``.
    crane : CraneParameters, optional
        The nominal crane of the model (default ``design.crane``, else the
        default crane).
    name : str
        System name.
    tracked : {"load", "trolley"} or None
        The servo integrator's position of the model (row 5 of ``A_s``):
        None follows ``design.tracked`` (``"load"`` when it has none); a
        value that differs from the design's is refused (``ValueError``).

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``r`` (servo reference [m]) and ``l`` (measured rope length
        [m]); states and outputs ``x_r[0]..x_r[4]``.  It reads no block
        parameters (a ``refmodel_*`` key raises ``KeyError``).

    Raises
    ------
    ValueError
        At evaluation, when ``l`` is not finite and > 0.

    Notes
    -----
    Eq. (21): ``x_r' = A_rm(l) x_r + B_rm r``, ``A_rm = A_s(l) + B_s(l) K``,
    ``B_rm = e_5``, evaluated as ``equations.servo_rhs(P, l, x_r, K x_r, r)``
    (the same scalar model as :func:`~crane_control.linear.servo_matrices`
    and the fused kernel); with ``tracked="trolley"`` as
    ``equations.servo_rhs_weighted(..., 0.0)``, whose row 5 is ``r - x_r[0]``.
    ``l`` is an input so the model follows the hoisting rope (frozen-l
    model evaluated at the current l).

    Examples
    --------
    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> hinf, _ = cc.paper_scenario().designs()
    >>> refmodel = cc.reference_model(hinf)
    >>> refmodel.input_labels, refmodel.state_labels[0]
    (['r', 'l'], 'x_r[0]')

    The model's load position ``x_r[0] - l x_r[1]`` follows a step of the
    servo reference at a fixed rope length:

    >>> T = np.linspace(0.0, 10.0, 101)
    >>> resp = ct.input_output_response(refmodel, T, [0.6 * np.ones_like(T), 0.5 * np.ones_like(T)])
    >>> x_r = resp.states[:, -1]
    >>> print(f"{x_r[0] - 0.5 * x_r[1]:.2f} m")
    0.60 m
    """
    scheduled = design if isinstance(design, ScheduledGain) else None
    K = servo_gain(design, "reference_model").K if scheduled is None else None
    tracked = tracked_of(design, tracked, "reference_model")
    p = crane_parameters(crane if crane is not None else getattr(design, "crane", None), "reference_model crane")
    Pk = eq.pack_parameters(p)
    k0, k1, k2, k3, k4 = (float(v) for v in K[0]) if K is not None else (0.0,) * 5
    check = _no_params("refmodel_", name)
    rhs = _servo_rhs_of(tracked)
    inf = math.inf

    def updfcn(t, x, u, params):
        check(params)
        l = u[1]
        if not (0.0 < l < inf):
            raise _bad_l(name, l, t)
        x0, x1, x2, x3, x4 = x[0], x[1], x[2], x[3], x[4]
        if scheduled is None:
            uc = k0 * x0 + k1 * x1 + k2 * x2 + k3 * x3 + k4 * x4
        else:  # the scheduled gain at the current rope length, as the fused kernel
            g = scheduled.K(l)[0]
            uc = g[0] * x0 + g[1] * x1 + g[2] * x2 + g[3] * x3 + g[4] * x4
        return np.array(rhs(Pk, l, x0, x1, x2, x3, x4, uc, u[0]))

    sys = ct.nlsys(updfcn, None, name=name, inputs=["r", "l"], states=list(REFMODEL_SIGNALS),
                   outputs=list(REFMODEL_SIGNALS), params={})
    sys.K = K if scheduled is None else scheduled
    sys.crane_params = p
    sys.tracked = tracked
    return sys


def _servo_rhs_of(tracked: str) -> Callable:
    """The scalar servo model of the tracked position: ``equations.servo_rhs`` for the load (the paper's floats)."""
    if tracked == "load":
        return eq.servo_rhs
    weight = tracked_swing_weight(tracked)

    def rhs(P, l, x0, x1, x2, x3, x4, u, r):
        return eq.servo_rhs_weighted(P, l, x0, x1, x2, x3, x4, u, r, weight)
    return rhs


def _law(law: str) -> str:
    if law not in eq.ADAPTIVE_LAWS:
        raise ValueError(f"unknown adaptive law {law!r}; valid laws are {list(eq.ADAPTIVE_LAWS)}")
    return law


def _tracking_error_signal(PB: np.ndarray, b0: float, tracking_weights: BasisMatrix | None,
                           name: str) -> Callable[[float, Any], float]:
    """``s = e_tᵀ P B_s(l)`` of eq. (22) from the adaptive law's inputs, for a constant P or a P(l)."""
    track = eq.tracking_signal
    inf = math.inf
    if tracking_weights is None:
        def error_signal(t, u):
            l = u[10]
            if not (0.0 < l < inf):
                raise _bad_l(name, l, t)
            return track(PB, l, u[5] - u[0], u[6] - u[1], u[7] - u[2], u[8] - u[3], u[9] - u[4])

        return error_signal
    if not isinstance(tracking_weights, BasisMatrix) or tracking_weights.coeffs.shape[1:] != (5, 5):
        raise TypeError(f"{name}: tracking_weights must be a 5x5 BasisMatrix P(l), got {tracking_weights!r}")
    PBk = [np.ascontiguousarray(b0 * C[:, 2:4].T) for C in tracking_weights.coeffs]
    powers = tracking_weights.powers

    def scheduled_error_signal(t, u):
        l = u[10]
        if not (0.0 < l < inf):
            raise _bad_l(name, l, t)
        e = (u[5] - u[0], u[6] - u[1], u[7] - u[2], u[8] - u[3], u[9] - u[4])
        s = 0.0
        for p_k, PB_k in zip(powers, PBk, strict=True):
            s += l ** p_k * track(PB_k, l, *e)
        return s

    return scheduled_error_signal


def adaptive_law(mrac: Any, law: str = "sigma", name: str = "mrac", tracking_weights: BasisMatrix | None = None
                 ) -> ct.NonlinearIOSystem:
    """Adaptive law (22) and the adaptive signal (19) as a ``NonlinearIOSystem``.

    Parameters
    ----------
    mrac : MracDesign
        Supplies P, Γ, σ, f_cv (and σ_e, W_max, ε for the variants).
    law : {"sigma", "emod", "projection"}
        ``"sigma"``: σ-modification, the paper's eq. (22),
        ``Ŵ' = -Γ φ s - σ Ŵ``.
        ``"emod"``: e-modification, ``Ŵ' = -Γ (φ s + σ_e |s| Ŵ)``.
        ``"projection"``: ``Ŵ' = Proj_Γ(Ŵ, -φ s)``, the smooth projection
        onto ``||Ŵ|| <= W_max`` with tolerance ε.
        Here ``s = e_t^T P B_s(l)``, ``e_t = x_r - x_s``.
    name : str
        System name.
    tracking_weights : BasisMatrix, optional
        A rope-length-dependent ``P(l) = Σ_k l^{p_k} P_k`` (a scheduled
        MRAC): ``s = e_t^T P(l) B_s(l) = Σ_k l^{p_k} (e_t·PB_k[0] +
        e_t·PB_k[1]/l)``, as the fused kernel evaluates it.  Default the
        constant ``mrac.P``.

    Returns
    -------
    control.NonlinearIOSystem
        States ``W_hat[0]..W_hat[2]`` (Ŵ(0) = 0 unless ``X0`` says
        otherwise); inputs ``x_s[0]..x_s[4]``, ``x_r[0]..x_r[4]``, ``l``;
        outputs ``u_ad`` (= Ŵ^T φ(x_s) [A], to be subtracted from
        ``K x_s``, eq. (18)) and ``W_hat[0]..W_hat[2]``.

        Block parameters (defaults from ``mrac``, declared in
        ``sys.params``): ``mrac_Gamma`` (scalar, 3-vector diagonal or
        diagonal 3x3, > 0), ``mrac_f_cv`` (> 0) and ``mrac_sigma`` (>= 0, law
        "sigma"), ``mrac_sigma_e`` (>= 0, law "emod"), ``mrac_W_max`` (> 0)
        and ``mrac_eps`` (> 0, law "projection").  Other ``mrac_*`` keys
        (including those of another law) raise ``KeyError``; keys of other
        blocks are ignored.

    Notes
    -----
    σ-modification: Ioannou & Kokotovic (1983), *Adaptive Systems with
    Reduced Models*, Springer; paper eq. (22).  e-modification: Narendra &
    Annaswamy (1987), IEEE TAC 32(2):134-145.  Projection: Lavretsky & Wise
    (2013), *Robust and Adaptive Control*, Springer, sec. 11.4 (Γ-weighted
    smooth projection with ``f(W) = ((1+ε)||W||^2 - W_max^2)/(ε W_max^2)``;
    ``||Ŵ(t)|| <= W_max`` when ``||Ŵ(0)|| <= W_max``).  The right-hand sides
    call the scalar functions of :mod:`crane_control.equations`
    (``basis_functions``, ``tracking_signal``, ``adaptive_rate``,
    ``emod_rate``, ``projection_rate``); ``P B_s`` is precomputed as
    ``[b0 P[:,2], b0 P[:,3]]`` so that ``s`` costs ten multiplications.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> _, mrac = cc.paper_scenario().designs()
    >>> law = cc.adaptive_law(mrac)
    >>> law.state_labels, law.output_labels[0]
    (['W_hat[0]', 'W_hat[1]', 'W_hat[2]'], 'u_ad')
    >>> law.input_labels[-1], law.ninputs
    ('l', 11)
    >>> sorted(law.params)
    ['mrac_Gamma', 'mrac_f_cv', 'mrac_sigma']

    A misspelt parameter of this block is refused by name (keys of other
    blocks are ignored):

    >>> u = np.r_[np.zeros(10), 0.5]  # x_s = x_r = 0, l = 0.5 m
    >>> law.dynamics(0.0, np.zeros(3), u, params={"mrac_gamma": 1.0})
    Traceback (most recent call last):
        ...
    KeyError: "mrac: unknown parameter 'mrac_gamma'; this block accepts ['mrac_Gamma', 'mrac_f_cv', 'mrac_sigma']"
    >>> law.dynamics(0.0, np.zeros(3), u, params={"hoist_omega": 15.0})
    array([0., 0., 0.])
    """
    law = _law(law)
    for attr in ("P", "Gamma", "f_cv", "crane"):
        if not hasattr(mrac, attr):
            raise TypeError(f"mrac must be a MracDesign; {type(mrac).__name__} has no attribute {attr!r}")
    p = crane_parameters(mrac.crane, "mrac.crane")
    Pm = np.asarray(mrac.P, dtype=float)
    if Pm.shape != (5, 5):
        raise ValueError(f"mrac.P must be 5x5, got shape {Pm.shape}")
    Pk = eq.pack_parameters(p)
    b0 = eq.servo_input_gain(Pk)
    k_tj = float(Pk[eq.P_KTJ])
    PB = np.ascontiguousarray(b0 * Pm[:, 2:4].T)
    defaults: dict[str, Any] = {
        "mrac_Gamma": np.diag(np.asarray(mrac.Gamma, dtype=float)).copy()
        if np.ndim(mrac.Gamma) == 2 else gamma_diagonal(mrac.Gamma),
        "mrac_f_cv": float(mrac.f_cv),
    }
    if law == "sigma":
        defaults["mrac_sigma"] = float(mrac.sigma)
    elif law == "emod":
        defaults["mrac_sigma_e"] = float(getattr(mrac, "sigma_e", DEFAULT_SIGMA_E))
    else:
        defaults["mrac_W_max"] = float(mrac.W_max)
        defaults["mrac_eps"] = float(getattr(mrac, "proj_eps", DEFAULT_PROJ_EPS))

    def parse(values: Mapping[str, Any]) -> tuple[float, ...]:
        g = gamma_diagonal(values["mrac_Gamma"], f"{name}: mrac_Gamma")
        f = positive_real(values["mrac_f_cv"], f"{name}: mrac_f_cv")
        if law == "sigma":
            extra = (positive_real(values["mrac_sigma"], f"{name}: mrac_sigma", allow_zero=True),)
        elif law == "emod":
            extra = (positive_real(values["mrac_sigma_e"], f"{name}: mrac_sigma_e", allow_zero=True),)
        else:
            extra = (positive_real(values["mrac_W_max"], f"{name}: mrac_W_max"),
                     positive_real(values["mrac_eps"], f"{name}: mrac_eps"))
        return (float(g[0]), float(g[1]), float(g[2]), f) + extra

    settings = BlockParams("mrac_", defaults, name, parse)
    basis = eq.basis_functions
    error_signal = _tracking_error_signal(PB, b0, tracking_weights, name)

    # The three laws share one signature: (Γ diagonal, the law's own gains, φ, s, Ŵ).
    rate = {"sigma": eq.adaptive_rate, "emod": eq.emod_rate, "projection": eq.projection_rate}[law]

    def updfcn(t, x, u, params):
        g1, g2, g3, f, *gains = settings(params)
        s = error_signal(t, u)
        f1, f2, f3 = basis(f, k_tj, u[4], u[2])
        return np.array(rate(g1, g2, g3, *gains, f1, f2, f3, s, x[0], x[1], x[2]))

    def outfcn(t, x, u, params):
        f = settings(params)[3]
        f1, f2, f3 = basis(f, k_tj, u[4], u[2])
        return np.array([x[0] * f1 + x[1] * f2 + x[2] * f3, x[0], x[1], x[2]])

    sys = ct.nlsys(
        updfcn, outfcn, name=name, states=list(WEIGHT_SIGNALS),
        inputs=list(SERVO_SIGNALS) + list(REFMODEL_SIGNALS) + ["l"], outputs=["u_ad"] + list(WEIGHT_SIGNALS),
        params=defaults,
    )
    sys.law = law
    sys.PB = PB
    sys.tracking_weights = tracking_weights
    sys.crane_params = p
    return sys


# ---------------------------------------------------------------------------------------------
# the rope-length-scheduled gain
# ---------------------------------------------------------------------------------------------



@dataclass(frozen=True, eq=False)
class BasisMatrix:
    """A matrix Laurent polynomial in the rope length, ``M(l) = Σ_k l^{p_k} C_k``.

    Attributes
    ----------
    powers : tuple of int
        Distinct powers ``p_k`` of ``l`` (e.g. ``(-1, 0, 1)`` for the basis
        ``("1/l", "1", "l")``).
    coeffs : ndarray (len(powers), rows, cols)
        The coefficient matrices ``C_k`` in physical units.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> M = cc.blocks.BasisMatrix((-1, 0, 1), [[[1.0]], [[2.0]], [[3.0]]])  # 1/l + 2 + 3 l
    >>> M(0.5)
    array([[5.5]])
    >>> fitted = cc.blocks.BasisMatrix.fit(lambda l: [[1 / l + 2 + 3 * l]], (-1, 0, 1), (0.1, 0.7))
    >>> np.round(fitted.coeffs.ravel(), 6)
    array([1., 2., 3.])
    """

    powers: tuple[int, ...]
    coeffs: np.ndarray

    def __post_init__(self) -> None:
        powers = tuple(int(p) for p in self.powers)
        C = np.array(self.coeffs, dtype=float)
        if C.ndim == 2:
            C = C[:, :, None]
        if not powers or len(set(powers)) != len(powers) or C.ndim != 3 or C.shape[0] != len(powers):
            raise ValueError(f"BasisMatrix needs distinct powers and one coefficient matrix per power; got "
                             f"powers {powers} and coefficients of shape {C.shape}")
        if not np.all(np.isfinite(C)):
            raise ValueError("BasisMatrix coefficients must be finite")
        object.__setattr__(self, "powers", powers)
        object.__setattr__(self, "coeffs", np.ascontiguousarray(C))

    @classmethod
    def constant(cls, M) -> BasisMatrix:
        """The constant matrix ``M`` (the single power 0)."""
        return cls((0,), np.asarray(M, dtype=float)[None])

    @classmethod
    def fit(cls, func: Callable[[float], Any], powers: Sequence[int], l_range: Sequence[float],
            rtol: float = 1e-9, what: str = "matrix") -> BasisMatrix:
        """The coefficients of ``func(l) = Σ_k l^{p_k} C_k`` from evaluations, verified.

        ``func`` is evaluated at ``len(powers)`` Chebyshev points of
        ``l_range`` and the coefficients solved for exactly (a Vandermonde
        system in ``l^{p_k}``); the fit is then checked at nine further
        lengths across the range.

        Raises
        ------
        ValueError
            When ``func`` is not of that form: the fitted polynomial differs
            from ``func`` at a check length by more than ``rtol`` relative to
            the largest entry.
        """
        powers = tuple(int(p) for p in powers)
        lo, hi = (float(v) for v in l_range)
        if not (0.0 < lo < hi and math.isfinite(hi)):
            raise ValueError(f"l_range = {tuple(l_range)!r} is invalid: need 0 < l_min < l_max")
        n = len(powers)
        j = np.arange(n)
        nodes = 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.cos((2 * j + 1) * np.pi / (2 * n))
        V = nodes[:, None] ** np.array(powers, dtype=float)[None, :]
        vals = np.array([np.atleast_2d(np.asarray(func(float(l)), dtype=float)) for l in nodes])
        C = np.linalg.solve(V, vals.reshape(n, -1)).reshape((n,) + vals.shape[1:])
        fitted = cls(powers, C)
        for l in np.linspace(lo, hi, 9):
            ref = np.atleast_2d(np.asarray(func(float(l)), dtype=float))
            err = float(np.max(np.abs(fitted(l) - ref)))
            scale = float(np.max(np.abs(ref))) or 1.0
            if not err <= rtol * scale:
                raise ValueError(
                    f"the {what} is not a combination of the powers {powers} of l: the fitted coefficients "
                    f"miss it by {err:.3g} (relative {err / scale:.3g} > rtol {rtol:g}) at l = {l:.6g} m")
        return fitted

    def __call__(self, l: float) -> np.ndarray:
        """``M(l)``."""
        l = float(l)
        return np.tensordot(np.array([l ** p for p in self.powers]), self.coeffs, axes=1)


@dataclass(frozen=True, eq=False)
class ScheduledGain:
    """A gain scheduled in the rope length, ``K(l) = Y(l) X(l)⁻¹``, package convention ``u_rc = K(l) x_s``.

    Attributes
    ----------
    X : BasisMatrix
        ``X(l)``, 5x5, symmetric positive definite on ``l_range``.
    Y : BasisMatrix
        ``Y(l)``, 1x5, in the same powers.
    l_range : (float, float)
        Where the schedule is defined; outside it the gain is held at the
        nearest end (``K(clip(l, l_min, l_max))``).
    name : str
    tracked : {"load", "trolley"}
        The servo integrator the schedule was designed for (an
        ``LpvDesign``'s :attr:`~crane_control.lpv.LpvDesign.tracked`).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> X = cc.blocks.BasisMatrix((0, 1), np.stack([np.eye(5), np.zeros((5, 5))]))
    >>> Y = cc.blocks.BasisMatrix((0, 1), [[[-5.0, -6.0, -4.0, -1.0, 2.5]], [[1.0, 0.0, 0.0, 0.0, 0.0]]])
    >>> gain = cc.ScheduledGain(X, Y, (0.1, 0.7))
    >>> gain.K(0.5)
    array([[-4.5, -6. , -4. , -1. ,  2.5]])
    >>> print(f"{gain.K(2.0)[0, 0]:.2f}")  # held at l_max = 0.7 m
    -4.30
    """

    X: BasisMatrix
    Y: BasisMatrix
    l_range: tuple[float, float]
    name: str = "scheduled gain"
    tracked: str = "load"

    def __post_init__(self) -> None:
        check_tracked(self.tracked, "ScheduledGain.tracked")
        if self.X.coeffs.shape[1:] != (5, 5) or self.Y.coeffs.shape[1:] != (1, 5):
            raise ValueError(f"ScheduledGain needs X(l) 5x5 and Y(l) 1x5, got {self.X.coeffs.shape[1:]} and "
                             f"{self.Y.coeffs.shape[1:]}")
        if self.X.powers != self.Y.powers:
            raise ValueError(f"X and Y must share their powers of l, got {self.X.powers} and {self.Y.powers}")
        lo, hi = (float(v) for v in self.l_range)
        if not (0.0 < lo < hi and math.isfinite(hi)):
            raise ValueError(f"l_range = {tuple(self.l_range)!r} is invalid: need 0 < l_min < l_max")
        object.__setattr__(self, "l_range", (lo, hi))

    @classmethod
    def from_design(cls, design: Any, rtol: float = 1e-9) -> ScheduledGain:
        """The schedule of an :class:`~crane_control.lpv.LpvDesign` from its public evaluations.

        ``X`` is fitted from ``design.X(l)`` and ``Y`` from
        ``design.K(l) @ design.X(l)`` in the powers of ``design.basis``
        (:meth:`BasisMatrix.fit`, verified at nine further lengths), so the
        packed coefficients reproduce ``design.K(l)``; a clear ``ValueError``
        says when they do not.
        """
        for attr in ("X", "K", "basis", "l_range"):
            if not hasattr(design, attr):
                raise TypeError(f"design must be an LpvDesign; {type(design).__name__} has no attribute {attr!r}")
        try:
            powers = tuple(BASIS_POWERS[str(b).replace(" ", "")] for b in design.basis)
        except KeyError:
            raise ValueError(f"design.basis = {design.basis!r}: valid basis functions are "
                             f"{list(BASIS_POWERS)}") from None
        X = BasisMatrix.fit(design.X, powers, design.l_range, rtol, "design's X(l)")
        Y = BasisMatrix.fit(lambda l: design.K(l) @ design.X(l), powers, design.l_range, rtol,
                            "design's Y(l) = K(l) X(l)")
        gain = cls(X, Y, tuple(design.l_range), name=f"scheduled K(l), basis {tuple(design.basis)}",
                   tracked=getattr(design, "tracked", "load"))
        for l in np.linspace(*gain.l_range, 7):
            ref = np.asarray(design.K(l), dtype=float)
            err = float(np.max(np.abs(gain.K(l) - ref)))
            if not err <= 1e3 * rtol * float(np.max(np.abs(ref))):
                raise ValueError(f"the packed schedule misses design.K({l:.6g}) by {err:.3g}")
        return gain

    def K(self, l: float) -> np.ndarray:
        """The gain at rope length ``l`` [m] (held at the nearest end outside ``l_range``), 1x5."""
        lo, hi = self.l_range
        lc = min(max(float(l), lo), hi)
        return np.linalg.solve(self.X(lc).T, self.Y(lc).T).T

    def K_at(self, l: float) -> np.ndarray:
        """Alias of :meth:`K`."""
        return self.K(l)


def scheduled_gain(gain: Any, name: str = "hinf") -> ct.NonlinearIOSystem:
    """Scheduled state feedback ``u_rc = K(l) x_s`` as a python-control block.

    Parameters
    ----------
    gain : ScheduledGain or LpvDesign
        The schedule ``K(l) = Y(l) X(l)⁻¹`` (an ``LpvDesign`` is packed by
        :meth:`ScheduledGain.from_design`).
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        No states; inputs ``x_s[0..4]``, ``l``; output ``u_rc`` [A].  It
        reads no block parameters (a ``hinf_*`` key raises ``KeyError``).
        Attribute ``gain`` is the :class:`ScheduledGain`.

    Notes
    -----
    Outside the design range the schedule is held at the nearest end: the
    certificate covers only the range (a simulation reports a rope leaving
    it), and python-control evaluates static blocks with provisional zero
    inputs while it resolves an interconnection.  A non-finite ``l`` raises
    ``ValueError``.  The fused kernel evaluates the same coefficients with
    an allocation-free 5x5 solve.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> X = cc.blocks.BasisMatrix((0, 1), np.stack([np.eye(5), np.zeros((5, 5))]))
    >>> Y = cc.blocks.BasisMatrix((0, 1), [[[-5.0, -6.0, -4.0, -1.0, 2.5]], [[1.0, 0.0, 0.0, 0.0, 0.0]]])
    >>> block = cc.scheduled_gain(cc.ScheduledGain(X, Y, (0.1, 0.7)))
    >>> block.input_labels[-1], block.output_labels
    ('l', ['u_rc'])
    >>> block.output(0.0, [], [1.0, 0.0, 0.0, 0.0, 0.0, 0.5])  # u_rc = K(0.5) x_s
    array([-4.5])
    """
    g = gain if isinstance(gain, ScheduledGain) else ScheduledGain.from_design(gain)
    check = _no_params("hinf_", name)

    def outfcn(t, x, u, params):
        check(params)
        l = float(u[5])
        if not math.isfinite(l):
            raise ValueError(f"{name}: rope length l = {l!r} is not finite; the scheduled gain needs a real l")
        return (g.K(l) @ np.asarray(u[:5], dtype=float)).reshape(1)

    sys = ct.nlsys(None, outfcn, name=name, inputs=list(SERVO_SIGNALS) + ["l"], outputs=["u_rc"], params={})
    sys.gain = g
    return sys


# ---------------------------------------------------------------------------------------------
# the scheduled MRAC's reference model and adaptive law (crane_control.scheduled_mrac designs them)
# ---------------------------------------------------------------------------------------------


def _scheduled_design(design: Any, what: str = "design") -> Any:
    """The ``LpvDesign`` of a ``ScheduledMracDesign`` (its ``lpv``) or the ``LpvDesign`` itself, checked."""
    lpv = getattr(design, "lpv", design)
    for attr in ("X", "K", "l_range", "crane"):
        if not hasattr(lpv, attr):
            raise TypeError(f"{what} must be a ScheduledMracDesign or LpvDesign, got {type(design).__name__}")
    return lpv


class _Schedule:
    """Fast evaluation of ``K(l)`` and ``P(l) B_s(l)`` from the design's ``X(l)``, ``K(l)``, ``l`` held in range."""

    def __init__(self, lpv: Any) -> None:
        self.lo, self.hi = lpv.l_range
        self.lpv = lpv
        self.b0 = eq.servo_input_gain(eq.pack_parameters(lpv.crane))
        self._l = None

    def at(self, l: float) -> tuple[np.ndarray, np.ndarray]:
        l = min(max(l, self.lo), self.hi)
        if l != self._l:
            X = self.lpv.X(l)
            K = self.lpv.K(l)
            B = np.zeros((5, 1))
            B[2, 0], B[3, 0] = self.b0, self.b0 / l
            self._PB = np.linalg.solve(X, B)[:, 0]
            self._K = K[0]
            self._l = l
        return self._K, self._PB


def scheduled_reference_model(design: Any, crane: CraneParameters | None = None,
                              name: str = "refmodel", *, tracked: str | None = None) -> ct.NonlinearIOSystem:
    """Scheduled reference model ``x_r' = A_s(l) x_r + B_s(l) K(l) x_r + e5 r`` as a block.

    Parameters
    ----------
    design : ScheduledMracDesign or LpvDesign
        Supplies ``K(l)`` (the design's own evaluation, held at the range
        ends outside its ``l_range``).
    crane : CraneParameters, optional
        The nominal crane of the model (default the scheduled design's).
    name : str
        System name.
    tracked : {"load", "trolley"} or None
        The servo integrator's position of the model: None follows the
        scheduled design's; a different value is refused (``ValueError``).

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``r``, ``l``; states and outputs ``x_r[0..4]``; no parameters
        (``refmodel_*`` keys are rejected).

    Notes
    -----
    Eq. (21) with the scheduled gain; evaluated as
    ``equations.servo_rhs(P, l, x_r, K(l) x_r, r)``, the model of
    :func:`~crane_control.linear.servo_matrices`.

    Examples
    --------
    >>> import crane_control as cc
    >>> lpv = cc.methods.scheduled_design(cc.paper_scenario())[0]
    >>> block = cc.blocks.scheduled_reference_model(lpv)
    >>> block.input_labels, block.nstates
    (['r', 'l'], 5)
    """
    lpv = _scheduled_design(design)
    tracked = tracked_of(lpv, tracked, "scheduled_reference_model")
    p = lpv.crane if crane is None else crane_parameters(crane, "scheduled_reference_model crane")
    Pk = eq.pack_parameters(p)
    sched = _Schedule(lpv)
    check = _no_params("refmodel_", name)
    rhs = _servo_rhs_of(tracked)

    def updfcn(t, x, u, params):
        check(params)
        l = float(u[1])
        if not (0.0 < l < math.inf):
            raise _bad_l(name, l, t)
        K, _ = sched.at(l)
        uc = float(K @ x)
        return np.array(rhs(Pk, l, x[0], x[1], x[2], x[3], x[4], uc, u[0]))

    sys = ct.nlsys(updfcn, None, name=name, inputs=["r", "l"], states=list(REFMODEL_SIGNALS),
                   outputs=list(REFMODEL_SIGNALS), params={})
    sys.tracked = tracked
    return sys


def scheduled_adaptive_law(design: Any, name: str = "mrac") -> ct.NonlinearIOSystem:
    """Adaptive law (22) with ``P(l)`` and a dead zone, and ``u_ad = Ŵᵀφ``, as a block.

    Parameters
    ----------
    design : ScheduledMracDesign
        Supplies ``P(l) = X(l)⁻¹``, Γ, σ, f_cv, the dead zone ``e_0`` and
        the leakage ``σ_z`` inside it.
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``x_s[0..4]``, ``x_r[0..4]``, ``l``; states ``W_hat[0..2]``;
        outputs ``u_ad`` [A], ``W_hat[0..2]`` (the signals of
        :func:`adaptive_law`).  Block parameters (defaults from the design,
        declared in ``sys.params``): ``mrac_Gamma`` (scalar, 3-vector or
        diagonal 3x3, > 0), ``mrac_f_cv`` (> 0), ``mrac_sigma``,
        ``mrac_dead_zone`` and ``mrac_sigma_zone`` (>= 0).  Another
        ``mrac_*`` key raises ``KeyError``; keys of other blocks are ignored.

    Notes
    -----
    ``Ŵ' = μ (-Γ φ s - σ Ŵ) - (1 - μ) σ_z Ŵ`` with ``s = e_tᵀ P(l) B_s(l)``
    and ``μ`` of :func:`~crane_control.equations.dead_zone_weight`: eq. (22)
    outside ``2 e_0``, leakage at ``σ_z`` inside ``e_0`` (Ioannou & Sun,
    *Robust Adaptive Control*, 1996, sec. 8.5.4; the certificate is
    :class:`~crane_control.scheduled_mrac.ScheduledMracCertificate`).

    Examples
    --------
    >>> import crane_control as cc
    >>> design = cc.methods.scheduled_mrac_design(cc.paper_scenario())
    >>> law = cc.blocks.scheduled_adaptive_law(design)
    >>> law.input_labels[-1], law.state_labels
    ('l', ['W_hat[0]', 'W_hat[1]', 'W_hat[2]'])
    >>> law.output_labels
    ['u_ad', 'W_hat[0]', 'W_hat[1]', 'W_hat[2]']
    """
    for attr in ("lpv", "Gamma", "sigma", "f_cv", "dead_zone", "sigma_zone", "crane"):
        if not hasattr(design, attr):
            raise TypeError(f"design must be a ScheduledMracDesign, got {type(design).__name__}")
    lpv = _scheduled_design(design)
    k_tj = float(design.crane.k_tj)
    sched = _Schedule(lpv)
    defaults = {"mrac_Gamma": np.diag(design.Gamma).copy(), "mrac_f_cv": design.f_cv,
                "mrac_sigma": design.sigma, "mrac_dead_zone": design.dead_zone,
                "mrac_sigma_zone": design.sigma_zone}

    def parse(values: Mapping[str, Any]) -> tuple[Any, ...]:
        g = gamma_diagonal(values["mrac_Gamma"], f"{name}: mrac_Gamma")
        return (g, positive_real(values["mrac_f_cv"], f"{name}: mrac_f_cv"),
                *(positive_real(values[k], f"{name}: {k}", allow_zero=True)
                  for k in ("mrac_sigma", "mrac_dead_zone", "mrac_sigma_zone")))

    settings = BlockParams("mrac_", defaults, name, parse)
    basis = eq.basis_functions
    Xat = lpv.X
    lo, hi = lpv.l_range

    def updfcn(t, x, u, params):
        g, f, sigma, e0, sigma_zone = settings(params)
        l = float(u[10])
        if not (0.0 < l < math.inf):
            raise _bad_l(name, l, t)
        e = np.asarray(u[5:10], dtype=float) - np.asarray(u[0:5], dtype=float)
        _, PB = sched.at(l)
        W = np.asarray(x, dtype=float)
        mu = 1.0
        if e0 > 0.0:
            mu = eq.dead_zone_weight(float(e @ np.linalg.solve(Xat(min(max(l, lo), hi)), e)), e0)
            if mu == 0.0:
                return -sigma_zone * W
        s = float(e @ PB)
        phi = np.array(basis(f, k_tj, u[4], u[2]))
        return mu * (-g * phi * s - sigma * W) - (1.0 - mu) * sigma_zone * W

    def outfcn(t, x, u, params):
        f = settings(params)[1]
        f1, f2, f3 = basis(f, k_tj, u[4], u[2])
        return np.array([x[0] * f1 + x[1] * f2 + x[2] * f3, x[0], x[1], x[2]])

    return ct.nlsys(updfcn, outfcn, name=name, states=list(WEIGHT_SIGNALS),
                    inputs=list(SERVO_SIGNALS) + list(REFMODEL_SIGNALS) + ["l"],
                    outputs=["u_ad"] + list(WEIGHT_SIGNALS), params=dict(settings.defaults))


# ---------------------------------------------------------------------------------------------
# the Coulomb friction feedforward
# ---------------------------------------------------------------------------------------------


def coulomb_feedforward(nominal_crane: CraneParameters | None = None, f_c_nominal: float | None = None,
                        v_band: float = DEFAULT_FF_V_BAND, name: str = "ff") -> ct.NonlinearIOSystem:
    """Static Coulomb friction feedforward as a python-control block.

    Parameters
    ----------
    nominal_crane : CraneParameters, optional
        Supplies the force constant ``k_tj`` (and ``f_c`` when
        ``f_c_nominal`` is None).
    f_c_nominal : float, optional
        The practitioner's estimate of the Coulomb friction [N], >= 0.
    v_band : float
        Velocity band [m/s] of :func:`~crane_control.equations.coulomb_ff_current`, > 0.
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        No states; inputs ``xi_dot`` (trolley velocity [m/s]) and ``r_dot``
        (reference velocity [m/s], see
        :func:`~crane_control.baselines.reference_rate`); output ``u_ff``
        [A], to be ADDED to the servo current (``I_t = u_rc + u_ff``).  Block
        parameters ``ff_f_c`` [N] and ``ff_v_band`` [m/s]; other ``ff_*`` keys
        raise ``KeyError``.

    Notes
    -----
    ``I_ff = (f_c / k_tj) sign(ξ')``, following ``sign(r')`` inside the
    velocity band (:func:`~crane_control.equations.coulomb_ff_current`).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> ff = cc.coulomb_feedforward()
    >>> ff.input_labels, ff.output_labels
    (['xi_dot', 'r_dot'], ['u_ff'])
    >>> ff.params
    {'ff_f_c': 2.2, 'ff_v_band': 0.001}

    A moving trolley gets ``f_c / k_tj`` in its direction of motion; the
    estimate ``f_c`` is a block parameter:

    >>> crane = cc.CraneParameters()
    >>> u_ff = ff.output(0.0, [], [0.1, 0.0])
    >>> bool(np.isclose(u_ff[0], crane.f_c / crane.k_tj))
    True
    >>> ff.output(0.0, [], [-0.1, 0.0], params={"ff_f_c": 0.0})
    array([0.])
    """
    p = crane_parameters(nominal_crane, "coulomb_feedforward nominal_crane")
    f_c = p.f_c if f_c_nominal is None else float(f_c_nominal)
    for label, v, ok in (("f_c_nominal", f_c, f_c >= 0), ("v_band", float(v_band), v_band > 0)):
        if not (math.isfinite(v) and ok):
            raise ValueError(f"coulomb_feedforward: {label} = {v!r} is invalid: it must be finite and "
                             + (">= 0 [N]" if label == "f_c_nominal" else "> 0 [m/s]"))
    k_tj = p.k_tj

    def parse(values):
        i_c, band = float(values["ff_f_c"]) / k_tj, float(values["ff_v_band"])
        if not (math.isfinite(i_c) and i_c >= 0 and math.isfinite(band) and band > 0):
            raise ValueError(f"{name}: ff_f_c must be finite and >= 0 [N] and ff_v_band finite and > 0 [m/s], "
                             f"got {values['ff_f_c']!r}, {values['ff_v_band']!r}")
        return i_c, band

    settings = BlockParams("ff_", {"ff_f_c": f_c, "ff_v_band": float(v_band)}, name, parse)
    ff = eq.coulomb_ff_current

    def outfcn(t, x, u, params):
        i_c, band = settings(params)
        return np.array([ff(i_c, band, u[0], u[1])])

    sys = ct.nlsys(None, outfcn, name=name, inputs=["xi_dot", "r_dot"], outputs=["u_ff"],
                   params=dict(settings.defaults))
    sys.f_c = f_c
    sys.k_tj = k_tj
    sys.v_band = float(v_band)
    return sys
