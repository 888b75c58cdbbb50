"""Plotting never changes the backend, draws into ax=, returns the Figure; formats; animation."""
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import tot
from tot.cli import main

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def test_backend_untouched_and_no_pyplot():
    code = """
import os, sys, matplotlib
import numpy as np
from tot import plotting, plotting_saturation  # the documented names
from tot.plots import animation, control, saturation, smooth, solve, sweep
from tot.result import Result, Status
r = Result('integrator', 'free', 3, Status.OPTIMAL, duration=1.0, s=np.linspace(0, 1, 4),
           sdot=np.array([0, 1, 1, 0.]), sddot=np.zeros(3), mvc=np.array([5, 50, 50, 5.]), time=np.arange(4.))
fig = plotting.phase_plane([r])
assert matplotlib.get_backend().lower() == 'pdf', matplotlib.get_backend()
assert 'matplotlib.pyplot' not in sys.modules
labels = fig.axes[0].get_legend_handles_labels()[1]
assert any('MVC above the axis' in l for l in labels), labels
print('ok')
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={"MPLBACKEND": "pdf",
                         **{k: v for k, v in __import__("os").environ.items() if k != "MPLBACKEND"}})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


@pytest.fixture(scope="module")
def solved():
    p = tot.Problem.from_file(PROBLEMS / "fig2_system2.yaml")
    return p, tot.solve(p, solver="integrator", grid=40)


def test_ax_and_figure_returned(solved, tmp_path):
    from matplotlib.figure import Figure

    from tot.plots import solve as plotting

    p, res = solved
    fig = Figure()
    ax = fig.subplots()
    assert plotting.phase_plane([res], ax=ax) is fig
    fig2 = Figure()
    axes = fig2.subplots(2, 1)
    assert plotting.tensions(res, p.model.tendon_names, p.tension_box(), ax=axes, problem=p) is fig2
    f3 = plotting.saturation([res], tmp_path / "sat.svg", margin=p.margin, problem=p)
    assert isinstance(f3, Figure) and (tmp_path / "sat.svg").read_text().lstrip().startswith("<?xml")
    # the switch nodes appear twice (left and right of the jump of the path acceleration)
    sw = plotting.switch_nodes(res)
    assert sw.size >= 1
    t, _, sat = plotting._dense(res, p)
    assert len(t) == len(res.time) + sw.size


def test_solve_format_pdf(tmp_path):
    rc = main(["solve", str(PROBLEMS / "fig2_system1.yaml"), "--solver", "reachability", "--grid", "30",
               "--out", str(tmp_path), "--format", "pdf"])
    assert rc == 0
    for name in ("phase_plane", "tensions", "saturation"):
        assert (tmp_path / f"{name}.pdf").read_bytes()[:4] == b"%PDF"


def test_tendon_groups():
    from tot.plotting import tendon_groups

    p2 = tot.load_spec(PROBLEMS / "plant2.yaml")
    groups = tendon_groups([t.name for t in p2.tendons])
    assert len(groups) == 10 and sum(map(len, groups.values())) == 30 and groups["v1"] == [0, 1, 2]
    assert list(tendon_groups(["t1", "t2"])) == ["t1", "t2"]


def test_animate_default_problem_gif(tmp_path, capsys):
    """The default problem's GIF end to end (spec -> solve -> GIF), few frames; < 20 s."""
    t0 = time.perf_counter()
    rc = main(["animate", "--out", str(tmp_path), "--frames", "12", "--grid", "60"])
    elapsed = time.perf_counter() - t0
    assert rc == 0
    gif = tmp_path / "animation.gif"
    from PIL import Image

    im = Image.open(gif)
    assert im.format == "GIF" and im.n_frames >= 10
    assert elapsed < 20.0, f"GIF took {elapsed:.1f} s"


def test_animate_result_dir_3d(tmp_path):
    """From a 'tot solve' directory, a non-planar plant (3D axes), and from Python."""
    from tot.plots.animation import Scene, draw

    rc = main(["solve", str(PROBLEMS / "plant1.yaml"), "--solver", "reachability", "--grid", "30",
               "--out", str(tmp_path), "--no-plots"])
    assert rc == 0
    assert main(["animate", str(tmp_path), "--frames", "4"]) == 0
    assert (tmp_path / "animation.gif").stat().st_size > 1000
    p2 = tot.Problem.from_file(PROBLEMS / "plant2.yaml")
    sc = Scene(p2)
    assert not sc.planar(sc.nodes(p2.q0[None])) and len(sc.bars) == 6 and len(sc.lines) == 30
    fig = draw(p2, tensions=np.full(30, 50.0))
    assert any(ax.name == "3d" for ax in fig.axes)


def test_documented_names_are_the_plots_package():
    """tot.plotting, tot.plotting_saturation and tot.animate (README) are tot.plots' functions."""
    from tot import plotting, plotting_saturation
    from tot.plots import animation, saturation, solve

    assert plotting.phase_plane is solve.phase_plane and plotting.tendon_groups is solve.tendon_groups
    assert plotting_saturation.one_dof is saturation.one_dof and plotting_saturation.fig3 is saturation.fig3
    assert tot.animate is animation.animate
