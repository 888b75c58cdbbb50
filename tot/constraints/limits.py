"""Joint limits as row builders: one object per kind of limit, read by every consumer.

A limit bounds some quantity along the path; each Limit says, for a Problem,

- ``rows(problem, c)``: its second-order rows A a + B b + C <= 0 on the path coefficients c
  (tot.problem.PathCoeffs), or None;
- ``b_max(problem, c)``: a cap on b = sdot^2 (velocity-type limits), or None;
- ``excess(problem, x)``: the certificate's check, the worst relative excess (<= 0 inside) on
  recomputed samples x (tot.recompute.Recomputed: q, qdot, qddot, tau);
- ``excess_rows(problem, x)``: the same per sample and one-sided row, (K, r) relative to the
  cap (x_i / cap_i - 1 and -x_i / cap_i - 1: each smooth along the path, so the certificate can
  bound it between samples), or None (absent, or a limit that gives only ``excess``);
- ``tighten(problem, by)``: the caps multiplied by (1 - by_i) per component, as a dict of
  Problem fields (the local back-off of tot.solvers.base instead scales the caps at the points
  of c by Problem.backoff: ``rows``, ``b_max`` and ``scaled`` read ``problem.cap_at``);
- ``toppra(problem, tc, inv_dyn, interp)``: the toppra constraint object, or None if toppra has none;
- ``scaled(problem, c)``: the limit as rows lo <= P a + Q b + R <= hi of order one, for the
  formulations whose a and b are nonlinear decision variables (tot.smoothing), or None.

``LIMITS`` is the list that ``canonical`` (the rows), the certificate, the toppra adapter and
the smoothing NLPs iterate. A new limit is one Limit subclass appended with :func:`register_limit` (plus, if users
set it in YAML, a key in tot.spec.LimitsSpec read by Problem.from_spec); see docs/extending.md.
The tendon rows (the tension box, by allocation mode) are not a Limit: they live in
tot.constraints.rows and are certified by the tension check of tot.certify.
"""
from __future__ import annotations

import numpy as np


def _at(problem, name: str, cap, c):
    """The cap at the points of c: as is, or (N, n) scaled by the problem's local back-off."""
    if cap is None or getattr(problem, "backoff", None) is None:
        return cap
    return problem.cap_at(name, cap, c.s)


class Limit:
    """Base class: a limit that is absent everywhere (override what applies)."""

    name = "limit"

    def active(self, problem) -> bool:
        return False

    def rows(self, problem, c):
        return None

    def b_max(self, problem, c):
        return None

    def excess(self, problem, x) -> float:
        rows = self.excess_rows(problem, x)
        return 0.0 if rows is None or not rows.size else float(np.max(rows))

    def excess_rows(self, problem, x):
        return None

    def components(self, problem) -> int:
        """Number of capped components (the rows of :meth:`excess_rows` are +/- of each)."""
        return 0

    def tighten(self, problem, by) -> dict:
        return {}

    def toppra(self, problem, tc, inv_dyn, interp):
        return None

    def scaled(self, problem, c):
        """(P, Q, R, lo, hi): lo_k <= P_k a + Q_k b + R_k <= hi_k, P, Q, R (N, k) on the path
        coefficients c (any object with PathCoeffs' fields q, qs, qss, m_s, c_s, g_s), lo, hi (k,);
        None if absent. Default: ``rows`` (<= 0) and ``b_max`` (b / b_max <= 1), unscaled rows."""
        parts = []
        rows = self.rows(problem, c)
        if rows is not None:
            A, B, C = rows[:3]
            parts.append((A, B, C, np.full(A.shape[1], -np.inf), np.zeros(A.shape[1])))
        bm = self.b_max(problem, c)
        if bm is not None:
            Q = np.where(np.isfinite(bm), 1.0 / bm, 0.0)[:, None]
            parts.append((np.zeros_like(Q), Q, np.zeros_like(Q), np.array([-np.inf]), np.array([1.0])))
        if not parts:
            return None
        return tuple(np.hstack([p[i] for p in parts]) for i in range(3)) + \
            tuple(np.concatenate([p[i] for p in parts]) for i in (3, 4))


class SymmetricLimit(Limit):
    """|x_i| <= cap_i for a quantity x = P a + Q b + R (each (N, n)) with cap = problem.<attr>."""

    attr = ""
    quantity = ""  # attribute of the certificate samples holding x

    def cap(self, problem):
        return getattr(problem, self.attr, None)

    def active(self, problem) -> bool:
        return self.cap(problem) is not None

    def affine(self, c):
        raise NotImplementedError

    def rows(self, problem, c):
        cap = _at(problem, self.name, self.cap(problem), c)  # (n,), or (N, n) backed off
        if cap is None:
            return None
        P, Q, R = self.affine(c)
        N, n = P.shape
        return (np.hstack([P, -P]), np.hstack([Q, -Q]), np.hstack([R - cap, -R - cap]),
                tuple(f"{self.name} {i}{sg}" for sg in "+-" for i in range(n)))

    def excess_rows(self, problem, x):
        cap = self.cap(problem)
        if cap is None:
            return None
        r = getattr(x, self.quantity) / cap
        return np.concatenate([r - 1.0, -r - 1.0], axis=1)

    def components(self, problem) -> int:
        cap = self.cap(problem)
        return 0 if cap is None else len(cap)

    def tighten(self, problem, by) -> dict:
        cap = self.cap(problem)
        return {} if cap is None else {self.attr: cap * (1.0 - np.asarray(by, dtype=float))}

    def scaled(self, problem, c):
        """-1 <= x_i / cap_i <= 1."""
        cap = _at(problem, self.name, self.cap(problem), c)
        if cap is None:
            return None
        P, Q, R = self.affine(c)
        one = np.ones(P.shape[1])
        return P / cap, Q / cap, R / cap, -one, one


class QddotLimit(SymmetricLimit):
    """|qddot_i| <= qddot_max,i with qddot = q' a + q'' b."""

    name, attr, quantity = "qddot", "qddot_max", "qddot"

    def affine(self, c):
        return c.qs, c.qss, np.zeros_like(c.qs)

    def toppra(self, problem, tc, inv_dyn, interp):
        return tc.JointAccelerationConstraint(problem.qddot_max, discretization_scheme=interp)


class TauLimit(SymmetricLimit):
    """|tau_i| <= tau_max,i with tau = m_s a + c_s b + g_s (eq. 4)."""

    name, attr, quantity = "tau", "tau_max", "tau"

    def affine(self, c):
        return c.m_s, c.c_s, c.g_s

    def toppra(self, problem, tc, inv_dyn, interp):
        lim = np.stack([-problem.tau_max, problem.tau_max], axis=1)
        return tc.JointTorqueConstraint(inv_dyn, lim, np.zeros(problem.model.n), discretization_scheme=interp)


class QdotLimit(Limit):
    """|qdot_i| = |q'_i| sdot <= qdot_max,i, i.e. b <= min_i (qdot_max,i / |q'_i|)^2."""

    name = "qdot"

    def active(self, problem) -> bool:
        return problem.qdot_max is not None

    def b_max(self, problem, c):
        if problem.qdot_max is None:
            return None
        cap = _at(problem, self.name, problem.qdot_max, c)
        with np.errstate(divide="ignore"):
            return np.min((cap / np.abs(c.qs)) ** 2, axis=1)

    def excess_rows(self, problem, x):
        if problem.qdot_max is None:
            return None
        r = x.qdot / problem.qdot_max
        return np.concatenate([r - 1.0, -r - 1.0], axis=1)

    def components(self, problem) -> int:
        return 0 if problem.qdot_max is None else len(problem.qdot_max)

    def tighten(self, problem, by) -> dict:
        if problem.qdot_max is None:
            return {}
        return {"qdot_max": problem.qdot_max * (1.0 - np.asarray(by, dtype=float))}

    def scaled(self, problem, c):
        """b q'_i^2 / qdot_max,i^2 <= 1."""
        if problem.qdot_max is None:
            return None
        Q = c.qs ** 2 / _at(problem, self.name, problem.qdot_max, c) ** 2
        return np.zeros_like(Q), Q, np.zeros_like(Q), np.full(Q.shape[1], -np.inf), np.ones(Q.shape[1])

    def toppra(self, problem, tc, inv_dyn, interp):
        return tc.JointVelocityConstraint(problem.qdot_max)


LIMITS: list[Limit] = [QdotLimit(), QddotLimit(), TauLimit()]


def register_limit(limit: Limit) -> Limit:
    """Add a limit to every consumer (rows, certificate, toppra adapter, smoothing)."""
    LIMITS.append(limit)
    return limit


def active_limits(problem) -> list[Limit]:
    return [lim for lim in LIMITS if lim.active(problem)]
