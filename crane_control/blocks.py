"""Closed-loop blocks and their interconnection (paper section 4, DESIGN.md section 4).

Every block is a python-control system with named signals, so the closed
loop is assembled by ``ct.interconnect`` from the signal names alone:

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
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from . import equations as eq
from ._params import ParamChecker
from .parameters import CraneParameters
from .plant import jib_crane
from .references import PositionReference, RopeProfile

__all__ = [
    "servo_augmentation",
    "hinf_gain",
    "hoist_servo",
    "reference_generator",
    "current_summer",
    "closed_loop",
    "CLOSED_LOOP_OUTPUTS",
    "METHODS",
]

METHODS = ("proposed", "conventional")

SERVO_SIGNALS = [f"x_s[{i}]" for i in range(5)]

#: Outputs of :func:`closed_loop` (the proposed method adds ``u_ad`` and ``W_hat[0..2]``).
CLOSED_LOOP_OUTPUTS = (
    "x_p", "xi", "gamma", "l", "xi_dot", "gamma_dot", "l_dot", "I_t", "I_h", "F_n", "F_total",
    "r", "l_ref", "x_e", "u_rc",
)


def servo_augmentation(name: str = "servo") -> ct.NonlinearIOSystem:
    """Servo augmentation: the integrator ``x_e' = r - x_p`` and the servo state vector.

    Returns
    -------
    control.NonlinearIOSystem
        State ``x_e``; inputs ``r, xi, gamma, xi_dot, gamma_dot, x_p``;
        outputs ``x_s[0..4] = [xi, gamma, xi_dot, gamma_dot, x_e]``.

    Notes
    -----
    Section 3.1: ``e = r - y``, ``x_e = int e dt``.  The block integrates the
    error of the true load position ``x_p = xi - l sin(gamma)``; the linear
    design model (10) uses its linearisation ``xi - l gamma``.
    """
    checker = ParamChecker("servo_", (), name)

    def updfcn(t, x, u, params):
        checker(params)
        return np.array([u[0] - u[5]])

    def outfcn(t, x, u, params):
        return np.array([u[1], u[2], u[3], u[4], x[0]])

    return ct.nlsys(updfcn, outfcn, name=name, states=["x_e"],
                    inputs=["r", "xi", "gamma", "xi_dot", "gamma_dot", "x_p"], outputs=SERVO_SIGNALS)


def hinf_gain(K, name: str = "hinf") -> ct.StateSpace:
    """Static state feedback ``u_rc = K x_s`` (Theorem 1) as a ``ct.StateSpace``.

    Parameters
    ----------
    K : array_like, shape (1, 5) or (5,)
        Gain [A per unit of each servo state], e.g. ``HinfDesign.K``.
    """
    K = np.asarray(getattr(K, "K", K), dtype=float)
    if K.size != 5:
        raise ValueError(f"K must have 5 entries (a 1x5 gain on x_s), got shape {K.shape}")
    if not np.all(np.isfinite(K)):
        raise ValueError(f"K must be finite, got {K}")
    return ct.ss(np.zeros((0, 0)), np.zeros((0, 5)), np.zeros((1, 0)), K.reshape(1, 5),
                 inputs=SERVO_SIGNALS, outputs=["u_rc"], name=name)


def current_summer(adaptive: bool = True, name: str = "current") -> ct.InputOutputSystem:
    """Trolley current ``I_t = u_rc - u_ad`` (eq. (18)); ``I_t = u_rc`` without adaptation."""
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

    Notes
    -----
    The paper controls the rope by "a typical servo controller" (section 2)
    and omits its design.  With ``gamma = 0`` and a held trolley, row 3 of the
    equations gives ``m_l l'' = k_tl I_h + m_p g``, so this law makes the
    rope-length error obey ``e'' + 2 zeta omega e' + omega^2 e = 0``.
    """
    p = params if params is not None else CraneParameters()
    for label, v in (("omega", omega), ("zeta", zeta)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"hoist_servo: {label} must be finite and > 0, got {v!r}")
    checker = ParamChecker("hoist_", ("hoist_omega", "hoist_zeta"), name)
    P = eq.pack_parameters(p)

    def outfcn(t, x, u, params):
        checker(params)
        w = params.get("hoist_omega", omega)
        z = params.get("hoist_zeta", zeta)
        return np.array([eq.hoist_current(P, w, z, u[0], u[1], u[2], u[3], u[4])])

    return ct.nlsys(None, outfcn, name=name,
                    inputs=["l", "l_dot", "l_ref", "l_ref_dot", "l_ref_ddot"], outputs=["I_h"],
                    params={"hoist_omega": omega, "hoist_zeta": zeta})


def reference_generator(
    position: PositionReference | None = None,
    rope: RopeProfile | None = None,
    name: str = "ref",
) -> ct.NonlinearIOSystem:
    """Reference generators: load position (29) and rope-length profile.

    Returns
    -------
    control.NonlinearIOSystem
        No states or inputs; outputs ``r`` (= y_ref, eq. (29)), ``l_ref``,
        ``l_ref_dot``, ``l_ref_ddot``.
    """
    position = position or PositionReference()
    rope = rope or RopeProfile()

    def outfcn(t, x, u, params):
        l, ld, ldd = rope.value(float(t))
        return np.array([position.value(float(t)), l, ld, ldd])

    sys = ct.nlsys(None, outfcn, name=name, inputs=[],
                   outputs=["r", "l_ref", "l_ref_dot", "l_ref_ddot"])
    sys.position_reference = position
    sys.rope_profile = rope
    return sys


def closed_loop(scenario=None, method: str = "proposed", friction: str | None = None,
                name: str | None = None, *, hinf=None, mrac=None) -> ct.InterconnectedSystem:
    """The crane's closed loop, assembled with ``ct.interconnect``.

    Parameters
    ----------
    scenario : Scenario, optional
        The choices of the run (default :func:`~crane_control.paper_scenario`).
    method : {"proposed", "conventional"}
        ``"proposed"``: H∞ feedback plus MRAC (eqs. (18)-(22));
        ``"conventional"``: H∞ feedback only.  Both use the same gain K.
    friction : {"exact", "karnopp", "smooth", "none"}, optional
        Friction law of the plant (default: the scenario's).  The exact law
        needs :func:`~crane_control.simulate` (event-driven); the others run
        in ``ct.input_output_response`` directly.
    name : str, optional
        System name (default ``"<method>_loop"``).
    hinf, mrac : HinfDesign, MracDesign, optional
        Designs to use instead of the scenario's (``mrac`` is ignored for
        the conventional method).

    Returns
    -------
    control.InterconnectedSystem
        No external inputs; outputs ``CLOSED_LOOP_OUTPUTS`` and, for the
        proposed method, ``u_ad`` and ``W_hat[0..2]``.  States are named
        ``<block>_<state>`` (``crane_xi``, ``servo_x_e``, ``refmodel_x_r[0]``,
        ``mrac_W_hat[0]``, ...).  Attributes ``scenario``, ``method``,
        ``hinf`` and ``mrac`` record what it was built from.
    """
    from .scenario import paper_scenario

    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {list(METHODS)}")
    scenario = scenario if scenario is not None else paper_scenario()
    friction = friction if friction is not None else scenario.friction
    if hinf is None or (method == "proposed" and mrac is None):
        d_hinf, d_mrac = scenario.designs()
        hinf = hinf if hinf is not None else d_hinf
        mrac = mrac if mrac is not None else d_mrac
    # The crane is the true plant; the controller blocks only know the nominal crane.
    p = scenario.params
    nominal = scenario.nominal_params
    crane = jib_crane(p, friction=friction, name="crane", v_band=scenario.v_band, v_smooth=scenario.v_smooth)
    blocks = [
        crane,
        servo_augmentation(),
        hinf_gain(hinf.K),
        hoist_servo(nominal, omega=scenario.hoist_omega, zeta=scenario.hoist_zeta),
        reference_generator(scenario.position_reference, scenario.rope),
    ]
    outputs = list(CLOSED_LOOP_OUTPUTS)
    if method == "proposed":
        from .mrac import adaptive_law, reference_model

        blocks += [reference_model(hinf, nominal, name="refmodel"),
                   adaptive_law(mrac, law=scenario.adaptive_law, name="mrac"),
                   current_summer(adaptive=True)]
        outputs += ["u_ad", "W_hat[0]", "W_hat[1]", "W_hat[2]"]
    else:
        blocks.append(current_summer(adaptive=False))
    outlist = ["servo.x_s[4]" if s == "x_e" else s for s in outputs]
    sys = ct.interconnect(blocks, inplist=[], outlist=outlist, outputs=outputs,
                          name=name or f"{method}_loop", warn_duplicate=False)
    sys.scenario = scenario
    sys.method = method
    sys.hinf = hinf
    sys.mrac = mrac if method == "proposed" else None
    return sys
