"""Tests of the two-degree-of-freedom reference feedforward (feedforward.py).

Checked against: the Euler-Lagrange equations derived with sympy (linearised
in the swing angle) along symbolic load and rope trajectories, the frozen-l
linear model (9) by finite differences, the prefilter against
``scipy.signal.lsim`` of ``(ω/(s+ω))⁴``, the rope profile by finite
differences, the exact tracking of the linear servo model (10) in closed loop,
and, with exact stick-slip friction (slow), the lag without feedforward and
the overshoot of a naive feedforward.
"""

from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np
import pytest
import scipy.signal
from scipy.integrate import trapezoid

from crane_control._params import check_system_params
from crane_control.blocks import current_summer, hinf_gain, reference_generator, servo_augmentation
from crane_control.feedforward import (
    FEEDFORWARD_STATES,
    check_feedforward,
    default_current_limit,
    default_filter_bandwidth,
    drive_limited_bandwidth,
    nominal_peak_current,
    nominal_point,
    nominal_trajectory,
    plan_transfer,
    reference_feedforward,
    reference_filter_rhs,
    rope_derivatives,
    transfer_peaks,
)
from crane_control.gains import ServoGain
from crane_control.linear import servo_ss, trolley_matrices
from crane_control.metrics import metrics
from crane_control.parameters import CraneParameters
from crane_control.references import PositionReference, RopeProfile, TransferReference
from crane_control.scenario import RateBoundWarning, paper_scenario
from crane_control.simulate import closed_loop, simulate


def lqr_gain(l: float = 0.4, tracked: str = "load") -> ServoGain:
    """An LQR servo gain at rope length l, independent of the package's designs."""
    sys = servo_ss(l=l, tracked=tracked)
    K, _, _ = ct.lqr(sys.A, sys.B[:, :1], np.diag([100.0, 10.0, 1.0, 1.0, 1000.0]), np.eye(1))
    return ServoGain.from_python_control(K, tracked=tracked)


# ------------------------------------------------------------------ the nominal trajectory


def test_nominal_point_satisfies_the_linearised_euler_lagrange_equations(lagrange, crane):
    """Along symbolic x_p(t), l(t) the nominal (γ*, ξ*, u*) solves rows 1-2 of the sympy EOM to first order in γ."""
    sp = lagrange.sp
    t, eps = sp.symbols("t epsilon")
    subs = {sym: getattr(crane, name) for name, sym in lagrange.par.items()}
    x_p = sp.Rational(3, 10) * (1 - sp.cos(2 * t)) + sp.Rational(1, 20) * t**3
    l = sp.Rational(2, 5) + sp.Rational(1, 10) * sp.sin(sp.Rational(13, 10) * t)
    g = crane.g
    gam = x_p.diff(t, 2) / (g - l.diff(t, 2))
    xi = x_p + l * gam
    (xs, gs, ls), (xd, gd, ld), (xdd, gdd, ldd) = lagrange.q, lagrange.qd, lagrange.qdd
    # first order in the swing angle: γ -> ε γ, keep O(ε)
    rows = []
    for i in range(2):
        e = lagrange.EL[i].subs(subs).subs({gs: eps * gs, gd: eps * gd, gdd: eps * gdd})
        rows.append(sp.series(e, eps, 0, 2).removeO().subs(eps, 1))
    for t0 in (0.3, 1.1, 2.4):
        vals = {xs: xi, gs: gam, ls: l, xd: xi.diff(t), gd: gam.diff(t), ld: l.diff(t),
                xdd: xi.diff(t, 2), gdd: gam.diff(t, 2), ldd: l.diff(t, 2)}
        num = {k: float(v.subs(t, t0)) for k, v in vals.items()}
        xp_d = [float(x_p.diff(t, k).subs(t, t0)) for k in range(5)]
        l_d = [float(l.diff(t, k).subs(t, t0)) for k in range(5)]
        x, u = nominal_point(crane, xp_d, l_d)
        np.testing.assert_allclose(x, [num[xs], num[gs], num[xd], num[gd]], rtol=1e-12, atol=1e-12)
        assert x[0] - l_d[0] * x[1] == pytest.approx(xp_d[0], abs=1e-14)  # x_p* = ξ* - l γ* exactly
        row1 = float(rows[0].subs(num))  # EL_ξ = k_tj I_t - F_n, with F_n = 0
        row2 = float(rows[1].subs(num))  # EL_γ = 0
        assert row1 == pytest.approx(crane.k_tj * u, rel=1e-10, abs=1e-10)
        assert abs(row2) < 1e-10 * crane.m_p * g * num[ls]


def test_constant_rope_nominal_solves_the_frozen_linear_model_by_finite_differences(crane):
    """With l constant the nominal is a trajectory of ẋ = A_p(l) x + B_p(l) u (model (9))."""
    l = 0.35
    T = np.linspace(0.0, 3.0, 6001)
    nt = nominal_trajectory(PositionReference(), RopeProfile(l, l), crane, T, omega=12.0)
    A, B, _, C = trolley_matrices(crane, l)
    x = nt.states[:4]
    dx = np.gradient(x, T, axis=1, edge_order=2)
    res = dx - (A @ x + B * nt.current)
    scale = np.abs(dx).max(axis=1, keepdims=True)
    assert np.abs(res[:, 5:-5]).max(axis=1).max() < 1e-4 * scale.max()
    np.testing.assert_allclose(C @ x, nt.load[:1], atol=1e-14)  # design output = filtered reference


def test_integrator_input_along_the_nominal_is_the_filter_error(crane):
    """x_e*' = r - C_s x_s*: the feedback's integrator error (x_e - x_e*)' vanishes on the nominal path."""
    sc = paper_scenario()
    T = np.linspace(0.0, 6.0, 3001)
    nt = nominal_trajectory(sc.position_reference, sc.rope, crane, T)
    x_p_lin = nt.states[0] - nt.rope[0] * nt.states[1]
    np.testing.assert_allclose(x_p_lin, nt.load[0], atol=1e-13)
    dxe = np.gradient(nt.states[4], T, edge_order=2)
    np.testing.assert_allclose(dxe[2:-2], (nt.reference - x_p_lin)[2:-2], atol=1e-5)
    # the nominal integrator stores the prefilter's delay: x_e*(∞) = ∫(r - r_s) dt = r_final · 4/ω
    assert nt.states[4, -1] == pytest.approx(sc.r_final * 4.0 / nt.omega, rel=1e-6)


def test_prefilter_matches_lsim_and_has_unit_dc_gain():
    w = 11.0
    ref = PositionReference()
    T = np.linspace(0.0, 3.0, 3001)
    nt = nominal_trajectory(ref, RopeProfile(0.4, 0.4), timepts=T, omega=w)
    F = scipy.signal.lti([w**4], np.poly([-w] * 4))
    _, y, _ = scipy.signal.lsim(F, ref(T), T)
    np.testing.assert_allclose(nt.load[0], y, atol=2e-5)
    np.testing.assert_allclose(np.gradient(nt.load[3], T)[5:-5], nt.load[4][5:-5], atol=2e-2 * np.abs(nt.load[4]).max())
    assert nt.load[0, -1] == pytest.approx(ref.r_final, abs=1e-6)
    z = np.array([0.2, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(reference_filter_rhs(w, z, 0.2), 0.0)  # at rest on a constant r


def test_rope_derivatives_by_finite_differences():
    rope = RopeProfile()
    h = 1e-5
    for t in (0.1, 0.7, 1.3, 1.9):
        l, l1, l2, l3, l4 = rope_derivatives(rope, t)
        assert rope.value(t) == (l, l1, l2)
        d3 = (rope_derivatives(rope, t + h)[2] - rope_derivatives(rope, t - h)[2]) / (2 * h)
        d4 = (rope_derivatives(rope, t + h)[3] - rope_derivatives(rope, t - h)[3]) / (2 * h)
        assert l3 == pytest.approx(d3, rel=1e-6, abs=1e-9)
        assert l4 == pytest.approx(d4, rel=1e-5, abs=1e-8)
    assert rope_derivatives(rope, 3.0)[3:] == (0.0, 0.0)
    with pytest.raises(TypeError, match="RopeProfile"):
        rope_derivatives((0.4, 0.0, 0.0), 1.0)


def test_constant_reference_gives_the_static_equilibrium(crane):
    gain = lqr_gain()
    ff = reference_feedforward(gain, crane, RopeProfile(0.3, 0.3))
    r_c, x_e = 0.45, 0.07
    x = np.array([r_c, 0.0, 0.0, 0.0, x_e])
    assert np.all(ff.dynamics(5.0, x, [r_c, 0.3], {}) == 0.0)  # the block is at rest
    y = ff.output(5.0, x, [r_c, 0.3])
    np.testing.assert_allclose(y[1:6], [r_c, 0.0, 0.0, 0.0, x_e], atol=1e-15)
    assert y[6] == 0.0  # u* = 0: no current holds a load at rest (friction-free nominal)
    assert y[0] == pytest.approx(-float((gain.K @ x)[0]), rel=1e-14)
    ffc = reference_feedforward(gain, crane, RopeProfile(0.3, 0.3), f_c=2.2, f_v=6.2)
    assert ffc.output(5.0, x, [r_c, 0.3])[6] == 0.0  # nominal friction along a zero velocity


# ------------------------------------------------------------------ closed loop on the linear model


def _linear_loop(gain, l, feedforward, omega=10.0, tracked="load"):
    """Model (10) at a constant rope, closed by u = K x_s (+ u_ff); signals connected by name."""
    lin = servo_ss(l=l, tracked=tracked)
    plant = ct.ss(lin.A, lin.B, lin.C, lin.D, inputs=["I_t", "w", "r"], outputs=lin.output_labels,
                  states=lin.state_labels, name="plant")
    rope = ct.nlsys(None, lambda t, x, u, p: np.array([l, 0.0]), inputs=[], outputs=["l", "w"], name="rope")
    blocks = [plant, rope, hinf_gain(gain), reference_generator(PositionReference(), RopeProfile(l, l))]
    ignore = ["ref.l_ref", "ref.l_ref_dot", "ref.l_ref_ddot"]
    if feedforward:
        blocks += [reference_feedforward(gain, rope=RopeProfile(l, l), omega=omega, tracked=tracked),
                   current_summer(adaptive=False, feedforward=True)]
        ignore += ["nominal.u_star"] + [f"nominal.x_r[{i}]" for i in range(5)]
    else:
        blocks.append(current_summer(adaptive=False))
        ignore += ["rope.l"]
    return ct.interconnect(blocks, inplist=[], outputs=["y"] + [f"x_s[{i}]" for i in range(5)] + ["r"],
                           ignore_outputs=ignore, name="linear_loop")


def test_linear_servo_model_tracks_the_nominal_exactly_and_with_less_lag(crane):
    """On its own model (10) the 2-DOF loop follows x_s* to integration accuracy; without it the load lags."""
    l = 0.4
    gain = lqr_gain(l)
    T = np.linspace(0.0, 3.0, 301)
    opts = {"solve_ivp_method": "DOP853", "solve_ivp_kwargs": {"rtol": 1e-9, "atol": 1e-11, "max_step": 0.01}}
    with_ff = ct.input_output_response(_linear_loop(gain, l, True), T, 0.0, **opts)
    without = ct.input_output_response(_linear_loop(gain, l, False), T, 0.0, **opts)
    nt = nominal_trajectory(PositionReference(), RopeProfile(l, l), crane, T, omega=10.0)
    xs = np.array([with_ff.outputs[f"x_s[{i}]"] for i in range(5)])
    np.testing.assert_allclose(xs, nt.states, atol=1e-6 * np.abs(nt.states).max())
    r = with_ff.outputs["r"]
    lag_ff = trapezoid(np.abs(r - with_ff.outputs["y"]), T)
    lag_fb = trapezoid(np.abs(r - without.outputs["y"]), T)
    assert lag_ff < lag_fb, (lag_ff, lag_fb)
    # what is left is the prefilter's own delay: ∫(r - r_s) dt -> r_final · 4/ω (unit DC gain, four poles at -ω)
    assert lag_ff == pytest.approx(PositionReference().r_final * 4.0 / 10.0, rel=1e-3)


def test_trolley_tracked_servo_model_tracks_the_same_nominal_with_its_own_integrator(crane):
    """tracked="trolley": the loop on its model (10) follows the load's nominal, and x_e* = ∫ (r - ξ*) dt."""
    l = 0.4
    gain = lqr_gain(l, tracked="trolley")
    T = np.linspace(0.0, 3.0, 3001)
    opts = {"solve_ivp_method": "DOP853", "solve_ivp_kwargs": {"rtol": 1e-10, "atol": 1e-12, "max_step": 0.01}}
    run = ct.input_output_response(_linear_loop(gain, l, True, tracked="trolley"), T, 0.0, **opts)
    nt = nominal_trajectory(PositionReference(), RopeProfile(l, l), crane, T, omega=10.0)
    xs = np.array([run.outputs[f"x_s[{i}]"] for i in range(5)])
    np.testing.assert_allclose(xs[:4], nt.states[:4], atol=1e-6 * np.abs(nt.states).max())
    # the integrator, independently: the trapezoid rule on the nominal trolley position
    x_e = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(T) * ((nt.reference - nt.states[0])[1:]
                                                                + (nt.reference - nt.states[0])[:-1]))])
    np.testing.assert_allclose(xs[4], x_e, atol=1e-6)
    assert np.abs(x_e - nt.states[4]).max() > 1e-3  # it is not the load's integrator
    with pytest.raises(ValueError, match="tracked"):
        reference_feedforward(gain, tracked="hook")


# ------------------------------------------------------------------ bad input and hooks


def test_bad_input_is_refused(crane):
    with pytest.raises(TypeError, match="ServoGain or ScheduledGain"):
        reference_feedforward(np.ones(5))
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="nominal_omega"):
            reference_feedforward(lqr_gain(), omega=bad)
    with pytest.raises(TypeError, match="nominal_omega .* must be a real number, got True"):
        reference_feedforward(lqr_gain(), omega=True)  # a bool is not a number (_validation.positive_real)
    with pytest.raises(ValueError, match="nominal_f_c"):
        reference_feedforward(lqr_gain(), f_c=-1.0)
    with pytest.raises(TypeError, match="CraneParameters"):
        reference_feedforward(lqr_gain(), crane={"m_p": 1})
    ff = reference_feedforward(lqr_gain())
    x = np.zeros(len(FEEDFORWARD_STATES))
    with pytest.raises(KeyError, match="nominal_omga"):
        ff.dynamics(0.0, x, [0.0, 0.4], {"nominal_omga": 3.0})
    ff.dynamics(0.0, x, [0.0, 0.4], {"hoist_omega": 3.0, "gain": 1.0})  # other blocks' keys are ignored
    with pytest.raises(ValueError, match="nominal_omega"):
        ff.dynamics(0.0, x, [0.0, 0.4], {"nominal_omega": -3.0})
    with pytest.raises(ValueError, match="not finite"):
        ff.output(0.0, x, [0.0, math.nan])
    with pytest.raises(ValueError, match="rope length"):
        nominal_point(crane, [0.0] * 5, [0.0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="free fall"):
        nominal_point(crane, [0.0] * 5, [0.4, 0, 2 * crane.g, 0, 0])
    with pytest.raises(ValueError, match="starting at 0"):
        nominal_trajectory(PositionReference(), timepts=[0.5, 1.0])
    with pytest.raises(ValueError, match="l_min"):
        default_filter_bandwidth(crane, (0.0, 0.7))


def test_check_feedforward_and_the_simulate_hooks():
    assert check_feedforward(None, "scheduled") is None and check_feedforward(False, "scheduled") is None
    assert check_feedforward(True, "scheduled") == {}
    assert check_feedforward({"omega": 8.0}, "scheduled_hinf") == {"omega": 8.0}
    with pytest.raises(ValueError, match=r"unknown option\(s\) \['omga'\]"):
        check_feedforward({"omga": 8.0}, "scheduled")
    with pytest.raises(ValueError, match="coulomb_ff"):
        check_feedforward(True, "coulomb_ff")
    with pytest.raises(ValueError, match="invalid"):
        check_feedforward("yes", "scheduled")
    # the fast kernel validates the feedforward as the block does
    with pytest.raises(ValueError, match=r"nominal_omega \[rad/s\] = -1.0 is invalid"):
        simulate(paper_scenario(), "scheduled_hinf", engine="fast", feedforward={"omega": -1.0})
    with pytest.raises(ValueError, match="free fall"):
        simulate(paper_scenario(rope=RopeProfile(l_start=0.7, l_end=0.1, t_start=0.0, duration=0.15)),
                 "conventional", engine="fast", feedforward=True)


def test_default_bandwidth_scales_with_the_crane(crane):
    big = CraneParameters(g=crane.g)
    assert default_filter_bandwidth(big, (10.0, 70.0)) == pytest.approx(
        default_filter_bandwidth(crane, (0.1, 0.7)) / 10.0)


# ------------------------------------------------------------------ exact stick-slip (slow)


def _naive_loop(sc, gain):
    """The naive feedforward x_s* = [r, 0, r', 0, 0], u* = 0 of the issue's prototype."""
    from crane_control import blocks as B
    from crane_control.baselines import reference_rate
    from crane_control.methods import closed_loop_outputs
    from crane_control.plant import jib_crane

    rate = reference_rate(sc.position_reference)

    def out(t, x, u, params):
        xs = np.array([u[0], 0.0, rate(float(t)), 0.0, 0.0])
        return np.array([-float((gain.K(float(u[1])) @ xs)[0])])

    naive = ct.nlsys(None, out, name="naive", inputs=["r", "l"], outputs=["u_ff"])
    blocks = [jib_crane(sc.crane, friction="exact", name="crane"), servo_augmentation(), B.scheduled_gain(gain),
              B.hoist_servo(sc.nominal_crane), reference_generator(sc.position_reference, sc.rope), naive,
              current_summer(adaptive=False, feedforward=True)]
    outs = list(closed_loop_outputs("scheduled_hinf"))
    return ct.interconnect(blocks, inplist=[], outlist=["servo.x_s[4]" if s == "x_e" else s for s in outs],
                           outputs=outs, name="naive_loop", warn_duplicate=False)


@pytest.mark.slow
def test_exact_stick_slip_feedforward_arrives_earlier_and_does_not_wind_up():
    from crane_control.hybrid import StateBounds, simulate_hybrid
    from crane_control.simulate import initial_state

    # 3 s: both loops have settled by 2.3 s (feedforward 1.5 s) and stay settled, and the naive overshoot
    # peaks within the transfer (the settling times and that overshoot are the 4 s run's)
    sc = paper_scenario(horizon=3.0, n_points=601)
    base = metrics(simulate(sc, "scheduled_hinf", engine="blocks"), sc)
    two = simulate(sc, "scheduled_hinf", engine="blocks", feedforward=True)
    m = metrics(two, sc)
    # the prefilter's bandwidth is the drive's (feedforward.drive_limited_bandwidth), written into the run
    assert two.success and "u_ff" in two.output_labels
    assert two.feedforward == {"omega": drive_limited_bandwidth(sc.position_reference, sc.rope, sc.nominal_crane,
                                                                l_range=sc.l_range, horizon=sc.horizon)}
    assert m["settling_time"] < base["settling_time"]
    sys = closed_loop(sc, "scheduled_hinf", feedforward=True)
    naive_sys = _naive_loop(sc, sys.setup.gain)
    naive = simulate_hybrid(naive_sys, sc.timepts, None, initial_state(naive_sys, sc), rtol=sc.rtol, atol=sc.atol,
                            max_step=sc.max_step, bounds=StateBounds.from_scenario(sc))
    m_naive = metrics(naive, sc)
    # the naive feedforward's residual -r'' is stored by the integrator: a large overshoot; the nominal one has none
    assert m_naive["overshoot"] > 10 * max(m["overshoot"], base["overshoot"])


@pytest.mark.slow
def test_scheduled_mrac_tracks_the_nominal_instead_of_a_reference_model():
    sys = closed_loop(paper_scenario(), "scheduled", feedforward={"omega": 9.0})
    names = [s.name for s in sys.syslist]
    assert "refmodel" not in names and "nominal" in names and "mrac" in names
    # the adaptive law's x_r inputs are the nominal block's x_s* outputs
    i_mrac, i_nom = names.index("mrac"), names.index("nominal")
    mrac, nominal = sys.syslist[i_mrac], sys.syslist[i_nom]
    for k in range(5):  # connect_map[input, output] = 1: the law's x_r[k] input reads the nominal's x_r[k] = x_s*[k]
        row = sys.input_offset[i_mrac] + mrac.find_input(f"x_r[{k}]")
        col = sys.output_offset[i_nom] + nominal.find_output(f"x_r[{k}]")
        assert sys.connect_map[row, col] == 1 and np.count_nonzero(sys.connect_map[row]) == 1
    assert sys.params["nominal_omega"] == 9.0
    check_system_params(sys, {"nominal_omega": 8.0, "mrac_sigma": 0.1})  # the run's params reach the block
    # nominal_ is a block role prefix: the loop lets the key through and the nominal block itself refuses a
    # misspelt one, naming its valid keys
    check_system_params(sys, {"nominal_omga": 8.0})
    short = paper_scenario(horizon=0.02, n_points=3)
    with pytest.raises(KeyError, match=r"nominal_omga.*nominal_omega"):
        simulate(short, "scheduled", engine="blocks", feedforward=True, params={"nominal_omga": 8.0})


# ---------------------------------------------------------------------------
# planning a transfer that respects the drive
# ---------------------------------------------------------------------------
_S9 = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])  # the transfer's s(tau)


def _independent_peaks(crane, ref, rope, f_c, f_v, v_band=1e-2, h=2e-5):
    """max |u*| and |gamma*| from the equations of motion, with (l gamma)'' and xi' by finite differences.

    Independent of nominal_point's differentiation: x_p'' from numpy's polynomial derivative, l and l'' from
    RopeProfile.value, gamma = x_p''/(g - l''), u = (m_j x_p'' + (m_j - m_p)(l gamma)'')/k_tj plus the friction.
    """
    t = np.arange(ref.t_start, ref.t_end + h / 2, h)
    tau = (t - ref.t_start) / ref.duration
    xp = ref.distance * _S9(tau)
    xpdd = ref.distance * _S9.deriv(2)(tau) / ref.duration**2
    l, _, ldd = rope(t)
    gamma = xpdd / (crane.g - ldd)
    lg = l * gamma
    lg_dd = np.gradient(np.gradient(lg, h), h)
    xi_dot = np.gradient(xp + lg, h)
    u = (crane.m_j * xpdd + (crane.m_j - crane.m_p) * lg_dd) / crane.k_tj
    u += (f_c * np.tanh(xi_dot / v_band) + f_v * xi_dot) / crane.k_tj
    # the rope ramp's ends, where l''' jumps, hold an impulse of u* (plan_transfer's notes): the bounded part only
    kinks = np.zeros(t.size, dtype=bool)
    for t_kink in (rope.t_start, rope.t_start + rope.duration):
        kinks |= np.abs(t - t_kink) < 5 * h
    return np.abs(u[2:-2][~kinks[2:-2]]).max(), np.abs(gamma).max()


@pytest.mark.parametrize("rope", [RopeProfile(), RopeProfile(0.4, 0.4), RopeProfile(0.2, 0.65, 0.3, 1.2)],
                         ids=["hoisting", "fixed", "lowering-late"])
def test_transfer_peaks_are_the_equations_of_motion(crane, rope):
    ref = TransferReference(0.6, 1.6, 0.1)
    current, swing = transfer_peaks(ref, crane=crane, rope=rope, n_grid=4001)
    ind_current, ind_swing = _independent_peaks(crane, ref, rope, crane.f_c, crane.f_v)
    assert swing == pytest.approx(ind_swing, rel=1e-6)
    assert current == pytest.approx(ind_current, rel=2e-3)
    # friction off: the friction-free nominal of nominal_point, and the static equilibrium gamma = x_p''/g at l'' = 0
    free, _ = transfer_peaks(ref, crane=crane, rope=rope, f_c=0.0, f_v=0.0, n_grid=4001)
    assert free == pytest.approx(_independent_peaks(crane, ref, rope, 0.0, 0.0)[0], rel=2e-3)


@pytest.mark.parametrize(("kwargs", "binding"), [
    ({}, "swing"),                                                    # the default 0.2 rad binds
    ({"swing_limit": 1.0}, "current"),                                # the drive binds
    ({"swing_limit": 1.0, "rope": RopeProfile(0.4, 0.4), "distance": -1.2, "current_limit": 2.5}, "current"),
    ({"margin": 0.0, "t_start": 0.5, "distance": 0.3}, "swing"),
])
def test_planned_transfer_meets_the_limits_and_a_shorter_one_does_not(crane, kwargs, binding):
    kwargs = {"distance": 0.6, **kwargs}
    ref = plan_transfer(kwargs.pop("distance"), crane=crane, **kwargs)
    rope = kwargs.get("rope", RopeProfile())
    margin = kwargs.get("margin", 0.1)
    i_cap = (1 - margin) * kwargs.get("current_limit", 3.0)
    g_cap = (1 - margin) * kwargs.get("swing_limit", 0.2)
    assert ref.t_start == kwargs.get("t_start", 0.0)
    # checked on a grid five times denser than the planner's, and against the equations of motion
    current, swing = transfer_peaks(ref, crane=crane, rope=rope, n_grid=4001)
    ind_current, ind_swing = _independent_peaks(crane, ref, rope, crane.f_c, crane.f_v)
    assert current <= i_cap * (1 + 1e-4) and ind_current <= i_cap * (1 + 3e-3)
    assert swing <= g_cap * (1 + 1e-4) and ind_swing <= g_cap * (1 + 1e-4)
    # the binding limit is met to the bisection's tolerance: the transfer is as short as it may be
    assert (current / i_cap if binding == "current" else swing / g_cap) == pytest.approx(1.0, abs=2e-3)
    shorter = TransferReference(ref.distance, 0.9 * ref.duration, ref.t_start)
    s_current, s_swing = transfer_peaks(shorter, crane=crane, rope=rope)
    assert s_current > i_cap or s_swing > g_cap
    assert (s_current > i_cap) if binding == "current" else (s_swing > g_cap)


def test_plan_transfer_scales_with_the_crane():
    """Lengths x100 (time x10, same accelerations and currents): the same transfer, ten times longer in time."""
    lab, big = CraneParameters(), CraneParameters().scaled(length=100.0)
    kw = {"f_c": 0.0, "f_v": 0.0, "swing_limit": 1.0, "rtol": 1e-6}
    small = plan_transfer(0.6, crane=lab, rope=RopeProfile(0.4, 0.4), **kw)
    large = plan_transfer(60.0, crane=big, rope=RopeProfile(40.0, 40.0), **kw)
    assert large.duration == pytest.approx(10.0 * small.duration, rel=3e-6)


def test_plan_transfer_refuses_bad_input(crane):
    for bad, match in ((0.0, "a transfer must move"), (math.nan, "a transfer must move"),
                       (math.inf, "a transfer must move")):
        with pytest.raises(ValueError, match=match):
            plan_transfer(bad)
    with pytest.raises(TypeError, match="distance must be a real number"):
        plan_transfer("0.6")
    with pytest.raises(TypeError, match="distance must be a real number"):
        plan_transfer(True)
    with pytest.raises(ValueError, match="current_limit"):
        plan_transfer(0.6, current_limit=0.0)
    with pytest.raises(ValueError, match="swing_limit"):
        plan_transfer(0.6, swing_limit=-0.1)
    with pytest.raises(ValueError, match=r"swing_limit = 2.0 rad is invalid: it must lie in \(0, pi/2\)"):
        plan_transfer(0.6, swing_limit=2.0)
    with pytest.raises(ValueError, match=r"margin = 1.0 is invalid"):
        plan_transfer(0.6, margin=1.0)
    with pytest.raises(ValueError, match="margin"):
        plan_transfer(0.6, margin=-0.1)
    with pytest.raises(ValueError, match="rtol"):
        plan_transfer(0.6, rtol=0.5)
    with pytest.raises(ValueError, match="t_start = -1.0 s must be >= 0"):
        plan_transfer(0.6, t_start=-1.0)
    with pytest.raises(ValueError, match="f_c"):
        plan_transfer(0.6, f_c=-1.0)
    with pytest.raises(ValueError, match="v_band"):
        plan_transfer(0.6, v_band=0.0)
    with pytest.raises(TypeError, match="RopeProfile"):
        plan_transfer(0.6, rope=(0.6, 0.2))
    with pytest.raises(TypeError, match="CraneParameters"):
        plan_transfer(0.6, crane={"m_p": 1.0})
    with pytest.raises(ValueError, match="n_grid"):
        plan_transfer(0.6, n_grid=2)
    with pytest.raises(TypeError, match="TransferReference"):
        transfer_peaks(PositionReference())
    # a drive too weak for the friction it must overcome at any speed worth planning: no feasible duration
    with pytest.raises(ValueError, match="no transfer of 0.6 m up to"):
        plan_transfer(0.6, current_limit=1e-6, v_band=1e-9)


def test_plan_transfer_says_when_the_rope_ramp_ends_inside_the_transfer(crane):
    """A ramp end inside the transfer steps the nominal trolley velocity by l x_p'' [l'''] / (g - l'')^2."""
    rope = RopeProfile(0.6, 0.2, 0.0, 1.0)
    with pytest.warns(UserWarning, match=r"rope ramp ends at t = 1 s inside the transfer .* steps by"):
        ref = plan_transfer(0.6, crane=crane, rope=rope)
    # the step, from the nominal's xi' on both sides of the kink, against the closed form of the warning
    sides = [nominal_point(crane, ref.derivatives(1.0 + s), rope_derivatives(rope, 1.0 + s))[0][2]
             for s in (-1e-9, 1e-9)]
    jump = 0.4 * (2 * np.pi) ** 2
    assert abs(sides[1] - sides[0]) == pytest.approx(0.2 * abs(ref.derivatives(1.0)[2]) * jump / crane.g**2,
                                                     rel=1e-5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plan_transfer(0.6, crane=crane, rope=rope, t_start=1.0)  # after the hoisting: no kink inside


def test_feedforward_takes_a_transfers_own_derivatives(crane):
    """Given a TransferReference the nominal is nominal_point of its derivatives, not of the prefilter's states."""
    ref = TransferReference(0.6, 1.8, 0.1)
    rope = RopeProfile()
    gain = lqr_gain()
    ff = reference_feedforward(gain, crane, rope, position=ref, f_c=crane.f_c, f_v=crane.f_v)
    plain = reference_feedforward(gain, crane, rope, f_c=crane.f_c, f_v=crane.f_v)
    x = np.array([0.1, 0.2, -0.3, 0.4, 0.05])  # prefilter states that disagree with the transfer: they are unused
    for t in np.linspace(0.0, 2.5, 11):
        r, l = ref.value(t), 0.4
        y = ff.output(t, x, [r, l])
        xs4, u = nominal_point(crane, ref.derivatives(t), rope_derivatives(rope, t))
        u += (crane.f_c * math.tanh(xs4[2] / 1e-2) + crane.f_v * xs4[2]) / crane.k_tj
        assert y[ff.find_output("u_star")] == pytest.approx(u, rel=1e-15, abs=1e-15)
        np.testing.assert_array_equal(y[1:5], xs4)
        assert ff.dynamics(t, x, [r, l])[4] == 0.0  # x_e*' = r - x_p* = 0: the nominal load is on the reference
        # the default block reads its prefilter's states: xi* = r_s + l gamma*, gamma* = r_s''/(g - l'')
        l_t, _, l_dd = rope.value(t)
        assert plain.output(t, x, [r, l])[1] == pytest.approx(x[0] + l_t * x[2] / (crane.g - l_dd), rel=1e-12)
    with pytest.raises(TypeError, match="position must be a TransferReference"):
        reference_feedforward(gain, crane, rope, position=PositionReference())


def test_simulated_transfer_with_feedforward_follows_the_plan():
    """The planned transfer, its nominal fed forward: the load follows it to millimetres within the drive limit."""
    ref = plan_transfer(0.6)
    sc = paper_scenario(position_reference=ref, horizon=4.0, n_points=401)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the scheduled gain's rate bound is met with equality by the hoisting
        without = simulate(sc, "scheduled_hinf", engine="blocks")
        resp = simulate(sc, "scheduled_hinf", engine="blocks", feedforward=True)
    row = resp.output_labels.index("x_p")
    err = np.abs(resp.outputs[row] - ref(resp.time)).max()
    lag = np.abs(without.outputs[row] - ref(without.time)).max()
    assert err < 5e-3 < 0.1 < lag  # observed 3.9 mm against 0.44 m without the feedforward
    assert np.abs(resp.outputs[resp.output_labels.index("I_t")]).max() <= 3.0


# -- the drive's bandwidth ---------------------------------------------------------------------------------


def test_nominal_peak_current_is_the_integrated_nominals():
    """The exactly discretised prefilter against nominal_trajectory's DOP853 at rtol 1e-10, friction added."""
    crane = CraneParameters()
    ref, rope = PositionReference(), RopeProfile()
    T = np.linspace(0.0, 3.0, 30001)
    for omega in (6.0, 9.0):
        traj = nominal_trajectory(ref, rope, crane, timepts=T, omega=omega, max_step=1e-3)
        with_friction = traj.current + (crane.f_c * np.tanh(traj.states[2] / 1e-2) + crane.f_v * traj.states[2]) \
            / crane.k_tj
        expected = np.abs(with_friction).max()
        assert nominal_peak_current(ref, omega, rope, crane, horizon=3.0, dt=1e-3) == pytest.approx(expected,
                                                                                                     rel=5e-5)
        # the default 5 ms grid, to its stated accuracy
        assert nominal_peak_current(ref, omega, rope, crane) == pytest.approx(expected, rel=1e-3)


def test_drive_limited_bandwidth_is_the_limits_boundary():
    ref, rope, crane = PositionReference(), RopeProfile(), CraneParameters()
    w_max = default_filter_bandwidth(crane, (0.1, 0.7))
    assert drive_limited_bandwidth(ref, rope, crane, current_limit=10.0) == w_max  # the drive does not bind
    w = drive_limited_bandwidth(ref, rope, crane, current_limit=3.0, rtol=1e-4)
    assert w < w_max
    assert nominal_peak_current(ref, w, rope, crane) <= 3.0 < nominal_peak_current(ref, w * (1 + 2e-4), rope, crane)
    # the default limit is the laboratory drive's, and the result is cached (one object per argument set)
    assert default_current_limit(crane) == 3.0
    assert drive_limited_bandwidth(ref, rope, crane) is drive_limited_bandwidth(ref, rope, crane)
    # a limit that no bandwidth down to 1/1000 of the default meets is an error, not a crawl
    with pytest.raises(ValueError, match="needs more than current_limit = 1e-07 A"):
        drive_limited_bandwidth(ref, rope, crane, current_limit=1e-7)
    with pytest.raises(ValueError, match="rtol = 0.5 is invalid"):
        drive_limited_bandwidth(ref, rope, crane, rtol=0.5)


def test_default_current_limit_keeps_the_trolley_acceleration():
    lab, heavy = CraneParameters(), CraneParameters(m_t=5.0, m_p=2.0)
    accel = [c.k_tj * default_current_limit(c) / c.m_j for c in (lab, heavy)]
    assert accel[1] == pytest.approx(accel[0], rel=1e-12) and default_current_limit(heavy) > 3.0


@pytest.mark.slow
def test_two_dof_scheduled_paper_run_meets_its_targets():
    """Paper scenario, exact stick-slip, fast engine, the 2-DOF defaults: the drive bounds the prefilter."""
    sc = paper_scenario()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RateBoundWarning)  # the run stays inside the certified rope rate
        run = simulate(sc, "scheduled", feedforward=True)
    m = metrics(run, sc)
    assert run.feedforward["omega"] < default_filter_bandwidth(sc.nominal_crane, sc.l_range)
    assert m["settling_time"] <= 1.6 and m["overshoot"] <= 0.010 and m["residual_swing"] <= 0.0021
    assert m["final_error"] <= 1e-4 and m["peak_current"] <= 3.0 and m["switches_after_settling"] <= 10
    # the hoist coupling of the faster transfer takes the rope 1.3 % past the profile's 0.4 m/s, inside the
    # design's margin (lpv.RATE_BOUND_MARGIN) and so inside its certificates
    peak = np.abs(run.outputs["l_dot"]).max()
    assert 0.4 < peak <= run.hinf.rate_bound == run.mrac.certificate.rate_bound
    assert run.mrac.check().passed
