"""Reference optima built independently of tot's solvers (issue 13).

1-DOF problems whose minimum time is a closed form or a quadrature: a single link (inertia J
about its pivot, no gravity) follows theta(s) = theta_0 + dtheta s from rest to rest, so
tau = J dtheta a (a = sddot) and the torque interval [tau_lo(theta), tau_hi(theta)] the tendons
can produce gives a in [f(s), g(s)] independent of b. The time-optimal profile is
min(b_acc, b_dec) with b_acc(s) = 2 int_0^s g and b_dec(s) = 2 int_s^1 (-f) (quadrature), and
T = int ds / sqrt(b) (quadrature with s = s_* u^2 substitutions at the rest points).

Nothing here calls tot's solvers or constraint rows: the torque bounds are written out from the
geometry (tendon from the anchor (-/+ b_anchor, 0) to the tip (l cos th, l sin th)).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq

from tot.problem import Problem
from tot.spec import Spec

QUAD = dict(epsabs=0.0, epsrel=1e-13, limit=400)


@dataclass(frozen=True)
class OneDof:
    """A single link from theta0 to theta1 (rad), inertia J about the pivot, tendon forces in
    [0, f_y]; kind 'pulley' (fig2_system1: moment arms +/- r) or 'anchors' (fig2_system2:
    straight tendons to (-/+ b, 0)); allocation 'free' or 'least_squares'."""

    kind: str
    allocation: str
    J: float
    theta0: float
    theta1: float
    f_y: float = 100.0
    r: float = 0.1  # pulley radius
    length: float = float(np.sqrt(3) / 2)  # link length (anchors: the tip carries the tendons)
    b_anchor: float = 0.5

    # -- closed-form torque bounds --------------------------------------------------------------
    def moment_arms(self, th):
        """G(theta) = [g1, g2]: tau = g1 t1 + g2 t2."""
        if self.kind == "pulley":
            return self.r + 0 * th, -self.r + 0 * th
        a, b = self.length, self.b_anchor
        L1 = np.sqrt(a * a + b * b + 2 * a * b * np.cos(th))
        L2 = np.sqrt(a * a + b * b - 2 * a * b * np.cos(th))
        return a * b * np.sin(th) / L1, -a * b * np.sin(th) / L2

    def torque_bounds(self, th):
        g1, g2 = self.moment_arms(th)
        fy = self.f_y
        if self.allocation == "free":  # tau = g1 t1 + g2 t2 over the box (g1 > 0 > g2)
            return fy * g2, fy * g1
        # least squares (Corollary 2): t = G^+ tau + (I - G^+ G) t_d in [0, f_y]^2
        n2 = g1 * g1 + g2 * g2
        td = 0.5 * fy
        t0 = np.array([td - g1 * (g1 * td + g2 * td) / n2, td - g2 * (g1 * td + g2 * td) / n2])
        p = np.array([g1 / n2, g2 / n2])  # t = p tau + t0
        lo, hi = -np.inf, np.inf
        for pj, tj in zip(p, t0):
            a_, b_ = (0 - tj) / pj, (fy - tj) / pj
            lo, hi = max(lo, min(a_, b_)), min(hi, max(a_, b_))
        return lo, hi

    def accel_bounds(self, s):
        dth = self.theta1 - self.theta0
        lo, hi = self.torque_bounds(self.theta0 + dth * s)
        k = self.J * dth
        return lo / k, hi / k  # (f, g) with dth > 0

    # -- the optimum ------------------------------------------------------------------------------
    def b_acc(self, s):
        return 2 * quad(lambda x: self.accel_bounds(x)[1], 0.0, s, **QUAD)[0]

    def b_dec(self, s):
        return 2 * quad(lambda x: -self.accel_bounds(x)[0], s, 1.0, **QUAD)[0]

    @property
    @lru_cache(maxsize=None)
    def switch(self) -> float:
        return brentq(lambda s: self.b_acc(s) - self.b_dec(s), 1e-9, 1 - 1e-9, xtol=1e-15, rtol=1e-15)

    @property
    @lru_cache(maxsize=None)
    def duration(self) -> float:
        """T = int_0^s* ds / sqrt(b_acc) + int_s*^1 ds / sqrt(b_dec), with s = s* u^2 and
        1 - s = (1 - s*) u^2 so the integrands are smooth at the rest points."""
        ss = self.switch
        t1 = quad(lambda u: 2 * ss * u / np.sqrt(self.b_acc(ss * u * u)) if u > 0 else
                  2 * ss / np.sqrt(2 * ss * self.accel_bounds(0.0)[1]), 0.0, 1.0, **QUAD)[0]
        w = 1 - ss
        t2 = quad(lambda u: 2 * w * u / np.sqrt(self.b_dec(1 - w * u * u)) if u > 0 else
                  2 * w / np.sqrt(-2 * w * self.accel_bounds(1.0)[0]), 0.0, 1.0, **QUAD)[0]
        return t1 + t2

    # -- the same system as a tot problem --------------------------------------------------------
    def problem(self) -> Problem:
        mass = 3 * self.J / self.length**2  # uniform bar about its end: J = m l^2 / 3
        bar = {"name": "link", "length": self.length, "mass": mass, "com": self.length / 2}
        spec = {"name": f"ref_{self.kind}_{self.allocation}", "gravity": [0, 0, 0],
                "bodies": [{"type": "chain", "name": "arm", "base": [0, 0, 0], "planar": True, "bars": [bar]}],
                "tendon_defaults": {"f_y": self.f_y, "t_min": 0},
                "path": {"type": "expression",
                         "q": [f"{self.theta0!r} + {self.theta1 - self.theta0!r} * s"]},
                "allocation": self.allocation}
        if self.kind == "pulley":
            spec["tendons"] = [{"name": "t1", "pulleys": [{"joint": "arm.link", "radius": self.r}], "rest_length": 1.0},
                               {"name": "t2", "pulleys": [{"joint": "arm.link", "radius": -self.r}], "rest_length": 1.0}]
        else:
            spec["anchors"] = [{"name": "left", "position": [-self.b_anchor, 0, 0]},
                               {"name": "right", "position": [self.b_anchor, 0, 0]}]
            spec["tendons"] = [{"name": "t1", "nodes": ["left", "arm.link.tip"]},
                               {"name": "t2", "nodes": ["right", "arm.link.tip"]}]
        return Problem.from_spec(Spec.model_validate(spec))


def bang_bang(J: float, dtheta: float, r: float, f_y: float) -> float:
    """fig2_system1's closed form: constant torque bound r f_y, T = 2 sqrt(J dtheta / (r f_y))."""
    return 2 * np.sqrt(J * dtheta / (r * f_y))


# the cases of issue 13 (J = 0.25 is fig2_system1 itself)
CASES = {
    "pulley_free": OneDof("pulley", "free", J=0.25, theta0=np.pi / 6, theta1=np.pi / 6 + np.pi / 2),
    "pulley_ls": OneDof("pulley", "least_squares", J=0.25, theta0=np.pi / 6, theta1=np.pi / 6 + np.pi / 2),
    "anchors_free": OneDof("anchors", "free", J=0.5, theta0=np.pi / 6, theta1=5 * np.pi / 6),
    "anchors_ls": OneDof("anchors", "least_squares", J=0.5, theta0=np.pi / 6, theta1=5 * np.pi / 6),
    "fig2_system2": OneDof("anchors", "free", J=0.25, theta0=np.pi / 6, theta1=np.pi / 6 + np.pi / 2),
}


def closed_form(name: str) -> float | None:
    """The bang-bang closed form where there is one (constant moment arms)."""
    c = CASES[name]
    return bang_bang(c.J, c.theta1 - c.theta0, c.r, c.f_y) if c.kind == "pulley" else None
