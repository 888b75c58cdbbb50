"""The design space of a sweep: parameters over numeric spec entries, candidates, their keys.

A parameter is written ``KEY=LO:HI:N``: N values evenly spaced from LO to HI (both included)
for the spec entry at the dotted KEY, with list indices as numbers (``anchors.0.position.1``,
``tendons.2.f_y``, ``bodies.0.bars.1.length``, ``margin``). KEY may name several entries,
comma-separated, that take the same value; a leading ``-`` sets the negated value, so
``anchors.1.position.0,-anchors.0.position.0=0.1:1:10`` moves two anchors apart symmetrically.

A design is the full grid over all parameters (the product, N_1 * N_2 * ... candidates) or a
Latin hypercube of K points (scipy.stats.qmc, seeded) in the box [LO, HI] of every parameter
(N is then ignored). Each candidate is the base spec with the values written in, as a plain
dict (the resolved spec); its key is a hash of the canonical JSON of that dict (with the solver
name and grid), so the same design point gives the same key in every run, on every machine.
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec import SpecError

_PARAM = re.compile(r"^\s*(?P<key>[^=]+?)\s*=\s*(?P<lo>[^:]+):(?P<hi>[^:]+):(?P<n>[^:]+)\s*$")
_SEGMENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$|^\d+$")


@dataclass(frozen=True)
class Target:
    """One spec entry a parameter writes: the dotted path and the sign of the written value."""

    path: tuple[str | int, ...]
    sign: float = 1.0

    @property
    def dotted(self) -> str:
        return ("-" if self.sign < 0 else "") + ".".join(str(p) for p in self.path)


@dataclass(frozen=True)
class Param:
    """``name=lo:hi:n``; ``name`` is the column of the results table (the KEY text)."""

    name: str
    targets: tuple[Target, ...]
    lo: float
    hi: float
    n: int

    def values(self) -> np.ndarray:
        return np.linspace(self.lo, self.hi, self.n) if self.n > 1 else np.array([self.lo])


def _split_path(dotted: str, text: str) -> tuple[str | int, ...]:
    parts = dotted.split(".")
    if not all(_SEGMENT.match(p) for p in parts):
        raise SpecError(f"--param {text!r}: {dotted!r} is not a dotted key such as anchors.0.position.1")
    return tuple(int(p) if p.isdigit() else p for p in parts)


def _number(x: str, what: str, text: str) -> float:
    try:
        v = float(x)
    except ValueError:
        raise SpecError(f"--param {text!r}: {what} {x.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise SpecError(f"--param {text!r}: {what} must be finite")
    return v


def parse_param(text: str) -> Param:
    """Parse ``KEY[,KEY...]=LO:HI:N`` (SpecError with one line on bad input)."""
    m = _PARAM.match(text)
    if m is None:
        raise SpecError(f"--param {text!r}: expected KEY=LO:HI:N, e.g. anchors.0.position.1=-0.5:0.5:11")
    targets = []
    for k in m["key"].split(","):
        k = k.strip()
        sign = -1.0 if k.startswith("-") else 1.0
        targets.append(Target(_split_path(k.lstrip("-"), text), sign))
    lo, hi = _number(m["lo"], "LO", text), _number(m["hi"], "HI", text)
    try:
        n = int(m["n"])
    except ValueError:
        raise SpecError(f"--param {text!r}: N {m['n'].strip()!r} is not an integer") from None
    if n < 1:
        raise SpecError(f"--param {text!r}: N must be at least 1")
    name = ",".join(t.dotted for t in targets)
    return Param(name, tuple(targets), lo, hi, n)


def _walk(data: Any, path: tuple, name: str):
    """The container holding the entry at ``path`` and the last segment; SpecError if absent."""
    node = data
    for i, seg in enumerate(path):
        where = ".".join(str(p) for p in path[: i + 1])
        last = i == len(path) - 1
        if isinstance(node, list):
            if not isinstance(seg, int) or not 0 <= seg < len(node):
                raise SpecError(f"--param {name}: {where}: no such list index (the list has {len(node)} entries)")
        elif isinstance(node, dict):
            if seg not in node and not (isinstance(seg, int) and str(seg) in node):
                raise SpecError(f"--param {name}: {where}: no such key in the spec")
            seg = seg if seg in node else str(seg)
        else:
            raise SpecError(f"--param {name}: {where}: the spec entry above it is not a mapping or list")
        if last:
            return node, seg
        node = node[seg]
    raise SpecError(f"--param {name}: empty key")


def check_params(base: dict, params: list[Param]) -> None:
    """Every target must be a numeric entry of the resolved base spec (an optional number that is
    unset, such as a tendon's own f_y, counts). SpecError naming the key otherwise."""
    names = [p.name for p in params]
    if len(set(names)) != len(names):
        raise SpecError(f"--param: {sorted({x for x in names if names.count(x) > 1})[0]!r} is given twice")
    seen: dict[tuple, str] = {}
    for p in params:
        for t in p.targets:
            node, seg = _walk(base, t.path, p.name)
            v = node[seg]
            if isinstance(v, bool) or not (v is None or isinstance(v, (int, float))):
                raise SpecError(f"--param {p.name}: {'.'.join(map(str, t.path))} is not a numeric entry "
                                f"(it holds {type(v).__name__} {v!r:.40})")
            if t.path in seen:
                raise SpecError(f"--param: {'.'.join(map(str, t.path))} is set by both {seen[t.path]!r} and {p.name!r}")
            seen[t.path] = p.name


def resolve(base: dict, params: list[Param], values) -> dict:
    """The base spec with every parameter's value written into its targets (a new dict)."""
    spec = copy.deepcopy(base)
    for p, v in zip(params, values):
        for t in p.targets:
            node, seg = _walk(spec, t.path, p.name)
            node[seg] = float(t.sign * v) + 0.0  # + 0.0: -0.0 and 0.0 give the same key
    return spec


def canonical_json(spec: dict) -> str:
    return json.dumps(spec, sort_keys=True, separators=(",", ":"), allow_nan=False)


def candidate_key(spec: dict, solver: str, grid: int) -> str:
    """The candidate's identity: sha256 (first 16 hex digits) of the canonical JSON of its resolved
    spec together with the solver settings, so that a re-run with another solver or grid into the
    same directory solves afresh instead of reusing rows."""
    payload = {"spec": spec, "solver": solver, "grid": int(grid)}
    return hashlib.sha256(canonical_json(payload).encode()).hexdigest()[:16]


def grid_points(params: list[Param]) -> np.ndarray:
    """The full grid, (prod N_i, len(params)), the last parameter varying fastest."""
    axes = [p.values() for p in params]
    return np.array(list(itertools.product(*axes)), dtype=float).reshape(-1, len(params))


def lhs_points(params: list[Param], samples: int, seed: int) -> np.ndarray:
    """A Latin hypercube of ``samples`` points in the parameter box (scipy.stats.qmc, seeded)."""
    from scipy.stats import qmc

    if samples < 1:
        raise SpecError(f"--samples: need at least 1 sample, got {samples}")
    unit = qmc.LatinHypercube(d=len(params), seed=np.random.default_rng(seed)).random(samples)
    lo = np.array([p.lo for p in params])
    hi = np.array([p.hi for p in params])
    return lo + unit * (hi - lo)  # qmc.scale, but also for LO >= HI


@dataclass(frozen=True)
class SweepPoint:
    index: int  # position in the design (first occurrence)
    key: str
    values: tuple[float, ...]
    spec: dict


def candidates(base: dict, params: list[Param], solver: str, grid: int, samples: int | None = None,
               seed: int = 0) -> list[SweepPoint]:
    """The design's candidates in design order; design points resolving to the same spec are one
    candidate."""
    if not params:
        raise SpecError("--param: give at least one parameter KEY=LO:HI:N")
    check_params(base, params)
    pts = grid_points(params) if samples is None else lhs_points(params, samples, seed)
    out: list[SweepPoint] = []
    seen: set[str] = set()
    for row in pts:
        spec = resolve(base, params, row)
        key = candidate_key(spec, solver, grid)
        if key not in seen:
            seen.add(key)
            out.append(SweepPoint(len(out), key, tuple(float(v) for v in row), spec))
    return out
