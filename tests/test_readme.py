"""The README's figures are made by docs/img/make_figures.py (the quick start's own output), so
they cannot go stale: the README shows only images the script makes, docs/img holds no image
nobody makes, and the script runs (here at N = 60: ~20 s) and writes exactly its FIGURES."""
import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
IMG = ROOT / "docs" / "img"


def _script():
    spec = importlib.util.spec_from_file_location("make_figures", IMG / "make_figures.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _readme_images() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"!\[[^\]]*\]\(([^)\s]+)", text) + re.findall(r"<img[^>]*src=[\"']([^\"']+)", text)


def test_readme_shows_only_generated_images():
    mk = _script()
    shown = _readme_images()
    assert shown, "the README shows no figure (the check would pass vacuously)"
    assert sorted(shown) == sorted({f"docs/img/{f}" for f in mk.FIGURES}), shown
    kept = sorted(f.name for f in IMG.iterdir() if f.suffix.lower() in mk.IMAGES)
    assert kept == sorted(mk.FIGURES), kept  # no image in docs/img that nobody makes


def test_make_figures_runs(tmp_path):
    from PIL import Image

    mk = _script()
    (tmp_path / "stale.png").write_bytes(b"not made by the script")
    made = mk.make(tmp_path, grid=60)
    assert sorted(f.name for f in made) == sorted(mk.FIGURES)
    assert sorted(f.name for f in tmp_path.iterdir()) == sorted(mk.FIGURES)  # stale.png removed
    for f in made:
        with Image.open(f) as im:
            assert im.format == "PNG" and min(im.size) >= 400, im.size


def test_readme_links_resolve():
    """Every relative link of the README (docs, benchmarks, notebooks) names a file of the
    repository, so a newcomer following one never lands on a 404."""
    text = (ROOT / "README.md").read_text()
    links = [u.split("#")[0] for u in re.findall(r"\]\(([^)\s]+)\)", text)
             if not re.match(r"[a-z]+://|#|mailto:", u)]
    assert len(links) >= 5, links
    missing = [u for u in links if not (ROOT / u).exists()]
    assert not missing, missing
