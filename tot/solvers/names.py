"""The built-in back-ends, without importing one (or numpy): what tot.solvers.base loads and
what ``tot solve --solver X`` checks while argparse reads the command line
(tot.commands.solve.SolverChoices). Imports nothing of tot, so both may use it."""
from __future__ import annotations

import sys
from importlib.util import find_spec

# built-in solver name -> (its module, the class's ``requires``), in display order, so that
# get_solver and the CLI's --solver check load one module, not all of them (tests/test_cli_robust.py pins both)
BUILTIN_NAMES = {"integrator": ("integrator", ()), "reachability": ("reachability", ()),
                 "collocation": ("collocation", ()), "toppra": ("toppra_adapter", ("toppra",))}
BUILTIN = tuple(mod for mod, _ in BUILTIN_NAMES.values())  # modules, display order


def builtin_available(name: str) -> bool | None:
    """Whether the built-in back-end ``name`` is available (its ``requires`` importable), importing
    no solver module; None when ``name`` is no built-in or a registered class replaces it (then
    only tot.solvers.base.solver_names can tell)."""
    base = sys.modules.get("tot.solvers.base")  # loaded already: its registry may replace a name
    if name not in BUILTIN_NAMES or (base is not None and name in base.REGISTRY):
        return None
    return all(find_spec(m) is not None for m in BUILTIN_NAMES[name][1])
