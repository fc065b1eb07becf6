"""Fixtures for the sysid tests: the quick campaign flown once per session."""

import pytest

from sysid.flighttest.campaign import quick_campaign
from sysid.flighttest.flight import fly_points


@pytest.fixture(scope="session")
def quick():
    return quick_campaign()


@pytest.fixture(scope="session")
def ideal_logs(quick):
    return fly_points(quick.points, quick, sensors="ideal", seed=0)


@pytest.fixture(scope="session")
def noisy_logs(quick):
    return fly_points(quick.points, quick, sensors="flight_test", seed=7)


@pytest.fixture(scope="session")
def ray_local(ray_temp_dir):
    """One local Ray instance with 2 CPUs for every test that uses Ray (its workers, with
    TensorFlow imported, are reused across tests); the engines leave it running. Its
    files go into ``ray_temp_dir`` (``RAY_TMPDIR``, tests/conftest.py), removed after the
    session."""
    ray = pytest.importorskip("ray")
    if not ray.is_initialized():
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
    yield ray
    ray.shutdown()
