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
            f"eta must be one number or one per ray, shape {rays}, got shape {eta.shape}")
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
    cos2_t = np.where(grazing, (1 - eta) * (1 + eta) + eta * eta * cos_i * cos_i,
                      1 - eta * eta * sin2_i)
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
            "for many rays use lesson.refraction.snell")
    n1 = _validate.one_positive(n1, "n1", v.dtype)
    n2 = _validate.one_positive(n2, "n2", v.dtype)
    with np.errstate(over="ignore", under="ignore"):
        eta = n1 / n2
    if not (np.isfinite(eta) and eta > 0):
        raise _validate.RangeError(
            f"n1 / n2 must lie within the float range, got n1 = {float(n1)!r}, n2 = {float(n2)!r}")
    if v @ n > 0:  # face the normal towards the incoming ray
        n = -n
    v1, tir = snell(v, n, eta, method)
    return None if tir else v1


def derive_snell():
    """Derive the vector form of Snell's law from n1 sin_i = n2 sin_t.

    Works in the plane of incidence, normal n = (0, 1), incoming
    v0 = (sin_i, -cos_i). Returns a dict of sympy objects: the vector formula
    `v1` in 3-D symbols (v0, n, eta, with cos_i = -v0 . n), `cos_t`, the
    `tir_condition` (no real cos_t) and the `critical` sine, and checks that
    simplify to zero: `check_snell` (n1 sin_i - n2 sin_t), `check_unit`
    (|v1|^2 - 1), `check_angles` (the angles route's v1 minus the vector
    form's, the zero vector) and `check_sin2` (|v_t|^2 - (1 - cos_i^2) for
    unit v0 and n).

    >>> d = derive_snell()
    >>> d["check_snell"], d["check_unit"], d["critical"]
    (0, 0, n2/n1)
    """
    import sympy as sp

    n1, n2 = sp.symbols("n1 n2", positive=True)
    theta_i = sp.Symbol("theta_i", real=True)
    eta = n1 / n2
    sin_i, cos_i = sp.sin(theta_i), sp.cos(theta_i)
    # Plane of incidence: components (tangential, normal).
    n_2d = sp.Matrix([0, 1])
    v0_2d = sp.Matrix([sin_i, -cos_i])
    v_t = v0_2d + cos_i * n_2d
    cos_t = sp.sqrt(1 - eta**2 * sin_i**2)
    v1_2d = eta * v_t - cos_t * n_2d
    sin_t = v1_2d[0]  # the tangential component of a unit vector is the sine
    # The same formula for 3-D symbols, to lambdify and compare with `snell`.
    v0 = sp.Matrix(sp.symbols("v0_x v0_y v0_z", real=True))
    n = sp.Matrix(sp.symbols("n_x n_y n_z", real=True))
    eta_s = sp.Symbol("eta", positive=True)
    cos_i3 = -v0.dot(n)
    v1 = eta_s * (v0 + cos_i3 * n) - sp.sqrt(1 - eta_s**2 * (1 - cos_i3**2)) * n
    s = sp.Symbol("s", positive=True)
    (critical,) = sp.solve(sp.Eq(1 - eta**2 * s**2, 0), s)
    # The angles route, theta_t = asin(eta sin theta_i), gives the same v1:
    # its tangential part sin theta_t (v_t / sin theta_i) and normal part
    # -cos theta_t n match the vector form's eta v_t and -cos_t n.
    theta_t = sp.asin(eta * sin_i)
    v1_angles = sp.sin(theta_t) * v_t / sin_i - sp.cos(theta_t) * n_2d
    check_angles = sp.simplify(v1_angles - v1_2d)
    # sin_i^2 from |v_t|^2 equals 1 - cos_i^2 for a unit v0 and unit n.
    v_t3 = v0 + cos_i3 * n
    unit_v0_n = {v0[2]: sp.sqrt(1 - v0[0]**2 - v0[1]**2), n[2]: sp.sqrt(1 - n[0]**2 - n[1]**2)}
    check_sin2 = sp.simplify((v_t3.dot(v_t3) - (1 - cos_i3**2)).subs(unit_v0_n))
    return {
        "v1": v1, "cos_t": cos_t, "v1_plane": v1_2d,
        "tir_condition": sp.Gt(eta**2 * sin_i**2, 1),
        "critical": critical,
        "check_snell": sp.simplify(n1 * sin_i - n2 * sin_t),
        "check_unit": sp.simplify(v1_2d.dot(v1_2d) - 1),
        "v1_angles": v1_angles, "check_angles": check_angles, "check_sin2": check_sin2,
        "symbols": {"v0": v0, "n": n, "eta": eta_s, "n1": n1, "n2": n2, "theta_i": theta_i},
    }
