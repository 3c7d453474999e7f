"""The nonlinear jib crane with rope hoisting and trolley friction, eqs. (1)-(4)."""

from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np

from . import equations as eq
from ._params import BlockParams
from ._validation import crane_parameters
from .friction import (
    DEFAULT_V_BAND,
    DEFAULT_V_SMOOTH,
    ExactFrictionWarning,
    FrictionModel,
    friction_model,
    parse_mode,
)
from .parameters import CraneParameters

__all__ = ["jib_crane", "crane_param_defaults", "CRANE_STATES", "CRANE_INPUTS", "CRANE_OUTPUTS"]

CRANE_STATES = ("xi", "gamma", "l", "xi_dot", "gamma_dot", "l_dot")
CRANE_INPUTS = ("I_t", "I_h")
CRANE_OUTPUTS = CRANE_STATES + ("x_p", "F_n", "F_total")

PREFIX = "crane_"

# The block parameter holding each friction variant's velocity scale.
_REG_KEY = {"karnopp": "crane_v_band", "smooth": "crane_v_smooth"}


def crane_param_defaults(crane: CraneParameters, friction: FrictionModel) -> dict[str, object]:
    """The block parameters of a crane and their defaults.

    ``crane_<field>`` for every :class:`CraneParameters` field, plus
    ``crane_mode`` (exact friction), ``crane_v_band`` (karnopp) or
    ``crane_v_smooth`` (smooth): each variant declares only the key it reads,
    so e.g. a ``crane_mode`` given to a smooth-friction crane is an error
    rather than silently ignored.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.plant import crane_param_defaults
    >>> defaults = crane_param_defaults(cc.CraneParameters(), cc.friction_model("karnopp"))
    >>> defaults["crane_f_c"], defaults["crane_v_band"], "crane_mode" in defaults
    (2.2, 0.0001, False)
    >>> defaults == cc.jib_crane(friction="karnopp").params
    True
    """
    d: dict[str, object] = {PREFIX + f: getattr(crane, f) for f in CraneParameters.field_names()}
    if friction.hybrid:
        d["crane_mode"] = None
    if friction.name in _REG_KEY:
        d[_REG_KEY[friction.name]] = friction.reg
    return d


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
    crane: CraneParameters | None = None,
    friction: str = "exact",
    name: str = "crane",
    *,
    v_band: float = DEFAULT_V_BAND,
    v_smooth: float = DEFAULT_V_SMOOTH,
) -> ct.NonlinearIOSystem:
    """Nonlinear jib crane with rope hoisting and trolley friction.

    Parameters
    ----------
    crane : CraneParameters, optional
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
        (trolley current [A], positive pushes the trolley towards positive
        ``xi``) and ``I_h`` (hoist current [A], positive pays rope out:
        holding the load needs ``I_h = -m_p g / k_tl``); outputs the
        states, ``x_p = xi - l sin(gamma)``, the friction ``F_n`` and
        ``F_total``, the force the joint must carry to hold the trolley.

        Block parameters (``params=`` of ``ct.input_output_response`` or
        of :func:`~crane_control.simulate_hybrid`; ``sys.params`` lists them
        with their defaults): ``crane_<field>`` for every
        :class:`CraneParameters` field (``crane_m_p``, ``crane_f_s``,
        ``crane_f_c``, ``crane_f_v``, ``crane_m_t``, ...), validated as a
        whole by :class:`CraneParameters`; ``crane_mode`` (exact friction
        only: ``None`` or ``"auto"`` to infer the mode from the state, or
        ``"stick"``, ``"slip+"``, ``"slip-"`` as set by the event-driven
        simulator); ``crane_v_band`` (karnopp only); ``crane_v_smooth``
        (smooth only).  Another ``crane_*`` key raises ``KeyError`` naming
        the valid ones; keys of other blocks are ignored.

        The system also carries ``crane_params`` (the CraneParameters it was
        built with), ``friction`` (a
        :class:`~crane_control.friction.FrictionModel`), ``packed_params``
        and ``block_params`` (``block_params(params)`` returns the packed
        parameter vector, friction mode and velocity scale a params dict
        selects) as attributes for the simulators.

    Warns
    -----
    ExactFrictionWarning
        Once per block, when an exact-friction crane's dynamics are evaluated
        with ``crane_mode`` None/"auto", i.e. outside the event-driven
        simulator (see :class:`~crane_control.friction.ExactFrictionWarning`).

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
    p = crane_parameters(crane, "crane")
    fm = friction_model(friction, v_band=v_band, v_smooth=v_smooth)
    code = fm.code
    defaults = crane_param_defaults(p, fm)
    fields = CraneParameters.field_names()

    def parse(values):
        changes = {f: values[PREFIX + f] for f in fields if values[PREFIX + f] is not getattr(p, f)}
        try:
            crane = p.replace(**changes) if changes else p
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"{name}: {exc}") from exc
        mode = parse_mode(values["crane_mode"]) if fm.hybrid else eq.MODE_AUTO
        reg = float(values.get(_REG_KEY.get(fm.name, ""), fm.reg))
        if not (reg > 0.0 and math.isfinite(reg)):
            raise ValueError(f"{name}: the friction velocity scale must be finite and > 0, got {reg!r}")
        return eq.pack_parameters(crane), mode, reg

    settings = BlockParams(PREFIX, defaults, name, parse)
    warned = [not fm.hybrid]

    def updfcn(t, x, u, params):
        P, mode, reg = settings(params)
        if mode == eq.MODE_AUTO and not warned[0]:
            warned[0] = True
            warnings.warn(
                f"{name}: exact friction integrated with crane_mode None/'auto' (the mode inferred from the "
                "state at every call); a general-purpose integrator such as ct.input_output_response grinds "
                "through the stick-slip discontinuity (minutes for a closed loop). Use "
                "crane_control.simulate_hybrid (or simulate), or friction 'karnopp'/'smooth'",
                ExactFrictionWarning, stacklevel=2,
            )
        _check_state(x, u, name, t)
        r = eq.crane_rhs(P, code, mode, reg, x[0], x[1], x[2], x[3], x[4], x[5], u[0], u[1])
        return np.array(r[:6])

    def outfcn(t, x, u, params):
        P, mode, reg = settings(params)
        _check_state(x, u, name, t)
        r = eq.crane_rhs(P, code, mode, reg, x[0], x[1], x[2], x[3], x[4], x[5], u[0], u[1])
        x_p = x[0] - x[2] * math.sin(x[1])
        return np.array([x[0], x[1], x[2], x[3], x[4], x[5], x_p, r[6], r[7]])

    sys = ct.nlsys(
        updfcn, outfcn, name=name,
        states=list(CRANE_STATES), inputs=list(CRANE_INPUTS), outputs=list(CRANE_OUTPUTS),
        params=defaults,
    )
    sys.crane_params = p
    sys.friction = fm
    sys.packed_params = settings.default_settings[0]
    sys.block_params = settings
    return sys
