"""Anchors, pulleys and tendons of a spec (straight tendons with via points, pulley tendons)."""
from typing import Literal

from pydantic import Field, model_validator

from .base import MAX_VIA, Num, Vec3, _Frozen
from .wrap import WrapSpec, wrap_segments


class AnchorSpec(_Frozen):
    name: str
    position: Vec3


class PulleySpec(_Frozen):
    """A pulley of (signed) radius r at a chain joint; the tendon shortens by r * joint angle."""

    joint: str = Field(description="bar name 'chain.bar': the joint at that bar's proximal end")
    radius: Num = Field(description="signed radius [m]; positive: pulling rotates the joint positively")
    angle: Literal["theta", "phi"] = "theta"


class TendonSpec(_Frozen):
    """A straight tendon through two or more nodes (the middle ones frictionless eyelets), or a
    pulley-routed tendon.

    A tendon can only pull: its generalized force is G_j t_j with G_j = -dL_j/dq.
    """

    name: str
    nodes: tuple[str, ...] | None = Field(default=None, min_length=2, max_length=MAX_VIA,
                                          description="straight tendon from the first node to the last, "
                                          "through the middle ones (via points)")
    pulleys: list[PulleySpec] | None = Field(default=None, description="pulley-routed tendon (Fig. 1a,b)")
    wraps: list[WrapSpec] | None = Field(default=None, description="wrapping cylinders on segments of a "
                                         "straight tendon (tot.spec.wrap)")
    rest_length: Num | None = Field(default=None, gt=0, description="routed tendon length at q = 0 [m]")
    f_y: Num | None = Field(default=None, gt=0, description="yield force, the upper tension bound [N]")
    t_min: Num | None = Field(default=None, ge=0, description="lower tension bound [N]; default 0")

    @model_validator(mode="after")
    def _one_kind(self) -> "TendonSpec":
        if (self.nodes is None) == (self.pulleys is None):
            raise ValueError("give exactly one of 'nodes' (straight) or 'pulleys' (routed)")
        if self.pulleys is not None and len(self.pulleys) == 0:
            raise ValueError("'pulleys' must not be empty")
        if self.wraps is not None:
            if self.nodes is None:
                raise ValueError("'wraps' needs a straight tendon ('nodes')")
            wrap_segments(self.nodes, self.wraps)
        return self


class TendonDefaults(_Frozen):
    f_y: Num | None = Field(default=None, gt=0)
    t_min: Num = Field(default=0.0, ge=0)
