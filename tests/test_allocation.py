"""tot.allocation against independent oracles: closed forms of the paper's Fig. 2 systems,
direct scipy.optimize.linprog LPs in t-space, numpy lstsq / matrix_rank."""
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from tot import allocation as al
from tot.allocation import _simplex
from tot.model.build import build_model
from tot.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
F_Y = 100.0
R = 0.1
A_LINK = np.sqrt(3) / 2


# ----------------------------------------------------------------------------- oracles

def lp_minmax(G, tau, t_min, t_max):
    """min s s.t. G t = tau, |D (t - t_d)| <= s, directly in t (no SVD): (S*, t) or (inf, None)."""
    n, m = G.shape
    d = 2 / (t_max - t_min)
    td = (t_min + t_max) / 2
    c = np.r_[np.zeros(m), 1.0]
    I = np.diag(d)
    one = np.ones((m, 1))
    res = linprog(c, A_ub=np.block([[I, -one], [-I, -one]]), b_ub=np.r_[d * td, -d * td],
                  A_eq=np.c_[G, np.zeros((n, 1))], b_eq=tau,
                  bounds=[(None, None)] * m + [(0, None)], method="highs")
    if res.status == 2:
        return np.inf, None
    assert res.status == 0, res.message
    return res.fun, res.x[:m]


def lp_feasible(G, tau, t_min, t_max):
    """Is there t with G t = tau and t_min <= t <= t_max? (zero objective)."""
    m = G.shape[1]
    res = linprog(np.zeros(m), A_eq=G, b_eq=tau, bounds=list(zip(t_min, t_max)), method="highs")
    assert res.status in (0, 2), res.message
    return res.status == 0


def random_case(rng, n_max=7, extra_max=6, deficient=0.15):
    n = int(rng.integers(1, n_max + 1))
    m = n + int(rng.integers(0, extra_max + 1))
    G = rng.normal(size=(n, m))
    if n > 1 and rng.random() < deficient:          # rank-deficient G
        G[-1] = rng.normal() * G[0]
    t_min = rng.uniform(0, 5, m) * (rng.random() < 0.7)
    t_max = t_min + rng.uniform(1, 20, m)
    tau = rng.normal(size=n) * rng.uniform(0.1, 15)
    if n > 1 and rng.random() < 0.5 and np.linalg.matrix_rank(G) < n:
        tau = G @ rng.uniform(t_min, t_max)        # consistent with the deficient G
    return G, tau, t_min, t_max


@pytest.fixture(scope="module")
def fig2():
    m1 = build_model(load_spec(ROOT / "problems/fig2_system1.yaml"))
    m2 = build_model(load_spec(ROOT / "problems/fig2_system2.yaml"))
    return m1, m2


def G2_closed(theta):
    """Paper's G_2 with our sign (G = -dL/dq): a e sin(theta) [1/sqrt(c1), -1/sqrt(c2)]."""
    e = 0.5 / A_LINK
    c1 = 1 + e ** 2 + 2 * e * np.cos(theta)
    c2 = c1 - 4 * e * np.cos(theta)
    return A_LINK * e * np.sin(theta) * np.array([[1 / np.sqrt(c1), -1 / np.sqrt(c2)]])


# ----------------------------------------------------------------------------- scaling, S, gamma

def test_scaling_definition1_is_paper_D():
    D, e, t_d = al.scaling(np.zeros(3), np.array([10.0, 20.0, 40.0]))
    np.testing.assert_allclose(np.diag(D), [0.2, 0.1, 0.05])
    np.testing.assert_allclose(D @ t_d, e)                  # t_d = D^-1 e (Corollary 1)
    D, e, t_d = al.scaling([2.0, 5.0], [6.0, 25.0])
    np.testing.assert_allclose(np.diag(D), [0.5, 0.1])
    np.testing.assert_allclose(t_d, [4.0, 15.0])
    with pytest.raises(ValueError, match="t_max"):
        al.scaling([1.0], [1.0])


def test_saturation_and_gamma():
    t_min, t_max = np.array([0.0, 10.0]), np.array([100.0, 30.0])
    assert al.saturation([50.0, 20.0], t_min, t_max) == 0
    assert al.saturation([0.0, 20.0], t_min, t_max) == pytest.approx(1.0)
    assert al.saturation([50.0, 35.0], t_min, t_max) == pytest.approx(1.5)
    t = np.array([80.0, 12.0])
    g = al.gamma(t, t_min, t_max)
    assert g == pytest.approx(2.0)
    # Corollary 1 (uniform): gamma = f_y/2 - ||t - t_d||_inf
    tu = np.array([30.0, 95.0, 50.0])
    assert al.gamma(tu, 0, F_Y) == pytest.approx(F_Y / 2 - np.max(np.abs(tu - F_Y / 2)))
    # (iii): t + d in A iff ||d||_inf < gamma (probe just inside / outside along the worst tendon)
    for scale, inside in ((0.999, True), (1.001, False)):
        d = np.array([0.0, -g * scale])
        s = al.saturation(t + d, t_min, t_max)
        assert (s <= 1) == inside


# ----------------------------------------------------------------------------- decomposition

def test_decompose_identities():
    rng = np.random.default_rng(0)
    for _ in range(50):
        G, *_ = random_case(rng)
        n, m = G.shape
        G_pinv, G_perp, r = al.decompose(G)
        assert r == np.linalg.matrix_rank(G)
        assert G_perp.shape == (m, m - r) and al.rho(G) == m - r
        np.testing.assert_allclose(G @ G_pinv @ G, G, atol=1e-10)
        np.testing.assert_allclose(G_pinv, np.linalg.pinv(G), atol=1e-10)
        np.testing.assert_allclose(G @ G_perp, 0, atol=1e-10)
        np.testing.assert_allclose(G_perp.T @ G_perp, np.eye(m - r), atol=1e-12)
        if r == n:
            np.testing.assert_allclose(G @ G_pinv, np.eye(n), atol=1e-10)


def test_exists_against_lstsq_residual():
    rng = np.random.default_rng(1)
    G = rng.normal(size=(3, 5))
    G[2] = G[0] + 2 * G[1]                                   # rank 2
    tau_in = G @ rng.normal(size=5)
    tau_out = tau_in + np.array([0.0, 0.0, 1e-3])
    for tau, want in ((tau_in, True), (tau_out, False), (np.zeros(3), True)):
        res = np.linalg.norm(G @ np.linalg.lstsq(G, tau, rcond=None)[0] - tau)
        assert (res < 1e-9 * max(np.linalg.norm(tau), 1e-300) or not tau.any()) == want
        assert al.exists(G, tau) == want
    out = al.allocate(G, tau_out, np.zeros(5), np.full(5, 10.0))
    assert out.status is al.AllocationStatus.NO_SOLUTION and not out.feasible
    assert np.isinf(out.S) and np.all(np.isnan(out.t))


def test_eta_2_is_least_squares():
    rng = np.random.default_rng(2)
    for _ in range(30):
        G, tau, t_min, t_max = random_case(rng, deficient=0)
        G_pinv, G_perp, _ = al.decompose(G)
        if G_perp.shape[1] == 0:
            continue
        _, _, t_d = al.scaling(t_min, t_max)
        eta_ls = np.linalg.lstsq(G_perp, t_d - G_pinv @ tau, rcond=None)[0]
        np.testing.assert_allclose(al.eta_2(G_perp, t_d), eta_ls, atol=1e-10)


# ----------------------------------------------------------------------------- Fig. 2 / Fig. 3

def test_model_G_matches_paper(fig2):
    m1, m2 = fig2
    for th in np.linspace(0.1, 3.0, 7):
        np.testing.assert_allclose(m1.eval("G", [th]), R * np.array([[1, -1]]), atol=1e-12)
        np.testing.assert_allclose(m2.eval("G", [th]), G2_closed(th), atol=1e-12)


def test_system1_closed_form(fig2):
    m1, _ = fig2
    G = m1.eval("G", [0.7])
    for tau in np.linspace(-0.2, 0.2, 41) * F_Y:
        out = al.allocate(G, [tau], m1.t_min, m1.t_max, "minmax")
        np.testing.assert_allclose(out.t, F_Y / 2 + tau / (2 * R) * np.array([1, -1]), atol=1e-9)
        assert out.S == pytest.approx(abs(tau) / (R * F_Y), abs=1e-12)
        assert out.feasible == (abs(tau) <= R * F_Y)
    alloc = al.MinMaxAllocator(m1.t_min, m1.t_max)             # rho = 1: the exact 1-D path
    for th in np.linspace(0.1, 3.0, 5):
        G = m1.eval("G", [th])           # SVD null vector entries differ in the last bit here
        for tau in np.linspace(-0.3, 0.3, 31) * F_Y:
            out = alloc(G, np.array([tau]))
            np.testing.assert_allclose(out.t, F_Y / 2 + tau / (2 * R) * np.array([1, -1]), atol=1e-9)
            assert out.S == pytest.approx(abs(tau) / (R * F_Y), abs=1e-12)
    assert alloc.stats["1d"] == 5 * 31


def test_minmax_never_worse_than_least_squares(fig2):
    _, m2 = fig2
    worse = []
    for th in np.radians(np.linspace(5, 175, 35)):
        G = m2.eval("G", [th])
        for tau in np.linspace(-0.5, 0.5, 21) * F_Y:
            s_inf = al.allocate(G, [tau], m2.t_min, m2.t_max, "minmax").S
            s_2 = al.allocate(G, [tau], m2.t_min, m2.t_max, "least_squares").S
            worse.append(s_inf - s_2)
    assert max(worse) <= 1e-12
    assert min(worse) < -0.05          # and strictly better somewhere (Fig. 3b vs 3c)


def sustainable(G, t_min, t_max):
    """Largest |tau| that both signs can carry, from the LP oracle by bisection on S = 1."""
    lo, hi = 0.0, 2 * F_Y
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        ok = all(lp_minmax(G, np.array([sg * mid]), t_min, t_max)[0] <= 1 for sg in (1, -1))
        lo, hi = (mid, hi) if ok else (lo, mid)
    return lo


def test_system2_sustains_more_torque(fig2):
    """Fig. 3a,b: over the plotted range (the spec path is 30..120 deg) system 2 carries more."""
    m1, m2 = fig2
    s1 = sustainable(m1.eval("G", [1.0]), m1.t_min, m1.t_max)
    assert s1 == pytest.approx(R * F_Y, rel=1e-9)           # closed form
    for th in np.radians(np.linspace(30, 150, 9)):
        assert sustainable(m2.eval("G", [th]), m2.t_min, m2.t_max) > 1.5 * s1
    for th in np.radians(np.linspace(30, 150, 13)):
        for tau in np.linspace(-0.15, 0.15, 31) * F_Y:   # A-region of system 1 inside system 2's
            ok1 = al.allocate(m1.eval("G", [th]), [tau], m1.t_min, m1.t_max).feasible
            ok2 = al.allocate(m2.eval("G", [th]), [tau], m2.t_min, m2.t_max).feasible
            assert ok2 or not ok1
    # (S_2 <= S_1 does not hold pointwise: G_2 t_d != 0, so S_2 > 0 at tau = 0 unless theta = 90 deg)
    # and not near the rank drop: the paper's claim is not for all theta
    assert sustainable(m2.eval("G", [np.radians(5)]), m2.t_min, m2.t_max) < s1


def test_leverage_bounds(fig2):
    m1, m2 = fig2
    G1 = m1.eval("G", [0.3])
    k1, k2 = al.leverage_k(G1, m1.t_min, m1.t_max, a=R)
    assert k1 == pytest.approx(0, abs=1e-12) and k2 == pytest.approx(0.5)   # G1+ = [1,-1]^T/(2r)
    for th in np.radians(np.linspace(10, 170, 17)):
        G2 = m2.eval("G", [th])
        k1, k2 = al.leverage_k(G2, m2.t_min, m2.t_max, a=A_LINK)
        for tau in np.linspace(-0.6, 0.6, 13) * F_Y:
            S1 = al.allocate(G1, [tau], m1.t_min, m1.t_max).S
            S2 = al.allocate(G2, [tau], m2.t_min, m2.t_max).S
            assert S1 <= al.pulley_bound([tau], R, F_Y) + 1e-12
            bound = al.tensegrity_bound(G2, [tau], m2.t_min, m2.t_max)
            assert bound == pytest.approx((k1 + k2 * abs(tau) / A_LINK) * 2 / F_Y)
            assert S2 <= bound + 1e-12
    k1, k2 = al.leverage_k(m2.eval("G", [np.pi / 2]), m2.t_min, m2.t_max, a=A_LINK)
    assert k1 == pytest.approx(0, abs=1e-9)                  # "k_1 ~ 0" at the symmetric pose


# ----------------------------------------------------------------------------- random LP checks

def test_eta_inf_admissible_iff_any_admissible():
    rng = np.random.default_rng(3)
    n_feas = n_infeas = 0
    for _ in range(250):
        G, tau, t_min, t_max = random_case(rng)
        out = al.allocate(G, tau, t_min, t_max, "minmax")
        feas = lp_feasible(G, tau, t_min, t_max)
        assert out.feasible == feas
        S_lp, _ = lp_minmax(G, tau, t_min, t_max)
        if np.isfinite(S_lp):
            assert out.S == pytest.approx(S_lp, abs=1e-9)
            np.testing.assert_allclose(G @ out.t, tau, atol=1e-8 * max(1, np.abs(tau).max()))
            assert al.saturation(out.t, t_min, t_max) == pytest.approx(out.S, abs=1e-15)
        else:
            assert out.status is al.AllocationStatus.NO_SOLUTION
        n_feas += feas
        n_infeas += not feas
    assert n_feas > 30 and n_infeas > 30                    # both kinds were exercised


def test_minmax_1d_exact():
    rng = np.random.default_rng(4)
    for k in range(300):
        m = int(rng.integers(1, 12))
        a = rng.normal(size=m) * (rng.random(m) > 0.15)       # some zero slopes
        b = rng.normal(size=m) * 3
        if k % 7 == 0:
            a[: m // 2] = a[0]                               # equal slopes
        if k % 5 == 0:                                       # equal up to rounding, one sign flipped
            a[: m // 2 + 1] = a[0] * (1 + 2e-16 * rng.integers(-2, 3, m // 2 + 1))
            a[0] = -a[0]
        x, val = al.minmax_1d(a, b)
        assert val == pytest.approx(np.max(np.abs(a * x + b)), abs=1e-12)
        res = linprog([0, 1], A_ub=np.c_[np.r_[a, -a], -np.ones(2 * m)], b_ub=np.r_[-b, b],
                      bounds=[(None, None), (0, None)], method="highs")
        assert val == pytest.approx(res.fun, abs=1e-9)


def check_against_lp(alloc, G, tau, t_min, t_max):
    out = alloc(G, tau)
    S_lp, _ = lp_minmax(G, tau, t_min, t_max)
    if not np.isfinite(S_lp):
        assert out.status is al.AllocationStatus.NO_SOLUTION
        return out
    assert out.S == pytest.approx(S_lp, abs=1e-9)
    assert out.feasible == (S_lp <= 1 + al.FEAS_TOL)
    np.testing.assert_allclose(G @ out.t, tau, atol=1e-8 * max(1, np.abs(tau).max()))
    assert al.saturation(out.t, t_min, t_max) == pytest.approx(out.S, abs=1e-15)
    return out


def test_realtime_allocator_agrees_with_lp_random():
    """1000 independent random cases; one allocator per bound set, reused across calls."""
    rng = np.random.default_rng(5)
    statuses = set()
    for _ in range(100):
        G0, _, t_min, t_max = random_case(rng)
        n, m = G0.shape
        alloc = al.MinMaxAllocator(t_min, t_max)
        for _ in range(10):
            G = rng.normal(size=(n, m))
            if n > 1 and rng.random() < 0.15:
                G[-1] = G[0]
            tau = rng.normal(size=n) * rng.uniform(0.1, 15)
            statuses.add(check_against_lp(alloc, G, tau, t_min, t_max).status)
    assert statuses == set(al.AllocationStatus)


def test_realtime_allocator_agrees_with_lp_along_trajectories():
    """Smooth G(s), tau(s) as in a control loop: exercises the basis-reuse path and HiGHS."""
    rng = np.random.default_rng(6)
    for n, m in ((4, 6), (1, 2), (3, 7), (21, 40)):
        t_min = rng.uniform(0, 5, m)
        t_max = t_min + rng.uniform(20, 60, m)
        alloc = al.MinMaxAllocator(t_min, t_max)
        G0, G1 = rng.normal(size=(n, m)), rng.normal(size=(n, m))
        tau0, tau1 = rng.normal(size=n) * 10, rng.normal(size=n) * 10
        for s in np.linspace(0, 1, 150):
            check_against_lp(alloc, G0 + 0.2 * np.sin(3 * s) * G1, tau0 * np.cos(2 * s) + tau1 * s,
                             t_min, t_max)
        if m - n >= 2:
            assert alloc.stats["reuse"] > 75


def test_least_squares_batch_matches_pointwise():
    rng = np.random.default_rng(7)
    n, m, N = 3, 5, 40
    G = rng.normal(size=(N, n, m))
    G[::5, 2] = G[::5, 0]                                    # rank-deficient every 5th point
    tau = rng.normal(size=(N, n)) * 5
    tau[::10] = np.einsum("nij,nj->ni", G[::10], rng.normal(size=(N // 10 + (N % 10 > 0), m)))
    t_min, t_max = rng.uniform(0, 2, m), rng.uniform(10, 20, m)
    t = al.least_squares_batch(G, tau, t_min, t_max)
    for k in range(N):
        out = al.allocate(G[k], tau[k], t_min, t_max, "least_squares")
        if out.status is al.AllocationStatus.NO_SOLUTION:
            assert np.all(np.isnan(t[k]))
        else:
            np.testing.assert_allclose(t[k], out.t, atol=1e-10)
            _, _, t_d = al.scaling(t_min, t_max)            # oracle: min ||t - t_d|| s.t. G t = tau
            t_ls = t_d + np.linalg.lstsq(G[k], tau[k] - G[k] @ t_d, rcond=None)[0]
            np.testing.assert_allclose(t[k], t_ls, atol=1e-9)
    assert np.isnan(t[5]).all() and not np.isnan(t[0]).any()


def degenerate_case(rng, kind):
    """Independent cases for the compiled dual simplex, including degenerate LPs."""
    n = int(rng.integers(1, 8))
    m = n + int(rng.integers(2, 9))
    t_min = rng.uniform(0, 5, m) * (rng.random() < 0.7)
    t_max = t_min + rng.uniform(1, 20, m)
    G = rng.normal(size=(n, m))
    tau = rng.normal(size=n) * rng.uniform(0.1, 15)
    if kind == "repeated":              # repeated columns (same tendon twice), equal bounds too
        j = rng.integers(1, m, size=int(rng.integers(1, m // 2 + 1)))
        G[:, j] = G[:, [0]]
        t_min[j], t_max[j] = t_min[0], t_max[0]
    elif kind == "integer":             # small integers, uniform bounds: many exact ties
        G = rng.integers(-2, 3, size=(n, m)).astype(float)
        G[:, 0] += (~G.any(axis=1)).astype(float)           # no zero row
        t_min, t_max = np.zeros(m), np.full(m, 10.0)
        tau = rng.integers(-3, 4, size=n).astype(float)
    elif kind == "centred":             # tau = G t_d: optimum S = 0, every row active
        tau = G @ ((t_min + t_max) / 2)
    elif kind == "plant2":
        n, m = 21, 40
        G = rng.normal(size=(n, m))
        t_min, t_max = np.full(m, 5.0), np.full(m, 95.0)
        tau = rng.normal(size=n) * 4
    return G, tau, t_min, t_max


def test_fast_path_agrees_with_lp_independent():
    """1200 unrelated cases, one allocator per case (no warm start): the compiled dual simplex
    alone must reproduce the LP, degenerate cases included; fallbacks to HiGHS stay rare."""
    rng = np.random.default_rng(8)
    kinds = ("generic", "repeated", "integer", "centred", "plant2")
    total = {"fast": 0, "fallback": 0, "reuse": 0, "highs": 0, "svd": 0}
    statuses = set()
    for i in range(1200):
        G, tau, t_min, t_max = degenerate_case(rng, kinds[i % len(kinds)])
        alloc = al.MinMaxAllocator(t_min, t_max)
        statuses.add(check_against_lp(alloc, G, tau, t_min, t_max).status)
        for key in total:
            total[key] += alloc.stats[key]
    assert {al.AllocationStatus.ADMISSIBLE, al.AllocationStatus.SATURATED} <= statuses
    assert total["svd"] < 60                             # integer G is sometimes rank-deficient
    assert total["fast"] >= 1200 - 12 and total["fallback"] == total["highs"] <= 12
    assert total["reuse"] == 0


def test_fast_path_reused_allocator_and_rank_deficient():
    """One allocator over unrelated cases (warm basis usually not dual feasible) and repeated
    rows of G: rank and existence are decided by the SVD, the LP still by the dual simplex."""
    rng = np.random.default_rng(9)
    n, m = 5, 11
    t_min = rng.uniform(0, 5, m)
    t_max = t_min + rng.uniform(1, 20, m)
    alloc = al.MinMaxAllocator(t_min, t_max)
    statuses = set()
    for i in range(300):
        G = rng.normal(size=(n, m))
        tau = rng.normal(size=n) * rng.uniform(0.1, 15)
        if i % 3 == 0:
            G[-1] = G[0]
            if i % 2 == 0:
                tau = G @ rng.uniform(t_min, t_max)
        statuses.add(check_against_lp(alloc, G, tau, t_min, t_max).status)
    assert statuses == set(al.AllocationStatus)
    st = alloc.stats
    assert st["svd"] == 100 and st["fast"] + st["reuse"] + st["fallback"] == 200
    assert st["fallback"] <= 3 and st["highs"] == st["fallback"]


def test_cheb_kernel_certificate():
    """_cheb on a hand-made Chebyshev problem: min_x max(|x|, |x - 2|, |x + 1|) = 1.5 at x = 0.5."""
    Z = np.array([[1.0], [1.0], [1.0]])
    up = np.array([0.0, -2.0, 1.0])
    code, u, bk, bs, piv, warm = _simplex._cheb(Z, up, np.empty(0, dtype=np.int64), np.empty(0), 100)
    assert code == _simplex._FAST_OK and not warm
    np.testing.assert_allclose(u, [0.5, -1.5, 1.5], atol=1e-15)
    assert sorted(zip(bk.tolist(), bs.tolist())) == [(1, -1.0), (2, 1.0)]
    code, u2, *_, piv2, warm2 = _simplex._cheb(Z, up, bk, bs, 100)      # the optimal basis, reused
    assert code == _simplex._FAST_OK and warm2 and piv2 == 0
    np.testing.assert_allclose(u2, u, atol=1e-15)
