"""The process's C heap: keep freed memory for the next call instead of faulting it back in.

A solve allocates and frees arrays of a few hundred kB to tens of MB (stage rows, samples,
tensions). glibc's malloc returns the free memory at the top of its heap to the system as soon
as more than M_TRIM_THRESHOLD (128 kB at start) is free, and the next call faults those pages
back in, each one zeroed by the kernel: on robot6_vel_acc at N = 1000 about 1070 page faults
and 4-5 ms of system time in a 17-22 ms certified solve() (2-core VM, 2026-12-16).

:func:`keep_freed_memory` (called once per process by Solver.solve) sets M_TRIM_THRESHOLD to
TRIM_MB and M_MMAP_THRESHOLD to MMAP_MB, glibc's own ceiling for its dynamic mmap threshold
(setting either fixes both): a block below MMAP_MB comes from the heap, and up to TRIM_MB of
freed heap stays with the process. Nothing is done where ``TOT_MALLOC=system``, where the user
tunes glibc already (MALLOC_TRIM_THRESHOLD_, MALLOC_MMAP_THRESHOLD_, MALLOC_TOP_PAD_ or
GLIBC_TUNABLES), or without glibc's mallopt (macOS, Windows, musl).
"""
from __future__ import annotations

import os
import sys

TRIM_MB = 64
MMAP_MB = 32
ENV = "TOT_MALLOC"  # "system": leave the C heap alone
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc malloc.h
_USER_ENV = ("MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_", "MALLOC_TOP_PAD_", "GLIBC_TUNABLES")
_state: dict[str, bool | None] = {"done": None}  # None: not tried; True: set; False: left alone


def keep_freed_memory() -> bool:
    """Set glibc's trim and mmap thresholds once per process (see the module docstring).
    Returns whether they are tot's."""
    if _state["done"] is not None:
        return bool(_state["done"])
    _state["done"] = False
    if (not sys.platform.startswith("linux") or os.environ.get(ENV, "").lower() == "system"
            or any(k in os.environ for k in _USER_ENV)):
        return False
    try:
        import ctypes

        mallopt = ctypes.CDLL(None).mallopt  # glibc's (musl has none: AttributeError)
        mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
        ok = mallopt(_M_TRIM_THRESHOLD, TRIM_MB << 20) == 1 and mallopt(_M_MMAP_THRESHOLD, MMAP_MB << 20) == 1
    except (OSError, AttributeError):
        return False
    _state["done"] = ok
    return ok
