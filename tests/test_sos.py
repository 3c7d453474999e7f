"""Tests of the matrix-polynomial algebra and the sum-of-squares certificates on an interval (sos.py).

Checked against independent facts: NumPy evaluation of products and
derivatives, the known minimum of scalar polynomials on an interval, and a
matrix polynomial whose smallest eigenvalue dips below zero inside the
interval only (found by a dense eigenvalue scan).
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from crane_control.sos import MatrixPolynomial, block_matrix, nonnegative_on_interval


def _feasible(F, a, b, margin=0.0, extra=()):
    prob = cp.Problem(cp.Minimize(0), nonnegative_on_interval(F, a, b, margin) + list(extra))
    prob.solve(solver="CLARABEL")
    return prob.status == cp.OPTIMAL


def test_algebra_matches_numpy(rng):
    A = MatrixPolynomial({-1: rng.normal(size=(2, 3)), 0: rng.normal(size=(2, 3)), 2: rng.normal(size=(2, 3))},
                         (2, 3))
    B = MatrixPolynomial({0: rng.normal(size=(3, 2)), 1: rng.normal(size=(3, 2))}, (3, 2))
    for s in (0.3, 1.7):
        np.testing.assert_allclose((A @ B)(s), A(s) @ B(s), rtol=1e-12)
        np.testing.assert_allclose((A - A.scale(2.0))(s), -A(s), rtol=1e-12)
        np.testing.assert_allclose(A.T(s), A(s).T)
        h = 1e-6
        np.testing.assert_allclose(A.deriv()(s), (A(s + h) - A(s - h)) / (2 * h), rtol=1e-6)
    assert (A @ B).powers == (-1, 3)


def test_scalar_minimum_on_an_interval_is_found_exactly():
    # p(s) = (s - 1)^2 (s - 2)^2 + c on [0.5, 3] has its minimum c at s = 1 and 2 (degree 4: even case)
    base = np.poly1d([1.0, -1.0]) ** 2 * np.poly1d([1.0, -2.0]) ** 2
    t = cp.Variable()
    coeffs = {k: np.array([[v]]) for k, v in enumerate(base.coeffs[::-1])}
    coeffs[0] = coeffs[0] - cp.reshape(t, (1, 1), order="C")
    prob = cp.Problem(cp.Maximize(t), nonnegative_on_interval(MatrixPolynomial(coeffs, (1, 1)), 0.5, 3.0, 0.0))
    prob.solve(solver="CLARABEL")
    assert t.value == pytest.approx(0.0, abs=1e-6)


def test_odd_degree_and_negative_powers():
    # F(s) = s - 1 + 1/s >= 1 on [0.5, 2]: s^1 F = s^2 - s + 1 >= 3/4 > 0 (minimum at s = 1/2 of s^2-s+1)
    F = MatrixPolynomial({1: np.eye(1), 0: -np.eye(1), -1: np.eye(1)}, (1, 1))
    assert _feasible(F, 0.5, 2.0)
    # s - 1.2 is negative on [1, 1.2): odd degree, refuted
    G = MatrixPolynomial({1: np.eye(1), 0: -1.2 * np.eye(1)}, (1, 1))
    assert not _feasible(G, 1.0, 3.0)
    assert _feasible(G, 1.2, 3.0)


def test_matrix_polynomial_that_dips_negative_inside_is_refuted():
    # F(s) = [[ (s-1)^2 + d, s - 1 ], [ s - 1, 1 ]] : Schur complement (s-1)^2 + d - (s-1)^2 = d
    def F(d):
        return MatrixPolynomial({0: np.array([[1.0 + d, -1.0], [-1.0, 1.0]]),
                                 1: np.array([[-2.0, 1.0], [1.0, 0.0]]),
                                 2: np.array([[1.0, 0.0], [0.0, 0.0]])}, (2, 2))
    for d in (0.05, -0.05):
        scan = min(np.linalg.eigvalsh(F(d)(s)).min() for s in np.linspace(0.2, 3.0, 2001))
        assert (scan > 0) == (d > 0)  # independent verdict
        assert _feasible(F(d), 0.2, 3.0) == (d > 0)


def test_a_dip_outside_the_interval_does_not_count():
    # p(s) = (s - 1)^2 - 0.01 < 0 only on (0.9, 1.1)
    p = MatrixPolynomial({0: np.array([[0.99]]), 1: np.array([[-2.0]]), 2: np.array([[1.0]])}, (1, 1))
    assert not _feasible(p, 0.2, 3.0)
    assert _feasible(p, 1.2, 3.0)
    assert _feasible(p, 0.2, 0.85)


def test_margin_and_block_matrix_with_variables():
    X = cp.Variable((2, 2), symmetric=True)
    P = MatrixPolynomial({0: X}, (2, 2))
    blk = block_matrix([[P, MatrixPolynomial.const(np.ones((2, 1)))],
                        [MatrixPolynomial.const(np.ones((1, 2))), MatrixPolynomial.const(np.eye(1))]])
    prob = cp.Problem(cp.Minimize(cp.trace(X)), nonnegative_on_interval(blk, 0.5, 1.0, 0.0))
    prob.solve(solver="CLARABEL")
    # [[X, 1], [1ᵀ, 1]] >= 0  <=>  X >= 11ᵀ; min trace is 2 at X = 11ᵀ
    assert prob.value == pytest.approx(2.0, abs=1e-6)


def test_bad_input_is_refused():
    F = MatrixPolynomial.const(np.eye(2))
    with pytest.raises(ValueError, match="0 < a < b"):
        nonnegative_on_interval(F, 0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="square"):
        nonnegative_on_interval(MatrixPolynomial.const(np.ones((2, 3))), 0.5, 1.0, 0.0)
    with pytest.raises(ValueError, match="shapes"):
        _ = F + MatrixPolynomial.const(np.eye(3))
