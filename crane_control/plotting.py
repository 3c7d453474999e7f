"""The paper's figures (Figs. 2-4) from closed-loop responses.

Each function returns a ``control.ControlPlot`` (``.lines``, ``.axes``,
``.figure``, ``.legend``), like python-control's own plotting functions.
Line styles follow the paper: dotted reference, dashed conventional, solid
proposed.
"""

from __future__ import annotations

import control as ct
import matplotlib.pyplot as plt
import numpy as np

__all__ = ["plot_rope_length", "plot_load_position", "plot_swing_angle", "STYLES"]

STYLES = {
    "reference": {"linestyle": ":", "color": "k", "label": "reference"},
    "conventional": {"linestyle": "--", "color": "tab:blue", "label": "conventional"},
    "proposed": {"linestyle": "-", "color": "tab:red", "label": "proposed"},
}


def _signal(resp, name: str) -> np.ndarray:
    labels = list(resp.output_labels)
    if name not in labels:
        raise KeyError(f"the response has no output {name!r}; it has {labels}")
    return np.asarray(resp.outputs[labels.index(name)])


def _plot(responses: dict, signal: str, ylabel: str, title: str, reference: str | None = None, ax=None,
          scale: float = 1.0) -> ct.ControlPlot:
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
    else:
        fig = ax.figure
    lines = []
    if reference is not None:
        first = next(iter(responses.values()))
        lines += ax.plot(first.time, _signal(first, reference) * scale, **STYLES["reference"])
    for method, resp in responses.items():
        if resp is None:
            continue
        style = STYLES.get(method, {"label": method})
        lines += ax.plot(resp.time, _signal(resp, signal) * scale, **style)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    legend = ax.legend(loc="best")
    fig.tight_layout()
    return ct.ControlPlot(np.array([lines], dtype=object), axes=np.array([[ax]]), figure=fig, legend=legend)


def plot_rope_length(conventional=None, proposed=None, ax=None) -> ct.ControlPlot:
    """Fig. 2: rope length ``l`` (dashed conventional, solid proposed)."""
    return _plot({"conventional": conventional, "proposed": proposed}, "l", "rope length l [m]",
                 "Fig. 2  Rope length", ax=ax)


def plot_load_position(conventional=None, proposed=None, ax=None) -> ct.ControlPlot:
    """Fig. 3: load position ``x_p`` with the reference (dotted) of eq. (29)."""
    return _plot({"conventional": conventional, "proposed": proposed}, "x_p", "load position x_p [m]",
                 "Fig. 3  Load position", reference="r", ax=ax)


def plot_swing_angle(conventional=None, proposed=None, ax=None, degrees: bool = False) -> ct.ControlPlot:
    """Fig. 4: swing angle ``gamma`` (dashed conventional, solid proposed)."""
    return _plot({"conventional": conventional, "proposed": proposed}, "gamma",
                 "swing angle γ [deg]" if degrees else "swing angle γ [rad]", "Fig. 4  Swing angle",
                 ax=ax, scale=180 / np.pi if degrees else 1.0)
