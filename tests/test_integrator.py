"""Switching-point integrator: exact phase-plane pieces, the analytic oracle, agreement with the
grid methods on every shipped problem, and the designed tangent / singular switch points."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tot.constraints import Canonical, accel_bounds, canonical, mvc
from tot.errors import InfeasibleError
from tot.problem import Problem
from tot.solvers.base import get_solver
from tot.solvers.integrator import IntegratorSolver
from tot.constraints import bounds, mvc_rows
from tot.solvers.integrator.phase import PhaseTable


PROBLEMS_DIR = Path(__file__).resolve().parent.parent / "problems"
SHIPPED = sorted(p.name for p in PROBLEMS_DIR.glob("*.yaml") if Problem.from_file(p).path is not None)


def _load(name: str) -> Problem:
    return Problem.from_file(PROBLEMS_DIR / name)


# -- closed-form pieces ---------------------------------------------------------------------------
@pytest.mark.parametrize("cap", [np.inf, 0.7])
def test_mvc_rows_matches_pairwise_reference(rng, cap):
    K, r = 400, 7
    A, B = rng.normal(size=(K, r)), rng.normal(size=(K, r))
    C = rng.normal(size=(K, r)) - 0.5
    A[rng.random((K, r)) < 0.05] = 0.0  # rows that bound b only
    can = Canonical(np.zeros(K), A, B, C, np.full(K, cap), ())
    ref = mvc(can)
    got = mvc_rows(A, B, C, np.full(K, cap))
    assert np.array_equal(np.isinf(ref), np.isinf(got))
    assert np.array_equal(ref < 0, got < 0)
    fin = np.isfinite(ref) & (ref >= 0)
    np.testing.assert_allclose(got[fin], ref[fin], rtol=1e-9, atol=1e-12)
    # on the MVC the interval closes (f = g) unless a b-cap is active
    f, g = bounds(A[fin], B[fin], C[fin], got[fin])
    closed = np.isfinite(f) & np.isfinite(g) & (got[fin] < cap)
    assert np.all(f[closed] <= g[closed] + 1e-8 * (1 + np.abs(g[closed])))


def test_bounds_match_accel_bounds(rng):
    p = _load("two_link_pulley.yaml")
    s = np.sort(rng.random(50))
    can = canonical(p, p.coeffs(s))
    b = rng.random(50) * 5
    f, g = bounds(can.A, can.B, can.C, b)
    f_ref, g_ref = accel_bounds(can, b)
    np.testing.assert_allclose(f, f_ref, rtol=1e-12)
    np.testing.assert_allclose(g, g_ref, rtol=1e-12)


# -- analytic oracle ------------------------------------------------------------------------------
def test_analytic_bang_bang_rotation():
    p = _load("fig2_system1.yaml")
    J, dtheta, r, f_y = 0.25, np.pi / 2, 0.1, 100.0
    T = 2 * np.sqrt(J * dtheta / (r * f_y))
    prof = IntegratorSolver().profile(p, 200)
    assert abs(prof.extra["duration_optimum"] / T - 1) < 1e-6
    [sp] = prof.switch_points
    assert sp.kind == "acc-dec" and abs(sp.s - 0.5) < 1e-6
    res = IntegratorSolver().solve(p, grid=200)
    assert res.ok, res.message
    assert abs(res.duration / T - 1) < 1e-6
    # grid-independent: a different output grid gives the same exact duration
    assert abs(IntegratorSolver().profile(p, 37).extra["duration_optimum"] / T - 1) < 1e-6


# -- agreement with the grid methods --------------------------------------------------------------
@pytest.fixture(scope="module")
def runs():
    cache = {}

    def get(name):
        if name not in cache:
            p = _load(name)
            out = {"integrator": IntegratorSolver().solve(p, grid=1000)}
            for solver in ("collocation", "toppra"):
                for N in (250, 1000):
                    out[solver, N] = get_solver(solver).solve(p, grid=N)
            cache[name] = out
        return cache[name]

    return get


@pytest.mark.parametrize("name", SHIPPED)
def test_integrator_is_the_reference_the_grid_methods_approach(runs, name):
    r = runs(name)
    ref = r["integrator"]
    assert ref.ok, ref.message
    # the returned trajectory is the exact profile: its own end time, the optimum's quadrature
    assert abs(ref.time[-1] - ref.duration) <= 1e-12 * ref.duration
    assert abs(ref.duration / ref.extra["duration_optimum"] - 1) < 1e-10
    assert ref.certificate.max_violation_rel <= 1e-6 and np.any(ref.sddot_end != ref.sddot)
    # a margin no CPU's rounding crosses (issue 22): measured <= 1.8e-8 tension, <= 8.3e-10 limit
    # excess (relative) on every shipped problem, host and NUMBA_CPU_NAME=generic
    assert ref.certificate.max_violation_rel <= 1e-7 and ref.certificate.limit_violation <= 1e-7
    for solver in ("collocation", "toppra"):
        coarse, fine = r[solver, 250], r[solver, 1000]
        # toppra does not enforce its constraints between gridpoints: a certificate failure there
        # makes it 'failed' (issue 10), its duration is still compared
        assert fine.status.value == "optimal" or (solver == "toppra" and fine.extra.get("certificate_failed")), fine.message
        err_f = fine.duration / ref.duration - 1
        err_c = coarse.duration / ref.duration - 1
        assert abs(err_f) < 5e-3, (solver, err_f)
        assert abs(err_f) <= max(abs(err_c), 1e-6), (solver, err_c, err_f)
    # collocation and toppra agree with each other within 0.5% at N = 1000
    col, top = r["collocation", 1000], r["toppra", 1000]
    assert abs(col.duration - top.duration) < 5e-3 * col.duration


# -- designed switch points -----------------------------------------------------------------------
def test_singular_switch_point():
    p = _load("singular_switch.yaml")
    prof = IntegratorSolver().profile(p, 1000)
    sing = [sp for sp in prof.switch_points if sp.kind == "singular"]
    assert len(sing) == 1
    s_star = sing[0].s
    # it really is a dynamic singularity on the MVC: the shoulder-torque coefficient m_s_1
    # changes sign at s*, and b* = -C/B of that row is the MVC there
    c = p.coeffs(np.array([s_star - 1e-4, s_star + 1e-4]))
    assert c.m_s[0, 0] * c.m_s[1, 0] < 0
    tab = PhaseTable(p, 2000)
    can = tab.exact(np.array([s_star]))
    i = next(tab.labels.index(lb) for lb in ("tau 0+", "tau 0-") if can.B[0, tab.labels.index(lb)] > 0)
    b_star = -can.C[0, i] / can.B[0, i]
    assert abs(sing[0].sdot ** 2 / b_star - 1) < 1e-6
    assert abs(tab.exact_mvc(np.array([s_star]))[0][0] / b_star - 1) < 1e-7
    assert 0.49 < s_star < 0.52
    res = IntegratorSolver().solve(p, grid=1000)
    assert res.ok, res.message
    col = get_solver("collocation").solve(p, grid=1000)
    assert col.ok
    assert abs(col.duration / res.duration - 1) < 5e-3


def test_tangent_switch_points():
    p = _load("tangent_switch.yaml")
    prof = IntegratorSolver().profile(p, 1000)
    kinds = [sp.kind for sp in prof.switch_points]
    assert "singular" not in kinds
    tan = [sp.s for sp in prof.switch_points if sp.kind == "tangent"]
    assert len(tan) == 2
    np.testing.assert_allclose(tan, [0.25, 0.75], atol=1e-6)
    # at a tangent point the curve touches the MVC: sdot equals the MVC speed there
    tab = PhaseTable(p, 2000)
    for sp in prof.switch_points:
        if sp.kind == "tangent":
            assert abs(sp.sdot ** 2 / tab.exact_mvc(np.array([sp.s]))[0][0] - 1) < 1e-6
    res = IntegratorSolver().solve(p, grid=1000)
    assert res.ok, res.message
    col = get_solver("collocation").solve(p, grid=1000)
    assert abs(col.duration / res.duration - 1) < 5e-3


# -- failures name s and the reason ---------------------------------------------------------------
def test_infeasible_names_s():
    p = _load("fig2_system1.yaml")
    weak = p.replace(sdot_start=50.0)  # far above what the tendons can stop in time
    res = IntegratorSolver().solve(weak, grid=100)
    assert res.status.value == "infeasible"
    assert res.fail_s is not None and "s = " in res.message


def test_missing_switch_points_are_reported(monkeypatch):
    """With its switch-point candidates taken away the singular problem has no admissible way
    past the MVC: the solver must say so, and where, instead of returning a bad profile."""
    from tot.solvers import integrator

    monkeypatch.setattr(integrator.IntegratorSolver, "_candidates", lambda self, tab: [])
    p = _load("singular_switch.yaml")
    res = IntegratorSolver().solve(p, grid=500)
    assert res.status.value == "failed"
    assert "no switch point found" in res.message and 0.2 < res.fail_s < 0.8
    assert "active on the MVC: 'tau" in res.message  # which rows bound the MVC there


def test_infeasible_at_rest_names_s():
    """A shoulder torque limit below what gravity needs: the path cannot be started."""
    p = _load("singular_switch.yaml")
    weak = p.replace(tau_max=np.array([5.0, 15.0]))
    res = IntegratorSolver().solve(weak, grid=200)
    assert res.status.value == "infeasible"
    assert res.fail_s is not None and f"s = {res.fail_s:.6g}" in res.message


# -- the vectorized pieces against scipy ------------------------------------------------------------
def test_stacked_dense_output_is_scipys():
    """Curves evaluate DOP853's dense output stacked: bit for bit scipy's OdeSolution."""
    from scipy.integrate import solve_ivp

    from tot.solvers.integrator.curves import _Stacked

    rng = np.random.default_rng(5)
    for span in ((0.0, 1.0), (1.0, 0.2)):
        sol = solve_ivp(lambda s, y: [np.cos(5 * s) * y[0] + 1], span, [0.3], method="DOP853", rtol=1e-12,
                        atol=1e-14, dense_output=True).sol
        x = np.concatenate([rng.uniform(min(span), max(span), 500), sol.ts])
        assert np.array_equal(_Stacked(sol)(x), sol(x)[0])


def test_crossings_match_brentq():
    """The vectorized crossing search finds Brent's roots (to its 1e-14)."""
    from scipy.optimize import brentq

    fns = [lambda x: np.sin(7 * x) + 0.2, lambda x: 0.5 * np.cos(3 * x) + 0.1 * x, lambda x: 0.0 * x + 0.35]
    S = np.linspace(0, 1, 41)
    S2, new = IntegratorSolver._crossings(S, fns)
    vals = np.vstack([f(S) for f in fns])
    who = np.argmin(vals, axis=0)
    ref = []
    for k in np.flatnonzero(who[:-1] != who[1:]):
        i, j = who[k], who[k + 1]
        ref.append(brentq(lambda x: fns[i](x) - fns[j](x), S[k], S[k + 1], xtol=1e-14, rtol=1e-15))
    assert len(ref) >= 3
    np.testing.assert_allclose(np.sort(new), np.sort(ref), rtol=0, atol=3e-14)
    assert np.all(np.isin(new, S2))
