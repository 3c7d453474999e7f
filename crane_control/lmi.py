"""LMI helpers shared by the H∞ and MRAC designs.

The designs are solved with Clarabel by default, their LMIs compiled straight
into Clarabel's matrices (:class:`AffineLMIProgram`, built from NumPy functions
that are affine in the decision variables, e.g. through a
:class:`VariableStack`), or through cvxpy (any supported solver; the reference
the direct compilation is pinned to).  Each problem is written once against
a small space protocol (:class:`CvxpySpace`, :class:`StackSpace`) that either
backend answers, and solved by :func:`solve_lmi`: the caller's NumPy re-check,
not the solver's status, decides whether a solution is kept; a failed attempt
is followed by the next solver setting; only when every attempt fails is an
:class:`LMIError` raised, naming them all; and after the optimum a back-off
solve returns a strictly feasible certificate within δ of it.
"""

from __future__ import annotations

import functools
import math
import time
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

if TYPE_CHECKING:
    import clarabel
    import cvxpy as cp
else:  # imported on first use: a design solve, not `import crane_control`
    from ._lazy import clarabel
    from ._lazy import cvxpy as cp

__all__ = [
    "as_matrix",
    "LMIError",
    "LMIInfeasibleError",
    "he",
    "sym",
    "max_eig",
    "max_eigs",
    "equilibrated_max_eig",
    "min_eig",
    "available_solvers",
    "SUPPORTED_SOLVERS",
    "resolve_solver",
    "BACKENDS",
    "resolve_backend",
    "solve_problem",
    "SolveInfo",
    "LMIScaling",
    "bounded_real_matrix",
    "AffineLMIProgram",
    "VariableStack",
    "bmat",
    "sym_from_vec",
    "sym_variable_index",
    "sym_stack",
    "pole_region_blocks",
    "gain_bound_blocks",
    "CvxpySpace",
    "StackSpace",
    "LMISolution",
    "LMISolverWarning",
    "DEFAULT_BACKOFF",
    "DEFAULT_ATTEMPTS",
    "solve_lmi",
    "check_backoff",
]


class LMIError(RuntimeError):
    """An LMI problem could not be solved reliably.

    Attributes
    ----------
    problem : str
        Which design raised it.
    status : str
        The solver's status (or ``"check failed"`` when the NumPy re-check
        rejected a solution the solver called optimal).
    solver : str
    vertex : object or None
        The vertex whose condition failed, when known.

    Examples
    --------
    A re-check that rejects every solution ends in an error naming the attempts:

    >>> import numpy as np
    >>> J = np.array([[0.0, 1.0], [1.0, 0.0]])
    >>> def build(space):                    # minimise x subject to x I + J ⪰ 0, i.e. x >= 1
    ...     x = space.scalar()
    ...     space.psd(x * np.eye(2) + J)
    ...     return x, x
    >>> from crane_control.lmi import LMIError, solve_lmi
    >>> try:
    ...     solve_lmi(build, recheck=lambda value, x, final: "rejected", what="demo")
    ... except LMIError as exc:
    ...     print(exc.problem, exc.status, exc.solver)
    demo check failed CLARABEL
    """

    def __init__(self, message: str, *, problem: str = "", status: str = "", solver: str = "",
                 vertex: object = None) -> None:
        super().__init__(message)
        self.problem = problem
        self.status = status
        self.solver = solver
        self.vertex = vertex


class LMIInfeasibleError(LMIError):
    """The solver reports the LMI infeasible (or the re-check shows it is).

    Examples
    --------
    >>> from crane_control.lmi import LMIError, LMIInfeasibleError, solve_lmi, sym
    >>> import numpy as np
    >>> A = np.diag([1.0, -1.0])             # unstable: it has no Lyapunov matrix
    >>> def build(space):                    # I ⪯ P ⪯ t I, AᵀP + PA ⪯ 0, minimise t
    ...     t, P = space.scalar(nonneg=False), space.symmetric(2)
    ...     space.psd(P - np.eye(2))
    ...     space.psd(t * np.eye(2) - P)
    ...     space.psd(-sym(P @ A + A.T @ P))
    ...     return t, P
    >>> try:
    ...     solve_lmi(build, recheck=lambda value, P, final: None, what="Lyapunov")
    ... except LMIInfeasibleError as exc:
    ...     print(exc.problem, isinstance(exc, LMIError))
    Lyapunov True
    """


def _t(M):
    """Transpose of a matrix, a cvxpy expression or a stack of matrices (the last two axes)."""
    if isinstance(M, np.ndarray) and M.ndim > 2:
        return np.swapaxes(M, -1, -2)
    return M.T


def he(M):
    """``He{M} = M + M^T`` (paper notation); works on NumPy arrays (or stacks) and cvxpy expressions.

    Examples
    --------
    >>> import cvxpy as cp
    >>> import numpy as np
    >>> from crane_control.lmi import he
    >>> he(np.array([[1.0, 2.0], [0.0, 3.0]])).tolist()
    [[2.0, 2.0], [2.0, 6.0]]
    >>> he(cp.Variable((2, 2))).shape
    (2, 2)
    """
    return M + _t(M)


def sym(M):
    """Symmetric part ``(M + M^T)/2`` of a cvxpy expression or array (removes round-off asymmetry).

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.lmi import sym
    >>> sym(np.array([[1.0, 2.0], [0.0, 3.0]])).tolist()
    [[1.0, 1.0], [1.0, 3.0]]
    """
    return (M + _t(M)) / 2


def max_eig(M: np.ndarray) -> float:
    """Largest eigenvalue of the symmetric part of ``M``.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.lmi import max_eig
    >>> round(max_eig(np.array([[1.0, 2.0], [0.0, 3.0]])), 3)     # of [[1, 1], [1, 3]]: 2 + sqrt(2)
    3.414
    """
    M = np.asarray(M, dtype=float)
    return float(np.linalg.eigvalsh((M + M.T) / 2).max())


def max_eigs(M: np.ndarray) -> np.ndarray:
    """Largest eigenvalue of the symmetric part of every matrix of a stack ``(k, n, n)``: shape ``(k,)``.

    The batched form of :func:`max_eig` (one LAPACK call per matrix, as there).

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.lmi import max_eigs
    >>> max_eigs(np.stack([np.eye(2), np.diag([-1.0, -2.0])])).tolist()
    [1.0, -1.0]
    """
    M = np.asarray(M, dtype=float)
    return np.linalg.eigvalsh((M + np.swapaxes(M, -1, -2)) / 2)[..., -1]


def min_eig(M: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric part of ``M``.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.lmi import min_eig
    >>> round(min_eig(np.array([[1.0, 2.0], [0.0, 3.0]])), 3)     # of [[1, 1], [1, 3]]: 2 - sqrt(2)
    0.586
    """
    M = np.asarray(M, dtype=float)
    return float(np.linalg.eigvalsh((M + M.T) / 2).min())


def equilibrated_max_eig(M: np.ndarray) -> float:
    """Largest eigenvalue of ``D M D``, ``D = diag(|M_ii|)^{-1/2}`` (the unit-free sign test of ``M ≺ 0``).

    ``D M D`` is congruent to ``M``, so it has the same inertia (Sylvester's
    law): it is negative definite exactly when ``M`` is.  Its diagonal is
    ``±1``, so its eigenvalues are O(1) whatever the units of ``M``, and their
    sign is not lost in round-off as it can be for a matrix whose blocks
    differ by many orders of magnitude (a crane of tonnes in SI units).

    Examples
    --------
    Blocks of very different size leave the sign of ``λ_max`` to round-off; the
    equilibrated matrix has the same sign and an O(1) value:

    >>> import numpy as np
    >>> from crane_control.lmi import equilibrated_max_eig, max_eig
    >>> M = np.array([[-1e8, 1.0], [1.0, -1e-6]])
    >>> bool(max_eig(M) < 0), round(equilibrated_max_eig(M), 3)
    (True, -0.9)
    """
    M = np.asarray(M, dtype=float)
    M = (M + M.T) / 2
    d = np.sqrt(np.abs(np.diag(M)))
    d[d == 0.0] = 1.0
    return float(np.linalg.eigvalsh(M / d[:, None] / d[None, :]).max())


#: SDP solvers the designs accept, in order of preference.  SCS and CVXOPT are not offered: SCS ends
#: ``optimal_inaccurate`` on the H∞ LMIs after about a minute (first-order method against margins of
#: 1e-7), and CVXOPT's interior point has not been validated on them.
SUPPORTED_SOLVERS = ("CLARABEL", "MOSEK")


def available_solvers() -> list[str]:
    """The supported SDP solvers installed here, in order of preference (see ``SUPPORTED_SOLVERS``).

    Examples
    --------
    >>> from crane_control.lmi import available_solvers
    >>> "CLARABEL" in available_solvers()
    True
    """
    return list(_available_solvers())


@functools.lru_cache(maxsize=1)
def _available_solvers() -> tuple[str, ...]:
    # cvxpy finds the installed solvers by trying to import every solver it knows (~8 ms a call);
    # the set cannot change within a process, so it is asked once
    installed = set(cp.installed_solvers())
    return tuple(s for s in SUPPORTED_SOLVERS if s in installed)


def resolve_solver(solver: str | None) -> str:
    """Return the solver name to use; ``None`` means Clarabel (or the first supported solver present).

    Examples
    --------
    >>> from crane_control.lmi import resolve_solver
    >>> resolve_solver(None)
    'CLARABEL'
    >>> resolve_solver("scs")
    Traceback (most recent call last):
        ...
    ValueError: solver 'scs' is not available (SCS stops at 'optimal_inaccurate' on these LMIs); ...
    """
    avail = available_solvers()
    if not avail:
        raise LMIError(f"no supported SDP solver is installed for cvxpy (install clarabel); supported: "
                       f"{list(SUPPORTED_SOLVERS)}", status="no solver")
    if solver is None:
        return avail[0]
    name = str(solver).upper()
    if name not in avail:
        why = (" (SCS stops at 'optimal_inaccurate' on these LMIs)" if name == "SCS" else "")
        raise ValueError(f"solver {solver!r} is not available{why}; solvers that work here: {avail}")
    return name


#: How the LMIs reach the solver: "auto" (direct for Clarabel, else cvxpy), "direct", "cvxpy".
BACKENDS = ("auto", "direct", "cvxpy")


def resolve_backend(backend: str, solver: str | None) -> str:
    """``"direct"`` or ``"cvxpy"`` for a design's ``backend`` option and solver.

    ``"direct"`` compiles the LMIs straight into Clarabel's matrices
    (:class:`AffineLMIProgram`); ``"cvxpy"`` builds a cvxpy problem (any
    supported solver).  ``"auto"`` (the designs' default) is ``"direct"``
    when the solver is Clarabel and ``"cvxpy"`` otherwise.  Both give
    Clarabel the same matrices, hence the same solution.

    Examples
    --------
    >>> from crane_control.lmi import resolve_backend
    >>> resolve_backend("auto", None), resolve_backend("cvxpy", None)
    ('direct', 'cvxpy')
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend = {backend!r} is unknown; valid: {', '.join(map(repr, BACKENDS))}")
    name = resolve_solver(solver)
    if backend == "auto":
        return "direct" if name == "CLARABEL" else "cvxpy"
    if backend == "direct" and name != "CLARABEL":
        raise ValueError(f"backend 'direct' compiles for Clarabel only, not for solver {name!r}; "
                         "use backend='cvxpy' (or 'auto')")
    return backend


@dataclass(frozen=True)
class SolveInfo:
    """What the solver reported.

    Examples
    --------
    >>> import cvxpy as cp
    >>> from crane_control.lmi import solve_problem
    >>> x = cp.Variable()
    >>> info = solve_problem(cp.Problem(cp.Minimize(x), [x >= 2]), None, "demo")
    >>> info.solver, info.status, round(info.optimal_value, 3)
    ('CLARABEL', 'optimal', 2.0)
    """

    solver: str
    status: str
    optimal_value: float
    solve_time: float | None
    iterations: int | None


def solve_problem(problem: cp.Problem, solver: str | None, what: str, *, accept_inaccurate: bool = False,
                  **solver_options) -> SolveInfo:
    """Solve ``problem`` with cvxpy; raise :class:`LMIError` unless it returns a solution.

    Parameters
    ----------
    problem : cvxpy.Problem
    solver : str or None
        Solver name (:func:`resolve_solver`).
    what : str
        The problem's name, for messages.
    accept_inaccurate : bool
        Return an ``optimal_inaccurate`` solution (and its status) instead of
        raising: the caller re-checks it (:func:`solve_lmi` does).
    **solver_options
        Passed to ``cvxpy.Problem.solve``.

    Returns
    -------
    SolveInfo
        ``status`` is ``"optimal"`` or, with ``accept_inaccurate``,
        ``"optimal_inaccurate"``.

    Raises
    ------
    LMIInfeasibleError
        The solver reports the problem infeasible or unbounded (``.status``
        says whether it was sure).
    LMIError
        Any other status, a solver exception, or (without
        ``accept_inaccurate``) an inaccurate solution or a solver warning.

    Examples
    --------
    >>> import cvxpy as cp
    >>> import numpy as np
    >>> from crane_control.lmi import solve_problem
    >>> X = cp.Variable((2, 2), symmetric=True)
    >>> problem = cp.Problem(cp.Minimize(cp.trace(X)), [X - np.eye(2) >> 0])
    >>> info = solve_problem(problem, None, "trace of X >= I")
    >>> info.status, round(info.optimal_value, 3)
    ('optimal', 2.0)
    """
    name = resolve_solver(solver)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            problem.solve(solver=name, **solver_options)
        except cp.error.SolverError as exc:
            raise LMIError(f"{what}: solver {name} failed: {exc}", problem=what, status="solver error",
                           solver=name) from exc
    status = str(problem.status)
    relevant = [w for w in caught if not issubclass(w.category, DeprecationWarning)]
    if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE, cp.UNBOUNDED, cp.UNBOUNDED_INACCURATE):
        raise LMIInfeasibleError(f"{what}: the LMIs are infeasible (solver {name}: {status})",
                                 problem=what, status=status, solver=name)
    accepted = (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) if accept_inaccurate else (cp.OPTIMAL,)
    msg = "; ".join(str(w.message) for w in relevant)
    if status not in accepted:
        raise LMIError(f"{what}: solver {name} returned status {status!r}{': ' + msg if msg else ''}",
                       problem=what, status=status, solver=name)
    if relevant and status == cp.OPTIMAL:
        raise LMIError(f"{what}: solver {name} warned: {msg}", problem=what, status=status, solver=name)
    stats = problem.solver_stats
    return SolveInfo(
        solver=name,
        status=status,
        optimal_value=float(problem.value),
        solve_time=getattr(stats, "solve_time", None),
        iterations=getattr(stats, "num_iters", None),
    )


@dataclass(frozen=True)
class LMIScaling:
    """Change of units under which an LMI is solved.

    ``x = diag(state) x̃``, ``u = input ũ``, ``w = disturbance w̃``,
    ``z = output z̃`` and ``t = time t̃``.  The LMIs are solved for the tilde
    system, whose entries are O(1) for any plant size; the gain, γ and the
    bounded-real variables are mapped back exactly (Notes).

    Notes
    -----
    With ``S = diag(state)``, ``τ = time``, ``d = disturbance``,
    ``s_u = input``, ``s_z = output``:
    ``K = s_u K̃ S⁻¹``, ``γ = γ̃ s_z / d`` and

        X = S X̃ S / (τ d²),   Y = s_u Ỹ S / (τ d²).

    Then the physical bounded-real matrix of eq. (15) equals
    ``(1/τ) T M̃ Tᵀ`` with ``T = blkdiag(S, τ d I, τ s_z I)``: a congruence
    times a positive number, so it is negative definite exactly when the
    scaled one is (Sylvester's law of inertia), and ``(X, Y, γ)`` satisfy the
    printed inequality in physical units.

    Examples
    --------
    The maps to and from the scaled units are inverse to each other:

    >>> import numpy as np
    >>> from crane_control.lmi import LMIScaling
    >>> sc = LMIScaling(state=np.array([0.5, 2.0]), input=3.0, disturbance=2.0, output=4.0, time=0.1)
    >>> K = np.array([[1.0, -3.0]])
    >>> bool(np.allclose(sc.gain_to_physical(sc.gain_to_scaled(K)), K))
    True
    >>> X = np.array([[2.0, 0.5], [0.5, 1.0]])
    >>> bool(np.allclose(sc.X_to_physical(sc.X_to_scaled(X)), X))
    True
    >>> round(sc.gamma_to_physical(sc.gamma_to_scaled(1.5)), 3)
    1.5
    """

    state: np.ndarray
    input: float = 1.0
    disturbance: float = 1.0
    output: float = 1.0
    time: float = 1.0

    @classmethod
    def identity(cls, n: int) -> LMIScaling:
        """No change of units."""
        return cls(state=np.ones(n))

    @property
    def S(self) -> np.ndarray:
        """``diag(state)``."""
        return np.diag(self.state)

    def system(self, A, B2, B1):
        """Scaled ``(Ã, B̃2, B̃1)`` of ``x' = A x + B2 u + B1 w``."""
        Si = 1.0 / self.state
        At = self.time * (Si[:, None] * A * self.state[None, :])
        B2t = self.time * self.input * (Si[:, None] * B2)
        B1t = self.time * self.disturbance * (Si[:, None] * B1)
        return At, B2t, B1t

    def output_map(self, C1, D12):
        """Scaled ``(C̃1, D̃12)`` of ``z = C1 x + D12 u``."""
        return C1 * self.state[None, :] / self.output, D12 * self.input / self.output

    def gain_to_physical(self, Kt):
        return self.input * Kt / self.state[None, :]

    def gain_to_scaled(self, K):
        return K * self.state[None, :] / self.input

    def x_factor(self) -> float:
        """``1 / (τ d²)``: the factor of ``S X̃ S`` in the physical ``X``."""
        return 1.0 / (self.time * self.disturbance**2)

    def X_to_physical(self, Xt):
        return self.x_factor() * (self.state[:, None] * Xt * self.state[None, :])

    def X_to_scaled(self, X):
        Si = 1.0 / self.state
        return (Si[:, None] * X * Si[None, :]) / self.x_factor()

    def Y_to_physical(self, Yt):
        return self.x_factor() * self.input * (Yt * self.state[None, :])

    def gamma_to_physical(self, gt: float) -> float:
        return gt * self.output / self.disturbance

    def gamma_to_scaled(self, g: float) -> float:
        return g * self.disturbance / self.output


# -- generic LMI blocks (work on NumPy arrays and on cvxpy expressions) -------------------------


def _is_cvx(*items) -> bool:
    return any(isinstance(m, cp.Expression) for m in items)


def _bmat(blocks):
    """``np.block`` or ``cp.bmat`` depending on whether a cvxpy expression is among the blocks.

    NumPy blocks may be stacks of matrices (leading axes); constant blocks are
    broadcast to the stack, so a block function can be evaluated at many
    points at once.
    """
    flat = [b for row in blocks for b in row]
    if _is_cvx(*flat):
        return cp.bmat(blocks)
    arrs = [[np.asarray(b, dtype=float) for b in row] for row in blocks]
    batch = np.broadcast_shapes(*(a.shape[:-2] for row in arrs for a in row))
    if batch:
        arrs = [[np.broadcast_to(a, batch + a.shape[-2:]) for a in row] for row in arrs]
    return np.block(arrs)


def bmat(blocks):
    """Block matrix of NumPy arrays (or stacks of them, broadcast) or cvxpy expressions.

    ``cvxpy.bmat`` when a cvxpy expression is among the blocks, else
    ``numpy.block`` with constant blocks broadcast to the stack.

    Examples
    --------
    >>> import cvxpy as cp
    >>> import numpy as np
    >>> from crane_control.lmi import bmat
    >>> blocks = [[np.eye(2), np.zeros((2, 1))], [np.zeros((1, 2)), np.ones((1, 1))]]
    >>> bmat(blocks).shape
    (3, 3)
    >>> stack = np.stack([np.eye(2)] * 4)                   # four matrices at once
    >>> bmat([[stack, np.zeros((2, 1))], [np.zeros((1, 2)), np.ones((1, 1))]]).shape
    (4, 3, 3)
    >>> isinstance(bmat([[cp.Variable((2, 2)), np.zeros((2, 1))]]), cp.Expression)
    True
    """
    return _bmat(blocks)


def pole_region_blocks(
    AX,
    X,
    *,
    decay_rate: float | None = None,
    cone_angle: float | None = None,
    max_speed: float | None = None,
) -> list[tuple[str, object]]:
    """Chilali–Gahinet LMI-region conditions for ``A_cl X`` with a common ``X``.

    Each returned matrix must be negative definite (``≺ 0``).  With
    ``AX = A_cl X`` (or ``A X + B Y`` in a synthesis, ``A_cl = A + B Y X^{-1}``)
    and ``X ≻ 0`` the eigenvalues of ``A_cl`` lie in the intersection of the
    requested regions.

    Parameters
    ----------
    AX : (n, n) ndarray or cvxpy expression
        ``A X + B Y``.
    X : (n, n) ndarray or cvxpy expression
        The (symmetric, positive definite) Lyapunov variable.
    decay_rate : float or None
        ``alpha >= 0``: region ``Re s < -alpha``.
    cone_angle : float or None
        ``theta`` in radians, ``0 < theta < pi/2``: the sector
        ``|Im s| < tan(theta) (-Re s)``, i.e. damping ratio ``> cos(theta)``.
    max_speed : float or None
        ``rho > 0``: the disk ``|s| < rho``.

    Returns
    -------
    list of (name, matrix)
        ``("decay", ...)``, ``("cone", ...)``, ``("speed", ...)`` as requested.

    Notes
    -----
    M. Chilali and P. Gahinet, "H∞ design with pole placement constraints: an
    LMI approach", IEEE TAC 41(3), 1996: an LMI region
    ``{s : L + M s + M^T s̄ ≺ 0}`` contains the eigenvalues of ``A`` iff there
    is ``X ≻ 0`` with ``L ⊗ X + M ⊗ (A X) + M^T ⊗ (A X)^T ≺ 0``.  The blocks are

    - decay: ``He{A X} + 2 alpha X``;
    - disk: ``[[-rho X, A X], [(A X)^T, -rho X]]``;
    - cone: ``[[sin θ He{A X}, cos θ (A X - (A X)^T)],
      [cos θ ((A X)^T - A X), sin θ He{A X}]]``.

    The conditions are affine in ``(A, B)`` for fixed ``X``, so they hold on a
    polytope when they hold at its vertices.

    Examples
    --------
    With ``X = I`` and the normal matrix ``A`` (poles ``-1 ± 1j``: decay rate 1,
    damping 0.707, speed 1.414):

    >>> import numpy as np
    >>> from crane_control.lmi import max_eig, pole_region_blocks
    >>> A = np.array([[-1.0, 1.0], [-1.0, -1.0]])
    >>> blocks = pole_region_blocks(A, np.eye(2), decay_rate=0.5, cone_angle=np.radians(30.0), max_speed=2.0)
    >>> [(name, bool(max_eig(R) < 0)) for name, R in blocks]     # the 30° cone asks for damping > 0.866
    [('decay', True), ('cone', False), ('speed', True)]
    """
    out: list[tuple[str, object]] = []
    if decay_rate is not None:
        out.append(("decay", sym(he(AX) + 2.0 * float(decay_rate) * X)))
    if cone_angle is not None:
        s, c = np.sin(float(cone_angle)), np.cos(float(cone_angle))
        D = AX - _t(AX)
        out.append(("cone", sym(_bmat([[s * he(AX), c * D], [-c * D, s * he(AX)]]))))
    if max_speed is not None:
        r = float(max_speed)
        out.append(("speed", sym(_bmat([[-r * X, AX], [_t(AX), -r * X]]))))
    return out


def gain_bound_blocks(X, Y, k_max: float, nu, weight=None) -> list[tuple[str, object]]:
    """LMIs bounding the spectral norm of ``K = Y X^{-1}`` by ``k_max``.

    Each returned matrix must be positive semidefinite (``⪰ 0``):
    ``X - nu W`` and ``[[X, Y^T], [Y, k_max^2 nu I]]``, with a scalar
    variable (or value) ``nu > 0``.

    Parameters
    ----------
    X : (n, n)
        Lyapunov variable, ``X ≻ 0``.
    Y : (m, n)
        ``Y = K X``.
    k_max : float
        Bound on ``||K W^{-1/2}||_2``.
    nu : cvxpy scalar variable or float
        Free positive scalar.
    weight : (n, n) ndarray or None
        Symmetric positive definite ``W`` (identity when None).  Use it when
        ``X`` lives in scaled coordinates.

    Notes
    -----
    Schur complement: ``[[X, Y^T], [Y, k^2 nu I]] ⪰ 0`` gives
    ``K X K^T ⪯ k^2 nu I``, and ``X ⪰ nu W`` then gives
    ``K W K^T ⪯ k^2 I`` (cf. Boyd et al., *LMIs in System and Control
    Theory*, 1994, §7.2.3).  The bound is sufficient, not necessary.

    Examples
    --------
    ``K = Y X⁻¹ = [2, 0]`` meets the bound 3 but not the bound 1:

    >>> import numpy as np
    >>> from crane_control.lmi import gain_bound_blocks, min_eig
    >>> X, Y = np.eye(2), np.array([[2.0, 0.0]])
    >>> [(name, bool(min_eig(G) >= 0)) for name, G in gain_bound_blocks(X, Y, 3.0, 1.0)]
    [('gain_x', True), ('gain', True)]
    >>> [(name, bool(min_eig(G) >= 0)) for name, G in gain_bound_blocks(X, Y, 1.0, 1.0)]
    [('gain_x', True), ('gain', False)]
    """
    n = X.shape[-1]
    m = Y.shape[-2]
    W = np.eye(n) if weight is None else np.asarray(weight, dtype=float)
    first = sym(X - nu * W)
    second = sym(_bmat([[X, _t(Y)], [Y, (float(k_max) ** 2) * nu * np.eye(m)]]))
    return [("gain_x", first), ("gain", second)]


def bounded_real_matrix(AXBY, B1, M, gamma2):
    """The matrix of the bounded-real LMI (eq. (15)): ``[[He{AX+BY}, B1, Mᵀ], [B1ᵀ, -I, 0], [M, 0, -γ² I]]``.

    Works on NumPy arrays and on cvxpy expressions (``≺ 0`` is the condition).
    ``AXBY = A X + B2 Y``, ``M = C1 X + D12 Y``, ``gamma2 = γ²``.

    Examples
    --------
    The bounded-real lemma for ``G(s) = 1/(s + 1)``, whose H∞ norm is 1: with
    ``X = 1`` (and no feedback, ``Y = 0``) the matrix is negative definite for
    ``γ = 1.5`` but not for ``γ = 0.9``:

    >>> import control as ct
    >>> import numpy as np
    >>> from crane_control.lmi import bounded_real_matrix, max_eig
    >>> A, B1, C1 = np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]])
    >>> round(float(ct.linfnorm(ct.ss(A, B1, C1, 0))[0]), 3)
    1.0
    >>> X = np.array([[1.0]])
    >>> [bool(max_eig(bounded_real_matrix(A @ X, B1, C1 @ X, gamma**2)) < 0) for gamma in (0.9, 1.5)]
    [False, True]
    """
    nw = B1.shape[-1]
    nz = M.shape[-2]
    return sym(_bmat([
        [he(AXBY), B1, _t(M)],
        [_t(B1), -np.eye(nw), np.zeros((nw, nz))],
        [M, np.zeros((nz, nw)), -gamma2 * np.eye(nz)],
    ]))


# -- a compiled affine LMI program for Clarabel (no cvxpy canonicalisation) ----------------------


def sym_from_vec(v: np.ndarray, n: int) -> np.ndarray:
    """Symmetric ``(n, n)`` matrix from its ``n(n+1)/2`` upper-triangle entries, column by column.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.lmi import sym_from_vec
    >>> sym_from_vec(np.arange(6.0), 3).tolist()          # upper triangle, column by column
    [[0.0, 1.0, 3.0], [1.0, 2.0, 4.0], [3.0, 4.0, 5.0]]
    """
    S = np.zeros((n, n))
    S[_triu_index(n)] = v
    return S + np.triu(S, 1).T


def sym_variable_index(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` of the entries of a symmetric ``(n, n)`` variable in cvxpy's order.

    cvxpy (and so the cvxpy path of the designs) lays a symmetric variable
    out as its upper triangle row by row, i.e. ``numpy.triu_indices(n)``.
    :class:`AffineLMIProgram` programs use the same order so that Clarabel
    receives the very same matrices from both paths (see its Notes).

    Examples
    --------
    >>> from crane_control.lmi import sym_variable_index
    >>> rows, cols = sym_variable_index(3)
    >>> list(zip(rows.tolist(), cols.tolist()))
    [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
    """
    return _cvxpy_sym_index(n)


@functools.lru_cache(maxsize=32)
def _cvxpy_sym_index(n: int) -> tuple[np.ndarray, np.ndarray]:
    r, c = np.triu_indices(n)
    r.setflags(write=False)
    c.setflags(write=False)
    return r, c


def sym_stack(v: np.ndarray, n: int) -> np.ndarray:
    """Stack of symmetric matrices ``(k, n, n)`` from ``(k, n(n+1)/2)`` entries in cvxpy's order.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.lmi import sym_stack
    >>> S = sym_stack(np.array([[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]]), 2)
    >>> S.shape, S[1].tolist()
    ((2, 2, 2), [[3.0, 4.0], [4.0, 5.0]])
    """
    v = np.asarray(v, dtype=float)
    r, c = _cvxpy_sym_index(n)
    S = np.zeros(v.shape[:-1] + (n, n))
    S[..., r, c] = v
    S[..., c, r] = v
    return S


@functools.lru_cache(maxsize=32)
def _triu_index(n: int) -> tuple[np.ndarray, np.ndarray]:
    rows = np.concatenate([np.arange(j + 1) for j in range(n)])
    cols = np.concatenate([np.full(j + 1, j) for j in range(n)])
    return rows, cols


def _svec(M: np.ndarray) -> np.ndarray:
    """Clarabel's PSD-triangle vectorisation: upper triangle by columns, off-diagonals × √2."""
    n = M.shape[0]
    r, c = _triu_index(n)
    return np.where(r == c, 1.0, math.sqrt(2.0)) * M[r, c]


@dataclass(frozen=True, eq=False)
class _Layout:
    """The data-independent part of a program: cone order and the gather of every block's svec."""

    order: tuple[int, ...]          # block indices, scalar blocks first
    sizes: tuple[int, ...]          # block sizes in that order
    gather: tuple[np.ndarray, ...]  # flat indices (r * n + c) of each block's svec entries
    scale: tuple[np.ndarray, ...]   # 1 on the diagonal, √2 off it
    eye: np.ndarray                 # svec of the identities (for the shifts), concatenated
    cones: tuple
    nrows: int


@functools.lru_cache(maxsize=64)
def _layout(sizes: tuple[int, ...]) -> _Layout:
    """Structure of a program whose blocks have these sizes (cached: built once per problem shape)."""
    scalar = [i for i, n in enumerate(sizes) if n == 1]
    psd = [i for i, n in enumerate(sizes) if n != 1]
    order = tuple(scalar + psd)
    gather, scale, eye = [], [], []
    for i in order:
        n = sizes[i]
        r, c = _triu_index(n)
        gather.append(r * n + c)
        scale.append(np.where(r == c, 1.0, math.sqrt(2.0)))
        eye.append((r == c).astype(float))
    cones: list = []
    if scalar:
        cones.append(("nonneg", len(scalar)))
    cones += [("psd", sizes[i]) for i in psd]
    return _Layout(order=order, sizes=tuple(sizes[i] for i in order), gather=tuple(gather),
                   scale=tuple(scale), eye=np.concatenate(eye), cones=tuple(cones),
                   nrows=int(sum(g.size for g in gather)))


def _assemble(F: list[np.ndarray], shifts, nvar: int):
    """``(A, b, cones)`` of ``F_k(x) - shifts[k] I ⪰ 0`` from the evaluations ``F[k]`` at 0, e_1, ..., e_nvar."""
    sizes = tuple(int(Fk.shape[-1]) for Fk in F)
    lay = _layout(sizes)
    rows = []
    for i, g, sc in zip(lay.order, lay.gather, lay.scale, strict=True):
        n = sizes[i]
        rows.append(sc * F[i].reshape(nvar + 1, n * n)[:, g])
    V = np.hstack(rows)                # (nvar + 1, nrows): F(0), F(e_1), ..., F(e_nvar)
    b = V[0].copy()
    if shifts is not None:
        if len(shifts) != len(sizes):
            raise ValueError(f"shifts has {len(shifts)} entries for {len(sizes)} blocks")
        s = np.repeat(np.asarray([float(shifts[i]) for i in lay.order]), [g.size for g in lay.gather])
        b -= s * lay.eye
    A = sp.csc_matrix(-(V[1:] - V[0]).T)
    A.eliminate_zeros()
    return A, b, lay.cones


class VariableStack:
    """Decision variables handed out as slices of a stack of points ``x`` (shape ``(k, nvar)``).

    With ``points=None`` it only counts: every request returns zeros of the
    right shape (a stack of one).  :meth:`AffineLMIProgram.from_builder`
    uses it to evaluate an LMI-building function at the origin and the unit
    vectors; evaluated at a single solution ``x[None, :]`` it returns the
    solved variables (``[0]`` of each).  Layouts are cvxpy's: symmetric
    matrices by :func:`sym_variable_index`, matrices column-major.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.lmi import VariableStack
    >>> counting = VariableStack()
    >>> counting.symmetric(3).shape, counting.matrix(1, 3).shape, counting.size
    ((1, 3, 3), (1, 1, 3), 9)
    >>> VariableStack(np.arange(6.0)[None, :]).symmetric(3)[0].tolist()   # cvxpy's order
    [[0.0, 1.0, 2.0], [1.0, 3.0, 4.0], [2.0, 4.0, 5.0]]
    """

    def __init__(self, points: np.ndarray | None = None) -> None:
        self.points = None if points is None else np.asarray(points, dtype=float)
        self.size = 0

    def take(self, k: int) -> np.ndarray:
        """The next ``k`` variables: ``(len(points), k)``."""
        i = self.size
        self.size += int(k)
        if self.points is None:
            return np.zeros((1, int(k)))
        if self.size > self.points.shape[1]:
            raise ValueError(f"the stack has {self.points.shape[1]} variables; {self.size} were requested")
        return self.points[:, i:self.size]

    def scalar(self) -> np.ndarray:
        """One variable as a stack of 1x1 matrices ``(k, 1, 1)``."""
        return self.take(1)[:, :, None]

    def symmetric(self, n: int) -> np.ndarray:
        """A symmetric ``(n, n)`` variable: ``(k, n, n)``."""
        return sym_stack(self.take(n * (n + 1) // 2), n)

    def matrix(self, rows: int, cols: int) -> np.ndarray:
        """A ``(rows, cols)`` variable (column-major, as cvxpy): ``(k, rows, cols)``."""
        return self.take(rows * cols).reshape(-1, cols, rows).swapaxes(-1, -2)


_CLARABEL_STATUS = {
    "Solved": "optimal",
    "AlmostSolved": "optimal_inaccurate",
    "PrimalInfeasible": "infeasible",
    "AlmostPrimalInfeasible": "infeasible_inaccurate",
    "DualInfeasible": "unbounded",
    "AlmostDualInfeasible": "unbounded_inaccurate",
}


@dataclass(frozen=True, eq=False)
class AffineLMIProgram:
    """``minimise cᵀx`` subject to ``F_k(x) - s_k I ⪰ 0``, every ``F_k`` affine in ``x``, compiled for Clarabel.

    Build it with :meth:`from_blocks`, which evaluates a NumPy function
    ``blocks(x) -> list of symmetric matrices`` at ``x = 0`` and at the unit
    vectors to extract the affine coefficients (exact: the function is
    affine).  1x1 blocks become a nonnegative cone, the others PSD-triangle
    cones.  :meth:`solve` runs ``clarabel.DefaultSolver`` on
    ``A x + s = b, s ∈ K``.

    Notes
    -----
    This is the same problem cvxpy would hand to Clarabel, without the
    cost of cvxpy's canonicalisation.  With the variables in cvxpy's order
    (the objective's scalar first, symmetric variables as
    :func:`sym_variable_index`, matrices column-major) and the strictness
    margins passed as ``shifts`` rather than inside ``blocks``, the matrices
    are the very ones cvxpy builds, bit for bit: the coefficient of a
    variable is the block evaluated at its unit vector minus the block at
    zero, and that difference is exact when the constant entries are
    integers or sit where no variable does (a margin ``1e-7`` added to a
    coefficient ``2`` would round).  Clarabel then takes the same steps from
    both paths; tests pin the matrices to cvxpy's.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.lmi import AffineLMIProgram
    >>> J = np.array([[0.0, 1.0], [1.0, 0.0]])
    >>> prog = AffineLMIProgram.from_blocks(1, lambda x: [x[0] * np.eye(2) + J], np.array([1.0]))
    >>> x, info = prog.solve("min x s.t. x I + J >= 0")
    >>> round(float(x[0]), 3), info.status, bool(prog.violation(x) < 1e-6)
    (1.0, 'optimal', True)
    """

    c: np.ndarray
    A: object
    b: np.ndarray
    cones: tuple
    nvar: int

    @classmethod
    def from_blocks(cls, nvar: int, blocks, c: np.ndarray, *, shifts=None,
                    batched: bool = False) -> AffineLMIProgram:
        """Compile ``F_k(x) - shifts[k] I ⪰ 0`` (``F_k = blocks(x)[k]``), minimising ``cᵀx``.

        Parameters
        ----------
        nvar : int
            Number of scalar variables.
        blocks : callable
            ``blocks(x)``: list of symmetric matrices, affine in ``x``.  With
            ``batched=True`` it receives a stack ``x`` of shape ``(k, nvar)``
            and returns stacks ``(k, n_i, n_i)`` (one evaluation for all unit
            vectors; the helpers of this module accept stacks).
        c : (nvar,) ndarray
            Objective.
        shifts : sequence of float or None
            ``s_k`` per block (0 when None), e.g. a strictness margin.
        batched : bool
            Whether ``blocks`` evaluates stacks.
        """
        if batched:
            pts = np.vstack([np.zeros((1, nvar)), np.eye(nvar)])
            F = [np.asarray(Fk, dtype=float) for Fk in blocks(pts)]
            F = [np.broadcast_to(Fk, (nvar + 1,) + Fk.shape[-2:]) for Fk in F]
        else:
            evals = [[np.asarray(Fk, dtype=float) for Fk in blocks(x)]
                     for x in np.vstack([np.zeros((1, nvar)), np.eye(nvar)])]
            F = [np.stack([e[k] for e in evals]) for k in range(len(evals[0]))]
        A, b, cones = _assemble(F, shifts, nvar)
        return cls(c=np.asarray(c, dtype=float), A=A, b=b, cones=cones, nvar=nvar)

    @classmethod
    def from_builder(cls, build) -> AffineLMIProgram:
        """Compile a program whose variables are handed out by a :class:`VariableStack`.

        Parameters
        ----------
        build : callable
            ``build(v) -> (objective, blocks, equalities)`` for a
            :class:`VariableStack` ``v``: it takes its variables from ``v``
            (in a fixed order) and returns the objective (a stack ``(k,)``,
            ``(k, 1, 1)`` or a number), the blocks ``[(F, s), ...]`` meaning
            ``F - s I ⪰ 0`` (stacks ``(k, n, n)``; 1x1 blocks go to the
            nonnegative cone) and the equalities ``[E, ...]`` meaning ``E = 0``
            (stacks ``(k, r)``).  Everything must be affine in the variables.

        Notes
        -----
        ``build`` is called twice: once on an empty stack to count the
        variables, then on the stack of the origin and the unit vectors, from
        which the affine coefficients are read off exactly (as in
        :meth:`from_blocks`).  Cones: the equalities (zero cone) first, then
        the nonnegative and the PSD-triangle ones.
        """
        probe = VariableStack()
        build(probe)
        nvar = probe.size
        v = VariableStack(np.vstack([np.zeros((1, nvar)), np.eye(nvar)]))
        obj, blocks, equalities = build(v)
        if v.size != nvar:
            raise ValueError(f"build took {v.size} variables on the second call and {nvar} on the first")
        obj = np.broadcast_to(np.asarray(obj, dtype=float).reshape(-1), (nvar + 1,))
        F = [np.broadcast_to(np.asarray(Fk, dtype=float), (nvar + 1,) + np.shape(Fk)[-2:]) for Fk, _ in blocks]
        A, b, cones = _assemble(F, [float(sk) for _, sk in blocks], nvar)
        if equalities:
            E = np.hstack([np.broadcast_to(np.asarray(e, dtype=float), (nvar + 1,) + np.shape(e)[-1:])
                           for e in equalities])
            Ae = -(E[1:] - E[0]).T
            empty = ~np.any(Ae != 0.0, axis=1) & (E[0] != 0.0)
            if np.any(empty):
                raise LMIError(f"internal: {int(empty.sum())} equality constraint(s) have no variable but a "
                               f"nonzero constant (the first: {E[0][empty][0]:.3g})", status="build error")
            A = sp.vstack([sp.csc_matrix(Ae), A], format="csc")
            A.eliminate_zeros()
            b = np.concatenate([E[0], b])
            cones = (("zero", E.shape[1]),) + cones
        return cls(c=obj[1:] - obj[0], A=A, b=b, cones=cones, nvar=nvar)

    def solve(self, what: str, *, accept_inaccurate: bool = False, **settings) -> tuple[np.ndarray, SolveInfo]:
        """Solve with Clarabel; raise :class:`LMIError` unless the status is ``Solved``.

        With ``accept_inaccurate`` an ``AlmostSolved`` solution is returned
        too (status ``"optimal_inaccurate"``), for the caller to re-check.
        """
        opts = clarabel.DefaultSettings()
        opts.verbose = False
        for key, value in settings.items():
            if not hasattr(opts, key):
                raise ValueError(f"{what}: unknown Clarabel setting {key!r}")
            setattr(opts, key, value)
        kinds = {"zero": clarabel.ZeroConeT, "nonneg": clarabel.NonnegativeConeT, "psd": clarabel.PSDTriangleConeT}
        cones = [kinds[kind](n) for kind, n in self.cones]
        P = sp.csc_matrix((self.nvar, self.nvar))
        try:
            sol = clarabel.DefaultSolver(P, self.c, self.A, self.b, cones, opts).solve()
        except Exception as exc:  # Clarabel raises plain exceptions on bad data
            raise LMIError(f"{what}: solver CLARABEL failed: {exc}", problem=what, status="solver error",
                           solver="CLARABEL") from exc
        raw = str(sol.status)
        status = _CLARABEL_STATUS.get(raw, raw)
        if status in ("infeasible", "infeasible_inaccurate", "unbounded", "unbounded_inaccurate"):
            raise LMIInfeasibleError(f"{what}: the LMIs are infeasible (solver CLARABEL: {status})",
                                     problem=what, status=status, solver="CLARABEL")
        if status not in (("optimal", "optimal_inaccurate") if accept_inaccurate else ("optimal",)):
            raise LMIError(f"{what}: solver CLARABEL returned status {status!r} (Clarabel: {raw})",
                           problem=what, status=status, solver="CLARABEL")
        x = np.asarray(sol.x, dtype=float)
        if not np.all(np.isfinite(x)):
            raise LMIError(f"{what}: solver CLARABEL returned a non-finite solution (status {status!r})",
                           problem=what, status="solver error", solver="CLARABEL")
        info = SolveInfo(solver="CLARABEL", status=status, optimal_value=float(self.c @ x),
                         solve_time=float(sol.solve_time), iterations=int(sol.iterations))
        return x, info

    def violation(self, x: np.ndarray) -> float:
        """Largest cone residual of ``s = b - A x`` (negative eigenvalue, negative entry, ``|equality|``), >= 0."""
        s = self.b - self.A @ x
        worst, k = 0.0, 0
        for kind, n in self.cones:
            if kind == "zero":
                worst = max(worst, float(np.max(np.abs(s[k:k + n]), initial=0.0)))
                k += n
            elif kind == "nonneg":
                worst = max(worst, float(np.max(-s[k:k + n], initial=0.0)))
                k += n
            else:
                m = n * (n + 1) // 2
                v = s[k:k + m]
                r, c = _triu_index(n)
                S = np.zeros((n, n))
                S[r, c] = v / np.where(r == c, 1.0, math.sqrt(2.0))
                S = S + np.triu(S, 1).T
                worst = max(worst, -min_eig(S))
                k += m
        return worst


def as_matrix(M, name: str, shape: tuple[int | None, int | None]) -> np.ndarray:
    """``M`` as a finite real 2-D array of the given shape (``None``: any size); ``ValueError`` naming ``name``.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.lmi import as_matrix
    >>> as_matrix([1.0, 2.0], "B", (2, 1)).shape
    (2, 1)
    >>> as_matrix(np.eye(3), "A", (2, 2))
    Traceback (most recent call last):
        ...
    ValueError: A has shape (3, 3); it must be (2x2)
    """
    try:
        arr = np.asarray(M, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real matrix, got {M!r}") from None
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1) if shape[1] == 1 else arr.reshape(1, -1)
    if arr.ndim != 2 or any(s is not None and a != s for a, s in zip(arr.shape, shape, strict=True)):
        want = "x".join("n" if s is None else str(s) for s in shape)
        raise ValueError(f"{name} has shape {arr.shape}; it must be ({want})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr!r}")
    return arr


# -- one description of an LMI problem, two backends, one solve-and-re-check loop -----------------


class CvxpySpace:
    """Decision variables and constraints as cvxpy objects (any supported solver).

    The LMI-building functions of the designs take a *space* and ask it for
    variables (:meth:`symmetric`, :meth:`matrix`, :meth:`scalar`) and
    constraints (:meth:`psd`, :meth:`at_least`, :meth:`at_most`; a matrix
    polynomial nonnegative on an interval is
    :func:`crane_control.sos.nonnegative_on`); :class:`StackSpace` answers the same calls with
    NumPy stacks for :meth:`AffineLMIProgram.from_builder`.  So each problem
    is written once and reaches the solver through either backend.

    Examples
    --------
    >>> import cvxpy as cp
    >>> import numpy as np
    >>> from crane_control.lmi import CvxpySpace
    >>> space = CvxpySpace()
    >>> X = space.symmetric(2)
    >>> space.psd(X, 1.0)                                   # X ⪰ I
    >>> problem = cp.Problem(cp.Minimize(cp.trace(X)), space.constraints)
    >>> round(problem.solve(solver="CLARABEL"), 3)
    2.0
    >>> space.value(X).shape
    (2, 2)
    """

    def __init__(self) -> None:
        self.constraints: list = []

    def symmetric(self, n: int):
        """A symmetric ``(n, n)`` variable."""
        return cp.Variable((n, n), symmetric=True)

    def matrix(self, rows: int, cols: int):
        """A ``(rows, cols)`` variable."""
        return cp.Variable((rows, cols))

    def scalar(self, nonneg: bool = True):
        """A scalar variable, ``≥ 0`` unless ``nonneg=False``."""
        return cp.Variable(nonneg=True) if nonneg else cp.Variable()

    def psd(self, F, shift=0.0) -> None:
        """``F - shift I ⪰ 0`` for a symmetric ``F`` (``shift`` a number or a scalar variable)."""
        n = F.shape[-1]
        if n == 1:
            self.constraints.append(F >= shift)
        else:
            self.constraints.append(F - shift * np.eye(n) >> 0)

    def at_least(self, v, bound) -> None:
        """``v ≥ bound`` for a scalar ``v``."""
        self.constraints.append(v >= bound)

    def at_most(self, v, bound) -> None:
        """``v ≤ bound`` for a scalar ``v``."""
        self.constraints.append(v <= bound)

    def value(self, v) -> np.ndarray:
        """The solved value of a variable or expression."""
        return np.asarray(v.value, dtype=float)


class StackSpace:
    """The calls of :class:`CvxpySpace` answered with NumPy stacks of a :class:`VariableStack`.

    Constraints become ``(F, shift)`` blocks (``F - shift I ⪰ 0``; 1x1 blocks
    go to Clarabel's nonnegative cone) and equalities, as
    :meth:`AffineLMIProgram.from_builder` takes them.

    Examples
    --------
    The same problem as in :class:`CvxpySpace`, compiled for Clarabel without cvxpy:

    >>> import numpy as np
    >>> from crane_control.lmi import AffineLMIProgram, StackSpace
    >>> def program(stack):
    ...     space = StackSpace(stack)
    ...     X = space.symmetric(2)
    ...     space.psd(X, 1.0)                               # X ⪰ I
    ...     return np.trace(X, axis1=-2, axis2=-1), space.blocks, space.equalities
    >>> prog = AffineLMIProgram.from_builder(program)
    >>> x, info = prog.solve("trace of X >= I")
    >>> prog.nvar, round(info.optimal_value, 3)
    (3, 2.0)
    """

    def __init__(self, stack: VariableStack) -> None:
        self.stack = stack
        self.blocks: list[tuple[np.ndarray, float]] = []
        self.equalities: list[np.ndarray] = []

    def symmetric(self, n: int) -> np.ndarray:
        return self.stack.symmetric(n)

    def matrix(self, rows: int, cols: int) -> np.ndarray:
        return self.stack.matrix(rows, cols)

    def scalar(self, nonneg: bool = True) -> np.ndarray:
        v = self.stack.scalar()
        if nonneg:
            self.blocks.append((v, 0.0))
        return v

    def psd(self, F, shift=0.0) -> None:
        if isinstance(shift, np.ndarray):  # a variable: it goes into the block, the shift stays 0
            F = F - shift * np.eye(F.shape[-1])
            shift = 0.0
        self.blocks.append((F, float(shift)))

    def at_least(self, v, bound) -> None:
        self.psd(np.reshape(v, (-1, 1, 1)), bound)

    def at_most(self, v, bound) -> None:
        self.psd(np.reshape(bound - np.asarray(v), (-1, 1, 1)), 0.0)

    def value(self, v) -> np.ndarray:
        return np.asarray(v, dtype=float)[0]


class LMISolverWarning(UserWarning):
    """A solver did not call its solution optimal, but the NumPy re-check passed and the solution is kept.

    Examples
    --------
    To refuse a solution that is kept only because it passed the re-check, make
    the warning an error:

    >>> import warnings
    >>> import numpy as np
    >>> J = np.array([[0.0, 1.0], [1.0, 0.0]])
    >>> def build(space):                    # minimise x subject to x I + J ⪰ 0, i.e. x >= 1
    ...     x = space.scalar()
    ...     space.psd(x * np.eye(2) + J)
    ...     return x, x
    >>> from crane_control.lmi import LMISolverWarning, solve_lmi
    >>> issubclass(LMISolverWarning, UserWarning)
    True
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("error", LMISolverWarning)
    ...     sol = solve_lmi(build, recheck=lambda value, x, final: None, what="demo")
    >>> sol.info.status
    'optimal'
    """


#: Relative back-off of the optimum, δ: after the optimising solve a feasibility problem is solved with the
#: objective bounded by its optimum relaxed by δ (for γ: ``γ ≤ (1 + δ) γ*``), see :func:`solve_lmi`.
DEFAULT_BACKOFF = 1e-3

#: Clarabel settings tried in order by :func:`solve_lmi` when a design names none (each stops at a relative
#: gap of 1e-7, enough because every solution is re-checked).  Chordal decomposition is off first: on the
#: H∞ vertex LMIs it ends "AlmostSolved", and on the back-off problem it has returned a point violating the
#: constraints with status "Solved"; some problems (a crane of tonnes) solve only with it.
DEFAULT_ATTEMPTS: tuple[dict, ...] = (
    {"tol_gap_abs": 1e-7, "tol_gap_rel": 1e-7, "chordal_decomposition_enable": False},
    {"tol_gap_abs": 1e-7, "tol_gap_rel": 1e-7},
    {"tol_gap_abs": 1e-7, "tol_gap_rel": 1e-7, "chordal_decomposition_enable": False, "equilibrate_enable": False},
    {"tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "static_regularization_constant": 1e-7},
)


@dataclass(frozen=True, eq=False)
class LMISolution:
    """The accepted solution of :func:`solve_lmi`.

    Attributes
    ----------
    variables : object
        What the build function returned besides the objective, evaluated
        with :meth:`value`.
    space : CvxpySpace or StackSpace
        The space that holds the solved values.
    info : SolveInfo
        The solve whose solution was kept (the back-off solve, when there is one).
    optimum : float
        The objective at the optimising solve (the problem's own units and sense).
    bound : float or None
        The objective bound of the back-off solve (None without back-off).
    backoff : float or None
        The relative back-off δ of the objective used (None when none was done).
    attempts : tuple of str
        Every attempt and its outcome, in order.
    wall_time : float
        Wall time of all solves [s].

    Examples
    --------
    >>> import numpy as np
    >>> J = np.array([[0.0, 1.0], [1.0, 0.0]])
    >>> def build(space):                    # minimise x subject to x I + J ⪰ 0, i.e. x >= 1
    ...     x = space.scalar()
    ...     space.psd(x * np.eye(2) + J)
    ...     return x, x
    >>> from crane_control.lmi import solve_lmi
    >>> sol = solve_lmi(build, recheck=lambda value, x, final: None, what="demo")
    >>> round(sol.optimum, 3), round(sol.bound, 4), sol.backoff
    (1.0, 1.001, 0.001)
    >>> f"{sol.value(sol.variables).item():.2f}"
    '1.00'
    >>> [attempt.split(",")[0] for attempt in sol.attempts]
    ['optimum', 'back-off (objective bound ...)']
    """

    variables: object
    space: object
    info: SolveInfo
    optimum: float
    bound: float | None
    backoff: float | None
    attempts: tuple[str, ...]
    wall_time: float

    def value(self, v) -> np.ndarray:
        """The solved value of a variable or expression of the build."""
        return self.space.value(v)


def _settings_text(opts: dict) -> str:
    return "{" + ", ".join(f"{k}={v!r}" for k, v in opts.items()) + "}"


def _solve_once(build, bound, sense: float, backend: str, solver: str, what: str, opts: dict, compiled: dict):
    """One solve: ``(space, variables, info)``; with ``bound``, the objective is a constraint and 0 is minimised."""
    if backend == "cvxpy":
        # a fresh problem per attempt: cvxpy would hand a retry to its cached solver, whose iterates differ
        space = CvxpySpace()
        objective, variables = build(space)
        if bound is None:
            goal = cp.Minimize(objective) if sense > 0 else cp.Maximize(objective)
        else:
            (space.at_most if sense > 0 else space.at_least)(objective, bound)
            goal = cp.Minimize(0)
        problem = cp.Problem(goal, space.constraints)
        info = solve_problem(problem, solver, what, accept_inaccurate=True, **opts)
        if any(v.value is None for v in problem.variables()):
            raise LMIError(f"{what}: solver {solver} returned no values", problem=what, status=info.status,
                           solver=solver)
        return space, variables, info
    if "program" not in compiled:
        def program(stack: VariableStack):
            space = StackSpace(stack)
            objective, _ = build(space)
            if bound is None:
                return sense * np.asarray(objective, dtype=float).reshape(-1), space.blocks, space.equalities
            (space.at_most if sense > 0 else space.at_least)(objective, bound)
            return 0.0, space.blocks, space.equalities

        compiled["program"] = AffineLMIProgram.from_builder(program)
    x, info = compiled["program"].solve(what, accept_inaccurate=True, **opts)
    space = StackSpace(VariableStack(x[None, :]))
    objective, variables = build(space)
    value = float(np.asarray(objective, dtype=float).reshape(-1)[0])
    info = SolveInfo(solver=info.solver, status=info.status, optimal_value=value, solve_time=info.solve_time,
                     iterations=info.iterations)
    return space, variables, info


def _solve_phase(build, bound, sense, backend, solver, what, attempts, recheck, log):
    """Try the attempts in order until one's solution passes ``recheck``; raise naming every attempt."""
    phase = "optimum" if bound is None else f"back-off (objective bound {bound:.9g})"
    compiled: dict = {}
    infeasible = 0
    for opts in attempts:
        head = f"{phase}, {solver} {_settings_text(opts)}"
        try:
            space, variables, info = _solve_once(build, bound, sense, backend, solver, what, opts, compiled)
        except LMIInfeasibleError as exc:
            log.append(f"{head}: {exc.status}")
            if exc.status == cp.INFEASIBLE:  # a certain verdict; another setting cannot change it
                raise LMIInfeasibleError(f"{what}: the LMIs are infeasible (solver {solver}: {exc.status}; "
                                         + "; ".join(log) + ")", problem=what, status=exc.status,
                                         solver=solver) from exc
            infeasible += 1
            continue
        except LMIError as exc:
            log.append(f"{head}: {exc.status or 'error'} ({exc})")
            continue
        why = recheck(lambda v, _s=space: _s.value(v), variables, final=bound is not None)
        if why is None:
            log.append(f"{head}: {info.status}, re-check passed")
            return space, variables, info
        log.append(f"{head}: {info.status}, re-check failed: {why}")
    if infeasible:
        raise LMIInfeasibleError(
            f"{what}: the LMIs are infeasible: the solver reported infeasibility and no attempt gave a solution "
            "that passes the NumPy re-check (" + "; ".join(log) + ")",
            problem=what, status=cp.INFEASIBLE_INACCURATE, solver=solver)
    raise LMIError(f"{what}: no attempt gave a solution that passes the NumPy re-check (" + "; ".join(log) + ")",
                   problem=what, status="check failed", solver=solver)


def check_backoff(backoff) -> float | None:
    """A design's ``backoff=`` as a float in (0, 1), or None; ``ValueError`` naming the value and what is valid.

    The relative back-off δ of γ (or of an H2 bound) that ``design_hinf``, ``certify_lpv`` and ``design_lpv``
    take; :func:`solve_lmi` receives the objective's relaxation derived from it.

    Examples
    --------
    >>> from crane_control.lmi import check_backoff
    >>> check_backoff(1e-3), check_backoff(None)
    (0.001, None)
    >>> check_backoff(2.0)
    Traceback (most recent call last):
        ...
    ValueError: backoff = 2.0 is invalid: give a relative back-off δ in (0, 1) (e.g. 1e-3), ...
    """
    if backoff is None:
        return None
    if isinstance(backoff, bool) or not isinstance(backoff, (int, float)) or not (math.isfinite(backoff)
                                                                                 and 0.0 < backoff < 1.0):
        raise ValueError(f"backoff = {backoff!r} is invalid: give a relative back-off δ in (0, 1) (e.g. 1e-3), "
                         "or None for the optimum itself")
    return float(backoff)


def solve_lmi(build, *, recheck, what: str, solver: str | None = None, backend: str = "auto",
              maximise: bool = False, backoff: float | None = DEFAULT_BACKOFF,
              attempts=None) -> LMISolution:
    """Solve an LMI problem so that its NumPy re-check, not the solver's status, decides.

    Parameters
    ----------
    build : callable
        ``build(space) -> (objective, variables)``: takes its variables from
        ``space`` (:class:`CvxpySpace` or :class:`StackSpace`, always in the
        same order) and adds its constraints there; ``objective`` is a scalar
        expression, affine in the variables.
    recheck : callable
        ``recheck(value, variables, final) -> str | None``: ``None`` when the
        solution ``value(v)`` passes the caller's NumPy re-check (``final``
        is True for the solution to be kept, which should pass with the
        problem's margins; False for the optimising solve, whose solution
        only has to be a valid certificate), else the reason it fails.
    what : str
        The problem's name, for messages.
    solver : str or None
        Solver (:func:`resolve_solver`).
    backend : {"auto", "direct", "cvxpy"}
        :func:`resolve_backend`.
    maximise : bool
        Maximise the objective instead of minimising it.
    backoff : float or None
        Relative back-off δ > 0 of the objective: after the optimum ``f*``,
        a feasibility problem with the objective bounded by
        ``f* + δ |f*|`` (``f* - δ |f*|`` when maximising) is solved and its
        solution kept.  None keeps the optimising solution.
    attempts : sequence of dict or None
        Solver settings tried in order (:data:`DEFAULT_ATTEMPTS` for
        Clarabel; ``[{}]`` for another solver).

    Returns
    -------
    LMISolution

    Raises
    ------
    LMIInfeasibleError
        The solver reports the problem infeasible with certainty, or reports
        infeasibility and no attempt gave a solution that passes the re-check.
    LMIError
        No attempt gave a solution that passes the re-check; the message
        names every attempt and why it failed.

    Warns
    -----
    LMISolverWarning
        The kept solution's status is ``optimal_inaccurate`` (it passed the
        re-check).

    Notes
    -----
    An optimum of an LMI problem lies on the boundary of the feasible set,
    where the solver's last digits decide whether a strict inequality holds:
    a minor solver release can turn a design into an error.  So the status
    does not decide: every solution with status optimal or
    ``optimal_inaccurate`` is re-checked, a failed attempt is followed by the
    next setting, and only when every attempt fails is an error raised.
    The back-off then moves away from the boundary: with the objective fixed
    within δ of its optimum and nothing to optimise, an interior-point solver
    ends near the analytic centre of what remains, a strictly feasible point
    whose constraints all hold with slack (boundedness permitting), so the
    re-check passes whatever the solver's last digits.  The certificate is
    the optimum's up to δ.

    Examples
    --------
    The Lyapunov matrix of smallest condition number for the LQR servo loop at
    ``l = 0.4`` m, written once and solved by either backend; the re-check with
    NumPy eigenvalues decides whether a solution is kept:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.lmi import max_eig, min_eig, solve_lmi, sym
    >>> A_s, B_s = cc.servo_matrices(None, 0.4)[:2]
    >>> A_cl = A_s + B_s @ cc.lqr_integral_gain().K
    >>> def build(space):                    # I ⪯ P ⪯ t I, A_clᵀP + P A_cl ⪯ -1e-6 I, minimise t
    ...     t, P = space.scalar(nonneg=False), space.symmetric(5)
    ...     space.psd(P - np.eye(5))
    ...     space.psd(t * np.eye(5) - P)
    ...     space.psd(-sym(P @ A_cl + A_cl.T @ P), 1e-6)
    ...     return t, P
    >>> def recheck(value, P, final):
    ...     Pv = value(P)
    ...     return None if min_eig(Pv) > 0 and max_eig(Pv @ A_cl + A_cl.T @ Pv) < 0 else "not a Lyapunov matrix"
    >>> direct = solve_lmi(build, recheck=recheck, what="Lyapunov")
    >>> viacvx = solve_lmi(build, recheck=recheck, what="Lyapunov", backend="cvxpy")
    >>> direct.info.solver, bool(np.isclose(direct.optimum, viacvx.optimum, rtol=1e-5))
    ('CLARABEL', True)
    """
    name = resolve_solver(solver)
    backend = resolve_backend(backend, name)
    if attempts is None:
        attempts = DEFAULT_ATTEMPTS if name == "CLARABEL" else ({},)
    attempts = [dict(o) for o in attempts]
    if not attempts:
        raise ValueError("attempts is empty: give at least one dict of solver settings")
    # the objective's relaxation (a design's δ of γ arrives as (1 + δ)² - 1, which may exceed 1): any value > 0
    if backoff is not None and (isinstance(backoff, bool) or not isinstance(backoff, (int, float))
                                or not (math.isfinite(backoff) and backoff > 0)):
        raise ValueError(f"backoff = {backoff!r} is invalid: give a relative back-off > 0 (e.g. 1e-3) or None")
    sense = -1.0 if maximise else 1.0
    log: list[str] = []
    t0 = time.perf_counter()
    space, variables, info = _solve_phase(build, None, sense, backend, name, what, attempts, recheck, log)
    optimum = info.optimal_value
    if backoff is None:
        why = recheck(space.value, variables, final=True)
        if why is not None:
            raise LMIError(f"{what}: the optimum fails the final NumPy re-check: {why} (" + "; ".join(log) + ")",
                           problem=what, status="check failed", solver=name)
        bound = None
    else:
        bound = optimum + sense * float(backoff) * abs(optimum)
        try:
            space, variables, info = _solve_phase(build, bound, sense, backend, name, what, attempts, recheck, log)
        except LMIError as exc:
            # the optimum's own solution may still be a certificate (on the boundary): keep it, and say so
            why = recheck(space.value, variables, final=True)
            if isinstance(exc, LMIInfeasibleError) and exc.status == cp.INFEASIBLE or why is not None:
                raise
            warnings.warn(f"{what}: the back-off by {backoff:g} failed ({exc}); the optimum passes the NumPy "
                          "re-check and is kept, on the boundary of feasibility", LMISolverWarning, stacklevel=2)
            bound, backoff = None, None
    if info.status != cp.OPTIMAL:
        warnings.warn(f"{what}: solver {name} returned status {info.status!r}; the solution passed the NumPy "
                      "re-check and is kept", LMISolverWarning, stacklevel=2)
    return LMISolution(variables=variables, space=space, info=info, optimum=optimum, bound=bound,
                       backoff=None if backoff is None else float(backoff), attempts=tuple(log),
                       wall_time=time.perf_counter() - t0)
