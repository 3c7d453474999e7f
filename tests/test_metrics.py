import math

import control as ct
import numpy as np
import pytest

from crane_control.metrics import METRIC_NAMES, metrics, settling_time, stuck_fraction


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
