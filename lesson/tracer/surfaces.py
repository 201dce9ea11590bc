"""The surfaces a scene is built from: `Plane`, `Sphere` and `Triangle`.

Each one checks its own parameters when it is made and intersects a single ray
with `.intersect(p0, v0)`, returning a `Hit` or None exactly as the functions
`intersect_plane`, `intersect_sphere` and `intersect_triangle` do. Mirrors by
default; a sphere made with `glass=1.5` refracts instead (index 1.5 inside,
1 outside).
"""

import numpy as np

from .. import _validate, plane, sphere, triangle


class Plane:
    """The mirror plane through `point` with normal `normal` (any length, two-sided).

    >>> Plane([0, 0, 1], [0, 0, 2]).intersect([0, 0, 3], [0, 0, -1]).t
    2.0
    """

    kind = "plane"
    glass = None

    def __init__(self, point, normal, method="difference"):
        if method not in plane.METHODS:
            raise _validate.InputError(f"method must be one of {plane.METHODS}, got {method!r}")
        self.method = method
        self.point = _validate.one_vector(point, "point", dtype=np.float64)
        self.normal = _validate.one_direction(normal, "normal", dtype=np.float64)

    def intersect(self, p0, v0):
        p0, v0 = _validate.one_ray(p0, v0)
        return plane.plane_hit(p0, v0, self.point, self.normal, self.method)

    def extent(self):
        return float(np.max(np.abs(self.point)))

    def __repr__(self):
        return f"Plane(point={self.point.tolist()}, normal={self.normal.tolist()})"


class Sphere:
    """The sphere of radius `r` about `center`: a mirror, or glass of index `glass`.

    A glass sphere sits in air (index 1): light refracts into it and out of it
    and is totally reflected inside where Snell's law has no solution. Glass
    spheres must not overlap or nest; the tracer does not track a stack of media.

    >>> Sphere([0, 0, 0], 1).intersect([0, 0, -5], [0, 0, 1]).point.tolist()
    [0.0, 0.0, -1.0]
    """

    kind = "sphere"

    def __init__(self, center, r, glass=None, method="robust"):
        self.center = _validate.one_vector(center, "center", dtype=np.float64)
        r = _validate.one_positive(r, "r")
        glass = None if glass is None else _validate.one_positive(glass, "glass")
        self.r = float(r)
        self.glass = None if glass is None else float(glass)
        if method not in sphere.METHODS:
            raise _validate.InputError(f"method must be one of {sphere.METHODS}, got {method!r}")
        self.method = method

    def intersect(self, p0, v0):
        return sphere.intersect_sphere(p0, v0, self.r, self.center, self.method)

    def extent(self):
        return float(np.max(np.abs(self.center)) + self.r)

    def __repr__(self):
        glass = "" if self.glass is None else f", glass={self.glass}"
        return f"Sphere(center={self.center.tolist()}, r={self.r}{glass})"


class Triangle:
    """The mirror triangle q1 q2 q3 (two-sided).

    >>> Triangle([0, 0, 0], [1, 0, 0], [0, 1, 0]).intersect([0.25, 0.25, 1], [0, 0, -1]).t
    1.0
    """

    kind = "triangle"
    glass = None

    def __init__(self, q1, q2, q3, method="watertight"):
        self.q1, self.q2, self.q3 = (
            _validate.one_vector(q, name, dtype=np.float64)
            for q, name in ((q1, "q1"), (q2, "q2"), (q3, "q3")))
        self.normal = triangle.triangle_normal(self.q1, self.q2, self.q3)
        if method not in triangle.METHODS:
            raise _validate.InputError(
                f"method must be one of {triangle.METHODS}, got {method!r}")
        self.method = method

    def intersect(self, p0, v0):
        return triangle.intersect_triangle(p0, v0, self.q1, self.q2, self.q3, self.method)

    def extent(self):
        return float(np.max(np.abs([self.q1, self.q2, self.q3])))

    def __repr__(self):
        return f"Triangle({self.q1.tolist()}, {self.q2.tolist()}, {self.q3.tolist()})"

