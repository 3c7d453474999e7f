import math

import control as ct
import numpy as np
import pytest

from crane_control.metrics import METRIC_NAMES, METRIC_UNITS, effort, ise, metrics, settling_time, stuck_fraction
from crane_control.response import CraneResponse


def _response(t, x_p, gamma, I_t, mode, r_final=0.6):
    y_ref = r_final * (1 - np.exp(-8.33 * t**3))
    l = 0.4 + 0 * t
    outs = np.vstack([x_p, gamma, I_t, y_ref, l, l + 0.01, mode])
    return ct.TimeResponseData(t, outs, output_labels=["x_p", "gamma", "I_t", "r", "l", "l_ref", "friction_mode"],
                               issiso=False)


def test_metrics_analytic_values():
    t = np.linspace(0, 10, 10001)
    x_p = 0.6 * (1 - np.exp(-t))          # first-order approach, no overshoot
    gamma = 0.01 * np.sin(2 * np.pi * t)  # amplitude 0.01 rad throughout
    I_t = np.full_like(t, 2.0)
    mode = np.where(t < 2.5, 0.0, 1.0)
    m = metrics(_response(t, x_p, gamma, I_t, mode))
    assert set(m) == set(METRIC_NAMES)
    assert m["switches_after_settling"] == 0  # a TimeResponseData without switch_times: no switches
    # mean |r - x_p| over [9, 10] = 0.6 (e^-9 - e^-10)
    assert m["final_error"] == pytest.approx(0.6 * (math.exp(-9) - math.exp(-10)), rel=1e-4)
    assert m["overshoot"] == 0.0
    assert m["settling_time"] == pytest.approx(math.log(50), abs=1e-3)  # e^-t = 0.02
    assert m["residual_swing"] == pytest.approx(0.01, rel=1e-6)
    assert m["swing_rms"] == pytest.approx(0.01 / math.sqrt(2), rel=1e-3)
    assert m["peak_current"] == 2.0
    assert m["effort"] == pytest.approx(40.0, rel=1e-9)
    assert m["stuck_fraction"] == pytest.approx(0.25, abs=1e-3)
    assert m["rope_rms"] == pytest.approx(0.01, rel=1e-9)


def test_overshoot_and_never_settling():
    t = np.linspace(0, 10, 1001)
    x_p = 0.7 + 0 * t
    m = metrics(_response(t, x_p, 0 * t, 0 * t, 0 * t))
    assert m["overshoot"] == pytest.approx(0.1)
    assert m["settling_time"] == math.inf
    assert settling_time(t, 0.6 + 0 * t, 0.6) == 0.0


def test_stuck_fraction_nan_without_modes_and_missing_signal_error():
    t = np.linspace(0, 1, 11)
    assert math.isnan(stuck_fraction(t, np.full(11, np.nan)))
    resp = ct.TimeResponseData(t, np.vstack([t]), output_labels=["x_p"], issiso=False)
    with pytest.raises(KeyError, match="has no output"):
        metrics(resp)


def _crane_response(t, x_p, I_t, mode, switch_times=(), success=True, r_final=0.6):
    y_ref = r_final * (1 - np.exp(-8.33 * t**3))
    outs = np.vstack([x_p, 0 * t, I_t, y_ref, 0.4 + 0 * t, 0.4 + 0 * t])
    return CraneResponse(t, outs, output_labels=["x_p", "gamma", "I_t", "r", "l", "l_ref"], friction_mode=mode,
                         switch_times=switch_times, success=success, message="" if success else "diverged")


def test_failed_run_gives_nan_metrics_not_a_perfect_score():
    t = np.linspace(0, 10, 1001)
    resp = _crane_response(t, 0 * t, 0 * t, 0 * t, success=False)  # what a run that stopped at once leaves
    m = metrics(resp)
    assert set(m) == set(METRIC_NAMES) and all(math.isnan(v) for v in m.values())


def test_friction_mode_attribute_and_legacy_output_row_agree():
    t = np.linspace(0, 10, 10001)
    mode = np.where(t < 2.5, 0.0, 1.0)
    x_p = 0.6 * (1 - np.exp(-t))
    new = metrics(_crane_response(t, x_p, 0 * t + 1, mode))
    old = metrics(_response(t, x_p, 0 * t, 0 * t + 1, mode))
    assert new["stuck_fraction"] == pytest.approx(0.25, abs=1e-3) == old["stuck_fraction"]
    assert math.isnan(metrics(_crane_response(t, x_p, 0 * t + 1, None))["stuck_fraction"])


def test_hunting_metrics_after_settling():
    """x_p settles at t_s = ln 50; after it the current is a sine of amplitude 0.5 A and the mode switches
    at 3 of 5 listed times."""
    t = np.linspace(0, 20, 200001)
    x_p = 0.6 * (1 - np.exp(-t))
    t_s = math.log(50)
    I_t = np.where(t >= t_s, 0.5 * np.sin(2 * np.pi * t), 3.0)  # 3 A before settling must not count
    switches = [1.0, 2.0, t_s + 0.5, 10.0, 15.0]
    m = metrics(_crane_response(t, x_p, I_t, np.ones_like(t), switch_times=switches))
    assert m["settling_time"] == pytest.approx(t_s, abs=1e-3)
    assert m["switches_after_settling"] == 3
    assert m["peak_current_after_settling"] == pytest.approx(0.5, rel=1e-6)
    # RMS of a sine over ~16 periods: 0.5/sqrt(2), up to the partial period
    assert m["current_rms_after_settling"] == pytest.approx(0.5 / math.sqrt(2), rel=5e-3)
    assert m["peak_current"] == 3.0
    # never settling: the after-settling metrics do not exist
    never = metrics(_crane_response(t, 0.7 + 0 * t, I_t, np.ones_like(t), switch_times=switches))
    assert never["settling_time"] == math.inf
    assert all(math.isnan(never[k]) for k in ("switches_after_settling", "current_rms_after_settling",
                                              "peak_current_after_settling"))
    assert METRIC_UNITS["current_rms_after_settling"] == "A" and METRIC_UNITS["switches_after_settling"] == "-"


def test_integrals_are_the_trapezoidal_rule():
    t = np.array([0.0, 1.0, 3.0])
    assert effort(t, np.array([1.0, 2.0, 0.0])) == pytest.approx(0.5 * (1 + 4) * 1 + 0.5 * (4 + 0) * 2)
    assert ise(t, np.array([1.0, 1.0, 1.0]), np.array([0.0, 1.0, 2.0])) == pytest.approx(0.5 + 1.0)


def test_trapezoid_is_scipys_float_for_float():
    """The metrics' own trapezoidal rule gives scipy.integrate.trapezoid's float exactly (uneven steps too)."""
    from scipy.integrate import trapezoid

    from crane_control.metrics import _trapezoid

    rng = np.random.default_rng(7)
    for n in (2, 3, 17, 2001, 4096):
        t = np.cumsum(rng.uniform(1e-4, 1e-2, n))
        y = rng.normal(size=n) * 10.0 ** rng.uniform(-6, 3)
        assert _trapezoid(y, t) == float(trapezoid(y, t))
