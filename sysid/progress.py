"""Progress of long runs: stage lines, and bars for models, epochs and simulation steps.

On a terminal the bars are :mod:`tqdm` bars. When the stream is not a terminal (a log
file, a pipe, CI), every update is a plain, complete line written at most every
``plain_every`` of the total (and at the end), so log files never hold ``\\r``-joined
lines. Everything goes to ``sys.stderr`` unless another stream is given, and nothing is
written when ``enabled`` is false.
"""

import sys
import time
from contextlib import contextmanager

__all__ = ["Progress", "StageTimer", "say", "is_terminal"]


def is_terminal(stream):
    """True when ``stream`` is an interactive terminal."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def say(msg, enabled=True, stream=None):
    """Write one stage line (``msg``) and flush."""
    if enabled:
        stream = sys.stderr if stream is None else stream
        print(msg, file=stream, flush=True)


class StageTimer:
    """Wall times of a run's stages, in seconds, summed per stage name.

    Every orchestrator (``sysid.compare``, the weight-and-balance report) times its
    stages with one of these::

        timer = StageTimer()
        with timer.stage("campaign"):
            ...
        timer.times            # {"campaign": 12.3}

    A stage entered again (one per seed, say) adds to its total. ``times`` keeps the
    order in which the stages were first entered.
    """

    def __init__(self):
        self.times = {}

    @contextmanager
    def stage(self, name, msg=None, enabled=True, stream=None):
        """Time the block as stage ``name``; ``msg`` is said first (:func:`say`).

        The time is recorded even when the block raises.
        """
        if msg is not None:
            say(msg, enabled, stream)
        t0 = time.perf_counter()
        try:
            yield self
        finally:
            self.add(name, time.perf_counter() - t0)

    def add(self, name, seconds):
        """Add ``seconds`` to stage ``name``."""
        self.times[name] = self.times.get(name, 0.0) + float(seconds)

    def update(self, times):
        """Add every ``{name: seconds}`` of another timer's ``times``."""
        for name, seconds in times.items():
            self.add(name, seconds)


class Progress:
    """A progress bar over ``total`` steps, or plain lines where there is no terminal.

    Parameters
    ----------
    total : int
        Number of steps.
    desc : str
        What is counted, e.g. ``"training CD long_fs2"``.
    unit : str
        Unit of a step (``"epoch"``, ``"step"``, ``"model"``).
    enabled : bool
        False: silent.
    stream : file-like, optional
        Default ``sys.stderr``.
    plain_every : float
        Without a terminal, a line every this fraction of ``total`` (default 0.25).
    leave : bool
        Keep the finished bar on the terminal.

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, total, desc, unit="step", enabled=True, stream=None,
                 plain_every=0.25, leave=True):
        self.total, self.desc, self.unit = int(total), desc, unit
        self.enabled = bool(enabled)
        self.stream = sys.stderr if stream is None else stream
        self.n, self.postfix = 0, ""
        self._bar = None
        self._t0 = time.perf_counter()
        self._step = max(1, int(round(plain_every * max(self.total, 1))))
        self._next = self._step
        self._closed = False
        if self.enabled and is_terminal(self.stream):
            from tqdm.auto import tqdm
            self._bar = tqdm(total=self.total, desc=desc, unit=unit, file=self.stream,
                             leave=leave, dynamic_ncols=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def set_postfix(self, text):
        """A short status after the counter (e.g. ``"loss 3.1e-05"``)."""
        self.postfix = str(text)
        if self._bar is not None:
            self._bar.set_postfix_str(self.postfix, refresh=False)

    def update(self, n=1):
        """Advance by ``n`` steps."""
        self.n += int(n)
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(n)
        elif self.n >= self._next and self.n < self.total:
            self._line()
            while self._next <= self.n:
                self._next += self._step

    def _line(self, done=False):
        el = time.perf_counter() - self._t0
        tail = f" ({self.postfix})" if self.postfix else ""
        word = "done: " if done else ""
        print(f"{self.desc}: {word}{self.n}/{self.total} {self.unit}s, {el:.1f} s{tail}",
              file=self.stream, flush=True)

    def close(self):
        """Finish: close the bar, or write the final plain line."""
        if self._closed:
            return
        self._closed = True
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.close()
        else:
            self._line(done=True)
