"""Canonical path-acceleration rows against independent LPs; the MVC against bisection."""
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from tot.constraints import accel_bounds, canonical, mvc
from tot.problem import Problem

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def lp_accel_bounds(c, k, b, lo, hi):
    """min / max a s.t. m_s a + c_s b + g_s = G t, lo <= t <= hi (variables a, t)."""
    n, m = c.G[k].shape
    A_eq = np.hstack([-c.m_s[k][:, None], c.G[k]])
    b_eq = c.c_s[k] * b + c.g_s[k]
    bounds = [(None, None)] + list(zip(lo, hi))
    out = []
    for sign in (1.0, -1.0):
        res = linprog(np.r_[sign, np.zeros(m)], A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")
        out.append(res.x[0] if res.status == 0 else (np.inf if sign > 0 else -np.inf))
    return out[0], out[1]


@pytest.mark.parametrize("name", ["two_link_pulley.yaml", "fig2_system2.yaml"])
def test_zonotope_rows_match_tension_lp(name, rng):
    p = Problem.from_file(PROBLEMS / name).replace(allocation="free")
    s = rng.uniform(0, 1, 8)
    c = p.coeffs(s)
    can = canonical(p, c)
    lo, hi = p.tension_box()
    b_mvc = np.minimum(mvc(can), 1e3)  # a 1-DOF link without Coriolis terms has no MVC
    for k in range(len(s)):
        for b in (0.0, 0.3 * b_mvc[k], 0.9 * b_mvc[k]):
            f, g = accel_bounds(can, np.array([b]), k=slice(k, k + 1))
            f_lp, g_lp = lp_accel_bounds(c, k, b, lo, hi)
            scale = max(1.0, abs(f_lp), abs(g_lp))
            assert abs(f[0] - f_lp) <= 1e-7 * scale and abs(g[0] - g_lp) <= 1e-7 * scale


def test_mvc_is_where_interval_closes(rng):
    p = Problem.from_file(PROBLEMS / "two_link_pulley.yaml")
    s = np.sort(rng.uniform(0, 1, 6))
    can = canonical(p, p.coeffs(s))
    b_mvc = mvc(can)
    for k in range(len(s)):
        sl = slice(k, k + 1)
        f, g = accel_bounds(can, np.array([b_mvc[k] * (1 - 1e-6)]), k=sl)
        assert f[0] <= g[0] + 1e-9
        f, g = accel_bounds(can, np.array([b_mvc[k] * (1 + 1e-4)]), k=sl)
        assert f[0] > g[0]


def test_mvc_rows_against_lp(rng):
    """mvc_rows on random row sets (zero A and B entries, finite and infinite caps) against an LP:
    maximize b over (a, b) with A a + B b + C <= 0, 0 <= b <= cap (-1 where infeasible)."""
    from scipy.optimize import linprog

    from tot.constraints import mvc_rows

    K, r = 60, 5
    A = rng.normal(size=(K, r)) * (rng.random((K, r)) > 0.15)
    B = rng.normal(size=(K, r)) * (rng.random((K, r)) > 0.15)
    C = -np.abs(rng.normal(size=(K, r))) * rng.choice([1.0, -0.3], size=(K, r), p=[0.8, 0.2])
    cap = np.where(rng.random(K) > 0.5, np.inf, rng.uniform(0.1, 3.0, K))
    got = mvc_rows(A, B, C, cap)
    checked = 0
    for k in range(K):
        lp = linprog([0.0, -1.0], A_ub=np.c_[A[k], B[k]], b_ub=-C[k],
                     bounds=[(None, None), (0.0, None if np.isinf(cap[k]) else cap[k])], method="highs")
        if lp.status == 2:
            assert got[k] == -1.0
        elif lp.status == 3:
            assert got[k] == np.inf
        else:
            assert lp.status == 0
            assert got[k] == pytest.approx(lp.x[1], rel=1e-7, abs=1e-9)
            checked += 1
    assert checked > K // 3
