"""Property-based tests: every generated input either works or is refused by name.

Hypothesis generates crane parameters, rope ranges, gains, scenario options and
command lines (well over 1,000 cases in all).  Each case must either succeed, with
finite results, or raise one of the documented error types with a message that
names the offending field; never a traceback from deep inside, a hang, or a
silent non-finite result.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import crane_control as cc
from crane_control.cli import _build_parser
from crane_control.linear import check_l_range

FIELDS = cc.CraneParameters.field_names()
DEFAULTS = cc.CraneParameters().as_dict()

# Values a user might type: sensible ones near the defaults, and wrong ones.
bad_values = st.sampled_from([0.0, -1.0, math.nan, math.inf, -math.inf, "1.0", None, True, [1.0], 1e308])


def _near(default: float):
    return st.floats(min_value=0.2 * default, max_value=5.0 * default, allow_nan=False)


@st.composite
def crane_changes(draw):
    names = draw(st.lists(st.sampled_from(FIELDS), min_size=1, max_size=4, unique=True))
    changes = {}
    for name in names:
        if draw(st.booleans()):
            changes[name] = draw(bad_values)
        elif name.startswith("eta_"):
            changes[name] = draw(st.floats(min_value=0.05, max_value=1.0))
        else:
            changes[name] = draw(_near(DEFAULTS[name]))
    return changes


def _names_field(exc: BaseException, names) -> bool:
    text = str(exc)
    return any(name in text for name in names)


SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(crane_changes())
def test_crane_parameters_work_or_name_the_field(changes):
    try:
        p = cc.CraneParameters(**changes)
    except (TypeError, ValueError) as exc:
        assert _names_field(exc, list(changes) + ["f_s", "f_c"]), str(exc)
        return
    for value in (p.m_j, p.k_tj, p.m_l, p.k_tl):
        assert math.isfinite(value) and value > 0
    assert p.f_s >= p.f_c


range_values = st.one_of(
    st.floats(min_value=-1.0, max_value=50.0),
    st.sampled_from([0.0, math.nan, math.inf, -math.inf, "0.1", "x", None]),
)


@settings(max_examples=200, deadline=None)
@given(st.one_of(st.tuples(range_values, range_values), st.lists(range_values, max_size=3), st.none()))
def test_rope_ranges_work_or_name_l_range(l_range):
    try:
        lo, hi = check_l_range(l_range)
    except ValueError as exc:
        assert "l_range" in str(exc)
        return
    assert math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi


gain_like = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=0, max_size=7),
    st.integers(min_value=0, max_value=7).map(lambda n: np.ones(n)),
    st.just(np.ones((5, 1))),
    st.floats(),
    st.none(),
)


@settings(max_examples=200, deadline=None)
@given(gain_like, st.booleans())
def test_gains_work_or_name_the_convention(value, wrapped):
    try:
        gain = cc.ServoGain(value) if wrapped else cc.servo_gain(value)
    except TypeError as exc:
        # servo_gain names the convention; ServoGain names the argument and what it must be
        assert ("u = K x_s" in str(exc)) if not wrapped else str(exc).startswith("K must be"), str(exc)
        return
    except ValueError as exc:
        assert wrapped and str(exc).startswith("K must"), str(exc)
        return
    assert wrapped, "servo_gain accepted a bare value"
    assert gain.K.shape == (1, 5) and np.all(np.isfinite(gain.K))


SCENARIO_FIELDS = [f.name for f in dataclasses.fields(cc.Scenario)]
scenario_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-5, max_value=5000),
    st.sampled_from(["exact", "smoth", "paper", "affine", "warn", "sigma", "DOP853", "", None]),
    st.just({"foo": 1}),
    st.just((0.1, 0.7)),
    st.just((0.7, 0.1)),
)


@settings(max_examples=250, deadline=None)
@given(st.dictionaries(st.sampled_from(SCENARIO_FIELDS + ["horizn", "l_rnage"]), scenario_values, max_size=3))
def test_scenario_options_work_or_name_the_field(changes):
    try:
        scenario = cc.paper_scenario(**changes)
    except (TypeError, ValueError, KeyError) as exc:
        assert _names_field(exc, list(changes) + ["rope", "l_range"]), str(exc)
        return
    assert isinstance(scenario, cc.Scenario)
    assert np.all(np.isfinite(scenario.timepts))


cli_tokens = st.sampled_from(["--n", "--seed", "--out", "--workers", "--chunk-size", "--horizon", "--design",
                              "--engine", "--resume", "--scheduler", "--quiet", "--polytope", "--bogus"])
cli_values = st.sampled_from(["0", "-1", "3", "1e3", "nan", "inf", "x", "100000000000", "nominal", "affine",
                              "out", ""])


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(command=st.sampled_from(["campaign", "reproduce", "bogus"]),
       pairs=st.lists(st.tuples(cli_tokens, cli_values), max_size=4))
def test_cli_arguments_parse_or_exit_with_a_message(capsys, command, pairs):
    argv = [command] + [tok for pair in pairs for tok in pair]
    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        assert exc.code == 2
        err = capsys.readouterr().err
        assert "error:" in err and "Traceback" not in err
        return
    assert args.command == command
    if command == "campaign":
        assert args.n >= 1 and args.seed >= 0


@pytest.fixture(scope="module")
def short_scenario():
    scenario = cc.paper_scenario(horizon=1.5, n_points=151)
    scenario.designs()
    return scenario


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.floats(min_value=-50.0, max_value=50.0), min_size=5, max_size=5),
       st.sampled_from(["conventional", "proposed"]))
def test_simulations_with_any_gain_succeed_finitely_or_fail_by_name(short_scenario, K, method):
    resp = cc.simulate(short_scenario, method=method, hinf=cc.ServoGain(K), on_polytope_exit="ignore")
    values = cc.metrics(resp, short_scenario)
    if resp.success:
        finite = np.isfinite(np.asarray(resp.outputs, dtype=float))
        assert finite.all(), "a successful run returned non-finite outputs"
        assert all(math.isfinite(values[k]) for k in ("final_error", "overshoot", "peak_current", "ise"))
    else:
        assert resp.message and ("t =" in resp.message or "at t" in resp.message), resp.message
        assert all(math.isnan(v) for v in values.values())
