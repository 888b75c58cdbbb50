"""Plots of design sweeps (matplotlib Figures without pyplot, as the rest of tot.plots).

pareto: minimum time against peak saturation S (eq. 3) and against the total tendon yield, every
solved candidate a dot, the non-dominated ones (less time and less S, or less time and less
yield) joined; a quantity that is the same for every candidate (a degenerate axis) gets no
panel, it is named in the title instead; curves: minimum time against one parameter for one or
more sweeps; grid_map: minimum time over two parameters. Legends sit outside the data."""
from __future__ import annotations

import math
from pathlib import Path

from .figure import legend_outside, new_figure, save

CONSTANT = 1e-9  # relative spread below which a quantity counts as the same for every candidate


def _figure(*args, **kw):
    return new_figure(*args, **kw)


def _constant(values: list[float]) -> bool:
    return bool(values) and (max(values) - min(values)) <= CONSTANT * max(1.0, max(abs(v) for v in values))


def front(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The non-dominated points when both coordinates are minimized, sorted by x."""
    out, best_y = [], math.inf
    for x, y in sorted(points):
        if y < best_y:
            out.append((x, y))
            best_y = y
    return out


def pareto(rows: list[dict], path: Path, title: str = "", best: str | None = None) -> Path:
    """Minimum time against peak S and against total yield (the panels whose quantity varies);
    when neither varies, the sorted minimum times of the candidates, the constants in the title."""
    ok = [r for r in rows if r["status"] == "optimal" and r["certified"] and math.isfinite(r["duration"])]
    quantities = [("peak_saturation", "peak saturation S [%]", 100.0, "peak S = {:.4g} %"),
                  ("total_yield", "total tendon yield [N]", 1.0, "total yield = {:.4g} N")]
    panels, notes = [], []
    for col, xlabel, scale, note in quantities:
        vals = [scale * r[col] for r in ok if math.isfinite(r[col])]
        if _constant(vals):
            notes.append(note.format(vals[0]))
        else:
            panels.append((col, xlabel, scale))
    n_bad = len(rows) - len(ok)
    head = f"{title} ({len(rows)} candidates, {n_bad} not solved or not certified)"
    if notes:
        head += "\nthe same for every candidate: " + ", ".join(notes)
    if not panels:  # nothing to trade off: the minimum times, sorted
        fig, ax = _figure(figsize=(7.5, 4))
        ts = sorted(r["duration"] for r in ok)
        ax.plot(range(1, len(ts) + 1), ts, "o", ms=4, color="C0", label=f"certified ({len(ts)})")
        if ts:
            ax.plot(1, ts[0], "*", ms=12, color="C2", label=f"best: T = {ts[0]:.4g} s")
        ax.set_xlabel("candidate, by minimum time")
        ax.set_ylabel("minimum time T [s]")
        ax.grid(alpha=0.3)
        legend_outside(ax)
        fig.suptitle(head, fontsize=10)
        save(fig, path)
        return path
    fig, axes = _figure(1, len(panels), figsize=(5.2 * len(panels) + 2, 4), squeeze=False)
    for ax, (col, xlabel, scale) in zip(axes[0], panels):
        pts = [(scale * r[col], r["duration"]) for r in ok if math.isfinite(r[col])]
        if pts:
            ax.plot(*zip(*pts), "o", ms=4, color="C0", alpha=0.6, label=f"certified ({len(pts)})")
            fx, fy = zip(*front(pts))
            ax.plot(fx, fy, "-", color="C3", lw=1.2, label="Pareto front")
        for r in ok:
            if r["key"] == best and math.isfinite(r[col]):
                ax.plot(scale * r[col], r["duration"], "*", ms=12, color="C2", label=f"best: T = {r['duration']:.4g} s")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("minimum time T [s]")
        ax.grid(alpha=0.3)
    legend_outside(axes[0][-1])
    fig.suptitle(head, fontsize=10)
    save(fig, path)
    return path


def curves(series: list[tuple[str, list[dict], str, float]], path: Path, title: str = "",
           xlabel: str = "", marks: list[tuple[str, float, float]] = ()) -> Path:
    """Minimum time against a parameter: ``series`` of (label, rows, column, x scale); the x
    value plotted is row[column] / scale; candidates not solved or not certified are x at the foot
    of the axes. ``marks``: labelled points (label, x, T)."""
    fig, ax = _figure(figsize=(7, 4.2))
    for i, (label, rows, col, scale) in enumerate(series):
        pts = sorted((r[col] / scale, r["duration"]) for r in rows
                     if r["status"] == "optimal" and r["certified"] and math.isfinite(r["duration"]))
        if pts:
            ax.plot(*zip(*pts), "o-", ms=3, lw=1.3, color=f"C{i}", label=label)
        bad = [r[col] / scale for r in rows if not (r["status"] == "optimal" and r["certified"])]
        if bad:
            # at the foot of the axes (not at T = 0, which stretched the time axis down to zero)
            ax.plot(bad, [0.03] * len(bad), "x", color=f"C{i}", transform=ax.get_xaxis_transform(),
                    label=f"{label}: not solved ({len(bad)})")
    for label, x, y in marks:
        ax.plot(x, y, "*", ms=11, color="k")
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("minimum time T [s]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    legend_outside(ax)
    save(fig, path)
    return path


def grid_map(rows: list[dict], xcol: str, ycol: str, path: Path, title: str = "") -> Path:
    """Two parameters: minimum time as colour at every candidate; x where it is not solved or not
    certified (the reason is in the table)."""
    fig, ax = _figure(figsize=(7.0, 5.4))
    ok = [r for r in rows if r["status"] == "optimal" and r["certified"] and math.isfinite(r["duration"])]
    bad = [r for r in rows if r not in ok]
    if ok:
        sc = ax.scatter([r[xcol] for r in ok], [r[ycol] for r in ok], c=[r["duration"] for r in ok],
                        cmap="viridis_r", s=60, marker="s")
        fig.colorbar(sc, ax=ax, label="minimum time T [s]")
        b = min(ok, key=lambda r: r["duration"])
        ax.plot(b[xcol], b[ycol], "*", ms=16, mfc="none", mec="C3", mew=1.6, label=f"best: T = {b['duration']:.5g} s")
    if bad:
        ax.plot([r[xcol] for r in bad], [r[ycol] for r in bad], "x", color="0.5",
                label=f"infeasible / not certified ({len(bad)})")
    ax.set_xlabel(xcol)
    ax.set_ylabel(ycol)
    ax.set_title(title, fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    if handles:  # below the axes: the colour bar takes the right-hand side
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(0.0, -0.12), borderaxespad=0.0,
                  fontsize=8, frameon=False)
    save(fig, path)
    return path
