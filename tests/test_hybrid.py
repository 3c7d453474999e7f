"""Event-driven exact stick-slip (simulate_hybrid): sticking, breakaway, the friction law
along trajectories, energy, and the simulator's input handling and errors."""

import math
import re

import control as ct
import numpy as np
import pytest
from conftest import holding_current

from crane_control import equations as eq
from crane_control.hybrid import StateBounds, hybrid_spec, simulate_hybrid
from crane_control.plant import jib_crane
from crane_control.response import MODE_LABELS, CraneResponse

L0 = 0.5
REST = np.array([0.0, 0.0, L0, 0.0, 0.0, 0.0])
TIGHT = dict(rtol=1e-11, atol=1e-12)


def sigs(resp, *names):
    """Signals by name; ``friction_mode`` is an attribute of the response, not an output."""
    return [resp.friction_mode if n == "friction_mode" else resp.outputs[n] for n in names]


def hoist_energy(p, resp, I_h):
    """E + (-F_h l): along solutions d/dt (T + V) = Q . q' = (k_tj I_t - F_n) xi' + F_h l' (F_h = k_tl I_h)."""
    P = p.packed()
    X = resp.states
    E = np.array([eq.mechanical_energy(P, x[1], x[2], x[3], x[4], x[5]) for x in X.T])
    return E - p.k_tl * I_h * X[2]


def regularised_creep(p, u, x0, T):
    """Largest trolley excursion of the karnopp and smooth variants under the constant input ``u``."""
    U = np.tile(u[:, None], T.size)
    creep = {}
    for friction in ("karnopp", "smooth"):
        resp = ct.input_output_response(jib_crane(p, friction), T, U, x0,
                                        solve_ivp_kwargs=dict(rtol=1e-9, atol=1e-12))
        creep[friction] = float(np.max(np.abs(resp.states[0])))
    assert all(math.isfinite(c) for c in creep.values())
    return creep


def held_load_run(p, friction, x0, T, method):
    """The crane with I_t = 0 and the holding hoist current in ct.input_output_response.

    Returns the response, its ``hoist_energy`` and the energy scale ``m_p g l0``.
    """
    I_h = holding_current(p)
    U = np.tile(np.array([[0.0], [I_h]]), T.size)
    resp = ct.input_output_response(jib_crane(p, friction), T, U, x0, solve_ivp_kwargs=dict(method=method, **TIGHT))
    return resp, hoist_energy(p, resp, I_h), p.m_p * p.g * L0


# --- exact sticking against the regularised variants --------------------------------------


@pytest.mark.parametrize("level", ["below_coulomb", "between_coulomb_and_static"])
def test_exact_stick_from_rest_and_creep_of_regularised_variants(crane, level):
    """Below breakaway the exact law does not move the trolley at all; the others may creep."""
    F = 0.9 * crane.f_c if level == "below_coulomb" else 0.5 * (crane.f_c + crane.f_s)
    assert F < crane.f_s
    u = np.array([F / crane.k_tj, holding_current(crane)])
    T = np.linspace(0.0, 10.0, 501)
    exact = simulate_hybrid(jib_crane(crane, "exact"), T, u, REST)
    assert np.all(exact.states[0] == 0.0) and np.all(exact.states[3] == 0.0)  # exactly
    assert np.all(sigs(exact, "friction_mode")[0] == eq.MODE_STICK)
    assert exact.switch_times.size == 0
    F_n, F_total = sigs(exact, "F_n", "F_total")
    np.testing.assert_allclose(F_n, F, rtol=1e-14)
    np.testing.assert_array_equal(F_n, F_total)

    creep = regularised_creep(crane, u, REST, T)
    print(f"\ncreep over 10 s at F_total = {F:.3f} N ({level}): exact 0 m, "
          f"karnopp {creep['karnopp']:.3e} m, smooth {creep['smooth']:.3e} m")
    assert creep["karnopp"] < 1e-6  # the band holds a trolley that starts at rest and gamma = 0
    if level == "below_coulomb":
        # tanh friction holds F only at the velocity v = v_s atanh(F / f_c): a steady creep
        v = 1e-3 * math.atanh(F / crane.f_c)
        assert creep["smooth"] == pytest.approx(v * 10.0, rel=0.05)
    else:
        # above f_c the smooth law cannot hold at all: it slides towards (F - f_c) / f_v
        assert creep["smooth"] > 0.5 * (F - crane.f_c) / crane.f_v * 10.0
    assert creep["smooth"] > 1e-3


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_breakaway_at_once_with_the_equations_acceleration(crane, sign):
    I_t = sign * 1.2 * crane.f_s / crane.k_tj
    u = np.array([I_t, holding_current(crane)])
    h = 1e-5
    T = np.concatenate([[0.0, h, 2 * h], np.linspace(1e-3, 0.5, 50)])
    resp = simulate_hybrid(jib_crane(crane, "exact"), T, u, REST, rtol=1e-12, atol=1e-15)
    mode = sigs(resp, "friction_mode")[0]
    assert mode[0] == (eq.MODE_SLIP_POS if sign > 0 else eq.MODE_SLIP_NEG)  # slip from t = 0
    assert np.all(mode == mode[0]) and resp.switch_times.size == 0
    v = resp.states[3]
    assert np.all(sign * v[1:] > 0.0)
    a0 = (-3 * v[0] + 4 * v[1] - v[2]) / (2 * h)  # second-order one-sided difference
    analytic = (crane.k_tj * I_t - sign * crane.f_c) / (crane.m_j - crane.m_p)
    P = crane.packed()
    from_eqs = eq.accelerations(P, 0.0, L0, 0.0, 0.0, I_t, u[1], sign * crane.f_c)[0]
    assert from_eqs == pytest.approx(analytic, rel=1e-12)
    assert a0 == pytest.approx(analytic, rel=1e-6)


def test_breakaway_just_above_static_level(crane):
    u = np.array([1.001 * crane.f_s / crane.k_tj, holding_current(crane)])
    resp = simulate_hybrid(jib_crane(crane, "exact"), np.linspace(0, 0.2, 21), u, REST)
    assert sigs(resp, "friction_mode")[0][0] == eq.MODE_SLIP_POS
    assert resp.states[0, -1] > 0.0


def test_sinusoidal_current_stick_and_slip_phases(crane):
    """Stick: xi' = 0 exactly, xi constant, |F_n| <= f_s. Slip: F_n = f_c sgn(xi') + f_v xi'."""
    amp = 1.5 * crane.f_s / crane.k_tj
    I_h = holding_current(crane)

    def u(t):
        return [amp * math.sin(math.pi * t), I_h]

    T = np.linspace(0.0, 6.0, 3001)
    resp = simulate_hybrid(jib_crane(crane, "exact"), T, u, REST)
    mode, F_n, F_total, xi_dot, xi = sigs(resp, "friction_mode", "F_n", "F_total", "xi_dot", "xi")
    stick = mode == eq.MODE_STICK
    slip = ~stick
    assert stick.sum() > 100 and (mode == 1).sum() > 100 and (mode == -1).sum() > 100
    assert np.all(np.isin(mode, [-1, 0, 1]))
    # stick phases
    assert np.all(xi_dot[stick] == 0.0)
    assert np.all(np.abs(F_n[stick]) <= crane.f_s * (1 + 1e-9))
    np.testing.assert_array_equal(F_n[stick], F_total[stick])
    runs = np.split(np.arange(T.size), np.flatnonzero(np.diff(stick.astype(int))) + 1)
    for run in runs:
        if stick[run[0]]:
            assert np.all(xi[run] == xi[run[0]])
    # slip phases
    np.testing.assert_allclose(F_n[slip], mode[slip] * crane.f_c + crane.f_v * xi_dot[slip], rtol=1e-13)
    moving = slip & (np.abs(xi_dot) > 1e-8)
    assert np.all(np.sign(xi_dot[moving]) == mode[moving])
    # the first breakaway: the load hangs at rest while stuck, so F_total = k_tj I_t exactly
    t1 = math.asin(1 / 1.5) / math.pi
    assert resp.switch_times[0] == pytest.approx(t1, abs=1e-8)
    assert resp.switch_modes[0] == eq.MODE_SLIP_POS
    assert np.all(np.diff(resp.switch_times) > 0)
    assert set(np.unique(resp.switch_modes)) <= {-1, 0, 1}
    assert resp.nsegments == resp.switch_times.size + 1
    assert resp.nfev > 0 and resp.success


def test_exact_stick_with_swinging_load_and_creep(crane):
    """A swinging load pulls the stuck trolley back and forth, |F_total| < f_s throughout."""
    F = 1.0
    u = np.array([F / crane.k_tj, holding_current(crane)])
    x0 = np.array([0.0, 0.1, L0, 0.0, 0.0, 0.0])
    T = np.linspace(0.0, 10.0, 1001)
    exact = simulate_hybrid(jib_crane(crane, "exact"), T, u, x0)
    F_total, mode = sigs(exact, "F_total", "friction_mode")
    assert np.ptp(F_total) > 0.5 and np.max(np.abs(F_total)) < crane.f_s
    assert np.all(mode == eq.MODE_STICK)
    assert np.all(exact.states[0] == 0.0) and np.all(exact.states[3] == 0.0)
    # stuck trolley: the load is a pendulum of length l on a fixed pivot
    assert np.max(np.abs(exact.states[1])) == pytest.approx(0.1, rel=1e-3)
    creep = regularised_creep(crane, u, x0, T)
    print(f"\ncreep over 10 s, swinging load (0.1 rad), F = {F} N: exact 0 m, "
          f"karnopp {creep['karnopp']:.3e} m, smooth {creep['smooth']:.3e} m")
    assert creep["karnopp"] < 1e-6
    assert creep["smooth"] > 1e-3


# --- energy ----------------------------------------------------------------------------------


def test_energy_conserved_without_friction(crane):
    """I_t = 0, F_n = 0, F_h constant: E - F_h l is a first integral."""
    I_h = holding_current(crane)
    x0 = np.array([0.0, 0.3, L0, 0.0, 0.0, 0.0])
    T = np.linspace(0.0, 5.0, 1001)
    resp, H, scale = held_load_run(crane, "none", x0, T, "DOP853")
    drift = np.max(np.abs(H - H[0])) / scale
    # the same through the hybrid simulator's single-segment path
    resp_h = simulate_hybrid(jib_crane(crane, "none"), T, [0.0, I_h], x0, **TIGHT)
    drift_h = np.max(np.abs(hoist_energy(crane, resp_h, I_h) - H[0])) / scale
    # without the hoist term the energy is not conserved: the test can tell
    E = H + crane.k_tl * I_h * resp.states[2]
    drift_E = np.max(np.abs(E - E[0])) / scale
    print(f"\nenergy drift (friction none, 5 s, rel. to m_p g l0): ct {drift:.2e}, hybrid {drift_h:.2e}; "
          f"E alone varies by {drift_E:.2e}")
    assert np.ptp(resp.states[1]) > 0.5  # the load does swing
    assert drift < 1e-9 and drift_h < 1e-9
    assert drift_E > 1e-4


def test_energy_never_increases_with_exact_friction(crane):
    """A large swing (the load's pull exceeds f_s) makes the trolley stick and slip repeatedly."""
    I_h = holding_current(crane)
    x0 = np.array([0.0, 0.8, L0, 0.4, 0.0, 0.0])
    T = np.linspace(0.0, 5.0, 2001)
    resp = simulate_hybrid(jib_crane(crane, "exact"), T, [0.0, I_h], x0, **TIGHT)
    H = hoist_energy(crane, resp, I_h)
    scale = crane.m_p * crane.g * L0
    rise = np.max(np.diff(H)) / scale
    mode = sigs(resp, "friction_mode")[0]
    stick = mode == eq.MODE_STICK
    both = stick[1:] & stick[:-1]
    stick_drift = np.max(np.abs(np.diff(H)[both])) / scale if both.any() else 0.0
    print(f"\nexact friction: largest energy rise between samples {rise:.2e} (rel.), "
          f"loss {(H[0] - H[-1]) / scale:.3f}, {resp.switch_times.size} switches, "
          f"largest change within stick {stick_drift:.2e}")
    assert resp.switch_times.size >= 3 and stick.any() and (~stick).any()
    assert rise < 1e-9
    assert H[-1] < H[0] - 0.01 * scale  # friction does dissipate
    assert stick_drift < 1e-9  # a held trolley does no work


def test_energy_never_increases_with_smooth_friction(crane):
    x0 = np.array([0.0, 0.8, L0, 0.4, 0.0, 0.0])
    T = np.linspace(0.0, 5.0, 1001)
    resp, H, scale = held_load_run(crane, "smooth", x0, T, "LSODA")
    rise = np.max(np.diff(H)) / scale
    print(f"\nsmooth friction: largest energy rise between samples {rise:.2e} (rel.), "
          f"loss {(H[0] - H[-1]) / scale:.3f}")
    assert rise < 1e-8
    assert H[-1] < H[0] - 0.01 * scale


# --- interconnections and non-exact variants --------------------------------------------------


def _shifted_crane(crane):
    """The crane behind a one-state block, so that its states are not first in the vector."""
    pre = ct.nlsys(lambda t, x, u, p: np.array([-x[0]]), lambda t, x, u, p: np.array([u[0], u[1]]),
                   inputs=["a", "b"], outputs=["I_t", "I_h"], states=["z"], name="pre")
    block = jib_crane(crane, "exact", name="crane")
    return ct.interconnect([pre, block], inplist=["pre.a", "pre.b"], inputs=["a", "b"],
                           outlist=["crane.xi", "crane.xi_dot", "crane.F_n", "crane.F_total"],
                           outputs=["xi", "xi_dot", "F_n", "F_total"], name="loop")


@pytest.mark.filterwarnings("ignore:Unused output")
def test_interconnection_runs_the_same_law(crane):
    loop = _shifted_crane(crane)
    spec = hybrid_spec(loop)
    assert spec.xi_dot_state == 1 + 3 and spec.exact and spec.crane_name == "crane"
    assert spec.F_total_output == 3 and spec.f_s == crane.f_s
    amp = 1.5 * crane.f_s / crane.k_tj
    I_h = holding_current(crane)

    def u(t):
        return [amp * math.sin(math.pi * t), I_h]

    T = np.linspace(0.0, 3.0, 301)
    a = simulate_hybrid(loop, T, u, np.concatenate([[0.0], REST]))
    b = simulate_hybrid(jib_crane(crane, "exact"), T, u, REST)
    np.testing.assert_allclose(a.switch_times, b.switch_times, rtol=1e-7)
    np.testing.assert_allclose(a.states[1:], b.states, rtol=1e-6, atol=1e-9)
    np.testing.assert_array_equal(sigs(a, "friction_mode")[0], sigs(b, "friction_mode")[0])


def test_non_exact_variant_runs_without_events(crane):
    sys = jib_crane(crane, "smooth")
    T = np.linspace(0, 1, 101)
    u = [1.0, holding_current(crane)]
    resp = simulate_hybrid(sys, T, u, REST, **TIGHT)
    assert np.all(np.isnan(sigs(resp, "friction_mode")[0]))
    assert resp.switch_times.size == 0 and resp.nsegments == 1
    ref = ct.input_output_response(sys, T, np.tile(np.array(u)[:, None], T.size), REST,
                                   solve_ivp_kwargs=dict(method="DOP853", **TIGHT))
    np.testing.assert_allclose(resp.states, ref.states, rtol=1e-7, atol=1e-10)


def test_initial_mode(crane):
    sys = jib_crane(crane, "exact")
    u = [0.0, holding_current(crane)]
    T = np.linspace(0, 0.5, 11)
    x0 = REST.copy()
    x0[3] = 0.2
    auto = simulate_hybrid(sys, T, u, x0)
    assert sigs(auto, "friction_mode")[0][0] == eq.MODE_SLIP_POS
    x0[3] = -0.2
    assert sigs(simulate_hybrid(sys, T, u, x0), "friction_mode")[0][0] == eq.MODE_SLIP_NEG
    # an imposed stick at rest holds even a force above breakaway until the event fires at once
    held = simulate_hybrid(sys, T, [0.5 / crane.k_tj, u[1]], REST, initial_mode="stick")
    assert np.all(held.states[0] == 0.0)
    with pytest.raises(ValueError, match="initial_mode 'stick' needs xi_dot = 0"):
        simulate_hybrid(sys, T, u, x0, initial_mode="stick")
    with pytest.raises(ValueError, match="initial_mode must be 'stick', 'slip\\+' or 'slip-'"):
        simulate_hybrid(sys, T, u, REST, initial_mode="auto")
    with pytest.raises(ValueError, match="unknown friction mode"):
        simulate_hybrid(sys, T, u, REST, initial_mode="glide")


# --- input handling ---------------------------------------------------------------------------


def test_input_forms_agree(crane):
    sys = jib_crane(crane, "exact")
    T = np.linspace(0.0, 2.0, 201)
    I_h = holding_current(crane)
    u = np.array([1.2, I_h])
    const = simulate_hybrid(sys, T, u, REST)
    array = simulate_hybrid(sys, T, np.tile(u[:, None], T.size), REST)
    func = simulate_hybrid(sys, T, lambda t: u, REST)
    np.testing.assert_array_equal(const.states, array.states)
    np.testing.assert_array_equal(const.states, func.states)
    np.testing.assert_array_equal(const.inputs, np.tile(u[:, None], T.size))
    # an array is interpolated linearly, like np.interp in a callable
    ramp = np.vstack([np.linspace(0.0, 2.0, T.size), np.full(T.size, I_h)])
    a = simulate_hybrid(sys, T, ramp, REST)
    b = simulate_hybrid(sys, T, lambda t: [np.interp(t, T, ramp[0]), I_h], REST)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.inputs, ramp)
    # None is zero input; a scalar is broadcast to all inputs
    z = simulate_hybrid(sys, T, None, REST)
    np.testing.assert_array_equal(z.inputs, 0.0)
    s = simulate_hybrid(sys, T[:5], 0.1, REST)
    np.testing.assert_array_equal(s.inputs, 0.1)


def test_response_layout(crane):
    sys = jib_crane(crane, "exact")
    T = np.linspace(0.0, 1.0, 11)
    resp = simulate_hybrid(sys, T, [0.0, holding_current(crane)], REST)
    assert isinstance(resp, CraneResponse) and isinstance(resp, ct.TimeResponseData)
    assert list(resp.output_labels) == list(sys.output_labels)
    assert list(resp.state_labels) == list(sys.state_labels)
    assert resp.outputs.shape == (9, 11) and resp.states.shape == (6, 11) and resp.inputs.shape == (2, 11)
    assert resp.friction_mode.shape == (11,) and resp.success and resp.friction == "exact"
    np.testing.assert_array_equal(resp.time, T)
    assert MODE_LABELS[int(resp.friction_mode[0])] == "stick"
    assert resp.nfev > 0 and resp.wall_time > 0


def test_input_errors(crane):
    sys = jib_crane(crane, "exact")
    T = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match=r"inputs must be None, a callable, a constant of 2 values"):
        simulate_hybrid(sys, T, np.zeros((2, 5)), REST)
    with pytest.raises(ValueError, match=r"inputs must be None, a callable, a constant of 2 values"):
        simulate_hybrid(sys, T, np.zeros((3, 11)), REST)
    with pytest.raises(ValueError, match=r"inputs\(t\) must return 2 values"):
        simulate_hybrid(sys, T, lambda t: [0.0], REST)
    with pytest.raises(ValueError, match="non-finite input"):
        simulate_hybrid(sys, T, [math.nan, 0.0], REST)


def test_wrong_length_vector_input_is_refused_clearly(crane):
    """A 1-D input of the wrong length gets the simulator's message, not numpy's reshape error."""
    sys = jib_crane(crane, "exact")
    with pytest.raises(ValueError, match=r"inputs must be None, a callable, a constant of 2 values"):
        simulate_hybrid(sys, np.linspace(0.0, 1.0, 11), np.zeros(3), REST)


def test_constant_input_with_two_timepts(crane):
    """A constant of ninputs values is a constant, also when len(timepts) == ninputs."""
    sys = jib_crane(crane, "exact")
    u = [0.1, holding_current(crane)]
    resp = simulate_hybrid(sys, [0.0, 1.0], u, REST)
    np.testing.assert_array_equal(resp.inputs, np.tile(np.array(u)[:, None], 2))


@pytest.mark.parametrize("T", [[0.0], [0.0, 0.0, 1.0], [1.0, 0.0], [0.0, math.nan, 1.0], [0.0, math.inf]])
def test_bad_timepts(crane, T):
    with pytest.raises(ValueError, match="timepts must be at least two finite, strictly increasing times"):
        simulate_hybrid(jib_crane(crane, "exact"), T, None, REST)


def test_bad_initial_state(crane):
    sys = jib_crane(crane, "exact")
    T = [0.0, 1.0]
    with pytest.raises(ValueError, match=r"initial_state must have 6 entries"):
        simulate_hybrid(sys, T, None, REST[:5])
    with pytest.raises(ValueError, match=r"initial_state must be finite"):
        simulate_hybrid(sys, T, None, np.array([0, 0, math.nan, 0, 0, 0]))
    with pytest.raises(ValueError, match=r"rope length l"):
        simulate_hybrid(sys, T, None, None)  # zeros: l = 0


@pytest.mark.filterwarnings("ignore:Unused output")
def test_bad_systems(crane):
    block = jib_crane(crane, "exact", name="crane")
    T = [0.0, 1.0]
    no_F = ct.interconnect([block], inplist=["crane.I_t", "crane.I_h"], outlist=["crane.xi"],
                           inputs=["I_t", "I_h"], outputs=["xi"], name="noF")
    with pytest.raises(ValueError, match=r"must have an output named 'F_total'"):
        simulate_hybrid(no_F, T, None, REST)
    with pytest.raises(ValueError, match=r"neither a jib_crane\(\) block nor an interconnection"):
        simulate_hybrid(ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], name="lin"), T)
    two = ct.interconnect([block, jib_crane(crane, "exact", name="crane2")],
                          inplist=["crane.I_t", "crane.I_h", "crane2.I_t", "crane2.I_h"],
                          outlist=["crane.F_total", "crane2.F_total"], name="two")
    with pytest.raises(ValueError, match=r"exactly one crane block from jib_crane\(\); found 2"):
        simulate_hybrid(two, T)


def test_bad_params(crane):
    sys = jib_crane(crane, "exact")
    T = [0.0, 0.1]
    with pytest.raises(ValueError, match="crane_mode is set by the hybrid simulator"):
        simulate_hybrid(sys, T, None, REST, params={"crane_mode": "stick"})
    with pytest.raises(KeyError, match="unknown parameter 'crane_foo'"):
        simulate_hybrid(sys, T, None, REST, params={"crane_foo": 1})
    # a key that no block of the system declares is a misspelling the simulator catches
    with pytest.raises(KeyError, match=r"unknown parameter 'foo'; no block declares it"):
        simulate_hybrid(sys, T, None, REST, params={"foo": 1})
    with pytest.raises(ValueError, match=r"CraneParameters.f_s = 1.0 N is below f_c"):
        simulate_hybrid(sys, T, None, REST, params={"crane_f_s": 1.0})


def test_too_many_switches(crane):
    amp = 1.5 * crane.f_s / crane.k_tj
    I_h = holding_current(crane)
    resp = simulate_hybrid(jib_crane(crane, "exact"), np.linspace(0, 6, 61),
                           lambda t: [amp * math.sin(math.pi * t), I_h], REST, max_switches=3)
    assert not resp.success
    assert re.search(r"run stopped at t = [0-9.]+ s: more than 3 friction switches", resp.message)
    assert resp.switch_times.size == 4
    # the run is recorded up to the failure and NaN after it
    t_fail = resp.switch_times[-1]
    assert np.all(np.isfinite(resp.states[:, resp.time < t_fail]))
    assert np.all(np.isnan(resp.states[:, resp.time > t_fail]))


# --- physical bounds: a failed run says where and why -----------------------------------------


def test_leaving_the_trolley_bound_ends_the_run(crane):
    u = [3.0 * crane.f_s / crane.k_tj, holding_current(crane)]
    T = np.linspace(0.0, 5.0, 501)
    resp = simulate_hybrid(jib_crane(crane, "exact"), T, u, REST, bounds=StateBounds(xi_max=0.5))
    assert not resp.success
    m = re.search(r"run stopped at t = ([0-9.]+) s: the trolley reached \|xi\| = 0.5 m", resp.message)
    assert m, resp.message
    t_fail = float(m.group(1))
    before = resp.time <= t_fail
    assert np.all(np.abs(resp.states[0, before]) <= 0.5 + 1e-9)
    assert np.all(np.isnan(resp.states[:, ~before])) and np.all(np.isnan(resp.friction_mode[~before]))
    # the same run without the bound passes the point where it stopped, on the same trajectory
    free = simulate_hybrid(jib_crane(crane, "exact"), T, u, REST)
    assert free.success and free.states[0, -1] > 0.5
    np.testing.assert_allclose(resp.states[:, before], free.states[:, before], rtol=0, atol=1e-12)


def test_rope_bound_ends_the_run(crane):
    u = [0.0, 2.0 * holding_current(crane)]  # the hoist pulls the load up: l decreases
    resp = simulate_hybrid(jib_crane(crane, "exact"), np.linspace(0.0, 3.0, 301), u, REST,
                           bounds=StateBounds(l_min=0.3))
    assert not resp.success and "the rope length fell to l = 0.3 m (bound l_min)" in resp.message
    assert np.nanmin(resp.states[2]) >= 0.3 - 1e-9


def test_state_bounds_validation_and_initial_state_outside():
    with pytest.raises(ValueError, match=r"gamma_max = 2.0 rad must lie in \(0, pi/2\]"):
        StateBounds(gamma_max=2.0)
    with pytest.raises(ValueError, match="l_min"):
        StateBounds(l_min=-1.0)
    with pytest.raises(ValueError, match="xi_max"):
        StateBounds(xi_max=0.0)
    with pytest.raises(ValueError, match="initial_state is outside the physical bounds"):
        simulate_hybrid(jib_crane(), [0.0, 1.0], None, REST, bounds=StateBounds(l_min=0.6))


def test_physical_parameters_at_simulation_time_are_a_crane_built_with_them(crane):
    amp = 1.5 * 3.0 / crane.k_tj
    I_h = holding_current(crane.replace(m_p=1.0))
    T = np.linspace(0.0, 3.0, 301)

    def u(t):
        return [amp * math.sin(math.pi * t), I_h]

    given = {"crane_m_p": 1.0, "crane_f_s": 3.0, "crane_f_c": 2.5}
    a = simulate_hybrid(jib_crane(crane, "exact"), T, u, REST, params=given)
    b = simulate_hybrid(jib_crane(crane.replace(m_p=1.0, f_s=3.0, f_c=2.5), "exact"), T, u, REST)
    assert a.switch_times.size > 2 and a.success and b.success
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(a.friction_mode, b.friction_mode)
    np.testing.assert_allclose(a.switch_times, b.switch_times, rtol=0, atol=1e-9)
    assert a.params == given
