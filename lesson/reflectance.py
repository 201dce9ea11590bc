"""How much light a glass surface reflects: the Fresnel equations and Schlick's fit.

For cos_i and cos_t of the incoming and refracted rays (see `refraction`),
the reflectance for light polarised perpendicular (s) and parallel (p) to the
plane of incidence is

    R_s = ((n1 cos_i - n2 cos_t) / (n1 cos_i + n2 cos_t))^2
    R_p = ((n1 cos_t - n2 cos_i) / (n1 cos_t + n2 cos_i))^2

and unpolarised light reflects R = (R_s + R_p) / 2; on total internal
reflection R = 1. Schlick (1994) replaces this by

    R = R0 + (1 - R0) (1 - cos)^5,   R0 = ((n1 - n2) / (n1 + n2))^2,

where R0 is the exact reflectance at normal incidence and `cos` is the cosine
on the side of the less dense medium (cos_t when n1 > n2: using cos_i there, as
is often done, puts the steep rise at the wrong angle).
"""

import numpy as np

from . import _validate
from ._vec import exponent, largest, scale


def _cosines(cos_i, n1, n2):
    cos_i = _validate.real_array(cos_i, "cos_i", None, "a number in [0, 1]")
    bad = ~((cos_i >= 0) & (cos_i <= 1))  # NaN is bad too
    if np.any(bad):
        raise _validate.InputError(f"cos_i must lie in [0, 1], got {float(cos_i[bad].flat[0])}")
    n1 = _validate.positive(n1, "n1", cos_i.dtype)
    n2 = _validate.positive(n2, "n2", cos_i.dtype)
    # Only the ratio matters: scale both indices by one power of two (exactly),
    # so that n1 cos_i and (n1 / n2)^2 stay in range for indices of 1e200.
    e = exponent(largest(n1, n2))
    n1, n2 = scale(n1, e), scale(n2, e)
    sin2_t = (n1 / n2) ** 2 * (1 - cos_i) * (1 + cos_i)
    tir = sin2_t >= 1
    return cos_i, np.sqrt(np.maximum(1 - sin2_t, 0)), n1, n2, tir


def fresnel(cos_i, n1, n2):
    """Exact reflectance of unpolarised light going from index n1 into n2.

    cos_i in [0, 1] may be an array; returns R in [0, 1] (1 on total internal
    reflection).

    >>> round(float(fresnel(1.0, 1.0, 1.5)), 4)
    0.04
    """
    cos_i, cos_t, n1, n2, tir = _cosines(cos_i, n1, n2)
    with np.errstate(invalid="ignore", divide="ignore"):
        r_s = ((n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)) ** 2
        r_p = ((n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i)) ** 2
    # cos_i = cos_t = 0 (grazing) makes 0/0: all light is reflected there.
    r = np.where(tir | (cos_i == 0), 1.0, (r_s + r_p) / 2)
    return r if r.ndim else float(r)


def schlick(cos_i, n1, n2):
    """Schlick's approximation R0 + (1 - R0)(1 - cos)^5 to `fresnel`.

    >>> round(float(schlick(1.0, 1.0, 1.5)), 4)
    0.04
    """
    cos_i, cos_t, n1, n2, tir = _cosines(cos_i, n1, n2)
    r0 = ((n1 - n2) / (n1 + n2)) ** 2
    cos = np.where(n1 <= n2, cos_i, cos_t)
    r = np.where(tir, 1.0, r0 + (1 - r0) * (1 - cos) ** 5)
    return r if r.ndim else float(r)


def schlick_error(n1, n2, samples=2001):
    """Largest |schlick - fresnel| over cos_i in [0, 1], and the cos_i where it occurs.

    >>> err, at = schlick_error(1.0, 1.5)
    >>> f"{err:.4f} at cos_i = {at:.3f}"
    '0.0357 at cos_i = 0.088'
    """
    cos_i = np.linspace(0, 1, samples)
    err = np.abs(schlick(cos_i, n1, n2) - fresnel(cos_i, n1, n2))
    k = int(np.argmax(err))
    return float(err[k]), float(cos_i[k])


def derive_fresnel():
    """The Fresnel reflectance in sympy, R0 from it at normal incidence, and Schlick's form.

    Returns a dict of sympy objects: `cos_t`, `R_s`, `R_p`, `R`, `R0` (R at
    cos_i = 1, simplified), `schlick`, and `check_R0`, which simplifies to zero
    when R0 equals ((n1 - n2) / (n1 + n2))^2.

    >>> d = derive_fresnel()
    >>> d["R0"], d["check_R0"]
    ((n1 - n2)**2/(n1 + n2)**2, 0)
    """
    import sympy as sp

    n1, n2 = sp.symbols("n1 n2", positive=True)
    cos_i = sp.Symbol("cos_i", nonnegative=True)
    cos_t = sp.sqrt(1 - (n1 / n2) ** 2 * (1 - cos_i**2))
    r_s = ((n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)) ** 2
    r_p = ((n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i)) ** 2
    r = (r_s + r_p) / 2
    r0 = sp.factor(sp.simplify(r.subs(cos_i, 1)))
    cos = sp.Symbol("cos", nonnegative=True)
    schlick_expr = r0 + (1 - r0) * (1 - cos) ** 5
    return {
        "cos_t": cos_t, "R_s": r_s, "R_p": r_p, "R": r, "R0": r0,
        "schlick": schlick_expr,
        "check_R0": sp.simplify(r0 - ((n1 - n2) / (n1 + n2)) ** 2),
        "symbols": {"n1": n1, "n2": n2, "cos_i": cos_i, "cos": cos},
    }
