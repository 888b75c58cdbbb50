"""tot: time-optimal path following of tendon-driven robots and tensegrity structures.

Implements Aldrich, Skelton, Kreutz-Delgado, "Control Synthesis for a Class of Light and
Agile Robotic Tensegrity Structures" (ACC 2003). Data flows one way:
spec -> model -> path dynamics -> constraints -> solver -> result -> plots / CLI.

The public Python API (loaded lazily: ``import tot`` imports none of numpy, CasADi or
matplotlib until a name is used):

    import tot
    problem = tot.Problem.from_file("problems/two_link_pulley.yaml")
    result = tot.solve(problem, solver="integrator", grid=1000)
    result                      # Result(integrator, optimal, T = 1.2345 s, certified, N = 1000)
    traj = result.trajectory()  # q, qdot, qddot, tensions, saturation, s at any time t
    traj(0.5).q

Importing ``tot`` also makes sure numba's on-disk cache has a writable home before numba is
first imported (see ``_numba_cache_dir``).
"""
from __future__ import annotations

import importlib
import os as _os

__version__ = "0.1.0"

# public name -> module that defines it
_LAZY = {
    "Problem": "tot.problem",
    "Result": "tot.result",
    "Certificate": "tot.result",
    "Status": "tot.result",
    "Trajectory": "tot.trajectory",
    "load_result": "tot.saved",
    "get_solver": "tot.solvers.base",
    "solver_names": "tot.solvers.base",
    "solve": "tot.api",
    "solve_options": "tot.api",
    "animate": "tot.plots.animation",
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


def _writable_dir(path: str) -> bool:
    """Whether files can be created in ``path`` (creating it if needed); never raises."""
    try:
        _os.makedirs(path, exist_ok=True)
        probe = _os.path.join(path, f".tot-probe-{_os.getpid()}")
        with open(probe, "w"):
            pass
        _os.remove(probe)
        return True
    except OSError:
        return False


def _numba_cache_dir(package_dir: str, environ) -> str | None:
    """Choose NUMBA_CACHE_DIR for tot's compiled kernels (``@njit(cache=True)``).

    Left alone when the user set NUMBA_CACHE_DIR or when the package's own ``__pycache__`` is
    writable (numba's default). For a read-only install: the user cache directory
    ($XDG_CACHE_HOME or ~/.cache)/tot/numba; if that is not writable either, a fresh temporary
    directory (compiled code is then not kept between runs: no persistent caching). Returns the
    directory to use, or None to keep numba's default."""
    if environ.get("NUMBA_CACHE_DIR"):
        return None
    pycache = _os.path.join(package_dir, "__pycache__")
    if _os.access(pycache if _os.path.isdir(pycache) else package_dir, _os.W_OK):
        return None
    base = environ.get("XDG_CACHE_HOME") or _os.path.join(_os.path.expanduser("~"), ".cache")
    user = _os.path.join(base, "tot", "numba")
    if _writable_dir(user):
        return user
    import tempfile

    try:
        return tempfile.mkdtemp(prefix="tot-numba-")
    except OSError:
        return None


def _setup_numba_cache() -> None:
    chosen = _numba_cache_dir(_os.path.dirname(_os.path.abspath(__file__)), _os.environ)
    if chosen is None:
        return
    _os.environ["NUMBA_CACHE_DIR"] = chosen
    import sys

    if "numba.core.config" in sys.modules:  # numba was imported before tot
        sys.modules["numba.core.config"].CACHE_DIR = chosen


_setup_numba_cache()
