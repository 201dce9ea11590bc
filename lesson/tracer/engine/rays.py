"""Rays checked and scaled to unit length in one compiled pass, for `trace_many`.

`checked(origins, directions)` gives what `Scene._rays` makes of float64 or
float32 arrays through `lesson._validate.vectors` and `directions`: (N, 3)
copies, the origins as given, each direction divided by its largest
|component| and then by sqrt(x*x + y*y + z*z). It does so in one parallel
pass that writes those copies and nothing else, with numpy's operations in
numpy's order (no fastmath, so no fused multiply-add: the same bits). For
float32 rays each operation is done in float64 and rounded to float32, which
gives float32's own result for +, *, / and sqrt (53 >= 2 * 24 + 2).

It answers None for anything else: input that is not a float array, shapes
that `_rays` refuses, and a bad ray (not finite, or a zero direction); the
caller then takes the numpy checks, which raise their error and message.

`Scene.first_hits` writes no copies: `rows` hands it the caller's arrays, and
`engine.first` checks each block as it reads it (`unit_columns`: the block as
columns, `unit_ray` on each ray, or for float64 one vector loop), the same bits.

The pass itself (compiled, or plain Python without numba), one origin for two rays:

>>> o, d = np.empty((2, 3)), np.empty((2, 3))
>>> _unit_rays64(np.zeros((1, 3)), np.array([[0.0, 3.0, 4.0], [-2.0, 0.0, 0.0]]), o, d)
0
>>> d.tolist()
[[0.0, 0.6, 0.8], [-1.0, 0.0, 0.0]]
>>> _unit_rays64(np.zeros((1, 3)), np.array([[0.0, 0.0, 0.0]]), o[:1], d[:1])  # one bad ray
1
"""

import math

import numpy as np

from .lanes import _vector
from .tracer import _parallel, literally, prange
from .triangle import COMPILED, INF, _r, jit


@_parallel
def _unit_rays(o_in, d_in, o_out, d_out, f32):
    """Copy the rays o_in, d_in ((1 or N, 3): one row is broadcast) to o_out, d_out
    (N, 3), the directions unit; returns the number of bad rays (not finite, or a
    zero direction), whose rows are left unwritten."""
    literally(f32)
    step_o = 1 if len(o_in) > 1 else 0
    step_d = 1 if len(d_in) > 1 else 0
    bad = 0
    for i in prange(len(o_out)):
        a, b = i * step_o, i * step_d
        ox, oy, oz = float(o_in[a, 0]), float(o_in[a, 1]), float(o_in[a, 2])
        ok, x, y, z = unit_ray(ox, oy, oz, float(d_in[b, 0]), float(d_in[b, 1]),
                               float(d_in[b, 2]), f32)  # fmt: skip
        if ok:
            o_out[i, 0], o_out[i, 1], o_out[i, 2] = ox, oy, oz
            d_out[i, 0], d_out[i, 1], d_out[i, 2] = x, y, z
        else:
            bad += 1
    return bad


@jit
def unit_ray(ox, oy, oz, dx, dy, dz, f32):
    """(ok, x, y, z): whether the ray o, d is good (finite, d not 0), and d made unit as
    `_validate.directions` does, by its largest |component| and then by its length."""
    big = max(max(abs(dx), abs(dy)), abs(dz))
    finite = math.isfinite(ox) and math.isfinite(oy) and math.isfinite(oz)
    if not (finite and math.isfinite(dx) and math.isfinite(dy) and math.isfinite(dz) and big > 0):
        return False, 0.0, 0.0, 0.0
    x, y, z = _r(dx / big, f32), _r(dy / big, f32), _r(dz / big, f32)
    s = _r(_r(x * x, f32) + _r(y * y, f32), f32)
    s = _r(math.sqrt(_r(s + _r(z * z, f32), f32)), f32)
    return True, _r(x / s, f32), _r(y / s, f32), _r(z / s, f32)


@jit
def unit_columns(o_in, d_in, i0, rays, unit, f32):
    """rays[0:3, i] and rays[3:6, i]: ray i0 + i of o_in, d_in ((1 or N, 3) float64, one
    row broadcast), with `unit` checked and made unit as `unit_ray` makes it (compiled
    float64: in a vector loop, `_unit_lanes`), else as given; returns the number of bad
    rays, whose columns hold the harmless ray (0, 0, 0) + t (1, 0, 0)."""
    n = rays.shape[1]
    step_o, step_d = (1 if len(o_in) > 1 else 0), (1 if len(d_in) > 1 else 0)
    for c in range(3):
        for i in range(n):
            rays[c, i], rays[3 + c, i] = o_in[(i0 + i) * step_o, c], d_in[(i0 + i) * step_d, c]
    if not unit:
        return 0
    if COMPILED and not f32:
        return _unit_lanes(rays[0], rays[1], rays[2], rays[3], rays[4], rays[5])
    bad = 0
    for i in range(n):
        ox, oy, oz = float(rays[0, i]), float(rays[1, i]), float(rays[2, i])
        ok, x, y, z = unit_ray(ox, oy, oz, float(rays[3, i]), float(rays[4, i]),
                               float(rays[5, i]), f32)  # fmt: skip
        if not ok:
            bad += 1
            rays[0, i], rays[1, i], rays[2, i], x, y, z = 0.0, 0.0, 0.0, 1.0, 0.0, 0.0
        rays[3, i], rays[4, i], rays[5, i] = x, y, z
    return bad


@_vector
def _unit_lanes(ox, oy, oz, dx, dy, dz):
    """`unit_ray` (float64) of the rays (ox, oy, oz)[i] + t (dx, dy, dz)[i], in place: the
    same operations without a branch, which LLVM compiles to vector code (rows, not
    (N, 3) arrays: their strided reads kept it from doing so)."""
    bad = 0
    for i in range(len(ox)):
        x0, y0, z0 = dx[i], dy[i], dz[i]
        big = max(max(abs(x0), abs(y0)), abs(z0))
        # (|x| < inf: finite, and not NaN, which compares false)
        finite = (abs(ox[i]) < INF) & (abs(oy[i]) < INF) & (abs(oz[i]) < INF)
        ok = finite & (abs(x0) < INF) & (abs(y0) < INF) & (abs(z0) < INF) & (big > 0)
        x, y, z = x0 / big, y0 / big, z0 / big
        s = math.sqrt((x * x + y * y) + z * z)
        ox[i] = ox[i] if ok else 0.0
        oy[i] = oy[i] if ok else 0.0
        oz[i] = oz[i] if ok else 0.0
        dx[i] = x / s if ok else 1.0
        dy[i] = y / s if ok else 0.0
        dz[i] = z / s if ok else 0.0
        bad += not ok
    return bad


# One entry point per dtype, f32 fixed inside compiled code (as engine.tracer's).
@jit
def _unit_rays64(o_in, d_in, o_out, d_out):
    return _unit_rays(o_in, d_in, o_out, d_out, False)


@jit
def _unit_rays32(o_in, d_in, o_out, d_out):
    return _unit_rays(o_in, d_in, o_out, d_out, True)


def checked(origins, directions):
    """(o, d): the rays as `Scene._rays` gives them, (N, 3) new arrays, d unit; or
    None (not float arrays of shapes `_rays` takes, or a bad ray: see the module).

    The dtype is the origins' (float32 only if they are float32), the directions
    converted to it first, as `_validate.directions(..., dtype=o.dtype)` does."""
    if not COMPILED:  # as plain Python this pass would be far slower than numpy's
        return None
    given = rows(origins, directions)
    if given is None:
        return None
    o, d, n = given
    o_out, d_out = np.empty((n, 3), o.dtype), np.empty((n, 3), o.dtype)
    unit = _unit_rays32 if o.dtype == np.float32 else _unit_rays64
    if unit(o, d, o_out, d_out):
        return None
    return o_out, d_out


def rows(origins, directions):
    """(o, d, N): the rays as given, C-contiguous float rows (1 or N, 3) of one dtype
    (the origins', as `checked`), without a copy where it can; None for input that
    `checked` leaves to the numpy checks."""
    o, d = _float_rows(origins), _float_rows(directions)
    if o is None or d is None or (None not in (o[1], d[1]) and o[1] != d[1]):
        return None
    (o, n_o), (d, n_d) = o, d
    if d.dtype != o.dtype:
        with np.errstate(over="ignore"):  # an overflow to inf is refused as a bad ray
            d = d.astype(o.dtype)
    return o, d, n_o if n_o is not None else n_d if n_d is not None else 1


def _float_rows(value):
    """(rows, N): `value` as C-contiguous float64 or float32 rows (k, 3), without a
    copy where it can: one row for a vector (N None) or for N rows all alike by a
    stride of 0, else its N rows. None for anything else."""
    try:
        a = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        return None
    if a.dtype != np.float64 and a.dtype != np.float32:  # (byte-swapped: neither)
        return None
    if a.ndim not in (1, 2) or a.shape[-1] != 3:
        return None
    if a.ndim == 1:
        return np.ascontiguousarray(a.reshape(1, 3)), None
    alike = len(a) > 1 and a.strides[0] == 0
    return np.ascontiguousarray(a[:1] if alike else a), len(a)
