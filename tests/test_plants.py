"""Plant 1 and Plant 2 (paper Sec. 8): dimensions, full row rank of G along the path, and a
prestress at rest (G t = 0 with every tension strictly inside its bounds) at q0 and along the path."""
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from tot.problem import Problem

ROOT = Path(__file__).resolve().parents[1] / "problems"
N_SAMPLES = 100


def prestress_margin(G, t_min, t_max):
    """max eps s.t. G t = 0, t_min + eps <= t <= t_max - eps (LP, HiGHS)."""
    n, m = G.shape
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_ub = np.block([[-np.eye(m), np.ones((m, 1))], [np.eye(m), np.ones((m, 1))]])
    b_ub = np.concatenate([-t_min, t_max])
    A_eq = np.hstack([G, np.zeros((n, 1))])
    r = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=np.zeros(n),
                bounds=[(None, None)] * (m + 1), method="highs")
    assert r.status == 0, r.message
    return r.x[-1]


@pytest.fixture(scope="module", params=[("plant1", 4, 6, 30.0), ("plant2", 21, 30, 25.0)],
                ids=["plant1", "plant2"])
def plant(request):
    name, n, m, eps_min = request.param
    return Problem.from_file(ROOT / f"{name}.yaml"), n, m, eps_min


def test_dimensions(plant):
    prob, n, m, _ = plant
    assert (prob.model.n, prob.model.m) == (n, m)
    assert prob.path is not None


def test_path_moves_every_coordinate(plant):
    prob, *_ = plant
    q = prob.path(np.array([0.0, 1.0]))
    assert np.all(np.abs(q[1] - q[0]) > 1e-3)
    np.testing.assert_allclose(prob.q0, q[0], atol=1e-9)


def test_rank_along_path(plant):
    prob, n, _, _ = plant
    c = prob.coeffs(np.linspace(0.0, 1.0, N_SAMPLES))
    sv = np.linalg.svd(c.G, compute_uv=False)  # (N, n)
    assert sv.shape[1] == n
    assert sv[:, -1].min() > 0.1, sv[:, -1].min()  # well away from singular (measured >= 0.146)
    assert all(np.linalg.matrix_rank(G) == n for G in c.G)


def test_prestress_at_q0(plant):
    prob, _, _, eps_min = plant
    G = prob.model.eval("G", prob.q0)
    eps = prestress_margin(G, prob.model.t_min, prob.model.t_max)
    assert eps >= eps_min


def test_prestress_along_path(plant):
    prob, _, _, eps_min = plant
    c = prob.coeffs(np.linspace(0.0, 1.0, N_SAMPLES))
    eps = [prestress_margin(G, prob.model.t_min, prob.model.t_max) for G in c.G]
    assert min(eps) >= eps_min, min(eps)


def test_least_squares_rest_tensions_admissible(plant):
    """allocation: least_squares is declared; at rest t = (I - G^+ G) t_d stays inside the bounds."""
    prob, *_ = plant
    assert prob.allocation == "least_squares"
    c = prob.coeffs(np.linspace(0.0, 1.0, N_SAMPLES))
    t_min, t_max = prob.model.t_min, prob.model.t_max
    t_d = 0.5 * (t_min + t_max)
    for G in c.G:
        t = t_d - np.linalg.pinv(G) @ (G @ t_d)
        assert np.all(t > t_min) and np.all(t < t_max)
