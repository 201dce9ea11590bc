"""Notebook 7's formulas (lesson.rainbow) against sympy, brute force and traced rays.

The closed forms are tied three ways: to their own sympy derivations
(lambdified), to a ray followed through a circle and a prism by plane
geometry written here (independent of lesson), and to a brute-force search
for the least deviation over a fine grid of incidence angles. Then the
tracer: rays through a water drop with sampled Fresnel splitting, sorted by
their events (refract, k reflects, refract), come out at the bows; rays
through a glass-mesh prism deviate least at the closed form.
"""

import functools
import re

import numpy as np
import pytest

from lesson import InputError
from lesson.rainbow import (
    bow_angle,
    deviation,
    prism_min_deviation,
    rainbow_angle,
    rainbow_incidence,
)

WATER = 1.333  # the index for the traced bows


@functools.cache
def derived(name):
    from lesson import rainbow

    return getattr(rainbow, name)()


# === Plane geometry, written without lesson === #


def _refract2(v, n, eta):
    """Snell in 2-D for unit v and the unit normal n facing it (None on TIR)."""
    c = -(v @ n)
    k = 1 - eta**2 * (1 - c * c)
    return None if k < 0 else eta * v + (eta * c - np.sqrt(k)) * n


def _through_circle(b, n, k):
    """The unit direction leaving the unit circle for a ray along +x at height b,
    refracted in, reflected k times inside, refracted out."""
    v = np.array([1.0, 0.0])
    p = np.array([-np.sqrt(1 - b * b), b])  # the entry point; the outward normal is p
    v = _refract2(v, p, 1 / n)
    for bounce in range(k + 1):
        p = p - 2 * (p @ v) * v  # the other end of the chord from p along v
        if bounce < k:
            v = v - 2 * (v @ p) * p  # reflect inside (normal p)
    return _refract2(v, -p, n)  # out: the normal facing the ray from inside is -p


def test_deviation_matches_a_ray_followed_through_a_circle():
    for n in (1.2, WATER, 1.5):
        for k in (0, 1, 2, 3):
            for b in (0.05, 0.3, 0.6, 0.85, 0.99):
                e = _through_circle(b, n, k)
                assert e is not None and np.isfinite(e).all()
                D = deviation(np.degrees(np.arcsin(b)), n, k)
                # The deviation is the turn of the direction: (cos D, sin D) up to the sense of turning.
                want = np.array([np.cos(np.radians(D)), -np.sin(np.radians(D))])
                np.testing.assert_allclose(e, want, atol=1e-12)


def test_bow_angle_is_the_angle_from_the_antisolar_point():
    D = np.array([0.0, 90.0, 138.0, 180.0, 231.0, 318.0, 359.0, 500.0])
    s = np.array([1.0, 0.0])  # the sunlight's direction: the antisolar point lies along it
    for d, theta in zip(D, bow_angle(D)):
        e = np.array([np.cos(np.radians(d)), np.sin(np.radians(d))])
        # The observer sees the drop along -e; the antisolar point along +s.
        assert np.isclose(np.degrees(np.arccos(np.clip(-e @ s, -1, 1))), theta, atol=1e-9)


@pytest.mark.parametrize("n", [1.1, WATER, 4 / 3, 1.5, 1.9])
@pytest.mark.parametrize("k", [1, 2, 3])
def test_rainbow_angle_is_the_least_deviation_of_a_fine_grid(n, k):
    if n > k + 1:
        pytest.skip("no bow")
    i = np.linspace(0, 90, 400_001)
    D = deviation(i, n, k)
    j = int(np.argmin(D))
    assert 0 < j < len(i) - 1  # an interior minimum, not an end of the range
    # Within one step of the grid (2.25e-4 degrees); D is quadratic about its minimum.
    assert abs(i[j] - rainbow_incidence(n, k)) <= i[1]
    assert abs(bow_angle(D[j]) - rainbow_angle(n, k)) < 1e-8


def test_water_bows_are_near_42_and_51_degrees():
    primary, secondary = rainbow_angle(WATER, 1), rainbow_angle(WATER, 2)
    # The textbook values (e.g. Hecht, Optics, 5th ed., sec. 4.3): about 42 and 51 degrees.
    assert 41.5 < primary < 42.5 and 50.5 < secondary < 51.5
    # Alexander's dark band lies between them; a larger index narrows the primary
    # and widens the secondary: the colours come in opposite orders.
    assert rainbow_angle(1.34, 1) < primary and rainbow_angle(1.34, 2) > secondary


def test_rainbow_angle_takes_an_array_of_indices():
    n = np.array([1.33, 1.335, 1.34])
    np.testing.assert_allclose(rainbow_angle(n, 1), [rainbow_angle(x, 1) for x in n], rtol=1e-15)
    assert isinstance(rainbow_angle(1.33, 1), float)


def test_rainbow_incidence_is_accurate_near_the_edge_of_existence():
    # n -> k + 1: i -> 0, where acos(sqrt(cos^2 i)) would lose half its digits.
    n = 2 - 1e-12
    want = np.degrees(np.sqrt((2 - n) * (2 + n) / 3))  # sin i ~ i for tiny i
    assert np.isclose(rainbow_incidence(n, 1), want, rtol=1e-6)


# === The prism === #


def _through_prism(i1, n, apex):
    """The deviation (degrees) of rays through a prism, face by face in 2-D (NaN: blocked).

    i1 (an array, degrees) is the incidence at the first face, from below its normal."""
    A = np.radians(apex)
    # Apex up: the first face's outward normal (-cos(A/2), sin(A/2)), the second's (cos, sin).
    n1 = np.array([-np.cos(A / 2), np.sin(A / 2)])
    n2 = np.array([np.cos(A / 2), np.sin(A / 2)])
    t = np.radians(i1)[:, None]
    v_in = -np.cos(t) * n1 + np.sin(t) * np.array([n1[1], -n1[0]])  # -n1 turned by i1
    out = []
    for x in v_in:
        inside = _refract2(x, n1, 1 / n)
        leaving = None if inside is None else _refract2(inside, -n2, n)
        out.append(np.full(2, np.nan) if leaving is None else leaving)
    out = np.array(out)
    return np.degrees(np.arccos(np.clip(np.sum(out * v_in, axis=1), -1, 1)))


@pytest.mark.parametrize("n, apex", [(1.5168, 60.0), (1.7, 45.0), (1.33, 90.0), (2.4, 20.0)])
def test_prism_min_deviation_is_the_least_over_incidence(n, apex):
    # A coarse scan, then a fine one about its least value (D is quadratic there).
    coarse = np.linspace(0, 90, 901)
    D = _through_prism(coarse, n, apex)
    best = coarse[np.nanargmin(D)]
    assert np.isfinite(D).sum() > 100
    D = _through_prism(np.linspace(max(best - 0.2, 0), min(best + 0.2, 90), 4001), n, apex)
    assert abs(D.min() - prism_min_deviation(n, apex)) < 1e-6


def test_prism_min_deviation_takes_an_array():
    n = np.array([1.51432, 1.5168, 1.52238])
    got = prism_min_deviation(n, 60)
    assert np.all(np.diff(got) > 0)  # a larger index bends more: blue more than red
    np.testing.assert_allclose(got, [prism_min_deviation(x, 60) for x in n], rtol=1e-15)


# === Bad input === #


@pytest.mark.parametrize(
    "call, word",
    [
        (lambda: rainbow_angle(1.0, 1), "n"),
        (lambda: rainbow_angle(0.8, 1), "n"),
        (lambda: rainbow_angle(2.5, 1), "k + 1"),
        (lambda: rainbow_angle(WATER, 0), "k"),
        (lambda: rainbow_angle(WATER, 1.5), "k"),
        (lambda: rainbow_angle(WATER, True), "k"),
        (lambda: rainbow_angle(float("nan"), 1), "n"),
        (lambda: rainbow_angle("1.33", 1), "n"),
        (lambda: deviation(95.0, WATER, 1), "i"),
        (lambda: deviation(-1.0, WATER, 1), "i"),
        (lambda: deviation(30.0, WATER, -1), "k"),
        (lambda: deviation(80.0, 0.5, 1), "sin i / n"),
        (lambda: deviation([10.0, 20.0], [1.3, 1.4, 1.5], 1), "broadcast"),
        (lambda: prism_min_deviation(1.5, 0), "apex"),
        (lambda: prism_min_deviation(1.5, 180), "apex"),
        (lambda: prism_min_deviation(1.5, [60, 50]), "apex"),
        (lambda: prism_min_deviation(0.9, 60), "n"),
        (lambda: prism_min_deviation(1.5, 100), "n sin(apex / 2)"),
        (lambda: prism_min_deviation(2.1, 60), "n sin(apex / 2)"),
    ],
)
def test_bad_input_is_named(call, word):
    with pytest.raises(InputError) as info:
        call()
    assert word in str(info.value)


# === The sympy derivations === #


def test_derive_rainbow_matches_the_numpy_functions():
    sp = pytest.importorskip("sympy")
    d = derived("derive_rainbow")
    assert all(s.holds for s in d.identities), [s.verdict() for s in d.identities]
    i, n, k = sp.symbols("i n k", positive=True)
    free = {s.name: s for s in d["D"].free_symbols}
    assert set(free) == {"i", "n", "k"}
    D = sp.lambdify([free["i"], free["n"], free["k"]], d["D"], "numpy")
    c2 = {s.name: s for s in d["cos2_i"].free_symbols}
    cos2 = sp.lambdify([c2["n"], c2["k"]], d["cos2_i"], "numpy")
    rng = np.random.default_rng(7)
    for k_ in (0, 1, 2, 3):
        ii = rng.uniform(0, 90, 200)
        nn = rng.uniform(1.05, 2.0, 200)
        np.testing.assert_allclose(
            np.degrees(D(np.radians(ii), nn, k_)), deviation(ii, nn, k_), rtol=1e-13, atol=1e-11
        )
        if k_:
            nn = rng.uniform(1.01, k_ + 1, 200)
            got = np.cos(np.radians(rainbow_incidence(nn, k_))) ** 2
            np.testing.assert_allclose(got, cos2(nn, k_), rtol=1e-12, atol=1e-15)
    # Its numbers for n = 4/3, exact in sympy, against the numpy code.
    assert abs(float(d["bow_1"]) - rainbow_angle(4 / 3, 1)) < 1e-11
    assert abs(float(d["bow_2"]) - rainbow_angle(4 / 3, 2)) < 1e-11
    assert abs(float(d["i_1"]) - rainbow_incidence(4 / 3, 1)) < 1e-11


def test_derive_rainbow_condition_is_stationary_independently():
    # Re-derived here: differentiate D(i) symbolically and evaluate at the claimed i.
    sp = pytest.importorskip("sympy")
    i = sp.Symbol("i")
    for n_, k_ in [(sp.Rational(4, 3), 1), (sp.Rational(4, 3), 2), (sp.Rational(3, 2), 3)]:
        r = sp.asin(sp.sin(i) / n_)
        slope = sp.diff(2 * (i - r) + k_ * (sp.pi - 2 * r), i)
        i_star = sp.acos(sp.sqrt((n_**2 - 1) / (k_ * (k_ + 2))))
        assert abs(sp.N(slope.subs(i, i_star), 30)) < 1e-25


def test_derive_prism_matches_the_numpy_function():
    sp = pytest.importorskip("sympy")
    d = derived("derive_prism")
    assert all(s.holds for s in d.identities)
    free = {s.name: s for s in d["D_min"].free_symbols}
    f = sp.lambdify([free["n"], free["A"]], d["D_min"], "numpy")
    rng = np.random.default_rng(8)
    A = rng.uniform(5, 100, 300)
    n = 1 + rng.uniform(0, 1, 300) * (1 / np.sin(np.radians(A) / 2) - 1) * 0.999
    want = np.degrees(f(n, np.radians(A)))
    got = np.array([prism_min_deviation(x, a) for x, a in zip(n, A)])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-11)
    assert abs(float(d["D_min_value"]) - prism_min_deviation(1.5168, 60)) < 1e-11


# === The panel's readout and picture (pure functions), and the panel === #


def _parse(text):
    return {name: float(value) for name, value in (line.split(" = ") for line in text.splitlines())}


@pytest.mark.parametrize(
    "wavelength, k, incidence",
    [(400.0, 1, 20.0), (656.0, 2, 75.5), (700.0, 3, 5.0), (450, 1, 89.9)],
)
def test_rainbow_readout_is_snell_and_the_deviation(wavelength, k, incidence):
    from lesson import Material
    from lesson.course.rainbow_panel import rainbow_readout

    got = _parse(rainbow_readout(wavelength, k, incidence))
    assert all(np.isfinite(v) for v in got.values())
    n = float(Material.named("water").index(wavelength))
    assert abs(got["n"] - n) < 6e-5
    # Snell's law between the shown angles, to the 4 decimals shown.
    sin_r = np.sin(np.radians(incidence)) / n
    assert abs(got["r"] - np.degrees(np.arcsin(sin_r))) < 6e-5
    e = _through_circle(np.sin(np.radians(incidence)), n, k)
    theta = np.degrees(np.arccos(-e[0]))  # from the antisolar point (+x)
    assert abs(got["theta"] - theta) < 6e-5
    assert abs(np.cos(np.radians(got["theta"])) + np.cos(np.radians(got["D"]))) < 2e-6
    assert abs(got["bow"] - rainbow_angle(n, k)) < 6e-5
    assert abs(got["i bow"] - rainbow_incidence(n, k)) < 6e-5


def test_rainbow_readout_defaults_are_documented():
    from lesson.course import rainbow_panel

    doc = rainbow_panel.__doc__
    values = {kw: default for kw, _, _, default, *_ in rainbow_panel.SLIDERS}
    for line in rainbow_panel.rainbow_readout(**values).splitlines():
        assert any(x.strip().startswith(line) for x in doc.splitlines()), line
    for kw, description, kind, default, lo, hi, step in rainbow_panel.SLIDERS:
        cls = "IntSlider" if kind == "int" else "FloatSlider"
        line = re.search(
            rf'"{re.escape(description)}"\s+{cls}\s+default (\S+)\s+min (\S+)'
            rf"\s+max (\S+)\s+step (\S+)\s+-> {kw}\b",
            doc,
        )
        assert line, description
        assert [float(x) for x in line.groups()] == [default, lo, hi, step]


@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_drop_path_is_the_ray_through_the_circle(k):
    from lesson.course.rainbow_panel import drop_path

    for incidence in (10.0, 45.0, 70.0):
        points, out = drop_path(incidence, WATER, k)
        assert points.shape == (k + 2, 2)
        np.testing.assert_allclose(np.hypot(*points.T), 1, atol=1e-14)  # on the drop
        b = np.sin(np.radians(incidence))
        np.testing.assert_allclose(points[0], [-np.sqrt(1 - b * b), b], atol=1e-14)
        np.testing.assert_allclose(out, _through_circle(b, WATER, k), atol=1e-12)


def test_wavelength_rgb_runs_through_the_spectrum():
    from lesson.course.rainbow_panel import wavelength_rgb

    rgb = wavelength_rgb(np.linspace(380, 780, 81))
    assert rgb.shape == (81, 3) and rgb.min() >= 0 and rgb.max() <= 1
    red, green, blue = (wavelength_rgb(x) for x in (650.0, 530.0, 450.0))
    assert np.argmax(red) == 0 and np.argmax(green) == 1 and np.argmax(blue) == 2


def test_rainbow_panel_follows_its_sliders():
    pytest.importorskip("ipywidgets")
    pytest.importorskip("matplotlib")
    from lesson.course import rainbow_panel, widgets

    panel = rainbow_panel.rainbow_panel()
    assert "rainbow" not in widgets.PANELS  # the slot is lent only for the build
    assert [s.description for s in panel.sliders.values()] == ["wavelength", "k", "incidence"]
    drawn = []
    picture = panel._picture
    panel._picture = lambda **values: drawn.append(values) or picture(**values)
    panel.set(wavelength=430.0, k=2, incidence=71.0)
    assert drawn == [{"wavelength": 430.0, "k": 2, "incidence": 71.0}]
    want = rainbow_panel.rainbow_readout(430.0, 2, 71.0)
    assert widgets.html_text(panel.readout.value) == want


def test_rainbow_panel_without_ipywidgets(monkeypatch, capsys):
    pytest.importorskip("matplotlib")
    import sys

    from lesson.course import rainbow_panel

    monkeypatch.setitem(sys.modules, "ipywidgets", None)
    assert rainbow_panel.rainbow_panel() is None
    out = capsys.readouterr().out
    assert rainbow_panel.rainbow_readout(589.0, 1, 50.0) in out and "install ipywidgets" in out


# === Traced: rays through a drop with sampled splitting, and a glass prism === #


def _drop_fan(glass, wavelength=None, n_rays=30_000, seed=11):
    """A fan of rays along +x in the plane z = 0, at heights from 0.7 to 1 (where both
    bows' rays enter), through a unit drop, split by Fresnel's probabilities."""
    import lesson

    scene = lesson.Scene([lesson.Sphere([0, 0, 0], 1, glass=glass)])
    b = 0.7 + 0.3 * (np.arange(n_rays) + 0.5) / n_rays
    origins = np.column_stack([np.full(n_rays, -3.0), b, np.zeros(n_rays)])
    paths = scene.trace_many(
        origins, [1.0, 0.0, 0.0], max_bounces=8, fresnel="sample", seed=seed, wavelength=wavelength
    )
    return paths


def _bows(paths, rays=None):
    """(primary, secondary): the traced bows, the largest angle of the once-reflected rays
    and the smallest of the twice-reflected ones (from the antisolar point)."""
    from lesson.course.rainbow_sky import by_order
    from lesson.rainbow import antisolar_angle

    out = []
    for k, extreme in ((1, np.max), (2, np.min)):
        idx, e = by_order(paths, k)
        if rays is not None:
            keep = np.isin(idx, rays)
            idx, e = idx[keep], e[keep]
        assert len(idx) > 30, f"only {len(idx)} rays of order {k}"
        theta = antisolar_angle(e)
        assert np.all(np.isfinite(theta))
        out.append((extreme(theta), theta))
    return out


def test_traced_bows_are_the_derived_angles(each_backend):
    (primary, theta1), (secondary, theta2) = _bows(_drop_fan(WATER))
    assert abs(primary - rainbow_angle(WATER, 1)) < 0.1
    assert abs(secondary - rainbow_angle(WATER, 2)) < 0.1
    # No ray of either order lands in Alexander's dark band between the bows.
    assert np.all(theta1 <= rainbow_angle(WATER, 1) + 1e-9)
    assert np.all(theta2 >= rainbow_angle(WATER, 2) - 1e-9)
    # And each order's rays pile up at its bow (the caustic): the densest of 200 bins
    # of the primary's angles is the last one below the bow.
    counts, edges = np.histogram(theta1, bins=200, range=(rainbow_angle(WATER, 1) - 20, primary))
    assert np.argmax(counts) == len(counts) - 1


def test_traced_primary_bow_disperses_as_derived(each_backend):
    from lesson import Material

    water = Material.named("water")
    n_rays = 30_000
    wavelength = np.where(np.arange(n_rays) % 2, 700.0, 400.0)  # every other ray violet
    paths = _drop_fan(water, wavelength, n_rays)
    violet = np.flatnonzero(wavelength == 400.0)
    red = np.flatnonzero(wavelength == 700.0)
    (p400, _), (s400, _) = _bows(paths, violet)
    (p700, _), (s700, _) = _bows(paths, red)
    n400, n700 = water.index(400.0), water.index(700.0)
    derived = rainbow_angle(n700, 1) - rainbow_angle(n400, 1)
    assert derived > 1  # red outside violet, by more than a degree
    assert abs((p700 - p400) - derived) < 0.1
    # The secondary's colours are the other way round.
    assert (
        s400 > s700 and abs((s400 - s700) - (rainbow_angle(n400, 2) - rainbow_angle(n700, 2))) < 0.1
    )


@pytest.mark.parametrize("wavelength", [486.13, 587.56, 656.27])
def test_traced_prism_deviates_least_at_the_closed_form(each_backend, wavelength):
    import lesson
    from lesson import Material
    from lesson.tracer.scene import REFRACT

    shapes = pytest.importorskip("lesson.tracer.shapes", reason="no lesson.tracer.shapes yet")
    bk7 = Material.named("N-BK7")
    apex = 60.0
    scene = lesson.Scene([shapes.prism(apex, glass=bk7)])
    half = np.radians(apex) / 2
    middle = np.array([-np.sin(half) / 2, np.cos(half) / 2, 0.0])

    def traced(incidence):
        """The deviations (degrees) of rays in the principal section meeting the left face
        at its middle at these incidences (from below its normal), NaN where a ray does
        not refract out through the right face."""
        i1 = np.radians(incidence)
        v0 = np.column_stack([np.cos(i1 - half), np.sin(i1 - half), np.zeros_like(i1)])
        paths = scene.trace_many(middle - 3 * v0, v0, max_bounces=4, wavelength=wavelength)
        through = (paths.count == 2) & np.all(paths.events[:, :2] == REFRACT, axis=1)
        through &= paths.points[:, 1, 0] > 0  # out by the right face, not the base
        cos = np.sum(paths.directions[:, 1] * v0, axis=1)
        return np.where(through, np.degrees(np.arccos(np.clip(cos, -1, 1))), np.nan)

    # A coarse scan of every incidence, then a fine one (0.01 degrees) about its least.
    coarse = np.arange(0, 90, 0.5)
    D = traced(coarse)
    assert np.isfinite(D).sum() > 60
    fine = coarse[np.nanargmin(D)] + np.arange(-0.75, 0.75, 0.01)
    D = traced(fine)
    assert np.isfinite(D).all()
    n = bk7.index(wavelength)
    assert abs(D.min() - prism_min_deviation(n, apex)) < 0.01
    # The least deviation is at the symmetric passage, sin i = n sin(A / 2).
    at = fine[np.argmin(D)]
    assert abs(at - np.degrees(np.arcsin(n * np.sin(half)))) < 0.011


def test_by_order_keeps_exactly_the_rays_of_that_event_sequence():
    from lesson.course.rainbow_sky import by_order

    paths = _drop_fan(WATER, n_rays=3000)
    for k in (0, 1, 2):
        rays, exits = by_order(paths, k)
        want = ("refract",) + ("reflect",) * k + ("refract",)
        assert rays.tolist() == [i for i in range(len(paths)) if paths.path(i).events == want]
        np.testing.assert_array_equal(exits, paths.directions[rays, k + 1])
    with pytest.raises(InputError):
        by_order(paths, -1)


def test_drop_rays_fill_the_disk_and_a_prefix_is_a_smaller_draw():
    from lesson.rainbow import drop_rays

    big, small = drop_rays(50_000, seed=3), drop_rays(1_000, seed=3)
    np.testing.assert_array_equal(big[:1000], small)
    rho = np.hypot(big[:, 1], big[:, 2])
    assert rho.max() <= 1 and np.all(big[:, 0] == -2)
    # Uniform over the area: a quarter of the rays within half the radius (3 standard errors).
    assert abs(np.mean(rho < 0.5) - 0.25) < 3 * np.sqrt(0.25 * 0.75 / len(big))
