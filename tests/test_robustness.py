"""The stiff and extreme cases of lesson.numerics.catalogue, against exact references.

The default methods must get every case right to within its conditioning
limit (what moving the inputs by one rounding unit does to the exact answer);
the textbook methods' failures are pinned here too, so that they stay
demonstrated rather than hidden.
"""

import numpy as np
import pytest

from lesson import Plane, Scene, Sphere, Triangle, plane, refraction, sphere, triangle
from lesson.numerics import catalogue, reference, report
from lesson.tracer.scene import SPAWN

# Each test runs on both backends (tests/conftest.py).
pytestmark = pytest.mark.usefixtures("each_backend")

CASES = catalogue.all_cases()
DTYPES = (np.float64, np.float32)


def _eps(dtype):
    return float(np.finfo(dtype).eps)


# === One ray, one surface: the catalogue === #

# The catalogue's stated answers, to the rounding of the inputs (float64).
STATED = {
    ("sphere", "far-small"): 1e8 - 0.8,
    ("sphere", "far-tiny"): 1e3 - 8e-7,
    ("sphere", "huge-outside"): 1.25e-3,
    ("sphere", "tangent-hit"): 5 - np.sqrt(2 * 2.0**-40),
    ("sphere", "short-v0"): 42000.0,
    ("sphere", "long-v0"): 4.2e-4,
    ("sphere", "translated-1e7"): 4.2,
    ("triangle", "tiny"): 1.0,
    ("triangle", "sliver"): 1.0,
    ("triangle", "near-parallel"): 1.5,
    ("triangle", "scaled-2^-30"): 2.0**-30 * 32 / 65,
    ("triangle", "long-v0"): 1e-4,
    ("triangle", "translated-1e7"): 32 / 65,
    ("plane", "far-plane-eye-near"): 1.25e-3,
    ("plane", "grazing-plane"): 1e12,
    ("plane", "translated-1e7"): 2.0,
}


@pytest.mark.parametrize("case", catalogue.CASES, ids=lambda c: f"{c.kind}-{c.name}")
def test_catalogue_answers_match_the_reference(case):
    ref = report.exact(case, np.float64)
    assert ref["hit"] == case.hit
    if (case.kind, case.name) in STATED:
        # The stated answers are for the decimal inputs; the binary ones differ
        # by their rounding, amplified by the case's conditioning.
        np.testing.assert_allclose(float(ref["t"]), STATED[case.kind, case.name], rtol=1e-5)


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: np.dtype(d).name)
@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c.kind}-{c.name}")
def test_default_method_is_as_good_as_the_problem_allows(case, dtype):
    cond = report.conditioning(case, dtype)
    row = report.measure(case, report.DEFAULTS[case.kind], dtype, cond=cond)
    assert not row["nan"], row
    if case.subject.unit_direction:
        assert row["unit"] <= case.unit_tolerance * _eps(dtype), row
    if row["flips"]:
        # One rounding unit changes the exact decision: no method can be held
        # to it (the far sphere in float32, a tangent ray rounded onto the tangent).
        return
    assert row["decision"], row
    for err, limit in ((row["err_t"], row["cond_t"]), (row["err_v"], row["cond_v"])):
        if err is not None:
            assert err <= max(limit, case.tolerance * _eps(dtype)), row


def test_textbook_sphere_fails_on_the_far_sphere():
    far = next(c for c in catalogue.CASES if c.name == "far-small")
    rows = {m: report.measure(far, m, np.float64) for m in sphere.METHODS}
    # b^2 - 4ac of a unit sphere 1e8 away: both terms ~4e16, one rounding 8,
    # the true value 2.56. Textbook and stable share it, and lose the hit.
    x = far.cast(np.float64)
    f = x["p0"] - x["center"]
    disc = (2 * x["v0"] @ f) ** 2 - 4 * (f @ f - 1.0)
    exact_disc = float(reference.sphere(**x)["disc"])
    assert exact_disc == pytest.approx(2.56, rel=1e-12)
    assert abs(disc - exact_disc) >= exact_disc  # every digit lost (it comes out 0)
    assert not rows["textbook"]["decision"] and not rows["stable"]["decision"]
    assert rows["robust"]["decision"] and rows["robust"]["err_t"] < 1e-15


@pytest.mark.parametrize("distance, textbook_at_least", [(1e5, 1e-7), (1e6, 1e-5), (1e7, 1e-3)])
def test_textbook_sphere_error_grows_with_distance(distance, textbook_at_least):
    # A unit sphere at `distance`, rays 0.6 off its axis: how far from the
    # sphere is the hit point p0 + t v0 (relative to r)? The textbook
    # discriminant loses ~ distance^2 * eps of its ~1 value.
    rng = np.random.default_rng(1)
    n = 200
    p0 = np.column_stack(
        [0.6 + 0.1 * rng.uniform(-1, 1, n), 0.1 * rng.uniform(-1, 1, n), np.zeros(n)]
    )
    v0 = np.tile([0.0, 0.0, 1.0], (n, 1))
    center = np.array([0.0, 0.0, distance])
    worst = {}
    for method in ("textbook", "robust"):
        t = sphere.first_root(*sphere.sphere_roots(p0, v0, center, 1.0, method))
        assert np.all(np.isfinite(t))
        # Distance of p0 + t v0 from the sphere, in exact arithmetic per ray.
        errs = [
            abs(
                float(
                    reference._mp().sqrt(
                        sum(
                            (
                                reference._mpf(reference.exact(p[k]))
                                + reference._mpf(reference.exact(tt))
                                * reference._mpf(reference.exact(v[k]))
                                - reference._mpf(reference.exact(center[k]))
                            )
                            ** 2
                            for k in range(3)
                        )
                    )
                )
                - 1
            )
            for p, v, tt in zip(p0[:20], v0[:20], t[:20])
        ]
        worst[method] = max(errs)
    assert worst["textbook"] > textbook_at_least
    # The robust t is within one rounding of t itself: ~ distance * eps.
    assert worst["robust"] < 4 * distance * _eps(np.float64)


@pytest.mark.parametrize("name", ["tiny", "scaled-2^-30", "sliver", "near-parallel"])
def test_moller_trumbore_epsilon_loses_small_determinants(name):
    case = next(c for c in catalogue.CASES if c.name == name and c.kind == "triangle")
    assert not report.measure(case, "moller-trumbore", np.float64)["decision"]
    assert report.measure(case, "watertight", np.float64)["decision"]


def test_angle_route_gives_nan_at_normal_incidence():
    for name in ("normal", "near-normal"):
        case = next(c for c in CASES if c.name == name)
        assert report.measure(case, "angles", np.float64)["nan"]
        assert not report.measure(case, "vector", np.float64)["nan"]


# === Seams: zero leaks === #


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: np.dtype(d).name)
@pytest.mark.parametrize("seam", catalogue.SEAMS, ids=lambda s: s.name)
def test_watertight_never_leaks(seam, dtype):
    leaked, rays = report.leaks(seam, "watertight", 20_000, dtype)
    assert rays > 15_000 and leaked == 0


def test_moller_trumbore_and_solve_leak_at_shared_edges():
    counts = {
        m: sum(report.leaks(s, m, 20_000)[0] for s in catalogue.SEAMS) for m in triangle.METHODS
    }
    # Measured: about 4000-8000 of 100 000 rays for each (see the report).
    assert counts["moller-trumbore"] > 1000 and counts["solve"] > 1000
    assert counts["watertight"] == 0


def test_rebuilding_vertices_from_edges_leaks():
    seam = next(s for s in catalogue.SEAMS if s.name == "mixed-scale-edge")
    p0, v0 = seam.rays(20_000)
    q1, q2, q3 = seam.triangles[:, 0], seam.triangles[:, 1], seam.triangles[:, 2]
    # q1 + (q2 - q1) is not q2 in floating point, and rounds differently in
    # each triangle that shares the vertex.
    rebuilt = triangle.triangle_hits(p0[:, None], v0[:, None], q1, q1 + (q2 - q1), q1 + (q3 - q1))[
        0
    ]
    given = triangle.triangle_hits(p0[:, None], v0[:, None], q1, q2, q3)[0]
    assert np.sum(~np.isfinite(rebuilt).any(axis=1)) > 100
    assert np.all(np.isfinite(given).any(axis=1))


@pytest.mark.parametrize("seam", catalogue.SEAMS, ids=lambda s: s.name)
def test_scene_never_leaks_at_seams(seam):
    p0, v0 = seam.rays(20_000)
    paths = Scene([Triangle(*t) for t in seam.triangles]).trace_many(p0, v0, max_bounces=1)
    assert np.all(paths.count == 1)


# === Scaling by powers of two is exact === #


@pytest.mark.parametrize("k", [-40, -20, 20, 40])
def test_power_of_two_scaling_is_exact(k):
    rng = np.random.default_rng(k + 100)
    n, s = 500, 2.0**k
    p0 = rng.uniform(-3, 3, (n, 3))
    q1, q2, q3 = rng.uniform(-1, 1, (3, 3))
    # Aimed at the triangle's centroid, give or take: most rays hit all three.
    v0 = (q1 + q2 + q3) / 3 - p0 + rng.uniform(-0.2, 0.2, (n, 3))
    c, r = rng.uniform(-0.2, 0.2, 3), 1.3
    a, nrm = rng.uniform(-1, 1, 3), rng.normal(size=3)
    for scale in (1.0, s):
        t = (
            sphere.first_root(*sphere.sphere_roots(scale * p0, v0, scale * c, scale * r)),
            triangle.triangle_hits(scale * p0, v0, scale * q1, scale * q2, scale * q3)[0],
            plane.plane_t(scale * p0, v0, scale * a, nrm),
        )
        if scale == 1.0:
            base = t
            assert all(np.isfinite(x).sum() > 50 for x in t)
    for got, want in zip(t, base):
        np.testing.assert_array_equal(got, s * want)
    # Moeller-Trumbore's absolute epsilon breaks the scaling of small scenes.
    mt = [
        triangle.triangle_hits(x * p0, v0, x * q1, x * q2, x * q3, "moller-trumbore")[0]
        for x in (1.0, s)
    ]
    if k < 0:
        assert np.isfinite(mt[0]).sum() > 0 and np.isfinite(mt[1]).sum() == 0


# === Refraction: never NaN, the right decision, unit output === #


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: np.dtype(d).name)
def test_refraction_sweep_near_the_critical_angle(dtype):
    import mpmath

    mpmath.mp.dps = 40
    crit = mpmath.asin(mpmath.mpf(1) / mpmath.mpf(1.5))
    rot = catalogue._rotation(9)
    deltas = [s * d for d in (1e-3, 1e-6, 1e-9, 1e-12) for s in (-1, 1)]
    angles = [crit + d for d in deltas] + [
        mpmath.mpf(x) for x in (0, 1e-12, 0.3, 1.0, np.pi / 2 - 1e-9)
    ]
    v0 = np.array([rot @ [float(mpmath.sin(a)), -float(mpmath.cos(a)), 0.0] for a in angles])
    n = rot @ [0.0, 1.0, 0.0]
    for scale_v, scale_n in ((1.0, 1.0), (1e-4, 1e4), (1e4, 1e-4)):
        vs, ns = (scale_v * v0).astype(dtype), (scale_n * n).astype(dtype)
        for k in range(len(vs)):
            got = refraction.refract(vs[k], ns, 1.5, 1.0)
            exact = reference.refraction(vs[k], ns, 1.5)
            # Far enough from the critical angle for the dtype, the decision is exact.
            if abs(float(angles[k] - crit)) > 100 * _eps(dtype):
                assert (got is None) == exact["tir"], (k, float(angles[k] - crit))
            if got is not None:
                assert np.all(np.isfinite(got)) and got.dtype == dtype
                assert abs(np.linalg.norm(got.astype(float)) - 1) <= 4 * _eps(dtype)


def test_snell_kernel_never_nan_for_many_random_rays():
    rng = np.random.default_rng(3)
    n = rng.normal(size=(100_000, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    v0 = rng.normal(size=(100_000, 3))
    v0 /= np.linalg.norm(v0, axis=1)[:, None]
    n = np.where((np.sum(v0 * n, axis=1) > 0)[:, None], -n, n)
    for eta in (1.5, 1 / 1.5):
        v1, tir = refraction.snell(v0, n, eta)
        assert np.all(np.isfinite(v1))
        np.testing.assert_allclose(np.linalg.norm(v1, axis=1), 1, atol=4e-16)
        sin2_t = eta**2 * (1 - np.sum(v0 * n, axis=1) ** 2)
        clear = np.abs(sin2_t - 1) > 1e-12
        np.testing.assert_array_equal(tir[clear], sin2_t[clear] >= 1)


# === Long bounce sequences === #

PATHS = {p.name: p for p in catalogue.paths(quick=True)}


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: np.dtype(d).name)
@pytest.mark.parametrize("spawn", ["exclude", "offset"])
@pytest.mark.parametrize("name", ["mirror-sphere-1000", "parallel-mirrors-1000"])
def test_thousand_bounces_lose_nothing(name, spawn, dtype):
    out = report.check_path(PATHS[name], spawn, dtype)
    assert out["ok"], out
    if "angle_drift" in PATHS[name].tolerance:
        # The angle to the normal is kept. Each bounce may move the path by the
        # spawn's delta (SPAWN_ULPS = 16 rounding units of the scene's size,
        # ~2.3): 1000 bounces * 16 * eps * 2.3 * a factor 3 for the geometry.
        assert out["angle_drift"] < PATHS[name].tolerance["angle_drift"] * _eps(dtype)


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: np.dtype(d).name)
def test_corner_cube_returns_every_ray_anti_parallel(dtype):
    case = catalogue.paths(quick=False)[2]
    assert case.name == "corner-cube" and len(case.p0) > 1500
    out = report.check_path(case, "exclude", dtype)
    assert out["ok"] and out["hits_per_ray"] == [3], out
    assert out["max_return_error"] < 16 * _eps(dtype)


def test_corner_cube_seams_defeat_offset_and_t_min():
    # Rays hitting next to a fold: p1 lies within rounding of the other
    # mirror, and only backing up along the incoming ray ("exclude") puts the
    # next origin in front of it.
    case = PATHS["corner-cube"]
    for spawn in ("offset", "t_min"):
        assert report.check_path(case, spawn)["not_returned"] > 0


def test_translated_scene_needs_more_than_a_fixed_t_min():
    case = PATHS["exercise4-translated-1e7"]
    rows = {s: report.check_path(case, s) for s in SPAWN}
    assert rows["exclude"]["ok"] and rows["offset"]["ok"], rows
    assert rows["t_min"]["wrong_paths"] > 0
    assert rows["exclude"]["max_err_p"] < 1e-13


def test_float32_cannot_hold_exercise4_at_1e7():
    # float32 spacing at 1e7 is 1: the triangles (size ~5) are not resolved.
    # No method fixes this; only a larger dtype or coordinates relative to
    # the scene's centre do.
    out = report.check_path(PATHS["exercise4-translated-1e7"], "exclude", np.float32)
    assert out["wrong_paths"] > 0


# === float32 end to end === #


def test_float32_in_float32_out():
    f = np.float32
    p0, v0 = np.array([0.1, 0.2, -5.0], f), np.array([0.0, 0.1, 1.0], f)
    c, r = np.zeros(3, f), f(1.0)
    for m in sphere.METHODS:
        t1, t2 = sphere.sphere_roots(p0, v0, c, r, m)
        assert t1.dtype == t2.dtype == f
        assert all(x.dtype == f for x in sphere.sphere_surface(p0, v0, t1, c, r, m))
    q1, e1, e2 = np.zeros(3, f), np.array([1, 0, 0], f), np.array([0, 1, 0], f)
    for m in triangle.METHODS:
        assert all(x.dtype == f for x in triangle.triangle_hits(p0, v0, q1, q1 + e1, q1 + e2, m))
    for m in plane.METHODS:
        assert plane.plane_t(p0, v0, q1, np.array([0, 0, 1], f), m).dtype == f
    for m in refraction.METHODS:
        v1, _ = refraction.snell(np.array([0.6, -0.8, 0], f), np.array([0, 1, 0], f), 1 / 1.5, m)
        assert v1.dtype == f
    scene = Scene(
        [
            Sphere([0, 0, 0], 1, glass=1.5),
            Sphere([3, 0, 0], 1),
            Triangle([-2, -2, 3], [2, -2, 3], [0, 2, 3]),
            Plane([0, 0, -3], [0, 0, 1]),
        ]
    )
    for spawn in SPAWN:
        paths = Scene(scene.objects, spawn=spawn).trace_many(
            np.array([[-3, 0.3, 0.1], [1.5, 0.5, 0]], f), np.array([[1, 0, 0.1], [1, 0, 0]], f)
        )
        assert paths.points.dtype == paths.directions.dtype == f
        assert paths.count.min() >= 1


# === The sympy identities behind the robust forms === #


def test_robust_forms_equal_the_textbook_ones_in_exact_arithmetic():
    import sympy as sp

    d = sphere.derive_quadratic()
    assert d["check_vieta"] == (0, 0) and d["check_discriminant"] == 0
    assert d["check_near_root"] == 0 and d["check_offset"] == 0
    assert triangle.derive_watertight()["check"] == (0, 0, 0)
    assert triangle.derive_cramer()["check"] == (0, 0, 0)
    assert plane.derive_t()["check_difference"] == 0
    s = refraction.derive_snell()
    assert s["check_angles"] == sp.zeros(2, 1) and s["check_sin2"] == 0


def test_reference_tracer_reproduces_exercise4():
    tris = [Triangle((1, 0, 0), (5, 2, 3), (3, 5, 3)), Triangle((2, 1, 0), (7, 1, 2), (5, 5, 3))]
    points, directions, hits = reference.trace(tris, [1.0, 0.0, -2.0], [1.0, 1.0, 5.0], 10)
    assert hits == [0, 1, 0, 1]
    np.testing.assert_array_equal(
        np.round([[float(x) for x in p] for p in points], 4),
        [
            (1.4923, 0.4923, 0.4615),
            (2.5123, 1.2545, 0.3194),
            (3.1136, 1.4635, 1.7377),
            (4.9030, 2.4066, 1.7942),
        ],
    )


# === The "offset" spawn: an error bound, as in pbrt-v4 === #


def _far_eye_hits(dtype, dist, n=5000, seed=0):
    rng = np.random.default_rng(seed)
    tri = Triangle([-1, -1, 0], [1, -1, 0.1], [0, 1, -0.1])
    q1, q2, q3 = (x.astype(dtype) for x in (tri.q1, tri.q2, tri.q3))
    aim = np.column_stack([rng.uniform(-0.3, 0.3, (n, 2)), np.zeros(n)])
    d = np.array([0.3, 0.2, 1.0]) + 0.3 * rng.uniform(-1, 1, (n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    o, d = (aim - dist * d).astype(dtype), d.astype(dtype)
    t = triangle.triangle_hits(o, d, q1, q2, q3)[0]
    hit = np.isfinite(t)
    return tri, (q1, q2, q3), o[hit], d[hit], t[hit]


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: np.dtype(d).name)
@pytest.mark.parametrize("dist", [1e2, 1e4, 1e6])
def test_offset_bound_with_the_segment_origin_prevents_self_hits(dist, dtype):
    tri, (q1, q2, q3), o, d, t = _far_eye_hits(dtype, dist)
    assert len(t) > 4000
    p = o + t[:, None] * d
    n = np.where((d @ tri.normal > 0)[:, None], -tri.normal, tri.normal).astype(dtype)
    v1 = d - 2 * np.sum(d * n, axis=1)[:, None] * n
    po = Scene([tri], spawn="offset")._spawn(p, d, v1, n, np.max(np.abs(o), axis=1))
    again = triangle.triangle_hits(po, v1, q1, q2, q3)[0]
    assert not np.isfinite(again).any()


def test_offset_spawn_from_a_far_eye_never_self_intersects():
    tri, _, o, d, _ = _far_eye_hits(np.float64, 1e4)
    paths = Scene([tri], spawn="offset").trace_many(o, d, max_bounces=3)
    assert np.all(paths.count == 1)
