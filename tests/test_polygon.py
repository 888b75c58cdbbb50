"""LP polygons for free / minmax allocation (tot.solvers.integrator.polygon): the rows agree with the explicit
zonotope facets where those can be listed, and the integrator gives the same optimum through
either; beyond FACET_LIMIT the integrator still returns a certified optimum."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import tot.constraints.rows as constraints
from tot.constraints import FacetLimitError, canonical, facet_count
from tot.problem import Problem
from tot.result import Status
from tot.solvers.integrator import IntegratorSolver
from tot.constraints import bounds, mvc_rows
from tot.solvers.integrator.phase import PhaseTable
from tot.solvers.integrator.polygon import PolygonRows, polygon_rows
from tot.spec import parse_spec

PROBLEMS_DIR = Path(__file__).resolve().parent.parent / "problems"


def chain_spec(n: int, m: int, seed: int = 1, allocation: str = "free"):
    """A planar chain of n bars: an antagonistic pulley pair on every joint (force closure) and
    m - 2n straight tendons from random anchors to bar tips (so G varies along the path; tendons
    on one tip make dependent columns, as in real plants). The path moves every joint linearly."""
    rng = np.random.default_rng(seed)
    bars = [{"name": f"b{i}", "length": 0.5, "mass": 0.3} for i in range(n)]
    anchors = [{"name": f"p{k}", "position": [float(x), float(y), 0.0]}
               for k, (x, y) in enumerate(rng.uniform(-3, 3, size=(m - 2 * n, 2)))]
    tendons = [{"name": f"j{i}{side}", "pulleys": [{"joint": f"arm.b{i}", "radius": r}], "rest_length": 1.0}
               for i in range(n) for side, r in (("p", 1.0), ("m", -1.0))]
    tendons += [{"name": f"t{k}", "nodes": [f"p{k}", f"arm.b{(3 * k) % n}.tip"]} for k in range(m - 2 * n)]
    q0 = np.cumsum(rng.uniform(-0.5, 0.5, n)) + 0.3
    amp = rng.uniform(-0.4, 0.4, n)
    return parse_spec({
        "name": f"chain{n}x{m}", "gravity": [0, 0, -9.81],
        "bodies": [{"type": "chain", "name": "arm", "base": [0, 0, 0], "planar": True, "bars": bars}],
        "anchors": anchors, "tendon_defaults": {"f_y": 100, "t_min": 0}, "tendons": tendons,
        "path": {"type": "expression", "q": [f"{q0[i]:.6f} + {amp[i]:.6f}*s" for i in range(n)]},
        "allocation": allocation, "margin": 0.9})


def _small(name: str) -> Problem:
    if name.startswith("chain"):
        n, m = (int(x) for x in name[5:].split("x"))
        return Problem.from_spec(chain_spec(n, m))
    return Problem.from_file(PROBLEMS_DIR / name).replace(allocation="free")


SMALL = ["two_link_pulley.yaml", "fig2_system2.yaml", "chain3x8", "chain4x10"]


@pytest.mark.parametrize("name", SMALL)
def test_polygon_rows_match_facets(rng, name):
    p = _small(name)
    c = p.coeffs(np.linspace(0.0, 1.0, 101))
    ref, got = canonical(p, c), polygon_rows(p, c)
    assert got.A.shape[1] <= ref.A.shape[1]  # only the facets that are polygon edges somewhere
    m_ref = mvc_rows(ref.A, ref.B, ref.C, ref.b_max)
    m_got = mvc_rows(got.A, got.B, got.C, got.b_max)
    assert np.array_equal(np.isfinite(m_ref), np.isfinite(m_got))
    fin = np.isfinite(m_ref)
    np.testing.assert_allclose(m_got[fin], m_ref[fin], rtol=1e-8, atol=1e-10)
    for _ in range(5):
        b = rng.random(len(c.s)) * np.where(fin, m_ref, 50.0)
        f0, g0 = bounds(ref.A, ref.B, ref.C, b)
        f1, g1 = bounds(got.A, got.B, got.C, b)
        ok = f0 <= g0  # below the MVC but under the polygon's lowest b the rows need not agree
        assert np.array_equal(ok, f1 <= g1 + 1e-8 * (1 + np.abs(g1)))
        np.testing.assert_allclose(f1[ok], f0[ok], rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(g1[ok], g0[ok], rtol=1e-8, atol=1e-8)


def test_rows_exact_between_table_points(rng):
    """Off the table the same row set is evaluated in closed form: still the polygon there."""
    p = _small("chain4x10")
    rows = PolygonRows(p, p.coeffs(np.linspace(0.0, 1.0, 201)))
    s = np.sort(rng.random(40))
    c = p.coeffs(s)
    ref, got = canonical(p, c), rows.canonical(c)
    m_ref = mvc_rows(ref.A, ref.B, ref.C, ref.b_max)
    m_got = mvc_rows(got.A, got.B, got.C, got.b_max)
    np.testing.assert_allclose(m_got, m_ref, rtol=1e-8)
    assert rows.stats.local == 0 and rows.stats.infeasible == 0


def test_integrator_same_optimum_through_polygons(monkeypatch):
    p = _small("two_link_pulley.yaml")
    ref = IntegratorSolver().profile(p, 100, table=400)
    monkeypatch.setattr(constraints, "FACET_LIMIT", 1)
    with pytest.raises(FacetLimitError):
        canonical(p, p.coeffs(np.array([0.5])))
    tab = PhaseTable(p, size=400)
    assert tab.polygons is not None
    got = IntegratorSolver().profile(p, 100, table=400)
    assert abs(got.extra["duration_optimum"] / ref.extra["duration_optimum"] - 1) < 1e-6
    res = IntegratorSolver().solve(p, grid=100, table=400)
    assert res.status == Status.OPTIMAL, res.message


def test_integrator_beyond_facet_limit():
    """n = 8, m = 18: 2 C(18, 7) = 63648 facets, more than FACET_LIMIT; certified by min-max."""
    p = Problem.from_spec(chain_spec(8, 18, seed=2))
    assert facet_count(p.model.m, p.model.n) > constraints.FACET_LIMIT
    with pytest.raises(FacetLimitError):
        canonical(p, p.coeffs(np.array([0.5])))
    res = IntegratorSolver().solve(p, grid=100)
    assert res.status == Status.OPTIMAL, res.message
    assert np.isfinite(res.duration) and res.duration > 0
    minmax = IntegratorSolver().solve(p.replace(allocation="minmax"), grid=100)
    assert minmax.status == Status.OPTIMAL, minmax.message
    assert abs(minmax.duration / res.duration - 1) < 1e-9  # minmax is feasible exactly where free is
