"""Self-checks for the course's exercises: run the student's function, say how it did.

Each `check_*` function takes the student's answer (a function, or a value),
runs it on ordinary cases and on hard ones (the cases where a naive
computation breaks), compares with `lesson`'s own functions and returns a
`Feedback`:

- "correct" when every case passes;
- "not yet" with the first failing case: its input, what was expected there,
  what came back and a hint. Where the expected value would give the
  exercise's own answer away, the message says what is wrong without it;
- "not answered yet" when the answer is still the stub (the function raises
  NotImplementedError, or the value is None).

A check never raises because of the student's answer: a wrong type, a wrong
shape, NaN or an exception inside the student's code all become "not yet".

>>> import lesson
>>> check_reflect(lambda v0, n: lesson.reflect(v0, n)).status
'correct'
>>> check_reflect(lambda v0, n: v0).status
'not yet'
>>> def stub(v0, n):
...     raise NotImplementedError
>>> check_reflect(stub).status
'not answered yet'
"""

import copy
import warnings
from dataclasses import dataclass, field

import numpy as np

CORRECT, NOT_YET, NOT_ANSWERED = "correct", "not yet", "not answered yet"


@dataclass(frozen=True)
class Feedback:
    """What a check found: `status` (correct / not yet / not answered yet) and the `message`."""

    status: str
    message: str
    case: str | None = None

    def __repr__(self):
        return self.message

    def __bool__(self):
        return self.status == CORRECT


@dataclass(frozen=True)
class Case:
    """One input, its expected result, and the hint to give when the answer differs."""

    label: str
    args: dict
    expected: object
    hint: str
    hard: bool = False
    reveal: bool = True
    extra: dict = field(default_factory=dict)


class _Wrong(Exception):
    """Raised by a comparison: the answer is wrong, with a description of how."""


# === Showing numbers and vectors in the messages === #


def _num(x):
    return np.format_float_positional(float(x), precision=6, unique=True, trim="-") \
        if abs(float(x)) < 1e7 or float(x) == 0 else f"{float(x):.6e}"


def _show(x):
    """A short, stable text form of an input or a result."""
    if x is None:
        return "None"
    if isinstance(x, (bool, np.bool_)):
        return str(bool(x))
    if isinstance(x, (int, float, np.integer, np.floating)):
        return _num(x)
    if isinstance(x, str):
        return repr(x)
    if hasattr(x, "objects") and hasattr(x, "trace"):
        return f"a Scene of {len(x.objects)} objects"
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return _short(repr(x))
    if a.ndim == 1 and a.size <= 6:
        return "(" + ", ".join(_num(v) for v in a) + ")"
    if a.ndim >= 2 and a.shape[-1] == 3 and a.size <= 24:
        return "[" + ", ".join(_show(r) for r in a) + "]"
    return _short(repr(x))


def _short(s, n=120):
    return s if len(s) <= n else s[: n - 3] + "..."


def _show_args(args):
    return ", ".join(f"{k} = {_show(v)}" for k, v in args.items())


# === Running the student's code === #


def _call(fn, args):
    """fn(**args) on copies (so a student's in-place change cannot spoil the next case).

    Warnings from the student's code (numpy's "invalid value in sqrt") are
    silenced: the comparison reports what came of them.
    """
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        return fn(**{k: copy.deepcopy(v) for k, v in args.items()})


def run_cases(name, fn, cases, compare, show_expected=_show):
    """Run `fn` on every case; the first failure (or the stub) decides the feedback."""
    if not callable(fn):
        return Feedback(NOT_YET, f"not yet: {name} should be a function, got {_short(repr(fn))}.")
    for k, case in enumerate(cases, 1):
        where = f"case {k} of {len(cases)} ({case.label}{', a hard case' if case.hard else ''})"
        try:
            got = _call(fn, case.args)
        except NotImplementedError:
            return _not_answered(name)
        except Exception as e:  # the student's code failed: that is feedback, not a crash
            return _not_yet(where, case, f"your {name} raised {type(e).__name__}: "
                                        f"{_short(str(e), 200)}", show_expected)
        try:
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore")
                compare(got, case)
        except _Wrong as e:
            return _not_yet(where, case, str(e), show_expected)
        except Exception as e:  # an answer of a kind the comparison cannot even read
            return _not_yet(where, case, f"could not read the answer {_short(repr(got))} "
                                        f"({type(e).__name__}: {_short(str(e), 120)})",
                            show_expected)
    n_hard = sum(c.hard for c in cases)
    return Feedback(CORRECT, f"correct: {name} passes all {len(cases)} cases "
                             f"({len(cases) - n_hard} ordinary, {n_hard} hard).")


def _not_answered(name):
    return Feedback(NOT_ANSWERED, f"not answered yet: {name} is still the stub. Write it, "
                                  "run its cell, then run this check again.")


def _not_yet(where, case, problem, show_expected):
    lines = [f"not yet: {where}", f"  input:    {_show_args(case.args)}"]
    if case.reveal:
        lines.append(f"  expected: {show_expected(case.expected)}")
    lines += [f"  problem:  {problem}", f"  hint:     {case.hint}"]
    return Feedback(NOT_YET, "\n".join(lines), case.label)


# === Comparing results === #


def _vector(x, what):
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise _Wrong(f"{what} should be 3 numbers, got {_short(repr(x))}") from None
    if a.shape != (3,):
        raise _Wrong(f"{what} should have shape (3,), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise _Wrong(f"{what} is not finite: {_show(a)}")
    return a


def _number(x, what):
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise _Wrong(f"{what} should be a number, got {_short(repr(x))}") from None
    if a.size != 1:
        raise _Wrong(f"{what} should be one number, got shape {a.shape}")
    v = float(a.reshape(()))
    if not np.isfinite(v):
        raise _Wrong(f"{what} is not finite: {v}")
    return v


def _close(got, want, what, atol, rtol=1e-9):
    if not np.all(np.abs(np.asarray(got) - np.asarray(want)) <= atol + rtol * np.abs(want)):
        raise _Wrong(f"{what} = {_show(got)} is off")


def _hit_triple(got):
    """(t, p1, v1) from a tuple/list of three, or from a Hit-like object."""
    if all(hasattr(got, a) for a in ("t", "point", "direction")):
        got = (got.t, got.point, got.direction)
    if not isinstance(got, (tuple, list)) or len(got) != 3:
        raise _Wrong(f"return None for a miss, or the three values (t, p1, v1); "
                     f"got {_short(repr(got))}")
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


# === Exercise 1: the plane, and the mirror === #


def plane_cases():
    """Rays and planes through the origin (v0 and n of unit length), with lesson's answers."""
    from .plane import intersect_plane

    raw = [
        ("ordinary", (0, 0, 2), (1, 0, -1), (0, 0, 1),
         "solve (p0 + t v0) . n = 0 for t, then p1 = p0 + t v0 and v1 = v0 - 2 (v0 . n) n.", False),
        ("oblique plane", (1, 2, 3), (-1, -1, -2), (1, 1, 1),
         "all three components matter: use dot products, not only the z coordinate.", False),
        ("ray pointing away", (0, 0, 2), (1, 0, 1), (0, 0, 1),
         "the ray is p0 + t v0 for t > 0 only: a negative t is behind the start, a miss.", False),
        ("ray from the back side", (0, 0, -2), (1, 0, 1), (0, 0, 1),
         "n may point away from the ray: the same formulas work, nothing to flip for v1.", False),
        ("parallel ray", (0, 0, 1), (1, 0, 0), (0, 0, 1),
         "v0 . n = 0: the ray never meets the plane. Test for it instead of dividing by 0.",
         False),
        ("parallel ray in the plane", (1, 0, 0), (0, 1, 0), (0, 0, 1),
         "v0 . n = 0 and p0 . n = 0 gives 0 / 0: a ray lying in the plane has nothing to "
         "reflect from, a miss.", True),
        ("starting on the plane", (0, 0, 0), (1, 0, 1), (0, 0, 1),
         "t = 0 is the start of the ray, not a hit: only t > 0 counts.", True),
        ("small v0 . n (the footnote)", (0, 0, 1), (1, 0, -1e-4), (0, 0, 1),
         "v0 . n is small but not zero: the ray does meet the plane, far away (t = 1 / 1e-4). "
         "Only v0 . n = 0 exactly means parallel.", True),
    ]
    cases = []
    for label, p0, v0, n, hint, hard in raw:
        args = {"p0": np.array(p0, float), "v0": _unit(v0), "n": _unit(n)}
        cases.append(Case(label, args, intersect_plane(**args), hint, hard))
    return cases


def check_plane(hit_plane):
    """Check `hit_plane(p0, v0, n)`: None for a miss, else (t, p1, v1) (or a lesson.Hit).

    >>> import lesson
    >>> check_plane(lesson.intersect_plane).status
    'correct'
    """
    return run_cases("hit_plane", hit_plane, plane_cases(), _compare_hit, _show_hit)


def check_reflect(reflect_dir):
    """Check `reflect_dir(v0, n)` -> v1, the mirror image of v0 in the plane with unit normal n."""
    from .reflection import reflect

    raw = [("ordinary", (1, 0, -1), (0, 0, 1), False,
            "split v0 into (v0 . n) n along the normal and the rest; flip only the first."),
           ("oblique mirror", (0.2, -0.5, 0.3), (1, 2, 2), False,
            "use the whole dot product v0 . n, not one component."),
           ("normal turned round", (1, 0, -1), (0, 0, -1), False,
            "n appears twice in v0 - 2 (v0 . n) n: -n gives the same v1."),
           ("straight on", (0, 0, -1), (0, 0, 1), False,
            "a ray along the normal comes straight back: v1 = -v0."),
           ("grazing", (1, 0, 0), (0, 0, 1), True,
            "a ray along the mirror (v0 . n = 0) goes on unchanged: v1 = v0.")]
    cases = []
    for label, v0, n, hard, hint in raw:
        args = {"v0": _unit(v0), "n": _unit(n)}
        cases.append(Case(label, args, reflect(args["v0"], args["n"]), hint, hard))

    def compare(got, case):
        _close(_vector(got, "v1"), case.expected, "v1", 1e-12)

    return run_cases("reflect_dir", reflect_dir, cases, compare)


# === Exercise 2: the sphere === #


def sphere_cases():
    """Rays and spheres about the origin, with lesson's (robust) answers."""
    from .sphere import intersect_sphere

    raw = [
        ("ordinary", (0, 0, -5), (0, 0, 1), 1.0, False,
         "a = v0 . v0, b = 2 v0 . p0, c = p0 . p0 - r^2; the first positive root is t."),
        ("off centre", (0.5, 0, -3), (0, 0, 1), 1.0, False,
         "the normal at p1 is p1 / |p1|; reflect v0 in it."),
        ("another radius", (3, 4, 0), (-3, -4, 1), 2.0, False,
         "c = p0 . p0 - r^2 uses the radius squared."),
        ("miss", (2, 0, -3), (0, 0, 1), 1.0, False,
         "b^2 - 4ac < 0 means no real root: the ray misses."),
        ("sphere behind the ray", (0, 0, 5), (0, 0, 1), 1.0, False,
         "both roots negative: the sphere is behind the start, a miss."),
        ("starting inside", (0.5, 0, 0), (0, 0, 1), 1.0, True,
         "t1 < 0 < t2: the ray starts inside and meets the wall at t2; the normal there "
         "points inwards (it still reflects as a mirror)."),
        ("starting at the centre", (0, 0, 0), (1, 0, 0), 2.0, True,
         "from the centre every direction meets the wall at t = r and comes straight back."),
        ("tangent", (1, 0, -3), (0, 0, 1), 1.0, True,
         "a tangent ray grazes the sphere: None, or a hit at the touching point with v1 = v0."),
        ("far, small sphere", (0.3, 0, -1e7), (0, 0, 1), 0.5, True,
         "far away b^2 and 4ac are huge and nearly equal, so b^2 - 4ac loses its digits. "
         "Compute it from the ray's closest approach to the centre instead: with unit v0, "
         "(b^2 - 4ac) / 4 = r^2 - |p0 - (p0 . v0) v0|^2."),
    ]
    cases = []
    for label, p0, v0, r, hard, hint in raw:
        args = {"p0": np.array(p0, float), "v0": _unit(v0), "r": r}
        want = intersect_sphere(**args)
        extra = {}
        if label == "tangent":
            # lesson calls a tangent ray a miss; a grazing hit is also right.
            from .hit import make_hit

            want = make_hit(args["p0"], args["v0"], 3.0, np.array([1.0, 0, 0]))
            extra = {"miss_ok": True, "atol": 1e-6}
        if label.startswith("far"):
            extra = {"atol": 1e-6}
        cases.append(Case(label, args, want, hint, hard, extra=extra))
    return cases


def check_sphere(hit_sphere):
    """Check `hit_sphere(p0, v0, r)` for the sphere of radius r about the origin.

    >>> import lesson
    >>> check_sphere(lambda p0, v0, r: lesson.intersect_sphere(p0, v0, r)).status
    'correct'
    """
    return run_cases("hit_sphere", hit_sphere, sphere_cases(), _compare_hit, _show_hit)


# === Exercise 3: the triangle === #


def triangle_cases():
    """Rays and triangles, with lesson's (watertight) answers."""
    from .triangle import intersect_triangle

    unit_tri = ((0, 0, 0), (1, 0, 0), (0, 1, 0))
    tiny = tuple(tuple(1e-4 * np.array(q)) for q in unit_tri)
    raw = [
        ("ordinary", (0.2, 0.3, 1), (0, 0, -1), unit_tri, False,
         "solve p0 + t1 v0 = q1 + t2 (q2 - q1) + t3 (q3 - q1) for t1, t2, t3."),
        ("exercise 4's first triangle", (1, 0, -2), (1, 1, 5),
         ((1, 0, 0), (5, 2, 3), (3, 5, 3)), False,
         "the normal is (q2 - q1) x (q3 - q1), divided by its length."),
        ("outside the triangle", (0.8, 0.8, 1), (0, 0, -1), unit_tri, False,
         "the plane is hit, but t2 + t3 > 1: outside the triangle, a miss."),
        ("triangle behind the ray", (0.2, 0.3, -1), (0, 0, -1), unit_tri, False,
         "t1 must be > 0."),
        ("from below", (0.2, 0.3, -1), (0, 0, 1), unit_tri, False,
         "a triangle is hit from either side."),
        ("on an edge", (0.5, 0.5, 1), (0, 0, -1), unit_tri, True,
         "edges count: t2 >= 0, t3 >= 0 and t2 + t3 <= 1, with equality allowed."),
        ("through a corner", (0, 0, 1), (0, 0, -1), unit_tri, True,
         "corners count too: t2 = t3 = 0 is q1 itself."),
        ("parallel, in the plane", (-1, 0.2, 0), (1, 0, 0), unit_tri, True,
         "v0 lies in the triangle's plane: the 3 x 3 system is singular. That is a miss, "
         "not an error."),
        ("a tiny triangle", (2e-5, 3e-5, 1), (0, 0, -1), tiny, True,
         "the determinant scales with the triangle's size squared: a fixed cut-off such as "
         "|det| < 1e-6 throws small triangles away. Test det = 0, or scale the cut-off."),
    ]
    cases = []
    for label, p0, v0, (q1, q2, q3), hard, hint in raw:
        args = {"p0": np.array(p0, float), "v0": _unit(v0), "q1": np.array(q1, float),
                "q2": np.array(q2, float), "q3": np.array(q3, float)}
        want = intersect_triangle(**args)
        atol = 1e-13 if label.startswith("a tiny") else 1e-9
        cases.append(Case(label, args, want, hint, hard, extra={"atol": atol}))
    return cases


def check_triangle(hit_triangle):
    """Check `hit_triangle(p0, v0, q1, q2, q3)`: None for a miss, else (t, p1, v1).

    >>> import lesson
    >>> check_triangle(lesson.intersect_triangle).status
    'correct'
    """
    return run_cases("hit_triangle", hit_triangle, triangle_cases(), _compare_hit, _show_hit)


# === Exercise 4: bouncing between triangles === #


def bounce_cases():
    """Scenes of mirror triangles, with the order lesson.Scene finds them hit (from 1)."""
    from .scene import Scene
    from .surfaces import Triangle

    ex4 = [((1, 0, 0), (5, 2, 3), (3, 5, 3)), ((2, 1, 0), (7, 1, 2), (5, 5, 3))]
    floor_ceiling = [((-1, -1, 0), (20, -1, 0), (-1, 20, 0)),
                     ((-1, -1, 1), (-1, 20, 1), (20, -1, 1))]
    corner = [((0, 0, 0), (4, 0, 0), (0, 4, 0)), ((0, 0, 0), (0, 4, 0), (0, 0, 4))]
    raw = [
        ("exercise 4", ex4, (1, 0, -2), (1, 1, 5), False, False,
         "from each hit point, look for the nearest triangle ahead along the reflected "
         "direction; stop when none is hit."),
        ("two parallel mirrors", floor_ceiling, (0.1, 0.1, 0.5), (1, 0.3, -1), False, True,
         "between two mirrors the ray goes back and forth until it leaves past an edge."),
        ("a ray that misses", ex4, (1, 0, -2), (-1, 0, 0), False, True,
         "no triangle ahead: an empty list."),
        ("a corner of two mirrors", corner, (1, 1, 1), (-1, -0.2, -0.5), True, True,
         "after a bounce the hit point is rounded and may lie just behind the mirror: the "
         "next search can find the same triangle again at t ~ 1e-16. A flat mirror cannot "
         "be hit twice in a row, so leave out the one just hit."),
    ]
    cases = []
    for label, tris, p0, v0, hard, reveal, hint in raw:
        path = Scene([Triangle(*q) for q in tris]).trace(p0, v0)
        args = {"triangles": [tuple(np.array(q, float) for q in t) for t in tris],
                "p0": np.array(p0, float), "v0": _unit(v0)}
        cases.append(Case(label, args, [int(h) + 1 for h in path.hits], hint, hard, reveal))
    return cases


def check_bounces(bounce_sequence):
    """Check `bounce_sequence(triangles, p0, v0)` -> the triangles hit, in order, counted from 1.

    Exercise 4's own answer is never shown: only whether it is right.

    >>> check_bounces(lambda triangles, p0, v0: [1, 2]).status
    'not yet'
    """
    def compare(got, case):
        try:
            seq = [int(x) for x in got]
        except (TypeError, ValueError):
            raise _Wrong(f"return a list of triangle numbers, got {_short(repr(got))}") from None
        if any(float(x) != int(x) for x in got):
            raise _Wrong("triangle numbers are whole numbers")
        want = case.expected
        if seq == want:
            return
        if not case.reveal:
            if len(seq) != len(want):
                raise _Wrong(f"you found {len(seq)} bounces; that is not the right number")
            raise _Wrong("the right number of bounces, but not the right triangles "
                         "(count triangles from 1)")
        raise _Wrong(f"got {seq}")

    return run_cases("bounce_sequence", bounce_sequence, bounce_cases(), compare)


# === Exercise 5: refraction and reflectance === #


def refraction_cases():
    """Unit v0, unit n facing the ray (v0 . n < 0) and eta = n1 / n2, with lesson's answers."""
    from .refraction import snell

    raw = [
        ("straight in", (0, 0, -1), (0, 0, 1), 1 / 1.5, False,
         "along the normal nothing bends: v1 = v0."),
        ("into glass", (0.6, 0, -0.8), (0, 0, 1), 1 / 1.5, False,
         "keep the tangential part v0 + cos_i n, scaled by eta; then add -cos_t n."),
        ("a tilted surface", (0.3, -0.2, -0.9), (0.1, 0.2, 1), 1 / 1.33, False,
         "cos_i = -v0 . n with the whole dot product."),
        ("out of glass", (0.5, 0, -1), (0, 0, 1), 1.5, False,
         "eta = n1 / n2 > 1 when leaving glass: the ray bends away from the normal."),
        ("no change of medium", (0.6, 0.48, -0.64), (0, 0, 1), 1.0, False,
         "eta = 1: the ray goes straight on."),
        ("total internal reflection", (0.8, 0, -0.6), (0, 0, 1), 1.5, True,
         "eta^2 sin_i^2 > 1 leaves no real cos_t: return None (total internal reflection)."),
        ("grazing, into glass", (1, 0, -1e-6), (0, 0, 1), 1 / 1.5, True,
         "near 90 degrees the ray enters at nearly the critical angle; it still enters."),
    ]
    cases = []
    for label, v0, n, eta, hard, hint in raw:
        args = {"v0": _unit(v0), "n": _unit(n), "eta": eta}
        v1, tir = snell(args["v0"], args["n"], eta)
        cases.append(Case(label, args, None if tir else v1, hint, hard))
    return cases


def check_refract(refract_dir):
    """Check `refract_dir(v0, n, eta)` -> the unit refracted v1, or None on total internal reflection.

    >>> from lesson.refraction import snell
    >>> check_refract(lambda v0, n, eta: None if snell(v0, n, eta)[1] else snell(v0, n, eta)[0]).status
    'correct'
    """
    def compare(got, case):
        if case.expected is None:
            if got is not None:
                raise _Wrong(f"there is no refracted ray here, but got {_show(got)}")
            return
        if got is None:
            raise _Wrong("the ray refracts here, but your function returned None")
        v1 = _vector(got, "v1")
        _close(v1, case.expected, "v1", 1e-9)

    return run_cases("refract_dir", refract_dir, refraction_cases(), compare)


def check_schlick(schlick_R):
    """Check `schlick_R(cos_i, n1, n2)` -> Schlick's reflectance, 1 on total internal reflection.

    >>> import lesson
    >>> check_schlick(lesson.schlick).status
    'correct'
    """
    from .reflectance import schlick

    raw = [("straight in", 1.0, 1.0, 1.5, False, "at cos_i = 1 Schlick gives R0 exactly."),
           ("oblique", 0.5, 1.0, 1.5, False, "R = R0 + (1 - R0)(1 - cos)^5."),
           ("grazing", 0.0, 1.0, 1.5, False, "at cos_i = 0 every surface reflects everything."),
           ("water", 0.3, 1.0, 1.33, False, "R0 = ((n1 - n2) / (n1 + n2))^2."),
           ("from glass into air", 0.9, 1.5, 1.0, True,
            "going into the less dense medium, use the cosine on that side, cos_t (from "
            "Snell's law), in (1 - cos)^5: with cos_i the steep rise comes at the wrong angle."),
           ("total internal reflection", 0.5, 1.5, 1.0, True,
            "past the critical angle all light is reflected: R = 1.")]
    cases = [Case(label, {"cos_i": c, "n1": n1, "n2": n2}, schlick(c, n1, n2), hint, hard)
             for label, c, n1, n2, hard, hint in raw]

    def compare(got, case):
        _close(_number(got, "R"), case.expected, "R", 1e-9)

    return run_cases("schlick_R", schlick_R, cases, compare)


# === Exercise 6: an aim that bounces off every sphere === #


def aim_scenes():
    """(label, scene, p0, hint, hard) for the aim search: exercise 6's spheres and two more."""
    from .scene import Scene
    from .surfaces import Sphere
    from .widgets import spheres_scene

    ex6, p0, _, _ = spheres_scene()
    pair = Scene([Sphere([-1.05, 0, 0], 1), Sphere([1.05, 0, 0], 1)])
    trio = Scene([Sphere([-1.1, 0, 0], 1), Sphere([1.1, 0, 0], 1), Sphere([0, 1.8, 0], 1)])
    return [("exercise 6's three spheres", ex6, p0,
             "search over directions v0 = (x, y, -1) and count the hits on each sphere "
             "(Scene.trace_many traces many aims at once).", False),
            ("two spheres 0.1 apart", pair, np.array([0.0, 0.3, 3.0]),
             "aim into the gap between the spheres.", False),
            ("three spheres seen from far above", trio, np.array([0.1, 0.2, 10.0]),
             "from far away a tiny change of aim moves the ray a lot at the spheres: the aims "
             "that work are narrow. Search a finer grid around the best aim of a coarse one.",
             True)]


def check_aim(find_aim, min_each=2):
    """Check `find_aim(scene, p0)` -> a direction v0 off which the ray hits every sphere
    at least `min_each` times (traced by lesson.Scene, up to 100 bounces).

    >>> from lesson.widgets import search_aim
    >>> check_aim(lambda scene, p0: (*search_aim(scene, p0)[:2], -1.0)).status
    'correct'
    """
    cases = []
    for label, scene, p0, hint, hard in aim_scenes():
        cases.append(Case(label, {"scene": scene, "p0": p0}, min_each, hint, hard, reveal=False))

    def compare(got, case):
        v0 = _vector(got, "v0")
        if not np.any(v0):
            raise _Wrong("v0 is the zero vector")
        scene = case.args["scene"]
        path = scene.trace(case.args["p0"], v0, max_bounces=100)
        counts = np.bincount(np.asarray(path.hits, dtype=int),
                             minlength=len(scene.objects)).tolist()
        if min(counts) < case.expected:
            raise _Wrong(f"from v0 = {_show(v0)} the ray hits the spheres {counts} times; "
                         f"each one needs at least {case.expected}")

    return run_cases("find_aim", find_aim, cases, compare)
