"""CraneParameters: defaults, derived quantities, validation, replace and scaled."""

import dataclasses
import math

import numpy as np
import pytest

from crane_control import equations as eq
from crane_control.parameters import CraneParameters


def test_defaults_match_design_table(crane):
    # DESIGN.md section 5, value by value.
    expected = dict(
        m_p=0.5, m_t=1.0, g=9.81, r_jp=6.35e-3, K_gj=3.71, eta_gj=0.90, eta_mj=0.69,
        K_tj=7.68e-3, J_psi=3.90e-7, r_r=0.01, K_gz=14.0, eta_gz=0.90, eta_mz=0.69,
        K_tz=7.68e-3, J_phi=9.0e-5, f_s=2.3, f_c=2.2, f_v=6.2,
    )
    assert set(expected) == set(CraneParameters.field_names())
    for key, value in expected.items():
        assert getattr(crane, key) == value, key


def test_derived_quantities(crane):
    # The paper's formulas under eqs. (1)-(3), evaluated by hand.
    m_j = 0.5 + 1.0 + 3.90e-7 * 3.71**2 / 6.35e-3**2
    k_tj = 0.90 * 3.71 * 0.69 * 7.68e-3 / 6.35e-3
    m_l = 0.5 + 9.0e-5 / 0.01**2
    k_tl = 0.90 * 14.0 * 0.69 * 7.68e-3 / 0.01
    assert crane.m_j == pytest.approx(m_j, rel=1e-14)
    assert crane.k_tj == pytest.approx(k_tj, rel=1e-14)
    assert crane.m_l == pytest.approx(m_l, rel=1e-14)
    assert crane.k_tl == pytest.approx(k_tl, rel=1e-14)
    # The rounded figures quoted in DESIGN.md.
    assert round(crane.m_j, 3) == 1.633
    assert round(crane.k_tj, 3) == 2.786
    assert round(crane.m_l, 2) == 1.40
    assert round(crane.k_tl, 2) == 6.68


def test_as_dict_and_packed(crane):
    d = crane.as_dict()
    for name in CraneParameters.field_names():
        assert d[name] == getattr(crane, name)
    assert d["m_j"] == crane.m_j and d["k_tl"] == crane.k_tl
    P = crane.packed()
    assert P.dtype == np.float64 and P.shape == (13,)  # nine fields, then servo_rhs's four derived entries
    assert P[eq.P_MJ] == crane.m_j
    assert P[eq.P_MP] == crane.m_p
    assert P[eq.P_ML] == crane.m_l
    assert P[eq.P_G] == crane.g
    assert P[eq.P_KTJ] == crane.k_tj
    assert P[eq.P_KTL] == crane.k_tl
    assert (P[eq.P_FS], P[eq.P_FC], P[eq.P_FV]) == (crane.f_s, crane.f_c, crane.f_v)
    assert P[eq.P_DM] == crane.m_j - crane.m_p and P[eq.P_B0] == crane.k_tj / (crane.m_j - crane.m_p)


def test_frozen(crane):
    with pytest.raises(dataclasses.FrozenInstanceError):
        crane.m_p = 1.0


def test_ints_are_converted_to_float():
    p = CraneParameters(m_p=2)
    assert isinstance(p.m_p, float) and p.m_p == 2.0
    assert isinstance(CraneParameters(m_t=np.float32(1.5)).m_t, float)


@pytest.mark.parametrize("name", CraneParameters.field_names())
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_rejected(name, bad):
    with pytest.raises(ValueError, match=rf"CraneParameters\.{name} must be finite"):
        CraneParameters(**{name: bad})


@pytest.mark.parametrize(
    "name", ["m_p", "m_t", "g", "r_jp", "K_gj", "K_tj", "J_psi", "r_r", "K_gz", "K_tz", "J_phi"]
)
@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_non_positive_rejected(name, bad):
    with pytest.raises(ValueError, match=rf"CraneParameters\.{name} = .* must be > 0"):
        CraneParameters(**{name: bad})


@pytest.mark.parametrize("name", ["eta_gj", "eta_mj", "eta_gz", "eta_mz"])
@pytest.mark.parametrize("bad", [0.0, -0.1, 1.0000001, 2.0])
def test_efficiency_outside_unit_interval_rejected(name, bad):
    with pytest.raises(ValueError, match=rf"CraneParameters\.{name} = .*\(0, 1\]"):
        CraneParameters(**{name: bad})


@pytest.mark.parametrize("name", ["eta_gj", "eta_mj", "eta_gz", "eta_mz"])
def test_efficiency_one_accepted(name):
    assert getattr(CraneParameters(**{name: 1.0}), name) == 1.0


@pytest.mark.parametrize("name", ["f_s", "f_c", "f_v"])
def test_negative_friction_rejected(name):
    with pytest.raises(ValueError, match=rf"CraneParameters\.{name} = .*>= 0"):
        CraneParameters(**{name: -0.1})


def test_zero_friction_accepted():
    p = CraneParameters(f_s=0.0, f_c=0.0, f_v=0.0)
    assert (p.f_s, p.f_c, p.f_v) == (0.0, 0.0, 0.0)


def test_static_below_coulomb_rejected():
    with pytest.raises(ValueError, match=r"f_s = 2\.1 N is below f_c = 2\.2 N"):
        CraneParameters(f_s=2.1)
    assert CraneParameters(f_s=2.2).f_s == 2.2  # f_s == f_c is allowed


@pytest.mark.parametrize("bad", ["1.0", None, True, [1.0], 1 + 0j])
def test_non_real_rejected(bad):
    with pytest.raises(TypeError, match=r"CraneParameters\.m_p must be a real number"):
        CraneParameters(m_p=bad)


def test_replace(crane):
    q = crane.replace(m_p=2.0, f_v=1.0)
    assert q.m_p == 2.0 and q.f_v == 1.0 and q.m_t == crane.m_t
    assert crane.m_p == 0.5  # the original is untouched
    with pytest.raises(KeyError, match=r"unknown CraneParameters field\(s\) \['m_load'\]"):
        crane.replace(m_load=2.0)
    with pytest.raises(ValueError, match=r"CraneParameters\.m_p"):
        crane.replace(m_p=-2.0)  # replace validates, too


def test_scaled_parameters(crane):
    M, L = 1000.0, 10.0
    s = crane.scaled(mass=M, length=L)
    # Masses and forces per ampere scale with M, so all accelerations in m/s^2 agree.
    for name in ("m_j", "m_l", "k_tj", "k_tl", "m_p", "f_s", "f_c", "f_v"):
        assert getattr(s, name) == pytest.approx(M * getattr(crane, name), rel=1e-13), name
    assert s.r_jp == pytest.approx(L * crane.r_jp) and s.r_r == pytest.approx(L * crane.r_r)
    assert s.g == crane.g
    for name in ("eta_gj", "eta_mj", "eta_gz", "eta_mz", "K_gj", "K_gz"):
        assert getattr(s, name) == getattr(crane, name)
    assert crane.scaled() == crane
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="scale factors"):
            crane.scaled(mass=bad)
        with pytest.raises(ValueError, match="scale factors"):
            crane.scaled(length=bad)


def test_scaled_crane_is_dynamically_similar(crane, rng):
    """Lengths x L, masses x M, same g: time scales with sqrt(L).

    With x' = (L xi, gamma, L l, sqrt(L) xi', gamma'/sqrt(L), sqrt(L) l') and the
    same currents, xi'' and l'' [m/s^2] are unchanged and gamma'' is divided by L.
    """
    M, L = 1000.0, 10.0
    P0 = crane.packed()
    P1 = crane.scaled(mass=M, length=L).packed()
    rL = math.sqrt(L)
    for _ in range(20):
        g, l, gd, ld = rng.uniform([-0.5, 0.1, -2, -0.5], [0.5, 0.7, 2, 0.5])
        I_t, I_h, F_n = rng.uniform(-2, 2, size=3)
        a0 = eq.accelerations(P0, g, l, gd, ld, I_t, I_h, F_n)
        a1 = eq.accelerations(P1, g, L * l, gd / rL, rL * ld, I_t, I_h, M * F_n)
        np.testing.assert_allclose(a1, (a0[0], a0[1] / L, a0[2]), rtol=1e-11, atol=1e-12)
