"""The cases the exercise sheet sets aside, handled on purpose.

A ray parallel to a plane, lying in it, tangent to a sphere or in a
triangle's plane has nothing to reflect from: a miss (None), without NaNs or
warnings. A ray that starts inside a sphere hits its inner wall with the
inward normal. Edges and corners of a triangle are part of it. Coordinates
are chosen so that each degenerate condition holds exactly in floating point.
"""

import warnings

import numpy as np
import pytest

import lesson
from lesson import plane, sphere, triangle


@pytest.fixture(autouse=True)
def no_warnings():
    # A degenerate case must be decided, not stumbled through with 0/0.
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        yield


def finite_hit(hit):
    assert hit is not None
    for a in (hit.point, hit.normal, hit.direction):
        assert np.all(np.isfinite(a))
    assert np.isfinite(hit.t) and hit.t > 0
    return hit


# === Plane === #


@pytest.mark.parametrize(
    "p0, v0, n",
    [
        ((3.0, -2.0, 7.5), (1.0, 4.0, 0.0), (0.0, 0.0, 2.0)),  # above the plane z = 0
        ((1.0, 1.0, -4.0), (2.0, -2.0, 3.0), (1.0, 1.0, 0.0)),  # v0 . n = 0, off the plane
        ((-6.0, 5.0, 1.25), (-3.0, 0.0, 6.0), (2.0, -7.0, 1.0)),  # tilted normal, v0 . n = 0
    ],
)
def test_ray_parallel_to_plane_misses(p0, v0, n):
    assert np.dot(v0, n) == 0 and np.dot(p0, n) != 0
    assert lesson.intersect_plane(p0, v0, n) is None
    # The same through the Plane object and the vectorised kernel.
    assert lesson.Plane((0, 0, 0), n).intersect(p0, v0) is None
    vu = np.array(v0) / np.linalg.norm(v0)
    assert plane.plane_t(np.array(p0), vu, np.zeros(3), np.array(n, float)) == np.inf


@pytest.mark.parametrize(
    "p0, v0, n",
    [
        ((3.0, -2.0, 0.0), (1.0, 4.0, 0.0), (0.0, 0.0, 1.0)),  # in the plane z = 0
        ((2.0, 2.0, 3.0), (1.0, -1.0, 5.0), (1.0, 1.0, 0.0)),  # in the plane x + y = 0
    ],
)
def test_ray_in_plane_misses(p0, v0, n):
    p0 = np.array(p0) - (np.dot(p0, n) / np.dot(n, n)) * np.array(n)  # onto the plane
    assert np.dot(p0, n) == 0 and np.dot(v0, n) == 0
    assert lesson.intersect_plane(p0, v0, n) is None


def test_ray_from_plane_or_away_from_it_misses():
    # Starting on the plane (t = 0 is not ahead of the ray), in either direction.
    # (n normalises exactly, so the start is on the plane in floating point too.)
    n = (0.0, 0.0, 8.0)
    assert lesson.intersect_plane((5.0, 4.0, 0.0), (1.0, 2.0, 1.0), n) is None
    assert lesson.intersect_plane((5.0, 4.0, 0.0), (1.0, -2.0, -1.0), n) is None
    # Pointing away from the plane.
    n = (0.0, 3.0, 4.0)
    assert lesson.intersect_plane((0.0, 3.0, 4.0), (0.0, 1.0, 1.0), n) is None
    assert lesson.intersect_plane((0.0, -3.0, -4.0), (1.0, -1.0, -1.0), n) is None


def test_nearly_parallel_ray_hits_far_away_on_the_plane():
    # v0 . n = 1e-12: a hit at t ~ 2e12, exactly where it should be.
    p0, v0, n = np.array([0.0, 0.0, 2.0]), np.array([1.0, 0.0, -1e-12]), np.array([0, 0, 1.0])
    hit = finite_hit(lesson.intersect_plane(p0, v0, n))
    assert hit.t == pytest.approx(2e12, rel=1e-9)
    assert hit.point[2] == pytest.approx(0, abs=1e-3)
    np.testing.assert_allclose(hit.direction, [1, 0, 1e-12], rtol=0, atol=1e-15)


def test_plane_scene_with_parallel_ray_has_no_events():
    scene = lesson.Scene(
        [lesson.Plane((0, 0, -1.5), (0, 0, 1)), lesson.Plane((0, 0, 4), (0, 0, 1))]
    )
    assert len(scene.trace((0.3, -2, 0.5), (1, 1, 0))) == 0
    paths = scene.trace_many([(0.3, -2, 0.5), (1, 1, 1)], [(1, 1, 0), (0, 1, 0)])
    assert paths.count.tolist() == [0, 0]
    assert paths.points.shape[0] == 2 and np.all(np.isnan(paths.points))
    assert np.all(paths.hits == -1)


# === Sphere: tangent rays === #

TANGENTS = [
    # center, r, p0, v0 with the ray's distance from the centre exactly r
    ((0.5, -2.0, 3.0), 1.25, (-9.5, -0.75, 3.0), (1.0, 0.0, 0.0)),
    ((10.0, 20.0, -30.0), 4.0, (10.0, 24.0, 0.0), (0.0, 0.0, -2.0)),
    ((-1.0, 0.0, 0.0), 0.375, (-1.375, 7.0, 0.0), (0.0, -3.0, 0.0)),
]


@pytest.mark.parametrize("method", sphere.METHODS)
@pytest.mark.parametrize("center, r, p0, v0", TANGENTS)
def test_tangent_ray_misses_sphere(center, r, p0, v0, method):
    f = np.array(p0) - center
    vu = np.array(v0) / np.linalg.norm(v0)
    assert np.linalg.norm(f - (f @ vu) * vu) == r  # exactly tangent
    assert lesson.intersect_sphere(p0, v0, r, center, method=method) is None
    t1, t2 = sphere.sphere_roots(np.array(p0, float), vu, np.array(center, float), r, method)
    assert t1 == np.inf and t2 == np.inf


@pytest.mark.parametrize("center, r, p0, v0", TANGENTS)
def test_just_inside_tangent_hits_and_just_outside_misses(center, r, p0, v0):
    f = np.array(p0, float) - center
    vu = np.array(v0) / np.linalg.norm(v0)
    out = (f - (f @ vu) * vu) / r  # unit, from the centre to the tangent line
    inside = finite_hit(lesson.intersect_sphere(np.array(p0) - 1e-6 * r * out, v0, r, center))
    assert np.linalg.norm(inside.point - center) == pytest.approx(r, rel=1e-12)
    assert inside.normal @ vu < 0
    assert lesson.intersect_sphere(np.array(p0) + 1e-6 * r * out, v0, r, center) is None


def test_tangent_ray_in_scene_has_no_events():
    center, r, p0, v0 = TANGENTS[0]
    scene = lesson.Scene([lesson.Sphere(center, r), lesson.Sphere(center, r, glass=1.5)])
    assert len(scene.trace(p0, v0)) == 0
    assert scene.trace_many([p0, p0], [v0, v0]).count.tolist() == [0, 0]


# === Sphere: starting inside === #


@pytest.mark.parametrize("method", sphere.METHODS)
@pytest.mark.parametrize(
    "center, r, p0, v0",
    [
        ((0.0, 0.0, 0.0), 2.0, (0.5, -0.25, 1.0), (1.0, 2.0, -0.5)),
        ((4.0, -3.0, 7.0), 0.5, (4.1, -3.2, 7.05), (-1.0, 0.0, 3.0)),
        ((-20.0, 8.0, 1.0), 9.0, (-20.0, 8.0, 1.0), (0.0, 0.0, 1.0)),  # from the centre
    ],
)
def test_inside_start_hits_inner_wall_with_inward_normal(center, r, p0, v0, method):
    hit = finite_hit(lesson.intersect_sphere(p0, v0, r, center, method=method))
    c, p0, vu = np.array(center), np.array(p0), np.array(v0) / np.linalg.norm(v0)
    # The far root t2 = -b/2 + sqrt(...) of exercise 2, computed here directly.
    f = p0 - c
    t2 = -(f @ vu) + np.sqrt((f @ vu) ** 2 - (f @ f - r * r))
    assert hit.t == pytest.approx(t2, rel=1e-12)
    rel = hit.point - c
    assert np.linalg.norm(rel) == pytest.approx(r, rel=1e-12)
    np.testing.assert_allclose(hit.normal, -rel / r, rtol=0, atol=1e-12)  # inward
    assert hit.normal @ vu < 0
    # The reflected ray heads back into the sphere.
    assert hit.direction @ rel < 0


def test_inside_mirror_sphere_keeps_the_ray_inside():
    center, r = np.array([1.5, -2.0, 0.25]), 3.0
    scene = lesson.Scene([lesson.Sphere(center, r)])
    path = scene.trace(center + (0.4, 1.1, -0.7), (0.3, -1.0, 0.45), max_bounces=40)
    assert len(path) == 40 and set(path.hits.tolist()) == {0}
    assert np.all(np.isfinite(path.points))
    np.testing.assert_allclose(np.linalg.norm(path.points - center, axis=1), r, rtol=1e-12)
    # Every chord of a ray bouncing inside a sphere has the same length.
    chords = np.linalg.norm(np.diff(path.points, axis=0), axis=1)
    np.testing.assert_allclose(chords, chords[0], rtol=1e-9)
    assert chords[0] > 0.1


# === Triangle: rays in its plane === #


@pytest.mark.parametrize("method", triangle.METHODS)
@pytest.mark.parametrize(
    "q1, q2, q3, p0, v0",
    [
        # In z = 0, through the middle of the triangle.
        ((0, 0, 0), (4, 0, 0), (0, 4, 0), (-1, 1, 0), (1, 0, 0)),
        # In the plane x = z, crossing the triangle.
        ((0, 0, 0), (2, 0, 2), (0, 3, 0), (-1, 1, -1), (1, 0, 1)),
        # In the plane y = 5, along an edge.
        ((1, 5, 1), (6, 5, 1), (1, 5, 4), (-3, 5, 1), (2, 0, 0)),
    ],
)
def test_ray_in_triangle_plane_misses(q1, q2, q3, p0, v0, method):
    n = np.cross(np.subtract(q2, q1), np.subtract(q3, q1))
    assert np.dot(v0, n) == 0 and np.dot(np.subtract(p0, q1), n) == 0
    assert lesson.intersect_triangle(p0, v0, q1, q2, q3, method=method) is None
    vu = np.array(v0, float) / np.linalg.norm(v0)
    t1, t2, t3 = triangle.triangle_hits(
        np.array(p0, float),
        vu,
        np.array(q1, float),
        np.array(q2, float),
        np.array(q3, float),
        method,
    )
    assert t1 == np.inf


def test_ray_in_triangle_plane_in_scene_has_no_events():
    scene = lesson.Scene([lesson.Triangle((0, 0, 0), (2, 0, 2), (0, 3, 0))])
    assert len(scene.trace((-1, 1, -1), (1, 0, 1))) == 0


# === Triangle: edges and corners count === #

EDGE_CASES = [
    # (q1, q2, q3), target on the boundary, its (t2, t3)
    (((0, 0, 0), (4, 0, 0), (0, 4, 0)), (2, 0, 0), (0.5, 0.0)),  # edge q1 q2
    (((0, 0, 0), (4, 0, 0), (0, 4, 0)), (0, 3, 0), (0.0, 0.75)),  # edge q1 q3
    (((0, 0, 0), (4, 0, 0), (0, 4, 0)), (1, 3, 0), (0.25, 0.75)),  # edge q2 q3
    (((0, 0, 0), (4, 0, 0), (0, 4, 0)), (0, 0, 0), (0.0, 0.0)),  # corner q1
    (((0, 0, 0), (4, 0, 0), (0, 4, 0)), (4, 0, 0), (1.0, 0.0)),  # corner q2
    (((0, 0, 0), (4, 0, 0), (0, 4, 0)), (0, 4, 0), (0.0, 1.0)),  # corner q3
    (((2, -1, 3), (2, 7, 3), (2, -1, -5)), (2, 3, -1), (0.5, 0.5)),  # x = 2, hypotenuse
    (((2, -1, 3), (2, 7, 3), (2, -1, -5)), (2, 7, 3), (1.0, 0.0)),  # x = 2, corner q2
]


@pytest.mark.parametrize("method", triangle.METHODS)
@pytest.mark.parametrize("tri, target, bary", EDGE_CASES)
def test_edges_and_corners_are_hits(tri, target, bary, method):
    q1, q2, q3 = tri
    n = np.cross(np.subtract(q2, q1), np.subtract(q3, q1))
    # From both sides, along the normal (exact in floating point).
    for side in (1, -1):
        p0 = np.array(target) + side * 5 * n / np.abs(n).max()
        hit = finite_hit(lesson.intersect_triangle(p0, -side * n, q1, q2, q3, method=method))
        np.testing.assert_allclose(hit.point, target, rtol=0, atol=1e-12)
        np.testing.assert_allclose(hit.barycentric, bary, rtol=0, atol=1e-12)
        assert hit.normal @ (-side * n) < 0


@pytest.mark.parametrize("method", triangle.METHODS)
@pytest.mark.parametrize("tri, target, bary", EDGE_CASES[:3])
def test_just_outside_an_edge_misses(tri, target, bary, method):
    q1, q2, q3 = (np.array(q, float) for q in tri)
    centroid = (q1 + q2 + q3) / 3
    n = np.cross(q2 - q1, q3 - q1)
    out = np.array(target) + 1e-6 * (np.array(target) - centroid)  # a hair beyond the edge
    assert lesson.intersect_triangle(out + n, -n, q1, q2, q3, method=method) is None
    inside = np.array(target) - 1e-6 * (np.array(target) - centroid)
    finite_hit(lesson.intersect_triangle(inside + n, -n, q1, q2, q3, method=method))


def test_watertight_rays_through_a_shared_edge_hit_one_of_the_two():
    # A unit square split along its diagonal; rays slanted (not along an axis)
    # through points of the diagonal must not slip between the two triangles.
    a, b, c, d = (np.array(p, float) for p in [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
    s = np.linspace(0.01, 0.99, 99)
    targets = a + s[:, None] * (c - a)
    v0 = np.array([0.3, -0.17, -1.0])
    v0 = v0 / np.linalg.norm(v0)
    p0 = targets - 3 * v0
    t1, *_ = triangle.triangle_hits(p0, v0, a, b, c, "watertight")
    u1, *_ = triangle.triangle_hits(p0, v0, a, c, d, "watertight")
    assert np.all(np.isfinite(np.minimum(t1, u1)))
