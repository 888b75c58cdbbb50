"""Regenerate the README's figures, docs/img/*.png, from the quick start (``tot solve`` on the
default problem, every solver), so they cannot go stale: ``python docs/img/make_figures.py``
(about a minute; ``--grid N`` for a quicker, coarser run). FIGURES are the files copied from the
run's output directory; any other image in docs/img is removed (nobody makes it).
tests/test_readme.py runs this at a small grid and checks the README shows only FIGURES."""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
FIGURES = ("phase_plane.png",)  # from tot_out/two_link_pulley/ of `tot solve`
IMAGES = (".png", ".gif", ".svg", ".jpg", ".jpeg", ".webp")


def make(out: Path = HERE, grid: int | None = None) -> list[Path]:
    """Run the quick start's ``tot solve`` into a temporary directory and copy FIGURES to
    ``out``; remove other images from ``out``. Returns the files written."""
    from tot.cli import main

    out = Path(out)
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        argv = ["solve", "--out", str(run), "-q"] + (["--grid", str(grid)] if grid else [])
        if main(argv) != 0:
            raise SystemExit(f"make_figures: tot {' '.join(argv)} failed")
        out.mkdir(parents=True, exist_ok=True)
        made = []
        for name in FIGURES:
            shutil.copyfile(run / name, out / name)
            made.append(out / name)
    for f in out.iterdir():
        if f.suffix.lower() in IMAGES and f.name not in FIGURES:
            f.unlink()
    return made


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, help="grid segments N (default: tot solve's, 1000)")
    ap.add_argument("--out", type=Path, default=HERE, help="directory (default docs/img)")
    a = ap.parse_args()
    for f in make(a.out, a.grid):
        print(f"wrote {f}", file=sys.stderr)
