"""The thesis comparisons, as typed stages, and their reports.

:mod:`~sysid.compare.config` (presets and :class:`RunConfig`, validated once),
:mod:`~sysid.compare.specs` (:class:`ModelSpec` and its cache key),
:mod:`~sysid.compare.stages` (campaign, modelling data, selection, epochs, training,
checks), :mod:`~sysid.compare.epochs` (grouped-CV epoch choice),
:mod:`~sysid.compare.headline` (the headline model per coefficient, chosen by grouped CV),
:mod:`~sysid.compare.derivatives` (identified derivatives against the plant's),
:mod:`~sysid.compare.scores` (typed scores, seed aggregation, ``summary.json``),
:mod:`~sysid.compare.pipeline` (:func:`run`: the stages in order),
:mod:`~sysid.compare.cli` (the command line; ``python -m sysid.compare`` runs
:mod:`~sysid.compare.__main__`), :mod:`~sysid.compare.engine`
(local or Ray training jobs), :mod:`~sysid.compare.checks` (baselines and proof of
match), :mod:`~sysid.compare.diagnosis` (envelope coverage),
:mod:`~sysid.compare.reconstruction` (scoring the compatibility check),
:mod:`~sysid.compare.report` (figures and the Markdown/HTML report),
:mod:`~sysid.compare.tune` (``python -m sysid.tune``),
:mod:`~sysid.compare.published` (the index of the published reports) and
:mod:`~sysid.compare.thesis_results` (the thesis' printed figures).
"""

from ..errors import CompareError
from .cli import main
from .config import PRESETS, RunConfig
from .pipeline import run
from .specs import ModelSpec

__all__ = ["PRESETS", "CompareError", "RunConfig", "ModelSpec", "run", "main"]
