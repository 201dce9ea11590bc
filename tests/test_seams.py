"""Rays that meet a closed mesh on an edge or a vertex: the face met from the side
the ray comes from (`lesson.tracer.engine.seams`), in every tracer."""

import numpy as np
import pytest

import lesson
from lesson.tracer import shapes
from lesson.tracer.engine import bvh, seams
from lesson.tracer.kinds import mesh as mesh_kind
from lesson.tracer.kinds.mesh import seam_arrays

BACKENDS = ["numpy", "numba"]


def cube(inward=False, glass=None):
    """The mirror (or glass) cube [-1, 1]^3 as 12 triangles, outward unless `inward`."""
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    at = {tuple(p): i for i, p in enumerate(v.astype(int).tolist())}

    def quad(*corners):  # counter-clockwise seen from outside
        a, b, c, d = (at[p] for p in corners)
        return [[a, b, c], [a, c, d]]

    faces = (quad((-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1))
             + quad((-1, -1, -1), (1, -1, -1), (1, -1, 1), (-1, -1, 1))
             + quad((-1, 1, -1), (-1, 1, 1), (1, 1, 1), (1, 1, -1))
             + quad((-1, -1, -1), (-1, 1, -1), (1, 1, -1), (1, -1, -1))
             + quad((-1, -1, -1), (-1, -1, 1), (-1, 1, 1), (-1, 1, -1))
             + quad((1, -1, -1), (1, 1, -1), (1, 1, 1), (1, -1, 1)))  # fmt: skip
    faces = np.array(faces)
    return lesson.Mesh(v, faces[:, ::-1] if inward else faces, glass=glass)


def edge_points(n, rng):
    """n points exactly on the cube's 12 edges (two coordinates +-1, the third inside)."""
    p = rng.choice([-1.0, 1.0], size=(n, 3))
    p[np.arange(n), rng.integers(3, size=n)] = rng.uniform(-1, 1, n)
    return p


def origins(n, rng, r=5.0):
    g = rng.standard_normal((n, 3))
    return r * g / np.linalg.norm(g, axis=1)[:, None]


def _backend(backend):
    if backend == "numba" and not bvh.COMPILED:
        pytest.skip("numba is not installed")


def outside_after_each_event(mesh, paths):
    """Whether each ray is outside the mesh just after each of its events."""
    ok = np.ones(len(paths), dtype=bool)
    for i in range(len(paths)):
        m = paths.kept[i]
        p, v = paths.points[i, :m], paths.directions[i, :m]
        assert np.all(np.isfinite(p)) and np.all(np.isfinite(v))
        ok[i] = not mesh.contains(p + 1e-6 * v).any()
    return ok


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("where", ["edges", "vertices"])
def test_rays_aimed_at_a_mirror_cubes_edges_and_corners_reflect_away(backend, where):
    # From all round, about half of these rays only graze the cube (they see one face
    # at the edge, or one to three at the corner): before the rule, the search kept
    # whichever face rounded nearest, and the reflection off one met from behind sent
    # a fifth of them into the cube, trapped there to the last bounce.
    _backend(backend)
    rng = np.random.default_rng(3 if where == "edges" else 4)
    n = 600
    mesh = cube()
    target = edge_points(n, rng) if where == "edges" else rng.choice([-1.0, 1.0], size=(n, 3))
    o = origins(n, rng)
    paths = lesson.Scene([mesh], backend=backend).trace_many(o, target - o, 6)
    # A ray that sees every face at its target (in front of each face's plane there)
    # enters the solid between them: it must hit there (no seam leak). One that sees
    # some only grazes the cube, and may pass. One that sees none meets it before.
    on = np.abs(target) == 1
    front = on & (o * target > 1)
    through = np.all(front == on, axis=1)
    grazing = front.any(axis=1) & ~through
    assert through.mean() > 0.05 and grazing.mean() > 0.3
    hit = paths.count >= 1
    assert np.all(hit[through])
    assert hit[grazing].mean() > 0.3  # grazing rays that hit: the case at stake
    assert np.all(paths.count <= 2), np.bincount(paths.count)
    assert outside_after_each_event(mesh, paths).all()
    # The first event's face is met from the front: the ray comes from outside.
    sees = hit & front.any(axis=1)
    np.testing.assert_allclose(paths.points[sees, 0], target[sees], rtol=0, atol=1e-12)
    k = np.searchsorted(mesh.face_index, paths.faces[hit, 0])
    assert np.all(np.sum(mesh.normals[k] * (target - o)[hit], axis=1) < 0)
    # first_hits decides the same face.
    first = lesson.Scene([mesh], backend=backend).first_hits(o, target - o)
    assert np.array_equal(np.isfinite(first.t), hit)
    np.testing.assert_array_equal(first.faces[hit], paths.faces[hit, 0])


@pytest.mark.parametrize("backend", BACKENDS)
def test_rays_aimed_at_a_faceted_spheres_vertices_stay_outside(backend):
    _backend(backend)
    rng = np.random.default_rng(5)
    mesh = shapes.faceted_sphere([0, 0, 0], 1, subdivisions=1)
    n = 400
    target = mesh.vertices[rng.integers(len(mesh.vertices), size=n)]
    o = origins(n, rng)
    paths = lesson.Scene([mesh], backend=backend).trace_many(o, target - o, 6)
    hit = paths.count >= 1
    assert hit.mean() > 0.4
    assert np.all(paths.count < 6)
    k = np.searchsorted(mesh.face_index, paths.faces[hit, 0])
    assert np.all(np.sum(mesh.normals[k] * (target - o)[hit], axis=1) < 0)


def test_the_backends_meet_the_same_faces_on_the_seams():
    if not bvh.COMPILED:
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(6)
    n = 300
    for mesh in (cube(), cube(inward=True)):
        target = np.concatenate([edge_points(n, rng), rng.choice([-1.0, 1.0], size=(n, 3))])
        o = origins(2 * n, rng, r=rng.choice([0.5, 5.0]))  # inside and outside
        for dtype in (np.float64, np.float32):
            o_, d_ = o.astype(dtype), (target - o).astype(dtype)  # (the rays' dtype: the trace's)
            runs = [lesson.Scene([mesh], backend=b).trace_many(o_, d_, 4) for b in BACKENDS]
            np.testing.assert_array_equal(runs[0].count, runs[1].count)
            np.testing.assert_array_equal(runs[0].flat_faces, runs[1].flat_faces)


@pytest.mark.parametrize("backend", BACKENDS)
def test_rays_in_a_mirror_room_aimed_at_its_edges_stay_in_it(backend):
    # An inward cube is a room (sigma -1: its solid is all round it): a ray in it meets
    # both walls at an edge from their fronts, so the rule keeps the face found; every
    # ray stays in the room to its last bounce.
    _backend(backend)
    room = cube(inward=True)
    assert room.seams()[0] == -1
    rng = np.random.default_rng(7)
    n = 300
    target = edge_points(n, rng)
    o = rng.uniform(-0.9, 0.9, size=(n, 3))
    paths = lesson.Scene([room], backend=backend).trace_many(o, target - o, 8)
    assert np.all(paths.count == 8)  # a closed mirror room keeps every ray
    for i in range(n):
        p = paths.points[i]
        assert np.all(np.abs(p) <= 1 + 1e-12), i


def test_the_grazing_bound_is_one_in_the_kinds_and_the_engine():
    # (kept twice: kinds.mesh imports the engine's seams, which may not import it back)
    assert seams.GRAZE == mesh_kind.GRAZE == 2.0**-20


@pytest.mark.parametrize("scale", [1.0, 1e-150, 1e150])
def test_the_engines_winding_number_is_the_meshs(scale):
    # The seam rule decides a ray's side by engine.seams.winding, one face at a time in
    # compiled code; Mesh.winding is the numpy one that Mesh.contains and the glass
    # checks use. Points inside, outside and near the surface of two closed meshes.
    rng = np.random.default_rng(12)
    for mesh in (cube(), shapes.faceted_sphere([0.3, -0.2, 0.1], 1, subdivisions=2)):
        mesh = lesson.Mesh(mesh.vertices * scale, mesh.faces)
        points = scale * np.concatenate(
            [rng.uniform(-2, 2, (60, 3)), rng.uniform(-1.01, 1.01, (60, 3))]
        )
        flat = mesh._flat(np.float64)
        engine = [seams.winding(*flat, 0, len(mesh), *p) for p in points.tolist()]
        numpy = mesh.winding(points)
        assert np.all(np.isfinite(engine)) and np.all(np.isfinite(numpy))
        np.testing.assert_allclose(engine, numpy, rtol=0, atol=1e-12)
        assert set(np.round(numpy).tolist()) == {0.0, 1.0}  # (both sides were drawn)


def test_seam_arrays_tell_closed_consistent_meshes_and_their_neighbours():
    mesh = cube()
    sigma, across = mesh.seams()
    assert sigma == 1 and across.shape == (12, 3)
    kept = mesh.faces[mesh.face_index]
    for f in range(12):
        for e in range(3):
            g = across[f, e]
            a, b = kept[f, e], kept[f, (e + 1) % 3]
            sides = [(kept[g, j], kept[g, (j + 1) % 3]) for j in range(3)]
            assert (b, a) in sides  # the neighbour runs the side the other way
    assert cube(inward=True).seams()[0] == -1
    open_box = lesson.Mesh(mesh.vertices, mesh.faces[:-1])
    assert open_box.seams()[0] == 0 and np.all(open_box.seams()[1] == -1)
    flipped = mesh.faces.copy()
    flipped[0] = flipped[0, ::-1]  # one face the wrong way round: not consistent
    assert lesson.Mesh(mesh.vertices, flipped).seams()[0] == 0
    # Vertices given twice (a file's unwelded corners) count as one.
    v = mesh.vertices[mesh.faces].reshape(-1, 3)
    welded = lesson.Mesh(v, np.arange(len(v)).reshape(-1, 3))
    assert welded.seams()[0] == 1
    np.testing.assert_array_equal(welded.seams()[1], across)
    assert seam_arrays(kept, mesh.vertices, 0.0)[0] == 0  # no volume: no inside


def glass_events_are_consistent(mesh, o, d, paths):
    """Whether each ray's events at the glass mesh alternate as they must: a ray outside
    meets a face from the front and refracts in; inside, it meets faces from behind and
    refracts out or reflects totally (tir). (A ray entering twice at one point, or
    reflecting totally from outside, fails.)"""
    d0 = d / np.linalg.norm(d, axis=1)[:, None]
    for i in range(len(paths)):
        path, inside, v = paths.path(i), False, d0[i]
        for face, event, v1 in zip(path.faces, path.events, path.directions):
            front = v @ mesh.normals[np.searchsorted(mesh.face_index, face)] < 0
            if face < 0 or front == inside or (event == "tir" and not inside):
                return False
            inside ^= event == "refract"
            v = v1
    return True


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("far", [False, True])
def test_rays_aimed_at_glass_vertices_and_edges_enter_and_leave_once(backend, far):
    # Under "exclude", a ray that has just refracted in at a vertex meets the faces
    # through it again at t ~ delta. Two bugs sent it back through the face it had just
    # crossed: the silhouette rule, which took that face again as the one met from the
    # side of the (backed-up) origin, trapping rays at a prism's vertex for every one of
    # max_bounces events; and the rule's delta, which took the mesh's size where the
    # spawn had backed the origin up by the scene's (a far object makes it larger), so
    # that at an edge the ray entered twice. A far sphere changes the scene's size alone.
    _backend(backend)
    rng = np.random.default_rng(21 + far)
    for mesh in (lesson.prism(50, glass=1.6), cube(glass=1.7)):
        n = 240
        v, e = mesh.vertices, mesh.edges()
        w = rng.uniform(0, 1, (n, 1))
        pick = e[rng.integers(len(e), size=n)]
        target = v[pick[:, 0]] * w + v[pick[:, 1]] * (1 - w)  # on the edges, to rounding
        target[: n // 2] = v[rng.integers(len(v), size=n // 2)]  # and exactly at vertices
        o = target + origins(n, rng, r=4.0)
        objects = [mesh] + ([lesson.Sphere([0, -40, 0], 0.5)] if far else [])
        paths = lesson.Scene(objects, backend=backend).trace_many(o, target - o, 40)
        assert np.mean(paths.count >= 2) > 0.5
        assert glass_events_are_consistent(mesh, o, target - o, paths)
        assert np.all(paths.count < 40)  # none trapped (a cube or prism traps none from outside)
        if backend == "numba":  # the same events in both
            other = lesson.Scene(objects, backend="numpy").trace_many(o, target - o, 40)
            np.testing.assert_array_equal(paths.count, other.count)
            np.testing.assert_array_equal(paths.flat_faces, other.flat_faces)


@pytest.mark.parametrize("backend", BACKENDS)
def test_rays_aimed_at_a_glass_cubes_edges_and_corners_come_out(backend):
    # Glass decides entry or exit by the side of the face met: a grazing ray taken to
    # meet a face from behind was refracted as leaving the glass it had not entered, and
    # about 4 % of these rays ended inside the cube (38 of 881 that hit it, trapped to
    # the last of 50 events).
    _backend(backend)
    rng = np.random.default_rng(8)
    n = 400
    glass = cube(glass=1.5)
    for target in (edge_points(n, rng), rng.choice([-1.0, 1.0], size=(n, 3))):
        o = origins(n, rng)
        paths = lesson.Scene([glass], backend=backend).trace_many(o, target - o, 50)
        hit = np.flatnonzero(paths.count > 0)
        assert len(hit) > n / 2
        assert paths.count.max() < 50
        last = paths.kept[hit] - 1
        p, v = paths.points[hit, last], paths.directions[hit, last]
        assert np.all(np.isfinite(p)) and np.all(np.isfinite(v))
        assert not glass.contains(p + 1e-6 * v).any()


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("subdivisions", [1, 2, 3])
def test_a_convex_mirror_reflects_a_ray_from_outside_once_even_at_its_seams(backend, subdivisions):
    # After the reflection off a face, the ray is in front of it, and a convex solid lies
    # behind each of its faces: nothing is left to meet. At a convex edge or vertex the
    # "exclude" rule tested each neighbour that the reflected ray crosses to its other
    # side (a corner seen from inside reflects off it next); seen from outside, such a
    # neighbour lies behind the face left, and was met again at t ~ delta (8 to 12 rays
    # in 12000 aimed at a faceted sphere's vertices and edges reflected twice).
    _backend(backend)
    mesh = shapes.faceted_sphere([0.1, -0.2, 0.3], 1.5, subdivisions=subdivisions)
    kept = mesh.faces[mesh.face_index]
    pairs = np.sort(np.concatenate([kept[:, [0, 1]], kept[:, [1, 2]], kept[:, [2, 0]]]), axis=1)
    pairs = np.unique(pairs, axis=0)
    scene, n, grazing = lesson.Scene([mesh], backend=backend), 2000, 0
    for seed in range(3):
        rng = np.random.default_rng(100 * subdivisions + seed)
        s = rng.uniform(0, 1, (n, 1))
        a, b = mesh.vertices[pairs[rng.integers(len(pairs), size=n)]].transpose(1, 0, 2)
        targets = np.concatenate([mesh.vertices[rng.integers(len(mesh.vertices), size=n)],
                                  a + s * (b - a)])  # fmt: skip
        o = origins(2 * n, rng, r=6.0)
        d = targets - o
        paths = scene.trace_many(o, d, 4)
        hit = paths.count >= 1
        assert hit.mean() > 0.9
        assert paths.count.max() == 1, (seed, np.bincount(paths.count))
        k = np.searchsorted(mesh.face_index, paths.faces[hit, 0])
        cos = np.sum(mesh.normals[k] * d[hit], axis=1) / np.linalg.norm(d[hit], axis=1)
        grazing += np.sum(np.abs(cos) < 0.01)
    # Rays that graze their first face are among them: their hit point strays along the
    # face by up to eps |o| / |cos|, beyond a delta of p1's rounding alone from the
    # neighbours' planes (`kinds.mesh.GRAZE`; 3 of these rays at 80 faces were trapped so).
    assert grazing > 10
