"""Frozen-rope-length linear models: trolley (9), servo (10), generalized plant (12)."""

from __future__ import annotations

import math

import control as ct
import numpy as np

from .parameters import CraneParameters

__all__ = [
    "trolley_matrices",
    "servo_matrices",
    "trolley_ss",
    "servo_ss",
    "generalized_plant",
    "check_rope_length",
    "TROLLEY_STATES",
    "SERVO_STATES",
]

TROLLEY_STATES = ("xi", "gamma", "xi_dot", "gamma_dot")
SERVO_STATES = ("xi", "gamma", "xi_dot", "gamma_dot", "x_e")


def check_rope_length(l: float, where: str = "l") -> float:
    """Return ``float(l)`` or raise ``ValueError`` when it is not finite and > 0."""
    try:
        value = float(l)
    except (TypeError, ValueError):
        raise TypeError(f"{where} must be a real number, got {l!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{where} = {l!r} m is invalid: the rope length must be finite and > 0")
    return value


def _params(params: CraneParameters | None) -> CraneParameters:
    if params is None:
        return CraneParameters()
    if not isinstance(params, CraneParameters):
        raise TypeError(f"params must be a CraneParameters, got {type(params).__name__}")
    return params


def trolley_matrices(
    params: CraneParameters | None, l: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Frozen-l trolley model ``(A_p, B_p, B_f, C_p)``, eq. (9).

    Parameters
    ----------
    params : CraneParameters or None
        Crane parameters (defaults when None).
    l : float
        Rope length [m], > 0.

    Returns
    -------
    A_p : (4, 4) ndarray
    B_p : (4, 1) ndarray
        Input matrix of the trolley current ``I_t`` [A].
    B_f : (4, 1) ndarray
        Input matrix of the friction force ``F_n`` [N] (entering as
        ``-B_f F_n``).
    C_p : (1, 4) ndarray
        Load position ``x_p ~ xi - l gamma``.

    Notes
    -----
    State ``x = [xi, gamma, xi', gamma']``.  Eq. (8) with
    ``E_m = [[m_j, -m_p l], [-m_p, m_p l]]`` gives
    ``E_m^{-1} F_m``, ``E_m^{-1} G_m`` and, corrected (``docs/errata.md``),
    ``B_f = [0; E_m^{-1} H_m] = B_p / k_tj``: the friction is matched.
    """
    p = _params(params)
    l = check_rope_length(l)
    dm = p.m_j - p.m_p
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2, 1] = -p.m_p * p.g / dm
    A[3, 1] = -p.m_j * p.g / (dm * l)
    B = (p.k_tj / dm) * np.array([[0.0], [0.0], [1.0], [1.0 / l]])
    B_f = B / p.k_tj
    C = np.array([[1.0, -l, 0.0, 0.0]])
    return A, B, B_f, C


def servo_matrices(
    params: CraneParameters | None, l: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Servo-augmented model ``(A_s, B_s, B_ef, C_s)``, eq. (10).

    State ``x_s = [xi, gamma, xi', gamma', x_e]`` with ``x_e' = r - C_p x``.

    Notes
    -----
    ``A_s = [[A_p, 0], [-C_p, 0]]``, ``B_s = [B_p; 0]``, ``B_ef = [B_f; 0]``,
    ``C_s = [C_p, 0]``.
    """
    A, B, B_f, C = trolley_matrices(params, l)
    A_s = np.zeros((5, 5))
    A_s[:4, :4] = A
    A_s[4, :4] = -C[0]
    B_s = np.vstack([B, [[0.0]]])
    B_ef = np.vstack([B_f, [[0.0]]])
    C_s = np.hstack([C, [[0.0]]])
    return A_s, B_s, B_ef, C_s


def trolley_ss(params: CraneParameters | None = None, l: float = 0.4, name: str | None = None) -> ct.StateSpace:
    """Frozen-l trolley model (9) as ``ct.StateSpace``.

    Inputs ``I_t``, ``F_n`` (friction, entering with a minus sign); output
    ``x_p``; states ``xi, gamma, xi_dot, gamma_dot``.
    """
    A, B, B_f, C = trolley_matrices(params, l)
    return ct.ss(
        A, np.hstack([B, -B_f]), C, np.zeros((1, 2)),
        inputs=["I_t", "F_n"], outputs=["x_p"], states=list(TROLLEY_STATES),
        name=name or f"trolley_l{float(l):g}".replace(".", "p"),
    )


def servo_ss(params: CraneParameters | None = None, l: float = 0.4, name: str | None = None) -> ct.StateSpace:
    """Servo-augmented model (10) as ``ct.StateSpace``.

    Inputs ``u_rc`` (trolley current), ``w`` (= -F_n) and ``r``; outputs
    ``y`` (load position) and the five servo states ``x_s[0..4]``.
    """
    A_s, B_s, B_ef, C_s = servo_matrices(params, l)
    e5 = np.zeros((5, 1))
    e5[4, 0] = 1.0
    C = np.vstack([C_s, np.eye(5)])
    return ct.ss(
        A_s, np.hstack([B_s, B_ef, e5]), C, np.zeros((6, 3)),
        inputs=["u_rc", "w", "r"], outputs=["y"] + [f"x_s[{i}]" for i in range(5)],
        states=list(SERVO_STATES), name=name or f"servo_l{float(l):g}".replace(".", "p"),
    )


def generalized_plant(
    params: CraneParameters | None,
    l: float,
    Cz: np.ndarray,
    Dz: np.ndarray,
    name: str | None = None,
) -> ct.StateSpace:
    """Generalized plant (12) as ``ct.StateSpace``.

    Inputs ``w`` (disturbance, ``-F_n``) and ``u_rc``; outputs ``z[0..nz-1]``
    (``C_z x_s + D_z u_rc``) and the measured state ``x_s[0..4]``.
    """
    A_s, B_s, B_ef, _ = servo_matrices(params, l)
    Cz = np.atleast_2d(np.asarray(Cz, dtype=float))
    Dz = np.asarray(Dz, dtype=float).reshape(-1, 1)
    if Cz.shape[1] != 5 or Dz.shape[0] != Cz.shape[0]:
        raise ValueError(
            f"Cz must be (nz, 5) and Dz (nz, 1); got Cz {Cz.shape} and Dz {Dz.shape}"
        )
    nz = Cz.shape[0]
    C = np.vstack([Cz, np.eye(5)])
    D = np.vstack([np.hstack([np.zeros((nz, 1)), Dz]), np.zeros((5, 2))])
    return ct.ss(
        A_s, np.hstack([B_ef, B_s]), C, D,
        inputs=["w", "u_rc"], outputs=[f"z[{i}]" for i in range(nz)] + [f"x_s[{i}]" for i in range(5)],
        states=list(SERVO_STATES), name=name or f"generalized_plant_l{float(l):g}".replace(".", "p"),
    )
