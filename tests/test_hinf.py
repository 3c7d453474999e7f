"""Tests of the robust H∞ servo design (Theorem 1) and its certificate."""

from __future__ import annotations

import dataclasses
import math
import warnings

import control as ct
import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from crane_control.hinf import (
    HinfDesign,
    HinfLimits,
    crane_scaling,
    default_weights,
    design_hinf,
    hinf_lmi_state_feedback,
    hinf_riccati_infimum,
    polytope_vertices,
)
from crane_control.linear import servo_matrices, servo_matrices_theta
from crane_control.lmi import LMIInfeasibleError
from crane_control.mrac import design_mrac
from crane_control.parameters import CraneParameters


@pytest.fixture(scope="module")
def design() -> HinfDesign:
    return design_hinf()


@pytest.fixture(scope="module")
def paper_design() -> HinfDesign:
    return design_hinf(polytope="paper")


@pytest.fixture(scope="module")
def runaway() -> HinfDesign:
    # the optimum itself: backed off, the interior point of a set unbounded towards ||K|| -> inf is moderate
    return design_hinf(limits=None, polytope="paper", grid=40, backoff=None)


# -- the affine map -------------------------------------------------------------------------


@pytest.mark.parametrize("l", [0.05, 0.1, 0.37, 0.7, 3.0])
def test_affine_map_equals_servo_matrices_on_curve(l):
    p = CraneParameters().replace(m_p=0.7)
    A, B, Be = servo_matrices_theta(p, l, 1.0 / l)
    A0, B0, Be0, _ = servo_matrices(p, l)
    np.testing.assert_allclose(A, A0, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(B, B0, rtol=1e-14)
    np.testing.assert_allclose(Be, Be0, rtol=1e-14)


def test_affine_map_is_affine_and_box_contains_curve():
    p = CraneParameters()
    verts = polytope_vertices((0.1, 0.7), "affine")
    assert len(verts) == 4 and len(polytope_vertices((0.1, 0.7), "paper")) == 2
    # the midpoint of the map is the map of the midpoint
    a = np.array(verts[0])
    b = np.array(verts[3])
    m = 0.5 * (a + b)
    mid = [0.5 * (x + y) for x, y in zip(servo_matrices_theta(p, *a), servo_matrices_theta(p, *b),
                                         strict=True)]
    for x, y in zip(mid, servo_matrices_theta(p, *m), strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-13, atol=1e-13)
    t1 = [v[0] for v in verts]
    t2 = [v[1] for v in verts]
    for l in np.linspace(0.1, 0.7, 50):
        assert min(t1) <= l <= max(t1) and min(t2) <= 1 / l <= max(t2) * (1 + 1e-15)


# -- Riccati vs LMI ---------------------------------------------------------------------------

TEXTBOOK = dict(
    A=np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, -2.0, -0.5]]),
    B1=np.array([[1.0], [0.0], [0.0]]),  # unmatched: enters the first integrator
    B2=np.array([[0.0], [0.0], [1.0]]),
    C1=np.array([[1.0, 0.0, 0.0], [0.0, 0.3, 0.0], [0.0, 0.0, 0.0]]),
    D12=np.array([[0.0], [0.0], [1.0]]),
)


def test_riccati_textbook_against_closed_loop_norm():
    r = hinf_riccati_infimum(**TEXTBOOK)
    assert r.gamma_low < r.gamma <= r.gamma_low * (1 + 1e-6)
    # independent: the Riccati gain achieves (just about) its gamma, by python-control
    A, B1, B2, C1, D12 = (TEXTBOOK[k] for k in ("A", "B1", "B2", "C1", "D12"))
    cl = ct.ss(A + B2 @ r.K, B1, C1 + D12 @ r.K, 0)
    assert ct.linfnorm(cl)[0] <= r.gamma * (1 + 1e-4)
    assert np.linalg.norm(r.K) < 1e3  # regular problem: finite optimal gain


def test_lmi_equals_riccati_textbook_and_limits_never_below():
    r = hinf_riccati_infimum(**TEXTBOOK)
    t = TEXTBOOK
    lmi = hinf_lmi_state_feedback([(t["A"], t["B2"], t["B1"])], t["C1"], t["D12"])
    assert abs(lmi.gamma - r.gamma) <= 0.01 * r.gamma
    lim = hinf_lmi_state_feedback([(t["A"], t["B2"], t["B1"])], t["C1"], t["D12"],
                                  limits=HinfLimits(decay_rate=1.0, cone_angle=45.0, max_pole_speed=10.0))
    assert lim.gamma >= r.gamma * (1 - 1e-6)
    assert lim.gamma > lmi.gamma


@pytest.mark.parametrize("l", [0.1, 0.4, 0.7])
def test_lmi_equals_riccati_on_the_crane_single_vertex(l):
    p = CraneParameters()
    Cz, Dz = default_weights(p)
    A, B, Be = servo_matrices_theta(p, l, 1 / l)
    r = hinf_riccati_infimum(A, Be, B, Cz, Dz)
    sc = crane_scaling(p, (0.1, 0.7), Cz, Dz)
    lmi = hinf_lmi_state_feedback([(A, B, Be)], Cz, Dz, scaling=sc, margin=1e-9)
    # matched friction: the infimum is ||Dz|| / k_tj (= 0.35888 for the default weights)
    analytic = np.linalg.norm(Dz) / p.k_tj
    assert r.gamma == pytest.approx(analytic, rel=1e-6)
    assert lmi.gamma_optimum == pytest.approx(r.gamma, rel=1e-6)
    assert lmi.gamma_optimum >= r.gamma_low
    # the certificate returned is the optimum's backed off by δ
    assert lmi.gamma_optimum <= lmi.gamma <= (1 + lmi.backoff) * lmi.gamma_optimum
    lim = hinf_lmi_state_feedback([(A, B, Be)], Cz, Dz, scaling=sc, limits=HinfLimits())
    assert lim.gamma >= r.gamma * (1 - 1e-6)


def test_riccati_solution_solves_the_game_riccati_equation():
    from crane_control.riccati import hinf_riccati_solution

    t = TEXTBOOK
    r = hinf_riccati_infimum(**t)
    g = 1.5 * r.gamma
    P, K = hinf_riccati_solution(g, t["A"], t["B1"], t["B2"], t["C1"], t["D12"])
    A, B1, B2, C1, D12 = (t[k] for k in ("A", "B1", "B2", "C1", "D12"))
    R = D12.T @ D12
    F = P @ B2 + C1.T @ D12
    res = A.T @ P + P @ A + C1.T @ C1 - F @ np.linalg.solve(R, F.T) + P @ B1 @ B1.T @ P / g**2
    assert np.abs(res).max() <= 1e-9 * max(1.0, np.abs(P).max())
    assert hinf_riccati_solution(0.99 * r.gamma_low, A, B1, B2, C1, D12) is None


def test_riccati_handles_cross_terms():
    # z = C1 x + D12 u with C1^T D12 != 0 is equivalent to a change of input u = v - R^-1 D12^T C1 x
    t = dict(TEXTBOOK)
    C1 = t["C1"].copy()
    C1[2] = [0.4, 0.0, 0.2]
    r = hinf_riccati_infimum(t["A"], t["B1"], t["B2"], C1, t["D12"])
    cl = ct.ss(t["A"] + t["B2"] @ r.K, t["B1"], C1 + t["D12"] @ r.K, 0)
    assert ct.linfnorm(cl)[0] <= r.gamma * (1 + 1e-4)
    lmi = hinf_lmi_state_feedback([(t["A"], t["B2"], t["B1"])], C1, t["D12"])
    assert abs(lmi.gamma - r.gamma) <= 0.01 * r.gamma


# -- the default design -----------------------------------------------------------------------


def test_default_design_is_certified(design):
    c = design.certificate
    assert design.K.shape == (1, 5) and np.isfinite(design.gamma)
    check = c.check()
    assert check.passed and check.certificate is c and c.x_min_eig > 0
    assert all(v < 0 for v in c.vertex_max_eig)
    assert c.grid_l.size == 200 and check.parts[-1].passed and check.parts[-1].grid is c.grid_l
    assert "EVERY frozen rope length" in c.proves


def test_default_grid_independently(design):
    """python-control norms and poles at lengths off the certificate grid."""
    for l in np.linspace(0.1, 0.7, 23) + 0.0013 * np.sin(np.arange(23)):
        l = float(np.clip(l, 0.1, 0.7))
        A, B, Be, _ = servo_matrices(design.crane, l)
        Acl = A + B @ design.K
        ev = np.linalg.eigvals(Acl)
        assert design.limits.region_contains(ev)
        sys = ct.ss(Acl, Be, design.Cz + design.Dz @ design.K, 0)
        assert ct.system_norm(sys, p="inf") <= design.gamma * (1 + 1e-6)


def test_default_design_is_moderate(design):
    """The documented choice: moderate gain, damped poles, small currents (see design_hinf Notes)."""
    assert np.linalg.norm(design.K) < 50
    assert design.K.ravel() == pytest.approx([-4.686, -6.070, -3.660, -0.9446, 2.510], rel=0.05)
    from crane_control.analysis import frozen_tracking

    for l in (0.2, 0.4, 0.6):
        resp = frozen_tracking(design, l)
        peak = np.max(np.abs(resp.outputs[1]))
        assert 0.05 < peak < 4.0
        assert resp.outputs[0][-1] == pytest.approx(0.6, abs=2e-3)


def test_paper_polytope_grid_pinned(paper_design):
    c = paper_design.certificate
    # pinned for the defaults: the grid stays below the two-vertex bound, by a wide margin
    assert c.check().passed
    assert "ONLY" in c.proves
    assert 0.05 < c.worst_norm / paper_design.gamma < 0.5
    assert paper_design.gamma == pytest.approx(61.1, rel=0.05)
    # the frozen norm is the DC gain w -> x_e, the same for every l: flat on the grid (so where the
    # grid's maximum falls is round-off, not a property of the design)
    assert np.ptp(c.grid_norm) < 1e-9 * c.worst_norm


def test_runaway_without_limits(runaway, design):
    """Matched friction: gamma's infimum ||Dz||/k_tj is approached only with a huge gain."""
    p = runaway.crane
    assert np.linalg.norm(runaway.K) > 1e5
    assert runaway.certificate.check().passed
    # the frozen norms approach ||Dz|| / k_tj, far below the moderate design's
    assert runaway.certificate.worst_norm == pytest.approx(np.linalg.norm(runaway.Dz) / p.k_tj, rel=0.05)
    assert runaway.gamma < design.gamma


# -- certificate checking ---------------------------------------------------------------------


def test_check_reproduces(design):
    check = design.check(grid=False)
    assert check.passed
    c = check.certificate
    np.testing.assert_allclose(c.vertex_max_eig, design.certificate.vertex_max_eig, rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("factor", [1.02, 0.98])
def test_check_fails_for_perturbed_K(design, factor):
    K = design.K.copy()
    K[0, 4] *= factor
    assert not design.check(K=K, grid=False).passed


def test_check_fails_for_perturbed_X(design):
    rng = np.random.default_rng(0)
    E = rng.standard_normal((5, 5))
    X = design.X + 0.02 * np.linalg.norm(design.X) * (E + E.T) / 2
    assert not design.check(X=X, grid=False).passed
    assert not design.check(gamma=0.9 * design.gamma, grid=False).passed


def test_reports(design):
    s = design.summary()
    assert "PASSED" in s and "gamma_inf" in s
    h = design._repr_html_()
    assert "<table>" in h
    bad = design.check(K=1.1 * design.K, grid=False)
    assert "FAILED" in str(bad) and "FAILED" in bad.certificate.summary()


def test_closed_loop_signals(design):
    sys = design.closed_loop(0.4)
    assert sys.input_labels == ["w"]
    assert sys.output_labels == ["z[0]", "z[1]", "z[2]", "z[3]"]
    assert sys.state_labels[0] == "xi"
    np.testing.assert_allclose(np.sort_complex(sys.poles()), np.sort_complex(design.poles(0.4)))


def _printed_lmi_max_eig(d: HinfDesign, equilibrate: bool = False) -> list[float]:
    """Largest eigenvalue of the printed eq. (15) at each vertex, from d.X, d.Y, d.gamma only.

    Independent of the package's helpers: the vertex matrices are written out from eq. (9)-(10).
    ``equilibrate``: of D L D with D = diag(|L_ii|)^-1/2 (congruent: the same sign).
    """
    p = d.crane
    dm = p.m_j - p.m_p
    out = []
    X, Y, g = d.X, d.Y, d.gamma
    for l, rho in d.vertices:
        A = np.zeros((5, 5))
        A[0, 2] = A[1, 3] = 1.0
        A[2, 1] = -p.m_p * p.g / dm
        A[3, 1] = -p.m_j * p.g / dm * rho
        A[4, 0], A[4, 1] = -1.0, l
        B = p.k_tj / dm * np.array([[0.0], [0.0], [1.0], [rho], [0.0]])
        Be = B / p.k_tj
        M = d.Cz @ X + d.Dz @ Y
        nz = M.shape[0]
        H = A @ X + B @ Y
        L = np.block([[H + H.T, Be, M.T], [Be.T, -np.eye(1), np.zeros((1, nz))],
                      [M, np.zeros((nz, 1)), -g**2 * np.eye(nz)]])
        L = (L + L.T) / 2
        if equilibrate:
            dd = 1 / np.sqrt(np.abs(np.diag(L)))
            L = L * dd[:, None] * dd[None, :]
        out.append(float(np.linalg.eigvalsh(L).max()))
    return out


@pytest.mark.parametrize("which", ["design", "paper_design"])
def test_physical_X_Y_gamma_satisfy_printed_lmi_at_every_vertex(which, request):
    d = request.getfixturevalue(which)
    eigs = _printed_lmi_max_eig(d)
    assert all(e < 0 for e in eigs), eigs
    # Y = K X and X > 0 in physical units
    np.testing.assert_allclose(d.Y, d.K @ d.X, rtol=1e-10, atol=1e-14 * np.abs(d.Y).max())
    assert np.linalg.eigvalsh(d.X).min() > 0
    # the certificate reports the same physical numbers
    np.testing.assert_allclose(d.certificate.vertex_max_eig, eigs, rtol=1e-6, atol=1e-12)
    # a slightly smaller gamma violates the printed inequality somewhere (the bound is tight)
    smaller = HinfDesign(**{**d.__dict__, "gamma": d.gamma * (1 - 1e-3)})
    assert max(_printed_lmi_max_eig(smaller)) > 0


def test_direct_backend_is_pinned_to_cvxpy(design):
    """The default (direct Clarabel compilation) returns what the cvxpy path returns: the same K and γ."""
    ref = design_hinf(grid=20, backend="cvxpy")
    assert design.solve_info.solver == ref.solve_info.solver == "CLARABEL"
    assert ref.certificate.check().passed
    # the same matrices reach Clarabel (test_lmi pins them bit for bit), so the same iterates
    np.testing.assert_allclose(design.K, ref.K, rtol=1e-9)
    assert design.gamma == pytest.approx(ref.gamma, rel=1e-12)
    np.testing.assert_allclose(design.X, ref.X, rtol=1e-9, atol=1e-12 * np.abs(ref.X).max())
    direct = design_hinf(grid=False, backend="direct")
    np.testing.assert_array_equal(direct.K, design.K)
    with pytest.raises(ValueError, match="backend"):
        design_hinf(grid=False, backend="nope")


@pytest.mark.slow
@pytest.mark.parametrize("kw", [{"polytope": "tangent"}, {"polytope": "paper"}, {"limits": None},
                                {"limits": HinfLimits(max_gain=40.0)},
                                {"crane": CraneParameters().scaled(mass=1000, length=10), "l_range": (1.0, 7.0)}])
def test_direct_backend_is_pinned_to_cvxpy_off_default(kw):
    """Other polytopes, no limits, a gain bound and a crane that needs the second solver attempt."""
    a = design_hinf(grid=False, backend="direct", **kw)
    b = design_hinf(grid=False, backend="cvxpy", **kw)
    np.testing.assert_allclose(a.K, b.K, rtol=1e-6)
    assert a.gamma == pytest.approx(b.gamma, rel=1e-9)


def test_default_gain_is_the_backed_off_optimum(design):
    """γ* is the LMI optimum (a value, robust to the solver); γ lies within the back-off δ above it.

    K is the back-off's interior point: it is certified by the re-check, and it moves with the solver's
    path by about 1e-3 (an interior-point solver stops near, not at, the analytic centre), so it is
    pinned to 2 % of the value documented in the README, not to digits.
    """
    assert design.gamma_optimum == pytest.approx(64.5689, rel=1e-5)
    assert design.gamma_optimum <= design.gamma <= (1 + design.backoff) * design.gamma_optimum
    assert design.backoff == 1e-3
    ref = np.array([[-4.74, -6.17, -3.70, -0.946, 2.54]])
    np.testing.assert_allclose(design.K, ref, rtol=2e-2)


# -- far-away cranes ---------------------------------------------------------------------------

INDUSTRIAL = (CraneParameters().scaled(mass=1000, length=10), (2.0, 14.0))

# (name, crane, l_range, expected outcome with the default limits)
FAR = [
    ("big", CraneParameters().scaled(mass=1000, length=10), (1.0, 7.0), "certified"),
    ("industrial", *INDUSTRIAL, "certified"),
    ("light", CraneParameters().replace(m_p=0.01), (0.1, 0.7), "certified"),
    ("narrow", CraneParameters(), (0.39, 0.41), "certified"),
    ("wide", CraneParameters(), (0.05, 3.0), "infeasible"),
]


@pytest.mark.parametrize("limits", ["default", None])
@pytest.mark.parametrize(("name", "crane", "l_range", "outcome"), FAR, ids=[f[0] for f in FAR])
def test_far_cranes(name, crane, l_range, outcome, limits):
    if limits is None:
        outcome = "certified"  # without limits every range is feasible (gain runaway, see runaway)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        if outcome == "infeasible":
            with pytest.raises(LMIInfeasibleError, match="no common X exists") as info:
                design_hinf(crane, l_range, limits=limits, grid=40)
            assert info.value.status == "infeasible"
            return
        d = design_hinf(crane, l_range, limits=limits, grid=40)
    c = d.certificate
    assert c.check().passed
    assert np.all(np.isfinite(d.K))
    assert all(e < 0 for e in _printed_lmi_max_eig(d))


def test_industrial_crane_designs_with_the_defaults():
    """Tonnes of payload, tens of metres of rope: the default limits scale with the crane."""
    p, l_range = INDUSTRIAL
    assert math.sqrt(p.g / l_range[1]) < 1.0  # pendulum slower than 1 rad/s
    with pytest.raises(LMIInfeasibleError):
        design_hinf(p, l_range, limits=HinfLimits(), grid=False)  # the laboratory's absolute rates
    d = design_hinf(p, l_range, grid=40)
    assert d.certificate.check().passed
    s = math.sqrt(p.g / math.sqrt(l_range[0] * l_range[1])) / math.sqrt(9.81 / math.sqrt(0.07))
    assert d.limits.decay_rate == pytest.approx(0.8 * s) and d.limits.max_pole_speed == pytest.approx(30 * s)
    poles = np.concatenate([d.poles(l) for l in np.linspace(*l_range, 30)])
    assert d.limits.region_contains(poles)
    # the printed LMI in physical units, plain eigenvalues and diagonally equilibrated (same inertia)
    assert all(e < 0 for e in _printed_lmi_max_eig(d))
    assert all(e < 0 for e in _printed_lmi_max_eig(d, equilibrate=True))
    m = design_mrac(d)
    assert m.certificate.check().passed


def test_default_limits_are_the_laboratory_limits():
    assert HinfLimits.for_crane() == HinfLimits()
    assert HinfLimits.for_crane(CraneParameters(), (0.1, 0.7)) == HinfLimits()


def test_big_crane_without_limits_scales():
    """A 1000x heavier, 10x larger crane: the unlimited design still solves and certifies."""
    d = design_hinf(CraneParameters().scaled(mass=1000, length=10), (1.0, 7.0), limits=None, grid=20)
    assert d.certificate.check().passed


def test_scs_is_not_offered():
    from crane_control.lmi import available_solvers

    assert "SCS" not in available_solvers() and "CLARABEL" in available_solvers()
    with pytest.raises(ValueError, match=r"solver 'SCS' is not available.*solvers that work here: \['CLARABEL'"):
        design_hinf(solver="SCS", grid=False)
    with pytest.raises(ValueError, match="solvers that work here"):
        design_mrac(design_hinf(grid=False), solver="scs")


def test_infeasible_names_the_problem():
    with pytest.raises(LMIInfeasibleError, match="vertex") as info:
        design_hinf(limits=HinfLimits(decay_rate=5.0, cone_angle=30.0, max_pole_speed=6.0), grid=False)
    assert info.value.status


# -- bad input ---------------------------------------------------------------------------------


def test_bad_inputs():
    Cz, Dz = default_weights()
    with pytest.raises(ValueError, match=r"Cz has shape \(4, 4\)"):
        design_hinf(Cz=Cz[:, :4], Dz=Dz)
    with pytest.raises(ValueError, match=r"Dz has shape"):
        design_hinf(Cz=Cz, Dz=np.ones((3, 1)))
    with pytest.raises(ValueError, match="both Cz and Dz"):
        design_hinf(Cz=Cz)
    with pytest.raises(ValueError, match="Dz is zero"):
        design_hinf(Cz=Cz, Dz=np.zeros((4, 1)))
    for bad in [(0.7, 0.1), (-0.1, 0.7), (0.0, 0.7), (0.4, 0.4), (0.1, float("inf"))]:
        with pytest.raises(ValueError, match="l_range"):
            design_hinf(l_range=bad)
    with pytest.raises(ValueError, match="l_range"):
        design_hinf(l_range=0.4)
    valid = r"valid polytopes: \['affine', 'paper', 'tangent'\]"
    with pytest.raises(ValueError, match=r"polytope = 'box' is unknown; " + valid):
        design_hinf(polytope="box")
    with pytest.raises(ValueError, match="solver 'NOPE' is not available"):
        design_hinf(solver="NOPE")
    with pytest.raises(ValueError, match="cone_angle"):
        HinfLimits(cone_angle=95.0)
    with pytest.raises(ValueError, match="decay_rate"):
        HinfLimits(decay_rate=-1.0)
    with pytest.raises(ValueError, match="margin"):
        design_hinf(margin=-1.0)


def test_frozen_norms_equal_the_per_point_python_control_computation(design):
    """The batched grid check equals closed_loop_zw + control.linfnorm at each length."""
    from crane_control.certificates import frozen_hinf_norms
    from crane_control.linear import closed_loop_zw

    ls = np.linspace(0.1, 0.7, 13)
    fn = frozen_hinf_norms(design.crane, design.K, design.Cz, design.Dz, ls)
    for i, l in enumerate(ls):
        sys = closed_loop_zw(design.crane, l, design.K, design.Cz, design.Dz)
        g, f = ct.linfnorm(sys, tol=1e-10)
        assert fn.norm[i] == g and fn.peak_frequency[i] == f
        assert fn.max_real_pole[i] == np.max(np.linalg.eigvals(sys.A).real)
    # an unstable loop is reported as inf
    bad = frozen_hinf_norms(design.crane, -design.K, design.Cz, design.Dz, [0.3])
    assert bad.norm[0] == math.inf and bad.max_real_pole[0] > 0


# -- robust across a sweep: a certified design or "infeasible", never a solver status ---------------

SWEEP_CRANES = {"lab": (CraneParameters(), 1.0), "big": (CraneParameters().scaled(mass=1000, length=10), 10.0)}


@st.composite
def sweep_cases(draw):
    name = draw(st.sampled_from(sorted(SWEEP_CRANES)))
    polytope = draw(st.sampled_from(["affine", "tangent", "paper"]))
    decay = draw(st.floats(min_value=0.2, max_value=1.2))
    lo = draw(st.floats(min_value=0.05, max_value=0.5))  # l_min over a factor of 10
    ratio = draw(st.floats(min_value=2.0, max_value=10.0))
    return name, polytope, decay, lo, ratio


def _sweep_design(name, polytope, decay, lo, ratio):
    crane, length = SWEEP_CRANES[name]
    l_range = (lo * length, lo * ratio * length)
    base = HinfLimits.for_crane(crane, l_range)
    # the decay rate in the laboratory crane's units: the crane's pendulum frequency scales it
    limits = dataclasses.replace(base, decay_rate=decay * base.decay_rate / HinfLimits().decay_rate)
    return design_hinf(crane, l_range, polytope=polytope, limits=limits, grid=8)


# The cases this sweep has always drawn: derandomize seeds by the test's source, so the seed of its earlier
# body is pinned (a new body would otherwise draw other cases).
SWEEP_SEED = int(
    "9380937406430608469197099660786012936183661151084699493412411005358278595237389997791631577532411646510483661022201"
)


@pytest.mark.slow
@seed(SWEEP_SEED)
@settings(max_examples=200, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(sweep_cases())
def test_design_sweep_is_certified_or_infeasible(case):
    """Decay rates 0.2-1.2 1/s (lab units), three polytopes, l_range over a factor of 10, two crane sizes.

    Feasible: the design re-checks (vertex proof, X > 0, and for the sound polytopes the dense grid), and
    γ lies in [γ*, (1 + δ) γ*].  Infeasible: LMIInfeasibleError saying so.  Any other LMIError — a solver
    status — fails the test.
    """
    try:
        d = _sweep_design(*case)
    except LMIInfeasibleError as exc:
        assert "infeasible" in str(exc)
        return
    c = d.certificate
    check = c.check()
    # the vertex proof holds; the grid (the last part) is a proof only off the paper's two vertices
    assert all(part.passed for part in check.parts[:-1]) and c.x_min_eig > 0
    if d.polytope != "paper":
        assert check.passed
    assert d.gamma_optimum * (1 - 1e-6) <= d.gamma <= (1 + d.backoff) * d.gamma_optimum * (1 + 1e-9)


@pytest.mark.slow
def test_an_optimum_that_misses_its_margin_by_the_solver_accuracy_still_designs():
    """The big crane on l in (3.66, 35.6) m: every attempt's optimum misses the pole-region speed margin by
    1e-6 to 3e-5 (absolute, scaled units) at an active vertex. The optimum only bounds the back-off, so it is
    then accepted at the solver's relative accuracy; the back-off's solution, which is returned, passes the
    absolute re-check (an LMIError here before)."""
    d = _sweep_design("big", "affine", 0.639898802266532, 0.36618667162792007, 9.7130363004712)
    assert d.check().passed and d.certificate.x_min_eig > 0
    assert d.solve_attempts[0].startswith("absolute re-check of the optimum") and "speed" in d.solve_attempts[0]
    assert d.solve_attempts[1].startswith("optimum") and d.solve_attempts[1].endswith("re-check passed")
    assert d.solve_attempts[-1].startswith("back-off") and d.backoff is not None
    assert d.gamma_optimum * (1 - 1e-6) <= d.gamma <= (1 + d.backoff) * d.gamma_optimum * (1 + 1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("polytope", ["affine", "tangent"])
def test_feasibility_is_monotone_in_the_decay_rate(polytope):
    """A design feasible at α is feasible at every smaller α (the region only shrinks): an independent
    check of the infeasibility verdicts, which a solver failure mislabelled as infeasible would break."""
    verdicts = []
    for decay in np.arange(0.2, 1.45, 0.1):
        try:
            _sweep_design("lab", polytope, float(decay), 0.1, 7.0)
            verdicts.append(True)
        except LMIInfeasibleError:
            verdicts.append(False)
    assert verdicts[0] and not verdicts[-1]
    first_bad = verdicts.index(False)
    assert not any(verdicts[first_bad:]), verdicts


# --- the trolley integrator (issue #21) -----------------------------------------------------------


def _trolley_servo_plant(crane, l):
    """The servo plant with x_e' = r - xi, built independently: trolley model (9) and an integrator, by name."""
    from crane_control.linear import TROLLEY_STATES, trolley_matrices

    A_p, B_p, B_f, _ = trolley_matrices(crane, l)
    trolley = ct.ss(A_p, np.hstack([B_p, -B_f]), np.eye(4), np.zeros((4, 2)), inputs=["u_rc", "F_n"],
                    outputs=list(TROLLEY_STATES), states=list(TROLLEY_STATES), name="trolley")
    error = ct.summing_junction(["r", "-xi"], "e", name="error")
    integrator = ct.ss(0.0, 1.0, 1.0, 0.0, inputs="e", outputs="x_e", states="x_e", name="integrator")
    return ct.interconnect([trolley, error, integrator], inputs=["u_rc", "F_n", "r"],
                           outputs=list(TROLLEY_STATES) + ["x_e"])


@pytest.fixture(scope="module")
def trolley_design() -> HinfDesign:
    return design_hinf(tracked="trolley")


def test_trolley_design_is_certified_on_the_paper_crane(trolley_design):
    d = trolley_design
    assert d.tracked == "trolley" and d.certificate.tracked == "trolley"
    assert d.check().passed and d.certificate.check().passed
    assert d.gamma_optimum <= d.gamma <= (1 + d.backoff) * d.gamma_optimum
    assert "x_e' = r - xi" in d.summary()


def test_trolley_design_frozen_loops_against_an_independent_plant(trolley_design):
    """Poles in the pole region and ||G_zw|| <= gamma, with the plant built by ct.interconnect, not servo_matrices."""
    d = trolley_design
    crane = CraneParameters()
    for l in np.linspace(*d.l_range, 25):
        plant = _trolley_servo_plant(crane, l)
        A_cl = plant.A + plant.B[:, :1] @ d.K
        poles = np.linalg.eigvals(A_cl)
        assert d.limits.region_contains(poles), (l, poles)
        G_zw = ct.ss(A_cl, -plant.B[:, 1:2], d.Cz + d.Dz @ d.K, 0)  # w = -F_n
        assert ct.linfnorm(G_zw)[0] <= d.gamma
        np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(d.poles(l)), rtol=1e-9)


def test_trolley_design_re_check_uses_its_own_model(trolley_design):
    """The trolley gain with the load model's integrator row is not what the certificate proves."""
    d = trolley_design
    as_load = dataclasses.replace(d, tracked="load")
    assert not as_load.check(grid=50).passed
    # and the load design is not the trolley design: the LMIs see the row
    load = design_hinf(grid=False)
    assert not np.allclose(load.K, d.K, rtol=1e-2)


def test_trolley_paper_polytope_proves_the_interior():
    """With x_e' = r - xi the matrices are affine in 1/l alone: the paper's two vertices cover the segment."""
    d = design_hinf(polytope="paper", tracked="trolley", grid=60)
    assert "EVERY frozen rope length" in d.certificate.proves
    assert d.certificate.check().passed


def test_default_tracked_is_the_paper_design(design):
    again = design_hinf(tracked="load")
    assert again.tracked == design.tracked == "load"
    np.testing.assert_array_equal(again.K, design.K)
    np.testing.assert_array_equal(again.X, design.X)


@pytest.mark.parametrize("bad", ["hook", "LOAD", None])
def test_design_hinf_rejects_bad_tracked(bad):
    with pytest.raises((ValueError, TypeError), match="load.*trolley"):
        design_hinf(tracked=bad)


def test_mrac_follows_the_trolley_design(trolley_design):
    m = design_mrac(trolley_design)
    assert m.tracked == "trolley"
    assert m.check().passed
    A_s, B_s, _, _ = servo_matrices(CraneParameters(), 0.4, tracked="trolley")
    np.testing.assert_allclose(m.A_rm(0.4), A_s + B_s @ trolley_design.K, rtol=1e-14)
    with pytest.raises(ValueError, match="does not match the design"):
        design_mrac(trolley_design, tracked="load")


def test_load_disturbance_channel_is_certified_and_bounds_both_forces(design):
    """With w_load the same theorem bounds [G_zw, G_zw_load]; its optimum cannot be below the friction-only one."""
    d = design_hinf(load_disturbance=True)
    assert d.load_disturbance and d.certificate.load_disturbance and d.check().passed
    assert d.gamma_optimum >= design.gamma_optimum * (1 - 1e-6)
    for l in (0.1, 0.4, 0.7):
        G = d.closed_loop(l)
        assert G.input_labels == ["w", "w_load"]
        assert ct.linfnorm(G)[0] <= d.gamma
        assert ct.linfnorm(G[:, 1])[0] <= d.gamma  # the load force alone
    assert "w_load" in d.summary()
    # the re-check sees the second column: the friction-only optimum does not bound it
    assert not d.check(gamma=design.gamma_optimum, grid=False).passed
    with pytest.raises(TypeError, match="load_disturbance must be True or False"):
        design_hinf(load_disturbance="yes")
