"""The package's controllers on the cranebench benchmark (optional extra ``bench``).

`cranebench <https://pypi.org/project/cranebench/>`_ fixes a planar crane
with hoisting (1,500 kg trolley, 4,000 kg payload, 12 m rope, force inputs
with slew-rate and saturation limits, Kaimal wind), a paired Latin-hypercube
uncertainty design, a fixed-step runner and a frozen metric module.  This
module puts the package's methods on that bench as cranebench
``Controller`` objects, and uses cranebench's code unmodified for the plant,
the wind, the design, the integration and the metrics.

Importing this module imports cranebench; ``crane_control`` itself does not
import this module, so cranebench stays an optional dependency.

Mapping of the plant
--------------------
cranebench's :class:`~cranebench.plants.planar.PlanarCrane` has the state
``[x, l, θ, x', l', θ']`` and the inputs ``[F_x, F_l]`` [N] (trolley force,
hoist force).  The package's crane has ``q = (ξ, γ, l)`` and drive currents
``I_t, I_h`` with the forces ``k_tj I_t`` and ``k_tl I_h``.  The mapping
(:func:`crane_parameters`):

* ``ξ = x``, ``l = l`` and ``γ = -θ``: cranebench's payload is at
  ``x + l sin θ``, the package's at ``ξ - l sin γ``.  The equations of
  motion then coincide term by term (checked in
  ``tests/test_cranebench_adapter.py`` against cranebench's own
  ``dynamics``).
* Force drives without a motor model: every gear ratio, efficiency, pinion
  and reel radius and torque constant is 1, so ``k_tj = k_tl = 1 N/A`` and
  the package's "currents" ARE the forces in newtons.  The trolley rotor
  inertia is set to 1e-9 kg m² (it must be > 0) so ``m_j = m_t + m_p`` to
  1e-9 kg; the hoist inertia ``J_phi = m_winch`` [kg m² at a 1 m reel]
  gives ``m_l = m_p + m_winch``.
* Friction: cranebench's trolley drive has viscous damping ``b_x`` and no
  Coulomb or static friction, so ``f_v = b_x`` and ``f_s = f_c = 0``.  This
  enters the package's design as its matched friction disturbance, and the
  MRAC's third weight (``W_3* = f_v / k_tj``) adapts to it.
* Not represented in the package's model, hence unmodelled for our
  designs: the hoist damping ``b_l`` (120 N s/m), the swing damping
  ``c_theta`` (40 N m s/rad), the wind drag on the payload, the slew-rate
  limit and the saturation of the forces.  The runner applies all of them
  to every controller alike.

The designs are made once, for the NOMINAL cranebench parameters, over a
rope range (:func:`rope_range`) that covers the uncertainty design's rope
factors and the hoisting of the manoeuvres; each realisation's true
parameters are not given to our controllers (cranebench's LQR baseline
re-linearises on each realisation's true plant, our methods do not).

The scheduled method (``"scheduled"``: the gain ``K(l) = Y(l) X(l)⁻¹`` of
:func:`~crane_control.lpv.design_lpv` with the MRAC of
:func:`~crane_control.scheduled_mrac.design_scheduled_mrac`, ``P(l) = X(l)⁻¹``
and its dead zone) is designed over the same rope range with the package's
defaults, which scale with the crane: rate bound
:func:`~crane_control.lpv.default_rate_bound`, decay rate
:func:`~crane_control.lpv.default_decay`, the weights of
:func:`~crane_control.default_weights`, effort weight 1.  The dead zone's
default ``e_0`` is the tracking error a constant static friction ``f_s``
would leave; the bench's drive has no static friction (``f_s = 0``), so on
the bench ``e_0 = 0`` and the law is eq. (22) with ``P(l)``.

Trolley tracking (the recommended controller)
----------------------------------------------
cranebench scores the TROLLEY against its trajectory (20 m in 20 s).  The
paper's servo integrates the load position and sees the reference only
through its integrator, so it lags the transfer.  :class:`TrackingController`
(``"tracking"``, :data:`RECOMMENDED`) is the two-degree-of-freedom law
``u = u*(t) + K (x_s - x_s*(t))`` with the trolley as the tracked output:
the nominal ``(x_s*, u*)`` follows from the bench's trajectory and its
derivatives (:func:`unit_profile`), the servo integrator integrates the
trolley's error, and ``K`` is :func:`design_tracking`'s LQR gain, weighted by
Bryson's rule on the bench's own sizes (tracking tolerance, swing bound,
trajectory speed, drive force) with no pole region, so the trolley is not
made to damp the swing at the expense of tracking.  The tolerance is the one
knob from tracking to sway (``benchmarks/cranebench_pareto.md``).  It is
designed on the nominal crane without wind, as the other methods.

Controller states
-----------------
The controller keeps the servo integrator ``x_e = ∫(r - y)``, the MRAC
reference model ``x_r`` and the adaptive weights ``Ŵ`` between calls.  The
runner calls it on its control grid (10 ms); between two calls the
controller ODEs are integrated with ``substeps`` classical RK4 substeps, with
the measured plant state (and hence ``y``, ``l`` and the regressor's ``ξ'``)
held at its value of the previous call (a zero-order hold of the
measurement, so the law is causal) and the reference ``r(t)`` evaluated
continuously.  The command is then computed from the new measurement.
"""

from __future__ import annotations

import contextlib
import math
from abc import abstractmethod
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from cranebench.controllers import BASELINES, Controller
from cranebench.plants.planar import G, PlanarParams
from cranebench.reference import Manoeuvre
from cranebench.runner import Campaign
from cranebench.uncertainty import DEFAULT_FACTORS
from scipy.linalg import expm

from . import equations as eq
from ._validation import crane_parameters as check_crane
from ._validation import positive_real
from .baselines import lqr_integral_gain
from .gains import ServoGain, servo_gain
from .hinf import HinfDesign, HinfLimits, design_hinf
from .linear import servo_matrices, tracked_of
from .lpv import LpvDesign, default_rate_bound, design_lpv
from .mrac import ADAPTIVE_LAWS, MracDesign, PhiBounds, design_mrac
from .parameters import CraneParameters
from .scheduled_mrac import ScheduledMracDesign, design_scheduled_mrac

__all__ = [
    "crane_parameters",
    "rope_range",
    "bench_scale",
    "scaled_limits",
    "BenchDesigns",
    "design_for_bench",
    "PackageController",
    "package_controllers",
    "all_controllers",
    "hoisting_manoeuvre",
    "peak_hoist_rate",
    "peak_speed",
    "unit_profile",
    "TrackingDesign",
    "design_tracking",
    "TrackingController",
    "RECOMMENDED",
    "DEFAULT_TRACKING_TOLERANCE",
    "DEFAULT_NOMINAL_SWING_DAMPING",
    "REFERENCE_LENGTH",
    "BENCH_ADAPTATION_TIME",
]

#: Geometric-mean rope length [m] of the package's default design range (0.1, 0.7) m, the
#: length at which the default H∞ pole region and MRAC sizes were chosen.
REFERENCE_LENGTH = math.sqrt(0.1 * 0.7)

#: Hoist-servo natural frequency of the laboratory crane [rad/s] (``blocks.hoist_servo``).
_LAB_HOIST_OMEGA = 20.0

#: MRAC adaptation time τ_ad [s] on the bench.  The laboratory's 0.01 s carried over by the time
#: scale (0.01/κ ≈ 0.07 s) makes Ŵ diverge under cranebench's 10 ms held command and force slew
#: limit (peak swing 87 deg on the nominal realisation); 0.5 s diverges too, 1 s is stable but
#: chatters (command total variation 25x the H∞ loop's); 2 s is the smallest value tried
#: (0.07, 0.5, 1, 2 s) that neither diverges nor chatters on the nominal realisation of either
#: manoeuvre.  It was chosen on the nominal plant, before the campaign.
BENCH_ADAPTATION_TIME = 2.0

#: The trolley tracking tolerance [m] that :func:`design_tracking` uses by default: the recommended
#: point of its family (``benchmarks/cranebench_pareto.md`` shows the others).  It is the tightest
#: tolerance of the family (0.02, 0.05, 0.1, 0.2, 0.5, 1 m) that keeps the swing inside the bench's
#: 4.8° on every realisation of cranebench's default 16-realisation design, both manoeuvres; chosen
#: on that design, it is re-run on another design seed in ``benchmarks/cranebench_pareto_seed7.md``.
DEFAULT_TRACKING_TOLERANCE = 0.2

#: Damping ratio of the nominal swing of :class:`TrackingController` (see its Notes).
DEFAULT_NOMINAL_SWING_DAMPING = 0.7

#: The name, in :func:`all_controllers`, of the controller the README recommends on the bench.
RECOMMENDED = "tracking"

#: cranebench's default campaign: its swing bound and control period.
_CAMPAIGN = Campaign()

_TRAPEZOID_BLEND = 0.15  # cranebench's trapezoid: 15 % of the ramp accelerating, 15 % braking

#: Rotor inertia standing in for "no motor" (must be > 0) [kg m^2 at a 1 m pinion].
_NO_ROTOR = 1e-9


def crane_parameters(plant_params: PlanarParams | None = None) -> CraneParameters:
    """The package's :class:`CraneParameters` for a cranebench planar crane.

    Parameters
    ----------
    plant_params : cranebench.plants.planar.PlanarParams, optional
        Default: cranebench's nominal crane.

    Returns
    -------
    CraneParameters
        ``m_p = m_payload``, ``m_t = m_trolley``, ``g`` = cranebench's
        9.80665 m/s², unit drives (``k_tj = k_tl = 1`` N/A, so the currents
        are forces in N), ``m_l = m_p + m_winch``, ``f_v = b_x``,
        ``f_s = f_c = 0``.  See the module notes for what is not mapped.

    Examples
    --------
    >>> from crane_control.cranebench_adapter import crane_parameters
    >>> crane = crane_parameters()  # cranebench's nominal crane
    >>> crane.m_p, crane.m_t, crane.k_tj, crane.f_s  # force drives: the "currents" are newtons
    (4000.0, 1500.0, 1.0, 0.0)
    """
    pp = PlanarParams() if plant_params is None else plant_params
    if not isinstance(pp, PlanarParams):
        raise TypeError(f"plant_params must be a cranebench PlanarParams, got {type(pp).__name__}")
    return CraneParameters(
        m_p=pp.m_payload, m_t=pp.m_trolley, g=G,
        r_jp=1.0, K_gj=1.0, eta_gj=1.0, eta_mj=1.0, K_tj=1.0, J_psi=_NO_ROTOR,
        r_r=1.0, K_gz=1.0, eta_gz=1.0, eta_mz=1.0, K_tz=1.0, J_phi=pp.m_winch,
        f_s=0.0, f_c=0.0, f_v=pp.b_x,
    )


def hoisting_manoeuvre(fraction: float = 1.0 / 3.0, plant_params: PlanarParams | None = None,
                       **kwargs: Any) -> Manoeuvre:
    """cranebench's default manoeuvre, lowering the payload by ``fraction`` of the nominal rope.

    ``Manoeuvre(hoist=fraction * l0, **kwargs)``; the hoisting follows the
    same quintic profile as the transfer (cranebench's convention).

    Examples
    --------
    >>> from crane_control.cranebench_adapter import hoisting_manoeuvre
    >>> manoeuvre = hoisting_manoeuvre()  # lower the payload by a third of the 12 m rope
    >>> manoeuvre.hoist
    4.0
    """
    if not (math.isfinite(fraction) and -1.0 < fraction):
        raise ValueError(f"fraction = {fraction!r} is invalid: it must be finite and > -1 (rope stays > 0)")
    pp = PlanarParams() if plant_params is None else plant_params
    return Manoeuvre(hoist=float(fraction) * pp.l0, **kwargs)


def rope_range(manoeuvres: Iterable[Manoeuvre] | Manoeuvre | None = None,
               plant_params: PlanarParams | None = None,
               factors: Mapping[str, tuple[float, float]] | None = None,
               margin: float = 0.05) -> tuple[float, float]:
    """Rope range ``(l_min, l_max)`` [m] covering the uncertainty design and the hoisting.

    The initial rope is ``l0`` times the design's ``"l0"`` factor (default
    cranebench's (0.75, 1.25)); each manoeuvre changes it by ``hoist``.  The
    range is widened by ``margin`` (relative) on both sides and rounded
    outward to whole metres.

    Examples
    --------
    >>> from cranebench.reference import Manoeuvre
    >>> from crane_control.cranebench_adapter import hoisting_manoeuvre, rope_range
    >>> rope_range()  # the design's rope factor (0.75, 1.25) of 12 m, widened by 5 %
    (8.0, 16.0)
    >>> rope_range([Manoeuvre(), hoisting_manoeuvre()])
    (8.0, 20.0)
    """
    pp = PlanarParams() if plant_params is None else plant_params
    if manoeuvres is None:
        manoeuvres = [Manoeuvre()]
    elif isinstance(manoeuvres, Manoeuvre):
        manoeuvres = [manoeuvres]
    f_lo, f_hi = (factors if factors is not None else DEFAULT_FACTORS).get("l0", (1.0, 1.0))
    lo, hi = math.inf, -math.inf
    for man in manoeuvres:
        for f in (f_lo, f_hi):
            start = pp.l0 * f
            for l in (start, start + man.hoist):
                lo, hi = min(lo, l), max(hi, l)
    if not lo > 0:
        raise ValueError(f"the manoeuvres take the rope to {lo:g} m; it must stay > 0")
    # whole-metre ends: a readable range (and the LMI solver is happier with round vertices)
    return float(math.floor(lo * (1.0 - margin))), float(math.ceil(hi * (1.0 + margin)))


def peak_hoist_rate(manoeuvres: Iterable[Manoeuvre] | Manoeuvre, n: int = 4001) -> float:
    """Largest ``|l'|`` [m/s] of the manoeuvres' rope references, on ``n`` instants of each.

    The instants span ``[0, t_total]``; cranebench's hoisting reference is a
    quintic in time, so a dense grid finds its peak to the grid's
    resolution.

    Examples
    --------
    >>> from cranebench.reference import Manoeuvre
    >>> from crane_control.cranebench_adapter import hoisting_manoeuvre, peak_hoist_rate
    >>> peak_hoist_rate([Manoeuvre(), hoisting_manoeuvre()])  # [m/s]
    0.375
    """
    if isinstance(manoeuvres, Manoeuvre):
        manoeuvres = [manoeuvres]
    peak = 0.0
    for man in manoeuvres:
        ts = np.linspace(0.0, float(man.t_total), int(n))
        peak = max(peak, max(abs(float(man.rope_rate(t))) for t in ts))
    return peak


def unit_profile(manoeuvre: Manoeuvre, t: float) -> tuple[float, float, float]:
    """cranebench's normalised transfer profile ``s(t)`` and its first two derivatives ``(s, s', s'')``.

    ``position(t) = distance s(t)`` and ``rope(t, l0) = l0 + hoist s(t)``;
    the derivatives are analytic, for both of cranebench's kinds.

    Parameters
    ----------
    manoeuvre : cranebench Manoeuvre
        Its ``kind`` must be ``"quintic"`` or ``"trapezoid"``.
    t : float
        Time [s].

    Raises
    ------
    ValueError
        For another ``kind``.

    Notes
    -----
    With ``u = t / t_ramp`` on ``0 < t < t_ramp`` (zero outside): the quintic
    ``s = 10u³ - 15u⁴ + 6u⁵`` has ``s'' = (60u - 180u² + 120u³) / t_ramp²``
    (continuous, zero at both ends); the trapezoid with 15 % blends ``b``
    has ``s'' = ±1 / (b (1 - b) t_ramp²)`` on the blends and 0 between
    (cranebench's ``reference.py``; ``tests/test_cranebench_adapter.py`` pins
    ``s`` and ``s'`` to its ``position`` and ``velocity``).

    Examples
    --------
    >>> from cranebench.reference import Manoeuvre
    >>> from crane_control.cranebench_adapter import unit_profile
    >>> s, s_dot, s_ddot = unit_profile(Manoeuvre(), 5.0)   # a quarter of the 20 s ramp
    >>> round(s, 6), round(s_dot * 20.0, 6), round(s_ddot * 400.0, 6)
    (0.103516, 1.054688, 5.625)
    """
    kind = manoeuvre.kind
    if kind not in ("quintic", "trapezoid"):
        raise ValueError(f"manoeuvre.kind = {kind!r} is unknown; valid kinds: 'quintic', 'trapezoid'")
    T = float(manoeuvre.t_ramp)
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= T:
        return 1.0, 0.0, 0.0
    u = t / T
    if kind == "quintic":
        return (u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u), 30.0 * u * u * (1.0 - u) ** 2 / T,
                (60.0 * u - 180.0 * u * u + 120.0 * u ** 3) / (T * T))
    c = 1.0 / (_TRAPEZOID_BLEND * (1.0 - _TRAPEZOID_BLEND))
    if u < _TRAPEZOID_BLEND:
        return 0.5 * c * u * u, c * u / T, c / (T * T)
    if u < 1.0 - _TRAPEZOID_BLEND:
        return (u - 0.5 * _TRAPEZOID_BLEND) / (1.0 - _TRAPEZOID_BLEND), 1.0 / ((1.0 - _TRAPEZOID_BLEND) * T), 0.0
    v = 1.0 - u
    return 1.0 - 0.5 * c * v * v, c * v / T, -c / (T * T)


def bench_scale(l_range: tuple[float, float]) -> float:
    """Time-scale ratio ``κ = sqrt(L_ref / L)``, ``L = sqrt(l_min l_max)``.

    Pendulum frequencies scale with ``sqrt(g / l)``; κ maps a frequency
    chosen for the package's laboratory range (``L_ref`` =
    :data:`REFERENCE_LENGTH`) to the same multiple of the pendulum
    frequency on a crane of rope length ``L``.

    Examples
    --------
    >>> from crane_control.cranebench_adapter import bench_scale
    >>> print(f"{bench_scale((8.0, 20.0)):.4f}")  # sqrt(sqrt(0.1 * 0.7) / sqrt(8 * 20))
    0.1446
    >>> bench_scale((0.1, 0.7))  # the package's own range
    1.0
    """
    lo, hi = float(l_range[0]), float(l_range[1])
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"l_range = {l_range!r} is invalid: need 0 < l_min < l_max")
    return math.sqrt(REFERENCE_LENGTH / math.sqrt(lo * hi))


def scaled_limits(l_range: tuple[float, float], base: HinfLimits | None = None) -> HinfLimits:
    """The H∞ pole region of ``base`` (default ``HinfLimits()``) scaled by ``sqrt(g/l)``.

    Decay rate and pole speed are multiplied by :func:`bench_scale`; the cone
    (a damping ratio) and the gain bound are kept.  ``design_hinf``'s
    default limits are absolute (0.8 1/s, 30 rad/s, chosen for ropes of
    0.1-0.7 m) and are infeasible for a 12 m rope, hence the explicit
    scaling.

    Examples
    --------
    >>> from crane_control.cranebench_adapter import scaled_limits
    >>> limits = scaled_limits((8.0, 20.0))
    >>> print(f"decay rate {limits.decay_rate:.3f} 1/s, pole speed {limits.max_pole_speed:.2f} rad/s, "
    ...       f"cone {limits.cone_angle:g} deg")
    decay rate 0.116 1/s, pole speed 4.34 rad/s, cone 60 deg
    """
    b = HinfLimits() if base is None else base
    k = bench_scale(l_range)
    return HinfLimits(
        decay_rate=None if b.decay_rate is None else b.decay_rate * k,
        cone_angle=b.cone_angle,
        max_pole_speed=None if b.max_pole_speed is None else b.max_pole_speed * k,
        max_gain=b.max_gain,
    )


@dataclass(frozen=True)
class BenchDesigns:
    """The designs used on the bench: crane, rope range, H∞ and MRAC, and the scheduled method's.

    ``lpv`` (the scheduled gain) and ``scheduled_mrac`` (its MRAC with
    ``P(l)``) are None when :func:`design_for_bench` was asked for no
    scheduled design; ``tracking`` is :func:`design_tracking`'s gain.

    Examples
    --------
    >>> from crane_control.cranebench_adapter import design_for_bench
    >>> designs = design_for_bench(scheduled=False)
    >>> type(designs).__name__, designs.l_range, designs.lpv is None
    ('BenchDesigns', (8.0, 20.0), True)
    >>> type(designs.hinf).__name__, type(designs.mrac).__name__
    ('HinfDesign', 'MracDesign')
    """

    crane: CraneParameters
    l_range: tuple[float, float]
    hinf: HinfDesign
    mrac: MracDesign
    scale: float
    lpv: LpvDesign | None = None
    scheduled_mrac: ScheduledMracDesign | None = None
    tracking: TrackingDesign | None = None


def design_for_bench(plant_params: PlanarParams | None = None,
                     manoeuvres: Iterable[Manoeuvre] | Manoeuvre | None = None,
                     l_range: tuple[float, float] | None = None,
                     limits: HinfLimits | None = None,
                     adaptation_time: float = BENCH_ADAPTATION_TIME, *,
                     scheduled: bool = True,
                     tracking_tolerance: float = DEFAULT_TRACKING_TOLERANCE) -> BenchDesigns:
    """Design H∞ (Theorem 1), MRAC and the scheduled method for the nominal cranebench crane.

    Parameters
    ----------
    plant_params : PlanarParams, optional
        Nominal crane (default cranebench's).
    manoeuvres : Manoeuvre or iterable, optional
        Manoeuvres whose hoisting the rope range must cover (default: the
        default manoeuvre and :func:`hoisting_manoeuvre`).
    l_range : (float, float), optional
        Overrides :func:`rope_range`.
    limits : HinfLimits, optional
        Overrides :func:`scaled_limits`.
    adaptation_time : float
        τ_ad [s] sizing the MRAC's Γ (see :data:`BENCH_ADAPTATION_TIME`),
        of both adaptive methods.
    scheduled : bool
        Also design the scheduled method (``lpv``, ``scheduled_mrac``;
        about 3 s of LMI solves).
    tracking_tolerance : float
        The tolerance of :func:`design_tracking` (``tracking``).

    Raises
    ------
    ValueError
        With ``scheduled``, when a manoeuvre hoists faster than the scheduled
        design's certified rate bound (:func:`peak_hoist_rate`).

    Notes
    -----
    ``design_hinf(crane, l_range, limits=scaled_limits(l_range))`` with the
    package's default weights (which scale with the crane), then
    ``design_mrac(hinf, crane)`` with the laboratory's box Φ (0.5 m s,
    2 m/s) carried over by the time scale ``1/κ`` (:func:`bench_scale`) and
    the length scale ``1/κ²``: ``x_e_max = 0.5/κ³`` m s, ``v_max = 2/κ``
    m/s, and the adaptation time ``adaptation_time``.

    The scheduled method: ``design_lpv(crane, l_range)`` with its defaults
    (they scale with ``l_max``: rate bound ``0.4 sqrt(l_max/0.7)`` m/s, decay
    ``2 sqrt(0.7/l_max)`` 1/s, effort weight 1), then
    ``design_scheduled_mrac(lpv, crane)`` with the same Φ box and
    adaptation time as the proposed method's and its default dead zone
    (``e_0 = 0`` on the bench, which has no static friction).

    Examples
    --------
    >>> from crane_control.cranebench_adapter import design_for_bench
    >>> designs = design_for_bench(scheduled=False)  # the scheduled design adds a few seconds of LMI solves
    >>> designs.hinf.l_range == designs.l_range == (8.0, 20.0)  # the rope range of the bench's manoeuvres
    True
    >>> print(f"time scale {designs.scale:.4f}")
    time scale 0.1446
    """
    p = crane_parameters(plant_params)
    if manoeuvres is None:
        manoeuvres = [Manoeuvre(), hoisting_manoeuvre(plant_params=plant_params)]
    lr = rope_range(manoeuvres, plant_params) if l_range is None else (float(l_range[0]), float(l_range[1]))
    if scheduled:  # before any solve: the scheduled design's certificate holds only up to its rate bound
        rate, bound = peak_hoist_rate(manoeuvres), default_rate_bound(lr)
        if rate > bound:
            raise ValueError(f"a manoeuvre hoists at up to {rate:.4g} m/s, above the scheduled design's certified "
                             f"rate bound {bound:.4g} m/s; hoist slower or pass scheduled=False")
    k = bench_scale(lr)
    hinf = design_hinf(p, l_range=lr, limits=scaled_limits(lr) if limits is None else limits)
    box = PhiBounds(x_e_max=0.5 / k**3, v_max=2.0 / k)
    mrac = design_mrac(hinf, p, adaptation_time=adaptation_time, phi_bounds=box)
    tracking = design_tracking(plant_params, manoeuvres, lr, tolerance=tracking_tolerance)
    if not scheduled:
        return BenchDesigns(crane=p, l_range=lr, hinf=hinf, mrac=mrac, scale=k, tracking=tracking)
    lpv = design_lpv(p, l_range=lr)  # its default rate bound is default_rate_bound(lr), checked above
    smrac = design_scheduled_mrac(lpv, p, adaptation_time=adaptation_time, phi_bounds=box)
    return BenchDesigns(crane=p, l_range=lr, hinf=hinf, mrac=mrac, scale=k, lpv=lpv, scheduled_mrac=smrac,
                        tracking=tracking)


# the controller's states: x_e, x_r[0..4], W_hat[0..2] and the hoist servo's integral e_int
_N_STATES = 10


class _HeldMeasurementController(Controller):
    """What the package's bench controllers share: the plant mapping, the held-measurement RK4 and the hoist servo.

    A subclass sets ``_n_states`` and defines ``_rates(tau, z, meas)``, the
    rates of its states ``z`` with the measurement ``meas`` held, and
    ``_command(t, meas)``, the forces from the new measurement.
    """

    _n_states = 0

    def _init_run_bookkeeping(self, substeps: int, on_divergence: str) -> None:
        if int(substeps) < 1:
            raise ValueError(f"substeps = {substeps!r} is invalid: it must be an integer >= 1")
        if on_divergence not in ("raise", "record"):
            raise ValueError(f"on_divergence = {on_divergence!r} is invalid; valid: 'raise', 'record'")
        self.on_divergence = on_divergence
        self.substeps = int(substeps)
        #: ``(run, t)`` of every run whose controller state became non-finite (``on_divergence="record"``).
        self.divergences: list[tuple[int, float]] = []
        self._run = -1

    def _init_hoist(self, hoist_omega: float | None, hoist_zeta: float, hoist_omega_i: float,
                    l_range: tuple[float, float] | None) -> None:
        if hoist_omega is None:
            hoist_omega = _LAB_HOIST_OMEGA * (bench_scale(l_range) if l_range is not None else 1.0)
        if not (math.isfinite(hoist_omega) and hoist_omega > 0 and math.isfinite(hoist_zeta) and hoist_zeta > 0):
            raise ValueError(f"hoist_omega = {hoist_omega!r} and hoist_zeta = {hoist_zeta!r} must be finite and > 0")
        if isinstance(hoist_omega_i, bool) or not (isinstance(hoist_omega_i, (int, float)) and
                                                    math.isfinite(hoist_omega_i) and hoist_omega_i >= 0):
            raise ValueError(f"hoist_omega_i = {hoist_omega_i!r} must be a finite number >= 0 [rad/s] "
                             "(0: no integral action)")
        self.hoist_omega = float(hoist_omega)
        self.hoist_zeta = float(hoist_zeta)
        self.hoist_omega_i = float(hoist_omega_i)

    # -- cranebench interface ------------------------------------------------------------
    def reset(self, plant, manoeuvre) -> None:
        super().reset(plant, manoeuvre)
        names = list(plant.state_names)
        for required in ("x", "l", "theta"):
            if required not in names:
                raise ValueError(f"{type(self).__name__} needs a planar crane with states x, l, theta; "
                                 f"got {tuple(names)}")
        self._idx = tuple(names.index(s) for s in ("x", "l", "theta"))
        self._nq = len(names) // 2
        self._z = np.zeros(self._n_states)
        self._run += 1
        self._t_prev: float | None = None
        self._meas_prev: tuple[float, ...] | None = None

    def _measure(self, x: np.ndarray) -> tuple[float, float, float, float, float, float]:
        """``(ξ, γ, ξ', γ', l, l')`` in the package's coordinates (``ξ`` from the start, ``γ = -θ``)."""
        ix, il, ith = self._idx
        nq = self._nq
        xi = float(x[ix]) - float(self.x0[ix])
        l = float(x[il])
        gamma = -float(x[ith])
        return xi, gamma, float(x[nq + ix]), -float(x[nq + ith]), l, float(x[nq + il])

    def _step(self, t: float, x: np.ndarray) -> tuple[float, ...] | None:
        """Advance the states to ``t`` on the held previous measurement; the new one, or None once diverged."""
        if self._t_prev is not None and t > self._t_prev:
            self._advance(self._t_prev, t, self._meas_prev)
        meas = self._measure(x)
        self._t_prev, self._meas_prev = t, meas
        return meas if np.all(np.isfinite(self._z)) else None

    def _advance(self, t0: float, t1: float, meas) -> None:
        if not np.all(np.isfinite(self._z)):  # diverged earlier in this run (on_divergence="record")
            return
        h = (t1 - t0) / self.substeps
        z = self._z
        t = t0
        finite = True
        # recording: a diverging state overflows on its way to inf; that is what is recorded, not warned about
        quiet = np.errstate(all="ignore") if self.on_divergence == "record" else contextlib.nullcontext()
        with quiet:
            for _ in range(self.substeps):
                k1 = self._rates(t, z, meas)
                k2 = self._rates(t + 0.5 * h, z + 0.5 * h * k1, meas)
                k3 = self._rates(t + 0.5 * h, z + 0.5 * h * k2, meas)
                k4 = self._rates(t + h, z + h * k3, meas)
                z = z + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                t += h
                finite = bool(np.all(np.isfinite(z)))
                if not finite:
                    break
        if not finite:
            if self.on_divergence == "raise":
                raise FloatingPointError(f"{self.name}: controller state became non-finite at t = {t1:g} s: {z}")
            self.divergences.append((self._run, float(t1)))
            z = np.full(self._n_states, np.nan)
        self._z = z

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        t = float(t)
        meas = self._step(t, x)
        if meas is None:  # diverged (on_divergence="record"): no command any more
            return np.full(2, np.nan)
        return self._command(t, meas)

    @abstractmethod
    def _rates(self, tau: float, z: np.ndarray, meas) -> np.ndarray:
        """The rates of the states ``z`` at ``tau`` with the measurement ``meas`` held."""

    @abstractmethod
    def _command(self, t: float, meas: tuple[float, ...]) -> np.ndarray:
        """``[F_x, F_l]`` [N] at ``t`` from the new measurement, the states advanced to ``t``."""


class PackageController(_HeldMeasurementController):
    """A package method (H∞ servo, optionally with MRAC) as a cranebench ``Controller``.

    Parameters
    ----------
    gain : HinfDesign, ServoGain, LpvDesign or any object with ``K_at(l)``
        The servo gain, ``u_rc = K x_s`` (the package's convention, eq. (14)),
        ``x_s = [ξ, γ, ξ', γ', x_e]``.  An object with ``K_at(l)`` (a
        rope-scheduled gain) is evaluated at the measured rope length, held
        at the ends of its ``l_range`` when it has one (as
        :func:`~crane_control.blocks.scheduled_gain` does).
    crane : CraneParameters
        The crane the controller is designed for (:func:`crane_parameters`):
        its nominal payload for the hoist's gravity compensation and its
        model for the MRAC reference model.
    mrac : MracDesign or ScheduledMracDesign, optional
        With an ``MracDesign``, the proposed method ``I_t = K x_s - Ŵ^T φ(x_s)``
        (eqs. (18)-(22)); with a ``ScheduledMracDesign`` (then ``gain`` must
        be its ``lpv``), the scheduled method: reference model
        ``A_s(l) + B_s(l) K(l)``, ``s = e_tᵀ P(l) B_s(l)`` and the dead-zone
        σ law of :func:`~crane_control.blocks.scheduled_adaptive_law`;
        without it the conventional method ``I_t = K x_s``.
    law : {"sigma", "emod", "projection"}
        Adaptive law of an ``MracDesign`` (the paper's is "sigma"); a
        ``ScheduledMracDesign`` has its own dead-zone σ law and takes "sigma"
        only.
    hoist_omega, hoist_zeta : float
        Rope-length servo (the package's ``hoist_servo`` law, gravity
        compensation + acceleration feedforward + PD): natural frequency
        [rad/s] (default the laboratory's 20 rad/s times
        :func:`bench_scale` of the design's rope range) and damping ratio.
    hoist_omega_i : float
        The rope-length servo's integral action, its third pole [rad/s]
        (:func:`crane_control.equations.hoist_gains`): 0 (the default) is
        the PD servo, > 0 integrates ``l_r - l`` as a controller state, so a
        payload other than the design's leaves no rope-length offset.
    substeps : int
        RK4 substeps of the controller ODEs per control period.
    name : str, optional
    on_divergence : {"raise", "record"}
        When the controller's own state becomes non-finite: raise
        ``FloatingPointError`` (default), or record ``(run, t)`` in
        :attr:`divergences` (``run`` counts the ``reset`` calls from 0) and
        command NaN forces for the rest of the run, so that cranebench's
        integrator stops the run as it does for a diverging plant (a
        benchmark then records the divergence instead of aborting).

    Notes
    -----
    Trolley force ``F_x = k_tj I_t`` with ``k_tj = 1``: the command is
    ``I_t`` itself.  Hoist force ``F_l = k_tl I_h`` with
    ``I_h = (m_l (l_r'' + k_d (l_r' - l') + k_p (l_r - l) + k_i ∫(l_r - l)) - m_p g) / k_tl``
    and the gains of :func:`crane_control.equations.hoist_gains` (``k_i = 0``
    without integral action; :func:`crane_control.equations.hoist_current`); ``l_r`` is the
    manoeuvre's ``rope(t, l0)``, ``l_r'`` its ``rope_rate`` and ``l_r''``
    a central difference of ``rope_rate`` (h = 1 ms).  The servo reference is
    ``r = x0 + position(t)`` of the manoeuvre, the output the true payload
    position ``y = ξ - l sin γ``.

    Examples
    --------
    One call on cranebench's nominal crane at rest: no trolley force, and the
    hoist holds the 4 t payload (``-m_p g``):

    >>> from cranebench.plants.planar import PlanarCrane
    >>> from cranebench.reference import Manoeuvre
    >>> from crane_control.cranebench_adapter import PackageController, crane_parameters, design_for_bench
    >>> designs = design_for_bench(scheduled=False)
    >>> controller = PackageController(designs.hinf, crane_parameters(), mrac=designs.mrac)
    >>> plant = PlanarCrane()
    >>> controller.reset(plant, Manoeuvre())
    >>> F_x, F_l = controller(0.0, plant.initial_state())
    >>> print(f"F_x = {F_x:.1f} N, F_l = {F_l:.1f} N")
    F_x = 0.0 N, F_l = -39226.6 N
    >>> controller.name, sorted(controller.states)
    ('proposed', ['W_hat', 'x_e', 'x_r'])
    """

    _n_states = _N_STATES  # x_e, x_r[0..4], W_hat[0..2], the hoist servo's e_int

    def __init__(self, gain: Any, crane: CraneParameters, mrac: MracDesign | None = None,
                 law: str = "sigma", hoist_omega: float | None = None, hoist_zeta: float = 1.0,
                 hoist_omega_i: float = 0.0, substeps: int = 4, name: str | None = None,
                 on_divergence: str = "raise") -> None:
        if crane is None:  # the crane the controller is designed for has no default here
            raise TypeError("crane must be a CraneParameters, got NoneType")
        check_crane(crane, "crane")
        if law not in ADAPTIVE_LAWS:
            raise ValueError(f"unknown adaptive law {law!r}; valid laws are {list(ADAPTIVE_LAWS)}")
        self._init_run_bookkeeping(substeps, on_divergence)
        self._scheduled = isinstance(mrac, ScheduledMracDesign)
        if self._scheduled:
            if gain is not mrac.lpv:
                raise ValueError("a ScheduledMracDesign adapts around its own gain: pass gain=mrac.lpv "
                                 "(its P(l) = X(l)^-1 belongs to that LpvDesign)")
            if law != "sigma":
                raise ValueError(f"law = {law!r} is invalid with a ScheduledMracDesign: its adaptive law is the "
                                 "dead-zone sigma law ('sigma')")
        elif mrac is not None and not isinstance(mrac, MracDesign):
            raise TypeError(f"mrac must be an MracDesign, a ScheduledMracDesign or None, got {type(mrac).__name__}")
        self._gain = gain if callable(getattr(gain, "K_at", None)) else servo_gain(gain, "gain")
        tracked = tracked_of(self._gain, None, "PackageController")
        if tracked != "load":  # its integrator and reference model are the paper's x_e' = r - x_p
            raise ValueError(f"PackageController integrates the load position error (x_e' = r - x_p); the gain "
                             f"tracks the {tracked} position (tracked = {tracked!r}), whose loop it does not run")
        ends = getattr(gain, "l_range", None) if callable(getattr(gain, "K_at", None)) else None
        self._gain_range = None if ends is None else (float(ends[0]), float(ends[1]))
        self._sched_l: float | None = None
        self.crane = crane
        self.mrac = mrac
        self.law = law
        l_range = getattr(gain, "l_range", None) or (mrac.l_range if mrac is not None else None)
        self._init_hoist(hoist_omega, hoist_zeta, hoist_omega_i, l_range)
        self.name = name or ("scheduled" if self._scheduled else "proposed" if mrac is not None else "conventional")
        self._P = eq.pack_parameters(crane)
        if self._scheduled:
            self._Gamma = np.diag(np.asarray(mrac.Gamma, dtype=float)).copy()
            self._b0 = eq.servo_input_gain(self._P)
        elif mrac is not None:
            self._PB = np.ascontiguousarray(mrac.PB)
            self._Gamma = np.diag(np.asarray(mrac.Gamma, dtype=float)).copy()
            self._Kr = np.asarray(mrac.K, dtype=float).reshape(5)
        self._z = np.zeros(self._n_states)

    def _K(self, l: float) -> np.ndarray:
        if self._scheduled:
            return self._schedule(l)[0]
        if self._gain_range is not None:
            l = min(max(l, self._gain_range[0]), self._gain_range[1])
        return np.asarray(self._gain.K_at(l), dtype=float).reshape(5)

    def _schedule(self, l: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``K(l)``, ``P(l) B_s(l)`` and ``P(l)`` of the scheduled design, ``l`` held in range (cached per ``l``)."""
        lo, hi = self.mrac.l_range
        l = min(max(l, lo), hi)
        if l != self._sched_l:
            lpv = self.mrac.lpv
            X = lpv.X(l)
            B = np.zeros(5)
            B[2], B[3] = self._b0, self._b0 / l
            self._sched = (np.asarray(lpv.K(l), dtype=float).reshape(5), np.linalg.solve(X, B),
                           np.linalg.inv(X))
            self._sched_l = l
        return self._sched

    def _scheduled_rates(self, z: np.ndarray, meas, r: float, dz: np.ndarray) -> None:
        """Reference model and dead-zone law of the scheduled MRAC (see the class Notes) into ``dz[1:9]``."""
        xi, gamma, xi_dot, gamma_dot, l, _ = meas
        K, PB, P = self._schedule(l)
        xr = z[1:6]
        dz[1:6] = eq.servo_rhs(self._P, l, xr[0], xr[1], xr[2], xr[3], xr[4], float(K @ xr), r)
        e = xr - np.array([xi, gamma, xi_dot, gamma_dot, z[0]])
        W = z[6:9]
        d = self.mrac
        mu = 1.0
        if d.dead_zone > 0.0:
            mu = eq.dead_zone_weight(float(e @ P @ e), d.dead_zone)
            if mu == 0.0:
                dz[6:9] = -d.sigma_zone * W
                return
        s = float(e @ PB)
        phi = np.array(eq.basis_functions(d.f_cv, self._P[eq.P_KTJ], z[0], xi_dot))
        dz[6:9] = mu * (-self._Gamma * phi * s - d.sigma * W) - (1.0 - mu) * d.sigma_zone * W

    def _rates(self, tau: float, z: np.ndarray, meas) -> np.ndarray:
        xi, gamma, xi_dot, gamma_dot, l, _ = meas
        r = self.man.position(tau)
        y = xi - l * math.sin(gamma)
        dz = np.zeros(self._n_states)
        dz[0] = r - y
        if self.hoist_omega_i > 0.0:
            dz[9] = self._rope_reference(tau)[0] - l
        if self._scheduled:
            self._scheduled_rates(z, meas, r, dz)
        elif self.mrac is not None:
            P = self._P
            xr = z[1:6]
            Kr = self._Kr
            uc = float(Kr @ xr)
            dz[1:6] = eq.servo_rhs(P, l, xr[0], xr[1], xr[2], xr[3], xr[4], uc, r)
            xs = (xi, gamma, xi_dot, gamma_dot, z[0])
            s = eq.tracking_signal(self._PB, l, *(xr[i] - xs[i] for i in range(5)))
            f1, f2, f3 = eq.basis_functions(self.mrac.f_cv, P[eq.P_KTJ], z[0], xi_dot)
            g1, g2, g3 = self._Gamma
            W1, W2, W3 = z[6], z[7], z[8]
            if self.law == "sigma":
                w = eq.adaptive_rate(g1, g2, g3, self.mrac.sigma, f1, f2, f3, s, W1, W2, W3)
            elif self.law == "emod":
                w = eq.emod_rate(g1, g2, g3, self.mrac.sigma_e, f1, f2, f3, s, W1, W2, W3)
            else:
                w = eq.projection_rate(g1, g2, g3, self.mrac.W_max, self.mrac.proj_eps, f1, f2, f3, s,
                                       W1, W2, W3)
            dz[6:9] = w
        return dz

    def _rope_reference(self, t: float) -> tuple[float, float, float]:
        man = self.man
        l0 = float(self.x0[self._idx[1]])
        h = 1e-3
        acc = (man.rope_rate(t + h) - man.rope_rate(t - h)) / (2 * h)
        return man.rope(t, l0), man.rope_rate(t), acc

    def _command(self, t: float, meas: tuple[float, ...]) -> np.ndarray:
        xi, gamma, xi_dot, gamma_dot, l, l_dot = meas
        x_e = float(self._z[0])
        K = self._K(l)
        I_t = float(K @ np.array([xi, gamma, xi_dot, gamma_dot, x_e]))
        if self.mrac is not None:
            f1, f2, f3 = eq.basis_functions(self.mrac.f_cv, self._P[eq.P_KTJ], x_e, xi_dot)
            W = self._z[6:9]
            I_t -= float(W[0] * f1 + W[1] * f2 + W[2] * f3)
        l_ref, l_ref_dot, l_ref_ddot = self._rope_reference(t)
        I_h = eq.hoist_current(self._P, self.hoist_omega, self.hoist_zeta, l, l_dot, l_ref, l_ref_dot,
                               l_ref_ddot, self.hoist_omega_i, float(self._z[9]))
        return np.array([self._P[eq.P_KTJ] * I_t, self._P[eq.P_KTL] * I_h])

    # -- introspection --------------------------------------------------------------------
    @property
    def states(self) -> dict[str, np.ndarray]:
        """The controller's states: ``x_e``, ``x_r`` (5), ``W_hat`` (3) and, with integral action, ``hoist_e_int``."""
        states = {"x_e": self._z[:1].copy(), "x_r": self._z[1:6].copy(), "W_hat": self._z[6:9].copy()}
        if self.hoist_omega_i > 0.0:
            states["hoist_e_int"] = self._z[9:10].copy()
        return states



@dataclass(frozen=True)
class TrackingDesign:
    """The trolley-tracking gain of :func:`design_tracking` and the sizes it was designed from.

    Attributes
    ----------
    gain : ServoGain
        ``u_rc = K x_s`` with ``x_s = [ξ, γ, ξ', γ', x_e]`` and the trolley
        integrator ``x_e' = r - ξ`` (``gain.tracked == "trolley"``).
    Q, R : ndarray
        The LQR weights (Bryson's rule on the sizes below).
    l_design : float
        Rope length of the design model [m], ``sqrt(l_min l_max)``.
    l_range : (float, float)
        Rope range over which the frozen and sampled loops were checked [m].
    tolerance, swing_limit, speed, force_limit : float
        The acceptable sizes [m, rad, m/s, N] of trolley error, swing,
        trolley speed and drive force.
    control_period : float
        Sample period [s] of the sampled-loop check.
    slowest_pole : float
        Largest real part of the frozen continuous closed-loop poles over
        ``l_range`` [1/s] (< 0).
    sampled_radius : float
        Largest spectral radius of the zero-order-hold loop at
        ``control_period`` over ``l_range`` (< 1).
    """

    gain: ServoGain
    Q: np.ndarray
    R: np.ndarray
    l_design: float
    l_range: tuple[float, float]
    tolerance: float
    swing_limit: float
    speed: float
    force_limit: float
    control_period: float
    slowest_pole: float
    sampled_radius: float


def peak_speed(manoeuvres: Iterable[Manoeuvre] | Manoeuvre, n: int = 4001) -> float:
    """Largest trolley reference speed ``|position'(t)|`` [m/s] of the manoeuvres, on ``n`` instants of each.

    Examples
    --------
    >>> from cranebench.reference import Manoeuvre
    >>> from crane_control.cranebench_adapter import peak_speed
    >>> peak_speed(Manoeuvre())   # the quintic's 1.875 D / T
    1.875
    """
    if isinstance(manoeuvres, Manoeuvre):
        manoeuvres = [manoeuvres]
    return max(max(abs(float(man.velocity(t))) for t in np.linspace(0.0, float(man.t_ramp), int(n)))
               for man in manoeuvres)


def _positive(value: float, name: str, upper: float = math.inf, unit: str = "") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0.0 < value < upper):
        bound = f"in (0, {upper:g})" if math.isfinite(upper) else "finite and > 0"
        raise ValueError(f"{name} = {value!r} is invalid: it must be {bound}{unit}")
    return float(value)


def design_tracking(plant_params: PlanarParams | None = None,
                    manoeuvres: Iterable[Manoeuvre] | Manoeuvre | None = None,
                    l_range: tuple[float, float] | None = None, *,
                    tolerance: float = DEFAULT_TRACKING_TOLERANCE,
                    swing_limit: float | None = None,
                    control_period: float | None = None) -> TrackingDesign:
    """The bench's trolley-tracking servo gain: LQR with a trolley integrator, Bryson-weighted on its limits.

    Parameters
    ----------
    plant_params : PlanarParams, optional
        Nominal crane (default cranebench's); its ``u_max[0]`` is the force size.
    manoeuvres : Manoeuvre or iterable, optional
        Their rope range (:func:`rope_range`) and peak speed
        (:func:`peak_speed`); default the default manoeuvre and
        :func:`hoisting_manoeuvre`.
    l_range : (float, float), optional
        Overrides :func:`rope_range`.
    tolerance : float
        Acceptable trolley tracking error [m], > 0: **the one knob from
        tracking to sway**.  Smaller weights the trolley error and its
        integral more against the swing (tighter tracking, more swing);
        larger leaves more of the weight to the swing.  Default
        :data:`DEFAULT_TRACKING_TOLERANCE`.
    swing_limit : float, optional
        Acceptable swing [rad], in (0, π/2); default cranebench's swing bound
        (4.8°).
    control_period : float, optional
        Sample period of the sampled-loop check [s]; default cranebench's
        10 ms.

    Returns
    -------
    TrackingDesign

    Raises
    ------
    ValueError
        A size out of range, or a frozen loop in ``l_range`` that is not
        stable in continuous time or behind a zero-order hold at
        ``control_period`` (the message names the rope length).

    Notes
    -----
    :func:`~crane_control.baselines.lqr_integral_gain` on the servo model
    with ``x_e' = r - ξ`` (``tracked="trolley"``) at
    ``l_design = sqrt(l_min l_max)``, with Bryson's rule on the bench's own
    sizes: ``Q = diag(1/e², 1/γ_m², 1/v², 1/(γ_m ω)², (ω/e)²)`` and
    ``R = 1/F²``, ``e`` the tolerance, ``γ_m`` the swing limit, ``v`` the
    manoeuvres' peak speed, ``ω = sqrt(g/l_design)`` the pendulum frequency
    (so the swing rate and the integral's sizes are the swing and the
    error over one pendulum time) and ``F = u_max[0]`` the drive's force.
    No decay bound or pole region is imposed: the pendulum keeps the
    damping the objective gives it, so the trolley is not made to damp the
    swing at the expense of tracking.  The gain is designed at one length,
    and its frozen loops are checked over the rope range, in continuous
    time and with the ZOH at the control period (``ZOH(A_s, B_s)`` closed by
    ``K``).  This is a check of frozen loops, not a certificate for a
    varying rope.

    Examples
    --------
    >>> from crane_control.cranebench_adapter import design_tracking
    >>> design = design_tracking()
    >>> design.gain.tracked, design.l_range, round(design.l_design, 2)
    ('trolley', (8.0, 20.0), 12.65)
    >>> design.slowest_pole < 0 and design.sampled_radius < 1
    True
    """
    pp = PlanarParams() if plant_params is None else plant_params
    p = crane_parameters(pp)
    if manoeuvres is None:
        manoeuvres = [Manoeuvre(), hoisting_manoeuvre(plant_params=plant_params)]
    manoeuvres = [manoeuvres] if isinstance(manoeuvres, Manoeuvre) else list(manoeuvres)
    lr = rope_range(manoeuvres, plant_params) if l_range is None else (float(l_range[0]), float(l_range[1]))
    e = _positive(tolerance, "tolerance", unit=" [m]")
    g_m = _positive(math.radians(_CAMPAIGN.swing_bound_deg) if swing_limit is None else swing_limit,
                    "swing_limit", math.pi / 2, " [rad]")
    Ts = _positive(_CAMPAIGN.control_dt if control_period is None else control_period, "control_period",
                   unit=" [s]")
    v = _positive(peak_speed(manoeuvres), "the manoeuvres' peak speed", unit=" [m/s]")
    F = _positive(float(np.asarray(pp.u_max, dtype=float)[0]), "u_max[0]", unit=" [N]")
    l_design = math.sqrt(lr[0] * lr[1])
    w = math.sqrt(p.g / l_design)
    Q = np.diag([1.0 / e**2, 1.0 / g_m**2, 1.0 / v**2, 1.0 / (g_m * w) ** 2, (w / e) ** 2])
    R = np.array([[1.0 / F**2]])
    gain = lqr_integral_gain(p, l_design, Q, R, lr, tracked="trolley")
    slowest, radius = _check_frozen_loops(p, gain.K, lr, Ts, "trolley")
    return TrackingDesign(gain=gain, Q=Q, R=R, l_design=l_design, l_range=lr, tolerance=e, swing_limit=g_m,
                          speed=v, force_limit=F, control_period=Ts, slowest_pole=slowest, sampled_radius=radius)


def _check_frozen_loops(p: CraneParameters, K: np.ndarray, l_range: tuple[float, float], Ts: float,
                        tracked: str, n: int = 61) -> tuple[float, float]:
    """Largest pole real part and ZOH spectral radius of ``A_s(l) + B_s(l) K`` over ``n`` lengths; raise if unstable."""
    slowest, radius = -math.inf, 0.0
    for l in np.linspace(l_range[0], l_range[1], n):
        A, B, _, _ = servo_matrices(p, float(l), tracked)
        re = float(np.linalg.eigvals(A + B @ K).real.max())
        M = expm(np.block([[A, B], [np.zeros((1, 6))]]) * Ts)  # ZOH: [[Φ, Γ], [0, 1]]
        rho = float(np.abs(np.linalg.eigvals(M[:5, :5] + M[:5, 5:] @ K)).max())
        if not (re < 0.0 and rho < 1.0):
            raise ValueError(f"the tracking gain does not stabilise the frozen loop at l = {l:.4g} m: largest pole "
                             f"real part {re:.3g} 1/s, ZOH spectral radius {rho:.6f} at T_s = {Ts:g} s "
                             "(need < 0 and < 1); use a larger tolerance")
        slowest, radius = max(slowest, re), max(radius, rho)
    return slowest, radius


class TrackingController(_HeldMeasurementController):
    """Two-degree-of-freedom trolley tracking on the bench: ``I_t = u*(t) + K (x_s - x_s*(t))``.

    Parameters
    ----------
    design : TrackingDesign or gain
        :func:`design_tracking`'s design, or any servo gain with the trolley
        integrator (``tracked == "trolley"``: a ``ServoGain``, an
        ``HinfDesign`` ...).
    crane : CraneParameters
        The crane the controller is designed for (:func:`crane_parameters`):
        the nominal's masses and viscous friction, the hoist's payload.
    swing_damping : float
        Damping ratio ``ζ*`` of the nominal swing, >= 0 (default
        :data:`DEFAULT_NOMINAL_SWING_DAMPING`; 0 is the model's own undamped
        swing); see Notes.
    hoist_omega, hoist_zeta, hoist_omega_i : float
        The rope-length servo, as in :class:`PackageController`.
    substeps : int
        RK4 substeps of the controller ODEs per control period.
    name : str
    on_divergence : {"raise", "record"}
        As in :class:`PackageController`.

    Notes
    -----
    The nominal follows the bench's trajectory with the trolley:
    ``ξ* = D s(t)``, ``ξ'* = D s'(t)``, ``ξ''* = D s''(t)``
    (:func:`unit_profile`) and the rope ``l* = l0 + H s(t)``.  The trolley's
    error is integrated, ``x_e' = r - ξ`` with ``r = ξ*`` (so ``x_e* = 0``).
    The swing along it solves the linearised pendulum
    ``l* γ*'' + 2 l*' γ*' + g γ* = ξ''* - 2 ζ* ω* l* γ*'``,
    ``ω* = sqrt(g / l*)``, from rest; the nominal current is the trolley
    row of the same model, exact for that swing:
    ``u* = ((m_j - m_p) ξ''* + m_p (g - l*'') γ* + f_v ξ'*) / k_tj``.

    Why a damped nominal swing.  With the trolley as the tracked output the
    undamped pendulum is the zero dynamics: a nominal that follows the
    trajectory exactly has ``ζ* = 0`` and keeps the swing the trajectory
    excites after it ends (cranebench's quintic starts with a jump of
    jerk, i.e. of the quasi-static swing rate ``ξ'''/g``), and the feedback
    would hold the load to that oscillation.  ``ζ* > 0`` makes the nominal
    the swing that the feedback is asked to impose: its trolley row stays
    exact, and the term ``2 ζ* ω* l* γ*'`` is what the trolley must supply
    through ``K``.

    The states ``[x_e, γ*, γ*']`` (and the hoist servo's integral with
    ``hoist_omega_i > 0``) are integrated between calls with ``substeps``
    RK4 substeps on the held measurement, as in :class:`PackageController`.

    Examples
    --------
    >>> from cranebench.plants.planar import PlanarCrane
    >>> from cranebench.reference import Manoeuvre
    >>> from crane_control.cranebench_adapter import TrackingController, crane_parameters, design_tracking
    >>> controller = TrackingController(design_tracking(), crane_parameters())
    >>> plant = PlanarCrane()
    >>> controller.reset(plant, Manoeuvre())
    >>> F_x, F_l = controller(0.0, plant.initial_state())
    >>> print(f"F_x = {F_x:.1f} N, F_l = {F_l:.1f} N")
    F_x = 0.0 N, F_l = -39226.6 N
    """

    _n_states = 4  # x_e, gamma*, gamma*', the hoist servo's e_int

    def __init__(self, design: Any, crane: CraneParameters, *,
                 swing_damping: float = DEFAULT_NOMINAL_SWING_DAMPING, hoist_omega: float | None = None,
                 hoist_zeta: float = 1.0, hoist_omega_i: float = 0.0, substeps: int = 4, name: str = "tracking",
                 on_divergence: str = "raise") -> None:
        if crane is None:
            raise TypeError("crane must be a CraneParameters, got NoneType")
        check_crane(crane, "crane")
        self._init_run_bookkeeping(substeps, on_divergence)
        gain = design.gain if isinstance(design, TrackingDesign) else design
        self._gain = servo_gain(gain, "design")
        tracked = tracked_of(self._gain, None, "TrackingController")
        if tracked != "trolley":
            raise ValueError(f"TrackingController integrates the trolley position error (x_e' = r - xi); the gain "
                             f"tracks the {tracked} position (tracked = {tracked!r})")
        self._K = np.asarray(self._gain.K_at(1.0), dtype=float).reshape(5)  # a constant gain
        self.swing_damping = positive_real(swing_damping, "swing_damping", allow_zero=True)
        self._init_hoist(hoist_omega, hoist_zeta, hoist_omega_i, getattr(design, "l_range", None))
        self.crane = crane
        self.name = name
        self._P = eq.pack_parameters(crane)
        self._z = np.zeros(self._n_states)

    def _nominal(self, t: float) -> tuple[float, float, float, float, float, float]:
        """``(ξ*, ξ'*, ξ''*, l*, l*', l*'')`` at ``t``."""
        s, s_dot, s_ddot = unit_profile(self.man, t)
        D, H = float(self.man.distance), float(self.man.hoist)
        return D * s, D * s_dot, D * s_ddot, float(self.x0[self._idx[1]]) + H * s, H * s_dot, H * s_ddot

    def _rates(self, tau: float, z: np.ndarray, meas) -> np.ndarray:
        r, _, a, l_r, l_r_dot, _ = self._nominal(tau)
        g = self._P[eq.P_G]
        dz = np.zeros(self._n_states)
        dz[0] = r - meas[0]
        dz[1] = z[2]
        dz[2] = (a - g * z[1] - 2.0 * l_r_dot * z[2]) / l_r - 2.0 * self.swing_damping * math.sqrt(g / l_r) * z[2]
        if self.hoist_omega_i > 0.0:
            dz[3] = l_r - meas[4]
        return dz

    def nominal_current(self, t: float) -> float:
        """``u*(t)`` [A] (the bench's newtons) from the nominal's swing states; see the class Notes."""
        _, v, a, _, _, l_r_ddot = self._nominal(t)
        P = self._P
        return ((P[eq.P_MJ] - P[eq.P_MP]) * a + P[eq.P_MP] * (P[eq.P_G] - l_r_ddot) * float(self._z[1])
                + self.crane.f_v * v) / P[eq.P_KTJ]

    def _command(self, t: float, meas: tuple[float, ...]) -> np.ndarray:
        xi, gamma, xi_dot, gamma_dot, l, l_dot = meas
        r, v, _, l_r, l_r_dot, l_r_ddot = self._nominal(t)
        z = self._z
        deviation = np.array([xi - r, gamma - z[1], xi_dot - v, gamma_dot - z[2], z[0]])
        I_t = self.nominal_current(t) + float(self._K @ deviation)
        I_h = eq.hoist_current(self._P, self.hoist_omega, self.hoist_zeta, l, l_dot, l_r, l_r_dot, l_r_ddot,
                               self.hoist_omega_i, float(z[3]))
        return np.array([self._P[eq.P_KTJ] * I_t, self._P[eq.P_KTL] * I_h])

    @property
    def states(self) -> dict[str, np.ndarray]:
        """States: ``x_e``, the nominal swing ``gamma_star`` (γ*, γ*') and, with integral action, ``hoist_e_int``."""
        states = {"x_e": self._z[:1].copy(), "gamma_star": self._z[1:3].copy()}
        if self.hoist_omega_i > 0.0:
            states["hoist_e_int"] = self._z[3:4].copy()
        return states


def package_controllers(designs: BenchDesigns | None = None, law: str = "sigma",
                        substeps: int = 4, on_divergence: str = "raise") -> dict[str, PackageController]:
    """The package's methods for the bench.

    ``{"conventional": H∞, "proposed": H∞ + MRAC, "scheduled": K(l) + MRAC with P(l), "tracking": 2-DOF}``;
    "scheduled" only when ``designs`` holds the scheduled design (:func:`design_for_bench`'s default),
    "tracking" (:class:`TrackingController`, the :data:`RECOMMENDED` one) when it holds the tracking
    design.  ``law`` is the proposed method's adaptive law; ``substeps`` and ``on_divergence`` go to
    every controller.

    Examples
    --------
    >>> from crane_control.cranebench_adapter import design_for_bench, package_controllers
    >>> controllers = package_controllers(design_for_bench(scheduled=False))
    >>> list(controllers)  # with the scheduled design also "scheduled"
    ['conventional', 'proposed', 'tracking']
    """
    d = design_for_bench() if designs is None else designs
    common = {"substeps": substeps, "on_divergence": on_divergence}
    out = {
        "conventional": PackageController(d.hinf, d.crane, name="conventional", **common),
        "proposed": PackageController(d.hinf, d.crane, mrac=d.mrac, law=law, name="proposed", **common),
    }
    if d.scheduled_mrac is not None:
        out["scheduled"] = PackageController(d.scheduled_mrac.lpv, d.crane, mrac=d.scheduled_mrac,
                                             name="scheduled", **common)
    if d.tracking is not None:
        out[RECOMMENDED] = TrackingController(d.tracking, d.crane, name=RECOMMENDED, **common)
    return out


def all_controllers(designs: BenchDesigns | None = None, **kwargs: Any) -> dict[str, Controller]:
    """cranebench's five baselines (default tuning) followed by :func:`package_controllers`.

    Examples
    --------
    >>> from crane_control.cranebench_adapter import all_controllers, design_for_bench
    >>> list(all_controllers(design_for_bench(scheduled=False)))
    ['PD', 'LQR', 'ZVD', 'SMC', 'HSMC', 'conventional', 'proposed', 'tracking']
    """
    out: dict[str, Controller] = {k: cls() for k, cls in BASELINES.items()}
    out.update(package_controllers(designs, **kwargs))
    return out
