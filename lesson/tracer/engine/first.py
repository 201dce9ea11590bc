"""Each ray's nearest hit and nothing more, compiled: `Scene.first_hits`.

    first_rays(f32)(o, d, unit, geom, info, t_min, mesh_f, mesh_i, n_nodes, n_faces,
                    lanes_max, t, hit, face) -> the number of bad rays

writes, for ray i of o, d (N, 3; or one row of either, for every ray), the
t of its nearest hit beyond t_min (inf for none), the number of the object hit
(-1) and, for a mesh, the face hit as numbered when given (-1). With `unit` the
rays are first checked and their directions made unit (`rays.unit_columns`, the
bits of `Scene._rays`) as each block reads them, rather than in a pass of their
own that writes them out; it returns the number of bad rays (not finite, or a
zero direction), whose answers mean nothing: the caller reports them.

What it decides is what `tracer.trace_range` decides for a ray's first segment,
from the same packed scene (`tracer.pack`), by the same tests in the same order
(the first of equal t wins), but without the event: no hit point, no new
direction, no next origin. That is the question Embree's rtcIntersect answers,
and the one a camera asks first.

The search runs the other way round from `trace_range`'s: object after object,
each over all the rays of a block (the best t so far kept per ray, so a ray
ends up with the same object as one searched alone). The kind is then decided
once per object, not once per ray and object, and the watertight triangles, and the
faces of a small mesh (`LANES_MAX`), go through `lanes.t_column`: the block's rays at
a triangle in one vector loop, with the scalar test's bits.

>>> from lesson.tracer.engine.tracer import pack
>>> from lesson import Scene, Sphere
>>> geom, info, meshes = pack(Scene([Sphere([0, 0, 5], 1)])._groups, np.float64)
>>> t, hit, face = np.empty(2), np.empty(2, dtype=np.int64), np.empty(2, dtype=np.int64)
>>> o, d = np.zeros((2, 3)), np.array([[0.0, 0, 1], [1, 0, 0]])
>>> first_rays(False)(o, d, False, geom, info, 0.0, *meshes, 0, t, hit, face)
0
>>> t.tolist(), hit.tolist(), face.tolist()
([4.0, inf], [0, -1], [-1, -1])
"""

import numpy as np

from . import bvh as _bvh
from . import kernels as k
from . import lanes as _lanes
from . import rays as _rays
from . import seams as _seams
from .tracer import (
    LANES_MIN,
    MESH,
    PLANE,
    SPHERE,
    TRIANGLE,
    WATERTIGHT,
    WIDTH,
    _ahead,
    _parallel,
    literally,
    prange,
)
from .triangle import COMPILED, INF, framed_tuv, jit, ray_frame

# The lanes (`first_range`) test every watertight Triangle of a scene, and each watertight
# mesh of up to LANES_MAX faces face by face rather than through its tree: first hits on one
# thread, benchmarks/lanes_crossover.py --first-hits (Triangles, 2 to 96 of them: the lanes
# 1.7-3.4x faster than the one-ray tests) and --mesh (the lanes 2.0-3.0x faster at 4 to 16
# faces, 1.13-1.40x at 32 to 40, 0.92-0.99x at 48).
LANES_MAX = 40


@jit
def first_range(i0, i1, o_in, d_in, unit, geom, info, t_min, f32, mesh_f, mesh_i, n_nodes,
                n_faces, lanes_max, t, hit, face):  # fmt: skip
    """The nearest hits of rays i0 to i1 - 1 of o_in, d_in, written to t, hit and face
    (see the module), and the number of bad rays among them; meshes of up to lanes_max
    faces in the lanes (`LANES_MAX`; 0: no lanes)."""
    n, m = i1 - i0, len(info) // 3
    # The block's rays as columns (`lanes.t_column` reads them so), checked and made
    # unit if `unit` (`rays.unit_columns`): the caller's arrays are read once.
    rays = np.empty((9, n))
    bad = _rays.unit_columns(o_in, d_in, i0, rays, unit, f32)
    widen = _bvh.WIDEN32 if f32 else _bvh.WIDEN
    _, at_q1, at_q2, at_q3, _, _, at_face, at_given = _bvh.layout(n_nodes, n_faces)
    # Which objects the lanes test in full, every ray of the block at a triangle at once
    # (compiled float64, for enough rays; `LANES_MAX`): the watertight triangles, and each
    # watertight mesh of at most lanes_max faces (brute force, not its tree); none for 0.
    vector = COMPILED and not f32 and n >= LANES_MIN and lanes_max > 0
    full = np.zeros(m, dtype=np.bool_)
    other, meshes = False, False  # triangles tested one ray at a time; trees searched
    for j in range(m):
        kind, watertight_j = info[3 * j], info[3 * j + 1] == WATERTIGHT
        if kind == TRIANGLE:
            full[j] = vector and watertight_j
        elif kind == MESH:
            full[j] = vector and watertight_j and geom[WIDTH * j + 3] <= lanes_max
        other = other or (kind == TRIANGLE and not full[j])
        meshes = meshes or (kind == MESH and not full[j])
    if vector and np.any(full):
        lane_ints, lane_flag = _lanes.frame_columns(rays)  # (their frames in rays[6:9])
    else:  # never read
        lane_ints, lane_flag = np.empty((3, 0), dtype=np.int64), np.empty(0, dtype=np.bool_)
    column, q, best_j, face_j = np.empty(n), np.empty(9), np.empty(n), np.empty(n, np.int64)
    # Per ray, for the triangles tested one ray at a time: their frame (`ray_frame`) and
    # the reciprocals of d for their boxes, worked out for the block at the first of them.
    framed = False
    size = n if other else 0
    frames = np.empty((size, 9))
    ints = np.empty((size, 3), dtype=np.int64)
    stack = _bvh.new_stack() if meshes else np.empty(0)
    # The best t so far, the packed row hit and its face in the mesh's own order, per ray.
    best = np.full(n, INF)
    row = np.full(n, -1, dtype=np.int64)
    local = np.full(n, -1, dtype=np.int64)
    for j in range(m):
        kind, method = info[3 * j], info[3 * j + 1]
        g = WIDTH * j
        if full[j] and kind == TRIANGLE:
            _lanes.t_column(rays, lane_ints, lane_flag, geom[g : g + 9], column)
            for i in range(n):
                s = _ahead(column[i], t_min)
                if s < best[i]:
                    best[i], row[i] = s, j
            continue
        if full[j]:  # a small mesh: each face at once, the nearest beyond t_min before best,
            # ties to the lower face (as `bvh_nearest` finds it)
            best_j[:] = best
            face_j[:] = -1
            off = int(geom[g + 1])
            for tri in range(off, off + int(geom[g + 3])):
                for c in range(3):
                    q[c], q[3 + c] = mesh_f[at_q1 + 3 * tri + c], mesh_f[at_q2 + 3 * tri + c]
                    q[6 + c] = mesh_f[at_q3 + 3 * tri + c]
                _lanes.t_column(rays, lane_ints, lane_flag, q, column)
                f = mesh_i[at_face + tri]
                for i in range(n):
                    s, b = column[i], best_j[i]
                    if s > t_min and (s < b or (s == b and 0 <= face_j[i] and f < face_j[i])):
                        best_j[i], face_j[i] = s, f
            for i in range(n):
                if face_j[i] >= 0:
                    best[i], row[i], local[i] = best_j[i], j, face_j[i]
            continue
        if kind == TRIANGLE and not framed:
            for i in range(n):
                dx, dy, dz = rays[3, i], rays[4, i], rays[5, i]
                ev, vx, vy, vz, kz, swap, sx, sy, sz = ray_frame(dx, dy, dz, f32)
                frames[i, 0], frames[i, 1], frames[i, 2] = vx, vy, vz
                frames[i, 3], frames[i, 4], frames[i, 5] = sx, sy, sz
                frames[i, 6], frames[i, 7] = _bvh._recip(dx), _bvh._recip(dy)
                frames[i, 8] = _bvh._recip(dz)
                ints[i, 0], ints[i, 1], ints[i, 2] = ev, kz, swap
            framed = True
        for i in range(n):
            ox, oy, oz = rays[0, i], rays[1, i], rays[2, i]
            dx, dy, dz = rays[3, i], rays[4, i], rays[5, i]
            if kind == MESH:
                s, f = _bvh.bvh_nearest(mesh_f, mesh_i, n_nodes, n_faces, method, ox, oy, oz, dx,
                                        dy, dz, best[i], -1, f32, int(geom[g]), -1.0, 0, ox, oy,
                                        oz, 0.0, t_min, stack)  # fmt: skip
                if s < best[i]:
                    best[i], row[i], local[i] = s, j, f
                continue
            if kind == SPHERE:
                s = k.sphere_first(method, ox, oy, oz, dx, dy, dz, geom[g], geom[g + 1],
                                   geom[g + 2], geom[g + 3], t_min, f32)[0]  # fmt: skip
            elif kind == PLANE:
                s = _ahead(k.plane_t(method, ox, oy, oz, dx, dy, dz, geom[g], geom[g + 1],
                                     geom[g + 2], geom[g + 3], geom[g + 4], geom[g + 5],
                                     f32), t_min)  # fmt: skip
            elif method == WATERTIGHT and _bvh.triangle_box(
                geom[g], geom[g + 1], geom[g + 2], geom[g + 3], geom[g + 4], geom[g + 5],
                geom[g + 6], geom[g + 7], geom[g + 8], ox, oy, oz, frames[i, 6], frames[i, 7],
                frames[i, 8], best[i] * widen, widen) == INF:  # fmt: skip
                s = INF  # (its box missed: the watertight test would miss it too)
            else:
                s = framed_tuv(method, ox, oy, oz, ints[i, 0], frames[i, 0], frames[i, 1],
                               frames[i, 2], ints[i, 1], ints[i, 2] != 0, frames[i, 3],
                               frames[i, 4], frames[i, 5], geom[g], geom[g + 1], geom[g + 2],
                               geom[g + 3], geom[g + 4], geom[g + 5], geom[g + 6], geom[g + 7],
                               geom[g + 8], f32)[0]  # fmt: skip
                s = _ahead(s, t_min)
            if s < best[i]:
                best[i], row[i] = s, j
    for i in range(n):
        j = row[i]
        t[i0 + i] = best[i]
        hit[i0 + i] = info[3 * j + 2] if j >= 0 else -1
        if j >= 0 and info[3 * j] == MESH:
            g = WIDTH * j
            f = local[i]
            # On a seam of a closed mesh (sigma != 0), the face the ray meets from the
            # side it comes from (as traced). Tested here: a call that passes the arrays
            # costs their reference counts (soups of 2 and 16 faces, which have sigma 0:
            # 5 % of the first hits' time).
            if geom[g + 4] != 0:
                f = _seams.silhouette(mesh_f, mesh_i, n_nodes, n_faces, int(geom[g + 1]),
                                      int(geom[g + 3]), int(geom[g + 4]), info[3 * j + 1], f,
                                      best[i], rays[0, i], rays[1, i], rays[2, i],
                                      rays[3, i], rays[4, i], rays[5, i], geom[g + 2],
                                      f32)  # fmt: skip
            face[i0 + i] = mesh_i[at_given + int(geom[g + 1]) + f]
        else:
            face[i0 + i] = -1
    return bad


# Rays per call of first_range (its columns' length): exercise 4's first hits took
# 74 ns a ray in blocks of 256 (`tracer.BLOCK`'s measure when both were 256).
BLOCK = 256


@jit
def _first_block(n):
    """Rays per call of first_range: all of a block's rays cost alike (no paths of
    different lengths), so a few dozen blocks share them evenly among the threads."""
    return max(1, min(BLOCK, n // 64))


@_parallel
def _first_rays(o, d, unit, geom, info, t_min, f32, mesh_f, mesh_i, n_nodes, n_faces, lanes_max,
                t, hit, face):  # fmt: skip
    literally(f32)
    n = len(t)
    block = _first_block(n)
    bad = 0
    for b in prange((n + block - 1) // block):
        bad += first_range(b * block, min(n, (b + 1) * block), o, d, unit, geom, info, t_min,
                           f32, mesh_f, mesh_i, n_nodes, n_faces, lanes_max, t, hit,
                           face)  # fmt: skip
    return bad


# One entry point per dtype, f32 fixed inside compiled code (as engine.tracer's).
@jit
def _first_rays64(o, d, unit, geom, info, t_min, mesh_f, mesh_i, n_nodes, n_faces, lanes_max, t,
                  hit, face):  # fmt: skip
    return _first_rays(o, d, unit, geom, info, t_min, False, mesh_f, mesh_i, n_nodes, n_faces,
                       lanes_max, t, hit, face)  # fmt: skip


@jit
def _first_rays32(o, d, unit, geom, info, t_min, mesh_f, mesh_i, n_nodes, n_faces, lanes_max, t,
                  hit, face):  # fmt: skip
    return _first_rays(o, d, unit, geom, info, t_min, True, mesh_f, mesh_i, n_nodes, n_faces,
                       lanes_max, t, hit, face)  # fmt: skip


def first_rays(f32):
    """The compiled nearest-hit search of many rays for float32 (f32) or float64 rays."""
    return _first_rays32 if f32 else _first_rays64
