"""The paper's figures (Figs. 2-4) from closed-loop responses.

As in python-control, computing and plotting are split: the simulation
(:func:`~crane_control.simulate`) returns the data, a
:class:`~crane_control.CraneResponse`; :func:`figure_data` picks the traces
of a figure from responses (plain arrays, usable without matplotlib); and
:func:`plot_figure` draws them, returning a ``control.ControlPlot``
(``.lines``, ``.axes``, ``.figure``, ``.legend``) like python-control's own
plotting functions.  :func:`plot_rope_length`, :func:`plot_load_position`
and :func:`plot_swing_angle` do both.  Line styles follow the paper: dotted
reference, dashed conventional, solid proposed; keyword arguments reach
matplotlib's ``Axes.plot`` and override them.  A third method,
``scheduled=`` (the gain-scheduled H∞ + MRAC), is drawn dash-dotted.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np

__all__ = [
    "FigureData",
    "Trace",
    "figure_data",
    "plot_figure",
    "plot_rope_length",
    "plot_load_position",
    "plot_swing_angle",
    "FIGURES",
    "STYLES",
]

STYLES = {
    "reference": {"linestyle": ":", "color": "k", "label": "reference"},
    "conventional": {"linestyle": "--", "color": "tab:blue", "label": "conventional"},
    "proposed": {"linestyle": "-", "color": "tab:red", "label": "proposed"},
    "scheduled": {"linestyle": "-.", "color": "tab:green", "label": "scheduled"},
    "scheduled_2dof": {"linestyle": "-", "color": "tab:purple", "label": "scheduled, 2-DOF"},
}

#: The paper's figures: (output signal, reference signal or None, y label, title).
FIGURES = {
    "rope_length": ("l", None, "rope length l [m]", "Fig. 2  Rope length"),
    "load_position": ("x_p", "r", "load position x_p [m]", "Fig. 3  Load position"),
    "swing_angle": ("gamma", None, "swing angle γ [rad]", "Fig. 4  Swing angle"),
}


@dataclass(frozen=True)
class Trace:
    """One line of a figure: its name (a key of :data:`STYLES` or free text), times and values.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.plotting import Trace
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> trace = Trace("measured", t, 0.6 * t)
    >>> trace.name, trace.values.shape
    ('measured', (11,))
    """

    name: str
    time: np.ndarray
    values: np.ndarray


@dataclass(frozen=True)
class FigureData:
    """The traces of one figure, ready to plot (see :func:`plot_figure`).

    Attributes
    ----------
    traces : tuple of Trace
        The reference first (when the figure has one), then one per response.
    ylabel, title : str
        Axis label and title.

    Examples
    --------
    Data of one's own, drawn in the paper's style (a trace named after a
    :data:`STYLES` key takes its style):

    >>> import matplotlib.pyplot as plt
    >>> import numpy as np
    >>> import crane_control as cc
    >>> from crane_control.plotting import FigureData, Trace
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> data = FigureData((Trace("reference", t, 0.6 * t), Trace("measured", t, 0.5 * t)), "x_p [m]", "A test run")
    >>> cplt = cc.plot_figure(data)
    >>> [line.get_linestyle() for line in cplt.lines[0, 0]]
    [':', '-']
    >>> plt.close(cplt.figure)
    """

    traces: tuple[Trace, ...]
    ylabel: str
    title: str


def _signal(resp: Any, name: str) -> np.ndarray:
    labels = list(resp.output_labels)
    if name not in labels:
        raise KeyError(f"the response has no output {name!r}; it has {labels}")
    return np.asarray(resp.outputs[labels.index(name)], dtype=float)


def figure_data(figure: str, conventional: Any = None, proposed: Any = None, *, scheduled: Any = None,
                responses: Mapping[str, Any] | None = None, degrees: bool = False) -> FigureData:
    """The traces of one of the paper's figures, from simulation responses.

    Parameters
    ----------
    figure : {"rope_length", "load_position", "swing_angle"}
        Fig. 2, 3 or 4 (:data:`FIGURES`).
    conventional, proposed : TimeResponseData, optional
        Responses of the paper's two methods (either may be omitted).
    scheduled : TimeResponseData, optional
        Response of the ``"scheduled"`` method (keyword only), drawn after
        the two.
    responses : mapping of str to TimeResponseData, optional
        Further responses by label (e.g. ``{"lqr": resp}``), after the
        named ones.
    degrees : bool
        Swing angle in degrees (Fig. 4 only).

    Returns
    -------
    FigureData

    Raises
    ------
    ValueError
        For an unknown figure, when no response is given, or when
        ``responses`` repeats a label given by name.
    KeyError
        When a response lacks the figure's signal.

    Examples
    --------
    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario()
    >>> conventional, proposed = cc.simulate(scenario, "conventional"), cc.simulate(scenario, "proposed")
    >>> data = cc.figure_data("swing_angle", conventional, proposed, degrees=True)
    >>> [trace.name for trace in data.traces], data.ylabel
    (['conventional', 'proposed'], 'swing angle γ [deg]')
    >>> [trace.name for trace in cc.figure_data("load_position", conventional, proposed).traces]
    ['reference', 'conventional', 'proposed']
    """
    if figure not in FIGURES:
        raise ValueError(f"unknown figure {figure!r}; valid: {list(FIGURES)}")
    signal, reference, ylabel, title = FIGURES[figure]
    named = {"conventional": conventional, "proposed": proposed, "scheduled": scheduled}
    named = {k: v for k, v in named.items() if v is not None}
    extra = dict(responses or {})
    repeated = sorted(set(named) & set(extra))
    if repeated:
        raise ValueError(f"figure_data({figure!r}): {repeated} given both by name and in responses=; give each "
                         "response once")
    given = {**named, **{k: v for k, v in extra.items() if v is not None}}
    if not given:
        raise ValueError(f"figure_data({figure!r}) needs at least one response (conventional=, proposed=, "
                         "scheduled= or responses=)")
    scale = 180.0 / np.pi if degrees and figure == "swing_angle" else 1.0
    if scale != 1.0:
        ylabel = "swing angle γ [deg]"
    traces = []
    if reference is not None:
        first = next(iter(given.values()))
        traces.append(Trace("reference", np.asarray(first.time, dtype=float), _signal(first, reference) * scale))
    for name, resp in given.items():
        traces.append(Trace(name, np.asarray(resp.time, dtype=float), _signal(resp, signal) * scale))
    return FigureData(tuple(traces), ylabel, title)


def plot_figure(data: FigureData, ax: Any = None, *, title: str | None = None, legend_loc: str = "best",
                **kwargs: Any) -> ct.ControlPlot:
    """Draw a :class:`FigureData`.

    Parameters
    ----------
    data : FigureData
        From :func:`figure_data`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into (a new figure when None).
    title : str, optional
        Title instead of the paper's.
    legend_loc : str
        Legend location (matplotlib's ``loc``).
    **kwargs
        Passed to every ``Axes.plot`` call, over the paper's styles
        (:data:`STYLES`), e.g. ``linewidth=2``.

    Returns
    -------
    control.ControlPlot
        ``lines`` (a 1x1 array holding the list of lines), ``axes`` (1x1),
        ``figure`` and ``legend``.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import crane_control as cc
    >>> resp = cc.simulate(cc.paper_scenario(), "proposed")
    >>> cplt = cc.plot_figure(cc.figure_data("rope_length", proposed=resp), title="Hoisting", linewidth=2)
    >>> type(cplt).__name__, cplt.axes.shape, cplt.axes[0, 0].get_title()
    ('ControlPlot', (1, 1), 'Hoisting')
    >>> plt.close(cplt.figure)
    """
    if ax is None:
        import matplotlib.pyplot as plt  # on first use: a figure is drawn

        fig, ax = plt.subplots(figsize=(6.4, 3.6))
    else:
        fig = ax.figure
    lines = []
    for trace in data.traces:
        style = dict(STYLES.get(trace.name, {"label": trace.name}))
        style.update(kwargs)
        lines += ax.plot(trace.time, trace.values, **style)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(data.ylabel)
    ax.set_title(data.title if title is None else title)
    ax.grid(True, alpha=0.3)
    legend = ax.legend(loc=legend_loc)
    fig.tight_layout()
    line_array = np.empty((1, 1), dtype=object)
    line_array[0, 0] = lines
    return ct.ControlPlot(line_array, axes=np.array([[ax]]), figure=fig, legend=legend)


_PLOT_PARAMETERS = """
    Parameters
    ----------
    conventional, proposed : TimeResponseData, optional
        Responses to draw (at least one response in all){reference}.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into.
    scheduled : TimeResponseData, optional
        Response of the ``"scheduled"`` method (keyword only; dash-dotted).{extra}
    **kwargs
        ``responses=``, ``title=``, ``legend_loc=`` or matplotlib line
        properties (see :func:`plot_figure`).

    Returns
    -------
    control.ControlPlot
"""


def _plot_parameters(reference: str = "", extra: str = "") -> Callable[[Callable], Callable]:
    """Insert the Parameters and Returns sections the figure functions share into a function's docstring.

    They go after the summary and before an Examples section (numpydoc's order).
    """
    def decorate(func: Callable) -> Callable:
        summary, heading, examples = (func.__doc__ or "").rstrip().partition("\n\n    Examples\n")
        shared = _PLOT_PARAMETERS.format(reference=reference, extra=extra)
        func.__doc__ = summary + "\n" + shared + ("\n    Examples\n" + examples if heading else "")
        return func
    return decorate


def _plot_paper_figure(figure: str, conventional: Any, proposed: Any, scheduled: Any, ax: Any,
                       kwargs: dict[str, Any], **options: Any) -> ct.ControlPlot:
    """:func:`figure_data` then :func:`plot_figure`; ``responses=`` of ``kwargs`` goes to the former."""
    responses = kwargs.pop("responses", None)
    data = figure_data(figure, conventional, proposed, scheduled=scheduled, responses=responses, **options)
    return plot_figure(data, ax, **kwargs)


@_plot_parameters()
def plot_rope_length(conventional: Any = None, proposed: Any = None, ax: Any = None, *, scheduled: Any = None,
                     **kwargs: Any) -> ct.ControlPlot:
    """Fig. 2: rope length ``l`` (dashed conventional, solid proposed, dash-dotted scheduled).

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario()
    >>> cplt = cc.plot_rope_length(cc.simulate(scenario, "conventional"), cc.simulate(scenario, "proposed"))
    >>> [line.get_label() for line in cplt.lines[0, 0]], cplt.axes[0, 0].get_ylabel()
    (['conventional', 'proposed'], 'rope length l [m]')
    >>> plt.close(cplt.figure)
    """
    return _plot_paper_figure("rope_length", conventional, proposed, scheduled, ax, kwargs)


@_plot_parameters(reference="; the reference is the first one's ``r``")
def plot_load_position(conventional: Any = None, proposed: Any = None, ax: Any = None, *, scheduled: Any = None,
                       **kwargs: Any) -> ct.ControlPlot:
    """Fig. 3: load position ``x_p`` with the reference (dotted) of eq. (29).

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import crane_control as cc
    >>> scenario = cc.paper_scenario()
    >>> conventional, proposed = cc.simulate(scenario, "conventional"), cc.simulate(scenario, "proposed")
    >>> cplt = cc.plot_load_position(conventional, proposed, responses={"lqr": cc.simulate(scenario, "lqr")})
    >>> type(cplt).__name__, cplt.axes.shape
    ('ControlPlot', (1, 1))
    >>> [line.get_label() for line in cplt.lines[0, 0]]
    ['reference', 'conventional', 'proposed', 'lqr']
    >>> plt.close(cplt.figure)
    """
    return _plot_paper_figure("load_position", conventional, proposed, scheduled, ax, kwargs)


@_plot_parameters(extra="\n    degrees : bool\n        Plot in degrees instead of radians.")
def plot_swing_angle(conventional: Any = None, proposed: Any = None, ax: Any = None, degrees: bool = False, *,
                     scheduled: Any = None, **kwargs: Any) -> ct.ControlPlot:
    """Fig. 4: swing angle ``gamma`` (dashed conventional, solid proposed, dash-dotted scheduled).

    Examples
    --------
    Into axes of one's own, e.g. one panel of a figure:

    >>> import matplotlib.pyplot as plt
    >>> import crane_control as cc
    >>> fig, (top, bottom) = plt.subplots(2, 1)
    >>> cplt = cc.plot_swing_angle(proposed=cc.simulate(cc.paper_scenario()), ax=bottom, degrees=True)
    >>> cplt.axes[0, 0] is bottom, cplt.figure is fig
    (True, True)
    >>> plt.close(fig)
    """
    return _plot_paper_figure("swing_angle", conventional, proposed, scheduled, ax, kwargs, degrees=degrees)
