"""The project's own exceptions.

Every error names the problem and, where there is one, the valid range.
"""

__all__ = [
    "F16Error", "DataFolderError", "OutOfTableRangeError", "InputError", "TrimError",
    "SimulationError", "AeroModelError",
]


class F16Error(Exception):
    """Base class of every error raised by :mod:`f16_model`."""


class DataFolderError(F16Error, FileNotFoundError):
    """The aerodynamic data folder could not be found or is incomplete."""


class InputError(F16Error, ValueError):
    """An argument has the wrong shape, units or value."""


class OutOfTableRangeError(F16Error, ValueError):
    """A table query lies outside the grid of a hi-fi table.

    Attributes
    ----------
    variable : str
        Name of the offending variable (with its unit).
    value : float
        The first offending value.
    valid_range : tuple of float
        ``(low, high)`` the variable must lie in.
    index : tuple of int
        Batch index of the first offending value (in the flattened batch when the
        caller flattened it).
    """

    def __init__(self, variable, value, valid_range, index=(), context=""):
        self.variable = variable
        self.value = float(value)
        self.valid_range = tuple(float(v) for v in valid_range)
        self.index = tuple(int(i) for i in index)
        self.context = context
        where = f" at batch index {self.index}" if self.index else ""
        ctx = f" ({context})" if context else ""
        super().__init__(
            f"{variable} = {self.value:.6g} is outside the table range "
            f"[{self.valid_range[0]:g}, {self.valid_range[1]:g}]{where}{ctx}. "
            "Keep the query inside the range, or pass out_of_range='clamp' to clamp "
            "it to the table edge."
        )

    def with_context(self, context, index=None):
        """Return a copy of this error with more context (e.g. flight and time)."""
        return OutOfTableRangeError(
            self.variable, self.value, self.valid_range,
            self.index if index is None else index, context,
        )


class TrimError(F16Error, ValueError):
    """No trim exists (or none was found) for one or more requested conditions.

    Attributes
    ----------
    failed : numpy.ndarray of int
        Flat indices of the conditions that did not trim.
    reasons : list of str
        One reason per failed condition.
    result : TrimResult or None
        The whole (partially failed) result, for inspection.
    """

    def __init__(self, message, failed=(), reasons=(), result=None):
        import numpy as np

        self.failed = np.asarray(failed, dtype=int)
        self.reasons = list(reasons)
        self.result = result
        super().__init__(message)


class SimulationError(F16Error, RuntimeError):
    """A simulation could not continue (e.g. a flight left the tables)."""


class AeroModelError(InputError):
    """A plugged aerodynamic model returned something the plant cannot use.

    Attributes
    ----------
    problem : str
        What was wrong (wrong shape, NaN, inf, not numeric).
    index : tuple of int
        Batch index of the first bad row (in the caller's batch shape where known;
        ``(flight,)`` in :func:`~f16_model.simulate.simulate`); empty for shape errors.
    channel : str or None
        Name of the first bad output column (see :data:`AERO_OUTPUT_NAMES`).
    context : str
        Extra context, e.g. the flight and time of a simulation.
    """

    def __init__(self, problem, index=(), channel=None, context=""):
        self.problem = problem
        self.index = tuple(int(i) for i in index)
        self.channel = channel
        self.context = context
        where = f" at batch index {self.index}" if self.index else ""
        chan = f" in column {channel!r}" if channel else ""
        ctx = f" ({context})" if context else ""
        super().__init__(f"aero_model {problem}{chan}{where}{ctx}.")

    def with_context(self, context, index=None):
        """Return a copy of this error with more context (e.g. flight and time)."""
        return AeroModelError(self.problem, self.index if index is None else index,
                              self.channel, context)
