"""Bad input fails early, as `lesson.InputError` (a ValueError) naming the argument.

Never a silent NaN, never only a traceback from inside numpy. The command line
turns the same errors into one line on stderr and exit status 2.
"""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

import lesson
from lesson import cli
from lesson.tracer.engine import bvh
from lesson.tracer.scenefile import SceneFileError, load_scene

NAN, INF = float("nan"), float("inf")


def raises_naming(name, *also):
    """pytest.raises for an InputError whose message names `name` (as a word) and `also`."""
    words = [re.escape(name)] + [re.escape(a) for a in also]
    pattern = "".join(rf"(?=.*(?<![\w]){w}(?![\w]))" for w in words)
    return pytest.raises(lesson.InputError, match=re.compile(pattern, re.S | re.I))


def test_input_error_is_a_value_error():
    assert issubclass(lesson.InputError, ValueError)
    assert issubclass(SceneFileError, lesson.InputError)


# === Directions and points === #

BAD_DIRECTIONS = [
    ((0, 0, 0), "zero"),
    ((0.0, -0.0, 0.0), "zero"),
    ((1, NAN, 2), "finite"),
    ((INF, 0, 1), "finite"),
    ((1, 2), "shape"),
    ("up", "numbers"),
]
BAD_POINTS = [
    ((NAN, 0, 1), "finite"),
    ((0, -INF, 1), "finite"),
    ((1, 2, 3, 4), "shape"),
    ([[1, 2], [3, 4]], "shape"),
    ((None, 1, 2), "finite"),
]


def test_a_huge_value_is_shown_cut_in_the_message():
    # An int of 400 digits (a student's 10**400) was printed whole, in a message of 1200
    # characters; a message names the argument and shows a readable part of the value.
    with raises_naming("vertices", "within the float range", "characters") as e:
        lesson.Mesh([[10**400, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    assert len(str(e.value)) < 250


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_zero_direction_among_many_is_told_by_its_row(backend):
    # (as a NaN one is: a class's rays come from a file or a formula, and one of 1000 is 0)
    if backend == "numba" and not bvh.COMPILED:
        pytest.skip("numba is not installed")
    d = np.tile([0.0, 0.0, 1.0], (1000, 1))
    d[637] = 0.0
    scene = lesson.Scene([lesson.Sphere((0, 0, 5), 1)], backend=backend)
    for call in (scene.trace_many, scene.first_hits):
        with raises_naming("directions", "zero", "row 637"):
            call(np.zeros((1000, 3)), d)


@pytest.mark.parametrize("v0, what", BAD_DIRECTIONS)
def test_bad_direction(v0, what):
    with raises_naming("v0", what):
        lesson.intersect_plane((1, 2, 3), v0, (0, 0, 1))
    with raises_naming("v0", what):
        lesson.intersect_sphere((1, 2, 3), v0, 1.5)
    with raises_naming("v0", what):
        lesson.intersect_triangle((1, 2, 3), v0, (0, 0, 0), (1, 0, 0), (0, 1, 0))
    with raises_naming("v0", what):
        lesson.Sphere((0, 0, 0), 1).intersect((1, 2, 3), v0)
    with raises_naming("v0", what):
        lesson.Plane((0, 0, 0), (0, 0, 1)).intersect((1, 2, 3), v0)
    with raises_naming("v0", what):
        lesson.Scene([lesson.Sphere((0, 0, 0), 1)]).trace((1, 2, 3), v0)
    with raises_naming("v", what):
        lesson.refract(v0, (0, 1, 0), 1, 1.5)


@pytest.mark.parametrize("p0, what", BAD_POINTS)
def test_bad_point(p0, what):
    with raises_naming("p0", what):
        lesson.intersect_plane(p0, (0, 0, 1), (0, 0, 1))
    with raises_naming("p0", what):
        lesson.intersect_sphere(p0, (0, 0, 1), 2)
    with raises_naming("p0", what):
        lesson.intersect_triangle(p0, (0, 0, 1), (0, 0, 0), (1, 0, 0), (0, 1, 0))
    with raises_naming("p0", what):
        lesson.Triangle((0, 0, 0), (1, 0, 0), (0, 1, 0)).intersect(p0, (0, 0, 1))
    with raises_naming("p0", what):
        lesson.Scene([lesson.Plane((0, 0, 0), (0, 0, 1))]).trace(p0, (0, 0, 1))


def test_reflect_bad_arguments():
    with raises_naming("n", "zero"):
        lesson.reflect((1, 2, 3), (0, 0, 0))
    with raises_naming("v", "finite"):
        lesson.reflect((1, NAN, 3), (0, 0, 1))
    with raises_naming("n", "finite"):
        lesson.reflect((1, 2, 3), (0, INF, 1))


def test_extreme_but_valid_directions_are_accepted():
    # Not bad input: tiny and huge directions normalise without under/overflow.
    for v0 in [(1e-310, 0, -1e-310), (1e300, -1e300, -1e300), (0, 0, -1e-200)]:
        hit = lesson.intersect_plane((0.5, 0.5, 2), v0, (0, 0, 1))
        assert hit is not None and np.isfinite(hit.t)
        assert np.all(np.isfinite(hit.direction))
        assert np.linalg.norm(hit.direction) == pytest.approx(1, abs=1e-15)


# === Surfaces === #


@pytest.mark.parametrize(
    "q1, q2, q3",
    [
        ((1, 1, 1), (1, 1, 1), (4, 5, 6)),  # two corners the same
        ((0, 0, 0), (1, 2, 3), (2, 4, 6)),  # collinear
        ((2, 2, 2), (2, 2, 2), (2, 2, 2)),  # one point
    ],
)
def test_zero_area_triangle(q1, q2, q3):
    with raises_naming("q1", "q2", "q3", "area"):
        lesson.intersect_triangle((0, 0, 5), (0, 0, -1), q1, q2, q3)
    with raises_naming("q1", "q2", "q3", "area"):
        lesson.Triangle(q1, q2, q3)


def test_non_finite_triangle_vertex():
    with raises_naming("q2", "finite"):
        lesson.Triangle((0, 0, 0), (1, NAN, 0), (0, 1, 0))
    with raises_naming("q3", "finite"):
        lesson.intersect_triangle((0, 0, 5), (0, 0, -1), (0, 0, 0), (1, 0, 0), (0, INF, 0))


@pytest.mark.parametrize("n", [(0, 0, 0), (0.0, -0.0, 0.0), (NAN, 1, 0)])
def test_bad_plane_normal(n):
    with raises_naming("n"):
        lesson.intersect_plane((0, 0, 3), (0, 0, -1), n)
    with raises_naming("normal"):
        lesson.Plane((0, 0, 0), n)


def test_bad_plane_point():
    with raises_naming("point", "finite"):
        lesson.Plane((0, NAN, 0), (0, 0, 1))


@pytest.mark.parametrize("r", [0, -1, -0.0, NAN, INF, "big", None])
def test_bad_radius(r):
    with raises_naming("r"):
        lesson.intersect_sphere((0, 0, -5), (0, 0, 1), r)
    with raises_naming("r"):
        lesson.Sphere((0, 0, 0), r)


@pytest.mark.parametrize("r", [[1, 2], [1.5], np.ones((2, 2))])
def test_radius_must_be_one_number(r):
    with raises_naming("r"):
        lesson.intersect_sphere((0, 0, -5), (0, 0, 1), r)
    with raises_naming("r"):
        lesson.Sphere((0, 0, 0), r)


def test_bad_sphere_center():
    with raises_naming("center", "finite"):
        lesson.Sphere((0, INF, 0), 1)
    with raises_naming("center", "shape"):
        lesson.intersect_sphere((0, 0, -5), (0, 0, 1), 1, center=(0, 0))


@pytest.mark.parametrize("glass", [0, -1.5, NAN, INF, "crown", [1.5, 1.6]])
def test_bad_glass_index(glass):
    with raises_naming("glass"):
        lesson.Sphere((0, 0, 0), 1, glass=glass)


@pytest.mark.parametrize("bad", [0, -1, NAN, INF, "air"])
def test_bad_refractive_index(bad):
    with raises_naming("n1"):
        lesson.refract((1, -1, 0), (0, 1, 0), bad, 1.5)
    with raises_naming("n2"):
        lesson.refract((1, -1, 0), (0, 1, 0), 1.0, bad)
    with raises_naming("n1"):
        lesson.fresnel(0.5, bad, 1.5)
    with raises_naming("n2"):
        lesson.schlick(0.5, 1.0, bad)


def test_refract_zero_normal():
    with raises_naming("n", "zero"):
        lesson.refract((1, -1, 0), (0, 0, 0), 1.0, 1.5)


@pytest.mark.parametrize("cos_i", [-0.1, 1.5, NAN, [0.5, 2.0]])
def test_bad_cosine(cos_i):
    with raises_naming("cos_i"):
        lesson.fresnel(cos_i, 1.0, 1.5)
    with raises_naming("cos_i"):
        lesson.schlick(cos_i, 1.0, 1.5)


# === Scenes and arrays of rays === #

SCENE = [lesson.Sphere((0, 0, 0), 1), lesson.Triangle((3, 0, 0), (3, 1, 0), (3, 0, 1))]


def test_scene_bad_arguments():
    with raises_naming("objects[1]"):
        lesson.Scene([SCENE[0], (0, 0, 0)])
    with raises_naming("methods['sphere']"):
        lesson.Scene(SCENE, methods={"sphere": "quartic"})
    with raises_naming("spawn"):
        lesson.Scene(SCENE, spawn="nudge")
    scene = lesson.Scene(SCENE)
    for bad in (-1, 2.5, "10", True):
        with raises_naming("max_bounces"):
            scene.trace((0, 0, -5), (0, 0, 1), max_bounces=bad)
        with raises_naming("max_bounces"):
            scene.trace_many([(0, 0, -5)], [(0, 0, 1)], max_bounces=bad)


@pytest.mark.parametrize(
    "origins, directions",
    [
        (np.zeros((3, 3)), np.ones((4, 3))),  # different numbers of rays
        (np.zeros((2, 3)), np.ones((3, 2))),  # directions not 3-vectors
        (np.zeros((2, 2)), np.ones((2, 3))),  # origins not 3-vectors
        (np.zeros((2, 2, 3)), np.ones((2, 2, 3))),  # one axis too many
    ],
)
def test_trace_many_mismatched_shapes(origins, directions):
    with pytest.raises(lesson.InputError, match=r"origins|directions") as info:
        lesson.Scene(SCENE).trace_many(origins, directions)
    assert "shape" in str(info.value)


def test_trace_many_names_the_bad_row():
    origins = np.array([[0, 0, -5], [0, 0, -5], [1, NAN, -5]], float)
    with raises_naming("origins", "row 2"):
        lesson.Scene(SCENE).trace_many(origins, [(0, 0, 1)] * 3)
    directions = np.array([[0, 0, 1], [0, 0, 0], [0, 0, 1]], float)
    with raises_naming("directions", "zero"):
        lesson.Scene(SCENE).trace_many(np.zeros((3, 3)) - 5, directions)


def test_trace_wants_one_ray():
    with raises_naming("p0", "trace_many"):
        lesson.Scene(SCENE).trace(np.zeros((2, 3)), np.ones((2, 3)))


# === Scene files === #

GOOD = {
    "objects": [
        {"type": "sphere", "center": [0, 0, 0], "r": 1},
        {"type": "triangle", "q1": [3, 0, 0], "q2": [3, 1, 0], "q3": [3, 0, 1]},
        {"type": "plane", "point": [0, 0, -4], "normal": [0, 0, 1]},
    ],
    "ray": {"p0": [0.2, 0.1, -2], "v0": [0, 0, 1]},
}


def _with(path, value):
    """GOOD with the value at `path` (a tuple of keys) replaced, or removed if None."""
    data = json.loads(json.dumps(GOOD))
    *head, last = path
    where = data
    for key in head:
        where = where[key]
    if value is None:
        del where[last]
    else:
        where[last] = value
    return json.dumps(data)


MALFORMED = [
    # (file text, words the message must contain)
    ('{"objects": [', ["not valid JSON"]),
    ("[1, 2, 3]", ["top level"]),
    (_with(("ray",), None), ["ray"]),
    (_with(("objects",), None), ["objects"]),
    (_with(("objects",), []), ["objects"]),
    (_with(("objects", 0, "type"), "cube"), ["objects[0]", "type"]),
    (_with(("objects", 0, "r"), None), ["objects[0]", "r"]),
    (_with(("objects", 0, "radius"), 2), ["objects[0]", "radius"]),
    (_with(("objects", 0, "r"), 0), ["objects[0]", "r"]),
    (_with(("objects", 0, "r"), [1, 2]), ["objects[0]", "r"]),
    (_with(("objects", 0, "glass"), -1.5), ["objects[0]", "glass"]),
    (_with(("objects", 1, "q3"), [3, 2, 0]), ["objects[1]", "area"]),
    (_with(("objects", 1, "q1"), "corner"), ["objects[1]", "q1"]),
    (_with(("objects", 1, "q2"), [3, 1]), ["objects[1]", "q2", "shape"]),
    (_with(("objects", 2, "normal"), [0, 0, 0]), ["objects[2]", "normal"]),
    (_with(("ray", "v0"), None), ["ray", "v0"]),
    (_with(("max_bounces",), -3), ["max_bounces"]),
    (_with(("max_bounces",), "ten"), ["max_bounces"]),
    (_with(("methods",), {"triangle": "guess"}), ["methods", "triangle"]),
    (_with(("methods",), "robust"), ["methods"]),
    (_with(("spawn",), "jiggle"), ["spawn"]),
    (_with(("colour",), "red"), ["colour"]),
]


@pytest.mark.parametrize("text, words", MALFORMED)
def test_malformed_scene_file(tmp_path, text, words):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(SceneFileError) as info:
        load_scene(path)
    message = str(info.value)
    assert str(path) in message  # names the file ...
    for word in words:  # ... and the field
        assert word.lower() in message.lower()


def test_good_scene_file_loads(tmp_path):
    # The malformed files above are all one change away from this one.
    path = tmp_path / "good.json"
    path.write_text(json.dumps(GOOD))
    scene, p0, v0, max_bounces = load_scene(path)
    assert len(scene.objects) == 3 and max_bounces == 100
    path = scene.trace(p0, v0)
    assert len(path) >= 1


def test_missing_scene_file(tmp_path):
    with pytest.raises(SceneFileError, match="cannot read"):
        load_scene(tmp_path / "nowhere.json")


# === The command line: one line on stderr, exit status 2 === #

CLI_CASES = [text for text, _ in MALFORMED] + [
    _with(("ray", "v0"), [0, 0, 0]),  # read fine, fails when traced
    _with(("ray", "p0"), [0, "x", 1]),
]


@pytest.mark.parametrize("text", CLI_CASES)
def test_cli_bad_scene_in_process(tmp_path, capsys, text):
    path = tmp_path / "bad.json"
    path.write_text(text)
    assert cli.main(["trace", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.endswith("\n") and err.count("\n") == 1 and err.startswith("error: ")


@pytest.mark.parametrize(
    "text, word",
    [
        (MALFORMED[0][0], "JSON"),
        (_with(("objects", 1, "q3"), [3, 2, 0]), "area"),
        (_with(("ray", "v0"), [0, 0, 0]), "v0"),
        (_with(("objects", 0, "r"), [1, 2]), "r"),
    ],
)
def test_cli_bad_scene_subprocess(tmp_path, text, word):
    path = tmp_path / "bad.json"
    path.write_text(text)
    out = subprocess.run(
        [sys.executable, "-m", "lesson", "trace", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.splitlines()
    assert len(lines) == 1 and word in lines[0]
    assert "Traceback" not in out.stderr


def test_cli_missing_file_and_bad_option(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "lesson", "trace", str(tmp_path / "nope.json")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2 and len(out.stderr.splitlines()) == 1
    assert "nope.json" in out.stderr
    path = tmp_path / "good.json"
    path.write_text(json.dumps(GOOD))
    out = subprocess.run(
        [sys.executable, "-m", "lesson", "trace", str(path), "--max-bounces", "-1"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2 and len(out.stderr.splitlines()) == 1
    assert "max_bounces" in out.stderr


# === Complex, huge ints, shapes, t_min, aliasing (issue 8) === #


def _public_calls(x):
    """Each public entry point with the argument named by the key replaced by x."""
    tri = ((0, 0, 0), (1, 0, 0), (0, 1, 0))
    return {
        "p0": lambda: lesson.intersect_plane(x, (0, 0, 1), (0, 0, 1)),
        "v0": lambda: lesson.intersect_sphere((0, 0, -5), x, 1),
        "n": lambda: lesson.reflect((1, 2, 3), x),
        "v": lambda: lesson.refract(x, (0, 1, 0), 1, 1.5),
        "q2": lambda: lesson.intersect_triangle((0.2, 0.2, 1), (0, 0, -1), tri[0], x, tri[2]),
        "center": lambda: lesson.Sphere(x, 1),
        "point": lambda: lesson.Plane(x, (0, 0, 1)),
        "normal": lambda: lesson.Plane((0, 0, 0), x),
        "q3": lambda: lesson.Triangle(tri[0], tri[1], x),
        "origins": lambda: lesson.Scene([lesson.Sphere((0, 0, 0), 1)]).trace_many([x], [(0, 0, 1)]),
    }


@pytest.mark.parametrize("name", list(_public_calls(None)))
@pytest.mark.parametrize("x", [(1j, 0, 1), np.array([1, 0, 1], dtype=complex), (1 + 0j, 2, 3)])
def test_complex_refused(name, x):
    with raises_naming(name, "complex"):
        _public_calls(x)[name]()


@pytest.mark.parametrize("name", list(_public_calls(None)))
def test_huge_ints_refused(name):
    with raises_naming(name):
        _public_calls((10**400, 0, 1))[name]()


@pytest.mark.parametrize("name", ["r", "glass"])
@pytest.mark.parametrize("x", [True, "1.5", 1.5j, [1.0, 2.0], 10**400, NAN, -1.0])
def test_bad_sphere_numbers(name, x):
    kwargs = {"r": 1.0, name: x}
    with raises_naming(name):
        lesson.Sphere((0, 0, 0), **kwargs)


@pytest.mark.parametrize("x", [True, "1.5", 1.5j, [1.0, 2.0], NAN])
def test_bad_radius_and_indices(x):
    with raises_naming("r"):
        lesson.intersect_sphere((0, 0, -5), (0, 0, 1), x)
    with raises_naming("n1"):
        lesson.refract((0.6, -0.8, 0), (0, 1, 0), x, 1.5)
    with raises_naming("eta"):
        lesson.refraction.snell(np.array([0.6, -0.8, 0]), np.array([0, 1.0, 0]), x)


@pytest.mark.parametrize("t_min", ["1e-9", None, NAN, INF, -1e-9, 1j, True, [1e-9, 2e-9]])
def test_bad_t_min(t_min):
    with raises_naming("t_min"):
        lesson.Scene([lesson.Sphere((0, 0, 0), 1)], t_min=t_min)


def test_good_t_min():
    assert lesson.Scene([lesson.Sphere((0, 0, 0), 1)], t_min=0).t_min == 0.0
    assert lesson.Scene([lesson.Sphere((0, 0, 0), 1)], t_min=np.float32(1e-6)).t_min > 0


def test_shapes_that_do_not_broadcast():
    p0, v0 = np.zeros((4, 3)), np.tile([0, 0, 1.0], (5, 1))
    scene = lesson.Scene([lesson.Sphere((0, 0, 5), 1)])
    with raises_naming("origins", "directions", "(4, 3)", "(5, 3)"):
        scene.trace_many(p0, v0)
    with raises_naming("p0", "v0", "(4, 3)", "(5, 3)"):
        lesson.sphere.sphere_roots(p0, v0, np.zeros(3), 1.0)
    with raises_naming("p0", "v0", "(4, 3)", "(5, 3)"):
        lesson.triangle.triangle_hits(p0, v0, np.zeros(3), np.eye(3)[0], np.eye(3)[1])
    with raises_naming("p0", "v0", "(4, 3)", "(5, 3)"):
        lesson.plane.plane_t(p0, v0, np.zeros(3), np.eye(3)[2])
    with raises_naming("v", "n", "(4, 3)", "(5, 3)"):
        lesson.reflect(p0 + 1, v0)
    with raises_naming("eta"):
        lesson.refraction.snell(v0, v0, np.ones(4))


def _arrays(obj):
    return [
        getattr(obj, f)
        for f in getattr(type(obj), "__dataclass_fields__", ())
        if isinstance(getattr(obj, f), np.ndarray)
    ]


def test_no_aliasing():
    p, n = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 2.0])
    plane = lesson.Plane(p, n)
    assert not np.shares_memory(plane.point, p) and not np.shares_memory(plane.normal, n)
    p0, v0 = np.array([0.0, 0.0, 3.0]), np.array([0.0, 0.0, -1.0])
    hit = plane.intersect(p0, v0)
    for a in _arrays(hit):
        for b in (p, n, p0, v0, plane.point, plane.normal):
            assert not np.shares_memory(a, b)
    hit.normal[:] = 7
    assert plane.normal.tolist() == [0, 0, 1]
    c = np.array([0.0, 0.0, 0.0])
    sphere = lesson.Sphere(c, 1)
    assert not np.shares_memory(sphere.center, c)
    q = [np.array(x, dtype=float) for x in ((0, 0, 0), (1, 0, 0), (0, 1, 0))]
    tri = lesson.Triangle(*q)
    assert not any(
        np.shares_memory(getattr(tri, name), x) for name, x in zip(("q1", "q2", "q3"), q)
    )
    for h in (
        lesson.intersect_plane(p0, v0, n),
        lesson.intersect_sphere(p0, v0, 1.0, c),
        lesson.intersect_triangle(np.array([0.2, 0.2, 1]), v0, *q),
        sphere.intersect(p0, v0),
        tri.intersect(np.array([0.2, 0.2, 1]), v0),
    ):
        for a in _arrays(h):
            for b in (p0, v0, n, c, sphere.center, tri.normal, *q):
                assert not np.shares_memory(a, b)
    scene = lesson.Scene([plane, sphere])
    path = scene.trace(p0, v0)
    for a in _arrays(path):
        for b in (p0, v0, plane.point, plane.normal, sphere.center):
            assert not np.shares_memory(a, b)
    p0[:] = 9
    assert path.p0.tolist() == [0, 0, 3]
    origins, dirs = np.tile([0.0, 0, 3], (3, 1)), np.tile([0.0, 0, -1], (3, 1))
    paths = scene.trace_many(origins, dirs)
    for a in _arrays(paths):
        assert not np.shares_memory(a, origins) and not np.shares_memory(a, dirs)
    v = np.array([1.0, -1.0, 0.0])
    assert not np.shares_memory(lesson.reflect(v, (0, 1, 0)), v)
