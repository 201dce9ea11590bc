"""Exercise 4, solved twice: exactly in rational arithmetic, and by the library.

The exact solver below is independent of `lesson`: it solves exercise 3's
3 x 3 system p + t1 v = q1 + t2 (q2 - q1) + t3 (q3 - q1) with sympy Rationals
and reflects with v - 2 (v.n)/(n.n) n, never normalising, so every point and
direction stays a rational number. The float tracer must agree with it to
1e-12, and both must reproduce the table published with the exercise.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

import lesson  # noqa: E402
from lesson.numbers import fmt  # noqa: E402
from lesson.tracer import exercises  # noqa: E402

# Each test runs on both backends (tests/conftest.py).
pytestmark = pytest.mark.usefixtures("each_backend")

ROOT = Path(__file__).resolve().parents[1]
TRIANGLES, P0, V0 = exercises.TRIANGLES, exercises.P0, exercises.V0
# The answer printed under exercise 4 on the course sheet, as the sheet prints it.
PUBLISHED_POINTS = [fmt(p) for p in exercises.PUBLISHED_POINTS]
PUBLISHED_DIRECTIONS = [fmt(v) for v in exercises.PUBLISHED_DIRECTIONS]


# === An exact tracer for mirror triangles, in sympy Rationals === #


def _q(x):
    """An exact rational: floats are converted digit for digit, not rounded."""
    return sp.Rational(x) if not isinstance(x, float) else sp.Rational(*x.as_integer_ratio())


def _vec(v):
    return sp.Matrix([_q(x) for x in v])


def exact_trace(triangles, p0, v0, max_bounces=100):
    """[(k, p1, v1, margin)]: triangle index, exact hit point, exact unnormalised
    reflected direction, and how far (in t2, t3, 1 - t2 - t3) the hit is inside
    its triangle; `nearest_miss` for every bounce is kept in `.misses`."""
    tris = [tuple(_vec(q) for q in tri) for tri in triangles]
    p, v = _vec(p0), _vec(v0)
    events = []
    for _ in range(max_bounces):
        best = None
        for k, (q1, q2, q3) in enumerate(tris):
            e1, e2 = q2 - q1, q3 - q1
            m = sp.Matrix.hstack(v, -e1, -e2)
            if m.det() == 0:
                continue  # ray parallel to the triangle's plane
            t1, t2, t3 = m.LUsolve(q1 - p)
            # t1 > 0 exactly: the triangle just left gives t1 == 0 and drops out.
            if t1 > 0 and t2 >= 0 and t3 >= 0 and t2 + t3 <= 1:
                if best is None or t1 < best[0]:
                    best = (t1, k, min(t2, t3, 1 - t2 - t3))
        if best is None:
            break
        t1, k, margin = best
        q1, q2, q3 = tris[k]
        n = (q2 - q1).cross(q3 - q1)
        p = p + t1 * v
        v = v - 2 * v.dot(n) / n.dot(n) * n
        events.append((k, p, v, margin))
    return events


def as_floats(events):
    """Exact events as float arrays: points, and directions scaled to unit length."""
    points = np.array([[float(x) for x in p] for _, p, _, _ in events])
    dirs = np.array([[float(sp.N(x / sp.sqrt(v.dot(v)), 30)) for x in v] for _, _, v, _ in events])
    return points, dirs


def rounded(vec, digits=4):
    """An exact vector to `digits` decimals, in the sheet's format."""

    def one(x):
        s = f"{float(sp.N(x, 30)):.{digits}f}"
        return s.lstrip("-") if float(s) == 0 else s

    return "(" + ", ".join(one(x) for x in vec) + ")"


@pytest.fixture(scope="module")
def exact():
    return exact_trace(TRIANGLES, P0, V0)


def exercise4_scene(**kw):
    return lesson.Scene([lesson.Triangle(*tri) for tri in TRIANGLES], **kw)


# === The exact solution is the published one === #


def test_exact_solution_is_the_published_table(exact):
    assert [k for k, *_ in exact] == [0, 1, 0, 1]
    assert [rounded(p) for _, p, _, _ in exact] == PUBLISHED_POINTS
    unit = [v / sp.sqrt(v.dot(v)) for _, _, v, _ in exact]
    assert [rounded(u) for u in unit] == PUBLISHED_DIRECTIONS
    # No hit grazes an edge, so floats cannot disagree with it about hit or miss.
    assert min(m for *_, m in exact) > sp.Rational(1, 100)


def test_exact_points_are_rational_and_on_their_triangles(exact):
    for k, p, v, _ in exact:
        q1, q2, q3 = (_vec(q) for q in TRIANGLES[k])
        n = (q2 - q1).cross(q3 - q1)
        assert all(x.is_Rational for x in list(p) + list(v))
        assert (p - q1).dot(n) == 0


# === The library agrees with it to 1e-12 === #


@pytest.mark.parametrize("method", ["watertight", "moller-trumbore", "solve"])
@pytest.mark.parametrize("spawn", ["exclude", "offset", "t_min"])
def test_trace_matches_exact_solution(exact, method, spawn):
    path = exercise4_scene(methods={"triangle": method}, spawn=spawn).trace(P0, V0)
    points, dirs = as_floats(exact)
    assert path.hits.tolist() == [0, 1, 0, 1]
    assert path.events == ("reflect",) * 4
    assert path.points.shape == (4, 3) and path.directions.shape == (4, 3)
    assert np.all(np.isfinite(path.points)) and np.all(np.isfinite(path.directions))
    np.testing.assert_allclose(path.points, points, rtol=0, atol=1e-12)
    np.testing.assert_allclose(path.directions, dirs, rtol=0, atol=1e-12)


def test_trace_reproduces_published_table_to_4_decimals():
    path = exercise4_scene().trace(P0, V0)
    assert len(path) == 4
    assert path.hits.tolist() == [0, 1, 0, 1]
    assert [fmt(p) for p in path.points] == PUBLISHED_POINTS
    assert [fmt(v) for v in path.directions] == PUBLISHED_DIRECTIONS


def test_trace_many_matches_exact_solution(exact):
    # The same ray three times, once with a scaled direction (t is along the unit vector).
    paths = exercise4_scene().trace_many([P0, P0, P0], [V0, (3, 3, 15), (0.5, 0.5, 2.5)])
    points, dirs = as_floats(exact)
    assert paths.count.tolist() == [4, 4, 4]
    assert np.all(paths.hits[:, :4] == [0, 1, 0, 1])
    assert np.all(np.isfinite(paths.points[:, :4]))
    for i in range(3):
        np.testing.assert_allclose(paths.points[i, :4], points, rtol=0, atol=1e-12)
        np.testing.assert_allclose(paths.directions[i, :4], dirs, rtol=0, atol=1e-12)


# === Other numbers: exercise 4 moved, turned and scaled, and perturbed === #


def _rotation():
    """A rational rotation by the Cayley transform (I - A)^-1 (I + A), A skew."""
    a = sp.Matrix(
        [
            [0, -sp.Rational(1, 3), sp.Rational(1, 2)],
            [sp.Rational(1, 3), 0, -sp.Rational(1, 5)],
            [-sp.Rational(1, 2), sp.Rational(1, 5), 0],
        ]
    )
    r = (sp.eye(3) - a).inv() * (sp.eye(3) + a)
    assert r.T * r == sp.eye(3) and r.det() == 1
    return r


def _transformed(scale, shift):
    """Exercise 4 under x -> scale R x + shift, rounded to floats."""
    r, s, d = _rotation(), sp.Rational(scale), _vec(shift)

    def move(x):
        return [float(c) for c in s * r * _vec(x) + d]

    tris = [tuple(move(q) for q in tri) for tri in TRIANGLES]
    v0 = [float(c) for c in r * _vec(V0)]
    return tris, move(P0), v0


@pytest.mark.parametrize(
    "scale, shift",
    [
        (sp.Rational(7, 3), (1000, -250.5, 37)),
        (sp.Rational(1, 40), (-3.25, 0.125, 9)),
        (sp.Rational(900), (2e6, 1e6, -5e5)),
    ],
)
def test_moved_exercise4_matches_exact_solution(scale, shift):
    tris, p0, v0 = _transformed(scale, shift)
    # The exact solution of the float scene (floats taken as exact rationals).
    exact = exact_trace(tris, p0, v0)
    assert [k for k, *_ in exact] == [0, 1, 0, 1]
    points, dirs = as_floats(exact)
    path = lesson.Scene([lesson.Triangle(*t) for t in tris]).trace(p0, v0)
    assert path.hits.tolist() == [0, 1, 0, 1]
    assert np.all(np.isfinite(path.points)) and np.all(np.isfinite(path.directions))
    size = float(np.max(np.abs(points)))
    np.testing.assert_allclose(path.points, points, rtol=0, atol=1e-12 * size)
    np.testing.assert_allclose(path.directions, dirs, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "seed, size",
    [(0, 1 / 16), (1, 1 / 16), (2, 1 / 16), (3, 1 / 16), (0, 1 / 4), (1, 1 / 4), (4, 1 / 4)],
)
def test_perturbed_exercise4_matches_exact_solution(seed, size):
    # Vertices and ray moved by up to `size` in multiples of 1/128 (exact in
    # binary); the larger moves change the number of bounces.
    rng = np.random.default_rng(seed)
    k = int(size * 128)
    jitter = rng.integers(-k, k + 1, size=(7, 3)) / 128
    tris = [
        tuple((np.array(q) + jitter[3 * i + j]).tolist() for j, q in enumerate(tri))
        for i, tri in enumerate(TRIANGLES)
    ]
    p0 = (np.array(P0) + jitter[6]).tolist()
    exact = exact_trace(tris, p0, V0)
    path = lesson.Scene([lesson.Triangle(*t) for t in tris]).trace(p0, V0)
    assert len(exact) >= 1
    assert path.hits.tolist() == [k for k, *_ in exact]
    # Borderline hits (near an edge) would make the comparison meaningless.
    assert min(m for *_, m in exact) > 1e-6
    points, dirs = as_floats(exact)
    assert np.all(np.isfinite(path.points)) and np.all(np.isfinite(path.directions))
    np.testing.assert_allclose(path.points, points, rtol=0, atol=1e-12)
    np.testing.assert_allclose(path.directions, dirs, rtol=0, atol=1e-12)


# === The command line === #


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "lesson", "trace", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_cli_prints_published_table():
    out = _cli("examples/exercise4.json")
    assert out.returncode == 0, out.stderr
    rows = [line for line in out.stdout.splitlines() if re.match(r"\s*\d+\s+\d+\s+reflect", line)]
    assert len(rows) == 4
    vectors = [re.findall(r"\([^)]*\)", row) for row in rows]
    assert [v[0] for v in vectors] == PUBLISHED_POINTS
    assert [v[1] for v in vectors] == PUBLISHED_DIRECTIONS
    assert [int(row.split()[1]) for row in rows] == [1, 2, 1, 2]  # counted from 1


def test_cli_json_matches_exact_solution(exact):
    out = _cli("examples/exercise4.json", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["bounces"] == 4
    assert data["p0"] == [1.0, 0.0, -2.0]
    np.testing.assert_allclose(data["v0"], np.array(V0) / np.sqrt(27), rtol=0, atol=1e-15)
    events = data["events"]
    assert [e["index"] for e in events] == [0, 1, 0, 1]
    assert [e["event"] for e in events] == ["reflect"] * 4
    points, dirs = as_floats(exact)
    got_p = np.array([e["point"] for e in events], dtype=float)
    got_v = np.array([e["direction"] for e in events], dtype=float)
    assert np.all(np.isfinite(got_p)) and np.all(np.isfinite(got_v))
    np.testing.assert_allclose(got_p, points, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got_v, dirs, rtol=0, atol=1e-12)


def test_cli_json_of_another_scene_matches_exact_solution(tmp_path):
    tris, p0, v0 = _transformed(sp.Rational(5, 2), (-40, 12.5, 3))
    scene = {
        "objects": [{"type": "triangle", "q1": t[0], "q2": t[1], "q3": t[2]} for t in tris],
        "ray": {"p0": p0, "v0": v0},
    }
    (tmp_path / "moved.json").write_text(json.dumps(scene))
    out = _cli(str(tmp_path / "moved.json"), "--json")
    assert out.returncode == 0, out.stderr
    events = json.loads(out.stdout)["events"]
    exact = exact_trace(tris, p0, v0)
    assert [e["index"] for e in events] == [k for k, *_ in exact] == [0, 1, 0, 1]
    points, dirs = as_floats(exact)
    got_p = np.array([e["point"] for e in events], dtype=float)
    assert np.all(np.isfinite(got_p))
    np.testing.assert_allclose(got_p, points, rtol=0, atol=1e-12 * np.max(np.abs(points)))
    np.testing.assert_allclose([e["direction"] for e in events], dirs, rtol=0, atol=1e-12)


def test_the_shipped_scene_file_is_the_exercise():
    data = json.loads((ROOT / "lesson" / "examples" / "exercise4.json").read_text())
    assert [tuple(tuple(o[q]) for q in ("q1", "q2", "q3")) for o in data["objects"]] == list(
        TRIANGLES
    )
    assert (tuple(data["ray"]["p0"]), tuple(data["ray"]["v0"])) == (P0, V0)
