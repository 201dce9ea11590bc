"""Each numeric kernel against its own sympy derivation, lambdified, on random inputs.

The derivations (`derive_*`) return sympy expressions; here they become numpy
functions through `sympy.lambdify` and are compared with the hand-written code
on a few hundred random rays at once. The identities each derivation claims
(checks that simplify to zero) are verified too, and some are re-derived
here independently, so that a wrong derivation cannot vouch for wrong code.
"""

import functools

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

from lesson import (  # noqa: E402
    plane,
    reflectance,  # noqa: E402
    reflection,
    refraction,
    sphere,
    triangle,
)
from lesson.reflectance import fresnel, schlick  # noqa: E402
from lesson.reflection import reflect  # noqa: E402
from lesson.refraction import refract, snell  # noqa: E402
from lesson.symbols import symbols  # noqa: E402

N = 400
# Methods that the kernels may offer beyond their default (None: the default only).
PLANE_METHODS = getattr(plane, "METHODS", (None,))
SNELL_METHODS = getattr(refraction, "METHODS", (None,))


@functools.cache
def derived(derive):
    """derive() once per session: the sympy work is the slow part of this file."""
    return derive()


def _method(method):
    return {} if method is None else {"method": method}


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


def _unit(a):
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def _cols(*arrays):
    """(N, 3) arrays as the flat list of columns that lambdify's arguments expect."""
    return [a[:, i] for a in arrays for i in range(3)]


def _flat(*matrices):
    return [s for m in matrices for s in m]


def _finite(*arrays):
    for a in arrays:
        assert np.all(np.isfinite(a))


# === Plane === #


@pytest.mark.parametrize("method", PLANE_METHODS)
def test_plane_t_matches_derive_t(rng, method):
    d = derived(plane.derive_t)
    S = symbols()
    t_origin = sp.lambdify(_flat(S.p0, S.v0, S.n), d["t_origin"], "numpy")
    t_point = sp.lambdify(_flat(S.p0, S.v0, S.n, S.a), d["t"], "numpy")
    p0 = rng.uniform(-20, 20, (N, 3))
    v0 = _unit(rng.normal(size=(N, 3)))
    n = rng.normal(size=(N, 3)) * rng.uniform(0.1, 5, (N, 1))  # any length
    a = rng.uniform(-20, 20, (N, 3))
    kw = _method(method)
    for want, got in [
        (t_origin(*_cols(p0, v0, n)), plane.plane_t(p0, v0, np.zeros(3), n, **kw)),
        (t_point(*_cols(p0, v0, n, a)), plane.plane_t(p0, v0, a, n, **kw)),
    ]:
        ahead = want > 0
        assert 0.2 * N < ahead.sum() < 0.8 * N  # both cases are exercised
        _finite(got[ahead])
        np.testing.assert_allclose(got[ahead], want[ahead], rtol=1e-10)
        assert np.all(got[~ahead] == np.inf)  # behind the ray: a miss


def test_derive_t_solves_its_equation():
    d = derived(plane.derive_t)
    S = symbols()
    assert sp.simplify(d["equation"].lhs.subs(S.t, d["t"])) == 0
    residual = (S.p0 + d["t"] * S.v0 - S.a).dot(S.n)
    assert sp.simplify(residual) == 0
    assert sp.simplify(d["t"].subs({a: 0 for a in S.a}) - d["t_origin"]) == 0
    for form in ("difference", "textbook"):
        assert sp.simplify(d[form] - (S.a - S.p0).dot(S.n) / S.v0.dot(S.n)) == 0


# === Sphere === #


@pytest.mark.parametrize("method", sphere.METHODS)
def test_sphere_roots_match_derive_quadratic(rng, method):
    d = derived(sphere.derive_quadratic)
    S = symbols()
    args = _flat(S.p0, S.v0, S.center) + [S.r]
    lo, hi = (sp.lambdify(args, root, "numpy") for root in d["roots"])
    center = rng.uniform(-10, 10, (N, 3))
    r = rng.uniform(0.2, 6, N)
    p0 = center + rng.uniform(-12, 12, (N, 3))
    v0 = _unit(rng.normal(size=(N, 3)))
    # Aim half the rays at the sphere, so that there are hits (and inside starts).
    aim = center + _unit(rng.normal(size=(N, 3))) * (r * rng.uniform(0, 1.2, N))[:, None]
    v0[::2] = _unit(aim - p0)[::2]
    with np.errstate(invalid="ignore"):
        want1, want2 = lo(*_cols(p0, v0, center), r), hi(*_cols(p0, v0, center), r)
    t1, t2 = sphere.sphere_roots(p0, v0, center, r, method)
    real = np.isfinite(want1)
    assert 0.2 * N < real.sum() < 0.9 * N
    _finite(t1[real], t2[real])
    # The textbook formula is the one that loses digits; all agree to 1e-9 here.
    np.testing.assert_allclose(t1[real], want1[real], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(t2[real], want2[real], rtol=1e-9, atol=1e-9)
    assert np.all(t1[~real] == np.inf) and np.all(t2[~real] == np.inf)


def test_derive_quadratic_identities():
    d = derived(sphere.derive_quadratic)
    S = symbols()
    assert d["check_expansion"] == 0
    assert tuple(d["check_vieta"]) == (0, 0)
    assert d["check_discriminant"] == 0
    # Independently: each root solves a t^2 + b t + c = 0, Vieta's sum and product.
    a, b, c = d["a"], d["b"], d["c0"]
    for root in d["roots"]:
        assert sp.simplify(sp.expand(a * root**2 + b * root + c)) == 0
    assert sp.simplify(d["roots"][0] + d["roots"][1] + b / a) == 0
    assert sp.simplify(d["roots"][0] * d["roots"][1] - c / a) == 0
    f, v0 = S.p0 - S.center, S.v0
    assert sp.expand(a - v0.dot(v0)) == 0
    assert sp.expand(b - 2 * v0.dot(f)) == 0
    assert sp.expand(c - (f.dot(f) - S.r**2)) == 0


# === Triangle === #


def _triangle_rays(rng, inside):
    q1 = rng.uniform(-5, 5, (N, 3))
    e1 = rng.uniform(-3, 3, (N, 3))
    e2 = rng.uniform(-3, 3, (N, 3))
    # Barycentric targets well inside (or well outside) the triangle.
    t2 = rng.uniform(0.05, 0.9, N)
    t3 = rng.uniform(0.05, 0.95, N) * (0.95 - t2)
    if not inside:
        t2, t3 = (
            np.where(np.arange(N) % 2, -0.2 - t2, t2),
            np.where(np.arange(N) % 2, t3, 1.3 - t2 + t3),
        )
    target = q1 + t2[:, None] * e1 + t3[:, None] * e2
    p0 = target + rng.uniform(-8, 8, (N, 3))
    v0 = (target - p0) * rng.uniform(0.3, 3, (N, 1))  # any length: t1 scales with it
    return p0, v0, q1, e1, e2, (t2, t3)


def _cramer():
    """derive_cramer's (t1, t2, t3) as a numpy function of the 15 coordinates."""
    d = derived(triangle.derive_cramer)
    S = symbols()
    args = _flat(S.p0, S.v0, S.q1, S.q2, S.q3)
    return sp.lambdify(args, list(d["solution"]), "numpy")


@pytest.mark.parametrize("method", triangle.METHODS)
def test_triangle_hits_match_derive_cramer(rng, method):
    cramer = _cramer()
    p0, v0, q1, e1, e2, (t2, t3) = _triangle_rays(rng, inside=True)
    # Keep away from the Moeller-Trumbore epsilon (|det| >= 1e-6): normal triangles.
    det = np.linalg.det(np.stack([v0, -e1, -e2], axis=-1))
    keep = np.abs(det) > 1e-3
    p0, v0, q1, e1, e2, t2, t3 = (x[keep] for x in (p0, v0, q1, e1, e2, t2, t3))
    want = np.array(cramer(*_cols(p0, v0, q1, q1 + e1, q1 + e2)))
    got = np.array(triangle.triangle_hits(p0, v0, q1, q1 + e1, q1 + e2, method))
    _finite(got)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    # The barycentric coordinates are the ones the rays were aimed at.
    np.testing.assert_allclose(got[1:], [t2, t3], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("method", triangle.METHODS)
def test_triangle_misses_agree_with_derive_cramer(rng, method):
    cramer = _cramer()
    p0, v0, q1, e1, e2, _ = _triangle_rays(rng, inside=False)
    want1, want2, want3 = cramer(*_cols(p0, v0, q1, q1 + e1, q1 + e2))
    assert np.all((want2 < 0) | (want3 < 0) | (want2 + want3 > 1))
    t1, t2, t3 = triangle.triangle_hits(p0, v0, q1, q1 + e1, q1 + e2, method)
    assert np.all(t1 == np.inf) and np.all(t2 == 0) and np.all(t3 == 0)


def test_derive_cramer_identities(rng):
    d = derived(triangle.derive_cramer)
    assert tuple(d["check"]) == (0, 0, 0)
    S = symbols()
    # Independently: the solution satisfies the system it solves.
    t1, t2, t3 = d["solution"]
    residual = S.p0 + t1 * S.v0 - (S.q1 + t2 * (S.q2 - S.q1) + t3 * (S.q3 - S.q1))
    assert residual.applyfunc(sp.cancel) == sp.zeros(3, 1)
    # The Moeller-Trumbore determinant is the system's up to sign:
    # det [v0, -e1, -e2] = v0 . (e1 x e2) = -e1 . (v0 x e2); its right side
    # s' = p0 - q1 = -s carries the other sign.
    assert sp.expand(d["det"] + d["det_mt"]) == 0
    # And numerically, Cramer and Moeller-Trumbore expressions agree.
    args = _flat(S.p0, S.v0, S.q1, S.q2, S.q3)
    x = list(rng.uniform(-3, 3, 15))
    np.testing.assert_allclose(
        sp.lambdify(args, list(d["mt"]))(*x), sp.lambdify(args, list(d["solution"]))(*x), rtol=1e-10
    )


# === Reflection === #


def test_reflect_matches_derive_reflection(rng):
    d = derived(reflection.derive_reflection)
    S = symbols()
    args = _flat(S.v0, S.n)
    formula = sp.lambdify(args, list(d["formula"]), "numpy")
    split = sp.lambdify(args, list(d["v1"]), "numpy")  # v_perp - v_par
    v = rng.normal(size=(N, 3)) * rng.uniform(0.1, 10, (N, 1))
    n = rng.normal(size=(N, 3)) * rng.uniform(0.1, 10, (N, 1))
    n_unit = _unit(n)
    want = np.array(formula(*_cols(v, n_unit))).T
    np.testing.assert_allclose(np.array(split(*_cols(v, n_unit))).T, want, rtol=1e-12, atol=1e-12)
    got = reflect(v, n)  # n of any length
    _finite(got)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)
    unit_v = _unit(v)
    np.testing.assert_allclose(
        reflection.reflect_unit(unit_v, n_unit),
        np.array(formula(*_cols(unit_v, n_unit))).T,
        atol=1e-12,
    )


def test_derive_reflection_identities():
    d = derived(reflection.derive_reflection)
    assert d["check_formula"] == sp.zeros(3, 1)
    assert d["check_flip"] == sp.zeros(3, 1)
    v0, n = symbols().v0, symbols().n
    # Independently: v_par is along n, v_perp is perpendicular to a unit n.
    assert sp.simplify(d["v_par"].cross(n)) == sp.zeros(3, 1)
    unit = {n[2]: sp.sqrt(1 - n[0] ** 2 - n[1] ** 2)}
    assert sp.simplify(d["v_perp"].dot(n).subs(unit)) == 0
    assert sp.simplify(d["v_par"] + d["v_perp"] - v0) == sp.zeros(3, 1)


# === Refraction === #


def _refraction_rays(rng, eta_range=(0.4, 2.5)):
    n = _unit(rng.normal(size=(N, 3)))
    v0 = _unit(rng.normal(size=(N, 3)))
    v0 = np.where((np.sum(v0 * n, axis=1) > 0)[:, None], -v0, v0)  # n faces the ray
    eta = rng.uniform(*eta_range, N)
    return v0, n, eta


@pytest.mark.parametrize("method", SNELL_METHODS)
def test_snell_matches_derive_snell(rng, method):
    d = derived(refraction.derive_snell)
    S = symbols()
    v1_expr = sp.lambdify(_flat(S.v0, S.n) + [S.eta], list(d["v1"]), "numpy")
    v0, n, eta = _refraction_rays(rng)
    with np.errstate(invalid="ignore"):
        want = np.array(v1_expr(*_cols(v0, n), eta)).T
    got, tir = snell(v0, n, eta, **_method(method))
    _finite(got)
    # TIR exactly where the derivation's cos_t is not real.
    assert 0.1 * N < tir.sum() < 0.9 * N
    np.testing.assert_array_equal(tir, ~np.all(np.isfinite(want), axis=1))
    np.testing.assert_allclose(got[~tir], want[~tir], rtol=1e-9, atol=1e-9)
    # Where TIR, the kernel's direction is the mirror's.
    np.testing.assert_allclose(got[tir], reflection.reflect_unit(v0[tir], n[tir]), atol=1e-12)


def test_refract_matches_derive_snell(rng):
    d = derived(refraction.derive_snell)
    S = symbols()
    v1_expr = sp.lambdify(_flat(S.v0, S.n) + [S.eta], list(d["v1"]), "numpy")
    v0, n, _ = _refraction_rays(rng)
    n1, n2 = rng.uniform(1, 2.4, N), rng.uniform(1, 2.4, N)
    flip = np.where(np.arange(N) % 2, -1.0, 1.0)[:, None]
    scale = rng.uniform(0.2, 5, (N, 1))
    with np.errstate(invalid="ignore"):
        want = np.array(v1_expr(*_cols(v0, n), n1 / n2)).T
    seen = set()
    for i in range(N):
        # refract takes any lengths and a normal facing either way.
        got = refract(v0[i] * scale[i], n[i] * flip[i], n1[i], n2[i])
        if np.all(np.isfinite(want[i])):
            assert got is not None
            np.testing.assert_allclose(got, want[i], rtol=1e-9, atol=1e-9)
        else:
            assert got is None
        seen.add(got is None)
    assert seen == {True, False}


def test_derive_snell_identities():
    d = derived(refraction.derive_snell)
    assert d["check_snell"] == sp.zeros(3, 1)
    assert d["check_unit"] == 0
    S = symbols()
    n1, n2 = S.n1, S.n2
    assert sp.simplify(d["critical"] - n2 / n1) == 0
    # TIR starts where cos_t = 0: at sin_i = 1 / eta (cos_i^2 = 1 - 1 / eta^2).
    cos_t = d.steps["cos_t"].expr
    assert sp.simplify(cos_t.subs(S.cos_i, sp.sqrt(1 - 1 / S.eta**2))) == 0
    # Independently: the 3-D formula has unit length when v0, n are unit vectors
    # and v0 . n = -cos_i.
    v0, n, eta = S.v0, S.n, S.eta
    ci, si = sp.Rational(3, 5), sp.Rational(4, 5)  # cos_i, sin_i of a 3-4-5 ray
    subs = {n[0]: 0, n[1]: 1, n[2]: 0, v0[0]: si, v0[1]: -ci, v0[2]: 0}
    v1 = d["v1"].subs(subs)
    assert sp.simplify(v1.dot(v1) - 1) == 0
    assert sp.simplify(v1[0] - eta * si) == 0  # n1 sin_i = n2 sin_t


# === Fresnel === #


def test_fresnel_matches_derive_fresnel(rng):
    d = derived(reflectance.derive_fresnel)
    S = symbols()
    r_expr = sp.lambdify([S.cos_i, S.n1, S.n2], d["R"], "numpy")
    cos_t_expr = sp.lambdify([S.cos_i, S.n1, S.n2], d["cos_t"], "numpy")
    schlick_expr = sp.lambdify([S.cos, S.n1, S.n2], d["schlick"], "numpy")
    cos_i = rng.uniform(0.01, 1, N)
    n1, n2 = rng.uniform(1, 2.5, N), rng.uniform(1, 2.5, N)
    with np.errstate(invalid="ignore"):
        want = r_expr(cos_i, n1, n2)
        cos_t = cos_t_expr(cos_i, n1, n2)
    real = np.isfinite(want) & np.isfinite(cos_t)  # NaN where cos_t is not real: TIR
    assert 0.1 * N < (~real).sum() < 0.9 * N
    got = np.array([fresnel(c, a, b) for c, a, b in zip(cos_i, n1, n2)])
    _finite(got)
    np.testing.assert_allclose(got[real], want[real], rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(got[~real], 1.0)  # TIR reflects everything
    # Schlick: the cosine of the less dense side (cos_t when n1 > n2).
    cos = np.where(n1 <= n2, cos_i, np.where(real, cos_t, 0))
    got_s = np.array([schlick(c, a, b) for c, a, b in zip(cos_i, n1, n2)])
    _finite(got_s)
    np.testing.assert_allclose(got_s[real], schlick_expr(cos, n1, n2)[real], rtol=1e-10)
    np.testing.assert_array_equal(got_s[~real], 1.0)
    # Vectorised calls give the same as one at a time.
    np.testing.assert_allclose(
        fresnel(cos_i[:50], 1.2, 1.7), [fresnel(c, 1.2, 1.7) for c in cos_i[:50]], rtol=1e-14
    )


def test_fresnel_matches_angle_form(rng):
    # An independent oracle: R_s = sin^2(i - t) / sin^2(i + t) and
    # R_p = tan^2(i - t) / tan^2(i + t), with the angles from Snell's law.
    n1, n2 = rng.uniform(1, 2.5, N), rng.uniform(1, 2.5, N)
    theta_i = rng.uniform(0.01, 1.55, N)
    sin_t = n1 / n2 * np.sin(theta_i)
    ok = sin_t < 0.999
    theta_i, n1, n2, theta_t = theta_i[ok], n1[ok], n2[ok], np.arcsin(sin_t[ok])
    # (skip i == t: equal indices, where both forms are 0/0)
    ok = np.abs(n1 - n2) > 1e-3
    theta_i, n1, n2, theta_t = theta_i[ok], n1[ok], n2[ok], theta_t[ok]
    r_s = (np.sin(theta_i - theta_t) / np.sin(theta_i + theta_t)) ** 2
    r_p = (np.tan(theta_i - theta_t) / np.tan(theta_i + theta_t)) ** 2
    got = np.array([fresnel(np.cos(a), b, c) for a, b, c in zip(theta_i, n1, n2)])
    _finite(got, r_s, r_p)
    np.testing.assert_allclose(got, (r_s + r_p) / 2, rtol=1e-8, atol=1e-12)


def test_derive_fresnel_identities():
    d = derived(reflectance.derive_fresnel)
    S = symbols()
    s = {"cos_i": S.cos_i, "cos": S.cos}
    n1, n2 = S.n1, S.n2
    assert d["check_R0"] == 0
    # Independently: R at normal incidence, the Schlick curve's two ends.
    assert sp.simplify(d["R"].subs(s["cos_i"], 1) - (n1 - n2) ** 2 / (n1 + n2) ** 2) == 0
    assert sp.simplify(d["schlick"].subs(s["cos"], 1) - d["R0"]) == 0
    assert sp.simplify(d["schlick"].subs(s["cos"], 0) - 1) == 0
    # Equal indices: nothing is reflected at any angle.
    assert sp.simplify(d["R"].subs(n2, n1)) == 0
    # Grazing incidence from the less dense side: everything is reflected.
    assert sp.limit(d["R"].subs({n1: 1, n2: sp.Rational(3, 2)}), s["cos_i"], 0) == 1


def test_schlick_error_is_measured_against_fresnel():
    err, at = reflectance.schlick_error(1.0, 1.33)
    cos_i = np.linspace(0, 1, 2001)
    diff = np.abs(schlick(cos_i, 1.0, 1.33) - fresnel(cos_i, 1.0, 1.33))
    assert np.isfinite(err) and 0 < err < 0.1
    assert err == pytest.approx(diff.max(), rel=0, abs=1e-15)
    assert diff[np.argmin(np.abs(cos_i - at))] == pytest.approx(err, abs=1e-15)


# === Every identity a derivation returns is zero === #

DERIVATIONS = [
    plane.derive_t,
    sphere.derive_quadratic,
    triangle.derive_cramer,
    triangle.derive_watertight,
    reflection.derive_reflection,
    refraction.derive_snell,
    reflectance.derive_fresnel,
]


def _zeros(value):
    """The entries of a check: a number, a tuple or list of them, or a Matrix."""
    if isinstance(value, (tuple, list, sp.Tuple)):
        return [z for v in value for z in _zeros(v)]
    if isinstance(value, sp.MatrixBase):
        return list(value)
    return [value]


@pytest.mark.parametrize("derive", DERIVATIONS, ids=lambda f: f.__name__)
def test_every_identity_of_a_derivation_is_zero(derive):
    d = derived(derive)
    assert d.identities, f"{derive.__name__} returns no identity to check"
    for step in d.identities:
        entries = _zeros(step.zero)
        assert entries and step.holds, (step.name, step.zero)
        assert all(sp.simplify(z) == 0 for z in entries), step.name
        assert "identity holds: 0" in str(step) and step.sentence


@pytest.mark.parametrize("derive", DERIVATIONS, ids=lambda f: f.__name__)
def test_every_step_has_a_sentence_and_stable_text(derive):
    d = derived(derive)
    assert len(d) >= 3
    for step in d:
        assert step.sentence.strip() and step.name in d
        text, md = str(step), step._repr_markdown_()
        assert text.startswith(step.name + ":") and "0x" not in text
        assert md.count("$$") == 2 and step.sentence in md
    assert str(d) == str(derive())  # the same text every time (nbval compares it)


# The steps each derivation promises the notebooks, by name.
STEP_NAMES = {
    plane.derive_t: ["equation", "t", "difference", "textbook", "check_difference", "t_origin"],
    sphere.derive_quadratic: [
        "f",
        "equation",
        "a",
        "b",
        "c0",
        "check_expansion",
        "disc",
        "roots",
        "q",
        "stable_roots",
        "check_vieta",
        "m",
        "l",
        "disc_robust",
        "check_discriminant",
        "h",
        "check_near_root",
        "offset",
        "check_offset",
    ],
    triangle.derive_cramer: [
        "s",
        "system",
        "matrix",
        "det",
        "check_det",
        "solution",
        "pvec",
        "qvec",
        "det_mt",
        "mt",
        "check",
    ],
    reflection.derive_reflection: [
        "v_par",
        "v_perp",
        "check_split",
        "v1",
        "formula",
        "check_formula",
        "check_unit",
        "check_flip",
    ],
    refraction.derive_snell: [
        "cos_i",
        "v_t",
        "check_tangent",
        "check_sin2",
        "u",
        "v0_plane",
        "law",
        "sin_t",
        "cos_t",
        "v1_plane",
        "check_recombine",
        "v1",
        "check_snell",
        "check_unit",
        "check_coplanar",
        "tir",
        "critical",
        "check_angles",
    ],
    reflectance.derive_fresnel: [
        "cos_t",
        "r_s",
        "r_p",
        "R_s",
        "R_p",
        "R",
        "R0",
        "check_R0",
        "schlick",
        "check_schlick_ends",
    ],
}


@pytest.mark.parametrize("derive", list(STEP_NAMES), ids=lambda f: f.__name__)
def test_steps_are_named_in_order(derive):
    names = derived(derive).names()
    assert [n for n in names if n in STEP_NAMES[derive]] == STEP_NAMES[derive]


def test_symbols_are_the_numpy_names_and_built_once():
    S = symbols()
    assert symbols() is S
    assert [str(x) for x in S.p0] == ["p0_x", "p0_y", "p0_z"]
    assert S.r.is_positive and S.eta.is_positive and S.cos_i.is_nonnegative
    assert all(S.definitions[f] == p - c for f, p, c in zip(S.f, S.p0, S.center))
    assert all(S.definitions[e] == q - p for e, q, p in zip(S.e2, S.q3, S.q1))


# === Each step against independent values: closed forms, numbers, Snell's law === #


def _lam(d, name, args):
    return sp.lambdify(args, d[name], "numpy")


def test_sphere_steps_at_random_numbers(rng):
    d = derived(sphere.derive_quadratic)
    S = symbols()
    args = _flat(S.p0, S.v0, S.center) + [S.r]
    p0, v0, center = rng.normal(size=(3, N, 3)) * 3
    r = rng.uniform(0.5, 4, N)
    x = _cols(p0, v0, center) + [r]
    f = p0 - center
    a, b, c0 = np.sum(v0 * v0, 1), 2 * np.sum(v0 * f, 1), np.sum(f * f, 1) - r * r
    np.testing.assert_allclose(_lam(d, "a", args)(*x), a, rtol=1e-12)
    np.testing.assert_allclose(_lam(d, "b", args)(*x), b, rtol=1e-12)
    np.testing.assert_allclose(_lam(d, "c0", args)(*x), c0, rtol=1e-12)
    np.testing.assert_allclose(_lam(d, "disc", args)(*x), b * b - 4 * a * c0, rtol=1e-10)
    # The robust discriminant through the distance of the centre from the line.
    dist2 = np.sum(np.cross(f, v0) ** 2, 1) / a
    np.testing.assert_allclose(
        _lam(d, "disc_robust", args)(*x), 4 * a * (r * r - dist2), rtol=1e-9, atol=1e-9
    )
    # A worked example: from (0, 0, -5) along z to the unit sphere, t = 4 and 6.
    ex = dict(zip(args, [0, 0, -5, 0, 0, 1, 0, 0, 0, 1]))
    assert [d["roots"][k].subs(ex) for k in (0, 1)] == [4, 6]
    assert d["h"].subs(ex) == 1 and d["m"].subs(ex) == -5
    assert list(d["offset"].subs(ex)) == [0, 0, -1]


def test_snell_vector_obeys_snells_law(rng):
    # The derived 3-D v1 against Snell's law itself: the angle it makes with -n
    # satisfies n1 sin_i = n2 sin_t, it has unit length and lies in the plane of v0, n.
    d = derived(refraction.derive_snell)
    S = symbols()
    v1 = sp.lambdify(_flat(S.v0, S.n) + [S.eta], list(d["v1"]), "numpy")
    v0, n, _ = _refraction_rays(rng)
    n1, n2 = rng.uniform(1, 2.4, N), rng.uniform(1, 2.4, N)
    with np.errstate(invalid="ignore"):
        got = np.array(v1(*_cols(v0, n), n1 / n2)).T
    ok = np.all(np.isfinite(got), axis=1)
    sin_i = np.linalg.norm(np.cross(v0, n), axis=1)
    assert np.all(ok == (n1 / n2 * sin_i < 1))
    got, v0, n, n1, n2, sin_i = got[ok], v0[ok], n[ok], n1[ok], n2[ok], sin_i[ok]
    sin_t = np.linalg.norm(np.cross(got, n), axis=1)
    np.testing.assert_allclose(n1 * sin_i, n2 * sin_t, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1, rtol=1e-12)
    np.testing.assert_allclose(np.sum(got * np.cross(v0, n), 1), 0, atol=1e-12)
    assert np.all(np.sum(got * n, 1) < 0)  # through the surface, not back
    # The published example: sin_i = 0.6 into glass 1.5 gives (0.4, -0.9165, 0).
    ex = dict(zip(_flat(S.v0, S.n) + [S.eta], [0.6, -0.8, 0, 0, 1, 0, 1 / 1.5]))
    np.testing.assert_allclose([float(x) for x in d["v1"].subs(ex)], [0.4, -0.916515, 0], atol=1e-6)


def test_fresnel_published_numbers():
    d = derived(reflectance.derive_fresnel)
    S = symbols()
    # Air to glass (1.5) head on reflects 4 %; to water (1.333) 2.04 %.
    assert d["R0"].subs({S.n1: 1, S.n2: sp.Rational(3, 2)}) == sp.Rational(1, 25)
    assert abs(float(d["R0"].subs({S.n1: 1, S.n2: 1.333})) - 0.0204) < 1e-4
    # Brewster's angle tan(theta_B) = n2 / n1: r_p vanishes there.
    cos_b = 1 / sp.sqrt(1 + sp.Rational(9, 4))
    assert sp.simplify(d["r_p"].subs({S.n1: 1, S.n2: sp.Rational(3, 2), S.cos_i: cos_b})) == 0


def test_plane_and_triangle_steps_at_numbers():
    S = symbols()
    d = derived(plane.derive_t)
    ex = dict(zip(_flat(S.p0, S.v0, S.n, S.a), [0, 0, 2, 1, 0, -1, 0, 0, 1, 0, 0, 0]))
    assert d["t"].subs(ex) == 2 and d["textbook"].subs(ex) == 2  # p1 = (2, 0, 0)
    c = derived(triangle.derive_cramer)
    ex = dict(
        zip(_flat(S.p0, S.v0, S.q1, S.q2, S.q3), [0.2, 0.3, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, 0, 1, 0])
    )
    np.testing.assert_allclose([float(x.subs(ex)) for x in c["solution"]], [1, 0.2, 0.3])
    np.testing.assert_allclose([float(x.subs(ex)) for x in c["mt"]], [1, 0.2, 0.3])
