"""A saved ``tot solve`` directory, checked before it is trusted (``tot.load_result``).

summary.json is validated against its schema (keys are added over time, so unknown keys are
accepted; known ones must have their types), the stored spec (spec.yaml) against the digest
written beside it at solve time (``problem.spec_sha256``: SHA-256 of the validated spec as
canonical JSON, so comments and formatting do not count), the problem's n, m and tendon names
against the model that spec builds, and samples_<solver>.npz against the spec and the summary:
exactly tot's arrays, float64, shapes (K,), (K-1,), (K, n), (K, m); finite values; s from 0 to 1
increasing; q, qdot, qddot those of the spec's path at (s, sdot, sddot); the tensions those of
the spec's plant (G(q) t = tau at every node); the node times those of the profile (s, sdot,
sddot, sddot_end) (tot.result.Profile.times), and the duration, finite and positive, their last.
Anything else is a SpecError naming the file and what is wrong, in one line.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import zipfile
from pathlib import Path
from typing import Annotated, Literal, Union

import numpy as np

from .errors import SpecError, TotError

SUMMARY_MAX_BYTES = 64 * 2**20  # a summary is a few kB per solver
# tot's own results agree to 0 .. 1.1e-16 (relative to T) on the node times, to 0 .. 3.6e-15 on
# q, qdot, qddot and to 2e-15 (relative to max |tau|) on G t = tau (every solver, eight problems);
# the tolerance leaves five orders of magnitude
RTOL = 1e-9
# samples_<solver>.npz (tot.result.Result.save_samples): name -> shape in K nodes, n, m
ARRAYS = {"s": ("K",), "sdot": ("K",), "sddot": ("K-1",), "sddot_end": ("K-1", 0), "mvc": ("K", 0),
          "time": ("K",), "q": ("K", "n"), "qdot": ("K", "n"), "qddot": ("K", "n"), "tensions": ("K", "m"),
          "saturation": ("K",)}


def spec_digest(spec) -> str:
    """SHA-256 of a validated spec as canonical JSON (sorted keys, every default written out)."""
    text = json.dumps(spec.model_dump(mode="json"), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


# ----------------------------------------------------------------------------- summary.json

@functools.lru_cache(maxsize=1)
def _models():
    from pydantic import BaseModel, ConfigDict, Field, StrictFloat, StrictInt

    from .spec import ALLOCATIONS

    Number = Annotated[Union[StrictInt, StrictFloat], Field(allow_inf_nan=False)]

    class Open(BaseModel):
        model_config = ConfigDict(extra="allow", strict=True)

    class SavedProblem(Open):
        name: str
        spec: str
        n: int = Field(ge=1)
        m: int = Field(ge=0)
        allocation: Literal[ALLOCATIONS]
        tendons: list[str]
        spec_sha256: str = Field(pattern=r"^[0-9a-f]{64}$")

    class SavedSwitch(Open):
        s: Number
        sdot: Number
        kind: str

    class SavedEntry(Open):
        solver: str
        allocation: Literal[ALLOCATIONS]
        grid: int = Field(ge=2)
        status: Literal["optimal", "infeasible", "failed"]
        duration: Number | None
        solve_time_s: Number | None
        message: str
        switch_point_details: list[SavedSwitch]
        certificate: dict

    class SavedSummary(Open):
        problem: SavedProblem
        results: list[SavedEntry]

    return SavedSummary


def read_summary(path: Path) -> dict:
    """summary.json parsed and validated (plain data); SpecError in one line otherwise."""
    from pydantic import ValidationError

    try:
        with path.open("rb") as fh:
            raw = fh.read(SUMMARY_MAX_BYTES + 1)
    except OSError as err:
        raise SpecError(f"{path}: cannot read ({err.strerror or type(err).__name__}); "
                        "not a tot solve output directory") from None
    if len(raw) > SUMMARY_MAX_BYTES:
        raise SpecError(f"{path}: larger than {SUMMARY_MAX_BYTES // 2**20} MB, not a tot summary")
    try:
        data = json.loads(raw, parse_constant=_no_constant)
    except (ValueError, RecursionError) as err:
        raise SpecError(f"{path}: not JSON ({' '.join(str(err).split())[:120]})") from None
    try:
        _models().model_validate(data)
    except ValidationError as err:
        e = err.errors(include_url=False)[0]
        where = ".".join(str(x) for x in e["loc"]) or "<top>"
        msg = "required key missing" if e["type"] == "missing" else e["msg"]
        if where == "problem.spec_sha256" and e["type"] == "missing":
            msg += " (written before tot stored the spec's digest: solve it again)"
        more = f" (and {err.error_count() - 1} more)" if err.error_count() > 1 else ""
        raise SpecError(f"{path}: {where}: {msg}{more}") from None
    for k, e in enumerate(data["results"]):
        _check_certificate(path, k, e["certificate"])
        if e["status"] == "optimal":
            T = e["duration"]
            if T is None or not T > 0:
                raise SpecError(f"{path}: results.{k}.duration: {T!r} is not a positive duration "
                                f"(solver {e['solver']}, optimal)")
    return data


def _no_constant(name: str):
    raise ValueError(f"{name} is not a number in a tot summary")


def _number_or_null(v) -> bool:
    return v is None or isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _residual_ok(r) -> bool:
    """A saved tot.result.Residual: name and formula strings, value and tolerance numbers (or
    null), s a number or null, tendon and limit strings or null."""
    return (isinstance(r, dict) and isinstance(r.get("name"), str) and isinstance(r.get("formula"), str)
            and all(x in r and _number_or_null(r[x]) for x in ("value", "tolerance"))
            and _number_or_null(r.get("s")) and all(r.get(x) is None or isinstance(r[x], str) for x in ("tendon", "limit")))


def _check_certificate(path: Path, k: int, cert: dict) -> None:
    from .result import Certificate

    if "ok" not in cert:
        raise SpecError(f"{path}: results.{k}.certificate.ok: required key missing")
    for key, f in Certificate.__dataclass_fields__.items():
        if key not in cert:
            continue
        v, typ = cert[key], str(f.type)
        if key == "residuals":
            good = isinstance(v, list) and all(_residual_ok(r) for r in v)
        elif typ == "bool":
            good = isinstance(v, bool)
        elif typ == "int":
            good = isinstance(v, int) and not isinstance(v, bool)
        elif typ.startswith("str"):
            good = v is None and "None" in typ or isinstance(v, str)
        else:  # float fields: a number, or null for NaN (tot.result._num)
            good = v is None or isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if not good:
            raise SpecError(f"{path}: results.{k}.certificate.{key}: {_short(v)} is not a valid {typ}")


# ----------------------------------------------------------------------------- spec and samples

def check_spec(d: Path, summary: dict, spec, problem) -> None:
    """The stored spec is the one the result was solved for, and builds the problem described."""
    info = summary["problem"]
    if spec_digest(spec) != info["spec_sha256"]:
        raise SpecError(f"{d}: the stored spec ({spec.name!r}) is not the spec this result was solved for "
                        "(its SHA-256 differs from problem.spec_sha256 in summary.json)")
    model = problem.model
    got = {"name": problem.name, "n": model.n, "m": model.m, "tendons": list(model.tendon_names)}
    for key, value in got.items():
        if info[key] != value:
            raise SpecError(f"{d}: summary.json problem.{key} is {_short(info[key])}, the spec's is {_short(value)}")


def read_samples(npz: Path, n: int, m: int) -> dict[str, np.ndarray]:
    """The arrays of samples_<solver>.npz, shapes checked from the headers before any is read."""
    try:
        with zipfile.ZipFile(npz) as zf:
            shapes = {}
            for info in zf.infolist():
                name = info.filename.removesuffix(".npy")
                if name not in ARRAYS or name in shapes:
                    raise SpecError(f"{npz}: unexpected member {_short(info.filename)}")
                with zf.open(info) as fh:
                    version = np.lib.format.read_magic(fh)
                    read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                            else np.lib.format.read_array_header_2_0)
                    shape, _, dtype = read(fh)
                if dtype != np.dtype("<f8"):
                    raise SpecError(f"{npz}: {name} has dtype {dtype}, expected float64")
                shapes[name] = shape
        missing = [k for k in ARRAYS if k not in shapes]
        if missing:
            raise SpecError(f"{npz}: missing {', '.join(missing)}")
        K = shapes["s"][0] if len(shapes["s"]) == 1 else -1
        if K < 2:
            raise SpecError(f"{npz}: s has shape {shapes['s']}, expected at least 2 nodes")
        dims = {"K": K, "K-1": K - 1, "n": n, "m": m, 0: 0}
        for name, want in ARRAYS.items():
            allowed = [(dims[want[0]],)] if len(want) == 1 else (
                [(dims[want[0]],), (0,)] if want[1] == 0 else [(dims[want[0]], dims[want[1]])])
            if tuple(shapes[name]) not in allowed:
                raise SpecError(f"{npz}: {name} has shape {tuple(shapes[name])}, expected "
                                f"{' or '.join(str(a) for a in allowed)} (K = {K} nodes, n = {n}, m = {m})")
        with np.load(npz, allow_pickle=False) as z:
            return {k: z[k] for k in ARRAYS}
    except SpecError:
        raise
    except (OSError, ValueError, EOFError, KeyError, MemoryError, zipfile.BadZipFile, NotImplementedError) as err:
        raise SpecError(f"{npz}: unreadable or truncated ({type(err).__name__}: "
                        f"{' '.join(str(err).split())[:100]})") from None


def check_samples(npz: Path, z: dict[str, np.ndarray], duration: float, problem) -> None:
    """Values: finite, s from 0 to 1 increasing, q = q(s), node times of the profile, T = t_K."""
    from .result import Profile

    for name in ARRAYS:
        v = z[name]
        if name == "mvc":
            bad = np.isnan(v).any() or (v < 0).any()  # +inf: no bound at that s
        elif name == "saturation" and problem.model.m == 0:
            bad = False  # NaN without tendons
        else:
            bad = not np.all(np.isfinite(v))
        if bad:
            raise SpecError(f"{npz}: {name} has values that are not finite (or a negative MVC)")
    s, sdot, t = z["s"], z["sdot"], z["time"]
    if s[0] != 0.0 or s[-1] != 1.0 or np.any(np.diff(s) <= 0):
        raise SpecError(f"{npz}: s must increase from 0 to 1 (got {s[0]:.6g} .. {s[-1]:.6g})")
    if np.any(sdot < 0):
        raise SpecError(f"{npz}: sdot has negative values")
    if not (math.isfinite(duration) and duration > 0):
        raise SpecError(f"{npz}: duration {duration!r} is not a positive duration")
    tol = RTOL * duration
    if t[0] != 0.0 or abs(t[-1] - duration) > tol:
        raise SpecError(f"{npz}: node times run from {t[0]:.9g} to {t[-1]:.9g} s, the summary's duration "
                        f"is {duration:.9g} s")
    a_end = z["sddot_end"] if z["sddot_end"].size else None
    with np.errstate(all="ignore"):
        times = Profile(s, sdot ** 2, a=z["sddot"], a_end=a_end).times()
    err = np.max(np.abs(times - t)) if np.all(np.isfinite(times)) else math.inf
    if not err <= tol:
        raise SpecError(f"{npz}: the node times are not those of the stored profile (s, sdot, sddot): "
                        f"off by {err:.3g} s")
    path = problem.require_path()
    qs, qss = path(s, 1), path(s, 2)
    a = np.append(z["sddot"], (z["sddot_end"] if z["sddot_end"].size else z["sddot"])[-1])  # right side
    want = {"q": path(s, 0), "qdot": qs * sdot[:, None], "qddot": qs * a[:, None] + qss * (sdot ** 2)[:, None]}
    for name, v in want.items():
        err = float(np.max(np.abs(v - z[name])))
        if not err <= RTOL * (1.0 + float(np.max(np.abs(v)))):
            raise SpecError(f"{npz}: {name} is not that of the spec's path at the stored s, sdot, sddot "
                            f"(off by {err:.3g})")
    model = problem.model
    if model.m:  # the tensions produce the torque of the spec's plant: G(q) t = tau (eq. 2)
        K = len(s)
        tau, G = model.mapped("inverse_dynamics", K)(z["q"].T, z["qdot"].T, z["qddot"].T)
        tau = np.asarray(tau).T
        res = np.einsum("kij,kj->ki", model.unstack_G(G, K), z["tensions"]) - tau
        err = float(np.max(np.abs(res)))
        if not err <= RTOL * (1.0 + float(np.max(np.abs(tau)))):
            raise SpecError(f"{npz}: the tensions do not produce the torques of the stored spec's plant "
                            f"(|G t - tau| up to {err:.3g} N m)")


def _short(x) -> str:
    r = repr(x)
    return r if len(r) <= 60 else r[:60] + "..."


__all__ = ["ARRAYS", "RTOL", "check_samples", "check_spec", "read_samples", "read_summary", "spec_digest"]


def load_result(directory: str | Path, solver: str | None = None):
    """A Result rebuilt from a ``tot solve`` output directory (summary.json and
    samples_<solver>.npz), with its problem attached (from spec.yaml in the directory, else the
    spec path recorded in summary.json). ``solver`` defaults to the first optimal one.

    Everything read is checked first (tot.saved: the summary's schema, the spec against the
    digest stored at solve time, the samples' shapes and values against the spec and the
    summary): a broken or tampered directory is a SpecError in one line."""
    from .problem import Problem
    from .result import Certificate, Result, Status, SwitchPoint
    from .spec import load_spec

    d = Path(directory)
    summary = read_summary(d / "summary.json")
    entries = [r for r in summary["results"] if r["status"] == "optimal" and (solver is None or r["solver"] == solver)]
    if not entries:
        raise TotError(f"{d}: no optimal result" + (f" of solver {solver!r}" if solver else ""))
    e = entries[0]
    npz = d / f"samples_{e['solver']}.npz"
    if not npz.is_file():
        raise SpecError(f"{npz}: missing")
    spec_file = d / "spec.yaml"
    spec = load_spec(spec_file if spec_file.exists() else summary["problem"]["spec"])
    problem = Problem.from_spec(spec)
    check_spec(d, summary, spec, problem)
    if e["allocation"] != problem.allocation:
        problem = problem.replace(allocation=e["allocation"])
    z = read_samples(npz, problem.model.n, problem.model.m)
    check_samples(npz, z, float(e["duration"]), problem)
    cert = Certificate.from_summary(e["certificate"])
    res = Result(e["solver"], e["allocation"], int(e["grid"]), Status.OPTIMAL, duration=float(e["duration"]),
                 solve_time_s=float("nan") if e["solve_time_s"] is None else float(e["solve_time_s"]),
                 message=e["message"],
                 switch_points=[SwitchPoint(sp["s"], sp["sdot"], sp["kind"]) for sp in e["switch_point_details"]],
                 certificate=cert, **z)
    res.problem = problem
    return res
