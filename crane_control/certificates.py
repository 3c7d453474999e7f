"""Certificates of the designs and what proves them, re-checkable with NumPy in physical units.

Every verification of the package returns one type, :class:`Check`: whether
it passed, the worst value of the checked quantity and where it occurs, the
points checked, a readable summary and the certificate whose matrices a
reader re-checks.  :class:`HinfCertificate` (Theorem 1) and
:class:`MracCertificate` (eq. (23) and Theorem 2) hold the numbers: the
largest eigenvalue of every printed inequality at every vertex, evaluated
with ``numpy.linalg.eigvalsh`` from the physical matrices, and the
dense-grid frozen-l checks; their ``check()`` turns them into a
:class:`Check`.  :func:`hinf_vertex_eigenvalues` and
:func:`frozen_hinf_norms` compute them.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control as ct
import numpy as np

from .linear import servo_matrices_stack, servo_matrices_theta
from .lmi import bounded_real_matrix, equilibrated_max_eig, max_eig, min_eig, pole_region_blocks, sym
from .parameters import CraneParameters

__all__ = [
    "Check",
    "HinfCertificate",
    "MracCertificate",
    "FrozenNorms",
    "frozen_hinf_norms",
    "hinf_vertex_eigenvalues",
    "GRID_RTOL",
]

#: Relative tolerance of the grid verdict ``||G_zw(l)||∞ <= γ (1 + rtol)``.
GRID_RTOL = 1e-6


def _fmt_value(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.5g}"
    if isinstance(v, (tuple, list, np.ndarray)):
        return "(" + ", ".join(_fmt_value(x) for x in v) + ")"
    return str(v)


@dataclass(frozen=True, eq=False)
class Check:
    """The result of a verification: the verdict, the worst value, where it is, and what was checked.

    Every ``check()`` of the package and :func:`~crane_control.certify_lpv`
    return this type.

    Attributes
    ----------
    what : str
        The inequality checked, citing the paper's equation (or the reference
        it comes from), with the condition the worst value must meet.
    passed : bool
        The inequality holds at every point checked (and every part passed).
    worst : float
        The worst value of the checked quantity: the largest (relative)
        eigenvalue of an inequality that must be negative, the smallest of one
        that must be positive, the largest norm of a bound (``nan`` when
        nothing was evaluated).
    where : dict or None
        Where the worst value occurs, by coordinate name (e.g.
        ``{"l": 0.14, "l_dot": -0.4}`` or a vertex ``{"l": 0.1, "1/l": 10}``);
        None when the value is not tied to a point.
    grid : ndarray
        The points checked: shape ``(n,)`` or ``(n, k)`` with one row of
        coordinates per point (empty when the check is not on points).
    values : ndarray
        The checked quantity at each point of :attr:`grid` (empty when the
        check is not on points).
    parts : tuple of Check
        Sub-checks (e.g. the vertex LMIs, ``X ≻ 0``, the dense grid); a check
        with parts passes when every part passes, and reports the worst value
        of the first part that fails (of the first part when all pass).
    certificate : object or None
        The object holding the matrices a reader re-checks with NumPy.

    Notes
    -----
    ``str(check)`` is :attr:`summary`.

    Examples
    --------
    >>> from crane_control import Check
    >>> c = Check.on_grid("x^2 - 1 < 0 on [-0.5, 0.5]", [x**2 - 1 for x in (-0.5, 0.0, 0.5)],
    ...                   [-0.5, 0.0, 0.5], upper=0.0, names=("x",))
    >>> c.passed, c.worst, c.where
    (True, -0.75, {'x': -0.5})
    """

    what: str
    passed: bool
    worst: float
    where: dict[str, Any] | None = None
    grid: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    values: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    parts: tuple[Check, ...] = ()
    certificate: Any = field(default=None, repr=False)

    @classmethod
    def on_grid(cls, what: str, values: Any, points: Any, *, upper: float | None = None,
                lower: float | None = None, strict: bool = True, names: Sequence[str] = ("l",),
                certificate: Any = None) -> Check:
        """Check ``values < upper`` (or ``values > lower``) at every point; the worst is the extreme value.

        Parameters
        ----------
        what : str
            The inequality, as for :attr:`what`.
        values : array_like, shape (n,)
            The checked quantity at each point (``nan`` fails).
        points : array_like, shape (n,) or (n, k)
            The points, one row of ``k`` coordinates each.
        upper, lower : float or None
            The bound; give exactly one.
        strict : bool
            ``<`` (``>``) when True, ``<=`` (``>=``) when False.
        names : sequence of str
            The coordinates' names, for :attr:`where`.
        certificate : object or None
            See :attr:`certificate`.
        """
        if (upper is None) == (lower is None):
            raise ValueError("give exactly one of upper= and lower=")
        v = np.asarray(values, dtype=float).ravel()
        pts = np.asarray(points, dtype=float)
        if pts.shape[:1] != v.shape:
            raise ValueError(f"values has {v.size} entries but points has shape {pts.shape}")
        if v.size == 0:
            return cls(what=what, passed=True, worst=math.nan, where=None, grid=pts, values=v,
                       certificate=certificate)
        # argmax/argmin return the first nan, so a nan is reported, and fails, where it is
        i = int(np.argmax(v)) if upper is not None else int(np.argmin(v))
        worst = float(v[i])
        if upper is not None:
            passed = worst < upper if strict else worst <= upper
        else:
            passed = worst > lower if strict else worst >= lower
        row = np.atleast_1d(pts[i])
        where = {n: float(x) for n, x in zip(names, row, strict=True)}
        return cls(what=what, passed=bool(passed), worst=worst, where=where, grid=pts, values=v,
                   certificate=certificate)

    @classmethod
    def all_of(cls, what: str, parts: Sequence[Check], certificate: Any = None) -> Check:
        """A check that passes when every part passes; it reports the first failing part's worst value."""
        parts = tuple(parts)
        if not parts:
            raise ValueError("a check needs at least one part")
        decisive = next((c for c in parts if not c.passed), parts[0])
        return cls(what=what, passed=all(c.passed for c in parts), worst=decisive.worst,
                   where=decisive.where, grid=decisive.grid, values=decisive.values, parts=parts,
                   certificate=certificate)

    @property
    def summary(self) -> str:
        """One paragraph: the inequality, the worst value and where, the points checked, the verdict."""
        verdict = "passed" if self.passed else "FAILED"
        at = "" if not self.where else " at " + ", ".join(f"{k} = {_fmt_value(v)}" for k, v in self.where.items())
        on = f" on {self.grid.shape[0]} points" if self.grid.size else ""
        head = f"{self.what}: worst {_fmt_value(self.worst)}{at}{on} -> {verdict}"
        if not self.parts:
            return head
        return head + "".join("\n  - " + p.summary.replace("\n", "\n    ") for p in self.parts)

    def __str__(self) -> str:
        return self.summary

    def _repr_html_(self) -> str:
        return "<pre>" + html.escape(self.summary) + "</pre>"


@dataclass(frozen=True, eq=False)
class FrozenNorms:
    """``||G_zw(l)||∞`` on a set of frozen rope lengths (``inf`` where unstable).

    Returned by :func:`frozen_hinf_norms` (no bound) and by
    :func:`crane_control.hinf_norms` (with the design's ``gamma``).

    Attributes
    ----------
    l : ndarray
        Rope lengths [m].
    norm : ndarray
        ``||G_zw(l)||∞`` (``inf`` where the frozen loop is unstable).
    max_real_pole : ndarray
        Largest real part of the frozen closed-loop poles [1/s].
    peak_frequency : ndarray
        Frequency [rad/s] of the peak (nan where unstable).
    gamma : float or None
        The bound the norms are compared with (a design's γ∞), if any.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.certificates import frozen_hinf_norms
    >>> Cz, Dz = cc.default_weights()
    >>> norms = frozen_hinf_norms(cc.CraneParameters(), cc.lqr_integral_gain().K, Cz, Dz, [0.2, 0.4, 0.6])
    >>> norms.l.tolist(), norms.norm.shape, norms.stable
    ([0.2, 0.4, 0.6], (3,), True)
    >>> bool(norms.worst_norm == norms.norm.max()), norms.gamma is None
    (True, True)
    """

    l: np.ndarray
    norm: np.ndarray
    max_real_pole: np.ndarray
    peak_frequency: np.ndarray
    gamma: float | None = None

    @property
    def worst_l(self) -> float:
        """The length of the largest norm [m]."""
        return float(self.l[int(np.argmax(self.norm))])

    @property
    def worst_norm(self) -> float:
        """The largest norm on the lengths."""
        return float(np.max(self.norm))

    @property
    def stable(self) -> bool:
        """Every frozen loop is stable."""
        return bool(np.all(self.max_real_pole < 0))

    @property
    def within_bound(self) -> bool:
        """Stable everywhere and ``norm <= gamma (1 + 1e-6)``; ValueError without a ``gamma``."""
        if self.gamma is None:
            raise ValueError("within_bound needs a bound: these FrozenNorms have gamma = None "
                             "(crane_control.hinf_norms sets the design's gamma)")
        return self.stable and bool(np.all(self.norm <= self.gamma * (1 + 1e-6)))

    def __str__(self) -> str:
        head = (f"FrozenNorms: {self.l.size} lengths in [{self.l.min():g}, {self.l.max():g}] m, worst "
                f"||G_zw|| = {self.worst_norm:.6g} at l = {self.worst_l:.4g} m")
        if self.gamma is None:
            return head
        return f"{head}, gamma = {self.gamma:.6g}, {'within' if self.within_bound else 'NOT within'} the bound"


def frozen_hinf_norms(crane: CraneParameters, K: np.ndarray, Cz: np.ndarray, Dz: np.ndarray,
                      ls: Sequence[float] | np.ndarray, tol: float = 1e-10, *,
                      tracked: str = "load", load_disturbance: bool = False) -> FrozenNorms:
    """Frozen-l closed-loop ``||G_zw||∞`` with python-control on the rope lengths ``ls``.

    ``tracked`` is the servo integrator's position
    (:func:`~crane_control.linear.servo_matrices`); ``load_disturbance``
    adds the load-force input ``w_load``
    (:func:`~crane_control.linear.load_force_column`).

    Notes
    -----
    ``G_zw`` is :func:`crane_control.linear.closed_loop_zw`; the norm is
    ``control.linfnorm`` (SLICOT AB13DD) with tolerance ``tol``.  Unstable
    loops get ``inf`` (and a nan peak frequency).  The closed-loop matrices
    and their eigenvalues are computed for all lengths at once (the same
    arithmetic as :func:`~crane_control.linear.closed_loop_zw`, entry by
    entry); only the norm itself is one call per length.

    Examples
    --------
    The norm at each length is python-control's ``linfnorm`` of the frozen loop:

    >>> import control as ct
    >>> import crane_control as cc
    >>> from crane_control.certificates import frozen_hinf_norms
    >>> from crane_control.linear import closed_loop_zw
    >>> crane, K = cc.CraneParameters(), cc.lqr_integral_gain().K
    >>> Cz, Dz = cc.default_weights()
    >>> norms = frozen_hinf_norms(crane, K, Cz, Dz, [0.2, 0.4, 0.6])
    >>> round(float(norms.norm[1]), 3), round(float(ct.linfnorm(closed_loop_zw(crane, 0.4, K, Cz, Dz))[0]), 3)
    (0.508, 0.508)
    """
    L = np.asarray(ls, dtype=float).ravel()
    norm = np.full(L.size, math.inf)
    fpk = np.full(L.size, math.nan)
    if L.size == 0:
        return FrozenNorms(l=L, norm=norm, max_real_pole=np.empty(0), peak_frequency=fpk)
    K = np.atleast_2d(np.asarray(K, dtype=float))
    A_s, B_s, B_ef = servo_matrices_stack(crane, L, tracked, load_disturbance=load_disturbance)
    A_cl = A_s + B_s @ K
    C = np.asarray(Cz, dtype=float) + np.asarray(Dz, dtype=float).reshape(-1, 1) @ K
    D = np.zeros((C.shape[0], B_ef.shape[2]))
    mr = np.linalg.eigvals(A_cl).real.max(axis=-1)
    for i in np.flatnonzero(mr < 0):
        g, f = ct.linfnorm(ct.ss(A_cl[i], B_ef[i], C, D), tol=tol)
        norm[i], fpk[i] = float(g), float(f)
    return FrozenNorms(l=L, norm=norm, max_real_pole=mr, peak_frequency=fpk)


def hinf_vertex_eigenvalues(crane: CraneParameters, vertices, Cz, Dz, K, X, gamma, *,
                            decay_rate: float | None = None, cone_angle: float | None = None,
                            max_speed: float | None = None, tracked: str = "load",
                            load_disturbance: bool = False):
    """The printed LMIs of Theorem 1 in physical units at every vertex: largest eigenvalues.

    Parameters
    ----------
    crane : CraneParameters
    vertices : sequence of (θ1, θ2)
        ``(l, 1/l)``-coordinates.
    Cz, Dz, K, X : ndarray
        Physical weights, gain (``u = K x_s``) and Lyapunov variable; ``Y = K X``.
    gamma : float
        The bound γ∞ (not squared).
    decay_rate, cone_angle, max_speed : float or None
        The pole region: ``α`` [1/s], ``θ`` [rad], ``ρ`` [rad/s].
    tracked : {"load", "trolley"}
        The servo integrator's position of the model
        (:func:`~crane_control.linear.servo_matrices`).
    load_disturbance : bool
        ``B_ef`` with the load-force column
        (:func:`~crane_control.linear.servo_matrices_theta`).

    Returns
    -------
    vertex_max_eig : tuple of float
        ``λ_max`` of eq. (15) at each vertex.
    vertex_rel_max_eig : tuple of float
        ``λ_max`` of the same matrix equilibrated by its diagonal
        (:func:`crane_control.lmi.equilibrated_max_eig`): same sign, unit-free.
    region_max_eig : tuple of dict
        Equilibrated ``λ_max`` of each Chilali–Gahinet block at each vertex.
    x_min_eig : float
        ``λ_min(X)``.

    Notes
    -----
    Eq. (15): ``[[He{A_s X + B_s Y}, B_ef, Mᵀ], [B_efᵀ, -I, 0], [M, 0, -γ² I]]``,
    ``M = C_z X + D_z Y``, with ``numpy.linalg.eigvalsh``; nothing from the
    solver or its units is used.

    Examples
    --------
    Eq. (15) holds at every vertex for the design's ``K``, ``X`` and γ, and fails
    for half the γ:

    >>> import crane_control as cc
    >>> from crane_control.certificates import hinf_vertex_eigenvalues
    >>> d = cc.design_hinf(grid=False)
    >>> crane = cc.CraneParameters()
    >>> vmax, vrel, regions, x_min = hinf_vertex_eigenvalues(crane, d.vertices, d.Cz, d.Dz, d.K, d.X, d.gamma)
    >>> len(vrel), all(v < 0 for v in vrel), x_min > 0
    (4, True, True)
    >>> _, vrel_half, _, _ = hinf_vertex_eigenvalues(crane, d.vertices, d.Cz, d.Dz, d.K, d.X, d.gamma / 2)
    >>> any(v >= 0 for v in vrel_half)
    True
    """
    X = sym(np.asarray(X, dtype=float))
    Y = np.asarray(K, dtype=float) @ X
    M = Cz @ X + Dz @ Y
    region = {"decay_rate": decay_rate, "cone_angle": cone_angle, "max_speed": max_speed}
    vmax, vrel, rmax = [], [], []
    for t1, t2 in vertices:
        A, B, B_ef = servo_matrices_theta(crane, t1, t2, tracked, load_disturbance=load_disturbance)
        AXBY = A @ X + B @ Y
        L = bounded_real_matrix(AXBY, B_ef, M, float(gamma) ** 2)
        vmax.append(max_eig(L))
        vrel.append(equilibrated_max_eig(L))
        rmax.append({name: equilibrated_max_eig(R) for name, R in pole_region_blocks(AXBY, X, **region)})
    return tuple(vmax), tuple(vrel), tuple(rmax), min_eig(X)


@dataclass(frozen=True, eq=False)
class HinfCertificate:
    """What the H∞ design proves, re-checked with NumPy independently of the solver.

    Attributes
    ----------
    polytope : str
    vertices : tuple of (float, float)
        ``(θ1, θ2) = (l, 1/l)``-coordinates of the vertices.
    gamma : float
        The bound γ∞ being certified.
    vertex_max_eig : tuple of float
        Largest eigenvalue of the eq. (15) matrix at each vertex, evaluated
        from the physical ``X``, ``Y = K X`` and ``γ`` (negative proves it).
    vertex_rel_max_eig : tuple of float
        The same for the matrix equilibrated by its diagonal (congruent, so
        the same sign, but unit-free); the verdict uses these, whose sign is
        safe from round-off for any crane size.
    region_max_eig : tuple of dict
        Equilibrated largest eigenvalue of each pole-region block at each vertex.
    x_min_eig : float
        Smallest eigenvalue of the physical ``X`` (positive proves it).
    gain_norm, max_gain : float, float or None
        ``||K||_2`` and the bound asked for.
    margin : float
        Strictness margin used in the solve.
    solver, status : str
    solve_time : float or None
    max_violation : float
        Largest constraint residual that cvxpy reports for the solution.
    grid_l, grid_norm, grid_max_real : ndarray
        Dense-grid check: frozen rope lengths, ``||G_zw||∞`` (python-control
        ``linfnorm``, ``inf`` when unstable) and the largest real part of the
        closed-loop poles.
    grid_rtol : float
        Relative tolerance of the grid verdict.
    tracked : {"load", "trolley"}
        The servo integrator's position of the model the numbers were
        evaluated with (:func:`~crane_control.linear.servo_matrices`).
    load_disturbance : bool
        Whether ``w`` includes the load-force channel ``w_load``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> cert = cc.design_hinf().certificate
    >>> cert.polytope, len(cert.vertices), cert.grid_l.size
    ('affine', 4, 200)
    >>> all(v < 0 for v in cert.vertex_rel_max_eig), cert.x_min_eig > 0
    (True, True)
    >>> bool(np.all(cert.grid_max_real < 0) and np.max(cert.grid_norm) <= cert.gamma)
    True
    """

    polytope: str
    vertices: tuple
    gamma: float
    vertex_max_eig: tuple
    vertex_rel_max_eig: tuple
    region_max_eig: tuple
    x_min_eig: float
    gain_norm: float
    max_gain: float | None
    margin: float
    solver: str
    status: str
    solve_time: float | None
    max_violation: float
    grid_l: np.ndarray = field(repr=False)
    grid_norm: np.ndarray = field(repr=False)
    grid_max_real: np.ndarray = field(repr=False)
    grid_rtol: float = GRID_RTOL
    tracked: str = "load"
    load_disturbance: bool = False

    # -- the verification ---------------------------------------------------------------------
    @property
    def worst_index(self) -> int | None:
        """Index of the largest grid norm (None without a grid)."""
        return None if self.grid_l.size == 0 else int(np.argmax(self.grid_norm))

    @property
    def worst_l(self) -> float:
        """Rope length [m] of the largest grid norm (nan without a grid)."""
        i = self.worst_index
        return math.nan if i is None else float(self.grid_l[i])

    @property
    def worst_norm(self) -> float:
        """The largest grid norm ``max_l ||G_zw(l)||∞`` (nan without a grid)."""
        i = self.worst_index
        return math.nan if i is None else float(self.grid_norm[i])

    def check(self) -> Check:
        """The verdict on these numbers: Theorem 1 at every vertex, ``X ≻ 0``, the gain bound and the grid.

        Returns
        -------
        Check
            Parts: eq. (15) at the vertices (equilibrated ``λ_max < 0``), each
            pole-region block, ``λ_min(X) > 0``, ``||K||_2 ≤ max_gain`` when
            bounded, and ``||G_zw(l)||∞ ≤ γ (1 + grid_rtol)`` with a stable loop
            on the dense grid when there is one.

        Notes
        -----
        Nothing is recomputed: the eigenvalues are those stored, evaluated
        with ``numpy.linalg.eigvalsh`` from the physical ``K``, ``X`` and ``γ``
        (:func:`hinf_vertex_eigenvalues`); for a re-evaluation with other
        matrices see :meth:`crane_control.hinf.HinfDesign.check`.
        """
        verts = np.array(self.vertices, dtype=float).reshape(-1, 2)
        names = ("l", "1/l")
        parts = [Check.on_grid("Theorem 1, eq. (15), at every vertex: equilibrated λ_max < 0",
                               self.vertex_rel_max_eig, verts, upper=0.0, names=names, certificate=self)]
        for block in (self.region_max_eig[0] if self.region_max_eig else {}):
            parts.append(Check.on_grid(f"pole region (Chilali-Gahinet {block} block) at every vertex: "
                                       "equilibrated λ_max < 0", [r[block] for r in self.region_max_eig],
                                       verts, upper=0.0, names=names, certificate=self))
        parts.append(Check("Theorem 1: X ≻ 0, λ_min(X) > 0", passed=bool(self.x_min_eig > 0),
                           worst=float(self.x_min_eig), certificate=self))
        if self.max_gain is not None:
            parts.append(Check(f"gain bound ||K||_2 <= {self.max_gain:g} (1 + 1e-6)",
                               passed=bool(self.gain_norm <= self.max_gain * (1 + 1e-6)),
                               worst=float(self.gain_norm), certificate=self))
        if self.grid_l.size:
            parts.append(Check.on_grid(f"frozen-l grid: stable and ||G_zw(l)||_inf <= gamma (1 + {self.grid_rtol:g}),"
                                       f" gamma = {self.gamma:.6g} (inf where unstable)", self.grid_norm,
                                       self.grid_l, upper=self.gamma * (1 + self.grid_rtol), strict=False,
                                       certificate=self))
        lo = min(float(v[0]) for v in self.vertices)
        hi = max(float(v[0]) for v in self.vertices)
        return Check.all_of(f"H-infinity certificate, Theorem 1 (eqs. (14)-(16)): gamma = {self.gamma:.6g}, "
                            f"{self.polytope} polytope on l in [{lo:g}, {hi:g}] m", parts, certificate=self)

    @property
    def proves(self) -> str:
        """Plain statement of what the vertex inequalities prove when they hold."""
        lo = min(float(v[0]) for v in self.vertices)
        hi = max(float(v[0]) for v in self.vertices)
        if self.polytope != "paper":
            shape = "box" if self.polytope == "affine" else "tangent triangle"
            return (f"||G_zw||_inf < {self.gamma:.6g} and the pole region for EVERY frozen rope length "
                    f"l in [{lo:g}, {hi:g}] m (the (l, 1/l) {shape} contains the curve; the matrices are "
                    "affine in (l, 1/l)). Time variation of l is not covered.")
        if self.tracked == "trolley":
            # with x_e' = r - xi the l-term of row 5 is gone: the matrices are affine in 1/l alone
            return (f"||G_zw||_inf < {self.gamma:.6g} and the pole region for EVERY frozen rope length "
                    f"l in [{lo:g}, {hi:g}] m (with the trolley integrator the matrices are affine in 1/l "
                    "alone, so the two vertices bound the segment). Time variation of l is not covered.")
        return (f"||G_zw||_inf < {self.gamma:.6g} at the two vertices l = {lo:g} and l = {hi:g} m ONLY "
                "(the matrices are not affine in l); the interior is checked on the grid below, "
                "not proven.")

    # -- reports ------------------------------------------------------------------------------
    def _rows(self) -> list[tuple[str, str]]:
        rows = [
            ("polytope", f"{self.polytope} ({len(self.vertices)} vertices)"),
        ]
        if self.tracked != "load":  # the paper's load integrator goes without saying
            rows.append(("servo integrator", f"x_e' = r - xi (tracked = {self.tracked!r})"))
        if self.load_disturbance:  # the paper's matched friction alone goes without saying
            rows.append(("disturbances", "w = -F_n (matched friction) and w_load (a force at the load)"))
        rows += [
            ("gamma_inf", f"{self.gamma:.6g}"),
            ("proves", self.proves),
            ("solver", f"{self.solver}: {self.status}"
             + (f", {self.solve_time:.3g} s" if self.solve_time is not None else "")),
            ("max constraint residual", f"{self.max_violation:.2e}"),
            ("margin", f"{self.margin:.1e} (solver units)"),
            ("min eig X", f"{self.x_min_eig:.3e}"),
        ]
        for (t1, t2), v, vr, r in zip(self.vertices, self.vertex_max_eig, self.vertex_rel_max_eig,
                                      self.region_max_eig, strict=True):
            reg = ", ".join(f"{k} {x:.2e}" for k, x in r.items())
            rows.append((f"vertex (l={t1:.4g}, 1/l={t2:.4g})",
                         f"max eig H-inf LMI {v:.3e} (equilibrated {vr:.3e})"
                         + (f"; region (equilibrated) {reg}" if reg else "")))
        check = self.check()
        gain_ok = self.max_gain is None or self.gain_norm <= self.max_gain * (1 + 1e-6)
        rows.append(("gain ||K||", f"{self.gain_norm:.4g}" +
                     (f" (bound {self.max_gain:g}: {'ok' if gain_ok else 'VIOLATED'})"
                      if self.max_gain is not None else "")))
        if self.grid_l.size:
            grid = check.parts[-1]
            rows.append(("grid", f"{self.grid_l.size} frozen l in [{self.grid_l[0]:g}, {self.grid_l[-1]:g}] m"))
            rows.append(("grid worst ||G_zw||_inf", f"{self.worst_norm:.6g} at l = {self.worst_l:.4g} m "
                         f"({self.worst_norm / self.gamma:.6f} gamma)"))
            rows.append(("grid max Re(pole)", f"{float(np.max(self.grid_max_real)):.4g} 1/s"))
            rows.append(("grid verdict", "OK: stable and <= gamma" if grid.passed else
                         ("UNSTABLE somewhere" if not np.all(self.grid_max_real < 0) else "EXCEEDS gamma somewhere")))
        rows.append(("verdict", "PASSED" if check.passed else "FAILED"))
        return rows

    def summary(self) -> str:
        """Terminal-readable report."""
        rows = self._rows()
        w = max(len(k) for k, _ in rows)
        return "H-infinity certificate\n" + "\n".join(f"  {k:<{w}}  {v}" for k, v in rows)

    def __str__(self) -> str:
        return self.summary()

    def _repr_html_(self) -> str:
        body = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
                       f"<td style='text-align:left'>{html.escape(v)}</td></tr>" for k, v in self._rows())
        return f"<table><caption>H&infin; certificate</caption>{body}</table>"



@dataclass(frozen=True)
class MracCertificate:
    """What the MRAC design certifies, re-checked with NumPy eigenvalues.

    Attributes
    ----------
    polytope, l_range : str, tuple
        The rope-length polytope.
    theta_vertices : ndarray (nv, 2)
        Its vertices ``(l, 1/l-coordinate ρ)``.
    phi_vertices : ndarray (8, 3)
        Vertices of the basis-function box Φ.
    decay : float
        Decay margin α of eq. (23) as solved: ``He{P A_rm} + 2 α P <= 0``.
    P_vertex_max_eig : ndarray (nv,)
        ``λ_max(He{P A_rm(θ_v)})`` at each vertex (all < 0).
    l_grid, P_grid_max_eig : ndarray
        Dense rope-length grid and ``λ_max(He{P A_rm(l)})`` on it.
    P_cond : float
        Condition number of P.
    X : ndarray (8, 8)
        The Theorem 2 matrix: the vertex-LMI solution when solved, else the
        structural ``blkdiag(P, Γ^{-1})``.
    lmi_status : str
        ``"solved"``, or why the vertex LMI was not solved.
    lmi_X : ndarray or None
        Vertex-LMI solution (``X`` a decision variable).
    lmi_max_eig : float
        ``max_v λ_max(He{X Ā_v})`` over θ x Φ vertices for ``lmi_X`` (nan if
        not solved).
    lmi_margin : float
        Margin m of the vertex LMI in the scaled coordinates
        ``ζ̂ = blkdiag(P^{1/2}, Γ^{-1/2}) ζ``: ``He{X̂ Â_v} <= -m I`` with
        ``I <= X̂``; ``lmi_decay = m / λ_max(X̂)`` is a guaranteed decay rate of
        ``V = ζ^T X ζ`` [1/s] (nan if not solved).
    struct_X : ndarray (8, 8)
        ``blkdiag(P, Γ^{-1})``.
    struct_max_eig : float
        ``max λ_max(He{X Ā})`` over θ x Φ vertices for ``struct_X``: equals
        ``max(max_v λ_max(He{P A_rm}), -2 σ / γ_max)``.
    struct_cross_residual : float
        Largest cross-term entry of ``He{struct_X Ā}`` (0 up to round-off).
    struct_decay : float
        Guaranteed decay rate of ``V = ζ^T X ζ`` for the structural X:
        ``min(decay of P, 2 σ)`` [1/s], from the generalized eigenvalues.
    strict : bool
        True when the structural certificate is strict (σ > 0); with σ = 0
        it is only negative semidefinite.
    tol : float
        Round-off tolerance used for the semidefinite (σ = 0) check.
    solver : str

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> cert = cc.design_mrac(cc.design_hinf(grid=False)).certificate
    >>> cert.polytope, cert.theta_vertices.shape, cert.phi_vertices.shape, cert.X.shape
    ('affine', (4, 2), (8, 3), (8, 8))
    >>> bool(np.all(cert.P_vertex_max_eig < 0) and np.all(cert.P_grid_max_eig < 0)), cert.lmi_status
    (True, 'solved')
    """

    polytope: str
    l_range: tuple[float, float]
    theta_vertices: np.ndarray
    phi_vertices: np.ndarray
    decay: float
    P_vertex_max_eig: np.ndarray
    l_grid: np.ndarray
    P_grid_max_eig: np.ndarray
    P_cond: float
    lmi_status: str
    lmi_X: np.ndarray | None
    lmi_max_eig: float
    lmi_margin: float
    lmi_decay: float
    struct_X: np.ndarray
    struct_max_eig: float
    struct_cross_residual: float
    struct_decay: float
    strict: bool
    tol: float
    solver: str

    @property
    def X(self) -> np.ndarray:
        """The Theorem 2 ``X``: the vertex-LMI solution if solved, else the structural one."""
        return self.lmi_X if self.lmi_X is not None else self.struct_X

    def check(self) -> Check:
        """The verdict on these numbers: eq. (23) at the vertices and on the grid, and Theorem 2.

        Returns
        -------
        Check
            Parts: ``λ_min(P) > 0``; ``λ_max(He{P A_rm}) < 0`` at every
            vertex and at every grid length (eq. (23)); the structural
            Theorem 2 certificate ``X = blkdiag(P, Γ⁻¹)``, strict (σ > 0) with
            ``max λ_max(He{X Ā}) < 0`` over the θ x Φ vertices (eq. (28)); and,
            when it was solved, the vertex LMI's ``X``.

        Notes
        -----
        Nothing is recomputed: the eigenvalues are those stored, evaluated
        with ``numpy.linalg.eigvalsh``; for a re-evaluation with other
        matrices see :meth:`crane_control.mrac.MracDesign.check`.
        """
        names = ("l", "1/l")
        parts = [
            Check("P ≻ 0: λ_min(P) > 0", passed=bool(min_eig(self.struct_X[:5, :5]) > 0),
                  worst=min_eig(self.struct_X[:5, :5]), certificate=self),
            Check.on_grid("eq. (23) at every vertex: λ_max(He{P A_rm}) < 0", self.P_vertex_max_eig,
                          self.theta_vertices, upper=0.0, names=names, certificate=self),
            Check.on_grid("eq. (23) on the rope-length grid: λ_max(He{P A_rm(l)}) < 0", self.P_grid_max_eig,
                          self.l_grid, upper=0.0, certificate=self),
            Check("Theorem 2, eq. (28), structural X = blkdiag(P, Γ^-1) at every θ x Φ vertex: "
                  "max λ_max(He{X Ā}) < 0" + ("" if self.strict else " (σ = 0: only negative SEMIdefinite)"),
                  passed=bool(self.strict and self.struct_max_eig < 0.0), worst=float(self.struct_max_eig),
                  certificate=self),
        ]
        if self.lmi_X is not None:
            parts.append(Check(f"Theorem 2, eq. (28), vertex-LMI X ({self.lmi_status}) at every θ x Φ vertex: "
                               "max λ_max(He{X Ā}) < 0 and X ≻ 0",
                               passed=bool(self.lmi_max_eig < 0.0 and min_eig(self.lmi_X) > 0.0),
                               worst=float(self.lmi_max_eig), certificate=self))
        sound = "the whole interval" if self.polytope != "paper" else "the two l vertices only"
        return Check.all_of(f"MRAC certificate, eq. (23) and Theorem 2 ({self.polytope} polytope, {sound})",
                            parts, certificate=self)

    def summary(self) -> str:
        """Plain-text report of what is certified and the margins."""
        lo, hi = self.l_range
        nv = len(self.theta_vertices)
        sound = ("sound for the whole interval (models affine in (l, 1/l))" if self.polytope != "paper"
                 else "NOT a proof for the interior (paper's two l vertices)")
        lines = [
            f"MRAC certificate (polytope {self.polytope!r}, l in [{lo:g}, {hi:g}] m, {nv} vertices: {sound})",
            f"  eq. (23) P: cond(P) = {self.P_cond:.3g}, decay margin α = {self.decay:.3g} 1/s",
            f"    max_v λmax(He{{P A_rm}}) = {self.P_vertex_max_eig.max():.4g} at the vertices",
            f"    max λmax(He{{P A_rm(l)}}) = {self.P_grid_max_eig.max():.4g} on {self.l_grid.size} grid points"
            f" ({'ok' if np.all(self.P_grid_max_eig < 0.0) else 'FAILS'})",
            f"  Theorem 2 over {nv} θ x {len(self.phi_vertices)} Φ vertices:",
        ]
        if self.lmi_X is not None:
            lines.append(
                f"    vertex LMI ({self.solver}, X free): margin m = {self.lmi_margin:.4g} (scaled), "
                f"decay of V >= {self.lmi_decay:.4g} 1/s, max λmax(He{{X Ā}}) = {self.lmi_max_eig:.4g}, "
                f"cond(X) = {np.linalg.cond(self.lmi_X):.3g}"
            )
        else:
            lines.append(f"    vertex LMI: {self.lmi_status}")
        kind = "strict" if self.strict else "only negative SEMIdefinite (σ = 0)"
        lines.append(
            f"    structural X = blkdiag(P, Γ^-1): max λmax(He{{X Ā}}) = {self.struct_max_eig:.4g} ({kind}),"
            f" decay of V >= {self.struct_decay:.4g} 1/s, cross-term residual {self.struct_cross_residual:.2g}"
        )
        check = self.check()
        lmi = ("not available" if self.lmi_X is None else
               "passes" if check.parts[-1].passed else "FAILS")
        lines.append(f"  overall: {'CERTIFIED' if check.passed else 'NOT certified'} (vertex LMI {lmi})")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    def _repr_html_(self) -> str:
        return "<pre>" + html.escape(self.summary()) + "</pre>"
