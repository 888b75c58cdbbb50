"""The plots as a reviewer reads them (issue 26), on figures made from real small results:
no axis uses offset notation (a constant S = 100 % with 1e-13 wiggles once read ``1e-13+1e2``),
S axes span 0 to 100 % (further only when S exceeds it), log axes end below at a stated floor
(not 1e-314), legends do not sit on the data, degenerate Pareto panels are dropped, the GIF is
large enough to read."""
from pathlib import Path

import numpy as np
import pytest

import tot

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


@pytest.fixture(scope="module")
def solved():
    """fig2_system2 (two tendons, S = 100 % along the whole optimal motion) at N = 40: ~1 s."""
    p = tot.Problem.from_file(PROBLEMS / "fig2_system2.yaml")
    return p, tot.solve(p, solver="integrator", grid=40), tot.solve(p, solver="collocation", grid=40)


@pytest.fixture(scope="module")
def sims(solved):
    from tot.control import simulate

    p, r, _ = solved
    return [simulate(p, r, controller=k) for k in ("open-loop", "nominal", "robust")]


def _drawn(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    return fig


def _no_offset(fig):
    """Every axis of every axes (colour bars included) reads its ticks without an offset."""
    _drawn(fig)
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            fmt = axis.get_major_formatter()
            assert getattr(fmt, "offset", 0) == 0, (ax.get_title(), axis.axis_name, fmt.get_offset())
            assert fmt.get_offset() == "", (ax.get_title(), axis.axis_name, fmt.get_offset())


def _legends_off_data(fig):
    """No legend box intersects the data area (the axes patch) of any axes of the figure."""
    _drawn(fig)
    r = fig.canvas.get_renderer()
    boxes = [ax.get_window_extent(r) for ax in fig.axes]
    n = 0
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None:
            continue
        n += 1
        lb = leg.get_window_extent(r)
        for b in boxes:
            ov_x = min(lb.x1, b.x1) - max(lb.x0, b.x0)
            ov_y = min(lb.y1, b.y1) - max(lb.y0, b.y0)
            assert ov_x <= 0.5 or ov_y <= 0.5, f"legend of {ax.get_title()!r} over the data of an axes"
    return n


def _percent(ax, margin=None, peak=1.0):
    """0 to 100 % (4 % headroom), or to the peak S (a fraction) when it is above 100 %."""
    lo, hi = ax.get_ylim()
    assert lo == 0.0 and hi == pytest.approx(104.0 * max(1.0, peak), rel=1e-6), (lo, hi, peak)
    if margin is not None:  # the margin delta drawn and labelled in percent
        labels = ax.get_legend_handles_labels()[1]
        assert any(f"{100 * margin:.0f} %" in lb for lb in labels), labels


def test_solve_plots(solved, tmp_path):
    from tot.plots import solve as ps

    p, r, c = solved
    assert np.ptp(r.saturation) < 1e-6  # S constant up to rounding: the case that produced `1e-10+1e2`
    fig = ps.tensions(r, p.model.tendon_names, p.tension_box(), tmp_path / "t.png", problem=p)
    _no_offset(fig)
    assert _legends_off_data(fig) == 2
    _percent(fig.axes[1], p.margin)
    fig = ps.saturation([r, c], tmp_path / "s.png", margin=p.margin, problem=p)
    _no_offset(fig)
    _legends_off_data(fig)
    _percent(fig.axes[0], p.margin)
    fig = ps.phase_plane([r, c], tmp_path / "p.png")
    _no_offset(fig)
    _legends_off_data(fig)


def test_uncertified_external_drawn(solved):
    """An external reference whose certificate failed (toppra, between its grid points) is drawn
    and labelled uncertified, from its node samples (it has no trajectory)."""
    import copy

    from tot.plots import solve as ps
    from tot.result import Status

    p, r, c = solved
    ext = copy.copy(c)
    ext.solver, ext.status, ext.extra = "toppra", Status.FAILED, {**c.extra, "external": True, "certificate_failed": True}
    for fig in (ps.phase_plane([r, ext]), ps.saturation([r, ext], margin=p.margin, problem=p)):
        labels = fig.axes[0].get_legend_handles_labels()[1]
        assert any(lb.startswith("toppra (uncertified)") for lb in labels), labels


def test_smooth_plots(solved, tmp_path):
    """The smooth plots on two real results (integrator as the 'bang-bang', collocation in the
    smooth role, with its finite-difference tension rates): the plotting, not the smoother."""
    from tot.plots import smooth as ps

    p, r, c = solved
    c.extra["tension_rates"] = np.gradient(c.tensions, c.time, axis=0)
    R = float(np.max(np.abs(c.extra["tension_rates"])))
    for fig in (ps.tensions(c, r, p.model.tendon_names, p.tension_box(), tmp_path / "a.png"),
                ps.phase_plane(c, r, tmp_path / "b.png"),
                ps.rates(c, p.model.tendon_names, R, tmp_path / "c.png"),
                ps.tradeoff(np.array([1e2, 1e3, 1e4]), np.array([0.4, 0.3, c.duration]), r.duration,
                            tmp_path / "d.png")):
        _no_offset(fig)
        assert _legends_off_data(fig) == 1


def test_control_plots(solved, sims, tmp_path):
    from tot.plots import control as pc

    p, _, _ = solved
    assert min(float(np.min(s.V1)) for s in sims) == 0.0  # V1(0) = 0: once drawn at 1e-300
    for s in sims:
        fig = pc.lyapunov(s, tmp_path / "v.png")
        lo, hi = fig.axes[0].get_ylim()
        assert lo == pytest.approx(float(np.max(s.V1)) * 10.0 ** -pc.DECADES, rel=1e-9)
        assert f"floor {lo:.1e}" in fig.axes[0].get_ylabel()
        _no_offset(fig)
        _legends_off_data(fig)
        for fig in (pc.tracking_error(s, p.model.coords, tmp_path / "z.png"),
                    pc.tensions(s, p.model.tendon_names, tmp_path / "t.png")):
            _no_offset(fig)
            _legends_off_data(fig)
    fig = pc.comparison(sims, tmp_path / "c.png")
    peak = max(float(np.max(np.abs(s.z))) for s in sims)
    assert fig.axes[0].get_ylim()[0] == pytest.approx(peak * 10.0 ** -pc.DECADES, rel=1e-9)
    _no_offset(fig)
    assert _legends_off_data(fig) == 1
    fig = pc.saturation(sims, tmp_path / "s.png")
    _percent(fig.axes[0], peak=max(float(np.max(s.S)) for s in sims))
    assert max(float(np.max(ln.get_ydata())) for ln in fig.axes[0].lines) > 50  # plotted in percent, not 0..1
    _no_offset(fig)
    assert _legends_off_data(fig) == 1
    # coinciding runs (nominal and robust at k_d = 0) keep distinct dashes
    styles = [ln.get_linestyle() for ln in fig.axes[0].lines if not ln.get_label().startswith("_")]
    assert len(set(styles)) == len(sims)


def _rows(solved):
    p, r, c = solved
    fy = float(np.sum(p.tension_box()[1]))
    return [{"key": k, "status": x.status.value, "certified": bool(x.certificate.ok), "duration": x.duration,
             "peak_saturation": float(np.max(x.saturation)), "total_yield": fy + dy, "a": a, "b": b}
            for k, (x, dy, a, b) in enumerate([(r, 0.0, 0.1, 1.0), (c, 0.0, 0.2, 1.0), (r, 50.0, 0.1, 2.0),
                                               (c, 50.0, 0.2, 2.0)])]


def test_sweep_plots(solved, tmp_path, monkeypatch):
    from tot.plots import sweep as psw

    made = []
    save = psw.save
    monkeypatch.setattr(psw, "save", lambda fig, path: (made.append(fig), save(fig, path)))
    rows = _rows(solved)
    rows_same = [dict(x, total_yield=rows[0]["total_yield"]) for x in rows]
    # S is 100 % for every candidate: no S panel, the yield panel stays; with the yield constant
    # too, the sorted minimum times, both constants named in the title
    for rr, xlabel in ((rows, "total tendon yield [N]"), (rows_same, "candidate, by minimum time")):
        made.clear()
        psw.pareto(rr, tmp_path / "p.png", "t", best=0)
        psw.grid_map(rr, "a", "b", tmp_path / "m.png", "t")
        psw.curves([("t", rr, "a", 1.0)], tmp_path / "c.png", "t", "a")
        pareto = made[0]
        assert [ax.get_xlabel() for ax in pareto.axes] == [xlabel]
        assert "peak S = 100 %" in pareto._suptitle.get_text()
        assert ("total yield" in pareto._suptitle.get_text()) == (rr is rows_same)
        for fig in made:
            _no_offset(fig)
            assert _legends_off_data(fig) == 1


def test_gif_readable(solved, tmp_path):
    """960 x 540 px frames; no caption under 10 pt (17 px at 120 dpi; once 7 pt = 8 px)."""
    from matplotlib.text import Text
    from PIL import Image

    from tot.plots.animation import animate, draw

    p, r, _ = solved
    out = animate(r, p, tmp_path, frames=4, formats=("gif",))
    with Image.open(out["gif"]) as im:
        assert im.size == (960, 540)
    fig = _drawn(draw(p, tensions=r.tensions[0]))
    sizes = [t.get_fontsize() for t in fig.findobj(Text) if t.get_text().strip() and t.get_visible()]
    assert sizes and min(sizes) >= 10, sorted(sizes)[:5]
    _no_offset(fig)


# ----------------------------------------------------------------------------- Fig. 3 maps

@pytest.fixture(scope="module")
def fig3_grids():
    """Fig. 3's grids as notebook 02 makes them (3-degree steps, 61 loads): ~3 s."""
    from tot.allocation.maps import one_dof_grid

    return [one_dof_grid(tot.Problem.from_file(PROBLEMS / f"fig2_system{k}.yaml").model, 0.6, (5.0, 175.0),
                         61, n_theta=57) for k in (1, 2)]


def _texts(fig):
    """The texts the figure draws: every visible, non-empty Text except tick labels whose tick
    lies outside its axis' view (matplotlib keeps those, undrawn)."""
    from matplotlib.text import Text

    hidden = set()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            tol = 1e-9 * (hi - lo)
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                if not lo - tol <= tick.get_loc() <= hi + tol:
                    hidden |= {id(tick.label1), id(tick.label2)}
    return [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip() and id(t) not in hidden
            and t.get_window_extent().width > 0]


def _rectangle(t):
    """The corners (display) of a text's own, rotated rectangle (get_window_extent at rotation 0,
    turned by the text's angle about its centre)."""
    rot = t.get_rotation()
    c = np.array(t.get_window_extent().get_points()).mean(axis=0)
    t.set_rotation(0)
    w, h = t.get_window_extent().size
    t.set_rotation(rot)
    a = np.radians(rot)
    u, n = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    return c, u, n, w / 2, h / 2


def _no_text_overlaps(fig, panels):
    """No two texts of the figure overlap (their window extents); each level label on a panel
    sits inside the axes and its rectangle crosses no curve of another level."""
    _drawn(fig)
    texts = _texts(fig)
    for i, a in enumerate(texts):
        for b in texts[i + 1:]:
            ea, eb = a.get_window_extent(), b.get_window_extent()
            ov = min(ea.x1, eb.x1) - max(ea.x0, eb.x0), min(ea.y1, eb.y1) - max(ea.y0, eb.y0)
            assert min(ov) <= 0.5, (a.get_text(), b.get_text(), ov)
    n = 0
    for ax in panels:
        cs = max((c for c in ax.collections if hasattr(c, "levels")), key=lambda c: len(c.levels))
        box = ax.get_window_extent()
        for t in [t for t in ax.texts if t.get_gid() == "level-label"] + list(getattr(cs, "labelTexts", [])):
            n += 1
            e = t.get_window_extent()
            assert box.x0 <= e.x0 and e.x1 <= box.x1 and box.y0 <= e.y0 and e.y1 <= box.y1, t.get_text()
            c, u, nrm, hw, hh = _rectangle(t)
            level = float(t.get_text().rstrip("%")) / 100
            for k, lv in enumerate(cs.levels):
                if abs(lv - level) < 1e-9:
                    continue
                for v in cs.get_paths()[k].to_polygons(closed_only=False):
                    d = ax.transData.transform(v)
                    d = np.concatenate([d[:-1] + f * np.diff(d, axis=0) for f in np.linspace(0, 1, 8)])
                    inside = (np.abs((d - c) @ u) < hw) & (np.abs((d - c) @ nrm) < hh)
                    assert not inside.any(), f"label {t.get_text()} of {ax.get_title()!r} on the {lv:.0%} curve"
    return n


def _white_inside(fig, ax, x, y, S, margin=0.05):
    """Pixels of ``ax``'s data area that are white (all channels >= 245) where S, interpolated
    from the grid at the pixel's centre, exceeds 1 + margin: there the map is shaded grey."""
    from scipy.interpolate import RegularGridInterpolator

    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)
    f = RegularGridInterpolator((y, x), np.where(np.isfinite(S), S, 10.0))
    bb = ax.get_window_extent()
    X, Y = np.meshgrid(np.arange(int(bb.x0) + 2, int(bb.x1) - 2), np.arange(int(bb.y0) + 2, int(bb.y1) - 2))
    d = ax.transData.inverted().transform(np.c_[X.ravel() + 0.5, Y.ravel() + 0.5])
    Sv = f(np.c_[np.clip(d[:, 1], y[0], y[-1]), np.clip(d[:, 0], x[0], x[-1])]).reshape(X.shape)
    white = img[img.shape[0] - 1 - Y, X].min(axis=2) >= 245
    assert (Sv > 1 + margin).sum() > 1000  # the check sees a shaded region
    return int(np.sum(white & (Sv > 1 + margin)))


def test_fig3_labels_and_shading(fig3_grids, tmp_path):
    """Fig. 3 (tot saturation, notebook 02): no label over another text or another level's
    curve (system 1's ten levels lie 6 px apart: its curves stay unlabelled, the colour bar
    reads them), and no white seam where S > 100 % is shaded grey (a shading of the
    thresholded grid ended half a cell short of the S = 100 % line: 626 white pixels in (a))."""
    from tot.plots import saturation as ps

    (tau1, th1, Si1, _), (tau2, th2, Si2, S22) = fig3_grids
    panels = [(tau1, th1, Si1), (tau2, th2, Si2), (tau2, th2, S22)]
    fig = ps.fig3([(*p, t) for p, t in zip(panels, ("system 1 (pulley), p = inf", "system 2, p = inf",
                                                     "system 2, p = 2"))], tmp_path / "fig3.png")
    assert _no_text_overlaps(fig, fig.axes[:3]) >= 8  # (b) and (c) keep their labels
    for ax, (x, y, S) in zip(fig.axes[:3], panels):
        assert _white_inside(fig, ax, x, y, S) == 0, ax.get_title()
    fig = ps.one_dof(tau2, th2, Si2, S22, tmp_path / "one.png", "system 2")
    assert _no_text_overlaps(fig, fig.axes[:2]) >= 6
    for ax, S in zip(fig.axes[:2], (Si2, S22)):
        assert _white_inside(fig, ax, tau2, th2, S) == 0


def test_path_map_labels(tmp_path):
    """The along-path map (multi-DOF tot saturation), on a field with the shape of Plant 1's."""
    from tot.plots import saturation as ps

    s, b = np.linspace(0, 1, 41), np.linspace(0, 8000, 41)
    S = b[:, None] / (7000 + 2000 * np.abs(s[None] - 0.5)) + 0.1
    fig = ps.path_map(s, b, S, 1.2 * S, tmp_path / "p.png", "plant")
    assert _no_text_overlaps(fig, fig.axes[:2]) >= 4
    for ax, SS in zip(fig.axes[:2], (S, 1.2 * S)):
        assert _white_inside(fig, ax, s, b, SS) == 0
    _no_offset(fig)
