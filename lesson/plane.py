"""Exercise 1: a ray meets a plane.

A ray p0 + t v0 (t > 0, v0 a unit vector) meets the plane {q : (q - a) . n = 0}
through the point a with normal n where

    t = (a - p0) . n / (v0 . n).

The exercise's plane passes through the origin (a = 0), so t = -(p0 . n) / (v0 . n).
When v0 . n = 0 the ray is parallel to the plane: it never meets it, or lies in
it; either way there is no reflection, and we report a miss.

Two ways to compute the numerator, chosen with `method=`:

difference  (a - p0) . n, the default.
textbook    a . n - p0 . n, the plane written as q . n = d with d = a . n.
            When the eye is close to a plane far from the origin this
            subtracts two large, nearly equal numbers, while a - p0 is small
            and exact (Sterbenz: the difference of two floats within a factor
            of two of each other is exact).
"""

import numpy as np

from . import _validate
from ._vec import differences, dot, exponent, largest, max_abs, scale, unscale
from .hit import make_hit

METHODS = ("textbook", "difference")


def plane_t(p0, v0, a, n, method="difference"):
    """Distance t along unit direction(s) v0 to the plane(s) through a with normal n.

    All arguments are arrays of shape (..., 3) that broadcast together. Returns
    t > 0 where the ray meets the plane and +inf where it does not (behind the
    origin, or parallel). v0 need not have unit length (t is then measured in
    units of v0), nor n. Worked out in a frame scaled by powers of two, so
    points and normals anywhere in the float range work; a t beyond the float
    range (a ray all but parallel) comes out as +inf (`intersect_plane` and
    `Plane.intersect` raise `RangeError` there).

    >>> float(plane_t(np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.0, -1.0]),
    ...               np.zeros(3), np.array([0.0, 0.0, 1.0])))
    2.0
    """
    t, e = scaled_t(p0, v0, a, n, method)
    return unscale(t, e)


def scaled_t(p0, v0, a, n, method="difference"):
    """`plane_t` in a scaled frame: (t, e), the distance being t 2**e."""
    if method not in METHODS:
        raise _validate.InputError(f"method must be one of {METHODS}, got {method!r}")
    _validate.broadcast((("p0", p0), ("v0", v0), ("a", a), ("n", n)))
    # t does not change with the length of n, and a power of two changes no
    # digit of it: n of length 1e200 would overflow the products.
    n = scale(n, exponent(max_abs(n))[..., None])
    if method == "difference":
        (d,), _, e = differences([(a, p0)], degree=2)
        num = dot(d, n)
    else:
        e = exponent(largest(max_abs(a), max_abs(p0)), degree=2)
        num = dot(scale(a, e[..., None]), n) - dot(scale(p0, e[..., None]), n)
    den = dot(v0, n)
    # A ray all but parallel has a tiny den: scale it too, so that t itself
    # overflows only if 2**e times it is beyond the float range.
    k = exponent(np.abs(den))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = num / scale(den, k)
    # den == 0 (parallel) gives +-inf or nan; both are misses.
    return np.where(t > 0, t, np.inf), e - k


def intersect_plane(p0, v0, n):
    """Where the ray from p0 along v0 meets the plane through the origin with normal n.

    Returns None for a miss, else a `Hit` whose `normal` faces the ray and whose
    `direction` is the reflected v1. v0 and n need not have unit length.

    >>> intersect_plane([0, 0, 2], [1, 0, -1], [0, 0, 1])
    Hit(t=2.8284, point=(2.0000, 0.0000, 0.0000), normal=(0.0000, 0.0000, 1.0000), direction=(0.7071, 0.0000, 0.7071))
    """
    p0, v0 = _validate.one_ray(p0, v0)
    n = _validate.one_direction(n, "n", dtype=p0.dtype)
    return plane_hit(p0, v0, np.zeros_like(p0), n)


def plane_hit(p0, v0, a, n, method="difference"):
    """The `Hit` of one ray with one plane, or None; `RangeError` if it is beyond the float range."""
    t, e = scaled_t(p0, v0, a, n, method)
    if not np.isfinite(t):
        return None
    return make_hit(p0, v0, _validate.representable(t, e), n)


def derive_t():
    """Solve (p0 + t v0 - a) . n = 0 for t with sympy, step by step.

    Returns a `lesson.derivation.Derivation` in the names of `plane_t`. Steps:
    the `equation`, sympy's solution `t`, the `difference` form
    (a - p0) . n / (v0 . n) and the `textbook` form (d - p0 . n) / (v0 . n) with
    d = a . n, the exercise's plane through the origin `t_origin`, and the
    identities `check_solution` (sympy's t is the difference form) and
    `check_difference` (the two numerators agree in exact arithmetic).

    >>> d = derive_t()
    >>> d["t_origin"]
    (-n_x*p0_x - n_y*p0_y - n_z*p0_z)/(n_x*v0_x + n_y*v0_y + n_z*v0_z)
    >>> print(d.steps["check_difference"])
    check_difference: identity holds: 0
        n_x*(a_x - p0_x) + n_y*(a_y - p0_y) + n_z*(a_z - p0_z) = d - n_x*p0_x - n_y*p0_y - n_z*p0_z
        The numerators of the two methods are equal in exact arithmetic; in floats the difference form is exact where the textbook one cancels.
    """
    import sympy as sp

    from .derivation import Derivation

    d = Derivation("The ray meets the plane through a with normal n")
    S = d.symbols
    p0, v0, n, a, t = S.p0, S.v0, S.n, S.a, S.t
    equation = d.state(
        "equation",
        sp.Eq((p0 + t * v0 - a).dot(n), 0),
        "The ray's point p0 + t v0 is on the plane when p0 + t v0 - a is perpendicular to n.",
    )
    (solved,) = sp.solve(equation, t)
    d.state("t", solved, "sympy solves the equation for t.", lhs=t)
    difference = (a - p0).dot(n) / v0.dot(n)
    d.state(
        "difference",
        difference,
        'The difference form t = (a - p0) . n / (v0 . n), `method="difference"`.',
        lhs=t,
    )
    d.identity(
        "check_solution",
        solved,
        difference,
        "sympy's solution is the difference form.",
        sp.simplify(solved - difference),
    )
    dd = sp.Symbol("d", real=True)
    d.define("d", dd, a.dot(n), "The plane written as q . n = d, with d = a . n.")
    textbook = (dd - p0.dot(n)) / v0.dot(n)
    d.state(
        "textbook",
        textbook,
        'The textbook form t = (d - p0 . n) / (v0 . n), `method="textbook"`.',
        lhs=t,
    )
    d.identity(
        "check_difference",
        (a - p0).dot(n),
        dd - p0.dot(n),
        "The numerators of the two methods are equal in exact arithmetic; in floats"
        " the difference form is exact where the textbook one cancels.",
        sp.expand(d.unfold((a - p0).dot(n) - (dd - p0.dot(n)))),
    )
    d.state(
        "t_origin",
        solved.xreplace(dict.fromkeys(a, 0)),
        "The exercise's plane passes through the origin (a = 0): t = -(p0 . n) / (v0 . n)."
        " No t when v0 . n = 0 (parallel); t <= 0 means the plane is behind the ray.",
        lhs=t,
    )
    return d
