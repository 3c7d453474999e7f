"""crane_control: robust H∞ and adaptive (MRAC) control of a jib crane with rope hoisting.

A python-control extension that reproduces and extends "Adaptive Control for
Jib Crane System with Rope Hoisting and Uncertain Parameters": the nonlinear
crane with exact stick-slip friction, a robust H∞ state-feedback servo
designed by LMIs over the rope-length polytope (Theorem 1), an MRAC law with
σ-modification and its LMI certificate (Theorem 2), and the paper's
load-transfer simulation.

The top-level namespace holds what a user composes with: the designs and
their certificates, the blocks a loop is interconnected from, the closed
loop and its simulation, the scenario, the results and the figures.  The
building blocks behind them stay in their modules (e.g.
:mod:`crane_control.blocks`, :mod:`crane_control.lmi`), and the robustness
campaigns are the subpackage :mod:`crane_control.campaign`.

``import crane_control`` loads neither cvxpy, Clarabel, numba, dask nor
pandas: each is imported when first needed (a design or certificate solve,
a compiled kernel run, a campaign), and matplotlib when a figure is drawn.
"""

import importlib
from types import ModuleType

from .analysis import (
    bode_vertices,
    frequency_responses,
    frozen_tracking,
    hinf_norms,
    open_loop,
    pole_map,
    servo_closed_loop,
    servo_tracking_loop,
)
from .baselines import (
    ShapedReference,
    coulomb_feedforward,
    lqr_integral_gain,
    zvd_reference,
    zvd_shaper,
)
from .blocks import (
    ScheduledGain,
    adaptive_law,
    hinf_gain,
    hoist_servo,
    reference_generator,
    reference_model,
    scheduled_adaptive_law,
    scheduled_gain,
    scheduled_reference_model,
)
from .certificates import Check, FrozenNorms
from .feedforward import NominalTrajectory, nominal_trajectory, plan_transfer, reference_feedforward, transfer_peaks
from .friction import ExactFrictionWarning, FrictionModel, friction_model
from .gains import ServoGain, servo_gain
from .hinf import (
    HinfCertificate,
    HinfDesign,
    HinfLimits,
    default_weights,
    design_hinf,
    hinf_riccati_infimum,
    polytope_vertices,
)
from .hybrid import HybridSimulationError, StateBounds, simulate_hybrid
from .linear import generalized_plant, servo_matrices, servo_ss, trolley_matrices, trolley_ss
from .lmi import LMIError, LMIInfeasibleError
from .lpv import LpvCertificate, LpvDesign, certify_lpv, design_lpv
from .methods import METHODS
from .metrics import METRIC_NAMES, metrics
from .mrac import (
    ADAPTIVE_LAWS,
    MracCertificate,
    MracDesign,
    PhiBounds,
    adaptive_signal,
    basis_functions,
    design_mrac,
    ideal_weights,
)
from .parameters import CraneParameters
from .plant import jib_crane
from .plotting import figure_data, plot_figure, plot_load_position, plot_rope_length, plot_swing_angle
from .references import PositionReference, RopeProfile, TransferReference
from .response import CraneResponse
from .sampled import VelocityObserver, design_velocity_observer, simulate_sampled
from .sampled_certificate import SampledCertificate, certify_sampled, max_certified_period, sampled_loop_matrix
from .scenario import PolytopeExitWarning, RateBoundWarning, Scenario, paper_scenario
from .scheduled_mrac import ScheduledMracCertificate, ScheduledMracDesign, design_scheduled_mrac
from .simulate import closed_loop, simulate
from .stopping import PulseStopping, design_pulse_stopping

__version__ = "0.1.0"

__all__ = [
    # verification: the one result type of every check
    "Check",
    # parameters and models
    "CraneParameters", "jib_crane", "FrictionModel", "friction_model",
    "trolley_matrices", "servo_matrices", "trolley_ss", "servo_ss", "generalized_plant",
    # H∞ design (Theorem 1) and analysis
    "design_hinf", "HinfDesign", "HinfLimits", "HinfCertificate",
    "default_weights", "hinf_riccati_infimum", "polytope_vertices",
    "servo_closed_loop", "servo_tracking_loop", "open_loop", "frequency_responses", "bode_vertices", "hinf_norms",
    "FrozenNorms", "pole_map", "frozen_tracking",
    "LMIError", "LMIInfeasibleError",
    # gain scheduling in the rope length (rate-bounded, l-dependent Lyapunov function)
    "design_lpv", "LpvDesign", "certify_lpv", "LpvCertificate",
    "design_scheduled_mrac", "ScheduledMracDesign", "ScheduledMracCertificate", "scheduled_reference_model",
    "scheduled_adaptive_law", "simulate_sampled", "design_velocity_observer", "VelocityObserver",
    # precise stopping under stick-slip on encoders (the terminal mode of simulate_sampled)
    "design_pulse_stopping", "PulseStopping",
    # the discrete-time certificate of the sampled (ZOH) servo loop
    "certify_sampled", "SampledCertificate", "max_certified_period", "sampled_loop_matrix",
    # MRAC (eqs. (17)-(28), Theorem 2)
    "design_mrac", "MracDesign", "MracCertificate", "PhiBounds",
    "reference_model", "adaptive_law", "basis_functions", "adaptive_signal", "ideal_weights",
    "ADAPTIVE_LAWS",
    # blocks a loop is interconnected from, the closed loop and its simulation
    "hinf_gain", "scheduled_gain", "ScheduledGain", "hoist_servo", "reference_generator",
    "closed_loop", "METHODS", "ServoGain", "servo_gain",
    "CraneResponse", "StateBounds", "ExactFrictionWarning",
    "PositionReference", "TransferReference", "RopeProfile", "Scenario", "paper_scenario",
    "PolytopeExitWarning", "RateBoundWarning", "simulate", "simulate_hybrid", "HybridSimulationError",
    "metrics", "METRIC_NAMES",
    "plot_rope_length", "plot_load_position", "plot_swing_angle", "figure_data", "plot_figure",
    # standard baselines (LQR servo, ZVD shaping, Coulomb feedforward)
    "lqr_integral_gain", "zvd_shaper", "zvd_reference", "ShapedReference", "coulomb_feedforward",
    # two-degree-of-freedom reference feedforward (model-consistent nominal trajectory)
    "reference_feedforward", "nominal_trajectory", "NominalTrajectory", "plan_transfer", "transfer_peaks",
]

#: Subpackages and modules that ``import crane_control`` does not load (pandas, dask, cranebench), imported
#: on first attribute access, e.g. ``crane_control.campaign.run_campaign`` (PEP 562).
_LAZY_SUBMODULES = ("campaign", "cli", "cranebench_adapter")


def __getattr__(name: str) -> ModuleType:
    if name in _LAZY_SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY_SUBMODULES))
