"""The package's simulation result: a documented ``TimeResponseData`` subclass."""

from __future__ import annotations

from typing import Any

import control as ct
import numpy as np

__all__ = ["CraneResponse", "MODE_LABELS", "signal_labels"]

#: Friction mode codes of :attr:`CraneResponse.friction_mode`.
MODE_LABELS = {0: "stick", 1: "slip+", -1: "slip-"}


def signal_labels(sys: Any) -> dict[str, list[str]]:
    """The signal names of a system as :class:`CraneResponse` keywords.

    Parameters
    ----------
    sys : control.InputOutputSystem
        The simulated system (anything with ``output_labels``,
        ``state_labels`` and ``input_labels``).

    Returns
    -------
    dict
        ``output_labels``, ``state_labels`` and ``input_labels``, each a
        list of str, e.g. ``CraneResponse(T, Y, X, U, **signal_labels(sys))``.

    Examples
    --------
    >>> import crane_control as cc
    >>> from crane_control.response import signal_labels
    >>> labels = signal_labels(cc.jib_crane())
    >>> labels["input_labels"], labels["state_labels"][:3]
    (['I_t', 'I_h'], ['xi', 'gamma', 'l'])
    """
    return dict(output_labels=list(sys.output_labels), state_labels=list(sys.state_labels),
                input_labels=list(sys.input_labels))


class CraneResponse(ct.TimeResponseData):
    """Result of :func:`~crane_control.simulate` and :func:`~crane_control.simulate_hybrid`.

    A :class:`control.TimeResponseData` (so ``resp.outputs["x_p"]``,
    ``resp.time``, ``resp.plot()`` and ``resp.to_pandas()`` work as in
    python-control) that also declares what a stick-slip simulation knows.

    Parameters
    ----------
    time, outputs, states, inputs : array_like
        As for :class:`control.TimeResponseData` (one trace, signals by row).
    output_labels, state_labels, input_labels : list of str
        Signal names.
    friction_mode : array_like, optional
        Friction mode at each output time: 0 stick, +1 slip+, -1 slip-
        (:data:`MODE_LABELS`), as an attribute, not an output row.  For a
        regularised friction law it is decided from the velocity by
        :func:`~crane_control.friction.mode_trace` (slip along a non-zero
        velocity; at rest, or inside a Karnopp band, stick while
        ``|F_total| <= f_s``); NaN where the simulator has no mode (a
        non-exact crane in :func:`~crane_control.simulate_hybrid`, or the
        time points after a failure).
    switch_times, switch_modes : array_like, optional
        Times of the friction mode switches and the mode entered at each.
    nfev, nsteps : int, optional
        Right-hand-side evaluations and accepted integration steps (None
        where the integrator does not report them).
    wall_time : float, optional
        Wall-clock time of the simulation [s].
    engine : str, optional
        ``"fast"`` (fused kernel) or ``"blocks"`` (interconnected blocks).
    scenario, method, friction, hinf, mrac : optional
        What the run was built from (None for a user-built system).
    l_bounds : tuple of float, optional
        Smallest and largest rope length of the run [m].
    success : bool
        False when the run failed (solver failure, non-finite state, state
        outside its physical bounds, budget exhausted); ``message`` then
        says where and why, and the metrics of the run are NaN.
    message : str
        What happened.
    sysname, title, params : optional
        As for :class:`control.TimeResponseData`.

    Examples
    --------
    >>> import control as ct
    >>> import crane_control as cc
    >>> resp = cc.simulate(cc.paper_scenario(horizon=1.0, n_points=101), "conventional")
    >>> isinstance(resp, ct.TimeResponseData), resp.engine, resp.method
    (True, 'fast', 'conventional')
    >>> resp.outputs["x_p"].shape, resp.friction_mode.shape
    ((101,), (101,))
    >>> print(f"stuck until t = {resp.switch_times[0]:.2f} s, then mode {resp.switch_modes[0]:+d}")
    stuck until t = 0.98 s, then mode +1

    A response built by hand, e.g. from measurements:

    >>> meas = cc.CraneResponse([0.0, 0.5, 1.0], [[0.0, 0.3, 0.6]], output_labels=["x_p"],
    ...                         friction_mode=[0, 1, 0], switch_times=[0.1, 0.9], switch_modes=[1, 0])
    >>> meas.nswitches, meas.success
    (2, True)
    """

    def __init__(
        self,
        time: Any,
        outputs: Any,
        states: Any = None,
        inputs: Any = None,
        *,
        output_labels: list[str] | None = None,
        state_labels: list[str] | None = None,
        input_labels: list[str] | None = None,
        friction_mode: Any = None,
        switch_times: Any = (),
        switch_modes: Any = (),
        nfev: int | None = None,
        nsteps: int | None = None,
        wall_time: float | None = None,
        engine: str | None = None,
        scenario: Any = None,
        method: str | None = None,
        friction: str | None = None,
        hinf: Any = None,
        mrac: Any = None,
        l_bounds: tuple[float, float] | None = None,
        success: bool = True,
        message: str = "",
        sysname: str | None = None,
        title: str | None = None,
        params: dict | None = None,
    ) -> None:
        super().__init__(
            time, outputs, states, inputs, issiso=False,
            output_labels=output_labels, state_labels=state_labels, input_labels=input_labels,
            title=title, sysname=sysname, params=params, success=success, message=message,
        )
        n = np.asarray(time).size
        self.friction_mode = (np.full(n, np.nan) if friction_mode is None
                              else np.asarray(friction_mode, dtype=float).reshape(-1))
        if self.friction_mode.size != n:
            raise ValueError(f"friction_mode has {self.friction_mode.size} entries for {n} time points")
        self.switch_times = np.asarray(switch_times, dtype=float).reshape(-1)
        self.switch_modes = np.asarray(switch_modes, dtype=int).reshape(-1)
        self.nfev = nfev
        self.nsteps = nsteps
        self.wall_time = wall_time
        self.l_bounds = l_bounds
        self.set_provenance(engine=engine, scenario=scenario, method=method, friction=friction, hinf=hinf,
                            mrac=mrac)

    def set_provenance(self, *, engine: str | None, scenario: Any, method: str | None, friction: str | None,
                       hinf: Any, mrac: Any) -> None:
        """Record what the run was built from (all six, so that none is left from an earlier run).

        Parameters
        ----------
        engine : str or None
            ``"fast"`` or ``"blocks"``.
        scenario, method, friction, hinf, mrac :
            The scenario, the control method, the friction variant and the
            designs of the run (None for a user-built system).
        """
        self.engine = engine
        self.scenario = scenario
        self.method = method
        self.friction = friction
        self.hinf = hinf
        self.mrac = mrac

    @property
    def nswitches(self) -> int:
        """Number of friction mode switches."""
        return int(self.switch_times.size)
