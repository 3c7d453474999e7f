"""Friction variants of the trolley joint, eq. (4), selected by name."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .equations import (
    FRICTION_EXACT,
    FRICTION_KARNOPP,
    FRICTION_NONE,
    FRICTION_SMOOTH,
    MODE_AUTO,
    MODE_SLIP_NEG,
    MODE_SLIP_POS,
    MODE_STICK,
    mode_from_state,
)

__all__ = [
    "FRICTION_VARIANTS",
    "FrictionModel",
    "friction_model",
    "parse_mode",
    "mode_trace",
    "ExactFrictionWarning",
    "MODE_NAMES",
    "DEFAULT_V_BAND",
    "DEFAULT_V_SMOOTH",
]

#: Default half-width of the Karnopp stick band [m/s].
DEFAULT_V_BAND = 1e-4
#: Default tanh velocity scale of the smooth variant [m/s].
DEFAULT_V_SMOOTH = 1e-3

FRICTION_VARIANTS = {
    "exact": FRICTION_EXACT,
    "karnopp": FRICTION_KARNOPP,
    "smooth": FRICTION_SMOOTH,
    "none": FRICTION_NONE,
}

class ExactFrictionWarning(UserWarning):
    """An exact-friction crane is integrated without the event-driven simulator.

    With ``crane_mode`` None/"auto" the block infers the stick/slip mode from
    the state at every call; a general-purpose integrator such as
    ``ct.input_output_response`` then grinds through the discontinuity of
    eq. (4) with tiny steps (minutes for a closed loop) and never truly
    sticks.  :func:`crane_control.simulate_hybrid` (or
    :func:`crane_control.simulate`) integrates the law mode by mode with
    events; ``"karnopp"`` and ``"smooth"`` friction suit
    ``ct.input_output_response``.

    Examples
    --------
    Evaluating an exact-friction crane outside the event-driven simulator warns once:

    >>> import warnings
    >>> import crane_control as cc
    >>> crane = cc.jib_crane(friction="exact")
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     dx = crane.dynamics(0.0, [0.0, 0.0, 0.4, 0.0, 0.0, 0.0], [0.0, -1.0])
    >>> [w.category.__name__ for w in caught]
    ['ExactFrictionWarning']
    """


MODE_NAMES = {MODE_STICK: "stick", MODE_SLIP_POS: "slip+", MODE_SLIP_NEG: "slip-", MODE_AUTO: "auto"}
_MODE_BY_NAME = {v: k for k, v in MODE_NAMES.items()}


@dataclass(frozen=True)
class FrictionModel:
    """A friction variant and its regularisation.

    Attributes
    ----------
    name : str
        ``"exact"``, ``"karnopp"``, ``"smooth"`` or ``"none"``.
    code : int
        Integer code read by the compiled equations.
    reg : float
        Velocity scale [m/s]: stick band half-width (karnopp), tanh width
        (smooth); unused otherwise.

    Notes
    -----
    ``"exact"`` is the hybrid law of eq. (4) and needs the event-driven
    simulator (:func:`crane_control.simulate_hybrid`) for true sticking;
    outside it the block infers its mode from the state (``MODE_AUTO``),
    which sticks only at an exactly zero velocity.  ``"karnopp"`` holds the
    friction at ``sat(F_total, f_s)`` inside ``|xi'| < v_band`` and runs in
    ``ct.input_output_response``; ``"smooth"`` is
    ``f_c tanh(xi'/v_smooth) + f_v xi'`` and never truly sticks.

    Examples
    --------
    >>> import crane_control as cc
    >>> fm = cc.friction_model("karnopp", v_band=1e-3)
    >>> fm.name, fm.reg, fm.hybrid
    ('karnopp', 0.001, False)
    >>> cc.friction_model("exact").hybrid
    True
    """

    name: str
    code: int
    reg: float

    @property
    def hybrid(self) -> bool:
        """True when the variant needs the event-driven simulator."""
        return self.code == FRICTION_EXACT


def friction_model(friction: str, v_band: float = DEFAULT_V_BAND, v_smooth: float = DEFAULT_V_SMOOTH) -> FrictionModel:
    """Return the :class:`FrictionModel` named ``friction``.

    Raises
    ------
    ValueError
        For an unknown name or a non-positive regularisation.

    Examples
    --------
    >>> import crane_control as cc
    >>> cc.friction_model("smooth").reg
    0.001
    >>> cc.friction_model("coulomb")
    Traceback (most recent call last):
        ...
    ValueError: unknown friction 'coulomb'; valid: ['exact', 'karnopp', 'smooth', 'none']
    """
    if not isinstance(friction, str) or friction not in FRICTION_VARIANTS:
        raise ValueError(f"unknown friction {friction!r}; valid: {list(FRICTION_VARIANTS)}")
    code = FRICTION_VARIANTS[friction]
    reg = v_band if friction == "karnopp" else v_smooth if friction == "smooth" else 1.0
    reg = float(reg)
    if not reg > 0.0 or reg == float("inf"):
        raise ValueError(f"the velocity scale of friction {friction!r} must be finite and > 0, got {reg!r}")
    return FrictionModel(friction, code, reg)


def parse_mode(mode) -> int:
    """Return the integer friction mode for ``mode``.

    Accepts ``None`` or ``"auto"`` (infer from the state), ``"stick"``,
    ``"slip+"``, ``"slip-"`` or the integer codes 0, 1, -1, 2.

    Examples
    --------
    >>> from crane_control.friction import MODE_NAMES, parse_mode
    >>> parse_mode("slip+"), parse_mode(None)
    (1, 2)
    >>> MODE_NAMES[parse_mode(0)]
    'stick'
    """
    if mode is None:
        return MODE_AUTO
    if isinstance(mode, str):
        if mode in _MODE_BY_NAME:
            return _MODE_BY_NAME[mode]
    elif not isinstance(mode, bool):
        try:
            code = int(mode)
        except (TypeError, ValueError):
            code = None
        if code is not None and code == mode and code in MODE_NAMES:
            return code
    raise ValueError(
        f"unknown friction mode {mode!r}; valid: None, {list(_MODE_BY_NAME)} or {sorted(MODE_NAMES)}"
    )


def mode_trace(f_s: float, xi_dot, F_total, band: float = 0.0) -> np.ndarray:
    """Friction mode along a trajectory of a regularised friction law.

    Parameters
    ----------
    f_s : float
        Maximum static friction [N].
    xi_dot, F_total : array_like
        Trolley velocity [m/s] and the joint force ``F_total`` [N] at each
        output time.
    band : float
        Velocities with ``|xi_dot| < band`` count as rest (the Karnopp stick
        band); 0 for the smooth and frictionless variants.

    Returns
    -------
    ndarray of float
        0 (stick), +1 (slip+) or -1 (slip-) at each time, decided by
        :func:`crane_control.equations.mode_from_state`, the one stick/slip
        decision of the package: slip along a non-zero velocity, and at rest
        stick while ``|F_total| <= f_s``.

    Examples
    --------
    At rest the trolley sticks while ``|F_total| <= f_s`` (2.3 N for the default crane):

    >>> import crane_control as cc
    >>> from crane_control.friction import mode_trace
    >>> f_s = cc.CraneParameters().f_s
    >>> mode_trace(f_s, [0.0, 0.0, 0.1, -0.2], [1.0, 3.0, 0.0, 0.0]).tolist()
    [0.0, 1.0, 1.0, -1.0]
    """
    v = np.asarray(xi_dot, dtype=float).reshape(-1)
    F = np.asarray(F_total, dtype=float).reshape(-1)
    if v.shape != F.shape:
        raise ValueError(f"xi_dot and F_total must have the same length, got {v.size} and {F.size}")
    rest = np.abs(v) < band
    return np.array([float(mode_from_state(f_s, 0.0 if r else vi, Fi)) for vi, Fi, r in zip(v, F, rest, strict=True)])
