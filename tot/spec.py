"""Problem specification: YAML -> validated, frozen pydantic objects.

The format is documented in docs/spec.md. Units are SI (m, kg, s, N, rad). Every
physical quantity that matters is given explicitly; the only defaults are documented
conventions (tendon lower bound 0, Definition 1; thin-rod inertia m a^2 / 12, Sec. 7).

Validation errors are raised as :class:`SpecError` with one line naming the key.
"""
from __future__ import annotations

import math

from pathlib import Path
from typing import Annotated, Any, Literal, Union

import yaml
from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, StrictFloat, StrictInt, ValidationError, model_validator


# the allocation modes (Sec. 3-4): free tensions, min-max eta_inf, least-squares eta_2; the one list
ALLOCATIONS = ("free", "minmax", "least_squares")


class SpecError(ValueError):
    """A problem specification is malformed; the message is one line naming the key."""


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# numbers must be numbers: YAML booleans and quoted strings are rejected, ints accepted
Num = Annotated[Union[StrictInt, StrictFloat], Field(allow_inf_nan=False)]


Vec3 = tuple[Num, Num, Num]


class BarSpec(_Frozen):
    """One rigid bar of a chain (serial-link model, Fig. 4b)."""

    name: str
    length: Num = Field(gt=0, description="a_i [m]")
    mass: Num = Field(gt=0, description="m_i [kg]")
    com: Num | None = Field(default=None, ge=0, description="a_ci: proximal node to mass centre [m]; default length/2")
    inertia: Num | None = Field(default=None, gt=0, description="moment of inertia about the mass centre, perpendicular to the bar [kg m^2]; default m a^2/12")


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
        return [f"{self.name}.base"] + [f"{self.name}.{x.name}.{end}" for x in self.bars for end in ("tail", "tip")]

    def part_names(self) -> list[str]:
        return [x.name for x in self.bars]


class FreeBarSpec(_Frozen):
    """An inertially isolated bar (free-link model, Fig. 4a): q = [p_c; theta; phi]."""

    type: Literal["free_bar"]
    name: str
    length: Num = Field(gt=0)
    mass: Num = Field(gt=0)
    inertia: Num | None = Field(default=None, gt=0)
    planar: bool = Field(description="planar: q = [x_c, y_c, theta] (3 DOF) instead of 5")

    @property
    def n_coords(self) -> int:
        return 3 if self.planar else 5

    def node_names(self) -> list[str]:
        return [f"{self.name}.tail", f"{self.name}.tip"]

    def part_names(self) -> list[str]:
        return []


# Body types by their `type` tag: the one table that validation (here) and the model builder
# (tot.model.bodies.BUILDERS, keyed alike) read. A body spec class gives n_coords, node_names()
# (the node names the builder will create) and part_names() (names that must be unique inside it).
BODY_TYPES = {"chain": ChainSpec, "free_bar": FreeBarSpec}
BodySpec = Annotated[Union[tuple(BODY_TYPES.values())], Field(discriminator="type")]


class AnchorSpec(_Frozen):
    name: str
    position: Vec3


class PulleySpec(_Frozen):
    """A pulley of (signed) radius r at a chain joint; the tendon shortens by r * joint angle."""

    joint: str = Field(description="bar name 'chain.bar': the joint at that bar's proximal end")
    radius: Num = Field(description="signed radius [m]; positive: pulling rotates the joint positively")
    angle: Literal["theta", "phi"] = "theta"


class TendonSpec(_Frozen):
    """A straight tendon between two nodes, or a pulley-routed tendon.

    A tendon can only pull: its generalized force is G_j t_j with G_j = -dL_j/dq.
    """

    name: str
    nodes: tuple[str, str] | None = Field(default=None, description="straight tendon between two nodes")
    pulleys: list[PulleySpec] | None = Field(default=None, description="pulley-routed tendon (Fig. 1a,b)")
    rest_length: Num | None = Field(default=None, gt=0, description="routed tendon length at q = 0 [m]")
    f_y: Num | None = Field(default=None, gt=0, description="yield force, the upper tension bound [N]")
    t_min: Num | None = Field(default=None, ge=0, description="lower tension bound [N]; default 0")

    @model_validator(mode="after")
    def _one_kind(self) -> "TendonSpec":
        if (self.nodes is None) == (self.pulleys is None):
            raise ValueError("give exactly one of 'nodes' (straight) or 'pulleys' (routed)")
        if self.pulleys is not None and len(self.pulleys) == 0:
            raise ValueError("'pulleys' must not be empty")
        return self


class TendonDefaults(_Frozen):
    f_y: Num | None = Field(default=None, gt=0)
    t_min: Num = Field(default=0.0, ge=0)


class WaypointPath(_Frozen):
    """Joint-space cubic spline through waypoints (scipy CubicSpline)."""

    type: Literal["waypoints"]
    q: list[list[Num]] = Field(min_length=2)
    s: list[Num] | None = None
    bc: Literal["not-a-knot", "clamped", "natural"] = "not-a-knot"


class ExpressionPath(_Frozen):
    """Joint-space path given as expressions in s (numpy/casadi syntax: sin, cos, exp, sqrt, pi, **)."""

    type: Literal["expression"]
    q: list[str] = Field(min_length=1)


class TaskPath(_Frozen):
    """Task-space path r(s) followed by a node (Sec. 5): q(s) by kinematic inversion."""

    type: Literal["task"]
    node: str
    r: list[str] = Field(min_length=1, max_length=3, description="expressions in s for x, y (, z)")
    q_seed: list[Num] = Field(description="configuration near r(0), selects the inverse-kinematics branch")
    posture: list[Num] | None = Field(default=None, description="redundant paths (fewer task coordinates "
                                      "than joints): preferred configuration q_p; default q_seed")
    posture_gain: Num = Field(default=1.0, ge=0, description="redundant paths: gain k of the posture term")


PathSpec = Annotated[Union[WaypointPath, ExpressionPath, TaskPath], Field(discriminator="type")]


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

    @model_validator(mode="after")
    def _names(self) -> "Spec":
        names = [b.name for b in self.bodies] + [a.name for a in self.anchors]
        dup = {x for x in names if names.count(x) > 1}
        if dup:
            raise ValueError(f"duplicate body/anchor name {sorted(dup)[0]!r}")
        for b in self.bodies:
            bn = b.part_names()
            dup = {x for x in bn if bn.count(x) > 1}
            if dup:
                raise ValueError(f"{b.type} {b.name!r}: duplicate bar name {sorted(dup)[0]!r}")
        generated = {nm for b in self.bodies for nm in b.node_names()}
        clash = sorted(a.name for a in self.anchors if a.name in generated)
        if clash:
            raise ValueError(f"anchor name {clash[0]!r} is also the name of a body node")
        tn = [t.name for t in self.tendons]
        dup = {x for x in tn if tn.count(x) > 1}
        if dup:
            raise ValueError(f"duplicate tendon name {sorted(dup)[0]!r}")
        for t in self.tendons:
            if t.f_y is None and self.tendon_defaults.f_y is None:
                raise ValueError(f"tendon {t.name!r} has no f_y and tendon_defaults gives none")
        return self


_TAGS = {"chain", "free_bar", "waypoints", "expression", "task", "float", "int", "list[float]",
         "scalar", "list", "union[int,float]", "function-after[_one_kind(), TendonSpec]"}


def _format_error(err: ValidationError, source: str) -> str:
    e = err.errors()[0]
    # drop pydantic's union tags such as 'chain' in bodies.0.chain.bars or 'int' in mass.int
    loc = ".".join(str(x) for x in e["loc"] if not str(x).startswith("function-") and str(x) not in _TAGS)
    msg = e["msg"]
    if e["type"] == "extra_forbidden":
        msg = "unknown key"
    elif e["type"] == "missing":
        parent, last = e["loc"][:-1], e["loc"][-1]
        msg = "required key missing"
        if isinstance(last, int):  # a tuple too short: say how many values are expected
            loc = ".".join(str(x) for x in parent if str(x) not in _TAGS)
            msg = f"expected {last + 1} values"
    elif e["type"] in ("int_type", "float_type", "finite_number"):
        x = e.get("input")
        if isinstance(x, float) and not math.isfinite(x):
            msg = "Input should be a finite number"
        else:
            msg = f"Input should be a number, got {type(x).__name__} {x!r}"
    where = f"{source}: " if source else ""
    return f"{where}{loc or '<top>'}: {msg}"


def parse_spec(data: Any, source: str = "") -> Spec:
    """Validate a mapping (parsed YAML) into a :class:`Spec`; raise SpecError on any problem."""
    if not isinstance(data, dict):
        raise SpecError(f"{source}: the spec must be a YAML mapping, got {type(data).__name__}")
    try:
        spec = Spec.model_validate(data)
    except ValidationError as err:
        raise SpecError(_format_error(err, source)) from None
    return spec


def load_spec(path: str | Path) -> Spec:
    """Read and validate a YAML spec file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise SpecError(f"{path}: cannot read ({err.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise SpecError(f"{path}: malformed YAML{where}") from None
    return parse_spec(data, str(path))


def default_spec_path() -> Path:
    """The built-in default problem: the two-link pulley manipulator of Sec. 8."""
    name = "two_link_pulley.yaml"
    source_tree = Path(__file__).resolve().parent.parent / "problems" / name
    if source_tree.exists():
        return source_tree
    from importlib.resources import files

    return Path(str(files("tot.problems").joinpath(name)))
