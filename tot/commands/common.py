"""Helpers shared by the subcommands: loading a spec, parsing vectors.

Command modules import only the standard library and tot's light modules at module level
(errors, output, commands.ui); numpy, pydantic, CasADi and the solvers are imported inside
``run`` so that building the parser (``tot --help``) stays fast.
"""
from __future__ import annotations

import math
from pathlib import Path

from ..errors import SpecError


def spec_path(arg: str | None) -> Path:
    from ..spec import default_spec_path

    return Path(arg) if arg else default_spec_path()


def load(arg: str | None):
    from ..spec import load_spec

    from . import ui

    with ui.status("reading the spec"):
        return load_spec(spec_path(arg))


def parse_vector(text: str | None, n: int, flag: str):
    """'0.1,-0.2,0.3' -> array of n finite floats, or SpecError naming the flag."""
    if text is None:
        return None
    import numpy as np

    try:
        vals = [float(x) for x in text.split(",") if x.strip() != ""]
    except ValueError:
        raise SpecError(f"{flag}: expected {n} comma-separated numbers, got {text[:40]!r}") from None
    if len(vals) != n:
        raise SpecError(f"{flag}: expected {n} values, got {len(vals)}")
    if not all(math.isfinite(v) for v in vals):
        raise SpecError(f"{flag}: values must be finite")
    return np.array(vals)
