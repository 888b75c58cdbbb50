"""tot against toppra, in one process: wall time, durations, limits, growth in N, model build,
whole-process CLI time, peak memory.

    python benchmarks/run.py            N = 100, 1000, 5000 (+ 10000, 20000 for the fast solvers)
    python benchmarks/run.py --quick    N = 100, 1000 (+ 5000 for the fast solvers), fewer runs

Every tot solver (tot.solvers.base.solver_names()) solves each problem of PROBLEMS; on
robot6_vel_acc toppra also runs directly through its own API (SplineInterpolator,
JointVelocityConstraint, JointAccelerationConstraint with the Interpolation scheme, seidel,
ParametrizeConstAccel), independent of tot's adapter. Tendon problems have no toppra form
outside tot, so there the reference is tot's adapter (solver "toppra"), whose setup
(constraint evaluation along the path) and solve (toppra's passes) are timed separately.

Times are medians of repeated runs. tot: ``Solver.solve`` as a user calls it (profile plus
certificate: the certified answer), split into the profile (``Result.solve_time_s``) and the
certificate (the rest). toppra: ``compute_parameterization`` (solve) and ``setup +
compute_trajectory`` (end to end). The CLI rows time a whole ``tot solve`` process, with
``--no-plots`` and as the default command (plots written), warm: the median of 5 runs after a
first. The certificate table runs every shipped problem (problems/*.yaml) with reachability at
N = 1000 and compares the certificate's time with the profile's. The memory row runs plant2 at N = 10000 in a fresh process and reads its peak
resident set size (its own VmHWM from /proc/self/status: ``getrusage``'s ru_maxrss of a
child also counts the high-water mark of the parent it was forked from). Nothing about speed is asserted: the targets are
reported as met / missed. Writes benchmarks/results.md.
"""
from __future__ import annotations

import argparse
import datetime as dt
import importlib.metadata as md
import logging
import math
import os
import platform
import statistics
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tot.certify import certify  # noqa: E402
from tot.errors import TotError  # noqa: E402
from tot.model import build_model  # noqa: E402
from tot.problem import Problem  # noqa: E402
from tot.solvers.base import get_solver, solver_names  # noqa: E402
from tot.spec import SpecError, load_spec  # noqa: E402

PROBLEMS = ("robot6_vel_acc", "two_link_pulley", "plant1", "plant2")
PLANTS = ("fig2_system1", "fig2_system2", "robot6_vel_acc", "two_link_pulley", "plant1", "plant2")
FAST = ("reachability", "integrator", "toppra", "toppra-direct")
GRID_SOLVERS = ("reachability", "collocation")  # solve the same grid problem as toppra  # solvers also run at the largest N
SLOW_LIMIT_S = 60.0  # stop growing N for a solver once one run takes this long
TOPPRA = "toppra-direct"

# targets (reported, not asserted)
DURATION_TOL = 1e-3
COLLOCATION_RATIO = 10.0
SLOPE_MAX = {"reachability": 1.05, "integrator": 1.1, "collocation": 1.15}
REACH_VS_TOPPRA = 0.2  # robot6 N = 1000: certified reachability solve() / toppra end to end
CERT_VS_SOLVE = 1.0  # certificate time / the profile's own time, every problem, N = 1000
MEMORY_MB = 600.0  # plant2 N = 10000 peak resident memory
CLI_MAX_S = 1.5
CLI = ["solve", "problems/robot6_vel_acc.yaml", "--solver", "reachability", "--grid", "1000", "--no-plots"]
BUILD_MAX_S = 5.0


@dataclass
class Row:
    problem: str
    solver: str
    N: int
    times: list[float] = field(default_factory=list)  # tot: solve() (certified); toppra: solve only
    times_e2e: list[float] = field(default_factory=list)  # toppra: setup + compute_trajectory
    times_profile: list[float] = field(default_factory=list)  # tot: the profile (no certificate)
    status: str = ""
    duration: float = float("nan")
    cert_ok: bool | None = None
    limit_excess: float = float("nan")
    tension_excess: float = float("nan")  # relative to max f_y
    message: str = ""

    @property
    def t(self) -> float:
        return statistics.median(self.times) if self.times else float("nan")

    @property
    def t_e2e(self) -> float:
        return statistics.median(self.times_e2e) if self.times_e2e else float("nan")

    @property
    def t_profile(self) -> float:
        return statistics.median(self.times_profile) if self.times_profile else float("nan")

    @property
    def t_cert(self) -> float:
        """Certificate (and result assembly): solve() minus its profile, median over runs."""
        if not self.times_profile or len(self.times_profile) != len(self.times):
            return float("nan")
        return statistics.median([a - b for a, b in zip(self.times, self.times_profile)])


# ---------------------------------------------------------------------------------------------
# timing helpers


def repeat(fn, runs: int, budget_s: float) -> list[float]:
    """Wall times of up to ``runs`` calls of fn, stopping once ``budget_s`` is spent (>= 1 run)."""
    out: list[float] = []
    start = time.perf_counter()
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
        if time.perf_counter() - start > budget_s:
            break
    return out


def slope(Ns, ts) -> float:
    """Least-squares slope of log t against log N."""
    ok = [(n, t) for n, t in zip(Ns, ts) if t > 0 and math.isfinite(t)]
    if len(ok) < 2:
        return float("nan")
    x, y = np.log([n for n, _ in ok]), np.log([t for _, t in ok])
    return float(np.polyfit(x, y, 1)[0])


# ---------------------------------------------------------------------------------------------
# toppra directly (its own API, not tot's adapter)


def toppra_direct_robot6(problem: Problem, N: int, runs: int, budget_s: float) -> Row:
    """robot6_vel_acc the way a toppra user poses it: spline through the spec's waypoints."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    spec_path = problem.spec.path
    ss, wp = np.asarray(spec_path.s, float), np.asarray(spec_path.q, float)
    vlim, alim = problem.qdot_max, problem.qddot_max
    gridpoints = np.linspace(0.0, 1.0, N + 1)
    row = Row(problem.name, TOPPRA, N)

    def setup():
        path = ta.SplineInterpolator(ss, wp, bc_type=spec_path.bc)
        pc_vel = constraint.JointVelocityConstraint(vlim)
        pc_acc = constraint.JointAccelerationConstraint(
            alim, discretization_scheme=constraint.DiscretizationType.Interpolation)
        return algo.TOPPRA([pc_vel, pc_acc], path, gridpoints=gridpoints, solver_wrapper="seidel",
                           parametrizer="ParametrizeConstAccel")

    inst = setup()
    sdd, sd, _ = inst.compute_parameterization(problem.sdot_start, problem.sdot_end)
    if inst.problem_data.return_code != algo.ParameterizationReturnCode.Ok:
        row.status, row.message = "failed", str(inst.problem_data.return_code)
        return row
    row.times = repeat(lambda: inst.compute_parameterization(problem.sdot_start, problem.sdot_end), runs, budget_s)

    def e2e():
        fresh = setup()
        traj = fresh.compute_trajectory(problem.sdot_start, problem.sdot_end)
        assert traj is not None
        return traj

    row.times_e2e = repeat(e2e, runs, budget_s)
    traj = e2e()
    v = sd
    row.duration = float(np.sum(2 * np.diff(gridpoints) / (v[:-1] + v[1:])))
    # ParametrizeConstAccel's trajectory has exactly this duration
    assert abs(traj.duration - row.duration) <= 1e-9 * row.duration
    cert = certify(problem, gridpoints, sdd, sd**2)  # same spline as toppra's: problem.path
    row.status, row.cert_ok = "optimal", cert.ok
    row.limit_excess, row.tension_excess = cert.limit_violation, cert.max_violation_rel
    return row


# ---------------------------------------------------------------------------------------------
# tot solvers


def tot_row(problem: Problem, name: str, N: int, runs: int, budget_s: float) -> Row:
    """tot as a user calls it: ``solve()`` (profile + certificate), repeated; the profile's own
    time from ``Result.solve_time_s``."""
    solver = get_solver(name)
    row = Row(problem.name, name, N)
    t0 = time.perf_counter()
    res = solver.solve(problem, grid=N)
    wall = time.perf_counter() - t0
    row.status, row.message = res.status.value, res.message
    if res.status.value != "optimal":
        return row
    row.duration = res.duration
    c = res.certificate
    row.cert_ok, row.limit_excess, row.tension_excess = c.ok, c.limit_violation, c.max_violation_rel
    row.times, row.times_profile = [wall], [res.solve_time_s]
    splits = [res.extra.get("toppra_solve_s", float("nan"))]
    more = max(runs - 1, 0)
    if more and wall < budget_s:
        for _ in range(more):
            t0 = time.perf_counter()
            r = solver.solve(problem, grid=N)
            row.times.append(time.perf_counter() - t0)
            row.times_profile.append(r.solve_time_s)
            splits.append(r.extra.get("toppra_solve_s", float("nan")))
            if sum(row.times) > budget_s:
                break
    if name == "toppra":  # the adapter's own split: setup (constraints along the path) + solve
        row.times_e2e = row.times_profile
        row.times = splits  # solve only (toppra's passes); times_e2e: the whole adapter
    return row


def cli_time(runs: int = 5, plots: bool = False) -> tuple[float, str]:
    """Whole-process wall time of ``tot solve`` (CLI), warm: the median of ``runs`` runs after a
    first (which fills the numba and compiled-model caches if they are empty). ``plots``: the
    default command (PNG plots written) instead of ``--no-plots``."""
    exe = Path(sys.executable).with_name("tot")
    args = CLI if not plots else [a for a in CLI if a != "--no-plots"]
    # the console script as installed; `python -m tot` (the same entry, tot.cli.process) when there
    # is none or it predates tot.cli.process (an install older than the source: pip install -e .)
    current = exe.exists() and "process" in exe.read_text(errors="replace")
    cmd = ([str(exe)] if current else [sys.executable, "-m", "tot"]) + args
    import resource

    ts, cpu = [], []
    for i in range(runs + 1):
        t0 = time.perf_counter()
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        proc = subprocess.run(cmd + ["--out", "/tmp/tot_bench_cli"], cwd=ROOT, capture_output=True, text=True)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if proc.returncode != 0:
            return float("nan"), f"exit {proc.returncode}: {proc.stderr.strip()[-200:]}"
        if i:
            ts.append(time.perf_counter() - t0)
            cpu.append(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
    return statistics.median(ts), (f"tot {' '.join(args)}` (median of {runs}; CPU time "
                                   f"{statistics.median(cpu):.2f} s; runs {', '.join(f'{x:.2f}' for x in ts)} s)`")


def cert_rows(runs: int = 5, N: int = 1000) -> list[tuple[str, str, float, float, float, str]]:
    """Every shipped problem (problems/*.yaml with a path) with reachability at N: solve()
    median, its profile (Result.solve_time_s) and certificate (the rest) medians, certified."""
    import glob

    out = []
    solver = get_solver("reachability")
    for f in sorted(glob.glob(str(ROOT / "problems" / "*.yaml"))):
        name = Path(f).stem
        try:
            problem = Problem.from_file(f)
            if problem.path is None:
                continue
            solver.solve(problem, grid=N)  # warm-up: caches, compiled kernels
            tot_, prof = [], []
            for _ in range(runs):
                t0 = time.perf_counter()
                r = solver.solve(problem, grid=N)
                tot_.append(time.perf_counter() - t0)
                prof.append(r.solve_time_s)
            cert = statistics.median([a - b for a, b in zip(tot_, prof)])
            out.append((name, problem.allocation, statistics.median(tot_), statistics.median(prof), cert,
                        "yes" if r.certificate.ok else "NO"))
        except (SpecError, TotError) as err:
            out.append((name, "-", float("nan"), float("nan"), float("nan"), f"fails: {err}"))
    return out


_MEMORY_CHILD = """
import json, resource, sys, time
sys.path.insert(0, {root!r})
from tot.problem import Problem
from tot.solvers.base import get_solver
p = Problem.from_file({path!r})
t0 = time.perf_counter()
r = get_solver("reachability").solve(p, grid={N})
def peak_mb():
    # VmHWM: this process's own peak (ru_maxrss also counts the pages of the parent it was forked
    # from: Linux keeps the pre-exec high-water mark, so a big benchmark parent inflated it)
    try:
        for line in open("/proc/self/status"):
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({{"wall": time.perf_counter() - t0, "profile": r.solve_time_s, "ok": r.certificate.ok,
                  "status": r.status.value, "rss_mb": peak_mb(),
                  "ru_maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}}))
"""


def memory_row(name: str = "plant2", N: int = 10000) -> dict:
    """Certified reachability solve() of ``name`` at N in a fresh process: peak RSS, times."""
    import json

    code = _MEMORY_CHILD.format(root=str(ROOT), path=str(ROOT / "problems" / f"{name}.yaml"), N=N)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if proc.returncode != 0:
        return {"problem": name, "N": N, "error": proc.stderr.strip()[-300:]}
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out.update(problem=name, N=N)
    return out


# ---------------------------------------------------------------------------------------------


def machine() -> dict[str, str]:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {}
    for pkg in ("numpy", "scipy", "casadi", "toppra", "highspy", "rich"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = "-"
    try:
        import subprocess

        commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=False).stdout.strip()
    except OSError:
        commit = "?"
    return {"date": dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z"),
            "machine": f"{platform.system()} {platform.machine()}, {cpu}, {os.cpu_count()} cores",
            "python": platform.python_version(),
            "versions": ", ".join(f"{k} {v}" for k, v in versions.items()),
            "commit": commit}


def build_times(runs: int) -> list[tuple[str, str, float, str]]:
    """Spec to compiled functions: tot.model.build_model(tot.spec.load_spec(path))."""
    out = []
    for name in PLANTS:
        path = ROOT / "problems" / f"{name}.yaml"
        if not path.exists():
            out.append((name, "-", float("nan"), "spec not in problems/ yet"))
            continue
        try:
            ts = []
            for _ in range(runs):
                t0 = time.perf_counter()
                model = build_model(load_spec(path))
                ts.append(time.perf_counter() - t0)
                if ts[-1] > 10:
                    break
            out.append((name, f"{model.n} / {model.m}", statistics.median(ts), ""))
        except (SpecError, TotError) as err:
            out.append((name, "-", float("nan"), f"fails: {err}"))
    return out


SCALING = {"robot6_vel_acc": ((TOPPRA, "reachability", "collocation"), [2000, 10000, 20000])}  # slopes to N = 20000


def run(quick: bool, out_path: Path, console, problems=PROBLEMS, solvers_only=None, extras=True) -> None:
    grids = [100, 1000] + ([] if quick else [5000])
    big = [5000] if quick else [10000]
    runs, budget = (3, 3.0) if quick else (7, 8.0)
    info = machine()
    names = solver_names()
    notes: list[str] = []
    rows: list[Row] = []
    for pname in problems:
        path = ROOT / "problems" / f"{pname}.yaml"
        if not path.exists():
            notes.append(f"{pname}: skipped, problems/{pname}.yaml does not exist yet")
            continue
        try:
            problem = Problem.from_file(path)
            problem.require_path()
        except (SpecError, TotError) as err:
            notes.append(f"{pname}: skipped, {err}")
            continue
        solvers = names + ([TOPPRA] if pname == "robot6_vel_acc" else [])
        if solvers_only:
            solvers = [s for s in solvers if s in solvers_only]
        for sname in solvers:
            # warm-up (imports, CasADi map caches) outside the timings
            try:
                (toppra_direct_robot6(problem, 20, 1, 1.0) if sname == TOPPRA
                 else get_solver(sname).solve(problem, grid=20))
            except Exception as err:  # noqa: BLE001 - a broken solver must not stop the benchmark
                notes.append(f"{pname} / {sname}: warm-up raised {type(err).__name__}: {err}")
            last = 0.0
            more = big if sname in FAST else []
            scal_solvers, scal_grids = SCALING.get(pname, ((), []))
            if not quick and sname in scal_solvers:
                more = sorted(set(more + scal_grids + [5000]))
            for N in sorted(set(grids + more)):
                if last > SLOW_LIMIT_S:
                    notes.append(f"{pname} / {sname}: N = {N} skipped (N = previous took {last:.0f} s)")
                    continue
                console.print(f"[dim]{pname:16s} {sname:14s} N = {N}[/dim]")
                try:
                    row = (toppra_direct_robot6(problem, N, runs, budget) if sname == TOPPRA
                           else tot_row(problem, sname, N, runs if N <= 1000 else max(1, runs // 2), budget))
                except Exception as err:  # noqa: BLE001
                    row = Row(pname, sname, N, status="error", message=f"{type(err).__name__}: {err}")
                rows.append(row)
                last = max(row.times_e2e + row.times) if row.times else 0.0
    builds = build_times(1 if quick else 3)
    cli = cli_time(3 if quick else 5) if extras else (float("nan"), "not run")
    cli_plots = cli_time(3 if quick else 5, plots=True) if extras else (float("nan"), "not run")
    mem = memory_row() if extras else {}
    certs = cert_rows(3 if quick else 5)
    report = Report(rows, builds, notes, info, quick, cli, mem, certs, cli_plots)
    report.print(console)
    out_path.write_text(report.markdown())
    console.print(f"wrote {out_path.relative_to(ROOT) if out_path.is_relative_to(ROOT) else out_path}")


# ---------------------------------------------------------------------------------------------
# report


def _ms(t: float) -> str:
    return "-" if not math.isfinite(t) else (f"{t * 1e3:.1f}" if t < 10 else f"{t * 1e3:.0f}")


def _g(x: float, fmt: str = ".3g") -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, fmt)


class Report:
    def __init__(self, rows, builds, notes, info, quick, cli=(float("nan"), ""), mem=None, certs=(),
                 cli_plots=(float("nan"), "")):
        self.rows, self.builds, self.notes, self.info, self.quick = rows, builds, notes, info, quick
        self.cli, self.mem, self.certs, self.cli_plots = cli, mem or {}, list(certs), cli_plots
        self.ref: dict[tuple[str, int], Row] = {}
        for r in rows:  # reference: toppra direct where it exists, else tot's toppra adapter
            if r.status != "optimal":
                continue
            key = (r.problem, r.N)
            if r.solver == TOPPRA or (r.solver == "toppra" and key not in self.ref):
                self.ref[key] = r

        # toppra's duration errs high by ~c/N (Interpolation scheme): Richardson extrapolation
        # T(N) = T_inf + c / N from its two largest grids estimates the continuous optimum
        self.extrap: dict[str, float] = {}
        for p in dict.fromkeys(r.problem for r in rows):
            refs = sorted((r for (q, _), r in self.ref.items() if q == p), key=lambda r: r.N)
            if len(refs) >= 2:
                r1, r2 = refs[-2], refs[-1]
                self.extrap[p] = (r2.N * r2.duration - r1.N * r1.duration) / (r2.N - r1.N)

    def ref_of(self, r: Row) -> Row | None:
        return self.ref.get((r.problem, r.N))

    def main_table(self) -> tuple[list[str], list[list[str]]]:
        head = ["problem", "solver", "N", "time [ms]", "profile [ms]", "certificate [ms]", "cert / profile",
                "toppra e2e [ms]", "runs", "duration [s]",
                "rel. diff vs toppra", "vs toppra N->inf", "time / toppra solve", "time / toppra e2e", "certified",
                "limit excess", "tension excess", "note"]
        body = []
        for r in self.rows:
            ref = self.ref_of(r)
            is_ref = ref is r
            rel = (r.duration / ref.duration - 1) if ref and math.isfinite(r.duration) else float("nan")
            # a tot solver's time is everything from the Problem: compare with toppra's solve
            # (compute_parameterization) and with toppra end to end (setup + compute_trajectory)
            own = r.t_e2e if r.solver in ("toppra", TOPPRA) else r.t
            tot_solver = r.solver not in ("toppra", TOPPRA)
            body.append([
                r.problem, r.solver + (" (ref)" if is_ref else ""), str(r.N),
                _ms(r.t), _ms(r.t_profile) if tot_solver else "-", _ms(r.t_cert) if tot_solver else "-",
                _g(r.t_cert / r.t_profile, ".2f") if tot_solver and r.times_profile else "-",
                _ms(r.t_e2e), str(len(r.times)),
                _g(r.duration, ".7f"), "0 (ref)" if is_ref else _g(rel, "+.2e"),
                _g(r.duration / self.extrap[r.problem] - 1, "+.2e") if r.problem in self.extrap else "-",
                _g(own / ref.t, ".3g") if ref else "-", _g(own / ref.t_e2e, ".3g") if ref else "-",
                {True: "yes", False: "NO", None: "-"}[r.cert_ok], _g(r.limit_excess, ".2g"),
                _g(r.tension_excess, ".2g"), (r.status if r.status != "optimal" else "") + (
                    (": " + r.message[:110]) if r.message else ""),
            ])
        return head, body

    def slopes(self) -> list[tuple[str, str, float, float, list[int]]]:
        out = []
        keys = sorted({(r.problem, r.solver) for r in self.rows}, key=lambda k: (PROBLEMS.index(k[0]), k[1]))
        for p, s in keys:
            rs = [r for r in self.rows if r.problem == p and r.solver == s and r.times]
            Ns = [r.N for r in rs]
            ts = [r.t_e2e if s in ("toppra", TOPPRA) else r.t for r in rs]
            hi = [(n, t) for n, t in zip(Ns, ts) if n >= 1000]
            out.append((p, s, slope(Ns, ts), slope([n for n, _ in hi], [t for _, t in hi]), Ns))
        return out

    def targets(self) -> list[tuple[str, str, str]]:
        out = []
        ref = self.ref.get(("robot6_vel_acc", 1000))
        reach = [r for r in self.rows if r.problem == "robot6_vel_acc" and r.solver == "reachability"
                 and r.N == 1000 and r.times]
        if ref and reach and ref.solver == TOPPRA:
            x = reach[0].t / ref.t_e2e
            out.append((f"robot6_vel_acc N = 1000: certified reachability solve() <= {REACH_VS_TOPPRA:g}x toppra end to end",
                        "met" if x <= REACH_VS_TOPPRA else "missed",
                        f"{_ms(reach[0].t)} ms vs toppra e2e {_ms(ref.t_e2e)} ms (solve {_ms(ref.t)} ms): "
                        f"x{x:.3g} e2e, x{reach[0].t / ref.t:.3g} solve"))
        cert = [r for r in self.rows if r.N == 1000 and r.times_profile and r.solver not in ("toppra", TOPPRA)
                and r.status == "optimal"]
        if cert:
            bad = [r for r in cert if not r.t_cert <= CERT_VS_SOLVE * r.t_profile]
            out.append((f"certificate <= {CERT_VS_SOLVE:g}x the profile's own time (every problem and solver, N = 1000)",
                        "met" if not bad else "missed",
                        "; ".join(f"{r.problem}/{r.solver}: x{r.t_cert / r.t_profile:.2f}" for r in
                                  sorted(cert, key=lambda r: -r.t_cert / r.t_profile)[:8])))
        if self.certs:
            ok = [c for c in self.certs if math.isfinite(c[4])]
            bad = [c for c in ok if not c[4] <= CERT_VS_SOLVE * c[3]]
            out.append((f"certificate <= {CERT_VS_SOLVE:g}x the profile's own time, every shipped problem "
                        "(reachability, N = 1000)", "met" if ok and not bad else "missed",
                        "; ".join(f"{c[0]}: x{c[4] / c[3]:.2f}" for c in sorted(ok, key=lambda c: -c[4] / c[3]))))
        if self.mem:
            m = self.mem
            if "error" in m:
                out.append(("plant2 N = 10000: peak RSS < 600 MB and certified", "missed", m["error"][:200]))
            else:
                ok = m["rss_mb"] < MEMORY_MB and m["ok"]
                out.append((f"{m['problem']} N = {m['N']}: peak RSS < {MEMORY_MB:g} MB and certified",
                            "met" if ok else "missed",
                            f"{m['rss_mb']:.0f} MB, certified {m['ok']}, solve() {m['wall']:.1f} s "
                            f"(profile {m['profile']:.1f} s)"))
        if math.isfinite(self.cli[0]):
            out.append((f"whole process `tot {' '.join(CLI)}` < {CLI_MAX_S:g} s (warm, median)",
                        "met" if self.cli[0] < CLI_MAX_S else "missed", f"{self.cli[0]:.2f} s"
                        + (f"; with plots (the default) {self.cli_plots[0]:.2f} s" if math.isfinite(self.cli_plots[0]) else "")))
        tot_names = [n for n in solver_names() if n != "toppra"]
        for p in dict.fromkeys(r.problem for r in self.rows):
            ref = self.ref.get((p, 1000))
            cand = [r for r in self.rows if r.problem == p and r.N == 1000 and r.solver in tot_names and r.times
                    and r.status == "optimal"]
            if ref and cand:
                best = min(cand, key=lambda r: r.t)
                # like for like: tot's profile() starts from the Problem, as toppra's end to end does
                ok = best.t <= ref.t_e2e
                out.append((f"{p}: fastest tot solver at N = 1000 <= toppra's time (end to end)",
                            "met" if ok else "missed",
                            f"{best.solver} {_ms(best.t)} ms vs toppra solve {_ms(ref.t)} ms "
                            f"(e2e {_ms(ref.t_e2e)} ms): x{best.t / ref.t:.3g} / x{best.t / ref.t_e2e:.3g}"))
            # at N = 100 toppra itself errs ~1e-2 (its Interpolation scheme): judge N >= 1000
            # same discretization on the same grid: the grid solvers; the integrator (exact, no grid)
            # is compared with toppra extrapolated to N -> inf below
            dev = [(r.solver, r.N, abs(r.duration / self.ref[(p, r.N)].duration - 1)) for r in self.rows
                   if r.problem == p and r.solver in GRID_SOLVERS and math.isfinite(r.duration)
                   and (p, r.N) in self.ref and r.N >= 1000]
            if dev:
                bad = [d for d in dev if d[2] > DURATION_TOL]
                ext = self.extrap.get(p)
                extra = ""
                if ext:
                    e = [(r.solver, r.N, r.duration / ext - 1) for r in self.rows if r.problem == p
                         and r.solver in tot_names and math.isfinite(r.duration) and r.N >= 1000]
                    extra = "; vs toppra extrapolated to N -> inf: " + ", ".join(f"{s} N={n}: {x:+.1e}" for s, n, x in e)
                out.append((f"{p}: grid-solver durations equal toppra's within {DURATION_TOL:g} (same N >= 1000)",
                            "met" if not bad else "missed",
                            "worst " + ", ".join(f"{s} N={n}: {x:.2e}" for s, n, x in sorted(dev, key=lambda d: -d[2])[:3])
                            + extra))
            viol = [r for r in self.rows if r.problem == p and r.status == "optimal" and r.cert_ok is not None]
            if viol:
                bad = [r for r in viol if not r.cert_ok and r.solver in tot_names]
                ref_bad = [r for r in viol if not r.cert_ok and r.solver not in tot_names]
                out.append((f"{p}: no limit violated by tot (certificate, incl. s = 1)", "met" if not bad else "missed",
                            ("; ".join(f"{r.solver} N={r.N}: limit {_g(r.limit_excess, '.2g')}, tension "
                                       f"{_g(r.tension_excess, '.2g')}" for r in bad[:6]) or "all tot solvers certified")
                            + ("; toppra (reference) fails it: " + "; ".join(
                                f"{r.solver} N={r.N}: limit {_g(r.limit_excess, '.2g')}, tension {_g(r.tension_excess, '.2g')}"
                                for r in ref_bad[:6]) if ref_bad else "")))
            col = [r for r in self.rows if r.problem == p and r.solver == "collocation" and r.times
                   and r.status == "optimal" and (p, r.N) in self.ref]
            if col:
                ratios = [(r.N, r.t / self.ref[(p, r.N)].t_e2e) for r in col]
                bad = [x for x in ratios if x[1] > COLLOCATION_RATIO]
                out.append((f"{p}: collocation within {COLLOCATION_RATIO:g}x toppra (e2e)", "met" if not bad else "missed",
                            ", ".join(f"N={n}: x{x:.3g}" for n, x in ratios)))
        for p, s, sl_all, sl_hi, Ns in self.slopes():
            if s in SLOPE_MAX:
                ok = math.isfinite(sl_hi) and sl_hi <= SLOPE_MAX[s]
                out.append((f"{p}: {s} solve() time against N, log-log slope <= {SLOPE_MAX[s]} (N >= 1000)",
                            "met" if ok else "missed",
                            f"slope {_g(sl_all, '.2f')} (all N), {_g(sl_hi, '.2f')} (N >= 1000: "
                            f"{', '.join(str(n) for n in Ns if n >= 1000)})"))
        for name, nm, t, note in self.builds:
            if name == "plant2":
                out.append((f"Plant 2 model build < {BUILD_MAX_S:g} s", "not measured" if not math.isfinite(t) else
                            ("met" if t < BUILD_MAX_S else "missed"), note or f"{t:.2f} s"))
        return out

    def print(self, console) -> None:
        from rich.table import Table

        head, body = self.main_table()
        t = Table(title=f"tot vs toppra ({'quick' if self.quick else 'full'}) - {self.info['machine']}")
        for h in head:
            t.add_column(h, overflow="fold", max_width=40 if h == "note" else None)
        for b in body:
            t.add_row(*b)
        console.print(t)
        t = Table(title="time against N (log-log slope)")
        for h in ("problem", "solver", "slope, all N", "slope, N >= 1000", "N"):
            t.add_column(h)
        for p, s, a, b, Ns in self.slopes():
            t.add_row(p, s, _g(a, ".2f"), _g(b, ".2f"), ", ".join(map(str, Ns)))
        console.print(t)
        t = Table(title="model build (load_spec + build_model)")
        for h in ("spec", "n / m", "time [s]", "note"):
            t.add_column(h)
        for name, nm, tb, note in self.builds:
            t.add_row(name, nm, _g(tb, ".3f"), note)
        console.print(t)
        t = Table(title="targets (reported, not asserted)")
        for h in ("target", "", "detail"):
            t.add_column(h, overflow="fold")
        for a, b, c in self.targets():
            t.add_row(a, f"[green]{b}[/green]" if b == "met" else f"[red]{b}[/red]", c)
        console.print(t)
        for n in self.notes:
            console.print(f"[yellow]note:[/yellow] {n}")

    def markdown(self) -> str:
        i = self.info
        L = [f"# Benchmark results ({'--quick' if self.quick else 'full run'})", "",
             f"- date: {i['date']}", f"- machine: {i['machine']}", f"- python {i['python']}; {i['versions']}",
             f"- tot commit: {i['commit']}", "- command: `python benchmarks/run.py" + (" --quick`" if self.quick else "`"),
             "- the machine is shared (2 cores, several developers' jobs at once): absolute times vary by",
             "  2-5x between runs; ratios measured in the same run are what to read.",
             "", "Times are medians over `runs` repeats, wall clock, in this one process. `time` for tot is",
             "`Solver.solve()` as a user calls it: the certified answer (profile + certificate), split",
             "into `profile` (`Result.solve_time_s`: Problem to profile) and `certificate` (the rest:",
             "samples, tensions, checks). toppra: `time` is `compute_parameterization` on a prepared",
             "instance; `toppra e2e` is its setup (constraints evaluated along the path, solver wrapper)",
             "plus `compute_trajectory`. Reference (ref): toppra directly through its own API where the",
             "problem has a toppra form (robot6_vel_acc), otherwise tot's toppra adapter. Ratios compare",
             "each tot solver's certified `time` with toppra's solve and with toppra end to end.",
             "`limit excess`: worst relative excess of |qdot|, |qddot|, |tau| limits over nodes (both",
             "adjacent accelerations) and segment midpoints (tot.certify); `tension excess`: worst tension",
             "outside the box / max f_y.", ""]
        head, body = self.main_table()
        L += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        L += ["| " + " | ".join(c.replace("|", "/") for c in b) + " |" for b in body]
        L += ["", "## Time against N (log-log slope; toppra: end to end)", "",
              "| problem | solver | slope, all N | slope, N >= 1000 | N |", "|---|---|---|---|---|"]
        L += [f"| {p} | {s} | {_g(a, '.2f')} | {_g(b, '.2f')} | {', '.join(map(str, Ns))} |"
              for p, s, a, b, Ns in self.slopes()]
        L += ["", "## Whole process and peak memory", "",
              f"- CLI, warm (median of the runs after a first): `{self.cli[1]}`: "
              + (f"{self.cli[0]:.2f} s" if math.isfinite(self.cli[0]) else "not measured"),
              f"- CLI with plots (the default command), warm: `{self.cli_plots[1]}`: "
              + (f"{self.cli_plots[0]:.2f} s" if math.isfinite(self.cli_plots[0]) else "not measured")]
        if self.mem:
            m = self.mem
            L += [f"- {m['problem']} N = {m['N']}, certified reachability `solve()` in a fresh process: "
                  + (f"peak RSS {m['rss_mb']:.0f} MB (the child's own VmHWM; its ru_maxrss, "
                     f"{m.get('ru_maxrss_mb', float('nan')):.0f} MB, counts the forking parent's pages too), "
                     f"solve() {m['wall']:.1f} s (profile {m['profile']:.1f} s), "
                     f"status {m['status']}, certified {m['ok']}" if "error" not in m else f"failed: {m['error'][:200]}")]
        if self.certs:
            L += ["", "## Certificate against the profile, every shipped problem (reachability, N = 1000)", "",
                  "`solve()` as a user calls it, medians; `certificate` = solve() minus its profile.", "",
                  "| problem | allocation | solve() [ms] | profile [ms] | certificate [ms] | cert / profile | certified |",
                  "|---|---|---|---|---|---|---|"]
            L += [f"| {n} | {a} | {_ms(T)} | {_ms(P)} | {_ms(C)} | {_g(C / P, '.2f')} | {ok} |"
                  for n, a, T, P, C, ok in self.certs]
        L += ["", "## Model build (`build_model(load_spec(path))`)", "", "| spec | n / m | time [s] | note |",
              "|---|---|---|---|"]
        L += [f"| {n} | {nm} | {_g(t, '.3f')} | {note} |" for n, nm, t, note in self.builds]
        L += ["", "## Targets (reported, not asserted)", "", "| target | status | detail |", "|---|---|---|"]
        L += [f"| {a} | {b} | {c} |" for a, b, c in self.targets()]
        if self.notes:
            L += ["", "## Notes", ""] + [f"- {n}" for n in self.notes]
        return "\n".join(L) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="N = 100, 1000 (+5000 for the fast solvers), fewer runs")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results.md")
    ap.add_argument("--problems", nargs="*", default=list(PROBLEMS), help="only these problems")
    ap.add_argument("--solvers", nargs="*", help="only these solvers (toppra-direct: toppra's own API)")
    ap.add_argument("--no-extras", action="store_true", help="skip the CLI-process and peak-memory runs")
    args = ap.parse_args(argv)
    from rich.console import Console

    logging.getLogger("toppra").setLevel(logging.ERROR)
    warnings.filterwarnings("ignore")
    console = Console(width=220)
    t0 = time.perf_counter()
    run(args.quick, args.out.resolve(), console, tuple(args.problems), args.solvers, not args.no_extras)
    console.print(f"total {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
