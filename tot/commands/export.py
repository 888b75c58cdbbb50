"""``tot export mjcf SPEC --out MODEL.xml``: a spec's plant as a MuJoCo model (tot.mujoco.export;
docs/mujoco.md). The file is written atomically, after MuJoCo (when installed) has loaded it."""
from __future__ import annotations

FORMATS = ("mjcf",)


def register(sub) -> None:
    p = sub.add_parser("export", help="write a spec's plant as a model for another tool (mjcf: MuJoCo)")
    p.add_argument("format", choices=FORMATS, help="mjcf: MuJoCo's XML model format")
    p.add_argument("spec", nargs="?", help="YAML problem spec (default: built-in two-link manipulator)")
    p.add_argument("--out", required=True, help="model file to write ('-': stdout)")
    p.set_defaults(func=run)


def write_file(target, text: str, flag: str = "--out") -> None:
    """Write text to a checked target (tot.output.JsonTarget: '-' is stdout), atomically."""
    import sys

    from ..errors import TotError
    from ..output import write_text

    try:
        if target.stdout:
            sys.stdout.write(text)
            sys.stdout.flush()
        else:
            write_text(target.path, text)
    except OSError as err:
        raise TotError(f"{flag}: cannot write {target.path or 'stdout'} "
                       f"({err.strerror or type(err).__name__})") from None


def run(args) -> int:
    from ..output import JsonTarget
    from . import ui
    from .common import load

    out = JsonTarget(args.out, flag="--out")
    if out.stdout:
        ui.configure(data_on_stdout=True)
    spec = load(args.spec)
    from ..mujoco import available
    from ..mujoco.export import to_mjcf

    text = to_mjcf(spec)
    if available():
        from ..mujoco import require

        require().MjModel.from_xml_string(text)  # MuJoCo loads it (an error here is a bug of tot)
    else:
        ui.note('mujoco is not installed (pip install "tot[mujoco]"): the model was not test-loaded')
    write_file(out, text)
    if not out.stdout:
        ui.say(f"wrote {args.out}")
    return 0
