"""Tests of the sampled controller with quantised encoders (sampled.py).

The sampled loop with exact measurements is pinned to the continuous-time
interconnection of the same blocks (scheduled_mrac.scheduled_loop): the
difference must shrink with the sampling period (a zero-order hold is a
first-order approximation).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from crane_control.lpv import design_lpv
from crane_control.parameters import CraneParameters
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
    x_ref = np.asarray(ref.outputs[list(ref.output_labels).index("x_p")])
    errors = []
    for Ts in (2e-3, 1e-3):
        run = simulate_sampled(scenario, "scheduled", d, m, Ts=Ts, counts=None, tau_v=0.0)
        r = run.response
        x = np.interp(scenario.timepts, r.time, r.outputs[list(r.output_labels).index("x_p")])
        errors.append(float(np.abs(x - x_ref).max()))
    assert errors[1] < 0.7 * errors[0]  # first order in Ts
    assert errors[1] < 0.01 * np.abs(x_ref).max()
