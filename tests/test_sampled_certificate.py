"""The sampled-data certificate against an independent discretisation of the frozen loops."""

from __future__ import annotations

import dataclasses

import control as ct
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as sig

import crane_control as cc
from crane_control.sampled_certificate import (
    RATIONAL_BASIS,
    SampledCertificate,
    _arc_vertices,
    certify_sampled,
    expm_stack,
    max_certified_period,
    sampled_loop_matrix,
)


@pytest.fixture(scope="module")
def design():
    return cc.design_hinf(grid=False)


@pytest.fixture(scope="module")
def certified(design):
    return certify_sampled(design, 0.01)


def independent_loop(design, l: float, Ts: float) -> np.ndarray:
    """A_d(l) from scipy's ZOH of servo_ss and the controller's integrator line, x_e += Ts (r - tracked position)."""
    servo = cc.servo_ss(design.crane, l)
    Phi, Gam, *_ = sig.cont2discrete((servo.A, servo.B[:, :1], servo.C, np.zeros((servo.C.shape[0], 1))), Ts,
                                     method="zoh")
    A = np.zeros((5, 5))
    A[:4, :4] = Phi[:4, :4]  # the plant does not see x_e: its ZOH block is the plant's
    # the tracked position, linearised: the load's x_p = xi - l gamma (the paper), or the trolley's xi
    swing = l if getattr(design, "tracked", "load") == "load" else 0.0
    A[4, :4] = Ts * np.array([-1.0, swing, 0.0, 0.0])
    A[4, 4] = 1.0
    K = design.K(l) if callable(design.K) else design.K
    return A + np.vstack([Gam[:4, :1], [[0.0]]]) @ np.asarray(K).reshape(1, 5)


def frozen_radii(design, Ts: float, ls) -> np.ndarray:
    return np.array([max(abs(np.linalg.eigvals(independent_loop(design, l, Ts)))) for l in ls])


def test_loop_matrix_is_the_zoh_loop_of_servo_ss(design):
    for l in (0.1, 0.33, 0.7):
        A = sampled_loop_matrix(design, l, 0.01)
        np.testing.assert_allclose(A, independent_loop(design, l, 0.01), rtol=1e-12, atol=1e-13)
    # the plant block is python-control's c2d too
    sysd = ct.c2d(ct.ss(*cc.trolley_matrices(design.crane, 0.4)[:2], np.eye(4), 0), 0.01, "zoh")
    np.testing.assert_allclose(sampled_loop_matrix(design, 0.4, 0.01)[:4, :4] - sysd.B @ design.K[:, :4],
                               sysd.A, atol=1e-12)


@pytest.mark.parametrize("kind", ["hinf", "lpv"])
def test_loop_matrix_follows_the_tracked_position(kind):
    if kind == "hinf":
        trolley = cc.design_hinf(grid=False, tracked="trolley")
    else:
        trolley = cc.design_lpv(decay=None, reference_weight=0.0, certify=False, tracked="trolley")
    assert trolley.tracked == "trolley"
    for l in (0.1, 0.45, 0.7):
        A = sampled_loop_matrix(trolley, l, 0.02)
        np.testing.assert_allclose(A, independent_loop(trolley, l, 0.02), rtol=1e-12, atol=1e-13)
        # the integrator row is x_e += Ts (r - xi): no swing term, whatever the rope length
        np.testing.assert_array_equal(A[4], [-0.02, 0.0, 0.0, 0.0, 1.0])
    if kind == "lpv":
        return
    # the certificate proves that loop: its A_d, its frozen radii
    check = certify_sampled(trolley, 0.01, n_lmi=12, check=120)
    assert check.passed and check.certificate.tracked == "trolley"
    np.testing.assert_allclose(check.certificate.A_d(0.3), independent_loop(trolley, 0.3, 0.01), rtol=1e-12,
                               atol=1e-13)
    ls = check.parts[0].grid
    radii = np.array([max(abs(np.linalg.eigvals(independent_loop(trolley, l, 0.01)))) for l in ls])
    np.testing.assert_allclose(check.parts[0].values, radii, rtol=1e-10)


def test_expm_stack_matches_scipy():
    rng = np.random.default_rng(0)
    M = rng.normal(size=(20, 5, 5)) * np.logspace(-3, 1.5, 20)[:, None, None]
    np.testing.assert_allclose(expm_stack(M), sla.expm(M), rtol=1e-11, atol=1e-12)


def test_a_passing_certificate_has_every_frozen_loop_stable(design, certified):
    assert certified.passed
    cert = certified.certificate
    assert isinstance(cert, SampledCertificate) and cert.Ts == 0.01 and cert.rate_bound == 0.42
    ls = np.linspace(*cert.l_range, 300)
    assert np.all(frozen_radii(design, cert.Ts, ls) < 1.0)
    # the Lyapunov function decreases along a random rate-bounded trajectory (a direct simulation)
    rng = np.random.default_rng(1)
    x, l = rng.normal(size=5), 0.4
    V = [x @ cert.P(l) @ x]
    for _ in range(200):
        x = independent_loop(design, l, cert.Ts) @ x
        l = float(np.clip(l + rng.uniform(-1, 1) * cert.step_bound, *cert.l_range))
        V.append(x @ cert.P(l) @ x)
    assert np.all(np.diff(V) < 0)


def test_a_frozen_unstable_period_fails_without_error(design):
    Ts = 0.08
    radii = frozen_radii(design, Ts, np.linspace(0.1, 0.7, 61))
    assert radii.max() > 1.0  # independent: scipy's ZOH of servo_ss
    check = certify_sampled(design, Ts)
    assert not check.passed and check.certificate is None
    assert check.worst > 1.0 and check.where["l"] == pytest.approx(0.1, abs=0.05)
    assert "Schur" in str(check)


def test_the_numpy_recheck_agrees_with_the_solver(certified):
    again = certified.certificate.check()
    assert again.passed
    np.testing.assert_array_equal(again.parts[2].values, certified.parts[2].values)
    cert = certified.certificate
    # the LMI's decay rate holds at its own grid, evaluated from the physical matrices
    lam = np.exp(-2 * cert.decay * cert.Ts)
    for l in cert.lmi_grid[::5]:
        A = cert.A_d(l)
        for step in (-cert.step_bound, cert.step_bound):
            M = A.T @ cert.P(l + step) @ A - lam * cert.P(l)
            w, V = np.linalg.eigh(cert.P(l))
            T = V @ np.diag(w**-0.5) @ V.T
            assert np.linalg.eigvalsh(T @ M @ T).max() < 1e-9
    assert "SampledCertificate" in cert.summary() and str(cert) == cert.summary()


def test_tampering_with_P_fails_the_check(certified):
    cert = certified.certificate
    assert not dataclasses.replace(cert, P0=-cert.P0, P1=-cert.P1).check(60).passed
    # a P(l) that changes faster with l than the certificate's breaks the rate-bounded inequality
    steep = dataclasses.replace(cert, P1=cert.P1 + 40.0 * cert.P0)
    assert not steep.check(60).passed
    # a certificate moved to a period where it does not hold
    assert not dataclasses.replace(cert, Ts=0.07).check(60).passed


def test_a_constant_P_holds_for_any_rate(design):
    check = certify_sampled(design, 0.01, basis=("1",), rate_bound=0.0, check=100)
    assert check.passed and check.certificate.rate_independent
    fast = dataclasses.replace(check.certificate, rate_bound=50.0).check(100)
    np.testing.assert_allclose(fast.parts[2].values, check.parts[2].values)


def test_bad_input_is_refused(design):
    with pytest.raises(ValueError, match="Ts"):
        certify_sampled(design, 0.0)
    with pytest.raises(ValueError, match="Ts"):
        certify_sampled(design, -1e-3)
    with pytest.raises(ValueError, match="inside the design's rope-length range"):
        certify_sampled(design, 0.01, l_range=(0.05, 0.7))
    with pytest.raises(TypeError, match="ambiguous"):
        certify_sampled(np.asarray(design.K), 0.01)
    with pytest.raises(TypeError, match="HinfDesign, a ServoGain or an LpvDesign"):
        certify_sampled("proposed", 0.01)
    with pytest.raises(ValueError, match="basis"):
        certify_sampled(design, 0.01, basis=("1/l", "1"))
    with pytest.raises(ValueError, match="n_lmi"):
        certify_sampled(design, 0.01, n_lmi=1)


@pytest.mark.slow
def test_max_certified_period_is_certified_and_below_the_frozen_limit(design):
    Ts = max_certified_period(design, rtol=0.05, n_lmi=12, check=150)
    assert certify_sampled(design, Ts, n_lmi=12, check=150).passed
    # independent: the largest period with every frozen ZOH loop Schur stable bounds any certificate
    ls = np.linspace(0.1, 0.7, 61)
    assert frozen_radii(design, Ts, ls).max() < 1.0
    assert frozen_radii(design, 1.1 * Ts, ls).max() > 1.0 or Ts > 0.04


# ---------------------------------------------------------------------------------------------
# the scheduled design and P(l) = Pm1 / l + P0 + l P1
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def scheduled():
    from crane_control.methods import method_setup
    return method_setup(cc.paper_scenario(), "scheduled").hinf


@pytest.fixture(scope="module")
def scheduled_certified(scheduled):
    return certify_sampled(scheduled, 1e-3, basis=RATIONAL_BASIS, n_lmi=16, check=150)


def test_arc_vertices_enclose_the_arc():
    a, b = np.array([0.1, 0.3]), np.array([0.12, 0.7])
    u, v = _arc_vertices(a, b)
    for i in range(2):
        x = np.linspace(a[i], b[i], 50)
        # barycentric coordinates of (1/x, x) in the triangle: all >= 0 (inside), summing to 1
        M = np.vstack([u[i], v[i], np.ones(3)])
        lam = np.linalg.solve(M, np.vstack([1.0 / x, x, np.ones_like(x)]))
        assert np.all(lam >= -1e-12)


@pytest.mark.slow  # the scheduled design and its certificate: about 20 s together
@pytest.mark.xdist_group("scheduled_certified")  # so that one worker makes the certificate, once
def test_the_scheduled_gain_is_certified_at_1ms_by_a_rational_P(scheduled, scheduled_certified):
    check = scheduled_certified
    assert check.passed, str(check)
    cert = check.certificate
    assert cert.basis == RATIONAL_BASIS and cert.rational and np.any(cert.Pm1) and not cert.rate_independent
    # independent: scipy's ZOH of servo_ss with the scheduled K(l), on the check's own lengths
    ls = check.parts[0].grid
    radii = frozen_radii(scheduled, 1e-3, ls)
    np.testing.assert_allclose(check.parts[0].values, radii, rtol=1e-9)
    # the inequality itself, brute force off every grid, from the independent loop and P(l) alone
    rng = np.random.default_rng(3)
    lo, hi = cert.l_range
    for l in rng.uniform(lo, hi, 300):
        A = independent_loop(scheduled, l, cert.Ts)
        w, V = np.linalg.eigh(cert.P(l))
        assert w.min() > 0
        T = V @ np.diag(w**-0.5) @ V.T
        for step in rng.uniform(-1, 1, 3) * cert.step_bound:
            Q = A.T @ cert.P(l + step) @ A - cert.P(l)
            assert np.linalg.eigvalsh(T @ Q @ T).max() < 0
    # V decreases along a random rate-bounded trajectory of the independent loop
    x, l = rng.normal(size=5), 0.35
    V = [x @ cert.P(l) @ x]
    for _ in range(300):
        x = independent_loop(scheduled, l, cert.Ts) @ x
        l = float(np.clip(l + rng.uniform(-1, 1) * cert.step_bound, lo, hi))
        V.append(x @ cert.P(l) @ x)
    assert np.all(np.diff(V) < 0)
    assert "Pm1 / l" in cert.summary()


@pytest.mark.slow  # the scheduled design and its certificate: about 20 s together
@pytest.mark.xdist_group("scheduled_certified")  # so that one worker makes the certificate, once
def test_the_gain_variation_bound_holds(scheduled, scheduled_certified):
    cert = scheduled_certified.certificate
    pts = cert._points(np.linspace(0.1, 0.7, 30))
    ls = pts["l"]
    a, b = ls[:-1], ls[1:]
    h = 0.5 * (b - a)
    bound = cert._gain_variation(a, b, h, pts)
    state, su = cert._units()
    for i in range(0, ls.size - 1, 4):
        w, V = np.linalg.eigh(cert.P(a[i]))
        T = V @ np.diag(w**-0.5) @ V.T
        Ka = scheduled.K(a[i])
        # the quantity bounded: ||(K(l) - K(l_j)) T_j|| / s_u on the half-cell, sampled
        true = max(np.linalg.norm((scheduled.K(l) - Ka) @ T) / su for l in np.linspace(a[i], a[i] + h[i], 20))
        assert true <= bound[i, 0] and bound[i, 0] < 5 * true + 1e-12   # sound, and not loose by a product of norms


@pytest.mark.slow  # the scheduled design and its certificate: about 20 s together
@pytest.mark.xdist_group("scheduled_certified")  # so that one worker makes the certificate, once
def test_the_rational_certificate_fails_where_it_must(scheduled, scheduled_certified):
    cert = scheduled_certified.certificate
    assert not dataclasses.replace(cert, Pm1=-cert.Pm1, P0=-cert.P0, P1=-cert.P1).check(60).passed
    # a 1/l term three times P0 at l_min: P(l) changes too fast for the rate-bounded inequality
    assert not dataclasses.replace(cert, Pm1=cert.Pm1 + 0.3 * cert.P0).check(60, refine=2).passed
    # past the frozen limit (26.8 ms): scipy's ZOH loops are not all Schur stable, and no certificate exists
    Ts = 0.03
    assert frozen_radii(scheduled, Ts, np.linspace(0.1, 0.7, 61)).max() > 1.0
    failed = certify_sampled(scheduled, Ts, basis=RATIONAL_BASIS, check=100)
    assert not failed.passed and failed.certificate is None
    with pytest.raises(ValueError, match="quarter of l_min"):
        dataclasses.replace(cert, rate_bound=30.0).check(60)


def test_an_affine_P_for_the_scheduled_gain_says_which_form_fits(scheduled):
    with pytest.raises(cc.LMIInfeasibleError, match="1/l"):
        certify_sampled(scheduled, 1e-3, n_lmi=12, check=60)
