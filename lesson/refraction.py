"""Exercise 5: Snell's law in vector form.

Conventions: v0 is the unit incoming direction, n the unit normal facing the
ray (v0 . n < 0, so cos_i = -v0 . n > 0), and eta = n1 / n2, the index of the
medium the ray leaves over that of the one it enters.

Split v0 into its part along the normal and its tangential part
v_t = v0 + cos_i n, of length sin_i. Snell's law n1 sin_i = n2 sin_t keeps the
tangential direction and scales its length by eta, and the normal part is
whatever makes the result a unit vector:

    v1 = eta v_t - cos_t n,   cos_t = sqrt(1 - eta^2 sin_i^2).

When eta^2 sin_i^2 > 1 there is no real cos_t: total internal reflection.
We take sin_i^2 = |v_t|^2 rather than 1 - cos_i^2, which loses every digit of a
near-normal ray's small sine to cancellation.

`snell(..., method="angles")` is the route a student writes first, for
comparison: theta_i = acos(cos_i), theta_t = asin(eta sin theta_i), and
v1 = sin theta_t (v_t / sin theta_i) - cos theta_t n. acos is ill-conditioned
next to cos_i = 1 (a change of one rounding unit in cos_i moves theta_i by
about 1e-8 rad), so near-normal rays lose half their digits, and at exactly
normal incidence v_t / sin theta_i is 0 / 0: a NaN.
"""

import numpy as np

from . import _validate
from ._vec import dot, unit
from .reflection import reflect_unit

METHODS = ("vector", "angles")


def snell(v0, n, eta, method="vector"):
    """The tracer's kernel: refract unit rows v0 at unit normals n facing them.

    Returns (v1, tir): v1 holds the unit refracted direction, or where `tir`
    (total internal reflection) is True the mirror-reflected one, so that v1 is
    always the direction the light takes. `method="angles"` goes through
    acos and asin instead (see the module docstring).

    >>> v1, tir = snell(np.array([0.6, -0.8, 0.0]), np.array([0.0, 1.0, 0.0]), 1 / 1.5)
    >>> v1.round(4), bool(tir)
    (array([ 0.4   , -0.9165,  0.    ]), False)
    """
    # eta is one number or one per ray, in the rays' dtype (float32 stays float32).
    eta = _validate.positive(eta, "eta", dtype=v0.dtype)
    rays = _validate.broadcast((("v0", v0), ("n", n)))
    if _validate.broadcast((("v0", v0), ("n", n)), (("eta", eta),)) != rays:
        raise _validate.InputError(
            f"eta must be one number or one per ray, shape {rays}, got shape {eta.shape}"
        )
    if method == "angles":
        return _snell_angles(v0, n, eta)
    if method != "vector":
        raise _validate.InputError(f"method must be one of {METHODS}, got {method!r}")
    cos_i = -dot(v0, n)
    v_t = v0 + cos_i[..., None] * n
    sin2_i = dot(v_t, v_t)
    # cos_t^2 = 1 - eta^2 sin_i^2. Near grazing sin_i^2 -> 1 and that subtraction
    # cancels (eta = 1, cos_i = 1e-8 would come out as total reflection); there
    # use the same number written as (1 - eta)(1 + eta) + eta^2 cos_i^2, whose
    # terms are each known to full relative precision.
    grazing = cos_i * cos_i < sin2_i
    cos2_t = np.where(
        grazing, (1 - eta) * (1 + eta) + eta * eta * cos_i * cos_i, 1 - eta * eta * sin2_i
    )
    # At exactly the critical angle the refracted ray would run along the
    # surface, carrying no energy (Fresnel R = 1): count it as reflected.
    tir = cos2_t <= 0
    cos_t = np.sqrt(np.maximum(cos2_t, 0))
    # eta is one number or one per ray: give it the rows' shape.
    v1 = eta[..., None] * v_t - cos_t[..., None] * n
    v1 = np.where(tir[..., None], reflect_unit(v0, n), v1)
    return unit(v1), tir


def _snell_angles(v0, n, eta):
    # The angles route: incidence angle, Snell's law on the sines, and the
    # refracted direction rebuilt from the two angles.
    cos_i = -dot(v0, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        theta_i = np.arccos(np.clip(cos_i, -1, 1))
        sin_t = eta * np.sin(theta_i)
        tir = sin_t >= 1
        theta_t = np.arcsin(np.minimum(sin_t, 1))
        tangent = (v0 + cos_i[..., None] * n) / np.sin(theta_i)[..., None]
        v1 = np.sin(theta_t)[..., None] * tangent - np.cos(theta_t)[..., None] * n
    return np.where(tir[..., None], reflect_unit(v0, n), v1), tir


def refract(v, n, n1, n2, method="vector"):
    """Refract direction v at a surface with normal n, from index n1 into index n2.

    v and n need not be unit vectors, and n may face either side. Returns the
    unit refracted direction, or None on total internal reflection.

    >>> refract([0.6, -0.8, 0], [0, 1, 0], 1.0, 1.5).round(4)
    array([ 0.4   , -0.9165,  0.    ])
    >>> refract([0.8, 0.6, 0], [0, 1, 0], 1.5, 1.0) is None
    True
    """
    v = _validate.directions(v, "v")
    n = _validate.directions(n, "n", dtype=v.dtype)
    if v.ndim != 1 or n.ndim != 1:
        raise _validate.InputError(
            "v and n must be single vectors of shape (3,); "
            "for many rays use lesson.refraction.snell"
        )
    n1 = _validate.one_positive(n1, "n1", v.dtype)
    n2 = _validate.one_positive(n2, "n2", v.dtype)
    with np.errstate(over="ignore", under="ignore"):
        eta = n1 / n2
    if not (np.isfinite(eta) and eta > 0):
        raise _validate.RangeError(
            f"n1 / n2 must lie within the float range, got n1 = {float(n1)!r}, n2 = {float(n2)!r}"
        )
    if v @ n > 0:  # face the normal towards the incoming ray
        n = -n
    v1, tir = snell(v, n, eta, method)
    return None if tir else v1


def derive_snell():
    """Derive the vector form of Snell's law from n1 sin_i = n2 sin_t in the plane of incidence.

    Returns a `lesson.derivation.Derivation` in the names of `snell`
    (cos_i = -v0 . n, v_t, eta = n1 / n2, cos_t). Steps: `cos_i`, the
    tangential part `v_t` = v0 + cos_i n and the unit tangent `u` = v_t / sin_i,
    `v0_plane` (v0 = sin_i u - cos_i n), Snell's `law`, `sin_t` = eta sin_i,
    `cos_t`, `v1_plane` (sin_t u - cos_t n) and the recombined 3-D `v1` =
    eta v0 + (eta cos_i - cos_t) n (its value in v0, n, eta); the `tir`
    condition and the `critical` sine n2 / n1; identities `check_tangent`
    (v_t . n = 0), `check_sin2` (|v_t|^2 = 1 - cos_i^2), `check_snell`
    (v1 x n = eta v0 x n: n1 sin_i = n2 sin_t), `check_unit` (|v1| = 1),
    `check_coplanar` and `check_angles` (the acos/asin route gives the same v1).

    >>> d = derive_snell()
    >>> print(d.steps["v1"].formula())
    v1 = eta*v0 + (cos_i*eta - cos_t)*n
    >>> d["critical"]
    n2/n1
    """
    import sympy as sp

    from .derivation import Derivation
    from .symbols import vector

    d = Derivation("Snell's law in vector form, from the plane of incidence")
    S = d.symbols
    v0, n, eta, n1, n2, cos_i, cos_t = S.v0, S.n, S.eta, S.n1, S.n2, S.cos_i, S.cos_t
    sin_i, sin_t = sp.symbols("sin_i sin_t", nonnegative=True)

    def on_units(x):
        # x for unit v0 and n: reduce modulo v0 . v0 - 1 and n . n - 1.
        x = sp.rem(sp.expand(x), n.dot(n) - 1, n[2])
        return sp.expand(sp.rem(sp.expand(x), v0.dot(v0) - 1, v0[2]))

    d.define("cos_i", cos_i, -v0.dot(n), "n faces the ray (v0 . n < 0), so cos_i = -v0 . n > 0.")
    v_t = vector("v_t")
    d.define(
        "v_t",
        v_t,
        v0 + cos_i * n,
        "The tangential part of v0: v_t = v0 + cos_i n, v0 without its part along n.",
    )
    d.identity(
        "check_tangent",
        v_t.dot(n),
        0,
        "v_t lies in the surface (unit n).",
        on_units(d.value(v_t.dot(n))),
    )
    d.identity(
        "check_sin2",
        v_t.dot(v_t),
        1 - cos_i**2,
        "|v_t| = sin_i for unit v0 and n: the code takes sin_i^2 = |v_t|^2.",
        on_units(d.value(v_t.dot(v_t) - (1 - cos_i**2))),
    )
    u = vector("u")
    d.define(
        "u",
        u,
        v_t / sin_i,
        "The unit tangent u = v_t / sin_i: with n it spans the plane of incidence.",
    )
    # The plane of incidence, coordinates (along u, along n).
    d.state(
        "v0_plane",
        sp.Matrix([sin_i, -cos_i]),
        "In the plane of incidence v0 = sin_i u - cos_i n: coordinates (sin_i, -cos_i).",
        lhs=sp.Symbol("v0_plane"),
    )
    law = d.state("law", sp.Eq(n1 * sin_i, n2 * sin_t), "Snell's law, in the plane of incidence.")
    (solved,) = sp.solve(law, sin_t)
    d.define(
        "sin_t",
        sin_t,
        solved.subs(n1, eta * n2),
        "Solved for sin_t, with the one ratio of the code, eta = n1 / n2.",
    )
    d.define(
        "cos_t",
        cos_t,
        sp.sqrt(1 - (eta * sin_i) ** 2).subs(sin_i**2, 1 - cos_i**2),
        "The refracted ray goes on through the surface: cos_t = +sqrt(1 - sin_t^2),"
        " with sin_i^2 = 1 - cos_i^2.",
    )
    d.state(
        "v1_plane",
        sp.Matrix([sin_t, -cos_t]),
        "The refracted unit vector in the plane: v1 = sin_t u - cos_t n.",
        lhs=sp.Symbol("v1_plane"),
    )
    # Back to 3-D: v1 = sin_t u - cos_t n, with u = v_t / sin_i and sin_t = eta sin_i.
    v1_3d = (d.steps["sin_t"].expr * d.steps["v_t"].expr / sin_i - cos_t * n).applyfunc(sp.expand)
    coeff_v0 = sp.factor(v1_3d[0].coeff(v0[0]))
    coeff_n = sp.collect(v1_3d[0].coeff(n[0]), eta)
    V0, N, V1 = (sp.MatrixSymbol(name, 3, 1) for name in ("v0", "n", "v1"))
    components = coeff_v0 * v0 + coeff_n * n
    d.identity(
        "check_recombine",
        sp.Symbol("v1_x"),
        v1_3d[0],
        "Recombining sin_t u - cos_t n: sin_i cancels, leaving eta v0 + (eta cos_i - cos_t) n"
        " (each component alike).",
        sp.expand(v1_3d - components).applyfunc(sp.expand),
    )
    d.state(
        "v1",
        coeff_v0 * V0 + coeff_n * N,
        "The vector form of the code: v1 = eta v0 + (eta cos_i - cos_t) n.",
        lhs=V1,
        value=d.value(components),
    )
    v1 = d.value(components)  # in v0, n, eta
    d.identity(
        "check_snell",
        sp.Symbol("v1 x n"),
        eta * sp.Symbol("v0 x n"),
        "v1 x n = eta v0 x n: the sines (|v1 x n| = sin_t, |v0 x n| = sin_i) obey"
        " n1 sin_i = n2 sin_t.",
        (v1.cross(n) - eta * v0.cross(n)).applyfunc(lambda x: on_units(x)),
    )
    # |v1|^2 from the dot products v0.v0 = 1, n.n = 1, v0.n = -cos_i.
    a_, b_ = coeff_v0, coeff_n
    norm2 = a_**2 + 2 * a_ * b_ * (-cos_i) + b_**2
    d.identity(
        "check_unit",
        sp.Symbol("|v1|") ** 2,
        1,
        "v1 is a unit vector: eta^2 - 2 eta cos_i (eta cos_i - cos_t) + (eta cos_i - cos_t)^2"
        " = 1 with cos_t^2 = 1 - eta^2 (1 - cos_i^2).",
        sp.expand(sp.expand(norm2).subs(cos_t**2, d.steps["cos_t"].expr ** 2) - 1),
    )
    d.identity(
        "check_coplanar",
        sp.Symbol("v1 . (v0 x n)"),
        0,
        "v1 stays in the plane of incidence, spanned by v0 and n.",
        sp.expand(v1.dot(v0.cross(n))),
    )
    d.state(
        "tir",
        sp.Gt(eta**2 * (1 - cos_i**2), 1),
        "Total internal reflection: no real cos_t when eta^2 sin_i^2 > 1.",
    )
    s = sp.Symbol("s", positive=True)
    (critical,) = sp.solve(sp.Eq(1 - (n1 / n2) ** 2 * s**2, 0), s)
    d.state(
        "critical",
        critical,
        "The critical sine, where cos_t = 0: sin_c = 1 / eta = n2 / n1 (only for n1 > n2).",
        lhs=sp.Symbol("sin_c"),
    )
    # The angles route, theta_t = asin(eta sin theta_i), gives the same v1 in the plane.
    theta_i = sp.Symbol("theta_i", real=True)
    theta_t = sp.asin(eta * sp.sin(theta_i))
    angles = sp.Matrix([sp.sin(theta_t), -sp.cos(theta_t)])
    vector_form = sp.Matrix([eta * sp.sin(theta_i), -sp.sqrt(1 - eta**2 * sp.sin(theta_i) ** 2)])
    d.identity(
        "check_angles",
        angles,
        vector_form,
        "The angles route (acos, asin) gives the same v1 in exact arithmetic.",
        sp.simplify(angles - vector_form),
    )
    return d
