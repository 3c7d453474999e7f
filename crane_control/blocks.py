"""The controller blocks of the crane's closed loop (paper sections 3 and 4).

Every block is a python-control system with named signals, so the closed
loop (:func:`~crane_control.closed_loop`) is assembled by ``ct.interconnect``
from the signal names alone:

=============  ======================================  =======================
block          inputs                                  outputs
=============  ======================================  =======================
crane          I_t, I_h                                xi ... l_dot, x_p, F_n, F_total
servo          r, xi, gamma, xi_dot, gamma_dot, x_p    x_s[0..4]
hinf           x_s[0..4]                               u_rc
refmodel       r, l                                    x_r[0..4]
mrac           x_s[0..4], x_r[0..4], l                 u_ad, W_hat[0..2]
current        u_rc, u_ad                              I_t = u_rc - u_ad
hoist          l, l_dot, l_ref, l_ref_dot, l_ref_ddot  I_h
ref            (time)                                  r, l_ref, l_ref_dot, l_ref_ddot
=============  ======================================  =======================

Each block reads the block parameters with its own prefix (``servo_``,
``hinf_``, ``refmodel_``, ``mrac_``, ``hoist_``, ``ref_``; the crane reads
``crane_``) from the one ``params`` dict python-control hands to every block
of an interconnection, declares them with their defaults in ``sys.params``,
raises ``KeyError`` for an unknown key with its own prefix (naming the valid
ones) and ignores the keys of other blocks, a user's blocks included.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import control as ct
import numpy as np

from . import equations as eq
from ._params import BlockParams
from .gains import servo_gain
from .mrac import ADAPTIVE_LAWS, DEFAULT_PROJ_EPS, DEFAULT_SIGMA_E, _gamma_diag, _positive
from .parameters import CraneParameters
from .references import PositionReference, RopeProfile

__all__ = [
    "servo_augmentation",
    "hinf_gain",
    "hoist_servo",
    "reference_generator",
    "reference_model",
    "adaptive_law",
    "current_summer",
    "closed_loop_outputs",
    "CLOSED_LOOP_OUTPUTS",
    "ADAPTIVE_OUTPUTS",
    "METHODS",
    "SERVO_SIGNALS",
    "REFMODEL_SIGNALS",
    "WEIGHT_SIGNALS",
]

#: Control methods of the closed loop: H∞ + MRAC, or H∞ only (the same gain K).
METHODS = ("proposed", "conventional")

#: The servo state vector x_s = [xi, gamma, xi_dot, gamma_dot, x_e] as signals.
SERVO_SIGNALS = tuple(f"x_s[{i}]" for i in range(5))
#: The reference-model state x_r as signals.
REFMODEL_SIGNALS = tuple(f"x_r[{i}]" for i in range(5))
#: The adaptive weights Ŵ as signals.
WEIGHT_SIGNALS = tuple(f"W_hat[{i}]" for i in range(3))

#: Outputs of every closed loop (:func:`closed_loop_outputs` adds the adaptive ones).
CLOSED_LOOP_OUTPUTS = (
    "x_p", "xi", "gamma", "l", "xi_dot", "gamma_dot", "l_dot", "I_t", "I_h", "F_n", "F_total",
    "r", "l_ref", "x_e", "u_rc",
)
#: Outputs the proposed method adds.
ADAPTIVE_OUTPUTS = ("u_ad",) + WEIGHT_SIGNALS

def closed_loop_outputs(method: str) -> tuple[str, ...]:
    """The output labels of the closed loop of ``method``, in order.

    Parameters
    ----------
    method : {"proposed", "conventional"}

    Returns
    -------
    tuple of str
        :data:`CLOSED_LOOP_OUTPUTS`, followed by :data:`ADAPTIVE_OUTPUTS`
        for the proposed method.  Every simulator's response uses this order.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {list(METHODS)}")
    return CLOSED_LOOP_OUTPUTS + (ADAPTIVE_OUTPUTS if method == "proposed" else ())


def _no_params(prefix: str, name: str) -> BlockParams:
    """The parameter view of a block that reads none: it only refuses keys with its prefix."""
    return BlockParams(prefix, {}, name, lambda values: None)


def servo_augmentation(name: str = "servo") -> ct.NonlinearIOSystem:
    """Servo augmentation: the integrator ``x_e' = r - x_p`` and the servo state vector.

    Parameters
    ----------
    name : str
        System name.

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
    design model (10) uses its linearisation ``xi - l gamma``.
    """
    check = _no_params("servo_", name)

    def updfcn(t, x, u, params):
        check(params)
        return np.array([u[0] - u[5]])

    def outfcn(t, x, u, params):
        return np.array([u[1], u[2], u[3], u[4], x[0]])

    return ct.nlsys(updfcn, outfcn, name=name, states=["x_e"],
                    inputs=["r", "xi", "gamma", "xi_dot", "gamma_dot", "x_p"], outputs=list(SERVO_SIGNALS))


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
    """
    K = servo_gain(gain, "hinf_gain").K
    return ct.ss(np.zeros((0, 0)), np.zeros((0, 5)), np.zeros((1, 0)), np.array(K),
                 inputs=list(SERVO_SIGNALS), outputs=["u_rc"], name=name)


def current_summer(adaptive: bool = True, name: str = "current") -> ct.InputOutputSystem:
    """Trolley current ``I_t = u_rc - u_ad`` (eq. (18)); ``I_t = u_rc`` without adaptation.

    Parameters
    ----------
    adaptive : bool
        Whether the adaptive signal ``u_ad`` is subtracted.
    name : str
        System name.

    Returns
    -------
    control.InputOutputSystem
        A ``ct.summing_junction`` with inputs ``u_rc`` (and ``u_ad``) [A] and
        output ``I_t`` [A] (positive drives the trolley towards positive xi).
    """
    inputs = ["u_rc", "-u_ad"] if adaptive else ["u_rc"]
    return ct.summing_junction(inputs=inputs, output="I_t", name=name)


def hoist_servo(
    params: CraneParameters | None = None,
    omega: float = 20.0,
    zeta: float = 1.0,
    name: str = "hoist",
) -> ct.NonlinearIOSystem:
    """Hoist servo: gravity compensation, acceleration feedforward and PD on the rope length.

    ``I_h = (m_l (l_ref'' + k_d (l_ref' - l') + k_p (l_ref - l)) - m_p g) / k_tl``
    with ``k_p = omega^2`` and ``k_d = 2 zeta omega``.

    Parameters
    ----------
    params : CraneParameters, optional
        Nominal crane parameters the servo is designed with.
    omega : float
        Natural frequency of the rope-length error dynamics [rad/s]
        (default 20 rad/s: ten times faster than the slowest swing mode at
        the longest rope, so the rope follows its profile closely, while the
        hoist current stays near 1 A).  Block parameter ``hoist_omega``.
    zeta : float
        Damping ratio (default 1, no overshoot).  Block parameter ``hoist_zeta``.
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        No states; inputs ``l``, ``l_dot``, ``l_ref``, ``l_ref_dot``,
        ``l_ref_ddot``; output ``I_h`` [A].  Sign of ``I_h``: a positive
        current pays rope out (it adds ``k_tl I_h / m_l`` to ``l''``, row 3
        of the equations, lowering the load); holding the load at rest needs
        ``I_h = -m_p g / k_tl < 0``.  Block parameters ``hoist_omega`` and
        ``hoist_zeta`` (finite, > 0), declared in ``sys.params``.

    Notes
    -----
    The paper controls the rope by "a typical servo controller" (section 2)
    and omits its design.  With ``gamma = 0`` and a held trolley, row 3 of the
    equations gives ``m_l l'' = k_tl I_h + m_p g``, so this law makes the
    rope-length error obey ``e'' + 2 zeta omega e' + omega^2 e = 0``.
    """
    p = params if params is not None else CraneParameters()
    if not isinstance(p, CraneParameters):
        raise TypeError(f"hoist_servo: params must be a CraneParameters, got {type(p).__name__}")
    P = eq.pack_parameters(p)

    def parse(values):
        w, z = values["hoist_omega"], values["hoist_zeta"]
        for label, v in (("hoist_omega", w), ("hoist_zeta", z)):
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) \
                    or not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: {label} must be a finite number > 0, got {v!r}")
        return float(w), float(z)

    try:
        settings = BlockParams("hoist_", {"hoist_omega": omega, "hoist_zeta": zeta}, name, parse)
    except ValueError as exc:
        raise ValueError(f"hoist_servo: {exc}") from None

    def outfcn(t, x, u, params):
        w, z = settings(params)
        return np.array([eq.hoist_current(P, w, z, u[0], u[1], u[2], u[3], u[4])])

    return ct.nlsys(None, outfcn, name=name,
                    inputs=["l", "l_dot", "l_ref", "l_ref_dot", "l_ref_ddot"], outputs=["I_h"],
                    params=dict(settings.defaults))


def reference_generator(
    position: PositionReference | None = None,
    rope: RopeProfile | None = None,
    name: str = "ref",
) -> ct.NonlinearIOSystem:
    """Reference generators: load position (29) and rope-length profile.

    Parameters
    ----------
    position : PositionReference, optional
        Load-position reference (default: the paper's eq. (29)).
    rope : RopeProfile, optional
        Rope-length profile (default: the package's cycloidal hoist).
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        No states or inputs; outputs ``r`` (= y_ref, eq. (29)) [m],
        ``l_ref`` [m], ``l_ref_dot`` [m/s], ``l_ref_ddot`` [m/s^2].  It reads
        no block parameters (a ``ref_*`` key raises ``KeyError``).  The
        references are kept as ``position_reference`` and ``rope_profile``.
    """
    position = position or PositionReference()
    rope = rope or RopeProfile()
    check = _no_params("ref_", name)

    def outfcn(t, x, u, params):
        check(params)
        l, ld, ldd = rope.value(float(t))
        return np.array([position.value(float(t)), l, ld, ldd])

    sys = ct.nlsys(None, outfcn, name=name, inputs=[],
                   outputs=["r", "l_ref", "l_ref_dot", "l_ref_ddot"])
    sys.position_reference = position
    sys.rope_profile = rope
    return sys


def _bad_l(name: str, l: float, t: float) -> ValueError:
    return ValueError(
        f"{name}: rope length input l = {l!r} m at t = {t!r} is invalid; it must be finite and > 0"
    )


def _crane_params(params: Any, what: str) -> CraneParameters:
    if params is None:
        return CraneParameters()
    if not isinstance(params, CraneParameters):
        raise TypeError(f"{what} must be a CraneParameters, got {type(params).__name__}")
    return params


def reference_model(design: Any, params: CraneParameters | None = None, name: str = "refmodel"
                    ) -> ct.NonlinearIOSystem:
    """Reference model (21) as a ``NonlinearIOSystem``.

    Parameters
    ----------
    design : HinfDesign, MracDesign or ServoGain
        Supplies the gain K of ``A_rm = A_s + B_s K`` in the package's
        convention ``u_rc = K x_s`` (a bare array is refused).
    params : CraneParameters, optional
        The nominal crane of the model (default ``design.params``, else the
        default crane).
    name : str
        System name.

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
    and the fused kernel).  ``l`` is an input so the model follows the
    hoisting rope (frozen-l model evaluated at the current l).
    """
    K = servo_gain(design, "reference_model").K
    p = _crane_params(params if params is not None else getattr(design, "params", None), "reference_model params")
    Pk = eq.pack_parameters(p)
    k0, k1, k2, k3, k4 = (float(v) for v in K[0])
    check = _no_params("refmodel_", name)
    rhs = eq.servo_rhs
    inf = math.inf

    def updfcn(t, x, u, params):
        check(params)
        l = u[1]
        if not (0.0 < l < inf):
            raise _bad_l(name, l, t)
        x0, x1, x2, x3, x4 = x[0], x[1], x[2], x[3], x[4]
        uc = k0 * x0 + k1 * x1 + k2 * x2 + k3 * x3 + k4 * x4
        return np.array(rhs(Pk, l, x0, x1, x2, x3, x4, uc, u[0]))

    sys = ct.nlsys(updfcn, None, name=name, inputs=["r", "l"], states=list(REFMODEL_SIGNALS),
                   outputs=list(REFMODEL_SIGNALS), params={})
    sys.K = K
    sys.crane_params = p
    return sys


def _law(law: str) -> str:
    if law not in ADAPTIVE_LAWS:
        raise ValueError(f"unknown adaptive law {law!r}; valid laws are {list(ADAPTIVE_LAWS)}")
    return law


def adaptive_law(mrac: Any, law: str = "sigma", name: str = "mrac") -> ct.NonlinearIOSystem:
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
    """
    law = _law(law)
    for attr in ("P", "Gamma", "f_cv", "params"):
        if not hasattr(mrac, attr):
            raise TypeError(f"mrac must be a MracDesign; {type(mrac).__name__} has no attribute {attr!r}")
    p = _crane_params(mrac.params, "mrac.params")
    Pm = np.asarray(mrac.P, dtype=float)
    if Pm.shape != (5, 5):
        raise ValueError(f"mrac.P must be 5x5, got shape {Pm.shape}")
    Pk = eq.pack_parameters(p)
    b0 = eq.servo_input_gain(Pk)
    k_tj = float(Pk[eq.P_KTJ])
    PB = np.ascontiguousarray(b0 * Pm[:, 2:4].T)
    defaults: dict[str, Any] = {
        "mrac_Gamma": np.diag(np.asarray(mrac.Gamma, dtype=float)).copy()
        if np.ndim(mrac.Gamma) == 2 else _gamma_diag(mrac.Gamma),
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
        g = _gamma_diag(values["mrac_Gamma"], f"{name}: mrac_Gamma")
        f = _positive(values["mrac_f_cv"], f"{name}: mrac_f_cv")
        if law == "sigma":
            extra = (_positive(values["mrac_sigma"], f"{name}: mrac_sigma", allow_zero=True),)
        elif law == "emod":
            extra = (_positive(values["mrac_sigma_e"], f"{name}: mrac_sigma_e", allow_zero=True),)
        else:
            extra = (_positive(values["mrac_W_max"], f"{name}: mrac_W_max"),
                     _positive(values["mrac_eps"], f"{name}: mrac_eps"))
        return (float(g[0]), float(g[1]), float(g[2]), f) + extra

    settings = BlockParams("mrac_", defaults, name, parse)
    basis = eq.basis_functions
    track = eq.tracking_signal
    inf = math.inf

    def error_signal(t, u):
        l = u[10]
        if not (0.0 < l < inf):
            raise _bad_l(name, l, t)
        return track(PB, l, u[5] - u[0], u[6] - u[1], u[7] - u[2], u[8] - u[3], u[9] - u[4])

    if law == "sigma":
        rate = eq.adaptive_rate

        def updfcn(t, x, u, params):
            g1, g2, g3, f, a = settings(params)
            s = error_signal(t, u)
            f1, f2, f3 = basis(f, k_tj, u[4], u[2])
            return np.array(rate(g1, g2, g3, a, f1, f2, f3, s, x[0], x[1], x[2]))
    elif law == "emod":
        rate = eq.emod_rate

        def updfcn(t, x, u, params):
            g1, g2, g3, f, a = settings(params)
            s = error_signal(t, u)
            f1, f2, f3 = basis(f, k_tj, u[4], u[2])
            return np.array(rate(g1, g2, g3, a, f1, f2, f3, s, x[0], x[1], x[2]))
    else:
        rate = eq.projection_rate

        def updfcn(t, x, u, params):
            g1, g2, g3, f, wm, ep = settings(params)
            s = error_signal(t, u)
            f1, f2, f3 = basis(f, k_tj, u[4], u[2])
            return np.array(rate(g1, g2, g3, wm, ep, f1, f2, f3, s, x[0], x[1], x[2]))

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
    sys.crane_params = p
    return sys
