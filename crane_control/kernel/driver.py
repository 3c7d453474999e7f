"""The Python side of the fast path: run the compiled kernel in chunks and build a :class:`CraneResponse`."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import equations as eq
from .._jit import njit
from ..friction import parse_mode
from ..hybrid import StateBounds
from ..response import CraneResponse
from ..scenario import Scenario, paper_scenario
from .loop import loop_outputs, loop_rhs, model_outputs, model_rhs
from .packing import PackedLoop, pack_loop
from .rk import (
    ERR_BUDGET,
    ERR_OK,
    ERR_TRAVEL,
    ERROR_MESSAGES,
    F_T,
    I_K,
    I_NEVT,
    I_NFEV,
    I_NREJ,
    I_NSEG,
    I_NSTEPS,
    I_NSW,
    PAUSED,
    new_state,
    new_work,
    run_chunk,
    tableau,
)

__all__ = ["FastSimulationError", "KernelRun", "run_packed", "simulate_fast", "fused_rhs", "fused_outputs",
           "travel_bound", "default_max_steps", "CHUNK_STEPS"]

#: Steps per compiled call: the kernel returns to Python this often (a few milliseconds), so that
#: Ctrl-C stops a run promptly and the switch log can grow.
CHUNK_STEPS = 2000

# Initial length of the switch log (doubled whenever a run fills it).
_SWITCH_BUFFER = 64

_TABLEAUS: dict[str, tuple] = {}


class FastSimulationError(RuntimeError):
    """A fast-path run failed (raised by :func:`simulate_fast` only with ``raise_on_failure=True``).

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.kernel import FastSimulationError, simulate_fast
    >>> try:
    ...     simulate_fast(cc.paper_scenario(), "conventional", max_steps=10, raise_on_failure=True)
    ... except FastSimulationError as exc:
    ...     print(exc)
    conventional_loop (engine 'fast') failed at t = ... s: step budget exhausted (max_steps = 10 ...
    """


def _tableau(name: str) -> tuple:
    if name not in _TABLEAUS:
        _TABLEAUS[name] = tableau(name)
    return _TABLEAUS[name]


def travel_bound(scenario: Scenario) -> float:
    """Largest physical trolley excursion of a scenario [m]: ``StateBounds.from_scenario(scenario).xi_max``.

    The same bound as the block path's (:class:`~crane_control.hybrid.StateBounds`),
    so both engines call the same run a failure.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.kernel import travel_bound
    >>> print(f"{travel_bound(cc.paper_scenario()):.1f} m")  # 10 (r_final + l_max) = 10 (0.6 + 0.7)
    13.0 m
    """
    return StateBounds.from_scenario(scenario).xi_max


def default_max_steps(span: float, max_step: float) -> int:
    """Default step budget: ``max(100_000, 100 span / max_step)`` accepted plus rejected steps.

    The paper scenario takes about 3,300 (proposed) and 530 (conventional);
    the budget stops a run whose steps collapse within about a second.

    Examples
    --------
    >>> from crane_control.kernel import default_max_steps
    >>> default_max_steps(10.0, 0.02), default_max_steps(100.0, 0.001)
    (100000, 10000000)
    """
    return int(max(100_000, 100.0 * span / max_step))


@dataclass
class KernelRun:
    """Raw result of :func:`run_packed`.

    Attributes
    ----------
    X : ndarray (n, N)
        States at the output times (NaN after a failure).
    modes : ndarray (N,) int64
        Friction mode of the segment that produced each sample.
    filled : int
        Output samples filled (``N`` on success).
    switch_times, switch_modes : ndarray
    nfev, nsteps, nrejected, nsegments, nevent_evals : int
        Right-hand-side evaluations of the steps and dense outputs, accepted
        and rejected steps, segments, and evaluations of event functions.
    code : int
        ``rk.ERR_OK`` or the failure code (:data:`~crane_control.kernel.rk.ERROR_MESSAGES`).
    t_stop : float
        Time the integration reached (where it failed).
    y_stop : ndarray (n,)
        State there.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.kernel import pack_loop, run_packed
    >>> scenario = cc.paper_scenario()
    >>> packed = pack_loop(scenario, "conventional")
    >>> x0 = [0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0]
    >>> run = run_packed(packed, scenario.timepts, x0, rtol=1e-8, atol=1e-10, max_step=0.02)
    >>> run.success, run.X.shape, run.filled
    (True, (7, 2001), 2001)
    >>> print(f"breakaway at {run.switch_times[0]:.2f} s into mode {run.switch_modes[0]:+d}")
    breakaway at 0.98 s into mode +1
    """

    X: np.ndarray
    modes: np.ndarray
    filled: int
    switch_times: np.ndarray
    switch_modes: np.ndarray
    nfev: int
    nsteps: int
    nrejected: int
    nsegments: int
    nevent_evals: int
    code: int
    t_stop: float
    y_stop: np.ndarray

    @property
    def success(self) -> bool:
        return self.code == ERR_OK


def _initial_mode(packed: PackedLoop, t0: float, x0: np.ndarray) -> int:
    """Mode at the start, from the state (:func:`~crane_control.equations.mode_from_state`)."""
    if packed.friction != eq.FRICTION_EXACT:
        return eq.MODE_AUTO
    F0, _ = model_rhs(t0, x0, eq.MODE_STICK, packed.args(), np.empty(x0.size))
    return int(eq.mode_from_state(packed.f_s, x0[3], F0))


def run_packed(packed: PackedLoop, T: np.ndarray, x0: np.ndarray, *, rtol: float, atol: float,
               max_step: float, solver_method: str = "DOP853", max_switches: int = 100_000,
               max_steps: int | None = None, xi_max: float = np.inf,
               chunk_steps: int = CHUNK_STEPS) -> KernelRun:
    """Integrate a packed loop over ``T`` from ``x0``, in compiled chunks of ``chunk_steps`` steps.

    Between chunks the interpreter runs (so KeyboardInterrupt stops a run)
    and the switch log grows; the integrator resumes from its saved state,
    so the result does not depend on ``chunk_steps``.  See
    :func:`~crane_control.kernel.rk.run_chunk`.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.kernel import pack_loop, run_packed
    >>> scenario = cc.paper_scenario()
    >>> packed = pack_loop(scenario, "conventional")
    >>> x0 = [0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0]
    >>> run = run_packed(packed, scenario.timepts, x0, rtol=1e-8, atol=1e-10, max_step=0.02)
    >>> run.success, run.nsteps > 0
    (True, True)

    The chunking does not change the result:

    >>> small = run_packed(packed, scenario.timepts, x0, rtol=1e-8, atol=1e-10, max_step=0.02, chunk_steps=50)
    >>> np.array_equal(small.X, run.X)
    True
    """
    tab = _tableau(solver_method)
    n = packed.nstates
    N = T.size
    if max_steps is None:
        max_steps = default_max_steps(T[-1] - T[0], max_step)
    X = np.full((n, N), np.nan)
    modes = np.zeros(N, dtype=np.int64)
    y = np.array(x0, dtype=float)
    f = np.zeros(n)
    ist, fst = new_state(float(T[0]), _initial_mode(packed, float(T[0]), y))
    sw_t = np.zeros(_SWITCH_BUFFER)
    sw_m = np.zeros(_SWITCH_BUFFER, dtype=np.int64)
    work = new_work(n)
    args = packed.args()
    while True:
        code = run_chunk(T, y, f, ist, fst, args, tab, work, rtol, atol, max_step, int(max_switches),
                         int(max_steps), int(chunk_steps), float(xi_max), X, modes, sw_t, sw_m)
        if code != PAUSED:
            break
        if ist[I_NSW] >= sw_t.size:
            sw_t = np.concatenate([sw_t, np.zeros(sw_t.size)])
            sw_m = np.concatenate([sw_m, np.zeros(sw_m.size, dtype=np.int64)])
    nsw = int(ist[I_NSW])
    return KernelRun(
        X=X, modes=modes, filled=int(ist[I_K]), switch_times=sw_t[:nsw].copy(),
        switch_modes=sw_m[:nsw].astype(int), nfev=int(ist[I_NFEV]), nsteps=int(ist[I_NSTEPS]),
        nrejected=int(ist[I_NREJ]), nsegments=int(ist[I_NSEG]),
        nevent_evals=int(ist[I_NEVT]) + (1 if packed.friction == eq.FRICTION_EXACT else 0),
        code=int(code), t_stop=float(fst[F_T]), y_stop=y.copy(),
    )


@njit
def _fill_outputs(T, X, modes, filled, args, Y, x, y):
    n = X.shape[0]
    for k in range(filled):
        for i in range(n):
            x[i] = X[i, k]
        model_outputs(T[k], x, modes[k], args, y)
        for i in range(y.size):
            Y[i, k] = y[i]


def _friction_mode(packed: PackedLoop, run: KernelRun, v_band: float) -> np.ndarray:
    if packed.friction == eq.FRICTION_EXACT:
        fmode = run.modes.astype(float)
    else:
        xi_dot = run.X[3]
        fmode = np.sign(xi_dot)
        if packed.friction_name == "karnopp":
            fmode[np.abs(xi_dot) < v_band] = 0.0
    fmode[run.filled:] = np.nan
    return fmode


def _failure_message(packed: PackedLoop, run: KernelRun, xi_max: float, max_steps: int) -> str:
    y = run.y_stop
    why = ERROR_MESSAGES.get(run.code, f"error {run.code}")
    detail = f"xi = {y[0]:.4g} m, gamma = {y[1]:.4g} rad, l = {y[2]:.4g} m"
    if run.code == ERR_TRAVEL:
        why += f" {xi_max:.4g} m"
    elif run.code == ERR_BUDGET:
        why = why.replace("max_steps", f"max_steps = {max_steps}")
    return (f"{packed.method}_loop (engine 'fast') failed at t = {run.t_stop:.6g} s: {why} ({detail}); "
            f"after {run.switch_times.size} friction switches and {run.nsteps} steps")


def _check_timepts(timepts, scenario: Scenario) -> np.ndarray:
    T = np.ascontiguousarray(scenario.timepts if timepts is None else timepts, dtype=float).reshape(-1)
    if T.size < 2 or not np.all(np.diff(T) > 0) or not np.all(np.isfinite(T)):
        raise ValueError("timepts must be at least two finite, strictly increasing times")
    return T


def _check_initial_state(initial_state, packed: PackedLoop, scenario: Scenario) -> np.ndarray:
    n = packed.nstates
    if initial_state is None:
        x0 = np.zeros(n)
        x0[2] = scenario.rope.value(0.0)[0]
        return x0
    x0 = np.array(initial_state, dtype=float).reshape(-1)
    if x0.shape != (n,) or not np.all(np.isfinite(x0)):
        raise ValueError(f"initial_state must be {n} finite values ({packed.state_labels}); got {x0}")
    if not x0[2] > 0.0:
        raise ValueError(f"initial_state: rope length l = {x0[2]!r} m is invalid; the model needs l > 0")
    return x0


def simulate_fast(
    scenario: Scenario | None = None,
    method: str = "proposed",
    *,
    hinf=None,
    mrac=None,
    friction: str | None = None,
    timepts=None,
    rtol: float | None = None,
    atol: float | None = None,
    max_step: float | None = None,
    solver_method: str | None = None,
    initial_state=None,
    max_switches: int = 100_000,
    max_steps: int | None = None,
    feedforward=None,
    raise_on_failure: bool = False,
) -> CraneResponse:
    """Simulate the closed loop with the fused compiled kernel.

    Parameters
    ----------
    scenario : Scenario, optional
        Default :func:`~crane_control.paper_scenario`.
    method : str
        One of :data:`~crane_control.methods.METHODS`.
    hinf : HinfDesign, ServoGain or LpvDesign, optional
        The H∞ gain (default the scenario's design); a bare array is refused
        (:func:`~crane_control.gains.servo_gain`).
    mrac : MracDesign, optional
        Default the scenario's design (proposed method).
    friction : {"exact", "karnopp", "smooth", "none"}, optional
        Default the scenario's.  Every variant runs in the kernel; only
        ``"exact"`` has events.
    timepts : array_like, optional
        Output times (default ``scenario.timepts``).
    rtol, atol, max_step : float, optional
        Integration settings (defaults from the scenario), with the meaning
        of :func:`scipy.integrate.solve_ivp`.
    solver_method : {"DOP853", "RK45"}, optional
        Default the scenario's ``method``.
    initial_state : array_like, optional
        Default: rope at its initial length, everything else zero.
    max_switches : int
        The run fails after this many friction switches (chattering).
    max_steps : int, optional
        Step budget (accepted plus rejected steps), default
        :func:`default_max_steps`.
    raise_on_failure : bool
        Raise :class:`FastSimulationError` instead of returning
        ``success=False``.
    feedforward : None, bool or dict, optional
        The two-degree-of-freedom reference feedforward, as
        ``closed_loop(..., feedforward=)``; adds the output ``u_ff``.

    Returns
    -------
    CraneResponse
        Outputs of ``closed_loop(scenario, method)``, its state labels,
        ``friction_mode``, ``switch_times``, ``switch_modes``, ``nfev``,
        ``nsteps``, ``wall_time``, ``engine="fast"``, ``scenario``,
        ``method``, ``friction``, ``hinf``, ``mrac``, ``l_bounds``.  When the
        run fails, ``success`` is False, ``message`` says when and why, and
        the samples after the failure are NaN.

    Raises
    ------
    ValueError
        For bad input (method, times, tolerances, solver, initial state).
    TypeError
        For a bare-array ``hinf``.

    Notes
    -----
    A run fails, with the time and the state in ``message``, when a state
    becomes non-finite, the rope length reaches ``l <= 0``, the swing angle
    reaches ``|gamma| >= pi/2`` (the load at the jib's height: no
    controller of this crane survives it), the trolley leaves
    ``|xi| <= travel_bound(scenario)``, the step size collapses below the
    spacing of floating-point numbers, the step budget or the switch
    budget is spent.  The integrator is
    :func:`~crane_control.kernel.rk.run_chunk`; the polytope-exit check of
    :func:`~crane_control.simulate` is not done here.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.kernel import simulate_fast
    >>> resp = simulate_fast(cc.paper_scenario(), "lqr", friction="karnopp")
    >>> resp.engine, resp.method, resp.friction, resp.success
    ('fast', 'lqr', 'karnopp', True)
    >>> print(f"x_p(10 s) = {resp.outputs['x_p'][-1]:.3f} m")
    x_p(10 s) = 0.599 m
    """
    start = time.perf_counter()
    scenario = scenario if scenario is not None else paper_scenario()
    packed = pack_loop(scenario, method, hinf=hinf, mrac=mrac, friction=friction, feedforward=feedforward)
    two_dof = packed.two_dof
    hinf, mrac = packed.hinf, packed.mrac  # the designs the method resolved to (its own when not given)
    T = _check_timepts(timepts, scenario)
    rtol = float(scenario.rtol if rtol is None else rtol)
    atol = float(scenario.atol if atol is None else atol)
    max_step = float(scenario.max_step if max_step is None else max_step)
    for label, v in (("rtol", rtol), ("atol", atol), ("max_step", max_step)):
        if not v > 0:
            raise ValueError(f"{label} must be > 0, got {v!r}")
    solver_method = solver_method or scenario.method
    _tableau(solver_method)
    x0 = _check_initial_state(initial_state, packed, scenario)
    if max_steps is None:
        max_steps = default_max_steps(T[-1] - T[0], max_step)
    xi_max = travel_bound(scenario)
    run = run_packed(packed, T, x0, rtol=rtol, atol=atol, max_step=max_step, solver_method=solver_method,
                     max_switches=max_switches, max_steps=max_steps, xi_max=xi_max)
    Y = np.full((packed.noutputs, T.size), np.nan)
    _fill_outputs(T, run.X, run.modes, run.filled, packed.args(), Y, np.empty(packed.nstates),
                  np.empty(packed.noutputs))
    if run.success:
        message = f"{run.switch_times.size} friction switches"
    else:
        message = _failure_message(packed, run, xi_max, max_steps)
        if raise_on_failure:
            raise FastSimulationError(message)
    l_seen = run.X[2, :run.filled]
    resp = CraneResponse(
        T, Y, run.X, np.zeros((0, T.size)),
        output_labels=list(packed.output_labels), state_labels=list(packed.state_labels), input_labels=[],
        friction_mode=_friction_mode(packed, run, scenario.v_band),
        switch_times=run.switch_times, switch_modes=run.switch_modes, nfev=run.nfev, nsteps=run.nsteps,
        engine="fast", scenario=scenario, method=method, friction=packed.friction_name, hinf=hinf, mrac=mrac,
        l_bounds=(float(l_seen.min()), float(l_seen.max())) if l_seen.size else None,
        success=run.success, message=message, sysname=f"{method}_loop",
        title=f"{method} ({packed.friction_name} friction, fast kernel"
              + ("" if two_dof is None else ", 2-DOF feedforward") + ")",
        wall_time=time.perf_counter() - start,
    )
    resp.feedforward = two_dof  # None, or the reference_feedforward keywords of the run, as on the block path
    return resp


def _state_vector(packed: PackedLoop, x: Sequence[float]) -> np.ndarray:
    x = np.ascontiguousarray(x, dtype=float)
    if x.shape != (packed.nstates,):
        raise ValueError(f"x must have {packed.nstates} entries ({packed.state_labels}), got shape {x.shape}")
    return x


def fused_rhs(packed: PackedLoop, t: float, x: Sequence[float], mode: Any = "auto") -> tuple[np.ndarray, float]:
    """Evaluate the fused right-hand side: ``(x', F_total)`` at ``(t, x)`` in friction ``mode``.

    ``mode`` is ``"stick"``, ``"slip+"``, ``"slip-"``, ``"auto"``/None or
    the integer codes (ignored for non-exact friction).

    Examples
    --------
    The fused right-hand side is the block loop's (here with smooth friction,
    whose loop python-control evaluates directly):

    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.kernel import fused_rhs, pack_loop
    >>> scenario = cc.paper_scenario(friction="smooth")
    >>> packed = pack_loop(scenario, "conventional")
    >>> loop = cc.closed_loop(scenario, "conventional")
    >>> x = np.array([0.1, 0.02, 0.5, 0.05, -0.1, -0.2, 0.01])
    >>> dx, F_total = fused_rhs(packed, 0.3, x)
    >>> bool(np.allclose(dx, loop.dynamics(0.3, x, [])))
    True
    >>> print(f"F_total = {F_total:.2f} N")
    F_total = -1.54 N
    """
    x = _state_vector(packed, x)
    dx = np.zeros(packed.nstates)
    F, ok = loop_rhs(float(t), x, parse_mode(mode), *packed.args(), dx, True)
    if not ok:
        raise ValueError(f"rope length l = {x[2]!r} m is invalid; the model needs l > 0")
    return dx, float(F)


def fused_outputs(packed: PackedLoop, t: float, x: Sequence[float], mode: Any = "auto") -> np.ndarray:
    """Evaluate the fused outputs (``packed.output_labels``) at ``(t, x)`` in friction ``mode``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.kernel import fused_outputs, pack_loop
    >>> scenario = cc.paper_scenario(friction="smooth")
    >>> packed = pack_loop(scenario, "conventional")
    >>> loop = cc.closed_loop(scenario, "conventional")
    >>> x = np.array([0.1, 0.02, 0.5, 0.05, -0.1, -0.2, 0.01])
    >>> y = fused_outputs(packed, 0.3, x)
    >>> packed.output_labels == loop.output_labels, bool(np.allclose(y, loop.output(0.3, x, [])))
    (True, True)
    >>> print(f"x_p = {y[packed.output_labels.index('x_p')]:.3f} m")  # xi - l sin(gamma)
    x_p = 0.090 m
    """
    x = _state_vector(packed, x)
    y = np.zeros(packed.noutputs)
    if not loop_outputs(float(t), x, parse_mode(mode), *packed.args(), y):
        raise ValueError(f"rope length l = {x[2]!r} m is invalid; the model needs l > 0")
    return y
