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
from .baselines import reference_rate
from .blocks import (
    REFMODEL_SIGNALS,
    adaptive_law,
    coulomb_feedforward,
    current_summer,
    hinf_gain,
    hoist_servo,
    reference_generator,
    reference_model,
    scheduled_adaptive_law,
    scheduled_gain,
    scheduled_reference_model,
    servo_augmentation,
)
from .feedforward import check_feedforward, reference_feedforward, resolve_feedforward
from .friction import FRICTION_VARIANTS, mode_trace
from .hybrid import StateBounds, simulate_hybrid
from .kernel import simulate_fast
from .methods import FEEDFORWARD_OUTPUTS, check_method, closed_loop_outputs, method_setup
from .plant import jib_crane
from .references import TransferReference
from .response import CraneResponse, signal_labels
from .scenario import EXIT_POLICIES, PolytopeExitWarning, RateBoundWarning, Scenario, paper_scenario

__all__ = ["simulate", "closed_loop", "initial_state", "ENGINES"]

#: Simulation engines of :func:`simulate`.
ENGINES = ("fast", "blocks")

def _check_friction(friction: Any) -> str:
    if not isinstance(friction, str) or friction not in FRICTION_VARIANTS:
        raise ValueError(f"unknown friction {friction!r}; valid: {list(FRICTION_VARIANTS)}")
    return friction


def closed_loop(scenario: Scenario | None = None, method: str = "proposed", friction: str | None = None,
                name: str | None = None, *, hinf: Any = None, mrac: Any = None,
                feedforward: Any = None) -> ct.InterconnectedSystem:
    """The crane's closed loop, assembled with ``ct.interconnect``.

    Parameters
    ----------
    scenario : Scenario, optional
        The choices of the run (default :func:`~crane_control.paper_scenario`).
        Read duck-typed: ``crane``, ``nominal_crane``, ``friction``,
        ``v_band``, ``v_smooth``, ``hoist_omega``, ``hoist_zeta``,
        ``position_reference``, ``rope``, ``adaptive_law`` and ``designs()``.
    method : str
        One of :data:`~crane_control.methods.METHODS` (parts in
        :mod:`crane_control.methods`).  ``"proposed"``: H∞ feedback plus
        MRAC (eqs. (18)-(22)); ``"conventional"``: H∞ feedback only (the
        same gain K); ``"lqr"``: the LQR servo gain; ``"zvd"``: the H∞ gain
        tracking the ZVD-shaped reference; ``"coulomb_ff"``: the H∞ gain plus
        the static Coulomb feedforward ``I_t = u_rc + u_ff`` (the reference
        block then also gives ``r_dot``); ``"scheduled_hinf"``: the
        scheduled gain ``u_rc = K(l) x_s`` alone; ``"scheduled"``: ``K(l)``
        plus the MRAC of :mod:`crane_control.scheduled_mrac`
        (:func:`~crane_control.blocks.scheduled_reference_model` and the
        dead-zone law :func:`~crane_control.blocks.scheduled_adaptive_law`
        with ``P(l) = X(l)⁻¹``).
    friction : {"exact", "karnopp", "smooth", "none"}, optional
        Friction law of the plant (default: the scenario's).  The exact law
        needs the event-driven :func:`~crane_control.simulate_hybrid` (or
        :func:`simulate`); the others run in ``ct.input_output_response``.
    name : str, optional
        System name (default ``"<method>_loop"``).
    hinf : HinfDesign, ServoGain or LpvDesign, optional
        Gain to use instead of the method's design, in the package's
        convention ``u_rc = K x_s``; a python-control gain enters as
        ``ServoGain.from_python_control(K)``.  A bare array is refused.
        ``"scheduled_hinf"`` takes an ``LpvDesign`` or ``ScheduledGain``,
        ``"scheduled"`` an ``LpvDesign``.
    mrac : MracDesign or ScheduledMracDesign, optional
        Adaptive design instead of the scenario's (ignored for the
        non-adaptive methods).
    feedforward : None, bool or dict, optional
        The two-degree-of-freedom reference feedforward of
        :mod:`crane_control.feedforward`: ``True`` (its defaults) or a dict
        of :func:`~crane_control.feedforward.reference_feedforward` keywords
        (``omega``, ``f_c``, ``f_v``, ``v_band``) and ``current_limit`` [A]
        adds the block ``nominal`` (output ``u_ff``,
        ``I_t = u_rc (- u_ad) + u_ff``); for the adaptive methods its nominal
        state ``x_s*`` replaces the reference model (``x_r = x_s*``).  Without
        ``omega`` a prefiltered reference gets the largest bandwidth up to
        ``sqrt(g/l_min)`` whose nominal current, friction included, stays
        within the drive's limit
        (:func:`~crane_control.feedforward.drive_limited_bandwidth`; default
        limit :func:`~crane_control.feedforward.default_current_limit`, 3 A on
        the laboratory crane); the loop's ``feedforward`` attribute and the
        response's record the bandwidth used.  Not with ``"coulomb_ff"`` (its
        own ``u_ff``).

    Returns
    -------
    control.InterconnectedSystem
        No external inputs; outputs ``closed_loop_outputs(method)``
        (:data:`~crane_control.methods.CLOSED_LOOP_OUTPUTS`, plus ``u_ad`` and
        ``W_hat[0..2]`` for the adaptive methods, ``u_ff`` for ``"coulomb_ff"``).  States are named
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

    Examples
    --------
    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.simulate import initial_state
    >>> scenario = cc.paper_scenario(friction="none")
    >>> loop = cc.closed_loop(scenario, "conventional")
    >>> loop.ninputs, loop.state_labels[-1]
    (0, 'servo_x_e')
    >>> loop.output_labels == list(cc.methods.closed_loop_outputs("conventional"))
    True
    >>> loop.params["hoist_omega"], loop.params["crane_f_s"]
    (20.0, 2.3)

    Without stick-slip the loop runs in ``ct.input_output_response``, with
    block parameters in the shared ``params`` dict:

    >>> T = np.linspace(0.0, 1.0, 101)
    >>> resp = ct.input_output_response(loop, T, 0.0, initial_state(loop, scenario),
    ...                                 params={"hoist_omega": 15.0})
    >>> print(f"x_p(1 s) = {resp.outputs[loop.find_output('x_p'), -1]:.3f} m")
    x_p(1 s) = 0.014 m
    """
    method = check_method(method)
    if friction is not None:
        _check_friction(friction)
    scenario = scenario if scenario is not None else paper_scenario()
    friction = _check_friction(friction if friction is not None else scenario.friction)
    two_dof = check_feedforward(feedforward, method)
    setup = method_setup(scenario, method, hinf, mrac)
    hinf, mrac = setup.hinf, setup.mrac
    # The crane is the true plant; the controller blocks only know the nominal crane.
    nominal = scenario.nominal_crane
    two_dof = resolve_feedforward(two_dof, setup.position, scenario.rope, nominal, scenario.l_range, scenario.horizon)
    feedforward = setup.ff_f_c is not None
    blocks = [
        jib_crane(scenario.crane, friction=friction, name="crane", v_band=scenario.v_band,
                  v_smooth=scenario.v_smooth),
        servo_augmentation(tracked=setup.tracked),  # the design's servo integrator
        scheduled_gain(setup.gain) if setup.scheduled else hinf_gain(setup.gain),
        reference_generator(setup.position, scenario.rope,
                            rate=reference_rate(setup.position) if feedforward else None),
    ]
    hoist = hoist_servo(nominal, omega=scenario.hoist_omega, zeta=scenario.hoist_zeta,
                        omega_i=scenario.hoist_omega_i)
    blocks.insert(3, hoist)
    if feedforward:
        blocks.append(coulomb_feedforward(nominal, setup.ff_f_c, v_band=setup.ff_v_band))
    if two_dof is not None:
        # the nominal x_s* is the adaptive law's reference trajectory x_r (feedforward module notes)
        # a transfer is C^4: the nominal takes its own derivatives; eq. (29) (only C^2) and shaped ones are prefiltered
        exact = setup.position if isinstance(setup.position, TransferReference) else None
        blocks.append(reference_feedforward(setup.gain, nominal, scenario.rope, l_range=scenario.l_range,
                                            position=exact, tracked=setup.tracked, **two_dof))
        if method == "scheduled":
            blocks += [scheduled_adaptive_law(mrac, name="mrac"), current_summer(adaptive=True, feedforward=True)]
        elif setup.adaptive:
            blocks += [adaptive_law(mrac, law=scenario.adaptive_law, name="mrac"),
                       current_summer(adaptive=True, feedforward=True)]
        else:
            blocks.append(current_summer(adaptive=False, feedforward=True))
    elif method == "scheduled":
        # P(l) = X(l)^-1 and the dead-zone law
        blocks += [scheduled_reference_model(mrac, nominal, name="refmodel", tracked=setup.tracked),
                   scheduled_adaptive_law(mrac, name="mrac"),
                   current_summer(adaptive=True)]
    elif setup.adaptive:
        blocks += [reference_model(setup.gain, nominal, name="refmodel", tracked=setup.tracked),
                   adaptive_law(mrac, law=scenario.adaptive_law, name="mrac"),
                   current_summer(adaptive=True)]
    else:
        blocks.append(current_summer(adaptive=False, feedforward=feedforward))
    if hoist.nstates:  # the servo's integral state last, where the fast kernel keeps it
        blocks = [block for block in blocks if block is not hoist] + [hoist]
    outputs = list(closed_loop_outputs(method))
    if two_dof is not None:
        outputs += list(FEEDFORWARD_OUTPUTS)
    outlist = ["servo.x_s[4]" if s == "x_e" else s for s in outputs]
    # u* is a diagnostic; without adaptation nothing reads the nominal state x_s* (x_r for the adaptive law)
    unread = None if two_dof is None else ["nominal.u_star"] + (
        [] if setup.adaptive else [f"nominal.{s}" for s in REFMODEL_SIGNALS])
    sys = ct.interconnect(blocks, inplist=[], outlist=outlist, outputs=outputs,
                          name=name or f"{method}_loop", warn_duplicate=False, ignore_outputs=unread)
    sys.scenario = scenario
    sys.method = method
    sys.friction = friction
    sys.hinf = hinf
    sys.mrac = mrac
    sys.setup = setup
    sys.feedforward = two_dof
    return sys


def initial_state(sys: ct.InterconnectedSystem, scenario: Scenario) -> np.ndarray:
    """Initial closed-loop state: trolley at 0, load at rest, rope at its initial length.

    Every other state (servo integrator, reference model, adaptive weights)
    starts at zero.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.simulate import initial_state
    >>> scenario = cc.paper_scenario()
    >>> loop = cc.closed_loop(scenario, "proposed")
    >>> x0 = initial_state(loop, scenario)
    >>> x0.size, loop.state_labels[2]
    (15, 'crane_l')
    >>> x0[:3].tolist(), bool(x0.sum() == x0[2])  # only the rope length is not zero
    ([0.0, 0.0, 0.6], True)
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
    feedforward: Any = None,
) -> CraneResponse:
    """Simulate the closed loop of a scenario.

    Parameters
    ----------
    scenario : Scenario, optional
        Default :func:`~crane_control.paper_scenario`.
    method : str
        One of :data:`~crane_control.methods.METHODS` (see :func:`closed_loop`).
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
        see :mod:`crane_control.gains`).  Its ``tracked`` sets the servo
        integrator of the loop (the load or the trolley position), on both engines.
    mrac : MracDesign, optional
        Adaptive design instead of the scenario's.
    params : dict, optional
        Block parameters of the run (engine "blocks" only), e.g.
        ``{"crane_m_p": 1.0, "hoist_omega": 15.0}``.
    on_polytope_exit : {"warn", "raise", "ignore"}, optional
        Override the scenario's reaction when the rope leaves ``l_range``
        (:class:`~crane_control.PolytopeExitWarning`) or, for the scheduled
        methods, when ``|l̇|`` exceeds the design's certified ``rate_bound``
        (:class:`~crane_control.RateBoundWarning`).
    feedforward : None, bool or dict, optional
        The two-degree-of-freedom reference feedforward (see
        :func:`closed_loop`), on both engines (the fast kernel is pinned to
        the blocks).  Adds the output ``u_ff``.

    Returns
    -------
    CraneResponse
        Outputs ``closed_loop_outputs(method)``: ``x_p, xi, gamma, l, xi_dot,
        gamma_dot, l_dot, I_t, I_h, F_n, F_total, r, l_ref, x_e, u_rc`` (+
        ``u_ad, W_hat[0..2]`` for the proposed method, ``u_ff`` for ``"coulomb_ff"``); ``friction_mode`` as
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
        polytope or the certified rate bound with ``on_polytope_exit="raise"``.
    TypeError
        For a bare-array gain.

    Notes
    -----
    Section 4 of the paper; the exact friction law (4) is integrated mode by
    mode with events at every switch (see :mod:`crane_control.hybrid`).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario()
    >>> resp = cc.simulate(scenario)  # the proposed method on the fused kernel
    >>> resp.engine, resp.output_labels[-4:]
    ('fast', ['u_ad', 'W_hat[0]', 'W_hat[1]', 'W_hat[2]'])
    >>> print(f"x_p(10 s) = {resp.outputs['x_p'][-1]:.3f} m, peak |I_t| = {cc.metrics(resp)['peak_current']:.2f} A")
    x_p(10 s) = 0.600 m, peak |I_t| = 1.47 A

    The block engine runs the ``ct.interconnect`` loop of :func:`closed_loop`
    (block parameters in ``params``); both engines give the same trajectory:

    >>> short = cc.paper_scenario(horizon=1.0, n_points=101, friction="none")
    >>> blocks = cc.simulate(short, "conventional", engine="blocks")
    >>> fast = cc.simulate(short, "conventional")
    >>> bool(np.allclose(blocks.outputs["x_p"], fast.outputs["x_p"], atol=1e-9))
    True
    """
    method = check_method(method)
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; valid: {list(ENGINES)}")
    if friction is not None:
        _check_friction(friction)
    scenario = scenario if scenario is not None else paper_scenario()
    friction = _check_friction(friction if friction is not None else scenario.friction)
    exit_policy = on_polytope_exit or scenario.on_polytope_exit
    if exit_policy not in EXIT_POLICIES:
        raise ValueError(f"on_polytope_exit = {exit_policy!r}; valid: {list(EXIT_POLICIES)}")
    if params and engine != "blocks":
        raise ValueError("params (block parameters) apply to engine='blocks'; the fast kernel reads the scenario")
    T = scenario.timepts if timepts is None else np.asarray(timepts, dtype=float)
    rtol = scenario.rtol if rtol is None else rtol
    atol = scenario.atol if atol is None else atol
    solver_method = solver_method or scenario.method
    max_step = scenario.max_step if max_step is None else max_step
    setup = method_setup(scenario, method, hinf, mrac)
    hinf, mrac = setup.hinf, setup.mrac

    if engine == "fast":
        resp = simulate_fast(scenario, method, hinf=hinf, mrac=mrac, friction=friction, timepts=T,
                             rtol=rtol, atol=atol, max_step=max_step, solver_method=solver_method,
                             feedforward=feedforward)
        _check_polytope(resp, scenario, exit_policy)
        _check_rate_bound(resp, hinf, exit_policy)
        return resp

    sys = closed_loop(scenario, method=method, friction=friction, hinf=hinf, mrac=mrac, feedforward=feedforward)
    check_system_params(sys, params)
    x0 = initial_state(sys, scenario)
    start = time.perf_counter()
    if friction == "exact":
        resp = simulate_hybrid(sys, T, None, x0, params=params, method=solver_method, rtol=rtol, atol=atol,
                               max_step=max_step, bounds=StateBounds.from_scenario(scenario))
    else:
        resp = _regularised_response(sys, scenario, friction, T, x0, params, solver_method, rtol, atol, max_step)
    resp.wall_time = time.perf_counter() - start
    resp.title = f"{method} ({friction} friction)" + ("" if sys.feedforward is None else ", 2-DOF feedforward")
    resp.set_provenance(engine=engine, scenario=scenario, method=method, friction=friction, hinf=hinf, mrac=mrac)
    resp.feedforward = sys.feedforward  # None, or the reference_feedforward keywords of the run
    _check_polytope(resp, scenario, exit_policy)
    _check_rate_bound(resp, hinf, exit_policy)
    return resp


def _regularised_response(sys, scenario, friction, T, x0, params, solver_method, rtol, atol,
                          max_step) -> CraneResponse:
    """Run a regularised-friction loop in ``ct.input_output_response`` and wrap it as a CraneResponse."""
    T = np.asarray(T, dtype=float)
    labels = signal_labels(sys)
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
    f_s = float((params or {}).get("crane_f_s", scenario.crane.f_s))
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


def _check_rate_bound(resp: ct.TimeResponseData, design: Any, policy: str) -> None:
    """Warn (or raise) when ``|l̇|`` exceeded the rate bound of a scheduled design's certificate.

    Only designs that carry a ``rate_bound`` (an :class:`~crane_control.lpv.LpvDesign`)
    are checked: a constant gain's certificate holds for any rate.
    """
    rho = getattr(design, "rate_bound", None)
    if rho is None or policy == "ignore" or not getattr(resp, "success", True):
        return
    l_dot = np.asarray(resp.outputs[resp.output_labels.index("l_dot")])
    finite = np.abs(l_dot[np.isfinite(l_dot)])
    if finite.size == 0:
        return
    i = int(np.argmax(finite))
    peak = float(finite[i])
    if peak <= rho * (1.0 + 1e-9):
        return
    t = float(np.asarray(resp.time)[np.isfinite(l_dot)][i])
    msg = (f"the hoisting rate left the certified rate bound: peak |l_dot| = {peak:.4g} m/s at t = {t:.4g} s, "
           f"rate_bound = {rho:g} m/s; the scheduled design's certificate does not cover this run")
    if policy == "raise":
        raise ValueError(msg)
    warnings.warn(msg, RateBoundWarning, stacklevel=3)
