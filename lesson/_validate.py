"""Checks on user input, so that a bad argument fails early with its name.

Every public function passes its arguments through these helpers. They turn
lists, tuples and integer arrays into floating-point arrays of shape (..., 3),
keep float32 if that is what came in, and raise `InputError` (a `ValueError`)
whose message names the argument and says what is wrong with it.
"""

import math

import numpy as np

# The largest integer below which every int is a float64 exactly: a plain
# vector's ints up to it need no rounding rule (numpy's and Python's agree anyway).
EXACT_INT = 2**53


class InputError(ValueError):
    """A bad argument: the message names it and says what is wrong."""


class RangeError(InputError):
    """The answer exists but lies beyond the float range (a hit at t > 1.8e308)."""


def float_dtype(*values):
    """The floating dtype that the inputs call for: float32 only if all are float32."""
    kinds = {getattr(v, "dtype", None) for v in values}
    return np.float32 if kinds == {np.dtype(np.float32)} else np.float64


def real_array(value, name, dtype, what):
    """`value` as a new array of `dtype`, or an InputError saying it must be `what`.

    Complex numbers, booleans and strings are refused rather than converted
    (numpy would drop the imaginary part with only a warning, and read "1.5"
    or True as numbers); an int too large for a float is refused too.
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name} must be {what}, got {_shown(value)}") from None
    if np.iscomplexobj(raw) or (
        raw.dtype == object and any(isinstance(x, (complex, np.complexfloating)) for x in raw.flat)
    ):
        raise InputError(f"{name} must be real numbers, got complex {_shown(value)}")
    if raw.dtype.kind in "bUS" or (
        raw.dtype == object and any(isinstance(x, (bool, np.bool_, str, bytes)) for x in raw.flat)
    ):
        raise InputError(f"{name} must be {what}, got {_shown(value)}")
    if dtype is None:
        dtype = np.float32 if raw.dtype == np.float32 else np.float64
    try:
        # astype copies: nothing returned shares memory with the caller's array.
        return raw.astype(dtype)
    except OverflowError:
        raise InputError(
            f"{name} must be {what} within the float range, got {_shown(value)}"
        ) from None
    except (TypeError, ValueError):
        raise InputError(f"{name} must be {what}, got {_shown(value)}") from None


def _shown(value, limit=100):
    """repr(value) for a message, cut in the middle beyond `limit` characters (an int
    of 400 digits, an array of a million numbers)."""
    text = repr(value)
    if len(text) <= limit:
        return text
    return f"{text[: limit - 30]} ... {text[-20:]} ({len(text)} characters)"


def vectors(value, name, dtype=None):
    """`value` as a new finite float array of shape (..., 3)."""
    a = real_array(value, name, dtype, "numbers of shape (3,) or (N, 3)")
    if a.ndim == 0 or a.shape[-1] != 3:
        raise InputError(f"{name} must have shape (3,) or (N, 3), got shape {a.shape}")
    if not np.isfinite(a).all():  # the method, not np.all: no dispatch for one ray
        raise InputError(f"{name} must be finite, got {_first_bad(a)}")
    return a


def directions(value, name, dtype=None):
    """`value` scaled to unit length; a zero (or underflowing) vector is an error."""
    a = vectors(value, name, dtype)
    # Scale by the largest component first so that |v| neither overflows (1e200)
    # nor underflows (1e-200) before the division. (Column by column: numpy's
    # reductions over an axis of length 3 are several times slower, same values.)
    x, y, z = np.abs(a[..., 0]), np.abs(a[..., 1]), np.abs(a[..., 2])
    big = np.maximum(np.maximum(x, y), z)[..., None]
    if (big == 0).any():
        where = ""
        if a.ndim > 1 and a.size > 3:
            where = f", got it at row {int(np.flatnonzero(big.reshape(-1) == 0)[0])}"
        raise InputError(f"{name} must not be the zero vector{where}")
    a /= big
    x, y, z = a[..., 0], a[..., 1], a[..., 2]
    a /= np.sqrt(x * x + y * y + z * z)[..., None]
    return a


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
    ray = plain_ray(p0, v0)
    if ray is not None:
        return ray[0]
    p0 = one_vector(p0, "p0")
    return p0, one_direction(v0, "v0", dtype=p0.dtype)


def plain_ray(p0, v0):
    """((p0, v0), floats) of one plain float64 ray, or None for any other input:
    `plain_floats` with p0 and v0 as arrays too.

    >>> (p0, v0), floats = plain_ray([0, 0, 1], [0, 3, 4])
    >>> v0.tolist(), floats[3:]
    ([0.0, 0.6, 0.8], (0.0, 0.6, 0.8))
    """
    floats = plain_floats(p0, v0)
    if floats is None:
        return None
    return (np.array(floats[:3]), np.array(floats[3:])), floats


def plain_floats(p0, v0):
    """(p0x, p0y, p0z, v0x, v0y, v0z) of one plain float64 ray, v0 unit, as
    Python floats; None for any other input.

    The shortcut of `vectors` and `directions` for the common single ray: p0 and
    v0 each a list or tuple of three Python floats or ints (|int| <= 2**53), or
    a float64 array of shape (3,) (v0 also float32: it becomes float64 exactly).
    They are checked and v0 scaled to unit length on Python floats, with the
    arithmetic of `directions` in the same order (IEEE float64 either way, so
    the same bits). Anything else, bad input included, gives None: the caller
    then takes the general way, which raises its own error for it.

    >>> plain_floats((0, 0, 1), [0, 0, -2.0])
    (0.0, 0.0, 1.0, 0.0, 0.0, -1.0)
    """
    p = _plain3(p0, False)
    v = _plain3(v0, True) if p is not None else None
    if v is None:
        return None
    x, y, z = v
    # `directions` on floats: by the largest component, then by the length.
    big = max(abs(x), abs(y), abs(z))
    if big == 0:
        return None
    x, y, z = x / big, y / big, z / big
    s = math.sqrt(x * x + y * y + z * z)
    return (*p, x / s, y / s, z / s)


def _plain3(value, float32):
    """The three finite components of a plain vector as Python floats, else None
    (see `plain_floats`; `float32`: a float32 array of shape (3,) is plain too)."""
    kind = type(value)
    if kind is np.ndarray:
        if value.shape != (3,) or not (
            value.dtype == np.float64 or (float32 and value.dtype == np.float32)
        ):
            return None  # (a byte-swapped dtype equals neither: the general way)
        x, y, z = value.tolist()
    elif (kind is list or kind is tuple) and len(value) == 3:
        x, y, z = value
        tx, ty, tz = type(x), type(y), type(z)
        # Exactly float or int: not bool, nor numpy's scalars (their own dtypes).
        # (Written out, not a loop over the components: 0.14 µs less a vector, of the
        # 6 µs of a traced ray.)
        if not (tx is float and ty is float and tz is float):
            if not (
                (tx is float or tx is int and abs(x) <= EXACT_INT)
                and (ty is float or ty is int and abs(y) <= EXACT_INT)
                and (tz is float or tz is int and abs(z) <= EXACT_INT)
            ):
                return None
            x, y, z = float(x), float(y), float(z)
    else:
        return None
    # The sum is finite only if every term is (inf - inf and NaN give NaN); a sum
    # that overflows merely sends a good vector the general way.
    return (x, y, z) if math.isfinite(x + y + z) else None


def positive(value, name, dtype=np.float64):
    """`value` as a finite number (or array of them) greater than zero."""
    a = real_array(value, name, dtype, "a positive number")
    if not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise InputError(f"{name} must be a finite number > 0, got {value!r}")
    return a


def one_positive(value, name, dtype=np.float64):
    """`positive`, for exactly one number."""
    a = positive(value, name, dtype)
    if a.ndim:
        raise InputError(f"{name} must be one number, got shape {a.shape}")
    return a


def non_negative(value, name):
    """`value` as one finite float >= 0."""
    a = real_array(value, name, np.float64, "a number >= 0")
    if a.ndim:
        raise InputError(f"{name} must be one number, got shape {a.shape}")
    if not (np.isfinite(a) and a >= 0):
        raise InputError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(a)


def finite(value, name, what="finite numbers"):
    """`value` as a new float64 array of finite numbers (any shape)."""
    a = real_array(value, name, np.float64, what)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be {what}, got {value!r}")
    return a


def fraction(value, name):
    """`value` as one float in [0, 1] (a reflectivity, a probability)."""
    a = real_array(value, name, np.float64, "a number in [0, 1]")
    if a.ndim:
        raise InputError(f"{name} must be one number, got shape {a.shape}")
    if not (0 <= a <= 1):  # NaN fails too
        raise InputError(f"{name} must be a number in [0, 1], got {value!r}")
    return float(a)


def broadcast(vectors=(), scalars=()):
    """Check that (name, array) pairs broadcast: vectors over their leading axes.

    Returns the broadcast leading shape, or raises an InputError naming every
    argument and its shape.
    """
    shapes = [np.shape(a)[:-1] for _, a in vectors] + [np.shape(a) for _, a in scalars]
    try:
        return np.broadcast_shapes(*shapes)
    except ValueError:
        named = ", ".join(f"{name} {np.shape(a)}" for name, a in (*vectors, *scalars))
        raise InputError(f"the shapes of {named} do not broadcast together") from None


def _first_bad(a):
    flat = a.reshape(-1, 3)
    row = int(np.flatnonzero(~np.all(np.isfinite(flat), axis=1))[0])
    return flat[row].tolist() if flat.shape[0] == 1 else f"row {row}: {flat[row].tolist()}"


def representable(t, e):
    """t 2**e, the distance to a hit found in a scaled frame, or RangeError if it overflows."""
    from ._vec import unscale

    out = unscale(t, e)
    if not np.all(np.isfinite(out)):
        raise RangeError(f"the hit lies beyond the float range: t = {float(t)!r} * 2**{int(e)}")
    return out
