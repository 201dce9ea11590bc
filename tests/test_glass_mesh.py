"""Glass meshes: the prism against Snell's law applied by hand, its minimum deviation
against the closed form, a faceted sphere against the glass sphere, no leaks at edges
and vertices, the closed-solid checks, overlapping glass, and reflectivity."""

import numpy as np
import pytest

import lesson
from lesson import InputError, Material, Mesh, Scene, Sphere
from lesson.refraction import refract
from lesson.tracer import check_glass_overlap, faceted_sphere, prism

TETRA_V = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
TETRA_F = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]  # outward
OCTA_V = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
OCTA_F = [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]]


def _angle(a, b):
    """The angle between two directions, well conditioned at every size."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _incident(apex_deg, i_deg):
    """A ray in the prism's principal section meeting the left face at incidence i
    (measured on the base side of the normal, so that i = apex/2 runs parallel to
    the base) 0.4 of the way up the face, off the diagonal that splits it into two
    triangles (a seam is tested below): (p0, v0, the left and right outward normals)."""
    half, i = np.radians(apex_deg) / 2, np.radians(i_deg)
    n_left = np.array([-np.cos(half), np.sin(half), 0])
    n_right = np.array([np.cos(half), np.sin(half), 0])
    up_face = np.array([np.sin(half), np.cos(half), 0])  # along the left face, base to apex
    v0 = np.cos(i) * -n_left + np.sin(i) * up_face
    at = np.array([-0.6 * np.sin(half), 0.4 * np.cos(half), 0])  # size 1
    return at - 3 * v0, v0, n_left, n_right


# === The prism: Snell's law twice, by hand === #


@pytest.mark.parametrize("apex", (60, 45))
@pytest.mark.parametrize("n", (1.33, 1.5, 1.7))
def test_prism_deviates_as_snell_twice(each_backend, apex, n):
    mesh = prism(apex, glass=n)
    scene = Scene([mesh])
    for i_deg in (50, 60, 70, 80):
        p0, v0, n_left, n_right = _incident(apex, i_deg)
        path = scene.trace(p0, v0)
        assert path.events == ("refract", "refract")
        # By hand with lesson.refraction.refract: into the glass, out of it.
        v1 = refract(v0, n_left, 1.0, n)
        v2 = refract(v1, n_right, n, 1.0)
        assert v1 is not None and v2 is not None
        d = path.directions
        assert np.all(np.isfinite(d))
        np.testing.assert_allclose(d[0], v1, rtol=0, atol=1e-14)
        np.testing.assert_allclose(d[1], v2, rtol=0, atol=1e-14)
        # And as angles: r1 = asin(sin i / n), r2 = A - r1, e = asin(n sin r2),
        # deviation D = i + e - A.
        A, i = np.radians(apex), np.radians(i_deg)
        r1 = np.arcsin(np.sin(i) / n)
        e = np.arcsin(n * np.sin(A - r1))
        np.testing.assert_allclose(_angle(v0, d[1]), i + e - A, rtol=0, atol=1e-12)
        # In the section, bent towards the base: the exit direction turned clockwise.
        assert d[1][2] == 0 and np.cross(v0, d[1])[2] < 0


def _min_deviation(scene, apex, step=0.05):
    """The least traced deviation (degrees) over incidence angles apex/2 ... 89 degrees."""
    angles = np.arange(apex / 2, 89, step)
    rays = [_incident(apex, i)[:2] for i in angles]
    p0, v0 = (np.array(x) for x in zip(*rays))
    paths = scene.trace_many(p0, v0, 4)
    two = paths.count == 2  # in and out (the others met the base or reflected totally)
    out = paths.directions[np.flatnonzero(two), 1]
    assert np.all(np.isfinite(out)) and two.sum() > 100
    return np.degrees(np.min(_angle(v0[two], out)))


@pytest.mark.parametrize("n", (1.5, 1.7))
def test_prism_minimum_deviation_matches_the_closed_form(each_backend, n):
    scene = Scene([prism(60, glass=n)])
    closed = np.degrees(2 * np.arcsin(n * np.sin(np.radians(30)))) - 60
    assert abs(_min_deviation(scene, 60) - closed) < 0.01


def test_bk7_prism_minimum_deviation_at_three_wavelengths(each_backend):
    bk7 = Material.named("N-BK7")
    for nm in (486.13, 587.56, 656.27):
        n = float(bk7.index(nm))
        closed = np.degrees(2 * np.arcsin(n * np.sin(np.radians(30)))) - 60
        assert abs(_min_deviation(Scene([prism(60, glass=n)]), 60) - closed) < 0.01


def test_a_named_glass_refracts_at_its_default_index():
    mesh = prism(60, glass="N-BK7")
    assert isinstance(mesh.glass, Material)
    p0, v0, n_left, _ = _incident(60, 50)
    n = float(mesh.glass.index(lesson.material.DEFAULT_WAVELENGTH))
    d = Scene([mesh], backend="numpy").trace(p0, v0).directions[0]
    np.testing.assert_allclose(d, refract(v0, n_left, 1.0, n), rtol=0, atol=1e-14)


# === The faceted sphere converges to the sphere === #


def test_faceted_sphere_converges_to_the_glass_sphere(each_backend):
    c, r, n = np.array([0.1, -0.2, 0.3]), 1.3, 1.5
    # Rays parallel to the axis within 0.3 r of it, at random offsets (off every symmetry).
    off = np.random.default_rng(1).uniform(-0.3, 0.3, size=(20, 2)) * r
    p0, v0 = c + np.column_stack([off, np.full(20, -5.0)]), np.tile([0.0, 0, 1], (20, 1))
    sphere = Scene([Sphere(c, r, glass=n)]).trace_many(p0, v0)
    assert np.all(sphere.count == 2)
    exit_sphere = sphere.directions[:, 1]
    mean = []
    for s in range(5):
        mesh = faceted_sphere(c, r, s, glass=n)
        np.testing.assert_allclose(np.linalg.norm(mesh.vertices - c, axis=1), r, rtol=1e-15)
        paths = Scene([mesh]).trace_many(p0, v0)
        assert np.all(paths.count == 2) and paths.flat_events.tolist() == [1] * 40
        err = _angle(paths.directions[:, 1], exit_sphere)
        # Every facet's normal is within rho of the sphere's normal across it; each of the
        # two near-normal refractions turns the ray by under rho/2 per rho of tilt.
        kept = mesh.faces[mesh.face_index]
        radial = [(mesh.vertices[kept[:, k]] - c) / r for k in range(3)]
        rho = max(np.max(_angle(mesh.normals, u)) for u in radial)
        assert np.all(np.isfinite(err)) and np.all(err <= rho), (s, err.max(), rho)
        mean.append(err.mean())
    # The error halves with each subdivision (the facets' size), once they are small.
    assert all(b < a for a, b in zip(mean[1:], mean[2:])) and mean[4] < mean[2] / 3


# === No leaks at edges and vertices === #


def _aims(mesh):
    """Points on every edge (at random fractions) and every vertex, with the outward
    normals of the faces through each (as rows of a list)."""
    f = mesh.faces[mesh.face_index]
    edges = mesh.edges()
    s = np.random.default_rng(0).uniform(0.02, 0.98, size=(len(edges), 1))
    v = mesh.vertices
    aims = np.concatenate([v[edges[:, 0]] + s * (v[edges[:, 1]] - v[edges[:, 0]]), v])
    around = [mesh.normals[np.flatnonzero(np.isin(f, e).sum(axis=1) == 2)] for e in edges] + [
        mesh.normals[np.flatnonzero(np.any(f == k, axis=1))] for k in range(len(v))
    ]
    return aims, around


def _unambiguous(v0, normals, n, inside):
    """Whether the ray v0 meeting a convex edge or vertex (where the faces of outward
    `normals` meet) has one answer whichever of those faces takes it: it arrives through
    all of them (v0 . n < 0 for all from outside, > 0 from inside), and refracted in, or
    totally reflected inside, it heads into all of them. Not so, the ray grazes the
    edge: refracted (or reflected) at one face it is already outside the next one at the
    very point, and the tracer, which takes one face per event, cannot say what then."""
    arrive = v0 @ normals.T
    if np.any(arrive >= -1e-9) if not inside else np.any(arrive <= 1e-9):
        return False
    for m in normals:
        v1 = refract(v0, m, n, 1.0) if inside else refract(v0, m, 1.0, n)
        if v1 is not None and inside:
            continue  # out through m: outside the solid, whatever the others
        if v1 is None:  # total internal reflection
            v1 = v0 - 2 * (v0 @ m) * m
        if np.any(v1 @ normals.T >= -1e-9):
            return False
    return True


def _crossings_alternate(path, v0, mesh, inside, finished=True):
    """Every refraction alternates in and out, TIR only inside, and a finished ray (not
    stopped by max_bounces) ends outside."""
    k = np.searchsorted(mesh.face_index, path.faces)
    d_in = np.vstack([v0, path.directions[:-1]])
    entering = np.sum(d_in * mesh.normals[k], axis=1) < 0
    for event, enters in zip(path.events, entering):
        if event == "refract":
            if enters == inside:
                return False
            inside = not inside
        elif event == "tir" and (not inside or enters):
            return False
    return not (inside and finished)


def _rotation(seed):
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q


GLASS_SHAPES = {
    "prism": lambda: prism(60),
    "octahedron": lambda: Mesh(OCTA_V, OCTA_F),
    "icosphere": lambda: faceted_sphere([0, 0, 0], 1, 1),  # 80 faces: the BVH
}


def _leaks(shape, spawn):
    """Rays aimed at every edge and vertex of the glass `shape`, from outside (nearly
    towards the centre) and from inside, whose answer is unambiguous: (the leaks, a
    ray's events for each, the rays kept {inside: count}, the rays tried per side)."""
    n = 1.5
    base = GLASS_SHAPES[shape]()
    mesh = Mesh(base.vertices @ _rotation(3).T + [0.3, -0.2, 0.1], base.faces, glass=n)
    aims, around = _aims(mesh)
    centre = mesh.vertices.mean(axis=0)
    scene = Scene([mesh], spawn=spawn)
    kept, bad = {False: 0, True: 0}, []
    for seed in range(3):
        r = np.random.default_rng(seed)
        for inside, p0 in (
            (False, centre + 3 * (aims - centre) + 0.1 * r.normal(size=aims.shape)),
            (True, centre + 0.1 * r.normal(size=aims.shape)),
        ):
            v0 = (aims - p0) / np.linalg.norm(aims - p0, axis=1, keepdims=True)
            ok = np.array([_unambiguous(v, m, n, inside) for v, m in zip(v0, around)])
            paths = scene.trace_many(p0[ok], v0[ok], 50)
            bad += [
                paths.path(i).events
                for i in range(len(paths))
                if not _crossings_alternate(
                    paths.path(i), v0[ok][i], mesh, inside, paths.count[i] < 50
                )
            ]
            kept[inside] += int(ok.sum())
    return bad, kept, 3 * len(aims)


@pytest.mark.parametrize("spawn", ["exclude", "t_min"])
@pytest.mark.parametrize("shape", sorted(GLASS_SHAPES))
def test_no_leaks_at_edges_and_vertices_of_a_glass_mesh(each_backend, shape, spawn):
    """Each ray that enters leaves, the crossings alternating in and out, under
    "exclude" and "t_min" (`_leaks`' rays at every edge and vertex)."""
    bad, kept, tried = _leaks(shape, spawn)
    assert not bad, f"{len(bad)} leaks, e.g. {bad[0]}"
    # The filter drops rays only at sharp edges (the prism's 60 and 90 degrees; inside,
    # the octahedron's total reflections at its edges and corners), where the light
    # from outside reaches every vertex and edge of the icosphere and octahedron.
    assert kept[False] == tried if shape != "prism" else kept[False] > tried / 2
    assert kept[True] == tried if shape == "icosphere" else kept[True] > 0


@pytest.mark.parametrize("shape", sorted(GLASS_SHAPES))
def test_offset_spawn_leaks_at_sharp_edges_only(each_backend, shape):
    """Where "offset" fails (the scene's docstring): pushed off the face hit by the
    bound on its rounding, a ray refracted in at an edge may still lie outside the
    neighbouring face when the two meet at a sharp angle (the prism's 60 and 90
    degrees, the octahedron's 109), and enters again at once; at the icosphere's
    obtuse edges the push is enough."""
    bad, _, _ = _leaks(shape, "offset")
    if shape == "icosphere":
        assert not bad, f"{len(bad)} leaks, e.g. {bad[0]}"
    else:
        assert bad and all(events.count("refract") >= 2 for events in bad)


@pytest.mark.parametrize("glass", [1.5, None])
def test_t_min_spawn_meets_the_far_side_of_a_mesh(each_backend, glass):
    """Under spawn="t_min" the face just left is met again at t ~ 0, within t_min; the
    mesh must then report its next face beyond t_min (not nothing), so that rays
    through a glass or mirror mesh take the same path as under "exclude"."""
    mesh = faceted_sphere([0.2, -0.1, 0.3], 1.0, 1, glass=glass)
    r = np.random.default_rng(7)
    inside = glass is None  # a mirror ball is traced from inside: it traps the rays
    p0 = mesh.vertices.mean(axis=0) + (0.2 if inside else 4) * r.normal(size=(400, 3))
    v0 = mesh.vertices.mean(axis=0) + 0.5 * r.uniform(-1, 1, (400, 3)) - p0
    paths = {s: Scene([mesh], spawn=s).trace_many(p0, v0, 12) for s in ("exclude", "t_min")}
    a, b = paths["exclude"], paths["t_min"]
    assert (a.count > (5 if inside else 1)).mean() > 0.5  # mostly through the mesh
    np.testing.assert_array_equal(b.count, a.count)
    np.testing.assert_array_equal(b.flat_hits, a.flat_hits)
    np.testing.assert_array_equal(b.flat_faces, a.flat_faces)
    np.testing.assert_array_equal(b.flat_events, a.flat_events)
    assert np.isfinite(b.flat_points).all()
    np.testing.assert_allclose(b.flat_points, a.flat_points, atol=1e-9)


# === Closed, consistently oriented, outward === #


def test_glass_mesh_normals_point_outward():
    for mesh in (prism(60, glass=1.5), faceted_sphere([1, 2, 3], 2, 1, glass=1.5)):
        centre = mesh.vertices.mean(axis=0)  # inside: both are convex
        mid = (mesh.q1 + mesh.q2 + mesh.q3) / 3
        assert np.all(np.sum(mesh.normals * (mid - centre), axis=1) > 0)
        np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1, rtol=1e-15)
        assert mesh.volume() > 0


def test_prism_volume_and_placement():
    p = prism(50, size=2, depth=3, origin=(1, 2, 3))
    half = np.radians(25)
    assert p.volume() == pytest.approx(2 * np.sin(half) * 2 * np.cos(half) * 3, rel=1e-14)
    lo, hi = p.bounds()
    np.testing.assert_allclose(lo, [1 - 2 * np.sin(half), 2, 1.5], rtol=1e-15)
    np.testing.assert_allclose(hi, [1 + 2 * np.sin(half), 2 + 2 * np.cos(half), 4.5], rtol=1e-15)


@pytest.mark.parametrize(
    "faces, words",
    [
        (TETRA_F[:3], ["closed", "3 edges belong to one face only"]),
        ([TETRA_F[0][::-1]] + TETRA_F[1:], ["consistently oriented", "faces 0 and"]),
        ([f[::-1] for f in TETRA_F], ["point inward", "signed volume -0.1667", "reverse"]),
        ([[0, 1, 2], [0, 2, 1]], ["enclose a volume"]),
        (TETRA_F + [[0, 1, 3], [0, 3, 1]], ["more than two faces"]),
    ],
)
def test_glass_meshes_must_be_closed_oriented_and_outward(faces, words):
    with pytest.raises(InputError) as e:
        Mesh(TETRA_V, faces, glass=1.5)
    for w in words:
        assert w in str(e.value)
    Mesh(TETRA_V, faces)  # a mirror may be any surface


@pytest.mark.parametrize("size", [2.0**-500, 1e-120, 1e-60, 1.0, 1e60, 1e120, 2.0**500])
def test_a_glass_mesh_is_checked_alike_at_every_size(each_backend, size):
    """The checks and the winding number take products of three lengths, which
    leave float64 beyond 1e+-102: scaled by powers of two, a closed outward glass
    mesh is accepted at every size (and traced as at size 1), an inward one refused,
    a glass sphere inside it refused, its centre inside and a point beyond outside."""
    ball = faceted_sphere([size, -size, 0], size, 1, glass=1.5)
    assert list(ball.contains(np.array([[1, -1, 0], [1, -1, 2.5]]) * size)) == [True, False]
    unit = faceted_sphere([1, -1, 0], 1, 1, glass=1.5)
    with np.errstate(over="ignore", under="ignore"):  # (inf, or 0, where size**3 is)
        volume = unit.volume() * np.float64(size) ** 3
    assert ball.volume() == pytest.approx(volume, rel=1e-12, abs=0)
    with pytest.raises(InputError, match="inward"):
        Mesh(ball.vertices, ball.faces[:, ::-1], glass=1.5)
    with pytest.raises(InputError, match="overlap, nest or touch"):
        Scene([ball, Sphere([size, -size, 0], size / 4, glass=1.33)])
    paths = Scene([ball], backend=each_backend).trace_many(
        np.array([[-2.0, -1.2, 0.1]]) * size, [[1.0, 0.05, 0.0]], 8
    )
    ref = Scene([unit], backend=each_backend).trace_many([[-2.0, -1.2, 0.1]], [[1.0, 0.05, 0.0]], 8)
    assert paths.path(0).events == ref.path(0).events == ("refract", "refract")
    assert np.all(np.isfinite(paths.points))
    assert np.allclose(paths.points / size, ref.points, rtol=0, atol=1e-12)


def test_a_zero_area_face_does_not_close_a_hole():
    """A T-junction closed only by a sliver of zero area (skipped by the tracer, which
    could then pass between the faces there) is open; a vertex repeated at the same
    coordinates (an unwelded file) is one vertex."""
    v = [[0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 2], [1, 0, 0]]  # 4: the middle of 0-1
    faces = [[0, 2, 1], [0, 4, 3], [4, 1, 3], [0, 3, 2], [1, 2, 3]]
    with pytest.raises(InputError, match="belong to one face only.*zero area.*face 5"):
        Mesh(v, faces + [[0, 1, 4]], glass=1.5)  # topologically closed, with the sliver
    unwelded = np.array(TETRA_V, float)[np.ravel(TETRA_F)]
    mesh = Mesh(unwelded, np.arange(12).reshape(4, 3), glass=1.5)
    assert mesh.volume() == pytest.approx(1 / 6)


@pytest.mark.parametrize("glass", (0, -1.5, np.nan, np.inf, "unobtainium", [1.5, 1.6], True))
def test_bad_glass_is_refused(glass):
    with pytest.raises(InputError, match="glass"):
        Mesh(TETRA_V, TETRA_F, glass=glass)


def test_glass_forms_and_reflectivity():
    assert Mesh(TETRA_V, TETRA_F, glass=1.5).glass == 1.5
    assert Mesh(TETRA_V, TETRA_F, glass="water").glass.name == "water"
    bk7 = Material.named("N-BK7")
    assert Mesh(TETRA_V, TETRA_F, glass=bk7).glass is bk7
    assert Mesh(TETRA_V, TETRA_F).reflectivity == 1.0
    m = Mesh(TETRA_V, TETRA_F, reflectivity=0.25)
    assert m.reflectivity == 0.25 and "reflectivity=0.25" in repr(m)
    assert prism(reflectivity=0).reflectivity == 0.0
    assert faceted_sphere([0, 0, 0], 1, 0, reflectivity=1).reflectivity == 1.0
    for bad in (-0.1, 1.1, np.nan, "0.5", [0.5]):
        with pytest.raises(InputError, match="reflectivity"):
            Mesh(TETRA_V, TETRA_F, reflectivity=bad)


@pytest.mark.parametrize(
    "call, word",
    [
        (lambda: prism(0), "apex"),
        (lambda: prism(180), "apex"),
        (lambda: prism(np.nan), "apex"),
        (lambda: prism(60, size=0), "size"),
        (lambda: prism(60, depth=-1), "depth"),
        (lambda: prism(60, origin=[0, 0]), "origin"),
        (lambda: faceted_sphere([0, 0, 0], 0), "r"),
        (lambda: faceted_sphere([0, 0], 1), "center"),
        (lambda: faceted_sphere([0, 0, 0], 1, 1.0), "subdivisions"),
        (lambda: faceted_sphere([0, 0, 0], 1, -1), "subdivisions"),
        (lambda: faceted_sphere([0, 0, 0], 1, 8), "subdivisions"),
    ],
)
def test_shape_arguments_are_checked(call, word):
    with pytest.raises(InputError, match=word):
        call()


def test_winding_number_and_contains():
    p = prism(60, glass=1.5)
    points = np.array([[0, 0.3, 0], [0, 0.3, 0.49], [0.3, 0.6, 0], [0, -0.01, 0], [5, 5, 5]])
    np.testing.assert_allclose(p.winding(points), [1, 1, 0, 0, 0], atol=1e-12)
    assert p.contains(points).tolist() == [True, True, False, False, False]


# === Overlapping glass === #


def _glass_sphere(c, r):
    return Sphere(c, r, glass=1.5)


def _overlaps(objects):
    try:
        check_glass_overlap(objects)
    except InputError as e:
        return str(e)
    return ""


def test_glass_spheres_overlap():
    assert not _overlaps([_glass_sphere([0, 0, 0], 1), _glass_sphere([2.5, 0, 0], 1)])
    assert "objects[0] and objects[1]" in _overlaps(
        [_glass_sphere([0, 0, 0], 1), _glass_sphere([1.5, 0, 0], 1)]
    )
    assert _overlaps([_glass_sphere([0, 0, 0], 1), _glass_sphere([2, 0, 0], 1)])  # touching
    assert _overlaps([_glass_sphere([0, 0, 0], 1), _glass_sphere([0.1, 0, 0], 0.2)])  # nested
    # Mirrors are not glass: they may overlap anything.
    assert not _overlaps([_glass_sphere([0, 0, 0], 1), Sphere([0.5, 0, 0], 1)])


def test_glass_sphere_and_mesh_overlap():
    p = prism(60, glass=1.5)  # x in [-0.5, 0.5], y in [0, 0.866], z in [-0.5, 0.5]
    # The boxes meet, the solids do not: a sphere in the box's corner beside the right face.
    assert not _overlaps([p, _glass_sphere([0.45, 0.8, 0], 0.1)])
    assert not _overlaps([p, _glass_sphere([0, -0.5, 0], 0.49)])
    assert "objects[0] and objects[2]" in _overlaps(
        [p, Sphere([0, 0, 0], 5), _glass_sphere([0, -0.5, 0], 0.5)]  # touching the base
    )
    assert "centre lies inside" in _overlaps([_glass_sphere([0, 0.3, 0], 0.1), p])  # nested
    assert "face of the mesh" in _overlaps([p, _glass_sphere([0, 0.3, 2], 5)])  # it in the sphere
    assert "face of the mesh" in _overlaps([p, _glass_sphere([0.6, 0.3, 0], 0.3)])
    assert not _overlaps([prism(60), _glass_sphere([0, 0.3, 0], 0.1)])  # a mirror prism


def test_glass_meshes_overlap():
    p = prism(60, glass=1.5)
    near = prism(60, glass=1.5, origin=(0.8, 0.7, 0))  # boxes meet, solids apart
    assert not _overlaps([p, near])
    assert "vertex of the second mesh lies inside" in _overlaps(
        [p, prism(30, size=0.1, depth=0.1, glass=1.5, origin=(0, 0.2, 0))]
    )
    # A thin rod through the prism: no vertex of either inside the other.
    assert "edge of the second mesh crosses" in _overlaps(
        [p, prism(30, size=0.1, depth=5, glass=1.5, origin=(0, 0.2, 0))]
    )
    flipped = Mesh(p.vertices * [1, -1, 1], p.faces[:, ::-1], glass=1.5)  # shares the base
    assert "touches" in _overlaps([p, flipped]) or "crosses" in _overlaps([p, flipped])
    assert _overlaps([p, prism(60, glass=1.5, origin=(1.0, 0, 0))])  # sharing a base corner edge
    assert _overlaps(
        [faceted_sphere([0, 0, 0], 1, 2, glass=1.5), faceted_sphere([1.5, 0, 0], 1, 2, glass=1.5)]
    )
    assert not _overlaps(
        [faceted_sphere([0, 0, 0], 1, 2, glass=1.5), faceted_sphere([2.01, 0, 0], 1, 2, glass=1.5)]
    )
