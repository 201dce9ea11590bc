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

    Returns a `lesson.derivation.Derivation` in the names of this module.
    Steps: `cos_t`, the amplitudes `r_s`, `r_p`, the reflectances `R_s`, `R_p`,
    `R` (their mean), `R0` (R at cos_i = 1, simplified), `schlick`; identities
    `check_R0` (R0 = ((n1 - n2) / (n1 + n2))^2) and `check_schlick_ends`
    (Schlick's curve is R0 at cos = 1 and 1 at cos = 0). Values are in cos_i,
    n1, n2 (and cos).

    >>> d = derive_fresnel()
    >>> d["R0"], d.steps["check_R0"].holds
    ((n1 - n2)**2/(n1 + n2)**2, True)
    """
    import sympy as sp

    from .derivation import Derivation

    d = Derivation("Fresnel reflectance and Schlick's approximation")
    S = d.symbols
    n1, n2, cos_i, cos_t, cos = S.n1, S.n2, S.cos_i, S.cos_t, S.cos
    d.define(
        "cos_t",
        cos_t,
        sp.sqrt(1 - (n1 / n2) ** 2 * (1 - cos_i**2)),
        "The refracted ray's cosine, from Snell's law (not real past the critical angle).",
    )
    r_s, r_p, R_s, R_p, R, R0 = sp.symbols("r_s r_p R_s R_p R R0", real=True)
    d.define(
        "r_s",
        r_s,
        (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t),
        "The amplitude reflected for light polarised perpendicular to the plane of incidence.",
    )
    d.define(
        "r_p",
        r_p,
        (n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i),
        "The amplitude for light polarised parallel to it.",
    )
    d.define("R_s", R_s, r_s**2, "The reflected power is the amplitude squared.")
    d.define("R_p", R_p, r_p**2, "Likewise for p.")
    d.define("R", R, (R_s + R_p) / 2, "Unpolarised light (sun, lamp) is an even mix of the two.")
    r0 = sp.factor(sp.simplify(d["R"].subs(cos_i, 1)))
    d.define("R0", R0, r0, "At normal incidence (cos_i = 1, so cos_t = 1) both give the same.")
    d.identity(
        "check_R0",
        R0,
        ((n1 - n2) / (n1 + n2)) ** 2,
        "R0 is ((n1 - n2) / (n1 + n2))^2: 0.04 for air to glass (1 to 1.5).",
        sp.simplify(r0 - ((n1 - n2) / (n1 + n2)) ** 2),
    )
    schlick_expr = R0 + (1 - R0) * (1 - cos) ** 5
    d.state(
        "schlick",
        schlick_expr,
        "Schlick's approximation: exact R0, and a fifth power of 1 - cos for the rise"
        " (cos on the less dense side).",
        lhs=sp.Symbol("R_Schlick"),
    )
    d.identity(
        "check_schlick_ends",
        sp.Tuple(sp.Subs(schlick_expr, cos, 1), sp.Subs(schlick_expr, cos, 0)),
        sp.Tuple(R0, 1),
        "Schlick's curve is exact at both ends: R0 head on, 1 at grazing.",
        (sp.expand(schlick_expr.subs(cos, 1) - R0), sp.expand(schlick_expr.subs(cos, 0) - 1)),
    )
    return d
