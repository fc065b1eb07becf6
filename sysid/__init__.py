"""System identification on top of :mod:`f16_model`.

Modules: :mod:`~sysid.campaign` (flight-test campaigns as data), :mod:`~sysid.flight`
(flying them), :mod:`~sysid.sensors` and :mod:`~sysid.flightlog` (what is recorded and
its schema), :mod:`~sysid.storage` (campaign folders, Parquet and .mat),
:mod:`~sysid.differentiate` and :mod:`~sysid.preprocess` (total coefficients),
:mod:`~sysid.features`, :mod:`~sysid.datasets`, :mod:`~sysid.models` and
:mod:`~sysid.metrics` (identification), :mod:`~sysid.compare` (the thesis comparisons and
their reports). Command lines: ``python -m sysid.fly`` and ``python -m sysid.compare``.
"""

__all__ = []
