"""State-feedback H∞ infimum by bisection on the game Riccati equation (a cross-check of the LMIs)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .lmi import as_matrix, min_eig, sym

__all__ = ["RiccatiInfimum", "hinf_riccati_infimum", "hinf_riccati_solution"]


@dataclass(frozen=True, eq=False)
class RiccatiInfimum:
    """Result of :func:`hinf_riccati_infimum`.

    ``gamma`` is the smallest feasible γ found (upper end of the final
    bracket), ``gamma_low`` the largest infeasible one; ``P`` and ``K``
    (``u = K x``) belong to ``gamma``.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.riccati import hinf_riccati_infimum
    >>> A = np.array([[0.0, 1.0], [0.0, 0.0]])
    >>> B1, B2 = np.array([[1.0], [0.0]]), np.array([[0.0], [1.0]])
    >>> C1, D12 = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [0.0], [1.0]])
    >>> res = hinf_riccati_infimum(A, B1, B2, C1, D12, rtol=1e-4)
    >>> round(res.gamma, 3), bool(res.gamma_low < res.gamma), res.P.shape, res.K.shape
    (1.272, True, (2, 2), (1, 2))
    """

    gamma: float
    gamma_low: float
    P: np.ndarray
    K: np.ndarray
    iterations: int


def hinf_riccati_solution(gamma: float, A, B1, B2, C1, D12, tol: float = 1e-10):
    """Stabilising solution ``(P, K)`` of the H∞ state-feedback Riccati equation at ``γ``, or None.

    Notes
    -----
    ``AᵀP + PA + C1ᵀC1 − (PB2 + C1ᵀD12) R⁻¹ (B2ᵀP + D12ᵀC1) + γ⁻² P B1 B1ᵀ P = 0``,
    ``R = D12ᵀD12``, solved by ``scipy.linalg.solve_continuous_are`` with
    ``b = [B2, B1]``, the indefinite ``r = blkdiag(R, −γ² I)`` and the cross
    term ``s = [C1ᵀD12, 0]``.  γ is feasible iff the solution exists, is
    stabilising and ``P ⪰ 0`` (Doyle, Glover, Khargonekar & Francis 1989;
    Zhou, Doyle & Glover 1996, ch. 16); ``K = −R⁻¹(B2ᵀP + D12ᵀC1)``.

    Examples
    --------
    At a γ above the infimum the gain's closed loop meets the bound, checked with
    python-control; below it there is no stabilising solution:

    >>> import control as ct
    >>> import numpy as np
    >>> from crane_control.riccati import hinf_riccati_solution
    >>> A = np.array([[0.0, 1.0], [0.0, 0.0]])
    >>> B1, B2 = np.array([[1.0], [0.0]]), np.array([[0.0], [1.0]])
    >>> C1, D12 = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [0.0], [1.0]])
    >>> P, K = hinf_riccati_solution(1.5, A, B1, B2, C1, D12)
    >>> norm, _ = ct.linfnorm(ct.ss(A + B2 @ K, B1, C1 + D12 @ K, np.zeros((3, 1))))
    >>> bool(norm < 1.5)
    True
    >>> hinf_riccati_solution(1.0, A, B1, B2, C1, D12) is None
    True
    """
    n, m, nw = A.shape[0], B2.shape[1], B1.shape[1]
    R = D12.T @ D12
    b = np.hstack([B2, B1])
    r = np.block([[R, np.zeros((m, nw))], [np.zeros((nw, m)), -(gamma**2) * np.eye(nw)]])
    s = np.hstack([C1.T @ D12, np.zeros((n, nw))])
    try:
        P = sla.solve_continuous_are(A, b, sym(C1.T @ C1), r, s=s)
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not np.all(np.isfinite(P)):
        return None
    P = sym(P)
    if min_eig(P) < -tol * max(1.0, np.linalg.norm(P, 2)):
        return None
    K = -np.linalg.solve(R, B2.T @ P + D12.T @ C1)
    # the game closed loop A + B2 K + γ⁻² B1 B1ᵀ P must be Hurwitz (stabilising solution), and so A + B2 K
    Aw = A + B2 @ K + B1 @ B1.T @ P / gamma**2
    if np.max(np.linalg.eigvals(Aw).real) >= 0 or np.max(np.linalg.eigvals(A + B2 @ K).real) >= 0:
        return None
    return P, K


def hinf_riccati_infimum(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C1: np.ndarray,
    D12: np.ndarray,
    *,
    rtol: float = 1e-7,
    gamma_max: float | None = None,
    tol: float = 1e-10,
    max_iter: int = 200,
) -> RiccatiInfimum:
    """State-feedback H∞ infimum of γ by bisection on the Riccati equation (one frozen system).

    Parameters
    ----------
    A, B1, B2, C1, D12 : ndarray
        ``x' = A x + B1 w + B2 u``, ``z = C1 x + D12 u`` (``D11 = 0``);
        ``D12ᵀ D12`` must be nonsingular; cross terms ``C1ᵀ D12 ≠ 0`` are handled.
    rtol : float
        Relative width of the final bracket.
    gamma_max : float or None
        Starting upper bound (found by doubling when None).
    tol : float
        Tolerance of the ``P ⪰ 0`` test.

    Returns
    -------
    RiccatiInfimum

    Notes
    -----
    Feasibility at a given γ is :func:`hinf_riccati_solution`
    (``scipy.linalg.solve_continuous_are`` with an indefinite ``R``).  The
    infimum is bracketed by doubling and then bisected (geometric midpoint).

    Examples
    --------
    A double integrator with a disturbance on the position, ``z = [x1, x2, u]``:

    >>> import numpy as np
    >>> from crane_control.riccati import hinf_riccati_infimum
    >>> A = np.array([[0.0, 1.0], [0.0, 0.0]])
    >>> B1, B2 = np.array([[1.0], [0.0]]), np.array([[0.0], [1.0]])
    >>> C1, D12 = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [0.0], [1.0]])
    >>> res = hinf_riccati_infimum(A, B1, B2, C1, D12, rtol=1e-4)
    >>> round(res.gamma, 3)
    1.272
    """
    A = as_matrix(A, "A", (None, None))
    n = A.shape[0]
    B1 = as_matrix(B1, "B1", (n, None))
    B2 = as_matrix(B2, "B2", (n, None))
    C1 = as_matrix(C1, "C1", (None, n))
    D12 = as_matrix(D12, "D12", (C1.shape[0], B2.shape[1]))
    if np.linalg.matrix_rank(D12.T @ D12) < B2.shape[1]:
        raise ValueError("D12ᵀ D12 is singular: every input must be weighted (D12 full column rank)")
    hi = 1.0 if gamma_max is None else float(gamma_max)
    it = 0
    sol = hinf_riccati_solution(hi, A, B1, B2, C1, D12, tol)
    while sol is None:
        hi *= 2.0
        it += 1
        if it > 80:
            raise ValueError("no feasible gamma found up to 2^80: is (A, B2) stabilisable and are the "
                             "imaginary-axis modes observable through C1?")
        sol = hinf_riccati_solution(hi, A, B1, B2, C1, D12, tol)
    lo = 0.0
    while it < max_iter and (hi - lo) > rtol * hi:
        mid = math.sqrt(lo * hi) if lo > 0 else hi / 2
        s = hinf_riccati_solution(mid, A, B1, B2, C1, D12, tol)
        if s is None:
            lo = mid
        else:
            hi, sol = mid, s
        it += 1
    return RiccatiInfimum(gamma=hi, gamma_low=lo, P=sol[0], K=sol[1], iterations=it)
