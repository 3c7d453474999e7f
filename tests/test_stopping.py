"""The terminal mode for precise stopping (crane_control.stopping), against independent models."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import crane_control as cc
from crane_control.sampled import encoder_resolution, simulate_sampled
from crane_control.stopping import (
    STOP_HOLD,
    STOP_SERVO,
    PulseStopping,
    design_pulse_stopping,
    new_stopping_state,
    pulse_displacement,
    pulse_pair,
    stopping_step,
)


@pytest.fixture(scope="module")
def rule() -> PulseStopping:
    crane = cc.CraneParameters()
    return design_pulse_stopping(crane, encoder_resolution(crane, 4096))


def _coulomb_block(force: float, coulomb: float, mass: float, width: float) -> float:
    """Travel of a block under ``force`` for ``width``, then Coulomb friction alone until it stops (ODE)."""
    def rhs(t, z):
        drive = force if t < width else 0.0
        return [z[1], (drive - coulomb * math.copysign(1.0, z[1]) if z[1] > 0 else drive - coulomb) / mass]

    stop = lambda t, z: z[1] if t > width else 1.0  # noqa: E731 - an event function
    stop.terminal, stop.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 10.0), [0.0, 0.0], events=stop, rtol=1e-11, atol=1e-14, max_step=width / 50)
    return float(sol.y[0, -1])


@pytest.mark.parametrize("force, coulomb, mass, width", [(4.6, 2.2, 1.13, 0.012), (3.0, 2.9, 0.8, 0.03)])
def test_pulse_displacement_is_the_travel_of_a_block_under_coulomb_friction(force, coulomb, mass, width):
    assert pulse_displacement(force, coulomb, mass, width) == pytest.approx(
        _coulomb_block(force, coulomb, mass, width), rel=1e-6)


def _pendulum_after_steps(offset, rate, omega, steps):
    """The load offset s = x_p - xi of a linear pendulum under instantaneous pivot steps ``[(time, d), ...]``.

    Between steps s'' = -omega^2 s (exact rotation); a step d of the pivot moves s by -d.  Returns (s, s').
    """
    t_now, s, v = 0.0, offset, rate
    for t_step, d in steps:
        dt = t_step - t_now
        s, v = (s * math.cos(omega * dt) + v / omega * math.sin(omega * dt),
                -s * omega * math.sin(omega * dt) + v * math.cos(omega * dt))
        s, t_now = s - d, t_step
    return s, v


@pytest.mark.parametrize("error, offset, rate", [(1e-3, 0.0, 0.0), (6e-4, 2e-4, -1e-3), (-4e-4, -1e-4, 5e-4),
                                                 (2e-3, 3e-4, 2e-3)])
def test_a_pulse_pair_moves_by_the_error_and_leaves_the_pendulum_at_rest(error, offset, rate):
    omega = math.sqrt(9.81 / 0.25)
    d1, wait = pulse_pair(error, offset, rate, omega)
    assert 0.0 <= wait < 2.0 * math.pi / omega
    s, v = _pendulum_after_steps(offset, rate, omega, [(0.0, d1), (wait, error - d1)])
    assert abs(s) < 1e-12 and abs(v / omega) < 1e-12
    if offset == rate == 0.0:  # the zero-vibration shaper: halves half a period apart
        assert d1 == pytest.approx(0.5 * error) and wait == pytest.approx(math.pi / omega)


def _run_rule(rule, Ts, start_error, true_force_ratio, l=0.3, n=8000):
    """The rule on a stuck trolley under a linear pendulum, its pulses travelling ``true_force_ratio`` times
    the model's travel (:func:`pulse_displacement`) as instantaneous steps when they end.

    Returns the trolley errors and swing amplitudes [m] after each pulse, the pulse count and the currents.
    """
    sp, ss = rule.array(Ts), new_stopping_state()
    omega = math.sqrt(rule.g / l)
    x, r, w = -start_error, 0.0, 0.0 + 0.0j  # w: the load's offset phasor s + i s'/omega
    currents, width, errors, swings = [], 0, [], []
    for k in range(n):
        q = math.floor(x / 1e-6) * 1e-6  # a 1 µm reading
        g_hat = -math.asin(w.real / l)
        g_dot_hat = -omega * w.imag / (l * math.cos(g_hat))
        active, current = stopping_step(ss, sp, k, q, r, l, 0.0, g_hat, g_dot_hat)
        currents.append(current if active else math.nan)
        if active and current != 0.0:
            width += 1
        elif width:  # a pulse just ended: the trolley steps by the scaled model travel, the load stays
            force = rule.k_tj * abs(currents[-2])
            step = math.copysign(true_force_ratio * pulse_displacement(force, rule.coulomb, rule.mass, width * Ts),
                                 currents[-2])
            x, w, width = x + step, w - step, 0
            errors.append(r - x)
            swings.append(abs(w))
        w *= complex(math.cos(omega * Ts), -math.sin(omega * Ts))
    return errors, swings, int(ss[11]), np.array(currents)


@pytest.mark.parametrize("ratio", [1.0, 0.8, 1.25])
def test_the_pulses_bring_trolley_and_load_to_rest_at_the_target_without_hunting(rule, ratio):
    l = 0.3
    errors, swings, n_pulses, currents = _run_rule(rule, 1e-3, 0.9e-3, ratio, l)
    assert abs(errors[-1]) <= rule.band
    assert swings[-1] <= rule.swing_tolerance * l + rule.band  # the planned steps leave the pendulum at rest
    assert n_pulses <= rule.max_pulses
    assert np.nanmax(np.abs(currents)) <= rule.current_limit
    # after the last pulse the mode holds zero current: no hunting
    last = np.flatnonzero(np.nan_to_num(currents) != 0.0)[-1]
    assert np.all(currents[last + 1:] == 0.0)


def test_unshaped_pulses_reach_the_band_but_leave_the_swing(rule):
    import dataclasses

    unshaped = dataclasses.replace(rule, shaped=False)
    l = 0.3
    errors, swings, _, _ = _run_rule(unshaped, 1e-3, 0.9e-3, 1.0, l)
    assert abs(errors[-1]) <= rule.band
    assert swings[-1] > 0.5 * 0.9e-3  # one step of the whole error: a swing of about its size


def test_within_the_band_the_mode_holds_zero_current_and_leaves_on_a_new_reference(rule):
    sp, ss = rule.array(1e-3), new_stopping_state()
    for k in range(100):
        active, current = stopping_step(ss, sp, k, 0.2e-4, 0.0, 0.3, 0.0, 0.0, 0.0)
    assert ss[0] == STOP_HOLD and active and current == 0.0
    active, current = stopping_step(ss, sp, 100, 0.2e-4, 0.01, 0.3, 0.0, 0.0, 0.0)
    assert ss[0] == STOP_SERVO and not active


def test_a_large_swing_or_error_is_left_to_the_servo_law(rule):
    sp = rule.array(1e-3)
    for g_hat, q_xi in ((3.0 * rule.swing_band, 0.0), (0.0, 2.0 * rule.exit_band)):
        ss = new_stopping_state()
        for k in range(100):
            active, _ = stopping_step(ss, sp, k, q_xi, 0.0, 0.3, 0.0, g_hat, 0.0)
        assert not active and ss[0] == STOP_SERVO


def test_design_defaults_scale_with_the_crane_and_bad_input_is_refused(rule):
    crane = cc.CraneParameters()
    assert rule.band == pytest.approx(5 * encoder_resolution(crane, 4096)[0])
    assert rule.pulse_current * crane.k_tj == pytest.approx(2 * crane.f_s)
    big = crane.scaled(mass=1000.0, length=10.0)
    large = design_pulse_stopping(big, encoder_resolution(big, 4096))
    assert large.band == pytest.approx(10.0 * rule.band) and large.mass == pytest.approx(1000.0 * rule.mass)
    with pytest.raises(ValueError, match="pulse_current"):
        design_pulse_stopping(crane, encoder_resolution(crane, 4096), pulse_current=0.1)
    with pytest.raises(ValueError, match="resolution"):
        design_pulse_stopping(crane, (0.0, 1e-3))
    with pytest.raises(ValueError, match="exit_band"):
        PulseStopping(**{**rule.__dict__, "exit_band": rule.band})
    with pytest.raises(ValueError, match="stopping"):
        simulate_sampled(cc.paper_scenario(horizon=0.05), stopping="creep")


@pytest.mark.slow
def test_the_paper_transfer_on_encoders_stops_without_hunting():
    with_mode = simulate_sampled(None, "scheduled")
    without = simulate_sampled(None, "scheduled", stopping=None)
    m, m0 = cc.metrics(with_mode), cc.metrics(without)
    assert m["switches_after_settling"] <= 10 < m0["switches_after_settling"]
    assert m["final_error"] <= 0.3e-3 and m["residual_swing"] <= 2.1e-3
    assert m["current_rms_after_settling"] < m0["current_rms_after_settling"]
    assert m["settling_time"] == m0["settling_time"]  # the mode starts after the transfer
