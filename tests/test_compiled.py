"""The speed work changes no computed number: compiled model code against CasADi's VM, the
chunked certificate against one chunk, the compiled allocations against their references."""
from __future__ import annotations

import warnings
from dataclasses import asdict

import numpy as np
import pytest

from tot import allocation as alloc
from tot import certify as C
from tot.allocation import formulas
from tot.model.compiled import batch_function
from tot.problem import Problem
from tot.solvers.base import get_solver

TOL = 1e-12


def _close(a, b, tol=TOL):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    both_nan = np.isnan(a) & np.isnan(b)
    assert np.all(np.abs(np.where(both_nan, 0.0, a - b)) <= tol * np.maximum(1.0, np.abs(np.where(both_nan, 0.0, a))))


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    import os

    old = os.environ.get("TOT_CACHE_DIR")
    os.environ["TOT_CACHE_DIR"] = str(tmp_path_factory.mktemp("tot_cache"))
    yield
    if old is None:
        os.environ.pop("TOT_CACHE_DIR")
    else:
        os.environ["TOT_CACHE_DIR"] = old


@pytest.mark.parametrize("name", ["plant1", "two_link_pulley"])
def test_compiled_path_coefficients_equal_the_vm(cache, problems_dir, name):
    p = Problem.from_file(problems_dir / f"{name}.yaml")
    s = np.linspace(0.0, 1.0, 301)
    q, qs, qss = p.path(s, 0), p.path(s, 1), p.path(s, 2)
    for fn in ("path_coeffs", "inverse_dynamics"):
        compiled = p.model.batch(fn, compiled=True)
        assert compiled.compiled
        a = compiled(q, qs, qss)
        b = p.model.batch(fn, compiled=False)(q, qs, qss)
        old = p.model.mapped(fn, len(s))(q.T, qs.T, qss.T)  # the pre-batch mapped call
        for x, y, z in zip(a, b, old):
            _close(x, y)
            z = np.asarray(z)
            _close(x, z.T if x.ndim == 2 else p.model.unstack_G(z, len(s)))


def test_no_compiler_falls_back_once(cache, problems_dir, monkeypatch, tmp_path):
    monkeypatch.setenv("TOT_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "false")  # a "compiler" that always fails
    monkeypatch.setattr("tot.model.compiled._WARNED", False)
    monkeypatch.setattr("tot.model.compiled.COMPILE_WORK", 0.0)  # compile even a tiny batch
    monkeypatch.setattr("tot.model.compiled._LIBS", {})  # nothing loaded in this process yet
    p = Problem.from_file(problems_dir / "plant1.yaml")
    f = batch_function(p.model.path_coeffs)
    s = np.linspace(0.0, 1.0, 11)
    args = p.path(s, 0), p.path(s, 1), p.path(s, 2)
    with pytest.warns(RuntimeWarning, match="compiled model evaluation unavailable"):
        a = f(*args)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b = batch_function(p.model.path_coeffs)(*args)  # said once
    assert not f.compiled
    for x, y in zip(a, b):
        _close(x, y)


@pytest.mark.parametrize("name", ["plant1", "fig2_system1", "robot6_vel_acc"])
def test_certificate_in_chunks_equals_one_chunk(problems_dir, monkeypatch, name):
    p = Problem.from_file(problems_dir / f"{name}.yaml")
    prof = get_solver("reachability").profile(p, 60)
    whole = asdict(C.certify(p, prof.s, prof.a, prof.b, a_end=prof.a_end))
    monkeypatch.setattr(C, "CHUNK", 7)
    parts = asdict(C.certify(p, prof.s, prof.a, prof.b, a_end=prof.a_end))
    res = C.finish(p, "reachability", 60, prof, 0.0)  # reuses its node evaluations
    fin = asdict(res.certificate)
    # finish certifies b = sdot^2 as the Result stores it (one ulp from prof.b): where the worst
    # excess is roundoff (<= 1e-12 of max f_y, as benchmarks/compare.py), its place is a tie
    roundoff = p.has_tendons and max(whole["max_violation_bound"], fin["max_violation_bound"]) <= (
        1e-12 * float(np.max(np.abs(p.tension_box()))))
    for k, v in whole.items():
        if isinstance(v, float):
            _close(parts[k], v)
            if not (roundoff and k in ("worst_s", "bound_s", "violation_ratio")):  # ratio: roundoff / tol
                _close(fin[k], v)
        else:
            assert parts[k] == v, k


@pytest.mark.parametrize("name", ["plant1", "two_link_pulley"])
def test_least_squares_node_tensions_from_the_certificate(problems_dir, monkeypatch, name):
    """finish's node tensions (taken from the certificate's node samples, in chunks) are the
    allocation of finish's own (G, tau) at the nodes, bit for bit, with the same saturation."""
    p = Problem.from_file(problems_dir / f"{name}.yaml")
    assert p.allocation == "least_squares"
    prof = get_solver("reachability").profile(p, 60)
    monkeypatch.setattr(C, "CHUNK", 7)
    res = C.finish(p, "reachability", 60, prof, 0.0)
    tau, G = C.dynamics(p, res.q, res.qdot, res.qddot)
    t, S = C.tensions_finite(p, G, tau)
    assert np.array_equal(res.tensions, t) and np.array_equal(res.saturation, S)
    assert np.isfinite(t).all()


def test_least_squares_batch_reuses_equal_G_bit_for_bit(rng):
    """Runs of equal G (signed zeros told apart): the same t and ok as every point on its own."""
    from tot.allocation._least_squares import _least_squares_batch

    G = rng.standard_normal((90, 3, 5))
    G[1::3] = G[0::3]
    G[2::6] = G[1::6]
    G[10, 1] = 2.0 * G[10, 0]  # rank deficient, repeated: ok False twice
    G[11] = G[10]
    G[20, 0, 0] = 0.0
    G[21] = G[20]
    G[21, 0, 0] = -0.0
    tau = rng.standard_normal((90, 3))
    t_d = np.linspace(1.0, 5.0, 5)
    t, ok = _least_squares_batch(G, tau, t_d, 1e10)
    for k in range(90):
        tk, okk = _least_squares_batch(G[k:k + 1].copy(), tau[k:k + 1].copy(), t_d, 1e10)
        assert ok[k] == okk[0] and np.array_equal(t[k], tk[0], equal_nan=True), k
    assert not ok[10] and not ok[11] and ok.sum() == 88


def test_kinematic_problem_never_evaluates_dynamics(problems_dir):
    p = Problem.from_file(problems_dir / "robot6_vel_acc.yaml")
    res = get_solver("reachability").solve(p, grid=50)
    assert res.certificate.ok
    assert not any(isinstance(k, tuple) and "inverse_dynamics" in k for k in p.model._maps)


def test_least_squares_batch_equals_the_svd(rng):
    G = rng.standard_normal((40, 4, 7))
    G[3, 2] = G[3, 1]  # rank deficient: decided by the SVD, still solvable or NaN
    G[5] = 0.0
    tau = rng.standard_normal((40, 4))
    tau[5] = 0.0
    tau[3] = G[3] @ rng.standard_normal(7)
    lo, hi = np.zeros(7), np.full(7, 10.0)
    t = alloc.least_squares_batch(G, tau, lo, hi)
    ref = formulas._least_squares_svd(G, tau, 0.5 * (lo + hi), None)
    _close(t, ref, 1e-11)
    assert np.isfinite(t[3]).all() and np.isfinite(t[5]).all()  # tau = 0 at G = 0: t = t_d
    tau2 = tau.copy()
    tau2[3, 2] += 1.0  # rows 1 and 2 of G are equal, of tau not: outside range(G)
    assert np.isnan(alloc.least_squares_batch(G, tau2, lo, hi)[3]).all()


def test_minmax_batch_one_joint_two_tendons(rng):
    """n = 1, m = 2 (fig2's systems): the scalar branch of _minmax_rho1_batch is the generic QR null
    space (_null_qr) and 1-D minimum bit for bit, and agrees with the call per point (SVD)."""
    from tot.allocation._qr import _null_qr
    from tot.allocation._simplex import _minmax_1d_batch, _minmax_rho1_batch

    G = rng.standard_normal((80, 1, 2)) * 10.0 ** rng.uniform(-3, 3, (80, 1, 1))
    G[3, 0, 0] = 0.0
    G[4, 0, 1] = 0.0
    G[5, 0, 0] = -G[5, 0, 0]
    G[6] = 0.0  # rank 0: through the call
    tau = 3.0 * rng.standard_normal((80, 1))
    tau[6] = 0.0
    lo, hi = np.array([0.0, 5.0]), np.array([10.0, 40.0])
    a = alloc.MinMaxAllocator(lo, hi)
    t, ok = _minmax_rho1_batch(G, tau, a.d, a.t_d, 1e12)
    assert not ok[6] and ok.sum() == 79
    for k in np.flatnonzero(ok):
        okk, Z, up = _null_qr(G[k], tau[k], a.d, a.t_d, 1e12)
        x = _minmax_1d_batch(Z.T.copy(), up[None])[0]
        assert okk and np.array_equal(t[k], a.t_d + (up + Z[:, 0] * x) / a.d)
    ref = np.array([alloc.MinMaxAllocator(lo, hi)(Gk, tk).t for Gk, tk in zip(G, tau)])
    _close(alloc.MinMaxAllocator(lo, hi).batch(G, tau), ref, 1e-11)


def test_minmax_batch_equals_one_call_per_point(rng):
    G = rng.standard_normal((60, 2, 3))
    G[7, 1] = 0.5 * G[7, 0]  # rank deficient: through the call
    tau = 3.0 * rng.standard_normal((60, 2))
    lo, hi = np.zeros(3), np.full(3, 10.0)
    ref_alloc = alloc.MinMaxAllocator(lo, hi)
    ref = np.array([ref_alloc(Gk, tk).t for Gk, tk in zip(G, tau)])
    t = alloc.MinMaxAllocator(lo, hi).batch(G, tau)
    _close(t, ref, 1e-11)
