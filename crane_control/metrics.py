"""The scenario metrics, defined once.

Everything that reports a number (CLI, notebooks, campaigns, tests) uses
:func:`metrics`.  Every metric is an error, a cost, a duration or a count:
lower is better for all of them.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["metrics", "METRIC_NAMES", "METRIC_UNITS", "final_error", "overshoot", "settling_time",
           "residual_swing", "swing_rms", "peak_current", "effort", "ise", "stuck_fraction", "rope_rms",
           "switches_after", "current_rms_after", "peak_current_after"]

#: Unit of every metric, in the order of :data:`METRIC_NAMES`.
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
    "switches_after_settling": "-",
    "current_rms_after_settling": "A",
    "peak_current_after_settling": "A",
}
#: The metric names, in report order.
METRIC_NAMES = tuple(METRIC_UNITS)


def _trapezoid(y, t) -> float:
    """The trapezoidal rule ``sum((t[1:] - t[:-1]) (y[1:] + y[:-1]) / 2)``, for 1-D ``y`` and ``t``.

    The arithmetic of :func:`scipy.integrate.trapezoid` for this case, so
    the same float (pinned by a test), without its array-namespace
    dispatch, which costs more than the sum on a campaign's runs.
    """
    y = np.asarray(y, dtype=float)
    t = np.asarray(t, dtype=float)
    return float(np.sum((t[1:] - t[:-1]) * (y[1:] + y[:-1]) / 2.0))


def _window(t: np.ndarray, last: float) -> np.ndarray:
    return t >= t[-1] - last - 1e-12


def final_error(t, x_p, r: float, window: float = 1.0) -> float:
    """Mean ``|r - x_p|`` over the last ``window`` seconds [m].

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.metrics import final_error
    >>> t = np.linspace(0.0, 10.0, 101)
    >>> x_p = np.where(t < 5.0, 0.0, 0.55)  # stuck 5 cm short of the 0.6 m target
    >>> print(f"{final_error(t, x_p, 0.6):.3f} m")
    0.050 m
    """
    w = _window(t, window)
    return float(np.mean(np.abs(r - x_p[w])))


def overshoot(x_p, r: float) -> float:
    """``max(0, max x_p - r)`` [m] (for a positive target; mirrored for a negative one).

    Examples
    --------
    >>> from crane_control.metrics import overshoot
    >>> print(f"{overshoot([0.0, 0.65, 0.6], 0.6):.2f} m")
    0.05 m
    >>> overshoot([0.0, -0.2, -0.3], -0.25)  # a negative target: mirrored
    0.05...
    """
    if r >= 0:
        return float(max(0.0, np.max(x_p) - r))
    return float(max(0.0, r - np.min(x_p)))


def settling_time(t, x_p, r: float, band: float = 0.02) -> float:
    """First time after which ``|r - x_p| <= band |r|`` holds for good [s]; ``inf`` if never.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.metrics import settling_time
    >>> t = np.linspace(0.0, 10.0, 101)
    >>> settling_time(t, 0.6 * (1.0 - np.exp(-t)), 0.6)  # inside the 2 % band from t = ln 50 s
    4.0
    >>> settling_time(t, np.full_like(t, 0.5), 0.6)
    inf
    """
    tol = band * abs(r)
    outside = np.abs(r - x_p) > tol
    if outside[-1]:
        return math.inf
    if not outside.any():
        return float(t[0])
    last = np.nonzero(outside)[0][-1]
    return float(t[last + 1])


def residual_swing(t, gamma, window: float = 5.0) -> float:
    """``max |gamma|`` over the last ``window`` seconds [rad].

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.metrics import residual_swing
    >>> t = np.linspace(0.0, 10.0, 101)
    >>> gamma = 0.01 * np.exp(-0.2 * t) * np.cos(2 * np.pi * t)
    >>> print(f"{1e3 * residual_swing(t, gamma):.2f} mrad")  # its peak at t = 5 s
    3.68 mrad
    """
    return float(np.max(np.abs(gamma[_window(t, window)])))


def swing_rms(t, gamma, window: float = 5.0) -> float:
    """RMS of ``gamma`` over the last ``window`` seconds [rad].

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.metrics import swing_rms
    >>> t = np.linspace(0.0, 10.0, 101)
    >>> print(f"{1e3 * swing_rms(t, 0.01 * np.sin(2 * np.pi * t)):.2f} mrad")
    7.00 mrad
    """
    return float(np.sqrt(np.mean(gamma[_window(t, window)] ** 2)))


def peak_current(I_t) -> float:
    """``max |I_t|`` [A].

    Examples
    --------
    >>> from crane_control.metrics import peak_current
    >>> peak_current([0.2, -1.3, 0.9])
    1.3
    """
    return float(np.max(np.abs(I_t)))


def effort(t, I_t) -> float:
    """``int I_t^2 dt`` [A^2 s] (trapezoidal rule on the samples).

    Examples
    --------
    >>> from crane_control.metrics import effort
    >>> effort([0.0, 1.0, 2.0], [1.0, -1.0, 1.0])  # 1 A for 2 s
    2.0
    """
    return _trapezoid(np.asarray(I_t) ** 2, t)


def ise(t, y_ref, x_p) -> float:
    """``int (y_ref - x_p)^2 dt`` [m^2 s] (trapezoidal rule on the samples).

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.metrics import ise
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> print(f"{ise(t, np.full_like(t, 0.6), np.zeros_like(t)):.2f} m^2 s")
    0.36 m^2 s
    """
    return _trapezoid((np.asarray(y_ref) - x_p) ** 2, t)


def stuck_fraction(t, mode) -> float:
    """Share of the horizon spent in stick mode (``friction_mode == 0``) [-]; NaN without modes.

    Examples
    --------
    >>> from crane_control.metrics import stuck_fraction
    >>> stuck_fraction([0.0, 1.0, 2.0, 3.0, 4.0], [1, 1, 0, 0, 0])  # slip, then stick
    0.625
    >>> stuck_fraction([0.0, 1.0], [float("nan")] * 2)
    nan
    """
    mode = np.asarray(mode, dtype=float)
    if np.all(np.isnan(mode)):
        return math.nan
    stuck = (mode == 0).astype(float)
    return _trapezoid(stuck, t) / float(t[-1] - t[0])


def rope_rms(l, l_ref) -> float:
    """RMS rope-length tracking error ``l - l_ref`` over the horizon [m].

    Notes
    -----
    The hoist servo compensates gravity with the load mass it was designed
    for and closes a PD loop on the rope length, so an off-design load
    ``m_p`` leaves the steady offset ``l - l_ref = (m_p - m_p,design) g /
    (m_l,design omega^2)`` (``omega`` the servo's natural frequency).  On the
    design crane the RMS is well below a micrometre; with a heavier or
    lighter load it is millimetres, which is what a campaign with
    ``design="nominal"`` reports.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.metrics import rope_rms
    >>> l_ref = np.array([0.6, 0.5, 0.4])
    >>> print(f"{1e3 * rope_rms(l_ref + 0.002, l_ref):.1f} mm")  # a 2 mm sag
    2.0 mm
    """
    return float(np.sqrt(np.mean((np.asarray(l) - l_ref) ** 2)))


def switches_after(switch_times, t_settle: float) -> float:
    """Number of friction-mode switches strictly after ``t_settle`` [-]; NaN if ``t_settle`` is inf/NaN.

    A settled trolley that keeps switching between stick and slip is
    *hunting* (the integrator against static friction).

    Examples
    --------
    >>> from crane_control.metrics import switches_after
    >>> switches_after([0.3, 1.2, 5.0, 6.5], 4.0)  # two switches after settling: hunting
    2.0
    >>> switches_after([0.3], float("inf"))
    nan
    """
    if not math.isfinite(t_settle):
        return math.nan
    return float(np.count_nonzero(np.asarray(switch_times, dtype=float) > t_settle))


def current_rms_after(t, I_t, t_settle: float) -> float:
    """RMS of the trolley current ``I_t`` over ``[t_settle, t_end]`` [A]; NaN if it never settles.

    A time-weighted RMS, ``sqrt(int I_t^2 dt / (t_end - t_settle))``
    (trapezoidal rule); ``|I_t(t_end)|`` when it settles at the last sample.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.metrics import current_rms_after
    >>> t = np.linspace(0.0, 10.0, 101)
    >>> I_t = np.where(t < 4.0, 1.0, 0.3)
    >>> print(f"{current_rms_after(t, I_t, 4.0):.2f} A")
    0.30 A
    """
    t = np.asarray(t, dtype=float)
    if not math.isfinite(t_settle):
        return math.nan
    w = t >= t_settle
    tw, iw = t[w], np.asarray(I_t, dtype=float)[w]
    if tw.size < 2 or tw[-1] <= tw[0]:
        return float(np.abs(iw[-1]))
    return float(np.sqrt(_trapezoid(iw**2, tw) / (tw[-1] - tw[0])))


def peak_current_after(t, I_t, t_settle: float) -> float:
    """``max |I_t|`` over ``[t_settle, t_end]`` [A]; NaN if it never settles.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.metrics import peak_current_after
    >>> t = np.linspace(0.0, 10.0, 101)
    >>> I_t = np.where(t < 4.0, 1.5, 0.3 * np.exp(4.0 - t))
    >>> print(f"{peak_current_after(t, I_t, 4.0):.2f} A")
    0.30 A
    """
    if not math.isfinite(t_settle):
        return math.nan
    w = np.asarray(t, dtype=float) >= t_settle
    return float(np.max(np.abs(np.asarray(I_t, dtype=float)[w])))


def _friction_mode(response, t: np.ndarray) -> np.ndarray:
    """The mode trace: the ``friction_mode`` attribute, else (older results) the output row, else NaN."""
    mode = getattr(response, "friction_mode", None)
    if mode is not None:
        mode = np.asarray(mode, dtype=float)
        if mode.shape == t.shape and not np.all(np.isnan(mode)):
            return mode
    if "friction_mode" in list(response.output_labels):
        return np.asarray(response.outputs["friction_mode"], dtype=float)
    return np.full(t.shape, np.nan)


def metrics(response, scenario=None) -> dict[str, float]:
    """All scenario metrics for one closed-loop response.

    Parameters
    ----------
    response : CraneResponse or control.TimeResponseData
        From :func:`~crane_control.simulate`; needs the outputs ``x_p``,
        ``gamma``, ``I_t``, ``r``, ``l`` and ``l_ref``.  The friction mode is
        read from ``response.friction_mode`` (or, for older results, an
        output row of that name; NaN when neither exists), the switch times
        from ``response.switch_times`` (no switches when absent).
    scenario : Scenario, optional
        Supplies the final target ``r``; by default ``response.scenario``,
        or the last value of the ``r`` output.

    Returns
    -------
    dict
        ``final_error`` [m], ``overshoot`` [m], ``settling_time`` [s]
        (``inf`` if never), ``residual_swing`` [rad], ``swing_rms`` [rad],
        ``peak_current`` [A], ``effort`` [A^2 s], ``ise`` [m^2 s],
        ``stuck_fraction`` [-], ``rope_rms`` [m], and the hunting metrics
        after ``settling_time``: ``switches_after_settling`` [-] (friction
        switches), ``current_rms_after_settling`` [A] and
        ``peak_current_after_settling`` [A] (NaN when it never settles).
        Every value is NaN when the run failed (``response.success`` is
        False): a failed run has no performance, and zeros would read as a
        perfect one.

    Raises
    ------
    KeyError
        When a needed output is missing (naming it and the outputs present).

    Notes
    -----
    ``x_p`` is the load position and ``r`` the final target; ``ise`` is
    taken against the time-varying reference ``y_ref`` of eq. (29).
    Integrals use the trapezoidal rule on the output times.

    Examples
    --------
    The paper's comparison: friction stops the conventional servo short of
    the target, the adaptive loop settles on it.

    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario()
    >>> for method in ("conventional", "proposed"):
    ...     m = cc.metrics(cc.simulate(scenario, method))
    ...     print(f"{method:12s} final error {1e3 * m['final_error']:4.1f} mm, settles at {m['settling_time']:.2f} s")
    conventional final error 60.4 mm, settles at inf s
    proposed     final error  0.1 mm, settles at 4.13 s
    >>> sorted(m)[:3]
    ['current_rms_after_settling', 'effort', 'final_error']
    """
    if getattr(response, "success", True) is False:
        return {name: math.nan for name in METRIC_NAMES}
    labels = list(response.output_labels)
    outputs = response.outputs  # a property that builds a NamedSignal: read it once

    def sig(name: str) -> np.ndarray:
        if name not in labels:
            raise KeyError(f"the response has no output {name!r}; it has {labels}")
        return np.asarray(outputs[name], dtype=float)

    t = np.asarray(response.time, dtype=float)
    scenario = scenario if scenario is not None else getattr(response, "scenario", None)
    y_ref = sig("r")
    r = scenario.r_final if scenario is not None else float(y_ref[-1])
    x_p = sig("x_p")
    I_t = sig("I_t")
    t_settle = settling_time(t, x_p, r)
    switch_times = getattr(response, "switch_times", None)
    switch_times = np.asarray(switch_times if switch_times is not None else (), dtype=float)
    return {
        "final_error": final_error(t, x_p, r),
        "overshoot": overshoot(x_p, r),
        "settling_time": t_settle,
        "residual_swing": residual_swing(t, sig("gamma")),
        "swing_rms": swing_rms(t, sig("gamma")),
        "peak_current": peak_current(I_t),
        "effort": effort(t, I_t),
        "ise": ise(t, y_ref, x_p),
        "stuck_fraction": stuck_fraction(t, _friction_mode(response, t)),
        "rope_rms": rope_rms(sig("l"), sig("l_ref")),
        "switches_after_settling": switches_after(switch_times, t_settle),
        "current_rms_after_settling": current_rms_after(t, I_t, t_settle),
        "peak_current_after_settling": peak_current_after(t, I_t, t_settle),
    }
