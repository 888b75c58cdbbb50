"""Plots of results: the Fig. 7 analogues (phase plane, tendon forces, percent saturation).

Every function draws into ``ax=`` when given (else a new ``matplotlib.figure.Figure``, no
pyplot, so importing or calling this module never changes the matplotlib backend and nothing
accumulates in pyplot's figure list), returns the Figure, and saves it when ``path`` is given
(PNG at 150 dpi, or SVG / PDF by the suffix). In a notebook the returned Figure displays inline.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..result import Result, Status
from .figure import finish as _finish, legend_outside, new_figure, percent_axis, save

_STYLES = {"integrator": "-", "reachability": (0, (5, 2)), "collocation": "--", "toppra": ":"}
_KIND_MARKERS = {"tangent": "o", "discontinuity": "s", "singular": "D", "acc-dec": "^"}
MVC_CAP = 3.0  # the phase plane shows sdot up to MVC_CAP x the largest sdot of the solutions


def _plotted(r: Result) -> bool:
    """Optimal results, and those whose profile the solver returned but whose certificate then
    failed (an external reference such as toppra, checked between its grid points): drawn and
    labelled uncertified."""
    return (r.status == Status.OPTIMAL or bool(r.extra.get("certificate_failed"))) and r.sdot.size > 0


def _name(r: Result) -> str:
    return r.solver + ("" if r.status == Status.OPTIMAL else " (uncertified)")


def _switch_times(result: Result) -> np.ndarray:
    return np.array([float(np.interp(sp.s, result.s, result.time)) for sp in result.switch_points])


def phase_plane(results: list[Result], path: str | Path | None = None, title: str = "", ax=None):
    """Fig. 7b analogue: sdot(s) of every optimal result (and of an uncertified external one,
    labelled so), the maximum-velocity curve (MVC) and the switch points (marker by kind). The sdot axis ends at MVC_CAP x the largest sdot of the
    solutions; where the MVC runs above that it is drawn at the top edge, hatched, and the
    legend gives its true maximum."""
    fig, ax = new_figure() if ax is None else (ax.figure, ax)
    ok = [r for r in results if _plotted(r)]
    top = MVC_CAP * max([float(np.max(r.sdot)) for r in ok] + [1e-9])
    ref = next((r for r in ok if r.mvc.size), None)
    if ref is not None:
        mvc = np.where(np.isfinite(ref.mvc), ref.mvc, np.inf)
        ax.plot(ref.s, np.minimum(mvc, top), color="0.55", lw=2.2, zorder=1,
                label=r"MVC $\dot s_{\max}(s)$")
        over = mvc > top
        if np.any(over):
            finite = mvc[over & np.isfinite(mvc)]
            peak = f"{np.max(finite):.3g} 1/s" if finite.size else "unbounded"
            ax.fill_between(ref.s, top * 0.94, top * 1.02, where=over, facecolor="0.85", edgecolor="0.45",
                            hatch="///", lw=0.5, zorder=1, label=f"MVC above the axis (max {peak})")
    seen = set()
    for r in ok:
        ax.plot(r.s, r.sdot, ls=_STYLES.get(r.solver, "-"), lw=1.5,
                label=f"{_name(r)} ({r.allocation}): $T$ = {r.duration:.5g} s")
        for sp in r.switch_points:
            lab = None if sp.kind in seen else f"switch point: {sp.kind}"
            seen.add(sp.kind)
            ax.plot(sp.s, sp.sdot, _KIND_MARKERS.get(sp.kind, "o"), ms=6, mfc="none", mec="C3", label=lab)
    ax.set_ylim(0, top * 1.02)
    ax.set_xlim(0, 1)
    return _finish(fig, ax, path, r"path parameter $s$", r"path speed $\dot s$ [1/s]", title or "phase plane")


def tendon_groups(names) -> dict[str, list[int]]:
    """Tendons grouped by name without the trailing digit (Plant 2: v1, tt, uu, v2, s0, s1, dB);
    one group per tendon when there are at most 8."""
    names = list(names)
    if len(names) <= 8:
        return {n: [j] for j, n in enumerate(names)}
    groups: dict[str, list[int]] = {}
    for j, n in enumerate(names):
        key = n[:-1] if len(n) > 1 and n[-1].isdigit() else n
        groups.setdefault(key, []).append(j)
    return groups


def switch_nodes(result: Result) -> np.ndarray:
    """Indices of the nodes where the path acceleration switches: nearest nodes to the
    reported switch points, and nodes where a changes sign or jumps by more than 20 % of max |a|
    (the grid solvers report no switch points)."""
    a = np.asarray(result.sddot, dtype=float)
    idx = {int(np.argmin(np.abs(result.s - sp.s))) for sp in result.switch_points}
    if a.size > 1:
        jump = np.abs(np.diff(a)) > 0.2 * max(float(np.max(np.abs(a))), 1e-300)
        flip = np.sign(a[1:]) * np.sign(a[:-1]) < 0
        idx |= set((np.flatnonzero(jump | flip) + 1).tolist())
    return np.array(sorted(i for i in idx if 0 < i < len(result.s) - 1), dtype=int)


def _dense(result: Result, problem):
    """Times, tensions, saturation at the nodes, with the nodes of every switch taken twice
    when the problem is known: left and right of the jump of the path acceleration (so a
    switch shows as a jump, not as a one-sample spike). An uncertified result (no trajectory):
    its node samples."""
    if problem is not None and result.s.size >= 2 and result.status == Status.OPTIMAL:
        traj = result.trajectory(problem)
        sw = switch_nodes(result)
        right = traj(result.time)
        left = traj(result.time[sw], side="left")
        order = np.argsort(np.concatenate([result.time[sw], result.time]), kind="stable")
        t = np.concatenate([left.t, right.t])[order]
        return (t, np.concatenate([left.tensions, right.tensions])[order],
                np.concatenate([left.saturation, right.saturation])[order])
    return result.time, result.tensions, result.saturation


def tensions(result: Result, tendon_names, t_bounds, path: str | Path | None = None, title: str = "",
             ax=None, problem=None):
    """Fig. 7a analogue: tendon forces against time (top; grouped by tendon family when there
    are many) and the percent saturation S(t) (bottom, 0 to 100 %, the margin delta dashed when ``problem``
    is given). ``ax`` is a pair of axes. With ``problem`` both sides of every switch are drawn
    (see switch_nodes)."""
    if ax is None:
        fig, (ax1, ax2) = new_figure(2, 1, figsize=(7.5, 5.6), sharex=True)
    else:
        ax1, ax2 = ax
        fig = ax1.figure
    t, ten, sat = _dense(result, problem)
    lo, hi = t_bounds
    groups = tendon_groups(tendon_names)
    for g, (gname, idx) in enumerate(groups.items()):
        color = f"C{g % 10}"
        for k, j in enumerate(idx):
            ax1.plot(t, ten[:, j], lw=1.1, color=color,
                     label=(gname if len(idx) == 1 else f"{gname}* ({len(idx)} tendons)") if k == 0 else None)
    ax1.axhline(float(np.min(lo)), color="k", lw=0.8, ls="--", label=r"bounds (margin $\delta$)")
    ax1.axhline(float(np.max(hi)), color="k", lw=0.8, ls="--")
    for k, ts in enumerate(_switch_times(result)):
        for a in (ax1, ax2):
            a.axvline(ts, color="C3", lw=0.8, ls=":", label="switch point" if (k == 0 and a is ax1) else None)
    ax1.set_ylabel(r"tension $t_j$ [N]")
    ax1.set_title(title or f"tendon forces ({result.solver}, {result.allocation})", fontsize=10)
    ax1.grid(alpha=0.3)
    legend_outside(ax1, ncol=1 if len(groups) <= 12 else 2)
    ax2.plot(t, 100 * sat, color="C4", label=r"$S(t) = \|D(t - t_d)\|_\infty$")
    percent_axis(ax2, float(np.max(sat)) if sat.size else 1.0, problem.margin if problem is not None else None)
    ax2.set_ylabel(r"saturation $S$ [%]")
    ax2.set_xlabel(r"time $t$ [s]")
    ax2.grid(alpha=0.3)
    legend_outside(ax2)
    save(fig, path)
    return fig


def saturation(results: list[Result], path: str | Path | None = None, title: str = "", margin: float = 1.0,
               ax=None, problem=None):
    """Percent saturation S(t) = ||D (t - t_d)||_inf (eq. 3) of each solver's tensions; the
    dashed line is the margin delta of Theorem 1 (S <= delta); the axis runs from 0 to 100 %. With ``problem`` S is evaluated
    on both sides of every switch (so the jumps at the switches show as jumps)."""
    fig, ax = new_figure(figsize=(7.5, 3.4)) if ax is None else (ax.figure, ax)
    peak = 1.0
    for r in results:
        if _plotted(r) and r.saturation.size:
            t, _, sat = _dense(r, problem)
            ax.plot(t, 100 * sat, ls=_STYLES.get(r.solver, "-"), lw=1.3, label=_name(r))
            peak = max(peak, float(np.max(sat)))
    percent_axis(ax, peak, margin)
    return _finish(fig, ax, path, r"time $t$ [s]", r"saturation $S$ [%]", title or "percent saturation")
