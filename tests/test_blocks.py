import control as ct
import numpy as np
import pytest

from crane_control import CraneParameters
from crane_control.blocks import (
    closed_loop,
    current_summer,
    hinf_gain,
    hoist_servo,
    reference_generator,
    servo_augmentation,
)
from crane_control.references import PositionReference, RopeProfile


def test_servo_augmentation_integrates_error_and_passes_states():
    s = servo_augmentation()
    u = np.array([0.3, 0.1, 0.02, -0.5, 0.7, 0.08])  # r, xi, gamma, xi_dot, gamma_dot, x_p
    np.testing.assert_array_equal(s.dynamics(0.0, [1.5], u), [0.3 - 0.08])
    np.testing.assert_array_equal(s.output(0.0, [1.5], u), [0.1, 0.02, -0.5, 0.7, 1.5])
    with pytest.raises(KeyError, match="servo_foo"):
        s.dynamics(0.0, [0.0], u, params={"servo_foo": 1})


def test_hinf_gain_is_a_static_state_space():
    K = np.array([[-1.0, 2.0, -3.0, 4.0, 5.0]])
    g = hinf_gain(K)
    assert isinstance(g, ct.StateSpace) and g.nstates == 0
    x = np.array([0.1, -0.2, 0.3, 0.4, 0.5])
    assert np.ravel(g.output(0, [], x))[0] == pytest.approx(float((K @ x)[0]))
    with pytest.raises(ValueError, match="5 entries"):
        hinf_gain(np.ones(4))
    with pytest.raises(ValueError, match="finite"):
        hinf_gain(np.array([np.nan, 0, 0, 0, 0]))


def test_current_summer_signs():
    s = current_summer(adaptive=True)
    assert s.output(0, [], [2.0, 0.5])[0] == pytest.approx(1.5)


def test_hoist_servo_holds_the_load_and_gives_pd_dynamics():
    p = CraneParameters()
    h = hoist_servo(p, omega=10.0, zeta=0.7)
    # at the reference and at rest: pure gravity compensation, k_tl I_h = -m_p g
    I_h = h.output(0, [], [0.4, 0.0, 0.4, 0.0, 0.0])[0]
    assert p.k_tl * I_h == pytest.approx(-p.m_p * p.g)
    # an error of 1 cm gives the PD acceleration omega^2 e (times m_l)
    I_h2 = h.output(0, [], [0.39, 0.0, 0.4, 0.0, 0.0])[0]
    assert p.k_tl * (I_h2 - I_h) == pytest.approx(p.m_l * 100 * 0.01)
    with pytest.raises(ValueError, match="omega"):
        hoist_servo(p, omega=-1.0)


def test_reference_generator_outputs():
    ref = reference_generator(PositionReference(0.5, 8.33), RopeProfile(0.6, 0.3, 0.0, 2.0))
    y = ref.output(1.0, [], [])
    assert y[0] == pytest.approx(0.5 * (1 - np.exp(-8.33)))
    l, ld, ldd = RopeProfile(0.6, 0.3, 0.0, 2.0).value(1.0)
    np.testing.assert_allclose(y[1:], [l, ld, ldd])


def test_closed_loop_rejects_unknown_method():
    with pytest.raises(ValueError, match="unknown method"):
        closed_loop(method="optimal")
