"""Matrix polynomials in one variable and their sum-of-squares certificates on an interval.

A :class:`MatrixPolynomial` is ``F(s) = Σ_k F_k s^k`` with integer (possibly
negative) powers ``k`` and matrix coefficients that are NumPy arrays or cvxpy
expressions, so the same object describes a numerical matrix function and an
LMI's decision variables.  :func:`nonnegative_on_interval` returns the cvxpy
constraints that make a symmetric ``F(s) ⪰ ε s^{p_min} I`` for EVERY ``s`` in
``[a, b]`` (``0 < a < b``), by a Gram (sum-of-squares) representation; this
is exact in ``s``, not a grid.  :mod:`crane_control.lpv` and
:mod:`crane_control.scheduled_mrac` build their rope-length-dependent
inequalities with it.

References: the matrix Lukács/Markov representation of matrix polynomials
nonnegative on an interval and its Gram-matrix LMI are those of Y. Genin,
Y. Hachez, Yu. Nesterov and P. Van Dooren, "Optimization problems over
positive pseudopolynomial matrices", SIAM J. Matrix Anal. Appl. 25 (2003);
see also C. W. Scherer and C. W. J. Hol, "Matrix sum-of-squares relaxations
for robust semi-definite programs", Math. Program. 107 (2006).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .lmi import CvxpySpace, LMIError, StackSpace, bmat

if TYPE_CHECKING:
    import cvxpy as cp
else:  # imported on first use: a certificate solve, not `import crane_control`
    from ._lazy import cvxpy as cp

__all__ = ["MatrixPolynomial", "block_matrix", "nonnegative_on_interval", "interval_gram_conditions", "nonnegative_on"]


def _is_stack(v) -> bool:
    return isinstance(v, np.ndarray) and v.ndim > 2


def _t(v):
    """Transpose of a coefficient: the last two axes of a NumPy stack, else ``.T``."""
    return np.swapaxes(v, -1, -2) if _is_stack(v) else v.T


class MatrixPolynomial:
    """``F(s) = Σ_k c_k s^k`` with matrix coefficients (ndarray or cvxpy expressions) of one shape.

    A coefficient may also be a stack of matrices ``(k, r, c)`` (an affine
    function evaluated at ``k`` points, see
    :class:`~crane_control.lmi.VariableStack`); the arithmetic broadcasts
    over the stack, and ``shape`` is that of one matrix.

    Parameters
    ----------
    coeffs : dict[int, array or cvxpy expression]
        Coefficient of each power ``k`` (negative powers allowed: a Laurent polynomial).
    shape : (int, int)
        Shape of every coefficient.

    Examples
    --------
    ``F(s) = I/s + I + s J`` with ``J = [[0, 1], [1, 0]]``:

    >>> import numpy as np
    >>> from crane_control.sos import MatrixPolynomial
    >>> I, J = np.eye(2), np.array([[0.0, 1.0], [1.0, 0.0]])
    >>> F = MatrixPolynomial({-1: I, 0: I, 1: J}, (2, 2))
    >>> F.powers, F(2.0).tolist()
    ((-1, 1), [[1.5, 2.0], [2.0, 1.5]])
    >>> F.deriv()(2.0).tolist()                             # J - I / s^2
    [[-0.25, 1.0], [1.0, -0.25]]
    """

    def __init__(self, coeffs: dict[int, Any], shape: tuple[int, int]) -> None:
        self.c = {int(k): v for k, v in coeffs.items()}
        self.shape = (int(shape[0]), int(shape[1]))

    @classmethod
    def const(cls, M) -> MatrixPolynomial:
        """The constant polynomial ``M``."""
        M = np.atleast_2d(M)
        return cls({0: M}, M.shape)

    @classmethod
    def zero(cls, shape) -> MatrixPolynomial:
        return cls({}, shape)

    def __add__(self, other: MatrixPolynomial) -> MatrixPolynomial:
        if other.shape != self.shape:
            raise ValueError(f"cannot add polynomials of shapes {self.shape} and {other.shape}")
        out = dict(self.c)
        for k, v in other.c.items():
            out[k] = out[k] + v if k in out else v
        return MatrixPolynomial(out, self.shape)

    def __neg__(self) -> MatrixPolynomial:
        return MatrixPolynomial({k: -v for k, v in self.c.items()}, self.shape)

    def __sub__(self, other: MatrixPolynomial) -> MatrixPolynomial:
        return self + (-other)

    def scale(self, a) -> MatrixPolynomial:
        """``a F(s)`` for a scalar (number or cvxpy scalar expression) ``a``."""
        return MatrixPolynomial({k: a * v for k, v in self.c.items()}, self.shape)

    def __matmul__(self, other: MatrixPolynomial) -> MatrixPolynomial:
        if self.shape[1] != other.shape[0]:
            raise ValueError(f"cannot multiply polynomials of shapes {self.shape} and {other.shape}")
        out: dict[int, Any] = {}
        for i, a in self.c.items():
            for j, b in other.c.items():
                term = a @ b
                out[i + j] = out[i + j] + term if i + j in out else term
        return MatrixPolynomial(out, (self.shape[0], other.shape[1]))

    @property
    def T(self) -> MatrixPolynomial:
        return MatrixPolynomial({k: _t(v) for k, v in self.c.items()}, (self.shape[1], self.shape[0]))

    def deriv(self) -> MatrixPolynomial:
        """``dF/ds``."""
        return MatrixPolynomial({k - 1: k * v for k, v in self.c.items() if k != 0}, self.shape)

    def __call__(self, s: float) -> np.ndarray:
        """``F(s)`` as an ndarray (cvxpy coefficients must have been solved: their ``.value`` is used)."""
        out = np.zeros(self.shape)
        for k, v in self.c.items():
            val = v.value if isinstance(v, cp.Expression) else v
            out = out + np.asarray(val, dtype=float) * s**k
        return out

    def value(self) -> MatrixPolynomial:
        """The same polynomial with every cvxpy coefficient replaced by its solved value."""
        return MatrixPolynomial({k: np.asarray(v.value if isinstance(v, cp.Expression) else v, dtype=float)
                                 for k, v in self.c.items()}, self.shape)

    @property
    def powers(self) -> tuple[int, int]:
        """``(lowest, highest)`` power present."""
        if not self.c:
            raise ValueError("the zero polynomial has no powers")
        return min(self.c), max(self.c)


def block_matrix(rows: list[list[MatrixPolynomial]]) -> MatrixPolynomial:
    """Block matrix of polynomials, coefficient by coefficient (:func:`~crane_control.lmi.bmat` of each power).

    ``cvxpy.bmat`` where a cvxpy expression is among the blocks, else ``numpy.block`` (broadcast over stacks).

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.sos import MatrixPolynomial, block_matrix
    >>> A = MatrixPolynomial({0: np.eye(2), 1: np.eye(2)}, (2, 2))     # (1 + s) I
    >>> b = MatrixPolynomial({-1: np.ones((2, 1))}, (2, 1))            # [1, 1]ᵀ / s
    >>> M = block_matrix([[A, b], [b.T, MatrixPolynomial.const(np.array([[4.0]]))]])
    >>> M.shape, M.powers
    ((3, 3), (-1, 1))
    >>> M(2.0).tolist()
    [[3.0, 0.0, 0.5], [0.0, 3.0, 0.5], [0.5, 0.5, 4.0]]
    """
    ks = sorted({k for row in rows for b in row for k in b.c})
    heights = [row[0].shape[0] for row in rows]
    widths = [b.shape[1] for b in rows[0]]
    out = {}
    for k in ks:
        out[k] = bmat([[b.c.get(k, np.zeros(b.shape)) for b in row] for row in rows])
    return MatrixPolynomial(out, (sum(heights), sum(widths)))


def nonnegative_on_interval(F: MatrixPolynomial, a: float, b: float, margin: float) -> list:
    """Constraints making ``F(s) ⪰ margin s^{p_min} I`` for every ``s ∈ [a, b]``, ``0 < a < b``.

    Parameters
    ----------
    F : MatrixPolynomial
        Square, symmetric coefficients (cvxpy expressions or arrays).
    a, b : float
        The interval.
    margin : float
        Strictness ``ε ≥ 0``.

    Returns
    -------
    list of cvxpy constraints
        Gram matrices ``Q ⪰ 0`` and the coefficient identities.

    Notes
    -----
    ``G(s) = s^{-p_min} F(s)`` is a matrix polynomial of degree ``D``
    (``s^{-p_min} > 0`` on the interval, so ``G ⪰ εI ⇔ F ⪰ ε s^{p_min} I``).
    Matrix Lukács/Markov form: ``D = 2d``: ``G - εI = S0 + (s-a)(b-s) S1``
    with ``S0`` of degree ``2d`` and ``S1`` of degree ``2d-2``;
    ``D = 2d+1``: ``G - εI = (s-a) S0 + (b-s) S1``, both of degree ``2d``.
    Each ``S`` is ``Z(s)ᵀ Q Z(s)``, ``Z = [I, sI, ..., s^d I]``, ``Q ⪰ 0``
    (Gram matrix).  Every term is ``⪰ 0`` on ``[a, b]``, so feasibility is a
    proof for every ``s`` in the interval; for matrix polynomials on an
    interval the representation is also necessary (Genin et al. 2003).

    Examples
    --------
    The largest ``c`` with ``[[s, 1], [1, s]] ⪰ c I`` for every ``s`` in [2, 3] is
    1 (the smallest eigenvalue is ``s - 1``), proved exactly in ``s``:

    >>> import cvxpy as cp
    >>> import numpy as np
    >>> from crane_control.sos import MatrixPolynomial, nonnegative_on_interval
    >>> c = cp.Variable()
    >>> J = np.array([[0.0, 1.0], [1.0, 0.0]])
    >>> F = MatrixPolynomial({0: J - c * np.eye(2), 1: np.eye(2)}, (2, 2))
    >>> problem = cp.Problem(cp.Maximize(c), nonnegative_on_interval(F, 2.0, 3.0, 0.0))
    >>> round(problem.solve(solver="CLARABEL"), 3)
    1.0
    """
    grams, diffs = _gram_identity(F, a, b, margin, lambda size: cp.Variable((size, size), PSD=True))
    m = F.shape[0]
    iu = np.triu_indices(m)
    cons = []
    for diff in diffs:
        if isinstance(diff, cp.Expression):
            cons.append(diff[iu] == 0)
        elif np.any(np.abs(diff) > 0):
            raise LMIError("internal: a constant coefficient has no Gram term to match")
    return cons


def interval_gram_conditions(F: MatrixPolynomial, a: float, b: float, margin: float, new_gram):
    """:func:`nonnegative_on_interval` for coefficients that are NumPy stacks (a compiled program).

    Parameters
    ----------
    F : MatrixPolynomial
        Square, symmetric coefficients: arrays or stacks ``(k, m, m)``.
    a, b, margin : float
        As in :func:`nonnegative_on_interval`.
    new_gram : callable
        ``new_gram(size)``: a fresh symmetric ``(size, size)`` variable (a
        stack, e.g. :meth:`~crane_control.lmi.VariableStack.symmetric`).

    Returns
    -------
    grams : list of ndarray
        The Gram matrices, each to be made ``⪰ 0``.
    equalities : list of ndarray
        Upper triangles ``(k, m(m+1)/2)`` of the coefficient identities, each ``= 0``.

    Notes
    -----
    The same representation, Gram matrices and identities in the same order
    as :func:`nonnegative_on_interval` builds with cvxpy.

    Examples
    --------
    The problem of :func:`nonnegative_on_interval`, compiled for Clarabel from
    NumPy stacks:

    >>> import numpy as np
    >>> from crane_control.lmi import AffineLMIProgram
    >>> from crane_control.sos import MatrixPolynomial, interval_gram_conditions
    >>> J = np.array([[0.0, 1.0], [1.0, 0.0]])
    >>> def program(stack):
    ...     c = stack.scalar()
    ...     F = MatrixPolynomial({0: J - c * np.eye(2), 1: np.eye(2)}, (2, 2))
    ...     grams, equalities = interval_gram_conditions(F, 2.0, 3.0, 0.0, stack.symmetric)
    ...     return -c, [(Q, 0.0) for Q in grams], equalities
    >>> x, info = AffineLMIProgram.from_builder(program).solve("margin")
    >>> round(float(x[0]), 3)
    1.0
    """
    grams, diffs = _gram_identity(F, a, b, margin, new_gram)
    r, c = np.triu_indices(F.shape[0])
    return grams, [np.asarray(d)[..., r, c] for d in diffs]


def _gram_identity(F: MatrixPolynomial, a: float, b: float, margin: float, new_gram):
    """Gram matrices and the per-power differences ``G_k - (Gram terms)_k`` (zero when the identity holds)."""
    if not 0.0 < a < b:
        raise ValueError(f"the interval [{a!r}, {b!r}] is invalid: it needs 0 < a < b")
    if F.shape[0] != F.shape[1]:
        raise ValueError(f"F must be square, got shape {F.shape}")
    lo, hi = F.powers
    m = F.shape[0]
    D = hi - lo
    G = {k - lo: v for k, v in F.c.items()}
    G[0] = G.get(0, 0) - margin * np.eye(m)
    grams = []
    terms: dict[int, Any] = {}

    def add(k, expr):
        terms[k] = terms[k] + expr if k in terms else expr

    def gram(deg_half: int, multiplier: dict[int, float]):
        Q = new_gram(m * (deg_half + 1))
        grams.append(Q)
        for i in range(deg_half + 1):
            for j in range(deg_half + 1):
                rows, cols = slice(i * m, (i + 1) * m), slice(j * m, (j + 1) * m)
                blk = Q[..., rows, cols] if _is_stack(Q) else Q[rows, cols]
                for p, c in multiplier.items():
                    add(i + j + p, c * blk)

    if D % 2 == 0:
        d = D // 2
        gram(d, {0: 1.0})
        if d >= 1:
            gram(d - 1, {0: -a * b, 1: a + b, 2: -1.0})
    else:
        d = (D - 1) // 2
        gram(d, {0: -a, 1: 1.0})
        gram(d, {0: b, 1: -1.0})
    diffs = [G.get(k, np.zeros((m, m))) - terms.get(k, np.zeros((m, m))) for k in range(D + 1)]
    return grams, diffs


def nonnegative_on(space: CvxpySpace | StackSpace, F: MatrixPolynomial, a: float, b: float, margin: float) -> None:
    """Add ``F(s) ⪰ margin s^{p_min} I`` for every ``s`` in ``[a, b]`` to an LMI space of :mod:`crane_control.lmi`.

    Parameters
    ----------
    space : CvxpySpace or StackSpace
        The backend the problem is written against.
    F : MatrixPolynomial
        Symmetric, its coefficients the space's variables or constants.
    a, b : float
        The interval, ``0 < a < b``.
    margin : float
        ``ε >= 0``.

    Notes
    -----
    A :class:`~crane_control.lmi.CvxpySpace` gets the cvxpy constraints of
    :func:`nonnegative_on_interval`; a :class:`~crane_control.lmi.StackSpace`
    the Gram blocks and coefficient equalities of
    :func:`interval_gram_conditions`, with its own symmetric variables.  Both
    are the same sum-of-squares certificate (Genin et al. 2003).

    Examples
    --------
    ``s + 0.04/s - t ⪰ 0`` on ``[0.1, 0.7]`` is largest at ``t = 0.4`` (at ``s = 0.2``):

    >>> import cvxpy as cp
    >>> import numpy as np
    >>> from crane_control.lmi import CvxpySpace
    >>> from crane_control.sos import MatrixPolynomial, nonnegative_on
    >>> space = CvxpySpace()
    >>> t = space.scalar(nonneg=False)
    >>> F = MatrixPolynomial({-1: np.array([[0.04]]), 0: cp.reshape(-t, (1, 1)), 1: np.array([[1.0]])}, (1, 1))
    >>> nonnegative_on(space, F, 0.1, 0.7, 0.0)
    >>> round(cp.Problem(cp.Maximize(t), space.constraints).solve(solver="CLARABEL"), 4)
    0.4
    """
    if isinstance(space, CvxpySpace):
        space.constraints += nonnegative_on_interval(F, a, b, margin)
    elif isinstance(space, StackSpace):
        grams, eqs = interval_gram_conditions(F, a, b, margin, space.stack.symmetric)
        space.blocks += [(Q, 0.0) for Q in grams]
        space.equalities += eqs
    else:
        raise TypeError(f"space must be a crane_control.lmi CvxpySpace or StackSpace, got {type(space).__name__}")
