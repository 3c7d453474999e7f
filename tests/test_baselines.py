"""Tests of the standard baselines: LQR servo, ZVD shaper, Coulomb feedforward."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
import scipy.linalg as sla

from crane_control import CraneParameters, PositionReference, servo_ss
from crane_control.baselines import (
    DEFAULT_FF_V_BAND,
    ShapedReference,
    coulomb_feedforward,
    coulomb_ff_current,
    lqr_integral_gain,
    lqr_weights,
    reference_rate,
    zvd_reference,
    zvd_shaper,
)
from crane_control.blocks import reference_generator
from crane_control.gains import ServoGain

# --- LQR -------------------------------------------------------------------------------------


def test_lqr_gain_is_ct_lqr_on_the_servo_model_with_the_package_sign():
    Q, R = lqr_weights()
    sys = servo_ss(l=0.4)
    K_ct, _, _ = ct.lqr(sys.A, sys.B[:, :1], Q, R)
    gain = lqr_integral_gain()
    assert isinstance(gain, ServoGain)
    np.testing.assert_allclose(gain.K, -K_ct, rtol=1e-8)


def test_lqr_gain_solves_the_riccati_equation_independently():
    p = CraneParameters().scaled(mass=3.0, length=2.0)
    Q = np.diag([10.0, 5.0, 1.0, 1.0, 20.0])
    R = np.array([[0.3]])
    gain = lqr_integral_gain(p, l=0.9, Q=Q, R=R, l_range=(0.2, 1.4))
    sys = servo_ss(p, 0.9)
    A, B = sys.A, sys.B[:, :1]
    X = sla.solve_continuous_are(A, B, Q, R)
    np.testing.assert_allclose(gain.K, -np.linalg.solve(R, B.T @ X), rtol=1e-8)
    # u = K x_s closes the loop as A + B K: Hurwitz at the design length
    assert np.all(np.linalg.eigvals(A + B @ gain.K).real < 0)


def test_lqr_default_is_stable_over_the_whole_default_rope_range():
    gain = lqr_integral_gain()
    for l in np.linspace(0.1, 0.7, 31):
        sys = servo_ss(l=l)
        assert np.all(np.linalg.eigvals(sys.A + sys.B[:, :1] @ gain.K).real < -0.1), l


def test_lqr_weights_are_bryson_and_scale_with_the_crane():
    Q, R = lqr_weights()
    assert Q[0, 0] == pytest.approx(1 / 0.05**2) and Q[1, 1] == pytest.approx(1 / 0.05**2)
    assert Q[2, 2] == pytest.approx(1 / 0.1**2) and Q[3, 3] == pytest.approx(1 / 0.05**2)
    assert R[0, 0] == pytest.approx(1.0)
    # a crane scaled by (mass 10, length 4) over a 4x range: the state weights scale as the
    # states (lengths x4, times x2), so with the same current weight (currents are invariant
    # under this scaling: forces and k_tj both x10) the loop is the scaled one, poles / 2
    p = CraneParameters().scaled(mass=10.0, length=4.0)
    g1 = lqr_integral_gain()
    g4 = lqr_integral_gain(p, l_range=(0.4, 2.8), R=R)
    e1 = np.sort_complex(np.linalg.eigvals(servo_ss(l=0.4).A + servo_ss(l=0.4).B[:, :1] @ g1.K))
    s4 = servo_ss(p, 1.6)
    e4 = np.sort_complex(np.linalg.eigvals(s4.A + s4.B[:, :1] @ g4.K))
    np.testing.assert_allclose(e4, e1 / 2.0, rtol=1e-6, atol=1e-9)


def test_lqr_rejects_bad_weights():
    with pytest.raises(ValueError, match="Q must be 5x5"):
        lqr_integral_gain(Q=np.eye(4))
    with pytest.raises(ValueError, match="rope length"):
        lqr_integral_gain(l=-1.0)


# --- ZVD -------------------------------------------------------------------------------------


def _residual(amps, times, omega, zeta):
    """Residual vibration of a damped mode after the impulse sequence (Singer & Seering)."""
    wd = omega * math.sqrt(1 - zeta**2)
    tn = times[-1]
    c = sum(a * math.exp(-zeta * omega * (tn - t)) * math.cos(wd * t) for a, t in zip(amps, times, strict=True))
    s = sum(a * math.exp(-zeta * omega * (tn - t)) * math.sin(wd * t) for a, t in zip(amps, times, strict=True))
    return math.hypot(c, s)


@pytest.mark.parametrize("omega, zeta", [(4.95, 0.0), (1.0, 0.05), (10.0, 0.3)])
def test_zvd_impulses_follow_the_formulas_and_cancel_the_mode(omega, zeta):
    amps, times = zvd_shaper(omega, zeta)
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    np.testing.assert_allclose(amps, np.array([1, 2 * K, K**2]) / (1 + K) ** 2, rtol=1e-14)
    assert amps.sum() == pytest.approx(1.0, abs=1e-14)
    T_d = 2 * math.pi / (omega * math.sqrt(1 - zeta**2))
    np.testing.assert_allclose(times, [0.0, T_d / 2, T_d], rtol=1e-14)
    # independent check: zero residual and zero derivative of the residual in omega
    assert _residual(amps, times, omega, zeta) < 1e-12
    h = 1e-4 * omega
    slope = (_residual(amps, times, omega + h, zeta) - _residual(amps, times, omega - h, zeta)) / (2 * h)
    assert abs(slope) < 1e-6
    # while a 20 % frequency error leaves a small but nonzero residual
    assert 1e-4 < _residual(amps, times, 1.2 * omega, zeta) < 0.2


def test_zvd_rejects_bad_input():
    with pytest.raises(ValueError, match="omega"):
        zvd_shaper(0.0)
    with pytest.raises(ValueError, match="zeta"):
        zvd_shaper(1.0, 1.0)


def test_shaped_reference_is_the_impulse_convolution():
    base = PositionReference()
    ref = zvd_reference()
    amps, times = zvd_shaper(math.sqrt(CraneParameters().g / 0.4))
    t = np.linspace(-0.5, 6.0, 53)
    expect = sum(a * base(np.maximum(t - ti, 0.0)) * (t - ti > 0) for a, ti in zip(amps, times, strict=True))
    np.testing.assert_allclose(ref(t), expect, rtol=1e-12, atol=1e-15)
    assert [ref.value(v) for v in t] == pytest.approx(list(expect), rel=1e-12, abs=1e-15)
    assert ref.r_final == pytest.approx(base.r_final)
    assert ref.value(20.0) == pytest.approx(base.r_final, rel=1e-12)
    with pytest.raises(ValueError, match="equal length"):
        ShapedReference(base, (0.5, 0.5), (0.0,))


def test_reference_rate_is_the_derivative():
    for ref in (PositionReference(), zvd_reference()):
        rate = reference_rate(ref)
        for t in (0.1, 0.4, 0.9, 2.0):
            h = 1e-6
            assert rate(t) == pytest.approx((ref.value(t + h) - ref.value(t - h)) / (2 * h), rel=1e-5, abs=1e-9)


# --- Coulomb feedforward ---------------------------------------------------------------------


def test_coulomb_ff_scalar_function():
    f = getattr(coulomb_ff_current, "py_func", coulomb_ff_current)
    for fn in (coulomb_ff_current, f):
        assert fn(0.8, 1e-3, 0.2, 0.0) == 0.8
        assert fn(0.8, 1e-3, -0.2, 5.0) == -0.8  # moving: the motion decides, not the reference
        assert fn(0.8, 1e-3, 0.0, 0.3) == 0.8  # at rest: the commanded direction
        assert fn(0.8, 1e-3, 5e-4, -0.3) == -0.8
        assert fn(0.8, 1e-3, 0.0, 0.0) == 0.0  # nothing commanded, no force


def test_coulomb_feedforward_block():
    p = CraneParameters()
    ff = coulomb_feedforward(p, f_c_nominal=2.0)
    assert ff.input_labels == ["xi_dot", "r_dot"] and ff.output_labels == ["u_ff"]
    i_c = 2.0 / p.k_tj
    assert ff.output(0.0, [], [0.3, 0.0])[0] == pytest.approx(i_c)
    assert ff.output(0.0, [], [-0.3, 0.0])[0] == pytest.approx(-i_c)
    assert ff.output(0.0, [], [0.0, 0.0])[0] == 0.0
    assert ff.output(0.0, [], [0.0, -0.1])[0] == pytest.approx(-i_c)
    # block parameters, with the role prefix
    assert ff.output(0.0, [], [0.3, 0.0], params={"ff_f_c": 1.0})[0] == pytest.approx(1.0 / p.k_tj)
    assert ff.output(0.0, [], [5e-3, 0.0], params={"ff_v_band": 1e-2})[0] == 0.0
    with pytest.raises(KeyError, match="ff_fc"):
        ff.output(0.0, [], [0.3, 0.0], params={"ff_fc": 1.0})
    # default f_c is the nominal crane's, default band DEFAULT_FF_V_BAND
    ff0 = coulomb_feedforward(p)
    assert ff0.output(0.0, [], [2 * DEFAULT_FF_V_BAND, 0.0])[0] == pytest.approx(p.f_c / p.k_tj)
    assert ff0.output(0.0, [], [0.5 * DEFAULT_FF_V_BAND, 0.0])[0] == 0.0
    with pytest.raises(ValueError, match="f_c_nominal"):
        coulomb_feedforward(p, f_c_nominal=-1.0)


def test_shaped_reference_drives_the_package_reference_block():
    """The conventional loop's reference generator accepts the shaped reference as is."""
    ref = zvd_reference()
    gen = reference_generator(position=ref)
    for t in (0.0, 0.3, 0.9, 3.0):
        assert gen.output(t, [], [])[0] == pytest.approx(ref.value(t), rel=1e-14)
