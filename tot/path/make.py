"""The path of a spec: waypoints (spline), expressions, task-space r(s) by kinematic inversion,
or a redundant task path (fewer task coordinates than joints: tot.path.redundant)."""
from __future__ import annotations

import numpy as np

from ..errors import SpecError
from .paths import ExpressionPath, Path, SplinePath, TaskPath


def make_path(spec, model) -> Path | None:
    """Build the path of a spec (None if the spec has none)."""
    p = spec.path
    if p is None:
        return None
    if p.type == "waypoints":
        for i, w in enumerate(p.q):
            if len(w) != model.n:
                raise SpecError(f"path.q: waypoint {i} has {len(w)} values, expected {model.n}")
        q = np.asarray(p.q, dtype=float)
        return SplinePath(q, None if p.s is None else np.asarray(p.s), p.bc)
    if p.type == "expression":
        if len(p.q) != model.n:
            raise SpecError(f"path.q: {len(p.q)} expressions, expected {model.n}")
        return ExpressionPath(list(p.q))
    if len(p.r) < model.n:  # redundant: minimum-norm joint velocity with a posture term
        from .redundant import RedundantTaskPath  # CasADi, scipy: only for these paths

        return RedundantTaskPath(model, p.node, list(p.r), p.q_seed, p.posture, p.posture_gain)
    if p.posture is not None:
        raise SpecError("path.posture: only for redundant task paths (fewer task coordinates than joints)")
    return TaskPath(model, p.node, list(p.r), p.q_seed)
