"""tot/output.py: a run's files appear together or not at all, locations checked before any work,
unique temporary names, names that cannot escape the output directory (issue 10)."""
from __future__ import annotations

import json
import os
import threading
from pathlib import Path

import pytest

from tot.errors import SpecError
from tot.output import MARKER, JsonTarget, OutputDir, safe_name
from tot.result import write_json


def _run(out: OutputDir, files: dict[str, str], fail: bool = False) -> None:
    with out.staging() as d:
        for name, text in files.items():
            (d / name).write_text(text)
        if fail:
            raise RuntimeError("killed mid-write")


def test_outputs_replace_previous_run_as_a_whole(tmp_path):
    target = tmp_path / "o"
    _run(OutputDir(target), {"summary.json": "1", "samples_a.npz": "a", "phase_plane.png": "p"})
    _run(OutputDir(target), {"summary.json": "2"})  # fewer solvers / infeasible re-run
    assert sorted(p.name for p in target.iterdir()) == [MARKER, "summary.json"]
    assert (target / "summary.json").read_text() == "2"
    assert not [p for p in tmp_path.iterdir() if p.name != "o"]  # no temporary left behind


def test_a_crash_mid_write_leaves_the_previous_result(tmp_path):
    target = tmp_path / "o"
    _run(OutputDir(target), {"summary.json": "good", "samples_a.npz": "a"})
    with pytest.raises(RuntimeError):
        _run(OutputDir(target), {"summary.json": "new", "samples_a.npz": "trunc"}, fail=True)
    assert (target / "summary.json").read_text() == "good" and (target / "samples_a.npz").read_text() == "a"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def _race(job, workers: int = 4, repeats: int = 15) -> list:
    """job(k, i) for i < repeats in each of ``workers`` threads at once; the exceptions raised."""
    errors = []

    def worker(k):
        try:
            for i in range(repeats):
                job(k, i)
        except Exception as err:  # noqa: BLE001 - collected and asserted by the caller
            errors.append(err)

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(workers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return errors


def test_concurrent_runs_on_one_out_stay_whole(tmp_path):
    target = tmp_path / "o"
    errors = _race(lambda k, i: _run(OutputDir(target), {"summary.json": f"{k}-{i}", "samples.npz": f"{k}-{i}"}))
    assert not errors
    assert (target / "summary.json").read_text() == (target / "samples.npz").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_write_json_unique_temp_names(tmp_path):
    f = tmp_path / "s.json"
    errors = _race(lambda k, i: write_json(f, {"k": k, "i": i, "pad": "x" * 5000}), repeats=30)
    assert not errors and json.loads(f.read_text())["pad"] == "x" * 5000
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"]


def test_out_checked_before_work(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(SpecError, match="exists and is not a directory"):
        OutputDir(tmp_path / "file")
    with pytest.raises(SpecError, match="cannot create"):
        OutputDir(tmp_path / "file" / "sub" / "o")


def test_read_only_out(tmp_path, monkeypatch):
    target = tmp_path / "o"
    target.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == target else real(p, mode))
    with pytest.raises(SpecError, match="not writable"):
        OutputDir(target)


def test_shared_directory_is_updated_not_swapped(tmp_path):
    (tmp_path / "spec.yaml").write_text("mine")
    _run(OutputDir(tmp_path), {"summary.json": "1", "samples_a.npz": "a", "spec.yaml": "copy"})
    _run(OutputDir(tmp_path), {"summary.json": "2", "spec.yaml": "copy"})
    _run(OutputDir(tmp_path), {"summary.json": "2"})
    assert (tmp_path / "spec.yaml").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == [MARKER, "spec.yaml", "summary.json"]


@pytest.mark.parametrize("name, expected", [("../../escaped_dir", "escaped_dir"), ("/etc/passwd", "etc_passwd"),
                                            ("..", "problem"), ("", "problem"), ("a b/c", "a_b_c"),
                                            ("ok_name-1.2", "ok_name-1.2"), ("x" * 500, "x" * 80)])
def test_safe_name(name, expected):
    assert safe_name(name) == expected


def test_json_target_checked(tmp_path):
    with pytest.raises(SpecError, match="is a directory"):
        JsonTarget(str(tmp_path))
    with pytest.raises(SpecError, match="does not exist"):
        JsonTarget(str(tmp_path / "missing" / "s.json"))
    assert JsonTarget("-").stdout and not JsonTarget(None)


def test_staging_left_by_a_killed_run_is_removed(tmp_path):
    import subprocess
    import sys

    target = tmp_path / "o"
    code = ("import os; from tot.output import OutputDir\n"
            f"with OutputDir({str(target)!r}).staging() as d:\n"
            "    (d / 'summary.json').write_text('half')\n"
            "    os._exit(9)  # like kill -9: no cleanup\n")
    subprocess.run([sys.executable, "-c", code], timeout=60)
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]  # litter from the killed run
    assert not target.exists()
    _run(OutputDir(target), {"summary.json": "whole"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]
