"""Triangle meshes: the scalar kernels against numpy, the BVH against brute force,
no seam leaks on a closed mesh, scene files and validation. No timings here."""

import json
import warnings

import numpy as np
import pytest

import lesson
from lesson import InputError, Mesh
from lesson.numerics import catalogue
from lesson.numerics.reference import trace as exact_trace
from lesson.tracer.engine import bvh
from lesson.tracer.engine import triangle as scalar
from lesson.tracer.kinds import mesh as mesh_kind
from lesson.tracer.kinds.left import Left
from lesson.tracer.scenefile import SceneFileError, load_scene, parse_scene
from lesson.triangle import METHODS, triangle_hits

DTYPES = (np.float64, np.float32)


def _scalar(method, p0, v0, q, dtype):
    f = lambda x: [float(c) for c in np.ravel(x)]  # noqa: E731
    return scalar.triangle_tuv(
        scalar.METHOD_IDS[method], *f(p0), *f(v0), *f(q), dtype == np.float32
    )


def _ulps(a, b, dtype):
    return abs(float(a) - float(b)) / float(np.spacing(dtype(abs(float(b)))))


def _cases():
    for case in catalogue.CASES:
        if case.kind == "triangle":
            x = case.inputs
            yield case.name, x["p0"], x["v0"], np.array([x["q1"], x["q2"], x["q3"]])


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("method", ("watertight", "moller-trumbore"))
def test_scalar_kernel_matches_numpy_on_the_catalogue_and_random(method, dtype):
    rng = np.random.default_rng(5)
    inputs = [(p0, v0, q) for _, p0, v0, q in _cases()]
    for _ in range(400):
        p0, v0 = rng.normal(size=(2, 3))
        q = rng.normal(size=(3, 3))
        if rng.random() < 0.5:  # aim at a vertex or an edge's midpoint
            v0 = (q[0] + rng.integers(0, 2) * 0.5 * (q[1] - q[0])) - p0
        inputs.append((p0, v0, q))
    for p0, v0, q in inputs:
        p0, v0, q = (np.asarray(x, dtype=np.float64).astype(dtype) for x in (p0, v0, q))
        t, t2, t3 = (float(x) for x in triangle_hits(p0, v0, q[0], q[1], q[2], method))
        ts, s2, s3 = _scalar(method, p0, v0, q, dtype)
        assert np.isfinite(ts) == np.isfinite(t), (p0, v0, q)
        if np.isfinite(t):
            assert _ulps(ts, t, dtype) <= 4
            assert _ulps(s2, t2, dtype) <= 4 or abs(s2 - t2) < 1e-300
            assert _ulps(s3, t3, dtype) <= 4 or abs(s3 - t3) < 1e-300


@pytest.mark.parametrize("scale", [2.0**-400, 1e-150, 1.0, 3e7, 1e150, 2.0**290, 2.0**310])
def test_the_clear_miss_shortcut_never_drops_a_hit(scale):
    """The compiled watertight test first asks `_clear_miss` whether rounding can decide
    the miss at all; it must never say so for a ray the full test counts as a hit.
    Rays aimed within a few ulps of an edge or a vertex, from origins near and far,
    at scales across the float range (beyond 2**300 the shortcut stands aside): the
    kernel, shortcut and all, decides as numpy's triangle_hits does."""
    rng = np.random.default_rng(int(np.log2(scale)) % 1000)
    q = rng.normal(size=(300, 3, 3))
    edge = rng.integers(0, 3, 300)
    s = rng.uniform(0, 1, (300, 1)) * (rng.random((300, 1)) < 0.8)  # 20 %: a vertex
    rows = np.arange(300)
    aim = q[rows, edge] + s * (q[rows, (edge + 1) % 3] - q[rows, edge])
    aim *= 1 + rng.integers(-4, 5, (300, 3)) * 2.0**-52  # a few ulps either side
    p0 = aim + rng.normal(size=(300, 3)) * rng.choice([1e-6, 1.0, 1e6], (300, 1))
    q, aim, p0 = q * scale, aim * scale, p0 * scale
    v0 = aim - p0
    assert np.isfinite(q).all() and np.isfinite(v0).all()
    # (also with no scaling of v0: the kernel scales each direction on its own)
    t_np = triangle_hits(p0, v0, q[:, 0], q[:, 1], q[:, 2], "watertight")[0]
    t_sc = np.array([_scalar("watertight", a, b, c, np.float64)[0] for a, b, c in zip(p0, v0, q)])
    hits = np.isfinite(t_np)
    assert 0.2 < hits.mean() < 0.8  # near the edges: both answers come up often
    np.testing.assert_array_equal(np.isfinite(t_sc), hits)
    np.testing.assert_allclose(t_sc[hits], t_np[hits], rtol=4 * 2.0**-52)
    # And the shortcut does its job: a clear miss (a ray down past the triangle
    # (0,0,0) (1,0,0) (0,1,0), from (2, 2, 1)) is caught, within its range.
    frame = scalar._shear(0.0, 0.0, -1.0, False)[:4]
    corners = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]]) - [2.0, 2.0, 1.0]
    assert scalar._clear_miss(*frame, *(corners * scale).ravel()) == (scale <= 2.0**300)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_ray_in_the_plane_of_a_box_face_keeps_the_box(backend):
    """A ray lying in the plane of a face of the BVH's box (d's component 0 there, of
    either sign, 1 / d = +-inf) meets a triangle standing on that face at its edge:
    the slab test must keep the box for -0 as for +0 (it once lost it for -0)."""
    if backend == "numba" and not bvh.COMPILED:
        pytest.skip("numba is not installed")
    for axis in range(3):
        for top in (1.0, -1.0):  # the edge on the box's low face, or on its high one
            q = np.array([[0.5, -1, 0], [0.5, 1, 0], [0.5, 0, top]])
            mesh = Mesh(np.roll(q, axis, axis=1), [[0, 1, 2]])
            for zero in (0.0, -0.0):
                p0 = np.roll([[-1.0, 0.0, 0.0]], axis, axis=1)
                v0 = np.roll([[1.0, 0.0, zero]], axis, axis=1)
                assert np.signbit(v0).any() == np.signbit(zero)
                paths = lesson.Scene([mesh], backend=backend).trace_many(p0, v0, 1)
                assert paths.count[0] == 1, (axis, top, zero)


def test_a_nodes_four_boxes_at_once_are_its_four_box_tests_sorted():
    """`bvh._children` (the four children's slab tests as vector operations, sorted as
    integers) gives `_child_entry`'s t for each child, rounded down by at most three
    ulps, nearest first (ties by slot),
    each with its code: random boxes, empty slots (lo inf, hi -inf), equal boxes, rays
    with a component 0 of either sign lying in a slab's plane (NaN slabs), origins
    inside and outside, every reach."""
    if not bvh.COMPILED:
        pytest.skip("numba is not installed")
    from numba import njit

    @njit
    def both(mesh_f, mesh_i, k, at_boxes, o, inv, reach):
        near = 12 * int(inv[0] < 0), 4 + 12 * int(inv[1] < 0), 8 + 12 * int(inv[2] < 0)
        args = (*near, o[0], o[1], o[2], inv[0], inv[1], inv[2], reach, bvh.WIDEN)
        four = bvh._children(mesh_f, mesh_i, k, at_boxes, *args)
        each = [bvh._child_entry(mesh_f, at_boxes + 24 * k, c, *args) for c in range(4)]
        return np.array(four[1::2]), np.array(four[0::2]), np.array(each)

    rng = np.random.default_rng(11)
    entered = 0
    for trial in range(3000):
        lo = rng.normal(size=(3, 4)) * 2
        hi = lo + rng.exponential(size=(3, 4))
        if trial % 5 == 0:
            lo[:, trial % 4], hi[:, trial % 4] = np.inf, -np.inf  # an empty slot
        if trial % 7 == 0:  # two children's boxes alike: equal t, the lower slot first
            lo[:, 3], hi[:, 3] = lo[:, 1], hi[:, 1]
        k, at_boxes = int(rng.integers(3)), 7  # (not at the start: the offsets are read)
        rows = rng.normal(size=(3, 24))
        rows[k] = np.concatenate([lo.ravel(), hi.ravel()])
        mesh_f = np.concatenate([rng.normal(size=at_boxes), rows.ravel()])
        info = rng.integers(0, 50, size=(3, 8))
        info[:, 4:] *= rng.integers(0, 2, size=(3, 4))  # count 0: an inner node
        mesh_i = info.ravel().astype(np.int64)
        o = rng.normal(size=3) * 2
        c = (trial + 1) % 4  # aimed near a child's box (never the empty slot)
        d = (lo[:, c] + hi[:, c]) / 2 - o + rng.normal(size=3) * 0.2
        if trial % 3 == 0:  # in a slab's plane: 0 * inf
            axis = trial % 3
            d[axis] = rng.choice([0.0, -0.0])
            o[axis] = lo[axis, rng.integers(4)]
        inv = np.array([bvh._recip(x) for x in d])
        t, codes, each = both(mesh_f, mesh_i, k, at_boxes, o, inv, rng.exponential() * 10)
        keys = each.view(np.int64) & ~3  # t's bits, the two lowest cleared (t >= 0)
        order = sorted(range(4), key=lambda c: (keys[c], c))
        assert [each[c] == np.inf for c in order] == list(t == np.inf), trial
        near = np.isfinite(t)
        bits, exact = t.view(np.int64), each[order].view(np.int64)
        assert np.all(bits[near] <= exact[near]) and np.all(exact[near] - bits[near] <= 3), trial
        assert np.all(t[:-1] <= t[1:]), trial
        want = [info[k, c] if info[k, 4 + c] == 0 else -2 - 4 * k - c for c in order]
        assert list(codes[near]) == list(np.array(want)[near]), trial
        entered += int(near.sum())
    assert 1000 < entered < 11000  # boxes entered and missed, thousands of each


@pytest.mark.parametrize("dtype", DTYPES)
def test_scalar_solve_matches_numpy_away_from_the_edges(dtype):
    # LU written out against LAPACK: the same decisions where rounding cannot
    # decide them, and t close (solve is ill-conditioned for grazing rays).
    rng = np.random.default_rng(6)
    for _ in range(300):
        p0, v0 = rng.normal(size=(2, 3)).astype(dtype)
        q = rng.normal(size=(3, 3)).astype(dtype)
        t, t2, t3 = (float(x) for x in triangle_hits(p0, v0, q[0], q[1], q[2], "solve"))
        ts = _scalar("solve", p0, v0, q, dtype)[0]
        assert np.isfinite(ts) == np.isfinite(t)
        if np.isfinite(t):
            assert ts == pytest.approx(t, rel=1e-9 if dtype == np.float64 else 1e-3)


def test_scalar_kernel_over_the_float_range():
    q = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    for s in (1e-300, 1e-150, 1.0, 1e150, 1e300):
        p0, v0 = np.array([0.25, 0.25, 1.0]) * s, np.array([0.0, 0.0, -1.0])
        for method in METHODS:
            t = float(triangle_hits(p0, v0, *(q * s), method)[0])
            ts = _scalar(method, p0, v0, q * s, np.float64)[0]
            assert np.isfinite(ts) == np.isfinite(t)
            if np.isfinite(t):
                assert _ulps(ts, t, np.float64) <= 4


def _random_mesh(rng, faces):
    c = rng.uniform(-1, 1, size=(faces, 1, 3))
    q = c + 0.15 * rng.normal(size=(faces, 3, 3))
    return q.reshape(-1, 3), np.arange(3 * faces).reshape(-1, 3)


@pytest.mark.parametrize("faces", (1, 7, 60, 300))
def test_bvh_matches_brute_force(faces):
    rng = np.random.default_rng(faces)
    vertices, f = _random_mesh(rng, faces)
    q = [np.ascontiguousarray(vertices[f[:, k]]) for k in range(3)]
    tree = bvh.build(*q)
    n = 1500
    o = rng.normal(size=(n, 3)) * 2
    d = rng.uniform(-1, 1, size=(n, 3)) - 0.3 * o
    d[:100, 0] = 0  # rays in the planes of box faces: zero components
    d[100:150, :2] = 0
    tm, skip = np.full(n, np.inf), np.full(n, -1)
    for method in METHODS:
        mid = scalar.METHOD_IDS[method]
        t1, f1 = bvh.nearest_many(*tree.flat, mid, o, d, tm, skip)
        t2, f2 = bvh.brute_many(*q, mid, o, d, tm, skip)
        np.testing.assert_array_equal(t1, t2)
        np.testing.assert_array_equal(f1, f2)
        assert faces < 60 or np.isfinite(t1).sum() > n // 20
        if method == "solve":
            continue  # LAPACK and the written-out LU round differently
        # ... and the numpy brute force of the kind (no numba needed).
        mesh = Mesh(vertices, f, method=method)
        t3, k3 = mesh._brute_numpy(o, d, method, skip, tm)
        np.testing.assert_array_equal(t3, t2)
        np.testing.assert_array_equal(k3, f2)


@pytest.mark.parametrize("s", (2.0**-1030, 1e-200, 1e200, 2.0**1020))
def test_bvh_splits_do_not_depend_on_the_meshs_scale(s):
    # The SAH's areas would underflow to 0 or overflow to inf at these scales, and
    # its splits degrade to halving by count; scaled, the tree is the same at any size.
    rng = np.random.default_rng(11)
    vertices, f = _random_mesh(rng, 200)
    q = [np.ascontiguousarray(vertices[f[:, k]]) for k in range(3)]
    one = bvh.build(*q)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow or underflow warning either
        scaled = bvh.build(*(x * s for x in q))
    np.testing.assert_array_equal(scaled.nodes_info, one.nodes_info)
    np.testing.assert_array_equal(scaled.tri_face, one.tri_face)
    assert np.all(scaled.nodes_lo <= scaled.nodes_hi)


def _grid(k):
    """k x k unit right triangles side by side in the plane z = 0 (equal boxes, ties)."""
    x, y = np.meshgrid(np.arange(k, dtype=float), np.arange(k, dtype=float))
    q1 = np.column_stack([x.ravel(), y.ravel(), np.zeros(k * k)])
    return [q1, q1 + [1, 0, 0], q1 + [0, 1, 0]]


@pytest.mark.skipif(not scalar.COMPILED, reason="numba is not installed")
@pytest.mark.parametrize("case", ["soup 7", "soup 300", "soup 3000", "one centroid", "grid",
                                  "tiny", "deep"])  # fmt: skip
def test_the_compiled_build_is_the_numpy_build(case):
    # The compiled split (meshes from BUILD_COMPILED faces) makes the numpy one's
    # decisions in the same arithmetic: the same tree, node for node.
    rng = np.random.default_rng(len(case))
    if case.startswith("soup"):
        vertices, f = _random_mesh(rng, int(case.split()[1]))
        q = [vertices[f[:, k]] for k in range(3)]
    elif case == "one centroid":  # no split by the bins: halving by count throughout
        q = [np.zeros((50, 3)), np.tile([1.0, 0, 0], (50, 1)), np.tile([0, 1.0, 0], (50, 1))]
    elif case == "grid":
        q = _grid(30)
    elif case == "tiny":
        q = [x * 2.0**-1040 for x in _grid(12)]
    else:  # centroids at 13**-i: the bins split one off at a time, past MAX_DEPTH
        c = 13.0 ** -np.arange(150)[:, None] * [1.0, 1.0, 1.0]
        q = [c, c + 1e-3 * np.array([1.0, 0, 0]) * c, c + 1e-3 * np.array([0, 1.0, 0]) * c]
    inputs = bvh._boxes(*(np.ascontiguousarray(x, dtype=np.float64) for x in q))
    numpy_tree = bvh._split_numpy(*inputs)
    compiled_tree = bvh._split_compiled(*inputs)
    for a, b in zip(numpy_tree, compiled_tree):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    assert len(numpy_tree[2]) == 2 * len(q[0]) - 1
    if case == "deep":  # ... and then halving by count
        assert _depth(numpy_tree[2]) > bvh.MAX_DEPTH
    # ... and so is the widening (compiled from BUILD_COMPILED faces, else as Python).
    scale = bvh._scaling(inputs[0], inputs[1])
    args = (*numpy_tree[:3], scale(numpy_tree[0]), scale(numpy_tree[1]))
    for a, b in zip(bvh._widen(*args), bvh._widen.py_func(*args)):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)


def test_a_tree_deeper_than_the_bins_go_is_traced_as_brute_force():
    # A chain of faces at 13**-i: the bins peel them off one by one past MAX_DEPTH, and
    # halving by count takes the rest: the deepest tree the build makes, and the
    # traversal's stack must hold three children put off at each of its levels.
    c = 13.0 ** -np.arange(150)[:, None] * [1.0, 1.0, 1.0]
    q = [c, c + 1e-3 * np.array([1.0, 0, 0]) * c, c + 1e-3 * np.array([0, 1.0, 0]) * c]
    tree = bvh.build(*q)
    depth = np.zeros(len(tree), dtype=int)
    for k in range(len(tree)):
        inner = tree.nodes_info[k, 4:] == 0
        depth[tree.nodes_info[k, :4][inner]] = depth[k] + 1
    assert depth.max() > bvh.MAX_DEPTH // 3 and 3 * (depth.max() + 1) <= bvh.STACK
    # Each face, from above its centroid straight down (no other face shares its x, y).
    o = (q[0] + q[1] + q[2]) / 3 + [0, 0, 1] * c
    d = np.tile([0.0, 0.0, -1.0], (len(c), 1))
    tm, skip = np.full(len(c), np.inf), np.full(len(c), -1)
    t1, f1 = bvh.nearest_many(*tree.flat, scalar.WATERTIGHT, o, d, tm, skip)
    t2, f2 = bvh.brute_many(*q, scalar.WATERTIGHT, o, d, tm, skip)
    assert np.all(np.isfinite(t1)) and f1.tolist() == list(range(len(c)))
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(f1, f2)


def _depth(info):
    """The depth of the deepest node of a tree's nodes_info (children after parents)."""
    depth = np.zeros(len(info), dtype=int)
    for k in range(len(info)):
        if info[k, 1] == 0:
            depth[k + 1] = depth[info[k, 0]] = depth[k] + 1
    return depth.max()


def _at_vertices(k, seed, count=300):
    """(mesh, o, d): rays aimed exactly at vertices shared by several faces, so that
    every face there is hit at the same exact t and rounding decides which t is
    lowest: the catalogue's hexagon fan (six faces in a plane) and pyramid apex,
    and every vertex of an icosphere in general position, from outside."""
    rng = np.random.default_rng(seed)
    if k < 2:
        seam = {s.name: s for s in catalogue.SEAMS}[("coplanar-vertex", "folded-vertex")[k]]
        t = seam.triangles
        o, d = seam.rays(count, seed=seed)
        return Mesh(t.reshape(-1, 3), np.arange(3 * len(t)).reshape(-1, 3)), o, d
    v, f = _icosphere(2)
    mesh = Mesh(v @ _rotation(4).T + [0.2, 0.1, -0.3], f)
    aim = np.repeat(mesh.vertices, 2, axis=0)
    centre = mesh.vertices.mean(axis=0)
    o = centre + 3 * (aim - centre) + 0.3 * rng.normal(size=aim.shape)  # nearly radial
    return mesh, o, aim - o


@pytest.mark.parametrize("k", range(3))
def test_every_search_gives_a_tie_at_a_vertex_to_the_lower_face(k, monkeypatch):
    """The BVH (compiled and as Python), compiled brute force and numpy's brute force
    find the same t and face for rays through shared vertices: a face hit at the
    best t exactly is never pruned by its box, whose entry t rounds differently."""
    mesh, o, d = _at_vertices(k, seed=k)
    n = len(o)
    tm, skip = np.full(n, np.inf), np.full(n, -1)
    tree = mesh.bvh().flat
    q = mesh._q64(np.float64)
    t1, f1 = bvh.nearest_many(*tree, scalar.WATERTIGHT, o, d, tm, skip)
    t2, f2 = bvh.brute_many(*q, scalar.WATERTIGHT, o, d, tm, skip)
    t3, f3 = mesh._brute_numpy(o, d, "watertight", skip, tm)
    assert np.all(np.isfinite(t2)) and np.all(f2 >= 0)
    for t, f in ((t1, f1), (t3, f3)):
        np.testing.assert_array_equal(t, t2)
        np.testing.assert_array_equal(f, f2)
    # The search's loop as Python (its search compiled where numba is), for a few rays.
    monkeypatch.setattr(bvh, "_search_many", getattr(bvh._search_many, "py_func", bvh._search_many))
    m = 40
    t4, f4 = bvh.nearest_many(*tree, scalar.WATERTIGHT, o[:m], d[:m], tm[:m], skip[:m])
    np.testing.assert_array_equal(f4, f2[:m])


@pytest.mark.parametrize("k", range(3))
@pytest.mark.parametrize("method", ["watertight", "moller-trumbore"])
def test_the_numpy_backends_face_searches_are_brute_forces(k, method, monkeypatch):
    """The numpy backend finds the face at a hit's t (`Mesh._faces_at`) and the next
    hit of a ray that has just left the mesh (`Mesh._again`) with the BVH
    (`bvh.faces_at_many`, `again_many`): the same faces and t as brute force, on rays
    through vertices shared by several faces and on a mirror's inside. (Without
    numba the tree is searched from BVH_MIN_FACES_PYTHON faces: here from any.)"""
    monkeypatch.setattr(mesh_kind, "BVH_MIN_FACES_PYTHON", 0)
    mesh, o, d = _at_vertices(k, seed=10 + k)
    if k == 2:  # the icosphere's vertices also from inside: reflected, they meet it again
        aim = o + d
        inside = aim.mean(axis=0) + 0.1 * np.random.default_rng(k).normal(size=aim.shape)
        o, d = np.concatenate([o, inside]), np.concatenate([d, aim - inside])
    t, _ = mesh._nearest(o, d, method)
    hit = np.flatnonzero(np.isfinite(t))
    assert len(hit) > len(o) // 2
    o, d, t = o[hit], d[hit], t[hit]
    n = len(o)
    brute = mesh._brute_numpy(o, d, method, np.full(n, -1), np.full(n, np.inf), near_t=t)[1]
    faces = mesh._faces_at(o, d, t, method)
    assert np.all(faces >= 0)
    np.testing.assert_array_equal(faces, brute)
    # From each hit point, reflected: the ray leaves the face it hit (and its
    # neighbours through that vertex) and must be found again from the backed-up origin.
    p1 = o + t[:, None] * d
    normals = mesh.normals[faces]
    dn = np.sum(d * normals, axis=1, keepdims=True)
    v1 = d - 2 * dn * normals
    inward = np.sum(v1 * normals, axis=1) < 0
    scale = np.maximum(np.max(np.abs(p1), axis=1), mesh.extent())
    delta = mesh_kind.SPAWN_ULPS * np.finfo(np.float64).eps * scale
    back = p1 - delta[:, None] * v1
    left = Left(np.zeros(n, dtype=int), np.zeros(n, dtype=int), inward, p1, delta=delta)
    t_again = mesh._again(back, left, v1, method)
    t_brute = mesh._brute_numpy(back, v1, method, np.full(n, -1), np.full(n, np.inf),
                                delta=delta, p1=p1, inward=inward)[0]  # fmt: skip
    assert not np.any(np.isnan(t_again))
    if k == 2:
        assert np.mean(np.isfinite(t_again)) > 0.3
    np.testing.assert_array_equal(t_again, t_brute)


@pytest.mark.parametrize("k", range(3))
def test_a_ray_and_its_batch_report_the_same_faces_at_vertices(k):
    """`trace` (the one-ray engine, compiled or plain Python) and `trace_many` (both
    backends) agree on the face at every event of rays through shared vertices."""
    mesh, o, d = _at_vertices(k, seed=10 + k, count=120)
    scene = lesson.Scene([mesh], backend="auto")
    many = scene.trace_many(o, d, max_bounces=4)
    assert np.all(many.count >= 1)
    if scene.backend == "numba":  # numpy's tracer finds each face again from its t
        numpy_many = scene.using("numpy").trace_many(o, d, max_bounces=4)
        assert np.array_equal(numpy_many.flat_faces, many.flat_faces)
    for i in range(0, len(o), max(1, len(o) // 60)):
        assert np.array_equal(scene.trace(o[i], d[i], max_bounces=4).faces, many.path(i).faces)


def _icosphere(subdivisions=2):
    t = (1 + 5**0.5) / 2
    v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
         [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]  # fmt: skip
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]  # fmt: skip
    v = [np.array(x, float) / np.linalg.norm(x) for x in v]
    for _ in range(subdivisions):
        mid, out = {}, []

        def middle(a, b, mid=mid):
            key = (min(a, b), max(a, b))
            if key not in mid:
                m = v[a] + v[b]
                v.append(m / np.linalg.norm(m))
                mid[key] = len(v) - 1
            return mid[key]

        for a, b, c in f:
            ab, bc, ca = middle(a, b), middle(b, c), middle(c, a)
            out += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        f = out
    return np.array(v), np.array(f)


def _rotation(seed):
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("shape", ("octahedron", "icosphere"))
def test_no_seam_leaks_on_a_closed_mesh(shape, dtype):
    if shape == "octahedron":
        v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.0]])
        f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                      [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])  # fmt: skip
    else:
        v, f = _icosphere(2)  # 320 faces: the BVH
    v = v @ _rotation(3).T + [0.3, -0.2, 0.1]  # general position
    mesh = Mesh(v.astype(dtype).astype(np.float64), f)
    rng = np.random.default_rng(0)
    edges = np.unique(
        np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), 1), axis=0
    )
    s = rng.uniform(0.02, 0.98, size=(len(edges), 1))
    aims = [
        mesh.vertices[edges[:, 0]] + s * (mesh.vertices[edges[:, 1]] - mesh.vertices[edges[:, 0]])
    ]
    aims.append(mesh.vertices)  # every vertex
    aim = np.concatenate(aims).astype(dtype)
    for seed in range(3):
        # From outside (nearly radial, so that every ray crosses the surface rather
        # than grazing a vertex or a silhouette edge) and from inside points.
        r = np.random.default_rng(seed)
        centre = mesh.vertices.mean(axis=0)
        p_out = centre + 3 * (aim - centre) + 0.1 * r.normal(size=aim.shape)
        p_in = centre + 0.2 * r.normal(size=aim.shape)
        for p0 in (p_out, p_in):
            p0 = p0.astype(dtype)
            d = (aim - p0).astype(dtype)
            t, face = mesh.nearest(p0, d)
            assert np.all(face >= 0), f"{np.sum(face < 0)} leaks of {len(face)}"
    if len(mesh) >= mesh_kind.BVH_MIN_FACES:
        # The same rays through the BVH and brute force (the compiled kernels).
        tree = mesh.bvh()
        o = np.ascontiguousarray(p_out, dtype=np.float64)
        dd = np.ascontiguousarray(aim - p_out, dtype=np.float64)
        n = len(o)
        tb, fb = bvh.nearest_many(*tree.flat, 2, o, dd, np.full(n, np.inf), np.full(n, -1))
        assert np.all(fb >= 0)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("far", [3.0, 100.0, 1e4])
def test_a_ray_from_far_away_leaves_the_face_it_hit(backend, far):
    """p1 = o + t d rounds in units of |o| as well as of |p1|: from far away (the
    camera 100 or 1e4 sizes off) a ray must still leave the face it hit and, at an
    edge, its neighbour. A closed convex mirror reflects each ray once; a glass one
    takes each ray aimed near an edge in and lets it out on the far side (the delta
    of "exclude" once ignored |o|: a fifth of such rays met a face again at t ~ 1e-14
    and were trapped inside). trace_tree steps as the numpy tracer."""
    if backend == "numba" and not bvh.COMPILED:
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(int(far))
    u = rng.standard_normal((500, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    aim = rng.uniform(-0.6, 0.6, (500, 3))
    ball = lesson.faceted_sphere([0.2, -0.1, 0.3], 1, subdivisions=1)
    count = lesson.Scene([ball], backend=backend).trace_many(aim + far * u, -u, 10).count
    assert count.max() == 1 and count.sum() > 200, (count.max(), count.sum())
    glass = lesson.faceted_sphere([0, 0, 0], 1, subdivisions=1, glass=1.5)
    q, e = glass.vertices, glass.edges()
    edge = (q[e[:, 0]] + q[e[:, 1]]) / 2  # each edge's midpoint, from outside and aslant
    n = edge / np.linalg.norm(edge, axis=1)[:, None]
    side = np.cross(n, [0.3, 0.5, 0.8])
    d = -(n + 0.3 * side / np.linalg.norm(side, axis=1)[:, None])
    paths = lesson.Scene([glass], backend=backend).trace_many(edge - far * d, d, 20)
    for i in range(len(edge)):
        path = paths.path(i)
        assert path.events[0] == "refract" and "refract" in path.events[1:], (i, path.events)
        gap = np.linalg.norm(path.points[1] - path.points[0])  # in, then out
        assert gap > 1e-3, (i, gap)
    tree = lesson.Scene([ball]).trace_tree(aim[0] + far * u[0], -u[0], max_depth=10)
    assert len(tree) <= 2


def test_catalogue_seams_as_meshes():
    for seam in catalogue.SEAMS:
        tri = seam.triangles
        v = tri.reshape(-1, 3)
        # Shared vertices as one: a vertex of two triangles is the same row.
        uniq, inverse = np.unique(v, axis=0, return_inverse=True)
        mesh = Mesh(uniq, inverse.reshape(-1, 3))
        for dtype in DTYPES:
            p0, v0 = seam.rays(200, dtype=dtype)
            t, face = mesh.nearest(p0, v0)
            assert np.all(face >= 0), seam.name


def test_hit_reports_the_face_and_repr():
    m = Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]])
    hit = m.intersect([0.75, 0.75, 1], [0, 0, -1])
    assert hit.face == 1 and "face=1" in repr(hit)
    assert m.intersect([5, 5, 1], [0, 0, -1]) is None
    # Other kinds keep their repr (no face).
    assert "face" not in repr(lesson.intersect_triangle([0.2, 0.3, 1], [0, 0, -1], [0, 0, 0], [1, 0, 0], [0, 1, 0]))  # fmt: skip
    assert lesson.intersect_plane([0, 0, 2], [0, 0, -1], [0, 0, 1]).face is None


def test_scene_with_a_mesh_matches_the_exact_reference():
    v, f = _icosphere(1)
    inner = Mesh(v * 2.0, f)  # a closed mirror: a ray inside stays inside
    scene = lesson.Scene([inner])
    path = scene.trace([0.1, 0.2, -0.05], [0.3, -0.5, 0.8], max_bounces=6)
    assert len(path) == 6 and np.all(np.linalg.norm(path.points, axis=1) <= 2.0 + 1e-12)
    pts, dirs, hits = exact_trace([inner], [0.1, 0.2, -0.05], [0.3, -0.5, 0.8], 6)
    np.testing.assert_allclose(path.points, np.array(pts, dtype=float), atol=1e-12)
    # A mesh and a triangle of the same face give the same path.
    tri = lesson.Triangle([0, 0, 0], [1, 0, 0], [0, 1, 0])
    one = Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    a = lesson.Scene([tri]).trace([0.2, 0.3, 1], [0.1, 0, -1])
    b = lesson.Scene([one]).trace([0.2, 0.3, 1], [0.1, 0, -1])
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.directions, b.directions)


def test_exact_case():
    r = Mesh.exact_case([0.75, 0.75, 1.0], [0.0, 0.0, -1.0],
                        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]])  # fmt: skip
    assert r["hit"] and r["face"] == 1 and r["t"] == 1


# === Validation === #


@pytest.mark.parametrize(
    "vertices, faces, word",
    [
        ([[0, 0, 0], [1, 0, 0]], [[0, 1, 2]], "faces must index"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, -1]], "faces must index"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2.0]], "whole numbers: pass faces.astype"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 1.5]], r"faces must be integers[^;]*$"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, True]], "faces must be integers"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1]], "faces must have shape"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [], "faces must have shape"),
        ([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], "nonzero area"),
        ([[0, 0, 0], [1, 0, np.nan], [0, 1, 0]], [[0, 1, 2]], "vertices must be finite"),
        ([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]], "vertices must have shape"),
        ([], [[0, 1, 2]], "vertices must have shape"),
        ([[0, 0, 1j], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], "vertices must be real"),
        ("abc", [[0, 1, 2]], "vertices must"),
    ],
)
def test_validation(vertices, faces, word):
    with pytest.raises(InputError, match=word):
        Mesh(vertices, faces)


def test_degenerate_faces_are_skipped_and_faces_keep_their_numbers():
    m = Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]], [[0, 1, 3], [0, 1, 2]])
    assert m.skipped.tolist() == [0] and len(m) == 1
    assert m.intersect([0.2, 0.2, 1], [0, 0, -1]).face == 1
    with pytest.raises(InputError, match="method"):
        Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], method="fast")


# === Scene files === #


def _scene(obj):
    return {"objects": [obj], "ray": {"p0": [0.2, 0.2, 1], "v0": [0, 0, -1]}}


def test_scene_file_inline_mesh():
    scene, p0, v0, _ = parse_scene(
        _scene(
            {"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": [[0, 1, 2]]}
        )
    )
    assert isinstance(scene.objects[0], Mesh)
    assert scene.trace(p0, v0).points.tolist() == [[0.2, 0.2, 0.0]]


def test_scene_file_with_an_obj(tmp_path):
    pytest.importorskip("trimesh")
    from importlib.resources import files

    scene, p0, v0, b = load_scene(files("lesson") / "examples" / "octahedron.json")
    assert len(scene.objects[0]) == 8
    assert len(scene.trace(p0, v0, b)) >= 1
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "t.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "s.json").write_text(json.dumps(_scene({"type": "mesh", "file": "sub/t.obj"})))
    scene, p0, v0, _ = load_scene(str(tmp_path / "s.json"))
    assert scene.trace(p0, v0).points.tolist() == [[0.2, 0.2, 0.0]]


@pytest.mark.parametrize("ext", ["obj", "stl", "off"])
@pytest.mark.parametrize("encoding", ["utf-8-sig", "utf-16", "utf-16-be", "utf-32"])  # (marked)
def test_a_mesh_file_with_a_byte_order_mark_keeps_its_first_vertex(tmp_path, ext, encoding):
    """Notepad marks UTF-8 files, PowerShell writes UTF-16: the mark is not part of
    the first line (trimesh alone dropped the first vertex, and every face then
    pointed at the wrong ones, without a word)."""
    pytest.importorskip("trimesh")
    text = {
        "obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nf 1 2 3\n",
        "stl": "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
        "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n",
        "off": "OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n5 5 5\n3 0 1 2\n",
    }[ext]
    mark = b"\xfe\xff" if encoding == "utf-16-be" else b""  # (utf-16-be writes none)
    (tmp_path / f"t.{ext}").write_bytes(mark + text.encode(encoding))
    (tmp_path / "s.json").write_text(json.dumps(_scene({"type": "mesh", "file": f"t.{ext}"})))
    mesh = load_scene(str(tmp_path / "s.json"))[0].objects[0]
    assert mesh.vertices[mesh.faces[0]].tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]


@pytest.mark.parametrize(
    "obj, word",
    [
        ({"type": "mesh"}, "needs either"),
        ({"type": "mesh", "vertices": [[0, 0, 0]]}, "needs either"),
        ({"type": "mesh", "file": "a.obj", "faces": [[0, 1, 2]]}, "needs either"),
        ({"type": "mesh", "vertices": [], "faces": [[0, 1, 2]]}, "vertices must be a non-empty"),
        ({"type": "mesh", "vertices": [[0, 0]], "faces": [[0, 0, 0]]}, r"vertices\[0\] must be"),
        ({"type": "mesh", "vertices": [[0, 0, "x"]], "faces": [[0, 0, 0]]}, "must be a number"),
        ({"type": "mesh", "vertices": [[0, 0, 0]], "faces": [[0, 0, 1]]}, "integer from 0 to 0"),
        ({"type": "mesh", "vertices": [[0, 0, 0]], "faces": [[0, 0, 0.0]]}, "must be an integer"),
        ({"type": "mesh", "vertices": [[0, 0, 0]], "faces": [[0, 0]]}, "three vertex indices"),
        ({"type": "mesh", "vertices": [[0, 0, 0]], "faces": {}}, "faces must be a non-empty"),
        ({"type": "mesh", "vertices": [[0, 0, 0]], "faces": [[0, 0, 0]]}, "nonzero area"),
        ({"type": "mesh", "file": 3}, "must be a string"),
        ({"type": "mesh", "file": "a.exe"}, "must name a mesh file"),
        ({"type": "mesh", "file": "a.obj"}, "cannot name files|cannot read"),
    ],
)
def test_scene_file_bad_mesh_one_line(obj, word):
    with pytest.raises(SceneFileError, match=word) as e:
        parse_scene(_scene(obj), "s.json")
    assert "\n" not in str(e.value)


def test_scene_file_bad_mesh_files(tmp_path):
    pytest.importorskip("trimesh")
    (tmp_path / "bad.obj").write_text("this is not an obj\n")
    (tmp_path / "flat.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    (tmp_path / "dir.obj").mkdir()
    for name in ("missing.obj", "bad.obj", "flat.obj", "dir.obj"):
        (tmp_path / "s.json").write_text(json.dumps(_scene({"type": "mesh", "file": name})))
        with pytest.raises(SceneFileError) as e:
            load_scene(str(tmp_path / "s.json"))
        assert "\n" not in str(e.value) and name in str(e.value)


def test_an_obj_face_past_its_vertices_is_told_in_the_files_numbers(tmp_path):
    # trimesh indexes the vertices from 0 and said "index 8 is out of bounds for axis
    # 0 with size 4" of a file whose face says 9.
    pytest.importorskip("trimesh")
    tetra = "v 0 0 0\nv 2 0 0\nv 0 2 0\nv 0 0 2\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 9\n"
    (tmp_path / "t.obj").write_text(tetra)
    (tmp_path / "s.json").write_text(json.dumps(_scene({"type": "mesh", "file": "t.obj"})))
    with pytest.raises(
        SceneFileError,
        match=r"t\.obj: a face refers to a vertex the file does "
        r"not have \(the file has 4 vertices, and OBJ faces count them from 1\)",
    ):
        load_scene(str(tmp_path / "s.json"))


def test_a_mesh_file_has_its_own_size_limit_and_name_in_errors(tmp_path, monkeypatch):
    # A mesh file may be far larger than a scene file (MAX_MESH_BYTES, not the 10 MiB
    # of MAX_BYTES), and an error about it names a mesh file, not a scene file.
    pytest.importorskip("trimesh")
    from lesson.tracer import scenefile

    obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n" + "# padding\n" * 40
    (tmp_path / "t.obj").write_text(obj)
    (tmp_path / "s.json").write_text(json.dumps(_scene({"type": "mesh", "file": "t.obj"})))
    monkeypatch.setattr(scenefile, "MAX_BYTES", 300)  # the scene file fits, the mesh not
    assert len(obj) > 300 and len((tmp_path / "s.json").read_text()) < 300
    scene, p0, v0, _ = load_scene(str(tmp_path / "s.json"))
    assert scene.trace(p0, v0).points.tolist() == [[0.2, 0.2, 0.0]]
    monkeypatch.setattr(scenefile, "MAX_MESH_BYTES", 100)
    with pytest.raises(SceneFileError, match=r"t\.obj: larger than 0 MiB, the limit for a mesh "
                       r"file \(lesson\.tracer\.scenefile\.MAX_MESH_BYTES\)"):  # fmt: skip
        load_scene(str(tmp_path / "s.json"))
    (tmp_path / "s.json").write_text(json.dumps(_scene({"type": "mesh", "file": "gone.obj"})))
    with pytest.raises(SceneFileError, match=r"gone\.obj: cannot read the mesh file \("):
        load_scene(str(tmp_path / "s.json"))


def test_draw():
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ax = plt.figure().add_subplot(projection="3d")
    v, f = _icosphere(0)
    assert Mesh(v, f).draw(ax, "tab:blue", label="ico").shape == (12, 3)
    plt.close("all")


def test_a_mesh_traces_as_its_faces_as_triangles():
    v, f = _icosphere(1)
    v = v @ _rotation(1).T * 2
    mesh = Mesh(v, f)
    tris = [lesson.Triangle(*v[face]) for face in f]
    rng = np.random.default_rng(2)
    o = 0.5 * rng.normal(size=(200, 3))
    d = rng.normal(size=(200, 3))
    a = lesson.Scene([mesh]).trace_many(o, d, max_bounces=8)
    b = lesson.Scene(tris).trace_many(o, d, max_bounces=8)
    np.testing.assert_array_equal(a.count, b.count)
    np.testing.assert_allclose(a.points, b.points, rtol=0, atol=1e-12)
    # The face hit first is the number of the triangle hit first.
    for k in range(20):
        assert mesh.intersect(o[k], d[k]).face == b.hits[k, 0]


def test_faces_hit_and_float32_vertices():
    v, f = _icosphere(1)
    v = v @ _rotation(4).T + [0.1, 0.2, 0.3]  # not float32 numbers
    mesh = Mesh(v, f)
    rng = np.random.default_rng(3)
    o = (0.3 * rng.normal(size=(300, 3))).astype(np.float32)
    d = rng.normal(size=(300, 3)).astype(np.float32)
    t, k = mesh._nearest(o, d, "watertight")
    tn, kn = mesh._brute_numpy(o, d, "watertight", np.full(300, -1), np.full(300, np.inf))
    assert t.dtype == np.float32
    np.testing.assert_array_equal(t, tn)
    np.testing.assert_array_equal(k, kn)
    face = Mesh.faces_hit(o, d, t, Mesh.stack([mesh]), np.zeros(300, dtype=int), "watertight")
    np.testing.assert_array_equal(face, mesh.face_index[kn])


def test_open_glass_meshes_are_refused():
    # Glass meshes must be closed solids (tests/test_glass_mesh.py); one triangle is not.
    with pytest.raises(InputError, match="glass meshes must be closed"):
        Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], glass=1.5)
    with pytest.raises(SceneFileError, match="glass meshes must be closed"):
        parse_scene(_scene({"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                            "faces": [[0, 1, 2]], "glass": "water"}))  # fmt: skip
    with pytest.raises(SceneFileError, match="unknown"):
        parse_scene(_scene({"type": "mesh", "file": "a.obj", "colour": "red"}))


def test_packed_bvhs_answer_as_each_alone():
    rng = np.random.default_rng(8)
    meshes = [Mesh(*_random_mesh(rng, f)) for f in (1, 9, 40)]
    packed, roots = bvh.pack([m.bvh() for m in meshes])
    o = rng.normal(size=(300, 3)) * 2
    d = rng.uniform(-1, 1, size=(300, 3)) - 0.3 * o
    for j, m in enumerate(meshes):
        t, k = m._nearest(o, d, "watertight")
        for i in range(0, 300, 7):
            ti, ki = bvh.bvh_nearest(*packed.flat, 2, *o[i], *d[i], np.inf, -1, False, roots[j])
            assert (ti, ki) == (t[i], k[i])


# === Meshes in the compiled per-ray tracer against the numpy one === #

needs_numba = pytest.mark.skipif(
    not lesson.tracer.scene._numba_available(), reason="numba is not installed"
)
OCTAHEDRON = (
    np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.0]]),
    np.array(
        [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]]
    ),  # fmt: skip
)


def _assert_same_paths(a, b, extent, ulps=4):
    """The same decisions (objects, events, faces) and points within a few ulps. Under
    "exclude" numpy meets the mesh just left again from p1, the engine from the
    backed-up origin (skipping that face): the point then moves sideways by up to
    the spawn delta per such bounce, SPAWN_ULPS units of the scene's size."""
    from lesson.tracer.scene import SPAWN_ULPS

    assert np.array_equal(a.count, b.count)
    assert np.array_equal(a.flat_hits, b.flat_hits)
    assert np.array_equal(a.flat_events, b.flat_events)
    assert np.array_equal(a.flat_faces, b.flat_faces)
    x, y = a.flat_points, b.flat_points
    assert x.dtype == y.dtype
    k = (np.arange(len(x)) - np.repeat(a.offsets[:-1], a.kept))[:, None]  # bounces before
    eps = np.finfo(x.dtype).eps
    tol = ulps * np.spacing(np.maximum(np.abs(x), np.abs(y))) + SPAWN_ULPS * eps * extent * k
    assert np.all(np.abs(x - y) <= tol)
    scale = np.spacing(np.maximum(np.abs(a.flat_directions), np.abs(b.flat_directions)))
    off = np.abs(a.flat_directions - b.flat_directions)
    assert np.all(off <= ulps * scale + SPAWN_ULPS * eps * k)


def _mesh_scenes():
    v, f = _icosphere(2)
    ico = Mesh(v @ _rotation(1).T, f)
    oct_ = Mesh(OCTAHEDRON[0] * 0.8 + [2.5, 0, 0], OCTAHEDRON[1])
    spheres = [lesson.Sphere([-2.5, 0.3, 0], 0.7), lesson.Sphere([0, 2.6, 0.2], 0.5, glass=1.5)]
    # objects, the rays' origins at radius r about 0, aimed at points about `aims`
    return {
        "icosphere": ([ico], 3.0, [[0, 0, 0]], 0.5),
        "icosphere inside": ([ico], 0.3, [[0, 0, 0]], 0.5),
        "octahedron and spheres": (
            [spheres[0], oct_, spheres[1]],
            5.0,
            [[-2.5, 0.3, 0], [2.5, 0, 0], [0, 2.6, 0.2]],
            0.6,
        ),
    }


@needs_numba
@pytest.mark.parametrize("spawn", lesson.tracer.scene.SPAWN)
@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("name", ("icosphere", "icosphere inside", "octahedron and spheres"))
def test_mesh_scenes_trace_the_same_with_numba_and_numpy(name, dtype, spawn):
    objects, r, aims, spread = _mesh_scenes()[name]
    rng = np.random.default_rng(7)
    n = 300
    o = rng.normal(size=(n, 3))
    o = r * o / np.linalg.norm(o, axis=1)[:, None]
    aim = np.array(aims)[rng.integers(len(aims), size=n)] + spread * rng.normal(size=(n, 3))
    o, d = o.astype(dtype), (aim - o).astype(dtype)
    a, b = (
        lesson.Scene(objects, spawn=spawn, backend=backend).trace_many(o, d, 10)
        for backend in ("numpy", "numba")
    )
    assert a.count.sum() > n // 3
    extent = max(obj.extent() for obj in objects)
    _assert_same_paths(a, b, extent)
    meshes = [j for j, obj in enumerate(objects) if isinstance(obj, Mesh)]
    on_mesh = np.isin(a.flat_hits, meshes)
    assert np.all((a.flat_faces >= 0) == on_mesh)
    # One ray, and keep="last", through the engine: the same answers.
    scene = lesson.Scene(objects, spawn=spawn, backend="numba")
    path = scene.trace(o[0], d[0], 10)
    np.testing.assert_array_equal(path.faces, b.path(0).faces)
    np.testing.assert_array_equal(path.points, b.path(0).points)
    last = scene.trace_many(o, d, 10, keep="last")
    np.testing.assert_array_equal(last.flat_faces, b.faces[np.arange(n), b.count - 1][b.count > 0])


@needs_numba
def test_auto_and_numba_trace_meshes():
    mesh = Mesh(*OCTAHEDRON)
    assert lesson.Scene([mesh]).backend == "numba"
    assert lesson.Scene([mesh], backend="numba").backend == "numba"
    path = lesson.Scene([mesh], backend="numba").trace([0.2, 0.1, 3], [0, 0, -1])
    hit = mesh.intersect([0.2, 0.1, 3], [0, 0, -1])
    assert path.hits.tolist() == [0] and path.faces.tolist() == [hit.face] == [0]
    np.testing.assert_allclose(path.directions[0], hit.direction, rtol=0, atol=1e-15)


def test_paths_faces_without_meshes_are_minus_one():
    paths = lesson.Scene([lesson.Sphere([0, 0, 0], 1)]).trace_many([[0, 0, 3]], [[0, 0, -1]])
    assert paths.flat_faces.tolist() == [-1] and paths.faces.tolist() == [[-1]]
    assert paths.path(0).faces.tolist() == [-1]


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("shape", ("octahedron", "icosphere"))
def test_no_seam_leaks_in_a_mirror_mesh_scene(each_backend, shape, dtype):
    """Rays aimed at the edges and vertices of a closed mirror: from outside every one
    hits it; from inside none escapes (every bounce meets the mirror again)."""
    v, f = OCTAHEDRON if shape == "octahedron" else _icosphere(2)
    v = v @ _rotation(3).T + [0.3, -0.2, 0.1]
    mesh = Mesh(v.astype(dtype).astype(np.float64), f)
    edges = np.unique(
        np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), 1), axis=0
    )
    s = np.random.default_rng(0).uniform(0.02, 0.98, size=(len(edges), 1))
    q = mesh.vertices
    aim = np.concatenate([q[edges[:, 0]] + s * (q[edges[:, 1]] - q[edges[:, 0]]), q]).astype(dtype)
    centre = q.mean(axis=0)
    r = np.random.default_rng(1)
    p_out = (centre + 3 * (aim - centre) + 0.1 * r.normal(size=aim.shape)).astype(dtype)
    p_in = (centre + 0.2 * r.normal(size=aim.shape)).astype(dtype)
    scene = lesson.Scene([mesh])
    out = scene.trace_many(p_out, aim - p_out, 1)
    assert np.all(out.count == 1), f"{np.sum(out.count == 0)} leaks of {len(out)}"
    inside = scene.trace_many(p_in, aim - p_in, 20)
    assert np.all(inside.count == 20), f"{np.sum(inside.count < 20)} leaks of {len(inside)}"
