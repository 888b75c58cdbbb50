"""Structural diagnosis (issue 24): the cone of G's columns per generalized direction, the
prestress, and the pre-check / `tot solve` / `tot saturation` / `tot model` messages for a
3-link arm with 6 tendons whose joint 3 tendons both pull the same way (the issue's misleading
"static saturation S = 1.022" case) against a good design."""
import json
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from scipy.optimize import nnls

from tot.cli import main
from tot.errors import InfeasibleError
from tot.feasibility import precheck, structural_error
from tot.model.diagnose import diagnose
from tot.problem import Problem
from tot.spec import parse_spec


def arm3(bad: bool, gravity=(0.0, 0.0, 0.0)) -> dict:
    """Tendons t1, t2 base -> l1; t3, t4 l1 -> l2; t5, t6 l2 -> l3, on opposite sides of the
    bars, or (bad) both on the left of l3: joint 3 can then only be pulled one way."""
    l3 = {"pl": [0.12, 0.03, 0], "pr": [0.08, 0.05, 0] if bad else [0.12, -0.03, 0]}
    return {
        "name": "arm3_bad" if bad else "arm3", "gravity": list(gravity),
        "bodies": [{"type": "chain", "name": "arm", "base": [0, 0, 0], "planar": True, "bars": [
            {"name": "l1", "length": 0.4, "mass": 1.0,
             "points": {"pl": [0.2, 0.0, 0], "dl": [0.35, 0.04, 0], "dr": [0.35, -0.04, 0]}},
            {"name": "l2", "length": 0.35, "mass": 0.8,
             "points": {"pl": [0.12, 0.04, 0], "pr": [0.12, -0.04, 0], "dl": [0.3, 0.03, 0], "dr": [0.3, -0.03, 0]}},
            {"name": "l3", "length": 0.3, "mass": 0.5, "points": l3}]}],
        "anchors": [{"name": "up", "position": [0, 0.12, 0]}, {"name": "down", "position": [0, -0.12, 0]}],
        "tendon_defaults": {"f_y": 200},
        "tendons": [{"name": "t1", "nodes": ["up", "arm.l1.pl"]}, {"name": "t2", "nodes": ["down", "arm.l1.pl"]},
                    {"name": "t3", "nodes": ["arm.l1.dl", "arm.l2.pl"]},
                    {"name": "t4", "nodes": ["arm.l1.dr", "arm.l2.pr"]},
                    {"name": "t5", "nodes": ["arm.l2.dl", "arm.l3.pl"]},
                    {"name": "t6", "nodes": ["arm.l2.dl" if bad else "arm.l2.dr", "arm.l3.pr"]}],
        "path": {"type": "waypoints", "q": [[0.0, 0.2, 0.4], [0.6, 0.9, 1.2]]},
        "margin": 0.9,
    }


def _nnls_residual(G, e):
    """An independent oracle for 'e is in the cone of G's columns': min ||G t - e||, t >= 0."""
    return nnls(G / np.max(np.abs(G)), e)[1]


@pytest.mark.parametrize("bad", [False, True])
def test_directions_against_nnls(bad):
    p = Problem.from_spec(parse_spec(arm3(bad)))
    for s in (0.0, 0.5, 1.0):
        G = p.coeffs(np.array([s])).G[0]
        st = diagnose(p.model, G, p.margin)
        for i, d in enumerate(st.directions):
            e = np.eye(3)[i]
            assert d.positive == (_nnls_residual(G, e) < 1e-9), (s, d)
            assert d.negative == (_nnls_residual(G, -e) < 1e-9), (s, d)
        if bad:
            (d,) = st.one_way
            assert (d.coord, d.positive, d.negative, d.tendons, d.one_sign) == \
                ("arm.l3.theta", True, False, ("t5", "t6"), 1)
            assert not st.prestress and st.S0 == pytest.approx(1.0) and st.slack == ("t5", "t6")
        else:
            assert st.one_way == [] and st.prestress and st.S0 < 0.5 and st.slack == ()


def test_a_cone_miss_with_mixed_row_signs():
    # columns (1, 1), (-1, -1), (0, 1): every row has both signs, yet G t = (a - b, a - b + c)
    # reaches +e_1 and -e_2 only with c = -1 < 0
    G = np.array([[1.0, -1.0, 0.0], [1.0, -1.0, 1.0]])
    model = SimpleNamespace(tendon_names=("a", "b", "c"), coords=("x", "y"), t_min=np.zeros(3),
                            t_max=np.ones(3), spec=SimpleNamespace(bodies=[]))
    st = diagnose(model, G)
    assert [(d.coord, d.positive, d.negative, d.one_sign) for d in st.directions] == \
        [("x", False, True, 0), ("y", True, False, 0)]
    for e, inside in (([1.0, 0], False), ([-1.0, 0], True), ([0, 1.0], True), ([0, -1.0], False)):
        assert (_nnls_residual(G, np.array(e)) < 1e-9) == inside
    assert st.slack == ("c",) and not st.prestress  # G t = 0 forces t_c = 0 (t_a = t_b is free)


@pytest.mark.parametrize("gravity", [(0.0, 0.0, 0.0), (0.0, -9.81, 0.0)])
def test_precheck_names_the_joint_instead_of_a_saturation_figure(gravity):
    p = Problem.from_spec(parse_spec(arm3(True, gravity)))
    with pytest.raises(InfeasibleError) as err:
        precheck(p)
    msg = str(err.value)
    assert "joint arm.l3 (arm.l3.theta): its tendons (t5, t6) all pull one way" in msg, msg
    assert "static saturation" not in msg and "\n" not in msg
    assert structural_error(p) is not None and str(structural_error(p)) == msg


def test_good_design_passes_and_solves_certified():
    p = Problem.from_spec(parse_spec(arm3(False, (0.0, -9.81, 0.0))))
    precheck(p)
    assert structural_error(p) is None
    from tot.solvers.base import get_solver

    r = get_solver("reachability").solve(p, grid=100)
    assert r.status.value == "optimal" and r.certificate.ok, r.message


def test_cli_solve_saturation_model(tmp_path, capsys):
    bad, good = tmp_path / "bad.yaml", tmp_path / "good.yaml"
    bad.write_text(yaml.safe_dump(arm3(True)))
    good.write_text(yaml.safe_dump(arm3(False)))
    assert main(["saturation", str(bad), "--out", str(tmp_path / "sat"), "--points", "11"]) == 1
    err = capsys.readouterr().err
    assert "joint arm.l3" in err and "all pull one way" in err and "at s = 1" in err, err
    assert not (tmp_path / "sat").exists()  # nothing half-written
    assert main(["solve", str(bad), "--solver", "reachability", "--grid", "50", "--out", str(tmp_path / "sol"),
                 "--no-plots"]) == 1
    summary = json.loads((tmp_path / "sol" / "summary.json").read_text())
    (r,) = summary["results"]
    assert r["status"] == "infeasible" and "joint arm.l3" in r["message"] and "at s = 1" in r["message"]
    capsys.readouterr()
    assert main(["saturation", str(good), "--out", str(tmp_path / "sat0"), "--points", "11"]) == 0
    assert main(["model", str(bad), "--json", str(tmp_path / "m.json")]) == 0
    out = capsys.readouterr().out
    assert "all pull one way" in out and "slack in every" in out
    st = json.loads((tmp_path / "m.json").read_text())["structure"]
    assert st["prestress"] == {"exists": False, "S0": pytest.approx(1.0), "slack": ["t5", "t6"], "needed": True}
    assert [d["coord"] for d in st["directions"] if not (d["positive"] and d["negative"])] == ["arm.l3.theta"]
