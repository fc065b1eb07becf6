"""The thesis comparisons: pipeline, report and the published figures quoted beside it.

:mod:`~sysid.compare.pipeline` (campaign -> coefficients -> models -> results, cached),
:mod:`~sysid.compare.report` (figures and the Markdown/HTML report) and
:mod:`~sysid.compare.thesis_results` (the thesis' printed figures). Command line:
``python -m sysid.compare``.
"""

from ..errors import CompareError
from .pipeline import PRESETS, main, run

__all__ = ["PRESETS", "CompareError", "run", "main"]
