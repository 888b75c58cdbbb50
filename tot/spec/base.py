"""The spec's building blocks: the frozen pydantic base, bounded numbers, names and named
points, the size limits every spec is held to (MAX_*), the allocation modes."""
import re
from typing import Annotated, Union

from pydantic import (AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, StrictFloat,
                      StrictInt, model_serializer)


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


def _short(x) -> str:
    """repr of an input value, cut to MAX_ITEM characters (messages never echo big inputs)."""
    r = repr(x) if not isinstance(x, (dict, list, tuple, set)) else f"a {type(x).__name__}"
    return r if len(r) <= MAX_ITEM else r[:MAX_ITEM] + "..."
