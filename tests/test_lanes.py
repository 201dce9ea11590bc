"""The vector loops of `lesson.tracer.engine.lanes` against the scalar kernels they stand for.

The lanes redo the watertight test of `engine.triangle` for a block of rays
at once, written without branches so that LLVM vectorises them; the tracer
reads their answers for each ray's first segment. They must give the scalar
kernel's bits, on every ray: the ones they do themselves and the ones they
flag for the scalar code (out of their range of powers of two).
"""

import numpy as np
import pytest

from lesson import Mesh, Plane, Scene, Sphere, Triangle
from lesson.numerics import catalogue
from lesson.tracer.engine import lanes, tracer
from lesson.tracer.engine import triangle as scalar

needs_numba = pytest.mark.skipif(not scalar.COMPILED, reason="numba is not installed")


def _aimed(rng, n, scale):
    """n rays, each aimed within a few ulps of an edge or a vertex of its own random
    triangle, from near and far, all of it times `scale`: (o, d, q (n, 3, 3))."""
    q = rng.normal(size=(n, 3, 3))
    # A tenth degenerate: a vertex repeated, or three in a line.
    bad = rng.random(n) < 0.1
    q[bad, 2] = q[bad, 0] + rng.choice([0.0, 0.5, 2.0], (bad.sum(), 1)) * (q[bad, 1] - q[bad, 0])
    edge = rng.integers(0, 3, n)
    s = rng.uniform(0, 1, (n, 1)) * (rng.random((n, 1)) < 0.8)  # 20 %: a vertex
    rows = np.arange(n)
    aim = q[rows, edge] + s * (q[rows, (edge + 1) % 3] - q[rows, edge])
    aim *= 1 + rng.integers(-4, 5, (n, 3)) * 2.0**-52
    o = aim + rng.normal(size=(n, 3)) * rng.choice([1e-6, 1.0, 1e6], (n, 1))
    d = aim - o
    # Some directions of their own size, some with a component 0, of either sign.
    d *= rng.choice([1.0, 1e-200, 1e200], (n, 1))
    d[rng.random(n) < 0.1, rng.integers(0, 3)] = rng.choice([0.0, -0.0])
    return o * scale, d, q * scale


def _catalogue():
    for case in catalogue.CASES:
        if case.kind == "triangle":
            x = case.inputs
            yield x["p0"], x["v0"], [x["q1"], x["q2"], x["q3"]]


def _scalar_t(o, d, q):
    return scalar.triangle_t(scalar.WATERTIGHT, *o, *d, *np.ravel(q))


def _first(o, d, triangles, extra=()):
    """lanes.watertight_first of the rays o, d at `triangles` (k, 3, 3), after the
    packed rows of `extra` objects (kind, method) that are not watertight triangles."""
    rows = [(kind, method, np.zeros(12)) for kind, method in extra]
    rows += [(lanes.TRIANGLE, scalar.WATERTIGHT, np.pad(np.ravel(q), (0, 3))) for q in triangles]
    geom = np.concatenate([g for _, _, g in rows])
    info = np.array([(k, m, j) for j, (k, m, _) in enumerate(rows)], dtype=np.int64).ravel()
    return lanes.watertight_first(np.ascontiguousarray(o), np.ascontiguousarray(d), 0, len(o),
                                  geom, info)  # fmt: skip


def test_the_lanes_share_the_tracers_numbering():
    assert (lanes.TRIANGLE, lanes.WIDTH) == (tracer.TRIANGLE, tracer.WIDTH)
    assert lanes.WATERTIGHT == tracer.WATERTIGHT


@needs_numba
@pytest.mark.parametrize("scale", [2.0**-1060, 1e-300, 1e-150, 1.0, 3e7, 1e150, 1e300, 2.0**1020])
def test_the_lanes_give_the_scalar_tests_bits(scale):
    """Rays aimed at random triangles' edges and vertices, at scales across the float
    range, each block of 40 rays against the 40 triangles they were aimed at (near
    misses and near hits for its own, the others' anything): every t the same float."""
    rng = np.random.default_rng(int(np.log2(scale)) % 997)
    n = 600
    with np.errstate(over="ignore"):  # (beyond the range: such rays are dropped below)
        o, d, q = _aimed(rng, n, scale)
    keep = np.isfinite(o).all(1) & np.isfinite(d).all(1) & np.isfinite(q).all((1, 2))
    keep &= np.abs(d).max(1) > 0
    o, d, q = o[keep], d[keep], q[keep]
    # Each block of 40 rays against its 40 triangles: every ray meets every one.
    for b in range(0, len(o), 40):
        first, column = _first(o[b : b + 40], d[b : b + 40], q[b : b + 40])
        assert list(column) == list(range(len(first)))
        want = np.array([[_scalar_t(oi, di, qj) for oi, di in zip(o[b : b + 40], d[b : b + 40])]
                         for qj in q[b : b + 40]])  # fmt: skip
        np.testing.assert_array_equal(np.isfinite(first), np.isfinite(want))
        assert np.array_equal(first.view(np.int64), want.view(np.int64))
    # Aimed at edges: both answers come up.
    own = np.array([_scalar_t(*x) for x in zip(o, d, q)])
    assert 0.1 < np.isfinite(own).mean() < 0.9


@needs_numba
def test_the_catalogue_and_a_scenes_other_objects():
    """The catalogue's triangle cases, each ray against every case's triangle, with
    other objects' rows between (not watertight triangles: no column)."""
    cases = list(_catalogue())
    o = np.array([c[0] for c in cases], dtype=float)
    d = np.array([c[1] for c in cases], dtype=float)
    q = np.array([c[2] for c in cases], dtype=float)
    o, d = np.tile(o, (3, 1)), np.tile(d, (3, 1))  # a vector's worth of rays and more
    extra = [(tracer.SPHERE, 2), (lanes.TRIANGLE, scalar.MOLLER_TRUMBORE), (tracer.MESH, 2)]
    first, column = _first(o, d, q, extra)
    assert list(column) == [-1, -1, -1] + list(range(len(q)))
    want = np.array([[_scalar_t(oi, di, qj) for oi, di in zip(o, d)] for qj in q])
    np.testing.assert_array_equal(np.isfinite(first), np.isfinite(want))
    assert np.isfinite(want).any()
    assert np.array_equal(first.view(np.int64), want.view(np.int64))


@needs_numba
def test_what_the_vector_loop_cannot_do_it_flags():
    """Within float64's middle range no ray is flagged; far out (differences beyond
    2**1023, or powers of two below the normal range) they are, and the scalar
    code answers for them (the bits tests above cover both)."""

    def flags(o, d, q):
        o, d = np.ascontiguousarray(o.T), np.ascontiguousarray(d.T)
        n = o.shape[1]
        frame, ints = np.empty((3, n)), np.empty((3, n), dtype=np.int64)
        flag = np.empty(n, dtype=np.bool_)
        lanes._frame_lanes(d[0], d[1], d[2], *frame, *ints, flag)
        assert not flag.any()  # unit directions: their frames are the vector loop's
        t = np.empty(n)
        lanes._watertight_lanes(o[0], o[1], o[2], *frame, *ints, np.ravel(q), t, flag)
        return flag

    rng = np.random.default_rng(3)
    d = rng.normal(size=(64, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    o = rng.normal(size=(64, 3))
    q = rng.normal(size=(3, 3))
    assert not flags(o, d, q).any()
    with np.errstate(over="ignore"):
        assert flags(o * 1e308, d, q * -1e308).all()  # the differences overflow
    assert flags(o * 1e-310, d, q * 1e-310).all()  # below the normal numbers


@needs_numba
@pytest.mark.parametrize("spawn", ["exclude", "offset", "t_min"])
def test_the_tracer_with_lanes_gives_what_it_gives_one_block_of_one_ray_at_a_time(
    spawn, monkeypatch
):
    """The many-rays tracer reads the lanes for a block of 8 rays or more, and traces
    fewer than that one at a time. 4096 rays among watertight and Moller-Trumbore
    triangles, spheres, a plane and a mesh: traced at once (blocks of 64), in slices
    of 100 (blocks of one ray), and at once with the lanes off: every event's bits
    the same."""
    rng = np.random.default_rng(9)
    objects = [Triangle(*(rng.uniform(-5, 5, 3) + rng.normal(scale=2, size=(3, 3))))
               for _ in range(6)]  # fmt: skip
    objects.append(Triangle(*rng.normal(scale=3, size=(3, 3)), method="moller-trumbore"))
    objects += [Sphere([0, 0, 0], 1.5), Sphere([3, 1, 0], 1.0, glass=1.4)]
    objects.append(Plane([0, 0, -6], [0.1, 0.2, 1]))
    box = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
             [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]  # fmt: skip
    objects.append(Mesh(box + [-3, 2, 1], faces))
    # From points around the scene towards its middle: every kind gets hit.
    n = 4096
    u = rng.normal(size=(n, 3))
    o = 8 * u / np.linalg.norm(u, axis=1)[:, None]
    d = rng.uniform(-3, 3, (n, 3)) - o
    scene = Scene(objects, backend="numba", spawn=spawn)
    whole = scene.trace_many(o, d, 20)
    assert tracer._block(n) >= tracer.LANES_MIN
    parts = [scene.trace_many(o[i : i + 100], d[i : i + 100], 20) for i in range(0, n, 100)]
    assert all(tracer._block(len(p.count)) < tracer.LANES_MIN for p in parts)
    assert np.array_equal(whole.count, np.concatenate([p.count for p in parts]))
    hits = whole.flat_hits
    assert len(np.unique(hits)) == len(objects)  # every object met by some ray
    # And in the same blocks with the lanes switched off (`LANES_MAX` read at each call).
    monkeypatch.setattr(tracer, "LANES_MAX", 0)
    unlaned = scene.trace_many(o, d, 20)
    assert np.array_equal(whole.count, unlaned.count)
    for name in ("flat_hits", "flat_events", "flat_faces", "flat_points", "flat_directions"):
        a, b = getattr(whole, name), np.concatenate([getattr(p, name) for p in parts])
        assert np.array_equal(a.view(np.uint8), b.view(np.uint8)), name
        assert np.array_equal(a.view(np.uint8), getattr(unlaned, name).view(np.uint8)), name
