"""``tot replay RESULT_DIR_OR_SPEC --engine mujoco``: play a plan's tensions in a simulator from the
planned start and report how far the motion drifts from the plan (tot.mujoco.replay;
docs/mujoco.md). A spec is solved first (--solver, --grid); a ``tot solve`` directory is read
as saved (tot.load_result, checked)."""
from __future__ import annotations

ENGINES = ("mujoco",)
CONTROLLERS = ("open-loop", "robust")


def register(sub) -> None:
    p = sub.add_parser("replay", help="play a plan in MuJoCo and report its drift from the plan")
    p.add_argument("source", nargs="?", help="a `tot solve` output directory or a YAML spec "
                   "(default: built-in two-link manipulator)")
    p.add_argument("--engine", choices=ENGINES, default="mujoco", help="simulator (default mujoco)")
    p.add_argument("--timestep", type=float, default=5e-4, metavar="DT",
                   help="simulator step [s] (default 0.0005; made T / ceil(T / DT) so the last step ends at T)")
    p.add_argument("--controller", choices=CONTROLLERS, default="open-loop",
                   help="open-loop: the planned tensions (exact at the RK4 stages, step averages across "
                        "switches); robust: those plus tot's Sec. 6 feedback on the simulator's state")
    p.add_argument("--kd", type=float, default=0.0, help="robust: |k_d| [N or N m] of the robust term "
                   "(default 0: MuJoCo's plant is tot's model, condition (5) needs no more)")
    p.add_argument("--solver", help="the result's solver (a directory: default the first optimal one; "
                   "a spec: default reachability)")
    p.add_argument("--grid", type=int, default=1000, help="grid segments when solving a spec (default 1000)")
    p.add_argument("--json", help="write the report to FILE ('-': stdout)")
    p.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    from ..errors import SpecError, TotError
    from ..output import JsonTarget
    from . import ui

    js = JsonTarget(args.json)
    if js.stdout:
        ui.configure(data_on_stdout=True)
    import math

    if not (args.timestep > 0 and math.isfinite(args.timestep)):
        raise SpecError(f"--timestep: must be a positive number, got {args.timestep}")
    if not (args.kd >= 0 and math.isfinite(args.kd)):
        raise SpecError(f"--kd: must be a finite number >= 0, got {args.kd}")
    from ..mujoco import require

    require()  # one line naming the extra when mujoco is missing, before any solve
    src = Path(args.source) if args.source else None
    if src is not None and src.is_dir():
        from ..saved import load_result

        with ui.status(f"reading {src}"):
            result = load_result(src, args.solver)
        problem = result.problem
    else:
        from ..problem import Problem
        from ..result import Status
        from ..solvers.base import get_solver
        from .common import load

        if args.grid < 2:
            raise SpecError(f"--grid: need at least 2 segments, got {args.grid}")
        problem = Problem.from_spec(load(args.source))
        with ui.status(f"solving {problem.name}"):
            result = get_solver(args.solver or "reachability").solve(problem, grid=args.grid)
        if result.status != Status.OPTIMAL:
            raise TotError(f"{problem.name}: {result.solver} {result.status.value}: {result.message}")
    from ..mujoco.replay import replay

    with ui.status(f"replaying {problem.name} in MuJoCo"):
        report = replay(result, problem, args.timestep, args.controller, args.kd)
    report.update(problem=problem.name, solver=result.solver, grid=int(result.grid))
    from rich.table import Table
    from rich.text import Text

    table = Table(title=f"{problem.name}: {result.solver} plan replayed in MuJoCo {report['mujoco_version']} "
                        f"({args.controller})", show_header=False)
    table.add_row(Text("timestep [s]"), f"{report['timestep']:.4g} ({report['steps']} steps, RK4)")
    table.add_row(Text("max joint error [rad|m]"), f"{report['max_joint_error']:.3g}")
    table.add_row(Text("final joint error [rad|m]"), f"{report['final_joint_error']:.3g}")
    if report["max_node_error"] is not None:
        table.add_row(Text(f"max error of node {report['node']} [m]"), f"{report['max_node_error']:.3g}")
    ui.console().print(table)
    if js:
        js.write(report)
        if not js.stdout:
            ui.say(f"wrote {args.json}")
    return 0
