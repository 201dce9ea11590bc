"""Scalar kernels for one ray and one surface: plain Python on floats, compiled by numba.

Each is the numpy kernel of the formulas layer written out for one ray, with
the same power-of-two scaling and the same operations in the same order, so
that in float64 the two give the same bits (tests/test_engine.py compares
them on the stiff catalogue and on random scenes):

    sphere_roots     `lesson.sphere.sphere_roots`      textbook, stable, robust
    sphere_first     its first root beyond t_min, after a quick look for none
    sphere_surface   `lesson.sphere.sphere_surface`    the hit point and p1 - center
                     (both from `sphere_frame`, which the tracer keeps from the roots
                     of the sphere hit for its hit point: worked out once)
    plane_t          `lesson.plane.plane_t`            textbook, difference
    reflect          `lesson.reflection.reflect_unit`
    snell            `lesson.refraction.snell`         vector (with its grazing form)
    unit             `lesson._vec.unit`
    fresnel          `lesson.reflectance.fresnel`      unpolarised R from cos_i and eta
    uniform          the random numbers of sampled splitting (also on numpy arrays)

Vectors are passed and returned as three floats. Like the triangle kernels
(`triangle.py`, whose helpers these share) the arguments are float64, and
`f32=True` says that they hold float32 values: every operation is then
rounded to float32 (`_r`), reproducing the numpy kernels on float32 arrays.
Method ids are the positions in the formulas' METHODS.
"""

import math

import numpy as np

from ... import plane as _plane
from ... import sphere as _sphere
from .triangle import INF, _dot, _exp, _ldexp, _max3, _r, jit

SPHERE_METHODS = {name: k for k, name in enumerate(_sphere.METHODS)}
PLANE_METHODS = {name: k for k, name in enumerate(_plane.METHODS)}
S_TEXTBOOK, S_STABLE, S_ROBUST = (SPHERE_METHODS[m] for m in ("textbook", "stable", "robust"))
P_TEXTBOOK, P_DIFFERENCE = (PLANE_METHODS[m] for m in ("textbook", "difference"))
# `lesson._vec.exponent(big, degree=2)`: finfo.maxexp // 2 - 3.
TOP2_64, TOP2_32 = 1024 // 2 - 3, 128 // 2 - 3


@jit
def _div(a, b):
    """a / b with numpy's answers for b = 0 (+-inf, or nan for 0 / 0) instead of an error."""
    if b == 0:
        if a == 0 or a != a:
            return math.nan
        return math.copysign(INF, a) * math.copysign(1.0, b)
    return a / b


@jit
def _sc(x, e, f32):
    """`lesson._vec.scale`: x * 2**-e, rounded like the array it stands for."""
    return _r(_ldexp(x, -e), f32)


@jit
def _unscale(x, e, f32):
    """`lesson._vec.unscale`: x * 2**e, +-inf beyond the range."""
    return _r(_ldexp(x, e), f32)


@jit
def _top2(f32):
    return TOP2_32 if f32 else TOP2_64


@jit
def _differences(px, py, pz, ox, oy, oz, s, f32):
    """`lesson._vec.differences([(p, o)], [s], degree=2)` on one row: (dx, dy, dz, s, e)."""
    dx, dy, dz = _r(px - ox, f32), _r(py - oy, f32), _r(pz - oz, f32)
    k = 0
    if not math.isfinite(_max3(dx, dy, dz)):
        # A difference overflowed: subtract the halves, exact and finite.
        k = 1
        dx = _r(_sc(px, 1, f32) - _sc(ox, 1, f32), f32)
        dy = _r(_sc(py, 1, f32) - _sc(oy, 1, f32), f32)
        dz = _r(_sc(pz, 1, f32) - _sc(oz, 1, f32), f32)
        s = _sc(s, 1, f32)
    e = _exp(max(_max3(dx, dy, dz), abs(s))) - _top2(f32)
    return _sc(dx, e, f32), _sc(dy, e, f32), _sc(dz, e, f32), _sc(s, e, f32), e + k


@jit
def _frame(px, py, pz, vx, vy, vz, cx, cy, cz, r, f32):
    """`lesson.sphere._frame`: (f, v, r, e, e - ev), f and r scaled by 2**-e, v by 2**-ev."""
    fx, fy, fz, r, e = _differences(px, py, pz, cx, cy, cz, r, f32)
    ev = _exp(_max3(vx, vy, vz))
    return fx, fy, fz, _sc(vx, ev, f32), _sc(vy, ev, f32), _sc(vz, ev, f32), r, e, e - ev


@jit
def _perpendicular(fx, fy, fz, vx, vy, vz, r, a, f32):
    """m = f . v / a, l = f - m v and `lesson.sphere._chord2` (r^2 - l.l scaled by
    2**-2k): (m, chord2, k, lx, ly, lz), l itself not scaled."""
    m = _r(_dot(fx, fy, fz, vx, vy, vz, f32) / a, f32)
    lx, ly, lz = (
        _r(fx - _r(m * vx, f32), f32),
        _r(fy - _r(m * vy, f32), f32),
        _r(fz - _r(m * vz, f32), f32),
    )
    k = _exp(max(_max3(lx, ly, lz), r)) - _top2(f32)
    sx, sy, sz, sr = _sc(lx, k, f32), _sc(ly, k, f32), _sc(lz, k, f32), _sc(r, k, f32)
    chord2 = _r(_r(sr * sr, f32) - _dot(sx, sy, sz, sx, sy, sz, f32), f32)
    return m, chord2, k, lx, ly, lz


@jit
def sphere_frame(method, px, py, pz, vx, vy, vz, cx, cy, cz, r, f32):
    """What the roots of the ray p + t v at the sphere (center c, radius r) and its
    hit point share, worked out once: (fx, fy, fz, vx, vy, vz, r, e, et, a, m,
    chord2, k, lx, ly, lz), f = p - c and r scaled by 2**-e, v by 2**-(e - et),
    a = v . v; for the robust method `_perpendicular`'s m, chord2, k and l
    (zeros for the others). `sphere_roots_in` and `sphere_surface_in` read it."""
    fx, fy, fz, vx, vy, vz, r, e, et = _frame(px, py, pz, vx, vy, vz, cx, cy, cz, r, f32)
    a = _dot(vx, vy, vz, vx, vy, vz, f32)
    if method == S_ROBUST:
        m, chord2, k, lx, ly, lz = _perpendicular(fx, fy, fz, vx, vy, vz, r, a, f32)
    else:
        m, chord2, k, lx, ly, lz = 0.0, 0.0, 0, 0.0, 0.0, 0.0
    return fx, fy, fz, vx, vy, vz, r, e, et, a, m, chord2, k, lx, ly, lz


@jit
def sphere_roots_in(method, frame, f32):
    """`sphere_roots` from the ray's `sphere_frame`."""
    fx, fy, fz, vx, vy, vz, r, _, e, a, _, chord2, k, _, _, _ = frame
    b = _r(2 * _dot(vx, vy, vz, fx, fy, fz, f32), f32)
    c0 = _r(_dot(fx, fy, fz, fx, fy, fz, f32) - _r(r * r, f32), f32)
    if method == S_ROBUST:
        disc = _r(_r(4 * a, f32) * chord2, f32)
    else:  # (k is 0)
        disc = _r(_r(b * b, f32) - _r(_r(4 * a, f32) * c0, f32), f32)
    if not disc > 0:
        return INF, INF
    root = _unscale(_r(math.sqrt(disc), f32), k, f32)
    if method == S_TEXTBOOK:
        t1 = _r(_r(-b - root, f32) / _r(2 * a, f32), f32)
        t2 = _r(_r(-b + root, f32) / _r(2 * a, f32), f32)
    else:
        # q carries the sign of b so that b and the root add, never cancel.
        q = _r(-0.5 * _r(b + math.copysign(root, b), f32), f32)
        r1, r2 = _r(q / a, f32), _r(_div(c0, q), f32)
        t1, t2 = min(r1, r2), max(r1, r2)
    return _unscale(t1, e, f32), _unscale(t2, e, f32)


@jit
def sphere_roots(method, px, py, pz, vx, vy, vz, cx, cy, cz, r, f32):
    """(t1, t2), t1 <= t2, of the ray p + t v at the sphere (center c, radius r); +inf for none."""
    frame = sphere_frame(method, px, py, pz, vx, vy, vz, cx, cy, cz, r, f32)
    return sphere_roots_in(method, frame, f32)


# A `sphere_frame` never read (its types those of a real one).
NO_FRAME = (0.0,) * 7 + (0, 0) + (0.0,) * 3 + (0,) + (0.0,) * 3


# `_nothing_ahead`: from vectors within the range below, the robust test's chord^2
# (r^2 - |l|^2) is within 50 u (|f|^2 + r^2) of the exact one for its rounded f and v,
# and the float64 sums here within 12 u a (|f|^2 + r^2): a margin of 2**-40 leaves
# no doubt. (`triangle._clear_miss` is the same look for triangles.)
AHEAD_MARGIN = 2.0**-40
AHEAD_F2, AHEAD_R, AHEAD_A = 2.0**400, 2.0**200, 2.0**10


@jit
def _nothing_ahead(px, py, pz, vx, vy, vz, cx, cy, cz, r):
    """Whether the robust test in float64 is sure to find no root t > 0 of the ray
    p + t v at the sphere: the line passes the centre farther than r, or the
    sphere lies wholly behind p, by far more than any rounding. False when unsure
    or out of range (the full test then decides): most rays miss most spheres."""
    fx, fy, fz = px - cx, py - cy, pz - cz
    f2 = fx * fx + fy * fy + fz * fz
    a = vx * vx + vy * vy + vz * vz
    rr = r * r
    if not (f2 <= AHEAD_F2 and abs(r) <= AHEAD_R and 1 / AHEAD_A <= a <= AHEAD_A):
        return False
    if not f2 >= 1 / AHEAD_F2:  # tiny, or p at the centre
        return False
    fv = fx * vx + fy * vy + fz * vz
    margin = AHEAD_MARGIN * (f2 + rr)
    # The line misses (|l|^2 > r^2); or p is outside (c = |f|^2 - r^2 > 0) and moving
    # away (b = 2 f.v > 0): both roots < 0. Both worked out, joined by `|` and `&`
    # rather than branches, which of them holds varying from sphere to sphere.
    misses = f2 * a - fv * fv - rr * a > margin * a
    behind = (f2 - rr > margin) & (fv > AHEAD_MARGIN * (f2 + a))
    return misses | behind


@jit
def sphere_first(method, px, py, pz, vx, vy, vz, cx, cy, cz, r, t_min, f32):
    """(t, frame): the first root t > t_min (>= 0) of the ray p + t v at the sphere,
    +inf for none, after a look (robust, float64) at whether it can have one; and
    the ray's `sphere_frame`, for `sphere_surface_in` (NO_FRAME if the look said none)."""
    if method == S_ROBUST and not f32 and _nothing_ahead(px, py, pz, vx, vy, vz, cx, cy, cz, r):
        return INF, NO_FRAME
    frame = sphere_frame(method, px, py, pz, vx, vy, vz, cx, cy, cz, r, f32)
    t1, t2 = sphere_roots_in(method, frame, f32)
    if t1 > t_min:
        return t1, frame
    return (t2 if t2 > t_min else INF), frame


@jit
def sphere_surface_in(method, px, py, pz, vx, vy, vz, t, cx, cy, cz, frame, f32):
    """`sphere_surface` for the root t, from the ray's `sphere_frame` (robust; the
    other methods do not read it)."""
    if method != S_ROBUST:
        x = _r(px + _r(t * vx, f32), f32)
        y = _r(py + _r(t * vy, f32), f32)
        z = _r(pz + _r(t * vz, f32), f32)
        return x, y, z, _r(x - cx, f32), _r(y - cy, f32), _r(z - cz, f32)
    # `lesson.sphere.sphere_offset`: l -+ h v from the centre, in the scaled frame.
    fx, fy, fz, vx, vy, vz, r, e, et, a, m, chord2, k, lx, ly, lz = frame
    t = _sc(t, et, f32)
    h = _unscale(_r(math.sqrt(_r(max(chord2, 0.0) / a, f32)), f32), k, f32)
    d_near = abs(_r(t - _r(-m - h, f32), f32))
    d_far = abs(_r(t - _r(-m + h, f32), f32))
    near = d_near < d_far or (
        d_near == d_far and _dot(fx, fy, fz, fx, fy, fz, f32) > _r(r * r, f32)
    )
    s = -h if near else h
    x = _unscale(_r(lx + _r(s * vx, f32), f32), e, f32)
    y = _unscale(_r(ly + _r(s * vy, f32), f32), e, f32)
    z = _unscale(_r(lz + _r(s * vz, f32), f32), e, f32)
    return _r(cx + x, f32), _r(cy + y, f32), _r(cz + z, f32), x, y, z


@jit
def sphere_surface(method, px, py, pz, vx, vy, vz, t, cx, cy, cz, r, f32):
    """(p1, p1 - center) for the root t, as six floats: `lesson.sphere.sphere_surface`."""
    frame = NO_FRAME
    if method == S_ROBUST:
        frame = sphere_frame(method, px, py, pz, vx, vy, vz, cx, cy, cz, r, f32)
    return sphere_surface_in(method, px, py, pz, vx, vy, vz, t, cx, cy, cz, frame, f32)


@jit
def plane_t(method, px, py, pz, vx, vy, vz, ax, ay, az, nx, ny, nz, f32):
    """t > 0 of the ray p + t v at the plane through a with normal n, +inf for none."""
    en = _exp(_max3(nx, ny, nz))
    nx, ny, nz = _sc(nx, en, f32), _sc(ny, en, f32), _sc(nz, en, f32)
    if method == P_DIFFERENCE:
        dx, dy, dz, _, e = _differences(ax, ay, az, px, py, pz, 0.0, f32)
        num = _dot(dx, dy, dz, nx, ny, nz, f32)
    else:
        e = _exp(max(_max3(ax, ay, az), _max3(px, py, pz))) - _top2(f32)
        num = _r(
            _dot(_sc(ax, e, f32), _sc(ay, e, f32), _sc(az, e, f32), nx, ny, nz, f32)
            - _dot(_sc(px, e, f32), _sc(py, e, f32), _sc(pz, e, f32), nx, ny, nz, f32),
            f32,
        )
    den = _dot(vx, vy, vz, nx, ny, nz, f32)
    if den == 0:  # parallel: +-inf or nan, a miss either way
        return INF
    k = _exp(abs(den))
    t = _r(num / _sc(den, k, f32), f32)
    return _unscale(t, e - k, f32) if t > 0 else INF


@jit
def unit(x, y, z, f32):
    """`lesson._vec.unit`: (x, y, z) / |(x, y, z)|, scaled first by a power of two."""
    e = _exp(_max3(x, y, z))
    x, y, z = _sc(x, e, f32), _sc(y, e, f32), _sc(z, e, f32)
    n = _r(math.sqrt(_dot(x, y, z, x, y, z, f32)), f32)
    return _r(_div(x, n), f32), _r(_div(y, n), f32), _r(_div(z, n), f32)


@jit
def reflect(vx, vy, vz, nx, ny, nz, f32):
    """`lesson.reflection.reflect_unit`: v - 2 (v . n) n."""
    s = _r(2 * _dot(vx, vy, vz, nx, ny, nz, f32), f32)
    return (
        _r(vx - _r(s * nx, f32), f32),
        _r(vy - _r(s * ny, f32), f32),
        _r(vz - _r(s * nz, f32), f32),
    )


@jit
def snell(vx, vy, vz, nx, ny, nz, eta, f32):
    """`lesson.refraction.snell` (vector): (v1x, v1y, v1z, tir) for unit v, n facing it."""
    cos_i = -_dot(vx, vy, vz, nx, ny, nz, f32)
    tx = _r(vx + _r(cos_i * nx, f32), f32)
    ty = _r(vy + _r(cos_i * ny, f32), f32)
    tz = _r(vz + _r(cos_i * nz, f32), f32)
    sin2_i = _dot(tx, ty, tz, tx, ty, tz, f32)
    eta2 = _r(eta * eta, f32)
    if _r(cos_i * cos_i, f32) < sin2_i:
        # Grazing: (1 - eta)(1 + eta) + eta^2 cos_i^2, each term to full precision.
        cos2_t = _r(
            _r(_r(1 - eta, f32) * _r(1 + eta, f32), f32) + _r(_r(eta2 * cos_i, f32) * cos_i, f32),
            f32,
        )
    else:
        cos2_t = _r(1 - _r(eta2 * sin2_i, f32), f32)
    tir = cos2_t <= 0
    if tir:
        x, y, z = reflect(vx, vy, vz, nx, ny, nz, f32)
    else:
        cos_t = _r(math.sqrt(max(cos2_t, 0.0)), f32)
        x = _r(_r(eta * tx, f32) - _r(cos_t * nx, f32), f32)
        y = _r(_r(eta * ty, f32) - _r(cos_t * ny, f32), f32)
        z = _r(_r(eta * tz, f32) - _r(cos_t * nz, f32), f32)
    x, y, z = unit(x, y, z, f32)
    return x, y, z, tir


@jit
def next_away(x, offset, f32):
    """x rounded one float further in the direction of `offset` (x itself for 0)."""
    if offset == 0:
        return x
    towards = INF if offset > 0 else -INF
    if f32:
        return float(np.nextafter(np.float32(x), np.float32(towards)))
    return float(np.nextafter(x, towards))


@jit
def fresnel(cos_i, eta):
    """`lesson.reflectance.fresnel`: the unpolarised reflectance R for a ray meeting
    the surface at cos_i >= 0 from the side of index n1, eta = n1 / n2; 1 on total
    internal reflection. In float64 whatever the rays' dtype: R is a probability."""
    sin2_t = eta * eta * (1 - cos_i) * (1 + cos_i)
    if sin2_t >= 1:
        return 1.0
    cos_t = math.sqrt(1 - sin2_t)
    # R_s and R_p divided through by n2, so that only eta appears.
    r_s = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    r_p = (eta * cos_t - cos_i) / (eta * cos_t + cos_i)
    return (r_s * r_s + r_p * r_p) / 2


@jit
def _mix32(x):
    """A 32-bit integer hash (Wellons' lowbias32): x in [0, 2^32), every input bit
    flips about half of the output bits. The products may overflow int64 and wrap;
    their low 32 bits, all that is kept, are right either way."""
    x ^= x >> 16
    x = (x * 0x7FEB352D) & 0xFFFFFFFF
    x ^= x >> 15
    x = (x * 0x846CA68B) & 0xFFFFFFFF
    x ^= x >> 16
    return x


@jit
def uniform(seed, ray, k):
    """A uniform random number in (0, 1) for event k of ray number `ray` (all
    integers >= 0, below 2^63): a counter-based generator, so every ray draws the
    same numbers in any order, on any number of threads and in either backend.
    Also runs on numpy int64 arrays (`uniform_array`).

    >>> 0 < uniform(7, 3, 0) < 1 and uniform(7, 3, 0) == uniform(7, 3, 0)
    True
    """
    h = _mix32((seed & 0xFFFFFFFF) ^ 0x9E3779B9)
    h = _mix32(h ^ ((seed >> 32) & 0xFFFFFFFF))
    h = _mix32(h ^ (ray & 0xFFFFFFFF))
    h = _mix32(h ^ ((ray >> 32) & 0xFFFFFFFF))
    h = _mix32(h ^ (k & 0xFFFFFFFF))
    return (h + 0.5) * 2.0**-32


_uniform_python = getattr(uniform, "py_func", uniform)


def uniform_array(seed, ray, k):
    """`uniform` as plain Python, for the numpy backend's arrays of rays. numpy
    warns when a product of int64 *scalars* wraps (arrays wrap silently); the
    wrapping is intended (see `_mix32`)."""
    with np.errstate(over="ignore"):
        return _uniform_python(seed, ray, k)
