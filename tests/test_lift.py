"""problems/three_link_lift.yaml (issue 24): an arm in the vertical plane lifting its links
against gravity, and problems/three_link_payload.yaml, the same lift with a payload at the tip
(stronger tendons). The three solvers of the grid problem and the integrator's continuous optimum
agree (independent methods) and are certified; gravity slows the lift (against the same plant
with gravity [0, 0, 0]) and moves the switch point later."""
from pathlib import Path

import numpy as np
import pytest

import tot
from tot.solvers.base import get_solver

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
SPEC = PROBLEMS / "three_link_lift.yaml"
# name: (least T_g / T_0, least switch shift), measured at N = 1000:
#   lift 1.6349 s vs 0.7418 s, s = 0.772 vs 0.513; payload 1.0993 s vs 0.7654 s, s = 0.716 vs 0.482
LIFTS = {"three_link_lift": (2.0, 0.2), "three_link_payload": (1.3, 0.15)}


@pytest.fixture(scope="module", params=sorted(LIFTS))
def results(request):
    p = tot.Problem.from_file(PROBLEMS / f"{request.param}.yaml")
    p0 = p.replace(gravity=[0, 0, 0])
    out = {(name, g): get_solver(name).solve(q, grid=200)
           for name in ("reachability", "collocation", "integrator") for g, q in (("g", p), ("0", p0))}
    return dict(out, bounds=LIFTS[request.param])


def test_gravity_acts_on_the_path():
    p = tot.Problem.from_file(SPEC)
    c = p.coeffs(np.linspace(0, 1, 11))
    assert np.all(np.abs(c.g_s[:, 0]) > 1.0)  # N m on joint 1 along the whole lift


def test_optimal_certified_and_agreeing(results):
    for (name, g), r in ((k, v) for k, v in results.items() if k != "bounds"):
        assert r.status.value == "optimal" and r.certificate.ok, (name, g, r.message)
    for g in ("g", "0"):
        T = results[("reachability", g)].duration
        # the grid problem (N = 200): reachability and collocation solve the same one (measured
        # 1.2e-10 relative); the integrator's grid profile within 1e-4 of it (measured 1.2e-5)
        assert abs(results[("collocation", g)].duration - T) <= 1e-6 * T
        assert abs(results[("integrator", g)].duration - T) <= 1e-4 * T


def test_gravity_slows_the_lift_and_moves_the_switch_later(results):
    ratio, shift = results["bounds"]
    Tg, T0 = results[("integrator", "g")].duration, results[("integrator", "0")].duration
    assert Tg > ratio * T0
    sg = [sp.s for sp in results[("integrator", "g")].switch_points]
    s0 = [sp.s for sp in results[("integrator", "0")].switch_points]
    assert len(sg) == len(s0) == 1 and sg[0] > s0[0] + shift
