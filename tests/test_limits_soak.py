"""Issue 29: bounded time and memory for big inputs, no internal error on any input, a soak test."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from tot.model import build_model
from tot.spec import parse_spec


def chain_spec(nb: int, planar: bool = False) -> dict:
    per = 1 if planar else 2
    return {"name": f"chain{nb}", "gravity": [0, 0, -9.81],
            "bodies": [{"type": "chain", "name": "c", "base": [0, 0, 0], "planar": planar,
                        "bars": [{"name": f"b{i}", "length": 0.5 + 0.01 * i, "mass": 1.0 + 0.1 * i}
                                 for i in range(nb)]}],
            "anchors": [{"name": "A", "position": [1, 1, 1]}], "tendon_defaults": {"f_y": 100},
            "tendons": [{"name": f"t{i}", "nodes": ["A", f"c.b{i}.tip"]} for i in range(nb)],
            "path": {"type": "waypoints", "q": [[0.1] * (per * nb), [0.3] * (per * nb)]}}


def tendon_spec(m: int) -> dict:
    d = chain_spec(2, planar=True)
    d["anchors"] = [{"name": f"A{k}", "position": [math.cos(k), math.sin(k), 0.0]} for k in range(m)]
    d["tendons"] = [{"name": f"t{k}", "nodes": [f"A{k}", f"c.b{k % 2}.tip"]} for k in range(m)]
    return d


def _oracle_M_V(spec, q, qdot):
    """M as the Hessian of the expanded kinetic energy and V by the Christoffel symbols (eq. 6-7),
    the textbook derivation the model used before (independent of M = J^T J)."""
    import casadi as ca

    from tot.model.bodies import build_body, kinetic_energy

    n = len(q)
    qs, qds = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    K, k = ca.SX(0), 0
    for b in spec.bodies:
        K += kinetic_energy(build_body(b, qs[k:k + b.n_coords]), qs, qds)
        k += b.n_coords
    M = ca.hessian(K, qds)[0]
    Jmq = ca.jacobian(M @ qds, qs)
    V = 0.5 * (ca.jtimes(M, qs, qds) + Jmq - Jmq.T)
    f = ca.Function("o", [qs, qds], [M, V])
    return (np.asarray(x) for x in f(q, qdot))


@pytest.mark.parametrize("d", [chain_spec(3), chain_spec(4, planar=True), "plant1"])
def test_M_V_from_jacobians_match_hessian_and_christoffel(d, rng):
    from tot.spec import load_spec
    from pathlib import Path

    spec = load_spec(Path(__file__).parent.parent / "problems" / "plant1.yaml") if d == "plant1" else parse_spec(d)
    model = build_model(spec)
    for _ in range(3):
        q, qdot = rng.normal(size=model.n), rng.normal(size=model.n)
        M0, V0 = _oracle_M_V(spec, q, qdot)
        np.testing.assert_allclose(model.eval("M", q), M0, atol=1e-12, rtol=1e-12)
        np.testing.assert_allclose(model.eval("V", q, qdot), V0, atol=1e-12, rtol=1e-12)
        qdd = rng.normal(size=model.n)
        tau = np.asarray(model.inverse_dynamics(q, qdot, qdd)[0]).ravel()
        np.testing.assert_allclose(tau, M0 @ qdd + V0 @ qdot + model.eval("g", q), atol=1e-11)
        m_s, c_s = (np.asarray(x).ravel() for x in model.path_coeffs(q, qdot, qdd)[:2])
        np.testing.assert_allclose(m_s, M0 @ qdot, atol=1e-12)
        np.testing.assert_allclose(c_s, M0 @ qdd + V0 @ qdot, atol=1e-11)


def test_model_building_scales_at_most_quadratically():
    """path_coeffs (what every solver evaluates) has O(n^2) instructions: doubling the bars at most
    4x (measured 3.8x from 50 to 100 bars), and a 30-bar chain builds in seconds (measured 0.9 s
    CPU for 50 bars; the bound leaves 10x)."""
    sizes = {}
    for nb in (10, 20):
        c0 = time.process_time()
        model = build_model(parse_spec(chain_spec(nb)))
        sizes[nb] = model.path_coeffs.n_instructions()
        assert time.process_time() - c0 < 5.0
    assert sizes[20] / sizes[10] < 4.5
    c0 = time.process_time()
    model = build_model(parse_spec(chain_spec(30)))
    assert model.n == 60 and time.process_time() - c0 < 10.0


def test_two_thousand_tendons_build_in_seconds():
    c0 = time.process_time()
    model = build_model(parse_spec(tendon_spec(2000)))
    G = model.eval("G", np.array([0.2, 0.4]))
    assert G.shape == (2, 2000) and np.all(np.isfinite(G))
    assert time.process_time() - c0 < 15.0  # measured 1.2 s CPU


# ----------------------------------------------------------------------------- names, parse limits

@pytest.mark.parametrize("where, name, ok", [
    ("name", "n" * 64, True), ("name", "a-b_c.D9", True), ("name", "n" * 65, False),
    ("name", "../x", False), ("name", "a\0b", False), ("name", "", False), ("name", "with space", False),
    ("bodies.0.name", "c/d", False), ("bodies.0.bars.1.name", "b 1", False),
    ("anchors.0.name", "A\n", False), ("tendons.2.name", "t" * 100, False)])
def test_names_are_checked_at_validation(where, name, ok):
    from tot.errors import SpecError

    d = chain_spec(3, planar=True)
    obj, *path = where.split(".")
    target = d
    if path:
        target = d[obj][int(path[0])] if len(path) == 2 else d[obj][int(path[0])]["bars"][int(path[2])]
    target["name"] = name
    if where.startswith("bodies.0.name"):  # node names follow the body name
        d["tendons"] = [{"name": f"t{i}", "nodes": ["A", f"{name}.b{i}.tip"]} for i in range(3)]
    if ok:
        assert parse_spec(d).name == name
        return
    with pytest.raises(SpecError) as e:
        parse_spec(d)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"{where}: a name is 1 to 64 characters of A-Za-z0-9_.-")


@pytest.mark.parametrize("text", [
    "name: x\nvals: [" + ",".join(["1"] * 3_900_000) + "]\n",  # 7.4 MB flow list (was 133 s, 750 MB)
    "name: x\nvals:\n" + "- 1.5\n" * 1_300_000,  # block list
    "name: x\n" + "".join(f"{i:x}:\n" for i in range(1_050_000)),  # block mapping (null values)
    "name: x\nv: [" + ",".join(["1"] * 450_000) + "]\n"
    + "".join(f"{i:x}:\t1\n" for i in range(600_000)),  # 'key:<tab>value' lines (were not counted)
    "name: x\n" + "".join(f"? {i:x}\n" for i in range(1_000_001)),  # explicit keys
])
def test_value_limit_is_enforced_on_the_text_in_under_a_second(tmp_path, text):
    from tot.errors import SpecError
    from tot.spec import MAX_FILE_BYTES, load_spec

    f = tmp_path / "big.yaml"
    f.write_text(text)
    assert f.stat().st_size < MAX_FILE_BYTES
    c0 = time.process_time()
    with pytest.raises(SpecError, match="more than 1,000,000 values"):
        load_spec(f)
    assert time.process_time() - c0 < 1.5  # measured 0.05-0.3 s on a loaded 2-core machine


def test_value_prescan_accepts_the_shipped_specs():
    from pathlib import Path

    from tot.spec import load_spec

    for f in sorted((Path(__file__).parent.parent / "problems").glob("*.yaml")):
        load_spec(f)


# ----------------------------------------------------------------------------- no internal errors

def _task_spec(nb: int, r: list[str], q_seed: list[float]) -> dict:
    return {"name": "task", "gravity": [0, -9.81, 0],
            "bodies": [{"type": "chain", "name": "c", "base": [0, 0, 0], "planar": True,
                        "bars": [{"name": f"b{i}", "length": 1.0, "mass": 1.0} for i in range(nb)]}],
            "anchors": [{"name": "A", "position": [1, 1, 0]}], "tendon_defaults": {"f_y": 100},
            "tendons": [{"name": "t0", "nodes": ["A", f"c.b{nb - 1}.tip"]}],
            "path": {"type": "task", "node": f"c.b{nb - 1}.tip", "r": r, "q_seed": q_seed}}


@pytest.mark.parametrize("nb, r, seed, rc, words", [
    (2, ["1.2+0.1*s", "asin(1.0000001-s)"], [0.0, 1.0], 2, "path.r: r(s) is not finite at s = 0"),  # was SVD did not converge
    (2, ["1.0+0.5*s", "0.5+0.2*asin(2*s-1)"], [0.0, 1.0], 2, "path.r: the derivatives of r(s) are not finite at s = 0"),
    (2, ["1.2+asin(s*1.2)", "0.5"], [0.0, 1.0], 1, "path.r: task path leaves the workspace near s = 0.56"),
    (1, ["cos(0.3+0.5*s)"], [0.3], 0, None),  # a 1 x 1 r_q (was: Last 2 dimensions of the array must be square)
])
def test_task_path_failures_name_the_key_and_s(tmp_path, capsys, nb, r, seed, rc, words):
    import yaml

    from tot.cli import main

    f = tmp_path / "t.yaml"
    f.write_text(yaml.safe_dump(_task_spec(nb, r, seed)))
    assert main(["model", str(f)]) == rc
    err = capsys.readouterr().err
    if words:
        assert err.count("\n") == 1 and words in err and "internal error" not in err, err


def test_one_dof_task_path_matches_the_closed_form():
    """x of the tip = cos(theta) = cos(0.3 + 0.5 s): theta(s) = 0.3 + 0.5 s, theta' = 0.5, theta'' = 0."""
    from tot.problem import Problem

    p = Problem.from_spec(parse_spec(_task_spec(1, ["cos(0.3+0.5*s)"], [0.3])))
    s = np.linspace(0, 1, 11)
    np.testing.assert_allclose(p.path(s, 0)[:, 0], 0.3 + 0.5 * s, atol=1e-10)
    np.testing.assert_allclose(p.path(s, 1)[:, 0], 0.5, atol=1e-9)
    np.testing.assert_allclose(p.path(s, 2)[:, 0], 0.0, atol=1e-8)


# ----------------------------------------------------------------------------- soak

SOAK_BASES = ("fig2_system1", "fig2_system2", "plant1", "singular_switch", "two_link_pulley",
              "three_link_redundant")
HOSTILE = [0, -1, 1e6, -1e6, 1e-12, 1e7, 10**40, 0.5, 2, "x", None, [], {}, [1, 2], True, "nan", "1e999",
           "../x", "n" * 80, "a\0b", "sin(s", "asin(2*s)", "1/(s-0.5)", "s**2", "exp(1e3*s)"]


def _leaves(x, path=()):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _leaves(v, path + (i,))
    yield path


def _mutate(d, rng):
    import copy

    d = copy.deepcopy(d)
    for _ in range(int(rng.integers(1, 4))):
        paths = [p for p in _leaves(d) if p]
        p = paths[int(rng.integers(len(paths)))]
        parent = d
        for k in p[:-1]:
            parent = parent[k]
        op = rng.integers(4)
        if op == 0:
            parent[p[-1]] = copy.deepcopy(HOSTILE[int(rng.integers(len(HOSTILE)))])
        elif op == 1 and isinstance(parent, dict):
            del parent[p[-1]]
        elif op == 2 and isinstance(parent, list):
            parent.append(copy.deepcopy(parent[int(rng.integers(len(parent)))]))
        elif isinstance(parent[p[-1]], (int, float)) and not isinstance(parent[p[-1]], bool):
            parent[p[-1]] = parent[p[-1]] * float(rng.choice([-1.0, 0.0, 1e-6, 1.5, 1e5]))
    return d


def _soak_specs(count, seed):
    import yaml

    from tot.spec import default_spec_path

    root = default_spec_path().parent
    bases = [yaml.safe_load((root / f"{b}.yaml").read_text()) for b in SOAK_BASES]
    rng = np.random.default_rng(seed)
    return [_mutate(bases[i % len(bases)], rng) for i in range(count)]


def test_soak_mutated_specs_in_process(tmp_path, capsys):
    """300 mutated specs (seeded): validation, model, a reachability solve at N = 20 and
    `tot model` each end in a result or a one-line error, within 30 s each (measured: the whole
    test about 60 s on a loaded 2-core machine)."""
    import resource

    import yaml

    from tot.api import solve
    from tot.cli import main
    from tot.errors import SpecError, TotError
    from tot.problem import Problem

    outcomes = {"ok": 0, "error": 0}
    # memory: this worker's peak may predate the soak (xdist runs other tests in it first), so the
    # bound is on what the soak adds: its peak within 1 GB of the resident size it started from
    page_kb = resource.getpagesize() // 1024
    start_kb = int(open("/proc/self/statm").read().split()[1]) * page_kb
    peak_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    for i, d in enumerate(_soak_specs(300, seed=29)):
        t0 = time.perf_counter()
        try:
            spec = parse_spec(d)
            problem = Problem.from_spec(spec)
            if problem.path is not None:
                solve(problem, "reachability", grid=20)
            outcomes["ok"] += 1
        except (SpecError, TotError) as err:  # one line per error, at most 20 (+1) lines
            assert str(err).strip() and str(err).count("\n") <= 20, (i, str(err)[:300])
            outcomes["error"] += 1
        if i % 3 == 0:  # the command, in-process: exit 0, 1 or 2, never an internal error
            f = tmp_path / f"s{i}.yaml"
            try:
                f.write_text(yaml.safe_dump(d, allow_unicode=True))
            except yaml.YAMLError:
                continue
            rc = main(["model", str(f), "-q"])
            err = capsys.readouterr().err
            assert rc in (0, 1, 2) and "internal error" not in err, (i, err[-500:])
        assert time.perf_counter() - t0 < 30, i
    assert outcomes["ok"] >= 10 and outcomes["error"] >= 100, outcomes  # the mutations reach both ends
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KB
    assert peak <= max(peak_before, start_kb + 2**20), (peak, peak_before, start_kb)  # at most 1 GB added


def _limited():
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (2**30, 2**30))  # 1 GB of address space
    resource.setrlimit(resource.RLIMIT_CPU, (30, 30))


def test_soak_mutated_specs_through_the_cli(tmp_path):
    """30 mutated specs through `tot solve` / `tot model` in a child process limited to 1 GB and
    30 s CPU: a result or a one-line error, never an internal error, a kill or a hang."""
    import subprocess
    import sys

    import yaml

    specs = _soak_specs(330, seed=2029)[300:]
    for i, d in enumerate(specs):
        f = tmp_path / f"c{i}.yaml"
        f.write_text(yaml.safe_dump(d, allow_unicode=True))
        cmd = (["model", str(f)] if i % 2 else
               ["solve", str(f), "--solver", "reachability", "--grid", "20", "--no-plots", "-q",
                "--out", str(tmp_path / f"o{i}")])
        p = subprocess.run([sys.executable, "-m", "tot", *cmd], capture_output=True, text=True,
                           timeout=60, preexec_fn=_limited)
        assert p.returncode in (0, 1, 2), (i, p.returncode, p.stderr[-500:])
        assert "internal error" not in p.stderr and "Traceback" not in p.stderr, (i, p.stderr[-500:])
        if p.returncode == 2:  # a bad spec: `tot: error: <key>: ...`, one line per error
            assert p.stderr.startswith("tot: error: "), (i, p.stderr[-300:])
        elif p.returncode == 1:  # infeasible or failed: said on stderr
            assert p.stderr.strip(), i


# ----------------------------------------------------------------------------- paths at rest at an end

def _link(bc: str, q=((0.0,), (1.0,))) -> dict:
    return {"name": "link", "gravity": [0, 0, -9.81],
            "bodies": [{"type": "chain", "name": "c", "base": [0, 0, 0], "planar": True,
                        "bars": [{"name": "b0", "length": 1.0, "mass": 1.0}]}], "limits": {"tau": 1.0},
            "path": {"type": "waypoints", "q": [list(x) for x in q], "bc": bc}}


def test_clamped_two_point_spline_is_solved_an_interior_stop_refused():
    """q' = 0 at an end is a rest condition (sdot free there: tests/test_rest_ends.py against the
    bang-bang closed form); an interior stop is refused with a one-line error naming the s."""
    import tot
    from tot.errors import SpecError
    from tot.problem import Problem

    res = tot.solve(Problem.from_spec(parse_spec(_link("clamped"))), solver="reachability", grid=100)
    assert res.ok, res.message
    with pytest.raises(SpecError, match=r"q'\(s\) = 0 at s = 0\.5"):  # 0 -> 1 -> 0: stops inside
        Problem.from_spec(parse_spec(_link("natural", ((0.0,), (1.0,), (0.0,)))))
    assert Problem.from_spec(parse_spec(_link("natural"))).path is not None


@pytest.mark.parametrize("spec, limit", [(lambda: chain_spec(101), "at most 200"),
                                         (lambda: tendon_spec(2001), "at most 2000"),
                                         (lambda: {**chain_spec(30), "tendons": tendon_spec(1000)["tendons"],
                                                   "anchors": tendon_spec(1000)["anchors"]}, "at most 50,000")])
def test_models_beyond_the_limits_are_refused_up_front(spec, limit):
    """Model building grows as n^2 in the coordinates (benchmarks/model_scaling.py, docs/limits.md):
    beyond 200 coordinates, 2000 tendons or 50,000 entries of G a one-line SpecError naming the
    limit, before any symbolic work (measured < 0.1 s; bound 5 s)."""
    from tot.errors import SpecError

    parsed = parse_spec(spec())
    c0 = time.process_time()
    with pytest.raises(SpecError, match=limit) as e:
        build_model(parsed)
    assert "\n" not in str(e.value) and time.process_time() - c0 < 5.0


# ----------------------------------------------------------------------------- meaningless paths

BIG_WAYPOINTS = r"""
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (1_500_000_000, 1_500_000_000))
from tot.cli import main
sys.exit(main(["solve", sys.argv[1], "--no-plots", "--out", sys.argv[2], "-q"]))
"""


def test_waypoints_near_1e6_are_refused_in_bounded_time_and_memory(tmp_path):
    """Issue 29: waypoints with magnitudes near 1e6 (within the spec's numeric range) took 5 GB and
    more than 400 s (the integrator's row fit bisecting panels of rows that oscillate 1e5 times).
    Now a one-line error naming the path's travel (int |q'| ds > 1000), under a 1.5 GB address
    space limit (measured: 6 s wall under load, 210 MB peak)."""
    import subprocess
    import sys
    from pathlib import Path

    import yaml

    d = yaml.safe_load((Path(__file__).parents[1] / "problems" / "two_link_pulley.yaml").read_text())
    d["path"] = {"type": "waypoints", "q": [[0.5, 0.1], [9.9e5, -9.7e5], [1.0, 2.0]]}
    spec = tmp_path / "big.yaml"
    spec.write_text(yaml.safe_dump(d))
    p = subprocess.run([sys.executable, "-c", BIG_WAYPOINTS, str(spec), str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2, p.stderr[-2000:]
    line = p.stderr.strip()
    assert "\n" not in line and "travels 1.98e+06" in line and "at most 1000" in line, line
    assert not (tmp_path / "o").exists()


def test_row_fit_work_is_bounded():
    """The integrator's row fit (tot.solvers.integrator.rowfit.RowFit) stops at MAX_PANELS panels with a
    TotError naming where, instead of bisecting to 1e-7 (up to 1e7 panels of 33 evaluations)."""
    from tot.constraints import Canonical
    from tot.solvers.integrator.rowfit import RowFit
    from tot.errors import TotError

    def evaluate(s):
        one = np.ones((len(s), 1))
        return Canonical(s, np.sin(1e6 * s)[:, None], one, -one, np.full(len(s), np.inf), ("x",))

    c0 = time.process_time()
    with pytest.raises(TotError, match="vary too fast") as e:
        RowFit(evaluate)
    assert e.value.s is not None and 0 <= e.value.s <= 1
    assert time.process_time() - c0 < 20.0  # measured ~1 s


def test_integrator_candidates_are_bounded(monkeypatch, problems_dir):
    """Two ODE curves per switch-point candidate: a path whose active constraint changes thousands
    of times (0.5 + s + 0.001 sin(2000 s): 2609 candidates) ran past 300 s; beyond MAX_CANDIDATES
    the integrator says so in one line naming an s (here with the bound lowered to 1: plant1 has 2)."""
    import tot
    import tot.solvers.integrator.solver as integ
    from tot.problem import Problem

    monkeypatch.setattr(integ, "MAX_CANDIDATES", 1)
    res = tot.solve(Problem.from_file(problems_dir / "plant1.yaml"), solver="integrator", grid=100)
    assert not res.ok and "switch-point candidates" in res.message and "\n" not in res.message
    assert res.fail_s is not None and 0 <= res.fail_s <= 1
