"""tot/output.py: a run's files appear together or not at all, locations checked before any work,
unique temporary names, names that cannot escape the output directory (issue 10); tot replaces
only what it wrote (.tot-output marker), devices and FIFOs written directly, symlinks followed
(issue 30)."""
from __future__ import annotations

import json
import os
import stat
import threading
from pathlib import Path

import pytest

from tot.errors import SpecError
from tot.output import MARKER, SIGNATURE, JsonTarget, OutputDir, read_marker, safe_name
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


# ----------------------------------------------------------------------------- whose directory (issue 30)

def _papers(root: Path) -> dict:
    """The user's directory of issue 30: only .pdf/.txt/.csv/.json/.png files, no marker."""
    files = {"thesis.pdf": "x\n", "notes.txt": "x\n", "data.csv": "a,b\n", "config.json": "{}\n",
             "figures/plot.png": "x\n"}
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return files


def _tree(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None) for p in sorted(root.rglob("*"))}


def test_unmarked_user_directory_is_refused_and_untouched(tmp_path):
    papers = tmp_path / "papers"
    papers.mkdir()
    _papers(papers)
    before = _tree(tmp_path)
    with pytest.raises(SpecError, match="not empty and has no tot marker") as err:
        OutputDir(papers)
    assert "\n" not in str(err.value)
    assert _tree(tmp_path) == before


def test_marked_directory_with_a_foreign_file_is_refused(tmp_path):
    target = tmp_path / "o"
    _run(OutputDir(target), {"summary.json": "1"})
    (target / "thesis.pdf").write_text("mine")
    with pytest.raises(SpecError, match="holds 'thesis.pdf', which tot did not write"):
        OutputDir(target)
    assert (target / "thesis.pdf").read_text() == "mine"


def test_directory_changed_during_the_run_is_not_swapped_away(tmp_path):
    target = tmp_path / "o"
    out = OutputDir(target)  # new: accepted
    with pytest.raises(SpecError, match="no tot marker"):
        with out.staging() as d:
            (d / "summary.json").write_text("new")
            target.mkdir()
            (target / "thesis.pdf").write_text("mine")  # the user's file appears meanwhile
    assert [p.name for p in target.iterdir()] == ["thesis.pdf"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_empty_and_new_directories_are_accepted(tmp_path):
    (tmp_path / "empty").mkdir()
    for name in ("empty", "new"):
        _run(OutputDir(tmp_path / name), {"summary.json": name})
        assert (tmp_path / name / "summary.json").read_text() == name
        assert read_marker(tmp_path / name) == {"summary.json": "tot"}


def test_current_directory_and_its_parents_are_refused(tmp_path, monkeypatch):
    work = tmp_path / "w"
    _run(OutputDir(work), {"summary.json": "1"})  # marked, yet the current directory
    monkeypatch.chdir(work)
    for p in (".", str(work), str(tmp_path), "./"):
        with pytest.raises(SpecError, match="current directory"):
            OutputDir(p)
    _run(OutputDir("sub"), {"summary.json": "2"})  # a new folder inside it is fine
    assert (work / "sub" / "summary.json").read_text() == "2"


def test_marker_is_a_cachedir_tag_like_signature(tmp_path):
    target = tmp_path / "o"
    _run(OutputDir(target, owner="solve"), {"summary.json": "1", "samples_a.npz": "a"})
    text = (target / MARKER).read_text()
    assert text.splitlines()[0] == SIGNATURE and "written by tot" in text
    assert json.loads(text.splitlines()[-1])["files"] == {"samples_a.npz": "solve", "summary.json": "solve"}


def test_garbage_marker_is_no_marker(tmp_path):
    target = tmp_path / "o"
    target.mkdir()
    (target / MARKER).write_text("hello")
    (target / "data.csv").write_text("a,b")
    with pytest.raises(SpecError, match="no tot marker"):
        OutputDir(target)


def test_older_tots_marker_and_a_bare_signature_are_honoured(tmp_path):
    old = tmp_path / "old"
    old.mkdir()
    (old / "summary.json").write_text("old")
    (old / MARKER).write_text(json.dumps({"pid": 1, "files": ["summary.json"]}))  # tot before issue 30
    _run(OutputDir(old, owner="solve"), {"samples_x.npz": "x"})
    assert sorted(p.name for p in old.iterdir()) == [MARKER, "samples_x.npz"]  # the old summary dropped
    adopted = tmp_path / "adopted"
    adopted.mkdir()
    (adopted / "results.csv").write_text("old")
    (adopted / MARKER).write_text(SIGNATURE + "\n")  # the user says: all of it is tot's
    _run(OutputDir(adopted, owner="solve"), {"summary.json": "1"})
    assert sorted(p.name for p in adopted.iterdir()) == [MARKER, "summary.json"]


def test_each_command_replaces_only_its_own_files(tmp_path):
    target = tmp_path / "o"
    _run(OutputDir(target, owner="solve"), {"summary.json": "1", "samples_reachability.npz": "a", "tensions.png": "t"})
    _run(OutputDir(target, owner="smooth"), {"smooth.json": "s", "samples_smooth-spline.npz": "b"})
    _run(OutputDir(target, owner="solve"), {"summary.json": "2"})  # fewer files this time
    assert sorted(p.name for p in target.iterdir()) == [MARKER, "samples_smooth-spline.npz", "smooth.json",
                                                        "summary.json"]
    assert (target / "summary.json").read_text() == "2" and (target / "smooth.json").read_text() == "s"
    assert read_marker(target) == {"summary.json": "solve", "smooth.json": "smooth",
                                   "samples_smooth-spline.npz": "smooth"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_kept_files_are_new_links_not_the_live_ones(tmp_path):
    """The kept entries are hard links in the staging directory: writing the new run never
    touches the live directory, and the previous files survive the exchange."""
    target = tmp_path / "o"
    _run(OutputDir(target, owner="solve"), {"summary.json": "1"})
    ino = (target / "summary.json").stat().st_ino
    with OutputDir(target, owner="animate").staging() as d:
        (d / "animation.gif").write_text("g")
        assert (target / "summary.json").read_text() == "1" and not (target / "animation.gif").exists()
    assert (target / "summary.json").stat().st_ino == ino and (target / "animation.gif").read_text() == "g"


def test_nested_tot_output_is_carried_over(tmp_path):
    outer, inner = tmp_path / "o", tmp_path / "o" / "sweep"
    _run(OutputDir(outer, owner="solve"), {"summary.json": "1"})
    OutputDir(inner, owner="sweep").claim(["table"])
    (inner / "table").mkdir()
    (inner / "table" / "part-1.parquet").write_text("p")
    _run(OutputDir(outer, owner="solve"), {"summary.json": "2"})
    assert (inner / "table" / "part-1.parquet").read_text() == "p"
    assert read_marker(inner) == {"table": "sweep"}


def test_claim_marks_the_folder_it_made(tmp_path):
    sweep = tmp_path / "tot_out" / "name" / "sweep"
    assert OutputDir(sweep, owner="sweep").claim(["table"]) == sweep
    assert read_marker(sweep) == {"table": "sweep"} and read_marker(sweep.parent) == {}
    _run(OutputDir(sweep.parent, owner="solve"), {"summary.json": "1"})  # tot solve accepts tot_out/name
    assert read_marker(sweep) == {"table": "sweep"}


def test_json_inside_out_is_listed(tmp_path):
    target = tmp_path / "o"
    _run(OutputDir(target, owner="solve"), {"summary.json": "1"})
    JsonTarget(str(target / "s.json")).write({"a": 1})
    _run(OutputDir(target, owner="solve"), {"summary.json": "2"})  # accepted, s.json kept
    assert json.loads((target / "s.json").read_text()) == {"a": 1}


# ----------------------------------------------------------------------------- symlinks (issue 30)

def test_symlinked_out_is_followed(tmp_path):
    real, link = tmp_path / "real", tmp_path / "link"
    _run(OutputDir(real), {"summary.json": "1"})
    link.symlink_to(real, target_is_directory=True)
    _run(OutputDir(link), {"summary.json": "2"})
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert (real / "summary.json").read_text() == "2"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]  # no .tot-*.tmp left
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "later")
    _run(OutputDir(dangling), {"summary.json": "3"})
    assert dangling.is_symlink() and (tmp_path / "later" / "summary.json").read_text() == "3"
    papers = tmp_path / "papers"
    papers.mkdir()
    _papers(papers)
    (tmp_path / "to_papers").symlink_to(papers)
    with pytest.raises(SpecError, match="no tot marker"):
        OutputDir(tmp_path / "to_papers")


def test_json_symlink_is_followed(tmp_path):
    real, link = tmp_path / "real.json", tmp_path / "link.json"
    real.write_text("{}")
    link.symlink_to(real)
    JsonTarget(str(link)).write({"a": 1})
    assert link.is_symlink() and json.loads(real.read_text()) == {"a": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "real.json"]


# ----------------------------------------------------------------------------- devices and FIFOs (issue 30)

def test_fifo_is_written_not_replaced(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()))
    reader.start()
    JsonTarget(str(fifo)).write({"a": 1})
    reader.join(10)
    assert json.loads(got[0]) == {"a": 1}
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


def _char_device(path: Path, minor: int) -> Path:
    """A private copy of /dev/null (1, 3) or /dev/full (1, 7) made with mknod (root only)."""
    try:
        os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, minor))
    except (PermissionError, OSError) as err:
        pytest.skip(f"cannot mknod here ({err})")
    return path


def test_char_devices_are_written_not_replaced(tmp_path):
    null = _char_device(tmp_path / "null", 3)
    full = _char_device(tmp_path / "full", 7)
    js = JsonTarget(str(null))
    js.write({"a": 1})
    write_json(null, {"b": 2})
    assert stat.S_ISCHR(os.lstat(null).st_mode)
    from tot.errors import TotError

    with pytest.raises(TotError, match="cannot write .*full .*No space left on device") as err:
        JsonTarget(str(full)).write({"a": "x" * 10000})
    assert "\n" not in str(err.value)
    assert stat.S_ISCHR(os.lstat(full).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full", "null"]
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)  # the machine's own is untouched


def test_stale_litter_removed_live_kept(tmp_path):
    import subprocess
    import sys

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    stale = tmp_path / f".tot-o.p{pid}.abc123.tmp"
    stale.mkdir()
    (stale / "summary.json").write_text("half")
    stale_file = tmp_path / f".tot-s_json.p{pid}.x1y2.tmp"  # a killed write_json
    stale_file.write_text("half")
    live = tmp_path / f".tot-o.p{os.getppid()}.abc123.tmp"  # a process that is alive
    live.mkdir()
    other = tmp_path / ".tot-o.pXX.abc.tmp"  # not tot's pattern: untouched
    other.mkdir()
    _run(OutputDir(tmp_path / "o"), {"summary.json": "1"})
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, other.name, "o"])


def test_killed_at_random_moments_of_commits_leaves_one_whole_run(tmp_path):
    """A child commits runs of 30 files (and keeps another command's file) as fast as it can;
    SIGKILL by PID at 12 random moments: every time the directory is one whole run, listed in
    its marker, the other command's file kept; the next run removes the killed staging. ~2 s."""
    import random
    import signal
    import subprocess
    import sys
    import time

    target = tmp_path / "o"
    _run(OutputDir(target, owner="smooth"), {"smooth.json": "s"})
    code = ("import sys; from tot.output import OutputDir\n"
            "k = 0\n"
            "while True:\n"
            "    k += 1\n"
            f"    with OutputDir({str(target)!r}, owner='solve').staging() as d:\n"
            "        for i in range(30):\n"
            "            (d / f'f{i}.txt').write_text(str(k) * 1000)\n")
    rng = random.Random(30)
    for trial in range(12):
        proc = subprocess.Popen([sys.executable, "-c", code])
        time.sleep(0.15 + rng.uniform(0.0, 0.3))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        listed = read_marker(target)
        names = {p.name for p in target.iterdir()} - {MARKER}
        assert set(listed) == names and (target / "smooth.json").read_text() == "s"
        texts = {(target / n).read_text() for n in names if n != "smooth.json"}
        assert len(texts) <= 1 and (not texts or len(names) == 31), (trial, sorted(names))
    _run(OutputDir(target, owner="solve"), {"summary.json": "whole"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]
    assert sorted(p.name for p in target.iterdir()) == [MARKER, "smooth.json", "summary.json"]


def test_a_re_solve_removes_the_animation_of_the_previous_solve(tmp_path):
    """Issue 26: a stale animation.gif survived a re-solve. The animation is made from the solve's
    result (DERIVED), so the next solve drops it; another command's files (smooth) stay."""
    target = tmp_path / "o"
    _run(OutputDir(target, owner="solve"), {"summary.json": "1"})
    _run(OutputDir(target, owner="animate"), {"animation.gif": "of 1"})
    _run(OutputDir(target, owner="smooth"), {"smooth.json": "s"})
    assert (target / "animation.gif").exists()
    _run(OutputDir(target, owner="smooth"), {"smooth.json": "s2"})  # smooth keeps the animation
    assert (target / "animation.gif").read_text() == "of 1"
    _run(OutputDir(target, owner="solve"), {"summary.json": "2"})
    names = sorted(p.name for p in target.iterdir())
    assert names == [MARKER, "smooth.json", "summary.json"], names
    assert set(read_marker(target)) == {"smooth.json", "summary.json"}
