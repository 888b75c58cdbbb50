"""A solve's reusable workspace (issue 23; as OSQP and acados keep theirs): per problem, what a
repeated solve on the same grid need not evaluate or allocate again. One solve at a time per
problem: the stage-row arrays are overwritten by every solve on their grid."""
from __future__ import annotations

import numpy as np

from ..constraints import segment_points
from ..problem import Problem


def path_coeffs(problem: Problem, s: np.ndarray):
    """problem.coeffs at the 2N+1 points of scheme "linear" on the nodes s, kept in the problem's
    workspace (:func:`workspace`) for the next solve on the same grid (they depend on the path
    and the plant only, not on the limits or the back-off)."""
    ws = workspace(problem)
    key = ("coeffs", len(s), float(s[0]), float(s[-1]))
    c = ws.get(key)
    if c is None or not np.array_equal(c.s[::2], s):
        c = ws[key] = problem.coeffs(segment_points(s)[0])
    return c


def workspace(problem: Problem) -> dict:
    """What a solve of ``problem`` keeps for the next one (issue 23: a reusable workspace, as OSQP's
    and acados'): keyed by what it depends on. Shared by the backed-off copies of the problem
    (tot.solvers.base), which differ from it in the back-off only."""
    ws = problem.__dict__.get("_workspace")
    if ws is None:
        ws = {}
        object.__setattr__(problem, "_workspace", ws)  # frozen dataclass: a cache, not a field
    return ws
