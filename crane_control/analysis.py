"""Frozen-rope-length analysis of an H∞ servo design: systems, Bode plots, H∞ norms, pole maps.

Everything here freezes the rope length ``l`` and uses the linear models of
:mod:`crane_control.linear`; the hoisting dynamics (``l'``, ``l''``) are not
covered.  The results are python-control objects (``StateSpace``,
``FrequencyResponseData``, ``ControlPlot``, ``TimeResponseData``).
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np

from .certificates import FrozenNorms, frozen_hinf_norms
from .hinf import HinfDesign
from .linear import SERVO_STATES, check_rope_length, closed_loop_zw, generalized_plant, servo_matrices

__all__ = [
    "open_loop",
    "servo_closed_loop",
    "servo_tracking_loop",
    "vertex_lengths",
    "frequency_responses",
    "bode_vertices",
    "hinf_norms",
    "pole_map",
    "paper_reference",
    "frozen_tracking",
]


def _design(design) -> HinfDesign:
    if not isinstance(design, HinfDesign):
        raise TypeError(f"design must be a HinfDesign, got {type(design).__name__}")
    return design


def vertex_lengths(design: HinfDesign) -> list[float]:
    """The rope lengths of the polytope: ``[l_min, l_max]``.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.analysis import vertex_lengths
    >>> vertex_lengths(cc.design_hinf(grid=False))
    [0.1, 0.7]
    """
    return [float(design.l_range[0]), float(design.l_range[1])]


def open_loop(design: HinfDesign, l: float, name: str | None = None) -> ct.StateSpace:
    """Frozen-l generalized plant (12) with the design's weights.

    Inputs ``w, u_rc``; outputs ``z[0..nz-1], x_s[0..4]``.

    Examples
    --------
    Closing the generalized plant with ``u_rc = K x_s`` gives the design's loop:

    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> design = cc.design_hinf(grid=False)
    >>> P = cc.open_loop(design, 0.4)
    >>> P.input_labels, P.noutputs
    (['w', 'u_rc'], 9)
    >>> bool(np.allclose(P.A + P.B[:, 1:] @ design.K, design.A_cl(0.4)))
    True
    """
    d = _design(design)
    l = check_rope_length(l)
    return generalized_plant(d.crane, l, d.Cz, d.Dz, name=name or f"P_l{l * 1000:.0f}mm", tracked=d.tracked,
                             load_disturbance=d.load_disturbance)


def servo_closed_loop(design: HinfDesign, l: float, name: str | None = None) -> ct.StateSpace:
    """Frozen-l closed loop ``G_zw`` of the design: exactly the system Theorem 1 bounds.

    Input ``w`` (``= -F_n``, the friction disturbance; and ``w_load`` for a
    design with the load channel); outputs ``z[0..nz-1]``; states
    ``xi, gamma, xi_dot, gamma_dot, x_e``.
    ``control.linfnorm(servo_closed_loop(design, l))`` is the frozen norm that
    the certificate's grid reports.  For the reference, load position and
    current channels use :func:`servo_tracking_loop`.

    Notes
    -----
    ``x_s' = (A_s + B_s K) x_s + B_ef w``, ``z = (C_z + D_z K) x_s``, eqs. (10),
    (12) and (14).

    Examples
    --------
    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> design = cc.design_hinf(grid=False)
    >>> G_zw = cc.servo_closed_loop(design, 0.4)
    >>> G_zw.input_labels, G_zw.output_labels
    (['w'], ['z[0]', 'z[1]', 'z[2]', 'z[3]'])
    >>> bool(ct.linfnorm(G_zw)[0] <= design.gamma)
    True
    """
    d = _design(design)
    return closed_loop_zw(d.crane, l, d.K, d.Cz, d.Dz, name=name or f"G_zw_l{check_rope_length(l) * 1000:.0f}mm",
                          tracked=d.tracked, load_disturbance=d.load_disturbance)


def servo_tracking_loop(design: HinfDesign, l: float, name: str | None = None) -> ct.StateSpace:
    """Frozen-l closed servo loop ``u_rc = K x_s`` with every channel.

    Inputs ``r`` (reference, enters the integrator) and ``w`` (``-F_n``);
    outputs ``y`` (load position ``x_p``), ``I_t`` (``= K x_s``) and
    ``z[0..nz-1]``; states ``xi, gamma, xi_dot, gamma_dot, x_e``.

    Notes
    -----
    ``x_s' = (A_s + B_s K) x_s + e_5 r + B_ef w``, eqs. (10) and (12), with
    the design's servo integrator (``design.tracked``); ``y`` is the load
    position whichever position the integrator tracks.  The ``w -> z``
    channel is :func:`servo_closed_loop`.

    Examples
    --------
    The integral action tracks a constant reference without error:

    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> design = cc.design_hinf(grid=False)
    >>> T = cc.servo_tracking_loop(design, 0.4)
    >>> T.input_labels, T.output_labels[:2]
    (['r', 'w'], ['y', 'I_t'])
    >>> round(float(ct.dcgain(T[0, 0])), 3)                   # r -> y
    1.0
    """
    d = _design(design)
    l = check_rope_length(l)
    A_s, B_s, B_ef, _ = servo_matrices(d.crane, l, d.tracked)
    C_s = servo_matrices(d.crane, l)[3]  # y = x_p (the load), the output of the default model
    e5 = np.zeros((5, 1))
    e5[4, 0] = 1.0
    Cz = d.Cz + d.Dz @ d.K
    nz = Cz.shape[0]
    C = np.vstack([C_s, d.K, Cz])
    return ct.ss(A_s + B_s @ d.K, np.hstack([e5, B_ef]), C, np.zeros((C.shape[0], 2)),
                 inputs=["r", "w"], outputs=["y", "I_t"] + [f"z[{i}]" for i in range(nz)],
                 states=list(SERVO_STATES), name=name or f"servo_cl_l{l * 1000:.0f}mm")


def _lengths(design: HinfDesign, ls) -> list[float]:
    if ls is None:
        return vertex_lengths(design)
    if isinstance(ls, (int, np.integer)) and not isinstance(ls, bool):
        if ls < 2:
            raise ValueError(f"ls = {ls!r}: give at least 2 grid points or explicit lengths")
        return list(np.linspace(design.l_range[0], design.l_range[1], int(ls)))
    return [check_rope_length(v, "ls[i]") for v in np.atleast_1d(ls)]


def frequency_responses(design: HinfDesign, ls=None, omega: np.ndarray | None = None,
                        which: str = "closed") -> list[ct.FrequencyResponseData]:
    """Frequency responses at frozen rope lengths.

    Parameters
    ----------
    design : HinfDesign
    ls : None, int or array_like
        Rope lengths: None → the vertices ``l_min, l_max``; an int → that
        many points on ``l_range``; or explicit lengths.
    omega : ndarray or None
        Frequencies [rad/s] (``logspace(-2, 3, 500)`` when None).
    which : {"closed", "open"}
        ``"closed"``: ``G_zw`` of the design (``HinfDesign.closed_loop``);
        ``"open"``: ``w -> z`` of the generalized plant without feedback.

    Returns
    -------
    list of control.FrequencyResponseData
        One per length, labelled ``l=...``.

    Examples
    --------
    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> design = cc.design_hinf(grid=False)
    >>> responses = cc.frequency_responses(design, omega=np.logspace(-1, 2, 50))
    >>> [r.sysname for r in responses], responses[0].magnitude.shape
    (['l=100mm', 'l=700mm'], (4, 1, 50))
    """
    d = _design(design)
    if which not in ("closed", "open"):
        raise ValueError(f"which = {which!r} is unknown; valid: 'closed', 'open'")
    w = np.logspace(-2, 3, 500) if omega is None else np.asarray(omega, dtype=float)
    out = []
    for l in _lengths(d, ls):
        if which == "closed":
            sys = d.closed_loop(l, name=f"l={l * 1000:.0f}mm")
        else:
            full = open_loop(d, l)
            nz = d.Cz.shape[0]
            sys = ct.ss(full.A, full.B[:, :1], full.C[:nz], full.D[:nz, :1], inputs=["w"],
                        outputs=[f"z[{i}]" for i in range(nz)], states=list(SERVO_STATES),
                        name=f"open l={l * 1000:.0f}mm")
        out.append(ct.frequency_response(sys, w))
    return out


def bode_vertices(design: HinfDesign, ls=None, omega: np.ndarray | None = None, which: str = "closed",
                  **kwargs) -> ct.ControlPlot:
    """Bode magnitude plot of ``G_zw`` at the vertices (or at ``ls``).

    Returns the ``control.ControlPlot`` of ``control.bode_plot``;
    extra keywords are passed to it.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> design = cc.design_hinf(grid=False)
    >>> cplt = cc.bode_vertices(design, omega=np.logspace(-1, 2, 50))
    >>> type(cplt).__name__, cplt.axes.shape                  # one magnitude axis per output z
    ('ControlPlot', (4, 1))
    >>> plt.close(cplt.figure)
    """
    kwargs.setdefault("plot_phase", False)
    return ct.bode_plot(frequency_responses(design, ls, omega, which), **kwargs)


def hinf_norms(design: HinfDesign, ls=200) -> FrozenNorms:
    """``||G_zw||∞`` of the frozen closed loop on a grid (default 200 points) or at given lengths.

    Notes
    -----
    ``control.linfnorm`` (SLICOT AB13DD, tolerance 1e-10).

    Examples
    --------
    The certified γ bounds the frozen norms on the whole range:

    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> design = cc.design_hinf(grid=False)
    >>> res = cc.hinf_norms(design, ls=[0.1, 0.4, 0.7])
    >>> res.l.tolist(), bool(np.all(res.norm <= design.gamma))
    ([0.1, 0.4, 0.7], True)
    >>> bool(np.isclose(res.norm[1], ct.linfnorm(design.closed_loop(0.4))[0]))
    True
    """
    d = _design(design)
    fn = frozen_hinf_norms(d.crane, d.K, d.Cz, d.Dz, _lengths(d, ls), tracked=d.tracked,
                           load_disturbance=d.load_disturbance)
    return dataclasses.replace(fn, gamma=float(d.gamma))


def pole_map(design: HinfDesign, ls=60, ax=None, show_region: bool = True, **kwargs) -> ct.ControlPlot:
    """Closed-loop pole map over frozen rope lengths, coloured by ``l``.

    Parameters
    ----------
    design : HinfDesign
    ls : None, int or array_like
        Rope lengths, as in :func:`frequency_responses` (default 60 points).
    ax : matplotlib.axes.Axes or None
        Axes to draw in (a new figure when None).
    show_region : bool
        Draw the boundaries of the design's pole region (decay rate, cone,
        disk).
    **kwargs
        Passed to ``matplotlib.axes.Axes.scatter`` (e.g. ``s``, ``marker``,
        ``cmap``).

    Returns
    -------
    control.ControlPlot
        ``.lines`` is a (1, 1) array holding the list of artists,
        ``.axes`` the (1, 1) axes array, ``.figure`` the figure; the poles
        are in ``.poles`` (one row of 5 per length) and the lengths in ``.l``.

    Notes
    -----
    Frozen-l eigenvalues of ``A_s(l) + B_s(l) K``.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> design = cc.design_hinf(grid=False)
    >>> cplt = cc.pole_map(design, ls=10)
    >>> cplt.poles.shape, bool(np.all(cplt.poles.real < -design.limits.decay_rate))
    ((10, 5), True)
    >>> plt.close(cplt.figure)
    """
    d = _design(design)
    L = np.asarray(_lengths(d, ls), dtype=float)
    P = np.array([np.sort_complex(d.poles(l)) for l in L])
    if ax is None:
        import matplotlib.pyplot as plt  # on first use: a figure is drawn

        fig, ax = plt.subplots(figsize=(6, 4.5))
    else:
        fig = ax.figure
    style = {"cmap": "viridis", "s": 10, "marker": "x", **kwargs}
    sc = ax.scatter(P.real.ravel(), P.imag.ravel(), c=np.repeat(L, P.shape[1]), **style)
    artists: list = [sc]
    fig.colorbar(sc, ax=ax, label="rope length l [m]")
    lim = d.limits
    if show_region:
        ymax = max(1.0, float(np.max(np.abs(P.imag))) * 1.2)
        xmin = min(-1.0, float(np.min(P.real)) * 1.2)
        if lim.decay_rate is not None:
            artists.append(ax.axvline(-lim.decay_rate, color="C3", ls="--", lw=1,
                                      label=f"Re s = -{lim.decay_rate:g}"))
        if lim.cone_angle is not None:
            t = math.tan(math.radians(lim.cone_angle))
            x = np.array([0.0, xmin])
            artists += ax.plot(x, -t * x, color="C1", ls="--", lw=1, label=f"cone {lim.cone_angle:g} deg")
            artists += ax.plot(x, t * x, color="C1", ls="--", lw=1)
        if lim.max_pole_speed is not None:
            th = np.linspace(math.pi / 2, 3 * math.pi / 2, 200)
            artists += ax.plot(lim.max_pole_speed * np.cos(th), lim.max_pole_speed * np.sin(th), color="C2",
                               ls="--", lw=1, label=f"|s| = {lim.max_pole_speed:g}")
        ax.set_xlim(xmin, max(0.5, -0.05 * xmin))
        ax.set_ylim(-ymax, ymax)
        if lim.active:
            ax.legend(loc="best", fontsize="small")
    ax.axvline(0.0, color="k", lw=0.5)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("Re s [1/s]")
    ax.set_ylabel("Im s [rad/s]")
    ax.set_title("Frozen-l closed-loop poles")
    lines = np.empty((1, 1), dtype=object)
    lines[0, 0] = artists
    axes = np.empty((1, 1), dtype=object)
    axes[0, 0] = ax
    cplt = ct.ControlPlot(lines, axes, fig)
    cplt.poles = P
    cplt.l = L
    return cplt


def paper_reference(t: np.ndarray, r: float = 0.6, a: float = 8.33) -> np.ndarray:
    """The paper's reference ``y_ref = r (1 - exp(-a t^3))`` [m], eq. (29).

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.analysis import paper_reference
    >>> np.round(paper_reference(np.array([0.0, 0.5, 2.0])), 3).tolist()
    [0.0, 0.388, 0.6]
    """
    t = np.asarray(t, dtype=float)
    return r * (1.0 - np.exp(-a * t**3))


def frozen_tracking(design: HinfDesign, l: float, t: np.ndarray | None = None,
                    reference: np.ndarray | None = None) -> ct.TimeResponseData:
    """Linear frozen-l response of the servo loop to the reference (no friction).

    Parameters
    ----------
    design : HinfDesign
    l : float
        Frozen rope length [m].
    t : ndarray or None
        Time grid (``linspace(0, 10, 2001)`` s when None).
    reference : ndarray or None
        ``r(t)``; :func:`paper_reference` when None.

    Returns
    -------
    control.TimeResponseData
        Outputs ``y``, ``I_t`` and ``z[...]``.  ``max |I_t|`` is an estimate
        of the trolley current the design asks for (add ``f_c / k_tj`` for
        the Coulomb friction the real loop must overcome).

    Examples
    --------
    >>> import control as ct
    >>> import numpy as np
    >>> import crane_control as cc
    >>> design = cc.design_hinf(grid=False)
    >>> resp = cc.frozen_tracking(design, 0.4)
    >>> resp.output_labels[:2], resp.outputs.shape
    (['y', 'I_t'], (6, 2001))
    >>> round(float(resp.outputs[0, -1]), 3)                  # the load reaches 0.6 m
    0.6
    >>> round(float(np.abs(resp.outputs[1]).max()), 2)        # peak current [A], friction not included
    0.16
    """
    d = _design(design)
    T = np.linspace(0.0, 10.0, 2001) if t is None else np.asarray(t, dtype=float)
    R = paper_reference(T) if reference is None else np.asarray(reference, dtype=float)
    sys = servo_tracking_loop(d, l)[:, "r"]
    return ct.forced_response(sys, T, R)

