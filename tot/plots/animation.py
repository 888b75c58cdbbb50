"""Pictures and animations of a plant moving along a solution.

Bars are thick black lines (tail to tip), nodes dots, straight tendons thin lines coloured by
their tension (viridis from t_min to f_y); a bar chart beside the picture shows every tendon's
tension (the only view of pulley-routed tendons, which have no geometry) against the
margin-shrunk bounds. Planar plants (every node in one z plane) are drawn in 2D, others in 3D.

``draw(problem, q, tensions)`` draws one configuration; ``animate(result)`` writes a GIF
(pillow) and, where ffmpeg is installed, an MP4. Matplotlib Figures without pyplot: the
backend is never changed.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from ..errors import TotError
from .figure import no_offset


class Scene:
    """Geometry of a plant: which nodes make bars, which tendons are straight lines."""

    def __init__(self, problem):
        model = problem.model
        self.problem, self.model = problem, model
        names = list(model.node_names)
        idx = {n: k for k, n in enumerate(names)}
        self.bars = [(idx[n], idx[n[:-5] + ".tip"]) for n in names
                     if n.endswith(".tail") and n[:-5] + ".tip" in idx]
        joint_node = {}  # a tree's joint -> its child link's origin (where its pulleys are drawn)
        for b in model.spec.bodies:
            if b.type in ("tree", "urdf"):  # a link: lines to its children's origins and its points
                for x in b.tree().links:
                    o = idx[f"{b.name}.{x.name}.origin"]
                    joint_node[f"{b.name}.{x.joint.name}"] = o
                    if x.parent != "world":
                        self.bars.append((idx[f"{b.name}.{x.parent}.origin"], o))
                    self.bars += [(o, idx[f"{b.name}.{x.name}.{p}"]) for p in x.points]
        self.lines = []  # (tendon index, node a, node b) of the straight tendons' segments
        for j, t in enumerate(model.spec.tendons):
            for a, b in zip(t.nodes or (), (t.nodes or ())[1:]):
                self.lines.append((j, idx[a], idx[b]))
        # pulley-routed tendons: drawn as rings around the joints they wrap (no line geometry)
        self.rings = []  # (tendon index, node, ring number at that node)
        count: dict[int, int] = {}
        for j, t in enumerate(model.spec.tendons):
            for pl in t.pulleys or ():
                node = idx.get(pl.joint + ".tail", joint_node.get(pl.joint))
                if node is not None:
                    self.rings.append((j, node, count.get(node, 0)))
                    count[node] = count.get(node, 0) + 1
        self.fixed = [idx[n] for n in names if n.endswith(".base")] + [idx[a.name] for a in model.spec.anchors]
        self.task_node = None
        path = model.spec.path
        if path is not None and getattr(path, "type", "") == "task" and path.node in idx:
            self.task_node = idx[path.node]

    def nodes(self, Q: np.ndarray) -> np.ndarray:
        """Node positions (F, N_nodes, 3) for configurations Q (F, n)."""
        F = len(Q)
        P = np.asarray(self.model.mapped("nodes", F)(np.asarray(Q, dtype=float).T))
        return P.reshape(3, F, -1).transpose(1, 2, 0)

    def planar(self, P: np.ndarray) -> bool:
        """Whether every node stays in one z plane (then the picture is 2D)."""
        return bool(np.ptp(P[..., 2]) < 1e-9)


def _limits(P: np.ndarray, dims: int):
    lo, hi = P[..., :dims].reshape(-1, dims).min(0), P[..., :dims].reshape(-1, dims).max(0)
    c, r = 0.5 * (lo + hi), 0.55 * float(np.max(hi - lo)) + 1e-9
    return c - r, c + r


class _Artist:
    """Draw a scene into a figure once, then update it frame by frame (fast)."""

    def __init__(self, fig, scene: Scene, P_all: np.ndarray, title: str, show_bars: bool = True):
        from matplotlib import colormaps
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize

        self.scene, self.fig = scene, fig
        model = scene.model
        self.dims = 2 if scene.planar(P_all) else 3
        m = model.m
        self.cmap = colormaps["viridis"]
        self.norm = Normalize(float(np.min(model.t_min)) if m else 0.0, float(np.max(model.t_max)) if m else 1.0)
        gs = fig.add_gridspec(1, 2, width_ratios=[2.6, 1.6] if m else [1, 0.01])
        if self.dims == 2:
            ax = fig.add_subplot(gs[0])
            ax.set_aspect("equal")
            lo, hi = _limits(P_all, 2)
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_xlabel(r"$x$ [m]")
            ax.set_ylabel(r"$y$ [m]")
        else:
            ax = fig.add_subplot(gs[0], projection="3d")
            lo, hi = _limits(P_all, 3)
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_zlim(lo[2], hi[2])
            for axis, name in ((ax.xaxis, "x"), (ax.yaxis, "y"), (ax.zaxis, "z")):
                axis.set_label_text(rf"${name}$ [m]")
                axis.labelpad = 8  # clear of the tick labels
            ax.view_init(elev=22, azim=-60)
            from matplotlib.ticker import MaxNLocator

            for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # fewer ticks: 7 per axis ran into each other
                axis.set_major_locator(MaxNLocator(4))
            ax.set_box_aspect(None, zoom=0.82)  # room for the z label inside the panel (constrained
            # layout does not see a 3D axes' labels; the label ran into the bar chart's tendon names)
        self.ax = ax
        fig.suptitle(title, fontsize=12)
        ax.set_title("red squares: fixed nodes" + ("; rings: pulley tendons" if scene.rings else ""), fontsize=10)
        self.time_text = (ax.text2D if self.dims == 3 else ax.text)(0.02, 0.95, "", transform=ax.transAxes, fontsize=12)
        self.dynamic = [self.time_text]
        d = self.dims
        if scene.task_node is not None:  # the task path traced by the node
            tr = P_all[:, scene.task_node, :d].T
            ax.plot(*tr, color="C1", lw=0.8, ls="--", label="task path")
        self.tendon_lines = [ax.plot(*np.zeros((d, 2)), lw=1.0)[0] for _ in scene.lines]
        self.bar_lines = [ax.plot(*np.zeros((d, 2)), color="k", lw=3.0, solid_capstyle="round")[0]
                          for _ in scene.bars] if show_bars else []
        self.node_dots = ax.plot(*np.zeros((d, 1)), "o", color="0.2", ms=3)[0]
        self.ring_marks = [ax.plot(*np.zeros((d, 1)), "o", mfc="none", ms=9 + 5 * r, mew=2.0)[0]
                           for _, _, r in scene.rings]
        self.dynamic += self.tendon_lines + self.bar_lines + [self.node_dots] + self.ring_marks
        fx = P_all[0, scene.fixed, :d].T if scene.fixed else np.zeros((d, 0))
        ax.plot(*fx, "s", color="C3", ms=5, label="fixed node")
        self.bars_chart = None
        if m:
            axb = fig.add_subplot(gs[1])
            lo_b, hi_b = scene.problem.tension_box()
            y = np.arange(m)
            self.bars_chart = axb.barh(y, np.zeros(m), color=self.cmap(0.0), height=0.8)
            self.dynamic += list(self.bars_chart)
            stride = -(-m // 20)  # at most 20 names (30 tendons at 8 pt ran into each other)
            names = [n if k % stride == 0 else "" for k, n in enumerate(model.tendon_names)]
            axb.set_yticks(y, names, fontsize=8 if m > 12 else 10)
            axb.invert_yaxis()
            axb.axvline(float(np.min(lo_b)), color="k", ls="--", lw=0.8)
            axb.axvline(float(np.max(hi_b)), color="k", ls="--", lw=0.8, label="bounds")
            axb.set_xlim(0, float(np.max(model.t_max)) * 1.02)
            axb.set_xlabel(r"tension [N]")
            axb.set_title("tensions (dashed: bounds)", fontsize=10)
            fig.colorbar(ScalarMappable(self.norm, self.cmap), ax=axb, location="right", fraction=0.12,
                         pad=0.02, label=r"tendon colour: tension [N]")

    def set_animated(self, flag: bool) -> None:
        for a in self.dynamic:
            a.set_animated(flag)

    def blit(self, canvas, background) -> None:
        """Restore the static background and draw only the moving artists (fast frames)."""
        canvas.restore_region(background)
        for a in self.dynamic:
            a.axes.draw_artist(a)

    def update(self, P: np.ndarray, tensions: np.ndarray | None, t: float | None = None) -> None:
        d = self.dims
        for line, (j, a, b) in zip(self.tendon_lines, self.scene.lines):
            seg = P[[a, b], :d].T
            line.set_data(seg[0], seg[1])
            if d == 3:
                line.set_3d_properties(seg[2])
            if tensions is not None:
                line.set_color(self.cmap(self.norm(tensions[j])))
        for line, (a, b) in zip(self.bar_lines, self.scene.bars):
            seg = P[[a, b], :d].T
            line.set_data(seg[0], seg[1])
            if d == 3:
                line.set_3d_properties(seg[2])
        for mark, (j, node, _) in zip(self.ring_marks, self.scene.rings):
            mark.set_data(P[[node], 0], P[[node], 1])
            if d == 3:
                mark.set_3d_properties(P[[node], 2])
            mark.set_markeredgecolor(self.cmap(self.norm(tensions[j])) if tensions is not None else "0.5")
        self.node_dots.set_data(P[:, 0], P[:, 1])
        if d == 3:
            self.node_dots.set_3d_properties(P[:, 2])
        if self.bars_chart is not None and tensions is not None:
            for rect, tj in zip(self.bars_chart, tensions):
                rect.set_width(float(tj))
                rect.set_color(self.cmap(self.norm(tj)))
        if t is not None:
            self.time_text.set_text(f"t = {t:.3f} s")


def draw(problem, q=None, tensions=None, fig=None, title: str = ""):
    """One configuration q (default q0), tendons coloured by ``tensions`` (default: uncoloured),
    beside a bar chart of the tensions. Draws into ``fig`` (a Figure; it needs two panels,
    so it takes a figure rather than an axes) or a new one, and returns it."""
    from matplotlib.figure import Figure

    scene = Scene(problem)
    q = problem.q0 if q is None else np.asarray(q, dtype=float)
    P = scene.nodes(q[None])
    fig = fig if fig is not None else Figure(figsize=(8, 4.5), layout="constrained")
    art = _Artist(fig, scene, P, title or problem.name)
    art.update(P[0], None if tensions is None else np.asarray(tensions, dtype=float))
    no_offset(fig)
    return fig


def animate(result, problem=None, out: str | Path | None = None, frames: int = 60, fps: int = 15,
            formats=("gif", "mp4"), dpi: int = 120, size=(8.0, 4.5)) -> dict[str, Path]:
    """Write an animation of ``result`` (a Result, or a ``tot solve`` output directory) to
    ``out`` (a directory, default: the result directory or ./tot_out/<problem>) as
    animation.gif (pillow) and animation.mp4 (only where ffmpeg is on PATH). ``frames`` are
    uniform in time, plus a 0.5 s hold at the end. Tensions are the result's samples
    interpolated in time. ``out`` may be a tot.output.OutputDir; the files are written through
    it (checked before any frame is drawn, committed together, the directory's other tot files
    kept). At the default ``dpi`` = 120 and ``size`` = 8 x 4.5 in the frames are 960 x 540 px,
    captions at least 10 pt (17 px). Returns {format: path}."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image

    from ..saved import load_result

    src_dir = None
    if isinstance(result, (str, Path)):
        src_dir = Path(result)
        result = load_result(src_dir)
    problem = problem if problem is not None else result.problem
    if problem is None:
        raise TotError("animate: the result carries no problem; pass animate(result, problem)")
    if frames < 2:
        raise ValueError(f"frames: need at least 2, got {frames}")
    from ..output import OutputDir, safe_name

    if not isinstance(out, OutputDir):
        out = OutputDir(out, default=src_dir if src_dir is not None else Path("tot_out") / safe_name(problem.name),
                        flag="out", owner="animate")
    traj = result.trajectory(problem, tensions="interp")
    t = np.linspace(0.0, traj.duration, int(frames))
    smp = traj(t)
    scene = Scene(problem)
    P = scene.nodes(smp.q)
    fig = Figure(figsize=size, dpi=dpi, layout="constrained")
    canvas = FigureCanvasAgg(fig)
    art = _Artist(fig, scene, P, f"{problem.name}: {result.solver}, T = {traj.duration:.4g} s")
    images = []
    ten = smp.tensions if smp.tensions.shape[1] else None
    art.update(P[0], None if ten is None else ten[0], 0.0)
    no_offset(fig)
    canvas.draw()  # lay out once with the artists in place
    fig.set_layout_engine("none")  # then freeze the layout: no jitter between frames
    art.set_animated(True)  # the static background (axes, ticks, colorbar) is drawn once
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    for k in range(len(t)):
        art.update(P[k], None if ten is None else ten[k], float(t[k]))
        art.blit(canvas, background)
        images.append(np.asarray(canvas.buffer_rgba())[..., :3].copy())
    written: dict[str, Path] = {}
    hold = max(1, int(round(0.5 * fps)))
    seq = images + [images[-1]] * hold
    with out.staging() as d:
        if "gif" in formats:
            pil = [Image.fromarray(a).quantize(colors=96, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
                   for a in seq]
            pil[0].save(d / "animation.gif", save_all=True, append_images=pil[1:], duration=int(1000 / fps), loop=0,
                        optimize=False)
            written["gif"] = out.path / "animation.gif"
        if "mp4" in formats and shutil.which("ffmpeg"):
            h, w = seq[0].shape[:2]
            cmd = ["ffmpeg", "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
                   "-r", str(fps), "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p",
                   str(d / "animation.mp4")]
            proc = subprocess.run(cmd, input=b"".join(a.tobytes() for a in seq), capture_output=True)
            if proc.returncode == 0:
                written["mp4"] = out.path / "animation.mp4"
            else:
                with contextlib.suppress(OSError):
                    os.unlink(d / "animation.mp4")
    return written
