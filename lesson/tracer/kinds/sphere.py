"""The sphere kind: a mirror sphere, or a glass one of index (or material) `glass`."""

import numpy as np

from ... import _validate, sphere
from ..._exact import _dot, _hit, _mp, _mpf, _mpv, _sub, exact
from ..._vec import unit
from ...material import as_glass
from .base import Surface


class Sphere(Surface):
    """The sphere of radius `r` about `center`: a mirror, or glass of index `glass`
    (a number, a material's name such as "water", or a `lesson.Material`).

    A glass sphere sits in air (index 1): light refracts into it and out of it
    and is totally reflected inside where Snell's law has no solution. Glass
    spheres must not overlap or nest; the tracer does not track a stack of media.

    >>> Sphere([0, 0, 0], 1).intersect([0, 0, -5], [0, 0, 1]).point.tolist()
    [0.0, 0.0, -1.0]
    """

    kind = "sphere"
    case_args = ("center", "r")
    engine_id = 0  # its branch in the compiled tracer (lesson.tracer.engine.tracer)
    METHODS, default, textbook = sphere.METHODS, "robust", "textbook"
    fields, optional = ("center", "r"), ("glass", "reflectivity")
    vectors, nullable, materials = ("center",), ("glass",), ("glass",)
    stacked = ("center", "r")

    def __init__(self, center, r, glass=None, method="robust", reflectivity=1.0):
        self.center = _validate.one_vector(center, "center", dtype=np.float64)
        self.r = float(_validate.one_positive(r, "r"))
        self.glass = as_glass(glass)
        self.method = self._method(method)
        self.reflectivity = self._reflectivity(reflectivity)

    def intersect(self, p0, v0):
        return sphere.intersect_sphere(p0, v0, self.r, self.center, self.method)

    def bounds(self):
        return self.center - self.r, self.center + self.r

    def extent(self):
        return float(np.max(np.abs(self.center)) + self.r)

    def __repr__(self):
        glass = "" if self.glass is None else f", glass={self.glass!r}"
        if self.reflectivity != 1:
            glass += f", reflectivity={self.reflectivity}"
        return f"Sphere(center={self.center.tolist()}, r={self.r}{glass})"

    # === The tracer === #

    @staticmethod
    def roots(o, d, arrays, method):
        c, r = arrays
        return sphere.sphere_roots(o, d, c, r, method)

    @staticmethod
    def again(left, d, arrays, cols, method, o=None):
        # A sphere left inwards is met again only at its far root, taken from
        # p1 itself: the backed-up origin serves the other surfaces, and
        # starting the chord there would shift it by delta each bounce.
        c, r = arrays
        far = sphere.sphere_roots(left.p1, d, c[cols], r[cols], method)[1]
        return np.where(left.inward, far, np.inf)

    @staticmethod
    def surface(o, d, t, arrays, j, method):
        c, r = arrays
        point, rel = sphere.sphere_surface(o, d, t, c[j], r[j], method)
        return point, unit(rel)

    # === The numerics report: a case's inputs p0, v0, center, r === #

    @staticmethod
    def case_t(x, method):
        return sphere.first_root(
            *sphere.sphere_roots(x["p0"], x["v0"], x["center"], x["r"], method)
        )

    @staticmethod
    def case_surface(x, t, method):
        return sphere.sphere_surface(x["p0"], x["v0"], t, x["center"], x["r"], method)

    @staticmethod
    def case_kernel(x, method):
        t = sphere.first_root(*sphere.sphere_roots(x["p0"], x["v0"], x["center"], x["r"], method))
        return sphere.sphere_surface(
            x["p0"], x["v0"], np.where(np.isfinite(t), t, 0), x["center"], x["r"], method
        )

    @staticmethod
    def exact_case(p0, v0, center, r):
        """The first root t > 0 of |p0 + t v0 - center|^2 = r^2, decided exactly.

        The discriminant b^2 - 4 a c is an exact rational, so tangency
        (discriminant 0, a miss as in `lesson.sphere`) is decided without
        rounding; t itself is an mpmath number. Returns a dict like
        `Plane.exact_case`'s.

        >>> r = Sphere.exact_case([0.0, 0.0, -5.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 1.0)
        >>> r["hit"], float(r["t"])
        (True, 4.0)
        """
        mp = _mp()
        p0, v0, c, r = exact(p0), exact(v0), exact(center), exact(r)
        f = _sub(p0, c)
        a, b, c0 = _dot(v0, v0), 2 * _dot(v0, f), _dot(f, f) - r * r
        disc = b * b - 4 * a * c0
        if disc <= 0:
            return {"hit": False, "t": None, "disc": disc}
        root = mp.sqrt(_mpf(disc))
        if b < 0 and c0 > 0:  # outside, sphere ahead: the near root
            # (-b - root) / 2a, written as c0 / q so that 60 digits stay 60 digits.
            t = 2 * _mpf(c0) / (-_mpf(b) + root)
        elif c0 < 0 or (c0 == 0 and b < 0):  # inside (or on it): the far root
            t = (-_mpf(b) + root) / (2 * _mpf(a))
        else:
            return {"hit": False, "t": None, "disc": disc}
        point = [_mpf(x) + t * _mpf(y) for x, y in zip(p0, v0)]
        out = _hit(p0, v0, t, _sub(point, _mpv(c)), point=point)
        out["disc"] = disc
        return out

    def exact_step(self, p, v, again, inward):
        """(t, None) of the exact ray p + t v at this sphere (the normal comes from
        the hit point, `exact_normal`); `again`: the ray has just left it."""
        mp = _mp()
        c, r = exact(self.center), exact(self.r)
        p = [_mpf(x) for x in p]
        v = [_mpf(x) for x in v]
        f = _sub(p, _mpv(c))
        a, b, c0 = _dot(v, v), 2 * _dot(v, f), _dot(f, f) - _mpf(r) ** 2
        if again:
            # Leaving this sphere: outwards it is behind us; inwards, the far root.
            if not inward:
                return None, None
            l = [x - (_dot(f, v) / a) * y for x, y in zip(f, v)]
            disc = 4 * a * (_mpf(r) ** 2 - _dot(l, l))
            return ((-b + mp.sqrt(disc)) / (2 * a) if disc > 0 else None), None
        disc = b * b - 4 * a * c0
        if disc <= 0:
            return None, None
        root = mp.sqrt(disc)
        q = -(b + mp.sign(b) * root) / 2 if b != 0 else -root / 2
        t1, t2 = sorted([q / a, c0 / q]) if q != 0 else (-root / (2 * a), root / (2 * a))
        for t in (t1, t2):
            if t > 0:
                return t, None
        return None, None

    def exact_normal(self, point, normal):
        # Leaving a sphere: the outward normal from the exact point.
        return _sub(point, _mpv(exact(self.center)))

    # === Figures === #

    def draw(self, ax, color, label=None):
        glass = self.glass is not None
        return draw_sphere(
            ax, self.center, self.r, "tab:green" if glass else color, 0.15 if glass else 0.3
        )

    def outward_normals(self, points, faces):
        return unit(np.asarray(points, dtype=np.float64) - self.center)

    def contains(self, points):
        return np.linalg.norm(points - self.center, axis=1) < self.r


def draw_sphere(ax, center, r, color="0.6", alpha=0.2):
    """A wire-frame sphere; returns the corners of its bounding box."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
    c = np.asarray(center, float)
    x = c[0] + r * np.cos(u) * np.sin(v)
    y = c[1] + r * np.sin(u) * np.sin(v)
    z = c[2] + r * np.cos(v)
    ax.plot_wireframe(x, y, z, color=color, alpha=alpha, linewidth=0.6)
    return np.array([c - r, c + r])
