"""Where results go: checked before any work, written all together or not at all.

Every command that writes files goes through this module (``tot solve``, ``tot saturation``,
``tot model --json`` today; ``tot smooth``, ``tot simulate``, ``tot sweep`` should too)::

    from tot.output import JsonTarget, OutputDir, safe_name

    out = OutputDir(args.out, default=Path("tot_out") / safe_name(spec.name))  # checks now
    js = JsonTarget(args.json)                  # "-" means stdout; checks now
    ...                                         # the long part: solve, simulate, sweep
    with out.staging() as d:                    # a fresh, uniquely named directory beside the target
        write_json(d / "summary.json", payload) # write every file of the run into d
        np.savez_compressed(d / "samples.npz", ...)
    # leaving the block normally puts d in the target's place in one rename (the previous
    # run's files leave together); an exception (or kill -9) leaves the target untouched
    js.write(payload)
    print(f"results in {out.path}/")

Rules it enforces (each a SpecError, exit code 2, raised by the constructor, i.e. before solving):

- the target is not an existing file; the directory that will hold it can be created and
  written to (read-only file systems, a file in the way, no permission);
- ``--json``: not a directory, its directory exists and is writable.

An existing target directory that holds only tot output (files listed in its ``.tot-output``
marker, .json/.npz/.png/.csv/.txt files and folders of such files) is replaced as a whole in one
rename (an atomic exchange on Linux). A directory shared with other files (the current
directory, a folder holding the spec) is never swapped away: the run's files are moved in one
by one (never over a file of the user's that the previous run did not write, such as their
spec.yaml) and the files the previous run listed in its marker and this run did not write are
removed (so no stale samples or plots remain), the marker last.

Temporary names are unique (``tempfile``), so concurrent runs on one ``--out`` never collide:
each run's files stay together and the last run to finish wins. ``safe_name`` turns a spec's
``name`` into one harmless path component, so a name like ``../../x`` or ``/etc`` cannot
write outside the output directory.
"""
from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

from .errors import SpecError

MARKER = ".tot-output"
OUTPUT_SUFFIXES = (".json", ".npz", ".png", ".csv", ".txt", ".svg", ".pdf")
_NAME_MAX = 80


def safe_name(name: str, fallback: str = "problem") -> str:
    """One path component from a spec name: [A-Za-z0-9._-] only, no leading dots, <= 80 chars."""
    s = re.sub(r"[^A-Za-z0-9._-]+", "_", str(name)).strip("._-")[:_NAME_MAX].rstrip("._-")
    return s or fallback


def umask_mode(mode: int = 0o777) -> int:
    """``mode`` minus the process umask (tempfile creates 0700 dirs / 0600 files)."""
    mask = os.umask(0)
    os.umask(mask)
    return mode & ~mask


def _probe_dir(d: Path) -> str | None:
    """None if a directory can be created inside d, else the reason."""
    try:
        t = tempfile.mkdtemp(prefix=".tot-probe-", dir=d)
        os.rmdir(t)
        return None
    except OSError as err:
        return err.strerror or type(err).__name__


def _looks_like_output(d: Path, depth: int = 0) -> bool:
    try:
        entries = list(os.scandir(d))
    except OSError:
        return False
    listed: set = set()
    if any(e.name == MARKER for e in entries):
        with contextlib.suppress(OSError, ValueError, TypeError, AttributeError):
            listed = set(json.loads((d / MARKER).read_text()).get("files", []))
    for e in entries:
        if e.name.startswith(".tot-") or e.name in listed:
            continue
        if e.is_dir(follow_symlinks=False):
            if depth >= 2 or not _looks_like_output(Path(e.path), depth + 1):
                return False
        elif not (e.is_file(follow_symlinks=False) and e.name.endswith(OUTPUT_SUFFIXES)):
            return False
    return True


class OutputDir:
    """A run's output directory: validated at construction, filled through ``staging()``."""

    def __init__(self, path: str | os.PathLike | None, default: str | os.PathLike | None = None,
                 flag: str = "--out"):
        if path is None and default is None:
            raise ValueError("OutputDir needs a path or a default")
        self.flag = flag
        self.path = Path(path if path is not None else default)
        p = self.path
        self.merge = False  # True: update a shared directory file by file
        if p.exists() or p.is_symlink():
            if not p.is_dir():
                raise SpecError(f"{flag}: {p} exists and is not a directory")
            if not os.access(p, os.W_OK | os.X_OK):
                raise SpecError(f"{flag}: {p} is not writable")
            self.merge = p.resolve() in (Path.cwd().resolve(), *Path.cwd().resolve().parents) \
                or not _looks_like_output(p)
        if self.merge:
            why = _probe_dir(p)
            if why:
                raise SpecError(f"{flag}: cannot write in {p} ({why})")
            return
        parent = p.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise SpecError(f"{flag}: cannot create {parent} ({err.strerror or type(err).__name__})") from None
        if not parent.is_dir():
            raise SpecError(f"{flag}: {parent} is not a directory")
        why = _probe_dir(parent)
        if why:
            raise SpecError(f"{flag}: cannot write in {parent} ({why})")

    @contextlib.contextmanager
    def staging(self):
        """Yield a fresh temporary directory beside the target; commit it on normal exit."""
        where = self.path if self.merge else self.path.parent
        _remove_orphans(where)
        tmp = Path(tempfile.mkdtemp(prefix=f".tot-{_tag(self.path.name)}.p{os.getpid()}.", suffix=".tmp", dir=where))
        try:
            os.chmod(tmp, umask_mode(0o777))
            yield tmp
            files = sorted(x.name for x in tmp.iterdir())
            if self.merge:
                self._merge(tmp, files)
            else:
                (tmp / MARKER).write_text(_marker(files))
                self._commit(tmp)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def _merge(self, tmp: Path, files: list[str]) -> None:
        """A directory shared with other files: move ours in one by one, then drop the files the
        previous run listed in its marker that this run did not write, then write the marker."""
        target = self.path
        try:
            previous = json.loads((target / MARKER).read_text()).get("files", [])
        except (OSError, ValueError, AttributeError):
            previous = []
        moved = []
        for name in files:
            dest = target / name
            if (dest.exists() or dest.is_symlink()) and name not in previous and not name.endswith(OUTPUT_SUFFIXES):
                continue  # a file of the user's (e.g. their spec.yaml): never overwritten
            if dest.is_dir() and not dest.is_symlink():
                shutil.rmtree(dest, ignore_errors=True)
            os.replace(tmp / name, dest)
            moved.append(name)
        for name in previous:
            if (isinstance(name, str) and name not in files and "/" not in name and os.sep not in name
                    and name not in ("", ".", "..", MARKER)):
                stale = target / name
                if stale.is_dir() and not stale.is_symlink():
                    shutil.rmtree(stale, ignore_errors=True)
                elif stale.name.endswith(OUTPUT_SUFFIXES):
                    with contextlib.suppress(OSError):
                        stale.unlink()
        fd, name = tempfile.mkstemp(prefix=".tot-marker.", dir=target)
        with os.fdopen(fd, "w") as fh:
            fh.write(_marker(moved))
        os.replace(name, target / MARKER)

    def _commit(self, tmp: Path) -> None:
        target = self.path
        for _ in range(50):
            if not (target.exists() or target.is_symlink()):
                try:
                    os.rename(tmp, target)  # onto nothing (or an empty directory)
                    return
                except OSError as err:
                    if err.errno not in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR, errno.EISDIR):
                        raise
                    continue  # someone else committed meanwhile: swap with theirs
            if _exchange(tmp, target):  # atomic: target now holds ours, tmp the old files
                return
            old = target.parent / f".tot-{_tag(target.name)}.p{os.getpid()}.{time.monotonic_ns()}.old"
            try:
                os.rename(target, old)
            except FileNotFoundError:
                continue
            try:
                os.rename(tmp, target)
                return
            except OSError:
                continue
            finally:
                shutil.rmtree(old, ignore_errors=True)
        raise OSError(f"could not move the results into {target}")


def _marker(files: list[str]) -> str:
    return json.dumps({"pid": os.getpid(), "time": time.time(), "argv": sys.argv[1:], "files": files})


def _tag(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "_", name[:40])


def _remove_orphans(where: Path) -> None:
    """Delete staging directories left by killed runs (``.tot-<name>.<pid>.<random>.tmp`` whose
    process is gone), so a kill -9 leaves no litter beyond the next run."""
    with contextlib.suppress(OSError):
        for e in os.scandir(where):
            parts = e.name.split(".")  # '', 'tot-<tag>', 'p<pid>', <random>, 'tmp' | 'old'
            if not (len(parts) == 5 and parts[1].startswith("tot-") and parts[4] in ("tmp", "old")
                    and re.fullmatch(r"p\d+", parts[2]) and e.is_dir(follow_symlinks=False)):
                continue
            pid = int(parts[2][1:])
            if pid == os.getpid():
                continue
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                shutil.rmtree(e.path, ignore_errors=True)
            except OSError:
                pass


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2 RENAME_EXCHANGE); False if unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    AT_FDCWD, RENAME_EXCHANGE = -100, 2
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    rc = fn(AT_FDCWD, os.fsencode(a), AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE)
    return rc == 0


class JsonTarget:
    """``--json FILE``: validated at construction; ``-`` writes to stdout."""

    def __init__(self, path: str | None, flag: str = "--json"):
        self.flag = flag
        self.stdout = path == "-"
        self.path = None if path is None or self.stdout else Path(path)
        p = self.path
        if p is None:
            return
        if p.is_dir():
            raise SpecError(f"{flag}: {p} is a directory; give a file name")
        parent = p.parent
        if not parent.is_dir():
            raise SpecError(f"{flag}: directory {parent} does not exist")
        why = _probe_dir(parent)
        if why or not os.access(parent, os.W_OK):
            raise SpecError(f"{flag}: cannot write in {parent} ({why or 'permission denied'})")
        if p.exists() and not os.access(p, os.W_OK):
            raise SpecError(f"{flag}: {p} is not writable")

    def __bool__(self) -> bool:
        return self.stdout or self.path is not None

    def write(self, payload: dict) -> None:
        from .result import write_json

        if self.stdout:
            sys.stdout.write(json.dumps(payload, indent=2) + "\n")
            sys.stdout.flush()
        elif self.path is not None:
            write_json(self.path, payload)
