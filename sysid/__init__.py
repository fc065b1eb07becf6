"""System identification on top of :mod:`f16_model`.

Modules: :mod:`~sysid.flighttest.campaign` (flight-test campaigns as data), :mod:`~sysid.flighttest.flight`
(flying them), :mod:`~sysid.flighttest.sensors` and :mod:`~sysid.flighttest.flightlog` (what is recorded and
its schema), :mod:`~sysid.flighttest.storage` (campaign folders, Parquet and .mat),
:mod:`~sysid.coefficients.differentiate` and :mod:`~sysid.coefficients.preprocess` (total coefficients),
:mod:`~sysid.identification.features`, :mod:`~sysid.identification.datasets`, :mod:`~sysid.identification.regressor` and
:mod:`~sysid.identification.metrics` (identification), :mod:`~sysid.compare` (the thesis comparisons and
their reports). Command lines: ``python -m sysid.fly`` and ``python -m sysid.compare``.
"""

__all__ = []
