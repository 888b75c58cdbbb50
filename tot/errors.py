"""Errors that the CLI turns into one-line messages (no traceback)."""
from .spec import SpecError


class TotError(RuntimeError):
    """A well-formed problem that tot cannot solve as posed (exit code 1); ``s`` says where on the
    path, when a place is known."""

    def __init__(self, message: str, s: float | None = None):
        super().__init__(message)
        self.s = s


class InfeasibleError(TotError):
    """No admissible tensions exist somewhere on the path; ``s`` says where."""


__all__ = ["SpecError", "TotError", "InfeasibleError"]
