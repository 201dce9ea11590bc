"""The shortcuts around the tracer give what the general way gives, bit for bit.

(a) `Scene.trace` on a plain ray (`_validate.plain_floats`: three Python numbers,
    or a float64 array of shape (3,)) against the same call with the shortcut
    turned off: the same Path, and on bad input the same error and message.
(b) The compiled check of many rays (`engine.rays.checked`) against
    `_validate.vectors` and `directions`, on random and extreme rays; a bad ray
    is refused with the numpy checks' message.
(c) `trace_many` with the compiled check, the in-place joining of chunks and
    the ragged arrays by reshape or compress: the same `Paths` as the numpy
    checks give, and as the numpy backend (within its few ulps).
"""

import importlib.util
import json
import os
import subprocess
import sys
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest
from test_engine import assert_same

import lesson
from lesson import Scene, Sphere, _validate
from lesson.tracer import allocator
from lesson.tracer import scene as scene_module
from lesson.tracer.scenefile import load_scene

numba_here = scene_module._numba_available()
needs_numba = pytest.mark.skipif(not numba_here, reason="numba is not installed")
BACKENDS = ["numpy", pytest.param("numba", marks=needs_numba)]


def exercise4(backend):
    scene, p0, v0, max_bounces = load_scene(files("lesson") / "examples" / "exercise4.json")
    return scene.using(backend), p0, v0, max_bounces


def general(monkeypatch):
    """Turn the plain-ray shortcut off (for the rest of the test)."""
    monkeypatch.setattr(_validate, "plain_floats", lambda p0, v0: None)


def assert_same_path(a, b):
    for name in ("p0", "v0", "points", "directions", "hits", "faces"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), name
    assert a.events == b.events


# === (a) One plain ray === #

RAYS = [
    ([1.0, 0.0, -2.0], [1.0, 1.0, 5.0]),  # exercise 4's
    ((1.0, 0.0, -2.0), (1.0, 1.0, 5.0)),
    ([1, 0, -2], [1, 1, 5]),  # ints
    ([1, 0.0, -2], (1, 1.0, 5)),  # ints and floats
    (np.array([1.0, 0.0, -2.0]), np.array([1.0, 1.0, 5.0])),
    (np.array([1.0, 0.0, -2.0]), np.array([1.0, 1.0, 5.0], dtype=np.float32)),
    (np.array([1.0, 0.0, -2.0, 7.0])[:3], np.array([1.0, 9.0, 1.0, 9.0, 5.0])[::2]),  # views
    ([1.0, 0.0, -2.0], [1e200, 1e200, 5e200]),  # huge: scaled before the length
    ([1.0, 0.0, -2.0], [1e-200, 1e-200, 5e-200]),  # tiny
    ([1.0, 0.0, -2.0], [5e-324, 5e-324, 2.5e-323]),  # subnormal
    ([1.0, -0.0, -2.0], [0.3, 0.1, 1.7]),
    ([1.0, 0.0, -2.0], [2**53, 2**53, 5 * 2**50]),  # the largest exact ints
    ([1.0, 0.0, -2.0], [2**53 + 1, 1, 5]),  # beyond: the general way
    (np.array([1.0, 0.0, -2.0], dtype=np.float32), np.array([1.0, 1.0, 5.0], np.float32)),
    ([np.float64(1), 0.0, -2.0], [1.0, 1.0, np.float32(5)]),  # numpy scalars
    ([True, 0, -2], [1, 1, 5]),  # a bool among ints: numpy reads it as 1 (as before)
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("p0, v0", RAYS)
def test_a_plain_ray_gives_the_general_path(backend, p0, v0, monkeypatch):
    scene, _, _, max_bounces = exercise4(backend)
    fast = scene.trace(p0, v0, max_bounces)
    general(monkeypatch)
    slow = scene.trace(p0, v0, max_bounces)
    assert_same_path(fast, slow)
    assert fast.p0.dtype == (np.float32 if getattr(p0, "dtype", None) == np.float32 else float)
    assert not np.shares_memory(fast.p0, p0) and not np.shares_memory(fast.v0, v0)


def test_plain_rays_take_the_shortcut_and_others_do_not():
    assert _validate.plain_ray([1, 2, 3], (0.0, 0.0, 2.0))[1] == (1.0, 2.0, 3.0, 0.0, 0.0, 1.0)
    assert _validate.plain_ray(np.ones(3), np.ones(3, np.float32)) is not None
    for p0 in (np.ones(3, np.float32), [1, 2], [1, 2, 3, 4], [[1, 2, 3]], np.ones((1, 3)),
               [True, 0, 0], [1, 2, 3j], "abc", [np.float64(1), 2.0, 3.0],
               np.ones(3).astype(">f8")):  # fmt: skip
        assert _validate.plain_ray(p0, [0, 0, 1]) is None, p0
    assert _validate.plain_ray([0, 0, 0], [1e308, 1e308, 1e308]) is None  # sum overflows


def test_the_shortcut_scales_as_directions_does():
    rng = np.random.default_rng(0)
    v = rng.standard_normal((3000, 3)) * 10.0 ** rng.integers(-300, 300, (3000, 1))
    v[::7, 1] = 0.0
    for row in v:
        (_, fast), floats = _validate.plain_ray([0.0, 0.0, 0.0], row.tolist())
        slow = _validate.directions(row, "v0")
        assert fast.tobytes() == slow.tobytes() and floats[3:] == tuple(slow.tolist())


BAD = [
    ([np.nan, 0, 0], [0, 0, 1]),
    ([0, 0, 0], [np.inf, 0, 0]),
    ([0, 0, 0], [0, 0, 0]),  # zero vector
    ([0, 0, 0], [1e-320 * 0, 0.0, -0.0]),
    ([0, 0, 0], [0, 1]),  # wrong shape
    ([0, 0, 0], [[0, 0, 1]]),
    ([0, 0, 0, 0], [0, 0, 1]),
    ([0, 0, 0], [0, 0, 1j]),  # complex
    ([0, 0, 0j], [0, 0, 1]),
    ([True, False, True], [0, 0, 1]),  # bool
    ([0, 0, 0], np.array([0, 0, 1], dtype=bool)),
    (["0", "0", "0"], [0, 0, 1]),  # strings
    ([0, 0, 0], "001"),
    ([0, 0, 0], [0, 0, 10**400]),  # beyond the float range
    (np.array([0, 0, np.nan]), np.array([0, 0, 1.0])),
    (np.array([0, 0, 0.0]), np.array([0, 0, 0.0])),
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("p0, v0", BAD)
def test_bad_plain_rays_raise_the_general_error(backend, p0, v0, monkeypatch):
    scene = exercise4(backend)[0]
    with pytest.raises(lesson.InputError) as fast:
        scene.trace(p0, v0)
    general(monkeypatch)
    with pytest.raises(lesson.InputError) as slow:
        scene.trace(p0, v0)
    assert str(fast.value) == str(slow.value) and type(fast.value) is type(slow.value)
    assert "p0" in str(fast.value) or "v0" in str(fast.value)


def test_spare_rows_are_not_shared_between_paths():
    scene, p0, v0, max_bounces = exercise4("auto")  # numba's, or plain Python's
    one = scene.trace(p0, v0, max_bounces)
    points = one.points.copy()
    two = scene.trace(p0, [1.0, 1.0, 5.1], max_bounces)
    assert len(one) == len(two) == 4 and not np.array_equal(two.points, points)
    assert np.array_equal(one.points, points)  # not overwritten by the second ray
    names = ("p0", "v0", "points", "directions", "hits", "faces")
    for name in names:
        assert not np.shares_memory(getattr(one, name), getattr(two, name)), name
    # The tracer lays the rows out for one copy (p0, v0, points, directions in one
    # array): each field still holds exactly its own rows.
    assert one.p0.tolist() == [float(x) for x in p0] and not np.array_equal(one.v0, two.v0)
    none = scene.trace(p0, -np.asarray(v0, float), max_bounces)  # it meets nothing
    assert len(none) == 0 and none.points.shape == none.directions.shape == (0, 3)
    assert none.hits.shape == none.faces.shape == (0,) and none.v0.tolist() == (-one.v0).tolist()


# === (b) The compiled check of many rays === #


def extreme_rays(n, dtype, seed=1):
    """Origins and directions over the float range, zeros and -0 among the components."""
    rng = np.random.default_rng(seed)
    top = 300 if dtype == np.float64 else 35
    d = rng.standard_normal((n, 3)) * 10.0 ** rng.integers(-top, top, (n, 1))
    d *= 10.0 ** rng.integers(-6, 7, (n, 3))  # components of different sizes too
    d[::5, 0], d[1::5, 2] = 0.0, -0.0
    o = rng.standard_normal((n, 3)) * 10.0 ** rng.integers(-top, top, (n, 1))
    with np.errstate(over="ignore"):
        o, d = o.astype(dtype), d.astype(dtype)
    keep = np.isfinite(d).all(axis=1) & np.isfinite(o).all(axis=1) & (d != 0).any(axis=1)
    return o[keep], d[keep]


@needs_numba
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_compiled_check_is_the_numpy_one_bit_for_bit(dtype):
    from lesson.tracer.engine import rays

    o, d = extreme_rays(20_000, dtype)
    assert len(o) > 15_000
    got = rays.checked(o, d)
    assert got is not None
    want_o = _validate.vectors(o, "origins")
    want_d = _validate.directions(d, "directions", dtype=want_o.dtype)
    for x, y in zip(got, (want_o, want_d)):
        assert x.dtype == dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
    assert not np.shares_memory(got[0], o) and not np.shares_memory(got[1], d)


@needs_numba
def test_compiled_check_broadcasts_and_converts_as_rays_does(monkeypatch):
    from lesson.tracer.engine import rays

    # (float32 values: the conversions to float32 below are exact, never inf)
    o, d = (x.astype(np.float64) for x in extreme_rays(500, np.float32, seed=2))
    one_o, one_d = o[0], d[0]
    cases = [
        (o, d), (one_o, d), (o, one_d), (one_o, one_d), (np.broadcast_to(one_o, o.shape), d),
        (o, np.broadcast_to(one_d, d.shape)), (o[::2][:100], d[1::2][:100]), (o.astype(np.float32), d),
        (o, d.astype(np.float32)), (o.tolist(), d.tolist()), (np.zeros((0, 3)), np.ones((0, 3))),
    ]  # fmt: skip
    scene = Scene([Sphere([0, 0, 0], 1)], backend="numba")
    for origins, directions in cases:
        fast = scene._rays(origins, directions)
        with monkeypatch.context() as m:
            m.setattr(rays, "checked", lambda *a: None)
            slow = scene._rays(origins, directions)
        for x, y in zip(fast, slow):
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
            assert x.flags.c_contiguous and x.flags.writeable and x.base is None


BAD_MANY = [
    (np.zeros((4, 3)), np.array([[0, 0, 1.0]] * 3 + [[0, 0, 0.0]])),  # a zero direction
    (np.zeros((4, 3)), np.array([[0, 0, 1.0]] * 3 + [[np.nan, 0, 1]])),
    (np.array([[0, 0, 1.0]] * 3 + [[np.inf, 0, 1]]), np.ones((4, 3))),
    (np.zeros((4, 3)), np.ones((3, 3))),  # shapes
    (np.zeros((1, 3)), np.ones((3, 3))),
    (np.zeros((4, 3, 1)), np.ones((4, 3))),
    (np.zeros((4, 2)), np.ones((4, 3))),
    (np.zeros((2, 3), np.float32), np.array([[0, 0, 1e300], [0, 0, 1]])),  # inf in float32
    (np.zeros((2, 3)), np.array([[0, 0, 1e-46], [0, 0, 1]], np.float32) * 0),
    (np.zeros((2, 3)), np.ones((2, 3), dtype=complex)),
    (np.zeros((2, 3)), np.ones((2, 3), dtype=bool)),
]


@needs_numba
@pytest.mark.parametrize("origins, directions", BAD_MANY)
@pytest.mark.filterwarnings("ignore:overflow encountered in cast:RuntimeWarning")  # 1e300 to f32
def test_bad_rays_are_refused_with_the_numpy_message(origins, directions):
    messages = []
    for backend in ("numba", "numpy"):
        with pytest.raises(lesson.InputError) as error:
            Scene([Sphere([0, 0, 0], 1)], backend=backend).trace_many(origins, directions)
        messages.append(str(error.value))
    assert messages[0] == messages[1]
    assert "origins" in messages[0] or "directions" in messages[0]


# === (c) trace_many's answers === #


def exercise4_rays(n):
    """benchmarks/peers.py's rays about exercise 4's (half of them hit)."""
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "peers.py"
    spec = importlib.util.spec_from_file_location("peers_bench", path)
    peers = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(peers)
    return peers.exercise4_rays(n)


def assert_same_paths(a, b):
    for name in ("flat_points", "flat_directions", "flat_hits", "flat_events", "flat_faces",
                 "count", "kept", "origins", "v0"):  # fmt: skip
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), name


@needs_numba
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("max_bounces, keep", [(1, "all"), (4, "all"), (12, "all"), (12, "last")])
def test_trace_many_is_unchanged(dtype, max_bounces, keep, monkeypatch):
    from lesson.tracer.engine import rays

    o, d = (x.astype(dtype) for x in exercise4_rays(3000))
    scene = exercise4("numba")[0]
    got = scene.trace_many(o, d, max_bounces, keep=keep)
    assert 0 < np.count_nonzero(got.count) < len(o)  # some rays hit, some do not
    # The numpy checks and one chunk, joined as before: the same bits.
    monkeypatch.setattr(rays, "checked", lambda *a: None)
    assert_same_paths(got, scene.trace_many(o, d, max_bounces, keep=keep))
    # Many chunks, appended in place (several rays of 12 events traced twice).
    monkeypatch.setattr(scene_module, "CHUNK_SLOTS", 256)
    assert_same_paths(got, scene.trace_many(o, d, max_bounces, keep=keep))
    # And the numpy backend, within the engine's few ulps (tests/test_engine.py).
    assert_same(got, scene.using("numpy").trace_many(o, d, max_bounces, keep=keep))


@pytest.mark.parametrize("backend", BACKENDS)
def test_ragged_by_reshape_and_by_compress(backend, monkeypatch):
    """Every ray hitting (reshape) and some missing (compress), in one chunk and many."""
    scene = Scene([Sphere([0, 0, 0], 1, glass=1.5)], backend=backend)  # in and out: 2 events
    n = 400
    d = np.tile([0.0, 0.0, 1.0], (n, 1))
    o = np.column_stack([np.linspace(-0.5, 0.5, n), np.zeros(n), np.full(n, -5.0)])
    for max_bounces in (1, 2):
        whole = scene.trace_many(o, d, max_bounces)
        assert np.all(whole.count == max_bounces)  # the reshape
        o2 = o.copy()
        o2[::3, 0] = 7.0  # these miss
        part = scene.trace_many(o2, d, max_bounces)
        assert np.array_equal(part.count, np.where(np.arange(n) % 3, max_bounces, 0))
        assert np.array_equal(part.flat_points, whole.points[np.arange(n) % 3 > 0].reshape(-1, 3))
        with monkeypatch.context() as m:
            m.setattr(scene_module, "CHUNK_SLOTS", 16)
            m.setattr(scene_module, "CHUNK_PAIRS", 16)
            assert_same_paths(part, scene.trace_many(o2, d, max_bounces))
            assert_same_paths(whole, scene.trace_many(o, d, max_bounces))


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_answer_grows_past_its_room_as_the_rays_bounce_more(backend, monkeypatch):
    # The answer keeps room ahead at the events a ray so far; rays that bounce more
    # and more, chunk after chunk, outgrow it again and again: the same answer.
    # Two mirrors, z = 0 and z = 1 for 0 < x < 10: the steeper a ray, the more
    # bounces before it leaves them.
    corners = np.array([[0, -1, 0], [10, -1, 0], [10, 1, 0], [0, 1, 0]], float)
    mirrors = [lesson.Mesh(corners + [0, 0, z], [[0, 1, 2], [0, 2, 3]]) for z in (0, 1)]
    n = 240
    o = np.column_stack([np.zeros(n), np.zeros(n), np.full(n, 0.5)])
    d = np.column_stack([np.ones(n), np.zeros(n), np.linspace(0.0, 3.0, n)])
    scene = Scene(mirrors, backend=backend)
    whole = scene.trace_many(o, d, 60)
    assert whole.count[0] < whole.count[-1] and whole.count.max() < 60
    monkeypatch.setattr(scene_module, "CHUNK_SLOTS", 24)
    monkeypatch.setattr(scene_module, "CHUNK_PAIRS", 24)
    grown = []
    real = scene_module._grow
    monkeypatch.setattr(scene_module, "_grow", lambda f, r: grown.append(r) or real(f, r))
    parts = scene.trace_many(o, d, 60)
    assert len(grown) > 2  # the room ran out more than once
    assert_same_paths(whole, parts)


def _run_json(script, **env):
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         env={**os.environ, **env}, check=True)  # fmt: skip
    return json.loads(out.stdout)


def test_freed_answers_pages_are_used_again(tmp_path):
    # glibc gives a freed answer's pages back to the system, and the next call's
    # answer pays a page fault for each page anew (2.3 us each on the course's
    # machine) unless `lesson.tracer.allocator` has raised its thresholds.
    script = tmp_path / "faults.py"
    script.write_text(
        "import json, resource\n"
        "import numpy as np\n"
        "from lesson import Scene, Sphere\n"
        "from lesson.tracer import allocator\n"
        "scene = Scene([Sphere([0, 0, 0], 1), Sphere([2.5, 0, 0], 1)], backend='numpy')\n"
        "rng = np.random.default_rng(6)\n"
        "o = np.tile([1.25, 0.3, -6.0], (30000, 1))\n"
        "d = np.array([0, 0, 1.0]) + 0.08 * rng.standard_normal((30000, 3))\n"
        "scene.trace_many(o, d, 10)\n"
        "before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt\n"
        "for _ in range(4):\n"
        "    events = len(scene.trace_many(o, d, 10).flat_hits)\n"
        "faults = (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 4\n"
        "print(json.dumps([allocator.keep_freed(), faults, events]))\n"
    )
    kept, faults, events = _run_json(script)
    if not kept:
        pytest.skip("not glibc: lesson leaves the allocator alone")
    assert events > 10000  # an answer of some 650 kB and more in its parts
    assert faults < 100, f"{faults} page faults a call"
    assert _run_json(script, LESSON_MALLOC="0")[0] is False


def test_a_large_answers_pages_are_used_again_after_other_calls(tmp_path):
    # Beyond the thresholds' first settings: 1e6 first hits hold 75 MB (the rays'
    # copies, the answer), more than the 64 MiB trim threshold, and a call of another
    # scene in between used to leave them to be handed back and faulted in anew
    # (12000 faults a call here before `allocator.keep_freed(nbytes)`).
    script = tmp_path / "faults_large.py"
    script.write_text(
        "import json, resource\n"
        "import numpy as np\n"
        "from lesson import Scene, Sphere, Triangle\n"
        "from lesson.tracer import allocator\n"
        "big = Scene([Triangle([-1, -1, 0], [1, -1, 0], [0, 1, 0])])\n"
        "small = Scene([Sphere([0, 0, 0], 1), Sphere([2.5, 0, 0], 1)])\n"
        "rng = np.random.default_rng(6)\n"
        "n = 1_000_000\n"
        "o = np.column_stack([rng.uniform(-1, 1, (n, 2)), np.full(n, -3.0)])\n"
        "d = np.tile([0, 0, 1.0], (n, 1))\n"
        "o2 = np.tile([1.25, 0.3, -6.0], (20000, 1))\n"
        "d2 = np.array([0, 0, 1.0]) + 0.08 * rng.standard_normal((20000, 3))\n"
        "faults = []\n"
        "for _ in range(4):\n"
        "    small.trace_many(o2, d2, 10)\n"
        "    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt\n"
        "    events = len(big.trace_many(o, d, 1).flat_hits)\n"
        "    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)\n"
        "print(json.dumps([allocator.keep_freed(), faults, events]))\n"
    )
    # 4 KiB pages, whose faults count the pages (numpy asks for huge ones otherwise).
    kept, faults, events = _run_json(script, NUMPY_MADVISE_HUGEPAGE="0")
    if not kept:
        pytest.skip("not glibc: lesson leaves the allocator alone")
    if faults[0] < 5000:  # the first call's 75 MB are new pages, unless huge ones
        pytest.skip(f"{faults[0]} faults for 75 MB of new memory: huge pages, the test cannot tell")
    assert events > 400_000  # half the rays hit the triangle
    assert max(faults[1:]) < 100, f"{faults} page faults a call"


def test_first_hits_tell_the_allocator_what_they_held(tmp_path):
    # `Scene.first_hits` of many rays holds its answer (24 bytes a ray) and, through
    # the numpy backend, the rays' checked copies (48 more). Each call tells
    # `allocator.keep_freed` so, and the trim threshold rises to twice that: the next
    # call reuses those pages rather than faulting them in anew. (Before, the compiled
    # call after a numpy one faulted its 24 MB in every time in benchmarks/peers.py,
    # 5828 faults, and took 40 ms rather than 27.)
    script = tmp_path / "first_trim.py"
    script.write_text(
        "import json\n"
        "import numpy as np\n"
        "from lesson import Scene, Triangle\n"
        "from lesson.tracer import allocator, scene\n"
        "tri = [Triangle([-1, -1, 0], [1, -1, 0], [0, 1, 0])]\n"
        "n = 600_000\n"
        "o, d = np.zeros((n, 3)), np.tile([0.1, 0.2, 1.0], (n, 1))\n"
        "trims = []\n"
        "for backend in ['numba', 'numpy'] if scene._numba_available() else ['numpy']:\n"
        "    Scene(tri, backend=backend).first_hits(o, d)\n"
        "    trims.append(allocator._trim)\n"
        "print(json.dumps([allocator.keep_freed(), trims]))\n"
    )
    kept, trims = _run_json(script)
    if not kept:
        pytest.skip("not glibc: lesson leaves the allocator alone")
    n = 600_000
    assert trims[-1] >= 2 * 72 * n  # numpy: the copies and the answer
    if len(trims) == 2:  # compiled, the rays are read where they are: the answer only
        assert trims[0] == max(2 * 24 * n, 2 * allocator.MMAP_MAX)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_gather_is_the_boolean_index(dtype):
    from lesson.tracer.engine.ragged import gather

    rng = np.random.default_rng(3)
    n, width = 500, 6
    points, dirs = rng.standard_normal((2, n, width, 3)).astype(dtype).astype(np.float64)
    hits, faces = rng.integers(-1, 9, (2, n, width))
    events = rng.integers(0, 3, (n, width)).astype(np.int8)
    kept = rng.integers(0, width + 1, n)
    mask = np.arange(width) < kept[:, None]
    got = gather(points, dirs, hits, events, faces, kept, dtype)
    for x, y in zip(got, (points[mask].astype(dtype), dirs[mask].astype(dtype), hits[mask],
                          events[mask], faces[mask])):  # fmt: skip
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
    for bad in (kept[1:], np.where(kept == 0, width + 1, kept), kept - 1):
        with pytest.raises(ValueError, match="kept"):
            gather(points, dirs, hits, events, faces, bad, dtype)


@pytest.mark.parametrize("compiled", [True, False])
def test_gather_reads_each_rays_rows_from_src(compiled, monkeypatch):
    """Rows packed as `trace_rays` packs them: ray after ray within blocks, gaps between
    blocks, and rays whose rows are read by none (kept 0, as for the rays traced
    again): each ray's rows from src[i], copied in runs where they follow on."""
    from lesson.tracer.engine import ragged

    if compiled and not ragged.COMPILED:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(ragged, "COMPILED", compiled)
    rng = np.random.default_rng(5)
    n, width, block = 3000, 5, 700  # (segments of 1024 rays cut across the blocks)
    count = rng.integers(0, width + 1, n)
    kept = np.where(rng.random(n) < 0.05, 0, count)  # some rays' rows skipped
    src = np.empty(n, dtype=np.int64)
    for b in range(0, n, block):
        src[b : b + block] = b * width + np.cumsum(count[b : b + block]) - count[b : b + block]
    rows = n * width
    points, dirs = rng.standard_normal((2, rows, 3))
    hits, faces = rng.integers(-1, 9, (2, rows))
    events = rng.integers(0, 3, rows).astype(np.int8)
    got = ragged.gather(points, dirs, hits, events, faces, kept, np.float64, src=src)
    take = np.concatenate([np.arange(r, r + k) for r, k in zip(src, kept)])
    for x, y in zip(got, (points[take], dirs[take], hits[take], events[take], faces[take])):
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
    i = np.flatnonzero(kept)[-1]
    for row in (rows - kept[i] + 1, -1):  # the ray's last row past the end; before the start
        bad = src.copy()
        bad[i] = row
        with pytest.raises(ValueError, match="src"):
            ragged.gather(points, dirs, hits, events, faces, kept, np.float64, src=bad)
    with pytest.raises(ValueError, match="kept"):
        ragged.gather(points, dirs, hits, events, faces, kept - 1, np.float64, src=src)


@pytest.mark.parametrize("compiled", [True, False])
def test_gather_merges_two_passes_by_their_start_rows(compiled, monkeypatch):
    """As `_engine_chunk` merges the first pass and the rays traced again: each pass's
    rays gathered to their own rows of one answer (`start`), in ray order overall."""
    from lesson.tracer.engine import ragged

    if compiled and not ragged.COMPILED:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(ragged, "COMPILED", compiled)
    rng = np.random.default_rng(4)
    n, again = 300, rng.random(300) < 0.3
    passes = []
    for rays, width in ((n, 4), (int(again.sum()), 9)):
        points, dirs = rng.standard_normal((2, rays, width, 3))
        ints = rng.integers(-1, 9, (2, rays, width))
        events = rng.integers(0, 3, (rays, width)).astype(np.int8)
        passes.append((points, dirs, ints[0], events, ints[1], rng.integers(0, width + 1, rays)))
    first, second = passes
    count = first[5].copy()
    count[again] = second[5]
    first_kept = np.where(again, 0, first[5])
    total, start = int(count.sum()), np.cumsum(count) - count
    out = [np.full((total, 3), np.nan), np.full((total, 3), np.nan), np.full(total, -7),
           np.full(total, -7, np.int8), np.full(total, -7)]  # fmt: skip
    ragged.gather(*first[:5], first_kept, np.float64, out, start)
    ragged.gather(*second[:5], second[5], np.float64, out, start[again])
    # The same, ray by ray.
    expected = [[], [], [], [], []]
    j = 0
    for i in range(n):
        src, k, rows = (second, j, second[5][j]) if again[i] else (first, i, first[5][i])
        j += bool(again[i])
        for field, x in zip(expected, src[:5]):
            field.extend(x[k, :rows])
    for got, want in zip(out, expected):
        assert np.array_equal(got, np.array(want, dtype=got.dtype).reshape(got.shape))
    with pytest.raises(ValueError, match="start"):
        ragged.gather(*second[:5], second[5], np.float64, out, start[again] + total)


@pytest.mark.parametrize("max_bounces, keep", [(1, "all"), (12, "all"), (12, "last")])
def test_answers_keep_nothing_of_the_engines_scratch_rows(max_bounces, keep):
    """The engine's padded output goes to scratch rows reused by the next call: an
    answer must be its own, even where every ray kept all its rows (one pass, one chunk)."""
    scene = Scene([Sphere([0, 0, 0], 1, glass=1.5)], backend="auto")
    n = 300
    o = np.column_stack([np.linspace(-0.5, 0.5, n), np.zeros(n), np.full(n, -5.0)])
    d = np.tile([0.0, 0.0, 1.0], (n, 1))
    first = scene.trace_many(o, d, max_bounces, keep=keep)
    saved = [x.copy() for x in (first.flat_points, first.flat_directions, first.flat_hits,
                                first.flat_events, first.flat_faces, first.count)]  # fmt: skip
    o[:, 2], d[:, :] = 5.0, [0.0, 0.6, -0.8]  # other rays, other events
    second = scene.trace_many(o, d, max_bounces, keep=keep)
    assert not np.array_equal(second.flat_points, saved[0])
    for was, now in zip(saved, (first.flat_points, first.flat_directions, first.flat_hits,
                                first.flat_events, first.flat_faces, first.count)):  # fmt: skip
        assert np.array_equal(was, now)
        assert not any(np.shares_memory(now, x) for s in scene_module._SCRATCH for x in s)


def test_threads_tracing_many_rays_at_once_get_their_own_scratch():
    """trace_many from several threads at once (scratch sets are shared by all scenes):
    each answer as when traced alone."""
    from concurrent.futures import ThreadPoolExecutor

    scene = Scene([Sphere([0, 0, 0], 1), Sphere([2.2, 0, 0], 1), Sphere([1.1, 1.9, 0], 1)])
    rng = np.random.default_rng(8)
    bundles = []
    for _ in range(8):
        d = np.array([-0.11, -0.03, -1.0]) + 0.05 * rng.standard_normal((2000, 3))
        bundles.append((np.tile([1.1, 0.635, 4.0], (2000, 1)), d))
    alone = [scene.trace_many(o, d, 10) for o, d in bundles]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda od: scene.trace_many(*od, 10), bundles * 2))
    assert sum(int(a.count.sum()) for a in alone) > 2000
    for a, b in zip(alone * 2, together):
        assert_same_paths(a, b)


def test_threads_tracing_one_scene_get_their_own_rows():
    from concurrent.futures import ThreadPoolExecutor

    scene, p0, _, max_bounces = exercise4("auto")
    rng = np.random.default_rng(5)
    v0 = [[1.0, 1.0, 5.0] + 0.05 * rng.standard_normal(3) for _ in range(400)]
    alone = [scene.trace(p0, v, max_bounces) for v in v0]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda v: scene.trace(p0, v, max_bounces), v0))
    assert sum(len(a) for a in alone) > 400
    for a, b in zip(alone, together):
        assert_same_path(a, b)
