"""Closed-loop simulation of the paper scenario (issue 5)."""

import math
import re
import warnings

import control as ct
import numpy as np
import pytest
from conftest import PAPER_BLOCKS

import crane_control.methods as methods_module
from crane_control import (
    CraneParameters,
    CraneResponse,
    ExactFrictionWarning,
    PolytopeExitWarning,
    RateBoundWarning,
    ServoGain,
    closed_loop,
    metrics,
    paper_scenario,
    simulate,
)
from crane_control.blocks import ScheduledGain
from crane_control.gains import GAIN_CONVENTION
from crane_control.hybrid import StateBounds
from crane_control.lpv import design_lpv
from crane_control.methods import method_setup, scheduled_design, scheduled_mrac_design
from crane_control.references import RopeProfile
from crane_control.scheduled_mrac import ScheduledMracDesign, design_scheduled_mrac
from crane_control.simulate import initial_state


def _sig(resp, name):
    if name == "friction_mode" and hasattr(resp, "friction_mode"):
        return resp.friction_mode
    return resp.outputs[resp.output_labels.index(name)]


@pytest.fixture(scope="module")
def paper_runs(paper_blocks):
    """The paper scenario on the block path, both methods: the session's runs at rtol 1e-10 (conftest.py),
    shared with the kernel's whole-transfer pin. The claims below are properties of the physics and the
    controllers, not of the tolerance; the default tolerances are pinned to these runs by
    test_self_convergence_at_tighter_tolerances."""
    return paper_blocks


@pytest.mark.slow
@pytest.mark.xdist_group(PAPER_BLOCKS)
def test_paper_qualitative_claims(paper_runs):
    """Section 4: with MRAC the final error, the overshoot and the residual swing are smaller."""
    s, runs = paper_runs
    conv, prop = metrics(runs["conventional"], s), metrics(runs["proposed"], s)
    print("conventional", conv)
    print("proposed", prop)
    for name in ("final_error", "overshoot", "residual_swing"):
        assert prop[name] < conv[name], name
    # the conventional loop is left with a friction-held error of several centimetres
    assert conv["final_error"] > 0.02
    assert prop["final_error"] < 0.005
    # a moderate controller: currents a laboratory drive delivers
    assert max(conv["peak_current"], prop["peak_current"]) < 4.0


@pytest.mark.slow
@pytest.mark.xdist_group(PAPER_BLOCKS)
def test_exact_trajectories_obey_the_friction_law(paper_runs):
    s, runs = paper_runs
    p = s.crane
    for resp in runs.values():
        mode = _sig(resp, "friction_mode")
        xi_dot, F_n = _sig(resp, "xi_dot"), _sig(resp, "F_n")
        stick = mode == 0
        assert stick.any() and (~stick).any()
        assert np.all(xi_dot[stick] == 0.0)
        assert np.all(np.abs(F_n[stick]) <= p.f_s)
        slip = ~stick
        expected = p.f_c * mode[slip] + p.f_v * xi_dot[slip]
        np.testing.assert_allclose(F_n[slip], expected, rtol=0, atol=1e-12)
        # in slip the velocity has the sign of the mode (or is zero at a switch)
        assert np.all(xi_dot[slip] * mode[slip] >= -1e-12)
        lo, hi = s.l_range
        l = _sig(resp, "l")
        assert lo <= l.min() and l.max() <= hi
        assert resp.l_bounds == (l.min(), l.max())


@pytest.mark.slow
@pytest.mark.xdist_group(PAPER_BLOCKS)
def test_proposed_outputs_and_adaptation(paper_runs):
    _, runs = paper_runs
    prop = runs["proposed"]
    for name in ("x_p", "xi", "gamma", "l", "xi_dot", "I_t", "I_h", "F_n", "W_hat[0]", "W_hat[1]", "W_hat[2]"):
        assert name in prop.output_labels
    # I_t = u_rc - u_ad
    np.testing.assert_allclose(_sig(prop, "I_t"), _sig(prop, "u_rc") - _sig(prop, "u_ad"), atol=1e-12)
    assert "W_hat[0]" not in runs["conventional"].output_labels


@pytest.mark.xdist_group(PAPER_BLOCKS)
def test_self_convergence_at_tighter_tolerances(paper_blocks):
    """The first 3 s at the default tolerances (rtol 1e-8) against the session's tight runs (rtol 1e-10).

    The reference's own error (about 1e-10 m) is a thousandth of the bound asserted, so it serves as a tight
    run of this horizon; its samples every 5 ms include this run's every 10 ms.
    """
    s = paper_scenario(horizon=3.0, n_points=301)
    tight_scenario, tight_runs = paper_blocks
    assert (tight_scenario.rtol, tight_scenario.atol) == (1e-10, 1e-12) and s.rtol == 1e-8
    for method in ("conventional", "proposed"):
        base = simulate(s, method=method, engine="blocks")
        tight = tight_runs[method]
        first = np.searchsorted(tight.time, s.horizon + 1e-9)
        np.testing.assert_allclose(tight.time[:first:2], base.time, rtol=0, atol=1e-12)
        dx = np.abs(_sig(base, "x_p") - _sig(tight, "x_p")[:first:2]).max()
        dg = np.abs(_sig(base, "gamma") - _sig(tight, "gamma")[:first:2]).max()
        print(method, "self-convergence: max|dx_p| =", dx, "max|dgamma| =", dg)
        assert dx < 1e-7 and dg < 1e-6
        early = tight.switch_times < s.horizon
        np.testing.assert_array_equal(base.switch_modes, tight.switch_modes[early])
        np.testing.assert_allclose(base.switch_times, tight.switch_times[early], atol=1e-6)


def test_karnopp_approaches_exact_as_band_shrinks():
    s = paper_scenario(horizon=3.0, n_points=301)
    exact = _sig(simulate(s, method="conventional", engine="blocks"), "x_p")
    errs = []
    for band in (1e-2, 1e-3, 1e-4):
        r = simulate(s.replace(v_band=band), method="conventional", engine="blocks", friction="karnopp",
                     solver_method="LSODA")
        errs.append(float(np.abs(_sig(r, "x_p") - exact).max()))
    print("karnopp max|x_p - exact| for bands 1e-2, 1e-3, 1e-4:", errs)
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-4


def test_smooth_friction_runs_in_input_output_response():
    s = paper_scenario(horizon=1.0, n_points=101, friction="smooth", v_smooth=1e-2)
    r = simulate(s, method="conventional", engine="blocks")
    assert isinstance(r, CraneResponse) and r.success and r.engine == "blocks"
    assert r.friction == "smooth"
    assert np.all(np.isfinite(r.outputs))
    assert "friction_mode" not in r.output_labels and r.friction_mode.shape == r.time.shape


def test_polytope_exit_warns_or_raises():
    # a badly damped hoist overshoots the 0.2 m end of the rope profile, below l_min = 0.2 m
    s = paper_scenario(horizon=3.0, n_points=301, l_range=(0.2, 0.7), hoist_zeta=0.1,
                       rope=RopeProfile(0.6, 0.2, 0.0, 1.0))
    with pytest.warns(PolytopeExitWarning, match="left the design polytope"):
        simulate(s, method="conventional", engine="blocks")
    with pytest.raises(ValueError, match="left the design polytope"):
        simulate(s, method="conventional", engine="blocks", on_polytope_exit="raise")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(s, method="conventional", engine="blocks", on_polytope_exit="ignore")


@pytest.mark.parametrize("engine", ["fast", "blocks"])
def test_rate_bound_exit_warns_or_raises(engine):
    # the cycloid's peak rate is 2 |l_end - l_start| / duration: 0.8 m/s here, twice the certified 0.4 m/s
    s = paper_scenario(horizon=1.5, n_points=151, rope=RopeProfile(0.6, 0.2, 0.0, 1.0))
    design, _ = scheduled_design(s)
    with pytest.warns(RateBoundWarning, match=r"rate_bound = 0\.42 m/s") as record:
        r = simulate(s, method="scheduled_hinf", engine=engine)
    peak = float(np.max(np.abs(r.outputs["l_dot"])))
    assert peak > 1.9 * design.rate_bound
    assert f"{peak:.4g}" in str(record[0].message)
    assert issubclass(RateBoundWarning, PolytopeExitWarning)
    with pytest.raises(ValueError, match="certified rate bound"):
        simulate(s, method="scheduled_hinf", engine=engine, on_polytope_exit="raise")


def test_rate_bound_holds_in_paper_scenario():
    # the paper's hoisting peaks at 0.4 m/s: inside the default rate bound, so no warning
    s = paper_scenario(horizon=3.0, n_points=301)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = simulate(s, method="scheduled_hinf")
    assert float(np.max(np.abs(r.outputs["l_dot"]))) <= r.hinf.rate_bound


def test_constant_gain_has_no_rate_bound():
    s = paper_scenario(horizon=1.5, n_points=151, rope=RopeProfile(0.6, 0.2, 0.0, 1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(s, method="conventional")


def test_scenario_refuses_rope_profile_outside_polytope():
    with pytest.raises(ValueError, match="outside the design polytope"):
        paper_scenario(rope=RopeProfile(0.8, 0.2))


def test_bad_arguments():
    with pytest.raises(ValueError, match="unknown method"):
        simulate(method="best")
    with pytest.raises(ValueError, match="unknown engine"):
        simulate(engine="gpu")
    with pytest.raises(KeyError, match="unknown Scenario field"):
        paper_scenario().replace(horizn=3.0)
    with pytest.raises(ValueError, match=r"unknown friction 'smoth'; valid: \['exact', 'karnopp', 'smooth', 'none'\]"):
        simulate(friction="smoth")


def test_closed_loop_is_an_interconnect_of_named_blocks():
    sys = closed_loop(method="proposed", friction="smooth")
    names = [s.name for s in sys.syslist]
    assert set(names) == {"crane", "servo", "hinf", "hoist", "ref", "refmodel", "mrac", "current"}
    assert "crane_xi" in sys.state_labels and "mrac_W_hat[0]" in sys.state_labels
    conv = closed_loop(method="conventional", friction="smooth")
    # the same gain K in both methods
    np.testing.assert_array_equal(sys.hinf.K, conv.hinf.K)


def test_default_engine_is_the_fast_kernel():
    s = paper_scenario(horizon=0.5, n_points=51)
    assert simulate(s, method="conventional").engine == "fast"


# --- parameters at simulation time --------------------------------------------------------------


@pytest.mark.parametrize("friction", ["exact", "karnopp", "smooth"])
def test_physical_parameters_at_simulation_time_equal_a_loop_built_with_them(friction):
    """params={"crane_m_p": 1.0, "crane_f_s": 3.0, "hoist_omega": 15} is the crane built with those values."""
    nominal = CraneParameters()
    s = paper_scenario(horizon=1.5, n_points=151, friction=friction, v_band=1e-3, v_smooth=1e-2,
                       design_crane=nominal)
    given = {"crane_m_p": 1.0, "crane_f_s": 3.0, "hoist_omega": 15.0, "mrac_sigma": 0.1}
    built = s.replace(crane=nominal.replace(m_p=1.0, f_s=3.0), hoist_omega=15.0,
                      mrac_options={"sigma": 0.1})
    kw = dict(method="proposed", engine="blocks", solver_method="LSODA" if friction == "karnopp" else None)
    a = simulate(s, params=given, **kw)
    b = simulate(built, **kw)
    assert a.success and b.success
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.outputs, b.outputs, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(a.friction_mode, b.friction_mode)
    np.testing.assert_allclose(a.switch_times, b.switch_times, rtol=0, atol=1e-9)
    # and the parameters did change the run
    c = simulate(s, **kw)
    assert np.abs(c.outputs["x_p"] - a.outputs["x_p"]).max() > 1e-4


def test_exact_closed_loop_in_plain_input_output_response_warns():
    sys = closed_loop(paper_scenario(), method="conventional", friction="exact")
    s = paper_scenario()
    with pytest.warns(ExactFrictionWarning, match="simulate_hybrid"):
        ct.input_output_response(sys, [0.0, 1e-3], 0.0, initial_state(sys, s))


# --- failed runs and the gain convention ------------------------------------------------------


@pytest.mark.parametrize("friction", ["exact", "smooth"])
def test_destabilising_gain_ends_with_success_false(friction):
    s = paper_scenario(friction=friction, v_smooth=1e-2)
    K = s.designs()[0].K
    r = simulate(s, method="conventional", engine="blocks", hinf=ServoGain(-K))
    assert not r.success
    assert re.search(r"at t = [0-9.]+ s", r.message) and ("gamma" in r.message)
    t_fail = float(re.search(r"at t = ([0-9.]+) s", r.message).group(1))
    assert 0 < t_fail < s.horizon
    assert np.all(np.isnan(r.outputs["x_p"][r.time > t_fail + 0.01]))
    m = metrics(r, s)
    assert all(math.isnan(v) for k, v in m.items() if k in ("final_error", "residual_swing"))


def test_state_bounds_come_from_the_scenario():
    b = StateBounds.from_scenario(paper_scenario())
    assert b.gamma_max == pytest.approx(math.pi / 2) and b.l_min == 0.0
    assert b.xi_max == pytest.approx(10 * (0.6 + 0.7))


@pytest.mark.parametrize("engine", ["fast", "blocks"])
def test_bare_array_gain_is_refused(engine, monkeypatch):
    monkeypatch.setattr(methods_module, "scenario_designs", lambda scenario: (_ for _ in ()).throw(AssertionError))
    with pytest.raises(TypeError, match="bare array is ambiguous") as info:
        simulate(method="conventional", engine=engine, hinf=np.array([[1.0, 2.0, 3.0, 4.0, 5.0]]))
    assert GAIN_CONVENTION in str(info.value)


def test_servo_gain_runs_like_its_design():
    s = paper_scenario(horizon=1.0, n_points=101)
    h = s.designs()[0]
    a = simulate(s, method="conventional", engine="blocks", hinf=ServoGain(h.K))
    b = simulate(s, method="conventional", engine="blocks")
    np.testing.assert_array_equal(a.states, b.states)


@pytest.mark.parametrize("friction", ["exact", "smooth"])
def test_misspelt_block_parameters_are_refused(friction):
    s = paper_scenario(horizon=0.2, n_points=21, friction=friction)
    with pytest.raises(KeyError, match=r"unknown parameter 'crane_mp'; this block accepts"):
        simulate(s, method="conventional", engine="blocks", params={"crane_mp": 1.0})
    with pytest.raises(KeyError, match=r"unknown parameter 'hoist_omga'"):
        simulate(s, method="conventional", engine="blocks", params={"hoist_omga": 1.0})
    with pytest.raises(KeyError, match=r"unknown parameter 'omega'; no block declares it"):
        simulate(s, method="conventional", engine="blocks", params={"omega": 1.0})
    with pytest.raises(ValueError, match=r"params \(block parameters\) apply to engine='blocks'"):
        simulate(s, method="conventional", params={"crane_m_p": 1.0})


def test_methods_refuse_the_wrong_kind_of_gain():
    s = paper_scenario(horizon=0.5, n_points=51)
    hinf, _ = s.designs()
    with pytest.raises(TypeError, match="scheduled_hinf"):
        simulate(s, method="conventional", hinf=scheduled_design(s)[0])
    with pytest.raises(ValueError, match="unknown method 'pid'"):
        simulate(s, method="pid")
    # an explicit gain replaces the method's own, for the baselines too
    a = simulate(s, method="lqr", hinf=hinf)
    b = simulate(s, method="conventional")
    np.testing.assert_array_equal(a.outputs["x_p"], b.outputs["x_p"])


# --------------------------------------------------------------------------- the scheduled H-inf + MRAC method
def test_scheduled_method_setup_and_loop():
    """"scheduled": the cached designs, the scheduled MRAC's blocks under closed_loop's names, checked inputs."""
    s = paper_scenario()
    setup = method_setup(s, "scheduled")
    lpv, gain = scheduled_design(s)
    assert setup.hinf is lpv and setup.mrac is scheduled_mrac_design(s) and setup.mrac.lpv is lpv
    assert isinstance(setup.mrac, ScheduledMracDesign) and setup.adaptive and setup.scheduled
    np.testing.assert_array_equal(setup.gain.X.coeffs, gain.X.coeffs)
    sys = closed_loop(s, "scheduled", friction="smooth")
    assert {b.name for b in sys.syslist} >= {"crane", "hinf", "refmodel", "mrac"}
    assert sys.params["mrac_dead_zone"] == setup.mrac.dead_zone
    assert sys.mrac is setup.mrac
    with pytest.raises(TypeError, match="ScheduledMracDesign"):
        method_setup(s, "scheduled", mrac=s.designs()[1])
    other = design_scheduled_mrac(lpv, s.nominal_crane, dead_zone=None)
    assert method_setup(s, "scheduled", mrac=other).hinf is lpv
    with pytest.raises(ValueError, match="another LpvDesign"):
        method_setup(s, "scheduled", hinf=design_lpv(s.nominal_crane, s.l_range), mrac=other)


def test_an_lpv_designs_schedule_is_fitted_once_and_is_the_fresh_fit():
    """method_setup reuses the packed schedule of a design object; it equals ScheduledGain.from_design of it."""
    s = paper_scenario()
    lpv, _ = scheduled_design(s)
    first = method_setup(s, "scheduled_hinf", hinf=lpv).gain
    assert method_setup(s, "scheduled_hinf", hinf=lpv).gain is first
    assert method_setup(s, "scheduled", hinf=lpv, mrac=scheduled_mrac_design(s)).gain is first
    fresh = ScheduledGain.from_design(lpv)
    np.testing.assert_array_equal(first.X.coeffs, fresh.X.coeffs)
    np.testing.assert_array_equal(first.Y.coeffs, fresh.Y.coeffs)
    assert first.l_range == fresh.l_range


@pytest.mark.slow
def test_scheduled_method_meets_the_paper_targets_on_the_fast_engine():
    """simulate(method="scheduled") in the paper scenario (exact stick-slip, 10 s) meets the method's targets."""
    s = paper_scenario()
    resp = simulate(s, method="scheduled")
    assert resp.engine == "fast" and resp.success, resp.message
    m = metrics(resp, s)
    assert m["settling_time"] <= 2.5
    assert m["overshoot"] <= 0.010
    assert m["residual_swing"] <= 0.0021
    assert m["final_error"] <= 1e-4
    assert m["peak_current"] <= 3.0
    assert m["switches_after_settling"] <= 10
    assert m["switches_after_settling"] == np.sum(resp.switch_times > m["settling_time"])
    W = np.array([resp.outputs[f"W_hat[{i}]"] for i in range(3)])
    assert np.abs(W).max() > 0.1  # the adaptation acted


# ---------------------------------------------------------------------------
# the hoist servo's integral action: no rope-length offset for a load other than the design's
# ---------------------------------------------------------------------------
@pytest.mark.slow
# the hoist servo lags the rope profile for any load but the nominal one (0.401 m/s against its 0.4 m/s peak at
# 0.8 kg): inside the scheduled design's rate bound, which has a margin for it (lpv.RATE_BOUND_MARGIN), so no
# RateBoundWarning (an error here, by the project's warning filters)
@pytest.mark.filterwarnings("error::crane_control.RateBoundWarning")
@pytest.mark.parametrize("m_p", [0.3, 0.45, 0.65, 0.8])
def test_hoist_integral_action_leaves_no_rope_offset_for_any_payload(m_p):
    designed_for = CraneParameters()
    base = paper_scenario(crane=CraneParameters(m_p=m_p), design_crane=designed_for)
    settled = base.timepts >= 4.0  # the rope profile ends at 2 s

    def rope_error(scenario, method):
        resp = simulate(scenario, method)  # the fast engine
        assert resp.success, resp.message
        y = resp.outputs
        return y[resp.output_labels.index("l_ref")][settled] - y[resp.output_labels.index("l")][settled]

    pd_error = rope_error(base, "proposed")
    # the PD servo's offset is the steady state of its error equation: e = (m̂_p - m_p) g / (m̂_l omega²)
    m_l_nominal = designed_for.m_l
    offset = (designed_for.m_p - m_p) * designed_for.g / (m_l_nominal * base.hoist_omega**2)
    np.testing.assert_allclose(pd_error[-1], offset, rtol=1e-4)
    for method in ("proposed", "scheduled"):
        assert np.abs(rope_error(base.replace(hoist_omega_i=5.0), method)).max() <= 1e-4, method  # 0.1 mm
