"""The one verification type, Check: its fields, its summary, and that a perturbed certificate fails it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import crane_control as cc
from crane_control.certificates import Check


def test_on_grid_reports_the_extreme_value_and_where():
    xs = np.linspace(-1.0, 1.0, 21)
    c = Check.on_grid("x^2 - 2 < 0 on [-1, 1]", xs**2 - 2.0, xs, upper=0.0, names=("x",))
    assert c.passed and c.worst == pytest.approx(-1.0) and c.where == {"x": -1.0}  # the first of the two maxima
    assert c.grid.shape == (21,) and c.parts == () and c.certificate is None
    np.testing.assert_array_equal(c.values, xs**2 - 2.0)
    # a lower bound: the worst is the smallest value
    low = Check.on_grid("x + 2 > 0.5", xs + 2.0, xs, lower=0.5, names=("x",))
    assert low.passed and low.worst == pytest.approx(1.0) and low.where == {"x": -1.0}
    # points with several coordinates name each one
    pts = np.column_stack([xs, -xs])
    two = Check.on_grid("x y < 0.3", xs * -xs, pts, upper=0.3, names=("x", "y"))
    assert two.passed and two.worst == pytest.approx(0.0) and two.where == {"x": 0.0, "y": -0.0}


def test_on_grid_fails_where_the_inequality_does_and_on_nan():
    xs = np.array([0.0, 0.5, 1.0])
    bad = Check.on_grid("x - 0.7 < 0", xs - 0.7, xs, upper=0.0, names=("x",))
    assert not bad.passed and bad.worst == pytest.approx(0.3) and bad.where == {"x": 1.0}
    # non-strict bounds accept equality, strict ones do not
    assert Check.on_grid("x <= 1", xs, xs, upper=1.0, strict=False, names=("x",)).passed
    assert not Check.on_grid("x < 1", xs, xs, upper=1.0, names=("x",)).passed
    nan = Check.on_grid("v < 0", [-1.0, math.nan, -2.0], xs, upper=0.0, names=("x",))
    assert not nan.passed and math.isnan(nan.worst) and nan.where == {"x": 0.5}
    with pytest.raises(ValueError, match="exactly one"):
        Check.on_grid("v", xs, xs)
    with pytest.raises(ValueError, match="points"):
        Check.on_grid("v", xs, xs[:2], upper=0.0)


def test_all_of_passes_only_when_every_part_does_and_reports_the_failing_one():
    ok = Check("a > 0", passed=True, worst=1.0)
    bad = Check.on_grid("b < 0", [-1.0, 2.0], [0.1, 0.2], upper=0.0)
    whole = Check.all_of("a and b", [ok, bad], certificate="evidence")
    assert not whole.passed and whole.worst == 2.0 and whole.where == {"l": 0.2}
    assert whole.parts == (ok, bad) and whole.certificate == "evidence"
    good = Check.all_of("a", [ok])
    assert good.passed and good.worst == 1.0
    with pytest.raises(ValueError, match="at least one"):
        Check.all_of("nothing", [])


def test_summary_names_the_inequality_the_worst_value_where_and_the_verdict():
    bad = Check.on_grid("λ_max(M(l)) < 0", [-1.0, 0.25], [0.1, 0.7], upper=0.0)
    s = bad.summary
    assert "λ_max(M(l)) < 0" in s and "0.25" in s and "l = 0.7" in s and "2 points" in s and "FAILED" in s
    assert str(bad) == s
    whole = Check.all_of("the certificate", [Check("X ≻ 0", passed=True, worst=3.0), bad])
    lines = str(whole).splitlines()
    assert lines[0].startswith("the certificate: worst 0.25 at l = 0.7") and lines[0].endswith("FAILED")
    assert lines[1].endswith("passed") and "X ≻ 0" in lines[1] and "FAILED" in lines[2]
    assert "<pre>" in whole._repr_html_()


def test_check_is_exported_and_frozen():
    assert cc.Check is Check and "Check" in cc.__all__
    c = Check("a", passed=True, worst=0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.passed = False  # type: ignore[misc]


@pytest.fixture(scope="module")
def hinf():
    return cc.design_hinf(grid=20)


def test_hinf_check_fields_and_a_scaled_gain_fails(hinf):
    check = hinf.check(grid=20)
    assert check.passed and check.certificate is not hinf.certificate  # re-evaluated with NumPy
    vertex = check.parts[0]
    assert "eq. (15)" in vertex.what and vertex.grid.shape == (4, 2) and set(vertex.where) == {"l", "1/l"}
    assert check.parts[-1].grid.shape == (20,) and check.parts[-1].worst <= hinf.gamma
    np.testing.assert_array_equal(check.parts[-1].grid, np.linspace(*hinf.l_range, 20))
    # the vertex at which the first failing inequality is worst is named, and the verdict is FAILED
    bad = hinf.check(K=1.5 * hinf.K, grid=False)
    assert not bad.passed and bad.worst >= 0
    assert tuple(bad.where.values()) in {tuple(v) for v in hinf.vertices}
    assert "FAILED" in bad.summary and f"{bad.worst:.5g}" in bad.summary
    assert not hinf.check(gamma=0.5 * hinf.gamma, grid=False).passed
    # the stored certificate gives the same verdict as the re-evaluation
    assert hinf.certificate.check().worst == pytest.approx(check.worst, rel=1e-9)
