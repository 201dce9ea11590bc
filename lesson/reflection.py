"""Mirror reflection: v1 = v0 - 2 (v0 . n) n.

Split v0 into its part along the normal, v_par = (v0 . n) n, and the rest,
v_perp = v0 - v_par. A mirror flips v_par and keeps v_perp, so
v1 = v_perp - v_par = v0 - 2 (v0 . n) n. Because n appears twice, -n gives the
same v1: the formula does not care which side of the mirror the ray is on.
"""

import numpy as np

from . import _validate
from ._vec import dot, exponent, max_abs, scale, unscale


def reflect(v, n):
    """Reflect direction(s) `v` in a mirror with normal(s) `n` of any length.

    v1 = v - 2 (v . n) n / (n . n); arrays of shape (3,) or (N, 3) broadcast.
    The length of v is kept, so a unit v gives a unit v1. v and n are each
    scaled by a power of two first (exactly), so that n of length 1e200
    (whose n . n would overflow) or 1e-200 (underflow) reflects as a unit n does.

    >>> reflect([1.0, -1.0, 0.0], [0.0, 2.0, 0.0])
    array([1., 1., 0.])
    """
    v = _validate.vectors(v, "v")
    n = _validate.vectors(n, "n", dtype=v.dtype)
    _validate.broadcast((("v", v), ("n", n)))
    big = max_abs(n)
    if np.any(big == 0):
        raise _validate.InputError("n must not be the zero vector")
    n = scale(n, exponent(big)[..., None])
    e = exponent(max_abs(v), degree=2)[..., None]
    v = scale(v, e)
    return unscale(v - (2 * dot(v, n) / dot(n, n))[..., None] * n, e)


def reflect_unit(v0, n):
    """The tracer's kernel: reflect unit rows v0 in unit normals n, no checks."""
    return v0 - (2 * dot(v0, n))[..., None] * n


def derive_reflection():
    """Derive v1 = v0 - 2 (v0 . n) n from v_perp - v_par, step by step.

    Returns a `lesson.derivation.Derivation` for a unit normal n. Steps:
    `v_par` = (v0 . n) n, `v_perp` = v0 - v_par, `v1` = v_perp - v_par,
    `formula` = v0 - 2 (v0 . n) n, and the identities `check_formula`
    (v1 is the formula), `check_split` (v_perp is perpendicular to n),
    `check_unit` (|v1| = |v0|) and `check_flip` (-n gives the same v1).

    >>> d = derive_reflection()
    >>> [step.holds for step in d.identities]
    [True, True, True, True]
    """
    import sympy as sp

    from .derivation import Derivation
    from .symbols import vector

    d = Derivation("Mirror reflection")
    S = d.symbols
    v0, n = S.v0, S.n

    def zero(x):
        # x for a unit n: its remainder on division by n . n - 1 (as a polynomial in n_z).
        return sp.rem(sp.expand(x), n.dot(n) - 1, n[2])

    v_par, v_perp, v1 = vector("v_par"), vector("v_perp"), vector("v1")
    d.define(
        "v_par", v_par, v0.dot(n) * n, "The part of v0 along the unit normal n: v_par = (v0 . n) n."
    )
    d.define("v_perp", v_perp, v0 - v_par, "The rest, along the mirror: v_perp = v0 - v_par.")
    d.identity(
        "check_split",
        v_perp.dot(n),
        0,
        "v_perp is perpendicular to n (for a unit n), so the split is the right one.",
        zero(d.unfold(v_perp).dot(n)),
    )
    d.define(
        "v1",
        v1,
        v_perp - v_par,
        "The mirror keeps v_perp and turns v_par round: v1 = v_perp - v_par.",
    )
    formula = v0 - 2 * v0.dot(n) * n
    d.state("formula", formula, "The formula of the code: v1 = v0 - 2 (v0 . n) n.", lhs=v1)
    d.identity(
        "check_formula",
        v1,
        formula,
        "v_perp - v_par is v0 - 2 (v0 . n) n.",
        sp.expand(d.unfold(v1) - formula),
    )
    d.identity(
        "check_unit",
        v1.dot(v1),
        v0.dot(v0),
        "Reflection keeps the length: a unit v0 gives a unit v1.",
        zero(formula.dot(formula) - v0.dot(v0)),
    )
    flipped = v0 - 2 * v0.dot(-n) * (-n)
    d.identity(
        "check_flip",
        flipped,
        formula,
        "Replacing n by -n changes nothing: either side of the mirror gives the same v1.",
        sp.expand(flipped - formula),
    )
    return d
