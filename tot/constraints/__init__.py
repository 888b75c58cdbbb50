"""Path constraints (Sec. 5): everything that turns limits into rows A a + B b + C <= 0.

- rows.py: Canonical rows and ``canonical(problem, coeffs)``: tendon rows by allocation mode
  (least-squares rows, zonotope facets), then every limit of limits.LIMITS;
- limits.py: joint limits as row builders (rows, velocity caps, certificate check, toppra form);
- facets.py: zonotope facet normals (the one implementation) and support values;
- discretization.py: the three-point grid scheme, the grid nodes, segment times and durations;
- mvc.py: acceleration bounds f, g and the maximum-velocity curve.

The integrator's phase-plane machinery (tables, curves, switch points, exact profile, LP
polygons) lives with it in tot.solvers.integrator.
"""
from .discretization import POSITIONS, duration, segment_points, segment_times, three_point, times
from .facets import facet_count, facet_normal, facet_normals
from .limits import LIMITS, Limit, register_limit
from .mvc import accel_bounds, bounds, check_rest, mvc, mvc_rows
from .rows import (FACET_LIMIT, RANK_TOL, Canonical, FacetLimitError, canonical, check_rank, check_rank_G,
                   least_squares_rows, least_squares_tau_rows, tension_rows, zonotope_rows, zonotope_tau_rows)

__all__ = [
    "POSITIONS", "duration", "segment_points", "segment_times", "three_point", "times", "facet_count",
    "facet_normal", "facet_normals", "LIMITS", "Limit", "register_limit", "accel_bounds", "bounds",
    "check_rest", "mvc", "mvc_rows", "FACET_LIMIT", "RANK_TOL", "Canonical", "FacetLimitError",
    "canonical", "check_rank", "check_rank_G", "least_squares_rows", "least_squares_tau_rows",
    "tension_rows", "zonotope_rows", "zonotope_tau_rows",
]
