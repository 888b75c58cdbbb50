"""The certificate as named residual checks (issue 23): each residual has a formula, its worst
value and tolerance, and where; ``ok`` is all of them; the JSON keeps every former key."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tot.certify import certify
from tot.problem import Problem
from tot.result import Certificate, Residual
from tot.solvers.base import get_solver

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
# the certificate keys of a summary before the residuals (a contract: never dropped)
FORMER_KEYS = {"max_violation", "max_violation_rel", "worst_s", "worst_tendon", "max_residual", "limit_violation",
               "sdot_start", "sdot_end", "boundary_error", "max_violation_between", "limit_violation_between",
               "samples", "ok", "tolerance", "max_violation_bound", "violation_ratio", "limit_violation_bound",
               "bound_s", "bound_tendon", "tolerance_floor", "tolerance_min", "samples_per_segment"}
SMOOTH_KEYS = {"max_rate", "worst_rate_s", "worst_rate_tendon", "rate_fd_error", "tension_jump", "rate_jump",
               "end_tension_error"}


@pytest.fixture(scope="module")
def fig2():
    return Problem.from_file(PROBLEMS / "fig2_system1.yaml")


@pytest.fixture(scope="module")
def solved(fig2):
    return get_solver("reachability").solve(fig2, grid=200)


def test_residual_passes_at_its_tolerance_and_nan_fails():
    assert Residual("x", "f", 1.0, 1.0).ok and not Residual("x", "f", 1.0 + 1e-12, 1.0).ok
    assert not Residual("x", "f", math.nan, 1.0).ok


def test_residuals_decide_ok(solved):
    cert = solved.certificate
    names = [r.name for r in cert.residuals]
    assert names == ["tension", "limits", "allocation", "boundary", "finite"]
    assert cert.ok and all(r.ok for r in cert.residuals) and not cert.failed()
    assert all(r.formula for r in cert.residuals)
    # each residual is made of the figures the certificate reports
    assert cert.residual("tension").value == cert.violation_ratio and cert.residual("tension").tolerance == 1.0
    assert cert.residual("limits").value == cert.limit_violation_bound
    assert cert.residual("allocation").value == cert.max_residual
    assert cert.residual("boundary").value == cert.boundary_error
    with pytest.raises(KeyError, match="rate"):
        cert.residual("rate")


def test_a_too_fast_profile_fails_on_the_tension_residual(fig2, solved):
    """b raised by 30 % beyond the time-optimal profile: the tensions leave the box somewhere,
    the tension residual fails and says where (s, tendon); the boundary (rest to rest) holds."""
    s, b, a = solved.s, 1.3 * solved.sdot ** 2, 1.3 * solved.sddot
    cert = certify(fig2, s, a, b)
    assert not cert.ok
    failed = {r.name for r in cert.failed()}
    assert "tension" in failed and "boundary" not in failed
    r = cert.residual("tension")
    assert r.value > 1 and 0 <= r.s <= 1 and r.tendon in fig2.model.tendon_names
    assert "tension" in repr(cert)


def test_summary_keeps_every_key_and_round_trips(solved):
    d = json.loads(json.dumps(solved.summary()))["certificate"]
    assert FORMER_KEYS | SMOOTH_KEYS | {"residuals"} <= set(d)
    assert [r["name"] for r in d["residuals"]] == [r.name for r in solved.certificate.residuals]
    back = Certificate.from_summary(d)
    assert back.ok == solved.certificate.ok
    assert [(r.name, r.ok) for r in back.residuals] == [(r.name, r.ok) for r in solved.certificate.residuals]


def test_smooth_rate_is_one_more_residual(fig2, solved):
    from tot.smoothing import smooth

    res = smooth(fig2, rate=1000.0, knots=12, reference=get_solver("reachability").solve(fig2, grid=400))
    cert = res.certificate
    assert type(cert) is Certificate
    rate = cert.residual("rate")
    assert rate.value == cert.max_rate and rate.tolerance == pytest.approx(1 + 1e-6)
    assert rate.s == cert.worst_rate_s and rate.tendon == cert.worst_rate_tendon
    assert {"tension", "allocation", "end_tensions", "rate", "limits", "boundary"} == {r.name for r in cert.residuals}
    assert cert.ok == all(r.ok for r in cert.residuals)
    # the rate, recomputed from the exported samples by finite differences, is within its bound
    t, time = res.tensions, res.time
    fd = np.abs(np.diff(t, axis=0) / np.diff(time)[:, None]) / 1000.0
    assert np.max(fd) <= 1 + 1e-3  # chords of a smooth t(time): below the worst tangent (margin 1e-3)
    assert set(res.summary()["certificate"]) >= FORMER_KEYS | SMOOTH_KEYS
