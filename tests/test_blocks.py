"""The controller blocks: signals and equations, block parameters that compose like
python-control's, the gain convention, and the closed loop assembled from them."""

from types import SimpleNamespace

import control as ct
import numpy as np
import pytest

import crane_control as cc
import crane_control.methods as methods_module
from crane_control import CraneParameters, ServoGain, closed_loop, mrac
from crane_control.blocks import (
    BasisMatrix,
    ScheduledGain,
    adaptive_law,
    coulomb_feedforward,
    current_summer,
    hinf_gain,
    hoist_servo,
    reference_generator,
    reference_model,
    scheduled_gain,
    servo_augmentation,
)
from crane_control.gains import GAIN_CONVENTION
from crane_control.linear import servo_matrices, servo_ss
from crane_control.methods import ADAPTIVE_METHODS, ADAPTIVE_OUTPUTS, CLOSED_LOOP_OUTPUTS, METHODS, closed_loop_outputs
from crane_control.references import PositionReference, RopeProfile

P0 = CraneParameters()
L_RANGE = (0.1, 0.7)
SERVO = [f"x_s[{i}]" for i in range(5)]


@pytest.fixture(scope="module")
def hinf_like():
    A, B, _, _ = servo_matrices(P0, 0.1)
    K, _, _ = ct.lqr(A, B, np.diag([10.0, 10.0, 1.0, 1.0, 100.0]), 1.0)
    return SimpleNamespace(K=-np.asarray(K), crane=P0, l_range=L_RANGE, polytope="affine")


@pytest.fixture(scope="module")
def design(hinf_like):
    return mrac.design_mrac(hinf_like)


# --- the blocks' equations --------------------------------------------------------------------


def test_servo_augmentation_integrates_error_and_passes_states():
    s = servo_augmentation()
    u = np.array([0.3, 0.1, 0.02, -0.5, 0.7, 0.08])  # r, xi, gamma, xi_dot, gamma_dot, x_p
    np.testing.assert_array_equal(s.dynamics(0.0, [1.5], u), [0.3 - 0.08])
    np.testing.assert_array_equal(s.output(0.0, [1.5], u), [0.1, 0.02, -0.5, 0.7, 1.5])
    with pytest.raises(KeyError, match=r"servo: unknown parameter 'servo_foo'; this block accepts \[\]"):
        s.dynamics(0.0, [0.0], u, params={"servo_foo": 1})


def test_hinf_gain_is_a_static_state_space():
    K = np.array([[-1.0, 2.0, -3.0, 4.0, 5.0]])
    g = hinf_gain(ServoGain(K))
    assert isinstance(g, ct.StateSpace) and g.nstates == 0
    x = np.array([0.1, -0.2, 0.3, 0.4, 0.5])
    assert np.ravel(g.output(0, [], x))[0] == pytest.approx(float((K @ x)[0]))
    with pytest.raises(ValueError, match="5 entries"):
        hinf_gain(ServoGain(np.ones(4)))
    with pytest.raises(ValueError, match="finite"):
        hinf_gain(ServoGain(np.array([np.nan, 0, 0, 0, 0])))


@pytest.mark.parametrize("bare", [np.array([[-1.0, 2.0, -3.0, 4.0, 5.0]]), [1.0, 2.0, 3.0, 4.0, 5.0]])
def test_hinf_gain_refuses_a_bare_array(bare):
    with pytest.raises(TypeError, match="bare array is ambiguous") as info:
        hinf_gain(bare)
    assert GAIN_CONVENTION in str(info.value)


def test_python_control_lqr_gain_gives_python_controls_own_closed_loop():
    """ServoGain.from_python_control(ct.lqr gain) closes the same loop as ct.create_statefbk_iosystem."""
    plant = servo_ss(l=0.4)[1:, 0]  # input u_rc, outputs x_s[0..4] = the state
    plant = ct.ss(plant.A, plant.B, plant.C, plant.D, inputs=["u_rc"], outputs=SERVO, name="plant")
    K_ct, _, _ = ct.lqr(plant, np.diag([10.0, 10.0, 1.0, 1.0, 100.0]), np.eye(1))
    ours = ct.interconnect([plant, hinf_gain(ServoGain.from_python_control(K_ct))], inplist=[],
                           outlist=SERVO, name="ours")
    _, theirs = ct.create_statefbk_iosystem(plant, K_ct)
    np.testing.assert_allclose(ours.A, theirs.A, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ours.A, plant.A - plant.B @ K_ct, rtol=1e-12, atol=1e-12)
    # and the same response of the linear loop from an initial state
    x0 = np.array([0.1, 0.05, 0.0, 0.0, -0.02])
    T = np.linspace(0.0, 3.0, 301)
    r_ours = ct.initial_response(ours, T, x0)
    r_theirs = ct.initial_response(theirs[:5, :], T, x0)
    np.testing.assert_allclose(r_ours.outputs, r_theirs.outputs, rtol=1e-9, atol=1e-12)
    # the sign matters: the bare python-control gain in the package's convention destabilises
    bad = ct.interconnect([plant, hinf_gain(ServoGain(K_ct))], inplist=[], outlist=SERVO)
    assert np.linalg.eigvals(bad.A).real.max() > 0 > np.linalg.eigvals(ours.A).real.max()


def test_current_summer_signs():
    s = current_summer(adaptive=True)
    assert s.output(0, [], [2.0, 0.5])[0] == pytest.approx(1.5)
    assert current_summer(adaptive=False).output(0, [], [2.0])[0] == pytest.approx(2.0)


def test_hoist_servo_holds_the_load_and_gives_pd_dynamics():
    p = CraneParameters()
    h = hoist_servo(p, omega=10.0, zeta=0.7)
    # at the reference and at rest: pure gravity compensation, k_tl I_h = -m_p g (I_h < 0 holds the load)
    I_h = h.output(0, [], [0.4, 0.0, 0.4, 0.0, 0.0])[0]
    assert I_h < 0 and p.k_tl * I_h == pytest.approx(-p.m_p * p.g)
    # an error of 1 cm gives the PD acceleration omega^2 e (times m_l)
    I_h2 = h.output(0, [], [0.39, 0.0, 0.4, 0.0, 0.0])[0]
    assert p.k_tl * (I_h2 - I_h) == pytest.approx(p.m_l * 100 * 0.01)
    with pytest.raises(ValueError, match="omega"):
        hoist_servo(p, omega=-1.0)


def test_hoist_servo_with_integral_action_places_the_three_error_poles():
    """The PID servo on row 3 (held trolley, gamma = 0): the poles of the rope-length error are those asked for.

    The error loop ``m_l e'' = -k_tl dI_h`` closed through the block, with its integral state, is linear;
    its matrix is read off the block by finite differences and compared with the roots of
    ``(s² + 2 zeta omega s + omega²)(s + omega_i)``.
    """
    p = CraneParameters()
    w, z, wi = 12.0, 0.8, 3.0
    h = hoist_servo(p, omega=w, zeta=z, omega_i=wi)
    assert h.state_labels == ["e_int"] and h.params == {"hoist_omega": w, "hoist_zeta": z, "hoist_omega_i": wi}

    def error_rates(v):  # v = (e_int, e, e'): the rope follows l = l_ref - e, with l_ref = 0.4 at rest
        e_int, e, e_dot = v
        u = [0.4 - e, -e_dot, 0.4, 0.0, 0.0]
        I_h = h.output(0, [e_int], u)[0]
        l_ddot = (p.k_tl * I_h + p.m_p * p.g) / p.m_l
        return np.array([h.dynamics(0, [e_int], u)[0], e_dot, -l_ddot])

    A = np.column_stack([(error_rates(d) - error_rates(-d)) / 2e-6 for d in 1e-6 * np.eye(3)])
    expected = np.roots(np.polymul([1.0, 2 * z * w, w * w], [1.0, wi]))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A)), np.sort_complex(expected), rtol=1e-6)


def test_hoist_servo_integral_action_is_validated():
    assert hoist_servo(P0).nstates == 0 and hoist_servo(P0, omega_i=0.0).nstates == 0
    for bad in (-1.0, float("nan"), True, "5"):
        with pytest.raises(ValueError, match=r"omega_i must be a finite number >= 0 \[rad/s\]"):
            hoist_servo(P0, omega_i=bad)
    pid = hoist_servo(P0, omega_i=5.0)
    u = [0.39, 0.0, 0.4, 0.0, 0.0]
    # omega_i = 0 at run time keeps the state but reads it with k_i = 0: the PD servo's current
    assert pid.output(0, [1.0], u, {"hoist_omega_i": 0.0}) == hoist_servo(P0).output(0, [], u)
    with pytest.raises(ValueError, match=r"hoist: hoist_omega_i must be a finite number >= 0, got -2"):
        pid.output(0, [0.0], u, {"hoist_omega_i": -2})
    with pytest.raises(KeyError, match="unknown parameter 'hoist_omega_i'"):  # the PD servo has no integral
        hoist_servo(P0).output(0, [], u, {"hoist_omega_i": 5.0})


def test_hoist_tunables_at_evaluation_equal_a_block_built_with_them():
    built = hoist_servo(P0, omega=15.0, zeta=0.6)
    runtime = hoist_servo(P0)
    assert runtime.params == {"hoist_omega": 20.0, "hoist_zeta": 1.0}
    u = [0.39, 0.01, 0.4, -0.02, 0.3]
    assert runtime.output(0, [], u, {"hoist_omega": 15.0, "hoist_zeta": 0.6}) == built.output(0, [], u)
    with pytest.raises(ValueError, match=r"hoist: hoist_zeta must be a finite number > 0, got -1"):
        runtime.output(0, [], u, {"hoist_zeta": -1})
    with pytest.raises(KeyError, match=r"unknown parameter 'hoist_omga'; this block accepts \['hoist_omega'"):
        runtime.output(0, [], u, {"hoist_omga": 1.0})


def test_reference_generator_outputs():
    ref = reference_generator(PositionReference(0.5, 8.33), RopeProfile(0.6, 0.3, 0.0, 2.0))
    y = ref.output(1.0, [], [])
    assert y[0] == pytest.approx(0.5 * (1 - np.exp(-8.33)))
    l, ld, ldd = RopeProfile(0.6, 0.3, 0.0, 2.0).value(1.0)
    np.testing.assert_allclose(y[1:], [l, ld, ldd])
    with pytest.raises(KeyError, match="ref_bogus"):
        ref.output(1.0, [], [], {"ref_bogus": 1})


# --- reference model (21) and adaptive law (22) -------------------------------------------
def test_reference_model_dynamics_eq21(design):
    ref = reference_model(design)
    assert ref.input_labels == ["r", "l"]
    assert ref.state_labels == [f"x_r[{i}]" for i in range(5)]
    assert ref.output_labels == [f"x_r[{i}]" for i in range(5)]
    rng = np.random.default_rng(2)
    K = np.asarray(design.K)
    for _ in range(5):
        x = rng.normal(size=5)
        r, l = rng.normal(), rng.uniform(0.1, 0.7)
        A_s, B_s, _, _ = servo_matrices(P0, l)
        expect = (A_s + B_s @ K) @ x + np.array([0, 0, 0, 0, 1.0]) * r
        np.testing.assert_allclose(ref.dynamics(0.0, x, [r, l]), expect, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ref.output(0.0, x, [r, l]), x)
    for bad in (0.0, -0.2, np.inf, np.nan):
        with pytest.raises(ValueError, match="rope length"):
            ref.dynamics(0.0, np.zeros(5), [0.0, bad])
    with pytest.raises(KeyError):
        ref.dynamics(0.0, np.zeros(5), [0.0, 0.3], {"refmodel_bogus": 1})


def _numpy_rates(design, law, x, u, params=None):
    params = params or {}
    g = np.asarray(params.get("mrac_Gamma", design.gamma_s), dtype=float)
    f_cv = params.get("mrac_f_cv", design.f_cv)
    x_s, x_r, l = u[:5], u[5:10], u[10]
    _, B_s, _, _ = servo_matrices(P0, l)
    s = float((x_r - x_s) @ np.asarray(design.P) @ B_s[:, 0])
    phi = np.array([-abs(x_s[4]) * np.tanh(f_cv * P0.k_tj * x_s[4]), -np.tanh(f_cv * x_s[2]), -x_s[2]])
    if law == "sigma":
        return -g * phi * s - params.get("mrac_sigma", design.sigma) * x, phi
    if law == "emod":
        return -g * (phi * s + params.get("mrac_sigma_e", design.sigma_e) * abs(s) * x), phi
    y = -phi * s
    wm, ep = params.get("mrac_W_max", design.W_max), params.get("mrac_eps", design.proj_eps)
    f = ((1 + ep) * x @ x - wm**2) / (ep * wm**2)
    gy = g * y
    if f > 0 and x @ gy > 0:
        return gy - f * (g * x) * (x @ gy) / (x @ (g * x)), phi
    return gy, phi


@pytest.mark.parametrize("law", mrac.ADAPTIVE_LAWS)
def test_adaptive_law_dynamics_eq22(design, law):
    sys = adaptive_law(design, law=law)
    assert sys.state_labels == [f"W_hat[{i}]" for i in range(3)]
    assert sys.output_labels == ["u_ad"] + [f"W_hat[{i}]" for i in range(3)]
    assert sys.input_labels == [f"x_s[{i}]" for i in range(5)] + [f"x_r[{i}]" for i in range(5)] + ["l"]
    rng = np.random.default_rng(3)
    for k in range(8):
        x = rng.normal(size=3) * (3.0 if k % 2 else 0.5)  # inside and outside the projection ball
        u = np.concatenate([rng.normal(size=10) * 0.2, [rng.uniform(0.1, 0.7)]])
        if law == "projection" and k % 2:
            x *= design.W_max / np.linalg.norm(x) * 0.99  # inside the ball, f > 0
        expect, phi = _numpy_rates(design, law, x, u)
        np.testing.assert_allclose(sys.dynamics(0.0, x, u), expect, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(sys.output(0.0, x, u), np.concatenate([[x @ phi], x]), rtol=1e-12)
    # parameters override the design's defaults
    prm = {"mrac_Gamma": [1.0, 2.0, 3.0], "mrac_f_cv": 7.0, "crane_mode": None,
           {"sigma": "mrac_sigma", "emod": "mrac_sigma_e", "projection": "mrac_eps"}[law]: 0.3}
    x, u = rng.normal(size=3), np.concatenate([rng.normal(size=10), [0.3]])
    expect, _ = _numpy_rates(design, law, x, u, prm)
    np.testing.assert_allclose(sys.dynamics(0.0, x, u, prm), expect, rtol=1e-11, atol=1e-12)


def test_adaptive_law_parameter_errors(design):
    sys = adaptive_law(design)
    x, u = np.zeros(3), np.concatenate([np.zeros(10), [0.3]])
    with pytest.raises(KeyError, match="mrac_gamma"):
        sys.dynamics(0.0, x, u, {"mrac_gamma": 1.0})
    with pytest.raises(KeyError, match="mrac_W_max"):  # a parameter of another law
        sys.dynamics(0.0, x, u, {"mrac_W_max": 1.0})
    # a key without the block's prefix belongs to another block (a user's "sigma") and is ignored
    xa, ua = np.array([0.3, -0.2, 0.5]), np.concatenate([np.linspace(-0.2, 0.2, 10), [0.3]])
    np.testing.assert_array_equal(sys.dynamics(0.0, xa, ua, {"sigma": 1.0}), sys.dynamics(0.0, xa, ua))
    sys.dynamics(0.0, x, u, {"crane_mode": None, "hinf_foo": 1})  # other roles are ignored
    with pytest.raises(ValueError, match="positive definite"):
        sys.dynamics(0.0, x, u, {"mrac_Gamma": [1.0, -1.0, 1.0]})
    with pytest.raises(ValueError, match="mrac_sigma"):
        sys.dynamics(0.0, x, u, {"mrac_sigma": -0.1})
    with pytest.raises(ValueError, match="rope length"):
        sys.dynamics(0.0, x, np.concatenate([np.zeros(10), [0.0]]))
    with pytest.raises(ValueError, match="unknown adaptive law"):
        adaptive_law(design, law="sigma-mod")




def test_reference_model_refuses_a_bare_array_gain(design):
    with pytest.raises(TypeError, match="bare array is ambiguous"):
        reference_model(np.asarray(design.K), P0)
    np.testing.assert_array_equal(reference_model(ServoGain(design.K), P0).K, design.K)


def test_block_parameters_are_declared(design):
    law = adaptive_law(design, law="projection")
    assert set(law.params) == {"mrac_Gamma", "mrac_f_cv", "mrac_W_max", "mrac_eps"}
    assert law.params["mrac_W_max"] == design.W_max


# --- parameters compose like python-control's -----------------------------------------------


def _user_block(inputs, outputs, name="user"):
    """A user's block with its own unprefixed parameter: y = gain * u (first input)."""
    def out(t, x, u, params):
        return np.full(len(outputs), params["gain"] * u[0])
    return ct.nlsys(None, out, inputs=inputs, outputs=outputs, params={"gain": 2.0}, name=name)


def _with_user_block(block, design):
    """``block`` interconnected with a user block that reads ``gain``; returns (system, x0, inputs)."""
    name = block.name
    user = _user_block(["v"], list(block.input_labels) or ["unused"], name="user")
    if block.ninputs:
        sys = ct.interconnect([block, user], inplist=["user.v"], inputs=["v"],
                              outlist=[f"{name}.{block.output_labels[0]}", "user." + user.output_labels[0]],
                              outputs=["y_block", "y_user"], name=f"{name}_and_user", warn_duplicate=False)
    else:
        sys = ct.interconnect([block, user], inplist=["user.v"], inputs=["v"],
                              outlist=[f"{name}.{block.output_labels[0]}", "user.unused"],
                              outputs=["y_block", "y_user"], name=f"{name}_and_user")
    x0 = np.zeros(sys.nstates)
    if name == "crane":
        x0[sys.find_state("crane_l")] = 0.4
    return sys, x0


def _every_block(design):
    return [
        cc.jib_crane(P0, friction="smooth"),
        servo_augmentation(),
        hinf_gain(design),
        hoist_servo(P0),
        reference_generator(),
        reference_model(design, P0, name="refmodel"),
        adaptive_law(design, name="mrac"),
    ]


@pytest.mark.filterwarnings("ignore:Unused")
@pytest.mark.parametrize("index", range(7))
def test_a_user_block_with_its_own_params_simulates_with_every_crane_block(design, index):
    block = _every_block(design)[index]
    sys, x0 = _with_user_block(block, design)
    assert sys.params["gain"] == 2.0 and all(k in sys.params for k in block.params)
    # the l input of refmodel/mrac and the crane's rope must stay > 0: v = 0.2 gives gain * 0.2 > 0
    T = np.linspace(0.0, 0.05, 6)
    resp = ct.input_output_response(sys, T, 0.2, x0, params={"gain": 3.0})
    np.testing.assert_allclose(resp.outputs[1], 3.0 * 0.2)
    assert np.all(np.isfinite(resp.outputs))


@pytest.mark.filterwarnings("ignore:Unused")
def test_issue_example_crane_and_user_gain():
    """The report of the issue: this raised ``KeyError: crane: unknown parameter 'gain'``."""
    crane = cc.jib_crane(P0, friction="smooth")
    user = ct.nlsys(None, lambda t, x, u, params: np.array([params["gain"] * u[0], -P0.m_p * P0.g / P0.k_tl]),
                    inputs=["v"], outputs=["I_t", "I_h"], params={"gain": 2.0}, name="user")
    sys = ct.interconnect([crane, user], inplist=["user.v"], outlist=["crane.xi"], inputs=["v"], outputs=["xi"])
    x0 = [0.0, 0.0, 0.4, 0.0, 0.0, 0.0]
    T = np.linspace(0.0, 0.5, 51)
    a = ct.input_output_response(sys, T, 1.0, x0, params={"gain": 3.0})
    b = ct.input_output_response(sys, T, 3.0 / 2.0, x0)  # gain 2 with 1.5 times the input
    np.testing.assert_allclose(a.outputs, b.outputs, rtol=1e-9, atol=1e-12)
    assert a.outputs[-1] > 0
    with pytest.raises(KeyError, match=r"crane: unknown parameter 'crane_mp'"):
        ct.input_output_response(sys, T, 1.0, x0, params={"gain": 3.0, "crane_mp": 1.0})


# --- the closed loop ----------------------------------------------------------------------------


def test_closed_loop_outputs_have_one_definition():
    conv = closed_loop(method="conventional", friction="smooth")
    prop = closed_loop(method="proposed", friction="smooth")
    assert tuple(conv.output_labels) == closed_loop_outputs("conventional") == CLOSED_LOOP_OUTPUTS
    assert tuple(prop.output_labels) == closed_loop_outputs("proposed") == CLOSED_LOOP_OUTPUTS + ADAPTIVE_OUTPUTS
    with pytest.raises(ValueError, match=r"unknown method 'best'; valid: \['proposed', 'conventional', 'lqr'"):
        closed_loop_outputs("best")


def test_closed_loop_declares_every_block_parameter():
    sys = closed_loop(method="proposed", friction="karnopp")
    for key in ("crane_m_p", "crane_f_s", "crane_v_band", "hoist_omega", "hoist_zeta", "mrac_Gamma", "mrac_sigma"):
        assert key in sys.params, key
    assert sys.params["crane_m_p"] == sys.scenario.crane.m_p


def test_closed_loop_rejects_unknown_method():
    with pytest.raises(ValueError, match="unknown method"):
        closed_loop(method="optimal")


def test_closed_loop_fails_at_once_for_a_misspelt_friction(monkeypatch):
    def no_design(scenario):
        raise AssertionError("the design ran before the friction was checked")

    monkeypatch.setattr(methods_module, "scenario_designs", no_design)
    with pytest.raises(ValueError, match=r"unknown friction 'smoth'; valid: \['exact', 'karnopp', 'smooth', 'none'\]"):
        closed_loop(friction="smoth")
    with pytest.raises(ValueError, match=r"unknown friction 'smoth'"):
        cc.simulate(friction="smoth", engine="blocks")


def test_closed_loop_refuses_a_bare_array_gain(monkeypatch):
    monkeypatch.setattr(methods_module, "scenario_designs", lambda scenario: (_ for _ in ()).throw(AssertionError))
    with pytest.raises(TypeError, match="bare array is ambiguous"):
        closed_loop(method="conventional", friction="smooth", hinf=np.ones((1, 5)))


# --- the baselines' and the scheduled gain's blocks ---------------------------------------------


@pytest.fixture(scope="module")
def schedule():
    """A schedule K(l) = Y(l) X(l)^-1 with X(l) = X0 + l X1 (SPD on the range) and Y(l) = Y0 / l + Y1."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(5, 5))
    X0 = A @ A.T + 5 * np.eye(5)
    X1 = np.diag(rng.uniform(0.5, 1.0, 5))
    Y0, Y1 = rng.normal(size=(1, 5)), rng.normal(size=(1, 5))
    X = BasisMatrix((-1, 0, 1), np.array([np.zeros((5, 5)), X0, X1]))
    Y = BasisMatrix((-1, 0, 1), np.array([Y0, Y1, np.zeros((1, 5))]))
    K = lambda l: np.linalg.solve((X0 + l * X1).T, (Y0 / l + Y1).T).T  # noqa: E731
    return ScheduledGain(X, Y, L_RANGE), K


def test_scheduled_gain_block_is_k_of_l_times_x(schedule, rng):
    gain, K = schedule
    blk = scheduled_gain(gain)
    assert blk.input_labels == SERVO + ["l"] and blk.output_labels == ["u_rc"]
    for _ in range(10):
        x, l = rng.normal(size=5), rng.uniform(*L_RANGE)
        np.testing.assert_allclose(blk.output(0.0, [], np.r_[x, l]), K(l) @ x, rtol=1e-12)
    x = rng.normal(size=5)
    np.testing.assert_allclose(blk.output(0.0, [], np.r_[x, 2.0]), K(L_RANGE[1]) @ x, rtol=1e-12)  # held
    with pytest.raises(ValueError, match="not finite"):
        blk.output(0.0, [], np.r_[x, np.nan])
    with pytest.raises(KeyError, match="hinf_"):
        blk.output(0.0, [], np.r_[x, 0.3], params={"hinf_K": 1.0})


def test_scheduled_gain_from_a_design_is_refused_when_not_reproduced():
    class NotInBasis:
        basis, l_range = ("1", "l"), L_RANGE

        def X(self, l):
            return np.exp(l) * np.eye(5)

        def K(self, l):
            return np.ones((1, 5))

    with pytest.raises(ValueError, match="not a combination of the powers"):
        ScheduledGain.from_design(NotInBasis())
    with pytest.raises(TypeError, match="LpvDesign"):
        ScheduledGain.from_design(object())


def test_feedforward_summer_and_reference_rate():
    summer = current_summer(adaptive=False, feedforward=True)
    assert summer.input_labels == ["u_rc", "u_ff"]
    assert summer.output(0.0, [], [1.5, 0.25])[0] == pytest.approx(1.75)
    ref = PositionReference()
    gen = reference_generator(ref, rate=lambda t: 2.0 * t)
    assert gen.output_labels[-1] == "r_dot"
    assert gen.output(0.5, [], [])[-1] == 1.0
    ff = coulomb_feedforward(P0)
    assert ff.output(0.0, [], [0.2, 0.0])[0] == P0.f_c / P0.k_tj


def test_adaptive_methods():
    assert ADAPTIVE_METHODS == ("proposed", "scheduled")
    assert set(ADAPTIVE_METHODS) <= set(METHODS)


@pytest.mark.parametrize("method", METHODS)
def test_every_method_builds_an_interconnect_with_its_outputs(method):
    sys = closed_loop(method=method, friction="smooth")
    assert tuple(sys.output_labels) == closed_loop_outputs(method)
    names = {s.name for s in sys.syslist}
    assert ("ff" in names) == (method == "coulomb_ff")
    assert ("mrac" in names) == (method in ADAPTIVE_METHODS)


def test_the_basis_of_a_schedule_has_one_definition():
    from crane_control import linear, lpv

    assert lpv.BASIS_FUNCTIONS is linear.BASIS_POWERS
    from crane_control import blocks

    assert blocks.BASIS_POWERS is linear.BASIS_POWERS
    assert {name: power for name, power in linear.BASIS_POWERS.items()} == {
        "1/l^2": -2, "1/l": -1, "1": 0, "l": 1, "l^2": 2}


# --- the trolley integrator (issue #21) -----------------------------------------------------------


@pytest.fixture(scope="module")
def trolley_hinf():
    return cc.design_hinf(tracked="trolley", grid=False)


def test_servo_augmentation_integrates_the_tracked_position():
    u = [0.6, 0.5, 0.1, 0.0, 0.0, 0.45]  # r, xi, gamma, xi_dot, gamma_dot, x_p
    load = servo_augmentation()
    trolley = servo_augmentation(tracked="trolley")
    assert load.input_labels == trolley.input_labels  # connected alike
    assert load.dynamics(0.0, [0.0], u)[0] == pytest.approx(0.6 - 0.45)
    assert trolley.dynamics(0.0, [0.0], u)[0] == pytest.approx(0.6 - 0.5)
    assert trolley.tracked == "trolley"
    with pytest.raises(ValueError, match="tracked = 'cart' is invalid"):
        servo_augmentation(tracked="cart")


def test_reference_model_of_a_trolley_design_is_its_linear_model(trolley_hinf, rng):
    block = cc.reference_model(trolley_hinf)
    assert block.tracked == "trolley"
    for _ in range(5):
        l, r = rng.uniform(0.1, 0.7), rng.normal()
        x = rng.normal(size=5)
        A_s, B_s, _, _ = servo_matrices(None, l, tracked="trolley")
        want = (A_s + B_s @ trolley_hinf.K) @ x + np.array([0, 0, 0, 0, r])
        np.testing.assert_allclose(block.dynamics(0.0, x, [r, l]), want, rtol=1e-12, atol=1e-12)
    # a gain that carries its tracked position gives the same block; a contradicting tracked= is refused
    gain = ServoGain(trolley_hinf.K, tracked="trolley")
    assert cc.reference_model(gain, tracked="trolley").tracked == "trolley"
    with pytest.raises(ValueError, match="does not match the design"):
        cc.reference_model(trolley_hinf, tracked="load")


def test_blocks_run_with_the_trolley_integrator_drives_the_trolley_to_the_reference(trolley_hinf):
    """Step of eq. (29) on engine='blocks': the trolley reaches r, and x_e is the integral of r - xi."""
    scenario = cc.paper_scenario(friction="none", horizon=8.0, n_points=1601)
    resp = cc.simulate(scenario, "conventional", hinf=trolley_hinf, engine="blocks")
    assert resp.success
    t, y = resp.time, resp.outputs
    assert abs(y["xi"][-1] - scenario.r_final) < 2e-3
    assert abs(y["gamma"][-1]) < 1e-3
    # the integrator state is the trolley's error integral, not the load's
    trolley_integral = np.trapezoid(y["r"] - y["xi"], t)
    load_integral = np.trapezoid(y["r"] - y["x_p"], t)
    assert y["x_e"][-1] == pytest.approx(trolley_integral, abs=1e-6)  # measured 5e-10
    assert abs(load_integral - trolley_integral) > 1e-3  # measured 5e-3: the load lags the trolley
    # the loop and the record say which integrator ran
    loop = cc.closed_loop(scenario, "conventional", hinf=trolley_hinf)
    assert loop.setup.tracked == "trolley"


def test_trolley_loop_refuses_what_would_run_another_loop(trolley_hinf):
    scenario = cc.paper_scenario(friction="none", horizon=1.0, n_points=11)
    with pytest.raises(ValueError, match="adaptive design was built around a gain that tracks the load"):
        cc.closed_loop(scenario, "proposed", hinf=trolley_hinf)
    # the 2-DOF feedforward is not another loop: its nominal integrator follows the design's (x_e*' = r - xi*)
    loop = cc.closed_loop(scenario, "conventional", hinf=trolley_hinf, feedforward=True)
    assert next(s for s in loop.syslist if s.name == "nominal").tracked == "trolley"


def test_proposed_loop_with_the_trolley_mrac(trolley_hinf):
    scenario = cc.paper_scenario(friction="none", horizon=1.0, n_points=101)
    mrac_t = cc.design_mrac(trolley_hinf)
    loop = cc.closed_loop(scenario, "proposed", hinf=trolley_hinf, mrac=mrac_t)
    assert loop.setup.tracked == "trolley"
    resp = cc.simulate(scenario, "proposed", hinf=trolley_hinf, mrac=mrac_t, engine="blocks")
    assert resp.success
    # without friction the reference model follows the loop's own integrator: x_r[4] stays on x_e = int(r - xi)
    # (measured 1e-3 of |x_e|; a reference model of the load's integrator drifts from it by int(l gamma))
    x_e = resp.states[resp.state_labels.index("servo_x_e")]
    x_r4 = resp.states[resp.state_labels.index("refmodel_x_r[4]")]
    assert np.abs(x_r4 - x_e).max() < 3e-3 * np.abs(x_e).max()


def test_method_setup_takes_the_tracked_position_from_the_feedback():
    from crane_control.methods import method_setup

    scenario = cc.paper_scenario(hinf_options={"tracked": "trolley"})
    setup = method_setup(scenario, "proposed")
    assert setup.tracked == setup.gain.tracked == setup.hinf.tracked == setup.mrac.tracked == "trolley"
    assert method_setup(cc.paper_scenario(), "proposed").tracked == "load"
    lpv = cc.design_lpv(tracked="trolley", certify=False)
    sched = method_setup(cc.paper_scenario(), "scheduled_hinf", hinf=lpv)
    assert sched.tracked == sched.gain.tracked == "trolley"
    loop = cc.closed_loop(cc.paper_scenario(friction="none"), "scheduled_hinf", hinf=lpv)
    servo = next(s for s in loop.syslist if s.name == "servo")
    assert servo.tracked == "trolley"
    with pytest.raises(ValueError, match="does not match the design"):
        cc.blocks.scheduled_reference_model(lpv, tracked="load")
    with pytest.raises(ValueError, match="tracked = 'x' is invalid"):
        ScheduledGain(sched.gain.X, sched.gain.Y, (0.1, 0.7), tracked="x")
