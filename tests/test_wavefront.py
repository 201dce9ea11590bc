"""The wavefront of `lesson.tracer.engine.wavefront` against the one-ray tracer it stands for.

Among robust mirror spheres the many-rays tracer follows each block of rays
bounce by bounce in vector loops, and traces one ray at a time only the rays
those loops flag (and blocks of fewer than 8 rays). Every event must be the
one-ray tracer's, to the bit: on rays that graze the spheres, start inside or
on them, are trapped between them, and at scales across the float range.
"""

import numpy as np
import pytest

from lesson import Scene, Sphere
from lesson.tracer.engine import kernels, tracer, wavefront
from lesson.tracer.engine import triangle as scalar

needs_numba = pytest.mark.skipif(not scalar.COMPILED, reason="numba is not installed")
FIELDS = ("flat_hits", "flat_events", "flat_faces", "flat_points", "flat_directions")


def test_the_wavefront_shares_the_tracers_numbering():
    assert (wavefront.SPHERE, wavefront.EXCLUDE, wavefront.WIDTH) == (
        tracer.SPHERE,
        tracer.EXCLUDE,
        tracer.WIDTH,
    )
    assert wavefront.REFLECT == tracer.REFLECT


def _spheres(rng, k):
    """k random spheres in a box of side 6 (some may overlap), the last nested in the first."""
    centres = rng.uniform(-3, 3, (k, 3))
    radii = rng.uniform(0.3, 1.5, k)
    centres[-1] = centres[0] + 0.1 * radii[0]  # one nested in another
    radii[-1] = 0.3 * radii[0]
    return centres, radii


def _rays(rng, n, centres, radii, scale):
    """n rays: a third aimed within a few ulps of a sphere's silhouette (grazing), a
    third from about a sphere's centre (most inside it), the rest from afar through
    the scene; the origins
    then times `scale` (the spheres' too), the directions of assorted lengths."""
    k = len(radii)
    which = rng.integers(0, k, n)
    c, r = centres[which], radii[which][:, None]
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    w = np.cross(u, rng.normal(size=(n, 3)))
    w /= np.linalg.norm(w, axis=1)[:, None]
    aim = c + r * w * (1 + rng.integers(-3, 4, (n, 1)) * 2.0**-52)
    o = aim - rng.uniform(2, 8, (n, 1)) * u
    d = u.copy()
    inside = np.arange(n) % 3 == 1
    o[inside] = c[inside] + 0.6 * r[inside] * rng.normal(size=(inside.sum(), 3)) / 2
    afar = np.arange(n) % 3 == 2
    o[afar] = rng.normal(size=(afar.sum(), 3)) * 6
    d[afar] = rng.uniform(-2, 2, (afar.sum(), 3)) - o[afar]
    d /= np.linalg.norm(d, axis=1)[:, None]
    d *= rng.choice([1.0, 1e-100, 1e100], (n, 1))  # (the tracer makes them unit)
    return o * scale, d


def _same(a, b):
    assert np.array_equal(a.count, b.count)
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if x.dtype.kind == "f":
            assert np.all(np.isfinite(x)), name
        assert np.array_equal(x.view(np.uint8), y.view(np.uint8)), name


def _redone(scene, o, d):
    """How many rays of o, d (one block) the wavefront flags for the scalar code."""
    _, geom, info, spawn, t_min, extent, delta_f, _, _ = scene._engine_args(np.float64)
    o, d = scene._rays(o, d)
    n = len(o)
    width = 20
    out = [np.empty((n * width, 3)), np.empty((n * width, 3)), np.empty(n * width, dtype=int),
           np.empty(n * width, dtype=np.int8), np.empty(n, dtype=int), np.empty(n * width, dtype=int)]  # fmt: skip
    assert wavefront.mirrors(scene._engine_glass().reshape(-1), 0, 0, n, info)
    redo = wavefront.mirror_spheres(0, n, o, d, geom, info, spawn, t_min, extent, delta_f, width,
                                    False, *out)  # fmt: skip
    return int(redo.sum())


@needs_numba
@pytest.mark.parametrize("spawn", ["exclude", "t_min"])
@pytest.mark.parametrize("scale", [1e-290, 1e-150, 1.0, 3e7, 1e150, 1e290])
def test_the_wavefront_gives_the_one_ray_tracers_bits(spawn, scale, monkeypatch):
    """4096 rays among random mirror spheres: traced at once (blocks of 64 through the
    wavefront), in slices of 100 (blocks of one ray, one at a time) and at once
    with the vector loops off: every event's bits the same. Far within 2**-500 the
    wavefront hands the rays to the scalar code, which gives them the same bits too."""
    rng = np.random.default_rng(int(np.log10(scale)) % 101 + (spawn == "t_min"))
    centres, radii = _spheres(rng, 5)
    spheres = [Sphere(c * scale, r * scale) for c, r in zip(centres, radii)]
    scene = Scene(spheres, backend="numba", spawn=spawn, t_min=1e-9 * scale)  # (t_min: to scale)
    n = 4096
    o, d = _rays(rng, n, centres, radii, scale)
    whole = scene.trace_many(o, d, 20)
    assert tracer._block(n) >= tracer.LANES_MIN
    parts = [scene.trace_many(o[i : i + 100], d[i : i + 100], 20) for i in range(0, n, 100)]
    assert all(tracer._block(len(p.count)) < tracer.LANES_MIN for p in parts)
    monkeypatch.setattr(tracer, "LANES_MAX", 0)
    scalar_only = scene.trace_many(o, d, 20)
    _same(whole, scalar_only)
    for name in FIELDS:
        a, b = getattr(whole, name), np.concatenate([getattr(p, name) for p in parts])
        assert np.array_equal(a.view(np.uint8), b.view(np.uint8)), name
    # Every sphere met, some rays more than once (a wavefront of several bounces).
    assert len(np.unique(whole.flat_hits)) == len(radii)
    assert whole.count.max() >= 3
    redone = _redone(scene, o[:256], d[:256])
    if scale >= 1e-150:
        assert redone == 0  # the vector loops did them all (their frames scale 1e290 down)
    else:
        assert redone > 0  # scaling 1e-290 up leaves their table: handed to the scalar code


@needs_numba
def test_exercise_6_through_the_wavefront_is_its_published_path():
    """Exercise 6's ray, 2048 copies of it and rays within an ulp of it, every
    one bounces as the published answer says: 9 times, 3 off each sphere (through
    the wavefront), with the one-ray tracer's points."""
    from lesson.tracer.exercises import spheres_scene

    scene, p0, v0, max_bounces = spheres_scene()
    scene = scene.using("numba")
    path = scene.trace(p0, v0, max_bounces)
    assert len(path) == 9
    n = 2048
    o = np.tile(np.asarray(p0, float), (n, 1))
    d = np.tile(np.asarray(v0, float), (n, 1))
    o[1::2] = np.nextafter(o[1::2], np.inf)
    many = scene.trace_many(o, d, max_bounces)
    assert tracer._block(n) >= tracer.LANES_MIN
    assert np.all(many.count[::2] == 9)
    assert np.all(np.bincount(many.flat_hits[:9], minlength=3) == 3)
    assert np.array_equal(many.path(0).points, path.points)
    for i in (1, 3, n - 1):
        one = scene.trace(o[i], d[i], max_bounces)
        assert np.array_equal(many.path(i).points, one.points)
        assert np.array_equal(many.path(i).hits, one.hits)


@needs_numba
@pytest.mark.parametrize("keep", ["all", "last"])
def test_trapped_rays_fill_their_rows_as_one_at_a_time(keep, monkeypatch):
    """Rays inside a mirror sphere never leave it: each bounces max_bounces times
    (its events outgrow the first pass's rows), the last event as the scalar code's."""
    rng = np.random.default_rng(3)
    scene = Scene([Sphere([0.5, 0, 0], 2.0), Sphere([5, 0, 0], 1.0)], backend="numba")
    n = 2048
    o = rng.uniform(-0.5, 0.5, (n, 3))
    d = rng.normal(size=(n, 3))
    d[: n // 2, 1:] = 0.0  # along a diameter: straight back and forth
    whole = scene.trace_many(o, d, 40, keep=keep)
    assert np.all(whole.count == 40)
    monkeypatch.setattr(tracer, "LANES_MAX", 0)
    _same(whole, scene.trace_many(o, d, 40, keep=keep))


@needs_numba
def test_glass_or_other_objects_leave_the_rays_to_the_one_ray_tracer(monkeypatch):
    """The wavefront takes mirror spheres only: a glass index for some rays (their
    wavelength), another method or another kind of object, and the rays are traced
    one at a time, with the same answers as before."""
    from lesson import Material

    crown = Material("crown", "cauchy", (1.5046, 0.00420), (), (400, 700))
    glass = [Sphere([0, 0, 0], 1.0), Sphere([3, 0, 0], 1.0, glass=crown)]
    scene = Scene(glass, backend="numba")
    _, _, info, *_ = scene._engine_args(np.float64)
    rows = scene._glass_rows(np.full(16, 550.0)).reshape(-1)
    assert not wavefront.mirrors(rows, len(glass) + 1, 0, 16, info)
    mirror_rows = Scene(glass[:1], backend="numba")._engine_glass().reshape(-1)
    assert wavefront.mirrors(mirror_rows, 0, 0, 16, np.array([0, kernels.S_ROBUST, 0]))
    rng = np.random.default_rng(5)
    o = rng.normal(size=(2048, 3)) * 4
    d = rng.uniform(-1, 1, (2048, 3)) - o / 4
    for objects in (glass, [Sphere([0, 0, 0], 1.0, method="stable"), Sphere([3, 0, 0], 1.0)]):
        scene = Scene(objects, backend="numba")
        a = scene.trace_many(o, d, 20, wavelength=550.0)
        monkeypatch.setattr(tracer, "LANES_MAX", 0)
        _same(a, scene.trace_many(o, d, 20, wavelength=550.0))
        monkeypatch.undo()
