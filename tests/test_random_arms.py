"""Property (issue 10, Must show): randomized planar tendon arms through every solver.

Arms of 2-4 links with random anchors, tendons, yield forces, gravity, margin, allocation and
paths (seeded numpy, generated here). For every solver's result:

* a success (``optimal``) is certified and finite;
* an infeasibility is confirmed by an independent LP (scipy linprog / HiGHS, built here from
  the model's inverse dynamics, not from tot's rows): the discrete problem (constant path
  acceleration per segment, tensions at the start, midpoint and end of every segment, the
  margin-shrunk box) is infeasible up to a little past the reported s and feasible up to a
  little before it (the first infeasible s); a rank drop is confirmed by the singular values of
  G at the reported s.

Two arms also go through ``tot solve --solver all`` (the JSON summary is checked the same way).
"""
from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest
import scipy.sparse as sp
import yaml
from scipy.optimize import linprog

from tot.cli import main
from tot.errors import SpecError
from tot.problem import Problem
from tot.result import Status
from tot.solvers.base import get_solver, solver_names
from tot.spec import parse_spec

ARMS = 16
N = 40
SEED = 20261216


def random_arm(rng: np.random.Generator, i: int) -> dict:
    n = int(rng.integers(2, 5))
    bars = [{"name": f"l{k}", "length": float(rng.uniform(0.3, 0.7)), "mass": float(rng.uniform(0.2, 1.0))}
            for k in range(n)]
    reach = sum(b["length"] for b in bars)
    kind = rng.choice(["pulleys", "anchors", "same-wound"], p=[0.6, 0.3, 0.1])
    tendons, anchors = [], []
    if kind != "anchors":  # an antagonistic pair of pulley tendons at every joint (same-wound: one pair not)
        for k in range(n):
            for sign in (1, -1):
                r = float(rng.uniform(0.03, 0.1)) * (1 if (kind == "same-wound" and k == 0) else sign)
                tendons.append({"name": f"t{len(tendons)}", "pulleys": [{"joint": f"arm.l{k}", "radius": r}]})
    extra = n + 1 + int(rng.integers(0, n + 1)) if kind == "anchors" else int(rng.integers(0, 3))
    for j in range(extra):  # straight tendons from random anchors to link tips
        anchors.append({"name": f"p{j}", "position": [float(x) for x in rng.uniform(-1.2 * reach, 1.2 * reach, 2)] + [0.0]})
        k = j if (kind == "anchors" and j < n) else int(rng.integers(0, n))
        tendons.append({"name": f"t{len(tendons)}", "nodes": [f"p{j}", f"arm.l{k}.tip"]})
    q0 = rng.uniform(-np.pi, np.pi, n)
    if rng.random() < 0.5:
        q1 = q0 + rng.choice([-1, 1], n) * rng.uniform(0.2, 0.8, n)
        path = {"type": "expression", "q": [f"{a:.6f} + ({b - a:.6f}) * s" for a, b in zip(q0, q1)]}
    else:
        way = [q0 + rng.normal(0, 0.4, n) * k for k in range(3)]
        path = {"type": "waypoints", "q": [[float(x) for x in w] for w in way]}
    return {"name": f"arm{i}", "gravity": [0, float(rng.choice([0.0, -9.81])), 0],
            "bodies": [{"type": "chain", "name": "arm", "base": [0, 0, 0], "planar": True, "bars": bars}],
            "anchors": anchors, "tendon_defaults": {"f_y": float(np.exp(rng.uniform(np.log(10), np.log(1000))))},
            "tendons": tendons, "path": path, "margin": float(rng.uniform(0.6, 1.0)),
            "allocation": str(rng.choice(["free", "minmax", "least_squares"])),
            "sdot_end": float(rng.uniform(1.0, 30.0)) if rng.random() < 0.2 else 0.0}


# -- the independent LP -------------------------------------------------------------------------------
def _path_dynamics(p: Problem, s: np.ndarray):
    """tau = m a + c b + g at the points s from the model's inverse dynamics (not tot's rows)."""
    path, model = p.path, p.model
    q, qs, qss = path(s, 0), path(s, 1), path(s, 2)
    idm = model.mapped("inverse_dynamics", len(s))
    z = np.zeros_like(q)
    g, G = idm(q.T, z.T, z.T)
    g = np.asarray(g).T
    m_ = np.asarray(idm(q.T, z.T, qs.T)[0]).T - g
    c_ = np.asarray(idm(q.T, qs.T, qss.T)[0]).T - g
    return m_, c_, g, model.unstack_G(G, len(s))


def discrete_feasible(p: Problem, segments: int, end: bool) -> bool:
    """Is the discrete problem on the first ``segments`` of the N-grid feasible (from b_0 =
    sdot_start^2; with b = sdot_end^2 at s = 1 if ``end``)? One LP in (b, a, t), HiGHS."""
    K = segments
    s = np.linspace(0.0, 1.0, N + 1)
    ds = s[1] - s[0]
    w = np.tile([0.0, 0.5, 1.0], K)
    seg = np.repeat(np.arange(K), 3)
    pts = s[seg] + w * ds
    m_s, c_s, g_s, G = _path_dynamics(p, pts)
    n, m = p.model.n, p.model.m
    E = len(pts)
    ib, ia, it = 0, K + 1, 2 * K + 1
    nx = it + E * m
    rows, cols, vals, rhs = [], [], [], []
    r = 0
    for k in range(K):  # b_k+1 - b_k - 2 ds a_k = 0
        rows += [r, r, r]
        cols += [ib + k + 1, ib + k, ia + k]
        vals += [1.0, -1.0, -2 * ds]
        rhs.append(0.0)
        r += 1
    t_d = 0.5 * (p.model.t_min + p.model.t_max)
    for e in range(E):  # G t - m a - c b = g
        k, we = seg[e], w[e]
        for i in range(n):
            rows += [r] * (m + 3)
            cols += list(range(it + e * m, it + e * m + m)) + [ia + k, ib + k, ib + k + 1]
            vals += list(G[e, i]) + [-m_s[e, i], -c_s[e, i] * (1 - we), -c_s[e, i] * we]
            rhs.append(g_s[e, i])
            r += 1
        if p.allocation == "least_squares":  # t - t_d orthogonal to the null space of G
            _, _, Vt = np.linalg.svd(G[e])
            for v in Vt[n:]:
                rows += [r] * m
                cols += list(range(it + e * m, it + e * m + m))
                vals += list(v)
                rhs.append(float(v @ t_d))
                r += 1
    A = sp.coo_matrix((vals, (rows, cols)), shape=(r, nx)).tocsr()
    half = 0.5 * p.margin * (p.model.t_max - p.model.t_min)
    bounds = [(0.0, None)] * (K + 1) + [(None, None)] * K + list(zip(np.tile(t_d - half, E), np.tile(t_d + half, E)))
    bounds[ib] = (p.sdot_start ** 2,) * 2
    if end:
        bounds[ib + K] = (p.sdot_end ** 2,) * 2
    res = linprog(np.zeros(nx), A_eq=A, b_eq=np.array(rhs), bounds=bounds, method="highs")
    assert res.status in (0, 2), res.message
    return res.status == 0


def point_lp(p: Problem, s: float, b: float | None = None, sense: float = 0.0):
    """LP at one s over (a, b, t): G t = m a + c b + g, t in the box, b >= 0 (or b fixed);
    objective sense * a. Returns (status, a)."""
    m_s, c_s, g_s, G = (x[0] for x in _path_dynamics(p, np.array([s])))
    n, m = p.model.n, p.model.m
    A = [np.hstack([G, -m_s[:, None], -c_s[:, None]])]
    rhs = [g_s]
    t_d = 0.5 * (p.model.t_min + p.model.t_max)
    if p.allocation == "least_squares":
        Vt = np.linalg.svd(G)[2][n:]
        A.append(np.hstack([Vt, np.zeros((len(Vt), 2))]))
        rhs.append(Vt @ t_d)
    half = 0.5 * p.margin * (p.model.t_max - p.model.t_min)
    bounds = list(zip(t_d - half, t_d + half)) + [(None, None), (0.0, None) if b is None else (b, b)]
    cost = np.zeros(m + 2)
    cost[m] = sense
    res = linprog(cost, A_eq=np.vstack(A), b_eq=np.concatenate(rhs), bounds=bounds, method="highs")
    return res.status, (res.x[m] if res.status == 0 else None)


def confirm_infeasible(p: Problem, s_fail: float, message: str) -> str:
    """Check an infeasibility independently; returns how it was confirmed."""
    if "no admissible motion at s" in message:  # pointwise: no (a, b >= 0, t) at s, some just before
        assert point_lp(p, s_fail)[0] == 2, message
        assert s_fail == 0.0 or point_lp(p, max(s_fail - 2e-3, 0.0))[0] == 0, message
        return "point"
    if "is not admissible at s = " in message:  # the boundary state itself
        b = (p.sdot_start if s_fail == 0.0 else p.sdot_end) ** 2
        assert point_lp(p, s_fail, b=b)[0] == 2, message
        return "boundary state"
    if "cannot start from rest at s = 0" in message:  # largest a at rest <= 0
        status, a = point_lp(p, 0.0, b=0.0, sense=-1.0)
        assert status == 2 or a <= 1e-7 * max(1.0, abs(point_lp(p, 0.0, b=0.0, sense=1.0)[1] or 1.0)), message
        return "start"
    if "cannot come to rest at s = 1" in message:  # least a at rest >= 0
        status, a = point_lp(p, 1.0, b=0.0, sense=1.0)
        assert status == 2 or a >= -1e-7 * max(1.0, abs(point_lp(p, 1.0, b=0.0, sense=-1.0)[1] or 1.0)), message
        return "end at rest"
    if "G drops rank" in message:
        sv = np.linalg.svd(p.model.G_batch(p.path(np.array([s_fail]), 0))[0], compute_uv=False)
        scale = np.max(np.linalg.svd(p.model.G_batch(p.path(np.linspace(0, 1, 101), 0)), compute_uv=False))
        assert sv[-1] <= 1e-6 * scale, (s_fail, sv, message)
        return "rank"
    k = int(round(s_fail * N))
    if k >= N - 1:  # at the end: the whole problem is infeasible, the path up to just before is not
        assert not discrete_feasible(p, N, end=True), message
        assert discrete_feasible(p, N - 3, end=False), message
        return "end"
    assert not discrete_feasible(p, min(N, k + 3), end=False), (s_fail, message)
    if k >= 3:
        assert discrete_feasible(p, k - 2, end=False), (s_fail, message)
    return "prefix"


# -- the property ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def arms():
    rng = np.random.default_rng(SEED)
    out = []
    for i in range(ARMS):
        d = random_arm(rng, i)
        try:
            out.append((d, Problem.from_spec(parse_spec(d))))
        except SpecError as err:  # a random path may stop (q' = 0): rejected with one line
            assert "\n" not in str(err) and str(err).startswith("path: ")
            out.append((d, None))
    return out


def test_random_arms_every_solver(arms):
    counts = Counter()
    for d, p in arms:
        if p is None:
            counts["rejected spec"] += 1
            continue
        for name in solver_names():
            r = get_solver(name).solve(p, grid=N)
            counts[(name, r.status.value)] += 1
            if r.status == Status.OPTIMAL:
                assert r.certificate.ok and np.isfinite(r.duration) and r.duration > 0, (d["name"], name, r.message)
                assert np.all(np.isfinite(r.tensions)) and np.all(np.isfinite(r.time))
            elif r.status == Status.INFEASIBLE:
                assert r.fail_s is not None and 0.0 <= r.fail_s <= 1.0, (d["name"], name, r.message)
                counts["confirmed " + confirm_infeasible(p, r.fail_s, r.message)] += 1
            else:  # failed (e.g. a profile that fails the certificate): never called optimal, said in one line
                assert r.message and "\n" not in r.message, (d["name"], name, r.message)
                if r.extra.get("certificate_failed"):
                    counts[(name, "failed: certificate")] += 1
    print("\nrandom arms:", dict(counts))
    ok = sum(v for k, v in counts.items() if isinstance(k, tuple) and k[1] == "optimal")
    bad = sum(v for k, v in counts.items() if isinstance(k, tuple) and k[1] == "infeasible")
    assert ok >= 4 * len(solver_names()) and bad >= 4 * len(solver_names()), counts  # both kinds exercised


@pytest.mark.parametrize("which", ["feasible", "infeasible"])
def test_random_arm_through_cli_solver_all(arms, which, tmp_path):
    """One feasible and one infeasible arm through ``tot solve --solver all``."""
    for d, p in arms:
        if p is None:
            continue
        r = get_solver("reachability").solve(p, grid=N)
        if (r.status == Status.OPTIMAL) == (which == "feasible"):
            break
    else:
        pytest.skip(f"no {which} arm among the random ones")
    f = tmp_path / f"{d['name']}.yaml"
    f.write_text(yaml.safe_dump(d))
    out = tmp_path / "s.json"
    rc = main(["solve", str(f), "--solver", "all", "--grid", str(N), "--out", str(tmp_path / "o"), "--no-plots",
               "--json", str(out)])
    results = json.loads(out.read_text())["results"]
    assert len(results) == len(solver_names())
    for res in results:
        if res["status"] == "optimal":
            assert res["certificate"]["ok"] and res["duration"] is not None and res["duration"] > 0
        elif res["status"] == "infeasible":
            confirm_infeasible(p, res["fail_s"], res["message"])
    # an external reference (toppra) whose certificate fails between its gridpoints is reported, not fatal
    passed = [x["status"] == "optimal" or (get_solver(x["solver"]).external and x["status"] == "failed"
                                           and "certificate failed" in x["message"]) for x in results]
    assert rc == (0 if which == "feasible" and all(passed) else 1)
