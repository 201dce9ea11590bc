"""The library over the whole float range: hits that are representable are found.

Squares of coordinates overflow from ~1e154 (1e19 in float32) and underflow
below ~1e-154, and the triangle's determinants are cubes; the kernels work in
a frame scaled by a power of two (`lesson._vec`). Every case here is built at
scale 2**k times a fixed problem, so the exact answer is known (from
`lesson.numerics.reference`, or 2**k times the k = 0 answer), and compared to a few
units in the last place. Finiteness is asserted first: assert_allclose would
take NaN == NaN for a match.
"""

import numpy as np
import pytest

import lesson
from lesson import _validate, sphere, triangle
from lesson.numerics import reference
from lesson.plane import plane_t
from lesson.tracer import exercises
from lesson.tracer.engine import bvh

# 2**k spans 1e-298 ... 1e298 in float64, 1e-36 ... 1e36 in float32.
SCALES = {
    np.float64: [-990, -800, -600, -333, -170, -1, 0, 1, 170, 333, 600, 800, 990],
    np.float32: [-120, -80, -45, -1, 0, 1, 45, 80, 120],
}
CASES = [(dt, k) for dt, ks in SCALES.items() for k in ks]
IDS = [f"{dt.__name__}-2^{k}" for dt, k in CASES]
ULPS = 4


def eps(dtype):
    return float(np.finfo(dtype).eps)


def assert_close(x, ref, dtype, ulps=ULPS):
    """x finite and within `ulps` rounding units (relative) of the exact ref."""
    x = np.asarray(x, dtype=float)
    assert np.all(np.isfinite(x)), x
    err = reference.relative_error(x, ref)
    assert err <= ulps * eps(dtype), f"relative error {err:.3g} > {ulps} ulps"


def arr(x, dtype, k=0):
    return np.ldexp(np.asarray(x, dtype=dtype), k)


# === Spheres === #


def sphere_ray(dtype, k, offset=(0.0, 0.0)):
    """A sphere of radius 1.5 2**k about 2**k (0.25, -0.75, 1.125), a ray from 5 r away along z,
    `offset` (x, y) times r off the line through the centre."""
    r = np.ldexp(dtype(1.5), k)
    center = arr([0.25, -0.75, 1.125], dtype, k)
    p0 = center + np.array([offset[0], offset[1], -5.0], dtype=dtype) * r
    return p0, np.array([0, 0, 1], dtype=dtype), center, r


@pytest.mark.parametrize("dtype, k", CASES, ids=IDS)
@pytest.mark.parametrize("method", sphere.METHODS)
def test_sphere_head_on(dtype, k, method):
    p0, v0, center, r = sphere_ray(dtype, k)
    hit = lesson.intersect_sphere(p0, v0, r, center, method=method)
    assert hit is not None
    # From distance d = 5 r towards the centre: t = d - r = 4 r, exactly.
    assert_close(hit.t, 4 * float(r), dtype)
    assert hit.point.dtype == dtype
    np.testing.assert_array_equal(hit.normal, np.array([0, 0, -1], dtype=dtype))
    t1, t2 = sphere.sphere_roots(p0, v0, center, r, method)
    assert_close(t1, 4 * float(r), dtype)
    assert_close(t2, 6 * float(r), dtype)


@pytest.mark.parametrize("dtype, k", CASES, ids=IDS)
@pytest.mark.parametrize("method", sphere.METHODS)
def test_sphere_off_centre(dtype, k, method):
    p0, v0, center, r = sphere_ray(dtype, k, offset=(0.6, 0.0))
    v0 = _validate.directions(np.array([-0.0625, 0.03125, 1.0], dtype=dtype), "v0")
    ref = reference.sphere(p0, v0, center, r)
    assert ref["hit"]
    hit = lesson.intersect_sphere(p0, v0, r, center, method=method)
    assert hit is not None
    assert_close(hit.t, ref["t"], dtype)
    assert np.all(np.isfinite(hit.normal))
    assert abs(float(np.linalg.norm(hit.normal.astype(float))) - 1) < 4 * eps(dtype)


@pytest.mark.parametrize("dtype, k", CASES, ids=IDS)
def test_sphere_from_inside_and_scene_scale(dtype, k):
    p0, v0, center, r = sphere_ray(dtype, k, offset=(0.0, 0.0))
    p0 = center + np.array([0.25, 0, 0], dtype=dtype) * r
    hit = lesson.Sphere(center.astype(float), float(r)).intersect(p0, v0)
    assert hit is not None
    ref = reference.sphere(p0, v0, center, r)
    assert_close(hit.t, ref["t"], dtype)
    assert hit.normal @ v0 < 0  # the inner wall, facing the ray


@pytest.mark.parametrize(
    "dtype, k, gap",
    [
        (np.float64, 300, -900),
        (np.float64, -300, -600),
        (np.float64, 0, -1000),
        (np.float32, 60, -140),
        (np.float32, 0, -90),
    ],
)
def test_small_sphere_far_away_robust(dtype, k, gap):
    # r / distance ~ 2**gap: r^2 underflows next to |f|^2 even in the scaled frame.
    r = np.ldexp(dtype(1), k + gap)
    center = np.array([0, 0, np.ldexp(3.0, k)], dtype=dtype)
    p0 = np.array([dtype(0.6) * r, 0, 0], dtype=dtype)
    hit = lesson.intersect_sphere(p0, [0, 0, 1], r, center)
    assert hit is not None
    # t = 3 2**k - 0.8 r: the 0.8 r is far below a rounding unit of t.
    assert_close(hit.t, np.ldexp(3.0, k), dtype)
    np.testing.assert_allclose(hit.normal, [0.6, 0, -0.8], atol=4 * eps(dtype))


def test_sphere_whose_offset_overflows():
    # p0 - center = 3e308 overflows, but the hit at t = 1.6e308 is representable.
    p0, center, r = np.array([1.5e308, 0, 0]), np.array([-1.5e308, 0, 0]), 1.4e308
    hit = lesson.intersect_sphere(p0, [-1, 0, 0], r, center)
    assert hit is not None
    assert_close(hit.t, reference.sphere(p0, np.array([-1.0, 0, 0]), center, r)["t"], np.float64)
    np.testing.assert_array_equal(hit.normal, [1, 0, 0])


def test_unrepresentable_hits_raise_range_error():
    # t = 2e308 - 1: a hit, but beyond the float range.
    with pytest.raises(_validate.RangeError, match="float range"):
        lesson.intersect_sphere([0, 0, 1e308], [0, 0, -1], 1, [0, 0, -1e308])
    with pytest.raises(_validate.RangeError, match="float range"):
        lesson.Sphere([0, 0, -1e308], 1).intersect([0, 0, 1e308], [0, 0, -1])
    with pytest.raises(_validate.RangeError, match="float range"):
        lesson.Plane([0, 0, -1e308], [0, 0, 1]).intersect([0, 0, 1e308], [0, 0, -1])
    q = [[-1e308, 1e308, -1e308], [1e308, 1e308, -1e308], [0, -1e308, -1e308]]
    with pytest.raises(_validate.RangeError, match="float range"):
        lesson.intersect_triangle([0, 0, 1e308], [0, 0, -1], *q)
    assert issubclass(_validate.RangeError, lesson.InputError)
    # The vectorised kernels report such a hit as t = +inf (documented).
    t1, t2 = sphere.sphere_roots(
        np.array([0, 0, 1e308]), np.array([0, 0, -1.0]), np.array([0, 0, -1e308]), 1.0
    )
    assert t1 == np.inf and t2 == np.inf
    assert (
        plane_t(
            np.array([0, 0, 1e308]),
            np.array([0, 0, -1.0]),
            np.array([0, 0, -1e308]),
            np.array([0, 0, 1.0]),
        )
        == np.inf
    )


# === Triangles === #

Q = [[0.5, -1.0, 2.0], [3.0, 0.5, 1.5], [-1.0, 2.5, 2.25]]


def triangle_ray(dtype, k):
    q1, q2, q3 = (arr(q, dtype, k) for q in Q)
    aim = q1 + dtype(0.25) * (q2 - q1) + dtype(0.5) * (q3 - q1)
    p0 = aim + arr([0.5, 0.25, 4.0], dtype, k)
    v0 = _validate.directions(aim - p0, "v0")
    return p0, v0, q1, q2, q3


@pytest.mark.parametrize("dtype, k", CASES, ids=IDS)
@pytest.mark.parametrize("method", triangle.METHODS)
def test_triangle_hit(dtype, k, method):
    p0, v0, q1, q2, q3 = triangle_ray(dtype, k)
    ref = reference.triangle(p0, v0, q1, q2, q3)
    assert ref["hit"]
    if method == "moller-trumbore" and k < -3:
        # The paper's absolute epsilon on det loses small triangles (documented).
        assert lesson.intersect_triangle(p0, v0, q1, q2, q3, method=method) is None
        return
    hit = lesson.intersect_triangle(p0, v0, q1, q2, q3, method=method)
    assert hit is not None
    assert_close(hit.t, ref["t"], dtype)
    assert hit.point.dtype == dtype
    np.testing.assert_allclose(hit.barycentric, [0.25, 0.5], rtol=16 * eps(dtype))
    t1 = triangle.triangle_hits(p0, v0, q1, q2, q3, method)[0]
    assert_close(t1, ref["t"], dtype)


@pytest.mark.parametrize("dtype, k", CASES, ids=IDS)
def test_triangle_normal_is_scale_free(dtype, k):
    q = [arr(x, dtype, k) for x in Q]
    n = triangle.triangle_normal(*q)
    assert np.all(np.isfinite(n)) and n.dtype == dtype
    # A power of two changes no digit: the same normal as at k = 0.
    np.testing.assert_array_equal(n, triangle.triangle_normal(*(arr(x, dtype) for x in Q)))
    assert abs(float(np.linalg.norm(n.astype(float))) - 1) < 4 * eps(dtype)
    if dtype == np.float64:
        np.testing.assert_array_equal(lesson.Triangle(*q).normal, n)


@pytest.mark.parametrize("side", [1e-77, 1e-100, 1e-200, 1e-300, 1e103, 1e200, 1e300])
def test_tiny_and_huge_triangles_accepted(side):
    q = [[0, 0, 0], [side, 0, 0], [0, side, 0]]
    tri = lesson.Triangle(*q)
    np.testing.assert_array_equal(tri.normal, [0, 0, 1])
    hit = tri.intersect([side / 4, side / 4, side], [0, 0, -1])
    assert hit is not None
    assert_close(hit.t, side, np.float64)


def test_the_kernels_share_their_constants():
    # (each is kept twice, in lesson.triangle and in the engine's kernels, which do not
    # import it)
    from lesson.tracer.engine import triangle as scalar

    assert scalar.TINY_XY == triangle.TINY_XY == 2.0**-300
    assert scalar.MT_EPSILON == triangle.MT_EPSILON


@pytest.mark.parametrize(
    "distance, side", [(1e280, 3.0), (1e300, 1e-3), (1e20, 1e-290), (1.0, 1e-305), (7e307, 5.0)]
)
def test_small_triangles_far_away_are_hit_by_every_tracer(distance, side):
    # The watertight test scales each triangle's differences q - p0 to its largest
    # |coordinate|, the distance here: the sheared x and y, of the order of side, then
    # lie far below 1 and their products (the edge functions) underflowed to 0 from
    # side / distance ~ 1e-256 on, and the triangle was missed. Aimed at a point inside,
    # off its centre, along an axis and obliquely.
    q = np.array([[-1.0, -1, -1], [1, -1, -1], [0, 1.5, -1]]) * [side, side, distance]
    q[:, 2] -= distance  # the triangle at z = -2 distance, the ray from z = 0 ...
    for target, d in (([0.1, 0.2], [0, 0, -1]), ([-0.3, -0.5], None)):
        aim = np.array([target[0] * side, target[1] * side, -2 * distance])
        p0 = np.array([0.0, 0.0, 0.0]) if d is not None else aim + [side, -side, 2 * distance]
        v0 = np.array(d, float) if d is not None else aim - p0
        # the distance to the aim (the functions make v0 unit), its norm taken scaled
        t_exact = distance * np.linalg.norm((aim - p0) / distance)
        hits = [
            lesson.intersect_triangle(p0, v0, *q),
            lesson.Mesh(q, [[0, 1, 2]]).intersect(p0, v0),
        ]
        for hit in hits:
            assert hit is not None
            assert_close(hit.t, t_exact, np.float64, ulps=8)
        for backend in ("numpy", "numba") if bvh.COMPILED else ("numpy",):
            for obj in (lesson.Triangle(*q), lesson.Mesh(q, [[0, 1, 2]])):
                first = lesson.Scene([obj], backend=backend).first_hits(p0[None], v0[None])
                assert first.hits.tolist() == [0], (backend, type(obj).__name__)
                assert_close(first.t[0], t_exact, np.float64, ulps=8)


@pytest.mark.parametrize("side", [1e-300, 1e-100, 1.0, 1e100, 1e300])
def test_collinear_points_still_refused(side):
    with pytest.raises(lesson.InputError, match="collinear"):
        lesson.Triangle([0, 0, 0], [side, side, 0], [2 * side, 2 * side, 0])


# === Planes and reflection === #


@pytest.mark.parametrize("dtype, k", CASES, ids=IDS)
@pytest.mark.parametrize("j", [-1000, -500, 0, 500, 1000])
def test_plane_scales_exactly(dtype, k, j):
    j = int(np.clip(j, -140, 120)) if dtype == np.float32 else j
    p0, v0 = (
        arr([0.5, -2.0, 3.0], dtype),
        _validate.directions(np.array([0.25, 1, -2], dtype), "v0"),
    )
    n = arr([0.125, -0.5, 1.0], dtype)
    t0 = lesson.intersect_plane(p0, v0, n).t
    hit = lesson.intersect_plane(arr(p0, dtype, k), v0, arr(n, dtype, j))
    assert hit.t == np.ldexp(t0, k)
    p0, v0 = p0.astype(float), v0.astype(float)
    plane = lesson.Plane(arr([1.0, 0.5, -0.25], np.float64, k), arr(n, np.float64, j))
    t_ref = lesson.Plane([1.0, 0.5, -0.25], n.astype(float)).intersect(p0, v0).t
    assert plane.intersect(arr(p0, np.float64, k), v0).t == np.ldexp(t_ref, k)


@pytest.mark.parametrize("dtype, k", CASES, ids=IDS)
def test_reflect_with_huge_and_tiny_normals(dtype, k):
    v, n = np.array([1, -1, 0.5], dtype=dtype), np.array([0.25, 2, 0], dtype=dtype)
    unit_n = n / np.sqrt(n @ n)
    want = lesson.reflect(v, unit_n)
    for j in (k, -k, 3 * k):
        j = int(np.clip(j, -140, 120) if dtype == np.float32 else np.clip(j, -1000, 1000))
        got = lesson.reflect(v, arr(n, dtype, j))
        assert np.all(np.isfinite(got)) and got.dtype == dtype
        np.testing.assert_allclose(got, want, rtol=0, atol=4 * eps(dtype))
    # A huge (or tiny) v is reflected to the same scale.
    got = lesson.reflect(arr(v, dtype, k), n)
    assert np.all(np.isfinite(got))
    np.testing.assert_array_equal(got, np.ldexp(lesson.reflect(v, n), k))


@pytest.mark.parametrize("scale", [1e200, 1e-200, 1e300, 1e-300])
def test_reflect_and_refract_non_power_of_two_normals(scale):
    v, n = np.array([0.6, -0.8, 0]), np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(lesson.reflect(v, n * scale), [0.6, 0.8, 0], atol=1e-15)
    np.testing.assert_allclose(
        lesson.refract(v * scale, n * scale, 1, 1.5), lesson.refract(v, n, 1, 1.5), atol=1e-15
    )


def test_refract_index_ratio_beyond_range():
    with pytest.raises(lesson.InputError, match="n1 / n2"):
        lesson.refract([0.6, -0.8, 0], [0, 1, 0], 1e300, 1e-300)


# === Whole scenes, scaled === #

# The tracer's "exclude" step back, 16 eps times the scene's size, is
# subnormal below these scales and then not exactly 2**k times itself.
SCENE_CASES = [(dt, k) for dt, k in CASES if k >= (-950 if dt == np.float64 else -90)]
SCENE_IDS = [f"{dt.__name__}-2^{k}" for dt, k in SCENE_CASES]
EX4, EX4_P0, EX4_V0 = exercises.TRIANGLES, exercises.P0, exercises.V0


def ex4_scene(k, spawn="exclude"):
    return lesson.Scene(
        [lesson.Triangle(*(arr(q, np.float64, k) for q in t)) for t in EX4], spawn=spawn
    )


@pytest.mark.parametrize("dtype, k", SCENE_CASES, ids=SCENE_IDS)
@pytest.mark.parametrize("spawn", ["exclude", "offset"])
def test_exercise4_scaled_by_a_power_of_two(dtype, k, spawn):
    base = ex4_scene(0, spawn).trace(np.asarray(EX4_P0, dtype), np.asarray(EX4_V0, dtype))
    path = ex4_scene(k, spawn).trace(arr(EX4_P0, dtype, k), np.asarray(EX4_V0, dtype))
    assert len(base) == 4 and base.hits.tolist() == [0, 1, 0, 1]
    assert path.hits.tolist() == base.hits.tolist()
    assert np.all(np.isfinite(path.points))
    np.testing.assert_array_equal(path.points, np.ldexp(base.points, k))
    np.testing.assert_array_equal(path.directions, base.directions)
    # trace_many: the same rays, and some around them.
    rng = np.random.default_rng(k & 0xFFFF)
    v0 = (np.asarray(EX4_V0, float) + 0.05 * rng.uniform(-1, 1, size=(20, 3))).astype(dtype)
    p0 = np.tile(np.asarray(EX4_P0, dtype), (20, 1))
    many0 = ex4_scene(0, spawn).trace_many(p0, v0)
    many = ex4_scene(k, spawn).trace_many(np.ldexp(p0, k), v0)
    np.testing.assert_array_equal(many.count, many0.count)
    np.testing.assert_array_equal(many.hits, many0.hits)
    np.testing.assert_array_equal(many.points, np.ldexp(many0.points, k))


@pytest.mark.parametrize("dtype, k", SCENE_CASES, ids=SCENE_IDS)
def test_mirror_sphere_scene_scaled(dtype, k):
    def scene(k):
        return lesson.Scene(
            [
                lesson.Sphere(arr([0.25, -0.5, 0.125], np.float64, k), np.ldexp(2.0, k)),
                lesson.Plane(arr([0, 0, -3], np.float64, k), [0, 0.25, 1]),
            ]
        )

    p0, v0 = arr([0.5, 0.25, -0.5], dtype), np.asarray([0.3, -0.2, 0.9], dtype)
    base = scene(0).trace(p0, v0, max_bounces=20)
    path = scene(k).trace(arr(p0, dtype, k), v0, max_bounces=20)
    assert len(base) == 20
    assert path.hits.tolist() == base.hits.tolist()
    assert np.all(np.isfinite(path.points)) and np.all(np.isfinite(path.directions))
    np.testing.assert_array_equal(path.points, np.ldexp(base.points, k))
    np.testing.assert_array_equal(path.directions, base.directions)
