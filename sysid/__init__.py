"""System identification on top of :mod:`f16_model` (campaigns, preprocessing, models).

The stages arrive with their issues; this package is a placeholder so far.
"""

__all__ = []
