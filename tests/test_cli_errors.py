"""``tot model BAD.yaml``: a bad spec exits with code 2 and one line on stderr, no traceback."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("tot.commands.model")

PROBLEMS_DIR = Path(__file__).resolve().parent.parent / "problems"


def plant1() -> dict:
    return yaml.safe_load((PROBLEMS_DIR / "plant1.yaml").read_text())


def run_model(path: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tot.cli", "model", str(path), *args],
                          capture_output=True, text=True, timeout=120)


def _with(mutate) -> str:
    data = plant1()
    mutate(data)
    return yaml.safe_dump(data)


def _set(path, value):
    def f(d):
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = value
    return f


BAD = {
    # id: (file text, words the one-line message must contain)
    "malformed-yaml": ("name: broken\nbodies: [\n  {type: chain\n", ["malformed YAML at line"]),
    "not-a-mapping": ("- 1\n- 2\n", ["must be a YAML mapping"]),
    "unknown-key": (_with(_set(("colour",), "red")), ["colour: unknown key"]),
    "non-positive-mass": (_with(_set(("bodies", 0, "bars", 0, "mass"), -1.0)), ["mass", "greater than 0"]),
    "zero-length": (_with(_set(("bodies", 1, "bars", 1, "length"), 0)), ["length", "greater than 0"]),
    "non-finite": ((PROBLEMS_DIR / "plant1.yaml").read_text().replace("[0, 0, -9.81]", "[0, 0, .inf]"),
                   ["gravity.2", "finite"]),
    "non-numeric": (_with(_set(("tendons", 0, "f_y"), "strong")), ["tendons.0.f_y"]),
    "missing-node": (_with(_set(("tendons", 0, "nodes"), ["arm1.base", "arm2.b9.tip"])),
                     ["tendons.t1.nodes", "unknown node 'arm2.b9.tip'"]),
    "q0-size": (_with(_set(("q0",), [1.0, 2.0])), ["q0: 2 values, expected 4"]),
    "limits-size": (_with(_set(("limits",), {"qdot": [1.0, 2.0, 3.0]})), ["limits.qdot: 3 values, expected 4"]),
}


@pytest.mark.parametrize("text, words", [pytest.param(*v, id=k) for k, v in BAD.items()])
def test_bad_spec_exit_2_one_line(tmp_path, text, words):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    res = run_model(f)
    assert res.returncode == 2, res.stderr
    err = res.stderr.strip()
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("tot: error: ")
    for w in words:
        assert w in err, err


def test_missing_file_exit_2(tmp_path):
    res = run_model(tmp_path / "nope.yaml")
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1 and "cannot read" in res.stderr


def test_bad_q_flag_exit_2():
    res = run_model(PROBLEMS_DIR / "plant1.yaml", "--q", "1,2")
    assert res.returncode == 2
    assert res.stderr.strip() == "tot: error: --q: expected 4 values, got 2"


def test_good_spec_exit_0():
    res = run_model(PROBLEMS_DIR / "plant1.yaml")
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""


def test_ragged_waypoints_exit_2(tmp_path):
    f = tmp_path / "ragged.yaml"
    f.write_text(_with(_set(("path",), {"type": "waypoints", "q": [[0, 0, 0, 0], [1, 1, 1]]})))
    res = run_model(f)
    assert res.returncode == 2 and "Traceback" not in res.stderr


def test_single_tendon_plant_exit_0(tmp_path):
    spec = {
        "name": "one_tendon", "gravity": [0, 0, 0],
        "bodies": [{"type": "chain", "name": "s", "base": [0, 0, 0], "planar": False,
                    "bars": [{"name": "bar", "length": 1.0, "mass": 1.0}]}],
        "anchors": [{"name": "A", "position": [-1, 0.3, 0.5]}],
        "tendon_defaults": {"f_y": 50},
        "tendons": [{"name": "t1", "nodes": ["A", "s.bar.tip"]}],
        "q0": [0.3, 0.2],
    }
    f = tmp_path / "one.yaml"
    f.write_text(yaml.safe_dump(spec))
    res = run_model(f)
    assert res.returncode == 0, res.stderr
