"""Helpers shared by the subcommands: loading a spec, parsing vectors."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..spec import SpecError, default_spec_path, load_spec


def spec_path(arg: str | None) -> Path:
    return Path(arg) if arg else default_spec_path()


def load(arg: str | None):
    return load_spec(spec_path(arg))


def parse_vector(text: str | None, n: int, flag: str) -> np.ndarray | None:
    """'0.1,-0.2,0.3' -> array of n finite floats, or SpecError naming the flag."""
    if text is None:
        return None
    try:
        vals = [float(x) for x in text.split(",") if x.strip() != ""]
    except ValueError:
        raise SpecError(f"{flag}: expected {n} comma-separated numbers, got {text!r}") from None
    if len(vals) != n:
        raise SpecError(f"{flag}: expected {n} values, got {len(vals)}")
    if not all(math.isfinite(v) for v in vals):
        raise SpecError(f"{flag}: values must be finite")
    return np.array(vals)
