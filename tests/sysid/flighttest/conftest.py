"""Fixtures of the flight-test tests: the quick campaign flown once into a folder."""

from types import SimpleNamespace

import pytest

from sysid.flighttest import flight
from sysid.flighttest.campaign import quick_campaign
from sysid.flighttest.flight import fly_campaign

from ._logs import KW


@pytest.fixture(scope="session")
def flown(tmp_path_factory):
    """The quick campaign flown once into a folder; ``raw`` are the logs ``fly_points``
    returned, ``logs`` those read back from the folder."""
    camp = quick_campaign()
    folder = tmp_path_factory.mktemp("campaign_a")
    raw, calls = [], []
    real = flight.fly_points

    def recording(points, *args, **kwargs):
        calls.append([p.name for p in points])
        out = real(points, *args, **kwargs)
        raw.extend(out)
        return out

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(flight, "fly_points", recording)
        logs = fly_campaign(camp, folder, **KW)
    return SimpleNamespace(campaign=camp, folder=folder, logs=logs, raw=raw, calls=calls)
