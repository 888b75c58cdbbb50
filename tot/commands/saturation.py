"""``tot saturation``: percent-saturation maps (paper Sec. 4, Fig. 3).

One-DOF spec (q = [theta]): S(eta_inf) and S(eta_2) on a grid over (tau / f_y, theta), written
to DIR/saturation.csv (columns tau_over_fy, theta_deg, S_inf, S_2; S a fraction, 1 = slack or
yield, inf = G t = tau has no solution) and DIR/saturation.png. Two one-DOF specs (e.g. the
Fig. 2 systems 1 and 2) also give DIR/fig3.png, the three panels of Fig. 3; each spec's files go
to DIR/<name>/.

Multi-DOF spec with a path: S along the path versus the load scale b = sdot^2 at zero path
acceleration, tau = c_s(s) b + g_s(s) (DIR/saturation_path.csv, columns s, b, S_inf, S_2).
Without a path: S at q0 versus the load |tau| along each coordinate direction +-e_j
(DIR/saturation_q0.csv, columns direction, tau, S_inf, S_2).

f_y in tau / f_y is max(f_y,i) (the common f_y for the paper's uniform tendons).
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

from ..errors import SpecError, TotError
from ..output import OutputDir, safe_name
from . import ui

MAX_POINTS = 1001  # grid points per axis
THETA_SPAN = 720.0  # degrees: the largest --theta range (1 degree steps: at most 721 rows)


def register(sub) -> None:
    p = sub.add_parser("saturation", help="percent-saturation level curves (Fig. 3) and maps")
    p.add_argument("spec", nargs="+", help="YAML problem spec(s); two one-DOF specs also give fig3.png")
    p.add_argument("--out", help="output directory (default ./tot_out/<name> or ./tot_out/saturation)")
    p.add_argument("--tau-max", type=float, default=0.6, help="one DOF: |tau| / f_y range (default 0.6)")
    p.add_argument("--theta", default="5,175", help="one DOF: theta range in degrees (default 5,175)")
    p.add_argument("--points", type=int, default=101, help="grid points per axis (default 101; theta: 1 deg steps)")
    p.add_argument("--format", choices=("png", "svg", "pdf"), default="png",
                   help="plot file format (default png, 150 dpi)")
    p.set_defaults(func=run)


def _ext(args) -> str:
    return getattr(args, "format", None) or "png"


def _theta_range(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in text.split(","))
    except ValueError:
        raise SpecError(f"--theta: expected 'min,max' in degrees, got {text[:40]!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise SpecError(f"--theta: need finite min < max, got {text[:40]!r}")
    if hi - lo > THETA_SPAN or max(abs(lo), abs(hi)) > 10 * THETA_SPAN:
        raise SpecError(f"--theta: the range may span at most {THETA_SPAN:g} degrees, got {text[:40]!r}")
    return lo, hi


# ----------------------------------------------------------------------------- one DOF

def _write_csv(path: Path, header, rows) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            w.writerow([f"{x:.10g}" if isinstance(x, float) else x for x in r])


def _sustainable(tau, S):
    """Largest |tau| on the grid with every |tau'| <= |tau| admissible, per theta row."""
    import numpy as np

    from .. import allocation as al

    out = []
    for row in S:
        ok = np.abs(tau)[row <= 1 + al.FEAS_TOL]
        bad = np.abs(tau)[~(row <= 1 + al.FEAS_TOL)]
        lim = bad.min() if bad.size else np.inf
        out.append(ok[ok < lim].max() if np.any(ok < lim) else 0.0)
    return np.array(out)


def _report_one_dof(name, tau, th, S_inf, S_2) -> None:
    import numpy as np

    from .. import allocation as al

    ui.say(f"{name}: one DOF, {th.size} x {tau.size} grid, theta {th[0]:g}..{th[-1]:g} deg, "
          f"tau/f_y {tau[0]:g}..{tau[-1]:g}")
    for label, S in (("eta_inf (min-max)", S_inf), ("eta_2 (least squares)", S_2)):
        sus = _sustainable(tau, S)
        k = int(np.argmin(sus))
        i, j = np.unravel_index(np.argmax(np.where(np.isfinite(S), S, -1)), S.shape)
        frac = float(np.mean(~(S <= 1 + al.FEAS_TOL)))
        ui.say(f"  {label:22s} worst theta {th[k]:7.2f} deg sustains |tau|/f_y <= {sus[k]:.4f}; "
              f"best {sus.max():.4f}; max S {S[i, j]:.3f} at (tau/f_y {tau[j]:+.3f}, theta {th[i]:.1f}); "
              f"{100 * frac:.1f}% of grid saturated")
    n_inf = int(np.sum(~np.isfinite(S_inf)))
    if n_inf:
        ui.say(f"  {n_inf} grid points have no solution of G t = tau (rank drop), S = inf")


def _one_dof(model, args, out: Path, name: str):
    from ..allocation.maps import one_dof_grid
    from ..plots import saturation as ps

    tau, th, S_inf, S_2 = one_dof_grid(model, args.tau_max, _theta_range(args.theta), args.points)
    out.mkdir(parents=True, exist_ok=True)
    rows = ((float(tau[j]), float(th[i]), float(S_inf[i, j]), float(S_2[i, j]))
            for i in range(th.size) for j in range(tau.size))
    _write_csv(out / "saturation.csv", ["tau_over_fy", "theta_deg", "S_inf", "S_2"], rows)
    ps.one_dof(tau, th, S_inf, S_2, out / f"saturation.{_ext(args)}", name)
    _report_one_dof(name, tau, th, S_inf, S_2)
    return tau, th, S_inf, S_2


# ----------------------------------------------------------------------------- multi DOF

def _path_map(model, path, out: Path, name: str, n: int, ext: str = "png") -> None:
    import numpy as np

    from .. import allocation as al

    from ..plots import saturation as ps

    s = np.linspace(0.0, 1.0, n)
    q, qs, qss = path(s, 0), path(s, 1), path(s, 2)
    c_s, g_s, Gs = [], [], []
    for k in range(n):
        _, c, g, G = model.path_coeffs(q[k], qs[k], qss[k])
        c_s.append(np.asarray(c).ravel())
        g_s.append(np.asarray(g).ravel())
        Gs.append(np.asarray(G))
    c_s, g_s, Gs = np.array(c_s), np.array(g_s), np.array(Gs)
    # load scale: b from 0 to 1.5 x the largest b at which least squares reaches S = 1
    t0 = al.least_squares_batch(Gs, g_s, model.t_min, model.t_max)
    t1 = al.least_squares_batch(Gs, g_s + c_s, model.t_min, model.t_max)
    box = al.TensionBox(model.t_min, model.t_max)
    S0 = box.saturation(t0)
    slope = np.max(np.abs(box.d * (t1 - t0)), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        b_sat = np.where(slope > 0, (1 - S0) / slope, np.nan)
    b_max = 1.5 * float(np.nanmax(b_sat)) if np.any(np.isfinite(b_sat) & (b_sat > 0)) else 1.0
    pos = b_sat[np.isfinite(b_sat) & (b_sat > 0)]
    if pos.size and b_max > 30 * float(np.median(pos)):
        # one spike (c_s ~ 0 somewhere) would flatten a linear axis: geometric grid, log axis
        b = np.geomspace(0.05 * float(np.min(pos)), b_max, n)
    else:
        b = np.linspace(0.0, b_max, n)
    S_inf = np.empty((n, n))
    alloc = al.MinMaxAllocator(model.t_min, model.t_max)
    for k in range(n):
        for i, bi in enumerate(b):
            S_inf[i, k] = alloc(Gs[k], c_s[k] * bi + g_s[k]).S
    t2 = al.least_squares_batch(np.repeat(Gs[None], n, axis=0).reshape(n * n, *Gs.shape[1:]),
                                (b[:, None, None] * c_s[None] + g_s[None]).reshape(n * n, -1),
                                model.t_min, model.t_max)
    S_2 = box.saturation(t2).reshape(n, n)
    out.mkdir(parents=True, exist_ok=True)
    rows = ((float(s[k]), float(b[i]), float(S_inf[i, k]), float(S_2[i, k]))
            for k in range(n) for i in range(n))
    _write_csv(out / "saturation_path.csv", ["s", "b", "S_inf", "S_2"], rows)
    ps.path_map(s, b, S_inf, S_2, out / f"saturation_path.{ext}", name)
    ui.say(f"{name}: {model.n} DOF, {model.m} tendons; S along the path versus b = sdot^2 (sddot = 0)")
    for label, S in (("eta_inf (min-max)", S_inf), ("eta_2 (least squares)", S_2)):
        ok = S <= 1 + al.FEAS_TOL
        b_ok = np.array([b[:np.argmin(col) if not col.all() else n][-1] if col[0] else -1.0
                         for col in ok.T])
        k = int(np.argmin(b_ok))
        msg = "inadmissible even at rest" if b_ok[k] < 0 else f"b = sdot^2 <= {b_ok[k]:.4g} 1/s^2"
        ui.say(f"  {label:22s} worst s = {s[k]:.3f}: {msg}")


def _structural(spec, model, path) -> None:
    """A path the pre-check finds infeasible for a structural reason (a joint whose tendons all
    pull one way, tot.model.diagnose) fails here with the message and s of ``tot solve``."""
    from ..feasibility import structural_error
    from ..problem import Problem

    err = structural_error(Problem.from_spec(spec, model=model, _path=path))
    if err is not None:
        raise err


def _q0_map(model, q0, out: Path, name: str, n: int, ext: str = "png") -> None:
    import numpy as np

    from .. import allocation as al

    from ..plots import saturation as ps

    G = model.eval("G", q0)
    f_y = float(np.max(model.t_max))
    # load range: up to the largest |tau| any single tendon set could give along a coordinate
    tau_max = 1.2 * f_y * float(np.max(np.sum(np.abs(G), axis=1)))
    scale = np.linspace(0.0, tau_max, n)
    alloc = al.MinMaxAllocator(model.t_min, model.t_max)
    curves, rows, worst = {}, [], []
    from ..trajectory import coord_units
    for j, cname in enumerate(model.coords):
        for sign in (+1, -1):
            label = f"{'+' if sign > 0 else '-'}{cname}"
            u = np.zeros(model.n)
            u[j] = sign
            si = np.array([alloc(G, u * x).S for x in scale])
            t2 = al.least_squares_batch(np.repeat(G[None], n, axis=0), scale[:, None] * u,
                                        model.t_min, model.t_max)
            s2 = al.TensionBox(model.t_min, model.t_max).saturation(t2)
            curves[label] = (si, s2)
            rows += [(label, float(x), float(a), float(c)) for x, a, c in zip(scale, si, s2)]
            okk = si <= 1 + al.FEAS_TOL
            worst.append((float(scale[:np.argmin(okk)][-1]) if not okk.all() and okk[0] else
                          (float(scale[-1]) if okk.all() else -1.0), label, coord_units(cname)[3]))
    out.mkdir(parents=True, exist_ok=True)
    _write_csv(out / "saturation_q0.csv", ["direction", "tau", "S_inf", "S_2"], rows)
    ps.directions(scale, curves, out / f"saturation_q0.{ext}", name)
    ui.say(f"{name}: {model.n} DOF, {model.m} tendons; the spec has no path: saturation at q0 = "
          f"{list(np.round(q0, 4))} versus load along each coordinate (along-path map needs a path)")
    S_rest = al.allocate(G, np.zeros(model.n), model.t_min, model.t_max).S
    ui.say(f"  at tau = 0: S(eta_inf) = {S_rest:.4f}")
    for lim, label, unit in sorted(worst)[:4]:
        ui.say(f"  worst direction {label:>14s}: sustains |tau| <= {lim:.4g} {unit}" if lim >= 0 else
              f"  worst direction {label:>14s}: inadmissible at zero load")


# ----------------------------------------------------------------------------- run

def run(args) -> int:
    import numpy as np

    from ..spec import load_spec

    if not 3 <= args.points <= MAX_POINTS:
        raise SpecError(f"--points: need 3 to {MAX_POINTS}, got {args.points}")
    if not (args.tau_max > 0 and math.isfinite(args.tau_max)):
        raise SpecError(f"--tau-max: need a positive number, got {args.tau_max}")
    _theta_range(args.theta)  # checked before any work
    with ui.status("reading the specs"):
        specs = [load_spec(p) for p in args.spec]
    default = Path("tot_out") / (safe_name(specs[0].name) if len(specs) == 1 else "saturation")
    target = OutputDir(args.out, default=default, owner="saturation")
    subdirs = [safe_name(s.name) for s in specs]
    if len(specs) > 1 and len(set(subdirs)) < len(subdirs):
        subdirs = [f"{k}_{n}" for k, n in enumerate(subdirs)]
    grids = []
    with target.staging() as base:
        for spec, sub in zip(specs, subdirs):
            with ui.status(f"building the model of {spec.name}"):
                from ..model.build import build_model

                model = build_model(spec)
            if model.m == 0:
                raise TotError(f"{spec.name}: the spec has no tendons; nothing to allocate")
            out = base if len(specs) == 1 else base / sub
            with ui.status(f"saturation map of {spec.name}"):
                if model.n == 1:
                    grids.append((spec.name, _one_dof(model, args, out, spec.name)))
                    continue
                path = None
                if spec.path is not None:
                    from ..path import make_path

                    path = make_path(spec, model)
                if path is not None:
                    _structural(spec, model, path)
                    _path_map(model, path, out, spec.name, args.points, _ext(args))
                elif spec.q0 is not None:
                    _q0_map(model, np.asarray(spec.q0, dtype=float), out, spec.name, args.points, _ext(args))
                else:
                    raise SpecError(f"{spec.name}: a multi-DOF spec needs a path or q0 for a saturation map")
        if len(grids) >= 2:
            from ..plots import saturation as ps

            (n1, (tau1, th1, Si1, _)), (n2, (tau2, th2, Si2, S22)) = grids[:2]
            ps.fig3([(tau1, th1, Si1, f"{n1}, p = inf"), (tau2, th2, Si2, f"{n2}, p = inf"),
                     (tau2, th2, S22, f"{n2}, p = 2")], base / f"fig3.{_ext(args)}")
            ui.say(f"fig3.{_ext(args)}: Fig. 3: (a) {n1} p = inf, (b) {n2} p = inf, (c) {n2} p = 2")
        files = sorted(str(f.relative_to(base)) for f in base.rglob("*") if f.is_file())
    ui.say(f"wrote {', '.join(files)} in {target.path}/")
    return 0
