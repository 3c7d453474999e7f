"""Frozen-rope-length linear models: trolley (9), servo (10), generalized plant (12), polytopes.

This module is the one home of the frozen-l servo model.  Its entries depend
on ``l`` and ``1/l`` only, affinely::

    A_s(l) = A0 + l A1 + A2 / l,   B_s(l) = b0 + b2 / l,   B_ef = B_s / k_tj

(:func:`servo_affine_terms`).  Evaluating the map at ``(θ1, θ2)`` off the
curve ``θ2 = 1/θ1`` (:func:`servo_matrices_theta`) gives the vertices of the
rope-length polytopes (:func:`polytope_vertices`) that the H∞ and MRAC
certificates use.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import control as ct
import numpy as np

from ._validation import crane_parameters
from .parameters import CraneParameters

__all__ = [
    "trolley_matrices",
    "servo_matrices",
    "servo_matrices_stack",
    "servo_matrices_theta",
    "servo_affine_terms",
    "ServoAffineTerms",
    "trolley_ss",
    "servo_ss",
    "generalized_plant",
    "closed_loop_zw",
    "check_rope_length",
    "check_l_range",
    "BASIS_POWERS",
    "polytope_vertices",
    "POLYTOPES",
    "TROLLEY_STATES",
    "SERVO_STATES",
    "TRACKED_POSITIONS",
    "check_tracked",
    "tracked_of",
    "tracked_output_row",
    "tracked_swing_weight",
    "load_force_column",
    "DISTURBANCE_INPUTS",
]

#: Input names of the disturbance channels of the generalized plant: the matched friction ``w = -F_n``
#: and, with ``load_disturbance=True``, a horizontal force at the load ``w_load`` [N] (wind, a push).
DISTURBANCE_INPUTS = ("w", "w_load")

TROLLEY_STATES = ("xi", "gamma", "xi_dot", "gamma_dot")
SERVO_STATES = ("xi", "gamma", "xi_dot", "gamma_dot", "x_e")

#: What the servo integrator of eq. (10) integrates the error of: ``"load"`` (the paper,
#: ``x_e' = r - x_p`` with the linearised ``x_p = xi - l gamma``) or ``"trolley"`` (``x_e' = r - xi``).
TRACKED_POSITIONS = ("load", "trolley")

#: Rope-length polytopes in the ``(θ1, θ2) = (l, 1/l)`` plane, see :func:`polytope_vertices`.
POLYTOPES = ("affine", "paper", "tangent")

#: Basis functions of a matrix scheduled in the rope length (a Laurent polynomial in ``l``), by name, and
#: their power of ``l``: the bases of :func:`~crane_control.design_lpv` and of
#: :class:`~crane_control.ScheduledGain`.
BASIS_POWERS: dict[str, int] = {"1/l^2": -2, "1/l": -1, "1": 0, "l": 1, "l^2": 2}


def check_rope_length(l: float, where: str = "l") -> float:
    """Return ``float(l)`` or raise ``ValueError`` when it is not finite and > 0.

    Examples
    --------
    >>> from crane_control.linear import check_rope_length
    >>> check_rope_length(0.4)
    0.4
    >>> check_rope_length(-0.1)
    Traceback (most recent call last):
        ...
    ValueError: l = -0.1 m is invalid: the rope length must be finite and > 0
    """
    try:
        value = float(l)
    except (TypeError, ValueError):
        raise TypeError(f"{where} must be a real number, got {l!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{where} = {l!r} m is invalid: the rope length must be finite and > 0")
    return value


def check_l_range(l_range, where: str = "l_range") -> tuple[float, float]:
    """Return ``(l_min, l_max)`` as floats; ``ValueError`` unless ``0 < l_min < l_max``, finite [m].

    Examples
    --------
    >>> from crane_control.linear import check_l_range
    >>> check_l_range([0.1, 0.7])
    (0.1, 0.7)
    >>> check_l_range((0.7, 0.1))
    Traceback (most recent call last):
        ...
    ValueError: l_range = (0.7, 0.1) is invalid: ...
    """
    try:
        lo, hi = (float(v) for v in l_range)
    except (TypeError, ValueError):
        raise ValueError(f"{where} must be a pair (l_min, l_max) of rope lengths [m], got {l_range!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise ValueError(
            f"{where} = {tuple(l_range)!r} is invalid: it must be (l_min, l_max) with 0 < l_min < l_max, "
            "finite [m]"
        )
    return lo, hi


def check_tracked(tracked, where: str = "tracked") -> str:
    """Return ``tracked`` if it is one of :data:`TRACKED_POSITIONS`, else raise a clear error.

    Examples
    --------
    >>> from crane_control.linear import check_tracked
    >>> check_tracked("trolley")
    'trolley'
    >>> check_tracked("hook")
    Traceback (most recent call last):
        ...
    ValueError: tracked = 'hook' is invalid: the servo integrator tracks one of ['load', 'trolley']
    """
    if not isinstance(tracked, str):
        raise TypeError(f"{where} must be one of {list(TRACKED_POSITIONS)} (a str), got {tracked!r}")
    if tracked not in TRACKED_POSITIONS:
        raise ValueError(f"{where} = {tracked!r} is invalid: the servo integrator tracks one of "
                         f"{list(TRACKED_POSITIONS)}")
    return tracked


def tracked_of(design, tracked: str | None = None, what: str = "design") -> str:
    """The tracked position of ``design`` (``"load"`` when it has none); a different ``tracked`` is refused.

    A design built around another (an MRAC around its H∞ gain, a scheduled
    MRAC around its scheduled gain, a reference model around its gain)
    follows that design's servo model: its certificate is about that loop.

    Parameters
    ----------
    design : object
        Anything with an optional ``tracked`` attribute (a design or gain).
    tracked : {"load", "trolley"} or None
        What the caller asked for; None follows the design.
    what : str
        The caller's name, for the message.

    Raises
    ------
    ValueError
        ``tracked`` is given and differs from ``design.tracked``.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from crane_control.linear import tracked_of
    >>> tracked_of(SimpleNamespace(tracked="trolley"))
    'trolley'
    >>> tracked_of(SimpleNamespace(), None)                  # a gain that says nothing: the paper's load
    'load'
    >>> tracked_of(SimpleNamespace(tracked="trolley"), "load", "design_mrac")
    Traceback (most recent call last):
        ...
    ValueError: design_mrac: tracked = 'load' does not match the design it is built around, ...
    """
    own = check_tracked(getattr(design, "tracked", "load"), f"{type(design).__name__}.tracked")
    if tracked is not None and check_tracked(tracked) != own:
        raise ValueError(f"{what}: tracked = {tracked!r} does not match the design it is built around, which "
                         f"tracks the {own} position (tracked = {own!r}); leave tracked=None to follow it, or "
                         f"design that one with tracked={tracked!r}")
    return own


def tracked_swing_weight(tracked: str = "load") -> float:
    """``c`` of the tracked position ``xi - c l gamma``: 1.0 for ``"load"``, 0.0 for ``"trolley"``.

    The scalar form of :func:`tracked_output_row`, for the compiled right-hand
    sides (:func:`crane_control.equations.servo_rhs_weighted`).

    Examples
    --------
    >>> from crane_control.linear import tracked_swing_weight
    >>> tracked_swing_weight("load"), tracked_swing_weight("trolley")
    (1.0, 0.0)
    """
    return 1.0 if check_tracked(tracked) == "load" else 0.0


def tracked_output_row(l: float, tracked: str = "load") -> np.ndarray:
    """The tracked position ``y = C x`` on the trolley state ``[xi, gamma, xi', gamma']``, shape ``(1, 4)``.

    ``"load"``: ``C = [1, -l, 0, 0]`` (``x_p ≈ xi - l gamma``, eq. (9));
    ``"trolley"``: ``C = [1, 0, 0, 0]``.  The servo integrator of eq. (10)
    is ``x_e' = r - C x``.

    Examples
    --------
    >>> from crane_control.linear import tracked_output_row
    >>> tracked_output_row(0.4).tolist(), tracked_output_row(0.4, "trolley").tolist()
    ([[1.0, -0.4, 0.0, 0.0]], [[1.0, 0.0, 0.0, 0.0]])
    """
    l = check_rope_length(l)
    swing = -l if check_tracked(tracked) == "load" else 0.0
    return np.array([[1.0, swing, 0.0, 0.0]])


class ServoAffineTerms(NamedTuple):
    """Affine terms of the servo model: ``A_s = A0 + θ1 A1 + θ2 A2``, ``B_s = b0 + θ2 b2``, ``θ = (l, 1/l)``.

    Attributes
    ----------
    A0, A1, A2 : (5, 5) ndarray
    b0, b2 : (5, 1) ndarray
    k_tj : float
        Force per ampere [N/A]: ``B_ef = B_s / k_tj`` (matched friction).

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.linear import servo_affine_terms, servo_matrices
    >>> terms = servo_affine_terms()
    >>> terms.A0.shape, terms.b2.shape, round(terms.k_tj, 3)
    ((5, 5), (5, 1), 2.786)
    >>> A_s, B_s, B_ef = terms.matrices(0.4, 1 / 0.4)
    >>> bool(np.array_equal(A_s, servo_matrices(None, 0.4)[0]))
    True
    """

    A0: np.ndarray
    A1: np.ndarray
    A2: np.ndarray
    b0: np.ndarray
    b2: np.ndarray
    k_tj: float

    def A(self, theta1: float, theta2: float) -> np.ndarray:
        """``A_s(θ1, θ2) = A0 + θ1 A1 + θ2 A2``."""
        return self.A0 + theta1 * self.A1 + theta2 * self.A2

    def B(self, theta2: float) -> np.ndarray:
        """``B_s(θ2) = b0 + θ2 b2`` (input ``u_rc`` [A])."""
        return self.b0 + theta2 * self.b2

    def B_ef(self, theta2: float) -> np.ndarray:
        """``B_ef(θ2) = B_s(θ2) / k_tj`` (input ``w = -F_n`` [N])."""
        return self.B(theta2) / self.k_tj

    def matrices(self, theta1: float, theta2: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A_s, B_s, B_ef)`` at ``(θ1, θ2)``; eq. (10) when ``θ2 = 1/θ1``."""
        return self.A(theta1, theta2), self.B(theta2), self.B_ef(theta2)


def servo_affine_terms(crane: CraneParameters | None = None, tracked: str = "load") -> ServoAffineTerms:
    """Analytic affine terms of the servo model (10) in ``θ = (l, 1/l)``.

    Parameters
    ----------
    crane : CraneParameters or None
        Crane parameters (defaults when None).
    tracked : {"load", "trolley"}
        The position whose error the servo integrator integrates (row 5 of
        ``A_s``): ``"load"`` (the paper), ``x_e' = r - ξ + l γ``, or
        ``"trolley"``, ``x_e' = r - ξ`` (then ``A1 = 0``).

    Returns
    -------
    ServoAffineTerms
        ``A_s(l) = A0 + l A1 + A2 / l``, ``B_s(l) = b0 + b2 / l``,
        ``B_ef = B_s / k_tj``.

    Notes
    -----
    From eq. (9) with ``dm = m_j - m_p``: ``A_p[2, 1] = -m_p g / dm``,
    ``A_p[3, 1] = -(m_j g / dm) / l``, ``B_p = (k_tj / dm) [0, 0, 1, 1/l]``;
    the servo row ``x_e' = r - C_p x = r - ξ + l γ`` (eq. (10)) carries the
    only term in ``l``; with ``tracked="trolley"`` it is ``x_e' = r - ξ`` and
    ``A1 = 0`` (still exact in ``l``).  Friction is matched (``B_f = B_p / k_tj``, see
    ``docs/errata.md``).

    Examples
    --------
    The model is affine in ``(l, 1/l)``: its matrices at any rope length follow
    from the five terms.

    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.linear import servo_affine_terms
    >>> terms = servo_affine_terms(cc.CraneParameters())
    >>> l = 0.4
    >>> A_s = terms.A0 + l * terms.A1 + terms.A2 / l
    >>> bool(np.allclose(A_s, cc.servo_ss(l=l).A))
    True
    >>> bool(np.allclose(terms.B_ef(1 / l) * terms.k_tj, terms.B(1 / l)))   # matched friction
    True
    >>> bool(servo_affine_terms(tracked="trolley").A1.any())      # x_e' = r - xi has no term in l
    False
    """
    p = crane_parameters(crane, "crane")
    tracked = check_tracked(tracked)
    dm = p.m_j - p.m_p
    A0 = np.zeros((5, 5))
    A0[0, 2] = A0[1, 3] = 1.0
    A0[2, 1] = -p.m_p * p.g / dm
    A0[4, 0] = -1.0
    A1 = np.zeros((5, 5))
    if tracked == "load":
        A1[4, 1] = 1.0  # x_e' = r - (xi - l gamma): the swing term of the linearised load position
    A2 = np.zeros((5, 5))
    A2[3, 1] = -p.m_j * p.g / dm
    b0 = np.zeros((5, 1))
    b0[2, 0] = p.k_tj / dm
    b2 = np.zeros((5, 1))
    b2[3, 0] = p.k_tj / dm
    return ServoAffineTerms(A0, A1, A2, b0, b2, float(p.k_tj))


def servo_matrices_theta(
    crane: CraneParameters | None, theta1: float, theta2: float, tracked: str = "load", *,
    load_disturbance: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A_s, B_s, B_w)`` at a point ``(θ1, θ2)`` of the ``(l, 1/l)`` plane (the affine map).

    Equals :func:`servo_matrices` at ``θ2 = 1/θ1``; off the curve it gives
    the vertices of a polytope (:func:`polytope_vertices`).  ``tracked`` as
    in :func:`servo_affine_terms`.  ``B_w`` is ``B_ef`` (the matched
    friction), with ``load_disturbance`` followed by
    :func:`load_force_column` (a force at the load): ``(5, 2)``.

    Examples
    --------
    On the curve ``θ2 = 1/θ1`` it is the frozen model; off it, a polytope vertex:

    >>> import numpy as np
    >>> from crane_control.linear import servo_matrices, servo_matrices_theta
    >>> A_v, B_v, B_ef_v = servo_matrices_theta(None, 0.4, 1 / 0.4)
    >>> bool(np.array_equal(A_v, servo_matrices(None, 0.4)[0]))
    True
    >>> A_corner, _, _ = servo_matrices_theta(None, 0.1, 1 / 0.7)   # a corner of the (l, 1/l) box
    >>> A_corner.shape
    (5, 5)
    """
    A, B, B_ef = servo_affine_terms(crane, tracked).matrices(float(theta1), float(theta2))
    if load_disturbance:
        B_ef = np.hstack([B_ef, load_force_column(crane, float(theta2))])
    return A, B, B_ef


def load_force_column(crane: CraneParameters | None, theta2: float) -> np.ndarray:
    """The input column of a horizontal force at the load [N] in the servo model, at ``θ2 = 1/l``: ``(5, 1)``.

    Notes
    -----
    A force ``F`` on the load in the direction of travel enters the load's
    horizontal balance only: linearised, ``m_p x_p'' = m_p g γ + F`` with
    ``x_p = ξ - l γ``, while the trolley row ``(m_j - m_p) ξ'' = k_tj I_t
    - m_p g γ - F_n`` does not see it.  Hence ``l γ'' = ξ'' - x_p''`` gains
    ``-F / m_p``: the column is ``[0, 0, 0, -θ2 / m_p, 0]`` (affine in
    ``1/l``, so the polytopes of :func:`polytope_vertices` cover it).
    ``tests/test_linear.py`` checks it against cranebench's independently
    written planar crane, which applies its wind force through the
    payload's Jacobian.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.linear import load_force_column
    >>> load_force_column(cc.CraneParameters(), 1 / 0.5).ravel().tolist()   # 0.5 kg load on 0.5 m
    [0.0, 0.0, 0.0, -4.0, 0.0]
    """
    p = crane_parameters(crane, "crane")
    column = np.zeros((5, 1))
    column[3, 0] = -float(theta2) / p.m_p
    return column


def servo_matrices(
    crane: CraneParameters | None, l: float, tracked: str = "load"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Servo-augmented model ``(A_s, B_s, B_ef, C_s)``, eq. (10).

    State ``x_s = [xi, gamma, xi', gamma', x_e]`` with ``x_e' = r - C x``,
    ``C`` the tracked position (:func:`tracked_output_row`).

    Parameters
    ----------
    crane : CraneParameters or None
        Crane parameters (defaults when None).
    l : float
        Rope length [m], > 0.
    tracked : {"load", "trolley"}
        What the servo integrator tracks: ``"load"`` (default, the paper:
        ``C = C_p = [1, -l, 0, 0]``) or ``"trolley"`` (``C = [1, 0, 0, 0]``,
        ``x_e' = r - xi``).

    Notes
    -----
    ``A_s = [[A_p, 0], [-C, 0]]``, ``B_s = [B_p; 0]``, ``B_ef = [B_f; 0]``,
    ``C_s = [C, 0]`` (the tracked output), evaluated from
    :func:`servo_affine_terms` at ``(l, 1/l)``.

    Examples
    --------
    >>> import control as ct
    >>> import numpy as np
    >>> from crane_control.linear import servo_matrices
    >>> A_s, B_s, B_ef, C_s = servo_matrices(None, 0.4)
    >>> A_s.shape, B_s.shape, B_ef.shape, C_s.shape
    ((5, 5), (5, 1), (5, 1), (1, 5))
    >>> int(np.linalg.matrix_rank(ct.ctrb(A_s, B_s)))       # the servo model is controllable
    5
    >>> A_t, _, _, C_t = servo_matrices(None, 0.4, tracked="trolley")
    >>> A_t[4].tolist(), C_t.tolist()                       # x_e' = r - xi
    ([-1.0, 0.0, 0.0, 0.0, 0.0], [[1.0, 0.0, 0.0, 0.0, 0.0]])
    """
    l = check_rope_length(l)
    A_s, B_s, B_ef = servo_affine_terms(crane, tracked).matrices(l, 1.0 / l)
    C_s = np.hstack([tracked_output_row(l, tracked), np.zeros((1, 1))])
    return A_s, B_s, B_ef, C_s


def servo_matrices_stack(crane: CraneParameters | None, ls, tracked: str = "load", *,
                         load_disturbance: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`servo_matrices` at many rope lengths at once: stacks ``(A_s, B_s, B_ef)`` of shape ``(k, 5, ·)``.

    Notes
    -----
    The same arithmetic as :func:`servo_matrices` at each length (the affine
    map of :func:`servo_affine_terms` at ``(l, 1/l)``), entry by entry, so the
    matrices are identical; used by the dense-grid checks of the certificates.
    ``tracked`` as in :func:`servo_matrices`; ``load_disturbance`` appends
    :func:`load_force_column` to ``B_ef`` as in :func:`servo_matrices_theta`.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.linear import servo_matrices, servo_matrices_stack
    >>> A, B, B_ef = servo_matrices_stack(None, [0.2, 0.4, 0.6])
    >>> A.shape, B.shape
    ((3, 5, 5), (3, 5, 1))
    >>> bool(np.array_equal(A[1], servo_matrices(None, 0.4)[0]))
    True
    """
    L = np.asarray(ls, dtype=float).ravel()
    bad = ~(np.isfinite(L) & (L > 0.0))
    if bad.any():
        check_rope_length(L[np.argmax(bad)])
    t = servo_affine_terms(crane, tracked)
    l3 = L[:, None, None]
    r3 = (1.0 / L)[:, None, None]
    A = t.A0 + l3 * t.A1 + r3 * t.A2
    B = t.b0 + r3 * t.b2
    B_w = B / t.k_tj
    if load_disturbance:
        B_w = np.concatenate([B_w, np.stack([load_force_column(crane, 1.0 / li) for li in L])], axis=2)
    return A, B, B_w


def trolley_matrices(
    crane: CraneParameters | None, l: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Frozen-l trolley model ``(A_p, B_p, B_f, C_p)``, eq. (9).

    Parameters
    ----------
    crane : CraneParameters or None
        Crane parameters (defaults when None).
    l : float
        Rope length [m], > 0.

    Returns
    -------
    A_p : (4, 4) ndarray
    B_p : (4, 1) ndarray
        Input matrix of the trolley current ``I_t`` [A].
    B_f : (4, 1) ndarray
        Input matrix of the friction force ``F_n`` [N] (entering as
        ``-B_f F_n``).
    C_p : (1, 4) ndarray
        Load position ``x_p ~ xi - l gamma``.

    Notes
    -----
    State ``x = [xi, gamma, xi', gamma']``.  Eq. (8) with
    ``E_m = [[m_j, -m_p l], [-m_p, m_p l]]`` gives
    ``E_m^{-1} F_m``, ``E_m^{-1} G_m`` and, corrected (``docs/errata.md``),
    ``B_f = [0; E_m^{-1} H_m] = B_p / k_tj``: the friction is matched.  These
    are the trolley blocks of :func:`servo_matrices`.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> crane = cc.CraneParameters()
    >>> A_p, B_p, B_f, C_p = cc.trolley_matrices(crane, 0.4)
    >>> A_p.shape, C_p.tolist()
    ((4, 4), [[1.0, -0.4, 0.0, 0.0]])
    >>> bool(np.allclose(B_f * crane.k_tj, B_p))        # the friction is matched
    True
    """
    A_s, B_s, B_ef, C_s = servo_matrices(crane, l)
    return A_s[:4, :4].copy(), B_s[:4].copy(), B_ef[:4].copy(), C_s[:, :4].copy()


def polytope_vertices(l_range: tuple[float, float], polytope: str = "affine") -> np.ndarray:
    """Vertices ``(θ1, θ2)`` in the ``(l, 1/l)`` plane of a rope-length polytope, shape ``(nv, 2)``.

    Parameters
    ----------
    l_range : (float, float)
        ``(l_min, l_max)`` [m].
    polytope : {"affine", "paper", "tangent"}
        ``"affine"``: the four corners of the box
        ``[l_min, l_max] x [1/l_max, 1/l_min]``.
        ``"paper"``: the two points ``(l_min, 1/l_min)``, ``(l_max, 1/l_max)``
        (the paper's vertices; not a proof for the interior).
        ``"tangent"``: the triangle bounded by the chord of the curve
        ``θ2 = 1/θ1`` and its tangents at both ends: ``(l_min, 1/l_min)``,
        ``(l_h, 2/(l_min + l_max))`` with the harmonic mean
        ``l_h = 2 l_min l_max / (l_min + l_max)`` (where the tangents meet),
        and ``(l_max, 1/l_max)``.

    Returns
    -------
    ndarray, shape (nv, 2)
        Read-only; rows ``(θ1, θ2)``.

    Notes
    -----
    The servo matrices are affine in ``(θ1, θ2)``, so a vertex proof covers
    the convex hull of the vertices.  "affine" and "tangent" both contain the
    curve ``θ2 = 1/θ1`` on the range (``1/l`` is convex: above its tangents,
    below its chord), so they certify every frozen ``l``; the triangle is the
    smaller of the two (a less conservative common ``X``).

    Examples
    --------
    >>> import crane_control as cc
    >>> cc.polytope_vertices((0.1, 0.7), "tangent").round(3).tolist()
    [[0.1, 10.0], [0.175, 2.5], [0.7, 1.429]]
    >>> cc.polytope_vertices((0.1, 0.7)).shape             # the "affine" box
    (4, 2)
    """
    lo, hi = check_l_range(l_range)
    if polytope == "affine":
        v = [(lo, 1 / hi), (lo, 1 / lo), (hi, 1 / hi), (hi, 1 / lo)]
    elif polytope == "paper":
        v = [(lo, 1 / lo), (hi, 1 / hi)]
    elif polytope == "tangent":
        lh = 2.0 * lo * hi / (lo + hi)
        v = [(lo, 1 / lo), (lh, 2.0 / (lo + hi)), (hi, 1 / hi)]
    else:
        raise ValueError(f"polytope = {polytope!r} is unknown; valid polytopes: {list(POLYTOPES)}")
    out = np.array(v, dtype=float)
    out.setflags(write=False)
    return out


def trolley_ss(crane: CraneParameters | None = None, l: float = 0.4, name: str | None = None) -> ct.StateSpace:
    """Frozen-l trolley model (9) as ``ct.StateSpace``.

    Inputs ``I_t``, ``F_n`` (friction, entering with a minus sign); output
    ``x_p``; states ``xi, gamma, xi_dot, gamma_dot``.

    Examples
    --------
    The frozen trolley is a double integrator and an undamped pendulum:

    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> sys = cc.trolley_ss(l=0.4)
    >>> sys.input_labels, sys.output_labels
    (['I_t', 'F_n'], ['x_p'])
    >>> round(float(np.max(ct.poles(sys).imag)), 3)        # swing frequency [rad/s]
    5.945
    """
    A, B, B_f, C = trolley_matrices(crane, l)
    return ct.ss(
        A, np.hstack([B, -B_f]), C, np.zeros((1, 2)),
        inputs=["I_t", "F_n"], outputs=["x_p"], states=list(TROLLEY_STATES),
        name=name or f"trolley_l{float(l):g}".replace(".", "p"),
    )


def servo_ss(crane: CraneParameters | None = None, l: float = 0.4, name: str | None = None, *,
             tracked: str = "load") -> ct.StateSpace:
    """Servo-augmented model (10) as ``ct.StateSpace``.

    Inputs ``u_rc`` (trolley current), ``w`` (= -F_n) and ``r``; outputs
    ``y`` (the tracked position: the load's, or the trolley's with
    ``tracked="trolley"``, see :func:`servo_matrices`) and the five servo
    states ``x_s[0..4]``.

    Examples
    --------
    >>> import control as ct
    >>> import crane_control as cc
    >>> sys = cc.servo_ss(l=0.4)
    >>> sys.input_labels
    ['u_rc', 'w', 'r']
    >>> sys.output_labels
    ['y', 'x_s[0]', 'x_s[1]', 'x_s[2]', 'x_s[3]', 'x_s[4]']
    >>> step = ct.step_response(sys[0, 2], 1.0)            # r -> y, open loop
    >>> step.outputs.shape
    (100,)
    >>> cc.servo_ss(l=0.4, tracked="trolley").C[0].tolist()   # y = xi
    [1.0, 0.0, 0.0, 0.0, 0.0]
    """
    A_s, B_s, B_ef, C_s = servo_matrices(crane, l, tracked)
    e5 = np.zeros((5, 1))
    e5[4, 0] = 1.0
    C = np.vstack([C_s, np.eye(5)])
    return ct.ss(
        A_s, np.hstack([B_s, B_ef, e5]), C, np.zeros((6, 3)),
        inputs=["u_rc", "w", "r"], outputs=["y"] + [f"x_s[{i}]" for i in range(5)],
        states=list(SERVO_STATES), name=name or f"servo_l{float(l):g}".replace(".", "p"),
    )


def generalized_plant(
    crane: CraneParameters | None,
    l: float,
    Cz: np.ndarray,
    Dz: np.ndarray,
    name: str | None = None,
    *,
    tracked: str = "load",
    load_disturbance: bool = False,
) -> ct.StateSpace:
    """Generalized plant (12) as ``ct.StateSpace``.

    Inputs ``w`` (disturbance, ``-F_n``), with ``load_disturbance`` also
    ``w_load`` (a horizontal force at the load [N], :func:`load_force_column`),
    and ``u_rc``; outputs ``z[0..nz-1]`` (``C_z x_s + D_z u_rc``) and the
    measured state ``x_s[0..4]``.  ``tracked`` is the servo integrator's
    position (:func:`servo_matrices`).

    Examples
    --------
    >>> import crane_control as cc
    >>> Cz, Dz = cc.default_weights()
    >>> P = cc.generalized_plant(None, 0.4, Cz, Dz)
    >>> P.input_labels
    ['w', 'u_rc']
    >>> P.output_labels[:4], P.nstates
    (['z[0]', 'z[1]', 'z[2]', 'z[3]'], 5)
    """
    l = check_rope_length(l)
    A_s, B_s, B_w = servo_matrices_theta(crane, l, 1.0 / l, tracked, load_disturbance=load_disturbance)
    Cz = np.atleast_2d(np.asarray(Cz, dtype=float))
    Dz = np.asarray(Dz, dtype=float).reshape(-1, 1)
    if Cz.shape[1] != 5 or Dz.shape[0] != Cz.shape[0]:
        raise ValueError(
            f"Cz must be (nz, 5) and Dz (nz, 1); got Cz {Cz.shape} and Dz {Dz.shape}"
        )
    nz, nw = Cz.shape[0], B_w.shape[1]
    C = np.vstack([Cz, np.eye(5)])
    D = np.vstack([np.hstack([np.zeros((nz, nw)), Dz]), np.zeros((5, nw + 1))])
    return ct.ss(
        A_s, np.hstack([B_w, B_s]), C, D,
        inputs=[*DISTURBANCE_INPUTS[:nw], "u_rc"],
        outputs=[f"z[{i}]" for i in range(nz)] + [f"x_s[{i}]" for i in range(5)],
        states=list(SERVO_STATES), name=name or f"generalized_plant_l{float(l):g}".replace(".", "p"),
    )


def closed_loop_zw(
    crane: CraneParameters | None,
    l: float,
    K: np.ndarray,
    Cz: np.ndarray,
    Dz: np.ndarray,
    name: str | None = None,
    *,
    tracked: str = "load",
    load_disturbance: bool = False,
) -> ct.StateSpace:
    """Frozen-l closed loop ``G_zw`` of the servo with ``u_rc = K x_s``: input ``w``, outputs ``z``.

    Parameters
    ----------
    crane : CraneParameters or None
    l : float
        Frozen rope length [m].
    K : (1, 5) ndarray
        Gain in the package's convention ``u_rc = K x_s``.
    Cz, Dz : ndarray
        Weights of ``z = C_z x_s + D_z u_rc``.
    name : str or None
    tracked : {"load", "trolley"}
        The servo integrator's position (:func:`servo_matrices`).
    load_disturbance : bool
        Add the input ``w_load``, a horizontal force at the load
        (:func:`load_force_column`).

    Returns
    -------
    control.StateSpace
        Input ``w`` (``= -F_n``, the friction disturbance; and ``w_load``), outputs
        ``z[0..nz-1]``, states ``xi, gamma, xi_dot, gamma_dot, x_e``: exactly
        the system whose H∞ norm Theorem 1 bounds.

    Notes
    -----
    ``A_cl = A_s + B_s K``, ``B_cl = B_ef``, ``C_cl = C_z + D_z K``, ``D = 0``
    (eq. (12) closed by eq. (14)).

    Examples
    --------
    The frozen loop of an LQR servo gain, and its H∞ norm by python-control:

    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.linear import closed_loop_zw
    >>> Cz, Dz = cc.default_weights()
    >>> G = closed_loop_zw(None, 0.4, cc.lqr_integral_gain().K, Cz, Dz)
    >>> G.input_labels, G.noutputs
    (['w'], 4)
    >>> bool(np.all(G.poles().real < 0))
    True
    >>> round(float(ct.linfnorm(G)[0]), 3)
    0.508
    """
    l = check_rope_length(l)
    A_s, B_s, B_w = servo_matrices_theta(crane, l, 1.0 / l, tracked, load_disturbance=load_disturbance)
    K = np.atleast_2d(np.asarray(K, dtype=float))
    C = np.asarray(Cz, dtype=float) + np.asarray(Dz, dtype=float).reshape(-1, 1) @ K
    nz, nw = C.shape[0], B_w.shape[1]
    return ct.ss(A_s + B_s @ K, B_w, C, np.zeros((nz, nw)), inputs=list(DISTURBANCE_INPUTS[:nw]),
                 outputs=[f"z[{i}]" for i in range(nz)], states=list(SERVO_STATES),
                 name=name or f"G_zw_l{l * 1000:.0f}mm")
