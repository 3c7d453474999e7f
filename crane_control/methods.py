"""What each control method of the closed loop is made of, designed once per scenario.

:func:`method_setup` resolves a method of :data:`~crane_control.blocks.METHODS`
on a scenario into its parts — the feedback gain, the adaptive design, the
position reference the servo tracks and the feedforward — so that the block
path (:func:`~crane_control.closed_loop`) and the fused kernel
(:func:`~crane_control.kernel.pack_loop`) build the same loop from one place.

==================  =================================================================================
method              parts
==================  =================================================================================
``proposed``        H∞ gain K, MRAC (eqs. (18)-(22))
``conventional``    H∞ gain K
``lqr``             LQR servo gain (:func:`~crane_control.baselines.lqr_integral_gain`)
``zvd``             H∞ gain K, ZVD-shaped eq. (29) (:func:`~crane_control.baselines.zvd_reference`)
``coulomb_ff``      H∞ gain K plus ``I_ff = (f_c/k_tj) sign(·)`` with the nominal ``f_c``
``scheduled_hinf``  scheduled gain ``K(l) = Y(l) X(l)⁻¹`` (:func:`~crane_control.lpv.design_lpv`)
``scheduled``       ``K(l)`` plus MRAC with ``P(l) = X(l)⁻¹`` and a dead zone
                    (:func:`~crane_control.scheduled_mrac.design_scheduled_mrac`)
==================  =================================================================================

Every baseline is designed on the scenario's design crane
(``scenario.nominal_params``) and rope range ``scenario.l_range`` with the
tuning its design function documents; none is detuned.
"""

from __future__ import annotations

import weakref
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

from .baselines import ShapedReference, lqr_integral_gain, zvd_reference
from .blocks import ADAPTIVE_METHODS, DEFAULT_FF_V_BAND, METHODS, BasisMatrix, ScheduledGain
from .gains import servo_gain
from .lpv import LpvDesign, design_lpv
from .references import PositionReference
from .scenario import Scenario
from .scheduled_mrac import ScheduledMracDesign, design_scheduled_mrac

__all__ = ["MethodSetup", "method_setup", "check_method", "scheduled_design", "scheduled_mrac_design"]

_CACHE: OrderedDict[tuple, Any] = OrderedDict()
_CACHE_SIZE = 32


# The packed schedule of each LpvDesign, fitted once: a design is immutable, and simulate, the kernel's
# packing and the blocks each ask for it (fitting it is about a millisecond, a fifth of a scheduled run).
_SCHEDULES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _schedule_of(design: Any) -> ScheduledGain:
    """``ScheduledGain.from_design(design)``, computed once per design object."""
    try:
        gain = _SCHEDULES.get(design)
    except TypeError:  # not weak-referenceable: nothing to remember it by
        return ScheduledGain.from_design(design)
    if gain is None:
        gain = _SCHEDULES[design] = ScheduledGain.from_design(design)
    return gain


def _cached(kind: str, scenario: Scenario, make):
    key = (kind, repr((scenario.nominal_params, scenario.l_range)))
    if key in _CACHE:
        _CACHE.move_to_end(key)
    else:
        _CACHE[key] = make()
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return _CACHE[key]


def check_method(method: Any) -> str:
    """``method`` if it is one of :data:`~crane_control.blocks.METHODS`, else ``ValueError``.

    Examples
    --------
    >>> from crane_control.methods import check_method
    >>> check_method("lqr")
    'lqr'
    >>> check_method("pid")
    Traceback (most recent call last):
        ...
    ValueError: unknown method 'pid'; valid: ['proposed', 'conventional', ...]
    """
    if not isinstance(method, str) or method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {list(METHODS)}")
    return method


def scheduled_design(scenario: Scenario) -> tuple[LpvDesign, ScheduledGain]:
    """The scenario's scheduled H∞ design and its packed schedule, designed once (cached).

    ``design_lpv(scenario.nominal_params, scenario.l_range)`` with its
    documented defaults (rate bound, decay, basis ``("1/l", "1", "l")``).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.methods import scheduled_design
    >>> scenario = cc.paper_scenario()
    >>> lpv, gain = scheduled_design(scenario)
    >>> type(lpv).__name__, gain.l_range
    ('LpvDesign', (0.1, 0.7))
    >>> bool(np.allclose(gain.K(0.4), lpv.K(0.4)))
    True
    >>> cc.scheduled_gain(gain).input_labels[-1]  # the block reads the rope length
    'l'
    >>> scheduled_design(scenario)[0] is lpv  # designed once
    True
    """
    def make():
        design = design_lpv(scenario.nominal_params, scenario.l_range)
        return design, _schedule_of(design)
    return _cached("lpv", scenario, make)


def scheduled_mrac_design(scenario: Scenario) -> ScheduledMracDesign:
    """The scenario's scheduled MRAC around :func:`scheduled_design`'s gain, designed once (cached).

    ``design_scheduled_mrac(lpv, scenario.nominal_params)`` with its
    documented defaults (Γ from the adaptation time, σ, the dead zone).

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.methods import scheduled_design, scheduled_mrac_design
    >>> scenario = cc.paper_scenario()
    >>> design = scheduled_mrac_design(scenario)
    >>> type(design).__name__
    'ScheduledMracDesign'
    >>> design.lpv is scheduled_design(scenario)[0]  # around the cached scheduled gain
    True
    """
    return _cached("scheduled_mrac", scenario,
                   lambda: design_scheduled_mrac(scheduled_design(scenario)[0], scenario.nominal_params))


@dataclass(frozen=True, eq=False)
class MethodSetup:
    """The parts of one method's closed loop.

    Attributes
    ----------
    method : str
    hinf : HinfDesign, ServoGain or LpvDesign
        The feedback design as given or designed (recorded on responses).
    gain : ServoGain or ScheduledGain
        The feedback in the package's convention ``u_rc = K x_s`` (or ``K(l) x_s``).
    mrac : MracDesign, ScheduledMracDesign or None
        The adaptive design (adaptive methods only; a
        ``ScheduledMracDesign`` for ``"scheduled"``).
    position : PositionReference or ShapedReference
        The position reference the servo tracks.
    ff_f_c : float or None
        Nominal Coulomb friction of the feedforward [N] (``"coulomb_ff"`` only).
    ff_v_band : float
        Its velocity band [m/s].
    tracking_weights : BasisMatrix or None
        A rope-length-dependent ``P(l)`` of the adaptive law (a scheduled
        MRAC), packed by the kernel as Laurent coefficients; None: the
        constant ``mrac.P``.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.methods import method_setup
    >>> setup = method_setup(cc.paper_scenario(), "proposed")
    >>> type(setup.gain).__name__, type(setup.mrac).__name__
    ('ServoGain', 'MracDesign')
    >>> setup.adaptive, setup.scheduled
    (True, False)
    """

    method: str
    hinf: Any
    gain: Any
    mrac: Any
    position: Any
    ff_f_c: float | None = None
    ff_v_band: float = DEFAULT_FF_V_BAND
    tracking_weights: BasisMatrix | None = None

    @property
    def adaptive(self) -> bool:
        return self.mrac is not None

    @property
    def scheduled(self) -> bool:
        return isinstance(self.gain, ScheduledGain)


def method_setup(scenario: Scenario, method: str, hinf: Any = None, mrac: Any = None) -> MethodSetup:
    """Resolve ``method`` on ``scenario`` into its parts (designs cached per scenario).

    Parameters
    ----------
    scenario : Scenario
    method : str
        One of :data:`~crane_control.blocks.METHODS`.
    hinf : HinfDesign, ServoGain or LpvDesign, optional
        A feedback to use instead of the method's own (a bare array is
        refused); for ``"scheduled_hinf"`` an ``LpvDesign`` or a
        :class:`~crane_control.blocks.ScheduledGain`.
    mrac : MracDesign or ScheduledMracDesign, optional
        Adaptive design instead of the scenario's (adaptive methods only;
        ``"scheduled"`` takes a ``ScheduledMracDesign``, whose ``lpv`` is
        then the gain unless ``hinf`` is given).

    Notes
    -----
    ``"lqr"``: :func:`~crane_control.baselines.lqr_integral_gain` on the
    design crane at the middle of ``l_range`` with its Bryson weights.
    ``"zvd"``: :func:`~crane_control.baselines.zvd_reference` of the
    scenario's eq. (29) at the pendulum frequency ``sqrt(g/l)`` of the
    middle rope length, undamped.  ``"coulomb_ff"``: the design crane's
    ``f_c`` (the paper's 2.2 N by default) and a 1 mm/s band.
    ``"scheduled"``: :func:`scheduled_design` and
    :func:`scheduled_mrac_design` (its dead-zone σ law, whatever
    ``scenario.adaptive_law`` says: that choice is the constant-gain MRAC's).

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.methods import method_setup
    >>> scenario = cc.paper_scenario()
    >>> zvd = method_setup(scenario, "zvd")
    >>> type(zvd.position).__name__, zvd.adaptive
    ('ShapedReference', False)
    >>> method_setup(scenario, "coulomb_ff").ff_f_c  # the design crane's f_c [N]
    2.2

    A given gain replaces the method's design (a bare array is refused):

    >>> hinf, _ = scenario.designs()
    >>> method_setup(scenario, "conventional", hinf=hinf).hinf is hinf
    True
    """
    method = check_method(method)
    given_gain = None
    if hinf is not None and not isinstance(hinf, (LpvDesign, ScheduledGain)):
        given_gain = servo_gain(hinf, "hinf")  # refuses a bare array before any design is computed
    position: Any = scenario.position_reference
    ff_f_c = None
    d_mrac = None
    if method == "scheduled_hinf":
        if hinf is None:
            hinf, gain = scheduled_design(scenario)
        else:
            gain = hinf if isinstance(hinf, ScheduledGain) else _schedule_of(hinf)
        return MethodSetup(method, hinf, gain, None, position)
    if method == "scheduled":
        if mrac is not None and not isinstance(mrac, ScheduledMracDesign):
            raise TypeError(f"method 'scheduled' takes a ScheduledMracDesign (design_scheduled_mrac), "
                            f"got {type(mrac).__name__}")
        if hinf is None:
            if mrac is None:
                hinf, gain = scheduled_design(scenario)
                mrac = scheduled_mrac_design(scenario)
            else:
                hinf = mrac.lpv
                gain = _schedule_of(hinf)
        else:
            if not isinstance(hinf, LpvDesign):
                raise TypeError(f"method 'scheduled' takes an LpvDesign as hinf, got {type(hinf).__name__}")
            if mrac is not None and mrac.lpv is not hinf:
                raise ValueError("method 'scheduled': the ScheduledMracDesign was designed around another "
                                 "LpvDesign than hinf (its P(l) = X(l)^-1 belongs to its own mrac.lpv)")
            gain = _schedule_of(hinf)
            mrac = mrac if mrac is not None else design_scheduled_mrac(hinf, scenario.nominal_params)
        return MethodSetup(method, hinf, gain, mrac, position)
    if isinstance(hinf, (LpvDesign, ScheduledGain)):
        raise TypeError(f"method {method!r} takes a constant gain (HinfDesign or ServoGain), "
                        f"got {type(hinf).__name__}; the scheduled gain is method 'scheduled_hinf' or 'scheduled'")
    if method == "lqr" and hinf is None:
        hinf = _cached("lqr", scenario, lambda: lqr_integral_gain(scenario.nominal_params,
                                                                  l_range=scenario.l_range))
    if hinf is None or (method in ADAPTIVE_METHODS and mrac is None):
        d_hinf, d_mrac = scenario.designs()
        hinf = hinf if hinf is not None else d_hinf
    if method in ADAPTIVE_METHODS:
        mrac = mrac if mrac is not None else d_mrac
    else:
        mrac = None
    if method == "zvd":
        position = zvd_reference(scenario.position_reference, scenario.nominal_params,
                                 l_range=scenario.l_range)
    if method == "coulomb_ff":
        ff_f_c = float(scenario.nominal_params.f_c)
    gain = given_gain if given_gain is not None else servo_gain(hinf, "hinf")  # a given hinf is never replaced
    return MethodSetup(method, hinf, gain, mrac, position, ff_f_c)


def shaped_impulses(position: Any) -> tuple[PositionReference, tuple[float, ...], tuple[float, ...]]:
    """``(base, amplitudes, times)`` of a position reference: one unit impulse for an unshaped one."""
    if isinstance(position, ShapedReference):
        if not isinstance(position.base, PositionReference):
            raise TypeError(f"the fused kernel shapes eq. (29) only; the base is {type(position.base).__name__}")
        return position.base, position.amplitudes, position.times
    if isinstance(position, PositionReference):
        return position, (1.0,), (0.0,)
    raise TypeError(f"position reference must be a PositionReference or ShapedReference, got {position!r}")
