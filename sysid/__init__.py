"""System identification on top of :mod:`f16_model`, one sub-package per pipeline stage.

* :mod:`sysid.flighttest`: campaigns as data, sensors, flying them, flight logs, storage;
* :mod:`sysid.coefficients`: differentiation and preprocessing into total coefficients;
* :mod:`sysid.identification`: feature sets, data sets, the Keras regressor, metrics;
* :mod:`sysid.compare`: the thesis comparisons and their reports;
* :mod:`sysid.weight_balance`: in-flight weight and balance with structured networks.

Below them all: :mod:`~sysid.errors`, :mod:`~sysid.kinematics`, :mod:`~sysid.earth` (the
Earth of real logs), :mod:`~sysid.report`,
:mod:`~sysid.progress`, :mod:`~sysid.provenance` (code fingerprints and provenance
records), :mod:`~sysid.io` and :mod:`~sysid.backend`. ``docs/architecture.md`` shows the data
flow. Command lines: ``python -m sysid.fly``, ``python -m sysid.compare`` and
``python -m sysid.wb_estimate``.
"""

__all__ = []
