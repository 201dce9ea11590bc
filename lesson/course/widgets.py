"""Interactive panels for the course notebooks: sliders, a 3-D picture, the numbers.

Every panel is a thin shell around pure functions. A `*_readout(...)` function
turns the slider values into the text shown under the picture, a
`lesson.course.plotting` function draws the picture, and the panel's callback only
reads the sliders, calls both and puts the results on the page. The tests call
the pure functions with values other than the defaults; a browser test can
compute the numbers it expects to see from the same functions.

What a panel is made of (the same in every panel)
-------------------------------------------------
- sliders: `ipywidgets.FloatSlider` / `IntSlider`, each with the `description`
  listed below (a button where listed);
- the picture: a matplotlib figure drawn with the inline backend into an
  `ipywidgets.Output`, so every redraw replaces the `.widget-output img`;
- the readout: an `ipywidgets.HTML` with CSS class `lesson-readout`, whose value
  is ``<pre class="lesson-readout-text" style=...>`` + the readout text + ``</pre>``
  (the style keeps it monospace in Voila, whose page styles <pre> otherwise);
  the text is plain lines ``name = value``, numbers to 4 decimals, vectors as
  ``(x, y, z)``, e.g. ``t = 2.8284``. Its innerText equals the string the
  readout function returns.

Without ipywidgets installed a panel function draws the static picture for the
default values, prints the readout and returns None.

The panels
----------
Angles are in degrees. A slider's keyword is the readout function's argument.

plane_panel()        notebook 01_ray_plane
    "p0 z"   FloatSlider  default 2.0   min 0.5    max 4.0   step 0.1   -> p0_z
    "angle"  FloatSlider  default 45.0  min -80.0  max 80.0  step 1.0   -> angle
    "tilt"   FloatSlider  default 0.0   min -30.0  max 30.0  step 1.0   -> tilt
    readout: plane_readout(p0_z, angle, tilt), the ray from p0 = (0, 0, p0_z)
    along v0 = (sin angle, 0, -cos angle) and the plane through the origin with
    normal n = (sin tilt, 0, cos tilt):
        t = 2.8284
        p1 = (2.0000, 0.0000, 0.0000)
        v1 = (0.7071, 0.0000, 0.7071)
        v0 . n = -0.7071
    or, when the ray misses, "miss: the ray does not meet the plane" and the
    v0 . n line.

sphere_panel()       notebook 02_ray_sphere
    "offset" FloatSlider  default 0.5   min -1.2   max 1.2   step 0.05  -> offset
    "p0 z"   FloatSlider  default -3.0  min -3.0   max 3.0   step 0.1   -> p0_z
    readout: sphere_readout(offset, p0_z), the ray from p0 = (offset, 0, p0_z)
    along v0 = (0, 0, 1) and the unit sphere about the origin:
        start = outside            (or inside)
        t = 2.1340
        p1 = (0.5000, 0.0000, -0.8660)
        n = (0.5000, 0.0000, -0.8660)
        v1 = (0.8660, 0.0000, -0.5000)
    or "start = ..." and "miss: the ray does not meet the sphere".

triangle_panel()     notebook 03_ray_triangle
    "p0 x"   FloatSlider  default 3.0   min 0.0    max 6.0   step 0.05  -> p0_x
    "p0 y"   FloatSlider  default 2.0   min -1.0   max 6.0   step 0.05  -> p0_y
    readout: triangle_readout(p0_x, p0_y), the ray from p0 = (p0_x, p0_y, 5)
    along v0 = (0, 0, -1) and exercise 4's first triangle (1, 0, 0), (5, 2, 3),
    (3, 5, 3):
        t = 3.1250
        p1 = (3.0000, 2.0000, 1.8750)
        v1 = (-0.7721, -0.5147, 0.3727)
        (t2, t3) = (0.3750, 0.2500)
    or "miss: the ray does not meet the triangle".

triangles_panel()    notebook 04_two_triangles
    "bounce" IntSlider    default 4     min 0      max 4     step 1     -> bounce
    readout: triangles_readout(bounce), exercise 4's ray (p0 = (1, 0, -2),
    v0 = (1, 1, 5)) and its two triangles; the picture shows the path up to
    that bounce. bounce = 0 gives the start:
        bounce = 0
        p0 = (1.0000, 0.0000, -2.0000)
        v0 = (0.1925, 0.1925, 0.9623)
    bounce = k >= 1 gives the k-th reflection (k = 4 shown):
        bounce = 4
        triangle = 2
        p4 = (4.9030, 2.4066, 1.7942)
        v4 = (0.5698, 0.1123, 0.8140)

glass_panel()        notebook 05_glass_sphere
    "index"  FloatSlider  default 1.5   min 0.5    max 2.5   step 0.01  -> index
    "impact" FloatSlider  default 0.5   min 0.0    max 0.99  step 0.01  -> impact
    readout: glass_readout(index, impact), the ray from p0 = (-3, impact, 0)
    along v0 = (1, 0, 0) into the unit sphere about the origin, of refractive
    index `index` inside and 1 outside (index < 1 is a bubble of air in a
    denser medium, where total internal reflection happens on the way in):
        t = 2.1340
        event 1 = refract          (or tir)
        p1 = (-0.8660, 0.5000, 0.0000)
        v1 = (0.9832, -0.1827, 0.0000)
        event 2 = refract          (lines for event 2 only if the ray entered)
        p2 = (0.9878, 0.1554, 0.0000)
        v2 = (0.9332, -0.3593, 0.0000)
        R fresnel = 0.0415
        R schlick = 0.0400
    R is the reflectance at the first surface (exact Fresnel and Schlick);
    the picture also plots both against cos_i and their difference.

spheres_panel()      notebook 06_many_spheres
    "v0 x"        FloatSlider  default -0.1148  min -0.4  max 0.4  step 0.0001 -> v0_x
    "v0 y"        FloatSlider  default -0.0268  min -0.4  max 0.4  step 0.0001 -> v0_y
    "max bounces" IntSlider    default 30       min 1     max 60   step 1      -> max_bounces
    "search"      Button: runs search_aim() on the scene and moves the two
                  v0 sliders to the aim it finds
    readout: spheres_readout(v0_x, v0_y, max_bounces), the scene of
    examples/exercise6.json (three mirror spheres of radius 1, 0.2 apart)
    with its p0 = (1.1, 0.635, 4.0) and v0 = (v0_x, v0_y, -1):
        bounces = 9
        sphere 1 = 3
        sphere 2 = 3
        sphere 3 = 3
        p1 = (0.6952, 0.5405, 0.4739)    the first hit, the direction leaving it
        v1 = (0.6705, 0.5833, -0.4583)
        p9 = (1.2409, 0.2739, -0.0706)   the last hit (k = bounces), when k > 1
        v9 = (-0.7472, 0.6140, -0.2544)
    or "bounces = 0" and the per-sphere zeros when the ray misses.
"""

import html
import re
from importlib.resources import files

import numpy as np

from ..hit import fmt, fmt_number

# === Pure functions: slider values in, readout text out === #


def _lines(**values):
    return "\n".join(f"{k} = {v}" for k, v in values.items())


def _deg(x):
    return np.radians(float(x))


def plane_rays(p0_z, angle, tilt):
    """The plane panel's p0, v0 and n for its slider values (angles in degrees).

    >>> [v.round(4).tolist() for v in plane_rays(2.0, 45.0, 0.0)]
    [[0.0, 0.0, 2.0], [0.7071, 0.0, -0.7071], [0.0, 0.0, 1.0]]
    """
    a, b = _deg(angle), _deg(tilt)
    return (np.array([0.0, 0.0, float(p0_z)]), np.array([np.sin(a), 0.0, -np.cos(a)]),
            np.array([np.sin(b), 0.0, np.cos(b)]))


def plane_readout(p0_z, angle, tilt):
    """The plane panel's numbers: t, p1, v1 and v0 . n.

    >>> print(plane_readout(2.0, 45.0, 0.0))
    t = 2.8284
    p1 = (2.0000, 0.0000, 0.0000)
    v1 = (0.7071, 0.0000, 0.7071)
    v0 . n = -0.7071
    """
    from ..plane import intersect_plane

    p0, v0, n = plane_rays(p0_z, angle, tilt)
    hit = intersect_plane(p0, v0, n)
    cos = fmt_number(v0 @ n)
    if hit is None:
        return "miss: the ray does not meet the plane\n" + _lines(**{"v0 . n": cos})
    return _lines(t=fmt_number(hit.t), p1=fmt(hit.point), v1=fmt(hit.direction),
                  **{"v0 . n": cos})


def sphere_rays(offset, p0_z):
    """The sphere panel's p0 and v0: from (offset, 0, p0_z) along +z."""
    return np.array([float(offset), 0.0, float(p0_z)]), np.array([0.0, 0.0, 1.0])


def sphere_readout(offset, p0_z):
    """The sphere panel's numbers: where the ray starts, t, p1, the normal n and v1.

    >>> print(sphere_readout(0.5, -3.0))
    start = outside
    t = 2.1340
    p1 = (0.5000, 0.0000, -0.8660)
    n = (0.5000, 0.0000, -0.8660)
    v1 = (0.8660, 0.0000, -0.5000)
    """
    from ..sphere import intersect_sphere

    p0, v0 = sphere_rays(offset, p0_z)
    start = "inside" if p0 @ p0 < 1 else "outside"
    hit = intersect_sphere(p0, v0, 1.0)
    if hit is None:
        return _lines(start=start) + "\nmiss: the ray does not meet the sphere"
    return _lines(start=start, t=fmt_number(hit.t), p1=fmt(hit.point), n=fmt(hit.normal),
                  v1=fmt(hit.direction))


TRIANGLE = ((1, 0, 0), (5, 2, 3), (3, 5, 3))  # exercise 4's first triangle


def triangle_rays(p0_x, p0_y):
    """The triangle panel's p0 and v0: from (p0_x, p0_y, 5) straight down."""
    return np.array([float(p0_x), float(p0_y), 5.0]), np.array([0.0, 0.0, -1.0])


def triangle_readout(p0_x, p0_y):
    """The triangle panel's numbers: t, p1, v1 and the exercise's (t2, t3).

    >>> print(triangle_readout(1.0, 0.0))
    t = 5.0000
    p1 = (1.0000, 0.0000, 0.0000)
    v1 = (-0.7721, -0.5147, 0.3727)
    (t2, t3) = (0.0000, 0.0000)
    """
    from ..triangle import intersect_triangle

    hit = intersect_triangle(*triangle_rays(p0_x, p0_y), *TRIANGLE)
    if hit is None:
        return "miss: the ray does not meet the triangle"
    return _lines(t=fmt_number(hit.t), p1=fmt(hit.point), v1=fmt(hit.direction),
                  **{"(t2, t3)": fmt(hit.barycentric)})


# Exercise 4, as the sheet gives it.
TRIANGLES = (((1, 0, 0), (5, 2, 3), (3, 5, 3)), ((2, 1, 0), (7, 1, 2), (5, 5, 3)))
TRIANGLES_P0, TRIANGLES_V0 = (1, 0, -2), (1, 1, 5)


def triangles_path():
    """Exercise 4's path: `lesson.Scene.trace` of its ray among its two triangles."""
    from ..tracer.scene import Scene
    from ..tracer.surfaces import Triangle

    return Scene([Triangle(*q) for q in TRIANGLES]).trace(TRIANGLES_P0, TRIANGLES_V0)


def triangles_readout(bounce):
    """The two-triangles panel's numbers at bounce k: the triangle, p_k and v_k.

    >>> print(triangles_readout(1))
    bounce = 1
    triangle = 1
    p1 = (1.4923, 0.4923, 0.4615)
    v1 = (0.7961, 0.5949, -0.1109)
    """
    path = triangles_path()
    k = int(bounce)
    if not 0 <= k <= len(path):
        raise ValueError(f"bounce must be between 0 and {len(path)}, got {bounce!r}")
    if k == 0:
        return _lines(bounce=0, p0=fmt(path.p0), v0=fmt(path.v0))
    return _lines(bounce=k, triangle=int(path.hits[k - 1]) + 1,
                  **{f"p{k}": fmt(path.points[k - 1]), f"v{k}": fmt(path.directions[k - 1])})


def glass_rays(impact):
    """The glass panel's p0 and v0: from (-3, impact, 0) along +x."""
    return np.array([-3.0, float(impact), 0.0]), np.array([1.0, 0.0, 0.0])


def glass_path(index, impact):
    """The glass panel's ray through a unit glass sphere of the given index (<= 2 events)."""
    from ..tracer.scene import Scene
    from ..tracer.surfaces import Sphere

    return Scene([Sphere([0, 0, 0], 1, glass=index)]).trace(*glass_rays(impact), max_bounces=2)


def glass_readout(index, impact):
    """The glass panel's numbers: t, both refractions (or the reflection), R exact and Schlick.

    >>> print(glass_readout(1.5, 0.5))
    t = 2.1340
    event 1 = refract
    p1 = (-0.8660, 0.5000, 0.0000)
    v1 = (0.9832, -0.1827, 0.0000)
    event 2 = refract
    p2 = (0.9878, 0.1554, 0.0000)
    v2 = (0.9332, -0.3593, 0.0000)
    R fresnel = 0.0415
    R schlick = 0.0400
    """
    from ..reflectance import fresnel, schlick

    p0, v0 = glass_rays(impact)
    path = glass_path(index, impact)
    if len(path) == 0:
        return "miss: the ray does not meet the sphere"
    lines = [f"t = {fmt_number(np.linalg.norm(path.points[0] - p0))}"]
    for k in range(len(path)):
        lines += [f"event {k + 1} = {path.events[k]}", f"p{k + 1} = {fmt(path.points[k])}",
                  f"v{k + 1} = {fmt(path.directions[k])}"]
    cos_i = float(np.clip(-v0 @ path.points[0], 0, 1))  # the unit sphere's normal is p1
    lines += [f"R fresnel = {fmt_number(fresnel(cos_i, 1.0, index))}",
              f"R schlick = {fmt_number(schlick(cos_i, 1.0, index))}"]
    return "\n".join(lines)


def spheres_scene():
    """Exercise 6's scene file, shipped as examples/exercise6.json: (scene, p0, v0, max_bounces)."""
    from ..tracer.scenefile import load_scene

    return load_scene(files("lesson") / "examples" / "exercise6.json")


def bounce_counts(path, n_objects):
    """How many times `path` met each of `n_objects` objects, as a list.

    >>> from lesson import Scene, Sphere
    >>> path = Scene([Sphere([0, 0, 0], 1), Sphere([3, 0, 0], 1)]).trace([1.5, 0.5, 0], [1, 0, 0])
    >>> bounce_counts(path, 2)
    [0, 1]
    """
    return np.bincount(np.asarray(path.hits, dtype=int), minlength=n_objects).tolist()


def spheres_readout(v0_x, v0_y, max_bounces):
    """The many-spheres panel's numbers: bounces in all and per sphere, first and last hit.

    >>> print(spheres_readout(-0.1148, -0.0268, 30).split("\\n")[:4])
    ['bounces = 9', 'sphere 1 = 3', 'sphere 2 = 3', 'sphere 3 = 3']
    """
    scene, p0, _, _ = spheres_scene()
    path = scene.trace(p0, [float(v0_x), float(v0_y), -1.0], max_bounces=int(max_bounces))
    k = len(path)
    counts = bounce_counts(path, len(scene.objects))
    lines = [f"bounces = {k}"] + [f"sphere {j + 1} = {c}" for j, c in enumerate(counts)]
    for i in sorted({1, k}) if k else ():
        lines += [f"p{i} = {fmt(path.points[i - 1])}", f"v{i} = {fmt(path.directions[i - 1])}"]
    return "\n".join(lines)


def search_aim(scene, p0, span=0.4, max_bounces=30, coarse=121, fine=41):
    """An aim v0 = (x, y, -1) from p0 that bounces off every object of `scene` most often.

    A search over directions: trace a coarse grid of aims x, y in [-span, span]
    with `Scene.trace_many`, keep the aim whose weakest object is hit most often
    (ties: most bounces in all), then search a fine grid around it, at the
    slider's resolution of 1e-4. Returns (x, y, counts), counts per object, the
    aim rounded to 4 decimals and traced again at that value.

    >>> from lesson import Scene, Sphere
    >>> scene = Scene([Sphere([-1.05, 0, 0], 1), Sphere([1.05, 0, 0], 1)])
    >>> x, y, counts = search_aim(scene, [0, 0.3, 3], coarse=41, fine=11)
    >>> min(counts) >= 2
    True
    """
    from ..tracer.scene import Scene  # noqa: F401  (scene is one already; kept for the doctest)

    p0 = np.asarray(p0, dtype=float)
    n = len(scene.objects)

    def best(xs, ys):
        gx, gy = np.meshgrid(xs, ys)
        aims = np.stack([gx.ravel(), gy.ravel(), -np.ones(gx.size)], axis=-1)
        paths = scene.trace_many(p0, aims, max_bounces=max_bounces)
        hits = np.where(paths.hits >= 0, paths.hits, n)
        counts = np.stack([(hits == j).sum(axis=1) for j in range(n)], axis=1)
        score = counts.min(axis=1) * (max_bounces + 1) + paths.count
        k = int(np.argmax(score))
        return aims[k, 0], aims[k, 1]

    x, y = best(np.linspace(-span, span, coarse), np.linspace(-span, span, coarse))
    step = 2 * span / (coarse - 1)
    x, y = best(np.linspace(x - step, x + step, fine), np.linspace(y - step, y + step, fine))
    x, y = round(float(x), 4), round(float(y), 4)
    path = scene.trace(p0, [x, y, -1.0], max_bounces=max_bounces)
    return x, y, bounce_counts(path, n)


# === Pictures for the slider values (the plotting module does the drawing) === #


def plane_picture(p0_z, angle, tilt):
    from .plotting import plane_figure

    return plane_figure(*plane_rays(p0_z, angle, tilt))


def sphere_picture(offset, p0_z):
    from .plotting import sphere_figure

    return sphere_figure(*sphere_rays(offset, p0_z))


def triangle_picture(p0_x, p0_y):
    from .plotting import triangle_figure

    return triangle_figure(*triangle_rays(p0_x, p0_y), *TRIANGLE)


def triangles_picture(bounce):
    from .plotting import triangles_figure

    return triangles_figure(bounce)


def glass_picture(index, impact):
    from .plotting import glass_figure

    return glass_figure(index, impact)


def spheres_picture(v0_x, v0_y, max_bounces):
    from .plotting import spheres_figure

    return spheres_figure(v0_x, v0_y, max_bounces)


# === The panels: sliders, an Output for the picture, an HTML readout === #

# (keyword, description, kind, default, min, max, step), as documented above.
PANELS = {
    "plane": ([("p0_z", "p0 z", "float", 2.0, 0.5, 4.0, 0.1),
               ("angle", "angle", "float", 45.0, -80.0, 80.0, 1.0),
               ("tilt", "tilt", "float", 0.0, -30.0, 30.0, 1.0)],
              plane_readout, plane_picture),
    "sphere": ([("offset", "offset", "float", 0.5, -1.2, 1.2, 0.05),
                ("p0_z", "p0 z", "float", -3.0, -3.0, 3.0, 0.1)],
               sphere_readout, sphere_picture),
    "triangle": ([("p0_x", "p0 x", "float", 3.0, 0.0, 6.0, 0.05),
                  ("p0_y", "p0 y", "float", 2.0, -1.0, 6.0, 0.05)],
                 triangle_readout, triangle_picture),
    "triangles": ([("bounce", "bounce", "int", 4, 0, 4, 1)],
                  triangles_readout, triangles_picture),
    "glass": ([("index", "index", "float", 1.5, 0.5, 2.5, 0.01),
               ("impact", "impact", "float", 0.5, 0.0, 0.99, 0.01)],
              glass_readout, glass_picture),
    "spheres": ([("v0_x", "v0 x", "float", -0.1148, -0.4, 0.4, 0.0001),
                 ("v0_y", "v0 y", "float", -0.0268, -0.4, 0.4, 0.0001),
                 ("max_bounces", "max bounces", "int", 30, 1, 60, 1)],
                spheres_readout, spheres_picture),
}


# Voila's page styles <pre> in a proportional font: ask for the code font.
_MONOSPACE = 'style="font-family: var(--jp-code-font-family, monospace)"'


def readout_html(text):
    """The readout widget's value for `text`: the lines, escaped, in a <pre>.

    >>> readout_html("t = 1.0000")
    '<pre class="lesson-readout-text" style="font-family: var(--jp-code-font-family, monospace)">t = 1.0000</pre>'
    """
    return f'<pre class="lesson-readout-text" {_MONOSPACE}>{html.escape(text)}</pre>'


def html_text(value):
    """The readout text inside a readout widget's value (the inverse of `readout_html`).

    >>> html_text(readout_html("R < 1"))
    'R < 1'
    """
    inner = re.sub(r"^<pre[^>]*>|</pre>$", "", value)
    return html.unescape(inner)


def defaults(name):
    """The slider defaults of panel `name` as keyword arguments.

    >>> defaults("plane")
    {'p0_z': 2.0, 'angle': 45.0, 'tilt': 0.0}
    """
    return {kw: default for kw, _, _, default, *_ in PANELS[name][0]}


def have_ipywidgets():
    """True when ipywidgets can be imported (the panels fall back to a static picture)."""
    try:
        import ipywidgets  # noqa: F401
    except ImportError:
        return False
    return True


def png(fig):
    """A Figure as PNG bytes (what the inline backend shows), at the inline backend's dpi."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=72)
    return buf.getvalue()


class Panel:
    """Sliders, a picture and a readout wired to one readout and one picture function.

    `sliders` maps each keyword to its slider, `output` is the picture's
    ipywidgets.Output, `readout` the HTML readout and `widget` the VBox that
    the notebook shows. `update()` redraws from the sliders' current values.
    """

    def __init__(self, name, buttons=()):
        import ipywidgets

        specs, self._readout, self._picture = PANELS[name]
        self.name = name
        self.sliders = {}
        for kw, description, kind, default, lo, hi, step in specs:
            cls = ipywidgets.IntSlider if kind == "int" else ipywidgets.FloatSlider
            extra = {} if kind == "int" else {"readout_format": ".4f" if step < 0.01 else ".2f"}
            self.sliders[kw] = cls(value=default, min=lo, max=hi, step=step,
                                   description=description, continuous_update=False,
                                   style={"description_width": "initial"}, **extra)
        self.output = ipywidgets.Output()
        self.readout = ipywidgets.HTML()
        self.readout.add_class("lesson-readout")
        self.buttons = list(buttons)
        self.widget = ipywidgets.VBox([*self.sliders.values(), *self.buttons, self.output,
                                       self.readout])
        self._holding = False
        for s in self.sliders.values():
            s.observe(self._changed, names="value")
        self.update()

    def values(self):
        return {kw: s.value for kw, s in self.sliders.items()}

    def _changed(self, change):
        if not self._holding:
            self.update()

    def set(self, **values):
        """Move several sliders at once, then redraw once."""
        self._holding = True
        try:
            for kw, value in values.items():
                self.sliders[kw].value = value
        finally:
            self._holding = False
        self.update()

    def update(self):
        """Recompute the readout and redraw the picture from the sliders."""
        from IPython.display import Image, display

        values = self.values()
        self.readout.value = readout_html(self._readout(**values))
        fig = self._picture(**values)
        with self.output:
            self.output.clear_output(wait=True)
            display(Image(png(fig)))

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)


def _static(name):
    """The fallback without ipywidgets: the picture and the numbers for the defaults."""
    from IPython.display import Image, display

    _, readout, picture = PANELS[name]
    values = defaults(name)
    display(Image(png(picture(**values))))
    print(readout(**values))
    print("(install ipywidgets for sliders: python -m pip install ipywidgets)")


def _panel(name, buttons=None):
    if not have_ipywidgets():
        return _static(name)
    return Panel(name, buttons() if buttons else ())


def plane_panel():
    """Notebook 01: move the start, the aim and the tilt of the plane."""
    return _panel("plane")


def sphere_panel():
    """Notebook 02: move the ray sideways (offset) and along its line (p0 z, inside or out)."""
    return _panel("sphere")


def triangle_panel():
    """Notebook 03: move the ray over the triangle, across its edges."""
    return _panel("triangle")


def triangles_panel():
    """Notebook 04: step through exercise 4's bounces."""
    return _panel("triangles")


def glass_panel():
    """Notebook 05: change the index of refraction and the impact parameter."""
    return _panel("glass")


def spheres_panel():
    """Notebook 06: aim the ray, cap the bounces, or let `search_aim` find an aim."""
    if not have_ipywidgets():
        return _static("spheres")
    import ipywidgets

    button = ipywidgets.Button(description="search")
    panel = Panel("spheres", [button])
    button.on_click(lambda _: search_into(panel))
    return panel


def search_into(panel):
    """The search button's callback: set the aim sliders to `search_aim`'s answer."""
    scene, p0, _, _ = spheres_scene()
    x, y, _ = search_aim(scene, p0, max_bounces=panel.sliders["max_bounces"].value)
    panel.set(v0_x=x, v0_y=y)
