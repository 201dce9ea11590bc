"""What a ray meets: the `Hit` record that every intersection returns."""

from dataclasses import dataclass

import numpy as np

from .numbers import fmt


@dataclass(frozen=True, slots=True)
class Hit:
    """Where a ray p0 + t v0 (v0 of unit length) meets a surface.

    t           distance along the unit direction, t > 0
    point       p1 = p0 + t v0
    normal      unit surface normal on the side the ray comes from (normal . v0 < 0)
    direction   the mirror-reflected unit direction v1 = v0 - 2 (v0 . n) n
    barycentric for a triangle, the exercise's (t2, t3) with
                p1 = q1 + t2 (q2 - q1) + t3 (q3 - q1); None otherwise
    face        for a mesh, the index of the face hit; None otherwise
    """

    t: float
    point: np.ndarray
    normal: np.ndarray
    direction: np.ndarray
    barycentric: tuple[float, float] | None = None
    face: int | None = None

    def __repr__(self):
        bary = "" if self.barycentric is None else f", barycentric={fmt(self.barycentric)}"
        face = "" if self.face is None else f", face={self.face}"
        return (
            f"Hit(t={fmt(self.t)}, point={fmt(self.point)}, normal={fmt(self.normal)}, "
            f"direction={fmt(self.direction)}{bary}{face})"
        )


def make_hit(p0, v0, t, n, barycentric=None, point=None, face=None):
    """Build the Hit of one ray from its t and a unit normal of either orientation.

    The Hit's arrays are its own (a surface's normal is copied), and a hit
    point beyond the float range (t finite, p0 + t v0 not) raises `RangeError`.
    """
    from ._validate import RangeError
    from .reflection import reflect_unit

    if point is None:
        with np.errstate(over="ignore", invalid="ignore"):
            point = p0 + t * v0
    if not np.all(np.isfinite(point)):
        raise RangeError(f"the hit point lies beyond the float range: t = {float(t)!r}")
    # Face the normal towards the incoming ray, as the exercise's inside case asks.
    n = -n if n @ v0 > 0 else np.array(n)
    return Hit(float(t), np.array(point), n, reflect_unit(v0, n), barycentric, face)
