"""Tests of the generic LMI blocks in crane_control.lmi."""

from __future__ import annotations

import math
import warnings

import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg as sla

from crane_control.lmi import gain_bound_blocks, max_eig, min_eig, pole_region_blocks


def _feasible(A, **region) -> bool:
    n = A.shape[0]
    X = cp.Variable((n, n), symmetric=True)
    cons = [X >> np.eye(n)]
    cons += [R << -1e-6 * np.eye(R.shape[0]) for _, R in pole_region_blocks(A @ X, X, **region)]
    prob = cp.Problem(cp.Minimize(0), cons)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "inaccurate" near infeasibility counts as no
        prob.solve(solver="CLARABEL")
    return prob.status == "optimal"


def _companion(poles):
    c = np.real(np.poly(poles))
    n = len(poles)
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1] = -c[:0:-1]
    return A


@pytest.mark.parametrize(
    ("poles", "inside"),
    [
        ([-2.0, -3.0 + 1.0j, -3.0 - 1.0j], True),
        ([-0.5, -3.0 + 1.0j, -3.0 - 1.0j], False),  # too slow
        ([-2.0, -2.0 + 4.0j, -2.0 - 4.0j], False),  # outside the 45 deg cone
        ([-2.0, -9.0 + 1.0j, -9.0 - 1.0j], False),  # outside the disk
    ],
)
def test_pole_region_matches_eigenvalues(poles, inside):
    A = _companion(poles)
    assert _feasible(A, decay_rate=1.0, cone_angle=math.radians(45), max_speed=8.0) is inside


def test_pole_region_numeric_with_lyapunov_x():
    A = _companion([-2.0, -3.0 + 1.0j, -3.0 - 1.0j])
    X = sla.solve_continuous_lyapunov(A, -np.eye(3))
    blocks = dict(pole_region_blocks(A @ X, X, decay_rate=0.1))
    assert max_eig(blocks["decay"]) < 0
    assert set(dict(pole_region_blocks(A @ X, X, decay_rate=0.1, cone_angle=0.5, max_speed=9.0))) == {
        "decay", "cone", "speed"}


def test_gain_bound_blocks_imply_norm_bound():
    rng = np.random.default_rng(1)
    for _ in range(50):
        M = rng.standard_normal((4, 4))
        X = M @ M.T + 0.1 * np.eye(4)
        K = rng.standard_normal((1, 4))
        Y = K @ X
        nu = min_eig(X)
        k = math.sqrt(max_eig(K @ X @ K.T) / nu) * 1.0001
        b = dict(gain_bound_blocks(X, Y, k, nu))
        assert min_eig(b["gain_x"]) >= -1e-9 and min_eig(b["gain"]) >= -1e-9 * np.linalg.norm(X)
        assert np.linalg.norm(K, 2) <= k
        # and a smaller k violates the second block
        b2 = dict(gain_bound_blocks(X, Y, 0.99 * k / 1.0001, nu))
        assert min_eig(b2["gain"]) < 0


def test_affine_lmi_program_largest_eigenvalue():
    """min t s.t. t I - M >= 0 is lambda_max(M); min t s.t. [[t, v^T], [v, I]] >= 0 is ||v||^2."""
    from crane_control.lmi import AffineLMIProgram

    r = np.random.default_rng(3)
    M = r.normal(size=(6, 6))
    M = M + M.T
    prog = AffineLMIProgram.from_blocks(1, lambda x: [x[0] * np.eye(6) - M], np.array([1.0]))
    x, info = prog.solve("test")
    assert info.status == "optimal"
    assert x[0] == pytest.approx(np.linalg.eigvalsh(M).max(), rel=1e-7)
    v = r.normal(size=(3, 1))
    prog = AffineLMIProgram.from_blocks(1, lambda x: [np.block([[x[:1, None], v.T], [v, np.eye(3)]])],
                                        np.array([1.0]))
    x, _ = prog.solve("test")
    assert x[0] == pytest.approx((v.T @ v).item(), rel=1e-7)
    assert prog.violation(x) < 1e-7


def test_affine_lmi_program_infeasible_and_symmetric_variables():
    from crane_control.lmi import AffineLMIProgram, LMIInfeasibleError, sym_from_vec

    S = sym_from_vec(np.arange(1.0, 7.0), 3)
    np.testing.assert_array_equal(S, [[1, 2, 4], [2, 3, 5], [4, 5, 6]])
    # x >= 1 and -x >= 0 (1x1 blocks go to the nonnegative cone)
    prog = AffineLMIProgram.from_blocks(1, lambda x: [np.array([[x[0] - 1.0]]), np.array([[-x[0]]])],
                                        np.array([1.0]))
    with pytest.raises(LMIInfeasibleError, match="infeasible"):
        prog.solve("test")


# -- one description, two backends: the same problem -----------------------------------------------


def _theorem1(backend, **kw):
    from crane_control import hinf
    from crane_control.linear import servo_matrices_theta

    spec = hinf._design_spec(kw.get("crane"), kw.get("l_range", (0.1, 0.7)), None, None,
                             kw.get("polytope", "affine"), kw.get("limits", "default"), 1e-7)
    vertices = [servo_matrices_theta(spec.crane, t1, t2) for t1, t2 in spec.vertices]
    return hinf.hinf_lmi_state_feedback(vertices, spec.Cz, spec.Dz, limits=spec.limits, margin=spec.margin,
                                        scaling=spec.scaling, backend=backend)


@pytest.mark.parametrize("kw", [{}, {"polytope": "tangent"}, {"polytope": "paper"}, {"limits": "none"},
                                {"limits": "gain"}])
def test_hinf_backends_solve_the_same_problem(kw):
    """Theorem 1 through Clarabel directly and through cvxpy: the same optimum, certificates within δ.

    The optimal value of one problem does not depend on the path (to the solvers' gap, 1e-7); the
    argument does (the optimum is flat), so each path's γ is only pinned to lie in [γ*, (1 + δ) γ*], the
    band the back-off certifies, and each K is re-checked by NumPy inside the solve.
    """
    from crane_control.hinf import HinfLimits

    if kw.get("limits") == "gain":
        kw = {"limits": HinfLimits(max_gain=50.0)}  # 20 is infeasible with the default region
    a, b = _theorem1("direct", **kw), _theorem1("cvxpy", **kw)
    assert a.gamma_optimum == pytest.approx(b.gamma_optimum, rel=1e-6)
    for r in (a, b):
        assert r.gamma_optimum * (1 - 1e-6) <= r.gamma <= (1 + r.backoff) * r.gamma_optimum * (1 + 1e-9)
        assert r.max_violation == 0.0


def test_mrac_backends_solve_the_same_problem():
    """Eq. (23) and Theorem 2 through both backends: the same optima; both solutions pass the re-check."""
    from crane_control import mrac
    from crane_control.hinf import design_hinf

    d = design_hinf(grid=False)
    a, b = mrac.design_mrac(d, backend="direct"), mrac.design_mrac(d, backend="cvxpy")
    for m in (a, b):
        assert m.certificate.check().passed and m.certificate.lmi_X is not None
    # the Theorem 2 margin is the optimum backed off by δ on both paths: equal to within δ
    ma, mb = a.certificate.lmi_margin, b.certificate.lmi_margin
    assert abs(ma - mb) <= 2e-3 * max(ma, mb)
    assert a.certificate.P_cond == pytest.approx(b.certificate.P_cond, rel=2e-3)


def test_batched_compilation_equals_one_point_at_a_time():
    from crane_control.lmi import AffineLMIProgram, sym_stack

    rng = np.random.default_rng(7)
    A = rng.normal(size=(4, 4))

    def blocks(x):
        x = np.atleast_2d(x)
        X, t = sym_stack(x[:, 1:], 4), x[:, :1, None]
        out = [X - np.eye(4), t * np.eye(4) - X, -(A @ X + (A @ X).swapaxes(-1, -2)), t]
        return out if x.shape[0] > 1 else [F[0] for F in out]

    c = np.zeros(11)
    c[0] = 1.0
    a = AffineLMIProgram.from_blocks(11, blocks, c, shifts=[0, 0, 1e-7, 0], batched=True)
    b = AffineLMIProgram.from_blocks(11, blocks, c, shifts=[0, 0, 1e-7, 0])
    assert (a.A != b.A).nnz == 0 and a.cones == b.cones == (("nonneg", 1), ("psd", 4), ("psd", 4), ("psd", 4))
    np.testing.assert_array_equal(a.b, b.b)
    # the shift enters b only, exactly: b of block 3 on the diagonal is -1e-7
    assert a.b[1 + 2 * 10] == -1e-7
    with pytest.raises(ValueError, match="shifts"):
        AffineLMIProgram.from_blocks(11, blocks, c, shifts=[0.0], batched=True)


def test_max_eigs_equals_max_eig_per_matrix():
    from crane_control.lmi import max_eigs

    M = np.random.default_rng(2).normal(size=(9, 6, 6))
    np.testing.assert_array_equal(max_eigs(M), [max_eig(m) for m in M])


def test_resolve_backend():
    from crane_control.lmi import resolve_backend

    assert resolve_backend("auto", None) == "direct"
    assert resolve_backend("cvxpy", None) == "cvxpy"
    assert resolve_backend("direct", "clarabel") == "direct"
    with pytest.raises(ValueError, match="'auto', 'direct', 'cvxpy'"):
        resolve_backend("fast", None)


def test_from_builder_with_equalities_solves_the_cvxpy_problem():
    """A program with a zero cone (equalities), nonnegative and PSD blocks: the cvxpy problem's optimum."""
    from crane_control.lmi import AffineLMIProgram, LMIError, VariableStack

    rng = np.random.default_rng(11)
    G = rng.normal(size=(3, 3))
    A0 = G @ G.T
    X = cp.Variable((3, 3), symmetric=True)
    Y = cp.Variable((2, 3))
    t = cp.Variable(nonneg=True)
    cons = [X >> A0, t * np.eye(3) - X >> 0, X[0, 1] == 0.25, cp.sum(Y) == 1.0,
            cp.bmat([[X, Y.T], [Y, np.eye(2)]]) >> 0]
    cp.Problem(cp.Minimize(t + 0.1 * cp.sum(Y[:, 0])), cons).solve(solver="CLARABEL")

    def build(v: VariableStack):
        Xs, Ys, ts = v.symmetric(3), v.matrix(2, 3), v.scalar()
        blocks = [(ts, 0.0), (Xs - A0, 0.0), (ts * np.eye(3) - Xs, 0.0),
                  (np.block([[Xs, Ys.swapaxes(-1, -2)], [Ys, np.broadcast_to(np.eye(2), Ys.shape[:1] + (2, 2))]]),
                   0.0)]
        eqs = [Xs[:, 0, 1:2] - 0.25, Ys.sum(axis=(1, 2))[:, None] - 1.0]
        return ts[:, 0, 0] + 0.1 * Ys[:, :, 0].sum(axis=1), blocks, eqs

    prog = AffineLMIProgram.from_builder(build)
    assert prog.nvar == 6 + 6 + 1 and prog.cones[0] == ("zero", 2) and prog.cones[1] == ("nonneg", 1)
    x, info = prog.solve("test")
    s = VariableStack(x[None, :])
    Xv, Yv, tv = s.symmetric(3)[0], s.matrix(2, 3)[0], s.scalar()[0, 0, 0]
    assert info.optimal_value == pytest.approx(float(t.value) + 0.1 * float(np.sum(Y.value[:, 0])), rel=1e-6)
    assert tv == pytest.approx(float(t.value), rel=1e-6)
    # (X, Y) need not be unique; they satisfy the constraints, checked here with NumPy
    assert Xv[0, 1] == pytest.approx(0.25, abs=1e-8) and Yv.sum() == pytest.approx(1.0, abs=1e-8)
    assert min_eig(Xv - A0) > -1e-7 and min_eig(tv * np.eye(3) - Xv) > -1e-7
    assert min_eig(np.block([[Xv, Yv.T], [Yv, np.eye(2)]])) > -1e-7 and prog.violation(x) < 1e-7
    # an equality with no variable and a nonzero constant is a bug in the builder, not an infeasible LMI
    with pytest.raises(LMIError, match="no variable"):
        AffineLMIProgram.from_builder(lambda v: (v.scalar()[:, 0, 0], [(v.scalar(), 0.0)],
                                                 [np.ones((1, 1))]))


# -- the re-check decides, not the solver's status -------------------------------------------------


def _inject(monkeypatch, corrupt_first: int):
    """Make every Clarabel solve report ``optimal_inaccurate``; negate the solution of the first ``corrupt_first``.

    A negated solution has ``X ≺ 0``, which no re-check accepts.  Returns the list of calls.
    """
    import dataclasses

    from crane_control.lmi import AffineLMIProgram

    original = AffineLMIProgram.solve
    calls = []

    def solve(self, what, **kw):
        x, info = original(self, what, **kw)
        calls.append(what)
        if len(calls) <= corrupt_first:
            x = -x
        return x, dataclasses.replace(info, status="optimal_inaccurate")

    monkeypatch.setattr(AffineLMIProgram, "solve", solve)
    return calls


def test_an_inaccurate_status_whose_solution_passes_the_recheck_is_kept_with_a_warning(monkeypatch):
    from crane_control.hinf import design_hinf
    from crane_control.lmi import LMISolverWarning

    calls = _inject(monkeypatch, corrupt_first=0)
    with pytest.warns(LMISolverWarning, match="optimal_inaccurate"):
        d = design_hinf(grid=20)
    assert len(calls) == 2  # the optimum and the back-off, each accepted at its first attempt
    assert d.solve_info.status == "optimal_inaccurate"
    assert d.certificate.check().passed and d.certificate.status == "optimal_inaccurate"
    assert all("re-check passed" in a for a in d.solve_attempts)


def test_an_inaccurate_status_whose_solution_fails_the_recheck_runs_the_next_attempt(monkeypatch):
    from crane_control.hinf import design_hinf
    from crane_control.lmi import LMISolverWarning

    calls = _inject(monkeypatch, corrupt_first=1)
    with pytest.warns(LMISolverWarning):
        d = design_hinf(grid=20)
    assert len(calls) == 3
    assert "re-check failed" in d.solve_attempts[0] and "X has min eigenvalue" in d.solve_attempts[0]
    assert "re-check passed" in d.solve_attempts[1]
    assert d.certificate.check().passed


def test_when_every_attempt_fails_the_recheck_the_error_names_each(monkeypatch):
    from crane_control.hinf import design_hinf
    from crane_control.lmi import DEFAULT_ATTEMPTS, LMIError, LMIInfeasibleError

    calls = _inject(monkeypatch, corrupt_first=10**6)
    with pytest.raises(LMIError, match="no attempt gave a solution that passes the NumPy re-check") as info:
        design_hinf(grid=20)
    assert not isinstance(info.value, LMIInfeasibleError)
    # every attempt with the optimum re-checked absolutely, then again relative to the solver's accuracy
    assert len(calls) == 2 * len(DEFAULT_ATTEMPTS)
    assert str(info.value).count("re-check failed") == len(DEFAULT_ATTEMPTS)
    strict = info.value.__cause__  # the first pass's failures are kept as the cause
    assert isinstance(strict, LMIError) and str(strict).count("re-check failed") == len(DEFAULT_ATTEMPTS)


def test_solve_lmi_backoff_is_interior_and_within_delta():
    """min t s.t. t ≥ 1 and t ≤ 3: the optimum 1; backed off by δ, t lies in (1, 1 + δ], strictly inside."""
    from crane_control.lmi import solve_lmi

    def build(space):
        t = space.scalar(nonneg=False)
        space.at_least(t, 1.0)
        space.at_most(t, 3.0)
        return t, t

    for backend in ("direct", "cvxpy"):
        sol = solve_lmi(build, recheck=lambda value, t, final: None if value(t) >= 1.0 else "t < 1",
                        what="toy", backend=backend, backoff=1e-2)
        t = float(sol.value(sol.variables).reshape(-1)[0])
        assert sol.optimum == pytest.approx(1.0, abs=1e-7)
        assert sol.bound == pytest.approx(1.01)
        assert 1.0 + 1e-4 < t <= 1.01 + 1e-9  # the analytic centre of [1, 1.01] is 1.005
        assert len(sol.attempts) == 2


def test_solve_lmi_refuses_bad_settings():
    from crane_control.lmi import solve_lmi

    with pytest.raises(ValueError, match="backoff"):
        solve_lmi(lambda s: (s.scalar(), None), recheck=lambda *a, **k: None, what="toy", backoff=-1.0)
    with pytest.raises(ValueError, match="attempts is empty"):
        solve_lmi(lambda s: (s.scalar(), None), recheck=lambda *a, **k: None, what="toy", attempts=[])


@pytest.mark.parametrize("bad", [-1.0, 0.0, 1.0, 1.5, math.nan, True, "1e-3"])
def test_a_designs_backoff_is_checked_once_by_name(bad):
    from crane_control.hinf import design_hinf
    from crane_control.lmi import check_backoff
    from crane_control.lpv import certify_lpv

    with pytest.raises(ValueError, match=r"backoff = .* is invalid: give a relative back-off δ in \(0, 1\)"):
        check_backoff(bad)
    with pytest.raises(ValueError, match="backoff"):
        design_hinf(grid=False, backoff=bad)
    with pytest.raises(ValueError, match="backoff"):
        certify_lpv(design_hinf(grid=False), backoff=bad)
    assert check_backoff(None) is None and check_backoff(1e-3) == 1e-3
