"""The compiled tracer's output made ragged, in one compiled pass.

`trace_rays` writes ray i's events to rows src[i], src[i] + 1, ... of flat
arrays (R, ...), a ray's rows after the last's within each block of rays, but
with gaps between blocks; a padded (N, W, ...) array is the case src[i] = i * W.
`gather` copies the first kept[i] rows of each ray, ray after ray, into flat
arrays (E, ...), E = kept.sum(), the points and directions in the rays' dtype
(float32 values held as float64 are copied exactly). For padded arrays it is
what numpy's boolean indexing (or `np.compress`) with the mask j < kept[i]
gives, without the mask, several times faster, and over numba's threads;
without numba it is numpy's indexing.

>>> points = np.arange(12.0).reshape(2, 2, 3)
>>> ids = np.array([[10, 11], [20, 21]])
>>> flat = gather(points, points, ids, ids.astype(np.int8), ids, np.array([1, 2]), np.float64)
>>> flat[0].tolist(), flat[2].tolist()
([[0.0, 1.0, 2.0], [6.0, 7.0, 8.0], [9.0, 10.0, 11.0]], [10, 20, 21])

The same arrays flat, the rays' events packed as `trace_rays` packs them (ray 1's
from row 1):

>>> p, i = points.reshape(4, 3), ids.reshape(4)
>>> flat = gather(p, p, i, i.astype(np.int8), i, np.array([1, 2]), np.float64, src=np.array([0, 1]))
>>> flat[0].tolist(), flat[2].tolist()
([[0.0, 1.0, 2.0], [3.0, 4.0, 5.0], [6.0, 7.0, 8.0]], [10, 11, 20])
"""

import numpy as np

from .tracer import _parallel, copy_rows, copy_run, prange
from .triangle import COMPILED

# Rays per task of the parallel loop in `_gather`; rows from which it copies a run in
# vector loops.
SEGMENT, RUN = 1024, 32


@_parallel
def _gather(points, dirs, hits, events, faces, kept, src, start, flat_points, flat_dirs,
            flat_hits, flat_events, flat_faces):  # fmt: skip
    """Rows src[i] to src[i] + kept[i] - 1 of each ray i of the (R, ...) arrays to
    the flat ones from row start[i]: segments of rays in parallel, each to its own
    rows. Rays whose rows follow on in both are copied as one run (`tracer.copy_run`,
    vector loops): a block's rays as `trace_rays` packs them, but for those traced
    again; a few rows are copied row by row (`tracer.copy_rows`)."""
    n = len(kept)
    p_out, v_out, p_in, v_in = (flat_points.reshape(-1), flat_dirs.reshape(-1), points.reshape(-1),
                                dirs.reshape(-1))  # fmt: skip
    for b in prange((n + SEGMENT - 1) // SEGMENT):
        i, end = b * SEGMENT, min(n, (b + 1) * SEGMENT)
        while i < end:
            r, at, rows = src[i], start[i], kept[i]
            i += 1
            while i < end and src[i] == r + rows and start[i] == at + rows:
                rows += kept[i]
                i += 1
            if rows < RUN:
                copy_rows(flat_points, flat_dirs, flat_hits, flat_events, flat_faces, at,
                          points, dirs, hits, events, faces, r, rows)  # fmt: skip
            else:
                copy_run(p_out, v_out, flat_hits, flat_events, flat_faces, at, p_in, v_in, hits,
                         events, faces, r, rows)  # fmt: skip


def gather(points, dirs, hits, events, faces, kept, dtype, out=None, start=None, src=None):
    """[points, directions (E, 3) in `dtype`, hits, events, faces (E,)]: the first
    kept[i] rows of each ray i of the padded (N, W, ...) arrays, or with `src`
    (N,) of the flat (R, ...) ones from row src[i] (see the module), written to
    `out` (five such arrays) if given, else to new ones; with `start` (N,), ray
    i's to rows start[i] onwards of `out` (two passes' rays merged)."""
    # The compiled loop does not check bounds: a wrong count or row would read past them.
    if src is None:  # padded: ray i's rows from i * width
        n, width = hits.shape
        if kept.shape != (n,) or (n and not 0 <= kept.min() <= kept.max() <= width):
            raise ValueError(f"kept must be ({n},) counts from 0 to {width}, got {kept!r}")
        points, dirs, hits, events, faces = (
            x.reshape(n * width, *x.shape[2:]) for x in (points, dirs, hits, events, faces)
        )
        src = np.arange(n, dtype=np.int64) * width
    else:
        n, src = len(src), np.ascontiguousarray(src, dtype=np.int64)
        if kept.shape != (n,) or (n and kept.min() < 0):
            raise ValueError(f"kept must be ({n},) counts of 0 or more, got {kept!r}")
        if src.ndim != 1 or (n and not (src.min() >= 0 and (src + kept).max() <= len(hits))):
            raise ValueError(f"src must be ({n},) rows within the {len(hits)} given, got {src!r}")
    kept = np.ascontiguousarray(kept, dtype=np.int64)
    total = int(kept.sum())
    if start is None:  # one pass: the rays' rows one after another
        if out is None:
            out = [np.empty((total, 3), dtype), np.empty((total, 3), dtype),
                   np.empty(total, hits.dtype), np.empty(total, events.dtype),
                   np.empty(total, faces.dtype)]  # fmt: skip
        if [len(f) for f in out] != [total] * 5 or out[0].dtype != dtype:
            raise ValueError(f"out must be five arrays of {total} rows, got {out!r}")
        start = np.cumsum(kept) - kept
    else:
        start = np.ascontiguousarray(start, dtype=np.int64)
        rows = min(len(f) for f in out)
        if start.shape != (n,) or (n and not (start.min() >= 0 and (start + kept).max() <= rows)):
            raise ValueError(f"start must be ({n},) rows within out's {rows}, got {start!r}")
    if COMPILED:
        _gather(points, dirs, hits, events, faces, kept, src, start, *out)
    else:  # as plain Python the loop would be slow: numpy's indexing
        before = np.cumsum(kept) - kept  # each ray's rows, numbered from 0 over all rays
        step = np.arange(total) - np.repeat(before, kept)
        take, at = np.repeat(src, kept) + step, np.repeat(start, kept) + step
        for f, x in zip(out, (points, dirs, hits, events, faces)):
            f[at] = x[take]
    return out
