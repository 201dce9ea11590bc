"""Checks on user input, so that a bad argument fails early with its name.

Every public function passes its arguments through these helpers. They turn
lists, tuples and integer arrays into floating-point arrays of shape (..., 3),
keep float32 if that is what came in, and raise `InputError` (a `ValueError`)
whose message names the argument and says what is wrong with it.
"""

import numpy as np


class InputError(ValueError):
    """A bad argument: the message names it and says what is wrong."""


def float_dtype(*values):
    """The floating dtype that the inputs call for: float32 only if all are float32."""
    kinds = {np.asarray(v).dtype for v in values}
    return np.float32 if kinds == {np.dtype(np.float32)} else np.float64


def vectors(value, name, dtype=None):
    """`value` as a finite float array of shape (..., 3)."""
    try:
        a = np.asarray(value, dtype=dtype if dtype is not None else float_dtype(value))
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numbers of shape (3,) or (N, 3), got {value!r}") from None
    if a.ndim == 0 or a.shape[-1] != 3:
        raise InputError(f"{name} must have shape (3,) or (N, 3), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be finite, got {_first_bad(a)}")
    return a


def directions(value, name, dtype=None):
    """`value` scaled to unit length; a zero (or underflowing) vector is an error."""
    a = vectors(value, name, dtype)
    # Scale by the largest component first so that |v| neither overflows (1e200)
    # nor underflows (1e-200) before the division.
    big = np.max(np.abs(a), axis=-1, keepdims=True)
    if np.any(big == 0):
        raise InputError(f"{name} must not be the zero vector")
    a = a / big
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def one_vector(value, name, dtype=None):
    """`vectors`, for exactly one vector of shape (3,)."""
    a = vectors(value, name, dtype)
    if a.shape != (3,):
        raise InputError(f"{name} must be one vector of shape (3,), got shape {a.shape}")
    return a


def one_direction(value, name, dtype=None):
    """`directions`, for exactly one vector of shape (3,)."""
    return directions(one_vector(value, name, dtype), name)


def one_ray(p0, v0):
    """One ray: p0 a finite point, v0 scaled to unit length, both of shape (3,)."""
    p0 = one_vector(p0, "p0")
    return p0, one_direction(v0, "v0", dtype=p0.dtype)


def positive(value, name, dtype=np.float64):
    """`value` as a finite number (or array of them) greater than zero."""
    try:
        a = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a positive number, got {value!r}") from None
    if not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise InputError(f"{name} must be a finite number > 0, got {value!r}")
    return a


def same_rays(p0, v0):
    """Check that origins and directions pair up: both (3,) or both (N, 3)."""
    if p0.shape != v0.shape:
        raise InputError(
            f"p0 and v0 must have the same shape, got p0 {p0.shape} and v0 {v0.shape}"
        )


def _first_bad(a):
    flat = a.reshape(-1, 3)
    row = int(np.flatnonzero(~np.all(np.isfinite(flat), axis=1))[0])
    return flat[row].tolist() if flat.shape[0] == 1 else f"row {row}: {flat[row].tolist()}"
