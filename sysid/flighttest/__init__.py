"""Flight tests: campaigns as data, sensors, flying them, flight logs and their storage.

Modules, in import order: :mod:`~sysid.flighttest.campaign` (campaigns as frozen
dataclasses or TOML), :mod:`~sysid.flighttest.sensors` (sensor error presets),
:mod:`~sysid.flighttest.flightlog` (the log schema), :mod:`~sysid.flighttest.logfiles`
(the Parquet and ``.mat`` files of one log), :mod:`~sysid.flighttest.campaign_store`
(resumable campaign folders; both read and write only),
:mod:`~sysid.flighttest.flight` (trimming, sizing and flying campaigns, into a folder
when asked) and :mod:`~sysid.flighttest.jsbsim_plant` (a JSBSim aircraft as the plant:
trim, fly, log; needs the optional ``jsbsim``), with
:mod:`~sysid.flighttest.jsbsim_fcs` (its flight control system read and bypassed).
Command line: ``python -m sysid.fly`` (:mod:`~sysid.flighttest.fly`).
"""

from .campaign import (
                       Campaign,
                       TestPoint,
                       campaign_to_toml,
                       load_campaign,
                       preset,
                       quick_campaign,
                       thesis_campaign,
)
from .campaign_store import CampaignStore, export_mat
from .flight import fly_campaign, fly_points, logs_from_simulation
from .flightlog import FlightLog
from .logfiles import read_mat, read_parquet, write_mat, write_parquet
from .sensors import SENSOR_PRESETS, SensorPreset, sensor_preset

__all__ = ["Campaign", "TestPoint", "campaign_to_toml", "load_campaign", "preset",
           "quick_campaign", "thesis_campaign", "fly_campaign", "fly_points",
           "logs_from_simulation", "FlightLog", "SENSOR_PRESETS", "SensorPreset",
           "sensor_preset", "CampaignStore", "export_mat", "read_mat", "read_parquet",
           "write_mat", "write_parquet"]
