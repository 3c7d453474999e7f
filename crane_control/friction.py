"""Friction variants of the trolley joint, eq. (4), selected by name."""

from __future__ import annotations

from dataclasses import dataclass

from .equations import (
    FRICTION_EXACT,
    FRICTION_KARNOPP,
    FRICTION_NONE,
    FRICTION_SMOOTH,
    MODE_AUTO,
    MODE_SLIP_NEG,
    MODE_SLIP_POS,
    MODE_STICK,
)

__all__ = [
    "FRICTION_VARIANTS",
    "FrictionModel",
    "friction_model",
    "parse_mode",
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
