"""Vector arithmetic on arrays of shape (..., 3), written out for speed.

`np.cross` and `np.linalg.norm` carry checks and dispatch that cost more than
the arithmetic on small arrays, and the tracer calls these on one ray at a time
as often as on millions.
"""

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
    """a / |a| over the last axis (callers make sure that a is not zero)."""
    return a / np.sqrt(dot(a, a))[..., None]
