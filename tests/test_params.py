"""Block parameters: own prefix checked, other blocks' keys ignored, system-level misspellings caught,
validation once per distinct set of values."""

import control as ct
import numpy as np
import pytest

from crane_control._params import ROLE_PREFIXES, BlockParams, check_block_params, check_system_params


def test_own_prefix_is_checked_and_other_keys_ignored():
    check_block_params({"hoist_omega": 1.0, "crane_m_p": 1.0, "gain": 2.0}, "hoist_", ["hoist_omega"], "h")
    with pytest.raises(KeyError, match=r"h: unknown parameter 'hoist_omga'; this block accepts \['hoist_omega'\]"):
        check_block_params({"hoist_omga": 1.0}, "hoist_", ["hoist_omega"], "h")
    check_block_params(None, "hoist_", [], "h")
    assert "crane_" in ROLE_PREFIXES and "sim_" not in ROLE_PREFIXES


def test_system_check_catches_keys_no_block_declares():
    sys = ct.nlsys(None, lambda t, x, u, p: u, inputs=1, outputs=1, params={"gain": 2.0}, name="user")
    check_system_params(sys, {"gain": 3.0, "crane_m_p": 1.0})  # prefixed keys are left to the blocks
    msg = r"user: unknown parameter 'gian'; no block declares it \(declared: \['gain'\]\)"
    with pytest.raises(KeyError, match=msg):
        check_system_params(sys, {"gian": 3.0})
    with pytest.raises(KeyError, match="parameter keys must be strings"):
        check_system_params(sys, {1: 3.0})


def test_block_params_parse_once_per_set_of_values():
    calls = []

    def parse(values):
        calls.append(dict(values))
        if values["x_a"] < 0:
            raise ValueError("x_a must be >= 0")
        return values["x_a"] * 10

    bp = BlockParams("x_", {"x_a": 1.0}, "blk", parse)
    assert bp.default_settings == 10.0 and len(calls) == 1
    assert bp(None) == 10.0 and bp({}) == 10.0 and bp({"other": 1}) == 10.0
    value = 2.5
    for _ in range(5):
        assert bp({"x_a": value, "other": object()}) == 25.0  # a fresh dict holding the same value object
    assert len(calls) == 2
    assert bp({"x_a": 3.0}) == 30.0 and len(calls) == 3
    with pytest.raises(KeyError, match="x_b"):
        bp({"x_b": 1})
    with pytest.raises(ValueError, match="x_a must be"):
        bp({"x_a": -1.0})
    with pytest.raises(ValueError, match="x_a must be"):
        BlockParams("x_", {"x_a": -1.0}, "blk", parse)  # defaults are validated at construction
    with pytest.raises(ValueError, match=r"lack the block's prefix 'x_'"):
        BlockParams("x_", {"a": 1.0}, "blk", parse)


def test_block_params_refresh_when_a_value_object_changes():
    bp = BlockParams("x_", {"x_v": np.zeros(2)}, "blk", lambda v: float(np.sum(v["x_v"])))
    assert bp({"x_v": np.ones(2)}) == 2.0
    assert bp({"x_v": np.full(2, 2.0)}) == 4.0
