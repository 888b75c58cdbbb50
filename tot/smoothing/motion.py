"""A smooth result's own representation as a function of time (what ``Result.trajectory()``
and every export of a smooth result evaluate; stored as ``Result.extra["motion"]``).

* time grid (tot.smoothing.timegrid): the first-order hold on the jerk is exact,
  s(t) is a quartic on every interval (``hold``), z(t) a quadratic;
* spline (tot.smoothing.spline): b(s) = w(s) beta(sigma(s)) (tot.smoothing.profile), with
  t(s) = t_k + int_s_k^s ds / sqrt(b) (Gauss per cell, the quadrature that gives the node
  times); s(t) is the root of t(s) = t: a quintic Hermite guess in t through (s, sdot, a) at the
  nodes (exact for s ~ j0 t^3 / 6 at a rest end), then Newton steps in t on the exact time
  (s += sdot dt + a dt^2 / 2 + j dt^3 / 6 for the time error dt: s(t) is smooth in t, not t(s)
  in s at a rest end).

Either way sdot, a = sddot and j = sdddot at s(t) are the representation's own, the tensions
are eq. 9's t = Ta a + Tb b + Tg + P z and their rates tdot = theta j + lambda
(tot.smoothing.common.evaluate): what the certificate checked, so |tdot| <= R and the static
end tensions hold at every t, not only at the samples.
"""
from __future__ import annotations

import numpy as np

from .common import Setup, SmoothState, evaluate

NEWTON = 4  # steps on t(s) = t from the quintic guess
END_GAP = 1e-10  # 1 - s below which s(t) is not resolved in double precision (SplineMotion.evaluate)


def hold(h, s, v, a, j0, j1, tau):
    """s, sdot, a, j at time tau into an interval (first-order hold on j); works on arrays."""
    dj = (j1 - j0) / h
    return (s + v * tau + a * tau ** 2 / 2 + j0 * tau ** 3 / 6 + dj * tau ** 4 / 24,
            v + a * tau + j0 * tau ** 2 / 2 + dj * tau ** 3 / 6,
            a + j0 * tau + dj * tau ** 2 / 2,
            j0 + dj * tau)


class Motion:
    """``motion.state(t)``: a SmoothState (s, sdot, a, j, z, zdot) at times t in [0, T];
    ``motion.evaluate(t)``: that state with the tensions, rates, tau and q of eq. 9."""

    setup: Setup
    duration: float

    def state(self, t) -> SmoothState:  # pragma: no cover - interface
        raise NotImplementedError

    def evaluate(self, t) -> tuple[SmoothState, dict]:
        tr = self.state(t)
        return tr, evaluate(self.setup, tr)


class TimeGridMotion(Motion):
    """The time grid's nodes (T, s, v, a, j, z, zd) with the exact first-order hold between."""

    def __init__(self, setup: Setup, T, s, v, a, j, z=None, zd=None):
        self.setup, self.duration = setup, float(T)
        self.nodes = tuple(np.asarray(x, float) if x is not None else None for x in (s, v, a, j, z, zd))

    def state(self, t) -> SmoothState:
        s, v, a, j, z, zd = self.nodes
        N = len(s) - 1
        h = self.duration / N
        t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, self.duration)
        k = np.clip((t // h).astype(int), 0, N - 1)
        tau = t - k * h
        S, V, A, J = hold(h, s[k], v[k], a[k], j[k], j[k + 1], tau)
        m = self.setup.m
        if z is not None:
            dzd = (zd[k + 1] - zd[k]) / h
            Z = z[k] + zd[k] * tau[:, None] + dzd * tau[:, None] ** 2 / 2
            ZD = zd[k] + dzd * tau[:, None]
        else:
            Z, ZD = np.broadcast_to(self.setup.t_d, (len(t), m)).copy(), np.zeros((len(t), m))
        return SmoothState(t, np.clip(S, 0.0, 1.0), np.maximum(V, 0.0), A, J, Z, ZD)


from ..control.reference import _H as _H5  # quintic Hermite basis in powers of u (p0, v0 h, a0 h^2, p1, v1 h, a1 h^2)


class SplineMotion(Motion):
    """The spline profile with its output nodes (s_k, t_k, sdot_k, a_k)."""

    def __init__(self, setup: Setup, profile, nodes: SmoothState):
        self.setup, self.profile = setup, profile
        self.s_n, self.t_n = np.asarray(nodes.s, float), np.asarray(nodes.time, float)
        self.v_n, self.a_n = np.asarray(nodes.sdot, float), np.asarray(nodes.a, float)
        self.duration = float(self.t_n[-1])

    def s_of_t(self, t) -> np.ndarray:
        t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, self.duration)
        k = np.clip(np.searchsorted(self.t_n, t, side="right") - 1, 0, len(self.t_n) - 2)
        h = self.t_n[k + 1] - self.t_n[k]
        u = (t - self.t_n[k]) / h
        B = np.stack([self.s_n[k], self.v_n[k] * h, self.a_n[k] * h ** 2,
                      self.s_n[k + 1], self.v_n[k + 1] * h, self.a_n[k + 1] * h ** 2], axis=1)
        s = np.einsum("kj,ij,ki->k", u[:, None] ** np.arange(6)[None, :], _H5, B)
        lo, hi = self.s_n[k], self.s_n[k + 1]
        mid = (u > 0) & (u < 1)
        lo_in, hi_in = lo + 1e-15 * (hi - lo), hi - 1e-15 * (hi - lo)  # a guess past the cell's end moves inside
        s = np.clip(s, lo_in, hi_in)
        for _ in range(NEWTON):
            dt = (t[mid] - self.t_n[k[mid]]) - self.profile.times_from(lo[mid], s[mid])
            d = self.profile.state(s[mid], self.setup)  # s(t) is smooth in t (not in s at a rest end): Taylor in t
            s[mid] = np.clip(s[mid] + dt * (d.sdot + dt * (d.a / 2 + dt * d.j / 6)), lo_in[mid], hi_in[mid])
        s[u <= 0], s[u >= 1] = lo[u <= 0], hi[u >= 1]
        return s

    def state(self, t) -> SmoothState:
        t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, self.duration)
        tr = self.profile.state(self.s_of_t(t), self.setup)
        tr.time = t
        return tr

    def evaluate(self, t) -> tuple[SmoothState, dict]:
        """As ``Motion.evaluate``; near a rest end at s = 1, where 1 - s < END_GAP and double
        precision no longer resolves s(t) (1 - s ~ j (T - t)^3 / 6), the tensions are the cubic
        Hermite in t between their values and rates at 1 - s = END_GAP and at s = 1 (static,
        tdot = theta j): exact to O((T - t)^4) there, and C1."""
        tr, ev = super().evaluate(t)
        if self.profile.p1 == 0 or not self.setup.m:
            return tr, ev
        T = self.duration
        j_end = float(self.profile.state(np.array([1.0]), self.setup).j[0])
        if j_end <= 0:
            return tr, ev
        tb = T - (6 * END_GAP / j_end) ** (1 / 3) if self.profile.p1 > 1 else T - END_GAP / max(self.v_n[-2], 1e-300)
        win = tr.time > tb
        if tb <= 0 or not np.any(win):
            return tr, ev
        _, eb = super().evaluate(np.array([tb, T]))
        h = T - tb
        u = ((tr.time[win] - tb) / h)[:, None]
        h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
        p0, m0, p1, m1 = eb["t"][0], eb["t_rate"][0], self.setup.t_end if self.setup.fixed_end else eb["t"][1], eb["t_rate"][1]
        ev["t"][win] = h00 * p0 + h10 * h * m0 + h01 * p1 + h11 * h * m1
        ev["t_rate"][win] = ((6 * u**2 - 6 * u) * p0 + (3 * u**2 - 4 * u + 1) * h * m0 + (-6 * u**2 + 6 * u) * p1
                             + (3 * u**2 - 2 * u) * h * m1) / h
        return tr, ev
