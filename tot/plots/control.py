"""Plots of closed-loop simulations (tot.control), in the style of tot.plotting: every function
draws into ``ax=`` when given (else a new Figure, no pyplot, the backend untouched), returns the
Figure and saves it when ``path`` is given (PNG at 150 dpi, or SVG / PDF by the suffix).
Log axes end below at a stated floor, DECADES below the largest value plotted (so a zero at
t = 0 does not stretch the axis to 1e-300); saturation reads in percent, 0 to 100 %."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .figure import legend_outside, log_floor, new_figure, percent_axis, save

DECADES = 6  # log axes span at most this many decades below their largest value
_DASHES = ["-", "--", ":", "-."]  # runs that coincide (nominal and robust at k_d = 0) stay visible


def _label(sim) -> str:
    kd = f", |k_d| = {sim.stats['kd']:.3g}" if sim.controller == "robust" else ""
    lag = f", T_a = {sim.config['T_a'] * 1e3:.3g} ms" if sim.config.get("T_a") else ""
    return f"{sim.controller}{kd} ({sim.allocator}, {sim.reference}{lag})"


def _finish(fig, ax, path, xlabel: str, ylabel: str, title: str):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    if handles and max(len(lb) for lb in labels) > 28:  # long run labels: below the axes, full width
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(0.0, -0.16), borderaxespad=0.0,
                  fontsize=8, frameon=False)
    else:
        legend_outside(ax)
    save(fig, path)
    return fig


def _floor(ax, values) -> float:
    """Bound a log y axis DECADES below the largest finite positive value; returns the floor."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    peak = float(np.max(v)) if v.size else 1.0
    return log_floor(ax, v, peak * 10.0 ** -DECADES)


def tracking_error(sim, coords, path: str | Path | None = None, title: str = "", ax=None):
    """z_i(t) = q_i - q_d,i for every coordinate, and the boundary-layer bound if there is one."""
    fig, ax = new_figure() if ax is None else (ax.figure, ax)
    for i, name in enumerate(coords):
        ax.plot(sim.time, sim.z[:, i], lw=1.2, label=name)
    b = sim.stats.get("error_bound")
    if b is not None and np.isfinite(b) and b < 10 * max(np.max(np.abs(sim.z)), 1e-12):
        for sgn in (1, -1):
            ax.axhline(sgn * b, color="0.4", ls="--", lw=0.8, label="boundary-layer bound" if sgn > 0 else None)
    return _finish(fig, ax, path, r"time $t$ [s]", r"$z = q - q_d$ [rad or m]", title or f"tracking error: {_label(sim)}")


def lyapunov(sim, path: str | Path | None = None, title: str = "", ax=None):
    """V1 = 1/2 r^T M r (log axis, floor DECADES below its maximum); samples with r outside the
    boundary layer marked."""
    fig, ax = new_figure() if ax is None else (ax.figure, ax)
    floor = float(np.nanmax(sim.V1)) * 10.0 ** -DECADES if np.any(sim.V1 > 0) else 1e-12
    V = np.maximum(sim.V1, floor)
    ax.semilogy(sim.time, V, lw=1.2, label=r"$V_1$")
    rho = sim.stats.get("boundary_layer") or 0.0
    out = np.linalg.norm(sim.r, axis=1) > rho
    if rho > 0 and np.any(out):
        ax.semilogy(sim.time[out], V[out], ".", ms=2, color="C3", label="r outside the\nboundary layer")
    floor = _floor(ax, sim.V1)
    return _finish(fig, ax, path, r"time $t$ [s]", rf"$V_1 = \frac{{1}}{{2}} r^T M r$ [J] (floor {floor:.1e})",
                   title or f"Lyapunov function: {_label(sim)}")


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
    return _finish(fig, ax, path, r"time $t$ [s]", r"tension $t_j$ [N]", title or f"tendon forces: {_label(sim)}")


def saturation(sims, path: str | Path | None = None, title: str = "", ax=None):
    """S(t_hat) in percent over time (100 % = a tendon at slack or yield, drawn solid); clipped
    steps marked x; the axis runs from 0 to 100 % (further if S goes above)."""
    fig, ax = new_figure() if ax is None else (ax.figure, ax)
    peak = 1.0
    for k, sim in enumerate(sims):
        S = 100.0 * np.asarray(sim.S, dtype=float)
        ax.plot(sim.time, S, lw=1.1 + 0.5 * (k == 0), ls=_DASHES[k % 4], color=f"C{k}", label=_label(sim))
        if np.any(sim.clipped):
            ax.plot(sim.time[sim.clipped], S[sim.clipped], "x", ms=3, color=f"C{k}")
        peak = max(peak, float(np.nanmax(sim.S)) if len(sim.S) else 1.0)
    ax.axhline(100.0, color="k", lw=0.8)
    percent_axis(ax, peak)
    return _finish(fig, ax, path, r"time $t$ [s]", r"saturation $S = \|D(\hat t - t_d)\|_\infty$ [%] (x: clipped)",
                   title or "percent saturation")


def comparison(sims, path: str | Path | None = None, title: str = "", ax=None):
    """max_i |z_i(t)| of several runs (log scale, floor DECADES below the largest error; runs
    that coincide are told apart by their dash)."""
    fig, ax = new_figure(figsize=(8.5, 4.2)) if ax is None else (ax.figure, ax)
    err = [np.max(np.abs(sim.z), axis=1) for sim in sims]
    peak = max([float(np.max(e)) for e in err if e.size] + [1e-300])
    floor = peak * 10.0 ** -DECADES
    for k, (sim, e) in enumerate(zip(sims, err)):
        ax.semilogy(sim.time, np.maximum(e, floor), lw=1.2 + 0.5 * (k == 0), ls=_DASHES[k % 4], color=f"C{k}",
                    label=f"{_label(sim)}: max {sim.stats['max_tracking_error']:.3g}")
    log_floor(ax, [peak], floor)
    return _finish(fig, ax, path, r"time $t$ [s]", rf"$\max_i |z_i|$ [rad or m] (floor {floor:.1e})",
                   title or "tracking error")


def all_plots(sim, model, out, prefix: str = "", fmt: str = "png") -> list[Path]:
    """The four plots of one run into directory ``out``; returns their paths."""
    out = Path(out)
    paths = [out / f"{prefix}{name}.{fmt}" for name in ("tracking_error", "lyapunov", "tensions", "saturation")]
    tracking_error(sim, model.coords, paths[0])
    lyapunov(sim, paths[1])
    tensions(sim, model.tendon_names, paths[2])
    saturation([sim], paths[3])
    return paths
