"""A reference trajectory q_d(t) from any Result's samples (time, q, qdot, qddot, tensions).

Between two samples q_d is the quintic Hermite polynomial through q, qdot and qddot at both
ends, so q_d, qdot_d = dq_d/dt and qddot_d = d^2 q_d/dt^2 are exactly consistent (the closed
loop can reproduce the reference) and equal the samples at the sample times.

qddot may jump at a sample (bang-bang: the path acceleration a = sddot is constant per
segment and switches at the nodes). A Result's qddot at node k belongs to the segment that
starts there (a_k); when the Result also carries s, sdot and sddot (one per segment), the
left limit at node k+1 is recovered from the samples as
    qddot(t_k+1^-) = qddot_k+1 + q'(s_k+1) (a_end_k - a_k+1),   q'(s_k+1) = qdot_k+1 / sdot_k+1,
(a_end = sddot_end, a at the segment's end: = a_k for constant a per segment),
so every piece is the segment's own motion to O(h^6) and the tensions planned at the nodes are
reproduced exactly. This is done only when the samples are of that kind (b_k+1 - b_k =
ds (a_k + a_end_k), as the grid solvers return); otherwise qddot is taken as continuous. Before t = 0 and after the last sample the reference rests: q_d = q_end,
qdot_d = 0 (the reference ends at rest; if not, it coasts with the last qdot), qddot_d = 0.
The planned tensions are interpolated linearly (for plots).
"""
from __future__ import annotations

import numpy as np

from ..errors import TotError

# quintic Hermite basis in powers of u = (t - t_k)/h: rows p0, v0 h, a0 h^2, p1, v1 h, a1 h^2
_H = np.array([
    [1, 0, 0, -10, 15, -6],
    [0, 1, 0, -6, 8, -3],
    [0, 0, 0.5, -1.5, 1.5, -0.5],
    [0, 0, 0, 10, -15, 6],
    [0, 0, 0, -4, 7, -3],
    [0, 0, 0, 0.5, -1, 0.5],
], dtype=float)


def _left_limits(result, qd, qdd, keep) -> np.ndarray:
    """qddot at every node from the segment that ends there (see module doc); qdd if unknown."""
    s = np.asarray(getattr(result, "s", np.zeros(0)), dtype=float)
    sdot = np.asarray(getattr(result, "sdot", np.zeros(0)), dtype=float)
    a = np.asarray(getattr(result, "sddot", np.zeros(0)), dtype=float)
    a_end = np.asarray(getattr(result, "sddot_end", np.zeros(0)), dtype=float)
    N = len(keep)
    if s.size != N or sdot.size != N or a.size != N - 1 or not np.all(keep):
        return qdd.copy()
    if a_end.size != a.size:
        a_end = a
    # only for the grid solvers' per-segment path acceleration, from a_k at the start to a_end_k at
    # the end (constant: a_end = a): b = sdot^2 with b_k+1 - b_k = ds (a_k + a_end_k). Other Results
    # (e.g. smooth ones, sddot sampled from a spline) have a continuous qddot: their samples are
    # used as they are.
    b = sdot**2
    slope = np.diff(b) / np.diff(s)
    if np.max(np.abs(slope - (a + a_end))) > 2e-6 * max(1.0, float(np.max(np.abs(a)))):
        return qdd.copy()
    left = qdd.copy()
    inner = np.arange(1, N - 1)
    ok = sdot[inner] > 1e-9 * max(float(np.max(sdot)), 1e-300)
    k = inner[ok]
    left[k] = qdd[k] + (qd[k] / sdot[k, None]) * (a_end[k - 1] - a[k])[:, None]
    return left


class Reference:
    """Callable ``ref(t) -> (q_d, qdot_d, qddot_d)`` for a scalar t (arrays (n,))."""

    def __init__(self, result):
        for key in ("time", "q", "qdot", "qddot"):
            if np.size(getattr(result, key, np.zeros(0))) == 0:
                status = getattr(getattr(result, "status", None), "value", "?")
                raise TotError(f"reference ({getattr(result, 'solver', '?')}, status {status}): no {key} samples")
        self.solver = getattr(result, "solver", "reference")
        t = np.asarray(result.time, dtype=float)
        q, qd, qdd = (np.asarray(getattr(result, k), dtype=float) for k in ("q", "qdot", "qddot"))
        if q.ndim != 2 or not (len(t) == len(q) == len(qd) == len(qdd)):
            raise TotError("reference: time, q, qdot, qddot samples have different lengths")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))
                and np.all(np.isfinite(t))):
            raise TotError("reference: samples are not finite")
        keep = np.r_[True, np.diff(t) > 1e-12]  # drop repeated times (keep the first sample)
        left = _left_limits(result, qd, qdd, keep)
        t, q, qd, qdd, left = t[keep], q[keep], qd[keep], qdd[keep], left[keep]
        if t.size < 2:
            raise TotError("reference: need at least two samples at distinct times")
        self.time = t - t[0]
        self.t_end = float(self.time[-1])
        self.n = q.shape[1]
        self.q_samples, self.qdot_samples, self.qddot_samples = q, qd, qdd
        h = np.diff(self.time)[:, None]
        B = np.stack([q[:-1], qd[:-1] * h, qdd[:-1] * h**2, q[1:], qd[1:] * h, left[1:] * h**2], axis=1)
        c = np.einsum("ij,kin->kjn", _H, B)  # coefficients of (t - t_k)^j per interval: (K, 6, n)
        self._c = c / (h[:, None, :] ** np.arange(6)[None, :, None])
        self.tensions = np.asarray(getattr(result, "tensions", np.zeros((0, 0))), dtype=float)
        if self.tensions.size:
            self.tensions = self.tensions[keep]
        v_end = qd[-1] if np.max(np.abs(qd[-1])) > 1e-9 else np.zeros(self.n)
        self._rest = np.zeros((6, self.n))
        self._rest[0], self._rest[1] = q[-1], v_end
        self._start = np.zeros((6, self.n))
        self._start[0] = q[0]

    def piece(self, t: float, start: bool = False) -> tuple[float, np.ndarray]:
        """(t_k, c) with q_d(t') = sum_j c_j (t' - t_k)^j on the piece containing t (the piece
        starting at t if ``start``: at t = t_end that is the rest)."""
        if t < 0.0:
            return 0.0, self._start
        if t > self.t_end or (start and t >= self.t_end):
            return self.t_end, self._rest
        k = min(int(np.searchsorted(self.time, t, side="right")) - 1, len(self.time) - 2)
        return float(self.time[k]), self._c[k]

    def __call__(self, t: float):
        t_k, c = self.piece(t)
        x = t - t_k
        q = ((((c[5] * x + c[4]) * x + c[3]) * x + c[2]) * x + c[1]) * x + c[0]
        qd = (((5 * c[5] * x + 4 * c[4]) * x + 3 * c[3]) * x + 2 * c[2]) * x + c[1]
        qdd = ((20 * c[5] * x + 12 * c[4]) * x + 6 * c[3]) * x + 2 * c[2]
        return q, qd, qdd

    def planned_tensions(self, t: float) -> np.ndarray | None:
        """The reference's tension samples, linear in t (held at the ends)."""
        if not self.tensions.size:
            return None
        return np.array([np.interp(t, self.time, col) for col in self.tensions.T])

    def sample(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_d, qdot_d, qddot_d at many times, each (N, n) (vectorized ``__call__``)."""
        t = np.atleast_1d(np.asarray(times, dtype=float))
        k = np.clip(np.searchsorted(self.time, t, side="right") - 1, 0, len(self.time) - 2)
        c = self._c[k].copy()                                  # (N, 6, n)
        x = t - self.time[k]
        after, before = t > self.t_end, t < 0.0
        c[after], x[after] = self._rest, t[after] - self.t_end
        c[before], x[before] = self._start, 0.0
        P = x[:, None] ** np.arange(6)[None, :]                # (N, 6)
        j = np.arange(6)
        q = np.einsum("kj,kjn->kn", P, c)
        qd = np.einsum("kj,kjn->kn", P[:, :5] * j[1:], c[:, 1:])
        qdd = np.einsum("kj,kjn->kn", P[:, :4] * (j[2:] * j[1:5]), c[:, 2:])
        return q, qd, qdd


def slowed(result, duration: float):
    """The Result's motion uniformly slowed to ``duration`` (t -> t k, k = duration / T >= 1):
    sdot / k, sddot / k^2, qdot / k, qddot / k^2 (the same path, the same switch structure), the
    tensions left empty (a simulation plans them from the model). The equal-duration control of a
    smooth reference: a bang-bang reference of the same duration."""
    import dataclasses

    k = float(duration) / float(result.duration)
    if not k >= 1.0:
        raise TotError(f"slowed: duration {duration} is shorter than the result's {result.duration}")
    return dataclasses.replace(
        result, duration=float(duration), time=np.asarray(result.time) * k, sdot=np.asarray(result.sdot) / k,
        sddot=np.asarray(result.sddot) / k**2, sddot_end=np.asarray(result.sddot_end) / k**2,
        qdot=np.asarray(result.qdot) / k, qddot=np.asarray(result.qddot) / k**2,
        tensions=np.zeros((0, 0)), saturation=np.zeros(0), mvc=np.zeros(0), extra={})


def lag_margin(problem, T_a: float, rate) -> float:
    """The margin delta' to plan a rate-bounded (|tdot_j| <= R_j) reference with, so that the
    lag inverse u = t + T_a tdot of a tendon lag T_a fdot = u - f stays inside the problem's
    box: each half-width delta (f_y,j - t_min,j) / 2 shrunk by T_a R_j,

        delta' = min_j (delta - 2 T_a R_j / (f_y,j - t_min,j)).

    TotError if the lag inverse needs more headroom than the box has (delta' <= 0)."""
    model = problem.model
    width = np.asarray(model.t_max, float) - np.asarray(model.t_min, float)
    R = np.broadcast_to(np.asarray(rate, float), width.shape)
    delta = float(np.min(problem.margin - 2.0 * T_a * R / width))
    if not delta > 0:
        raise TotError(f"the lag inverse t + T_a tdot needs T_a R = {float(np.max(T_a * R)):.4g} N of headroom "
                       f"each side, more than the box's half-width {float(np.min(problem.margin * width / 2)):.4g} N "
                       "at the margin; lower the tension rate or plan in the spec's box (--no-lag-headroom)")
    return delta
