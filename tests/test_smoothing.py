"""tot.smoothing: eq. 9 rates, the closed-form third-order oracle, limits in R and K, errors, CLI.

Closed form (fig2_system1: one link, J = m a^2 / 3 = 0.25 kg m^2 about the joint, pulley
r = 0.1 m, G = r [1, -1], 0 <= t <= f_y = 100 N, 90 degrees rest to rest, no gravity). The
spec's allocation is ``free``: any t1, t2 in the box with |tdot_j| <= R. Then
tau = r (t1 - t2), so |tau| <= r f_y and |taudot| <= r (|t1dot| + |t2dot|) <= 2 r R, and both
bounds are attained together with t1 + t2 = f_y, which is also the static allocation
(50, 50) N at the rest ends; least squares (t1,2 = f_y/2 +- tau / (2 r)) gives the same
bounds. The motion is therefore the time-optimal rest-to-rest triple integrator with
|theta''| <= A = r f_y / J and |theta'''| <= Jk = 2 r R / J, zero acceleration at both ends:
torque limit reached iff D >= 2 A^3 / Jk^2, then T = Tj + sqrt(Tj^2 + 4 D / A) with Tj = A / Jk;
otherwise T = 4 (D / (2 Jk))^(1/3).
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from tot.recompute import inverse_dynamics as _inverse_dynamics
from tot import allocation as alloc
from tot.cli import main
from tot.problem import Problem
from tot.result import Status
from tot.smoothing import rate_scale, smooth
from tot.smoothing.common import make_setup
from tot.smoothing.rates import rate_coeffs
from tot.solvers.base import get_solver

R_FREE = 200.0  # torque limit not reached (Jk = 160 rad/s^3 < sqrt(2 A^3 / D) = 285)
R_SAT = 1000.0  # torque limit reached


def closed_form(R, r=0.1, J=0.25, D=math.pi / 2, f_y=100.0, free_ends=False):
    """Minimum time of fig2_system1 under |tdot_j| <= R. Static ends (a = 0 there): the
    jerk-limited rest-to-rest profile. Free ends (a jumps to +-A at t = 0, T): a = +A for t1,
    a ramp to -A in 2 tau (tau = A / Jk), a = -A for t1: D / 2 = A (t1^2 / 2 + t1 tau + tau^2 / 3),
    so T = 2 t1 + 2 tau = 2 sqrt(tau^2 / 3 + D / A)."""
    A, Jk = r * f_y / J, 2 * r * R / J
    if free_ends:
        return 2 * math.sqrt((A / Jk) ** 2 / 3 + D / A), True
    if D >= 2 * A ** 3 / Jk ** 2:
        Tj = A / Jk
        return Tj + math.sqrt(Tj ** 2 + 4 * D / A), True
    return 4 * (D / (2 * Jk)) ** (1 / 3), False


@pytest.fixture(scope="module")
def fig2(problems_dir_module):
    return Problem.from_file(problems_dir_module / "fig2_system1.yaml")


@pytest.fixture(scope="module")
def problems_dir_module():
    from pathlib import Path

    return Path(__file__).resolve().parent.parent / "problems"


@pytest.fixture(scope="module")
def two_link(problems_dir_module):
    return Problem.from_file(problems_dir_module / "two_link_pulley.yaml")  # task path: built once


@pytest.fixture(scope="module")
def fig2_bang(fig2):
    return get_solver("reachability").solve(fig2, grid=400)


# ----------------------------------------------------------------------------- eq. 9

def _quintic(t, T):
    u = t / T
    return (10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5, (30 * u ** 2 - 60 * u ** 3 + 30 * u ** 4) / T,
            (60 * u - 180 * u ** 2 + 120 * u ** 3) / T ** 2, (60 - 360 * u + 360 * u ** 2) / T ** 3)


@pytest.mark.parametrize("name", ["two_link_pulley", "plant1"])
def test_eq9_rates_match_finite_differences_of_t_of_time(problems_dir_module, two_link, name):
    """tdot = theta j + lambda and taudot = nu j + upsilon against central differences of the
    least-squares tensions (allocated from the model's inverse dynamics) along s(t)."""
    p = two_link if name == "two_link_pulley" else Problem.from_file(problems_dir_module / f"{name}.yaml")
    p = p.replace(allocation="least_squares")
    T, h = 2.0, 1e-5
    tt = np.linspace(0.05, 1.95, 60)

    def t_and_tau(t):
        s, sd, sdd, _ = _quintic(t, T)
        _, _, _, tau, G = _inverse_dynamics(p, s, sdd, sd ** 2)
        return alloc.least_squares_batch(G, tau, p.model.t_min, p.model.t_max), tau

    s, sd, sdd, j = _quintic(tt, T)
    rc = rate_coeffs(p, s)
    t_d = 0.5 * (p.model.t_min + p.model.t_max)
    (tp, taup), (tm, taum) = t_and_tau(tt + h), t_and_tau(tt - h)
    fd, fd_tau = (tp - tm) / (2 * h), (taup - taum) / (2 * h)
    scale = np.max(np.abs(fd))
    assert np.max(np.abs(rc.tension_rates(sd, sdd, j, t_d) - fd)) < 1e-6 * scale
    assert np.max(np.abs(rc.tau_rates(sd, sdd, j) - fd_tau)) < 1e-6 * np.max(np.abs(fd_tau))
    assert np.allclose(rc.tensions(sdd, sd ** 2, t_d), t_and_tau(tt)[0], atol=1e-9)


def test_free_allocation_rates_with_a_moving_null_space_part(two_link):
    """t = G_pinv tau + P z(t): the eq. 9 rate with P' z sdot + P zdot against differences."""
    p = two_link.replace(allocation="free")
    T, h = 2.0, 1e-5
    tt = np.linspace(0.05, 1.95, 40)
    z_of = lambda t: 50 + 20 * np.sin(np.outer(t, [1.0, 2.0, 3.0, 4.0]))  # noqa: E731
    zdot_of = lambda t: 20 * np.cos(np.outer(t, [1.0, 2.0, 3.0, 4.0])) * np.array([1.0, 2.0, 3.0, 4.0])  # noqa: E731

    def tens(t):
        s, sd, sdd, _ = _quintic(t, T)
        return rate_coeffs(p, s).tensions(sdd, sd ** 2, z_of(t))

    s, sd, sdd, j = _quintic(tt, T)
    rate = rate_coeffs(p, s).tension_rates(sd, sdd, j, z_of(tt), zdot_of(tt))
    fd = (tens(tt + h) - tens(tt - h)) / (2 * h)
    assert np.max(np.abs(rate - fd)) < 1e-6 * np.max(np.abs(fd))


# ----------------------------------------------------------------------------- closed form

@pytest.mark.parametrize("R", [R_FREE, R_SAT], ids=["torque-limit-not-reached", "torque-limit-reached"])
@pytest.mark.parametrize("method,coarse", [("spline", 12), ("time", None)])
def test_closed_form_third_order_profile(fig2, fig2_bang, R, method, coarse):
    """The time grid: its default (PER_SWING R / R_0, at least 100 intervals) against twice that
    (the smallest N it accepts is the default, tests/test_smooth_timegrid.py)."""
    T_exact, reached = closed_form(R)
    assert reached == (R == R_SAT)
    if method == "time":
        from tot.smoothing.timegrid import DEFAULT_INTERVALS, intervals_needed

        N = max(DEFAULT_INTERVALS, intervals_needed(make_setup(fig2, R), fig2_bang.duration))
        rough = smooth(fig2, rate=R, method=method, reference=fig2_bang)
        fine = smooth(fig2, rate=R, knots=2 * N, method=method, reference=fig2_bang)
    else:
        fine = smooth(fig2, rate=R, method=method, reference=fig2_bang)  # default resolution
        rough = smooth(fig2, rate=R, knots=coarse, method=method, reference=fig2_bang)
    for r in (fine, rough):
        assert r.status == Status.OPTIMAL and r.certificate.ok, r.message
        assert r.duration >= T_exact * (1 - 1e-6)  # feasible, so never below the true minimum
    err_fine, err_rough = fine.duration / T_exact - 1, rough.duration / T_exact - 1
    assert err_fine < 5e-3
    assert err_fine < err_rough  # converges as K / the time grid is refined
    S = np.max(fine.saturation)  # the torque limit is the tension box here
    assert (S > 0.99) if reached else (S < 0.9)


@pytest.fixture(scope="module")
def two_link_defaults(two_link):
    bang = get_solver("reachability").solve(two_link, grid=1000)
    return bang, smooth(two_link, rate=R_SAT, reference=bang), smooth(two_link, rate=R_SAT, method="time", reference=bang)


def test_formulations_agree_on_the_default_problem(two_link_defaults):
    """Spline (K = 80) and time grid (N = 100), each at its default resolution, within 0.5 %."""
    bang, sp, tm = two_link_defaults
    assert sp.ok and tm.ok, (sp.message, tm.message)
    assert abs(sp.duration / tm.duration - 1) < 5e-3
    assert min(sp.duration, tm.duration) > bang.duration


def test_certificate_rates_agree_with_finite_differences(fig2, fig2_bang):
    r = smooth(fig2, rate=R_SAT, knots=12, reference=fig2_bang)
    c = r.certificate
    assert c.ok and c.max_rate <= 1 + 1e-6
    assert c.rate_fd_error < 1e-2  # analytic eq. 9 rate vs differences of t(time) on the dense resampling
    assert c.end_tension_error < 1e-9  # held at the static allocation (50, 50) N
    assert np.allclose(r.tensions[0], [50, 50]) and np.allclose(r.tensions[-1], [50, 50])
    assert r.extra["max_rate"] == c.max_rate and r.extra["method"] == "spline" and r.extra["knots"] == 12


def test_duration_falls_monotonically_towards_bang_bang_as_R_grows(fig2, fig2_bang):
    """Coarse K: monotone in R, never below the closed form, within 2 % of it; the closed form
    itself tends to the bang-bang duration as 1 / R."""
    rates = [100.0, 300.0, 1000.0, 3000.0]
    T = [smooth(fig2, rate=R, knots=16, reference=fig2_bang).duration for R in rates]
    assert all(a > b for a, b in zip(T, T[1:]))
    for R, d in zip(rates, T):
        exact = closed_form(R)[0]
        assert exact * (1 - 1e-6) <= d < 1.02 * exact
    assert closed_form(1e6)[0] / fig2_bang.duration - 1 < 2e-4


@pytest.mark.parametrize("free_ends", [False, True], ids=["static-ends", "free-ends"])
def test_gap_to_bang_bang_against_R_over_R0(fig2, fig2_bang, free_ends):
    """R_0 = f_y / T_bb (a full-range swing in the bang-bang time; every R > 0 is feasible here,
    so there is no smallest feasible bound). The gap to bang-bang falls monotonically in R and
    follows the closed forms within 0.2 %. At 100 R_0 it is below 0.5 % with free ends
    (O((R_0 / R)^2)); with static ends the exact gap is R_0 / (2 R) + O((R_0 / R)^2) = 0.501 %:
    the 0.5 % of issue 11 is then missed by the true optimum itself, not by the method."""
    R0 = rate_scale(make_setup(fig2, 1.0, free_ends), fig2_bang.duration)
    assert R0 == pytest.approx(100.0 / fig2_bang.duration)
    gaps = []
    for ratio in (1.0, 10.0, 100.0):
        r = smooth(fig2, rate=ratio * R0, reference=fig2_bang, free_ends=free_ends, knots=40 if free_ends else None)
        assert r.ok, r.message
        assert r.extra["rate_over_scale"] == pytest.approx(ratio)
        exact = closed_form(ratio * R0, free_ends=free_ends)[0]
        assert exact * (1 - 1e-6) <= r.duration < exact * (1 + 2e-3)  # K = 80: 0.11 % at 100 R_0, static ends
        gaps.append(r.duration / fig2_bang.duration - 1)
    assert gaps[0] > gaps[1] > gaps[2] > 0
    exact_gap = closed_form(100 * R0, free_ends=free_ends)[0] / fig2_bang.duration - 1
    if free_ends:
        assert gaps[2] < 5e-3 and exact_gap < 1e-4
    else:
        assert 5e-3 < exact_gap < 5.05e-3  # and gaps[2] is within 0.2 % of it (asserted above)


def test_doubling_K_at_the_default_changes_the_duration_by_under_0_1_percent(two_link, two_link_defaults):
    """Default problem, R = 1000 N/s: K = 80 (default) against K = 160."""
    bang, sp, _ = two_link_defaults
    fine = smooth(two_link, rate=R_SAT, knots=160, reference=bang)
    assert sp.extra["knots"] == 80 and fine.ok
    assert abs(fine.duration / sp.duration - 1) < 1e-3


def test_free_ends_is_faster_and_starts_off_static(fig2, fig2_bang):
    fixed = smooth(fig2, rate=R_SAT, knots=12, reference=fig2_bang)
    free = smooth(fig2, rate=R_SAT, knots=12, reference=fig2_bang, free_ends=True)
    assert free.ok and free.duration < fixed.duration
    assert free.duration > fig2_bang.duration * (1 - 1e-3)


# ----------------------------------------------------------------------------- spec, errors, CLI

def _spec_file(problems_dir_module, tmp_path, name, **changes):
    data = yaml.safe_load((problems_dir_module / f"{name}.yaml").read_text())
    for k, v in changes.items():
        if k == "limits":
            data.setdefault("limits", {}).update(v)
        else:
            data[k] = v
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_spec_rate_limits(problems_dir_module, tmp_path):
    from tot.spec import SpecError

    p = Problem.from_file(_spec_file(problems_dir_module, tmp_path, "fig2_system1",
                                     limits={"tension_rate": [1000, 500], "tau_rate": 80}))
    st = make_setup(p)
    assert st.rate.tolist() == [1000, 500] and st.tau_rate.tolist() == [80]
    assert make_setup(p, rate=300).rate.tolist() == [300, 300]  # --rate overrides the spec
    with pytest.raises(SpecError, match="tension_rate"):
        Problem.from_file(_spec_file(problems_dir_module, tmp_path, "fig2_system1", limits={"tension_rate": [1, 2, 3]}))
    with pytest.raises(SpecError, match="no rate bound"):
        make_setup(Problem.from_file(problems_dir_module / "fig2_system1.yaml"))


def test_margin_that_leaves_no_room_names_tendon_and_s(problems_dir_module, tmp_path, capsys):
    """Plant 1's least-squares rest tensions go down to ~30 N: a margin of 0.3 (box 35..65 N)
    cannot hold the robot still, so no rate bound can be met: exit 1 naming tendon and s."""
    path = _spec_file(problems_dir_module, tmp_path, "plant1", margin=0.3)
    r = smooth(Problem.from_file(path), rate=100.0)
    assert r.status == Status.INFEASIBLE and r.fail_s is not None
    assert "tendon t" in r.message and "s = " in r.message
    rc = main(["smooth", str(path), "--tension-rate", "100", "--out", str(tmp_path / "o"), "--no-plots"])
    assert rc == 1
    cap = capsys.readouterr()
    assert "tendon t" in cap.err  # a failure line goes to stderr (as tot solve's), the table to stdout


def test_rate_too_small_to_stop_from_a_moving_start_names_tendon_and_s(problems_dir_module, tmp_path, capsys):
    """fig2_system1 entering at sdot = 3 (4.7 rad/s) must stop within 90 degrees: with
    R = 1 N/s the torque cannot build up in time (IPOPT's local infeasibility verdict): exit 1,
    the message names the tendon whose rate bound fails and s."""
    path = _spec_file(problems_dir_module, tmp_path, "fig2_system1", sdot_start=3.0)
    rc = main(["smooth", str(path), "--tension-rate", "1", "--knots", "12", "--out", str(tmp_path / "o"), "--no-plots"])
    assert rc == 1
    cap = capsys.readouterr()
    out = cap.err  # the failure line on stderr (as tot solve's); the table (status infeasible) on stdout
    assert "infeasible" in out and "tension rate of t" in out and "s = " in out and "infeasible" in cap.out


def test_cli_smooth_writes_json_samples_plots_and_tradeoff(problems_dir_module, tmp_path):
    spec = str(problems_dir_module / "fig2_system1.yaml")
    out = tmp_path / "one"
    rc = main(["smooth", spec, "--tension-rate", "1000", "--knots", "10", "--out", str(out), "--json", str(tmp_path / "s.json")])
    assert rc == 0
    d = json.loads((tmp_path / "s.json").read_text())
    for key in ("duration", "bang_bang_duration", "max_rate", "max_violation", "method", "knots", "certificate"):
        assert key in d, key
    assert d["method"] == "spline" and d["knots"] == 10 and d["certificate"]["ok"]
    z = np.load(out / "samples_smooth-spline.npz")
    assert {"s", "time", "tensions", "tension_rates", "qdot"} <= set(z.files)
    for png in ("smooth_tensions.png", "smooth_phase_plane.png", "tension_rates.png"):
        assert (out / png).stat().st_size > 1000
    rc = main(["smooth", spec, "--tension-rate", "500,4000", "--knots", "8", "--out", str(tmp_path / "two"), "--no-plots"])
    assert rc == 0
    lines = (tmp_path / "two" / "smooth_tradeoff.csv").read_text().splitlines()
    assert lines[0].startswith("rate,duration") and len(lines) == 3
    assert main(["smooth", spec, "--tension-rate", "-3"]) == 2
