"""Reading a spec file: a YAML loader without duplicate keys or non-standard tags, the file's
size checked before parsing; load_spec, load_text, default_spec_path."""
import re
from pathlib import Path

import yaml

from ..errors import SpecError
from .base import MAX_ABS, MAX_FILE_BYTES, MAX_VALUES, _short
from .document import Spec
from .parse import parse_spec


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
    return parse_spec(load_text(text, str(path)), str(path), path.parent)


def default_spec_path() -> Path:
    """The built-in default problem: the two-link pulley manipulator of Sec. 8."""
    name = "two_link_pulley.yaml"
    source_tree = Path(__file__).resolve().parent.parent.parent / "problems" / name
    if source_tree.exists():
        return source_tree
    from importlib.resources import files

    return Path(str(files("tot.problems").joinpath(name)))
