"""Friction law, eq. (4), and its regularised variants (equations.friction_force, friction.py)."""

import math

import numpy as np
import pytest

from crane_control import equations as eq
from crane_control.friction import (
    DEFAULT_V_BAND,
    DEFAULT_V_SMOOTH,
    FRICTION_VARIANTS,
    MODE_NAMES,
    friction_model,
    parse_mode,
)

F_S, F_C, F_V = 2.3, 2.2, 6.2


@pytest.fixture(params=["compiled", "python"])
def ff(request):
    """friction_force, compiled and plain Python (both must implement the law)."""
    return eq.friction_force if request.param == "compiled" else eq.friction_force.py_func


@pytest.fixture
def P(crane):
    return crane.packed()


def slip(v):
    return F_C * math.copysign(1.0, v) + F_V * v


# --- exact, mode inferred (MODE_AUTO) --------------------------------------------------


@pytest.mark.parametrize("v", [1e-12, 1e-3, 0.5, -1e-12, -1e-3, -0.5])
@pytest.mark.parametrize("F_total", [0.0, 1.0, -3.0, 10.0])
def test_auto_moving_is_slip_whatever_the_force(ff, P, v, F_total):
    F_n, held = ff(P, eq.FRICTION_EXACT, eq.MODE_AUTO, 1.0, v, F_total)
    assert not held
    assert F_n == pytest.approx(slip(v), rel=1e-15)


@pytest.mark.parametrize("F_total", [0.0, 1.0, -1.0, F_S, -F_S, 0.999 * F_S])
def test_auto_at_rest_below_breakaway_sticks(ff, P, F_total):
    F_n, held = ff(P, eq.FRICTION_EXACT, eq.MODE_AUTO, 1.0, 0.0, F_total)
    assert held and F_n == F_total  # the joint carries the whole force, |F_total| <= f_s included


@pytest.mark.parametrize("F_total", [F_S * (1 + 1e-12), 3.0, -F_S * (1 + 1e-12), -3.0])
def test_auto_at_rest_above_breakaway_slips_in_direction_of_force(ff, P, F_total):
    F_n, held = ff(P, eq.FRICTION_EXACT, eq.MODE_AUTO, 1.0, 0.0, F_total)
    assert not held
    assert F_n == math.copysign(F_C, F_total)  # Coulomb level at zero velocity


def test_auto_negative_zero_velocity_is_rest(ff, P):
    F_n, held = ff(P, eq.FRICTION_EXACT, eq.MODE_AUTO, 1.0, -0.0, 1.0)
    assert held and F_n == 1.0


# --- exact, mode imposed (as the hybrid simulator does) ----------------------------------


@pytest.mark.parametrize("v", [0.0, 0.3, -0.3])
def test_imposed_modes(ff, P, v):
    F_n, held = ff(P, eq.FRICTION_EXACT, eq.MODE_STICK, 1.0, v, 5.0)
    assert held and F_n == 5.0  # stick carries F_total even beyond f_s: breakaway is the simulator's event
    F_n, held = ff(P, eq.FRICTION_EXACT, eq.MODE_SLIP_POS, 1.0, v, 0.0)
    assert not held and F_n == pytest.approx(F_C + F_V * v, rel=1e-15)
    F_n, held = ff(P, eq.FRICTION_EXACT, eq.MODE_SLIP_NEG, 1.0, v, 0.0)
    assert not held and F_n == pytest.approx(-F_C + F_V * v, rel=1e-15)


# --- Karnopp ------------------------------------------------------------------------------


@pytest.mark.parametrize("v", [0.0, 0.5e-4, -0.99e-4])
def test_karnopp_inside_band_saturates_total_force(ff, P, v):
    for F_total, expected in [(1.0, 1.0), (-2.0, -2.0), (F_S, F_S), (3.0, F_S), (-7.0, -F_S)]:
        F_n, held = ff(P, eq.FRICTION_KARNOPP, eq.MODE_AUTO, 1e-4, v, F_total)
        assert F_n == expected and not held  # Karnopp never holds exactly


@pytest.mark.parametrize("v", [1e-4, -1e-4, 2e-4, -0.3])
def test_karnopp_outside_band_is_slip(ff, P, v):
    F_n, held = ff(P, eq.FRICTION_KARNOPP, eq.MODE_AUTO, 1e-4, v, 1.0)
    assert not held and F_n == pytest.approx(slip(v), rel=1e-15)


def test_karnopp_ignores_the_mode(ff, P):
    for mode in (eq.MODE_STICK, eq.MODE_SLIP_POS, eq.MODE_SLIP_NEG):
        assert ff(P, eq.FRICTION_KARNOPP, mode, 1e-4, 0.0, 1.0) == (1.0, False)


# --- smooth and none ----------------------------------------------------------------------


@pytest.mark.parametrize("v", [0.0, 1e-4, -1e-3, 0.5])
def test_smooth(ff, P, v):
    F_n, held = ff(P, eq.FRICTION_SMOOTH, eq.MODE_AUTO, 1e-3, v, 99.0)
    assert not held
    assert F_n == pytest.approx(F_C * math.tanh(v / 1e-3) + F_V * v, rel=1e-15, abs=1e-300)


def test_smooth_is_dissipative_and_tends_to_coulomb(ff, P):
    v = np.linspace(-0.1, 0.1, 2001)
    F = np.array([ff(P, eq.FRICTION_SMOOTH, eq.MODE_AUTO, 1e-3, x, 0.0)[0] for x in v])
    assert np.all(F * v >= 0.0)
    assert ff(P, eq.FRICTION_SMOOTH, eq.MODE_AUTO, 1e-3, 0.05, 0.0)[0] == pytest.approx(slip(0.05), rel=1e-15)


def test_none(ff, P):
    for v, F_total in [(0.0, 1.0), (0.3, -5.0)]:
        assert ff(P, eq.FRICTION_NONE, eq.MODE_STICK, 1.0, v, F_total) == (0.0, False)


def test_exact_slip_law_is_dissipative(ff, P):
    for v in np.linspace(-1, 1, 201):
        if v != 0.0:
            assert ff(P, eq.FRICTION_EXACT, eq.MODE_AUTO, 1.0, v, 0.0)[0] * v > 0.0


# --- stick through crane_rhs: the trolley is held exactly ---------------------------------


def test_crane_rhs_holds_in_stick(crane):
    P = crane.packed()
    I_t = 0.5 / crane.k_tj
    r = eq.crane_rhs(P, eq.FRICTION_EXACT, eq.MODE_AUTO, 1.0, 0.1, 0.2, 0.4, 0.0, 0.3, 0.05, I_t, -0.7)
    gdd, ldd, F_total = eq.stuck_accelerations(P, 0.2, 0.4, 0.3, 0.05, I_t, -0.7)
    assert abs(F_total) <= crane.f_s
    assert r == (0.0, 0.3, 0.05, 0.0, gdd, ldd, F_total, F_total)
    # the same state with a velocity slips, and the accelerations solve the full M q'' = f
    r = eq.crane_rhs(P, eq.FRICTION_EXACT, eq.MODE_AUTO, 1.0, 0.1, 0.2, 0.4, 1e-9, 0.3, 0.05, I_t, -0.7)
    acc = eq.accelerations(P, 0.2, 0.4, 0.3, 0.05, I_t, -0.7, r[6])
    assert r[0] == 1e-9 and r[3:6] == acc and r[6] == pytest.approx(crane.f_c, rel=1e-8)


def test_stick_force_is_consistent_with_full_equations(crane, rng):
    """Feeding F_n = F_total into the full equations gives xi'' = 0 (what 'held' means)."""
    P = crane.packed()
    for _ in range(50):
        g, l, gd, ld = rng.uniform([-1, 0.1, -2, -0.5], [1, 0.7, 2, 0.5])
        I_t, I_h = rng.uniform(-1, 1, 2)
        gdd, ldd, F_total = eq.stuck_accelerations(P, g, l, gd, ld, I_t, I_h)
        xdd, gdd2, ldd2 = eq.accelerations(P, g, l, gd, ld, I_t, I_h, F_total)
        assert abs(xdd) < 1e-12 * (1 + abs(F_total))
        assert gdd2 == pytest.approx(gdd, rel=1e-10, abs=1e-12)
        assert ldd2 == pytest.approx(ldd, rel=1e-10, abs=1e-12)


# --- friction_model and parse_mode -------------------------------------------------------


def test_friction_model():
    assert set(FRICTION_VARIANTS) == {"exact", "karnopp", "smooth", "none"}
    m = friction_model("exact")
    assert m.hybrid and m.code == eq.FRICTION_EXACT
    m = friction_model("karnopp")
    assert not m.hybrid and m.code == eq.FRICTION_KARNOPP and m.reg == DEFAULT_V_BAND == 1e-4
    m = friction_model("smooth", v_smooth=5e-3)
    assert m.code == eq.FRICTION_SMOOTH and m.reg == 5e-3
    assert friction_model("smooth").reg == DEFAULT_V_SMOOTH == 1e-3
    assert friction_model("none").code == eq.FRICTION_NONE
    # the scale of the variant not chosen is not checked
    assert friction_model("smooth", v_band=-1.0).reg == 1e-3


@pytest.mark.parametrize("name", ["Exact", "coulomb", "", None, 1])
def test_friction_model_unknown(name):
    with pytest.raises(ValueError, match=r"unknown friction .*valid: \['exact', 'karnopp', 'smooth', 'none'\]"):
        friction_model(name)


@pytest.mark.parametrize("kw", [dict(friction="karnopp", v_band=0.0), dict(friction="smooth", v_smooth=-1e-3),
                                dict(friction="smooth", v_smooth=math.inf),
                                dict(friction="karnopp", v_band=math.nan)])
def test_friction_model_bad_scale(kw):
    with pytest.raises(ValueError, match="must be finite and > 0"):
        friction_model(**kw)


def test_parse_mode():
    assert parse_mode(None) == eq.MODE_AUTO
    for code, name in MODE_NAMES.items():
        assert parse_mode(name) == code
        assert parse_mode(code) == code
        assert parse_mode(np.int64(code)) == code
        assert parse_mode(float(code)) == code
    for bad in ("slip", "STICK", 3, -2, 1.5, True, False, [0], object()):
        with pytest.raises(ValueError, match="unknown friction mode"):
            parse_mode(bad)


def test_mode_trace_follows_the_friction_law():
    """Slip along a non-zero velocity; at rest (or inside the band) stick iff |F_total| <= f_s."""
    from crane_control.friction import mode_trace

    f_s = 2.3
    v = np.array([0.1, -0.1, 0.0, 0.0, 0.0, 5e-5, -5e-5, 5e-5])
    F = np.array([9.0, -9.0, 1.0, 3.0, -3.0, 1.0, 1.0, -2.4])
    np.testing.assert_array_equal(mode_trace(f_s, v, F), [1, -1, 0, 1, -1, 1, -1, 1])
    np.testing.assert_array_equal(mode_trace(f_s, v, F, band=1e-4), [1, -1, 0, 1, -1, 0, 0, -1])
    with pytest.raises(ValueError, match="same length"):
        mode_trace(f_s, v, F[:3])
