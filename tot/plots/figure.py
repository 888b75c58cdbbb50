"""What every plot shares: a Figure made without pyplot (so importing or calling tot.plots never
changes the matplotlib backend and nothing accumulates in pyplot's figure list), saved at 150
dpi (PNG, or SVG / PDF by the suffix), the legend outside the axes."""
from __future__ import annotations

from pathlib import Path

DPI = 150


def new_figure(nrows: int = 1, ncols: int = 1, figsize=(7.5, 4.2), **kw):
    """A Figure with a grid of axes (constrained layout), created without pyplot."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, **kw)
    return fig, axes


def save(fig, path: str | Path | None) -> None:
    """Save at 150 dpi; the format follows the suffix (png, svg, pdf)."""
    if path is not None:
        fig.savefig(path, dpi=DPI)


def legend_outside(ax, **kw) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  fontsize=8, frameon=False, **kw)
