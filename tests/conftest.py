"""Shared fixtures: the problem library and a seeded random generator."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

PROBLEMS_DIR = Path(__file__).resolve().parent.parent / "problems"


@pytest.fixture
def problems_dir() -> Path:
    """The folder of shipped problem specs (problems/*.yaml)."""
    return PROBLEMS_DIR


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, fresh per test, so every test draws the same points on every run."""
    return np.random.default_rng(20030601)
