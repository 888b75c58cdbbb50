"""A Result as a function of time: s(t), q(t), qdot(t), qddot(t), tensions(t), S(t).

A solver returns a profile on an s grid with path acceleration a_k at the start and a_end_k at
the end of each segment [s_k, s_k+1] (Result.sddot, Result.sddot_end; tot.hermite).

Constant-a segments (a_end_k == a_k, every grid solver). Then b = sdot^2 is exactly linear in s
on the segment, sdot is linear in t and s(t) is quadratic in t:

    s(t) = s_k + v_k tau + a_k tau^2 / 2,   sdot(t) = v_k + a_k tau,   tau = t - t_k,

with v_k = sqrt(b_k), t_k the node times of the result, and a_k = (b_k+1 - b_k) / (2 ds_k),
the acceleration that joins the nodes exactly. q, qdot and qddot follow from the path:
q = q(s), qdot = q'(s) sdot, qddot = q'(s) sddot_k + q''(s) sdot^2 with sddot_k the result's own
acceleration of the segment (as in the samples and the certificate; it equals a_k to rounding,
~1e-13, for every solver but toppra, whose reported a differs by up to ~1e-6), and the
tensions from the model: tau = M qddot + V qdot + g by inverse dynamics, allocated by the
problem's mode (tot.certify.tensions_for) -- the same computation the certificate makes, so
at the nodes the trajectory reproduces the result's samples. With ``tensions="interp"`` the
tensions are interpolated linearly in t between the stored samples instead (exact at the
nodes, no allocation; what ``tot animate`` uses on a saved result).

Hermite segments (a_end_k != a_k, the integrator): b(s) is the cubic Hermite through
(b_k, b' = 2 a_k) and (b_k+1, b' = 2 a_end_k) and sddot = b'(s) / 2. The time from the node,
t - t_k = int_s_k^s ds / sqrt(b), is the quadrature of tot.hermite (the one that gives the
result's node times), and s(t) its inverse by safeguarded Newton on that exact time; at a
node t = t_k gives s_k exactly.

Both kinds are evaluated, once the position u in the segment is known, by tot.hermite.state on
the result's nodes (b = sdot^2): the same function and values the certificate checks
(tot.hermite.at, tot.certify), and the tensions by the certificate's inverse dynamics and
allocation; ``--export`` samples this trajectory.

Smooth results (tot.smoothing) carry their own representation, ``Result.extra["motion"]``
(tot.smoothing.motion: the time grid's exact first-order hold, or the spline b(s) with s(t) by
Newton on its exact time): a trajectory of such a result evaluates it, and its tensions are
eq. 9's of that representation, so they are C1 in t with |tdot| <= R between the samples too.

At a node the path acceleration jumps; ``side="right"`` (default, like the samples) takes the
segment that starts there, ``side="left"`` the one that ends there. Times outside [0, T] are
clipped to the ends. ``Trajectory.both_sides(t)`` doubles every node inside the span so a plot
shows the jump at every switch.
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import TotError

UNITS_ANGLE = ("rad", "rad/s", "rad/s^2", "N m")
UNITS_LENGTH = ("m", "m/s", "m/s^2", "N")


def coord_units(name: str) -> tuple[str, str, str, str]:
    """Units of q, qdot, qddot and tau for a generalized coordinate: angles (``*.theta``,
    ``*.phi``) in rad, positions in m."""
    return UNITS_ANGLE if name.rsplit(".", 1)[-1] in ("theta", "phi") else UNITS_LENGTH


@dataclass
class Samples:
    """A trajectory evaluated at times t: arrays over t (rows)."""

    t: np.ndarray
    s: np.ndarray
    sdot: np.ndarray
    sddot: np.ndarray
    q: np.ndarray  # (len t, n)
    qdot: np.ndarray
    qddot: np.ndarray
    tau: np.ndarray  # (len t, n), nan without a model
    tensions: np.ndarray  # (len t, m)
    saturation: np.ndarray  # (len t,), fraction (1 = slack or yield)
    coords: tuple[str, ...] = ()
    tendons: tuple[str, ...] = ()
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        """Number of times."""
        return len(self.t)

    def __repr__(self) -> str:
        return (f"Samples({len(self.t)} times in [{self.t[0]:.4g}, {self.t[-1]:.4g}] s, "
                f"n = {self.q.shape[1]}, m = {self.tensions.shape[1]})") if len(self.t) else "Samples(empty)"

    def columns(self) -> dict[str, tuple[str, np.ndarray]]:
        """Named columns {name: (unit, values)}: t, s, sdot, sddot, q:<coord>, qdot:<coord>,
        qddot:<coord>, tau:<coord>, tension:<tendon>, S. The export formats use these names."""
        cols = {"t": ("s", self.t), "s": ("1", self.s), "sdot": ("1/s", self.sdot), "sddot": ("1/s^2", self.sddot)}
        for key, arr, k in (("q", self.q, 0), ("qdot", self.qdot, 1), ("qddot", self.qddot, 2), ("tau", self.tau, 3)):
            for j, c in enumerate(self.coords):
                cols[f"{key}:{c}"] = (coord_units(c)[k], arr[:, j])
        for j, name in enumerate(self.tendons):
            cols[f"tension:{name}"] = ("N", self.tensions[:, j])
        if self.tendons:
            cols["S"] = ("1", self.saturation)
        return cols

    def write_csv(self, path: str | Path) -> Path:
        """One header row ``name [unit]`` then one row per time, full float precision."""
        path = Path(path)
        cols = self.columns()
        tmp = path.with_name(path.name + ".tmp")
        with tmp.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow([f"{name} [{unit}]" for name, (unit, _) in cols.items()])
            data = np.column_stack([v for _, v in cols.values()])
            for row in data:
                w.writerow([repr(float(x) + 0.0) for x in row])  # + 0.0: no "-0.0"
        tmp.replace(path)
        return path

    def write_json(self, path: str | Path) -> Path:
        """{"meta", "coords", "tendons", "units": {name: unit}, "data": {name: [values]}}."""
        from .output import write_text

        cols = self.columns()
        payload = {"meta": self.meta, "coords": list(self.coords), "tendons": list(self.tendons),
                   "units": {k: u for k, (u, _) in cols.items()},
                   "data": {k: [None if not math.isfinite(x) else float(x) for x in v] for k, (_, v) in cols.items()}}
        write_text(path, json.dumps(payload, indent=2))  # atomic (as tot.result.write_json)
        return Path(path)


def read_csv(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Read a trajectory CSV back: ({name: values}, {name: unit})."""
    with Path(path).open(newline="") as fh:
        rows = list(csv.reader(fh))
    names, units = [], {}
    for cell in rows[0]:
        name, _, unit = cell.partition(" [")
        names.append(name)
        units[name] = unit.rstrip("]")
    data = np.array([[float(x) for x in r] for r in rows[1:]], dtype=float).reshape(-1, len(names))
    return {n: data[:, k] for k, n in enumerate(names)}, units


def read_json(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Read a trajectory JSON back: ({name: values}, {name: unit})."""
    payload = json.loads(Path(path).read_text())
    data = {k: np.array([np.nan if x is None else x for x in v], dtype=float) for k, v in payload["data"].items()}
    return data, payload["units"]


class Trajectory:
    """Evaluate a solved Result at any time (see the module docstring for the construction).

    ``traj(t)`` returns :class:`Samples`; ``traj.q(t)``, ``traj.qdot(t)``, ``traj.tensions(t)``...
    return single arrays. ``traj.resample(dt)`` evaluates on a uniform time grid."""

    def __init__(self, result, problem=None, tensions: str = "model"):
        if result.status != "optimal" or len(result.s) < 2:  # (tot.result.Status is a str)
            raise TotError(f"{result.solver}: no trajectory for a {result.status.value} result")
        if tensions not in ("model", "interp"):
            raise ValueError(f"tensions: 'model' or 'interp', got {tensions!r}")
        if problem is None and (tensions == "model" or result.q.size == 0):
            raise TotError("trajectory: the result carries no problem; pass trajectory(problem)")
        self.result, self.problem, self.mode = result, problem, tensions
        self.s_nodes = np.asarray(result.s, dtype=float)
        self.v = np.asarray(result.sdot, dtype=float)
        self.t_nodes = np.asarray(result.time, dtype=float)
        self.b = b = self.v ** 2  # the nodes' b, as the certificate takes them (tot.certify.finish)
        self.a = np.diff(b) / (2 * np.diff(self.s_nodes))  # joins the nodes exactly
        sdd = np.asarray(result.sddot, dtype=float)
        self.sddot_seg = sdd if sdd.shape == self.a.shape else self.a  # the samples' a (certified)
        sde = np.asarray(getattr(result, "sddot_end", np.zeros(0)), dtype=float)
        self.sddot_end = sde if sde.shape == self.a.shape else self.sddot_seg
        self.curved = self.sddot_end != self.sddot_seg  # Hermite segments (tot.hermite)
        self.dt = np.diff(self.t_nodes)
        # a smooth result's own representation (tot.smoothing.motion): evaluated, not re-interpolated
        self.motion = result.extra.get("motion") if isinstance(getattr(result, "extra", None), dict) else None
        if problem is not None:
            self.coords = tuple(problem.model.coords)
            self.tendons = tuple(problem.model.tendon_names)
        else:
            self.coords = tuple(f"q{j}" for j in range(result.q.shape[1]))
            self.tendons = tuple(f"t{j + 1}" for j in range(result.tensions.shape[1]))

    def __repr__(self) -> str:
        return (f"Trajectory({self.result.solver}, T = {self.duration:.6g} s, {len(self.t_nodes)} nodes, "
                f"tensions by {'the model' if self.mode == 'model' else 'interpolation'})")

    @property
    def duration(self) -> float:
        """T = t(s = 1): the result's last node time."""
        return float(self.t_nodes[-1])

    # ------------------------------------------------------------------ evaluation

    def _segment(self, t, side: str):
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.t_nodes[-1])
        k = np.searchsorted(self.t_nodes, t, side="right" if side == "right" else "left") - 1
        k = np.clip(k, 0, len(self.dt) - 1)
        return t, k, t - self.t_nodes[k]

    def path_state(self, t, side: str = "right"):
        """(t, s, sdot, sddot) at times t (clipped to [0, T]): the position u in the segment from
        t (closed form on constant-a segments, Newton on the exact time on Hermite ones), then
        (s, a, b) by tot.hermite.state, the evaluation the certificate checks (tot.hermite.at)
        on the same nodes (b = sdot^2 of the result)."""
        from .hermite import state

        if self.motion is not None:
            t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.t_nodes[-1])
            tr = self.motion.state(t)
            return t, tr.s, tr.sdot, tr.a
        t, k, tau = self._segment(t, side)
        h = self.s_nodes[k + 1] - self.s_nodes[k]
        a = self.a[k]
        u = np.clip((self.v[k] * tau + 0.5 * a * tau ** 2) / h, 0.0, 1.0)  # s(t) on the chord
        u = np.where(tau >= self.dt[k], 1.0, u)  # the segment's end exactly
        c = self.curved[k]
        if np.any(c):
            u[c] = self._hermite_u(k[c], tau[c])
        s, sddot, b = state(self.s_nodes, self.b, self.sddot_seg, self.sddot_end, k, u)
        return t, np.clip(s, self.s_nodes[0], self.s_nodes[-1]), np.sqrt(np.maximum(b, 0.0)), sddot

    def _hermite_u(self, k, tau):
        """Positions u in Hermite segments k at times tau after their start nodes."""
        from .hermite import invert

        h = self.s_nodes[k + 1] - self.s_nodes[k]
        b0, b1 = self.b[k], self.b[k + 1]
        m0, m1 = 2 * self.sddot_seg[k] * h, 2 * self.sddot_end[k] * h
        return invert(b0, b1, m0, m1, h, tau, self.dt[k])

    def __call__(self, t, side: str = "right") -> Samples:
        """Every quantity at times t (scalar or array)."""
        p = self.problem
        if self.motion is not None and p is not None and self.mode == "model":
            return self._smooth_samples(t)
        t, s, sdot, sddot = self.path_state(t, side)
        if p is not None:
            path = p.require_path()
            q, qs, qss = path(s, 0), path(s, 1), path(s, 2)
            qdot = qs * sdot[:, None]
            qddot = qs * sddot[:, None] + qss * (sdot ** 2)[:, None]
            tau, ten, sat = self._dynamics(q, qdot, qddot, t)
        else:
            r = self.result
            q, qdot, qddot = (np.column_stack([np.interp(t, r.time, x[:, j]) for j in range(x.shape[1])])
                              for x in (r.q, r.qdot, r.qddot))
            tau = np.full_like(q, np.nan)
            ten, sat = self._interp_tensions(t)
        meta = {"solver": self.result.solver, "allocation": self.result.allocation, "grid": self.result.grid,
                "duration": self.duration, "tensions": self.mode}
        if p is not None:
            meta["problem"] = p.name
        return Samples(t, s, sdot, sddot, q, qdot, qddot, tau, ten, sat, self.coords, self.tendons, meta)

    def _meta(self) -> dict:
        meta = {"solver": self.result.solver, "allocation": self.result.allocation, "grid": self.result.grid,
                "duration": self.duration, "tensions": self.mode}
        if self.problem is not None:
            meta["problem"] = self.problem.name
        return meta

    def _smooth_samples(self, t) -> Samples:
        """A smooth result: s(t) and the tensions of its own representation (eq. 9), C1 in t."""
        from .recompute import dynamics as _dynamics

        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.t_nodes[-1])
        tr, ev = self.motion.evaluate(t)
        p = self.problem
        tau, _ = _dynamics(p, ev["q"], ev["qdot"], ev["qddot"]) if p.needs_dynamics else (np.full_like(ev["q"], np.nan), None)
        if p.has_tendons:
            ten = ev["t"]
            sat = p.box.saturation(ten)
        else:
            ten, sat = np.zeros((len(t), 0)), np.full(len(t), np.nan)
        meta = {**self._meta(), "representation": type(self.motion).__name__}
        return Samples(t, tr.s, tr.sdot, tr.a, ev["q"], ev["qdot"], ev["qddot"], tau, ten, sat,
                       self.coords, self.tendons, meta)

    def _dynamics(self, q, qdot, qddot, t):
        p = self.problem
        N = len(q)
        if not p.needs_dynamics:
            return np.full_like(q, np.nan), np.zeros((N, 0)), np.full(N, np.nan)
        from .recompute import dynamics as _dynamics

        tau, G = _dynamics(p, q, qdot, qddot)  # the certificate's inverse dynamics (one batch call)
        if not p.has_tendons:
            return tau, np.zeros((N, 0)), np.full(N, np.nan)
        if self.mode == "interp":
            ten, sat = self._interp_tensions(t)
            return tau, ten, sat
        from .recompute import tensions_for

        ten, sat = tensions_for(p, G, tau)
        return tau, ten, sat

    def _interp_tensions(self, t):
        r = self.result
        m = r.tensions.shape[1] if r.tensions.ndim == 2 else 0
        if m == 0:
            return np.zeros((len(t), 0)), np.full(len(t), np.nan)
        ten = np.column_stack([np.interp(t, r.time, r.tensions[:, j]) for j in range(m)])
        if self.problem is not None:
            t_min, t_max = self.problem.model.t_min, self.problem.model.t_max
            sat = np.max(np.abs(2 * (ten - 0.5 * (t_min + t_max)) / (t_max - t_min)), axis=1)
        else:
            sat = np.interp(t, r.time, r.saturation)
        return ten, sat

    def s(self, t):
        """Path parameter s(t) (piecewise quadratic on constant-a segments)."""
        return self.path_state(t)[1]

    def sdot(self, t):
        """Path speed sdot(t) [1/s] (piecewise linear in t on constant-a segments)."""
        return self.path_state(t)[2]

    def q(self, t):
        """Configuration q(t), (len t, n)."""
        return self(t).q

    def qdot(self, t):
        """Velocity q'(s) sdot, (len t, n)."""
        return self(t).qdot

    def qddot(self, t, side: str = "right"):
        """Acceleration q' sddot + q'' sdot^2, (len t, n); ``side`` at the nodes (jumps there)."""
        return self(t, side).qddot

    def tensions(self, t, side: str = "right"):
        """Tendon tensions (len t, m) [N], by the model (or interpolated, ``tensions="interp"``)."""
        return self(t, side).tensions

    def saturation(self, t, side: str = "right"):
        """Percent saturation S(t) as a fraction (1 = slack or yield)."""
        return self(t, side).saturation

    # ------------------------------------------------------------------ grids

    def resample(self, dt: float | None = None, n: int | None = None) -> Samples:
        """Samples on the uniform grid t_k = k dt, k = 0 .. ceil(T / dt) (the last time is
        clipped to T when dt does not divide it). Give dt [s] or n (points, default: as many
        as the result's nodes)."""
        T = self.duration
        if dt is None:
            n = len(self.t_nodes) if n is None else int(n)
            if n < 2:
                raise ValueError(f"n: need at least 2 points, got {n}")
            t = np.linspace(0.0, T, n)
        else:
            if not (dt > 0 and math.isfinite(dt)):
                raise ValueError(f"dt: need a positive time step, got {dt!r}")
            k = int(math.ceil(T / dt - 1e-9))
            t = np.minimum(dt * np.arange(k + 1), T)
        out = self(t)
        out.meta["dt"] = float(dt) if dt is not None else float(t[1] - t[0])
        return out

    def both_sides(self, t=None) -> Samples:
        """Samples with every node inside (0, T) taken twice, left and right of the jump of
        the path acceleration (t is the node times when omitted): a plot of the result shows
        the value on both sides of every switch instead of a one-sample spike."""
        t = self.t_nodes if t is None else np.sort(np.asarray(t, dtype=float))
        inner = (t > 0) & (t < self.duration)
        left, right = self(t[inner], side="left"), self(t, side="right")
        order = np.argsort(np.concatenate([t[inner], t]), kind="stable")  # left limit first
        fields = ("t", "s", "sdot", "sddot", "q", "qdot", "qddot", "tau", "tensions", "saturation")
        merged = (np.concatenate([getattr(left, f), getattr(right, f)])[order] for f in fields)
        return Samples(*merged, right.coords, right.tendons, right.meta)


# ---------------------------------------------------------------------- saved results
