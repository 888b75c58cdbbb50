"""The integrator's phase-plane curves: b(s) of the ODE b' = 2 g or 2 f with its dense output
(scipy's DOP853, evaluated stacked: one vectorized pass over the steps), an optional straight
lead-in out of a singular point, switch-point candidates, the lower envelope of the curves."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Candidate:
    s: float
    b: float
    kind: str  # "tangent", "discontinuity", "singular"
    a: float | None = None  # leaving slope (singular points)


@dataclass
class Curve:
    """b(s) on [lo, hi]: a solve_ivp dense output, optionally preceded by a straight lead-in."""

    kind: str  # "acc", "dec", "slide"
    lo: float
    hi: float
    fn: object
    origin: str = ""
    stop: str = ""  # why the integration ended
    stop_s: float = float("nan")
    nodes: np.ndarray = field(default_factory=lambda: np.zeros(0))  # the ODE's steps
    sol: object = None
    lead: tuple | None = None
    b0: float = 0.0
    kinks: np.ndarray = field(default_factory=lambda: np.zeros(0))  # where the row bounding a changes

    def at(self, x: float) -> float:
        """b at one s (inf outside the curve): the ODE's own dense output, no array overhead."""
        if x < self.lo or x > self.hi:
            return np.inf
        if self.lead is not None:
            sa, sb, bs, a = self.lead
            if min(sa, sb) <= x <= max(sa, sb):
                return bs + 2 * a * (x - sa)
        if self.sol is None:
            return self.b0
        sol = self.sol
        return float(sol._call_single(min(max(x, sol.t_min), sol.t_max))[0])

    def __call__(self, s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        out = np.full(s.shape, np.inf)
        m = (s >= self.lo) & (s <= self.hi)
        if np.any(m):
            out[m] = self.fn(s[m])
        return out


class _Stacked:
    """An OdeSolution of DOP853 (one state) evaluated in one vectorized pass: the steps'
    interpolants stacked (scipy's Dop853DenseOutput, same segment choice and recurrence)
    instead of a Python loop over the steps a batch of points touches."""

    def __init__(self, sol):
        ip = sol.interpolants
        self.sol, self.n = sol, len(ip)
        self.ts_sorted, self.ascending, self.side = sol.ts_sorted, sol.ascending, sol.side
        self.t_old = np.array([d.t_old for d in ip])
        self.h = np.array([d.h for d in ip])
        self.y_old = np.array([d.y_old[0] for d in ip])
        self.F = np.stack([np.asarray(d.F)[:, 0] for d in ip])  # (steps, 7)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        seg = np.clip(np.searchsorted(self.ts_sorted, t, side=self.side) - 1, 0, self.n - 1)
        if not self.ascending:
            seg = self.n - 1 - seg
        x = (t - self.t_old[seg]) / self.h[seg]
        y = np.zeros(t.shape)
        F = self.F[seg]
        for i in range(F.shape[1]):
            y += F[:, F.shape[1] - 1 - i]
            y *= x if i % 2 == 0 else 1 - x
        return y + self.y_old[seg]


def _dense(sol, s0: float, b0: float, lead: tuple | None):
    """Vectorized b(s) from an OdeSolution, with an optional straight lead-in (s_a, s_b, a)."""
    try:
        fast = _Stacked(sol) if sol is not None and sol.n_segments > 0 else None
    except (AttributeError, IndexError, ValueError):  # not DOP853's dense output: scipy's own call
        fast = None

    def fn(s):
        s = np.asarray(s, dtype=float)
        if sol is None:
            out = np.full(s.shape, b0)
        else:
            x = np.clip(s, min(sol.t_min, sol.t_max), max(sol.t_min, sol.t_max))
            out = fast(x.reshape(-1)) if fast is not None else np.asarray(sol(x)).reshape(-1)
            out = out if out.shape == s.shape else np.full(s.shape, b0)
        if lead is not None:
            sa, sb, bs, a = lead
            m = (s >= min(sa, sb)) & (s <= max(sa, sb))
            out[m] = bs + 2 * a * (s[m] - sa)
        return out

    return fn


class _Envelope:
    """Lower envelope of the curves so far, evaluated exactly (every curve's dense output)."""

    def __init__(self):
        self.curves: list[Curve] = []

    def add(self, curve: Curve) -> None:
        self.curves.append(curve)

    def at(self, s: float) -> float:
        return min((cv.at(s) for cv in self.curves), default=np.inf)
