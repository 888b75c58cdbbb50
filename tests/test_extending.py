"""The extension seams of docs/extending.md, used from outside the package: a toy solver that the
CLI lists and runs, and a toy limit that the rows, the solvers and the certificate all see."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from tot.certify import certify
from tot.cli import main
from tot.constraints import LIMITS, register_limit
from tot.constraints.limits import SymmetricLimit
from tot.problem import Problem
from tot.solvers import base
from tot.solvers.base import Solver, get_solver, register, solver_names

ROOT = Path(__file__).resolve().parents[1]
SYSTEM1 = ROOT / "problems" / "fig2_system1.yaml"


@pytest.fixture
def toy_solver():
    @register
    class Toy(Solver):
        """Reachability under another name: a back-end defined outside tot."""

        name = "toy"

        def profile(self, problem, grid, **options):
            return get_solver("reachability").profile(problem, grid)

    yield Toy
    base.REGISTRY.pop("toy")


def test_registered_solver_is_listed_and_run_by_the_cli(toy_solver, tmp_path):
    assert "toy" in solver_names() and solver_names()[:2] == ["integrator", "reachability"]
    out = tmp_path / "s.json"
    code = main(["solve", str(SYSTEM1), "--solver", "toy", "--grid", "50", "--no-plots",
                 "--out", str(tmp_path / "o"), "--json", str(out)])
    assert code == 0
    (res,) = json.loads(out.read_text())["results"]
    assert res["solver"] == "toy" and res["status"] == "optimal" and res["certificate"]["ok"]
    ref = get_solver("reachability").solve(Problem.from_file(SYSTEM1), grid=50)
    assert res["duration"] == pytest.approx(ref.duration, rel=1e-12)


def test_unknown_solver_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["solve", str(SYSTEM1), "--solver", "nope"])
    assert exc.value.code == 2
    assert "nope" in capsys.readouterr().err


class ToyAccel(SymmetricLimit):
    """|qddot_0| <= cap, a limit defined outside tot (no toppra form)."""

    name, quantity = "toy_qddot0", "qddot"

    def __init__(self, cap: float):
        self._cap = cap

    def cap(self, problem):
        return np.full(problem.model.n, self._cap)

    def affine(self, c):
        return c.qs, c.qss, np.zeros_like(c.qs)


@pytest.fixture
def toy_limit():
    lim = register_limit(ToyAccel(10.0))
    yield lim
    LIMITS.remove(lim)


def test_registered_limit_reaches_rows_solvers_and_certificate(toy_limit):
    """fig2_system1 (q linear in s, q'' = 0): |qddot| <= 10 rad/s^2 binds before the tendons
    (r f_y / J = 40 rad/s^2), so the optimum is bang-bang with T = 2 sqrt(dtheta / 10)."""
    p = Problem.from_file(SYSTEM1)
    T = 2 * math.sqrt((math.pi / 2) / 10.0)
    r = get_solver("reachability").solve(p, grid=100)
    assert r.ok and r.duration == pytest.approx(T, rel=1e-9)
    c = get_solver("collocation").solve(p, grid=100)
    assert c.ok and c.duration == pytest.approx(T, rel=1e-6)
    tp = get_solver("toppra").solve(p, grid=100)
    assert tp.extra.get("unsupported") and "toy_qddot0" in tp.message
    # the certificate checks the limit: a profile solved without it violates it
    LIMITS.remove(toy_limit)
    fast = get_solver("reachability").solve(p, grid=100)
    LIMITS.append(toy_limit)
    cert = certify(p, fast.s, fast.sddot, fast.sdot**2)
    assert not cert.ok and cert.limit_violation == pytest.approx(40.0 / 10.0 - 1, rel=1e-6)


def _triple_integrator_time(D: float, A: float, Jk: float) -> float:
    """Rest-to-rest minimum time with |theta''| <= A, |theta'''| <= Jk, zero acceleration at
    both ends (A reached: D >= 2 A^3 / Jk^2): T = Tj + sqrt(Tj^2 + 4 D / A), Tj = A / Jk."""
    assert D >= 2 * A ** 3 / Jk ** 2
    Tj = A / Jk
    return Tj + math.sqrt(Tj ** 2 + 4 * D / A)


@pytest.mark.parametrize("method", ["spline", "time"])
def test_registered_limit_reaches_smoothing(toy_limit, method):
    """``tot smooth`` (tot.smoothing.smooth) iterates the registry. fig2_system1 with
    |tdot_j| <= R = 200 N/s: |theta'''| <= Jk = 2 r R / J = 160 rad/s^3 (tests/test_smoothing.py),
    and the toy |qddot| <= 10 rad/s^2 binds before the tendons' 40 rad/s^2, so the optimum is the
    triple integrator's with A = 10: T = 0.8576 s (without the limit the tendons' A = 40 is not
    reached: T = 4 (D / (2 Jk))^(1/3) = 0.6800 s, |qddot| up to (D Jk^2 / 2)^(1/3) = 27.2)."""
    from tot.smoothing import smooth

    p = Problem.from_file(SYSTEM1)
    T = _triple_integrator_time(math.pi / 2, 10.0, 160.0)
    r = smooth(p, rate=200.0, method=method)
    assert r.ok and r.certificate.ok, r.message
    # feasible, so never below the minimum; measured T (1 + 6e-5) spline, T (1 + 2.6e-3) time grid
    assert T * (1 - 1e-6) <= r.duration <= T * (1 + 5e-3)
    assert np.max(np.abs(r.qddot)) <= 10.0 * (1 + 1e-6)  # measured 10 (1 + 1e-8) spline
    assert np.max(np.abs(r.qddot)) >= 10.0 * 0.99  # the limit is active
    # without the registration the limit is not seen: faster, and violating it
    LIMITS.remove(toy_limit)
    try:
        fast = smooth(p, rate=200.0, method=method)
    finally:
        LIMITS.append(toy_limit)
    assert fast.ok and fast.duration < 0.9 * T
    assert np.max(np.abs(fast.qddot)) > 20.0
