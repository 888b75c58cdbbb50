"""Result.trajectory(): consistent with the certified samples; uniform resampling; export."""
import json

import numpy as np
import pytest

import tot
from tot.cli import main
from tot.trajectory import read_csv, read_json

FIELDS = ("s", "sdot", "q", "qdot", "qddot", "tensions", "saturation")


def _close(a, b, tol=1e-12):
    """|a - b| <= tol relative to the magnitude of the samples."""
    scale = max(1.0, float(np.max(np.abs(b)))) if np.size(b) else 1.0
    return float(np.max(np.abs(a - b))) <= tol * scale if np.size(b) else True


@pytest.fixture(scope="module")
def pulley(problems_dir_module):
    p = tot.Problem.from_file(problems_dir_module / "two_link_pulley.yaml")
    return p, tot.solve(p, solver="collocation", grid=60)


@pytest.fixture(scope="module")
def problems_dir_module():
    from pathlib import Path

    return Path(__file__).resolve().parent.parent / "problems"


def test_matches_samples_at_nodes(pulley):
    p, res = pulley
    assert res.ok
    traj = res.trajectory()
    at = traj(res.time)
    for f in FIELDS:
        assert _close(getattr(at, f), getattr(res, f)), f
    # left limits at the nodes: the previous segment's acceleration, same position and speed
    left = traj(res.time[1:], side="left")
    assert _close(left.q, res.q[1:]) and _close(left.sdot, res.sdot[1:])
    assert _close(left.qddot[:, 0], p.path(res.s[1:], 1)[:, 0] * res.sddot_end + p.path(res.s[1:], 2)[:, 0] * res.sdot[1:] ** 2, 1e-9)


@pytest.mark.parametrize("solver", ["integrator", "reachability"])
def test_free_allocation_nodes_and_kinematics(problems_dir_module, solver):
    p = tot.Problem.from_file(problems_dir_module / "fig2_system2.yaml").replace(allocation="free")
    res = tot.solve(p, solver=solver, grid=40)
    traj = res.trajectory()
    at = traj(res.time)
    for f in FIELDS:
        assert _close(getattr(at, f), getattr(res, f)), f
    # s(t) piecewise quadratic: sdot = ds/dt and sddot = dsdot/dt inside a segment
    k = len(res.time) // 2
    t0, t1 = res.time[k], res.time[k + 1]
    tt = np.linspace(t0, t1, 7)[1:-1]
    h = 1e-7
    sm = traj(tt)
    np.testing.assert_allclose((traj.s(tt + h) - traj.s(tt - h)) / (2 * h), sm.sdot, rtol=1e-6)
    np.testing.assert_allclose((traj.sdot(tt + h) - traj.sdot(tt - h)) / (2 * h), sm.sddot, rtol=1e-5)
    # the trajectory between the nodes is what the certificate checked: inside the box
    lo, hi = p.tension_box()
    dense = traj(np.linspace(0, traj.duration, 301))
    assert np.all(dense.tensions >= lo - 1e-6) and np.all(dense.tensions <= hi + 1e-6)


def test_resample_uniform_and_both_sides(pulley):
    _, res = pulley
    traj = res.trajectory()
    smp = traj.resample(dt=0.01)
    assert np.allclose(np.diff(smp.t[:-1]), 0.01) and smp.t[-1] == pytest.approx(traj.duration)
    assert smp.s[0] == 0.0 and smp.s[-1] == pytest.approx(1.0)
    assert len(traj.resample()) == len(res.time)
    both = traj.both_sides()
    assert len(both) == 2 * len(res.time) - 2 and np.all(np.diff(both.t) >= 0)
    interp = res.trajectory(tensions="interp")(res.time)
    assert _close(interp.tensions, res.tensions)
    with pytest.raises(ValueError):
        traj.resample(dt=-1.0)


def test_export_round_trip(tmp_path, problems_dir_module, capsys):
    spec = str(problems_dir_module / "fig2_system2.yaml")
    rc = main(["solve", spec, "--solver", "reachability", "--grid", "40", "--out", str(tmp_path),
               "--no-plots", "--export", "csv", "--dt", "0.002"])
    assert rc == 0
    data, units = read_csv(tmp_path / "trajectory_reachability.csv")
    header = (tmp_path / "trajectory_reachability.csv").read_text().splitlines()[0]
    assert header.startswith("t [s],s [1],sdot [1/s],sddot [1/s^2],q:")
    assert units["t"] == "s" and any(u == "N" for k, u in units.items() if k.startswith("tension:"))
    p = tot.Problem.from_file(spec)
    res = tot.load_result(tmp_path, "reachability")
    ref = res.trajectory(p).resample(dt=0.002)
    for name, (unit, values) in ref.columns().items():
        np.testing.assert_array_equal(data[name], values)  # repr() floats: exact round trip
        assert units[name] == unit
    rc = main(["solve", spec, "--solver", "reachability", "--grid", "40", "--out", str(tmp_path),
               "--no-plots", "--export", "json"])
    assert rc == 0
    jd, ju = read_json(tmp_path / "trajectory_reachability.json")
    meta = json.loads((tmp_path / "trajectory_reachability.json").read_text())["meta"]
    assert meta["solver"] == "reachability" and len(jd["t"]) == 41
    assert ju == {k: u for k, (u, _) in ref.columns().items()}
    assert main(["solve", spec, "--dt", "0.01", "--out", str(tmp_path)]) == 2  # --dt needs --export


def test_hermite_profile_trajectory(problems_dir_module):
    """A profile with a at the start and a_end at the end of every segment (b a Hermite cubic):
    the trajectory reproduces the node times, the samples and the tensions recomputed at the
    nodes (both sides: a_k to the right, a_end_k-1 to the left), and s(t) inverts the exact
    time: sdot = ds/dt, sddot = dsdot/dt inside a segment."""
    from tot.certify import finish
    from tot.result import Profile, Status
    from tot.solvers.base import get_solver

    p = tot.Problem.from_file(problems_dir_module / "fig2_system2.yaml")
    grid = get_solver("reachability").profile(p, 40)
    a = np.diff(grid.b) / (2 * np.diff(grid.s))
    a_node = np.concatenate([[a[0]], 0.5 * (a[:-1] + a[1:]), [a[-1]]])  # a smooth a at the nodes
    prof = Profile(grid.s, grid.b, a=a_node[:-1], a_end=a_node[1:])
    assert np.all(prof.curved)
    res = finish(p, "hermite", 40, prof, 0.0)
    res.status = Status.OPTIMAL  # whatever its certificate says: the trajectory is the point here
    res.problem = p
    assert np.array_equal(res.sddot_end, a_node[1:])
    assert res.time[-1] == res.duration and abs(res.duration - prof.duration) <= 1e-15 * prof.duration  # cumsum vs sum
    traj = res.trajectory()
    at = traj(res.time)
    np.testing.assert_array_equal(at.s, res.s)
    for f in FIELDS:
        assert _close(getattr(at, f), getattr(res, f)), f
    left = traj(res.time[1:], side="left")
    np.testing.assert_array_equal(left.sddot, res.sddot_end)
    assert _close(left.sdot, res.sdot[1:])
    # the time from the node is the quadrature's: t(s) by scipy on the cubic, s(t) its inverse
    from scipy.integrate import quad

    k = 17
    tt = np.linspace(res.time[k], res.time[k + 1], 9)[1:-1]
    st = traj(tt)
    h_, b0, b1 = res.s[k + 1] - res.s[k], res.sdot[k] ** 2, res.sdot[k + 1] ** 2
    M = np.array([[1, 0, 0, 0], [1, 1, 1, 1], [0, 1, 0, 0], [0, 1, 2, 3]], dtype=float)
    c = np.linalg.solve(M, [b0, b1, 2 * a_node[k] * h_, 2 * a_node[k + 1] * h_])
    bu = np.polynomial.Polynomial(c)
    for t, s in zip(tt, st.s):
        u = (s - res.s[k]) / h_
        t_ref = res.time[k] + h_ * quad(lambda x: 1 / np.sqrt(bu(x)), 0, u, epsabs=0, epsrel=1e-13)[0]
        assert abs(t_ref - t) < 1e-12 * res.duration
    np.testing.assert_allclose(st.sdot ** 2, bu((st.s - res.s[k]) / h_), rtol=1e-12)
    e = 1e-6
    np.testing.assert_allclose((traj.s(tt + e) - traj.s(tt - e)) / (2 * e), st.sdot, rtol=1e-7)
    np.testing.assert_allclose((traj.sdot(tt + e) - traj.sdot(tt - e)) / (2 * e), st.sddot, rtol=1e-5)
