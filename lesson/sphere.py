"""Exercise 2: a ray meets a sphere.

The sphere of radius r about c is {q : |q - c|^2 = r^2}. With f = p0 - c the ray
p0 + t v0 meets it where

    a t^2 + b t + c0 = 0,   a = v0 . v0,  b = 2 v0 . f,  c0 = f . f - r^2,

and the exercise solves that with the quadratic formula. Three ways to do it:

textbook  t = (-b -+ sqrt(b^2 - 4 a c0)) / (2 a), exactly as on the sheet.
          Fails in two ways: b^2 - 4 a c0 cancels catastrophically when the
          sphere is small and far (b^2 and 4 a c0 are both huge), and the root
          -b + sqrt(...) cancels when one root is much smaller than the other.
stable    q = -(b + sign(b) sqrt(disc)) / 2, roots q / a and c0 / q: no
          subtraction of nearly equal numbers between the two roots.
robust    the stable roots, with the discriminant computed from the distance l
          of the centre to the ray: disc / (4 a) = r^2 - |f - (f . v0) v0 / a|^2,
          (Ray Tracing Gems, ch. 7; pbrt-v4's sphere does the same), and the hit
          point built from the centre: p1 - center = l -+ h v0 with
          h = sqrt((r^2 - |l|^2) / a), a vector of length r computed without
          subtracting the (possibly huge) distances p0 + t v0 - center. pbrt-v4
          projects p0 + t v0 back onto the sphere instead; that keeps the point
          on the sphere but not its direction from the centre, so the normal of
          a small sphere far away would keep the error of its distance.

A discriminant <= 0 (a miss, or a tangent ray that only grazes the sphere) is a
miss. The first root t1 > 0 is the hit from outside; if t1 <= 0 < t2 the ray
starts inside and hits the inner wall at t2 with the inward normal.
"""

import numpy as np

from . import _validate
from ._vec import differences, dot, exponent, largest, max_abs, scale, unit, unscale
from .hit import make_hit

METHODS = ("textbook", "stable", "robust")


def sphere_roots(p0, v0, center, r, method="robust"):
    """Both roots t1 <= t2 of |p0 + t v0 - center|^2 = r^2, or +inf where there are none.

    p0, v0 (v0 unit) and center are arrays of shape (..., 3) that broadcast, r
    broadcasts against their leading shape. The discriminant must be > 0 for
    a hit: a tangent ray is a miss. The roots are found in a frame scaled by a
    power of two (see `lesson._vec`), so radii and distances anywhere in the
    float range work; a root beyond the float range (|t| > 1.8e308) comes out
    as +-inf, so a hit that far is reported as a miss here (the functions
    `intersect_sphere` and `Sphere.intersect` raise `RangeError` instead).

    >>> t1, t2 = sphere_roots(np.array([0.0, 0.0, -5.0]), np.array([0.0, 0.0, 1.0]),
    ...                       np.zeros(3), 1.0)
    >>> float(t1), float(t2)
    (4.0, 6.0)
    """
    t1, t2, e = scaled_roots(p0, v0, center, r, method)
    return unscale(t1, e), unscale(t2, e)


def _frame(p0, v0, center, r):
    # f = p0 - center and r times 2**-e (see `lesson._vec`): |f|^2 and r^2 of
    # a sphere of radius 1e160 (or 1e-200) would overflow (underflow). v0,
    # which need not have unit length, is scaled on its own by 2**-ev, so a
    # root t of the scaled problem is t 2**(e - ev) of the given one.
    (f,), (r,), e = differences([(p0, center)], [r], degree=2)
    ev = exponent(max_abs(v0))
    return f, scale(v0, ev[..., None]), r, e, e - ev


def _chord2(l, r):
    # r^2 - |l|^2 times 2**-2k, k the scale of max(|l|, r): a second scaling,
    # for a small sphere far away (r 1e-200 times |f|), whose r^2 would underflow.
    k = exponent(largest(max_abs(l), r), degree=2)
    l, r = scale(l, k[..., None]), scale(r, k)
    return r * r - dot(l, l), k


def scaled_roots(p0, v0, center, r, method="robust"):
    """`sphere_roots` in the scaled frame: (t1, t2, e), the roots being t1 2**e, t2 2**e."""
    if method not in METHODS:
        raise _validate.InputError(f"method must be one of {METHODS}, got {method!r}")
    _validate.broadcast((("p0", p0), ("v0", v0), ("center", center)), (("r", r),))
    f, v0, r, _, e = _frame(p0, v0, center, r)
    a = dot(v0, v0)
    b = 2 * dot(v0, f)
    c0 = dot(f, f) - r * r
    k = 0
    if method == "robust":
        # disc = 4 a (r^2 - |l|^2), l the perpendicular from the centre to the ray.
        l = f - (dot(f, v0) / a)[..., None] * v0
        chord2, k = _chord2(l, r)
        disc = 4 * a * chord2
    else:
        disc = b * b - 4 * a * c0
    hit = disc > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        root = unscale(np.sqrt(np.where(hit, disc, 0)), k)
        if method == "textbook":
            t1 = (-b - root) / (2 * a)
            t2 = (-b + root) / (2 * a)
        else:
            # q carries the sign of b so that b and the root add, never cancel.
            q = -0.5 * (b + np.copysign(root, b))
            r1, r2 = q / a, c0 / q
            t1, t2 = np.minimum(r1, r2), np.maximum(r1, r2)
    return np.where(hit, t1, np.inf), np.where(hit, t2, np.inf), e


def first_root(t1, t2, t_min=0):
    """The first root ahead of the ray: t1 if t1 > t_min, else t2 if t2 > t_min, else +inf."""
    return np.where(t1 > t_min, t1, np.where(t2 > t_min, t2, np.inf))


def sphere_surface(p0, v0, t, center, r, method="robust"):
    """(p1, p1 - center) for the root t: the hit point and the unnormalised outward normal.

    The robust method builds p1 - center with `sphere_offset` and p1 from it;
    the others take p1 = p0 + t v0 and subtract the centre.
    """
    if method == "robust":
        rel = sphere_offset(p0, v0, t, center, r)
        return center + rel, rel
    point = p0 + t[..., None] * v0 if np.ndim(t) else p0 + t * v0
    return point, point - center


def sphere_offset(p0, v0, t, center, r):
    """The hit point relative to the centre, p1 - center, of length r, for the root t.

    With f = p0 - center, m = f . v0 / a and l = f - m v0 (the centre's
    perpendicular to the ray), the roots are t = -m -+ h, h = sqrt((r^2 - l.l) / a),
    so p1 - center = l -+ h v0: the near root takes -, the far root +. Nothing
    of the size of |f| is subtracted, so a sphere of radius 1 at 1e8 gets its
    normal to full precision (p0 + t v0 - center would lose 8 digits). Worked
    out in `sphere_roots`' scaled frame.

    >>> sphere_offset(np.array([0.6, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), 1e8 - 0.8,
    ...               np.array([0.0, 0.0, 1e8]), 1.0).round(12).tolist()
    [0.6, 0.0, -0.8]
    """
    f, v0, r, e, et = _frame(p0, v0, center, r)
    t = scale(t, et)
    a = dot(v0, v0)
    m = dot(f, v0) / a
    l = f - m[..., None] * v0
    chord2, k = _chord2(l, r)
    h = unscale(np.sqrt(np.maximum(chord2, 0) / a), k)
    # Which root is t? The one it is closer to; when the two round to the same
    # float (h below the resolution of t), the near one if p0 is outside.
    d_near, d_far = np.abs(t - (-m - h)), np.abs(t - (-m + h))
    near = (d_near < d_far) | ((d_near == d_far) & (dot(f, f) > r * r))
    return unscale(l + np.where(near, -h, h)[..., None] * v0, e[..., None])


def intersect_sphere(p0, v0, r, center=(0, 0, 0), method="robust"):
    """Where the ray from p0 along v0 first meets the sphere of radius r about center.

    Returns None for a miss (tangent rays included), else a `Hit` whose normal
    faces the ray: outward for a ray from outside, inward for one from inside.
    Any radius and distance in the float range works; a hit whose t or point
    lies beyond it (a ray from 1e308 to a sphere at -1e308) raises `RangeError`.

    >>> intersect_sphere([0, 0, -5], [0, 0, 1], 1)
    Hit(t=4.0000, point=(0.0000, 0.0000, -1.0000), normal=(0.0000, 0.0000, -1.0000), direction=(0.0000, 0.0000, -1.0000))
    """
    p0, v0 = _validate.one_ray(p0, v0)
    center = _validate.one_vector(center, "center", dtype=p0.dtype)
    r = _validate.one_positive(r, "r", dtype=p0.dtype)
    t1, t2, e = scaled_roots(p0, v0, center, r, method)
    t = first_root(t1, t2)
    if not np.isfinite(t):
        return None
    t = _validate.representable(t, e)
    point, rel = sphere_surface(p0, v0, t, center, r, method)
    return make_hit(p0, v0, t, unit(rel), point=point)


def derive_quadratic():
    """Derive the quadratic of `sphere_roots`, its roots and the robust forms, step by step.

    Returns a `lesson.derivation.Derivation` in the names of this module
    (f = p0 - center, a, b, c0, disc, q, m, l, h). Its steps: `f`, the
    `equation` |f + t v0|^2 = r^2, its coefficients `a`, `b`, `c0`, the
    discriminant `disc`, the textbook `roots` (t1, t2), the stable `q` and
    `stable_roots` (q/a, c0/q), `m`, `l` and the robust discriminant
    `disc_robust` = 4 a (r^2 - l.l), `h` and the hit point `offset` = l - h v0;
    and the identities `check_expansion`, `check_vieta` (the stable pair has
    the textbook sum and product, either sign of b), `check_discriminant`
    (Lagrange's identity: b^2 - 4 a c0 = 4 a (r^2 - l.l)), `check_near_root`
    (t1 = -m - h) and `check_offset` (|l - h v0| = r). Values are in p0, v0,
    center and r.

    >>> d = derive_quadratic()
    >>> d.steps["disc"].expr, d["a"]
    (-4*a*c0 + b**2, v0_x**2 + v0_y**2 + v0_z**2)
    >>> print(d.steps["check_discriminant"])
    check_discriminant: identity holds: 0
        -4*a*c0 + b**2 = 4*a*(-l_x**2 - l_y**2 - l_z**2 + r**2)
        Lagrange's identity (f.f)(v0.v0) - (f.v0)^2 = |f x v0|^2 makes the two discriminants equal: the robust one subtracts no large numbers.
    """
    import sympy as sp

    from .derivation import Derivation
    from .symbols import vector

    d = Derivation("The ray meets the sphere: a quadratic in t")
    S = d.symbols
    p0, v0, center, f, r, t, t1, t2 = S.p0, S.v0, S.center, S.f, S.r, S.t, S.t1, S.t2
    d.define(
        "f", f, p0 - center, "Measure from the centre: f = p0 - center, as the numpy code does."
    )
    lhs = (f + t * v0).dot(f + t * v0)
    d.state(
        "equation",
        sp.Eq(lhs, r**2),
        "The point p0 + t v0 is on the sphere when its distance from the centre is r.",
    )
    poly = sp.Poly(sp.expand(lhs - r**2), t)
    a, b, c0 = sp.symbols("a b c0", real=True)
    a = sp.Symbol("a", positive=True)
    for sym, coeff, sentence in zip(
        (a, b, c0),
        poly.all_coeffs(),
        (
            "The coefficient of t^2: a = v0 . v0 (1 for a unit v0).",
            "The coefficient of t: b = 2 v0 . f.",
            "The constant term: c0 = f . f - r^2, negative when p0 is inside the sphere.",
        ),
    ):
        d.define(sym.name, sym, coeff, sentence)
    quadratic = a * t**2 + b * t + c0
    d.identity(
        "check_expansion",
        quadratic,
        lhs - r**2,
        "Expanding the sphere's equation gives exactly a t^2 + b t + c0.",
        sp.expand(d.unfold(quadratic) - (lhs - r**2)),
    )
    disc = sp.Symbol("disc", real=True)
    d.define(
        "disc",
        disc,
        b**2 - 4 * a * c0,
        "The discriminant: two roots if disc > 0 (a hit), none if disc < 0 (a miss);"
        " disc = 0 is a tangent ray, counted as a miss.",
    )
    # sympy's two roots, in the order t1 <= t2 (a > 0): the one with -sqrt(disc) first.
    solved = [x.subs(b**2 - 4 * a * c0, disc) for x in sp.solve(quadratic, t)]
    roots = sp.Tuple(*sorted(solved, key=lambda x: x.subs({disc: 1, a: 1, b: 0})))
    d.define(
        "roots",
        sp.Tuple(t1, t2),
        roots,
        "The quadratic formula (sympy's solve): t1 <= t2, the near and the far point.",
    )
    q, s = sp.Symbol("q", real=True), sp.Symbol("s", real=True)
    d.define(
        "q",
        q,
        -(b + sp.sign(b) * sp.sqrt(disc)) / 2,
        "The stable form: q adds b and the root with the same sign, so nothing cancels.",
    )
    d.state(
        "stable_roots",
        sp.Tuple(q / a, c0 / q),
        "The roots as q / a and c0 / q, each without a subtraction (the code sorts them).",
        lhs=sp.FiniteSet(t1, t2),
    )
    # Vieta: the stable pair has the textbook pair's sum -b/a and product c0/a, so it is
    # the same pair; s = sign(b) is +1 or -1 (s^2 = 1).
    q_s = -(b + s * sp.sqrt(disc)) / 2

    def vieta(x):
        x = sp.expand(sp.numer(sp.together(x.subs(disc, b**2 - 4 * a * c0))))
        return sp.expand(x.subs(s**2, 1))

    d.identity(
        "check_vieta",
        sp.Tuple(q / a + c0 / q, (q / a) * (c0 / q)),
        sp.Tuple(t1 + t2, t1 * t2),
        "The stable pair has the sum and the product of the textbook roots (for either"
        " sign of b), so it is the same pair of numbers.",
        sp.Tuple(
            vieta(q_s / a + c0 / q_s - (roots[0] + roots[1])),
            vieta((q_s / a) * (c0 / q_s) - roots[0] * roots[1]),
        ),
    )
    m = sp.Symbol("m", real=True)
    d.define(
        "m", m, f.dot(v0) / a, "m = f . v0 / a: the ray's point nearest the centre is at t = -m."
    )
    l = vector("l")
    d.define(
        "l",
        l,
        f - m * v0,
        "l = f - m v0: from the centre to the ray's nearest point, perpendicular to v0.",
    )
    disc_robust = 4 * a * (r**2 - l.dot(l))
    d.state(
        "disc_robust",
        disc_robust,
        "The robust discriminant 4 a (r^2 - |l|^2): r^2 - |l|^2 is small only when the"
        " ray nearly misses, and then it is exact.",
        lhs=disc,
    )
    d.identity(
        "check_discriminant",
        b**2 - 4 * a * c0,
        disc_robust,
        "Lagrange's identity (f.f)(v0.v0) - (f.v0)^2 = |f x v0|^2 makes the two"
        " discriminants equal: the robust one subtracts no large numbers.",
        sp.cancel(sp.expand(d.unfold(b**2 - 4 * a * c0 - disc_robust))),
    )
    h = sp.Symbol("h", nonnegative=True)
    d.define(
        "h",
        h,
        sp.sqrt((r**2 - l.dot(l)) / a),
        "h = sqrt((r^2 - |l|^2) / a): the half chord, in units of t.",
    )
    # With the robust discriminant (and a > 0), t1 = (-b - sqrt(disc)) / (2 a) is -m - h.
    t1_robust = roots[0].subs(disc, disc_robust).subs(b, 2 * f.dot(v0))
    d.identity(
        "check_near_root",
        t1,
        -m - h,
        "With the robust discriminant, the near root is t1 = -m - h (the far one -m + h).",
        sp.simplify(t1_robust - (-f.dot(v0) / a - sp.sqrt((r**2 - l.dot(l)) / a))),
    )
    offset = l - h * v0
    d.state(
        "offset",
        offset,
        "The near hit point from the centre, p1 - center = f + t1 v0 = l - h v0:"
        " built without subtracting distances of the size of |f|.",
        lhs=vector("p1") - center,
    )
    length = sp.cancel(sp.expand(d.unfold(offset.dot(offset)) - r**2))
    d.identity(
        "check_offset",
        offset.dot(offset),
        r**2,
        "l - h v0 has length r: the hit point is on the sphere, so its normal is exact too.",
        length,
    )
    return d
