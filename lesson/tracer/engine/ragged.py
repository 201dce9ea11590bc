"""The compiled tracer's padded output made ragged, in one compiled pass.

`trace_rays` writes ray i's events to rows (i, 0), (i, 1), ... of padded arrays
(N, W, ...); `gather` copies the first kept[i] rows of each ray, ray after
ray, into flat arrays (E, ...), E = kept.sum(), the points and directions in
the rays' dtype (float32 values held as float64 are copied exactly). It is
what numpy's boolean indexing (or `np.compress`) of the padded arrays with the
mask j < kept[i] gives, without the mask, several times faster, and over
numba's threads; without numba it is that np.compress.

>>> points = np.arange(12.0).reshape(2, 2, 3)
>>> ids = np.array([[10, 11], [20, 21]])
>>> flat = gather(points, points, ids, ids.astype(np.int8), ids, np.array([1, 2]), np.float64)
>>> flat[0].tolist(), flat[2].tolist()
([[0.0, 1.0, 2.0], [6.0, 7.0, 8.0], [9.0, 10.0, 11.0]], [10, 20, 21])
"""

import numpy as np

from .tracer import _parallel, prange
from .triangle import COMPILED


@_parallel
def _gather(points, dirs, hits, events, faces, kept, start, flat_points, flat_dirs, flat_hits,
            flat_events, flat_faces):  # fmt: skip
    """Rows j < kept[i] of each ray i of the padded arrays to the flat ones from row
    start[i]: the rays in parallel, each to its own rows."""
    for i in prange(len(kept)):
        at = start[i]
        for j in range(kept[i]):
            for c in range(3):
                flat_points[at, c] = points[i, j, c]
                flat_dirs[at, c] = dirs[i, j, c]
            flat_hits[at], flat_events[at], flat_faces[at] = hits[i, j], events[i, j], faces[i, j]
            at += 1


def gather(points, dirs, hits, events, faces, kept, dtype, out=None, start=None):
    """[points, directions (E, 3) in `dtype`, hits, events, faces (E,)]: the first
    kept[i] rows of each ray i of the padded (N, W, ...) arrays (see the module),
    written to `out` (five such arrays) if given, else to new ones; with `start`
    (N,), ray i's to rows start[i] onwards of `out` (two passes' rays merged)."""
    n, width = hits.shape
    if kept.shape != (n,) or (n and not 0 <= kept.min() <= kept.max() <= width):
        # The compiled loop does not check bounds: a wrong count would read past them.
        raise ValueError(f"kept must be ({n},) counts from 0 to {width}, got {kept!r}")
    if start is None and not COMPILED:  # as plain Python the loop would be slow: numpy's way
        mask = (np.arange(width) < kept[:, None]).reshape(-1)
        flat = [points.reshape(-1, 3), dirs.reshape(-1, 3), hits.reshape(-1),
                events.reshape(-1), faces.reshape(-1)]  # fmt: skip
        flat = [x.compress(mask, axis=0) for x in flat]
        flat = [flat[0].astype(dtype, copy=False), flat[1].astype(dtype, copy=False), *flat[2:]]
        if out is None:
            return flat
        for f, x in zip(out, flat):
            f[...] = x
        return out
    kept = np.ascontiguousarray(kept, dtype=np.int64)
    if start is None:  # one pass: the rays' rows one after another
        total = int(kept.sum())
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
        if not COMPILED:
            at = np.repeat(start - (np.cumsum(kept) - kept), kept) + np.arange(int(kept.sum()))
            for f, x in zip(out, gather(points, dirs, hits, events, faces, kept, dtype)):
                f[at] = x
            return out
    _gather(points, dirs, hits, events, faces, kept, start, *out)
    return out
