"""Switch-point candidates of the switching-point integrator on the MVC (Sec. 5, Theorem 2;
tot.solvers.integrator), each located on the exactly evaluated rows (tot.solvers.integrator.phase):

    tangent        Delta(s) = 2 a_mvc(s) - b_mvc'(s) changes sign from + to - (Brent's method);
                   where Delta jumps instead, the kink of the MVC (its active pair of rows
                   changes; bisection to 1e-15);
    discontinuity  the MVC jumps (bisection); the path's knots (a spline's third derivative
                   jumps, the MVC may kink); on the velocity cap b_max (first-order limits), where
                   following it starts or stops being admissible, where the MVC changes between
                   the cap and the rows, where the joint that limits the speed changes;
    singular       a row's A_i(s) crosses zero where that row bounds the MVC: b* = -C_i / B_i, left
                   along the L'Hopital slope a* = -(B_i' b* + C_i') / (A_i' + 2 B_i).

A spurious candidate is harmless (its curves leave the MVC at once); a missed one leaves a gap
that the integrator's check reports, naming the rows active there (:func:`active_text`).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from ...constraints.mvc import bounds, mvc_rows
from .curves import Candidate

SAME_S = 1e-7  # candidates closer than this in s (and 1e-9 in b) are one point
CAP_STEP = 1e-6  # one-sided differences of the velocity cap for its slope


def candidates(tab) -> list[Candidate]:
    """Every candidate on the table's MVC (tab: tot.solvers.integrator.exact_table.ExactTable), in s order;
    candidates at one point (within SAME_S) ordered singular, discontinuity, tangent."""
    s, m = tab.s, tab.mvc
    fin = np.isfinite(m) & (m > 0)
    out: list[Candidate] = []
    if not np.any(fin):
        return out
    mm = np.where(fin, m, 0.0)
    f_m, g_m = bounds(tab.A, tab.B, tab.C, mm)
    dyn = fin & (tab.b_dyn <= tab.b_max)
    slope = np.gradient(mm, s)
    delta = 2 * np.where(np.isfinite(g_m), g_m, f_m) - slope
    # tangent: + -> - on dynamic portions
    sc = np.where(dyn[:-1] & dyn[1:] & (delta[:-1] > 0) & (delta[1:] <= 0))[0]
    for j in sc:
        out.append(_tangent(tab, s[j], s[j + 1], delta[j], delta[j + 1]))
    # discontinuities: jumps of the MVC
    db = np.abs(np.diff(mm))
    nb = np.maximum(np.concatenate([[0], db[:-1]]), np.concatenate([db[1:], [0]]))
    jump = fin[:-1] & fin[1:] & (db > 20 * nb + 1e-3 * np.maximum(mm[:-1], mm[1:]))
    for j in np.where(jump)[0]:
        out.append(_discontinuity(tab, s[j], s[j + 1]))
    # velocity cap: where following it starts or stops being admissible, where the MVC changes
    # between the cap and the rows, where the joint that limits the speed changes (a kink)
    if np.any(fin & ~dyn):
        out.extend(_cap_points(tab))
    # the path's knots (a spline's third derivative jumps there: the MVC may have a kink)
    knots = np.asarray(getattr(tab.problem.path, "knots", []), dtype=float)
    for x in knots[(knots > 0) & (knots < 1)]:
        mk = float(tab.exact_mvc(np.array([x]))[0][0])
        if np.isfinite(mk) and mk > 0:
            out.append(Candidate(float(x), mk, "discontinuity"))
    # dynamic singularities
    out.extend(_singular(tab))
    out.sort(key=lambda c: c.s)
    out = [c for c in out if 0.0 <= c.s <= 1.0 and np.isfinite(c.b) and c.b > 0]
    # candidates at one point (a singular point also shows as a tangent one): singular first
    rank = {"singular": 0, "discontinuity": 1, "tangent": 2}
    i = 0
    while i < len(out):
        j = i + 1
        while j < len(out) and out[j].s - out[j - 1].s <= SAME_S:
            j += 1
        out[i:j] = sorted(out[i:j], key=lambda c: rank.get(c.kind, 3))
        i = j
    return out


def _cap_points(tab) -> list[Candidate]:
    """Switch-point candidates of the velocity cap b_max (first-order limits), located exactly
    (bisection on the exactly evaluated state, to 1e-15 in s): the state at s is (the MVC is
    the cap, the cap is followable to the right: 2 f <= b_max' <= 2 g there, the joint whose
    speed limit is the cap); a candidate wherever it changes between table points."""
    s = tab.s
    st = _cap_state(tab, s)
    out = []
    change = np.flatnonzero(np.any(st[:, :-1] != st[:, 1:], axis=0))
    for j in change:
        lo, hi = float(s[j]), float(s[j + 1])
        a = st[:, j]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if not lo < mid < hi:
                break
            if np.array_equal(_cap_state(tab, np.array([mid]))[:, 0], a):
                lo = mid
            else:
                hi = mid
        for x in (lo, hi):
            m = float(tab.exact_mvc(np.array([x]))[0][0])
            if np.isfinite(m) and m > 0:
                out.append(Candidate(x, m, "discontinuity"))
    return out


def _tangent(tab, sa, sb, da, db) -> Candidate:
    e = 1e-6

    def delta(x):
        mv, can = tab.exact_mvc(np.array([x - e, x, x + e]))
        f, g = bounds(can.A[1:2], can.B[1:2], can.C[1:2], mv[1:2])
        am = g[0] if np.isfinite(g[0]) else f[0]
        return 2 * am - (mv[2] - mv[0]) / (2 * e), mv[1]

    try:
        lo, hi = delta(sa)[0], delta(sb)[0]
        if lo > 0 >= hi:
            x = brentq(lambda x: delta(x)[0], sa, sb, xtol=1e-13, rtol=1e-12)
        else:
            x = sa + (sb - sa) * da / (da - db)
        kink = _pair_change(tab, x - 4 * e, x + 4 * e)
        if kink is not None:  # Delta jumps at a kink of the MVC (its active pair of rows changes)
            return kink
        return Candidate(float(x), float(delta(x)[1]), "tangent")
    except (RuntimeError, ValueError):
        x = sa + (sb - sa) * da / (da - db)
        return Candidate(float(x), float(tab.mvc_at(x)), "tangent")


def _pair_change(tab, sa, sb) -> Candidate | None:
    """Where the pair of rows active on the MVC (upper, lower) changes in [sa, sb], by
    bisection to 1e-15 (a kink of the MVC), or None if it is the same pair at both ends."""
    sa, sb = max(sa, 0.0), min(sb, 1.0)
    pa, pb = _mvc_pair(tab, np.array([sa, sb]))
    if np.array_equal(pa, pb):
        return None
    for _ in range(60):
        mid = 0.5 * (sa + sb)
        if not sa < mid < sb:
            break
        if np.array_equal(_mvc_pair(tab, np.array([mid]))[0], pa):
            sa = mid
        else:
            sb = mid
    mv = tab.exact_mvc(np.array([sa, sb]))[0]
    x = sa if mv[0] <= mv[1] else sb
    return Candidate(float(x), float(min(mv)), "tangent")


def _discontinuity(tab, sa, sb) -> Candidate:
    """Bisect the jump of the MVC between sa and sb; the candidate is the lower side."""
    try:
        ma, mb = tab.exact_mvc(np.array([sa, sb]))[0]
        for _ in range(40):
            mid = 0.5 * (sa + sb)
            mm = tab.exact_mvc(np.array([mid]))[0][0]
            if abs(mm - ma) < abs(mm - mb):
                sa, ma = mid, mm
            else:
                sb, mb = mid, mm
        mv = np.array([ma, mb])
    except RuntimeError:
        mv = np.array([tab.mvc_at(sa), tab.mvc_at(sb)])
    x = sa if mv[0] <= mv[1] else sb
    return Candidate(float(x), float(min(mv)), "discontinuity")


def _singular(tab) -> list[Candidate]:
    A = tab.A
    out = []
    sgn = np.sign(A)
    cross = (sgn[:-1] * sgn[1:] < 0) | ((sgn[:-1] == 0) & (sgn[1:] != 0))
    for j, i in zip(*np.where(cross)):
        sa, sb = tab.s[j], tab.s[j + 1]
        x = sa if A[j, i] == 0 else sa + (sb - sa) * A[j, i] / (A[j, i] - A[j + 1, i])
        # a cheap pre-filter on the table: the row must be near-active on the MVC there
        Bi = tab.B[j, i] + (x - sa) / (sb - sa) * (tab.B[j + 1, i] - tab.B[j, i])
        Ci = tab.C[j, i] + (x - sa) / (sb - sa) * (tab.C[j + 1, i] - tab.C[j, i])
        if Bi <= 0:
            continue
        bstar = -Ci / Bi
        if not (0 < bstar <= tab.mvc_at(x) * (1 + 1e-2) + 1e-12):
            continue
        c = _singular_exact(tab, i, x, sa, sb)
        if c is not None:
            out.append(c)
    return out


def _singular_exact(tab, i, x, sa, sb) -> Candidate | None:
    e = 1e-6
    try:
        for _ in range(3):  # secant refinement of A_i(x) = 0 on exact rows
            can = tab.exact(np.array([x - e, x + e]))
            Aa, Ab = can.A[0, i], can.A[1, i]
            if Ab == Aa:
                break
            x = float(np.clip(x - e - 2 * e * Aa / (Ab - Aa), sa, sb))
        can = tab.exact(np.array([x - e, x, x + e]))
        if can.A.shape[1] != tab.n_rows:
            raise RuntimeError
    except RuntimeError:
        return None
    A, B, C = can.A, can.B, can.C
    if B[1, i] <= 0:
        return None
    bstar = -C[1, i] / B[1, i]
    others = np.ones(A.shape[1], bool)
    others[i] = False
    m_others = mvc_rows(A[1:2, others], B[1:2, others], C[1:2, others], can.b_max[1:2])[0]
    if not (0 < bstar <= m_others * (1 + 1e-9)):
        return None
    dA, dB, dC = ((X[2, i] - X[0, i]) / (2 * e) for X in (A, B, C))
    den = dA + 2 * B[1, i]
    if den == 0:
        return None
    astar = -(dB * bstar + dC) / den
    f, g = bounds(A[1:2, others], B[1:2, others], C[1:2, others], np.array([bstar]))
    astar = float(np.clip(astar, f[0], g[0]))
    return Candidate(float(x), float(bstar), "singular", astar)


def _cap_state(tab, x: np.ndarray) -> np.ndarray:
    """(3, K) integer state of the velocity cap at x: on the cap (the MVC is b_max, not the rows),
    followable to the right (2 f <= b_max' <= 2 g at b_max, b_max' one-sided of second order with
    step CAP_STEP, a relative margin of 1e-9), the index of the limiting joint (-1 if unknown)."""
    x = np.asarray(x, dtype=float)
    e = np.where(x + 2 * CAP_STEP <= 1.0, CAP_STEP, -CAP_STEP)
    can = tab.exact(np.concatenate([x, x + e, x + 2 * e]))
    K = len(x)
    dyn = mvc_rows(can.A[:K], can.B[:K], can.C[:K], np.full(K, np.inf))
    cap = can.b_max
    on = np.isfinite(cap[:K]) & (cap[:K] < dyn)
    with np.errstate(invalid="ignore"):  # (inf - inf off the cap)
        slope = (-3 * cap[:K] + 4 * cap[K:2 * K] - cap[2 * K:]) / (2 * e)
        f, g = bounds(can.A[:K], can.B[:K], can.C[:K], np.where(on, cap[:K], 0.0))
        tol = 1e-9 * np.abs(slope) + 1e-12
        follow = on & (2 * f <= slope + tol) & (slope <= 2 * g + tol)
    joint = np.full(K, -1)
    fit = getattr(tab, "fit", None)
    if fit is not None and getattr(fit, "per_joint", False):
        sp = fit.on(x)[:, 3 * fit.r:]
        if sp.shape[1]:
            joint = np.argmax(sp * sp, axis=1)
    return np.vstack([on, follow, np.where(on, joint, -1)]).astype(int)


def _mvc_pair(tab, x: np.ndarray) -> np.ndarray:
    """(K, 2) the upper and lower row active on the MVC at x (-1 where none)."""
    mv, can = tab.exact_mvc(np.asarray(x, dtype=float))
    b = np.where(np.isfinite(mv) & (mv > 0), mv, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = -(can.B * b[:, None] + can.C) / can.A
    up = np.where(can.A > 0, r, np.inf)
    dn = np.where(can.A < 0, r, -np.inf)
    iu = np.where(np.isfinite(up).any(axis=1), np.argmin(up, axis=1), -1)
    il = np.where(np.isfinite(dn).any(axis=1), np.argmax(dn, axis=1), -1)
    return np.stack([iu, il], axis=1)


def active_text(tab, s: float) -> str:
    """Which rows bound the MVC at s, for failure messages."""
    try:
        (iu, il), = _mvc_pair(tab, np.array([s]))
        state = _cap_state(tab, np.array([s]))[:, 0]
    except (RuntimeError, ValueError, IndexError):
        return "active rows unknown"
    lab = list(tab.labels) if tab.labels else [f"row {i}" for i in range(tab.n_rows)]
    if state[0]:
        joint = f" of joint {state[2]}" if state[2] >= 0 else ""
        return f"the MVC is the speed limit{joint} there"
    rows = [f"{lab[i]!r} ({side})" for i, side in ((iu, "upper"), (il, "lower")) if i >= 0]
    return "active on the MVC: " + (" and ".join(rows) if rows else "no row")
