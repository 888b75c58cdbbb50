"""Plots of design sweeps (matplotlib Figures without pyplot, as the rest of tot.plots).

pareto: minimum time against peak saturation S (eq. 3) and against the total tendon yield, every
solved candidate a dot, the non-dominated ones (less time and less S, or less time and less
yield) joined; curves: minimum time against one parameter for one or more sweeps."""
from __future__ import annotations

import math
from pathlib import Path



def _figure(*args, **kw):
    from matplotlib.figure import Figure

    fig = Figure(figsize=kw.pop("figsize"))
    return fig, fig.subplots(*args, **kw)


def front(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The non-dominated points when both coordinates are minimized, sorted by x."""
    out, best_y = [], math.inf
    for x, y in sorted(points):
        if y < best_y:
            out.append((x, y))
            best_y = y
    return out


def pareto(rows: list[dict], path: Path, title: str = "", best: str | None = None) -> Path:
    ok = [r for r in rows if r["status"] == "optimal" and r["certified"] and math.isfinite(r["duration"])]
    fig, axes = _figure(1, 2, figsize=(10, 4))
    for ax, col, xlabel, scale in ((axes[0], "peak_saturation", "peak saturation S [%]", 100.0),
                                   (axes[1], "total_yield", "total tendon yield [N]", 1.0)):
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
        ax.legend(fontsize=8, loc="best")
    n_bad = len(rows) - len(ok)
    fig.suptitle(f"{title} ({len(rows)} candidates, {n_bad} not solved or not certified)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def curves(series: list[tuple[str, list[dict], str, float]], path: Path, title: str = "",
           xlabel: str = "", marks: list[tuple[str, float, float]] = ()) -> Path:
    """Minimum time against a parameter: ``series`` of (label, rows, column, x scale); the x
    value plotted is row[column] / scale. ``marks``: labelled points (label, x, T)."""
    fig, ax = _figure(figsize=(7, 4.2))
    for i, (label, rows, col, scale) in enumerate(series):
        pts = sorted((r[col] / scale, r["duration"]) for r in rows
                     if r["status"] == "optimal" and r["certified"] and math.isfinite(r["duration"]))
        if pts:
            ax.plot(*zip(*pts), "o-", ms=3, lw=1.3, color=f"C{i}", label=label)
        bad = [r[col] / scale for r in rows if not (r["status"] == "optimal" and r["certified"])]
        if bad:
            ax.plot(bad, [0.0] * len(bad), "x", color=f"C{i}", label=f"{label}: not solved ({len(bad)})")
    for label, x, y in marks:
        ax.plot(x, y, "*", ms=11, color="k")
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("minimum time T [s]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def grid_map(rows: list[dict], xcol: str, ycol: str, path: Path, title: str = "") -> Path:
    """Two parameters: minimum time as colour at every candidate; x where it is not solved or not
    certified (the reason is in the table)."""
    fig, ax = _figure(figsize=(6.4, 5))
    ok = [r for r in rows if r["status"] == "optimal" and r["certified"] and math.isfinite(r["duration"])]
    bad = [r for r in rows if r not in ok]
    if ok:
        sc = ax.scatter([r[xcol] for r in ok], [r[ycol] for r in ok], c=[r["duration"] for r in ok],
                        cmap="viridis_r", s=60, marker="s")
        fig.colorbar(sc, ax=ax, label="minimum time T [s]")
        b = min(ok, key=lambda r: r["duration"])
        ax.plot(b[xcol], b[ycol], "*", ms=14, color="C3", label=f"best: T = {b['duration']:.5g} s")
    if bad:
        ax.plot([r[xcol] for r in bad], [r[ycol] for r in bad], "x", color="0.5",
                label=f"infeasible / not certified ({len(bad)})")
    ax.set_xlabel(xcol)
    ax.set_ylabel(ycol)
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path
