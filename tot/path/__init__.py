"""Paths q(s) and the path-following dynamics tau = m_s a + c_s b + g_s (eq. 4)."""
from .paths import ExpressionPath, Path, SplinePath, TaskPath, make_path

__all__ = ["Path", "SplinePath", "ExpressionPath", "TaskPath", "make_path"]
