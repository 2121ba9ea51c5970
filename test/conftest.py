"""Shared fixtures of the unit tests (keep this file small)."""
import numpy as np
import pytest


@pytest.fixture
def rng():
    """A seeded generator: every test draws the same "random" poses on every run."""
    return np.random.default_rng(20240521)


@pytest.fixture
def random_q(rng):
    """``random_q(arm, n)``: n joint vectors drawn uniformly inside the arm's limits, shape (n, joints)."""
    def draw(arm, n, margin=0.0):
        span = arm.upper - arm.lower
        return arm.lower + margin * span + (1 - 2 * margin) * span * rng.random((n, arm.joints))
    return draw
