"""Plots of results (the only matplotlib import of the solver side; Agg backend, files only)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .result import Result, Status  # noqa: E402

_STYLES = {"integrator": "-", "collocation": "--", "toppra": ":"}


def _finish(fig, ax, path: Path, xlabel: str, ylabel: str, title: str) -> Path:
    """Labels, grid, legend, save, close: the common end of every plot here."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def phase_plane(results: list[Result], path: Path, title: str = "") -> Path:
    """Fig. 7b analogue: sdot(s), the MVC and the switch points."""
    fig, ax = plt.subplots(figsize=(7, 4.2))
    mvc_drawn = False
    for r in results:
        if r.status != Status.OPTIMAL:
            continue
        if not mvc_drawn and r.mvc.size:
            ax.plot(r.s, np.minimum(r.mvc, 5 * max(np.max(r.sdot), 1e-9)), color="0.6", lw=2.5,
                    label="MVC", zorder=1)
            mvc_drawn = True
        ax.plot(r.s, r.sdot, _STYLES.get(r.solver, "-"), lw=1.5,
                label=f"{r.solver} ({r.allocation}): T = {r.duration:.5g} s")
        for sp in r.switch_points:
            ax.plot(sp.s, sp.sdot, "o", ms=6, mfc="none", mec="C3")
            ax.annotate(sp.kind, (sp.s, sp.sdot), textcoords="offset points", xytext=(4, 6), fontsize=7)
    ax.set_ylim(bottom=0)
    return _finish(fig, ax, path, "s", "sdot [1/s]", title or "phase plane")


def tensions(result: Result, tendon_names, t_bounds, path: Path, title: str = "") -> Path:
    """Fig. 7a analogue: tendon forces against time, and the percent saturation S(t)."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    lo, hi = t_bounds
    for j, name in enumerate(tendon_names):
        ax1.plot(result.time, result.tensions[:, j], lw=1.3, label=name)
    ax1.axhline(float(np.min(lo)), color="k", lw=0.8, ls="--")
    ax1.axhline(float(np.max(hi)), color="k", lw=0.8, ls="--")
    for sp in result.switch_points:
        ts = float(np.interp(sp.s, result.s, result.time))
        ax1.axvline(ts, color="C3", lw=0.8, ls=":")
        ax2.axvline(ts, color="C3", lw=0.8, ls=":")
    ax1.set_ylabel("tension t [N]")
    ax1.set_title(title or f"tendon forces ({result.solver}, {result.allocation})")
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=7, ncol=min(len(tendon_names), 6), loc="best")
    ax2.plot(result.time, 100 * result.saturation, color="C4")
    ax2.set_ylabel("saturation S [%]")
    ax2.set_xlabel("time [s]")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def saturation(results: list[Result], path: Path, title: str = "", margin: float = 1.0) -> Path:
    """Percent saturation S(t) = ||D (t - t_d)||_inf (eq. 3) of each solver's tensions; the
    dashed line is the margin delta of Theorem 1 (S <= delta)."""
    fig, ax = plt.subplots(figsize=(7, 3.4))
    for r in results:
        if r.status == Status.OPTIMAL and r.saturation.size:
            ax.plot(r.time, 100 * r.saturation, _STYLES.get(r.solver, "-"), lw=1.3, label=r.solver)
    ax.axhline(100.0 * margin, color="k", lw=0.8, ls="--", label=f"margin delta = {margin:g}")
    return _finish(fig, ax, path, "time [s]", "saturation S [%]", title or "percent saturation")
