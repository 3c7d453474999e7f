"""The paper's figures: data/plot split, ControlPlot results, optional arguments, matplotlib kwargs."""

import control as ct
import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from crane_control import CraneResponse  # noqa: E402
from crane_control.plotting import (  # noqa: E402
    FIGURES,
    STYLES,
    FigureData,
    figure_data,
    plot_figure,
    plot_load_position,
    plot_rope_length,
    plot_swing_angle,
)

PLOTS = [plot_rope_length, plot_load_position, plot_swing_angle]


def _response(offset):
    t = np.linspace(0.0, 2.0, 21)
    labels = ["x_p", "gamma", "l", "r"]
    y = np.vstack([0.6 * (1 - np.exp(-t)) + offset, 0.1 * np.sin(t) + offset, 0.6 - 0.1 * t + offset,
                   0.6 * (1 - np.exp(-8.33 * t**3))])
    return CraneResponse(t, y, output_labels=labels)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.mark.parametrize("plot", PLOTS)
@pytest.mark.parametrize("which", ["both", "conventional", "proposed"])
def test_every_plot_returns_a_control_plot_with_optional_responses(plot, which):
    conv, prop = _response(0.0), _response(0.01)
    kw = {"both": dict(conventional=conv, proposed=prop), "conventional": dict(conventional=conv),
          "proposed": dict(proposed=prop)}[which]
    cp = plot(**kw)
    assert isinstance(cp, ct.ControlPlot)
    assert cp.axes.shape == (1, 1) and cp.figure is cp.axes[0, 0].figure
    n_ref = 1 if plot is plot_load_position else 0
    assert len(cp.lines[0, 0]) == n_ref + len(kw)
    assert [t.get_text() for t in cp.legend.get_texts()][n_ref:] == list(kw)


@pytest.mark.parametrize("plot", PLOTS)
def test_kwargs_reach_matplotlib_and_ax_is_used(plot):
    fig, ax = plt.subplots()
    cp = plot(_response(0.0), _response(0.01), ax=ax, linewidth=3.5, title="mine")
    assert cp.axes[0, 0] is ax and cp.figure is fig and ax.get_title() == "mine"
    assert all(line.get_linewidth() == 3.5 for line in cp.lines[0, 0])
    # the paper's styles stay where not overridden
    assert cp.lines[0, 0][-1].get_linestyle() == "-" and cp.lines[0, 0][-2].get_linestyle() == "--"


@pytest.mark.parametrize("plot", PLOTS)
def test_scheduled_is_a_third_line_with_its_label_and_signal(plot):
    """``scheduled=`` adds a third, dash-dotted line after the two; the paper's two keep their look."""
    conv, prop, sched = _response(0.0), _response(0.01), _response(0.02)
    two = plot(conv, prop)
    three = plot(conv, prop, scheduled=sched)
    n_ref = 1 if plot is plot_load_position else 0
    lines2, lines3 = two.lines[0, 0], three.lines[0, 0]
    assert len(lines3) == len(lines2) + 1 == n_ref + 3
    assert [t.get_text() for t in three.legend.get_texts()][n_ref:] == ["conventional", "proposed", "scheduled"]
    for a, b in zip(lines2, lines3[:-1], strict=True):  # the existing lines are drawn exactly as without the third
        assert (a.get_label(), a.get_linestyle(), a.get_color()) == (b.get_label(), b.get_linestyle(), b.get_color())
        np.testing.assert_array_equal(a.get_ydata(), b.get_ydata())
    last = lines3[-1]
    assert last.get_label() == "scheduled" and last.get_linestyle() == STYLES["scheduled"]["linestyle"]
    signal = FIGURES[{plot_rope_length: "rope_length", plot_load_position: "load_position",
                      plot_swing_angle: "swing_angle"}[plot]][0]
    np.testing.assert_array_equal(last.get_xdata(), sched.time)
    np.testing.assert_array_equal(last.get_ydata(), sched.outputs[signal])
    # alone, and with ax=/kwargs
    fig, ax = plt.subplots()
    alone = plot(scheduled=sched, ax=ax, linewidth=2.5)
    assert alone.axes[0, 0] is ax and len(alone.lines[0, 0]) == n_ref + 1
    assert all(line.get_linewidth() == 2.5 for line in alone.lines[0, 0])


def test_figure_data_takes_scheduled_by_keyword():
    conv, prop, sched = _response(0.0), _response(0.01), _response(0.02)
    d = figure_data("swing_angle", conv, prop, scheduled=sched, responses={"lqr": _response(0.03)})
    assert [t.name for t in d.traces] == ["conventional", "proposed", "scheduled", "lqr"]
    np.testing.assert_array_equal(d.traces[2].values, sched.outputs["gamma"])
    np.testing.assert_array_equal(d.traces[2].time, sched.time)
    ref = figure_data("load_position", scheduled=sched)  # the reference comes from the first response given
    assert [t.name for t in ref.traces] == ["reference", "scheduled"]
    np.testing.assert_array_equal(ref.traces[0].values, sched.outputs["r"])
    deg = figure_data("swing_angle", scheduled=sched, degrees=True)
    np.testing.assert_allclose(deg.traces[0].values, np.degrees(sched.outputs["gamma"]), rtol=1e-15)
    with pytest.raises(ValueError, match=r"\['scheduled'\] given both by name and in responses="):
        figure_data("rope_length", scheduled=sched, responses={"scheduled": conv})


def test_plot_figure_returns_a_control_plot():
    data = figure_data("rope_length", responses={"scheduled": _response(0.02)})
    cp = plot_figure(data, color="g")
    assert isinstance(cp, ct.ControlPlot)
    assert cp.lines[0, 0][0].get_label() == "scheduled" and cp.lines[0, 0][0].get_color() == "g"


def test_figure_data_is_the_responses_signals():
    conv, prop = _response(0.0), _response(0.01)
    d = figure_data("load_position", conv, prop)
    assert isinstance(d, FigureData) and [t.name for t in d.traces] == ["reference", "conventional", "proposed"]
    np.testing.assert_array_equal(d.traces[0].values, conv.outputs["r"])
    np.testing.assert_array_equal(d.traces[2].values, prop.outputs["x_p"])
    deg = figure_data("swing_angle", proposed=prop, degrees=True)
    np.testing.assert_allclose(deg.traces[0].values, np.degrees(prop.outputs["gamma"]), rtol=1e-15)
    assert "deg" in deg.ylabel
    assert set(FIGURES) == {"rope_length", "load_position", "swing_angle"} and set(STYLES) >= {"reference"}


def test_figure_data_errors():
    with pytest.raises(ValueError, match=r"needs at least one response"):
        figure_data("rope_length")
    with pytest.raises(ValueError, match=r"unknown figure 'fig5'; valid"):
        figure_data("fig5", _response(0.0))
    with pytest.raises(KeyError, match=r"no output 'x_p'"):
        figure_data("load_position", CraneResponse([0.0, 1.0], np.zeros((1, 2)), output_labels=["r"]))
