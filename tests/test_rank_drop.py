"""Rank drops of G judged by what the path needs there (issue 30).

rank_drop.yaml: Fig. 2 system 2 rotated through theta = 0, where G = 0 (both tendons colinear
with the bar). It is feasible: the path coasts through s = 1/2 with a = 0. Oracle: an
independent TOPP-RA over (a, b, t) with scipy's HiGHS (below), the constant-a scheme with rows
at the nodes only (first order in 1/N). rank_drop_needed.yaml: a two-link case whose path needs
an elbow torque along the lost direction u = [0, 1] at the rank drop: infeasible, named.
"""
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from tot.allocation import MinMaxAllocator, least_squares_batch
from tot.constraints import canonical
from tot.problem import Problem
from tot.result import Status
from tot.solvers.base import get_solver

DATA = Path(__file__).resolve().parent / "data"


def topp_ra_highs(p: Problem, N: int, mode: str = "free") -> float:
    """Minimum time on N segments: a_k constant on segment k, b_k+1 = b_k + 2 ds a_k, and at
    every node (a_k, b_k) admissible (Pham & Pham 2018: backward controllable sets, then the
    greedy forward pass), each step an LP in x = (a, b, t) (HiGHS):
      free           G t = m_s a + c_s b + g_s, lo <= t <= hi (so a rank-deficient G needs no
                     special case: the LP is the definition);
      least_squares  t = t_d + G^+ (tau - G t_d) in [lo, hi] with numpy's pinv (singular values
                     below 1e-9 of the path's largest dropped) and U_0^T tau = 0 (tau in the range)."""
    s = np.linspace(0.0, 1.0, N + 1)
    ds = np.diff(s)
    c = p.coeffs(s)
    lo, hi = p.tension_box()
    n, m = p.model.n, p.model.m
    tol = 1e-9 * max(np.linalg.norm(Gk, 2) for Gk in c.G)

    def equalities(k):
        Mab = np.stack([c.m_s[k], c.c_s[k]], axis=1)  # tau = Mab (a, b) + g_s
        if mode == "free":
            return np.hstack([-Mab, c.G[k]]), c.g_s[k]
        U, sv, _ = np.linalg.svd(c.G[k])
        P = np.linalg.pinv(c.G[k], rcond=tol / max(sv[0], 1e-300))
        t_d = 0.5 * (lo + hi)
        U0 = U[:, int(np.sum(sv > tol)):]
        A = np.vstack([np.hstack([-P @ Mab, np.eye(m)]), np.hstack([U0.T @ Mab, np.zeros((U0.shape[1], m))])])
        return A, np.concatenate([t_d + P @ (c.g_s[k] - c.G[k] @ t_d), -U0.T @ c.g_s[k]])

    def lp(k, cost, nxt, b_fix=None):
        row = np.zeros(2 + m)
        row[:2] = 2 * ds[min(k, N - 1)], 1.0
        A_eq, b_eq = equalities(k)
        r = linprog(cost, A_ub=np.vstack([row, -row]), b_ub=[nxt[1], -nxt[0]], A_eq=A_eq, b_eq=b_eq,
                    bounds=[(None, None), (0, None) if b_fix is None else (b_fix, b_fix)] + list(zip(lo, hi)),
                    method="highs")
        assert r.status == 0, (s[k], r.message)
        return r.x

    K = np.zeros((N + 1, 2))
    K[N] = p.sdot_end ** 2
    e_b = np.zeros(2 + m)
    e_b[1] = 1.0
    for k in range(N - 1, -1, -1):
        K[k] = lp(k, e_b, K[k + 1])[1], lp(k, -e_b, K[k + 1])[1]
    b = np.zeros(N + 1)
    b[0] = p.sdot_start ** 2
    e_a = np.zeros(2 + m)
    e_a[0] = -1.0
    for k in range(N):
        b[k + 1] = np.clip(b[k] + 2 * ds[k] * lp(k, e_a, K[k + 1], b_fix=b[k])[0], *K[k + 1])
    return float(np.sum(2 * ds / (np.sqrt(b[:-1]) + np.sqrt(b[1:]))))


@pytest.fixture(scope="module")
def coast():
    return Problem.from_file(DATA / "rank_drop.yaml")


@pytest.fixture(scope="module")
def oracle(coast):
    """{(mode, N): T}. free 0.1645188 (N = 200), 0.1644886 (400), 0.1644764 s (1000, 39 s of
    LPs); least_squares 0.1746514 (200), 0.1746197 s (400)."""
    return {(mode, N): topp_ra_highs(coast.replace(allocation=mode), N, mode)
            for mode in ("free", "least_squares") for N in (200, 400)}


def test_g_vanishes_at_half(coast):
    c = coast.coeffs(np.array([0.5]))
    assert np.abs(c.G).max() <= 1e-15 and abs(c.m_s[0, 0]) > 0.1  # G = 0, a free to be 0


@pytest.mark.parametrize("mode", ["free", "least_squares", "minmax"])
@pytest.mark.parametrize("solver,rel", [
    # second-order schemes at N = 200 against the oracle at N = 400 (its first-order error
    # there: free 0.1644730 vs 0.1644886, -9.5e-5; least squares 0.1746033 vs 0.1746197, -9.4e-5)
    ("reachability", 3e-4),
    ("collocation", 3e-4),
    # toppra (constant a, collocation-interpolated rows, first order): free 0.1648215 (+2.0e-3),
    # least squares 0.1749609 (+1.9e-3)
    ("toppra", 4e-3),
])
def test_coasting_through_g_zero_is_solved(coast, oracle, solver, rel, mode):
    """Every allocation mode (minmax: the free oracle, its feasible set is free's)."""
    r = get_solver(solver).solve(coast.replace(allocation=mode), grid=200)
    assert r.status == Status.OPTIMAL and r.certificate.ok, r.message
    T = oracle["least_squares" if mode == "least_squares" else "free", 400]
    assert abs(r.duration - T) <= rel * T, (r.duration, T)
    k = int(np.argmin(np.abs(r.s - 0.5)))
    assert abs(r.s[k] - 0.5) < 1e-12 and abs(r.sddot[k]) <= 1e-9  # coasts through G = 0


@pytest.mark.parametrize("mode", ["free", "least_squares", "minmax"])
def test_integrator_coasts_through_g_zero(coast, oracle, mode):
    """The integrator passes the rank drop with its limit rows (the strip a = 0 pinned there,
    tot.solvers.integrator.exact_table.limit_rows; least squares: its rows times (sigma_min / sigma)^2, whose
    pole at G = 0 becomes a zero of A) and refines the exact profile near it by sigma_min(G)
    (tensions ~ row excess / sigma there). Its duration is the continuous optimum: below the
    first-order oracle at N = 400 by less than twice the oracle's own change from N = 200 to 400
    (measured: free 0.16447224 s, 1.6e-5 below 0.1644886, the oracle's change 3.0e-5, margin
    3.7x; least squares 0.17460248 s, 1.7e-5 below 0.1746197, change 3.2e-5, margin 3.7x)."""
    r = get_solver("integrator").solve(coast.replace(allocation=mode), grid=200)
    assert r.status == Status.OPTIMAL and r.certificate.ok, r.message
    assert r.certificate.violation_ratio <= 0.2, r.certificate  # measured 0.021 (free), 0.023 (least squares)
    ref = "least_squares" if mode == "least_squares" else "free"
    T, T200 = oracle[ref, 400], oracle[ref, 200]
    assert 0 < T - r.duration <= 2 * (T200 - T), (r.duration, T, T200)
    k = int(np.argmin(np.abs(r.s - 0.5)))
    assert r.s[k] == 0.5 and abs(r.sddot[k]) <= 1e-9  # coasts through G = 0 with a = 0
    # the two bang curves are tangent there (a = 0): their crossing is the rank drop itself
    assert any(abs(sp.s - 0.5) <= 1e-12 for sp in r.switch_points), r.switch_points


@pytest.mark.parametrize("mode", ["free", "least_squares"])
def test_integrator_never_calls_it_infeasible(coast, mode):
    """Every grid (the drop on a grid point or not): the same continuous optimum, certified,
    never 'infeasible' (measured: durations within 2e-14 of each other, ratios <= 0.023)."""
    T = []
    for N in (50, 51, 1000):
        r = get_solver("integrator").solve(coast.replace(allocation=mode), grid=N)
        assert r.status == Status.OPTIMAL and r.certificate.ok and r.certificate.violation_ratio <= 0.2, (N, r.message)
        T.append(r.duration)
    assert max(T) - min(T) <= 1e-10 * T[0], T


@pytest.mark.parametrize("mode", ["free", "least_squares"])
def test_integrator_grid_output_coasts_through_g_zero(coast, mode):
    """output="grid": the largest constant-a profile under the exact one (grid_profile), with no
    margin where the strip closes: the constant-a optimum on the grid, as reachability's
    (scheme "constant", measured to 5e-11 free, and least squares too)."""
    p = coast.replace(allocation=mode)
    r = get_solver("integrator").solve(p, grid=200, output="grid")
    assert r.status == Status.OPTIMAL and r.certificate.ok, r.message
    ref = get_solver("reachability").solve(p, grid=200, scheme="constant")
    assert ref.status == Status.OPTIMAL and abs(r.duration - ref.duration) <= 1e-8 * ref.duration
    k = int(np.argmin(np.abs(r.s - 0.5)))
    assert r.s[k] == 0.5 and abs(r.sddot[k]) <= 1e-9 and abs(r.sddot[k - 1]) <= 1e-9


def test_oracle_converges(oracle):
    """The oracle's own grid error shrinks with N (first order: the bands above are its error)."""
    for mode in ("free", "least_squares"):
        assert oracle[mode, 400] < oracle[mode, 200] <= oracle[mode, 400] * (1 + 5e-4)
    assert oracle["least_squares", 400] > oracle["free", 400] * 1.05  # least squares is slower here


def test_rows_at_g_zero(coast):
    """Free and least squares: at G = 0 the rows force tau = 0 (a = 0), any b >= 0."""
    c = coast.coeffs(np.array([0.5]))
    for mode in ("free", "least_squares"):
        can = canonical(coast, c, allocation=mode)
        A, B, C = can.A[0], can.B[0], can.C[0]
        for a, ok in ((0.0, True), (1e-6, False), (-1e-6, False)):
            assert np.all(A * a + B * 3.0 + C <= 1e-15) == ok, (mode, a)


def test_least_squares_at_rank_drop_is_min_norm():
    """Least squares at a rank drop: t = t_d + G_pinv (tau - G t_d), G_pinv truncated (the
    tension nearest t_d among those with G t = tau), and t jumps there by a null vector of G."""
    lo, hi = np.zeros(2), np.full(2, 100.0)
    G = np.array([[[0.0, 0.0]], [[0.0, 0.0]], [[1e-3, -1e-3]]])
    tau = np.array([[0.0], [1e-14], [2e-2]])
    t = least_squares_batch(G, tau, lo, hi)
    assert np.allclose(t[0], 50.0) and np.allclose(t[1], 50.0)  # the 1e-14 N m noise: no force to make
    assert np.allclose(t[2], [60.0, 40.0])  # beside it: G t = tau, nearest t_d
    m = MinMaxAllocator(lo, hi).batch(G, tau)
    assert np.all(np.isfinite(m)) and np.allclose(G[2] @ m[2], tau[2])


def test_needed_force_along_lost_direction_is_infeasible():
    p = Problem.from_file(DATA / "rank_drop_needed.yaml")
    c = p.coeffs(np.array([0.5]))
    # independent of tot's judgement: G's second row vanishes and (M q')_2 = 0, so tau_2 = g_2
    assert np.abs(c.G[0, 1]).max() <= 1e-15 and abs(c.m_s[0, 1]) <= 1e-15 and abs(c.c_s[0, 1]) <= 1e-15
    assert c.g_s[0, 1] > 1.0
    lo, hi = p.tension_box()
    r = linprog(np.zeros(2 + p.model.m), A_eq=np.hstack([-c.m_s[0][:, None], -c.c_s[0][:, None], c.G[0]]),
                b_eq=c.g_s[0], bounds=[(None, None), (0, None)] + list(zip(lo, hi)), method="highs")
    assert r.status == 2  # HiGHS: infeasible
    for name in ("reachability", "collocation", "toppra", "integrator"):
        res = get_solver(name).solve(p, grid=100)
        assert res.status == Status.INFEASIBLE and abs(res.fail_s - 0.5) <= 1e-9, (name, res.message)
        assert "s = 0.5" in res.message and "u = [0, 1]" in res.message, res.message


@pytest.mark.parametrize("n,m,r", [(2, 3, 1), (3, 4, 2), (3, 5, 1), (2, 2, 1)])
@pytest.mark.parametrize("mode", ["free", "least_squares"])
def test_flat_rows_are_the_flat_zonotope(n, m, r, mode):
    """At a G of rank r < n the tendon rows (tot.constraints.rows) hold exactly where HiGHS finds
    an admissible t: free, t in the box with G t = tau; least squares, t = t_d + G^+ (tau - G t_d)
    in the box with tau in the range. Random torques in the range (inside and outside the
    zonotope) and just off it (1e-6 along U_0)."""
    from tot.constraints import tension_rows

    rng = np.random.default_rng(7 * n + m + r)
    G = rng.normal(size=(n, r)) @ rng.normal(size=(r, m))
    lo, hi = rng.uniform(0, 5, m), rng.uniform(10, 20, m)
    F, h = tension_rows(G[None], lo, hi, mode)
    U0 = np.linalg.svd(G)[0][:, r:]
    P = np.linalg.pinv(G, rcond=1e-9)
    t_d = 0.5 * (lo + hi)
    for _ in range(200):
        tau = G @ rng.uniform(lo - 0.4 * (hi - lo), hi + 0.4 * (hi - lo))
        off = rng.random() < 0.3
        if off:
            tau = tau + 1e-6 * np.linalg.norm(tau) * U0 @ rng.normal(size=n - r)
        if mode == "free":
            lp = linprog(np.zeros(m), A_eq=G, b_eq=tau, bounds=list(zip(lo, hi)), method="highs")
            ok = lp.status == 0
        else:
            t = t_d + P @ (tau - G @ t_d)
            ok = not off and np.all(t >= lo - 1e-9) and np.all(t <= hi + 1e-9)
        slack = np.max(F[0] @ tau - h[0])
        if ok:
            assert slack <= 1e-9 * (1 + np.abs(h[0]).max()), (tau, slack)
        else:
            assert slack > 1e-12, (tau, slack)
