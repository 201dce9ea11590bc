"""The widget panels: pure readouts against geometry worked out by hand, and the wiring.

The readouts are checked at values other than the sliders' defaults against
closed forms (a ray at angle a onto a plane tilted by b, a vertical ray into a
unit sphere, Snell's law at the glass sphere); the panels are built in-process
and their sliders moved, which runs the same callbacks as in a notebook.
"""

import re
import sys

import numpy as np
import pytest

import lesson
from lesson.course import widgets
from lesson.tracer import exercises

NUMBER = r"-?\d+\.\d{4}"
VECTOR = rf"\({NUMBER}(, {NUMBER})+\)"


def parse(text):
    """{name: value} of the readout's "name = value" lines (values as floats or tuples)."""
    out = {}
    for line in text.splitlines():
        if " = " not in line:
            continue
        name, value = line.split(" = ", 1)
        if re.fullmatch(VECTOR, value):
            out[name] = np.array([float(x) for x in value.strip("()").split(", ")])
        elif re.fullmatch(NUMBER, value):
            out[name] = float(value)
        else:
            out[name] = value
    return out


def close(a, b):
    return np.allclose(a, b, rtol=0, atol=6e-5)  # 4 decimals, rounded


# === Pure readouts at other values === #


@pytest.mark.parametrize(
    "p0_z, angle, tilt",
    [(1.0, 60.0, 10.0), (3.3, -20.0, 25.0), (0.5, 0.0, -30.0), (2.5, 75.0, -10.0)],
)
def test_plane_readout_matches_the_closed_form(p0_z, angle, tilt):
    a, b = np.radians(angle), np.radians(tilt)
    # v0 . n = sin a sin b - cos a cos b = -cos(a + b); p0 . n = p0_z cos b.
    t = p0_z * np.cos(b) / np.cos(a + b)
    v0 = np.array([np.sin(a), 0, -np.cos(a)])
    n = np.array([np.sin(b), 0, np.cos(b)])
    r = parse(widgets.plane_readout(p0_z, angle, tilt))
    assert close(r["t"], t)
    assert close(r["p1"], [0, 0, p0_z] + t * v0)
    assert close(r["v1"], v0 + 2 * np.cos(a + b) * n)
    assert close(r["v0 . n"], -np.cos(a + b))


def test_plane_readout_miss():
    text = widgets.plane_readout(2.0, 80.0, 30.0)  # a + b > 90 degrees: the ray climbs away
    assert text.splitlines()[0] == "miss: the ray does not meet the plane"
    assert close(parse(text)["v0 . n"], -np.cos(np.radians(110)))


@pytest.mark.parametrize("offset, p0_z", [(-0.8, -2.0), (0.3, -1.5), (0.6, 0.1), (0.0, -0.5)])
def test_sphere_readout_matches_the_closed_form(offset, p0_z):
    h = np.sqrt(1 - offset**2)  # the ray x = offset meets the unit sphere at z = -h and z = +h
    inside = offset**2 + p0_z**2 < 1
    z = h if inside else -h
    r = parse(widgets.sphere_readout(offset, p0_z))
    assert r["start"] == ("inside" if inside else "outside")
    assert close(r["t"], z - p0_z)
    assert close(r["p1"], [offset, 0, z])
    n = np.array([offset, 0, z]) * (-1 if inside else 1)
    assert close(r["n"], n)
    assert close(r["v1"], np.array([0, 0, 1]) - 2 * n[2] * n)


def test_sphere_readout_miss_and_behind():
    assert "miss" in widgets.sphere_readout(1.1, -3.0)
    assert "miss" in widgets.sphere_readout(0.5, 2.0)  # the sphere is behind the ray


@pytest.mark.parametrize("p0_x, p0_y", [(4.0, 3.0), (2.5, 1.5), (3.0, 4.0)])
def test_triangle_readout_barycentric(p0_x, p0_y):
    q1, q2, q3 = (np.array(q, float) for q in widgets.TRIANGLE)
    r = parse(widgets.triangle_readout(p0_x, p0_y))
    t2, t3 = r["(t2, t3)"]
    # t2, t3 are rounded to 4 decimals and multiplied by edges about 5 long.
    assert np.allclose(q1 + t2 * (q2 - q1) + t3 * (q3 - q1), r["p1"], rtol=0, atol=6e-4)
    assert close(r["p1"][:2], [p0_x, p0_y])
    assert close(r["t"], 5 - r["p1"][2])


def test_triangle_readout_miss():
    assert widgets.triangle_readout(0.5, 5.0) == "miss: the ray does not meet the triangle"


PUBLISHED = list(zip(exercises.PUBLISHED_POINTS, exercises.PUBLISHED_DIRECTIONS))


@pytest.mark.parametrize("bounce", [1, 2, 3])
def test_triangles_readout_is_the_published_table(bounce):
    r = parse(widgets.triangles_readout(bounce))
    assert r["bounce"] == str(bounce)
    assert r["triangle"] == str(exercises.PUBLISHED_TRIANGLES[bounce - 1])
    point, direction = PUBLISHED[bounce - 1]
    assert np.array_equal(r[f"p{bounce}"], point)
    assert np.array_equal(r[f"v{bounce}"], direction)


def test_triangles_readout_start_and_range():
    r = parse(widgets.triangles_readout(0))
    assert np.array_equal(r["p0"], [1, 0, -2])
    assert close(r["v0"], np.array([1, 1, 5]) / np.sqrt(27))
    with pytest.raises(ValueError):
        widgets.triangles_readout(5)


@pytest.mark.parametrize("index, impact", [(1.33, 0.9), (2.0, 0.3), (1.7, 0.0), (1.05, 0.75)])
def test_glass_readout_obeys_snell_at_both_surfaces(index, impact):
    r = parse(widgets.glass_readout(index, impact))
    assert r["event 1"] == "refract" and r["event 2"] == "refract"
    v0 = np.array([1.0, 0, 0])
    p1, v1, p2, v2 = r["p1"], r["v1"], r["p2"], r["v2"]
    assert close(p1, [-np.sqrt(1 - impact**2), impact, 0])
    assert close(r["t"], 3 - np.sqrt(1 - impact**2))
    # sin of the angle to the normal (the unit sphere's normal at p is p).
    sin = lambda v, n: np.linalg.norm(np.cross(v, n))  # noqa: E731
    assert abs(sin(v0, p1) - index * sin(v1, p1)) < 3e-4
    assert abs(index * sin(v1, p2) - sin(v2, p2)) < 3e-4
    assert close(np.linalg.norm(p2), 1.0)
    cos_i = np.sqrt(1 - impact**2)
    assert close(r["R fresnel"], lesson.fresnel(cos_i, 1.0, index))
    assert close(r["R schlick"], lesson.schlick(cos_i, 1.0, index))


def test_glass_readout_total_internal_reflection_in_a_bubble():
    r = parse(widgets.glass_readout(0.6, 0.8))  # sin_t = 0.8 / 0.6 > 1
    assert r["event 1"] == "tir" and "event 2" not in r
    assert r["R fresnel"] == 1.0 and r["R schlick"] == 1.0
    p1 = r["p1"]
    assert close(r["v1"], np.array([1.0, 0, 0]) - 2 * p1[0] * p1)  # the mirror direction


@pytest.mark.parametrize(
    "v0_x, v0_y, max_bounces",
    [(-0.05, -0.13, 20), (-0.059, -0.1293, 30), (0.3, 0.3, 10), (-0.1148, -0.0268, 4)],
)
def test_spheres_readout_counts(v0_x, v0_y, max_bounces):
    scene, p0, _, _ = widgets.spheres_scene()
    path = scene.trace(p0, [v0_x, v0_y, -1], max_bounces=max_bounces)
    r = parse(widgets.spheres_readout(v0_x, v0_y, max_bounces))
    assert r["bounces"] == str(len(path)) and len(path) <= max_bounces
    counts = [int(r[f"sphere {k}"]) for k in (1, 2, 3)]
    assert sum(counts) == len(path)
    if len(path):
        assert close(np.linalg.norm(r["p1"] - scene.objects[path.hits[0]].center), 1.0)


def test_search_aim_finds_an_aim_that_hits_every_sphere_often():
    scene, p0, _, _ = widgets.spheres_scene()
    x, y, counts = widgets.search_aim(scene, p0)
    assert min(counts) >= 3
    path = scene.trace(p0, [x, y, -1.0])
    assert widgets.bounce_counts(path, 3) == counts
    assert round(x, 4) == x and round(y, 4) == y  # on the sliders' grid


# === The documentation at the top of lesson/course/widgets.py matches the sliders === #


def test_module_docstring_documents_every_slider():
    doc = widgets.__doc__
    for name, (specs, readout, _) in widgets.PANELS.items():
        # The panel's own section: from its name to the next panel's.
        section = re.search(rf"^{name}_panel\(\).*?(?=^\w+_panel\(\)|\Z)", doc, re.M | re.S)
        assert section, name
        section = section.group(0)
        assert f"readout: {readout.__name__}(" in section
        for kw, description, kind, default, lo, hi, step in specs:
            cls = "IntSlider" if kind == "int" else "FloatSlider"
            line = re.search(
                rf'"{re.escape(description)}"\s+{cls}\s+default (\S+)\s+min (\S+)'
                rf"\s+max (\S+)\s+step (\S+)\s+-> {kw}\b",
                section,
            )
            assert line, (name, description)
            assert [float(x) for x in line.groups()] == [default, lo, hi, step]


def test_documented_examples_are_the_readouts_at_the_defaults():
    # Each panel's section shows its readout at the slider defaults (lines may
    # carry a comment after the value).
    doc = widgets.__doc__
    for name, (_, readout, _) in widgets.PANELS.items():
        section = re.search(rf"^{name}_panel\(\).*?(?=^\w+_panel\(\)|\Z)", doc, re.M | re.S)
        shown = [x.strip() for x in section.group(0).splitlines()]
        for line in readout(**widgets.defaults(name)).splitlines():
            assert any(x == line or x.startswith(line + " ") for x in shown), (name, line)


# === The panels (ipywidgets in-process) === #

ipywidgets = pytest.importorskip("ipywidgets")


def test_panel_structure():
    panel = widgets.plane_panel()
    assert isinstance(panel.widget, ipywidgets.VBox)
    assert [s.description for s in panel.sliders.values()] == ["p0 z", "angle", "tilt"]
    assert all(isinstance(s, ipywidgets.FloatSlider) for s in panel.sliders.values())
    assert "lesson-readout" in panel.readout._dom_classes
    assert isinstance(panel.readout, ipywidgets.HTML)
    assert isinstance(panel.output, ipywidgets.Output)
    assert panel.readout.value == widgets.readout_html(widgets.plane_readout(2.0, 45.0, 0.0))
    assert "t = 2.8284" in panel.readout.value


@pytest.mark.parametrize(
    "name, moves",
    [
        ("plane", {"angle": 30.0, "tilt": -12.0}),
        ("sphere", {"offset": -0.35, "p0_z": 0.4}),
        ("triangle", {"p0_x": 4.2}),
        ("triangles", {"bounce": 2}),
        ("glass", {"index": 1.8, "impact": 0.95}),
        ("spheres", {"v0_x": -0.05, "max_bounces": 12}),
        ("triangles_view", {"azimuth": 30.0, "distance": 9.0}),
        ("glass_view", {"elevation": 40.0}),
        ("spheres_view", {"azimuth": 100.0, "elevation": 60.0, "distance": 5.0}),
    ],
)
def test_moving_a_slider_recomputes_readout_and_picture(name, moves):
    panel = getattr(widgets, f"{name}_panel")()
    drawn = []
    picture = panel._picture
    panel._picture = lambda **values: drawn.append(values) or picture(**values)
    for kw, value in moves.items():
        panel.sliders[kw].value = value
    values = {**widgets.defaults(name), **moves}
    assert drawn[-1] == values and len(drawn) == len(moves)
    readout = widgets.PANELS[name][1]
    assert panel.readout.value == widgets.readout_html(readout(**values))


def test_search_button_moves_the_aim_sliders_and_redraws_once():
    panel = widgets.spheres_panel()
    drawn = []
    picture = panel._picture
    panel._picture = lambda **values: drawn.append(values) or picture(**values)
    panel.sliders["max_bounces"].value = 40
    panel.buttons[0].click()
    scene, p0, _, _ = widgets.spheres_scene()
    x, y, counts = widgets.search_aim(scene, p0, max_bounces=40)
    assert (panel.sliders["v0_x"].value, panel.sliders["v0_y"].value) == (x, y)
    assert len(drawn) == 2  # the max_bounces move, then one redraw for both aim sliders
    assert parse(widgets.html_text(panel.readout.value))["sphere 1"] == str(counts[0])


def test_panels_fall_back_to_a_static_picture_without_ipywidgets(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ipywidgets", None)  # import ipywidgets now fails
    assert not widgets.have_ipywidgets()
    assert widgets.glass_panel() is None
    out = capsys.readouterr().out
    assert widgets.glass_readout(**widgets.defaults("glass")) in out
    assert "install ipywidgets" in out


def test_panel_in_a_kernel_draws_into_its_output_and_follows_the_slider():
    # A real kernel, as in the notebook: the inline picture lands in the Output
    # widget (nbclient records the widget state), the readout follows the slider.
    nbclient = pytest.importorskip("nbclient")
    from nbformat.v4 import new_code_cell, new_notebook

    nb = new_notebook(
        cells=[
            new_code_cell(
                "%matplotlib inline\nfrom lesson.course import widgets\n"
                "panel = widgets.glass_panel()\npanel"
            ),
            new_code_cell(
                "panel.set(index=1.8, impact=0.95)\nprint(widgets.html_text(panel.readout.value))"
            ),
        ]
    )
    nbclient.NotebookClient(nb, timeout=60, kernel_name="python3").execute()
    state = nb.metadata.widgets["application/vnd.jupyter.widget-state+json"]["state"]
    outputs = [m["state"]["outputs"] for m in state.values() if m["model_name"] == "OutputModel"]
    assert len(outputs) == 1 and any("image/png" in o.get("data", {}) for o in outputs[0])
    readouts = [
        m["state"]
        for m in state.values()
        if m["model_name"] == "HTMLModel" and "lesson-readout" in m["state"]["_dom_classes"]
    ]
    assert len(readouts) == 1
    expected = widgets.glass_readout(1.8, 0.95)
    assert widgets.html_text(readouts[0]["value"]) == expected
    assert "".join(nb.cells[1].outputs[0]["text"]) == expected + "\n"


def test_orbit_panels_redraw_while_the_slider_moves():
    panel = widgets.spheres_view_panel()
    assert all(s.continuous_update for s in panel.sliders.values())
    assert not any(s.continuous_update for s in widgets.plane_panel().sliders.values())
    before = widgets.spheres_view_picture(**widgets.defaults("spheres_view"))
    assert before[:8] == b"\x89PNG\r\n\x1a\n"
    assert widgets.spheres_view_picture(azimuth=0.0, elevation=15.0, distance=8.9) != before
