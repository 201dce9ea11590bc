"""`Left`: where each ray last met a surface, which its next search must not meet again.

The tracer backs each new origin off the surface just hit (the "exclude"
spawn, see `lesson.tracer.scene`), so the search from there may find that
surface again at t ~ 0 by rounding. A kind's `again` decides which of its
objects a ray meets again, and where, from what the ray left behind: the
object (and the face of a mesh), whether it went into it, the point p1 of
that event, the size of the origin p1 was reached from (p1's rounding grows
with it), the outward normal n1 at p1, and the delta of the mesh rule there:
how far from p1 a face's plane may pass and still count as through p1
(`after`). One record carries them from event to event, so that each
function on the way takes one argument.

>>> o = np.zeros((2, 3))
>>> start = Left.start(o)  # the rays' first segment: nothing left yet
>>> start.last.tolist(), start.inward.tolist()
([-1, -1], [False, False])
>>> start.rows([1]).p1.shape
(1, 3)
"""

from typing import NamedTuple

import numpy as np

from ..._vec import dot, max_abs
from .mesh import graze


class Left(NamedTuple):
    """Per ray: the object left (-1: none) and its face (a mesh's, numbered as given;
    -1: none), whether the ray went into it, the point p1 of that event, the largest
    |coordinate| o1 of the origin p1 was reached from, the unit outward normal n1 at
    p1 (None: not known) and the mesh rule's delta at p1 (None: no rule)."""

    last: np.ndarray
    face: np.ndarray
    inward: np.ndarray
    p1: np.ndarray
    o1: np.ndarray | None = None
    n1: np.ndarray | None = None
    delta: np.ndarray | None = None

    @classmethod
    def start(cls, o):
        """Rays o (N, 3) that have left nothing: their first segment, from p1 = o."""
        n = len(o)
        return cls(np.full(n, -1), np.full(n, -1), np.zeros(n, dtype=bool), o,
                   np.zeros(n, dtype=o.dtype), np.zeros_like(o))  # fmt: skip

    @classmethod
    def after(cls, obj, face, o, d, point, n_out, v1, back=None, backing=None):
        """The rays that went from o along d to `point` on objects `obj` (faces `face`,
        outward normal n_out there) and leave along v1; under the "exclude" spawn, `back`
        is how far the spawn had backed o up (0 for a ray's own origin) and `backing`
        how far it backs the next origin up from `point` (`Scene._backing`).

        The mesh rule's delta then bounds how far p1 lies from the true point where
        the ray met the surface, for the faces through that point to be found: p1 is
        o + t d rounded, o the origin backed up from the last event by `back` along
        the ray before it, so p1 may stray by back (1 + 1 / |cos|) from the point
        the ray would have met from the unmoved origin, and by its own rounding,
        which `backing` exceeds, over |cos| (|d . n_out|, at least `kinds.mesh.GRAZE`:
        a hit point strays along its face by eps |o| / |cos|). In float64, rounded
        once to the rays' dtype, as the compiled tracer does."""
        delta = None
        if backing is not None:
            sum_ = 2 * back.astype(np.float64) + backing.astype(np.float64)
            delta = (sum_ / graze(d, n_out).astype(np.float64)).astype(o.dtype)
        return cls(obj, face, dot(v1, n_out) < 0, point, max_abs(o), n_out, delta)

    def rows(self, rows):
        """The same for the rays `rows` (an index or a mask) alone."""
        return Left(*(None if x is None else x[rows] for x in self))
