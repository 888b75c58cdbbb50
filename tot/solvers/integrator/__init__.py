"""The switching-point integrator (Sec. 5, Theorem 2) and the phase-plane machinery only it uses:

    solver.py         IntegratorSolver: curves from the start, the switch points and the end,
                      their lower envelope, the exact or grid output
    phase.py          PhaseTable: the rows, velocity caps and MVC on a fine table in s
    rowfit.py         RowFit: the rows exact at every s (piecewise Chebyshev, refined)
    exact_table.py    ExactTable: the table on a RowFit, limit rows at rank drops of G, the MVC
                      by Newton
    grid.py           grid_profile: the grid output under the exact profile
    integrate.py      the curves: b' = 2 g or 2 f by DOP853 with events, restarted at kinks;
                      lead-ins out of singular points and rest ends (q' = 0)
    curves.py         a curve's dense output and the envelope the integration compares with
    switch_points.py  switch-point candidates on the MVC (tangent, discontinuity, singular)
    exact_profile.py  the exact profile as Hermite segments with exact one-sided a
    polygon.py        free / minmax rows as LP polygon edges where the zonotope has too many facets
"""
from .solver import IntegratorSolver

__all__ = ["IntegratorSolver"]
