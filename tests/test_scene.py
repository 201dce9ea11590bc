"""The scene tracer: glass, arrays of rays, what it leaves out, and leaving surfaces cleanly.

Expected values come from geometry, not from earlier runs: Snell's law at
each refraction, the constant incidence angle of a ray inside a sphere, the
constant chord between two parallel mirrors, a corner reflector sending light
straight back, and a plain reference tracer built from each surface's own
`.intersect`.
"""

import inspect
from importlib.resources import files

import numpy as np
import pytest

import lesson
from lesson import refraction, sphere
from lesson.tracer.scenefile import load_scene

# Each test runs on both backends (tests/conftest.py).
pytestmark = pytest.mark.usefixtures("each_backend")

EPS = np.finfo(float).eps


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def sin_between(v, n):
    return float(np.linalg.norm(np.cross(unit(v), unit(n))))


def assert_finite(*arrays):
    for a in arrays:
        assert np.all(np.isfinite(a))


# === Glass: refraction on entry and exit === #


@pytest.mark.parametrize(
    "center, r, glass, p0, v0",
    [
        ((0.0, 0.0, 0.0), 1.0, 1.5, (0.3, -0.2, -5.0), (0.0, 0.0, 1.0)),
        ((2.0, -1.0, 4.0), 2.5, 1.33, (-6.0, 0.5, 1.0), (1.0, 0.1, 0.4)),
        ((-3.0, 3.0, 0.0), 0.5, 2.4, (-3.4, 2.9, 7.0), (0.02, 0.01, -1.0)),
    ],
)
def test_glass_sphere_refracts_on_entry_and_exit(center, r, glass, p0, v0):
    c = np.array(center)
    path = lesson.Scene([lesson.Sphere(center, r, glass=glass)]).trace(p0, v0)
    assert path.events == ("refract", "refract") and path.hits.tolist() == [0, 0]
    (p1, p2), (v1, v2) = path.points, path.directions
    assert_finite(path.points, path.directions)
    vin = unit(v0)
    n1_out, n2_out = (p1 - c) / r, (p2 - c) / r
    np.testing.assert_allclose(np.linalg.norm([p1 - c, p2 - c], axis=1), r, rtol=1e-12)
    # The first point is where the straight ray meets the sphere.
    f = np.asarray(p0) - c
    t = -(f @ vin) - np.sqrt((f @ vin) ** 2 - (f @ f - r * r))
    np.testing.assert_allclose(p1, np.asarray(p0) + t * vin, atol=1e-12 * max(1, abs(t)))
    # Entry: 1 sin(theta_i) = glass sin(theta_t), bending towards the normal, into the sphere.
    sin_i, sin_t = sin_between(vin, n1_out), sin_between(v1, n1_out)
    assert sin_i == pytest.approx(glass * sin_t, abs=1e-12)
    assert v1 @ n1_out < 0 and abs(np.cross(vin, n1_out) @ v1) < 1e-12
    # Exit: glass sin(theta_i') = 1 sin(theta_t'), out of the sphere.
    sin_i2, sin_t2 = sin_between(v1, n2_out), sin_between(v2, n2_out)
    assert glass * sin_i2 == pytest.approx(sin_t2, abs=1e-12)
    assert v2 @ n2_out > 0 and abs(np.cross(v1, n2_out) @ v2) < 1e-12
    # A sphere is symmetric: the inside angle is the same at both ends, so the
    # light leaves at the angle it came in, after a chord of 2 r cos(theta_t).
    assert sin_i2 == pytest.approx(sin_t, abs=1e-12)
    assert sin_t2 == pytest.approx(sin_i, abs=1e-12)
    assert np.linalg.norm(p2 - p1) == pytest.approx(2 * r * np.sqrt(1 - sin_t**2), rel=1e-12)
    np.testing.assert_allclose(np.linalg.norm(path.directions, axis=1), 1, atol=1e-15)


def test_ray_through_glass_centre_goes_straight():
    path = lesson.Scene([lesson.Sphere((1, 2, 3), 2, glass=1.7)]).trace((1, 2, -10), (0, 0, 3))
    assert path.events == ("refract", "refract")
    np.testing.assert_allclose(path.points, [[1, 2, 1], [1, 2, 5]], atol=1e-12)
    np.testing.assert_allclose(path.directions, [[0, 0, 1], [0, 0, 1]], atol=1e-15)


@pytest.mark.parametrize("glass", [1.5, 2.0, 1.2])
def test_total_internal_reflection_past_the_critical_angle(glass):
    center, r = (0.5, -1.0, 2.0), 3.0
    critical = 1 / glass
    # In the plane z = c_z + 0.2 r the line is at distance sqrt(impact^2 + (0.2 r)^2).
    d = (critical + 0.03) * r
    p0 = np.array(center) + [0.0, np.sqrt(d**2 - (0.2 * r) ** 2), 0.2 * r]
    scene = lesson.Scene([lesson.Sphere(center, r, glass=glass)])
    path = scene.trace(p0, (1, 0, 0), max_bounces=30)
    # Trapped: every event is TIR, and the ray never leaves.
    assert len(path) == 30 and path.events == ("tir",) * 30
    assert_finite(path.points, path.directions)
    v = unit((1, 0, 0))
    for p, v1 in zip(path.points, path.directions):
        n = (p - center) / r
        assert np.linalg.norm(p - center) == pytest.approx(r, rel=1e-12)
        sin_i = sin_between(v, n)
        assert glass * sin_i > 1  # physically: past the critical angle
        assert sin_i == pytest.approx(d / r, abs=1e-9)
        # Reflected like a mirror, back inside.
        np.testing.assert_allclose(v1, v - 2 * (v @ n) * n, atol=1e-12)
        assert v1 @ n < 0
        v = v1


@pytest.mark.parametrize("glass", [1.5, 2.0, 1.2])
def test_below_the_critical_angle_light_leaves(glass):
    center, r = (0.5, -1.0, 2.0), 3.0
    d = (1 / glass - 0.03) * r
    p0 = np.array(center) + [0.0, np.sqrt(d**2 - (0.2 * r) ** 2), 0.2 * r]
    path = lesson.Scene([lesson.Sphere(center, r, glass=glass)]).trace(p0, (1, 0, 0))
    assert path.events == ("refract",)
    (p,), (v1,) = path.points, path.directions
    n = (p - center) / r
    sin_i, sin_t = sin_between((1, 0, 0), n), sin_between(v1, n)
    assert glass * sin_i == pytest.approx(sin_t, abs=1e-12)
    assert sin_t < 1 and v1 @ n > 0


def test_glass_and_mirror_together():
    # Light through a glass ball, off a mirror plane behind it, back through the ball.
    scene = lesson.Scene(
        [lesson.Sphere((0, 0, 0), 1, glass=1.5), lesson.Plane((0, 0, 3), (0, 0, -1))]
    )
    path = scene.trace((0.2, 0.1, -4), (0, 0, 1), max_bounces=20)
    assert path.events[:3] == ("refract", "refract", "reflect")
    assert path.hits.tolist()[:3] == [0, 0, 1]
    assert path.points[2][2] == pytest.approx(3, abs=1e-12)
    # Mirror at z = 3: the z component flips, x and y are kept.
    np.testing.assert_allclose(path.directions[2], path.directions[1] * [1, 1, -1], atol=1e-15)


# === trace_many: shapes, padding, count === #

MIXED = [
    lesson.Sphere((0, 0, 0), 1),
    lesson.Sphere((3, 0.5, 0), 1.2, glass=1.5),
    lesson.Triangle((-2, -2, 4), (4, -2, 4), (-2, 4, 4)),
    lesson.Plane((0, 0, -3), (0, 0.2, 1)),
]


def test_trace_many_shapes_padding_and_count():
    rng = np.random.default_rng(7)
    n = 40
    origins = rng.uniform(-2, 2, (n, 3))
    directions = rng.normal(size=(n, 3))
    origins[0], directions[0] = (20, 20, 0), (1, 0, 0)  # runs away: no event at all
    scene = lesson.Scene(MIXED)
    paths = scene.trace_many(origins, directions, max_bounces=12)
    b = paths.points.shape[1]
    assert paths.points.shape == paths.directions.shape == (n, b, 3)
    assert paths.hits.shape == (n, b) and paths.count.shape == (n,)
    assert b == paths.count.max() and paths.count[0] == 0 and len(paths) == n
    assert len(set(paths.count.tolist())) > 2  # rays of different lengths
    for i in range(n):
        k = paths.count[i]
        assert 0 <= k <= 12
        assert_finite(paths.points[i, :k], paths.directions[i, :k])
        assert np.all(np.isnan(paths.points[i, k:])) and np.all(np.isnan(paths.directions[i, k:]))
        assert np.all(paths.hits[i, :k] >= 0) and np.all(paths.hits[i, k:] == -1)
        one = scene.trace(origins[i], directions[i], max_bounces=12)
        assert len(one) == k and one.hits.tolist() == paths.hits[i, :k].tolist()
        assert one.events == paths.path(i).events
        np.testing.assert_allclose(paths.points[i, :k], one.points, rtol=1e-12, atol=1e-12)


def test_trace_many_broadcasts_one_origin_or_one_direction():
    scene = lesson.Scene(MIXED)
    dirs = np.array([[0, 0, 1], [0.1, 0, 1], [0, 0.3, 1], [0.2, 0.2, 1]], float)
    fan = scene.trace_many((0.1, 0.2, -2), dirs, max_bounces=5)
    assert fan.count.shape == (4,)
    for i, d in enumerate(dirs):
        assert fan.path(i).hits.tolist() == scene.trace((0.1, 0.2, -2), d, 5).hits.tolist()
    beam = scene.trace_many([(0.1, 0.2, -2), (0.3, -0.1, -2.5)], (0, 0, 1), max_bounces=5)
    assert beam.count.shape == (2,)
    assert beam.path(1).hits.tolist() == scene.trace((0.3, -0.1, -2.5), (0, 0, 1), 5).hits.tolist()


def test_max_bounces_is_respected():
    scene = lesson.Scene([lesson.Plane((0, 0, 0), (0, 0, 1)), lesson.Plane((0, 0, 1), (0, 0, 1))])
    assert len(scene.trace((0, 0, 0.5), (1, 0, 1), max_bounces=0)) == 0
    assert len(scene.trace((0, 0, 0.5), (1, 0, 1), max_bounces=17)) == 17
    paths = scene.trace_many([(0, 0, 0.5)] * 3, [(1, 0, 1), (0, 1, -2), (1, 1, 0)], max_bounces=9)
    assert paths.count.tolist() == [9, 9, 0]


# === A plain reference tracer, one object at a time === #


def reference_trace(objects, p0, v0, max_bounces):
    """Mirror scenes only: nearest `.intersect` over all objects, skipping the one
    just left (flat, or a sphere left outwards); a sphere left inwards is met
    again at the far end of the chord, t = -2 (p - c) . v."""
    p, v, last, hits = np.asarray(p0, float), unit(v0), None, []
    for _ in range(max_bounces):
        best = None
        for k, obj in enumerate(objects):
            if k == last:
                if obj.kind != "sphere" or (p - obj.center) @ v >= 0:
                    continue
                t = -2 * ((p - obj.center) @ v)
                q = p + t * v
                hit = (t, q, (q - obj.center) / obj.r)
            else:
                h = obj.intersect(p, v)
                hit = None if h is None else (h.t, h.point, h.normal)
            if hit is not None and (best is None or hit[0] < best[1][0]):
                best = (k, hit)
        if best is None:
            break
        last, (_, p, n) = best[0], best[1]
        v = v - 2 * (v @ n) * n
        hits.append((last, p, v))
    return hits


def test_trace_agrees_with_reference_tracer_in_mixed_mirror_scenes():
    rng = np.random.default_rng(11)
    for _ in range(12):
        objects = [lesson.Sphere(rng.uniform(-3, 3, 3), rng.uniform(0.4, 1.2)) for _ in range(2)]
        objects += [lesson.Triangle(*rng.uniform(-4, 4, (3, 3))) for _ in range(2)]
        objects.append(lesson.Plane(rng.uniform(-4, 4, 3), rng.normal(size=3)))
        rng.shuffle(objects)
        scene = lesson.Scene(objects)
        for _ in range(6):
            p0, v0 = rng.uniform(-2, 2, 3), rng.normal(size=3)
            want = reference_trace(objects, p0, v0, 6)
            got = scene.trace(p0, v0, max_bounces=6)
            assert got.hits.tolist() == [k for k, _, _ in want]
            if want:
                assert_finite(got.points)
                np.testing.assert_allclose(got.points, [p for _, p, _ in want], atol=1e-9)
                np.testing.assert_allclose(got.directions, [v for _, _, v in want], atol=1e-9)


def test_ray_leaving_a_sphere_can_hit_a_triangle_next():
    # The object just left must not hide the next one of another kind.
    scene = lesson.Scene(
        [lesson.Sphere((0, 0, 0), 1), lesson.Triangle((-1, -1, 3), (2, -1, 3), (-1, 2, 3))]
    )
    path = scene.trace((0.1, 0, 2), (0, 0, -1), max_bounces=5)
    assert path.hits.tolist()[:2] == [0, 1]
    assert path.points[1][2] == pytest.approx(3, abs=1e-12)


# === What a scene does not need is never run === #


def _module_functions(module):
    return [
        name
        for name, f in inspect.getmembers(module, inspect.isfunction)
        if f.__module__ == module.__name__
    ]


def _forbid(monkeypatch, module):
    def boom(*args, **kwargs):
        raise AssertionError(f"{module.__name__} was called")

    for name in _module_functions(module):
        monkeypatch.setattr(module, name, boom)


def _run_both(scene, p0, v0):
    # The numpy backend's kernels per kind (the compiled one dispatches per object).
    scene = lesson.Scene(scene.objects, backend="numpy")
    scene.trace(p0, v0, max_bounces=20)
    return scene.trace_many([p0, np.add(p0, 0.1)], [v0, v0], max_bounces=20)


def test_scene_without_spheres_never_runs_sphere_code(monkeypatch):
    _forbid(monkeypatch, sphere)
    scene = lesson.Scene(
        [
            lesson.Triangle((1, 0, 0), (5, 2, 3), (3, 5, 3)),
            lesson.Triangle((2, 1, 0), (7, 1, 2), (5, 5, 3)),
            lesson.Plane((0, 0, 9), (0, 0, 1)),
        ]
    )
    paths = _run_both(scene, (1, 0, -2), (1, 1, 5))
    assert paths.count[0] >= 4


def test_scene_with_a_sphere_runs_sphere_code(monkeypatch):
    # The control: the patch above would have been noticed.
    _forbid(monkeypatch, sphere)
    scene = lesson.Scene(
        [lesson.Triangle((1, 0, 0), (5, 2, 3), (3, 5, 3)), lesson.Sphere((0, 0, 9), 1)]
    )
    with pytest.raises(AssertionError, match="lesson.sphere"):
        _run_both(scene, (1, 0, -2), (1, 1, 5))


def test_mirror_scene_never_runs_refraction(monkeypatch):
    _forbid(monkeypatch, refraction)
    scene = lesson.Scene(
        [
            lesson.Sphere((0, 0, 0), 1),
            lesson.Sphere((2.2, 0, 0), 1),
            lesson.Sphere((1.1, 1.9053, 0), 1),
            lesson.Triangle((-3, -3, -2), (5, -3, -2), (-3, 5, -2)),
        ]
    )
    paths = _run_both(scene, (1.1, 0.635, 4.0), (-0.1148, -0.0268, -1))
    assert paths.count[0] >= 5


def test_glass_scene_runs_refraction(monkeypatch):
    _forbid(monkeypatch, refraction)
    scene = lesson.Scene([lesson.Sphere((0, 0, 0), 1, glass=1.5), lesson.Sphere((3, 0, 0), 1)])
    with pytest.raises(AssertionError, match="lesson.refraction"):
        _run_both(scene, (0.2, 0, -3), (0, 0, 1))


# === Self-intersection: leaving a surface far from the origin === #

FAR = [0.0, 1e6, 1e9]
SPAWNS = ["exclude", "offset"]


@pytest.mark.parametrize("spawn", SPAWNS)
@pytest.mark.parametrize("far", FAR)
def test_parallel_mirrors_far_away(far, spawn):
    # Two mirrors a distance h apart along a normal that does not normalise
    # exactly; a ray between them bounces with segments all of length h / cos.
    corner = np.array([far, -0.5 * far, 0.75 * far])
    n, h = unit((1, 2, 2)), 2.0
    scene = lesson.Scene([lesson.Plane(corner, n), lesson.Plane(corner + h * n, n)], spawn=spawn)
    v0 = unit(n + np.array([0.6, -0.3, 0.0]))
    path = scene.trace(corner + 0.5 * h * n, v0, max_bounces=100)
    assert len(path) == 100
    assert path.hits.tolist() == [1, 0] * 50
    assert_finite(path.points)
    tol = 200 * EPS * max(far, 1)
    heights = (path.points - corner) @ n
    np.testing.assert_allclose(heights, [h, 0] * 50, rtol=0, atol=tol)
    # (The direction picks up a rounding error at each of the 100 reflections.)
    segments = np.linalg.norm(np.diff(path.points, axis=0), axis=1)
    np.testing.assert_allclose(segments, h / abs(v0 @ n), rtol=1e-11, atol=4 * tol)


@pytest.mark.parametrize("spawn", SPAWNS)
@pytest.mark.parametrize("far", FAR)
def test_inside_mirror_sphere_far_away(far, spawn):
    center, r = np.array([far, far, -far]), 5.0
    scene = lesson.Scene([lesson.Sphere(center, r)], spawn=spawn)
    path = scene.trace(center + (1.0, -2.0, 0.5), (0.3, 1.0, -0.2), max_bounces=200)
    # The ray never escapes and never stalls on the wall it just left.
    assert len(path) == 200
    assert_finite(path.points)
    tol = 200 * EPS * max(far, r)
    np.testing.assert_allclose(np.linalg.norm(path.points - center, axis=1), r, rtol=0, atol=tol)
    chords = np.linalg.norm(np.diff(path.points, axis=0), axis=1)
    assert chords.min() > 1.0
    # Each chord of a ray inside a sphere is as long as the first, up to what
    # the spawn rule may move the ray at each bounce: some 100 rounding units
    # of the coordinates (see lesson.tracer.scene), so 2 k of those after k chords.
    k = np.arange(1, len(chords) + 1)
    drift = np.abs(chords - chords[0])
    assert np.all(drift <= 1e-12 * r + 2 * k * 128 * EPS * max(far, r)), drift.max()


@pytest.mark.parametrize("spawn", SPAWNS)
@pytest.mark.parametrize("far", FAR)
def test_corner_reflector_far_away(far, spawn):
    # Three mutually perpendicular mirrors send light straight back: v_out = -v_in.
    o = np.array([-far, 2 * far, far])
    x, y, z = np.eye(3) * 10
    scene = lesson.Scene(
        [
            lesson.Triangle(o, o + x, o + y),
            lesson.Triangle(o, o + y, o + z),
            lesson.Triangle(o, o + z, o + x),
        ],
        spawn=spawn,
    )
    v0 = unit((-0.5, -0.7, -0.9))
    path = scene.trace(o + (3.0, 2.0, 4.0) - 2 * v0, v0, max_bounces=10)
    assert len(path) == 3 and sorted(path.hits.tolist()) == [0, 1, 2]
    assert_finite(path.points, path.directions)
    np.testing.assert_allclose(path.directions[-1], -v0, atol=1e-12)
    segments = np.linalg.norm(np.diff(path.points, axis=0), axis=1)
    assert segments.min() > 0.5
    # Each point on its own mirror: one coordinate relative to the corner is 0.
    tol = 200 * EPS * max(far, 10)
    for p, k in zip(path.points, path.hits):
        axis = {0: 2, 1: 0, 2: 1}[int(k)]  # the normals: z, x, y
        assert abs((p - o)[axis]) <= tol


@pytest.mark.parametrize("spawn", SPAWNS)
@pytest.mark.parametrize("far", FAR)
def test_glass_sphere_far_away(far, spawn):
    center, r, glass = np.array([far, 0.0, far]), 2.0, 1.5
    scene = lesson.Scene([lesson.Sphere(center, r, glass=glass)], spawn=spawn)
    path = scene.trace(center + (0.7, 0.4, -10.0), (0, 0, 1))
    assert path.events == ("refract", "refract")
    assert_finite(path.points)
    p1, p2 = path.points
    # The true normal at entry, from the offset p0 - center, which is exact
    # (the two are close); p1 itself is rounded to ~1e-7 at 1e9, too coarse
    # to take a normal of a sphere of radius 2 from.
    offset = path.p0 - center
    b = np.hypot(offset[0], offset[1])
    n1 = np.array([offset[0], offset[1], -np.sqrt(r * r - b * b)]) / r
    sin_t = sin_between(path.directions[0], n1)
    assert sin_t == pytest.approx(b / r / glass, abs=1e-12)
    assert np.linalg.norm(p2 - p1) == pytest.approx(2 * r * np.sqrt(1 - sin_t**2), rel=1e-6)


@pytest.mark.parametrize("spawn", SPAWNS)
@pytest.mark.parametrize("far", FAR)
def test_mirror_spheres_far_away(far, spawn):
    # Three spheres close together (exercise 6's layout, moved): the ray may
    # bounce any number of times, but never twice in a row off one sphere
    # from outside, never along a zero-length segment, always on a surface.
    shift = np.array([far, -far, far])
    centers = np.array([(0, 0, 0), (2.2, 0, 0), (1.1, 1.9053, 0)]) + shift
    scene = lesson.Scene([lesson.Sphere(c, 1) for c in centers], spawn=spawn)
    path = scene.trace(shift + (1.1, 0.635, 4.0), (-0.1148, -0.0268, -1), max_bounces=50)
    assert len(path) >= 3
    assert_finite(path.points)
    assert all(a != b for a, b in zip(path.hits[:-1], path.hits[1:]))
    tol = 200 * EPS * max(far, 1)
    np.testing.assert_allclose(
        np.linalg.norm(path.points - centers[path.hits], axis=1), 1, rtol=0, atol=tol
    )
    segments = np.linalg.norm(np.diff(path.points, axis=0), axis=1)
    assert segments.min() > 0.1  # the spheres are 0.2 apart at the closest


# === Exercise 6: the shipped scene === #


def test_exercise6_reflects_off_each_sphere_several_times():
    scene, p0, v0, max_bounces = load_scene(files("lesson") / "examples" / "exercise6.json")
    spheres = scene.objects
    assert len(spheres) >= 2 and all(s.kind == "sphere" and s.glass is None for s in spheres)
    # Close together: each sphere is within one radius of another.
    for i, a in enumerate(spheres):
        gaps = [
            np.linalg.norm(a.center - b.center) - a.r - b.r for j, b in enumerate(spheres) if j != i
        ]
        assert 0 < min(gaps) < a.r
    path = scene.trace(p0, v0, max_bounces=max_bounces)
    counts = np.bincount(path.hits, minlength=len(spheres))
    assert np.all(counts >= 3), counts
    assert len(path) < max_bounces  # it escapes in the end
    # Every event is a mirror reflection on the sphere's surface.
    v = unit(v0)
    for p, v1, k in zip(path.points, path.directions, path.hits):
        s = spheres[k]
        n = (p - s.center) / s.r
        assert np.linalg.norm(p - s.center) == pytest.approx(s.r, rel=1e-12)
        np.testing.assert_allclose(v1, v - 2 * (v @ n) * n, atol=1e-12)
        v = v1
    # And the reference tracer, one object at a time, agrees.
    want = reference_trace(spheres, p0, v0, max_bounces)
    assert path.hits.tolist() == [k for k, _, _ in want]
    np.testing.assert_allclose(path.points, [p for _, p, _ in want], atol=1e-9)
