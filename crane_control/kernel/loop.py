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
    FF_TWO_DOF,
    REF_TRANSFER,
    S_B0,
    S_DUR,
    S_E0,
    S_FCV,
    S_FFBAND,
    S_FFIC,
    S_G1,
    S_G2,
    S_G3,
    S_IHOLD,
    S_KTJ,
    S_L0,
    S_L1,
    S_LAWA,
    S_LAWB,
    S_LMAX,
    S_LMIN,
    S_NOMEXACT,
    S_NOMFC,
    S_NOMFV,
    S_NOMVB,
    S_NOMW,
    S_OMEGA,
    S_OMEGAI,
    S_RATE,
    S_RDUR,
    S_REFKIND,
    S_REG,
    S_RFINAL,
    S_RT0,
    S_SIGZ,
    S_T0,
    S_TRACKW,
    S_ZETA,
)

__all__ = ["loop_rhs", "loop_outputs", "int_power", "solve5", "model_rhs", "model_rhs_inline", "model_outputs",
           "shaped_reference", "shaped_reference_rate", "scheduled_gain_at", "laurent_tracking_signal",
           "dead_zone_rate", "dead_zone_rate_factored"]


@njit(inline=True)
def shaped_reference(S, SH, t):
    """``r(t) = Σ a_i y_ref(t - t_i)`` with the impulses ``SH[i] = (a_i, t_i)``.

    ``y_ref`` is eq. (29), or the transfer of
    :func:`~crane_control.equations.transfer_reference` when
    ``S[S_REFKIND]`` is ``packing.REF_TRANSFER``.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.loop import shaped_reference
    >>> scenario = cc.paper_scenario()
    >>> plain, zvd = pack_loop(scenario, "conventional"), pack_loop(scenario, "zvd")
    >>> r, r_zvd = shaped_reference(plain.S, plain.SH, 1.0), shaped_reference(zvd.S, zvd.SH, 1.0)
    >>> print(f"eq. (29): {r:.3f} m, ZVD-shaped: {r_zvd:.3f} m")
    eq. (29): 0.600 m, ZVD-shaped: 0.250 m
    >>> shaped_reference(plain.S, plain.SH, 1.0) == scenario.position_reference.value(1.0)
    True
    >>> transfer = scenario.replace(position_reference=cc.TransferReference(0.6, 1.5))
    >>> packed = pack_loop(transfer, "conventional")
    >>> shaped_reference(packed.S, packed.SH, 0.5) == transfer.position_reference.value(0.5)
    True
    """
    r = 0.0
    if S[S_REFKIND] == REF_TRANSFER:
        for i in range(SH.shape[0]):
            r += SH[i, 0] * eq.transfer_reference(S[S_RFINAL], S[S_RDUR], S[S_RT0], t - SH[i, 1])
        return r
    for i in range(SH.shape[0]):
        r += SH[i, 0] * eq.position_reference(S[S_RFINAL], S[S_RATE], t - SH[i, 1])
    return r


@njit
def shaped_reference_rate(S, SH, t):
    """``r'(t) = Σ a_i y_ref'(t - t_i)`` (eq. (29) or the transfer, as :func:`shaped_reference`).

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.loop import shaped_reference, shaped_reference_rate
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> rate = shaped_reference_rate(packed.S, packed.SH, 0.5)
    >>> h = 1e-6
    >>> ahead, behind = shaped_reference(packed.S, packed.SH, 0.5 + h), shaped_reference(packed.S, packed.SH, 0.5 - h)
    >>> slope = (ahead - behind) / (2 * h)
    >>> print(f"r'(0.5 s) = {rate:.3f} m/s, finite difference {slope:.3f} m/s")
    r'(0.5 s) = 1.323 m/s, finite difference 1.323 m/s
    """
    r = 0.0
    if S[S_REFKIND] == REF_TRANSFER:
        for i in range(SH.shape[0]):
            r += SH[i, 0] * eq.transfer_reference_rate(S[S_RFINAL], S[S_RDUR], S[S_RT0], t - SH[i, 1])
        return r
    for i in range(SH.shape[0]):
        r += SH[i, 0] * eq.position_reference_rate(S[S_RFINAL], S[S_RATE], t - SH[i, 1])
    return r


@njit
def int_power(l, p):
    """``l**p`` for an integral ``p`` (stored as float) by multiplications: no libm ``pow`` in the rhs.

    Examples
    --------
    >>> from crane_control.kernel.loop import int_power
    >>> int_power(0.5, 3.0), int_power(0.5, -2.0), int_power(0.5, 0.0)
    (0.125, 4.0, 1.0)
    """
    n = int(p)
    w = 1.0
    for _ in range(abs(n)):
        w *= l
    return w if n >= 0 else 1.0 / w


@njit
def solve5(W):
    """Solve ``W[:, :5] v = W[:, 5]`` in place (Gaussian elimination, partial pivoting); ``v`` in ``W[:, 5]``.

    The factorisation stays in ``W`` for :func:`_resolve5`: the multiplier of
    row ``i`` at step ``c`` in ``W[i, c]`` (below the diagonal, never read
    again by the elimination) and the pivot row of step ``c`` in ``W[c, 6]``.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.kernel.loop import solve5
    >>> A, b = np.diag([1.0, 2.0, 4.0, 5.0, 8.0]) + 0.1, np.ones(5)
    >>> W = np.zeros((5, 8))
    >>> W[:, :5], W[:, 5] = A, b
    >>> solve5(W)
    >>> bool(np.allclose(W[:, 5], np.linalg.solve(A, b)))
    True
    """
    for c in range(5):
        piv = c
        big = abs(W[c, c])
        for i in range(c + 1, 5):
            if abs(W[i, c]) > big:
                big = abs(W[i, c])
                piv = i
        W[c, 6] = piv
        if piv != c:
            for j in range(c, 6):
                tmp = W[c, j]
                W[c, j] = W[piv, j]
                W[piv, j] = tmp
        for i in range(c + 1, 5):
            f = W[i, c] / W[c, c]
            for j in range(c + 1, 6):
                W[i, j] -= f * W[c, j]
            W[i, c] = f
    for i in range(4, -1, -1):
        acc = W[i, 5]
        for j in range(i + 1, 5):
            acc -= W[i, j] * W[j, 5]
        W[i, 5] = acc / W[i, i]


@njit
def _resolve5(W, b0, b1, b2, b3, b4):
    """Solve the system :func:`solve5` factorised in ``W`` for another right-hand side; ``v`` in ``W[:, 7]``.

    The same row swaps and multipliers, in the same order, as if ``b`` had
    been a second column of the elimination, so the result is bit for bit
    what a fresh solve of the same matrix gives.
    """
    W[0, 7] = b0
    W[1, 7] = b1
    W[2, 7] = b2
    W[3, 7] = b3
    W[4, 7] = b4
    for c in range(5):
        piv = int(W[c, 6])
        if piv != c:
            tmp = W[c, 7]
            W[c, 7] = W[piv, 7]
            W[piv, 7] = tmp
        for i in range(c + 1, 5):
            W[i, 7] -= W[i, c] * W[c, 7]
    for i in range(4, -1, -1):
        acc = W[i, 7]
        for j in range(i + 1, 5):
            acc -= W[i, j] * W[j, 7]
        W[i, 7] = acc / W[i, i]


@njit
def scheduled_gain_at(GX, GY, GP, l_min, l_max, l, W):
    """``K(l) = Y(l) X(l)⁻¹`` as five scalars, held at the range's ends, by an in-place 5x5 solve.

    ``W`` (5, 8) is the scratch: ``[X(l)ᵀ | Y(l)ᵀ]`` is assembled into it and
    reduced by Gaussian elimination with partial pivoting (no allocation, as
    the kernel is compiled without numba's runtime), giving ``k`` with
    ``X(l)ᵀ kᵀ = Y(l)ᵀ``, i.e. ``k = Y X⁻¹``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.loop import scheduled_gain_at
    >>> from crane_control.kernel.packing import S_LMAX, S_LMIN
    >>> packed = pack_loop(cc.paper_scenario(), "scheduled_hinf")
    >>> k = scheduled_gain_at(packed.GX, packed.GY, packed.GP, packed.S[S_LMIN], packed.S[S_LMAX], 0.4, packed.W)
    >>> len(k), bool(np.allclose(k, packed.hinf.K(0.4)[0]))  # the LpvDesign's K(l)
    (5, True)
    """
    lc = min(max(l, l_min), l_max)
    for k in range(GP.shape[0]):
        w = int_power(lc, GP[k])
        if k == 0:
            for i in range(5):
                for j in range(5):
                    W[j, i] = w * GX[k, i, j]
                W[i, 5] = w * GY[k, i]
        else:
            for i in range(5):
                for j in range(5):
                    W[j, i] += w * GX[k, i, j]
                W[i, 5] += w * GY[k, i]
    solve5(W)
    return W[0, 5], W[1, 5], W[2, 5], W[3, 5], W[4, 5]


@njit(inline=True)
def laurent_tracking_signal(PBC, PBP, l, e0, e1, e2, e3, e4):
    """``s = e_tᵀ P(l) B_s(l) = Σ_k l^{p_k} (e_t·PBC[k, 0] + e_t·PBC[k, 1] / l)``.

    The constant ``P`` (one power 0) is exactly
    :func:`~crane_control.equations.tracking_signal`.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.loop import laurent_tracking_signal
    >>> packed = pack_loop(cc.paper_scenario(), "proposed")
    >>> e, l = np.array([0.01, 0.0, 0.02, -0.01, 0.005]), 0.5
    >>> s = laurent_tracking_signal(packed.PBC, packed.PBP, l, *e)
    >>> b0 = eq.servo_input_gain(eq.pack_parameters(cc.CraneParameters()))  # the design crane's
    >>> B_s = b0 * np.array([0.0, 0.0, 1.0, 1.0 / l, 0.0])
    >>> bool(np.isclose(s, e @ packed.mrac.P @ B_s))  # s = e_t^T P B_s(l), eq. (22)
    True
    """
    if PBP.shape[0] == 1 and PBP[0] == 0.0:
        return eq.tracking_signal(PBC[0], l, e0, e1, e2, e3, e4)
    s = 0.0
    for k in range(PBP.shape[0]):
        s += int_power(l, PBP[k]) * eq.tracking_signal(PBC[k], l, e0, e1, e2, e3, e4)
    return s


@njit
def dead_zone_rate(S, GX, GP, l, p1, p2, p3, e0, e1, e2, e3, e4, w1, w2, w3, W):
    """The scheduled MRAC's dead-zone law ``Ŵ'`` with ``P(l) = X(l)⁻¹``, by one in-place 5x5 solve.

    ``v = X(l_c)⁻¹ e_t`` (``l_c`` held in the schedule's range, ``X`` the
    scheduled gain's ``GX``, ``GP``; ``W`` the scratch of
    :func:`scheduled_gain_at`) gives ``‖e_t‖²_P = e_t·v`` and
    ``s = e_tᵀ P B_s = b0 (v[2] + v[3] / l_c)`` (``X`` symmetric).  With
    ``μ = clip(‖e_t‖_P / e_0 - 1, 0, 1)`` (1 when ``e_0 = 0``):
    ``Ŵ' = μ (-Γ φ s - σ Ŵ) - (1 - μ) σ_z Ŵ``, as
    :func:`crane_control.blocks.scheduled_adaptive_law`.

    Examples
    --------
    Inside the dead zone (a tiny tracking error) only the leakage ``-σ_z Ŵ`` acts:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.loop import dead_zone_rate
    >>> from crane_control.kernel.packing import S_SIGZ
    >>> packed = pack_loop(cc.paper_scenario(), "scheduled")
    >>> w = (0.1, 0.2, 0.3)
    >>> rate = dead_zone_rate(packed.S, packed.GX, packed.GP, 0.5, 1.0, 1.0, 1.0, 1e-9, 0.0, 0.0, 0.0, 0.0, *w,
    ...                       packed.W)
    >>> bool(np.allclose(rate, -packed.S[S_SIGZ] * np.array(w)))
    True
    """
    lc = min(max(l, S[S_LMIN]), S[S_LMAX])
    for k in range(GP.shape[0]):
        w = int_power(lc, GP[k])
        if k == 0:
            for i in range(5):
                for j in range(5):
                    W[i, j] = w * GX[k, i, j]
        else:
            for i in range(5):
                for j in range(5):
                    W[i, j] += w * GX[k, i, j]
    W[0, 5] = e0
    W[1, 5] = e1
    W[2, 5] = e2
    W[3, 5] = e3
    W[4, 5] = e4
    solve5(W)
    return _dead_zone_law(S, lc, p1, p2, p3, e0, e1, e2, e3, e4, w1, w2, w3,
                          W[0, 5], W[1, 5], W[2, 5], W[3, 5], W[4, 5])


@njit
def dead_zone_rate_factored(S, l, p1, p2, p3, e0, e1, e2, e3, e4, w1, w2, w3, W):
    """:func:`dead_zone_rate` reusing the factorisation of ``X(l_c)ᵀ`` that :func:`scheduled_gain_at` left in ``W``.

    Call it right after ``scheduled_gain_at`` at the same ``l`` (as the
    fused rhs does): the rhs then factorises ``X(l)`` once per evaluation
    instead of twice.  ``X`` is symmetric, so solving with ``X(l)ᵀ`` gives
    ``X(l)⁻¹ e_t``; its coefficients are symmetric to rounding (2.5e-18 for
    the default design), so the result agrees with :func:`dead_zone_rate` to
    a few ulps of the solve (pinned by a test).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.loop import dead_zone_rate, dead_zone_rate_factored, scheduled_gain_at
    >>> from crane_control.kernel.packing import S_LMAX, S_LMIN
    >>> packed = pack_loop(cc.paper_scenario(), "scheduled")
    >>> S, W, l = packed.S, packed.W, 0.5
    >>> e, w = (0.0, 0.0, 0.05, 0.0, 0.0), (0.1, 0.2, 0.3)
    >>> k = scheduled_gain_at(packed.GX, packed.GY, packed.GP, S[S_LMIN], S[S_LMAX], l, W)  # factorises X(l)
    >>> reused = dead_zone_rate_factored(S, l, 1.0, 1.0, 1.0, *e, *w, W)
    >>> fresh = dead_zone_rate(S, packed.GX, packed.GP, l, 1.0, 1.0, 1.0, *e, *w, W)
    >>> bool(np.allclose(reused, fresh, rtol=1e-12, atol=0.0))
    True
    """
    lc = min(max(l, S[S_LMIN]), S[S_LMAX])
    _resolve5(W, e0, e1, e2, e3, e4)
    return _dead_zone_law(S, lc, p1, p2, p3, e0, e1, e2, e3, e4, w1, w2, w3,
                          W[0, 7], W[1, 7], W[2, 7], W[3, 7], W[4, 7])


@njit(inline=True)
def _dead_zone_law(S, lc, p1, p2, p3, e0, e1, e2, e3, e4, w1, w2, w3, v0, v1, v2, v3, v4):
    """The dead-zone law of :func:`dead_zone_rate` given ``v = X(l_c)⁻¹ e_t``."""
    sz = S[S_SIGZ]
    dz = S[S_E0]
    mu = 1.0
    if dz > 0.0:
        mu = eq.dead_zone_weight(e0 * v0 + e1 * v1 + e2 * v2 + e3 * v3 + e4 * v4, dz)
        if mu == 0.0:
            return -sz * w1, -sz * w2, -sz * w3
    s = S[S_B0] * (v2 + v3 / lc)
    sigma = S[S_LAWA]
    a = 1.0 - mu
    return (mu * (-S[S_G1] * p1 * s - sigma * w1) - a * sz * w1,
            mu * (-S[S_G2] * p2 * s - sigma * w2) - a * sz * w2,
            mu * (-S[S_G3] * p3 * s - sigma * w3) - a * sz * w3)


# not inlined (unlike the loop's other parts): a call only in 2-DOF runs, where inlining would grow every
# compiled kernel by a third and its compile time with it
@njit
def _nominal(t, x, S, Pr, r, lr, lrd, lrdd):
    """The 2-DOF nominal ``(ξ*, γ*, ξ'*, γ'*, u*)`` (``feedforward == FF_TWO_DOF``), as the ``nominal`` block.

    The load's nominal ``x_p*`` is the transfer itself (``S[S_NOMEXACT]``) or the prefilter's states
    ``x[7..10]`` (:func:`crane_control.feedforward.reference_feedforward`), along the rope profile, with the
    nominal friction current when ``S[S_NOMFC]`` or ``S[S_NOMFV]`` is set.
    """
    if S[S_NOMEXACT] > 0.0:
        x0, x1, x2, x3, x4 = eq.transfer_reference_derivatives(S[S_RFINAL], S[S_RDUR], S[S_RT0], t)
    else:
        x0 = x[7]
        x1 = x[8]
        x2 = x[9]
        x3 = x[10]
        x4 = eq.prefilter_fourth_derivative(S[S_NOMW], x0, x1, x2, x3, r)
    l3, l4 = eq.rope_profile_jerk(S[S_L0], S[S_L1], S[S_T0], S[S_DUR], t)
    xi, gam, xid, gd, u = eq.nominal_point_sc(Pr, x0, x1, x2, x3, x4, lr, lrd, lrdd, l3, l4)
    if S[S_NOMFC] != 0.0 or S[S_NOMFV] != 0.0:
        u += eq.nominal_friction_current(xid, S[S_NOMFC], S[S_NOMFV], S[S_NOMVB], Pr[eq.P_KTJ])
    return xi, gam, xid, gd, u


@njit
def _two_dof_current(t, x, S, Pr, r, lr, lrd, lrdd, gain):
    """``(u_ff, ξ*, γ*, ξ'*, γ'*)``: ``u_ff = u* - K(l) x_s*`` of the nominal (:func:`_nominal`), ``x_e* = x[11]``."""
    n0, n1, n2, n3, u_star = _nominal(t, x, S, Pr, r, lr, lrd, lrdd)
    return u_star - (gain[0] * n0 + gain[1] * n1 + gain[2] * n2 + gain[3] * n3 + gain[4] * x[11]), n0, n1, n2, n3


@njit
def _nominal_rates(t, x, S, r, dx):
    """The ``nominal`` block's states: the prefilter ``(ω/(s+ω))⁴`` of ``r`` and ``x_e*' = r - x_p*``.

    A trolley-tracked loop replaces ``x_e*'`` by ``r - ξ*`` (:func:`loop_rhs`, which has ``ξ*``).
    """
    z0 = x[7]
    z1 = x[8]
    z2 = x[9]
    z3 = x[10]
    dx[7] = z1
    dx[8] = z2
    dx[9] = z3
    dx[10] = eq.prefilter_fourth_derivative(S[S_NOMW], z0, z1, z2, z3, r)
    x_p = eq.transfer_reference(S[S_RFINAL], S[S_RDUR], S[S_RT0], t) if S[S_NOMEXACT] > 0.0 else z0
    dx[11] = r - x_p


@njit(inline=True)
def _loop_signals(t, x, mode, Pc, Ph, Pr, K, S, friction, adaptive, SH, GX, GY, GP, W, feedforward, scheduled,
                  total):
    """The static signals of the loop and the crane's derivatives, shared by rhs and outputs.

    Returns ``(ok, r, l_ref, u_rc, u_ad, u_ff, I_t, I_h, phi1, phi2, phi3, crane, gain, sin_gamma, nominal)``
    with ``crane`` the tuple of :func:`crane_control.equations.crane_rhs`,
    ``gain`` the five gains used at this ``l``, ``sin(gamma)`` (computed
    once, for the crane and for ``x_p``) and ``nominal`` the 2-DOF nominal
    servo state ``x_s*`` (zeros without it); ``ok`` is False when ``l <= 0``
    or non-finite (the rest is then zeros).  ``total``: as for
    :func:`~crane_control.equations.crane_rhs_sc`.
    """
    xi = x[0]
    ga = x[1]
    l = x[2]
    xd = x[3]
    gd = x[4]
    ld = x[5]
    # the held-current plant of the sampled loop has the crane's six states only (no servo integrator); a hoist
    # servo with integral action adds its state e_int last
    n_hoist = 1 if S[S_OMEGAI] > 0.0 else 0
    xe = x[6] if x.size > 6 + n_hoist else 0.0
    e_int = x[x.size - 1] if n_hoist else 0.0
    if not (0.0 < l < math.inf):
        zero = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        zero5 = (0.0, 0.0, 0.0, 0.0, 0.0)
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, zero, zero5, 0.0, zero5
    r = shaped_reference(S, SH, t)
    lr, lrd, lrdd = eq.rope_profile(S[S_L0], S[S_L1], S[S_T0], S[S_DUR], t)
    if scheduled:
        gain = scheduled_gain_at(GX, GY, GP, S[S_LMIN], S[S_LMAX], l, W)
    else:
        gain = (K[0], K[1], K[2], K[3], K[4])
    u_rc = gain[0] * xi + gain[1] * ga + gain[2] * xd + gain[3] * gd + gain[4] * xe
    I_h = eq.hoist_current(Ph, S[S_OMEGA], S[S_ZETA], l, ld, lr, lrd, lrdd, S[S_OMEGAI], e_int)
    p1 = 0.0
    p2 = 0.0
    p3 = 0.0
    u_ad = 0.0
    u_ff = 0.0
    I_t = u_rc + S[S_IHOLD]  # the held current of a sampled controller (0 in a continuous loop)
    if adaptive:
        p1, p2, p3 = eq.basis_functions(S[S_FCV], S[S_KTJ], xe, xd)
        u_ad = x[12] * p1 + x[13] * p2 + x[14] * p3
        I_t = u_rc - u_ad
    nominal = (0.0, 0.0, 0.0, 0.0, 0.0)
    if feedforward == FF_TWO_DOF:
        u_ff, n0, n1, n2, n3 = _two_dof_current(t, x, S, Pr, r, lr, lrd, lrdd, gain)
        nominal = (n0, n1, n2, n3, x[11])
        I_t = I_t + u_ff
    elif feedforward:
        u_ff = eq.coulomb_ff_current(S[S_FFIC], S[S_FFBAND], xd, shaped_reference_rate(S, SH, t))
        I_t = I_t + u_ff
    sg = math.sin(ga)
    crane = eq.crane_rhs_sc(Pc, friction, mode, S[S_REG], sg, math.cos(ga), l, xd, gd, ld, I_t, I_h, total)
    return True, r, lr, u_rc, u_ad, u_ff, I_t, I_h, p1, p2, p3, crane, gain, sg, nominal


@njit(inline=True)
def loop_rhs(t, x, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, SH, GX, GY, GP, PBC, PBP, W,
             feedforward, scheduled, dx, total):
    """Fused closed-loop right-hand side; writes ``x'`` into ``dx``.

    State order (as ``closed_loop(...).state_labels``): ``xi, gamma, l,
    xi_dot, gamma_dot, l_dot, x_e``, when ``adaptive`` ``x_r[0..4],
    W_hat[0..2]``, and last, when the hoist servo has integral action
    (``S[S_OMEGAI] > 0``), its ``e_int``.  With the 2-DOF feedforward
    (``feedforward == FF_TWO_DOF``) the nominal block's five states
    (:data:`~crane_control.feedforward.FEEDFORWARD_STATES`) are
    ``x[7..11]``: in an adaptive loop in the reference model's place, since
    the nominal is the adaptive law's reference trajectory.

    Returns
    -------
    F_total : float
        The force a held trolley joint would carry (event function of stick);
        with ``total`` False it is NaN in the exact law's slip modes, where
        neither the motion nor the event (``xi'``) needs it.
    ok : bool
        False when ``l <= 0`` or non-finite (``dx`` is then not written).

    Notes
    -----
    Blocks of :func:`~crane_control.closed_loop`: reference generators
    (29) and the cycloidal rope profile, H∞ feedback ``u_rc = K x_s``,
    ``u_ad = Ŵ^T φ`` (19)-(20), ``I_t = u_rc - u_ad`` (18), the hoist
    servo, the crane (1)-(4), the servo integrator ``x_e' = r - x_p``, the
    reference model (21) and the adaptive law (22) or its variants, all
    through the scalar functions of :mod:`crane_control.equations`.  The
    baselines: a shaped reference ``Σ a_i y_ref(t - t_i)`` (``SH``), the
    Coulomb feedforward ``I_t = u_rc + u_ff`` (``feedforward``), the
    scheduled gain ``K(l) = Y(l) X(l)⁻¹`` (``scheduled``, also used by the
    reference model when adaptive) and the adaptive law's ``P(l) B_s(l)``
    from Laurent coefficients (``PBC``, ``PBP``); law code 3 is the
    scheduled MRAC's dead-zone law with ``P(l) = X(l)⁻¹``
    (:func:`dead_zone_rate`).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.loop import loop_rhs
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> x = np.array([0.0, 0.02, 0.5, 0.0, -0.1, -0.2, 0.01])  # the trolley at rest
    >>> dx = np.zeros(packed.nstates)
    >>> F_total, ok = loop_rhs(0.3, x, eq.MODE_STICK, *packed.args(), dx, True)
    >>> ok, float(dx[3])  # stuck: the trolley does not accelerate
    (True, 0.0)
    >>> print(f"x_e' = r - x_p = {dx[6]:.3f} m")
    x_e' = r - x_p = 0.131 m
    """
    ok, r, lr, _u_rc, _u_ad, _u_ff, _I_t, _I_h, p1, p2, p3, crane, gain, sg, nominal = _loop_signals(
        t, x, mode, Pc, Ph, Pr, K, S, friction, adaptive, SH, GX, GY, GP, W, feedforward, scheduled, total)
    if not ok:
        return math.nan, False
    for i in range(6):
        dx[i] = crane[i]
    xi = x[0]
    ga = x[1]
    l = x[2]
    # x.size, not dx.size: the integrator's stage rows are padded (rk.new_work)
    n_hoist = 1 if S[S_OMEGAI] > 0.0 else 0
    if n_hoist:
        dx[x.size - 1] = lr - l  # the hoist servo's integral of the rope-length error
    if x.size > 6 + n_hoist:
        dx[6] = r - (xi - S[S_TRACKW] * l * sg)  # the tracked position: the load (weight 1) or the trolley (0)
    if feedforward == FF_TWO_DOF:
        _nominal_rates(t, x, S, r, dx)
        if S[S_TRACKW] == 0.0:  # a trolley-tracked loop: its nominal integrator is x_e*' = r - xi*
            dx[11] = r - nominal[0]
    if adaptive and feedforward == FF_TWO_DOF:  # the nominal is the adaptive law's reference trajectory
        r0, r1, r2, r3, r4 = nominal
    elif adaptive:
        r0 = x[7]
        r1 = x[8]
        r2 = x[9]
        r3 = x[10]
        r4 = x[11]
        uc = gain[0] * r0 + gain[1] * r1 + gain[2] * r2 + gain[3] * r3 + gain[4] * r4
        e0, e1, e2, e3, e4 = eq.servo_rhs_weighted(Pr, l, r0, r1, r2, r3, r4, uc, r, S[S_TRACKW])
        dx[7] = e0
        dx[8] = e1
        dx[9] = e2
        dx[10] = e3
        dx[11] = e4
    if adaptive:
        if law == 3:
            if scheduled:  # X(l) is factorised already, by the gain's solve
                w1, w2, w3 = dead_zone_rate_factored(S, l, p1, p2, p3, r0 - xi, r1 - ga, r2 - x[3], r3 - x[4],
                                                     r4 - x[6], x[12], x[13], x[14], W)
            else:
                w1, w2, w3 = dead_zone_rate(S, GX, GP, l, p1, p2, p3, r0 - xi, r1 - ga, r2 - x[3], r3 - x[4],
                                            r4 - x[6], x[12], x[13], x[14], W)
            dx[12] = w1
            dx[13] = w2
            dx[14] = w3
            return crane[7], True
        s = laurent_tracking_signal(PBC, PBP, l, r0 - xi, r1 - ga, r2 - x[3], r3 - x[4], r4 - x[6])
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


@njit(inline=True)
def loop_outputs(t, x, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, SH, GX, GY, GP, PBC, PBP, W,
                 feedforward, scheduled, y):
    """Fused closed-loop outputs; writes them into ``y``.

    Order (as ``closed_loop(...).output_labels``): ``x_p, xi, gamma, l,
    xi_dot, gamma_dot, l_dot, I_t, I_h, F_n, F_total, r, l_ref, x_e, u_rc``
    and, when ``adaptive``, ``u_ad, W_hat[0..2]``, else when
    ``feedforward``, ``u_ff``.  Returns False when ``l <= 0`` or non-finite.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.loop import loop_outputs
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> x = np.array([0.1, 0.02, 0.5, 0.0, -0.1, -0.2, 0.01])
    >>> y = np.zeros(packed.noutputs)
    >>> loop_outputs(0.3, x, eq.MODE_STICK, *packed.args(), y)
    True
    >>> print(f"x_p = {y[packed.output_labels.index('x_p')]:.3f} m")  # xi - l sin(gamma)
    x_p = 0.090 m
    """
    ok, r, lr, u_rc, u_ad, u_ff, I_t, I_h, _p1, _p2, _p3, crane, _gain, sg, _nominal_state = _loop_signals(
        t, x, mode, Pc, Ph, Pr, K, S, friction, adaptive, SH, GX, GY, GP, W, feedforward, scheduled, True)
    if not ok:
        return False
    y[0] = x[0] - x[2] * sg
    for i in range(6):
        y[1 + i] = x[i]
    y[7] = I_t
    y[8] = I_h
    y[9] = crane[6]
    y[10] = crane[7]
    y[11] = r
    y[12] = lr
    y[13] = x[6] if x.size > (7 if S[S_OMEGAI] > 0.0 else 6) else 0.0
    y[14] = u_rc
    if adaptive:
        y[15] = u_ad
        y[16] = x[12]
        y[17] = x[13]
        y[18] = x[14]
        if feedforward == FF_TWO_DOF:
            y[19] = u_ff
    elif feedforward:
        y[15] = u_ff
    return True


@njit(inline=True)
def model_rhs_inline(t, x, mode, args, dx):
    """:func:`loop_rhs` with the packed loop as one tuple (:meth:`PackedLoop.args`), inlined into its caller.

    The integrator's stage loop calls this one: its body is compiled into
    the loop, so a stage pays no call that passes the dozen arrays of
    ``args``.  ``F_total`` only where the integrator needs it (``total``
    False: NaN in the exact law's slip modes).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import pack_loop
    >>> from crane_control.kernel.loop import model_rhs, model_rhs_inline
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> x = np.array([0.0, 0.02, 0.5, 0.0, -0.1, -0.2, 0.01])
    >>> dx, dx_called = np.zeros(packed.nstates), np.zeros(packed.nstates)
    >>> F, ok = model_rhs_inline(0.3, x, eq.MODE_STICK, packed.args(), dx)
    >>> model_rhs(0.3, x, eq.MODE_STICK, packed.args(), dx_called) == (F, ok), np.array_equal(dx, dx_called)
    (True, True)
    """
    (Pc, Ph, Pr, K, S, PB, friction, adaptive, law, SH, GX, GY, GP, PBC, PBP, W, feedforward,
     scheduled) = args
    return loop_rhs(t, x, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, SH, GX, GY, GP, PBC, PBP, W,
                    feedforward, scheduled, dx, False)


@njit
def model_rhs(t, x, mode, args, dx):
    """:func:`loop_rhs` with the packed loop as one tuple (:meth:`PackedLoop.args`), as a called function.

    For the integrator's rare evaluations (segment starts, events, mode
    decisions), so that the right-hand side is compiled once for them.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import fused_rhs, pack_loop
    >>> from crane_control.kernel.loop import model_rhs
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> x = np.array([0.0, 0.02, 0.5, 0.0, -0.1, -0.2, 0.01])
    >>> dx = np.zeros(packed.nstates)
    >>> F, ok = model_rhs(0.3, x, eq.MODE_STICK, packed.args(), dx)
    >>> ok, np.array_equal(dx, fused_rhs(packed, 0.3, x, "stick")[0])
    (True, True)
    """
    return model_rhs_inline(t, x, mode, args, dx)


@njit(inline=True)
def model_outputs(t, x, mode, args, y):
    """:func:`loop_outputs` with the packed loop as one tuple (:meth:`PackedLoop.args`), inlined into its caller.

    Its one compiled caller fills a run's outputs sample by sample: inlined,
    a sample pays no call that passes the dozen arrays of ``args``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import fused_outputs, pack_loop
    >>> from crane_control.kernel.loop import model_outputs
    >>> packed = pack_loop(cc.paper_scenario(), "conventional")
    >>> x = np.array([0.1, 0.02, 0.5, 0.0, -0.1, -0.2, 0.01])
    >>> y = np.zeros(packed.noutputs)
    >>> model_outputs(0.3, x, eq.MODE_STICK, packed.args(), y)
    True
    >>> np.array_equal(y, fused_outputs(packed, 0.3, x, "stick"))
    True
    """
    (Pc, Ph, Pr, K, S, PB, friction, adaptive, law, SH, GX, GY, GP, PBC, PBP, W, feedforward,
     scheduled) = args
    return loop_outputs(t, x, mode, Pc, Ph, Pr, K, S, PB, friction, adaptive, law, SH, GX, GY, GP, PBC, PBP, W,
                        feedforward, scheduled, y)
