"""Tests of the cranebench adapter: the mapping, the controller states, a short paired campaign."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cranebench import METRIC_HASH, lhs_design, run_campaign
from cranebench.controllers import BASELINES
from cranebench.plants.planar import PlanarCrane, PlanarParams
from cranebench.reference import Manoeuvre
from cranebench.runner import Campaign
from scipy.integrate import quad, solve_ivp

from crane_control import equations as eq
from crane_control.blocks import scheduled_adaptive_law, scheduled_reference_model
from crane_control.cranebench_adapter import (
    RECOMMENDED,
    PackageController,
    TrackingController,
    all_controllers,
    bench_scale,
    crane_parameters,
    design_for_bench,
    design_tracking,
    hoisting_manoeuvre,
    package_controllers,
    peak_hoist_rate,
    rope_range,
    scaled_limits,
    unit_profile,
)
from crane_control.gains import ServoGain
from crane_control.hinf import HinfLimits
from crane_control.scheduled_mrac import design_scheduled_mrac

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def designs():
    return design_for_bench()


def test_mapped_parameters_make_the_package_equations_equal_cranebench_dynamics():
    pp = dataclasses.replace(PlanarParams(), c_theta=0.0, b_l=0.0)  # the terms the package does not model
    plant = PlanarCrane(pp)
    P = eq.pack_parameters(crane_parameters(pp))
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = np.array([rng.normal(), rng.uniform(5, 20), rng.uniform(-0.5, 0.5),
                      rng.normal(), rng.normal(), rng.normal()])
        u = rng.uniform(-3e4, 3e4, size=2)
        u[1] -= 4e4
        d = plant.dynamics(0.0, x, u, np.zeros(3))
        xi_dd, g_dd, l_dd = eq.accelerations(P, -x[2], x[1], -x[5], x[4], u[0], u[1], pp.b_x * x[3])
        np.testing.assert_allclose([xi_dd, l_dd, -g_dd], d[3:], rtol=1e-9, atol=1e-9)  # [x, l, theta]


def test_mapping_values():
    p = crane_parameters()
    pp = PlanarParams()
    assert p.k_tj == pytest.approx(1.0) and p.k_tl == pytest.approx(1.0)
    assert p.m_j == pytest.approx(pp.m_trolley + pp.m_payload, rel=1e-12)
    assert p.m_l == pytest.approx(pp.m_payload + pp.m_winch)
    assert (p.f_v, p.f_c, p.f_s) == (pp.b_x, 0.0, 0.0)
    with pytest.raises(TypeError, match="PlanarParams"):
        crane_parameters(p)


def test_rope_range_covers_the_design_and_the_hoisting():
    lo, hi = rope_range([Manoeuvre(), hoisting_manoeuvre()])
    l0 = PlanarParams().l0
    assert lo <= 0.75 * l0 and hi >= 1.25 * l0 + l0 / 3
    assert (lo, hi) == (8.0, 20.0)
    assert rope_range(Manoeuvre())[1] < hi
    with pytest.raises(ValueError, match="rope"):
        rope_range(Manoeuvre(hoist=-20.0))


def test_scaled_limits_follow_sqrt_g_over_l():
    k = bench_scale((8.0, 20.0))
    assert k == pytest.approx(math.sqrt(math.sqrt(0.07) / math.sqrt(160.0)))
    assert bench_scale((0.1, 0.7)) == pytest.approx(1.0)
    lim = scaled_limits((8.0, 20.0))
    base = HinfLimits()
    assert lim.decay_rate == pytest.approx(base.decay_rate * k)
    assert lim.max_pole_speed == pytest.approx(base.max_pole_speed * k)
    assert lim.cone_angle == base.cone_angle


def test_designs_are_certified_over_the_bench_rope_range(designs):
    assert designs.l_range == (8.0, 20.0)
    for l in np.linspace(*designs.l_range, 25):
        assert designs.hinf.limits.region_contains(designs.hinf.poles(l))
    assert designs.mrac.certificate.check().passed


def _frozen_run(ctrl, man, x, times):
    plant = PlanarCrane()
    ctrl.reset(plant, man)
    for t in times:
        u = ctrl(t, x)
    return u


def test_servo_integrator_is_the_exact_integral_of_the_error(designs):
    """With the plant held still, x_e(T) = ∫ r dt - y T (quintic r: RK4 substeps are exact)."""
    man = Manoeuvre()
    ctrl = PackageController(designs.hinf, designs.crane)
    x = np.array([0.7, 12.0, 0.02, 0.0, 0.0, 0.0])
    T = 10.0
    _frozen_run(ctrl, man, x, np.arange(0.0, T + 1e-9, 0.01))
    y = 0.7 + 12.0 * math.sin(0.02)  # payload position xi - l sin(gamma), gamma = -theta
    u = np.clip(T / man.t_ramp, 0, 1)
    int_r = man.distance * man.t_ramp * (2.5 * u**4 - 3.0 * u**5 + u**6)  # ∫ of the quintic
    assert ctrl.states["x_e"][0] == pytest.approx(int_r - y * T, rel=1e-9)
    # the command is K x_s (the package's sign convention), force = current (k_tj = 1)
    xs = np.array([0.7, -0.02, 0.0, 0.0, ctrl.states["x_e"][0]])
    out = ctrl(T, x)
    assert out[0] == pytest.approx(float((designs.hinf.K @ xs)[0]), rel=1e-9)


def test_hoist_integral_is_the_exact_integral_of_the_rope_error_and_enters_the_command(designs):
    """With the plant held still, e_int(T) = ∫ (l_r - l) dt (quadrature), and F_l is k_tl times the PID law."""
    man = hoisting_manoeuvre()
    ctrl = PackageController(designs.hinf, designs.crane, hoist_omega_i=0.4, substeps=8)
    x = np.array([0.7, 12.0, 0.02, 0.0, 0.0, 0.0])
    T = 6.0
    _frozen_run(ctrl, man, x, np.arange(0.0, T + 1e-9, 0.01))
    l0 = float(ctrl.x0[ctrl._idx[1]])
    expected, _ = quad(lambda t: man.rope(t, l0) - 12.0, 0.0, T, epsabs=1e-12, limit=200)
    assert ctrl.states["hoist_e_int"][0] == pytest.approx(expected, rel=1e-7)
    F_l = ctrl(T, x)[1]
    P = eq.pack_parameters(designs.crane)
    l_ref, l_ref_dot, l_ref_ddot = ctrl._rope_reference(T)
    I_h = eq.hoist_current(P, ctrl.hoist_omega, ctrl.hoist_zeta, 12.0, 0.0, l_ref, l_ref_dot, l_ref_ddot, 0.4,
                           ctrl.states["hoist_e_int"][0])
    assert F_l == pytest.approx(P[eq.P_KTL] * I_h, rel=1e-12)
    with pytest.raises(ValueError, match=r"hoist_omega_i = -1.0 must be a finite number >= 0"):
        PackageController(designs.hinf, designs.crane, hoist_omega_i=-1.0)


@pytest.mark.parametrize("method", ["proposed", "scheduled"])
def test_adaptive_states_match_a_tight_ode_solution(designs, method):
    """x_e, x_r and W_hat after 2 s of held measurement equal solve_ivp at rtol 1e-11."""
    if method == "proposed":
        man, gain, mrac = Manoeuvre(), designs.hinf, designs.mrac
    else:
        man, gain, mrac = hoisting_manoeuvre(), designs.lpv, designs.scheduled_mrac
    ctrl = PackageController(gain, designs.crane, mrac=mrac, substeps=8)
    x = np.array([0.3, 14.0, -0.01, 0.2, 0.0, 0.05])
    _frozen_run(ctrl, man, x, np.arange(0.0, 2.0 + 1e-9, 0.01))
    meas = ctrl._measure(x)
    sol = solve_ivp(lambda t, z: ctrl._rates(t, z, meas), (0.0, 2.0), np.zeros(10), rtol=1e-11, atol=1e-12,
                    method="DOP853")
    assert "hoist_e_int" not in ctrl.states and np.all(sol.y[9] == 0.0)  # the PD hoist servo: no integral
    z = np.concatenate([ctrl.states["x_e"], ctrl.states["x_r"], ctrl.states["W_hat"]])
    np.testing.assert_allclose(z, sol.y[:9, -1], rtol=1e-6, atol=1e-9 * np.abs(sol.y[:9, -1]).max())
    # the adaptive law's own sign: W_hat moved from zero
    assert np.any(ctrl.states["W_hat"] != 0.0)


def test_bare_array_gain_is_refused_and_scheduled_gain_is_used(designs):
    with pytest.raises(TypeError, match="ambiguous"):
        PackageController(np.asarray(designs.hinf.K), designs.crane)

    class Scheduled:
        def K_at(self, l):
            return designs.hinf.K * (l / 12.0)

    ctrl = PackageController(Scheduled(), designs.crane)
    x = np.array([1.0, 12.0, 0.0, 0.0, 0.0, 0.0])
    ctrl.reset(PlanarCrane(), Manoeuvre())
    u12 = ctrl(0.0, x)[0]
    x[1] = 24.0
    ctrl.reset(PlanarCrane(), Manoeuvre())
    assert ctrl(0.0, x)[0] == pytest.approx(2.0 * u12)
    assert PackageController(ServoGain(designs.hinf.K), designs.crane).name == "conventional"


# --------------------------------------------------------------------------- the scheduled method
def test_scheduled_design_has_the_package_defaults_scaled_to_the_bench_rope_range(designs):
    lpv, smrac = designs.lpv, designs.scheduled_mrac
    assert lpv.l_range == designs.l_range == (8.0, 20.0) and smrac.lpv is lpv
    # the package's defaults for a crane of l_max = 20 m, computed here from their documented rules
    assert lpv.rate_bound == pytest.approx(0.42 * math.sqrt(20.0 / 0.7), rel=1e-12)
    assert lpv.decay == pytest.approx(2.0 * math.sqrt(0.7 / 20.0), rel=1e-12)
    assert lpv.effort_weight == 1.0 and lpv.k_max is None
    assert lpv.certificate.check().passed and lpv.check().passed
    assert smrac.certificate.check().passed
    # the bench's hoisting (a quintic: peak rate 1.875 hoist / t_ramp) is inside the certified rate bound
    man = hoisting_manoeuvre()
    assert peak_hoist_rate([Manoeuvre(), man]) == pytest.approx(1.875 * man.hoist / man.t_ramp, rel=1e-6)
    assert peak_hoist_rate(man) < lpv.rate_bound
    # the default dead zone is sized by the static friction, which the bench's drive does not have
    assert designs.crane.f_s == 0.0 and smrac.dead_zone == 0.0
    # the same Φ box and adaptation time as the proposed method's
    assert smrac.phi_bounds == designs.mrac.phi_bounds
    plain = design_for_bench(scheduled=False)
    assert plain.lpv is None and plain.scheduled_mrac is None
    assert list(package_controllers(plain)) == ["conventional", "proposed", "tracking"]


def test_scheduled_design_refuses_a_manoeuvre_faster_than_its_rate_bound():
    fast = Manoeuvre(hoist=4.0, t_ramp=2.0)  # 3.75 m/s peak, bound about 2.1 m/s
    with pytest.raises(ValueError, match=r"hoists at up to 3\.75 m/s, above the scheduled design's certified"):
        design_for_bench(manoeuvres=[Manoeuvre(), fast], l_range=(8.0, 20.0))


@pytest.fixture(scope="module")
def dead_zone_design(designs):
    """The bench's scheduled design with a dead zone, to exercise the law's zone branches."""
    d = designs.scheduled_mrac
    return design_scheduled_mrac(d.lpv, designs.crane, Gamma=d.Gamma, sigma=0.2, dead_zone=0.05,
                                 phi_bounds=d.phi_bounds)


def test_scheduled_rates_and_command_are_the_package_blocks(designs, dead_zone_design):
    """The controller's ODEs and current equal the scheduled reference-model and adaptive-law blocks."""
    rng = np.random.default_rng(5)
    for smrac in (designs.scheduled_mrac, dead_zone_design):
        ctrl = PackageController(smrac.lpv, designs.crane, mrac=smrac)
        assert ctrl.name == "scheduled"
        ctrl.reset(PlanarCrane(), Manoeuvre())
        refmodel = scheduled_reference_model(smrac)
        law = scheduled_adaptive_law(smrac)
        mus = set()
        # tracking errors of P(l)-norm 0.5, 1.5 and 3 dead zones (inside, on the ramp, outside), and large ones
        for size in (0.5, 1.5, 3.0, 30.0, 300.0):
            x = np.array([rng.normal(), rng.uniform(8.5, 19.5), 0.02 * rng.normal(),
                          rng.normal(), rng.normal(), 0.02 * rng.normal()])
            meas = ctrl._measure(x)
            xs = np.array([meas[0], meas[1], meas[2], meas[3], rng.normal()])
            direction = rng.normal(size=5)
            unit = math.sqrt(direction @ np.linalg.inv(smrac.lpv.X(meas[4])) @ direction)
            xr = xs + direction * (size * (smrac.dead_zone or 0.05) / unit)
            W = rng.normal(size=3)
            z = np.concatenate([[xs[4]], xr, W, [0.0]])  # the last: the hoist servo's integral (none here)
            t = rng.uniform(0.0, 20.0)
            dz = ctrl._rates(t, z, meas)
            l = meas[4]
            r = ctrl.man.position(t)
            np.testing.assert_allclose(dz[1:6], refmodel.dynamics(t, xr, [r, l]), rtol=1e-10, atol=1e-12)
            u_law = np.concatenate([xs, xr, [l]])
            np.testing.assert_allclose(dz[6:9], law.dynamics(t, W, u_law), rtol=1e-10,
                                       atol=1e-12 * np.abs(dz[6:9]).max())
            if smrac.dead_zone > 0:
                e = xr - xs
                mu = np.clip(math.sqrt(e @ np.linalg.inv(smrac.lpv.X(l)) @ e) / smrac.dead_zone - 1.0, 0.0, 1.0)
                mus.add("inside" if mu == 0.0 else "outside" if mu == 1.0 else "ramp")
            # the current: K(l) x_s - u_ad, with u_ad the block's output
            ctrl._z = z.copy()
            ctrl._t_prev = None
            I_t = ctrl(t, x)[0]
            feedback = float((smrac.lpv.K(l) @ xs)[0])
            expected = feedback - float(law.output(t, W, u_law)[0])
            assert I_t == pytest.approx(expected, rel=1e-10, abs=1e-10 * abs(feedback))
        if smrac.dead_zone > 0:
            assert mus == {"inside", "ramp", "outside"}


def test_scheduled_gain_is_held_at_the_ends_of_its_range(designs):
    ctrl = package_controllers(designs)["scheduled"]
    ctrl.reset(PlanarCrane(), Manoeuvre())
    np.testing.assert_array_equal(ctrl._K(30.0), designs.lpv.K(20.0).ravel())
    np.testing.assert_array_equal(ctrl._K(2.0), designs.lpv.K(8.0).ravel())
    np.testing.assert_allclose(ctrl._K(12.5), designs.lpv.K(12.5).ravel(), rtol=1e-12)
    with pytest.raises(ValueError, match="pass gain=mrac.lpv"):
        PackageController(designs.hinf, designs.crane, mrac=designs.scheduled_mrac)
    with pytest.raises(ValueError, match="dead-zone sigma law"):
        PackageController(designs.lpv, designs.crane, mrac=designs.scheduled_mrac, law="emod")


def test_a_diverging_controller_state_raises_or_is_recorded(designs):
    """on_divergence: "raise" stops with FloatingPointError; "record" notes (run, t) and commands NaN."""
    x = np.array([0.0, 12.0, 0.0, 0.0, 0.0, 0.0])
    bad = x.copy()
    bad[3] = np.inf  # an infinite trolley speed makes the reference model's error, hence Ŵ', non-finite
    loud = PackageController(designs.lpv, designs.crane, mrac=designs.scheduled_mrac)
    loud.reset(PlanarCrane(), Manoeuvre())
    with np.errstate(all="ignore"):  # the command from the infinite measurement itself is not finite either
        loud(0.0, bad)
    with np.errstate(all="ignore"), pytest.raises(FloatingPointError, match="scheduled: controller state became "
                                                                            "non-finite at t = 0.01 s"):
        loud(0.01, x)
    quiet = PackageController(designs.lpv, designs.crane, mrac=designs.scheduled_mrac, on_divergence="record")
    for run in range(2):
        quiet.reset(PlanarCrane(), Manoeuvre())
        assert np.all(np.isfinite(quiet(0.0, x)))
        if run == 1:
            with np.errstate(all="ignore"):
                quiet(0.01, bad)
            assert np.all(np.isnan(quiet(0.02, x))) and np.all(np.isnan(quiet(0.03, x)))  # NaN from then on
    assert quiet.divergences == [(1, 0.02)]
    quiet.reset(PlanarCrane(), Manoeuvre())  # a new run starts from a finite state again
    assert np.all(np.isfinite(quiet(0.0, x)))
    with pytest.raises(ValueError, match="on_divergence = 'ignore' is invalid"):
        PackageController(designs.hinf, designs.crane, on_divergence="ignore")


@pytest.mark.slow
@pytest.mark.parametrize("man", [Manoeuvre(), hoisting_manoeuvre()], ids=["default", "hoisting"])
def test_short_paired_campaign_every_controller(designs, man, tmp_path):
    ctrls = all_controllers(designs, on_divergence="record")
    assert list(ctrls) == list(BASELINES) + ["conventional", "proposed", "scheduled", "tracking"]
    # the package's controllers and one of cranebench's own on the same realisations: the other baselines
    # are cranebench's code run through the same runner (each controller costs the bench's plant about 7 s
    # a realisation), and benchmarks/bench_cranebench.py runs them all. The hoisting campaign runs the
    # package's three alone: what it adds is the package's gains under hoisting, and the bench's own
    # controller in a paired campaign with them is the default manoeuvre's.
    first = next(iter(BASELINES)) if man.hoist == 0.0 else None
    ctrls = {name: c for name, c in ctrls.items() if name not in BASELINES or name == first}
    camp = Campaign(name="short", manoeuvre=man, controllers=ctrls)
    packed = run_campaign(camp, lhs_design(n=2), outdir=tmp_path, progress=False)
    ledger = (tmp_path / "short_ledger.json").read_text(encoding="utf-8")
    assert METRIC_HASH in ledger
    # The scheduled method's gains reach ~3e7 on the bench's crane (~500x the constant H∞ gain's); against
    # cranebench's force slew limit it leaves the swing bound and can diverge on a realisation
    # (benchmarks/cranebench_results.md). What must hold for it too: nothing is lost silently, so a
    # non-finite metric belongs to a realisation whose divergence the controller recorded.
    diverged = {run for run, _ in ctrls["scheduled"].divergences}
    for name, metrics in packed.items():
        for key, values in metrics.items():
            assert values.shape == (2,), (name, key, values)
            bad = set(np.flatnonzero(~np.isfinite(values)).tolist())
            if name == "scheduled":
                assert bad <= diverged, (name, key, values, ctrls[name].divergences)
            else:
                assert not bad, (name, key, values)
    for name in ("conventional", "proposed"):
        assert ctrls[name].divergences == []
        assert np.all(packed[name]["peak_swing"] <= camp.swing_bound_deg), packed[name]["peak_swing"]
        assert np.all(packed[name]["bound_ok"] == 1.0)
        # the load arrives (within 0.5 m of 20 m over the last 5 s) even though the servo lags
        assert np.all(packed[name]["final_pos_err"] < 0.5)
    # the 2-DOF trolley tracking: on the trajectory within centimetres, inside the swing bound
    assert ctrls["tracking"].divergences == []
    assert np.all(packed["tracking"]["bound_ok"] == 1.0), packed["tracking"]["peak_swing"]
    # (cranebench's LQR: median ISE 0.13 m² s and final error 0.028 m on its default design)
    assert np.all(packed["tracking"]["ise_pos"] < 0.05), packed["tracking"]["ise_pos"]
    assert np.all(packed["tracking"]["final_pos_err"] < 0.03), packed["tracking"]["final_pos_err"]
    if first is not None:  # against the bench's PD on the same realisations
        assert np.all(packed["tracking"]["ise_pos"] < packed[first]["ise_pos"] / 10)


def test_the_package_does_not_import_cranebench():
    """cranebench is an optional extra: ``import crane_control`` must not pull it in."""
    code = "import sys, crane_control; assert 'cranebench' not in sys.modules, 'cranebench imported'"
    subprocess.run([sys.executable, "-c", code], check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})


def test_package_controller_refuses_a_trolley_integrator_gain():
    """Its integrator is the paper's x_e' = r - x_p: a trolley-tracked gain would run another loop."""
    from crane_control.cranebench_adapter import PackageController, crane_parameters
    from crane_control.gains import ServoGain

    gain = ServoGain([-5.0, -6.0, -4.0, -1.0, 3.0], tracked="trolley")
    with pytest.raises(ValueError, match="tracks the trolley position"):
        PackageController(gain, crane_parameters())


# -- the 2-DOF trolley tracking ---------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["quintic", "trapezoid"])
def test_unit_profile_is_cranebench_position_and_velocity_and_their_derivative(kind):
    man = Manoeuvre(kind=kind, distance=7.0, t_ramp=9.0)
    h = 1e-5
    for t in np.linspace(-1.0, 10.0, 223):
        s, s_dot, s_ddot = unit_profile(man, float(t))
        assert s * 7.0 == pytest.approx(man.position(t), abs=1e-12)
        assert s_dot * 7.0 == pytest.approx(man.velocity(t), abs=1e-12)
        # s'' against a central difference of cranebench's own velocity, away from the kinks of s''
        if kind == "quintic" or all(abs(t - k) > 2 * h for k in (1.35, 7.65)):
            fd = (man.velocity(t + h) - man.velocity(t - h)) / (2 * h * 7.0)
            assert s_ddot == pytest.approx(fd, abs=1e-7)
    with pytest.raises(ValueError, match="manoeuvre.kind = 'sine' is unknown"):
        unit_profile(Manoeuvre(kind="sine"), 1.0)


def test_tracking_gain_is_the_lqr_of_its_documented_weights():
    """Q and R from the bench's sizes (computed here from the docstring's rule) and python-control's lqr."""
    import control as ct

    from crane_control.linear import servo_matrices

    d = design_tracking()
    p = crane_parameters()
    e, g_m, v, F = 0.2, math.radians(4.8), 1.875, 40.0e3  # tolerance, swing bound, 20 m/20 s quintic, u_max
    l = math.sqrt(8.0 * 20.0)
    w = math.sqrt(p.g / l)
    Q = np.diag([1 / e**2, 1 / g_m**2, 1 / v**2, 1 / (g_m * w) ** 2, (w / e) ** 2])
    A, B, _, _ = servo_matrices(p, l, "trolley")
    K, _, _ = ct.lqr(A, B, Q, np.array([[1 / F**2]]))
    np.testing.assert_allclose(d.gain.K, -K, rtol=1e-9)
    assert d.gain.tracked == "trolley" and d.l_design == pytest.approx(l) and d.speed == pytest.approx(v)
    # the frozen loops over the rope range, continuous and behind the 10 ms ZOH, as recorded
    assert d.slowest_pole < 0 and d.sampled_radius < 1
    with pytest.raises(ValueError, match=r"tolerance = 0.0 is invalid: it must be finite and > 0 \[m\]"):
        design_tracking(tolerance=0.0)
    with pytest.raises(ValueError, match=r"swing_limit = 2.0 is invalid: it must be in \(0, 1.5708\) \[rad\]"):
        design_tracking(swing_limit=2.0)
    with pytest.raises(ValueError, match=r"does not stabilise the frozen loop at l = 8 m: .* ZOH spectral radius"):
        design_tracking(tolerance=1e-4)  # a gain too stiff for the 10 ms period


def test_tracking_nominal_is_exact_for_the_undamped_linear_model():
    """With ζ* = 0, the nominal current drives the package's linear model along the trajectory from rest.

    The frozen-l servo model at the bench's 12 m rope (no hoisting), integrated by solve_ivp with u*(t),
    puts the trolley on cranebench's ``position(t)``: the nominal is the model's own solution.
    """
    from crane_control.linear import servo_matrices

    d = design_tracking()
    p = crane_parameters()
    ctrl = TrackingController(d, p, swing_damping=0.0, substeps=8)
    man = Manoeuvre()
    plant = PlanarCrane()
    ctrl.reset(plant, man)
    ts = np.arange(0.0, 25.0 + 1e-9, 0.01)
    u_star = []
    for t in ts:  # the plant held at rest: the nominal's states do not depend on the measurement
        ctrl(float(t), plant.initial_state())
        u_star.append(ctrl.nominal_current(float(t)))
    A, B, B_ef, _ = servo_matrices(p, 12.0, "trolley")
    # the nominal's own current at the sample instants, cubic between (the states are smooth)
    from scipy.interpolate import CubicSpline

    u_of = CubicSpline(ts, np.array(u_star))

    def trolley(t, x):  # the trolley model: the drive and the viscous friction w = -f_v xi' (matched, B_ef)
        return A[:4, :4] @ x + B[:4, 0] * u_of(t) - B_ef[:4, 0] * p.f_v * x[2]

    sol = solve_ivp(trolley, (0.0, 25.0), np.zeros(4), t_eval=ts, rtol=1e-10, atol=1e-12)
    ref = np.array([man.position(t) for t in ts])
    assert np.abs(sol.y[0] - ref).max() < 1e-4  # [m], on a 20 m transfer
    assert ctrl.states["gamma_star"][0] == pytest.approx(sol.y[1, -1], abs=1e-6)


def test_tracking_states_match_a_tight_ode_solution():
    """x_e and the nominal swing after 3 s of held measurement equal solve_ivp at rtol 1e-11 (hoisting)."""
    d = design_tracking()
    man = hoisting_manoeuvre()
    ctrl = TrackingController(d, crane_parameters(), substeps=8, hoist_omega_i=0.3)
    x = np.array([0.3, 14.0, -0.01, 0.2, 0.0, 0.05])
    _frozen_run(ctrl, man, x, np.arange(0.0, 3.0 + 1e-9, 0.01))
    meas = ctrl._measure(x)
    sol = solve_ivp(lambda t, z: ctrl._rates(t, z, meas), (0.0, 3.0), np.zeros(4), rtol=1e-11, atol=1e-13,
                    method="DOP853")
    z = np.concatenate([ctrl.states["x_e"], ctrl.states["gamma_star"], ctrl.states["hoist_e_int"]])
    np.testing.assert_allclose(z, sol.y[:, -1], rtol=1e-6, atol=1e-10)
    # the command: u* + K (x_s - x_s*) and the hoist's PID law
    r, v, _, l_r, l_r_dot, l_r_ddot = ctrl._nominal(3.0)
    xi, gamma, xi_dot, gamma_dot, l, l_dot = meas
    dev = np.array([xi - r, gamma - z[1], xi_dot - v, gamma_dot - z[2], z[0]])
    F_x, _ = ctrl(3.0, x)
    assert F_x == pytest.approx(ctrl.nominal_current(3.0) + float((d.gain.K @ dev)[0]), rel=1e-12)


def test_tracking_controller_refuses_a_load_integrator_gain_and_bad_damping(designs):
    with pytest.raises(ValueError, match="integrates the trolley position error"):
        TrackingController(designs.hinf, designs.crane)
    with pytest.raises(ValueError, match="swing_damping = -0.1 is invalid"):
        TrackingController(designs.tracking, designs.crane, swing_damping=-0.1)
    assert RECOMMENDED in all_controllers(designs)


def test_gain_bounded_designs_with_the_trolley_integrator_are_feasible_on_the_bench_crane():
    """design_hinf and design_lpv with k_max, x_e' = r - xi and (H∞) the load channel, on the bench's crane."""
    from crane_control.hinf import design_hinf
    from crane_control.lpv import design_lpv

    p, lr = crane_parameters(), (8.0, 20.0)
    base = scaled_limits(lr)
    limits = HinfLimits(decay_rate=base.decay_rate, cone_angle=base.cone_angle,
                        max_pole_speed=base.max_pole_speed, max_gain=3e5)
    hinf = design_hinf(p, lr, limits=limits, tracked="trolley", load_disturbance=True, grid=40)
    assert hinf.check(grid=40).passed and np.linalg.norm(hinf.K, 2) <= 3e5 * (1 + 1e-6)
    assert hinf.closed_loop(12.0).input_labels == ["w", "w_load"]
    lpv = design_lpv(p, lr, tracked="trolley", k_max=1e6)
    assert lpv.check().passed and lpv.max_gain_norm() <= 1e6 * (1 + 1e-6)
