"""tot.feasibility.clearly_admissible: the LP-free pass of the precheck's end checks (a plant
without tendons), against the HiGHS LP it skips (accel_range)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from tot.errors import InfeasibleError
from tot.feasibility import accel_range, clearly_admissible, precheck
from tot.problem import Problem
from tot.spec import parse_spec

ROOT = Path(__file__).resolve().parent.parent
NO_TENDONS = ("robot6_vel_acc", "singular_switch", "tangent_switch")


@pytest.mark.parametrize("name", NO_TENDONS)
def test_clear_means_the_lp_agrees(name):
    p = Problem.from_file(ROOT / "problems" / f"{name}.yaml")
    assert not p.has_tendons
    from tot.constraints import canonical

    cleared = 0
    for s in (0.0, 1.0, 0.37):
        b_max = float(canonical(p, p.coeffs(np.array([s])), tendons=False).b_max[0])
        top = b_max if np.isfinite(b_max) else 10.0
        for b in [0.0, *np.linspace(0, 1.2, 25)[1:] * top, top * (1 - 1e-9), top * (1 + 1e-9)]:
            for start in (True, False):
                if not clearly_admissible(p, s, b, start):
                    continue
                cleared += 1
                f, g, _, _ = accel_range(p, s, b)
                assert f < g, (s, b)
                if b == 0:
                    tol = 1e-9 * max(abs(f), abs(g))
                    assert (g > tol) if start else (f < -tol), (s, b, f, g)
    assert cleared >= 10  # the fast pass is taken (at rest on every shipped problem)
    assert clearly_admissible(p, 0.0, 0.0, True) and clearly_admissible(p, 1.0, 0.0, False)


def test_not_clear_above_the_mvc_and_with_tendons():
    p = Problem.from_file(ROOT / "problems" / "robot6_vel_acc.yaml")
    from tot.constraints import canonical

    b_max = float(canonical(p, p.coeffs(np.array([0.0])), tendons=False).b_max[0])
    assert not clearly_admissible(p, 0.0, 1.01 * b_max, True)
    assert not clearly_admissible(Problem.from_file(ROOT / "problems" / "plant1.yaml"), 0.0, 0.0, True)


def test_a_start_the_torques_cannot_leave_still_fails_the_same_way():
    """singular_switch with a shoulder torque limit below what gravity needs at s = 0: the fast
    pass declines, the LP reports it as before."""
    d = yaml.safe_load((ROOT / "problems" / "singular_switch.yaml").read_text())
    d["limits"]["tau"] = [1.0, 15]
    p = Problem.from_spec(parse_spec(d))
    assert not clearly_admissible(p, 0.0, 0.0, True)
    with pytest.raises(InfeasibleError) as info:
        precheck(p)
    assert info.value.s == 0.0 and str(info.value) == ("the path cannot start from rest at s = 0: the largest "
                                                       "path acceleration there is -1.273 (<= 0)")  # as b00caea
