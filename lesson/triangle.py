"""Exercise 3: a ray meets a triangle.

The ray p0 + t1 v0 meets the triangle q1 q2 q3 where

    p0 + t1 v0 = q1 + t2 e1 + t3 e2,    e1 = q2 - q1,  e2 = q3 - q1,

with t1 > 0, t2 >= 0, t3 >= 0 and t2 + t3 <= 1 (edges and corners count as
hits). That is a 3 x 3 linear system M (t1, t2, t3) = s for the columns
M = [v0, -e1, -e2] and s = q1 - p0. Three ways to solve it:

solve            a general linear solver (numpy's LAPACK), as on the sheet.
moller-trumbore  Cramer's rule written with scalar triple products (Moeller &
                 Trumbore 1997), rejecting |det| < 1e-6 as the paper does. The
                 epsilon is absolute, so tiny triangles are lost and a ray
                 through a shared edge can slip between two triangles.
watertight       Woop, Benthin & Wald 2013 (as in pbrt-v4): shear space so the
                 ray runs along +z, then decide with three 2-D edge functions.
                 Two triangles sharing an edge compute that edge's function
                 from the same numbers with opposite sign, so no ray leaks.
                 pbrt-v4 also rejects t below a bound on its rounding error;
                 here the tracer's spawn modes deal with self-intersection,
                 and a hit at t ~ 0 next to a mirror's seam is a real one.

A ray in the triangle's plane (det = 0) meets it in a segment, not at a point,
and has nothing to reflect from: it is a miss.
"""

import numpy as np

from . import _validate
from ._vec import cross, differences, dot, exponent, max_abs, scale, unit, unscale
from .hit import make_hit

METHODS = ("solve", "moller-trumbore", "watertight")
MT_EPSILON = 1e-6  # the 1997 paper's EPSILON


def triangle_hits(p0, v0, q1, q2, q3, method="watertight"):
    """(t1, t2, t3) for rays p0 + t1 v0 against triangles q1 q2 q3.

    p0 + t1 v0 = q1 + t2 (q2 - q1) + t3 (q3 - q1). Rays are arrays of shape
    (..., 3), triangles broadcast against them. t1 is +inf (and t2, t3 are 0)
    where the ray misses. v0 need not have unit length (t1 is then measured in
    units of v0).

    The kernel takes the vertices, not q1 and two edges: the watertight method
    works from the vertices themselves, and a vertex rebuilt as q1 + e1 would
    round differently in each triangle that shares it, letting rays slip
    through the seam between them.

    >>> t1, t2, t3 = triangle_hits(np.array([0.2, 0.3, 1.0]), np.array([0.0, 0.0, -1.0]),
    ...     np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    >>> [round(float(x), 12) for x in (t1, t2, t3)]
    [1.0, 0.2, 0.3]
    """
    t1, t2, t3, e = scaled_hits(p0, v0, q1, q2, q3, method)
    return unscale(t1, e), t2, t3


def scaled_hits(p0, v0, q1, q2, q3, method="watertight"):
    """`triangle_hits` in a frame scaled by 2**-e: (t1, t2, t3, e), the distance being t1 2**e.

    The vertices (relative to p0, or to q1) are scaled by one power of two
    (`lesson._vec.differences`): the determinants are products of three
    coordinates, which overflow for sides of 1e103 (1e13 in float32) and
    underflow for tiny triangles. t1 beyond the float range comes out of
    `triangle_hits` as +inf; `intersect_triangle` raises `RangeError` there.
    """
    _validate.broadcast((("p0", p0), ("v0", v0), ("q1", q1), ("q2", q2), ("q3", q3)))
    # v0 need not have unit length: scaled on its own, t1 is then in units of 2**ev v0.
    ev = exponent(max_abs(v0))
    v0 = scale(v0, ev[..., None])
    if method == "watertight":
        (a, b, c), _, e = differences([(q1, p0), (q2, p0), (q3, p0)], degree=3)
        t1, t2, t3, hit = _watertight(v0, a, b, c)
    elif method == "moller-trumbore":
        (s, e1, e2), _, e = differences([(p0, q1), (q2, q1), (q3, q1)], degree=3)
        t1, t2, t3, hit = _moller_trumbore(v0, s, e1, e2, e, ev)
    elif method == "solve":
        (s, e1, e2), _, e = differences([(q1, p0), (q2, q1), (q3, q1)], degree=3)
        t1, t2, t3, hit = _solve(v0, s, e1, e2)
    else:
        raise _validate.InputError(f"method must be one of {METHODS}, got {method!r}")
    hit &= t1 > 0
    return np.where(hit, t1, np.inf), np.where(hit, t2, 0), np.where(hit, t3, 0), e - ev


def _inside(t2, t3):
    return (t2 >= 0) & (t3 >= 0) & (t2 + t3 <= 1)


def _moller_trumbore(v0, s, e1, e2, e, ev):
    # s = p0 - q1, e1, e2 in the frame scaled by 2**-e, v0 by 2**-ev: the
    # paper's absolute epsilon is applied to the unscaled det = det 2**(2e + ev).
    pvec = cross(v0, e2)
    det = dot(e1, pvec)
    hit = np.abs(unscale(det, 2 * e + ev)) >= MT_EPSILON
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_det = 1 / np.where(hit, det, 1)
        t2 = dot(s, pvec) * inv_det
        qvec = cross(s, e1)
        t3 = dot(v0, qvec) * inv_det
        t1 = dot(e2, qvec) * inv_det
    return t1, t2, t3, hit & _inside(t2, t3)


def _solve(v0, s, e1, e2):
    # s = q1 - p0, e1, e2 in the scaled frame.
    v0, e1, e2, s = np.broadcast_arrays(v0, e1, e2, s)
    m = np.stack([v0, -e1, -e2], axis=-1)
    # LAPACK raises on one singular matrix in the batch: swap those for the
    # identity, solve, and mark them as misses.
    singular = np.linalg.det(m) == 0
    m = np.where(singular[..., None, None], np.eye(3, dtype=m.dtype), m)
    t = np.linalg.solve(m, s[..., None])[..., 0]
    t1, t2, t3 = t[..., 0], t[..., 1], t[..., 2]
    return t1, t2, t3, ~singular & _inside(t2, t3)


# Sheared x and y all below TINY_XY (in the frame scaled to the triangle's largest
# |coordinate|) square below float64's normal range: where an edge function is 0
# there, the edge functions are taken again on x and y scaled up (a triangle of side 2
# at 1e280 was missed).
TINY_XY = 2.0**-300


def _watertight(v0, a, b, c):
    # a, b, c = q1 - p0, q2 - p0, q3 - p0: the vertices translated so that the
    # ray starts at the origin (and scaled). Each vertex is translated on its
    # own, so a vertex shared by two triangles gives the same numbers in both:
    # that is what makes the method watertight. (The scaling may differ
    # between the two triangles, but a power of two scales every edge
    # function exactly, keeping its sign.)
    # Permute axes so that z is v0's largest component; swap x and y when it is
    # negative, so that the winding (and the sign of det) is kept. Rays fall
    # into at most six permutations: work through them one at a time.
    kz = np.argmax(np.abs(v0), axis=-1)
    neg = np.take_along_axis(v0, kz[..., None], -1)[..., 0] < 0
    code = 2 * kz + neg
    first = code.flat[0]
    if np.all(code == first):  # one ray, or rays all alike
        return _watertight_sheared(*_permutation(first), v0, a, b, c)
    a, b, c = np.broadcast_arrays(a, b, c)
    v0 = np.broadcast_to(v0, a.shape)
    code = np.broadcast_to(code[..., None], a.shape)[..., 0]
    out = [np.empty(a.shape[:-1], dtype=a.dtype) for _ in range(3)] + [
        np.empty(a.shape[:-1], dtype=bool)
    ]
    for k in np.unique(code):
        rows = code == k
        for o, r in zip(
            out, _watertight_sheared(*_permutation(k), v0[rows], a[rows], b[rows], c[rows])
        ):
            o[rows] = r
    return tuple(out)


def _permutation(code):
    kz, neg = divmod(int(code), 2)
    kx, ky = (kz + 1) % 3, (kz + 2) % 3
    return (ky, kx, kz) if neg else (kx, ky, kz)


def _watertight_sheared(kx, ky, kz, v0, a, b, c):
    # Shear x and y so that the ray points along +z.
    sz = 1 / v0[..., kz]
    sx, sy = v0[..., kx] * sz, v0[..., ky] * sz
    ax, ay = a[..., kx] - sx * a[..., kz], a[..., ky] - sy * a[..., kz]
    bx, by = b[..., kx] - sx * b[..., kz], b[..., ky] - sy * b[..., kz]
    cx, cy = c[..., kx] - sx * c[..., kz], c[..., ky] - sy * c[..., kz]
    # Edge functions: u weighs q1, v weighs q2, w weighs q3.
    u = bx * cy - by * cx
    v = cx * ay - cy * ax
    w = ax * by - ay * bx
    if u.dtype == np.float32:
        # An edge function of exactly 0 may be a float32 rounding: redo in float64.
        zero = (u == 0) | (v == 0) | (w == 0)
        if np.any(zero):
            ax64, ay64, bx64, by64, cx64, cy64 = (
                x.astype(np.float64) for x in (ax, ay, bx, by, cx, cy)
            )
            u = np.where(zero, bx64 * cy64 - by64 * cx64, u).astype(np.float32)
            v = np.where(zero, cx64 * ay64 - cy64 * ax64, v).astype(np.float32)
            w = np.where(zero, ax64 * by64 - ay64 * bx64, w).astype(np.float32)
    else:
        # ... or the underflow of products of sheared x and y far below the scale (the
        # largest |coordinate|: a triangle far smaller than its distance): where every
        # |x|, |y| < TINY_XY, those alone are scaled up by their own power of two.
        zero = (u == 0) | (v == 0) | (w == 0)
        if np.any(zero):
            big = np.maximum.reduce([np.abs(x) for x in (ax, ay, bx, by, cx, cy)])
            tiny = zero & (big > 0) & (big < TINY_XY)
            if np.any(tiny):
                e = np.where(tiny, exponent(np.where(tiny, big, 1.0)), 0)
                ax, ay, bx, by, cx, cy = (scale(x, e) for x in (ax, ay, bx, by, cx, cy))
                u, v, w = bx * cy - by * cx, cx * ay - cy * ax, ax * by - ay * bx
    # Inside when the three have one sign (zero counts for both: edges are hits).
    inside = ~(((u < 0) | (v < 0) | (w < 0)) & ((u > 0) | (v > 0) | (w > 0)))
    det = u + v + w
    hit = inside & (det != 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv_det = 1 / np.where(hit, det, 1)
        t1 = (u * a[..., kz] + v * b[..., kz] + w * c[..., kz]) * sz * inv_det
        t2, t3 = v * inv_det, w * inv_det
    return t1, t2, t3, hit


def triangle_normal(q1, q2, q3):
    """The unit normal (q2 - q1) x (q3 - q1) / |...|; zero area is an error.

    The edges are scaled by one power of two first, so the cross product of
    sides of 1e200 does not overflow, nor that of sides of 1e-100 underflow:
    only points whose cross product is exactly zero (collinear) are refused,
    whatever the size of the triangle.
    """
    (e1, e2), _, _ = differences([(q2, q1), (q3, q1)], degree=2)
    n = cross(e1, e2)
    if np.any(max_abs(n) == 0):
        raise _validate.InputError(
            "q1, q2, q3 must span a triangle of nonzero area, got collinear points"
        )
    return unit(n)


def intersect_triangle(p0, v0, q1, q2, q3, method="watertight"):
    """Where the ray from p0 along v0 meets the triangle q1 q2 q3 (either face).

    Returns None for a miss, else a `Hit` with `barycentric` = (t2, t3).
    Triangles of any size in the float range work; a hit whose t or point
    lies beyond the float range raises `RangeError`.

    >>> intersect_triangle([0.2, 0.3, 1], [0, 0, -1], [0, 0, 0], [1, 0, 0], [0, 1, 0])
    Hit(t=1.0000, point=(0.2000, 0.3000, 0.0000), normal=(0.0000, 0.0000, 1.0000), direction=(0.0000, 0.0000, 1.0000), barycentric=(0.2000, 0.3000))
    """
    p0, v0 = _validate.one_ray(p0, v0)
    q1, q2, q3 = (
        _validate.one_vector(q, name, dtype=p0.dtype)
        for q, name in ((q1, "q1"), (q2, "q2"), (q3, "q3"))
    )
    n = triangle_normal(q1, q2, q3)
    t1, t2, t3, e = scaled_hits(p0, v0, q1, q2, q3, method)
    if not np.isfinite(t1):
        return None
    t1 = _validate.representable(t1, e)
    return make_hit(p0, v0, t1, n, barycentric=(float(t2), float(t3)))


def derive_watertight():
    """Show that the watertight method's edge functions give Cramer's (t1, t2, t3).

    In coordinates translated to p0 and sheared so that the ray runs along z
    (x' = x - (v0_x / v0_z) z, y' likewise), the 2-D edge functions of the
    vertices a = q1 - p0, b = q2 - p0, c = q3 - p0 are u = b'x c'y - b'y c'x,
    v = c'x a'y - c'y a'x, w = a'x b'y - a'y b'x. Returns a
    `lesson.derivation.Derivation`: steps `u`, `v`, `w`, `det` = u + v + w,
    `solution` ((u a_z + v b_z + w c_z) / (v0_z det), v / det, w / det) and the
    identity `check`, that this is Cramer's solution (`lesson.triangle`
    permutes the axes first so that v0_z is v0's largest component; the
    identity is the same).

    >>> derive_watertight()["check"]
    (0, 0, 0)
    """
    import sympy as sp

    from .derivation import Derivation

    cramer = derive_cramer()
    d = Derivation("The watertight test: edge functions in sheared coordinates")
    S = d.symbols
    p0, v0, q1, e1, e2 = S.p0, S.v0, S.q1, S.e1, S.e2
    # The vertices relative to p0, with q2 = q1 + e1 and q3 = q1 + e2.
    a, b, c = q1 - p0, q1 + e1 - p0, q1 + e2 - p0

    def shear(p):
        return p[0] - v0[0] / v0[2] * p[2], p[1] - v0[1] / v0[2] * p[2]

    (ax, ay), (bx, by), (cx, cy) = shear(a), shear(b), shear(c)
    u, v, w, det = sp.symbols("u v w det", real=True)
    d.define("u", u, bx * cy - by * cx, "u, the edge function opposite q1, weighs q1.")
    d.define("v", v, cx * ay - cy * ax, "v, the edge function opposite q2, weighs q2.")
    d.define("w", w, ax * by - ay * bx, "w, the edge function opposite q3, weighs q3.")
    d.define("det", det, u + v + w, "Their sum is the determinant (in sheared coordinates).")
    t1 = (u * a[2] + v * b[2] + w * c[2]) / (v0[2] * det)
    solution = sp.Tuple(t1, v / det, w / det)
    d.state(
        "solution", solution, "The hit from the edge functions.", lhs=sp.Tuple(S.t1, S.t2, S.t3)
    )
    d.identity(
        "check",
        solution,
        sp.Tuple(*cramer.steps["solution"].expr),
        "The edge functions give Cramer's t1, t2, t3.",
        tuple(
            sp.cancel(x - y)
            for x, y in zip(d.unfold(solution), cramer.unfold(cramer.steps["solution"].expr))
        ),
    )
    return d


def derive_cramer():
    """Solve p0 + t1 v0 = q1 + t2 e1 + t3 e2 by Cramer's rule, and match Moeller-Trumbore.

    Returns a `lesson.derivation.Derivation` in the names of this module. Steps:
    `s` = q1 - p0, the `system` M (t1, t2, t3) = s with the `matrix`
    M = [v0, -e1, -e2], its `det`, the Cramer `solution` (t1, t2, t3) as
    ratios of determinants, the Moeller-Trumbore `pvec` = v0 x e2,
    `qvec` = (p0 - q1) x e1, `det_mt` = e1 . pvec and `mt` (e2 . qvec,
    (p0 - q1) . pvec, v0 . qvec) / det_mt; identities `check_det`
    (det = v0 . (e1 x e2) = -det_mt) and `check` (the two solutions agree).
    Values are in p0, v0, q1, q2, q3.

    >>> derive_cramer()["check"]
    (0, 0, 0)
    """
    import sympy as sp

    from .derivation import Derivation
    from .symbols import vector

    d = Derivation("The ray meets the triangle: a 3 x 3 linear system")
    S = d.symbols
    p0, v0, q1, e1, e2 = S.p0, S.v0, S.q1, S.e1, S.e2
    t = sp.Matrix([S.t1, S.t2, S.t3])
    s = d.define(
        "s",
        vector("s"),
        q1 - p0,
        "The right side s = q1 - p0; the edges are e1 = q2 - q1, e2 = q3 - q1.",
    )
    m = sp.Matrix.hstack(v0, -e1, -e2)
    d.state(
        "system", sp.Eq(m * t, s), "p0 + t1 v0 = q1 + t2 e1 + t3 e2, one equation per coordinate."
    )
    d.state("matrix", m, "The system's matrix: the columns v0, -e1, -e2.", lhs=sp.Symbol("M"))
    det = sp.Symbol("det", real=True)
    d.define(
        "det",
        det,
        m.det(),
        "Its determinant; 0 when the ray runs parallel to the triangle's plane (a miss).",
    )
    d.identity(
        "check_det",
        det,
        v0.dot(e1.cross(e2)),
        "det M is the triple product v0 . (e1 x e2).",
        sp.expand(d.unfold(det) - v0.dot(e1.cross(e2))),
    )
    solution = []
    for k in range(3):
        mk = m.copy()
        mk[:, k] = s
        solution.append(sp.factor_terms(mk.det()) / det)
    d.state(
        "solution",
        sp.Tuple(*solution),
        "Cramer's rule: t_k is det M_k / det M, M_k being M with column k replaced by s.",
        lhs=sp.Tuple(*t),
    )
    pvec, qvec, det_mt = vector("pvec"), vector("qvec"), sp.Symbol("det_mt", real=True)
    d.define("pvec", pvec, v0.cross(e2), "Moeller-Trumbore: pvec = v0 x e2.")
    d.define("qvec", qvec, (p0 - q1).cross(e1), "qvec = (p0 - q1) x e1.")
    d.define("det_mt", det_mt, e1.dot(pvec), "det_mt = e1 . pvec, which is -det.")
    mt = sp.Tuple(e2.dot(qvec) / det_mt, (p0 - q1).dot(pvec) / det_mt, v0.dot(qvec) / det_mt)
    d.state(
        "mt",
        mt,
        "Moeller and Trumbore's t1, t2, t3: triple products over det_mt.",
        lhs=sp.Tuple(*t),
    )
    d.identity(
        "check",
        sp.Tuple(*solution),
        mt,
        "Cramer's rule and the triple products give the same three numbers.",
        tuple(sp.cancel(x - y) for x, y in zip(d.unfold(sp.Tuple(*solution)), d.unfold(mt))),
    )
    return d
