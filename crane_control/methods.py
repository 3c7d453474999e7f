"""What each control method of the closed loop is made of, designed once per scenario.

:func:`method_setup` resolves a method of :data:`METHODS`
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
(``scenario.nominal_crane``) and rope range ``scenario.l_range`` with the
tuning its design function documents; none is detuned.
"""

from __future__ import annotations

import inspect
import weakref
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .baselines import ShapedReference, lqr_integral_gain, zvd_reference
from .blocks import DEFAULT_FF_V_BAND, WEIGHT_SIGNALS, ScheduledGain
from .gains import servo_gain
from .hinf import design_hinf
from .linear import tracked_of
from .lpv import LpvDesign, design_lpv
from .mrac import design_mrac
from .references import PositionReference, TransferReference
from .scheduled_mrac import ScheduledMracDesign, design_scheduled_mrac

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["METHODS", "ADAPTIVE_METHODS", "CLOSED_LOOP_OUTPUTS", "ADAPTIVE_OUTPUTS", "FEEDFORWARD_OUTPUTS",
           "closed_loop_outputs", "MethodSetup", "method_setup", "check_method", "scenario_designs",
           "scheduled_design", "scheduled_mrac_design", "HINF_OPTIONS", "MRAC_OPTIONS", "check_design_options"]

#: Control methods of the closed loop.  ``"proposed"``: H∞ + MRAC; ``"conventional"``: H∞ only
#: (the same gain K); the standard baselines ``"lqr"`` (LQR servo gain), ``"zvd"`` (H∞ gain,
#: ZVD-shaped reference) and ``"coulomb_ff"`` (H∞ gain plus static Coulomb feedforward); and
#: ``"scheduled_hinf"`` (the rope-length-scheduled gain K(l) alone, no MRAC); ``"scheduled"``: K(l)
#: plus MRAC with P(l) = X(l)⁻¹ and a dead zone (:mod:`crane_control.scheduled_mrac`).
METHODS = ("proposed", "conventional", "lqr", "zvd", "coulomb_ff", "scheduled_hinf", "scheduled")
#: Methods with the adaptive loop (reference model and adaptive law).
ADAPTIVE_METHODS = ("proposed", "scheduled")

#: Outputs of every closed loop (:func:`closed_loop_outputs` adds the adaptive ones).
CLOSED_LOOP_OUTPUTS = (
    "x_p", "xi", "gamma", "l", "xi_dot", "gamma_dot", "l_dot", "I_t", "I_h", "F_n", "F_total",
    "r", "l_ref", "x_e", "u_rc",
)
#: Outputs the adaptive methods add.
ADAPTIVE_OUTPUTS = ("u_ad",) + WEIGHT_SIGNALS
#: Output the feedforward method adds.
FEEDFORWARD_OUTPUTS = ("u_ff",)


def closed_loop_outputs(method: str) -> tuple[str, ...]:
    """The output labels of the closed loop of ``method``, in order.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`.

    Returns
    -------
    tuple of str
        :data:`CLOSED_LOOP_OUTPUTS`, followed by :data:`ADAPTIVE_OUTPUTS`
        for the adaptive methods and by ``u_ff`` for ``"coulomb_ff"``.
        Every simulator's response uses this order.

    Examples
    --------
    >>> from crane_control.methods import closed_loop_outputs
    >>> closed_loop_outputs("conventional")[:4]
    ('x_p', 'xi', 'gamma', 'l')
    >>> closed_loop_outputs("proposed")[-4:]
    ('u_ad', 'W_hat[0]', 'W_hat[1]', 'W_hat[2]')
    >>> closed_loop_outputs("coulomb_ff")[-1]
    'u_ff'
    """
    method = check_method(method)
    if method in ADAPTIVE_METHODS:
        return CLOSED_LOOP_OUTPUTS + ADAPTIVE_OUTPUTS
    if method == "coulomb_ff":
        return CLOSED_LOOP_OUTPUTS + FEEDFORWARD_OUTPUTS
    return CLOSED_LOOP_OUTPUTS


def _option_names(func: Any, set_by_scenario: tuple[str, ...]) -> tuple[str, ...]:
    """Keyword names of a design function that a scenario's options may set."""
    sig = inspect.signature(func)
    return tuple(n for n, par in sig.parameters.items()
                 if n not in set_by_scenario and par.kind in (par.POSITIONAL_OR_KEYWORD, par.KEYWORD_ONLY))


#: Names :attr:`~crane_control.Scenario.hinf_options` accepts: the keywords of
#: :func:`~crane_control.design_hinf` the scenario does not set itself.
HINF_OPTIONS = _option_names(design_hinf, ("crane", "l_range", "polytope"))
#: Names :attr:`~crane_control.Scenario.mrac_options` accepts: the keywords of
#: :func:`~crane_control.design_mrac` the scenario does not set itself.
MRAC_OPTIONS = _option_names(design_mrac, ("hinf", "crane"))


def check_design_options(hinf_options: Mapping[str, Any], mrac_options: Mapping[str, Any]) -> None:
    """Refuse option names that :func:`~crane_control.design_hinf` or :func:`~crane_control.design_mrac` lack.

    Raises
    ------
    ValueError
        Naming the unknown options and the valid keyword arguments
        (:data:`HINF_OPTIONS`, :data:`MRAC_OPTIONS`).

    Examples
    --------
    >>> from crane_control.methods import check_design_options
    >>> check_design_options({"margin": 1e-7}, {})
    >>> check_design_options({"decay": 1.0}, {})
    Traceback (most recent call last):
        ...
    ValueError: Scenario.hinf_options has unknown option(s) ['decay']; valid keyword arguments of design_hinf: [...]
    """
    for what, options, valid, func in (("hinf_options", hinf_options, HINF_OPTIONS, "design_hinf"),
                                       ("mrac_options", mrac_options, MRAC_OPTIONS, "design_mrac")):
        unknown = sorted(set(options) - set(valid))
        if unknown:
            raise ValueError(f"Scenario.{what} has unknown option(s) {unknown}; valid keyword arguments of "
                             f"{func}: {list(valid)}")


# Designs per kind and distinct (crane, rope range[, polytope, options]), least recently used dropped first,
# so a per-sample campaign does not keep every design in memory.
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


def _cached(kind: str, scenario: Scenario, make: Callable[[], Any], *, options: bool = False) -> Any:
    """``make()`` once per ``kind`` and design crane and rope range (and polytope and options, with ``options``)."""
    what: tuple = (scenario.nominal_crane, scenario.l_range)
    if options:
        what += (scenario.polytope, sorted(scenario.hinf_options.items()), sorted(scenario.mrac_options.items()))
    key = (kind, repr(what))
    if key in _CACHE:
        _CACHE.move_to_end(key)
    else:
        _CACHE[key] = make()
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return _CACHE[key]


def scenario_designs(scenario: Scenario) -> tuple[Any, Any]:
    """The scenario's H∞ and MRAC designs, ``(HinfDesign, MracDesign)``, designed once (cached).

    ``design_hinf(scenario.nominal_crane, l_range=scenario.l_range,
    polytope=scenario.polytope, **scenario.hinf_options)`` and
    ``design_mrac(hinf, scenario.nominal_crane, **scenario.mrac_options)``,
    kept per distinct (crane, polytope, options) in a small
    least-recently-used cache (32 entries, shared with the other designs of
    this module).  :meth:`~crane_control.Scenario.designs` calls it.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.methods import scenario_designs
    >>> scenario = cc.paper_scenario()
    >>> hinf, mrac = scenario_designs(scenario)
    >>> type(hinf).__name__, type(mrac).__name__
    ('HinfDesign', 'MracDesign')
    >>> scenario_designs(scenario)[0] is hinf       # designed once
    True
    """
    def make():
        p = scenario.nominal_crane
        hinf = design_hinf(p, l_range=scenario.l_range, polytope=scenario.polytope, **dict(scenario.hinf_options))
        return hinf, design_mrac(hinf, p, **dict(scenario.mrac_options))
    return _cached("hinf_mrac", scenario, make, options=True)


def check_method(method: Any) -> str:
    """``method`` if it is one of :data:`METHODS`, else ``ValueError``.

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

    ``design_lpv(scenario.nominal_crane, scenario.l_range)`` with its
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
        design = design_lpv(scenario.nominal_crane, scenario.l_range)
        return design, _schedule_of(design)
    return _cached("lpv", scenario, make)


def scheduled_mrac_design(scenario: Scenario) -> ScheduledMracDesign:
    """The scenario's scheduled MRAC around :func:`scheduled_design`'s gain, designed once (cached).

    ``design_scheduled_mrac(lpv, scenario.nominal_crane)`` with its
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
                   lambda: design_scheduled_mrac(scheduled_design(scenario)[0], scenario.nominal_crane))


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
    position : PositionReference, TransferReference or ShapedReference
        The position reference the servo tracks.
    ff_f_c : float or None
        Nominal Coulomb friction of the feedforward [N] (``"coulomb_ff"`` only).
    ff_v_band : float
        Its velocity band [m/s].
    tracked : {"load", "trolley"}
        The servo integrator of the loop, the feedback design's
        (:attr:`HinfDesign.tracked <crane_control.HinfDesign>`,
        :attr:`LpvDesign.tracked <crane_control.LpvDesign>`, or a gain's):
        ``x_e' = r - x_p`` (``"load"``, the paper) or ``x_e' = r - xi``.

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
    tracked: str = "load"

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
        One of :data:`METHODS`.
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

    The loop's servo integrator is the feedback design's
    (:attr:`MethodSetup.tracked`); an adaptive design built around a
    design of another tracked position is refused (``ValueError``): its
    reference model and certificate are about another loop.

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
        return MethodSetup(method, hinf, gain, None, position, tracked=_tracked(gain, None))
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
            mrac = mrac if mrac is not None else design_scheduled_mrac(hinf, scenario.nominal_crane)
        return MethodSetup(method, hinf, gain, mrac, position, tracked=_tracked(gain, mrac))
    if isinstance(hinf, (LpvDesign, ScheduledGain)):
        raise TypeError(f"method {method!r} takes a constant gain (HinfDesign or ServoGain), "
                        f"got {type(hinf).__name__}; the scheduled gain is method 'scheduled_hinf' or 'scheduled'")
    if method == "lqr" and hinf is None:
        hinf = _cached("lqr", scenario, lambda: lqr_integral_gain(scenario.nominal_crane,
                                                                  l_range=scenario.l_range))
    if hinf is None or (method in ADAPTIVE_METHODS and mrac is None):
        d_hinf, d_mrac = scenario_designs(scenario)
        hinf = hinf if hinf is not None else d_hinf
    if method in ADAPTIVE_METHODS:
        mrac = mrac if mrac is not None else d_mrac
    else:
        mrac = None
    if method == "zvd":
        position = zvd_reference(scenario.position_reference, scenario.nominal_crane,
                                 l_range=scenario.l_range)
    if method == "coulomb_ff":
        ff_f_c = float(scenario.nominal_crane.f_c)
    gain = given_gain if given_gain is not None else servo_gain(hinf, "hinf")  # a given hinf is never replaced
    return MethodSetup(method, hinf, gain, mrac, position, ff_f_c, tracked=_tracked(gain, mrac))


def _tracked(gain: Any, mrac: Any) -> str:
    """The loop's tracked position: the gain's; an adaptive design of another one is refused."""
    tracked = tracked_of(gain, None, "method_setup")
    if mrac is not None and tracked_of(mrac, None, "method_setup") != tracked:
        raise ValueError(
            f"the feedback tracks the {tracked} position (tracked = {tracked!r}) but the adaptive design was built "
            f"around a gain that tracks the {mrac.tracked} position (tracked = {mrac.tracked!r}): its reference "
            f"model belongs to another loop; pass mrac= designed around this feedback (design_mrac(hinf) or "
            f"design_scheduled_mrac(lpv))")
    return tracked


def shaped_impulses(
    position: Any,
) -> tuple[PositionReference | TransferReference, tuple[float, ...], tuple[float, ...]]:
    """``(base, amplitudes, times)`` of a position reference: one unit impulse for an unshaped one.

    The fused kernel evaluates ``Σ a_i base(t - t_i)`` for a base that is
    eq. (29) (:class:`~crane_control.PositionReference`) or a
    :class:`~crane_control.TransferReference`; any other base is refused.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.methods import shaped_impulses
    >>> shaped_impulses(cc.TransferReference(0.6, 1.5))
    (TransferReference(distance=0.6, duration=1.5, t_start=0.0), (1.0,), (0.0,))
    >>> base, amplitudes, times = shaped_impulses(cc.zvd_reference(cc.TransferReference(0.6, 1.5)))
    >>> type(base).__name__, amplitudes
    ('TransferReference', (0.25, 0.5, 0.25))
    """
    kernel_bases = (PositionReference, TransferReference)
    if isinstance(position, ShapedReference):
        if not isinstance(position.base, kernel_bases):
            raise TypeError(f"the fused kernel shapes eq. (29) or a TransferReference only; the base is "
                            f"{type(position.base).__name__}")
        return position.base, position.amplitudes, position.times
    if isinstance(position, kernel_bases):
        return position, (1.0,), (0.0,)
    raise TypeError(f"position reference must be a PositionReference, TransferReference or ShapedReference, "
                    f"got {position!r}")
