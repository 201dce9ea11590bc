"""Pictures of a scene: trace one ray per pixel with `Scene.trace_many`, colour where it ends.

How a pixel gets its colour (linear RGB, then sRGB):

1. The camera ray is traced through the scene like any other ray: mirrors
   reflect it, glass spheres refract it (refraction only, and total internal
   reflection: the Fresnel split into a reflected and a refracted ray waits for
   the ray-tree issue), up to `max_bounces` events.
2. Each mirror reflection multiplies the colour by MIRROR = 0.9, each event at
   glass by GLASS = 0.95 (a little absorption, so that the ball shows).
3. A ray that reaches a plane of the scene stops there: planes are drawn as a
   checkered floor (they are the scene's ground). A scene without planes gets a
   checkered ground plane z = (lowest point of the scene) under it.
4. On the ground: checker colour (LIGHT or DARK squares of side CHECK) times
   (AMBIENT + (1 - AMBIENT) * max(0, n . SUN)), Lambert's law for the sun
   direction SUN; a point that sees an object towards the sun (a shadow ray
   traced with the same tracer) gets the ambient part only.
5. A ray that leaves the scene upwards sees the sky: HORIZON blended into
   ZENITH by the elevation of its direction, sqrt(max(0, d_z)); one leaving
   downwards with no ground under it sees HORIZON. A ray still bouncing after
   `max_bounces` events is black.

The picture is an (height, width, 3) float array in [0, 1]; `srgb=True`
applies the sRGB transfer function (IEC 61966-2-1) for display.

>>> from lesson import Camera, Sphere, Scene
>>> scene = Scene([Sphere([0, 0, 0], 1)])
>>> image = render(scene, Camera([0, -6, 1], [0, 0, 0], width=8, height=6))
>>> image.shape, float(image.min()) >= 0, float(image.max()) <= 1
((6, 8, 3), True, True)
"""

import numpy as np

from .. import _validate
from .camera import Camera, bounding_box
from .scene import EVENTS

MIRROR = 0.9  # colour kept at each mirror reflection
GLASS = 0.95  # ... at each refraction (or total internal reflection) at glass
CHECK = 1.0  # side of the checker squares
LIGHT = np.array([0.85, 0.85, 0.8])
DARK = np.array([0.25, 0.27, 0.3])
AMBIENT = 0.35
SUN = np.array([0.45, -0.35, 0.82]) / np.linalg.norm([0.45, -0.35, 0.82])
HORIZON = np.array([0.85, 0.9, 1.0])
ZENITH = np.array([0.25, 0.45, 0.85])
DEFAULT_BOUNCES = 16
REFLECT = EVENTS.index("reflect")


def render(scene, camera, samples=1, max_bounces=None, buffers=False, srgb=True):
    """The picture of `scene` seen by `camera` (see the module docstring).

    `samples=k` traces k x k rays per pixel (stratified: the centres of k x k
    sub-squares) and averages them, for smoother edges. `max_bounces` (default
    DEFAULT_BOUNCES = 16) limits the events per ray. With `buffers=True` returns
    (image, index, depth): `index` (height, width) int, the object of
    `scene.objects` that each pixel's centre ray meets first (-1 for none: sky or
    the added ground), and `depth` (height, width) float, the distance to that
    hit (inf for none).
    """
    if not isinstance(camera, Camera):
        raise _validate.InputError(f"camera must be a lesson.Camera, got {camera!r}")
    if not hasattr(scene, "trace_many"):
        raise _validate.InputError(f"scene must be a lesson.Scene, got {scene!r}")
    max_bounces = DEFAULT_BOUNCES if max_bounces is None else max_bounces
    origins, directions = camera.rays(samples)  # validates samples
    k2 = len(origins) // (camera.width * camera.height)
    with np.errstate(all="ignore"):
        paths = scene.trace_many(origins, directions, max_bounces=max_bounces)
        colour = shade(scene, origins, directions, paths, max_bounces)
    image = colour.reshape(camera.height, camera.width, k2, 3).mean(axis=2)
    image = np.clip(image, 0.0, 1.0)
    if srgb:
        image = to_srgb(image)
    if not buffers:
        return image
    if k2 == 1:
        first = paths
    else:
        with np.errstate(all="ignore"):
            first = scene.trace_many(*camera.rays(1), max_bounces=1)
        origins = camera.rays(1)[0]
    index, depth = first_hits(first, origins)
    return image, index.reshape(camera.shape), depth.reshape(camera.shape)


def to_srgb(linear):
    """The sRGB transfer function (IEC 61966-2-1) of linear values in [0, 1].

    >>> to_srgb(np.array([0.0, 0.0031308, 0.5, 1.0])).round(4).tolist()
    [0.0, 0.0404, 0.7354, 1.0]
    """
    c = np.asarray(linear, dtype=np.float64)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(np.maximum(c, 0), 1 / 2.4) - 0.055)


# === Reading the traced paths (one accessor, whatever the layout of Paths) === #


def _events(paths):
    """(count, points, directions, hits, events) as padded (N, B, ...) arrays."""
    return paths.count, paths.points, paths.directions, paths.hits, paths.events


def first_hits(paths, origins):
    """(index, depth) of each ray's first event: the object, the distance (-1, inf if none)."""
    count, points, _, hits, _ = _events(paths)
    n = len(count)
    index = np.full(n, -1)
    depth = np.full(n, np.inf)
    hit = count > 0
    if points.shape[1]:
        index[hit] = hits[hit, 0]
        depth[hit] = np.linalg.norm(points[hit, 0] - origins[hit], axis=1)
    return index, depth


# === Shading === #


def shade(scene, origins, directions, paths, max_bounces):
    """Linear RGB (N, 3) of each traced ray (steps 2-5 of the module docstring)."""
    count, points, dirs, hits, events = _events(paths)
    n, b = hits.shape
    objects = scene.objects
    flat = np.array([obj.infinite for obj in objects] + [False])
    # The event where each ray stops: its first on a plane, else after its last.
    on_plane = flat[hits] if b else np.zeros((n, 0), bool)
    stops = on_plane.any(axis=1)
    stop = np.where(stops, np.argmax(on_plane, axis=1) if b else 0, count)
    before = np.arange(b)[None, :] < stop[:, None]
    mirror = before & (events == REFLECT) & ~on_plane
    glass = before & (events >= 0) & (events != REFLECT)
    weight = MIRROR ** mirror.sum(axis=1) * GLASS ** glass.sum(axis=1)
    colour = np.zeros((n, 3))
    rows = np.arange(n)

    # Rays that stop on a plane of the scene: its checkered floor.
    if stops.any():
        i = np.flatnonzero(stops)
        p = points[i, stop[i]]
        normals = np.array([_normal(obj) for obj in objects] + [np.zeros(3)])
        colour[i] = _floor(scene, p, normals[hits[i, stop[i]]])

    # Rays that leave the scene: the added ground or the sky.
    leave = ~stops & (count < max_bounces)
    if leave.any():
        i = np.flatnonzero(leave)
        o, d = origins[i], directions[i]
        last = stop[i] - 1  # index of the last event, -1 for none
        if b:
            some = (last >= 0)[:, None]
            o = np.where(some, points[rows[i], np.maximum(last, 0)], o)
            d = np.where(some, dirs[rows[i], np.maximum(last, 0)], d)
        colour[i] = environment(scene, o, d, has_planes=flat[:-1].any())
    return colour * weight[:, None]


def environment(scene, o, d, has_planes=False):
    """Linear RGB of rays (o, d) that leave the scene: the added ground or the sky."""
    colour = np.empty((len(o), 3))
    box = bounding_box(scene)
    down = d[:, 2] < 0
    sky = ~down
    if box is not None and not has_planes:
        z0 = box[0][2]
        t = (z0 - o[:, 2]) / d[:, 2]
        ground = down & (t > 0) & np.isfinite(t)
        p = o[ground] + t[ground, None] * d[ground]
        colour[ground] = _floor(scene, p, np.broadcast_to([0.0, 0.0, 1.0], p.shape))
        colour[down & ~ground] = HORIZON
    else:
        colour[down] = HORIZON
    s = np.sqrt(np.clip(d[sky, 2], 0, 1))[:, None]
    colour[sky] = (1 - s) * HORIZON + s * ZENITH
    return colour


def checker(p, n):
    """True on the LIGHT squares: the parity of floor(a / CHECK) + floor(b / CHECK),
    (a, b) the point's coordinates along two axes in the plane of normal n."""
    e1, e2 = _axes(n)
    a = np.floor(np.sum(p * e1, axis=1) / CHECK)
    b = np.floor(np.sum(p * e2, axis=1) / CHECK)
    return (a + b) % 2 == 0


def _floor(scene, p, n):
    light = checker(p, n)
    base = np.where(light[:, None], LIGHT, DARK)
    lambert = np.abs(n @ SUN)
    lit = _sunlit(scene, p, n)
    return base * (AMBIENT + (1 - AMBIENT) * lambert * lit)[:, None]


def _sunlit(scene, p, n):
    """1 where the sun is not hidden by an object (a shadow ray, first hit only), else 0."""
    if not len(p):
        return np.zeros(0)
    side = np.sign(n @ SUN)[:, None]
    side[side == 0] = 1
    # Start the shadow ray a little off the floor, on the sun's side.
    scale = max(float(getattr(scene, "extent", 1.0)), 1.0)
    start = p + side * n * (1e-9 * scale)
    shadow = scene.trace_many(start, np.broadcast_to(SUN, p.shape), max_bounces=1)
    count, _, _, hits, _ = _events(shadow)
    blocked = count > 0
    if blocked.any():
        # Another plane is no shadow-caster here: only finite objects cast shadows.
        flat = np.array([obj.infinite for obj in scene.objects] + [False])
        blocked &= ~flat[hits[:, 0] if hits.shape[1] else np.full(len(p), -1)]
    return (~blocked).astype(float)


def _normal(obj):
    if not obj.infinite:
        return np.zeros(3)
    n = np.asarray(obj.normal, dtype=float)
    return n / np.linalg.norm(n)


def _axes(n):
    """Two unit axes in the plane of normal n (the x and y axes for the ground z = c)."""
    n = np.asarray(n, dtype=float)
    if n.ndim == 1:
        n = n[None]
    # The rows of n are few distinct normals; x- and y-axes projected onto each plane.
    ref = np.where((np.abs(n[:, 2]) > 0.5)[:, None], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    e1 = ref - np.sum(ref * n, axis=1)[:, None] * n
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(n, e1)
    return e1, e2
