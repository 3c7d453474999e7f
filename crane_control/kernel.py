"""Fused, compiled closed-loop kernel: the fast simulation path (DESIGN.md section 4).

The block path (:func:`~crane_control.closed_loop` run by
:func:`~crane_control.simulate_hybrid`) evaluates a ``ct.interconnect``
system through Python at every right-hand-side call.  This module fuses the
same closed loop into one scalar right-hand side that calls the shared
equations of :mod:`crane_control.equations` (so there is no second copy of
the model) and integrates a whole run, with the exact stick-slip events, in
ONE compiled call:

* :func:`pack_loop` packs a scenario, its designs and the method into flat
  float64 arrays (:class:`PackedLoop`);
* :func:`loop_rhs` / :func:`loop_outputs`: the fused right-hand side and
  outputs, with exactly the state and output order of
  :func:`~crane_control.closed_loop`;
* :func:`run_loop`: the event-driven adaptive Runge-Kutta integration
  (Dormand-Prince 5(4) ``"RK45"`` or ``"DOP853"``, ported from
  :func:`scipy.integrate.solve_ivp` including its step-size control and
  error norm), with the mode logic of :func:`~crane_control.simulate_hybrid`;
* :func:`simulate_fast`: the Python entry point returning
  ``control.TimeResponseData`` like :func:`~crane_control.simulate`.

With ``CRANE_CONTROL_NO_NUMBA=1`` the same functions run as plain Python
(slow, but the same arithmetic).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np
from scipy.integrate import DOP853, RK45

from . import equations as eq
from ._jit import NUMBA_ENABLED, njit

__all__ = [
    "PackedLoop",
    "FastSimulationError",
    "pack_loop",
    "loop_rhs",
    "loop_outputs",
    "run_loop",
    "fused_rhs",
    "fused_outputs",
    "simulate_fast",
    "SOLVERS",
    "ERROR_MESSAGES",
    "NUMBA_ENABLED",
]

# --- layout of the scalar configuration vector S -----------------------------
S_REG, S_RFINAL, S_RATE, S_L0, S_L1, S_T0, S_DUR, S_OMEGA, S_ZETA = range(9)
S_G1, S_G2, S_G3, S_FCV, S_KTJ, S_LAWA, S_LAWB = range(9, 16)
N_SCALARS = 16

#: Adaptive-law codes of the kernel.
LAW_CODES = {"sigma": 0, "emod": 1, "projection": 2}

#: Integration methods of :func:`run_loop` (codes).
SOLVERS = {"RK45": 0, "DOP853": 1}

# --- error codes returned by run_loop ----------------------------------------
ERR_OK = 0
ERR_NONFINITE = 1
ERR_STEP_TOO_SMALL = 2
ERR_MAX_SWITCHES = 3
ERR_ROPE = 4

#: Meaning of the error codes of :func:`run_loop`.
ERROR_MESSAGES = {
    ERR_OK: "ok",
    ERR_NONFINITE: "non-finite state",
    ERR_STEP_TOO_SMALL: "required step size is less than spacing between numbers",
    ERR_MAX_SWITCHES: "too many friction switches (chattering); raise max_switches or check the controller",
    ERR_ROPE: "rope length l <= 0 or non-finite (the model needs l > 0)",
}

_STATE_LABELS_CONV = ["crane_xi", "crane_gamma", "crane_l", "crane_xi_dot", "crane_gamma_dot",
                      "crane_l_dot", "servo_x_e"]
_STATE_LABELS_PROP = (_STATE_LABELS_CONV + [f"refmodel_x_r[{i}]" for i in range(5)]
                      + [f"mrac_W_hat[{i}]" for i in range(3)])
_OUTPUTS_CONV = ["x_p", "xi", "gamma", "l", "xi_dot", "gamma_dot", "l_dot", "I_t", "I_h", "F_n",
                 "F_total", "r", "l_ref", "x_e", "u_rc"]
_OUTPUTS_PROP = _OUTPUTS_CONV + ["u_ad", "W_hat[0]", "W_hat[1]", "W_hat[2]"]

# Step-size control of scipy's RungeKutta (Hairer-Norsett-Wanner II.4).
_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0
_EPS = float(np.finfo(float).eps)

# Initial length of the switch log (grown to max_switches + 1 when a run needs more).
_SWITCH_BUFFER = 1024


class FastSimulationError(RuntimeError):
    """The compiled integration failed (non-finite state, step too small, too many switches, l <= 0)."""


@dataclass(frozen=True)
class PackedLoop:
    """A closed loop packed into flat arrays for the compiled kernel.

    Attributes
    ----------
    Pc, Ph, Pr : ndarray (9,)
        Packed :class:`~crane_control.CraneParameters`
        (:func:`~crane_control.equations.pack_parameters`) of the simulated
        crane, of the hoist servo and of the reference model, as
        :func:`~crane_control.closed_loop` gives them to its blocks.
    K : ndarray (5,)
        H∞ gain, ``u_rc = K x_s``.
    S : ndarray (16,)
        Scalars: friction regularisation, position reference ``r_final``,
        ``rate``, rope profile ``l_start, l_end, t_start, duration``, hoist
        ``omega, zeta``, the diagonal of Γ, ``f_cv``, ``k_tj`` of the MRAC
        design and the law's constants (σ; σ_e; or W_max and ε).
    PB : ndarray (2, 5)
        ``[b0 P[:, 2], b0 P[:, 3]]`` of the adaptive law (zeros for the
        conventional method).
    friction, adaptive, law : int
        Friction code (``equations.FRICTION_*``), 1 for the proposed method
        (MRAC on), adaptive-law code (:data:`LAW_CODES`).
    method, friction_name : str
    state_labels, output_labels : list of str
        Those of ``closed_loop(scenario, method)``.
    """

    Pc: np.ndarray
    Ph: np.ndarray
    Pr: np.ndarray
    K: np.ndarray
    S: np.ndarray
    PB: np.ndarray
    friction: int
    adaptive: int
    law: int
    method: str
    friction_name: str
    state_labels: list
    output_labels: list

    @property
    def nstates(self) -> int:
        return len(self.state_labels)

    @property
    def noutputs(self) -> int:
        return len(self.output_labels)

    @property
    def f_s(self) -> float:
        """Maximum static friction of the simulated crane [N]."""
        return float(self.Pc[eq.P_FS])

    def args(self) -> tuple:
        """The positional arguments ``(Pc, Ph, Pr, K, S, PB, friction, adaptive, law)`` of the kernel."""
        return (self.Pc, self.Ph, self.Pr, self.K, self.S, self.PB, self.friction, self.adaptive, self.law)


def _resolve_designs(scenario, method: str, hinf, mrac):
    if hinf is None or (method == "proposed" and mrac is None):
        d_hinf, d_mrac = scenario.designs()
        hinf = hinf if hinf is not None else d_hinf
        mrac = mrac if mrac is not None else d_mrac
    return hinf, (mrac if method == "proposed" else None)


def pack_loop(scenario=None, method: str = "proposed", *, hinf=None, mrac=None,
              friction: str | None = None) -> PackedLoop:
    """Pack the closed loop of ``scenario`` into flat float64 arrays.

    Parameters
    ----------
    scenario : Scenario, optional
        Default :func:`~crane_control.paper_scenario`.
    method : {"proposed", "conventional"}
    hinf, mrac : HinfDesign, MracDesign, optional
        Designs (default ``scenario.designs()``), as for
        :func:`~crane_control.closed_loop`.
    friction : {"exact", "karnopp", "smooth", "none"}, optional
        Default the scenario's.

    Returns
    -------
    PackedLoop

    Notes
    -----
    Replicates what :func:`~crane_control.closed_loop` hands to each block:
    the crane, the hoist servo and the reference model get
    ``scenario.params``; the adaptive law gets ``mrac.params`` (``k_tj`` of
    φ1 and ``b0`` of ``P B_s``) and its defaults (Γ, f_cv, σ / σ_e /
    W_max, ε) exactly as :func:`~crane_control.mrac.adaptive_law` reads
    them.  ``tests/test_kernel.py`` pins the fused right-hand side to the
    block closed loop's ``_rhs`` and ``_out`` at random states.
    """
    from .blocks import METHODS
    from .friction import friction_model
    from .scenario import paper_scenario

    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {list(METHODS)}")
    scenario = scenario if scenario is not None else paper_scenario()
    friction = friction if friction is not None else scenario.friction
    fm = friction_model(friction, v_band=scenario.v_band, v_smooth=scenario.v_smooth)
    hinf, mrac = _resolve_designs(scenario, method, hinf, mrac)
    K = np.asarray(getattr(hinf, "K", hinf), dtype=float).reshape(-1)
    if K.size != 5 or not np.all(np.isfinite(K)):
        raise ValueError(f"K must be 5 finite entries (a 1x5 gain on x_s), got {K}")
    p = scenario.params
    Pc = eq.pack_parameters(p)
    # controller blocks (hoist servo, reference model) know only the nominal crane, as in closed_loop
    Pn = eq.pack_parameters(scenario.nominal_params)
    S = np.zeros(N_SCALARS)
    S[S_REG] = fm.reg
    pos, rope = scenario.position_reference, scenario.rope
    S[S_RFINAL], S[S_RATE] = pos.r_final, pos.rate
    S[S_L0], S[S_L1], S[S_T0], S[S_DUR] = rope.l_start, rope.l_end, rope.t_start, rope.duration
    S[S_OMEGA], S[S_ZETA] = scenario.hoist_omega, scenario.hoist_zeta
    PB = np.zeros((2, 5))
    law = LAW_CODES.get(scenario.adaptive_law, 0)
    adaptive = 1 if method == "proposed" else 0
    if adaptive:
        from .mrac import DEFAULT_PROJ_EPS, DEFAULT_SIGMA_E, _gamma_diag

        Pm = eq.pack_parameters(mrac.params)
        G = np.asarray(mrac.Gamma, dtype=float)
        g = np.diag(G).copy() if G.ndim == 2 else _gamma_diag(G)
        S[S_G1], S[S_G2], S[S_G3] = g
        S[S_FCV] = float(mrac.f_cv)
        S[S_KTJ] = Pm[eq.P_KTJ]
        if law == 0:
            S[S_LAWA] = float(mrac.sigma)
        elif law == 1:
            S[S_LAWA] = float(getattr(mrac, "sigma_e", DEFAULT_SIGMA_E))
        else:
            S[S_LAWA] = float(mrac.W_max)
            S[S_LAWB] = float(getattr(mrac, "proj_eps", DEFAULT_PROJ_EPS))
        b0 = eq.servo_input_gain(Pm)
        PB = np.ascontiguousarray(b0 * np.asarray(mrac.P, dtype=float)[:, 2:4].T)
    return PackedLoop(
        Pc=Pc, Ph=Pn.copy(), Pr=Pn.copy(), K=np.ascontiguousarray(K), S=S, PB=PB,
        friction=int(fm.code), adaptive=adaptive, law=law, method=method, friction_name=friction,
        state_labels=list(_STATE_LABELS_PROP if adaptive else _STATE_LABELS_CONV),
        output_labels=list(_OUTPUTS_PROP if adaptive else _OUTPUTS_CONV),
    )


# -----------------------------------------------------------------------------
# fused right-hand side and outputs
# -----------------------------------------------------------------------------
@njit
def _loop_signals(t, x, mode, Pc, Ph, K, S, friction, adaptive):
    """The static signals of the loop and the crane's derivatives, shared by rhs and outputs.

    Returns ``(ok, r, l_ref, u_rc, u_ad, I_t, I_h, phi1, phi2, phi3, crane)``
    with ``crane`` the tuple of :func:`crane_control.equations.crane_rhs`;
    ``ok`` is False when ``l <= 0`` or non-finite (the rest is then zeros).
    """
    xi = x[0]
    ga = x[1]
    l = x[2]
    xd = x[3]
    gd = x[4]
    ld = x[5]
    xe = x[6]
    if not (0.0 < l < math.inf):
        zero = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, zero
    r = eq.position_reference(S[S_RFINAL], S[S_RATE], t)
    lr, lrd, lrdd = eq.rope_profile(S[S_L0], S[S_L1], S[S_T0], S[S_DUR], t)
    u_rc = K[0] * xi + K[1] * ga + K[2] * xd + K[3] * gd + K[4] * xe
    I_h = eq.hoist_current(Ph, S[S_OMEGA], S[S_ZETA], l, ld, lr, lrd, lrdd)
    p1 = 0.0
    p2 = 0.0
    p3 = 0.0
    u_ad = 0.0
    I_t = u_rc
    if adaptive:
        p1, p2, p3 = eq.basis_functions(S[S_FCV], S[S_KTJ], xe, xd)
        u_ad = x[12] * p1 + x[13] * p2 + x[14] * p3
        I_t = u_rc - u_ad
    crane = eq.crane_rhs(Pc, friction, mode, S[S_REG], xi, ga, l, xd, gd, ld, I_t, I_h)
    return True, r, lr, u_rc, u_ad, I_t, I_h, p1, p2, p3, crane


@njit
def loop_rhs(t, x, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, dx):
    """Fused closed-loop right-hand side; writes ``x'`` into ``dx``.

    State order (as ``closed_loop(...).state_labels``): ``xi, gamma, l,
    xi_dot, gamma_dot, l_dot, x_e`` and, when ``adaptive``, ``x_r[0..4],
    W_hat[0..2]``.

    Returns
    -------
    F_total : float
        The force a held trolley joint would carry (event function of stick).
    ok : bool
        False when ``l <= 0`` or non-finite (``dx`` is then not written).

    Notes
    -----
    Blocks of :func:`~crane_control.closed_loop`: reference generators
    (29) and the cycloidal rope profile, H∞ feedback ``u_rc = K x_s``,
    ``u_ad = Ŵ^T φ`` (19)-(20), ``I_t = u_rc - u_ad`` (18), the hoist
    servo, the crane (1)-(4), the servo integrator ``x_e' = r - x_p``, the
    reference model (21) and the adaptive law (22) or its variants, all
    through the scalar functions of :mod:`crane_control.equations`.
    """
    ok, r, _lr, _u_rc, _u_ad, _I_t, _I_h, p1, p2, p3, crane = _loop_signals(
        t, x, mode, Pc, Ph, K, S, friction, adaptive)
    if not ok:
        return math.nan, False
    for i in range(6):
        dx[i] = crane[i]
    xi = x[0]
    ga = x[1]
    l = x[2]
    dx[6] = r - (xi - l * math.sin(ga))
    if adaptive:
        r0 = x[7]
        r1 = x[8]
        r2 = x[9]
        r3 = x[10]
        r4 = x[11]
        uc = K[0] * r0 + K[1] * r1 + K[2] * r2 + K[3] * r3 + K[4] * r4
        e0, e1, e2, e3, e4 = eq.servo_rhs(Pr, l, r0, r1, r2, r3, r4, uc, r)
        dx[7] = e0
        dx[8] = e1
        dx[9] = e2
        dx[10] = e3
        dx[11] = e4
        s = eq.tracking_signal(PB, l, r0 - xi, r1 - ga, r2 - x[3], r3 - x[4], r4 - x[6])
        if law == 0:
            w1, w2, w3 = eq.adaptive_rate(S[S_G1], S[S_G2], S[S_G3], S[S_LAWA], p1, p2, p3, s,
                                          x[12], x[13], x[14])
        elif law == 1:
            w1, w2, w3 = eq.emod_rate(S[S_G1], S[S_G2], S[S_G3], S[S_LAWA], p1, p2, p3, s,
                                      x[12], x[13], x[14])
        else:
            w1, w2, w3 = eq.projection_rate(S[S_G1], S[S_G2], S[S_G3], S[S_LAWA], S[S_LAWB], p1, p2, p3, s,
                                            x[12], x[13], x[14])
        dx[12] = w1
        dx[13] = w2
        dx[14] = w3
    return crane[7], True


@njit
def loop_outputs(t, x, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, y):
    """Fused closed-loop outputs; writes them into ``y``.

    Order (as ``closed_loop(...).output_labels``): ``x_p, xi, gamma, l,
    xi_dot, gamma_dot, l_dot, I_t, I_h, F_n, F_total, r, l_ref, x_e, u_rc``
    and, when ``adaptive``, ``u_ad, W_hat[0..2]``.  Returns False when
    ``l <= 0`` or non-finite.
    """
    ok, r, lr, u_rc, u_ad, I_t, I_h, _p1, _p2, _p3, crane = _loop_signals(
        t, x, mode, Pc, Ph, K, S, friction, adaptive)
    if not ok:
        return False
    y[0] = x[0] - x[2] * math.sin(x[1])
    for i in range(6):
        y[1 + i] = x[i]
    y[7] = I_t
    y[8] = I_h
    y[9] = crane[6]
    y[10] = crane[7]
    y[11] = r
    y[12] = lr
    y[13] = x[6]
    y[14] = u_rc
    if adaptive:
        y[15] = u_ad
        y[16] = x[12]
        y[17] = x[13]
        y[18] = x[14]
    return True


# -----------------------------------------------------------------------------
# Runge-Kutta machinery (ported from scipy.integrate._ivp.rk)
# -----------------------------------------------------------------------------
@njit
def _rms_scaled(v, scale):
    acc = 0.0
    for i in range(v.size):
        q = v[i] / scale[i]
        acc += q * q
    return math.sqrt(acc / v.size)


@njit
def _dense_eval(meth, t, t_old, h, y_old, Fd, out):
    """Dense output at ``t`` of the last step (scipy's RkDenseOutput / Dop853DenseOutput)."""
    n = y_old.size
    x = (t - t_old) / h
    if meth == 0:
        # y = y_old + h * Q @ [x, x^2, x^3, x^4]; Fd[j] holds column j of Q.
        x2 = x * x
        x3 = x2 * x
        x4 = x3 * x
        for i in range(n):
            out[i] = y_old[i] + h * (Fd[0, i] * x + Fd[1, i] * x2 + Fd[2, i] * x3 + Fd[3, i] * x4)
    else:
        # Horner-like scheme over the reversed F, alternating factors x and 1 - x.
        for i in range(n):
            acc = 0.0
            for j in range(7):
                acc += Fd[6 - j, i]
                if j % 2 == 0:
                    acc *= x
                else:
                    acc *= 1.0 - x
            out[i] = acc + y_old[i]


@njit
def _event_value(kind, t, y, mode, f_s, args_tuple, scratch):
    """Event function of the current mode: 0 stick ``|F_total| - f_s``; 1 slip ``xi_dot``."""
    if kind == 1:
        return y[3]
    Pc, Ph, Pr, K, S, PB, friction, adaptive, law = args_tuple
    F, ok = loop_rhs(t, y, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, scratch)
    return abs(F) - f_s


@njit
def run_loop(x0, T, Pc, Ph, Pr, K, S, PB, friction, adaptive, law,
             meth, A, B, Cn, E, E3, E5, Pdense, A_ex, C_ex, D,
             rtol, atol, max_step, max_switches, X, modes, sw_t, sw_m, stats):
    """Integrate the fused closed loop over ``T`` with exact stick-slip events, in one call.

    Parameters
    ----------
    x0 : ndarray (n,)
        Initial state.
    T : ndarray (N,)
        Increasing output times; the run spans ``[T[0], T[-1]]``.
    Pc ... law :
        The packed loop (:meth:`PackedLoop.args`).
    meth : int
        0 Dormand-Prince 5(4) (``"RK45"``), 1 ``"DOP853"``.
    A, B, Cn, E, E3, E5, Pdense, A_ex, C_ex, D : ndarray
        Butcher tableau, error weights and dense-output coefficients of
        ``meth`` (those of :class:`scipy.integrate.RK45` /
        :class:`scipy.integrate.DOP853`; unused ones are dummies).
    rtol, atol, max_step : float
        As for :func:`scipy.integrate.solve_ivp`.
    max_switches : int
        Error ``ERR_MAX_SWITCHES`` after this many friction switches.
    X : ndarray (n, N)
        Output: the states at ``T``.
    modes : ndarray (N,) int64
        Output: the friction mode of the segment that produced each sample
        (``equations.MODE_*``; ``MODE_AUTO`` for a non-exact friction law).
    sw_t, sw_m : ndarray (max_switches + 1,)
        Output: switch times and the mode entered.
    stats : ndarray (8,) float64
        Output: ``[nswitches, nfev, nsteps, nrejected, nsegments,
        nevent_evals, t_fail, error_code]``.

    Returns
    -------
    int
        Error code (0 on success, see :data:`ERROR_MESSAGES`).

    Notes
    -----
    Explicit embedded Runge-Kutta pairs of Dormand & Prince (1980), "A
    family of embedded Runge-Kutta formulae", J. Comput. Appl. Math. 6(1),
    and DOP853 of Hairer, Nørsett & Wanner, *Solving Ordinary Differential
    Equations I*, sec. II.4-II.6 and II.10 (dense output); the step-size
    control, initial-step heuristic and RMS error norm
    ``||err / (atol + rtol max(|y|, |y_new|))||`` are those of
    :func:`scipy.integrate.solve_ivp`, so the two paths take nearly the
    same steps.  Event location (Hairer et al., sec. II.6; Shampine &
    Thompson 2000): a sign change of the event function over an accepted
    step (with the direction rule of ``solve_ivp``) is located on the dense
    output by the Illinois variant of regula falsi to ``4 eps`` absolute
    plus relative tolerance, as ``solve_ivp``'s ``brentq``.  The mode logic
    is :func:`~crane_control.simulate_hybrid`'s: in slip the event is
    ``xi'`` reaching zero (falling in slip+, rising in slip-), and there
    ``xi' := 0`` and the trolley sticks if ``|F_total| <= f_s`` or slips on
    in the direction of ``F_total``; in stick the event is ``|F_total| -
    f_s`` rising through zero, breakaway in the direction of ``F_total``.
    Each segment restarts the solver as ``solve_ivp`` does (fresh initial
    step).
    """
    n = x0.size
    N = T.size
    args_tuple = (Pc, Ph, Pr, K, S, PB, friction, adaptive, law)
    if meth == 0:
        n_stages = 6
        err_order = 4.0
    else:
        n_stages = 12
        err_order = 7.0
    n_ext = 16 if meth == 1 else 7
    err_exp = -1.0 / (err_order + 1.0)
    exact = friction == eq.FRICTION_EXACT
    f_s = Pc[eq.P_FS]
    t_end = T[N - 1]

    Kst = np.empty((n_ext, n))
    Fd = np.empty((7, n))
    y = x0.copy()
    y_new = np.empty(n)
    y_old = np.empty(n)
    ytmp = np.empty(n)
    f = np.empty(n)
    f_new = np.empty(n)
    scale = np.empty(n)
    err = np.empty(n)
    ye = np.empty(n)
    scratch = np.empty(n)

    nfev = 0
    nsteps = 0
    nrej = 0
    nseg = 0
    nevt = 0
    nsw = 0
    code = ERR_OK
    t = T[0]
    k = 0

    # initial mode, as simulate_hybrid without initial_mode
    if not exact:
        mode = eq.MODE_AUTO
    elif y[3] > 0.0:
        mode = eq.MODE_SLIP_POS
    elif y[3] < 0.0:
        mode = eq.MODE_SLIP_NEG
    else:
        F0, ok = loop_rhs(t, y, eq.MODE_STICK, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, scratch)
        nevt += 1
        if not ok:
            code = ERR_ROPE
        if abs(F0) <= f_s:
            mode = eq.MODE_STICK
        elif F0 > 0.0:
            mode = eq.MODE_SLIP_POS
        else:
            mode = eq.MODE_SLIP_NEG

    while code == ERR_OK:
        nseg += 1
        if t >= t_end:
            if k < N:
                for i in range(n):
                    X[i, k] = y[i]
                modes[k] = mode
                k += 1
            break
        # --- segment start: f0 and the initial step (scipy select_initial_step)
        F_cur, ok = loop_rhs(t, y, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, f)
        nfev += 1
        if not ok:
            code = ERR_ROPE
            break
        ev_kind = 0 if mode == eq.MODE_STICK else 1
        if exact:
            g_old = abs(F_cur) - f_s if ev_kind == 0 else y[3]
        else:
            g_old = 0.0
        ev_dir = 1.0 if (mode == eq.MODE_STICK or mode == eq.MODE_SLIP_NEG) else -1.0
        interval = abs(t_end - t)
        for i in range(n):
            scale[i] = atol + abs(y[i]) * rtol
        d0 = _rms_scaled(y, scale)
        d1 = _rms_scaled(f, scale)
        if d0 < 1e-5 or d1 < 1e-5:
            h0 = 1e-6
        else:
            h0 = 0.01 * d0 / d1
        h0 = min(h0, interval)
        for i in range(n):
            ytmp[i] = y[i] + h0 * f[i]
        _, ok = loop_rhs(t + h0, ytmp, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, scratch)
        nfev += 1
        if not ok:
            code = ERR_ROPE
            break
        for i in range(n):
            err[i] = scratch[i] - f[i]
        d2 = _rms_scaled(err, scale) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1.0 / (err_order + 1.0))
        h_abs = min(100.0 * h0, h1, interval, max_step)

        hit = False
        te = t
        while True:  # --- steps of this segment
            min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
            if h_abs > max_step:
                h_abs = max_step
            elif h_abs < min_step:
                h_abs = min_step
            accepted = False
            rejected = False
            F_new = 0.0
            t_new = t
            h = 0.0
            nonfinite = False
            while not accepted:
                if h_abs < min_step:
                    code = ERR_NONFINITE if nonfinite else ERR_STEP_TOO_SMALL
                    break
                h = h_abs
                t_new = t + h
                if t_new - t_end > 0.0:
                    t_new = t_end
                h = t_new - t
                h_abs = abs(h)
                # rk_step
                for i in range(n):
                    Kst[0, i] = f[i]
                rope_ok = True
                for s in range(1, n_stages):
                    for i in range(n):
                        acc = 0.0
                        for j in range(s):
                            acc += Kst[j, i] * A[s, j]
                        ytmp[i] = y[i] + acc * h
                    _, ok = loop_rhs(t + Cn[s] * h, ytmp, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law,
                                     scratch)
                    nfev += 1
                    if not ok:
                        rope_ok = False
                        break
                    for i in range(n):
                        Kst[s, i] = scratch[i]
                if rope_ok:
                    for i in range(n):
                        acc = 0.0
                        for j in range(n_stages):
                            acc += Kst[j, i] * B[j]
                        y_new[i] = y[i] + h * acc
                    F_new, ok = loop_rhs(t + h, y_new, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, f_new)
                    nfev += 1
                    rope_ok = ok
                if not rope_ok:
                    error_norm = math.inf
                    nonfinite = True
                else:
                    for i in range(n):
                        Kst[n_stages, i] = f_new[i]
                        scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                    if meth == 0:
                        for i in range(n):
                            acc = 0.0
                            for j in range(n_stages + 1):
                                acc += Kst[j, i] * E[j]
                            err[i] = acc * h
                        error_norm = _rms_scaled(err, scale)
                    else:
                        e5 = 0.0
                        e3 = 0.0
                        for i in range(n):
                            a5 = 0.0
                            a3 = 0.0
                            for j in range(n_stages + 1):
                                a5 += Kst[j, i] * E5[j]
                                a3 += Kst[j, i] * E3[j]
                            q5 = a5 / scale[i]
                            q3 = a3 / scale[i]
                            e5 += q5 * q5
                            e3 += q3 * q3
                        if e5 == 0.0 and e3 == 0.0:
                            error_norm = 0.0
                        else:
                            error_norm = abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * n)
                    if not (error_norm == error_norm):  # NaN
                        nonfinite = True
                        error_norm = math.inf
                if error_norm < 1.0:
                    if error_norm == 0.0:
                        factor = _MAX_FACTOR
                    else:
                        factor = min(_MAX_FACTOR, _SAFETY * error_norm ** err_exp)
                    if rejected:
                        factor = min(1.0, factor)
                    h_abs *= factor
                    accepted = True
                else:
                    fac = _SAFETY * error_norm ** err_exp if error_norm < math.inf else 0.0
                    h_abs *= max(_MIN_FACTOR, fac)
                    rejected = True
                    nrej += 1
            if code != ERR_OK:
                break
            nsteps += 1
            t_old = t
            for i in range(n):
                y_old[i] = y[i]
                y[i] = y_new[i]
                f[i] = f_new[i]
            t = t_new
            for i in range(n):
                if not math.isfinite(y[i]):
                    code = ERR_NONFINITE
            if code != ERR_OK:
                break
            dense = False
            # --- event detection (solve_ivp's find_active_events)
            if exact:
                g_new = abs(F_new) - f_s if ev_kind == 0 else y[3]
                up = g_old <= 0.0 and g_new >= 0.0
                down = g_old >= 0.0 and g_new <= 0.0
                if (up and ev_dir > 0.0) or (down and ev_dir < 0.0):
                    # dense output of the step
                    _build_dense(meth, n_stages, t_old, h, y_old, y, f, Kst, A_ex, C_ex, D, Pdense, Fd, ytmp,
                                 scratch, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law)
                    if meth == 1:
                        nfev += 3
                    dense = True
                    # Illinois regula falsi on [t_old, t]; b keeps the side of g_new
                    a_ = t_old
                    fa = g_old
                    b_ = t
                    fb = g_new
                    if fa == 0.0:
                        te = a_
                    elif fb == 0.0:
                        te = b_
                    else:
                        side = 0
                        te = b_
                        for it in range(200):
                            tol = 4.0 * _EPS + 4.0 * _EPS * abs(b_)
                            if abs(b_ - a_) <= 2.0 * tol:
                                break
                            if it < 100:
                                c = (a_ * fb - b_ * fa) / (fb - fa)
                                if not (min(a_, b_) < c < max(a_, b_)):
                                    c = 0.5 * (a_ + b_)
                            else:
                                c = 0.5 * (a_ + b_)
                            _dense_eval(meth, c, t_old, h, y_old, Fd, ye)
                            fc = _event_value(ev_kind, c, ye, mode, f_s, args_tuple, scratch)
                            nevt += 1
                            if fc == 0.0:
                                b_ = c
                                a_ = c
                                break
                            if (fc > 0.0) == (fb > 0.0):
                                b_ = c
                                fb = fc
                                if side == -1:
                                    fa *= 0.5
                                side = -1
                            else:
                                a_ = c
                                fa = fc
                                if side == 1:
                                    fb *= 0.5
                                side = 1
                        te = b_
                    hit = True
                g_old = g_new
            # --- outputs at T[k] in (t_old, t] (up to te on an event)
            t_lim = te if hit else t
            while k < N and T[k] <= t_lim:
                if not dense:
                    _build_dense(meth, n_stages, t_old, h, y_old, y, f, Kst, A_ex, C_ex, D, Pdense, Fd, ytmp,
                                 scratch, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law)
                    if meth == 1:
                        nfev += 3
                    dense = True
                _dense_eval(meth, T[k], t_old, h, y_old, Fd, ye)
                for i in range(n):
                    X[i, k] = ye[i]
                modes[k] = mode
                k += 1
            if hit:
                _dense_eval(meth, te, t_old, h, y_old, Fd, ye)
                break
            if t >= t_end:
                break
        if code != ERR_OK or not hit:
            break
        # --- the switch (simulate_hybrid's mode logic)
        if mode == eq.MODE_STICK:
            F, ok = loop_rhs(te, ye, eq.MODE_STICK, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, scratch)
            nevt += 1
            new_mode = eq.MODE_SLIP_POS if F > 0.0 else eq.MODE_SLIP_NEG
        else:
            ye[3] = 0.0
            F, ok = loop_rhs(te, ye, eq.MODE_STICK, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, scratch)
            nevt += 1
            if abs(F) <= f_s:
                new_mode = eq.MODE_STICK
            elif F > 0.0:
                new_mode = eq.MODE_SLIP_POS
            else:
                new_mode = eq.MODE_SLIP_NEG
        if not ok:
            code = ERR_ROPE
            break
        if nsw < sw_t.size:
            sw_t[nsw] = te
            sw_m[nsw] = new_mode
        nsw += 1
        if nsw > max_switches:
            code = ERR_MAX_SWITCHES
            break
        t = te
        for i in range(n):
            y[i] = ye[i]
        mode = new_mode

    stats[0] = nsw
    stats[1] = nfev
    stats[2] = nsteps
    stats[3] = nrej
    stats[4] = nseg
    stats[5] = nevt
    stats[6] = t
    stats[7] = code
    if code == ERR_OK and k != N:
        code = ERR_NONFINITE
        stats[7] = code
    return code


@njit
def _build_dense(meth, n_stages, t_old, h, y_old, y, f, Kst, A_ex, C_ex, D, Pdense, Fd, ytmp, scratch, mode,
                 Pc, Ph, Pr, K, S, PB, friction, adaptive, law):
    """Dense-output coefficients of the last step into ``Fd`` (scipy's ``_dense_output_impl``).

    RK45: ``Q = K^T P`` (Shampine 1986 quartic); DOP853: the three extra
    stages and ``F`` of Hairer-Nørsett-Wanner's continuous extension.
    """
    n = y.size
    if meth == 0:
        for m in range(4):
            for i in range(n):
                acc = 0.0
                for j in range(n_stages + 1):
                    acc += Kst[j, i] * Pdense[j, m]
                Fd[m, i] = acc
        return
    for e in range(3):
        s = n_stages + 1 + e
        for i in range(n):
            acc = 0.0
            for j in range(s):
                acc += Kst[j, i] * A_ex[e, j]
            ytmp[i] = y_old[i] + acc * h
        loop_rhs(t_old + C_ex[e] * h, ytmp, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, scratch)
        for i in range(n):
            Kst[s, i] = scratch[i]
    for i in range(n):
        dy = y[i] - y_old[i]
        Fd[0, i] = dy
        Fd[1, i] = h * Kst[0, i] - dy
        Fd[2, i] = 2.0 * dy - h * (f[i] + Kst[0, i])
    for m in range(4):
        for i in range(n):
            acc = 0.0
            for j in range(16):
                acc += D[m, j] * Kst[j, i]
            Fd[3 + m, i] = h * acc


@njit
def _fill_outputs(T, X, modes, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, Y):
    n = X.shape[0]
    x = np.empty(n)
    y = np.empty(Y.shape[0])
    for k in range(T.size):
        for i in range(n):
            x[i] = X[i, k]
        loop_outputs(T[k], x, modes[k], Pc, Ph, Pr, K, S, PB, friction, adaptive, law, y)
        for i in range(y.size):
            Y[i, k] = y[i]


@njit
def _run_and_output(x0, T, Pc, Ph, Pr, K, S, PB, friction, adaptive, law,
                    meth, A, B, Cn, E, E3, E5, Pdense, A_ex, C_ex, D,
                    rtol, atol, max_step, max_switches, X, Y, modes, sw_t, sw_m, stats):
    code = run_loop(x0, T, Pc, Ph, Pr, K, S, PB, friction, adaptive, law,
                    meth, A, B, Cn, E, E3, E5, Pdense, A_ex, C_ex, D,
                    rtol, atol, max_step, max_switches, X, modes, sw_t, sw_m, stats)
    if code == ERR_OK:
        _fill_outputs(T, X, modes, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, Y)
    return code


def _tableau(name: str) -> tuple:
    """Coefficient arrays ``(meth, A, B, C, E, E3, E5, P, A_extra, C_extra, D)`` of scipy's solver ``name``."""
    z1 = np.zeros(1)
    z2 = np.zeros((1, 1))
    if name == "RK45":
        return (0, np.ascontiguousarray(RK45.A, dtype=float), np.ascontiguousarray(RK45.B, dtype=float),
                np.ascontiguousarray(RK45.C, dtype=float), np.ascontiguousarray(RK45.E, dtype=float),
                z1, z1, np.ascontiguousarray(RK45.P, dtype=float), z2, z1, z2)
    if name == "DOP853":
        return (1, np.ascontiguousarray(DOP853.A, dtype=float), np.ascontiguousarray(DOP853.B, dtype=float),
                np.ascontiguousarray(DOP853.C, dtype=float), z1,
                np.ascontiguousarray(DOP853.E3, dtype=float), np.ascontiguousarray(DOP853.E5, dtype=float), z2,
                np.ascontiguousarray(DOP853.A_EXTRA, dtype=float), np.ascontiguousarray(DOP853.C_EXTRA, dtype=float),
                np.ascontiguousarray(DOP853.D, dtype=float))
    raise ValueError(f"engine 'fast' supports solver_method {sorted(SOLVERS)}, got {name!r}")


_TABLEAUS: dict[str, tuple] = {}


def _get_tableau(name: str) -> tuple:
    if name not in _TABLEAUS:
        _TABLEAUS[name] = _tableau(name)
    return _TABLEAUS[name]


# -----------------------------------------------------------------------------
# Python helpers
# -----------------------------------------------------------------------------
def _mode_code(mode) -> int:
    from .friction import parse_mode

    return parse_mode(mode)


def fused_rhs(packed: PackedLoop, t: float, x: Sequence[float], mode: Any = "auto") -> tuple[np.ndarray, float]:
    """Evaluate the fused right-hand side: ``(x', F_total)`` at ``(t, x)`` in friction ``mode``.

    ``mode`` is ``"stick"``, ``"slip+"``, ``"slip-"``, ``"auto"``/None or
    the integer codes (ignored for non-exact friction).
    """
    x = np.ascontiguousarray(x, dtype=float)
    if x.shape != (packed.nstates,):
        raise ValueError(f"x must have {packed.nstates} entries ({packed.state_labels}), got shape {x.shape}")
    dx = np.zeros(packed.nstates)
    F, ok = loop_rhs(float(t), x, _mode_code(mode), *packed.args(), dx)
    if not ok:
        raise ValueError(f"rope length l = {x[2]!r} m is invalid; the model needs l > 0")
    return dx, float(F)


def fused_outputs(packed: PackedLoop, t: float, x: Sequence[float], mode: Any = "auto") -> np.ndarray:
    """Evaluate the fused outputs (``packed.output_labels``) at ``(t, x)`` in friction ``mode``."""
    x = np.ascontiguousarray(x, dtype=float)
    if x.shape != (packed.nstates,):
        raise ValueError(f"x must have {packed.nstates} entries ({packed.state_labels}), got shape {x.shape}")
    y = np.zeros(packed.noutputs)
    if not loop_outputs(float(t), x, _mode_code(mode), *packed.args(), y):
        raise ValueError(f"rope length l = {x[2]!r} m is invalid; the model needs l > 0")
    return y


def simulate_fast(
    scenario=None,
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
) -> ct.TimeResponseData:
    """Simulate the closed loop with the fused compiled kernel.

    Parameters
    ----------
    scenario : Scenario, optional
        Default :func:`~crane_control.paper_scenario`.
    method : {"proposed", "conventional"}
    hinf, mrac : optional
        Designs instead of ``scenario.designs()``.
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
        Default :func:`~crane_control.simulate.initial_state` (rope at its
        initial length, everything else zero).
    max_switches : int
        Abort after this many friction switches.

    Returns
    -------
    control.TimeResponseData
        The outputs of :func:`~crane_control.simulate` (those of
        ``closed_loop(...)`` plus ``friction_mode``), its state labels, and
        the attributes ``switch_times``, ``switch_modes``, ``nfev``,
        ``nsegments``, ``nsteps``, ``nrejected``, ``nevent_evals``,
        ``mode_names``, ``scenario``, ``method``, ``engine`` (``"fast"``),
        ``friction``, ``hinf``, ``mrac``, ``wall_time``, ``compiled``.

    Raises
    ------
    FastSimulationError
        When the compiled integration reports an error (non-finite state,
        step size too small, too many switches, ``l <= 0``).

    Notes
    -----
    See :func:`run_loop`.  The polytope-exit check of
    :func:`~crane_control.simulate` is not done here.
    """
    from .friction import MODE_NAMES
    from .scenario import paper_scenario

    start = time.perf_counter()
    scenario = scenario if scenario is not None else paper_scenario()
    hinf, mrac = _resolve_designs(scenario, method, hinf, mrac)
    packed = pack_loop(scenario, method, hinf=hinf, mrac=mrac, friction=friction)
    T = np.ascontiguousarray(scenario.timepts if timepts is None else timepts, dtype=float).reshape(-1)
    if T.size < 2 or not np.all(np.diff(T) > 0) or not np.all(np.isfinite(T)):
        raise ValueError("timepts must be at least two finite, strictly increasing times")
    rtol = float(scenario.rtol if rtol is None else rtol)
    atol = float(scenario.atol if atol is None else atol)
    max_step = float(scenario.max_step if max_step is None else max_step)
    for label, v in (("rtol", rtol), ("atol", atol), ("max_step", max_step)):
        if not v > 0:
            raise ValueError(f"{label} must be > 0, got {v!r}")
    solver_method = solver_method or scenario.method
    tab = _get_tableau(solver_method)
    n = packed.nstates
    if initial_state is None:
        x0 = np.zeros(n)
        x0[2] = scenario.rope.value(0.0)[0]
    else:
        x0 = np.array(initial_state, dtype=float).reshape(-1)
        if x0.shape != (n,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial_state must be {n} finite values ({packed.state_labels}); got {x0}")
    max_switches = int(max_switches)
    N = T.size
    X = np.zeros((n, N))
    Y = np.zeros((packed.noutputs, N))
    modes = np.zeros(N, dtype=np.int64)
    stats = np.zeros(8)
    nbuf = min(max_switches + 1, _SWITCH_BUFFER)
    while True:
        sw_t = np.zeros(nbuf)
        sw_m = np.zeros(nbuf, dtype=np.int64)
        code = _run_and_output(x0, T, *packed.args(), *tab, rtol, atol, max_step, max_switches,
                               X, Y, modes, sw_t, sw_m, stats)
        nsw = int(stats[0])
        if code != ERR_OK or nsw <= nbuf or nbuf > max_switches:
            break
        nbuf = max_switches + 1  # the switch log overflowed: run again with room for every switch
    if code != ERR_OK:
        raise FastSimulationError(
            f"{method}_loop (engine 'fast'): {ERROR_MESSAGES.get(code, f'error {code}')} at t ≈ {stats[6]:g} s "
            f"after {nsw} friction switches"
        )
    if packed.friction == eq.FRICTION_EXACT:
        fmode = modes.astype(float)
    else:
        xi_dot = X[3]
        fmode = np.sign(xi_dot)
        if packed.friction_name == "karnopp":
            fmode[np.abs(xi_dot) < scenario.v_band] = 0.0
    outputs = np.vstack([Y, fmode])
    resp = ct.TimeResponseData(
        T, outputs, X, np.zeros((0, N)),
        output_labels=list(packed.output_labels) + ["friction_mode"],
        state_labels=list(packed.state_labels), input_labels=[],
        sysname=f"{method}_loop", params={}, title=f"{method} ({packed.friction_name} friction, fast kernel)",
        success=True, message=f"{nsw} friction switches", issiso=False,
    )
    resp.switch_times = sw_t[:nsw].copy()
    resp.switch_modes = sw_m[:nsw].astype(int)
    resp.nfev = int(stats[1])
    resp.nsteps = int(stats[2])
    resp.nrejected = int(stats[3])
    resp.nsegments = int(stats[4])
    resp.nevent_evals = int(stats[5])
    resp.mode_names = dict(MODE_NAMES)
    resp.scenario = scenario
    resp.method = method
    resp.engine = "fast"
    resp.friction = packed.friction_name
    resp.hinf = hinf
    resp.mrac = mrac
    resp.compiled = NUMBA_ENABLED
    resp.wall_time = time.perf_counter() - start
    return resp

