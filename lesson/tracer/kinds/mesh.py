"""The mesh kind: a two-sided mirror, or a glass solid, made of triangles sharing vertices.

`Mesh(vertices, faces)`: vertices (V, 3) finite reals, faces (F, 3) integer
indices into them. Faces of zero area (collinear or repeated vertices) are
skipped, not refused: meshes read from files often carry a few; their indices
are in `mesh.skipped`, and face numbers (`Hit.face`) always count the faces as
given. A mesh with no face of nonzero area is refused.

`mesh.normals` (one per kept face) follow the right-hand rule on q1 q2 q3.
`Mesh(..., glass=...)` (a number, a material's name or a `lesson.Material`)
is a glass solid: it must be closed (every edge shared by exactly two kept
faces, vertices the same where their coordinates are), consistently oriented
(the two faces of an edge run along it in opposite directions) and its normals
must point outward (a positive signed volume), else InputError says which;
both tracers then take a ray as entering where v . normal < 0. A mirror mesh
may be any surface. Glass solids must not overlap (`lesson.tracer.overlap`).

Each face is the triangle q1 q2 q3 = vertices[face] and is tested with the
kernels of `lesson.triangle` (watertight by default): a vertex shared by two
faces gives the same numbers in both, so a ray through a shared edge or vertex
of a closed mesh cannot slip through (tests/test_mesh.py aims rays at them).
A ray that meets an edge or a vertex meets every face there at the same t, to
rounding; where it meets some from the front and others from the back it only
grazes the solid, and of a closed, consistently oriented mesh (`seams()`) it
meets the face seen from the side it comes from (`lesson.tracer.engine.seams`;
tests/test_seams.py): else the reflection off a face met from behind would
send it into a closed mirror, and glass would take its exit for an entry.

How rays find the nearest face
------------------------------
With numba (`lesson.tracer.engine`): brute force over the faces below
`BVH_MIN_FACES` faces, else a BVH (binned SAH, `lesson.tracer.engine.bvh`),
both running the scalar kernels of `engine.triangle`. Without numba: brute
force in numpy over chunks of about `CHUNK` ray-face pairs (the memory does
not grow with the number of faces), or, from `BVH_MIN_FACES_PYTHON` faces,
the same BVH traversal run as Python, one ray at a time. The thresholds come
from benchmarks/mesh_crossover.py (see there).

The tracer's contract (see `lesson.tracer.kinds.base`)
------------------------------------------------------
A group's `stack` is one tuple of its meshes (`arrays[0]`, with an `astype`
that keeps them). `roots` gives each ray's nearest t at each mesh (N, M);
`hits(o, d, t, arrays, j, method, left)` the point, the normal of the face hit
and that face, numbered as given, for a tracer to record per event: the face
found again as the one whose t is exactly that t (the same kernel on the same
numbers), under `again`'s rule for the rays that have just left the mesh
(`left`, a `kinds.left.Left`); `surface` and `faces_hit` give parts of it.
`again(left, d, ...)`: a ray that has just left a mesh meets it again (a mesh
is not flat): its nearest t from the backed-up origin, skipping the faces
whose plane passes within `left.delta` of p1 (the face just left and, at a
seam, the neighbours the ray leaves to the same side, or that lie beyond the
face left from where the ray goes; the scene's "exclude" mode has the same
limit: surfaces closer than delta). The compiled tracer does the same per ray
(`lesson.tracer.engine.bvh.bvh_nearest(..., delta, normals)`). Skipping only
the face just left is not enough: a ray refracted in on a seam would meet the
neighbouring face at t ~ 1e-16 from the backed-up origin and be taken to leave.
"""

import numpy as np

from ... import _validate, triangle
from ..._exact import _cramer, _like, exact
from ..._vec import cross, differences, dot, max_abs, unit
from ...material import as_glass
from .base import Surface
from .triangle import _inside

# The crossover (benchmarks/mesh_crossover.py, this shared 2-core machine, rays aimed
# at random soups, Mrays/s). Compiled, the BVH ties brute force at 2 faces (7.3 vs
# 7.6) and wins from 4 (7.4 vs 4.8; 5.3 vs 1.3 at 16, 1.7 vs 0.032 at 1024); on rays
# that miss, its root box alone culls them. Without numba the tree's searches run as
# plain Python, about 80-200 us a ray whatever the mesh, where numpy's brute force
# costs about 0.6 us a face: brute force wins below about 150 faces (0.028 vs 0.010
# at 64, 0.011 vs 0.009 at 128), the tree from about 190 (0.0095 vs 0.010-0.013 at
# 192, 0.0075 vs 0.012 at 256, 0.0017 vs 0.0076 at 1024). Both the first search and
# the face at a hit's t (`_faces_at`; `_again` is a first search) cross there.
BVH_MIN_FACES = 2
BVH_MIN_FACES_PYTHON = 192
CHUNK = 16384  # ray-face pairs per numpy chunk
SPAWN_ULPS = 16  # as lesson.tracer.scene.SPAWN_ULPS (kinds sit below the scene)
# A hit point strays along its face by up to eps |o| / |cos| (t is a plane's distance
# over d . n): the deltas that find the faces through a hit at |cos| = |d . n| are
# divided by max(|cos|, GRAZE) (the seams' rule, and `again`'s for the next segment).
GRAZE = 2.0**-20


def graze(d, n):
    """max(|d . n|, GRAZE) of unit directions d and normals n (N, 3), in d's dtype."""
    return np.maximum(np.abs(dot(d, n)), GRAZE).astype(d.dtype)


class Mesh(Surface):
    """A two-sided mirror mesh, or a closed glass one: faces (F, 3) indices into
    vertices (V, 3); `reflectivity` the fraction of the power a mirror reflects.
    (`lesson.tracer.shapes` builds a prism and a faceted sphere.)

    >>> m = Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]])
    >>> m.intersect([0.75, 0.75, 1], [0, 0, -1])
    Hit(t=1.0000, point=(0.7500, 0.7500, 0.0000), normal=(0.0000, 0.0000, 1.0000), direction=(0.0000, 0.0000, 1.0000), barycentric=(0.5000, 0.2500), face=1)
    """

    kind = "mesh"
    mesh_fields = True
    engine_id = 3  # its branch in the compiled tracer (lesson.tracer.engine.tracer)
    METHODS, default, textbook = triangle.METHODS, "watertight", "solve"
    slow = ("solve",)
    report = False  # the report measures its faces as the triangle kind
    # A scene file gives "vertices" and "faces", or a "file" (lesson.tracer.scenefile).
    fields, optional = (), ("vertices", "faces", "file", "glass", "reflectivity")
    nullable = materials = ("glass",)
    stacked = ()

    def __init__(self, vertices, faces, method="watertight", glass=None, reflectivity=1.0):
        glass = as_glass(glass)
        self.reflectivity = self._reflectivity(reflectivity)
        v = _validate.real_array(vertices, "vertices", np.float64, "numbers of shape (V, 3)")
        if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
            raise _validate.InputError(f"vertices must have shape (V, 3), V >= 1, got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise _validate.InputError("vertices must be finite, got a NaN or an infinity")
        self.vertices = v
        self.faces = _faces(faces, len(v))
        q1, q2, q3 = (v[self.faces[:, k]] for k in range(3))
        (e1, e2), _, _ = differences([(q2, q1), (q3, q1)], degree=2)
        n = cross(e1, e2)
        ok = max_abs(n) > 0
        self.skipped = np.flatnonzero(~ok)
        if not ok.any():
            raise _validate.InputError("faces must include a triangle of nonzero area, got none")
        self.face_index = np.flatnonzero(ok)
        self.q1, self.q2, self.q3 = (np.ascontiguousarray(q[ok]) for q in (q1, q2, q3))
        n = n[ok]
        # Outward (for a glass mesh, checked below): the right-hand rule on q1 q2 q3.
        self.normals = unit(n)
        self.method = self._method(method)
        if glass is not None:
            _check_solid(self)
        self.glass = glass
        self._bvh = {}
        self._cast = {}

    def __len__(self):
        return len(self.face_index)

    def __repr__(self):
        glass = "" if self.glass is None else f", glass={self.glass!r}"
        if self.reflectivity != 1:
            glass += f", reflectivity={self.reflectivity}"
        return f"Mesh({len(self.vertices)} vertices, {len(self.faces)} faces{glass})"

    def volume(self):
        """The signed volume (1/6) sum q1 . (q2 x q3) of the kept faces: positive for a
        closed mesh whose faces point outward (a glass mesh's are checked to).

        >>> tetra = Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
        ...              [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], glass=1.5)
        >>> round(tetra.volume(), 12)
        0.166666666667
        """
        volume, _, e = _signed_volume(self)
        with np.errstate(over="ignore"):  # (beyond float64: inf, as it is)
            return float(np.ldexp(volume, 3 * e))

    def edges(self):
        """The edges of the kept faces: (E, 2) vertex indices, each edge once (i < j)."""
        return edges(self.faces[self.face_index])[0]

    def winding(self, points):
        """The generalised winding number of the faces about each of `points` (k, 3):
        1 inside a closed outward mesh, 0 outside, undefined on the surface itself (a
        face through the point counts +-1/2 there; Jacobson et al.,
        "Robust inside-outside segmentation using generalized winding numbers", 2013),
        from each face's solid angle by Van Oosterom and Strackee's formula (1983):
        tan(omega / 2) = a . (b x c) / (|a||b||c| + (a . b)|c| + (b . c)|a| + (c . a)|b|),
        a, b, c the face's vertices less the point."""
        p = _validate.vectors(points, "points", np.float64).reshape(-1, 3)
        w = np.zeros(len(p))
        rows = max(1, CHUNK // len(self))
        for s in range(0, len(p), rows):
            a, b, c = (q[None] - p[s : s + rows, None] for q in (self.q1, self.q2, self.q3))
            # Each point's differences to each face scaled by a power of two (exactly) to
            # the order of 1: the formula is a ratio of cubes, which overflow beyond 1e102
            # and underflow below 1e-102 of the float range.
            e = np.frexp(np.maximum(np.maximum(max_abs(a), max_abs(b)), max_abs(c)))[1]
            a, b, c = (np.ldexp(x, -e[..., None]) for x in (a, b, c))
            la, lb, lc = (np.sqrt(dot(x, x)) for x in (a, b, c))
            den = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb
            w[s : s + rows] = np.sum(np.arctan2(dot(a, cross(b, c)), den), axis=1) / (2 * np.pi)
        return w

    def seams(self):
        """(sigma, neighbours (F, 3)) of the kept faces, for the rule of rays that meet
        an edge or a vertex on the silhouette (`lesson.tracer.engine.seams`): sigma +1
        for a closed, consistently oriented mesh with outward faces, -1 inward, 0 for
        any other (no inside: the faces found are kept); neighbours[k, e] the kept face
        across side e (q1q2, q2q3, q3q1) of kept face k. Made once.

        >>> tetra = Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
        ...              [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
        >>> sigma, across = tetra.seams()
        >>> sigma, across[0].tolist()  # face 0's sides 0-2, 2-1, 1-0
        (1, [2, 3, 1])
        >>> Mesh(tetra.vertices, tetra.faces[:3]).seams()[0]  # open: no inside
        0
        """
        if "seams" not in self._cast:
            volume, bound, _ = _signed_volume(self)
            self._cast["seams"] = seam_arrays(self.faces[self.face_index], self.vertices,
                                              volume if abs(volume) > bound else 0.0)  # fmt: skip
        return self._cast["seams"]

    def _silhouettes(self, o, d, t, k, method, left=None):
        """`seams.silhouette` of the rays o + t d (t finite) that met kept faces k: the
        faces they meet from the side they come from, where they graze an edge or a
        vertex (but not where a ray that has just left the mesh, `left.face` >= 0, met
        a face through the point it left: `again`'s rule decided there). Only the rays
        within reach of a neighbouring face's plane are looked at (one at a time: they
        are few)."""
        sigma, across = self.seams()
        if sigma == 0 or len(k) == 0:
            return k
        from ..engine import seams
        from ..engine import triangle as kernel

        dtype = o.dtype
        hit = np.flatnonzero(np.isfinite(t) & (k >= 0))  # (the misses' k is -1)
        o64, d64, t64 = (np.asarray(x, dtype=np.float64) for x in (o, d, t))
        p = o64[hit] + t64[hit, None] * d64[hit]
        extent = float(dtype.type(self.extent()))
        scale = np.maximum(np.maximum(max_abs(p), max_abs(o64[hit])), extent)
        # Twice the rule's delta: the rule itself decides, on the tree's vertices.
        cos = np.sum(d64[hit] * self.normals[k[hit]], axis=1)
        delta = 2 * seams.SEAM_ULPS * np.finfo(dtype).eps * scale / np.maximum(np.abs(cos), GRAZE)
        g = across[k[hit]]
        gap = np.abs(np.sum((p[:, None] - self.q1[g]) * self.normals[g], axis=2))
        near = hit[(gap <= delta[:, None]).any(axis=1)]
        if len(near) == 0:
            return k
        flat, mid, f32 = self._flat(dtype), kernel.METHOD_IDS[method], dtype == np.float32
        # For a ray that has just left the mesh, p1 and the delta of `again`'s rule there.
        p1, rule = np.zeros((len(k), 3)), np.full(len(k), -1.0)
        if left is not None and left.delta is not None:
            back = left.face >= 0
            p1[back], rule[back] = left.p1[back], left.delta[back]
        k = k.copy()
        for i in near:
            k[i] = seams.silhouette(*flat, 0, len(self), sigma, mid, int(k[i]), float(t64[i]),
                                    *(float(x) for x in o64[i]), *(float(x) for x in d64[i]),
                                    extent, f32, *(float(x) for x in p1[i]),
                                    float(rule[i]))  # fmt: skip
        return k

    def outward_normals(self, points, faces):
        # normals are those of the faces kept (face_index, ascending), faces as given.
        return self.normals[np.searchsorted(self.face_index, faces)].astype(np.float64)

    def contains(self, points):
        """Whether each of `points` (k, 3) lies inside (winding number above 1/2)."""
        return self.winding(points) > 0.5

    def bounds(self):
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def extent(self):
        return float(np.max(np.abs(self.vertices)))

    def intersect(self, p0, v0):
        """The nearest hit of the ray from p0 along v0: a `Hit` with `face`, or None."""
        from ...hit import make_hit

        p0, v0 = _validate.one_ray(p0, v0)
        t, k = self._nearest(p0[None], v0[None], self.method)
        if not np.isfinite(t[0]):
            return None
        k = int(k[0])
        _, t2, t3, e = triangle.scaled_hits(p0, v0, self.q1[k], self.q2[k], self.q3[k], self.method)
        t1 = _validate.representable(t[0], 0)
        return make_hit(
            p0,
            v0,
            t1,
            self.normals[k].astype(p0.dtype),
            barycentric=(float(t2), float(t3)),
            face=int(self.face_index[k]),
        )

    # === Nearest faces: (t, k) with k an index into the kept faces === #

    def bvh(self, dtype=np.float64):
        """The mesh's BVH (`lesson.tracer.engine.bvh.BVH`) over its vertices rounded to
        `dtype` (float32 rays meet the float32 mesh, as in numpy), built on first use."""
        dtype = np.dtype(dtype)
        if dtype not in self._bvh:
            from ..engine import bvh

            self._bvh[dtype] = bvh.build(*self._q64(dtype))
        return self._bvh[dtype]

    def nearest(self, o, d, method=None, skip=None):
        """(t, face) of rays o, d (N, 3) at this mesh: t +inf and face -1 for a miss;
        `skip` (N,) a face (as given) each ray ignores, or -1."""
        method = self._method(method or self.method)
        if skip is not None:
            local = np.full(len(self.faces) + 1, -1)
            local[self.face_index] = np.arange(len(self.face_index))
            skip = local[np.asarray(skip)]
        t, k = self._nearest(np.asarray(o), np.asarray(d), method, skip)
        return t, np.where(k >= 0, self.face_index[np.maximum(k, 0)], -1)

    def _big(self):
        """Whether the mesh is searched with its BVH (the crossover: see BVH_MIN_FACES)."""
        from ..engine import triangle as kernel

        return len(self) >= (BVH_MIN_FACES if kernel.COMPILED else BVH_MIN_FACES_PYTHON)

    def _flat(self, dtype):
        """`bvh(dtype)` flattened for the searches (`engine.bvh.flatten`), with the faces'
        unit normals for `_again`'s planes; made once."""
        key = ("flat", np.dtype(dtype))
        if key not in self._cast:
            from ..engine import bvh

            tree = self.bvh(dtype)
            positions = np.empty(len(self), dtype=np.int64)
            positions[tree.tri_face] = np.arange(len(self))
            normals = self.normals.astype(dtype).astype(np.float64)  # (as the tracer's)
            self._cast[key] = bvh.flatten(tree, normals, None, (positions, self.seams()[1]))
        return self._cast[key]

    def _nearest(self, o, d, method, skip=None, t_max=None, t_min=0.0):
        n, dtype = len(o), o.dtype
        skip = np.full(n, -1, dtype=np.int64) if skip is None else skip.astype(np.int64)
        t_max = np.full(n, np.inf) if t_max is None else t_max.astype(np.float64)
        from ..engine import triangle as kernel

        big = self._big()
        if kernel.COMPILED or big:
            from ..engine import bvh

            mid, f32 = kernel.METHOD_IDS[method], dtype == np.float32
            o64, d64 = (np.ascontiguousarray(x, dtype=np.float64) for x in (o, d))
            if big:
                tree = self._flat(dtype)
                t, k = bvh.nearest_many(*tree, mid, o64, d64, t_max, skip, f32, t_min)
            else:
                t, k = bvh.brute_many(*self._q64(dtype), mid, o64, d64, t_max, skip, f32, t_min)
            return t.astype(dtype), k
        return self._brute_numpy(o, d, method, skip, t_max, t_min=t_min)

    def _q(self, dtype):
        """The faces' vertices in `dtype` (float32 rays meet the mesh rounded to float32)."""
        dtype = np.dtype(dtype)
        if dtype not in self._cast:
            self._cast[dtype] = tuple(q.astype(dtype) for q in (self.q1, self.q2, self.q3))
        return self._cast[dtype]

    def _q64(self, dtype):
        """`_q(dtype)` held in float64 arrays, for the compiled kernels."""
        key = ("64", np.dtype(dtype))
        if key not in self._cast:
            self._cast[key] = tuple(
                np.ascontiguousarray(q, dtype=np.float64) for q in self._q(dtype)
            )
        return self._cast[key]

    def _brute_numpy(self, o, d, method, skip, t_max, near_t=None, delta=None, p1=None,
                     inward=None, t_min=0.0, n1=None):  # fmt: skip
        """Chunks of rays x faces through `lesson.triangle.triangle_hits`: the nearest t
        (ties: the lowest face). With `near_t`: the face whose t is nearest to it
        (exactly it when it came from the same kernel). With `delta`, `p1`, `inward`
        and `n1` (None: not known): the faces of `again`'s rule are skipped."""
        n, m = len(o), len(self)
        q1, q2, q3 = self._q(o.dtype)
        t = np.full(n, np.inf, dtype=o.dtype)
        k = np.full(n, -1, dtype=np.int64)
        rows = max(1, CHUNK // m)
        cols = min(m, CHUNK)
        for a in range(0, n, rows):
            r = slice(a, a + rows)
            for b in range(0, m, cols):
                c = slice(b, b + cols)
                tc = triangle.triangle_hits(o[r, None], d[r, None], q1[c], q2[c], q3[c], method)[0]
                faces = np.arange(b, min(m, b + cols))
                drop = (faces == skip[r, None]) | (tc >= t_max[r, None]) | (tc <= t_min)
                tc = np.where(drop, np.inf, tc)
                if delta is not None:
                    dist = _plane_distance(p1[r], self.q1[c], self.normals[c])
                    out = d[r].astype(np.float64) @ self.normals[c].T > 0
                    passed = out == ~inward[r, None]  # left to the same side
                    if n1 is not None:  # or lying beyond the face left (its centroid, along n1)
                        n1_r = n1[r].astype(np.float64)
                        corners = self.q1[c] + self.q2[c] + self.q3[c]
                        at_p1 = 3 * np.sum(p1[r].astype(np.float64) * n1_r, axis=1)
                        ahead = n1_r @ corners.T - at_p1[:, None]
                        passed |= ahead * np.where(inward[r, None], -1.0, 1.0) < 0
                    tc = np.where((dist <= delta[r, None]) & passed, np.inf, tc)
                score = tc if near_t is None else _gap(tc, near_t[r, None])
                j = np.argmin(score, axis=1)
                sj = score[np.arange(len(tc)), j]
                best = t if near_t is None else _gap(t, near_t)
                better = sj < best[r]
                t[r] = np.where(better, tc[np.arange(len(tc)), j], t[r])
                k[r] = np.where(better, faces[j], k[r])
        return t, k

    def _faces_at(self, o, d, t, method, left=None):
        """The face whose t is (exactly, from the same kernel) t for each ray (t finite):
        found with the BVH where the mesh has one (`bvh.faces_at_many`; a ray for which
        no face gives t exactly, which the same kernel never leaves, by brute force).
        The rays that have just left the mesh (`left.face` >= 0) skip the faces that
        `again` skips, as the compiled tracer's search does: at a vertex the face left
        may have the same t as the one met."""
        if left is not None and np.any(left.face >= 0):
            back = left.face >= 0
            k = np.empty(len(o), dtype=np.int64)
            k[~back] = self._faces_at(o[~back], d[~back], t[~back], method)
            k[back] = self._faces_again(o[back], d[back], t[back], method, left.rows(back))
            return k
        n = len(o)
        if self._big():
            from ..engine import bvh
            from ..engine import triangle as kernel

            # (the searches take the rays as float64 arrays themselves)
            k = bvh.faces_at_many(*self._flat(o.dtype), kernel.METHOD_IDS[method], o, d, t,
                                  o.dtype == np.float32)  # fmt: skip
            rest = np.flatnonzero(k < 0)
        else:
            k, rest = np.full(n, -1, dtype=np.int64), np.arange(n)
        if len(rest):
            m = len(rest)
            k[rest] = self._brute_numpy(o[rest], d[rest], method, np.full(m, -1),
                                        np.full(m, np.inf), near_t=t[rest])[1]  # fmt: skip
        return k

    def _faces_again(self, o, d, t, method, left):
        """`_faces_at` for rays that have just left the mesh (`left`), under `again`'s
        rule, with the same search as `_again` (the tree in float64, else brute force)."""
        n, p1, inward, n1, delta = len(o), left.p1, left.inward, left.n1, left.delta
        k, rest = np.full(n, -1, dtype=np.int64), np.arange(n)
        if p1.dtype == np.float64 and self._big():
            from ..engine import bvh
            from ..engine import triangle as kernel

            k = bvh.faces_at_many(*self._flat(np.float64), kernel.METHOD_IDS[method], o, d, t,
                                  False, delta, p1, inward, n1)  # fmt: skip
            rest = np.flatnonzero(k < 0)
        if len(rest):
            m = len(rest)
            k[rest] = self._brute_numpy(o[rest], d[rest], method, np.full(m, -1),
                                        np.full(m, np.inf), near_t=t[rest],
                                        delta=delta[rest].astype(np.float64), p1=p1[rest],
                                        inward=inward[rest],
                                        n1=None if n1 is None else n1[rest])[1]  # fmt: skip
        return k

    # === The tracer === #

    @classmethod
    def stack(cls, objects):
        return (_Meshes(objects),)

    @staticmethod
    def roots(o, d, arrays, method):
        return (Mesh.first_root(o, d, arrays, method, 0.0),)

    @classmethod
    def first_root(cls, o, d, arrays, method, t_min):
        """Each mesh's nearest face beyond t_min (its roots are one per face: the
        nearest face alone may lie within t_min, as the face just left does)."""
        meshes = arrays[0]
        o, d = o[:, 0], d[:, 0]
        t = np.empty((len(o), len(meshes)), dtype=o.dtype)
        for j, mesh in enumerate(meshes):
            t[:, j] = mesh._nearest(o, d, method, t_min=t_min)[0]
        return t

    @staticmethod
    def hits(o, d, t, arrays, j, method, left=None):
        """(point, normal, face) of each ray o + t d at mesh j of the group: the hit
        point, the unit outward normal of the face hit and that face, numbered as
        given, what a tracer records per event: the lowest face whose t is that t, or
        for a ray that has just left the mesh (`left`, a `kinds.left.Left` whose face
        is -1 for the others) the lowest that `again`'s rule lets it meet."""
        meshes = arrays[0]
        point = o + t[:, None] * d
        normal = np.empty_like(o)
        face = np.full(len(o), -1)
        for jj, rows, k in _faces_hit(o, d, t, meshes, j, method, left):
            normal[rows] = meshes[jj].normals[k]
            face[rows] = meshes[jj].face_index[k]
        return point, normal, face

    @classmethod
    def surface(cls, o, d, t, arrays, j, method):
        return cls.hits(o, d, t, arrays, j, method)[:2]

    @classmethod
    def faces_hit(cls, o, d, t, arrays, j, method):
        """The face (numbered as given) that each ray o + t d hit on mesh j of the group."""
        return cls.hits(o, d, t, arrays, j, method)[2]

    again_from_p1 = False

    @staticmethod
    def again(left, d, arrays, cols, method, o=None):
        """Rays that just left meshes `cols` at p1 (`left`, a `kinds.left.Left`), now
        from their backed-up origin o along d: the nearest t from o, skipping each
        face whose plane passes within `left.delta` of p1 and that d leaves to the
        same side as the face left (d . n < 0 there when left inward): the face left,
        and on a seam the neighbours whose crossing would be the same event again. A
        neighbour the ray leaves to the other side (a mirror's corner seen from
        inside) is met, unless it lies on the other side of the face left (n1 its
        outward normal) than the ray goes: at a convex edge seen from outside, the
        rays beside this one reflect off the face left alone (`kinds.left.Left.after`
        says how far from p1 a plane through it may pass)."""
        meshes = arrays[0]
        t = np.full(len(left.p1), np.inf, dtype=left.p1.dtype)
        for jj in np.unique(cols):
            rows = np.flatnonzero(cols == jj)
            t[rows] = meshes[jj]._again(o[rows], left.rows(rows), d[rows], method)
        return t

    def _again(self, o, left, d, method):
        p1, inward, n1, delta = left.p1, left.inward, left.n1, left.delta
        n = len(p1)
        if p1.dtype == np.float64 and self._big():
            # The tree's search with the same rule, as the compiled tracer's. (Float32
            # rays keep brute force: its planes are the float64 faces', the tree's
            # vertices are rounded to float32.)
            from ..engine import bvh
            from ..engine import triangle as kernel

            return bvh.again_many(*self._flat(np.float64), kernel.METHOD_IDS[method], o, d, p1,
                                  delta, inward, n1=n1)  # fmt: skip
        return self._brute_numpy(o, d, method, np.full(n, -1), np.full(n, np.inf),
                                 delta=delta.astype(np.float64), p1=p1, inward=inward,
                                 n1=n1)[0]  # fmt: skip

    # === The reference tracer: exact arithmetic, face by face === #

    def exact_step(self, p, v, again, inward):
        """(t, normal) of the exact ray p + t v at the nearest face, or (None, None).

        The face just left is met at t = 0 exactly, which is no hit (t > 0), so
        `again` needs nothing of its own."""
        best = None
        for q in zip(self.q1, self.q2, self.q3):
            solved = _cramer(p, v, *(_like(p, exact(x)) for x in q))
            if solved is None or not _inside(*solved[:3]):
                continue
            if best is None or solved[0] < best[0]:
                best = solved
        if best is None:
            return None, None
        return best[0], best[3]

    @classmethod
    def exact_case(cls, p0, v0, vertices, faces):
        """The exact nearest hit of the ray p0 + t v0 at the mesh (a dict as
        `Triangle.exact_case`'s, with `face`)."""
        mesh = cls(vertices, faces)
        p, v = exact(p0), exact(v0)
        best = None
        for k, q in enumerate(zip(mesh.q1, mesh.q2, mesh.q3)):
            solved = _cramer(p, v, *(exact(x) for x in q))
            if solved is not None and _inside(*solved[:3]):
                if best is None or solved[0] < best[0][0]:
                    best = (solved, k)
        if best is None:
            return {"hit": False, "t": None}
        from ..._exact import _hit

        (t1, t2, t3, normal), k = best
        out = _hit(p, v, t1, normal)
        out["barycentric"], out["face"] = (t2, t3), int(mesh.face_index[k])
        return out

    # === Figures === #

    def draw(self, ax, color="tab:purple", label=None):
        """The faces as one Poly3DCollection; returns the vertices (V, 3)."""
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        tris = np.stack([self.q1, self.q2, self.q3], axis=1)
        ax.add_collection3d(
            Poly3DCollection(tris, facecolor=color, alpha=0.35, edgecolor=color, linewidth=0.3)
        )
        if label is not None:
            c = self.vertices.mean(axis=0)
            ax.text(c[0], c[1], c[2], label, color=color)
        return self.vertices


def _faces_hit(o, d, t, meshes, j, method, left=None):
    for jj in np.unique(j):
        rows = np.flatnonzero(j == jj)
        mesh, o_j, d_j, t_j = meshes[jj], o[rows], d[rows], t[rows]
        left_j = None if left is None else left.rows(rows)
        k = mesh._faces_at(o_j, d_j, t_j, method, left_j)
        yield jj, rows, mesh._silhouettes(o_j, d_j, t_j, k, method, left_j)


class _Meshes(tuple):
    """A group's meshes, standing in for its stacked arrays (`astype` keeps them)."""

    def astype(self, dtype):
        return self


def _gap(t, target):
    """|t - target| where t is a hit, +inf where it is none (no inf - inf)."""
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(t), np.abs(t - target), np.inf)


def _plane_distance(p, q1, normals):
    """|(p - q1) . n| of points p (N, 3) from the planes of faces (q1, n) (M, 3): (N, M)."""
    p = p.astype(np.float64)
    return np.abs(p @ normals.T - np.sum(q1 * normals, axis=1))


def edges(faces):
    """(edges, index) of the triangles `faces` (F, 3): each edge once as a sorted vertex
    pair (E, 2), and index (3, F) the edge of each face's sides q1q2, q2q3, q3q1."""
    unique, index = np.unique(np.sort(_sides(faces), axis=1), axis=0, return_inverse=True)
    return unique, index.reshape(3, -1)


def _sides(faces):
    """The directed sides q1q2, q2q3, q3q1 of the triangles `faces` (F, 3): (3F, 2)."""
    return np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])


def _welded(kept, vertices):
    """The faces `kept` (F, 3) with each vertex index replaced by that of its
    coordinates among the distinct ones: vertices with equal coordinates count as one
    (the tracer's kernels are watertight between faces that share the same numbers,
    whatever their indices)."""
    _, weld = np.unique(vertices, axis=0, return_inverse=True)
    return weld.reshape(-1)[kept]


def seam_arrays(kept, vertices, signed_volume):
    """(sigma, neighbours (F, 3) int64) of a mesh's kept faces `kept` (F, 3), vertex
    indices into `vertices`: sigma +1 (-1) where every edge belongs to exactly two
    faces that run along it in opposite directions and the signed volume is positive
    (negative), else 0 (no inside: `engine.seams.silhouette` keeps the faces found);
    neighbours[f, e] the face across side e (q1q2, q2q3, q3q1) of face f, -1 where sigma
    is 0. Vertices with equal coordinates count as one (`_welded`), as for a glass
    mesh's check."""
    n = len(kept)
    none = np.full((n, 3), -1, dtype=np.int64)
    sides = _sides(_welded(kept, vertices))  # side e of face f at row e n + f
    counts = np.unique(sides, axis=0, return_counts=True)[1]
    if len(sides) == 0 or counts.max() > 1 or signed_volume == 0:
        return 0, none
    # Each directed side's reverse: a closed, consistent surface has it exactly once,
    # on the neighbour.
    _, reverse = np.unique(np.concatenate([sides, sides[:, ::-1]]), axis=0, return_inverse=True)
    reverse = reverse.reshape(-1)
    fwd, back = reverse[: len(sides)], reverse[len(sides) :]
    where = np.full(reverse.max() + 1, -1, dtype=np.int64)
    where[fwd] = np.arange(len(sides))
    across = where[back]
    if np.any(across < 0):
        return 0, none
    return (1 if signed_volume > 0 else -1), (across % n).reshape(3, n).T.copy()


def _check_solid(mesh):
    """InputError unless the kept faces of `mesh` bound a solid, outward.

    Vertices count as one where their coordinates are equal (`_welded`). The faces
    of zero area are not traced, so they cannot close a hole: a sliver filling a
    T-junction leaves the edges around it open, and the rays could pass between
    the faces there. Closed: every edge belongs to exactly two kept faces;
    consistently oriented: they run along it in opposite directions; outward: the
    signed volume (1/6) sum q1 . (q2 x q3) is positive. A surface with several
    parts is checked as a whole: a cavity (an inner surface whose normals point
    into the hole, away from the glass) is a solid with a hole.
    """
    kept = mesh.faces[mesh.face_index]
    half, given = _sides(_welded(kept, mesh.vertices)), _sides(kept)  # directed: welded, given
    face = np.tile(mesh.face_index, 3)
    _, first, count = np.unique(
        np.sort(half, axis=1), axis=0, return_index=True, return_counts=True
    )
    for bad, what in (
        (count == 1, "belong to one face only"),
        (count > 2, "belong to more than two faces"),
    ):
        if bad.any():
            a, b = given[first[np.flatnonzero(bad)[0]]]
            skipped = (
                f" (the {len(mesh.skipped)} faces of zero area, e.g. face {mesh.skipped[0]}, "
                "are skipped and do not count)"
                if len(mesh.skipped)
                else ""
            )
            raise _validate.InputError(
                f"glass meshes must be closed, every edge shared by exactly two faces: "
                f"{int(bad.sum())} edges {what}, e.g. vertices {a}-{b}{skipped}"
            )
    _, first, inverse, count = np.unique(
        half, axis=0, return_index=True, return_inverse=True, return_counts=True
    )
    inverse = inverse.reshape(-1)
    if np.any(count > 1):
        e = np.flatnonzero(count > 1)[0]
        f1, f2 = sorted(face[inverse == e][:2])
        a, b = given[first[e]]
        raise _validate.InputError(
            f"glass meshes must be consistently oriented: {int(np.sum(count > 1))} edges are "
            f"run in the same direction by both their faces, e.g. vertices {a}-{b} by faces "
            f"{f1} and {f2}; reverse the vertex order of the faces on one side"
        )
    volume, error, _ = _signed_volume(mesh)
    if abs(volume) <= error:
        raise _validate.InputError(
            f"glass meshes must enclose a volume: the signed volume {mesh.volume():.4g} is "
            "zero to rounding (a surface folded onto itself)"
        )
    if volume < 0:
        raise _validate.InputError(
            f"glass meshes' faces must point outward (right-hand rule on q1 q2 q3): they point "
            f"inward (signed volume {mesh.volume():.4g}); reverse each face's vertex order"
        )


def _signed_volume(mesh):
    """(V, bound, e): the signed volume 2**(3 e) V of the kept faces, (1/6) sum a . (b x c)
    taken about the vertices' mean (fewer digits lost to cancellation), and a bound on
    its rounding in the same units. The vertices are scaled by powers of two (exactly),
    first for their mean, then for the differences, to the order of 1: the products of
    three lengths would overflow beyond 1e102 and underflow below 1e-102."""
    big = np.frexp(max_abs(mesh.vertices).max())[1]
    r0 = np.ldexp(mesh.vertices, -big).mean(axis=0)
    a, b, c = (np.ldexp(q, -big) - r0 for q in (mesh.q1, mesh.q2, mesh.q3))
    e = int(np.frexp(max(max_abs(a).max(), max_abs(b).max(), max_abs(c).max()))[1])
    a, b, c = (np.ldexp(x, -e) for x in (a, b, c))
    e += int(big)
    terms = dot(a, cross(b, c))
    size = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1) * np.linalg.norm(c, axis=1)
    eps = np.finfo(np.float64).eps
    return float(np.sum(terms) / 6), float(16 * eps * np.sum(size) / 6), e


def _whole(flat):
    """A hint for faces given as floats that are all whole numbers (np.loadtxt's)."""
    if any(isinstance(x, (bool, np.bool_)) for x in flat):
        return ""
    try:
        values = np.array(flat, dtype=np.float64)
    except (TypeError, ValueError):
        return ""
    if values.size and np.all(np.isfinite(values) & (values == np.round(values))):
        return "; they are whole numbers: pass faces.astype(int)"
    return ""


def _faces(faces, nv):
    try:
        flat = np.asarray(faces, dtype=object).ravel()
        raw = np.asarray(faces)
    except (TypeError, ValueError):
        raise _validate.InputError(
            f"faces must be integers of shape (F, 3), got {faces!r}"
        ) from None
    if any(isinstance(x, (bool, np.bool_, float, np.floating)) for x in flat):
        raise _validate.InputError(
            f"faces must be integers of shape (F, 3), got {faces!r}" + _whole(flat)
        )
    if raw.dtype.kind not in "iu" and not (raw.dtype == object or raw.size == 0):
        raise _validate.InputError(f"faces must be integers of shape (F, 3), got dtype {raw.dtype}")
    if raw.dtype == object and not all(
        isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_)) for x in raw.flat
    ):
        raise _validate.InputError("faces must be integers of shape (F, 3)")
    if raw.ndim != 2 or raw.shape[1] != 3 or len(raw) == 0:
        raise _validate.InputError(f"faces must have shape (F, 3), F >= 1, got {raw.shape}")
    bad = (raw < 0) | (raw >= nv)
    if np.any(bad):
        f = int(np.argwhere(bad)[0][0])
        raise _validate.InputError(
            f"faces must index the {nv} vertices (0 to {nv - 1}), got face {f} = {raw[f].tolist()}"
        )
    return raw.astype(np.int64)
