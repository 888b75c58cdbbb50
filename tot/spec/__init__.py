"""Problem specification: YAML -> validated, frozen pydantic objects.

The format is documented in docs/spec.md. Units are SI (m, kg, s, N, rad). Every
physical quantity that matters is given explicitly; the only defaults are documented
conventions (tendon lower bound 0, Definition 1; thin-rod inertia m a^2 / 12, Sec. 7).

Validation errors are raised as :class:`SpecError` with one line naming the key.

By theme: :mod:`.base` (numbers, names, points, size limits), :mod:`.bodies`, :mod:`.tendons`,
:mod:`.paths`, :mod:`.document` (Spec, LimitsSpec), :mod:`.parse` (parse_spec), :mod:`.load`
(load_spec, load_text, default_spec_path). Every name is importable from ``tot.spec``.
"""
from ..errors import SpecError
from .base import (ALLOCATIONS, Expr, MAX_ABS, MAX_DEPTH, MAX_ERRORS, MAX_EXPR, MAX_FILE_BYTES, MAX_ITEM,
                   MAX_NAME, MAX_VALUES, MAX_VIA, NAME_CHARS, Num, Points, RESERVED_POINTS, Vec3)
from .bodies import BODY_TYPES, BarSpec, BodySpec, ChainSpec, FreeBarSpec, PayloadSpec, TreeSpec, UrdfSpec
from .tendons import AnchorSpec, PulleySpec, TendonDefaults, TendonSpec
from .wrap import WrapSpec, wrap_segments
from .paths import ExpressionPath, PathSpec, TaskPath, WaypointPath
from .document import Limit, LimitsSpec, Spec
from .parse import parse_spec
from .load import default_spec_path, load_spec, load_text

__all__ = ["SpecError", "ALLOCATIONS", "AnchorSpec", "BODY_TYPES", "BarSpec", "BodySpec", "ChainSpec",
    "Expr", "ExpressionPath", "FreeBarSpec", "Limit", "LimitsSpec", "MAX_ABS", "MAX_DEPTH", "MAX_ERRORS",
    "MAX_EXPR", "MAX_FILE_BYTES", "MAX_ITEM", "MAX_NAME", "MAX_VALUES", "MAX_VIA", "NAME_CHARS", "Num",
    "PathSpec", "PayloadSpec", "Points", "PulleySpec", "RESERVED_POINTS", "Spec", "TaskPath", "TendonDefaults",
    "TendonSpec", "TreeSpec", "UrdfSpec", "Vec3", "WaypointPath", "WrapSpec", "wrap_segments", "default_spec_path", "load_spec", "load_text", "parse_spec"]
