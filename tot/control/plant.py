"""The true plant of a simulation: perturbed model, external disturbance, tendon actuators.

* Parameters (``perturb_spec``): every mass, length, mass-centre distance, inertia, pulley radius
  and every fixed position (chain bases, anchors) of the spec is changed by a relative error P,
  seeded and reproducible: x -> x (1 + P xi) with xi = +-1 drawn per parameter (so each error has
  magnitude exactly P); positions move by P xi l_c per coordinate with l_c the mean bar length
  (in-plane coordinates only for planar specs). Inertias left to the thin-rod default
  m a^2 / 12 are perturbed from that default. Gravity and tendon bounds are not perturbed.
  The true model is ``build_model`` of the perturbed spec: nothing is typed by hand.
* Disturbance d_w(t) (``Disturbance``): constant, sinusoid or band-limited noise with
  |d_w,i(t)| <= D peak_i, peak_i the largest planned |tau_i| (per coordinate, so rad and m
  coordinates keep their units). It enters as  M qddot + V qdot + g + d_w = G f.
* Tendons (``Tendons``): the command is clipped to [t_min, f_y] of the plant, then the force f
  follows it through a first-order lag  T_a fdot = u - f  (T_a = 0: f = u, ideal).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.signal import butter, sosfiltfilt

from ..errors import TotError
from ..model import Model, build_model
from ..spec import Spec, parse_spec

KINDS = ("none", "constant", "sine", "noise")


def perturb_spec(spec: Spec, P: float, seed: int = 0, only: int | None = None) -> tuple[Spec, dict[str, float]]:
    """The spec with every physical parameter off by a relative error P (see module doc).

    Returns (perturbed spec, {parameter path: relative change}). P = 0 returns the spec itself.
    ``only``: the only parameter changed (by +P, in the order of the returned dict; the others
    are left as they are): the one-at-a-time perturbations of ``tot.control.gains.apriori_condition``.
    """
    if P < 0 or P >= 1:
        raise TotError(f"uncertainty P = {P}: need 0 <= P < 1")
    if P == 0:
        return spec, {}
    trees = [b.name for b in spec.bodies if b.type in ("tree", "urdf")]
    if trees:  # their parameters (link origins, tensors) are not in the module doc's list yet
        raise TotError(f"uncertainty P = {P}: perturbing a tree or URDF body ({trees[0]}) is not supported")
    rng = np.random.default_rng(seed)
    count = [0]

    def draw() -> float:
        if only is None:
            return float(rng.choice((-1.0, 1.0)))
        count[0] += 1
        return 1.0 if count[0] - 1 == only else 0.0

    data = spec.model_dump(mode="python")
    changes: dict[str, float] = {}

    def scale(where: str, value: float) -> float:
        xi = draw()
        changes[where] = P * xi
        return value * (1.0 + P * xi)

    lengths = [b["length"] for body in data["bodies"] for b in (body.get("bars") or [body])]
    l_c = float(np.mean(lengths))
    planar = all(body["planar"] for body in data["bodies"])

    def move(where: str, pos) -> list[float]:
        out = list(pos)
        for i in range(2 if planar else 3):
            xi = draw()
            out[i] = pos[i] + P * l_c * xi
            changes[f"{where}[{i}]"] = P * l_c * xi
        return out

    for body in data["bodies"]:
        name = body["name"]
        if body["type"] == "chain":
            body["base"] = move(f"{name}.base", body["base"])
            for bar in body["bars"]:
                w = f"{name}.{bar['name']}"
                m0, a0 = bar["mass"], bar["length"]
                J0 = bar["inertia"] if bar["inertia"] is not None else m0 * a0**2 / 12.0
                c0 = bar["com"] if bar["com"] is not None else a0 / 2.0
                bar["mass"] = scale(f"{w}.mass", m0)
                bar["length"] = scale(f"{w}.length", a0)
                bar["com"] = scale(f"{w}.com", c0)
                bar["inertia"] = scale(f"{w}.inertia", J0)
        else:
            m0, a0 = body["mass"], body["length"]
            J0 = body["inertia"] if body["inertia"] is not None else m0 * a0**2 / 12.0
            body["mass"] = scale(f"{name}.mass", m0)
            body["length"] = scale(f"{name}.length", a0)
            body["inertia"] = scale(f"{name}.inertia", J0)
    for a in data["anchors"]:
        a["position"] = move(f"anchor.{a['name']}", a["position"])
    for t in data["tendons"]:
        for k, pl in enumerate(t.get("pulleys") or []):
            pl["radius"] = scale(f"{t['name']}.pulley{k}.radius", pl["radius"])
    return parse_spec(data, f"{spec.name} (perturbed, P = {P}, seed = {seed})"), changes


@dataclass
class Disturbance:
    """d_w(t) with |d_w,i| <= amplitude_i: 'none', 'constant' (random signs), 'sine' (frequency
    ``freq`` Hz, random phases) or 'noise' (Gaussian white noise through a 4th-order Butterworth
    low-pass at ``freq`` Hz, zero-phase, scaled so that max |d_w,i| = amplitude_i; linear in t
    between samples at 20 freq). Seeded."""

    kind: str = "none"
    amplitude: np.ndarray = field(default_factory=lambda: np.zeros(0))
    freq: float = 2.0
    seed: int = 0
    t_end: float = 1.0

    def __post_init__(self):
        if self.kind not in KINDS:
            raise TotError(f"disturbance kind {self.kind!r} is not one of {KINDS}")
        self.amplitude = np.asarray(self.amplitude, dtype=float)
        n = self.amplitude.size
        rng = np.random.default_rng(self.seed + 7919)
        self._signs = rng.choice((-1.0, 1.0), n)
        self._phase = rng.uniform(0, 2 * np.pi, n)
        self._tt = self._dd = None
        if self.kind == "noise":
            if self.freq <= 0:
                raise TotError("noise disturbance: bandwidth must be positive")
            fs = 20.0 * self.freq
            N = int(np.ceil(self.t_end * fs)) + 64
            w = rng.standard_normal((N, n))
            sos = butter(4, self.freq, fs=fs, output="sos")
            d = sosfiltfilt(sos, w, axis=0)
            d /= np.maximum(np.max(np.abs(d), axis=0), 1e-300)
            self._tt = np.arange(N) / fs
            self._dd = d * self.amplitude

    @property
    def bound(self) -> float:
        """max_i max_t |d_w,i(t)| (the disturbance bound used by the gain condition (5))."""
        return 0.0 if self.kind == "none" or not self.amplitude.size else float(np.max(np.abs(self.amplitude)))

    def __call__(self, t: float) -> np.ndarray:
        if self.kind == "none":
            return np.zeros(self.amplitude.size)
        if self.kind == "constant":
            return self.amplitude * self._signs
        if self.kind == "sine":
            return self.amplitude * np.sin(2 * np.pi * self.freq * t + self._phase)
        k = min(max(int(t * 20.0 * self.freq), 0), len(self._tt) - 2)
        w = min(max((t - self._tt[k]) * 20.0 * self.freq, 0.0), 1.0)
        return (1 - w) * self._dd[k] + w * self._dd[k + 1]


@dataclass
class Tendons:
    """Actuators: command clipped to [t_min, f_y], force through a lag T_a (s; 0 = ideal)."""

    t_min: np.ndarray
    f_y: np.ndarray
    T_a: float = 0.0

    def clip(self, u: np.ndarray) -> tuple[np.ndarray, bool]:
        c = np.clip(u, self.t_min, self.f_y)
        return c, bool(np.any(c != u))


class Plant:
    """The true plant: model (perturbed), disturbance, tendons; forward dynamics in one call.

    ``dynamics(q, qdot, f, d)`` -> qddot = M^-1 (G f - V qdot - g - d).
    """

    def __init__(self, model: Model, disturbance: Disturbance | None = None, tendons: Tendons | None = None,
                 changes: dict | None = None):
        self.model = model
        self.n, self.m = model.n, model.m
        self.disturbance = disturbance or Disturbance("none", np.zeros(model.n))
        self.tendons = tendons or Tendons(model.t_min, model.t_max, 0.0)
        self.changes = changes or {}
        q, qd, f = ca.SX.sym("q", model.n), ca.SX.sym("qd", model.n), ca.SX.sym("f", model.m)
        M = model.M(q)
        rhs = model.G(q) @ f - model.V(q, qd) @ qd - model.g(q)
        self._mr = ca.Function("plant_terms", [q, qd, f], [M, rhs])
        self._mGg = ca.Function("plant_MVgG", [q, qd], [M, model.V(q, qd), model.g(q), model.G(q)])
        self._maps: dict = {}

    def dynamics(self, q, qd, f, d) -> np.ndarray:
        M, rhs = self._mr(q, qd, f)
        return np.linalg.solve(np.asarray(M), np.asarray(rhs).ravel() - d)

    def terms_batch(self, Q, QD):
        """(M, V, g, G) at every row of Q, QD (N, n): (N, n, n), (N, n, n), (N, n), (N, n, m)."""
        N, n, m = len(Q), self.n, self.m
        if N not in self._maps:
            self._maps[N] = self._mGg.map(N)
        M, V, g, G = self._maps[N](Q.T, QD.T)
        M = np.asarray(M).reshape(n, N, n).transpose(1, 0, 2)
        V = np.asarray(V).reshape(n, N, n).transpose(1, 0, 2)
        G = np.asarray(G).reshape(n, N, m).transpose(1, 0, 2) if m else np.zeros((N, n, 0))
        return M, V, np.asarray(g).T, G

    def terms(self, q, qd):
        """(M, V, g, G) of the true plant as numpy arrays."""
        M, V, g, G = self._mGg(q, qd)
        return np.asarray(M), np.asarray(V), np.asarray(g).ravel(), np.asarray(G).reshape(self.n, self.m)


def make_plant(nominal: Model, uncertainty: float = 0.0, seed: int = 0, disturbance: str = "none",
               amplitude=None, freq: float = 2.0, t_end: float = 1.0, T_a: float = 0.0) -> Plant:
    """True plant for a nominal model: perturbed spec (P = ``uncertainty``), d_w of the given kind
    and amplitude vector (n,), tendon lag T_a."""
    if T_a < 0:
        raise TotError(f"tendon time constant T_a = {T_a}: must be >= 0")
    spec, changes = perturb_spec(nominal.spec, uncertainty, seed)
    model = nominal if spec is nominal.spec else build_model(spec)
    amp = np.zeros(nominal.n) if amplitude is None else np.broadcast_to(np.asarray(amplitude, float), (nominal.n,))
    dist = Disturbance(disturbance if np.any(amp > 0) else "none", amp.copy(), freq, seed, t_end)
    return Plant(model, dist, Tendons(model.t_min.copy(), model.t_max.copy(), float(T_a)), changes)


def skew_matrix(model: Model) -> ca.Function:
    """N(q, qdot) = Mdot - 2 V (skew-symmetric when V is built from Christoffel symbols)."""
    q, qd = ca.SX.sym("q", model.n), ca.SX.sym("qd", model.n)
    M = model.M(q)
    Mdot = ca.jtimes(M, q, qd)
    return ca.Function("skew", [q, qd], [Mdot - 2 * model.V(q, qd)])
