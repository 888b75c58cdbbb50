"""Model builder (tot.model) against its own identities and the paper's closed forms.

Identities at seeded random points, for every plant of a small zoo (the shipped problems and a
few inline specs): M symmetric positive definite, Mdot - 2 V skew (Mdot by AD along qdot),
K = 1/2 qdot^T M qdot, G = -dL/dq (finite differences of the tendon lengths), and energy
conservation of the unactuated, gravity-free motion.

Closed forms (all written out here in numpy, independently of tot.model):
  Sec. 7  serial link:  p_i = p_o + sum_k a_k beta_k, eq. (6) M = sum m_i Psi_ci^T Psi_ci + I,
                        I_i = diag[m_i/12 (a_i c phi_i)^2, m_i/12 a_i^2], tau = H f, H = [Psi_i^T]
  Sec. 7  free link:    M = diag[m I, I_1(q_1)], H = [I I; -J^T J^T]
  Sec. 8  Plant 1:      M_ij, V_ij, H_ij, the printed 4 x 6 G, g = 0, forward kinematics
  Sec. 8  Plant 2:      M_i1 = 4 I_i1, V_i1 = 4 C_i1, H_i1 = 2 J_i1, M_i2 = diag[m I, I_i2],
                        V_i2 = diag[0, C_i2]
  Sec. 4  Fig. 2:       G_1 = r [1, -1], G_2 = a [-e s theta / sqrt(c_1), e s theta / sqrt(c_2)]

Sign convention. The paper writes f = C^T D t and G = H C^T D with d_j = l_j / |l_j| pointing
from the first to the second end of tendon j; that force pushes the ends apart. tot uses the
pulling convention (a tendon can only pull): f = -C^T D t, G = -H C^T D = -dL/dq. Every
comparison with a printed straight-tendon G below therefore reads G_tot = -G_paper.

Typos found in the paper while deriving the oracles (tests use the corrected forms):
  * Plant 1, M_ij (1,1): printed m_i a_ci^2 + m_j a_cj^2 + I_theta_i; eq. (6) gives
    m_i a_ci^2 + m_j a_i^2 + I_theta_i (bar j's mass centre moves with the full length a_i
    of bar i). ``test_plant1_printed_mass_entry_is_a_typo`` shows eq. (6) disagrees with print.
  * Plant 1, H_ij (1,2): printed J_j^T; virtual work (H = [Psi_i^T Psi_j^T]) gives J_i^T. The
    printed 4 x 6 G is consistent with J_i^T (e.g. its entry -J_1^T d_4), not with J_j^T.
  * Plant 2, J_ij second row: printed [-c theta c phi, s theta s phi, -c phi]; (a/2) dbeta/dphi
    is [-c theta s phi, -s theta s phi, -c phi].
"""
from __future__ import annotations

import copy
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

from tot.model import build_model
from tot.spec import Spec, load_spec, parse_spec

PROBLEMS_DIR = Path(__file__).resolve().parent.parent / "problems"

# ---------------------------------------------------------------------------------------------
# Inline specs (dicts through parse_spec): free links and 3D serial links
# ---------------------------------------------------------------------------------------------

FREE_BAR = dict(length=1.5, mass=2.0)  # thin bar: J = m a^2 / 12
ANCHOR_A = [-1.0, 0.3, 0.5]
ANCHOR_B = [1.2, -0.4, -0.3]


def free_bar_spec(planar: bool = False, gravity=(0.0, 0.0, 0.0)) -> dict:
    """One free bar with tendons A -> tail (t1) and B -> tip (t2), plus A -> tip (t3)."""
    return {
        "name": "free_bar_planar" if planar else "free_bar_3d",
        "gravity": list(gravity),
        "bodies": [{"type": "free_bar", "name": "fb", "planar": planar, **FREE_BAR}],
        "anchors": [{"name": "A", "position": ANCHOR_A}, {"name": "B", "position": ANCHOR_B}],
        "tendon_defaults": {"f_y": 50.0},
        "tendons": [
            {"name": "t1", "nodes": ["A", "fb.tail"]},
            {"name": "t2", "nodes": ["B", "fb.tip"]},
            {"name": "t3", "nodes": ["A", "fb.tip"]},
        ],
    }


SERIAL_BASE = [0.1, -0.2, 0.3]
SERIAL_BARS = [  # (name, length a_i, mass m_i, com a_ci, inertia or None)
    ("b1", 1.0, 1.2, 0.4, None),
    ("b2", 0.7, 0.5, 0.35, 0.05),
]


def serial_3d_spec(gravity=(0.0, 0.0, 0.0)) -> dict:
    """A 3D serial chain of two bars (q = [theta_1, phi_1, theta_2, phi_2]) with three tendons."""
    bars = []
    for name, a, m, ac, J in SERIAL_BARS:
        bar = {"name": name, "length": a, "mass": m, "com": ac}
        if J is not None:
            bar["inertia"] = J
        bars.append(bar)
    return {
        "name": "serial_3d",
        "gravity": list(gravity),
        "bodies": [{"type": "chain", "name": "c", "base": SERIAL_BASE, "planar": False, "bars": bars}],
        "anchors": [{"name": "A", "position": ANCHOR_A}, {"name": "B", "position": ANCHOR_B}],
        "tendon_defaults": {"f_y": 50.0},
        "tendons": [
            {"name": "t1", "nodes": ["A", "c.b1.tip"]},
            {"name": "t2", "nodes": ["c.b1.tip", "c.b2.tip"]},
            {"name": "t3", "nodes": ["B", "c.b2.tip"]},
        ],
    }


def plant2_serial_spec() -> dict:
    """One serial copy of Plant 2: a single 3D bar with com = a/2, tied A -> tip."""
    return {
        "name": "plant2_serial",
        "gravity": [0, 0, 0],
        "bodies": [{"type": "chain", "name": "s", "base": SERIAL_BASE, "planar": False,
                    "bars": [{"name": "bar", "length": 1.3, "mass": 0.9}]}],
        "anchors": [{"name": "A", "position": ANCHOR_A}],
        "tendon_defaults": {"f_y": 50.0},
        "tendons": [{"name": "t1", "nodes": ["A", "s.bar.tip"]}],
    }


def mixed_spec() -> dict:
    """A planar chain and a 3D free bar sharing tendons (block structure across bodies)."""
    return {
        "name": "mixed",
        "gravity": [0, 0, -9.81],
        "bodies": [
            {"type": "chain", "name": "arm", "base": [0, 0, 0], "planar": True,
             "bars": [{"name": "l1", "length": 1.0, "mass": 1.0},
                      {"name": "l2", "length": 0.8, "mass": 0.6, "com": 0.3}]},
            {"type": "free_bar", "name": "fb", "planar": False, **FREE_BAR},
        ],
        "anchors": [{"name": "A", "position": ANCHOR_A}],
        "tendon_defaults": {"f_y": 50.0},
        "tendons": [
            {"name": "t1", "nodes": ["arm.l2.tip", "fb.tail"]},
            {"name": "t2", "nodes": ["arm.l1.tip", "fb.tip"]},
            {"name": "t3", "nodes": ["A", "fb.tip"]},
            {"name": "t4", "nodes": ["arm.base", "arm.l2.tip"]},
        ],
    }


INLINE = {
    "free_bar_3d": lambda: free_bar_spec(planar=False),
    "free_bar_planar": lambda: free_bar_spec(planar=True),
    "serial_3d": serial_3d_spec,
    "plant2_serial": plant2_serial_spec,
    "mixed": mixed_spec,
}
SHIPPED = ("plant1", "fig2_system1", "fig2_system2", "two_link_pulley")
ZOO = SHIPPED + tuple(INLINE)


@lru_cache(maxsize=None)
def zoo_spec(name: str) -> Spec:
    if name in INLINE:
        return parse_spec(INLINE[name](), f"<{name}>")
    return load_spec(PROBLEMS_DIR / f"{name}.yaml")


@lru_cache(maxsize=None)
def zoo_model(name: str):
    return build_model(zoo_spec(name))


def gravity_free(name: str):
    """The zoo plant with gravity switched off."""
    data = copy.deepcopy(INLINE[name]()) if name in INLINE else yaml.safe_load(
        (PROBLEMS_DIR / f"{name}.yaml").read_text())
    data["gravity"] = [0.0, 0.0, 0.0]
    return build_model(parse_spec(data, f"<{name}, no gravity>"))


def random_q(model, rng) -> np.ndarray:
    """Angles anywhere, except phi in [-1.2, 1.2] (M is singular at phi = +-pi/2: gimbal lock);
    free-bar positions in [-1, 1]."""
    q = np.empty(model.n)
    for k, c in enumerate(model.coords):
        leaf = c.rsplit(".", 1)[-1]
        if leaf == "phi":
            q[k] = rng.uniform(-1.2, 1.2)
        elif leaf in ("x", "y", "z"):
            q[k] = rng.uniform(-1.0, 1.0)
        else:
            q[k] = rng.uniform(-np.pi, np.pi)
    return q


N_POINTS = 5


def mat(model, name, *args) -> np.ndarray:
    """A matrix-valued model function as a 2-D array (``Model.eval`` flattens n x 1 results,
    see test_eval_keeps_matrix_shapes)."""
    return np.asarray(getattr(model, name)(*args), dtype=float)

# ---------------------------------------------------------------------------------------------
# Identities over the zoo
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ZOO)
def test_mass_matrix_symmetric_positive_definite(name, rng):
    model = zoo_model(name)
    for _ in range(N_POINTS):
        M = mat(model, "M", random_q(model, rng))
        assert M.shape == (model.n, model.n)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12)
        assert np.linalg.eigvalsh(M).min() > 1e-8


@pytest.mark.parametrize("name", ZOO)
def test_mdot_minus_2v_is_skew(name, rng):
    """N = Mdot - 2 V is skew-symmetric (used in the Lyapunov design of Sec. 6); Mdot by AD."""
    model = zoo_model(name)
    q = ca.SX.sym("q", model.n)
    qdot = ca.SX.sym("qdot", model.n)
    Mdot = ca.jtimes(model.M(q), q, qdot)
    N = ca.Function("N", [q, qdot], [Mdot - 2 * model.V(q, qdot)])
    for _ in range(N_POINTS):
        Nk = np.asarray(N(random_q(model, rng), rng.normal(size=model.n)))
        np.testing.assert_allclose(Nk + Nk.T, 0, atol=1e-9)


@pytest.mark.parametrize("name", ZOO)
def test_kinetic_energy_is_quadratic_form_of_M(name, rng):
    model = zoo_model(name)
    for _ in range(N_POINTS):
        q, qdot = random_q(model, rng), rng.normal(size=model.n)
        K = model.eval("K", q, qdot).item()
        assert K == pytest.approx(0.5 * qdot @ mat(model, "M", q) @ qdot, rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("name", ZOO)
def test_inverse_dynamics_is_M_qddot_plus_V_qdot_plus_g(name, rng):
    model = zoo_model(name)
    q, qdot, qddot = random_q(model, rng), rng.normal(size=model.n), rng.normal(size=model.n)
    tau, G = (np.asarray(x) for x in model.inverse_dynamics(q, qdot, qddot))
    expected = mat(model, "M", q) @ qddot + mat(model, "V", q, qdot) @ qdot + model.eval("g", q)
    np.testing.assert_allclose(tau.ravel(), expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(G, mat(model, "G", q))


@pytest.mark.parametrize("name", ZOO)
def test_G_is_minus_gradient_of_tendon_lengths(name, rng):
    """Column j of G is -dL_j/dq (a tendon can only pull: tension shortens it), by central
    finite differences of L_j: an independent check of -H C^T D and of the pulley routing."""
    model = zoo_model(name)
    assert model.m == len(zoo_spec(name).tendons) > 0
    h = 1e-6
    for _ in range(N_POINTS):
        q = random_q(model, rng)
        G = mat(model, "G", q)
        fd = np.empty_like(G)
        for k in range(model.n):
            e = np.zeros(model.n)
            e[k] = h
            fd[k] = -(model.eval("L", q + e) - model.eval("L", q - e)) / (2 * h)
        np.testing.assert_allclose(G, fd, rtol=0, atol=1e-7)


def _node_jacobian(model):
    q = ca.SX.sym("q", model.n)
    return ca.Function("dP", [q], [ca.jacobian(ca.vec(model.nodes(q)), q)])


@pytest.mark.parametrize("name", ["plant1", "free_bar_3d", "serial_3d"])
def test_straight_tendon_lengths_are_node_distances(name, rng):
    model = zoo_model(name)
    spec = zoo_spec(name)
    q = random_q(model, rng)
    P = model.node_positions(q)
    L = model.eval("L", q)
    for j, t in enumerate(spec.tendons):
        a, b = t.nodes
        assert L[j] == pytest.approx(np.linalg.norm(np.subtract(P[b], P[a])), rel=1e-13)


# ---------------------------------------------------------------------------------------------
# Energy conservation: unactuated, gravity-free motion qddot = M^-1 (-V qdot)
# ---------------------------------------------------------------------------------------------


def _simulate_energy(model, q0, qdot0, duration=3.0):
    n = model.n

    def rhs(_t, x):
        q, qdot = x[:n], x[n:]
        qddot = np.linalg.solve(mat(model, "M", q), -mat(model, "V", q, qdot) @ qdot)
        return np.concatenate([qdot, qddot])

    sol = solve_ivp(rhs, (0.0, duration), np.concatenate([q0, qdot0]), method="DOP853",
                    rtol=1e-11, atol=1e-12)
    assert sol.success, sol.message
    K = np.array([model.eval("K", x[:n], x[n:]).item() for x in sol.y.T])
    return sol, K


@pytest.mark.parametrize("name", ["plant1", "serial_3d"])
def test_energy_conserved_serial_links(name, rng):
    model = gravity_free(name)
    sol, K = _simulate_energy(model, random_q(model, rng), rng.normal(size=model.n))
    phis = [k for k, c in enumerate(model.coords) if c.endswith(".phi")]
    assert np.all(np.abs(sol.y[phis]) < np.pi / 2 - 0.05)  # stayed clear of gimbal lock
    assert np.max(np.abs(K - K[0])) / K[0] < 1e-6


def test_energy_conserved_free_link(rng):
    """A free bar spins in a fixed plane; start near the horizontal so phi stays far from +-pi/2."""
    model = gravity_free("free_bar_3d")
    q0 = np.concatenate([rng.uniform(-1, 1, 3), [rng.uniform(-np.pi, np.pi), 0.3]])
    qdot0 = np.concatenate([rng.normal(size=3), [1.5, 0.1]])
    sol, K = _simulate_energy(model, q0, qdot0)
    assert np.max(np.abs(sol.y[4])) < 1.0
    assert np.max(np.abs(K - K[0])) / K[0] < 1e-6


# ---------------------------------------------------------------------------------------------
# Numpy oracles of Sec. 7
# ---------------------------------------------------------------------------------------------


def beta(theta, phi=0.0):
    return np.array([np.cos(theta) * np.cos(phi), np.sin(theta) * np.cos(phi), -np.sin(phi)])


def dbeta(theta, phi=0.0):
    """d beta / d[theta, phi], 3 x 2."""
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    return np.array([[-st * cp, -ct * sp], [ct * cp, -st * sp], [0.0, -cp]])


def inertia_block(J, phi):
    """I_i = diag[J (c phi)^2, J]; for a thin bar J = m a^2 / 12 (Sec. 7)."""
    return np.diag([J * np.cos(phi) ** 2, J])


def paper_G(tendons, positions, node_jac):
    """The paper's G = H C^T D, column by column: l_j = p_b - p_a (row j of C: -I at a, +I at b),
    d_j = l_j / |l_j|, f = C^T D t, tau = H f with H = [Psi_node^T] (zero for fixed nodes)."""
    n = next(iter(node_jac.values())).shape[1]
    G = np.zeros((n, len(tendons)))
    for j, (a, b) in enumerate(tendons):
        d = positions[b] - positions[a]
        d = d / np.linalg.norm(d)
        for node, sign in ((a, -1.0), (b, +1.0)):
            if node in node_jac:
                G[:, j] += sign * node_jac[node].T @ d
    return G


def _sample_at(name, rng):
    model = zoo_model(name)
    q = random_q(model, rng)
    return model, q, {k: np.asarray(v) for k, v in model.node_positions(q).items()}


# ----- 3D serial link ------------------------------------------------------------------------


def _serial_oracle(q):
    """Eq. (6) for SERIAL_BARS: nodes, Psi_i, Psi_ci, M, with absolute angles q_i = [th_i, ph_i]."""
    n = 2 * len(SERIAL_BARS)
    p = np.array(SERIAL_BASE, dtype=float)
    nodes, Psi, M = {"c.base": p.copy()}, {}, np.zeros((n, n))
    Psi_prev = np.zeros((3, n))
    for i, (name, a, m, ac, J) in enumerate(SERIAL_BARS):
        th, ph = q[2 * i], q[2 * i + 1]
        B = dbeta(th, ph)
        Psi_c = Psi_prev.copy()
        Psi_c[:, 2 * i:2 * i + 2] = ac * B  # J_ci = a_ci dbeta_i/dq_i
        Psi_i = Psi_prev.copy()
        Psi_i[:, 2 * i:2 * i + 2] = a * B  # J_i = a_i dbeta_i/dq_i
        nodes[f"c.{name}.tail"] = p.copy()
        p = p + a * beta(th, ph)
        nodes[f"c.{name}.tip"] = p.copy()
        Psi[f"c.{name}.tip"] = Psi_i
        Jb = J if J is not None else m * a**2 / 12
        M += m * Psi_c.T @ Psi_c
        M[2 * i:2 * i + 2, 2 * i:2 * i + 2] += inertia_block(Jb, ph)
        Psi_prev = Psi_i
    return nodes, Psi, M


def test_serial_3d_mass_matrix_eq6(rng):
    """M = sum m_i Psi_ci^T Psi_ci + diag[I_i], I_i = diag[m_i/12 (a_i c phi_i)^2, m_i/12 a_i^2]
    for bar 1 (default thin-bar inertia) and diag[J c phi^2, J] for bar 2 (spec inertia J)."""
    model, q, _ = _sample_at("serial_3d", rng)
    np.testing.assert_allclose(mat(model, "M", q), _serial_oracle(q)[2], rtol=1e-12, atol=1e-12)


def test_serial_3d_rotational_inertia_block(rng):
    """With the mass centre at the proximal node (a_c = 0) a single bar's M is exactly I_1."""
    spec = plant2_serial_spec()
    spec["bodies"][0]["bars"][0]["com"] = 0.0
    model = build_model(parse_spec(spec))
    m, a = 0.9, 1.3
    for _ in range(N_POINTS):
        q = random_q(model, rng)
        expected = np.diag([m / 12 * (a * np.cos(q[1])) ** 2, m / 12 * a**2])
        np.testing.assert_allclose(mat(model, "M", q), expected, rtol=1e-12, atol=1e-14)


def test_serial_3d_nodes_forward_kinematics(rng):
    """p_i = p_o + sum_k a_k beta_k; node names <chain>.base, <chain>.<bar>.tail/.tip."""
    model, q, P = _sample_at("serial_3d", rng)
    nodes = _serial_oracle(q)[0]
    assert set(nodes) <= set(P)
    for k, v in nodes.items():
        np.testing.assert_allclose(P[k], v, atol=1e-13, err_msg=k)


def test_serial_3d_G_is_minus_H_CT_D(rng):
    model, q, P = _sample_at("serial_3d", rng)
    nodes, Psi, _ = _serial_oracle(q)
    positions = {**nodes, "A": np.array(ANCHOR_A), "B": np.array(ANCHOR_B)}
    G = paper_G([t.nodes for t in zoo_spec("serial_3d").tendons], positions, Psi)
    np.testing.assert_allclose(mat(model, "G", q), -G, rtol=1e-12, atol=1e-12)


def test_serial_3d_gravity_vector(rng):
    """g = sum Psi_ci^T f_gi with f_gi = [0, m_i g, 0] (the paper's gravity along -y)."""
    model = build_model(parse_spec(serial_3d_spec(gravity=(0.0, -9.81, 0.0))))
    q = random_q(model, rng)
    n = model.n
    g = np.zeros(n)
    Psi_prev = np.zeros((3, n))
    for i, (_name, a, m, ac, _J) in enumerate(SERIAL_BARS):
        B = dbeta(q[2 * i], q[2 * i + 1])
        Psi_c = Psi_prev.copy()
        Psi_c[:, 2 * i:2 * i + 2] = ac * B
        g += Psi_c.T @ np.array([0.0, m * 9.81, 0.0])
        Psi_prev = Psi_prev.copy()
        Psi_prev[:, 2 * i:2 * i + 2] = a * B
    np.testing.assert_allclose(model.eval("g", q), g, rtol=1e-12, atol=1e-12)


# ----- Plant 2 serial copy: M_i1 = 4 I_i1, V_i1 = 4 C_i1, H_i1 = 2 J_i1 (com = a/2) ---------


def plant2_I(m, a, phi):
    """I_ij = m a^2/12 diag[(c phi)^2, 1]."""
    return m * a**2 / 12 * np.diag([np.cos(phi) ** 2, 1.0])


def plant2_C(m, a, phi, thetadot, phidot):
    """C_ij = m a^2 s phi c phi / 12 [[-phidot, -thetadot], [thetadot, 0]]."""
    return m * a**2 * np.sin(phi) * np.cos(phi) / 12 * np.array([[-phidot, -thetadot], [thetadot, 0.0]])


def plant2_J(a, theta, phi):
    """J_ij = (a/2) dbeta/dsigma^T (2 x 3). Second row corrected: the paper prints
    [-c theta c phi, s theta s phi, -c phi]; (a/2) dbeta/dphi = [-c theta s phi, -s theta s phi, -c phi]."""
    return a / 2 * dbeta(theta, phi).T


def test_plant2_serial_copy(rng):
    model = zoo_model("plant2_serial")
    m, a = 0.9, 1.3
    for _ in range(N_POINTS):
        q, qdot = random_q(model, rng), rng.normal(size=2)
        th, ph = q
        np.testing.assert_allclose(mat(model, "M", q), 4 * plant2_I(m, a, ph), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(mat(model, "V", q, qdot), 4 * plant2_C(m, a, ph, *qdot),
                                   rtol=1e-12, atol=1e-14)
        tip = np.array(SERIAL_BASE) + a * beta(th, ph)  # p_i12 = p_i11 + a_i1 beta_i1
        np.testing.assert_allclose(model.node_positions(q)["s.bar.tip"], tip, atol=1e-13)
        d = (tip - np.array(ANCHOR_A)) / np.linalg.norm(tip - np.array(ANCHOR_A))
        # tau = H_i1 f_i12 with H_i1 = 2 J_i1; paper f_i12 = +d t, tot pulls: G = -2 J_i1 d
        np.testing.assert_allclose(mat(model, "G", q).ravel(), -2 * plant2_J(a, th, ph) @ d,
                                   rtol=1e-12, atol=1e-13)


# ----- free link (Sec. 7) and Plant 2 free copies --------------------------------------------


def test_free_link_mass_and_coriolis(rng):
    """M = diag[m I, I_1(q_1)] (Sec. 7); V = diag[0, C_i2] (Plant 2)."""
    model = zoo_model("free_bar_3d")
    assert model.coords == ("fb.x", "fb.y", "fb.z", "fb.theta", "fb.phi")
    m, a = FREE_BAR["mass"], FREE_BAR["length"]
    for _ in range(N_POINTS):
        q, qdot = random_q(model, rng), rng.normal(size=5)
        M = np.zeros((5, 5))
        M[:3, :3] = m * np.eye(3)
        M[3:, 3:] = plant2_I(m, a, q[4])
        np.testing.assert_allclose(mat(model, "M", q), M, rtol=1e-12, atol=1e-14)
        V = np.zeros((5, 5))
        V[3:, 3:] = plant2_C(m, a, q[4], qdot[3], qdot[4])
        np.testing.assert_allclose(mat(model, "V", q, qdot), V, rtol=1e-12, atol=1e-14)


def test_free_link_nodes_and_H(rng):
    """Nodes p_c -/+ (a/2) beta; tau = H f with H = [I I; -J^T J^T] (Sec. 7), J = (a/2) dbeta/dq_1.
    Tendons t1: A -> tail, t2: B -> tip give paper f = [d_1 t_1; d_2 t_2], so G_tot = -H [d_1 0; 0 d_2]."""
    model, q, P = _sample_at("free_bar_3d", rng)
    a = FREE_BAR["length"]
    p_c, th, ph = q[:3], q[3], q[4]
    tail, tip = p_c - a / 2 * beta(th, ph), p_c + a / 2 * beta(th, ph)
    np.testing.assert_allclose(P["fb.tail"], tail, atol=1e-13)
    np.testing.assert_allclose(P["fb.tip"], tip, atol=1e-13)
    JT = plant2_J(a, th, ph)  # 2 x 3: J^T in Sec. 7's notation, J_i2 in Plant 2's
    H = np.block([[np.eye(3), np.eye(3)], [-JT, JT]])
    d1 = (tail - np.array(ANCHOR_A)) / np.linalg.norm(tail - np.array(ANCHOR_A))
    d2 = (tip - np.array(ANCHOR_B)) / np.linalg.norm(tip - np.array(ANCHOR_B))
    CtD = np.zeros((6, 2))
    CtD[:3, 0], CtD[3:, 1] = d1, d2
    np.testing.assert_allclose(mat(model, "G", q)[:, :2], -H @ CtD, rtol=1e-12, atol=1e-13)


def test_free_link_gravity_is_trivial(rng):
    """g = [I 0]^T f_g1, f_g1 = -m gravity (the paper's [0, m g, 0] for gravity along -y)."""
    gravity = np.array([0.3, -9.81, 1.1])
    model = build_model(parse_spec(free_bar_spec(gravity=tuple(gravity))))
    q = random_q(model, rng)
    expected = np.concatenate([-FREE_BAR["mass"] * gravity, [0.0, 0.0]])
    np.testing.assert_allclose(model.eval("g", q), expected, rtol=1e-12, atol=1e-13)


def test_planar_free_link(rng):
    """Planar free bar: q = [x_c, y_c, theta], M = diag[m, m, m a^2/12], H = [I I; -J^T J^T]."""
    model, q, P = _sample_at("free_bar_planar", rng)
    assert model.coords == ("fb.x", "fb.y", "fb.theta")
    m, a = FREE_BAR["mass"], FREE_BAR["length"]
    np.testing.assert_allclose(mat(model, "M", q), np.diag([m, m, m * a**2 / 12]), rtol=1e-12)
    np.testing.assert_allclose(mat(model, "V", q, rng.normal(size=3)), 0, atol=1e-14)
    p_c = np.array([q[0], q[1], 0.0])
    tail, tip = p_c - a / 2 * beta(q[2]), p_c + a / 2 * beta(q[2])
    Psi = {"fb.tail": np.column_stack([np.eye(3)[:, :2], -a / 2 * dbeta(q[2])[:, 0]]),
           "fb.tip": np.column_stack([np.eye(3)[:, :2], a / 2 * dbeta(q[2])[:, 0]])}
    positions = {"fb.tail": tail, "fb.tip": tip, "A": np.array(ANCHOR_A), "B": np.array(ANCHOR_B)}
    G = paper_G([t.nodes for t in zoo_spec("free_bar_planar").tendons], positions, Psi)
    np.testing.assert_allclose(mat(model, "G", q), -G, rtol=1e-12, atol=1e-13)


# ---------------------------------------------------------------------------------------------
# Plant 1 (Sec. 8): two planar double-link arms, 6 tendons (problems/plant1.yaml)
# ---------------------------------------------------------------------------------------------

PLANT1_ARMS = (  # (base p_oi, (a_i, m_i, a_ci), (a_j, m_j, a_cj)) as in problems/plant1.yaml
    (np.array([0.0, 0.0, 0.0]), (1.0, 1.0, 0.5), (0.8, 0.6, 0.4)),
    (np.array([2.0, 0.0, 0.0]), (1.0, 1.0, 0.5), (0.8, 0.6, 0.4)),
)


def plant1_M_ij(theta_i, theta_j, bar_i, bar_j):
    """Corrected M_ij. The paper prints (1,1) = m_i a_ci^2 + m_j a_cj^2 + I_theta_i; deriving
    eq. (6) (p_cj = p_oi + a_i beta_i + a_cj beta_j) gives m_i a_ci^2 + m_j a_i^2 + I_theta_i."""
    (a_i, m_i, ac_i), (a_j, m_j, ac_j) = bar_i, bar_j
    I_i, I_j = m_i * a_i**2 / 12, m_j * a_j**2 / 12  # I_theta: thin bar about its mass centre
    c = m_j * ac_j * a_i * np.cos(theta_j - theta_i)
    return np.array([[m_i * ac_i**2 + m_j * a_i**2 + I_i, c], [c, m_j * ac_j**2 + I_j]])


def plant1_V_ij(theta_i, theta_j, thetadot_i, thetadot_j, bar_i, bar_j):
    (a_i, _m_i, _ac_i), (_a_j, m_j, ac_j) = bar_i, bar_j
    s = m_j * ac_j * a_i * np.sin(theta_j - theta_i)
    return np.array([[0.0, -s * thetadot_j], [s * thetadot_i, 0.0]])


def plant1_nodes(q):
    """Forward kinematics p_i = p_oi + a_i [c theta_i, s theta_i], p_(i+1) = p_i + a_(i+1) [...]."""
    out = {}
    for k, (p_o, bar_i, bar_j) in enumerate(PLANT1_ARMS):
        th_i, th_j = q[2 * k], q[2 * k + 1]
        p_i = p_o + bar_i[0] * beta(th_i)
        out[2 * k + 1] = p_i
        out[2 * k + 2] = p_i + bar_j[0] * beta(th_j)
    return out


def test_plant1_coordinates_and_nodes(rng):
    model, q, P = _sample_at("plant1", rng)
    assert model.coords == ("arm1.b1.theta", "arm1.b2.theta", "arm2.b3.theta", "arm2.b4.theta")
    p = plant1_nodes(q)
    for k, name in {1: "arm1.b1.tip", 2: "arm1.b2.tip", 3: "arm2.b3.tip", 4: "arm2.b4.tip"}.items():
        np.testing.assert_allclose(P[name], p[k], atol=1e-13, err_msg=name)
    np.testing.assert_allclose(P["arm1.base"], PLANT1_ARMS[0][0], atol=0)
    np.testing.assert_allclose(P["arm2.base"], PLANT1_ARMS[1][0], atol=0)


def test_plant1_mass_and_coriolis_closed_form(rng):
    """M = diag[M_12, M_34], V = diag[V_12, V_34] with the closed forms of Sec. 8."""
    model = zoo_model("plant1")
    for _ in range(N_POINTS):
        q, qdot = random_q(model, rng), rng.normal(size=4)
        M, V = np.zeros((4, 4)), np.zeros((4, 4))
        for k, (_p_o, bar_i, bar_j) in enumerate(PLANT1_ARMS):
            s = slice(2 * k, 2 * k + 2)
            M[s, s] = plant1_M_ij(q[2 * k], q[2 * k + 1], bar_i, bar_j)
            V[s, s] = plant1_V_ij(q[2 * k], q[2 * k + 1], qdot[2 * k], qdot[2 * k + 1], bar_i, bar_j)
        np.testing.assert_allclose(mat(model, "M", q), M, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(mat(model, "V", q, qdot), V, rtol=1e-12, atol=1e-13)


def test_plant1_printed_mass_entry_is_a_typo(rng):
    """Eq. (6) evaluated directly (Psi_c2 = [a_1 dbeta_1, a_c2 dbeta_2]) equals the corrected
    M_ij and not the printed (1,1) entry m_i a_ci^2 + m_j a_cj^2 + I_theta_i."""
    (a_i, m_i, ac_i), (a_j, m_j, ac_j) = PLANT1_ARMS[0][1:]
    th = rng.uniform(-np.pi, np.pi, 2)
    Psi_c1 = np.column_stack([ac_i * dbeta(th[0])[:, 0], np.zeros(3)])
    Psi_c2 = np.column_stack([a_i * dbeta(th[0])[:, 0], ac_j * dbeta(th[1])[:, 0]])
    M = m_i * Psi_c1.T @ Psi_c1 + m_j * Psi_c2.T @ Psi_c2 + np.diag([m_i * a_i**2, m_j * a_j**2]) / 12
    np.testing.assert_allclose(M, plant1_M_ij(th[0], th[1], (a_i, m_i, ac_i), (a_j, m_j, ac_j)), rtol=1e-13)
    printed_11 = m_i * ac_i**2 + m_j * ac_j**2 + m_i * a_i**2 / 12
    assert abs(M[0, 0] - printed_11) > 0.1


def test_plant1_gravity_orthogonal_to_plane_gives_zero(rng):
    model = zoo_model("plant1")
    assert zoo_spec("plant1").gravity == (0.0, 0.0, -9.81)
    np.testing.assert_allclose(model.eval("g", random_q(model, rng)), 0, atol=1e-14)


def _plant1_d(q):
    """d_j = l_j / |l_j| from the paper's l = C_o p_o + C p (Sec. 8, Plant 1)."""
    p = plant1_nodes(q)
    p_o1, p_o3 = PLANT1_ARMS[0][0], PLANT1_ARMS[1][0]
    l = [p[3] - p_o1, p_o3 - p[1], p[3] - p[1], p[3] - p[2], p[4] - p[1], p[4] - p[2]]
    return [x / np.linalg.norm(x) for x in l]


def plant1_JT(a, theta):
    """J_i^T = a_i [-s theta_i, c theta_i] (3D: a trailing 0)."""
    return a * np.array([-np.sin(theta), np.cos(theta), 0.0])


def test_plant1_G_printed_closed_form(rng):
    """The printed 4 x 6 G = H C^T D (J_i^T d_j entries); tot's G is its negative."""
    model = zoo_model("plant1")
    a = [PLANT1_ARMS[0][1][0], PLANT1_ARMS[0][2][0], PLANT1_ARMS[1][1][0], PLANT1_ARMS[1][2][0]]
    for _ in range(N_POINTS):
        q = random_q(model, rng)
        J1, J2, J3, J4 = (plant1_JT(a[k], q[k]) for k in range(4))
        d1, d2, d3, d4, d5, d6 = _plant1_d(q)
        G_paper = np.array([
            [0.0, -J1 @ d2, -J1 @ d3, -J1 @ d4, -J1 @ d5, -J1 @ d6],
            [0.0, 0.0, 0.0, -J2 @ d4, 0.0, -J2 @ d6],
            [J3 @ d1, 0.0, J3 @ d3, J3 @ d4, J3 @ d5, J3 @ d6],
            [0.0, 0.0, 0.0, 0.0, J4 @ d5, J4 @ d6],
        ])
        np.testing.assert_allclose(mat(model, "G", q), -G_paper, rtol=1e-12, atol=1e-13)


def test_plant1_G_from_H_C_D(rng):
    """G_tot = -H C^T D with H = diag[H_12, H_34], H_ij = [J_i^T J_i^T; 0 J_j^T] (the paper prints
    J_j^T in the (1,2) block; virtual work, tau = [Psi_i^T Psi_j^T] f, gives J_i^T), C from
    l = C_o p_o + C p, f = C^T D t."""
    model = zoo_model("plant1")
    a = [PLANT1_ARMS[0][1][0], PLANT1_ARMS[0][2][0], PLANT1_ARMS[1][1][0], PLANT1_ARMS[1][2][0]]
    C = np.zeros((6, 4))  # rows: tendons, columns: p_1..p_4 (3 x 3 blocks are multiples of I)
    C[0, 2] = 1
    C[1, 0] = -1
    C[2, [0, 2]] = [-1, 1]
    C[3, [1, 2]] = [-1, 1]
    C[4, [0, 3]] = [-1, 1]
    C[5, [1, 3]] = [-1, 1]
    for _ in range(N_POINTS):
        q = random_q(model, rng)
        J = [plant1_JT(a[k], q[k]) for k in range(4)]
        H = np.zeros((4, 12))
        for k in (0, 2):  # H_ij for (i, j) = (1, 2) and (3, 4)
            i, j = k, k + 1
            H[i, 3 * i:3 * i + 3], H[i, 3 * j:3 * j + 3] = J[i], J[i]
            H[j, 3 * j:3 * j + 3] = J[j]
        D = np.zeros((18, 6))
        for t, d in enumerate(_plant1_d(q)):
            D[3 * t:3 * t + 3, t] = d
        CT = np.kron(C.T, np.eye(3))  # 12 x 18
        np.testing.assert_allclose(mat(model, "G", q), -H @ CT @ D, rtol=1e-12, atol=1e-13)


# ---------------------------------------------------------------------------------------------
# Fig. 2 (Sec. 4): the two benchmark single-link systems
# ---------------------------------------------------------------------------------------------


def test_fig2_system1_pulley_G(rng):
    """G_1 = r [1, -1] (r = 1/10) at every q; L_j = rest_length - r_j theta. For pulley-routed
    tendons the spec's signed radius fixes the sign, and here tot equals the paper."""
    model = zoo_model("fig2_system1")
    for theta in rng.uniform(-np.pi, np.pi, N_POINTS):
        np.testing.assert_allclose(mat(model, "G", [theta]), [[0.1, -0.1]], atol=1e-15)
        np.testing.assert_allclose(model.eval("L", [theta]), [1 - 0.1 * theta, 1 + 0.1 * theta], atol=1e-15)


def test_fig2_system2_G_is_minus_printed(rng):
    """Printed G_2 = a [-e s theta / sqrt(c_1), e s theta / sqrt(c_2)], c_1 = 1 + e^2 + 2 e c theta,
    c_2 = c_1 - 4 e c theta, e = b/a; tot (pulling convention) gives its negative."""
    model = zoo_model("fig2_system2")
    a, b = np.sqrt(3) / 2, 0.5
    e = b / a
    for theta in rng.uniform(-np.pi, np.pi, N_POINTS):
        c1 = 1 + e**2 + 2 * e * np.cos(theta)
        c2 = c1 - 4 * e * np.cos(theta)
        G2 = a * np.array([[-e * np.sin(theta) / np.sqrt(c1), e * np.sin(theta) / np.sqrt(c2)]])
        np.testing.assert_allclose(mat(model, "G", [theta]), -G2, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(model.eval("L", [theta]), a * np.sqrt([c1, c2]), rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# Model.eval shapes
# ---------------------------------------------------------------------------------------------


def test_eval_keeps_matrix_shapes():
    one_dof = zoo_model("fig2_system1")
    assert one_dof.eval("M", [0.3]).shape == (1, 1)
    one_tendon = zoo_model("plant2_serial")
    assert one_tendon.eval("G", [0.3, 0.2]).shape == (2, 1)


def test_eval_flattens_vectors(rng):
    model = zoo_model("plant1")
    q = random_q(model, rng)
    assert model.eval("g", q).shape == (4,)
    assert model.eval("L", q).shape == (6,)
    assert model.eval("M", q).shape == (4, 4)
    assert model.eval("G", q).shape == (4, 6)
