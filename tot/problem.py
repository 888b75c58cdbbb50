"""Problem: model + path + limits + allocation mode, solver-agnostic (Sec. 5).

A Problem is rebuilt from its spec alone (``Problem.from_spec``), so it can be re-created
inside a worker process of a design sweep.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np

from .allocation.box import TensionBox
from .errors import TotError
from .model import Model, build_model
from .path import Path, make_path
from .path.paths import check_path
from .spec import ALLOCATIONS, Spec, SpecError, load_spec



@dataclass(frozen=True)
class PathCoeffs:
    """Path dynamics on a set of s values (eq. 4 in canonical form), all arrays over s:
    q, qs = q', qss = q'' (N, n); m_s, c_s, g_s (N, n): tau = m_s a + c_s b + g_s; G (N, n, m)."""

    s: np.ndarray
    q: np.ndarray
    qs: np.ndarray
    qss: np.ndarray
    m_s: np.ndarray
    c_s: np.ndarray
    g_s: np.ndarray
    G: np.ndarray

    def take(self, idx: np.ndarray) -> "PathCoeffs":
        """The coefficients at the points ``idx`` (e.g. to repeat shared points)."""
        return PathCoeffs(*(getattr(self, f)[idx] for f in
                            ("s", "q", "qs", "qss", "m_s", "c_s", "g_s", "G")))


def _plain(value):
    """Spec data from a pydantic object, numpy array or number as plain Python data."""
    if hasattr(value, "model_dump"):
        return value.model_dump(mode="python")
    if isinstance(value, (np.ndarray, np.generic)):
        return value.tolist()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_plain(v) for v in value)
    return value


def _vec(value, n: int, key: str) -> np.ndarray | None:
    if value is None:
        return None
    v = np.broadcast_to(np.asarray(value, dtype=float), (n,)) if np.ndim(value) == 0 else np.asarray(value, float)
    if v.shape != (n,):
        raise SpecError(f"limits.{key}: {v.size} values, expected {n}")
    if np.any(v <= 0):
        raise SpecError(f"limits.{key}: limits must be positive")
    return v.copy()


EDGE_RTOL = 1e-12  # Backoff.at: how near an edge (of the span) a point counts as on it


@dataclass(frozen=True, eq=False)
class Backoff:
    """A piecewise-constant back-off over s (tot.solvers.base): on segment k = [edges_k,
    edges_k+1] tendon j's bounds move in by lo_by[k, j], hi_by[k, j] (N) and limit L's cap i is
    scaled by 1 - caps[L][k, i]. At an edge both adjacent segments' values apply (the larger)."""

    edges: np.ndarray  # (N + 1,)
    lo_by: np.ndarray  # (N, m)
    hi_by: np.ndarray  # (N, m)
    caps: dict  # limit name -> (N, n)

    def at(self, s, x: np.ndarray) -> np.ndarray:
        """x (N, r) per segment at the points s (K,): (K, r), the max over the segments holding s
        (a point within EDGE_RTOL of the span from an edge counts as on it: s rounds differently
        in different grids)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        last, eps = len(self.edges) - 2, EDGE_RTOL * (self.edges[-1] - self.edges[0])
        right = np.clip(np.searchsorted(self.edges, s + eps, "right") - 1, 0, last)
        left = np.clip(np.searchsorted(self.edges, s - eps, "left") - 1, 0, last)
        return np.maximum(x[right], x[left])

    def tension(self, s) -> tuple[np.ndarray, np.ndarray]:
        """(lo_by, hi_by) at the points s, each (K, m)."""
        return self.at(s, self.lo_by), self.at(s, self.hi_by)

    def cap(self, name: str, s) -> np.ndarray | None:
        """The factor (K, n) on limit ``name``'s caps at the points s (None: not backed off)."""
        by = self.caps.get(name)
        return None if by is None else 1.0 - self.at(s, by)


@dataclass(frozen=True, repr=False)
class Problem:
    """A plant (model), a path q(s), limits and an allocation mode: everything a solver needs.

    Build it with ``Problem.from_file(yaml)``, ``Problem.from_dict(data)`` (the same layout as
    plain Python data) or ``Problem.from_spec(spec)``; change settings
    with ``replace(...)`` (validated like a spec)."""

    spec: Spec
    model: Model
    path: Path | None
    allocation: str
    margin: float
    qdot_max: np.ndarray | None = None
    qddot_max: np.ndarray | None = None
    tau_max: np.ndarray | None = None
    tension_rate: np.ndarray | None = None  # (m,) N/s, |tdot_j| <= tension_rate_j (tot.smoothing)
    tau_rate: np.ndarray | None = None  # (n,) N m/s, |taudot_i| <= tau_rate_i (tot.smoothing)
    sdot_start: float = 0.0
    sdot_end: float = 0.0
    backoff: Backoff | None = None  # the grid solvers' local back-off (tot.solvers.base), else None

    @classmethod
    def from_spec(cls, spec: Spec, model: Model | None = None, _path: Path | None = None) -> "Problem":
        """Build from a validated Spec (a worker process can rebuild a Problem from its spec);
        ``model`` reuses an already compiled model of the same plant."""
        model = model or build_model(spec)
        n = model.n
        if spec.q0 is not None and len(spec.q0) != n:
            raise SpecError(f"q0: {len(spec.q0)} values, expected {n}")
        path = _path or make_path(spec, model)
        if path is not None and _path is None:
            check_path(path)  # not finite, not continuous or stopping (q' = 0): rejected here, with the s
        return cls(spec=spec, model=model, path=path, allocation=spec.allocation,
                   margin=spec.margin, qdot_max=_vec(spec.limits.qdot, n, "qdot"),
                   qddot_max=_vec(spec.limits.qddot, n, "qddot"), tau_max=_vec(spec.limits.tau, n, "tau"),
                   tension_rate=_vec(spec.limits.tension_rate, model.m, "tension_rate"),
                   tau_rate=_vec(spec.limits.tau_rate, n, "tau_rate"),
                   sdot_start=spec.sdot_start, sdot_end=spec.sdot_end)

    @classmethod
    def from_dict(cls, data: dict, source: str = "", base_dir=None) -> "Problem":
        """Build from plain Python data laid out as a YAML spec (docs/spec.md), validated exactly
        like a spec file (``tot.spec.parse_spec``: SpecError naming the key, ``source: key:
        message`` when a source name is given); no YAML file is needed. Files the spec names
        (a URDF body's ``file``) are relative to ``base_dir`` (default: the current directory)."""
        from .spec import parse_spec

        return cls.from_spec(parse_spec(data, source, base_dir))

    @classmethod
    def from_file(cls, path: str | FsPath) -> "Problem":
        """Load and validate a YAML spec (docs/spec.md) and build its model."""
        return cls.from_spec(load_spec(path))

    # Problem fields that replace() maps onto limits.<key> of the spec
    _LIMIT_FIELDS = {"qdot_max": "qdot", "qddot_max": "qddot", "tau_max": "tau",
                     "tension_rate": "tension_rate", "tau_rate": "tau_rate"}
    # spec keys that Problem.from_spec reads itself: every other key is the plant (rebuilt)
    _PROBLEM_KEYS = ("name", "description", "q0", "path", "allocation", "margin", "limits",
                     "sdot_start", "sdot_end")

    def replace(self, **changes) -> "Problem":
        """A copy with some settings changed, validated exactly like a spec (SpecError naming
        the key): the Problem that the spec with these changes builds. Keys: any top-level spec
        key, given whole as in a spec file (``limits={"qdot": 1}`` replaces every limit; the
        plant keys rebuild the model), and the Problem fields qdot_max, qddot_max, tau_max,
        tension_rate, tau_rate (scalar, list or None; applied after ``limits``)."""
        from .spec import Spec, parse_spec

        valid = sorted(set(Spec.model_fields) | set(self._LIMIT_FIELDS))
        unknown = [k for k in changes if k not in valid]
        if unknown:
            raise SpecError(f"replace: unknown key {unknown[0]!r}; valid keys: {', '.join(valid)}")
        data = self.spec.model_dump(mode="python")
        for key, value in changes.items():
            if key in Spec.model_fields:
                data[key] = _plain(value)
        for key, value in changes.items():
            if key in self._LIMIT_FIELDS and isinstance(data["limits"], dict):  # else parse_spec says why
                data["limits"] = {**data["limits"], self._LIMIT_FIELDS[key]: _plain(value)}
        spec = parse_spec(data, f"{self.name} (replace)")
        same_plant = all(getattr(spec, k) == getattr(self.spec, k)
                         for k in Spec.model_fields if k not in self._PROBLEM_KEYS)
        model = None
        if same_plant:  # the compiled model, its caches shared, carrying the new spec
            model = dataclasses.replace(self.model, spec=spec, _maps=self.model._maps)
        same_path = same_plant and spec.path == self.spec.path
        return Problem.from_spec(spec, model=model, _path=self.path if same_path else None)

    def __repr__(self) -> str:
        m = self.model
        lim = [k for k, v in (("qdot", self.qdot_max), ("qddot", self.qddot_max), ("tau", self.tau_max))
               if v is not None]
        path = type(self.spec.path).__name__.replace("Path", "").lower() if self.path is not None else "none"
        return (f"Problem({self.name!r}: n = {m.n}, m = {m.m} tendons, path {path}, allocation "
                f"{self.allocation}, margin {self.margin:g}" + (f", limits {'/'.join(lim)}" if lim else "") + ")")

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def has_tendons(self) -> bool:
        return self.model.m > 0

    @property
    def needs_dynamics(self) -> bool:
        """Whether any constraint involves tau (tendons or torque limits)."""
        return self.has_tendons or self.tau_max is not None

    @property
    def q0(self) -> np.ndarray:
        if self.spec.q0 is not None:
            return np.asarray(self.spec.q0, dtype=float)
        if self.path is not None:
            return self.path(0.0)[0]
        return np.zeros(self.model.n)

    @property
    def box(self) -> TensionBox:
        """The tension box t_min <= t <= f_y of the model with the problem's margin delta (Theorem 1)
        (built once per problem: the certificate asks for it at every chunk)."""
        box = self.__dict__.get("_box")
        if box is None:
            box = TensionBox(self.model.t_min, self.model.t_max).shrink(self.margin)
            object.__setattr__(self, "_box", box)  # frozen dataclass: a cache, not a field
        return box

    def tension_box(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of :attr:`box`: t_d -/+ delta (f_y - t_min)/2."""
        box = self.box
        return box.lo, box.hi

    def tension_box_at(self, s) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) at the points s (K,), each (K, m): :attr:`box` moved in by :attr:`backoff`."""
        box, K = self.box, len(np.atleast_1d(s))
        lo, hi = np.broadcast_to(box.lo, (K, box.m)), np.broadcast_to(box.hi, (K, box.m))
        if self.backoff is None:
            return lo.copy(), hi.copy()
        lo_by, hi_by = self.backoff.tension(s)
        return lo + lo_by, hi - hi_by

    def cap_at(self, name: str, cap: np.ndarray | None, s) -> np.ndarray | None:
        """Limit ``name``'s cap (n,) at the points s: (n,) without back-off there, else (K, n)."""
        if cap is None or self.backoff is None:
            return cap
        f = self.backoff.cap(name, s)
        return cap if f is None else cap * f

    def require_path(self) -> Path:
        if self.path is None:
            raise TotError(f"{self.name}: the spec has no path to follow")
        return self.path

    def coeffs(self, s) -> PathCoeffs:
        """Evaluate the path dynamics at every s in one batch call (compiled: tot.model.compiled)."""
        path = self.require_path()
        s = np.atleast_1d(np.asarray(s, dtype=float))
        q, qs, qss = path(s, 0), path(s, 1), path(s, 2)
        N, n = len(s), self.model.n
        if not self.needs_dynamics:  # kinematic limits only: tau is never formed
            z = np.zeros((N, n))
            return PathCoeffs(s, q, qs, qss, z, z, z, np.zeros((N, n, 0)))
        m_s, c_s, g_s, G = self.model.batch("path_coeffs")(q, qs, qss)  # compiled, one C loop
        if self.model.m == 0:
            G = np.zeros((N, n, 0))
        G = np.asarray(G).reshape(N, n, self.model.m)  # one tendon: the batch gives (N, n)
        m_s, c_s, g_s = (np.asarray(x).reshape(N, n) for x in (m_s, c_s, g_s))
        return PathCoeffs(s, q, qs, qss, m_s, c_s, g_s, G)
