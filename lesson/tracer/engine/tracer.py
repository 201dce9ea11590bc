"""The per-ray tracer: each ray followed to its end, rays in parallel over threads.

`trace_range` makes the decisions of `lesson.tracer.scene.Scene._run` for each
ray (see that module for the spawn rules): the nearest hit over the scene's
objects, scanned in the order of the scene's groups so that ties go the same
way; under "exclude" the object just left is skipped, or for a sphere left
inwards met again only at its far root taken from p1; the backed-up origin
p1 - delta v0, the offset origin rounded away with nextafter, or t_min.
`trace_rays` runs it over rays with `prange`: each ray is independent, so the
answers do not depend on the number of threads (numba's own setting,
`numba.set_num_threads` or NUMBA_NUM_THREADS). For a block of `LANES_MIN` rays
or more (float64, compiled) in a scene of up to `LANES_MAX` watertight triangles
(a mesh is one object: its tree's search is per ray), the first segments' tests come
from `lanes.watertight_first`, every ray of the block at each triangle in one
vector loop, with the scalar test's bits (exercise 4's first hits, 2e5 rays on
one thread, went from about 102 to 80 ns a ray); later segments start where
each ray's last ended and are tested one ray at a time. A block of as many
rays among robust mirror spheres alone goes bounce by bounce through
`wavefront.mirror_spheres`, every segment in vector loops; the few rays it
flags are then traced here, one at a time.

The scene comes packed (`pack`), both flattened (rows of views would cost
reference counting in the inner loop): `geom` (M, 12) float64 holds each object's
stacked parameters (`Surface.stack`, columns side by side: a sphere's
center and r, a plane's point and normal, a triangle's q1 q2 q3 and normal),
`info` (M, 3) its kind, method id and index in the scene. The glass is not
packed but passed per call, (G, M + 1) flattened: ray i reads row i (G = N) or
row 0 (G = 1), so that each ray may have its own indices (its wavelength).
With a seed >= 0 a glass event reflects with the Fresnel probability R
(`kernels.fresnel`), decided by `kernels.uniform(seed, ray id, event number)`:
the same numbers whatever the threads, the chunks or the backend. A mesh is one row
(its tree's root in the packed BVH of the scene's meshes, the offset of its
faces in the per-face arrays, its extent) and is scanned with
`engine.bvh.bvh_nearest` up to the best t so far (ties: the earlier object,
then the lower face); the face hit is kept per event, its normal the face's:
on a seam of a closed mesh, the face met from the side the ray comes from
(`seams.silhouette`: a ray grazing an edge meets faces from both sides), but
for a face through the point the ray has just left, which the next rule chose.
Under "exclude" a ray that has just left a mesh, from the backed-up origin,
skips the face it left, and the faces whose plane passes within delta of p1
that it leaves to the same side, or that lie on the other side of the face
left than it goes (`bvh.bvh_nearest`; delta as `kinds.left.Left.after` works it
out, from how far the spawn backed up the origin that reached p1 and will back
up the next): a ray refracted into a glass mesh on an
edge would otherwise meet the neighbouring face at once and be taken to
leave, and one reflected off a convex edge would meet the face beyond it;
while a mirror's corner seen from inside must still send the ray on to the
neighbour.
"""

import os

import numpy as np

from . import bvh as _bvh
from . import kernels as k
from . import lanes as _lanes
from . import seams as _seams
from . import wavefront as _wavefront
from .triangle import COMPILED, INF, METHOD_IDS, _dot, _max3, _r, framed_tuv, jit, ray_frame

SPHERE, PLANE, TRIANGLE, MESH = 0, 1, 2, 3
# Per branch (a kind's `engine_id`), the ids of its methods.
METHOD_ID = {
    SPHERE: k.SPHERE_METHODS,
    PLANE: k.PLANE_METHODS,
    TRIANGLE: METHOD_IDS,
    MESH: METHOD_IDS,
}
# The positions in `lesson.tracer.scene.SPAWN` and `EVENTS` (the scene imports
# this module, not the other way round; tests/test_engine.py checks them).
EXCLUDE, OFFSET, T_MIN = 0, 1, 2
WATERTIGHT = METHOD_IDS["watertight"]
REFLECT, REFRACT, TIR = 0, 1, 2
WIDTH = 12
# Rays from which a block's first segments go through `lanes` (a vector's worth), and
# the most watertight triangles for which they do: beyond it the one-ray path's box
# tests, which skip the triangles behind the nearest hit so far, are faster (first
# hits among separate Triangles, benchmarks/lanes_crossover.py: lanes faster at 16,
# even at 24, slower at 32).
LANES_MIN, LANES_MAX = 8, 20

if COMPILED and os.environ.get("LESSON_NUMBA", "") != "0":
    from numba import literally, njit, prange

    def _parallel(fn):
        return njit(cache=True, parallel=True)(fn)

else:  # plain Python: the same loop, one ray after another
    prange = range

    def literally(x):
        return x

    def _parallel(fn):
        return fn


def pack(groups, dtype):
    """(geom, info, meshes) of a scene's `_Group`s, in the groups' order, geometry in
    `dtype` and then float64 (a float32 scene's values, held exactly).

    A mesh is one row: geom holds its tree's root in the packed BVH, the offset
    of its faces in the packed per-face arrays, its extent, its number of faces
    and its sigma for `seams.silhouette`. `meshes` is the packed BVH (`bvh.pack`)
    flattened with each kept face's unit normal in `dtype`, its number as given
    and its seams (its triangle in the packed tree, its neighbours), mesh after
    mesh (`bvh.flatten`: (mesh_f, mesh_i, n_nodes, n_faces); dummies for none)."""
    rows, info, trees, normals, given, positions, neighbours = [], [], [], [], [], [], []
    faces = triangles = 0
    dt = np.dtype(dtype)
    for g in groups:
        kind = g.kind.engine_id
        method = METHOD_ID[kind][g.method]
        if kind == MESH:
            meshes = g.arrays(dt)[0]
            cols = np.zeros((len(meshes), 5))
            for j, mesh in enumerate(meshes):
                # Its tree's root, its faces' offset, its size for the spawn delta, its
                # faces, whether it has an inside (its seams' sigma).
                sigma, across = mesh.seams()
                cols[j] = len(trees), faces, float(dt.type(mesh.extent())), len(mesh), sigma
                tree = mesh.bvh(dt)
                trees.append(tree)
                normals.append(mesh.normals.astype(dt).astype(np.float64))
                given.append(mesh.face_index)
                at = np.empty(len(mesh), dtype=np.int64)
                at[tree.tri_face] = triangles + np.arange(len(mesh))
                positions.append(at)
                neighbours.append(across)
                faces += len(mesh)
                triangles += len(tree.tri_face)
        else:
            arrays = g.arrays(dt)
            cols = np.column_stack([a.reshape(len(g.index), -1) for a in arrays])
        rows.append(np.pad(cols.astype(np.float64), ((0, 0), (0, WIDTH - cols.shape[1]))))
        info += [(kind, method, int(j)) for j in g.index]
    geom = np.concatenate(rows) if rows else np.zeros((0, WIDTH))
    geom = np.ascontiguousarray(geom)
    if trees:
        tree, roots = _bvh.pack(trees)
        mesh_rows = geom[:, 0][np.array(info, dtype=np.int64).reshape(-1, 3)[:, 0] == MESH]
        geom[np.array(info, dtype=np.int64).reshape(-1, 3)[:, 0] == MESH, 0] = roots[
            mesh_rows.astype(np.int64)
        ]
        seams = np.concatenate(positions), np.concatenate(neighbours)
        meshes = _bvh.flatten(tree, np.concatenate(normals), np.concatenate(given), seams)
    else:  # never read: the loop meets no mesh
        meshes = (np.zeros(1), np.zeros(1, dtype=np.int64), 0, 0)
    return geom.ravel(), np.array(info, dtype=np.int64).ravel(), meshes


@jit
def _ahead(t, t_min):
    return t if t > t_min else INF


@jit
def _backing(px, py, pz, ox, oy, oz, extent, delta_f, f32):
    """`Scene._backing` for one ray: how far the "exclude" spawn backs the origin up
    from p, reached from o."""
    return _r(delta_f * max(max(_max3(px, py, pz), extent), _max3(ox, oy, oz)), f32)


@jit
def _spawn(spawn, px, py, pz, dx, dy, dz, vx, vy, vz, nx, ny, nz, ox, oy, oz,
           extent, delta_f, gamma, f32):  # fmt: skip
    """`Scene._spawn` for one ray: the origin of the next segment."""
    if spawn == T_MIN:
        return px, py, pz
    if spawn == EXCLUDE:
        delta = _backing(px, py, pz, ox, oy, oz, extent, delta_f, f32)
        return (
            _r(px - _r(delta * dx, f32), f32),
            _r(py - _r(delta * dy, f32), f32),
            _r(pz - _r(delta * dz, f32), f32),
        )
    bound = _r(_r(_max3(px, py, pz) + extent, f32) + _max3(ox, oy, oz), f32)
    error = _r(gamma * bound, f32)
    d = _r(error * _r(_r(abs(nx) + abs(ny), f32) + abs(nz), f32), f32)
    side = 1.0 if _dot(vx, vy, vz, nx, ny, nz, f32) > 0 else -1.0
    s = _r(side * d, f32)
    fx, fy, fz = _r(s * nx, f32), _r(s * ny, f32), _r(s * nz, f32)
    return (
        k.next_away(_r(px + fx, f32), fx, f32),
        k.next_away(_r(py + fy, f32), fy, f32),
        k.next_away(_r(pz + fz, f32), fz, f32),
    )


@jit
def trace_range(i0, i1, o, d, geom, info, glass, stride, ids, seed, spawn, t_min, extent,
                delta_f, gamma, max_bounces, keep_last, f32, points, dirs, hits, events, count,
                mesh_f, mesh_i, n_nodes, n_faces, faces, lanes_max):  # fmt: skip
    """Follow rays i0 to i1 - 1 of o, d (N, 3): ray i writes its events from row
    i * width of the outputs (width = 1 with keep_last, each event over the last,
    else max_bounces) and their number to count[i]. The meshes come flattened
    (`pack`, `bvh.flatten`), as the BVH's traversal reads them. The first segments
    go through `lanes` for up to lanes_max watertight triangles (`LANES_MAX`; 0: never).

    The index of object j for ray i is glass[i * stride + j] (NaN: a mirror;
    stride 0: one row for all). With seed >= 0 a glass event that is not total
    internal reflection reflects if `uniform(seed, ids[i], k)` < the Fresnel R
    (k the event's number on this ray, from 0), else refracts; seed < 0 always
    refracts. (A range of rays per call, not one: a call passes every array
    anew, which cost more than tracing a ray.)"""
    width = 1 if keep_last else max_bounces
    exclude = spawn == EXCLUDE
    widen = _bvh.WIDEN32 if f32 else _bvh.WIDEN
    stack = _bvh.new_stack()
    # Where the meshes' normals and their faces' numbers as given start.
    _, _, _, _, at_normals, _, _, at_given = _bvh.layout(n_nodes, n_faces)
    # Triangles share the reciprocals of the ray's direction (for their boxes) and its
    # frame (`triangle.ray_frame`): worked out once a segment, if the scene has any.
    # (And the robust spheres, for the wavefront below.)
    triangles, watertight, spheres = False, 0, 0
    for j in range(len(info) // 3):
        triangles = triangles or info[3 * j] == TRIANGLE
        watertight += info[3 * j] == TRIANGLE and info[3 * j + 1] == WATERTIGHT
        spheres += info[3 * j] == SPHERE and info[3 * j + 1] == k.S_ROBUST
    # The first segment's watertight tests, all the block's rays at a triangle at once
    # (`lanes`): compiled float64 only, for enough rays to fill the vector units, and
    # for few enough triangles that testing each in full beats the boxes' culling.
    lanes = COMPILED and 0 < watertight <= lanes_max and not f32 and i1 - i0 >= LANES_MIN
    if lanes:
        first, column = _lanes.watertight_first(o, d, i0, i1, geom, info)
    else:  # never read
        first, column = np.empty((0, 0)), np.empty(0, dtype=np.int64)
    # A block among mirror spheres goes bounce by bounce, in vector loops (`wavefront`);
    # the rays it flags are traced here after it.
    wave = (COMPILED and 0 < lanes_max and not f32 and i1 - i0 >= LANES_MIN and spawn != OFFSET
            and 0 < spheres == len(info) // 3
            and _wavefront.mirrors(glass, stride, i0, i1, info))  # fmt: skip
    if wave:
        redo = _wavefront.mirror_spheres(i0, i1, o, d, geom, info, spawn, t_min, extent, delta_f,
                                         max_bounces, keep_last, points, dirs, hits, events,
                                         count, faces)  # fmt: skip
    else:  # never read
        redo = np.empty(0, dtype=np.bool_)
    for i in range(i0, i1):
        if wave and not redo[i - i0]:
            continue
        ox, oy, oz = float(o[i, 0]), float(o[i, 1]), float(o[i, 2])
        dx, dy, dz = float(d[i, 0]), float(d[i, 1]), float(d[i, 2])
        at_glass, ray, base = i * stride, int(ids[i]), i * width
        last, inward, last_face = -1, False, -1
        # The last event's point p1 and the mesh rule's delta there (`kinds.left`:
        # `Left.after`), from how far the spawn backed up the origin of the segment that
        # reached p1 (0: the ray's own) and will back up the next one.
        p1x, p1y, p1z, rule, back = ox, oy, oz, 0.0, 0.0
        n_events = 0
        for _ in range(max_bounces):
            # Nearest hit, scanned in the scene's group order: the first of equal t wins.
            best, row, face, best_frame = INF, -1, -1, k.NO_FRAME
            # The triangles' ray frame, worked out at the first whose box the ray enters.
            framed, ev, vx, vy, vz, kz, swap, sx, sy, sz = (False, 0, 0.0, 0.0, 0.0, 0, False,
                                                            0.0, 0.0, 0.0)  # fmt: skip
            if triangles and not (lanes and n_events == 0):
                ix, iy, iz = _bvh._recip(dx), _bvh._recip(dy), _bvh._recip(dz)
            else:  # never read
                ix, iy, iz = 0.0, 0.0, 0.0
            for j in range(len(info) // 3):
                kind, method, obj = info[3 * j], info[3 * j + 1], info[3 * j + 2]
                g = WIDTH * j
                if kind == MESH:
                    # Its nearest face beyond t_min before the best so far (ties: the
                    # lower face; under "t_min" the face just left is met again at t ~ 0,
                    # and the one to find lies beyond it). Under "exclude", a mesh just
                    # left skips the face left and the neighbours through p1 that the ray
                    # leaves to the same side (see bvh_nearest). One call site: the
                    # compiled search is inlined here.
                    skip, dlt, off, side = -1, -1.0, 0, 0.0
                    n1x, n1y, n1z = 0.0, 0.0, 0.0
                    if exclude and obj == last:
                        skip, off = last_face, int(geom[g + 1])
                        c = at_normals + 3 * (off + last_face)
                        n1x, n1y, n1z = mesh_f[c], mesh_f[c + 1], mesh_f[c + 2]
                        side = _dot(dx, dy, dz, n1x, n1y, n1z, f32)
                        dlt = rule
                    t, f = _bvh.bvh_nearest(mesh_f, mesh_i, n_nodes, n_faces, method, ox, oy, oz,
                                            dx, dy, dz, best, skip, f32, int(geom[g]), dlt, off,
                                            p1x, p1y, p1z, side, t_min, stack, n1x, n1y,
                                            n1z)  # fmt: skip
                    if t < best:
                        best, row, face = t, j, f
                    continue
                frame = k.NO_FRAME
                if exclude and obj == last:
                    # Met again only where its kind says: a sphere left inwards at its far root.
                    t = INF
                    if kind == SPHERE and inward:
                        frame = k.sphere_frame(method, p1x, p1y, p1z, dx, dy, dz, geom[g],
                                               geom[g + 1], geom[g + 2], geom[g + 3], f32)  # fmt: skip
                        t = k.sphere_roots_in(method, frame, f32)[1]
                elif kind == TRIANGLE and lanes and n_events == 0 and column[j] >= 0:
                    t = _ahead(first[column[j], i - i0], t_min)
                elif kind == SPHERE:
                    t, frame = k.sphere_first(method, ox, oy, oz, dx, dy, dz, geom[g], geom[g + 1],
                                              geom[g + 2], geom[g + 3], t_min, f32)  # fmt: skip
                elif kind == TRIANGLE and method == WATERTIGHT and _bvh.triangle_box(
                    geom[g], geom[g + 1], geom[g + 2], geom[g + 3], geom[g + 4], geom[g + 5],
                    geom[g + 6], geom[g + 7], geom[g + 8], ox, oy, oz, ix, iy, iz, best * widen,
                    widen) == INF:  # fmt: skip
                    t = INF  # (its box missed: the watertight test would miss it too)
                elif kind == TRIANGLE:
                    if not framed:
                        ev, vx, vy, vz, kz, swap, sx, sy, sz = ray_frame(dx, dy, dz, f32)
                        framed = True
                    t = framed_tuv(
                        method,
                        ox,
                        oy,
                        oz,
                        ev,
                        vx,
                        vy,
                        vz,
                        kz,
                        swap,
                        sx,
                        sy,
                        sz,
                        geom[g],
                        geom[g + 1],
                        geom[g + 2],
                        geom[g + 3],
                        geom[g + 4],
                        geom[g + 5],
                        geom[g + 6],
                        geom[g + 7],
                        geom[g + 8],
                        f32,
                    )[0]
                    t = _ahead(t, t_min)
                else:  # a plane
                    t = k.plane_t(method, ox, oy, oz, dx, dy, dz, geom[g], geom[g + 1],
                                  geom[g + 2], geom[g + 3], geom[g + 4], geom[g + 5], f32)  # fmt: skip
                    t = _ahead(t, t_min)
                if t < best:
                    # A sphere's frame is kept for its hit point: worked out once.
                    best, row, best_frame = t, j, frame
            if row < 0:
                break
            kind, method, obj = info[3 * row], info[3 * row + 1], info[3 * row + 2]
            g = WIDTH * row
            if exclude and obj == last and kind != MESH:  # a sphere met again: from p1
                ox, oy, oz = p1x, p1y, p1z
            # Hit point and outward normal.
            if kind == SPHERE:
                px, py, pz, rx, ry, rz = k.sphere_surface_in(method, ox, oy, oz, dx, dy, dz, best,
                                                             geom[g], geom[g + 1], geom[g + 2],
                                                             best_frame, f32)  # fmt: skip
                mx, my, mz = k.unit(rx, ry, rz, f32)
            else:
                px = _r(ox + _r(best * dx, f32), f32)
                py = _r(oy + _r(best * dy, f32), f32)
                pz = _r(oz + _r(best * dz, f32), f32)
                if kind == MESH:
                    # On a seam of a closed mesh (sigma != 0), the face the ray meets from
                    # the side it comes from (tested here: the call's arrays cost their
                    # reference counts, as `first.first_range` measured).
                    if geom[g + 4] != 0:
                        near = rule if exclude and obj == last else -1.0
                        face = _seams.silhouette(mesh_f, mesh_i, n_nodes, n_faces,
                                                 int(geom[g + 1]), int(geom[g + 3]),
                                                 int(geom[g + 4]), method, face, best, ox, oy,
                                                 oz, dx, dy, dz, geom[g + 2], f32, p1x, p1y,
                                                 p1z, near)  # fmt: skip
                    c = at_normals + 3 * (int(geom[g + 1]) + face)
                    mx, my, mz = mesh_f[c], mesh_f[c + 1], mesh_f[c + 2]
                else:
                    c = g + (3 if kind == PLANE else 9)
                    mx, my, mz = geom[c], geom[c + 1], geom[c + 2]
            # Reflect off mirrors; refract into and out of glass.
            dn = _dot(dx, dy, dz, mx, my, mz, f32)
            nx, ny, nz = (-mx, -my, -mz) if dn > 0 else (mx, my, mz)
            index = glass[at_glass + obj]
            event = REFLECT
            if index == index:  # glass (NaN for a mirror)
                eta = _r(1 / index if dn < 0 else index, f32)
                vx, vy, vz, tir = k.snell(dx, dy, dz, nx, ny, nz, eta, f32)
                event = TIR if tir else REFRACT
                # Sampled splitting: reflect with probability R. The numbers depend only
                # on (seed, ray, event number), so neither threads nor chunks change them.
                if (
                    not tir
                    and seed >= 0
                    and k.uniform(seed, ray, n_events) < k.fresnel(abs(dn), eta)
                ):
                    event = REFLECT
                    vx, vy, vz = k.reflect(dx, dy, dz, nx, ny, nz, f32)
            else:
                vx, vy, vz = k.reflect(dx, dy, dz, nx, ny, nz, f32)
            at = base if keep_last else base + n_events
            points[at, 0], points[at, 1], points[at, 2] = px, py, pz
            dirs[at, 0], dirs[at, 1], dirs[at, 2] = vx, vy, vz
            hits[at], events[at] = obj, event
            faces[at] = mesh_i[at_given + int(geom[g + 1]) + face] if kind == MESH else -1
            last_face = face if kind == MESH else -1
            n_events += 1
            last, inward = obj, _dot(vx, vy, vz, mx, my, mz, f32) < 0
            if exclude:
                d1 = _backing(px, py, pz, ox, oy, oz, extent, delta_f, f32)
                rule = _r((2 * back + d1) / max(abs(dn), _seams.GRAZE), f32)
                back = d1
            p1x, p1y, p1z = px, py, pz
            ox, oy, oz = _spawn(spawn, px, py, pz, dx, dy, dz, vx, vy, vz, nx, ny, nz, ox, oy, oz,
                                extent, delta_f, gamma, f32)  # fmt: skip
            dx, dy, dz = vx, vy, vz
        count[i] = n_events


# Rays per call of trace_range in the parallel loop: enough that the call and the
# vector loops' arrays cost nothing per ray and the loops run long (exercise 4's 1e6
# first hits: 80 ns a ray with 64, 74 with 256; exercise 6's 1e5 rays through the
# wavefront, whose loops shorten as rays leave: about 12 % faster in blocks of 512
# than of 256), few enough that the threads share the rays evenly; for fewer rays,
# one block per 64 of them (the long paths traced again are few, and each may take
# 100 bounces).
BLOCK = 1024


@jit
def _block(n):
    """The rays per call of trace_range when tracing n rays."""
    return max(1, min(BLOCK, n // 64))


@_parallel
def _trace_rays(o, d, geom, info, glass, stride, ids, seed, spawn, t_min, extent, delta_f,
                gamma, max_bounces, keep_last, f32, points, dirs, hits, events, count, mesh_f,
                mesh_i, n_nodes, n_faces, faces, lanes_max, src):  # fmt: skip
    """`trace_range` over every ray of o, d (N, 3), blocks of rays in parallel; the
    arguments as there, the meshes' arrays packed (`pack`). Ray i's kept events
    (count[i], or at most 1 with keep_last) go to rows src[i] onwards of the
    outputs (N * width rows), packed within each block (see `_trace_block`)."""
    # f32 a constant of the compiled code: float64's is free of float32's roundings.
    literally(f32)
    n = len(o)
    block = _block(n)
    for b in prange((n + block - 1) // block):
        _trace_block(b * block, min(n, (b + 1) * block), o, d, geom, info, glass, stride, ids,
                     seed, spawn, t_min, extent, delta_f, gamma, max_bounces, keep_last, f32,
                     points, dirs, hits, events, count, mesh_f, mesh_i, n_nodes, n_faces,
                     faces, lanes_max, src)  # fmt: skip


@jit
def _trace_block(i0, i1, o, d, geom, info, glass, stride, ids, seed, spawn, t_min, extent,
                 delta_f, gamma, max_bounces, keep_last, f32, points, dirs, hits, events, count,
                 mesh_f, mesh_i, n_nodes, n_faces, faces, lanes_max, src):  # fmt: skip
    """Rays i0 to i1 - 1 traced into rows of their own (width a ray: 0.5 MB for 1024
    rays of exercise 6's first pass, 8 events each, which stay in the core's cache),
    then their kept events copied one after another to rows i0 * width onwards of
    the outputs, ray i's from src[i]. Traced straight into the outputs (N * width
    rows, 19 MB a chunk), the rows of padding went out to memory and came back
    for the gather into the answer (`ragged.gather`), which then took a quarter
    as long as the tracing; the packed rows are gathered in runs, 2-3 times faster."""
    n, width = i1 - i0, 1 if keep_last else max_bounces
    rows = n * width
    p, v = np.empty((rows, 3)), np.empty((rows, 3))
    h, e, f = np.empty(rows, np.int64), np.empty(rows, np.int8), np.empty(rows, np.int64)
    c = np.empty(n, np.int64)
    # The block's rays as rays 0 to n - 1 (views: C-contiguous, as the whole arrays,
    # so that trace_range is compiled once for both).
    trace_range(0, n, o[i0:i1], d[i0:i1], geom, info, glass[i0 * stride :], stride, ids[i0:i1],
                seed, spawn, t_min, extent, delta_f, gamma, max_bounces, keep_last, f32, p, v, h,
                e, c, mesh_f, mesh_i, n_nodes, n_faces, f, lanes_max)  # fmt: skip
    at = i0 * width
    for i in range(n):
        kept = min(c[i], width)
        count[i0 + i], src[i0 + i] = c[i], at
        copy_rows(points, dirs, hits, events, faces, at, p, v, h, e, f, i * width, kept)
        at += kept


@_bvh.jit_inline
def copy_rows(points, dirs, hits, events, faces, at, p, v, h, e, f, r, rows):
    """Rows r to r + rows - 1 of the event arrays p, v, h, e, f to rows `at` onwards of
    points, dirs, hits, events, faces (the points and directions (rows, 3)): row by
    row, for the few rows of a ray."""
    for x in range(rows):
        for c in range(3):
            points[at + x, c], dirs[at + x, c] = p[r + x, c], v[r + x, c]
        hits[at + x], events[at + x], faces[at + x] = h[r + x], e[r + x], f[r + x]


@_bvh.jit_inline
def copy_run(points, dirs, hits, events, faces, at, p, v, h, e, f, r, rows):
    """`copy_rows` in vector loops, for many rows (each loop's set-up costs more than a
    ray's few rows), the points and directions flat (3 per row). The indices made
    unsigned: a signed one is checked for wrapping round from the end at every
    element, and the loop is not vectorised."""
    for x in range(3 * rows):
        points[np.uint64(3 * at + x)] = p[np.uint64(3 * r + x)]
    for x in range(3 * rows):
        dirs[np.uint64(3 * at + x)] = v[np.uint64(3 * r + x)]
    for x in range(rows):
        hits[np.uint64(at + x)] = h[np.uint64(r + x)]
    for x in range(rows):
        events[np.uint64(at + x)] = e[np.uint64(r + x)]
    for x in range(rows):
        faces[np.uint64(at + x)] = f[np.uint64(r + x)]


# The entry points, one per dtype: f32 fixed inside compiled code (asked for
# with `literally` at each call from Python, it would cost milliseconds).
@jit
def _trace_rays64(o, d, geom, info, glass, stride, ids, seed, spawn, t_min, extent, delta_f,
                  gamma, max_bounces, keep_last, points, dirs, hits, events, count, mesh_f,
                  mesh_i, n_nodes, n_faces, faces, lanes_max, src):  # fmt: skip
    _trace_rays(o, d, geom, info, glass, stride, ids, seed, spawn, t_min, extent, delta_f,
                gamma, max_bounces, keep_last, False, points, dirs, hits, events, count,
                mesh_f, mesh_i, n_nodes, n_faces, faces, lanes_max, src)  # fmt: skip


@jit
def _trace_rays32(o, d, geom, info, glass, stride, ids, seed, spawn, t_min, extent, delta_f,
                  gamma, max_bounces, keep_last, points, dirs, hits, events, count, mesh_f,
                  mesh_i, n_nodes, n_faces, faces, lanes_max, src):  # fmt: skip
    _trace_rays(o, d, geom, info, glass, stride, ids, seed, spawn, t_min, extent, delta_f,
                gamma, max_bounces, keep_last, True, points, dirs, hits, events, count,
                mesh_f, mesh_i, n_nodes, n_faces, faces, lanes_max, src)  # fmt: skip


@jit
def _trace_one(ox, oy, oz, dx, dy, dz, glass, seed, max_bounces, xyz, ints, events, f32, geom,
               info, spawn, t_min, extent, delta_f, gamma, mesh_f, mesh_i, n_nodes,
               n_faces):  # fmt: skip
    literally(f32)
    # One ray: number 0 in the draws, `glass` its row of indices. Its outputs come
    # laid out for one copy of each array: xyz (2 + 2 rows, 3) holds p0 and v0 (the
    # ray's o and d), then the points, then the directions; ints (2 rows,) the hits,
    # then the faces; the k events' directions and faces are moved down at the end
    # to follow the points and the hits.
    rows = len(events)
    xyz[0, 0], xyz[0, 1], xyz[0, 2] = ox, oy, oz
    xyz[1, 0], xyz[1, 1], xyz[1, 2] = dx, dy, dz
    ids, count = np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
    # The range (0, 1), the stride (0) and keep_last (False) as values worked out at
    # run time: typed as the literals they are, they made numba compile trace_range
    # a second time for this caller (13 s cold), where the many-rays tracer's serves.
    # (Python ints and bools without numba, where numpy scalars would be slow. As
    # lanes_max, 0: one ray never goes through the lanes.)
    zero = rows - rows
    one, keep_last = zero + 1, zero > 0
    trace_range(zero, one, xyz[0:1], xyz[1:2], geom, info, glass, zero, ids, seed, spawn, t_min,
                extent, delta_f, gamma, max_bounces, keep_last, f32, xyz[2 : 2 + rows],
                xyz[2 + rows :], ints[:rows], events, count, mesh_f, mesh_i, n_nodes, n_faces,
                ints[rows:], zero)  # fmt: skip
    k = count[0]
    for e in range(k):  # (ascending: row 2 + k + e is never after 2 + rows + e, still unread)
        xyz[2 + k + e, 0], xyz[2 + k + e, 1] = xyz[2 + rows + e, 0], xyz[2 + rows + e, 1]
        xyz[2 + k + e, 2], ints[k + e] = xyz[2 + rows + e, 2], ints[rows + e]
    return k


@jit
def _trace_one64(ox, oy, oz, dx, dy, dz, glass, seed, max_bounces, xyz, ints, events, geom, info,
                 spawn, t_min, extent, delta_f, gamma, mesh_f, mesh_i, n_nodes,
                 n_faces):  # fmt: skip
    return _trace_one(ox, oy, oz, dx, dy, dz, glass, seed, max_bounces, xyz, ints, events,
                      False, geom, info, spawn, t_min, extent, delta_f, gamma, mesh_f, mesh_i,
                      n_nodes, n_faces)  # fmt: skip


@jit
def _trace_one32(ox, oy, oz, dx, dy, dz, glass, seed, max_bounces, xyz, ints, events, geom, info,
                 spawn, t_min, extent, delta_f, gamma, mesh_f, mesh_i, n_nodes,
                 n_faces):  # fmt: skip
    return _trace_one(ox, oy, oz, dx, dy, dz, glass, seed, max_bounces, xyz, ints, events,
                      True, geom, info, spawn, t_min, extent, delta_f, gamma, mesh_f, mesh_i,
                      n_nodes, n_faces)  # fmt: skip


def trace_rays(f32):
    """The compiled tracer of many rays for float32 (f32) or float64 rays."""
    return _trace_rays32 if f32 else _trace_rays64


def trace_one(f32):
    """The tracer of one ray (`trace_range` of it, from row 0) for float32 (f32) or float64.

    Called with the ray (ox, oy, oz, dx, dy, dz), its glass row, seed and max_bounces,
    its outputs, and last the packed scene (the same for every ray). The outputs:
    xyz (2 + 2 rows, 3) (p0 and v0, then the k points, then the k directions), ints
    (2 rows,) (the k hits, then the k faces) and events (rows,); it returns k."""
    return _trace_one32 if f32 else _trace_one64
