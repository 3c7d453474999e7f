"""Tests of the rate-bounded, rope-length-dependent certificates and the scheduled design (lpv.py).

Each result is checked against something computed another way: dense-grid
eigenvalues of the printed inequality, python-control's frozen-l H∞ and H2
norms, an independent common-P LMI on a grid and on the affine box, the H2
Riccati solution, finite differences.
"""

from __future__ import annotations

import dataclasses

import control as ct
import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg as sla

from crane_control.blocks import BasisMatrix, ScheduledGain, hinf_gain, scheduled_gain
from crane_control.gains import ServoGain
from crane_control.hinf import design_hinf
from crane_control.hybrid import simulate_hybrid
from crane_control.linear import servo_affine_terms, servo_matrices
from crane_control.lmi import LMIError
from crane_control.lpv import (
    LpvDesign,
    certify_lpv,
    default_decay,
    default_rate_bound,
    design_lpv,
)
from crane_control.metrics import metrics
from crane_control.scenario import paper_scenario
from crane_control.simulate import closed_loop

L_RANGE = (0.1, 0.7)


@pytest.fixture(scope="module")
def hinf():
    return design_hinf()


@pytest.fixture(scope="module")
def certified(hinf):
    return certify_lpv(hinf, rate_bound=0.4)


@pytest.fixture(scope="module")
def cert(certified):
    return certified.certificate


@pytest.fixture(scope="module")
def frozen_cert(hinf):
    return certify_lpv(hinf, rate_bound=1e-6).certificate


@pytest.fixture(scope="module")
def constant_cert(hinf):
    return certify_lpv(hinf, rate_bound=0.4, basis=("1",)).certificate


@pytest.fixture(scope="module")
def scheduled():
    return design_lpv()


def frozen_hinf_norm(crane, K_of_l, Cz, Dz, l):
    A_s, B_s, B_ef, _ = servo_matrices(crane, l)
    K = K_of_l(l)
    sys = ct.ss(A_s + B_s @ K, B_ef, Cz + Dz @ K, np.zeros((Cz.shape[0], 1)))
    return float(ct.linfnorm(sys)[0])


# ---------------------------------------------------------------------------------------------
# the affine model
# ---------------------------------------------------------------------------------------------


def test_affine_model_equals_servo_matrices_at_other_lengths(crane, rng):
    model = servo_affine_terms(crane)
    for l in rng.uniform(0.05, 3.0, 7):
        A_s, B_s, B_ef, _ = servo_matrices(crane, l)
        A, B, E = model.matrices(l, 1.0 / l)
        np.testing.assert_allclose(A, A_s, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(B, B_s, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(E, B_ef, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(model.B_ef(2.0) * crane.k_tj, model.B(2.0), rtol=1e-12)  # matched friction


# ---------------------------------------------------------------------------------------------
# certify_lpv on the default constant gain
# ---------------------------------------------------------------------------------------------


def test_default_gain_rate_bounded_certificate(certified, cert, hinf):
    # certify_lpv returns its NumPy re-check (400 lengths x both rate extremes); the evidence is .certificate
    assert certified.passed and certified.grid.shape == (800, 2) and certified.certificate is cert
    assert certified.worst < 0 and set(certified.where) == {"l", "l_dot"}
    assert abs(certified.where["l_dot"]) == cert.rate_bound
    assert cert.gamma <= 7.6
    assert cert.rate_bound == 0.4 and cert.l_range == L_RANGE and cert.basis == ("1/l", "1", "l")
    np.testing.assert_allclose(cert.K(0.3), hinf.K)
    assert cert.Cz.shape == (4, 5) and cert.Dz.shape == (4, 1)


def test_certificate_passes_a_denser_grid_and_interior_rates(cert, rng):
    assert cert.check(n=1500).passed
    # The matrix is affine in l_dot: every rate between the extremes, and lengths off the grid, hold too.
    for l in rng.uniform(*L_RANGE, 40):
        for ld in rng.uniform(-cert.rate_bound, cert.rate_bound, 3):
            assert np.linalg.eigvalsh(cert.matrix(l, ld)).max() < 0
        assert np.linalg.eigvalsh(cert.P(l)).min() > 0


def test_certificate_matrix_is_the_printed_inequality(cert, crane):
    l, ld = 0.37, -0.21
    A_s, B_s, B_ef, _ = servo_matrices(crane, l)
    K = cert.K(l)
    Acl, Ccl, P = A_s + B_s @ K, cert.Cz + cert.Dz @ K, cert.P(l)
    M = np.block([[Acl.T @ P + P @ Acl + ld * cert.dP(l) + Ccl.T @ Ccl, P @ B_ef],
                  [B_ef.T @ P, -cert.gamma**2 * np.eye(1)]])
    np.testing.assert_allclose(cert.matrix(l, ld), M, rtol=1e-12, atol=1e-9 * np.abs(M).max())


def test_dP_is_the_derivative_of_P(cert, scheduled):
    for c in (cert, scheduled.certificate):
        for l in (0.12, 0.4, 0.66):
            h = 1e-6
            fd = (c.P(l + h) - c.P(l - h)) / (2 * h)
            np.testing.assert_allclose(c.dP(l), fd, rtol=1e-5, atol=1e-6 * np.abs(c.P(l)).max())


def test_a_smaller_gamma_fails_the_check(cert):
    # the re-check can fail: the same P with 0.9 gamma is rejected somewhere on the grid
    assert not dataclasses.replace(cert, gamma=0.9 * cert.gamma).check(400).passed


def test_vanishing_rate_approaches_the_frozen_grid_worst_norm(frozen_cert, cert, hinf, crane):
    ls = np.linspace(*L_RANGE, 301)
    worst = max(frozen_hinf_norm(crane, lambda l: hinf.K, hinf.Cz, hinf.Dz, l) for l in ls)
    # a proof for every frozen l cannot be below the worst frozen norm, and is tight
    assert worst * (1 - 1e-6) <= frozen_cert.gamma <= worst * 1.005
    assert frozen_cert.check(800).passed
    assert frozen_cert.gamma < cert.gamma  # the rate costs something


def _common_p_gamma(crane, K, Cz, Dz, ls=None, thetas=None):
    """Independent common-P bounded-real LMI on explicit systems (a grid or the (l, 1/l) box)."""
    systems = []
    if ls is not None:
        systems = [servo_matrices(crane, l)[:3] for l in ls]
    else:
        model = servo_affine_terms(crane)
        for t1, t2 in thetas:
            systems.append(model.matrices(t1, t2))
    S = np.diag([0.26, 1.0, 1.6, 6.1, 0.043])  # units, so that the LMI is well conditioned
    Pt = cp.Variable((5, 5), symmetric=True)
    g2 = cp.Variable(nonneg=True)
    cons = [Pt >> 1e-9 * np.eye(5)]
    Ccl = (Cz + Dz @ K) @ S
    for A, B, E in systems:
        Acl = np.linalg.solve(S, (A + B @ K) @ S)
        Et = np.linalg.solve(S, E)
        blk = cp.bmat([[Acl.T @ Pt + Pt @ Acl + Ccl.T @ Ccl, Pt @ Et], [Et.T @ Pt, -g2 * np.eye(1)]])
        cons.append((blk + blk.T) / 2 << -1e-9 * np.eye(6))
    cp.Problem(cp.Minimize(g2), cons).solve(solver="CLARABEL")
    return float(np.sqrt(g2.value))


def test_constant_basis_is_the_common_quadratic_certificate(constant_cert, hinf, crane):
    lo, hi = L_RANGE
    on_grid = _common_p_gamma(crane, hinf.K, hinf.Cz, hinf.Dz, ls=np.linspace(lo, hi, 40))
    on_box = _common_p_gamma(crane, hinf.K, hinf.Cz, hinf.Dz,
                             thetas=[(lo, 1 / hi), (lo, 1 / lo), (hi, 1 / hi), (hi, 1 / lo)])
    # grid (a relaxation) <= exact in l <= the affine box (which contains the curve (l, 1/l))
    assert on_grid * (1 - 1e-3) <= constant_cert.gamma <= on_box * (1 + 1e-3)
    assert constant_cert.gamma <= on_grid * 1.01
    np.testing.assert_allclose(constant_cert.dP(0.3), 0.0)
    np.testing.assert_allclose(constant_cert.P(0.1), constant_cert.P(0.7))


def test_constant_basis_does_not_depend_on_the_rate(constant_cert, hinf):
    fast = certify_lpv(hinf, rate_bound=50.0, basis=("1",)).certificate
    np.testing.assert_allclose(fast.gamma, constant_cert.gamma, rtol=1e-3)
    # and a rope-dependent P can only do better than the constant one at any rate
    assert certify_lpv(hinf, rate_bound=50.0).certificate.gamma <= constant_cert.gamma * (1 + 1e-4)


def test_python_control_gain_gives_the_same_certificate(cert, hinf):
    other = certify_lpv(ServoGain.from_python_control(-hinf.K), rate_bound=0.4).certificate
    np.testing.assert_allclose(other.gamma, cert.gamma, rtol=1e-4)


# ---------------------------------------------------------------------------------------------
# design_lpv
# ---------------------------------------------------------------------------------------------


def test_scheduled_design_certificate_rechecks(scheduled, crane):
    c = scheduled.certificate
    assert c.form == "X" and c.rate_bound == scheduled.rate_bound == 0.42
    assert c.check(1200).passed
    ls = np.linspace(*L_RANGE, 101)
    worst = max(frozen_hinf_norm(crane, scheduled.K, c.Cz, c.Dz, l) for l in ls)
    assert worst <= c.gamma * (1 + 1e-6)
    np.testing.assert_allclose(ct.linfnorm(scheduled.closed_loop(0.3))[0],
                               frozen_hinf_norm(crane, scheduled.K, c.Cz, c.Dz, 0.3), rtol=1e-9)
    assert scheduled.gamma == c.gamma


def test_scheduled_design_decay_and_gain_shape(scheduled):
    for l in np.linspace(*L_RANGE, 41):
        K = scheduled.K(l)
        assert K.shape == (1, 5)
        assert np.max(scheduled.poles(l).real) < -scheduled.decay
    assert np.isfinite(scheduled.max_gain_norm())


def test_decay_certificate_rechecks(scheduled):
    check = scheduled.check(800)
    assert check.passed and check.certificate is scheduled and check.grid.shape == (1600, 2)
    # and it can fail: a decay rate well above the slowest frozen pole is refuted
    slowest = min(-np.max(scheduled.poles(l).real) for l in np.linspace(*L_RANGE, 61))
    faster = dataclasses.replace(scheduled, decay=1.05 * slowest)
    refuted = faster.check(200)
    assert not refuted.passed and refuted.worst >= 0 and refuted.where["l"] in refuted.grid[:, 0]
    assert not scheduled.check(200, decay=1.05 * slowest).passed  # the same, asked of the design


def test_frozen_h2_norm_between_riccati_optimum_and_certified_bound(scheduled):
    for l in (0.1, 0.27, 0.5, 0.7):
        A, B, Bw, Cz, Dz = scheduled.h2_plant(l)
        K = scheduled.K(l)
        Acl, Ccl = A + B @ K, Cz + Dz @ K
        h2 = float(np.sqrt(np.trace(Ccl @ ct.lyap(Acl, Bw @ Bw.T) @ Ccl.T)))
        P = sla.solve_continuous_are(A, B, Cz.T @ Cz, Dz.T @ Dz)  # Cz rows are orthogonal to Dz
        h2_opt = float(np.sqrt(np.trace(Bw.T @ P @ Bw)))
        assert h2_opt * (1 - 1e-9) <= h2 <= scheduled.h2_bound * (1 + 1e-6)


@pytest.mark.parametrize("basis", [("1",), ("1/l", "1", "l")])
def test_point_design_is_the_h2_riccati_gain(basis):
    l_mid = 0.40005
    # the optimum itself (backoff=None) is the Riccati gain; backed off, the bound is within δ of it
    d = design_lpv(l_range=(0.4, 0.4001), rate_bound=0.0, decay=None, basis=basis, certify=False, backoff=None)
    A, B, Bw, Cz, Dz = d.h2_plant(l_mid)
    P = sla.solve_continuous_are(A, B, Cz.T @ Cz, Dz.T @ Dz)
    K_riccati = -np.linalg.solve(Dz.T @ Dz, B.T @ P)  # u = K x (package convention)
    h2_riccati = np.sqrt(np.trace(Bw.T @ P @ Bw))
    np.testing.assert_allclose(d.K(l_mid), K_riccati, rtol=2e-3, atol=2e-3 * np.abs(K_riccati).max())
    np.testing.assert_allclose(d.h2_bound, h2_riccati, rtol=1e-3)
    b = design_lpv(l_range=(0.4, 0.4001), rate_bound=0.0, decay=None, basis=basis, certify=False)
    np.testing.assert_allclose(b.h2_optimum, h2_riccati, rtol=1e-3)
    assert b.h2_optimum <= b.h2_bound <= (1 + b.backoff) * b.h2_optimum


def test_effort_weight_trades_gain_for_speed():
    soft = design_lpv(effort_weight=3.0, certify=False)
    hard = design_lpv(effort_weight=0.3, certify=False)
    assert soft.max_gain_norm() < hard.max_gain_norm()


def test_gain_bound_is_respected():
    d = design_lpv(k_max=300.0, certify=False)
    assert d.max_gain_norm(400) <= 300.0 * (1 + 1e-6)


# ---------------------------------------------------------------------------------------------
# the block
# ---------------------------------------------------------------------------------------------


def test_scheduled_gain_block_output(scheduled, rng):
    blk = scheduled_gain(scheduled)  # the design's schedule, packed as coefficients
    assert list(blk.input_labels) == [f"x_s[{i}]" for i in range(5)] + ["l"]
    assert list(blk.output_labels) == ["u_rc"]
    for l in (0.15, 0.5):
        x = rng.normal(size=5)
        y = blk.output(0.0, [], np.concatenate([x, [l]]))
        np.testing.assert_allclose(y, scheduled.K(l) @ x, rtol=1e-9)
    x = rng.normal(size=5)
    np.testing.assert_allclose(blk.output(0.0, [], np.concatenate([x, [0.9]])), scheduled.K(0.7) @ x, rtol=1e-9)
    with pytest.raises(ValueError, match="not finite"):
        blk.output(0.0, [], np.concatenate([x, [np.nan]]))
    # it reads no parameters: its own prefix is refused, other blocks' keys are ignored
    u = np.concatenate([x, [0.3]])
    np.testing.assert_allclose(blk.output(0.0, [], u, {"crane_m_p": 2.0, "gain": 1.0}), scheduled.K(0.3) @ x,
                               rtol=1e-9)
    with pytest.raises(KeyError, match="hinf_k"):
        blk.output(0.0, [], u, {"hinf_k": 1.0})


def test_constant_gain_through_the_scheduled_block_is_the_conventional_loop(hinf):
    # the loop assembled with the scheduled block reproduces crane_control.closed_loop (conventional)
    scenario = paper_scenario()
    ref = closed_loop(scenario, method="conventional", friction="smooth", hinf=hinf)
    blocks = [b for b in ref.syslist if b.name != "hinf"]
    assert len(blocks) == len(ref.syslist) - 1
    outputs = list(ref.output_labels)
    constant = ScheduledGain(BasisMatrix.constant(np.eye(5)), BasisMatrix.constant(hinf.K), L_RANGE)
    sched = ct.interconnect(blocks + [scheduled_gain(constant)], inplist=[],
                            outlist=["servo.x_s[4]" if s == "x_e" else s for s in outputs],
                            outputs=outputs, warn_duplicate=False)
    T = np.linspace(0.0, 1.5, 151)
    x0 = np.zeros(ref.nstates)
    x0[ref.find_state("crane_l")] = scenario.rope.value(0.0)[0]
    kw = {"solve_ivp_kwargs": {"rtol": 1e-9, "atol": 1e-11, "max_step": 0.01}}
    a = ct.input_output_response(ref, T, 0.0, x0, **kw)
    b = ct.input_output_response(sched, T, 0.0, x0, **kw)
    scale = np.abs(a.outputs).max(axis=1, keepdims=True) + 1e-300
    np.testing.assert_allclose(b.outputs / scale, a.outputs / scale, rtol=0, atol=1e-7)
    assert np.abs(a.outputs[ref.find_output("x_p")]).max() > 1e-3  # it moved
    assert ref.state_labels == sched.state_labels


def _with_gain_block(loop, block):
    """The closed loop of ``crane_control.closed_loop`` with its gain block replaced."""
    outputs = list(loop.output_labels)
    blocks = [b for b in loop.syslist if b.name != "hinf"] + [block]
    return ct.interconnect(blocks, inplist=[], outlist=["servo.x_s[4]" if s == "x_e" else s for s in outputs],
                           outputs=outputs, warn_duplicate=False)


@pytest.mark.slow
def test_paper_scenario_with_the_scheduled_gain_alone(scheduled, hinf):
    # exact stick-slip friction, no MRAC: the scheduled gain settles where the constant one does not
    scenario = paper_scenario()
    loop = closed_loop(scenario, method="conventional", friction="exact", hinf=hinf)
    x0 = np.zeros(loop.nstates)
    x0[loop.find_state("crane_l")] = scenario.rope.value(0.0)[0]
    out = {}
    for name, block in (("scheduled", scheduled_gain(scheduled)), ("constant", hinf_gain(hinf))):
        resp = simulate_hybrid(_with_gain_block(loop, block), scenario.timepts, None, x0, method=scenario.method,
                               rtol=scenario.rtol, atol=scenario.atol, max_step=scenario.max_step)
        out[name] = metrics(resp, scenario)
        assert resp.success, resp.message
        l_dot = resp.outputs["l_dot"]
        out[name]["peak_l_dot"] = float(np.max(np.abs(l_dot)))
    s, c = out["scheduled"], out["constant"]
    assert s["settling_time"] < 3.0 < c["settling_time"]
    assert s["final_error"] < 1e-3 * scenario.r_final
    assert s["peak_current"] < 3.0
    assert s["residual_swing"] < 0.1 * c["residual_swing"]
    # the scenario's hoisting rate is the certificate's bound (to the hoist servo's tracking error)
    assert s["peak_l_dot"] <= scheduled.rate_bound * 1.01


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------


def test_bad_input_is_refused(hinf):
    with pytest.raises(TypeError, match="ambiguous"):
        certify_lpv(np.asarray(hinf.K))
    with pytest.raises(ValueError, match="basis"):
        certify_lpv(hinf, basis=("l^3",))
    with pytest.raises(ValueError, match="rate_bound"):
        certify_lpv(hinf, rate_bound=-0.1)
    with pytest.raises(ValueError, match="l_range"):
        design_lpv(l_range=(0.7, 0.1))
    with pytest.raises(ValueError, match="effort_weight"):
        design_lpv(effort_weight=0.0)
    with pytest.raises(TypeError, match="crane"):
        design_lpv(crane={"m_p": 1.0})


def test_unstable_gain_cannot_be_certified(hinf):
    with pytest.raises(LMIError):
        certify_lpv(ServoGain(-hinf.K), rate_bound=0.4)


def test_lpv_design_type(scheduled):
    assert isinstance(scheduled, LpvDesign)
    assert "LpvDesign" in scheduled.summary() and "gamma" in str(scheduled.certificate)


def test_the_default_rate_bound_is_the_paper_profiles_peak_with_the_margin():
    from crane_control.lpv import RATE_BOUND_MARGIN
    from crane_control.references import RopeProfile

    rope = RopeProfile()  # the paper scenario's hoisting: its peak rate is 2 |l_end - l_start| / duration
    T = np.linspace(rope.t_start, rope.t_start + rope.duration, 20001)
    peak = max(abs(rope.value(t)[1]) for t in T)
    assert peak == pytest.approx(2 * abs(rope.l_end - rope.l_start) / rope.duration, rel=1e-9)
    assert default_rate_bound() == pytest.approx((1 + RATE_BOUND_MARGIN) * peak, rel=1e-12)


def test_a_crane_of_tonnes_designs_and_certifies(crane):
    big = crane.scaled(mass=1000, length=10)
    l_range = (1.0, 7.0)
    d = design_lpv(big, l_range)
    assert d.rate_bound == pytest.approx(default_rate_bound(l_range)) == pytest.approx(0.42 * np.sqrt(10))
    assert d.decay == pytest.approx(default_decay(l_range)) == pytest.approx(2.0 / np.sqrt(10))
    assert d.certificate.check(600).passed
    for l in np.linspace(*l_range, 15):
        assert np.max(d.poles(l).real) < -d.decay


# ---------------------------------------------------------------------------------------------
# the direct compilation (default) is pinned to the cvxpy path (the reference)
# ---------------------------------------------------------------------------------------------


def _k_grid(design, n=15):
    return np.array([design.K(l).ravel() for l in np.linspace(*design.l_range, n)])


def test_direct_design_is_pinned_to_cvxpy(scheduled):
    """design_lpv with backend='direct' (the default) returns what the cvxpy reference returns, to solver tolerance."""
    ref = design_lpv(backend="cvxpy")
    assert scheduled.h2_bound == pytest.approx(ref.h2_bound, rel=1e-6)
    assert scheduled.certificate.gamma == pytest.approx(ref.certificate.gamma, rel=1e-6)
    Kd, Kr = _k_grid(scheduled), _k_grid(ref)
    np.testing.assert_allclose(Kd, Kr, rtol=0, atol=1e-5 * np.abs(Kr).max())
    for k, Xr in ref.X_scaled.c.items():
        np.testing.assert_allclose(scheduled.X_scaled.c[k], Xr, rtol=0, atol=1e-5 * np.abs(Xr).max())
    with pytest.raises(ValueError, match="backend"):
        design_lpv(backend="nope", certify=False)


@pytest.mark.parametrize("basis", [("1",), ("1/l", "1", "l")])
def test_direct_certificate_is_pinned_to_cvxpy(hinf, basis):
    """certify_lpv of a constant gain: the direct and the cvxpy paths give the same γ (P(l) is not unique at it)."""
    a = certify_lpv(hinf, rate_bound=0.4, basis=basis, backend="direct").certificate
    b = certify_lpv(hinf, rate_bound=0.4, basis=basis, backend="cvxpy").certificate
    # the optimum is a value of the problem, the same on both paths to the solver's gap; the certificate
    # kept is an interior point backed off by δ, so each γ is pinned to [γ*, (1 + δ) γ*]
    assert a.gamma_optimum == pytest.approx(b.gamma_optimum, rel=1e-6)
    for c in (a, b):
        assert c.gamma_optimum * (1 - 1e-6) <= c.gamma <= (1 + c.backoff) * c.gamma_optimum
    assert a.check(400).passed and b.check(400).passed


def test_direct_gain_bounded_design_is_pinned_to_cvxpy():
    """The gain-bound branch (a nonnegative scalar and a lower bound on it) states the same problem on both paths."""
    a = design_lpv(k_max=800.0, certify=False, backend="direct")
    b = design_lpv(k_max=800.0, certify=False, backend="cvxpy")
    assert a.h2_bound == pytest.approx(b.h2_bound, rel=1e-6)
    np.testing.assert_allclose(_k_grid(a), _k_grid(b), rtol=0, atol=1e-5 * np.abs(_k_grid(b)).max())


# --- the trolley integrator (issue #21) -----------------------------------------------------------


@pytest.fixture(scope="module")
def trolley_lpv():
    return design_lpv(tracked="trolley")


def test_trolley_lpv_design_is_certified(trolley_lpv):
    d = trolley_lpv
    assert d.tracked == "trolley" and d.certificate.tracked == "trolley"
    assert d.check().passed and d.certificate.check().passed
    assert "x_e' = r - xi" in d.summary()


def test_trolley_lpv_frozen_loops_by_hand(trolley_lpv):
    """Frozen loops with the integrator row written by hand: stable at the certified decay, norm <= gamma."""
    d = trolley_lpv
    for l in np.linspace(*L_RANGE, 15):
        A_s, B_s, B_ef, _ = servo_matrices(d.crane, l)  # the paper's model, then its row 5 replaced
        A_s[4] = [-1.0, 0.0, 0.0, 0.0, 0.0]  # x_e' = r - xi
        K = d.K(l)
        A_cl = A_s + B_s @ K
        np.testing.assert_allclose(A_cl, d.A_cl(l), rtol=1e-13, atol=1e-12)
        # V = x' X(l)^-1 x decays at 2 alpha for frozen l, so every pole has Re s <= -alpha
        assert np.linalg.eigvals(A_cl).real.max() <= -d.decay * (1 - 1e-6)
        G = ct.ss(A_cl, B_ef, d.Cz + d.Dz @ K, 0)
        assert ct.linfnorm(G)[0] <= d.certificate.gamma * (1 + 1e-6)  # l_dot = 0 is in the certified set


def test_certify_lpv_follows_the_design_tracked():
    trolley = design_hinf(tracked="trolley", grid=False)
    cert = certify_lpv(trolley, check=40).certificate
    assert cert.tracked == "trolley"
    # the same gain as a bare ServoGain (tracked 'load' unless told) is certified in the load loop
    as_gain = certify_lpv(ServoGain(trolley.K), check=40).certificate
    assert as_gain.tracked == "load" and as_gain.gamma != pytest.approx(cert.gamma, rel=1e-3)
    told = certify_lpv(ServoGain(trolley.K, tracked="trolley"), check=40).certificate
    assert told.tracked == "trolley" and told.gamma == pytest.approx(cert.gamma, rel=1e-2)
    with pytest.raises(ValueError, match="load.*trolley"):
        certify_lpv(trolley, tracked="cart")


def test_design_lpv_rejects_bad_tracked():
    with pytest.raises(ValueError, match="tracked = 'cart' is invalid"):
        design_lpv(tracked="cart")


def test_scheduled_mrac_follows_the_trolley_lpv(trolley_lpv):
    from crane_control.scheduled_mrac import design_scheduled_mrac

    mrac = design_scheduled_mrac(trolley_lpv)
    assert mrac.tracked == "trolley"
    assert mrac.check(100, 10).passed
    with pytest.raises(ValueError, match="does not match the design"):
        design_scheduled_mrac(trolley_lpv, tracked="load")
