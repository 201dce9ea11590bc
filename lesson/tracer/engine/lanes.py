"""The first segment of a block of rays against each triangle at once, for the vector units.

    watertight_first(o, d, i0, i1, geom, info) -> (first (T, i1 - i0), column (M,))

`trace_range` follows one ray at a time to its end. But every ray of a block
starts where it was given, so the first segment's watertight tests of the
block's rays against one triangle do not depend on one another: here they are
one loop over the rays per triangle, without a branch in its body, which LLVM
compiles to vector code (8 rays an instruction with AVX-512, 4 with AVX2).
first[c, i - i0] is the t of `triangle.framed_tuv` (watertight, float64) for
ray i of o, d (N, 3) and the triangle of column c, the scene's watertight
triangles in their order in the packed `geom` and `info`; column[j] is the
column of packed row j, -1 for the other objects.

The arithmetic is that of `triangle._scaled9` and `_watertight`, the same
operations in the same order, so the same bits (tests/test_lanes.py compares
them on the catalogue's triangle cases and on random ones), and the ray's frame
that of `triangle.ray_frame`, worked out once for all triangles. The scalar
test's first look, `_clear_miss`, is left out: it only saves the scaled test
where that test is sure to miss too (the edge functions' signs are those of
the unscaled ones, which it has found far from 0), so a loop that does every
step anyway gains nothing by it (it took a third of the loop's arithmetic).
What a loop cannot do without a branch, it flags: a difference that
overflows, a power of two outside float64's normal range (vertices or t far
beyond 2**300, or far within 2**-300); those few rays are done again by the
scalar code after the loop.

>>> o, d = np.tile([0.25, 0.25, 1.0], (8, 1)), np.tile([0.0, 0.0, -2.0], (8, 1))
>>> geom = np.zeros(12)
>>> geom[:9] = [0, 0, 0, 1, 0, 0, 0, 1, 0]  # one triangle in the plane z = 0
>>> first, column = watertight_first(o, d, 0, 8, geom, np.array([TRIANGLE, WATERTIGHT, 0]))
>>> first.tolist(), column.tolist()  # t in units of d
([[0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]], [0])

Compiled with numpy's error model (a division by 0 gives inf, as IEEE says,
where Python's model checks each division for 0 and raises: a branch that
keeps LLVM from vectorising). Without numba, plain Python (the tracer then
does not call it: one ray at a time is faster there).
"""

import math

import numpy as np

from .triangle import (
    _POW2,
    COMPILED,
    INF,
    TOP64,
    WATERTIGHT,
    _bits,
    _float,
    _max3,
    _permute,
    jit,
    ray_frame,
    triangle_t,
)

TRIANGLE, WIDTH = 2, 12  # engine.tracer's (it imports this module)

if COMPILED:
    from numba import njit

    def _vector(fn):
        return njit(cache=True, error_model="numpy")(fn)

else:

    def _vector(fn):
        return fn


@jit
def _exponent(big):
    """(e, ok): `triangle._exp(big)` for a normal float64 big (ok), without a branch."""
    if COMPILED:
        b = (_bits(big) >> 52) & 0x7FF
        return b - 1022, (b > 0) & (b < 0x7FF)
    ok = big != 0 and math.isfinite(big) and abs(big) >= 2.0**-1022
    return (math.frexp(big)[1] if ok else 0), ok


@jit
def _pow2(n):
    """(2**n, ok): `triangle._ldexp(x, n)` is x * 2**n when ok (n within the table).
    Compiled, 2**n is made from its bits (its exponent field n + 1023, its fraction
    0), the table's value: a load from the table in a vector loop is a gather, which
    took more time than the rest of a sphere's test."""
    ok = (n >= -1022) & (n <= 1023)
    n = min(max(n, -1022), 1023)
    if COMPILED:
        return _float((n + 1023) << 52), ok
    return _POW2[n + 1022], ok


@jit
def _edges(sx, sy, aa, ab, akz, ba, bb, bkz, ca, cb, ckz):
    """The edge functions (u, v, w) of the vertices a, b, c sheared by the ray's frame."""
    Ax, Ay = aa - sx * akz, ab - sy * akz
    Bx, By = ba - sx * bkz, bb - sy * bkz
    Cx, Cy = ca - sx * ckz, cb - sy * ckz
    return Bx * Cy - By * Cx, Cx * Ay - Cy * Ax, Ax * By - Ay * Bx


@_vector
def _frame_lanes(dx, dy, dz, sx, sy, sz, kz, swap, ev, flag):
    """`triangle.ray_frame` of the directions (dx, dy, dz)[i] (float64): (sx, sy, sz,
    kz, swap, ev)[i]; flag[i] where its powers of two leave the table."""
    for i in range(len(flag)):
        e, ok_e = _exponent(_max3(dx[i], dy[i], dz[i]))
        scale, ok_scale = _pow2(-e)
        vx, vy, vz = dx[i] * scale, dy[i] * scale, dz[i] * scale
        # `triangle._shear`: the largest |component| last, x and y swapped if it is < 0.
        k = 0
        k = 1 if abs(vy) > abs(vx) else k
        k = 2 if abs(vz) > abs(vy if k == 1 else vx) else k
        w_ = (vx if k == 0 else (vy if k == 1 else vz)) < 0
        va, vb, vkz = _permute(k, w_, vx, vy, vz)
        s = 1 / vkz
        sx[i], sy[i], sz[i] = va * s, vb * s, s
        kz[i], swap[i], ev[i] = k, w_, e
        flag[i] = not (ok_e & ok_scale)


@_vector
def _watertight_lanes(ox, oy, oz, sx, sy, sz, kz, swap, ev, q, t, flag):
    """t[i] for the rays of origin (ox, oy, oz)[i] and frame (sx, sy, sz, kz, swap,
    ev)[i] against the triangle q (9,); flag[i] where the scalar test must decide."""
    q1x, q1y, q1z, q2x, q2y, q2z, q3x, q3y, q3z = (q[0], q[1], q[2], q[3], q[4], q[5], q[6],
                                                   q[7], q[8])  # fmt: skip
    for i in range(len(t)):
        k, w_, sxi, syi = kz[i], swap[i] != 0, sx[i], sy[i]
        # The differences q - o, permuted into the ray's frame.
        aa, ab, akz = _permute(k, w_, q1x - ox[i], q1y - oy[i], q1z - oz[i])
        ba, bb, bkz = _permute(k, w_, q2x - ox[i], q2y - oy[i], q2z - oz[i])
        ca, cb, ckz = _permute(k, w_, q3x - ox[i], q3y - oy[i], q3z - oz[i])
        # `_scaled9` (no difference overflowed: else flagged) and `_watertight`.
        big = max(_max3(aa, ab, akz), max(_max3(ba, bb, bkz), _max3(ca, cb, ckz)))
        eb, ok_big = _exponent(big)
        e = eb - TOP64
        scale, ok_scale = _pow2(-e)
        aa, ab, akz = aa * scale, ab * scale, akz * scale
        ba, bb, bkz = ba * scale, bb * scale, bkz * scale
        ca, cb, ckz = ca * scale, cb * scale, ckz * scale
        u, v, w = _edges(sxi, syi, aa, ab, akz, ba, bb, bkz, ca, cb, ckz)
        miss = ((u < 0) | (v < 0) | (w < 0)) & ((u > 0) | (v > 0) | (w > 0))
        det = (u + v) + w
        t1 = ((((u * akz) + (v * bkz)) + (w * ckz)) * sz[i]) * (1 / det)
        hit = (not miss) & (det != 0) & (t1 > 0)
        back, ok_back = _pow2(e - ev[i])
        t[i] = t1 * back if hit else INF
        # (An edge function of 0, which may have underflowed: the scalar test decides.)
        zero = (u == 0) | (v == 0) | (w == 0)
        flag[i] = not (ok_big & ok_scale & (ok_back | (not hit)) & (big < INF) & (not zero))


@jit
def watertight_first(o, d, i0, i1, geom, info):
    """(first, column): the first segment's watertight t of rays i0 to i1 - 1 at each
    of the scene's watertight triangles (see the module)."""
    n, m = i1 - i0, len(info) // 3
    column = np.full(m, -1, dtype=np.int64)
    count = 0
    for j in range(m):
        if info[3 * j] == TRIANGLE and info[3 * j + 1] == WATERTIGHT:
            column[j] = count
            count += 1
    # The rays as columns (contiguous rows: what the vector loops read), room for their frames.
    rays = np.empty((9, n))
    for c in range(3):
        for i in range(n):
            rays[c, i], rays[3 + c, i] = o[i0 + i, c], d[i0 + i, c]
    ints, flag = frame_columns(rays)
    first = np.empty((count, n))
    for j in range(m):
        if column[j] >= 0:
            t_column(rays, ints, flag, geom[WIDTH * j : WIDTH * j + 9], first[column[j]])
    return first, column


@jit
def frame_columns(rays):
    """(ints (3, n), flag (n,)): the frames (`triangle.ray_frame`) of the directions
    rays[3:6], (sx, sy, sz) written to rays[6:9] and (kz, swap, ev) to ints; flag is
    room for `t_column`."""
    n = rays.shape[1]
    ints = np.empty((3, n), dtype=np.int64)
    flag = np.empty(n, dtype=np.bool_)
    _frame_lanes(rays[3], rays[4], rays[5], rays[6], rays[7], rays[8], ints[0], ints[1],
                 ints[2], flag)  # fmt: skip
    for i in range(n):
        if flag[i]:
            ev, _, _, _, kz, swap, sx, sy, sz = ray_frame(rays[3, i], rays[4, i], rays[5, i],
                                                          False)  # fmt: skip
            rays[6, i], rays[7, i], rays[8, i] = sx, sy, sz
            ints[0, i], ints[1, i], ints[2, i] = kz, swap, ev
    return ints, flag


@jit
def t_column(rays, ints, flag, q, t):
    """t[i]: the watertight t of ray i of the columns (framed by `frame_columns`) at the
    triangle q (9,), by the vector loop, and by the scalar test for the rays it flags."""
    _watertight_lanes(rays[0], rays[1], rays[2], rays[6], rays[7], rays[8], ints[0], ints[1],
                      ints[2], q, t, flag)  # fmt: skip
    for i in range(len(t)):
        if flag[i]:
            t[i] = triangle_t(WATERTIGHT, rays[0, i], rays[1, i], rays[2, i], rays[3, i],
                              rays[4, i], rays[5, i], q[0], q[1], q[2], q[3], q[4], q[5], q[6],
                              q[7], q[8], False)  # fmt: skip
