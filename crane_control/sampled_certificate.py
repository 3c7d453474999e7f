"""A discrete-time Lyapunov certificate of the servo loop as the sampled controller runs it.

The continuous certificates (:class:`~crane_control.HinfCertificate`,
:func:`~crane_control.certify_lpv`) prove the loop ``x_s' = (A_s + B_s K) x_s``;
the shipped controller (:func:`~crane_control.simulate_sampled`) is digital.
Every ``Ts`` it reads ``x_s,k``, applies ``u_k = K(l_k) x_s,k`` through a
zero-order hold and advances its integrator by the held error of the design's
tracked position, ``x_e,k+1 = x_e,k + Ts (r - C x_k)`` (``C x = x_p = ξ - l γ``
for ``tracked="load"``, the paper's; ``C x = ξ`` for ``tracked="trolley"``).
At a frozen rope length the plant is the ZOH discretisation of eq. (9), so the
linear sampled loop is

    x_s,k+1 = A_d(l_k) x_s,k,   A_d(l) = [[Φ(l), 0], [-Ts C(l), 1]] + [Γ(l); 0] K(l),

``(Φ, Γ)`` the ZOH pair of ``(A_p(l), B_p(l))`` over ``Ts``.  The rope moves by
at most ``ρ Ts`` per sample.  :func:`certify_sampled` finds ``P(l) = P0 + l P1``
(or a constant ``P``, or ``P(l) = Pm1 / l + P0 + l P1``, the form a scheduled
``K = Y X⁻¹`` needs) with ``A_d(l)ᵀ P(l⁺) A_d(l) - P(l) ≺ 0`` for every ``l`` in
the range and ``|l⁺ - l| ≤ ρ Ts`` by an LMI, and proves the inequality on the
whole interval, not only on grid points, with NumPy (Notes of
:class:`SampledCertificate`).  :func:`max_certified_period` bisects on ``Ts``.

The model is the one the controller implements: the frozen-``l`` plant over a
sample (the rope's motion inside a sample and the hoisting coupling are left
out, as in every frozen-``l`` certificate of the package), exact velocities,
and the linear part of the current (the MRAC term and the friction are not in
the loop certified).  The argument is in ``docs/implementation.md``.
"""

from __future__ import annotations

import html
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._validation import crane_parameters, positive_real
from .certificates import Check
from .gains import servo_gain
from .hinf import crane_scaling, default_weights
from .linear import check_l_range, check_tracked, servo_affine_terms
from .lmi import DEFAULT_BACKOFF, LMIError, LMIInfeasibleError, LMISolverWarning, check_backoff, solve_lmi, sym
from .lpv import LpvDesign, default_rate_bound
from .parameters import CraneParameters

__all__ = [
    "SampledCertificate",
    "certify_sampled",
    "max_certified_period",
    "sampled_loop_matrix",
    "LYAPUNOV_BASES",
    "RATIONAL_BASIS",
    "expm_stack",
]

#: ``P(l) = Pm1 / l + P0 + l P1``: rich enough for a scheduled ``K(l) = Y(l) X(l)⁻¹`` (the continuous ``X(l)⁻¹``).
RATIONAL_BASIS = ("1/l", "1", "l")
#: The forms of ``P(l)``: constant (valid for any rate), affine in ``l`` or with ``1/l`` too (rate bounded).
LYAPUNOV_BASES = (("1",), ("1", "l"), RATIONAL_BASIS)
#: Rope lengths of the LMI grid (uniform in ``1/l``), before points are added where the check is tightest.
DEFAULT_LMI_GRID = 24
#: Rope lengths of the check's first grid (uniform in ``1/l``); cells are bisected where the bound needs it.
DEFAULT_CHECK_GRID = 400
#: Rounds of bisection of the cells whose bound is not yet negative, and the cap on the check's points.
DEFAULT_REFINE = 8
MAX_CHECK_POINTS = 20000
#: Rounds in which the LMI grid is enlarged where the interval check fails.
DEFAULT_CUTS = 4
#: Strictness of the LMI (the crane's units, where ``I ⪯ P``): ``λ P - A_dᵀ P⁺ A_d ⪰`` this ``I``.
DEFAULT_MARGIN = 1e-9
#: Bisection steps for the largest decay rate of the LMI grid, and the fraction of it certified.
DECAY_BISECTIONS = 10
DEFAULT_DECAY_FRACTION = 0.5
#: Allowance for the round-off of the NumPy evaluation, relative to the size of the terms of the matrix.
ROUNDOFF = 1e-12


# ---------------------------------------------------------------------------------------------
# the sampled loop
# ---------------------------------------------------------------------------------------------


def _tracked(gain) -> str:
    """The position the gain's servo integrator tracks (``"load"``, the paper's, when the gain says nothing)."""
    return check_tracked(getattr(gain, "tracked", "load"), "the design's tracked")


def _gain_kind(design) -> tuple[str, Any]:
    """``("scheduled", LpvDesign)`` or ``("constant", ServoGain)``; TypeError for anything else."""
    if isinstance(design, LpvDesign):
        return "scheduled", design
    try:
        return "constant", servo_gain(design, "design")
    except TypeError as exc:
        raise TypeError(f"{exc} (certify_sampled takes an HinfDesign, a ServoGain or an LpvDesign)") from None


def _gains(kind: str, gain, ls: np.ndarray) -> np.ndarray:
    """``K(l)`` at each length, ``(n, 1, 5)``; a scheduled gain held at its range's ends as the controller does."""
    if kind == "constant":
        return np.broadcast_to(np.asarray(gain.K, dtype=float).reshape(1, 1, 5), (ls.size, 1, 5)).copy()
    lo, hi = gain.l_range
    return np.array([gain.K(min(max(float(l), lo), hi)).reshape(1, 5) for l in ls])


def _hold_generator(terms, ls: np.ndarray) -> np.ndarray:
    """``M(l) = [[A_p(l), B_p(l)], [0, 0]]`` (5x5): ``expm(M Ts) = [[Φ, Γ], [0, 1]]``, the plant's ZOH."""
    ls = np.asarray(ls, dtype=float)
    A = terms.A0[None] + ls[:, None, None] * terms.A1[None] + terms.A2[None] / ls[:, None, None]
    B = terms.b0[None] + terms.b2[None] / ls[:, None, None]
    M = np.zeros((ls.size, 5, 5))
    M[:, :4, :4] = A[:, :4, :4]
    M[:, :4, 4] = B[:, :4, 0]
    return M


def _integrator_rows(terms, ls: np.ndarray) -> np.ndarray:
    """``-C_p(l)``: the servo row of ``A_s`` (``x_e' = r - ξ + l γ``, eq. (10)), ``(n, 4)``."""
    ls = np.asarray(ls, dtype=float)
    return terms.A0[None, 4, :4] + ls[:, None] * terms.A1[None, 4, :4] + terms.A2[None, 4, :4] / ls[:, None]


def expm_stack(M: np.ndarray) -> np.ndarray:
    """``expm`` of a stack of small matrices ``(n, k, k)``: scaling and squaring of a degree-18 Taylor polynomial.

    Each matrix is scaled by ``2^-s`` to a 1-norm of at most 1/2, where the
    Taylor remainder is below ``0.5^19 / 19! < 2e-23`` (relative), and squared
    back ``s`` times.  It agrees with ``scipy.linalg.expm`` to round-off
    (tests) and is much faster on a stack of thousands of 5x5 matrices.

    Examples
    --------
    >>> import numpy as np, scipy.linalg as sla
    >>> from crane_control.sampled_certificate import expm_stack
    >>> M = np.array([[[0.0, 1.0], [-4.0, -0.4]], [[-30.0, 2.0], [0.0, 0.0]]])
    >>> bool(np.allclose(expm_stack(M), sla.expm(M), rtol=1e-13, atol=1e-15))
    True
    """
    M = np.asarray(M, dtype=float)
    norm = float(np.max(np.abs(M).sum(axis=-2))) if M.size else 0.0
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    X = M / 2.0**s
    eye = np.broadcast_to(np.eye(M.shape[-1]), M.shape)
    E, term = eye.copy(), eye.copy()
    for k in range(1, 19):
        term = term @ X / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def _loop_stack(terms, K: np.ndarray, ls: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """``(A_d(l), expm(M(l) Ts))`` at each length: the loop matrices and the plant's ZOH blocks."""
    G = expm_stack(_hold_generator(terms, ls) * Ts)
    A = np.zeros((ls.size, 5, 5))
    A[:, :4, :4] = G[:, :4, :4]
    A[:, 4, :4] = Ts * _integrator_rows(terms, ls)  # the controller's x_e += Ts (r - x_p): the held error
    A[:, 4, 4] = 1.0
    A[:, :4, :] += G[:, :4, 4:5] @ K
    return A, G


def sampled_loop_matrix(design, l: float, Ts: float, *, crane: CraneParameters | None = None) -> np.ndarray:
    """``A_d(l)``: the servo loop sampled at ``Ts`` as :func:`~crane_control.simulate_sampled` runs it.

    Parameters
    ----------
    design : HinfDesign, ServoGain or LpvDesign
        The gain, ``u_k = K(l_k) x_s,k`` (a scheduled gain is held at its range's ends).
    l : float
        Rope length [m], frozen over the sample.
    Ts : float
        Sampling period [s].
    crane : CraneParameters, optional
        The plant (default the design's, else the laboratory crane).

    Returns
    -------
    ndarray, (5, 5)
        ``x_s,k+1 = A_d(l) x_s,k`` for ``r = 0``.

    Notes
    -----
    ``A_d = [[Φ, 0], [-Ts C, 1]] + [Γ; 0] K`` with ``[[Φ, Γ], [0, 1]] =
    expm([[A_p, B_p], [0, 0]] Ts)`` (the ZOH of eq. (9)) and the integrator
    advanced by the error held over the sample, as the controller does:
    ``C`` is the design's tracked position
    (:func:`~crane_control.linear.tracked_output_row`; ``[1, -l, 0, 0]``
    for the paper's load, ``[1, 0, 0, 0]`` for ``tracked="trolley"``).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> design = cc.design_hinf(grid=False)
    >>> A_d = cc.sampled_loop_matrix(design, 0.4, 1e-3)
    >>> bool(max(abs(np.linalg.eigvals(A_d))) < 1)                 # a stable sampled loop
    True
    >>> A_s, B_s = cc.servo_matrices(None, 0.4)[:2]
    >>> bool(np.allclose(A_d, np.eye(5) + 1e-3 * (A_s + B_s @ design.K), atol=1e-4))   # ≈ I + Ts A_cl
    True
    """
    kind, gain = _gain_kind(design)
    p = crane_parameters(crane if crane is not None else getattr(design, "crane", None), "crane")
    Ts = positive_real(Ts, "Ts [s]")
    ls = np.array([float(l)])
    if not (math.isfinite(ls[0]) and ls[0] > 0):
        raise ValueError(f"l = {l!r} m is invalid: the rope length must be finite and > 0")
    return _loop_stack(servo_affine_terms(p, _tracked(gain)), _gains(kind, gain, ls), ls, Ts)[0][0]


def _arc_vertices(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The vertices ``(u, v)`` of a triangle holding the arc ``{(1/x, x) : a <= x <= b}``, each ``(..., 3)``.

    ``1/x`` is convex, so on ``[a, b]`` the arc lies below its chord and above
    its tangents at ``a`` and ``b``: in the triangle of ``(1/a, a)``,
    ``(1/b, b)`` and the tangents' intersection ``(2/(a+b), 2ab/(a+b))``.  A
    matrix affine in ``(1/x, x)`` is then a convex combination of its values
    at the three vertices, for every ``x`` in ``[a, b]``: ``λ_max`` (convex)
    is at most, ``λ_min`` (concave) at least, their extreme at the vertices.
    The enclosure is loose by ``(b - a)² / (4 a b (a + b))`` in ``u`` only.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    u = np.stack([1.0 / a, 1.0 / b, 2.0 / (a + b)], axis=-1)
    v = np.stack([a, b, 2.0 * a * b / (a + b)], axis=-1)
    return u, v


def _lengths(lo: float, hi: float, n: int) -> np.ndarray:
    """``n`` rope lengths uniform in ``1/l`` (denser where the pendulum is fast), ends exact."""
    ls = np.sort(1.0 / np.linspace(1.0 / lo, 1.0 / hi, int(n)))
    ls[0], ls[-1] = lo, hi
    return ls


def _norms(M: np.ndarray) -> np.ndarray:
    """Spectral norms of a stack of matrices."""
    return np.linalg.norm(M, ord=2, axis=(-2, -1))


def _log_norms(M: np.ndarray) -> np.ndarray:
    """Logarithmic 2-norms ``μ(M) = λ_max((M + Mᵀ)/2)``: ``||expm(M t)|| ≤ exp(μ(M) t)`` for ``t ≥ 0``."""
    return np.linalg.eigvalsh((M + np.swapaxes(M, -1, -2)) / 2)[..., -1]


def _laurent_slope(poly, sa: float, sb: float) -> float:
    """A bound on ``||dF/ds||`` over ``[sa, sb]`` (``0 < sa``) of a Laurent polynomial ``F = Σ F_k s^k``."""
    total = 0.0
    for k, Fk in poly.c.items():
        if k != 0:
            total += abs(k) * float(np.linalg.norm(np.asarray(Fk, dtype=float), 2)) * max(sa ** (k - 1), sb ** (k - 1))
    return total


def _gain_variation_enclosed(design, sa: np.ndarray, sb: np.ndarray, hs: np.ndarray, Wa: np.ndarray,
                             Wb: np.ndarray) -> np.ndarray:
    """``||(K̃(s) - K̃(s_j)) W_j||`` bounds on each half-cell, per end, for ``X, Y`` affine in ``(1/s, s)``.

    ``ΔK = K(s) - K_j`` satisfies ``ΔK X(s) = N(s) = Y(s) - K_j X(s)``, so with
    ``X(s) = X_j + ΔX(s)``: ``ΔK W = N X_j⁻¹ W - (ΔK W) W⁻¹ ΔX X_j⁻¹ W`` and
    ``||ΔK W|| <= ||N X_j⁻¹ W|| / (1 - ||W⁻¹ ΔX X_j⁻¹ W||)`` when the
    denominator is positive (which also makes ``X(s)`` invertible).  Both
    matrices are affine in ``(1/s, s)`` and vanish at ``s_j``: on a half-cell,
    whose arc :func:`_arc_vertices` encloses, their norms (convex) are at most
    their largest at the three vertices.  No slope, ``λ_min(X)`` or product
    of norms enters, so an ill-conditioned ``X`` (the scheduled designs' has a
    condition number near 10⁴) or ``W`` costs only what it changes.  Returns
    ``(n-1, 2)``, ``W_j = Wa`` (left ends) and ``Wb`` (right ends).
    """
    X, Y = design.X_scaled, design.Y_scaled
    Xc = [np.asarray(X.c.get(k, np.zeros((5, 5))), dtype=float) for k in (-1, 0, 1)]
    Yc = [np.asarray(Y.c.get(k, np.zeros((1, 5))), dtype=float).reshape(1, 5) for k in (-1, 0, 1)]
    out = np.empty((sa.size, 2))
    for side, anchor, other, W in ((0, sa, sa + hs, Wa), (1, sb, sb - hs, Wb)):
        c = anchor[:, None, None]
        Xj = Xc[0][None] / c + Xc[1][None] + Xc[2][None] * c
        Yj = Yc[0][None] / c + Yc[1][None] + Yc[2][None] * c
        Xji = np.linalg.inv(Xj)
        Kj = Yj @ Xji  # (m, 1, 5), as LpvDesign.K computes it
        u, v = _arc_vertices(np.minimum(anchor, other), np.maximum(anchor, other))  # (m, 3)
        du = (u - 1.0 / anchor[:, None])[..., None, None]  # 0 at the anchor's own vertex
        dv = (v - anchor[:, None])[..., None, None]
        XjiW = (Xji @ W)[:, None]
        Wi = np.linalg.inv(W)[:, None]
        dX = Wi @ (du * Xc[0][None, None] + dv * Xc[2][None, None]) @ XjiW  # W⁻¹ ΔX X_j⁻¹ W at the vertices
        N = (du * (Yc[0][None, None] - Kj[:, None] @ Xc[0][None, None])
             + dv * (Yc[2][None, None] - Kj[:, None] @ Xc[2][None, None])) @ XjiW  # N X_j⁻¹ W
        ratio = _norms(dX).max(axis=1)
        top = np.linalg.norm(N, axis=(-2, -1)).max(axis=1)
        with np.errstate(divide="ignore"):
            out[:, side] = np.where(ratio < 1.0, top / np.maximum(1.0 - ratio, 1e-300), math.inf)
    return out


# ---------------------------------------------------------------------------------------------
# the certificate
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SampledCertificate:
    """A discrete-time Lyapunov certificate of the sampled servo loop, re-checkable with NumPy.

    It states: for every ``l ∈ [l_min, l_max]`` and ``l⁺ = l + Δ``, ``|Δ| ≤ ρ Ts``,

    ``A_d(l)ᵀ P(l⁺) A_d(l) - P(l) ≺ 0``  and  ``P(l) ≻ 0``,

    with ``A_d`` of :func:`sampled_loop_matrix` and ``P(l) = P0 + l P1`` (or
    ``Pm1 / l + P0 + l P1``, ``basis == RATIONAL_BASIS``) in physical units
    (``x_s`` in m, rad, m/s, rad/s, m s).  Then
    ``V_k = x_s,kᵀ P(l_k) x_s,k`` decreases along every sampled trajectory whose
    rope length stays in range and moves at most ``ρ Ts`` per sample, so the
    sampled loop is exponentially stable.  With ``P1 = 0`` (``basis == ("1",)``)
    the inequality does not involve ``l⁺``: the certificate then holds for any
    rate of the rope.

    Attributes
    ----------
    Ts : float
        Sampling period [s].
    rate_bound : float
        ``ρ`` [m/s].
    l_range : (float, float)
    basis : tuple of str
        ``("1",)`` (constant ``P``), ``("1", "l")`` or ``("1/l", "1", "l")``.
    P0, P1 : ndarray
        ``P(l) = P0 + l P1`` [P1 per m].
    Pm1 : ndarray
        The ``1/l`` term [m], zero unless the basis has ``"1/l"``.
    gain : ServoGain or LpvDesign
        The gain certified.
    crane : CraneParameters
        The plant.
    decay : float
        The decay rate ``α`` [1/s] imposed on the LMI grid:
        ``A_dᵀ P⁺ A_d ⪯ exp(-2α Ts) P`` there (a fraction of ``decay_optimum``).
    decay_optimum : float
        The largest ``α`` the LMI grid admits (bisection).
    condition : float
        ``t`` with ``I ⪯ P(l) ⪯ t I`` in the crane's units
        (:func:`~crane_control.hinf.crane_scaling`), minimised at ``decay``.
    condition_optimum : float
        Its optimum; ``condition ≤ (1 + backoff) condition_optimum``.
    backoff : float or None
    lmi_grid : ndarray
        The rope lengths the LMI was imposed on.
    solve_time : float
        Wall time of the solves [s].
    solver, status : str

    Notes
    -----
    **Why the LMI grid suffices, proved by** :meth:`check`.  ``P`` is affine
    in ``l``, so ``P(l + Δ) = P(l) + Δ P1`` and the matrix
    ``Q(l, Δ) = A_dᵀ P(l + Δ) A_d - P(l)`` is affine in ``Δ``: its largest
    eigenvalue is convex in ``Δ``, and ``Δ = ±ρ Ts`` cover ``|Δ| ≤ ρ Ts``
    (also near the ends, where ``l⁺`` is checked beyond the range: more than
    is needed).  ``λ_min(P(l))`` is concave in ``l``, so ``P ≻ 0`` at both ends
    gives it on the interval.  In ``l`` the check bounds the variation
    between grid points (all norms spectral, in the coordinates
    ``x = D x̃``, ``D = diag(P(l_mid))^{-1/2}``, a congruence that changes no
    sign).  On a cell of half-width ``h`` around a grid point ``l_j``:

    - the plant's ZOH ``G(l) = expm(M(l) Ts)`` with ``M = [[A_p, B_p], [0, 0]]
      = M0 + l M1 + M2/l`` varies by at most ``h Ts m' exp(Ts μ̄)``, from
      ``dG/dl = ∫₀^Ts expm(M(Ts-τ)) M' expm(Mτ) dτ`` and
      ``||expm(Mt)|| ≤ exp(μ(M) t)`` (``μ`` the logarithmic norm), with
      ``m' = ||M1|| + ||M2|| / l_a²`` bounding ``||dM/dl||`` and
      ``μ̄ = max_ends μ(M) + h m'`` bounding ``μ`` on the cell
      (``μ`` is 1-Lipschitz);
    - a scheduled ``K = Y X⁻¹`` varies by at most
      ``(ΔY + ||K_j|| ΔX) / (λ_min(X_j) - ΔX)``, ``ΔX, ΔY`` from the slopes
      of the Laurent polynomials ``X(s), Y(s)`` (a constant gain: 0);
    - these give ``e ≥ ||A_d(l) - A_d(l_j)||``, and ``q = h ||P1||`` bounds
      the change of ``P``.

    Writing ``E = A_d - I``, ``Q = EᵀPE + EᵀP + PE + Δ A_dᵀ P1 A_d``, so with
    ``ε_j = ||E_j||``, ``p_j = ||P(l_j)||``, ``π = ||P1||``, Weyl's
    inequality ``λ_max(Q) ≤ λ_max(Q_j) + ||Q - Q_j||`` gives on the cell::

        λ_max(Q(l, Δ)) ≤ λ_max(Q(l_j, Δ)) + (ε_j+e)²(p_j+q) - ε_j² p_j
                         + 2[(ε_j+e)(p_j+q) - ε_j p_j] + |Δ| π [(1+ε_j+e)² - (1+ε_j)²],

    every term of which is of order ``Ts h`` (``E`` and ``Δ`` are of order
    ``Ts``), so the grid needed does not shrink with ``Ts``.  The check
    requires this bound (plus a round-off allowance of ``1e-12`` of the
    terms' size) to be negative on every cell for ``Δ = ±ρ Ts``, bisecting
    the cells where it is not yet.  The evaluation is NumPy/SciPy floating
    point (``expm``, ``eigvalsh``), not interval arithmetic.

    **A rational P** (``Pm1 / l + P0 + l P1``).  ``P(l⁺)`` is affine in
    ``(1/l⁺, l⁺)``, and on ``[l, l + ρTs]`` (and ``[l - ρTs, l]``) that arc lies
    in the triangle of its ends and of its end tangents' intersection
    (:func:`_arc_vertices`; ``1/l`` is convex): the matrix's ``λ_max`` over
    each side is at most its largest at the three vertices, exactly, not
    from a Lipschitz bound.  ``P ≻ 0`` likewise at the lengths and at the
    vertex enclosing each cell.  On a half-cell, with ``A = A_j + ΔA``,

        Q = [A_jᵀP(l)A_j - P(l)] + A_jᵀ[P(l_j+Δ) - P(l_j)]A_j + r A_jᵀ Pm1 A_j
            + ΔAᵀP⁺A_j + A_jᵀP⁺ΔA + ΔAᵀP⁺ΔA,

    ``r = (1/(l+Δ) - 1/l) - (1/(l_j+Δ) - 1/l_j)``: the first two terms are
    affine in ``(1/l, l)`` and in ``(1/(l_j+Δ), l_j+Δ)``, bounded at the
    nine pairs of vertices of the two triangles; ``|r| ≤ h ρTs (2 l_hi + ρTs)
    / (l_lo² (l_lo - ρTs)²)``; the last three at most ``p (2e ||Ã_j|| + e²)``,
    ``p`` bounding ``||P̃(l⁺)||``.  For a scheduled gain whose ``X, Y`` are
    affine in ``(1/l, l)`` the gain's change is bounded without products of
    norms (:func:`_gain_variation_enclosed`): ``ΔK X(l) = Y(l) - K_j X(l)``
    gives ``||ΔK W|| ≤ max ||N X_j⁻¹ W|| / (1 - max ||W⁻¹ ΔX X_j⁻¹ W||)``
    at the vertices, ``W = diag(1/state) T_j``, and it enters ``e`` as the
    rank-one ``Γ_j ΔK``, whose norm is the product of its factors' exactly.

    Examples
    --------
    >>> import crane_control as cc
    >>> check = cc.certify_sampled(cc.design_hinf(grid=False), 0.01)
    >>> check.passed, type(check.certificate).__name__
    (True, 'SampledCertificate')
    >>> certificate = check.certificate
    >>> certificate.Ts, certificate.rate_bound, certificate.basis
    (0.01, 0.4, ('1', 'l'))
    >>> [part.passed for part in certificate.check().parts]       # re-checked with NumPy, no solver
    [True, True, True, True]
    """

    Ts: float
    rate_bound: float
    l_range: tuple[float, float]
    basis: tuple[str, ...]
    P0: np.ndarray
    P1: np.ndarray
    gain: Any
    crane: CraneParameters
    decay: float = math.nan
    decay_optimum: float = math.nan
    condition: float = math.nan
    condition_optimum: float = math.nan
    backoff: float | None = None
    lmi_grid: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    solve_time: float = 0.0
    solver: str = ""
    status: str = ""
    Pm1: np.ndarray = field(default_factory=lambda: np.zeros((5, 5)), repr=False)

    # -- the matrices ------------------------------------------------------------------------

    @property
    def rate_independent(self) -> bool:
        """``P`` is constant: the certificate holds for any rate of the rope."""
        return not np.any(self.P1) and not np.any(self.Pm1)

    @property
    def step_bound(self) -> float:
        """``ρ Ts`` [m]: the largest change of the rope length in one sample."""
        return self.rate_bound * self.Ts

    @property
    def rational(self) -> bool:
        """``P(l) = Pm1 / l + P0 + l P1`` (``basis == ("1/l", "1", "l")``), whose check encloses ``(1/l, l)``."""
        return self.basis == RATIONAL_BASIS

    def P(self, l: float) -> np.ndarray:
        """``P(l) = Pm1 / l + P0 + l P1`` (physical units; ``Pm1 = 0`` unless the basis has ``1/l``)."""
        if not self.rational:
            return self.P0 + float(l) * self.P1
        return self.Pm1 / float(l) + self.P0 + float(l) * self.P1

    def _P_stack(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``Pm1 u + P0 + P1 v`` for each pair: ``P(l)`` at ``(u, v) = (1/l, l)``, or at a vertex enclosing them."""
        return sym(self.Pm1[None] * u[:, None, None] + self.P0[None] + self.P1[None] * v[:, None, None])

    @property
    def tracked(self) -> str:
        """The position the servo integrator tracks (the gain's ``tracked``): its row of ``A_d``."""
        return _tracked(self.gain)

    def _kind(self) -> str:
        return "scheduled" if isinstance(self.gain, LpvDesign) else "constant"

    def K(self, l: float) -> np.ndarray:
        """The gain at ``l`` (1x5, ``u_k = K(l_k) x_s,k``)."""
        return _gains(self._kind(), self.gain, np.array([float(l)]))[0]

    def A_d(self, l: float) -> np.ndarray:
        """The sampled loop matrix at ``l`` (:func:`sampled_loop_matrix`)."""
        ls = np.array([float(l)])
        terms = servo_affine_terms(self.crane, self.tracked)
        return _loop_stack(terms, _gains(self._kind(), self.gain, ls), ls, self.Ts)[0][0]

    def matrix(self, l: float, l_next: float) -> np.ndarray:
        """``A_d(l)ᵀ P(l_next) A_d(l) - P(l)`` (physical units)."""
        A = self.A_d(l)
        return sym(A.T @ self.P(l_next) @ A - self.P(l))

    # -- the check -----------------------------------------------------------------------------

    def _units(self) -> tuple[np.ndarray, float]:
        """Diagonal units ``(state, input)`` of the crane (:func:`~crane_control.hinf.crane_scaling`'s)."""
        lo, hi = self.l_range
        L = math.sqrt(lo * hi)
        tau = math.sqrt(L / self.crane.g)
        return np.array([L, 1.0, L / tau, 1.0 / tau, L * tau]), self.crane.m_j * self.crane.g / self.crane.k_tj

    def _points(self, ls: np.ndarray) -> dict[str, np.ndarray]:
        """What the check needs at each length, matrices in the coordinates ``x = T_j x̃``, ``T_j = P(l_j)^-1/2``."""
        terms = servo_affine_terms(self.crane, self.tracked)
        K = _gains(self._kind(), self.gain, ls)
        A, G = _loop_stack(terms, K, ls, self.Ts)
        if self.rational:
            P = self._P_stack(1.0 / ls, ls)
        else:
            P = sym(self.P0[None] + ls[:, None, None] * self.P1[None])
        state, su = self._units()
        w, V = np.linalg.eigh(P)

        def crane_units(M):
            return M * state[None, :, None] * state[None, None, :]

        out = {"l": ls, "rho": np.abs(np.linalg.eigvals(A)).max(axis=1),
               "pmin": np.linalg.eigvalsh(crane_units(P))[:, 0]}
        if self.rational:  # not affine in l: P ≻ 0 between the points too, at the vertex enclosing each cell's arc
            u, v = _arc_vertices(ls[:-1], ls[1:])
            inner = np.linalg.eigvalsh(crane_units(self._P_stack(u[:, 2], v[:, 2])))[:, 0]
            out["pmin"][:-1] = np.minimum(out["pmin"][:-1], inner)
            out["pmin"][1:] = np.minimum(out["pmin"][1:], inner)
        n = ls.size
        if not np.all(w > 0):  # P is not positive definite: only the parts that need no square root
            out["qmax"] = np.full((n, 2), np.nan)
            return out
        T = (V / np.sqrt(w)[:, None, :]) @ np.swapaxes(V, -1, -2)  # P^{-1/2}
        Ti = (V * np.sqrt(w)[:, None, :]) @ np.swapaxes(V, -1, -2)  # P^{1/2}
        At = Ti @ A @ T
        P1t = sym(T @ self.P1[None] @ T)
        delta = self.step_bound
        AtT = np.swapaxes(At, -1, -2)
        base = AtT @ At - np.eye(5)
        if self.rational:
            out.update(self._rational_points(ls, T, At, P1t, base))
        else:
            drift = AtT @ P1t @ At
            E = At - np.eye(5)
            ET = np.swapaxes(E, -1, -2)
            R = sym(ET @ P1t @ E + ET @ P1t + P1t @ E)  # d/dl of E^T P E + E^T P + P E with E held
            out["Q"] = np.stack([sym(base - delta * drift), sym(base + delta * drift)], axis=1)  # (n, 2, 5, 5)
            out["R"] = R
            out["qmax"] = np.linalg.eigvalsh(out["Q"])[..., -1]
        # the factors of the variation bound (class Notes), with D_M = diag(state[:4], s_u) on (x_p, u)
        DM = np.concatenate([state[:4], [su]])
        Xi = np.zeros((n, 5, 5))  # x_s -> (x_p, u)
        Xi[:, :4, :4] = np.eye(4)
        Xi[:, 4, :] = K[:, 0, :]
        Mt = _hold_generator(terms, ls) * (1.0 / DM)[None, :, None] * DM[None, None, :]
        out.update({
            "enorm": _norms(At - np.eye(5)), "p1norm": _norms(P1t), "anorm": _norms(At),
            "mu": _log_norms(Mt),
            "alpha": _norms(Ti[:, :, :4] * state[None, None, :4]),  # ||T⁻¹ Π D_p||
            "xi": _norms((1.0 / DM)[None, :, None] * Xi @ T),  # ||D_M⁻¹ Ξ T||
            "gamma": _norms(Ti[:, :, :4] @ G[:, :4, :] * DM[None, None, :]),  # ||T⁻¹ Π G_top D_M||
            "t5": np.linalg.norm(Ti[:, :, 4], axis=1),  # ||T⁻¹ e5||
            "t2": np.linalg.norm(T[:, 1, :], axis=1),  # ||e2ᵀ T||
        })
        # the gain's change enters as the rank-one Γ_j ΔK: ||T⁻¹ Γ_j ΔK T|| = ||T⁻¹ Γ_j|| ||ΔK T|| exactly
        out["gamma_u"] = np.linalg.norm(Ti[:, :, :4] @ G[:, :4, 4:5], axis=(1, 2)) * su
        if self._kind() == "scheduled":
            sc = self.gain.scaling
            out["W"] = (1.0 / sc.state)[None, :, None] * T  # ΔK_phys T = s_u,d ΔK̃ W
            out["tK"] = _norms(out["W"])  # ||diag(1/state_d) T||
        if self.rational:
            out["qsize"] = out["anorm"] ** 2 * (1.0 + delta * (out["p1norm"] + out["pm1norm"] / ls**2)) + 1.0
        else:
            out["qsize"] = out["anorm"] ** 2 * (1.0 + delta * out["p1norm"]) + 1.0
        return out

    def _rational_points(self, ls, T, At, P1t, base) -> dict[str, np.ndarray]:
        """The grid-point matrices of a rational ``P``: ``T_j Q(l_j, l⁺) T_j`` at the vertices enclosing ``l⁺``.

        For each side of ``l⁺ - l_j`` (``[-ρTs, 0]`` and ``[0, ρTs]``) the
        arc ``(1/l⁺, l⁺)`` lies in a triangle (:func:`_arc_vertices`), and the
        matrix is affine in ``(1/l⁺, l⁺)``: its ``λ_max`` over the side is at
        most the largest at the three vertices, one of which is ``l⁺ = l_j``.
        """
        delta = self.step_bound
        Pm1t = sym(T @ self.Pm1[None] @ T)
        AtT = np.swapaxes(At, -1, -2)
        Qv = []
        for a, b in ((ls - delta, ls), (ls, ls + delta)):
            u, v = _arc_vertices(a, b)  # (n, 3)
            # P~(l⁺) - I = T_j (P(l⁺) - P(l_j)) T_j, exactly 0 at the vertex l⁺ = l_j
            D = ((u - 1.0 / ls[:, None])[..., None, None] * Pm1t[:, None]
                 + (v - ls[:, None])[..., None, None] * P1t[:, None])
            Qv.append(sym(base[:, None] + AtT[:, None] @ D @ At[:, None]))
        Qv = np.stack(Qv, axis=1)  # (n, side, vertex, 5, 5)
        return {"Qv": Qv, "qmax": np.linalg.eigvalsh(Qv)[..., -1].max(axis=-1), "Pm1t": Pm1t, "P1t": P1t,
                "At": At, "pm1norm": _norms(Pm1t), "apa": _norms(AtT @ Pm1t @ At)}

    def _cell_bounds(self, pts: dict[str, np.ndarray]) -> np.ndarray:
        """Upper bounds of ``λ_max(T_j Q(l, ±ρTs) T_j)`` on each cell between consecutive lengths, ``(n-1, 2)``."""
        terms = servo_affine_terms(self.crane, self.tracked)
        ls = pts["l"]
        a, b = ls[:-1], ls[1:]
        h = 0.5 * (b - a)  # each end covers its half of the cell
        state, su = self._units()
        DM = np.concatenate([state[:4], [su]])

        def scaled(M):
            return M * (1.0 / DM)[:, None] * DM[None, :]

        M1 = np.zeros((5, 5))
        M2 = np.zeros((5, 5))
        M1[:4, :4], M2[:4, :4], M2[:4, 4] = terms.A1[:4, :4], terms.A2[:4, :4], terms.b2[:4, 0]
        slope = float(np.linalg.norm(scaled(M1), 2)) + float(np.linalg.norm(scaled(M2), 2)) / a**2  # >= ||dM̃/dl||
        mu_bar = np.maximum(pts["mu"][:-1], pts["mu"][1:]) + h * slope  # μ is 1-Lipschitz in the matrix
        g = h * self.Ts * slope * np.exp(self.Ts * mu_bar)  # >= ||D_M⁻¹ (G(l) - G(l_j)) D_M||
        dK = self._gain_variation(a, b, h, pts)  # >= ||D_M⁻¹ ΔΞ T_j|| = ||(K(l) - K(l_j)) T_j|| / s_u
        delta = self.step_bound
        row = self.Ts * abs(float(terms.A1[4, 1]))  # the integrator row Ts (-1, l, 0, 0) moves in its l-entry
        bounds = None
        for side, j in ((0, slice(0, -1)), (1, slice(1, None))):
            kk = 0.0 if dK is None else dK[:, side]
            e = (pts["alpha"][j] * g * (pts["xi"][j] + kk) + pts["gamma_u"][j] * kk
                 + pts["t5"][j] * row * h * pts["t2"][j])
            if self.rational:
                worst = self._rational_cell(pts, side, j, a, b, h, e)
                bounds = worst if bounds is None else np.maximum(bounds, worst)
                continue
            en, p1 = pts["enorm"][j], pts["p1norm"][j]
            # P is affine: the change of P over the half-cell, with E held, is exact and convex in the offset
            sign = 1.0 if side == 0 else -1.0
            moved = np.linalg.eigvalsh(pts["Q"][j] + sign * h[:, None, None, None] * pts["R"][j][:, None])[..., -1]
            exact = np.maximum(pts["qmax"][j], moved)
            pn = 1.0 + h * p1  # >= ||T_j P(l) T_j||
            var = pn * ((en + e) ** 2 - en**2) + 2.0 * pn * e + delta * p1 * ((1.0 + en + e) ** 2 - (1.0 + en) ** 2)
            worst = exact + var[:, None] + ROUNDOFF * pts["qsize"][j][:, None]
            bounds = worst if bounds is None else np.maximum(bounds, worst)
        return bounds

    def _rational_cell(self, pts, side: int, j: slice, a, b, h, e) -> np.ndarray:
        """The bound of ``λ_max(T_j Q(l, l + Δ) T_j)`` on the half-cells of one end, ``(cells, 2)`` (Δ < 0, Δ > 0).

        With ``A(l) = A_j + ΔA`` (``||ΔÃ|| <= e``), ``Q = H + [ΔAᵀP⁺A_j + A_jᵀP⁺ΔA + ΔAᵀP⁺ΔA]`` and
        ``H = [A_jᵀ P(l) A_j - P(l)] + A_jᵀ [P(l_j + Δ) - P(l_j)] A_j + r A_jᵀ Pm1 A_j``, where
        ``r = (1/(l+Δ) - 1/l) - (1/(l_j+Δ) - 1/l_j)``.  The first two terms are affine in
        ``(1/l, l)`` and in ``(1/(l_j+Δ), l_j+Δ)``: over the product of the triangles enclosing
        both arcs, ``λ_max`` is at most its largest at the nine pairs of vertices.  ``|r|`` is at
        most ``h δ (2 l_hi + δ) / (l_lo² (l_lo - δ)²)`` (the mean value theorem twice), and the
        bracket at most ``p (2 e ||Ã_j|| + e²)`` with ``p >= ||T_j P(l⁺) T_j||``.
        """
        ls = pts["l"]
        anchor = ls[j]
        lo_c, hi_c = (anchor, anchor + h) if side == 0 else (anchor - h, anchor)
        u, v = _arc_vertices(lo_c, hi_c)  # (cells, 3): the vertex 0 or 1 is the anchor itself
        Pm1t, P1t, At = pts["Pm1t"][j], pts["P1t"][j], pts["At"][j]
        D = ((u - 1.0 / anchor[:, None])[..., None, None] * Pm1t[:, None]
             + (v - anchor[:, None])[..., None, None] * P1t[:, None])  # T_j (P(l) - P(l_j)) T_j at the vertices
        AtT = np.swapaxes(At, -1, -2)
        dF = AtT[:, None] @ D @ At[:, None] - D  # (cells, 3, 5, 5): the change of A_jᵀ P A_j - P with A held
        exact = np.empty((anchor.size, 2))
        for k in range(2):  # the sides of Δ, each over its 3 x 3 vertex pairs
            H = sym(pts["Qv"][j][:, k][:, :, None] + dF[:, None, :])
            exact[:, k] = np.linalg.eigvalsh(H)[..., -1].max(axis=(-1, -2))
        delta = self.step_bound
        r = h * delta * (2.0 * hi_c + delta) / (lo_c**2 * (lo_c - delta) ** 2)
        reach = h + delta  # l⁺ is within h + δ of the anchor
        p = 1.0 + pts["pm1norm"][j] * reach / (anchor * (anchor - reach)) + pts["p1norm"][j] * reach
        var = r * pts["apa"][j] + p * (2.0 * e * pts["anorm"][j] + e**2)
        return exact + var[:, None] + ROUNDOFF * pts["qsize"][j][:, None]

    def _gain_variation(self, a, b, h, pts) -> np.ndarray | None:
        """Bounds of ``||(K(l) - K(l_j)) T_j|| / s_u`` on each half-cell, per end, ``(n-1, 2)``; None: constant."""
        if self._kind() == "constant":
            return None
        design = self.gain
        L = design.length_unit
        ratio = design.scaling.input / self._units()[1]
        if set(design.X_scaled.c) | set(design.Y_scaled.c) <= {-1, 0, 1}:
            W = pts["W"]
            return ratio * _gain_variation_enclosed(design, a / L, b / L, h / L, W[:-1], W[1:])
        out = np.empty((a.size, 2))
        for i in range(a.size):
            sa, sb, hs = a[i] / L, b[i] / L, h[i] / L
            dX = hs * _laurent_slope(design.X_scaled, sa, sb)
            dY = hs * _laurent_slope(design.Y_scaled, sa, sb)
            for side, s in ((0, sa), (1, sb)):
                X = sym(np.asarray(design.X_scaled(s), dtype=float))
                Y = np.asarray(design.Y_scaled(s), dtype=float)
                Kt = np.linalg.solve(X.T, Y.T).T
                room = float(np.linalg.eigvalsh(X)[0]) - dX  # K - K_j = (ΔY - K_j ΔX) X(l)⁻¹
                out[i, side] = (dY + float(np.linalg.norm(Kt, 2)) * dX) / room if room > 0 else math.inf
        return ratio * out * np.stack([pts["tK"][:-1], pts["tK"][1:]], axis=1)  # ||ΔK̃ W|| <= ||ΔK̃|| ||W||

    def check(self, n: int = DEFAULT_CHECK_GRID, *, refine: int = DEFAULT_REFINE) -> Check:
        """Re-check the certificate with NumPy on the whole interval (no solver).

        Parameters
        ----------
        n : int
            Rope lengths of the first grid (uniform in ``1/l``, ends included, >= 2).
        refine : int
            Rounds in which the cells whose bound is not yet negative (while
            both ends are) are bisected (at most :data:`MAX_CHECK_POINTS` points).

        Returns
        -------
        Check
            Parts: the frozen sampled loops Schur stable (worst: the largest
            spectral radius, which must be < 1 for any certificate to exist),
            ``P(l) ≻ 0`` (worst: ``λ_min(P̃)``), the matrix ``Q(l, ±ρTs)``
            negative definite at the grid's lengths (worst: ``λ_max(Q̃)``) and
            its bound on every cell between them (class Notes) negative;
            values in the check's coordinates ``x = D x̃``.
        """
        n = int(n)
        if n < 2:
            raise ValueError(f"n = {n} is invalid: the grid needs at least 2 points")
        refine = int(refine)
        if refine < 0:
            raise ValueError(f"refine = {refine} is invalid: give a number of rounds >= 0")
        if self.rational and 4.0 * self.step_bound >= self.l_range[0]:
            raise ValueError(f"rho Ts = {self.step_bound:g} m is invalid for a P(l) with 1/l: the check needs the "
                             f"rope's step per sample below a quarter of l_min = {self.l_range[0]:g} m")
        ls = _lengths(*self.l_range, n)
        for round_ in range(refine + 1):
            pts = self._points(ls)
            if np.any(np.isnan(pts["qmax"])):
                cells = np.full((ls.size - 1, 2), np.nan)
                break
            cells = self._cell_bounds(pts)
            ends_ok = (pts["qmax"][:-1].max(axis=1) < 0) & (pts["qmax"][1:].max(axis=1) < 0)
            split = (cells.max(axis=1) >= 0) & ends_ok
            if round_ == refine or not np.any(split) or ls.size + int(split.sum()) > MAX_CHECK_POINTS:
                break
            ls = np.sort(np.concatenate([ls, 0.5 * (ls[:-1][split] + ls[1:][split])]))
        delta = self.step_bound
        steps = np.array([-delta, delta])
        point_grid = np.column_stack([np.repeat(ls, 2), np.tile(steps, ls.size)])
        cell_grid = np.column_stack([np.repeat(ls[:-1], 2), np.repeat(ls[1:], 2), np.tile(steps, ls.size - 1)])
        parts = (
            Check.on_grid("frozen sampled loops Schur stable: spectral radius of A_d(l) < 1", pts["rho"], ls,
                          upper=1.0, certificate=self),
            Check.on_grid("P(l) ≻ 0: λ_min(S P S) > 0 in the crane's units S "
                          + ("(at each length and the vertices enclosing (1/l, l) on its cells)" if self.rational
                             else "(affine in l: the ends decide)"),
                          pts["pmin"], ls, lower=0.0, certificate=self),
            Check.on_grid("A_d(l)^T P(l + Δ) A_d(l) - P(l) < 0 at the grid's lengths, "
                          + ("Δ in [-ρTs, 0] and [0, ρTs] (vertices enclosing (1/l+, l+))" if self.rational
                             else "Δ = ±ρTs") + ": λ_max(T Q T) < 0, T = P(l)^-1/2",
                          pts["qmax"].ravel(), point_grid, upper=0.0, names=("l", "l_next - l"), certificate=self),
            Check.on_grid("... on every cell between them (Weyl bound, class Notes): "
                          "bound of λ_max(T_j Q T_j) < 0",
                          cells.ravel(), cell_grid, upper=0.0, names=("l_from", "l_to", "l_next - l"),
                          certificate=self),
        )
        rate = ("any rate of the rope (constant P)" if self.rate_independent
                else f"|l_(k+1) - l_k| <= {self.rate_bound:g} m/s * Ts")
        return Check.all_of(f"sampled-data Lyapunov certificate: V_k = x_k^T P(l_k) x_k decreases along x_(k+1) = "
                            f"A_d(l_k) x_k (ZOH, Ts = {self.Ts:g} s) for l in [{self.l_range[0]:g}, "
                            f"{self.l_range[1]:g}] m, {rate}", parts, certificate=self)

    # -- display -------------------------------------------------------------------------------

    def summary(self) -> str:
        """Plain-text summary."""
        form = {("1",): "constant P (valid for any rate)", ("1", "l"): "P(l) = P0 + l P1",
                RATIONAL_BASIS: "P(l) = Pm1 / l + P0 + l P1"}[self.basis]
        return (f"SampledCertificate: Ts = {self.Ts:g} s, l in [{self.l_range[0]:g}, {self.l_range[1]:g}] m, "
                f"|l_dot| <= {self.rate_bound:g} m/s\n"
                f"  {form}, LMI on {self.lmi_grid.size} lengths: decay {self.decay:.4g} 1/s (of at most "
                f"{self.decay_optimum:.4g}), condition {self.condition:.4g}"
                + (f" (optimum {self.condition_optimum:.4g}, backed off by delta = {self.backoff:g})"
                   if self.backoff is not None else "") + "\n"
                + f"  solver {self.solver} ({self.status}), {self.solve_time:.3f} s")

    def __str__(self) -> str:
        return self.summary()

    def _repr_html_(self) -> str:
        return "<pre>" + html.escape(self.summary()) + "</pre>"


# ---------------------------------------------------------------------------------------------
# the LMI
# ---------------------------------------------------------------------------------------------


def _check_basis(basis) -> tuple[str, ...]:
    if isinstance(basis, str):
        basis = (basis,)
    try:
        names = tuple(str(b).replace(" ", "") for b in basis)
    except TypeError:
        raise TypeError(f"basis must be one of {list(LYAPUNOV_BASES)}, got {basis!r}") from None
    names = tuple(sorted(set(names), key=RATIONAL_BASIS.index)) if set(names) <= set(RATIONAL_BASIS) else names
    if names not in LYAPUNOV_BASES:
        raise ValueError(f"basis = {basis!r} is invalid: give ('1',) (a constant P, valid for any rate), "
                         "('1', 'l') (P affine in l, rate bounded) or ('1/l', '1', 'l') (P(l) = Pm1/l + P0 + l P1, "
                         "rate bounded, the form of a scheduled gain's X(l)^-1)")
    return names


def _check_range(design, kind: str, l_range) -> tuple[float, float]:
    own = getattr(design, "l_range", None)
    if l_range is None:
        return check_l_range(own if own is not None else (0.1, 0.7))
    lo, hi = check_l_range(l_range)
    if own is not None:
        dlo, dhi = (float(v) for v in own)
        if lo < dlo * (1 - 1e-12) or hi > dhi * (1 + 1e-12):
            why = "the scheduled gain is held there" if kind == "scheduled" else "the design proves nothing there"
            raise ValueError(f"l_range = {(lo, hi)!r} is invalid: it must lie inside the design's rope-length range "
                             f"{(dlo, dhi)!r} ({why})")
    return lo, hi


@dataclass
class _Problem:
    """What :func:`certify_sampled` solves: the loop matrices on the LMI grid, in the crane's units."""

    terms: Any
    kind: str
    gain: Any
    crane: CraneParameters
    Ts: float
    rho: float
    lo: float
    hi: float
    basis: tuple[str, ...]
    margin: float
    S: np.ndarray  # x = S x̃
    L: float  # P(l) = P0~ + (l / L) P1~ in the scaled units
    loops: dict = field(default_factory=dict)  # the scaled A_d on each LMI grid

    def build(self, ls: np.ndarray, decay: float):
        """The LMIs on the lengths ``ls`` for the decay rate ``decay`` [1/s]; the objective is ``P``'s condition."""
        key = tuple(ls)
        if key not in self.loops:  # the bisection on the decay rate solves on the same grid
            A = _loop_stack(self.terms, _gains(self.kind, self.gain, ls), ls, self.Ts)[0]
            self.loops[key] = A * (1.0 / self.S)[None, :, None] * self.S[None, None, :]
        At = self.loops[key]
        if self.basis == RATIONAL_BASIS:
            return self._build_rational(ls, At, decay)
        affine = self.basis == ("1", "l")
        steps = (-self.rho * self.Ts / self.L, self.rho * self.Ts / self.L) if affine else (0.0,)
        lam = math.exp(-2.0 * decay * self.Ts)

        def described(space):
            t = space.scalar()
            P0 = space.symmetric(5)
            P1 = space.symmetric(5) if affine else None

            def P(s):
                return P0 if P1 is None else P0 + s * P1

            for end in (self.lo / self.L, self.hi / self.L):
                # P affine in l: I ⪯ P ⪯ t I at the ends holds on the interval
                space.psd(P(end), 1.0)
                space.psd(t * np.eye(5) - P(end))
            for j, l in enumerate(ls):
                Aj = At[j]
                s = l / self.L
                for step in steps:
                    space.psd(sym(lam * P(s) - Aj.T @ P(s + step) @ Aj), self.margin)
            return t, (t, P0, P1)

        return described

    def _build_rational(self, ls: np.ndarray, At: np.ndarray, decay: float):
        """The LMIs of ``P(s) = Pm1 / s + P0 + s P1`` (``s = l / L``), exact in ``l⁺`` by enclosing ``(1/s⁺, s⁺)``.

        At each length the two sides ``s⁺ - s_j`` in ``[-d, 0]`` and ``[0, d]``
        (``d = ρ Ts / L``) are covered by the vertices of their triangles
        (:func:`_arc_vertices`): the LMI is affine in ``(1/s⁺, s⁺)``, so it then
        holds for every ``l⁺``.  ``I ⪯ P ⪯ t I`` at the lengths and at the
        vertex enclosing each cell's arc holds between them too.
        """
        s_grid = np.asarray(ls, dtype=float) / self.L
        d = self.rho * self.Ts / self.L
        lam = math.exp(-2.0 * decay * self.Ts)
        lower = _arc_vertices(s_grid - d, s_grid)
        upper = _arc_vertices(s_grid, s_grid + d)
        between = _arc_vertices(s_grid[:-1], s_grid[1:])

        def described(space):
            t = space.scalar()
            Pm1, P0, P1 = space.symmetric(5), space.symmetric(5), space.symmetric(5)

            def P(u, v):
                return Pm1 * float(u) + P0 + P1 * float(v)

            bounded = [(1.0 / s, s) for s in s_grid] + list(zip(between[0][:, 2], between[1][:, 2], strict=True))
            for u, v in bounded:
                space.psd(P(u, v), 1.0)
                space.psd(t * np.eye(5) - P(u, v))
            for j, s in enumerate(s_grid):
                Aj = At[j]
                here = P(1.0 / s, s)
                # the vertex l⁺ = l_j is common to both sides: 5 LMIs per length
                vertices = [(1.0 / s, s)] + [(side[0][j, k], side[1][j, k])
                                             for side, ks in ((lower, (0, 2)), (upper, (1, 2))) for k in ks]
                for u, v in vertices:
                    space.psd(sym(lam * here - Aj.T @ P(u, v) @ Aj), self.margin)
            return t, (t, Pm1, P0, P1)

        return described

    def certificate(self, value, variables, ls, **info) -> SampledCertificate:
        if len(variables) == 4:
            t, Pm1, P0, P1 = variables
        else:
            (t, P0, P1), Pm1 = variables, None
        Si = 1.0 / self.S

        def physical(M):
            return sym(Si[:, None] * np.asarray(value(M), dtype=float) * Si[None, :])

        P0p = physical(P0)
        P1p = np.zeros((5, 5)) if P1 is None else physical(P1) / self.L
        extra = {} if Pm1 is None else {"Pm1": physical(Pm1) * self.L}  # Pm1~ / s = (L Pm1~) / l
        return SampledCertificate(Ts=self.Ts, rate_bound=self.rho, l_range=(self.lo, self.hi), basis=self.basis,
                                  P0=P0p, P1=P1p, gain=self.gain, crane=self.crane,
                                  condition=float(np.asarray(value(t)).reshape(-1)[0]), lmi_grid=np.array(ls),
                                  **extra, **info)


def certify_sampled(
    design,
    Ts: float,
    *,
    l_range: tuple[float, float] | None = None,
    rate_bound: float | None = None,
    crane: CraneParameters | None = None,
    basis: Sequence[str] = ("1", "l"),
    n_lmi: int = DEFAULT_LMI_GRID,
    check: int = DEFAULT_CHECK_GRID,
    solver: str | None = None,
    backend: str = "auto",
    decay_fraction: float = DEFAULT_DECAY_FRACTION,
    margin: float = DEFAULT_MARGIN,
    backoff: float | None = DEFAULT_BACKOFF,
) -> Check:
    """Certify the servo loop sampled at ``Ts`` with a discrete-time Lyapunov function ``P(l)``.

    Parameters
    ----------
    design : HinfDesign, ServoGain or LpvDesign
        The gain the controller applies, ``u_k = K(l_k) x_s,k`` (constant or
        scheduled).  A bare array is refused (its sign convention is ambiguous).
    Ts : float
        Sampling period [s], > 0.
    l_range : (float, float), optional
        Rope lengths [m] to certify (default the design's; it must lie in the design's range).
    rate_bound : float, optional
        ``ρ`` [m/s], ``|l_k+1 - l_k| ≤ ρ Ts``: an LpvDesign's own bound, else
        :func:`~crane_control.lpv.default_rate_bound` (0.42 m/s for the
        laboratory crane: the paper scenario's peak hoisting rate and a 5 % margin).
    crane : CraneParameters, optional
        The plant (default the design's).
    basis : ("1", "l"), ("1",) or ("1/l", "1", "l")
        ``P(l) = P0 + l P1`` (default), a constant ``P``, which holds for
        any rate, or ``P(l) = Pm1 / l + P0 + l P1`` (:data:`RATIONAL_BASIS`),
        the form of a scheduled gain's continuous ``X(l)⁻¹``: the default
        scheduled ``LpvDesign`` admits no affine ``P`` even at 1 ms, and this
        one at 1 ms (``docs/implementation.md``).  It needs ``ρ Ts < l_min / 4``.
    n_lmi : int
        Rope lengths of the first LMI grid (uniform in ``1/l``); where the
        interval check fails, its worst lengths are added and the LMI solved
        again (up to 4 times).
    check : int
        First grid of the NumPy re-check (:meth:`SampledCertificate.check`).
    solver, backend
        As in :func:`~crane_control.certify_lpv` (:func:`~crane_control.lmi.solve_lmi`).
    margin : float
        Strictness in the crane's units: ``ε ≥ margin``, ``P ⪰ margin I``.
    backoff : float or None
        Relative back-off δ of the LMI's margin ``ε`` (``ε ≥ (1 - δ) ε*``):
        an interior certificate; None keeps the optimum.

    Returns
    -------
    Check
        The NumPy re-check (:meth:`SampledCertificate.check`), whose
        ``.certificate`` is the :class:`SampledCertificate`.  When a frozen
        sampled loop is not Schur stable (a spectral radius >= 1 on the check
        grid) no certificate can exist, and the returned check has failed,
        saying where (``.certificate`` None): a frozen rope length is a
        rope trajectory every rate bound allows.

    Raises
    ------
    ValueError
        For ``Ts <= 0``, a rope range outside the design's, a bad basis, rate or grid.
    TypeError
        For a design that is not an HinfDesign, ServoGain or LpvDesign.
    LMIInfeasibleError
        Every frozen loop is stable but no ``P`` of this form exists
        (a certificate of another form, or none, may; for a scheduled gain
        and an affine ``P`` the message names the rational basis).
    LMIError
        The solver failed, or no solution passes the interval re-check.

    Notes
    -----
    The LMI, in the crane's units (:func:`~crane_control.hinf.crane_scaling`),
    at each length ``l_j`` of the LMI grid and ``Δ = ±ρ Ts``:
    ``A_d(l_j)ᵀ P(l_j + Δ) A_d(l_j) - P(l_j) ⪯ -ε I``, with ``margin I ⪯ P ⪯ I``
    at both ends (so on the interval, ``P`` being affine), maximising ``ε``.
    It is linear in ``(P0, P1, ε)``.  With the rational basis the two sides
    ``l⁺ - l_j ∈ [-ρTs, 0]`` and ``[0, ρTs]`` are imposed at the vertices of
    triangles enclosing ``(1/l⁺, l⁺)`` (5 LMIs per length, exact in ``l⁺``) and
    ``I ⪯ P ⪯ t I`` at the lengths and the vertices between them (exact on the
    interval).  Its solution is proved on the whole
    interval by :meth:`SampledCertificate.check` (Weyl's inequality with
    bounds on ``dA_d/dl`` from the matrix exponential; see the class Notes
    and ``docs/implementation.md``).

    Examples
    --------
    The paper's H∞ gain sampled at 100 Hz (the check proves the interval, not the grid):

    >>> import crane_control as cc
    >>> design = cc.design_hinf(grid=False)
    >>> check = cc.certify_sampled(design, 0.01)
    >>> check.passed, check.parts[0].worst < 1
    (True, True)

    The scheduled design needs ``P(l) = Pm1 / l + P0 + l P1`` (the form of its ``X(l)⁻¹``). This call takes
    about 20 s, so it is not run with the examples; the test suite makes the same call and checks it:

    >>> from crane_control.methods import method_setup
    >>> scheduled = method_setup(cc.paper_scenario(), "scheduled").hinf
    >>> cc.certify_sampled(scheduled, 1e-3, basis=("1/l", "1", "l"), n_lmi=16, check=150).passed  # doctest: +SKIP
    True

    At 1 s the frozen loops are unstable: no certificate can exist, and the check says where.

    >>> failed = cc.certify_sampled(design, 1.0)
    >>> failed.passed, failed.certificate is None, round(failed.where["l"], 2)
    (False, True, 0.1)
    """
    kind, gain = _gain_kind(design)
    p = crane_parameters(crane if crane is not None else getattr(design, "crane", None), "crane")
    Ts = float(positive_real(Ts, "Ts [s]"))
    lo, hi = _check_range(design, kind, l_range)
    if rate_bound is None:
        rate_bound = gain.rate_bound if kind == "scheduled" else default_rate_bound((lo, hi))
    rho = float(positive_real(rate_bound, "rate_bound [m/s]", allow_zero=True))
    names = _check_basis(basis)
    n_lmi, check, margin, backoff, decay_fraction = _solve_options(n_lmi, check, margin, backoff, decay_fraction)

    # a frozen loop that is not Schur stable disproves every certificate: say where, do not solve
    ls_check = _lengths(lo, hi, check)
    terms = servo_affine_terms(p, _tracked(gain))  # the integrator row of the design's own servo model
    rho_frozen = np.abs(np.linalg.eigvals(_loop_stack(terms, _gains(kind, gain, ls_check),
                                                      ls_check, Ts)[0])).max(axis=1)
    if not np.all(rho_frozen < 1.0):
        frozen = Check.on_grid("frozen sampled loops Schur stable: spectral radius of A_d(l) < 1", rho_frozen,
                               ls_check, upper=1.0)
        return Check.all_of(f"sampled-data certificate at Ts = {Ts:g} s for l in [{lo:g}, {hi:g}] m: none can "
                            "exist, a frozen sampled loop is not Schur stable", (frozen,))

    Cz, Dz = (design.Cz, design.Dz) if hasattr(design, "Cz") else default_weights(p, (lo, hi))
    sc = crane_scaling(p, (lo, hi), Cz, Dz)
    problem = _Problem(terms=terms, kind=kind, gain=gain, crane=p, Ts=Ts, rho=rho, lo=lo, hi=hi,
                       basis=names, margin=margin, S=np.asarray(sc.state, dtype=float), L=math.sqrt(lo * hi))
    what = f"certify_sampled(Ts={Ts:g}, l_range={(lo, hi)}, rate_bound={rho:g}, basis={names})"
    ls = _lengths(lo, hi, n_lmi)
    # the best decay rate any P of this form certifies cannot beat the frozen loops' spectral radius
    decay_limit = -math.log(float(rho_frozen.max())) / Ts
    total_time, tried = 0.0, []
    for _ in range(DEFAULT_CUTS + 1):
        grid = ls.copy()
        try:
            best, spent = _best_decay(problem, grid, decay_limit, what, solver, backend)
        except LMIInfeasibleError as exc:
            if kind != "scheduled" or names == RATIONAL_BASIS:
                raise
            # a scheduled K = Y X⁻¹ has the continuous Lyapunov matrix X(l)⁻¹, rational in l: say which form fits
            raise type(exc)(f"{exc} (a scheduled gain may need basis={RATIONAL_BASIS!r}, the form of its X(l)^-1)",
                            problem=exc.problem, status=exc.status, solver=exc.solver) from exc
        total_time += spent
        decay = decay_fraction * best

        sol = solve_lmi(problem.build(grid, decay), recheck=_grid_recheck(problem, grid), what=what, solver=solver,
                        backend=backend, backoff=backoff)
        total_time += sol.wall_time
        cert = problem.certificate(sol.value, sol.variables, grid, decay=decay, decay_optimum=best,
                                   condition_optimum=float(sol.optimum), backoff=sol.backoff, solve_time=total_time,
                                   solver=sol.info.solver, status=sol.info.status)
        result = cert.check(check)
        if result.passed:
            return result
        failing = result.parts[3] if result.parts[2].passed else result.parts[2]
        tried.append(f"LMI grid of {grid.size}: {failing.summary}")
        # add the lengths where the matrix is closest to singular between the LMI's points
        qmax = result.parts[2].values.reshape(-1, 2).max(axis=1)
        pts_l = result.parts[2].grid[::2, 0]
        order = np.argsort(qmax)[::-1]
        new = [float(pts_l[i]) for i in order[:8] if np.min(np.abs(ls - pts_l[i])) > 1e-12 * hi]
        if not new:
            break
        ls = np.sort(np.concatenate([ls, new]))
    raise LMIError(f"{what}: no solution passes the interval re-check, even on an enlarged LMI grid: "
                   + "; ".join(tried), problem=what, status="check failed", solver=solver or "CLARABEL")


def _solve_options(n_lmi, check, margin, backoff, decay_fraction) -> tuple[int, int, float, float | None, float]:
    """:func:`certify_sampled`'s grids and solve settings, checked."""
    n_lmi, check = int(n_lmi), int(check)
    if n_lmi < 2 or check < 2:
        raise ValueError(f"n_lmi = {n_lmi} and check = {check} are invalid: each grid needs at least 2 points")
    margin = float(positive_real(margin, "margin"))
    backoff = check_backoff(backoff)
    decay_fraction = float(positive_real(decay_fraction, "decay_fraction", allow_zero=True))
    if decay_fraction >= 1.0:
        raise ValueError(f"decay_fraction = {decay_fraction!r} is invalid: give a fraction in [0, 1) of the best "
                         "decay rate (1 leaves the certificate no room)")
    return n_lmi, check, margin, backoff, decay_fraction


def _grid_recheck(problem: _Problem, grid: np.ndarray):
    """The re-check :func:`~crane_control.lmi.solve_lmi` keeps a solution by: its own LMIs, with NumPy, on ``grid``."""
    def recheck(value, variables, final):
        pts = problem.certificate(value, variables, grid)._points(grid)
        if not np.all(pts["pmin"] > 0):
            return f"P(l) is not positive definite (λ_min {np.nanmin(pts['pmin']):.3g})"
        if not np.all(pts["qmax"] < 0):
            return f"A_d^T P+ A_d - P is not negative definite on the LMI grid (λ_max {pts['qmax'].max():.3g})"
        return None
    return recheck


def _best_decay(problem: _Problem, grid: np.ndarray, limit: float, what: str, solver, backend,
                steps: int = DECAY_BISECTIONS) -> tuple[float, float]:
    """The largest decay rate [1/s] the LMIs on ``grid`` admit (bisection on ``[0, limit]``) and the time spent.

    Raises :class:`~crane_control.LMIInfeasibleError` when even ``decay = 0`` (plain decrease) is infeasible.
    """
    spent = 0.0

    def feasible(decay: float) -> bool:
        nonlocal spent
        try:
            with warnings.catch_warnings():  # only the bracket is kept from these solves, not their solutions
                warnings.simplefilter("ignore", LMISolverWarning)
                sol = solve_lmi(problem.build(grid, decay), recheck=lambda value, variables, final: None,
                                what=f"{what}, decay {decay:.6g} 1/s", solver=solver, backend=backend, backoff=None)
        except LMIInfeasibleError:
            return False
        except LMIError:  # an unsolved decay rate counts as not admitted
            return False
        spent += sol.wall_time
        return True

    if not feasible(0.0):
        sol = solve_lmi(problem.build(grid, 0.0), recheck=lambda value, variables, final: None, what=what,
                        solver=solver, backend=backend, backoff=None)  # raises the solver's verdict
        raise LMIError(f"{what}: the LMIs solve only on a second try ({sol.info.status}); not certified",
                       problem=what, status="unstable solve", solver=sol.info.solver)
    lo, hi = 0.0, limit
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            lo = mid
        else:
            hi = mid
    return lo, spent


def max_certified_period(
    design,
    *,
    l_range: tuple[float, float] | None = None,
    rate_bound: float | None = None,
    crane: CraneParameters | None = None,
    basis: Sequence[str] = ("1", "l"),
    Ts_start: float = 1e-3,
    rtol: float = 0.01,
    Ts_limit: float = 10.0,
    **options: Any,
) -> float:
    """The largest sampling period [s] at which :func:`certify_sampled` certifies the loop, by bisection.

    Parameters
    ----------
    design, l_range, rate_bound, crane, basis
        As in :func:`certify_sampled`.
    Ts_start : float
        A first period [s]; it must be certified (else ``ValueError``).
    rtol : float
        Resolution: the bisection stops when the bracket ``[Ts_ok, Ts_fail]``
        satisfies ``Ts_fail - Ts_ok <= rtol Ts_ok``; the result is ``Ts_ok``.
    Ts_limit : float
        Largest period tried [s]: when it is certified, it is returned.
    **options
        Passed to :func:`certify_sampled` (``n_lmi``, ``check``, ``solver``, ...).

    Returns
    -------
    float
        ``Ts_ok``, certified: ``certify_sampled(design, Ts_ok, ...)`` passes.

    Notes
    -----
    From ``Ts_start`` the period is doubled until the certificate fails (a
    failed check, :class:`~crane_control.LMIError` or its infeasible
    subclass count as failures), then the bracket is bisected geometrically.
    Bisection assumes the certified set of periods is an interval; the
    returned period is certified whatever it is, and periods between it and
    the failed one are not.  The rate bound is per second, so the rope's step
    per sample ``ρ Ts`` grows with ``Ts``.

    Examples
    --------
    >>> import crane_control as cc
    >>> Ts = cc.max_certified_period(cc.design_hinf(grid=False), rtol=0.05, check=100, n_lmi=12)
    >>> 0.05 < Ts < 1.0
    True
    """
    rtol = float(positive_real(rtol, "rtol"))
    Ts_start = float(positive_real(Ts_start, "Ts_start [s]"))
    Ts_limit = float(positive_real(Ts_limit, "Ts_limit [s]"))
    if Ts_limit < Ts_start:
        raise ValueError(f"Ts_limit = {Ts_limit:g} s is invalid: it must be >= Ts_start = {Ts_start:g} s")

    def certified(Ts: float) -> bool:
        try:
            return certify_sampled(design, Ts, l_range=l_range, rate_bound=rate_bound, crane=crane, basis=basis,
                                   **options).passed
        except LMIError:  # infeasible or unsolved: not certified at this period
            return False

    if not certified(Ts_start):
        raise ValueError(f"Ts_start = {Ts_start:g} s is not certified; give a smaller first period")
    ok, bad = Ts_start, None
    while bad is None:
        trial = min(2.0 * ok, Ts_limit)
        if certified(trial):
            if trial >= Ts_limit:
                return trial
            ok = trial
        else:
            bad = trial
    while bad - ok > rtol * ok:
        mid = math.sqrt(ok * bad)
        if certified(mid):
            ok = mid
        else:
            bad = mid
    return ok
