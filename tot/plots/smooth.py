"""Plots of smooth (rate-bounded) results (matplotlib Figures without pyplot, as tot.plots.solve):
tensions against the bang-bang ones, both curves in the phase plane with the MVC, tension rates
with their bound, and the trade-off curve. Legends sit outside the axes."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..result import Result
from .figure import finish as _finish, new_figure


def tensions(smooth: Result, bang: Result | None, tendon_names, t_bounds, path: Path, title: str = ""):
    """Smooth tensions (solid) against the bang-bang ones (thin dashed) over time."""
    fig, ax = new_figure(figsize=(7.5, 4.4))
    lo, hi = t_bounds
    for j, name in enumerate(tendon_names):
        ax.plot(smooth.time, smooth.tensions[:, j], lw=1.5, color=f"C{j}", label=f"{name} smooth")
        if bang is not None and bang.tensions.size:
            ax.plot(bang.time, bang.tensions[:, j], lw=0.8, ls="--", color=f"C{j}", alpha=0.7)
    ax.axhline(float(np.min(lo)), color="k", lw=0.8, ls=":")
    ax.axhline(float(np.max(hi)), color="k", lw=0.8, ls=":")
    if bang is not None:
        ax.plot([], [], "k--", lw=0.8, label=f"bang-bang ({bang.solver}),\nT = {bang.duration:.4g} s")
    ax.plot([], [], "k:", lw=0.8, label="tension box")
    return _finish(fig, ax, path, r"time $t$ [s]", r"tension $t_j$ [N]",
                   title or f"tendon forces: smooth T = {smooth.duration:.4g} s")


def phase_plane(smooth: Result, bang: Result | None, path: Path, title: str = ""):
    """sdot(s) of both trajectories and the MVC. The axis ends at 1.5 x the largest sdot; where
    the MVC runs above it, it is drawn hatched at the top edge (not as a false plateau) and the
    legend gives its true maximum."""
    fig, ax = new_figure(figsize=(7.5, 4.2))
    top = 1.5 * max(float(np.max(smooth.sdot)), float(np.max(bang.sdot)) if bang is not None else 0.0, 1e-9)
    mvc_src = bang if (bang is not None and bang.mvc.size) else (smooth if smooth.mvc.size else None)
    if mvc_src is not None:
        mvc = np.where(np.isfinite(mvc_src.mvc), mvc_src.mvc, np.inf)
        over = mvc > top
        ax.plot(mvc_src.s, np.where(over, np.nan, mvc), color="0.6", lw=2.5, label=r"MVC $\dot s_{\max}(s)$", zorder=1)
        if np.any(over):
            finite = mvc[over & np.isfinite(mvc)]
            peak = f"{np.max(finite):.3g} 1/s" if finite.size else "unbounded"
            ax.fill_between(mvc_src.s, top * 0.97, top * 1.02, where=over, facecolor="0.85", edgecolor="0.45",
                            hatch="///", lw=0.5, zorder=1, label=f"MVC above the axis\n(max {peak})")
    if bang is not None:
        ax.plot(bang.s, bang.sdot, "--", lw=1.2, label=f"bang-bang ({bang.solver}):\nT = {bang.duration:.5g} s")
    ax.plot(smooth.s, smooth.sdot, "-", lw=1.6, label=f"{smooth.solver}:\nT = {smooth.duration:.5g} s")
    ax.set_ylim(0, 1.02 * top)
    ax.set_xlim(0, 1)
    return _finish(fig, ax, path, r"path parameter $s$", r"path speed $\dot s$ [1/s]", title or "phase plane")


def rates(smooth: Result, tendon_names, rate_bound, path: Path, title: str = ""):
    """Tension rates tdot_j(t) with the bounds +-R_j."""
    fig, ax = new_figure(figsize=(7.5, 4.2))
    tr = smooth.extra.get("tension_rates")
    for j, name in enumerate(tendon_names):
        ax.plot(smooth.time, tr[:, j], lw=1.3, color=f"C{j}", label=name)
    if rate_bound is not None:
        R = np.broadcast_to(np.asarray(rate_bound, float), (len(tendon_names),))
        for val in (float(np.max(R)), -float(np.max(R))):
            ax.axhline(val, color="k", lw=0.9, ls="--")
        ax.plot([], [], "k--", lw=0.9, label=f"bound $\\pm R$,\nR = {float(np.max(R)):.4g} N/s")
    return _finish(fig, ax, path, r"time $t$ [s]", r"tension rate $\dot t_j$ [N/s]", title or "tension rates")


def tradeoff(rates_: np.ndarray, durations: np.ndarray, bang_duration: float, path: Path, title: str = ""):
    """Minimum time against the rate bound (log axis), with the bang-bang limit."""
    fig, ax = new_figure(figsize=(6.5, 4.0))
    ok = np.isfinite(durations)
    ax.semilogx(rates_[ok], durations[ok], "o-", lw=1.5, label="smooth minimum time")
    if np.isfinite(bang_duration):
        ax.axhline(bang_duration, color="C3", lw=1.0, ls="--", label=f"bang-bang T = {bang_duration:.4g} s")
    return _finish(fig, ax, path, r"tension-rate bound $R$ [N/s]", r"minimum time $T$ [s]", title or "trade-off")
