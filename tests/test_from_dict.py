"""tot.Problem.from_dict (issue 24): the same problem as Problem.from_file of the same spec, the
same validation (SpecError naming the key), and the README example runs."""
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

import tot
from tot.errors import SpecError

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", ["two_link_pulley", "plant1", "three_link_redundant"])
def test_equals_from_file(name):
    f = ROOT / "problems" / f"{name}.yaml"
    a, b = tot.Problem.from_file(f), tot.Problem.from_dict(yaml.safe_load(f.read_text()))
    assert a.spec == b.spec and repr(a) == repr(b)
    s = np.linspace(0, 1, 11)
    ca, cb = a.coeffs(s), b.coeffs(s)
    for key in ("q", "qs", "qss", "m_s", "c_s", "g_s", "G"):
        np.testing.assert_array_equal(getattr(ca, key), getattr(cb, key))


def test_same_solution():
    f = ROOT / "problems" / "two_link_pulley.yaml"
    ra = tot.solve(tot.Problem.from_file(f), solver="reachability", grid=100)
    rb = tot.solve(tot.Problem.from_dict(yaml.safe_load(f.read_text())), solver="reachability", grid=100)
    assert ra.certificate.ok and ra.duration == rb.duration


def test_errors_name_the_key():
    d = yaml.safe_load((ROOT / "problems" / "plant1.yaml").read_text())
    d["bodies"][0]["bars"][0]["mass"] = -1
    with pytest.raises(SpecError, match=r"^mine: bodies\.0\.bars\.0\.mass: Input should be greater than 0$"):
        tot.Problem.from_dict(d, "mine")
    with pytest.raises(SpecError, match="must be a YAML mapping"):
        tot.Problem.from_dict([1, 2])


def test_readme_example(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    code = next(b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "from_dict" in b)
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)  # noqa: S102 (the project's own README)
    assert ns["result"].status.value == "optimal" and ns["result"].certificate.ok
    assert (tmp_path / "phase_plane.png").stat().st_size > 10_000


def test_docs_example_is_the_yaml_example():
    text = (ROOT / "docs" / "spec.md").read_text()
    code = next(b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "from_dict" in b)
    ns: dict = {}
    exec(compile(code, "docs/spec.md", "exec"), ns)  # noqa: S102
    short = yaml.safe_load(re.findall(r"```yaml\n(.*?)```", text, re.S)[0])  # "A short example"
    b = tot.Problem.from_dict(short)
    assert ns["problem"].spec == b.spec.model_copy(update={"description": ""})
