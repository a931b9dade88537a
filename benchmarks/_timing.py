"""The one timing helper the benchmark scripts share (they run as plain scripts, so this
folder is on sys.path)."""

import statistics
import time


def median_time(fn, repeats: int) -> tuple[float, object]:
    """Run ``fn()`` ``repeats`` times; return the median wall time (s) and the last result."""
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out
