"""The paper's load-transfer scenario (section 4) with every choice in one place."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from ._validation import crane_parameters
from .equations import ADAPTIVE_LAWS
from .friction import DEFAULT_V_BAND, DEFAULT_V_SMOOTH, FRICTION_VARIANTS
from .linear import POLYTOPES, check_l_range
from .parameters import CraneParameters
from .references import PositionReference, RopeProfile, TransferReference

#: ``solve_ivp`` methods a scenario may name; the fast engine runs ``"DOP853"`` and ``"RK45"``.
SOLVER_METHODS = ("DOP853", "RK45", "RK23", "Radau", "BDF", "LSODA")

#: The position references a scenario may track (both engines evaluate them).
POSITION_REFERENCES = (PositionReference, TransferReference)

#: What a simulation may do when the rope leaves the design range.
EXIT_POLICIES = ("warn", "raise", "ignore")

__all__ = ["Scenario", "paper_scenario", "PolytopeExitWarning", "RateBoundWarning", "EXIT_POLICIES",
           "POSITION_REFERENCES",
           "SOLVER_METHODS"]


class PolytopeExitWarning(UserWarning):
    """The rope length left the polytope the controller was designed for.

    Examples
    --------
    A heavier load than designed for, on a slow hoist servo, sags the rope
    beyond the polytope:

    >>> import warnings
    >>> import crane_control as cc
    >>> heavy, designed_for = cc.CraneParameters(m_p=1.0), cc.CraneParameters()
    >>> sagging = cc.Scenario(heavy, designed_for, hoist_omega=2.0, horizon=3.0, n_points=301)
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     resp = cc.simulate(sagging, "conventional")
    >>> [w.category.__name__ for w in caught]
    ['PolytopeExitWarning']
    >>> print(f"l_max = {resp.l_bounds[1]:.2f} m")
    l_max = 1.07 m
    >>> cc.simulate(sagging, "conventional", on_polytope_exit="raise")
    Traceback (most recent call last):
        ...
    ValueError: the rope length left the design polytope: l in [0.6, 1.067] m, l_range = [0.1, 0.7] m; ...
    """


class RateBoundWarning(PolytopeExitWarning):
    """The hoisting rate ``|l̇|`` exceeded the rate bound a scheduled design is certified for.

    A subclass of :class:`PolytopeExitWarning`: both say that the run left
    what the controller's certificate covers, and both follow the
    scenario's ``on_polytope_exit`` policy.

    Examples
    --------
    Hoisting in 0.5 s is faster than the scheduled gain's certified rate:

    >>> import warnings
    >>> import crane_control as cc
    >>> fast_hoist = cc.paper_scenario(rope=cc.RopeProfile(duration=0.5), horizon=1.0, n_points=101)
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     resp = cc.simulate(fast_hoist, "scheduled_hinf")
    >>> [w.category.__name__ for w in caught]
    ['RateBoundWarning']
    >>> issubclass(cc.RateBoundWarning, cc.PolytopeExitWarning)
    True
    """


def _describe_reference(reference: PositionReference | TransferReference) -> dict[str, Any]:
    # eq. (29) keeps the fields it always had; another kind names itself, as its fields are not eq. (29)'s
    fields = dataclasses.asdict(reference)
    return fields if isinstance(reference, PositionReference) else {"kind": type(reference).__name__, **fields}


def _frozen(mapping: Mapping[str, Any] | None) -> Mapping[str, Any]:
    return MappingProxyType(dict(mapping or {}))


@dataclass(frozen=True)
class Scenario:
    """A load-transfer scenario: crane, references, designs' options, simulation settings.

    Attributes
    ----------
    crane : CraneParameters
        The simulated crane (Table 1 defaults; friction of section 4).
    design_crane : CraneParameters or None
        The crane the controllers are designed for (None: ``crane``).  The
        gains never depend on friction ("unknown in controller design",
        section 4); only the default projection bound W_max is sized from
        the design crane's friction.
    horizon : float
        Simulated time [s] (10 s, as the paper's figures).
    position_reference : PositionReference or TransferReference
        ``y_ref = 0.6 (1 - exp(-8.33 t^3))`` m, eq. (29), by default; a
        :class:`~crane_control.TransferReference` (e.g. from
        :func:`~crane_control.feedforward.plan_transfer`) is a smooth
        rest-to-rest transfer that both engines evaluate.
    rope : RopeProfile
        Rope-length profile (the paper does not print Fig. 2's data): a
        cycloidal hoist from 0.6 m to 0.2 m over the first 2 s, i.e. during
        the transfer and its settling, inside the polytope.
    l_range : (float, float)
        Design polytope of the rope length [m]: [0.1, 0.7] (section 4).
    polytope : {"affine", "tangent", "paper"}
        ``"affine"`` (default) and ``"tangent"`` make the vertex proof sound
        for every l in ``l_range``; ``"paper"`` uses the paper's two vertices.
    hinf_options : mapping
        Extra keyword arguments of :func:`~crane_control.design_hinf`
        (weights, limits, solver); empty means its documented defaults.
        Names are checked at construction against
        :data:`~crane_control.methods.HINF_OPTIONS`.
    mrac_options : mapping
        Extra keyword arguments of :func:`~crane_control.design_mrac`
        (Gamma, sigma, f_cv); empty means its documented defaults.
        Names are checked at construction against
        :data:`~crane_control.methods.MRAC_OPTIONS`.
    adaptive_law : {"sigma", "emod", "projection"}
        Adaptive-law variant (the paper's σ-modification by default).
    hoist_omega, hoist_zeta : float
        Hoist servo PD tuning (see :func:`~crane_control.hoist_servo`).
    hoist_omega_i : float
        The hoist servo's integral action, its third pole [rad/s]: 0 (the
        default, the paper scenario's) is the PD servo, which leaves a
        rope-length offset when the load is not the nominal one; > 0 removes
        it (see :func:`~crane_control.hoist_servo`).
    friction : {"exact", "karnopp", "smooth", "none"}
        Friction law of the simulated plant (exact stick-slip by default).
    v_band, v_smooth : float
        Regularisation of the karnopp and smooth variants [m/s].
    n_points : int
        Output samples over the horizon (2001: 5 ms spacing).
    method : str
        ``solve_ivp`` method (DOP853: an 8th-order method suits the tight
        tolerances the stick-slip events need).
    rtol, atol : float
        Integration tolerances (1e-8, 1e-10; the self-convergence test
        reports what they buy).
    max_step : float
        Largest integration step [s] (0.02 s, so no breakaway event can hide
        inside one step).
    on_polytope_exit : {"warn", "raise", "ignore"}
        What a simulation does when the rope leaves ``l_range``.

    Examples
    --------
    >>> import crane_control as cc
    >>> scenario = cc.Scenario(horizon=2.0, n_points=201, friction="smooth")
    >>> scenario.timepts[:3]
    array([0.  , 0.01, 0.02])
    >>> scenario.r_final, scenario.l_range
    (0.6, (0.1, 0.7))
    >>> scenario.replace(friction="exact").friction
    'exact'
    >>> cc.Scenario(friction="coulomb")
    Traceback (most recent call last):
        ...
    ValueError: Scenario.friction = 'coulomb'; valid: ['exact', 'karnopp', 'smooth', 'none']

    The designs are computed once per crane, polytope and options:

    >>> hinf, mrac = scenario.designs()
    >>> type(hinf).__name__, type(mrac).__name__
    ('HinfDesign', 'MracDesign')
    >>> scenario.replace(horizon=10.0).designs()[0] is hinf
    True
    """

    crane: CraneParameters = field(default_factory=CraneParameters)
    design_crane: CraneParameters | None = None
    horizon: float = 10.0
    position_reference: PositionReference | TransferReference = field(default_factory=PositionReference)
    rope: RopeProfile = field(default_factory=RopeProfile)
    l_range: tuple[float, float] = (0.1, 0.7)
    polytope: str = "affine"
    hinf_options: Mapping[str, Any] = field(default_factory=dict)
    mrac_options: Mapping[str, Any] = field(default_factory=dict)
    adaptive_law: str = "sigma"
    hoist_omega: float = 20.0
    hoist_zeta: float = 1.0
    hoist_omega_i: float = 0.0
    friction: str = "exact"
    v_band: float = DEFAULT_V_BAND
    v_smooth: float = DEFAULT_V_SMOOTH
    n_points: int = 2001
    method: str = "DOP853"
    rtol: float = 1e-8
    atol: float = 1e-10
    max_step: float = 0.02
    on_polytope_exit: str = "warn"

    def __post_init__(self) -> None:
        for name in ("hinf_options", "mrac_options"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, Mapping):
                raise TypeError(f"Scenario.{name} must be a mapping of keyword arguments, got {value!r}")
            object.__setattr__(self, name, _frozen(value))
        object.__setattr__(self, "l_range", check_l_range(self.l_range, "Scenario.l_range"))
        if not isinstance(self.position_reference, POSITION_REFERENCES):
            raise TypeError(f"Scenario.position_reference must be a PositionReference or TransferReference, got "
                            f"{self.position_reference!r}")
        if not isinstance(self.rope, RopeProfile):
            raise TypeError(f"Scenario.rope must be a RopeProfile, got {self.rope!r}")
        if self.design_crane is not None:
            crane_parameters(self.design_crane, "Scenario.design_crane")
        for name, valid in (("method", SOLVER_METHODS), ("polytope", POLYTOPES), ("friction", FRICTION_VARIANTS),
                            ("adaptive_law", ADAPTIVE_LAWS), ("on_polytope_exit", EXIT_POLICIES)):
            value = getattr(self, name)
            if not isinstance(value, str) or value not in valid:
                raise ValueError(f"Scenario.{name} = {value!r}; valid: {list(valid)}")
        # the design layer knows its functions' keywords; imported here, when a scenario is first made
        from .methods import check_design_options

        check_design_options(self.hinf_options, self.mrac_options)
        if self.crane is None:
            raise TypeError("Scenario.crane must be a CraneParameters, got NoneType")
        crane_parameters(self.crane, "Scenario.crane")
        lo, hi = self.l_range
        rlo, rhi = self.rope.bounds
        if rlo < lo or rhi > hi:
            raise ValueError(
                f"the rope profile spans [{rlo:g}, {rhi:g}] m, outside the design polytope "
                f"l_range = [{lo:g}, {hi:g}] m"
            )
        for name in ("horizon", "hoist_omega", "hoist_zeta", "v_band", "v_smooth", "rtol", "atol", "max_step"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"Scenario.{name} = {v!r} must be a finite number > 0")
        v = self.hoist_omega_i
        if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ValueError(f"Scenario.hoist_omega_i = {v!r} must be a finite number >= 0 (0: no integral action)")
        if isinstance(self.n_points, bool) or not (isinstance(self.n_points, int) and self.n_points >= 2):
            raise ValueError(f"Scenario.n_points = {self.n_points!r} must be an integer >= 2")

    # -- convenience ----------------------------------------------------------
    def replace(self, **changes: Any) -> Scenario:
        """A validated copy with some fields changed (unknown names are refused)."""
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise KeyError(f"unknown Scenario field(s) {unknown}; valid: {sorted(names)}")
        return dataclasses.replace(self, **changes)

    @property
    def timepts(self) -> np.ndarray:
        """Output time grid over the horizon."""
        return np.linspace(0.0, self.horizon, self.n_points)

    @property
    def r_final(self) -> float:
        """Final target position of the load [m]."""
        return self.position_reference.r_final

    @property
    def nominal_crane(self) -> CraneParameters:
        """The crane the controllers are designed for."""
        return self.design_crane if self.design_crane is not None else self.crane

    def designs(self):
        """The H∞ and MRAC designs of this scenario, ``(HinfDesign, MracDesign)``.

        Designed once per distinct (crane, polytope, options) and kept in a
        small least-recently-used cache (:func:`crane_control.methods.scenario_designs`).
        The gains K, P, Γ, σ do not depend on friction; only the default
        projection bound ``W_max`` of :func:`~crane_control.design_mrac` is
        sized from the nominal crane's friction (set ``design_crane`` to
        keep the simulated friction out of the design).
        """
        from .methods import scenario_designs  # the design layer, imported when a design is first asked for

        return scenario_designs(self)

    def describe(self) -> dict[str, Any]:
        """The scenario's choices as plain data (for JSON reports)."""
        return {
            "crane": self.crane.as_dict(),
            "design_crane": None if self.design_crane is None else self.design_crane.as_dict(),
            "horizon": self.horizon,
            "position_reference": _describe_reference(self.position_reference),
            "rope": dataclasses.asdict(self.rope),
            "l_range": list(self.l_range),
            "polytope": self.polytope,
            "hinf_options": {k: repr(v) for k, v in self.hinf_options.items()},
            "mrac_options": {k: repr(v) for k, v in self.mrac_options.items()},
            "adaptive_law": self.adaptive_law,
            # omega_i only when set, so that a description (a campaign's fingerprint) made before it existed holds
            "hoist": {"omega": self.hoist_omega, "zeta": self.hoist_zeta,
                      **({"omega_i": self.hoist_omega_i} if self.hoist_omega_i else {})},
            "friction": self.friction,
            "v_band": self.v_band,
            "v_smooth": self.v_smooth,
            "solver": {"method": self.method, "rtol": self.rtol, "atol": self.atol,
                       "max_step": self.max_step, "n_points": self.n_points},
        }


def paper_scenario(**changes: Any) -> Scenario:
    """The load-transfer scenario of the paper's section 4, with the package's documented choices.

    Parameters
    ----------
    **changes
        Fields of :class:`Scenario` to override.

    Notes
    -----
    From the paper: horizon 10 s, ``xi(0) = 0``, load at rest, ``r = 0.6`` m,
    ``y_ref`` of eq. (29), ``l in [0.1, 0.7]`` m, ``f_s = 2.3`` N,
    ``f_c = 2.2`` N, ``f_v = 6.2`` N s/m, ``f_cv = 1e4``.  Chosen here
    because the paper does not print them: Table 1 values
    (:class:`CraneParameters`), the rope profile, the H∞ weights and limits,
    the adaptive gains, the hoist servo and the solver settings; each is
    documented on :class:`Scenario` and the design functions.

    Examples
    --------
    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario()
    >>> scenario.horizon, scenario.friction, scenario.r_final
    (10.0, 'exact', 0.6)
    >>> short = cc.paper_scenario(horizon=1.0, n_points=101)
    >>> resp = cc.simulate(short, "conventional")
    >>> print(resp.time[-1], resp.outputs.shape)
    1.0 (15, 101)
    """
    return Scenario(**changes) if changes else Scenario()
