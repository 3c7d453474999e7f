"""The fused closed loop: one scalar right-hand side and its outputs.

Every signal of :func:`~crane_control.closed_loop` is computed here from the
shared scalar equations of :mod:`crane_control.equations`, so the fast path
has no second copy of the model.  The functions are compiled by
:func:`crane_control._jit.njit` (plain Python with ``CRANE_CONTROL_NO_NUMBA=1``).
"""

from __future__ import annotations

import math

from .. import equations as eq
from .._jit import njit
from .packing import (
    S_DUR,
    S_FCV,
    S_G1,
    S_G2,
    S_G3,
    S_KTJ,
    S_L0,
    S_L1,
    S_LAWA,
    S_LAWB,
    S_OMEGA,
    S_RATE,
    S_REG,
    S_RFINAL,
    S_T0,
    S_ZETA,
)

__all__ = ["loop_rhs", "loop_outputs", "model_rhs", "model_outputs"]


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


@njit
def model_rhs(t, x, mode, args, dx):
    """:func:`loop_rhs` with the packed loop as one tuple (:meth:`PackedLoop.args`)."""
    Pc, Ph, Pr, K, S, PB, friction, adaptive, law = args
    return loop_rhs(t, x, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, dx)


@njit
def model_outputs(t, x, mode, args, y):
    """:func:`loop_outputs` with the packed loop as one tuple (:meth:`PackedLoop.args`)."""
    Pc, Ph, Pr, K, S, PB, friction, adaptive, law = args
    return loop_outputs(t, x, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, y)
