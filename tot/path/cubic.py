"""Cubic interpolating spline in numpy: scipy.interpolate.CubicSpline's construction and PPoly
evaluation, without importing scipy.interpolate (about half a second of start-up: it pulls in
scipy.special, scipy.optimize and scipy.linalg).

The same arithmetic as scipy (1.17): knot derivatives from the same tridiagonal system, solved
by the algorithm of LAPACK's dgtsv (Gaussian elimination with partial pivoting, what
``solve_banded((1, 1), ...)`` calls), coefficients c[k, i] of (x - x_i)^(3-k) by the same
formulas, evaluation as scipy's ``evaluate_poly1`` (ascending powers, intervals
x_i <= x < x_i+1, the last one closed, extrapolation from the end intervals).
tests/test_cubic.py compares it with scipy's CubicSpline.
"""
from __future__ import annotations

import numpy as np

from numba import njit


def _gtsv(dl: np.ndarray, d: np.ndarray, du: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve the tridiagonal system (sub-diagonal dl, diagonal d, super-diagonal du) for the
    columns of b (n, k): LAPACK dgtsv's elimination with partial pivoting and back substitution
    (pivots depend on the matrix only, so all columns are eliminated together)."""
    n = len(d)
    dl, d, du = (np.array(v, dtype=float) for v in (dl, d, du))
    b = np.array(b, dtype=float)
    for i in range(n - 1):
        if abs(d[i]) >= abs(dl[i]):  # no row interchange
            if d[i] == 0.0:
                raise np.linalg.LinAlgError("singular tridiagonal system")
            fact = dl[i] / d[i]
            d[i + 1] = d[i + 1] - fact * du[i]
            b[i + 1] = b[i + 1] - fact * b[i]
            dl[i] = 0.0
        else:  # interchange rows i and i + 1
            fact = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - fact * temp
            if i < n - 2:
                dl[i] = du[i + 1]
                du[i + 1] = -fact * dl[i]
            du[i] = temp
            temp = b[i].copy()
            b[i] = b[i + 1]
            b[i + 1] = temp - fact * b[i + 1]
    if d[n - 1] == 0.0:
        raise np.linalg.LinAlgError("singular tridiagonal system")
    b[n - 1] = b[n - 1] / d[n - 1]
    if n > 1:
        b[n - 2] = (b[n - 2] - du[n - 2] * b[n - 1]) / d[n - 2]
    for i in range(n - 3, -1, -1):
        b[i] = (b[i] - du[i] * b[i + 1] - dl[i] * b[i + 2]) / d[i]
    return b


class CubicSpline:
    """``CubicSpline(x, y, bc_type)`` along axis 0 of y (n, ...) with bc_type 'not-a-knot',
    'clamped' or 'natural' (scipy's meaning); ``spline(xs, nu)`` is the nu-th derivative at xs."""

    def __init__(self, x, y, bc_type: str = "not-a-knot"):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if x.ndim != 1:
            raise ValueError("`x` must be 1-dimensional.")
        if x.shape[0] < 2:
            raise ValueError("`x` must contain at least 2 elements.")
        if x.shape[0] != y.shape[0]:
            raise ValueError("The length of `y` along `axis`=0 doesn't match the length of `x`")
        if not np.all(np.isfinite(x)):
            raise ValueError("`x` must contain only finite values.")
        if not np.all(np.isfinite(y)):
            raise ValueError("`y` must contain only finite values.")
        dx = np.diff(x)
        if np.any(dx <= 0):
            raise ValueError("`x` must be strictly increasing sequence.")
        if bc_type not in ("not-a-knot", "clamped", "natural"):
            raise ValueError(f"bc_type={bc_type} is not allowed.")
        tail = y.shape[1:]
        n = len(x)
        bc = [bc_type, bc_type]
        if bc_type == "clamped":
            bc = [(1, np.zeros(tail)), (1, np.zeros(tail))]
        elif bc_type == "natural":
            bc = [(2, np.zeros(tail)), (2, np.zeros(tail))]
        dxr = dx.reshape([dx.shape[0]] + [1] * (y.ndim - 1))
        slope = np.diff(y, axis=0) / dxr
        if y.size == 0:
            s = np.zeros_like(y)
        else:
            if n == 2:
                if bc[0] == "not-a-knot":
                    bc[0] = (1, slope[0])
                if bc[1] == "not-a-knot":
                    bc[1] = (1, slope[0])
            if n == 3 and bc[0] == "not-a-knot" and bc[1] == "not-a-knot":  # the parabola
                A = np.zeros((3, 3))
                b = np.empty((3,) + tail)
                A[0, 0] = 1
                A[0, 1] = 1
                A[1, 0] = dx[1]
                A[1, 1] = 2 * (dx[0] + dx[1])
                A[1, 2] = dx[0]
                A[2, 1] = 1
                A[2, 2] = 1
                b[0] = 2 * slope[0]
                b[1] = 3 * (dxr[0] * slope[1] + dxr[1] * slope[0])
                b[2] = 2 * slope[1]
                s = np.linalg.solve(A, b.reshape(3, -1)).reshape(b.shape)
            else:
                d = np.zeros(n)
                du = np.zeros(n - 1)
                dl = np.zeros(n - 1)
                b = np.empty((n,) + tail)
                d[1:-1] = 2 * (dx[:-1] + dx[1:])
                du[1:] = dx[:-1]
                dl[:-1] = dx[1:]
                b[1:-1] = 3 * (dxr[1:] * slope[:-1] + dxr[:-1] * slope[1:])
                start, end = bc
                if start == "not-a-knot":
                    d[0] = dx[1]
                    du[0] = x[2] - x[0]
                    dd = x[2] - x[0]
                    b[0] = ((dxr[0] + 2 * dd) * dxr[1] * slope[0] + dxr[0] ** 2 * slope[1]) / dd
                elif start[0] == 1:
                    d[0] = 1
                    du[0] = 0
                    b[0] = start[1]
                else:
                    d[0] = 2 * dx[0]
                    du[0] = dx[0]
                    b[0] = -0.5 * start[1] * dx[0] ** 2 + 3 * (y[1] - y[0])
                if end == "not-a-knot":
                    d[-1] = dx[-2]
                    dl[-1] = x[-1] - x[-3]
                    dd = x[-1] - x[-3]
                    b[-1] = (dxr[-1] ** 2 * slope[-2] + (2 * dd + dxr[-1]) * dxr[-2] * slope[-1]) / dd
                elif end[0] == 1:
                    d[-1] = 1
                    dl[-1] = 0
                    b[-1] = end[1]
                else:
                    d[-1] = 2 * dx[-1]
                    dl[-1] = dx[-1]
                    b[-1] = 0.5 * end[1] * dx[-1] ** 2 + 3 * (y[-1] - y[-2])
                s = _gtsv(dl, d, du, b.reshape(n, -1)).reshape(b.shape)
        # CubicHermiteSpline's coefficients
        t = (s[:-1] + s[1:] - 2 * slope) / dxr
        self.c = np.stack((t / dxr, (slope - s[:-1]) / dxr - t, s[:-1], y[:-1]))
        self.x = np.ascontiguousarray(x)
        self._tail = tail
        self._last = None  # (xs, [orders 0, 1, 2]) of the last evaluation
        # per power of (xs - x_i), highest first as in c: (4, interval, cols), for the kernel
        self._cp = np.ascontiguousarray(self.c.reshape(4, len(x) - 1, -1))

    def __call__(self, xs, nu: int = 0) -> np.ndarray:
        """The nu-th derivative at xs (1-D), shape (len(xs),) + y.shape[1:] (scipy's
        evaluate_poly1: ascending powers of xs - x_i; NaN where xs is NaN).

        Orders 0, 1 and 2 are evaluated together and kept for the last xs: callers ask for
        path(s, 0), path(s, 1), path(s, 2) in a row (one interval search, one gather)."""
        xs = np.asarray(xs, dtype=float)
        shape = xs.shape
        xs = xs.ravel()
        if nu > 2:
            return self._orders(xs, (nu,))[0].reshape(shape + self._tail)
        last = self._last
        if last is not None and last[0].shape == xs.shape and np.array_equal(last[0], xs):
            return last[1][nu].copy().reshape(shape + self._tail)
        out = self._orders(xs, (0, 1, 2))
        self._last = (xs.copy(), out)
        return out[nu].copy().reshape(shape + self._tail)

    def _orders(self, xs: np.ndarray, orders) -> list[np.ndarray]:
        x = self.x
        i = np.searchsorted(x, xs, side="right") - 1
        np.clip(i, 0, len(x) - 2, out=i)
        top = max(orders)
        out = np.empty((min(top, 3) + 1, len(xs), self._cp.shape[2]))
        _evaluate(xs, i, x, self._cp, out)  # orders 0 .. min(top, 3)
        outs = []
        for nu in orders:
            if nu <= 3:
                outs.append(out[nu])
            else:  # a cubic: zero (NaN where xs is NaN)
                outs.append(np.where(np.isnan(xs)[:, None], np.nan, np.zeros_like(out[0])))
        return outs


@njit(cache=True)
def _evaluate(xs, i, x, cp, out):
    """Orders 0 .. len(out) - 1 of the cubic at xs (interval i, coefficients cp (4, intervals,
    cols), highest power first) into out (orders, len(xs), cols): scipy's evaluate_poly1 term by
    term, ascending powers of loc = xs - x_i, each term (c * loc^p) * p!/(p-nu)!, summed from
    0.0 (its -0.0 -> 0.0); NaN where xs is NaN."""
    R = out.shape[0]
    for k in range(xs.shape[0]):
        s = xs[k]
        if np.isnan(s):
            out[:, k, :] = np.nan
            continue
        j = i[k]
        loc = s - x[j]
        p2 = loc * loc
        p3 = p2 * loc
        for col in range(cp.shape[2]):
            c0, c1, c2, c3 = cp[0, j, col], cp[1, j, col], cp[2, j, col], cp[3, j, col]
            out[0, k, col] = ((0.0 + c3) + c2 * loc) + c1 * p2 + c0 * p3
            if R > 1:
                out[1, k, col] = ((0.0 + c2) + (c1 * loc) * 2.0) + (c0 * p2) * 3.0
            if R > 2:
                out[2, k, col] = (0.0 + c1 * 2.0) + (c0 * loc) * 6.0
            if R > 3:
                out[3, k, col] = 0.0 + c0 * 6.0
