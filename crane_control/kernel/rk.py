"""Compiled, resumable Runge-Kutta integration with exact stick-slip events.

A port of :func:`scipy.integrate.solve_ivp`'s explicit Runge-Kutta solvers
(``"RK45"`` and ``"DOP853"``: step-size control, initial-step heuristic, RMS
error norm, dense output) with the event logic of
:func:`~crane_control.simulate_hybrid`, split into its named steps:

* :func:`start_segment` - derivative and initial step at a segment start;
* :func:`take_step` - one accepted step (rejecting and shrinking as needed),
  its physical bounds (:func:`check_bounds`), its event check
  (:func:`crossed`) and, when an output time or an event falls in it, its
  continuous extension (evaluated by :func:`dense_eval`);
* :func:`locate_event` - Illinois regula falsi on the dense output;
* :func:`emit_outputs` - the states at the output times inside the step;
* :func:`switch_mode` - the friction mode entered at an event;
* :func:`check_bounds` - the physical bounds every accepted state must meet;
* :func:`run_chunk` - the driver loop, which returns after ``chunk_steps``
  steps so that Python can react (Ctrl-C, growing the switch log) and then
  resume bit for bit from the saved integrator state.

The model enters only through :func:`~crane_control.kernel.loop.model_rhs`
(the fused closed loop) and the packed ``args`` tuple.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import DOP853, RK45

from .. import equations as eq
from .._jit import njit
from .loop import model_rhs, model_rhs_inline

__all__ = [
    "SOLVERS", "ERROR_MESSAGES", "PAUSED", "tableau", "new_work", "new_state",
    "start_segment", "take_step", "crossed", "dense_eval", "event_value", "locate_event",
    "emit_outputs", "switch_mode", "check_bounds", "run_chunk",
]

#: Integration methods (codes).
SOLVERS = {"RK45": 0, "DOP853": 1}

# --- return codes -------------------------------------------------------------
PAUSED = -1
ERR_OK = 0
ERR_NONFINITE = 1
ERR_STEP_TOO_SMALL = 2
ERR_MAX_SWITCHES = 3
ERR_ROPE = 4
ERR_SWING = 5
ERR_TRAVEL = 6
ERR_BUDGET = 7

#: Meaning of the return codes of :func:`run_chunk`.
ERROR_MESSAGES = {
    ERR_OK: "ok",
    ERR_NONFINITE: "non-finite state",
    ERR_STEP_TOO_SMALL: "required step size is less than spacing between numbers",
    ERR_MAX_SWITCHES: "too many friction switches (chattering); raise max_switches or check the controller",
    ERR_ROPE: "rope length l <= 0 or non-finite (the model needs l > 0)",
    ERR_SWING: "swing angle |gamma| >= pi/2 (the load is at or above the jib: the loop is unstable)",
    ERR_TRAVEL: "trolley position |xi| beyond the travel bound (the loop is unstable)",
    ERR_BUDGET: "step budget exhausted (max_steps accepted plus rejected steps)",
}

# --- layout of the saved integrator state -----------------------------------
I_MODE, I_K, I_FRESH, I_NSW, I_NFEV, I_NSTEPS, I_NREJ, I_NSEG, I_NEVT, I_CODE = range(10)
N_ISTATE = 10
F_T, F_HABS, F_GOLD = range(3)
N_FSTATE = 3

# Step-size control of scipy's RungeKutta (Hairer-Norsett-Wanner II.4).
_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0
_EPS = float(np.finfo(float).eps)
_HALF_PI = 0.5 * math.pi


# Rows of the stage table (``Kst``): DOP853's 12 stages, the derivative at the step's end and the 3 extra
# stages of its dense output.
N_STAGE_ROWS = 16
# Stage vectors are padded to a multiple of this many entries (zeros), so the compiled combination of
# stages runs whole SIMD vectors and no remainder loop.
_PAD = 8


def tableau(name: str) -> tuple:
    """``(meth, n_stages, err_order, AX, CX, EM, DM, ROWS)`` of scipy's solver ``name``.

    ``AX`` (16, 16) and ``CX`` (16,) are the stages in one table: row ``s <
    n_stages`` is ``A[s]`` at ``C[s]``, row ``n_stages`` is ``B`` at 1 (the
    new state, whose derivative is the next step's first stage), and the
    rows after it are DOP853's extra dense-output stages ``A_EXTRA`` at
    ``C_EXTRA``; ``ROWS = [1, n_stages + 1, n_stages + 1 + n_extra]``
    delimits the rows of a step and of the dense output.  ``EM`` holds the
    error estimate's weights (RK45 ``[E]``, DOP853 ``[E5, E3]``) and ``DM``
    the dense output's (RK45 ``P`` transposed, DOP853 ``D``), one row per
    combination.  Both methods pass the same tuple type.

    Examples
    --------
    >>> from crane_control.kernel.rk import tableau
    >>> meth, n_stages, err_order, AX, CX, EM, DM, ROWS = tableau("DOP853")
    >>> meth, n_stages, err_order, AX.shape, ROWS
    (1, 12, 7.0, (16, 16), array([ 1, 13, 16]))
    >>> tableau("RK45")[:3]
    (0, 6, 4.0)
    >>> tableau("LSODA")
    Traceback (most recent call last):
        ...
    ValueError: engine 'fast' supports solver_method ['DOP853', 'RK45'], got 'LSODA'
    """
    def c(a):
        return np.ascontiguousarray(a, dtype=float)

    def stages(A, B, C, A_extra, C_extra):
        n_stages = B.size
        AX = np.zeros((N_STAGE_ROWS, N_STAGE_ROWS))
        CX = np.zeros(N_STAGE_ROWS)
        AX[:n_stages, :A.shape[1]] = A
        CX[:n_stages] = C
        AX[n_stages, :n_stages] = B
        CX[n_stages] = 1.0
        AX[n_stages + 1:n_stages + 1 + A_extra.shape[0], :A_extra.shape[1]] = A_extra
        CX[n_stages + 1:n_stages + 1 + C_extra.size] = C_extra
        rows = np.array([1, n_stages + 1, n_stages + 1 + A_extra.shape[0]], dtype=np.int64)
        return AX, CX, rows

    if name == "RK45":
        AX, CX, rows = stages(RK45.A, RK45.B, RK45.C, np.zeros((0, 1)), np.zeros(0))
        return (0, 6, 4.0, AX, CX, c(RK45.E[None, :]), c(RK45.P.T), rows)
    if name == "DOP853":
        AX, CX, rows = stages(DOP853.A, DOP853.B, DOP853.C, DOP853.A_EXTRA, DOP853.C_EXTRA)
        return (1, 12, 7.0, AX, CX, c(np.vstack([DOP853.E5, DOP853.E3])), c(DOP853.D), rows)
    raise ValueError(f"engine 'fast' supports solver_method {sorted(SOLVERS)}, got {name!r}")


def new_work(n: int) -> tuple:
    """Scratch ``(Kst, Fd, y_new, y_old, ytmp, f_new, scale, err, ye, scratch, acc, acc2)`` for ``n`` states.

    The stage table ``Kst``, the dense coefficients ``Fd`` and the stage
    combinations ``acc`` and ``acc2`` (two rows, the error estimates) have
    ``n`` padded to a multiple of 8; their padding stays zero.

    Examples
    --------
    >>> from crane_control.kernel.rk import new_work
    >>> work = new_work(7)
    >>> len(work), work[0].shape, work[2].shape  # stage table padded to 8 states; y_new
    (12, (16, 8), (7,))
    """
    npad = -(-n // _PAD) * _PAD
    return (np.zeros((N_STAGE_ROWS, npad)), np.zeros((7, npad)), *(np.zeros(n) for _ in range(8)),
            np.zeros(npad), np.zeros((2, npad)))


def new_state(t0: float, mode: int) -> tuple[np.ndarray, np.ndarray]:
    """Fresh saved state ``(ist, fst)``: at ``t0`` in ``mode``, a segment to start.

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel.rk import new_state
    >>> ist, fst = new_state(0.0, eq.MODE_STICK)
    >>> ist.dtype, fst.tolist()
    (dtype('int64'), [0.0, 0.0, 0.0])
    """
    ist = np.zeros(N_ISTATE, dtype=np.int64)
    fst = np.zeros(N_FSTATE)
    ist[I_MODE] = mode
    ist[I_FRESH] = 1
    fst[F_T] = t0
    return ist, fst


@njit
def _rms_scaled(v, scale):
    acc = 0.0
    for i in range(v.size):
        q = v[i] / scale[i]
        acc += q * q
    return math.sqrt(acc / v.size)


@njit(inline=True)
def _combine(Kst, w, m, out):
    """``out[i] = sum_j Kst[j, i] w[j]`` over ``j < m``, summed in ``j`` order, zero weights skipped.

    Row by row so the inner loop runs over the contiguous state index (the
    compiler vectorises it, and the rows' padding to a multiple of 8 leaves
    no remainder loop); every ``out[i]`` is still accumulated in ascending
    ``j`` from ``0.0``, as a scalar loop would (the first row is added to an
    explicit ``0.0``, which is the zeroing pass folded into it).
    """
    n = out.size
    first = True
    for j in range(m):
        wj = w[j]
        if wj != 0.0:
            if first:
                for i in range(n):
                    out[i] = 0.0 + Kst[j, i] * wj
                first = False
            else:
                for i in range(n):
                    out[i] += Kst[j, i] * wj
    if first:
        for i in range(n):
            out[i] = 0.0


@njit
def _combine_rows(Kst, Wm, m, out, o0):
    """``out[o0 + r, i] = sum_j Kst[j, i] Wm[r, j]`` over ``j < m`` for every row ``r`` of ``Wm``.

    :func:`_combine` for several weight rows at once (the error estimates,
    the dense output): each stage row is read once, and the rows' sums, each
    still accumulated in ascending ``j`` with zero weights skipped, run side
    by side.
    """
    nr = Wm.shape[0]
    n = out.shape[1]
    for r in range(nr):
        for i in range(n):
            out[o0 + r, i] = 0.0
    for j in range(m):
        Kj = Kst[j]
        for r in range(nr):
            w = Wm[r, j]
            if w != 0.0:
                o = out[o0 + r]
                for i in range(n):
                    o[i] += Kj[i] * w


@njit(inline=True)
def _event_of(mode, F_total, xi_dot, f_s):
    """The event value of ``mode`` given the state's ``F_total`` and ``xi_dot`` (see :func:`event_value`)."""
    return abs(F_total) - f_s if mode == eq.MODE_STICK else xi_dot


@njit
def event_value(mode, t, y, f_s, args, scratch):
    """Event function of ``mode``: stick ``|F_total| - f_s`` (breakaway); slip ``xi_dot`` (velocity zero).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.rk import event_value
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> y, scratch = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0]), np.zeros(7)
    >>> event_value(eq.MODE_STICK, 0.0, y, packed.f_s, packed.args(), scratch)  # |F_total| - f_s, at rest
    -2.3
    >>> y[3] = 0.03
    >>> event_value(eq.MODE_SLIP_POS, 0.0, y, packed.f_s, packed.args(), scratch)  # xi_dot
    0.03
    """
    if mode != eq.MODE_STICK:
        return y[3]
    F, ok = model_rhs(t, y, mode, args, scratch)
    return _event_of(mode, F, y[3], f_s)


@njit
def start_segment(t, y, f, mode, args, tab, t_end, rtol, atol, max_step, work):
    """Derivative ``f(t, y)`` (into ``f``) and the initial step of a segment (scipy's ``select_initial_step``).

    Returns ``(ok, h_abs, F_total)``; two right-hand-side evaluations.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.rk import new_work, start_segment, tableau
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> y, f = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0]), np.zeros(7)
    >>> ok, h0, F_total = start_segment(0.0, y, f, eq.MODE_STICK, packed.args(), tableau("DOP853"), 10.0,
    ...                                 1e-8, 1e-10, 0.02, new_work(7))
    >>> ok, F_total
    (True, 0.0)
    >>> print(f"first step {h0:.1e} s")
    first step 1.0e-04 s
    """
    err_order = tab[2]
    ytmp = work[4]
    scale = work[6]
    err = work[7]
    scratch = work[9]
    n = y.size
    F_cur, ok = model_rhs(t, y, mode, args, f)
    if not ok:
        return False, 0.0, F_cur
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
    _, ok = model_rhs(t + h0, ytmp, mode, args, scratch)
    if not ok:
        return False, 0.0, F_cur
    for i in range(n):
        err[i] = scratch[i] - f[i]
    d2 = _rms_scaled(err, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (err_order + 1.0))
    return True, min(100.0 * h0, h1, interval, max_step), F_cur


@njit(inline=True)
def _stages(t0, base, h, mode, args, tab, s_first, s_last, y_end, work):
    """Stages ``s_first <= s < s_last`` of the stage table from ``(t0, base)``, each into ``Kst[s]``.

    Stage ``s`` evaluates the right-hand side at ``t0 + CX[s] h`` and
    ``base + h sum_j AX[s, j] Kst[j]`` (``j < s``, scipy's ``rk_step``); the
    state of row ``n_stages`` (``B``: the step's new state) is left in
    ``y_end``.  The right-hand side is compiled into this loop, and this
    loop is compiled into :func:`take_step`'s one call site, so that every
    stage of the run (a step's and its dense output's) runs the same
    machine code with no call in between (a call passes every array of
    ``args``, ``tab`` and ``work`` as seven or more machine words: about a
    fifth of the kernel's time).  Every argument is a run-time value (a
    literal would compile a second copy).  Returns ``(ok, F_total of the
    last stage, nfev)``; a failed evaluation ends a step's stages (the
    dense output's are completed, as scipy's are).
    """
    n_stages = tab[1]
    AX = tab[3]
    CX = tab[4]
    Kst = work[0]
    ytmp = work[4]
    acc = work[10]
    n = base.size
    F = 0.0
    ok = True
    nfev = 0
    for s in range(s_first, s_last):
        _combine(Kst, AX[s], s, acc)
        out = y_end if s == n_stages else ytmp
        for i in range(n):
            out[i] = base[i] + acc[i] * h
        F, ok = model_rhs_inline(t0 + CX[s] * h, out, mode, args, Kst[s])
        nfev += 1
        if not ok and s <= n_stages:
            break
    return ok, F, nfev


@njit(inline=True)
def _error_norm(h, y, tab, rtol, atol, work):
    """scipy's error norm of the step whose stages are in ``Kst`` (NaN becomes inf)."""
    meth = tab[0]
    n_stages = tab[1]
    EM = tab[5]
    Kst = work[0]
    y_new = work[2]
    scale = work[6]
    acc2 = work[11]
    err = acc2[0]
    a3 = acc2[1]
    n = y.size
    for i in range(n):
        scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
    _combine_rows(Kst, EM, n_stages + 1, acc2, 0)
    if meth == 0:
        acc = 0.0
        for i in range(n):
            q = (err[i] * h) / scale[i]
            acc += q * q
        error_norm = math.sqrt(acc / n)
    else:
        e5 = 0.0
        e3 = 0.0
        for i in range(n):  # the divisions first, in a loop the compiler vectorises
            err[i] = err[i] / scale[i]
            a3[i] = a3[i] / scale[i]
        for i in range(n):
            e5 += err[i] * err[i]
            e3 += a3[i] * a3[i]
        if e5 == 0.0 and e3 == 0.0:
            error_norm = 0.0
        else:
            error_norm = abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * n)
    if not (error_norm == error_norm):  # NaN
        return math.inf
    return error_norm


@njit(inline=True)
def _dense_coefficients(h, y_old, tab, work):
    """The dense output of the accepted step into ``Fd`` (scipy's ``_dense_output_impl``).

    RK45: ``Q = K^T P`` (Shampine 1986 quartic); DOP853: ``F`` of
    Hairer-Nørsett-Wanner's continuous extension, from the step's stages
    and its three extra stages (already in ``Kst``).  The new state and
    derivative are ``y_new`` and ``f_new`` of ``work``.
    """
    meth = tab[0]
    n_stages = tab[1]
    DM = tab[6]
    Kst = work[0]
    Fd = work[1]
    y = work[2]
    f = work[5]
    n = y_old.size
    if meth == 0:
        _combine_rows(Kst, DM, n_stages + 1, Fd, 0)
        return
    for i in range(n):
        dy = y[i] - y_old[i]
        Fd[0, i] = dy
        Fd[1, i] = h * Kst[0, i] - dy
        Fd[2, i] = 2.0 * dy - h * (f[i] + Kst[0, i])
    _combine_rows(Kst, DM, Kst.shape[0], Fd, 3)
    for m in range(3, 7):
        for i in range(n):
            Fd[m, i] = h * Fd[m, i]


@njit(inline=True)
def crossed(mode, g_old, g_new):
    """Whether the event of ``mode`` happened between the event values ``g_old`` and ``g_new``.

    ``solve_ivp``'s ``find_active_events`` with the mode's direction: in
    stick and in slip- the event value rises through zero, in slip+ it
    falls.

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel.rk import crossed
    >>> crossed(eq.MODE_STICK, -0.1, 0.2)  # |F_total| - f_s rose through zero: breakaway
    True
    >>> crossed(eq.MODE_SLIP_POS, 0.02, -0.01), crossed(eq.MODE_SLIP_POS, 0.02, 0.01)  # xi_dot falls through zero
    (True, False)
    """
    if mode == eq.MODE_STICK or mode == eq.MODE_SLIP_NEG:
        return g_old <= 0.0 and g_new >= 0.0
    return g_old >= 0.0 and g_new <= 0.0


@njit(inline=True)
def take_step(t, y, f, h_abs, mode, args, tab, t_end, rtol, atol, max_step, xi_max, exact, f_s, g_old,
              t_next_output, work):
    """One accepted step from ``(t, y)``, its checks, and its dense output when the step needs one.

    The attempts reject and shrink as scipy's ``RungeKutta._step_impl``;
    the accepted state must pass :func:`check_bounds`; its event value
    ``g_new`` (exact friction) decides whether the mode's event happened
    (:func:`crossed`).  When it did, or when the step reaches the next
    output time ``t_next_output``, the step's dense output is built
    (:func:`_dense_coefficients`; DOP853's three extra stages first).  The
    trial stages and the extra stages start from the same ``(t, y)`` with
    the same ``h``, so they share one evaluation loop (:func:`_stages`).

    Returns ``(code, accepted, t_new, h, h_abs_next, g_new, hit, nfev,
    nrej)``: ``code`` is ``ERR_OK``, a failure of the attempts
    (``accepted`` False) or the bound the accepted state breaks.  The new
    state and derivative are ``y_new`` and ``f_new`` of ``work`` (``y`` and
    ``f`` are not changed); ``Fd`` holds the step's dense output whenever
    ``hit`` or the step reaches ``t_next_output``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.rk import new_work, start_segment, tableau, take_step
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> args, tab, work = packed.args(), tableau("DOP853"), new_work(7)
    >>> y, f = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0]), np.zeros(7)
    >>> ok, h, F = start_segment(0.0, y, f, eq.MODE_STICK, args, tab, 10.0, 1e-8, 1e-10, 0.02, work)
    >>> g_old = abs(F) - packed.f_s  # the stick event value at the start
    >>> code, accepted, t_new, h_used, h_next, g_new, hit, nfev, nrej = take_step(
    ...     0.0, y, f, h, eq.MODE_STICK, args, tab, 10.0, 1e-8, 1e-10, 0.02, np.inf, True, packed.f_s, g_old,
    ...     0.005, work)
    >>> code, accepted, hit, nfev, nrej  # ERR_OK, no breakaway, DOP853's 12 stages
    (0, True, False, 12, 0)
    >>> bool(t_new == h_used == h and h_next > h)
    True
    """
    meth = tab[0]
    n_stages = tab[1]
    rows = tab[7]
    Kst = work[0]
    y_new = work[2]
    ytmp = work[4]
    f_new = work[5]
    n = y.size
    err_exp = -1.0 / (tab[2] + 1.0)
    min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
    if h_abs > max_step:
        h_abs = max_step
    elif h_abs < min_step:
        h_abs = min_step
    rejected = False
    nonfinite = False
    nfev = 0
    nrej = 0
    t_new = t
    h = 0.0
    h_next = h_abs
    g_new = 0.0
    hit = False
    extra = False  # False: the trial stages of a step; True: the accepted step's extra dense stages
    while True:
        if extra:
            s_first = rows[1]
            s_last = rows[2]
            out = ytmp
        else:
            if h_abs < min_step:
                code = ERR_NONFINITE if nonfinite else ERR_STEP_TOO_SMALL
                return code, False, t, 0.0, h_abs, 0.0, False, nfev, nrej
            t_new = t + h_abs
            if t_new - t_end > 0.0:
                t_new = t_end
            h = t_new - t
            h_abs = abs(h)
            for i in range(n):
                Kst[0, i] = f[i]
            s_first = rows[0]
            s_last = rows[1]
            out = y_new
        # the step loop's one call site of the inlined rhs: a second one would compile (and cache) it again
        ok, F, nf = _stages(t, y, h, mode, args, tab, s_first, s_last, out, work)
        nfev += nf
        if not extra:
            if ok:
                error_norm = _error_norm(h, y, tab, rtol, atol, work)
                if error_norm == math.inf:
                    nonfinite = True
            else:
                error_norm = math.inf
                nonfinite = True
            if error_norm >= 1.0:
                fac = _SAFETY * error_norm ** err_exp if error_norm < math.inf else 0.0
                h_abs *= max(_MIN_FACTOR, fac)
                rejected = True
                nrej += 1
                continue
            # --- accepted
            if error_norm == 0.0:
                factor = _MAX_FACTOR
            else:
                factor = min(_MAX_FACTOR, _SAFETY * error_norm ** err_exp)
            if rejected:
                factor = min(1.0, factor)
            h_next = h_abs * factor
            for i in range(n):
                f_new[i] = Kst[n_stages, i]
            code = check_bounds(y_new, xi_max)
            if code != ERR_OK:
                return code, True, t_new, h, h_next, 0.0, False, nfev, nrej
            if exact:
                g_new = _event_of(mode, F, y_new[3], f_s)
                hit = crossed(mode, g_old, g_new)
            if not (hit or t_next_output <= t_new):
                return ERR_OK, True, t_new, h, h_next, g_new, hit, nfev, nrej
            if meth == 1:  # DOP853's continuous extension needs three extra stages first
                extra = True
                continue
        _dense_coefficients(h, y, tab, work)
        return ERR_OK, True, t_new, h, h_next, g_new, hit, nfev, nrej


@njit
def dense_eval(meth, t, t_old, h, y_old, Fd, out):
    """Dense output at ``t`` of the last step (scipy's RkDenseOutput / Dop853DenseOutput).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.rk import dense_eval, new_work, start_segment, tableau, take_step
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> args, tab, work = packed.args(), tableau("DOP853"), new_work(7)
    >>> y, f = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0]), np.zeros(7)
    >>> ok, h, F = start_segment(0.0, y, f, eq.MODE_STICK, args, tab, 10.0, 1e-8, 1e-10, 0.02, work)
    >>> step = take_step(0.0, y, f, h, eq.MODE_STICK, args, tab, 10.0, 1e-8, 1e-10, 0.02, np.inf, True,
    ...                  packed.f_s, abs(F) - packed.f_s, 0.0, work)  # an output time is due: dense output
    >>> t_new, h_used = step[2], step[3]
    >>> out = np.zeros(7)
    >>> dense_eval(tab[0], t_new, 0.0, h_used, y, work[1], out)
    >>> bool(np.allclose(out, work[2], rtol=1e-14, atol=0.0))  # at the step's end: its new state
    True
    """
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
def locate_event(t_old, t, g_old, g_new, h, y_old, mode, f_s, args, tab, work):
    """Event time in ``[t_old, t]`` by the Illinois variant of regula falsi on the dense output.

    ``g_old``, ``g_new`` are the event values at the ends (a sign change).
    The returned time keeps the side of ``g_new`` (the event has happened
    there), to ``4 eps`` absolute plus relative tolerance as ``solve_ivp``'s
    ``brentq``.  Returns ``(te, nevt)``; the state at ``te`` is left in
    ``ye``.

    Examples
    --------
    A trolley sliding at 1 cm/s with no current stops within a few
    milliseconds: step until the slip event happens, then locate it.

    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.rk import locate_event, new_work, start_segment, tableau, take_step
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> args, tab, work, mode = packed.args(), tableau("DOP853"), new_work(7), eq.MODE_SLIP_POS
    >>> y, f = np.array([0.0, 0.0, 0.6, 0.01, 0.0, 0.0, 0.0]), np.zeros(7)
    >>> ok, h, _ = start_segment(0.0, y, f, mode, args, tab, 1.0, 1e-8, 1e-10, 0.02, work)
    >>> t, g_old = 0.0, y[3]
    >>> while True:
    ...     _, _, t_new, h_used, h, g_new, hit, _, _ = take_step(
    ...         t, y, f, h, mode, args, tab, 1.0, 1e-8, 1e-10, 0.02, np.inf, True, packed.f_s, g_old, 1.0, work)
    ...     if hit:
    ...         break
    ...     t, g_old, y[:], f[:] = t_new, g_new, work[2], work[5]
    >>> te, nevt = locate_event(t, t_new, g_old, g_new, h_used, y, mode, packed.f_s, args, tab, work)
    >>> print(f"stops at t = {1e3 * te:.2f} ms, xi_dot = {abs(work[8][3]):.0e} m/s")
    stops at t = 5.02 ms, xi_dot = 0e+00 m/s
    """
    meth = tab[0]
    Fd = work[1]
    ye = work[8]
    scratch = work[9]
    a_ = t_old
    fa = g_old
    b_ = t
    fb = g_new
    nevt = 0
    if fa == 0.0:
        te = a_
    elif fb == 0.0:
        te = b_
    else:
        side = 0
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
            dense_eval(meth, c, t_old, h, y_old, Fd, ye)
            fc = event_value(mode, c, ye, f_s, args, scratch)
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
    dense_eval(meth, te, t_old, h, y_old, Fd, ye)
    return te, nevt


@njit
def emit_outputs(T, k, t_lim, t_old, h, y_old, mode, meth, Fd, X, modes, ye):
    """States at the output times ``T[k] <= t_lim`` of the step from ``t_old``; returns the next ``k``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.rk import emit_outputs, new_work, start_segment, tableau, take_step
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> args, tab, work = packed.args(), tableau("DOP853"), new_work(7)
    >>> y, f = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0]), np.zeros(7)
    >>> ok, h, F = start_segment(0.0, y, f, eq.MODE_STICK, args, tab, 10.0, 1e-8, 1e-10, 0.02, work)
    >>> step = take_step(0.0, y, f, h, eq.MODE_STICK, args, tab, 10.0, 1e-8, 1e-10, 0.02, np.inf, True,
    ...                  packed.f_s, abs(F) - packed.f_s, 0.0, work)
    >>> t_new, h_used = step[2], step[3]
    >>> T = np.array([0.0, 0.5 * t_new, t_new, 1.0])  # T[0] was emitted before the step
    >>> X, modes = np.full((7, T.size), np.nan), np.zeros(T.size, dtype=np.int64)
    >>> emit_outputs(T, 1, t_new, 0.0, h_used, y, eq.MODE_STICK, tab[0], work[1], X, modes, work[9])
    3
    >>> bool(np.all(np.isfinite(X[:, 1:3]))), bool(np.isnan(X[0, 3]))  # T[3] = 1 s lies beyond the step
    (True, True)
    """
    n = y_old.size
    while k < T.size and T[k] <= t_lim:
        dense_eval(meth, T[k], t_old, h, y_old, Fd, ye)
        for i in range(n):
            X[i, k] = ye[i]
        modes[k] = mode
        k += 1
    return k


@njit
def switch_mode(te, ye, mode, f_s, args, scratch):
    """The friction mode entered at an event at ``(te, ye)``: the decisions of :mod:`crane_control.equations`.

    From stick (breakaway) slip in the direction of ``F_total``
    (:func:`~crane_control.equations.mode_at_breakaway`); at a velocity zero
    ``xi_dot := 0`` and :func:`~crane_control.equations.mode_at_rest`.
    Returns ``(new_mode, ok)``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.rk import switch_mode
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> args, scratch = packed.args(), np.zeros(7)
    >>> at_rest = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0])
    >>> switch_mode(0.1, at_rest.copy(), eq.MODE_SLIP_POS, packed.f_s, args, scratch)  # no force: it sticks
    (0, True)
    >>> pushed = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 1.0])  # a large integrated error: the servo pushes
    >>> switch_mode(0.1, pushed, eq.MODE_STICK, packed.f_s, args, scratch)  # breakaway towards +xi
    (1, True)
    """
    if mode == eq.MODE_STICK:
        F, ok = model_rhs(te, ye, eq.MODE_STICK, args, scratch)
        return eq.mode_at_breakaway(F), ok
    ye[3] = 0.0
    F, ok = model_rhs(te, ye, eq.MODE_STICK, args, scratch)
    return eq.mode_at_rest(f_s, F), ok


@njit
def check_bounds(y, xi_max):
    """``ERR_OK`` when the accepted state is physical, else the code of the first bound it breaks.

    Bounds: every state finite; rope length ``l > 0``; swing angle
    ``|gamma| < pi/2`` (the load below the jib); trolley ``|xi| <= xi_max``.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.kernel.rk import ERROR_MESSAGES, check_bounds
    >>> y = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0])
    >>> ERROR_MESSAGES[check_bounds(y, np.inf)]
    'ok'
    >>> y[1] = 2.0  # the load above the jib
    >>> ERROR_MESSAGES[check_bounds(y, np.inf)]
    'swing angle |gamma| >= pi/2 (the load is at or above the jib: the loop is unstable)'
    """
    for i in range(y.size):
        if not math.isfinite(y[i]):
            return ERR_NONFINITE
    if not y[2] > 0.0:
        return ERR_ROPE
    if abs(y[1]) >= _HALF_PI:
        return ERR_SWING
    if abs(y[0]) > xi_max:
        return ERR_TRAVEL
    return ERR_OK


@njit
def _finish(ist, code):
    ist[I_CODE] = code
    return code


@njit
def run_chunk(T, y, f, ist, fst, args, tab, work, rtol, atol, max_step, max_switches, max_steps,
              chunk_steps, xi_max, X, modes, sw_t, sw_m):
    """Integrate from the saved state ``(y, f, ist, fst)`` for at most ``chunk_steps`` steps.

    Parameters
    ----------
    T : ndarray (N,)
        Increasing output times; the run spans ``[T[0], T[-1]]``.
    y, f : ndarray (n,)
        State and (within a segment) its derivative; updated in place.
    ist, fst : ndarray
        Saved integrator state (:func:`new_state`): mode, next output index,
        segment-start flag, counters; time, next step size, last event value.
    args, tab, work : tuple
        Packed loop (:meth:`PackedLoop.args`), :func:`tableau`, :func:`new_work`.
    rtol, atol, max_step : float
        As for :func:`scipy.integrate.solve_ivp`.
    max_switches, max_steps : int
        Error after this many friction switches / accepted plus rejected steps.
    chunk_steps : int
        Return :data:`PAUSED` after this many steps (and before a segment
        start when the switch log ``sw_t`` is full), to be called again.
    xi_max : float
        Travel bound of :func:`check_bounds` [m].
    X, modes : ndarray (n, N), (N,)
        Output: states at ``T`` and the friction mode of the segment that
        produced each.
    sw_t, sw_m : ndarray
        Output: switch times and the mode entered.

    Returns
    -------
    int
        :data:`PAUSED`, ``ERR_OK`` when ``T[-1]`` is reached, or an error
        code (:data:`ERROR_MESSAGES`); ``fst[F_T]`` is then where it happened.

    Notes
    -----
    Explicit embedded Runge-Kutta pairs of Dormand & Prince (1980), J.
    Comput. Appl. Math. 6(1), and DOP853 of Hairer, Nørsett & Wanner,
    *Solving Ordinary Differential Equations I*, sec. II.4-II.6, II.10.
    The mode logic is :func:`~crane_control.simulate_hybrid`'s: in slip the
    event is ``xi'`` reaching zero (falling in slip+, rising in slip-), in
    stick ``|F_total| - f_s`` rising through zero.  Each segment restarts the
    solver as ``solve_ivp`` does (fresh initial step).

    Examples
    --------
    The loop of :func:`~crane_control.kernel.run_packed`, written out:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.rk import ERROR_MESSAGES, PAUSED, new_state, new_work, run_chunk, tableau
    >>> scenario = cc.paper_scenario()
    >>> packed, T = pack_loop(scenario, "conventional"), scenario.timepts
    >>> y, f = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0]), np.zeros(7)
    >>> ist, fst = new_state(0.0, eq.MODE_STICK)
    >>> X, modes = np.full((7, T.size), np.nan), np.zeros(T.size, dtype=np.int64)
    >>> sw_t, sw_m = np.zeros(64), np.zeros(64, dtype=np.int64)
    >>> work, tab = new_work(7), tableau("DOP853")
    >>> code, chunks = PAUSED, 0
    >>> while code == PAUSED:  # at most 200 steps per call, resumed from the saved state
    ...     code = run_chunk(T, y, f, ist, fst, packed.args(), tab, work, 1e-8, 1e-10, 0.02, 100000, 100000, 200,
    ...                      np.inf, X, modes, sw_t, sw_m)
    ...     chunks += 1
    >>> ERROR_MESSAGES[code], chunks > 1
    ('ok', True)
    >>> print(f"breakaway at {sw_t[0]:.2f} s into mode {sw_m[0]:+d}")
    breakaway at 0.98 s into mode +1
    """
    N = T.size
    t_end = T[N - 1]
    exact = args[6] == eq.FRICTION_EXACT
    f_s = args[0][eq.P_FS]
    meth = tab[0]
    Fd = work[1]
    y_new = work[2]
    y_old = work[3]
    f_new = work[5]
    ye = work[8]
    scratch = work[9]
    n = y.size
    mode = ist[I_MODE]
    k = ist[I_K]
    t = fst[F_T]
    h_abs = fst[F_HABS]
    g_old = fst[F_GOLD]
    steps = 0
    code = PAUSED
    while True:
        if ist[I_FRESH]:
            if ist[I_NSW] >= sw_t.size:
                break  # switch log full: Python grows it and calls again
            ist[I_NSEG] += 1
            if t >= t_end:
                if k < N:
                    for i in range(n):
                        X[i, k] = y[i]
                    modes[k] = mode
                    k += 1
                code = ERR_OK
                break
            ok, h_abs, F_cur = start_segment(t, y, f, mode, args, tab, t_end, rtol, atol, max_step, work)
            ist[I_NFEV] += 2 if ok else 1
            if not ok:
                code = ERR_ROPE
                break
            g_old = _event_of(mode, F_cur, y[3], f_s) if exact else 0.0
            ist[I_FRESH] = 0
        if steps >= chunk_steps:
            break
        if ist[I_NSTEPS] + ist[I_NREJ] >= max_steps:
            code = ERR_BUDGET
            break
        # --- one accepted step, its bounds, its event check and (when needed) its dense output
        t_next = T[k] if k < N else math.inf
        code, accepted, t_new, h, h_abs, g_new, hit, nf, nr = take_step(
            t, y, f, h_abs, mode, args, tab, t_end, rtol, atol, max_step, xi_max, exact, f_s, g_old, t_next, work)
        ist[I_NFEV] += nf
        ist[I_NREJ] += nr
        steps += 1 + nr
        if not accepted:
            break
        ist[I_NSTEPS] += 1
        t_old = t
        for i in range(n):
            y_old[i] = y[i]
            y[i] = y_new[i]
            f[i] = f_new[i]
        t = t_new
        if code != ERR_OK:
            break
        te = t
        t_lim = t
        if hit:
            # --- locate event
            te, nevt = locate_event(t_old, t, g_old, g_new, h, y_old, mode, f_s, args, tab, work)
            ist[I_NEVT] += nevt
            t_lim = te
        # --- emit outputs in (t_old, t_lim]
        k = emit_outputs(T, k, t_lim, t_old, h, y_old, mode, meth, Fd, X, modes, scratch)
        if hit:
            # --- switch mode (the state at te is in ye)
            new_mode, ok = switch_mode(te, ye, mode, f_s, args, scratch)
            ist[I_NEVT] += 1
            if not ok:
                code = ERR_ROPE
                break
            sw_t[ist[I_NSW]] = te
            sw_m[ist[I_NSW]] = new_mode
            ist[I_NSW] += 1
            if ist[I_NSW] > max_switches:
                code = ERR_MAX_SWITCHES
                t = te
                break
            t = te
            for i in range(n):
                y[i] = ye[i]
            mode = new_mode
            ist[I_FRESH] = 1
        elif t >= t_end:
            code = ERR_OK
            break
        g_old = g_new
        code = PAUSED
    ist[I_MODE] = mode
    ist[I_K] = k
    fst[F_T] = t
    fst[F_HABS] = h_abs
    fst[F_GOLD] = g_old
    if code == ERR_OK and k != N:
        code = ERR_NONFINITE
    return _finish(ist, code)
