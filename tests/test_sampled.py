"""Tests of the sampled controller with quantised encoders (sampled.py).

Checked against something independent: the encoder reading against the
floor of exact rational arithmetic; the velocity observer against
``scipy.linalg.solve_discrete_are`` and against the analytic error
dynamics ``e_k = ((I - M C) Φ)^k e_0`` on the noiseless linear model; the
sampled loop with exact measurements against the continuous-time loop of
the same blocks (a zero-order hold is a first-order approximation: the
difference must shrink with ``Ts``).
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

import control as ct
import numpy as np
import pytest

from crane_control.kernel.sampled_loop import expm_pade13
from crane_control.lpv import design_lpv
from crane_control.methods import scheduled_design, scheduled_mrac_design
from crane_control.parameters import CraneParameters
from crane_control.response import CraneResponse
from crane_control.sampled import (
    DEFAULT_NOISE_MARGIN,
    SAMPLED_OUTPUTS,
    VelocityObserver,
    adaptive_error_noise,
    design_velocity_observer,
    encoder_reading,
    encoder_resolution,
    noise_aware_mrac,
    sampled_designs,
    simulate_sampled,
)
from crane_control.scenario import paper_scenario
from crane_control.scheduled_mrac import design_scheduled_mrac
from crane_control.simulate import closed_loop, initial_state, simulate


@pytest.fixture(scope="module")
def scheduled():
    d = design_lpv(certify=False)
    return d, design_scheduled_mrac(d)


@pytest.fixture(scope="module")
def observer():
    return design_velocity_observer(CraneParameters(), (0.1, 0.7), 1e-3)


# ---------------------------------------------------------------------------------------------
# encoders
# ---------------------------------------------------------------------------------------------


def test_encoder_resolution():
    p = CraneParameters()
    dxi, dgam = encoder_resolution(p, 4096)
    assert dxi == pytest.approx(2 * math.pi * p.r_jp / 4096)
    assert dgam == pytest.approx(2 * math.pi / 4096)
    for bad in (1, 0, -4096, 4096.5, True, (4096,), (4096, 1), "4096"):
        with pytest.raises(ValueError, match="counts"):
            encoder_resolution(p, bad)
    # per axis, (trolley, swing); None reads an axis exactly
    assert encoder_resolution(p, (65536, None)) == (2 * math.pi * p.r_jp / 65536, 0.0)
    assert encoder_resolution(p, (None, 16384)) == (0.0, 2 * math.pi / 16384)
    assert encoder_resolution(p, None) == (0.0, 0.0)
    assert encoder_resolution(p, (4096, 4096)) == encoder_resolution(p, 4096)


def test_defaults_are_the_scenario_designs_and_counts_go_per_axis():
    scenario = paper_scenario(horizon=0.05, n_points=11)
    lpv, _ = scheduled_design(scenario)
    smrac = scheduled_mrac_design(scenario)
    explicit = simulate_sampled(scenario, "scheduled", lpv, smrac, counts=(4096, 4096))
    continuous = simulate_sampled(scenario, adaptation="continuous")
    assert continuous.hinf is lpv and continuous.mrac is smrac
    np.testing.assert_array_equal(continuous.outputs, explicit.outputs)
    # by default the MRAC around the scenario's gain is sized for the observer's noise
    default = simulate_sampled(scenario)
    setup, observer = sampled_designs(scenario)
    assert default.hinf is lpv and default.mrac is setup.mrac and default.mrac.lpv is lpv
    assert np.all(np.diag(default.mrac.Gamma) < np.diag(smrac.Gamma))  # adapts slower than the continuous law
    assert default.mrac.dead_zone >= DEFAULT_NOISE_MARGIN * adaptive_error_noise(default.mrac, observer)
    exact = simulate_sampled(scenario, counts=None, velocity="exact")
    assert exact.mrac is smrac  # no observer, no noise model: the scenario's MRAC
    np.testing.assert_array_equal(simulate_sampled(scenario, counts=(None, None), velocity="exact").outputs,
                                  exact.outputs)



def test_per_axis_counts_reach_each_axis_reading(monkeypatch):
    # (trolley, swing): each reading gets its own axis' resolution, None reads exactly (resolution 0)
    import crane_control.sampled as sampled_module

    seen = []

    def reading(value, resolution):
        seen.append(resolution)
        return encoder_reading(value, resolution)

    monkeypatch.setattr(sampled_module, "encoder_reading", reading)
    scenario = paper_scenario(horizon=0.005, n_points=2)
    crane = scenario.crane
    for counts, expected in (((None, 4096), (0.0, 2 * math.pi / 4096)),
                             ((65536, None), (2 * math.pi * crane.r_jp / 65536, 0.0))):
        seen.clear()
        simulate_sampled(scenario, counts=counts, velocity="exact", engine="python")
        assert len(seen) == 2 * 6 and set(zip(seen[::2], seen[1::2], strict=True)) == {expected}


def test_per_axis_counts_reach_the_compiled_loop(monkeypatch):
    import crane_control.kernel.sampled_loop as loop_module

    seen = []
    run = loop_module.run_sampled

    def spy(*args):
        seen.append(args[29:31])  # res_xi, res_gamma (then delay, noise)
        return run(*args)

    monkeypatch.setattr(loop_module, "run_sampled", spy)
    scenario = paper_scenario(horizon=0.005, n_points=2)
    crane = scenario.crane
    for counts, expected in (((None, 4096), (0.0, 2 * math.pi / 4096)),
                             ((65536, None), (2 * math.pi * crane.r_jp / 65536, 0.0))):
        seen.clear()
        simulate_sampled(scenario, counts=counts, velocity="exact")
        assert seen == [expected]


def test_encoder_reading_is_the_floor_to_the_count(rng):
    # a power-of-two count size: every product and quotient is exact, so the count is the rational floor
    delta = 2.0**-10
    values = np.concatenate([rng.uniform(-0.5, 0.5, 1000), np.arange(-50, 51) * delta,
                             np.arange(-50, 51) * delta - 2.0**-40])
    for v in values:
        count = math.floor(Fraction(float(v)) / Fraction(delta))
        assert encoder_reading(float(v), delta) == count * delta
    # the encoder's count size: an integer number of counts, never above the value, less than a count below
    delta = 2 * math.pi / 4096
    for v in np.concatenate([rng.uniform(-0.5, 0.5, 1000), np.arange(-50, 51) * delta]):
        reading = encoder_reading(float(v), delta)
        n = round(reading / delta)
        assert reading == n * delta and reading <= v < reading + delta
    assert encoder_reading(0.123, 0.0) == 0.123  # resolution 0: exact
    with pytest.raises(ValueError, match="resolution"):
        encoder_reading(0.1, -1e-3)


# ---------------------------------------------------------------------------------------------
# the velocity observer
# ---------------------------------------------------------------------------------------------


def test_observer_gain_is_the_stationary_kalman_filter(observer):
    G = np.zeros((5, 2))
    G[4, 0] = G[3, 1] = 1.0
    C = observer.C
    for i in (0, observer.lengths.size // 2, observer.lengths.size - 1):
        Phi, P = observer.Phi[i], observer.P[i]
        # the prediction covariance solves the filter DARE (its residual, relative to P)
        Q = G @ observer.QN @ G.T
        S = C @ P @ C.T + observer.RN
        residual = Phi @ P @ Phi.T - Phi @ P @ C.T @ np.linalg.solve(S, C @ P @ Phi.T) + Q - P
        assert np.abs(residual).max() < 1e-9 * np.abs(P).max()
        # and agrees with python-control's Kalman design (another Riccati solver, SLICOT's)
        _, P_ct, _ = ct.dlqe(Phi, G, C, observer.QN, observer.RN)
        np.testing.assert_allclose(P, P_ct, rtol=0, atol=1e-5 * np.abs(P).max())
        P_ref = P
        M_ref = P_ref @ C.T @ np.linalg.inv(C @ P_ref @ C.T + observer.RN)
        np.testing.assert_allclose(observer.M[i], M_ref, rtol=1e-9, atol=0)
        # its error dynamics are those of the Kalman predictor, eig(Φ - Φ M C), and stable
        z = observer.poles(observer.lengths[i])
        z_ref = np.linalg.eigvals(Phi - Phi @ M_ref @ C)
        np.testing.assert_allclose(np.sort_complex(z), np.sort_complex(z_ref), rtol=1e-6, atol=1e-9)
        assert np.abs(z).max() < 1.0
    # the measurement noise is the variance of a uniform quantisation error
    np.testing.assert_allclose(np.diag(observer.RN), np.square(observer.resolution) / 12.0)


def test_observer_error_converges_on_the_noiseless_linear_model(observer, rng):
    l = float(observer.lengths[7])  # a grid length: the model and the observer's matrices coincide there
    Phi, Gam, M = observer.matrices(l)
    np.testing.assert_array_equal(Phi, observer.Phi[7])
    z = np.array([0.01, 0.02, 0.1, -0.3, 0.5])  # true state: position, angle, velocities, disturbance [A]
    z_pred = np.zeros(5)                        # the observer starts at rest, knowing nothing
    E = (np.eye(5) - M @ observer.C) @ Phi
    rho = np.abs(observer.poles(l)).max()
    n = int(math.ceil(math.log(1e-9) / math.log(rho)))  # samples for the slowest mode to decay by 1e9
    e0 = None
    Ek = np.eye(5)
    for _ in range(n):
        z_filt = observer.correct(z_pred, observer.C @ z, l)
        e = z - z_filt
        if e0 is None:
            e0 = e
        else:  # filtered error e_k|k = ((I - M C) Φ)^k e_0|0, exactly (linear, noiseless)
            Ek = E @ Ek
            np.testing.assert_allclose(e, Ek @ e0, atol=1e-12 + 1e-9 * np.abs(e0).max())
        u = rng.normal()
        z = Phi @ z + Gam[:, 0] * u
        z_pred = observer.predict(z_filt, u, l)
    # the slowest error mode decays as the largest pole says
    assert np.abs(e).max() < 1e-7 * np.abs(e0).max()


def test_observer_is_scheduled_on_the_rope_length(observer):
    # between grid lengths the interpolated gain is close to the design at that length, and stable
    for l in (0.113, 0.39, 0.687):
        exact = design_velocity_observer(CraneParameters(), (l, l + 1e-3), 1e-3, n_lengths=2,
                                         swing_noise=observer.QN[1, 1] / observer.Ts)
        Phi, Gam, M = observer.matrices(l)
        np.testing.assert_allclose(Phi, exact.Phi[0], rtol=0, atol=2e-5)
        np.testing.assert_allclose(M, exact.M[0], rtol=0.02, atol=1e-6 * np.abs(exact.M[0]).max())
        assert np.abs(observer.poles(l)).max() < 1.0
    # outside the grid it holds the end matrices
    np.testing.assert_array_equal(observer.matrices(0.01)[0], observer.Phi[0])
    np.testing.assert_array_equal(observer.matrices(5.0)[2], observer.M[-1])


def test_observer_bad_input():
    p = CraneParameters()
    with pytest.raises(ValueError, match="Ts"):
        design_velocity_observer(p, (0.1, 0.7), 0.0)
    with pytest.raises(ValueError, match="resolution"):
        design_velocity_observer(p, (0.1, 0.7), 1e-3, (0.0, 1e-3))
    with pytest.raises(ValueError, match="force_noise"):
        design_velocity_observer(p, (0.1, 0.7), 1e-3, force_noise=-1.0)
    with pytest.raises(ValueError, match="n_lengths"):
        design_velocity_observer(p, (0.1, 0.7), 1e-3, n_lengths=1)
    with pytest.raises(ValueError, match="l_range"):
        design_velocity_observer(p, (0.7, 0.1), 1e-3)


# ---------------------------------------------------------------------------------------------
# the sampled loop
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def continuous_scheduled(scheduled):
    """The continuous-time scheduled loop of the same blocks, smooth friction, 0.8 s: ``(scenario, x_p)``.

    One tight run, the reference of both adaptation steps.
    """
    scenario = paper_scenario(horizon=0.8, friction="smooth", n_points=161)
    d, m = scheduled
    loop = closed_loop(scenario, "scheduled", hinf=d, mrac=m)
    ref = ct.input_output_response(loop, scenario.timepts, 0.0, initial_state(loop, scenario),
                                   solve_ivp_kwargs={"rtol": 1e-9, "atol": 1e-11, "max_step": 1e-3})
    return scenario, np.asarray(ref.outputs["x_p"])


@pytest.mark.slow
@pytest.mark.xdist_group("sampled_scheduled")
@pytest.mark.parametrize("step", ["semi-implicit", "explicit"])
def test_sampled_scheduled_loop_converges_to_the_continuous_loop(scheduled, continuous_scheduled, step):
    scenario, x_ref = continuous_scheduled
    d, m = scheduled
    errors = []
    # Ts = 4 ms and 2 ms rather than 2 ms and 1 ms (half the samples): the ZOH error halves with Ts on either
    # pair (ratio 0.50 on both), and at 2 ms it is already half the 1 % bound
    for Ts in (4e-3, 2e-3):
        r = simulate_sampled(scenario, "scheduled", d, m, Ts=Ts, counts=None, velocity="exact",
                             adaptation_step=step)
        assert isinstance(r, CraneResponse) and r.success, r.message
        assert r.engine == "sampled_fast" and r.method == "scheduled"
        assert np.all(np.isnan(r.friction_mode)) and r.switch_times.size == 0  # smooth friction has no modes
        x = np.interp(scenario.timepts, r.time, r.outputs["x_p"])
        errors.append(float(np.abs(x - x_ref).max()))
    assert errors[1] < 0.7 * errors[0]  # first order in Ts
    assert errors[1] < 0.01 * np.abs(x_ref).max()


@pytest.mark.slow
def test_sampled_proposed_loop_approaches_simulate_blocks():
    scenario = paper_scenario(horizon=0.8, friction="smooth", n_points=161)
    ref = simulate(scenario, "proposed", engine="blocks")
    hinf, mrac = scenario.designs()
    x_ref = np.asarray(ref.outputs["x_p"])
    errors = []
    for Ts in (2e-3, 1e-3):
        r = simulate_sampled(scenario, "proposed", hinf, mrac, Ts=Ts, counts=None, velocity="exact")
        assert r.success, r.message
        errors.append(float(np.abs(np.interp(ref.time, r.time, r.outputs["x_p"]) - x_ref).max()))
    assert errors[1] < 0.7 * errors[0]
    assert errors[1] < 0.01 * np.abs(x_ref).max()


@pytest.mark.slow
def test_semi_implicit_step_removes_the_chatter_of_the_explicit_one(scheduled):
    # the paper's Γ at 1 kHz with exact measurements: the explicit step's weight/error loop grows from about
    # 0.9 s on (39 A by 1.0 s, 205 A by 1.2 s), the semi-implicit one stays at the continuous loop's 2.1 A;
    # 1.0 s holds the onset with a factor 4 over the 10 A bound
    scenario = paper_scenario(horizon=1.0)
    d, m = scheduled
    peaks = {step: np.nanmax(np.abs(simulate_sampled(scenario, "scheduled", d, m, counts=None, velocity="exact",
                                                     adaptation_step=step).outputs["I_t"]))
             for step in ("semi-implicit", "explicit")}
    assert peaks["semi-implicit"] < 2.5
    assert peaks["explicit"] > 10.0


def test_bad_input_is_refused(scheduled, observer):
    scenario = paper_scenario(horizon=0.01)
    d, m = scheduled
    for Ts in (0.0, -1e-3, math.nan):
        with pytest.raises(ValueError, match="Ts"):
            simulate_sampled(scenario, "scheduled", d, m, Ts=Ts)
    for counts in (0, -1, 1, 10.5):
        with pytest.raises(ValueError, match="counts"):
            simulate_sampled(scenario, "scheduled", d, m, counts=counts)
    with pytest.raises(ValueError, match="velocity"):
        simulate_sampled(scenario, "scheduled", d, m, velocity="kalman")
    with pytest.raises(ValueError, match="adaptation_step"):
        simulate_sampled(scenario, "scheduled", d, m, adaptation_step="implicit")
    with pytest.raises(ValueError, match="tau_v"):
        simulate_sampled(scenario, "scheduled", d, m, velocity="difference", tau_v=-1.0)
    with pytest.raises(ValueError, match="method"):
        simulate_sampled(scenario, "conventional", d, m)
    with pytest.raises(TypeError, match="ScheduledMracDesign"):
        simulate_sampled(scenario, "scheduled", d, scenario.designs()[1])  # the constant-gain MRAC
    for counts in ((4096,), (4096, 4096, 4096), (4096, 1), (None, 2.5), "4096"):
        with pytest.raises(ValueError, match="counts"):
            simulate_sampled(scenario, "scheduled", d, m, counts=counts)
    with pytest.raises(TypeError, match="proposed"):
        simulate_sampled(scenario, "proposed", d, m)
    with pytest.raises(TypeError, match="VelocityObserver"):
        simulate_sampled(scenario, "scheduled", d, m, observer="kalman")
    with pytest.raises(ValueError, match="designed for Ts"):
        simulate_sampled(scenario, "scheduled", d, m, Ts=2e-3, observer=observer)
    assert isinstance(observer, VelocityObserver)
    with pytest.raises(ValueError, match="engine"):
        simulate_sampled(scenario, "scheduled", d, m, engine="blocks")
    with pytest.raises(ValueError, match="LSODA"):
        simulate_sampled(dataclasses.replace(scenario, method="LSODA"), "scheduled", d, m)


@pytest.mark.slow
def test_a_diverging_sampled_loop_reports_failure(scheduled):
    # a gain of the wrong sign drives the trolley away: success=False with the reason, not an exception
    scenario = paper_scenario(horizon=3.0)
    d, m = scheduled
    bad = dataclasses.replace(d, Y_scaled=d.Y_scaled.scale(-1.0))  # X(l), and so P(l) = X(l)^-1, unchanged
    r = simulate_sampled(scenario, "scheduled", bad, dataclasses.replace(m, lpv=bad), counts=None, velocity="exact")
    assert not r.success and "sampled scheduled" in r.message
    assert np.isnan(r.outputs["x_p"][-1])


@pytest.mark.slow
def test_exact_friction_modes_switches_and_estimates_are_recorded(scheduled):
    scenario = paper_scenario(horizon=0.6)
    d, m = scheduled
    r = simulate_sampled(scenario, "scheduled", d, m, counts=4096)  # encoders, the observer
    assert r.success, r.message
    assert set(np.unique(r.friction_mode)) <= {-1.0, 0.0, 1.0}
    assert r.friction_mode[0] == 0.0 and np.any(r.friction_mode != 0.0)  # starts stuck, breaks away
    # every change of mode between samples is among the recorded switches, in order
    changes = np.count_nonzero(np.diff(r.friction_mode))
    assert 1 <= changes <= r.switch_times.size == r.switch_modes.size
    assert np.all(np.diff(r.switch_times) >= 0)
    assert set(r.switch_modes) <= {-1, 0, 1}
    # the observer's trolley velocity follows the true one to well below a count per sample (9.7 mm/s)
    moving = r.time > 0.2
    err = r.outputs["xi_dot_hat"][moving] - r.outputs["xi_dot"][moving]
    assert np.sqrt(np.mean(err**2)) < 0.01 * np.abs(r.outputs["xi_dot"][moving]).max()


# ---------------------------------------------------------------------------------------------
# the compiled loop (engine="fast") against the Python one
# ---------------------------------------------------------------------------------------------


def test_compiled_matrix_exponential_is_scipys(rng):
    import scipy.linalg as sla

    E, out = np.zeros((9, 6, 6)), np.zeros((6, 6))
    for scale in (1e-3, 0.3, 3.0, 10.0):  # no scaling, and up to 4 squarings
        A = rng.standard_normal((6, 6)) * scale
        expm_pade13(A, E, out)
        ref = sla.expm(A)
        # both are backward stable; exp's conditioning grows with ‖A‖ (3e-16 relative at 0.3, 1e-13 at 10)
        assert np.abs(out - ref).max() <= 1e-12 * np.abs(ref).max()




def _first_reading_flip(fast, slow, resolution):
    """The first sample at which the two runs' encoder readings differ (None: never), from their true positions."""
    flips = []
    for name, res in zip(("xi", "gamma"), resolution, strict=True):
        a, b = fast.outputs[name], slow.outputs[name]
        if res == 0:
            continue
        ra = np.array([encoder_reading(v, res) if np.isfinite(v) else np.nan for v in a])
        rb = np.array([encoder_reading(v, res) if np.isfinite(v) else np.nan for v in b])
        differ = np.flatnonzero(ra != rb)
        if differ.size:
            k = int(differ[0])
            # a flip of one count from a sub-nanometre difference: the position sat on a count boundary
            assert abs(a[k] - b[k]) < 1e-9
            assert min(abs(a[k] - round(a[k] / res) * res), abs(b[k] - round(b[k] / res) * res)) < 1e-9
            flips.append(k)
    return min(flips) if flips else None


PIN_CASES = {
    # the observer on 4096-count encoders, exact stick-slip (breakaway, hoisting), semi-implicit step
    "scheduled_encoders": (dict(horizon=1.2), dict(method="scheduled", counts=4096)),
    # the paper's method, exact velocities, the explicit step (25 friction switches in 1.2 s)
    "proposed_explicit": (dict(horizon=1.2),
                          dict(method="proposed", counts=None, velocity="exact", adaptation_step="explicit")),
    # a design that integrates the trolley's error (tracked="trolley"): the integrator and the reference model; on
    # a load heavier than the design's, with the hoist servo's integral action (its state follows the crane's)
    "proposed_trolley": (dict(horizon=1.2, hinf_options={"tracked": "trolley"}, crane=CraneParameters(m_p=0.779),
                              design_crane=CraneParameters(), hoist_omega_i=5.0),
                         dict(method="proposed", counts=4096)),
    # a sensor a sample late with noise before its counts: the measurement model on both engines
    "delayed_noisy": (dict(horizon=0.8),
                      dict(method="scheduled", counts=(65536, 16384), delay=1, noise=(2e-6, 2e-4), seed=7)),
    # the terminal mode (stopping.py): a trolley stuck after the transfer, a shaped pulse pair and a learnt width
    "terminal_pulses": (dict(horizon=4.0), dict(method="scheduled", counts=4096, Ts=4e-3)),
    # a regularised friction law (no modes), the backward difference of exact readings (on quantised ones the
    # difference's loop amplifies a 1e-15 discrepancy by 1e7 in 0.6 s: no two implementations stay within 1e-9)
    "smooth_difference": (dict(horizon=0.6, friction="smooth"),
                          dict(method="scheduled", counts=None, velocity="difference")),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(PIN_CASES))
def test_fast_engine_is_pinned_to_the_python_path(case):
    scenario_kw, kw = PIN_CASES[case]
    scenario = paper_scenario(**scenario_kw)
    fast = simulate_sampled(scenario, engine="fast", **kw)
    slow = simulate_sampled(scenario, engine="python", **kw)
    assert fast.success and slow.success, (fast.message, slow.message)
    assert (fast.engine, slow.engine) == ("sampled_fast", "sampled")
    assert fast.output_labels == slow.output_labels == list(SAMPLED_OUTPUTS)
    np.testing.assert_array_equal(fast.time, slow.time)
    dxi, dgam = encoder_resolution(scenario.crane, kw["counts"])  # the flips are judged on the noisy readings too
    # quantised readings are discontinuous: the runs agree until one lands on the other side of a count boundary
    # from a sub-nanometre difference (asserted), and from then on only statistically
    k = _first_reading_flip(fast, slow, (dxi, dgam))
    upto = slice(None) if k is None else slice(0, k + 1)
    assert np.abs(fast.outputs["x_p"][upto] - slow.outputs["x_p"][upto]).max() <= 1e-9
    for name in SAMPLED_OUTPUTS:
        a, b = fast.outputs[name][upto], slow.outputs[name][upto]
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-9 * max(1.0, np.abs(b).max()), err_msg=name)
    np.testing.assert_array_equal(np.isnan(fast.friction_mode), np.isnan(slow.friction_mode))
    if k is None:
        np.testing.assert_array_equal(fast.friction_mode, slow.friction_mode)
        assert list(fast.switch_modes) == list(slow.switch_modes)
        np.testing.assert_allclose(fast.switch_times, slow.switch_times, rtol=0.0, atol=1e-9)
    assert k is None  # these runs meet no count boundary: every sample and switch is pinned
    if scenario.friction == "exact":
        assert fast.switch_times.size >= 1
    if case == "terminal_pulses":  # the mode ran: pulses, waits and holds, at the same samples on both engines
        assert {1.0, 2.0, 3.0} <= set(np.unique(fast.outputs["stop_mode"]))



# ---------------------------------------------------------------------------------------------
# the observer's noise model and the adaptation sized for it
# ---------------------------------------------------------------------------------------------


def test_observer_gain_is_python_controls_kalman_filter_at_frozen_l(observer):
    # ct.dlqe's SLICOT solver on the same discrete model (its accuracy on this badly scaled problem is about 1e-6)
    G = np.zeros((5, 2))
    G[4, 0] = G[3, 1] = 1.0
    for i in (0, observer.lengths.size // 2, observer.lengths.size - 1):
        L, P, _ = ct.dlqe(observer.Phi[i], G, observer.C, observer.QN, observer.RN)
        np.testing.assert_allclose(P, observer.P[i], rtol=1e-4, atol=1e-4 * np.abs(observer.P[i]).max())
        # dlqe's gain is the predictor's, x̂⁺ = Φ x̂ + L (y - C x̂): L = Φ M with the filter's M = P Cᵀ (C P Cᵀ + R)⁻¹
        ref = observer.Phi[i] @ observer.M[i]
        np.testing.assert_allclose(np.asarray(L), ref, rtol=1e-4, atol=1e-4 * np.abs(ref).max())


def test_filtered_covariance_and_slowest_rate(observer):
    i = 3
    l = float(observer.lengths[i])
    Pf = observer.filtered_covariance(l)
    # the Joseph form of the update gives the same covariance: (I - MC) P (I - MC)ᵀ + M R Mᵀ
    IMC = np.eye(5) - observer.M[i] @ observer.C
    joseph = IMC @ observer.P[i] @ IMC.T + observer.M[i] @ observer.RN @ observer.M[i].T
    np.testing.assert_allclose(Pf, joseph, rtol=1e-6, atol=1e-9 * np.abs(joseph).max())
    rates = [(-np.log(np.abs(observer.poles(float(x))))).min() / observer.Ts for x in observer.lengths]
    assert observer.slowest_rate() == pytest.approx(min(rates), rel=1e-12)


def test_prediction_carries_the_hoisting_term(observer, rng):
    z, u, l, l_dot = rng.normal(size=5), 0.3, 0.4, -0.25
    Phi, Gam, _ = observer.matrices(l)
    expected = Phi @ z + Gam[:, 0] * u + Gam[:, 1] * (-2.0 * l_dot * z[3] / l)
    np.testing.assert_allclose(observer.predict(z, u, l, l_dot), expected, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(observer.predict(z, u, l), Phi @ z + Gam[:, 0] * u + Gam[:, 1] * (-0.0))
    # the second input is a swing acceleration held over the sample: its ZOH column, against a fine Euler sum
    A, _, _ = sampled_module_observer_model(l)
    steps = 2000
    h = observer.Ts / steps
    x = np.zeros(5)
    for _ in range(steps):
        x = x + h * (A @ x + np.array([0.0, 0.0, 0.0, 1.0, 0.0]))
    np.testing.assert_allclose(Gam[:, 1], x, rtol=1e-3, atol=1e-12)


def sampled_module_observer_model(l):
    import crane_control.sampled as sampled_module

    return sampled_module._observer_model(CraneParameters(), l)


def test_noise_aware_mrac_is_slower_than_the_observer_and_above_its_noise(scheduled, observer):
    d, _ = scheduled
    hinf, _ = paper_scenario().designs()
    constant = noise_aware_mrac(hinf, observer)
    assert constant.adaptation_time == pytest.approx(2.0 / observer.slowest_rate(), rel=1e-12)
    assert constant.check().passed
    smrac = noise_aware_mrac(d, observer)
    assert smrac.dead_zone >= 3.0 * adaptive_error_noise(smrac, observer)
    assert smrac.certificate.check().passed
    with pytest.raises(ValueError, match="noise_margin"):
        noise_aware_mrac(hinf, observer, noise_margin=0.0)
    with pytest.raises(TypeError, match="VelocityObserver"):
        noise_aware_mrac(hinf, "kalman")


def test_measurement_model_delays_and_perturbs_the_readings(monkeypatch):
    import crane_control.sampled as sampled_module

    seen = []

    def reading(value, resolution):
        seen.append(value)
        return encoder_reading(value, resolution)

    monkeypatch.setattr(sampled_module, "encoder_reading", reading)
    scenario = paper_scenario(horizon=0.3, n_points=11)
    r = simulate_sampled(scenario, counts=None, velocity="exact", delay=2, engine="python")
    xi = np.array(seen[0::2])
    # the reading at sample k is the position at k - 2 (the first sample's before that)
    np.testing.assert_array_equal(xi[2:], r.outputs["xi"][:-2])
    np.testing.assert_array_equal(xi[:2], r.outputs["xi"][:1].repeat(2))
    seen.clear()
    noisy = simulate_sampled(scenario, counts=None, velocity="exact", noise=(1e-3, 0.0), seed=3, engine="python")
    drawn = np.random.default_rng(3).standard_normal((noisy.time.size, 2))[:, 0] * 1e-3
    np.testing.assert_allclose(np.array(seen[0::2]) - noisy.outputs["xi"], drawn, rtol=0, atol=1e-15)
    for bad in (-1, 0.5, True):
        with pytest.raises(ValueError, match="delay"):
            simulate_sampled(scenario, delay=bad)
    for bad in (-1.0, (1e-3, 1e-3, 1e-3), math.nan, "x"):
        with pytest.raises(ValueError, match="noise"):
            simulate_sampled(scenario, noise=bad)
