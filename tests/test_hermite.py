"""The profile representation (tot.hermite, Profile(s, b, a, a_end)): Hermite segments, their
exact time against scipy's adaptive quadrature, the inverse t -> s, and the constant-a case
unchanged."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import Polynomial
from scipy.integrate import quad

from tot.constraints.discretization import segment_times as chord_times
from tot.hermite import integral, invert, quadratic_integral, segment_times
from tot.result import Profile

QUAD = dict(epsabs=0.0, epsrel=2e-14, limit=500)


def _cubic(b0, b1, m0, m1) -> Polynomial:
    """The cubic with p(0) = b0, p(1) = b1, p'(0) = m0, p'(1) = m1 (a 4x4 solve, not tot's basis)."""
    M = np.array([[1, 0, 0, 0], [1, 1, 1, 1], [0, 1, 0, 0], [0, 1, 2, 3]], dtype=float)
    return Polynomial(np.linalg.solve(M, [b0, b1, m0, m1]))


def _reference(b0, b1, m0, m1) -> float:
    """int_0^1 du / sqrt(p(u)) by scipy.integrate.quad, split at 1/2, each half in v with
    u = v^2 (resp. 1 - u = v^2, on the mirrored polynomial) so rest ends are smooth."""
    p = _cubic(b0, b1, m0, m1)
    q = p(Polynomial([1.0, -1.0]))  # q(r) = p(1 - r)
    h = np.sqrt(0.5)
    left = quad(lambda v: 2 * v / np.sqrt(p(v * v)) if v > 0 else 2 / np.sqrt(m0), 0.0, h, **QUAD)[0]
    right = quad(lambda v: 2 * v / np.sqrt(q(v * v)) if v > 0 else 2 / np.sqrt(-m1), 0.0, h, **QUAD)[0]
    return left + right


def _random_segments(rng, n):
    out = []
    while len(out) < n:
        b0 = rng.uniform(0.05, 2) * rng.choice([1, 1, 0, 1e-5, 1e-10])
        b1 = rng.uniform(0.05, 2) * rng.choice([1, 1, 0, 1e-5])
        m0, m1 = rng.uniform(-1.5, 1.5, 2)
        m0 = abs(m0) + 0.01 if b0 == 0 else m0
        m1 = -abs(m1) - 0.01 if b1 == 0 else m1
        u = np.linspace(0, 1, 4001)[1:-1]
        p = _cubic(b0, b1, m0, m1)(u)
        lin = b0 * (1 - u) + b1 * u + 1e-3 * np.minimum(u, 1 - u)  # positive inside, with margin
        if np.all(p > 0.2 * lin):
            out.append((b0, b1, m0, m1))
    return np.array(out)


def test_hermite_time_matches_quad(rng):
    seg = _random_segments(rng, 200)
    assert np.sum(seg[:, 0] == 0) > 10 and np.sum(seg[:, 1] == 0) > 10  # rest ends covered
    got = integral(seg[:, 0], seg[:, 1], seg[:, 2], seg[:, 3], 0.0, 1.0)
    ref = np.array([_reference(*row) for row in seg])
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0)


def _random_quadratics(rng, n):
    """Consistent quadratic segments b = b0 + m0 u + c2 u^2 (b1 = b0 + (m0 + m1) / 2): rising,
    falling (the mirrored case), a minimum or a maximum inside, rest at either end, c2 from
    1e-12 to O(1) and exactly 0, all positive inside."""
    out = []
    while len(out) < n:
        kind = len(out) % 6
        b0 = rng.uniform(0.05, 2)
        m0 = rng.normal() * rng.choice([1e-6, 1e-2, 1.0, 3.0])
        c2 = rng.normal() * rng.choice([1e-12, 1e-6, 1e-2, 1.0, 3.0])
        if kind == 1:  # rest at the start
            b0, m0 = 0.0, abs(m0) + 1e-3
        if kind == 5:
            c2 = 0.0
        m1 = m0 + 2 * c2
        b1 = b0 + 0.5 * (m0 + m1)
        if kind == 2:  # rest at the end: b1 = 0, decreasing into it
            m1 = -abs(m1) - 1e-3
            m0 = -2 * b0 - m1
            b1 = 0.0
        u = np.linspace(0, 1, 4001)[1:-1]
        p = b0 + m0 * u + 0.5 * (m1 - m0) * u * u
        if b1 >= 0 and np.all(p > 1e-3 * np.minimum(u, 1 - u)):
            out.append((b0, b1, m0, m1))
    return np.array(out)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")  # quad's own error estimate near 1e-14
def test_quadratic_time_closed_form(rng):
    seg = _random_quadratics(rng, 240)
    got, ok = quadratic_integral(*seg.T)
    assert np.all(ok)
    ref = np.array([_reference(*row) for row in seg])
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0)
    np.testing.assert_allclose(got, integral(*seg.T, 0.0, 1.0), rtol=1e-12, atol=0)
    # c2 = 0: the chord's closed form
    flat = seg[:, 3] == seg[:, 2]
    assert np.any(flat)
    np.testing.assert_array_equal(got[flat], 2 / (np.sqrt(seg[flat, 0]) + np.sqrt(seg[flat, 1])))


def test_cubic_segments_use_the_quadrature(rng):
    seg = _random_segments(rng, 60)
    _, ok = quadratic_integral(*seg.T)
    cubic = np.abs(seg[:, 2] + seg[:, 3] + 2 * (seg[:, 0] - seg[:, 1])) > 1e-6
    assert np.any(cubic) and not np.any(ok[cubic])
    dt = [segment_times([0.0, 1.0], [b0, b1], [m0 / 2], [m1 / 2])[0] for b0, b1, m0, m1 in seg]
    np.testing.assert_allclose(dt, integral(*seg.T, 0.0, 1.0), rtol=1e-12, atol=0)


def test_hermite_time_is_inverted(rng):
    seg = _random_segments(rng, 100)
    T = integral(*seg.T, 0.0, 1.0)
    frac = rng.random(len(seg))
    u = invert(*seg.T, 1.0, frac * T, T)
    assert np.all((u >= 0) & (u <= 1))
    np.testing.assert_allclose(integral(*seg.T, 0.0, u), frac * T, rtol=1e-12, atol=1e-15 * T.max())
    # the ends exactly
    assert np.all(invert(*seg.T, 1.0, 0 * T, T) == 0) and np.all(invert(*seg.T, 1.0, T, T) == 1)


def test_profile_at_and_duration():
    rng = np.random.default_rng(3)
    s = np.sort(np.concatenate([[0.0, 1.0], rng.random(30)]))
    # an exact quadratic b (a linear in s): its Hermite pieces reproduce it, and its time is
    # a closed form: b = c0 + 2 g s with a linear ... here b = 1 + s + 2 s^2 (a = 1/2 + 2 s)
    b = 1 + s + 2 * s ** 2
    a = 0.5 + 2 * s
    prof = Profile(s, b, a=a[:-1], a_end=a[1:])
    ss, aa, bb = prof.at([0.0, 0.3, 0.5, 1.0])
    np.testing.assert_allclose(bb, 1 + ss + 2 * ss ** 2, rtol=1e-14)
    np.testing.assert_allclose(aa, 0.5 + 2 * ss, rtol=1e-12)  # b differences cancel
    assert np.array_equal(aa[:, 0], a[:-1]) and np.array_equal(aa[:, -1], a[1:])
    # T = int_0^1 ds / sqrt(2 s^2 + s + 1) = [ln(2 sqrt2 sqrt(b) + 4 s + 1)] / sqrt2
    F = lambda x: np.log(2 * np.sqrt(2) * np.sqrt(2 * x * x + x + 1) + 4 * x + 1) / np.sqrt(2)  # noqa: E731
    assert abs(prof.duration / (F(1.0) - F(0.0)) - 1) < 1e-13
    t = prof.times()
    np.testing.assert_allclose(t, F(s) - F(0.0), rtol=1e-13, atol=1e-15)


def test_constant_a_profile_unchanged():
    """a_end omitted (every grid solver): linear b, the closed-form times, bit for bit."""
    rng = np.random.default_rng(4)
    s = np.linspace(0, 1, 51)
    b = np.concatenate([[0.0], rng.random(49) + 0.1, [0.0]])
    prof = Profile(s, b)
    assert np.array_equal(prof.segment_times(), chord_times(s, b))
    assert prof.duration == float(np.sum(chord_times(s, b)))
    ss, aa, bb = prof.at(np.array([0.25]))
    assert np.array_equal(bb[:, 0], b[:-1] + 0.25 * np.diff(b)) and np.array_equal(aa[:, 0], prof.a)
    # a given a that differs from the chord (toppra) stays the segment's constant a
    a = prof.a * (1 + 1e-7)
    p2 = Profile(s, b, a=a)
    assert not np.any(p2.curved) and np.array_equal(p2.at(0.5)[1], a)
    with pytest.raises(ValueError):
        Profile(s, b, a=a, a_end=a[:-1])
