"""Timing helper shared by the benchmarks (the machine's details: `puma_fuzzy_ctc.machine`)."""

import statistics
import time

__all__ = ['median_time']


def median_time(func, repeat=7, number=1, warmup=1):
    """Median wall time of ``func()`` per call over ``repeat`` rounds of ``number`` calls."""
    for _ in range(warmup):
        func()
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            func()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples), samples
