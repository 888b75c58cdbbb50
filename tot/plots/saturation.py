"""Percent-saturation plots (paper Fig. 3). Like tot.plotting: matplotlib Figures without pyplot
(the backend is never changed), ``ax=`` accepted, the Figure returned, saved at 150 dpi (or
SVG / PDF by the file suffix) when a path is given."""
from __future__ import annotations

import numpy as np

from .figure import new_figure, save

LEVELS = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
LABELLED = [0.2, 0.4, 0.6, 0.8]  # labelled on the curves; 100 % is the thick black boundary


def _panel(ax, x, y, S, title, xlabel, ylabel, log_y: bool = False):
    """Level curves of S (fraction) with the saturated region S > 1 (or no solution) shaded."""
    Sf = np.where(np.isfinite(S), S, 10.0)
    ax.contourf(x, y, (Sf > 1).astype(float), levels=[0.5, 1.5], colors=["0.85"])
    cs = ax.contour(x, y, Sf, levels=LEVELS, cmap="viridis", vmin=0, vmax=1, linewidths=1.0)
    lab = [lv for lv in LABELLED if lv in cs.levels]
    if lab:
        ax.clabel(cs, levels=lab, fmt=lambda v: f"{100 * v:.0f}%", fontsize=8, inline_spacing=2)
    ax.contour(x, y, Sf, levels=[1.0], colors="k", linewidths=1.8)
    if log_y:
        ax.set_yscale("log")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    return cs


def _colorbar(fig, cs, axes):
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import BoundaryNorm

    norm = BoundaryNorm([0.0] + LEVELS, 256)
    sm = ScalarMappable(norm=norm, cmap=cs.cmap)
    cb = fig.colorbar(sm, ax=axes, ticks=LEVELS[1::2], shrink=0.9)
    cb.ax.set_yticklabels([f"{100 * v:.0f}" for v in LEVELS[1::2]])
    cb.set_label(r"saturation $S$ [%] (black: 100 %, grey: $S > 100$ %)")


TAU_LABEL = r"load $\tau / f_y$"
THETA_LABEL = r"configuration $\theta$ [deg]"


def one_dof(tau, theta_deg, S_inf, S_2, png=None, name="", ax=None):
    """Two panels over (tau/f_y, theta): S(eta_inf) and S(eta_2). Arrays S are (theta, tau).
    ``ax``: a pair of axes."""
    fig, axes = new_figure(1, 2, figsize=(10, 4.2), sharey=True) if ax is None else (ax[0].figure, ax)
    cs = _panel(axes[0], tau, theta_deg, S_inf, rf"{name}: $p = \infty$ (min-max $\eta_\infty$)", TAU_LABEL, THETA_LABEL)
    _panel(axes[1], tau, theta_deg, S_2, rf"{name}: $p = 2$ (least squares $\eta_2$)", TAU_LABEL, "")
    _colorbar(fig, cs, axes)
    fig.suptitle(r"Percent saturation $S(\eta_p^*)$", fontsize=10)
    save(fig, png)
    return fig


def fig3(panels, png=None, ax=None):
    """The three panels of Fig. 3: panels = [(tau, theta_deg, S, title)] * 3."""
    fig, axes = (new_figure(1, len(panels), figsize=(4.6 * len(panels) + 1, 4.2), sharey=True)
                 if ax is None else (ax[0].figure, ax))
    cs = None
    for k, (a, (tau, th, S, title)) in enumerate(zip(axes, panels)):
        title = title.replace("p = inf", r"$p = \infty$").replace("p = 2", r"$p = 2$")
        cs = _panel(a, tau, th, S, f"({'abc'[k]}) {title}", TAU_LABEL, THETA_LABEL if k == 0 else "")
    _colorbar(fig, cs, axes)
    fig.suptitle(r"Fig. 3: level curves of percent saturation $S(\eta_p^*)$", fontsize=11)
    save(fig, png)
    return fig


def path_map(s, b, S_inf, S_2, png=None, name="", ax=None, log_b: bool | None = None):
    """S over (s, b = sdot^2) along the path at zero path acceleration; arrays (b, s).
    ``log_b`` (default: when the grid of b is geometric) draws b on a log axis."""
    b = np.asarray(b)
    if log_b is None:
        log_b = bool(b[0] > 0 and b.size > 2 and np.allclose(np.diff(np.log(b)), np.log(b[1] / b[0])))
    fig, axes = new_figure(1, 2, figsize=(10, 4.2), sharey=True) if ax is None else (ax[0].figure, ax)
    ylab = r"load scale $b = \dot s^2$ [1/s$^2$]" + (" (log)" if log_b else "")
    cs = _panel(axes[0], s, b, S_inf, rf"{name}: $p = \infty$", r"path parameter $s$", ylab, log_b)
    _panel(axes[1], s, b, S_2, rf"{name}: $p = 2$", r"path parameter $s$", "", log_b)
    _colorbar(fig, cs, axes)
    fig.suptitle(r"Saturation along the path at $\ddot s = 0$: $\tau = c_s(s)\,b + g_s(s)$", fontsize=10)
    save(fig, png)
    return fig


def directions(scale, curves, png=None, name="", ax=None):
    """S versus load scale for each load direction: curves = {label: (S_inf, S_2)}."""
    fig, ax = new_figure(figsize=(8, 4.2)) if ax is None else (ax.figure, ax)
    for label, (si, s2) in curves.items():
        line, = ax.plot(scale, si, label=f"{label}")
        ax.plot(scale, s2, "--", color=line.get_color(), lw=0.8)
    ax.plot([], [], "k-", label=r"solid: $p = \infty$")
    ax.plot([], [], "k--", lw=0.8, label=r"dashed: $p = 2$")
    ax.axhline(1.0, color="k", lw=1.5)
    ax.set_ylim(0, 2)
    ax.set_xlabel(r"load $|\tau|$ [N m or N]")
    ax.set_ylabel(r"saturation $S$ (1 = slack or yield)")
    ax.set_title(f"{name}: saturation at $q_0$ versus load", fontsize=10)
    ax.legend(fontsize=7, ncol=2 if len(curves) > 12 else 1, loc="upper left", bbox_to_anchor=(1.01, 1),
              frameon=False)
    save(fig, png)
    return fig
