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

triangles_view_panel()  notebook 04_two_triangles
    "azimuth"   FloatSlider  default -60.0  min -180.0  max 180.0  step 1.0  -> azimuth
    "elevation" FloatSlider  default 15.0   min 0.0     max 85.0   step 1.0  -> elevation
    "distance"  FloatSlider  default 12.2   min 4.0     max 25.0   step 0.1  -> distance
    readout: triangles_view_readout(azimuth, elevation, distance), the camera
    of `lesson.course.pictures.view` about the centre of exercise 4's triangles;
    the picture is `lesson.render` of the scene from there (320 x 240, one
    ray a pixel, the path in orange), redrawn while a slider moves:
        eye = (9.8921, -7.7055, 4.6576)
        look at = (4.0000, 2.5000, 1.5000)
        distance = 12.2000

glass_view_panel()   notebook 05_glass_sphere
    "azimuth"   FloatSlider  default -60.0  min -180.0  max 180.0  step 1.0  -> azimuth
    "elevation" FloatSlider  default 15.0   min 0.0     max 85.0   step 1.0  -> elevation
    "distance"  FloatSlider  default 5.1    min 2.0     max 10.0   step 0.1  -> distance
    readout: glass_view_readout(azimuth, elevation, distance), the same for
    exercise 5's glass sphere (index 1.5) and its ray at impact 0.5:
        eye = (2.4631, -4.2662, 1.3200)
        look at = (0.0000, 0.0000, 0.0000)
        distance = 5.1000

spheres_view_panel()  notebook 06_many_spheres
    "azimuth"   FloatSlider  default -60.0  min -180.0  max 180.0  step 1.0  -> azimuth
    "elevation" FloatSlider  default 15.0   min 0.0     max 85.0   step 1.0  -> elevation
    "distance"  FloatSlider  default 8.9    min 3.0     max 18.0   step 0.1  -> distance
    readout: spheres_view_readout(azimuth, elevation, distance), the same for
    exercise 6's three mirror spheres and its ray:
        eye = (5.3984, -6.4923, 2.3035)
        look at = (1.1000, 0.9526, 0.0000)
        distance = 8.9000
"""

# The scenes and the pure functions keep their names here: the notebooks and tests use them.
from ..tracer.exercises import (  # noqa: F401  # noqa: F401
    TRIANGLE,
    TRIANGLES,
    glass_path,
    glass_rays,
    spheres_scene,
    triangles_path,
)
from .pictures import (  # noqa: F401
    glass_view_picture,
    glass_view_readout,
    spheres_view_picture,
    spheres_view_readout,
    triangles_view_picture,
    triangles_view_readout,
)
from .readouts import (  # noqa: F401
    bounce_counts,
    glass_readout,
    html_text,
    plane_rays,
    plane_readout,
    readout_html,
    search_aim,
    sphere_rays,
    sphere_readout,
    spheres_readout,
    triangle_rays,
    triangle_readout,
    triangles_readout,
)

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
    "plane": (
        [
            ("p0_z", "p0 z", "float", 2.0, 0.5, 4.0, 0.1),
            ("angle", "angle", "float", 45.0, -80.0, 80.0, 1.0),
            ("tilt", "tilt", "float", 0.0, -30.0, 30.0, 1.0),
        ],
        plane_readout,
        plane_picture,
    ),
    "sphere": (
        [
            ("offset", "offset", "float", 0.5, -1.2, 1.2, 0.05),
            ("p0_z", "p0 z", "float", -3.0, -3.0, 3.0, 0.1),
        ],
        sphere_readout,
        sphere_picture,
    ),
    "triangle": (
        [
            ("p0_x", "p0 x", "float", 3.0, 0.0, 6.0, 0.05),
            ("p0_y", "p0 y", "float", 2.0, -1.0, 6.0, 0.05),
        ],
        triangle_readout,
        triangle_picture,
    ),
    "triangles": ([("bounce", "bounce", "int", 4, 0, 4, 1)], triangles_readout, triangles_picture),
    "glass": (
        [
            ("index", "index", "float", 1.5, 0.5, 2.5, 0.01),
            ("impact", "impact", "float", 0.5, 0.0, 0.99, 0.01),
        ],
        glass_readout,
        glass_picture,
    ),
    "spheres": (
        [
            ("v0_x", "v0 x", "float", -0.1148, -0.4, 0.4, 0.0001),
            ("v0_y", "v0 y", "float", -0.0268, -0.4, 0.4, 0.0001),
            ("max_bounces", "max bounces", "int", 30, 1, 60, 1),
        ],
        spheres_readout,
        spheres_picture,
    ),
}


# The orbit panels: a rendered picture (PNG bytes, no matplotlib figure) that
# follows the sliders while they move.
_VIEW = [
    ("azimuth", "azimuth", "float", -60.0, -180.0, 180.0, 1.0),
    ("elevation", "elevation", "float", 15.0, 0.0, 85.0, 1.0),
]
for _name, _distance, _readout, _picture in (
    ("triangles_view", (12.2, 4.0, 25.0), triangles_view_readout, triangles_view_picture),
    ("glass_view", (5.1, 2.0, 10.0), glass_view_readout, glass_view_picture),
    ("spheres_view", (8.9, 3.0, 18.0), spheres_view_readout, spheres_view_picture),
):
    PANELS[_name] = (
        [*_VIEW, ("distance", "distance", "float", *_distance, 0.1)],
        _readout,
        _picture,
    )
CONTINUOUS = {"triangles_view", "glass_view", "spheres_view"}  # redraw while a slider moves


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
            self.sliders[kw] = cls(
                value=default,
                min=lo,
                max=hi,
                step=step,
                description=description,
                continuous_update=name in CONTINUOUS,
                style={"description_width": "initial"},
                **extra,
            )
        self.output = ipywidgets.Output()
        self.readout = ipywidgets.HTML()
        self.readout.add_class("lesson-readout")
        self.buttons = list(buttons)
        self.widget = ipywidgets.VBox(
            [*self.sliders.values(), *self.buttons, self.output, self.readout]
        )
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
        data = fig if isinstance(fig, bytes) else png(fig)
        with self.output:
            self.output.clear_output(wait=True)
            display(Image(data))

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)


def _static(name):
    """The fallback without ipywidgets: the picture and the numbers for the defaults."""
    from IPython.display import Image, display

    _, readout, picture = PANELS[name]
    values = defaults(name)
    fig = picture(**values)
    display(Image(fig if isinstance(fig, bytes) else png(fig)))
    print(readout(**values))
    print("(install ipywidgets for sliders: python -m pip install ipywidgets)")


def _panel(name):
    if not have_ipywidgets():
        return _static(name)
    return Panel(name)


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


def triangles_view_panel():
    """Notebook 04: turn the camera around exercise 4's rendered triangles."""
    return _panel("triangles_view")


def glass_view_panel():
    """Notebook 05: turn the camera around exercise 5's rendered glass sphere."""
    return _panel("glass_view")


def spheres_view_panel():
    """Notebook 06: turn the camera around exercise 6's rendered mirror spheres."""
    return _panel("spheres_view")


def search_into(panel):
    """The search button's callback: set the aim sliders to `search_aim`'s answer."""
    scene, p0, _, _ = spheres_scene()
    x, y, _ = search_aim(scene, p0, max_bounces=panel.sliders["max_bounces"].value)
    panel.set(v0_x=x, v0_y=y)
