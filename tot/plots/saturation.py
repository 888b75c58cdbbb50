"""Percent-saturation plots (paper Fig. 3). Like tot.plotting: matplotlib Figures without pyplot
(the backend is never changed), ``ax=`` accepted, the Figure returned, saved at 150 dpi (or
SVG / PDF by the file suffix) when a path is given."""
from __future__ import annotations

import numpy as np

from .figure import new_figure, save

LEVELS = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
LABELLED = [0.2, 0.4, 0.6, 0.8]  # labelled on the curves; 100 % is the thick black boundary


def _panel(ax, x, y, S, title, xlabel, ylabel, log_y: bool = False):
    """Level curves of S (fraction) with the saturated region S > 1 (or no solution) shaded.
    The shading is a filled contour of S itself from 1 up, so its edge is the same interpolated
    curve as the thick S = 1 line (a shading of the thresholded grid, S > 1 as 0/1, ends half a
    cell off that line and left white seams along it). Levels are labelled by label_levels once
    the figure's layout is final."""
    Sf = np.where(np.isfinite(S), S, 10.0)
    top = max(float(np.max(Sf)), 1.0) * 2.0
    ax.contourf(x, y, Sf, levels=[1.0, top], colors=["0.85"], antialiased=False)
    cs = ax.contour(x, y, Sf, levels=LEVELS, cmap="viridis", vmin=0, vmax=1, linewidths=1.0)
    ax.contour(x, y, Sf, levels=[1.0], colors="k", linewidths=1.8)
    if log_y:
        ax.set_yscale("log")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    return cs


def _polylines(cs, k):
    """The curves of level index k of a ContourSet, in display coordinates."""
    path = cs.get_paths()[k]
    if path.vertices.size == 0:
        return []
    return [cs.axes.transData.transform(v) for v in path.to_polygons(closed_only=False) if len(v) > 1]


def _dense(lines, step: float = 1.5):
    """The points of polylines (display coordinates) at most ``step`` pixels apart."""
    pts = []
    for v in lines:
        d = np.hypot(*np.diff(v, axis=0).T)
        for a, b, n in zip(v[:-1], v[1:], np.ceil(d / step).astype(int) + 1):
            pts.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    return np.concatenate(pts) if pts else np.empty((0, 2))


def label_levels(ax, cs, levels=LABELLED, fontsize: float = 8, pad: float = 3.0):
    """Label each curve of ``levels`` once, where its label (rotated along the curve, ``pad``
    pixels around it) touches no other curve of the panel, no other label and stays inside the
    axes; a curve without such a place stays unlabelled (its colour reads on the colour bar).
    Call when the layout is final (after the colour bar and titles); positions are in display
    space."""
    from matplotlib.text import Text

    fig = ax.figure
    fig.draw_without_rendering()
    box = ax.get_window_extent()
    fmt = (lambda v: f"{100 * v:.0f}%")
    others_all = [(k, _dense(_polylines(cs, k))) for k in range(len(cs.levels))]
    placed = []
    for lv in levels:
        if lv not in cs.levels:
            continue
        k = list(cs.levels).index(lv)
        t = Text(0, 0, fmt(lv), fontsize=fontsize)
        t.set_figure(fig)
        ext = t.get_window_extent()
        hw, hh = ext.width / 2 + pad, ext.height / 2 + pad
        lines = _polylines(cs, k)
        for n, line in enumerate(lines):
            obstacles = np.concatenate([p for j, p in others_all if j != k] + placed
                                       + [_dense(lines[:n] + lines[n + 1:]), np.empty((0, 2))])
            pts = _dense([line], 2.0)
            if len(pts) < 5:
                continue
            best = None
            for i in range(2, len(pts) - 2):
                c = pts[i]
                if not (box.x0 + hw + hh < c[0] < box.x1 - hw - hh and box.y0 + hw + hh < c[1] < box.y1 - hw - hh):
                    continue
                d = pts[i + 2] - pts[i - 2]
                u = d / (np.hypot(*d) or 1.0)
                rel = obstacles - c
                a, b = np.abs(rel @ u), np.abs(rel @ np.array([-u[1], u[0]]))
                hit = (a < hw) & (b < hh)
                if hit.any():
                    continue
                clear = float(np.min(np.maximum(a - hw, b - hh))) if len(rel) else np.inf
                if best is None or clear > best[0]:
                    best = (clear, c, u)
            if best is None:
                continue
            _, c, u = best
            ang = float(np.degrees(np.arctan2(u[1], u[0])))
            # upright: left to right, or bottom to top where the curve is near vertical
            ang = ang - 180.0 if ang > 105.0 else ang + 180.0 if ang <= -75.0 else ang
            x, y = ax.transData.inverted().transform(c)
            ax.text(x, y, fmt(lv), fontsize=fontsize, color=cs.to_rgba(lv), rotation=ang, ha="center",
                    va="center", rotation_mode="anchor", gid="level-label", clip_on=True,
                    bbox=dict(facecolor="white", edgecolor="none", pad=1.0))  # the curve breaks under it
            g = np.linspace(-1.0, 1.0, 9)  # its rectangle: an obstacle for the next labels
            nrm = np.array([-u[1], u[0]])
            placed.append((c + g[:, None, None] * hw * u + g[None, :, None] * hh * nrm).reshape(-1, 2))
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


def _finish_maps(fig, axes, cs, bar, title: str, size: int, png):
    """The panels' shared colour bar (of ``bar``), the title, each panel's level labels (after the
    layout is final: label_levels), saved."""
    _colorbar(fig, bar, axes)
    fig.suptitle(title, fontsize=size)
    for a, c in zip(axes, cs):
        label_levels(a, c)
    save(fig, png)
    return fig


def one_dof(tau, theta_deg, S_inf, S_2, png=None, name="", ax=None):
    """Two panels over (tau/f_y, theta): S(eta_inf) and S(eta_2). Arrays S are (theta, tau).
    ``ax``: a pair of axes."""
    fig, axes = new_figure(1, 2, figsize=(10, 4.2), sharey=True) if ax is None else (ax[0].figure, ax)
    cs = [_panel(axes[0], tau, theta_deg, S_inf, rf"{name}: $p = \infty$ (min-max $\eta_\infty$)", TAU_LABEL, THETA_LABEL),
          _panel(axes[1], tau, theta_deg, S_2, rf"{name}: $p = 2$ (least squares $\eta_2$)", TAU_LABEL, "")]
    return _finish_maps(fig, axes, cs, cs[0], r"Percent saturation $S(\eta_p^*)$", 10, png)


def fig3(panels, png=None, ax=None):
    """The three panels of Fig. 3: panels = [(tau, theta_deg, S, title)] * 3."""
    fig, axes = (new_figure(1, len(panels), figsize=(4.6 * len(panels) + 1, 4.2), sharey=True)
                 if ax is None else (ax[0].figure, ax))
    cs = []
    for k, (a, (tau, th, S, title)) in enumerate(zip(axes, panels)):
        title = title.replace("p = inf", r"$p = \infty$").replace("p = 2", r"$p = 2$")
        cs.append(_panel(a, tau, th, S, f"({'abc'[k]}) {title}", TAU_LABEL, THETA_LABEL if k == 0 else ""))
    return _finish_maps(fig, axes, cs, cs[-1], r"Fig. 3: level curves of percent saturation $S(\eta_p^*)$", 11, png)


def path_map(s, b, S_inf, S_2, png=None, name="", ax=None, log_b: bool | None = None):
    """S over (s, b = sdot^2) along the path at zero path acceleration; arrays (b, s).
    ``log_b`` (default: when the grid of b is geometric) draws b on a log axis."""
    b = np.asarray(b)
    if log_b is None:
        log_b = bool(b[0] > 0 and b.size > 2 and np.allclose(np.diff(np.log(b)), np.log(b[1] / b[0])))
    fig, axes = new_figure(1, 2, figsize=(10, 4.2), sharey=True) if ax is None else (ax[0].figure, ax)
    ylab = r"load scale $b = \dot{s}^2$ [1/s$^2$]" + (" (log)" if log_b else "")
    cs = [_panel(axes[0], s, b, S_inf, rf"{name}: $p = \infty$", r"path parameter $s$", ylab, log_b),
          _panel(axes[1], s, b, S_2, rf"{name}: $p = 2$", r"path parameter $s$", "", log_b)]
    return _finish_maps(fig, axes, cs, cs[0], r"Saturation along the path at $\ddot s = 0$: $\tau = c_s(s)\,b + g_s(s)$",
                        10, png)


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
