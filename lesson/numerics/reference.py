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


# === One ray, one surface: the first hit ahead of the ray === #

def plane(p0, v0, a, n):
    """Exact t of the ray p0 + t v0 (v0 of any length) at the plane through a, normal n.

    Returns a dict: `hit` (bool), `t` (Fraction or None), `point` and the
    reflected unit `direction` (mpmath) when it hits.

    >>> float(plane([0.0, 0.0, 2.0], [0.0, 0.0, -4.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0])["t"])
    0.5
    """
    p0, v0, a, n = exact(p0), exact(v0), exact(a), exact(n)
    den = _dot(v0, n)
    if den == 0:
        return {"hit": False, "t": None}
    t = _dot(_sub(a, p0), n) / den
    if t <= 0:
        return {"hit": False, "t": None}
    return _hit(p0, v0, t, n)


def triangle(p0, v0, q1, q2, q3):
    """Exact (t1, t2, t3) of the ray p0 + t1 v0 at the triangle q1 q2 q3, by Cramer's rule.

    Edges and corners count as hits, as in `lesson.triangle`. Returns a dict
    like `plane`'s, with `barycentric` = (t2, t3).

    >>> r = triangle([0.25, 0.25, 1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    >>> r["hit"], r["t"], r["barycentric"]
    (True, Fraction(1, 1), (Fraction(1, 4), Fraction(1, 4)))
    """
    p0, v0, q1, q2, q3 = (exact(x) for x in (p0, v0, q1, q2, q3))
    e1, e2, s = _sub(q2, q1), _sub(q3, q1), _sub(p0, q1)
    pvec = _cross(v0, e2)
    det = _dot(e1, pvec)
    if det == 0:
        return {"hit": False, "t": None}
    qvec = _cross(s, e1)
    t2, t3, t1 = _dot(s, pvec) / det, _dot(v0, qvec) / det, _dot(e2, qvec) / det
    if t1 <= 0 or t2 < 0 or t3 < 0 or t2 + t3 > 1:
        return {"hit": False, "t": None}
    out = _hit(p0, v0, t1, _cross(e1, e2))
    out["barycentric"] = (t2, t3)
    return out


def sphere(p0, v0, center, r):
    """The first root t > 0 of |p0 + t v0 - center|^2 = r^2, decided exactly.

    The discriminant b^2 - 4 a c is an exact rational, so tangency
    (discriminant 0, a miss as in `lesson.sphere`) is decided without
    rounding; t itself is an mpmath number. Returns a dict like `plane`'s.

    >>> r = sphere([0.0, 0.0, -5.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 1.0)
    >>> r["hit"], float(r["t"])
    (True, 4.0)
    """
    mp = _mp()
    p0, v0, c, r = exact(p0), exact(v0), exact(center), exact(r)
    f = _sub(p0, c)
    a, b, c0 = _dot(v0, v0), 2 * _dot(v0, f), _dot(f, f) - r * r
    disc = b * b - 4 * a * c0
    if disc <= 0:
        return {"hit": False, "t": None, "disc": disc}
    root = mp.sqrt(_mpf(disc))
    if b < 0 and c0 > 0:  # outside, sphere ahead: the near root
        # (-b - root) / 2a, written as c0 / q so that 60 digits stay 60 digits.
        t = 2 * _mpf(c0) / (-_mpf(b) + root)
    elif c0 < 0 or (c0 == 0 and b < 0):  # inside (or on it): the far root
        t = (-_mpf(b) + root) / (2 * _mpf(a))
    else:
        return {"hit": False, "t": None, "disc": disc}
    point = [_mpf(x) + t * _mpf(y) for x, y in zip(p0, v0)]
    out = _hit(p0, v0, t, _sub(point, _mpv(c)), point=point)
    out["disc"] = disc
    return out


def _hit(p0, v0, t, n, point=None):
    if point is None:
        point = [_mpf(x + t * y) if isinstance(t, Fraction) else _mpf(x) + t * _mpf(y)
                 for x, y in zip(p0, v0)]
    # The mirror direction of the unit incoming ray.
    direction = _unit(_reflect(_mpv(v0), _mpv(n)))
    return {"hit": True, "t": t, "point": point, "direction": direction}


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
    """Follow one ray through mirrors (`lesson` Plane, Sphere, Triangle objects) exactly.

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
            if obj.kind == "sphere":
                t, normal = _sphere_exact(p, v, obj, skip_near=(k == last), inward=inward)
            elif k == last:
                continue
            elif obj.kind == "plane":
                t, normal = _plane_exact(p, v, obj)
            else:
                t, normal = _triangle_exact(p, v, obj)
            if t is not None and (best is None or _mpf(t) < _mpf(best[0])):
                best = (t, k, normal)
        if best is None:
            break
        t, k, normal = best
        point = [x + t * y for x, y in zip(p, v)]
        if objects[k].kind == "sphere":
            # Leaving a sphere: outward normal from the exact point.
            normal = _sub(point, _mpv(exact(objects[k].center)))
        v_new = _reflect(v, normal)
        inward = objects[k].kind == "sphere" and _dot(v_new, normal) < 0
        points.append([_mpf(x) for x in point])
        directions.append(_unit([_mpf(x) for x in v_new]))
        hits.append(k)
        p, v, last = point, v_new, k
    return points, directions, hits


def _like(p, q):
    # Rationals while the path is rational, mpmath numbers once it is not.
    return q if isinstance(p[0], Fraction) else _mpv(q)


def _plane_exact(p, v, obj):
    a, n = _like(p, exact(obj.point)), _like(p, exact(obj.normal))
    den = _dot(v, n)
    if den == 0:
        return None, None
    t = _dot(_sub(a, p), n) / den
    return (t, n) if t > 0 else (None, None)


def _triangle_exact(p, v, obj):
    q1, q2, q3 = (_like(p, exact(q)) for q in (obj.q1, obj.q2, obj.q3))
    e1, e2, s = _sub(q2, q1), _sub(q3, q1), _sub(p, q1)
    pvec = _cross(v, e2)
    det = _dot(e1, pvec)
    if det == 0:
        return None, None
    qvec = _cross(s, e1)
    t2, t3, t1 = _dot(s, pvec) / det, _dot(v, qvec) / det, _dot(e2, qvec) / det
    if t1 <= 0 or t2 < 0 or t3 < 0 or t2 + t3 > 1:
        return None, None
    return t1, _cross(e1, e2)


def _sphere_exact(p, v, obj, skip_near, inward):
    mp = _mp()
    c, r = exact(obj.center), exact(obj.r)
    p = [_mpf(x) for x in p]
    v = [_mpf(x) for x in v]
    f = _sub(p, _mpv(c))
    a, b, c0 = _dot(v, v), 2 * _dot(v, f), _dot(f, f) - _mpf(r) ** 2
    if skip_near:
        # Leaving this sphere: outwards it is behind us; inwards, the far root.
        if not inward:
            return None, None
        l = [x - (_dot(f, v) / a) * y for x, y in zip(f, v)]
        disc = 4 * a * (_mpf(r) ** 2 - _dot(l, l))
        return ((-b + mp.sqrt(disc)) / (2 * a) if disc > 0 else None), None
    disc = b * b - 4 * a * c0
    if disc <= 0:
        return None, None
    root = mp.sqrt(disc)
    q = -(b + mp.sign(b) * root) / 2 if b != 0 else -root / 2
    t1, t2 = sorted([q / a, c0 / q]) if q != 0 else (-root / (2 * a), root / (2 * a))
    for t in (t1, t2):
        if t > 0:
            return t, None
    return None, None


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
    limit = {k: float("nan") if refs[k] is None else total[k] / max(_size(refs[k]), 1e-300)
             for k in names}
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
