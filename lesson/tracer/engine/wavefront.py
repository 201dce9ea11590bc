"""Mirror spheres in vector loops: a block of rays followed bounce by bounce.

    mirror_spheres(i0, i1, o, d, geom, info, ...) -> redo (i1 - i0,) bool

`trace_range` follows one ray to its end, then the next. Among robust spheres
each segment is a chain of divisions and square roots (the frame's scaling,
the roots, the hit point's offset from the centre, the unit normal), each
waiting for the one before, so one ray at a time keeps the vector units idle.
But the rays of a block do not depend on one another: here they go together,
bounce by bounce (a wavefront). At each bounce every ray still going is tested
against each sphere in one vector loop over the rays; then the spheres hit
give the rays' points, normals and reflections in another; then the events
are written, the next origins spawned, and the rays that missed dropped (the
bounce is every ray's event number, since they all started together).

The arithmetic is that of `kernels.sphere_frame`, `sphere_roots_in`,
`sphere_first`, `sphere_surface_in`, `unit`, `reflect` and `tracer._spawn`
(robust, float64): the same operations in the same order, so the same bits
(tests/test_wavefront.py compares the two tracers on random scenes and on
the stiff ones). `sphere_first`'s first look, `_nothing_ahead`, is left out:
it only answers "no root ahead" where the full test finds none too, and a
loop that does every step anyway gains nothing by it. What a loop cannot do
without a branch, it flags: a difference that overflows, a power of two
outside float64's normal range (a scene far within 2**-500, whose frames would
be scaled up beyond 2**1023), a normal of length 0. A flagged ray leaves the
wavefront, and `trace_range` traces it again from its start, one ray at a time.

The tracer uses it for blocks of `tracer.LANES_MIN` rays or more in a scene
of robust spheres only, every one a mirror for every ray of the block, under
the "exclude" or "t_min" spawn rule. Exercise 6's 1e5 rays, every bounce, one
thread: `trace_many` twice as fast through here as one ray at a time (1.56 and
3.17 Mrays/s, medians of 20 interleaved calls in one run, `tracer.LANES_MAX` 0
and 20; `benchmarks/peers.py`'s "exercise 6" row sets it against Mitsuba). Glass,
the other methods, float32 and the "offset" rule stay with the one-ray tracer.

>>> o, d = np.tile([0.0, 0.0, 3.0], (8, 1)), np.tile([0.0, 0.0, -1.0], (8, 1))
>>> geom, info = np.array([0.0, 0, 0, 1] + [0.0] * 8), np.array([SPHERE, 2, 0])  # robust
>>> out = [np.zeros((8, 3)), np.zeros((8, 3))]
>>> out += [np.zeros(8, dtype=t) for t in (np.int64, np.int8, np.int64, np.int64)]
>>> redo = mirror_spheres(0, 8, o, d, geom, info, EXCLUDE, 0.0, 0.0, 2.0**-40, 1, False, *out)
>>> points, dirs, hits, events, count, faces = out
>>> bool(redo.any()), count.tolist(), points[0].tolist(), dirs[0].tolist()
(False, [1, 1, 1, 1, 1, 1, 1, 1], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0])
"""

import math

import numpy as np

from .kernels import TOP2_64
from .lanes import _exponent, _pow2, _vector
from .triangle import COMPILED, INF, _max3, jit

# engine.tracer's numbering (it imports this module; tests/test_wavefront.py checks them).
SPHERE, EXCLUDE, REFLECT, WIDTH = 0, 0, 0, 12
# The state's rows: the origin, the direction, the last hit point p1 (where a
# sphere left inwards is met again), the best t; then what a bounce gives: the
# hit point and the new direction; the centre and radius of the sphere hit.
O, D, P1, BEST, P, V, C, R = 0, 3, 6, 9, 10, 13, 16, 19
ROWS = 20


if COMPILED:
    from numba import njit

    def _inline(fn):
        # Inlined by numba into the loops (LLVM leaves a call of a function this large,
        # and a loop with a call is not vectorised), with numpy's error model: Python's
        # checks each division for 0, a branch that would keep the loop scalar too.
        return njit(cache=True, error_model="numpy", inline="always")(fn)

else:

    def _inline(fn):
        return fn


@_inline
def _choose(first, ax, ay, az, bx, by, bz):
    """a if first else b, component by component."""
    return (ax if first else bx), (ay if first else by), (az if first else bz)


@_inline
def _frame(px, py, pz, vx, vy, vz, cx, cy, cz, r):
    """`kernels.sphere_frame` (robust, float64) of the ray p + t v at the sphere
    (c, r), and whether every power of two it takes was in the table (ok)."""
    fx, fy, fz = px - cx, py - cy, pz - cz
    # `kernels._differences`: f and r scaled together (an overflow of f: not ok).
    big = max(_max3(fx, fy, fz), abs(r))
    e0, ok_e = _exponent(big)
    e = e0 - TOP2_64
    s, ok_s = _pow2(-e)
    fx, fy, fz, r = fx * s, fy * s, fz * s, r * s
    ev, ok_v = _exponent(_max3(vx, vy, vz))
    sv, ok_sv = _pow2(-ev)
    vx, vy, vz = vx * sv, vy * sv, vz * sv
    a = (vx * vx + vy * vy) + vz * vz
    # `kernels._perpendicular`: the line's nearest point l to the centre, and r^2 - l.l.
    m = ((fx * vx + fy * vy) + fz * vz) / a
    lx, ly, lz = fx - m * vx, fy - m * vy, fz - m * vz
    k0, ok_k = _exponent(max(_max3(lx, ly, lz), r))
    k = k0 - TOP2_64
    sk, ok_sk = _pow2(-k)
    sx, sy, sz, sr = lx * sk, ly * sk, lz * sk, r * sk
    chord2 = sr * sr - ((sx * sx + sy * sy) + sz * sz)
    ok = ok_e & ok_s & ok_v & ok_sv & ok_k & ok_sk & (big < INF)
    return fx, fy, fz, vx, vy, vz, r, e, e - ev, a, m, chord2, k, lx, ly, lz, ok


@_inline
def _roots(fx, fy, fz, vx, vy, vz, r, et, a, chord2, k):
    """`kernels.sphere_roots_in` (robust) from the frame: (t1, t2, ok)."""
    b = 2 * ((vx * fx + vy * fy) + vz * fz)
    c0 = ((fx * fx + fy * fy) + fz * fz) - r * r
    disc = (4 * a) * chord2
    up, ok_up = _pow2(k)
    root = math.sqrt(disc) * up
    # q carries the sign of b so that b and the root add, never cancel.
    q = -0.5 * (b + math.copysign(root, b))
    r1, r2 = q / a, c0 / q
    t1, t2 = min(r1, r2), max(r1, r2)
    back, ok_back = _pow2(et)
    some = disc > 0
    ok = (ok_up & ok_back & (q != 0)) | (not some)
    return (t1 * back if some else INF), (t2 * back if some else INF), ok


@_vector
def _test_lanes(n, ox, oy, oz, dx, dy, dz, qx, qy, qz, best, last, inward, obj, cx, cy, cz, r,
                j, t_min, exclude, row, flag):  # fmt: skip
    """Rays 0 to n - 1 of origin o, direction d and last hit point q against sphere
    j (object obj, centre c, radius r): its t kept in best and j in row if nearer
    than the best so far (ties: the sphere before); flag where the scalar code
    must decide."""
    for i in range(n):
        # Under "exclude" the sphere just left is met again only if left inwards,
        # at its far root from p1.
        again = exclude & (last[i] == obj)
        back = again & inward[i]
        # (Both read, then one chosen: a load under a branch would keep LLVM from vectorising.)
        px, py, pz = _choose(back, qx[i], qy[i], qz[i], ox[i], oy[i], oz[i])
        fx, fy, fz, vx, vy, vz, rs, _, et, a, _, chord2, k, _, _, _, ok = _frame(
            px, py, pz, dx[i], dy[i], dz[i], cx, cy, cz, r
        )
        t1, t2, ok_t = _roots(fx, fy, fz, vx, vy, vz, rs, et, a, chord2, k)
        t = t1 if t1 > t_min else (t2 if t2 > t_min else INF)
        t = t2 if back else (INF if again else t)
        nearer = t < best[i]
        best[i] = t if nearer else best[i]
        row[i] = j if nearer else row[i]
        flag[i] = flag[i] | ((not (ok & ok_t)) & (not again or back))


@_vector
def _bounce_lanes(n, ox_, oy_, oz_, dx_, dy_, dz_, qx, qy, qz, best, cx_, cy_, cz_, r_, back_,
                  px_, py_, pz_, wx_, wy_, wz_, code):  # fmt: skip
    """The hits of rays 0 to n - 1 (as `_test_lanes` left them) at the sphere (c_,
    r_) each ray hit (read out before: a gather in the loop would keep it scalar),
    back_ if it is the sphere just left: the point to p_, the reflected direction
    to w_, and code[i] = 1 if the ray leaves the sphere inwards, + 2 if the scalar
    code must decide. (Seven arrays written: with more, LLVM's checks that they do
    not overlap the ones read exceed its limit, and the loop stays scalar.)"""
    for i in range(n):
        cx, cy, cz, r, back = cx_[i], cy_[i], cz_[i], r_[i], back_[i]
        dx, dy, dz = dx_[i], dy_[i], dz_[i]
        # The sphere just left, met again: from p1 (as it was tested).
        ox, oy, oz = _choose(back, qx[i], qy[i], qz[i], ox_[i], oy_[i], oz_[i])
        fx, fy, fz, vx, vy, vz, rf, e, et, a, m, chord2, k, lx, ly, lz, ok = _frame(
            ox, oy, oz, dx, dy, dz, cx, cy, cz, r
        )
        # `kernels.sphere_surface_in`: l -+ h v from the centre, in the scaled frame.
        down, ok_down = _pow2(-et)
        t = best[i] * down
        up, ok_up = _pow2(k)
        h = math.sqrt(max(chord2, 0.0) / a) * up
        d_near = abs(t - (-m - h))
        d_far = abs(t - (-m + h))
        near = (d_near < d_far) | ((d_near == d_far) & (((fx * fx + fy * fy) + fz * fz) > rf * rf))
        sh = -h if near else h
        out, ok_out = _pow2(e)
        x, y, z = (lx + sh * vx) * out, (ly + sh * vy) * out, (lz + sh * vz) * out
        px_[i], py_[i], pz_[i] = cx + x, cy + y, cz + z
        # `kernels.unit`: the outward normal.
        en, ok_n = _exponent(_max3(x, y, z))
        sn, ok_sn = _pow2(-en)
        x, y, z = x * sn, y * sn, z * sn
        norm = math.sqrt((x * x + y * y) + z * z)
        mx, my, mz = x / norm, y / norm, z / norm
        # `kernels.reflect` off the side the ray meets.
        dn = (dx * mx + dy * my) + dz * mz
        nx, ny, nz = (-mx, -my, -mz) if dn > 0 else (mx, my, mz)
        s2 = 2 * ((dx * nx + dy * ny) + dz * nz)
        wx, wy, wz = dx - s2 * nx, dy - s2 * ny, dz - s2 * nz
        wx_[i], wy_[i], wz_[i] = wx, wy, wz
        inward = ((wx * mx + wy * my) + wz * mz) < 0
        fine = ok & ok_down & ok_up & ok_out & ok_n & ok_sn & (norm > 0)
        code[i] = (1 if inward else 0) + (0 if fine else 2)


@jit
def mirrors(glass, stride, i0, i1, info):
    """Whether every object is a mirror (NaN index) for every ray i0 to i1 - 1."""
    for i in range(i0 if stride else 0, i1 if stride else 1):
        for j in range(len(info) // 3):
            index = glass[i * stride + info[3 * j + 2]]
            if index == index:
                return False
    return True


@jit
def mirror_spheres(i0, i1, o, d, geom, info, spawn, t_min, extent, delta_f, max_bounces,
                   keep_last, points, dirs, hits, events, count, faces):  # fmt: skip
    """Rays i0 to i1 - 1 of o, d (N, 3) among the scene's spheres (`geom`, `info`
    packed by `tracer.pack`, every one robust and a mirror), their events written
    as `tracer.trace_range` writes them (from row i * width, width = 1 with
    keep_last, else max_bounces) and their number to count[i]; redo[i - i0] for
    the rays it flagged, whose rows `trace_range` must write instead."""
    n, m = i1 - i0, len(info) // 3
    width = 1 if keep_last else max_bounces
    exclude = spawn == EXCLUDE
    objs = np.empty(m, dtype=np.int64)
    cxs, cys, czs, rs = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    for j in range(m):
        objs[j] = info[3 * j + 2]
        cxs[j], cys[j], czs[j], rs[j] = (geom[WIDTH * j], geom[WIDTH * j + 1],
                                         geom[WIDTH * j + 2], geom[WIDTH * j + 3])  # fmt: skip
    s = np.empty((ROWS, n))
    for c in range(3):
        for i in range(n):
            s[O + c, i], s[D + c, i] = o[i0 + i, c], d[i0 + i, c]
            s[P1 + c, i] = s[O + c, i]
    last = np.full(n, -1, dtype=np.int64)
    inward, back = np.zeros(n, dtype=np.bool_), np.empty(n, dtype=np.bool_)
    code = np.empty(n, dtype=np.int8)
    row = np.empty(n, dtype=np.int64)
    flag = np.zeros(n, dtype=np.bool_)
    ray = np.arange(n)  # each state column's ray, i - i0
    redo = np.zeros(n, dtype=np.bool_)
    live = n
    for bounce in range(max_bounces):
        if live == 0:
            break
        # The loops run over the first `live` columns: the rays still going.
        for c in range(live):
            s[BEST, c], row[c], flag[c] = INF, -1, False
        for j in range(m):
            _test_lanes(live, s[O], s[O + 1], s[O + 2], s[D], s[D + 1], s[D + 2], s[P1],
                        s[P1 + 1], s[P1 + 2], s[BEST], last, inward, objs[j], cxs[j], cys[j],
                        czs[j], rs[j], j, t_min, exclude, row, flag)  # fmt: skip
        for c in range(live):  # each ray's sphere (the first for none: never read)
            j = max(row[c], 0)
            s[C, c], s[C + 1, c], s[C + 2, c], s[R, c] = cxs[j], cys[j], czs[j], rs[j]
            back[c] = exclude and last[c] == objs[j]
        _bounce_lanes(live, s[O], s[O + 1], s[O + 2], s[D], s[D + 1], s[D + 2], s[P1], s[P1 + 1],
                      s[P1 + 2], s[BEST], s[C], s[C + 1], s[C + 2], s[R], back, s[P], s[P + 1],
                      s[P + 2], s[V], s[V + 1], s[V + 2], code)  # fmt: skip
        # The events written, and the rays that go on moved to the front.
        kept = 0
        for c in range(live):
            i = ray[c]
            if flag[c] or (row[c] >= 0 and code[c] >= 2):
                redo[i] = True
                continue
            if row[c] < 0:
                count[i0 + i] = bounce
                continue
            at = (i0 + i) * width + (0 if keep_last else bounce)
            px, py, pz = s[P, c], s[P + 1, c], s[P + 2, c]
            dx, dy, dz = s[D, c], s[D + 1, c], s[D + 2, c]
            points[at, 0], points[at, 1], points[at, 2] = px, py, pz
            dirs[at, 0], dirs[at, 1], dirs[at, 2] = s[V, c], s[V + 1, c], s[V + 2, c]
            hits[at], events[at], faces[at] = objs[row[c]], REFLECT, -1
            # `tracer._spawn`: "exclude" backs p up along the old direction, "t_min" keeps it
            # (the segment's origin: p1 for the sphere just left, as `_bounce_lanes` took it).
            if exclude:
                q = P1 if last[c] == objs[row[c]] else O
                reach = max(_max3(px, py, pz), extent)
                delta = delta_f * max(reach, _max3(s[q, c], s[q + 1, c], s[q + 2, c]))
            else:
                delta = 0.0
            s[O, kept], s[O + 1, kept], s[O + 2, kept] = (
                (px - delta * dx, py - delta * dy, pz - delta * dz) if exclude else (px, py, pz)
            )
            s[D, kept], s[D + 1, kept], s[D + 2, kept] = s[V, c], s[V + 1, c], s[V + 2, c]
            s[P1, kept], s[P1 + 1, kept], s[P1 + 2, kept] = px, py, pz
            last[kept], inward[kept], ray[kept] = objs[row[c]], code[c] == 1, i
            kept += 1
        live = kept
    for c in range(live):  # still going after max_bounces events
        count[i0 + ray[c]] = max_bounces
    return redo
