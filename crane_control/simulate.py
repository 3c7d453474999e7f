"""One front door for closed-loop simulation."""

from __future__ import annotations

import time
import warnings

import control as ct
import numpy as np

from .blocks import METHODS, closed_loop
from .hybrid import simulate_hybrid
from .scenario import PolytopeExitWarning, Scenario, paper_scenario

__all__ = ["simulate", "initial_state", "ENGINES"]

ENGINES = ("blocks", "fast")


def initial_state(sys: ct.InterconnectedSystem, scenario: Scenario) -> np.ndarray:
    """Initial closed-loop state: trolley at 0, load at rest, rope at its initial length.

    Every other state (servo integrator, reference model, adaptive weights)
    starts at zero.
    """
    x0 = np.zeros(sys.nstates)
    x0[sys.find_state("crane_l")] = scenario.rope.value(0.0)[0]
    return x0


def _mode_from_velocity(xi_dot: np.ndarray, band: float | None) -> np.ndarray:
    mode = np.sign(xi_dot)
    if band is not None:
        mode[np.abs(xi_dot) < band] = 0.0
    return mode


def simulate(
    scenario: Scenario | None = None,
    method: str = "proposed",
    engine: str = "blocks",
    *,
    friction: str | None = None,
    timepts=None,
    rtol: float | None = None,
    atol: float | None = None,
    solver_method: str | None = None,
    max_step: float | None = None,
    hinf=None,
    mrac=None,
    on_polytope_exit: str | None = None,
) -> ct.TimeResponseData:
    """Simulate the closed loop of a scenario.

    Parameters
    ----------
    scenario : Scenario, optional
        Default :func:`~crane_control.paper_scenario`.
    method : {"proposed", "conventional"}
        H∞ + MRAC, or H∞ only (same gain K).
    engine : {"blocks", "fast"}
        ``"blocks"`` runs the ``ct.interconnect`` closed loop of
        :func:`~crane_control.closed_loop`; ``"fast"`` runs the fused kernel
        of :mod:`crane_control.kernel` (the same shared equations, compiled
        with numba when installed, one compiled call per run; solver
        methods "DOP853" or "RK45").  The two are pinned to each other by
        tests.
    friction : str, optional
        Override the scenario's friction law.  ``"exact"`` runs the
        event-driven simulator :func:`~crane_control.simulate_hybrid`; the
        regularised variants run in ``ct.input_output_response``.
    timepts : array_like, optional
        Output times (default ``scenario.timepts``).
    rtol, atol, solver_method, max_step : optional
        Integration settings (defaults from the scenario).
    hinf, mrac : optional
        Designs to use instead of the scenario's.
    on_polytope_exit : {"warn", "raise", "ignore"}, optional
        Override the scenario's reaction when the rope leaves ``l_range``.

    Returns
    -------
    control.TimeResponseData
        Outputs ``x_p, xi, gamma, l, xi_dot, gamma_dot, l_dot, I_t, I_h,
        F_n, F_total, r, l_ref, x_e, u_rc`` (+ ``u_ad, W_hat[0..2]`` for the
        proposed method) and ``friction_mode`` (0 stick, +1/-1 slip; for the
        regularised variants the sign of the velocity, 0 inside a karnopp
        band).  Extra attributes: ``scenario``, ``method``, ``engine``,
        ``friction``, ``hinf``, ``mrac``, ``switch_times``,
        ``switch_modes``, ``nfev``, ``wall_time``.

    Raises
    ------
    ValueError
        For an unknown method, engine or friction, or a rope leaving the
        polytope with ``on_polytope_exit="raise"``.

    Notes
    -----
    Section 4 of the paper; the exact friction law (4) is integrated mode by
    mode with events at every switch (see :mod:`crane_control.hybrid`).
    """
    scenario = scenario if scenario is not None else paper_scenario()
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {list(METHODS)}")
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; valid: {list(ENGINES)}")
    friction = friction or scenario.friction
    exit_policy = on_polytope_exit or scenario.on_polytope_exit
    if exit_policy not in ("warn", "raise", "ignore"):
        raise ValueError(f"on_polytope_exit = {exit_policy!r}; valid: 'warn', 'raise', 'ignore'")
    T = scenario.timepts if timepts is None else np.asarray(timepts, dtype=float)
    rtol = scenario.rtol if rtol is None else rtol
    atol = scenario.atol if atol is None else atol
    solver_method = solver_method or scenario.method
    max_step = scenario.max_step if max_step is None else max_step

    if engine == "fast":
        from .kernel import simulate_fast

        resp = simulate_fast(scenario, method, hinf=hinf, mrac=mrac, friction=friction, timepts=T,
                             rtol=rtol, atol=atol, max_step=max_step, solver_method=solver_method)
        _check_polytope(resp, scenario, exit_policy)
        return resp

    sys = closed_loop(scenario, method=method, friction=friction, hinf=hinf, mrac=mrac)
    x0 = initial_state(sys, scenario)
    start = time.perf_counter()
    if friction == "exact":
        resp = simulate_hybrid(sys, T, None, x0, method=solver_method, rtol=rtol, atol=atol, max_step=max_step)
    else:
        base = ct.input_output_response(
            sys, T, 0.0, x0, solve_ivp_method=solver_method,
            solve_ivp_kwargs={"rtol": rtol, "atol": atol, "max_step": max_step},
        )
        if not base.success:
            raise RuntimeError(f"{sys.name}: integration failed: {base.message}")
        xi_dot = base.outputs[sys.find_output("xi_dot")]
        band = scenario.v_band if friction == "karnopp" else None
        outputs = np.vstack([base.outputs, _mode_from_velocity(xi_dot, band)])
        resp = ct.TimeResponseData(
            base.time, outputs, base.states, base.inputs,
            output_labels=list(sys.output_labels) + ["friction_mode"],
            state_labels=list(sys.state_labels), input_labels=list(sys.input_labels),
            sysname=sys.name, title=f"{method} ({friction} friction)", success=True, issiso=False,
        )
        resp.switch_times = np.array([])
        resp.switch_modes = np.array([], dtype=int)
        resp.nfev = None  # ct.input_output_response does not report it
    resp.wall_time = time.perf_counter() - start
    resp.scenario = scenario
    resp.method = method
    resp.engine = engine
    resp.friction = friction
    resp.hinf = sys.hinf
    resp.mrac = sys.mrac
    _check_polytope(resp, scenario, exit_policy)
    return resp


def _check_polytope(resp: ct.TimeResponseData, scenario: Scenario, policy: str) -> None:
    l = resp.outputs[resp.output_labels.index("l")]
    lo, hi = scenario.l_range
    l_min, l_max = float(np.min(l)), float(np.max(l))
    resp.l_bounds = (l_min, l_max)
    if l_min >= lo and l_max <= hi or policy == "ignore":
        return
    msg = (f"the rope length left the design polytope: l in [{l_min:.4g}, {l_max:.4g}] m, "
           f"l_range = [{lo:g}, {hi:g}] m; the H∞ certificate does not cover this run")
    if policy == "raise":
        raise ValueError(msg)
    warnings.warn(msg, PolytopeExitWarning, stacklevel=3)
