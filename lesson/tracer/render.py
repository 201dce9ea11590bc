"""Pictures of a scene: trace one ray per pixel with `Scene.trace_many`, colour where it ends.

How a pixel gets its colour (linear RGB, then sRGB):

1. The camera ray is traced through the scene like any other ray: mirrors
   reflect it, glass refracts it (or reflects it totally), up to `max_bounces`
   events. Where it first meets glass, the light splits by Fresnel's equations
   (fresnel="first", the default): the pixel is R times the colour of the
   reflected ray plus 1 - R times that of the refracted path, R the exact
   unpolarised reflectance there (`lesson.reflectance.fresnel`); later glass
   events only refract (their reflections carry R^2, a few tenths of a percent
   at ordinary angles). fresnel="sample" instead splits at every glass event,
   each of the samples x samples rays of a pixel reflecting with probability R
   (`Scene.trace_many(..., fresnel="sample")`, reproducible with `seed`): exact
   on average, noisy with few samples. fresnel="refract": refraction only.
   Dispersive glass (a `lesson.Material`) is traced once per colour channel,
   at RGB_NM, so that the colours fan out.
2. Each mirror reflection multiplies the colour by MIRROR = 0.9, each event at
   glass by GLASS = 0.95 (a little absorption, so that the ball shows).
3. A ray that reaches a plane of the scene stops there: planes are drawn as a
   checkered floor (they are the scene's ground). A scene without planes gets a
   checkered ground plane z = (lowest point of the scene) under it.
4. On the ground: checker colour (LIGHT or DARK squares of side CHECK) times
   (AMBIENT + (1 - AMBIENT) * max(0, n . SUN)), Lambert's law for the sun
   direction SUN; a point that sees an object towards the sun (a shadow ray,
   `Scene.first_hits` of the same scene) gets the ambient part only.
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
from ..material import Material
from ..reflection import reflect_unit
from .camera import Camera, bounding_box
from .events import EVENTS, REFRACT, fresnel_at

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
FRESNEL = ("first", "sample", "refract")
# The wavelengths (nm) the red, green and blue channels are traced at when the
# scene holds dispersive glass (near the peaks of the eye's three cones).
RGB_NM = (600.0, 550.0, 450.0)


def render(scene, camera, samples=1, max_bounces=None, buffers=False, srgb=True,
           fresnel="first", seed=0):  # fmt: skip
    """The picture of `scene` seen by `camera` (see the module docstring).

    `samples=k` traces k x k rays per pixel (stratified: the centres of k x k
    sub-squares) and averages them, for smoother edges. `max_bounces` (default
    DEFAULT_BOUNCES = 16) limits the events per ray. `fresnel` ("first",
    "sample" or "refract") and `seed` say how glass splits the light. With
    `buffers=True` returns (image, index, depth): `index` (height, width) int,
    the object of `scene.objects` that each pixel's centre ray meets first (-1
    for none: sky or the added ground), and `depth` (height, width) float, the
    distance to that hit (inf for none): `Scene.first_hits` of the centre rays.
    """
    if not isinstance(camera, Camera):
        raise _validate.InputError(f"camera must be a lesson.Camera, got {camera!r}")
    if not hasattr(scene, "trace_many"):
        raise _validate.InputError(f"scene must be a lesson.Scene, got {scene!r}")
    if fresnel not in FRESNEL:
        raise _validate.InputError(f"fresnel must be one of {FRESNEL}, got {fresnel!r}")
    max_bounces = DEFAULT_BOUNCES if max_bounces is None else max_bounces
    origins, directions = camera.rays(samples)  # validates samples
    k2 = len(origins) // (camera.width * camera.height)
    keep = _keep_for(scene)
    # Without planes, a ray that misses the box around the objects meets nothing:
    # it sees the environment at once, and only the others are traced.
    traced = _may_meet(scene, origins, directions) if max_bounces else None
    dispersive = any(isinstance(obj.glass, Material) for obj in scene.objects)
    sample = "sample" if fresnel == "sample" else "refract"
    with np.errstate(all="ignore"):
        o, d = (origins, directions) if traced is None else (origins[traced], directions[traced])
        colour = np.empty((len(origins), 3))
        for c, wavelength in enumerate(RGB_NM if dispersive else (None,)):
            paths = scene.trace_many(o, d, max_bounces=max_bounces, keep=keep,
                                     wavelength=wavelength, fresnel=sample, seed=seed)  # fmt: skip
            part = shade(scene, origins, directions, paths, max_bounces, traced)
            if fresnel == "first":
                _first_split(scene, origins, directions, paths, traced, part, max_bounces,
                             wavelength)  # fmt: skip
            if dispersive:
                colour[:, c] = part[:, c]
            else:
                colour = part
    image = colour.reshape(camera.height, camera.width, k2, 3).mean(axis=2)
    image = np.clip(image, 0.0, 1.0)
    if srgb:
        image = to_srgb(image)
    if not buffers:
        return image
    # The centre rays' first hits: the object and the distance (unit directions).
    hits = scene.first_hits(*camera.rays(1))
    return image, hits.hits.reshape(camera.shape), hits.t.reshape(camera.shape)


def _first_split(scene, origins, directions, paths, traced, colour, max_bounces, wavelength):
    """Fresnel's split where each ray first meets glass (step 1 of the module): in
    `colour` (N, 3), the refracted path's, each such ray's becomes (1 - R) times
    it plus R times its reflected ray's colour (traced from there, shaded alike)."""
    objects = scene.objects
    glass = np.array([obj.glass is not None for obj in objects] + [False])
    flat = np.array([obj.infinite for obj in objects] + [False])
    hits = paths.flat_hits
    at_glass = np.flatnonzero(glass[hits])
    if not len(at_glass):
        return
    ray, local = _rows(paths)
    # Each ray's first glass event (rows run ray by ray, event by event) ...
    rays, first = np.unique(ray[at_glass], return_index=True)
    row = at_glass[first]
    # ... if it refracted (total reflection has R = 1: nothing to split), before any
    # plane (where the ray stops): the events before it are mirror reflections.
    plane_rows = np.flatnonzero(flat[hits])
    stop = np.full(len(paths.count), np.iinfo(np.int64).max)  # each ray's first plane event
    on, first_plane = np.unique(ray[plane_rows], return_index=True)
    stop[on] = local[plane_rows[first_plane]]
    keep = (paths.flat_events[row] == REFRACT) & (local[row] < stop[rays])
    rays, row, local = rays[keep], row[keep], local[row[keep]]
    if not len(row):
        return
    # The incoming direction, the outward normal and Fresnel's R there.
    d_in = np.where((local > 0)[:, None], paths.flat_directions[np.maximum(row - 1, 0)],
                    paths.v0[rays])  # fmt: skip
    d_in = np.asarray(d_in, dtype=np.float64)
    p = np.asarray(paths.flat_points[row], dtype=np.float64)
    n_out = scene._normals(hits[row], paths.flat_faces[row], p)
    index = scene._glass_rows(wavelength)[0][hits[row]]
    _, R = fresnel_at(d_in, n_out, index)
    # The reflected ray, from just off the surface on the side it came from.
    n = np.where((np.sum(d_in * n_out, axis=1) > 0)[:, None], -n_out, n_out)
    v = reflect_unit(d_in, n)
    scale = max(float(getattr(scene, "extent", 1.0)), 1.0)
    o = p + n * (1e-9 * scale)
    left = max_bounces - local - 1  # the events the reflected ray may still have
    reflected = np.zeros((len(row), 3))
    for m in np.unique(left):
        at = np.flatnonzero(left == m)
        sub = scene.trace_many(o[at], v[at], max_bounces=int(m), wavelength=wavelength)
        reflected[at] = shade(scene, o[at], v[at], sub, int(m))
    i = rays if traced is None else np.asarray(traced)[rays]
    weight = (MIRROR**local * GLASS)[:, None]
    colour[i] = (1 - R)[:, None] * colour[i] + (R[:, None] * weight) * reflected


def _may_meet(scene, o, d):
    """Indices of the rays (o, d) that may meet an object (`_meets_box`), or None when
    the scene has an infinite object (a plane), which every ray may meet."""
    if any(obj.infinite for obj in scene.objects):
        return None
    return _meets_box(scene, o, d)


def _meets_box(scene, o, d):
    """Indices of the rays (o, d) that meet the box around the scene's finite objects,
    grown by a margin far above rounding: no other ray can meet one of them."""
    box = bounding_box(scene)
    if box is None:  # no object at all
        return np.zeros(0, dtype=int)
    lo, hi = box
    pad = 1e-6 * (float(np.max(np.abs([lo, hi]))) + float(np.max(hi - lo)) + 1.0)
    lo, hi = lo - pad, hi + pad
    near, far = 0.0, np.inf
    with np.errstate(all="ignore"):
        for k in range(3):  # the slab test, axis by axis; 0 / 0 (NaN) is traced
            t1, t2 = (lo[k] - o[:, k]) / d[:, k], (hi[k] - o[:, k]) / d[:, k]
            near = np.maximum(near, np.minimum(t1, t2))
            far = np.minimum(far, np.maximum(t1, t2))
    return np.flatnonzero(~(far < near))


def _keep_for(scene):
    """ "last" when the shading needs only each ray's last event (and its count): no
    plane, where a ray stops, and only mirrors, so that every event is a mirror
    reflection; else "all"."""
    objects = scene.objects
    if all(obj.glass is None and not obj.infinite for obj in objects):
        return "last"
    return "all"


def to_srgb(linear):
    """The sRGB transfer function (IEC 61966-2-1) of linear values in [0, 1].

    >>> to_srgb(np.array([0.0, 0.0031308, 0.5, 1.0])).round(4).tolist()
    [0.0, 0.0404, 0.7354, 1.0]
    """
    c = np.asarray(linear, dtype=np.float64)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(np.maximum(c, 0), 1 / 2.4) - 0.055)


# === Reading the traced paths (their flat arrays: no padding to the longest path) === #


def _rows(paths):
    """(ray, local): for each stored event (flat row), its ray and its index in that ray's
    stored events."""
    kept = paths.kept
    ray = np.repeat(np.arange(len(kept)), kept)
    local = np.arange(len(ray)) - paths.offsets[:-1][ray]
    return ray, local


# === Shading === #


def shade(scene, origins, directions, paths, max_bounces, traced=None):
    """Linear RGB (N, 3) of the rays (origins, directions) (steps 2-5 of the module docstring).

    `paths`: the rays `traced` (indices; None for all of them) as trace_many
    gives them, with keep="all", or keep="last" for a scene of mirrors without
    planes (`_keep_for`), where every event is a reflection. A ray not traced
    has met nothing (`_may_meet`)."""
    n = len(origins)
    traced = np.arange(n) if traced is None else np.asarray(traced)
    count = np.zeros(n, dtype=paths.count.dtype)
    count[traced] = paths.count
    last_row = np.full(n, -1)  # the flat row of each ray's last stored event: its last event
    last_row[traced] = paths.offsets[1:] - 1
    hits = paths.flat_hits
    objects = scene.objects
    flat = np.array([obj.infinite for obj in objects] + [False])
    ray, local = _rows(paths)
    ray = traced[ray]
    last_only = bool(np.any(paths.kept != paths.count))
    # The event where each ray stops: its first on a plane, else after its last.
    on_plane = flat[hits]
    plane_rows = np.flatnonzero(on_plane)
    stopped, first = np.unique(ray[plane_rows], return_index=True)
    stop_row = plane_rows[first]  # the flat row of each stopped ray's first plane event
    stops = np.zeros(n, dtype=bool)
    stops[stopped] = True
    stop = count.copy()
    stop[stopped] = local[stop_row]
    if last_only:  # only mirrors, no plane: every event is a mirror reflection
        mirrors, glasses = count, np.zeros(n, dtype=count.dtype)
    else:
        # An event at glass (a refraction, a total or a sampled reflection) keeps
        # GLASS of the colour, one at a mirror MIRROR.
        before = local < stop[ray]
        at_glass = np.array([obj.glass is not None for obj in objects] + [False])[hits]
        mirror = before & ~at_glass & ~on_plane
        glass = before & at_glass
        mirrors = np.bincount(ray[mirror], minlength=n)
        glasses = np.bincount(ray[glass], minlength=n)
    weight = MIRROR**mirrors * GLASS**glasses
    colour = np.zeros((n, 3))

    # Rays that stop on a plane of the scene: its checkered floor.
    if len(stopped):
        normals = np.array([_normal(obj) for obj in objects] + [np.zeros(3)])
        p = paths.flat_points[stop_row]
        colour[stopped] = _floor(scene, p, normals[hits[stop_row]])

    # Rays that leave the scene: the added ground or the sky.
    leave = ~stops & (count < max_bounces)
    if leave.any():
        i = np.flatnonzero(leave)
        o, d = origins[i], directions[i]
        some = count[i] > 0
        row = last_row[i[some]]
        o[some] = paths.flat_points[row]
        d[some] = paths.flat_directions[row]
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
    a = np.floor(_dot(p, e1) / CHECK)
    b = np.floor(_dot(p, e2) / CHECK)
    return (a + b) % 2 == 0


def _dot(p, e):
    """Row-wise dot products of (N, 3) arrays, summed x + y + z in that order (as
    np.sum(p * e, axis=1) does for three terms), column by column: faster."""
    return p[:, 0] * e[:, 0] + p[:, 1] * e[:, 1] + p[:, 2] * e[:, 2]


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
    sun = np.broadcast_to(SUN, p.shape)
    # Only a ray that meets the box of the finite objects can be blocked by one.
    near = _meets_box(scene, start, sun)
    first = scene.first_hits(start[near], sun[near]).hits
    # Another plane is no shadow-caster here: only finite objects cast shadows.
    flat = np.array([obj.infinite for obj in scene.objects] + [False])
    blocked = np.zeros(len(p), dtype=bool)
    blocked[near] = (first >= 0) & ~flat[first]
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
    if len(n) > 1 and n.strides[0] == 0:  # one normal for every point (the added ground)
        e1, e2 = _axes(n[:1])
        return np.broadcast_to(e1, n.shape), np.broadcast_to(e2, n.shape)
    # The rows of n are few distinct normals; x- and y-axes projected onto each plane.
    ref = np.where((np.abs(n[:, 2]) > 0.5)[:, None], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    e1 = ref - np.sum(ref * n, axis=1)[:, None] * n
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(n, e1)
    return e1, e2
