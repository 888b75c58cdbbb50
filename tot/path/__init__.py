"""Paths q(s) and the path-following dynamics tau = m_s a + c_s b + g_s (eq. 4)."""
from .make import make_path
from .paths import ExpressionPath, Path, SplinePath, TaskPath

__all__ = ["Path", "SplinePath", "ExpressionPath", "TaskPath", "make_path"]
