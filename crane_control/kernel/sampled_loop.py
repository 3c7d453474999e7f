"""The sampled (zero-order-hold) loop compiled: a digital controller with encoders around the held-current plant.

:func:`run_sampled` is the loop of :func:`crane_control.sampled.simulate_sampled`
(``engine="fast"``) in one compiled function: per sample it reads the
quantised encoders, estimates the velocities, steps the adaptive law, computes
and holds the current, advances the reference model and the servo integrator,
and integrates the crane over the hold interval with the event-driven
Runge-Kutta integrator of :mod:`crane_control.kernel.rk`
(:func:`~crane_control.kernel.rk.run_chunk` on the plant of
:func:`~crane_control.kernel.packing.pack_held_plant`).  Every step mirrors the
Python path's arithmetic; ``tests/test_sampled.py`` pins the two.

Like the rest of the kernel it allocates nothing (numba runs it without its
runtime): every array, scratch included, comes from the caller
(:func:`new_sampled_state`).
"""

from __future__ import annotations

import math

import numpy as np

from .. import equations as eq
from .._jit import njit
from ..stopping import new_stopping_state, stopping_step
from .loop import int_power, model_outputs, model_rhs, scheduled_gain_at, solve5
from .packing import S_IHOLD
from .rk import ERR_MAX_SWITCHES, F_T, I_FRESH, I_MODE, I_NFEV, I_NSW, N_FSTATE, N_ISTATE, PAUSED, run_chunk

__all__ = ["run_sampled", "expm_pade13", "new_sampled_state", "METHOD_CODES",
           "VELOCITY_CODES", "SAMPLED_DONE", "SAMPLED_PAUSED", "SAMPLED_PLANT_FAILED",
           "SAMPLED_CONTROLLER_NONFINITE", "SEGMENT_SWITCH_BUFFER", "C_XE", "C_XR", "C_W", "C_Z", "C_ZF",
           "C_PREV", "C_V", "C_REFL", "C_ZINIT", "C_PREVINIT", "C_PREVMODE", "C_IT", "N_CSTATE", "N_ROWS"]

#: Controller codes of :func:`run_sampled`.
METHOD_CODES = {"proposed": 0, "scheduled": 1}
#: Velocity-estimate codes (:data:`crane_control.sampled.VELOCITY_ESTIMATES`).
VELOCITY_CODES = {"observer": 0, "difference": 1, "exact": 2}

# --- return codes -----------------------------------------------------------------------------
SAMPLED_DONE = 0
SAMPLED_PAUSED = -1  # the switch log is full: grow it and call again
SAMPLED_PLANT_FAILED = 1  # the hold interval's integration failed (its rk code in info[1])
SAMPLED_CONTROLLER_NONFINITE = 2

#: Switches one hold interval may log; more is chattering, reported as the integrator's too-many-switches error.
SEGMENT_SWITCH_BUFFER = 1024

# --- layout of the controller state ``cs`` ------------------------------------------------------
C_XE = 0  # the servo integrator x_e
C_XR = 1  # the reference model's x_r, five entries
C_W = 6  # the adaptive weights, three
C_Z = 9  # the observer's prediction z_k|k-1, five
C_ZF = 14  # its filtered estimate z_k|k, five
C_PREV = 19  # the previous readings (backward difference), two
C_V = 21  # the velocity estimate, two
C_REFL = 23  # the rope length of the cached reference-model transition (nan: none)
C_ZINIT = 24  # 1 once the observer has its first reading
C_PREVINIT = 25  # 1 once the difference has a previous reading
C_PREVMODE = 26  # the mode the last hold interval ended in (nan: none yet)
C_IT = 27  # the last current computed
N_CSTATE = 28
#: Rows of the trace (``crane_control.sampled.SAMPLED_OUTPUTS``).
N_ROWS = 16

# Padé(13) coefficients and the scaling threshold theta_13 (Higham 2005, table 2.3)
_PADE13 = np.array([64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
                    129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
                    40840800.0, 960960.0, 16380.0, 182.0, 1.0])
_THETA13 = 5.371920351148152


def new_sampled_state(n_plant: int, n_samples: int, n_outputs: int) -> dict[str, np.ndarray]:
    """The arrays :func:`run_sampled` reads and writes, for a run of ``n_samples`` intervals.

    ``n_plant`` states and ``n_outputs`` outputs of the held-current plant;
    the trace ``rows`` has the :data:`N_ROWS` rows of
    :data:`crane_control.sampled.SAMPLED_OUTPUTS`.

    Examples
    --------
    >>> from crane_control.kernel.sampled_loop import N_CSTATE, new_sampled_state
    >>> st = new_sampled_state(6, 100, 15)
    >>> st["cs"].shape == (N_CSTATE,), st["rows"].shape, st["expm"].shape
    (True, (16, 101), (10, 6, 6))
    """
    cs = np.zeros(N_CSTATE)
    cs[C_REFL] = math.nan
    cs[C_PREVMODE] = math.nan
    return {
        "ss": new_stopping_state(),
        "cs": cs, "x": np.zeros(n_plant), "f": np.zeros(n_plant), "y": np.zeros(n_outputs),
        "rows": np.full((N_ROWS, n_samples + 1), math.nan), "mode": np.full(n_samples + 1, math.nan),
        "sw_t": np.zeros(4096), "sw_m": np.zeros(4096, dtype=np.int64),
        "seg_t": np.zeros(SEGMENT_SWITCH_BUFFER), "seg_m": np.zeros(SEGMENT_SWITCH_BUFFER, dtype=np.int64),
        "T2": np.zeros(2), "X2": np.zeros((n_plant, 2)), "modes2": np.zeros(2, dtype=np.int64),
        "ist": np.zeros(N_ISTATE, dtype=np.int64), "fst": np.zeros(N_FSTATE), "W58": np.zeros((5, 8)),
        "F": np.eye(6), "expm": np.zeros((10, 6, 6)), "xs": np.zeros((3, 5)), "info": np.zeros(4, dtype=np.int64),
        "scratch": np.zeros(n_plant),
    }


@njit
def _matmul(A, B, out):
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * B[k, j]
            out[i, j] = acc


@njit
def expm_pade13(A, E, out):
    """``out = exp(A)`` by scaling and squaring with the degree-13 Padé approximant; ``E`` (9, n, n) scratch.

    Notes
    -----
    N. J. Higham, "The scaling and squaring method for the matrix exponential
    revisited", SIAM J. Matrix Anal. Appl. 26(4), 2005, Algorithm 2.3 with
    ``m = 13`` at every norm (scipy's ``expm`` picks a lower degree for small
    norms; both are accurate to a few ulps of ``‖exp(A)‖``).  The Padé
    denominator is solved by Gaussian elimination with partial pivoting.

    Examples
    --------
    >>> import numpy as np
    >>> import scipy.linalg as sla
    >>> from crane_control.kernel.sampled_loop import expm_pade13
    >>> A = np.array([[0.0, 1.0], [-100.0, -2.0]]) * 0.05
    >>> out = np.zeros((2, 2))
    >>> expm_pade13(A, np.zeros((9, 2, 2)), out)
    >>> bool(np.allclose(out, sla.expm(A), rtol=1e-13, atol=1e-15))
    True
    """
    n = A.shape[0]
    b = _PADE13
    norm1 = 0.0
    for j in range(n):
        col = 0.0
        for i in range(n):
            col += abs(A[i, j])
        norm1 = max(norm1, col)
    s = 0
    if norm1 > _THETA13:
        s = int(math.ceil(math.log2(norm1 / _THETA13)))
    scale = 2.0 ** (-s)
    A1 = E[0]
    A2 = E[1]
    A4 = E[2]
    A6 = E[3]
    U = E[4]
    V = E[5]
    T1 = E[6]
    T2 = E[7]
    for i in range(n):
        for j in range(n):
            A1[i, j] = A[i, j] * scale
    _matmul(A1, A1, A2)
    _matmul(A2, A2, A4)
    _matmul(A4, A2, A6)
    for i in range(n):
        for j in range(n):
            T1[i, j] = b[13] * A6[i, j] + b[11] * A4[i, j] + b[9] * A2[i, j]
    _matmul(A6, T1, T2)
    for i in range(n):
        for j in range(n):
            T2[i, j] += b[7] * A6[i, j] + b[5] * A4[i, j] + b[3] * A2[i, j]
        T2[i, i] += b[1]
    _matmul(A1, T2, U)
    for i in range(n):
        for j in range(n):
            T1[i, j] = b[12] * A6[i, j] + b[10] * A4[i, j] + b[8] * A2[i, j]
    _matmul(A6, T1, V)
    for i in range(n):
        for j in range(n):
            V[i, j] += b[6] * A6[i, j] + b[4] * A4[i, j] + b[2] * A2[i, j]
        V[i, i] += b[0]
    # (V - U) R = (V + U): the denominator in T1 (eliminated in place), the right-hand sides in T2
    for i in range(n):
        for j in range(n):
            T1[i, j] = V[i, j] - U[i, j]
            T2[i, j] = V[i, j] + U[i, j]
    for c in range(n):
        piv = c
        big = abs(T1[c, c])
        for i in range(c + 1, n):
            if abs(T1[i, c]) > big:
                big = abs(T1[i, c])
                piv = i
        if piv != c:
            for j in range(n):
                tmp = T1[c, j]
                T1[c, j] = T1[piv, j]
                T1[piv, j] = tmp
                tmp = T2[c, j]
                T2[c, j] = T2[piv, j]
                T2[piv, j] = tmp
        for i in range(c + 1, n):
            fac = T1[i, c] / T1[c, c]
            for j in range(c + 1, n):
                T1[i, j] -= fac * T1[c, j]
            for j in range(n):
                T2[i, j] -= fac * T2[c, j]
    for col in range(n):
        for i in range(n - 1, -1, -1):
            acc = T2[i, col]
            for j in range(i + 1, n):
                acc -= T1[i, j] * out[j, col]
            out[i, col] = acc / T1[i, i]
    for _ in range(s):
        _matmul(out, out, E[8])
        for i in range(n):
            for j in range(n):
                out[i, j] = E[8][i, j]


@njit(inline=True)
def _observer_at(lengths, l):
    """Index and weight of the observer's interpolation in ``1/l`` (``VelocityObserver._weights``)."""
    n = lengths.size
    x = min(max(l, lengths[0]), lengths[n - 1])
    i = 0
    while i + 1 < n and lengths[i + 1] <= x:  # searchsorted(side="right") - 1
        i += 1
    i = min(i, n - 2)
    return i, (1.0 / x - 1.0 / lengths[i]) / (1.0 / lengths[i + 1] - 1.0 / lengths[i])


@njit
def _read_velocities(kind, cs, q0, q1, y, l, a_v, Ts, lengths, M):
    """``(position 0, position 1, velocity 0, velocity 1)`` from the readings (``_VelocityEstimate.read``)."""
    if kind == 2:  # exact: the quantised positions and the plant's own velocities
        cs[C_V] = y[4]
        cs[C_V + 1] = y[5]
        return q0, q1, y[4], y[5]
    if kind == 1:  # backward difference through a first-order low-pass
        if cs[C_PREVINIT] != 0.0:
            cs[C_V] = cs[C_V] + a_v * ((q0 - cs[C_PREV]) / Ts - cs[C_V])
            cs[C_V + 1] = cs[C_V + 1] + a_v * ((q1 - cs[C_PREV + 1]) / Ts - cs[C_V + 1])
        cs[C_PREV] = q0
        cs[C_PREV + 1] = q1
        cs[C_PREVINIT] = 1.0
        return q0, q1, cs[C_V], cs[C_V + 1]
    if cs[C_ZINIT] == 0.0:  # at rest at the first reading
        cs[C_Z] = q0
        cs[C_Z + 1] = q1
        for i in range(2, 5):
            cs[C_Z + i] = 0.0
        cs[C_ZINIT] = 1.0
    i, w = _observer_at(lengths, l)
    d0 = q0 - cs[C_Z]
    d1 = q1 - cs[C_Z + 1]
    for r in range(5):
        m0 = (1.0 - w) * M[i, r, 0] + w * M[i + 1, r, 0]
        m1 = (1.0 - w) * M[i, r, 1] + w * M[i + 1, r, 1]
        cs[C_ZF + r] = cs[C_Z + r] + (m0 * d0 + m1 * d1)
    cs[C_V] = cs[C_ZF + 2]
    cs[C_V + 1] = cs[C_ZF + 3]
    return cs[C_ZF], cs[C_ZF + 1], cs[C_ZF + 2], cs[C_ZF + 3]


@njit
def _observer_predict(cs, I_t, l, l_dot, lengths, Phi, Gam):
    """``z_k+1|k = Φ(l) z_k|k + Γ(l) [I_t, -2 l' γ'/l]`` (``VelocityObserver.predict``)."""
    i, w = _observer_at(lengths, l)
    swing_accel = -2.0 * l_dot * cs[C_ZF + 3] / l
    for r in range(5):
        acc = 0.0
        for c in range(5):
            acc += ((1.0 - w) * Phi[i, r, c] + w * Phi[i + 1, r, c]) * cs[C_ZF + c]
        cs[C_Z + r] = (acc + ((1.0 - w) * Gam[i, r, 0] + w * Gam[i + 1, r, 0]) * I_t
                       + ((1.0 - w) * Gam[i, r, 1] + w * Gam[i + 1, r, 1]) * swing_accel)


@njit
def _gain(method, K, GX, GY, GP, l_min, l_max, l, W58, k_out):
    """The servo gain at ``l`` into ``k_out``: constant, or ``K(l_c)`` of the schedule (held at its ends)."""
    if method == 0:
        for i in range(5):
            k_out[i] = K[i]
    else:
        k0, k1, k2, k3, k4 = scheduled_gain_at(GX, GY, GP, l_min, l_max, l, W58)
        k_out[0] = k0
        k_out[1] = k1
        k_out[2] = k2
        k_out[3] = k3
        k_out[4] = k4


@njit
def _weighted_error(method, P, PX, PP, l_min, l_max, l, e, W58):
    """``v = P(l) e``: the constant ``P``, or ``X(l_c)⁻¹ e`` of the scheduled MRAC (5x5 solve in ``W58``)."""
    if method == 0:
        for i in range(5):
            acc = 0.0
            for j in range(5):
                acc += P[i, j] * e[j]
            W58[i, 7] = acc
        return
    lc = min(max(l, l_min), l_max)
    for k in range(PP.shape[0]):
        w = int_power(lc, PP[k])
        for i in range(5):
            for j in range(5):
                if k == 0:
                    W58[i, j] = w * PX[k, i, j]
                else:
                    W58[i, j] += w * PX[k, i, j]
    for i in range(5):
        W58[i, 5] = e[i]
    solve5(W58)
    for i in range(5):
        W58[i, 7] = W58[i, 5]


@njit
def _adapt(method, cs, xs, l, phi1, phi2, phi3, C, P, PX, PP, l_min, l_max, Ts, W58, e):
    """One step of the σ-modified adaptive law with its dead zone (``_Controller.adapt``), into ``cs[C_W:]``."""
    for i in range(5):
        e[i] = cs[C_XR + i] - xs[i]
    _weighted_error(method, P, PX, PP, l_min, l_max, l, e, W58)
    norm2 = 0.0
    for i in range(5):
        norm2 += e[i] * W58[i, 7]
    dead_zone = C[2]
    mu = eq.dead_zone_weight(norm2, dead_zone) if dead_zone > 0.0 else 1.0
    b0 = C[5]
    s = b0 * W58[2, 7] + (b0 / l) * W58[3, 7]  # e P B_s(l), B_s = b0 [0, 0, 1, 1/l, 0]
    leak = mu * C[0] + (1.0 - mu) * C[1]
    phi = (phi1, phi2, phi3)
    for j in range(3):
        cs[C_W + j] = (cs[C_W + j] - Ts * mu * C[6 + j] * phi[j] * s) / (1.0 + Ts * leak)


@njit
def _reference_step(cs, r, l, kgain, Pn, w, Ts, F, E, A):
    """Exact ZOH step of the reference model ``x_r' = (A_s(l) + B_s(l) K(l)) x_r + e5 r`` (eq. (21)).

    The transition is that of the last length at which the rope had moved
    (:func:`~crane_control.equations.rope_schedule_moved`), as on the Python path.

    ``w``: the weight of ``l γ`` in the tracked position ``ξ - w l γ`` (1 the load, 0 the trolley).
    """
    if eq.rope_schedule_moved(l, cs[C_REFL]):  # one exponential per part-per-million of rope length
        # A_s(l) and B_s(l) column by column from the one servo model, eqs. (9)-(10)
        b = eq.servo_rhs_weighted(Pn, l, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, w)
        for j in range(5):
            col = eq.servo_rhs_weighted(Pn, l, 1.0 if j == 0 else 0.0, 1.0 if j == 1 else 0.0,
                                        1.0 if j == 2 else 0.0, 1.0 if j == 3 else 0.0, 1.0 if j == 4 else 0.0,
                                        0.0, 0.0, w)
            for i in range(5):
                A[i, j] = (col[i] + b[i] * kgain[j]) * Ts
            A[5, j] = 0.0
        for i in range(6):
            A[i, 5] = 0.0
        A[4, 5] = Ts
        expm_pade13(A, E, F)
        cs[C_REFL] = l
    for i in range(5):
        acc = 0.0
        for j in range(5):
            acc += F[i, j] * cs[C_XR + j]
        E[0][0, i] = acc + F[i, 5] * r
    for i in range(5):
        cs[C_XR + i] = E[0][0, i]


@njit
def run_sampled(k0, n, Ts, args, tab, work, rtol, atol, xi_max, max_steps, exact, f_s, method, velocity,
                semi_implicit, K, GX, GY, GP, PX, PP, P, C, Pn, a_v, lengths, Phi, Gam, M, res_xi, res_gamma,
                delay, noise, stop_on, sp, ss, cs, x, f, y, rows, mode_out, sw_t, sw_m, seg_t, seg_m, T2, X2, modes2,
                ist, fst, W58, F, E, xs, info, scratch):
    """Run the samples from ``k0`` to ``n`` of the sampled loop; returns ``(code, k)``, the sample reached.

    Parameters
    ----------
    k0, n : int
        First sample to run and the last sample index (``n`` hold intervals).
    Ts : float
        Sampling period [s].
    args, tab, work, rtol, atol, xi_max, max_steps
        The held-current plant (:func:`~crane_control.kernel.packing.pack_held_plant`),
        the integrator's tableau, scratch, tolerances, travel bound and step
        budget per hold interval (:func:`~crane_control.kernel.rk.run_chunk`).
    exact, f_s
        Whether the friction law is exact (modes), and the static friction [N].
    method, velocity, semi_implicit : int
        :data:`METHOD_CODES`, :data:`VELOCITY_CODES`, 1 for the semi-implicit
        adaptive step.
    K, GX, GY, GP, PX, PP, P
        The constant gain, the schedule ``K(l) = Y(l) X(l)⁻¹``, the scheduled
        MRAC's ``X(l)`` (``P(l) = X(l)⁻¹``) and the constant-gain MRAC's ``P``.
    C : ndarray (12,)
        ``σ, σ_z, e_0, f_cv, k_tj, b0, Γ11, Γ22, Γ33, l_min, l_max, w``
        (``k_tj``, ``b0`` of the nominal crane; the schedule's range; ``w``
        the weight of ``l γ`` in the tracked position ``ξ - w l γ``).
    Pn : ndarray
        The nominal crane packed (:func:`~crane_control.equations.pack_parameters`).
    a_v, lengths, Phi, Gam, M
        The backward difference's low-pass factor and the observer's grid and matrices.
    res_xi, res_gamma : float
        Encoder resolutions [m], [rad] (0: exact).
    delay, noise : int, ndarray (n + 1, 2)
        The encoders see the positions ``delay`` samples old plus ``noise[k]`` [m, rad] before they count them.
    stop_on, sp, ss : bool, ndarray, ndarray
        Whether the terminal mode of :func:`~crane_control.stopping.stopping_step` runs, its parameters
        (:meth:`~crane_control.stopping.PulseStopping.array`) and state.
    cs, x, f, y, rows, mode_out, sw_t, sw_m, seg_t, seg_m, T2, X2, modes2, ist, fst, W58, F, E, xs, info, scratch
        State, outputs and scratch of :func:`new_sampled_state`; ``info`` gets
        ``[switches logged, nfev, the hold interval's rk code, 0]``.

    Returns
    -------
    code : int
        :data:`SAMPLED_DONE`, :data:`SAMPLED_PAUSED` (the switch log ``sw_t``
        is full: grow it and call again from ``k``),
        :data:`SAMPLED_PLANT_FAILED` or :data:`SAMPLED_CONTROLLER_NONFINITE`.
    k : int
        The sample where it stopped.

    Notes
    -----
    The order of a sample is :func:`crane_control.sampled.simulate_sampled`'s:
    readings (:func:`~crane_control.equations.encoder_floor`), velocity estimate (the
    observer's correction, or the difference), the adaptive law's
    semi-implicit step (eq. (22) with the dead zone of
    :func:`~crane_control.equations.dead_zone_weight`), the current
    ``I_t = K(l) x_s - Ŵᵀφ`` (eqs. (18)-(20)) held over the sample, the
    reference model's exact ZOH step (eq. (21), :func:`expm_pade13`), the
    integrator ``x_e += Ts (r - x_p)`` (eq. (10)), the observer's
    prediction, and the hold interval integrated with the mode decided from
    the state (:func:`~crane_control.equations.mode_from_state`).  While the
    terminal mode holds the current (``stop_on``), the adaptive law and the
    integrator stand still and the mode's current replaces ``I_t``.
    """
    S = args[4]
    nsw = info[0]
    k = k0
    while k <= n:
        if nsw + 1 + seg_t.size > sw_t.size:
            info[0] = nsw
            return SAMPLED_PAUSED, k
        t = k * Ts
        l = y[3]
        j = k - delay if k >= delay else 0
        if j == k:  # no delay (or the first samples of a delayed sensor): the positions now
            sensed_xi = y[1]
            sensed_gamma = y[2]
        else:  # the true positions ``delay`` samples ago, from the trace
            sensed_xi = rows[1, j]
            sensed_gamma = rows[2, j]
        sensed_xi += noise[k, 0]
        sensed_gamma += noise[k, 1]
        active = False
        I_stop = 0.0
        if stop_on:
            # the swing estimate of the previous sample (xs[0] still holds its x_s) times a shaped pair
            active, I_stop = stopping_step(ss, sp, k, eq.encoder_floor(sensed_xi, res_xi), y[11], l, y[6],
                                           xs[0][1], xs[0][3])
        I_t, p0, p1, phi1, phi2, phi3 = _control(
            cs, y, sensed_xi, sensed_gamma, l, Ts, method, velocity, semi_implicit and not active, K,
            GX, GY, GP, PX, PP, P, C, a_v, lengths, M, res_xi, res_gamma, W58, xs)
        if active:
            I_t = I_stop
            cs[C_IT] = I_t
        _record(rows, k, y, I_t, cs)
        rows[15, k] = ss[0] if stop_on else math.nan
        if k == n:
            mode_out[k] = cs[C_PREVMODE]
            break
        finite = math.isfinite(I_t)
        for j in range(5):
            finite = finite and math.isfinite(cs[C_XR + j])
        for j in range(3):
            finite = finite and math.isfinite(cs[C_W + j])
        if not finite:
            info[0] = nsw
            return SAMPLED_CONTROLLER_NONFINITE, k
        r = y[11]
        if not semi_implicit and not active:
            _adapt(method, cs, xs[0], l, phi1, phi2, phi3, C, P, PX, PP, C[9], C[10], Ts, W58, xs[2])
        _reference_step(cs, r, l, xs[1], Pn, C[11], Ts, F, E, E[9])
        if not active:
            cs[C_XE] += Ts * (r - (p0 - C[11] * l * math.sin(p1)))
        if velocity == 0:
            _observer_predict(cs, I_t, l, y[6], lengths, Phi, Gam)  # y[6]: the rope's rate, measured
        S[S_IHOLD] = I_t
        code = _hold_interval(t, Ts, x, f, args, tab, work, rtol, atol, xi_max, max_steps, exact, f_s, T2, X2, modes2,
                              ist, fst, seg_t, seg_m, scratch)
        info[1] += ist[I_NFEV]
        if code != 0:
            info[0] = nsw
            info[2] = code
            return SAMPLED_PLANT_FAILED, k
        if exact:
            nsw = _log_switches(k, t, cs, mode_out, modes2, ist, seg_t, seg_m, sw_t, sw_m, nsw)
        # the next sample starts from the state at t + Ts (the dense output there, as solve_ivp's t_eval)
        for i in range(x.size):
            x[i] = X2[i, 1]
        model_outputs(T2[1], x, modes2[1], args, y)
        k += 1
    info[0] = nsw
    return SAMPLED_DONE, n


@njit
def _control(cs, y, sensed_xi, sensed_gamma, l, Ts, method, velocity, semi_implicit, K, GX, GY, GP, PX, PP, P, C,
             a_v, lengths, M, res_xi, res_gamma, W58, xs):
    """The controller at a sample: readings, velocities, the semi-implicit adaptive step and the current.

    ``sensed_*``: the positions the encoders see (delayed, with noise) before they count them.
    Returns ``(I_t, position 0, position 1, φ1, φ2, φ3)``; ``xs`` holds ``x_s``, the gain and the error.
    """
    q0 = eq.encoder_floor(sensed_xi, res_xi)
    q1 = eq.encoder_floor(sensed_gamma, res_gamma)
    p0, p1, v0, v1 = _read_velocities(velocity, cs, q0, q1, y, l, a_v, Ts, lengths, M)
    x_s = xs[0]
    x_s[0] = p0
    x_s[1] = p1
    x_s[2] = v0
    x_s[3] = v1
    x_s[4] = cs[C_XE]
    phi1, phi2, phi3 = eq.basis_functions(C[3], C[4], x_s[4], x_s[2])
    if semi_implicit:
        _adapt(method, cs, x_s, l, phi1, phi2, phi3, C, P, PX, PP, C[9], C[10], Ts, W58, xs[2])
    kgain = xs[1]
    _gain(method, K, GX, GY, GP, C[9], C[10], l, W58, kgain)
    u_rc = 0.0
    for i in range(5):
        u_rc += kgain[i] * x_s[i]
    I_t = u_rc - (cs[C_W] * phi1 + cs[C_W + 1] * phi2 + cs[C_W + 2] * phi3)
    cs[C_IT] = I_t
    return I_t, p0, p1, phi1, phi2, phi3


@njit
def _record(rows, k, y, I_t, cs):
    """The trace at sample ``k``: the true plant signals, the held current, the estimates, the weights used."""
    for i in range(7):  # x_p, xi, gamma, l, xi_dot, gamma_dot, l_dot
        rows[i, k] = y[i]
    rows[7, k] = I_t
    rows[8, k] = y[11]  # r
    rows[9, k] = y[12]  # l_ref
    rows[10, k] = cs[C_V]
    rows[11, k] = cs[C_V + 1]
    for j in range(3):
        rows[12 + j, k] = cs[C_W + j]


@njit
def _hold_interval(t, Ts, x, f, args, tab, work, rtol, atol, xi_max, max_steps, exact, f_s, T2, X2, modes2, ist,
                   fst, seg_t, seg_m, scratch):
    """Integrate the plant over ``[t, t + Ts]`` under the held current, from the mode the state implies.

    A fresh segment, as ``solve_ivp`` on the Python path (:func:`~crane_control.kernel.rk.run_chunk`);
    returns its code (``ERR_OK``; a full switch log is reported as too many switches).
    """
    mode0 = eq.MODE_AUTO
    if exact:
        F0, _ = model_rhs(t, x, eq.MODE_STICK, args, scratch)
        mode0 = eq.mode_from_state(f_s, x[3], F0)
    T2[0] = t
    T2[1] = t + Ts
    for i in range(ist.size):
        ist[i] = 0
    for i in range(fst.size):
        fst[i] = 0.0
    ist[I_MODE] = mode0
    ist[I_FRESH] = 1
    fst[F_T] = t
    for i in range(X2.shape[0]):
        X2[i, 0] = math.nan
        X2[i, 1] = math.nan
    code = run_chunk(T2, x, f, ist, fst, args, tab, work, rtol, atol, Ts, seg_t.size - 1, max_steps,
                     max_steps + 1, xi_max, X2, modes2, seg_t, seg_m)
    if code == PAUSED:  # the interval's switch log is full: chattering
        code = ERR_MAX_SWITCHES
    return code


@njit
def _log_switches(k, t, cs, mode_out, modes2, ist, seg_t, seg_m, sw_t, sw_m, nsw):
    """The interval's mode at sample ``k``, a switch decided at the sample, and the switches inside it."""
    m0 = modes2[0]
    mode_out[k] = m0
    if cs[C_PREVMODE] == cs[C_PREVMODE] and m0 != cs[C_PREVMODE]:
        sw_t[nsw] = t  # decided from the state at the sample (equations.mode_from_state)
        sw_m[nsw] = m0
        nsw += 1
    for j in range(ist[I_NSW]):
        sw_t[nsw] = seg_t[j]
        sw_m[nsw] = seg_m[j]
        nsw += 1
    cs[C_PREVMODE] = modes2[1]
    return nsw
