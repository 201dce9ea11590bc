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
    """Show that v_perp - v_par = v0 - 2 (v0 . n) n, and that n -> -n changes nothing.

    Returns a dict of sympy objects: the symbolic vectors `v0`, `n` (unit normal,
    n . n = 1 substituted), `v_par`, `v_perp`, `v1`, and two expressions that
    simplify to the zero vector: `check_formula` and `check_flip`.

    >>> d = derive_reflection()
    >>> d["check_formula"], d["check_flip"]
    (Matrix([
    [0],
    [0],
    [0]]), Matrix([
    [0],
    [0],
    [0]]))
    """
    import sympy as sp

    v0 = sp.Matrix(sp.symbols("v0_x v0_y v0_z", real=True))
    n = sp.Matrix(sp.symbols("n_x n_y n_z", real=True))
    v_par = v0.dot(n) * n
    v_perp = v0 - v_par
    v1 = v_perp - v_par
    formula = v0 - 2 * v0.dot(n) * n
    flipped = v0 - 2 * v0.dot(-n) * (-n)
    return {
        "v0": v0,
        "n": n,
        "v_par": v_par,
        "v_perp": v_perp,
        "v1": v1,
        "formula": formula,
        "check_formula": sp.simplify(v1 - formula),
        "check_flip": sp.simplify(flipped - formula),
    }
