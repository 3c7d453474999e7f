"""Model reference adaptive control with σ-modification, eqs. (17)-(28).

The adaptive compensator of the paper's section 3.2 cancels the matched
friction that the robust H∞ servo (:mod:`crane_control.hinf`) leaves::

    x_s' = A_s(l) x_s + B_s(l) (u + W^T φ(x_s))                 (17)
    u    = K x_s - u_ad,   u_ad = Ŵ^T φ(x_s)                      (18), (19)
    φ    = [-|x_e| tanh(f_cv k_tj x_e), -tanh(f_cv ξ'), -ξ']^T    (20)
    x_r' = A_rm(l) x_r + B_rm r,  A_rm = A_s + B_s K, B_rm = e_5  (21)
    Ŵ'   = -Γ φ (e_t^T P B_s(l)) - σ Ŵ,   e_t = x_r - x_s          (22)
    P > 0,  He{P A_rm(θ)} < 0 at the polytope vertices           (23)

and Theorem 2 (eqs. (26)-(28)): ``X > 0`` with ``He{X Ā(θ, φ)} < 0`` over the
vertices of θ and of the box Φ of basis-function values, where
``ζ = [e_t; W̃]``, ``W̃ = Ŵ - W`` and::

    Ā = [[A_rm(θ),            B_s(θ) φ^T],
         [-Γ φ B_s(θ)^T P,    -σ I      ]]

What this module provides:

* :func:`basis_functions` and :func:`adaptive_signal`: φ (20) and ``u_ad``
  (19) on arrays (wrappers of the scalar
  :func:`crane_control.equations.basis_functions`);
* :func:`design_mrac`: P from (23) by LMI (cvxpy) with a NumPy re-check at
  the vertices and on a dense rope-length grid, default adaptive gains, and
  the Theorem 2 certificate, both as a vertex LMI with ``X`` a decision
  variable and as the structural certificate ``X = blkdiag(P, Γ^{-1})``;
* the blocks (:func:`~crane_control.reference_model` and
  :func:`~crane_control.adaptive_law`) live in :mod:`crane_control.blocks`
  with the other controller blocks.

The H∞ design is duck-typed: :func:`design_mrac` needs only an object with
attributes ``K`` (1x5, ``u_rc = K x_s``), ``crane``
(:class:`~crane_control.CraneParameters`), ``l_range`` (``(l_min, l_max)``
[m]) and ``polytope`` (``"affine"`` or ``"paper"``), such as
:class:`crane_control.hinf.HinfDesign`.
"""

from __future__ import annotations

import dataclasses
import html
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import equations as eq
from ._validation import crane_parameters, gamma_diagonal, positive_real
from .certificates import Check, MracCertificate
from .linear import (
    POLYTOPES,
    ServoAffineTerms,
    check_l_range,
    polytope_vertices,
    servo_affine_terms,
    servo_matrices,
    servo_matrices_stack,
    tracked_of,
)
from .lmi import (
    DEFAULT_BACKOFF,
    LMIError,
    LMIInfeasibleError,
    he,
    max_eig,
    max_eigs,
    min_eig,
    resolve_backend,
    resolve_solver,
    solve_lmi,
    sym,
)
from .parameters import CraneParameters

__all__ = [
    "ADAPTIVE_LAWS",
    "DEFAULT_F_CV",
    "DEFAULT_SIGMA",
    "DEFAULT_ADAPTATION_TIME",
    "PhiBounds",
    "MracCertificate",
    "MracDesign",
    "basis_functions",
    "adaptive_signal",
    "ideal_weights",
    "servo_affine_terms",
    "theta_vertices",
    "default_adaptive_gain",
    "design_mrac",
]

#: Names accepted by ``adaptive_law(law=...)`` (defined with the laws, in :mod:`crane_control.equations`).
ADAPTIVE_LAWS = eq.ADAPTIVE_LAWS

#: Coefficient of the tanh basis functions (paper, section 4).
DEFAULT_F_CV = 1e4

#: Default σ-modification gain [1/s].  The leakage time constant 1/σ = 20 s
#: is twice the 10 s scenario horizon, so it barely biases Ŵ during a
#: transfer, yet it bounds Ŵ under non-parametric disturbances.
DEFAULT_SIGMA = 0.05

#: Default (nominal, quasi-static) adaptation time τ_ad [s] used to size Γ (see :func:`design_mrac`).
DEFAULT_ADAPTATION_TIME = 0.01

#: Default e-modification gain σ_e [1/A] (relative bias σ_e |W| ≈ 4 % on W_2).
DEFAULT_SIGMA_E = 0.05

#: Default projection tolerance ε of the smooth projection operator.
DEFAULT_PROJ_EPS = 0.1

_SERVO_NAMES = [f"x_s[{i}]" for i in range(5)]
_REF_NAMES = [f"x_r[{i}]" for i in range(5)]
_W_NAMES = [f"W_hat[{i}]" for i in range(3)]

# ---------------------------------------------------------------------------
# validation helpers
# ---------------------------------------------------------------------------
def _check_K(K: Any) -> np.ndarray:
    try:
        arr = np.asarray(K, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"K must be a real 1x5 array (u_rc = K x_s), got {K!r}") from None
    if arr.shape not in ((1, 5), (5,)):
        raise ValueError(f"K must have shape (1, 5) (u_rc = K x_s, x_s has 5 states); got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"K must be finite, got {arr.tolist()}")
    return arr.reshape(1, 5)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


# ---------------------------------------------------------------------------
# basis functions, eq. (20), and the adaptive signal, eq. (19)
# ---------------------------------------------------------------------------
_basis_vec = np.vectorize(eq.basis_functions, otypes=[float, float, float])


def basis_functions(
    x_s: Any, f_cv: float = DEFAULT_F_CV, crane: CraneParameters | None = None
) -> np.ndarray:
    """Basis functions φ(x_s) of the adaptive law, eq. (20).

    Parameters
    ----------
    x_s : array_like, shape (5,) or (5, N)
        Servo state ``[ξ, γ, ξ', γ', x_e]`` (or a trajectory of it, one
        column per time, as in ``TimeResponseData.states``).
    f_cv : float
        Coefficient of the tanh approximations of the signum functions.
    crane : CraneParameters, optional
        Supplies ``k_tj`` (defaults when None).

    Returns
    -------
    ndarray, shape (3,) or (3, N)
        ``[φ1, φ2, φ3] = [-|x_e| tanh(f_cv k_tj x_e), -tanh(f_cv ξ'), -ξ']``.

    Notes
    -----
    Eq. (20).  φ1 replaces ``-sgn(F_total) min(|F_total|, f_s)`` in stick,
    φ2 replaces ``-sgn(ξ')`` and φ3 is the viscous regressor in slip.  The
    values come from the scalar :func:`crane_control.equations.basis_functions`
    that the blocks and the fused kernel use.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> x_s = np.array([0.1, 0.0, 0.2, 0.0, 0.01])      # [xi, gamma, xi_dot, gamma_dot, x_e]
    >>> np.round(cc.basis_functions(x_s), 3).tolist()
    [-0.01, -1.0, -0.2]
    >>> cc.basis_functions(np.zeros((5, 4))).shape            # a trajectory, one column per time
    (3, 4)
    """
    p = crane_parameters(crane, "crane")
    f_cv = positive_real(f_cv, "f_cv")
    x = np.asarray(x_s, dtype=float)
    if x.shape[:1] != (5,):
        raise ValueError(f"x_s must have 5 rows [xi, gamma, xi_dot, gamma_dot, x_e]; got shape {x.shape}")
    return np.stack(_basis_vec(f_cv, p.k_tj, x[4], x[2]))


def adaptive_signal(
    W_hat: Any, x_s: Any, f_cv: float = DEFAULT_F_CV, crane: CraneParameters | None = None
) -> np.ndarray:
    """Adaptive signal ``u_ad = Ŵ^T φ(x_s)`` [A], eq. (19).

    ``W_hat`` is (3,) or (3, N) (one column per time, matching ``x_s``).

    Examples
    --------
    With the ideal weights the adaptive signal cancels the slip friction
    ``f_c + f_v ξ'`` (in amperes):

    >>> import numpy as np
    >>> import crane_control as cc
    >>> crane = cc.CraneParameters()
    >>> x_s = np.array([0.1, 0.0, 0.2, 0.0, 0.01])      # sliding at 0.2 m/s
    >>> u_ad = cc.adaptive_signal(cc.ideal_weights(crane), x_s, 1e4, crane)
    >>> round(u_ad, 3), round(-(crane.f_c + crane.f_v * 0.2) / crane.k_tj, 3)
    (-1.235, -1.235)
    """
    phi = basis_functions(x_s, f_cv, crane)
    W = np.asarray(W_hat, dtype=float)
    if W.shape[:1] != (3,):
        raise ValueError(f"W_hat must have 3 rows; got shape {W.shape}")
    if W.ndim == 1 and phi.ndim > 1:
        W = W.reshape((3,) + (1,) * (phi.ndim - 1))
    if W.ndim == 1:
        return float(W @ phi)
    return np.sum(W * phi, axis=0)


def ideal_weights(crane: CraneParameters | None = None) -> np.ndarray:
    """Ideal weights ``W*`` that represent slip friction exactly: ``[0, f_c/k_tj, f_v/k_tj]``.

    Notes
    -----
    In slip ``-F_n = -f_c sgn(ξ') - f_v ξ' = k_tj (W_2 φ2 + W_3 φ3)`` with
    ``tanh(f_cv ξ') ≈ sgn(ξ')``, so ``W_2 = f_c/k_tj`` and ``W_3 = f_v/k_tj``
    [A].  The stick term has no ideal constant weight: the stick force is
    ``F_total`` (up to ``f_s``), a function of the whole crane state and the
    current, not a multiple of ``φ1 = -|x_e| tanh(f_cv k_tj x_e)``; φ1 only
    gives the adaptive law a regressor that grows with the integrated error
    while the trolley is stuck.  ``W_1* = 0`` is reported for analysis.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> np.round(cc.ideal_weights(), 3).tolist()           # [0, f_c / k_tj, f_v / k_tj] [A]
    [0.0, 0.79, 2.225]
    """
    p = crane_parameters(crane, "crane")
    return np.array([0.0, p.f_c / p.k_tj, p.f_v / p.k_tj])


# ---------------------------------------------------------------------------
# polytope in (l, 1/l)
# ---------------------------------------------------------------------------
#: The rope-length polytope's vertices (one home: :func:`crane_control.linear.polytope_vertices`).
theta_vertices = polytope_vertices


def _vertex_models(terms: ServoAffineTerms, K: np.ndarray, verts: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for l, rho in verts:
        A, B = terms.A(l, rho), terms.B(rho)
        out.append((A + B @ K, B))
    return out


# ---------------------------------------------------------------------------
# basis-function box Φ
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class PhiBounds:
    """Bounds of the basis functions, the box Φ of Theorem 2.

    Parameters
    ----------
    x_e_max : float
        Bound on the servo integrator ``|x_e|`` [m s]; ``|φ1| <= x_e_max``
        because ``|tanh| <= 1``.  Default 0.5 m s.
    v_max : float
        Bound on the trolley speed ``|ξ'|`` [m/s]; ``|φ3| <= v_max``.
        Default 2 m/s.

    Notes
    -----
    ``φ2 = -tanh(f_cv ξ') ∈ [-1, 1]`` always.  The other two bounds are
    properties of the trajectories, chosen for the paper scenario (section
    4): the load moves 0.6 m in about 1 s along eq. (29), so the trolley's
    peak speed is about 1.2 m/s (``v_max = 2`` m/s leaves margin for the
    swing-damping motion); the servo integrates ``r - x_p`` with
    ``|r - x_p| <= 0.6`` m mostly during the ~1 s transfer, so
    ``|x_e| <= 0.5`` m s.  They can be checked on a simulated trajectory
    with :meth:`contains`.  The structural certificate
    ``X = blkdiag(P, Γ^{-1})`` does not need them (it holds for every φ);
    the vertex LMI with ``X`` free does.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> bounds = cc.PhiBounds()
    >>> bounds.box().tolist()
    [[-0.5, 0.5], [-1.0, 1.0], [-2.0, 2.0]]
    >>> bounds.vertices().shape
    (8, 3)
    >>> bounds.contains(np.array([0.3, 0.0, 1.2, 0.0, 0.2]))
    True
    >>> cc.PhiBounds(v_max=-1.0)
    Traceback (most recent call last):
        ...
    ValueError: PhiBounds.v_max = -1.0 is invalid: it must be finite and > 0
    """

    x_e_max: float = 0.5
    v_max: float = 2.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "x_e_max", positive_real(self.x_e_max, "PhiBounds.x_e_max"))
        object.__setattr__(self, "v_max", positive_real(self.v_max, "PhiBounds.v_max"))

    def box(self) -> np.ndarray:
        """``[[φ1_min, φ1_max], [φ2_min, φ2_max], [φ3_min, φ3_max]]``."""
        return np.array([[-self.x_e_max, self.x_e_max], [-1.0, 1.0], [-self.v_max, self.v_max]])

    def vertices(self) -> np.ndarray:
        """The 8 vertices of Φ, shape (8, 3)."""
        b = self.box()
        return np.array([[b[0, i], b[1, j], b[2, k]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])

    def contains(self, x_s: Any) -> bool:
        """Whether a servo trajectory (5,) or (5, N) stays inside the bounds."""
        x = np.asarray(x_s, dtype=float)
        return bool(np.all(np.abs(x[4]) <= self.x_e_max) and np.all(np.abs(x[2]) <= self.v_max))


def _phi_bounds(value: Any) -> PhiBounds:
    if value is None:
        return PhiBounds()
    if isinstance(value, PhiBounds):
        return value
    if isinstance(value, Mapping):
        return PhiBounds(**value)
    try:
        x_e_max, v_max = value
    except (TypeError, ValueError):
        raise TypeError(
            f"phi_bounds must be a PhiBounds, a dict or a pair (x_e_max, v_max); got {value!r}"
        ) from None
    return PhiBounds(x_e_max, v_max)


def _abar(A_rm: np.ndarray, B: np.ndarray, P: np.ndarray, g: np.ndarray, sigma: float,
          phi: np.ndarray) -> np.ndarray:
    """Ā(θ, φ) of eq. (26)."""
    top = np.hstack([A_rm, B @ phi[None, :]])
    bot = np.hstack([-(g * phi)[:, None] @ (B.T @ P), -sigma * np.eye(3)])
    return np.vstack([top, bot])


# ---------------------------------------------------------------------------
# certificate
# ---------------------------------------------------------------------------
# ---------------------------------------------------------------------------
# the design
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class MracDesign:
    """MRAC design: Lyapunov matrix, adaptive gains and certificate.

    Attributes
    ----------
    K : ndarray (1, 5)
        State-feedback gain of the reference model, ``A_rm = A_s + B_s K``.
    crane : CraneParameters
    l_range : tuple of float
    polytope : {"affine", "paper", "tangent"}
    P : ndarray (5, 5)
        Solution of eq. (23).
    Gamma : ndarray (3, 3)
        Diagonal adaptive gain Γ of eq. (22).
    sigma : float
        σ-modification gain [1/s].
    f_cv : float
        Coefficient of the tanh basis functions.
    sigma_e : float
        e-modification gain (``law="emod"``).
    W_max, proj_eps : float
        Radius and tolerance of the projection operator (``law="projection"``).
    phi_bounds : PhiBounds
        The box Φ of Theorem 2.
    adaptation_time : float or None
        τ_ad used to size the default Γ (None when Γ was given).
    certificate : MracCertificate
    tracked : {"load", "trolley"}
        The servo integrator's position of the reference model (21), that of
        the H∞ design it is built around
        (:func:`~crane_control.linear.servo_matrices`).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> mrac = cc.design_mrac(cc.design_hinf(grid=False))
    >>> mrac.P.shape, mrac.Gamma.shape, mrac.PB.shape
    ((5, 5), (3, 3), (2, 5))
    >>> bool(np.all(np.linalg.eigvals(mrac.A_rm(0.4)).real < 0))    # the reference model (21)
    True
    >>> np.round(mrac.ideal_weights(), 3).tolist()
    [0.0, 0.79, 2.225]
    """

    K: np.ndarray
    crane: CraneParameters
    l_range: tuple[float, float]
    polytope: str
    P: np.ndarray
    Gamma: np.ndarray
    sigma: float
    f_cv: float
    sigma_e: float
    W_max: float
    proj_eps: float
    phi_bounds: PhiBounds
    adaptation_time: float | None
    certificate: MracCertificate = field(repr=False)
    tracked: str = "load"

    @property
    def gamma_s(self) -> np.ndarray:
        """Diagonal ``[γ_s1, γ_s2, γ_s3]`` of Γ."""
        return np.diag(self.Gamma).copy()

    @property
    def PB(self) -> np.ndarray:
        """``[b0 P[:, 2], b0 P[:, 3]]`` (2, 5): ``P B_s(l) = PB[0] + PB[1]/l``."""
        b0 = eq.servo_input_gain(eq.pack_parameters(self.crane))
        return np.ascontiguousarray(b0 * self.P[:, 2:4].T)

    def A_rm(self, l: float) -> np.ndarray:
        """Reference-model matrix ``A_s(l) + B_s(l) K`` (eq. (21))."""
        A, B = servo_matrices(self.crane, l, self.tracked)[:2]
        return A + B @ self.K

    def ideal_weights(self, crane: CraneParameters | None = None) -> np.ndarray:
        """``W* = [0, f_c/k_tj, f_v/k_tj]`` for ``crane`` (default the design's); see :func:`ideal_weights`."""
        return ideal_weights(self.crane if crane is None else crane)

    def check(self, *, P: Any = None, Gamma: Any = None, sigma: float | None = None, X: Any = None,
              n_grid: int | None = None) -> Check:
        """Re-run the NumPy eigenvalue checks of the design, optionally with replaced matrices.

        Parameters
        ----------
        P, Gamma, sigma : optional
            Replace the design's values (e.g. a perturbed P) before checking.
        X : (8, 8) array, optional
            A Theorem 2 matrix to check at the θ x Φ vertices instead of the
            design's vertex-LMI solution.
        n_grid : int, optional
            Grid size (default the design's).

        Returns
        -------
        Check
            See :meth:`MracCertificate.check`; its ``certificate`` is the
            recomputed :class:`MracCertificate` (no LMI is solved).  A ``P``
            that is not positive definite, or an inequality that fails at a
            vertex or grid length, gives ``passed`` False and names where.

        Raises
        ------
        ValueError
            ``P`` is not a symmetric 5x5 matrix, or ``X`` not 8x8.

        Notes
        -----
        Independent of the solver: plain ``numpy.linalg.eigvalsh`` on
        ``He{P A_rm}`` (eq. (23)) and ``He{X Ā(θ, φ)}`` (eq. (28)).
        """
        return _recheck(self, P=P, Gamma=Gamma, sigma=sigma, X=X, n_grid=n_grid).check()

    def summary(self) -> str:
        g = ", ".join(f"{v:.4g}" for v in self.gamma_s)
        head = (f"MracDesign: Γ = diag({g}), σ = {self.sigma:g}, f_cv = {self.f_cv:g}, "
                f"σ_e = {self.sigma_e:g}, W_max = {self.W_max:.3g}, ε = {self.proj_eps:g}\n"
                f"  Φ bounds: |x_e| <= {self.phi_bounds.x_e_max:g} m s, |ξ'| <= {self.phi_bounds.v_max:g} m/s\n"
                f"  eq. (23) and the Theorem 2 LMI: their optima backed off by δ = {DEFAULT_BACKOFF:g} "
                "(cond(P) <= (1 + δ) optimum, margin >= (1 - δ) optimum)")
        return head + "\n" + self.certificate.summary()

    def __str__(self) -> str:
        return self.summary()

    def _repr_html_(self) -> str:
        return "<pre>" + html.escape(self.summary()) + "</pre>"


def _P_lmis(space, A_rms, decay: float):
    """Eq. (23) into ``space``: minimise ``t`` s.t. ``I ⪯ P ⪯ t I``, ``He{P A_rm} + 2αP ⪯ 0``: ``(t, P)``."""
    n = A_rms[0].shape[-1]
    eye = np.eye(n)
    t = space.scalar(nonneg=False)
    P = space.symmetric(n)
    space.psd(P - eye)
    space.psd(t * eye - P)
    for A in A_rms:
        space.psd(-sym(P @ A + A.T @ P + 2 * decay * P))
    return t, P


def _solve_P(models, decay: float, solver: str | None, polytope: str, verts: np.ndarray,
             backend: str = "cvxpy"):
    """Eq. (23) by :func:`~crane_control.lmi.solve_lmi`: ``(P, info)``, ``P`` re-checked with NumPy.

    Kept: ``P ⪰ I/2`` and ``He{P A_rm} + α P ≺ 0`` at every vertex (half the imposed decay margin) for
    the back-off's solution; ``P ≻ 0`` and ``He{P A_rm} ≺ 0`` for the optimum, which only sets its bound.
    """
    A_rms = tuple(A for A, _ in models)
    what = f"MRAC eq. (23) P (polytope {polytope!r}, decay {decay:g})"

    def recheck(value, P, final):
        Pv = sym(value(P))
        floor, alpha = (0.5, 0.5 * decay) if final else (0.0, 0.0)
        if not min_eig(Pv) > floor:
            return f"λmin(P) = {min_eig(Pv):.4g} <= {floor:g}"
        worst = float(max_eigs(he(Pv @ np.stack(A_rms)) + 2 * alpha * Pv).max())
        if not worst < 0.0:
            return f"max λmax(He{{P A_rm}} + {2 * alpha:g} P) = {worst:.4g} >= 0 at a vertex"
        return None

    sol = solve_lmi(lambda space: _P_lmis(space, A_rms, float(decay)), recheck=recheck, what=what,
                    solver=solver, backend=backend)
    return sym(sol.value(sol.variables)), sol.info


# The vertex LMI has large skew-symmetric entries (Γ^{1/2} φ B_s) against a small
# margin; Clarabel's default tolerances then end "optimal_inaccurate".  The attempts are tried
# in order (every solution is re-checked with NumPy eigenvalues at all θ x Φ vertices).
_THEOREM2_ATTEMPTS = (
    {"max_iter": 500, "tol_gap_abs": 1e-7, "tol_gap_rel": 1e-7, "tol_feas": 1e-7},
    {"max_iter": 500, "tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "tol_feas": 1e-6},
)


def _theorem2_lmis(space, ahats, kappa: float):
    """Theorem 2 vertex LMI (scaled coordinates, ``X̂ = blkdiag(X̂1, diag(d))``) into ``space``.

    Maximise ``m`` s.t. ``I ⪯ X̂ ⪯ κ I`` and ``He{X̂ Â} + m I ⪯ 0`` for every ``Â`` of ``ahats`` (one Φ
    vertex of every sign orbit, see :func:`_theorem2_lmi`).  Returns ``(m, (X̂1, d, m))``.
    """
    m = space.scalar(nonneg=False)
    X1 = space.symmetric(5)
    d = [space.scalar(nonneg=False) for _ in range(3)]
    eye = np.eye(8)
    space.psd(X1 - eye[:5, :5])
    for di in d:
        space.at_least(di, 1.0)
    space.psd(kappa * eye[:5, :5] - X1)
    for di in d:
        space.at_most(di, kappa)
    E1 = eye[:, :5]
    Xh = E1 @ X1 @ E1.T + sum(di * np.outer(eye[5 + i], eye[5 + i]) for i, di in enumerate(d))
    for Ah in ahats:
        space.psd(-(sym(Xh @ Ah + Ah.T @ Xh) + m * eye))
    return m, (X1, d, m)


def _blkdiag_x(X1: np.ndarray, d: np.ndarray) -> np.ndarray:
    X = np.zeros((8, 8))
    X[:5, :5] = (X1 + X1.T) / 2
    X[5:, 5:] = np.diag(np.ravel(d))
    return X


def _phi_orbits(phis: np.ndarray) -> np.ndarray:
    """One vertex of every orbit of the Φ vertices under sign flips of single components.

    The vertex set must be closed under them (it is: Φ is a box centred at 0), else ``ValueError``.
    """
    phis = np.asarray(phis, dtype=float)
    members = {tuple(p) for p in phis}
    for phi in phis:
        for j in range(phi.size):
            flipped = phi.copy()
            flipped[j] = -flipped[j]
            if tuple(flipped) not in members:
                raise ValueError(f"the Φ vertices are not symmetric: {flipped} (φ = {phi} with component {j} "
                                 "negated) is missing")
    keep: dict[tuple, np.ndarray] = {}
    for phi in phis:
        keep.setdefault(tuple(np.abs(phi)), phi)
    return np.array(list(keep.values()))


def _theorem2_lmi(models, P, g, sigma, phis, kappa, solver, backend: str = "cvxpy"):
    """Vertex LMI (28) with X free: maximise the margin m.

    Solved in the coordinates ``ζ̂ = T ζ``, ``T = blkdiag(P^{1/2}, Γ^{-1/2})``
    (well conditioned), with ``I <= X̂ <= κ I`` and ``He{X̂ Â_v} <= -m I``;
    returns ``X = T X̂ T`` in the original coordinates, and ``Ā`` at EVERY
    θ x Φ vertex (the certificate re-checks ``X`` at all of them).

    Notes
    -----
    The problem is solved at one Φ vertex per θ vertex with ``X̂ = blkdiag(X̂1, diag(d))``,
    which gives the same optimal margin exactly.  For every sign matrix
    ``S = diag(±1, ±1, ±1)`` and ``D = blkdiag(I_5, S)``,
    ``D Ā(θ, φ) D = Ā(θ, S φ)`` (eq. (26): ``B_s φᵀ S = B_s (Sφ)ᵀ`` and
    ``S Γ φ = Γ S φ`` with Γ diagonal); Φ is a box centred at 0, so ``S``
    maps its vertices onto themselves, and ``T`` commutes with ``D``.  Hence
    if ``X̂`` is feasible with margin m, so is every ``D X̂ D``, and by
    convexity so is their average over the eight ``S``, which is
    ``blkdiag(X̂11, diag(X̂22))``: restricting ``X̂`` to that form loses
    nothing.  For such ``X̂``, ``D X̂ D = X̂`` and
    ``He{X̂ Â(θ, Sφ)} = D He{X̂ Â(θ, φ)} D`` is congruent to the inequality at
    ``φ``, so one vertex of each sign orbit of Φ (one for the box) suffices:
    4 blocks of 8x8 and 18 entries of X̂ instead of 32 blocks and 36
    entries.  The solver may return another point of the optimal face than
    the full problem would (the printed X and its decay bound can differ in
    the last digits; the margin agrees to the solver's tolerance); the
    returned ``X`` is re-checked at all θ x Φ vertices.
    """
    w, V = np.linalg.eigh(P)
    Ph = V @ np.diag(np.sqrt(w)) @ V.T
    Phi = V @ np.diag(1.0 / np.sqrt(w)) @ V.T
    T = np.zeros((8, 8))
    T[:5, :5] = Ph
    T[5:, 5:] = np.diag(1.0 / np.sqrt(g))
    Tinv = np.zeros((8, 8))
    Tinv[:5, :5] = Phi
    Tinv[5:, 5:] = np.diag(np.sqrt(g))
    abars = [_abar(A, B, P, g, sigma, phi) for A, B in models for phi in phis]
    ahats = [T @ _abar(A, B, P, g, sigma, phi) @ Tinv for A, B in models for phi in _phi_orbits(phis)]

    def physical(value, variables):
        X1, d, _ = variables
        Xv = _blkdiag_x(value(X1), np.array([value(di).reshape(-1)[0] for di in d]))
        X = T @ Xv @ T
        return (X + X.T) / 2, Xv

    def recheck(value, variables, final):
        X, Xv = physical(value, variables)
        worst = _lmi_max(X, abars)  # at EVERY θ x Φ vertex, in the original coordinates
        if not (worst < 0.0 and min_eig(X) > 0.0):
            return f"max λmax(He{{X Ā}}) = {worst:.4g}, λmin(X) = {min_eig(X):.4g}"
        return None

    sol = solve_lmi(lambda space: _theorem2_lmis(space, ahats, kappa), recheck=recheck,
                    what="MRAC Theorem 2 vertex LMI (28)", solver=solver, backend=backend, maximise=True,
                    attempts=_THEOREM2_ATTEMPTS if resolve_solver(solver) == "CLARABEL" else None)
    X, Xv = physical(sol.value, sol.variables)
    margin = float(sol.value(sol.variables[2]).reshape(-1)[0])
    return X, abars, margin, float(np.linalg.eigvalsh(Xv).max()), sol.info


def _lmi_max(X: np.ndarray, abars) -> float:
    return float(max_eigs(he(X @ np.stack(abars))).max())


def _vertex_abscissae(models, verts: np.ndarray, polytope: str) -> list[float]:
    """``-max Re λ(A_rm)`` at each vertex; raises when a vertex reference model is not Hurwitz."""
    absc = []
    for (l, rho), (A, _) in zip(verts, models, strict=True):
        a = float(np.linalg.eigvals(A).real.max())
        if not a < 0.0:
            raise LMIInfeasibleError(
                f"MRAC eq. (23): A_rm = A_s + B_s K is not Hurwitz at the vertex (l, 1/l) = ({l:g}, {rho:g}) "
                f"of the {polytope!r} polytope (max Re λ = {a:.4g}); no P > 0 with He{{P A_rm}} < 0 exists. "
                "Use a gain K that stabilises every vertex.",
                problem="MRAC eq. (23)", status="vertex not Hurwitz", vertex=(float(l), float(rho)),
            )
        absc.append(-a)
    return absc


def _solve_P_decay(models, absc, decay, solver, polytope: str, verts: np.ndarray, backend: str = "cvxpy"):
    """Eq. (23) for the requested decay, or the default ``min(0.1, 0.2 min|Re λ|)`` reduced tenfold twice."""
    if decay is None:
        alphas = [min(0.1, 0.2 * min(absc))]
        alphas += [alphas[0] / 10, alphas[0] / 100]
    else:
        alphas = [positive_real(decay, "decay", allow_zero=True)]
    last: LMIError | None = None
    for alpha in alphas:
        try:
            P, info = _solve_P(models, alpha, solver, polytope, verts, backend)
            return P, alpha, info
        except LMIInfeasibleError as exc:
            last = exc
    raise LMIInfeasibleError(
        f"MRAC eq. (23): no common P > 0 with He{{P A_rm}} + 2αP <= 0 at the {len(verts)} vertices "
        f"(l, 1/l) = {[tuple(round(float(v), 4) for v in vt) for vt in verts]} of the {polytope!r} polytope "
        f"for decay α in {alphas} (solver: {last.status if last else '?'}); every vertex is Hurwitz "
        "but they share no quadratic Lyapunov function.",
        problem="MRAC eq. (23)", status=last.status if last else "", solver=last.solver if last else "",
    ) from last


def default_adaptive_gain(A_rm: np.ndarray, B_s: np.ndarray, P: np.ndarray, phi_bounds: PhiBounds,
                          adaptation_time: float = DEFAULT_ADAPTATION_TIME, what: str = "MRAC") -> np.ndarray:
    """The default adaptive gain: ``γ_j = 1 / (τ_ad g0 c_j²)`` with the DC gain ``g0 = B_sᵀ P (-A_rm)⁻¹ B_s``.

    Parameters
    ----------
    A_rm : (5, 5) ndarray
        Reference-model matrix at the rope length the gain is sized for (the
        designs use the middle of the range).
    B_s : (5, 1) ndarray
        Servo input matrix there.
    P : (5, 5) ndarray
        Lyapunov matrix of eq. (23) (or ``P(l)``) there.
    phi_bounds : PhiBounds
        Sizes of the basis functions: ``c = (x_e_max / 10, 1, v_max / 4)``.
    adaptation_time : float
        τ_ad [s], > 0.
    what : str
        The design, named in the error message.

    Returns
    -------
    ndarray (3,)
        The diagonal ``(γ_s1, γ_s2, γ_s3)`` of Γ (eq. (22)).

    Raises
    ------
    ValueError
        ``adaptation_time`` is not finite and > 0.
    LMIError
        ``g0 <= 0`` (``A_rm`` and ``P`` do not satisfy eq. (23)).

    Notes
    -----
    With Ŵ frozen, ``s = e_tᵀ P B_s`` responds to a mismatch ``W̃ᵀ φ``
    through ``G(s) = B_sᵀ P (sI - A_rm)⁻¹ B_s``, which is positive real
    because ``He{P A_rm} < 0``; its DC gain ``g0 > 0`` sets the quasi-static
    adaptation rate ``γ_j g0 c_j²`` of a weight whose regressor has size
    ``c_j`` (typical, not peak, sizes of φ in the paper scenario).  The rule
    makes each weight adapt with time constant τ_ad if ``e_t`` were
    quasi-static.  Being normalised by ``g0`` it does not depend on the
    scale of ``P`` or on ``K``.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.mrac import PhiBounds, default_adaptive_gain
    >>> A, B, P = -np.eye(5), np.ones((5, 1)), np.eye(5)
    >>> default_adaptive_gain(A, B, P, PhiBounds(), 0.01).round(3)
    array([8000.,   20.,   80.])
    """
    tau = positive_real(adaptation_time, "adaptation_time")
    g0 = float((B_s.T @ P @ np.linalg.solve(-A_rm, B_s))[0, 0])
    if not g0 > 0.0:
        raise LMIError(f"{what}: DC gain B_s^T P (-A_rm)^-1 B_s = {g0:g} is not > 0; cannot size Gamma")
    c = np.array([phi_bounds.x_e_max / 10.0, 1.0, phi_bounds.v_max / 4.0])
    return 1.0 / (tau * g0 * c**2)


def design_mrac(
    hinf: Any,
    crane: CraneParameters | None = None,
    Gamma: Any = None,
    sigma: float | None = None,
    f_cv: float = DEFAULT_F_CV,
    solver: str | None = None,
    *,
    sigma_e: float = DEFAULT_SIGMA_E,
    W_max: float | None = None,
    proj_eps: float = DEFAULT_PROJ_EPS,
    phi_bounds: Any = None,
    adaptation_time: float = DEFAULT_ADAPTATION_TIME,
    decay: float | None = None,
    n_grid: int = 401,
    theorem2_lmi: bool = True,
    backend: str = "auto",
    tracked: str | None = None,
) -> MracDesign:
    """Design the MRAC law for a robust servo gain: P (23), Γ, σ and Theorem 2.

    Parameters
    ----------
    hinf : object
        Anything with attributes ``K`` (1x5, ``u_rc = K x_s``), ``crane``
        (CraneParameters), ``l_range`` (``(l_min, l_max)`` [m]) and
        ``polytope`` (``"affine"`` or ``"paper"``), e.g. a
        :class:`crane_control.hinf.HinfDesign`.
    crane : CraneParameters, optional
        Crane parameters of the reference model; default ``hinf.crane``.
    Gamma : scalar, 3-vector or diagonal 3x3, optional
        Adaptive gain Γ.  Default: sized from ``adaptation_time`` (Notes).
    sigma : float, optional
        σ-modification gain [1/s], >= 0.  Default :data:`DEFAULT_SIGMA`
        (0.05).  ``sigma=0`` is allowed (pure gradient law); the Theorem 2
        certificate is then only semidefinite.
    f_cv : float
        Coefficient of the tanh basis functions (eq. (20)).
    solver : str, optional
        cvxpy SDP solver (Clarabel by default).
    sigma_e : float
        e-modification gain (``law="emod"``).
    W_max : float, optional
        Projection radius (``law="projection"``); default
        ``2 ||W*(crane)||`` (prior knowledge: friction at most twice its
        nominal value).
    proj_eps : float
        Projection tolerance ε > 0.
    phi_bounds : PhiBounds, dict or (x_e_max, v_max), optional
        Box Φ of Theorem 2; default ``PhiBounds()`` (0.5 m s, 2 m/s).
    adaptation_time : float
        τ_ad [s] used to size the default Γ.
    decay : float, optional
        Decay margin α of eq. (23): ``He{P A_rm} + 2 α P <= 0`` at every
        vertex.  Default ``min(0.1, 0.2 min_v |Re λ(A_rm,v)|)``; when that
        is infeasible it is reduced tenfold twice before giving up.
    n_grid : int
        Points of the dense rope-length check.
    theorem2_lmi : bool
        Also solve the Theorem 2 vertex LMI with ``X`` a decision variable.
    backend : {"auto", "direct", "cvxpy"}
        ``"direct"`` compiles the LMIs of eq. (23) and Theorem 2 straight
        into Clarabel's matrices (:class:`crane_control.lmi.AffineLMIProgram`),
        skipping cvxpy: the same matrices as ``"cvxpy"`` builds, so the same
        answer, several times faster.  ``"auto"`` (default): direct for
        Clarabel, cvxpy for any other solver.
    tracked : {"load", "trolley"} or None
        The servo integrator's position of the reference model: always that
        of ``hinf`` (``hinf.tracked``, ``"load"`` when it has none).  None
        follows it; a value that differs is refused (``ValueError``), since
        eq. (23) and Theorem 2 hold for the loop ``hinf`` was designed for.

    Returns
    -------
    MracDesign

    Raises
    ------
    LMIInfeasibleError
        A vertex reference model is not Hurwitz (the message names the
        vertex and its eigenvalue), or no common P exists.
    LMIError
        The solver failed, or the NumPy re-check rejected its answer.

    Notes
    -----
    *P, eq. (23).*  Minimise ``t`` subject to ``I <= P <= t I`` and
    ``He{P A_rm(θ_v)} + 2 α P <= 0`` at every vertex θ_v (so P has the
    smallest condition number for the margin α).  For ``"affine"`` the
    vertices are the four corners of ``(l, ρ) ∈ [l_min, l_max] x
    [1/l_max, 1/l_min]`` with ``A_rm(l, ρ) = A_s(l, ρ) + B_s(ρ) K`` from the
    affine map of :func:`servo_affine_terms`; since A_rm is affine in
    ``(l, ρ)`` the vertex inequalities hold on the whole box, which contains
    the curve ``ρ = 1/l``.  For ``"paper"`` only ``l_min`` and ``l_max``.
    The result is re-checked with NumPy eigenvalues at the vertices and on
    ``n_grid`` rope lengths.

    *Theorem 2, eqs. (26)-(28).*  ``Ā(θ, φ)`` is multi-affine in
    ``(l, ρ, φ1, φ2, φ3)`` (the products ``B_s(ρ) φ^T`` are affine in each
    factor), so ``He{X Ā} < 0`` at the vertices of the θ polytope x Φ box
    implies it on the whole box (a multi-affine function is a convex
    combination of its vertex values), for arbitrarily time-varying θ, φ.
    Two certificates are reported: (i) the vertex LMI with X free, solved
    in the scaled coordinates ``blkdiag(I, Γ^{-1/2}) ζ`` with ``I <= X̂ <= tI``
    and ``He{X Ā} + 2 β X <= 0``, ``β = min(α, σ)/2``; (ii) the structural
    ``X = blkdiag(P, Γ^{-1})``, for which the cross terms cancel for every
    θ and φ: ``He{X Ā} = blkdiag(He{P A_rm}, -2 σ Γ^{-1})``.  It needs
    σ > 0 for strictness; with σ = 0, ``Ā`` is singular (its lower-left block
    has rank one) and no X gives a strict inequality — the vertex LMI is
    then skipped and (ii) holds only as ``<= 0`` (stability of e_t, not
    exponential stability of ζ).

    The vertex LMI (i) is solved on a reduced but equivalent problem: the
    sign flips ``φ_j → -φ_j`` map Φ onto itself and ``Ā`` to a congruent
    matrix, so ``X̂ = blkdiag(X̂11, diagonal)`` and one Φ vertex per θ vertex
    reach the same optimal margin (4 matrix inequalities instead of 32; see
    ``_theorem2_lmi``).  Its solution is then re-checked with NumPy
    eigenvalues at all θ x Φ vertices, as the full problem's would be.

    *Default Γ.*  :func:`default_adaptive_gain` at the middle rope length:
    ``γ_j = 1 / (τ_ad g0 c_j²)``, ``g0 = B_sᵀ P (-A_rm)⁻¹ B_s``, so that each
    weight would adapt with time constant τ_ad if ``e_t`` were quasi-static
    (the choice of τ_ad is in ``docs/design.md``).  σ = 0.05 1/s is small
    against 1/τ_ad (relative bias ≈ σ τ_ad).

    Examples
    --------
    The MRAC law for the default H∞ servo; eq. (23) is re-checked with NumPy:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> mrac = cc.design_mrac(cc.design_hinf(grid=False))
    >>> mrac.sigma, mrac.polytope, mrac.certificate.lmi_status
    (0.05, 'affine', 'solved')
    >>> P, A_rm = mrac.P, mrac.A_rm(0.4)
    >>> bool(np.linalg.eigvalsh(P @ A_rm + A_rm.T @ P).max() < 0)
    True
    """
    for attr in ("K", "crane", "l_range", "polytope"):
        if not hasattr(hinf, attr):
            raise TypeError(
                f"hinf must provide K, crane, l_range and polytope (e.g. a HinfDesign); "
                f"{type(hinf).__name__} has no attribute {attr!r}"
            )
    K = _check_K(hinf.K)
    tracked = tracked_of(hinf, tracked, "design_mrac")
    p = crane_parameters(crane if crane is not None else hinf.crane, "crane")
    l_range = check_l_range(hinf.l_range)
    polytope = hinf.polytope
    if polytope not in POLYTOPES:
        raise ValueError(f"hinf.polytope = {polytope!r} is unknown; valid polytopes: {list(POLYTOPES)}")
    sigma = DEFAULT_SIGMA if sigma is None else positive_real(sigma, "sigma", allow_zero=True)
    f_cv = positive_real(f_cv, "f_cv")
    sigma_e = positive_real(sigma_e, "sigma_e", allow_zero=True)
    proj_eps = positive_real(proj_eps, "proj_eps")
    bounds = _phi_bounds(phi_bounds)
    n_grid = int(n_grid)
    if n_grid < 2:
        raise ValueError(f"n_grid must be >= 2, got {n_grid}")
    W_max = 2.0 * float(np.linalg.norm(ideal_weights(p))) if W_max is None else positive_real(W_max, "W_max")

    terms = servo_affine_terms(p, tracked)
    verts = theta_vertices(l_range, polytope)
    models = _vertex_models(terms, K, verts)
    absc = _vertex_abscissae(models, verts, polytope)
    backend = resolve_backend(backend, solver)
    P, alpha, info = _solve_P_decay(models, absc, decay, solver, polytope, verts, backend)
    if Gamma is None:
        l_mid = 0.5 * (l_range[0] + l_range[1])
        A_s, B_s = servo_matrices(p, l_mid, tracked)[:2]
        g = default_adaptive_gain(A_s + B_s @ K, B_s, P, bounds, adaptation_time)
        adaptation = positive_real(adaptation_time, "adaptation_time")
    else:
        g = gamma_diagonal(Gamma)
        adaptation = None

    cert = _certify(K, p, l_range, polytope, P, g, sigma, bounds, alpha, n_grid, solver, theorem2_lmi,
                    terms=terms, info_solver=info.solver, backend=backend, tracked=tracked)
    design = MracDesign(
        K=_readonly(K), crane=p, l_range=l_range, polytope=polytope, P=_readonly(P),
        Gamma=_readonly(np.diag(g)), sigma=sigma, f_cv=f_cv, sigma_e=sigma_e, W_max=W_max,
        proj_eps=proj_eps, phi_bounds=bounds, adaptation_time=adaptation, certificate=cert, tracked=tracked,
    )
    _raise_if_failed(cert, polytope)
    return design


def _certify(K, p, l_range, polytope, P, g, sigma, bounds, alpha, n_grid, solver, theorem2_lmi, *,
             terms=None, info_solver="", backend: str = "cvxpy", tracked: str = "load") -> MracCertificate:
    terms = servo_affine_terms(p, tracked) if terms is None else terms
    verts = theta_vertices(l_range, polytope)
    models = _vertex_models(terms, K, verts)
    P = (np.asarray(P, dtype=float) + np.asarray(P, dtype=float).T) / 2
    pv = np.array([max_eig(he(P @ A)) for A, _ in models])
    grid = np.linspace(l_range[0], l_range[1], n_grid)
    A_g, B_g, _ = servo_matrices_stack(p, grid, tracked)
    pg = max_eigs(he(P @ (A_g + B_g @ K)))  # eigenvalues of the whole grid in one batched call
    lam = np.linalg.eigvalsh(P)
    p_cond = float(lam[-1] / lam[0]) if lam[0] > 0 else math.inf
    phis = bounds.vertices()
    Xs = np.zeros((8, 8))
    Xs[:5, :5] = P
    Xs[5:, 5:] = np.diag(1.0 / g)
    abars = [_abar(A, B, P, g, sigma, phi) for A, B in models for phi in phis]
    hs = he(Xs @ np.stack(abars))  # every θ x Φ vertex at once
    s_max = float(max_eigs(hs).max())
    cross = float(np.abs(hs[:, :5, 5:]).max())
    scale = float(np.abs(hs).max())
    tol = 1e-10 * max(scale, 1.0)
    strict = sigma > 0.0 and lam[0] > 0.0
    # decay rate of V for the structural X: generalized eigenvalues of (-He{X Ā}, X)
    if lam[0] > 0.0:
        Li = np.linalg.inv(np.linalg.cholesky(Xs))
        s_decay = float(np.linalg.eigvalsh(-Li @ hs @ Li.T).min())
    else:
        s_decay = math.nan
    lmi_X = None
    lmi_max = lmi_margin = lmi_decay = math.nan
    if not theorem2_lmi:
        status = "not requested"
    elif sigma == 0.0:
        status = ("not solved: with σ = 0, Ā has a zero eigenvalue for every φ (its lower-left block "
                  "-Γ φ B_s^T P has rank one), so no X satisfies the strict inequality (28)")
    elif lam[0] <= 0.0:
        status = "not solved: P is not positive definite"
    else:
        # the user's solver (Clarabel by default); an inaccurate end is reported in the status
        chain = [solver]
        status = ""
        for sv in chain:
            try:
                lmi_X, abars2, lmi_margin, xmax, info = _theorem2_lmi(models, P, g, sigma, phis, 2.0, sv, backend)
            except LMIInfeasibleError as exc:
                status = f"failed: {exc}"
                break
            except (LMIError, ValueError) as exc:
                status = (status + "; " if status else "") + f"failed: {exc}"
                continue
            lmi_max = _lmi_max(lmi_X, abars2)
            lmi_decay = lmi_margin / xmax
            status = "solved"
            info_solver = info.solver
            break
    if cross > 1e3 * tol:
        # the structural identity is exact algebra; a residual means a bug or an asymmetric P
        s_max = max(s_max, cross)
    return MracCertificate(
        polytope=polytope, l_range=tuple(l_range), theta_vertices=_readonly(verts),
        phi_vertices=_readonly(phis), decay=float(alpha), P_vertex_max_eig=_readonly(pv),
        l_grid=_readonly(grid), P_grid_max_eig=_readonly(pg), P_cond=p_cond, lmi_status=status,
        lmi_X=None if lmi_X is None else _readonly(lmi_X), lmi_max_eig=float(lmi_max),
        lmi_margin=float(lmi_margin), lmi_decay=float(lmi_decay), struct_X=_readonly(Xs),
        struct_max_eig=float(s_max), struct_cross_residual=cross, struct_decay=float(s_decay),
        strict=bool(strict), tol=float(tol), solver=info_solver or str(solver or ""),
    )


def _raise_if_failed(cert: MracCertificate, polytope: str) -> None:
    bad = np.flatnonzero(cert.P_vertex_max_eig >= 0.0)
    if bad.size:
        v = tuple(float(x) for x in cert.theta_vertices[bad[0]])
        raise LMIError(
            f"MRAC eq. (23) check failed: λmax(He{{P A_rm}}) = {cert.P_vertex_max_eig[bad[0]]:.4g} >= 0 at the "
            f"vertex (l, 1/l) = {v}", problem="MRAC eq. (23)", status="check failed", vertex=v,
        )
    if not np.all(cert.P_grid_max_eig < 0.0):
        i = int(np.argmax(cert.P_grid_max_eig))
        msg = (f"MRAC eq. (23) grid check failed: λmax(He{{P A_rm(l)}}) = {cert.P_grid_max_eig[i]:.4g} >= 0 at "
               f"l = {cert.l_grid[i]:.4g} m")
        if polytope != "paper":
            raise LMIError(msg, problem="MRAC eq. (23)", status="check failed", vertex=float(cert.l_grid[i]))
        warnings.warn(msg + " (the 'paper' polytope does not cover the interior; use polytope='affine')",
                      UserWarning, stacklevel=3)
    if cert.struct_max_eig > cert.tol or (cert.strict and cert.struct_max_eig >= 0.0):
        raise LMIError(
            f"MRAC Theorem 2 check failed: structural max λmax(He{{X Ā}}) = {cert.struct_max_eig:.4g}",
            problem="MRAC Theorem 2", status="check failed",
        )
    if cert.lmi_X is not None:
        if not (cert.lmi_max_eig < 0.0 and min_eig(cert.lmi_X) > 0.0):
            raise LMIError(
                f"MRAC Theorem 2 vertex LMI: the solver's X fails the NumPy re-check "
                f"(max λmax(He{{X Ā}}) = {cert.lmi_max_eig:.4g}, λmin(X) = {min_eig(cert.lmi_X):.4g})",
                problem="MRAC Theorem 2", status="check failed",
            )


def _recheck(design: MracDesign, *, P: Any, Gamma: Any, sigma: float | None, X: Any,
             n_grid: int | None) -> MracCertificate:
    """The certificate of :meth:`MracDesign.check`, recomputed with NumPy for the given matrices."""
    Pm = np.asarray(design.P if P is None else P, dtype=float)
    if Pm.shape != (5, 5):
        raise ValueError(f"P must be 5x5, got shape {Pm.shape}")
    if not np.allclose(Pm, Pm.T, rtol=1e-10, atol=1e-12):
        raise ValueError(f"P must be symmetric (eq. (23)); got P - P^T up to {np.abs(Pm - Pm.T).max():.3g}")
    g = design.gamma_s if Gamma is None else gamma_diagonal(Gamma)
    s = design.sigma if sigma is None else positive_real(sigma, "sigma", allow_zero=True)
    grid_n = design.certificate.l_grid.size if n_grid is None else int(n_grid)
    cert = _certify(design.K, design.crane, design.l_range, design.polytope, Pm, g, s, design.phi_bounds,
                    design.certificate.decay, grid_n, None, False, info_solver="numpy", tracked=design.tracked)
    # keep the design's vertex-LMI solution (or the given X) in the recheck
    Xc = design.certificate.lmi_X if X is None else np.asarray(X, dtype=float)
    if Xc is None or not (P is None or X is not None):
        return cert
    if Xc.shape != (8, 8):
        raise ValueError(f"X must be 8x8, got shape {Xc.shape}")
    models = _vertex_models(servo_affine_terms(design.crane, design.tracked), design.K, cert.theta_vertices)
    abars = [_abar(A, B, Pm, g, s, phi) for A, B in models for phi in cert.phi_vertices]
    return _replace(cert, lmi_X=_readonly(Xc), lmi_max_eig=_lmi_max(Xc, abars), lmi_status="re-checked")


def _replace(cert: MracCertificate, **changes: Any) -> MracCertificate:
    return dataclasses.replace(cert, **changes)
