"""Which face a ray meets where the faces of a closed mesh meet: the silhouette rule.

    silhouette(mesh_f, mesh_i, n_nodes, n_faces, off, count, sigma, method_id, face, t,
               ox, oy, oz, dx, dy, dz, extent, f32) -> face

A ray aimed at an edge or a vertex meets every face there at the same t, to
rounding, and a search keeps whichever rounds nearest (equal t: the lower
face). When the ray meets some of those faces from the front and others from
the back, it only grazes the solid: the edge or the vertex is on the solid's
silhouette as the ray sees it (a convex edge seen from outside, a concave one
from inside). Then the pick decides the path. The reflection off a face met
from the wrong side sends a ray into a closed mirror mesh, where it is trapped
(measured: 683 of 3549 rays aimed at the edges of a mirror cube from random
points around it, 220 of 2634 aimed at its corners), and a glass mesh's
refraction takes for an entry what is an exit. In exact arithmetic the ray
moved off the edge by any small amount meets first a face seen from the side
it comes from: from outside the solid, a face met from the front.

`silhouette` keeps the face the search found unless the faces around the hit
point p = o + t d (the faces whose planes pass within delta of p, reached from
it across edges, at most `FAN`) are met from both sides. Then the side the ray
comes from is that of the midpoint of its segment from o to p, which meets no
face (the winding number of the closed mesh about it), and the face kept is
the lowest one around p met from that side at the same t, to delta, if the
face found is not one. delta is `SEAM_ULPS` ulps of the largest |coordinate|
of p, o and the mesh, as the spawn's, over max(|cos|, `kinds.mesh.GRAZE`) of
the face found: a hit point strays along its face by up to eps |o| / |cos|. A
mesh that is not closed and consistently oriented has `sigma` = 0 and keeps
its faces as found (it has no inside); sigma = +1 for outward faces, -1 for
inward ones. A ray that has just left the mesh and meets a face through the
point it left keeps that face too: there the tracer's rule for such rays
(`bvh.bvh_nearest` with delta) has already chosen among the faces through the
point, and the midpoint would be taken from the backed-up origin, on the side
of the face just left that the ray came from (measured: rays aimed at a glass
prism's vertices were sent back through the face they had entered by, every
event to max_bounces).

The mesh's arrays are `bvh.flatten`'s with `seams`: after the faces' numbers
as given, each face's position among the tree's triangles (its vertices) and
its three neighbours across its sides q1q2, q2q3, q3q1, faces numbered from
`off` (the mesh's first in the packed per-face arrays), `count` of them.
Compiled by numba when numba is present, else plain Python.
"""

import math

import numpy as np

from . import bvh as _bvh
from .triangle import framed_tuv, jit, ray_frame

FAN = 32  # faces around a point looked at, at most (a vertex of valence 32)
SEAM_ULPS = 16
GRAZE = 2.0**-20  # as lesson.tracer.kinds.mesh.GRAZE (which imports this module)
_U = _bvh._U


@jit
def _plane_gap(mesh_f, at_q1, at_normals, pos, face, px, py, pz):
    """|(p - q1) . n| of face `face` (packed number) whose triangle is at `pos`."""
    c, a = at_normals + 3 * face, at_q1 + 3 * pos
    return abs((px - float(mesh_f[_U(a)])) * float(mesh_f[_U(c)])
               + (py - float(mesh_f[_U(a + 1)])) * float(mesh_f[_U(c + 1)])
               + (pz - float(mesh_f[_U(a + 2)])) * float(mesh_f[_U(c + 2)]))  # fmt: skip


@jit
def _facing(mesh_f, at_normals, face, dx, dy, dz):
    """d . n of face `face` (packed number)."""
    c = at_normals + 3 * face
    return (dx * float(mesh_f[_U(c)]) + dy * float(mesh_f[_U(c + 1)])
            + dz * float(mesh_f[_U(c + 2)]))  # fmt: skip


@jit
def winding(mesh_f, mesh_i, n_nodes, n_faces, off, count, x, y, z):
    """The winding number of the mesh's faces about the point (x, y, z): the sum of
    their solid angles over 4 pi, as `Mesh.winding` (each face's differences scaled by
    a power of two, exactly, to the order of 1: no overflow or underflow of the
    products of three lengths anywhere in the float range)."""
    _, at_q1, at_q2, at_q3, _, _, _, at_given = _bvh.layout(n_nodes, n_faces)
    at_pos = at_given + n_faces
    total = 0.0
    for f in range(off, off + count):
        i = int(mesh_i[_U(at_pos + f)])
        a1, a2, a3 = at_q1 + 3 * i, at_q2 + 3 * i, at_q3 + 3 * i
        ax, ay, az = (float(mesh_f[_U(a1)]) - x, float(mesh_f[_U(a1 + 1)]) - y,
                      float(mesh_f[_U(a1 + 2)]) - z)  # fmt: skip
        bx, by, bz = (float(mesh_f[_U(a2)]) - x, float(mesh_f[_U(a2 + 1)]) - y,
                      float(mesh_f[_U(a2 + 2)]) - z)  # fmt: skip
        cx, cy, cz = (float(mesh_f[_U(a3)]) - x, float(mesh_f[_U(a3 + 1)]) - y,
                      float(mesh_f[_U(a3 + 2)]) - z)  # fmt: skip
        big = max(abs(ax), abs(ay), abs(az), abs(bx), abs(by), abs(bz), abs(cx), abs(cy),
                  abs(cz))  # fmt: skip
        if big == 0:
            continue
        s = math.ldexp(1.0, -math.frexp(big)[1])
        ax, ay, az, bx, by, bz = ax * s, ay * s, az * s, bx * s, by * s, bz * s
        cx, cy, cz = cx * s, cy * s, cz * s
        la = math.sqrt(ax * ax + ay * ay + az * az)
        lb = math.sqrt(bx * bx + by * by + bz * bz)
        lc = math.sqrt(cx * cx + cy * cy + cz * cz)
        triple = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)
        den = (la * lb * lc + (ax * bx + ay * by + az * bz) * lc
               + (bx * cx + by * cy + bz * cz) * la + (cx * ax + cy * ay + cz * az) * lb)  # fmt: skip
        total += math.atan2(triple, den)
    return total / (2 * math.pi)


@jit
def silhouette(mesh_f, mesh_i, n_nodes, n_faces, off, count, sigma, method_id, face, t,
               ox, oy, oz, dx, dy, dz, extent, f32, p1x=0.0, p1y=0.0, p1z=0.0, near=-1.0):  # fmt: skip
    """The face (mesh-local number) that the ray o + t d meets at t: `face`, the one
    found, unless the faces around the hit point are met from both sides (see above).
    For a ray that has just left this mesh at p1, `near` (-1: none) is the delta of
    the search's rule for the faces through p1 (`bvh.bvh_nearest`): a face found
    whose plane passes that near p1 was chosen by that rule, and is kept."""
    if sigma == 0:
        return face
    _, at_q1, at_q2, at_q3, at_normals, _, _, at_given = _bvh.layout(n_nodes, n_faces)
    at_pos, at_nbr = at_given + n_faces, at_given + 2 * n_faces
    if near >= 0:
        pos = int(mesh_i[_U(at_pos + off + face)])
        if _plane_gap(mesh_f, at_q1, at_normals, pos, off + face, p1x, p1y, p1z) <= near:
            return face
    px, py, pz = ox + t * dx, oy + t * dy, oz + t * dz
    scale = max(abs(px), abs(py), abs(pz), abs(ox), abs(oy), abs(oz), extent)
    delta = SEAM_ULPS * (2.0**-23 if f32 else 2.0**-52) * scale
    s0 = _facing(mesh_f, at_normals, off + face, dx, dy, dz)
    if s0 == 0:
        return face
    delta /= max(abs(s0), GRAZE)  # (the hit point's stray along a face met grazing)
    # Most hits are inside a face, away from its neighbours' planes: a look at those
    # three first, before any room is made for the faces around p.
    near = False
    for e in range(3):
        g = int(mesh_i[_U(at_nbr + 3 * (off + face) + e)])
        pos = int(mesh_i[_U(at_pos + off + g)])
        near = near or _plane_gap(mesh_f, at_q1, at_normals, pos, off + g, px, py, pz) <= delta
    if not near:
        return face
    # The faces around p, from the face found across edges: those whose plane passes
    # within delta of p (at an edge its neighbour there, at a vertex the fan round it).
    fan = np.empty(FAN, dtype=np.int64)
    fan[0], size, head, mixed = face, 1, 0, False
    while head < size:
        c = fan[head]
        head += 1
        for e in range(3):
            g = int(mesh_i[_U(at_nbr + 3 * (off + c) + e)])
            if g < 0 or size == FAN:
                continue
            seen = False
            for j in range(size):
                seen = seen or fan[j] == g
            pos = int(mesh_i[_U(at_pos + off + g)])
            if seen or _plane_gap(mesh_f, at_q1, at_normals, pos, off + g, px, py, pz) > delta:
                continue
            fan[size] = g
            size += 1
            mixed = mixed or _facing(mesh_f, at_normals, off + g, dx, dy, dz) * s0 < 0
    if not mixed:
        return face
    # The side the ray comes from: its segment's midpoint, inside or out.
    w = winding(mesh_f, mesh_i, n_nodes, n_faces, off, count, (ox + px) / 2, (oy + py) / 2,
                (oz + pz) / 2)  # fmt: skip
    inside = abs(w) > 0.5
    if (sigma * s0 > 0) == inside:
        return face
    ev, vx, vy, vz, kz, swap, sx, sy, sz = ray_frame(dx, dy, dz, f32)
    reach = max(abs(dx), abs(dy), abs(dz))
    best = -1
    for j in range(1, size):
        g = fan[j]
        s = _facing(mesh_f, at_normals, off + g, dx, dy, dz)
        if s == 0 or (sigma * s > 0) != inside or (best >= 0 and g > best):
            continue
        i = int(mesh_i[_U(at_pos + off + g)])
        a1, a2, a3 = at_q1 + 3 * i, at_q2 + 3 * i, at_q3 + 3 * i
        t_g = framed_tuv(method_id, ox, oy, oz, ev, vx, vy, vz, kz, swap, sx, sy, sz,
                         float(mesh_f[_U(a1)]), float(mesh_f[_U(a1 + 1)]), float(mesh_f[_U(a1 + 2)]),
                         float(mesh_f[_U(a2)]), float(mesh_f[_U(a2 + 1)]), float(mesh_f[_U(a2 + 2)]),
                         float(mesh_f[_U(a3)]), float(mesh_f[_U(a3 + 1)]), float(mesh_f[_U(a3 + 2)]),
                         f32)[0]  # fmt: skip
        if abs(t_g - t) * reach <= delta:  # (t_g inf: a miss, never within delta)
            best = g
    return face if best < 0 else best
