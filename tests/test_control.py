"""Closed-loop tracking (issue 12, paper Sec. 6): tot.control and ``tot simulate``."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tot.cli import main
from tot.control import Disturbance, Reference, make_plant, perturb_spec, simulate, skew_matrix
from tot.model import build_model
from tot.problem import Problem
from tot.solvers.base import get_solver
from tot.spec import load_spec


PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


@pytest.fixture(scope="module")
def two_link():
    return Problem.from_file(PROBLEMS / "two_link_pulley.yaml")


@pytest.fixture(scope="module")
def plant1():
    return Problem.from_file(PROBLEMS / "plant1.yaml")


def _ref(problem, grid=100):
    r = get_solver("reachability").solve(problem, grid=grid)
    assert r.ok
    return r


def test_skew_symmetry_on_every_shipped_plant(problems_dir, rng):
    """x^T (Mdot - 2 V) x = 0 (the property the Lyapunov proof uses), nominal and perturbed."""
    for path in sorted(problems_dir.glob("*.yaml")):
        spec = load_spec(path)
        models = [build_model(spec)]
        if path.stem in ("two_link_pulley", "plant1"):
            models.append(build_model(perturb_spec(spec, 0.1, 3)[0]))
        for model in models:
            N = skew_matrix(model)
            for _ in range(3):
                q, qd, x = rng.normal(size=(3, model.n))
                Nm = np.asarray(N(q, qd))
                assert abs(x @ Nm @ x) < 1e-10, path.stem
                assert np.abs(Nm + Nm.T).max() < 1e-10, path.stem


def test_perturbed_spec_is_seeded_and_exact(two_link):
    spec = two_link.spec
    a, ch = perturb_spec(spec, 0.1, 5)
    b, _ = perturb_spec(spec, 0.1, 5)
    c, _ = perturb_spec(spec, 0.1, 6)
    assert a == b and a != c
    assert perturb_spec(spec, 0.0, 5)[0] is spec
    l1, l1p = spec.bodies[0].bars[0], a.bodies[0].bars[0]
    assert abs(abs(l1p.mass / l1.mass - 1) - 0.1) < 1e-12
    assert abs(abs(l1p.length / l1.length - 1) - 0.1) < 1e-12
    r0, r1 = spec.tendons[0].pulleys[0].radius, a.tendons[0].pulleys[0].radius
    assert abs(abs(r1 / r0 - 1) - 0.1) < 1e-12
    assert all(abs(abs(v) - 0.1) < 1e-12 for k, v in ch.items() if "base" not in k)


def test_disturbance_bounded_and_reproducible():
    amp = np.array([2.0, 0.5])
    for kind in ("constant", "sine", "noise"):
        d = Disturbance(kind, amp, freq=5.0, seed=2, t_end=1.0)
        vals = np.array([d(t) for t in np.linspace(0, 1, 301)])
        assert np.all(np.abs(vals) <= amp + 1e-12)
        assert np.max(np.abs(vals), axis=0).min() > 0.3 * amp.min()
        again = Disturbance(kind, amp, freq=5.0, seed=2, t_end=1.0)
        assert np.allclose(vals, [again(t) for t in np.linspace(0, 1, 301)])


def test_reference_pieces_are_consistent(two_link):
    r = _ref(two_link)
    ref = Reference(r)
    q, qd, qdd = ref.sample(ref.time)
    assert np.allclose(q, r.q, atol=1e-12) and np.allclose(qd, r.qdot, atol=1e-10)
    assert np.allclose(qdd, r.qddot, atol=1e-9)
    t = np.linspace(0.01, ref.t_end - 0.01, 97)
    h = 1e-6
    qp, qdp, _ = ref.sample(t + h)
    qm, qdm, _ = ref.sample(t - h)
    _, qd0, qdd0 = ref.sample(t)
    assert np.allclose((qp - qm) / (2 * h), qd0, atol=1e-6)
    assert np.allclose((qdp - qdm) / (2 * h), qdd0, atol=1e-4)
    assert np.allclose(ref(ref.t_end + 1.0)[0], r.q[-1]) and not np.any(ref(ref.t_end + 1.0)[1])


def test_ideal_closed_loop_reproduces_the_plan(two_link):
    """No error, no disturbance, ideal tendons, continuous control: z < 1e-6 rad and the commanded
    tensions are the planned ones (least squares, as planned) to 1e-6 f_y at every plan sample."""
    r = _ref(two_link)
    sim = simulate(two_link, r, controller="robust", rate=None, t_end=float(r.time[-1]))
    st = sim.stats
    assert st["max_tracking_error"] < 1e-6
    assert st["clipped_steps"] == 0 and st["kd"] == 0.0
    k = np.searchsorted(sim.time, r.time)
    assert np.allclose(sim.time[k], r.time, atol=1e-12, rtol=0)
    f_y = two_link.model.t_max.max()
    assert np.abs(sim.t_cmd[k] - r.tensions).max() < 1e-6 * f_y
    assert st["max_plan_deviation_rel"] < 1e-6


def test_rk4_step_agrees_with_cvodes(two_link):
    r = _ref(two_link)
    kw = dict(controller="robust", uncertainty=0.1, disturbance=0.05, seed=1, t_end=0.15, T_a=0.02)
    a = simulate(two_link, r, integrator="rk4", **kw)
    b = simulate(two_link, r, integrator="cvodes", **kw)
    assert np.abs(a.q - b.q).max() < 1e-8
    assert np.abs(a.t_applied - b.t_applied).max() < 1e-6 * two_link.model.t_max.max()


def test_robust_gain_condition_bounds_the_error(two_link):
    """10 % parameter error, 5 % sinusoidal disturbance, k_d = 1.5 x the bound (5): (5) holds along
    the run, V1 never increases outside the boundary layer (started outside it, z(0) = 0.03 rad),
    |z| stays below the boundary-layer bound; with k_d at a tenth of the bound, or k_d = 0, the
    error is several times larger."""
    kw = dict(uncertainty=0.1, disturbance=0.05, seed=1, t_end=0.8)
    p = two_link.replace(margin=0.3)
    rob = simulate(p, _ref(p), controller="robust", q0_offset=0.03, **kw)
    st = rob.stats
    assert st["gain_condition"] <= 1.0
    assert st["steps_outside_boundary_layer"] > 10
    assert st["lyapunov_increase"] <= 1e-9 * st["max_V1"]
    assert st["max_tracking_error"] <= st["error_bound"]
    assert st["final_tracking_error"] <= st["ultimate_error_bound"]
    p = two_link.replace(margin=0.5)
    r = _ref(p)
    rob = simulate(p, r, controller="robust", **kw)
    assert rob.stats["gain_condition"] <= 1.0 and rob.stats["clipped_steps"] == 0
    assert rob.stats["max_tracking_error"] <= rob.stats["error_bound"]
    weak = simulate(p, r, controller="robust", kd_factor=0.1, **kw)
    assert weak.stats["gain_condition"] > 1.0
    assert weak.stats["max_tracking_error"] > 3 * rob.stats["max_tracking_error"]
    nominal = simulate(p, r, controller="nominal", **kw)
    assert nominal.stats["max_tracking_error"] > 3 * rob.stats["max_tracking_error"]


def test_minmax_allocation_keeps_a_larger_margin_on_plant1(plant1):
    """Theorem 2 in the loop: eta_inf keeps the smallest saturation margin gamma larger than eta_2."""
    p = plant1.replace(margin=0.5)
    r = _ref(p)
    kw = dict(controller="robust", uncertainty=0.1, disturbance=0.05, seed=0)
    ls = simulate(p, r, allocator="least_squares", **kw)
    mm = simulate(p, r, allocator="minmax", **kw)
    assert mm.stats["min_margin"] > ls.stats["min_margin"] + 1.0
    assert mm.stats["minmax_fallbacks"] == 0


def test_cli_simulate_json(tmp_path):
    out = tmp_path / "s.json"
    code = main(["simulate", "--controller", "nominal", "--grid", "100", "--t-end", "0.2", "--uncertainty", "0.05",
                 "--disturbance", "0.02", "--bandwidth", "8", "--no-plots", "--out", str(tmp_path),
                 "--json", str(out)])
    assert code == 0
    data = json.loads(out.read_text())
    for key in ("max_tracking_error", "final_tracking_error", "clipped_steps", "min_margin",
                "lyapunov_increase", "max_tension_rate"):
        assert key in data
    assert data["config"]["T_a"] == pytest.approx(1 / (2 * np.pi * 8))


def test_cli_simulate_bad_input(capsys):
    assert main(["simulate", "--uncertainty", "1.5"]) == 2
    assert "--uncertainty" in capsys.readouterr().err
    assert main(["simulate", "--kd", "lots"]) == 2


def test_smooth_reference_tracks_better_under_finite_bandwidth(two_link):
    """T_a = 20 ms: the rate-bounded reference (tot.smoothing) is tracked with a smaller error and
    fewer clipped steps than the bang-bang one."""
    smoothing = pytest.importorskip("tot.smoothing")
    bang = _ref(two_link, grid=200)
    sm = smoothing.smooth(two_link, rate=500.0, knots=20, reference=bang)
    assert sm.status.value == "optimal"
    kw = dict(controller="robust", T_a=0.02, seed=0)
    a = simulate(two_link, bang, **kw).stats
    b = simulate(two_link, sm, **kw).stats
    assert b["max_tracking_error"] < a["max_tracking_error"]
    assert b["clipped_steps"] < a["clipped_steps"]
    assert b["max_tension_rate"] < a["max_tension_rate"]


def test_plots_leave_the_backend_alone(two_link, tmp_path):
    from matplotlib.figure import Figure

    from tot.plots import control as pc

    r = _ref(two_link, grid=50)
    sim = simulate(two_link, r, controller="nominal", uncertainty=0.05, t_end=0.1)
    paths = pc.all_plots(sim, two_link.model, tmp_path, prefix="x_")
    assert all(p.exists() and p.stat().st_size > 1000 for p in paths)
    assert isinstance(pc.comparison([sim, sim], tmp_path / "c.svg"), Figure)
