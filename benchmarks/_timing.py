"""The benchmark scripts' timer (imported from the scripts' own folder)."""

import time


def best_of(repeats, fn):
    """The shortest of `repeats` timed calls fn(), in seconds: on a shared machine the
    other calls were slowed by something else."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)
