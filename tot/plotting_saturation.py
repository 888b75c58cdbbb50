"""Percent-saturation plots (paper Fig. 3). The only module of the saturation command that
imports matplotlib, and only inside the functions (Agg backend)."""
from __future__ import annotations

import numpy as np

LEVELS = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _panel(ax, x, y, S, title, xlabel, ylabel):
    """Level curves of S (fraction) with the saturated region S > 1 (or no solution) shaded."""
    Sf = np.where(np.isfinite(S), S, 10.0)
    ax.contourf(x, y, (Sf > 1).astype(float), levels=[0.5, 1.5], colors=["0.85"])
    cs = ax.contour(x, y, Sf, levels=LEVELS, cmap="viridis", linewidths=1.0)
    ax.clabel(cs, fmt=lambda v: f"{100 * v:.0f}%", fontsize=7)
    ax.contour(x, y, Sf, levels=[1.0], colors="k", linewidths=1.8)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)


def one_dof(tau, theta_deg, S_inf, S_2, png, name):
    """Two panels over (tau/f_y, theta): S(eta_inf) and S(eta_2). Arrays S are (theta, tau)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True, constrained_layout=True)
    _panel(axes[0], tau, theta_deg, S_inf, f"{name}: p = inf (min-max)", "tau / f_y", "theta [deg]")
    _panel(axes[1], tau, theta_deg, S_2, f"{name}: p = 2 (least squares)", "tau / f_y", "")
    fig.suptitle("Percent saturation S(eta_p*)  (grey: S > 100 %, no admissible tensions)", fontsize=10)
    fig.savefig(png, dpi=130)
    plt.close(fig)


def fig3(panels, png):
    """The three panels of Fig. 3: panels = [(tau, theta_deg, S, title)] * 3."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 4.2), sharey=True,
                             constrained_layout=True)
    for k, (ax, (tau, th, S, title)) in enumerate(zip(axes, panels)):
        _panel(ax, tau, th, S, f"({'abc'[k]}) {title}", "tau / f_y", "theta [deg]" if k == 0 else "")
    fig.suptitle("Fig. 3: level curves of percent saturation S(eta_p*)", fontsize=11)
    fig.savefig(png, dpi=130)
    plt.close(fig)


def path_map(s, b, S_inf, S_2, png, name):
    """S over (s, b = sdot^2) along the path at zero path acceleration; arrays (b, s)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True, constrained_layout=True)
    _panel(axes[0], s, b, S_inf, f"{name}: p = inf", "s", "load scale b = sdot^2")
    _panel(axes[1], s, b, S_2, f"{name}: p = 2", "s", "")
    fig.suptitle("Saturation along the path, tau = c_s(s) b + g_s(s)", fontsize=10)
    fig.savefig(png, dpi=130)
    plt.close(fig)


def directions(scale, curves, png, name):
    """S versus load scale for each load direction: curves = {label: (S_inf, S_2)}."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    for k, (label, (si, s2)) in enumerate(curves.items()):
        line, = ax.plot(scale, si, label=f"{label} (inf)")
        ax.plot(scale, s2, "--", color=line.get_color(), lw=0.8)
    ax.axhline(1.0, color="k", lw=1.5)
    ax.set_ylim(0, 2)
    ax.set_xlabel("load |tau| [N m or N]")
    ax.set_ylabel("S (1 = slack or yield)")
    ax.set_title(f"{name}: saturation at q0 versus load (solid p = inf, dashed p = 2)", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    fig.savefig(png, dpi=130)
    plt.close(fig)
