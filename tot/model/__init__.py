"""Symbolic model builder (paper Sec. 7).

Notation (follows the paper; ASCII names):

    q, qdot, qddot   generalized coordinates and rates (n)
    M(q)             mass matrix (eq. 6)
    V(q, qdot)       Coriolis / centripetal matrix from Christoffel symbols (eq. 7)
                     (the paper also writes V for the potential energy; here that is U)
    g(q)             gravity vector dU/dq
    K, U             kinetic and potential energy
    H(q)             nodal forces -> generalized forces, tau = H f (virtual work)
    C, C_o           tendon connectivity, l = C_o p_o + C p
    D(q)             direction cosines d_j = l_j / |l_j| (the paper also writes D for diag(2/f_y))
    G(q)             tendon coupling, tau = G t, G = -H C^T D = -dL/dq
    L(q)             tendon lengths (m)
    t, t_min, f_y    tensions and their bounds
"""
from .build import Model, build_model

__all__ = ["Model", "build_model"]
