"""The built-in solver names, without importing a solver (or numpy): what ``tot solve
--solver X`` checks while argparse reads the command line (tot.commands.solve.SolverChoices)."""
from __future__ import annotations

import sys
from importlib.util import find_spec

# built-in solver name -> (its module, the class's ``requires``), so that get_solver and the
# CLI's --solver check load one module, not all of them (tests/test_cli_robust.py pins both)
BUILTIN_NAMES = {"integrator": ("integrator", ()), "reachability": ("reachability", ()),
                 "collocation": ("collocation", ()), "toppra": ("toppra_adapter", ("toppra",))}


def is_solver_name(name: str) -> bool:
    """Whether ``name`` is an available solver (as ``name in solver_names()``), importing no
    solver module (nor tot.solvers.base) for a built-in name that no registered class replaces."""
    base = sys.modules.get("tot.solvers.base")
    if name in BUILTIN_NAMES and (base is None or name not in base.REGISTRY):
        return all(find_spec(m) is not None for m in BUILTIN_NAMES[name][1])
    from .base import solver_names

    return name in solver_names()
