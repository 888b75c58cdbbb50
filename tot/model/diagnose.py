"""Structural diagnosis of a tendon design at one configuration, before any solve (issue 24).

    directions   for each generalized direction e_i: is there t >= 0 with G t = +e_i, and with
                 G t = -e_i (is e_i, -e_i in the cone of G's columns; one LP each)? The cone is
                 all of R^n exactly when every +-e_i is in it; a direction whose tendons all
                 pull one way (the nonzero entries of row i of G share one sign) is never;
    prestress    S_0 = min ||D (t - t_d)||_inf over G t = 0 (the min-max tensions at tau = 0,
                 Theorem 2): S_0 < 1 iff some t strictly inside [t_min, f_y] has G t = 0; else
                 the tendons that are slack (t_j = 0) in every t >= 0 with G t = 0 are named.
                 The design needs a prestress when the tensions must stay off the lower bound:
                 a margin delta < 1 or some t_min > 0.

These are properties of G(q) alone; whether the path needs the missing direction is the
feasibility pre-check's question (tot.feasibility), whose messages use :func:`one_way_sentence`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ZERO = 1e-9  # entries of G below ZERO * max |G| are structural zeros (cos(pi/2) = 6e-17)
T_CAP = 1e6  # tensions of the cone LPs, in units of 1 / max |G|: beyond that not "pushable"


@dataclass(frozen=True)
class Direction:
    coord: str
    positive: bool  # some t >= 0 gives G t = +e_i
    negative: bool
    tendons: tuple[str, ...]  # the tendons acting on it (row i of G nonzero)
    one_sign: int  # +1 / -1: every acting tendon pulls it that way; 0: mixed (or none)

    @property
    def both(self) -> bool:
        return self.positive and self.negative


@dataclass(frozen=True)
class Structure:
    directions: tuple[Direction, ...]
    S0: float  # least saturation of a prestress (G t = 0)
    slack: tuple[str, ...]  # tendons slack in every G t = 0 (only computed when S0 >= 1)
    needs_prestress: bool

    @property
    def one_way(self) -> list[Direction]:
        return [d for d in self.directions if not d.both]

    @property
    def prestress(self) -> bool:
        return bool(self.S0 < 1 - 1e-9)

    def to_json(self) -> dict:
        return {"directions": [{"coord": d.coord, "positive": d.positive, "negative": d.negative,
                                "tendons": list(d.tendons), "one_sign": d.one_sign} for d in self.directions],
                "prestress": {"exists": self.prestress, "S0": self.S0, "slack": list(self.slack),
                              "needed": self.needs_prestress}}


def _cone(Gn: np.ndarray, rhs: np.ndarray) -> bool:
    """Whether Gn t = rhs has a solution 0 <= t <= T_CAP (HiGHS)."""
    from ..allocation.highs import linprog_highs

    m = Gn.shape[1]
    r = linprog_highs(np.zeros(m), A_eq=Gn, b_eq=rhs, bounds=[(0.0, T_CAP)] * m)
    return r.status == 0


def _scaled(G: np.ndarray) -> np.ndarray:
    G = np.asarray(G, dtype=float)
    scale = float(np.max(np.abs(G))) if G.size else 0.0
    if not np.isfinite(scale) or scale == 0:
        return np.zeros_like(G)
    Gn = G / scale
    return np.where(np.abs(Gn) <= ZERO, 0.0, Gn)


def diagnose(model, G: np.ndarray, margin: float = 1.0) -> Structure:
    """The :class:`Structure` of G (n x m) at one configuration of ``model``."""
    from ..allocation import allocate

    Gn = _scaled(G)
    n, m = Gn.shape
    names = model.tendon_names
    dirs = []
    for i in range(n):
        row = Gn[i]
        acting = tuple(names[j] for j in range(m) if row[j] != 0)
        sign = int(np.sign(row[row != 0][0])) if acting and (np.all(row >= 0) or np.all(row <= 0)) else 0
        e = np.zeros(n)
        e[i] = 1.0
        pos = sign >= 0 and bool(acting) and _cone(Gn, e)
        neg = sign <= 0 and bool(acting) and _cone(Gn, -e)
        dirs.append(Direction(model.coords[i], pos, neg, acting, sign))
    S0 = float(allocate(G, np.zeros(n), model.t_min, model.t_max).S) if m else float("inf")
    slack: tuple[str, ...] = ()
    if m and not S0 < 1 - 1e-9:
        from ..allocation.highs import linprog_highs

        out = []
        for j in range(m):  # max t_j over G t = 0, 0 <= t <= 1
            c = np.zeros(m)
            c[j] = -1.0
            r = linprog_highs(c, A_eq=Gn, b_eq=np.zeros(n), bounds=[(0.0, 1.0)] * m)
            if r.status != 0 or r.x[j] <= 1e-9:
                out.append(names[j])
        slack = tuple(out)
    needs = bool(margin < 1 or np.any(np.asarray(model.t_min) > 0))
    return Structure(tuple(dirs), S0, slack, needs)


def joint_name(model, coord: str) -> str:
    """'joint arm.l3 (arm.l3.theta)' for a chain angle, 'joint arm.elbow' for a tree's joint,
    else 'direction rod.x'."""
    chains = {b.name for b in model.spec.bodies if b.type == "chain"}
    if any(coord in b.joint_names() for b in model.spec.bodies if hasattr(b, "joint_names")):
        return f"joint {coord}"
    head, _, last = coord.rpartition(".")
    if last in ("theta", "phi") and head.split(".")[0] in chains:
        return f"joint {head} ({coord})"
    return f"direction {coord}"


def one_way_sentence(model, d: Direction) -> str:
    """Why a direction cannot be pushed both ways, for a message."""
    if not d.tendons:
        return f"{joint_name(model, d.coord)}: no tendon acts on it"
    missing = "-" if d.positive else "+" if d.negative else "+-"
    if d.one_sign:
        way = "+" if d.one_sign > 0 else "-"
        return (f"{joint_name(model, d.coord)}: its tendons ({', '.join(d.tendons[:6])}"
                f"{' ...' if len(d.tendons) > 6 else ''}) all pull one way ({way}{d.coord}), so no tensions "
                f"can push it the other way")
    return (f"{joint_name(model, d.coord)}: no tensions t >= 0 give a generalized force along {missing}{d.coord} "
            "(it is outside the cone of G's columns)")


def structural_note(model, G: np.ndarray, margin: float = 1.0) -> str:
    """'' or the sentence of the first direction the tendons cannot push both ways at G."""
    one_way = diagnose(model, G, margin).one_way
    return one_way_sentence(model, one_way[0]) if one_way else ""
