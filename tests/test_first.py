"""`Scene.first_hits`: each ray's nearest hit, the decisions of `trace_many`'s first event.

Both backends answer it (the compiled one with `lesson.tracer.engine.first`,
which searches object after object over a block of rays and checks the rays
itself). Here: the same objects and faces as the first events of
`trace_many`, t such that o + t d is the event's point to the bit (but at a
sphere, whose point the tracer works out in the sphere's own frame), the two
backends within a few ulps, the lanes and the one-ray tests the same bits, and
bad rays refused with the numpy checks' messages.
"""

import numpy as np
import pytest

from lesson import Hits, InputError, Mesh, Plane, Scene, Sphere, Triangle
from lesson.numerics import catalogue
from lesson.tracer import scene as scene_module
from lesson.tracer.engine import first

BACKENDS = ["numpy", "numba"] if scene_module._numba_available() else ["numpy"]
needs_numba = pytest.mark.skipif(len(BACKENDS) < 2, reason="numba is not installed")
ULPS = 4
BOX_FACES = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
             [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]  # fmt: skip


def every_kind(seed, n):
    """Watertight and Moller-Trumbore triangles, spheres (one glass, one textbook), a
    plane and a box mesh (its faces numbered from 1: face 0 is degenerate, dropped),
    and n rays from around them towards their middle, a tenth of them from points
    on the first triangle (met again at t ~ 0, which "t_min" refuses)."""
    rng = np.random.default_rng(seed)
    objects = [Triangle(*(rng.uniform(-5, 5, 3) + rng.normal(scale=2, size=(3, 3))))
               for _ in range(5)]  # fmt: skip
    objects.append(Triangle(*rng.normal(scale=3, size=(3, 3)), method="moller-trumbore"))
    objects += [Sphere([0, 0, 0], 1.5), Sphere([3, 1, 0], 1.0, glass=1.4)]
    objects.append(Sphere([-3, -2, 0], 0.7, method="textbook"))
    objects.append(Plane([0, 0, -6], [0.1, 0.2, 1]))
    box = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    objects.append(Mesh(box + [-3, 2, 1], [[0, 0, 1], *BOX_FACES]))
    u = rng.normal(size=(n, 3))
    o = 8 * u / np.linalg.norm(u, axis=1)[:, None]
    d = rng.uniform(-3, 3, (n, 3)) - o
    w = rng.dirichlet([1, 1, 1], n // 10)
    o[: n // 10] = w @ np.array([objects[0].q1, objects[0].q2, objects[0].q3])
    return objects, o, d


def assert_first_events(scene, o, d):
    """scene.first_hits(o, d) against the first events of scene.trace_many(o, d, 1)."""
    hits = scene.first_hits(o, d)
    paths = scene.trace_many(o, d, max_bounces=1)
    oo, dd = scene._rays(o, d)
    assert isinstance(hits, Hits) and len(hits) == len(oo)
    assert hits.t.dtype == oo.dtype
    met = paths.count > 0
    assert np.array_equal(hits.hits >= 0, met)
    assert np.array_equal(hits.hits[met], paths.flat_hits)
    assert np.array_equal(hits.faces[met], paths.flat_faces)
    assert np.all(hits.faces[~met] == -1) and np.all(np.isposinf(hits.t[~met]))
    t = hits.t[met]
    assert np.all(np.isfinite(t)) and np.all(t > 0)
    point = oo[met] + t[:, None] * dd[met]
    sphere = np.array([scene.objects[j].kind == "sphere" for j in paths.flat_hits], dtype=bool)
    flat = ~sphere
    # Planes, triangles and meshes: the tracer's point is o + t d, rounded as here.
    assert np.array_equal(point[flat], paths.flat_points[flat])
    # Spheres: the tracer's point comes from the sphere's frame, within rounding of
    # o + t d (a unit d: the rounding of |o| and of t, as a vector).
    eps = np.finfo(oo.dtype).eps
    size = np.abs(oo[met][sphere]).max(axis=1) + t[sphere]
    error = np.abs(point[sphere] - paths.flat_points[sphere]).max(axis=1)
    assert np.all(error <= 64 * eps * size)
    return hits


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("spawn", scene_module.SPAWN)
def test_first_hits_are_trace_manys_first_events(backend, dtype, spawn):
    objects, o, d = every_kind(5, 3000)
    scene = Scene(objects, backend=backend, spawn=spawn)
    hits = assert_first_events(scene, o.astype(dtype), d.astype(dtype))
    assert len(np.unique(hits.hits)) == len(objects) + 1  # every object, and misses
    assert len(np.unique(hits.faces)) > 6 and 0 not in hits.faces  # numbered as given


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_the_catalogue_cases(backend, dtype):
    """The stiff cases (cancellation, grazing, far away, tiny), by every method of
    their kind: first_hits is the first event of trace_many."""
    for case in catalogue.CASES:
        x = case.cast(dtype)
        for method in case.surface.METHODS:
            if case.kind == "sphere":
                obj = Sphere(x["center"], x["r"], method=method)
            elif case.kind == "plane":
                obj = Plane(x["a"], x["n"], method=method)
            else:
                obj = Triangle(x["q1"], x["q2"], x["q3"], method=method)
            assert_first_events(Scene([obj], backend=backend), x["p0"][None], x["v0"][None])


@needs_numba
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_both_backends_agree(dtype):
    objects, o, d = every_kind(6, 3000)
    a, b = (Scene(objects, backend=k).first_hits(o.astype(dtype), d.astype(dtype))
            for k in ("numpy", "numba"))  # fmt: skip
    assert np.array_equal(a.hits, b.hits) and np.array_equal(a.faces, b.faces)
    met = a.hits >= 0
    assert np.all(np.isfinite(a.t[met])) and np.array_equal(np.isfinite(a.t), np.isfinite(b.t))
    spacing = np.spacing(np.maximum(a.t[met], b.t[met]))
    assert np.all(np.abs(a.t[met] - b.t[met]) <= ULPS * spacing)


@needs_numba
def test_the_lanes_and_one_ray_at_a_time_give_the_same_bits(monkeypatch):
    """Blocks of many rays test the watertight triangles and the small mesh (12 faces)
    in the lanes; with `first.LANES_MAX` = 0 the scalar code tests each triangle and
    searches the mesh's tree; in slices of 100 rays the blocks are too small for the
    lanes (fewer than LANES_MIN rays). The same bits every way."""
    objects, o, d = every_kind(7, 4096)
    scene = Scene(objects, backend="numba")
    whole = scene.first_hits(o, d)
    parts = [scene.first_hits(o[i : i + 100], d[i : i + 100]) for i in range(0, len(o), 100)]
    monkeypatch.setattr(first, "LANES_MAX", 0)
    unlaned = scene.first_hits(o, d)
    for name in ("t", "hits", "faces"):
        a = getattr(whole, name)
        for b in (np.concatenate([getattr(p, name) for p in parts]), getattr(unlaned, name)):
            assert np.array_equal(a.view(np.uint8), b.view(np.uint8)), name


@needs_numba
@pytest.mark.parametrize("scale", [1e-150, 1.0, 1e150])
def test_a_small_mesh_in_the_lanes_is_its_tree(scale, monkeypatch):
    """A mesh of at most LANES_MAX faces is tested face by face in the lanes, its tree
    left alone. Rays from inside a closed octahedron aimed at its vertices and at points
    of its edges (where faces tie, and the lower face must win), at three scales: every
    ray hits, and t, object and face are the tree's bits (LANES_MAX = 0)."""
    rng = np.random.default_rng(12)
    octahedron = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.0]])
    faces = [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [1, 0, 5], [2, 1, 5], [3, 2, 5], [0, 3, 5]]
    mesh = Mesh(scale * (octahedron + 0.1 * rng.normal(size=(6, 3))), faces)
    assert len(mesh) <= first.LANES_MAX
    v = mesh.vertices
    edges = [(a, b) for f in faces for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))]
    n = 3000
    pick = rng.integers(0, len(edges), n)
    w = rng.choice([0.0, 0.25, 0.5, 1.0], n)[:, None]
    target = (1 - w) * v[[edges[k][0] for k in pick]] + w * v[[edges[k][1] for k in pick]]
    o = scale * rng.uniform(-0.3, 0.3, (n, 3))
    scene = Scene([Sphere(scale * np.array([5.0, 5, 5]), scale), mesh], backend="numba")
    laned = scene.first_hits(o, target - o)
    assert np.all(laned.hits == 1) and np.all(np.isfinite(laned.t))
    monkeypatch.setattr(first, "LANES_MAX", 0)
    tree = scene.first_hits(o, target - o)
    for name in ("t", "hits", "faces"):
        a, b = getattr(laned, name), getattr(tree, name)
        assert np.array_equal(a.view(np.uint8), b.view(np.uint8)), name


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("seam", catalogue.SEAMS, ids=lambda s: s.name)
def test_no_ray_slips_through_a_seam(backend, seam):
    """Rays aimed at the shared edges and vertices of triangles, as separate Triangles
    and as one Mesh: every one hits (the watertight test, in lanes or not)."""
    p0, v0 = seam.rays(2500)
    for objects in ([Triangle(*t) for t in seam.triangles],
                    [Mesh(np.reshape(seam.triangles, (-1, 3)),
                          np.arange(3 * len(seam.triangles)).reshape(-1, 3))]):  # fmt: skip
        hits = Scene(objects, backend=backend).first_hits(p0, v0)
        assert np.all(hits.hits >= 0) and np.all(np.isfinite(hits.t))


@pytest.mark.parametrize("backend", BACKENDS)
def test_one_row_is_broadcast_and_lists_are_taken(backend):
    objects, o, d = every_kind(8, 50)
    scene = Scene(objects, backend=backend)
    whole = scene.first_hits(np.tile(o[0], (50, 1)), d)
    for a in (scene.first_hits(o[0], d), scene.first_hits(o[0].tolist(), d.tolist())):
        assert np.array_equal(a.t, whole.t) and np.array_equal(a.hits, whole.hits)
    one = scene.first_hits(o, d[3])
    assert np.array_equal(one.hits, scene.first_hits(o, np.tile(d[3], (50, 1))).hits)
    # float32 origins make float32 answers; float64 directions are rounded to them first.
    f32 = scene.first_hits(o.astype(np.float32), d)
    assert f32.t.dtype == np.float32
    assert np.array_equal(
        f32.hits, scene.first_hits(o.astype(np.float32), d.astype(np.float32)).hits
    )


@needs_numba
def test_the_rays_checked_in_blocks_have_the_bits_of_the_scenes_checks():
    """`engine.rays.unit_columns` (the vector loop that checks a block's rays as the
    search reads them) against `engine.rays.checked` (Scene._rays): directions of
    every size in the float range, with zero and negative-zero components, and the
    bad rays counted (NaN, inf, a zero direction)."""
    from lesson.tracer.engine import rays

    rng = np.random.default_rng(11)
    n = 4096
    o = rng.normal(size=(n, 3)) * 10.0 ** rng.integers(-300, 300, (n, 1))
    d = rng.normal(size=(n, 3)) * 10.0 ** rng.integers(-300, 300, (n, 1))
    d[::7, 0], d[::11, 1], d[::13, 2] = 0.0, -0.0, 5e-324
    checked_o, checked_d = rays.checked(o, d)
    columns = np.empty((9, 256))
    for i0 in range(0, n, 256):
        assert rays.unit_columns(o, d, i0, columns, True, False) == 0
        for c in range(3):
            assert np.array_equal(
                columns[c].view(np.uint64), checked_o[i0 : i0 + 256, c].view(np.uint64)
            )
            assert np.array_equal(
                columns[3 + c].view(np.uint64), checked_d[i0 : i0 + 256, c].view(np.uint64)
            )
    bad_o, bad_d = o[:256].copy(), d[:256].copy()
    bad_o[3, 1], bad_o[4, 2], bad_d[5, 0], bad_d[6, 1], bad_d[7] = (
        np.nan,
        np.inf,
        np.nan,
        -np.inf,
        0,
    )
    assert rays.unit_columns(bad_o, bad_d, 0, columns, True, False) == 5
    assert rays.unit_columns(o[:1], d, 256, columns, True, False) == 0  # one origin for all
    assert np.all(columns[0] == o[0, 0])


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_bad_rays_are_refused_by_name(backend, dtype):
    scene = Scene([Sphere([0, 0, 5], 1)], backend=backend)
    o, d = np.zeros((4000, 3), dtype), np.tile(np.array([0, 0, 1], dtype), (4000, 1))
    bad_o, bad_d = o.copy(), d.copy()
    bad_o[2345, 1] = np.nan
    bad_d[17] = 0
    with pytest.raises(InputError, match="origins"):
        scene.first_hits(bad_o, d)
    with pytest.raises(InputError, match="directions"):
        scene.first_hits(o, bad_d)
    with pytest.raises(InputError, match="shape"):
        scene.first_hits(o[:10], d[:11])
    with pytest.raises(InputError, match="directions"):
        scene.first_hits(o, "up")
    assert scene.first_hits(o, d).t.tolist() == [4.0] * 4000  # (and the good rays are fine)


def test_an_empty_scene_and_no_rays():
    for backend in BACKENDS:
        hits = Scene([], backend=backend).first_hits(np.zeros((3, 3)), [1.0, 0, 0])
        assert hits.hits.tolist() == [-1] * 3 and np.all(np.isposinf(hits.t))
        none = Scene([Sphere([0, 0, 0], 1)], backend=backend).first_hits(np.zeros((0, 3)),
                                                                       np.zeros((0, 3)))  # fmt: skip
        assert len(none) == 0
