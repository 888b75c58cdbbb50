"""What every plot shares: a Figure made without pyplot (so importing or calling tot.plots never
changes the matplotlib backend and nothing accumulates in pyplot's figure list), saved at 150
dpi (PNG, or SVG / PDF by the suffix), the legend outside the axes, tick labels without offset
notation (a constant S = 90 % reads 90, not ``1e-6+9e1``), percent-saturation axes from 0 to
100 % with the margin delta marked, log axes bounded below by a stated floor."""
from __future__ import annotations

from pathlib import Path

import numpy as np

DPI = 150


def new_figure(nrows: int = 1, ncols: int = 1, figsize=(7.5, 4.2), **kw):
    """A Figure with a grid of axes (constrained layout), created without pyplot."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, **kw)
    return fig, axes


def no_offset(fig) -> None:
    """Every linear axis of ``fig`` with plain tick labels: no additive offset (``1e-6+9e1``) and
    no multiplier above the axis (``1e-5``): ticks of very small or large values are written
    each in full (``2e-06``)."""
    from matplotlib.ticker import FuncFormatter, ScalarFormatter

    for ax in fig.axes:
        for axis in (getattr(ax, n, None) for n in ("xaxis", "yaxis", "zaxis")):
            if axis is None or not isinstance(axis.get_major_formatter(), ScalarFormatter):
                continue
            axis.get_major_formatter().set_useOffset(False)
            lo, hi = sorted(abs(v) for v in axis.get_view_interval())
            if 0 < hi < 1e-3 or hi >= 1e5:
                axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))


def save(fig, path: str | Path | None) -> None:
    """Plain tick labels (no_offset), then save at 150 dpi when ``path`` is given; the format
    follows the suffix (png, svg, pdf). Every plot calls it, with or without a path."""
    no_offset(fig)
    if path is not None:
        fig.savefig(path, dpi=DPI)


def legend_outside(ax, **kw) -> None:
    """The legend to the right of the axes (never over the data); nothing when there are no labels."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  fontsize=8, frameon=False, **kw)


def percent_axis(ax, peak: float = 1.0, margin: float | None = None, fraction: bool = False) -> None:
    """A saturation axis (eq. 3) from 0 to 100 % (further when the data ``peak``, a fraction,
    goes above), with the margin delta of Theorem 1 drawn dashed and labelled. ``fraction``:
    the data are plotted as fractions (0..1), the tick labels still read in percent."""
    from matplotlib.ticker import FuncFormatter

    k = 1.0 if fraction else 100.0
    top = max(1.0, float(peak) if np.isfinite(peak) else 1.0)
    ax.set_ylim(0.0, k * top * 1.04)
    if fraction:
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{100 * v:.0f}"))
    if margin is not None:
        ax.axhline(k * margin, color="0.35", lw=0.9, ls="--", zorder=1.5,  # under S where S = delta
                   label=rf"margin $\delta$ = {100 * margin:.0f} %")


def log_floor(ax, values, floor: float, axis: str = "y") -> float:
    """Bound a log axis below at ``floor`` (a stated, meaningful resolution such as the
    integrator's tolerance), above at the data's maximum; returns the floor used."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    hi = max(float(np.max(v)) if v.size else floor * 10, floor * 10)
    (ax.set_ylim if axis == "y" else ax.set_xlim)(floor, hi * 2.0)
    return floor


def finish(fig, ax, path, xlabel: str, ylabel: str, title: str):
    """Labels, grid, the legend outside the data, saved to ``path`` (when given); the Figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    legend_outside(ax)
    save(fig, path)
    return fig
