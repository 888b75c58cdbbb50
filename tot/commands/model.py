"""``tot model``: build a plant's model and report n, m, rank(G), null-space dimension, and the
structural diagnosis at q (tot.model.diagnose): the directions the tendons cannot push both
ways, and whether a prestress exists."""
from __future__ import annotations

from ..output import JsonTarget
from . import ui
from .common import load, parse_vector, spec_path


def register(sub) -> None:
    p = sub.add_parser("model", help="build the model of a spec and report its structure")
    p.add_argument("spec", nargs="?", help="YAML problem spec (default: built-in two-link manipulator)")
    p.add_argument("--q", help="configuration, n comma-separated values (default: the spec's q0)")
    p.add_argument("--qdot", help="velocity, n comma-separated values (default: zero)")
    p.add_argument("--json", help="write M, V, g, G, tendon lengths and nodes at (q, qdot) to FILE "
                   "('-': to stdout)")
    p.set_defaults(func=run)


def run(args) -> int:
    js = JsonTarget(args.json)
    if js.stdout:
        ui.configure(data_on_stdout=True)
    spec = load(args.spec)
    with ui.status(f"building the model of {spec.name}"):
        import numpy as np
        from rich.table import Table
        from rich.text import Text

        from ..allocation import rank
        from ..problem import Problem

        problem = Problem.from_spec(spec)
    model = problem.model
    n, m = model.n, model.m
    q = parse_vector(args.q, n, "--q")
    q = problem.q0 if q is None else q
    qdot = parse_vector(args.qdot, n, "--qdot")
    qdot = np.zeros(n) if qdot is None else qdot
    G = model.eval("G", q) if m else np.zeros((n, 0))
    r0 = rank(G)

    table = Table(title=Text(f"{spec.name}  ({spec_path(args.spec)})"), show_header=False)
    table.add_row("generalized coordinates n", str(n))
    table.add_row("tendons m", str(m))
    table.add_row("rank G at q", str(r0))
    table.add_row("null-space dimension m - rank", str(m - r0))
    structure = None
    if m:
        from ..model.diagnose import diagnose, one_way_sentence

        structure = diagnose(model, G, problem.margin)
        bad = structure.one_way
        table.add_row("pushed both ways at q", f"all {n} directions" if not bad else
                      "\n".join(one_way_sentence(model, d) for d in bad))
        need = (" (needed: " + ("margin delta < 1" if problem.margin < 1 else "t_min > 0") + ")"
                if structure.needs_prestress else "")
        S0 = 0.0 if abs(structure.S0) < 1e-12 else structure.S0  # LP rounding (4e-16) reads as 0
        table.add_row("prestress at q (G t = 0)", f"S_0 = {S0:.4g} < 1: exists" if structure.prestress
                      else f"none (S_0 = {S0:.4g})" + (f": {', '.join(structure.slack)} slack in every "
                                                                 "G t = 0" if structure.slack else "") + need)
    if problem.path is not None and m:
        ss = np.linspace(0, 1, 201)
        c = problem.coeffs(ss)
        Gs = np.asarray(c.G).reshape(len(ss), n, m)  # (one tendon: the batch gives (N, n))
        sv = np.linalg.svd(Gs, compute_uv=False)  # one batch SVD, the ranks from it
        ranks = [rank(sv=x, shape=(n, m)) for x in sv]
        k = int(np.argmin(sv[:, -1] / sv[:, 0]))
        table.add_row("worst rank G along path", f"{min(ranks)} (smallest sigma_min/sigma_max "
                      f"{sv[k, -1] / sv[k, 0]:.3g} at s = {ss[k]:.3f})")
        table.add_row("null-space dimension along path", str(m - min(ranks)))
    ui.console().print(table)

    if args.json:
        M = model.eval("M", q)
        payload = {
            "n": n, "m": m, "q": q.tolist(), "qdot": qdot.tolist(),
            "M": M.tolist(), "V": model.eval("V", q, qdot).tolist(), "g": model.eval("g", q).tolist(),
            "G": G.tolist(), "tendon_lengths": model.eval("L", q).tolist() if m else [],
            "nodes": model.node_positions(q),
            "coords": list(model.coords), "tendons": list(model.tendon_names), "rank_G": r0,
        }
        if structure is not None:
            payload["structure"] = structure.to_json()
        js.write(payload)
        if not js.stdout:
            ui.say(f"wrote {args.json}")
    return 0
