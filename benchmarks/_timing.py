"""Tiny timing helper shared by the benchmark scripts."""

import time

__all__ = ["best_time_s"]


def best_time_s(fn, repeat=5, number=1):
    """Best wall time of ``number`` calls of ``fn`` over ``repeat`` rounds, per call (s)."""
    fn()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best
