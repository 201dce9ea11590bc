"""`Surface`: what every kind of surface gives the rest of the package (pbrt's Shape).

A kind is a class (`Plane`, `Sphere`, `Triangle`): its objects are the
surfaces of a scene, and its class attributes and class methods are the kind's
interface, used by the scene (`lesson.tracer.scene`), the scene-file reader,
the numerics report and reference tracer, and the plotting:

kind, METHODS, default, textbook
    its name (the key in `lesson.tracer.kinds.KINDS` and a scene file's
    "type"), its intersection methods, the default one and the textbook one
    (the report compares the two).
fields, optional, vectors, nullable
    a scene file's fields: required, optional, which are 3-vectors, which may
    be null; `cls(**fields)` makes the object.
outward_normals
    the unit outward normal at points of a hit (for a Path's per-event light).
stacked, roots, surface, again
    the tracer's kernel: `stacked` names the attributes stacked into arrays
    for a scene group (`stack(objects)`), `roots(o, d, arrays, method)` every
    root t (ascending, +inf for none) of rays (N, 1, 3) at the group's M
    objects, `first_root(..., t_min)` the first of them beyond t_min (a mesh
    answers it itself: its roots are one per face), `surface(o, d, t, arrays,
    j, method)` the hit point and unit outward normal, `again(left, ...)` the
    far t at which a ray that has just left the surface meets it again (+inf:
    never, as for a flat surface; `left` a `kinds.left.Left`).
case_t, case_surface, case_kernel, exact_case, exact_step, exact_normal
    the numerics: the kernel on one stiff case of `lesson.numerics.catalogue`
    (its inputs named as in the case), the time of it, and the exact twin in
    rationals / mpmath (`lesson._exact`) for the reference answers and the
    exact tracer.
draw, contains, extent
    how a figure draws it (matplotlib, imported when called), whether points
    are inside it (for glass), and its size for the scene's scale.
"""

import numpy as np

from ... import _validate


class Surface:
    kind = None
    # Its scene-file fields are arrays or a mesh file (read by scenefile's mesh reader),
    # not numbers and 3-vectors.
    mesh_fields = False
    infinite = False  # a plane: no bounding box; the renderer's floor
    case_args = ()  # the catalogue case's inputs that make the surface, in order
    engine_id = None  # the compiled tracer's branch for the kind; None: numpy only
    METHODS = ()
    default = textbook = None
    fields, optional, vectors, nullable = (), (), (), ()
    stacked = ()
    slow = ()  # methods the report times on a tenth of the rays
    report = True  # measured by the numerics report (a mesh is, through its triangles)
    glass = None  # None: a mirror; a float or a `lesson.Material`: glass of that index
    # The fraction of the power a mirror reflects (ray trees, `Path.power`); the rest
    # is absorbed. Glass ignores it: Fresnel's equations say how much it reflects.
    reflectivity = 1.0
    materials = ()  # scene-file fields that may name a material ("glass": "water")
    # The report's case: its decision, the values it measures, the answer's
    # direction is computed by the report (so it needs no check of being unit).
    decision, values, unit_direction = "hit", ("t", "direction"), False
    compared = ("t", "point", "direction")

    def _reflectivity(self, reflectivity):
        return _validate.fraction(reflectivity, "reflectivity")

    def _method(self, method):
        if method not in self.METHODS:
            raise _validate.InputError(f"method must be one of {self.METHODS}, got {method!r}")
        return method

    # === The tracer === #

    @classmethod
    def stack(cls, objects):
        """The parameters of `objects` (all of this kind), stacked into arrays."""
        return tuple(np.array([getattr(obj, name) for obj in objects]) for name in cls.stacked)

    @classmethod
    def first_root(cls, o, d, arrays, method, t_min):
        """The first root t > t_min of rays (N, 1, 3) at each of the group's objects,
        (N, M), +inf for none. A kernel's roots are > 0 or +inf already, so a
        single root needs no mask at t_min = 0."""
        roots = cls.roots(o, d, arrays, method)
        if len(roots) == 1 and not t_min:
            return roots[0]
        t = np.inf
        for root in reversed(roots):
            t = np.where(root > t_min, root, t)
        return t

    # `again`'s t is measured from p1 (True: the tracer then takes the hit point
    # from p1), or from the backed-up origin o (False).
    again_from_p1 = True

    @staticmethod
    def again(left, d, arrays, cols, method, o=None):
        """Where rays that just left objects `cols` of the group (`left`, a
        `kinds.left.Left`: at p1, inwards or not, ...), now from their backed-up
        origin o along d, meet them again: a flat surface (or a convex one left
        outwards) never."""
        return np.inf

    # === The numerics report === #

    @classmethod
    def answer_of(cls, x, method):
        """The kernel's answer to a case's inputs `x`: hit, t, point and the mirror direction."""
        t = cls.case_t(x, method)
        if not np.isfinite(t):
            return {"hit": False}
        point, normal = cls.case_surface(x, t, method)
        v = x["v0"] / np.sqrt(x["v0"] @ x["v0"])
        n_u = normal / np.sqrt(normal @ normal)
        direction = v - 2 * (v @ n_u) * n_u
        return {"hit": True, "t": t, "point": point, "direction": direction}

    def exact_normal(self, point, normal):
        """The exact normal at the exact hit `point` (`exact_step` already gave it)."""
        return normal

    def outward_normals(self, points, faces):
        """The unit outward normals (k, 3) float64 at `points` (k, 3) on the surface
        (`faces`: the mesh faces hit, numbered as given; -1 elsewhere), for the
        per-event light of a `Path`. A flat kind: its `normal` everywhere."""
        return np.broadcast_to(np.asarray(self.normal, dtype=np.float64), np.shape(points)).copy()

    # === Figures === #

    def bounds(self):
        """(lo, hi), the corners of the axis-aligned box around the surface; None if
        it is infinite. Any kind: at least the cube of its extent about the origin."""
        e = float(self.extent())
        return np.full(3, -e), np.full(3, e)

    def contains(self, points):
        """Whether each of `points` (k, 3) lies inside: nothing lies inside a flat surface."""
        return np.zeros(len(points), dtype=bool)
