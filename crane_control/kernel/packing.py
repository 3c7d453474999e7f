"""Packing a closed loop into the flat arrays the compiled kernel reads."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import equations as eq
from ..blocks import METHODS
from ..friction import friction_model
from ..gains import ServoGain, servo_gain
from ..mrac import DEFAULT_PROJ_EPS, DEFAULT_SIGMA_E, _gamma_diag
from ..scenario import Scenario, paper_scenario

__all__ = ["PackedLoop", "pack_loop", "resolve_designs", "LAW_CODES", "N_SCALARS",
           "S_REG", "S_RFINAL", "S_RATE", "S_L0", "S_L1", "S_T0", "S_DUR", "S_OMEGA", "S_ZETA",
           "S_G1", "S_G2", "S_G3", "S_FCV", "S_KTJ", "S_LAWA", "S_LAWB"]

# --- layout of the scalar configuration vector S -----------------------------
S_REG, S_RFINAL, S_RATE, S_L0, S_L1, S_T0, S_DUR, S_OMEGA, S_ZETA = range(9)
S_G1, S_G2, S_G3, S_FCV, S_KTJ, S_LAWA, S_LAWB = range(9, 16)
N_SCALARS = 16

#: Adaptive-law codes of the kernel.
LAW_CODES = {"sigma": 0, "emod": 1, "projection": 2}

_STATE_LABELS_CONV = ["crane_xi", "crane_gamma", "crane_l", "crane_xi_dot", "crane_gamma_dot",
                      "crane_l_dot", "servo_x_e"]
_STATE_LABELS_PROP = (_STATE_LABELS_CONV + [f"refmodel_x_r[{i}]" for i in range(5)]
                      + [f"mrac_W_hat[{i}]" for i in range(3)])
_OUTPUTS_CONV = ["x_p", "xi", "gamma", "l", "xi_dot", "gamma_dot", "l_dot", "I_t", "I_h", "F_n",
                 "F_total", "r", "l_ref", "x_e", "u_rc"]
_OUTPUTS_PROP = _OUTPUTS_CONV + ["u_ad", "W_hat[0]", "W_hat[1]", "W_hat[2]"]


@dataclass(frozen=True)
class PackedLoop:
    """A closed loop packed into flat arrays for the compiled kernel.

    Attributes
    ----------
    Pc, Ph, Pr : ndarray (9,)
        Packed :class:`~crane_control.CraneParameters`
        (:func:`~crane_control.equations.pack_parameters`) of the simulated
        crane, of the hoist servo and of the reference model, as
        :func:`~crane_control.closed_loop` gives them to its blocks.
    K : ndarray (5,)
        H∞ gain in the package's convention, ``u_rc = K x_s``.
    S : ndarray (16,)
        Scalars: friction regularisation, position reference ``r_final``,
        ``rate``, rope profile ``l_start, l_end, t_start, duration``, hoist
        ``omega, zeta``, the diagonal of Γ, ``f_cv``, ``k_tj`` of the MRAC
        design and the law's constants (σ; σ_e; or W_max and ε).
    PB : ndarray (2, 5)
        ``[b0 P[:, 2], b0 P[:, 3]]`` of the adaptive law (zeros for the
        conventional method).
    friction, adaptive, law : int
        Friction code (``equations.FRICTION_*``), 1 for the proposed method
        (MRAC on), adaptive-law code (:data:`LAW_CODES`).
    method, friction_name : str
    state_labels, output_labels : list of str
        Those of ``closed_loop(scenario, method)``.
    """

    Pc: np.ndarray
    Ph: np.ndarray
    Pr: np.ndarray
    K: np.ndarray
    S: np.ndarray
    PB: np.ndarray
    friction: int
    adaptive: int
    law: int
    method: str
    friction_name: str
    state_labels: list
    output_labels: list

    @property
    def nstates(self) -> int:
        return len(self.state_labels)

    @property
    def noutputs(self) -> int:
        return len(self.output_labels)

    @property
    def f_s(self) -> float:
        """Maximum static friction of the simulated crane [N]."""
        return float(self.Pc[eq.P_FS])

    def args(self) -> tuple:
        """The kernel's model tuple ``(Pc, Ph, Pr, K, S, PB, friction, adaptive, law)``."""
        return (self.Pc, self.Ph, self.Pr, self.K, self.S, self.PB, self.friction, self.adaptive, self.law)


def resolve_designs(scenario: Scenario, method: str, hinf, mrac):
    """The designs a run uses: the given ones, else the scenario's (``mrac`` only for "proposed")."""
    if hinf is None or (method == "proposed" and mrac is None):
        d_hinf, d_mrac = scenario.designs()
        hinf = hinf if hinf is not None else d_hinf
        mrac = mrac if mrac is not None else d_mrac
    return hinf, (mrac if method == "proposed" else None)


def _law_constants(S: np.ndarray, law: int, mrac) -> None:
    if law == LAW_CODES["sigma"]:
        S[S_LAWA] = float(mrac.sigma)
    elif law == LAW_CODES["emod"]:
        S[S_LAWA] = float(getattr(mrac, "sigma_e", DEFAULT_SIGMA_E))
    else:
        S[S_LAWA] = float(mrac.W_max)
        S[S_LAWB] = float(getattr(mrac, "proj_eps", DEFAULT_PROJ_EPS))


def pack_loop(scenario: Scenario | None = None, method: str = "proposed", *, hinf=None, mrac=None,
              friction: str | None = None) -> PackedLoop:
    """Pack the closed loop of ``scenario`` into flat float64 arrays.

    Parameters
    ----------
    scenario : Scenario, optional
        Default :func:`~crane_control.paper_scenario`.
    method : {"proposed", "conventional"}
    hinf : HinfDesign or ServoGain, optional
        The H∞ gain (default the scenario's design), read through
        :func:`~crane_control.gains.servo_gain`: a bare array is refused
        because it cannot say which sign convention it follows.
    mrac : MracDesign, optional
        Default the scenario's design (proposed method only).
    friction : {"exact", "karnopp", "smooth", "none"}, optional
        Default the scenario's.

    Returns
    -------
    PackedLoop

    Notes
    -----
    Replicates what :func:`~crane_control.closed_loop` hands to each block:
    the crane gets ``scenario.params``, the hoist servo and the reference
    model the nominal crane; the adaptive law gets ``mrac.params`` (``k_tj``
    of φ1 and ``b0`` of ``P B_s``) and its defaults (Γ, f_cv, σ / σ_e /
    W_max, ε) exactly as :func:`~crane_control.mrac.adaptive_law` reads
    them.  ``tests/test_kernel.py`` pins the fused right-hand side to the
    block closed loop at random states.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {list(METHODS)}")
    scenario = scenario if scenario is not None else paper_scenario()
    friction = friction if friction is not None else scenario.friction
    fm = friction_model(friction, v_band=scenario.v_band, v_smooth=scenario.v_smooth)
    hinf, mrac = resolve_designs(scenario, method, hinf, mrac)
    gain: ServoGain = servo_gain(hinf, "hinf")
    K = np.ascontiguousarray(gain.K.reshape(-1), dtype=float)
    Pc = eq.pack_parameters(scenario.params)
    # controller blocks (hoist servo, reference model) know only the nominal crane, as in closed_loop
    Pn = eq.pack_parameters(scenario.nominal_params)
    S = np.zeros(N_SCALARS)
    S[S_REG] = fm.reg
    pos, rope = scenario.position_reference, scenario.rope
    S[S_RFINAL], S[S_RATE] = pos.r_final, pos.rate
    S[S_L0], S[S_L1], S[S_T0], S[S_DUR] = rope.l_start, rope.l_end, rope.t_start, rope.duration
    S[S_OMEGA], S[S_ZETA] = scenario.hoist_omega, scenario.hoist_zeta
    PB = np.zeros((2, 5))
    law = LAW_CODES.get(scenario.adaptive_law, 0)
    adaptive = 1 if method == "proposed" else 0
    if adaptive:
        Pm = eq.pack_parameters(mrac.params)
        G = np.asarray(mrac.Gamma, dtype=float)
        S[S_G1], S[S_G2], S[S_G3] = np.diag(G).copy() if G.ndim == 2 else _gamma_diag(G)
        S[S_FCV] = float(mrac.f_cv)
        S[S_KTJ] = Pm[eq.P_KTJ]
        _law_constants(S, law, mrac)
        b0 = eq.servo_input_gain(Pm)
        PB = np.ascontiguousarray(b0 * np.asarray(mrac.P, dtype=float)[:, 2:4].T)
    return PackedLoop(
        Pc=Pc, Ph=Pn.copy(), Pr=Pn.copy(), K=K, S=S, PB=PB,
        friction=int(fm.code), adaptive=adaptive, law=law, method=method, friction_name=friction,
        state_labels=list(_STATE_LABELS_PROP if adaptive else _STATE_LABELS_CONV),
        output_labels=list(_OUTPUTS_PROP if adaptive else _OUTPUTS_CONV),
    )
