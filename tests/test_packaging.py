"""Every subpackage of tot ships in the wheel: pyproject's explicit package list names them all
(a missing one installs fine and fails only where the installed tot is imported, e.g. the notebooks)."""
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "tot").rglob("__init__.py")}
    assert found - listed == set()
