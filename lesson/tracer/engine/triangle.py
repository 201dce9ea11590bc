"""Scalar ray-triangle kernels: one ray, one triangle, plain Python on floats.

    triangle_tuv(method_id, ox, oy, oz, dx, dy, dz,
                 q1x, q1y, q1z, q2x, q2y, q2z, q3x, q3y, q3z, f32=False) -> (t, t2, t3)
    triangle_t(same arguments) -> t

t is +inf (and t2 = t3 = 0) for a miss; method ids SOLVE, MOLLER_TRUMBORE,
WATERTIGHT = 0, 1, 2 (`METHOD_IDS` maps the names of `lesson.triangle.METHODS`
to them). Arguments are Python/numpy float64 scalars; `f32=True` says that
they hold float32 values and rounds every operation to float32 (an operation
done in float64 on float32 operands and rounded once to float32 gives the
float32 result, 53 >= 2 * 24 + 2), reproducing `triangle_hits` on float32
arrays.

The same decisions and, within a few ulps, the same numbers as the numpy
kernel `lesson.triangle.triangle_hits` (tests/test_mesh.py compares them on
the catalogue's triangle cases and random ones): the same power-of-two
scaling of the differences (so triangles of any size in the float range
work), the same order of operations, and for the watertight method the same
exact edge-function decisions (with float32's redo in float64 of an edge
function that came out 0). In float64 the watertight test first looks without
the scaling (`_clear_miss`): two edge functions of opposite signs by far more
than any rounding are a miss whatever the rounding, and most tests are such
misses; anything closer goes through the full test. "solve" is LU with partial pivoting written out,
as LAPACK's gesv does it; its decisions agree except where the exact answer
lies within rounding of an edge.

numba compiles these (`njit(cache=True)`) when it is importable and
LESSON_NUMBA is not "0"; without it they run as Python. The compiled
functions keep the Python one as `.py_func`.
"""

import math
import os
from pathlib import Path

import numpy as np

SOLVE, MOLLER_TRUMBORE, WATERTIGHT = 0, 1, 2
METHOD_IDS = {"solve": SOLVE, "moller-trumbore": MOLLER_TRUMBORE, "watertight": WATERTIGHT}
MT_EPSILON = 1e-6  # lesson.triangle.MT_EPSILON
# `lesson._vec.exponent(big, degree=3)`: finfo.maxexp // 3 - 3.
TOP64, TOP32 = 1024 // 3 - 3, 128 // 3 - 3
MAXEXP64, MAXEXP32 = 1024, 128
# The smallest magnitude that rounds to inf in float32: 2**128 - 2**103.
F32_OVERFLOW = 3.4028235677973366e38
INF = math.inf


def _drop_stale_caches():
    """numba's `cache=True` checks only each function's own file: after an edit of a
    kernel here, the tracer in tracer.py, cached with the old kernel compiled into
    it, would go on running the old one. So when any engine source is newer than
    the oldest cached function, every cached function of the engine is dropped
    (numba compiles them again on first use)."""
    here = Path(__file__).parent
    try:
        cached = [p for p in (here / "__pycache__").glob("*.nb[ic]")]
        if cached and max(p.stat().st_mtime for p in here.glob("*.py")) > min(
            p.stat().st_mtime for p in cached
        ):
            for p in cached:
                p.unlink(missing_ok=True)
    except OSError:  # a read-only install: its sources never change
        pass


def _numba_jit():
    if os.environ.get("LESSON_NUMBA", "") == "0":
        return None
    _drop_stale_caches()
    try:
        from numba import njit
    except ImportError:
        return None
    return njit(cache=True)


_JIT = _numba_jit()


def jit(fn):
    """`fn` compiled by numba (cached on disk) if numba is present, else `fn` itself."""
    return fn if _JIT is None else _JIT(fn)


COMPILED = _JIT is not None


@jit
def _r(x, f32):
    """x, or x rounded to float32 when f32 (as a float64 holding that value)."""
    if f32:
        if abs(x) >= F32_OVERFLOW:
            return math.copysign(INF, x)
        return _to_f32(x)
    return x


if COMPILED:

    @jit
    def _to_f32(x):
        return float(np.float32(x))

else:
    import struct

    _pack = struct.Struct("f")

    def _to_f32(x):
        return _pack.unpack(_pack.pack(x))[0]


@jit
def ldexp(x, n):
    """x * 2**n: exact, +-inf beyond the float64 range (math.ldexp would raise)."""
    if x == 0 or not math.isfinite(x):
        return x
    ex = math.frexp(x)[1]
    if ex + n > MAXEXP64:
        return math.copysign(INF, x)
    return math.ldexp(x, n)


@jit
def _unscale(x, n, f32):
    return _r(_ldexp(x, n), f32)


if COMPILED:
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    @intrinsic
    def _bits(typingctx, x):
        """The 64 bits of the float64 x, as an integer."""

        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], ir.IntType(64))

        return types.int64(types.float64), codegen

    @intrinsic
    def _float(typingctx, bits):
        """The float64 whose 64 bits are the integer `bits` (`_bits` undone)."""

        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], ir.DoubleType())

        return types.float64(types.int64), codegen

else:

    def _bits(x):
        return 0  # never called: `_exp` takes frexp's way in plain Python

    def _float(bits):
        return 0.0  # never called: `lanes._pow2` reads the table in plain Python


@jit
def _exp(big):
    """`lesson._vec.exponent(big)`: the e with big * 2**-e in [0.5, 1) (0 for 0, inf,
    nan). Compiled, the exponent field of a normal number is read from its bits
    (a call of frexp costs more than the rest of a scaling)."""
    if COMPILED:
        b = (_bits(big) >> 52) & 0x7FF
        if 0 < b < 0x7FF:
            return b - 1022
    if big == 0 or not math.isfinite(big):
        return 0
    return math.frexp(big)[1]


# 2**n for n in [-1022, 1023]: x * 2**n is then exactly ldexp(x, n), correctly
# rounded into the subnormals and +-inf beyond the range as ldexp is (2**n is
# exact), at the cost of a multiplication instead of two calls into libm.
_POW2 = np.ldexp(1.0, np.arange(-1022, 1024))
if not COMPILED:  # plain Python: floats, not numpy scalars
    _POW2 = _POW2.tolist()


@jit
def _ldexp(x, n):
    if -1022 <= n <= 1023:
        return x * _POW2[n + 1022]
    return ldexp(x, n)


@jit
def _max3(a, b, c):
    m = abs(a)
    if abs(b) > m:
        m = abs(b)
    if abs(c) > m:
        m = abs(c)
    return m


@jit
def _diff(p, o, k, f32):
    """p - o, or p / 2 - o / 2 when k (a difference overflowed)."""
    if k:
        return _r(_r(p * 0.5, f32) - _r(o * 0.5, f32), f32)
    return _r(p - o, f32)


@jit
def _scaled9(p1x, p1y, p1z, o1x, o1y, o1z, p2x, p2y, p2z, o2x, o2y, o2z,
             p3x, p3y, p3z, o3x, o3y, o3z, f32):  # fmt: skip
    """The three differences p_i - o_i scaled as `lesson._vec.differences(..., degree=3)`:
    (9 coordinates, e)."""
    k = 0
    for _ in range(2):
        d0 = _diff(p1x, o1x, k, f32)
        d1 = _diff(p1y, o1y, k, f32)
        d2 = _diff(p1z, o1z, k, f32)
        d3 = _diff(p2x, o2x, k, f32)
        d4 = _diff(p2y, o2y, k, f32)
        d5 = _diff(p2z, o2z, k, f32)
        d6 = _diff(p3x, o3x, k, f32)
        d7 = _diff(p3y, o3y, k, f32)
        d8 = _diff(p3z, o3z, k, f32)
        big = max(_max3(d0, d1, d2), _max3(d3, d4, d5), _max3(d6, d7, d8))
        if math.isfinite(big) or k == 1 or math.isnan(big):
            break
        k = 1
    top = TOP32 if f32 else TOP64
    e = _exp(big) - top
    return (
        _r(_ldexp(d0, -e), f32),
        _r(_ldexp(d1, -e), f32),
        _r(_ldexp(d2, -e), f32),
        _r(_ldexp(d3, -e), f32),
        _r(_ldexp(d4, -e), f32),
        _r(_ldexp(d5, -e), f32),
        _r(_ldexp(d6, -e), f32),
        _r(_ldexp(d7, -e), f32),
        _r(_ldexp(d8, -e), f32),
        e + k,
    )


@jit
def _permute(kz, swap, x, y, z):
    """(x, y, z) permuted so that the last is component kz, the first two the others
    in cyclic order, swapped when `swap` (`lesson.triangle._permutation`)."""
    # Selects rather than branches: kz and swap vary from ray to ray.
    a = y if kz == 0 else (z if kz == 1 else x)
    b = z if kz == 0 else (x if kz == 1 else y)
    c = x if kz == 0 else (y if kz == 1 else z)
    return (b if swap else a), (a if swap else b), c


@jit
def _shear(vx, vy, vz, f32):
    """The watertight test's frame for the ray direction v: (kz, swap, sx, sy, sz)."""
    # kz: v's largest |component| (the first of equal ones, as np.argmax); x and y
    # swapped when v_kz < 0, which keeps the winding.
    kz = 0
    if abs(vy) > abs(vx):
        kz = 1
    if abs(vz) > abs(vy if kz == 1 else vx):
        kz = 2
    vkz = vx if kz == 0 else (vy if kz == 1 else vz)
    swap = vkz < 0
    va, vb, vkz = _permute(kz, swap, vx, vy, vz)
    sz = _r(1 / vkz, f32)
    return kz, swap, _r(va * sz, f32), _r(vb * sz, f32), sz


# `_clear_miss`: the float64 edge functions, from vertices within the range below,
# are within 8 u (|B_x| |C_y| + |B_y| |C_x|) <= 2**-50 N_B N_C of the exact ones (and
# likewise v, w); a margin of 2**-40 of that, plus room for underflow, leaves no doubt.
MISS_MARGIN = 2.0**-40
MISS_RANGE = 2.0**300
MISS_SLACK, MISS_FLOOR = 2.0**-1000, 2.0**-1060


@jit
def _clear_miss(kz, swap, sx, sy, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Whether the watertight test (float64) is sure to miss the triangle of vertices
    a, b, c (= q - o, unscaled, as rounded): two edge functions of opposite signs by
    far more than their rounding error, computed without the scaling, which a power
    of two leaves exact. False when unsure, or out of the range where the bound
    holds: the full test then decides. (A cheap first look: most tests miss.)"""
    aa, ab, akz = _permute(kz, swap, ax, ay, az)
    ba, bb, bkz = _permute(kz, swap, bx, by, bz)
    ca, cb, ckz = _permute(kz, swap, cx, cy, cz)
    Ax, Ay = aa - sx * akz, ab - sy * akz
    Bx, By = ba - sx * bkz, bb - sy * bkz
    Cx, Cy = ca - sx * ckz, cb - sy * ckz
    u = Bx * Cy - By * Cx
    v = Cx * Ay - Cy * Ax
    w = Ax * By - Ay * Bx
    # N: a bound on |X| + |Y| of each sheared vertex (and its rounding).
    s = abs(sx) + abs(sy)
    na = abs(aa) + abs(ab) + s * abs(akz)
    nb = abs(ba) + abs(bb) + s * abs(bkz)
    nc = abs(ca) + abs(cb) + s * abs(ckz)
    top = max(na, nb, nc)
    if not top <= MISS_RANGE:  # too large, or inf / NaN
        return False
    slack = MISS_SLACK * top * top + MISS_FLOOR
    eu = MISS_MARGIN * nb * nc + slack
    ev = MISS_MARGIN * nc * na + slack
    ew = MISS_MARGIN * na * nb + slack
    # `|` and `&`, not `or` and `and`: the signs vary from test to test, and a branch
    # on each would often be mispredicted (measured on exercise 4's rays: 22 -> 13 ns
    # a test, the tracer's first hits 117 -> 80 ns a ray).
    return ((u < -eu) | (v < -ev) | (w < -ew)) & ((u > eu) | (v > ev) | (w > ew))


# Sheared x and y all below TINY_XY (in the frame scaled to the triangle's largest
# |coordinate|) square below float64's normal range: an edge function of 0 there is
# taken again on them scaled up (`lesson.triangle.TINY_XY`, the same bound).
TINY_XY = 2.0**-300


@jit
def _watertight(kz, swap, sx, sy, sz, ax, ay, az, bx, by, bz, cx, cy, cz, f32):
    """`lesson.triangle._watertight` on one ray, in its frame `_shear(v)`, and
    one triangle: (t1, t2, t3, hit)."""
    aa, ab, akz = _permute(kz, swap, ax, ay, az)
    ba, bb, bkz = _permute(kz, swap, bx, by, bz)
    ca, cb, ckz = _permute(kz, swap, cx, cy, cz)
    Ax = _r(aa - _r(sx * akz, f32), f32)
    Ay = _r(ab - _r(sy * akz, f32), f32)
    Bx = _r(ba - _r(sx * bkz, f32), f32)
    By = _r(bb - _r(sy * bkz, f32), f32)
    Cx = _r(ca - _r(sx * ckz, f32), f32)
    Cy = _r(cb - _r(sy * ckz, f32), f32)
    u = _r(_r(Bx * Cy, f32) - _r(By * Cx, f32), f32)
    v = _r(_r(Cx * Ay, f32) - _r(Cy * Ax, f32), f32)
    w = _r(_r(Ax * By, f32) - _r(Ay * Bx, f32), f32)
    if (u == 0) | (v == 0) | (w == 0):
        if f32:
            # An edge function of exactly 0 may be a float32 rounding: redo in float64.
            u = _r(Bx * Cy - By * Cx, f32)
            v = _r(Cx * Ay - Cy * Ax, f32)
            w = _r(Ax * By - Ay * Bx, f32)
        else:
            # ... or the underflow of products of sheared x and y far below the scale,
            # which is the largest |coordinate| (a triangle far smaller than its
            # distance): those alone by their own power of two, exactly (`TINY_XY`).
            big = max(_max3(Ax, Ay, Bx), _max3(By, Cx, Cy))
            if 0 < big < TINY_XY:
                e = _exp(big)
                Ax, Ay, Bx = _ldexp(Ax, -e), _ldexp(Ay, -e), _ldexp(Bx, -e)
                By, Cx, Cy = _ldexp(By, -e), _ldexp(Cx, -e), _ldexp(Cy, -e)
                u, v, w = Bx * Cy - By * Cx, Cx * Ay - Cy * Ax, Ax * By - Ay * Bx
    if ((u < 0) | (v < 0) | (w < 0)) & ((u > 0) | (v > 0) | (w > 0)):  # (see _clear_miss)
        return INF, 0.0, 0.0, False
    det = _r(_r(u + v, f32) + w, f32)
    if det == 0:
        return INF, 0.0, 0.0, False
    inv_det = _r(1 / det, f32)
    s = _r(_r(_r(u * akz, f32) + _r(v * bkz, f32), f32) + _r(w * ckz, f32), f32)
    t1 = _r(_r(s * sz, f32) * inv_det, f32)
    return t1, _r(v * inv_det, f32), _r(w * inv_det, f32), True


@jit
def _dot(ax, ay, az, bx, by, bz, f32):
    return _r(_r(_r(ax * bx, f32) + _r(ay * by, f32), f32) + _r(az * bz, f32), f32)


@jit
def _cross(ax, ay, az, bx, by, bz, f32):
    return (
        _r(_r(ay * bz, f32) - _r(az * by, f32), f32),
        _r(_r(az * bx, f32) - _r(ax * bz, f32), f32),
        _r(_r(ax * by, f32) - _r(ay * bx, f32), f32),
    )


@jit
def _inside(t2, t3, f32):
    return (t2 >= 0) & (t3 >= 0) & (_r(t2 + t3, f32) <= 1)


@jit
def _moller_trumbore(vx, vy, vz, sx, sy, sz, e1x, e1y, e1z, e2x, e2y, e2z, e, ev, f32):
    """`lesson.triangle._moller_trumbore`: s = p0 - q1, e1, e2 scaled by 2**-e, v by 2**-ev."""
    px, py, pz = _cross(vx, vy, vz, e2x, e2y, e2z, f32)
    det = _dot(e1x, e1y, e1z, px, py, pz, f32)
    if not abs(_unscale(det, 2 * e + ev, f32)) >= _r(MT_EPSILON, f32):
        return INF, 0.0, 0.0, False
    inv_det = _r(1 / det, f32)
    t2 = _r(_dot(sx, sy, sz, px, py, pz, f32) * inv_det, f32)
    qx, qy, qz = _cross(sx, sy, sz, e1x, e1y, e1z, f32)
    t3 = _r(_dot(vx, vy, vz, qx, qy, qz, f32) * inv_det, f32)
    t1 = _r(_dot(e2x, e2y, e2z, qx, qy, qz, f32) * inv_det, f32)
    return t1, t2, t3, _inside(t2, t3, f32)


@jit
def _solve(vx, vy, vz, sx, sy, sz, e1x, e1y, e1z, e2x, e2y, e2z, f32):
    """`lesson.triangle._solve`: [v, -e1, -e2] (t1, t2, t3) = s by LU with partial pivoting."""
    # Rows of the matrix M = [v, -e1, -e2] and the right side s.
    r0 = (vx, -e1x, -e2x, sx)
    r1 = (vy, -e1y, -e2y, sy)
    r2 = (vz, -e1z, -e2z, sz)
    sign = 1.0
    # Column 0: the largest |pivot| (the first of equal ones, as idamax).
    if abs(r1[0]) > abs(r0[0]) and abs(r1[0]) >= abs(r2[0]):
        r0, r1 = r1, r0
        sign = -sign
    elif abs(r2[0]) > abs(r0[0]) and abs(r2[0]) > abs(r1[0]):
        r0, r2 = r2, r0
        sign = -sign
    p0 = r0[0]
    if p0 != 0:
        inv = _r(1 / p0, f32)
        l1 = _r(r1[0] * inv, f32)
        l2 = _r(r2[0] * inv, f32)
    else:
        l1 = l2 = 0.0
    a11 = _r(r1[1] - _r(l1 * r0[1], f32), f32)
    a12 = _r(r1[2] - _r(l1 * r0[2], f32), f32)
    b1 = _r(r1[3] - _r(l1 * r0[3], f32), f32)
    a21 = _r(r2[1] - _r(l2 * r0[1], f32), f32)
    a22 = _r(r2[2] - _r(l2 * r0[2], f32), f32)
    b2 = _r(r2[3] - _r(l2 * r0[3], f32), f32)
    if abs(a21) > abs(a11):
        a11, a12, b1, a21, a22, b2 = a21, a22, b2, a11, a12, b1
        sign = -sign
    if a11 != 0:
        l = _r(a21 * _r(1 / a11, f32), f32)
    else:
        l = 0.0
    a22 = _r(a22 - _r(l * a12, f32), f32)
    b2 = _r(b2 - _r(l * b1, f32), f32)
    det = _r(_r(_r(p0 * a11, f32) * a22, f32) * sign, f32)
    if det == 0:
        return INF, 0.0, 0.0, False
    t3 = _r(b2 / a22, f32)
    t2 = _r(_r(b1 - _r(a12 * t3, f32), f32) / a11, f32)
    t1 = _r(_r(_r(r0[3] - _r(r0[1] * t2, f32), f32) - _r(r0[2] * t3, f32), f32) / p0, f32)
    return t1, t2, t3, _inside(t2, t3, f32)


@jit
def ray_frame(dx, dy, dz, f32):
    """What every triangle test of the ray direction d shares:
    (ev, vx, vy, vz, kz, swap, sx, sy, sz), v = d scaled by 2**-ev, then `_shear(v)`."""
    # v0 need not have unit length: scaled on its own, t1 is then in units of 2**ev v0.
    ev = _exp(_max3(dx, dy, dz))
    vx, vy, vz = _r(_ldexp(dx, -ev), f32), _r(_ldexp(dy, -ev), f32), _r(_ldexp(dz, -ev), f32)
    kz, swap, sx, sy, sz = _shear(vx, vy, vz, f32)
    return ev, vx, vy, vz, kz, swap, sx, sy, sz


@jit
def triangle_tuv(method_id, ox, oy, oz, dx, dy, dz,
                 q1x, q1y, q1z, q2x, q2y, q2z, q3x, q3y, q3z, f32=False):  # fmt: skip
    """(t, t2, t3) of the ray o + t d at the triangle q1 q2 q3 (t = +inf, t2 = t3 = 0 for a miss).

    `lesson.triangle.triangle_hits` on one ray and one triangle: t in units of
    d, edges and corners count, t > 0 only.
    """
    ev, vx, vy, vz, kz, swap, sx, sy, sz = ray_frame(dx, dy, dz, f32)
    return framed_tuv(method_id, ox, oy, oz, ev, vx, vy, vz, kz, swap, sx, sy, sz,
                      q1x, q1y, q1z, q2x, q2y, q2z, q3x, q3y, q3z, f32)  # fmt: skip


@jit
def framed_tuv(method_id, ox, oy, oz, ev, vx, vy, vz, kz, swap, sx, sy, sz,
               q1x, q1y, q1z, q2x, q2y, q2z, q3x, q3y, q3z, f32):  # fmt: skip
    """`triangle_tuv` of the ray from o in the frame `ray_frame(d)` (a BVH's leaves
    test one ray against many triangles: the frame is worked out once)."""
    if method_id == WATERTIGHT:
        if not f32 and _clear_miss(kz, swap, sx, sy, q1x - ox, q1y - oy, q1z - oz,
                                   q2x - ox, q2y - oy, q2z - oz, q3x - ox, q3y - oy,
                                   q3z - oz):  # fmt: skip
            return INF, 0.0, 0.0
        ax, ay, az, bx, by, bz, cx, cy, cz, e = _scaled9(
            q1x, q1y, q1z, ox, oy, oz, q2x, q2y, q2z, ox, oy, oz, q3x, q3y, q3z, ox, oy, oz, f32
        )
        t1, t2, t3, hit = _watertight(kz, swap, sx, sy, sz, ax, ay, az, bx, by, bz, cx, cy, cz,
                                      f32)  # fmt: skip
    elif method_id == MOLLER_TRUMBORE:
        # t = o - q1 (Moller and Trumbore's T), e1, e2 the edges from q1.
        tx, ty, tz, e1x, e1y, e1z, e2x, e2y, e2z, e = _scaled9(
            ox,
            oy,
            oz,
            q1x,
            q1y,
            q1z,
            q2x,
            q2y,
            q2z,
            q1x,
            q1y,
            q1z,
            q3x,
            q3y,
            q3z,
            q1x,
            q1y,
            q1z,
            f32,
        )
        t1, t2, t3, hit = _moller_trumbore(
            vx, vy, vz, tx, ty, tz, e1x, e1y, e1z, e2x, e2y, e2z, e, ev, f32
        )
    else:
        tx, ty, tz, e1x, e1y, e1z, e2x, e2y, e2z, e = _scaled9(
            q1x,
            q1y,
            q1z,
            ox,
            oy,
            oz,
            q2x,
            q2y,
            q2z,
            q1x,
            q1y,
            q1z,
            q3x,
            q3y,
            q3z,
            q1x,
            q1y,
            q1z,
            f32,
        )
        t1, t2, t3, hit = _solve(vx, vy, vz, tx, ty, tz, e1x, e1y, e1z, e2x, e2y, e2z, f32)
    if not (hit & (t1 > 0)):
        return INF, 0.0, 0.0
    return _unscale(t1, e - ev, f32), t2, t3


@jit
def triangle_t(method_id, ox, oy, oz, dx, dy, dz,
               q1x, q1y, q1z, q2x, q2y, q2z, q3x, q3y, q3z, f32=False):  # fmt: skip
    """t of the ray o + t d at the triangle q1 q2 q3, +inf for a miss (see `triangle_tuv`)."""
    return triangle_tuv(
        method_id, ox, oy, oz, dx, dy, dz, q1x, q1y, q1z, q2x, q2y, q2z, q3x, q3y, q3z, f32
    )[0]
