"""``tot import mjcf MODEL.xml --out SPEC.yaml``: a MuJoCo model's plant as a tot spec without a
path (tot.mujoco.importer; docs/mujoco.md). The spec is validated and its model built before
it is written (atomically); what tot cannot represent is an error naming the element."""
from __future__ import annotations

FORMATS = ("mjcf",)


def register(sub) -> None:
    p = sub.add_parser("import", help="read a model of another tool into a tot spec (mjcf: MuJoCo)")
    p.add_argument("format", choices=FORMATS, help="mjcf: MuJoCo's XML model format")
    p.add_argument("model", help="the model file (MJCF XML)")
    p.add_argument("--out", required=True, help="spec file to write ('-': stdout)")
    p.add_argument("--body", default="mj", help="name of the tree body (prefix of coordinates and nodes; default mj)")
    p.add_argument("--f-y", type=float, metavar="N",
                   help="tension bound [N] of tendons whose motor gives none (no ctrlrange / forcerange)")
    p.set_defaults(func=run)


def run(args) -> int:
    import math
    from pathlib import Path

    from ..errors import SpecError
    from ..output import JsonTarget
    from . import ui
    from .export import write_file

    out = JsonTarget(args.out, flag="--out")
    if out.stdout:
        ui.configure(data_on_stdout=True)
    if args.f_y is not None and not (args.f_y > 0 and math.isfinite(args.f_y)):
        raise SpecError(f"--f-y: must be a positive number, got {args.f_y}")
    src = Path(args.model)
    if not src.is_file():
        raise SpecError(f"{src}: no such file")
    from ..model import build_model
    from ..mujoco.importer import dump_yaml, from_mjcf
    from ..spec import load_text, parse_spec

    with ui.status(f"reading {src}"):
        data, notes = from_mjcf(src, body=args.body, f_y=args.f_y)
        text = dump_yaml(data)
        spec = parse_spec(load_text(text, "imported spec"), "imported spec")  # what will be read back
        build_model(spec)
    for line in notes:
        ui.note(line)
    write_file(out, text)
    if not out.stdout:
        n = sum(b.n_coords for b in spec.bodies)
        ui.say(f"wrote {args.out}: {n} coordinates, {len(spec.tendons)} tendons, {len(spec.anchors)} anchors")
    return 0
