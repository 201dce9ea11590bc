"""Exercises 4 and 6: a ray bouncing around a scene of mirrors and glass.

A `Scene` stacks its objects by kind (and method) into arrays, so that one
numpy expression intersects every ray with every plane, another every sphere,
another every triangle: a scene runs only the kernels of the kinds it holds,
and refraction only if it holds glass. `trace` follows one ray, `trace_many`
an array of rays through the same code, so both give the same answers.
That is the numpy backend; it works through the rays in chunks of about
CHUNK_PAIRS ray-object pairs, so its memory does not grow with the objects.
The numba backend (`lesson.tracer.engine`, the default when numba is
installed) follows each ray to its end through scalar kernels that are the
numpy ones written out for one ray, making the same decisions below. Results
(`Paths`) are stored ragged, every event once.

Light: indices per ray, Fresnel splitting, ray trees
----------------------------------------------------
An object's `glass` is None (a mirror), a number (a fixed index) or a
dispersive material (anything with `.index(wavelength_nm)`, such as
`lesson.Material`). Per chunk of rays the scene turns them into `glass` rows
(G, M + 1): the index of object j for ray i at glass[i if G > 1 else 0, j], NaN
for a mirror and in the last column ("no object"); G is the number of rays
only when they carry their own wavelengths and some glass disperses. With
`fresnel="sample"` a ray meeting glass (not totally reflected) reflects with
the probability R of the unpolarised Fresnel equations (`lesson.reflectance`),
drawn as u < R with u = `engine.kernels.uniform(seed, ray number, event number)`,
so a seed gives the same paths in any chunking and in both backends.
`trace_tree` follows both branches instead, weighted by R and 1 - R
(`lesson.tracer.tree`). A `Path` carries per event the cosines of incidence and
refraction, R and the power its branch keeps.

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
    coordinates (or of the segment's origin o where that lies farther out:
    p1 = o + t v0 rounds in units of |o| too), so that it lies on the side of
    them the light came from.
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
    within rounding of the neighbouring mirror and may be behind it; at a sharp
    edge of a glass mesh, where the origin moved off the face hit may still lie
    outside the neighbouring face, so that the ray enters again at once
    (tests/test_glass_mesh.py shows it); a kernel whose error exceeds the bound
    (the textbook sphere far away).
"t_min" accepts only t > t_min (1e-9 by default) for every surface, as Ray
    Tracing in One Weekend does with its 0.001: simple, but the rounding of p1
    grows with the coordinates, so a fixed t_min fails far from the origin. (A
    mesh gives its nearest face beyond t_min: the face just left, met again
    within t_min, hides nothing behind it.)
"""

import functools
import importlib.util
import os
from dataclasses import dataclass, field, replace

import numpy as np

from .. import _validate, refraction
from .._vec import dot, max_abs
from ..material import DEFAULT_WAVELENGTH
from ..numbers import fmt
from ..reflection import reflect_unit
from . import allocator
from .events import EVENTS, REFLECT, REFRACT, TIR  # (EVENTS re-exported: Paths.events)
from .events import fresnel_at as _fresnel
from .kinds import KINDS
from .kinds.left import Left
from .overlap import check_glass_overlap

SPAWN = ("exclude", "offset", "t_min")
# backend="auto" is numba when it is importable (`pip install "lesson[fast]"`),
# else numpy; the environment variable LESSON_BACKEND=numpy (or numba) changes
# what "auto" means, e.g. to run the numpy path where numba is installed.
BACKENDS = ("auto", "numpy", "numba")
KEEP = ("all", "last")
# The numpy path traces rays in chunks of about this many ray-object pairs
# (measured fastest: the arrays of a chunk stay in the cache), so its memory
# does not grow with the number of objects; the compiled path in chunks of
# about this many event slots.
CHUNK_PAIRS = 1 << 14
CHUNK_SLOTS = 1 << 18
# The compiled path's first pass keeps room for this many events per ray; the rays
# that fill it are traced again with GROWTH times the room, and so on.
ENGINE_SLOTS = 8
GROWTH = 16
# The most events a ray may have: one trapped between two parallel mirrors runs to
# it, keeping each (100000 take 6.5 MB, about 15 ms compiled and 10 s in numpy).
MAX_BOUNCES = 100_000
# At most this many bounces (rays x max_bounces) per call of the compiled tracer:
# Python sees Ctrl-C only between calls, so that trapped rays hold it up for a
# second or two at most.
CHUNK_WORK = 1 << 25
# Arrays larger than this are checked against the memory available first (a larger
# request than there is may be granted, and the process killed as it fills it).
CHECKED_BYTES = 1 << 28
MEMINFO = "/proc/meminfo"  # where Linux tells the memory available
# `trace` keeps spare output rows for one ray up to this many bounces (a few kB).
SPARE_ROWS = 256
FLOAT64 = np.dtype(np.float64)
# delta = SPAWN_ULPS * eps * (size of the scene, or |o| for a ray from farther out):
# more rounding units of the largest coordinate than the error of any p1 or plane
# distance. Measured (lesson.numerics.report, corner cube aimed at its seams): 2
# loses rays, 4 and up return every one. A bounce from one surface to another
# moves the path sideways by up to delta, so a larger value costs accuracy over
# long paths; 16 keeps a factor 8 margin.
SPAWN_ULPS = 16
# "offset": the error bound of a hit point is gamma(OFFSET_ULPS) times the
# magnitudes involved (see the module docstring).
OFFSET_ULPS = 16
# fresnel=: refract unless totally reflected (the default), or reflect at glass
# with Fresnel's probability R (see the module).
FRESNEL = ("refract", "sample")
# A Path's per-event light (see Path).
LIGHT = ("cos_i", "cos_t", "R", "power")


@dataclass(frozen=True, init=False)
class Path:
    """One ray's events: `points` (k, 3) where it hit (p0 not included),
    `directions` (k, 3) the unit directions leaving each event, `hits` (k,) the
    index in `scene.objects` of the object hit, `events` (k,) "reflect",
    "refract" or "tir" (total internal reflection), `faces` (k,) the face of a
    mesh hit (`Hit.face`), -1 at other objects.

    What the light does at each event (float64, filled in by the scene):
    `normals` (k, 3) the unit outward normal of the surface there, `cos_i` the
    cosine of the angle of incidence |v . n|, `cos_t` that of refraction (NaN
    where it reflected), `R` the fraction reflected (Fresnel's R at glass, 1 on
    total internal reflection, the object's reflectivity at a mirror) and
    `power` the power the ray's branch still carries after the event (times
    1 - R where it refracted, R where it reflected). NaN where unknown: a Path
    made without a scene, or only the last event kept (keep="last").

    >>> from lesson import Scene, Sphere
    >>> path = Scene([Sphere([0, 0, 0], 1, glass=1.5)]).trace([0, 0, -5], [0, 0, 1])
    >>> path.events, [round(float(x), 4) for x in path.R], round(float(path.power[-1]), 4)
    (('refract', 'refract'), [0.04, 0.04], 0.9216)
    """

    p0: np.ndarray
    v0: np.ndarray
    points: np.ndarray
    directions: np.ndarray
    hits: np.ndarray
    events: tuple
    faces: np.ndarray = None
    # light(path) -> {"normals": ..., "cos_i": ..., ...}: computed when first asked
    # for (a Path traced for its points alone does not pay for its Fresnel terms).
    light: object = field(default=None, repr=False, compare=False)

    def __init__(self, p0, v0, points, directions, hits, events, faces=None, light=None):
        # By hand, not the dataclass's: a frozen dataclass sets its fields one
        # object.__setattr__ at a time, a tenth of the time of a traced ray.
        fields = self.__dict__
        fields["p0"], fields["v0"] = p0, v0
        fields["points"], fields["directions"] = points, directions
        fields["hits"], fields["events"], fields["light"] = hits, events, light
        fields["faces"] = np.full(len(hits), -1) if faces is None else faces

    @functools.cached_property
    def _light(self):
        k = len(self.hits)
        out = {"normals": np.full((k, 3), np.nan), **{name: np.full(k, np.nan) for name in LIGHT}}
        if self.light is not None:
            out.update(self.light(self))
        return out

    normals = property(lambda self: self._light["normals"])
    cos_i = property(lambda self: self._light["cos_i"])
    cos_t = property(lambda self: self._light["cos_t"])
    R = property(lambda self: self._light["R"])
    power = property(lambda self: self._light["power"])

    def __len__(self):
        return len(self.hits)

    def angles(self):
        """(incidence, refraction) in degrees per event, NaN where there is none:
        from the sine and cosine of each angle (atan2), exact also near 0 and 90."""
        k = len(self)
        v_in = np.vstack([self.v0, self.directions[:-1]]).astype(np.float64) if k else None
        out = []
        for v, cos in ((v_in, self.cos_i), (self.directions, self.cos_t)):
            if not k:
                out.append(np.empty(0))
                continue
            sin = np.linalg.norm(np.cross(np.asarray(v, np.float64), self.normals), axis=1)
            out.append(np.where(np.isfinite(cos), np.degrees(np.arctan2(sin, cos)), np.nan))
        return tuple(out)

    def table(self, digits=4):
        """The events as a text table, numbers to `digits` decimals; the angles
        of incidence and refraction in degrees ("-": none)."""
        # Objects are counted from 1 here, as the exercises count triangles.
        rows = [
            f"{'#':>3}  {'object':>6}  {'event':<8} {'point p1':<30} {'direction v1':<30} "
            f"{'incidence':>10} {'refraction':>10} {'R':>8} {'power':>8}"
        ]
        incidence, refraction_ = self.angles()

        def num(x):
            return fmt(x if np.isfinite(x) else None, digits)

        for k, (p, v, j, e) in enumerate(zip(self.points, self.directions, self.hits, self.events)):
            rows.append(
                f"{k + 1:>3}  {j + 1:>6}  {e:<8} {fmt(p, digits):<30} {fmt(v, digits):<30} "
                f"{num(incidence[k]):>10} {num(refraction_[k]):>10} {num(self.R[k]):>8} "
                f"{num(self.power[k]):>8}"
            )
        return "\n".join(rows)


@dataclass(frozen=True)
class Paths:
    """N rays' events, stored ragged: ray i's events are rows offsets[i] to
    offsets[i + 1] of the flat arrays `flat_points`, `flat_directions` (E, 3),
    `flat_hits` and `flat_events` (E,); `count` (N,) is the number of events of
    each ray. With `keep="last"` only each ray's last event is stored (`kept`
    is then 0 or 1 per ray, `count` still the number of events).

    `flat_faces` (E,) is the face of a mesh hit (numbered as given, `Hit.face`),
    -1 for an event at any other object.

    `points`, `directions` (N, B, 3) with NaN after a ray's last event, `hits`,
    `events` and `faces` (N, B) with -1 there (events as indices into EVENTS) are
    the padded views, built when first asked for.

    `wavelength` (None, a number or (N,) nm) and `seed` (None unless traced
    with fresnel="sample") are what the rays were traced with; `path(i)` uses
    them and `scene` to give ray i's `Path` with its per-event light (no such
    arrays are stored here).
    """

    flat_points: np.ndarray
    flat_directions: np.ndarray
    flat_hits: np.ndarray
    flat_events: np.ndarray
    count: np.ndarray
    origins: np.ndarray
    v0: np.ndarray
    kept: np.ndarray = None
    flat_faces: np.ndarray = None
    wavelength: object = None
    seed: int = None
    scene: object = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        if self.kept is None:
            object.__setattr__(self, "kept", self.count)
        if self.flat_faces is None:
            object.__setattr__(self, "flat_faces", np.full(len(self.flat_hits), -1))

    def __len__(self):
        return len(self.count)

    @functools.cached_property
    def offsets(self):
        """(N + 1,): ray i's events are flat rows offsets[i] to offsets[i + 1]."""
        return np.concatenate([[0], np.cumsum(self.kept)])

    def _padded(self, flat, fill, dtype, tail=()):
        n, b = len(self.kept), int(self.kept.max(initial=0))
        out = np.full((n, b, *tail), fill, dtype=dtype)
        out[np.arange(b) < self.kept[:, None]] = flat
        return out

    @functools.cached_property
    def points(self):
        return self._padded(self.flat_points, np.nan, self.flat_points.dtype, (3,))

    @functools.cached_property
    def directions(self):
        return self._padded(self.flat_directions, np.nan, self.flat_directions.dtype, (3,))

    @functools.cached_property
    def hits(self):
        return self._padded(self.flat_hits, -1, int)

    @functools.cached_property
    def events(self):
        return self._padded(self.flat_events, -1, np.int8)

    @functools.cached_property
    def faces(self):
        return self._padded(self.flat_faces, -1, int)

    def path(self, i):
        """Ray i as a `Path` (its last event only, if traced with keep="last")."""
        a, b = self.offsets[i], self.offsets[i + 1]
        path = Path(
            self.origins[i],
            self.v0[i],
            self.flat_points[a:b],
            self.flat_directions[a:b],
            self.flat_hits[a:b].astype(int),
            tuple(EVENTS[e] for e in self.flat_events[a:b]),
            self.flat_faces[a:b].astype(int),
        )
        if self.scene is None:
            return path
        wavelength = self.wavelength
        if np.ndim(wavelength):
            wavelength = wavelength[i]
        glass = self.scene._glass_rows(wavelength)[0]
        whole = bool(self.kept[i] == self.count[i])
        return replace(path, light=functools.partial(self.scene._light, glass=glass, whole=whole))


@dataclass(frozen=True)
class Hits:
    """The nearest hit of each of N rays (`Scene.first_hits`): `t` (N,) along the
    ray's unit direction (inf: none), `hits` (N,) the index in `scene.objects` of
    the object hit (-1: none), `faces` (N,) the face of a mesh hit, numbered as
    given (-1 elsewhere)."""

    t: np.ndarray
    hits: np.ndarray
    faces: np.ndarray

    def __len__(self):
        return len(self.t)


class Scene:
    """Mirrors and glass spheres that rays bounce around.

    `methods` picks the intersection method per kind, e.g.
    {"sphere": "textbook", "triangle": "moller-trumbore"} (default: each
    object's own); `spawn` picks how a ray leaves a surface (see the module).
    `backend` picks the tracer: "numpy" (arrays of rays in lockstep), "numba"
    (each ray followed to its end by compiled scalar kernels, rays in parallel:
    `lesson.tracer.engine`), or "auto": numba when it is installed. Both make
    the same decisions with the same kernels' arithmetic (tests/test_engine.py).

    >>> from lesson import Sphere
    >>> scene = Scene([Sphere([0, 0, 0], 1), Sphere([3, 0, 0], 1)])
    >>> path = scene.trace([1.5, 0.5, 0], [1, 0, 0])
    >>> path.hits.tolist(), path.events
    ([1], ('reflect',))
    """

    def __init__(self, objects, methods=None, spawn="exclude", t_min=1e-9, backend="auto"):
        self.backend = _backend(backend)
        self.objects = list(objects)
        for k, obj in enumerate(self.objects):
            if getattr(obj, "kind", None) not in KINDS:
                raise _validate.InputError(f"objects[{k}] must be a {_kind_names()}, got {obj!r}")
        # The tracer keeps no stack of media: glass solids may not touch or nest.
        check_glass_overlap(self.objects)
        # Per object (and "no object"): whether `again` measures from p1 (see _step).
        self._again_from_p1 = np.array([obj.again_from_p1 for obj in self.objects] + [True])
        methods = dict(methods or {})
        self.methods = methods
        for kind, method in methods.items():
            allowed = KINDS[kind].METHODS if kind in KINDS else ()
            if method not in allowed:
                raise _validate.InputError(
                    f"methods[{kind!r}] must be one of {allowed}, got {method!r}"
                )
        if spawn not in SPAWN:
            raise _validate.InputError(f"spawn must be one of {SPAWN}, got {spawn!r}")
        self.spawn, self.t_min = spawn, _validate.non_negative(t_min, "t_min")
        keys = {}
        for k, obj in enumerate(self.objects):
            key = (obj.kind, methods.get(obj.kind, obj.method))
            keys.setdefault(key, []).append(k)
        self._groups = [
            _Group(KINDS[kind], self.objects, index, method)
            for (kind, method), index in keys.items()
        ]
        # Per object: its index within its group; the extra last entry answers
        # for "no object" (-1).
        self._local = np.full(len(self.objects) + 1, -1)
        for g in self._groups:
            self._local[g.index] = np.arange(len(g.index))
        # Each object's refractive index: a fixed number (NaN: a mirror), or a
        # dispersive material (`.index(wavelength_nm)`) evaluated per chunk of rays.
        self._fixed = np.full(len(self.objects) + 1, np.nan)
        self._dispersive = []
        for j, obj in enumerate(self.objects):
            if obj.glass is None:
                continue
            if hasattr(obj.glass, "index"):
                self._dispersive.append(j)
            else:
                self._fixed[j] = float(obj.glass)
        # The indices at DEFAULT_WAVELENGTH (None: no glass), for `_engine_glass`.
        default = self._glass_rows(None)[0]
        self._glass = default if np.isfinite(default).any() else None
        # A Path's light at the fixed indices, made once (`trace` hands it to every Path).
        self._fixed_light = functools.partial(self._light, glass=self._fixed)
        self._reflectivity = np.array([float(obj.reflectivity) for obj in self.objects] + [np.nan])
        self.extent = max([obj.extent() for obj in self.objects], default=0.0)
        self._packed = {}
        self._one_ray = {}  # dtype -> the one-ray tracer and its arguments (_engine_path)
        self._spare = {}  # rows -> spare output rows of one traced ray (_engine_path)
        # A kind the compiled tracer does not know (engine_id None) is traced by
        # numpy under backend="auto".
        other = sorted({obj.kind for obj in self.objects if obj.engine_id is None})
        if other and self.backend == "numba":
            if backend == "numba":
                raise _validate.InputError(
                    f'backend="numba" does not trace {", ".join(other)} objects yet; '
                    'use backend="numpy"'
                )
            self.backend = "numpy"

    def using(self, backend):
        """The same scene (objects, methods, spawn rule) traced by `backend`."""
        return Scene(self.objects, self.methods, self.spawn, self.t_min, backend)

    def trace(self, p0, v0, max_bounces=100, wavelength=None, fresnel="refract", seed=None):
        """Follow one ray from p0 along v0 for up to `max_bounces` events.

        `wavelength` (nm) picks the index of dispersive glass (default
        `lesson.material.DEFAULT_WAVELENGTH`); fresnel="sample" reflects at
        glass with Fresnel's probability R, drawn from `seed` (see the module).

        >>> from lesson import Sphere
        >>> scene = Scene([Sphere([0, 0, 0], 1, glass=1.5)])
        >>> scene.trace([0, 0, -5], [0, 0, 1], fresnel="sample", seed=1).events
        ('refract', 'refract')
        """
        floats = _validate.plain_floats(p0, v0)  # (the usual case: no arrays made)
        if floats is None:
            p0, v0 = _one_ray(p0, v0, "trace_many")
            dtype, floats = p0.dtype, (*p0.tolist(), *v0.tolist())
        else:
            dtype = FLOAT64
        max_bounces = _bounces(max_bounces)
        wavelength = _wavelengths(wavelength, 1)
        seed = _seed(fresnel, seed)
        if self.backend == "numba" or not _numba_available():
            # One ray through the scalar kernels: compiled, or (without numba)
            # as plain Python, which for one ray beats a pass of numpy arrays.
            if not self._dispersive:
                return self._engine_path(floats, dtype, max_bounces, self._fixed, seed,
                                         self._fixed_light)  # fmt: skip
            glass = self._glass_rows(wavelength)[0]  # (a new row: contiguous)
            light = functools.partial(self._light, glass=glass)
            return self._engine_path(floats, dtype, max_bounces, glass, seed, light)
        p0, v0 = np.array([floats[:3]], dtype), np.array([floats[3:]], dtype)
        return self._flat(p0, v0, max_bounces, "all", wavelength, seed).path(0)

    def trace_many(self, origins, directions, max_bounces=100, keep="all", wavelength=None,
                   fresnel="refract", seed=None):  # fmt: skip
        """Follow N rays at once; origins and directions (N, 3), or one of them (3,).

        keep="last" stores only each ray's last event (`Paths.kept`), for more
        rays than would fit with all of theirs; `trace_chunks` hands the rays'
        `Paths` over chunk by chunk instead. Both give the same answers.
        `wavelength` is one number or one per ray (nm); `fresnel` and `seed` as
        for `trace`, ray number i drawing its own numbers (`Paths.seed` is the seed used).

        >>> from lesson import Sphere
        >>> scene = Scene([Sphere([0, 0, 0], 1, glass=1.5)])
        >>> paths = scene.trace_many([[0, 0, -5]] * 4000, [0, 0, 1], fresnel="sample", seed=3)
        >>> 0.03 < float(np.mean(paths.events[:, 0] == 0)) < 0.05  # R = 0.04 head on
        True
        """
        o, d = self._rays(origins, directions)
        wavelength = _wavelengths(wavelength, len(o))
        seed = _seed(fresnel, seed)
        return self._flat(o, d, _bounces(max_bounces), _keep(keep), wavelength, seed)

    def trace_chunks(self, origins, directions, max_bounces=100, keep="all", chunk=1 << 16,
                     wavelength=None, fresnel="refract", seed=None):  # fmt: skip
        """`trace_many` in chunks of `chunk` rays: yields (start, Paths of rays
        start to start + len(Paths)), so that only one chunk's events are held.
        Ray numbers (for fresnel="sample") count from the first ray of all, so
        the answers do not depend on `chunk`."""
        o, d = self._rays(origins, directions)
        max_bounces, keep = _bounces(max_bounces), _keep(keep)
        wavelength = _wavelengths(wavelength, len(o))
        seed = _seed(fresnel, seed)
        if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
            raise _validate.InputError(f"chunk must be an integer >= 1, got {chunk!r}")
        for start in range(0, len(o), chunk):
            part = slice(start, start + chunk)
            w = wavelength[part] if np.ndim(wavelength) else wavelength
            yield start, self._flat(o[part], d[part], max_bounces, keep, w, seed, start)

    def first_hits(self, origins, directions):
        """Each ray's nearest hit and nothing more: a `Hits` (t, object, face).

        The decisions of the first event of `trace_many` (the same objects and
        faces; its point is o + t d, but at a sphere, where the tracer works the
        point out in the sphere's own frame), without the event: no point, no new
        direction, no next origin. Rays as for `trace_many`; t is in units of the
        unit direction. The question Embree's rtcIntersect answers (benchmarks/peers.py
        times the two on the same rays).

        >>> from lesson import Plane, Sphere
        >>> scene = Scene([Plane([0, 0, -1], [0, 0, 1]), Sphere([0, 0, 3], 1)])
        >>> hits = scene.first_hits([0, 0, 0], [[0, 0, 1], [0, 0, -2], [1, 0, 0]])
        >>> hits.t.tolist(), hits.hits.tolist()
        ([2.0, 1.0, inf], [1, 0, -1])
        """
        allocator.keep_freed()  # (once: freed answers' pages reused, not faulted in anew)
        hits, copies = None, 0
        if self.backend == "numba":
            from .engine import rays

            given = rays.rows(origins, directions)
            if given is not None:  # checked and made unit by the compiled search itself
                hits = self._engine_first(*given, unit=True)
        if hits is None:
            o, d = self._rays(origins, directions)
            copies = o.nbytes + d.nbytes
            hits = self._engine_first(o, d) if self.backend == "numba" else self._numpy_first(o, d)
        # What the call held, which the next call is likely to take again: kept when freed.
        allocator.keep_freed(copies + hits.t.nbytes + hits.hits.nbytes + hits.faces.nbytes)
        return hits

    def _numpy_first(self, o, d):
        """`first_hits` of checked rays o, d by the numpy kernels, in chunks."""
        t = np.full(len(o), np.inf, dtype=o.dtype)
        hits, faces = np.full(len(o), -1), np.full(len(o), -1)
        size = max(1, CHUNK_PAIRS // max(len(self.objects), 1))
        for a in range(0, len(o), size):
            part = slice(a, a + size)
            t[part], hits[part], faces[part] = self._numpy_first_chunk(o[part], d[part])
        return Hits(t, hits, faces)

    def trace_tree(self, p0, v0, min_power=1e-6, max_depth=32, wavelength=None):
        """The ray tree of one ray: at glass both the reflected (power R) and the
        refracted branch (1 - R), at a mirror its reflectivity; a `RayTree`
        (`lesson.tracer.tree`), stepped breadth first by the numpy code whatever
        the backend.

        Branches carrying less than `min_power` (in (0, 1]) or deeper than
        `max_depth` events are cut off, their power counted in `tree.dropped`.

        >>> from lesson import Sphere
        >>> tree = Scene([Sphere([0, 0, 0], 1, glass=1.5)]).trace_tree([0, 0, -5], [0, 0, 1])
        >>> round(float(tree.escaped.power.sum() + tree.dropped + tree.absorbed), 12)
        1.0
        """
        from .tree import grow

        p0, v0 = _one_ray(p0, v0, "trace_many")
        max_depth = _count(max_depth, "max_depth")
        min_power = _validate.real_array(min_power, "min_power", np.float64, "a number in (0, 1]")
        if min_power.ndim or not 0 < min_power <= 1:
            raise _validate.InputError(f"min_power must be one number in (0, 1], got {min_power}")
        glass = self._glass_rows(_wavelengths(wavelength, 1))[0]
        return grow(self, p0, v0, glass, float(min_power), max_depth)

    def _rays(self, origins, directions):
        """The rays checked, as new arrays (N, 3) sharing no memory with the caller's,
        the directions unit. With numba, float arrays are checked in one compiled pass
        (`engine.rays`); anything else, a bad ray included, by the numpy checks below."""
        if self.backend == "numba":
            from .engine import rays

            checked = rays.checked(origins, directions)
            if checked is not None:
                return checked
        o = _validate.vectors(origins, "origins")
        d = _validate.directions(directions, "directions", dtype=o.dtype)
        if o.ndim > 2 or d.ndim > 2:
            raise _validate.InputError(
                f"origins and directions must have shape (N, 3), got {o.shape} and {d.shape}"
            )
        if o.ndim == 2 and d.ndim == 2 and o.shape != d.shape:
            raise _validate.InputError(
                f"origins and directions must have the same shape, got {o.shape} and {d.shape}"
            )
        # o and d are copies already: only a single ray broadcast to N is copied again.
        o, d = np.atleast_2d(o), np.atleast_2d(d)
        shape = np.broadcast_shapes(o.shape, d.shape)
        return tuple(x if x.shape == shape else np.array(np.broadcast_to(x, shape)) for x in (o, d))

    def _flat(self, o, d, max_bounces, keep, wavelength, seed, start=0):
        """The `Paths` of rays o, d (numbered from `start`): traced chunk by chunk,
        each chunk's ragged arrays appended to the answer's, which grow in place
        with room ahead (`_Growing`; the engine writes its chunks there itself), so
        that the peak is the answer, its room and one chunk: no list of parts
        joined at the end, whose freed memory the allocator may keep."""
        allocator.keep_freed()  # (once: freed answers' pages reused, not faulted in anew)
        if self.backend == "numba":
            width = 1 if keep == "last" else max(min(max_bounces, ENGINE_SLOTS), 1)
            size = max(1, min(CHUNK_SLOTS // width, CHUNK_WORK // max(max_bounces, 1)))
            trace = self._engine_chunk
        else:
            size = max(1, CHUNK_PAIRS // max(len(self.objects), 1))
            trace = self._numpy_chunk
        per_ray = np.ndim(wavelength) > 0
        # points, directions, hits, events, faces; and the count per ray.
        fields = _event_arrays(0, o.dtype)
        count = np.zeros(len(o), dtype=int)
        grown = _Growing(fields, len(o)) if len(o) > size else None
        for a in range(0, len(o), size):
            part = slice(a, a + size)
            glass = self._glass_rows(wavelength[part] if per_ray else wavelength)
            ids = np.arange(start + a, start + a + len(o[part]), dtype=np.int64)
            if grown is not None and self.backend == "numba":  # written straight to `grown`
                count[part] = trace(o[part], d[part], max_bounces, keep, glass, ids,
                                    np.int64(seed), into=grown)[4]  # fmt: skip
                continue
            *chunk, count[part], faces = trace(o[part], d[part], max_bounces, keep, glass, ids,
                                               np.int64(seed))  # fmt: skip
            if grown is None:  # the only chunk: its arrays are the answer
                fields = [*chunk, faces]
                break
            for view, x in zip(grown.take(len(faces), len(o[part])), [*chunk, faces]):
                view[...] = x
            del chunk, faces, view  # (no view of the answer's arrays when they grow)
        points, dirs, hits, events, faces = fields if grown is None else grown.done()
        # What the answer holds, which the next call is likely to take again: kept when freed.
        held = (o, d, points, dirs, hits, events, faces, count)
        allocator.keep_freed(sum(x.nbytes for x in held))
        kept = np.minimum(count, 1) if keep == "last" else None
        return Paths(points, dirs, hits, events, count, o, d, kept, faces, wavelength,
                     None if seed < 0 else int(seed), self)  # fmt: skip

    def _numpy_chunk(self, o, d, max_bounces, keep, glass, ids, seed):
        """[points, directions, hits, events, count, faces] of rays o, d, ragged, by `_run`."""
        steps = self._run(o, d, max_bounces, glass, ids, seed)
        count = np.zeros(len(o), dtype=int)
        if keep == "last":  # each ray's latest event over the one before: one row a ray
            points, dirs, hits, events, faces = _event_arrays(len(o), o.dtype)
            for idx, p, v, obj, ev, face in steps:
                points[idx], dirs[idx], hits[idx], events[idx], faces[idx] = p, v, obj, ev, face
                count[idx] += 1
            kept = count > 0
            return [points[kept], dirs[kept], hits[kept], events[kept], count, faces[kept]]
        records, held = [], 0
        for record in steps:
            records.append(record)
            count[record[0]] += 1
            held += len(record[0])
            if len(records) % 256 == 0:  # the records so far, and the answer made of them
                _room(2 * held * EVENT_BYTES, f"the events of {len(o)} rays")
        start = np.concatenate([[0], np.cumsum(count)[:-1]])
        total = int(count.sum())
        points, dirs, hits, events, faces = _event_arrays(total, o.dtype, f"{len(o)} rays")
        for k, (idx, p, v, obj, ev, face) in enumerate(records):
            at = start[idx] + k
            points[at], dirs[at], hits[at], events[at], faces[at] = p, v, obj, ev, face
        return [points, dirs, hits, events, count, faces]

    # === The compiled (or plain Python) per-ray tracer: lesson.tracer.engine === #

    def _engine_args(self, dtype, python=False):
        """The packed scene and the spawn rule's numbers for `engine.tracer.trace_ray`
        (the glass comes with each call: it may differ from ray to ray)."""
        try:  # the rays' dtype, an np.dtype: found at once
            return self._packed[dtype, python]
        except KeyError:
            key = (np.dtype(dtype), python)  # (np.float64, the type, hashes otherwise)
        if key not in self._packed:
            from .engine import tracer

            geom, info, meshes = tracer.pack(self._groups, dtype)
            if python:  # lists index faster than arrays in plain Python
                geom, info = geom.tolist(), info.tolist()
            # The spawn rule's numbers in the rays' dtype (held as float64).
            dt = np.dtype(dtype).type
            eps = np.finfo(dtype).eps
            u = eps / 2
            gamma = OFFSET_ULPS * u / (1 - OFFSET_ULPS * u)
            t_min = float(dt(self.t_min)) if self.spawn == "t_min" else 0.0
            consts = (t_min, float(dt(self.extent)), float(SPAWN_ULPS * eps), float(gamma))
            self._packed[key] = (tracer, geom, info, SPAWN.index(self.spawn), *consts, meshes)
        return self._packed[key]

    def _engine_glass(self):
        """(1, M + 1) float64: the objects' fixed indices for every ray, NaN for a
        mirror and for "no object" (the last column)."""
        if self._glass is None:
            return np.full((1, len(self.objects) + 1), np.nan)
        return self._glass.astype(np.float64)[None]

    def _engine_chunk(self, o, d, max_bounces, keep, glass, ids, seed, into=None):
        """[points, directions, hits, events, count, faces] of rays o, d, by the engine;
        with `into` (a `_Growing` answer), the events appended to it instead (and
        None for the arrays).

        `glass` (G, M + 1) float64 holds the objects' indices, row i for ray i
        (G = n) or row 0 for all (G = 1), NaN for a mirror; `ids` (n,) int64 are
        the rays' numbers and `seed` the int64 seed of sampled splitting (-1:
        refract unless TIR).

        Each ray gets ENGINE_SLOTS rows of output at first (most rays end within
        a few bounces); the rays that filled theirs are traced again from the
        start with room for max_bounces, so that no output is padded to the
        longest path. The same rays give the same answers either time: a ray's
        draws depend on its id, not on its position in the pass."""
        dtype, last = o.dtype, keep == "last"
        o = np.ascontiguousarray(o, dtype=np.float64)
        d = np.ascontiguousarray(d, dtype=np.float64)
        glass = np.ascontiguousarray(glass, dtype=np.float64)
        ids = np.ascontiguousarray(ids, dtype=np.int64)
        if glass.ndim != 2 or len(glass) not in (1, len(o)) or ids.shape != (len(o),):
            # The compiled loop does not check bounds: a wrong shape would read past them.
            raise ValueError(
                f"glass must be (1 or {len(o)}, M + 1) and ids ({len(o)},), "
                f"got {glass.shape} and {ids.shape}"
            )
        if glass.shape[1] != len(self.objects) + 1:
            raise ValueError(f"glass must have {len(self.objects) + 1} columns, got {glass.shape}")
        seed = int(seed)
        scratch = _scratch_take()
        try:
            return self._engine_passes(o, d, max_bounces, last, dtype, glass, ids, seed, into,
                                       scratch)  # fmt: skip
        finally:
            _scratch_give(scratch)

    def _engine_passes(self, o, d, max_bounces, last, dtype, glass, ids, seed, into, scratch):
        """`_engine_chunk` for checked arguments, its first pass written to `scratch`."""
        if last or max_bounces <= ENGINE_SLOTS:
            out = self._engine_run(o, d, max_bounces, last, dtype, glass, ids, seed, scratch)
            return _ragged(out, np.minimum(out[4], 1) if last else out[4], dtype, into)
        first = self._engine_run(o, d, ENGINE_SLOTS, False, dtype, glass, ids, seed, scratch)
        if not np.any(first[4] == ENGINE_SLOTS):
            return _ragged(first, first[4], dtype, into)
        # The rays that filled their room, traced again with GROWTH times as much (to
        # max_bounces), until none is left: rows for the events they have, not for
        # max_bounces each (a ray that ends after 20 of 100000 bounces takes 20 rows).
        count = first[4].copy()
        passes, rays, width = [(first, slice(None), ENGINE_SLOTS)], np.arange(len(o)), ENGINE_SLOTS
        while width < max_bounces:
            rays = rays[passes[-1][0][4] == width]
            if not len(rays):
                break
            width = min(max_bounces, width * GROWTH)
            rows = glass[rays] if len(glass) > 1 else glass
            out = self._engine_run(o[rays], d[rays], width, False, dtype, rows, ids[rays], seed)
            count[rays] = out[4]
            passes.append((out, rays, width))
        # Each pass gathered straight to its rays' own rows of the answer, but for the
        # rays traced again after it.
        from .engine.ragged import gather

        total, start = int(count.sum()), np.cumsum(count) - count
        if into is not None:
            flat = into.take(total, len(o))
        else:
            flat = _event_arrays(total, dtype, f"{len(o)} rays")
        for out, rays, w in passes:
            again = (out[4] == w) & (w < max_bounces)
            kept = np.where(again, 0, out[4])
            gather(*out[:4], out[5], kept, dtype, flat, start[rays], src=out[6])
        del passes
        if into is not None:
            return [None] * 4 + [count, None]  # (no view of into's rows kept)
        return [*flat[:4], count, flat[4]]

    def _engine_run(self, o, d, bounces, last, dtype, glass, ids, seed, scratch=None):
        """The engine's output for rays o, d (float64 holding `dtype`; glass, ids and
        seed as `_engine_chunk` checked them): [points (n * w, 3), directions, hits
        (n * w,), events, count (n,), faces (n * w,), src (n,)], w = 1 if last else
        bounces, ray i's kept events (count[i], at most w) from row src[i] (packed
        block by block: see `engine.ragged`); views of `scratch` (`_scratch_take`)
        if given and large enough, else of new rows."""
        (tracer, geom, info, spawn, t_min, extent, delta_f, gamma,
         meshes) = self._engine_args(dtype)  # fmt: skip
        stride = glass.shape[1] if len(glass) > 1 else 0
        n, width = len(o), 1 if last else bounces
        if scratch is None or n * width > len(scratch[0]) or n > len(scratch[5]):
            scratch = _engine_rows(n * width, n)
        points, dirs, hits, events, faces = (x[: n * width] for x in scratch[:5])
        count, src = scratch[5][:n], scratch[6][:n]
        tracer.trace_rays(dtype == np.float32)(
            o, d, geom, info, glass.reshape(-1), stride, ids, seed, spawn, t_min, extent,
            delta_f, gamma, bounces, last, points, dirs, hits, events, count, *meshes, faces,
            tracer.LANES_MAX, src,
        )  # fmt: skip
        return [points, dirs, hits, events, count, faces, src]

    def _engine_first(self, o, d, n=None, unit=False):
        """`first_hits` of rays o, d by the compiled search (`engine.first`): checked
        rays (N, 3), or with `unit` float rows as `engine.rays.rows` gives them (n
        rays), checked there (None if one is bad: the numpy checks then say which)."""
        from .engine import first

        tracer, geom, info, _, t_min, *_, meshes = self._engine_args(o.dtype)
        n = len(o) if n is None else n
        t = np.empty(n)
        hits, faces = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
        bad = first.first_rays(o.dtype == np.float32)(
            np.ascontiguousarray(o, dtype=np.float64), np.ascontiguousarray(d, dtype=np.float64),
            unit, geom, info, t_min, *meshes, first.LANES_MAX, t, hits, faces,
        )  # fmt: skip
        if bad:
            return None
        return Hits(t.astype(o.dtype, copy=False), hits, faces)

    def _one_ray_tracer(self, dtype):
        """(trace_one, the packed scene for it, whether it is plain Python) for
        one ray of `dtype`, kept in `_one_ray`."""
        python = self.backend != "numba"
        tracer, *packed, meshes = self._engine_args(dtype, python)
        self._one_ray[dtype] = tracer.trace_one(dtype == np.float32), (*packed, *meshes), python
        return self._one_ray[dtype]

    def _engine_one(self, p0, v0, max_bounces, glass_row, seed, light=None):
        """The `Path` of one ray p0, v0 (arrays (3,), v0 unit; ray number 0 in the
        draws of sampled splitting), `glass_row` (M + 1,) its objects' indices, by
        the engine: compiled, or plain Python without numba."""
        glass = np.ascontiguousarray(glass_row, dtype=np.float64)
        if glass.shape != (len(self.objects) + 1,):
            raise ValueError(f"glass_row must be ({len(self.objects) + 1},), got {glass.shape}")
        floats = (*p0.tolist(), *v0.tolist())
        return self._engine_path(floats, p0.dtype, max_bounces, glass, int(seed), light)

    def _engine_path(self, floats, dtype, max_bounces, glass, seed, light):
        """`_engine_one` for arguments known good: the ray as six Python floats
        (p0 then v0) exact in `dtype`, glass (M + 1,) contiguous float64, seed an int."""
        try:  # (every step here counts: the kernel itself takes a third of the call)
            trace_one, packed, python = self._one_ray[dtype]
        except KeyError:
            trace_one, packed, python = self._one_ray_tracer(dtype)
        if python:
            glass = glass.tolist()
        # Room for SPARE_ROWS events at first; a ray that fills it is traced again with
        # GROWTH times as much, up to max_bounces (rows for the events it has).
        rows = SPARE_ROWS if max_bounces > SPARE_ROWS else max_bounces or 1
        while True:
            # The output rows, taken from the scene's spare ones if it has some (list.pop
            # and append are atomic: no two threads get the same), else new.
            spare = self._spare.get(rows)
            try:
                out = spare.pop()
            except (AttributeError, IndexError):  # none kept for these rows, or all in use
                out = _one_ray_rows(rows)  # (at most MAX_BOUNCES: 6.5 MB)
            xyz, ints, events = out
            k = trace_one(*floats, glass, seed, max_bounces if max_bounces < rows else rows,
                          xyz, ints, events, *packed)  # fmt: skip
            if k < rows or rows >= max_bounces:
                break
            rows = min(max_bounces, rows * GROWTH)
            if spare is not None:
                spare.append(out)
        # One copy of each array, its rows laid out by the tracer (p0, v0, the points,
        # the directions; the hits, the faces): a Path holds its events alone, as views
        # of its own two arrays, and the rows go back to the spares.
        a = xyz[: 2 + 2 * k].copy() if dtype == FLOAT64 else xyz[: 2 + 2 * k].astype(dtype)
        b = ints[: 2 * k].copy()
        names = _event_names(events.tobytes()[:k])
        if spare is not None:
            spare.append(out)
        elif rows <= SPARE_ROWS:
            self._spare[rows] = [out]
        return Path(a[0], a[1], a[2 : 2 + k], a[2 + k :], b[:k], names, b[k:], light)

    # === The tracer: every ray in lockstep, the finished ones dropped === #

    def _run(self, o, d, max_bounces, glass=None, ids=None, seed=-1):
        """The events of rays o, d as records (idx, points, directions, objects,
        events, faces), yielded bounce after bounce; `glass` rows (default: the scene's at
        DEFAULT_WAVELENGTH), ray numbers `ids` and `seed` (-1: fresnel="refract")
        as in the module."""
        if glass is None:
            glass = self._glass_rows(None)
        idx = np.arange(len(o))
        left = Left.start(o)  # where each ray's last event was, and what it left
        exclude = self.spawn == "exclude"
        backed = np.zeros(len(o), dtype=o.dtype)  # how far each origin was backed up
        # Glass rows per ray, or one for all; no glass at all: no refraction.
        per_ray = len(glass) > 1
        has_glass = bool(np.isfinite(glass).any())
        # Every live ray has had exactly k events: k is its event counter for sampling.
        for k in range(max_bounces):
            if not len(idx):
                break
            hit, obj, o, point, n_out, face = self._step(o, d, left)
            if not hit.all():
                idx, d, backed = idx[hit], d[hit], backed[hit]
                if not len(idx):
                    break
            index = (glass[idx, obj] if per_ray else glass[0, obj]) if has_glass else None
            v1, event, n, split = self._bend(d, n_out, index)
            if seed >= 0 and split.any():
                # Fresnel's R as a probability: reflect where the ray's u < R.
                from .engine import kernels

                at = np.flatnonzero(split)
                _, R = _fresnel(d[at], n_out[at], index[at])
                # (the seed as a Python int: numpy int64 scalars warn as the hash wraps)
                back = at[kernels.uniform_array(int(seed), ids[idx[at]], k) < R]
                v1[back] = reflect_unit(d[back], n[back])
                event[back] = REFLECT
            yield idx, point, v1, obj, event, face
            backing = self._backing(point, max_abs(o)) if exclude else None
            left = Left.after(obj, face, o, d, point, n_out, v1, backed, backing)
            o = self._spawn(point, d, v1, n, left.o1)
            d, backed = v1, (backing if exclude else backed)

    def _nearest(self, o, d, left):
        """(t, obj): each ray's nearest hit over every group (obj -1: none), the
        rays as in `_step`; the first group of equal t wins, as in the engine."""
        t = np.full(len(o), np.inf, dtype=o.dtype)
        obj = np.full(len(o), -1)
        own = self._local[left.last] if self.spawn == "exclude" else None
        t_min = self.t_min if self.spawn == "t_min" else 0
        for g in self._groups:
            tg, jg = g.nearest(o, d, own, left, t_min)
            closer = tg < t
            t[closer], obj[closer] = tg[closer], g.index[jg[closer]]
        return t, obj

    def _numpy_first_chunk(self, o, d):
        """`first_hits`' (t, hits, faces) of rays o, d by the numpy kernels."""
        t, obj = self._nearest(o, d, Left.start(o))
        faces = np.full(len(o), -1)
        for g in self._groups:
            if g.kind.kind == "mesh":
                mine = np.isin(obj, g.index)
                args = (o[mine], d[mine], t[mine], g.arrays(o.dtype), self._local[obj[mine]])
                faces[mine] = g.kind.faces_hit(*args, g.method)
        return t, obj, faces

    def _step(self, o, d, left):
        """Each ray's next surface: (hit, obj, o, point, n_out, face).

        The rays run from o along d, having just left what `left` (a `Left`)
        says: the object left (-1: none) and the point p1 of that event, with
        what the kinds' `again` needs to meet it again only where it should.
        `hit` (n,) says which met an object; the rest is for those rays only:
        the object, the segment's origin (p1 for a sphere met again at its far
        root, see the module), the hit point, the unit outward normal there and
        the mesh face hit (-1)."""
        t, obj = self._nearest(o, d, left)
        hit = obj >= 0
        if not hit.all():
            o, d, t, obj, left = o[hit], d[hit], t[hit], obj[hit], left.rows(hit)
        again = obj == left.last  # (each ray meets the object it has just left)
        if self.spawn == "exclude":
            # A sphere met again (at its far root) was measured from p1.
            back = again & self._again_from_p1[obj]
            if back.any():
                o = np.where(back[:, None], left.p1, o)
        # Hit point and outward normal, group by group.
        point, n_out = np.empty_like(o), np.empty_like(o)
        face = np.full(len(o), -1)
        for g in self._groups:
            mine = np.isin(obj, g.index) if len(self._groups) > 1 else slice(None)
            args = (o[mine], d[mine], t[mine], g.arrays(o.dtype), self._local[obj[mine]],
                    g.method)  # fmt: skip
            if g.kind.kind != "mesh":
                point[mine], n_out[mine] = g.kind.surface(*args)
                continue
            # A mesh just left is met again under "exclude" by its own rule (`again`),
            # which the face found must follow too: the mesh is told the face left.
            mesh_left = left.rows(mine)
            if self.spawn == "exclude":
                mesh_left = mesh_left._replace(face=np.where(again[mine], mesh_left.face, -1))
            else:
                mesh_left = None
            point[mine], n_out[mine], face[mine] = g.kind.hits(*args, mesh_left)
        return hit, obj, o, point, n_out, face

    def _bend(self, d, n_out, index):
        """What rays d do at the surface they hit: (v1, event, n, split).

        n is the normal facing each ray; v1 reflects off mirrors and refracts
        into or out of glass (`index` per ray, NaN at a mirror; None: no glass
        here), where Snell's law has no answer it reflects totally (TIR);
        `split` marks the glass rays not totally reflected, where Fresnel's
        equations split the light (v1 is then the refracted way)."""
        n = np.where((dot(d, n_out) > 0)[:, None], -n_out, n_out)  # faces the ray
        v1 = reflect_unit(d, n)
        event = np.full(len(d), REFLECT, dtype=np.int8)
        split = np.zeros(len(d), dtype=bool)
        if index is not None:
            glass = np.isfinite(index)
            if glass.any():
                entering = dot(d[glass], n_out[glass]) < 0
                eta = np.where(entering, 1 / index[glass], index[glass]).astype(d.dtype)
                v1[glass], tir = refraction.snell(d[glass], n[glass], eta)
                event[glass] = np.where(tir, TIR, REFRACT)
                split[glass] = ~tir
        return v1, event, n, split

    def _backing(self, point, o1=None):
        """How far the "exclude" spawn backs the next origin up from `point` (N,), in its
        dtype: a few units in the last place of the scene's coordinates, or of |point|
        or o1 (the largest |coordinate| of the origin the segment to `point` came
        from) where they are larger (p1 = o + t v0 rounds in units of |o| too)."""
        dtype = point.dtype
        scale = np.maximum(max_abs(point), dtype.type(self.extent))
        if o1 is not None:
            scale = np.maximum(scale, o1)
        return SPAWN_ULPS * np.finfo(dtype).eps * scale

    def _spawn(self, point, v0, v1, n, o1=None):
        """The origin of the next segment (see the module's docstring); o1, if
        given, the largest |coordinate| of the origin of the segment that ended at
        `point` (`max_abs`)."""
        if self.spawn == "t_min":
            return point
        dtype = point.dtype
        if self.spawn == "exclude":
            return point - self._backing(point, o1)[:, None] * v0
        # "offset": bound the rounding error of p1 = o + t v0 ...
        u = np.finfo(dtype).eps / 2
        gamma = OFFSET_ULPS * u / (1 - OFFSET_ULPS * u)
        bound = max_abs(point) + dtype.type(self.extent)
        if o1 is not None:
            bound = bound + o1
        error = (gamma * bound).astype(dtype)
        # ... project it onto the normal, step that far to the side v1 leaves into,
        d = error * np.sum(np.abs(n), axis=-1)
        side = np.where(dot(v1, n) > 0, 1, -1).astype(dtype)
        offset = (side * d)[:, None] * n
        po = point + offset
        # ... and round each coordinate one float further from p1.
        away = np.where(offset > 0, np.inf, np.where(offset < 0, -np.inf, po))
        return np.nextafter(po, away.astype(dtype))

    # === Light: glass rows, and what the light does at each event of a Path === #

    def _glass_rows(self, wavelength):
        """(G, M + 1) float64: the index of each object for the rays (see the module):
        one row unless the rays carry their own wavelengths and some glass disperses."""
        if not self._dispersive:
            return self._fixed[None]
        if wavelength is None:
            wavelength = DEFAULT_WAVELENGTH
        wavelength = np.asarray(wavelength, dtype=np.float64)
        rows = np.repeat(self._fixed[None], max(wavelength.size, 1) if wavelength.ndim else 1, 0)
        for j in self._dispersive:
            index = np.asarray(self.objects[j].glass.index(wavelength), dtype=np.float64)
            if index.shape != wavelength.shape or not np.all(np.isfinite(index) & (index > 0)):
                raise _validate.InputError(
                    f"objects[{j}].glass.index(wavelength) must give one finite index > 0 per "
                    f"wavelength, got {index!r}"
                )
            rows[:, j] = index
        return rows

    def _normals(self, hits, faces, points):
        """The unit outward normals (k, 3) float64 of objects `hits` at `points`
        (float64), on mesh faces `faces` (numbered as given): each kind's own."""
        normals = np.empty((len(hits), 3))
        for j in np.unique(hits):
            at = hits == j
            normals[at] = self.objects[j].outward_normals(points[at], faces[at])
        return normals

    def _light(self, path, glass, whole=True):
        """The per-event normals, cosines, R and power of `path` (see `Path`), as a
        dict; `glass` the ray's row of indices; `whole`: all its events are there
        (else the incoming directions are unknown and only the normals are given)."""
        normals = self._normals(path.hits, path.faces, np.asarray(path.points, dtype=np.float64))
        if not whole or not len(path):
            return {"normals": normals}
        v_out = np.asarray(path.directions, dtype=np.float64)
        v_in = np.vstack([np.asarray(path.v0, dtype=np.float64), v_out[:-1]])
        event = np.array([EVENTS.index(e) for e in path.events], dtype=np.int8)
        index = glass[path.hits]
        at = np.isfinite(index)
        R = self._reflectivity[path.hits]
        if at.any():
            cos_i, fresnel = _fresnel(v_in, normals, np.where(at, index, 1.0))
            R = np.where(at, fresnel, R)
        else:  # mirrors only
            cos_i = np.minimum(np.abs(dot(v_in, normals)), 1.0)
        R = np.where(event == TIR, 1.0, R)
        cos_t = np.where(event == REFRACT, np.minimum(np.abs(dot(v_out, normals)), 1.0), np.nan)
        power = np.cumprod(np.where(event == REFRACT, 1 - R, R))
        return {"normals": normals, "cos_i": cos_i, "cos_t": cos_t, "R": R, "power": power}


def _ragged(out, kept, dtype, into=None):
    """The first kept[i] events of each ray of the engine's `out` (`_engine_run`'s,
    scratch: none of it is returned), flat, in `dtype` (`engine.ragged.gather`), and a copy of its
    count. With `into` (a `_Growing` answer), appended to it instead (and None for
    the arrays)."""
    from .engine.ragged import gather

    points, dirs, hits, events, count, faces, src = out
    tails = None if into is None else into.take(int(kept.sum()), len(kept))
    flat = gather(points, dirs, hits, events, faces, kept, dtype, tails, src=src)
    if into is not None:
        return [None] * 4 + [count.copy(), None]  # (no view of into's rows kept)
    return [*flat[:4], count.copy(), flat[4]]


class _Growing:
    """The answer's five flat arrays (points, directions, hits, events, faces) for
    `rays` rays, appended to chunk after chunk, with room kept ahead: an append
    beyond the room reallocates, which may copy every array (the allocator cannot
    always extend one where it lies) and leave a hole where it was. `done()` cuts
    the arrays to the rows taken."""

    def __init__(self, fields, rays):
        self.fields, self.rays, self.used, self.seen = fields, rays, 0, 0

    def take(self, rows, rays):
        """Views of the next `rows` rows of each array: the events of `rays` more rays."""
        need, self.seen = self.used + rows, self.seen + rays
        have = len(self.fields[0])
        if need > have:
            # Room for the rays still to come at this many events a ray, and a quarter.
            ahead = need / self.seen * (self.rays - self.seen)
            _grow(self.fields, need - have + int(1.25 * ahead))
        views = [f[self.used : need] for f in self.fields]
        self.used = need
        return views

    def done(self):
        """The arrays, cut to the rows taken (in place: no view of them remains)."""
        for f in self.fields:
            f.resize((self.used, *f.shape[1:]), refcheck=False)
        return self.fields


# The engine's output goes to scratch rows kept for reuse, chunk after chunk
# and call after call: fresh memory costs a page fault per 4 KiB page first written
# (2.3 us each measured on the course's machine: 35 ns per event slot of 73 bytes),
# and the allocator hands large arrays back to the system when they are freed. A
# set is 19 MB; two are kept, one per thread tracing at once (list.pop and append
# are atomic: no two calls get the same set).
_SCRATCH = []
SCRATCH_SETS = 2


def _scratch_take():
    """A set of CHUNK_SLOTS rows for `Scene._engine_run`: points, directions (rows, 3)
    float64, hits, events (int8), faces, and each ray's count and first row (rows,)."""
    try:
        scratch = _SCRATCH.pop()
        if len(scratch[0]) >= CHUNK_SLOTS:
            return scratch
    except IndexError:
        pass
    return _engine_rows(CHUNK_SLOTS, CHUNK_SLOTS)


def _engine_rows(rows, rays):
    """New event rows, counts and first rows for `Scene._engine_run` (as `_scratch_take`
    gives them)."""
    what = f"{rays} rays with room for {rows // max(rays, 1)} events each"
    return (*_event_arrays(rows, np.float64, what), np.empty(rays, dtype=int),
            np.empty(rays, dtype=np.int64))  # fmt: skip


def _event_arrays(rows, dtype, what=None):
    """[points, directions (rows, 3) in `dtype`, hits, events (int8), faces (rows,)],
    new; with `what` (the rays they are for), checked against the memory first."""
    if what is not None:
        _room(rows * EVENT_BYTES, f"the events of {what}")
    return [
        np.empty((rows, 3), dtype),
        np.empty((rows, 3), dtype),
        np.empty(rows, dtype=int),
        np.empty(rows, dtype=np.int8),
        np.empty(rows, dtype=int),
    ]


def _scratch_give(scratch):
    if len(_SCRATCH) < SCRATCH_SETS:
        _SCRATCH.append(scratch)


# Bytes per event row: point and direction (float64), hit and face (int64), event (int8).
EVENT_BYTES = 8 * 3 + 8 * 3 + 8 + 8 + 1


def _room(nbytes, what, total=None):
    """MemoryError, saying what for, if `nbytes` of new arrays exceed the memory
    available (looked at once they, or the `total` they grow arrays to, reach
    CHECKED_BYTES; where MEMINFO tells): rays trapped between mirrors keep every
    event, and an allocation larger than the memory may be granted, the process
    then killed as it writes to it."""
    if max(nbytes, total or 0) < CHECKED_BYTES:
        return
    try:
        with open(MEMINFO) as fh:
            free = next(
                int(line.split()[1]) * 1024 for line in fh if line.startswith("MemAvailable")
            )
    except (OSError, StopIteration, ValueError, IndexError):
        return
    if nbytes > free:
        raise MemoryError(
            f"{what} need {nbytes / 2**30:.1f} GiB, more than the {free / 2**30:.1f} GiB of memory "
            "available: trace them with keep='last', or with trace_chunks, or with a smaller "
            "max_bounces"
        )


@functools.lru_cache(maxsize=4096)
def _event_names(codes):
    """The events' names of one ray, from the bytes of its int8 codes (cached: a
    few sequences of events recur across the rays of a scene)."""
    return tuple(EVENTS[e] for e in codes)


def _one_ray_rows(rows):
    """Output rows for one ray (`engine.tracer.trace_one`): p0, v0, the points and
    the directions (2 + 2 rows, 3), the hits then the faces (2 rows,), the events (rows,)."""
    xyz, ints = np.empty((2 + 2 * rows, 3)), np.empty(2 * rows, dtype=int)
    return xyz, ints, np.empty(rows, dtype=np.int8)


def _grow(flat, rows):
    """Grow each array of `flat` in place by `rows` rows (checked against the memory).

    numpy's resize reallocates: a large mapped array only maps more pages, a smaller
    one may be copied. No view of the arrays may exist then (refcheck=False skips
    numpy's check, which a list holding them would fail)."""
    row = sum(f.itemsize * int(np.prod(f.shape[1:])) for f in flat)  # bytes a row
    _room(rows * row, f"the events of these rays ({len(flat[0]) + rows} in all)",
          (len(flat[0]) + rows) * row)  # fmt: skip
    for f in flat:
        f.resize((len(f) + rows, *f.shape[1:]), refcheck=False)


def _backend(backend):
    if backend not in BACKENDS:
        raise _validate.InputError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        backend = os.environ.get("LESSON_BACKEND") or "auto"
        if backend not in BACKENDS:
            raise _validate.InputError(
                f"the environment variable LESSON_BACKEND must be one of {BACKENDS}, "
                f"got {backend!r}"
            )
    if backend == "auto":
        return "numba" if _numba_available() else "numpy"
    if backend == "numba" and not _numba_available():
        raise _validate.InputError('backend="numba" needs numba: pip install "lesson[fast]"')
    return backend


@functools.cache
def _numba_available():
    """Whether numba can be imported (found, not imported: `import lesson` stays light);
    LESSON_NUMBA=0 says no, as for the engine's kernels."""
    if os.environ.get("LESSON_NUMBA", "") == "0":
        return False
    try:
        return importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):
        return False


def _keep(keep):
    if keep not in KEEP:
        raise _validate.InputError(f"keep must be one of {KEEP}, got {keep!r}")
    return keep


def _bounces(max_bounces):
    n = _count(max_bounces, "max_bounces")
    if n > MAX_BOUNCES:
        raise _validate.InputError(
            f"max_bounces must be at most {MAX_BOUNCES} (MAX_BOUNCES), got {max_bounces!r}: "
            "a ray trapped between mirrors runs to it, and its events are kept"
        )
    return n


def _count(value, name):
    if type(value) is int and value >= 0:  # the usual case, first
        return value
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise _validate.InputError(f"{name} must be an integer >= 0, got {value!r}")
    return int(value)


def _one_ray(p0, v0, many):
    """(p0, v0): one ray checked, v0 unit."""
    ray = _validate.plain_ray(p0, v0)
    if ray is not None:
        return ray[0]
    p0 = _validate.vectors(p0, "p0")
    v0 = _validate.directions(v0, "v0", dtype=p0.dtype)
    if p0.shape != (3,) or v0.shape != (3,):
        # Not one_ray: the message must point to the method for arrays of rays.
        raise _validate.InputError(
            f"p0 and v0 must each have shape (3,), got {p0.shape} and {v0.shape}; "
            f"use {many} for arrays of rays"
        )
    return p0, v0


def _wavelengths(wavelength, n):
    """None, one wavelength (a float) or n of them ((n,) float64), in nm, checked."""
    if wavelength is None:
        return None
    w = _validate.real_array(wavelength, "wavelength", np.float64, "a number of nm or one per ray")
    if w.ndim and w.shape != (n,):
        raise _validate.InputError(
            f"wavelength must be one number or one per ray, shape ({n},), got shape {w.shape}"
        )
    bad = ~(np.isfinite(w) & (w > 0))
    if np.any(bad):
        raise _validate.InputError(
            f"wavelength must be finite and > 0 (nm), got {float(w[bad].flat[0])}"
        )
    return float(w) if not w.ndim else w


def _seed(fresnel, seed):
    """The seed of sampled splitting as an int, -1 for fresnel="refract"; None draws one."""
    if seed is None and fresnel == "refract":  # the usual case, first
        return -1
    if fresnel not in FRESNEL:
        raise _validate.InputError(f"fresnel must be one of {FRESNEL}, got {fresnel!r}")
    if seed is not None and (
        isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63
    ):
        raise _validate.InputError(
            f"seed must be an integer from 0 to 2**63 - 1, or None, got {seed!r}"
        )
    if fresnel == "refract":
        return -1
    return int(np.random.default_rng().integers(2**63)) if seed is None else int(seed)


# === One group per kind and method: its objects as stacked arrays === #


class _Group:
    """The objects of one kind (a class of `lesson.tracer.kinds`) and one method."""

    def __init__(self, kind, objects, index, method):
        self.kind, self.index, self.method = kind, np.array(index), method
        self._arrays = kind.stack([objects[k] for k in index])
        self._cache = {}
        # member[k]: object k is in this group (the extra last entry: "no object").
        self.member = np.zeros(len(objects) + 1, dtype=bool)
        self.member[self.index] = True

    def arrays(self, dtype):
        """The group's parameters in the rays' dtype (float32 rays stay float32)."""
        if dtype not in self._cache:
            self._cache[dtype] = tuple(a.astype(dtype) for a in self._arrays)
        return self._cache[dtype]

    def nearest(self, o, d, own, left, t_min):
        """(t, j): each ray's nearest hit in this group, j its index in the group.

        `own` (spawn "exclude"): each ray's index into the group of the object
        it just left; `left` (a `Left`) where each ray's last event was (p1, its
        origin before `_spawn`) and what it left there."""
        arrays = self.arrays(o.dtype)
        t = self.kind.first_root(o[:, None], d[:, None], arrays, self.method, t_min)
        if own is not None:
            # Keep `own` only for rays that left an object of this group: that
            # object is met again only where its kind says (a flat one never).
            rows = np.flatnonzero(self.member[left.last] & (own >= 0))
            if len(rows):
                cols = own[rows]
                t[rows, cols] = self.kind.again(left.rows(rows), d[rows], arrays, cols,
                                                self.method, o[rows])  # fmt: skip
        j = np.argmin(t, axis=1)
        return t[np.arange(len(t)), j], j


def _kind_names():
    names = sorted(cls.__name__ for cls in KINDS.values())
    return f"{', '.join(names[:-1])} or {names[-1]}"
