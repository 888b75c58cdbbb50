"""Plots of closed-loop simulations (tot.control), in the style of tot.plotting: every function
draws into ``ax=`` when given (else a new Figure, no pyplot, the backend untouched), returns the
Figure and saves it when ``path`` is given (PNG at 150 dpi, or SVG / PDF by the suffix)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .figure import legend_outside, new_figure, save


def _label(sim) -> str:
    kd = f", |k_d| = {sim.stats['kd']:.3g}" if sim.controller == "robust" else ""
    lag = f", T_a = {sim.config['T_a'] * 1e3:.3g} ms" if sim.config.get("T_a") else ""
    return f"{sim.controller}{kd} ({sim.allocator}, {sim.reference}{lag})"


def _finish(fig, ax, path, xlabel: str, ylabel: str, title: str):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    legend_outside(ax)
    save(fig, path)
    return fig


def tracking_error(sim, coords, path: str | Path | None = None, title: str = "", ax=None):
    """z_i(t) = q_i - q_d,i for every coordinate, and the boundary-layer bound if there is one."""
    fig, ax = new_figure() if ax is None else (ax.figure, ax)
    for i, name in enumerate(coords):
        ax.plot(sim.time, sim.z[:, i], lw=1.2, label=name)
    b = sim.stats.get("error_bound")
    if b is not None and np.isfinite(b) and b < 10 * max(np.max(np.abs(sim.z)), 1e-12):
        for sgn in (1, -1):
            ax.axhline(sgn * b, color="0.4", ls="--", lw=0.8, label="boundary-layer bound" if sgn > 0 else None)
    return _finish(fig, ax, path, "t [s]", "z = q - q_d [rad or m]", title or f"tracking error: {_label(sim)}")


def lyapunov(sim, path: str | Path | None = None, title: str = "", ax=None):
    """V1 = 1/2 r^T M r; samples with r outside the boundary layer marked."""
    fig, ax = new_figure() if ax is None else (ax.figure, ax)
    V = np.maximum(sim.V1, 1e-300)
    ax.semilogy(sim.time, V, lw=1.2, label="V1")
    rho = sim.stats.get("boundary_layer") or 0.0
    out = np.linalg.norm(sim.r, axis=1) > rho
    if rho > 0 and np.any(out):
        ax.semilogy(sim.time[out], V[out], ".", ms=2, color="C3", label="r outside the boundary layer")
    return _finish(fig, ax, path, "t [s]", "V1 [J]", title or f"Lyapunov function: {_label(sim)}")


def tensions(sim, names, path: str | Path | None = None, title: str = "", ax=None):
    """Commanded (solid), acting (dashed) and planned (dotted) tensions with the bounds."""
    fig, ax = new_figure(figsize=(8, 4.5)) if ax is None else (ax.figure, ax)
    for j, name in enumerate(names):
        c = f"C{j % 10}"
        ax.plot(sim.time, sim.t_cmd[:, j], color=c, lw=1.1, label=f"{name}")
        ax.plot(sim.time, sim.t_applied[:, j], color=c, lw=0.9, ls="--")
        ax.plot(sim.time, sim.t_plan[:, j], color=c, lw=0.9, ls=":")
    for b in (np.min(sim.t_min), np.max(sim.t_max)):
        ax.axhline(b, color="k", lw=0.8)
    ax.text(0.01, 0.01, "solid: commanded, dashed: acting, dotted: planned", transform=ax.transAxes, fontsize=7)
    return _finish(fig, ax, path, "t [s]", "tension [N]", title or f"tendon forces: {_label(sim)}")


def saturation(sims, path: str | Path | None = None, title: str = "", ax=None):
    """S(t_hat) over time (1 = a tendon at slack or yield); clipped steps marked x."""
    fig, ax = new_figure() if ax is None else (ax.figure, ax)
    for k, sim in enumerate(sims):
        ax.plot(sim.time, sim.S, lw=1.1, color=f"C{k}", label=_label(sim))
        if np.any(sim.clipped):
            ax.plot(sim.time[sim.clipped], sim.S[sim.clipped], "x", ms=3, color=f"C{k}")
    ax.axhline(1.0, color="k", lw=0.8)
    return _finish(fig, ax, path, "t [s]", "S = ||D (t - t_d)||_inf (x: clipped)", title or "percent saturation")


def comparison(sims, path: str | Path | None = None, title: str = "", ax=None):
    """max_i |z_i(t)| of several runs (log scale)."""
    fig, ax = new_figure(figsize=(8.5, 4.2)) if ax is None else (ax.figure, ax)
    for k, sim in enumerate(sims):
        ax.semilogy(sim.time, np.maximum(np.max(np.abs(sim.z), axis=1), 1e-12), lw=1.2, color=f"C{k}",
                    label=f"{_label(sim)}: max {sim.stats['max_tracking_error']:.3g}")
    return _finish(fig, ax, path, "t [s]", "max_i |z_i| [rad or m]", title or "tracking error")


def all_plots(sim, model, out, prefix: str = "", fmt: str = "png") -> list[Path]:
    """The four plots of one run into directory ``out``; returns their paths."""
    out = Path(out)
    paths = [out / f"{prefix}{name}.{fmt}" for name in ("tracking_error", "lyapunov", "tensions", "saturation")]
    tracking_error(sim, model.coords, paths[0])
    lyapunov(sim, paths[1])
    tensions(sim, model.tendon_names, paths[2])
    saturation([sim], paths[3])
    return paths
