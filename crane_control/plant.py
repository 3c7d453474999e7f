"""The nonlinear jib crane with rope hoisting and trolley friction, eqs. (1)-(4)."""

from __future__ import annotations

import math

import control as ct
import numpy as np

from . import equations as eq
from ._params import ParamChecker
from .friction import DEFAULT_V_BAND, DEFAULT_V_SMOOTH, friction_model, parse_mode
from .parameters import CraneParameters

__all__ = ["jib_crane", "CRANE_STATES", "CRANE_INPUTS", "CRANE_OUTPUTS"]

CRANE_STATES = ("xi", "gamma", "l", "xi_dot", "gamma_dot", "l_dot")
CRANE_INPUTS = ("I_t", "I_h")
CRANE_OUTPUTS = CRANE_STATES + ("x_p", "F_n", "F_total")


def _check_state(x, u, name: str, t: float) -> None:
    l = x[2]
    if not l > 0.0:
        raise ValueError(
            f"{name}: rope length l = {l!r} m at t = {t:g} s is invalid; the model needs l > 0"
        )
    if not (math.isfinite(u[0]) and math.isfinite(u[1])):
        raise ValueError(f"{name}: non-finite input at t = {t:g} s: I_t = {u[0]!r}, I_h = {u[1]!r}")
    for i in range(6):
        if not math.isfinite(x[i]):
            raise ValueError(f"{name}: non-finite state {CRANE_STATES[i]} = {x[i]!r} at t = {t:g} s")


def jib_crane(
    params: CraneParameters | None = None,
    friction: str = "exact",
    name: str = "crane",
    *,
    v_band: float = DEFAULT_V_BAND,
    v_smooth: float = DEFAULT_V_SMOOTH,
) -> ct.NonlinearIOSystem:
    """Nonlinear jib crane with rope hoisting and trolley friction.

    Parameters
    ----------
    params : CraneParameters, optional
        Physical and friction parameters (defaults when None).
    friction : {"exact", "karnopp", "smooth", "none"}
        Friction law of the trolley joint.
    name : str
        System name.
    v_band : float
        Stick band half-width [m/s] of ``"karnopp"`` (block parameter
        ``crane_v_band``).
    v_smooth : float
        tanh width [m/s] of ``"smooth"`` (block parameter ``crane_v_smooth``).

    Returns
    -------
    control.NonlinearIOSystem
        States ``xi, gamma, l, xi_dot, gamma_dot, l_dot``; inputs ``I_t``
        (trolley current [A]) and ``I_h`` (hoist current [A]); outputs the
        states, ``x_p = xi - l sin(gamma)``, the friction ``F_n`` and
        ``F_total``, the force the joint must carry to hold the trolley.

        Block parameters: ``crane_mode`` (exact friction only: ``None`` or
        ``"auto"`` to infer the mode from the state, or ``"stick"``,
        ``"slip+"``, ``"slip-"`` as set by the event-driven simulator),
        ``crane_v_band``, ``crane_v_smooth``.  Other ``crane_*`` keys and
        keys without a role prefix are rejected.

        The system also carries ``crane_params`` (the CraneParameters),
        ``friction`` (a :class:`~crane_control.friction.FrictionModel`) and
        ``packed_params`` as attributes for the simulators.

    Notes
    -----
    Equations of motion from the Lagrangian (``docs/errata.md``), which
    correct eqs. (1)-(3) of the paper; friction eq. (4).  In exact stick the
    trolley is held: ``xi' = 0`` and ``xi'' = 0`` hold exactly, and
    ``F_n = F_total``.  The equations are the shared scalar functions of
    :mod:`crane_control.equations`.

    Examples
    --------
    >>> import control as ct
    >>> crane = jib_crane(friction="smooth")
    >>> crane.input_labels
    ['I_t', 'I_h']
    """
    p = params if params is not None else CraneParameters()
    if not isinstance(p, CraneParameters):
        raise TypeError(f"params must be a CraneParameters, got {type(p).__name__}")
    fm = friction_model(friction, v_band=v_band, v_smooth=v_smooth)
    P = eq.pack_parameters(p)
    code = fm.code
    # Each variant accepts only the keys it reads, so e.g. a crane_mode given to a
    # smooth-friction crane is an error rather than silently ignored.
    allowed = {"exact": ("crane_mode",), "karnopp": ("crane_v_band",), "smooth": ("crane_v_smooth",),
               "none": ()}[fm.name]
    checker = ParamChecker("crane_", allowed, name)
    default_params = {"crane_mode": None} if fm.hybrid else {}
    if fm.name == "karnopp":
        default_params["crane_v_band"] = fm.reg
    elif fm.name == "smooth":
        default_params["crane_v_smooth"] = fm.reg
    cache = {"params": None, "mode": eq.MODE_AUTO, "reg": fm.reg}

    def settings(params):
        if params is not cache["params"]:
            checker(params)
            mode = parse_mode(params.get("crane_mode")) if fm.hybrid else eq.MODE_AUTO
            if fm.name == "karnopp":
                reg = float(params.get("crane_v_band", fm.reg))
            elif fm.name == "smooth":
                reg = float(params.get("crane_v_smooth", fm.reg))
            else:
                reg = 1.0
            if not (reg > 0.0 and math.isfinite(reg)):
                raise ValueError(f"{name}: the friction velocity scale must be finite and > 0, got {reg!r}")
            cache.update(params=params, mode=mode, reg=reg)
        return cache["mode"], cache["reg"]

    def updfcn(t, x, u, params):
        mode, reg = settings(params)
        _check_state(x, u, name, t)
        r = eq.crane_rhs(P, code, mode, reg, x[0], x[1], x[2], x[3], x[4], x[5], u[0], u[1])
        return np.array(r[:6])

    def outfcn(t, x, u, params):
        mode, reg = settings(params)
        _check_state(x, u, name, t)
        r = eq.crane_rhs(P, code, mode, reg, x[0], x[1], x[2], x[3], x[4], x[5], u[0], u[1])
        x_p = x[0] - x[2] * math.sin(x[1])
        return np.array([x[0], x[1], x[2], x[3], x[4], x[5], x_p, r[6], r[7]])

    sys = ct.nlsys(
        updfcn, outfcn, name=name,
        states=list(CRANE_STATES), inputs=list(CRANE_INPUTS), outputs=list(CRANE_OUTPUTS),
        params=default_params,
    )
    sys.crane_params = p
    sys.friction = fm
    sys.packed_params = P
    return sys
