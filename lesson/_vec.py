"""Vector arithmetic on arrays of shape (..., 3), written out for speed.

`np.cross` and `np.linalg.norm` carry checks and dispatch that cost more than
the arithmetic on small arrays, and the tracer calls these on one ray at a time
as often as on millions.
"""

import functools

import numpy as np


def dot(a, b):
    """a . b over the last axis: a0 b0 + a1 b1 + a2 b2, summed in that order."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def cross(a, b):
    """a x b over the last axis."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def unit(a):
    """a / |a| over the last axis (callers make sure that a is not zero).

    a is first scaled by a power of two (see below), so that |a|^2 neither
    overflows for a of length 1e200 nor underflows for 1e-200.
    """
    a = scale(a, exponent(max_abs(a))[..., None])
    return a / np.sqrt(dot(a, a))[..., None]


# === Scaling by powers of two === #
#
# Squares of coordinates overflow from ~1e154 (1e19 in float32) and underflow
# below ~1e-154, so |f|^2 - r^2 for a sphere of radius 1e160 is inf - inf. The
# kernels therefore work in a frame scaled by one power of two 2**-e, and scale
# the answer back. The frame puts the largest magnitude as high as products of
# `degree` of them (a few summed) allow: 2**509 for squares in float64, 2**338
# for triple products (2**61, 2**39 in float32), so that small coordinates keep
# as many binades above the subnormals as possible.
# Multiplying by a power of two is exact (except into subnormals), so wherever
# nothing overflowed or underflowed before, every result is bit-for-bit the
# same as unscaled.


def exponent(big, degree=None):
    """e with big * 2**-e in [0.5, 1), or, given `degree`, in [2**(top - 1), 2**top)
    with top the largest for which sums of a few products of `degree` such
    numbers stay below the overflow threshold."""
    e = np.frexp(big)[1]
    if degree is None:
        return e
    return e - (np.finfo(np.asarray(big).dtype).maxexp // degree - 3)


def scale(a, e):
    """a * 2**-e, exactly (for vectors a, pass e[..., None]: one e per vector)."""
    return np.ldexp(a, -e)


def unscale(a, e):
    """a * 2**e, exactly; +-inf where that is beyond the float range."""
    with np.errstate(over="ignore"):
        return np.ldexp(a, e)


def largest(*arrays):
    """The elementwise maximum of arrays that broadcast together."""
    return functools.reduce(np.maximum, arrays)


def max_abs(a):
    """The largest |component| of each vector (the infinity norm)."""
    return np.max(np.abs(a), axis=-1)


def differences(pairs, scalars=(), degree=1):
    """Each p - o for the pairs (p, o), and each scalar, scaled by one power of two 2**-e.

    Returns (differences, scalars, e): per row, the largest magnitude of them
    all is put as high as products of `degree` of them allow (see `exponent`),
    so that they neither overflow nor underflow. Where a difference overflows (1e308 - -1e308)
    the halves are subtracted instead: p / 2 - o / 2 is exact and finite.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        d = [p - o for p, o in pairs]
    k = 0
    big = largest(*(max_abs(x) for x in d))
    if not np.all(np.isfinite(big)):
        k = (~np.isfinite(big)).astype(np.int32)
        d = [
            np.where(k[..., None] > 0, scale(p, k[..., None]) - scale(o, k[..., None]), x)
            for (p, o), x in zip(pairs, d)
        ]
    scalars = [scale(s, k) for s in scalars]
    e = exponent(largest(*(max_abs(x) for x in d), *(np.abs(s) for s in scalars)), degree)
    return [scale(x, e[..., None]) for x in d], [scale(s, e) for s in scalars], e + k
