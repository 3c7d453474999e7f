"""The closed loop of a scenario and the one front door for simulating it.

:func:`closed_loop` assembles the blocks of :mod:`crane_control.plant` and
:mod:`crane_control.blocks` with ``ct.interconnect``; :func:`simulate` runs a
scenario's closed loop with the fused kernel (``engine="fast"``, the default)
or with the interconnected blocks (``engine="blocks"``: the event-driven
:func:`~crane_control.simulate_hybrid` for exact friction,
``ct.input_output_response`` for the regularised laws).  Both return a
:class:`~crane_control.CraneResponse`.
"""

from __future__ import annotations

import math
import time
import warnings
from typing import Any

import control as ct
import numpy as np

from ._params import check_system_params
from .blocks import (
    METHODS,
    adaptive_law,
    closed_loop_outputs,
    current_summer,
    hinf_gain,
    hoist_servo,
    reference_generator,
    reference_model,
    servo_augmentation,
)
from .friction import FRICTION_VARIANTS, mode_trace
from .gains import servo_gain
from .hybrid import StateBounds, simulate_hybrid
from .kernel import simulate_fast
from .plant import jib_crane
from .response import CraneResponse
from .scenario import PolytopeExitWarning, Scenario, paper_scenario

__all__ = ["simulate", "closed_loop", "initial_state", "ENGINES"]

#: Simulation engines of :func:`simulate`.
ENGINES = ("fast", "blocks")

_EXIT_POLICIES = ("warn", "raise", "ignore")


def _check_friction(friction: Any) -> str:
    if not isinstance(friction, str) or friction not in FRICTION_VARIANTS:
        raise ValueError(f"unknown friction {friction!r}; valid: {list(FRICTION_VARIANTS)}")
    return friction


def _check_method(method: Any) -> str:
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {list(METHODS)}")
    return method


def _resolve_designs(scenario: Any, method: str, hinf: Any, mrac: Any) -> tuple[Any, Any]:
    """The gain (a design or ServoGain, never a bare array) and the MRAC design of a run."""
    if hinf is not None:
        servo_gain(hinf, "hinf")  # refuses a bare array before any design is computed
    if hinf is None or (method == "proposed" and mrac is None):
        d_hinf, d_mrac = scenario.designs()
        hinf = hinf if hinf is not None else d_hinf
        mrac = mrac if mrac is not None else d_mrac
    return hinf, (mrac if method == "proposed" else None)


def closed_loop(scenario: Scenario | None = None, method: str = "proposed", friction: str | None = None,
                name: str | None = None, *, hinf: Any = None, mrac: Any = None) -> ct.InterconnectedSystem:
    """The crane's closed loop, assembled with ``ct.interconnect``.

    Parameters
    ----------
    scenario : Scenario, optional
        The choices of the run (default :func:`~crane_control.paper_scenario`).
        Read duck-typed: ``params``, ``nominal_params``, ``friction``,
        ``v_band``, ``v_smooth``, ``hoist_omega``, ``hoist_zeta``,
        ``position_reference``, ``rope``, ``adaptive_law`` and ``designs()``.
    method : {"proposed", "conventional"}
        ``"proposed"``: H∞ feedback plus MRAC (eqs. (18)-(22));
        ``"conventional"``: H∞ feedback only.  Both use the same gain K.
    friction : {"exact", "karnopp", "smooth", "none"}, optional
        Friction law of the plant (default: the scenario's).  The exact law
        needs the event-driven :func:`~crane_control.simulate_hybrid` (or
        :func:`simulate`); the others run in ``ct.input_output_response``.
    name : str, optional
        System name (default ``"<method>_loop"``).
    hinf : HinfDesign or ServoGain, optional
        Gain to use instead of the scenario's design, in the package's
        convention ``u_rc = K x_s``; a python-control gain enters as
        ``ServoGain.from_python_control(K)``.  A bare array is refused.
    mrac : MracDesign, optional
        Adaptive design instead of the scenario's (ignored for the
        conventional method).

    Returns
    -------
    control.InterconnectedSystem
        No external inputs; outputs ``closed_loop_outputs(method)``
        (:data:`~crane_control.blocks.CLOSED_LOOP_OUTPUTS`, plus ``u_ad`` and
        ``W_hat[0..2]`` for the proposed method).  States are named
        ``<block>_<state>`` (``crane_xi``, ``servo_x_e``, ``refmodel_x_r[0]``,
        ``mrac_W_hat[0]``, ...).  ``sys.params`` lists every block parameter
        with its default (``crane_m_p``, ..., ``hoist_omega``, ``mrac_Gamma``,
        ...).  Attributes ``scenario``, ``method``, ``friction``, ``hinf`` and
        ``mrac`` record what it was built from.

    Raises
    ------
    ValueError
        For an unknown method or friction (before any design is computed).
    TypeError
        For a bare-array gain.
    """
    method = _check_method(method)
    if friction is not None:
        _check_friction(friction)
    scenario = scenario if scenario is not None else paper_scenario()
    friction = _check_friction(friction if friction is not None else scenario.friction)
    hinf, mrac = _resolve_designs(scenario, method, hinf, mrac)
    # The crane is the true plant; the controller blocks only know the nominal crane.
    nominal = scenario.nominal_params
    blocks = [
        jib_crane(scenario.params, friction=friction, name="crane", v_band=scenario.v_band,
                  v_smooth=scenario.v_smooth),
        servo_augmentation(),
        hinf_gain(hinf),
        hoist_servo(nominal, omega=scenario.hoist_omega, zeta=scenario.hoist_zeta),
        reference_generator(scenario.position_reference, scenario.rope),
    ]
    if method == "proposed":
        blocks += [reference_model(hinf, nominal, name="refmodel"),
                   adaptive_law(mrac, law=scenario.adaptive_law, name="mrac"),
                   current_summer(adaptive=True)]
    else:
        blocks.append(current_summer(adaptive=False))
    outputs = list(closed_loop_outputs(method))
    outlist = ["servo.x_s[4]" if s == "x_e" else s for s in outputs]
    sys = ct.interconnect(blocks, inplist=[], outlist=outlist, outputs=outputs,
                          name=name or f"{method}_loop", warn_duplicate=False)
    sys.scenario = scenario
    sys.method = method
    sys.friction = friction
    sys.hinf = hinf
    sys.mrac = mrac
    return sys


def initial_state(sys: ct.InterconnectedSystem, scenario: Scenario) -> np.ndarray:
    """Initial closed-loop state: trolley at 0, load at rest, rope at its initial length.

    Every other state (servo integrator, reference model, adaptive weights)
    starts at zero.
    """
    x0 = np.zeros(sys.nstates)
    x0[sys.find_state("crane_l")] = scenario.rope.value(0.0)[0]
    return x0


def simulate(
    scenario: Scenario | None = None,
    method: str = "proposed",
    engine: str = "fast",
    *,
    friction: str | None = None,
    timepts=None,
    rtol: float | None = None,
    atol: float | None = None,
    solver_method: str | None = None,
    max_step: float | None = None,
    hinf: Any = None,
    mrac: Any = None,
    params: dict | None = None,
    on_polytope_exit: str | None = None,
) -> CraneResponse:
    """Simulate the closed loop of a scenario.

    Parameters
    ----------
    scenario : Scenario, optional
        Default :func:`~crane_control.paper_scenario`.
    method : {"proposed", "conventional"}
        H∞ + MRAC, or H∞ only (same gain K).
    engine : {"fast", "blocks"}
        ``"fast"`` (default) runs the fused kernel of
        :mod:`crane_control.kernel` (the same shared equations, compiled with
        numba when installed, one compiled call per run); ``"blocks"`` runs
        the ``ct.interconnect`` closed loop of :func:`closed_loop`.  The two
        are pinned to each other by tests.
    friction : {"exact", "karnopp", "smooth", "none"}, optional
        Override the scenario's friction law.  On the block path ``"exact"``
        runs the event-driven :func:`~crane_control.simulate_hybrid`; the
        regularised variants run in ``ct.input_output_response``.
    timepts : array_like, optional
        Output times (default ``scenario.timepts``).
    rtol, atol, solver_method, max_step : optional
        Integration settings (defaults from the scenario).
    hinf : HinfDesign or ServoGain, optional
        Gain instead of the scenario's design (a bare array is refused:
        see :mod:`crane_control.gains`).
    mrac : MracDesign, optional
        Adaptive design instead of the scenario's.
    params : dict, optional
        Block parameters of the run (engine "blocks" only), e.g.
        ``{"crane_m_p": 1.0, "hoist_omega": 15.0}``.
    on_polytope_exit : {"warn", "raise", "ignore"}, optional
        Override the scenario's reaction when the rope leaves ``l_range``.

    Returns
    -------
    CraneResponse
        Outputs ``closed_loop_outputs(method)``: ``x_p, xi, gamma, l, xi_dot,
        gamma_dot, l_dot, I_t, I_h, F_n, F_total, r, l_ref, x_e, u_rc`` (+
        ``u_ad, W_hat[0..2]`` for the proposed method); ``friction_mode`` as
        an attribute (0 stick, +1/-1 slip; for the regularised variants
        decided from the velocity by :func:`~crane_control.friction.mode_trace`);
        ``scenario``, ``method``, ``engine``, ``friction``, ``hinf``,
        ``mrac``, ``switch_times``, ``switch_modes``, ``nfev``,
        ``wall_time``, ``l_bounds``.  A run that diverges (non-finite state,
        state outside ``StateBounds.from_scenario(scenario)``) has ``success=False`` and a
        ``message`` saying when and why.

    Raises
    ------
    ValueError
        For an unknown method, engine or friction, or a rope leaving the
        polytope with ``on_polytope_exit="raise"``.
    TypeError
        For a bare-array gain.

    Notes
    -----
    Section 4 of the paper; the exact friction law (4) is integrated mode by
    mode with events at every switch (see :mod:`crane_control.hybrid`).
    """
    method = _check_method(method)
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; valid: {list(ENGINES)}")
    if friction is not None:
        _check_friction(friction)
    scenario = scenario if scenario is not None else paper_scenario()
    friction = _check_friction(friction if friction is not None else scenario.friction)
    exit_policy = on_polytope_exit or scenario.on_polytope_exit
    if exit_policy not in _EXIT_POLICIES:
        raise ValueError(f"on_polytope_exit = {exit_policy!r}; valid: {list(_EXIT_POLICIES)}")
    if params and engine != "blocks":
        raise ValueError("params (block parameters) apply to engine='blocks'; the fast kernel reads the scenario")
    T = scenario.timepts if timepts is None else np.asarray(timepts, dtype=float)
    rtol = scenario.rtol if rtol is None else rtol
    atol = scenario.atol if atol is None else atol
    solver_method = solver_method or scenario.method
    max_step = scenario.max_step if max_step is None else max_step
    hinf, mrac = _resolve_designs(scenario, method, hinf, mrac)

    if engine == "fast":
        resp = simulate_fast(scenario, method, hinf=hinf, mrac=mrac, friction=friction, timepts=T,
                             rtol=rtol, atol=atol, max_step=max_step, solver_method=solver_method)
        _check_polytope(resp, scenario, exit_policy)
        return resp

    sys = closed_loop(scenario, method=method, friction=friction, hinf=hinf, mrac=mrac)
    check_system_params(sys, params)
    x0 = initial_state(sys, scenario)
    start = time.perf_counter()
    if friction == "exact":
        resp = simulate_hybrid(sys, T, None, x0, params=params, method=solver_method, rtol=rtol, atol=atol,
                               max_step=max_step, bounds=StateBounds.from_scenario(scenario))
    else:
        resp = _regularised_response(sys, scenario, friction, T, x0, params, solver_method, rtol, atol, max_step)
    resp.wall_time = time.perf_counter() - start
    resp.title = f"{method} ({friction} friction)"
    resp.scenario = scenario
    resp.method = method
    resp.engine = engine
    resp.friction = friction
    resp.hinf = hinf
    resp.mrac = mrac
    _check_polytope(resp, scenario, exit_policy)
    return resp


def _regularised_response(sys, scenario, friction, T, x0, params, solver_method, rtol, atol,
                          max_step) -> CraneResponse:
    """Run a regularised-friction loop in ``ct.input_output_response`` and wrap it as a CraneResponse."""
    T = np.asarray(T, dtype=float)
    labels = dict(output_labels=list(sys.output_labels), state_labels=list(sys.state_labels),
                  input_labels=list(sys.input_labels))
    try:
        base = ct.input_output_response(
            sys, T, 0.0, x0, params=params or {}, solve_ivp_method=solver_method,
            solve_ivp_kwargs={"rtol": rtol, "atol": atol, "max_step": max_step},
        )
    except ValueError as exc:  # a block refused the state (non-finite, l <= 0)
        nan = np.full((sys.noutputs, T.size), np.nan)
        return CraneResponse(T, nan, np.full((sys.nstates, T.size), np.nan), np.zeros((0, T.size)),
                             **labels, success=False, message=f"{sys.name}: run stopped: {exc}",
                             sysname=sys.name, params=params or {})
    Y = np.asarray(base.outputs).reshape(sys.noutputs, -1)
    xi_dot = Y[sys.find_output("xi_dot")]
    F_total = Y[sys.find_output("F_total")]
    f_s = float((params or {}).get("crane_f_s", scenario.params.f_s))
    band = scenario.v_band if friction == "karnopp" else 0.0
    success, message = bool(base.success), str(base.message or "")
    bounds = StateBounds.from_scenario(scenario)
    out = {s: Y[sys.find_output(s)] for s in ("xi", "gamma", "l")}
    bad = (~np.all(np.isfinite(Y), axis=0) | (np.abs(out["gamma"]) >= bounds.gamma_max)
           | (out["l"] <= bounds.l_min) | (np.abs(out["xi"]) >= bounds.xi_max))
    mode = mode_trace(f_s, np.nan_to_num(xi_dot), np.nan_to_num(F_total), band)
    X = np.array(base.states, dtype=float)
    if bad.any():
        i = int(np.argmax(bad))
        success = False
        message = (f"{sys.name}: run left its physical bounds at t = {T[i]:.6g} s "
                   f"(xi = {out['xi'][i]:.4g} m, gamma = {out['gamma'][i]:.4g} rad, l = {out['l'][i]:.4g} m; "
                   f"{bounds})")
        Y, X = Y.copy(), X.copy()
        Y[:, i + 1:] = X[:, i + 1:] = mode[i + 1:] = np.nan  # as the event-driven path: NaN after the failure
    return CraneResponse(
        base.time, Y, X, np.zeros((0, T.size)), **labels, friction_mode=mode,
        success=success, message=message, sysname=sys.name, params=params or {},
    )


def _check_polytope(resp: ct.TimeResponseData, scenario: Scenario, policy: str) -> None:
    l = np.asarray(resp.outputs[resp.output_labels.index("l")])
    lo, hi = scenario.l_range
    finite = l[np.isfinite(l)]
    if finite.size == 0:
        resp.l_bounds = (math.nan, math.nan)
        return
    l_min, l_max = float(np.min(finite)), float(np.max(finite))
    resp.l_bounds = (l_min, l_max)
    if l_min >= lo and l_max <= hi or policy == "ignore" or not getattr(resp, "success", True):
        return  # a failed run says why in its message; its rope excursion is a consequence
    msg = (f"the rope length left the design polytope: l in [{l_min:.4g}, {l_max:.4g}] m, "
           f"l_range = [{lo:g}, {hi:g}] m; the H∞ certificate does not cover this run")
    if policy == "raise":
        raise ValueError(msg)
    warnings.warn(msg, PolytopeExitWarning, stacklevel=3)
