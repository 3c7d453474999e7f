"""Tests of crane_control.mrac: MRAC with σ-modification, eqs. (17)-(28)."""

from __future__ import annotations

from types import SimpleNamespace

import control as ct
import numpy as np
import pytest

from crane_control import blocks, mrac
from crane_control import equations as eq
from crane_control.linear import servo_matrices
from crane_control.lmi import LMIError, LMIInfeasibleError
from crane_control.parameters import CraneParameters

P0 = CraneParameters()
L_RANGE = (0.1, 0.7)


def _stabilising_gain(p=P0):
    A, B, _, _ = servo_matrices(p, 0.1)
    K, _, _ = ct.lqr(A, B, np.diag([10.0, 10.0, 1.0, 1.0, 100.0]), 1.0)
    return -np.asarray(K)


def _manual_servo(p, l, rho):
    """A_s, B_s at (l, ρ) written out independently from the physical parameters (eq. (9)-(10))."""
    dm = p.m_j - p.m_p
    A = np.zeros((5, 5))
    A[0, 2] = A[1, 3] = 1.0
    A[2, 1] = -p.m_p * p.g / dm
    A[3, 1] = -p.m_j * p.g / dm * rho
    A[4, 0] = -1.0
    A[4, 1] = l
    B = p.k_tj / dm * np.array([[0.0], [0.0], [1.0], [rho], [0.0]])
    return A, B


@pytest.fixture(scope="module")
def hinf_like():
    K = _stabilising_gain()
    # independent check that the gain stabilises every vertex and a grid
    for l in np.linspace(*L_RANGE, 61):
        A, B, _, _ = servo_matrices(P0, l)
        assert np.linalg.eigvals(A + B @ K).real.max() < 0
    return SimpleNamespace(K=K, crane=P0, l_range=L_RANGE, polytope="affine")


@pytest.fixture(scope="module")
def design(hinf_like):
    return mrac.design_mrac(hinf_like)


# --- basis functions, affine map ------------------------------------------------
def test_basis_functions_arrays():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(5, 7)) * 0.1
    phi = mrac.basis_functions(x, f_cv=30.0)
    ref = np.array([-np.abs(x[4]) * np.tanh(30.0 * P0.k_tj * x[4]), -np.tanh(30.0 * x[2]), -x[2]])
    np.testing.assert_allclose(phi, ref, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(mrac.basis_functions(x[:, 3], 30.0), ref[:, 3])
    W = np.array([0.1, 0.8, 2.2])
    np.testing.assert_allclose(mrac.adaptive_signal(W, x, 30.0), W @ ref)
    with pytest.raises(ValueError, match="5 rows"):
        mrac.basis_functions(np.zeros(4))


def test_ideal_weights():
    np.testing.assert_allclose(mrac.ideal_weights(P0), [0.0, 2.2 / P0.k_tj, 6.2 / P0.k_tj])
    assert abs(mrac.ideal_weights()[1] - 0.79) < 0.01


def test_affine_terms_match_independent_model():
    terms = mrac.servo_affine_terms(P0)
    rng = np.random.default_rng(1)
    for l, rho in rng.uniform([0.05, 0.5], [1.0, 20.0], size=(5, 2)):
        A = terms.A0 + l * terms.A1 + rho * terms.A2
        B = terms.b0 + rho * terms.b2
        Am, Bm = _manual_servo(P0, l, rho)
        np.testing.assert_allclose(A, Am, atol=1e-10)
        np.testing.assert_allclose(B, Bm, atol=1e-10)
    v = mrac.theta_vertices(L_RANGE, "affine")
    expect = {(0.1, 1 / 0.7), (0.1, 10.0), (0.7, 1 / 0.7), (0.7, 10.0)}
    assert {tuple(np.round(x, 6)) for x in v} == {tuple(np.round(x, 6)) for x in expect}
    assert len(mrac.theta_vertices(L_RANGE, "paper")) == 2


# --- eq. (23) and Theorem 2 ------------------------------------------------------
def test_P_lmi_vertices_and_dense_grid(design):
    P = np.asarray(design.P)
    K = np.asarray(design.K)
    assert np.linalg.eigvalsh(P).min() > 0
    lo, hi = L_RANGE
    for l in (lo, hi):
        for rho in (1 / hi, 1 / lo):
            A, B = _manual_servo(P0, l, rho)
            M = P @ (A + B @ K)
            assert np.linalg.eigvalsh(M + M.T).max() < 0
    for l in np.linspace(lo, hi, 2001):
        A, B = _manual_servo(P0, l, 1 / l)
        M = P @ (A + B @ K)
        assert np.linalg.eigvalsh(M + M.T).max() < 0
    cert = design.certificate
    assert cert.check().passed
    print(f"\ncond(P) = {cert.P_cond:.3g}, decay α = {cert.decay:.3g}, "
          f"max vertex λ = {cert.P_vertex_max_eig.max():.3g}, grid λ = {cert.P_grid_max_eig.max():.3g}")


def _abar_np(A, B, P, g, sigma, phi):
    return np.block([[A, B @ phi[None, :]], [-np.outer(g * phi, B[:, 0] @ P), -sigma * np.eye(3)]])


def test_theorem2_certificates(design):
    cert = design.certificate
    P, g, s, K = np.asarray(design.P), design.gamma_s, design.sigma, np.asarray(design.K)
    assert cert.lmi_X is not None, cert.lmi_status
    Xs = np.block([[P, np.zeros((5, 3))], [np.zeros((3, 5)), np.diag(1 / g)]])
    np.testing.assert_allclose(cert.struct_X, Xs)
    lo, hi = L_RANGE
    worst = {"lmi": -np.inf, "struct": -np.inf}
    box = design.phi_bounds.box()
    for l in (lo, hi):
        for rho in (1 / hi, 1 / lo):
            A, B = _manual_servo(P0, l, rho)
            for phi in design.phi_bounds.vertices():
                Ab = _abar_np(A + B @ K, B, P, g, s, phi)
                for key, X in (("lmi", cert.lmi_X), ("struct", Xs)):
                    H = X @ Ab + (X @ Ab).T
                    worst[key] = max(worst[key], np.linalg.eigvalsh(H).max())
                H = Xs @ Ab + (Xs @ Ab).T
                np.testing.assert_allclose(H[:5, 5:], 0, atol=1e-9)  # cross terms cancel
    assert worst["lmi"] < 0 and worst["struct"] < 0
    np.testing.assert_allclose(worst["struct"], max(cert.P_vertex_max_eig.max(), -2 * s / g.max()), rtol=1e-6)
    # multi-affine: interior points of θ x Φ are implied
    rng = np.random.default_rng(4)
    for _ in range(50):
        l, rho = rng.uniform([lo, 1 / hi], [hi, 1 / lo])
        phi = rng.uniform(box[:, 0], box[:, 1])
        A, B = _manual_servo(P0, l, rho)
        H = cert.lmi_X @ _abar_np(A + B @ K, B, P, g, s, phi)
        assert np.linalg.eigvalsh(H + H.T).max() < 0
    print(f"\nTheorem 2: vertex LMI max λ = {worst['lmi']:.3g} (decay {cert.lmi_decay:.3g}), "
          f"structural max λ = {worst['struct']:.3g} (decay {cert.struct_decay:.3g})")
    assert "CERTIFIED" in str(cert) and "<pre>" in cert._repr_html_()


def test_direct_backend_is_pinned_to_cvxpy(design, hinf_like):
    """The direct Clarabel compilation and the cvxpy path of the one description: the same solutions.

    The two paths give Clarabel the same problem assembled in different orders, so its iterates differ in
    the last digits; what is pinned is the band the back-off allows: P, Γ (linear in P) and the Theorem 2
    margin and X to δ = 1e-3 of their size, and both solutions pass the NumPy re-check.
    """
    d = mrac.design_mrac(hinf_like, backend="cvxpy")
    delta = 1e-3
    check = d.certificate.check()
    assert check.passed and "vertex-LMI" in check.parts[-1].what
    np.testing.assert_allclose(design.P, d.P, rtol=0, atol=delta * np.abs(d.P).max())
    np.testing.assert_allclose(design.gamma_s, d.gamma_s, rtol=delta)
    assert design.certificate.lmi_margin == pytest.approx(d.certificate.lmi_margin, rel=delta)
    np.testing.assert_allclose(design.certificate.lmi_X, d.certificate.lmi_X, rtol=0,
                               atol=delta * np.abs(d.certificate.lmi_X).max())
    with pytest.raises(ValueError, match="backend"):
        mrac.design_mrac(hinf_like, backend="nope")


def test_batched_checks_equal_the_per_point_computation(design):
    """The grid and Theorem 2 checks (batched eigenvalues) equal a plain loop over the points."""
    cert = design.certificate
    P, K = np.asarray(design.P), np.asarray(design.K)
    loop = []
    for l in cert.l_grid:
        A, B = servo_matrices(P0, l)[:2]
        H = P @ (A + B @ K)
        loop.append(np.linalg.eigvalsh(H + H.T).max())
    np.testing.assert_allclose(cert.P_grid_max_eig, loop, rtol=1e-12, atol=1e-12 * np.abs(loop).max())
    g, s = design.gamma_s, design.sigma
    Xs = cert.struct_X
    worst = -np.inf
    for l, rho in cert.theta_vertices:
        A, B = _manual_servo(P0, l, rho)
        for phi in cert.phi_vertices:
            H = Xs @ _abar_np(A + B @ K, B, P, g, s, phi)
            worst = max(worst, np.linalg.eigvalsh(H + H.T).max())
    assert cert.struct_max_eig == pytest.approx(worst, rel=1e-10)


def test_check_fails_for_perturbed_P(design):
    assert design.check().passed  # passes as designed
    P = np.asarray(design.P)
    bad = P.copy()
    bad[2, 4] = bad[4, 2] = P[2, 4] + 0.5 * np.sqrt(P[2, 2] * P[4, 4])
    check = design.check(P=bad)
    failed = [part for part in check.parts if not part.passed]
    assert not check.passed and check.worst == failed[0].worst and "FAILED" in check.summary
    # eq. (23) fails, and the check says at which vertex and at which grid length
    vertex, grid = (part for part in check.parts if "eq. (23)" in part.what)
    assert not vertex.passed and vertex.worst >= 0 and set(vertex.where) == {"l", "1/l"}
    assert not grid.passed and grid.worst >= 0 and grid.where["l"] in design.certificate.l_grid
    not_pd = design.check(P=P - 2 * np.eye(5) * np.linalg.eigvalsh(P).min())
    assert not not_pd.passed and not not_pd.parts[0].passed and not_pd.parts[0].worst < 0
    with pytest.raises(ValueError, match="symmetric"):
        design.check(P=P + 1e-3 * np.triu(np.ones((5, 5)), 1))
    X = np.array(design.certificate.lmi_X)
    X[0, 5] = X[5, 0] = X[0, 5] + 0.2 * np.sqrt(X[0, 0] * X[5, 5])
    check = design.check(X=X)
    assert not check.passed and not check.parts[-1].passed and "vertex-LMI" in check.parts[-1].what
    assert check.certificate.lmi_max_eig == check.worst >= 0


def test_sigma_zero_only_semidefinite(hinf_like):
    d = mrac.design_mrac(hinf_like, sigma=0.0)
    c = d.certificate
    assert not c.strict and not c.check().passed and c.lmi_X is None and "σ = 0" in c.lmi_status
    assert abs(c.struct_max_eig) <= c.tol
    assert "SEMIdefinite" in c.summary()


def test_paper_polytope(hinf_like):
    d = mrac.design_mrac(SimpleNamespace(**{**vars(hinf_like), "polytope": "paper"}), theorem2_lmi=False)
    assert len(d.certificate.theta_vertices) == 2 and "NOT a proof" in d.certificate.summary()


def test_design_errors(hinf_like):
    with pytest.raises(ValueError, match="positive definite"):
        mrac.design_mrac(hinf_like, Gamma=[1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="diagonal"):
        mrac.design_mrac(hinf_like, Gamma=np.ones((3, 3)))
    with pytest.raises(ValueError, match="sigma"):
        mrac.design_mrac(hinf_like, sigma=-0.01)
    with pytest.raises(ValueError, match=r"shape \(1, 5\)"):
        mrac.design_mrac(SimpleNamespace(**{**vars(hinf_like), "K": np.ones((1, 4))}))
    with pytest.raises(TypeError, match="l_range"):
        mrac.design_mrac(SimpleNamespace(K=hinf_like.K, crane=P0, polytope="affine"))
    bad = np.asarray(hinf_like.K).copy()
    bad[0, 4] = -bad[0, 4]  # positive feedback of the integrator: unstable at the vertices
    with pytest.raises(LMIInfeasibleError, match=r"not Hurwitz at the vertex \(l, 1/l\)") as info:
        mrac.design_mrac(SimpleNamespace(**{**vars(hinf_like), "K": bad}))
    assert info.value.vertex is not None
    # every vertex Hurwitz but no common P: LQR at l = 0.4 on the affine box
    A, B, _, _ = servo_matrices(P0, 0.4)
    K4 = -ct.lqr(A, B, np.diag([10.0, 10.0, 1.0, 1.0, 100.0]), 1.0)[0]
    with pytest.raises(LMIInfeasibleError, match="no common P"):
        mrac.design_mrac(SimpleNamespace(**{**vars(hinf_like), "K": K4}))


def test_default_gains_documented(design):
    assert design.sigma == mrac.DEFAULT_SIGMA and design.adaptation_time == mrac.DEFAULT_ADAPTATION_TIME
    assert np.all(design.gamma_s > 0) and design.W_max > np.linalg.norm(design.ideal_weights())
    assert design.phi_bounds == mrac.PhiBounds(0.5, 2.0)


# --- closed loop against the theory ---------------------------------------------
L0 = 0.4


def _closed_loop(d, law, W, f_cv, d0=0.0):
    A_s, B_s, _, _ = servo_matrices(P0, L0)
    K = np.asarray(d.K)[0]

    def upd(t, x, u, params):
        ph = eq.basis_functions(f_cv, P0.k_tj, x[4], x[2])
        v = u[0] + W[0] * ph[0] + W[1] * ph[1] + W[2] * ph[2] + d0
        dx = A_s @ x + B_s[:, 0] * v
        dx[4] += u[1]
        return dx

    names = [f"x_s[{i}]" for i in range(5)]
    plant = ct.nlsys(upd, None, inputs=["u", "r"], states=names, outputs=names, name="plant")
    ctrl = ct.nlsys(None, lambda t, x, u, params: np.array([K @ u[:5] - u[5]]),
                    inputs=names + ["u_ad"], outputs=["u"], name="ctrl")
    lsrc = ct.nlsys(None, lambda t, x, u, params: np.array([L0]), inputs=0, outputs=["l"], name="rope")
    return ct.interconnect(
        [plant, ctrl, blocks.reference_model(d), blocks.adaptive_law(d, law), lsrc], inplist=["r"], inputs=["r"],
        outlist=names + [f"x_r[{i}]" for i in range(5)] + [f"W_hat[{i}]" for i in range(3)],
    )


def _run(cl, T, r):
    res = ct.input_output_response(cl, T, r, solve_ivp_method="LSODA",
                                   solve_ivp_kwargs={"rtol": 1e-7, "atol": 1e-9})
    return res.outputs


def test_convergence_sigma_zero_persistent_excitation(hinf_like):
    # smooth basis (f_cv small): φ3 = -ξ' is the excited regressor; W* = [0, 0, 2.2]
    f_cv = 1e-3
    d = mrac.design_mrac(hinf_like, sigma=0.0, f_cv=f_cv, Gamma=[1.0, 1.0, 50.0], theorem2_lmi=False)
    W = np.array([0.0, 0.0, 2.2])
    T = np.linspace(0.0, 30.0, 3001)
    r = 0.4 * np.sin(1.1 * T) + 0.3 * np.sin(2.3 * T) + 0.3 * np.sin(0.5 * T)
    y = _run(_closed_loop(d, "sigma", W, f_cv), T, r)
    e = y[5:10] - y[:5]
    e_early, e_late = np.abs(e[:, T < 5]).max(), np.abs(e[:, T > 25]).max()
    print(f"\nconvergence: max|e_t| {e_early:.3g} (t<5) -> {e_late:.3g} (t>25); W_hat(30) = {y[10:, -1]}")
    assert e_late < 1e-5 * max(e_early, 1e-3) / 1e-3 and e_late < 1e-6
    np.testing.assert_allclose(y[10:, -1], W, atol=1e-3)


@pytest.mark.slow
def test_sigma_modification_prevents_drift(hinf_like):
    # no excitation (r = 0) and a bounded disturbance d0 that no W^T φ represents:
    # the integrator holds x_e ≠ 0, φ1 s has a sign, and with σ = 0 Ŵ_1 drifts without bound
    T = np.linspace(0.0, 60.0, 1201)
    r = np.zeros_like(T)
    norms = {}
    for key, law, sigma in (("sigma=0", "sigma", 0.0), ("sigma=0.05", "sigma", 0.05), ("emod", "emod", 0.05),
                            ("projection", "projection", 0.05)):
        d = mrac.design_mrac(hinf_like, sigma=sigma, theorem2_lmi=False)
        y = _run(_closed_loop(d, law, np.zeros(3), d.f_cv, d0=0.3), T, r)
        norms[key] = np.linalg.norm(y[10:], axis=0)
        if law == "projection":
            assert norms[key].max() <= d.W_max * (1 + d.proj_eps)
            assert norms[key].max() <= d.W_max * (1 + 1e-6)
    q = [np.searchsorted(T, t) for t in (15, 30, 45, 60 - 1e-9)]
    print("\n||W_hat|| at t = 15, 30, 45, 60 s:")
    for key, n in norms.items():
        print(f"  {key:11s}", " ".join(f"{n[i]:8.3f}" for i in q))
    n0, ns, ne = norms["sigma=0"], norms["sigma=0.05"], norms["emod"]
    assert np.all(np.diff(n0[q]) > 0.05 * n0[q][:-1])  # σ = 0 keeps growing
    assert n0[-1] > 2 * ns[-1] and n0[-1] > 50 * ne[-1]
    half = T >= 30
    assert ns[half].max() <= 1.3 * ns[~half].max()  # σ > 0 stays bounded
    assert ne[half].max() <= 2.0 * ne[~half].max() and ne.max() < 5.0


def test_with_hinf_design():
    from crane_control.hinf import design_hinf

    h = design_hinf()
    d = mrac.design_mrac(h)
    assert d.certificate.check().passed
    np.testing.assert_allclose(d.K, np.asarray(h.K).reshape(1, 5))


def test_theorem2_symmetry_reduction_keeps_the_margin(design):
    """The vertex LMI solved on half the Φ vertices with X̂ block diagonal (φ ↔ -φ) has the full problem's margin.

    Reference: the full problem (X̂ a free 8x8 matrix, all 32 θ x Φ vertices) written here with cvxpy.
    """
    import cvxpy as cp

    cert = design.certificate
    P, g = np.asarray(design.P), design.gamma_s
    w, V = np.linalg.eigh(P)
    T = np.block([[V @ np.diag(np.sqrt(w)) @ V.T, np.zeros((5, 3))], [np.zeros((3, 5)), np.diag(1 / np.sqrt(g))]])
    Tinv = np.linalg.inv(T)
    X = cp.Variable((8, 8), symmetric=True)
    m = cp.Variable()
    cons = [X >> np.eye(8), X << 2.0 * np.eye(8)]
    K = np.asarray(design.K)
    for l, rho in cert.theta_vertices:
        A, B = _manual_servo(P0, l, rho)
        for phi in design.phi_bounds.vertices():
            Ah = T @ _abar_np(A + B @ K, B, P, g, design.sigma, phi) @ Tinv
            cons.append((X @ Ah + Ah.T @ X + (X @ Ah + Ah.T @ X).T) / 2 + m * np.eye(8) << 0)
    cp.Problem(cp.Maximize(m), cons).solve(solver="CLARABEL", tol_gap_abs=1e-6, tol_gap_rel=1e-6, tol_feas=1e-6)
    # the design's margin is the reduced problem's optimum backed off by δ = 1e-3: it lies in
    # [(1 - δ) m*, m*] to the gap tolerances (this gain needs the looser second attempt, 1e-6)
    m_star = float(m.value)
    assert (1 - 1e-3) * m_star - 2e-6 <= cert.lmi_margin <= m_star + 2e-6
    # the reduced solution is blkdiag(X̂1, diagonal) in the scaled coordinates, as the symmetry allows
    Xh = Tinv @ cert.lmi_X @ Tinv
    np.testing.assert_allclose(Xh[:5, 5:], 0.0, atol=1e-9 * np.abs(Xh).max())
    np.testing.assert_array_equal(Xh[5:, 5:][~np.eye(3, dtype=bool)] == 0.0, np.abs(Xh[5:, 5:][~np.eye(3, dtype=bool)])
                                  <= 1e-9 * np.abs(Xh).max())


def test_default_gamma_is_the_documented_rule(design):
    """Γ = diag(1 / (τ_ad g0 c_j²)), g0 = B_sᵀ P (-A_rm)⁻¹ B_s at the mid rope length, c = (x_e/10, 1, v/4)."""
    lo, hi = design.l_range
    A, B = servo_matrices(P0, 0.5 * (lo + hi))[:2]
    A_rm = A + B @ design.K
    g0 = (B.T @ design.P @ np.linalg.inv(-A_rm) @ B).item()
    c = np.array([design.phi_bounds.x_e_max / 10, 1.0, design.phi_bounds.v_max / 4])
    np.testing.assert_allclose(design.gamma_s, 1.0 / (mrac.DEFAULT_ADAPTATION_TIME * g0 * c**2), rtol=1e-12)
    np.testing.assert_array_equal(
        design.gamma_s, mrac.default_adaptive_gain(A_rm, B, design.P, design.phi_bounds, design.adaptation_time))
    with pytest.raises(ValueError, match="adaptation_time"):
        mrac.default_adaptive_gain(A_rm, B, design.P, design.phi_bounds, 0.0)
    with pytest.raises(LMIError, match="scheduled MRAC: DC gain .* cannot size Gamma"):
        mrac.default_adaptive_gain(A_rm, B, -design.P, design.phi_bounds, 0.01, "scheduled MRAC")
