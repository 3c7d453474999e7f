"""The shared scalar equations against a symbolic derivation from the Lagrangian.

The sympy derivation lives in ``conftest.derive_lagrange``; it starts from the raw
Table 1 fields and the kinetic and potential energies of DESIGN.md section 1, so it
shares nothing with ``crane_control.equations`` but the parameter values. The
erratum tests at the end compare it with the equations as printed in the paper
(docs/errata.md cites them by name).
"""

import math
import os

import numpy as np
import pytest
from conftest import lambdify_for

from crane_control import _jit
from crane_control import equations as eq
from crane_control.parameters import CraneParameters
from crane_control.plant import jib_crane

SCALES = [(1.0, 1.0), (1000.0, 10.0)]  # (mass, length): default crane and scaled(1000, 10)


def random_states(rng, n, length=1.0):
    """n random states (xi, gamma, l, xi', gamma', l') and inputs (I_t, I_h, F_n)."""
    lo = np.array([-1.0, -1.2, 0.1, -1.0, -3.0, -0.5])
    hi = np.array([1.0, 1.2, 0.7, 1.0, 3.0, 0.5])
    X = rng.uniform(lo, hi, size=(n, 6))
    rl = math.sqrt(length)
    X[:, [0, 2]] *= length  # positions scale with L
    X[:, [3, 5]] *= rl  # velocities with sqrt(L) (time scales with sqrt(L))
    X[:, 4] /= rl
    U = rng.uniform(-2.0, 2.0, size=(n, 3))
    return X, U


_RHS_CACHE = {}


def symbolic_rhs(lagrange, p):
    """Lambdified accelerations (xi'', gamma'', l'') of the sympy derivation (once per crane)."""
    if p not in _RHS_CACHE:
        _RHS_CACHE[p] = lambdify_for(lagrange, p, list(lagrange.acc))
    return _RHS_CACHE[p]


def relative_close(actual, desired, rtol):
    actual = np.asarray(actual, dtype=float)
    desired = np.asarray(desired, dtype=float)
    scale = np.maximum(np.abs(desired), 1e-300)
    return np.max(np.abs(actual - desired) / scale) <= rtol, np.max(np.abs(actual - desired) / scale)


# --- the plant against the Lagrangian -------------------------------------------------


@pytest.mark.parametrize("mass,length", SCALES)
def test_plant_dynamics_equal_lagrangian(lagrange, rng, mass, length):
    p = CraneParameters().scaled(mass=mass, length=length)
    acc = symbolic_rhs(lagrange, p)
    sys = jib_crane(p, friction="none")
    X, U = random_states(rng, 200, length)
    for x, u in zip(X, U, strict=True):
        dx = sys.dynamics(0.0, x, u[:2])
        ref = acc(*x, u[0], u[1], 0.0)
        np.testing.assert_array_equal(dx[:3], x[3:])
        ok, err = relative_close(dx[3:], ref, 1e-10)
        assert ok, f"relative error {err:.3g} at x={x}, u={u[:2]}"


@pytest.mark.parametrize("mass,length", SCALES)
def test_accelerations_with_friction_force_equal_lagrangian(lagrange, rng, mass, length):
    p = CraneParameters().scaled(mass=mass, length=length)
    acc = symbolic_rhs(lagrange, p)
    P = p.packed()
    X, U = random_states(rng, 200, length)
    for x, u in zip(X, U, strict=True):
        F_n = mass * u[2]
        got = eq.accelerations(P, x[1], x[2], x[4], x[5], u[0], u[1], F_n)
        ok, err = relative_close(got, acc(*x, u[0], u[1], F_n), 1e-10)
        assert ok, f"relative error {err:.3g}"


@pytest.mark.parametrize("friction,mode", [("smooth", None), ("exact", "slip+"), ("exact", "slip-")])
def test_plant_slip_friction_enters_as_in_lagrangian(lagrange, rng, crane, friction, mode):
    """The friction force of eq. (4) enters row 1 as -F_n (generalised force on xi)."""
    acc = symbolic_rhs(lagrange, crane)
    sys = jib_crane(crane, friction=friction)
    prm = {} if mode is None else {"crane_mode": mode}
    X, U = random_states(rng, 50)
    for x, u in zip(X, U, strict=True):
        xd = x[3]
        if friction == "smooth":
            F_n = crane.f_c * math.tanh(xd / 1e-3) + crane.f_v * xd
        else:
            F_n = (crane.f_c if mode == "slip+" else -crane.f_c) + crane.f_v * xd
        dx = sys.dynamics(0.0, x, u[:2], params=prm)
        y = sys.output(0.0, x, u[:2], params=prm)
        assert y[7] == pytest.approx(F_n, rel=1e-14, abs=1e-15)
        ok, err = relative_close(dx[3:], acc(*x, u[0], u[1], F_n), 1e-10)
        assert ok, f"relative error {err:.3g}"


def test_mass_matrix_and_forces_as_in_design(lagrange):
    """DESIGN.md section 1 prints M and f; the derivation reproduces them exactly."""
    sp = lagrange.sp
    xi, ga, l = lagrange.q
    xd, gd, ld = lagrange.qd
    m_p, g, m_j, m_l = lagrange.par["m_p"], lagrange.par["g"], lagrange.m_j, lagrange.m_l
    I_t, I_h, F_n = lagrange.I_t, lagrange.I_h, lagrange.F_n
    M = sp.Matrix([[m_j, -m_p * l * sp.cos(ga), -m_p * sp.sin(ga)],
                   [-m_p * l * sp.cos(ga), m_p * l**2, 0],
                   [-m_p * sp.sin(ga), 0, m_l]])
    f = sp.Matrix([lagrange.k_tj * I_t - F_n + 2 * m_p * ld * gd * sp.cos(ga) - m_p * l * gd**2 * sp.sin(ga),
                   -2 * m_p * l * ld * gd - m_p * g * l * sp.sin(ga),
                   lagrange.k_tl * I_h + m_p * l * gd**2 + m_p * g * sp.cos(ga)])
    assert sp.simplify(M - lagrange.M) == sp.zeros(3, 3)
    assert sp.simplify(f - lagrange.f) == sp.zeros(3, 1)


# --- stick: xi'' = 0 and the joint force ------------------------------------------------


def test_stuck_accelerations_and_total_force(lagrange, rng, crane):
    """With xi'' = 0 imposed, rows 1-3 give gamma'', l'' and the joint force F_n = F_total."""
    sp = lagrange.sp
    xdd, gdd, ldd = lagrange.qdd
    rows = [sp.Eq(lagrange.EL[i], lagrange.Q[i]) for i in range(3)]
    sol = sp.solve([r.subs(xdd, 0) for r in rows], [gdd, ldd, lagrange.F_n], dict=True)[0]
    f = lambdify_for(lagrange, crane, [sol[gdd], sol[ldd], sol[lagrange.F_n]])
    P = crane.packed()
    X, U = random_states(rng, 100)
    for x, u in zip(X, U, strict=True):
        got = eq.stuck_accelerations(P, x[1], x[2], x[4], x[5], u[0], u[1])
        ok, err = relative_close(got, f(*x, u[0], u[1], 0.0), 1e-10)
        assert ok, f"relative error {err:.3g}"
        assert eq.total_force(P, x[1], x[2], x[4], x[5], u[0], u[1]) == got[2]


def test_paper_total_force_expression_is_right(lagrange):
    """The paper's F_total = k_tj I_t - m_p g s c - m_p l g'^2 s + m_p l'' s (text under eq. 4)."""
    sp = lagrange.sp
    xdd, gdd, ldd = lagrange.qdd
    _, ga, l = lagrange.q
    _, gd, _ = lagrange.qd
    m_p, g = lagrange.par["m_p"], lagrange.par["g"]
    rows = [lagrange.EL[i] - lagrange.Q[i] for i in range(3)]
    sol = sp.solve([r.subs(xdd, 0) for r in rows], [gdd, ldd, lagrange.F_n], dict=True)[0]
    paper = (lagrange.k_tj * lagrange.I_t - m_p * g * sp.sin(ga) * sp.cos(ga)
             - m_p * l * gd**2 * sp.sin(ga) + m_p * ldd * sp.sin(ga))
    assert sp.simplify(sol[lagrange.F_n] - paper.subs(ldd, sol[ldd])) == 0


# --- energy ----------------------------------------------------------------------------


def test_mechanical_energy_equals_lagrangian(lagrange, rng):
    for mass, length in SCALES:
        p = CraneParameters().scaled(mass=mass, length=length)
        E = lambdify_for(lagrange, p, [lagrange.E])
        P = p.packed()
        X, _ = random_states(rng, 100, length)
        for x in X:
            got = eq.mechanical_energy(P, x[1], x[2], x[3], x[4], x[5])
            assert got == pytest.approx(E(*x, 0, 0, 0)[0], rel=1e-12, abs=1e-12 * mass * length)


def test_power_balance_identity(lagrange):
    """d(T + V)/dt = sum_i q_i' EL_i: so along solutions dE/dt = Q . q' (basis of the energy tests)."""
    sp = lagrange.sp
    E = lagrange.E
    dE = sum(E.diff(lagrange.q[i]) * lagrange.qd[i] + E.diff(lagrange.qd[i]) * lagrange.qdd[i]
             for i in range(3))
    balance = sum(lagrange.qd[i] * lagrange.EL[i] for i in range(3))
    assert sp.simplify(sp.expand(dE - balance)) == 0


# --- the numba-compiled and the plain-Python equations ----------------------------------


MODES = [eq.MODE_STICK, eq.MODE_SLIP_POS, eq.MODE_SLIP_NEG, eq.MODE_AUTO]
CASES = [(eq.FRICTION_NONE, eq.MODE_AUTO, 1.0), (eq.FRICTION_KARNOPP, eq.MODE_AUTO, 1e-4),
         (eq.FRICTION_SMOOTH, eq.MODE_AUTO, 1e-3)] + [(eq.FRICTION_EXACT, m, 1.0) for m in MODES]


def test_numba_is_active():
    # numba is a test dependency: the suite must exercise the compiled path unless
    # the plain path is asked for explicitly.
    assert hasattr(eq.crane_rhs, "py_func")
    if os.environ.get("CRANE_CONTROL_NO_NUMBA", "") in ("", "0"):
        assert _jit.NUMBA_AVAILABLE and _jit.NUMBA_ENABLED
        assert eq.crane_rhs.py_func is not eq.crane_rhs
        # compiled on first use: asking for the dispatcher imports numba and puts it into the module
        dispatcher = eq.crane_rhs.dispatcher if isinstance(eq.crane_rhs, _jit.LazyDispatcher) else eq.crane_rhs
        assert type(dispatcher).__name__ == "CPUDispatcher" and eq.crane_rhs is dispatcher
    else:
        assert not _jit.NUMBA_ENABLED and eq.crane_rhs.py_func is eq.crane_rhs


@pytest.mark.parametrize("code,mode,reg", CASES)
def test_compiled_and_python_crane_rhs_agree(rng, crane, code, mode, reg):
    P = crane.packed()
    X, U = random_states(rng, 300)
    # exercise the stick branches: exact zero velocity, and velocities inside the Karnopp band
    X[::3, 3] = 0.0
    X[1::3, 3] = rng.uniform(-2e-4, 2e-4, size=X[1::3].shape[0])
    U[::5, 0] = rng.uniform(-0.5, 0.5, size=U[::5].shape[0])  # |F_total| <= f_s for some
    n_held = 0
    for x, u in zip(X, U, strict=True):
        args = (P, code, mode, reg, *x, u[0], u[1])
        a = eq.crane_rhs(*args)
        b = eq.crane_rhs.py_func(*args)
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)
        if a[0] == 0.0 and a[3] == 0.0 and x[3] == 0.0:
            n_held += 1
    if code == eq.FRICTION_EXACT and mode in (eq.MODE_STICK, eq.MODE_AUTO):
        assert n_held > 0


@pytest.mark.parametrize(
    "func,nargs",
    [(eq.accelerations, 7), (eq.stuck_accelerations, 6), (eq.total_force, 6), (eq.mechanical_energy, 5)],
)
def test_compiled_and_python_helpers_agree(rng, crane, func, nargs):
    P = crane.packed()
    for _ in range(100):
        args = rng.uniform(-1.0, 1.0, size=nargs)
        args[1] = rng.uniform(0.1, 0.7)  # l
        np.testing.assert_allclose(func(P, *args), func.py_func(P, *args), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("mass,length", SCALES)
def test_servo_rhs_with_derived_entries_is_the_unfolded_expression_bit_for_bit(rng, mass, length):
    """pack_parameters' derived entries give servo_rhs exactly the floats of its expression in the nine fields."""
    p = CraneParameters().scaled(mass, length)
    P = eq.pack_parameters(p)
    m_j, m_p, g, k_tj = p.m_j, p.m_p, p.g, p.k_tj
    for _ in range(200):
        l = rng.uniform(0.1, 0.7) * length
        x0, x1, x2, x3, x4, u, r = rng.uniform(-1.0, 1.0, size=7)
        dm = m_j - m_p
        b0 = k_tj / dm
        want = (x2, x3, -m_p * g / dm * x1 + b0 * u, -m_j * g / (dm * l) * x1 + b0 / l * u, -(x0 - l * x1) + r)
        assert eq.servo_rhs(P, l, x0, x1, x2, x3, x4, u, r) == want
        assert eq.servo_rhs.py_func(P, l, x0, x1, x2, x3, x4, u, r) == want


# --- errata: the equations as printed in the paper --------------------------------------


def _paper_symbols(lagrange):
    sp = lagrange.sp
    _, ga, l = lagrange.q
    _, gd, ld = lagrange.qd
    xdd, gdd, ldd = lagrange.qdd
    return sp, ga, l, gd, ld, xdd, gdd, ldd, lagrange.par["m_p"], lagrange.par["g"]


def _small_angle(lagrange, expr):
    """The paper's approximation: sin g ~ g, cos g ~ 1, g'^2 ~ 0 (text before eq. 5)."""
    sp, ga, _, gd, *_ = _paper_symbols(lagrange)
    e = sp.expand(expr.subs({sp.sin(ga): ga, sp.cos(ga): 1}))
    return sp.expand(e.subs(gd**2, 0))


def test_erratum_eq1_is_right(lagrange):
    sp, ga, l, gd, ld, xdd, gdd, ldd, m_p, g = _paper_symbols(lagrange)
    eq1 = (lagrange.m_j * xdd - m_p * l * gdd * sp.cos(ga) - m_p * ldd * sp.sin(ga)
           - 2 * m_p * ld * gd * sp.cos(ga) + m_p * l * gd**2 * sp.sin(ga))
    assert sp.simplify(lagrange.EL[0] - eq1) == 0


def test_erratum_eq2_coriolis_term(lagrange):
    sp, ga, l, gd, ld, xdd, gdd, ldd, m_p, g = _paper_symbols(lagrange)
    printed = -m_p * l * xdd * sp.cos(ga) + m_p * l**2 * gdd + 2 * m_p * ld * gd + m_p * l * g * sp.sin(ga)
    corrected = printed - 2 * m_p * ld * gd + 2 * m_p * l * ld * gd
    assert sp.simplify(lagrange.EL[1] - corrected) == 0
    assert sp.simplify(lagrange.EL[1] - printed) != 0  # the printed (2) is wrong


def test_erratum_eq3_centrifugal_sign(lagrange):
    sp, ga, l, gd, ld, xdd, gdd, ldd, m_p, g = _paper_symbols(lagrange)
    printed = -m_p * xdd * sp.sin(ga) + lagrange.m_l * ldd + m_p * l * gd**2 - m_p * g * sp.cos(ga)
    corrected = printed - 2 * m_p * l * gd**2
    assert sp.simplify(lagrange.EL[2] - corrected) == 0
    assert sp.simplify(lagrange.EL[2] - printed) != 0


def test_erratum_eq5_term(lagrange):
    sp, ga, l, gd, ld, xdd, gdd, ldd, m_p, g = _paper_symbols(lagrange)
    printed = lagrange.m_j * xdd - m_p * l * gdd - m_p * ld * gd - 2 * m_p * ld * gd
    corrected = lagrange.m_j * xdd - m_p * l * gdd - m_p * ldd * ga - 2 * m_p * ld * gd
    lin = _small_angle(lagrange, lagrange.EL[0])
    assert sp.expand(lin - corrected) == 0
    assert sp.expand(lin - printed) != 0


def test_erratum_eq6_is_row2_over_l(lagrange):
    sp, ga, l, gd, ld, xdd, gdd, ldd, m_p, g = _paper_symbols(lagrange)
    printed = -m_p * xdd + m_p * l * gdd + 2 * m_p * ld * gd + m_p * g * ga
    lin = _small_angle(lagrange, lagrange.EL[1])
    assert sp.expand(lin / l - printed) == 0


def test_erratum_eq7_is_right(lagrange):
    sp, ga, l, gd, ld, xdd, gdd, ldd, m_p, g = _paper_symbols(lagrange)
    printed = -m_p * xdd * ga + lagrange.m_l * ldd - m_p * g
    lin = _small_angle(lagrange, lagrange.EL[2])
    assert sp.expand(lin - printed) == 0


def test_stick_slip_decisions():
    """eq. (4): hold while |F_total| <= f_s, else slip along F_total; a moving trolley slips along its velocity."""
    f_s = 2.3
    assert eq.mode_at_rest(f_s, 2.3) == eq.MODE_STICK
    assert eq.mode_at_rest(f_s, -2.3) == eq.MODE_STICK
    assert eq.mode_at_rest(f_s, 2.3000001) == eq.MODE_SLIP_POS
    assert eq.mode_at_rest(f_s, -2.3000001) == eq.MODE_SLIP_NEG
    assert eq.mode_from_state(f_s, 1e-12, -100.0) == eq.MODE_SLIP_POS
    assert eq.mode_from_state(f_s, -1e-12, 100.0) == eq.MODE_SLIP_NEG
    assert eq.mode_from_state(f_s, 0.0, 1.0) == eq.MODE_STICK
    # at a located breakaway |F_total| = f_s to rounding: only the direction is decided
    assert eq.mode_at_breakaway(f_s) == eq.MODE_SLIP_POS
    assert eq.mode_at_breakaway(-f_s) == eq.MODE_SLIP_NEG


@pytest.mark.parametrize("dead_zone_weight", [eq.dead_zone_weight, eq.dead_zone_weight.py_func])
def test_dead_zone_weight_is_the_clipped_ramp(dead_zone_weight):
    # independent: numpy's clip of the ramp ‖e‖/e0 - 1, written from the law's definition
    e0 = 0.3
    for norm in (0.0, 0.1, 0.3, 0.45, 0.6, 0.9, 5.0):
        assert dead_zone_weight(norm * norm, e0) == pytest.approx(float(np.clip(norm / e0 - 1.0, 0.0, 1.0)),
                                                                  abs=1e-15)
    assert dead_zone_weight(-1e-18, e0) == 0.0  # a rounding-negative square is the zero error
    assert dead_zone_weight(4.0, 0.0) == 1.0  # no dead zone: full adaptation
    assert dead_zone_weight(0.0, -1.0) == 1.0


@pytest.mark.parametrize("omega, zeta, omega_i", [(20.0, 1.0, 5.0), (3.0, 0.4, 7.5), (20.0, 1.0, 0.0)])
def test_hoist_gains_are_the_coefficients_of_the_pole_polynomial(omega, zeta, omega_i):
    k_p, k_d, k_i = eq.hoist_gains(omega, zeta, omega_i)
    # s³ + k_d s² + k_p s + k_i = (s² + 2 zeta omega s + omega²)(s + omega_i)
    np.testing.assert_allclose([1.0, k_d, k_p, k_i], np.polymul([1.0, 2 * zeta * omega, omega**2], [1.0, omega_i]),
                               rtol=1e-14)


def test_hoist_current_without_integral_action_is_the_pd_law_bit_for_bit(rng):
    P = eq.pack_parameters(CraneParameters())
    for _ in range(50):
        w, z = rng.uniform(1, 30), rng.uniform(0.3, 2)
        l, ld, lr, lrd, lrdd = rng.normal(0.4, 0.1), *rng.normal(0, 0.3, 4)
        a = lrdd + 2.0 * z * w * (lrd - ld) + w * w * (lr - l)
        pd = (P[eq.P_ML] * a - P[eq.P_MP] * P[eq.P_G]) / P[eq.P_KTL]
        assert eq.hoist_current(P, w, z, l, ld, lr, lrd, lrdd) == pd
        assert eq.hoist_current(P, w, z, l, ld, lr, lrd, lrdd, 0.0, 123.0) == eq.hoist_current(
            P, w, z, l, ld, lr, lrd, lrdd)


def test_hoist_current_integral_term_takes_up_a_load_mismatch():
    """At rest on the profile, the integral that holds a load m_p (not the nominal m̂_p) is (m̂_p - m_p) g / (m̂_l k_i)."""
    nominal, heavy = CraneParameters(), CraneParameters(m_p=0.779)
    P = eq.pack_parameters(nominal)
    w, z, wi = 20.0, 1.0, 5.0
    k_i = eq.hoist_gains(w, z, wi)[2]
    e_int = (nominal.m_p - heavy.m_p) * heavy.g / (P[eq.P_ML] * k_i)
    I_h = eq.hoist_current(P, w, z, 0.4, 0.0, 0.4, 0.0, 0.0, wi, e_int)
    assert heavy.k_tl * I_h == pytest.approx(-heavy.m_p * heavy.g, rel=1e-12)  # row 3: l'' = 0 with the true load
