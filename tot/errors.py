"""Errors that the CLI turns into one-line messages (no traceback).

This module imports nothing heavy: ``tot --help`` and every spec error are reported without
loading numpy, CasADi or pydantic.
"""


class SpecError(ValueError):
    """A problem specification (or a command-line argument) is malformed: exit code 2.

    The message names the key; several independent errors are given one per line."""


class TotError(RuntimeError):
    """A well-formed problem that tot cannot solve as posed (exit code 1); ``s`` says where on the
    path, when a place is known."""

    def __init__(self, message: str, s: float | None = None):
        super().__init__(message)
        self.s = s


class InfeasibleError(TotError):
    """No admissible tensions exist somewhere on the path; ``s`` says where."""


__all__ = ["SpecError", "TotError", "InfeasibleError"]
