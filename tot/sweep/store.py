"""The results dataset of a sweep: Parquet part files in OUT/table/, appended as candidates finish.

Every batch of finished candidates becomes one part file ``part-<time>-<random>.parquet``,
written under a temporary name (pyarrow ignores names starting with "_" or ".") and renamed
into place, so a killed sweep leaves only whole part files. The part files hold the row
columns of :mod:`tot.sweep.evaluate` and the candidate's parameter values; the keys already in
the dataset are what a re-run skips.
"""
from __future__ import annotations

import contextlib
import os
import re
import time
import uuid
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from .evaluate import COLUMNS

_TYPES = {"key": pa.string(), "status": pa.string(), "message": pa.string(), "certified": pa.bool_()}
RESULT_SCHEMA = pa.schema([(c, _TYPES.get(c, pa.float64())) for c in COLUMNS])


def write_table_atomic(table: pa.Table, path: Path) -> Path:
    """Write a Parquet file under a temporary name, then rename it into place."""
    path = Path(path)
    tmp = path.with_name(f"_{path.name}.p{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def _remove_stale(d: Path) -> None:
    """Temporary part files of killed runs (``_<name>.p<pid>.<hex>.tmp``, the process gone)."""
    for p in d.glob("_*.tmp"):
        m = re.fullmatch(r"_.+\.p(\d+)\.[0-9a-f]+\.tmp", p.name)
        if m and int(m.group(1)) != os.getpid():
            try:
                os.kill(int(m.group(1)), 0)
            except ProcessLookupError:
                with contextlib.suppress(OSError):
                    p.unlink()
            except OSError:
                pass


class Store:
    """OUT/table/: append batches of rows, list the finished keys, read the rows back."""

    def __init__(self, directory: str | Path):
        from ..output import OutputDir

        d = Path(directory)  # OUT/table: OUT is claimed (tot's marker, table/ listed) first
        self.dir = OutputDir(d.parent, owner="sweep").claim([d.name]) / d.name
        self.dir.mkdir(exist_ok=True)
        _remove_stale(self.dir)

    def parts(self) -> list[Path]:
        return sorted(self.dir.glob("part-*.parquet"))

    def append(self, rows: list[dict], param_names: list[str]) -> Path | None:
        """One part file for ``rows`` (each a row dict with a ``params`` list of values)."""
        if not rows:
            return None
        cols = {c: pa.array([r[c] for r in rows], type=RESULT_SCHEMA.field(c).type) for c in COLUMNS}
        for i, name in enumerate(param_names):
            cols[f"param:{name}"] = pa.array([float(r["params"][i]) for r in rows], type=pa.float64())
        name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        return write_table_atomic(pa.table(cols), self.dir / name)

    def keys(self) -> set[str]:
        out: set[str] = set()
        for p in self.parts():
            out.update(pq.read_table(p, columns=["key"]).column("key").to_pylist())
        return out

    def rows(self) -> dict[str, dict]:
        """key -> row (result columns only); a key found in several parts keeps its earliest row."""
        out: dict[str, dict] = {}
        for p in self.parts():
            for row in pq.read_table(p, columns=list(COLUMNS)).to_pylist():
                out.setdefault(row["key"], row)
        return out
