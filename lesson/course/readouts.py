"""What the course's panels show: their slider values in, the readout text out (pure functions).

`lesson.course.widgets` documents each panel's sliders and readout lines and
wires these functions to ipywidgets; the tests and the browser tests call
them to know what a panel must show. Numbers are `lesson.numbers.fmt`'s, to 4
decimals.

>>> print(triangles_readout(0))
bounce = 0
p0 = (1.0000, 0.0000, -2.0000)
v0 = (0.1925, 0.1925, 0.9623)
"""

import html
import re

import numpy as np

from ..numbers import fmt
from ..tracer.exercises import TRIANGLE, glass_path, glass_rays, spheres_scene, triangles_path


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
    return (
        np.array([0.0, 0.0, float(p0_z)]),
        np.array([np.sin(a), 0.0, -np.cos(a)]),
        np.array([np.sin(b), 0.0, np.cos(b)]),
    )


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
    cos = fmt(v0 @ n)
    if hit is None:
        return "miss: the ray does not meet the plane\n" + _lines(**{"v0 . n": cos})
    return _lines(t=fmt(hit.t), p1=fmt(hit.point), v1=fmt(hit.direction), **{"v0 . n": cos})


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
    return _lines(
        start=start, t=fmt(hit.t), p1=fmt(hit.point), n=fmt(hit.normal), v1=fmt(hit.direction)
    )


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
    return _lines(
        t=fmt(hit.t), p1=fmt(hit.point), v1=fmt(hit.direction), **{"(t2, t3)": fmt(hit.barycentric)}
    )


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
    return _lines(
        bounce=k,
        triangle=int(path.hits[k - 1]) + 1,
        **{f"p{k}": fmt(path.points[k - 1]), f"v{k}": fmt(path.directions[k - 1])},
    )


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
    lines = [f"t = {fmt(np.linalg.norm(path.points[0] - p0))}"]
    for k in range(len(path)):
        lines += [
            f"event {k + 1} = {path.events[k]}",
            f"p{k + 1} = {fmt(path.points[k])}",
            f"v{k + 1} = {fmt(path.directions[k])}",
        ]
    cos_i = float(np.clip(-v0 @ path.points[0], 0, 1))  # the unit sphere's normal is p1
    lines += [
        f"R fresnel = {fmt(fresnel(cos_i, 1.0, index))}",
        f"R schlick = {fmt(schlick(cos_i, 1.0, index))}",
    ]
    return "\n".join(lines)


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
