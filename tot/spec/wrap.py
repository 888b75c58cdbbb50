"""Wrapping cylinders of a straight tendon (``tendons[].wraps``, docs/spec.md).

A wrap sits on one segment of a straight tendon, from node ``after`` to the next node: the
segment wraps the cylinder of ``radius`` whose axis passes through node ``center`` towards node
``axis`` (both usually points of one body, so the cylinder moves with it) whenever the straight
segment would cut it (MuJoCo's spatial tendon site - cylinder geom - site). ``side`` (a node)
picks the side the tendon passes; without it the shorter way round. The length is tot.model.wrap.
"""
from __future__ import annotations

from pydantic import Field, StrictInt

from .base import Num, _Frozen


class WrapSpec(_Frozen):
    after: StrictInt | str = Field(description="the segment's first node: its index in 'nodes' or its name")
    center: str = Field(description="a node on the cylinder's axis")
    axis: str = Field(description="a second node on the axis (the axis points from 'center' to it)")
    radius: Num = Field(gt=0, description="cylinder radius [m]")
    side: str | None = Field(default=None, description="a node outside the cylinder on the side the "
                             "tendon passes (MuJoCo's sidesite); default: the shorter way round")


def wrap_segments(nodes: tuple[str, ...], wraps: list[WrapSpec]) -> dict[int, WrapSpec]:
    """{segment index k (nodes[k] -> nodes[k+1]): wrap}; ValueError naming a bad 'after'."""
    out = {}
    for i, w in enumerate(wraps):
        if isinstance(w.after, int):
            k = w.after
        else:
            hits = [j for j, nm in enumerate(nodes[:-1]) if nm == w.after]
            if len(hits) != 1:
                raise ValueError(f"wraps.{i}.after: {w.after!r} is {'not' if not hits else 'more than once'} "
                                 "a node of 'nodes' before the last (give its index)")
            k = hits[0]
        if not 0 <= k < len(nodes) - 1:
            raise ValueError(f"wraps.{i}.after: index {k} is not a segment's first node (0 .. {len(nodes) - 2})")
        if k in out:
            raise ValueError(f"wraps.{i}.after: segment {k} already has a wrap (one cylinder per segment)")
        if w.center == w.axis:
            raise ValueError(f"wraps.{i}.axis: the same node as 'center'")
        out[k] = w
    return out
