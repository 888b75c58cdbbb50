"""Problem specification: YAML -> validated, frozen pydantic objects.

The format is documented in docs/spec.md. Units are SI (m, kg, s, N, rad). Every
physical quantity that matters is given explicitly; the only defaults are documented
conventions (tendon lower bound 0, Definition 1; thin-rod inertia m a^2 / 12, Sec. 7).

Validation errors are raised as :class:`SpecError` with one line naming the key.
"""

import math
import re

from pathlib import Path
from typing import Annotated, Any, Literal, Union

from .errors import SpecError

import yaml
from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Discriminator, Field, Tag, StrictFloat, StrictInt, ValidationError, model_serializer, model_validator


# the allocation modes (Sec. 3-4): free tensions, min-max eta_inf, least-squares eta_2; the one list
ALLOCATIONS = ("free", "minmax", "least_squares")


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# Limits on what a spec may contain (docs/spec.md, "Limits"): every malformed or hostile input
# ends in a SpecError within seconds, never a traceback, a hang or a huge message.
MAX_FILE_BYTES = 8 * 1024 * 1024  # spec file size
MAX_DEPTH = 32  # nesting of YAML collections (a spec needs about 6)
MAX_VALUES = 1_000_000  # scalars and collections after expanding YAML aliases
MAX_ABS = 1e6  # magnitude of every number in a spec (SI units), expression constants included
MAX_EXPR = 2000  # characters of one path expression
MAX_ERRORS = 20  # spec errors listed (one per line)
MAX_ITEM = 60  # characters of an offending input value quoted in a message
MAX_NAME = 64  # characters of a name (spec, body, bar, anchor, tendon): names reach file names
NAME_CHARS = "A-Za-z0-9_.-"
_NAME_RE = re.compile(f"[{NAME_CHARS}]{{1,{MAX_NAME}}}")


def _in_range(x):
    if abs(x) > MAX_ABS:
        raise ValueError(f"magnitude above {MAX_ABS:g} (the numeric range of a spec)")
    return x


# numbers must be numbers: YAML booleans and quoted strings are rejected, ints accepted; finite
# and within +-MAX_ABS (a 400-digit integer or 1e308 is an error, not an overflow later)
def _int_in_range(x):
    if isinstance(x, int) and not isinstance(x, bool) and abs(x) > MAX_ABS:  # before any float()
        raise ValueError(f"magnitude above {MAX_ABS:g} (the numeric range of a spec)")
    return x


Num = Annotated[Union[StrictInt, StrictFloat], Field(allow_inf_nan=False), AfterValidator(_in_range),
                BeforeValidator(_int_in_range)]
Expr = Annotated[str, Field(max_length=MAX_EXPR)]


Vec3 = tuple[Num, Num, Num]
MAX_VIA = 100  # nodes of one straight tendon (its ends and via points)
RESERVED_POINTS = ("tail", "tip", "base")  # node names a body already makes


def _point_names(points: dict) -> dict:
    for k in points:
        if k in RESERVED_POINTS or not k or "." in k:
            raise ValueError(f"point name {_short(k)} is reserved or malformed (not empty, no '.', "
                             f"not one of {', '.join(RESERVED_POINTS)})")
    return points


# named points fixed on a bar, in the bar's frame (x along the bar from its tail, y to its left in
# the plane of a planar chain, z = x cross y): nodes <chain>.<bar>.<point>, <free_bar>.<point>
Points = Annotated[dict[str, Vec3], AfterValidator(_point_names)]


class _WithPoints(_Frozen):
    """A bar that may declare points; without any, it dumps as before points existed (so the
    spec digest of tot.saved, and every saved result, is unchanged)."""

    @model_serializer(mode="wrap")
    def _drop_no_points(self, handler):
        d = handler(self)
        if isinstance(d, dict) and not d.get("points"):
            d.pop("points", None)
        return d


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
    """A straight tendon through two or more nodes (the middle ones frictionless eyelets), or a
    pulley-routed tendon.

    A tendon can only pull: its generalized force is G_j t_j with G_j = -dL_j/dq.
    """

    name: str
    nodes: tuple[str, ...] | None = Field(default=None, min_length=2, max_length=MAX_VIA,
                                          description="straight tendon from the first node to the last, "
                                          "through the middle ones (via points)")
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


def _short(x) -> str:
    """repr of an input value, cut to MAX_ITEM characters (messages never echo big inputs)."""
    r = repr(x) if not isinstance(x, (dict, list, tuple, set)) else f"a {type(x).__name__}"
    return r if len(r) <= MAX_ITEM else r[:MAX_ITEM] + "..."


_TAGS = {"chain", "free_bar", "waypoints", "expression", "task", "float", "int", "list[float]",
         "scalar", "list", "union[int,float]", "function-after[_one_kind(), TendonSpec]"}


def _format_one(e: dict) -> tuple[str, str]:
    """(key, message) of one pydantic error; pydantic's union tags are dropped from the key."""
    # drop pydantic's union tags such as 'chain' in bodies.0.chain.bars or 'int' in mass.int
    loc = ".".join(str(x) for x in e["loc"] if not str(x).startswith("function-") and str(x) not in _TAGS)
    msg = str(e.get("msg", "invalid value")).splitlines()[0] if e.get("msg") else "invalid value"
    typ = e.get("type", "")
    if typ == "extra_forbidden":
        msg = "unknown key"
    elif typ == "missing":
        parent, last = e["loc"][:-1], e["loc"][-1]
        msg = "required key missing"
        if isinstance(last, int):  # a tuple too short: say how many values are expected
            loc = ".".join(str(x) for x in parent if str(x) not in _TAGS)
            msg = f"expected {last + 1} values"
    elif typ in ("int_type", "float_type", "finite_number"):
        x = e.get("input")
        if isinstance(x, float) and not math.isfinite(x):
            msg = "Input should be a finite number"
        elif x is None:
            msg = "Input should be a number, got null (an empty value)"
        else:
            msg = f"Input should be a number, got {type(x).__name__} {_short(x)}"
    elif typ == "string_type":
        x = e.get("input")
        msg = ("Input should be a string, got null (an empty value)" if x is None
               else f"Input should be a string, got {type(x).__name__} {_short(x)}")
    elif typ == "value_error":
        msg = msg.removeprefix("Value error, ")
        if not loc and ": " in msg:  # a model validator's message starts with its key
            loc, msg = msg.split(": ", 1)
    elif typ in ("union_tag_invalid", "union_tag_not_found"):
        ctx = e.get("ctx") or {}
        disc = str(ctx.get("discriminator", "type")).strip("'")
        loc = f"{loc}.{disc}" if loc else disc
        expected = ctx.get("expected_tags", "")
        tag = e.get("input", {}).get(disc) if isinstance(e.get("input"), dict) else None
        got = "" if typ == "union_tag_not_found" else (
            ", got null" if tag is None else f", got {_short(tag)}")
        msg = ("required key missing" if typ == "union_tag_not_found"
               else f"should be one of {expected}{got}")
    elif typ == "literal_error":
        msg = msg.replace("Input should be", "should be")
    if len(msg) > 4 * MAX_ITEM:
        msg = msg[:4 * MAX_ITEM] + "..."
    return loc or "<top>", msg


def _format_error(err: ValidationError, source: str) -> str:
    """Every distinct error, one line each (``source: key: message``), at most MAX_ERRORS."""
    lines, keys = [], set()
    errors = err.errors(include_url=False, include_input=True)
    for e in errors:
        loc, msg = _format_one(e)
        # a number that is neither int nor float gives one error per union member: keep one per key
        if loc in keys:
            continue
        keys.add(loc)
        lines.append(f"{source}: {loc}: {msg}" if source else f"{loc}: {msg}")
    if len(lines) > MAX_ERRORS:
        rest = len(lines) - MAX_ERRORS
        lines = lines[:MAX_ERRORS] + [f"{source + ': ' if source else ''}... and {rest} more errors"]
    return "\n".join(lines)


def parse_spec(data: Any, source: str = "") -> Spec:
    """Validate a mapping (parsed YAML) into a :class:`Spec`; raise SpecError on any problem.

    Several errors are listed one per line (each naming its key); the input is checked against
    the limits MAX_DEPTH and MAX_VALUES first, so that hostile data cannot make validation slow."""
    where = f"{source}: " if source else ""
    if not isinstance(data, dict):
        raise SpecError(f"{where}the spec must be a YAML mapping, got {_yaml_type(data)}")
    _check_size(data, where)
    try:
        spec = Spec.model_validate(data)
    except ValidationError as err:
        raise SpecError(_format_error(err, source)) from None
    except RecursionError:
        raise SpecError(f"{where}the spec is nested too deeply") from None
    return spec


def _yaml_type(x) -> str:
    return {type(None): "nothing (an empty document)", list: "a list", str: "a string",
            int: "a number", float: "a number", bool: "a boolean"}.get(type(x), type(x).__name__)


def _check_size(data: Any, where: str) -> None:
    """Nesting at most MAX_DEPTH, at most MAX_VALUES values counting every alias expansion, no
    cycles (``&a [*a]``). Shared objects (YAML aliases) are measured once, so a billion-laughs
    document costs microseconds here, not its expanded size."""
    size: dict[int, int] = {}
    height: dict[int, int] = {}
    stack = [(data, False)]
    active: set[int] = set()
    while stack:
        x, done = stack.pop()
        k = id(x)
        children = [y for y in (x.values() if isinstance(x, dict) else x) if isinstance(y, (dict, list, tuple))]
        if done:
            active.discard(k)
            size[k] = 1 + len(x) + sum(size[id(y)] - 1 for y in children)
            height[k] = 1 + max((height[id(y)] for y in children), default=0)
            if height[k] > MAX_DEPTH:
                raise SpecError(f"{where}the spec is nested deeper than {MAX_DEPTH} levels")
            if size[k] > MAX_VALUES:
                raise SpecError(f"{where}the spec has more than {MAX_VALUES:,} values "
                                "(counting every expansion of a YAML alias)")
            continue
        if k in size:
            continue
        if k in active:
            raise SpecError(f"{where}the spec refers to itself (a recursive YAML alias)")
        active.add(k)
        stack.append((x, True))
        stack.extend((y, False) for y in children if id(y) not in size)


# ----------------------------------------------------------------------------- YAML

_Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml: 30x faster on big specs


class _SpecLoader(_Base):
    """Safe YAML for specs: plain data only (null, bool, int, float, str, lists, mappings).

    Duplicate keys are errors (YAML says keys are unique; PyYAML lets the last win), and so are
    ``!!set``, ``!!binary``, ``!!omap``, ``!!pairs`` and any other tag. Dates are kept as text."""


def _mark(node) -> str:
    m = getattr(node, "start_mark", None)
    return f"line {m.line + 1}" if m is not None else "somewhere"


def _construct_mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue
        if isinstance(key_node, yaml.ScalarNode):
            k = (key_node.tag, key_node.value)
            if k in seen:
                raise SpecError(f"{_mark(key_node)}: duplicate key {_short(key_node.value)}")
            seen.add(k)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


def _construct_int(loader, node):
    digits = sum(c.isdigit() for c in node.value)
    if digits > 30:
        raise SpecError(f"{_mark(node)}: integer with {digits} digits is out of range "
                        f"(numbers in a spec are at most {MAX_ABS:g} in magnitude)")
    return yaml.SafeLoader.construct_yaml_int(loader, node)


def _reject(loader, node):
    tag = node.tag.replace("tag:yaml.org,2002:", "!!")
    raise SpecError(f"{_mark(node)}: YAML tag {_short(tag)} is not allowed in a spec "
                    "(plain numbers, strings, lists and mappings only)")


_SpecLoader.yaml_constructors = dict(_SpecLoader.yaml_constructors)
_SpecLoader.construct_mapping = _construct_mapping
_SpecLoader.add_constructor("tag:yaml.org,2002:int", _construct_int)
_SpecLoader.add_constructor("tag:yaml.org,2002:timestamp", lambda loader, node: str(node.value))
for _tag in ("binary", "omap", "pairs", "set"):
    _SpecLoader.add_constructor(f"tag:yaml.org,2002:{_tag}", _reject)
_SpecLoader.add_constructor(None, _reject)


# one value per ',' and per block item ('- x'), explicit key or value ('? x', ': x') or mapping
# line ('key: x', 'key:<tab>x'): a lower bound of the values of the text (before aliases), counted
# in C-speed passes (0.3 s for 8 MB) where composing the YAML node tree costs 2 us and 300 bytes
# per value (17 s and 1.1 GB for 3.9 million)
_BLOCK_ITEM = re.compile(r"^[ \t]*(?:[-?:][ \t\r\n]|[^ \t#\n][^\n:#]*:[ \t\r\n])", re.M)


def _check_text_size(text: str, where: str) -> None:
    count = text.count(",")
    if count <= MAX_VALUES:
        count += len(_BLOCK_ITEM.findall(text))
    if count > MAX_VALUES:
        raise SpecError(f"{where}the spec has more than {MAX_VALUES:,} values (counted on its text: "
                        "',' separators, '- ' items and 'key:' lines)")


def load_text(text: str, source: str = ""):
    """Parse spec text into plain data with the spec YAML rules; SpecError on anything else."""
    where = f"{source}: " if source else ""
    _check_text_size(text, where)
    try:
        # libyaml limits nesting (1000 levels) and PyYAML's constructor does not recurse;
        # MAX_DEPTH and MAX_VALUES are checked on the data by parse_spec
        return yaml.load(text, Loader=_SpecLoader)  # noqa: S506 (a safe loader)
    except SpecError as err:
        msg = str(err)
        raise SpecError(msg if msg.startswith(where) else f"{where}{msg}") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark else ""
        problem = getattr(err, "problem", None)
        why = f": {_short(problem)[1:-1]}" if isinstance(problem, str) else ""
        raise SpecError(f"{where}malformed YAML{at}{why}") from None
    except (ValueError, RecursionError, MemoryError, OverflowError) as err:
        raise SpecError(f"{where}unreadable YAML ({type(err).__name__})") from None


def load_spec(path: str | Path) -> Spec:
    """Read and validate a YAML spec file (UTF-8, at most MAX_FILE_BYTES)."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if path.is_dir():
            raise SpecError(f"{path}: is a directory, not a spec file")
        if size > MAX_FILE_BYTES:
            raise SpecError(f"{path}: {size / 2**20:.1f} MB, larger than the {MAX_FILE_BYTES // 2**20} MB "
                            "limit for a spec")
        with path.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise SpecError(f"{path}: cannot read ({err.strerror or type(err).__name__})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise SpecError(f"{path}: larger than the {MAX_FILE_BYTES // 2**20} MB limit for a spec")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = raw[:err.start].count(b"\n") + 1
        raise SpecError(f"{path}: not UTF-8 text (byte 0x{raw[err.start]:02x} at line {line})") from None
    return parse_spec(load_text(text, str(path)), str(path))


def default_spec_path() -> Path:
    """The built-in default problem: the two-link pulley manipulator of Sec. 8."""
    name = "two_link_pulley.yaml"
    source_tree = Path(__file__).resolve().parent.parent / "problems" / name
    if source_tree.exists():
        return source_tree
    from importlib.resources import files

    return Path(str(files("tot.problems").joinpath(name)))
