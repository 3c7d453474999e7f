"""Gain scheduling in the rope length with a rate-bounded, rope-length-dependent Lyapunov function.

The frozen-``l`` servo model (eq. (10)) is affine in ``{1, l, 1/l}``:
``A_s(l) = A0 + l A1 + A2 / l``, ``B_s(l) = b0 + b2 / l``, ``B_ef = B_s / k_tj``.
For a gain ``K(l)`` (constant or scheduled) the closed loop is
``A_cl = A_s + B_s K``, ``C_cl = C_z + D_z K`` with the package's convention
``u_rc = K x_s`` (eq. (14); a python-control gain ``K_ct``, ``u = -K_ct x``, is
``ServoGain.from_python_control(K_ct)``).

:func:`certify_lpv` proves a bound ``γ`` on the L2 gain from the friction
``w`` to ``z`` for every rope-length trajectory with ``l(t) ∈ [l_min, l_max]``
and ``|l̇| ≤ ρ`` with ``V = x_sᵀ P(l) x_s``, exactly in ``l`` (not on a grid):
the inequality is multiplied by a power of ``l`` to become a matrix polynomial
and its definiteness on the interval is certified by a Gram (sum-of-squares)
representation.  :func:`design_lpv` synthesises a scheduled gain
``K(l) = Y(l) X(l)⁻¹`` with an H2 objective, an effort weight and a certified
decay rate, and returns it with its H∞ certificate.

References: the rate-bounded parameter-dependent Lyapunov function is that of
F. Wu, X. H. Yang, A. Packard and G. Becker, "Induced L2-norm control for LPV
systems with bounded parameter variation rates", Int. J. Robust Nonlinear
Control 6 (1996); the LMI description of matrix polynomials positive on an
interval (Gram matrices, Lukács/Markov form) follows Y. Genin, Y. Hachez,
Yu. Nesterov and P. Van Dooren, "Optimization problems over positive
pseudopolynomial matrices", SIAM J. Matrix Anal. Appl. 25 (2003).
"""

from __future__ import annotations

import dataclasses
import html
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import control as ct
import numpy as np

from ._lazy import cvxpy as cp  # imported on first use: a design solve
from ._validation import crane_parameters, positive_real
from .certificates import Check
from .gains import servo_gain
from .hinf import LMIScaling, crane_scaling, default_weights
from .linear import BASIS_POWERS as BASIS_FUNCTIONS  # one definition: linear.BASIS_POWERS
from .linear import (
    SERVO_STATES,
    ServoAffineTerms,
    check_l_range,
    check_tracked,
    servo_affine_terms,
    servo_matrices,
)
from .lmi import (
    DEFAULT_BACKOFF,
    LMIError,
    LMIInfeasibleError,
    check_backoff,
    resolve_backend,
    resolve_solver,
    solve_lmi,
    sym,
)
from .parameters import CraneParameters
from .sos import MatrixPolynomial as Poly
from .sos import block_matrix, nonnegative_on

__all__ = [
    "BASIS_FUNCTIONS",
    "LpvCertificate",
    "LpvDesign",
    "certify_lpv",
    "default_decay",
    "default_rate_bound",
    "design_lpv",
    "RATE_BOUND_MARGIN",
]

#: Fraction by which :func:`default_rate_bound` exceeds the paper scenario's peak hoisting rate (0.4 m/s): room
#: for the hoist servo's tracking error, which the trolley's swing coupling and a payload other than the design's
#: drive (0.405 m/s in the paper scenario's 2-DOF run, 0.401 m/s with a 0.8 kg payload on the 0.5 kg design).
RATE_BOUND_MARGIN = 0.05
# the laboratory crane's default bound, 0.4 m/s (1 + RATE_BOUND_MARGIN), as the literal it rounds to
_LAB_RATE_BOUND = 0.42

DEFAULT_BASIS = ("1/l", "1", "l")
DEFAULT_MARGIN = 1e-5
DEFAULT_GRID = 400
# Clarabel stalls near a relative gap of 3e-8 on these Gram problems ("AlmostSolved"); 1e-7 is ample
# because every certificate is re-checked with NumPy on a dense grid.  Tried in order.
_SOLVER_ATTEMPTS = (
    {"tol_gap_abs": 1e-7, "tol_gap_rel": 1e-7},
    {"tol_gap_abs": 1e-7, "tol_gap_rel": 1e-7, "static_regularization_constant": 1e-7},
    {"tol_gap_abs": 1e-7, "tol_gap_rel": 1e-7, "max_step_fraction": 0.9},
    {"tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "static_regularization_constant": 1e-7},
)


# ---------------------------------------------------------------------------------------------
# input checks
# ---------------------------------------------------------------------------------------------


def _crane_size(l_range) -> float:
    """``l_max / 0.7``: the crane's size relative to the laboratory crane (as in ``default_weights``)."""
    return l_range[1] / 0.7


def default_rate_bound(l_range=(0.1, 0.7)) -> float:
    """Default rate bound [m/s]: 0.42 m/s for the laboratory crane, scaled with ``sqrt(l_max / 0.7)``.

    The paper scenario hoists from 0.6 m to 0.2 m along a 2 s cycloid, peak
    rate 0.4 m/s; a crane ``s`` times larger moves ``s`` times as far in
    ``sqrt(s)`` times the time (the pendulum's time scale).  The bound is
    :data:`RATE_BOUND_MARGIN` (5 %) above that peak: the rope follows the
    hoist servo, not its reference, and the servo's error adds to the rate
    (the swing's coupling into row 3 of the equations of motion, a payload
    other than the design's), so a bound at the reference's peak would be
    left by every run that hoists at full speed.

    Examples
    --------
    >>> from crane_control.lpv import default_rate_bound
    >>> default_rate_bound(), round(default_rate_bound((1.0, 7.0)), 3)   # [m/s]
    (0.42, 1.328)
    """
    return _LAB_RATE_BOUND * math.sqrt(_crane_size(check_l_range(l_range)))


def default_decay(l_range=(0.1, 0.7)) -> float:
    """Default certified decay rate [1/s]: 2 s⁻¹ for the laboratory crane, scaled with ``sqrt(0.7 / l_max)``.

    Examples
    --------
    >>> from crane_control.lpv import default_decay
    >>> default_decay(), round(default_decay((1.0, 7.0)), 3)            # [1/s]
    (2.0, 0.632)
    """
    return 2.0 / math.sqrt(_crane_size(check_l_range(l_range)))


def _check_basis(basis) -> tuple[str, ...]:
    if isinstance(basis, str):
        basis = (basis,)
    try:
        names = tuple(str(b).replace(" ", "") for b in basis)
    except TypeError:
        raise TypeError(f"basis must be a sequence of names from {list(BASIS_FUNCTIONS)}, got {basis!r}") from None
    bad = [b for b in names if b not in BASIS_FUNCTIONS]
    if bad or not names:
        raise ValueError(f"basis = {basis!r} is invalid: give one or more of {list(BASIS_FUNCTIONS)} "
                         f"(unknown: {bad})")
    if len(set(names)) != len(names):
        raise ValueError(f"basis = {basis!r} repeats a function")
    return tuple(sorted(names, key=BASIS_FUNCTIONS.__getitem__))


def _check_weights(crane: CraneParameters, l_range, Cz, Dz) -> tuple[np.ndarray, np.ndarray]:
    if (Cz is None) != (Dz is None):
        raise ValueError("give both Cz and Dz, or neither (the defaults of default_weights())")
    if Cz is None:
        Cz, Dz = default_weights(crane, l_range)
    Cz = np.atleast_2d(np.asarray(Cz, dtype=float))
    Dz = np.asarray(Dz, dtype=float).reshape(-1, 1)
    if Cz.shape[1] != 5 or Dz.shape[0] != Cz.shape[0]:
        raise ValueError(f"Cz must be (nz, 5) and Dz (nz, 1); got Cz {Cz.shape} and Dz {Dz.shape}")
    if not (np.all(np.isfinite(Cz)) and np.all(np.isfinite(Dz))):
        raise ValueError("Cz and Dz must be finite")
    return Cz, Dz


# ---------------------------------------------------------------------------------------------
# the affine model
# ---------------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------------
# scaling
# ---------------------------------------------------------------------------------------------


def lmi_units(crane: CraneParameters, l_range, Cz, Dz) -> tuple[LMIScaling, float]:
    """The H∞ design's crane-derived units (:func:`~crane_control.hinf.crane_scaling`) and their length ``L``."""
    return crane_scaling(crane, l_range, Cz, Dz), math.sqrt(l_range[0] * l_range[1])


def scaled_model(terms: ServoAffineTerms, sc: LMIScaling, L: float):
    """``(A(s), B(s), E(s))`` in scaled units as polynomials in ``s = l / L``.

    The friction input is matched, ``B_ef(l) = B_s(l) / k_tj`` (eq. (10)).
    Without a term in ``l`` (the trolley integrator, ``A1 = 0``) ``A(s)``
    has none either, so the Gram certificates are not padded with a zero
    coefficient.
    """
    def sys(A, B, E):
        return sc.system(A, B, E)
    ef0, ef2 = terms.b0 / terms.k_tj, terms.b2 / terms.k_tj
    A0, b0, e0 = sys(terms.A0, terms.b0, ef0)
    A1, _, _ = sys(terms.A1, terms.b0 * 0, ef0 * 0)
    A2, b2, e2 = sys(terms.A2, terms.b2, ef2)
    coeffs = {0: A0, 1: L * A1, -1: A2 / L}
    if not terms.A1.any():
        del coeffs[1]
    A = Poly(coeffs, A0.shape)
    B = Poly({0: b0, -1: b2 / L}, b0.shape)
    E = Poly({0: e0, -1: e2 / L}, e0.shape)
    return A, B, E


# ---------------------------------------------------------------------------------------------
# the certificate
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LpvCertificate:
    """A rate-bounded, rope-length-dependent H∞ certificate, re-checkable with NumPy.

    It states: for every ``l ∈ [l_min, l_max]`` and ``l̇ ∈ {-ρ, +ρ}``

    ``[[A_clᵀP + P A_cl + l̇ dP/dl + C_clᵀC_cl, P B_ef], [B_efᵀP, -γ² I]] ≺ 0``
    and ``P(l) ≻ 0``,

    with ``A_cl = A_s(l) + B_s(l) K(l)``, ``C_cl = C_z + D_z K(l)`` in physical
    units (``x_s`` in m, rad, m/s, rad/s, m s; ``w`` in N; ``u_rc`` in A).
    The matrix is affine in ``l̇``, so the two extremes cover ``|l̇| ≤ ρ``;
    then ``V = x_sᵀ P(l) x_s`` proves ``||z||₂ ≤ γ ||w||₂`` from rest for every
    rope-length trajectory in range with ``|l̇| ≤ ρ``.

    Attributes
    ----------
    gamma : float
        The certified bound.
    rate_bound : float
        ``ρ`` [m/s].
    l_range : (float, float)
    basis : tuple of str
        Basis of the parameter-dependent matrix: of ``P(l)`` (``form == "P"``)
        or of ``X(l) ∝ P(l)⁻¹`` (``form == "X"``, a scheduled gain).
    form : {"P", "X"}
    Cz, Dz : ndarray
    gain : ServoGain or LpvDesign
        The gain certified.
    solve_time : float
        Wall time of the cvxpy solve (canonicalisation and Clarabel) [s].
    solver_time : float or None
        Time reported by the solver [s].
    margin : float
        Strictness margin of the Gram representation (scaled units).
    gamma_optimum : float
        The optimum γ* of the LMIs; ``gamma <= (1 + backoff) gamma_optimum``.
    backoff : float or None
        Relative back-off δ of γ (None: ``gamma`` is the optimum itself).
    tracked : {"load", "trolley"}
        The servo integrator's position of the model certified
        (:func:`~crane_control.linear.servo_matrices`).

    Examples
    --------
    >>> import crane_control as cc
    >>> certificate = cc.certify_lpv(cc.design_hinf(grid=False), check=20).certificate
    >>> certificate.rate_bound, certificate.l_range
    (0.42, (0.1, 0.7))
    >>> again = certificate.check(20)             # the inequality at both rate extremes, with NumPy
    >>> again.passed, again.grid.shape
    (True, (40, 2))
    """

    gamma: float
    rate_bound: float
    l_range: tuple[float, float]
    basis: tuple[str, ...]
    form: str
    Cz: np.ndarray
    Dz: np.ndarray
    gain: Any
    crane: CraneParameters
    solve_time: float
    solver_time: float | None
    solver: str
    status: str
    margin: float
    _P: Callable[[float], np.ndarray] = field(repr=False)
    _dP: Callable[[float], np.ndarray] = field(repr=False)
    gamma_optimum: float = math.nan
    backoff: float | None = None
    tracked: str = "load"

    def P(self, l: float) -> np.ndarray:
        """``P(l)`` (physical units, symmetric positive definite)."""
        return self._P(float(l))

    def dP(self, l: float) -> np.ndarray:
        """``dP/dl`` [per m]."""
        return self._dP(float(l))

    def K(self, l: float) -> np.ndarray:
        """The certified gain at ``l`` (1x5, ``u_rc = K x_s``)."""
        return _gain_at(self.gain, l)

    def _parts(self, l: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M(l, 0), blkdiag(dP/dl, 0), P(l))``: the matrix is ``M(l, 0) + l̇ blkdiag(dP/dl, 0)``."""
        A_s, B_s, B_ef, _ = servo_matrices(self.crane, l, self.tracked)
        K = self.K(l)
        A_cl = A_s + B_s @ K
        C_cl = self.Cz + self.Dz @ K
        P = self.P(l)
        PB = P @ B_ef
        nw = B_ef.shape[1]
        M0 = np.block([[A_cl.T @ P + P @ A_cl + C_cl.T @ C_cl, PB], [PB.T, -self.gamma**2 * np.eye(nw)]])
        D = np.zeros_like(M0)
        D[:5, :5] = self.dP(l)
        return M0, D, P

    def matrix(self, l: float, l_dot: float) -> np.ndarray:
        """The certificate's matrix at ``(l, l̇)``, from :func:`servo_matrices` (physical units).

        ``[[A_clᵀP + P A_cl + l̇ dP/dl + C_clᵀC_cl, P B_ef], [B_efᵀP, -γ² I]]``.
        """
        M0, D, _ = self._parts(float(l))
        return sym(M0 + float(l_dot) * D)

    def check(self, n: int = DEFAULT_GRID) -> Check:
        """Re-check on ``n`` rope lengths (uniform, ends included) at ``l̇ = ±ρ`` with NumPy.

        Returns
        -------
        Check
            Parts: the certificate's matrix (:meth:`matrix`) negative definite
            at every ``(l, l̇)`` (worst: its largest eigenvalue relative to its
            spectral norm) and ``P(l) ≻ 0`` (worst: the smallest eigenvalue of
            ``P``); ``certificate`` is this certificate.
        """
        n = int(n)
        if n < 2:
            raise ValueError(f"n = {n} is invalid: the grid needs at least 2 points")
        ls = np.linspace(*self.l_range, n)
        mats, ps = [], []
        for l in ls:
            M0, D, P = self._parts(l)
            mats += [sym(M0 - self.rate_bound * D), sym(M0 + self.rate_bound * D)]
            ps.append(sym(P))
        ev = np.linalg.eigvalsh(np.array(mats)).reshape(n, 2, -1)
        rel = ev.max(axis=2) / np.abs(ev).max(axis=2)
        pmin = np.linalg.eigvalsh(np.array(ps)).min(axis=1)
        points = np.column_stack([np.repeat(ls, 2), np.tile([-self.rate_bound, self.rate_bound], n)])
        parts = (Check.on_grid("[[A_cl^T P + P A_cl + l_dot dP/dl + C_cl^T C_cl, P B_ef], [B_ef^T P, -gamma^2 I]]"
                               " < 0: relative λ_max < 0", rel.ravel(), points, upper=0.0, names=("l", "l_dot"),
                               certificate=self),
                 Check.on_grid("P(l) ≻ 0: λ_min(P) > 0", pmin, ls, lower=0.0, certificate=self))
        return Check.all_of(f"rate-bounded H-infinity certificate (Wu et al. 1996): ||z||_2 <= "
                            f"{self.gamma:.6g} ||w||_2 for l in [{self.l_range[0]:g}, {self.l_range[1]:g}] m, "
                            f"|l_dot| <= {self.rate_bound:g} m/s", parts, certificate=self)

    def summary(self) -> str:
        """Plain-text summary."""
        what = "P(l)" if self.form == "P" else "X(l) = gamma^2 P(l)^-1 (up to scale)"
        return (f"LpvCertificate: gamma = {self.gamma:.6g} for l in [{self.l_range[0]:g}, {self.l_range[1]:g}] m, "
                f"|l_dot| <= {self.rate_bound:g} m/s"
                + ("" if self.tracked == "load" else f", tracked {self.tracked!r} (x_e' = r - xi)") + "\n"
                f"  {what} in basis {{{', '.join(self.basis)}}}, exact in l (Gram/SOS on the interval, "
                f"margin {self.margin:g})\n"
                + (f"  LMI optimum gamma* = {self.gamma_optimum:.6g}, backed off by delta = {self.backoff:g}\n"
                   if self.backoff is not None else "  gamma is the LMI optimum (no back-off)\n")
                + f"  solver {self.solver} ({self.status}), {self.solve_time:.3f} s")

    def __str__(self) -> str:
        return self.summary()

    def _repr_html_(self) -> str:
        return "<pre>" + html.escape(self.summary()) + "</pre>"


def _tracked_text(tracked: str) -> str:
    """``", tracked='trolley'"`` for a problem's name; nothing for the paper's load integrator."""
    return "" if tracked == "load" else f", tracked={tracked!r}"


def _gain_at(gain, l: float) -> np.ndarray:
    if isinstance(gain, LpvDesign):
        return gain.K(l)
    return gain.K


def _gain_source(design_or_gain):
    """(kind, object): ``("scheduled", LpvDesign)`` or ``("constant", ServoGain)``."""
    if isinstance(design_or_gain, LpvDesign):
        return "scheduled", design_or_gain
    return "constant", servo_gain(design_or_gain, "design_or_gain")


def as_float(v) -> float:
    return float(np.asarray(v, dtype=float).reshape(-1)[0])


def _solve_built(build, objective, sense: float, backend: str, solver: str, what: str, recheck=None,
                 backoff: float | None = None):
    """Build the LMIs with ``build(space)`` and solve them by :func:`~crane_control.lmi.solve_lmi`.

    ``build(space) -> variables``; ``objective(variables)`` is minimised when ``sense = 1`` and maximised
    when ``sense = -1``; ``recheck(value, variables, final) -> str | None`` is the NumPy re-check that
    decides acceptance (None accepts any solution the solver returns, with a warning when inaccurate);
    ``backoff`` the relative back-off of the objective.  Returns ``(solution, wall time)``.
    """
    def described(space):
        variables = build(space)
        return objective(variables), variables

    sol = solve_lmi(described, recheck=recheck or (lambda value, variables, final: None), what=what,
                    solver=solver, backend=backend, maximise=sense < 0, backoff=backoff,
                    attempts=_SOLVER_ATTEMPTS if solver == "CLARABEL" else None)
    return sol, sol.wall_time


@dataclass(frozen=True)
class ScaledProblem:
    """The affine model and weights in scaled units, as polynomials in ``s = l / L``."""

    A: Poly
    B: Poly
    E: Poly
    Czt: np.ndarray
    Dzt: np.ndarray
    a: float
    b: float
    rho_t: float
    sc: LMIScaling
    L: float

    @property
    def rates(self) -> tuple[float, ...]:
        """The rate extremes ``±ρ`` in scaled units (one point for a frozen certificate)."""
        return (-self.rho_t, self.rho_t) if self.rho_t > 0 else (0.0,)

    def to_physical(self, Pt: np.ndarray) -> np.ndarray:
        """``P = τ s_z² S⁻¹ P̃ S⁻¹`` (scaled to physical units)."""
        Si = 1.0 / self.sc.state
        return self.sc.time * self.sc.output**2 * (Si[:, None] * Pt * Si[None, :])


def _constant_gain_lmis(ctx: ScaledProblem, gain, names, g2, margin: float, space):
    """Bounded-real SOS constraints with ``P(l) = Σ P_k b_k(l)`` free, constant ``K`` (into ``space``)."""
    n = 5
    Kt = ctx.sc.gain_to_scaled(gain.K)
    Acl = ctx.A + ctx.B @ Poly.const(Kt)
    Ccl = ctx.Czt + ctx.Dzt @ Kt
    Pvars = {BASIS_FUNCTIONS[nm]: space.symmetric(n) for nm in names}
    P = Poly(dict(Pvars), (n, n))
    dP = P.deriv()
    for r in ctx.rates:
        top = P @ Acl
        top = top + top.T + Poly.const(Ccl.T @ Ccl)
        if r != 0.0 and dP.c:
            top = top + dP.scale(r)
        PE = P @ ctx.E
        Mx = block_matrix([[top, PE], [PE.T, Poly({0: -g2 * np.eye(1)}, (1, 1))]])
        nonnegative_on(space, -Mx, ctx.a, ctx.b, margin)
    nonnegative_on(space, P, ctx.a, ctx.b, margin)

    def physical(values):
        Pnum = Poly({k: sym(values(v)) for k, v in Pvars.items()}, (n, n))
        dPnum = Pnum.deriv()

        def P_phys(l):
            return ctx.to_physical(Pnum(l / ctx.L))

        def dP_phys(l):
            return ctx.to_physical(dPnum(l / ctx.L)) / ctx.L if dPnum.c else np.zeros((n, n))
        return P_phys, dP_phys

    return physical


def _scheduled_gain_lmis(ctx: ScaledProblem, gain, g2, margin: float, space):
    """Bounded-real SOS constraints in synthesis form with the design's ``X(l)``, ``Y(l)`` and a free scale."""
    n, nz = 5, ctx.Czt.shape[0]
    Xd, Yd = gain.X_scaled, gain.Y_scaled
    c = space.scalar()
    space.at_least(c, 1e-6)
    AXBY = ctx.A @ Xd + ctx.B @ Yd
    He = AXBY + AXBY.T
    EE = ctx.E @ ctx.E.T
    Mz = Poly.const(ctx.Czt) @ Xd + Poly.const(ctx.Dzt) @ Yd
    dX = Xd.deriv()
    for r in ctx.rates:
        top = (He - dX.scale(r) if (r != 0.0 and dX.c) else He).scale(c)
        # the -I block is eliminated (Schur complement), which keeps the Gram matrices smaller
        Mx = block_matrix([[top + EE, Mz.T.scale(c)], [Mz.scale(c), Poly({0: -g2 * np.eye(nz)}, (nz, nz))]])
        nonnegative_on(space, -Mx, ctx.a, ctx.b, margin)

    def physical(values):
        cval, g2val = as_float(values(c)), as_float(values(g2))

        def Pt(l):
            return g2val * np.linalg.inv(cval * Xd(l / ctx.L))

        def P_phys(l):
            return sym(ctx.to_physical(Pt(l)))

        def dP_phys(l):
            Ptl = Pt(l)
            dPt = -Ptl @ (cval * dX(l / ctx.L)) @ Ptl / g2val if dX.c else np.zeros((n, n))
            return sym(ctx.to_physical(dPt) / ctx.L)
        return P_phys, dP_phys

    return physical


def certify_lpv(
    design_or_gain,
    *,
    crane: CraneParameters | None = None,
    l_range: tuple[float, float] | None = None,
    rate_bound: float | None = None,
    Cz: np.ndarray | None = None,
    Dz: np.ndarray | None = None,
    basis: Sequence[str] = DEFAULT_BASIS,
    solver: str | None = None,
    margin: float = DEFAULT_MARGIN,
    check: int | bool = DEFAULT_GRID,
    backend: str = "auto",
    backoff: float | None = DEFAULT_BACKOFF,
    tracked: str | None = None,
) -> Check:
    """Minimise γ of a rate-bounded, rope-length-dependent H∞ certificate, exact in ``l``, and re-check it.

    Parameters
    ----------
    design_or_gain : HinfDesign, ServoGain or LpvDesign
        The gain: constant (``u_rc = K x_s``) or scheduled (``K(l)``).  A bare
        array is refused (its sign convention is ambiguous).
    crane : CraneParameters or None
        Crane (the design's, else the defaults).
    l_range : (float, float) or None
        Rope-length range [m] (the design's, else ``(0.1, 0.7)``).
    rate_bound : float or None
        ``ρ ≥ 0`` [m/s]: ``|l̇| ≤ ρ`` (an LpvDesign's own bound, else :func:`default_rate_bound`).
    Cz, Dz : ndarray or None
        Performance output ``z = C_z x_s + D_z u_rc`` (the design's, else
        :func:`~crane_control.default_weights`).
    basis : sequence of str
        Basis of ``P(l) = Σ P_i b_i(l)``, from ``"1/l^2", "1/l", "1", "l",
        "l^2"``; ``("1",)`` is a constant ``P`` (common quadratic Lyapunov
        function, rate independent).  For a scheduled gain (LpvDesign) the
        certificate uses the design's ``X(l)``, ``P(l) ∝ X(l)⁻¹``, and this
        argument is ignored.
    solver : str or None
        cvxpy solver (Clarabel by default).
    margin : float
        Strictness ``ε``: the Gram identity is ``G(l) - ε I = S0 + ...`` in
        scaled units.  When the grid re-check fails (the solver's equalities
        hold only to its tolerance) the problem is solved again with 10 ε and
        100 ε; :attr:`LpvCertificate.margin` is the one used.
    check : int or bool
        Grid re-check with this many points (``LMIError`` when it fails for
        every margin); False to skip the retries (the returned check is then
        made on the default grid of 400 points and may fail).
    backend : {"auto", "direct", "cvxpy"}
        ``"direct"`` compiles the Gram/SOS LMIs straight into Clarabel's
        matrices (:meth:`~crane_control.lmi.AffineLMIProgram.from_builder`),
        ``"cvxpy"`` builds a cvxpy problem (any supported solver); ``"auto"``
        (default): direct for Clarabel (:func:`~crane_control.lmi.resolve_backend`).
        Both state the same problem; their solutions agree to the solver's
        tolerance.

    backoff : float or None
        Relative back-off δ of γ (default ``1e-3``): the certificate returned
        is a strictly feasible one with ``γ ≤ (1 + δ) γ*``, solved after the
        optimum γ* (:attr:`LpvCertificate.gamma_optimum`); None returns the
        optimum itself (:func:`~crane_control.lmi.solve_lmi`).
    tracked : {"load", "trolley"} or None
        The servo integrator's position of the loop certified
        (:func:`~crane_control.linear.servo_matrices`); None: the design's
        own (``design_or_gain.tracked``), ``"load"`` for a gain without one.
        Like ``crane`` and ``l_range`` it may be given to certify the gain in
        another loop than it was designed for.

    Returns
    -------
    Check
        The NumPy re-check of the certificate (:meth:`LpvCertificate.check`);
        ``.certificate`` is the :class:`LpvCertificate` (``.gamma``,
        ``.P(l)``, ``.dP(l)``).

    Raises
    ------
    LMIInfeasibleError
        No certificate of this form exists (e.g. an unstable frozen loop).
    LMIError
        The solver failed, or the NumPy re-check contradicts it.

    Notes
    -----
    The inequality proved, for all ``l ∈ [l_min, l_max]`` and ``l̇ = ±ρ``::

        [A_clᵀP + P A_cl + l̇ dP/dl + C_clᵀC_cl,  P B_ef]
        [B_efᵀ P,                              -γ² I ]   ≺ 0,    P(l) ≻ 0,

    ``A_cl = A_s + B_s K``, ``C_cl = C_z + D_z K``.  With
    ``A_s = A0 + l A1 + A2/l``, ``B_s = b0 + b2/l`` and ``P(l) = Σ P_k l^k``
    the negated matrix times ``l^q`` (``q`` the most negative power) is a
    matrix polynomial ``G(l)``; ``G(l) ⪰ ε I`` on the interval is imposed by
    the matrix Lukács form ``G - εI = S0(l) + (l - l_min)(l_max - l) S1(l)``
    (even degree) or ``(l - l_min) S0 + (l_max - l) S1`` (odd degree), each
    ``S = Z(l)ᵀ Q Z(l)`` with a Gram matrix ``Q ⪰ 0`` — a proof for every
    ``l`` in the interval, not a grid.  The polynomials are written in
    ``s = l / sqrt(l_min l_max)`` and the LMIs in crane units
    (:class:`~crane_control.hinf.LMIScaling`); the certificate is returned in
    physical units.  One cvxpy problem, minimising ``γ²``.

    For a scheduled gain ``K = Y X⁻¹`` the congruence ``diag(X, I)`` and a
    Schur complement turn the inequality into the synthesis form
    ``[[c He{A_s X + B_s Y} - c l̇ dX/dl, B_ef, c Mᵀ], [B_efᵀ, -I, 0], [c M, 0, -γ² I]] ≺ 0``,
    ``M = C_z X + D_z Y``, polynomial in ``l`` with the design's ``X(l)``,
    ``Y(l)`` and a free scale ``c > 0``; then ``P = γ² (c X)⁻¹``.

    Examples
    --------
    The rate-bounded certificate of the default constant H∞ gain, re-checked on a 20-point grid:

    >>> import crane_control as cc
    >>> check = cc.certify_lpv(cc.design_hinf(grid=False), check=20)
    >>> check.passed, type(check.certificate).__name__
    (True, 'LpvCertificate')
    >>> round(check.certificate.gamma, 1), check.where
    (7.4, {'l': 0.7, 'l_dot': 0.4})
    """
    kind, gain = _gain_source(design_or_gain)
    source = design_or_gain
    tracked = check_tracked(getattr(source, "tracked", "load") if tracked is None else tracked)
    p = crane if crane is not None else getattr(source, "crane", None)
    p = crane_parameters(p, "crane")
    if l_range is None:
        l_range = getattr(source, "l_range", (0.1, 0.7))
    lo, hi = check_l_range(l_range)
    if rate_bound is None:
        rate_bound = source.rate_bound if kind == "scheduled" else default_rate_bound((lo, hi))
    rho = positive_real(rate_bound, "rate_bound", allow_zero=True)
    if Cz is None and Dz is None and hasattr(source, "Cz"):
        Cz, Dz = source.Cz, source.Dz
    Cz, Dz = _check_weights(p, (lo, hi), Cz, Dz)
    names = _check_basis(basis) if kind == "constant" else gain.basis
    margin = positive_real(margin, "margin", allow_zero=True)
    backoff = check_backoff(backoff)
    solver_name = resolve_solver(solver)
    sc, L = lmi_units(p, (lo, hi), Cz, Dz)
    A, B, E = scaled_model(servo_affine_terms(p, tracked), sc, L)
    Czt, Dzt = sc.output_map(Cz, Dz)
    a, b = lo / L, hi / L
    rho_t = rho * sc.time / L  # ds/dt~ for s = l / L, t~ = t / tau
    what = f"certify_lpv(l_range={(lo, hi)}, rate_bound={rho:g}, basis={names}{_tracked_text(tracked)})"
    ctx = ScaledProblem(A=A, B=B, E=E, Czt=Czt, Dzt=Dzt, a=a, b=b, rho_t=rho_t, sc=sc, L=L)
    backend = resolve_backend(backend, solver_name)
    margin_now = margin

    def build(space):
        g2 = space.scalar()
        if kind == "constant":
            return g2, _constant_gain_lmis(ctx, gain, names, g2, margin_now, space)
        return g2, _scheduled_gain_lmis(ctx, gain, g2, margin_now, space)

    grid = DEFAULT_GRID if check is True else int(check)

    def certificate(value, variables, info, wall, sol=None) -> LpvCertificate:
        g2, physical = variables
        gamma = sc.gamma_to_physical(math.sqrt(max(as_float(value(g2)), 0.0)))
        P_phys, dP_phys = physical(value)
        return LpvCertificate(gamma=gamma, rate_bound=rho, l_range=(lo, hi), basis=names,
                              form="P" if kind == "constant" else "X", Cz=Cz, Dz=Dz, gain=gain, crane=p,
                              solve_time=wall, solver_time=info.solve_time if info else None,
                              solver=info.solver if info else solver_name, status=info.status if info else "",
                              margin=float(margin_now), _P=P_phys, _dP=dP_phys, tracked=tracked,
                              gamma_optimum=(sc.gamma_to_physical(math.sqrt(max(sol.optimum, 0.0)))
                                             if sol is not None else math.nan),
                              backoff=None if sol is None or sol.backoff is None else float(backoff))

    def recheck(value, variables, final):
        res = certificate(value, variables, None, 0.0).check(grid)
        return None if res.passed else str(res)

    tried = []
    for factor in (1.0, 10.0, 100.0) if check else (1.0,):
        margin_now = margin * factor
        try:
            sol, wall = _solve_built(build, lambda v: v[0], 1.0, backend, solver_name, what,
                                     recheck=recheck if check else None,
                                     backoff=None if backoff is None else (1.0 + backoff) ** 2 - 1.0)
        except LMIInfeasibleError:
            raise
        except LMIError as exc:
            tried.append(f"margin {margin_now:g}: {exc}")
            continue
        return certificate(sol.value, sol.variables, sol.info, wall, sol).check(grid if check else DEFAULT_GRID)
    raise LMIError(f"{what}: no solution passes the NumPy grid re-check, even with a larger margin: "
                   + "; ".join(tried), problem=what, status="check failed", solver=solver_name)


# ---------------------------------------------------------------------------------------------
# synthesis
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LpvDesign:
    """A gain scheduled in the rope length, ``u_rc = K(l) x_s``, ``K(l) = Y(l) X(l)⁻¹``.

    Attributes
    ----------
    l_range, rate_bound, basis, crane, Cz, Dz
        What it was designed for.
    effort_weight : float
        The speed-versus-current knob used (see :func:`design_lpv`).
    decay : float, None or "default"
        ``"default"``: :func:`default_decay` (2 s⁻¹ for the laboratory crane).
        Certified decay rate ``α`` [1/s]: ``V̇ ≤ -2α V`` for ``w = 0``.
    reference_weight : float
        Weight of the reference among the H2 inputs.
    h2_bound : float
        Certified bound on the frozen-``l`` H2 norm of the cost of
        :meth:`h2_plant`.
    certificate : LpvCertificate
        The H∞ certificate (:func:`certify_lpv` of this design).
    solve_time : float
        Wall time of the synthesis solve [s].
    h2_optimum : float
        The optimum of the H2 bound; ``h2_bound <= (1 + backoff) h2_optimum``.
    backoff : float or None
        Relative back-off δ of the H2 bound (and of the certificate's γ); None: the optima themselves.
    X_scaled, Y_scaled : MatrixPolynomial
        The decision matrices ``X(s)``, ``Y(s)`` as solved, polynomials in
        ``s = l / length_unit`` in the LMI units ``scaling``.
    scaling : LMIScaling
        The crane-derived units of the solve (:func:`~crane_control.hinf.crane_scaling`).
    length_unit : float
        ``sqrt(l_min l_max)`` [m], the unit of ``s``.
    tracked : {"load", "trolley"}
        The position whose error the servo integrator integrates, the model of
        the synthesis, of :meth:`check` and of the certificate
        (:func:`~crane_control.linear.servo_matrices`).

    Examples
    --------
    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> design = cc.design_lpv(decay=None, reference_weight=0.0, certify=False)   # a quick design
    >>> design.basis, design.rate_bound, design.decay
    (('1/l', '1', 'l'), 0.42, None)
    >>> bool(np.allclose(design.K(0.1), design.K(0.7)))      # the gain is scheduled
    False
    >>> [bool(design.poles(l).real.max() < 0) for l in (0.1, 0.4, 0.7)]
    [True, True, True]
    >>> design.closed_loop(0.4).input_labels
    ['w']
    """

    l_range: tuple[float, float]
    rate_bound: float
    basis: tuple[str, ...]
    crane: CraneParameters
    Cz: np.ndarray
    Dz: np.ndarray
    effort_weight: float
    reference_weight: float
    decay: float | None
    k_max: float | None
    h2_bound: float
    solve_time: float
    solver: str
    X_scaled: Poly = field(repr=False)
    Y_scaled: Poly = field(repr=False)
    scaling: LMIScaling = field(repr=False)
    length_unit: float = field(repr=False)
    certificate: LpvCertificate | None = field(default=None, repr=False)
    h2_optimum: float = math.nan
    backoff: float | None = None
    tracked: str = "load"

    def X(self, l: float) -> np.ndarray:
        """``X(l)`` in physical units (``K = Y X⁻¹``)."""
        sc = self.scaling
        return sc.X_to_physical(sym(self.X_scaled(float(l) / self.length_unit)))

    def dX(self, l: float) -> np.ndarray:
        """``dX/dl`` in physical units [per m]."""
        return self.scaling.X_to_physical(sym(self.X_scaled.deriv()(float(l) / self.length_unit))) / self.length_unit

    def check(self, n: int = DEFAULT_GRID, *, decay: float | None = None) -> Check:
        """NumPy re-check of the certified decay rate and of ``X(l) ≻ 0`` on ``n`` lengths at ``l̇ = ±ρ``.

        Parameters
        ----------
        n : int
            Rope lengths (uniform, ends included).
        decay : float or None
            The rate ``α`` [1/s] to check (default the design's own; without
            one only ``X(l) ≻ 0`` is checked).

        Returns
        -------
        Check
            Parts: the decay inequality negative definite at every
            ``(l, l̇)`` (worst: its largest eigenvalue, physical units) and
            ``X(l) ≻ 0`` (worst: ``λ_min(X)``).  The H∞ certificate is checked
            by ``design.certificate.check()``.

        Notes
        -----
        The matrix is ``He{A_cl X} - l̇ dX/dl + 2α X`` (physical units), which
        is ``X (A_clᵀP + P A_cl + l̇ dP/dl + 2α P) X`` with ``P = X⁻¹``: negative
        definite means ``V̇ < -2αV`` for ``V = x_sᵀ X(l)⁻¹ x_s``.
        """
        alpha = self.decay if decay is None else positive_real(decay, "decay")
        n = int(n)
        if n < 2:
            raise ValueError(f"n = {n} is invalid: the grid needs at least 2 points")
        ls = np.linspace(*self.l_range, n)
        mats, xs = [], []
        for l in ls:
            X = self.X(l)
            AX = self.A_cl(l) @ X
            base = AX + AX.T + 2.0 * (alpha or 0.0) * X
            dX = self.dX(l)
            mats += [sym(base + self.rate_bound * dX), sym(base - self.rate_bound * dX)]
            xs.append(X)
        xmin = np.linalg.eigvalsh(np.array(xs)).min(axis=1)
        parts = [Check.on_grid("X(l) ≻ 0: λ_min(X) > 0", xmin, ls, lower=0.0, certificate=self)]
        if alpha is not None:
            mx = np.linalg.eigvalsh(np.array(mats)).reshape(n, 2, -1).max(axis=2)
            # mats holds l_dot = -rho (the +rho dX/dl term) first at each length
            points = np.column_stack([np.repeat(ls, 2), np.tile([-self.rate_bound, self.rate_bound], n)])
            parts.insert(0, Check.on_grid(f"decay rate {alpha:.6g} 1/s: He{{A_cl X}} - l_dot dX/dl + 2 alpha X < 0",
                                          mx.ravel(), points, upper=0.0, names=("l", "l_dot"), certificate=self))
        return Check.all_of(f"scheduled gain K(l) = Y(l) X(l)^-1 on l in [{self.l_range[0]:g}, "
                            f"{self.l_range[1]:g}] m, |l_dot| <= {self.rate_bound:g} m/s", parts, certificate=self)

    def K(self, l: float) -> np.ndarray:
        """The gain at rope length ``l`` [m], 1x5, ``u_rc = K(l) x_s``."""
        s = float(l) / self.length_unit
        Xt = self.X_scaled(s)
        Kt = np.linalg.solve(Xt.T, self.Y_scaled(s).T).T
        return self.scaling.gain_to_physical(Kt)

    def K_at(self, l: float) -> np.ndarray:
        """Alias of :meth:`K` (the name :class:`~crane_control.ServoGain` uses)."""
        return self.K(l)

    def A_cl(self, l: float) -> np.ndarray:
        """Frozen closed-loop matrix ``A_s(l) + B_s(l) K(l)``."""
        A_s, B_s, _, _ = servo_matrices(self.crane, l, self.tracked)
        return A_s + B_s @ self.K(l)

    def closed_loop(self, l: float, name: str | None = None) -> ct.StateSpace:
        """Frozen-``l`` closed loop ``w -> z`` (``A_cl, B_ef, C_z + D_z K(l)``) as ``ct.StateSpace``."""
        _, _, B_ef, _ = servo_matrices(self.crane, l)
        K = self.K(l)
        nz = self.Cz.shape[0]
        return ct.ss(self.A_cl(l), B_ef, self.Cz + self.Dz @ K, np.zeros((nz, 1)), inputs=["w"],
                     outputs=[f"z[{i}]" for i in range(nz)], states=list(SERVO_STATES),
                     name=name or f"lpv_closed_loop_l{float(l):g}".replace(".", "p"))

    def poles(self, l: float) -> np.ndarray:
        """Frozen closed-loop poles at ``l``."""
        return np.linalg.eigvals(self.A_cl(l))

    def h2_plant(self, l: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A_s, B_s, B_w, C_z, D_z')`` of the H2 cost at ``l``, physical units.

        ``B_w = [B_ef m_j g, reference_weight sqrt(l_min l_max) e5]`` (friction in
        units of the load's weight, reference in units of the range's mean length)
        and ``D_z' = effort_weight D_z``; :attr:`h2_bound` bounds the H2 norm of
        ``(A_s + B_s K, B_w, C_z + D_z' K)`` at every ``l`` in range.
        """
        A_s, B_s, B_ef, _ = servo_matrices(self.crane, l, self.tracked)
        e5 = np.zeros((5, 1))
        e5[4, 0] = self.reference_weight * self.length_unit
        B_w = np.hstack([B_ef * self.scaling.disturbance] + ([e5] if self.reference_weight > 0 else []))
        return A_s, B_s, B_w, self.Cz, self.Dz * self.effort_weight

    def max_gain_norm(self, n: int = 200) -> float:
        """``max_l ||K(l)||_2`` on ``n`` rope lengths."""
        return float(max(np.linalg.norm(self.K(l)) for l in np.linspace(*self.l_range, int(n))))

    @property
    def gamma(self) -> float:
        """The certified H∞ bound (of :attr:`certificate`)."""
        return math.nan if self.certificate is None else self.certificate.gamma

    def summary(self) -> str:
        lines = [f"LpvDesign: K(l) = Y(l) X(l)^-1, basis {{{', '.join(self.basis)}}}, l in "
                 f"[{self.l_range[0]:g}, {self.l_range[1]:g}] m, |l_dot| <= {self.rate_bound:g} m/s"
                 + ("" if self.tracked == "load" else f", tracked {self.tracked!r} (x_e' = r - xi)"),
                 f"  effort_weight {self.effort_weight:g}, decay {self.decay} 1/s, H2 bound {self.h2_bound:.6g}"
                 + (f" (optimum {self.h2_optimum:.6g}, backed off by delta = {self.backoff:g})"
                    if self.backoff is not None else " (the optimum)")
                 + f", max ||K(l)|| {self.max_gain_norm():.4g}",
                 f"  synthesis {self.solve_time:.3f} s ({self.solver})"]
        if self.certificate is not None:
            lines.append("  " + self.certificate.summary().replace("\n", "\n  "))
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    def _repr_html_(self) -> str:
        return "<pre>" + html.escape(self.summary()) + "</pre>"


def _synthesis_lmis(ctx: ScaledProblem, Bw: Poly, names, alpha: float | None, kmax: float | None,
                    margin: float, space):
    """SOS constraints of :func:`design_lpv` (scaled units): H2 bound, decay rate, optional gain bound.

    Returns ``(X, Y, W)`` with ``X(s)``, ``Y(s)`` polynomials of the space's variables; the constraints go
    into ``space``.
    """
    n, nz = 5, ctx.Czt.shape[0]
    a, b = ctx.a, ctx.b
    X = Poly({BASIS_FUNCTIONS[nm]: space.symmetric(n) for nm in names}, (n, n))
    Y = Poly({BASIS_FUNCTIONS[nm]: space.matrix(1, n) for nm in names}, (1, n))
    W = space.symmetric(nz)
    AXBY = ctx.A @ X + ctx.B @ Y
    He = AXBY + AXBY.T
    dX = X.deriv()
    BB = Bw @ Bw.T
    for r in ctx.rates:
        lyap = He - dX.scale(r) if (r != 0.0 and dX.c) else He
        nonnegative_on(space, -(lyap + BB), a, b, margin)
        if alpha is not None and alpha > 0:
            nonnegative_on(space, -(lyap + X.scale(2.0 * alpha * ctx.sc.time)), a, b, margin)
    Mz = Poly.const(ctx.Czt) @ X + Poly.const(ctx.Dzt) @ Y
    # with the margin this also makes X(l) positive definite
    nonnegative_on(space, block_matrix([[Poly({0: W}, (nz, nz)), Mz], [Mz.T, X]]), a, b, margin)
    if kmax is not None:
        # ||K(l)|| <= k_max from X >= nu S^-2 and [[X, Y^T], [Y, k_max^2 nu]] >= 0 (scaled units)
        nu = space.scalar()
        nonnegative_on(space, X - Poly.const(np.diag(1.0 / ctx.sc.state**2)).scale(nu), a, b, 0.0)
        k_blk = Poly({0: (kmax / ctx.sc.input) ** 2 * nu * np.eye(1)}, (1, 1))
        nonnegative_on(space, block_matrix([[X, Y.T], [Y, k_blk]]), a, b, 0.0)
        space.at_least(nu, margin)
    return X, Y, W


def design_lpv(
    crane: CraneParameters | None = None,
    l_range: tuple[float, float] = (0.1, 0.7),
    rate_bound: float | None = None,
    *,
    effort_weight: float = 1.0,
    decay: float | None | str = "default",
    k_max: float | None = None,
    Cz: np.ndarray | None = None,
    Dz: np.ndarray | None = None,
    basis: Sequence[str] = DEFAULT_BASIS,
    reference_weight: float = 1.0,
    solver: str | None = None,
    margin: float = DEFAULT_MARGIN,
    certify: bool = True,
    backend: str = "auto",
    backoff: float | None = DEFAULT_BACKOFF,
    tracked: str = "load",
) -> LpvDesign:
    """Scheduled servo gain ``K(l) = Y(l) X(l)⁻¹`` with a rate-bounded, ``l``-dependent Lyapunov function.

    Parameters
    ----------
    crane : CraneParameters or None
    l_range : (float, float)
        Rope-length range [m].
    rate_bound : float
        ``ρ`` [m/s], ``|l̇| ≤ ρ``; None: :func:`default_rate_bound` (0.42 m/s
        for the laboratory crane: the paper scenario's peak hoisting rate
        and a 5 % margin for the hoist servo's error).
    effort_weight : float
        THE speed-versus-current knob: ``D_z`` (the current's weight) is
        multiplied by it in the H2 cost.  Smaller is faster and stiffer and
        draws more current (larger gains); 1 weighs the current as
        :func:`~crane_control.default_weights` does.  See Notes for measured
        values.
    decay : float, None or "default"
        ``"default"``: :func:`default_decay` (2 s⁻¹ for the laboratory crane).
        Certified decay rate ``α`` [1/s]: ``V̇ ≤ -2αV``, ``V = x_sᵀX(l)⁻¹x_s``,
        along every rope trajectory with ``|l̇| ≤ ρ`` and ``w = 0`` (a floor
        on speed; None for none).  The default 2 s⁻¹ matches the settling
        time of about 2 s that the paper's reference (eq. (29)) asks for.
    k_max : float or None
        Bound on ``||K(l)||_2`` [A per SI unit of x_s] for every ``l``.
    Cz, Dz : ndarray or None
        Weights (:func:`~crane_control.default_weights` when None).
    basis : sequence of str
        Basis of ``X(l)`` and ``Y(l)`` (default ``("1/l", "1", "l")``).
    reference_weight : float
        The reference ``r`` (entering ``x_e``) joins the friction ``w`` as an
        H2 input with this weight [per m, relative to ``sqrt(l_min l_max)``];
        0 for friction only.
    solver : str or None
    margin : float
    certify : bool
        Compute :attr:`LpvDesign.certificate` (``certify_lpv``).
    backend : {"auto", "direct", "cvxpy"}
        How the LMIs reach the solver (as in :func:`certify_lpv`, which the
        certificate uses too): ``"auto"`` (default) compiles them straight
        into Clarabel's matrices, ``"cvxpy"`` builds a cvxpy problem.

    backoff : float or None
        Relative back-off δ (default ``1e-3``) of the H2 bound, and of γ in
        the certificate: the design kept is a strictly feasible point with
        ``sqrt(trace W) ≤ (1 + δ)`` times its optimum
        (:func:`~crane_control.lmi.solve_lmi`); None keeps the optimum.
    tracked : {"load", "trolley"}
        The position whose error the servo integrator integrates: ``"load"``
        (default, the paper's eq. (10)) or ``"trolley"`` (``x_e' = r - ξ``),
        see :func:`~crane_control.linear.servo_matrices`; recorded as
        :attr:`LpvDesign.tracked`.

    Returns
    -------
    LpvDesign

    Notes
    -----
    Variables ``X(l) = Σ X_k b_k(l)``, ``Y(l) = Σ Y_k b_k(l)``, ``W``; with
    ``M = C_z X + D_z' Y`` (``D_z' = effort_weight D_z``), for all
    ``l ∈ [l_min, l_max]`` and ``l̇ = ±ρ`` (Gram/SOS, exact in ``l`` as in
    :func:`certify_lpv`)::

        He{A_s X + B_s Y} - l̇ dX/dl + B_w B_wᵀ ≺ 0
        He{A_s X + B_s Y} - l̇ dX/dl + 2α X     ≺ 0
        [[W, M], [Mᵀ, X]] ⪰ 0,   minimise trace W,

    ``B_w = [B_ef m_j g, reference_weight sqrt(l_min l_max) e5]``
    (:meth:`LpvDesign.h2_plant`).  ``X = P⁻¹`` turns
    ``A_clᵀP + P A_cl + l̇ dP/dl`` into ``He{A_cl X} - l̇ dX/dl`` (since
    ``dP/dl = -P dX/dl P``), hence the minus sign.  The first and third
    bound the H2 norm of every frozen loop by ``sqrt(trace W)``; the second
    certifies the decay rate.  Plain min γ∞ is ill-posed here (the friction
    is matched, its infimum is reached only as ``||K|| → ∞``); the H2 cost
    with a current weight is attained.  The returned certificate is the H∞
    analysis of the resulting ``K(l)`` in physical units.

    What ``effort_weight`` buys on the paper scenario is in
    ``docs/design.md`` (``python benchmarks/bench_lpv.py --scenario``
    regenerates it).

    Raises
    ------
    LMIInfeasibleError
        No such ``X(l)``, ``Y(l)`` exist (e.g. a decay rate too large for
        the rate bound).
    LMIError
        The solver failed, a frozen loop of the result is unstable, or the
        certificate's re-check fails.

    Examples
    --------
    The scheduled gain for the default crane and hoisting rate; its H2 bound holds
    for the frozen loops, as python-control's ``norm`` confirms:

    >>> import control as ct
    >>> import crane_control as cc
    >>> design = cc.design_lpv(certify=False)
    >>> round(design.h2_bound)
    63
    >>> def frozen_h2(l):
    ...     A_s, B_s, B_w, C_z, D_z = design.h2_plant(l)
    ...     K = design.K(l)
    ...     return ct.norm(ct.ss(A_s + B_s @ K, B_w, C_z + D_z @ K, 0), p=2)
    >>> all(frozen_h2(l) <= design.h2_bound for l in (0.1, 0.4, 0.7))
    True
    """
    tracked = check_tracked(tracked)
    p = crane_parameters(crane, "crane")
    lo, hi = check_l_range(l_range)
    if rate_bound is None:
        rate_bound = default_rate_bound((lo, hi))
    rho = positive_real(rate_bound, "rate_bound", allow_zero=True)
    if isinstance(decay, str):
        if decay != "default":
            raise ValueError(f"decay = {decay!r} is invalid: give a rate [1/s] >= 0, None or 'default'")
        decay = default_decay((lo, hi))
    ew = positive_real(effort_weight, "effort_weight")
    alpha = positive_real(decay, "decay", allow_zero=True, allow_none=True)
    kmax = positive_real(k_max, "k_max", allow_none=True)
    rw = positive_real(reference_weight, "reference_weight", allow_zero=True)
    Cz, Dz = _check_weights(p, (lo, hi), Cz, Dz)
    names = _check_basis(basis)
    margin = positive_real(margin, "margin", allow_zero=True)
    backoff = check_backoff(backoff)
    solver_name = resolve_solver(solver)
    sc, L = lmi_units(p, (lo, hi), Cz, Dz)
    model = servo_affine_terms(p, tracked)
    A, B, E = scaled_model(model, sc, L)
    Czt, Dzt = sc.output_map(Cz, Dz * ew)
    a, b = lo / L, hi / L
    rho_t = rho * sc.time / L
    n = 5
    Bw = E
    if rw > 0:
        e5 = np.zeros((n, 1))
        e5[4, 0] = rw * sc.time * L / sc.state[4]  # r in units of L
        Bw = block_matrix([[E, Poly.const(e5)]])
    ctx = ScaledProblem(A=A, B=B, E=E, Czt=Czt, Dzt=Dzt, a=a, b=b, rho_t=rho_t, sc=sc, L=L)
    what = f"design_lpv(l_range={(lo, hi)}, rate_bound={rho:g}, effort_weight={ew:g}, decay={alpha}" \
        f"{_tracked_text(tracked)})"
    backend = resolve_backend(backend, solver_name)

    def trace(v):
        W = v[2]
        return cp.trace(W) if isinstance(W, cp.Expression) else np.trace(W, axis1=-2, axis2=-1)

    def design_of(value, variables, solve_time=0.0, solver_used=solver_name, h2_optimum=math.nan):
        X, Y, W = variables
        Xs = Poly({k: sym(value(v)) for k, v in X.c.items()}, (n, n))
        Ys = Poly({k: value(v) for k, v in Y.c.items()}, (1, n))
        h2 = math.sqrt(max(float(np.trace(value(W))), 0.0)) * sc.output * math.sqrt(1.0 / sc.time)
        return LpvDesign(l_range=(lo, hi), rate_bound=rho, basis=names, crane=p, Cz=Cz, Dz=Dz,
                         effort_weight=ew, reference_weight=rw, decay=alpha, k_max=kmax, h2_bound=h2,
                         solve_time=solve_time, solver=solver_used, X_scaled=Xs, Y_scaled=Ys, scaling=sc, length_unit=L,
                         h2_optimum=h2_optimum, backoff=backoff, tracked=tracked)

    def recheck(value, variables, final):
        return _recheck_design(design_of(value, variables))

    sol, wall = _solve_built(lambda space: _synthesis_lmis(ctx, Bw, names, alpha, kmax, margin, space), trace, 1.0,
                             backend, solver_name, what, recheck=recheck,
                             backoff=None if backoff is None else (1.0 + backoff) ** 2 - 1.0)
    h2_opt = math.sqrt(max(sol.optimum, 0.0)) * sc.output * math.sqrt(1.0 / sc.time)
    if sol.backoff is None:
        backoff = None
    design = design_of(sol.value, sol.variables, wall, sol.info.solver, h2_opt)
    if not certify:
        return design
    cert = certify_lpv(design, solver=solver_name, margin=margin, backend=backend, backoff=backoff or None)
    return dataclasses.replace(design, certificate=cert.certificate)


def _recheck_design(design: LpvDesign, n: int = 50) -> str | None:
    """Why a synthesised design is not acceptable (None when it is): NumPy checks on ``n`` rope lengths.

    Every frozen loop stable; ``X(l) ≻ 0`` and the certified decay rate at ``l̇ = ±ρ``
    (:meth:`LpvDesign.check`); ``||K(l)|| ≤ k_max`` when bounded.
    """
    lo, hi = design.l_range
    for l in np.linspace(lo, hi, n):
        if not np.all(np.linalg.eigvals(design.A_cl(l)).real < 0):
            return f"the frozen loop at l = {l:.4g} m is unstable"
    if design.decay is not None and design.decay > 0:
        res = design.check(n)
        if not res.passed:
            return f"the decay-rate re-check fails: {res}"
    if design.k_max is not None and not design.max_gain_norm(n) <= design.k_max * (1 + 1e-6):
        return f"max ||K(l)|| = {design.max_gain_norm(n):.6g} exceeds k_max = {design.k_max:g}"
    return None
