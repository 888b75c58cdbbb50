"""Helpers shared by the subcommands: loading a spec, parsing vectors.

Command modules import only the standard library and tot's light modules at module level
(errors, output, commands.ui); numpy, pydantic, CasADi and the solvers are imported inside
``run`` so that building the parser (``tot --help``) stays fast.
"""
from __future__ import annotations

import math
from pathlib import Path

from ..errors import SpecError


def spec_path(arg: str | None) -> Path:
    from ..spec import default_spec_path

    return Path(arg) if arg else default_spec_path()


def load(arg: str | None):
    from ..spec import load_spec

    from . import ui

    with ui.status("reading the spec"):
        return load_spec(spec_path(arg))


def parse_vector(text: str | None, n: int, flag: str):
    """'0.1,-0.2,0.3' -> array of n finite floats, or SpecError naming the flag."""
    if text is None:
        return None
    import numpy as np

    try:
        vals = [float(x) for x in text.split(",") if x.strip() != ""]
    except ValueError:
        raise SpecError(f"{flag}: expected {n} comma-separated numbers, got {text[:40]!r}") from None
    if len(vals) != n:
        raise SpecError(f"{flag}: expected {n} values, got {len(vals)}")
    if not all(math.isfinite(v) for v in vals):
        raise SpecError(f"{flag}: values must be finite")
    return np.array(vals)


# ----------------------------------------------------------------------------- statuses
# A Result's status is optimal only when its certificate passes (tot.certify.finish); the
# commands show the solver's own verdict and the certificate side by side.

def solver_status(r) -> str:
    """The solver's own verdict: optimal / infeasible / failed (a profile the solver returned
    whose certificate then failed is "optimal" here)."""
    return "optimal" if r.extra.get("certificate_failed") else r.status.value


def certified(r) -> bool:
    return r.status.value == "optimal" and bool(r.certificate.ok)


def verdict(r) -> str:
    """certified / uncertified (the solver returned a profile, its certificate fails) / infeasible / failed."""
    own = solver_status(r)
    if own != "optimal":
        return own
    return "certified" if certified(r) else "uncertified"


def has_duration(r) -> bool:
    return solver_status(r) == "optimal" and math.isfinite(r.duration)


def status_keys(r) -> dict:
    """Keys added to a result's JSON summary (its own keys stay as they are)."""
    return {"solver_status": solver_status(r), "certified": certified(r), "verdict": verdict(r)}


def certificate_failures(r) -> list[str]:
    """Which checks of the certificate failed, each with its excess (never a zero or s = None)."""
    c = r.certificate
    tol = c.tolerance if math.isfinite(c.tolerance) else 1e-6
    out = []

    def pos(x) -> bool:
        return x is not None and math.isfinite(x) and x > 0

    if pos(c.max_violation) and pos(c.max_violation_rel) and c.max_violation_rel > tol:
        where = f" at s = {c.worst_s:.4g}" if c.worst_s is not None else ""
        tendon = f", tendon {c.worst_tendon}" if c.worst_tendon is not None else ""
        out.append(f"tension box exceeded by {c.max_violation:.3g} N ({c.max_violation_rel:.2g} f_y){where}{tendon}")
    if pos(c.limit_violation) and c.limit_violation > tol:
        out.append(f"a joint speed / acceleration / torque limit exceeded by {c.limit_violation:.3g} of the limit")
    if pos(c.boundary_error) and c.boundary_error > 1e-6:
        out.append(f"boundary speed sdot off by {c.boundary_error:.3g}")
    if not out and pos(c.max_violation):  # a tolerance other than the one above: still say what
        where = f" at s = {c.worst_s:.4g}" if c.worst_s is not None else ""
        out.append(f"tension box exceeded by {c.max_violation:.3g} N{where}")
    if not out and pos(c.max_residual):
        out.append(f"G t = tau residual {c.max_residual:.3g} N m")
    return out or ["the checks in its certificate (summary.json)"]


def problem_line(r, external_note: str = "") -> str:
    """One line for a result that is not certified: the verdict and why, where."""
    v = verdict(r)
    if v == "uncertified":
        return (f"uncertified: T = {r.duration:.7g} s, but its certificate fails: "
                + "; ".join(certificate_failures(r)) + external_note)
    msg = r.message or "no message"
    where = f" (at s = {r.fail_s:.6g})" if r.fail_s is not None and "s =" not in msg else ""
    return f"{v}: {msg}{where}"


# ----------------------------------------------------------------------------- flags

def deprecated_alias(p, old: str, new: str, **kwargs) -> None:
    """``old`` as a hidden alias of ``new`` (the same dest; flags are contracts, so an old flag
    keeps working), with a one-line note on stderr when it is used."""
    import argparse
    import sys

    class _Alias(argparse.Action):
        def __call__(self, parser, namespace, values, option_string=None):
            print(f"tot {parser.prog.split()[-1]}: {old} is deprecated, use {new} (same meaning)", file=sys.stderr)
            setattr(namespace, self.dest, values)

    p.add_argument(old, dest=new.lstrip("-").replace("-", "_"), action=_Alias, help=argparse.SUPPRESS, **kwargs)
