"""Exercises 4 and 6: a ray bouncing around a scene of mirrors and glass.

A `Scene` stacks its objects by kind (and method) into arrays, so that one
numpy expression intersects every ray with every plane, another every sphere,
another every triangle: a scene runs only the kernels of the kinds it holds,
and refraction only if it holds glass. `trace` follows one ray, `trace_many`
an array of rays through the same code, so both give the same answers.

Leaving a surface without hitting it again
------------------------------------------
The hit point p1 is rounded, so it lies a little in front of or behind the
surface. A new ray from it may then "hit" the surface it just left at t ~ 1e-16
(self-intersection, "shadow acne"). Three ways to prevent that, chosen with
`spawn=`:

"exclude" (default) uses geometry, not a tolerance. A ray leaving a flat
    surface can never meet that surface again, nor can a ray leaving a sphere
    outwards (a sphere is convex); both are skipped for the next segment. A ray
    leaving a sphere inwards (a mirror's inner wall, or light refracted into
    glass) meets it again only at its far root t2, which is accepted (taken
    from p1 itself) and the near root ignored. No epsilon, so nothing depends
    on the scale of the coordinates: it works at 1e6 and at 1e12. Other
    surfaces through the same point (a neighbour sharing an edge, the other
    mirror of a corner) are seen from the new origin p1 - delta v0, backed up
    along the incoming ray by a few units in the last place of the scene's
    coordinates, so that it lies on the side of them the light came from.
    Where it fails: two different surfaces closer together than delta
    (~4e-15 of the scene's size), and non-convex curved surfaces (none here).
"offset" moves the new origin off the surface along the normal, by a bound on
    the rounding error of p1 (pbrt-v4's OffsetRayOrigin), and tests every
    surface. Each coordinate of p1 = o + t v0 is off by at most
    gamma(OFFSET_ULPS) (|p1| + |o| + size of the scene), gamma(k) = k u / (1 - k u)
    and u the unit roundoff; the new origin is p1 + (|n| . error) n on the side
    v1 leaves into, each coordinate then rounded one float further away so that
    the rounding of the sum cannot undo the offset. Where it fails: at a
    concave seam (a corner reflector hit next to its edges), where p1 lies
    within rounding of the neighbouring mirror and may be behind it; a kernel
    whose error exceeds the bound (the textbook sphere far away).
"t_min" accepts only t > t_min (1e-9 by default) for every surface, as Ray
    Tracing in One Weekend does with its 0.001: simple, but the rounding of p1
    grows with the coordinates, so a fixed t_min fails far from the origin.
"""

from dataclasses import dataclass

import numpy as np

from .. import _validate, plane, refraction, sphere, triangle
from .._vec import dot, unit
from ..numbers import fmt
from ..reflection import reflect_unit

EVENTS = ("reflect", "refract", "tir")
SPAWN = ("exclude", "offset", "t_min")
# delta = SPAWN_ULPS * eps * (size of the scene): more rounding units of the
# largest coordinate than the error of any p1 or plane distance. Measured
# (lesson.numerics.report, corner cube aimed at its seams): 2 loses rays, 4 and up
# return every one. A bounce from one surface to another moves the path
# sideways by up to delta, so a larger value costs accuracy over long paths;
# 16 keeps a factor 8 margin.
SPAWN_ULPS = 16
# "offset": the error bound of a hit point is gamma(OFFSET_ULPS) times the
# magnitudes involved (see the module docstring).
OFFSET_ULPS = 16


@dataclass(frozen=True)
class Path:
    """One ray's events: `points` (k, 3) where it hit (p0 not included),
    `directions` (k, 3) the unit directions leaving each event, `hits` (k,) the
    index in `scene.objects` of the object hit, `events` (k,) "reflect",
    "refract" or "tir" (total internal reflection)."""

    p0: np.ndarray
    v0: np.ndarray
    points: np.ndarray
    directions: np.ndarray
    hits: np.ndarray
    events: tuple

    def __len__(self):
        return len(self.hits)

    def table(self, digits=4):
        """The events as a text table, numbers to `digits` decimals."""
        # Objects are counted from 1 here, as the exercises count triangles.
        rows = [f"{'#':>3}  {'object':>6}  {'event':<8} {'point p1':<30} direction v1"]
        for k, (p, v, j, e) in enumerate(zip(self.points, self.directions, self.hits,
                                             self.events)):
            rows.append(f"{k + 1:>3}  {j + 1:>6}  {e:<8} {fmt(p, digits):<30} {fmt(v, digits)}")
        return "\n".join(rows)


@dataclass(frozen=True)
class Paths:
    """N rays' events, padded: `points`, `directions` (N, B, 3) with NaN after a
    ray's last event, `hits` and `events` (N, B) with -1 there (events as
    indices into EVENTS), `count` (N,) the number of events of each ray."""

    points: np.ndarray
    directions: np.ndarray
    hits: np.ndarray
    events: np.ndarray
    count: np.ndarray
    origins: np.ndarray
    v0: np.ndarray

    def __len__(self):
        return len(self.count)

    def path(self, i):
        """Ray i as a `Path`."""
        k = int(self.count[i])
        return Path(self.origins[i], self.v0[i], self.points[i, :k], self.directions[i, :k],
                    self.hits[i, :k], tuple(EVENTS[e] for e in self.events[i, :k]))


class Scene:
    """Mirrors and glass spheres that rays bounce around.

    `methods` picks the intersection method per kind, e.g.
    {"sphere": "textbook", "triangle": "moller-trumbore"} (default: each
    object's own); `spawn` picks how a ray leaves a surface (see the module).

    >>> from lesson import Sphere
    >>> scene = Scene([Sphere([0, 0, 0], 1), Sphere([3, 0, 0], 1)])
    >>> path = scene.trace([1.5, 0.5, 0], [1, 0, 0])
    >>> path.hits.tolist(), path.events
    ([1], ('reflect',))
    """

    def __init__(self, objects, methods=None, spawn="exclude", t_min=1e-9):
        self.objects = list(objects)
        for k, obj in enumerate(self.objects):
            if getattr(obj, "kind", None) not in _GROUPS:
                raise _validate.InputError(
                    f"objects[{k}] must be a Plane, Sphere or Triangle, got {obj!r}")
        methods = dict(methods or {})
        for kind, method in methods.items():
            allowed = _GROUPS.get(kind, (None, ()))[1]
            if method not in allowed:
                raise _validate.InputError(
                    f"methods[{kind!r}] must be one of {allowed}, got {method!r}")
        if spawn not in SPAWN:
            raise _validate.InputError(f"spawn must be one of {SPAWN}, got {spawn!r}")
        self.spawn, self.t_min = spawn, _validate.non_negative(t_min, "t_min")
        keys = {}
        for k, obj in enumerate(self.objects):
            key = (obj.kind, methods.get(obj.kind, obj.method))
            keys.setdefault(key, []).append(k)
        self._groups = [_GROUPS[kind][0](self.objects, index, method)
                        for (kind, method), index in keys.items()]
        # Per object: its index within its group; the extra last entry answers
        # for "no object" (-1).
        self._local = np.full(len(self.objects) + 1, -1)
        for g in self._groups:
            self._local[g.index] = np.arange(len(g.index))
        glass = [np.nan if obj.glass is None else obj.glass for obj in self.objects]
        self._glass = np.array(glass + [np.nan]) if any(np.isfinite(glass)) else None
        self.extent = max([obj.extent() for obj in self.objects], default=0.0)

    def trace(self, p0, v0, max_bounces=100):
        """Follow one ray from p0 along v0 for up to `max_bounces` events."""
        p0 = _validate.vectors(p0, "p0")
        v0 = _validate.directions(v0, "v0", dtype=p0.dtype)
        if p0.shape != (3,) or v0.shape != (3,):
            raise _validate.InputError(
                f"p0 and v0 must each have shape (3,), got {p0.shape} and {v0.shape}; "
                "use trace_many for arrays of rays")
        records = self._run(p0[None], v0[None], _bounces(max_bounces))
        return Path(p0, v0,
                    np.array([r[1][0] for r in records], dtype=p0.dtype).reshape(-1, 3),
                    np.array([r[2][0] for r in records], dtype=p0.dtype).reshape(-1, 3),
                    np.array([r[3][0] for r in records], dtype=int),
                    tuple(EVENTS[r[4][0]] for r in records))

    def trace_many(self, origins, directions, max_bounces=100):
        """Follow N rays at once; origins and directions (N, 3), or one of them (3,)."""
        o = _validate.vectors(origins, "origins")
        d = _validate.directions(directions, "directions", dtype=o.dtype)
        if o.ndim > 2 or d.ndim > 2:
            raise _validate.InputError(
                f"origins and directions must have shape (N, 3), got {o.shape} and {d.shape}")
        if o.ndim == 2 and d.ndim == 2 and o.shape != d.shape:
            raise _validate.InputError(
                f"origins and directions must have the same shape, got {o.shape} and {d.shape}")
        o, d = (np.array(x) for x in np.broadcast_arrays(np.atleast_2d(o), np.atleast_2d(d)))
        records = self._run(o, d, _bounces(max_bounces))
        n, b = len(o), len(records)
        points = np.full((n, b, 3), np.nan, dtype=o.dtype)
        dirs = np.full((n, b, 3), np.nan, dtype=o.dtype)
        hits = np.full((n, b), -1)
        events = np.full((n, b), -1, dtype=np.int8)
        count = np.zeros(n, dtype=int)
        for k, (idx, p, v, obj, ev) in enumerate(records):
            points[idx, k], dirs[idx, k], hits[idx, k], events[idx, k] = p, v, obj, ev
            count[idx] += 1
        return Paths(points, dirs, hits, events, count, o, d)

    # === The tracer: every ray in lockstep, the finished ones dropped === #

    def _run(self, o, d, max_bounces):
        idx = np.arange(len(o))
        last = np.full(len(o), -1)  # the object each ray just left
        inward = np.zeros(len(o), dtype=bool)  # ... and whether into a sphere
        p1 = o  # where each ray's last event was
        records = []
        for _ in range(max_bounces):
            if not len(idx):
                break
            # Nearest hit over every group.
            t = np.full(len(idx), np.inf, dtype=o.dtype)
            obj = np.full(len(idx), -1)
            for g in self._groups:
                tg, jg = g.nearest(o, d, self._local[last] if self.spawn == "exclude" else None,
                                   last, inward, self.t_min if self.spawn == "t_min" else 0, p1)
                closer = tg < t
                t[closer], obj[closer] = tg[closer], g.index[jg[closer]]
            alive = obj >= 0
            if not alive.all():
                idx, o, d, t, obj = idx[alive], o[alive], d[alive], t[alive], obj[alive]
                last, p1 = last[alive], p1[alive]
                if not len(idx):
                    break
            if self.spawn == "exclude":
                # A sphere met again (at its far root) was measured from p1.
                again = obj == last
                if again.any():
                    o = np.where(again[:, None], p1, o)
            # Hit point and outward normal, group by group.
            point, n_out = np.empty_like(o), np.empty_like(o)
            for g in self._groups:
                mine = np.isin(obj, g.index) if len(self._groups) > 1 else slice(None)
                point[mine], n_out[mine] = g.surface(o[mine], d[mine], t[mine],
                                                     self._local[obj[mine]])
            # Reflect off mirrors; refract into and out of glass.
            n = np.where((dot(d, n_out) > 0)[:, None], -n_out, n_out)  # faces the ray
            v1 = reflect_unit(d, n)
            event = np.zeros(len(idx), dtype=np.int8)
            if self._glass is not None:
                index = self._glass[obj]
                glass = np.isfinite(index)
                if glass.any():
                    entering = dot(d[glass], n_out[glass]) < 0
                    eta = np.where(entering, 1 / index[glass], index[glass]).astype(o.dtype)
                    v1[glass], tir = refraction.snell(d[glass], n[glass], eta)
                    event[glass] = np.where(tir, 2, 1)
            records.append((idx, point, v1, obj, event))
            last, inward, p1 = obj, dot(v1, n_out) < 0, point
            o = self._spawn(point, d, v1, n, o)
            d = v1
        return records

    def _spawn(self, point, v0, v1, n, o=None):
        """The origin of the next segment (see the module's docstring); o, if
        given, the origin of the segment that ended at `point`."""
        if self.spawn == "t_min":
            return point
        dtype = point.dtype
        if self.spawn == "exclude":
            scale = np.maximum(np.max(np.abs(point), axis=-1), dtype.type(self.extent))
            delta = (SPAWN_ULPS * np.finfo(dtype).eps * scale)[:, None]
            return point - delta * v0
        # "offset": bound the rounding error of p1 = o + t v0 ...
        u = np.finfo(dtype).eps / 2
        gamma = OFFSET_ULPS * u / (1 - OFFSET_ULPS * u)
        bound = np.max(np.abs(point), axis=-1) + dtype.type(self.extent)
        if o is not None:
            bound = bound + np.max(np.abs(o), axis=-1)
        error = (gamma * bound).astype(dtype)
        # ... project it onto the normal, step that far to the side v1 leaves into,
        d = error * np.sum(np.abs(n), axis=-1)
        side = np.where(dot(v1, n) > 0, 1, -1).astype(dtype)
        offset = (side * d)[:, None] * n
        po = point + offset
        # ... and round each coordinate one float further from p1.
        away = np.where(offset > 0, np.inf, np.where(offset < 0, -np.inf, po))
        return np.nextafter(po, away.astype(dtype))


def _bounces(max_bounces):
    if isinstance(max_bounces, bool) or not isinstance(max_bounces, (int, np.integer)) \
            or max_bounces < 0:
        raise _validate.InputError(
            f"max_bounces must be an integer >= 0, got {max_bounces!r}")
    return int(max_bounces)


# === One group per kind: every object of that kind as stacked arrays === #

class _Group:
    def __init__(self, objects, index, method):
        self.index = np.array(index)
        self.method = method
        self._cache = {}
        # member[k]: object k is in this group (the extra last entry: "no object").
        self.member = np.zeros(len(objects) + 1, dtype=bool)
        self.member[self.index] = True

    def arrays(self, dtype):
        """The group's parameters in the rays' dtype (float32 rays stay float32)."""
        if dtype not in self._cache:
            self._cache[dtype] = tuple(a.astype(dtype) for a in self._arrays)
        return self._cache[dtype]

    def nearest(self, o, d, own, last, inward, t_min, p1):
        """(t, j): each ray's nearest hit in this group, j its index in the group.

        p1 is where each ray's last event was (its origin before `_spawn`)."""
        if own is not None:
            # `own` is an index into the group of the object just left: keep it
            # only for rays that left an object of this group.
            own = np.where(self.member[last], own, -1)
        t = self.all_t(o[:, None], d[:, None], own, inward, t_min, p1)
        j = np.argmin(t, axis=1)
        return t[np.arange(len(t)), j], j

    @staticmethod
    def _exclude(t, own):
        # Flat surfaces (and spheres left outwards) cannot be met again at once.
        rows = np.flatnonzero(own >= 0) if own is not None else ()
        if len(rows):
            t[rows, own[rows]] = np.inf
        return t


class _Planes(_Group):
    def __init__(self, objects, index, method):
        super().__init__(objects, index, method)
        self._arrays = (np.array([objects[k].point for k in index]),
                        np.array([objects[k].normal for k in index]))

    def all_t(self, o, d, own, inward, t_min, p1):
        a, n = self.arrays(o.dtype)
        t = plane.plane_t(o, d, a, n, self.method)
        if t_min:
            t = np.where(t > t_min, t, np.inf)
        return self._exclude(t, own)

    def surface(self, o, d, t, j):
        return o + t[:, None] * d, self.arrays(o.dtype)[1][j]


class _Triangles(_Group):
    def __init__(self, objects, index, method):
        super().__init__(objects, index, method)
        # The vertices themselves, not q1 + e1: a vertex shared by two
        # triangles must give the same numbers in both (see triangle.py).
        self._arrays = tuple(np.array([getattr(objects[k], name) for k in index])
                             for name in ("q1", "q2", "q3", "normal"))

    def all_t(self, o, d, own, inward, t_min, p1):
        q1, q2, q3, _ = self.arrays(o.dtype)
        t = triangle.triangle_hits(o, d, q1, q2, q3, self.method)[0]
        if t_min:
            t = np.where(t > t_min, t, np.inf)
        return self._exclude(t, own)

    def surface(self, o, d, t, j):
        return o + t[:, None] * d, self.arrays(o.dtype)[3][j]


class _Spheres(_Group):
    def __init__(self, objects, index, method):
        super().__init__(objects, index, method)
        self._arrays = (np.array([objects[k].center for k in index]),
                        np.array([objects[k].r for k in index]))

    def all_t(self, o, d, own, inward, t_min, p1):
        c, r = self.arrays(o.dtype)
        t1, t2 = sphere.sphere_roots(o, d, c, r, self.method)
        t = sphere.first_root(t1, t2, t_min)
        rows = np.flatnonzero(own >= 0) if own is not None else ()
        if len(rows):
            # A sphere left inwards is met again only at its far root, taken
            # from p1 itself: the backed-up origin serves the other surfaces,
            # and starting the chord there would shift it by delta each bounce.
            cols = own[rows]
            far = sphere.sphere_roots(p1[rows], d[rows, 0], c[cols], r[cols], self.method)[1]
            t[rows, cols] = np.where(inward[rows], far, np.inf)
        return t

    def surface(self, o, d, t, j):
        c, r = self.arrays(o.dtype)
        point, rel = sphere.sphere_surface(o, d, t, c[j], r[j], self.method)
        return point, unit(rel)


_GROUPS = {"plane": (_Planes, plane.METHODS), "sphere": (_Spheres, sphere.METHODS),
           "triangle": (_Triangles, triangle.METHODS)}
