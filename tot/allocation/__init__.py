"""Tendon allocation (paper Sec. 2-4): the tension box, the paper's formulas, the real-time
min-max allocator.

- :mod:`tot.allocation.box`: TensionBox (t_min, t_max, margin delta; t_d, D, S, gamma);
- :mod:`tot.allocation.formulas`: G_pinv, G_perp, rank, existence, eta_2, eta_inf, allocate,
  least_squares_batch, the Sec. 4 leverage bounds;
- :mod:`tot.allocation.minmax`: MinMaxAllocator (eta_inf per call in microseconds), minmax_1d;
  its kernels in :mod:`tot.allocation._simplex`, its HiGHS fallback in :mod:`tot.allocation.highs`.

The names below are the public API; ``from tot import allocation as alloc`` then ``alloc.X``.
The real-time allocator (numba) is loaded on first use.
"""
from __future__ import annotations

from .box import TensionBox, check_bounds, gamma, saturation, scaling
from .formulas import (EXIST_RTOL, FEAS_TOL, Allocation, AllocationStatus, allocate, decompose, eta_2,
                       eta_inf, exists, least_squares_batch, leverage_k, pulley_bound, rank, rho,
                       tensegrity_bound, tensions)

__all__ = [
    "EXIST_RTOL", "FEAS_TOL", "AllocationStatus", "Allocation", "TensionBox", "check_bounds", "scaling",
    "decompose",
    "rank", "rho", "exists", "eta_2", "eta_inf", "tensions", "saturation", "gamma", "allocate",
    "least_squares_batch", "minmax_1d", "MinMaxAllocator", "pulley_bound", "leverage_k",
    "tensegrity_bound", "quiet_highs",
]

_LAZY = {"MinMaxAllocator": "minmax", "minmax_1d": "minmax", "KKT_RCOND": "minmax", "quiet_highs": "highs"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
        globals()[name] = value  # cached, so tools that read the module's namespace (pdoc) see it
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
