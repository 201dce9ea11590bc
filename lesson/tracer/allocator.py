"""glibc's allocator told to keep freed memory for reuse, as it learns to by itself.

Memory a process has not touched before costs a page fault when it is first
written: 2.3 us a 4 KiB page on the course's machine, 35 ns for each event row of
a `Paths`. glibc gives freed memory back to the system once more than
M_TRIM_THRESHOLD is free at the top of its heap, and serves arrays above
M_MMAP_THRESHOLD with fresh mappings. Both start low (128 KiB) and rise only as
the process frees large arrays, up to 32 MiB and twice that. So each call of
`Scene.trace_many` got fresh pages for its answer. `keep_freed()` sets both to those
ceilings at once: a call's answer then reuses the pages of the last one freed.
Exercise 6, 1e5 rays, compiled: 2700-3800 page faults a call went to 1, and 573
to 434 ns a ray. The process keeps at most 64 MiB it has freed.

glibc only (found with ctypes), once per process, at the first `trace_many` or
`trace_chunks`; LESSON_MALLOC=0 leaves the allocator alone.

>>> keep_freed() in (True, False)
True
"""

import os

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc's <malloc.h>
MMAP_MAX = 32 << 20  # glibc's DEFAULT_MMAP_THRESHOLD_MAX on 64-bit systems
_done = None


def keep_freed():
    """Set glibc's thresholds (see the module); True if they are set, False where
    there is no glibc or LESSON_MALLOC=0. The first call decides for the process."""
    global _done
    if _done is None:
        _done = os.environ.get("LESSON_MALLOC", "") != "0" and _mallopt()
    return _done


def _mallopt():
    try:
        import ctypes

        mallopt = ctypes.CDLL(None).mallopt
    except (ImportError, OSError, AttributeError):  # not glibc (macOS, musl, Windows)
        return False
    # The trim threshold first: setting the mmap one ends glibc's own adjustments.
    return bool(mallopt(M_TRIM_THRESHOLD, 2 * MMAP_MAX)) and bool(
        mallopt(M_MMAP_THRESHOLD, MMAP_MAX)
    )
