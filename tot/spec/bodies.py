"""Bodies of a spec: chains of bars (serial-link model, Fig. 4b) and free bars; BODY_TYPES."""
from typing import Annotated, Literal, Union

from pydantic import Field

from .base import Num, Points, Vec3, _Frozen, _WithPoints


class BarSpec(_WithPoints):
    """One rigid bar of a chain (serial-link model, Fig. 4b)."""

    name: str
    length: Num = Field(gt=0, description="a_i [m]")
    mass: Num = Field(gt=0, description="m_i [kg]")
    com: Num | None = Field(default=None, ge=0, description="a_ci: proximal node to mass centre [m]; default length/2")
    inertia: Num | None = Field(default=None, gt=0, description="moment of inertia about the mass centre, perpendicular to the bar [kg m^2]; default m a^2/12")
    points: Points = Field(default={}, description="named points [x, y, z] in the bar's frame [m]")


class ChainSpec(_Frozen):
    """A serial chain of bars from a fixed base point; absolute angles q_i = [theta_i, phi_i]."""

    type: Literal["chain"]
    name: str
    base: Vec3
    planar: bool = Field(description="phi_i = 0: one angle theta_i per bar, motion in the x-y plane")
    bars: list[BarSpec] = Field(min_length=1)

    @property
    def n_coords(self) -> int:
        return len(self.bars) * (1 if self.planar else 2)

    def node_names(self) -> list[str]:
        """<chain>.base and <chain>.<bar>.tail / .tip for every bar."""
        return [f"{self.name}.base"] + [f"{self.name}.{x.name}.{end}" for x in self.bars
                                        for end in ("tail", "tip", *x.points)]

    def part_names(self) -> list[str]:
        return [x.name for x in self.bars]


class FreeBarSpec(_WithPoints):
    """An inertially isolated bar (free-link model, Fig. 4a): q = [p_c; theta; phi]."""

    type: Literal["free_bar"]
    name: str
    length: Num = Field(gt=0)
    mass: Num = Field(gt=0)
    inertia: Num | None = Field(default=None, gt=0)
    planar: bool = Field(description="planar: q = [x_c, y_c, theta] (3 DOF) instead of 5")
    points: Points = Field(default={}, description="named points [x, y, z] in the bar's frame [m]")

    @property
    def n_coords(self) -> int:
        return 3 if self.planar else 5

    def node_names(self) -> list[str]:
        return [f"{self.name}.{end}" for end in ("tail", "tip", *self.points)]

    def part_names(self) -> list[str]:
        return []


# Body types by their `type` tag: the one table that validation (here) and the model builder
# (tot.model.bodies.BUILDERS, keyed alike) read. A body spec class gives n_coords, node_names()
# (the node names the builder will create) and part_names() (names that must be unique inside it).
from .tree import PayloadSpec, TreeSpec, UrdfSpec  # noqa: E402 (spatial trees, tot.spec.tree)

BODY_TYPES = {"chain": ChainSpec, "free_bar": FreeBarSpec, "tree": TreeSpec, "urdf": UrdfSpec}
BodySpec = Annotated[Union[tuple(BODY_TYPES.values())], Field(discriminator="type")]
