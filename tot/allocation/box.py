"""The tension box A = {t : t_min <= t <= t_max} with robust margin delta (Definition 1, Theorem 1).

    D     = diag(d),  d = 2 / (t_max - t_min)        scaling of Theorem 1
    t_d   = (t_min + t_max) / 2                      mid-range tensions (50 % yield)
    S(t)  = ||D (t - t_d)||_inf                      percent saturation (eq. 3), as a fraction
    [lo, hi] = t_d -/+ delta (t_max - t_min) / 2     the box shrunk by the margin: S(t) <= delta
    gamma(t) = min_i min(t_i - t_min,i, t_max,i - t_i)   saturation margin (Corollary 1)
    tol_i = max(TOL_REL (hi_i - lo_i), FLOOR_ULPS eps max_j max(|lo_j|, |hi_j|))
                                                     the certificate's tolerance per tendon

Every bound, S and gamma in tot is computed from a TensionBox (``Problem.box``).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

TOL_REL = 1e-6  # certificate tolerance per tendon, relative to the width of its (shrunk) box
# absolute floor, in ulps of the tension scale (the largest |bound|): 9.1e-11 N at 100 N; it
# decides only for boxes narrower than floor / TOL_REL (9.1e-5 N at 100 N). CPU rounding of tau
# and of the allocation on profiles that lie on the box at the samples is 1-3 ulps (toppra on
# fig2_system1/2, plant1: 2.8e-14 .. 7.1e-14 N at 100 N, N = 1000); the 1-ulp rounding of
# the stored b = sdot^2, amplified by 1 / ds on Hermite segments, reaches 571 ulps at N = 1000
# (fig2_system1, integrator; 2568 at N = 4000, 7051 at N = 10000: a narrow box at very fine
# grids can fail the integrator on it, which is reported, not tolerated)
FLOOR_ULPS = 4096


def check_bounds(t_min, t_max) -> tuple[np.ndarray, np.ndarray]:
    """Validated float vectors (t_min, t_max), broadcast to one length; t_max > t_min."""
    t_min = np.atleast_1d(np.asarray(t_min, dtype=float))
    t_max = np.atleast_1d(np.asarray(t_max, dtype=float))
    t_min, t_max = np.broadcast_arrays(t_min, t_max)
    if np.any(~(t_max > t_min)):
        k = int(np.flatnonzero(~(t_max > t_min))[0])
        raise ValueError(f"tension bounds: t_max[{k}] = {t_max[k]} must exceed t_min[{k}] = {t_min[k]}")
    return t_min.astype(float), t_max.astype(float)


@dataclass(frozen=True, eq=False)
class TensionBox:
    """t_min <= t <= t_max (m,) with margin delta in (0, 1]; the admissible set is S(t) <= delta."""

    t_min: np.ndarray
    t_max: np.ndarray
    delta: float = 1.0

    def __post_init__(self):
        t_min, t_max = check_bounds(self.t_min, self.t_max)
        object.__setattr__(self, "t_min", t_min)
        object.__setattr__(self, "t_max", t_max)

    @property
    def m(self) -> int:
        return self.t_min.size

    @property
    def t_d(self) -> np.ndarray:
        return 0.5 * (self.t_min + self.t_max)

    @property
    def d(self) -> np.ndarray:
        """The diagonal of D = diag(2 / (t_max - t_min))."""
        return 2.0 / (self.t_max - self.t_min)

    @property
    def half(self) -> np.ndarray:
        """delta (t_max - t_min) / 2: half-width of the shrunk box."""
        return 0.5 * self.delta * (self.t_max - self.t_min)

    @property
    def lo(self) -> np.ndarray:
        return self.t_d - self.half

    @property
    def hi(self) -> np.ndarray:
        return self.t_d + self.half

    @property
    def scale(self) -> float:
        """The force unit of relative violations: max t_max (max f_y)."""
        return float(np.max(self.t_max)) if self.m else 1.0

    @property
    def tolerance(self) -> np.ndarray:
        """The certificate's tolerance per tendon (N): TOL_REL x the width of the shrunk box
        [lo, hi], at least the floor :attr:`floor`."""
        return np.maximum(TOL_REL * (self.hi - self.lo), self.floor)

    @property
    def floor(self) -> float:
        """The absolute floor of :attr:`tolerance` (N): FLOOR_ULPS ulps of the tension scale
        max(|lo|, |hi|) (rounding of the recomputed tensions stays far below it)."""
        if not self.m:
            return 0.0
        return float(FLOOR_ULPS * np.finfo(float).eps * max(np.max(np.abs(self.lo)), np.max(np.abs(self.hi))))

    def tighten(self, lo_by, hi_by) -> "TensionBox":
        """The box [lo + lo_by, hi - hi_by] (margin 1: those are its bounds), for the back-off
        of tot.solvers.base; ValueError if some tendon's box becomes empty."""
        return TensionBox(self.lo + np.asarray(lo_by, dtype=float), self.hi - np.asarray(hi_by, dtype=float))

    def shrink(self, margin: float) -> "TensionBox":
        """The same box with the margin multiplied by ``margin`` (Theorem 1 (ii))."""
        return replace(self, delta=self.delta * float(margin))

    def saturation(self, t) -> np.ndarray | float:
        """S = ||D (t - t_d)||_inf over the last axis of t (..., m); inf where t is not finite."""
        t = np.asarray(t, dtype=float)
        if t.shape[-1] == 0:
            return np.zeros(t.shape[:-1]) if t.ndim > 1 else 0.0
        S = np.max(np.abs(self.d * (t - self.t_d)), axis=-1)
        S = np.where(np.all(np.isfinite(t), axis=-1), S, np.inf)
        return float(S) if S.ndim == 0 else S

    def gamma(self, t) -> np.ndarray | float:
        """Saturation margin min_i min(t_i - t_min,i, t_max,i - t_i) over the last axis (N)."""
        t = np.asarray(t, dtype=float)
        g = np.min(np.minimum(t - self.t_min, self.t_max - t), axis=-1)
        return float(g) if np.ndim(g) == 0 else g

    def excess(self, t) -> np.ndarray:
        """How far each tension lies beyond the shrunk box [lo, hi] (negative inside), (..., m)."""
        t = np.asarray(t, dtype=float)
        return np.maximum(t - self.hi, self.lo - t)


def scaling(t_min, t_max) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Theorem 1 scaling for bounds t_min <= t <= t_max: return (D, e, t_d).

    D = diag(2 / (t_max - t_min)) as an (m, m) array, e = ones(m), t_d = (t_min + t_max) / 2.
    """
    box = TensionBox(t_min, t_max)
    return np.diag(box.d), np.ones(box.m), box.t_d


def saturation(t, t_min, t_max) -> float:
    """Percent saturation S = ||D (t - t_d)||_inf as a fraction (eq. 3); inf for NaN tensions."""
    return TensionBox(t_min, t_max).saturation(np.atleast_1d(t))


def gamma(t, t_min, t_max) -> float:
    """Saturation margin (Corollary 1): the smallest ||d||_inf with t + d on the boundary of A.

    gamma = min_i min(t_i - t_min,i, t_max,i - t_i); for uniform bounds f_y/2 - ||t - t_d||_inf.
    Negative when t is outside A.
    """
    return TensionBox(t_min, t_max).gamma(np.atleast_1d(t))
