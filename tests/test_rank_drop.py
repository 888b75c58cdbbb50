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


def topp_ra_highs(p: Problem, N: int) -> float:
    """Minimum time on N segments: a_k constant on segment k, b_k+1 = b_k + 2 ds a_k, and at
    every node (a_k, b_k) admissible: some t in the box with G t = m_s a + c_s b + g_s (an LP in
    (a, b, t), so a rank-deficient G needs no special case). Backward controllable sets, then
    the greedy forward pass (Pham & Pham 2018)."""
    s = np.linspace(0.0, 1.0, N + 1)
    ds = np.diff(s)
    c = p.coeffs(s)
    lo, hi = p.tension_box()
    m = p.model.m

    def lp(k, cost, nxt, b_fix=None):
        row = np.zeros(2 + m)
        row[:2] = 2 * ds[min(k, N - 1)], 1.0
        r = linprog(cost, A_ub=np.vstack([row, -row]), b_ub=[nxt[1], -nxt[0]],
                    A_eq=np.hstack([-c.m_s[k][:, None], -c.c_s[k][:, None], c.G[k]]), b_eq=c.g_s[k],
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
    """N = 200 and 400: 0.1645188 and 0.1644883 s (N = 1000: 0.1644764 s, 39 s of LPs)."""
    return {N: topp_ra_highs(coast, N) for N in (200, 400)}


def test_g_vanishes_at_half(coast):
    c = coast.coeffs(np.array([0.5]))
    assert np.abs(c.G).max() <= 1e-15 and abs(c.m_s[0, 0]) > 0.1  # G = 0, a free to be 0


@pytest.mark.parametrize("solver,opts,rel", [
    # second-order schemes: the oracle's first-order error at N = 200 is 2.8e-4 (measured
    # 0.164473 vs 0.164519; the N = 400 oracle is 1.0e-4 above, halving as 1/N)
    ("reachability", {}, 6e-4),
    ("collocation", {}, 6e-4),
    # toppra (constant a, collocation-interpolated rows): 0.1648215 at N = 200, 1.8e-3 above
    # the oracle (first order, its own discretization)
    ("toppra", {}, 4e-3),
])
def test_coasting_through_g_zero_is_solved(coast, oracle, solver, opts, rel):
    r = get_solver(solver).solve(coast, grid=200, **opts)
    assert r.status == Status.OPTIMAL and r.certificate.ok, r.message
    assert abs(r.duration - oracle[200]) <= rel * oracle[200], (r.duration, oracle)
    k = int(np.argmin(np.abs(r.s - 0.5)))
    assert abs(r.s[k] - 0.5) < 1e-12 and abs(r.sddot[k]) <= 1e-9  # coasts through G = 0


def test_oracle_converges(oracle):
    """The oracle's own grid error shrinks as 1/N (so the bands above are its error, not a bias)."""
    assert oracle[400] < oracle[200] and oracle[200] - oracle[400] <= 5e-4 * oracle[400]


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
