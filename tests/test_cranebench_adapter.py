"""Tests of the cranebench adapter: the mapping, the controller states, a short paired campaign."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cranebench import METRIC_HASH, lhs_design, run_campaign
from cranebench.controllers import BASELINES
from cranebench.plants.planar import PlanarCrane, PlanarParams
from cranebench.reference import Manoeuvre
from cranebench.runner import Campaign
from scipy.integrate import solve_ivp

from crane_control import equations as eq
from crane_control.cranebench_adapter import (
    PackageController,
    all_controllers,
    bench_scale,
    crane_parameters,
    design_for_bench,
    hoisting_manoeuvre,
    rope_range,
    scaled_limits,
)
from crane_control.gains import ServoGain
from crane_control.hinf import HinfLimits

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def designs():
    return design_for_bench()


def test_mapped_parameters_make_the_package_equations_equal_cranebench_dynamics():
    pp = dataclasses.replace(PlanarParams(), c_theta=0.0, b_l=0.0)  # the terms the package does not model
    plant = PlanarCrane(pp)
    P = eq.pack_parameters(crane_parameters(pp))
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = np.array([rng.normal(), rng.uniform(5, 20), rng.uniform(-0.5, 0.5),
                      rng.normal(), rng.normal(), rng.normal()])
        u = rng.uniform(-3e4, 3e4, size=2)
        u[1] -= 4e4
        d = plant.dynamics(0.0, x, u, np.zeros(3))
        xi_dd, g_dd, l_dd = eq.accelerations(P, -x[2], x[1], -x[5], x[4], u[0], u[1], pp.b_x * x[3])
        np.testing.assert_allclose([xi_dd, l_dd, -g_dd], d[3:], rtol=1e-9, atol=1e-9)  # [x, l, theta]


def test_mapping_values():
    p = crane_parameters()
    pp = PlanarParams()
    assert p.k_tj == pytest.approx(1.0) and p.k_tl == pytest.approx(1.0)
    assert p.m_j == pytest.approx(pp.m_trolley + pp.m_payload, rel=1e-12)
    assert p.m_l == pytest.approx(pp.m_payload + pp.m_winch)
    assert (p.f_v, p.f_c, p.f_s) == (pp.b_x, 0.0, 0.0)
    with pytest.raises(TypeError, match="PlanarParams"):
        crane_parameters(p)


def test_rope_range_covers_the_design_and_the_hoisting():
    lo, hi = rope_range([Manoeuvre(), hoisting_manoeuvre()])
    l0 = PlanarParams().l0
    assert lo <= 0.75 * l0 and hi >= 1.25 * l0 + l0 / 3
    assert (lo, hi) == (8.0, 20.0)
    assert rope_range(Manoeuvre())[1] < hi
    with pytest.raises(ValueError, match="rope"):
        rope_range(Manoeuvre(hoist=-20.0))


def test_scaled_limits_follow_sqrt_g_over_l():
    k = bench_scale((8.0, 20.0))
    assert k == pytest.approx(math.sqrt(math.sqrt(0.07) / math.sqrt(160.0)))
    assert bench_scale((0.1, 0.7)) == pytest.approx(1.0)
    lim = scaled_limits((8.0, 20.0))
    base = HinfLimits()
    assert lim.decay_rate == pytest.approx(base.decay_rate * k)
    assert lim.max_pole_speed == pytest.approx(base.max_pole_speed * k)
    assert lim.cone_angle == base.cone_angle


def test_designs_are_certified_over_the_bench_rope_range(designs):
    assert designs.l_range == (8.0, 20.0)
    for l in np.linspace(*designs.l_range, 25):
        assert designs.hinf.limits.region_contains(designs.hinf.poles(l))
    assert designs.mrac.certificate.ok


def _frozen_run(ctrl, man, x, times):
    plant = PlanarCrane()
    ctrl.reset(plant, man)
    for t in times:
        u = ctrl(t, x)
    return u


def test_servo_integrator_is_the_exact_integral_of_the_error(designs):
    """With the plant held still, x_e(T) = ∫ r dt - y T (quintic r: RK4 substeps are exact)."""
    man = Manoeuvre()
    ctrl = PackageController(designs.hinf, designs.params)
    x = np.array([0.7, 12.0, 0.02, 0.0, 0.0, 0.0])
    T = 10.0
    _frozen_run(ctrl, man, x, np.arange(0.0, T + 1e-9, 0.01))
    y = 0.7 + 12.0 * math.sin(0.02)  # payload position xi - l sin(gamma), gamma = -theta
    u = np.clip(T / man.t_ramp, 0, 1)
    int_r = man.distance * man.t_ramp * (2.5 * u**4 - 3.0 * u**5 + u**6)  # ∫ of the quintic
    assert ctrl.states["x_e"][0] == pytest.approx(int_r - y * T, rel=1e-9)
    # the command is K x_s (the package's sign convention), force = current (k_tj = 1)
    xs = np.array([0.7, -0.02, 0.0, 0.0, ctrl.states["x_e"][0]])
    out = ctrl(T, x)
    assert out[0] == pytest.approx(float((designs.hinf.K @ xs)[0]), rel=1e-9)


def test_mrac_states_match_a_tight_ode_solution(designs):
    """x_e, x_r and W_hat after 2 s of held measurement equal solve_ivp at rtol 1e-11."""
    man = Manoeuvre()
    ctrl = PackageController(designs.hinf, designs.params, mrac=designs.mrac, substeps=8)
    x = np.array([0.3, 14.0, -0.01, 0.2, 0.0, 0.05])
    _frozen_run(ctrl, man, x, np.arange(0.0, 2.0 + 1e-9, 0.01))
    meas = ctrl._measure(x)
    sol = solve_ivp(lambda t, z: ctrl._rates(t, z, meas), (0.0, 2.0), np.zeros(9), rtol=1e-11, atol=1e-12,
                    method="DOP853")
    z = np.concatenate([ctrl.states["x_e"], ctrl.states["x_r"], ctrl.states["W_hat"]])
    np.testing.assert_allclose(z, sol.y[:, -1], rtol=1e-6, atol=1e-9 * np.abs(sol.y[:, -1]).max())
    # the adaptive law's own sign: W_hat moved from zero
    assert np.any(ctrl.states["W_hat"] != 0.0)


def test_bare_array_gain_is_refused_and_scheduled_gain_is_used(designs):
    with pytest.raises(TypeError, match="ambiguous"):
        PackageController(np.asarray(designs.hinf.K), designs.params)

    class Scheduled:
        def K_at(self, l):
            return designs.hinf.K * (l / 12.0)

    ctrl = PackageController(Scheduled(), designs.params)
    x = np.array([1.0, 12.0, 0.0, 0.0, 0.0, 0.0])
    ctrl.reset(PlanarCrane(), Manoeuvre())
    u12 = ctrl(0.0, x)[0]
    x[1] = 24.0
    ctrl.reset(PlanarCrane(), Manoeuvre())
    assert ctrl(0.0, x)[0] == pytest.approx(2.0 * u12)
    assert PackageController(ServoGain(designs.hinf.K), designs.params).name == "conventional"


@pytest.mark.slow
@pytest.mark.parametrize("man", [Manoeuvre(), hoisting_manoeuvre()], ids=["default", "hoisting"])
def test_short_paired_campaign_every_controller(designs, man, tmp_path):
    ctrls = all_controllers(designs)
    assert list(ctrls) == list(BASELINES) + ["conventional", "proposed"]
    camp = Campaign(name="short", manoeuvre=man, controllers=ctrls)
    packed = run_campaign(camp, lhs_design(n=2), outdir=tmp_path, progress=False)
    ledger = (tmp_path / "short_ledger.json").read_text(encoding="utf-8")
    assert METRIC_HASH in ledger
    for name, metrics in packed.items():
        for key, values in metrics.items():
            assert values.shape == (2,) and np.all(np.isfinite(values)), (name, key, values)
    for name in ("conventional", "proposed"):
        assert np.all(packed[name]["peak_swing"] <= camp.swing_bound_deg), packed[name]["peak_swing"]
        assert np.all(packed[name]["bound_ok"] == 1.0)
        # the load arrives (within 0.5 m of 20 m over the last 5 s) even though the servo lags
        assert np.all(packed[name]["final_pos_err"] < 0.5)


def test_the_package_does_not_import_cranebench():
    """cranebench is an optional extra: ``import crane_control`` must not pull it in."""
    code = "import sys, crane_control; assert 'cranebench' not in sys.modules, 'cranebench imported'"
    subprocess.run([sys.executable, "-c", code], check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
