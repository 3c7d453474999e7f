"""Frozen-l linear models (eqs. 8-10, 12) against the nonlinear plant and the Lagrangian."""

import math

import control as ct
import numpy as np
import pytest
from conftest import holding_current

from crane_control.linear import (
    SERVO_STATES,
    TROLLEY_STATES,
    check_rope_length,
    generalized_plant,
    servo_matrices,
    servo_ss,
    trolley_matrices,
    trolley_ss,
)
from crane_control.parameters import CraneParameters
from crane_control.plant import jib_crane

L_GRID = [0.1, 0.25, 0.4, 0.55, 0.7]
TROLLEY_IDX = [0, 1, 3, 4]  # (xi, gamma, xi', gamma') among the plant's six states


def central_jacobian(f, z0, eps):
    """Central differences, step eps * max(1, |z_j|): truncation O(eps^2)."""
    z0 = np.asarray(z0, dtype=float)
    cols = []
    for j in range(z0.size):
        h = eps * max(1.0, abs(z0[j]))
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h
        zm[j] -= h
        cols.append((np.asarray(f(zp)) - np.asarray(f(zm))) / (2 * h))
    return np.column_stack(cols)


def plant_jacobians(p, l, eps=1e-5):
    sys = jib_crane(p, friction="none")
    x0 = np.array([0.0, 0.0, l, 0.0, 0.0, 0.0])
    u0 = np.array([0.0, holding_current(p)])
    A = central_jacobian(lambda x: sys.dynamics(0.0, x, u0), x0, eps)
    B = central_jacobian(lambda u: sys.dynamics(0.0, x0, u), u0, eps)
    C = central_jacobian(lambda x: sys.output(0.0, x, u0), x0, eps)
    return sys, x0, u0, A, B, C


@pytest.mark.parametrize("scale", [(1.0, 1.0), (1000.0, 10.0)])
@pytest.mark.parametrize("l", L_GRID)
def test_trolley_matrices_equal_plant_linearisation(l, scale):
    mass, length = scale
    p = CraneParameters().scaled(mass=mass, length=length)
    l = l * length
    sys, x0, u0, A, B, C = plant_jacobians(p, l)
    # the operating point is an equilibrium: the hoist current holds the load
    np.testing.assert_allclose(sys.dynamics(0.0, x0, u0), 0.0, atol=1e-14)
    A_p, B_p, B_f, C_p = trolley_matrices(p, l)
    ix = np.ix_(TROLLEY_IDX, TROLLEY_IDX)
    # central differences of a smooth function: error ~ eps^2 |f'''| + 1e-16 |f| / eps, far below 1e-7
    tol = 1e-7 * max(1.0, np.abs(A_p).max())
    np.testing.assert_allclose(A[ix], A_p, atol=tol, rtol=1e-7)
    np.testing.assert_allclose(B[TROLLEY_IDX, :1], B_p, atol=1e-7 * np.abs(B_p).max(), rtol=1e-7)
    np.testing.assert_allclose(C[6:7, TROLLEY_IDX], C_p, atol=1e-9, rtol=1e-9)  # x_p = xi - l sin(gamma)
    # the trolley block decouples from the hoist at the operating point
    others = [2, 5]
    np.testing.assert_allclose(A[np.ix_(TROLLEY_IDX, others)], 0.0, atol=tol)
    np.testing.assert_allclose(A[np.ix_(others, TROLLEY_IDX)], 0.0, atol=tol)
    np.testing.assert_allclose(B[TROLLEY_IDX, 1], 0.0, atol=1e-7 * np.abs(B_p).max())


@pytest.mark.parametrize("l", L_GRID)
def test_friction_input_matrix_is_matched(crane, l):
    """B_f is the plant's sensitivity to F_n: d(q'')/dF_n = -B_f (friction enters as -F_n)."""
    from crane_control import equations as eq

    P = crane.packed()
    u_h = holding_current(crane)
    J = central_jacobian(lambda F: np.array(eq.accelerations(P, 0.0, l, 0.0, 0.0, 0.0, u_h, F[0])),
                         [0.0], 1e-4)
    _, B_p, B_f, _ = trolley_matrices(crane, l)
    np.testing.assert_allclose(-J[:2, 0], B_f[2:, 0], rtol=1e-9)
    np.testing.assert_allclose(B_f, B_p / crane.k_tj, rtol=1e-15)
    np.testing.assert_array_equal(B_f[:2], 0.0)


@pytest.mark.parametrize("l", [0.1, 0.4, 0.7])
def test_ct_linearize_agrees(crane, l):
    """The same with python-control's (forward-difference) linearize: error ~ eps |f''|."""
    sys = jib_crane(crane, friction="none")
    x0 = [0.0, 0.0, l, 0.0, 0.0, 0.0]
    lin = ct.linearize(sys, x0, [0.0, holding_current(crane)], eps=1e-7)
    A_p, B_p, _, C_p = trolley_matrices(crane, l)
    ix = np.ix_(TROLLEY_IDX, TROLLEY_IDX)
    np.testing.assert_allclose(lin.A[ix], A_p, rtol=1e-5, atol=1e-5 * np.abs(A_p).max())
    np.testing.assert_allclose(lin.B[TROLLEY_IDX, :1], B_p, rtol=1e-5)
    np.testing.assert_allclose(lin.C[6:7, TROLLEY_IDX], C_p, rtol=1e-6, atol=1e-8)


def test_exact_jacobian_from_lagrangian(lagrange):
    """Symbolic Jacobian of the derived accelerations at gamma = 0, l' = 0, hoist holding."""
    sp = lagrange.sp
    xi, ga, l = lagrange.q
    xd, gd, ld = lagrange.qd
    acc = lagrange.acc
    m_p, g = lagrange.par["m_p"], lagrange.par["g"]
    op = {ga: 0, gd: 0, ld: 0, xd: 0, lagrange.I_t: 0, lagrange.F_n: 0, lagrange.I_h: -m_p * g / lagrange.k_tl}
    rows = [acc[0], acc[1]]
    A_lower = sp.Matrix([[sp.diff(r, v) for v in (xi, ga, xd, gd)] for r in rows]).subs(op)
    B_lower = sp.Matrix([sp.diff(r, lagrange.I_t) for r in rows]).subs(op)
    Bf_lower = sp.Matrix([-sp.diff(r, lagrange.F_n) for r in rows]).subs(op)
    m_j, k_tj = lagrange.m_j, lagrange.k_tj
    dm = m_j - m_p
    A_design = sp.Matrix([[0, -m_p * g / dm, 0, 0], [0, -m_j * g / (dm * l), 0, 0]])
    assert sp.simplify(A_lower - A_design) == sp.zeros(2, 4)
    assert sp.simplify(B_lower - k_tj / dm * sp.Matrix([1, 1 / l])) == sp.zeros(2, 1)
    assert sp.simplify(Bf_lower - B_lower / k_tj) == sp.zeros(2, 1)
    # ... and the package's numbers are these expressions
    for mass, length in [(1.0, 1.0), (1000.0, 10.0)]:
        p = CraneParameters().scaled(mass=mass, length=length)
        subs = {sym: getattr(p, name) for name, sym in lagrange.par.items()}
        for lv in np.array(L_GRID) * length:
            A_p, B_p, B_f, _ = trolley_matrices(p, lv)
            s = {**subs, l: float(lv)}
            np.testing.assert_allclose(A_p[2:], np.array(A_lower.subs(s), dtype=float), rtol=1e-13)
            np.testing.assert_allclose(B_p[2:], np.array(B_lower.subs(s), dtype=float), rtol=1e-13)
            np.testing.assert_allclose(B_f[2:], np.array(Bf_lower.subs(s), dtype=float), rtol=1e-13)


# --- errata (8) and (9): the printed matrices ----------------------------------------------


def _paper_matrices(lagrange):
    sp = lagrange.sp
    l = lagrange.q[2]
    m_p, g = lagrange.par["m_p"], lagrange.par["g"]
    E_m = sp.Matrix([[lagrange.m_j, -m_p * l], [-m_p, m_p * l]])
    F_m = sp.Matrix([[0, 0], [0, m_p * g]])
    G_m = sp.Matrix([lagrange.k_tj, 0])
    H_m = sp.Matrix([1, 0])
    return E_m, F_m, G_m, H_m


def test_erratum_eq8_from_eqs5_6(lagrange):
    """Eq. (8) follows from (5) and row 2 / l of (6) with l' = l'' = 0: E_m, F_m, G_m, H_m as printed."""
    sp = lagrange.sp
    xi, ga, l = lagrange.q
    _, gd, ld = lagrange.qd
    xdd, gdd, ldd = lagrange.qdd

    def lin(expr):
        e = sp.expand(expr.subs({sp.sin(ga): ga, sp.cos(ga): 1}).subs(gd**2, 0))
        return sp.expand(e.subs({ld: 0, ldd: 0}))

    rows = [lin(lagrange.EL[0] - lagrange.Q[0]), sp.expand(lin(lagrange.EL[1] - lagrange.Q[1]) / l)]
    E = sp.Matrix([[sp.diff(r, v) for v in (xdd, gdd)] for r in rows])
    F = sp.Matrix([[sp.diff(r, v) for v in (xi, ga)] for r in rows])
    G = -sp.Matrix([sp.diff(r, lagrange.I_t) for r in rows])
    H = sp.Matrix([sp.diff(r, lagrange.F_n) for r in rows])
    E_m, F_m, G_m, H_m = _paper_matrices(lagrange)
    assert sp.simplify(E - E_m) == sp.zeros(2, 2)
    assert sp.simplify(F - F_m) == sp.zeros(2, 2)
    assert sp.simplify(G - G_m) == sp.zeros(2, 1)
    assert sp.simplify(H - H_m) == sp.zeros(2, 1)
    # nothing is left over: E q'' + F q - G I_t + H F_n is the whole of each row
    residual = [sp.expand(rows[i] - (E[i, :] * sp.Matrix([xdd, gdd]))[0] - (F[i, :] * sp.Matrix([xi, ga]))[0]
                          + G[i] * lagrange.I_t - H[i] * lagrange.F_n) for i in range(2)]
    assert residual == [0, 0]


def test_erratum_eq9_friction_input(lagrange, crane):
    """A_p, B_p as printed; B_f must be [0; E_m^-1 H_m] = B_p / k_tj, not [0; H_m]."""
    l = lagrange.q[2]
    E_m, F_m, G_m, H_m = _paper_matrices(lagrange)
    Einv = E_m.inv()
    subs = {sym: getattr(crane, name) for name, sym in lagrange.par.items()}
    for lv in L_GRID:
        s = {**subs, l: float(lv)}
        A_p, B_p, B_f, C_p = trolley_matrices(crane, lv)
        np.testing.assert_allclose(A_p[2:, :2], np.array((-Einv * F_m).subs(s), dtype=float), rtol=1e-13)
        np.testing.assert_allclose(B_p[2:], np.array((Einv * G_m).subs(s), dtype=float), rtol=1e-13)
        np.testing.assert_allclose(B_f[2:], np.array((Einv * H_m).subs(s), dtype=float), rtol=1e-13)
        printed = np.array(H_m, dtype=float)
        assert np.abs(B_f[2:] - printed).max() > 0.1  # the printed B_f is not the model's
        np.testing.assert_array_equal(A_p[:2], [[0, 0, 1, 0], [0, 0, 0, 1]])
        np.testing.assert_array_equal(C_p, [[1.0, -lv, 0.0, 0.0]])


def test_design_formulas(crane):
    """DESIGN.md section 1 closed forms, entry by entry."""
    p = crane
    dm = p.m_j - p.m_p
    for l in L_GRID:
        A_p, B_p, B_f, C_p = trolley_matrices(p, l)
        A = np.zeros((4, 4))
        A[0, 2] = A[1, 3] = 1
        A[2, 1] = -p.m_p * p.g / dm
        A[3, 1] = -p.m_j * p.g / (dm * l)
        np.testing.assert_allclose(A_p, A, rtol=1e-15)
        np.testing.assert_allclose(B_p[:, 0], p.k_tj / dm * np.array([0, 0, 1, 1 / l]), rtol=1e-15)
        A_s, B_s, B_ef, C_s = servo_matrices(p, l)
        np.testing.assert_array_equal(A_s[:4, :4], A_p)
        np.testing.assert_array_equal(A_s[4], [-1.0, l, 0, 0, 0])
        np.testing.assert_array_equal(A_s[:, 4], 0.0)
        np.testing.assert_array_equal(B_s, np.vstack([B_p, [[0]]]))
        np.testing.assert_array_equal(B_ef, np.vstack([B_f, [[0]]]))
        np.testing.assert_array_equal(C_s, np.hstack([C_p, [[0]]]))


def test_trolley_model_poles(crane):
    """The frozen-l pendulum: double integrator and swing at omega^2 = m_j g / ((m_j - m_p) l)."""
    for l in L_GRID:
        A_p = trolley_matrices(crane, l)[0]
        w2 = crane.m_j * crane.g / ((crane.m_j - crane.m_p) * l)
        ev = np.sort_complex(np.linalg.eigvals(A_p))
        np.testing.assert_allclose(np.sort(np.abs(ev.imag)), [0, 0, math.sqrt(w2), math.sqrt(w2)], atol=1e-6)
        np.testing.assert_allclose(ev.real, 0.0, atol=1e-6)


# --- state-space objects: names and shapes --------------------------------------------------


def test_trolley_ss(crane):
    sys = trolley_ss(crane, l=0.3, name="tr")
    assert sys.name == "tr"
    assert sys.input_labels == ["I_t", "F_n"] and sys.output_labels == ["x_p"]
    assert sys.state_labels == list(TROLLEY_STATES)
    assert (sys.nstates, sys.ninputs, sys.noutputs) == (4, 2, 1)
    A_p, B_p, B_f, C_p = trolley_matrices(crane, 0.3)
    np.testing.assert_array_equal(sys.B, np.hstack([B_p, -B_f]))  # F_n enters with a minus sign
    np.testing.assert_array_equal(sys.C, C_p)
    np.testing.assert_array_equal(sys.D, 0.0)
    # DC path from F_n to I_t: a friction force cancels k_tj times the current
    s = 1j * 0.7
    G = sys(s)
    assert G[0, 1] == pytest.approx(-G[0, 0] / crane.k_tj, rel=1e-12)


def test_servo_ss(crane):
    sys = servo_ss(crane, l=0.3, name="sv")
    assert sys.input_labels == ["u_rc", "w", "r"]
    assert sys.output_labels == ["y"] + [f"x_s[{i}]" for i in range(5)]
    assert sys.state_labels == list(SERVO_STATES)
    assert sys.A.shape == (5, 5) and sys.B.shape == (5, 3) and sys.C.shape == (6, 5)
    A_s, B_s, B_ef, C_s = servo_matrices(crane, 0.3)
    np.testing.assert_array_equal(sys.B[:, 0:1], B_s)
    np.testing.assert_array_equal(sys.B[:, 1:2], B_ef)  # w = -F_n
    np.testing.assert_array_equal(sys.B[:, 2], [0, 0, 0, 0, 1])  # x_e' = r - y (missing from eq. 10)
    np.testing.assert_array_equal(sys.C[0:1], C_s)
    np.testing.assert_array_equal(sys.C[1:], np.eye(5))


def test_servo_integrator_integrates_error(crane):
    """From rest, a constant r makes x_e grow as r t at first (x_e' = r - C_p x)."""
    sys = servo_ss(crane, l=0.4, name="sv")
    T = np.linspace(0, 0.01, 11)
    resp = ct.forced_response(sys, T, np.vstack([np.zeros(11), np.zeros(11), 0.5 * np.ones(11)]))
    np.testing.assert_allclose(resp.states[4], 0.5 * T, rtol=1e-6, atol=1e-12)


def test_generalized_plant(crane):
    Cz = np.array([[1, 0, 0, 0, 0], [0, 1, 0, 0, 0], [0, 0, 0, 0, 2.0]])
    Dz = [0.0, 0.0, 0.3]
    sys = generalized_plant(crane, 0.3, Cz, Dz, name="gp")
    assert sys.input_labels == ["w", "u_rc"]
    assert sys.output_labels == ["z[0]", "z[1]", "z[2]"] + [f"x_s[{i}]" for i in range(5)]
    assert sys.state_labels == list(SERVO_STATES)
    A_s, B_s, B_ef, _ = servo_matrices(crane, 0.3)
    np.testing.assert_array_equal(sys.A, A_s)
    np.testing.assert_array_equal(sys.B, np.hstack([B_ef, B_s]))
    np.testing.assert_array_equal(sys.C[:3], Cz)
    np.testing.assert_array_equal(sys.C[3:], np.eye(5))
    np.testing.assert_array_equal(sys.D[:3, 1], Dz)
    np.testing.assert_array_equal(sys.D[:3, 0], 0.0)
    np.testing.assert_array_equal(sys.D[3:], 0.0)
    one = generalized_plant(crane, 0.3, [1, 0, 0, 0, 0], 0.1, name="gp1")  # a single row, 1-D input
    assert one.noutputs == 6
    with pytest.raises(ValueError, match=r"Cz must be \(nz, 5\) and Dz \(nz, 1\)"):
        generalized_plant(crane, 0.3, np.eye(4), [0, 0, 0, 0], name="bad")
    with pytest.raises(ValueError, match=r"Cz must be \(nz, 5\)"):
        generalized_plant(crane, 0.3, Cz, [0.0, 1.0], name="bad")


@pytest.mark.parametrize("factory", [trolley_ss, servo_ss])
@pytest.mark.parametrize("l", [0.1, 0.4, 0.7, 1.0])
def test_default_names_are_valid(crane, factory, l):
    """Every frozen-l model gets a default name, whatever l is (python-control forbids '.')."""
    sys = factory(crane, l=l)
    assert isinstance(sys.name, str) and sys.name
    assert factory(crane, l=l).name == sys.name  # deterministic


def test_generalized_plant_default_name(crane):
    sys = generalized_plant(crane, 0.4, np.eye(5), np.zeros(5))
    assert isinstance(sys.name, str) and sys.name


def test_defaults_and_parameter_type():
    A, *_ = trolley_matrices(None, 0.4)
    np.testing.assert_array_equal(A, trolley_matrices(CraneParameters(), 0.4)[0])
    with pytest.raises(TypeError, match="crane must be a CraneParameters"):
        trolley_matrices({"m_p": 1}, 0.4)


# --- check_rope_length ----------------------------------------------------------------------


def test_check_rope_length():
    assert check_rope_length(0.4) == 0.4
    assert check_rope_length(np.float32(0.5)) == pytest.approx(0.5)
    assert isinstance(check_rope_length(1), float)
    for bad in (0.0, -0.1, math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match=r"l_min = .* m is invalid: the rope length must be finite and > 0"):
            check_rope_length(bad, where="l_min")
    for bad in ("long", None, [0.4, 0.5]):
        with pytest.raises(TypeError, match="l must be a real number"):
            check_rope_length(bad)


@pytest.mark.parametrize("func", [trolley_matrices, servo_matrices])
@pytest.mark.parametrize("l", [0.0, -0.4, math.nan])
def test_matrices_reject_bad_rope_length(crane, func, l):
    with pytest.raises(ValueError, match="rope length must be finite and > 0"):
        func(crane, l)


@pytest.mark.parametrize("scale", [1.0, 10.0])
def test_servo_rhs_scalar_kernel_is_servo_matrices(scale, rng):
    """equations.servo_rhs (the kernel's scalar copy) equals A_s x + B_s u + e5 r at random states."""
    from crane_control import equations as eq

    p = CraneParameters().scaled(mass=scale, length=scale)
    P = eq.pack_parameters(p)
    for _ in range(20):
        l = rng.uniform(0.05, 2.0) * scale
        x = rng.normal(size=5)
        u, r = rng.normal(size=2)
        A_s, B_s, _, _ = servo_matrices(p, l)
        want = A_s @ x + B_s[:, 0] * u + np.array([0, 0, 0, 0, r])
        np.testing.assert_allclose(eq.servo_rhs(P, l, *x, u, r), want, rtol=1e-12, atol=1e-12)


def test_affine_terms_are_the_servo_model(crane, rng):
    from crane_control.linear import servo_affine_terms

    t = servo_affine_terms(crane)
    for l in rng.uniform(0.05, 3.0, size=10):
        A_s, B_s, B_ef, _ = servo_matrices(crane, l)
        np.testing.assert_allclose(t.A0 + l * t.A1 + t.A2 / l, A_s, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(t.b0 + t.b2 / l, B_s, rtol=1e-14)
        np.testing.assert_allclose(B_s / crane.k_tj, B_ef, rtol=1e-14)


def test_tangent_polytope_contains_the_curve():
    from crane_control.linear import polytope_vertices

    v = polytope_vertices((0.1, 0.7), "tangent")
    np.testing.assert_allclose(v, [[0.1, 10.0], [0.175, 2.5], [0.7, 1 / 0.7]], rtol=1e-12)
    # every (l, 1/l) is a convex combination of the three vertices (barycentric weights >= 0)
    T = np.vstack([v.T, np.ones(3)])
    for l in np.linspace(0.1, 0.7, 301):
        w = np.linalg.solve(T, [l, 1 / l, 1.0])
        assert np.all(w >= -1e-12)
    with pytest.raises(ValueError, match="valid polytopes"):
        polytope_vertices((0.1, 0.7), "box")


def test_servo_matrices_stack_equals_servo_matrices():
    from crane_control.linear import servo_matrices_stack

    p = CraneParameters().replace(m_p=0.7)
    ls = np.linspace(0.05, 3.0, 37)
    A, B, Be = servo_matrices_stack(p, ls)
    for i, l in enumerate(ls):
        A0, B0, Be0, _ = servo_matrices(p, l)
        np.testing.assert_array_equal(A[i], A0)
        np.testing.assert_array_equal(B[i], B0)
        np.testing.assert_array_equal(Be[i], Be0)
    with pytest.raises(ValueError, match="rope length"):
        servo_matrices_stack(p, [0.3, -1.0])


# --- the tracked position of the servo integrator (issue #21) ------------------------------------


@pytest.mark.parametrize("l", L_GRID)
def test_trolley_tracking_servo_model_is_trolley_model_plus_integrator(crane, l):
    """tracked='trolley': eq. (10) rebuilt with ct.interconnect from the trolley model and x_e' = r - xi."""
    A_p, B_p, B_f, _ = trolley_matrices(crane, l)
    trolley = ct.ss(A_p, np.hstack([B_p, -B_f]), [[1.0, 0.0, 0.0, 0.0]], np.zeros((1, 2)), inputs=["u_rc", "F_n"],
                    outputs=["xi"], states=list(TROLLEY_STATES), name="trolley")
    error = ct.summing_junction(["r", "-xi"], "e", name="error")
    integrator = ct.ss(0.0, 1.0, 1.0, 0.0, inputs="e", outputs="x_e", states="x_e", name="integrator")
    loop = ct.interconnect([trolley, error, integrator], inputs=["u_rc", "F_n", "r"], outputs=["xi", "x_e"])
    A_s, B_s, B_ef, C_s = servo_matrices(crane, l, tracked="trolley")
    np.testing.assert_allclose(loop.A, A_s, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(loop.B[:, :1], B_s, rtol=1e-14)
    np.testing.assert_allclose(-loop.B[:, 1:2], B_ef, rtol=1e-14)  # w = -F_n
    np.testing.assert_array_equal(loop.B[:, 2], [0, 0, 0, 0, 1])
    np.testing.assert_array_equal(C_s, [[1.0, 0.0, 0.0, 0.0, 0.0]])
    # the trolley blocks are the load model's: only the integrator row differs
    A_load = servo_matrices(crane, l)[0]
    np.testing.assert_array_equal(A_s[:4], A_load[:4])
    np.testing.assert_array_equal(A_load[4], [-1.0, l, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(A_s[4], [-1.0, 0.0, 0.0, 0.0, 0.0])


@pytest.mark.filterwarnings("ignore:Unused output")  # only the states are compared
@pytest.mark.parametrize("tracked", ["load", "trolley"])
def test_servo_model_is_the_linearised_plant_with_its_servo_block(crane, tracked):
    """ct.linearize of the nonlinear crane and the servo augmentation block equals A_s, B_s of that tracking."""
    from crane_control.blocks import servo_augmentation

    l = 0.35
    loop = ct.interconnect([jib_crane(crane, friction="none"), servo_augmentation(tracked=tracked)],
                           inputs=["I_t", "I_h", "r"], outputs=["x_s[4]"])
    x0 = np.zeros(loop.nstates)
    x0[loop.find_state("crane_l")] = l
    lin = ct.linearize(loop, x0, [0.0, holding_current(crane), 0.0])
    idx = [loop.find_state(s) for s in ("crane_xi", "crane_gamma", "crane_xi_dot", "crane_gamma_dot", "servo_x_e")]
    A_s, B_s, _, _ = servo_matrices(crane, l, tracked=tracked)
    np.testing.assert_allclose(lin.A[np.ix_(idx, idx)], A_s, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(lin.B[idx, :1], B_s, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(lin.B[idx, 2], [0, 0, 0, 0, 1], atol=1e-9)


def test_tracked_reaches_every_linear_model(crane, rng):
    from crane_control.linear import closed_loop_zw, servo_affine_terms, servo_matrices_stack, servo_matrices_theta

    t = servo_affine_terms(crane, "trolley")
    assert not t.A1.any()  # x_e' = r - xi: nothing in l
    ls = rng.uniform(0.05, 3.0, size=7)
    A, B, Be = servo_matrices_stack(crane, ls, tracked="trolley")
    K = np.array([[-5.0, -6.0, -4.0, -1.0, 3.0]])
    for i, l in enumerate(ls):
        A_s, B_s, B_ef, _ = servo_matrices(crane, l, tracked="trolley")
        np.testing.assert_array_equal(A[i], A_s)
        np.testing.assert_array_equal(servo_matrices_theta(crane, l, 1 / l, "trolley")[0], A_s)
        np.testing.assert_allclose(t.A0 + t.A2 / l, A_s, rtol=1e-14, atol=1e-14)
        sys = servo_ss(crane, l, tracked="trolley")
        np.testing.assert_array_equal(sys.A, A_s)
        np.testing.assert_array_equal(sys.C[0], [1.0, 0.0, 0.0, 0.0, 0.0])  # y: the tracked position
        Cz, Dz = np.eye(5)[:2], np.array([[0.0], [1.0]])
        np.testing.assert_array_equal(generalized_plant(crane, l, Cz, Dz, tracked="trolley").A, A_s)
        np.testing.assert_allclose(closed_loop_zw(crane, l, K, Cz, Dz, tracked="trolley").A, A_s + B_s @ K,
                                   rtol=1e-15)


@pytest.mark.parametrize("bad, error", [("hook", ValueError), ("Load", ValueError), (None, TypeError),
                                        (1, TypeError)])
def test_tracked_is_validated(crane, bad, error):
    from crane_control.linear import servo_affine_terms

    for call in (lambda: servo_matrices(crane, 0.4, tracked=bad), lambda: servo_affine_terms(crane, bad),
                 lambda: servo_ss(crane, 0.4, tracked=bad)):
        with pytest.raises(error, match="load.*trolley"):
            call()


@pytest.mark.parametrize("tracked", ["load", "trolley"])
def test_servo_rhs_weighted_is_servo_matrices(tracked, rng):
    """equations.servo_rhs_weighted (the reference model's scalar model) equals A_s x + B_s u + e5 r."""
    from crane_control import equations as eq
    from crane_control.linear import tracked_swing_weight

    crane = CraneParameters()
    P = eq.pack_parameters(crane)
    w = tracked_swing_weight(tracked)
    for _ in range(10):
        l = rng.uniform(0.05, 2.0)
        x = rng.normal(size=5)
        u, r = rng.normal(size=2)
        A_s, B_s, _, _ = servo_matrices(crane, l, tracked=tracked)
        want = A_s @ x + B_s[:, 0] * u + np.array([0, 0, 0, 0, r])
        np.testing.assert_allclose(eq.servo_rhs_weighted(P, l, *x, u, r, w), want, rtol=1e-12, atol=1e-12)
        if tracked == "load":  # the same floats as the kernel's servo_rhs
            assert eq.servo_rhs_weighted(P, l, *x, u, r, w) == eq.servo_rhs(P, l, *x, u, r)


def test_load_force_column_and_servo_model_match_cranebench_planar_crane():
    """An independent model: cranebench's planar crane linearised at rest, its wind force on the payload.

    With its unmodelled dampings set to zero and the package's mapping (gamma = -theta, unit drives), the
    frozen-l trolley model (A_p, B_p) and the load-force column equal cranebench's Jacobians.
    """
    pytest.importorskip("cranebench")
    import dataclasses

    from cranebench.plants.planar import PlanarCrane, PlanarParams

    from crane_control.cranebench_adapter import crane_parameters
    from crane_control.linear import load_force_column, servo_matrices_theta

    pp = dataclasses.replace(PlanarParams(), b_x=0.0, b_l=0.0, c_theta=0.0, u_max=np.array([1e9, 1e9]))
    plant = PlanarCrane(pp)
    p = crane_parameters(pp)
    # cranebench's states [x, l, th, x', l', th'] -> the package's trolley states [xi, gamma, xi', gamma']
    idx, sign = [0, 2, 3, 5], np.array([1.0, -1.0, 1.0, -1.0])
    u0 = np.array([0.0, -pp.m_payload * 9.80665])  # the hoist holds the load: l'' = 0

    def rates(l, z, u=u0, d=0.0):  # cranebench's trolley-state rates at the package's state z, rope l
        x = np.r_[z[0], l, -z[1], z[2], 0.0, -z[3]]
        return plant.dynamics(0.0, x, u, np.array([d, 0.0, 0.0]))[idx] * sign

    for l in (8.0, 12.0, 20.0):
        z0 = np.zeros(4)
        A_cb = central_jacobian(lambda z, l=l: rates(l, z), z0, 1e-6)
        B_cb = (rates(l, z0, u0 + [1.0, 0.0]) - rates(l, z0, u0 - [1.0, 0.0])) / 2.0
        W_cb = (rates(l, z0, d=100.0) - rates(l, z0, d=-100.0)) / 200.0
        A, B, B_w = servo_matrices_theta(p, l, 1.0 / l, "trolley", load_disturbance=True)
        np.testing.assert_allclose(A[:4, :4], A_cb, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(B[:4, 0], B_cb, rtol=1e-6, atol=1e-12)
        np.testing.assert_allclose(B_w[:4, 1], W_cb, rtol=1e-6, atol=1e-12)
        np.testing.assert_array_equal(B_w[:, 1:], load_force_column(p, 1.0 / l))
        np.testing.assert_array_equal(B_w[:, :1] * p.k_tj, B)  # the matched friction column comes first


def test_generalized_plant_with_the_load_channel():
    from crane_control.linear import closed_loop_zw, servo_matrices_stack

    P = generalized_plant(None, 0.4, np.eye(5)[:2], np.array([[0.0], [1.0]]), load_disturbance=True)
    assert P.input_labels == ["w", "w_load", "u_rc"]
    assert P.B[3, 1] == pytest.approx(-1.0 / (0.4 * CraneParameters().m_p))
    G = closed_loop_zw(None, 0.4, np.zeros((1, 5)), np.eye(5)[:2], np.array([[0.0], [1.0]]), load_disturbance=True)
    assert G.input_labels == ["w", "w_load"] and G.D.shape == (2, 2)
    _, _, B_w = servo_matrices_stack(None, [0.2, 0.4], load_disturbance=True)
    assert B_w.shape == (2, 5, 2)
    np.testing.assert_array_equal(B_w[1], P.B[:, :2])
