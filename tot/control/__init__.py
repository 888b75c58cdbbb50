"""Closed-loop tracking under model error, disturbance and tendon bandwidth (paper Sec. 6).

    from tot.control import simulate
    sim = simulate(problem, reference, controller="robust", uncertainty=0.1, disturbance=0.05)
    sim.summary()["max_tracking_error"]

Modules: reference (q_d(t) from a Result's samples; lag_margin: the plan's box for a tendon lag;
slowed: the equal-duration control), plant (perturbed true model, disturbance,
tendon actuators), controller (the Sec. 6 law), simulate (integration, SimResult).
"""
from .controller import ALLOCATORS, CONTROLLERS, Controller, Gains, default_gains
from .plant import Disturbance, Plant, Tendons, make_plant, perturb_spec, skew_matrix
from .reference import Reference, lag_margin, slowed
from .simulate import SimResult, gain_from_condition, simulate

__all__ = ["simulate", "SimResult", "gain_from_condition", "Reference", "lag_margin", "slowed", "Plant", "Tendons", "Disturbance",
           "make_plant", "perturb_spec", "skew_matrix", "Controller", "Gains", "default_gains",
           "CONTROLLERS", "ALLOCATORS"]
