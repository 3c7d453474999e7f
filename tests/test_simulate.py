"""Closed-loop simulation of the paper scenario (issue 5)."""

import warnings

import numpy as np
import pytest

from crane_control import PolytopeExitWarning, closed_loop, metrics, paper_scenario, simulate
from crane_control.references import RopeProfile


def _sig(resp, name):
    return resp.outputs[resp.output_labels.index(name)]


@pytest.fixture(scope="module")
def paper_runs():
    s = paper_scenario()
    return s, {m: simulate(s, method=m) for m in ("conventional", "proposed")}


@pytest.mark.slow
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
def test_exact_trajectories_obey_the_friction_law(paper_runs):
    s, runs = paper_runs
    p = s.params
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
def test_proposed_outputs_and_adaptation(paper_runs):
    _, runs = paper_runs
    prop = runs["proposed"]
    for name in ("x_p", "xi", "gamma", "l", "xi_dot", "I_t", "I_h", "F_n", "W_hat[0]", "W_hat[1]", "W_hat[2]"):
        assert name in prop.output_labels
    # I_t = u_rc - u_ad
    np.testing.assert_allclose(_sig(prop, "I_t"), _sig(prop, "u_rc") - _sig(prop, "u_ad"), atol=1e-12)
    assert "W_hat[0]" not in runs["conventional"].output_labels


def test_self_convergence_at_tighter_tolerances():
    s = paper_scenario(horizon=3.0, n_points=301)
    for method in ("conventional", "proposed"):
        base = simulate(s, method=method)
        tight = simulate(s, method=method, rtol=1e-11, atol=1e-13)
        dx = np.abs(_sig(base, "x_p") - _sig(tight, "x_p")).max()
        dg = np.abs(_sig(base, "gamma") - _sig(tight, "gamma")).max()
        print(method, "self-convergence: max|dx_p| =", dx, "max|dgamma| =", dg)
        assert dx < 1e-7 and dg < 1e-6
        np.testing.assert_array_equal(base.switch_modes, tight.switch_modes)
        np.testing.assert_allclose(base.switch_times, tight.switch_times, atol=1e-6)


def test_karnopp_approaches_exact_as_band_shrinks():
    s = paper_scenario(horizon=3.0, n_points=301)
    exact = _sig(simulate(s, method="conventional"), "x_p")
    errs = []
    for band in (1e-2, 1e-3, 1e-4):
        r = simulate(s.replace(v_band=band), method="conventional", friction="karnopp", solver_method="LSODA")
        errs.append(float(np.abs(_sig(r, "x_p") - exact).max()))
    print("karnopp max|x_p - exact| for bands 1e-2, 1e-3, 1e-4:", errs)
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-4


def test_smooth_friction_runs_in_input_output_response():
    s = paper_scenario(horizon=1.0, n_points=101, friction="smooth", v_smooth=1e-2)
    r = simulate(s, method="conventional")
    assert r.friction == "smooth"
    assert np.all(np.isfinite(r.outputs))


def test_polytope_exit_warns_or_raises():
    # a badly damped hoist overshoots the 0.2 m end of the rope profile, below l_min = 0.2 m
    s = paper_scenario(horizon=3.0, n_points=301, l_range=(0.2, 0.7), hoist_zeta=0.1,
                       rope=RopeProfile(0.6, 0.2, 0.0, 1.0))
    with pytest.warns(PolytopeExitWarning, match="left the design polytope"):
        simulate(s, method="conventional")
    with pytest.raises(ValueError, match="left the design polytope"):
        simulate(s, method="conventional", on_polytope_exit="raise")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(s, method="conventional", on_polytope_exit="ignore")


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


def test_closed_loop_is_an_interconnect_of_named_blocks():
    sys = closed_loop(method="proposed", friction="smooth")
    names = [s.name for s in sys.syslist]
    assert set(names) == {"crane", "servo", "hinf", "hoist", "ref", "refmodel", "mrac", "current"}
    assert "crane_xi" in sys.state_labels and "mrac_W_hat[0]" in sys.state_labels
    conv = closed_loop(method="conventional", friction="smooth")
    # the same gain K in both methods
    np.testing.assert_array_equal(sys.hinf.K, conv.hinf.K)
