"""A bounding-volume hierarchy over a mesh's triangles: binned SAH build, ordered traversal.

    bvh_nearest(mesh_f, mesh_i, n_nodes, n_faces, method_id, ox, oy, oz, dx, dy, dz,
                t_max, skip_face, f32=False, root=0, ..., t_min=0.0, stack=None) -> (t, face)

The nearest hit t_min < t < t_max of the ray o + t d among the triangles of the
tree whose root node is `root`, and its face; (inf, -1) for none. `skip_face`
is a face never hit (the one the ray just left: a flat face is never met
again), -1 for none. Equal t: the lower face wins, as in brute force. Faces
are the mesh's kept faces, 0 to len(mesh) - 1 (`Mesh.face_index` maps them to
the faces as given, which skip degenerate ones); the first four arguments are
`Mesh.bvh(dtype).flat` (the tree's arrays flattened into two, see Layout), or for
several meshes in one tree `pack([mesh.bvh(dtype) for mesh in meshes])` ->
(BVH, roots), mesh j's tree starting at node roots[j].
`nearest_many(..., o (N, 3), d (N, 3), t_max (N,), skip (N,), f32, t_min)` -> (t (N,), face (N,))
loops it over rays (as do `faces_at_many` and `again_many`, all three through one
compiled loop). Compiled by numba when numba is present (see
`lesson.tracer.engine.triangle`), else plain Python.

Layout (`build(q1, q2, q3)` returns a `BVH` with these arrays): a tree of up to
four children a node (a "wide" BVH, as Embree's BVH4), numbered from the root 0.
nodes_lo, nodes_hi (n, 3) float64   each node's box
nodes_info (n, 8) int64             children c = 0..3: (ref_c, then count_c): a
                                    leaf when count_c > 0, its triangles
                                    tri_*[ref_c:ref_c + count_c]; the inner
                                    node ref_c when count_c == 0; no child
                                    when count_c < 0
child_boxes (n, 24) float64         the four children's boxes, one row of
                                    four per coordinate: lo x, lo y, lo z, hi x,
                                    hi y, hi z (an empty slot's lo inf, hi -inf:
                                    never entered); a node reads its children's
                                    boxes from its own row, in one go
tri_q1, tri_q2, tri_q3 (F, 3)       the vertices, reordered leaf by leaf
tri_face (F,) int64                 each reordered triangle's face index

The traversal reads them flattened (`flatten`, `BVH.flat`): mesh_f, float64, holds
nodes_lo, nodes_hi, tri_q1, tri_q2, tri_q3, the faces' unit normals and
child_boxes one after another, mesh_i, int64, nodes_info, tri_face, the faces'
numbers as given and their seams for `engine.seams` (`layout` gives where each
starts). Two arrays rather than ten:
compiled code counts the references to each array at each call of the search,
and for a ray that misses the mesh's box that took 37 ns where the box test
takes 10 (17 ns with two).

Build: binned SAH (`BINS` = 12 bins of the centroids along the widest axis,
cost = traversal 1 + sum over children of count * area / parent area), down
to leaves of `LEAF` = 1 triangle: a watertight test costs three or four box
tests here, and soups of 16 to 1024 triangles ran 10-20 % faster with leaves
of 1 than of 2 and 30-40 % faster than of 4 (benchmarks/peers.py's soups). A
split that the bins cannot make (all centroids equal) halves the triangles by
count. The costs are worked out on the boxes scaled to the root's, so that the
tree of a mesh is the same at any size in the float range. From `BUILD_COMPILED`
faces (with numba) a compiled loop makes the same tree: 1e5 faces in 0.13 s
rather than numpy's 7.9 s. That binary tree is then widened (`_widen`): each
node takes its two children and opens the inner one of largest area until it
has four. A step down then tests four boxes that do not wait on one another,
where the binary tree tested two and went down twice as often.

Traversal: a node's four children's boxes are tested at once, as vectors of
four (`_children`, written in LLVM's IR: neither of its vectorisers makes them
of four scalar tests), and sorted by their entry t in the same vectors (as
integers: the scalar compare-and-swaps were compiled to branches, which
mispredict; soups of 1024 faces searched 16 % faster, of 128 7 %). The child
whose box the ray enters first goes first, the others wait with their entry t
and each is skipped if a hit nearer than that is found by then (nearer by more than the
rounding of a box's t: a face hit at the same t, sharing a vertex or an edge
with the best one, is still tested, so that ties go to the lower face as in
brute force); the order of the visits changes the work, never the answer. A
fixed stack of `STACK` entries (three for each level the build may make). The
slab test is pbrt-v4's robust one (Ize 2013): the far t of each slab widened by
1 + 2 gamma(3) and a few ulps of the rays' dtype (for the leaves' kernel), so
that rounding cannot lose a ray through a box's face, edge or corner; a zero
component of d gives +-inf reciprocals and a NaN slab (a ray in the slab's
plane) is ignored, so such rays are neither lost nor invented. The leaves use
the watertight test of `engine.triangle` (or the method asked for).
"""

import functools
import math
from dataclasses import dataclass

import numpy as np

from .triangle import COMPILED, framed_tuv, jit, ray_frame, triangle_t

if COMPILED:
    from numba import njit

    def jit_inline(fn):
        """`jit`, and inlined into each caller by numba (a call passes a dozen arrays)."""
        return njit(cache=True, inline="always")(fn)

else:
    jit_inline = jit

BINS, LEAF = 12, 1
BUILD_COMPILED = 4096  # faces from which the tree is built by compiled code
# The bins split down to MAX_DEPTH; below it the faces are halved by count, at most
# log2(faces) < 64 levels more. The traversal puts off three children a level at most.
MAX_DEPTH = 60
STACK = 3 * (MAX_DEPTH + 64)
_EPS = 2.0**-53
GAMMA3 = 3 * _EPS / (1 - 3 * _EPS)
# The slab's far t is widened by 1 + 2 gamma(3) for its own rounding (pbrt), and
# further for the leaves' kernel, whose edge decisions round in the rays' dtype:
# a float32 ray that the float32 kernel counts as hitting a triangle near a
# vertex may miss that triangle's exact box by a few float32 ulps (measured:
# 6 of 642 rays leaked through an icosphere's vertices with the float64 bound).
WIDEN = 1 + 2 * GAMMA3 + 32 * _EPS
WIDEN32 = 1 + 32 * 2.0**-24
# Indices into the flat arrays as unsigned integers, compiled: numba then leaves out
# the wraparound of negative ones at every read, which LLVM could not prove away for
# offsets worked out at run time (with it, the search of soups of 16 faces took 55 %
# longer than with the ten arrays of rows). In plain Python an int is an int. (The
# reads are taken as int() and float(): plain Python then does its arithmetic on
# Python numbers rather than numpy scalars, twice as fast; compiled, they cost nothing.)
_U = np.uint64 if COMPILED else int
INF = float("inf")
NAN = float("nan")
TINY_RECIP = 2.0**-1022  # 1 / x overflows below the normal range (`_recip`)


@dataclass(frozen=True)
class BVH:
    nodes_lo: np.ndarray
    nodes_hi: np.ndarray
    nodes_info: np.ndarray
    tri_q1: np.ndarray
    tri_q2: np.ndarray
    tri_q3: np.ndarray
    tri_face: np.ndarray
    child_boxes: np.ndarray

    def __len__(self):
        return len(self.nodes_info)

    @functools.cached_property
    def flat(self):
        """(mesh_f, mesh_i, n_nodes, n_faces): `flatten(self)`, made once."""
        return flatten(self)


def flatten(tree, normals=None, given=None, seams=None):
    """(mesh_f, mesh_i, n_nodes, n_faces): the BVH's arrays in the two flat ones that
    `bvh_nearest` reads (see Layout), with the faces' unit normals (F, 3), read only
    with delta >= 0, and their numbers as given (F,), read by the tracer (zeros if None),
    then `seams` = (positions (F,), neighbours (F, 3)), read by `seams.silhouette`: each
    face's triangle among tri_* and the faces across its sides (by default, a single
    tree's positions and no neighbours, -1).

    >>> q1, q2, q3 = np.zeros((1, 3)), np.eye(3)[:1], np.eye(3)[1:2]
    >>> mesh_f, mesh_i, n, f = flatten(build(q1, q2, q3))
    >>> at = layout(n, f)  # where nodes_hi, tri_q1, tri_q2, ... start
    >>> mesh_f[at[2] : at[2] + 3].tolist(), int(mesh_i[at[6]])  # tri_q2[0], tri_face[0]
    ([1.0, 0.0, 0.0], 0)
    """
    f = len(tree.tri_face)
    normals = np.zeros((f, 3)) if normals is None else normals
    given = np.zeros(f, dtype=np.int64) if given is None else given
    if seams is None:
        positions = np.zeros(f, dtype=np.int64)
        positions[tree.tri_face] = np.arange(f)
        seams = positions, np.full((f, 3), -1, dtype=np.int64)
    floats = (tree.nodes_lo, tree.nodes_hi, tree.tri_q1, tree.tri_q2, tree.tri_q3, normals,
              tree.child_boxes)  # fmt: skip
    mesh_f = np.concatenate([np.ravel(a) for a in floats]).astype(np.float64)
    ints = (tree.nodes_info, tree.tri_face, given, seams[0], seams[1])
    mesh_i = np.concatenate([np.ravel(np.asarray(a, dtype=np.int64)) for a in ints])
    return mesh_f, mesh_i, len(tree), f


@jit
def layout(n_nodes, n_faces):
    """Where `flatten`'s arrays start: in mesh_f nodes_hi, tri_q1, tri_q2, tri_q3, the
    normals and child_boxes (nodes_lo at 0), in mesh_i tri_face and the faces' numbers
    as given (nodes_info at 0; then, n_faces and 2 n_faces further on, the seams'
    positions and neighbours). Node k's box is at 3 k, face i's vertex at 3 i, the
    children's boxes of node k at 24 k, its info at 8 k, from where they start."""
    n, f = n_nodes, n_faces
    at_q1 = 6 * n
    at_q2, at_q3, at_normals, at_boxes = at_q1 + 3 * f, at_q1 + 6 * f, at_q1 + 9 * f, at_q1 + 12 * f
    return 3 * n, at_q1, at_q2, at_q3, at_normals, at_boxes, 8 * n, 8 * n + f


def pack(trees):
    """Several BVHs in one set of arrays: (BVH, roots (M,) int64), tree j from node roots[j].

    Child and leaf indices are shifted to the packed arrays; faces stay each
    mesh's own (a traversal from roots[j] sees only mesh j)."""
    roots, node0, tri0 = [], 0, 0
    infos = []
    for t in trees:
        info = t.nodes_info.copy()
        refs, counts = info[:, :4], info[:, 4:]
        refs += np.where(counts > 0, tri0, np.where(counts == 0, node0, 0))
        infos.append(info)
        roots.append(node0)
        node0 += len(t.nodes_info)
        tri0 += len(t.tri_face)
    names = ("nodes_lo", "nodes_hi", "tri_q1", "tri_q2", "tri_q3", "tri_face", "child_boxes")
    cat = [np.concatenate([getattr(t, name) for t in trees]) for name in names]
    packed = BVH(cat[0], cat[1], np.concatenate(infos), *cat[2:])
    return packed, np.array(roots, dtype=np.int64)


def build(q1, q2, q3):
    """The BVH of the triangles q1 q2 q3 (F, 3) each (float64)."""
    q1, q2, q3 = (np.ascontiguousarray(q, dtype=np.float64) for q in (q1, q2, q3))
    lo, hi, slo, shi, centroid = _boxes(q1, q2, q3)
    # Compiled, a mesh of 1e5 faces builds in 0.13 s; as numpy, node by node, in 7.9 s
    # (the same tree: tests/test_mesh.py compares them). Below BUILD_COMPILED faces numpy
    # takes a few tenths of a second at most, and the compiled build is not loaded.
    compiled = COMPILED and len(q1) >= BUILD_COMPILED
    split = _split_compiled if compiled else _split_numpy
    nodes_lo, nodes_hi, nodes_info, order = split(lo, hi, slo, shi, centroid)
    # (The nodes to open are chosen by their areas on the scaled boxes, as the splits;
    # as Python below BUILD_COMPILED faces, where it takes milliseconds.)
    scale = _scaling(lo, hi)
    widen = _widen if compiled else getattr(_widen, "py_func", _widen)
    wide_lo, wide_hi, wide_info, boxes = widen(nodes_lo, nodes_hi, nodes_info,
                                               scale(nodes_lo), scale(nodes_hi))  # fmt: skip
    return BVH(wide_lo, wide_hi, wide_info, q1[order].copy(), q2[order].copy(),
               q3[order].copy(), order, boxes)  # fmt: skip


def _boxes(q1, q2, q3):
    """(lo, hi, slo, shi, centroid): the triangles' boxes (F, 3), and the same boxes
    moved and scaled by a power of two to the root box's [0, 1] with their centroids,
    on which the splits are decided: a mesh's areas at 1e200 would overflow, at
    1e-200 underflow to 0 (the nodes' boxes themselves are the exact ones)."""
    lo = np.minimum(np.minimum(q1, q2), q3)
    hi = np.maximum(np.maximum(q1, q2), q3)
    scale = _scaling(lo, hi)
    slo, shi = scale(lo), scale(hi)
    return lo, hi, slo, shi, slo / 2 + shi / 2


def _scaling(lo, hi):
    """x -> (x / 2 - base) 2**-e, which takes the box of all the boxes lo, hi to [0, 1]
    (monotone: the box of scaled boxes is the scaled box of theirs)."""
    base = lo.min(axis=0) / 2  # halves: no difference overflows
    span = float(np.max(hi / 2 - base))
    e = int(np.frexp(span)[1]) if 0 < span < np.inf else 0
    return lambda x: np.ldexp(x / 2 - base, -e)


@jit
def _widen(nodes_lo, nodes_hi, nodes_info, scaled_lo, scaled_hi):
    """The binary tree (`_split_numpy`'s nodes) as one of up to four children a node
    (see Layout): (nodes_lo, nodes_hi (n, 3), nodes_info (n, 8), child_boxes (n, 24)).

    Each wide node takes its binary node's two children and opens the inner one of
    largest area (on the boxes `scaled_lo`, `scaled_hi`, as the splits) into its two,
    until it has four children or only leaves (the collapse of Wald, Benthin and
    Boulos 2008, as in Embree's BVH4). Empty slots get an inverted box (lo = inf,
    hi = -inf), which no ray enters.

    >>> lo, hi = np.zeros((3, 3)), np.ones((3, 3))
    >>> info = np.array([[2, 0, 0], [0, 1, 0], [1, 1, 0]])  # a root, two leaves
    >>> _widen(lo, hi, info, lo, hi)[2].tolist()
    [[0, 1, -1, -1, 1, 1, -1, -1]]
    """
    n = len(nodes_info)
    if n == 0:
        return nodes_lo.copy(), nodes_hi.copy(), np.zeros((0, 8), np.int64), np.zeros((0, 24))
    wide_lo, wide_hi = np.empty((n, 3)), np.empty((n, 3))
    wide_info = np.full((n, 8), -1, dtype=np.int64)
    boxes = np.empty((n, 24))
    todo = np.empty((n, 2), dtype=np.int64)  # (binary node, its wide number) to fill
    slots = np.empty(4, dtype=np.int64)
    todo[0, 0], todo[0, 1] = 0, 0
    top, m = 1, 1
    while top > 0:
        top -= 1
        b, w = todo[top, 0], todo[top, 1]
        for j in range(3):
            wide_lo[w, j], wide_hi[w, j] = nodes_lo[b, j], nodes_hi[b, j]
        used = 1
        slots[0] = b  # a tree that is one leaf: its root the only child
        if nodes_info[b, 1] == 0:
            slots[0], slots[1], used = b + 1, nodes_info[b, 0], 2
        while used < 4:
            best, area = -1, -1.0
            for c in range(used):
                x = slots[c]
                if nodes_info[x, 1] == 0:
                    a = _area(scaled_lo[x, 0], scaled_lo[x, 1], scaled_lo[x, 2],
                              scaled_hi[x, 0], scaled_hi[x, 1], scaled_hi[x, 2])  # fmt: skip
                    if a > area or best < 0:
                        best, area = c, a
            if best < 0:
                break
            x = slots[best]
            slots[best], slots[used] = x + 1, nodes_info[x, 0]
            used += 1
        for c in range(4):
            if c >= used:
                for j in range(3):
                    boxes[w, 4 * j + c], boxes[w, 12 + 4 * j + c] = INF, -INF
                continue
            x = slots[c]
            for j in range(3):
                boxes[w, 4 * j + c], boxes[w, 12 + 4 * j + c] = nodes_lo[x, j], nodes_hi[x, j]
            if nodes_info[x, 1] > 0:  # a leaf: its triangles
                wide_info[w, c], wide_info[w, 4 + c] = nodes_info[x, 0], nodes_info[x, 1]
            else:
                wide_info[w, c], wide_info[w, 4 + c] = m, 0
                todo[top, 0], todo[top, 1] = x, m
                top += 1
                m += 1
    return wide_lo[:m].copy(), wide_hi[:m].copy(), wide_info[:m].copy(), boxes[:m].copy()


def _split_numpy(lo, hi, slo, shi, centroid):
    """(nodes_lo, nodes_hi, nodes_info, order) of the binned SAH tree over the
    triangles' boxes lo, hi (F, 3), decided on their scaled boxes slo, shi and
    centroids (see `build`): nodes depth first, each left child next to its parent."""
    nodes_lo, nodes_hi, nodes_info, order = [], [], [], []

    def area(l, h):
        e = np.maximum(h - l, 0)
        return e[..., 0] * e[..., 1] + e[..., 1] * e[..., 2] + e[..., 2] * e[..., 0]

    def node(idx, depth):
        k = len(nodes_info)
        nodes_lo.append(lo[idx].min(axis=0))
        nodes_hi.append(hi[idx].max(axis=0))
        nodes_info.append([0, 0, 0])
        n = len(idx)
        if n <= LEAF:
            nodes_info[k] = [len(order), n, 0]
            order.extend(idx.tolist())
            return
        c = centroid[idx]
        cl, ch = c.min(axis=0), c.max(axis=0)
        axis = int(np.argmax(ch - cl))
        ext = ch[axis] - cl[axis]
        left = None
        if ext > 0 and depth < MAX_DEPTH:
            b = np.minimum((BINS * (c[:, axis] - cl[axis]) / ext).astype(np.int64), BINS - 1)
            count = np.bincount(b, minlength=BINS)
            blo = np.full((BINS, 3), np.inf)
            bhi = np.full((BINS, 3), -np.inf)
            np.minimum.at(blo, b, slo[idx])
            np.maximum.at(bhi, b, shi[idx])
            llo, lhi = np.minimum.accumulate(blo), np.maximum.accumulate(bhi)
            rlo = np.minimum.accumulate(blo[::-1])[::-1]
            rhi = np.maximum.accumulate(bhi[::-1])[::-1]
            nl = np.cumsum(count)[:-1]
            nr = n - nl
            cost = nl * area(llo[:-1], lhi[:-1]) + nr * area(rlo[1:], rhi[1:])
            cost = np.where((nl > 0) & (nr > 0), cost, np.inf)
            split = int(np.argmin(cost))
            if np.isfinite(cost[split]):
                left = b <= split
        if left is None:  # no split by the bins: halve by count along the axis
            left = np.zeros(n, dtype=bool)
            left[np.argsort(c[:, axis], kind="stable")[: n // 2]] = True
        node(idx[left], depth + 1)
        nodes_info[k] = [len(nodes_info), 0, axis]
        node(idx[~left], depth + 1)

    node(np.arange(len(lo)), 0)
    return (np.array(nodes_lo, dtype=np.float64), np.array(nodes_hi, dtype=np.float64),
            np.array(nodes_info, dtype=np.int64), np.array(order, dtype=np.int64))  # fmt: skip


@jit
def _area(x0, y0, z0, x1, y1, z1):
    """Half the surface of the box from (x0, y0, z0) to (x1, y1, z1), 0 if empty."""
    ex, ey, ez = max(x1 - x0, 0.0), max(y1 - y0, 0.0), max(z1 - z0, 0.0)
    return ex * ey + ey * ez + ez * ex


@jit
def _split_compiled(lo, hi, slo, shi, centroid):
    """`_split_numpy`, compiled: the same decisions in the same arithmetic, so the same
    tree. Each node holds a range of `perm`, which a split partitions in place (the
    order within each side kept, as numpy's idx[left]); the ranges still to build wait
    on a stack, the left one on top, so that nodes come depth first as there."""
    n_all = len(lo)
    size = 2 * n_all - 1 if n_all > 0 else 0
    nodes_lo, nodes_hi = np.empty((size, 3)), np.empty((size, 3))
    nodes_info = np.zeros((size, 3), dtype=np.int64)
    perm, spare = np.arange(n_all), np.empty(n_all, dtype=np.int64)
    # (first, end, depth, parent): parent >= 0 for a right child, whose number goes
    # into its parent's info when it is made.
    todo = np.empty((STACK, 4), dtype=np.int64)  # (two a level at most)
    todo[0] = 0, n_all, 0, -1
    top, k = 1, 0
    blo, bhi = np.empty((BINS, 3)), np.empty((BINS, 3))
    rlo, rhi = np.empty((BINS, 3)), np.empty((BINS, 3))
    count = np.empty(BINS, dtype=np.int64)
    while top > 0:
        top -= 1
        a, b, depth, parent = todo[top, 0], todo[top, 1], todo[top, 2], todo[top, 3]
        if parent >= 0:
            nodes_info[parent, 0] = k
        for j in range(3):
            nodes_lo[k, j], nodes_hi[k, j] = np.inf, -np.inf
        for i in range(a, b):
            t = perm[i]
            for j in range(3):
                nodes_lo[k, j] = min(nodes_lo[k, j], lo[t, j])
                nodes_hi[k, j] = max(nodes_hi[k, j], hi[t, j])
        n = b - a
        if n <= LEAF:
            nodes_info[k, 0], nodes_info[k, 1] = a, n
            k += 1
            continue
        # The axis along which the centroids spread widest (the first of equal ones).
        cl, ch = np.full(3, np.inf), np.full(3, -np.inf)
        for i in range(a, b):
            for j in range(3):
                cl[j] = min(cl[j], centroid[perm[i], j])
                ch[j] = max(ch[j], centroid[perm[i], j])
        axis = 0
        for j in range(1, 3):
            if ch[j] - cl[j] > ch[axis] - cl[axis]:
                axis = j
        ext = ch[axis] - cl[axis]
        split = -1
        if ext > 0 and depth < MAX_DEPTH:
            blo[:], bhi[:], count[:] = np.inf, -np.inf, 0
            for i in range(a, b):
                t = perm[i]
                bin_ = min(int(BINS * (centroid[t, axis] - cl[axis]) / ext), BINS - 1)
                count[bin_] += 1
                for j in range(3):
                    blo[bin_, j] = min(blo[bin_, j], slo[t, j])
                    bhi[bin_, j] = max(bhi[bin_, j], shi[t, j])
            rlo[BINS - 1], rhi[BINS - 1] = blo[BINS - 1], bhi[BINS - 1]
            for s in range(BINS - 2, -1, -1):
                for j in range(3):
                    rlo[s, j] = min(rlo[s + 1, j], blo[s, j])
                    rhi[s, j] = max(rhi[s + 1, j], bhi[s, j])
            best, nl = np.inf, 0
            lx0, ly0, lz0, lx1, ly1, lz1 = np.inf, np.inf, np.inf, -np.inf, -np.inf, -np.inf
            for s in range(BINS - 1):
                lx0, ly0, lz0 = min(lx0, blo[s, 0]), min(ly0, blo[s, 1]), min(lz0, blo[s, 2])
                lx1, ly1, lz1 = max(lx1, bhi[s, 0]), max(ly1, bhi[s, 1]), max(lz1, bhi[s, 2])
                nl += count[s]
                nr = n - nl
                if nl > 0 and nr > 0:
                    cost = nl * _area(lx0, ly0, lz0, lx1, ly1, lz1) + nr * _area(
                        rlo[s + 1, 0], rlo[s + 1, 1], rlo[s + 1, 2],
                        rhi[s + 1, 0], rhi[s + 1, 1], rhi[s + 1, 2],
                    )  # fmt: skip
                    if cost < best:
                        best, split = cost, s
        left = np.zeros(n, dtype=np.bool_)
        if split >= 0:
            for i in range(n):
                t = perm[a + i]
                left[i] = min(int(BINS * (centroid[t, axis] - cl[axis]) / ext), BINS - 1) <= split
        else:  # no split by the bins: halve by count along the axis (a stable sort)
            keys = np.empty(n)
            for i in range(n):
                keys[i] = centroid[perm[a + i], axis]
            left[np.argsort(keys, kind="mergesort")[: n // 2]] = True
        # Partition perm[a:b], lefts first, each side in its order.
        m, r = a, 0
        for i in range(n):
            t = perm[a + i]
            if left[i]:
                perm[m] = t
                m += 1
            else:
                spare[r] = t
                r += 1
        perm[m:b] = spare[:r]
        nodes_info[k, 1], nodes_info[k, 2] = 0, axis
        todo[top] = m, b, depth + 1, k
        todo[top + 1] = a, m, depth + 1, -1
        top += 2
        k += 1
    return nodes_lo, nodes_hi, nodes_info, perm


@jit
def _recip(x):
    """1 / x, with 1 / +-0 = +-inf (numba's and Python's 1 / 0 raise), and NaN where
    1 / x would overflow (a subnormal x): a slab's bounds then are not known, and its
    NaN t leave the ray's interval as it is (`_slab`), where inf would have cut it
    (a ray with d_x = -5e-311 that enters a box 1e-290 wide at t = 4e20)."""
    if x == 0:
        # math's, not numpy's: a Python float, so that 0 * inf in plain Python is
        # a quiet NaN (as compiled) rather than numpy's RuntimeWarning.
        return math.copysign(INF, x)
    if abs(x) < TINY_RECIP:
        return NAN
    return 1 / x


@jit
def _slab(lo, hi, o, inv, t0, t1, widen):
    """The ray's t interval [t0, t1] narrowed to the slab lo <= o + t d <= hi."""
    # Entered at lo, left at hi, or the other way round for d < 0 (by the sign of
    # 1 / d, which a ray's every box shares, so the branch is foreseen; and d = -0,
    # 1 / d = -inf, is d < 0 too, so that o on a face of the slab keeps it).
    if inv < 0:
        lo, hi = hi, lo
    tn = (lo - o) * inv
    tf = (hi - o) * inv * widen
    # NaN (0 * inf: the ray lies in the slab's plane) leaves the interval as it is.
    if tn > t0:
        t0 = tn
    if tf < t1:
        t1 = tf
    return t0, t1


@jit
def _entry(lx, ly, lz, hx, hy, hz, ox, oy, oz, ix, iy, iz, t_far, widen):
    """The entry t of the ray into the box from l to h, or inf if it misses it before t_far."""
    t0, t1 = 0.0, t_far
    t0, t1 = _slab(lx, hx, ox, ix, t0, t1, widen)
    t0, t1 = _slab(ly, hy, oy, iy, t0, t1, widen)
    t0, t1 = _slab(lz, hz, oz, iz, t0, t1, widen)
    if t0 <= t1:
        return t0
    return INF


# float(): in plain Python the boxes' numbers would be numpy scalars, whose 0 * inf
# warns; Python floats (and compiled code) give a quiet NaN.
@jit
def _box(mesh_f, lo, hi, ox, oy, oz, ix, iy, iz, t_far, widen):
    """`_entry` of the box from mesh_f[lo:lo + 3] to mesh_f[hi:hi + 3]."""
    return _entry(float(mesh_f[lo]), float(mesh_f[lo + 1]), float(mesh_f[lo + 2]),
                  float(mesh_f[hi]), float(mesh_f[hi + 1]), float(mesh_f[hi + 2]),
                  ox, oy, oz, ix, iy, iz, t_far, widen)  # fmt: skip


@jit
def triangle_box(q1x, q1y, q1z, q2x, q2y, q2z, q3x, q3y, q3z, ox, oy, oz, ix, iy, iz, t_far,
                 widen):  # fmt: skip
    """`_entry` of the triangle's own box, as a BVH's leaf of it has: where the ray
    misses it (inf), the watertight test misses the triangle (a first look that costs
    a third of that test, and needs no ray frame)."""
    return _entry(min(q1x, q2x, q3x), min(q1y, q2y, q3y), min(q1z, q2z, q3z),
                  max(q1x, q2x, q3x), max(q1y, q2y, q3y), max(q1z, q2z, q3z),
                  ox, oy, oz, ix, iy, iz, t_far, widen)  # fmt: skip


@jit
def _child_entry(mesh_f, row, c, near_x, near_y, near_z, ox, oy, oz, ix, iy, iz, t_far,
                 widen):  # fmt: skip
    """`_entry` of a node's child c (0 to 3), from the boxes kept in the node's row of
    child_boxes, which starts at mesh_f[row]: its slabs entered at columns near_x,
    near_y, near_z (lo, or hi where 1 / d < 0) and left at the other (12 columns on),
    the arithmetic of `_slab`."""
    t0, t1 = 0.0, t_far
    for near, o, inv in ((near_x, ox, ix), (near_y, oy, iy), (near_z, oz, iz)):
        tn = (float(mesh_f[_U(row + near + c)]) - o) * inv
        far = near - 12 if near >= 12 else near + 12
        tf = (float(mesh_f[_U(row + far + c)]) - o) * inv * widen
        if tn > t0:  # (NaN: the ray in the slab's plane leaves the interval as it is)
            t0 = tn
        if tf < t1:
            t1 = tf
    if t0 <= t1:
        return t0
    return INF


if COMPILED:
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    @intrinsic
    def _children(typingctx, mesh_f, mesh_i, k, at_boxes, near_x, near_y, near_z, ox, oy, oz,
                  ix, iy, iz, t_far, widen):  # fmt: skip
        """Node k's four children, nearest first: (sa, ta, sb, tb, sc, tc, sd, td), each
        child's code s (its node's number for an inner node, -2 - (4 k + c) for the leaf
        in slot c) and the t at which the ray enters its box (inf: missed).

        The entry t are `_child_entry`'s, the same operations on vectors of four (a
        node's row of child_boxes keeps each coordinate of its children's boxes side by
        side), which LLVM's loop vectoriser does not make of four scalar tests, nor its
        SLP vectoriser, off in numba by default. The codes are read from nodes_info
        beside them. Then the four are sorted as integers, in vectors: a t >= 0 compares
        as its bits do, so the key (bits with the two lowest cleared) | c orders the
        children by t, ties by slot, through a network of three min-max steps, and the
        codes follow their keys. (Compared as scalars, the pairs were compiled to
        branches, which a node's random order mispredicts.) Each t returned is its
        key's, rounded down by at most three ulps: a child put off is never pruned
        that a hit nearer than its box has not ruled out."""
        f64, i64 = ir.DoubleType(), ir.IntType(64)
        v4, k4 = ir.VectorType(f64, 4), ir.VectorType(i64, 4)
        lane = ir.IntType(32)

        def codegen(context, builder, signature, args):
            floats_ = context.make_array(signature.args[0])(context, builder, args[0]).data
            ints_ = context.make_array(signature.args[1])(context, builder, args[1]).data
            ints = [context.cast(builder, args[i], signature.args[i], types.int64)
                    for i in range(2, 7)]  # fmt: skip
            floats = [context.cast(builder, args[i], signature.args[i], types.float64)
                      for i in range(7, 15)]  # fmt: skip
            k_, at_boxes_, nears = ints[0], ints[1], ints[2:]
            origin, inverse, far_t, wide = floats[0:3], floats[3:6], floats[6], floats[7]
            row = builder.add(at_boxes_, builder.mul(k_, ir.Constant(i64, 24)))
            info = builder.mul(k_, ir.Constant(i64, 8))

            def splat(x):
                v = ir.Constant(ir.VectorType(x.type, 4), None)
                v = builder.insert_element(v, x, ir.Constant(lane, 0))
                return builder.shuffle_vector(v, v, ir.Constant(ir.VectorType(lane, 4), [0] * 4))

            def load(data, at, vector):  # four values side by side from data[at]
                return builder.load(builder.bitcast(builder.gep(data, [at]), vector.as_pointer()),
                                    align=8)  # fmt: skip

            # What each child is, read while its box is tested (loads that do not wait).
            refs = load(ints_, info, k4)
            counts = load(ints_, builder.add(info, ir.Constant(i64, 4)), k4)
            leaf = builder.sub(ir.Constant(k4, [-2, -3, -4, -5]),
                               builder.mul(splat(k_), ir.Constant(k4, [4] * 4)))  # fmt: skip
            codes = builder.select(builder.icmp_signed("==", counts, ir.Constant(k4, [0] * 4)),
                                   refs, leaf)  # fmt: skip

            t0, t1, w = splat(ir.Constant(f64, 0.0)), splat(far_t), splat(wide)
            twelve = ir.Constant(i64, 12)
            for near, o, inv in zip(nears, origin, inverse):
                far = builder.select(builder.icmp_signed(">=", near, twelve),
                                     builder.sub(near, twelve), builder.add(near, twelve))  # fmt: skip
                so, si = splat(o), splat(inv)
                tn = builder.fmul(builder.fsub(load(floats_, builder.add(row, near), v4), so), si)
                tf = builder.fmul(builder.fsub(load(floats_, builder.add(row, far), v4), so), si)
                tf = builder.fmul(tf, w)
                # Ordered comparisons: a NaN slab (the ray in its plane) leaves t0, t1 as they are.
                t0 = builder.select(builder.fcmp_ordered(">", tn, t0), tn, t0)
                t1 = builder.select(builder.fcmp_ordered("<", tf, t1), tf, t1)
            entered = builder.fcmp_ordered("<=", t0, t1)
            t = builder.select(entered, t0, splat(ir.Constant(f64, INF)))  # +0 <= t <= inf
            low = ir.Constant(k4, [3] * 4)
            keys = builder.or_(builder.and_(builder.bitcast(t, k4), builder.not_(low)),
                               ir.Constant(k4, [0, 1, 2, 3]))  # fmt: skip

            def step(keys, codes, partner, pick):  # the lanes paired by `partner` compared,
                # each keeping the min or the max of its pair as `pick` says (4 + lane: the
                # max); the codes follow their keys
                def shuffle(x, y, order):
                    return builder.shuffle_vector(x, y, ir.Constant(ir.VectorType(lane, 4), order))

                mates = [shuffle(v, v, partner) for v in (keys, codes)]
                less = builder.icmp_signed("<", keys, mates[0])
                return [shuffle(builder.select(less, v, m), builder.select(less, m, v), pick)
                        for v, m in zip((keys, codes), mates)]  # fmt: skip

            keys, codes = step(keys, codes, [1, 0, 3, 2], [0, 5, 2, 7])  # (0 1) (2 3)
            keys, codes = step(keys, codes, [2, 3, 0, 1], [0, 1, 6, 7])  # (0 2) (1 3)
            keys, codes = step(keys, codes, [0, 2, 1, 3], [0, 1, 6, 3])  # (1 2)
            ts = builder.bitcast(builder.and_(keys, builder.not_(low)), v4)
            out = []
            for c in range(4):
                out += [builder.extract_element(codes, ir.Constant(lane, c)),
                        builder.extract_element(ts, ir.Constant(lane, c))]  # fmt: skip
            return context.make_tuple(builder, signature.return_type, out)

        sig = types.Tuple([types.int64, types.float64] * 4)(mesh_f, mesh_i, k, at_boxes, near_x,
                                                             near_y, near_z, ox, oy, oz, ix, iy,
                                                             iz, t_far, widen)  # fmt: skip
        return sig, codegen

else:

    def _children(mesh_f, mesh_i, k, at_boxes, near_x, near_y, near_z, ox, oy, oz, ix, iy, iz,
                  t_far, widen):  # fmt: skip
        # The exact t, sorted with the slot as tiebreak: plain Python has no cheap bits
        # of a float, and the order of the visits never changes the answer.
        row = at_boxes + 24 * k
        t = [_child_entry(mesh_f, row, c, near_x, near_y, near_z, ox, oy, oz, ix, iy, iz, t_far,
                          widen) for c in range(4)]  # fmt: skip
        out = []
        for c in sorted(range(4), key=lambda c: (t[c], c)):
            leaf = mesh_i[8 * k + 4 + c] != 0
            out += [-2 - 4 * k - c if leaf else int(mesh_i[8 * k + c]), t[c]]
        return tuple(out)


@jit
def new_stack():
    """Room for one traversal of `bvh_nearest`: the farther children put off, each
    as its code (a node's number, or -2 - its slot for a leaf, held exactly as a
    float) with the t at which the ray enters its box."""
    return np.empty(2 * STACK)


@jit_inline
def bvh_nearest(mesh_f, mesh_i, n_nodes, n_faces, method_id, ox, oy, oz, dx, dy, dz, t_max,
                skip_face, f32=False, root=0, delta=-1.0, offset=0, px=0.0, py=0.0, pz=0.0,
                side=0.0, t_min=0.0, stack=None, n1x=0.0, n1y=0.0, n1z=0.0):  # fmt: skip
    """(t, face) of the ray's nearest hit with t_min < t < t_max, (inf, -1) for none.

    With delta >= 0, for a ray that has just left face `skip_face` of this mesh at
    p (px, py, pz) with d . n = `side` there, n1 (n1x, n1y, n1z) that face's normal
    (0: not known): a face whose plane passes within delta of p (a neighbour across
    an edge or a vertex, or a face in the same plane) is skipped if the ray leaves
    it to the same side as the face left, d . n_face of the sign of `side` (crossing
    it would be the same event again: a ray refracted in on an edge of a glass
    mesh), or if it lies on the other side of the face left than the ray goes, its
    centroid c with (c - p) . n1 of the other sign than `side` (a convex edge seen
    from outside: the rays beside this one reflect off the face left alone). It is
    tested if not (a mirror's corner seen from inside reflects the ray off the
    neighbour next).
    The faces' unit normals are those of `flatten`, face f's at offset + f. `stack` is
    room for the traversal (`new_stack()`), best made once by a caller that searches
    for many rays: an allocation per call costs as much as the triangles."""
    if stack is None:
        stack = new_stack()
    at_hi, at_q1, at_q2, at_q3, at_normals, at_boxes, at_face, _ = layout(n_nodes, n_faces)
    ix, iy, iz = _recip(dx), _recip(dy), _recip(dz)
    # The leaves' ray frame (`ray_frame`), worked out at the first leaf reached: most
    # rays of a scene miss most meshes' boxes, and it costs several box tests.
    framed, ev, vx, vy, vz, kz, swap, sx, sy, sz = False, 0, 0.0, 0.0, 0.0, 0, False, 0.0, 0.0, 0.0
    widen = WIDEN32 if f32 else WIDEN
    t_best, f_best = t_max, -1
    top = 0
    # Boxes are pruned beyond t_best widened as their far t is: a face hit at t_best
    # exactly (a vertex or edge shared with the best face, on its box's boundary)
    # must still be tested, for the lower face to win as in brute force; the box's
    # entry t there may round a few ulps beyond the face's t.
    reach = t_best * widen
    if _box(mesh_f, 3 * root, at_hi + 3 * root, ox, oy, oz, ix, iy, iz, reach, widen) == INF:
        return INF, -1
    # The columns of child_boxes where the ray enters each slab (`_slab`'s swap by the
    # sign of 1 / d, once a ray rather than at every box).
    near_x, near_y, near_z = 12 * int(ix < 0), 4 + 12 * int(iy < 0), 8 + 12 * int(iz < 0)
    # Where to go next: go >= 0 the node to open, go <= -2 the leaf of slot -2 - go
    # (4 k + c: node k's child c), -1 the stack's next.
    go = root
    while True:
        if go >= 0:
            # Node go: its four children nearest first (`_children`); the three others
            # wait on the stack, written always and kept if entered.
            k = go
            sa, ta, sb, tb, sc, tc, sd, td = _children(mesh_f, mesh_i, k, at_boxes, near_x,
                                                       near_y, near_z, ox, oy, oz, ix, iy, iz,
                                                       reach, widen)  # fmt: skip
            stack[_U(2 * top)], stack[_U(2 * top + 1)] = sd, td
            top += int(td != INF)
            stack[_U(2 * top)], stack[_U(2 * top + 1)] = sc, tc
            top += int(tc != INF)
            stack[_U(2 * top)], stack[_U(2 * top + 1)] = sb, tb
            top += int(tb != INF)
            go = sa if ta != INF else -1
            if go >= 0:  # an inner node: open it
                continue
        if go <= -2:  # a leaf: its triangles
            j = 8 * ((-2 - go) >> 2) + ((-2 - go) & 3)
            a, count = int(mesh_i[_U(j)]), int(mesh_i[_U(j + 4)])
            if not framed:
                ev, vx, vy, vz, kz, swap, sx, sy, sz = ray_frame(dx, dy, dz, f32)
                framed = True
            for i in range(a, a + count):
                f = int(mesh_i[_U(at_face + i)])
                if f == skip_face:
                    continue
                a1, a2, a3 = at_q1 + 3 * i, at_q2 + 3 * i, at_q3 + 3 * i
                if delta >= 0:
                    c = at_normals + 3 * (offset + f)
                    nx, ny, nz = (
                        float(mesh_f[_U(c)]),
                        float(mesh_f[_U(c + 1)]),
                        float(mesh_f[_U(c + 2)]),
                    )
                    plane = (float(mesh_f[_U(a1)]) * nx + float(mesh_f[_U(a1 + 1)]) * ny
                             + float(mesh_f[_U(a1 + 2)]) * nz)  # fmt: skip
                    if abs((px * nx + py * ny + pz * nz) - plane) <= delta:
                        # Three times the centroid less p, along n1.
                        ahead = 0.0
                        for j, p, m in ((0, px, n1x), (1, py, n1y), (2, pz, n1z)):
                            ahead += (float(mesh_f[_U(a1 + j)]) + float(mesh_f[_U(a2 + j)])
                                      + float(mesh_f[_U(a3 + j)]) - 3 * p) * m  # fmt: skip
                        if ((dx * nx + dy * ny + dz * nz > 0) == (side > 0)) or ahead * side < 0:
                            continue
                t = framed_tuv(method_id, ox, oy, oz, ev, vx, vy, vz, kz, swap, sx, sy, sz,
                               float(mesh_f[_U(a1)]), float(mesh_f[_U(a1 + 1)]), float(mesh_f[_U(a1 + 2)]),
                               float(mesh_f[_U(a2)]), float(mesh_f[_U(a2 + 1)]), float(mesh_f[_U(a2 + 2)]),
                               float(mesh_f[_U(a3)]), float(mesh_f[_U(a3 + 1)]), float(mesh_f[_U(a3 + 2)]),
                               f32)[0]  # fmt: skip
                if t <= t_min:  # spawn "t_min": the face just left, met again at t ~ 0
                    continue
                if t < t_best or (t == t_best and f_best >= 0 and f < f_best):
                    t_best, f_best = t, f
                    reach = t_best * widen
        # Pop the next child that the ray still enters within reach of the best hit (its
        # box test again would say the same: only t_best has changed since, shrinking).
        go = -1
        while top > 0:
            top -= 1
            if stack[_U(2 * top + 1)] <= reach:
                go = int(stack[_U(2 * top)])
                break
        if go == -1:
            break
    if f_best < 0:
        return INF, -1
    return t_best, f_best


@jit
def _search_many(mesh_f, mesh_i, n_nodes, n_faces, method_id, o, d, t_min, t_max, skip, delta,
                 p1, side, f32, n1):  # fmt: skip
    """`bvh_nearest` of each ray o[i] + t d[i], t_min[i] < t < t_max[i], without face
    skip[i] and, where delta[i] >= 0, its rule for a ray that has just left the mesh
    at p1[i] to side[i]: (t (N,), face (N,)). The one loop behind `nearest_many`,
    `faces_at_many` and `again_many` (one compiled search, not three), which pass
    every argument as a float64 or int64 array and f32 as a bool."""
    n = o.shape[0]
    t = np.empty(n, dtype=np.float64)
    face = np.empty(n, dtype=np.int64)
    stack = new_stack()
    for i in range(n):
        t[i], face[i] = bvh_nearest(mesh_f, mesh_i, n_nodes, n_faces, method_id,
                                    float(o[i, 0]), float(o[i, 1]), float(o[i, 2]),
                                    float(d[i, 0]), float(d[i, 1]), float(d[i, 2]),
                                    float(t_max[i]), int(skip[i]), f32, 0, float(delta[i]), 0,
                                    float(p1[i, 0]), float(p1[i, 1]), float(p1[i, 2]),
                                    float(side[i]), float(t_min[i]), stack, float(n1[i, 0]),
                                    float(n1[i, 1]), float(n1[i, 2]))  # fmt: skip
    return t, face


def _floats(x):
    """x as a contiguous float64 array (the compiled loop's one signature)."""
    return np.ascontiguousarray(x, dtype=np.float64)


def nearest_many(mesh_f, mesh_i, n_nodes, n_faces, method_id, o, d, t_max, skip, f32=False,
                 t_min=0.0):  # fmt: skip
    """`bvh_nearest` of each ray o[i] + t d[i] (the tree `BVH.flat`), t_min < t < t_max[i],
    without face skip[i]: (t (N,), face (N,))."""
    o = _floats(o)
    n = len(o)
    return _search_many(mesh_f, mesh_i, n_nodes, n_faces, method_id, o, _floats(d),
                        np.full(n, float(t_min)), _floats(t_max),
                        np.ascontiguousarray(skip, dtype=np.int64), np.full(n, -1.0), o,
                        np.zeros(n), bool(f32), np.zeros((n, 3)))  # fmt: skip


def faces_at_many(mesh_f, mesh_i, n_nodes, n_faces, method_id, o, d, t, f32=False, delta=None,
                  p1=None, inward=None, n1=None):  # fmt: skip
    """The face whose t is exactly t[i] for each ray o[i] + t d[i] (the lowest of equal
    ones, as brute force finds it), -1 where t is not finite or no face gives it: (N,).
    The search is `bvh_nearest` between the floats either side of t[i] (an empty
    range where t is not finite); with `delta` (N,), for rays that have just left the
    mesh, under `again_many`'s rule (p1, inward and n1 as there)."""
    o, t = _floats(o), _floats(t)
    n = len(o)
    finite = t < np.inf  # (not inf, not NaN)
    below = np.where(finite, np.nextafter(t, -np.inf), np.inf)
    above = np.where(finite, np.nextafter(t, np.inf), -np.inf)
    if delta is None:
        delta, p1, side, n1 = np.full(n, -1.0), o, np.zeros(n), np.zeros((n, 3))
    else:
        side = np.where(np.asarray(inward, dtype=bool), -1.0, 1.0)
        delta, p1 = _floats(delta), _floats(p1)
        n1 = np.zeros((n, 3)) if n1 is None else _floats(n1)
    tf, face = _search_many(mesh_f, mesh_i, n_nodes, n_faces, method_id, o, _floats(d), below,
                            above, np.full(n, -1, dtype=np.int64), delta, p1, side, bool(f32),
                            n1)  # fmt: skip
    return np.where(finite & (tf == t), face, -1)


def again_many(mesh_f, mesh_i, n_nodes, n_faces, method_id, o, d, p1, delta, inward,
               f32=False, n1=None):  # fmt: skip
    """`bvh_nearest` of each ray o[i] + t d[i] that has just left the mesh at p1[i], where
    the face it left has the normal n1[i] (None: not known): the faces whose plane passes
    within delta[i] of p1[i] and that the ray leaves to the same side as the face it left
    (d . n < 0 there when inward[i]), or that lie on the other side of the face left, are
    skipped. The tree flattened with the faces' unit normals (`flatten`). t (N,), +inf for
    none."""
    o = _floats(o)
    n = len(o)
    side = np.where(np.asarray(inward, dtype=bool), -1.0, 1.0)
    n1 = np.zeros((n, 3)) if n1 is None else _floats(n1)
    return _search_many(mesh_f, mesh_i, n_nodes, n_faces, method_id, o, _floats(d),
                        np.zeros(n), np.full(n, np.inf), np.full(n, -1, dtype=np.int64),
                        _floats(delta), _floats(p1), side, bool(f32), n1)[0]  # fmt: skip


@jit
def brute_many(tri_q1, tri_q2, tri_q3, method_id, o, d, t_max, skip, f32=False, t_min=0.0):
    """Every ray against every triangle (faces in order): (t (N,), face (N,))."""
    n = o.shape[0]
    t = np.full(n, INF)
    face = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        best, fb = t_max[i], -1
        for f in range(tri_q1.shape[0]):
            if f == skip[i]:
                continue
            tf = triangle_t(method_id, o[i, 0], o[i, 1], o[i, 2], d[i, 0], d[i, 1], d[i, 2],
                            tri_q1[f, 0], tri_q1[f, 1], tri_q1[f, 2],
                            tri_q2[f, 0], tri_q2[f, 1], tri_q2[f, 2],
                            tri_q3[f, 0], tri_q3[f, 1], tri_q3[f, 2], f32)  # fmt: skip
            if t_min < tf < best:
                best, fb = tf, f
        if fb >= 0:
            t[i], face[i] = best, fb
    return t, face


__all__ = [
    "BVH",
    "COMPILED",
    "again_many",
    "brute_many",
    "build",
    "bvh_nearest",
    "faces_at_many",
    "flatten",
    "layout",
    "nearest_many",
    "new_stack",
    "pack",
]
