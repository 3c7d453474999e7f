"""MRAC around a gain scheduled in the rope length, with a rate-bounded Lyapunov matrix P(l).

With the scheduled servo gain ``K(l)`` of :func:`crane_control.lpv.design_lpv`
the reference model of eq. (21) becomes ``x_r' = A_rm(l) x_r + e5 r``,
``A_rm(l) = A_s(l) + B_s(l) K(l)``.  A common ``P`` (eq. (23)) does not exist
for these families (the gains differ too much across the range), so the
certificate uses the rope-length-dependent ``P(l) = X(l)⁻¹`` of the
scheduled design, for which::

    He{P(l) A_rm(l)} + l̇ dP/dl ≺ -2α P(l)     for all l ∈ [l_min, l_max], |l̇| ≤ ρ      (*)

holds exactly in ``l`` (a Gram/SOS certificate, :mod:`crane_control.sos`).
The adaptive law is eq. (22) with ``P(l)``::

    Ŵ' = -Γ φ(x_s) s - σ Ŵ,   s = e_tᵀ P(l) B_s(l),   e_t = x_r - x_s,

adapted only while the tracking error is outside a dead zone
``‖e_t‖_P = sqrt(e_tᵀ P(l) e_t) ≤ e_0``; inside it the weights leak to zero
at the certified decay rate (see :func:`design_scheduled_mrac`: this removes
the stick-slip hunting of the plain law).

This module designs and certifies; the simulation blocks of the scheduled
MRAC are :func:`crane_control.blocks.scheduled_reference_model` and
:func:`crane_control.blocks.scheduled_adaptive_law`, and its closed loop is
``crane_control.closed_loop(scenario, "scheduled")``.
"""

from __future__ import annotations

import html
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import equations as eq
from ._validation import crane_parameters, gamma_diagonal
from .certificates import Check
from .linear import servo_affine_terms, servo_matrices, tracked_of
from .lmi import LMIError, solve_lmi, sym
from .lpv import (
    LpvDesign,
    ScaledProblem,
    as_float,
    lmi_units,
    scaled_model,
)
from .mrac import DEFAULT_ADAPTATION_TIME, DEFAULT_F_CV, DEFAULT_SIGMA, PhiBounds, default_adaptive_gain
from .parameters import CraneParameters
from .sos import nonnegative_on

__all__ = [
    "ScheduledMracCertificate",
    "ScheduledMracDesign",
    "design_scheduled_mrac",
]

#: The certified decay is this fraction of the design's (strict inequality with a margin a grid can see).
CERTIFIED_DECAY_FRACTION = 0.999


# ---------------------------------------------------------------------------------------------
# the certificate
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ScheduledMracCertificate:
    """Theorem 2 for the scheduled reference model, re-checked with NumPy in physical units.

    What is proved, with ``V = e_tᵀ P(l) e_t + W̃ᵀ Γ⁻¹ W̃``, ``W̃ = Ŵ - W``
    (``W`` the weights of a matched friction ``Wᵀφ``) and the error dynamics
    ``e_t' = A_rm(l) e_t + B_s(l) W̃ᵀ φ``:

    1. (*) of the module docstring: for every ``l`` in range and ``l̇ = ±ρ``
       (affine in ``l̇``, so all ``|l̇| ≤ ρ``) ``He{P A_rm} + l̇ dP/dl + 2αP ≺ 0``
       and ``P ≻ 0``.  ``decay_sos`` is the α proved exactly in ``l`` (SOS);
       :meth:`check` re-checks it with eigenvalues on a dense grid.
    2. Structural: with ``Ŵ' = -Γ φ s - σ Ŵ`` the cross terms
       ``2 e_tᵀ P B_s W̃ᵀ φ`` and ``2 W̃ᵀ Γ⁻¹ (-Γ φ s)`` cancel for every
       ``l``, ``φ`` and ``e_t``: ``V' = e_tᵀ(He{P A_rm} + l̇ dP/dl) e_t
       - 2σ W̃ᵀ Γ⁻¹ Ŵ ≤ -2α e_tᵀ P e_t - σ W̃ᵀΓ⁻¹W̃ + σ WᵀΓ⁻¹W`` — the
       rate term is covered by (*).  :meth:`check` evaluates
       ``He{blkdiag(P, Γ⁻¹) Ā(l, φ)} + blkdiag(l̇ dP/dl, 0)`` at random
       points and compares it with ``blkdiag(He{P A_rm} + l̇ dP/dl, -2σΓ⁻¹)``.
    3. Dead zone.  The law is ``Ŵ' = μ (-Γ φ s - σ Ŵ) - (1 - μ) σ_z Ŵ``
       with ``μ = clip(‖e_t‖_P / e_0 - 1, 0, 1)``.  Where ``‖e_t‖_P ≥ 2 e_0``
       (``μ = 1``) it is the law of 2 and ``V' ≤ -2α‖e_t‖_P² - σ W̃ᵀΓ⁻¹W̃
       + σ WᵀΓ⁻¹W``: ``V`` decreases outside a bounded set.  Where
       ``‖e_t‖_P < 2 e_0`` the uncancelled cross term is bounded by
       ``2 (1-μ) ‖e_t‖_P ‖P^{1/2} B_s‖ |W̃ᵀφ| ≤ 4 e_0 ‖P^{1/2} B_s‖ |W̃ᵀφ|``
       and the leakage ``-2(1-μ)σ_z W̃ᵀΓ⁻¹Ŵ`` keeps ``Ŵ`` bounded, so
       ``(e_t, W̃)`` is uniformly ultimately bounded with a residual set of
       size ``O(e_0)`` (Ioannou & Sun, *Robust Adaptive Control*, 1996,
       sec. 8.5).  It does NOT prove ``e_t → 0``, nor anything about the
       stick phase, whose friction is not ``Wᵀφ`` for a constant ``W``
       (it enters as a bounded unmatched-in-φ input).

    Examples
    --------
    The inequality (*) at ``l = 0.4`` m and both rate extremes, re-evaluated with NumPy:

    >>> import numpy as np
    >>> import crane_control as cc
    >>> mrac = cc.design_scheduled_mrac(cc.design_lpv(certify=False))
    >>> cert = mrac.certificate
    >>> round(cert.decay, 3), cert.rate_bound, cert.l_range
    (1.998, 0.4, (0.1, 0.7))
    >>> P, dP, A_rm = mrac.P(0.4), mrac.dP(0.4), mrac.A_rm(0.4)
    >>> [bool(np.linalg.eigvalsh(P @ A_rm + A_rm.T @ P + r * dP + 2 * cert.decay * P).max() < 0)
    ...  for r in (-cert.rate_bound, cert.rate_bound)]
    [True, True]
    """

    decay: float
    decay_sos: float
    rate_bound: float
    l_range: tuple[float, float]
    sigma: float
    Gamma: np.ndarray
    solve_time: float
    lpv: LpvDesign = field(repr=False)
    crane: CraneParameters = field(repr=False)

    def P(self, l: float) -> np.ndarray:
        """``P(l) = X(l)⁻¹`` (physical units), ``X`` of the scheduled design :attr:`lpv`."""
        return sym(np.linalg.inv(self.lpv.X(l)))

    def dP(self, l: float) -> np.ndarray:
        """``dP/dl = -P dX/dl P`` [per m]."""
        P = self.P(l)
        return sym(-P @ self.lpv.dX(l) @ P)

    def A_rm(self, l: float) -> np.ndarray:
        """``A_rm(l) = A_s(l) + B_s(l) K(l)``, the scheduled reference model (eq. (21))."""
        return self.lpv.A_cl(l)

    def check(self, n: int = 400, n_random: int = 50, seed: int = 0) -> Check:
        """NumPy re-check of 1 on ``n`` lengths at ``l̇ = ±ρ`` and of the cancellation 2 at random points.

        Returns
        -------
        Check
            Parts: the decay rate of ``V = e_tᵀ P e_t`` that (*) proves at each
            ``(l, l̇)``, ``-λ_max(He{P A_rm} + l̇ dP/dl, P) / 2`` (generalised
            eigenvalue, 1/s), above :attr:`decay`; ``P(l) ≻ 0``; and the largest
            relative deviation from the cancellation of 2 at ``n_random`` random
            ``(l, l̇, φ)``, below 1e-9.
        """
        ls = np.linspace(*self.l_range, int(n))
        decay, pmin = [], []
        for l in ls:
            P, dP, A = self.P(l), self.dP(l), self.A_rm(l)
            He = P @ A + A.T @ P
            Lc = np.linalg.cholesky(P)  # P = L Lᵀ: the eigenvalues of L⁻¹ M L⁻ᵀ are those of M relative to P
            for rate in (self.rate_bound, -self.rate_bound):
                Mt = np.linalg.solve(Lc, np.linalg.solve(Lc, sym(He + rate * dP)).T)
                decay.append(-0.5 * float(np.linalg.eigvalsh(sym(Mt)).max()))
            pmin.append(float(np.linalg.eigvalsh(P).min()))
        rng = np.random.default_rng(seed)
        errors, samples = [], []
        Gi = np.linalg.inv(self.Gamma)
        for _ in range(int(n_random)):
            l = rng.uniform(*self.l_range)
            ld = rng.uniform(-self.rate_bound, self.rate_bound)
            phi = rng.normal(size=(3, 1))
            P, A = self.P(l), self.A_rm(l)
            B = servo_matrices(self.crane, l)[1]
            Abar = np.block([[A, B @ phi.T], [-self.Gamma @ phi @ B.T @ P, -self.sigma * np.eye(3)]])
            Xm = np.zeros((8, 8))
            Xm[:5, :5], Xm[5:, 5:] = P, Gi
            rate = np.zeros((8, 8))
            rate[:5, :5] = ld * self.dP(l)
            lhs = Xm @ Abar + Abar.T @ Xm + rate
            rhs = np.zeros((8, 8))
            rhs[:5, :5] = P @ A + A.T @ P + ld * self.dP(l)
            rhs[5:, 5:] = -2.0 * self.sigma * Gi
            errors.append(float(np.abs(lhs - rhs).max() / np.abs(lhs).max()))
            samples.append((l, ld))
        points = np.column_stack([np.repeat(ls, 2), np.tile([self.rate_bound, -self.rate_bound], ls.size)])
        parts = (
            Check.on_grid(f"(*) He{{P A_rm}} + l_dot dP/dl < -2 alpha P: proved decay > alpha = {self.decay:.6g} 1/s",
                          decay, points, lower=self.decay, names=("l", "l_dot"), certificate=self),
            Check.on_grid("P(l) ≻ 0: λ_min(P) > 0", pmin, ls, lower=0.0, certificate=self),
            Check.on_grid("Theorem 2 cross terms cancel: relative deviation < 1e-9", errors,
                          np.array(samples).reshape(-1, 2), upper=1e-9, names=("l", "l_dot"), certificate=self),
        )
        return Check.all_of(f"scheduled MRAC, Theorem 2 with P(l) = X(l)^-1 on l in [{self.l_range[0]:g}, "
                            f"{self.l_range[1]:g}] m, |l_dot| <= {self.rate_bound:g} m/s", parts, certificate=self)

    def summary(self) -> str:
        return (f"ScheduledMracCertificate: V = e'P(l)e + W~'Gamma^-1 W~, P(l) = X(l)^-1 of the scheduled design\n"
                f"  He{{P A_rm}} + l_dot dP/dl <= -2 alpha P for l in [{self.l_range[0]:g}, {self.l_range[1]:g}] m, "
                f"|l_dot| <= {self.rate_bound:g} m/s: alpha = {self.decay:g} 1/s "
                f"(SOS maximum {self.decay_sos:.4g} 1/s, {self.solve_time:.2f} s)\n"
                f"  cross terms cancel for every l and phi; sigma = {self.sigma:g} 1/s")

    def __str__(self) -> str:
        return self.summary()


def _sos_decay(lpv: LpvDesign, solver: str | None, backend: str = "auto") -> tuple[float, float]:
    """Largest α with ``He{A_s X + B_s Y} - l̇ dX/dl + 2αX ≼ 0`` exactly in ``l`` (the design's X, Y fixed).

    That matrix is ``X (He{P A_rm} + l̇ dP/dl + 2αP) X`` with ``P = X⁻¹`` (a congruence), so the α is (*)'s.
    """
    p = lpv.crane
    lo, hi = lpv.l_range
    sc, L = lmi_units(p, (lo, hi), lpv.Cz, lpv.Dz)
    A, B, E = scaled_model(servo_affine_terms(p, lpv.tracked), sc, L)
    ctx = ScaledProblem(A=A, B=B, E=E, Czt=np.zeros((1, 5)), Dzt=np.zeros((1, 1)), a=lo / L, b=hi / L,
                         rho_t=lpv.rate_bound * sc.time / L, sc=sc, L=L)
    X, Y = lpv.X_scaled, lpv.Y_scaled
    AXBY = A @ X + B @ Y
    He = AXBY + AXBY.T
    dX = X.deriv()

    def build(space):
        a2 = space.scalar(nonneg=False)
        for r in ctx.rates:
            lyap = He - dX.scale(r) if (r != 0.0 and dX.c) else He
            nonnegative_on(space, -(lyap + X.scale(a2)), ctx.a, ctx.b, 0.0)
        return a2, a2

    def recheck(value, a2, final):
        # the maximum is on the boundary; the certificate claims CERTIFIED_DECAY_FRACTION of it, so check that
        alpha = CERTIFIED_DECAY_FRACTION * as_float(value(a2)) / (2.0 * sc.time)
        if not alpha > 0:
            return f"decay {alpha:.4g} <= 0"
        res = lpv.check(200, decay=alpha)
        return None if res.passed else f"the decay-rate re-check at {alpha:.6g} 1/s fails: {res}"

    # a number, not a certificate's variables: no back-off (the claim is CERTIFIED_DECAY_FRACTION of it)
    sol = solve_lmi(build, recheck=recheck, what="scheduled MRAC: SOS decay of P(l)", solver=solver,
                    backend=backend, maximise=True, backoff=None)
    return as_float(sol.value(sol.variables)) / (2.0 * sc.time), sol.wall_time


# ---------------------------------------------------------------------------------------------
# the design
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ScheduledMracDesign:
    """MRAC around a scheduled gain: ``P(l)``, Γ, σ, the dead zone and the Theorem 2 certificate.

    ``P(l) = X(l)⁻¹`` in physical units (``X`` of :attr:`lpv`, a matrix
    polynomial in the basis of :attr:`LpvDesign.basis`); ``K(l) = Y(l) X(l)⁻¹``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> lpv = cc.design_lpv(certify=False)
    >>> mrac = cc.design_scheduled_mrac(lpv)
    >>> mrac.l_range, mrac.rate_bound, mrac.Gamma.shape
    ((0.1, 0.7), 0.4, (3, 3))
    >>> bool(np.allclose(mrac.P(0.4) @ lpv.X(0.4), np.eye(5)))       # P(l) = X(l)⁻¹
    True
    >>> mrac.PB(0.4).shape
    (5, 1)
    """

    lpv: LpvDesign
    crane: CraneParameters
    Gamma: np.ndarray
    sigma: float
    f_cv: float
    dead_zone: float
    sigma_zone: float
    phi_bounds: PhiBounds
    certificate: ScheduledMracCertificate = field(repr=False)

    @property
    def l_range(self) -> tuple[float, float]:
        return self.lpv.l_range

    @property
    def rate_bound(self) -> float:
        return self.lpv.rate_bound

    @property
    def tracked(self) -> str:
        """The servo integrator's position of the reference model: the scheduled design's (``lpv.tracked``)."""
        return self.lpv.tracked

    def K(self, l: float) -> np.ndarray:
        return self.lpv.K(l)

    def P(self, l: float) -> np.ndarray:
        """``P(l) = X(l)⁻¹`` (physical units), :meth:`ScheduledMracCertificate.P`."""
        return self.certificate.P(l)

    def dP(self, l: float) -> np.ndarray:
        """``dP/dl = -P dX/dl P`` [per m], :meth:`ScheduledMracCertificate.dP`."""
        return self.certificate.dP(l)

    def A_rm(self, l: float) -> np.ndarray:
        """``A_s(l) + B_s(l) K(l)``."""
        return self.lpv.A_cl(l)

    def PB(self, l: float) -> np.ndarray:
        """``P(l) B_s(l)`` (5x1): ``s = e_tᵀ P(l) B_s(l)``."""
        B = servo_matrices(self.crane, l)[1]
        return np.linalg.solve(self.lpv.X(l), B)

    def coefficients(self) -> dict[str, Any]:
        """Physical-unit coefficient arrays for a fast kernel.

        ``X(l) = Σ_k X[k] l^k``, ``Y(l) = Σ_k Y[k] l^k`` over ``powers``;
        ``K(l) = Y(l) X(l)⁻¹``, ``P(l) B_s(l) = X(l)⁻¹ B_s(l)`` with
        ``B_s(l) = b0 [0, 0, 1, 1/l, 0]ᵀ``.
        """
        d = self.lpv
        sc, L = d.scaling, d.length_unit
        powers = sorted(d.X_scaled.c)
        S, f = sc.state, sc.x_factor()
        # X_phys = f S X~ S and K = s_u Y~ X~^-1 S^-1 = Y_phys X_phys^-1 with Y_phys = f s_u Y~ S
        X = np.array([f * (S[:, None] * d.X_scaled.c[k] * S[None, :]) / L**k for k in powers])
        Y = np.array([f * sc.input * d.Y_scaled.c[k] * S[None, :] / L**k for k in powers])
        return {"powers": np.array(powers), "X": X, "Y": Y, "b0": eq.servo_input_gain(eq.pack_parameters(self.crane))}

    def check(self, n: int = 400, n_random: int = 50, seed: int = 0) -> Check:
        """NumPy re-check of Theorem 2 with ``P(l)``: :meth:`ScheduledMracCertificate.check`."""
        return self.certificate.check(n, n_random, seed)

    def summary(self) -> str:
        g = ", ".join(f"{v:.4g}" for v in np.diag(self.Gamma))
        return (f"ScheduledMracDesign: Gamma = diag({g}), sigma = {self.sigma:g} 1/s, f_cv = {self.f_cv:g}, "
                f"dead zone ||e_t||_P <= {self.dead_zone:.3g} (leakage {self.sigma_zone:g} 1/s inside)\n"
                + self.certificate.summary())

    def __str__(self) -> str:
        return self.summary()

    def _repr_html_(self) -> str:
        return "<pre>" + html.escape(self.summary()) + "</pre>"


def design_scheduled_mrac(
    lpv_design: LpvDesign,
    crane: CraneParameters | None = None,
    Gamma: Any = None,
    sigma: float | None = None,
    f_cv: float = DEFAULT_F_CV,
    *,
    dead_zone: float | None | str = "default",
    adaptation_time: float = DEFAULT_ADAPTATION_TIME,
    phi_bounds: PhiBounds | None = None,
    solver: str | None = None,
    backend: str = "auto",
    tracked: str | None = None,
) -> ScheduledMracDesign:
    """MRAC for a scheduled gain with the rate-bounded ``P(l)`` of the scheduled design.

    Parameters
    ----------
    lpv_design : LpvDesign
        The scheduled gain, designed with a decay rate (its ``X(l)`` gives ``P(l) = X(l)⁻¹``).
    crane : CraneParameters, optional
        The nominal crane of the reference model (default the design's).
    Gamma : scalar, 3-vector or diagonal 3x3, optional
        Adaptive gain; default sized from ``adaptation_time`` by
        :func:`crane_control.mrac.default_adaptive_gain` (DC gain of
        ``B_sᵀ P (-A_rm)⁻¹ B_s`` at the mid length), which does not depend on
        the scale of ``P``.
    sigma : float, optional
        σ-modification [1/s] outside the dead zone (default 0.05); inside it
        the weights leak at the design's decay rate (block parameter
        ``mrac_sigma_zone``).
    f_cv : float
        Coefficient of the tanh basis functions (eq. (20)).
    dead_zone : float, None or "default"
        ``e_0`` (in the units of ``sqrt(e_tᵀ P(l) e_t)``): full adaptation
        for ``‖e_t‖_P ≥ 2 e_0``, none (weights leaking at the design's decay
        rate) for ``‖e_t‖_P ≤ e_0``, linear in between.  ``"default"``:
        ``e_0 = ‖A_rm⁻¹ B_s f_s / k_tj‖_P`` at the mid length — the steady
        tracking error a constant matched input of the static friction
        ``f_s`` would leave (see Notes).  None or 0: no dead zone (plain eq. (22)).
    adaptation_time : float
    phi_bounds : PhiBounds, optional
    solver : str, optional
    backend : {"auto", "direct", "cvxpy"}
        How the SOS decay LMI reaches the solver (as in
        :func:`~crane_control.lpv.certify_lpv`): ``"auto"`` (default)
        compiles it straight into Clarabel's matrices, ``"cvxpy"`` builds a
        cvxpy problem.
    tracked : {"load", "trolley"} or None
        The servo integrator's position of the reference model: always the
        scheduled design's (:attr:`LpvDesign.tracked`); None follows it, a
        different value is refused (``ValueError``).

    Returns
    -------
    ScheduledMracDesign

    Notes
    -----
    Theorem 2 with ``P(l)``: see :class:`ScheduledMracCertificate`.  A
    common ``P`` (eq. (23)) is infeasible for the scheduled families, so the
    certificate keeps ``V = e_tᵀ P(l) e_t + W̃ᵀΓ⁻¹W̃`` with the rate term
    ``l̇ dP/dl`` covered by the rate-bounded inequality of the design.

    The dead zone with leakage inside it hands the loop back to the
    scheduled gain once the transfer is over, while adaptation acts during
    the transfer; the plain law hunts in stick-slip (why, and what else
    does not cure it, is in ``docs/design.md``).

    The structural certificate (cancellation, rate term) is
    :class:`ScheduledMracCertificate`; ``P(l)``'s inequality is re-proved
    exactly in ``l`` (SOS maximum of α with the design's ``X``, ``Y``) and
    re-checked with NumPy on a grid.

    Examples
    --------
    >>> import crane_control as cc
    >>> lpv = cc.design_lpv(certify=False)
    >>> mrac = cc.design_scheduled_mrac(lpv)
    >>> mrac.sigma, mrac.sigma_zone == lpv.decay            # leakage inside the dead zone
    (0.05, True)
    >>> round(mrac.dead_zone, 2)                           # e_0 of the default dead zone
    0.43
    """
    if not isinstance(lpv_design, LpvDesign):
        raise TypeError(f"lpv_design must be an LpvDesign (crane_control.lpv.design_lpv), got "
                        f"{type(lpv_design).__name__}")
    tracked_of(lpv_design, tracked, "design_scheduled_mrac")
    if lpv_design.decay is None or lpv_design.decay <= 0:
        raise ValueError("lpv_design has no certified decay rate (decay=None); P(l) needs design_lpv(decay > 0)")
    p = crane_parameters(lpv_design.crane if crane is None else crane, "crane")
    sigma = DEFAULT_SIGMA if sigma is None else float(sigma)
    if not (math.isfinite(sigma) and sigma >= 0):
        raise ValueError(f"sigma = {sigma!r} is invalid: it must be finite and >= 0")
    f_cv = float(f_cv)
    if not (math.isfinite(f_cv) and f_cv > 0):
        raise ValueError(f"f_cv = {f_cv!r} is invalid: it must be finite and > 0")
    bounds = PhiBounds() if phi_bounds is None else phi_bounds
    lo, hi = lpv_design.l_range
    l_mid = 0.5 * (lo + hi)
    P_mid = sym(np.linalg.inv(lpv_design.X(l_mid)))
    A_mid = lpv_design.A_cl(l_mid)
    B_mid = servo_matrices(p, l_mid)[1]
    if Gamma is None:
        g = default_adaptive_gain(A_mid, B_mid, P_mid, bounds, adaptation_time, "scheduled MRAC")
    else:
        g = gamma_diagonal(Gamma)
    if isinstance(dead_zone, str):
        if dead_zone != "default":
            raise ValueError(f"dead_zone = {dead_zone!r} is invalid: give e_0 >= 0, None or 'default'")
        e_ss = np.linalg.solve(-A_mid, B_mid) * (p.f_s / p.k_tj)
        e0 = float(math.sqrt(float((e_ss.T @ P_mid @ e_ss)[0, 0])))
    else:
        e0 = 0.0 if dead_zone is None else float(dead_zone)
        if not (math.isfinite(e0) and e0 >= 0):
            raise ValueError(f"dead_zone = {dead_zone!r} is invalid: it must be finite and >= 0")
    t0 = time.perf_counter()
    alpha_sos, _ = _sos_decay(lpv_design, solver, backend)
    wall = time.perf_counter() - t0
    # the design's decay constraint is active at its optimum; 0.1 % below it the NumPy re-check has a clear margin
    alpha = CERTIFIED_DECAY_FRACTION * min(float(lpv_design.decay), alpha_sos)
    cert = ScheduledMracCertificate(decay=alpha, decay_sos=alpha_sos, rate_bound=lpv_design.rate_bound,
                                    l_range=(lo, hi), sigma=sigma, Gamma=np.diag(g), solve_time=wall,
                                    lpv=lpv_design, crane=p)
    res = cert.check(200, 20)
    if not res.passed:
        raise LMIError(f"scheduled MRAC: the NumPy re-check of Theorem 2 with P(l) fails: {res}")
    return ScheduledMracDesign(lpv=lpv_design, crane=p, Gamma=np.diag(g), sigma=sigma, f_cv=f_cv,
                               dead_zone=e0, sigma_zone=float(lpv_design.decay), phi_bounds=bounds,
                               certificate=cert)
