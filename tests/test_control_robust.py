"""The robust term of Sec. 6 tested where it acts (issue 27): off the reference (--initial-error),
a boundary layer independent of |k_d|, V1 on the fine grid outside the layer, the paper's sign
law, and condition (5) from an a-priori bound of the uncertainty.

Two-link arm, margin 0.3, P = 0.1, D = 0.05 (sine), seed 1, 1 kHz. Measured: a-priori
|k_d| >= 5.91 (true plant along the reference: 1.64); robust (1.5 x a-priori) max |z| 6.0e-4 rad,
with k_d at a tenth 1.06e-2, nominal 2.47e-2; from z(0) = 0.03 rad, 89 fine steps (0.25 ms)
outside the layer, V1 fell at every one.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from tot.cli import main
from tot.control import simulate
from tot.errors import TotError
from tot.problem import Problem
from tot.solvers.base import get_solver

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
KW = dict(uncertainty=0.1, disturbance=0.05, seed=1, t_end=0.8)


@pytest.fixture(scope="module")
def arm():
    return Problem.from_file(PROBLEMS / "two_link_pulley.yaml").replace(margin=0.3)


@pytest.fixture(scope="module")
def ref(arm):
    return get_solver("reachability").solve(arm, grid=1000)


def test_off_the_reference_V1_falls_on_the_fine_grid_outside_the_layer(arm, ref):
    s = simulate(arm, ref, controller="robust", q0_offset=0.03, **KW).stats
    assert s["initial_error"] == pytest.approx(0.03)
    assert s["condition_5_holds_apriori"] and s["condition_5"].startswith("a-priori")
    assert s["lyapunov_grid_dt"] == pytest.approx(2.5e-4)
    assert s["lyapunov_steps_outside"] > 20  # measured 89
    assert s["lyapunov_steps_increasing"] == 0 and s["lyapunov_increase"] < 0


def test_the_gain_matters_and_the_layer_does_not_scale_with_it(arm, ref):
    rob = simulate(arm, ref, controller="robust", **KW)
    weak = simulate(arm, ref, controller="robust", kd_factor=0.1, **KW)
    nom = simulate(arm, ref, controller="nominal", **KW)
    assert rob.config["eps"] == weak.config["eps"] == 0.05
    assert rob.stats["kd"] == pytest.approx(15 * weak.stats["kd"])  # kd_factor 1.5 and 0.1
    assert not weak.stats["condition_5_holds_apriori"]
    assert weak.stats["max_tracking_error"] > 5 * rob.stats["max_tracking_error"]  # measured 17.8x
    assert nom.stats["max_tracking_error"] > 2 * weak.stats["max_tracking_error"]
    assert weak.stats["lyapunov_steps_increasing"] > 0  # (5) violated: V1 rises outside the layer


def test_apriori_bound_covers_the_seeded_plants(arm, ref):
    """The a-priori |k_d| (first order over the parameter box) is at least the true plant's
    requirement along the reference for every seed (measured 5.91 against 1.2-1.7)."""
    for seed in range(5):
        s = simulate(arm, ref, controller="robust", uncertainty=0.1, disturbance=0.05, seed=seed, t_end=0.05).stats
        assert s["kd_required"] <= s["kd_required_apriori"]
        assert s["g_bar"] <= s["g_bar_apriori"]


def test_sign_term(arm, ref):
    s = simulate(arm, ref, controller="robust", robust_term="sign", **KW).stats
    assert s["robust_term"] == "sign" and s["boundary_layer"] == 0.0
    nom = simulate(arm, ref, controller="nominal", **KW).stats
    assert s["max_tracking_error"] < 0.1 * nom["max_tracking_error"]
    with pytest.raises(TotError, match="sign"):
        simulate(arm, ref, controller="robust", robust_term="sign", rate=None, t_end=0.05)


def test_cli_initial_error_and_sign(tmp_path):
    out = tmp_path / "s.json"
    assert main(["simulate", "--grid", "100", "--t-end", "0.2", "--initial-error", "0.02", "--robust-term", "sign",
                 "--uncertainty", "0.05", "--no-plots", "--out", str(tmp_path), "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["robust_term"] == "sign" and d["initial_error"] == pytest.approx(0.02)
    for key in ("lyapunov_increase", "lyapunov_steps_outside", "kd_required", "kd_required_apriori",
                "gain_condition", "steps_outside_boundary_layer"):
        assert key in d


def test_plant1_default_kd_from_the_tension_headroom():
    """Plant 1, margin 0.5, P = 0.1: no |k_d| satisfies (5) a priori (g_bar bound 3.28 >= 1);
    covering ||d_t|| (1.5 x 97.2 = 147 N) saturated (455 clipped steps, max |z| 0.131 rad), the
    old true-plant gain gave 0.056 rad. The default is capped at the headroom the plan leaves
    (measured |k_d| = 15.9, max |z| 0.0268 rad, 36 clipped steps)."""
    import numpy as np

    from tot.control.reference import Reference
    from tot.control.gains import _nominal_plan, kd_headroom

    p1 = Problem.from_file(PROBLEMS / "plant1.yaml").replace(margin=0.5)
    r1 = get_solver("reachability").solve(p1, grid=1000)
    s = simulate(p1, r1, controller="robust", uncertainty=0.1, disturbance=0.05, seed=0).stats
    assert s["kd_required_apriori"] is None or not np.isfinite(s["kd_required_apriori"])
    assert s["kd_source"].startswith("tension headroom") and s["kd"] == pytest.approx(s["kd_headroom"])
    assert s["max_tracking_error"] < 0.056 and s["clipped_steps"] < 100  # measured 0.0268, 36
    # the cap is tight: a unit force on one coordinate fits at |k_d| and leaves the box 1 % above it
    ref = Reference(r1)
    _, G, t = _nominal_plan(p1.model, ref, "least_squares")
    push = np.abs(np.linalg.pinv(G))  # (N, m, n): the tension change per unit force on coordinate i
    for kd, inside in ((s["kd"], True), (1.01 * s["kd"], False)):
        hi, lo = t[:, :, None] + kd * push, t[:, :, None] - kd * push
        ok = np.all(hi <= p1.model.t_max[None, :, None] + 1e-9) and np.all(lo >= p1.model.t_min[None, :, None] - 1e-9)
        assert ok == inside
    assert kd_headroom(p1, ref) == pytest.approx(s["kd"])
