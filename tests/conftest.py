"""Shared test fixtures.

The aerodynamic tables are never part of the repository: tests read them from the data
folder the package resolves (``F16_AERO_DATA`` or ``../shared/f16_aero``).
"""

import os

import numpy as np
import pytest

# Keep TensorFlow's C++ start-up chatter out of the test output.
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")

from f16_model.data import resolve_data_dir


@pytest.fixture(scope="session")
def data_dir():
    return resolve_data_dir()


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)
