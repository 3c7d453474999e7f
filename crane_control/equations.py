"""The crane's equations, written once as scalar functions.

Everything that integrates the crane (the ``NonlinearIOSystem`` blocks, the
event-driven simulator and the fused fast kernel) calls these functions, so
the paths cannot drift apart.  They take plain floats and a packed parameter
vector (:func:`pack_parameters`) and are compiled with numba when it is
available (see :mod:`crane_control._jit`).

Notes
-----
Coordinates ``q = (xi, gamma, l)``: trolley position, swing angle, rope
length.  From the Lagrangian (see ``docs/errata.md``) ``M(q) q'' = f`` with::

    M = [[ m_j,          -m_p l cos g,  -m_p sin g ],
         [ -m_p l cos g,  m_p l^2,       0         ],
         [ -m_p sin g,    0,             m_l       ]]
    f1 = k_tj I_t - F_n + 2 m_p l' g' cos g - m_p l g'^2 sin g
    f2 = -2 m_p l l' g' - m_p g l sin g
    f3 = k_tl I_h + m_p l g'^2 + m_p g cos g

which corrects eqs. (1)-(3) of the paper.  The system is solved in closed
form by eliminating rows 2 and 3 (``M22``, ``M33`` are never zero for
``l > 0``).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit

__all__ = [
    "P_MJ", "P_MP", "P_ML", "P_G", "P_KTJ", "P_KTL", "P_FS", "P_FC", "P_FV", "P_DM", "P_B0", "P_SW2", "P_SW3",
    "FRICTION_NONE", "FRICTION_EXACT", "FRICTION_KARNOPP", "FRICTION_SMOOTH",
    "MODE_STICK", "MODE_SLIP_POS", "MODE_SLIP_NEG", "MODE_AUTO",
    "mode_at_rest", "mode_from_state", "mode_at_breakaway",
    "pack_parameters", "accelerations", "stuck_accelerations", "total_force",
    "friction_force", "crane_rhs", "crane_rhs_sc", "mechanical_energy", "basis_functions",
    "ADAPTIVE_LAWS", "adaptive_rate", "servo_input_gain", "servo_rhs", "servo_rhs_weighted", "position_reference",
    "rope_profile", "hoist_current", "hoist_gains", "rope_profile_jerk", "prefilter_fourth_derivative",
    "nominal_point_sc", "nominal_friction_current",
    "emod_rate", "projection_rate", "dead_zone_weight", "tracking_signal",
    "position_reference_rate", "coulomb_ff_current",
    "transfer_reference", "transfer_reference_rate", "transfer_reference_derivatives",
    "rope_schedule_moved", "ROPE_SCHEDULE_RTOL",
]

# Layout of the packed parameter vector.
P_MJ, P_MP, P_ML, P_G, P_KTJ, P_KTL, P_FS, P_FC, P_FV = range(9)
# Derived entries: the parameter-only subexpressions of servo_rhs, evaluated once by pack_parameters in the
# order servo_rhs would evaluate them (so the same floats), instead of at every right-hand-side evaluation.
P_DM, P_B0, P_SW2, P_SW3 = range(9, 13)

# Friction variants (integer codes for the compiled paths).
FRICTION_NONE = 0
FRICTION_EXACT = 1
FRICTION_KARNOPP = 2
FRICTION_SMOOTH = 3

# Friction modes of the exact law.  MODE_AUTO infers the mode from the state
# (used when the exact block runs outside the event-driven simulator).
MODE_STICK = 0
MODE_SLIP_POS = 1
MODE_SLIP_NEG = -1
MODE_AUTO = 2

# exp(-x) == 0.0 exactly in IEEE double for x > 745.14 (below the smallest subnormal).
_EXP_UNDERFLOW = 746.0


def pack_parameters(crane) -> np.ndarray:
    """Pack a :class:`~crane_control.CraneParameters` into a float64 vector.

    Layout: ``[m_j, m_p, m_l, g, k_tj, k_tl, f_s, f_c, f_v]`` (indices
    ``P_MJ`` ... ``P_FV``), then four derived entries that :func:`servo_rhs`
    would otherwise compute at every evaluation: ``m_j - m_p`` (``P_DM``),
    ``b0 = k_tj / (m_j - m_p)`` (``P_B0``), ``-m_p g / (m_j - m_p)``
    (``P_SW2``) and ``-m_j g`` (``P_SW3``), each evaluated in the order of
    the expression it replaces, so the results are the same floats.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> P.shape, round(float(P[eq.P_MJ]), 3), round(float(P[eq.P_KTJ]), 3)
    ((13,), 1.633, 2.786)
    >>> bool(P[eq.P_B0] == eq.servo_input_gain(P))
    True
    """
    dm = crane.m_j - crane.m_p
    return np.array(
        [crane.m_j, crane.m_p, crane.m_l, crane.g, crane.k_tj, crane.k_tl,
         crane.f_s, crane.f_c, crane.f_v,
         dm, crane.k_tj / dm, -crane.m_p * crane.g / dm, -crane.m_j * crane.g],
        dtype=np.float64,
    )


@njit
def accelerations(P, gamma, l, gamma_dot, l_dot, I_t, I_h, F_n):
    """Solve ``M(q) q'' = f`` for ``(xi'', gamma'', l'')`` given the friction ``F_n``.

    Notes
    -----
    Rows 2 and 3 give ``gamma'' = (f2 - M21 xi'')/M22`` and
    ``l'' = (f3 - M31 xi'')/M33``; substituting into row 1 leaves the scalar
    ``(m_j - m_p cos^2 g - m_p^2 sin^2 g / m_l) xi'' = f1 - M21 f2/M22 - M31 f3/M33``,
    whose coefficient is positive because ``m_j > m_p`` and ``m_l > m_p``.

    Examples
    --------
    A current of 1 A on a free trolley (no friction) under a hanging load held by
    the hoist accelerates it by ``b0 = k_tj / (m_j - m_p)``, the input gain of the
    servo model (9):

    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> I_h = -P[eq.P_MP] * P[eq.P_G] / P[eq.P_KTL]      # the hoist current that holds the load
    >>> xi_dd, gamma_dd, l_dd = eq.accelerations(P, 0.0, 0.4, 0.0, 0.0, 1.0, I_h, 0.0)
    >>> round(float(xi_dd), 3), round(float(eq.servo_input_gain(P)), 3), bool(abs(l_dd) < 1e-12)
    (2.459, 2.459, True)
    """
    return _accelerations_sc(P, math.sin(gamma), math.cos(gamma), l, gamma_dot, l_dot, I_t, I_h, F_n)


@njit
def _accelerations_sc(P, s, c, l, gamma_dot, l_dot, I_t, I_h, F_n):
    """:func:`accelerations` with ``s = sin(gamma)``, ``c = cos(gamma)`` given (computed once per rhs)."""
    m_j = P[P_MJ]
    m_p = P[P_MP]
    m_l = P[P_ML]
    g = P[P_G]
    M21 = -m_p * l * c
    M22 = m_p * l * l
    M31 = -m_p * s
    M33 = m_l
    f1 = P[P_KTJ] * I_t - F_n + 2.0 * m_p * l_dot * gamma_dot * c - m_p * l * gamma_dot**2 * s
    f2 = -2.0 * m_p * l * l_dot * gamma_dot - m_p * g * l * s
    f3 = P[P_KTL] * I_h + m_p * l * gamma_dot**2 + m_p * g * c
    denom = m_j - M21 * M21 / M22 - M31 * M31 / M33
    xi_dd = (f1 - M21 * f2 / M22 - M31 * f3 / M33) / denom
    gamma_dd = (f2 - M21 * xi_dd) / M22
    l_dd = (f3 - M31 * xi_dd) / M33
    return xi_dd, gamma_dd, l_dd


@njit
def stuck_accelerations(P, gamma, l, gamma_dot, l_dot, I_t, I_h):
    """Accelerations and joint force while the trolley is held (``xi'' = 0``).

    Returns ``(gamma'', l'', F_total)`` where ``F_total`` is the force the
    stuck joint must carry so that row 1 of ``M q'' = f`` holds with
    ``xi'' = 0``.

    Notes
    -----
    Row 1 with ``xi'' = 0`` gives ``F_total = k_tj I_t - m_p g sin g cos g
    - m_p l g'^2 sin g + m_p l'' sin g`` (paper, text under eq. (4)); the
    ``2 m_p l' g' cos g`` terms of rows 1 and 2 cancel.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> I_h = -P[eq.P_MP] * P[eq.P_G] / P[eq.P_KTL]      # the hoist current that holds the load
    >>> gamma_dd, l_dd, F_total = eq.stuck_accelerations(P, 0.1, 0.4, 0.0, 0.0, 0.0, I_h)
    >>> round(float(gamma_dd), 3)         # -g sin(gamma) / l: the pendulum on a held trolley
    -2.448
    >>> bool(F_total == eq.total_force(P, 0.1, 0.4, 0.0, 0.0, 0.0, I_h))
    True
    """
    return _stuck_accelerations_sc(P, math.sin(gamma), math.cos(gamma), l, gamma_dot, l_dot, I_t, I_h)


@njit
def _stuck_accelerations_sc(P, s, c, l, gamma_dot, l_dot, I_t, I_h):
    """:func:`stuck_accelerations` with ``s = sin(gamma)``, ``c = cos(gamma)`` given."""
    m_p = P[P_MP]
    g = P[P_G]
    gamma_dd = (-2.0 * l_dot * gamma_dot - g * s) / l
    l_dd = (P[P_KTL] * I_h + m_p * l * gamma_dot**2 + m_p * g * c) / P[P_ML]
    F_total = P[P_KTJ] * I_t - m_p * g * s * c - m_p * l * gamma_dot**2 * s + m_p * l_dd * s
    return gamma_dd, l_dd, F_total


@njit
def total_force(P, gamma, l, gamma_dot, l_dot, I_t, I_h):
    """``F_total``: the force a stuck trolley joint must carry (eq. (4)).

    Examples
    --------
    Half an ampere on a trolley at rest does not break it away (``f_s = 2.3`` N):

    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> I_h = -P[eq.P_MP] * P[eq.P_G] / P[eq.P_KTL]      # the hoist current that holds the load
    >>> F = eq.total_force(P, 0.0, 0.4, 0.0, 0.0, 0.5, I_h)
    >>> round(float(F), 3), eq.mode_at_rest(P[eq.P_FS], F) == eq.MODE_STICK
    (1.393, True)
    """
    return stuck_accelerations(P, gamma, l, gamma_dot, l_dot, I_t, I_h)[2]


@njit
def mode_at_rest(f_s, F_total):
    """The one stick/slip decision of eq. (4) for a trolley at rest.

    Returns ``MODE_STICK`` while the joint can hold the trolley
    (``|F_total| <= f_s``), otherwise the slip mode in the direction of
    ``F_total`` (breakaway).  Every simulator (the blocks, the event-driven
    simulator and the fused kernel) decides with this function: at a
    velocity zero during slip, and at breakaway from stick.

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> from crane_control.friction import MODE_NAMES
    >>> [MODE_NAMES[eq.mode_at_rest(2.3, F_total)] for F_total in (1.0, 3.0, -3.0)]
    ['stick', 'slip+', 'slip-']
    """
    if abs(F_total) <= f_s:
        return MODE_STICK
    if F_total > 0.0:
        return MODE_SLIP_POS
    return MODE_SLIP_NEG


@njit
def mode_at_breakaway(F_total):
    """Slip direction when a held trolley breaks away: the direction of ``F_total`` (eq. (4)).

    The breakaway event is ``|F_total| = f_s`` crossed upwards, so at the
    located event time ``|F_total|`` equals ``f_s`` to the event tolerance and
    :func:`mode_at_rest` could still answer "stick"; the direction is all
    that is left to decide.

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> from crane_control.friction import MODE_NAMES
    >>> [MODE_NAMES[eq.mode_at_breakaway(F_total)] for F_total in (2.3, -2.3)]
    ['slip+', 'slip-']
    """
    if F_total > 0.0:
        return MODE_SLIP_POS
    return MODE_SLIP_NEG


@njit
def mode_from_state(f_s, xi_dot, F_total):
    """Friction mode from the state: slip along a non-zero velocity, else :func:`mode_at_rest`.

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> from crane_control.friction import MODE_NAMES
    >>> [MODE_NAMES[eq.mode_from_state(2.3, xi_dot, 1.0)] for xi_dot in (0.1, 0.0, -0.1)]
    ['slip+', 'stick', 'slip-']
    """
    if xi_dot > 0.0:
        return MODE_SLIP_POS
    if xi_dot < 0.0:
        return MODE_SLIP_NEG
    return mode_at_rest(f_s, F_total)


@njit
def friction_force(P, friction, mode, reg, xi_dot, F_total):
    """Friction force ``F_n`` and whether the trolley is held.

    Parameters
    ----------
    P : ndarray
        Packed parameters.
    friction : int
        ``FRICTION_NONE``, ``FRICTION_EXACT``, ``FRICTION_KARNOPP`` or
        ``FRICTION_SMOOTH``.
    mode : int
        For the exact law: ``MODE_STICK``, ``MODE_SLIP_POS``,
        ``MODE_SLIP_NEG`` or ``MODE_AUTO`` (infer from ``xi_dot`` and
        ``F_total``).  Ignored by the other variants.
    reg : float
        Velocity scale of the regularised variants [m/s]: the stick band
        half-width ``v_band`` (karnopp) or the tanh width (smooth).
    xi_dot, F_total : float
        Trolley velocity and the force the joint would carry if held.

    Returns
    -------
    F_n : float
    held : bool
        True when the trolley is held (``xi'' = 0`` and ``xi' = 0``), i.e.
        exact stick.

    Notes
    -----
    Eq. (4): slip ``F_n = f_c sgn(xi') + f_v xi'``; stick ``F_n = F_total``
    while ``|F_total| <= f_s``, breakaway in the direction of ``F_total``.
    Karnopp: inside ``|xi'| < v_band`` the friction is ``sat(F_total, f_s)``.
    Smooth: ``f_c tanh(xi'/reg) + f_v xi'``.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> F_n, held = eq.friction_force(P, eq.FRICTION_EXACT, eq.MODE_AUTO, 1.0, 0.1, 0.0)
    >>> round(float(F_n), 3), held         # slip: f_c + f_v xi'
    (2.82, False)
    >>> eq.friction_force(P, eq.FRICTION_EXACT, eq.MODE_AUTO, 1.0, 0.0, 1.5)    # stick: F_n = F_total
    (1.5, True)
    >>> F_n, _ = eq.friction_force(P, eq.FRICTION_SMOOTH, eq.MODE_AUTO, 1e-3, 0.1, 0.0)
    >>> round(float(F_n), 3)
    2.82
    """
    f_s = P[P_FS]
    f_c = P[P_FC]
    f_v = P[P_FV]
    if friction == FRICTION_NONE:
        return 0.0, False
    if friction == FRICTION_SMOOTH:
        return f_c * math.tanh(xi_dot / reg) + f_v * xi_dot, False
    if friction == FRICTION_KARNOPP:
        if abs(xi_dot) < reg:
            if F_total > f_s:
                return f_s, False
            if F_total < -f_s:
                return -f_s, False
            return F_total, False
        return f_c * math.copysign(1.0, xi_dot) + f_v * xi_dot, False
    # exact
    if mode == MODE_AUTO:
        mode = mode_from_state(f_s, xi_dot, F_total)
    if mode == MODE_STICK:
        return F_total, True
    if mode == MODE_SLIP_POS:
        return f_c + f_v * xi_dot, False
    return -f_c + f_v * xi_dot, False


@njit(inline=True)
def crane_rhs(P, friction, mode, reg, xi, gamma, l, xi_dot, gamma_dot, l_dot, I_t, I_h):
    """Right-hand side of the crane, eqs. (1)-(4) as corrected.

    Returns ``(xi', gamma', l', xi'', gamma'', l'', F_n, F_total)``.  In exact
    stick the trolley is held: ``xi' = xi'' = 0`` are returned exactly, and
    ``F_n = F_total``.

    Examples
    --------
    The right-hand side of the :func:`~crane_control.jib_crane` block is this function:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> I_h = -P[eq.P_MP] * P[eq.P_G] / P[eq.P_KTL]      # the hoist current that holds the load
    >>> crane = cc.jib_crane(friction="smooth")
    >>> x, u = [0.0, 0.1, 0.4, 0.05, 0.0, 0.0], [1.0, I_h]
    >>> rhs = eq.crane_rhs(P, eq.FRICTION_SMOOTH, eq.MODE_AUTO, 1e-3, *x, *u)
    >>> len(rhs), bool(np.allclose(rhs[:6], crane.dynamics(0.0, x, u)))
    (8, True)
    """
    # once for both the held and the free accelerations
    return crane_rhs_sc(P, friction, mode, reg, math.sin(gamma), math.cos(gamma), l, xi_dot, gamma_dot, l_dot,
                        I_t, I_h, True)


@njit(inline=True)
def crane_rhs_sc(P, friction, mode, reg, s, c, l, xi_dot, gamma_dot, l_dot, I_t, I_h, total):
    """:func:`crane_rhs` with ``s = sin(gamma)`` and ``c = cos(gamma)`` given (the position ``xi`` does not enter).

    For a caller that needs ``sin(gamma)`` itself (the load position
    ``x_p = xi - l sin(gamma)`` of the closed loop), so that it is computed
    once.  With ``total`` False, ``F_total`` is returned as NaN in the
    exact law's slip modes, where neither the motion nor the held
    accelerations need it (the integrator's stages, whose event value in
    slip is ``xi'``); the motion is the same floats either way.

    Examples
    --------
    >>> import math
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> I_h = -P[eq.P_MP] * P[eq.P_G] / P[eq.P_KTL]      # the hoist current that holds the load
    >>> args = (P, eq.FRICTION_SMOOTH, eq.MODE_AUTO, 1e-3)
    >>> rhs = eq.crane_rhs(*args, 0.0, 0.1, 0.4, 0.05, 0.0, 0.0, 1.0, I_h)
    >>> rhs_sc = eq.crane_rhs_sc(*args, math.sin(0.1), math.cos(0.1), 0.4, 0.05, 0.0, 0.0, 1.0, I_h, True)
    >>> rhs_sc == rhs
    True
    """
    if total or mode == MODE_STICK or mode == MODE_AUTO or friction == FRICTION_KARNOPP:
        gdd_s, ldd_s, F_total = _stuck_accelerations_sc(P, s, c, l, gamma_dot, l_dot, I_t, I_h)
    else:
        gdd_s, ldd_s, F_total = 0.0, 0.0, math.nan
    F_n, held = friction_force(P, friction, mode, reg, xi_dot, F_total)
    if held:
        return 0.0, gamma_dot, l_dot, 0.0, gdd_s, ldd_s, F_n, F_total
    xi_dd, gamma_dd, l_dd = _accelerations_sc(P, s, c, l, gamma_dot, l_dot, I_t, I_h, F_n)
    return xi_dot, gamma_dot, l_dot, xi_dd, gamma_dd, l_dd, F_n, F_total


@njit
def mechanical_energy(P, gamma, l, xi_dot, gamma_dot, l_dot):
    """Kinetic plus potential energy ``T + V`` [J] (the hoist work is not included).

    Notes
    -----
    ``T = 1/2 m_j' xi'^2 + 1/2 m_p (x_p'^2 + z_p'^2) + 1/2 (J_phi/r_r^2) l'^2``
    with ``m_j' = m_j - m_p`` and ``(m_l - m_p) = J_phi / r_r^2``;
    ``V = -m_p g l cos g`` (height measured downward from the jib).

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> round(float(eq.mechanical_energy(P, 0.0, 0.4, 0.0, 0.0, 0.0)), 3)     # -m_p g l, at rest
    -1.962
    >>> round(float(eq.mechanical_energy(P, 0.0, 0.4, 1.0, 0.0, 0.0)), 3)     # plus m_j / 2 at 1 m/s
    -1.146
    """
    m_j = P[P_MJ]
    m_p = P[P_MP]
    m_l = P[P_ML]
    s = math.sin(gamma)
    c = math.cos(gamma)
    xp_dot = xi_dot - l_dot * s - l * gamma_dot * c
    zp_dot = l_dot * c - l * gamma_dot * s
    T = 0.5 * (m_j - m_p) * xi_dot**2 + 0.5 * m_p * (xp_dot**2 + zp_dot**2) + 0.5 * (m_l - m_p) * l_dot**2
    V = -m_p * P[P_G] * l * c
    return T + V


@njit
def position_reference(r_final, rate, t):
    """Load-position reference ``r (1 - exp(-a t^3))``, eq. (29) (zero for ``t <= 0``).

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> round(eq.position_reference(0.6, 8.33, 0.5), 3)
    0.388
    >>> eq.position_reference(0.6, 8.33, 0.5) == cc.PositionReference().value(0.5)
    True
    """
    if t <= 0.0:
        return 0.0
    a = rate * t * t * t
    if a > _EXP_UNDERFLOW:
        return r_final  # exp(-a) is exactly 0.0 here; skipping libm's slow underflow path
    return r_final * (1.0 - math.exp(-a))


@njit
def position_reference_rate(r_final, rate, t):
    """Rate ``r' = 3 a r t² exp(-a t³)`` of the reference (29) [m/s] (zero for ``t <= 0``).

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> h = 1e-6
    >>> fd = (eq.position_reference(0.6, 8.33, 0.5 + h) - eq.position_reference(0.6, 8.33, 0.5 - h)) / (2 * h)
    >>> round(eq.position_reference_rate(0.6, 8.33, 0.5), 3), round(fd, 3)
    (1.323, 1.323)
    """
    if t <= 0.0:
        return 0.0
    a = rate * t * t * t
    if a > _EXP_UNDERFLOW:
        return 0.0
    return 3.0 * rate * r_final * t * t * math.exp(-a)


@njit
def transfer_reference(distance, duration, t_start, t):
    """Rest-to-rest transfer ``D s(τ)``, ``τ = (t - t_0)/T`` clipped to [0, 1], ``s`` the 9th-order polynomial.

    ``s(τ) = τ⁵ (126 - 420 τ + 540 τ² - 315 τ³ + 70 τ⁴)``: the polynomial of
    least degree with ``s(0) = 0``, ``s(1) = 1`` and its first four
    derivatives zero at both ends, so the reference is C⁴ (the flat-output
    nominal of the feedforward needs four derivatives of the load position).

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> eq.transfer_reference(0.6, 2.0, 0.0, 1.0), eq.transfer_reference(0.6, 2.0, 0.0, 2.5)
    (0.3, 0.6)
    >>> eq.transfer_reference(0.6, 2.0, 0.5, 0.4)      # before the start
    0.0
    """
    tau = (t - t_start) / duration
    if tau <= 0.0:
        return 0.0
    if tau >= 1.0:
        return distance
    # tau^5 by multiplications, not pow: the same floats wherever the compiler inlines it (kernel and blocks)
    tau2 = tau * tau
    return distance * (tau2 * tau2 * tau) * (126.0 + tau * (-420.0 + tau * (540.0 + tau * (-315.0 + 70.0 * tau))))


@njit
def transfer_reference_rate(distance, duration, t_start, t):
    """Rate ``D s'(τ)/T = 630 D τ⁴ (1 - τ)⁴ / T`` of :func:`transfer_reference` [m/s] (zero outside the transfer).

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> eq.transfer_reference_rate(0.6, 2.0, 0.0, 1.0) == 630.0 * 0.6 / 2.0 / 2**8   # the peak, at mid-transfer
    True
    """
    tau = (t - t_start) / duration
    if tau <= 0.0 or tau >= 1.0:
        return 0.0
    q = tau * (1.0 - tau)
    return 630.0 * distance * q * q * q * q / duration


@njit
def transfer_reference_derivatives(distance, duration, t_start, t):
    """``(r, r', r'', r''', r'''')`` of :func:`transfer_reference` at time ``t``.

    Notes
    -----
    With ``q = τ (1 - τ)`` and ``q' = 1 - 2τ`` (so ``q'² = 1 - 4q``):
    ``s' = 630 q⁴``, ``s'' = 2520 q³ q'``, ``s''' = 2520 q² (3 - 14 q)``,
    ``s'''' = 15120 q q' (1 - 7 q)``, and the k-th derivative of ``r`` is
    ``D s⁽ᵏ⁾(τ) / Tᵏ``.  All four vanish at ``τ = 0`` and ``τ = 1``
    (``q = 0``), so they are continuous across the ends, where they are zero.

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> r, r1, r2, r3, r4 = eq.transfer_reference_derivatives(1.0, 1.0, 0.0, 0.25)
    >>> h = 1e-5
    >>> fd = (eq.transfer_reference_rate(1.0, 1.0, 0.0, 0.25 + h) - eq.transfer_reference_rate(1.0, 1.0, 0.0, 0.25 - h))
    >>> round(r2, 6), round(fd / (2 * h), 6)
    (8.305664, 8.305664)
    """
    tau = (t - t_start) / duration
    if tau <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    if tau >= 1.0:
        return distance, 0.0, 0.0, 0.0, 0.0
    q = tau * (1.0 - tau)
    dq = 1.0 - 2.0 * tau
    T2 = duration * duration
    return (transfer_reference(distance, duration, t_start, t),
            630.0 * distance * q * q * q * q / duration,
            2520.0 * distance * q * q * q * dq / T2,
            2520.0 * distance * q * q * (3.0 - 14.0 * q) / (T2 * duration),
            15120.0 * distance * q * dq * (1.0 - 7.0 * q) / (T2 * T2))


@njit
def coulomb_ff_current(i_c, v_band, xi_dot, r_dot):
    """Static Coulomb feedforward current ``I_ff = i_c sign(·)`` [A], ``i_c = f_c / k_tj``.

    ``sign(ξ')`` when ``|ξ'| > v_band``.  Inside the band (the trolley at or
    near rest, where ``sign(ξ')`` would chatter on measurement noise and is
    undefined at 0) it follows the direction the trolley is commanded to
    move, ``sign(r')`` when ``|r'| > v_band``, and is 0 when both are inside
    the band (at rest with nothing commanded, no force is fed forward).

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> i_c = 0.79                         # f_c / k_tj [A]
    >>> [eq.coulomb_ff_current(i_c, 1e-3, xi_dot, r_dot) for xi_dot, r_dot in ((0.1, 0.0), (0.0, -0.2), (0.0, 0.0))]
    [0.79, -0.79, 0.0]
    """
    if xi_dot > v_band:
        return i_c
    if xi_dot < -v_band:
        return -i_c
    if r_dot > v_band:
        return i_c
    if r_dot < -v_band:
        return -i_c
    return 0.0


@njit
def rope_profile(l_start, l_end, t_start, duration, t):
    """Cycloidal rope-length ramp: ``(l, l', l'')`` at time ``t``.

    ``l = l_start + (l_end - l_start)(tau - sin(2 pi tau)/(2 pi))``,
    ``tau = (t - t_start)/duration`` clipped to [0, 1].

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> l, l_dot, l_ddot = eq.rope_profile(0.6, 0.2, 0.0, 2.0, 0.5)
    >>> round(l, 3), round(l_dot, 3), round(l_ddot, 3)
    (0.564, -0.2, -0.628)
    >>> (l, l_dot, l_ddot) == cc.RopeProfile().value(0.5)
    True
    """
    tau = (t - t_start) / duration
    if tau <= 0.0:
        return l_start, 0.0, 0.0
    if tau >= 1.0:
        return l_end, 0.0, 0.0
    dl = l_end - l_start
    w = 2.0 * math.pi
    return (l_start + dl * (tau - math.sin(w * tau) / w),
            dl / duration * (1.0 - math.cos(w * tau)),
            dl / (duration * duration) * w * math.sin(w * tau))


@njit
def rope_profile_jerk(l_start, l_end, t_start, duration, t):
    """``(l''', l⁽⁴⁾)`` of the cycloidal rope profile :func:`rope_profile` at time ``t``.

    Notes
    -----
    Inside the ramp ``l''' = Δ (2π)² cos(2πτ) / T³`` and
    ``l⁽⁴⁾ = -Δ (2π)³ sin(2πτ) / T⁴``, ``τ = (t - t_0)/T``; outside it both
    are zero (``l'''`` jumps at the ramp's ends).

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> l3, l4 = eq.rope_profile_jerk(0.6, 0.2, 0.0, 2.0, 0.25)
    >>> h = 1e-5
    >>> fd = eq.rope_profile(0.6, 0.2, 0.0, 2.0, 0.25 + h)[2] - eq.rope_profile(0.6, 0.2, 0.0, 2.0, 0.25 - h)[2]
    >>> round(l3, 4), round(fd / (2 * h), 4)   # against differences of the acceleration
    (-1.3958, -1.3958)
    """
    tau = (t - t_start) / duration
    if tau <= 0.0 or tau >= 1.0:
        return 0.0, 0.0
    dl = l_end - l_start
    w = 2.0 * math.pi
    T3 = duration * duration * duration
    return dl * w * w * math.cos(w * tau) / T3, -dl * w * w * w * math.sin(w * tau) / (T3 * duration)


@njit
def prefilter_fourth_derivative(omega, z0, z1, z2, z3, r):
    """``r_s⁽⁴⁾`` of the critically damped prefilter ``(ω/(s+ω))⁴`` in its states ``(r_s, r_s', r_s'', r_s''')``.

    ``r_s⁽⁴⁾ = ω⁴ (r - r_s) - 4 ω³ r_s' - 6 ω² r_s'' - 4 ω r_s'''``: the
    coefficients of ``(s + ω)⁴``.

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> eq.prefilter_fourth_derivative(2.0, 0.0, 0.0, 0.0, 0.0, 1.0)   # ω⁴ r at rest
    16.0
    """
    w2 = omega * omega
    return w2 * w2 * (r - z0) - 4.0 * w2 * omega * z1 - 6.0 * w2 * z2 - 4.0 * omega * z3


@njit
def nominal_point_sc(P, x0, x1, x2, x3, x4, l, l1, l2, l3, l4):
    """The nominal trolley state and friction-free current ``(ξ*, γ*, ξ'*, γ'*, u*)`` of a load trajectory.

    ``x0..x4`` are the load's nominal position and its four derivatives,
    ``l..l4`` the rope length and its four; ``P`` the packed nominal crane.

    Notes
    -----
    The first two rows of the equations of motion, linearised in the swing
    angle and exact in ``l(t)``: ``x_p'' = (g - l'') γ`` and
    ``(m_j - m_p) ξ'' + m_p x_p'' = k_tj u``.  With ``N = x_p''`` and
    ``D = g - l''``: ``γ = N/D``,
    ``γ' = N'/D - N D'/D²``, ``γ'' = N''/D - 2N'D'/D² - N D''/D² + 2N D'²/D³``,
    ``ξ = x_p + lγ``, ``ξ' = x_p' + l'γ + lγ'`` and
    ``u = (m_j N + (m_j - m_p)(l''γ + 2l'γ' + lγ''))/k_tj``.  ``D > 0`` is the
    caller's to check (``l'' < g``: the load is not in free fall).

    Examples
    --------
    Accelerating the load at 1 m/s² on a fixed rope needs ``γ = x_p''/g`` and ``u = m_j x_p''/k_tj``:

    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> xi, gam, xid, gd, u = eq.nominal_point_sc(P, 0.6, 0.0, 1.0, 0.0, 0.0, 0.4, 0.0, 0.0, 0.0, 0.0)
    >>> round(float(gam * P[eq.P_G]), 12), round(float(u * P[eq.P_KTJ] / P[eq.P_MJ]), 12)
    (1.0, 1.0)
    """
    m_j = P[P_MJ]
    D = P[P_G] - l2
    D1 = -l3
    D2 = -l4
    DD = D * D
    gam = x2 / D
    gd = x3 / D - x2 * D1 / DD
    gdd = x4 / D - 2.0 * x3 * D1 / DD - x2 * D2 / DD + 2.0 * x2 * D1 * D1 / (DD * D)
    u = (m_j * x2 + (m_j - P[P_MP]) * (l2 * gam + 2.0 * l1 * gd + l * gdd)) / P[P_KTJ]
    return x0 + l * gam, gam, x1 + l1 * gam + l * gd, gd, u


@njit
def nominal_friction_current(xi_dot, f_c, f_v, v_band, k_tj):
    """Nominal friction current ``(f_c tanh(ξ'/v) + f_v ξ') / k_tj`` [A] along the nominal velocity.

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> round(eq.nominal_friction_current(1.0, 2.2, 6.2, 1e-2, 2.0), 6)
    4.2
    """
    return (f_c * math.tanh(xi_dot / v_band) + f_v * xi_dot) / k_tj


@njit
def hoist_current(P, omega, zeta, l, l_dot, l_ref, l_ref_dot, l_ref_ddot, omega_i=0.0, e_int=0.0):
    """Hoist servo: ``(m_l (l_ref'' + k_d e' + k_p e + k_i ∫e) - m_p g) / k_tl`` with ``e = l_ref - l``.

    ``omega_i = 0`` (the default) is the PD law ``k_d = 2 zeta omega``,
    ``k_p = omega²``, ``k_i = 0``; ``omega_i > 0`` adds integral action
    with the gains of :func:`hoist_gains`.  ``e_int`` is the integral of
    ``e`` (the servo's state, ``e_int' = l_ref - l``).

    Notes
    -----
    With the true load ``m_p`` in row 3 (``m_l l'' = k_tl I_h + m_p g`` at
    ``gamma = 0``) and the nominal ``m̂_p`` in the law, the error obeys
    ``e'' + k_d e' + k_p e + k_i ∫e = (m̂_p - m_p) g / m_l``: the PD law
    leaves the offset ``e = (m̂_p - m_p) g / (m_l omega²)``; with
    ``k_i > 0`` the constant is taken up by ``∫e`` and ``e -> 0``.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> I_h = eq.hoist_current(P, 20.0, 1.0, 0.4, 0.0, 0.4, 0.0, 0.0)    # on the reference, at rest
    >>> round(float(I_h), 3), bool(I_h == -P[eq.P_MP] * P[eq.P_G] / P[eq.P_KTL])
    (-0.735, True)
    """
    if omega_i == 0.0:
        a = l_ref_ddot + 2.0 * zeta * omega * (l_ref_dot - l_dot) + omega * omega * (l_ref - l)
    else:
        k_p, k_d, k_i = hoist_gains(omega, zeta, omega_i)
        a = l_ref_ddot + k_d * (l_ref_dot - l_dot) + k_p * (l_ref - l) + k_i * e_int
    return (P[P_ML] * a - P[P_MP] * P[P_G]) / P[P_KTL]


@njit
def hoist_gains(omega, zeta, omega_i):
    """Hoist servo gains ``(k_p, k_d, k_i)``: the rope-length error's poles at ``(s² + 2ζωs + ω²)(s + ω_i)``.

    Notes
    -----
    Expanding the polynomial: ``k_d = 2 zeta omega + omega_i``,
    ``k_p = omega² + 2 zeta omega omega_i``, ``k_i = omega² omega_i``;
    ``omega_i = 0`` gives the PD gains.

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> eq.hoist_gains(20.0, 1.0, 5.0)
    (600.0, 45.0, 2000.0)
    >>> eq.hoist_gains(20.0, 1.0, 0.0)
    (400.0, 40.0, 0.0)
    """
    two_zw = 2.0 * zeta * omega
    return omega * omega + two_zw * omega_i, two_zw + omega_i, omega * omega * omega_i


@njit
def basis_functions(f_cv, k_tj, x_e, xi_dot):
    """Basis functions phi of the adaptive law, eq. (20).

    ``phi1 = -|x_e| tanh(f_cv k_tj x_e)``, ``phi2 = -tanh(f_cv xi')``,
    ``phi3 = -xi'``.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> phi = eq.basis_functions(1e4, P[eq.P_KTJ], 0.01, 0.2)
    >>> tuple(round(float(v), 3) for v in phi)
    (-0.01, -1.0, -0.2)
    """
    return (-abs(x_e) * math.tanh(f_cv * k_tj * x_e), -math.tanh(f_cv * xi_dot), -xi_dot)


@njit
def servo_input_gain(P):
    """``b0 = k_tj / (m_j - m_p)``: ``B_s(l) = b0 [0, 0, 1, 1/l, 0]^T`` (eq. (9)).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> b0 = eq.servo_input_gain(P)
    >>> round(float(b0), 3), bool(np.isclose(b0, cc.servo_ss(l=0.4).B[2, 0]))
    (2.459, True)
    """
    return P[P_KTJ] / (P[P_MJ] - P[P_MP])


@njit
def servo_rhs(P, l, x0, x1, x2, x3, x4, u, r):
    """Frozen-l servo model ``A_s(l) x + B_s(l) u + e5 r``, eqs. (9)-(10).

    Returns the five derivatives.  Used by the reference model (with
    ``u = K x_r``) so that it is the same linear model as ``servo_matrices``.

    Examples
    --------
    The same linear model as :func:`~crane_control.linear.servo_matrices`:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> from crane_control.linear import servo_matrices
    >>> x, u, r = np.array([0.1, 0.05, 0.2, -0.1, 0.01]), 0.5, 0.6
    >>> A_s, B_s = servo_matrices(None, 0.4)[:2]
    >>> dx = eq.servo_rhs(P, 0.4, *x, u, r)
    >>> bool(np.allclose(dx, A_s @ x + B_s[:, 0] * u + np.array([0, 0, 0, 0, r])))
    True
    """
    dm = P[P_DM]
    b0 = P[P_B0]
    d2 = P[P_SW2] * x1 + b0 * u  # P_SW2 = -m_p g / dm
    d3 = P[P_SW3] / (dm * l) * x1 + b0 / l * u  # P_SW3 = -m_j g
    d4 = -(x0 - l * x1) + r
    return x2, x3, d2, d3, d4


@njit
def servo_rhs_weighted(P, l, x0, x1, x2, x3, x4, u, r, swing_weight):
    """:func:`servo_rhs` with the tracked position ``xi - swing_weight l gamma`` in the integrator row.

    ``x_e' = r - (x0 - swing_weight l x1)``: ``swing_weight = 1`` is the load
    position of eq. (10) (the same floats as :func:`servo_rhs`),
    ``swing_weight = 0`` the trolley's (``tracked="trolley"`` of
    :func:`~crane_control.linear.servo_matrices`).  The other rows are those
    of :func:`servo_rhs`.

    Examples
    --------
    The trolley row against :func:`~crane_control.linear.servo_matrices`:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.linear import servo_matrices
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> x, u, r = np.array([0.1, 0.05, 0.2, -0.1, 0.01]), 0.5, 0.6
    >>> A_s, B_s = servo_matrices(None, 0.4, tracked="trolley")[:2]
    >>> dx = eq.servo_rhs_weighted(P, 0.4, *x, u, r, 0.0)
    >>> bool(np.allclose(dx, A_s @ x + B_s[:, 0] * u + np.array([0, 0, 0, 0, r])))
    True
    >>> eq.servo_rhs_weighted(P, 0.4, *x, u, r, 1.0) == eq.servo_rhs(P, 0.4, *x, u, r)   # the load: identical
    True
    """
    dm = P[P_DM]
    b0 = P[P_B0]
    d2 = P[P_SW2] * x1 + b0 * u  # P_SW2 = -m_p g / dm
    d3 = P[P_SW3] / (dm * l) * x1 + b0 / l * u  # P_SW3 = -m_j g
    d4 = -(x0 - swing_weight * l * x1) + r
    return x2, x3, d2, d3, d4


#: Adaptive-law variants of the constant-gain MRAC: :func:`adaptive_rate` (``"sigma"``, eq. (22)),
#: :func:`emod_rate` (``"emod"``) and :func:`projection_rate` (``"projection"``).
ADAPTIVE_LAWS = ("sigma", "emod", "projection")


@njit
def adaptive_rate(g1, g2, g3, sigma, phi1, phi2, phi3, s, W1, W2, W3):
    """σ-modified adaptive law, eq. (22): ``W' = -Γ φ s - σ W``.

    ``s = e_t^T P B_s(l)`` is the scalar projection of the tracking error.

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> gammas, sigma = (1.0, 2.0, 3.0), 0.05
    >>> phi, s, W = (-0.01, -1.0, -0.2), 0.5, (0.0, 0.8, 2.2)
    >>> tuple(round(v, 3) for v in eq.adaptive_rate(*gammas, sigma, *phi, s, *W))
    (0.005, 0.96, 0.19)
    """
    return (-g1 * phi1 * s - sigma * W1, -g2 * phi2 * s - sigma * W2, -g3 * phi3 * s - sigma * W3)


# --- adaptive-law variants (mrac) ---


@njit
def emod_rate(g1, g2, g3, sigma_e, phi1, phi2, phi3, s, W1, W2, W3):
    """e-modified adaptive law: ``W' = -Γ (φ s + σ_e |s| W)``.

    ``s = e_t^T P B_s(l)`` as in :func:`adaptive_rate`.

    Notes
    -----
    Narendra & Annaswamy (1987), "A new adaptive law for robust adaptation
    without persistent excitation", IEEE TAC 32(2): the leakage is scaled by
    the size of the error, so it vanishes when the tracking error does.

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> gammas, sigma_e = (1.0, 2.0, 3.0), 0.05
    >>> phi, s, W = (-0.01, -1.0, -0.2), 0.5, (0.0, 0.8, 2.2)
    >>> tuple(round(v, 3) for v in eq.emod_rate(*gammas, sigma_e, *phi, s, *W))
    (0.005, 0.96, 0.135)
    """
    a = sigma_e * abs(s)
    return (-g1 * (phi1 * s + a * W1), -g2 * (phi2 * s + a * W2), -g3 * (phi3 * s + a * W3))


@njit
def projection_rate(g1, g2, g3, W_max, eps, phi1, phi2, phi3, s, W1, W2, W3):
    """Adaptive law with the smooth Γ-projection onto ``||W|| <= W_max``.

    ``W' = Proj_Γ(W, -φ s)``: with ``y = -φ s`` and the convex function
    ``f(W) = ((1 + eps) ||W||^2 - W_max^2) / (eps W_max^2)``,
    ``Proj_Γ(W, y) = Γ y - f Γ W (W^T Γ y) / (W^T Γ W)`` when ``f > 0`` and
    ``W^T Γ y > 0``, else ``Γ y``.

    Notes
    -----
    Lavretsky & Wise (2013), *Robust and Adaptive Control*, Springer,
    sec. 11.4 (projection operator, Γ-weighted form).  ``f = 0`` on
    ``||W|| = W_max / sqrt(1 + eps)`` and ``f = 1`` on ``||W|| = W_max``;
    along the boundary ``W^T W' = (1 - f) W^T Γ y <= 0`` so the ball
    ``||W|| <= W_max`` is invariant, and the Lyapunov term
    ``(W - W*)^T Γ^{-1} (W' - Γ y) <= 0`` whenever ``||W*|| <= W_max/sqrt(1+eps)``.

    Examples
    --------
    Inside the ball the law is ``Γ y``; on its boundary the outward rate vanishes:

    >>> from crane_control import equations as eq
    >>> gammas, W_max, eps = (1.0, 2.0, 3.0), 2.0, 0.1
    >>> tuple(round(v, 3) for v in eq.projection_rate(*gammas, W_max, eps, -0.01, -1.0, -0.2, 0.5, 0.0, 0.0, 0.0))
    (0.005, 1.0, 0.3)
    >>> rate = eq.projection_rate(*gammas, W_max, eps, 0.0, -1.0, 0.0, 0.5, 0.0, W_max, 0.0)
    >>> bool(abs(rate[1]) < 1e-12)
    True
    """
    y1 = -phi1 * s
    y2 = -phi2 * s
    y3 = -phi3 * s
    gy1 = g1 * y1
    gy2 = g2 * y2
    gy3 = g3 * y3
    n2 = W1 * W1 + W2 * W2 + W3 * W3
    wm2 = W_max * W_max
    f = ((1.0 + eps) * n2 - wm2) / (eps * wm2)
    wgy = W1 * gy1 + W2 * gy2 + W3 * gy3
    if f > 0.0 and wgy > 0.0:
        den = g1 * W1 * W1 + g2 * W2 * W2 + g3 * W3 * W3
        c = f * wgy / den
        return (gy1 - c * g1 * W1, gy2 - c * g2 * W2, gy3 - c * g3 * W3)
    return (gy1, gy2, gy3)


@njit(inline=True)
def dead_zone_weight(norm2, e0):
    """Adaptation weight ``μ = clip(‖e_t‖_P / e_0 - 1, 0, 1)`` of the dead-zone law (1 when ``e_0 <= 0``).

    ``norm2 = e_tᵀ P e_t`` (clipped at 0 against rounding).  The law is
    ``Ŵ' = μ (-Γ φ s - σ Ŵ) - (1 - μ) σ_z Ŵ``: eq. (22) for
    ``‖e_t‖_P ≥ 2 e_0``, pure leakage at ``σ_z`` for ``‖e_t‖_P ≤ e_0``,
    linear in between.

    Notes
    -----
    Ioannou & Sun, *Robust Adaptive Control*, 1996, sec. 8.5.4 (dead zone);
    the scheduled MRAC of :mod:`crane_control.scheduled_mrac`.
    """
    if e0 > 0.0:
        return min(max(math.sqrt(max(norm2, 0.0)) / e0 - 1.0, 0.0), 1.0)
    return 1.0


@njit
def encoder_floor(value, resolution):
    """An incremental encoder's reading: ``value`` floored to the count of size ``resolution`` (0: exact).

    ``Δ floor(value / Δ)``, the floor guarded against the rounding of
    ``value / Δ`` at an exact multiple, so the reading lies in
    ``(value - Δ, value]``.

    Examples
    --------
    >>> from crane_control import equations as eq
    >>> eq.encoder_floor(0.0123, 0.001), eq.encoder_floor(-1e-4, 0.001), eq.encoder_floor(0.0123, 0.0)
    (0.012, -0.001, 0.0123)
    """
    if resolution == 0.0:
        return value
    n = math.floor(value / resolution)
    if (n + 1) * resolution <= value:
        n += 1
    elif n * resolution > value:
        n -= 1
    return n * resolution


@njit
def tracking_signal(PB, l, e0, e1, e2, e3, e4):
    """Scalar error signal ``s = e_t^T P B_s(l)`` of the adaptive laws.

    ``PB`` is the (2, 5) array ``[b0 P[:, 2], b0 P[:, 3]]`` (precomputed once
    per design), so that with ``B_s(l) = b0 [0, 0, 1, 1/l, 0]^T`` (eq. (9))
    ``s = e_t . PB[0] + (e_t . PB[1]) / l``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> P = eq.pack_parameters(cc.CraneParameters())
    >>> from crane_control.linear import servo_matrices
    >>> P_lyap = np.diag([1.0, 2.0, 3.0, 4.0, 5.0])
    >>> PB = np.ascontiguousarray(eq.servo_input_gain(P) * P_lyap[:, 2:4].T)
    >>> e, l = np.array([0.01, 0.02, 0.03, 0.04, 0.05]), 0.4
    >>> s = eq.tracking_signal(PB, l, *e)
    >>> bool(np.isclose(s, e @ P_lyap @ servo_matrices(None, l)[1][:, 0]))
    True
    """
    a = PB[0, 0] * e0 + PB[0, 1] * e1 + PB[0, 2] * e2 + PB[0, 3] * e3 + PB[0, 4] * e4
    b = PB[1, 0] * e0 + PB[1, 1] * e1 + PB[1, 2] * e2 + PB[1, 3] * e3 + PB[1, 4] * e4
    return a + b / l


#: Relative change of the rope length after which a sampled controller recomputes what it schedules on it.
ROPE_SCHEDULE_RTOL = 1e-6


@njit
def rope_schedule_moved(l, l_cached):
    """Whether the rope length ``l`` has left the one a sampled controller's schedule was computed at.

    True when ``|l - l_cached| > ROPE_SCHEDULE_RTOL l_cached``, or when
    nothing is cached yet (``l_cached`` NaN).  The rope length couples to the
    swing, so it moves by micrometres at every sample even while the hoist
    holds.  The reference model's transition, a matrix exponential, is
    therefore recomputed once the rope has moved by one part in a million, far
    below any rope encoder's resolution, instead of at every sample.

    Examples
    --------
    >>> import math
    >>> from crane_control import equations as eq
    >>> eq.rope_schedule_moved(0.3 + 1e-8, 0.3), eq.rope_schedule_moved(0.301, 0.3)
    (False, True)
    >>> eq.rope_schedule_moved(0.3, math.nan)
    True
    """
    return not abs(l - l_cached) <= ROPE_SCHEDULE_RTOL * abs(l_cached)

