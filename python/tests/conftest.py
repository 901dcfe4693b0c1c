"""Shared fixtures and helpers of the melarm Python tests."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

import melarm

sys.path.insert(0, str(Path(__file__).parent))

settings.register_profile("melarm", deadline=None, max_examples=200)
settings.load_profile("melarm")

#: The mirror across the sagittal plane, M = diag(-1, 1, 1).
M = np.diag([-1.0, 1.0, 1.0])


@pytest.fixture
def right() -> melarm.Arm:
    return melarm.Arm("right")


@pytest.fixture
def left() -> melarm.Arm:
    return melarm.Arm("left")


@pytest.fixture
def free() -> melarm.Arm:
    """Table 1's right arm without joint limits."""
    return melarm.Arm("right", limits=None)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def within_table1(rng: np.random.Generator, n: int, margin: float = 0.0) -> np.ndarray:
    """``n`` postures uniformly inside Table 1's ranges (shrunk by ``margin``)."""
    lim = melarm.Arm().limits
    assert lim is not None
    return rng.uniform(lim[:, 0] + margin, lim[:, 1] - margin, size=(n, 7))


def random_rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` uniformly random rotation matrices, (n, 3, 3)."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.array([quat_to_rot(v) for v in q])


def quat_to_rot(v: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = v / np.linalg.norm(v)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
