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
