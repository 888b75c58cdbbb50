"""The comparisons of issue 12 (paper Sec. 6), measured: writes benchmarks/feedback_results.md and
benchmarks/feedback_*.png.

    python benchmarks/feedback.py [--seed S] [--bandwidth-only]

1. Open loop, nominal feedback, robust feedback (k_d = 1.5 x the bound of (5)) and robust with
   k_d at a tenth of the bound, on the two-link manipulator and Plant 1: 10 % parameter error,
   sinusoidal disturbance of 5 % of the peak planned |tau_i| at 2 Hz, ideal tendons, 1 kHz.
   The reference is the minimum-time (reachability, N = 1000) solution for the spec's margin
   and for margin delta = 0.5 (room for feedback inside the tension box).
2. Min-max (eta_inf) against least-squares (eta_2) null-space allocation in the loop, Plant 1.
3. Finite tendon bandwidth T_a = 20 ms: the bang-bang reference against the smooth
   (rate-bounded, tot.smoothing) one; skipped with a note when tot.smoothing is not installed.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tot.control import simulate  # noqa: E402
from tot.problem import Problem  # noqa: E402
from tot.solvers.base import get_solver  # noqa: E402

KEYS = (("max abs(z)", "max_tracking_error", ".3g"), ("final abs(z)", "final_tracking_error", ".3g"),
        ("clipped steps", "clipped_steps", "d"), ("min gamma [N]", "min_margin", ".3g"),
        ("abs(k_d)", "kd", ".3g"), ("(5) ratio", "gain_condition", ".3g"), ("V1 increase", "lyapunov_increase", ".2g"),
        ("error bound", "error_bound", ".3g"), ("max dt/dt [N/s]", "max_tension_rate", ".3g"))


def fmt(v, f):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, f)


def row(label, sim):
    return "| " + " | ".join([label] + [fmt(sim.stats[k], f) for _, k, f in KEYS]) + " |"


def header(first):
    return ["| " + " | ".join([first] + [h for h, _, _ in KEYS]) + " |", "|" + "---|" * (len(KEYS) + 1)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--bandwidth-only", action="store_true",
                    help="re-measure only part 3 and replace its section of feedback_results.md")
    args = ap.parse_args()
    if args.bandwidth_only:
        path = ROOT / "benchmarks" / "feedback_results.md"
        old = path.read_text()
        head = old[:old.index("## Finite tendon bandwidth")] if "## Finite tendon bandwidth" in old else old
        text = head + "\n".join(bandwidth(args.seed)) + "\n"
        path.write_text(text)
        print(text)
        return
    from tot.plots import control as pc

    out = ROOT / "benchmarks"
    lines = ["# Feedback (issue 12): measured comparisons", "",
             f"`python benchmarks/feedback.py --seed {args.seed}`. Plant: parameters off by 10 % (seed {args.seed}), "
             "disturbance d_w a 2 Hz sinusoid of 5 % of the peak planned abs(tau_i), ideal tendons unless stated, "
             "control at 1 kHz (zero-order hold), default gains (Lambda = K_r scale = max(10, 5/T) 1/s). "
             "'(5) ratio' is max over the run of norm(d_t)_inf / ((1 - g_bar) abs(k_d)): at most 1 means (5) held; "
             "'V1 increase' the largest increase of V1 between samples outside the boundary layer; "
             "'error bound' the boundary-layer prediction for max abs(z).", ""]
    kw = dict(uncertainty=0.1, disturbance=0.05, seed=args.seed)
    for fname in ("two_link_pulley", "plant1"):
        base = Problem.from_file(ROOT / "problems" / f"{fname}.yaml")
        for margin in (base.margin, 0.5):
            p = base.replace(margin=margin)
            ref = get_solver("reachability").solve(p, grid=1000)
            sims = [simulate(p, ref, controller=c, **kw) for c in ("open-loop", "nominal", "robust")]
            weak = simulate(p, ref, controller="robust", kd_factor=0.1, **kw)
            lines += [f"## {fname}, reference margin delta = {margin} (T = {ref.duration:.4g} s)", ""]
            lines += header("controller")
            lines += [row(s.controller, s) for s in sims] + [row("robust, k_d = (5) / 10", weak), ""]
            tag = f"{fname}_delta{margin:g}"
            pc.comparison(sims + [weak], out / f"feedback_{tag}.png", f"{fname} (delta = {margin:g}): tracking error")
            lines += [f"![tracking error](feedback_{tag}.png)", ""]
            print("\n".join(lines[-8:]), flush=True)
    p = Problem.from_file(ROOT / "problems" / "plant1.yaml")
    lines += ["## Min-max against least-squares null-space allocation in the loop (Plant 1)", ""]
    lines += header("margin, controller, allocator")
    for margin in (1.0, 0.5):
        pm = p.replace(margin=margin)
        ref = get_solver("reachability").solve(pm, grid=1000)
        for ctl in ("nominal", "robust"):
            for a in ("least_squares", "minmax"):
                s = simulate(pm, ref, controller=ctl, allocator=a, **kw)
                lines.append(row(f"delta = {margin:g}, {ctl}, {a}", s))
    lines.append("")
    lines += bandwidth(args.seed)
    text = "\n".join(lines) + "\n"
    (out / "feedback_results.md").write_text(text)
    print(text)


RATE = 500.0  # N/s, the smooth reference's tension-rate bound (5 f_y per second)


def bandwidth(seed: int) -> list[str]:
    lines = ["## Finite tendon bandwidth (T_a = 20 ms): bang-bang against smooth reference", "",
             f"Smooth reference: tot.smoothing.smooth(problem, rate={RATE:g} N/s) (spline method). Rows 'ideal plant': "
             "no parameter error or disturbance, only the tendon lag; 'P = 10 %': also the parameter error and "
             "disturbance of the tables above (robust k_d from (5) as above).", ""]
    try:
        from tot.smoothing import smooth
    except ImportError:
        return lines + ["Not measured: tot.smoothing (issue 11, branch smooth) is not in this tree.", ""]
    from tot.plots import control as pc

    lines += header("problem, reference, plant, controller")
    for fname in ("two_link_pulley", "plant1"):
        p = Problem.from_file(ROOT / "problems" / f"{fname}.yaml")
        bang = get_solver("reachability").solve(p, grid=1000)
        sm = smooth(p, rate=RATE, reference=bang)
        if sm.status.value != "optimal":
            lines.append(f"| {fname}: smooth reference {sm.status.value}: {sm.message} |")
            continue
        sims = []
        for label, ref in (("bang-bang", bang), ("smooth", sm)):
            for plant, kw in (("ideal plant", {}), ("P = 10 %", dict(uncertainty=0.1, disturbance=0.05))):
                for ctl in ("open-loop", "robust"):
                    s = simulate(p, ref, controller=ctl, T_a=0.02, seed=seed, **kw)
                    if plant != "ideal plant" and ctl == "robust":
                        sims.append(s)
                    lines.append(row(f"{fname}, {label} (T = {ref.duration:.4g} s), {plant}, {ctl}", s))
        pc.comparison(sims, ROOT / "benchmarks" / f"feedback_bandwidth_{fname}.png",
                      f"{fname}: T_a = 20 ms, P = 10 %, robust: bang-bang vs smooth")
        lines += ["", f"![bandwidth](feedback_bandwidth_{fname}.png)", ""]
    return lines + [""]


if __name__ == "__main__":
    main()
