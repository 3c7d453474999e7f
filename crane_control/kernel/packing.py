"""Packing a closed loop into the flat arrays the compiled kernel reads."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .. import equations as eq
from .._validation import gamma_diagonal
from ..blocks import BasisMatrix, ScheduledGain
from ..feedforward import (
    DEFAULT_NOMINAL_V_BAND,
    FEEDFORWARD_STATES,
    check_feedforward,
    default_filter_bandwidth,
    nominal_settings,
    resolve_feedforward,
)
from ..friction import friction_model
from ..gains import ServoGain
from ..linear import tracked_swing_weight
from ..methods import FEEDFORWARD_OUTPUTS, check_method, closed_loop_outputs, method_setup, shaped_impulses
from ..mrac import DEFAULT_PROJ_EPS, DEFAULT_SIGMA_E
from ..references import TransferReference
from ..scenario import Scenario, paper_scenario
from ..scheduled_mrac import ScheduledMracDesign

__all__ = ["PackedLoop", "pack_loop", "pack_tracking_weights", "LAW_CODES", "N_SCALARS",
           "S_REG", "S_RFINAL", "S_RATE", "S_L0", "S_L1", "S_T0", "S_DUR", "S_OMEGA", "S_ZETA",
           "S_G1", "S_G2", "S_G3", "S_FCV", "S_KTJ", "S_LAWA", "S_LAWB", "S_FFIC", "S_FFBAND",
           "S_LMIN", "S_LMAX", "S_E0", "S_SIGZ", "S_B0", "S_IHOLD", "S_TRACKW", "S_REFKIND", "S_RDUR", "S_RT0",
           "S_OMEGAI", "REF_EQ29", "REF_TRANSFER", "LAW_SCHEDULED", "pack_held_plant", "pack_schedule",
           "pack_position_reference", "HOIST_STATE", "S_NOMW", "S_NOMFC", "S_NOMFV", "S_NOMVB", "S_NOMEXACT",
           "FF_COULOMB", "FF_TWO_DOF"]

# --- layout of the scalar configuration vector S -----------------------------
S_REG, S_RFINAL, S_RATE, S_L0, S_L1, S_T0, S_DUR, S_OMEGA, S_ZETA = range(9)
S_G1, S_G2, S_G3, S_FCV, S_KTJ, S_LAWA, S_LAWB = range(9, 16)
# feedforward current f_c/k_tj and band; the scheduled gain's range (held at its ends)
S_FFIC, S_FFBAND, S_LMIN, S_LMAX = range(16, 20)
# the scheduled MRAC's dead zone e_0, its leakage sigma_z inside, and b0 of B_s(l) = b0 [0, 0, 1, 1/l, 0]^T
S_E0, S_SIGZ, S_B0 = range(20, 23)
# a current added to the loop's I_t: the held output of a sampled controller (pack_held_plant), else 0
S_IHOLD = 23
# the weight of l gamma in the servo integrator's position xi - w l gamma: 1 the load (eq. (10)), 0 the trolley
S_TRACKW = 24
# the position reference's kind (REF_*) and, for a transfer, its duration and start (its distance in S_RFINAL)
S_REFKIND, S_RDUR, S_RT0 = range(25, 28)
# the hoist servo's integral pole omega_i (0: the PD servo; > 0: its state e_int is the loop's last)
S_OMEGAI = 28
# the 2-DOF nominal (feedforward == FF_TWO_DOF): prefilter bandwidth, nominal friction f_c, f_v and velocity band,
# and 1 when the nominal load follows a TransferReference exactly (0: the prefiltered reference)
S_NOMW, S_NOMFC, S_NOMFV, S_NOMVB, S_NOMEXACT = range(29, 34)
N_SCALARS = 34

#: ``PackedLoop.feedforward`` of the static Coulomb feedforward (method ``"coulomb_ff"``).
FF_COULOMB = 1
#: ``PackedLoop.feedforward`` of the two-degree-of-freedom reference feedforward (``feedforward=`` of simulate).
FF_TWO_DOF = 2

#: Kernel code of the position reference eq. (29), ``r (1 - exp(-a t³))`` (``S_RFINAL``, ``S_RATE``).
REF_EQ29 = 0
#: Kernel code of a :class:`~crane_control.TransferReference` (``S_RFINAL`` the distance, ``S_RDUR``, ``S_RT0``).
REF_TRANSFER = 1

#: Adaptive-law codes of the kernel (``scenario.adaptive_law`` of the constant-gain MRAC).
LAW_CODES = {"sigma": 0, "emod": 1, "projection": 2}
#: Kernel law code of the scheduled MRAC (method ``"scheduled"``): the dead-zone law with ``P(l) = X(l)⁻¹``.
LAW_SCHEDULED = 3

_STATE_LABELS_CONV = ["crane_xi", "crane_gamma", "crane_l", "crane_xi_dot", "crane_gamma_dot",
                      "crane_l_dot", "servo_x_e"]
# the hoist servo's integral state, when it has one (Scenario.hoist_omega_i > 0): the loop's last
HOIST_STATE = "hoist_e_int"
# the nominal block of the 2-DOF feedforward (feedforward.FEEDFORWARD_STATES), after the servo integrator
_NOMINAL_STATE_LABELS = [f"nominal_{name}" for name in FEEDFORWARD_STATES]
_STATE_LABELS_PROP = (_STATE_LABELS_CONV + [f"refmodel_x_r[{i}]" for i in range(5)]
                      + [f"mrac_W_hat[{i}]" for i in range(3)])



def pack_tracking_weights(P: BasisMatrix, b0: float) -> tuple[np.ndarray, np.ndarray]:
    """``(PBC, PBP)``: the adaptive law's ``P(l) B_s(l)`` as Laurent coefficients in ``l``.

    With ``P(l) = Σ_k l^{p_k} P_k`` and ``B_s(l) = b0 [0, 0, 1, 1/l, 0]ᵀ``
    (eq. (9)), ``s = e_tᵀ P(l) B_s(l) = Σ_k l^{p_k} (e_t·PBC[k, 0] +
    e_t·PBC[k, 1] / l)`` with ``PBC[k] = [b0 P_k[:, 2], b0 P_k[:, 3]]`` and
    ``PBP[k] = p_k``.  A constant ``P`` is the single power 0, where this is
    :func:`~crane_control.equations.tracking_signal` of ``PBC[0]``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.kernel.packing import pack_tracking_weights
    >>> P = cc.blocks.BasisMatrix((-1, 0, 1), np.stack([np.eye(5)] * 3))  # P(l) = (1/l + 1 + l) I
    >>> PBC, PBP = pack_tracking_weights(P, 2.0)
    >>> PBC.shape, PBP
    ((3, 2, 5), array([-1.,  0.,  1.]))
    >>> PBC[0]  # [b0 P_k[:, 2], b0 P_k[:, 3]]
    array([[0., 0., 2., 0., 0.],
           [0., 0., 0., 2., 0.]])
    """
    C = P.coeffs
    if C.shape[1:] != (5, 5):
        raise ValueError(f"P(l) must be 5x5, got {C.shape[1:]}")
    PBC = np.ascontiguousarray(b0 * np.transpose(C[:, :, 2:4], (0, 2, 1)))
    return PBC, np.array(P.powers, dtype=float)


@dataclass(frozen=True)
class PackedLoop:
    """A closed loop packed into flat arrays for the compiled kernel.

    Attributes
    ----------
    Pc, Ph, Pr : ndarray (13,)
        Packed :class:`~crane_control.CraneParameters`
        (:func:`~crane_control.equations.pack_parameters`) of the simulated
        crane, of the hoist servo and of the reference model, as
        :func:`~crane_control.closed_loop` gives them to its blocks.
    K : ndarray (5,)
        H∞ gain in the package's convention, ``u_rc = K x_s``.
    S : ndarray (N_SCALARS,)
        Scalars: friction regularisation, position reference ``r_final``,
        ``rate`` (or a transfer's distance, duration and start, with the
        reference's kind ``S_REFKIND``), rope profile ``l_start, l_end, t_start, duration``, hoist
        ``omega, zeta``, the diagonal of Γ, ``f_cv``, ``k_tj`` of the MRAC
        design and the law's constants (σ; σ_e; or W_max and ε), the
        feedforward's current and band, the schedule's range and, for the
        scheduled MRAC, ``e_0``, ``σ_z`` and ``b0`` (layout ``S_*``).
    PB : ndarray (2, 5)
        ``[b0 P[:, 2], b0 P[:, 3]]`` of the adaptive law (zeros for the
        non-adaptive methods); ``PBC[0]`` of a constant ``P``.
    friction, adaptive, law : int
        Friction code (``equations.FRICTION_*``), 1 for the adaptive methods
        (MRAC on), adaptive-law code (:data:`LAW_CODES`, or
        :data:`LAW_SCHEDULED` for ``"scheduled"``).
    SH : ndarray (n, 2)
        The position reference's impulses ``(a_i, t_i)``:
        ``r(t) = Σ a_i y_ref(t - t_i)`` (one unit impulse at 0 unshaped),
        ``y_ref`` eq. (29) or a transfer (:func:`pack_position_reference`).
    GX, GY, GP : ndarray (m, 5, 5), (m, 5), (m,)
        Scheduled gain ``K(l) = Y(l) X(l)⁻¹`` with ``X(l) = Σ l^{GP[k]} GX[k]``
        and ``Y(l)ᵀ = Σ l^{GP[k]} GY[k]`` (zeros unless ``scheduled``).
    PBC, PBP : ndarray (q, 2, 5), (q,)
        ``P(l) B_s(l)`` of the adaptive law as Laurent coefficients
        (:func:`pack_tracking_weights`); ``PBC[0] = PB``, ``PBP = [0]`` for
        a constant ``P``.
    W : ndarray (5, 8)
        Scratch of the in-kernel 5x5 solve (the kernel allocates nothing).
    feedforward, scheduled : int
        1 when the Coulomb feedforward is on / the gain is scheduled.
    method, friction_name : str
    state_labels, output_labels : list of str
        Those of ``closed_loop(scenario, method)``.
    hinf, mrac : object
        The designs the loop was packed from (``MethodSetup.hinf`` and
        ``.mrac`` of :func:`~crane_control.methods.method_setup`).
    two_dof : dict or None
        The 2-DOF feedforward's :func:`~crane_control.reference_feedforward`
        keywords with the prefilter bandwidth made explicit
        (:func:`~crane_control.feedforward.resolve_feedforward`); None without it.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.kernel import pack_loop
    >>> packed = pack_loop(cc.paper_scenario(), "proposed")
    >>> packed.nstates, packed.noutputs, packed.adaptive, packed.friction_name
    (15, 19, 1, 'exact')
    >>> packed.state_labels[-1], len(packed.args())
    ('mrac_W_hat[2]', 18)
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
    SH: np.ndarray
    GX: np.ndarray
    GY: np.ndarray
    GP: np.ndarray
    PBC: np.ndarray
    PBP: np.ndarray
    W: np.ndarray
    feedforward: int = 0
    scheduled: int = 0
    hinf: Any = None
    mrac: Any = None
    two_dof: dict | None = None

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
        """The kernel's model tuple ``(Pc, Ph, Pr, K, S, PB, friction, adaptive, law, SH, GX, GY, GP, PBC,
        PBP, W, feedforward, scheduled)``."""
        return (self.Pc, self.Ph, self.Pr, self.K, self.S, self.PB, self.friction, self.adaptive, self.law,
                self.SH, self.GX, self.GY, self.GP, self.PBC, self.PBP, self.W, self.feedforward, self.scheduled)


def _law_constants(S: np.ndarray, law: int, mrac) -> None:
    if law == LAW_CODES["sigma"]:
        S[S_LAWA] = float(mrac.sigma)
    elif law == LAW_CODES["emod"]:
        S[S_LAWA] = float(getattr(mrac, "sigma_e", DEFAULT_SIGMA_E))
    else:
        S[S_LAWA] = float(mrac.W_max)
        S[S_LAWB] = float(getattr(mrac, "proj_eps", DEFAULT_PROJ_EPS))


def pack_schedule(gain: ScheduledGain) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[float, float]]:
    """``(GX, GY, GP, l_range)`` of a scheduled gain ``K(l) = Y(l) X(l)⁻¹``, as the kernel reads it.

    ``X(l) = Σ_k l^{GP[k]} GX[k]`` (5x5) and ``Y(l)ᵀ = Σ_k l^{GP[k]} GY[k]``
    in physical units (:func:`~crane_control.kernel.loop.scheduled_gain_at`),
    and the range the gain is held at the ends of.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.kernel.packing import pack_schedule
    >>> from crane_control.methods import method_setup
    >>> gain = method_setup(cc.paper_scenario(), "scheduled_hinf").gain
    >>> GX, GY, GP, l_range = pack_schedule(gain)
    >>> X = sum(l_pow * Xk for l_pow, Xk in zip(0.4 ** GP, GX))
    >>> bool(np.allclose(GY.T @ (0.4 ** GP) @ np.linalg.inv(X), gain.K(0.4)))
    True
    """
    GX = np.ascontiguousarray(gain.X.coeffs, dtype=float)
    GY = np.ascontiguousarray(gain.Y.coeffs[:, 0, :], dtype=float)
    GP = np.array(gain.X.powers, dtype=float)
    lo, hi = gain.l_range
    return GX, GY, GP, (float(lo), float(hi))


def pack_position_reference(S: np.ndarray, position: Any) -> np.ndarray:
    """Write a position reference into ``S`` and return its impulses ``SH``, as the kernel reads them.

    ``r(t) = Σ a_i base(t - t_i)`` (:func:`~crane_control.kernel.loop.shaped_reference`)
    with the base eq. (29) (``S[S_REFKIND] = REF_EQ29``, ``S_RFINAL``,
    ``S_RATE``) or a :class:`~crane_control.TransferReference`
    (``REF_TRANSFER``, its distance in ``S_RFINAL``, ``S_RDUR``, ``S_RT0``).

    Parameters
    ----------
    S : ndarray (N_SCALARS,)
        The scalar vector, written in place.
    position : PositionReference, TransferReference or ShapedReference
        The reference (:func:`~crane_control.methods.shaped_impulses` refuses another).

    Returns
    -------
    SH : ndarray (n, 2)
        The impulses ``(a_i, t_i)``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.kernel.packing import N_SCALARS, REF_TRANSFER, S_RDUR, S_REFKIND, pack_position_reference
    >>> S = np.zeros(N_SCALARS)
    >>> pack_position_reference(S, cc.TransferReference(0.6, 1.5)).tolist()
    [[1.0, 0.0]]
    >>> S[S_REFKIND] == REF_TRANSFER, float(S[S_RDUR])
    (np.True_, 1.5)
    """
    base, amps, times = shaped_impulses(position)
    if isinstance(base, TransferReference):
        S[S_REFKIND] = REF_TRANSFER
        S[S_RFINAL], S[S_RDUR], S[S_RT0] = base.distance, base.duration, base.t_start
    else:
        S[S_REFKIND] = REF_EQ29
        S[S_RFINAL], S[S_RATE] = base.r_final, base.rate
    return np.ascontiguousarray(np.column_stack([amps, times]), dtype=float)


def pack_loop(scenario: Scenario | None = None, method: str = "proposed", *, hinf=None, mrac=None,
              friction: str | None = None, tracking_weights: BasisMatrix | None = None,
              feedforward: Any = None) -> PackedLoop:
    """Pack the closed loop of ``scenario`` into flat float64 arrays.

    Parameters
    ----------
    scenario : Scenario, optional
        Default :func:`~crane_control.paper_scenario`.
    method : str
        One of :data:`~crane_control.methods.METHODS`; its parts come from
        :func:`~crane_control.methods.method_setup`, as on the block path.
    hinf : HinfDesign, ServoGain or LpvDesign, optional
        The gain (default the method's design), read through
        :func:`~crane_control.gains.servo_gain`: a bare array is refused
        because it cannot say which sign convention it follows.
    mrac : MracDesign, optional
        Default the scenario's design (adaptive methods only).
    friction : {"exact", "karnopp", "smooth", "none"}, optional
        Default the scenario's.
    tracking_weights : BasisMatrix, optional
        A rope-length-dependent ``P(l)`` of the adaptive law (the hook of a
        scheduled MRAC; adaptive methods only): ``s = e_tᵀ P(l) B_s(l)``
        (:func:`pack_tracking_weights`).  Default the constant ``mrac.P``.
    feedforward : None, bool or dict, optional
        The two-degree-of-freedom reference feedforward, as
        ``closed_loop(..., feedforward=)``: the nominal block's states follow
        the servo integrator (or take the reference model's place in an
        adaptive loop, whose reference trajectory they are).

    Returns
    -------
    PackedLoop

    Notes
    -----
    Replicates what :func:`~crane_control.closed_loop` hands to each block:
    the crane gets ``scenario.crane``, the hoist servo and the reference
    model the nominal crane; the adaptive law gets ``mrac.crane`` (``k_tj``
    of φ1 and ``b0`` of ``P B_s``) and its defaults (Γ, f_cv, σ / σ_e /
    W_max, ε) exactly as :func:`~crane_control.blocks.adaptive_law` reads
    them.  ``tests/test_kernel.py`` pins the fused right-hand side to the
    block closed loop at random states.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.kernel import pack_loop
    >>> scenario = cc.paper_scenario()
    >>> packed = pack_loop(scenario, "conventional")
    >>> packed.state_labels == cc.closed_loop(scenario, "conventional").state_labels
    True

    The ZVD baseline's shaped reference is packed as three impulses ``(a_i, t_i)``:

    >>> pack_loop(scenario, "zvd").SH.round(3)
    array([[0.25 , 0.   ],
           [0.5  , 0.634],
           [0.25 , 1.269]])
    >>> pack_loop(scenario, "coulomb_ff").feedforward
    1
    """
    method = check_method(method)
    two_dof = check_feedforward(feedforward, method)
    scenario = scenario if scenario is not None else paper_scenario()
    friction = friction if friction is not None else scenario.friction
    fm = friction_model(friction, v_band=scenario.v_band, v_smooth=scenario.v_smooth)
    setup = method_setup(scenario, method, hinf, mrac)
    mrac = setup.mrac
    Pc = eq.pack_parameters(scenario.crane)
    # controller blocks (hoist servo, reference model) know only the nominal crane, as in closed_loop
    Pn = eq.pack_parameters(scenario.nominal_crane)
    S = np.zeros(N_SCALARS)
    S[S_REG] = fm.reg
    SH = pack_position_reference(S, setup.position)
    rope = scenario.rope
    S[S_L0], S[S_L1], S[S_T0], S[S_DUR] = rope.l_start, rope.l_end, rope.t_start, rope.duration
    S[S_OMEGA], S[S_ZETA], S[S_OMEGAI] = scenario.hoist_omega, scenario.hoist_zeta, scenario.hoist_omega_i
    S[S_TRACKW] = tracked_swing_weight(setup.tracked)
    GX, GY, GP = np.zeros((1, 5, 5)), np.zeros((1, 5)), np.zeros(1)
    if setup.scheduled:
        K = np.zeros(5)
        GX, GY, GP, (S[S_LMIN], S[S_LMAX]) = pack_schedule(setup.gain)
    else:
        # a writable copy: a read-only array (a frozen ServoGain's K) is another numba type, and would compile the
        # whole kernel a second time for the methods whose K is the zeros above
        K = np.array(setup.gain.K.reshape(-1), dtype=float, order="C", copy=True)
    feedforward = FF_COULOMB if setup.ff_f_c is not None else 0
    if two_dof is not None:
        feedforward = FF_TWO_DOF
        two_dof = _pack_two_dof(S, two_dof, setup, scenario)
    if feedforward == FF_COULOMB:
        S[S_FFIC] = setup.ff_f_c / float(Pn[eq.P_KTJ])
        S[S_FFBAND] = setup.ff_v_band
    PB = np.zeros((2, 5))
    PBC, PBP = np.zeros((1, 2, 5)), np.zeros(1)
    law = LAW_CODES.get(scenario.adaptive_law, 0)
    adaptive = 1 if setup.adaptive else 0
    if tracking_weights is not None and not adaptive:
        raise ValueError(f"tracking_weights apply to an adaptive method, not {method!r}")
    if adaptive and isinstance(mrac, ScheduledMracDesign):
        if tracking_weights is not None:
            raise ValueError("method 'scheduled' has its own P(l) = X(l)^-1; tracking_weights do not apply")
        # as scheduled_adaptive_law reads it: k_tj of the design's crane, b0 of the schedule's (lpv) crane
        law = LAW_SCHEDULED
        S[S_G1], S[S_G2], S[S_G3] = np.diag(np.asarray(mrac.Gamma, dtype=float)).copy()
        S[S_FCV] = float(mrac.f_cv)
        S[S_KTJ] = eq.pack_parameters(mrac.crane)[eq.P_KTJ]
        S[S_LAWA] = float(mrac.sigma)
        S[S_E0], S[S_SIGZ] = float(mrac.dead_zone), float(mrac.sigma_zone)
        S[S_B0] = eq.servo_input_gain(eq.pack_parameters(mrac.lpv.crane))
    elif adaptive:
        Pm = eq.pack_parameters(mrac.crane)
        G = np.asarray(mrac.Gamma, dtype=float)
        S[S_G1], S[S_G2], S[S_G3] = np.diag(G).copy() if G.ndim == 2 else gamma_diagonal(G)
        S[S_FCV] = float(mrac.f_cv)
        S[S_KTJ] = Pm[eq.P_KTJ]
        _law_constants(S, law, mrac)
        b0 = eq.servo_input_gain(Pm)
        P = tracking_weights if tracking_weights is not None else BasisMatrix.constant(mrac.P)
        PBC, PBP = pack_tracking_weights(P, b0)
        PB = np.ascontiguousarray(PBC[0]) if tracking_weights is None else np.zeros((2, 5))
    outputs = list(closed_loop_outputs(method)) + (list(FEEDFORWARD_OUTPUTS) if two_dof is not None else [])
    hoist_states = [HOIST_STATE] if scenario.hoist_omega_i > 0 else []
    if two_dof is not None:
        controller = _NOMINAL_STATE_LABELS + (_STATE_LABELS_PROP[12:] if adaptive else [])
    else:
        controller = _STATE_LABELS_PROP[7:] if adaptive else []
    return PackedLoop(
        Pc=Pc, Ph=Pn.copy(), Pr=Pn.copy(), K=K, S=S, PB=PB,
        friction=int(fm.code), adaptive=adaptive, law=law, method=method, friction_name=friction,
        state_labels=_STATE_LABELS_CONV + controller + hoist_states,
        output_labels=outputs, SH=SH, GX=GX, GY=GY, GP=GP, PBC=PBC, PBP=PBP, W=np.zeros((5, 8)),
        feedforward=feedforward, scheduled=1 if setup.scheduled else 0, hinf=setup.hinf, mrac=mrac,
        two_dof=two_dof,
    )


def _pack_two_dof(S: np.ndarray, two_dof: dict, setup, scenario: Scenario) -> dict:
    """The nominal block's settings into ``S``, validated as :func:`~crane_control.reference_feedforward` does.

    Returns the run's :func:`~crane_control.reference_feedforward` keywords
    (:func:`~crane_control.feedforward.resolve_feedforward`: the bandwidth made explicit), as on the block path.
    """
    nominal = scenario.nominal_crane
    two_dof = resolve_feedforward(two_dof, setup.position, scenario.rope, nominal, scenario.l_range, scenario.horizon)
    omega, f_c, f_v, v_band = nominal_settings(
        two_dof.get("omega", default_filter_bandwidth(nominal, scenario.l_range)), two_dof.get("f_c", 0.0),
        two_dof.get("f_v", 0.0), two_dof.get("v_band", DEFAULT_NOMINAL_V_BAND), "nominal")
    rope = scenario.rope
    peak = abs(rope.l_end - rope.l_start) * 2.0 * math.pi / rope.duration**2  # the cycloid's peak l''
    if not peak < nominal.g:
        raise ValueError(f"the rope profile's peak acceleration {peak:g} m/s^2 reaches g = {nominal.g:g} m/s^2: "
                         "the load would be in free fall, and no nominal swing exists")
    S[S_NOMW], S[S_NOMFC], S[S_NOMFV], S[S_NOMVB] = omega, f_c, f_v, v_band
    S[S_NOMEXACT] = 1.0 if isinstance(setup.position, TransferReference) else 0.0
    return two_dof


def pack_held_plant(scenario: Scenario | None = None) -> PackedLoop:
    """Pack the crane, its hoist servo and the references under a held trolley current, for a sampled loop.

    The plant between two samples of a digital controller: the crane of
    ``scenario`` (its friction law), the continuous hoist servo on the
    nominal crane and the position and rope references, with the trolley
    current ``I_t = S[S_IHOLD]`` held (set it before each hold interval).
    Its six states are the crane's, ``xi, gamma, l, xi_dot, gamma_dot,
    l_dot`` (a sampled controller keeps its own integrator), followed by
    the hoist servo's ``e_int`` when it has integral action, and its outputs
    those of the "conventional" loop, with ``x_e`` and ``u_rc`` zero.

    Parameters
    ----------
    scenario : Scenario, optional
        Default :func:`~crane_control.paper_scenario`.

    Returns
    -------
    PackedLoop

    Notes
    -----
    The interconnection :func:`crane_control.sampled.simulate_sampled`
    integrates on its Python path (``jib_crane``, ``hoist_servo`` and
    ``reference_generator`` joined by ``ct.interconnect``), as the fused
    right-hand side of :func:`~crane_control.kernel.loop.loop_rhs` with a
    zero gain: ``u_rc = 0 x_s`` and ``I_t = u_rc + S[S_IHOLD]``.

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control import equations as eq
    >>> from crane_control.kernel import fused_outputs
    >>> from crane_control.kernel.packing import S_IHOLD, pack_held_plant
    >>> plant = pack_held_plant(cc.paper_scenario())
    >>> plant.nstates, plant.state_labels[-1]
    (6, 'crane_l_dot')
    >>> plant.S[S_IHOLD] = 0.5  # the held current [A]
    >>> y = fused_outputs(plant, 0.0, [0.0, 0.0, 0.6, 0.0, 0.0, 0.0], "stick")
    >>> float(y[plant.output_labels.index("I_t")])
    0.5
    """
    packed = pack_loop(scenario, "conventional", hinf=ServoGain(np.zeros(5)))
    hoist_states = packed.state_labels[len(_STATE_LABELS_CONV):]
    return replace(packed, state_labels=list(_STATE_LABELS_CONV[:6]) + hoist_states, method="held_plant",
                   hinf=None)
