"""Property test (issue 10): mutated and hostile specs end in a valid Problem or in a
SpecError / TotError whose message is one line per error, each naming a key, quickly; never
another exception, a hang or a message echoing the input.

Mutations start from the small shipped problems (generated here, in-process through
parse_spec / Problem.from_spec); a handful go through the `tot model` subprocess at the end.
Case counts: 200 data-level + 100 text-level examples (derandomized, so the suite is stable).
"""
from __future__ import annotations

import copy
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from tot.errors import SpecError, TotError  # noqa: E402
from tot.problem import Problem  # noqa: E402
from tot.spec import load_text, parse_spec  # noqa: E402

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
# two_link_pulley is left out: its task path takes seconds to invert (it is solved elsewhere)
BASES = {n: yaml.safe_load((PROBLEMS / f"{n}.yaml").read_text())
         for n in ("fig2_system1", "fig2_system2", "singular_switch", "tangent_switch", "plant1", "robot6_vel_acc")}
SETTINGS = dict(deadline=None, derandomize=True, suppress_health_check=list(HealthCheck), database=None)

expr = st.recursive(
    st.sampled_from(["s", "pi", "1", "0.5", "2", "1e6", "0", "10"]),
    lambda e: st.one_of(
        st.tuples(e, st.sampled_from(["+", "-", "*", "/", "**", "^"]), e).map(lambda t: f"({t[0]}{t[1]}{t[2]})"),
        st.tuples(st.sampled_from(["sin", "cos", "exp", "log", "sqrt", "tan", "acos", "abs", "foo"]), e)
        .map(lambda t: f"{t[0]}({t[1]})"),
        e.map(lambda x: f"-{x}")),
    max_leaves=6)
hostile = st.one_of(
    st.none(), st.booleans(), st.integers(-10 ** 450, 10 ** 450), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1, 1e308, -1e308, 5e-324, 10 ** 400, "", "x", "s", "1/(s - 0.5)", "9**9**9*s",
                     "[0]*10**8", "sin(s, s)", "'a'", ".inf", "arm.link.tip", "left", "chain", "free_bar",
                     "waypoints", "expression", "task", "clamped", "minmax", [], {}, [0], [0, 0, 0], [[0.5], [1.5]],
                     {"a": 1}, [[0.5], [0.5]], ["s"], ["s", "s"]]),
    st.text(max_size=12).filter(lambda x: "None" not in x),
    st.lists(st.floats(-3, 3), max_size=4), expr, st.lists(expr, min_size=1, max_size=3))


def all_paths(d, prefix=()):
    out = [prefix]
    items = d.items() if isinstance(d, dict) else enumerate(d) if isinstance(d, list) else ()
    for k, v in items:
        out += all_paths(v, prefix + (k,))
    return out


def get(d, path):
    for k in path:
        d = d[k]
    return d


@st.composite
def mutated_spec(draw):
    d = copy.deepcopy(BASES[draw(st.sampled_from(sorted(BASES)))])
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in all_paths(d) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent, key = get(d, path[:-1]), path[-1]
        op = draw(st.sampled_from(["replace", "replace", "replace", "delete", "unknown", "duplicate", "wrap",
                                   "scale", "swap"]))
        if op == "replace":
            parent[key] = draw(hostile)
        elif op == "delete":
            del parent[key]
        elif op == "unknown" and isinstance(parent, dict):
            parent[draw(st.sampled_from(["colour", "mass", "type", "nodes", "q", "bc", "s"]))] = draw(hostile)
        elif op == "duplicate" and isinstance(parent, list):
            parent.append(copy.deepcopy(parent[key]))
        elif op == "wrap":
            parent[key] = [parent[key]]
        elif op == "scale" and isinstance(parent[key], (int, float)) and not isinstance(parent[key], bool):
            parent[key] = parent[key] * draw(st.sampled_from([-1, 0, 1e6, 1e-9, 10 ** 300]))
        elif op == "swap":
            other = draw(st.sampled_from(paths))
            try:
                parent[key] = copy.deepcopy(get(d, other))
            except (KeyError, IndexError, TypeError):
                pass
    return d


def check_error(err: BaseException) -> None:
    assert isinstance(err, (SpecError, TotError)), repr(err)
    msg = str(err)
    lines = msg.splitlines()
    assert lines and len(lines) <= 21, msg
    for ln in lines:
        assert ln.strip() and len(ln) < 400, ln
        assert "Traceback" not in ln and "<top>" not in ln and "Value error" not in ln and "None" not in ln, ln


def outcome(data, source="m.yaml") -> str:
    t0 = time.perf_counter()
    try:
        spec = parse_spec(data, source)
    except (SpecError, TotError) as err:
        check_error(err)
        return "spec error"
    try:
        Problem.from_spec(spec)
        result = "problem"
    except (SpecError, TotError) as err:
        check_error(err)
        result = "problem error"
    assert time.perf_counter() - t0 < 10
    return result


SEEN: dict[str, int] = {}


@settings(max_examples=200, **SETTINGS)
@given(mutated_spec())
def test_mutated_specs(data):
    r = outcome(data)
    SEEN[r] = SEEN.get(r, 0) + 1


def test_mutations_reach_every_stage():
    """The mutations exercise validation and model building, not only one of them."""
    if not SEEN:
        pytest.skip("run together with test_mutated_specs")
    print(f"\nmutated specs by outcome: {SEEN}")
    assert SEEN.get("spec error", 0) > 20 and SEEN.get("problem", 0) + SEEN.get("problem error", 0) > 10, SEEN


@st.composite
def mutated_text(draw):
    text = yaml.safe_dump(BASES[draw(st.sampled_from(sorted(BASES)))], sort_keys=False)
    lines = text.splitlines()
    for _ in range(draw(st.integers(1, 3))):
        k = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["dup", "tag", "anchor", "cut", "junk", "indent", "bomb", "drop"]))
        if op == "dup":
            lines.insert(k, lines[k])
        elif op == "tag":
            lines[k] = lines[k].replace(": ", ": " + draw(st.sampled_from(["!!set ", "!!binary ", "!!omap ", "!foo ",
                                                                         "!!python/name:os.system ", "!!float ",
                                                                         "!!str ", "!!timestamp "])), 1)
        elif op == "anchor" and ": " in lines[k]:
            lines[k] = lines[k].replace(": ", ": &x ", 1)
            lines.append(f"description: *{draw(st.sampled_from(['x', 'y']))}")
        elif op == "cut":
            lines = lines[:k]
        elif op == "junk":
            lines.insert(k, draw(st.text(max_size=10).filter(lambda x: "None" not in x)))
        elif op == "indent":
            lines[k] = "  " + lines[k]
        elif op == "bomb":
            lines += ["x0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"] + [
                f"x{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 8)]
        elif op == "drop" and lines:
            del lines[k]
    return "\n".join(lines) + "\n"


@settings(max_examples=100, **SETTINGS)
@given(mutated_text())
def test_mutated_yaml_text(text):
    t0 = time.perf_counter()
    try:
        data = load_text(text, "m.yaml")
    except (SpecError, TotError) as err:
        check_error(err)
        return
    outcome(data)
    assert time.perf_counter() - t0 < 10


CLI_CASES = {
    "alias-bomb": "name: x\n" + "".join(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10 if i else ["1"] * 10) + "]\n"
                                        for i in range(9)),
    "dup-key-and-set": "name: a\nname: b\ngravity: !!set {0, 1, 2}\n",
    "huge-and-nan": yaml.safe_dump({**BASES["fig2_system2"], "gravity": [0, 1e308, float("nan")], "margin": 10 ** 400}),
    "bad-expression": yaml.safe_dump({**BASES["fig2_system2"], "path": {"type": "expression", "q": ["9**9**9*s"]}}),
}


@pytest.mark.parametrize("text", list(CLI_CASES.values()), ids=list(CLI_CASES))
def test_hostile_through_cli(tmp_path, text):
    f = tmp_path / "h.yaml"
    f.write_text(text)
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "tot", "model", str(f)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and time.perf_counter() - t0 < 60
    lines = res.stderr.splitlines()
    assert lines and all(ln.startswith("tot: error: ") and len(ln) < 400 for ln in lines), res.stderr
