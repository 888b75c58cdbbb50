"""Cost of the closed-loop simulation (tot.control): per control step and a 1 s run at 1 kHz.

    python benchmarks/simulate.py

Per-step parts (median of repeated calls): the controller (one CasADi call for the Sec. 6 law and
the least-squares allocation; plus the MinMaxAllocator for eta_inf), one zero-order-hold plant
step (RK4, 4 substeps; and CVODES for comparison). Then a 1 s simulation of the default problem
(two_link_pulley, robust law, P = 0.1, D = 0.05, 1 kHz) end to end, for ideal tendons and for
T_a = 20 ms. Target: under 5 s. The machine load is reported (the box is shared). Writes
benchmarks/simulate_results.md.
"""
from __future__ import annotations

import datetime as dt
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tot.control import Controller, Reference, default_gains, make_plant, simulate  # noqa: E402
from tot.control.integrate import zoh_integrator  # noqa: E402
from tot.problem import Problem  # noqa: E402
from tot.solvers.base import get_solver  # noqa: E402
from tot.spec import default_spec_path  # noqa: E402


def per_call(fn, k: int = 300) -> float:
    fn()
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(k // 5):
            fn()
        times.append((time.perf_counter() - t0) / (k // 5))
    return statistics.median(times) * 1e6


def main() -> None:
    load0 = os.getloadavg()
    problem = Problem.from_file(default_spec_path())
    ref_res = get_solver("reachability").solve(problem, grid=1000)
    ref = Reference(ref_res)
    t = 0.3
    tk, c = ref.piece(t)
    q, qd, _ = ref(t)
    rows = []
    for alloc in ("least_squares", "minmax"):
        ctrl = Controller(problem.model, "robust", default_gains(problem.model, q, kd=2.0, duration=ref.t_end), alloc)
        rows.append((f"controller step (law + {alloc})", per_call(lambda: ctrl.step(q, qd, t - tk, c))))
    rows.append(("reference piece lookup", per_call(lambda: ref.piece(t))))
    plant = make_plant(problem.model, 0.1, 0)
    x = np.concatenate([q, qd])
    p = np.concatenate([[t, 1e-3], ref_res.tensions[300], np.zeros(2), np.zeros(2)])
    for method in ("rk4", "cvodes"):
        F = zoh_integrator(plant, method=method)
        rows.append((f"plant step 1 ms ({method})", per_call(lambda: F(x, p), 100 if method == "cvodes" else 300)))
    runs = []
    for T_a in (0.0, 0.02):
        t0 = time.perf_counter()
        sim = simulate(problem, ref_res, controller="robust", uncertainty=0.1, disturbance=0.05, T_a=T_a,
                       t_end=1.0)
        wall = time.perf_counter() - t0
        runs.append((T_a, wall, sim.stats))
    load1 = os.getloadavg()
    lines = [f"# tot simulate benchmark ({dt.datetime.now(dt.timezone.utc):%Y-%m-%d %H:%M} UTC)", "",
             f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
             f"load average {load0[0]:.1f} at the start, {load1[0]:.1f} at the end (shared box).", "",
             "| per call | us |", "|---|---:|"]
    lines += [f"| {name} | {us:.0f} |" for name, us in rows]
    lines += ["", "1 s simulation of the default problem (two_link_pulley, robust, least squares, P = 0.1, D = 0.05, "
              "1 kHz zero-order hold, 1001 steps), end to end including the setup (plant build, CasADi functions, "
              "diagnostics):", "", "| T_a | wall [s] | per step [ms] | controller per step [ms] | max abs(z) [rad] | target < 5 s |",
              "|---:|---:|---:|---:|---:|---|"]
    for T_a, wall, st in runs:
        lines.append(f"| {T_a * 1e3:.0f} ms | {wall:.2f} | {st['time_per_step_ms']:.2f} | "
                     f"{st['control_time_per_step_ms']:.2f} | {st['max_tracking_error']:.3g} | "
                     f"{'met' if wall < 5 else 'missed'} |")
    text = "\n".join(lines) + "\n"
    (ROOT / "benchmarks" / "simulate_results.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
