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

# Each command in two variants with different results (the second spec: fig2_system2 for model).
KILL = {
    "solve": (["--grid", "40"], ["--grid", "41"]),
    "saturation": (["--points", "5"], ["--points", "6"]),
    "model": ([], []),
    "smooth": (["--tension-rate", "2000"], ["--tension-rate", "2500"]),
    "simulate": (["--t-end", "0.05"], ["--t-end", "0.06"]),
    "sweep": (["--param", "margin=0.8:0.9:2"], ["--param", "margin=0.8:0.95:2"]),
    "animate": (["--frames", "2"], ["--frames", "3"]),
}

DRIVER = r"""
import hashlib, json, os, random, re, signal, sys, time
import numpy as np
from tot.cli import main
from tot.output import MARKER, read_marker

cfg = json.loads(sys.argv[1])
out, file_target = cfg["out"], cfg["file"]
parent = os.path.dirname(out)
stage = ".tot-" + re.sub(r"[^A-Za-z0-9_-]", "_", os.path.basename(out)) + ".p%d."  # tot.output's staging (not its probe)

def digest(path):
    # a content digest of one complete file; raises on a truncated one (JSON, npz members with
    # their CRC, parquet footer, PNG/GIF trailer, text ending in a newline)
    data = open(path, "rb").read()
    ext = os.path.splitext(path)[1]
    if ext == ".json":
        return hashlib.sha256(json.dumps(json.loads(data), sort_keys=True).encode()).hexdigest()
    if ext == ".npz":
        with np.load(path) as z:
            h = hashlib.sha256()
            for k in sorted(z.files):
                h.update(k.encode()); h.update(np.ascontiguousarray(z[k]).tobytes())
            return h.hexdigest()
    if ext == ".parquet":
        import pyarrow.parquet as pq
        return hashlib.sha256(repr(pq.read_table(path).to_pydict()).encode()).hexdigest()
    if ext == ".png":
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[-8:-4] == b"IEND", path
    elif ext == ".gif":
        assert data[:4] == b"GIF8" and data[-1:] == b";", path
    elif ext in (".csv", ".yaml", ".txt"):
        assert data.endswith(b"\n"), path
    return hashlib.sha256(data).hexdigest()

def state():
    # {entry: digest} of one whole result: every entry listed in the marker and complete
    if file_target:
        return {"file": digest(out)}
    listed = read_marker(__import__("pathlib").Path(out))
    names = set(os.listdir(out)) - {MARKER}
    assert listed is not None and set(listed) == names, (listed, names)
    fp = {}
    for root, dirs, files in os.walk(out):
        for f in files:
            rel = os.path.relpath(os.path.join(root, f), out)
            if rel != MARKER:
                key = re.sub(r"part-[0-9a-f-]+", "part-*", rel)  # sweep's table parts: random names
                fp.setdefault(key, []).append(digest(os.path.join(root, f)))
    return {k: tuple(sorted(v)) for k, v in fp.items()}

def forked(v):
    pid = os.fork()
    if pid == 0:
        os._exit(main(cfg["argv"][v]))
    return pid

def run(v):
    t0 = time.perf_counter(); pid = forked(v); _, st = os.waitpid(pid, 0)
    assert os.WIFEXITED(st) and os.WEXITSTATUS(st) == 0, st
    return time.perf_counter() - t0

assert main(cfg["argv"][0]) == 0  # cold: imports, compiled kernels
ref = [state(), None]
run_s = run(1); ref[1] = state()
run_s = min(run_s, run(0)); again = state()  # (the first forked run is the slower one)
# entries whose digest repeats between two whole runs of the same variant tell the runs apart
det = {k for k in ref[0] if again.get(k) == ref[0][k]}
assert ref[0].keys() == again.keys(), (ref[0].keys(), again.keys())

def which(fp):
    # the variants fp is a whole result of (every repeatable entry that of one run)
    return [v for v in (0, 1) if fp.keys() == ref[v].keys() and all(fp[k] == ref[v][k] for k in det)]

assert which(ref[0]) == [0] and which(ref[1]) == [1], "the two variants' results cannot be told apart"
rng = random.Random(cfg["seed"])
report = {"run_s": run_s, "repeatable": sorted(det), "trials": []}
prev = 0
for k in range(cfg["trials"]):
    new = 1 - prev
    # every other kill while the files are written: 0 to 30 ms after the staging entry (a
    # .tot-*.tmp beside OUT) appears; the others anywhere in a run; the last one most likely finishes
    t = rng.uniform(0.02, 1.0) * run_s if k % 2 or k == cfg["trials"] - 1 else rng.uniform(0.0, 0.03)
    t = 3 * run_s if k == cfg["trials"] - 1 else t
    pid = forked(new)
    t0 = time.perf_counter()
    if k % 2 == 0 and k < cfg["trials"] - 1:
        while time.perf_counter() - t0 < 5 * run_s and not any(
                n.startswith(stage % pid) for n in os.listdir(parent)):
            time.sleep(0.001)
    time.sleep(t)
    os.kill(pid, signal.SIGKILL)
    _, status = os.waitpid(pid, 0)
    killed = os.WIFSIGNALED(status)
    now = which(state())
    assert now in ([prev], [new]) and (killed or now == [new]), (k, now, prev, new, killed)
    litter = [n for n in os.listdir(parent) if n != os.path.basename(out)]  # the killed run's staging
    report["trials"].append({"t": round(t, 3), "killed": killed, "now": now[0], "litter": len(litter)})
    prev = now[0]
run(1 - prev)  # the next run removes what the killed ones left beside OUT
assert which(state()) == [1 - prev]
report["left"] = sorted(os.listdir(parent))
print(json.dumps(report))
"""


@pytest.mark.parametrize("cmd", list(KILL))
def test_command_killed_at_random_moments_leaves_a_whole_result(cmd, tmp_path):
    """Issue 29: SIGKILL by PID of forked, warm runs of each command at 10 random moments (uniform
    over 0.02 to 1 of a run, or 0 to 30 ms after its staging entry (.tot-o.p<pid>.*) appears: while it
    writes; the
    last at 3 runs), alternating two variants with different
    results: each time OUT holds the previous whole result or the new one (the new one if the run
    finished): every entry listed in the marker, every file complete (JSON, npz members, parquet,
    PNG/GIF trailers) and every entry that repeats between runs that of one run (never a mix);
    the next run removes the staging directories (for model --json, temporary files) of the
    killed ones. tot smooth left a truncated samples file beside a new smooth.json in 9 of 12
    trials before. ~5 to 15 s per command (a cold run, then 14 forked ones)."""
    spec2 = SYS1.parent / "fig2_system2.yaml"
    out = tmp_path / "p" / ("m.json" if cmd == "model" else "o")
    out.parent.mkdir()
    argv = []
    for v, extra in enumerate(KILL[cmd]):
        spec = spec2 if (cmd == "model" and v == 1) else SYS1
        base = [a for a in _argv(cmd, spec) if a != "m.json"]
        if cmd == "model":
            base = base[:base.index("--json") + 1] + [str(out)] + base[base.index("--json") + 1:]
        else:
            base += ["--out", str(out)]
        flags = {f for f in extra if f.startswith("--")}
        keep, skip = [], False
        for a in base:  # drop the default setting that the variant sets
            if skip:
                skip = False
                continue
            if a in flags:
                skip = True
                continue
            keep.append(a)
        argv.append(keep + extra)
    cfg = {"out": str(out), "file": cmd == "model", "argv": argv, "trials": 10, "seed": 29}
    proc = subprocess.run([sys.executable, "-c", DRIVER, json.dumps(cfg)], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads(proc.stdout.splitlines()[-1])
    assert report["left"] == [out.name], report  # no .tot-*.tmp of the killed runs remains
    assert len(report["trials"]) == 10 and sum(t["killed"] for t in report["trials"]) >= 1, report
    print(cmd, report)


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
