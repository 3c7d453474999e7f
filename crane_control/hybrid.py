"""Event-driven (hybrid) simulation of exact stick-slip friction.

The exact friction law (4) switches between three modes: stick (the trolley
is held, ``xi' = xi'' = 0``), slip+ and slip-.  Between switches the dynamics
are smooth, so each mode is integrated with :func:`scipy.integrate.solve_ivp`
and the switches are located as events:

* slip: the trolley velocity reaches zero.  There the joint force
  ``F_total`` decides: ``|F_total| <= f_s`` sticks, otherwise the trolley
  slips on in the direction of ``F_total``.
* stick: breakaway when ``|F_total|`` rises through ``f_s``; the trolley
  slips in the direction of ``F_total``.

The simulator runs any python-control system that contains one exact-friction
crane block (:func:`~crane_control.jib_crane`): the crane alone, or a closed
loop built with ``ct.interconnect`` whose outputs include ``F_total``.  It
uses python-control's public interface only: ``sys.dynamics(t, x, u,
params)`` and ``sys.output(t, x, u, params)``, with the mode passed through
the block parameter ``crane_mode`` of the params dict.  Every stick/slip
decision is :func:`crane_control.equations.mode_at_rest`.

Physical bounds
---------------
A run ends early, with ``success=False`` and a message saying when and why,
when its state becomes non-finite, when the crane block refuses its state
(rope length ``l <= 0``), or when it leaves the bounds of
:class:`StateBounds`: the swing angle must stay inside
``|gamma| < gamma_max`` (default pi/2: the load below the jib, where the
model's pendulum is meaningful), the rope longer than ``l_min`` (default
0 m) and the trolley inside ``|xi| < xi_max`` (default unbounded;
:meth:`StateBounds.from_scenario` sets it from the scenario).  Misuse (a bad
system, bad arguments) raises; :class:`HybridSimulationError` is kept for an
internal inconsistency of the simulator.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np
from scipy.integrate import solve_ivp

from . import equations as eq
from ._params import check_system_params
from .equations import MODE_SLIP_NEG, MODE_SLIP_POS, MODE_STICK
from .friction import parse_mode
from .response import CraneResponse, signal_labels

__all__ = ["simulate_hybrid", "HybridSpec", "hybrid_spec", "HybridSimulationError", "StateBounds", "XI_BOUND_FACTOR"]

#: The trolley bound of a scenario's run is this many times the target distance
#: plus the longest rope (:meth:`StateBounds.from_scenario`).
XI_BOUND_FACTOR = 10.0


class HybridSimulationError(RuntimeError):
    """The event-driven simulator was misused or found itself inconsistent.

    A run that fails (non-finite state, state outside its
    :class:`StateBounds`, solver failure, too many switches) does not raise:
    it returns a :class:`~crane_control.CraneResponse` with
    ``success=False`` and a message.

    Examples
    --------
    A run that fails returns with ``success=False``; this error is for an
    inconsistency of the simulator itself:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> issubclass(cc.HybridSimulationError, RuntimeError)
    True
    >>> p = cc.CraneParameters()
    >>> resp = cc.simulate_hybrid(cc.jib_crane(), np.linspace(0.0, 1.0, 11), [1.5, -p.m_p * p.g / p.k_tl],
    ...                           [0, 0, 0.5, 0, 0, 0], bounds=cc.StateBounds(xi_max=0.05))
    >>> resp.success
    False
    >>> print(resp.message)
    crane: run stopped at t = 0.316... s: the trolley reached |xi| = 0.05 m (bound xi_max)
    """


@dataclass(frozen=True)
class StateBounds:
    """Physical bounds of a crane run; leaving them ends the run with ``success=False``.

    Attributes
    ----------
    gamma_max : float
        Largest swing angle magnitude [rad] (default pi/2: beyond it the load
        is above the jib and the run has long lost any physical meaning).
    l_min : float
        Smallest rope length [m] (default 0: the model needs ``l > 0``).
    xi_max : float
        Largest trolley position magnitude [m] (default inf).
        :meth:`from_scenario` uses :data:`XI_BOUND_FACTOR` times the sum of
        the target distance and the longest rope of the scenario.

    Examples
    --------
    >>> import crane_control as cc
    >>> bounds = cc.StateBounds.from_scenario(cc.paper_scenario())
    >>> print(f"xi_max = {bounds.xi_max:.1f} m, gamma_max = {bounds.gamma_max:.4f} rad")
    xi_max = 13.0 m, gamma_max = 1.5708 rad
    >>> cc.StateBounds(gamma_max=2.0)
    Traceback (most recent call last):
        ...
    ValueError: StateBounds.gamma_max = 2.0 rad must lie in (0, pi/2]
    """

    gamma_max: float = math.pi / 2
    l_min: float = 0.0
    xi_max: float = math.inf

    @classmethod
    def from_scenario(cls, scenario: Any) -> StateBounds:
        """The bounds of a scenario's run: ``|gamma| < pi/2``, ``l > 0``, ``|xi| < xi_max``.

        ``xi_max = XI_BOUND_FACTOR (|r| + l_max)``, with ``r`` the target
        (``scenario.r_final``) and ``l_max`` the larger of the design
        polytope's and the rope profile's longest rope: a trolley ten
        transfer distances away has diverged.  Every simulator of a scenario
        (block path and fused kernel) uses these bounds.
        """
        reach = abs(float(scenario.r_final)) + max(float(scenario.l_range[1]), float(scenario.rope.bounds[1]))
        return cls(xi_max=XI_BOUND_FACTOR * reach)

    def __post_init__(self) -> None:
        if not (0.0 < self.gamma_max <= math.pi / 2):
            raise ValueError(f"StateBounds.gamma_max = {self.gamma_max!r} rad must lie in (0, pi/2]")
        if not (math.isfinite(self.l_min) and self.l_min >= 0.0):
            raise ValueError(f"StateBounds.l_min = {self.l_min!r} m must be finite and >= 0")
        if not self.xi_max > 0.0:
            raise ValueError(f"StateBounds.xi_max = {self.xi_max!r} m must be > 0")


@dataclass(frozen=True)
class HybridSpec:
    """Where the simulator finds the friction joint in a system.

    Attributes
    ----------
    xi_dot_state : int
        Index of the trolley velocity in the system's state vector.
    F_total_output : int
        Index of ``F_total`` in the system's outputs.
    f_s : float
        Maximum static friction of the crane as built [N] (a ``crane_f_s``
        block parameter of the run overrides it).
    exact : bool
        Whether the crane block uses the exact (hybrid) friction law.
    crane_name : str
    xi_state, gamma_state, l_state : int
        Indices of ``xi``, ``gamma`` and ``l`` in the state vector.
    crane : control.NonlinearIOSystem or None
        The crane block itself.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.hybrid import hybrid_spec
    >>> spec = hybrid_spec(cc.closed_loop(method="conventional"))
    >>> spec.crane_name, spec.exact, spec.f_s
    ('crane', True, 2.3)
    >>> spec.xi_dot_state, spec.F_total_output  # indices in the loop's states and outputs
    (3, 10)
    """

    xi_dot_state: int
    F_total_output: int
    f_s: float
    exact: bool
    crane_name: str
    xi_state: int = -1
    gamma_state: int = -1
    l_state: int = -1
    crane: object = None


def _is_crane(sys) -> bool:
    return hasattr(sys, "friction") and hasattr(sys, "crane_params") and hasattr(sys, "block_params")


def hybrid_spec(sys: ct.InputOutputSystem) -> HybridSpec:
    """Locate the crane block, its ``xi_dot`` state and the ``F_total`` output in ``sys``.

    Raises
    ------
    ValueError
        When ``sys`` holds no crane block or several, or does not output
        ``F_total``.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.hybrid import hybrid_spec
    >>> spec = hybrid_spec(cc.jib_crane())
    >>> spec.xi_dot_state, spec.F_total_output, spec.exact
    (3, 8, True)
    >>> hybrid_spec(cc.blocks.servo_augmentation())
    Traceback (most recent call last):
        ...
    ValueError: system 'servo' is neither a jib_crane() block nor an interconnection containing one
    """
    if _is_crane(sys):
        crane, offset = sys, 0
    elif isinstance(sys, ct.InterconnectedSystem):
        found = []
        offset = 0
        for sub in sys.syslist:
            if _is_crane(sub):
                found.append((sub, offset))
            offset += sub.nstates
        if len(found) != 1:
            raise ValueError(
                f"system {sys.name!r} must contain exactly one crane block from jib_crane(); found {len(found)}"
            )
        crane, offset = found[0]
    else:
        raise ValueError(
            f"system {getattr(sys, 'name', sys)!r} is neither a jib_crane() block nor an "
            "interconnection containing one"
        )
    F_idx = sys.find_output("F_total")
    if F_idx is None:
        raise ValueError(
            f"system {sys.name!r} must have an output named 'F_total' (add the crane's F_total to outlist)"
        )
    return HybridSpec(
        xi_dot_state=offset + crane.find_state("xi_dot"),
        F_total_output=F_idx,
        f_s=float(crane.crane_params.f_s),
        exact=crane.friction.hybrid,
        crane_name=crane.name,
        xi_state=offset + crane.find_state("xi"),
        gamma_state=offset + crane.find_state("gamma"),
        l_state=offset + crane.find_state("l"),
        crane=crane,
    )


def _input_function(sys, timepts: np.ndarray, inputs) -> Callable[[float], np.ndarray]:
    m = sys.ninputs
    if inputs is None:
        zero = np.zeros(m)
        return lambda t: zero
    if callable(inputs):
        def f(t):
            u = np.asarray(inputs(t), dtype=float).reshape(-1)
            if u.shape != (m,):
                raise ValueError(f"inputs(t) must return {m} values, got shape {u.shape}")
            return u
        return f
    U = np.asarray(inputs, dtype=float)
    if U.ndim == 0 or (U.ndim == 1 and U.shape[0] == m and (m > 1 or timepts.size != m)):
        const = np.broadcast_to(U, (m,)).astype(float).copy()
        return lambda t: const
    if U.ndim == 1:
        if m != 1:
            raise ValueError(
                f"inputs must be None, a callable, a constant of {m} values or an array of shape "
                f"({m}, {timepts.size}); got shape {U.shape}"
            )
        U = U.reshape(1, -1)
    if U.shape != (m, timepts.size):
        raise ValueError(
            f"inputs must be None, a callable, a constant of {m} values or an array of shape "
            f"({m}, {timepts.size}); got shape {U.shape}"
        )

    def interp(t):
        return np.array([np.interp(t, timepts, U[i]) for i in range(m)])

    return interp


class _RunFailed(Exception):
    """Internal: the run left its physical domain; carries the time and the reason."""

    def __init__(self, t: float, why: str) -> None:
        super().__init__(why)
        self.t = t
        self.why = why


_EXACT_MODES = (MODE_STICK, MODE_SLIP_POS, MODE_SLIP_NEG)


def _check_timepts(timepts) -> np.ndarray:
    T = np.asarray(timepts, dtype=float).reshape(-1)
    if T.size < 2 or not np.all(np.diff(T) > 0) or not np.all(np.isfinite(T)):
        raise ValueError("timepts must be at least two finite, strictly increasing times")
    return T


def _check_initial_state(sys, initial_state) -> np.ndarray:
    x0 = np.zeros(sys.nstates) if initial_state is None else np.array(initial_state, dtype=float).reshape(-1)
    if x0.shape != (sys.nstates,):
        raise ValueError(f"initial_state must have {sys.nstates} entries ({sys.state_labels}); got {x0.shape}")
    if not np.all(np.isfinite(x0)):
        raise ValueError(f"initial_state must be finite, got {x0}")
    return x0


def _check_run_params(sys, params: dict | None) -> dict:
    """The run's block parameters, checked against the blocks of ``sys``; ``crane_mode`` is the simulator's."""
    base_params = dict(params or {})
    if "crane_mode" in base_params:
        raise ValueError("crane_mode is set by the hybrid simulator; pass initial_mode instead")
    check_system_params(sys, base_params)
    return base_params


def _bound_events(bounds: StateBounds, spec: HybridSpec) -> list[Callable[[float, np.ndarray], float]]:
    """Terminal events, one per physical bound; each carries ``why``, the message of the failure."""
    if spec.gamma_state < 0:
        return []
    ixi, ig, il = spec.xi_state, spec.gamma_state, spec.l_state
    events = []

    def ev_gamma(tt, xx):
        return bounds.gamma_max - abs(xx[ig])
    ev_gamma.terminal, ev_gamma.direction = True, -1.0
    ev_gamma.why = f"the swing angle reached |gamma| = {bounds.gamma_max:g} rad (bound gamma_max)"
    events.append(ev_gamma)

    def ev_l(tt, xx):
        return xx[il] - bounds.l_min
    ev_l.terminal, ev_l.direction = True, -1.0
    ev_l.why = f"the rope length fell to l = {bounds.l_min:g} m (bound l_min)"
    events.append(ev_l)
    if math.isfinite(bounds.xi_max):
        def ev_xi(tt, xx):
            return bounds.xi_max - abs(xx[ixi])
        ev_xi.terminal, ev_xi.direction = True, -1.0
        ev_xi.why = f"the trolley reached |xi| = {bounds.xi_max:g} m (bound xi_max)"
        events.append(ev_xi)
    return events


def _check_inside_bounds(bounds: StateBounds, spec: HybridSpec, x0: np.ndarray) -> None:
    ixi, ig, il = spec.xi_state, spec.gamma_state, spec.l_state
    if ig >= 0 and (abs(x0[ig]) >= bounds.gamma_max or x0[il] <= bounds.l_min or abs(x0[ixi]) >= bounds.xi_max):
        raise ValueError(f"initial_state is outside the physical bounds {bounds}: xi = {x0[ixi]!r}, "
                         f"gamma = {x0[ig]!r}, l = {x0[il]!r}")


class _HybridRun:
    """One event-driven run of :func:`simulate_hybrid`: its per-mode parameters, counters and output buffers.

    The steps of a run are methods: :meth:`initial_mode` (choose the mode
    the run starts in), :meth:`start` (let the blocks check the initial
    state), :meth:`run` (integrate mode after mode: :meth:`_integrate_segment`
    then :meth:`_switch`, recording the output points as they are passed) and
    :meth:`response` (the :class:`CraneResponse`).
    """

    def __init__(self, sys, spec: HybridSpec, T: np.ndarray, ufun: Callable[[float], np.ndarray],
                 base_params: dict, bounds: StateBounds, solver_options: dict, max_switches: int) -> None:
        self.sys, self.spec, self.T, self.ufun = sys, spec, T, ufun
        self.base_params = base_params
        self.solver_options = solver_options
        self.max_switches = max_switches
        if spec.crane is not None:
            self.f_s = float(spec.crane.block_params(base_params)[0][eq.P_FS])  # validates the crane_* keys
        else:
            self.f_s = spec.f_s
        # One dict per mode, built once: the blocks validate a dict's values once.
        if spec.exact:
            self.mode_params = {m: {**base_params, "crane_mode": m} for m in _EXACT_MODES}
        else:
            self.mode_params = {None: base_params}
        self.params = self.mode_params[MODE_STICK] if spec.exact else base_params  # those rhs() uses
        self.bounds = bounds
        self.limits = _bound_events(bounds, spec)
        self.nfev = 0
        self.last_t = float(T[0])
        self.Y = np.full((sys.noutputs, T.size), np.nan)
        self.X = np.full((sys.nstates, T.size), np.nan)
        self.U = np.full((sys.ninputs, T.size), np.nan)
        self.modes = np.full(T.size, np.nan)
        self.k = 0  # next output index to fill
        self.switch_times: list[float] = []
        self.switch_modes: list[int] = []
        self.nsegments = 0

    # --- the system in the current mode ----------------------------------------------------------

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        self.nfev += 1
        self.last_t = t
        return self.sys.dynamics(t, x, self.ufun(t), self.params)

    def output(self, t: float, x: np.ndarray, mode) -> np.ndarray:
        return self.sys.output(t, x, self.ufun(t), self.mode_params[mode])

    def F_total(self, t: float, x: np.ndarray) -> float:
        return float(self.output(t, x, MODE_STICK)[self.spec.F_total_output])

    # --- the steps of a run ------------------------------------------------------------------------

    def initial_mode(self, x0: np.ndarray, requested) -> int | None:
        """The mode the run starts in: ``requested`` (checked) or, by default, the one the state implies."""
        spec = self.spec
        if not spec.exact:
            if requested is not None:
                raise ValueError(f"initial_mode applies to exact friction only; the crane's friction is "
                                 f"{spec.crane.friction.name if spec.crane is not None else 'not exact'!r}")
            return None
        iv = spec.xi_dot_state
        if requested is None:
            return int(eq.mode_from_state(self.f_s, x0[iv], self.F_total(self.T[0], x0)))
        mode = parse_mode(requested)
        if mode not in _EXACT_MODES:
            raise ValueError(f"initial_mode must be 'stick', 'slip+' or 'slip-', got {requested!r}")
        if mode == MODE_STICK and x0[iv] != 0.0:
            raise ValueError(f"initial_mode 'stick' needs xi_dot = 0, got {x0[iv]!r}")
        return mode

    def start(self, x0: np.ndarray, mode) -> None:
        """Evaluate the blocks once at the initial state: their misuse raises here, not deep in the solver."""
        self.params = self.mode_params[mode]
        self.sys.dynamics(self.T[0], x0, self.ufun(self.T[0]), self.params)
        self.output(self.T[0], x0, mode)
        _check_inside_bounds(self.bounds, self.spec, x0)

    def record(self, ts: np.ndarray, xs: np.ndarray, mode) -> None:
        """Fill the next output points with the states ``xs`` at the times ``ts`` of a segment in ``mode``."""
        for j in range(ts.size):
            u = self.ufun(ts[j])
            self.X[:, self.k] = xs[:, j]
            self.U[:, self.k] = u
            self.Y[:, self.k] = self.sys.output(ts[j], xs[:, j], u, self.mode_params[mode])
            self.modes[self.k] = np.nan if mode is None else mode
            self.k += 1

    def run(self, x0: np.ndarray, mode) -> tuple[bool, str]:
        """Integrate segment after segment to the last output time; ``(success, message)``."""
        t, x = float(self.T[0]), x0.copy()
        try:
            while True:
                self.nsegments += 1
                self.params = self.mode_params[mode]
                if t >= self.T[-1]:
                    if self.k < self.T.size:
                        self.record(np.array([t]), x.reshape(-1, 1), mode)
                    break
                mode_events = self._mode_events(mode)
                events = mode_events + self.limits
                sol = self._integrate_segment(t, x, mode, events)
                if sol.status == 0:
                    break
                t, x, mode = self._switch(sol, mode, events, len(mode_events))
        except _RunFailed as fail:
            return False, f"{self.sys.name}: run stopped at t = {fail.t:.6g} s: {fail.why}"
        if self.k != self.T.size:
            raise HybridSimulationError(f"{self.sys.name}: filled {self.k} of {self.T.size} output points")
        return True, f"{len(self.switch_times)} friction switches"

    def _mode_events(self, mode) -> list[Callable[[float, np.ndarray], float]]:
        """The terminal event that ends a segment in ``mode``: breakaway in stick, rest in slip."""
        if mode == MODE_STICK:
            f_s = self.f_s

            def breakaway(tt, xx):
                return abs(self.F_total(tt, xx)) - f_s
            breakaway.terminal, breakaway.direction = True, 1.0
            return [breakaway]
        if mode in (MODE_SLIP_POS, MODE_SLIP_NEG):
            iv = self.spec.xi_dot_state

            def rest(tt, xx):
                return xx[iv]
            rest.terminal = True
            rest.direction = -1.0 if mode == MODE_SLIP_POS else 1.0
            return [rest]
        return []

    def _integrate_segment(self, t: float, x: np.ndarray, mode, events: list):
        """Integrate from ``(t, x)`` in ``mode`` until an event or the last output time; record the points passed."""
        t_eval = self.T[self.k:]
        t_eval = t_eval[t_eval >= t]
        try:
            sol = solve_ivp(self.rhs, (t, self.T[-1]), x, t_eval=t_eval, events=events or None,
                            dense_output=mode == MODE_STICK, **self.solver_options)
        except ValueError as exc:  # a block refused the state (non-finite, l <= 0, ...)
            raise _RunFailed(self.last_t, str(exc)) from exc
        seg_t = np.asarray(sol.t, dtype=float)
        seg_y = np.asarray(sol.y, dtype=float).reshape(self.sys.nstates, -1)
        if seg_t.size:
            finite = np.all(np.isfinite(seg_y), axis=0)
            if not finite.all():
                bad = int(np.argmin(finite))
                self.record(seg_t[:bad], seg_y[:, :bad], mode)
                raise _RunFailed(float(seg_t[bad]), "the state became non-finite")
            self.record(seg_t, seg_y, mode)
        if sol.status == -1:
            raise _RunFailed(self.last_t, f"the solver failed: {sol.message}")
        return sol

    def _switch(self, sol, mode, events: list, n_mode_events: int) -> tuple[float, np.ndarray, int]:
        """The event that ended the segment: a bound ends the run, a friction event switches the mode."""
        fired = [(float(te[0]), i) for i, te in enumerate(sol.t_events) if len(te)]
        te, which = min(fired)  # the earliest terminal event
        xe = np.array(sol.y_events[which][0], dtype=float)
        if which >= n_mode_events:
            if self.k < self.T.size and self.T[self.k] == te:
                self.record(np.array([te]), xe.reshape(-1, 1), mode)
            raise _RunFailed(te, events[which].why)
        if mode == MODE_STICK:
            # |F_total| = f_s at the located root: only the direction is left to decide
            new_mode = eq.mode_at_breakaway(self.F_total(te, xe))
        else:
            xe[self.spec.xi_dot_state] = 0.0
            new_mode = eq.mode_at_rest(self.f_s, self.F_total(te, xe))
        new_mode = int(new_mode)
        self.switch_times.append(te)
        self.switch_modes.append(new_mode)
        if len(self.switch_times) > self.max_switches:
            raise _RunFailed(te, f"more than {self.max_switches} friction switches (chattering); "
                                 "raise max_switches or check the controller")
        return te, xe, new_mode

    def response(self, success: bool, message: str, wall_start: float) -> CraneResponse:
        sys, spec = self.sys, self.spec
        resp = CraneResponse(
            self.T, self.Y, self.X, self.U, **signal_labels(sys), friction_mode=self.modes,
            switch_times=self.switch_times, switch_modes=self.switch_modes, nfev=self.nfev,
            wall_time=time.perf_counter() - wall_start,
            friction=spec.crane.friction.name if spec.crane is not None else None,
            success=success, message=message, sysname=sys.name, params=self.base_params,
            title=f"Hybrid simulation of {sys.name}",
        )
        resp.nsegments = self.nsegments
        return resp


def simulate_hybrid(
    sys: ct.InputOutputSystem,
    timepts: Sequence[float] | np.ndarray,
    inputs=None,
    initial_state=None,
    *,
    params: dict | None = None,
    initial_mode=None,
    method: str = "DOP853",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_step: float = 0.05,
    max_switches: int = 100_000,
    spec: HybridSpec | None = None,
    bounds: StateBounds | None = None,
) -> CraneResponse:
    """Simulate a system containing an exact-friction crane, with events at every friction switch.

    Parameters
    ----------
    sys : control.InputOutputSystem
        A :func:`~crane_control.jib_crane` block, or an interconnection with
        one such block whose outputs include ``F_total``.
    timepts : array_like
        Increasing output times; the simulation runs from the first to the last.
    inputs : None, callable, array_like
        ``None`` (zero), a function ``u(t)``, a constant vector, or an array
        of shape ``(ninputs, len(timepts))`` interpolated linearly.
    initial_state : array_like, optional
        Initial state (zeros when None; note the crane needs ``l > 0``).
    params : dict, optional
        Block parameters, as for ``ct.input_output_response``: one dict for
        every block (``crane_m_p``, ``crane_f_s``, ``hoist_omega``, a user
        block's own keys, ...).  A key that no block declares raises
        ``KeyError``; ``crane_mode`` is the simulator's (use
        ``initial_mode``).
    initial_mode : {None, "stick", "slip+", "slip-"}
        Initial friction mode; by default it follows from the initial state
        by :func:`crane_control.equations.mode_from_state`.
    method, rtol, atol, max_step :
        Passed to :func:`scipy.integrate.solve_ivp`.
    max_switches : int
        The run ends with ``success=False`` after this many mode switches
        (chattering).
    spec : HybridSpec, optional
        Where the crane is; found automatically by :func:`hybrid_spec`.
    bounds : StateBounds, optional
        Physical bounds of the state (default :class:`StateBounds`).

    Returns
    -------
    CraneResponse
        Outputs, states and inputs of ``sys`` at ``timepts``;
        ``friction_mode`` (0 stick, 1 slip+, -1 slip-; NaN for a non-exact
        friction variant), ``switch_times``, ``switch_modes`` (the mode
        entered), ``nfev`` (right-hand-side evaluations), ``nsegments``,
        ``wall_time``.  A run that fails (non-finite or out-of-bounds state,
        solver failure, too many switches) has ``success=False``, a
        ``message`` giving the time and the reason, and NaN after the
        failure.

    Raises
    ------
    ValueError, KeyError, TypeError
        For misuse: a system without one exact crane and ``F_total``, bad
        times, initial state, inputs or parameters (including an initial
        state the blocks refuse).

    Notes
    -----
    Eq. (4): at a velocity zero during slip the trolley sticks if
    ``|F_total| <= f_s`` and slips on in the direction of ``F_total``
    otherwise; in stick, breakaway occurs when ``|F_total|`` rises through
    ``f_s``, in the direction of ``F_total``.  The decisions are
    :func:`crane_control.equations.mode_at_rest` and
    :func:`crane_control.equations.mode_at_breakaway`, as in the fused kernel.
    On entering stick the velocity state is set to exactly zero (it is zero
    to the event tolerance).  For a non-exact friction variant the system is
    integrated in one segment without friction events, with the same solver
    and bounds.

    Examples
    --------
    The crane alone, its load held by the hoist, driven by a current pulse
    above breakaway: the trolley slips, then sticks again (mode 0).

    >>> import numpy as np
    >>> import crane_control as cc
    >>> crane = cc.jib_crane()
    >>> p = cc.CraneParameters()
    >>> hold = -p.m_p * p.g / p.k_tl  # hoist current that holds the load [A]
    >>> T = np.linspace(0.0, 1.0, 101)
    >>> resp = cc.simulate_hybrid(crane, T, lambda t: [1.5 if t < 0.3 else 0.0, hold], [0, 0, 0.5, 0, 0, 0])
    >>> resp.success, resp.nswitches, resp.switch_modes
    (True, 1, array([0]))
    >>> print(f"stuck at t = {resp.switch_times[0]:.2f} s, xi = {resp.outputs[0, -1]:.3f} m")
    stuck at t = 0.38 s, xi = 0.055 m
    """
    wall_start = time.perf_counter()
    spec = spec or hybrid_spec(sys)
    T = _check_timepts(timepts)
    x0 = _check_initial_state(sys, initial_state)
    ufun = _input_function(sys, T, inputs)
    ufun(T[0])  # a callable input of the wrong shape is misuse: raise now
    base_params = _check_run_params(sys, params)
    run = _HybridRun(sys, spec, T, ufun, base_params, bounds if bounds is not None else StateBounds(),
                     dict(method=method, rtol=rtol, atol=atol, max_step=max_step), max_switches)
    mode = run.initial_mode(x0, initial_mode)
    run.start(x0, mode)
    success, message = run.run(x0, mode)
    return run.response(success, message, wall_start)
