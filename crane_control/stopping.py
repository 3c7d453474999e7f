"""Precise stopping under stick-slip friction: a terminal mode of planned breakaway pulses.

A servo with integral action that sticks a fraction of a millimetre off its
target winds its integrator up until the trolley breaks away; static friction
then drops to the Coulomb level and the stored force makes the correction in
one burst, which overshoots, sticks on the other side and starts again
(hunting), and leaves a swing of about the burst's length over the rope
length.  With exact sensors the loop creeps the last millimetre instead, but a
4,096-count encoder at 1 kHz cannot resolve a creep speed.

:func:`stopping_step` replaces the burst by pulse-width control (Yang and
Tomizuka, 1988).  Once the reference has ended, the trolley reading has not
changed for ``stuck_time`` and the estimated swing amplitude is below
``swing_band``, the controller leaves the servo law (its integrator, adaptive
weights and reference model stand still; the observer runs on) and

* holds zero current while the trolley is within ``band`` of the target and
  the swing below ``swing_tolerance`` (a stuck trolley stays stuck: no
  current, no noise, no switches);
* otherwise plans the next step of the trolley with the load's swing
  (:func:`pulse_pair`): the first of two steps that bring both the trolley and
  the load to rest at the target, or, when the swing's amplitude about the
  target equals the trolley's error, the final step at the phase where the
  load passes the target at rest;
* makes a step by a current pulse of amplitude ``pulse_current``, whose width
  comes from the travel it should make (:func:`pulse_displacement`), then
  holds zero current until the trolley has stuck again and measures the
  travel; the ratio of measured to predicted travel corrects the next width,
  and a pulse that did not break away raises the amplitude (up to
  ``current_limit``).

Without swing the plan is the zero-vibration shaper, two halves half a
pendulum period apart (Singer and Seering, 1990).  At most ``max_pulses``
pulses are made per stop, then the mode holds, so it cannot hunt.  The mode
returns to the servo law when the reference moves again or the error leaves
``exit_band``.  It is a switching rule outside the certified linear loop: the
certificates cover the servo law until the mode starts, and from then on the
trolley is at rest between pulses of finite number.

The rule is one compiled function on two arrays, called by both engines of
:func:`~crane_control.sampled.simulate_sampled`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import njit
from .parameters import CraneParameters

__all__ = ["PulseStopping", "design_pulse_stopping", "pulse_displacement", "pulse_pair", "stopping_step",
           "new_stopping_state", "STOP_SERVO", "STOP_HOLD", "STOP_PULSE", "STOP_WAIT", "STOP_MODE_NAMES"]

#: Modes of :func:`stopping_step`: the servo law, zero current at the target, a pulse, zero current after one.
STOP_SERVO, STOP_HOLD, STOP_PULSE, STOP_WAIT = 0, 1, 2, 3
STOP_MODE_NAMES = ("servo", "hold", "pulse", "wait")

# --- layout of the state ``ss`` -------------------------------------------------------------------
_MODE, _COUNT, _LASTQ, _LASTR, _LEFT, _SIGN, _QSTART, _PRED, _GAIN, _AMP, _TFINAL, _NPULSE = range(12)
_N_STATE = 12
# --- layout of the parameters ``sp`` (PulseStopping.array) ----------------------------------------
(_BAND, _NSTUCK, _IPULSE, _MASS, _FC, _KTJ, _TS, _SWING, _EXIT, _LDOT, _G, _MAXP, _ICAP,
 _SHAPED, _SWTOL) = range(15)
_N_PARAM = 15


@dataclass(frozen=True)
class PulseStopping:
    """The terminal mode's tuning (:func:`stopping_step`); build it with :func:`design_pulse_stopping`.

    Attributes
    ----------
    band : float
        Trolley error [m] within which the mode holds zero current.
    stuck_time : float
        Time [s] without a change of the trolley reading (and of the reference) after which the trolley is stuck.
    pulse_current : float
        Amplitude [A] of a pulse; it must break away the static friction.
    mass : float
        Mass [kg] the pulse accelerates: the trolley's, ``m_j - m_p`` (the load does not follow a short pulse).
    coulomb : float
        Coulomb friction [N] that decelerates the trolley after the pulse.
    k_tj : float
        Force per current [N/A].
    swing_band : float
        Largest swing amplitude [rad] (estimated) at which the mode starts; a larger swing is left to the servo law.
    swing_tolerance : float
        Swing amplitude [rad] the mode leaves alone once the trolley is within ``band``.
    exit_band : float
        Largest trolley error [m] at which the mode starts; beyond it the mode hands back to the servo law.
    current_limit : float
        Largest pulse amplitude [A] after a pulse that did not break away raised it.
    max_pulses : int
        Pulses per stop; then the mode holds.
    shaped : bool
        Plan each step with the load's swing (:func:`pulse_pair`: two steps that leave the load at rest);
        False: one pulse for the whole error, whatever swing it starts.
    g : float
        Gravity [m/s²].
    """

    band: float
    stuck_time: float
    pulse_current: float
    mass: float
    coulomb: float
    k_tj: float
    swing_band: float
    swing_tolerance: float
    exit_band: float
    current_limit: float
    max_pulses: int = 4
    shaped: bool = True
    g: float = 9.81

    def __post_init__(self) -> None:
        for name in ("band", "stuck_time", "pulse_current", "mass", "coulomb", "k_tj", "swing_band", "swing_tolerance",
                     "g"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"PulseStopping.{name} = {value!r} is invalid: a finite number > 0")
        if not self.exit_band > self.band:
            raise ValueError(f"PulseStopping.exit_band = {self.exit_band!r} m is invalid: it must exceed "
                             f"band = {self.band!r} m")
        if not self.k_tj * self.pulse_current > self.coulomb:
            raise ValueError(f"PulseStopping.pulse_current = {self.pulse_current!r} A gives "
                             f"{self.k_tj * self.pulse_current:.4g} N, not above the Coulomb friction "
                             f"{self.coulomb!r} N: the pulse would not move the trolley")
        if not self.current_limit >= self.pulse_current:
            raise ValueError(f"PulseStopping.current_limit = {self.current_limit!r} A is below "
                             f"pulse_current = {self.pulse_current!r} A")
        if not (isinstance(self.max_pulses, (int, np.integer)) and self.max_pulses >= 1):
            raise ValueError(f"PulseStopping.max_pulses = {self.max_pulses!r} is invalid: an integer >= 1")

    def array(self, Ts: float) -> np.ndarray:
        """The parameters as the flat array ``sp`` of :func:`stopping_step`, for the sampling period ``Ts`` [s]."""
        sp = np.zeros(_N_PARAM)
        sp[_BAND], sp[_NSTUCK] = self.band, max(1, int(round(self.stuck_time / Ts)))
        sp[_IPULSE], sp[_MASS], sp[_FC], sp[_KTJ] = self.pulse_current, self.mass, self.coulomb, self.k_tj
        sp[_TS], sp[_SWING], sp[_EXIT] = Ts, self.swing_band, self.exit_band
        sp[_LDOT] = self.band / self.stuck_time  # a rope moving less than the band while the trolley sticks
        sp[_G], sp[_MAXP], sp[_ICAP], sp[_SHAPED] = self.g, self.max_pulses, self.current_limit, float(self.shaped)
        sp[_SWTOL] = self.swing_tolerance
        return sp


def design_pulse_stopping(crane: CraneParameters, resolution: tuple[float, float], Ts: float = 1e-3, *,
                          band: float | None = None, stuck_time: float | None = None,
                          pulse_current: float | None = None, current_limit: float = 3.0,
                          max_pulses: int = 4, shaped: bool = True) -> PulseStopping:
    """The terminal mode's default tuning for a crane and its encoders.

    Parameters
    ----------
    crane : CraneParameters
        The nominal crane (mass, friction, motor constant).
    resolution : (float, float)
        Encoder resolutions ``(Δξ [m], Δγ [rad])`` (:func:`~crane_control.sampled.encoder_resolution`).
    Ts : float
        Sampling period [s].
    band : float, optional
        Default five trolley counts, ``5 Δξ``.
    stuck_time : float, optional
        Default ``30 Ts``: a trolley slower than one count in 30 samples decelerates to rest in far less
        than a sample (Coulomb deceleration ``f_c / m``).
    pulse_current : float, optional
        Default ``2 f_s / k_tj``, which breaks away a static friction up to twice the nominal, capped at
        ``0.9 current_limit``.
    current_limit : float
        The drive's current limit [A].
    max_pulses : int
    shaped : bool

    Returns
    -------
    PulseStopping
        With ``swing_band = 2 Δγ``, ``swing_tolerance = Δγ`` and ``exit_band = 100 band`` (about 5 mm on
        4096 counts).

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.sampled import encoder_resolution
    >>> crane = cc.CraneParameters()
    >>> rule = cc.design_pulse_stopping(crane, encoder_resolution(crane, 4096))
    >>> round(rule.band * 1e6, 1), round(rule.pulse_current, 3), rule.stuck_time
    (48.7, 1.651, 0.03)
    """
    d_xi, d_gamma = (float(v) for v in resolution)
    if not (d_xi > 0 and d_gamma > 0):
        raise ValueError(f"resolution = {resolution!r} is invalid: two encoder resolutions > 0 (m, rad)")
    if not Ts > 0:
        raise ValueError(f"Ts = {Ts!r} is invalid: a sampling period > 0 s")
    band = 5.0 * d_xi if band is None else float(band)
    stuck_time = 30.0 * Ts if stuck_time is None else float(stuck_time)
    if pulse_current is None:
        pulse_current = min(2.0 * crane.f_s / crane.k_tj, 0.9 * current_limit)
    return PulseStopping(band=band, stuck_time=stuck_time, pulse_current=float(pulse_current),
                         mass=crane.m_j - crane.m_p, coulomb=crane.f_c, k_tj=crane.k_tj, swing_band=2.0 * d_gamma,
                         swing_tolerance=d_gamma,
                         exit_band=100.0 * band, current_limit=float(current_limit), max_pulses=int(max_pulses),
                         shaped=bool(shaped), g=crane.g)


@njit
def pulse_displacement(force, coulomb, mass, width):
    """Travel [m] of a body at rest under ``force`` for ``width`` seconds, then decelerated by ``coulomb`` alone.

    Notes
    -----
    Accelerating at ``(F - f_c)/m`` for ``τ`` and decelerating at ``f_c/m``
    gives ``d = F (F - f_c) τ² / (2 m f_c)`` (Yang and Tomizuka, 1988).

    Examples
    --------
    >>> from crane_control.stopping import pulse_displacement
    >>> round(pulse_displacement(4.0, 2.0, 1.0, 0.01) * 1e6, 3)  # 2 m/s² for 10 ms, then -2 m/s² to rest
    200.0
    """
    return force * (force - coulomb) * width * width / (2.0 * mass * coulomb)


def new_stopping_state() -> np.ndarray:
    """A fresh state ``ss`` of :func:`stopping_step` (the servo law; no pulse yet).

    Examples
    --------
    >>> from crane_control.stopping import new_stopping_state, STOP_MODE_NAMES
    >>> STOP_MODE_NAMES[int(new_stopping_state()[0])]
    'servo'
    """
    ss = np.zeros(_N_STATE)
    ss[_LASTQ] = ss[_LASTR] = ss[_TFINAL] = math.nan
    ss[_GAIN] = ss[_AMP] = 1.0
    return ss


@njit
def pulse_pair(error, offset, offset_rate, omega):
    """Two trolley steps ``d1`` then ``error - d1`` that move by ``error`` and leave the pendulum at rest.

    Parameters
    ----------
    error : float
        The travel [m] the pair makes.
    offset, offset_rate : float
        The load's offset from the stuck trolley ``s = x_p - ξ`` [m] and its rate [m/s] now.
    omega : float
        The pendulum's frequency ``sqrt(g / l)`` [rad/s] (a stuck trolley: a fixed pivot).

    Returns
    -------
    d1 : float
        The first step [m], now.
    wait : float
        When [s] after it the second step ``error - d1`` cancels the swing.

    Notes
    -----
    A step of the trolley much shorter than the pendulum's period moves the
    pivot under a load that has not moved yet: ``s -> s - d``.  With the
    phasor ``w = s + i ṡ / ω``, which rotates as ``exp(-i ω t)`` while the
    trolley sticks, the swing ends at rest when ``(w - d1) exp(-i ω Δ) = d2``:
    ``|w - d1| = |error - d1|`` gives ``d1 = (e² - |w|²) / (2 (e - Re w))`` and
    the phase gives ``Δ``.  Without swing this is the zero-vibration shaper:
    two halves half a period apart (Singer and Seering, 1990).  When the
    first step would exceed twice the error (a swing as large as the error,
    in phase), the pair falls back to those halves.

    Examples
    --------
    >>> import math
    >>> from crane_control.stopping import pulse_pair
    >>> d1, wait = pulse_pair(1e-3, 0.0, 0.0, 2.0)
    >>> round(d1 * 1e3, 6), round(wait, 6) == round(math.pi / 2.0, 6)
    (0.5, True)
    """
    re_w = offset
    im_w = offset_rate / omega
    d1 = 0.5 * error
    denominator = 2.0 * (error - re_w)
    if abs(denominator) > 1e-12 * abs(error) + 1e-300:
        candidate = (error * error - re_w * re_w - im_w * im_w) / denominator
        if abs(candidate) <= 2.0 * abs(error):
            d1 = candidate
    d2 = error - d1
    w1_re = re_w - d1
    # exp(-i ω Δ) = d2 / w1: Δ = (arg w1 - arg d2) / ω, modulo a period
    phase = math.atan2(im_w, w1_re) - (0.0 if d2 >= 0.0 else math.pi)
    phase = phase % (2.0 * math.pi)
    return d1, phase / omega


@njit
def _start_pulse(ss, sp, q, target, sign):
    """Begin a pulse meant to move the trolley ``target`` metres in the direction ``sign``; its current."""
    force = sp[_KTJ] * sp[_IPULSE] * ss[_AMP]
    per_width2 = ss[_GAIN] * pulse_displacement(force, sp[_FC], sp[_MASS], 1.0)
    n = max(1.0, math.floor(math.sqrt(target / per_width2) / sp[_TS] + 0.5))
    ss[_LEFT] = n - 1.0  # this sample is the pulse's first
    ss[_PRED] = pulse_displacement(force, sp[_FC], sp[_MASS], n * sp[_TS])
    ss[_SIGN] = sign
    ss[_QSTART] = q
    ss[_NPULSE] += 1.0
    ss[_MODE] = STOP_PULSE
    return sign * sp[_IPULSE] * ss[_AMP]


@njit
def _learn(ss, sp, q):
    """After a pulse: the measured over predicted travel corrects the next width; no travel raises the amplitude."""
    travelled = ss[_SIGN] * (q - ss[_QSTART])
    if travelled > 0.0:
        ss[_GAIN] = min(max(travelled / ss[_PRED], 0.05), 20.0)
    else:  # stuck through the pulse (or pushed back): longer and stronger next time
        ss[_GAIN] = max(0.5 * ss[_GAIN], 0.05)
        ss[_AMP] = min(1.25 * ss[_AMP], sp[_ICAP] / sp[_IPULSE])


@njit
def _next_pulse(ss, sp, t, q, error, w_re, w_im, omega, l):
    """In hold: the next pulse's current, or NaN for none (yet).

    ``w = w_re + i w_im``: the load's offset phasor (:func:`pulse_pair`).  A
    final step is due when the load is at the target and at rest relative to
    the trolley's step (``w`` real and equal to the error): it is scheduled
    at that phase when ``|w|`` and ``|error|`` agree within the band;
    otherwise the first step of a :func:`pulse_pair` runs now, and the plan
    is made again once the trolley has stuck.
    """
    if ss[_NPULSE] >= sp[_MAXP]:
        return math.nan
    if ss[_TFINAL] == ss[_TFINAL]:  # a final step is scheduled
        if t < ss[_TFINAL]:
            return math.nan
        ss[_TFINAL] = math.nan
        if abs(error) <= 0.5 * sp[_BAND]:
            return math.nan
        return _start_pulse(ss, sp, q, abs(error), 1.0 if error > 0 else -1.0)
    swing = math.hypot(w_re, w_im)
    if abs(error) <= sp[_BAND] and swing <= sp[_SWTOL] * l:
        return math.nan
    if sp[_SHAPED] < 0.5:
        if abs(error) <= sp[_BAND]:
            return math.nan
        return _start_pulse(ss, sp, q, abs(error), 1.0 if error > 0 else -1.0)
    if abs(swing - abs(error)) <= sp[_BAND]:
        # exp(-i ω Δ) w = error: Δ = (arg w - arg error) / ω, modulo a period
        phase = math.atan2(w_im, w_re) - (0.0 if error >= 0.0 else math.pi)
        wait = (phase % (2.0 * math.pi)) / omega
        if wait >= 0.5 * sp[_TS]:
            ss[_TFINAL] = t + wait
            return math.nan
        return _start_pulse(ss, sp, q, abs(error), 1.0 if error > 0 else -1.0)
    d1, _ = pulse_pair(error, w_re, w_im * omega, omega)
    if abs(d1) < 0.5 * sp[_BAND]:  # nothing worth a pulse at this phase: the swing turns the plan
        return math.nan
    return _start_pulse(ss, sp, q, abs(d1), 1.0 if d1 > 0 else -1.0)


@njit
def stopping_step(ss, sp, k, q_xi, r, l, l_dot, g_hat, g_dot_hat):
    """One sample of the terminal mode: ``(active, current)``.

    Parameters
    ----------
    ss : ndarray
        The mode's state (:func:`new_stopping_state`), updated in place.
    sp : ndarray
        :meth:`PulseStopping.array`.
    k : int
        The sample (time ``k Ts``).
    q_xi : float
        The trolley reading [m].
    r, l, l_dot : float
        The reference [m] at the sample, the rope's length [m] and rate [m/s].
    g_hat, g_dot_hat : float
        The controller's swing estimate [rad] and rate [rad/s] (the previous sample's).

    Returns
    -------
    active : bool
        True when the mode holds the current: the servo law's states stay frozen this sample.
    current : float
        The current [A] to hold (meaningful when ``active``).

    Notes
    -----
    Module docstring: pulse-width control (Yang and Tomizuka, 1988), each
    pulse's travel planned with the load's swing (:func:`pulse_pair`).
    """
    t = k * sp[_TS]
    still = q_xi == ss[_LASTQ] and r == ss[_LASTR] and abs(l_dot) <= sp[_LDOT]
    ss[_COUNT] = ss[_COUNT] + 1.0 if still else 0.0
    reference_moved = r != ss[_LASTR] and ss[_LASTR] == ss[_LASTR]
    ss[_LASTQ] = q_xi
    ss[_LASTR] = r
    error = r - q_xi
    stuck = ss[_COUNT] >= sp[_NSTUCK]
    omega = math.sqrt(sp[_G] / l)
    # the load's offset from the trolley, x_p - xi = -l sin(gamma), as the phasor s + i s'/omega
    w_re = -l * math.sin(g_hat)
    w_im = -l * math.cos(g_hat) * g_dot_hat / omega
    mode = ss[_MODE]
    if mode != STOP_SERVO and (reference_moved or abs(error) > sp[_EXIT]):
        ss[_MODE] = STOP_SERVO  # a new transfer, or pushed away: the servo law takes over again
        ss[_NPULSE] = 0.0
        ss[_TFINAL] = math.nan
        return False, 0.0
    if mode == STOP_SERVO:
        if not (stuck and math.hypot(w_re, w_im) <= sp[_SWING] * l and abs(error) <= sp[_EXIT]):
            return False, 0.0
        ss[_MODE] = STOP_HOLD
        ss[_NPULSE] = 0.0
        mode = STOP_HOLD
    if mode == STOP_PULSE:
        if ss[_LEFT] > 0.0:
            ss[_LEFT] -= 1.0
            return True, ss[_SIGN] * sp[_IPULSE] * ss[_AMP]
        ss[_MODE] = STOP_WAIT
        ss[_COUNT] = 0.0
        return True, 0.0
    if mode == STOP_WAIT:
        if not stuck:
            return True, 0.0
        _learn(ss, sp, q_xi)
        ss[_MODE] = STOP_HOLD
    current = _next_pulse(ss, sp, t, q_xi, error, w_re, w_im, omega, l)
    return True, (0.0 if math.isnan(current) else current)
