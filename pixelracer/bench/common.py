"""Helpers shared by the benchmarks: pinning to one core and timing a callable."""
from __future__ import annotations

import os
import time
from contextlib import contextmanager
from typing import Callable


@contextmanager
def one_core():
    """Run the body on a single CPU core (Linux affinity; numba threads 1); yields the core or None.

    The previous affinity and thread count are restored afterwards.
    """
    import numba
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    if not hasattr(os, "sched_setaffinity"):
        try:
            yield None
        finally:
            numba.set_num_threads(threads)
        return
    before = os.sched_getaffinity(0)
    core = sorted(before)[0]
    os.sched_setaffinity(0, {core})
    try:
        yield core
    finally:
        os.sched_setaffinity(0, before)
        numba.set_num_threads(threads)


def rate(fn: Callable[[], None], units_per_call: float, min_seconds: float, warmup: int = 3) -> float:
    """Units per second of fn over at least min_seconds (after warm-up calls), best of 3 runs."""
    for _ in range(warmup):
        fn()
    best = 0.0
    for _ in range(3):
        calls = 0
        t0 = time.perf_counter()
        while True:
            fn()
            calls += 1
            dt = time.perf_counter() - t0
            if dt >= min_seconds / 3:
                break
        best = max(best, calls * units_per_call / dt)
    return best
