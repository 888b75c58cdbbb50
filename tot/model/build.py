"""Spec -> Model: symbolic derivation (CasADi SX) compiled into named ca.Functions.

    K = 1/2 qdot^T M qdot                       M = hessian of K in qdot        (eq. 6)
    V_kj = 1/2 sum_i (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) qdot_i              (eq. 7)
    g = dU/dq                                    U potential energy
    l = C_o p_o + C p, d_j = l_j / |l_j|         tendon vectors, direction cosines
    H = [dp_1/dq^T ... dp_N/dq^T]                virtual work, tau = H f
    f = -C^T D t                                 a tendon pulls its end nodes together
    G = -H C^T D   (straight tendons),  G_j = r_j (pulley-routed: L_j = L0_j - r_j . q)

Sign: the paper writes G = H C^T D with f = C^T D t; we use the pulling convention
f = -C^T D t, so that G = -dL/dq for every tendon and t >= 0 means tension.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np

from ..spec import Spec, SpecError

# CasADi (and tot.model.bodies, which builds on it) are imported by _derive, on first use of a
# symbolic attribute: a plant without tendons whose problem has kinematic limits only never
# evaluates M, V, g or G (Problem.needs_dynamics), so `tot solve` of such a problem does not
# import CasADi at all (about 70 ms: the import and the derivation).
_DERIVE_LOCK = threading.Lock()
COMPILE_MAX = 20_000  # instructions of a function compiled by default (about 7 s of cc -O2)
# Model size (docs/limits.md): path_coeffs grows as n^2 (a 100-bar 3-D chain, n = 200: 383k
# instructions, 5 s CPU, 370 MB) and linearly in m; every solver holds G (n x m) at each grid point.
MAX_COORDS = 200  # generalized coordinates
MAX_TENDONS = 2000
MAX_G = 50_000  # entries of G = n x m


def _symbolic(name: str):
    def get(self):
        return self._derived()[name]

    get.__name__ = name
    return property(get)


@dataclass(frozen=True)
class Model:
    """A plant as compiled CasADi functions plus its names and tendon bounds.

    Functions (all numeric in, numeric out; call with np arrays or DM):
      M(q) n x n, V(q, qdot) n x n, g(q) n, G(q) n x m, L(q) m (tendon lengths),
      nodes(q) 3 x N_nodes (columns in the order of ``node_names``),
      path_coeffs(q, qs, qss) -> (m_s, c_s, g_s, G) of the path dynamics (eq. 4),
      inverse_dynamics(q, qdot, qddot) -> tau = M qddot + V qdot + g.

    n, m, the tendon names and bounds are fields; the functions, ``coords`` and ``node_names``
    are derived symbolically from the spec on first use (at once by build_model when the plant
    has tendons, whose errors are spec errors), once per model.
    """

    spec: Spec
    n: int
    m: int
    tendon_names: tuple[str, ...]
    t_min: np.ndarray
    t_max: np.ndarray
    _maps: dict = field(default_factory=dict, compare=False, repr=False)

    SYMBOLIC = ("coords", "node_names", "M", "V", "g", "G", "L", "nodes", "K", "U", "path_coeffs",
                "inverse_dynamics")  # read-only properties, derived on first use (set below the class)

    def _derived(self) -> dict:
        d = self._maps.get("derived")
        if d is None:
            with _DERIVE_LOCK:
                d = self._maps.get("derived")
                if d is None:
                    d = _derive(self.spec)
                    if d["m"] != self.m:  # one column of G per tendon
                        raise AssertionError(f"model: G has {d['m']} columns for {self.m} tendons")
                    self._maps["derived"] = d
        return d

    @property
    def f_y(self) -> np.ndarray:
        return self.t_max

    def node_positions(self, q) -> dict[str, list[float]]:
        P = np.asarray(self.nodes(q))
        return {name: P[:, k].tolist() for k, name in enumerate(self.node_names)}

    def mapped(self, name: str, N: int) -> ca.Function:
        """``name`` mapped over N points (columns), cached; two threads for large N."""
        key = (name, N)
        if key not in self._maps:
            fn = getattr(self, name)
            self._maps[key] = fn.map(N, "thread", 2) if N >= 200 else fn.map(N)
        return self._maps[key]

    def batch(self, name: str, compiled: bool | None = None):
        """``name`` as a batch evaluator (tot.model.compiled): ``f(*inputs)`` with inputs (K, n_i)
        (one row per point) returns the outputs as (K, rows) vectors / (K, rows, cols) matrices,
        compiled C code where a compiler is available (cached per model), else CasADi's VM."""
        key = ("batch", name, compiled)
        if key not in self._maps:
            from .compiled import batch_function

            fn = getattr(self, name)
            if compiled is None and fn.is_a("SXFunction") and fn.n_instructions() > COMPILE_MAX:
                compiled = False  # cc -O2 time grows faster than the code: minutes for a 50-bar chain
            self._maps[key] = batch_function(fn, compiled)
        return self._maps[key]

    def unstack_G(self, G, N: int) -> np.ndarray:
        """A mapped call's G output (n, N m) as (N, n, m)."""
        if self.m == 0:
            return np.zeros((N, self.n, 0))
        return np.asarray(G).reshape(self.n, N, self.m).transpose(1, 0, 2)

    def G_batch(self, q: np.ndarray) -> np.ndarray:
        """G at every row of q (N, n): (N, n, m)."""
        if self.m == 0:
            return np.zeros((len(q), self.n, 0))
        return np.asarray(self.batch("G")(q)[0]).reshape(len(q), self.n, self.m)  # m = 1: (N, n)

    VECTORS = ("g", "L", "K", "U")

    def eval(self, name: str, *args) -> np.ndarray:
        """Evaluate one function to a numpy array: g, L (and the scalars K, U) flattened,
        matrices (M, V, G, nodes) kept 2-D whatever their size."""
        out = np.asarray(getattr(self, name)(*args))
        return out.ravel() if name in self.VECTORS else out


for _name in Model.SYMBOLIC:
    setattr(Model, _name, _symbolic(_name))


def _bodies(spec: Spec, q: ca.SX) -> list[Body]:
    from .bodies import build_body

    out, k = [], 0
    for b in spec.bodies:
        nq = b.n_coords
        out.append(build_body(b, q[k:k + nq]))
        k += nq
    return out


def _node_table(spec: Spec, bodies: list[Body]) -> dict[str, ca.SX]:
    import casadi as ca

    nodes: dict[str, ca.SX] = {}
    for a in spec.anchors:
        nodes[a.name] = ca.SX(ca.DM(a.position))
    for b in bodies:
        nodes.update(b.nodes())
    return nodes


def _tendons(spec: Spec, q: ca.SX, bodies: list[Body], nodes: dict[str, ca.SX]):
    """Return (G, L) expressions: G = -H C^T D for straight tendons, routing for pulleys."""
    import casadi as ca

    n = q.shape[0]
    joints = {k: v for b in bodies for k, v in b.joints.items()}
    moving = [k for k, p in nodes.items() if ca.depends_on(p, q)]
    # the rigid part each node is fixed on (a bar, or the world): a segment within one part keeps
    # its length and takes no generalized force (G from it is exactly 0, not round-off)
    owner = {k: "" for k in nodes if k not in moving}
    owner.update({nm: part for b in bodies for nm, part in b.owners().items()})
    idx = {k: i for i, k in enumerate(moving)}
    P = ca.vertcat(*[nodes[k] for k in moving]) if moving else ca.SX(0, 1)
    H = ca.jacobian(P, q).T if moving else ca.SX(n, 0)  # n x 3N, tau = H f
    cols, lengths = [], []
    for t in spec.tendons:
        if t.wraps:
            from .wrap import wrapped_tendon

            col, Lj = wrapped_tendon(t, q, nodes)
            cols.append(col)
            lengths.append(Lj)
        elif t.nodes is not None:
            col, Lj = _straight(t, q, nodes, H, idx, owner)
            cols.append(col)
            lengths.append(Lj)
        else:
            Lj = ca.SX(t.rest_length if t.rest_length is not None else 1.0)
            for pl in t.pulleys:
                if pl.joint not in joints:
                    raise SpecError(f"tendons.{t.name}.pulleys: unknown joint {pl.joint!r}")
                ang = joints[pl.joint][0 if pl.angle == "theta" else 1]
                if ang is None:
                    raise SpecError(f"tendons.{t.name}.pulleys: joint {pl.joint!r} is a revolute joint "
                                    "with one angle (no 'angle: phi')")
                Lj = Lj - pl.radius * ang
            cols.append(-ca.jacobian(Lj, q).T)
            lengths.append(Lj)
    G = ca.horzcat(*cols) if cols else ca.SX(n, 0)
    L = ca.vertcat(*lengths) if lengths else ca.SX(0, 1)
    return G, L


def _straight(t, q, nodes, H, idx, owner):
    """(G column, L) of a straight tendon through nodes p_0 .. p_K (the middle ones frictionless
    eyelets): L = sum_k |l_k|, l_k = p_(k+1) - p_k; each segment pulls its two ends together,
    +d_k t on p_k and -d_k t on p_(k+1), so an eyelet takes (d_k - d_(k-1)) t and G = -dL/dq."""
    import casadi as ca

    key = f"tendons.{t.name}.nodes"
    for nm in t.nodes:
        if nm not in nodes:
            raise SpecError(f"{key}: unknown node {nm!r}")
    if len(t.nodes) == 2 and t.nodes[0] == t.nodes[1]:
        raise SpecError(f"{key}: both ends are {t.nodes[0]!r}")
    segs = list(zip(t.nodes[:-1], t.nodes[1:]))
    acting = [(a, b) for a, b in segs if owner.get(a) != owner.get(b) or owner.get(a) is None]
    if not acting:  # G_j = 0 always; coinciding: L_j = 0, d_j = 0/0
        what = (f"both ends {t.nodes[0]!r} and {t.nodes[1]!r} are fixed points (anchors or chain bases)"
                if len(t.nodes) == 2 and owner.get(t.nodes[0]) == "" else
                "all its nodes are fixed points or on one rigid bar")
        raise SpecError(f"{key}: {what}; such a tendon cannot act")
    n = q.shape[0]
    probe = np.random.default_rng(0).uniform(-1.0, 1.0, n)  # a generic q: a zero length there is identical
    col, Lj = ca.SX.zeros(n, 1), ca.SX(0)
    for a, b in segs:
        l = nodes[b] - nodes[a]  # l_k = C_o p_o + C p (row k of C: -1 at a, +1 at b)
        Lk = ca.sqrt(ca.dot(l, l))
        if a == b or float(ca.Function("Lk", [q], [Lk])(probe)) <= 1e-12:
            raise SpecError(f"{key}: consecutive nodes {a!r} and {b!r} are the same point")
        Lj = Lj + Lk
        if (a, b) not in acting:
            continue
        d = l / Lk
        # column j of -H C^T D: force +d t on node a (pulled toward b), -d t on node b
        for nm, sign in ((a, +1.0), (b, -1.0)):
            if nm in idx:
                k = idx[nm]
                col += sign * H[:, 3 * k:3 * k + 3] @ d
    return col, Lj


def _weighted_points(bodies: list[Body]) -> ca.SX:
    """sqrt(m_i) p_ci and sqrt(J_i) beta_i of every bar (and a tree link's sqrt(m) p_c, sqrt(s_k)
    R e_k, tot.model.tree), stacked: K = 1/2 |d/dt of this|^2 (eq. 6)."""
    import casadi as ca

    return ca.vertcat(*[x for b in bodies for x in b.weighted_points()])


def build_model(spec: Spec) -> Model:
    """The model of a spec (Sec. 7): M, V, g, G, L derived symbolically and compiled, on first
    use (:class:`Model`); at once when the plant has tendons, so that their errors (unknown
    nodes or joints) are raised here."""
    n = sum(b.n_coords for b in spec.bodies)
    m = len(spec.tendons)
    if n > MAX_COORDS:
        raise SpecError(f"bodies: {n} generalized coordinates, at most {MAX_COORDS} (model building grows as "
                        f"n^2: a 100-bar 3-D chain, n = 200, takes about 5 s; docs/limits.md)")
    if m > MAX_TENDONS:
        raise SpecError(f"tendons: {m} tendons, at most {MAX_TENDONS} (docs/limits.md)")
    if n * m > MAX_G:
        raise SpecError(f"tendons: G would be {n} x {m} = {n * m:,} entries, at most {MAX_G:,} (n generalized "
                        f"coordinates x m tendons: every solver holds G at each grid point; docs/limits.md)")
    t_min = np.array([t.t_min if t.t_min is not None else spec.tendon_defaults.t_min for t in spec.tendons])
    t_max = np.array([t.f_y if t.f_y is not None else spec.tendon_defaults.f_y for t in spec.tendons], dtype=float)
    for t, lo, hi in zip(spec.tendons, t_min, t_max):
        if lo >= hi:
            raise SpecError(f"tendons.{t.name}: t_min {lo} must be below f_y {hi}")
    model = Model(spec=spec, n=n, m=len(spec.tendons), tendon_names=tuple(t.name for t in spec.tendons),
                  t_min=t_min.astype(float), t_max=t_max)
    if spec.tendons:
        model._derived()
    return model


def _derive(spec: Spec) -> dict:
    """The symbolic attributes of :class:`Model` (and m, the number of columns of G)."""
    import casadi as ca

    from .bodies import potential_energy

    n = sum(b.n_coords for b in spec.bodies)
    q = ca.SX.sym("q", n)
    qdot = ca.SX.sym("qdot", n)
    bodies = _bodies(spec, q)
    gravity = ca.DM(spec.gravity)

    # M from per-bar Jacobians (eq. 6): K = 1/2 |J qdot|^2 with J = dX/dq, X the mass centres
    # scaled by sqrt(m_i) and the directions by sqrt(J_i), so M = J^T J; and the Christoffel form
    # (eq. 7) of such an M is V_kj = sum_i J_k . d^2X/dq_i dq_j qdot_i, i.e. V = J^T dJ/dt.
    # J and dJ/dt have O(n^2) small entries; the products M = J^T J and V are formed numerically
    # (MX), never as n^3 scalar expressions, and the path dynamics use J only.
    nodes = _node_table(spec, bodies)
    X = _weighted_points(bodies)
    U = sum((potential_energy(b, gravity) for b in bodies), ca.SX(0))
    if spec.payload is not None:  # a point mass at a node: sqrt(m) p in X, -m gravity . p in U
        p_load = nodes[spec.payload.node]
        X = ca.vertcat(X, np.sqrt(spec.payload.mass) * p_load)
        U -= spec.payload.mass * ca.dot(gravity, p_load)
    J = ca.jacobian(X, q)  # (6 bars) x n, sparse
    v = J @ qdot
    K = 0.5 * ca.dot(v, v)
    J_f = ca.Function("J", [q], [J])
    Jdot_f = ca.Function("Jdot", [q, qdot], [ca.jacobian(v, q)])
    q_mx, qdot_mx = ca.MX.sym("q", n), ca.MX.sym("qdot", n)
    J_mx = J_f(q_mx)
    M_f = ca.Function("M", [q_mx], [J_mx.T @ J_mx], ["q"], ["M"])
    V_f = ca.Function("V", [q_mx, qdot_mx], [J_mx.T @ Jdot_f(q_mx, qdot_mx)], ["q", "qdot"], ["V"])
    g = ca.gradient(U, q)

    G, L = _tendons(spec, q, bodies, nodes)
    m = G.shape[1]

    names = tuple(nodes)
    P = ca.horzcat(*[nodes[k] for k in names])

    # path dynamics (eq. 4): qdot = qs sdot, qddot = qs a + qss b  =>  tau = m_s a + c_s b + g_s,
    # with V(q, qs) qs = J^T (dJ/ds) qs: J^T times the second directional derivative of X along qs
    qs = ca.SX.sym("qs", n)
    qss = ca.SX.sym("qss", n)
    Jqs = J @ qs
    m_s = J.T @ Jqs
    c_s = J.T @ (J @ qss + ca.jtimes(Jqs, q, qs))

    qddot = ca.SX.sym("qddot", n)
    tau = J.T @ (J @ qddot + ca.jtimes(v, q, qdot)) + g

    f = ca.Function
    return {
        "m": m, "coords": tuple(c for b in bodies for c in b.coords), "node_names": names,
        "M": M_f, "V": V_f,
        "g": f("g", [q], [g], ["q"], ["g"]),
        "G": f("G", [q], [G], ["q"], ["G"]),
        "L": f("L", [q], [L], ["q"], ["L"]),
        "nodes": f("nodes", [q], [P], ["q"], ["nodes"]),
        "K": f("K", [q, qdot], [K], ["q", "qdot"], ["K"]),
        "U": f("U", [q], [U], ["q"], ["U"]),
        "path_coeffs": f("path_coeffs", [q, qs, qss], [m_s, c_s, g, G],
                         ["q", "qs", "qss"], ["m_s", "c_s", "g_s", "G"]),
        "inverse_dynamics": f("inverse_dynamics", [q, qdot, qddot], [tau, G],
                              ["q", "qdot", "qddot"], ["tau", "G"]),
    }
