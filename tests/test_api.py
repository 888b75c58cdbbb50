"""The public Python API: lazy exports, short reprs, option checking, validated replace."""
import subprocess
import sys

import pytest

import tot
from tot.errors import SpecError


def test_import_is_light_and_exports_all():
    code = ("import sys, tot; heavy = [m for m in ('numpy', 'casadi', 'matplotlib', 'scipy') if m in sys.modules];"
            "assert not heavy, heavy; assert 'Problem' in tot.__all__ and 'solve' in dir(tot); print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    for name in tot.__all__:
        assert getattr(tot, name) is not None
    with pytest.raises(AttributeError):
        tot.no_such_name


@pytest.fixture(scope="module")
def fig2():
    return tot.Problem.from_file(tot.load_spec.__globals__["default_spec_path"]().parent / "fig2_system2.yaml")


def test_solve_repr_and_options(fig2):
    assert repr(fig2).startswith("Problem('fig2_system2': n = 1, m = ")
    res = tot.solve(fig2, solver="reachability", grid=50)
    r = repr(res)
    assert len(r) < 300 and "optimal" in r and "T = " in r and "certified" in r
    assert repr(res.certificate).startswith("Certificate(ok")
    assert res.problem is fig2
    with pytest.raises(TypeError, match="valid options: table, rtol"):
        tot.solve(fig2, solver="integrator", grid=50, tabel=10)
    with pytest.raises(TypeError, match="unknown option 'tol'"):
        tot.get_solver("reachability").solve(fig2, grid=50, tol=1e-3)
    assert "tol" in tot.solve_options("collocation")
    with pytest.raises(ValueError):
        tot.solve(fig2, grid=1)


def test_replace_validated_like_a_spec(fig2):
    with pytest.raises(SpecError, match="margin"):
        fig2.replace(margin=2.0)
    with pytest.raises(SpecError, match="allocation"):
        fig2.replace(allocation="fastest")
    with pytest.raises(SpecError, match="unknown key 'marginn'; valid keys"):
        fig2.replace(marginn=0.5)
    with pytest.raises(SpecError, match="limits.qdot"):
        fig2.replace(qdot_max=-1.0)
    p = fig2.replace(margin=0.5, allocation="minmax", qdot_max=3.0)
    assert p.margin == 0.5 and p.allocation == "minmax" and p.qdot_max.tolist() == [3.0]
    # same plant and path: nothing rebuilt (the model's compiled functions and caches are shared;
    # the model carries the new spec)
    assert p.model._maps is fig2.model._maps and p.model.spec == p.spec and p.path is fig2.path
    assert fig2.margin != 0.5  # the original is untouched
