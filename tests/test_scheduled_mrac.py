"""Tests of the MRAC around the scheduled gain (scheduled_mrac.py).

Checked against: eigenvalues of the printed rate-bounded inequality on a dense
grid (and its failure for a larger decay), the explicit 8x8 Theorem 2 matrix,
the LpvDesign's own K(l) and X(l), finite differences, and the paper-scenario
targets with exact stick-slip friction (slow).
"""

from __future__ import annotations

import dataclasses

import control as ct
import cvxpy as cp
import numpy as np
import pytest

from crane_control.blocks import scheduled_adaptive_law, scheduled_gain, scheduled_reference_model
from crane_control.gains import ServoGain
from crane_control.hybrid import simulate_hybrid
from crane_control.linear import servo_matrices
from crane_control.lpv import design_lpv
from crane_control.methods import closed_loop_outputs
from crane_control.metrics import metrics
from crane_control.scenario import paper_scenario
from crane_control.scheduled_mrac import ScheduledMracDesign, design_scheduled_mrac
from crane_control.simulate import closed_loop, initial_state, simulate


@pytest.fixture(scope="module")
def lpv_design():
    return design_lpv(certify=False)


@pytest.fixture(scope="module")
def smrac(lpv_design):
    return design_scheduled_mrac(lpv_design)


def test_certificate_rechecks_and_can_fail(smrac):
    cert = smrac.certificate
    assert cert.decay == pytest.approx(smrac.lpv.decay, rel=2e-3)
    assert cert.decay_sos >= cert.decay * (1 - 1e-6)
    res = cert.check(800, 100, seed=3)
    assert res.passed, res
    decay = res.parts[0]
    assert cert.decay < decay.worst <= cert.decay_sos * (1 + 1e-3)  # a grid cannot beat the exact proof
    assert decay.grid.shape == (1600, 2) and abs(decay.where["l_dot"]) == cert.rate_bound
    assert res.parts[2].grid.shape == (100, 2) and res.parts[2].worst < 1e-9  # the cancellation
    assert smrac.check(800, 100, seed=3).worst == res.worst  # the design's check is its certificate's
    # a decay rate above the SOS maximum is refuted by the grid
    too_fast = dataclasses.replace(cert, decay=1.2 * cert.decay_sos)
    refuted = too_fast.check(400, 5)
    assert not refuted.passed and refuted.worst < too_fast.decay and "FAILED" in str(refuted)


def test_rate_term_is_the_derivative_of_P(smrac):
    for l in (0.12, 0.41, 0.68):
        h = 1e-6
        fd = (smrac.P(l + h) - smrac.P(l - h)) / (2 * h)
        np.testing.assert_allclose(smrac.dP(l), fd, rtol=1e-5, atol=1e-6 * np.abs(smrac.P(l)).max())


def test_no_common_P_exists_for_the_scheduled_family(smrac):
    # eq. (23) on a grid of frozen A_rm(l) (a relaxation of "for every l") is already infeasible
    P = cp.Variable((5, 5), symmetric=True)
    S = np.diag([0.26, 1.0, 1.6, 6.1, 0.043])  # units, for conditioning
    cons = [P >> np.eye(5)]
    for l in np.linspace(*smrac.l_range, 30):
        A = np.linalg.solve(S, smrac.A_rm(l) @ S)
        cons.append((P @ A + A.T @ P) / 2 << -1e-6 * np.eye(5))
    prob = cp.Problem(cp.Minimize(0), cons)
    prob.solve(solver="CLARABEL")
    assert prob.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE)
    # while P(l) is genuinely rope-length dependent
    assert np.linalg.norm(smrac.P(0.1) - smrac.P(0.7)) > 0.1 * np.linalg.norm(smrac.P(0.4))


def test_coefficient_arrays_reproduce_K_and_PB(smrac, rng):
    c = smrac.coefficients()
    for l in rng.uniform(0.1, 0.7, 5):
        X = sum(Xk * l**k for k, Xk in zip(c["powers"], c["X"], strict=True))
        Y = sum(Yk * l**k for k, Yk in zip(c["powers"], c["Y"], strict=True))
        np.testing.assert_allclose(X, smrac.lpv.X(l), rtol=1e-10, atol=1e-12 * np.abs(X).max())
        np.testing.assert_allclose(np.linalg.solve(X.T, Y.T).T, smrac.K(l), rtol=1e-8)
        B = np.array([[0.0], [0.0], [c["b0"]], [c["b0"] / l], [0.0]])
        np.testing.assert_allclose(B, servo_matrices(smrac.crane, l)[1], rtol=1e-12)
        np.testing.assert_allclose(np.linalg.solve(X, B), smrac.PB(l), rtol=1e-8)


def test_reference_model_block_is_A_rm(smrac, rng):
    blk = scheduled_reference_model(smrac)
    assert list(blk.input_labels) == ["r", "l"]
    assert list(blk.state_labels) == [f"x_r[{i}]" for i in range(5)]
    for l in (0.15, 0.55):
        x, r = rng.normal(size=5), 0.3
        dx = blk.dynamics(0.0, x, [r, l])
        e5 = np.zeros(5)
        e5[4] = r
        np.testing.assert_allclose(dx, smrac.A_rm(l) @ x + e5, rtol=1e-9, atol=1e-9)
    with pytest.raises(KeyError, match="refmodel_"):
        blk.dynamics(0.0, np.zeros(5), [0.0, 0.3], {"refmodel_x": 1.0})


def test_adaptive_law_block_is_eq_22_with_P_of_l_and_the_dead_zone(smrac, rng):
    blk = scheduled_adaptive_law(smrac)
    assert list(blk.output_labels) == ["u_ad", "W_hat[0]", "W_hat[1]", "W_hat[2]"]
    g = np.diag(smrac.Gamma)
    l = 0.33
    x_s = rng.normal(size=5) * 1e-2
    e = rng.normal(size=5)
    x_r = x_s + e
    W = rng.normal(size=3)
    f = smrac.f_cv
    phi = np.array([-abs(x_s[4]) * np.tanh(f * smrac.crane.k_tj * x_s[4]), -np.tanh(f * x_s[2]), -x_s[2]])
    s = float((e @ smrac.P(l) @ servo_matrices(smrac.crane, l)[1])[0])
    u = np.concatenate([x_s, x_r, [l]])
    np.testing.assert_allclose(blk.dynamics(0.0, W, u), -g * phi * s - smrac.sigma * W, rtol=1e-8)  # ||e|| >> e_0
    np.testing.assert_allclose(blk.output(0.0, W, u)[0], W @ phi, rtol=1e-12)
    full = -g * phi * s - smrac.sigma * W
    # inside the dead zone adaptation stops and the weights leak at the certified decay rate
    unit = e / np.sqrt(e @ smrac.P(l) @ e)
    u_in = np.concatenate([x_s, x_s + 0.5 * smrac.dead_zone * unit, [l]])
    np.testing.assert_allclose(blk.dynamics(0.0, W, u_in), -smrac.lpv.decay * W, rtol=1e-12)
    # between e_0 and 2 e_0 the law blends linearly in ||e_t||_P
    e_mid = 1.5 * smrac.dead_zone * unit
    s_mid = float((e_mid @ smrac.P(l) @ servo_matrices(smrac.crane, l)[1])[0])
    blend = 0.5 * (-g * phi * s_mid - smrac.sigma * W) - 0.5 * smrac.lpv.decay * W
    np.testing.assert_allclose(blk.dynamics(0.0, W, np.concatenate([x_s, x_s + e_mid, [l]])), blend, rtol=1e-8)
    # and with the dead zone switched off it is eq. (22) everywhere
    np.testing.assert_allclose(blk.dynamics(0.0, W, u, {"mrac_dead_zone": 0.0}), full, rtol=1e-8)
    with pytest.raises(KeyError, match="mrac_"):
        blk.dynamics(0.0, W, u, {"mrac_gamma": 1.0})


def test_gain_only_loop_is_the_conventional_loop_with_the_scheduled_block(lpv_design, rng):
    # closed_loop("scheduled_hinf") pinned to the conventional loop with its gain block replaced, and its
    # u_rc to the design's own K(l) x_s
    scenario = paper_scenario()
    ref = closed_loop(scenario, method="conventional", friction="smooth", hinf=ServoGain(lpv_design.K(0.4)))
    outputs = list(ref.output_labels)
    blocks = [b for b in ref.syslist if b.name != "hinf"] + [scheduled_gain(lpv_design)]
    pinned = ct.interconnect(blocks, inplist=[], outlist=["servo.x_s[4]" if s == "x_e" else s for s in outputs],
                             outputs=outputs, warn_duplicate=False)
    loop = closed_loop(scenario, "scheduled_hinf", friction="smooth", hinf=lpv_design)
    assert list(loop.output_labels) == outputs and list(loop.state_labels) == list(pinned.state_labels)
    assert loop.mrac is None
    states = ["crane_xi", "crane_gamma", "crane_xi_dot", "crane_gamma_dot", "servo_x_e"]
    for _ in range(3):
        x = initial_state(loop, scenario) + 1e-2 * rng.normal(size=loop.nstates)
        np.testing.assert_allclose(loop.dynamics(0.3, x, []), pinned.dynamics(0.3, x, []), rtol=1e-12)
        np.testing.assert_allclose(loop.output(0.3, x, []), pinned.output(0.3, x, []), rtol=1e-12)
        x_s = np.array([x[loop.find_state(s)] for s in states])
        u_rc = loop.output(0.3, x, [])[loop.find_output("u_rc")]
        np.testing.assert_allclose(u_rc, lpv_design.K(x[loop.find_state("crane_l")]) @ x_s, rtol=1e-8)


def test_scheduled_loop_declares_and_checks_block_parameters(lpv_design, smrac, rng):
    scenario = paper_scenario()
    loop = closed_loop(scenario, "scheduled", friction="smooth", mrac=smrac)
    assert list(loop.output_labels) == list(closed_loop_outputs("proposed"))
    assert {"mrac_Gamma", "mrac_dead_zone", "mrac_sigma_zone", "hoist_omega", "crane_m_p"} <= set(loop.params)
    x = initial_state(loop, scenario) + 1e-3 * rng.normal(size=loop.nstates)
    base = loop.dynamics(0.2, x, [])
    # another block's key and a user's own key are ignored by the adaptive law (and read by their owner)
    np.testing.assert_allclose(loop.dynamics(0.2, x, [], {"gain": 3.0}), base, rtol=1e-12)
    w = [loop.find_state(f"mrac_W_hat[{i}]") for i in range(3)]
    no_zone = loop.dynamics(0.2, x, [], {"mrac_dead_zone": 0.0, "mrac_sigma": 0.0})
    assert not np.allclose(no_zone[w], base[w])
    with pytest.raises(KeyError, match="mrac_gamma"):
        loop.dynamics(0.2, x, [], {"mrac_gamma": 1.0})
    with pytest.raises(ValueError, match="mrac_sigma_zone"):
        loop.dynamics(0.2, x, [], {"mrac_sigma_zone": -1.0})
    with pytest.raises(ValueError, match="friction"):
        closed_loop(scenario, "scheduled", friction="coulomb", mrac=smrac)
    with pytest.raises(TypeError, match="ScheduledMracDesign"):
        closed_loop(scenario, "scheduled", hinf=lpv_design, mrac=object())
    with pytest.raises(TypeError, match="ScheduledMracDesign"):
        scheduled_adaptive_law(lpv_design)
    with pytest.raises(TypeError, match="ScheduledMracDesign or LpvDesign"):
        scheduled_reference_model(object())


def test_bad_input_is_refused(lpv_design):
    with pytest.raises(TypeError, match="LpvDesign"):
        design_scheduled_mrac(object())
    with pytest.raises(ValueError, match="decay"):
        design_scheduled_mrac(dataclasses.replace(lpv_design, decay=None))
    with pytest.raises(ValueError, match="dead_zone"):
        design_scheduled_mrac(lpv_design, dead_zone=-1.0)
    with pytest.raises(ValueError, match="sigma"):
        design_scheduled_mrac(lpv_design, sigma=-0.1)


def test_design_type(smrac):
    assert isinstance(smrac, ScheduledMracDesign)
    assert "Gamma" in smrac.summary() and "alpha" in str(smrac.certificate)


def _after_settling(resp, m):
    """Switches and peak current after settling (crane_control.metrics) and the transfer's peak, recomputed."""
    current = np.asarray(resp.outputs["I_t"])
    during = resp.time < m["settling_time"]
    assert m["switches_after_settling"] == np.sum(resp.switch_times > m["settling_time"])
    return m["switches_after_settling"], m["peak_current_after_settling"], float(np.abs(current[during]).max())


@pytest.mark.slow
def test_paper_scenario_targets_of_the_scheduled_method(lpv_design, smrac):
    # scheduled H-inf + MRAC, exact stick-slip friction, 10 s: the "must hold". The run is the fast
    # engine's; the block path is pinned to it (same switches, x_p to 1e-9 m) over the transfer, the settling and
    # the first returns to stick by tests/test_kernel.py::test_baseline_runs_match_blocks[scheduled].
    scenario = paper_scenario()
    assert scenario.friction == "exact" and scenario.horizon == 10.0
    resp = simulate(scenario, "scheduled", mrac=smrac, engine="fast")
    m = metrics(resp, scenario)
    assert m["settling_time"] <= 2.5
    assert m["overshoot"] <= 0.010
    assert m["residual_swing"] <= 0.0021
    assert m["final_error"] <= 1e-4
    assert m["peak_current"] <= 3.0
    assert resp.success, resp.message
    l_dot = np.asarray(resp.outputs["l_dot"])
    assert np.abs(l_dot).max() <= smrac.rate_bound
    switches, peak_after, peak_transfer = _after_settling(resp, m)
    assert switches <= 10
    assert peak_after <= peak_transfer
    # the adaptation did act during the transfer (the dead zone is not simply "off")
    W = np.array([resp.outputs[f"W_hat[{i}]"] for i in range(3)])
    assert np.abs(W).max() > 0.1


@pytest.mark.slow
def test_without_the_dead_zone_the_loop_hunts(lpv_design):
    # the measured problem the dead zone removes: many switches after settling with plain eq. (22). The
    # whole 10 s run is the fast engine's (a block run of a hunting loop stops at every one of its
    # switches); the block path is pinned to it on the first 3.04 s, settling and the first hunts included.
    scenario = paper_scenario()
    plain = design_scheduled_mrac(lpv_design, dead_zone=None)
    resp = simulate(scenario, "scheduled", hinf=lpv_design, mrac=plain, engine="fast")
    m = metrics(resp, scenario)
    switches, peak_after, peak_transfer = _after_settling(resp, m)
    assert switches > 50
    short = scenario.replace(horizon=3.04, n_points=609)
    loop = closed_loop(short, "scheduled", mrac=plain)
    blocks = simulate_hybrid(loop, short.timepts, None, initial_state(loop, short), method=short.method,
                             rtol=short.rtol, atol=short.atol, max_step=short.max_step)
    early = resp.switch_times[resp.switch_times < 3.04]
    assert early.size > 5 and np.sum(early > m["settling_time"]) > 0
    np.testing.assert_array_equal(blocks.switch_modes, resp.switch_modes[:early.size])
    np.testing.assert_allclose(blocks.switch_times, early, rtol=0, atol=1e-6)


def test_direct_sos_decay_is_pinned_to_cvxpy(lpv_design, smrac):
    """The SOS decay LMI compiled for Clarabel (default) and built by cvxpy (reference) give the same decay."""
    ref = design_scheduled_mrac(lpv_design, backend="cvxpy")
    assert smrac.certificate.decay_sos == pytest.approx(ref.certificate.decay_sos, rel=1e-5)
    assert smrac.certificate.decay == ref.certificate.decay


def test_the_certificate_is_built_before_the_design_and_does_not_refer_to_it(smrac):
    cert = smrac.certificate
    # it holds the scheduled gain and the nominal crane it proves Theorem 2 for, not the design (no cycle)
    assert cert.lpv is smrac.lpv and cert.crane is smrac.crane
    assert not any(value is smrac for value in vars(cert).values())
    for l in (0.15, 0.5):
        np.testing.assert_array_equal(smrac.P(l), cert.P(l))
        np.testing.assert_array_equal(smrac.dP(l), cert.dP(l))
