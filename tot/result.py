"""One result type for every solver: status, phase-plane profile, time samples, certificate."""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from enum import Enum
from pathlib import Path

import numpy as np


class Status(str, Enum):
    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    FAILED = "failed"


@dataclass(frozen=True)
class SwitchPoint:
    s: float
    sdot: float
    kind: str  # "tangent", "discontinuity", "singular", "acc-dec" (where g switches to f)


class Profile:
    """What a back-end returns (``Solver.profile``): grid s (K,), b = sdot^2 (K,), optional a at
    the start of every segment (K-1,) (default: constant a per segment, a = diff(b) / (2 ds)),
    optional a_end at the end of every segment (K-1,) (default: a_end = a), MVC b values on s,
    switch points, optional time at every s (K,) (default: the representation's own segment
    times, :meth:`times`), extra diagnostics (floats go into the JSON summary).

    Representation (tot.hermite): on a segment with a_end_k == a_k, constant a and b linear in s
    (the grid scheme); otherwise b is the cubic Hermite through (b_k, b' = 2 a_k) and
    (b_k+1, b' = 2 a_end_k), and a = b' / 2 of that cubic."""

    def __init__(self, s, b, a=None, a_end=None, mvc_b=None, switch_points=(), time=None, **extra):
        self.s = np.asarray(s, dtype=float)
        self.b = np.maximum(np.asarray(b, dtype=float), 0.0)
        ds = np.diff(self.s)
        self.a = np.diff(self.b) / (2 * ds) if a is None else np.asarray(a, dtype=float)
        self.a_end = self.a if a_end is None else np.asarray(a_end, dtype=float)
        if self.a_end.shape != self.a.shape:
            raise ValueError(f"Profile: a_end has shape {self.a_end.shape}, a {self.a.shape}")
        self.mvc_b = None if mvc_b is None else np.asarray(mvc_b, dtype=float)
        self.switch_points: list[SwitchPoint] = list(switch_points)
        self.time = None if time is None else np.asarray(time, dtype=float)
        self.extra = extra
        self._dt = None  # segment_times(), computed once (s, b, a, a_end are not changed afterwards)

    @property
    def curved(self) -> np.ndarray:
        """The segments that are Hermite cubics (a_end != a)."""
        from .hermite import curved

        return curved(self.a, self.a_end)

    def at(self, w):
        """(s, a, b) at positions w in [0, 1] (scalar or 1-D) of every segment, each (K-1, len w)
        (w scalar: (K-1,)), by the representation (linear b where a_end == a, else the cubic)."""
        from .hermite import at

        ww = np.atleast_1d(np.asarray(w, dtype=float))
        shape = (len(self.s) - 1,) if np.ndim(w) == 0 else (len(self.s) - 1, len(ww))
        return tuple(x.reshape(shape) for x in at(self.s, self.b, self.a, self.a_end, ww))

    def segment_times(self) -> np.ndarray:
        """Exact time of every segment for the representation (tot.hermite.segment_times),
        computed on the first call (the solver's times, finish() and the certificate share it)."""
        if self._dt is None:
            from .hermite import segment_times

            if not np.any(self.curved):  # today's constant-a profile: the closed form
                from .constraints.discretization import segment_times as chord_times

                self._dt = chord_times(self.s, self.b)
            else:
                self._dt = segment_times(self.s, self.b, self.a, self.a_end)
        return self._dt

    def times(self) -> np.ndarray:
        """Time at every node (K,): the cumulative sum of :meth:`segment_times`."""
        return np.concatenate([[0.0], np.cumsum(self.segment_times())])

    @property
    def duration(self) -> float:
        """Traversal time of the profile: the sum of :meth:`segment_times` (for a constant-a
        profile tot.constraints.discretization.duration)."""
        return float(np.sum(self.segment_times()))


@dataclass
class Residual:
    """One named check of a certificate (as qpsolvers' ``Solution`` residuals): ``value``, the
    worst of ``formula`` over the checked samples, passes when ``value <= tolerance`` (NaN
    fails). Where the worst value lies: ``s``, ``tendon`` (a tendon name or ``tau[i]``),
    ``limit`` (a registered limit's name); None where it does not apply."""

    name: str
    formula: str
    value: float
    tolerance: float
    s: float | None = None
    tendon: str | None = None
    limit: str | None = None

    @property
    def ok(self) -> bool:
        return bool(self.value <= self.tolerance)

    def summary(self) -> dict:
        """The JSON form: the fields, non-finite numbers as null, and ``ok``."""
        return {"name": self.name, "formula": self.formula, "value": _num(self.value),
                "tolerance": _num(self.tolerance), "ok": self.ok, "s": _num(self.s),
                "tendon": self.tendon, "limit": self.limit}


@dataclass
class Certificate:
    """Independent check of a returned trajectory, as a list of named :class:`Residual` checks
    (``residuals``; ``ok`` = all pass), with the figures each is made of kept as attributes.

    Bang-bang results (tot.certify): tau recomputed from M, V, g of the model on a dense
    resampling (positions 0, 1/4, 1/2, 3/4, 1 of every segment, so every node with the
    accelerations of both adjacent segments), tensions allocated by the problem's mode, and a
    bound of every excess over whole segments (samples plus a second-difference remainder)
    checked against the tolerance: per tendon max(tolerance x box width, tolerance_floor), per
    limit tolerance x its cap. ``max_violation`` and ``limit_violation`` are the excesses at the
    points the grid solvers enforce (start, midpoint, end). Smooth results (tot.smoothing.common)
    add the rate residual: ``max_rate`` .. ``end_tension_error`` (NaN for bang-bang results)."""

    max_violation: float = float("nan")  # N, worst tension beyond the (margin-shrunk) box
    max_violation_rel: float = float("nan")  # / max f_y
    worst_s: float | None = None
    worst_tendon: str | None = None
    max_residual: float = float("nan")  # |G t - tau|_inf, N m
    limit_violation: float = 0.0  # worst relative excess of qdot / qddot / tau limits
    sdot_start: float = float("nan")
    sdot_end: float = float("nan")
    boundary_error: float = float("nan")
    max_violation_between: float = float("nan")  # N, at the quarter points of every segment
    limit_violation_between: float = float("nan")
    samples: int = 0
    ok: bool = False
    tolerance: float = 1e-6  # per tendon x the width of its box; per limit x its cap
    # the verdict (tot.certify): a bound of the excess over whole segments, not only at samples
    max_violation_bound: float = float("nan")  # N, worst tension excess anywhere (tot.segment_bound)
    violation_ratio: float = float("nan")  # worst bound / that tendon's tolerance: ok needs <= 1
    limit_violation_bound: float = float("nan")  # worst relative limit excess anywhere: ok needs <= tolerance
    bound_s: float | None = None  # segment midpoint of the worst ratio when it exceeds 1
    bound_tendon: str | None = None
    tolerance_floor: float = float("nan")  # N, the absolute floor of every tendon's tolerance
    tolerance_min: float = float("nan")  # N, the smallest tendon tolerance
    samples_per_segment: int = 0  # equally spaced positions per segment (both ends included)
    # smooth results only (the rate residual and its companions; NaN / None otherwise)
    max_rate: float = float("nan")  # worst |tdot| / R (or |taudot| / tau_rate)
    worst_rate_s: float | None = None
    worst_rate_tendon: str | None = None
    rate_fd_error: float = float("nan")  # |analytic - finite-difference rate| / R, worst
    tension_jump: float = float("nan")  # N, worst jump of t between neighbouring samples beyond the slope
    rate_jump: float = float("nan")  # worst |tdot_k+1 - tdot_k| / R between neighbouring samples
    end_tension_error: float = float("nan")  # N, |t - static allocation| at fixed ends
    residuals: list[Residual] = field(default_factory=list)  # the checks; ok = all pass

    OPTIONAL = ("worst_s", "worst_tendon", "bound_s", "bound_tendon", "worst_rate_s", "worst_rate_tendon")

    def residual(self, name: str) -> Residual:
        """The residual called ``name`` (KeyError if this certificate has none)."""
        for r in self.residuals:
            if r.name == name:
                return r
        raise KeyError(f"{name!r}: not a residual of this certificate "
                       f"({', '.join(r.name for r in self.residuals) or 'none'})")

    def failed(self) -> list[Residual]:
        """The residuals that do not pass."""
        return [r for r in self.residuals if not r.ok]

    def decide(self) -> bool:
        """Set and return ``ok``: every residual passes (none: not certified)."""
        self.ok = bool(self.residuals) and all(r.ok for r in self.residuals)
        return self.ok

    def summary(self) -> dict:
        """The JSON form (keys are a contract): every field, non-finite floats as null, the
        residuals as a list of dicts (:meth:`Residual.summary`)."""
        out = {}
        for k in self.__dataclass_fields__:
            v = getattr(self, k)
            out[k] = [r.summary() for r in v] if k == "residuals" else (_num(v) if isinstance(v, float) else v)
        return out

    @classmethod
    def from_summary(cls, d: dict) -> Certificate:
        """The certificate of a saved summary (null: NaN, or None where a field is optional)."""
        kw = {k: (float("nan") if v is None and k not in cls.OPTIONAL else v)
              for k, v in d.items() if k in cls.__dataclass_fields__ and k != "residuals"}
        kw["residuals"] = [Residual(r["name"], r["formula"], _nan(r["value"]), _nan(r["tolerance"]), r.get("s"),
                                    r.get("tendon"), r.get("limit")) for r in d.get("residuals") or ()]
        return cls(**kw)

    def __repr__(self) -> str:
        if not self.samples:
            return "Certificate(not checked)"
        verdict = "ok" if self.ok else "FAILED"
        where = f" at s = {self.worst_s:.4g} ({self.worst_tendon})" if self.worst_s is not None else ""
        failed = "".join(f", {r.name} {r.value:.3g} > {r.tolerance:.3g}" for r in self.failed())
        return (f"Certificate({verdict}: violation {self.max_violation:.2e} N{where}, residual "
                f"{self.max_residual:.1e}, boundary error {self.boundary_error:.1e}, {self.samples} samples"
                f"{failed})")


def _nan(x):
    return float("nan") if x is None else float(x)


@dataclass
class Result:
    solver: str
    allocation: str
    grid: int
    status: Status
    duration: float = float("nan")
    solve_time_s: float = float("nan")
    message: str = ""
    fail_s: float | None = None
    s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sdot: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sddot: np.ndarray = field(default_factory=lambda: np.zeros(0))  # a at each segment's start (len(s) - 1)
    # a at each segment's end (len(s) - 1; == sddot on constant-a segments; empty: == sddot)
    sddot_end: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mvc: np.ndarray = field(default_factory=lambda: np.zeros(0))  # sdot on the MVC at s
    switch_points: list[SwitchPoint] = field(default_factory=list)
    time: np.ndarray = field(default_factory=lambda: np.zeros(0))  # at the nodes s
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    qdot: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    qddot: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    tensions: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    saturation: np.ndarray = field(default_factory=lambda: np.zeros(0))
    certificate: Certificate = field(default_factory=Certificate)
    extra: dict = field(default_factory=dict)
    # the Problem solved (set by Solver.solve and tot.solve; not saved): for trajectory()
    problem: object = field(default=None, repr=False, compare=False)

    @property
    def ok(self) -> bool:
        """Optimal and certified."""
        return self.status == Status.OPTIMAL and self.certificate.ok

    def __repr__(self) -> str:
        head = f"Result({self.solver}, {self.allocation}, N = {self.grid}, {self.status.value}"
        if self.status == Status.OPTIMAL:
            cert = "certified" if self.certificate.ok else "certificate FAILED"
            sw = ", ".join(f"{sp.s:.3g}" for sp in self.switch_points)
            sw = f"switches at s = [{sw}], " if sw else ""
            return (f"{head}, T = {self.duration:.6g} s, {cert} (violation "
                    f"{self.certificate.max_violation:.1e} N), {sw}"
                    f"solve {self.solve_time_s:.3f} s)")
        return f"{head}: {self.message})"

    def trajectory(self, problem=None, tensions: str = "model"):
        """The solution as a function of time: a :class:`tot.trajectory.Trajectory` that
        evaluates s, sdot, sddot, q, qdot, qddot, tensions and saturation at any t (vectorized).

        ``problem`` defaults to the one this result was solved for. ``tensions="model"``
        recomputes tau by inverse dynamics and allocates it (tot.certify.tensions_for);
        ``"interp"`` interpolates the stored samples linearly in t (no problem needed for them).
        """
        from .trajectory import Trajectory

        return Trajectory(self, problem if problem is not None else self.problem, tensions=tensions)

    def summary(self) -> dict:
        """The JSON summary (keys are a contract: add freely, never rename or drop)."""
        return {
            "solver": self.solver,
            "allocation": self.allocation,
            "grid": self.grid,
            "status": self.status.value,
            "duration": _num(self.duration),
            "solve_time_s": _num(self.solve_time_s),
            "switch_points": [sp.s for sp in self.switch_points],
            "switch_point_details": [asdict(sp) for sp in self.switch_points],
            "message": self.message,
            "fail_s": self.fail_s,
            "certificate": self.certificate.summary(),
            **{k: v for k, v in self.extra.items() if isinstance(v, (int, float, str, bool, type(None)))},
        }

    def save_samples(self, path: str | Path) -> None:
        # not compressed: float samples barely deflate, and deflating costs time on every solve
        # (figures: benchmarks/speed.md; np.load reads either)
        np.savez(path, s=self.s, sdot=self.sdot, sddot=self.sddot, sddot_end=self.sddot_end,
                 mvc=self.mvc, time=self.time, q=self.q, qdot=self.qdot, qddot=self.qddot,
                 tensions=self.tensions, saturation=self.saturation)


def _num(x):
    if x is None:
        return None
    x = float(x)
    return x if np.isfinite(x) else None


def write_json(path: str | Path, payload: dict) -> None:
    """Write atomically (tot.output.write_text): a crash leaves no half-written file, concurrent
    writers never share a temporary name, a symlink is followed and a device or FIFO is written
    directly, never replaced."""
    from .output import write_text

    write_text(path, json.dumps(payload, indent=2))
