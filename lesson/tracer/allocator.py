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
to 434 ns a ray.

A call's memory larger than that was still handed back whenever it was freed on
top of the heap. Exercise 4's 1e6 first hits hold 75 MB (the rays' copies and
the answer), and with other calls between (exercise 6's), each of them faulted
in 6100 pages anew: 14 ms of a 130 ms call on one thread, and with two threads
faulting at once the call took longer than on one. `keep_freed(nbytes)`, told
what each answer holds, keeps twice the most so far (glibc's own rule for its
mapped arrays, without their 32 MiB ceiling), up to an eighth of the memory and
1 GiB at most: what the process holds freed is what its next call would take
again.

glibc only (found with ctypes): set at the first `trace_many`, `trace_chunks` or `first_hits`
and raised as answers grow; LESSON_MALLOC=0 leaves the allocator alone.

>>> keep_freed() in (True, False)
True
"""

import functools
import os

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc's <malloc.h>
MMAP_MAX = 32 << 20  # glibc's DEFAULT_MMAP_THRESHOLD_MAX on 64-bit systems
TRIM_MAX = 1 << 30
_done = None
_trim = 0  # the trim threshold set (0: none)


def keep_freed(nbytes=0):
    """Set glibc's thresholds (see the module), the trim threshold to keep at
    least 2 * nbytes freed; True if they are set, False where there is no glibc
    or LESSON_MALLOC=0. The first call decides for the process."""
    global _done, _trim
    if _done is None:
        _done = os.environ.get("LESSON_MALLOC", "") != "0" and _mallopt()
    if _done and 2 * nbytes > _trim and _trim < _cap():
        trim = min(2 * nbytes, _cap())
        if _mallopt_one(M_TRIM_THRESHOLD, trim):
            _trim = trim
    return _done


@functools.cache
def _cap():
    try:
        memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        memory = 8 * TRIM_MAX
    return min(TRIM_MAX, memory // 8)


def _mallopt_one(param, value):
    try:
        import ctypes

        return bool(ctypes.CDLL(None).mallopt(param, value))
    except (ImportError, OSError, AttributeError):  # not glibc (macOS, musl, Windows)
        return False


def _mallopt():
    global _trim
    # The trim threshold first: setting the mmap one ends glibc's own adjustments.
    if _mallopt_one(M_TRIM_THRESHOLD, 2 * MMAP_MAX) and _mallopt_one(M_MMAP_THRESHOLD, MMAP_MAX):
        _trim = 2 * MMAP_MAX
        return True
    return False
