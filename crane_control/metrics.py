"""The scenario metrics (DESIGN.md section 5), defined once.

Everything that reports a number (CLI, notebooks, campaigns, tests) uses
:func:`metrics`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["metrics", "METRIC_NAMES", "METRIC_UNITS", "final_error", "overshoot", "settling_time",
           "residual_swing", "swing_rms", "peak_current", "effort", "ise", "stuck_fraction", "rope_rms"]

METRIC_UNITS = {
    "final_error": "m",
    "overshoot": "m",
    "settling_time": "s",
    "residual_swing": "rad",
    "swing_rms": "rad",
    "peak_current": "A",
    "effort": "A^2 s",
    "ise": "m^2 s",
    "stuck_fraction": "-",
    "rope_rms": "m",
}
METRIC_NAMES = tuple(METRIC_UNITS)


def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def _window(t: np.ndarray, last: float) -> np.ndarray:
    return t >= t[-1] - last - 1e-12


def final_error(t, x_p, r: float, window: float = 1.0) -> float:
    """Mean ``|r - x_p|`` over the last ``window`` seconds [m]."""
    w = _window(t, window)
    return float(np.mean(np.abs(r - x_p[w])))


def overshoot(x_p, r: float) -> float:
    """``max(0, max x_p - r)`` [m] (for a positive target; mirrored for a negative one)."""
    if r >= 0:
        return float(max(0.0, np.max(x_p) - r))
    return float(max(0.0, r - np.min(x_p)))


def settling_time(t, x_p, r: float, band: float = 0.02) -> float:
    """First time after which ``|r - x_p| <= band |r|`` holds for good [s]; ``inf`` if never."""
    tol = band * abs(r)
    outside = np.abs(r - x_p) > tol
    if outside[-1]:
        return math.inf
    if not outside.any():
        return float(t[0])
    last = np.nonzero(outside)[0][-1]
    return float(t[last + 1])


def residual_swing(t, gamma, window: float = 5.0) -> float:
    """``max |gamma|`` over the last ``window`` seconds [rad]."""
    return float(np.max(np.abs(gamma[_window(t, window)])))


def swing_rms(t, gamma, window: float = 5.0) -> float:
    """RMS of ``gamma`` over the last ``window`` seconds [rad]."""
    return float(np.sqrt(np.mean(gamma[_window(t, window)] ** 2)))


def peak_current(I_t) -> float:
    """``max |I_t|`` [A]."""
    return float(np.max(np.abs(I_t)))


def effort(t, I_t) -> float:
    """``int I_t^2 dt`` [A^2 s] (trapezoidal)."""
    return _trapz(np.asarray(I_t) ** 2, t)


def ise(t, y_ref, x_p) -> float:
    """``int (y_ref - x_p)^2 dt`` [m^2 s] (trapezoidal)."""
    return _trapz((np.asarray(y_ref) - x_p) ** 2, t)


def stuck_fraction(t, mode) -> float:
    """Share of the horizon spent in stick mode (``friction_mode == 0``) [-]."""
    mode = np.asarray(mode, dtype=float)
    if np.all(np.isnan(mode)):
        return math.nan
    stuck = (mode == 0).astype(float)
    return _trapz(stuck, t) / float(t[-1] - t[0])


def rope_rms(l, l_ref) -> float:
    """RMS rope-length tracking error [m]."""
    return float(np.sqrt(np.mean((np.asarray(l) - l_ref) ** 2)))


def metrics(response, scenario=None) -> dict[str, float]:
    """All metrics of DESIGN.md section 5 for one closed-loop response.

    Parameters
    ----------
    response : control.TimeResponseData
        From :func:`~crane_control.simulate` (needs outputs ``x_p``,
        ``gamma``, ``I_t``, ``r``, ``l``, ``l_ref`` and ``friction_mode``).
    scenario : Scenario, optional
        Supplies the final target ``r``; by default ``response.scenario``,
        or the last value of the ``r`` output.

    Returns
    -------
    dict
        ``final_error`` [m], ``overshoot`` [m], ``settling_time`` [s],
        ``residual_swing`` [rad], ``swing_rms`` [rad], ``peak_current`` [A],
        ``effort`` [A^2 s], ``ise`` [m^2 s], ``stuck_fraction`` [-],
        ``rope_rms`` [m].

    Notes
    -----
    ``x_p`` is the load position and ``r`` the final target; ``ise`` is
    taken against the time-varying reference ``y_ref`` of eq. (29).
    """
    labels = list(response.output_labels)

    def sig(name):
        if name not in labels:
            raise KeyError(f"the response has no output {name!r}; it has {labels}")
        return np.asarray(response.outputs[labels.index(name)], dtype=float)

    t = np.asarray(response.time, dtype=float)
    scenario = scenario if scenario is not None else getattr(response, "scenario", None)
    y_ref = sig("r")
    r = scenario.r_final if scenario is not None else float(y_ref[-1])
    x_p = sig("x_p")
    gamma = sig("gamma")
    I_t = sig("I_t")
    mode = sig("friction_mode") if "friction_mode" in labels else np.full(t.shape, np.nan)
    return {
        "final_error": final_error(t, x_p, r),
        "overshoot": overshoot(x_p, r),
        "settling_time": settling_time(t, x_p, r),
        "residual_swing": residual_swing(t, gamma),
        "swing_rms": swing_rms(t, gamma),
        "peak_current": peak_current(I_t),
        "effort": effort(t, I_t),
        "ise": ise(t, y_ref, x_p),
        "stuck_fraction": stuck_fraction(t, mode),
        "rope_rms": rope_rms(sig("l"), sig("l_ref")),
    }
