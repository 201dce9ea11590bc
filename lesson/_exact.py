"""Exact arithmetic for the reference answers: rationals, and mpmath at `DPS` digits.

Every float is a rational number with a power of two for its denominator, so
`Fraction(x)` is the exact value of the input, not a rounding of it. These
helpers serve the exact twin of each kind of surface (`exact_case`,
`exact_step` in `lesson.tracer.kinds`) and `lesson.numerics.reference`.
mpmath is imported inside the functions, so `import lesson` does not load it.
"""

from fractions import Fraction

import numpy as np

DPS = 60


def _mp():
    import mpmath

    mpmath.mp.dps = DPS
    return mpmath


def exact(x):
    """The exact rational value of a float array, as nested lists of Fraction."""
    a = np.asarray(x)
    if a.ndim == 0:
        return Fraction(float(a))
    return [exact(row) for row in a]


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _sub(a, b):
    return [x - y for x, y in zip(a, b)]


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _mpf(q):
    mp = _mp()
    return mp.mpf(q.numerator) / q.denominator if isinstance(q, Fraction) else mp.mpf(q)


def _mpv(v):
    return [_mpf(x) for x in v]


def _reflect(v, n):
    # v - 2 (v . n) n / (n . n): n of any length, no square root.
    k = 2 * _dot(v, n) / _dot(n, n)
    return [x - k * y for x, y in zip(v, n)]


def _unit(v):
    mp = _mp()
    s = mp.sqrt(_dot(v, v))
    return [x / s for x in v]


def _hit(p0, v0, t, n, point=None):
    if point is None:
        point = [
            _mpf(x + t * y) if isinstance(t, Fraction) else _mpf(x) + t * _mpf(y)
            for x, y in zip(p0, v0)
        ]
    # The mirror direction of the unit incoming ray.
    direction = _unit(_reflect(_mpv(v0), _mpv(n)))
    return {"hit": True, "t": t, "point": point, "direction": direction}


def _like(p, q):
    # Rationals while the path is rational, mpmath numbers once it is not.
    return q if isinstance(p[0], Fraction) else _mpv(q)


def _cramer(p, v, q1, q2, q3):
    """(t1, t2, t3, e1 x e2) of the ray p + t1 v at the triangle q1 q2 q3 by Cramer's
    rule, or None when the ray is parallel to its plane (exact arithmetic)."""
    e1, e2, s = _sub(q2, q1), _sub(q3, q1), _sub(p, q1)
    pvec = _cross(v, e2)
    det = _dot(e1, pvec)
    if det == 0:
        return None
    qvec = _cross(s, e1)
    return _dot(e2, qvec) / det, _dot(s, pvec) / det, _dot(v, qvec) / det, _cross(e1, e2)
