"""Reading a student's answer as numbers, and comparing it with the expected one.

Each function raises `_Wrong`, with what is wrong in words, or returns the
answer as floats. Complex numbers, True/False, text and iterators are wrong
answers, never numbers to convert.

>>> _close(_vector([0, 0, 1.0], "v1"), np.array([0, 0, 1.0]), "v1", 1e-12)
"""

import math
from collections.abc import Iterator, Mapping, Set

import numpy as np

from .grading import _num, _show, _Wrong


def _reals(x, what, size):
    """x as a float array of `size` numbers, refusing what only looks like numbers.

    Complex numbers (even with a zero imaginary part), True/False, text and
    iterators are wrong answers here, not numbers to convert.

    >>> _reals([1, 2, 3], "v1", 3)
    array([1., 2., 3.])
    >>> _reals(np.array([1, 0, 0]) + 0j, "v1", 3)
    Traceback (most recent call last):
    lesson.course.grading._Wrong: v1 should be real numbers, not complex: got ((1+0j), 0j, 0j)
    """
    numbers = "a number" if size == 1 else f"{size} numbers"
    if isinstance(x, (str, bytes, bytearray, Mapping, Set, Iterator)):
        raise _Wrong(f"{what} should be {numbers}, got {_show(x)}")
    items = list(x) if isinstance(x, (list, tuple)) and len(x) <= size else [x]
    for item in items:  # numpy would quietly turn True into 1.0
        if isinstance(item, (bool, np.bool_)):
            raise _Wrong(f"{what} should be {numbers}, not True/False: got {_show(x)}")
    try:
        a = np.asarray(x)
    except Exception:
        raise _Wrong(f"{what} should be {numbers}, got {_show(x)}") from None
    if a.size != size or (size > 1 and a.shape != (size,)):
        raise _Wrong(f"{what} should be {numbers}, got shape {a.shape}")
    for item in a.ravel().tolist() if a.dtype.kind == "O" else [a.ravel()[0]]:
        if isinstance(item, (complex, np.complexfloating)) or a.dtype.kind == "c":
            raise _Wrong(f"{what} should be real numbers, not complex: got {_show(x)}")
        if isinstance(item, (bool, np.bool_)):
            raise _Wrong(f"{what} should be {numbers}, not True/False: got {_show(x)}")
    if a.dtype.kind not in "iufO":
        raise _Wrong(f"{what} should be {numbers}, got {_show(x)}")
    try:
        a = a.astype(float).reshape(size)
    except (TypeError, ValueError):
        raise _Wrong(f"{what} should be {numbers}, got {_show(x)}") from None
    if not np.all(np.isfinite(a)):
        raise _Wrong(f"{what} is not finite: {_show(a if size > 1 else a[0])}")
    return a


def _vector(x, what):
    return _reals(x, what, 3)


def _number(x, what):
    return float(_reals(x, what, 1)[0])


def _close(got, want, what, atol, rtol=1e-9):
    if not np.all(np.abs(np.asarray(got) - np.asarray(want)) <= atol + rtol * np.abs(want)):
        raise _Wrong(f"{what} = {_show(got)} is off")


def _hit_triple(got):
    """(t, p1, v1) from a tuple/list of three, or from a Hit-like object."""
    if all(hasattr(got, a) for a in ("t", "point", "direction")):
        got = (got.t, got.point, got.direction)
    if not isinstance(got, (tuple, list)) or len(got) != 3:
        raise _Wrong(f"return None for a miss, or the three values (t, p1, v1); got {_show(got)}")
    return _number(got[0], "t"), _vector(got[1], "p1"), _vector(got[2], "v1")


def _show_hit(h):
    if h is None:
        return "None (a miss)"
    return f"t = {_num(h.t)}, p1 = {_show(h.point)}, v1 = {_show(h.direction)}"


def _compare_hit(got, case):
    want = case.expected
    if want is None:
        if got is not None:
            raise _Wrong("the ray misses here, so the answer is None; got a hit")
        return
    if got is None:
        if case.extra.get("miss_ok"):
            return
        raise _Wrong("the ray hits here, but your function returned None (a miss)")
    t, p1, v1 = _hit_triple(got)
    atol = case.extra.get("atol", 1e-9)
    _close(t, want.t, "t", atol)
    _close(p1, want.point, "p1", atol)
    _close(v1, want.direction, "v1", atol)


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _triangle_numbers(got, n):
    """The answer as a list of whole numbers, read no further than n + 1 of them (more
    than n is wrong already).

    A list, a tuple or a 1-d numpy array; text, dicts, sets and generators are
    refused unread (a generator may never end).

    >>> _triangle_numbers((1, 2.0, np.int64(1)), 3)
    [1, 2, 1]
    >>> _triangle_numbers(iter([1, 2]), 2)
    Traceback (most recent call last):
    lesson.course.grading._Wrong: return a list such as [1, 2], not a list_iterator (make a list of the triangle numbers)
    """
    if isinstance(got, (str, bytes, bytearray, Mapping, Set, Iterator)):
        raise _Wrong(
            f"return a list such as [1, 2], not a {type(got).__name__} "
            "(make a list of the triangle numbers)"
        )
    if isinstance(got, np.ndarray) and got.ndim == 1:
        got = got.tolist() if got.size <= n + 1 else got[: n + 1].tolist() + [0]
    if not isinstance(got, (list, tuple)):
        raise _Wrong(f"return a list of triangle numbers such as [1, 2], got {_show(got)}")
    seq = []
    for x in got[: n + 1]:
        if isinstance(x, (bool, np.bool_)) or not isinstance(
            x, (int, float, np.integer, np.floating)
        ):
            raise _Wrong(f"triangle numbers are whole numbers, got {_show(x)}")
        if not (math.isfinite(x) and float(x) == int(x)):
            raise _Wrong("triangle numbers are whole numbers")
        seq.append(int(x))
    return seq
