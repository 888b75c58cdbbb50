"""Hostile and malformed specs (issue 10, "Crashes and hangs on input"): each one ends in a
SpecError with one line per error naming the key, within seconds, never another exception.
The inputs are generated here, small."""
from __future__ import annotations

import copy
import time
from pathlib import Path

import pytest
import yaml

from tot.errors import SpecError, TotError
from tot.problem import Problem
from tot.spec import MAX_FILE_BYTES, load_spec, load_text, parse_spec

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
BASE = yaml.safe_load((PROBLEMS / "fig2_system2.yaml").read_text())


def mutated(f) -> dict:
    d = copy.deepcopy(BASE)
    f(d)
    return d


def bar(d):
    return d["bodies"][0]["bars"][0]


def _bomb(levels: int = 10) -> str:
    text = "a: &a [x, x, x, x, x, x, x, x, x]\n"
    for i in range(1, levels):
        prev, cur = chr(96 + i), chr(97 + i)
        text += f"{cur}: &{cur} [" + ", ".join([f"*{prev}"] * 9) + "]\n"
    return text


# id: (file bytes, or a dict for parse_spec + Problem.from_spec) -> words the message must hold
TEXT_CASES = {
    "non-utf8": (b"name: caf\xe9\n", ["not UTF-8", "line 1"]),
    "deep-flow-nesting": (b"name: x\nq0: " + b"[" * 1000 + b"]" * 1000, ["nest"]),
    "deep-block-nesting": ("".join("  " * i + f"k{i}:\n" for i in range(200)).encode(), ["nest"]),
    "400-digit-int": (yaml.safe_dump(BASE).replace("mass: 1.0", "mass: " + "9" * 400).encode(),
                      ["line", "400 digits"]),
    "alias-bomb": (_bomb().encode(), ["1,000,000 values"]),
    "recursive-alias": (b"name: &a [*a]\n", ["refers to itself"]),
    "duplicate-key": (b"name: a\ngravity: [0, 0, 0]\nname: b\n", ["line 3", "duplicate key 'name'"]),
    "set-tag": (yaml.safe_dump(BASE).replace("gravity:\n- 0\n- 0\n- 0", "gravity: !!set {0, 1, 2}").encode(),
                ["!!set", "not allowed"]),
    "python-tag": (b"name: !!python/object:os.system x\n", ["not allowed"]),
    "two-documents": (b"name: a\n---\nname: b\n", ["line 2", "another document"]),
    "empty": (b"", ["must be a YAML mapping"]),
}

DICT_CASES = {
    "huge-int-length": (lambda d: bar(d).update(length=10 ** 400), ["bodies.0.bars.0.length", "magnitude"]),
    "1e308-length": (lambda d: bar(d).update(length=1e308), ["bodies.0.bars.0.length", "magnitude"]),
    "1e308-gravity": (lambda d: d.update(gravity=[0, -1e308, 0]), ["gravity.1", "magnitude"]),
    "1e308-base": (lambda d: d["bodies"][0].update(base=[1e308, 0, 0]), ["bodies.0.base.0", "magnitude"]),
    "1e308-waypoints": (lambda d: d.update(path={"type": "waypoints", "q": [[0.5], [1e308]]}),
                        ["path.q.1.0", "magnitude"]),
    "1e308-anchor": (lambda d: d["anchors"][0].update(position=[1e308, 0, 0]), ["anchors.0.position.0"]),
    "fixed-fixed-tendon": (lambda d: (d["anchors"][0].update(position=[0, 0, 0]),
                                      d["tendons"][0].update(nodes=["left", "arm.base"])),
                           ["tendons.t1.nodes", "fixed"]),
    "50000-term-expression": (lambda d: d["path"].update(q=["+".join(["s"] * 50000)]), ["path.q.0", "2000"]),
    "power-tower": (lambda d: d["path"].update(q=["9**9**9*s"]), ["path.q.0", "overflows"]),
    "huge-list": (lambda d: d["path"].update(q=["[0]*10**8"]), ["path.q.0", "unsupported syntax"]),
    "string-constant": (lambda d: d["path"].update(q=["'abc' * s"]), ["path.q.0", "only numbers"]),
    "two-arguments": (lambda d: d["path"].update(q=["sin(s, s)"]), ["path.q.0", "one argument"]),
    "duplicate-tendon": (lambda d: d["tendons"][1].update(name="t1"), ["tendons.1.name", "duplicate tendon name"]),
    "duplicate-anchor": (lambda d: d["anchors"][1].update(name="left"), ["anchors.1.name", "duplicate"]),
    "null-name": (lambda d: d.update(name=None), ["name", "null"]),
    "null-number": (lambda d: bar(d).update(mass=None), ["bodies.0.bars.0.mass", "null"]),
}


def _check(exc: BaseException, words: list[str], lines: int = 1) -> None:
    msg = str(exc)
    assert isinstance(exc, (SpecError, TotError)), repr(exc)
    assert len(msg.splitlines()) == lines, msg
    assert len(msg) < 400 and "None" not in msg and "Value error" not in msg and "<top>" not in msg, msg
    for w in words:
        assert w in msg, msg


@pytest.mark.parametrize("raw, words", [pytest.param(*v, id=k) for k, v in TEXT_CASES.items()])
def test_hostile_file(tmp_path, raw, words):
    f = tmp_path / "bad.yaml"
    f.write_bytes(raw)
    t0 = time.perf_counter()
    with pytest.raises(SpecError) as info:
        Problem.from_spec(load_spec(f))
    assert time.perf_counter() - t0 < 5
    _check(info.value, words)


@pytest.mark.parametrize("mutate, words", [pytest.param(*v, id=k) for k, v in DICT_CASES.items()])
def test_hostile_values(mutate, words):
    t0 = time.perf_counter()
    with pytest.raises(SpecError) as info:
        Problem.from_spec(parse_spec(mutated(mutate)))
    assert time.perf_counter() - t0 < 5
    _check(info.value, words)


def test_file_size_limit(tmp_path):
    f = tmp_path / "big.yaml"
    with f.open("wb") as fh:
        fh.truncate(MAX_FILE_BYTES + 1)
    with pytest.raises(SpecError, match="MB limit"):
        load_spec(f)


def test_every_error_listed_one_per_line():
    d = mutated(lambda d: (d.update(gravity=[0, "x", 0], margin=5), bar(d).update(mass=-1)))
    with pytest.raises(SpecError) as info:
        parse_spec(d, "s.yaml")
    lines = str(info.value).splitlines()
    assert len(lines) == 3, lines
    assert all(ln.startswith("s.yaml: ") for ln in lines)
    assert {ln.split(": ")[1] for ln in lines} == {"gravity.1", "margin", "bodies.0.bars.0.mass"}


def test_big_spec_uses_libyaml(tmp_path):
    """Big specs (many waypoints) are parsed by libyaml (CSafeLoader, ~30x PyYAML's own)."""
    from tot.spec import load as spec_module

    if hasattr(yaml, "CSafeLoader"):
        assert issubclass(spec_module._SpecLoader, yaml.CSafeLoader)
    d = mutated(lambda d: d.update(path={"type": "waypoints", "q": [[0.5 + 1e-6 * k] for k in range(5000)]}))
    f = tmp_path / "big.yaml"
    f.write_text(yaml.safe_dump(d))
    t0 = time.perf_counter()
    spec = load_spec(f)
    assert len(spec.path.q) == 5000 and time.perf_counter() - t0 < 10


def test_aliases_and_dates_still_work():
    text = yaml.safe_dump({k: v for k, v in BASE.items() if k != "description"}) + "description: 2024-01-01\n"
    text = text.replace("bars:\n", "bars: &bars\n", 1)
    spec = parse_spec(load_text(text))
    assert spec.description == "2024-01-01"


def test_deep_python_data_is_a_spec_error():
    deep: list = []
    for _ in range(5000):
        deep = [deep]
    with pytest.raises(SpecError, match="nested deeper"):
        parse_spec(mutated(lambda d: d.update(q0=deep)))
