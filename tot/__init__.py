"""tot: time-optimal path following of tendon-driven robots and tensegrity structures.

Implements Aldrich, Skelton, Kreutz-Delgado, "Control Synthesis for a Class of Light and
Agile Robotic Tensegrity Structures" (ACC 2003). Data flows one way:
spec -> model -> path dynamics -> constraints -> solver -> result -> plots / CLI.

The public Python API (loaded lazily: ``import tot`` imports none of numpy, CasADi or
matplotlib until a name is used)::

    import tot
    problem = tot.Problem.from_file("problems/two_link_pulley.yaml")
    result = tot.solve(problem, solver="integrator", grid=1000)
    result                      # Result(integrator, optimal, T = 1.2345 s, certified, N = 1000)
    traj = result.trajectory()  # q, qdot, qddot, tensions, saturation, s at any time t
    traj(0.5).q
"""
from __future__ import annotations

import importlib

__version__ = "0.1.0"

# public name -> module that defines it
_LAZY = {
    "Problem": "tot.problem",
    "Result": "tot.result",
    "Certificate": "tot.result",
    "Status": "tot.result",
    "Trajectory": "tot.trajectory",
    "load_result": "tot.trajectory",
    "get_solver": "tot.solvers.base",
    "solver_names": "tot.solvers.base",
    "solve": "tot.api",
    "solve_options": "tot.api",
    "animate": "tot.animation",
    "load_spec": "tot.spec",
    "TotError": "tot.errors",
    "InfeasibleError": "tot.errors",
    "SpecError": "tot.errors",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    """Import a public name on first use (PEP 562), so ``import tot`` stays light."""
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'tot' has no attribute {name!r}")
    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
