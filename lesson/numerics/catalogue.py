"""The stiff and extreme cases: where each textbook formula breaks, and why.

Three lists, and the refraction cases in a list of their own
(`refraction_cases()`, `lesson.numerics.refractions`):

CASES  one ray against one surface, each a `Case` of one kind of surface:
       what it is, why it is hard, and its exact answer, with the float64
       inputs of the kernel. The exact answer stated here in words is
       checked against `lesson.numerics.reference` (exact rationals / mpmath, from the
       binary values of the inputs) by the tests.
SEAMS  meshes whose triangles share edges or a vertex (coplanar and folded),
       with rays aimed at the shared edge or vertex: every ray must hit one
       of the triangles (zero leaks).
PATHS  long bounce sequences through whole scenes, with the physics each
       must keep (a function of `lesson.numerics.invariants`).

`print(lines())` gives the catalogue one line a case. The inputs are float64;
`Case.cast(dtype)` gives them in another dtype (the reference must then be
recomputed from the cast values, which are a slightly different problem).
"""

from dataclasses import dataclass, field

import numpy as np

from ..tracer import exercises
from ..tracer.kinds import Plane, Sphere, Triangle
from . import invariants
from .refractions import CRITICAL, RefractionCase, _rotation, refraction_cases  # noqa: F401


@dataclass(frozen=True)
class Case:
    """One stiff case of one ray at one surface: `surface` is its kind, a class of
    `lesson.tracer.kinds`, and `inputs` are named as that kind's `case_t` reads them."""

    name: str
    surface: type
    what: str
    why: str
    answer: str
    inputs: dict = field(repr=False)
    hit: bool = True  # the exact decision: hit

    # A method's error must be within max(cond, tolerance * eps) where the
    # decision is stable (tests/test_robustness.py).
    tolerance = 8

    @property
    def kind(self):
        """The name of the case's kind of surface."""
        return self.surface.kind

    @property
    def subject(self):
        """What the report measures: the kind, with its methods and kernels."""
        return self.surface

    def cast(self, dtype):
        """The inputs as arrays of `dtype`."""
        return {k: np.asarray(v, dtype=dtype) for k, v in self.inputs.items()}

    def line(self):
        """what | why it is hard | the exact answer."""
        return f"{self.name:<22} {self.what} | {self.why} | {self.answer}"


def _sphere_cases():
    far = np.array([0.0, 0.0, 1e8])
    return [
        Case(
            "far-small",
            Sphere,
            "r = 1 at distance 1e8, ray 0.6 off the axis",
            "b^2 and 4ac are both ~4e16 and differ by 2.56: b^2 - 4ac loses all its digits",
            "hit, t = 1e8 - 0.8",
            {"p0": [0.6, 0.0, 0.0], "v0": [0.0, 0.0, 1.0], "center": far, "r": 1.0},
        ),
        Case(
            "far-tiny",
            Sphere,
            "r = 1e-6 at distance 1e3, ray 6e-7 off the axis",
            "b^2 ~ 4e6 while the discriminant is ~2.6e-12: below one rounding of b^2",
            "hit, t = 1e3 - 8e-7",
            {"p0": [0.0, 6e-7, 0.0], "v0": [1.0, 0.0, 0.0], "center": [1e3, 0.0, 0.0], "r": 1e-6},
        ),
        Case(
            "huge-outside",
            Sphere,
            "r = 1e8, eye 1e-3 outside it, oblique ray",
            "c = |f|^2 - r^2 cancels (1e16 - 1e16) and -b + sqrt(disc) cancels too",
            "hit, t = 1e-3 / 0.8 = 1.25e-3 (to the binary inputs)",
            {
                "p0": [0.0, 0.0, -(1e8 + 1e-3)],
                "v0": [0.6, 0.0, 0.8],
                "center": [0.0, 0.0, 0.0],
                "r": 1e8,
            },
        ),
        Case(
            "tangent-hit",
            Sphere,
            "ray 2^-40 inside the tangent line of the unit sphere",
            "the discriminant ~ 8 * 2^-40 is a small difference of O(1) terms, and t depends on "
            "it through a square root",
            "hit, t = 5 - sqrt(1 - y^2) = 5 - 1.3e-6",
            {
                "p0": [-5.0, 1 - 2.0**-40, 0.0],
                "v0": [1.0, 0.0, 0.0],
                "center": [0.0, 0.0, 0.0],
                "r": 1.0,
            },
        ),
        Case(
            "tangent-miss",
            Sphere,
            "ray 2^-40 outside the tangent line of the unit sphere",
            "the same small discriminant, negative: a rounding error makes a phantom hit",
            "miss",
            {
                "p0": [-5.0, 1 + 2.0**-40, 0.0],
                "v0": [1.0, 0.0, 0.0],
                "center": [0.0, 0.0, 0.0],
                "r": 1.0,
            },
            hit=False,
        ),
        Case(
            "short-v0",
            Sphere,
            "unit sphere, |v0| = 1e-4",
            "a = 1e-8: t is measured in units of v0 and must come out as 42000",
            "hit, t = 4.2 / 1e-4 = 42000",
            {"p0": [-5.0, 0.6, 0.0], "v0": [1e-4, 0.0, 0.0], "center": [0.0, 0.0, 0.0], "r": 1.0},
        ),
        Case(
            "long-v0",
            Sphere,
            "unit sphere, |v0| = 1e4",
            "a = 1e8 and b ~ 1e5: the scale must cancel out of t exactly",
            "hit, t = 4.2 / 1e4 = 4.2e-4",
            {"p0": [-5.0, 0.6, 0.0], "v0": [1e4, 0.0, 0.0], "center": [0.0, 0.0, 0.0], "r": 1.0},
        ),
        Case(
            "inside",
            Sphere,
            "ray from inside the sphere of radius 2",
            "t1 < 0 < t2: the far root is the hit, and c0 / q must pick it",
            "hit, t = the far root",
            {"p0": [0.1, 0.2, 0.3], "v0": [0.48, -0.6, 0.64], "center": [0.0, 0.0, 0.0], "r": 2.0},
        ),
        Case(
            "translated-1e7",
            Sphere,
            "unit sphere and eye translated by 1e7",
            "the coordinates carry 1e7, the geometry is O(1): 7 of 16 digits are spent on the "
            "translation",
            "hit, t = 4.2 - 2.8e-10 (1e7 + 0.6 rounds to 1e7 + 0.6 - 2.8e-10)",
            {
                "p0": [1e7 - 5, 1e7 + 0.6, 1e7],
                "v0": [1.0, 0.0, 0.0],
                "center": [1e7, 1e7, 1e7],
                "r": 1.0,
            },
        ),
    ]


def _triangle_cases():
    q = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    ex4 = [[float(x) for x in q] for q in exercises.TRIANGLE]
    shift = 1e7
    s = 2.0**-30
    return [
        Case(
            "tiny",
            Triangle,
            "right triangle with legs 1e-4",
            "det ~ 1e-8 is below Moeller-Trumbore's absolute EPSILON = 1e-6",
            "hit, t = 1",
            {
                "p0": [2.5e-5, 2.5e-5, 1.0],
                "v0": [0.0, 0.0, -1.0],
                "q1": [0.0, 0.0, 0.0],
                "q2": [1e-4, 0.0, 0.0],
                "q3": [0.0, 1e-4, 0.0],
            },
        ),
        Case(
            "sliver",
            Triangle,
            "sliver 1 long and 1e-9 tall, oblique ray at its middle",
            "the edge functions are differences of nearly equal products",
            "hit, t = 1",
            {
                "p0": [0.2, -0.2 + 2.5e-10, 1.0],
                "v0": [0.3, 0.2, -1.0],
                "q1": [0.0, 0.0, 0.0],
                "q2": [1.0, 0.0, 0.0],
                "q3": [0.5, 1e-9, 0.0],
            },
        ),
        Case(
            "near-parallel",
            Triangle,
            "ray at 1e-8 rad to the triangle's plane",
            "det ~ 1e-8 and t ~ 1.5: the hit point moves 1e8 times as far as the ray tilts",
            "hit, t = 1.5 at (0.5, 0.25, 0)",
            {
                "p0": [-1.0, 0.25, 1.5e-8],
                "v0": [1.0, 0.0, -1e-8],
                "q1": q[0],
                "q2": q[1],
                "q3": q[2],
            },
        ),
        Case(
            "scaled-2^-30",
            Triangle,
            "exercise 4's first triangle and ray scaled by 2^-30",
            "scaling by a power of two is exact, so t must scale exactly; det scales by 2^-60 "
            "and falls below EPSILON",
            "hit, t = 2^-30 * 32/65 (exercise 4's first t, 32/65)",
            {
                "p0": [s, 0.0, -2 * s],
                "v0": [1.0, 1.0, 5.0],
                "q1": [s * x for x in ex4[0]],
                "q2": [s * x for x in ex4[1]],
                "q3": [s * x for x in ex4[2]],
            },
        ),
        Case(
            "long-v0",
            Triangle,
            "unit triangle, |v0| = 1e4, oblique",
            "t in units of v0 is ~1e-4; nothing may depend on |v0|",
            "hit, t = 1e-4",
            {"p0": [0.2, 0.3, 1.0], "v0": [1e3, -2e3, -1e4], "q1": q[0], "q2": q[1], "q3": q[2]},
        ),
        Case(
            "translated-1e7",
            Triangle,
            "exercise 4's first bounce translated by 1e7",
            "edges are differences of ~1e7 coordinates: the translation costs 7 digits",
            "hit, t = 32/65, exercise 4's first hit",
            {
                "p0": [shift + 1, shift, shift - 2],
                "v0": [1.0, 1.0, 5.0],
                "q1": [shift + x for x in ex4[0]],
                "q2": [shift + x for x in ex4[1]],
                "q3": [shift + x for x in ex4[2]],
            },
        ),
    ]


def _plane_cases():
    n = np.array([0.3, -0.5, 0.8]) / np.sqrt(0.98)
    u = np.cross(n, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    a = np.array([1.234567e8, -2.345678e8, 3.456789e8])
    return [
        Case(
            "far-plane-eye-near",
            Plane,
            "plane through a ~ 4.3e8 from the origin, eye 1e-3 off it",
            "a . n and p0 . n are ~4e8 and differ by 1e-3: their difference keeps 4 digits",
            "hit, t = 1e-3 / cos = 1.25e-3 (to the binary inputs)",
            {"p0": a + 1e-3 * n, "v0": -0.8 * n + 0.6 * u, "a": a, "n": n},
        ),
        Case(
            "grazing-plane",
            Plane,
            "ray at 1e-12 rad to the plane z = 0, eye at height 1",
            "v0 . n = 1e-12: t = 1e12 is sensitive to every bit of v0",
            "hit, t = 1e12",
            {
                "p0": [0.0, 0.0, 1.0],
                "v0": [1.0, 0.0, -1e-12],
                "a": [0.0, 0.0, 0.0],
                "n": [0.0, 0.0, 1.0],
            },
        ),
        Case(
            "translated-1e7",
            Plane,
            "exercise 1's plane and eye translated by 1e7",
            "a - p0 is exact (Sterbenz) but a . n - p0 . n rounds twice at 1e7",
            "hit, t = 2 in units of v0 = (1, 0, -1)",
            {
                "p0": [1e7, 1e7, 1e7 + 2],
                "v0": [1.0, 0.0, -1.0],
                "a": [1e7, 1e7, 1e7],
                "n": [0.0, 0.0, 1.0],
            },
        ),
    ]


# === Meshes with shared edges and vertices === #


@dataclass(frozen=True)
class Seam:
    """Triangles (k, 3, 3) sharing an edge or vertex, and the points rays aim at."""

    name: str
    what: str
    why: str
    triangles: np.ndarray
    ends: np.ndarray  # (2, 3): aim at points of this segment (equal ends: a vertex)
    folded: bool

    def rays(self, count, seed=0, dtype=np.float64):
        """`count` rays aimed at the seam from the side that sees every triangle's front.

        Aim points p = e0 + s (e1 - e0), s uniform in (0.05, 0.95), are rounded
        to floats: they lie within a rounding of the seam, where the
        triangles' edge tests are the closest calls.
        """
        rng = np.random.default_rng(seed)
        e0, e1 = self.ends
        s = rng.uniform(0.05, 0.95, size=(count, 1))
        aim = e0 + s * (e1 - e0)
        # Directions against the mean normal, spread so that each still sees
        # every triangle from the same side (for the folded ones: both faces).
        normals = np.cross(
            self.triangles[:, 1] - self.triangles[:, 0], self.triangles[:, 2] - self.triangles[:, 0]
        )
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        mean = normals.mean(axis=0)
        mean /= np.linalg.norm(mean)
        spread = 0.3 if self.folded else 0.9
        v0 = -mean + spread * rng.uniform(-1, 1, size=(count, 3))
        keep = np.all(v0 @ normals.T < -0.05, axis=1)
        v0, aim = v0[keep], aim[keep]
        p0 = aim - 3.0 * v0
        return p0.astype(dtype), v0.astype(dtype)


def _seams():
    rot = _rotation(7)
    off = np.array([0.3, -0.7, 1.1])

    def place(points):
        return np.asarray(points, dtype=float) @ rot.T + off

    square = place([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    roof = place(
        [[0, 0, 0], [1, 0, 0], [1, 0.5, 0.4], [0, 0.5, 0.4], [1, -0.5, 0.4], [0, -0.5, 0.4]]
    )
    ring = [[np.cos(a), np.sin(a), 0] for a in np.linspace(0, 2 * np.pi, 7)[:-1]]
    fan = place([[0, 0, 0]] + ring)
    pyramid = place(
        [[0, 0, 0.5]] + [[np.cos(a), np.sin(a), 0] for a in np.linspace(0, 2 * np.pi, 5)[:-1] + 0.3]
    )
    # An edge from near the origin to ~100 away: q1 + (q2 - q1) is not q2 in
    # floats, so a kernel that rebuilds vertices from edges leaks here.
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=3) * 1e-3, rng.normal(size=3) * 100
    w = np.cross(b - a, rng.normal(size=3))
    w *= 50 / np.linalg.norm(w)
    z = np.cross(b - a, w)
    z *= 5 / np.linalg.norm(z)
    c, d = (a + b) / 2 + w + z, (a + b) / 2 - w + z
    return [
        Seam(
            "mixed-scale-edge",
            "a folded edge from 1e-3 to 100 from the origin",
            "rebuilt as q1 + (q2 - q1) a shared vertex rounds differently in each triangle",
            np.array([[a, b, c], [b, a, d]]),
            np.array([a, b]),
            folded=True,
        ),
        Seam(
            "coplanar-edge",
            "a square cut along its diagonal, rotated into general position",
            "both triangles test the diagonal with their own rounding",
            np.array([[square[0], square[1], square[2]], [square[0], square[2], square[3]]]),
            np.array([square[0], square[2]]),
            folded=False,
        ),
        Seam(
            "folded-edge",
            "two faces of a roof meeting at the ridge (valley side up)",
            "the two planes meet at an angle: each edge test sees the ridge differently",
            np.array([[roof[0], roof[1], roof[2]], [roof[0], roof[4], roof[1]]]),
            np.array([roof[0], roof[1]]),
            folded=True,
        ),
        Seam(
            "coplanar-vertex",
            "six triangles of a hexagon sharing its centre",
            "a ray at the centre is on two edges of each of six triangles",
            np.array([[fan[0], fan[1 + k], fan[1 + (k + 1) % 6]] for k in range(6)]),
            np.array([fan[0], fan[0]]),
            folded=False,
        ),
        Seam(
            "folded-vertex",
            "the four faces of a pyramid sharing its apex",
            "the apex is a vertex of four triangles in four planes",
            np.array([[pyramid[0], pyramid[1 + k], pyramid[1 + (k + 1) % 4]] for k in range(4)]),
            np.array([pyramid[0], pyramid[0]]),
            folded=True,
        ),
    ]


# === Long bounce sequences === #


@dataclass(frozen=True)
class PathCase:
    """A scene, rays into it, and the number of bounces each must make."""

    name: str
    what: str
    why: str
    answer: str
    objects: list = field(repr=False)
    p0: np.ndarray = field(repr=False)
    v0: np.ndarray = field(repr=False)
    bounces: int = 0
    # What the path must keep: a function of `lesson.numerics.invariants`, and
    # its limits (in rounding units of the dtype).
    invariant: object = field(default=None, repr=False)
    tolerance: dict = field(default_factory=dict, repr=False)


def corner_cube(seed=3, size=1.0, offset=(2.0, -1.0, 0.5)):
    """Three mutually perpendicular square mirrors (two triangles each), rotated.

    Returns (triangles, rot, corner): the six Triangle objects, the rotation
    and the corner point. The open side faces rot @ (1, 1, 1).
    """
    rot = _rotation(seed)
    corner = np.asarray(offset, dtype=float)
    e = np.eye(3) * size
    tris = []
    for i, j in ((0, 1), (1, 2), (2, 0)):
        a, b = e[i], e[j]
        quad = [np.zeros(3), a, a + b, b]
        for t in ((0, 1, 2), (0, 2, 3)):
            tris.append(Triangle(*(rot @ quad[k] + corner for k in t)))
    return tris, rot, corner


def corner_rays(count, seed=0, seams=True):
    """Rays into the corner cube: random ones, and (seams=True) ones aimed at its seams.

    The seams: the three fold edges between faces, the three face diagonals
    shared by a face's two triangles, and the corner vertex itself.
    """
    tris, rot, corner = corner_cube()
    rng = np.random.default_rng(seed)
    axis = rot @ (np.ones(3) / np.sqrt(3))
    # Local aim points on the three faces, within the part of each face whose
    # rays return after three reflections (coordinates below ~0.4).
    k = count // 2 if seams else count
    local = rng.uniform(0.0, 0.4, size=(k, 3))
    local[np.arange(k), rng.integers(0, 3, k)] = 0.0
    aims = [local]
    if seams:
        m = count - k
        s = rng.uniform(0.02, 0.4, size=(m, 1))
        which = rng.integers(0, 7, m)
        seam_dirs = np.array(
            [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, 1, 1], [1, 0, 1], [0, 0, 0]],
            dtype=float,
        )
        aims.append(s * seam_dirs[which])
    local_aim = np.vstack(aims)
    v0 = -axis + 0.25 * rng.uniform(-1, 1, size=(len(local_aim), 3))
    v0 /= np.linalg.norm(v0, axis=1)[:, None]
    # Keep the rays whose exact path meets all three faces inside the squares:
    # unfolded, the path crosses each plane x_k = 0 once, at t_k = -a_k / d_k,
    # and the other two coordinates there must lie within the face.
    d = v0 @ rot
    t = -local_aim / d
    at = np.abs(local_aim[:, None, :] + t[:, :, None] * d[:, None, :])
    inside = np.all((at < 0.95) | np.eye(3, dtype=bool), axis=(1, 2))
    aim = local_aim[inside] @ rot.T + corner
    return aim - 2.0 * v0[inside], v0[inside]


def _paths(quick=False):
    n_bounce = 1000
    rng = np.random.default_rng(11)
    c, r = np.array([0.3, -0.2, 0.1]), 2.0
    p0s = c + rng.uniform(-1, 1, size=(4, 3))
    v0s = rng.normal(size=(4, 3))
    v0s /= np.linalg.norm(v0s, axis=1)[:, None]
    n = np.array([1.0, 2.0, 2.0]) / 3
    u = np.array([2.0, -1.0, 0.0]) / np.sqrt(5)
    a1, a2 = np.array([5.0, -3.0, 7.0]), np.array([5.0, -3.0, 7.0]) + n
    mp0 = a1 + 0.5 * n + rng.uniform(-1, 1, size=(4, 1)) * u
    mv0 = n + 1e-3 * rng.uniform(-1, 1, size=(4, 1)) * u
    mv0 /= np.linalg.norm(mv0, axis=1)[:, None]
    tris, _, _ = corner_cube()
    cp0, cv0 = corner_rays(200 if quick else 2000)
    ex4 = exercises.TRIANGLES
    shift = 1e7
    # Exercise 4's ray and rays around it: each has its own exact path.
    ex_v0 = np.array([1.0, 1.0, 5.0]) + np.vstack(
        [np.zeros(3), 0.05 * rng.uniform(-1, 1, size=(20 if quick else 100, 3))]
    )
    return [
        PathCase(
            "mirror-sphere-1000",
            "1000 reflections inside a mirror sphere (r = 2)",
            "each ray leaves the sphere's inner wall and must meet it again only at the "
            "far root; errors in the angle add up bounce after bounce",
            "1000 hits, every one on the sphere, the angle to the normal the same at each",
            [Sphere(c, r)],
            p0s,
            v0s,
            n_bounce,
            invariants.on_sphere,
            # angle_drift: 1000 bounces * SPAWN_ULPS 16 * ~2.3 (the scene's
            # size) * 3 for the geometry (checked by the tests)
            {"off_surface": 64, "angle_drift": 1e5},
        ),
        PathCase(
            "parallel-mirrors-1000",
            "1000 bounces between two parallel mirror planes 1 apart",
            "the ray is almost normal to both: each new origin sits on a plane that the "
            "rounded origin may be behind",
            "1000 hits alternating between the two planes",
            [Plane(a1, n), Plane(a2, n)],
            mp0,
            mv0,
            n_bounce,
            invariants.alternating,
        ),
        PathCase(
            "corner-cube",
            "rays into a corner-cube reflector of six triangles, rotated, "
            "half of them aimed at its seams and corner",
            "seams between triangles (coplanar and folded), hits at t ~ 0 next to the "
            "corner, three mirrors meeting at one point",
            "every ray leaves anti-parallel to how it came (v_out = -v0)",
            tris,
            cp0,
            cv0,
            10,
            invariants.returned,
            {"return": 1e3},
        ),
        PathCase(
            "exercise4-translated-1e7",
            "exercise 4 with the whole scene translated by 1e7",
            "coordinates ~1e7 carry the geometry in their last 9 digits; t_min = 1e-9 is "
            "below the rounding of a hit point (~2e-9)",
            "the exact hit sequence (exercise 4's ray: [0, 1, 0, 1]), points = the "
            "untranslated ones + 1e7",
            [Triangle(*(np.add(q, shift) for q in t)) for t in ex4],
            np.tile([1 + shift, shift, shift - 2], (len(ex_v0), 1)),
            ex_v0,
            100,
            invariants.exact_paths,
        ),
    ]


CASES = _sphere_cases() + _triangle_cases() + _plane_cases()
SEAMS = _seams()


def all_cases():
    """Every one-ray case: surfaces, then refraction."""
    return CASES + refraction_cases()


def paths(quick=False):
    """The long bounce sequences (`quick`: fewer corner-cube rays)."""
    return _paths(quick)


def lines():
    """The catalogue, one line a case: name, what | why it is hard | exact answer."""
    out = [c.line() for c in all_cases()]
    out += [f"{s.name:<22} {s.what} | {s.why} | every ray hits: zero leaks" for s in SEAMS]
    out += [f"{p.name:<22} {p.what} | {p.why} | {p.answer}" for p in paths(quick=True)]
    return "\n".join(out)
