"""The compiled backend (`lesson.tracer.engine`) against the numpy one, and ragged `Paths`.

Both backends must make the same decisions (which object, which event, how
many events) and give the same numbers within a few units in the last place,
on the stiff catalogue and on random scenes, in float64 and float32, for every
spawn rule and method. The compiled tests are skipped where numba is not
installed; the plain-Python run of the same scalar kernels (one ray without
numba) and the numpy backend without numba are checked in a subprocess that
cannot import numba.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import lesson
from lesson import Plane, Scene, Sphere, Triangle
from lesson.numerics import catalogue
from lesson.tracer import kinds
from lesson.tracer import scene as scene_module

ROOT = Path(__file__).resolve().parent.parent
# Installed and not switched off (LESSON_NUMBA=0): the suite also runs without it.
numba = pytest.importorskip("numba") if scene_module._numba_available() else None
needs_numba = pytest.mark.skipif(numba is None, reason="numba is not installed")
DTYPES = [np.float64, np.float32]
ULPS = 4


def assert_same(a, b, ulps=ULPS):
    """Paths a and b: the same decisions, numbers within `ulps` of each other."""
    assert np.array_equal(a.count, b.count)
    assert np.array_equal(a.kept, b.kept)
    assert np.array_equal(a.flat_hits, b.flat_hits)
    assert np.array_equal(a.flat_events, b.flat_events)
    assert np.array_equal(a.flat_faces, b.flat_faces)
    for x, y in ((a.flat_points, b.flat_points), (a.flat_directions, b.flat_directions)):
        assert x.dtype == y.dtype
        finite = np.isfinite(x) & np.isfinite(y)
        assert np.array_equal(np.isfinite(x), np.isfinite(y))
        scale = np.spacing(np.maximum(np.abs(x), np.abs(y)).astype(x.dtype))
        assert np.all(np.abs(x - y)[finite] <= ulps * scale[finite])


def both(objects, p0, v0, max_bounces, **kw):
    """(numpy Paths, numba Paths) of the rays p0, v0 among `objects`."""
    return tuple(
        Scene(objects, backend=b, **kw).trace_many(p0, v0, max_bounces) for b in ("numpy", "numba")
    )


def test_the_engine_numbers_its_rules_as_the_scene_does():
    from lesson.tracer.engine import tracer

    assert [getattr(tracer, n.upper()) for n in scene_module.SPAWN] == [0, 1, 2]
    assert (tracer.REFLECT, tracer.REFRACT, tracer.TIR) == (
        scene_module.REFLECT,
        scene_module.REFRACT,
        scene_module.TIR,
    )
    branches = {
        "sphere": tracer.SPHERE,
        "plane": tracer.PLANE,
        "triangle": tracer.TRIANGLE,
        "mesh": tracer.MESH,
    }
    assert {name: cls.engine_id for name, cls in kinds.KINDS.items()} == branches
    for cls in kinds.KINDS.values():  # every method of every kind it knows
        assert set(tracer.METHOD_ID[cls.engine_id]) == set(cls.METHODS)


# === The stiff catalogue === #


def _case_object(case, method):
    x = case.inputs
    if case.kind == "sphere":
        return Sphere(x["center"], x["r"], method=method)
    if case.kind == "plane":
        return Plane(x["a"], x["n"], method=method)
    return Triangle(x["q1"], x["q2"], x["q3"], method=method)


# "solve" is LAPACK's in numpy and LU written out in the engine: on a stiff case
# (a sliver in float32) the two may decide an edge differently, so the
# catalogue compares the robust and textbook methods only.
CASE_METHODS = [(c, m) for c in catalogue.CASES for m in c.surface.METHODS if m != "solve"]


@needs_numba
@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize(
    "case, method", CASE_METHODS, ids=[f"{c.name}-{m}" for c, m in CASE_METHODS]
)
def test_catalogue_cases_agree(case, method, dtype):
    x = case.cast(dtype)
    a, b = both([_case_object(case, method)], x["p0"][None], x["v0"][None], 1)
    assert_same(a, b)


@needs_numba
@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("spawn", scene_module.SPAWN)
@pytest.mark.parametrize("pc", catalogue.paths(quick=True), ids=lambda pc: pc.name)
def test_catalogue_paths_agree(pc, spawn, dtype):
    p0 = np.atleast_2d(np.asarray(pc.p0, dtype))[:500]
    v0 = np.atleast_2d(np.asarray(pc.v0, dtype))[:500]
    a, b = both(pc.objects, p0, v0, pc.bounces, spawn=spawn)
    assert_same(a, b)


@needs_numba
@pytest.mark.parametrize("seam", catalogue.SEAMS, ids=lambda s: s.name)
def test_compiled_seams_do_not_leak(seam):
    p0, v0 = seam.rays(2000)
    scene = Scene([Triangle(*t) for t in seam.triangles], backend="numba")
    assert np.all(scene.trace_many(p0, v0, max_bounces=1).count == 1)


@needs_numba
@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("scale", [2.0**-60, 1.0, 2.0**60])
def test_a_triangles_box_never_turns_a_hit_away(dtype, scale):
    """The compiled tracer looks at a triangle's box before its watertight test. Rays
    aimed at the triangles' vertices (the corners of their boxes) and at points of
    their edges, from all sides: the same hits as numpy's, which has no such look."""
    rng = np.random.default_rng(7)
    tris = (rng.normal(size=(6, 3, 3)) * scale).astype(dtype)
    a = rng.random((300, 1))
    k = rng.integers(0, 3, 300)
    j, corner = rng.integers(0, 6, 300), rng.random(300) < 0.5
    q, q_next = tris[j, k], tris[j, (k + 1) % 3]
    target = np.where(corner[:, None], q, q + a * (q_next - q))  # a vertex, or on an edge
    v0 = rng.normal(size=(300, 3))
    p0 = (target - 4 * scale * v0).astype(dtype)
    a_, b_ = both([Triangle(*t) for t in tris], p0, v0.astype(dtype), 1)
    # On the boundary as rounded: some hit, some pass just outside.
    assert 0.3 < np.mean(b_.count) < 0.95
    assert_same(a_, b_)


@needs_numba
@pytest.mark.parametrize("scale", [2.0**-420, 1e-150, 1e-50, 1.0, 1e7, 1e50, 1e100, 2.0**210])
def test_the_quick_look_at_spheres_never_loses_a_root(scale):
    """The compiled tracer first asks (robust, float64) whether a sphere can have a
    root ahead at all. Rays grazing spheres within a few ulps of tangent, from outside
    and inside, some with the sphere just behind them, at scales across the float
    range (beyond the look's range it stands aside): the same hits as numpy's."""
    rng = np.random.default_rng(int(np.log2(scale)) % 997)
    n = 400
    v0 = rng.normal(size=(n, 3))
    v0 /= np.linalg.norm(v0, axis=1)[:, None]
    side = rng.normal(size=(n, 3))
    side -= np.sum(side * v0, axis=1)[:, None] * v0
    side /= np.linalg.norm(side, axis=1)[:, None]
    r = 1.3
    # Lines passing the centre at r (1 + k ulps), k in -8..8, or well inside.
    reach = r * np.where(rng.random(n) < 0.8, 1 + rng.integers(-8, 9, n) * 2.0**-52, 0.3)
    along = rng.choice([-1e-9, -3.0, 3.0, 1e6], n) * r  # sphere behind, near or far ahead
    p0 = (side * reach[:, None] - v0 * along[:, None]) * scale
    sphere = Sphere([0.5 * scale, 0, 0], r * scale)
    p0[:, 0] += 0.5 * scale
    a, b = both([sphere], p0, v0, 1)
    assert 0.15 < a.count.mean() < 0.85  # near tangent: hits and misses both
    assert_same(a, b)


# === Random scenes === #


def random_scene(seed, methods):
    """Mirror and glass spheres (apart), triangles and a plane, in a box around the origin."""
    rng = np.random.default_rng(seed)
    objects = []
    for k in range(4):  # spheres on a line, apart: glass ones must not overlap
        glass = 1.2 + rng.uniform() if k % 2 else None
        objects.append(Sphere([3.0 * k - 4.5, rng.uniform(-1, 1), 0], rng.uniform(0.5, 1.2), glass))
    for _ in range(4):
        c = rng.uniform(-5, 5, 3)
        objects.append(Triangle(*(c + rng.normal(scale=2, size=(3, 3)))))
    objects.append(Plane([0, 0, -6], rng.normal(size=3) * [0.2, 0.2, 1]))
    objects.append(Plane([0, 0, 6], [0, 0, 1]))
    rays = 300
    p0 = rng.uniform(-4, 4, size=(rays, 3))
    v0 = rng.normal(size=(rays, 3))
    return objects, p0, v0 / np.linalg.norm(v0, axis=1)[:, None]


METHOD_SETS = [
    {},
    {"sphere": "textbook", "plane": "textbook", "triangle": "moller-trumbore"},
    {"sphere": "stable"},
]


@needs_numba
@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("spawn", scene_module.SPAWN)
@pytest.mark.parametrize("methods", METHOD_SETS, ids=["defaults", "textbook", "stable"])
@pytest.mark.parametrize("seed", [1, 2])
def test_random_scenes_agree(seed, methods, spawn, dtype):
    objects, p0, v0 = random_scene(seed, methods)
    a, b = both(objects, p0.astype(dtype), v0.astype(dtype), 30, spawn=spawn, methods=methods)
    # The rays do bounce around: some beyond the engine's first pass (traced again).
    assert a.count.sum() > 300 and a.count.max() > scene_module.ENGINE_SLOTS
    assert np.any(a.flat_events == scene_module.REFRACT)
    assert_same(a, b)


@needs_numba
def test_one_ray_agrees_with_many():
    objects, p0, v0 = random_scene(3, {})
    for backend in ("numpy", "numba"):
        scene = Scene(objects, backend=backend)
        paths = scene.trace_many(p0[:40], v0[:40], 30)
        for i in range(40):
            one, row = scene.trace(p0[i], v0[i], 30), paths.path(i)
            assert one.events == row.events and np.array_equal(one.hits, row.hits)
            assert np.array_equal(one.points, row.points)
            assert np.array_equal(one.directions, row.directions)


@needs_numba
def test_answers_do_not_depend_on_the_thread_count():
    objects, p0, v0 = random_scene(4, {})
    p0, v0 = np.repeat(p0, 4, axis=0), np.repeat(v0, 4, axis=0)
    scene = Scene(objects, backend="numba")
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = scene.trace_many(p0, v0, 30)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = scene.trace_many(p0, v0, 30)
    finally:
        numba.set_num_threads(before)
    assert_same(one, two, ulps=0)


# === Ragged Paths, keep="last", chunks === #


def padded_by_hand(scene, o, d, max_bounces):
    """The padded arrays as `Scene._paths` built them before Paths went ragged."""
    records = list(scene._run(o, d, max_bounces))
    n, b = len(o), len(records)
    points = np.full((n, b, 3), np.nan, dtype=o.dtype)
    dirs = np.full((n, b, 3), np.nan, dtype=o.dtype)
    hits, events = np.full((n, b), -1), np.full((n, b), -1, dtype=np.int8)
    count = np.zeros(n, dtype=int)
    for k, (idx, p, v, obj, ev, _face) in enumerate(records):
        points[idx, k], dirs[idx, k], hits[idx, k], events[idx, k] = p, v, obj, ev
        count[idx] += 1
    return points, dirs, hits, events, count


@pytest.mark.parametrize("dtype", DTYPES)
def test_padded_views_are_the_old_arrays(dtype):
    objects, p0, v0 = random_scene(5, {})
    scene = Scene(objects, backend="numpy")
    paths = scene.trace_many(p0.astype(dtype), v0.astype(dtype), 12)
    p0, v0 = paths.origins, paths.v0  # as trace_many checked them
    for old, new in zip(padded_by_hand(scene, p0, v0, 12), ("points", "directions", "hits",
                                                            "events", "count")):  # fmt: skip
        got = getattr(paths, new)
        assert got.dtype == old.dtype and got.shape == old.shape
        assert np.array_equal(got, old, equal_nan=True), new


@pytest.mark.parametrize("backend", ["numpy", pytest.param("numba", marks=needs_numba)])
def test_keep_last_and_chunks_give_the_full_answers(backend, monkeypatch):
    objects, p0, v0 = random_scene(6, {})
    scene = Scene(objects, backend=backend)
    full = scene.trace_many(p0, v0, 20)
    last = scene.trace_many(p0, v0, 20, keep="last")
    assert np.array_equal(last.count, full.count) and np.array_equal(last.kept, full.count > 0)
    ends = full.offsets[1:][full.count > 0] - 1
    assert np.array_equal(last.flat_points, full.flat_points[ends])
    assert np.array_equal(last.flat_directions, full.flat_directions[ends])
    assert np.array_equal(last.flat_hits, full.flat_hits[ends])
    assert last.points.shape == (len(p0), 1, 3)
    chunks = list(scene.trace_chunks(p0, v0, 20, chunk=64))
    assert [start for start, _ in chunks] == list(range(0, len(p0), 64))
    joined = np.concatenate([c.flat_points for _, c in chunks])
    assert np.array_equal(joined, full.flat_points)
    assert np.array_equal(np.concatenate([c.count for _, c in chunks]), full.count)
    # Small internal chunks (the memory bound) change nothing either.
    monkeypatch.setattr(scene_module, "CHUNK_PAIRS", 50)
    monkeypatch.setattr(scene_module, "CHUNK_SLOTS", 100)
    assert_same(Scene(objects, backend=backend).trace_many(p0, v0, 20), full, ulps=0)


# === Trapped rays: max_bounces, rows as they are needed, Ctrl-C, memory === #

# Two parallel mirrors and a ray between them, up and down for ever; a second ray
# beside them escapes at once.
TRAPPED = [Plane([0, 0, 0], [0, 0, 1]), Plane([0, 0, 1], [0, 0, -1])]
TRAPPED_O = np.array([[0.1, 0.2, 0.5], [0.3, 0.1, 0.25], [0.0, 0.0, 2.0]])
TRAPPED_D = np.array([[0.01, 0.0, 1.0], [0.0, -0.02, 1.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("backend", ["numpy", pytest.param("numba", marks=needs_numba)])
def test_max_bounces_beyond_the_limit_is_refused(backend):
    scene = Scene(TRAPPED, backend=backend)
    limit = scene_module.MAX_BOUNCES
    for call in (
        lambda m: scene.trace(TRAPPED_O[0], TRAPPED_D[0], max_bounces=m),
        lambda m: scene.trace_many(TRAPPED_O, TRAPPED_D, max_bounces=m),
        lambda m: next(scene.trace_chunks(TRAPPED_O, TRAPPED_D, max_bounces=m)),
    ):
        for bad in (limit + 1, 10**9):
            with pytest.raises(lesson.InputError, match=f"max_bounces must be at most {limit}"):
                call(bad)
    # At the limit, a ray that escapes at once costs no more than with the default.
    assert scene.trace(TRAPPED_O[2], TRAPPED_D[2], max_bounces=limit).events == ()


@needs_numba
@pytest.mark.parametrize("max_bounces", [9, 300, 5000])
def test_a_trapped_ray_keeps_every_event_as_its_rows_grow(max_bounces):
    # Room for a few events at first (ENGINE_SLOTS rays at once, SPARE_ROWS one ray),
    # traced again with more until max_bounces: the same events as the numpy backend.
    fast, slow = (Scene(TRAPPED, backend=b) for b in ("numba", "numpy"))
    many = fast.trace_many(TRAPPED_O, TRAPPED_D, max_bounces)
    assert many.count.tolist() == [max_bounces, max_bounces, 0]
    if max_bounces <= 300:  # (the numpy backend takes 0.1 ms a bounce)
        assert_same(many, slow.trace_many(TRAPPED_O, TRAPPED_D, max_bounces))
    for i in range(2):
        one, row = fast.trace(TRAPPED_O[i], TRAPPED_D[i], max_bounces), many.path(i)
        assert len(one) == max_bounces and one.events == row.events
        assert np.array_equal(one.points, row.points) and np.array_equal(one.hits, row.hits)
        z = one.points[:, 2]  # on one mirror or the other, within rounding
        assert np.all(np.isfinite(one.points)) and np.all(np.abs(z - np.round(z)) < 1e-12)


@pytest.mark.parametrize("backend", ["numpy", pytest.param("numba", marks=needs_numba)])
def test_trapped_rays_are_traced_in_chunks_of_bounded_work(backend, monkeypatch):
    # Python sees Ctrl-C only between calls of the compiled tracer: a call gets at
    # most CHUNK_WORK bounces (rays x max_bounces), and the answers do not change.
    scene = Scene(TRAPPED, backend=backend)
    o, d = np.repeat(TRAPPED_O, 20, axis=0), np.repeat(TRAPPED_D, 20, axis=0)
    whole = scene.trace_many(o, d, 40)
    monkeypatch.setattr(scene_module, "CHUNK_WORK", 200)
    calls = []
    chunk = scene._engine_chunk if backend == "numba" else scene._numpy_chunk
    monkeypatch.setattr(scene, "_engine_chunk" if backend == "numba" else "_numpy_chunk",
                        lambda o, *a, **k: calls.append(len(o)) or chunk(o, *a, **k))  # fmt: skip
    for keep in ("all", "last"):
        calls.clear()
        part = scene.trace_many(o, d, 40, keep=keep)
        if backend == "numba":
            assert max(calls) <= 200 // 40 and sum(calls) == len(o)
        if keep == "all":
            assert_same(part, whole, ulps=0)
        else:
            assert np.array_equal(part.count, whole.count)


def test_paths_larger_than_the_memory_are_refused_with_a_way_out(monkeypatch, tmp_path):
    # An allocation larger than the memory may be granted and the process killed as it
    # fills it: beyond CHECKED_BYTES the memory available is looked at first.
    meminfo = tmp_path / "meminfo"
    meminfo.write_text("MemTotal: 4000 kB\nMemAvailable:     1000 kB\n")
    monkeypatch.setattr(scene_module, "MEMINFO", str(meminfo))
    monkeypatch.setattr(scene_module, "CHECKED_BYTES", 1 << 16)
    for backend in ("numpy", "numba") if numba else ("numpy",):
        scene = Scene(TRAPPED, backend=backend)
        with pytest.raises(
            MemoryError, match="more than the 0.0 GiB of memory available.*keep='last'"
        ):
            scene.trace_many(
                np.repeat(TRAPPED_O, 10, axis=0), np.repeat(TRAPPED_D, 10, axis=0), 3000
            )
        # What fits is traced as ever, and keep="last" fits.
        assert scene.trace_many(TRAPPED_O, TRAPPED_D, 20).count.tolist() == [20, 20, 0]
        last = scene.trace_many(np.repeat(TRAPPED_O, 10, axis=0), np.repeat(TRAPPED_D, 10, axis=0),
                                3000, keep="last")  # fmt: skip
        assert last.count.max() == 3000


def test_no_rays_and_no_hits():
    scene = Scene([Sphere([0, 0, 0], 1)], backend="numpy")
    empty = scene.trace_many(np.zeros((0, 3)), np.zeros((0, 3)) + [0, 0, 1])
    assert empty.points.shape == (0, 0, 3) and len(empty) == 0
    miss = scene.trace_many([[5.0, 5, 5]], [0, 0, 1])
    assert miss.points.shape == (1, 0, 3) and miss.path(0).events == ()


# === Choosing the backend === #


def test_unknown_backend_and_keep_are_refused():
    with pytest.raises(lesson.InputError, match="backend must be one of"):
        Scene([Sphere([0, 0, 0], 1)], backend="cuda")
    with pytest.raises(lesson.InputError, match="keep must be one of"):
        Scene([Sphere([0, 0, 0], 1)]).trace_many([[0, 0, -5.0]], [0, 0, 1], keep="first")


def test_the_environment_sets_what_auto_means(monkeypatch):
    monkeypatch.setenv("LESSON_BACKEND", "numpy")
    assert Scene([Sphere([0, 0, 0], 1)]).backend == "numpy"
    monkeypatch.setenv("LESSON_BACKEND", "fortran")
    with pytest.raises(lesson.InputError, match="LESSON_BACKEND"):
        Scene([Sphere([0, 0, 0], 1)])


@needs_numba
def test_auto_is_numba_when_installed(monkeypatch):
    monkeypatch.delenv("LESSON_BACKEND", raising=False)
    assert Scene([Sphere([0, 0, 0], 1)]).backend == "numba"


WITHOUT_NUMBA = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "numba":
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
sys.meta_path.insert(0, Block())
import json
import numpy as np
import lesson
from lesson.numerics import catalogue
out = {"auto": lesson.Scene([lesson.Sphere((0, 0, 0), 1)]).backend}
try:
    lesson.Scene([lesson.Sphere((0, 0, 0), 1)], backend="numba")
except lesson.InputError as e:
    out["numba"] = str(e)
# One ray runs the scalar kernels as plain Python; many rays the numpy arrays.
bad = 0
for pc in catalogue.paths(quick=True):
    for spawn in ("exclude", "offset", "t_min"):
        for dtype in (np.float64, np.float32):
            scene = lesson.Scene(pc.objects, spawn=spawn, backend="numpy")
            p0 = np.atleast_2d(np.asarray(pc.p0, dtype))[:3]
            v0 = np.atleast_2d(np.asarray(pc.v0, dtype))[:3]
            many = scene.trace_many(p0, v0, min(pc.bounces, 60))
            for i in range(len(p0)):
                one, row = scene.trace(p0[i], v0[i], min(pc.bounces, 60)), many.path(i)
                same = one.events == row.events and np.array_equal(one.hits, row.hits)
                same = same and np.array_equal(one.points, row.points)
                bad += not (same and np.array_equal(one.directions, row.directions))
out["bad"] = bad
out["loaded"] = "numba" in sys.modules
print(json.dumps(out))
"""


def test_without_numba_the_numpy_backend_and_plain_python_kernels_work():
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run(
        [sys.executable, "-c", WITHOUT_NUMBA], capture_output=True, text=True, timeout=300, env=env
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.splitlines()[-1])
    assert out["auto"] == "numpy" and not out["loaded"]
    assert out["numba"] == 'backend="numba" needs numba: pip install "lesson[fast]"'
    assert out["bad"] == 0
