"""Tests of the frozen-l analysis helpers."""

from __future__ import annotations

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
)
from crane_control.hinf import design_hinf  # noqa: E402


@pytest.fixture(scope="module")
def design():
    return design_hinf(grid=False)


def test_servo_closed_loop_signals_and_integral_action(design):
    sys = servo_closed_loop(design, 0.4)
    assert sys.input_labels == ["r", "w"]
    assert sys.output_labels[:2] == ["y", "I_t"]
    dc = ct.dcgain(sys)
    assert dc[0, 0] == pytest.approx(1.0, rel=1e-9)  # x_e integrator: no steady error
    # constant friction: the steady current cancels it, -w/k_tj (w = -F_n)
    assert dc[1, 1] == pytest.approx(-1.0 / design.params.k_tj, rel=1e-9)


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
    fig, ax, P = pole_map(design, ls=10)
    assert P.shape == (10, 5)
    assert np.all(P.real < -design.limits.decay_rate * (1 - 1e-6))
    assert ax.get_xlabel().startswith("Re")


def test_frozen_tracking(design):
    t = np.linspace(0, 10, 1001)
    resp = frozen_tracking(design, 0.4, t)
    assert resp.outputs[0][-1] == pytest.approx(0.6, abs=2e-3)
    np.testing.assert_allclose(paper_reference(np.array([0.0, 100.0])), [0.0, 0.6])
