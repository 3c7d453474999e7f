"""A sampled (zero-order-hold) controller with quantised encoders around the hybrid crane.

Implementation realism for the "proposed" (constant H∞ gain + MRAC) and the
"scheduled" (``K(l)`` + MRAC with ``P(l)``) methods: the trolley current is
computed every ``Ts`` seconds from encoder readings and held constant in
between, while the crane with exact stick-slip friction (and its continuous
hoist drive) is integrated by :func:`~crane_control.hybrid.simulate_hybrid`
from sample to sample.

Measurements: trolley position from an optical encoder on the trolley
pinion (radius ``r_jp``), ``counts`` per revolution, so ``Δξ = 2π r_jp /
counts``; swing angle from an encoder of ``counts`` per revolution,
``Δγ = 2π / counts``; both truncated to the count below.  The rope length is
taken as measured exactly (the hoist drive is not the subject).  Velocities
are backward differences of the quantised positions through a first-order
low-pass of time constant ``tau_v``.  The controller's own states (servo
integrator, reference model, adaptive weights) are integrated once per
sample (forward Euler; the reference model by one RK4 step).

Measured (paper scenario, exact stick-slip, 10 s, Ts = 1 ms; ``bench_lpv.py
--sampled``): the scheduled method with exact measurements and
``adaptation_time = 0.1`` s (Γ ten times below the continuous default)
settles in 2.29 s, overshoot 1.5 mm, residual swing 0.0017 rad, final
error 0.04 mm, peak 2.10 A, 7 switches after settling; with the default
Γ (0.01 s) the discrete adaptive law chatters (peak 208 A).  With
4096-count encoders the differentiated angle (1.5e-3 rad per count, 1.5
rad/s per count and sample) times the scheduled gains (|K_γ'| up to 72 A
per rad/s) gives currents of hundreds of amperes or an integration
failure; the proposed method's MRAC at 1 kHz chatters even with exact
measurements (peak 121 A).  A velocity observer, not a finite
difference, is needed before these loops can run on encoders.
"""

from __future__ import annotations

import math
import time
from typing import Any

import control as ct
import numpy as np

from . import equations as eq
from .blocks import hoist_servo, reference_generator
from .hybrid import StateBounds, hybrid_spec, simulate_hybrid
from .linear import servo_matrices
from .lpv import LpvDesign
from .plant import jib_crane
from .response import CraneResponse
from .scheduled_mrac import ScheduledMracDesign

__all__ = ["encoder_resolution", "simulate_sampled", "SAMPLED_OUTPUTS"]

_PLANT_OUTPUTS = ["xi", "gamma", "l", "xi_dot", "gamma_dot", "l_dot", "x_p", "r", "l_ref", "F_total", "F_n"]
#: Outputs of :func:`simulate_sampled`, at the sample times.
SAMPLED_OUTPUTS = ("x_p", "xi", "gamma", "l", "xi_dot", "gamma_dot", "l_dot", "I_t", "r", "l_ref")


def encoder_resolution(params, counts: int = 4096) -> tuple[float, float]:
    """``(Δξ [m], Δγ [rad])`` of encoders with ``counts`` per revolution (trolley on the pinion of radius r_jp)."""
    counts = int(counts)
    if counts < 2:
        raise ValueError(f"counts = {counts} is invalid: an encoder needs at least 2 counts per revolution")
    return 2.0 * math.pi * params.r_jp / counts, 2.0 * math.pi / counts


def _plant(scenario) -> ct.InterconnectedSystem:
    blocks = [jib_crane(scenario.params, friction=scenario.friction, name="crane", v_band=scenario.v_band,
                        v_smooth=scenario.v_smooth),
              hoist_servo(scenario.nominal_params, omega=scenario.hoist_omega, zeta=scenario.hoist_zeta),
              reference_generator(scenario.position_reference, scenario.rope)]
    return ct.interconnect(blocks, inplist=["crane.I_t"], inputs=["I_t"], outlist=list(_PLANT_OUTPUTS),
                           outputs=list(_PLANT_OUTPUTS), name="sampled_plant", warn_duplicate=False)


class _Controller:
    """The discrete controller: gain, reference model and σ-modified adaptive law (with the dead zone)."""

    def __init__(self, method: str, design: Any, mrac: Any, params) -> None:
        self.method = method
        self.p = params
        self.k_tj = float(params.k_tj)
        self.Pk = eq.pack_parameters(params)
        if method == "scheduled":
            if not isinstance(mrac, ScheduledMracDesign) or not isinstance(design, LpvDesign):
                raise TypeError("method 'scheduled' needs an LpvDesign and a ScheduledMracDesign")
            lo, hi = design.l_range
            self.K = lambda l: design.K(min(max(l, lo), hi))[0]
            self.P = lambda l: mrac.P(min(max(l, lo), hi))
            self.dead_zone, self.sigma_zone = mrac.dead_zone, mrac.sigma_zone
        elif method == "proposed":
            K = np.asarray(design.K, dtype=float).reshape(5)
            P = np.asarray(mrac.P, dtype=float)
            self.K = lambda l: K
            self.P = lambda l: P
            self.dead_zone, self.sigma_zone = 0.0, 0.0
        else:
            raise ValueError(f"method = {method!r} is invalid: 'proposed' or 'scheduled'")
        self.g = np.diag(np.asarray(mrac.Gamma, dtype=float)).copy()
        self.sigma, self.f_cv = float(mrac.sigma), float(mrac.f_cv)

    def current(self, x_s: np.ndarray, W: np.ndarray, l: float) -> float:
        phi = np.array(eq.basis_functions(self.f_cv, self.k_tj, x_s[4], x_s[2]))
        return float(self.K(l) @ x_s) - float(W @ phi)

    def step(self, x_s, x_r, W, r: float, l: float, Ts: float):
        """``(x_r, W)`` one sample later."""
        K = self.K(l)

        def f(x):
            return np.array(eq.servo_rhs(self.Pk, l, *x, float(K @ x), r))
        k1 = f(x_r)
        k2 = f(x_r + 0.5 * Ts * k1)
        k3 = f(x_r + 0.5 * Ts * k2)
        k4 = f(x_r + Ts * k3)
        x_r_next = x_r + Ts / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        e = x_r - x_s
        P = self.P(l)
        mu = 1.0
        if self.dead_zone > 0:
            mu = min(max(math.sqrt(max(float(e @ P @ e), 0.0)) / self.dead_zone - 1.0, 0.0), 1.0)
        B = servo_matrices(self.p, l)[1][:, 0]
        s = float(e @ P @ B)
        phi = np.array(eq.basis_functions(self.f_cv, self.k_tj, x_s[4], x_s[2]))
        dW = mu * (-self.g * phi * s - self.sigma * W) - (1.0 - mu) * self.sigma_zone * W
        return x_r_next, W + Ts * dW


def simulate_sampled(scenario, method: str, design, mrac, *, Ts: float = 1e-3, counts: int | None = 4096,
                     tau_v: float = 2e-3) -> CraneResponse:
    """Simulate the loop with the controller sampled every ``Ts`` (zero-order hold) and quantised encoders.

    Parameters
    ----------
    scenario : Scenario
        Plant, references, friction law and horizon.
    method : {"proposed", "scheduled"}
    design : HinfDesign or LpvDesign
        The gain (constant or scheduled).
    mrac : MracDesign or ScheduledMracDesign
    Ts : float
        Sampling period [s].
    counts : int or None
        Encoder counts per revolution; None for exact position and angle.
    tau_v : float
        Time constant [s] of the velocity estimate's low-pass (0: plain backward difference).

    Returns
    -------
    CraneResponse
        Outputs :data:`SAMPLED_OUTPUTS` (the true plant signals, and the
        held current ``I_t``) at the sample times, ready for
        :func:`~crane_control.metrics.metrics`; ``friction_mode`` at the
        samples (NaN for a regularised friction law, which has no modes);
        ``switch_times`` holds the stick/slip switches inside the
        hold intervals (events of :func:`~crane_control.simulate_hybrid`)
        and those at the samples (the mode decided from the state differs
        from the one the previous interval ended in); ``engine`` is
        ``"sampled"``.  A run that leaves the physical bounds of the
        scenario (:class:`~crane_control.hybrid.StateBounds`) or whose
        controller state stops being finite ends with ``success=False``, a
        ``message`` saying when and why, and NaN after that sample.

    Raises
    ------
    ValueError
        For a bad ``Ts``, ``counts`` or ``method``.
    TypeError
        For designs that do not fit ``method``.
    """
    Ts = float(Ts)
    if not (math.isfinite(Ts) and Ts > 0):
        raise ValueError(f"Ts = {Ts!r} is invalid: it must be finite and > 0")
    tau_v = float(tau_v)
    if not (math.isfinite(tau_v) and tau_v >= 0):
        raise ValueError(f"tau_v = {tau_v!r} is invalid: it must be finite and >= 0")
    ctrl = _Controller(method, design, mrac, scenario.nominal_params)
    dxi, dgam = encoder_resolution(scenario.params, counts) if counts is not None else (0.0, 0.0)

    def quant(v, d):
        return d * math.floor(v / d + 1e-9) if d > 0 else v

    plant = _plant(scenario)
    spec = hybrid_spec(plant)
    bounds = StateBounds.from_scenario(scenario)
    x = np.zeros(plant.nstates)
    x[plant.find_state("crane_l")] = scenario.rope.value(0.0)[0]
    T_end = float(scenario.timepts[-1])
    n = int(round(T_end / Ts))
    rows = {k: np.full(n + 1, np.nan) for k in SAMPLED_OUTPUTS}
    plant_row = {k: _PLANT_OUTPUTS.index(k) for k in SAMPLED_OUTPUTS if k != "I_t"}
    mode = np.full(n + 1, np.nan)
    t_axis = np.arange(n + 1) * Ts
    x_e, x_r, W = 0.0, np.zeros(5), np.zeros(3)
    v = np.zeros(2)
    prev = None
    switches: list[float] = []
    switch_modes: list[int] = []
    prev_mode = None
    success, message = True, ""
    a_v = Ts / (tau_v + Ts) if tau_v > 0 else 1.0
    y = plant.output(0.0, x, [0.0])
    nfev = 0
    t0 = time.perf_counter()
    for k in range(n + 1):
        t = k * Ts
        xi, gam, l = float(y[0]), float(y[1]), float(y[2])
        q = np.array([quant(xi, dxi), quant(gam, dgam)])
        if counts is None and tau_v == 0:
            v = np.array([float(y[3]), float(y[4])])
        elif prev is not None:
            v = v + a_v * ((q - prev) / Ts - v)
        prev = q
        x_p = q[0] - l * math.sin(q[1])
        r = float(y[7])
        x_s = np.array([q[0], q[1], v[0], v[1], x_e])
        I_t = ctrl.current(x_s, W, l)
        for key, row in plant_row.items():
            rows[key][k] = float(y[row])
        rows["I_t"][k] = I_t
        if k == n:
            mode[k] = prev_mode if prev_mode is not None else np.nan
            break
        if not (math.isfinite(I_t) and np.all(np.isfinite(W)) and np.all(np.isfinite(x_r))):
            success = False
            message = (f"sampled {method}: the controller's state is not finite at t = {t:.6g} s "
                       f"(I_t = {I_t!r} A, W_hat = {W}); run stopped")
            break
        x_r, W = ctrl.step(x_s, x_r, W, r, l, Ts)
        x_e += Ts * (r - x_p)
        seg = simulate_hybrid(plant, [t, t + Ts], np.array([I_t]), x, method=scenario.method, rtol=scenario.rtol,
                              atol=scenario.atol, max_step=Ts, spec=spec, bounds=bounds)
        nfev += int(seg.nfev or 0)
        if not seg.success:
            success = False
            message = f"sampled {method}: {seg.message}"
            break
        modes = np.asarray(seg.friction_mode)
        mode[k] = modes[0]
        if prev_mode is not None and math.isfinite(modes[0]) and modes[0] != prev_mode:
            switches.append(t)  # decided from the state at the sample (equations.mode_from_state)
            switch_modes.append(int(modes[0]))
        switches += [float(s) for s in seg.switch_times]
        switch_modes += [int(m) for m in seg.switch_modes]
        prev_mode = modes[-1]
        x = np.asarray(seg.states)[:, -1]
        y = np.asarray(seg.outputs)[:, -1]
    wall = time.perf_counter() - t0
    labels = list(SAMPLED_OUTPUTS)
    friction = scenario.friction
    return CraneResponse(
        t_axis, np.array([rows[k] for k in labels]), output_labels=labels, friction_mode=mode,
        switch_times=switches, switch_modes=switch_modes, nfev=nfev, wall_time=wall, engine="sampled",
        scenario=scenario, method=method, friction=friction, hinf=design, mrac=mrac,
        l_bounds=(float(np.nanmin(rows["l"])), float(np.nanmax(rows["l"]))), success=success, message=message,
        title=f"sampled {method}, Ts = {Ts:g} s, counts = {counts}", sysname="sampled_" + str(method),
    )
