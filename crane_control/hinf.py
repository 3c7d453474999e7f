"""Robust H∞ state-feedback servo design over the rope-length polytope (Theorem 1).

The design solves the LMIs (14)–(16) of the paper with cvxpy, optionally with
well-posed limits (a gain bound and a Chilali–Gahinet pole region), re-checks
the solution with NumPy eigenvalues independently of the solver and checks the
closed loop on a dense grid of frozen rope lengths with python-control.

Three polytopes are offered (vertices from :func:`crane_control.linear.polytope_vertices`):

``"affine"``
    The entries of ``A_s``, ``B_s`` and ``B_ef`` are affine in
    ``(θ1, θ2) = (l, 1/l)``.  The box
    ``[l_min, l_max] × [1/l_max, 1/l_min]`` contains the curve
    ``θ2 = 1/θ1``, so the LMIs at its four corners certify every frozen
    ``l`` in the range.
``"tangent"``
    The triangle between the chord of ``θ2 = 1/θ1`` and its two end
    tangents: it also contains the curve (three vertices, a proof for every
    frozen ``l``) and is smaller than the box, so it is less conservative.
``"paper"``
    The paper's two vertices ``l ∈ {l_min, l_max}``.  The matrices are not
    affine in ``l`` alone, so this certifies the two vertices only; the
    interior is checked on a grid and reported as it is.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import control as ct
import numpy as np

from ._validation import crane_parameters
from .certificates import Check, HinfCertificate, frozen_hinf_norms, hinf_vertex_eigenvalues
from .linear import (
    POLYTOPES,
    check_l_range,
    check_rope_length,
    check_tracked,
    closed_loop_zw,
    polytope_vertices,
    servo_matrices,
    servo_matrices_theta,
)
from .lmi import (
    DEFAULT_BACKOFF,
    LMIError,
    LMIInfeasibleError,
    LMIScaling,
    SolveInfo,
    as_matrix,
    bounded_real_matrix,
    check_backoff,
    gain_bound_blocks,
    max_eig,
    min_eig,
    pole_region_blocks,
    resolve_solver,
    solve_lmi,
)
from .parameters import CraneParameters
from .riccati import RiccatiInfimum, hinf_riccati_infimum

__all__ = [
    "HinfLimits",
    "LMIScaling",
    "HinfLMIResult",
    "HinfCertificate",
    "HinfDesign",
    "RiccatiInfimum",
    "POLYTOPES",
    "default_weights",
    "design_hinf",
    "hinf_lmi_state_feedback",
    "hinf_riccati_infimum",
    "polytope_vertices",
    "crane_scaling",
    "OPTIMUM_RECHECK_TOLERANCE",
]

DEFAULT_MARGIN = 1e-7
#: Relative slack the optimum of Theorem 1 may miss when no attempt's optimum meets the absolute margin
#: (the optimum only bounds the back-off; the design returned always meets it).
OPTIMUM_RECHECK_TOLERANCE = 1e-6
DEFAULT_GRID = 200


# ---------------------------------------------------------------------------------------------
# limits
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class HinfLimits:
    """Well-posed limits of the H∞ synthesis, imposed as LMIs with the common ``X``.

    Parameters
    ----------
    decay_rate : float or None
        ``α`` [1/s]: every frozen closed-loop pole has ``Re s < -α``.
    cone_angle : float or None
        ``θ`` [deg], ``0 < θ < 90``: poles in the sector of half-angle ``θ``
        around the negative real axis, i.e. damping ratio ``> cos θ``.
    max_pole_speed : float or None
        ``ρ`` [rad/s]: poles in the disk ``|s| < ρ``.
    max_gain : float or None
        Bound on the spectral norm ``||K||_2`` of the physical gain
        (``I_t`` in A per SI unit of ``x_s``).

    Notes
    -----
    The defaults (``α = 0.8 s⁻¹``, ``θ = 60°`` i.e. ζ > 0.5, ``ρ = 30 rad/s``, no
    gain bound) are about the most demanding region for which a common ``X``
    exists over the whole default range ``l ∈ [0.1, 0.7]`` m; see
    :func:`design_hinf`.  ``HinfLimits.none()`` removes every limit: the
    matched friction then drives ``||K|| → ∞`` (see :func:`design_hinf`, "Why limits").
    :meth:`for_crane` scales the rates to another crane; it is what
    ``design_hinf(limits="default")`` uses.

    The pole-region LMIs are Chilali & Gahinet (1996); the gain bound is the
    Schur-complement pair of :func:`crane_control.lmi.gain_bound_blocks`.

    Examples
    --------
    >>> import crane_control as cc
    >>> limits = cc.HinfLimits()
    >>> limits.describe()
    'Re s < -0.8 1/s, cone 60 deg (zeta > 0.500), |s| < 30 rad/s'
    >>> limits.region_contains([-1.0 + 1.0j, -2.0]), limits.region_contains([-0.5])
    (True, False)
    >>> cc.HinfLimits.for_crane(cc.CraneParameters(), (0.1, 0.7)) == limits      # the laboratory crane
    True
    >>> round(cc.HinfLimits.for_crane(None, (1.0, 7.0)).decay_rate, 3)             # ten times larger: slower
    0.253
    >>> cc.HinfLimits(cone_angle=95.0)
    Traceback (most recent call last):
        ...
    ValueError: HinfLimits.cone_angle = 95.0 is invalid: it must be in (0, 90) degrees or None
    """

    decay_rate: float | None = 0.8
    cone_angle: float | None = 60.0
    max_pole_speed: float | None = 30.0
    max_gain: float | None = None

    def __post_init__(self) -> None:
        checks = {
            "decay_rate": (lambda v: v >= 0.0, ">= 0 [1/s]"),
            "cone_angle": (lambda v: 0.0 < v < 90.0, "in (0, 90) degrees"),
            "max_pole_speed": (lambda v: v > 0.0, "> 0 [rad/s]"),
            "max_gain": (lambda v: v > 0.0, "> 0"),
        }
        for name, (ok, valid) in checks.items():
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise TypeError(f"HinfLimits.{name} must be a real number or None, got {value!r}")
            value = float(value)
            if not math.isfinite(value) or not ok(value):
                raise ValueError(f"HinfLimits.{name} = {value!r} is invalid: it must be {valid} or None")
            object.__setattr__(self, name, value)

    @classmethod
    def for_crane(cls, crane: CraneParameters | None = None,
                  l_range: tuple[float, float] = (0.1, 0.7)) -> HinfLimits:
        """The default limits scaled to a crane: rates in units of its pendulum frequency.

        Parameters
        ----------
        crane : CraneParameters or None
            The crane (defaults when None).
        l_range : (float, float)
            Rope-length range [m]; its geometric mean ``L = sqrt(l_min l_max)``
            sets the pendulum frequency ``sqrt(g / L)``.

        Returns
        -------
        HinfLimits
            ``decay_rate = 0.8 s``, ``max_pole_speed = 30 s`` [1/s, rad/s],
            ``cone_angle = 60°``, no gain bound, with
            ``s = sqrt(g / L) / sqrt(9.81 / L_lab)``, ``L_lab = sqrt(0.1 · 0.7)`` m.

        Notes
        -----
        The factor is the mid-range pendulum frequency ``sqrt(g / L)`` (the
        inverse of the time unit in which the LMIs are solved) measured in
        that of the laboratory crane with its default range, which therefore
        gets exactly ``HinfLimits()`` (``s = 1``): its design is unchanged.  A crane of tens of metres of
        rope swings slower; absolute rates would ask for a pole region its
        common Lyapunov function cannot reach (the LMIs are infeasible).
        The cone angle (a damping ratio) has no unit and is kept.
        """
        p = crane_parameters(crane, "crane")
        lo, hi = check_l_range(l_range)
        s = math.sqrt((p.g / math.sqrt(lo * hi)) / (_LAB_G / math.sqrt(_LAB_L_RANGE[0] * _LAB_L_RANGE[1])))
        base = cls()
        return cls(decay_rate=base.decay_rate * s, cone_angle=base.cone_angle,
                   max_pole_speed=base.max_pole_speed * s, max_gain=None)

    @classmethod
    def none(cls) -> HinfLimits:
        """No limits at all (the paper's plain Theorem 1)."""
        return cls(decay_rate=None, cone_angle=None, max_pole_speed=None, max_gain=None)

    @property
    def active(self) -> bool:
        """True when at least one limit is set."""
        return any(v is not None for v in
                   (self.decay_rate, self.cone_angle, self.max_pole_speed, self.max_gain))

    @property
    def min_damping(self) -> float | None:
        """Damping ratio guaranteed by the cone, ``cos θ``."""
        return None if self.cone_angle is None else math.cos(math.radians(self.cone_angle))

    def region_contains(self, poles: np.ndarray, rtol: float = 1e-9) -> bool:
        """Whether all ``poles`` lie in the (closed) pole region."""
        p = np.atleast_1d(np.asarray(poles, dtype=complex))
        ok = True
        if self.decay_rate is not None:
            ok &= bool(np.all(p.real <= -self.decay_rate * (1 - rtol)))
        if self.cone_angle is not None:
            t = math.tan(math.radians(self.cone_angle))
            ok &= bool(np.all(np.abs(p.imag) <= t * (-p.real) * (1 + rtol) + 1e-12))
        if self.max_pole_speed is not None:
            ok &= bool(np.all(np.abs(p) <= self.max_pole_speed * (1 + rtol)))
        return ok

    def describe(self) -> str:
        """One-line human description."""
        if not self.active:
            return "no limits"
        parts = []
        if self.decay_rate is not None:
            parts.append(f"Re s < -{self.decay_rate:g} 1/s")
        if self.cone_angle is not None:
            parts.append(f"cone {self.cone_angle:g} deg (zeta > {self.min_damping:.3f})")
        if self.max_pole_speed is not None:
            parts.append(f"|s| < {self.max_pole_speed:g} rad/s")
        if self.max_gain is not None:
            parts.append(f"||K|| <= {self.max_gain:g}")
        return ", ".join(parts)


# The laboratory crane the absolute HinfLimits() values were chosen for (g [m/s²], l_range [m]).
_LAB_G = 9.81
_LAB_L_RANGE = (0.1, 0.7)


def _limits(limits: HinfLimits | None | str, crane: CraneParameters | None = None,
            l_range: tuple[float, float] = (0.1, 0.7)) -> HinfLimits:
    if limits is None or (isinstance(limits, str) and limits == "none"):
        return HinfLimits.none()
    if isinstance(limits, str) and limits == "default":
        return HinfLimits.for_crane(crane, l_range)
    if not isinstance(limits, HinfLimits):
        raise TypeError(f"limits must be a HinfLimits, None, 'default' or 'none'; got {limits!r}")
    return limits


# ---------------------------------------------------------------------------------------------
# scaling and the generic LMI
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class HinfLMIResult:
    """Result of :func:`hinf_lmi_state_feedback` (physical units).

    ``gamma`` is the certified bound of the returned ``K`` and ``X``;
    ``gamma_optimum`` the optimum of the LMIs, ``gamma <= (1 + backoff) gamma_optimum``;
    ``attempts`` every solve tried and its outcome; ``max_violation`` the largest
    violation of a strict inequality by the NumPy re-check (0 when none).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.hinf import hinf_lmi_state_feedback
    >>> A = np.array([[0.0, 1.0], [0.0, 0.0]])      # a double integrator, w on the position
    >>> B1, B2 = np.array([[1.0], [0.0]]), np.array([[0.0], [1.0]])
    >>> C1, D12 = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [0.0], [1.0]])
    >>> res = hinf_lmi_state_feedback([(A, B2, B1)], C1, D12, limits=cc.HinfLimits.none())
    >>> res.K.shape, res.X.shape, res.info.status
    ((1, 2), (2, 2), 'optimal')
    >>> bool(res.gamma_optimum <= res.gamma <= (1 + res.backoff) * res.gamma_optimum)
    True
    """

    K: np.ndarray
    gamma: float
    X: np.ndarray
    Y: np.ndarray
    info: SolveInfo
    scaling: LMIScaling
    max_violation: float
    gamma_optimum: float = math.nan
    backoff: float | None = None
    attempts: tuple[str, ...] = ()


def _region_scaled(limits: HinfLimits, tau: float) -> dict[str, float | None]:
    return {
        "decay_rate": None if limits.decay_rate is None else limits.decay_rate * tau,
        "cone_angle": None if limits.cone_angle is None else math.radians(limits.cone_angle),
        "max_speed": None if limits.max_pole_speed is None else limits.max_pole_speed * tau,
    }


def _theorem1_lmis(space, svertices, C1t, D12t, limits: HinfLimits, scaling: LMIScaling, margin: float):
    """The Theorem 1 LMIs in scaled units, into ``space``: ``(γ², (X, Y, γ²))``.

    ``X ⪰ ε I``, every vertex's bounded-real and pole-region matrices ``⪯ -ε I``, and the gain bound's
    pair ``⪰ 0`` with ``ν ≥ ε`` (:func:`crane_control.lmi.gain_bound_blocks`).
    """
    n = svertices[0][0].shape[0]
    m = svertices[0][1].shape[1]
    g2 = space.scalar()
    nu = space.scalar() if limits.max_gain is not None else None
    X = space.symmetric(n)
    Y = space.matrix(m, n)
    region = _region_scaled(limits, scaling.time)
    if nu is not None:
        space.at_least(nu, margin)
    space.psd(X, margin)
    M = C1t @ X + D12t @ Y
    for At, B2t, B1t in svertices:
        AXBY = At @ X + B2t @ Y
        space.psd(-bounded_real_matrix(AXBY, B1t, M, g2), margin)
        for _, R in pole_region_blocks(AXBY, X, **region):
            space.psd(-R, margin)
    if nu is not None:
        W = np.diag(1.0 / scaling.state**2)
        for _, G in gain_bound_blocks(X, Y, limits.max_gain / scaling.input, nu, weight=W):
            space.psd(G, 0.0)
    return g2, (X, Y, g2)


def _theorem1_slack(svertices, C1t, D12t, limits: HinfLimits, scaling: LMIScaling, Xt, Kt, g2,
                    relative: bool = False) -> tuple[float, str]:
    """Smallest slack of the Theorem 1 inequalities at ``(X̃, K̃ X̃, γ̃²)`` (scaled units) and where it is.

    The slack of ``F ≺ 0`` is ``-λ_max(F)`` and of ``X ≻ 0`` ``λ_min(X)``, by NumPy eigenvalues; ``Y``
    is rebuilt from the gain, so this checks the gain that is returned, not the solver's ``Y``.  With
    ``relative`` each slack is divided by ``max(1, ||F||_2)``, the scale a solver's tolerance refers to.
    """
    region = _region_scaled(limits, scaling.time)
    Yt = Kt @ Xt

    def scale(F):
        return max(1.0, float(np.linalg.norm(F, 2))) if relative else 1.0

    worst, where = min_eig(Xt) / scale(Xt), "X"
    for i, (At, B2t, B1t) in enumerate(svertices):
        AXBY = At @ Xt + B2t @ Yt
        blocks = [("bounded-real", bounded_real_matrix(AXBY, B1t, C1t @ Xt + D12t @ Yt, g2))]
        for label, R in blocks + pole_region_blocks(AXBY, Xt, **region):
            slack = -max_eig(R) / scale(R)
            if not slack >= worst:
                worst, where = slack, f"vertex {i} {label}"
    return worst, where


def _theorem1_recheck(svertices, C1t, D12t, lim: HinfLimits, sc: LMIScaling, margin: float, relaxed: bool):
    """The NumPy re-check of a Theorem 1 solution for :func:`~crane_control.lmi.solve_lmi`.

    A solution that is returned (``final``) needs every absolute slack ``> ε/2``.  The optimum, which only
    bounds the back-off, needs ``> -ε``, or with ``relaxed`` a relative slack (:func:`_theorem1_slack`)
    ``> -OPTIMUM_RECHECK_TOLERANCE``.
    """

    def recheck(value, variables, final):
        Xv, Yv, g2v = (value(v) for v in variables)
        Xt = (Xv + Xv.T) / 2
        if not min_eig(Xt) > 0:
            return f"X has min eigenvalue {min_eig(Xt):.3g} <= 0"
        Kt = np.linalg.solve(Xt.T, Yv.T).T
        relative = relaxed and not final
        slack, where = _theorem1_slack(svertices, C1t, D12t, lim, sc, Xt, Kt, float(g2v.reshape(-1)[0]),
                                       relative=relative)
        need = 0.5 * margin if final else (-OPTIMUM_RECHECK_TOLERANCE if relative else -margin)
        if not slack > need:
            return f"{'relative ' if relative else ''}slack {slack:.3e} at {where}, needs > {need:.3g}"
        if lim.max_gain is not None and not np.linalg.norm(sc.gain_to_physical(Kt), 2) <= lim.max_gain * (1 + 1e-9):
            return f"||K|| = {np.linalg.norm(sc.gain_to_physical(Kt), 2):.6g} exceeds max_gain = {lim.max_gain:g}"
        return None

    return recheck


def hinf_lmi_state_feedback(
    vertices: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
    C1: np.ndarray,
    D12: np.ndarray,
    *,
    limits: HinfLimits | None = None,
    margin: float = DEFAULT_MARGIN,
    solver: str | None = None,
    scaling: LMIScaling | None = None,
    what: str = "H-infinity state-feedback LMI",
    solver_options: dict | None = None,
    backend: str = "auto",
    backoff: float | None = DEFAULT_BACKOFF,
) -> HinfLMIResult:
    """Polytopic H∞ state feedback by LMIs: minimise γ² over a common ``X``.

    Parameters
    ----------
    vertices : sequence of (A, B2, B1)
        The system ``x' = A x + B2 u + B1 w`` at each vertex.
    C1, D12 : ndarray
        Performance output ``z = C1 x + D12 u``.
    limits : HinfLimits or None
        Gain bound and pole region (none when None).
    margin : float
        Strictness margin ``ε``: every strict inequality ``≺ 0`` is imposed
        as ``⪯ -ε I`` (and ``X ⪰ ε I``) in the scaled coordinates.
    solver : str or None
        cvxpy solver name (Clarabel when None).
    scaling : LMIScaling or None
        Units in which to solve (identity when None).
    solver_options : dict or None
        Solver settings (replace the default attempts,
        :data:`crane_control.lmi.DEFAULT_ATTEMPTS`).
    backend : {"auto", "direct", "cvxpy"}
        ``"direct"`` compiles the LMIs straight into Clarabel's matrices
        (:class:`crane_control.lmi.AffineLMIProgram`), several times faster
        than ``"cvxpy"``, which builds a cvxpy problem (any supported
        solver).  ``"auto"`` (default): direct for Clarabel, cvxpy otherwise
        (:func:`crane_control.lmi.resolve_backend`).  Both describe the same
        problem (:func:`_theorem1_lmis`); their solutions agree to within
        what the certificate allows.
    backoff : float or None
        Relative back-off δ of γ (default ``1e-3``): after the optimum γ*,
        a feasibility problem with ``γ ≤ (1 + δ) γ*`` gives a strictly
        feasible certificate (:func:`crane_control.lmi.solve_lmi`).  None
        returns the optimum itself, which lies on the boundary of
        feasibility.

    Returns
    -------
    HinfLMIResult
        ``K`` with ``u = K x``, ``gamma`` (not squared), physical ``X``, ``Y``.

    Raises
    ------
    LMIInfeasibleError
        The LMIs are infeasible.
    LMIError
        No solver attempt gave a solution that passes the NumPy re-check
        (the message names every attempt).

    Warns
    -----
    crane_control.lmi.LMISolverWarning
        The solution kept has status ``optimal_inaccurate`` (and passed the
        re-check).

    Notes
    -----
    Theorem 1, eqs. (14)–(16): minimise ``γ²`` subject to ``X ≻ 0`` and
    ``[[He{A X + B2 Y}, B1, Mᵀ], [B1ᵀ, -I, 0], [M, 0, -γ² I]] ≺ 0``,
    ``M = C1 X + D12 Y`` at every vertex; ``K = Y X⁻¹``.  The pole region
    adds the Chilali–Gahinet (1996) blocks with the same ``X``.  A solution
    is kept when, with ``Y`` rebuilt as ``K X``, every strict inequality
    holds by NumPy eigenvalues: the optimum's with any slack > 0, the
    back-off's with slack > ε/2 (the solver's feasibility tolerance is far
    below ε).

    Examples
    --------
    With a gain bound the problem is well posed; python-control confirms the bound
    on the closed loop, and the Riccati infimum without the bound is lower:

    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.hinf import hinf_lmi_state_feedback
    >>> from crane_control.riccati import hinf_riccati_infimum
    >>> A = np.array([[0.0, 1.0], [0.0, 0.0]])      # a double integrator, w on the position
    >>> B1, B2 = np.array([[1.0], [0.0]]), np.array([[0.0], [1.0]])
    >>> C1, D12 = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [0.0], [1.0]])
    >>> limits = cc.HinfLimits(decay_rate=None, cone_angle=None, max_pole_speed=None, max_gain=10.0)
    >>> res = hinf_lmi_state_feedback([(A, B2, B1)], C1, D12, limits=limits)
    >>> round(res.gamma, 2), bool(np.linalg.norm(res.K, 2) <= 10.0)
    (1.35, True)
    >>> G = ct.ss(A + B2 @ res.K, B1, C1 + D12 @ res.K, np.zeros((3, 1)))
    >>> bool(ct.linfnorm(G)[0] <= res.gamma)
    True
    >>> round(hinf_riccati_infimum(A, B1, B2, C1, D12, rtol=1e-4).gamma, 2)
    1.27
    """
    lim = HinfLimits.none() if limits is None else _limits(limits)
    if not (isinstance(margin, (int, float)) and math.isfinite(margin) and 0.0 <= margin < 1e-2):
        raise ValueError(f"margin = {margin!r} is invalid: it must be a float in [0, 1e-2)")
    if len(vertices) == 0:
        raise ValueError("vertices is empty: give at least one (A, B2, B1)")
    A0 = as_matrix(vertices[0][0], "A", (None, None))
    n = A0.shape[0]
    if A0.shape != (n, n):
        raise ValueError(f"A has shape {A0.shape}; it must be square")
    phys = []
    for i, v in enumerate(vertices):
        if len(v) != 3:
            raise ValueError(f"vertex {i} must be a tuple (A, B2, B1), got {len(v)} items")
        A = as_matrix(v[0], f"A (vertex {i})", (n, n))
        B2 = as_matrix(v[1], f"B2 (vertex {i})", (n, None))
        B1 = as_matrix(v[2], f"B1 (vertex {i})", (n, None))
        phys.append((A, B2, B1))
    m = phys[0][1].shape[1]
    C1 = as_matrix(C1, "C1", (None, n))
    D12 = as_matrix(D12, "D12", (C1.shape[0], m))
    sc = LMIScaling.identity(n) if scaling is None else scaling
    svertices = [sc.system(*v) for v in phys]
    C1t, D12t = sc.output_map(C1, D12)
    name = resolve_solver(solver)
    attempts = None if solver_options is None else [dict(solver_options)]
    margin = float(margin)
    problem = (svertices, C1t, D12t, lim, sc, margin)
    kwargs = {"what": what, "solver": name, "backend": backend, "attempts": attempts,
              "backoff": None if backoff is None else (1.0 + check_backoff(backoff)) ** 2 - 1.0}
    strict_log: tuple[str, ...] = ()
    try:
        sol = solve_lmi(lambda space: _theorem1_lmis(space, *problem), recheck=_theorem1_recheck(*problem, False),
                        **kwargs)
    except LMIInfeasibleError:
        raise
    except LMIError as strict:
        # The optimum only sets γ*, the bound of the back-off; every attempt's optimum missed its absolute margin
        # (an active pole-region block of a large crane does, by ~1e-6). Accept it at the solver's relative
        # accuracy; what is returned still passes the absolute re-check (final).
        try:
            sol = solve_lmi(lambda space: _theorem1_lmis(space, *problem),
                            recheck=_theorem1_recheck(*problem, True), **kwargs)
        except LMIError as relaxed:
            raise relaxed from strict  # both logs: the absolute re-check's as the cause
        strict_log = (f"absolute re-check of the optimum: {strict}",)
    Xv, Yv, g2v = (sol.value(v) for v in sol.variables)
    Xt = (Xv + Xv.T) / 2
    Kt = np.linalg.solve(Xt.T, Yv.T).T
    gt2 = float(g2v.reshape(-1)[0])
    return HinfLMIResult(
        K=sc.gain_to_physical(Kt),
        gamma=sc.gamma_to_physical(math.sqrt(max(gt2, 0.0))),
        X=sc.X_to_physical(Xt),
        Y=sc.Y_to_physical(Kt @ Xt),
        info=sol.info,
        scaling=sc,
        max_violation=max(0.0, -_theorem1_slack(svertices, C1t, D12t, lim, sc, Xt, Kt, gt2)[0]),
        gamma_optimum=sc.gamma_to_physical(math.sqrt(max(sol.optimum, 0.0))),
        backoff=None if sol.backoff is None else float(backoff),
        attempts=strict_log + sol.attempts,
    )


# ---------------------------------------------------------------------------------------------
# the crane's polytope
# ---------------------------------------------------------------------------------------------



def crane_scaling(crane: CraneParameters, l_range: tuple[float, float], Cz, Dz) -> LMIScaling:
    """Units from the crane's own size: length L, time sqrt(L/g), current m_j g / k_tj.

    Examples
    --------
    The units make the servo model's entries O(1) whatever the crane's size:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.hinf import crane_scaling
    >>> crane = cc.CraneParameters()
    >>> Cz, Dz = cc.default_weights(crane)
    >>> sc = crane_scaling(crane, (0.1, 0.7), Cz, Dz)
    >>> round(sc.time, 3)                                   # sqrt(L / g) [s]
    0.164
    >>> A_s, B_s, B_ef, _ = cc.servo_matrices(crane, 0.4)
    >>> A_t, B_t, _ = sc.system(A_s, B_s, B_ef)
    >>> round(float(np.abs(A_s).max()), 1), round(float(np.abs(A_t).max()), 2)
    (35.3, 1.51)
    """
    L = math.sqrt(l_range[0] * l_range[1])
    tau = math.sqrt(L / crane.g)
    state = np.array([L, 1.0, L / tau, 1.0 / tau, L * tau])
    su = crane.m_j * crane.g / crane.k_tj
    sw = su * crane.k_tj
    sz = max(float(np.linalg.norm(Cz * state[None, :], 2)), float(np.linalg.norm(Dz * su, 2)), 1e-300)
    return LMIScaling(state=state, input=su, disturbance=sw, output=sz, time=tau)


def default_weights(crane: CraneParameters | None = None,
                    l_range: tuple[float, float] = (0.1, 0.7)) -> tuple[np.ndarray, np.ndarray]:
    """Default H∞ weights ``(C_z, D_z)``: ``z = [ξ/0.05 m, γ/0.05 rad, x_e/0.02 m s, I_t/1 A]``.

    Parameters
    ----------
    crane : CraneParameters or None
        Crane (the scales follow its size, see Notes).
    l_range : (float, float)
        Rope-length range; its upper end sets the length scale.

    Returns
    -------
    Cz : (4, 5) ndarray
    Dz : (4, 1) ndarray

    Notes
    -----
    Each output is a state or the current divided by an "acceptable size"
    (Bryson's rule): trolley position 0.05 m, swing 0.05 rad, integrated
    error 0.02 m s and trolley current 1 A for the default crane, whose size
    is ``L = l_max = 0.7`` m.  For another crane the position scales go with
    ``l_max / 0.7`` (and the integrated error with ``(l_max/0.7)^1.5``, a time
    ``sqrt(L/g)`` times a length) and the current with the force per ampere
    needed to accelerate the trolley as the default one, so that a scaled
    crane receives the scaled controller.  ``C_z`` rows are orthogonal to
    ``D_z`` (no cross term).

    Examples
    --------
    >>> import crane_control as cc
    >>> Cz, Dz = cc.default_weights()
    >>> Cz.shape, Dz.shape
    ((4, 5), (4, 1))
    >>> [round(1 / float(v), 3) for v in (Cz[0, 0], Cz[1, 1], Cz[2, 4], Dz[3, 0])]   # acceptable sizes
    [0.05, 0.05, 0.02, 1.0]
    >>> Cz_big, _ = cc.default_weights(None, (1.0, 7.0))                           # a crane ten times larger
    >>> round(1 / float(Cz_big[0, 0]), 3)
    0.5
    """
    p = CraneParameters() if crane is None else crane
    lo, hi = check_l_range(l_range)
    ref = CraneParameters()
    s = hi / 0.7
    cur = (p.m_j / p.k_tj) / (ref.m_j / ref.k_tj) * s  # same acceleration per unit of length
    Cz = np.zeros((4, 5))
    Cz[0, 0] = 1.0 / (0.05 * s)
    Cz[1, 1] = 1.0 / 0.05
    Cz[2, 4] = 1.0 / (0.02 * s**1.5)
    Dz = np.zeros((4, 1))
    Dz[3, 0] = 1.0 / (1.0 * cur)
    return Cz, Dz


# ---------------------------------------------------------------------------------------------
# certificate
# ---------------------------------------------------------------------------------------------


def _vertex_values(crane, vertices, Cz, Dz, K, X, gamma, limits, tracked, load_disturbance=False):
    region = _region_scaled(limits, 1.0)
    return hinf_vertex_eigenvalues(crane, vertices, Cz, Dz, K, X, gamma, decay_rate=region["decay_rate"],
                                   cone_angle=region["cone_angle"], max_speed=region["max_speed"],
                                   tracked=tracked, load_disturbance=load_disturbance)


def _certificate(design_like, K, X, gamma, info_solver, info_status, solve_time, max_violation,
                 grid) -> HinfCertificate:
    d = design_like
    # the design's own servo model (its tracked position), so the re-check proves the loop that was designed
    vmax, vrel, rmax, xmin = _vertex_values(d.crane, d.vertices, d.Cz, d.Dz, K, X, gamma, d.limits, d.tracked,
                                            d.load_disturbance)
    if grid is None or grid is False:
        ls = np.empty(0)
    elif grid is True:
        ls = np.linspace(d.l_range[0], d.l_range[1], DEFAULT_GRID)
    elif isinstance(grid, (int, np.integer)):
        if grid < 2:
            raise ValueError(f"grid = {grid!r} is invalid: give at least 2 points (or False)")
        ls = np.linspace(d.l_range[0], d.l_range[1], int(grid))
    else:
        ls = np.asarray(grid, dtype=float).ravel()
    fn = frozen_hinf_norms(d.crane, K, d.Cz, d.Dz, ls, tracked=d.tracked, load_disturbance=d.load_disturbance)
    norms, maxre = fn.norm, fn.max_real_pole
    return HinfCertificate(
        polytope=d.polytope, vertices=tuple(d.vertices), gamma=float(gamma), vertex_max_eig=vmax,
        vertex_rel_max_eig=vrel,
        region_max_eig=rmax, x_min_eig=xmin, gain_norm=float(np.linalg.norm(K, 2)),
        max_gain=d.limits.max_gain, margin=d.margin, solver=info_solver, status=info_status,
        solve_time=solve_time, max_violation=max_violation, grid_l=ls, grid_norm=norms, grid_max_real=maxre,
        tracked=d.tracked, load_disturbance=d.load_disturbance,
    )


# ---------------------------------------------------------------------------------------------
# the design
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class HinfDesign:
    """A robust H∞ servo design (Theorem 1) and its certificate.

    Attributes
    ----------
    K : (1, 5) ndarray
        State-feedback gain, ``u_rc = I_t = K x_s`` [A per SI unit].
    gamma : float
        Certified bound γ∞ on ``||G_zw||∞`` (not squared).
    X, Y : ndarray
        LMI variables in physical units, ``K = Y X⁻¹``.
    Cz, Dz : ndarray
        Weights of ``z = C_z x_s + D_z u_rc``.
    vertices : list of (float, float)
        ``(l, 1/l)``-coordinates of the polytope vertices.
    certificate : HinfCertificate
    crane : CraneParameters
    l_range : (float, float)
    polytope : str
    limits : HinfLimits
    solve_info : SolveInfo
        The solve whose solution was kept (the back-off's).
    margin : float
    scaling : LMIScaling
    gamma_optimum : float
        The LMI optimum γ*; ``gamma <= (1 + backoff) gamma_optimum``.
    backoff : float or None
        The relative back-off δ of γ (None: ``gamma`` is the optimum itself).
    solve_attempts : tuple of str
        Every solver attempt and its outcome.
    tracked : {"load", "trolley"}
        The position whose error the servo integrator integrates, the model
        the design and its certificate use (:func:`crane_control.linear.servo_matrices`):
        ``"load"`` (the paper) or ``"trolley"``.
    load_disturbance : bool
        Whether the generalized plant has the load-force channel ``w_load``
        besides the matched friction (:func:`design_hinf`).

    Examples
    --------
    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> design = cc.design_hinf(grid=False)
    >>> design.K.shape, design.polytope, design.l_range
    ((1, 5), 'affine', (0.1, 0.7))
    >>> design.limits.region_contains(design.poles(0.4))     # the frozen poles of A_s + B_s K
    True
    >>> G_zw = design.closed_loop(0.4)
    >>> G_zw.input_labels, bool(ct.linfnorm(G_zw)[0] <= design.gamma)
    (['w'], True)
    """

    K: np.ndarray
    gamma: float
    X: np.ndarray
    Y: np.ndarray
    Cz: np.ndarray
    Dz: np.ndarray
    vertices: list
    certificate: HinfCertificate
    crane: CraneParameters
    l_range: tuple[float, float]
    polytope: str
    limits: HinfLimits
    solve_info: SolveInfo
    margin: float
    scaling: LMIScaling = field(repr=False)
    gamma_optimum: float = math.nan
    backoff: float | None = None
    solve_attempts: tuple[str, ...] = field(default=(), repr=False)
    tracked: str = "load"
    load_disturbance: bool = False

    @property
    def solver(self) -> str:
        return self.solve_info.solver

    def A_cl(self, l: float) -> np.ndarray:
        """Frozen-l closed-loop matrix ``A_s(l) + B_s(l) K``."""
        A_s, B_s, _, _ = servo_matrices(self.crane, check_rope_length(l), self.tracked)
        return A_s + B_s @ self.K

    def poles(self, l: float) -> np.ndarray:
        """Frozen-l closed-loop poles."""
        return np.linalg.eigvals(self.A_cl(l))

    def closed_loop(self, l: float, name: str | None = None) -> ct.StateSpace:
        """Frozen-l closed loop ``G_zw`` from ``w = -F_n`` (and ``w_load``) to ``z[0..nz-1]``.

        States ``xi, gamma, xi_dot, gamma_dot, x_e``; input ``w``, and
        ``w_load`` when the design has the load channel.  Its
        ``control.linfnorm`` is the frozen norm of the certificate's grid
        (:func:`crane_control.linear.closed_loop_zw`).
        """
        return closed_loop_zw(self.crane, l, self.K, self.Cz, self.Dz, name=name, tracked=self.tracked,
                              load_disturbance=self.load_disturbance)

    def check(self, K: np.ndarray | None = None, X: np.ndarray | None = None, gamma: float | None = None,
              grid: bool | int | np.ndarray = True) -> Check:
        """Re-check the certificate with NumPy eigenvalues, optionally for another K, X or γ.

        Parameters
        ----------
        K, X, gamma : optional
            Replace the design's gain, Lyapunov variable or bound (``Y = K X``).
            A perturbed ``K`` or ``X`` normally makes the check fail.
        grid : bool, int or array_like
            Dense-grid check: True (200 points), a number of points, explicit
            rope lengths, or False to skip.

        Returns
        -------
        Check
            See :meth:`HinfCertificate.check`; its ``certificate`` is the
            re-evaluated :class:`HinfCertificate`.

        Notes
        -----
        Evaluates the matrix of eq. (15) at every vertex with ``Y = K X`` and
        takes its largest eigenvalue (``numpy.linalg.eigvalsh``), plus the
        Chilali–Gahinet blocks and ``λ_min(X)``, and the frozen-l norms
        (``control.linfnorm``) on the grid.  Nothing from the solver is
        reused except the numbers passed in.
        """
        K = self.K if K is None else as_matrix(K, "K", self.K.shape)
        X = self.X if X is None else as_matrix(X, "X", self.X.shape)
        g = self.gamma if gamma is None else float(gamma)
        info = self.solve_info
        return _certificate(self, K, X, g, info.solver, info.status, info.solve_time,
                            self.certificate.max_violation, grid).check()

    def summary(self) -> str:
        k = ", ".join(f"{v:.4g}" for v in self.K.ravel())
        tracking = "" if self.tracked == "load" else f", tracked {self.tracked!r} (x_e' = r - xi)"
        tracking += ", load disturbance w_load" if self.load_disturbance else ""
        head = (f"HinfDesign: polytope {self.polytope!r}, l in [{self.l_range[0]:g}, {self.l_range[1]:g}] m"
                f"{tracking}, limits: {self.limits.describe()}\n  K = [{k}]  (u_rc = K x_s, A per SI unit)\n"
                f"  gamma_inf = {self.gamma:.6g}" + self._backoff_text() + "\n")
        return head + self.certificate.summary()

    def _backoff_text(self) -> str:
        if self.backoff is None:
            return " (the LMI optimum)"
        return f" (LMI optimum {self.gamma_optimum:.6g}, backed off by delta = {self.backoff:g})"

    def __str__(self) -> str:
        return self.summary()

    def _repr_html_(self) -> str:
        k = ", ".join(f"{v:.4g}" for v in self.K.ravel())
        return (f"<p><b>HinfDesign</b> polytope <code>{self.polytope}</code>, l &isin; "
                f"[{self.l_range[0]:g}, {self.l_range[1]:g}] m, limits: {html.escape(self.limits.describe())}"
                f"<br>K = [{k}]<br>&gamma;<sub>&infin;</sub> = {self.gamma:.6g}</p>"
                + self.certificate._repr_html_())


@dataclass(frozen=True)
class _Spec:
    crane: CraneParameters
    vertices: list
    Cz: np.ndarray
    Dz: np.ndarray
    limits: HinfLimits
    scaling: LMIScaling
    l_range: tuple
    polytope: str
    margin: float
    tracked: str = "load"
    load_disturbance: bool = False

    def vertex_model(self, t1: float, t2: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B2, B1)`` of the design's model at the vertex ``(t1, t2)``."""
        return servo_matrices_theta(self.crane, t1, t2, self.tracked, load_disturbance=self.load_disturbance)


def _diagnose_infeasible(spec: _Spec, solver: str) -> str:
    """Which vertices are infeasible on their own (a quick feasibility solve per vertex)."""
    bad, unresolved = [], []
    for t1, t2 in spec.vertices:
        try:
            hinf_lmi_state_feedback([spec.vertex_model(t1, t2)], spec.Cz, spec.Dz,
                                    limits=spec.limits, margin=spec.margin, solver=solver,
                                    scaling=spec.scaling, backoff=None)
        except LMIInfeasibleError as exc:
            bad.append(f"(l={t1:.4g}, 1/l={t2:.4g}): {exc.status}")
        except LMIError as exc:
            unresolved.append(f"(l={t1:.4g}, 1/l={t2:.4g}): {exc.status}")
    if bad:
        return "infeasible on its own at vertex " + "; ".join(bad)
    if unresolved:
        return "no vertex is infeasible on its own; unresolved alone: " + "; ".join(unresolved)
    return "each vertex is feasible alone; no common X exists for all vertices together"


def design_hinf(
    crane: CraneParameters | None = None,
    l_range: tuple[float, float] = (0.1, 0.7),
    Cz: np.ndarray | None = None,
    Dz: np.ndarray | None = None,
    polytope: str = "affine",
    solver: str | None = None,
    *,
    limits: HinfLimits | None | str = "default",
    margin: float = DEFAULT_MARGIN,
    grid: bool | int | np.ndarray = True,
    solver_options: dict | None = None,
    backend: str = "auto",
    backoff: float | None = DEFAULT_BACKOFF,
    tracked: str = "load",
    load_disturbance: bool = False,
) -> HinfDesign:
    """Robust H∞ state-feedback servo gain over the rope-length polytope (Theorem 1).

    Parameters
    ----------
    crane : CraneParameters or None
        Crane (defaults when None).
    l_range : (float, float)
        Rope-length range ``(l_min, l_max)`` [m], ``0 < l_min < l_max``.
    Cz, Dz : ndarray or None
        Weights of ``z = C_z x_s + D_z u_rc``, shapes ``(nz, 5)`` and
        ``(nz, 1)``; :func:`default_weights` when both are None.
    polytope : {"affine", "paper", "tangent"}
        ``"affine"``: four vertices of the ``(l, 1/l)`` box, a proof for
        every frozen ``l`` in range.  ``"tangent"``: the three vertices of
        the triangle between the chord of ``1/l`` and its end tangents, also
        a proof for every frozen ``l`` and less conservative (default crane:
        γ∞ 61.1 instead of 64.6).  ``"paper"``: the two vertices in ``l``.
    solver : str or None
        ``"CLARABEL"`` (default) or ``"MOSEK"`` when installed (see
        :data:`crane_control.lmi.SUPPORTED_SOLVERS`; SCS is refused: it ends
        ``optimal_inaccurate`` on these LMIs).
    limits : HinfLimits, None, "default" or "none"
        Pole region and gain bound; ``"default"`` is
        :meth:`HinfLimits.for_crane` (``HinfLimits()`` for the laboratory
        crane, rates scaled by its pendulum frequency for another crane),
        None or ``"none"`` the unlimited Theorem 1.
    margin : float
        Strictness margin (scaled units): ``≺ 0`` is imposed as ``⪯ -ε I``.
    grid : bool, int or array_like
        Dense-grid check of the certificate (200 points when True).
    solver_options : dict or None
        Solver settings (passed to ``cvxpy.Problem.solve`` or to Clarabel).
    backend : {"auto", "direct", "cvxpy"}
        How the LMIs reach the solver, see :func:`hinf_lmi_state_feedback`;
        ``"auto"`` (default) compiles them directly for Clarabel, skipping
        cvxpy (same matrices, same answer, several times faster), and uses
        cvxpy for any other solver.
    backoff : float or None
        Relative back-off δ of γ∞ (default ``1e-3``): the gain returned is
        that of a strictly feasible certificate with ``γ∞ ≤ (1 + δ) γ*``,
        γ* the LMI optimum (:attr:`HinfDesign.gamma_optimum`), solved as a
        feasibility problem after the optimisation; None returns the optimum
        itself, whose inequalities hold only to the solver's last digits.
    tracked : {"load", "trolley"}
        The position whose error the servo integrator integrates:
        ``"load"`` (default, the paper's eq. (10), ``x_e' = r - x_p``) or
        ``"trolley"`` (``x_e' = r - ξ``); see
        :func:`crane_control.linear.servo_matrices`.  Recorded as
        :attr:`HinfDesign.tracked`, so the certificate's re-check and the
        closed loop use the same model.
    load_disturbance : bool
        Add a horizontal force at the load (wind, a push) as a second
        disturbance channel ``w_load`` [N] besides the matched friction
        (:func:`crane_control.linear.load_force_column`), so ``γ∞`` bounds
        the gain from both forces to ``z``.  Recorded as
        :attr:`HinfDesign.load_disturbance`.  Default False (the paper).

    Returns
    -------
    HinfDesign

    Raises
    ------
    ValueError
        Bad weights, range, polytope or solver name.
    LMIInfeasibleError
        The LMIs are infeasible; the message names the vertices that are
        infeasible on their own, if any.
    LMIError
        The solver failed or warned, or the NumPy re-check rejects the
        solution at a vertex (named in the message and ``.vertex``).

    Notes
    -----
    Theorem 1, eqs. (12)–(16): minimise ``γ∞²`` subject to ``X ≻ 0`` and
    ``[[He{A_s X + B_s Y}, B_ef, M_sᵀ], [B_efᵀ, -I, 0], [M_s, 0, -γ∞² I]] ≺ 0``
    with ``M_s = C_z X + D_z Y`` at every vertex; ``K = Y X⁻¹``,
    ``u_rc = K x_s``.  ``B_ef`` depends on ``1/l`` as well (it is
    ``B_s / k_tj``) and is evaluated at each vertex.  The LMIs are solved in
    units built from the crane (length ``sqrt(l_min l_max)``, time
    ``sqrt(L/g)``, current ``m_j g / k_tj``), see :class:`LMIScaling`.

    Why limits.  The friction is matched (``B_ef = B_s / k_tj``), so a large
    gain cancels it: without limits the frozen-l infimum of γ∞ is
    ``||D_z|| / k_tj`` and is approached only as ``||K|| → ∞``.  The
    default weights are :func:`default_weights` (Bryson-style) and the
    default pole region ``Re s < -0.8 s⁻¹``, 60° cone (ζ > 0.5),
    ``|s| < 30 rad/s`` (:meth:`HinfLimits.for_crane`); why, and what the
    resulting loop does, is in ``docs/design.md``.

    Examples
    --------
    The default design, a proof for every frozen rope length in [0.1, 0.7] m, and
    a python-control check of its bound at some lengths:

    >>> import control as ct
    >>> import crane_control as cc
    >>> design = cc.design_hinf()
    >>> len(design.vertices), round(design.gamma)
    (4, 65)
    >>> all(ct.linfnorm(design.closed_loop(l))[0] <= design.gamma for l in (0.1, 0.4, 0.7))
    True

    The servo integrator may integrate the trolley's position error instead:

    >>> trolley = cc.design_hinf(tracked="trolley", grid=False)
    >>> trolley.tracked, trolley.check(grid=20).passed
    ('trolley', True)
    """
    spec = _design_spec(crane, l_range, Cz, Dz, polytope, limits, margin, tracked, load_disturbance)
    solver_name = resolve_solver(solver)
    what = (f"design_hinf(polytope={spec.polytope!r}, l_range={spec.l_range}"
            + ("" if spec.tracked == "load" else f", tracked={spec.tracked!r}")
            + (", load_disturbance=True" if spec.load_disturbance else "") + ")")
    res = _solve_theorem1(spec, solver_name, what, solver_options, backend, backoff)
    cert = _certificate(spec, res.K, res.X, res.gamma, res.info.solver, res.info.status,
                        res.info.solve_time, res.max_violation, grid)
    _raise_unless_certified(spec, cert, res, what)
    return HinfDesign(K=res.K, gamma=res.gamma, X=res.X, Y=res.Y, Cz=spec.Cz, Dz=spec.Dz,
                      vertices=spec.vertices, certificate=cert, crane=spec.crane, l_range=spec.l_range,
                      polytope=spec.polytope, limits=spec.limits, solve_info=res.info, margin=spec.margin,
                      scaling=spec.scaling, gamma_optimum=res.gamma_optimum, backoff=res.backoff,
                      solve_attempts=res.attempts, tracked=spec.tracked, load_disturbance=spec.load_disturbance)


def _design_spec(crane, l_range, Cz, Dz, polytope, limits, margin, tracked="load", load_disturbance=False) -> _Spec:
    """Validate the inputs of :func:`design_hinf` and collect the problem data (weights, vertices, units)."""
    tracked = check_tracked(tracked)
    if not isinstance(load_disturbance, (bool, np.bool_)):
        raise TypeError(f"load_disturbance must be True or False, got {load_disturbance!r}")
    p = crane_parameters(crane, "crane")
    l_range = check_l_range(l_range)
    if polytope not in POLYTOPES:
        raise ValueError(f"polytope = {polytope!r} is unknown; valid polytopes: {list(POLYTOPES)}")
    lim = _limits(limits, p, l_range)
    if (Cz is None) != (Dz is None):
        raise ValueError("give both Cz and Dz, or neither (the defaults of default_weights())")
    if Cz is None:
        Cz, Dz = default_weights(p, l_range)
    Cz = as_matrix(Cz, "Cz", (None, 5))
    Dz = as_matrix(Dz, "Dz", (Cz.shape[0], 1))
    if not np.any(Dz):
        raise ValueError("Dz is zero: the input must be weighted (Dz != 0), else the H-infinity problem "
                         "is singular")
    vertices = polytope_vertices(l_range, polytope)
    scaling = crane_scaling(p, l_range, Cz, Dz)
    return _Spec(p, vertices, Cz, Dz, lim, scaling, l_range, polytope, float(margin), tracked,
                 bool(load_disturbance))


def _solve_theorem1(spec: _Spec, solver_name: str, what: str, solver_options, backend: str,
                    backoff: float | None) -> HinfLMIResult:
    """Solve the vertex LMIs; an infeasible problem names the vertices infeasible on their own."""
    try:
        return hinf_lmi_state_feedback([spec.vertex_model(t1, t2) for t1, t2 in spec.vertices],
                                       spec.Cz, spec.Dz, limits=spec.limits, margin=spec.margin,
                                       solver=solver_name, scaling=spec.scaling, what=what,
                                       solver_options=solver_options, backend=backend, backoff=backoff)
    except LMIInfeasibleError as exc:
        diag = _diagnose_infeasible(spec, solver_name)
        raise LMIInfeasibleError(f"{exc}; {diag}", problem=what, status=exc.status, solver=exc.solver,
                                 vertex=None) from exc


def _raise_unless_certified(spec: _Spec, cert: HinfCertificate, res: HinfLMIResult, what: str) -> None:
    """Turn a failed NumPy re-check (vertex, X, gain bound, grid) into an LMIError naming the culprit."""
    for (t1, t2), v, r in zip(spec.vertices, cert.vertex_rel_max_eig, cert.region_max_eig, strict=True):
        bad = {k: x for k, x in r.items() if not x < 0}
        if not v < 0 or bad:
            raise LMIError(
                f"{what}: solver {res.info.solver} reported {res.info.status!r}, but the NumPy re-check "
                f"fails at vertex (l={t1:.4g}, 1/l={t2:.4g}): max eig of the H-inf LMI {v:.3e}"
                + (f", pole-region blocks {bad}" if bad else "") + "; the gain is not certified",
                problem=what, status="check failed", solver=res.info.solver, vertex=(t1, t2))
    if not cert.x_min_eig > 0:
        raise LMIError(f"{what}: NumPy re-check: X is not positive definite (min eig {cert.x_min_eig:.3e})",
                       problem=what, status="check failed", solver=res.info.solver)
    if not (spec.limits.max_gain is None or cert.gain_norm <= spec.limits.max_gain * (1 + 1e-6)):
        raise LMIError(f"{what}: ||K|| = {cert.gain_norm:.6g} exceeds max_gain = {spec.limits.max_gain:g}",
                       problem=what, status="check failed", solver=res.info.solver)
    # the paper's two vertices prove the interior only when the model is affine in 1/l alone (trolley integrator)
    proves_interior = spec.polytope != "paper" or spec.tracked == "trolley"
    if proves_interior and cert.grid_l.size and not cert.check().passed:  # only the grid is left
        raise LMIError(
            f"{what}: the vertex proof holds but the grid check contradicts it: worst ||G_zw|| "
            f"{cert.worst_norm:.6g} > gamma {res.gamma:.6g} at l = {cert.worst_l:.4g} m (numerically unreliable)",
            problem=what, status="check failed", solver=res.info.solver, vertex=(cert.worst_l, 1 / cert.worst_l))
