"""Tests of the frozen-l analysis helpers."""

from __future__ import annotations

import dataclasses

import matplotlib

matplotlib.use("Agg")

import control as ct  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from crane_control.analysis import (  # noqa: E402
    bode_vertices,
    frequency_responses,
    frozen_tracking,
    hinf_norms,
    open_loop,
    paper_reference,
    pole_map,
    servo_closed_loop,
    servo_tracking_loop,
)
from crane_control.certificates import frozen_hinf_norms  # noqa: E402
from crane_control.hinf import design_hinf  # noqa: E402
from crane_control.linear import servo_matrices  # noqa: E402


@pytest.fixture(scope="module")
def design():
    return design_hinf(grid=False)


def test_servo_closed_loop_is_exactly_G_zw():
    d = design_hinf(grid=[0.1, 0.4, 0.7])
    for l, n in zip(d.certificate.grid_l, d.certificate.grid_norm, strict=True):
        sys = servo_closed_loop(d, l)
        assert sys.input_labels == ["w"]
        assert sys.output_labels == [f"z[{i}]" for i in range(d.Cz.shape[0])]
        assert ct.linfnorm(sys)[0] == pytest.approx(n, rel=1e-6)
        # independent: the G_zw matrices written out from eq. (12) closed with u = K x_s
        A_s, B_s, B_ef, _ = servo_matrices(d.crane, l)
        np.testing.assert_allclose(sys.A, A_s + B_s @ d.K)
        np.testing.assert_allclose(sys.B, B_ef)
        np.testing.assert_allclose(sys.C, d.Cz + d.Dz @ d.K)
        assert not np.any(sys.D)
        assert n <= d.gamma


def test_servo_tracking_loop_signals_and_integral_action(design):
    sys = servo_tracking_loop(design, 0.4)
    assert sys.input_labels == ["r", "w"]
    assert sys.output_labels[:2] == ["y", "I_t"]
    dc = ct.dcgain(sys)
    assert dc[0, 0] == pytest.approx(1.0, rel=1e-9)  # x_e integrator: no steady error
    # constant friction: the steady current cancels it, -w/k_tj (w = -F_n)
    assert dc[1, 1] == pytest.approx(-1.0 / design.crane.k_tj, rel=1e-9)


def test_open_loop_is_generalized_plant(design):
    P = open_loop(design, 0.3)
    assert P.input_labels == ["w", "u_rc"]
    assert P.nstates == 5


def test_hinf_norms_against_frequency_sweep(design):
    res = hinf_norms(design, ls=[0.1, 0.25, 0.7])
    w = np.logspace(-2, 3, 3000)
    for l, n in zip(res.l, res.norm, strict=True):
        sys = design.closed_loop(l)
        # the sweep is a lower bound of the true norm, close to it on a fine grid
        sweep = max(np.linalg.norm(sys(1j * x), 2) for x in w)
        assert sweep <= n * (1 + 1e-8)
        assert sweep >= n * (1 - 1e-2)
    assert res.within_bound and res.stable
    assert "within" in str(res)


def test_hinf_norms_grid_matches_certificate():
    d = design_hinf(grid=25)
    res = hinf_norms(d, ls=25)
    np.testing.assert_allclose(res.norm, d.certificate.grid_norm, rtol=1e-9)


def test_hinf_norms_are_the_frozen_norms_with_the_design_bound(design):
    ls = [0.1, 0.4, 0.7]
    res = hinf_norms(design, ls=ls)
    bare = frozen_hinf_norms(design.crane, design.K, design.Cz, design.Dz, ls)
    for field in ("l", "norm", "max_real_pole", "peak_frequency"):
        np.testing.assert_array_equal(getattr(res, field), getattr(bare, field))
    assert res.gamma == design.gamma and bare.gamma is None
    assert "gamma" not in str(bare) and str(bare) in str(res)
    with pytest.raises(ValueError, match="gamma = None"):
        _ = bare.within_bound
    tight = dataclasses.replace(res, gamma=0.5 * res.worst_norm)
    assert not tight.within_bound and "NOT within" in str(tight)


def test_frequency_responses_and_bode(design):
    fr = frequency_responses(design)
    assert len(fr) == 2 and isinstance(fr[0], ct.FrequencyResponseData)
    op = frequency_responses(design, ls=3, which="open")
    assert len(op) == 3
    cplt = bode_vertices(design)
    assert isinstance(cplt, ct.ControlPlot)
    with pytest.raises(ValueError, match="which"):
        frequency_responses(design, which="nope")


def test_pole_map(design):
    cplt = pole_map(design, ls=10, s=4)
    assert isinstance(cplt, ct.ControlPlot)
    P, ax = cplt.poles, cplt.axes[0, 0]
    assert P.shape == (10, 5)
    np.testing.assert_allclose(np.sort_complex(P[0]), np.sort_complex(design.poles(design.l_range[0])))
    assert cplt.figure is ax.figure
    assert np.all(P.real < -design.limits.decay_rate * (1 - 1e-6))
    assert ax.get_xlabel().startswith("Re")


def test_frozen_tracking(design):
    t = np.linspace(0, 10, 1001)
    resp = frozen_tracking(design, 0.4, t)
    assert resp.outputs[0][-1] == pytest.approx(0.6, abs=2e-3)
    np.testing.assert_allclose(paper_reference(np.array([0.0, 100.0])), [0.0, 0.6])
