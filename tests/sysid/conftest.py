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
