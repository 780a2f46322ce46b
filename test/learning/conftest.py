"""A small synthetic model shared by the learning tests (trained once per session)."""

import pytest

from pioneer_push_predictor.learning.synthetic import synthetic_training_set


@pytest.fixture(scope="session")
def synthetic():
    """``(model, pushes, cube_features, cube_pose)`` of the synthetic carry rule."""
    return synthetic_training_set(contacts_per_link=15, repeats=2, seed=0)
