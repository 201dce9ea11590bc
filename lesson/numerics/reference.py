"""Reference answers for the stiff cases: exact rationals and 60-digit mpmath.

Every float is a rational number with a power of two for its denominator, so
`Fraction(x)` is the exact value of the input, not a rounding of it. The
decisions (hit or miss, refraction or total internal reflection) and every
quantity that needs no square root (a plane's or triangle's t, the sphere's
discriminant) are computed in exact rationals; what needs a square root is
computed from those rationals with mpmath at `DPS` digits. So the error
measured against these answers is the method's own, not the rounding of the
input.

`condition` answers the other question: how much does the exact answer move
when every input moves by one rounding unit (one float up or down) of its
dtype? A method cannot be expected to do better than that, and a case whose
decision flips under such a move is ill-conditioned: no method can be right
there except by luck.

mpmath is imported inside the functions, so `import lesson` does not load it.
"""

from fractions import Fraction

import numpy as np

from .._exact import DPS, _dot, _mp, _mpf, _mpv, _reflect, _unit, exact  # noqa: F401
from ..tracer.kinds import Plane, Sphere, Triangle

# === One ray, one surface: the first hit ahead of the ray === #

# Each kind's exact twin (see lesson.tracer.kinds): plane(p0, v0, a, n),
# triangle(p0, v0, q1, q2, q3), sphere(p0, v0, center, r).
plane, triangle, sphere = Plane.exact_case, Triangle.exact_case, Sphere.exact_case


def refraction(v0, n, eta):
    """Snell's law for the direction v0 at the normal n (either side, any lengths), eta = n1/n2.

    Total internal reflection is decided exactly: eta^2 sin^2 theta_i >= 1,
    that is eta^2 (|v0|^2 |n|^2 - (v0 . n)^2) >= |v0|^2 |n|^2 in rationals.
    Returns a dict: `tir` (bool) and the unit `direction` the light takes (the
    refracted one, or the mirror one on total internal reflection), mpmath.

    >>> r = refraction([0.6, -0.8, 0.0], [0.0, 1.0, 0.0], 1.0)
    >>> r["tir"], [float(x) for x in r["direction"]]
    (False, [0.6, -0.8, 0.0])
    """
    mp = _mp()
    v, n, eta = exact(v0), exact(n), exact(eta)
    vv, nn, vn = _dot(v, v), _dot(n, n), _dot(v, n)
    if vn > 0:  # face the normal towards the ray
        n, vn = [-x for x in n], -vn
    tir = eta * eta * (vv * nn - vn * vn) >= vv * nn
    if tir:
        return {"tir": True, "direction": _unit(_reflect(_mpv(v), _mpv(n)))}
    v_u, n_u = _unit(_mpv(v)), _unit(_mpv(n))
    cos_i = -_dot(v_u, n_u)
    e = _mpf(eta)
    cos_t = mp.sqrt(1 - e * e * (1 - cos_i * cos_i))
    direction = [e * (x + cos_i * y) - cos_t * y for x, y in zip(v_u, n_u)]
    return {"tir": False, "direction": direction}


# === Whole paths: the tracer in exact arithmetic === #


def trace(objects, p0, v0, max_bounces):
    """Follow one ray through mirrors (objects of `lesson.tracer.kinds`) exactly.

    Flat surfaces are intersected in rationals while the path stays rational
    (until the first sphere); a sphere's hit points need square roots, after
    which everything is mpmath. The surface just left is skipped (a flat one
    cannot be met again; a sphere left inwards only at its far root), as in
    the tracer's "exclude" mode, but with no tolerance: exact arithmetic has
    no self-intersection to guard against. Returns (points, directions, hits),
    directions as unit vectors.

    >>> from lesson import Plane
    >>> pts, dirs, hits = trace([Plane([0, 0, 0], [0, 0, 1])], [0.0, 0.0, 1.0], [1.0, 0.0, -1.0], 5)
    >>> hits, [float(x) for x in pts[0]]
    ([0], [1.0, 0.0, 0.0])
    """
    p, v = exact(p0), exact(v0)
    points, directions, hits = [], [], []
    last, inward = -1, False
    for _ in range(max_bounces):
        best = None
        for k, obj in enumerate(objects):
            t, normal = obj.exact_step(p, v, again=(k == last), inward=inward)
            if t is not None and (best is None or _mpf(t) < _mpf(best[0])):
                best = (t, k, normal)
        if best is None:
            break
        t, k, normal = best
        point = [x + t * y for x, y in zip(p, v)]
        normal = objects[k].exact_normal(point, normal)
        if not all(isinstance(x, Fraction) for x in normal):
            v = _mpv(v)  # a sphere's normal is mpmath: Fraction - mpf has no meaning
        v_new = _reflect(v, normal)
        # Only a curved surface can be met again, so only its `inward` counts.
        inward = _dot(v_new, normal) < 0
        points.append([_mpf(x) for x in point])
        directions.append(_unit([_mpf(x) for x in v_new]))
        hits.append(k)
        p, v, last = point, v_new, k
    return points, directions, hits


# === How hard is the problem itself? === #


def ulp_neighbours(x, dtype):
    """x one float down and one float up in `dtype` (x must be exactly representable)."""
    x = np.asarray(x, dtype=dtype)
    return np.nextafter(x, dtype(-np.inf)), np.nextafter(x, dtype(np.inf))


def condition(solve, inputs, dtype, value="t"):
    """How far the exact answer moves when the inputs move by one rounding unit.

    `solve(**inputs)` is one of this module's functions; each scalar of each
    input is moved one float down and one float up in `dtype` in turn. Returns
    (limit, flips): `limit` is the sum over the inputs of the larger move of
    `value` (t, or a direction) relative to its size, a first-order bound for
    moving all inputs at once; `flips` is True when some move changes the
    decision (hit or miss, refraction or total internal reflection). limit is
    nan when the exact answer has no `value` (a miss). With a tuple of names
    for `value`, `limit` is a dict of one limit per name.

    >>> lim, flips = condition(plane, {"p0": [0.0, 0.0, 1.0], "v0": [0.0, 0.0, -1.0],
    ...     "a": [0.0, 0.0, 0.0], "n": [0.0, 0.0, 1.0]}, np.float64)
    >>> f"{lim:.1e}", flips
    ('4.4e-16', False)
    """
    names = (value,) if isinstance(value, str) else tuple(value)
    inputs = {k: np.asarray(v, dtype=dtype) for k, v in inputs.items()}
    base = solve(**inputs)
    decision = "tir" if "tir" in base else "hit"
    refs = {k: _value(base, k) for k in names}
    total, flips = dict.fromkeys(names, 0.0), False
    for name, x in inputs.items():
        for i in np.ndindex(x.shape):
            worst = dict.fromkeys(names, 0.0)
            for moved in ulp_neighbours(x[i], dtype):
                y = x.copy()
                y[i] = moved
                out = solve(**{**inputs, name: y})
                if out[decision] != base[decision]:
                    flips = True
                    continue
                for k, ref in refs.items():
                    if ref is not None:
                        worst[k] = max(worst[k], _distance(_value(out, k), ref))
            for k in names:
                total[k] += worst[k]
    limit = {
        k: float("nan") if refs[k] is None else total[k] / max(_size(refs[k]), 1e-300)
        for k in names
    }
    return (limit[value] if isinstance(value, str) else limit), flips


def _value(out, key):
    return out.get(key) if out.get("hit", True) else None


def _distance(a, b):
    if isinstance(a, list):
        return float(_mp().sqrt(sum((_mpf(x) - _mpf(y)) ** 2 for x, y in zip(a, b))))
    return abs(float(_mpf(a) - _mpf(b)))


def _size(a):
    if isinstance(a, list):
        return float(_mp().sqrt(sum(_mpf(x) ** 2 for x in a)))
    return abs(float(_mpf(a)))


def relative_error(computed, ref):
    """|computed - ref| / |ref| for a number or a vector, computed from floats; inf if not finite."""
    c = np.asarray(computed, dtype=np.float64)
    if not np.all(np.isfinite(c)):
        return float("inf")
    if isinstance(ref, list):
        diff = [_mpf(Fraction(float(x))) - _mpf(y) for x, y in zip(c, ref)]
        return float(_mp().sqrt(sum(d * d for d in diff))) / _size(ref)
    return abs(float(_mpf(Fraction(float(c))) - _mpf(ref))) / _size(ref)
