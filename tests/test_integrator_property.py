"""Issue 22: the switching-point integrator optimal and certified where kinematic limits shape
the phase plane, with verdicts no CPU's rounding can flip.

50 seeded random waypoint paths (tests/integrator_cases.py: 2-7 DOF planar chains, a not-a-knot
cubic spline through 5 waypoints, per-joint speed and acceleration limits; every fifth with
torque limits and gravity, every fifth driven by pulley tendons with free or least-squares
allocation): the velocity-limit curve kinks where the limiting joint changes, the MVC kinks at
the spline's knots, acceleration rows have singular points where a q'_i vanishes. On each the
integrator must be optimal and certified, and within 1e-7 of the continuous optimum estimated
independently: reachability's Richardson extrapolation from N = 16000 and 32000 (second order;
the pair 8000 / 16000 is itself off by up to 6e-8 on these paths, whose velocity caps kink).

Margins measured on this AMD EPYC, host and NUMBA_CPU_NAME=generic alike (every duration equal
to 10 digits): worst |T / T_ref - 1| 2.8e-8 (seed 49; tolerance 1e-7), worst limit excess
1.6e-8 of the limit (seed 26; asserted <= 1e-7, the certificate allows 1e-6), tension excess 0
on the tendon paths. The 2-link arm with 5 straight tendons and free allocation (before
issue 22's fixes its profile failed its certificate by 2.2e-4 N at s = 0.26 here; the issue's
own arm by 1.8e-4 N): 1.9e-9 f_y (3.8e-7 N), 7.8e-11 from T_ref;
robot6_vel_acc: 5.2e-9 from T_ref = 7.6457086114 s.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from integrator_cases import random_waypoint_problem, straight_tendon_arm
from tot.problem import Problem
from tot.solvers.base import get_solver
from tot.solvers.integrator import IntegratorSolver

SEEDS = range(50)
REF_N = 32000  # reachability's Richardson extrapolation from REF_N / 2 and REF_N
T_TOL = 1e-7  # |T_integrator / T_ref - 1|; measured worst 2.8e-8
CERT_MARGIN = 1e-7  # limit and tension excess (relative); measured worst 1.6e-8, certificate 1e-6


def _check(p):
    res = IntegratorSolver().solve(p, grid=1000)
    assert res.ok, res.message
    c = res.certificate
    assert c.limit_violation <= CERT_MARGIN and c.max_violation_rel <= CERT_MARGIN, (c.limit_violation,
                                                                                      c.max_violation_rel)
    assert abs(res.time[-1] - res.duration) <= 1e-12 * res.duration
    ref = get_solver("reachability").profile(p, REF_N).extra["duration_extrapolated"]
    assert abs(res.duration / ref - 1) < T_TOL, res.duration / ref - 1
    return res


@pytest.mark.parametrize("seed", SEEDS)
def test_random_waypoint_paths(seed):
    _check(random_waypoint_problem(seed))


def test_straight_tendon_arm_free_allocation():
    res = _check(straight_tendon_arm())
    assert np.isfinite(res.certificate.max_violation)


def test_robot6_vel_acc():
    """The shipped 6-DOF speed + acceleration problem: 'stuck at a singularity near s = 0.166058'
    on the issue's machine; the issue's continuous optimum 7.645709 s (rounded to 1e-6 s)."""
    p = Problem.from_file(Path(__file__).resolve().parent.parent / "problems" / "robot6_vel_acc.yaml")
    res = _check(p)
    assert abs(res.duration / 7.645709 - 1) < 2e-7, res.duration
