"""The fused compiled kernel (crane_control.kernel) against the block path.

The kernel is a second implementation of the closed loop and of the
event-driven simulator, so it is pinned to the first: its right-hand side and
outputs to ``closed_loop(...).dynamics``/``output`` at random states, and whole runs
to ``simulate(engine="blocks")`` (same switching sequence, same trajectories).
"""

import _thread
import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
import warnings

import numba
import numpy as np
import pytest
from conftest import PAPER_BLOCKS

from crane_control import kernel as kn
from crane_control.baselines import lqr_integral_gain, zvd_reference, zvd_shaper
from crane_control.blocks import BasisMatrix, adaptive_law, reference_model, scheduled_adaptive_law
from crane_control.equations import pack_parameters
from crane_control.friction import ExactFrictionWarning
from crane_control.gains import ServoGain
from crane_control.hinf import design_hinf
from crane_control.kernel.loop import (
    dead_zone_rate,
    dead_zone_rate_factored,
    laurent_tracking_signal,
    scheduled_gain_at,
)
from crane_control.linear import servo_matrices
from crane_control.methods import METHODS as ALL_METHODS
from crane_control.methods import scheduled_design, scheduled_mrac_design
from crane_control.mrac import design_mrac
from crane_control.parameters import CraneParameters
from crane_control.references import PositionReference, RopeProfile, TransferReference
from crane_control.response import CraneResponse
from crane_control.scenario import paper_scenario
from crane_control.simulate import closed_loop, simulate

METHODS = ("proposed", "conventional")


@pytest.fixture(scope="module")
def scenario():
    return paper_scenario()


@pytest.fixture(scope="module")
def off_nominal():
    """A plant that differs from the design crane (masses and friction), with a perturbed reference."""
    p = CraneParameters().replace(m_p=0.55, m_t=0.93, f_s=2.6, f_c=2.0, f_v=5.1)
    return paper_scenario(crane=p, design_crane=CraneParameters(),
                          position_reference=PositionReference(r_final=0.45, rate=6.0),
                          rope=RopeProfile(l_start=0.5, l_end=0.3, t_start=0.2, duration=1.5))


def _y(resp, label):
    return resp.outputs[resp.output_labels.index(label)]


def _fmode(resp):
    """Friction mode of a response: the attribute, or the output row of a plain TimeResponseData."""
    if isinstance(resp, CraneResponse):
        return resp.friction_mode
    return _y(resp, "friction_mode")


def _signals(resp):
    return [s for s in resp.output_labels if s != "friction_mode"]


# ---------------------------------------------------------------------------
# structure and the fused right-hand side
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("method", METHODS)
def test_labels_match_closed_loop(scenario, method):
    sys_ = closed_loop(scenario, method)
    packed = kn.pack_loop(scenario, method)
    assert packed.state_labels == list(sys_.state_labels)
    assert packed.output_labels == list(sys_.output_labels)


@pytest.mark.parametrize("friction", ["exact", "karnopp", "smooth", "none"])
@pytest.mark.parametrize(("method", "law"), [("proposed", "sigma"), ("proposed", "emod"),
                                             ("proposed", "projection"), ("conventional", "sigma")])
def test_fused_rhs_matches_block_rhs(off_nominal, rng, method, friction, law):
    """At random states the fused rhs and outputs equal the interconnected blocks' (every mode)."""
    sc = off_nominal.replace(adaptive_law=law)
    sys_ = closed_loop(sc, method, friction=friction)
    packed = kn.pack_loop(sc, method, friction=friction)
    modes = ["stick", "slip+", "slip-", None] if friction == "exact" else [None]
    u = np.zeros(0)
    for mode in modes:
        params = {"crane_mode": mode} if friction == "exact" else {}
        for _ in range(20):
            x = _random_state(rng, sys_.nstates, mode)
            if mode != "stick" and friction == "karnopp" and rng.random() < 0.5:
                x[3] = 0.5 * sc.v_band * rng.uniform(-1, 1)  # inside the stick band
            if method == "proposed" and law == "projection":
                x[12:15] *= 0.1  # both sides of the projection boundary
            t = rng.uniform(0.0, 3.0)
            dx, F = kn.fused_rhs(packed, t, x, mode)
            y = kn.fused_outputs(packed, t, x, mode)
            with warnings.catch_warnings():
                # mode None deliberately evaluates the state-inferred exact law
                warnings.simplefilter("ignore", ExactFrictionWarning)
                ref_dx = sys_.dynamics(t, x, u, params)
                ref_out = sys_.output(t, x, u, params)
            np.testing.assert_allclose(dx, ref_dx, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(y, ref_out, rtol=1e-12, atol=1e-12)
            assert F == pytest.approx(ref_out[sys_.find_output("F_total")], rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("friction", ["exact", "karnopp", "smooth", "none"])
@pytest.mark.parametrize("method", ["proposed", "conventional", "scheduled"])
def test_stage_rhs_is_the_full_rhs_and_skips_F_total_only_in_slip(off_nominal, rng, method, friction):
    """The integrator's rhs (model_rhs) gives fused_rhs's derivatives bit for bit; F_total too, except in slip."""
    packed = kn.pack_loop(off_nominal, method, friction=friction)
    args = packed.args()
    modes = {"stick": 0, "slip+": 1, "slip-": -1} if friction == "exact" else {None: 2}
    for name, code in modes.items():
        for _ in range(20):
            x = _random_state(rng, packed.nstates, name)
            t = rng.uniform(0.0, 3.0)
            dx_full, F_full = kn.fused_rhs(packed, t, x, name)
            dx = np.empty(packed.nstates)
            F, ok = kn.loop.model_rhs(t, x, code, args, dx)
            assert ok
            np.testing.assert_array_equal(dx, dx_full)
            if name in ("slip+", "slip-"):
                assert np.isnan(F)
            else:
                assert F == F_full


def test_packing_follows_closed_loop_blocks(off_nominal):
    """The parameters the kernel hands each block are the ones closed_loop hands them."""
    sys_ = closed_loop(off_nominal, "proposed")
    packed = kn.pack_loop(off_nominal, "proposed")
    crane = next(s for s in sys_.syslist if s.name == "crane")
    ref = next(s for s in sys_.syslist if s.name == "refmodel")
    law = next(s for s in sys_.syslist if s.name == "mrac")
    np.testing.assert_array_equal(packed.Pc, crane.packed_params)
    np.testing.assert_array_equal(packed.K, np.asarray(sys_.hinf.K).ravel())
    np.testing.assert_array_equal(packed.PB, law.PB)
    assert packed.f_s == crane.crane_params.f_s
    assert packed.S[kn.S_KTJ] == law.crane_params.k_tj
    np.testing.assert_array_equal(packed.Pr, pack_parameters(ref.crane_params))


# ---------------------------------------------------------------------------
# whole runs against the block path
# ---------------------------------------------------------------------------
def _random_state(rng, n, mode):
    """A random loop state: the rope in (0.12, 0.7) m, the trolley at rest in stick."""
    x = 0.3 * rng.normal(size=n)
    x[2] = rng.uniform(0.12, 0.7)
    if mode == "stick":
        x[3] = 0.0
    return x


def _compare(fast, blocks, tol_x=1e-6, tol_t=1e-6):
    np.testing.assert_array_equal(fast.switch_modes, blocks.switch_modes)
    np.testing.assert_allclose(fast.switch_times, blocks.switch_times, rtol=0, atol=tol_t)
    assert _signals(fast) == _signals(blocks)
    assert fast.state_labels == blocks.state_labels
    assert np.max(np.abs(_y(fast, "x_p") - _y(blocks, "x_p"))) < tol_x
    assert np.max(np.abs(_y(fast, "gamma") - _y(blocks, "gamma"))) < tol_x
    np.testing.assert_allclose(fast.states, blocks.states, rtol=0, atol=1e-5)
    np.testing.assert_array_equal(_fmode(fast)[1:], _fmode(blocks)[1:])


@pytest.mark.slow
@pytest.mark.xdist_group(PAPER_BLOCKS)
@pytest.mark.parametrize("method", METHODS)
def test_fast_matches_blocks_paper_scenario(paper_blocks, method):
    """Paper scenario, exact stick-slip: same switches and trajectories as simulate(engine="blocks").

    Both paths run DOP853 with solve_ivp's step-size control (the kernel ports
    it) on bit-identical right-hand sides and the same design objects, but they
    do not take bit-identical steps: solve_ivp forms its stage sums with
    ``np.dot`` (OpenBLAS, whose rounding depends on the CPU kernel it picks),
    the kernel with ordered scalar sums.  The last-digit differences in the
    error norm drift the step sizes apart until an accept/reject decision
    differs (proposed, default tolerances: at t = 3.81 s), and from there the
    two runs agree only to their truncation error (~1e-9 m/s in xi').  The
    proposed loop's slip- -> stick event at 8.73 s has xi'' = 2.6e-4 m/s^2, so
    that velocity error moves the switch by microseconds (1 ulp of P[2, 2]
    moves it 5.5e-6 s on the kernel alone).  At rtol 1e-10 both engines'
    switch times are converged far below ``tol_t`` (observed 2e-9 to 3e-8 s
    on three OpenBLAS kernels), so the pin tests the port, not the rounding.
    """
    scenario, runs = paper_blocks  # rtol 1e-10, atol 1e-12: the same designs (the design key has no tolerances)
    fast = kn.simulate_fast(scenario, method)
    blocks = runs[method]
    assert fast.hinf is blocks.hinf and fast.mrac is blocks.mrac
    assert fast.switch_modes.size >= 2
    _compare(fast, blocks)
    assert abs(fast.nfev - blocks.nfev) <= 0.02 * blocks.nfev


def _random_scenarios(n):
    rng = np.random.default_rng(7)
    out = []
    for _ in range(n):
        f_c = rng.uniform(1.6, 2.6)
        p = CraneParameters().replace(m_p=rng.uniform(0.4, 0.6), m_t=rng.uniform(0.8, 1.2), f_c=f_c,
                                      f_s=f_c + rng.uniform(0.0, 0.5), f_v=rng.uniform(4.0, 8.0))
        lo, hi = np.sort(rng.uniform(0.15, 0.65, size=2))
        start, end = (lo, hi) if rng.random() < 0.5 else (hi, lo)
        rope = RopeProfile(l_start=start, l_end=end, t_start=rng.uniform(0.0, 0.5),
                           duration=rng.uniform(1.0, 2.0))
        out.append(paper_scenario(crane=p, design_crane=CraneParameters(), horizon=3.0, n_points=601,
                                  rope=rope, position_reference=PositionReference(r_final=rng.uniform(0.3, 0.8))))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("case", [(0, "proposed"), (1, "proposed"), (2, "conventional")],
                         ids=["rand0-proposed", "rand1-proposed", "rand2-conventional"])
def test_fast_matches_blocks_randomised(case):
    sc = _random_scenarios(3)[case[0]]
    fast = kn.simulate_fast(sc, case[1])
    blocks = simulate(sc, case[1], engine="blocks", on_polytope_exit="ignore")
    _compare(fast, blocks)


def test_regularised_friction_matches_input_output_response(scenario):
    """Smooth friction: the kernel (no events) against ct.input_output_response on the same loop."""
    sc = scenario.replace(horizon=1.5, n_points=301)
    fast = kn.simulate_fast(sc, "conventional", friction="smooth")
    blocks = simulate(sc, "conventional", engine="blocks", friction="smooth")
    assert fast.switch_times.size == 0
    np.testing.assert_allclose(fast.states, blocks.states, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(_fmode(fast), _fmode(blocks))


# ---------------------------------------------------------------------------
# accuracy, errors, the plain-Python path
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("method", METHODS)
def test_self_convergence(scenario, method):
    """Default tolerances vs a tight reference: same switching, sub-micrometre trajectories."""
    ref = kn.simulate_fast(scenario, method, rtol=1e-12, atol=1e-14)
    run = kn.simulate_fast(scenario, method)
    np.testing.assert_array_equal(run.switch_modes, ref.switch_modes)
    assert np.max(np.abs(_y(run, "x_p") - _y(ref, "x_p"))) < 1e-9
    assert np.max(np.abs(_y(run, "gamma") - _y(ref, "gamma"))) < 1e-9
    rk45 = kn.simulate_fast(scenario, method, solver_method="RK45", rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(rk45.switch_modes, ref.switch_modes)
    assert np.max(np.abs(_y(rk45, "x_p") - _y(ref, "x_p"))) < 1e-9


def test_response_attributes(scenario):
    r = kn.simulate_fast(scenario, "proposed")
    assert isinstance(r, CraneResponse) and r.success
    hinf, mrac = scenario.designs()
    assert r.engine == "fast" and r.method == "proposed" and r.friction == "exact"
    assert r.scenario is scenario and r.hinf is hinf and r.mrac is mrac
    assert "friction_mode" not in r.output_labels and r.friction_mode.size == r.time.size
    assert r.nfev > 0 and r.nsteps > 0 and r.wall_time > 0
    assert np.all(np.diff(r.switch_times) > 0)
    assert set(np.unique(r.friction_mode)) <= {-1.0, 0.0, 1.0}
    stuck = r.friction_mode == 0
    assert np.all(r.outputs["xi_dot"][stuck] == 0.0)
    assert np.all(np.abs(r.outputs["F_total"][stuck]) <= scenario.crane.f_s + 1e-9)
    run = kn.run_packed(kn.pack_loop(scenario, "proposed"), scenario.timepts, r.states[:, 0],
                        rtol=scenario.rtol, atol=scenario.atol, max_step=scenario.max_step)
    assert run.nsegments == r.switch_times.size + 1 and run.nfev == r.nfev


def test_conventional_has_no_mrac(scenario):
    r = kn.simulate_fast(scenario, "conventional")
    assert r.mrac is None and "u_ad" not in r.output_labels


def test_gain_convention_is_enforced(scenario):
    """hinf takes a design or a ServoGain; a bare array (ambiguous sign) is refused."""
    hinf, _ = scenario.designs()
    with pytest.raises(TypeError, match="convention|ambiguous"):
        kn.simulate_fast(scenario, "conventional", hinf=np.asarray(hinf.K))
    same = kn.simulate_fast(scenario, "conventional", hinf=ServoGain(hinf.K))
    ref = kn.simulate_fast(scenario, "conventional")
    np.testing.assert_array_equal(same.outputs, ref.outputs)


def test_switch_log_grows(scenario, monkeypatch):
    full = kn.simulate_fast(scenario, "proposed")
    monkeypatch.setattr(kn.driver, "_SWITCH_BUFFER", 1)
    small = kn.simulate_fast(scenario, "proposed")
    assert full.switch_times.size > 2
    np.testing.assert_array_equal(small.switch_times, full.switch_times)
    np.testing.assert_array_equal(small.switch_modes, full.switch_modes)
    np.testing.assert_array_equal(small.outputs, full.outputs)


@pytest.mark.parametrize("method", METHODS)
def test_chunks_resume_exactly(scenario, method):
    """The compiled integration returns to Python every few steps and resumes bit for bit."""
    packed = kn.pack_loop(scenario, method)
    x0 = np.zeros(packed.nstates)
    x0[2] = scenario.rope.l_start
    kw = dict(rtol=scenario.rtol, atol=scenario.atol, max_step=scenario.max_step)
    whole = kn.run_packed(packed, scenario.timepts, x0, chunk_steps=10**9, **kw)
    chunked = kn.run_packed(packed, scenario.timepts, x0, chunk_steps=7, **kw)
    assert whole.success and chunked.success
    np.testing.assert_array_equal(chunked.X, whole.X)
    np.testing.assert_array_equal(chunked.modes, whole.modes)
    np.testing.assert_array_equal(chunked.switch_times, whole.switch_times)
    assert (chunked.nfev, chunked.nsteps, chunked.nrejected) == (whole.nfev, whole.nsteps, whole.nrejected)


@pytest.mark.parametrize("method", METHODS)
def test_destabilising_gain_fails_cleanly(scenario, method):
    """The design's K with the sign flipped: success=False with time and reason, no absurd numbers."""
    hinf, _ = scenario.designs()
    r = kn.simulate_fast(scenario, method, hinf=ServoGain(-np.asarray(hinf.K), name="-K"))
    assert not r.success
    assert "failed at t = " in r.message and "unstable" in r.message
    ok = np.isfinite(r.states[0])
    assert 0 < ok.sum() < r.time.size  # the samples before the failure, NaN after
    assert np.all(np.abs(r.states[1, ok]) < np.pi / 2)
    assert np.all(np.abs(r.states[0, ok]) <= kn.travel_bound(scenario))
    assert np.all(np.isnan(r.outputs["x_p"][~ok])) and np.all(np.isnan(r.friction_mode[~ok]))
    with pytest.raises(kn.FastSimulationError, match="failed at t = "):
        kn.simulate_fast(scenario, method, hinf=ServoGain(-np.asarray(hinf.K)), raise_on_failure=True)


def test_step_budget_ends_a_run(scenario):
    r = kn.simulate_fast(scenario, "proposed", max_steps=200)
    assert not r.success and "step budget" in r.message and "max_steps = 200" in r.message
    t_fail = float(r.message.split("failed at t = ")[1].split(" s")[0])
    assert 0 < t_fail < scenario.horizon


def test_travel_bound_ends_a_run(scenario):
    """Starting beyond the travel bound is caught by the first accepted step."""
    x0 = np.zeros(7)
    x0[2] = 0.6
    x0[0] = 1.01 * kn.travel_bound(scenario)
    r = kn.simulate_fast(scenario, "conventional", initial_state=x0)
    assert not r.success and "travel bound" in r.message


def test_keyboard_interrupt_stops_a_run(scenario):
    """Ctrl-C (SIGINT in the main thread) stops a long compiled run between chunks."""
    long = scenario.replace(horizon=20_000.0, n_points=2001)
    kn.simulate_fast(scenario.replace(horizon=0.1, n_points=3), "conventional")  # compiled already
    fired = []

    def interrupt():
        fired.append(time.perf_counter())
        _thread.interrupt_main()

    # The interpreter's own Ctrl-C behaviour: interrupt_main does nothing while SIGINT is ignored, and a library
    # used by an earlier test in this worker process may have left it so (seen once in CI).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, interrupt)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            kn.simulate_fast(long, "conventional", max_steps=10**9)
        stopped = time.perf_counter()
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert fired and stopped - fired[0] < 2.0  # the whole run takes about 1.5 s here, minutes on the plain path


def test_errors(scenario):
    r = kn.simulate_fast(scenario, "proposed", max_switches=1)
    assert not r.success and "too many friction switches" in r.message
    x0 = np.zeros(7)
    x0[2] = -0.1
    with pytest.raises(ValueError, match="rope length"):
        kn.simulate_fast(scenario, "conventional", initial_state=x0)
    with pytest.raises(ValueError, match="solver_method"):
        kn.simulate_fast(scenario, "conventional", solver_method="LSODA")
    with pytest.raises(ValueError, match="unknown method"):
        kn.pack_loop(scenario, "pid")
    hinf, _ = scenario.designs()
    wild = kn.simulate_fast(scenario, "conventional", hinf=ServoGain(-1e3 * np.asarray(hinf.K)), max_step=0.02)
    assert not wild.success


_PLAIN_SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy as np
    from crane_control import kernel as kn
    from crane_control.scenario import paper_scenario
    assert not kn.NUMBA_ENABLED
    sc = paper_scenario(horizon=2.0, n_points=401)
    out = {}
    for method in ("proposed", "conventional"):
        r = kn.simulate_fast(sc, method)
        out[method] = {"outputs": r.outputs.tolist(), "switch_times": r.switch_times.tolist(),
                       "nfev": r.nfev}
    json.dump(out, open(sys.argv[1], "w"))
""")


@pytest.mark.skipif(not kn.NUMBA_ENABLED, reason="numba not active: nothing to compare the plain path with")
def test_plain_python_path_is_identical(tmp_path):
    """CRANE_CONTROL_NO_NUMBA=1 runs the same source as plain Python, with the same numbers."""
    path = tmp_path / "plain.json"
    env = dict(os.environ, CRANE_CONTROL_NO_NUMBA="1")
    subprocess.run([sys.executable, "-c", _PLAIN_SCRIPT, str(path)], env=env, check=True, timeout=300)
    plain = json.loads(path.read_text())
    sc = paper_scenario(horizon=2.0, n_points=401)
    for method in ("proposed", "conventional"):
        r = kn.simulate_fast(sc, method)
        p = plain[method]
        assert p["nfev"] == r.nfev
        np.testing.assert_allclose(p["switch_times"], r.switch_times, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.asarray(p["outputs"]), r.outputs, rtol=1e-12, atol=1e-12)


def test_py_func_available():
    """The compiled functions keep their Python source reachable (both modes of _jit.njit)."""
    for fn in (kn.loop_rhs, kn.loop_outputs, kn.run_chunk):
        assert callable(fn.py_func)


def test_simulate_dispatches_fast(scenario):
    r = simulate(scenario, "conventional", engine="fast")
    ref = kn.simulate_fast(scenario, "conventional")
    assert r.engine == "fast"
    np.testing.assert_array_equal(r.outputs, ref.outputs)


# ---------------------------------------------------------------------------
# the baselines and the scheduled gain on the fused path
# ---------------------------------------------------------------------------
NEW_METHODS = ("lqr", "zvd", "coulomb_ff", "scheduled_hinf", "scheduled")


@pytest.mark.parametrize("friction", ["exact", "karnopp"])
@pytest.mark.parametrize("method", NEW_METHODS)
def test_baseline_rhs_matches_block_rhs(off_nominal, rng, method, friction):
    """At random states (rope also outside the schedule's range) the fused rhs equals the blocks'."""
    sys_ = closed_loop(off_nominal, method, friction=friction)
    packed = kn.pack_loop(off_nominal, method, friction=friction)
    assert packed.state_labels == list(sys_.state_labels)
    assert packed.output_labels == list(sys_.output_labels)
    modes = ["stick", "slip+", "slip-"] if friction == "exact" else [None]
    # the 5x5 solve of K(l) = Y X^-1 rounds differently from LAPACK's: its forward error is bounded by about
    # n cond(X) eps (observed 8e-11 relative for cond(X(l)) up to 7e4, n = 5); pinned at twice that bound
    rtol = 1e-12
    if method.startswith("scheduled"):
        design, _ = scheduled_design(off_nominal)
        cond = max(np.linalg.cond(design.X(l)) for l in np.linspace(*design.l_range, 50))
        rtol = 2 * 5 * cond * np.finfo(float).eps
    for mode in modes:
        params = {"crane_mode": mode} if friction == "exact" else {}
        for _ in range(15):
            x = 0.3 * rng.normal(size=sys_.nstates)
            x[2] = rng.uniform(0.05, 0.8)
            x[3] = 0.0 if mode == "stick" else (2e-3 * rng.uniform(-1, 1) if rng.random() < 0.3 else x[3])
            t = rng.uniform(0.0, 3.0)
            dx, F = kn.fused_rhs(packed, t, x, mode)
            y = kn.fused_outputs(packed, t, x, mode)
            np.testing.assert_allclose(dx, sys_.dynamics(t, x, [], params), rtol=rtol, atol=1e-12)
            np.testing.assert_allclose(y, sys_.output(t, x, [], params), rtol=rtol, atol=1e-12)


# The scheduled gains' block runs are the costliest of these pins (the scheduled MRAC's over 10 s about three
# times its run over 3.5 s): they are pinned over the first 3.5 s, which hold the transfer, the settling
# (2.3 s), the dead zone's onset and the first return to stick (2.93 s, 2.99 s), far from the next switch
# (4.05 s, 5.99 s). The other methods return to stick only at 3.7 s to 7.2 s and keep the whole 10 s.
PIN_HORIZON = {"scheduled_hinf": 3.5, "scheduled": 3.5}


@pytest.mark.slow
@pytest.mark.parametrize("method", NEW_METHODS)
def test_baseline_runs_match_blocks(scenario, method):
    """Whole runs: the same switching sequence and x_p to ~1e-12 on both engines.

    A stick event where the trolley velocity crosses zero slowly amplifies rounding: the switch
    times agree to 1e-7 s (observed 1.6e-9 s for the scheduled gain's stick at 6.8 s, over 10 s).
    """
    # at the scenario's rtol 1e-8 the engines' step sequences part by rounding (solve_ivp's np.dot stage sums
    # against the kernel's ordered sums, see test_fast_matches_blocks_paper_scenario) and then agree only to
    # their truncation error; at 1e-10 the switch times are converged and the pins test the port
    horizon = PIN_HORIZON.get(method, scenario.horizon)
    scenario = scenario.replace(rtol=1e-10, atol=1e-12, horizon=horizon, n_points=round(200 * horizon) + 1)
    fast = simulate(scenario, method, engine="fast")
    blocks = simulate(scenario, method, engine="blocks")
    assert fast.success and blocks.success
    assert fast.method == blocks.method == method
    assert 0 in fast.switch_modes, "the pin covers a return to stick, not only the breakaway"
    if method != "scheduled":
        _compare(fast, blocks, tol_x=1e-11, tol_t=1e-7)
        np.testing.assert_allclose(fast.states, blocks.states, rtol=0, atol=1e-8)
        return
    # The scheduled MRAC's in-kernel solves round differently from LAPACK's; at the dead zone's edges an
    # ulp of ||e_t||_P moves mu and the large Gamma magnifies it into W_hat (observed 9.4e-7 on W_hat[0], the
    # last stick at 9.5 s of a 10 s run then 5.5e-7 to 1.1e-6 s apart, depending on the design's last digits),
    # while x_p and gamma agree to a few 1e-10 (observed 4.2e-10 rad on gamma for the design of the direct
    # Clarabel path).
    _compare(fast, blocks, tol_x=1e-9, tol_t=3e-6)
    peak = np.maximum(1.0, np.abs(np.asarray(blocks.states)).max(axis=1, keepdims=True))
    np.testing.assert_allclose(np.asarray(fast.states) / peak, np.asarray(blocks.states) / peak, rtol=0, atol=1e-6)


def test_baseline_parts_are_the_designs(scenario):
    """The packed parts are the baselines' own designs, checked against the design functions."""
    p = scenario.nominal_crane
    lqr = kn.pack_loop(scenario, "lqr")
    np.testing.assert_array_equal(lqr.K, lqr_integral_gain(p, l_range=scenario.l_range).K.ravel())
    zvd = kn.pack_loop(scenario, "zvd")
    amps, times = zvd_shaper(np.sqrt(p.g / 0.4))
    np.testing.assert_allclose(zvd.SH, np.column_stack([amps, times]), rtol=1e-15)
    ff = kn.pack_loop(scenario, "coulomb_ff")
    assert ff.feedforward == 1 and ff.S[kn.packing.S_FFIC] == pytest.approx(p.f_c / p.k_tj, rel=1e-15)
    conv = kn.pack_loop(scenario, "conventional")
    np.testing.assert_array_equal(zvd.K, conv.K)
    np.testing.assert_array_equal(conv.SH, [[1.0, 0.0]])


def test_shaped_reference_and_feedforward_signals(scenario):
    """r is Σ a_i y_ref(t - t_i) and I_t = u_rc + (f_c/k_tj) sign(ξ') outside the band, from the outputs."""
    zvd = simulate(scenario, "zvd")
    shaped = zvd_reference(scenario.position_reference, scenario.nominal_crane, l_range=scenario.l_range)
    np.testing.assert_allclose(_y(zvd, "r"), shaped(zvd.time), rtol=0, atol=1e-15)
    ff = simulate(scenario, "coulomb_ff")
    p = scenario.nominal_crane
    xd, u_ff = _y(ff, "xi_dot"), _y(ff, "u_ff")
    out = np.abs(xd) > 1e-3
    np.testing.assert_array_equal(u_ff[out], np.sign(xd[out]) * p.f_c / p.k_tj)
    np.testing.assert_allclose(_y(ff, "I_t"), _y(ff, "u_rc") + u_ff, rtol=0, atol=1e-15)


def test_scheduled_gain_in_kernel_is_the_design(scenario, rng):
    """The in-kernel solve reproduces LpvDesign.K(l) (its own evaluation), held at the range's ends."""
    design, _ = scheduled_design(scenario)
    packed = kn.pack_loop(scenario, "scheduled_hinf")
    lo, hi = design.l_range
    for l in np.concatenate([rng.uniform(lo, hi, 20), [lo, hi, 0.5 * lo, 2 * hi]]):
        k = np.array(scheduled_gain_at(packed.GX, packed.GY, packed.GP, lo, hi, l, packed.W))
        ref = design.K(min(max(l, lo), hi)).ravel()
        np.testing.assert_allclose(k, ref, rtol=1e-10, atol=1e-10 * np.max(np.abs(ref)))


def test_tracking_weights_hook(scenario, rng):
    """P(l)B_s(l) from Laurent coefficients: a constant P is today's law bit for bit; a varying P is e_tᵀP(l)B_s(l)."""
    _, mrac = scenario.designs()
    plain = kn.pack_loop(scenario, "proposed")
    hooked = kn.pack_loop(scenario, "proposed", tracking_weights=BasisMatrix.constant(mrac.P))
    np.testing.assert_array_equal(hooked.PBC[0], plain.PB)
    for _ in range(10):
        x = 0.3 * rng.normal(size=plain.nstates)
        x[2] = rng.uniform(0.1, 0.7)
        t = rng.uniform(0, 3)
        np.testing.assert_array_equal(kn.fused_rhs(hooked, t, x, "slip+")[0], kn.fused_rhs(plain, t, x, "slip+")[0])
    P0 = np.asarray(mrac.P)
    A = rng.normal(size=(5, 5))
    Pl = BasisMatrix((-2, 0, 1), np.array([0.01 * (A + A.T), P0, 0.5 * P0]))
    b0 = kn.packing.eq.servo_input_gain(pack_parameters(mrac.crane))
    PBC, PBP = kn.packing.pack_tracking_weights(Pl, b0)
    for _ in range(10):
        l = rng.uniform(0.1, 0.7)
        e = rng.normal(size=5)
        B_s = servo_matrices(mrac.crane, l)[1][:, 0]
        expected = e @ Pl(l) @ B_s
        assert laurent_tracking_signal(PBC, PBP, l, *e) == pytest.approx(expected, rel=1e-12)
    with pytest.raises(ValueError, match="adaptive method"):
        kn.pack_loop(scenario, "conventional", tracking_weights=Pl)


def test_basis_fit_refuses_a_function_outside_the_basis():
    fit = BasisMatrix.fit(lambda l: np.array([[2.0 / l + 3.0 * l]]), (-1, 0, 1), (0.1, 0.7))
    np.testing.assert_allclose(fit.coeffs.ravel(), [2.0, 0.0, 3.0], atol=1e-12)
    with pytest.raises(ValueError, match="not a combination of the powers"):
        BasisMatrix.fit(lambda l: np.array([[np.exp(l)]]), (-1, 0, 1), (0.1, 0.7))


def test_block_side_of_the_scheduled_mrac_hook(scenario, rng):
    """adaptive_law(tracking_weights=P(l)) and reference_model(ScheduledGain) compute what the kernel does."""
    _, mrac = scenario.designs()
    _, gain = scheduled_design(scenario)
    P0 = np.asarray(mrac.P)
    A = rng.normal(size=(5, 5))
    Pl = BasisMatrix((-1, 0, 1), np.array([0.01 * (A + A.T), P0, 0.5 * P0]))
    b0 = kn.packing.eq.servo_input_gain(pack_parameters(mrac.crane))
    PBC, PBP = kn.packing.pack_tracking_weights(Pl, b0)
    plain = adaptive_law(mrac)
    const = adaptive_law(mrac, tracking_weights=BasisMatrix.constant(P0))
    varying = adaptive_law(mrac, tracking_weights=Pl)
    refmodel = reference_model(gain, scenario.nominal_crane)
    Pn = pack_parameters(scenario.nominal_crane)
    packed = kn.pack_loop(scenario, "scheduled_hinf")
    for _ in range(10):
        w, u = 0.3 * rng.normal(size=3), 0.3 * rng.normal(size=11)
        u[10] = rng.uniform(0.1, 0.7)
        np.testing.assert_array_equal(const.dynamics(0.0, w, u), plain.dynamics(0.0, w, u))
        e = u[5:10] - u[0:5]
        s = laurent_tracking_signal(PBC, PBP, u[10], *e)
        phi = kn.packing.eq.basis_functions(mrac.f_cv, mrac.crane.k_tj, u[4], u[2])
        G = np.asarray(mrac.Gamma, dtype=float)
        g = np.diag(G) if G.ndim == 2 else np.broadcast_to(G, 3)
        expected = kn.packing.eq.adaptive_rate(*g, mrac.sigma, *phi, s, *w)
        np.testing.assert_allclose(varying.dynamics(0.0, w, u), expected, rtol=1e-12, atol=1e-14)
        xr, r, l = rng.normal(size=5), rng.uniform(0, 0.6), rng.uniform(0.1, 0.7)
        k = scheduled_gain_at(packed.GX, packed.GY, packed.GP, *gain.l_range, l, packed.W)
        ref = kn.packing.eq.servo_rhs(Pn, l, *xr, float(np.dot(k, xr)), r)
        np.testing.assert_allclose(refmodel.dynamics(0.0, xr, [r, l]), ref, rtol=1e-11, atol=1e-12)


def test_scheduled_mrac_parts_are_the_design(scenario):
    """The packed scheduled MRAC is design_scheduled_mrac's: Γ, f_cv, σ, e_0, σ_z, b0 and law code 3."""
    design = scheduled_mrac_design(scenario)
    packed = kn.pack_loop(scenario, "scheduled")
    S, pk = packed.S, kn.packing
    assert packed.law == pk.LAW_SCHEDULED and packed.adaptive == 1 and packed.scheduled == 1
    np.testing.assert_array_equal(S[[pk.S_G1, pk.S_G2, pk.S_G3]], np.diag(design.Gamma))
    assert (S[pk.S_FCV], S[pk.S_LAWA]) == (design.f_cv, design.sigma)
    assert (S[pk.S_E0], S[pk.S_SIGZ]) == (design.dead_zone, design.sigma_zone)
    assert S[pk.S_E0] > 0
    l = 0.37
    B_s = servo_matrices(design.crane, l)[1][:, 0]
    assert S[pk.S_B0] * np.array([0, 0, 1, 1 / l, 0]) == pytest.approx(B_s, rel=1e-14)
    with pytest.raises(ValueError, match="tracking_weights"):
        kn.pack_loop(scenario, "scheduled", tracking_weights=BasisMatrix.constant(np.eye(5)))


# not at the zone's edges 1 and 2: there an ulp of ‖e_t‖_P moves μ off 0 (or 1) and Γφs (large) magnifies it
@pytest.mark.parametrize("ratio", [0.5, 0.99, 1.3, 1.7, 2.01, 3.0])
def test_dead_zone_rate_is_the_block_law(scenario, rng, ratio):
    """Inside, across and outside the dead zone (‖e_t‖_P = ratio·e_0) the kernel's law is the block's.

    The block evaluates ``P(l)`` with LAPACK (``np.linalg.solve``); the kernel
    by its own elimination; the reference value of μ is computed here from ``design.P(l)``.
    """
    design = scheduled_mrac_design(scenario)
    law = scheduled_adaptive_law(design)
    packed = kn.pack_loop(scenario, "scheduled")
    lo, hi = design.l_range
    for l in np.concatenate([rng.uniform(lo, hi, 6), [0.5 * lo, 2 * hi]]):
        e = rng.normal(size=5)
        lc = min(max(l, lo), hi)
        e *= ratio * design.dead_zone / np.sqrt(e @ design.P(lc) @ e)
        x_s = 0.3 * rng.normal(size=5)
        w = rng.normal(size=3)
        u = np.concatenate([x_s, x_s + e, [l]])
        phi = kn.packing.eq.basis_functions(design.f_cv, design.crane.k_tj, x_s[4], x_s[2])
        got = dead_zone_rate(packed.S, packed.GX, packed.GP, l, *phi, *e, *w, packed.W)
        # the fused rhs's path: X(l)^T factorised by the gain's solve at the same l, then re-solved for e_t
        k = scheduled_gain_at(packed.GX, packed.GY, packed.GP, lo, hi, l, packed.W)
        np.testing.assert_allclose(k, design.lpv.K(lc).ravel(), rtol=1e-10)
        reused = dead_zone_rate_factored(packed.S, l, *phi, *e, *w, packed.W)
        np.testing.assert_allclose(reused, got, rtol=1e-12, atol=1e-14 * np.max(np.abs(got)))
        block = law.dynamics(0.0, w, u)
        np.testing.assert_allclose(got, block, rtol=1e-10, atol=1e-13 * np.max(np.abs(block)))
        # independent: μ from the ratio the error was scaled to, s from design.PB (servo_matrices' B_s)
        mu = min(max(ratio - 1.0, 0.0), 1.0)
        s = float(e @ design.PB(lc)[:, 0])
        G = np.diag(design.Gamma)
        expected = mu * (-G * np.array(phi) * s - design.sigma * w) - (1 - mu) * design.sigma_zone * w
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12 * np.max(np.abs(expected)))


def test_every_method_packs_to_one_compiled_signature(scenario):
    """All methods and friction laws share the kernel's argument types, so it compiles once, not once per method.

    A read-only gain array (a frozen ServoGain's K) is another numba type than the zeros of the scheduled
    methods: it once made a first ``reproduce`` compile the whole kernel twice (40 s instead of 25 s).
    """
    def types(method, friction=None):
        return tuple(numba.typeof(a) for a in kn.pack_loop(scenario, method, friction=friction).args())

    ref = types("proposed")
    for method in ALL_METHODS:
        assert types(method) == ref, method
    for friction in ("karnopp", "smooth", "none"):
        assert types("scheduled", friction) == ref, friction


# ---------------------------------------------------------------------------
# the trolley integrator (tracked="trolley")
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def trolley_designs():
    hinf = design_hinf(tracked="trolley", grid=False)
    return hinf, design_mrac(hinf)


@pytest.mark.parametrize("method", ["conventional", "proposed"])
def test_fused_rhs_of_a_trolley_integrator_matches_block_rhs(off_nominal, rng, trolley_designs, method):
    hinf, mrac = trolley_designs
    sys_ = closed_loop(off_nominal, method, hinf=hinf, mrac=mrac)
    packed = kn.pack_loop(off_nominal, method, hinf=hinf, mrac=mrac)
    assert packed.S[kn.packing.S_TRACKW] == 0.0
    for mode in ("stick", "slip+", "slip-"):
        for _ in range(10):
            x = _random_state(rng, sys_.nstates, mode)
            t = rng.uniform(0.0, 3.0)
            dx, _ = kn.fused_rhs(packed, t, x, mode)
            ref_dx = sys_.dynamics(t, x, np.zeros(0), {"crane_mode": mode})
            np.testing.assert_allclose(dx, ref_dx, rtol=1e-12, atol=1e-12)
            assert dx[6] == pytest.approx(_y_of(sys_, t, x, mode, "r") - x[0], abs=1e-12)  # r - xi


def _y_of(sys_, t, x, mode, label):
    return sys_.output(t, x, np.zeros(0), {"crane_mode": mode})[sys_.find_output(label)]


@pytest.mark.slow
def test_fast_matches_blocks_with_a_trolley_integrator(trolley_designs):
    hinf, mrac = trolley_designs
    scenario = paper_scenario(horizon=3.0, n_points=601)
    fast = simulate(scenario, "proposed", hinf=hinf, mrac=mrac, engine="fast")
    blocks = simulate(scenario, "proposed", hinf=hinf, mrac=mrac, engine="blocks")
    assert fast.success and blocks.success
    assert np.abs(_y(fast, "x_p") - _y(blocks, "x_p")).max() <= 1e-9
    assert np.abs(_y(fast, "x_e") - _y(blocks, "x_e")).max() <= 1e-9
    assert list(fast.switch_modes) == list(blocks.switch_modes)
    np.testing.assert_allclose(fast.switch_times, blocks.switch_times, rtol=0.0, atol=1e-9)


# ---------------------------------------------------------------------------
# a TransferReference as the scenario's position reference
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def transfer_scenario(off_nominal):
    """The off-nominal plant tracking a smooth transfer that starts after t = 0 and ends during the hoisting."""
    return off_nominal.replace(position_reference=TransferReference(0.45, 1.2, 0.15))


# (the scheduled gains are pinned to a tolerance by test_baseline_rhs_matches_block_rhs: their 5x5 solve rounds
# differently from LAPACK's; the reference they read is this one)
@pytest.mark.parametrize("method", ["conventional", "proposed", "zvd", "coulomb_ff"])
def test_fused_rhs_on_a_transfer_matches_block_rhs(transfer_scenario, rng, method):
    """At random states and times (before, during and after the transfer) the fused rhs is the blocks' bit for bit."""
    sys_ = closed_loop(transfer_scenario, method)
    packed = kn.pack_loop(transfer_scenario, method)
    assert packed.S[kn.packing.S_REFKIND] == kn.packing.REF_TRANSFER
    r_row = sys_.find_output("r")
    for mode in ("stick", "slip+", "slip-"):
        for _ in range(12):
            x = _random_state(rng, sys_.nstates, mode)
            t = rng.uniform(0.0, 2.5)
            dx, _ = kn.fused_rhs(packed, t, x, mode)
            y = kn.fused_outputs(packed, t, x, mode)
            params = {"crane_mode": mode}
            np.testing.assert_array_equal(dx, sys_.dynamics(t, x, [], params))
            np.testing.assert_array_equal(y, sys_.output(t, x, [], params))
            # and r is the reference itself (ZVD: shaped by the baseline's impulses)
            expected = (zvd_reference(transfer_scenario.position_reference, transfer_scenario.nominal_crane,
                                      l_range=transfer_scenario.l_range).value(t) if method == "zvd"
                        else transfer_scenario.position_reference.value(t))
            assert y[r_row] == expected


def test_transfer_reference_rate_in_the_kernel(transfer_scenario):
    """The Coulomb feedforward's r' is the transfer's own rate, shaped or not (kernel against the reference)."""
    from crane_control.kernel.loop import shaped_reference_rate

    ref = transfer_scenario.position_reference
    plain = kn.pack_loop(transfer_scenario, "conventional")
    zvd = kn.pack_loop(transfer_scenario, "zvd")
    shaped = zvd_reference(ref, transfer_scenario.nominal_crane, l_range=transfer_scenario.l_range)
    for t in np.linspace(0.0, 3.0, 31):
        assert shaped_reference_rate(plain.S, plain.SH, t) == ref.rate(t)
        expected = sum(a * ref.rate(t - ti) for a, ti in zip(shaped.amplitudes, shaped.times, strict=True))
        assert shaped_reference_rate(zvd.S, zvd.SH, t) == pytest.approx(expected, rel=1e-15, abs=1e-18)


def test_paper_reference_packs_as_before(scenario):
    """eq. (29) keeps its kind code (0) and its two scalars: the paper's loop reads what it always read."""
    packed = kn.pack_loop(scenario, "conventional")
    assert packed.S[kn.packing.S_REFKIND] == kn.packing.REF_EQ29
    assert (packed.S[kn.packing.S_RFINAL], packed.S[kn.packing.S_RATE]) == (0.6, 8.33)
    assert packed.S[kn.packing.S_RDUR] == packed.S[kn.packing.S_RT0] == 0.0


# horizons that hold the breakaway and the first return to stick (conventional 6.82 s; proposed 5.67 s, and the
# slip after it at 5.71 s), at the tolerances at which the engines' switch times are converged (see above)
TRANSFER_PIN_HORIZON = {"conventional": 7.2, "proposed": 6.0}


@pytest.mark.slow
@pytest.mark.parametrize("method", sorted(TRANSFER_PIN_HORIZON))
def test_fast_matches_blocks_on_a_transfer(transfer_scenario, method):
    """Whole runs on a transfer: the same switching sequence and |Δx_p| <= 1e-9 m on both engines."""
    horizon = TRANSFER_PIN_HORIZON[method]
    sc = transfer_scenario.replace(rtol=1e-10, atol=1e-12, horizon=horizon, n_points=round(200 * horizon) + 1)
    fast = simulate(sc, method, engine="fast", on_polytope_exit="ignore")
    blocks = simulate(sc, method, engine="blocks", on_polytope_exit="ignore")
    assert fast.success and blocks.success
    assert fast.switch_modes.size >= 2, "the pin covers the breakaway and a return to stick"
    assert list(fast.switch_modes) == list(blocks.switch_modes)
    np.testing.assert_allclose(fast.switch_times, blocks.switch_times, rtol=0, atol=1e-7)
    assert np.abs(_y(fast, "x_p") - _y(blocks, "x_p")).max() <= 1e-9
    np.testing.assert_array_equal(_y(fast, "r"), _y(blocks, "r"))


# ---------------------------------------------------------------------------
# the hoist servo with integral action: its state last, on both engines
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def heavy_load():
    """A load of 0.779 kg on a servo designed for 0.5 kg, with the hoist servo's integral action."""
    return paper_scenario(crane=CraneParameters(m_p=0.779), design_crane=CraneParameters(), hoist_omega_i=5.0)


def _assert_fused_matches_blocks(sys_, packed, rng, tol, t_max, n=8):
    """The fused rhs and outputs against the block loop's at ``n`` random states per friction mode, times in
    ``[0, t_max]``, to ``tol`` (0: bit for bit); returns every ``(t, x, dx)`` for the caller's own checks."""
    samples = []
    for mode in ("stick", "slip+", "slip-"):
        for _ in range(n):
            x = _random_state(rng, sys_.nstates, mode)
            t = rng.uniform(0.0, t_max)
            dx, _ = kn.fused_rhs(packed, t, x, mode)
            params = {"crane_mode": mode}
            np.testing.assert_allclose(dx, sys_.dynamics(t, x, [], params), rtol=tol, atol=tol)
            np.testing.assert_allclose(kn.fused_outputs(packed, t, x, mode), sys_.output(t, x, [], params),
                                       rtol=tol, atol=tol)
            samples.append((t, x, dx))
    return samples


@pytest.mark.parametrize("method", ["conventional", "proposed", "scheduled"])
def test_fused_rhs_with_hoist_integral_matches_block_rhs(heavy_load, rng, method):
    sys_ = closed_loop(heavy_load, method)
    packed = kn.pack_loop(heavy_load, method)
    assert packed.state_labels == sys_.state_labels and packed.state_labels[-1] == "hoist_e_int"
    tol = 0.0 if method != "scheduled" else 1e-9  # the scheduled 5x5 solve rounds differently from LAPACK's
    for t, x, dx in _assert_fused_matches_blocks(sys_, packed, rng, tol, 3.0):
        assert dx[-1] == heavy_load.rope.value(t)[0] - x[2]  # e_int' = l_ref - l


@pytest.mark.slow
def test_fast_matches_blocks_with_hoist_integral(heavy_load):
    scenario = heavy_load.replace(horizon=3.0, n_points=601)
    fast = simulate(scenario, "proposed", engine="fast")
    blocks = simulate(scenario, "proposed", engine="blocks")
    assert fast.success and blocks.success and fast.state_labels == blocks.state_labels
    assert np.abs(_y(fast, "x_p") - _y(blocks, "x_p")).max() <= 1e-9
    assert np.abs(_y(fast, "l") - _y(blocks, "l")).max() <= 1e-9
    assert list(fast.switch_modes) == list(blocks.switch_modes)
    np.testing.assert_allclose(fast.switch_times, blocks.switch_times, rtol=0.0, atol=1e-9)


# ---------------------------------------------------------------------------
# the two-degree-of-freedom reference feedforward on the fast kernel
# ---------------------------------------------------------------------------
TWO_DOF_CASES = {  # method: the feedforward's keywords (nominal friction on one, the defaults on the others)
    "conventional": True, "proposed": {"f_c": 2.0, "f_v": 1.5, "v_band": 0.02}, "zvd": True,
    "scheduled_hinf": True, "scheduled": {"omega": 8.0},
}


@pytest.mark.parametrize("reference", ["eq29", "transfer"])
@pytest.mark.parametrize("method", sorted(TWO_DOF_CASES))
def test_fused_rhs_with_feedforward_matches_block_rhs(off_nominal, rng, method, reference):
    """The nominal's states, u_ff and (adaptive) x_r = x_s*: the blocks' at random states and times.

    Bit for bit with a constant gain; the scheduled gains within rounding (their 5x5 solve is not LAPACK's).
    """
    sc = off_nominal if reference == "eq29" else off_nominal.replace(
        position_reference=TransferReference(0.45, 1.2, 0.15))
    feedforward = TWO_DOF_CASES[method]
    sys_ = closed_loop(sc, method, feedforward=feedforward)
    packed = kn.pack_loop(sc, method, feedforward=feedforward)
    assert packed.feedforward == kn.packing.FF_TWO_DOF
    assert packed.state_labels == sys_.state_labels and packed.output_labels == sys_.output_labels
    _assert_fused_matches_blocks(sys_, packed, rng, 1e-10 if method.startswith("scheduled") else 0.0, 2.5)


@pytest.mark.slow
def test_fast_matches_blocks_with_feedforward_on_a_trolley_integrator(off_nominal):
    """A 2-DOF run of a trolley-tracked design (x_e*' = r - ξ*) on both engines: same switches, |Δx_p| <= 1e-9 m."""
    sc = off_nominal.replace(horizon=2.5, n_points=501, hinf_options={"tracked": "trolley"})
    fast = simulate(sc, "proposed", engine="fast", feedforward=True)
    blocks = simulate(sc, "proposed", engine="blocks", feedforward=True)
    assert fast.success and blocks.success and fast.feedforward == blocks.feedforward
    assert fast.hinf.tracked == "trolley"
    assert np.abs(_y(fast, "x_p") - _y(blocks, "x_p")).max() <= 1e-9
    assert np.abs(_y(fast, "x_e") - _y(blocks, "x_e")).max() <= 1e-9
    assert list(fast.switch_modes) == list(blocks.switch_modes) and len(fast.switch_modes) >= 1


@pytest.mark.slow
# the prefiltered eq. (29) with the scheduled gain and its dead-zone law; the exact transfer with the constant
# gain and the sigma law (the right-hand sides of the other pairs are pinned above)
@pytest.mark.parametrize("method, reference", [("scheduled", "eq29"), ("proposed", "transfer")])
def test_fast_matches_blocks_with_feedforward(off_nominal, method, reference):
    """A 2-DOF run on both engines: the same friction switches, |Δx_p| <= 1e-9 m."""
    sc = off_nominal.replace(horizon=2.5, n_points=501)
    if reference == "transfer":
        sc = sc.replace(position_reference=TransferReference(0.45, 1.2, 0.15))
    fast = simulate(sc, method, engine="fast", feedforward=True)
    blocks = simulate(sc, method, engine="blocks", feedforward=True)
    assert fast.success and blocks.success and fast.feedforward == blocks.feedforward
    assert set(fast.feedforward) == (set() if reference == "transfer" else {"omega"})  # eq. (29): the drive's omega
    assert fast.output_labels == blocks.output_labels and fast.output_labels[-1] == "u_ff"
    assert np.abs(_y(fast, "x_p") - _y(blocks, "x_p")).max() <= 1e-9
    assert np.abs(_y(fast, "u_ff") - _y(blocks, "u_ff")).max() <= 1e-6
    assert list(fast.switch_modes) == list(blocks.switch_modes) and len(fast.switch_modes) >= 1
    # the switch times to 1e-7 s: the engines' step sequences differ, and a re-stick, where the trolley's velocity
    # crosses zero slowly, turns the scheduled gain's 1e-13 rounding into 1.4e-8 s
    np.testing.assert_allclose(fast.switch_times, blocks.switch_times, rtol=0.0, atol=1e-7)
