"""Every command writes through tot/output.py (issues 29, 30): the user's directory of issue 30
is refused untouched, spec names never write outside tot_out/ (``../``, absolute, 150
characters, a NUL byte), a symlinked --out is followed, devices and FIFOs are written directly,
and ``tot smooth`` killed with SIGKILL at random moments leaves the previous or the new result."""
from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from tot.cli import main
from tot.output import MARKER, read_marker

ROOT = Path(__file__).resolve().parents[1]
SYS1 = ROOT / "problems" / "fig2_system1.yaml"

# small settings: each command finishes in about a second (load-free)
COMMANDS = {
    "solve": ["solve", "S", "--solver", "reachability", "--grid", "40", "--no-plots"],
    "saturation": ["saturation", "S", "--points", "5", "--theta", "0,0.5"],
    "model": ["model", "S", "--json", "m.json"],
    "smooth": ["smooth", "S", "--tension-rate", "2000", "--knots", "8", "--no-plots"],
    "simulate": ["simulate", "S", "--grid", "40", "--t-end", "0.05", "--controller", "open-loop", "--no-plots"],
    "sweep": ["sweep", "S", "--param", "margin=0.8:0.9:2", "--grid", "40", "--workers", "0", "--no-plots"],
    "animate": ["animate", "S", "--solver", "reachability", "--grid", "30", "--frames", "2"],
}
NAMES = {"dotdot": "../../escaped_dir", "absolute": "ABS", "long": "n" * 150, "nul": "a\0b"}


def _tree(root: Path) -> set:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _argv(cmd: str, spec: Path, *extra) -> list[str]:
    return [str(spec) if a == "S" else a for a in COMMANDS[cmd]] + ["-q", *extra]


@pytest.mark.parametrize("name", list(NAMES))
@pytest.mark.parametrize("cmd", list(COMMANDS))
def test_unsafe_spec_name_is_refused_before_any_write(cmd, name, tmp_path, monkeypatch, capsys):
    work = tmp_path / "a" / "b" / "work"
    work.mkdir(parents=True)
    d = yaml.safe_load(SYS1.read_text())
    d["name"] = str(tmp_path / "abs_escape") if NAMES[name] == "ABS" else NAMES[name]
    spec = tmp_path / "spec" / "s.yaml"
    spec.parent.mkdir()
    spec.write_text(yaml.safe_dump(d))
    before = _tree(tmp_path)
    monkeypatch.chdir(work)
    rc = main(_argv(cmd, spec))
    err = capsys.readouterr().err
    # issue 29: such names are refused at validation (one line, exit 2), nothing is written
    assert rc == 2 and err.count("\n") == 1 and "a name is 1 to 64 characters" in err, err
    assert _tree(tmp_path) == before


def test_papers_directory_of_issue_30_is_refused(tmp_path):
    """The exact case of issue 30: `tot solve ... --out papers` deleted all five files, exit 0."""
    papers = tmp_path / "papers"
    (papers / "figures").mkdir(parents=True)
    for f, text in (("thesis.pdf", "x"), ("notes.txt", "x"), ("data.csv", "a,b"), ("config.json", "{}"),
                    ("figures/plot.png", "x")):
        (papers / f).write_text(text + "\n")
    snapshot = {p: p.read_bytes() for p in papers.rglob("*") if p.is_file()}
    proc = subprocess.run([sys.executable, "-m", "tot.cli", "solve", str(SYS1), "--solver", "reachability",
                           "--grid", "100", "--out", "papers"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "papers is not empty and has no tot marker" in proc.stderr
    assert {p: p.read_bytes() for p in papers.rglob("*") if p.is_file()} == snapshot
    assert sorted(p.name for p in tmp_path.iterdir()) == ["papers"]


@pytest.mark.parametrize("cmd", ["solve", "saturation", "smooth", "simulate", "sweep", "animate"])
def test_every_command_refuses_a_user_directory_before_work(cmd, tmp_path, monkeypatch, capsys):
    import tot.solvers.base as base

    monkeypatch.setattr(base.Solver, "solve", lambda *a, **k: pytest.fail("solved before checking --out"))
    papers = tmp_path / "papers"
    papers.mkdir()
    (papers / "thesis.pdf").write_text("mine")
    assert main(_argv(cmd, SYS1, "--out", str(papers))) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no tot marker" in err
    assert [p.name for p in papers.iterdir()] == ["thesis.pdf"] and len(list(tmp_path.iterdir())) == 1


def test_commands_share_a_directory_each_replacing_its_own(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(_argv("solve", SYS1, "--out", str(out))) == 0
    assert main(_argv("smooth", SYS1, "--out", str(out))) == 0
    assert main(_argv("animate", SYS1, "--out", str(out))) == 0
    assert main(["animate", str(out), "--frames", "2", "-q"]) == 0  # from the result directory itself
    owners = read_marker(out)
    assert owners["summary.json"] == "solve" and owners["smooth.json"] == "smooth"
    assert owners["animation.gif"] == "animate"
    assert set(owners) | {MARKER} == {p.name for p in out.iterdir()}
    assert main(_argv("solve", SYS1, "--out", str(out), "--solver", "integrator")) == 0
    names = {p.name for p in out.iterdir()}
    assert "samples_integrator.npz" in names and "smooth.json" in names
    assert "animation.gif" not in names  # made from the previous solve: stale after a re-solve (issue 26)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_symlinked_out_followed_by_every_writer(tmp_path, capsys):
    real, link = tmp_path / "real", tmp_path / "link"
    link.symlink_to(real)
    for cmd in ("solve", "smooth", "solve"):
        assert main(_argv(cmd, SYS1, "--out", str(link))) == 0
    assert link.is_symlink() and (real / "summary.json").exists() and (real / "smooth.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]  # no .tot-*.tmp anywhere
    assert not [p for p in real.iterdir() if p.name.startswith(".tot-") and p.name != MARKER]


def test_json_to_a_fifo_and_to_devices(tmp_path, capsys):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()))
    reader.start()
    assert main(_argv("solve", SYS1, "--out", str(tmp_path / "o"), "--json", str(fifo))) == 0
    reader.join(30)
    assert json.loads(got[0])["results"][0]["status"] == "optimal" and stat.S_ISFIFO(os.lstat(fifo).st_mode)
    try:  # private copies of /dev/null and /dev/full: the machine's own are never the target
        os.mknod(tmp_path / "null", 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        os.mknod(tmp_path / "full", 0o666 | stat.S_IFCHR, os.makedev(1, 7))
    except OSError as err:
        pytest.skip(f"cannot mknod here ({err})")
    assert main(_argv("model", SYS1)[:2] + ["--json", str(tmp_path / "null"), "-q"]) == 0
    capsys.readouterr()
    assert main(_argv("smooth", SYS1, "--out", str(tmp_path / "o"), "--json", str(tmp_path / "full"))) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write" in err and "No space left on device" in err
    for dev in ("null", "full"):
        assert stat.S_ISCHR(os.lstat(tmp_path / dev).st_mode)
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


# ----------------------------------------------------------------------------- kill -9 (issue 29)

DRIVER = r'''
import json, os, random, signal, sys, time
import numpy as np
from tot.cli import main

spec, out, trials, seed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
RATES = (2000, 2500, 3000)
args = lambda rate: ["smooth", spec, "--tension-rate", str(rate), "--knots", "8", "--no-plots", "--out", out, "-q"]

def state():
    """The directory is one whole run: every entry listed in the marker and present, smooth.json
    and both sample files readable to the end, the samples' duration that of smooth.json."""
    from tot.output import read_marker
    listed = read_marker(__import__("pathlib").Path(out))
    names = set(os.listdir(out)) - {".tot-output"}
    assert listed is not None and set(listed) == names, (listed, names)
    js = json.load(open(os.path.join(out, "smooth.json")))
    with np.load(os.path.join(out, "samples_smooth-spline.npz")) as z:
        arrays = {k: z[k] for k in z.files}  # reads and CRC-checks every member
    with np.load(os.path.join(out, "samples_reachability.npz")) as z:
        [z[k] for k in z.files]
    assert abs(arrays["time"][-1] - js["duration"]) <= 1e-9 * js["duration"], (arrays["time"][-1], js["duration"])
    return js["rate"]

def forked(rate):
    pid = os.fork()
    if pid == 0:
        os._exit(main(args(rate)))
    return pid

t0 = time.perf_counter(); assert main(args(RATES[0])) == 0; warm = time.perf_counter() - t0
t0 = time.perf_counter(); pid = forked(RATES[1]); os.waitpid(pid, 0); run = time.perf_counter() - t0
assert state() == RATES[1]
rng = random.Random(seed)
report = {"warm_s": warm, "run_s": run, "trials": []}
prev = RATES[1]
for k in range(trials):
    rate = RATES[k % 3]
    t = rng.uniform(0.3, 1.1) * run if k < trials - 1 else 3 * run  # the last one most likely finished
    pid = forked(rate)
    time.sleep(t)
    os.kill(pid, signal.SIGKILL)
    _, status = os.waitpid(pid, 0)
    now = state()
    killed = os.WIFSIGNALED(status)
    assert now in (prev, rate) and (killed or now == rate), (now, prev, rate, killed)
    report["trials"].append({"t": t, "killed": killed, "rate": rate, "prev": prev, "now": now})
    prev = now
assert main(args(RATES[2])) == 0 and state() == RATES[2]
report["left"] = sorted(os.listdir(os.path.dirname(out)))
print(json.dumps(report))
'''


def test_smooth_killed_at_random_moments_leaves_a_whole_result(tmp_path):
    """SIGKILL by PID of forked, warm `tot smooth` runs at 5 random moments (uniform over 0.3 to
    1.1 of a run) and one at 3 runs: each time OUT holds the previous whole result or the new one
    (the new one if the run finished), never a truncated sample file or a new smooth.json beside
    old samples (9 of 12 trials did before); the next run removes the staging directories of the
    killed ones. ~6 s (a cold run, then 7 forked ones)."""
    out = tmp_path / "o"
    proc = subprocess.run([sys.executable, "-c", DRIVER, str(SYS1), str(out), "6", "29"], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads(proc.stdout.splitlines()[-1])
    assert report["left"] == ["o"], report  # no .tot-*.tmp of the killed runs remains
    assert len(report["trials"]) == 6 and sum(t["killed"] for t in report["trials"]) >= 2, report
    print(report)


def test_study_writes_through_the_output_module(tmp_path, monkeypatch):
    """A study: its folder and each sweep's folder marked before any work, sweep names made safe
    (``../escape`` stays inside), a re-run resumes and replaces only the summary files."""
    from tot.sweep.study import run_study

    study = tmp_path / "st.yaml"
    study.write_text(yaml.safe_dump({
        "name": "../tiny", "grid": 40,
        "sweeps": [{"name": n, "spec": str(SYS1), "params": ["margin=0.8:0.9:2"]} for n in ("one", "../escape")]}))
    work = tmp_path / "w"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["sweep", "--study", str(study), "--workers", "0", "--no-plots", "-q"]) == 0
    out = work / "tot_out" / "studies" / "tiny"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["st.yaml", "w"]
    assert read_marker(out) == {"study.md": "study"}
    for sub in ("one", "escape"):
        owners = read_marker(out / sub)
        assert owners["table"] == owners["sweep.json"] == "sweep" and (out / sub / "results.csv").exists()
    parts = sorted(p.name for p in (out / "one" / "table").iterdir())
    r = run_study(study, out, workers=0, plots=False)
    assert r["out"] == str(out) and sorted(p.name for p in (out / "one" / "table").iterdir()) == parts  # resumed
    assert {p.name for p in out.iterdir()} == {MARKER, "study.md", "one", "escape"}
    papers = tmp_path / "papers"
    papers.mkdir()
    (papers / "thesis.pdf").write_text("mine")
    assert main(["sweep", "--study", str(study), "--workers", "0", "--out", str(papers), "-q"]) == 2
    assert [p.name for p in papers.iterdir()] == ["thesis.pdf"]


def test_sweep_store_removes_part_files_of_killed_runs(tmp_path):
    from tot.sweep.store import Store

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    table = tmp_path / "sw" / "table"
    Store(table)
    stale = table / f"_part-1.parquet.p{int(dead.stdout)}.0123abcd.tmp"
    live = table / f"_part-2.parquet.p{os.getppid()}.0123abcd.tmp"
    stale.write_text("half")
    live.write_text("being written")
    Store(table)
    assert sorted(p.name for p in table.iterdir()) == [live.name]
    assert read_marker(tmp_path / "sw") == {"table": "sweep"}


def test_spec_folder_refused_unless_tots_own(tmp_path, capsys):
    """A folder holding the user's spec is refused; tot's own output folder, whose spec.yaml is
    tot's copy, can be re-solved into (the spec is read before anything is replaced)."""
    mine = tmp_path / "mine"
    mine.mkdir()
    spec = mine / "s.yaml"
    spec.write_text(SYS1.read_text())
    assert main(_argv("solve", spec, "--out", str(mine))) == 2
    assert [p.name for p in mine.iterdir()] == ["s.yaml"]
    out = tmp_path / "o"
    assert main(_argv("solve", spec, "--out", str(out))) == 0
    assert main(_argv("solve", out / "spec.yaml", "--out", str(out))) == 0
    assert (out / "spec.yaml").read_text() == SYS1.read_text()


def test_json_to_stdout_on_a_full_device_is_one_line(tmp_path):
    """`tot model --json - > /dev/full` (the shell's redirect: the device is only opened)."""
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "tot.cli", "model", "--json", "-"], stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 1
    assert proc.stderr.splitlines()[-1] == "tot: --json: cannot write stdout (No space left on device)"
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
