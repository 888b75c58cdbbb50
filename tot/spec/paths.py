"""Paths of a spec: joint-space waypoints, expressions q(s), task-space r(s) (redundant or not)."""
from typing import Annotated, Literal, Union

from pydantic import Field

from .base import Expr, Num, _Frozen


class WaypointPath(_Frozen):
    """Joint-space cubic spline through waypoints (scipy CubicSpline)."""

    type: Literal["waypoints"]
    q: list[list[Num]] = Field(min_length=2)
    s: list[Num] | None = None
    bc: Literal["not-a-knot", "clamped", "natural"] = "not-a-knot"


class ExpressionPath(_Frozen):
    """Joint-space path given as expressions in s (numpy/casadi syntax: sin, cos, exp, sqrt, pi, **)."""

    type: Literal["expression"]
    q: list[Expr] = Field(min_length=1)


class TaskPath(_Frozen):
    """Task-space path r(s) followed by a node (Sec. 5): q(s) by kinematic inversion."""

    type: Literal["task"]
    node: str
    r: list[Expr] = Field(min_length=1, max_length=3, description="expressions in s for x, y (, z)")
    q_seed: list[Num] = Field(description="configuration near r(0), selects the inverse-kinematics branch")
    posture: list[Num] | None = Field(default=None, description="redundant paths (fewer task coordinates "
                                      "than joints): preferred configuration q_p; default q_seed")
    posture_gain: Num = Field(default=1.0, ge=0, description="redundant paths: gain k of the posture term")


PathSpec = Annotated[Union[WaypointPath, ExpressionPath, TaskPath], Field(discriminator="type")]
