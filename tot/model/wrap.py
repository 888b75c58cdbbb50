"""Length of a straight tendon whose segments wrap cylinders (tot.spec.wrap), as MuJoCo's
mju_wrap (engine_util_misc.c) computes it for a site - cylinder - site sequence.

Each wrapped segment p0 -> p1 is projected onto the plane normal to the cylinder's axis
(a = unit vector from ``center`` to ``axis``), d_k = P (p_k - c), z_k = a . (p_k - c). In that
plane it wraps the circle of radius r when the segment d0 d1 cuts the circle: the two tangent lines from d0 and d1 plus the arc between the tangent points, of
2-D length L0 + r phi + L1, the shorter tangent chord of the two (a solution whose tangent lines
cross is rejected). With a side node (MuJoCo >= 4's rule) the path is the one homotopic to the
polyline d0 -> side -> d1 (projected onto the circle): it wraps, also when the segment clears the
circle, unless the segment winds about the axis as that polyline does, turns the way the
polyline does, and its arc is that polyline's winding minus the tangent lines' windings. The axial separation dz = z1 - z0 is spread over the unrolled
path (MuJoCo's helix rule: the tangent points' heights in proportion to the 2-D length), so the
segment's length is sqrt((L0 + r phi + L1)^2 + dz^2). Otherwise the segment is straight.

G = -dL/dq by CasADi AD of this expression (the branch in effect at q).
"""
from __future__ import annotations

from ..errors import SpecError
from ..spec.wrap import wrap_segments

MINVAL = 1e-15  # MuJoCo's mjMINVAL


def _cross2(a, u, w):
    """The 2-D cross product u_x w_y - u_y w_x of two vectors in the plane normal to a."""
    import casadi as ca

    return ca.dot(a, ca.cross(u, w))


def _intersect(a, p1, p2, p3, p4):
    """Do the 2-D segments p1 p2 and p3 p4 cross (MuJoCo's is_intersect: p1 + s (p2 - p1) =
    p3 + t (p4 - p3) with s, t in [0, 1))?"""
    import casadi as ca

    u, v, w, d = p2 - p1, p4 - p3, p1 - p3, p2 - p4
    det = _cross2(a, u, v)
    sg = ca.sign(det)
    a0, a1 = _cross2(a, v, w) * sg, _cross2(a, v, d) * sg
    b0, b1 = _cross2(a, u, w) * sg, _cross2(a, u, d) * sg
    return ca.logic_and(ca.logic_and(ca.fabs(det) >= MINVAL, ca.logic_and(a0 >= 0, a1 < 0)),
                        ca.logic_and(b0 >= 0, b1 < 0))


def _winding(a, p, q):
    """The signed angle swept from p to q about the axis, in (-pi, pi]."""
    import casadi as ca

    return ca.atan2(_cross2(a, p, q), ca.dot(p, q))


def segment_length(p0, p1, c, e, r: float, side=None):
    """Length of the segment p0 -> p1 wrapping the cylinder of radius r on the axis c -> e
    (module docstring); ``side`` a point or None. CasADi SX in, SX out."""
    import casadi as ca

    straight = ca.norm_2(p1 - p0)
    a = (e - c) / ca.norm_2(e - c)
    x0, x1 = p0 - c, p1 - c
    z0, z1 = ca.dot(a, x0), ca.dot(a, x1)
    d0, d1 = x0 - z0 * a, x1 - z1 * a
    sq0, sq1, r2 = ca.dot(d0, d0), ca.dot(d1, d1), r * r
    dif = d1 - d0
    dd = ca.dot(dif, dif)
    near = d0 + ca.fmin(ca.fmax(-ca.dot(dif, d0) / ca.fmax(dd, MINVAL), 0), 1) * dif
    clear = ca.dot(near, near) > r2
    if side is not None:  # the path winds about the axis like the polyline d0 -> side -> d1
        s = side - c
        sp = s - ca.dot(a, s) * a
        sd = r * sp / ca.norm_2(sp)
        wside = _winding(a, d0, sd) + _winding(a, sd, d1)
        clear = ca.logic_and(clear, ca.fabs(wside - _winding(a, d0, d1)) < ca.pi)
    no_wrap = ca.logic_or(ca.logic_or(sq0 < r2, sq1 < r2), ca.logic_or(dd < MINVAL, clear))
    s0, s1 = ca.sqrt(ca.fmax(sq0 - r2, 0)), ca.sqrt(ca.fmax(sq1 - r2, 0))
    sq0s, sq1s = ca.fmax(sq0, MINVAL), ca.fmax(sq1, MINVAL)
    sols, good = [], []
    for sgn in (1.0, -1.0):  # solution 0 clockwise, 1 counterclockwise
        A = (d0 * r2 + sgn * r * s0 * ca.cross(d0, a)) / sq0s
        B = (d1 * r2 - sgn * r * s1 * ca.cross(d1, a)) / sq1s
        good.append(ca.if_else(_intersect(a, d0, A, d1, B), -10000.0, -ca.dot(A - B, A - B)))
        sols.append((A, B))
    first = good[0] > good[1] if side is None else wside <= 0
    A = ca.if_else(first, sols[0][0], sols[1][0])
    B = ca.if_else(first, sols[0][1], sols[1][1])
    no_wrap = ca.logic_or(no_wrap, _intersect(a, d0, A, d1, B))
    if side is not None:
        arc = ca.fabs(wside - _winding(a, d0, A) - _winding(a, B, d1))
    else:
        cross = -_cross2(a, A, B)  # MuJoCo's p0[1] p1[0] - p0[0] p1[1]
        arc = ca.atan2(ca.fabs(cross), ca.dot(A, B))
        flip = ca.logic_and(arc > 1e-6, ca.if_else(first, cross < 0, cross > 0))  # ind = 1 - first
        arc = ca.if_else(flip, 2 * ca.pi - arc, arc)
    planar = ca.norm_2(d0 - A) + r * arc + ca.norm_2(d1 - B)
    wrapped = ca.sqrt(planar * planar + (z1 - z0) ** 2)
    return ca.if_else(no_wrap, straight, wrapped)


def wrapped_tendon(t, q, nodes: dict):
    """(G column, L) of a straight tendon with wraps: L the sum of its segments (straight or
    wrapped), G = -dL/dq."""
    import casadi as ca

    key = f"tendons.{t.name}"
    wraps = wrap_segments(t.nodes, t.wraps)
    for i, w in enumerate(t.wraps):
        for k in ("center", "axis", "side"):
            nm = getattr(w, k)
            if nm is not None and nm not in nodes:
                raise SpecError(f"{key}.wraps.{i}.{k}: unknown node {nm!r}")
    for nm in t.nodes:
        if nm not in nodes:
            raise SpecError(f"{key}.nodes: unknown node {nm!r}")
    L = ca.SX(0)
    for k, (u, v) in enumerate(zip(t.nodes[:-1], t.nodes[1:])):
        w = wraps.get(k)
        if w is None:
            L += ca.norm_2(nodes[v] - nodes[u])
        else:
            L += segment_length(nodes[u], nodes[v], nodes[w.center], nodes[w.axis], float(w.radius),
                                nodes[w.side] if w.side is not None else None)
    return -ca.jacobian(L, q).T, L
