"""tot.kernels: the ahead-of-time extensions give numba JIT's numbers bit for bit on real
problems, run every exported kernel, keep numba out of the process, and fall back to JIT
(build failure, arguments outside a signature, TOT_KERNELS=jit) without changing a number.

The suite itself runs on JIT (tests/conftest.py); the extensions are built here once, in the
package's cache directory (content-addressed: a rebuild only after a kernel source, numba,
numpy or Python changes), about 2 minutes of one core on a fresh clone."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tot import kernels as K

ROOT = Path(__file__).resolve().parent.parent

# Solves that between them call every kernel with a signature from Python; prints one JSON line:
# a digest of every number of the results, the fallbacks, the extensions loaded, whether numba
# was imported, and (on extensions) the calls of every exported kernel.
SCRIPT = r"""
import dataclasses, hashlib, json, sys, warnings
warnings.simplefilter("ignore")
from tot import kernels as K

calls = {}
plain = K._checked


def counted(k, fast):
    f = plain(k, fast)

    def g(*a):
        calls[k.__name__] = calls.get(k.__name__, 0) + 1
        return f(*a)

    g._tot_kernel = k
    return g


K._checked = counted
import numpy as np
from tot.problem import Problem
from tot.solvers.base import get_solver

CASES = [("robot6_vel_acc", None, "reachability", {}), ("robot6_vel_acc", None, "reachability", {"scheme": "constant"}),
         ("two_link_pulley", "least_squares", "integrator", {}), ("two_link_pulley", "least_squares", "reachability", {}),
         ("plant1", None, "reachability", {}), ("fig2_system1", "minmax", "integrator", {})]
h = hashlib.sha256()
for name, alloc, solver, opts in CASES:
    p = Problem.from_file(f"{sys.argv[1]}/problems/{name}.yaml")
    if alloc:
        p = p.replace(allocation=alloc)
    r = get_solver(solver).solve(p, grid=100, **opts)
    h.update(repr((r.status.value, float(r.duration), dataclasses.asdict(r.certificate))).encode())
    for key in ("s", "sdot", "sddot", "time", "q", "qdot", "qddot", "tensions", "saturation", "mvc"):
        v = getattr(r, key, None)
        if isinstance(v, np.ndarray):
            h.update(np.ascontiguousarray(v).tobytes())
# the exported kernel these solves do not reach from Python (an infeasible constant-scheme
# problem): called directly, on the rows of a real problem. (Min-max with a null space of
# dimension > 1, _fast_minmax / _cheb, runs on numba JIT: no signature, so the process switches.)
from tot.solvers import reachability as R
p = Problem.from_file(f"{sys.argv[1]}/problems/robot6_vel_acc.yaml")
alpha, beta, gamma, ds, _ = R.stage_rows(p, np.linspace(0.0, 1.0, 101))
for out in R._forward_sets(alpha, beta, gamma, ds, 0.0):
    h.update(out.tobytes() if isinstance(out, np.ndarray) else repr(out).encode())  # every bit
print(json.dumps({"digest": h.hexdigest(), "fallbacks": K.fallbacks, "numba": "numba" in sys.modules, "calls": calls,
                  "groups": sorted(m for m, e in K._GROUPS.items() if e is not None)}))
"""


def _run(code: str, *args: str, **env) -> subprocess.CompletedProcess:
    full = {**os.environ, **env}
    for k, v in env.items():
        if v is None:
            full.pop(k)
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=900, env=full,
                          cwd=ROOT)


def _solve(**env) -> dict:
    res = _run(SCRIPT, str(ROOT), **env)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def built():
    """Every extension, built now if missing (``python -m tot.kernels``)."""
    res = subprocess.run([sys.executable, "-m", "tot.kernels"], capture_output=True, text=True, timeout=1800,
                         env={**os.environ, "TOT_KERNELS": "aot"})
    assert res.returncode == 0, res.stderr[-3000:]
    return res.stdout


def test_extensions_equal_jit_bit_for_bit(built):
    """The same solves on the extensions and on numba JIT: every number identical; the extension
    run imports no numba, falls back nowhere and calls every exported kernel."""
    aot = _solve(TOT_KERNELS="aot")
    jit = _solve(TOT_KERNELS="jit")
    assert aot["digest"] == jit["digest"]
    assert aot["fallbacks"] == [] and not aot["numba"], aot
    assert aot["groups"] == sorted(K.MODULES)
    exported = {k.__name__ for m in K.MODULES for k in _registry(m) if k.sig}
    assert set(aot["calls"]) == exported, exported - set(aot["calls"])
    assert jit["numba"] and jit["groups"] == [] and jit["calls"] == {}


def _registry(module: str):
    import importlib

    importlib.import_module(module)
    return K._REGISTRY[module]


def test_arguments_outside_the_signature_fall_back_to_jit(built):
    """A float32 array (the extension would read it as float64) or a strided one: JIT's answer,
    the same as the extension's for the float64 contiguous copy; the process switches to JIT."""
    code = r"""
import sys, numpy as np
from tot import kernels as K
from tot.constraints import phase
A, B, C = (np.random.default_rng(1).normal(size=(50, 7)) for _ in range(3))
cap = np.full(50, np.inf)
ref = phase._mvc_batch(A, B, C, cap)
ok = "numba" not in sys.modules and K.fallbacks == []
strided = np.empty((50, 14))[:, ::2]
strided[:] = A  # any layout is in _mvc_batch's signature: still the extension
same = np.array_equal(phase._mvc_batch(strided, B, C, cap), ref) and K.fallbacks == []
got = phase._mvc1(A[0], B[0], C[0], 1e300)
x = phase._mvc1(np.asarray(A[0], np.float32), B[0], C[0], 1e300)  # float32: outside the signature
print(ok, same, "numba" in sys.modules, "outside its signature" in " ".join(K.fallbacks),
      type(phase._mvc1).__name__ == "CPUDispatcher" and isinstance(float(x), float),
      np.array_equal(phase._mvc_batch(A, B, C, cap), ref))
"""
    res = _run(code, TOT_KERNELS="aot")
    assert res.stdout.split() == ["True"] * 6, res.stdout + res.stderr[-2000:]


def test_failed_build_falls_back_to_jit(monkeypatch, tmp_path):
    """The build subprocess fails (no C compiler, no numba.pycc, ...): no extension, the reason in
    ``fallbacks``, one warning."""
    monkeypatch.setenv("TOT_KERNELS_DIR", str(tmp_path))
    monkeypatch.setattr(K.subprocess, "run", lambda *a, **kw: subprocess.CompletedProcess(a, 1, "", "no compiler"))
    monkeypatch.setattr(K, "fallbacks", [])
    with pytest.warns(RuntimeWarning, match="ahead-of-time kernels unavailable"):
        assert K._build("tot.solvers.reachability", "_totk_x") is None
    assert "no compiler" in K.fallbacks[0] and not list(tmp_path.glob("*.so"))


def test_no_writable_directory_and_jit_mode(tmp_path):
    """Nowhere to build (TOT_KERNELS_DIR a file), and TOT_KERNELS=jit: both numba JIT, same numbers."""
    (tmp_path / "file").write_text("x")
    code = ("import sys, numpy as np\n"
            "from tot import kernels as K\n"
            "from tot.solvers import reachability as R\n"
            "G = np.random.default_rng(2).normal(size=(30, 9, 3)); h = np.abs(G[:, :, 0]) + 1\n"
            "out = R._backward_linear(G, h, np.full(31, np.inf), 0.0)\n"
            "print(type(R._backward_linear).__name__, 'numba' in sys.modules, out[0].sum().hex(), K.fallbacks)")
    no_dir = _run(code, TOT_KERNELS="aot", TOT_KERNELS_DIR=str(tmp_path / "file"))
    jit = _run(code, TOT_KERNELS="jit")
    a, b = no_dir.stdout.split(maxsplit=3), jit.stdout.split(maxsplit=3)
    assert a[:3] == ["CPUDispatcher", "True", b[2]] and "no writable cache directory" in a[3], no_dir.stdout + no_dir.stderr
    assert b[:2] == ["CPUDispatcher", "True"] and "TOT_KERNELS=jit" in b[3], jit.stdout + jit.stderr


def test_auto_mode_builds_in_the_background(tmp_path):
    """A missing extension in the default mode: this process runs on JIT and one detached process
    builds the extensions (stopped here: the built test covers the build)."""
    code = ("import os, signal, sys, numpy as np\n"
            "from tot import kernels as K\n"
            "from tot.constraints import phase\n"
            "v = phase._mvc1(np.ones(3), np.ones(3), -np.ones(3), 10.0)\n"
            "p = K._BACKGROUND[0]\n"
            "print(v, 'numba' in sys.modules, p.args[-1], K.fallbacks)\n"
            "os.killpg(p.pid, signal.SIGTERM)\n")
    res = _run(code, TOT_KERNELS=None, TOT_KERNELS_DIR=str(tmp_path))
    assert res.returncode == 0, res.stderr
    v, numba, arg, rest = res.stdout.split(maxsplit=3)
    assert numba == "True" and arg == "--missing" and "no ahead-of-time extension yet" in rest


def test_kernel_modules_and_cli_import_no_numba():
    code = ("import sys\n"
            "import tot.cli, tot.solvers.reachability, tot.constraints.phase, tot.allocation.minmax\n"
            "import tot.allocation._simplex, tot.solvers.integrator\n"
            "print('numba' in sys.modules)")
    res = _run(code, TOT_KERNELS=None)
    assert res.stdout.strip() == "False", res.stdout + res.stderr


def test_build_note_once(capsys):
    from tot.commands import ui

    ui.configure(quiet=False)
    ui._state["aot_said"] = False
    ui._on_build("now", "tot.solvers.reachability")
    ui._on_build("now", "tot.constraints.phase")
    ui._on_build("background", None)
    err = capsys.readouterr().err
    assert err.count(ui.AOT_NOTE) == 1 and ui.BACKGROUND_NOTE in err


def test_signature_checks():
    """The argument check accepts exactly numba's type for each signature entry."""
    ns = {"_nd": np.ndarray, "_pyfloat": float, "_pyint": int, "_pybool": bool, "_npfloat": np.float64,
          "_npint": np.int64, "_npbool": np.bool_, "_float64": np.dtype(np.float64), "_int64": np.dtype(np.int64)}

    def ok(t, x):
        return eval(K._arg_check("x", t), {**ns, "x": x})

    a = np.zeros((3, 4))
    assert ok("float64[:, ::1]", a) and not ok("float64[:, ::1]", a[:, ::2]) and ok("float64[:, :]", a[:, ::2])
    assert not ok("float64[::1]", a) and not ok("float64[:, ::1]", a.astype(np.float32))
    assert not ok("float64[:, ::1]", np.asfortranarray(a)) and not ok("float64[:, ::1]", a.astype(">f8"))
    assert ok("int64[::1]", np.arange(3)) and not ok("int64[::1]", np.arange(3, dtype=np.int32))
    assert ok("float64", 1.0) and ok("float64", np.float64(1)) and not ok("float64", 1) and not ok("float64", np.float32(1))
    assert ok("int64", 3) and ok("int64", np.int64(3)) and not ok("int64", True) and not ok("int64", 3.0)
    assert K._split_top("float64[:, :, ::1], int64, float64[::1]") == ["float64[:, :, ::1]", "int64", "float64[::1]"]
