"""Where results go: checked before any work, written all together or not at all, and only
ever replacing what tot itself wrote.

Every command that writes files goes through this module (solve, saturation, smooth, simulate,
sweep, animate; ``--json`` of every command)::

    from tot.output import JsonTarget, OutputDir, safe_name

    out = OutputDir(args.out, default=Path("tot_out") / safe_name(spec.name), owner="solve")  # checks now
    js = JsonTarget(args.json)                  # "-" means stdout; checks now
    ...                                         # the long part: solve, simulate, sweep
    with out.staging() as d:                    # a fresh, uniquely named directory beside the target
        write_json(d / "summary.json", payload) # write every file of the run into d
    # leaving the block normally puts d in the target's place in one atomic exchange; an
    # exception (or kill -9) leaves the target as it was
    js.write(payload)

**Whose directory.** A directory is tot's only if it carries tot's marker ``.tot-output`` (in
the spirit of CACHEDIR.TAG: a fixed first line, ``SIGNATURE``, then comments saying what it
means, then one JSON line listing every entry tot wrote there and which command wrote it).
``OutputDir`` accepts as target (else a one-line SpecError, exit 2, before any work):

- a path that does not exist (created), or an empty directory;
- a directory with tot's marker in which every entry is listed in the marker, or is itself a
  directory with tot's marker (a nested output, e.g. ``tot_out/<name>/sweep``, carried over).

A non-empty directory without the marker (``papers/`` holding a thesis), or a marked one that
also holds a file tot did not write, is refused, never emptied or merged into (as ``git clone``
refuses a non-empty destination). The current directory and its ancestors are always refused
(replacing them would pull the directory out from under the shell). The folder holding the spec
is refused unless it is a marked tot output (``tot solve tot_out/x/spec.yaml --out tot_out/x``
works: the spec is read before anything is replaced). A symlinked ``--out`` is followed: the
results replace the directory it points to (under the same rules), the link stays as it is.

**What a run replaces.** Each command owns the entries it wrote: a run replaces the previous
files of its own command (no stale samples or plots remain) and keeps those of the other
commands (``tot solve`` and ``tot smooth`` share ``tot_out/<name>/``). The new directory is
built beside the target (kept entries hard-linked into it, so the live directory is never
touched) and exchanged with it in one ``renameat2(RENAME_EXCHANGE)``: a kill -9 at any moment
leaves either the previous complete directory or the new one. Staging directories of killed
runs (``.tot-<name>.p<pid>.<random>.tmp`` whose process is gone) are removed by the next run
that writes beside them.

**Files.** ``write_text`` (and ``tot.result.write_json``) replaces a regular file atomically
(a temporary file beside it, fsync, rename; a symlink is followed) and writes a non-regular
target (``/dev/null``, ``/dev/stdout``, a FIFO) directly, never replacing it. Write errors
(``/dev/full``: no space) are one-line errors.

``safe_name`` turns a spec's ``name`` into one harmless path component (``../../x``, ``/etc``,
NUL bytes, 500 characters), the one rule for every command's default ``tot_out/<name>``.
"""
from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shutil
import stat
import sys
import tempfile
import time
from pathlib import Path

from .errors import SpecError, TotError

MARKER = ".tot-output"
SIGNATURE = "Signature: tot-output-directory 1"
MARKER_TEXT = (f"{SIGNATURE}\n"
               "# This directory was written by tot (time-optimal path following). The JSON line below\n"
               "# lists every entry tot wrote here and which command wrote it. A later tot run with this\n"
               "# directory as --out replaces its own command's entries and keeps the others; it refuses\n"
               "# the directory if it holds anything else. Without this file tot never replaces it.\n")
_NAME_MAX = 80
# outputs made from another command's: they go stale when that command writes again (an
# animation of the previous solve must not survive a re-solve)
DERIVED = {"solve": ("animate",)}
_LITTER = re.compile(r"\.tot-[A-Za-z0-9_-]*\.p(\d+)\.[A-Za-z0-9_]+\.(tmp|old)")


def safe_name(name: str, fallback: str = "problem") -> str:
    """One path component from a spec name: [A-Za-z0-9._-] only, no leading dots, <= 80 chars."""
    s = re.sub(r"[^A-Za-z0-9._-]+", "_", str(name)).strip("._-")[:_NAME_MAX].rstrip("._-")
    return s or fallback


def umask_mode(mode: int = 0o777) -> int:
    """``mode`` minus the process umask (tempfile creates 0700 dirs / 0600 files)."""
    mask = os.umask(0)
    os.umask(mask)
    return mode & ~mask


def _why(err: OSError) -> str:
    return err.strerror or type(err).__name__


def _probe_dir(d: Path) -> str | None:
    """None if a directory can be created inside d, else the reason. Named like a staging
    directory (pid and .tmp), so a probe a kill -9 left behind is litter the next run removes."""
    try:
        t = tempfile.mkdtemp(prefix=_temp_name("probe"), suffix=".tmp", dir=d)
        os.rmdir(t)
        return None
    except OSError as err:
        return _why(err)


def _tag(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "_", name[:40])


def _temp_name(name: str) -> str:
    return f".tot-{_tag(name)}.p{os.getpid()}."


# ----------------------------------------------------------------------------- the marker

def read_marker(d: Path) -> dict | None:
    """{name: owner} of a tot directory's marker (owner None: listed by an older tot, or a marker
    without a list, which claims everything in the directory: ``{"*": None}``); None: no marker."""
    try:
        with open(d / MARKER, "rb") as fh:
            text = fh.read(1 << 20).decode("utf-8", "replace")
    except OSError:
        return None
    if text.startswith(SIGNATURE):
        line = next((x for x in text.splitlines() if x.startswith("{")), None)
        try:
            files = json.loads(line)["files"] if line else None
        except (ValueError, KeyError, TypeError):
            files = None
        if isinstance(files, dict):
            return {str(k): (v if isinstance(v, str) else None) for k, v in files.items()}
        return {"*": None}
    try:  # the marker of tot before 0.x: a JSON object with a list of top-level names
        files = json.loads(text).get("files")
    except (ValueError, AttributeError):
        return None
    return {str(k): None for k in files} if isinstance(files, list) else None


def marker_text(files: dict) -> str:
    meta = {"files": files, "pid": os.getpid(), "time": time.time(), "argv": sys.argv[1:]}
    return MARKER_TEXT + json.dumps(meta) + "\n"


def _write_marker(d: Path, files: dict) -> None:
    write_text(d / MARKER, marker_text(files), sync=False)


# ----------------------------------------------------------------------------- files

def _is_special(p: Path) -> bool:
    try:
        return not stat.S_ISREG(os.stat(p).st_mode)
    except OSError:
        return False


def write_text(path: str | os.PathLike, text: str, sync: bool = True) -> None:
    """Replace a regular file atomically (a symlink is followed; concurrent writers never share a
    temporary name; the last to finish wins, each file whole); write a non-regular target
    (device, FIFO) directly. OSError on failure."""
    data = text.encode()
    if _is_special(Path(path)):
        with open(path, "wb") as fh:
            fh.write(data)
        return
    p = Path(os.path.realpath(path))
    _remove_litter(p.parent)
    fd, tmp = tempfile.mkstemp(prefix=_temp_name(p.name), suffix=".tmp", dir=p.parent)
    try:
        os.chmod(tmp, umask_mode(0o666))
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            if sync:
                os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _remove_litter(where: Path) -> None:
    """Delete what killed runs left in ``where``: staging directories and temporary files named
    ``.tot-<name>.p<pid>.<random>.tmp|old`` whose process is gone."""
    with contextlib.suppress(OSError):
        for e in os.scandir(where):
            m = _LITTER.fullmatch(e.name)
            if not m or int(m.group(1)) == os.getpid():
                continue
            try:
                os.kill(int(m.group(1)), 0)
                continue  # alive (or not ours to signal): leave it
            except ProcessLookupError:
                pass
            except OSError:
                continue
            if e.is_dir(follow_symlinks=False):
                shutil.rmtree(e.path, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    os.unlink(e.path)


# ----------------------------------------------------------------------------- directories

def _inspect(real: Path, flag: str, shown: Path) -> tuple[dict | None, list[str]]:
    """(owners, nested) of an acceptable target: owners None for a missing or empty directory,
    else {listed name: owner} of the entries present; nested: marked subdirectories not listed.
    SpecError for anything that is not tot's to replace."""
    if not os.path.lexists(real):
        return None, []
    if not real.is_dir():
        raise SpecError(f"{flag}: {shown} exists and is not a directory")
    try:
        names = [n for n in os.listdir(real) if n != MARKER and not _LITTER.fullmatch(n)]
    except OSError as err:
        raise SpecError(f"{flag}: cannot read {shown} ({_why(err)})") from None
    listed = read_marker(real)
    if listed is None:
        if not names and not (real / MARKER).exists():
            return None, []
        raise SpecError(f"{flag}: {shown} is not empty and has no tot marker ({MARKER}), so it is not "
                        "tot's to replace; give a new or empty directory")
    owners, nested = {}, []
    for n in sorted(names):
        if n in listed or "*" in listed:
            owners[n] = listed.get(n)
        elif (real / n).is_dir() and not (real / n).is_symlink() and read_marker(real / n) is not None:
            nested.append(n)
        else:
            raise SpecError(f"{flag}: {shown} holds {n!r}, which tot did not write (it is not in {MARKER}); "
                            "move it away or give another directory")
    return owners, nested


def _link_tree(src: Path, dst: Path) -> None:
    """dst as a copy of src made of hard links (a real copy where links are not possible)."""
    if src.is_symlink():
        os.symlink(os.readlink(src), dst)
    elif src.is_dir():
        os.mkdir(dst)
        for e in os.scandir(src):
            _link_tree(Path(e.path), dst / e.name)
    elif src.is_file():
        try:
            os.link(src, dst)
        except OSError:
            shutil.copy2(src, dst)


def _marker_id(d: Path):
    try:
        st = os.stat(d / MARKER)
        return st.st_ino, st.st_mtime_ns, st.st_size
    except OSError:
        return None


class OutputDir:
    """A run's output directory: validated at construction, filled through ``staging()``.

    ``owner``: the command writing (its previous entries are replaced, other commands' kept)."""

    def __init__(self, path: str | os.PathLike | None, default: str | os.PathLike | None = None,
                 flag: str = "--out", owner: str = "tot"):
        if path is None and default is None:
            raise ValueError("OutputDir needs a path or a default")
        self.flag, self.owner = flag, owner
        self.path = Path(path if path is not None else default)
        self.real = Path(os.path.realpath(self.path))  # a symlink is followed
        cwd = Path.cwd().resolve()
        if self.real == cwd or self.real in cwd.parents:
            raise SpecError(f"{flag}: {self.path} is the current directory or holds it; tot replaces its "
                            "output directory, so give a new one (e.g. tot_out/NAME)")
        _inspect(self.real, flag, self.path)
        self._new_parent = not os.path.lexists(self.real.parent)
        if os.path.lexists(self.real) and not os.access(self.real, os.W_OK | os.X_OK):
            raise SpecError(f"{flag}: {self.path} is not writable")
        base = self.real.parent  # created only when the results are written: nothing on failure
        while not os.path.lexists(base):
            base = base.parent
        if not base.is_dir():
            raise SpecError(f"{flag}: cannot create {self.path.parent} ({base} is not a directory)")
        why = _probe_dir(base)
        if why:
            raise SpecError(f"{flag}: cannot write in {base} ({why})")

    def _parent(self) -> Path:
        try:
            self.real.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise TotError(f"{self.flag}: cannot create {self.path.parent} ({_why(err)})") from None
        return self.real.parent

    def claim(self, names=()) -> Path:
        """Make the target exist now, marked, with ``names`` (entries this command will write
        into it directly, e.g. a sweep's table/) listed as its own. Returns the real path."""
        owners, _ = _inspect(self.real, self.flag, self.path)
        self._parent()
        try:
            if self._new_parent and read_marker(self.real.parent) is None \
                    and not os.listdir(self.real.parent):  # a folder tot made for it (tot_out/NAME/sweep)
                _write_marker(self.real.parent, {})
            self.real.mkdir(parents=True, exist_ok=True)
            files = dict(read_marker(self.real) or {}) if owners is not None else {}
            if any(files.get(n) != self.owner for n in names) or owners is None:
                files.update({n: self.owner for n in names})
                _write_marker(self.real, files)
        except OSError as err:
            raise TotError(f"{self.flag}: cannot write in {self.path} ({_why(err)})") from None
        return self.real

    @contextlib.contextmanager
    def staging(self, keep=()):
        """Yield a fresh temporary directory beside the target; commit it on normal exit. The
        previous entries of this owner (and of the commands in DERIVED[owner], made from them)
        are replaced, except those named in ``keep``."""
        where = self._parent()
        _remove_litter(where)
        try:
            tmp = Path(tempfile.mkdtemp(prefix=_temp_name(self.real.name), suffix=".tmp", dir=where))
        except OSError as err:
            raise TotError(f"{self.flag}: cannot write in {self.path.parent} ({_why(err)})") from None
        try:
            os.chmod(tmp, umask_mode(0o777))
            yield tmp
            self._commit(tmp, set(keep))
        except OSError as err:
            raise TotError(f"{self.flag}: cannot write {self.path} ({_why(err)})") from None
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def _commit(self, tmp: Path, keep: set) -> None:
        target = self.real
        written = {n: self.owner for n in os.listdir(tmp) if n != MARKER}
        for _ in range(50):
            before = _marker_id(target)
            owners, nested = _inspect(target, self.flag, self.path)
            carried = {}
            for n, who in (owners or {}).items():
                if n not in written and (n in keep or (who is not None and who != self.owner
                                                       and who not in DERIVED.get(self.owner, ()))):
                    carried[n] = who
            for n in [*carried, *nested]:
                _link_tree(target / n, tmp / n)
            files = {**carried, **written}
            _write_marker(tmp, files)
            if owners is None:  # nothing there, or an empty directory
                try:
                    os.rename(tmp, target)
                    return
                except OSError as err:
                    if err.errno not in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR, errno.EISDIR):
                        raise
            elif _exchange(tmp, target):  # atomic: target holds ours, tmp the previous files
                if _marker_id(tmp) == before:
                    return
                _exchange(tmp, target)  # someone else committed meanwhile: put theirs back, redo
            else:
                old = target.parent / f"{_temp_name(target.name)}{time.monotonic_ns()}.old"
                with contextlib.suppress(FileNotFoundError):
                    os.rename(target, old)
                try:
                    os.rename(tmp, target)
                    return
                except OSError:
                    with contextlib.suppress(OSError):
                        os.rename(old, target)
                finally:
                    shutil.rmtree(old, ignore_errors=True)
            for n in [*carried, *nested]:  # retry from scratch with the directory as it now is
                shutil.rmtree(tmp / n, ignore_errors=True) if (tmp / n).is_dir() and not (tmp / n).is_symlink() \
                    else os.unlink(tmp / n)
        raise OSError(errno.EBUSY, "other runs kept replacing it")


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


def _adopt(f: Path) -> None:
    """A file written into a tot directory (``--json OUT/s.json``) is listed in its marker, so
    the next run accepts the directory (and keeps the file: it belongs to no command's files)."""
    listed = read_marker(f.parent)
    if listed is not None and "*" not in listed and f.name not in listed and f.name != MARKER:
        _write_marker(f.parent, {**listed, f.name: "json"})


class JsonTarget:
    """``--json FILE``: validated at construction; ``-`` writes to stdout; a device or FIFO is
    written directly; a write error is a one-line TotError."""

    def __init__(self, path: str | None, flag: str = "--json"):
        self.flag = flag
        self.stdout = path == "-"
        self.path = None if path is None or self.stdout else Path(path)
        p = self.path
        if p is None:
            return
        if p.is_dir():
            raise SpecError(f"{flag}: {p} is a directory; give a file name")
        if _is_special(p):
            if not os.access(p, os.W_OK):
                raise SpecError(f"{flag}: {p} is not writable")
            return
        parent = Path(os.path.realpath(p)).parent
        if not parent.is_dir():
            raise SpecError(f"{flag}: directory {p.parent} does not exist")
        why = _probe_dir(parent)
        if why or not os.access(parent, os.W_OK):
            raise SpecError(f"{flag}: cannot write in {p.parent} ({why or 'permission denied'})")
        if p.exists() and not os.access(p, os.W_OK):
            raise SpecError(f"{flag}: {p} is not writable")

    def __bool__(self) -> bool:
        return self.stdout or self.path is not None

    def write(self, payload: dict) -> None:
        text = json.dumps(payload, indent=2)
        try:
            if self.stdout:
                sys.stdout.write(text + "\n")
                sys.stdout.flush()
            elif self.path is not None:
                write_text(self.path, text)
                if not _is_special(self.path):
                    _adopt(Path(os.path.realpath(self.path)))
        except OSError as err:
            raise TotError(f"{self.flag}: cannot write {self.path or 'stdout'} ({_why(err)})") from None
