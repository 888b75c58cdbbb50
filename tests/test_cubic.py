"""tot.path.cubic against scipy.interpolate.CubicSpline and tot.bounded against scipy.optimize
(the oracles they replace on the start-up
path): knots, values and derivatives 0-4 inside, at the knots and outside, every boundary type."""
import numpy as np
import pytest
from scipy.interpolate import CubicSpline as Scipy

from tot.path.cubic import CubicSpline, _gtsv


@pytest.mark.parametrize("bc", ["not-a-knot", "clamped", "natural"])
@pytest.mark.parametrize("n", [2, 3, 4, 5, 9, 30])
def test_matches_scipy(bc, n):
    rng = np.random.default_rng(n)
    x = np.sort(rng.uniform(0, 1, n))
    x[0], x[-1] = 0.0, 1.0
    y = rng.normal(size=(n, 3)) * 2
    xs = np.r_[np.linspace(-0.2, 1.2, 301), x]
    bc_ = "natural" if (n == 2 and bc == "not-a-knot") else bc  # as SplinePath does
    ref, ours = Scipy(x, y, bc_type=bc_, axis=0), CubicSpline(x, y, bc_type=bc_)
    for nu in range(5):
        a, b = ref(xs, nu), ours(xs, nu)
        assert a.shape == b.shape
        np.testing.assert_allclose(b, a, rtol=1e-13, atol=1e-13 * max(1.0, np.max(np.abs(a))))
    np.testing.assert_allclose(ours.c, ref.c, rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("n", [2, 3, 5, 30])
def test_evaluation_is_scipys_bit_for_bit(n):
    """The compiled evaluation (tot.path.cubic._evaluate) against scipy's PPoly on the same
    coefficients: equal bit for bit, orders 0-5, inside, at knots, outside and at NaN."""
    from scipy.interpolate import PPoly

    rng = np.random.default_rng(10 + n)
    x = np.sort(rng.uniform(0, 1, n))
    x[0], x[-1] = 0.0, 1.0
    ours = CubicSpline(x, rng.normal(size=(n, 4)) * 3)
    pp = PPoly(ours.c, x)
    xs = np.r_[np.linspace(-0.3, 1.3, 2001), x, np.nan, rng.uniform(0, 1, 100)]
    for nu in range(6):
        np.testing.assert_array_equal(ours(xs, nu), pp(xs, nu))
    for nu in (2, 0, 1):  # the orders kept for the last xs: copies, in any order
        np.testing.assert_array_equal(ours(xs, nu), pp(xs, nu))
    ours(xs, 0)[:] = 7.0
    np.testing.assert_array_equal(ours(xs, 0), pp(xs, 0))
    np.testing.assert_array_equal(ours(xs[::3], 1), pp(xs[::3], 1))  # a strided view


def test_not_a_knot_two_points_and_1d():
    x, y = np.array([0.0, 0.4, 1.0]), np.array([1.0, -2.0, 0.5])
    np.testing.assert_allclose(CubicSpline(x, y)(np.linspace(0, 1, 11), 1), Scipy(x, y)(np.linspace(0, 1, 11), 1),
                               rtol=1e-14)
    assert np.isnan(CubicSpline(x, y)(np.array([np.nan]), 3)[0])


def test_gtsv_pivoting_against_dense_solve():
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = int(rng.integers(2, 12))
        dl, d, du = rng.normal(size=n - 1), rng.normal(size=n) * 0.1, rng.normal(size=n - 1)  # pivots swap rows
        A = np.diag(d) + np.diag(dl, -1) + np.diag(du, 1)
        b = rng.normal(size=(n, 2))
        np.testing.assert_allclose(A @ _gtsv(dl, d, du, b), b, atol=1e-9 * np.linalg.cond(A))


def test_rejects_bad_input():
    with pytest.raises(ValueError):
        CubicSpline([0.0, 0.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError):
        CubicSpline([0.0, 0.5, 1.0], [1.0, np.inf, 3.0])


@pytest.mark.parametrize("f, lo, hi", [(lambda x: (x - 0.3) ** 2, -1.0, 2.0), (lambda x: abs(np.sin(3 * x)) + 0.1, 0.2, 1.5),
                                       (lambda x: x, 0.0, 1.0), (lambda x: -x ** 4 + x, -0.5, 0.9)])
def test_minimize_bounded_is_scipys(f, lo, hi):
    """tot.bounded against scipy.optimize.minimize_scalar(method='bounded'): the same iterates."""
    from scipy.optimize import minimize_scalar

    from tot.bounded import minimize_bounded

    for xatol in (1e-5, 1e-15):
        ref = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": xatol})
        ours = minimize_bounded(f, (lo, hi), xatol=xatol)
        assert (ours.x, ours.fun, ours.nfev) == (ref.x, ref.fun, ref.nfev)
