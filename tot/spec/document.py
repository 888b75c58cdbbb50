"""The whole problem (Spec): plant, path, limits (LimitsSpec), allocation; names unique."""
from typing import Annotated, Any, Literal, Union

from pydantic import Discriminator, Field, Tag, model_serializer, model_validator

from .base import ALLOCATIONS, MAX_NAME, NAME_CHARS, Num, Vec3, _Frozen, _NAME_RE, _short
from .bodies import BodySpec, PayloadSpec
from .paths import PathSpec
from .tendons import AnchorSpec, TendonDefaults, TendonSpec


def _limit_branch(v: Any) -> str:
    return "list" if isinstance(v, (list, tuple)) else "scalar"


Limit = Annotated[Union[Annotated[Num, Tag("scalar")], Annotated[list[Num], Tag("list")]],
                  Discriminator(_limit_branch)] | None


class LimitsSpec(_Frozen):
    """Ordinary robot limits, symmetric: |qdot_i| <= qdot_i etc. A scalar applies to every joint
    (or, for tension_rate, to every tendon). The rate limits are used by ``tot smooth`` only."""

    qdot: Limit = None
    qddot: Limit = None
    tau: Limit = None
    tension_rate: Limit = None  # N/s: |tdot_j| <= R_j (paper Sec. 8, eq. 9)
    tau_rate: Limit = None  # N m/s (N/s): |taudot_i| <= tau_rate_i


class Spec(_Frozen):
    """A whole problem: plant (bodies, anchors, tendons) and, optionally, a path to follow."""

    name: str
    description: str = ""
    gravity: Vec3 = Field(description="gravity acceleration vector in the world frame [m/s^2]")
    bodies: list[BodySpec] = Field(min_length=1)
    anchors: list[AnchorSpec] = []
    tendon_defaults: TendonDefaults = TendonDefaults()
    tendons: list[TendonSpec] = []
    q0: list[Num] | None = Field(default=None, description="initial configuration; default q(0) of the path")
    path: PathSpec | None = None
    allocation: Literal[ALLOCATIONS] = "free"
    margin: Num = Field(default=1.0, gt=0, le=1, description="delta of Theorem 1: ||D (t - t_d)||_inf <= delta")
    limits: LimitsSpec = LimitsSpec()
    sdot_start: Num = Field(default=0.0, ge=0)
    sdot_end: Num = Field(default=0.0, ge=0)
    payload: PayloadSpec | None = Field(default=None, description="a point mass at a body node")

    @model_serializer(mode="wrap")
    def _drop_no_payload(self, handler):
        """Without a payload a spec dumps as before payloads existed (the digest of tot.saved)."""
        d = handler(self)
        if isinstance(d, dict) and d.get("payload", 0) is None:
            d.pop("payload")
        return d

    @model_validator(mode="after")
    def _names(self) -> "Spec":
        # each message starts with the key it is about (parse_spec prints it as is)
        for key, name in self._all_names():
            if not _NAME_RE.fullmatch(name):
                raise ValueError(f"{key}: a name is 1 to {MAX_NAME} characters of {NAME_CHARS} "
                                 f"(it is used in file names), got {_short(name)}")
        named = [(f"bodies.{i}.name", b.name) for i, b in enumerate(self.bodies)]
        named += [(f"anchors.{i}.name", a.name) for i, a in enumerate(self.anchors)]
        key = _first_duplicate(named)
        if key:
            raise ValueError(f"{key[0]}: duplicate body/anchor name {_short(key[1])}")
        for i, b in enumerate(self.bodies):
            parts = b.part_names()
            where = [f"bodies.{i}.bars.{k}.name" if hasattr(b, "bars") else f"bodies.{i}" for k in range(len(parts))]
            key = _first_duplicate(list(zip(where, parts)))
            if key:
                raise ValueError(f"{key[0]}: {b.type} {_short(b.name)}: duplicate bar name {_short(key[1])}")
        key = _first_duplicate([(f"bodies.{i}", nm) for i, b in enumerate(self.bodies) for nm in b.node_names()])
        if key:
            raise ValueError(f"{key[0]}: node name {_short(key[1])} is made twice (a point or body named alike)")
        generated = {nm for b in self.bodies for nm in b.node_names()}
        for i, a in enumerate(self.anchors):
            if a.name in generated:
                raise ValueError(f"anchors.{i}.name: anchor name {_short(a.name)} is also the name of a body node")
        key = _first_duplicate([(f"tendons.{i}.name", x.name) for i, x in enumerate(self.tendons)])
        if key:
            raise ValueError(f"{key[0]}: duplicate tendon name {_short(key[1])}")
        for i, x in enumerate(self.tendons):
            if x.f_y is None and self.tendon_defaults.f_y is None:
                raise ValueError(f"tendons.{i}.f_y: tendon {_short(x.name)} has no f_y and tendon_defaults gives none")
        if self.payload is not None and self.payload.node not in generated:
            raise ValueError(f"payload.node: {_short(self.payload.node)} is not a node of a body "
                             "(e.g. <chain>.<bar>.tip, <tree>.<link>.<point>)")
        return self


    def _all_names(self):
        """(key, name) of every name in the spec."""
        yield "name", self.name
        for i, b in enumerate(self.bodies):
            yield f"bodies.{i}.name", b.name
            for k, x in enumerate(getattr(b, "bars", ())):
                yield f"bodies.{i}.bars.{k}.name", x.name
        for i, a in enumerate(self.anchors):
            yield f"anchors.{i}.name", a.name
        for i, x in enumerate(self.tendons):
            yield f"tendons.{i}.name", x.name


def _first_duplicate(pairs):
    """The (key, name) of the first name that occurred before, or None."""
    seen = set()
    for key, name in pairs:
        if name in seen:
            return key, name
        seen.add(name)
    return None
