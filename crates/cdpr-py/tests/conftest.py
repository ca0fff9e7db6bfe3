"""Shared fixtures: the two bundled robots and the seed circle's five reference angles."""

import numpy as np
import pytest

import cdpr

# cdpr-math.md section 4: the reference table's angles, degrees.
ANGLES_DEG = np.array([0.0, 72.0, 144.0, 216.0, 288.0])


@pytest.fixture(scope="session")
def robot() -> cdpr.Robot:
    return cdpr.Robot.seed()


@pytest.fixture(scope="session")
def literal() -> cdpr.Robot:
    return cdpr.Robot.seed_literal()


@pytest.fixture(scope="session")
def circle() -> np.ndarray:
    """Poses at the five reference angles, shape (5, 3)."""
    return cdpr.seed_circle(np.radians(ANGLES_DEG))
