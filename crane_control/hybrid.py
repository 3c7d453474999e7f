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
loop built with ``ct.interconnect`` whose outputs include ``F_total``.  The
mode is set through the block parameter ``crane_mode``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import control as ct
import numpy as np
from scipy.integrate import solve_ivp

from .equations import MODE_SLIP_NEG, MODE_SLIP_POS, MODE_STICK
from .friction import MODE_NAMES, parse_mode

__all__ = ["simulate_hybrid", "HybridSpec", "hybrid_spec", "HybridSimulationError"]


class HybridSimulationError(RuntimeError):
    """The event-driven integration failed (solver failure, non-finite state, too many switches)."""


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
        Maximum static friction [N].
    exact : bool
        Whether the crane block uses the exact (hybrid) friction law.
    crane_name : str
    """

    xi_dot_state: int
    F_total_output: int
    f_s: float
    exact: bool
    crane_name: str


def _is_crane(sys) -> bool:
    return hasattr(sys, "friction") and hasattr(sys, "crane_params")


def hybrid_spec(sys: ct.InputOutputSystem) -> HybridSpec:
    """Locate the crane block, its ``xi_dot`` state and the ``F_total`` output in ``sys``.

    Raises
    ------
    ValueError
        When ``sys`` holds no crane block or several, or does not output
        ``F_total``.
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
    idx = crane.find_state("xi_dot")
    F_idx = sys.find_output("F_total")
    if F_idx is None:
        raise ValueError(
            f"system {sys.name!r} must have an output named 'F_total' (add the crane's F_total to outlist)"
        )
    return HybridSpec(
        xi_dot_state=offset + idx,
        F_total_output=F_idx,
        f_s=float(crane.crane_params.f_s),
        exact=crane.friction.hybrid,
        crane_name=crane.name,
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
) -> ct.TimeResponseData:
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
        Block parameters, as for ``ct.input_output_response``.
    initial_mode : {None, "stick", "slip+", "slip-"}
        Initial friction mode; by default it follows from the initial
        velocity and, at rest, from ``|F_total| <= f_s``.
    method, rtol, atol, max_step :
        Passed to :func:`scipy.integrate.solve_ivp`.
    max_switches : int
        Abort (``HybridSimulationError``) after this many mode switches.
    spec : HybridSpec, optional
        Where the crane is; found automatically by :func:`hybrid_spec`.

    Returns
    -------
    control.TimeResponseData
        Outputs are those of ``sys`` plus ``friction_mode`` (0 stick, 1
        slip+, -1 slip-; NaN for a non-exact friction variant).  Extra
        attributes: ``switch_times``, ``switch_modes`` (the mode entered),
        ``nfev`` (right-hand-side evaluations), ``nsegments``.

    Notes
    -----
    Eq. (4) with the stick condition of DESIGN.md section 1: at a velocity
    zero during slip the trolley sticks if ``|F_total| <= f_s`` and slips on
    in the direction of ``F_total`` otherwise; in stick, breakaway occurs when
    ``|F_total|`` exceeds ``f_s``.  On entering stick the velocity state is
    set to exactly zero (it is zero to the event tolerance).  For a
    non-exact friction variant the system is integrated in one segment
    without events, with the same solver.
    """
    spec = spec or hybrid_spec(sys)
    T = np.asarray(timepts, dtype=float).reshape(-1)
    if T.size < 2 or not np.all(np.diff(T) > 0) or not np.all(np.isfinite(T)):
        raise ValueError("timepts must be at least two finite, strictly increasing times")
    x0 = np.zeros(sys.nstates) if initial_state is None else np.array(initial_state, dtype=float).reshape(-1)
    if x0.shape != (sys.nstates,):
        raise ValueError(f"initial_state must have {sys.nstates} entries ({sys.state_labels}); got {x0.shape}")
    if not np.all(np.isfinite(x0)):
        raise ValueError(f"initial_state must be finite, got {x0}")
    ufun = _input_function(sys, T, inputs)
    base_params = dict(params or {})
    if "crane_mode" in base_params:
        raise ValueError("crane_mode is set by the hybrid simulator; pass initial_mode instead")

    def set_mode(mode: int | None) -> None:
        p = dict(base_params)
        if spec.exact:
            p["crane_mode"] = mode
        sys._update_params(p)

    nfev = 0

    def rhs(t, x):
        nonlocal nfev
        nfev += 1
        return sys._rhs(t, x, ufun(t))

    def F_total(t, x) -> float:
        return float(sys._out(t, x, ufun(t))[spec.F_total_output])

    iv = spec.xi_dot_state
    f_s = spec.f_s

    def mode_at_rest(t, x) -> int:
        set_mode(MODE_STICK)
        F = F_total(t, x)
        if abs(F) <= f_s:
            return MODE_STICK
        return MODE_SLIP_POS if F > 0 else MODE_SLIP_NEG

    if not spec.exact:
        mode = None
    elif initial_mode is not None:
        mode = parse_mode(initial_mode)
        if mode not in (MODE_STICK, MODE_SLIP_POS, MODE_SLIP_NEG):
            raise ValueError(f"initial_mode must be 'stick', 'slip+' or 'slip-', got {initial_mode!r}")
        if mode == MODE_STICK and x0[iv] != 0.0:
            raise ValueError(f"initial_mode 'stick' needs xi_dot = 0, got {x0[iv]!r}")
    elif x0[iv] > 0:
        mode = MODE_SLIP_POS
    elif x0[iv] < 0:
        mode = MODE_SLIP_NEG
    else:
        mode = mode_at_rest(T[0], x0)

    Y = np.empty((sys.noutputs, T.size))
    X = np.empty((sys.nstates, T.size))
    U = np.empty((sys.ninputs, T.size))
    modes = np.full(T.size, np.nan)
    switch_times: list[float] = []
    switch_modes: list[int] = []
    nseg = 0
    t, x = T[0], x0.copy()
    k = 0  # next output index to fill

    def record(ts, xs, seg_mode):
        nonlocal k
        set_mode(seg_mode)
        for j in range(ts.size):
            u = ufun(ts[j])
            X[:, k] = xs[:, j]
            U[:, k] = u
            Y[:, k] = sys._out(ts[j], xs[:, j], u)
            modes[k] = np.nan if seg_mode is None else seg_mode
            k += 1

    while True:
        nseg += 1
        set_mode(mode)
        events = None
        if mode == MODE_STICK:
            def ev(tt, xx):
                return abs(F_total(tt, xx)) - f_s
            ev.terminal, ev.direction = True, 1.0
            events = [ev]
        elif mode in (MODE_SLIP_POS, MODE_SLIP_NEG):
            def ev(tt, xx):
                return xx[iv]
            ev.terminal = True
            ev.direction = -1.0 if mode == MODE_SLIP_POS else 1.0
            events = [ev]
        t_eval = T[k:]
        if t_eval.size and t_eval[0] < t:
            t_eval = t_eval[t_eval >= t]
        if t >= T[-1]:
            if k < T.size:
                record(np.array([t]), x.reshape(-1, 1), mode)
            break
        try:
            sol = solve_ivp(rhs, (t, T[-1]), x, method=method, t_eval=t_eval, events=events,
                            rtol=rtol, atol=atol, max_step=max_step)
        except ValueError as exc:
            raise HybridSimulationError(f"{sys.name}: integration failed at t ≈ {t:g} s: {exc}") from exc
        # solve_ivp returns plain (empty) lists when no output time falls in the segment
        seg_t = np.asarray(sol.t, dtype=float)
        seg_y = np.asarray(sol.y, dtype=float).reshape(sys.nstates, -1)
        if sol.status == -1:
            raise HybridSimulationError(f"{sys.name}: solver failed at t ≈ {seg_t[-1] if seg_t.size else t:g} s: "
                                        f"{sol.message}")
        set_mode(mode)  # event evaluations may have changed it
        if seg_t.size:
            if not np.all(np.isfinite(seg_y)):
                raise HybridSimulationError(f"{sys.name}: non-finite state after t = {t:g} s")
            record(seg_t, seg_y, mode)
        if sol.status == 0:
            break
        te = float(sol.t_events[0][0])
        xe = np.array(sol.y_events[0][0], dtype=float)
        if mode == MODE_STICK:
            set_mode(MODE_STICK)
            F = F_total(te, xe)
            new_mode = MODE_SLIP_POS if F > 0 else MODE_SLIP_NEG
        else:
            xe[iv] = 0.0
            new_mode = mode_at_rest(te, xe)
        switch_times.append(te)
        switch_modes.append(new_mode)
        if len(switch_times) > max_switches:
            raise HybridSimulationError(
                f"{sys.name}: more than {max_switches} friction switches by t = {te:g} s "
                "(chattering); raise max_switches or check the controller"
            )
        t, x, mode = te, xe, new_mode

    if k != T.size:  # pragma: no cover - defensive
        raise HybridSimulationError(f"{sys.name}: filled {k} of {T.size} output points")
    outputs = np.vstack([Y, modes])
    resp = ct.TimeResponseData(
        T, outputs, X, U,
        output_labels=list(sys.output_labels) + ["friction_mode"],
        state_labels=list(sys.state_labels), input_labels=list(sys.input_labels),
        sysname=sys.name, params=base_params, title=f"Hybrid simulation of {sys.name}",
        success=True, message=f"{len(switch_times)} friction switches", issiso=False,
    )
    resp.switch_times = np.array(switch_times)
    resp.switch_modes = np.array(switch_modes, dtype=int)
    resp.nfev = nfev
    resp.nsegments = nseg
    resp.mode_names = dict(MODE_NAMES)
    set_mode(None if spec.exact else None)
    return resp

