"""``tot animate``: a GIF (and an MP4 where ffmpeg exists) of the plant moving along a solution."""
from __future__ import annotations

import time
from pathlib import Path

from ..errors import SpecError, TotError
from ..validate import check_grid


def register(sub) -> None:
    p = sub.add_parser("animate", help="GIF (MP4 with ffmpeg) of a solution: bars, nodes, tendons by tension")
    p.add_argument("source", nargs="?",
                   help="a 'tot solve' output directory, or a YAML spec (default: the built-in two-link "
                        "manipulator); a spec's latest 'tot solve' result in --out (default "
                        "./tot_out/<problem>) is reused, else the spec is solved first")
    p.add_argument("--out", help="output directory (default: the result directory, or ./tot_out/<problem>)")
    p.add_argument("--solver", help="which result of the directory (default: the first optimal one); "
                                    "with a spec, the solver to use (default collocation)")
    p.add_argument("--grid", type=int, help="with a spec: solve anew at N grid segments (default: reuse the "
                                            "latest result, else N = 200)")
    p.add_argument("--frames", type=int, default=60, help="frames, uniform in time (default 60)")
    p.add_argument("--fps", type=int, default=15, help="frames per second (default 15)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..plots.animation import animate
    from ..output import OutputDir, safe_name
    from ..saved import load_result

    if args.frames < 2:
        raise SpecError(f"--frames: need at least 2, got {args.frames}")
    if args.fps < 1:
        raise SpecError(f"--fps: need at least 1, got {args.fps}")
    t0 = time.perf_counter()
    src = Path(args.source) if args.source else None
    if src is not None and src.is_dir():
        out = OutputDir(args.out, default=src, owner="animate")  # checked before any work
        result = load_result(src, args.solver)
    else:
        from ..api import solve
        from ..problem import Problem
        from .common import spec_path

        if args.grid is not None:
            check_grid(args.grid, "--grid")
        from ..spec import load_spec

        path = spec_path(args.source)
        spec = load_spec(path)
        out = OutputDir(args.out, default=Path("tot_out") / safe_name(spec.name), owner="animate")
        result = _latest(out.path, path, args)
        if result is None:
            problem = Problem.from_spec(spec)
            grid = args.grid or 200
            print(f"solving {problem.name} with {args.solver or 'collocation'} (N = {grid})"
                  + ("" if args.grid else f": {out.path} holds no 'tot solve' result of this spec"))
            result = solve(problem, solver=args.solver or "collocation", grid=grid)
            if result.status.value != "optimal":
                raise TotError(f"{problem.name}: {result.solver} {result.status.value}: {result.message}")
    written = animate(result, out=out, frames=args.frames, fps=args.fps)
    for fmt, path in written.items():
        print(f"wrote {path}")
    if "mp4" not in written:
        print("(no MP4: ffmpeg is not on PATH)")
    T = result.trajectory(tensions='interp').duration
    print(f"animation of {result.solver}: the motion takes T = {T:.4g} s; {args.frames} frames at {args.fps} fps "
          f"(a {(args.frames + max(1, round(0.5 * args.fps))) / args.fps:.3g} s loop with the 0.5 s hold at the "
          f"end); made in {time.perf_counter() - t0:.1f} s")
    return 0


def _latest(directory: Path, spec: Path, args):
    """The latest ``tot solve`` result in ``directory`` when it was solved from this very spec
    (its spec.yaml has the same text) and holds an optimal result (of --solver, if given);
    else None. --grid given explicitly asks for a new solve."""
    from ..errors import TotError as _Err
    from ..saved import load_result

    if args.grid is not None or not (directory / "summary.json").is_file():
        return None
    try:
        if (directory / "spec.yaml").read_bytes() != spec.read_bytes():
            return None
        result = load_result(directory, args.solver)
    except (OSError, _Err):
        return None
    print(f"using {result.solver}'s result in {directory}/ (the latest 'tot solve' of this spec)")
    return result
