"""tot.heap: after keep_freed_memory() a freed block is reused without page faults (glibc);
TOT_MALLOC=system and the user's own glibc settings leave the heap alone."""
import os
import subprocess
import sys

import pytest

CHILD = r"""
import resource, sys
import numpy as np
from tot import heap
ok = heap.keep_freed_memory()
def faults():
    x = [np.ones(125_000) for _ in range(16)]  # 16 blocks of 1 MB, freed together
    del x
for _ in range(3):
    faults()
r0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(10):
    faults()
print(ok, (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - r0) / 10)
"""


def run(env):
    e = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_") and k != "TOT_MALLOC"}
    e.update(env)
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=e, check=True)
    ok, faults = out.stdout.split()
    return ok == "True", float(faults)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_freed_memory_is_kept_and_can_be_left_alone():
    ok, faults = run({})
    if not ok:
        pytest.skip("no glibc mallopt here")
    assert faults < 50  # the 16 MB are reused in place
    ok_sys, faults_sys = run({"TOT_MALLOC": "system"})
    assert not ok_sys and faults_sys > 1000  # glibc's default: trimmed, faulted back in (4096 pages)
    ok_user, _ = run({"MALLOC_TRIM_THRESHOLD_": "131072"})
    assert not ok_user  # the user's own tuning wins


def test_solve_sets_it_once():
    import tot.heap as heap
    from tot.problem import Problem
    from tot.solvers.base import get_solver

    heap._state["done"] = None
    p = Problem.from_file(os.path.join(os.path.dirname(__file__), "..", "problems", "robot6_vel_acc.yaml"))
    get_solver("reachability").solve(p, grid=50)
    assert heap._state["done"] is not None
