"""The jib_crane block: signals, friction plumbing, block parameters and bad input."""

import math
import warnings

import control as ct
import numpy as np
import pytest
from conftest import holding_current

from crane_control.friction import ExactFrictionWarning, FrictionModel
from crane_control.parameters import CraneParameters
from crane_control.plant import CRANE_INPUTS, CRANE_OUTPUTS, CRANE_STATES, jib_crane

X_REST = np.array([0.0, 0.0, 0.4, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("friction", ["exact", "karnopp", "smooth", "none"])
def test_signals_and_attributes(crane, friction):
    sys = jib_crane(crane, friction=friction, name="jc")
    assert isinstance(sys, ct.NonlinearIOSystem)
    assert sys.name == "jc"
    assert sys.state_labels == list(CRANE_STATES) == ["xi", "gamma", "l", "xi_dot", "gamma_dot", "l_dot"]
    assert sys.input_labels == list(CRANE_INPUTS) == ["I_t", "I_h"]
    assert sys.output_labels == list(CRANE_OUTPUTS)
    assert sys.output_labels[6:] == ["x_p", "F_n", "F_total"]
    assert sys.crane_params is crane
    assert isinstance(sys.friction, FrictionModel) and sys.friction.name == friction
    np.testing.assert_array_equal(sys.packed_params, crane.packed())
    expected = {"exact": {"crane_mode": None}, "karnopp": {"crane_v_band": 1e-4},
                "smooth": {"crane_v_smooth": 1e-3}, "none": {}}[friction]
    # every physical parameter is a block parameter, declared with its value
    expected |= {f"crane_{f}": getattr(crane, f) for f in CraneParameters.field_names()}
    assert sys.params == expected


def test_default_parameters():
    sys = jib_crane()
    assert sys.crane_params == CraneParameters()
    assert sys.friction.name == "exact"


def test_outputs(crane, rng):
    sys = jib_crane(crane, friction="none")
    for _ in range(20):
        x = rng.uniform([-1, -1, 0.1, -1, -1, -1], [1, 1, 0.7, 1, 1, 1])
        u = rng.uniform(-1, 1, 2)
        y = sys.output(0.0, x, u)
        np.testing.assert_array_equal(y[:6], x)
        assert y[6] == pytest.approx(x[0] - x[2] * math.sin(x[1]), rel=1e-15, abs=1e-16)
        assert y[7] == 0.0  # no friction
        F_total = (crane.k_tj * u[0] - crane.m_p * crane.g * math.sin(x[1]) * math.cos(x[1])
                   - crane.m_p * x[2] * x[4] ** 2 * math.sin(x[1]))
        l_dd = (crane.k_tl * u[1] + crane.m_p * x[2] * x[4] ** 2 + crane.m_p * crane.g * math.cos(x[1]))
        F_total += crane.m_p * math.sin(x[1]) * l_dd / crane.m_l
        assert y[8] == pytest.approx(F_total, rel=1e-12, abs=1e-14)


@pytest.mark.filterwarnings("ignore::crane_control.friction.ExactFrictionWarning")
def test_exact_auto_mode_holds_below_breakaway(crane):
    """Outside the hybrid simulator the exact block infers the mode; at xi' = 0 it holds."""
    sys = jib_crane(crane, friction="exact")
    u = [0.9 * crane.f_s / crane.k_tj, holding_current(crane)]
    dx = sys.dynamics(0.0, X_REST, u)
    assert dx[0] == 0.0 and dx[3] == 0.0
    y = sys.output(0.0, X_REST, u)
    assert y[7] == y[8] == pytest.approx(0.9 * crane.f_s, rel=1e-14)


@pytest.mark.filterwarnings("ignore::crane_control.friction.ExactFrictionWarning")
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_exact_auto_mode_breaks_away_in_direction_of_force(crane, sign):
    sys = jib_crane(crane, friction="exact")
    u = [sign * 1.1 * crane.f_s / crane.k_tj, holding_current(crane)]
    dx = sys.dynamics(0.0, X_REST, u)
    y = sys.output(0.0, X_REST, u)
    assert y[7] == sign * crane.f_c
    # gamma = 0, l' = 0: xi'' = (k_tj I_t - F_n) / (m_j - m_p) (row 1 minus row 2 / l)
    assert dx[3] == pytest.approx(sign * (1.1 * crane.f_s - crane.f_c) / (crane.m_j - crane.m_p), rel=1e-12)


@pytest.mark.filterwarnings("ignore::crane_control.friction.ExactFrictionWarning")
def test_exact_mode_parameter(crane):
    sys = jib_crane(crane, friction="exact")
    x = X_REST.copy()
    x[3] = 0.1  # moving forward
    u = [0.0, holding_current(crane)]
    f_v_term = crane.f_v * 0.1
    for mode, F_expected in [("slip+", crane.f_c + f_v_term), (1, crane.f_c + f_v_term),
                             ("slip-", -crane.f_c + f_v_term), (-1, -crane.f_c + f_v_term),
                             (None, crane.f_c + f_v_term), ("auto", crane.f_c + f_v_term)]:
        y = sys.output(0.0, x, u, params={"crane_mode": mode})
        assert y[7] == pytest.approx(F_expected, rel=1e-14), mode
    # "stick" holds the trolley whatever the velocity state says
    dx = sys.dynamics(0.0, x, u, params={"crane_mode": "stick"})
    assert dx[0] == 0.0 and dx[3] == 0.0
    for bad in ("slip", 3, 1.5, True):
        with pytest.raises(ValueError, match="unknown friction mode"):
            sys.dynamics(0.0, x, u, params={"crane_mode": bad})


def test_karnopp_band_parameter(crane):
    sys = jib_crane(crane, friction="karnopp")
    x = X_REST.copy()
    x[3] = 5e-4
    u = [0.5 / crane.k_tj, holding_current(crane)]
    y = sys.output(0.0, x, u)  # outside the default band 1e-4: slip law
    assert y[7] == pytest.approx(crane.f_c + crane.f_v * 5e-4, rel=1e-14)
    y = sys.output(0.0, x, u, params={"crane_v_band": 1e-3})  # inside: sat(F_total, f_s)
    assert y[7] == y[8] == pytest.approx(0.5, rel=1e-14)
    with pytest.raises(ValueError, match="velocity scale must be finite and > 0"):
        sys.dynamics(0.0, x, u, params={"crane_v_band": -1e-3})


@pytest.mark.parametrize("bad", [0.0, -1e-3, math.nan, math.inf])
def test_bad_runtime_regularisation_rejected(crane, bad):
    """The block parameter is checked like the factory argument (finite and > 0)."""
    sys = jib_crane(crane, friction="karnopp")
    with pytest.raises(ValueError, match="velocity scale must be"):
        sys.dynamics(0.0, X_REST, [0.0, 0.0], params={"crane_v_band": bad})
    sys = jib_crane(crane, friction="smooth")
    with pytest.raises(ValueError, match="velocity scale must be"):
        sys.dynamics(0.0, X_REST, [0.0, 0.0], params={"crane_v_smooth": bad})


def test_smooth_width_parameter(crane):
    sys = jib_crane(crane, friction="smooth", v_smooth=2e-3)
    x = X_REST.copy()
    x[3] = 1e-3
    y = sys.output(0.0, x, [0.0, 0.0])
    assert y[7] == pytest.approx(crane.f_c * math.tanh(0.5) + crane.f_v * 1e-3, rel=1e-14)
    y = sys.output(0.0, x, [0.0, 0.0], params={"crane_v_smooth": 1e-3})
    assert y[7] == pytest.approx(crane.f_c * math.tanh(1.0) + crane.f_v * 1e-3, rel=1e-14)


# --- bad input is refused clearly -----------------------------------------------------


@pytest.mark.parametrize("l", [0.0, -0.1, math.nan, -math.inf])
@pytest.mark.parametrize("friction", ["exact", "none"])
@pytest.mark.filterwarnings("ignore::crane_control.friction.ExactFrictionWarning")
def test_non_positive_rope_length_rejected(crane, l, friction):
    sys = jib_crane(crane, friction=friction, name="jc")
    x = X_REST.copy()
    x[2] = l
    with pytest.raises(ValueError, match=r"jc: rope length l = .* is invalid; the model needs l > 0"):
        sys.dynamics(0.0, x, [0.0, 0.0])
    with pytest.raises(ValueError, match=r"rope length l"):
        sys.output(0.0, x, [0.0, 0.0])


@pytest.mark.parametrize("u", [[math.nan, 0.0], [0.0, math.nan], [math.inf, 0.0], [0.0, -math.inf]])
def test_non_finite_input_rejected(crane, u):
    sys = jib_crane(crane, friction="smooth")
    with pytest.raises(ValueError, match=r"crane: non-finite input at t = 0 s"):
        sys.dynamics(0.0, X_REST, u)
    with pytest.raises(ValueError, match=r"non-finite input"):
        sys.output(0.0, X_REST, u)


@pytest.mark.parametrize("i", [0, 1, 3, 4, 5])
def test_non_finite_state_rejected(crane, i):
    sys = jib_crane(crane, friction="none")
    x = X_REST.copy()
    x[i] = math.nan
    with pytest.raises(ValueError, match=rf"non-finite state {CRANE_STATES[i]} = "):
        sys.dynamics(0.0, x, [0.0, 0.0])


def test_nan_input_in_simulation_rejected(crane):
    sys = jib_crane(crane, friction="smooth")
    T = np.linspace(0, 0.1, 11)
    U = np.zeros((2, T.size))
    U[0, 5] = math.nan
    with pytest.raises(ValueError, match="non-finite input"):
        ct.input_output_response(sys, T, U, X_REST)


def test_unknown_friction_rejected(crane):
    with pytest.raises(ValueError, match=r"unknown friction 'coulomb'; valid: \['exact', 'karnopp'"):
        jib_crane(crane, friction="coulomb")
    with pytest.raises(ValueError, match="unknown friction"):
        jib_crane(crane, friction=None)


def test_bad_params_type_rejected():
    with pytest.raises(TypeError, match="crane must be a CraneParameters or None, got dict"):
        jib_crane({"m_p": 1.0})


@pytest.mark.parametrize("kw", [{"v_band": 0.0}, {"v_band": -1.0}, {"v_band": math.inf}, {"v_band": math.nan}])
def test_bad_regularisation_rejected(crane, kw):
    with pytest.raises(ValueError, match="velocity scale of friction 'karnopp' must be finite and > 0"):
        jib_crane(crane, friction="karnopp", **kw)


@pytest.mark.parametrize("friction", ["exact", "karnopp", "smooth", "none"])
@pytest.mark.parametrize(
    "bad,msg",
    [({"crane_foo": 1}, r"jc: unknown parameter 'crane_foo'; this block accepts \['crane_J_phi'"),
     ({"crane_mp": 1.0}, r"jc: unknown parameter 'crane_mp'; this block accepts .*'crane_m_p'")],
)
def test_unknown_block_parameter_rejected(crane, friction, bad, msg):
    sys = jib_crane(crane, friction=friction, name="jc")
    with pytest.raises(KeyError, match=msg):
        sys.dynamics(0.0, X_REST, [0.0, 0.0], params=bad)
    with pytest.raises(KeyError, match=msg):
        ct.input_output_response(sys, [0.0, 0.01], np.zeros((2, 2)), X_REST, params=bad)
    # a rejected dict leaves the block usable
    assert np.all(np.isfinite(sys.dynamics(0.0, X_REST, [0.0, 0.0], params={"crane_mode": "stick"}
                                           if friction == "exact" else None)))


@pytest.mark.parametrize("others", [{"mrac_sigma": 0.1, "servo_x": 1}, {"gain": 2.0, "foo": "bar"}])
def test_other_blocks_parameters_are_ignored(crane, others):
    """Keys of other blocks (servo_, mrac_, a user's unprefixed ones) reach every block and are ignored."""
    sys = jib_crane(crane, friction="smooth")
    dx = sys.dynamics(0.0, X_REST, [0.5, 0.0], params=others)
    np.testing.assert_array_equal(dx, sys.dynamics(0.0, X_REST, [0.5, 0.0]))
    y = sys.output(0.0, X_REST, [0.5, 0.0], params=others)
    np.testing.assert_array_equal(y, sys.output(0.0, X_REST, [0.5, 0.0]))


@pytest.mark.parametrize("friction", ["exact", "karnopp", "smooth", "none"])
def test_physical_parameters_at_evaluation_equal_a_block_built_with_them(crane, rng, friction):
    """crane_<field> in params gives exactly the right-hand side of a crane built with those values."""
    changes = {"m_p": 1.0, "f_s": 3.0, "f_c": 2.5, "f_v": 4.0, "m_t": 1.7, "K_tj": 9e-3, "J_phi": 1.1e-4}
    built = jib_crane(crane.replace(**changes), friction=friction)
    runtime = jib_crane(crane, friction=friction)
    given = {f"crane_{k}": v for k, v in changes.items()}
    if friction == "exact":
        given["crane_mode"] = built_mode = "slip+"
    for _ in range(5):
        x = np.array([rng.normal(), rng.uniform(-0.5, 0.5), rng.uniform(0.1, 0.7), rng.normal(), rng.normal(), 0.1])
        u = rng.normal(size=2)
        ref = {"crane_mode": built_mode} if friction == "exact" else None
        np.testing.assert_array_equal(runtime.dynamics(0.0, x, u, params=given), built.dynamics(0.0, x, u, ref))
        np.testing.assert_array_equal(runtime.output(0.0, x, u, params=given), built.output(0.0, x, u, ref))


def test_physical_parameters_are_validated_by_crane_parameters(crane):
    sys = jib_crane(crane, friction="smooth", name="jc")
    with pytest.raises(ValueError, match=r"jc: CraneParameters.m_p = -1.0 \[kg\] is invalid"):
        sys.dynamics(0.0, X_REST, [0.0, 0.0], params={"crane_m_p": -1.0})
    with pytest.raises(ValueError, match=r"jc: CraneParameters.f_s = 1.0 N is below f_c"):
        sys.dynamics(0.0, X_REST, [0.0, 0.0], params={"crane_f_s": 1.0})
    with pytest.raises(TypeError, match=r"jc: CraneParameters.g must be a real number"):
        sys.dynamics(0.0, X_REST, [0.0, 0.0], params={"crane_g": "9.81"})


def test_parameters_are_validated_once_per_set_of_values(crane, monkeypatch):
    """The rhs stays cheap: python-control's dict copies with the same values reuse the packed vector."""
    sys = jib_crane(crane, friction="smooth")
    calls = []
    real = CraneParameters.replace
    monkeypatch.setattr(CraneParameters, "replace", lambda self, **kw: calls.append(kw) or real(self, **kw))
    given = {"crane_m_p": 1.0}
    for _ in range(10):
        sys.dynamics(0.0, X_REST, [0.0, 0.0], params=given)  # a fresh copy of ``given`` each call
    assert len(calls) == 1
    sys.dynamics(0.0, X_REST, [0.0, 0.0], params={"crane_m_p": 1.5})
    assert len(calls) == 2


def test_exact_crane_in_input_output_response_warns_once(crane):
    sys = jib_crane(crane, friction="exact")
    u = np.tile(np.array([[0.1], [holding_current(crane)]]), 3)
    with pytest.warns(ExactFrictionWarning, match="Use crane_control.simulate_hybrid"):
        ct.input_output_response(sys, [0.0, 0.01, 0.02], u, X_REST)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ct.input_output_response(sys, [0.0, 0.01, 0.02], u, X_REST)  # once per block
        jib_crane(crane, friction="smooth").dynamics(0.0, X_REST, [0.0, 0.0])


def test_input_output_response_matches_direct_integration(crane):
    """The block under ct.input_output_response integrates the shared right-hand side."""
    from scipy.integrate import solve_ivp

    from crane_control import equations as eq

    sys = jib_crane(crane, friction="smooth")
    x0 = np.array([0.0, 0.2, 0.5, 0.0, 0.0, 0.0])
    T = np.linspace(0, 2, 201)
    u = np.array([1.5, holding_current(crane)])
    resp = ct.input_output_response(sys, T, np.tile(u[:, None], T.size), x0,
                                    solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))
    P = crane.packed()

    def f(t, x):
        return eq.crane_rhs(P, eq.FRICTION_SMOOTH, eq.MODE_AUTO, 1e-3, *x, *u)[:6]

    ref = solve_ivp(f, (0, 2), x0, t_eval=T, rtol=1e-10, atol=1e-12, method="RK45")
    np.testing.assert_allclose(resp.states, ref.y, rtol=1e-6, atol=1e-8)
