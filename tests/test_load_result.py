"""tot.load_result checks what it reads (issue 30).

Before, a tampered summary.json (duration -1, spec.yaml swapped for another plant) loaded as if
nothing was wrong, and broken ones failed with a raw KeyError or TypeError. Now every case is a
SpecError in one line (``tot animate DIR``: exit 2), and tot's own results load unchanged.
"""
from __future__ import annotations

import copy
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

import tot
from tot.cli import main
from tot.errors import SpecError, TotError
from tot.saved import spec_digest
from tot.spec import load_spec

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPEC = PROBLEMS / "fig2_system2.yaml"
OTHER = PROBLEMS / "fig2_system1.yaml"  # another plant with the same n = 1, m = 2


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """A ``tot solve`` directory with the reachability (constant-a) and integrator (Hermite) results."""
    d = tmp_path_factory.mktemp("solved") / "out"
    for solver in ("reachability", "integrator"):
        assert main(["solve", str(SPEC), "--solver", solver, "--grid", "40", "--out", str(d / solver),
                     "--no-plots"]) == 0
    return d


@pytest.fixture
def copy_of(solved, tmp_path):
    def make(solver="reachability"):
        dst = tmp_path / solver
        shutil.copytree(solved / solver, dst)
        return dst
    return make


def _edit_summary(d: Path, fn) -> None:
    f = d / "summary.json"
    data = json.loads(f.read_text())
    fn(data)
    f.write_text(json.dumps(data))


def _refused(d: Path, match: str | None = None, solver=None) -> str:
    """The SpecError of loading d, one line; ``match`` searched in it without the directory
    (the test's tmp_path holds the test's name)."""
    with pytest.raises(SpecError) as err:
        tot.load_result(d, solver)
    msg = str(err.value)
    assert "\n" not in msg and len(msg) < 400 + len(str(d)), msg
    msg = msg.replace(str(d), "<dir>")
    assert match is None or re.search(match, msg), msg
    return msg


@pytest.mark.parametrize("solver", ["reachability", "integrator"])
def test_tot_results_load_and_match_the_solve(copy_of, solver):
    d = copy_of(solver)
    res = tot.load_result(d)
    ref = tot.solve(tot.Problem.from_file(SPEC), solver=solver, grid=40)
    assert res.solver == solver and res.duration == ref.duration and res.certificate.ok
    for k in ("s", "sdot", "sddot", "sddot_end", "time", "q", "tensions"):
        np.testing.assert_array_equal(getattr(res, k), getattr(ref, k))
    summary = json.loads((d / "summary.json").read_text())
    assert summary["problem"]["spec_sha256"] == spec_digest(load_spec(SPEC))  # the key written at solve time


@pytest.mark.parametrize("value", [-1.0, 0.0, None, 1e300])
def test_tampered_duration(copy_of, value):
    d = copy_of()
    _edit_summary(d, lambda s: s["results"][0].__setitem__("duration", value))
    _refused(d, "duration")


def test_scaled_duration_and_non_finite_numbers(copy_of):
    d = copy_of()
    _edit_summary(d, lambda s: s["results"][0].__setitem__("duration", s["results"][0]["duration"] * 0.5))
    _refused(d, "duration")
    text = (d / "summary.json").read_text()
    for const in ("NaN", "Infinity", "-Infinity"):
        data = json.loads(text)
        data["results"][0]["duration"] = "@@"
        (d / "summary.json").write_text(json.dumps(data).replace('"@@"', const))
        _refused(d, "not a number|not JSON")


def test_swapped_spec(copy_of):
    d = copy_of()
    shutil.copyfile(OTHER, d / "spec.yaml")
    _refused(d, "not the spec this result was solved for")


def test_swapped_spec_with_a_forged_digest(copy_of):
    """A swap that also rewrites the digest and the name is caught by the samples: system 1
    follows the same path (q, qdot, qddot agree), but its pulleys do not turn system 2's
    tensions into its torques."""
    d = copy_of()
    shutil.copyfile(OTHER, d / "spec.yaml")
    other = load_spec(OTHER)

    def forge(s):
        s["problem"].update(spec_sha256=spec_digest(other), name=other.name)
    _edit_summary(d, forge)
    _refused(d, "tensions do not produce the torques")


def test_same_plant_spec_edit_is_refused_but_comments_are_not(copy_of):
    d = copy_of()
    text = SPEC.read_text()
    (d / "spec.yaml").write_text("# a comment\n" + text)  # the same spec: loads
    tot.load_result(d)
    data = yaml.safe_load(text)
    data["margin"] = 0.5
    (d / "spec.yaml").write_text(yaml.safe_dump(data))
    _refused(d, "not the spec this result was solved for")


@pytest.mark.parametrize("path", [("problem",), ("results",), ("problem", "spec_sha256"), ("problem", "n"),
                                  ("problem", "m"), ("problem", "tendons"), ("results", 0, "duration"),
                                  ("results", 0, "grid"), ("results", 0, "status"), ("results", 0, "solver"),
                                  ("results", 0, "certificate"), ("results", 0, "certificate", "ok"),
                                  ("results", 0, "allocation")])
def test_missing_key(copy_of, path):
    d = copy_of()

    def drop(s):
        node = s
        for k in path[:-1]:
            node = node[k]
        del node[path[-1]]
    _edit_summary(d, drop)
    msg = _refused(d)
    assert f"{'.'.join(map(str, path))}: required key missing" in msg, msg


@pytest.mark.parametrize("path,value", [(("results", 0, "grid"), "40"), (("results", 0, "grid"), 40.0),
                                        (("results", 0, "duration"), "0.25"), (("results", 0, "duration"), True),
                                        (("results", 0, "certificate", "ok"), "yes"),
                                        (("results", 0, "certificate", "max_violation"), "0"),
                                        (("results", 0, "certificate", "samples"), 1.5),
                                        (("results", 0, "switch_point_details"), [{"s": "x"}]),
                                        (("results", 0, "solve_time_s"), [1]), (("results", 0), []),
                                        (("results",), {"0": 1}), (("problem", "n"), True),
                                        (("problem", "spec_sha256"), "abc"), (("problem", "tendons"), "t1 t2"),
                                        (("problem", "allocation"), "fastest"), ((), [1, 2])])
def test_wrong_types(copy_of, path, value):
    d = copy_of()
    f = d / "summary.json"
    data = json.loads(f.read_text())
    if path:
        node = data
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    else:
        data = value
    f.write_text(json.dumps(data))
    _refused(d)


def test_every_leaf_mutated_is_a_spec_error_or_loads(copy_of):
    """Each value of the summary deleted or replaced by null, a string, a bool, -1 or a list:
    SpecError (or TotError: no optimal result left), never another exception."""
    d = copy_of()
    f = d / "summary.json"
    original = json.loads(f.read_text())

    def leaves(node, path=()):
        if isinstance(node, dict):
            for k, v in node.items():
                yield from leaves(v, path + (k,))
        elif isinstance(node, list) and node:
            yield from leaves(node[0], path + (0,))
        else:
            yield path

    count = 0
    for path in leaves(original):
        if path[0] == "results" and path[2] not in ("solver", "allocation", "grid", "status", "duration",
                                                     "solve_time_s", "message", "switch_point_details",
                                                     "certificate"):
            continue  # the solver's extra diagnostics: free-form, not read
        for mutation in ("delete", None, "x", True, -1.0, []):
            data = copy.deepcopy(original)
            node = data
            for k in path[:-1]:
                node = node[k]
            if mutation == "delete":
                del node[path[-1]]
            else:
                node[path[-1]] = mutation
            f.write_text(json.dumps(data))
            try:
                tot.load_result(d)
            except (SpecError, TotError) as err:
                assert "\n" not in str(err)
            count += 1
    assert count > 100


def _truncate(d, frac):
    f = d / "samples_reachability.npz"
    raw = f.read_bytes()
    f.write_bytes(raw[:int(len(raw) * frac)])


def test_truncated_or_missing_samples(copy_of):
    d = copy_of()
    for frac in (0.5, 0.99, 0.0):
        _truncate(d, frac)
        _refused(d, "unreadable or truncated")
    (d / "samples_reachability.npz").unlink()
    _refused(d, "missing")


def _rewrite_npz(d: Path, fn, solver="reachability") -> None:
    f = d / f"samples_{solver}.npz"
    with np.load(f) as z:
        arrays = {k: z[k] for k in z.files}
    fn(arrays)
    np.savez(f, **arrays)


@pytest.mark.parametrize("edit,match", [
    (lambda a: a.pop("time"), "missing time"),
    (lambda a: a.__setitem__("extra", np.zeros(3)), "unexpected member"),
    (lambda a: a.__setitem__("q", np.zeros((len(a["s"]), 2))), "q has shape"),
    (lambda a: a.__setitem__("tensions", a["tensions"][:, :1]), "tensions has shape"),
    (lambda a: a.__setitem__("sddot", a["sddot"][:-1]), "sddot has shape"),
    (lambda a: a.__setitem__("s", a["s"].astype(np.float32)), "dtype"),
    (lambda a: a.__setitem__("q", a["q"].astype(object)), "dtype"),
    (lambda a: a["q"].__setitem__((3, 0), a["q"][3, 0] + 1e-4), "q is not that of the spec's path"),
    (lambda a: a["qddot"].__setitem__((3, 0), a["qddot"][3, 0] * 1.001), "qddot is not that"),
    (lambda a: a["tensions"].__setitem__((3, 0), a["tensions"][3, 0] + 0.01), "tensions do not produce"),
    (lambda a: a["time"].__setitem__(5, a["time"][5] * 1.001), "node times"),
    (lambda a: a["sdot"].__setitem__(5, a["sdot"][5] * 1.01), "node times"),
    (lambda a: a["tensions"].__setitem__((2, 1), np.nan), "not finite"),
    (lambda a: a["s"].__setitem__(2, a["s"][1]), "s must increase"),
])
def test_tampered_samples(copy_of, edit, match):
    d = copy_of()
    _rewrite_npz(d, edit)
    _refused(d, match)


def test_hermite_samples_tampered(copy_of):
    d = copy_of("integrator")
    _rewrite_npz(d, lambda a: a["sddot_end"].__setitem__(4, a["sddot_end"][4] + 0.5), "integrator")
    _refused(d, "node times")


def test_not_a_result_directory(tmp_path):
    _refused(tmp_path, "cannot read")
    (tmp_path / "summary.json").write_text("{not json")
    _refused(tmp_path, "not JSON")
    (tmp_path / "summary.json").write_text("")
    _refused(tmp_path, "not JSON")


def test_cli_animate_refuses_a_tampered_directory_in_one_line(copy_of, capsys):
    d = copy_of()
    _edit_summary(d, lambda s: s["results"][0].__setitem__("duration", -1))
    assert main(["animate", str(d), "--frames", "3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tot: error: ") and "results.0.duration" in err[0], err
    assert not (d / "animation.gif").exists()
