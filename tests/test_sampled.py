"""Tests of the sampled controller with quantised encoders (sampled.py).

The sampled loop with exact measurements is pinned to the continuous-time
interconnection of the same blocks (scheduled_mrac.scheduled_loop): the
difference must shrink with the sampling period (a zero-order hold is a
first-order approximation).
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np
import pytest

from crane_control.lpv import design_lpv
from crane_control.parameters import CraneParameters
from crane_control.response import CraneResponse
from crane_control.sampled import encoder_resolution, simulate_sampled
from crane_control.scenario import paper_scenario
from crane_control.scheduled_mrac import design_scheduled_mrac, scheduled_loop
from crane_control.simulate import initial_state


def test_encoder_resolution():
    p = CraneParameters()
    dxi, dgam = encoder_resolution(p, 4096)
    assert dxi == pytest.approx(2 * math.pi * p.r_jp / 4096)
    assert dgam == pytest.approx(2 * math.pi / 4096)
    with pytest.raises(ValueError, match="counts"):
        encoder_resolution(p, 1)


@pytest.mark.slow
def test_sampled_loop_converges_to_the_continuous_loop():
    scenario = paper_scenario(horizon=0.8, friction="smooth", n_points=161)
    d = design_lpv(certify=False)
    m = design_scheduled_mrac(d, adaptation_time=0.1)
    loop = scheduled_loop(scenario, d, m)
    ref = ct.input_output_response(loop, scenario.timepts, 0.0, initial_state(loop, scenario),
                                   solve_ivp_kwargs={"rtol": 1e-9, "atol": 1e-11, "max_step": 1e-3})
    x_ref = np.asarray(ref.outputs["x_p"])
    errors = []
    for Ts in (2e-3, 1e-3):
        r = simulate_sampled(scenario, "scheduled", d, m, Ts=Ts, counts=None, tau_v=0.0)
        assert isinstance(r, CraneResponse) and r.success, r.message
        assert r.engine == "sampled" and r.method == "scheduled"
        assert np.all(np.isnan(r.friction_mode)) and r.switch_times.size == 0  # smooth friction has no modes
        x = np.interp(scenario.timepts, r.time, r.outputs["x_p"])
        errors.append(float(np.abs(x - x_ref).max()))
    assert errors[1] < 0.7 * errors[0]  # first order in Ts
    assert errors[1] < 0.01 * np.abs(x_ref).max()


def test_bad_input_is_refused():
    scenario = paper_scenario(horizon=0.01)
    d = design_lpv(certify=False)
    m = design_scheduled_mrac(d)
    with pytest.raises(ValueError, match="Ts"):
        simulate_sampled(scenario, "scheduled", d, m, Ts=0.0)
    with pytest.raises(ValueError, match="tau_v"):
        simulate_sampled(scenario, "scheduled", d, m, tau_v=-1.0)
    with pytest.raises(ValueError, match="method"):
        simulate_sampled(scenario, "conventional", d, m)
    with pytest.raises(TypeError, match="scheduled"):
        simulate_sampled(scenario, "scheduled", d, None)


def test_a_diverging_sampled_loop_reports_failure():
    # a gain of the wrong sign drives the trolley away: success=False with the reason, not an exception
    scenario = paper_scenario(horizon=3.0)
    d = design_lpv(certify=False)
    m = design_scheduled_mrac(d)
    bad = dataclasses.replace(d, _Y_scaled=d._Y_scaled.scale(-1.0))
    r = simulate_sampled(scenario, "scheduled", bad, m, counts=None, tau_v=0.0)
    assert not r.success and "sampled scheduled" in r.message
    assert np.isnan(r.outputs["x_p"][-1])


def test_exact_friction_modes_and_switches_are_recorded():
    scenario = paper_scenario(horizon=0.6)
    d = design_lpv(certify=False)
    m = design_scheduled_mrac(d, adaptation_time=0.1)
    r = simulate_sampled(scenario, "scheduled", d, m, counts=None, tau_v=0.0)
    assert r.success, r.message
    assert set(np.unique(r.friction_mode)) <= {-1.0, 0.0, 1.0}
    assert r.friction_mode[0] == 0.0 and np.any(r.friction_mode != 0.0)  # starts stuck, breaks away
    # every change of mode between samples is among the recorded switches, in order
    changes = np.count_nonzero(np.diff(r.friction_mode))
    assert 1 <= changes <= r.switch_times.size == r.switch_modes.size
    assert np.all(np.diff(r.switch_times) >= 0)
    assert set(r.switch_modes) <= {-1, 0, 1}
