"""parse_spec: plain data -> a validated Spec (size and depth checked first), every error in
one SpecError (one line per error, at most MAX_ERRORS)."""
import math
import re
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ..errors import SpecError
from .base import MAX_DEPTH, MAX_ERRORS, MAX_ITEM, MAX_VALUES, _short
from .document import Spec


_TAGS = {"chain", "free_bar", "tree", "urdf", "waypoints", "expression", "task", "float", "int", "list[float]",
         "scalar", "list", "union[int,float]", "function-after[_one_kind(), TendonSpec]"}


_SUBKEY = re.compile(r"(links|file|points)(\.[A-Za-z0-9_]+)*: ")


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
        elif _SUBKEY.match(msg):  # a body's validator names a key inside the body (tot.spec.tree)
            sub, msg = msg.split(": ", 1)
            loc = f"{loc}.{sub}"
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


def parse_spec(data: Any, source: str = "", base_dir: str | Path | None = None) -> Spec:
    """Validate a mapping (parsed YAML) into a :class:`Spec`; raise SpecError on any problem.

    Several errors are listed one per line (each naming its key); the input is checked against
    the limits MAX_DEPTH and MAX_VALUES first, so that hostile data cannot make validation slow.
    Files a spec names (a URDF body's ``file``) are relative to ``base_dir`` (default: the
    current directory)."""
    where = f"{source}: " if source else ""
    if not isinstance(data, dict):
        raise SpecError(f"{where}the spec must be a YAML mapping, got {_yaml_type(data)}")
    _check_size(data, where)
    try:
        spec = Spec.model_validate(data, context={"base_dir": base_dir})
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
