"""Ray trees: one ray followed down both branches at every glass surface.

At glass, Fresnel's equations split the light: the reflected branch carries R
of the power and the refracted one 1 - R (`lesson.reflectance.fresnel`, the
exact unpolarised reflectance); past the critical angle all of it reflects
(one branch, "tir"). A mirror reflects its `reflectivity` of the power and
absorbs the rest. A branch carrying less than `min_power`, or deeper than
`max_depth` events, is cut off and its power counted as `dropped`, so that

    tree.escaped.power.sum() + tree.dropped + tree.absorbed == 1

to rounding (each split rounds once; the sums are taken with math.fsum).

The tree grows breadth first: all live branches of one depth are stepped
together by the scene's numpy code (`Scene._step` for the nearest surface,
`Scene._bend` for the way on, `Scene._spawn` for leaving the surface), the
same geometry and spawn rule as `Scene.trace_many`, whatever the scene's
backend. Where it breaks: a scene of many glass objects can branch at every
event, so the number of segments grows with 1 / min_power and max_depth; more
than MAX_SEGMENTS is refused.
"""

import math
from dataclasses import dataclass

import numpy as np

from .. import _validate
from .._vec import max_abs
from ..numbers import fmt
from ..reflection import reflect_unit
from .events import EVENTS, REFLECT
from .events import fresnel_at as _fresnel
from .kinds.left import Left

# The event that began a segment: EVENTS, and "source" for the root.
SEGMENT_EVENTS = (*EVENTS, "source")
SOURCE = len(EVENTS)
# The most segments a tree may have (about 100 MB of arrays).
MAX_SEGMENTS = 1 << 20


@dataclass(frozen=True)
class Escaped:
    """The branches that left the scene: their `directions` (E, 3), the `power`
    (E,) each carries away, the `points` (E, 3) they left from (their last
    event, or p0) and their `segments` (E,), indices into the tree's arrays."""

    directions: np.ndarray
    power: np.ndarray
    points: np.ndarray
    segments: np.ndarray

    def __len__(self):
        return len(self.power)


@dataclass(frozen=True, repr=False)
class RayTree:
    """Every segment of a ray's tree, in breadth-first order (root first).

    Per segment: `start` (S, 3) and unit `direction` (S, 3), the `power` (S,)
    it carries, its `depth` (S,) (events before it), its `parent` (S,) (-1 for
    the root), the `event` (S,) that began it ("source", "reflect", "refract"
    or "tir"), the `end` (S, 3) where it met a surface (NaN if it escaped) and
    the object `hit` there (-1). `escaped` (`Escaped`) holds the branches that
    left the scene, `dropped` the power cut off by min_power or max_depth, and
    `absorbed` the power mirrors of reflectivity < 1 took.

    >>> from lesson import Scene, Sphere
    >>> tree = Scene([Sphere([0, 0, 0], 1, glass=1.5)]).trace_tree([0, 0, -5], [0, 0, 1])
    >>> tree.event[:4].tolist(), [round(float(p), 4) for p in tree.power[:4]]
    (['source', 'reflect', 'refract', 'reflect'], [1.0, 0.04, 0.96, 0.0384])
    """

    start: np.ndarray
    direction: np.ndarray
    power: np.ndarray
    depth: np.ndarray
    parent: np.ndarray
    event: np.ndarray
    end: np.ndarray
    hit: np.ndarray
    escaped: Escaped
    dropped: float
    absorbed: float

    def __len__(self):
        return len(self.power)

    def balance(self):
        """(escaped, dropped, absorbed, total): where the ray's unit power went."""
        escaped = math.fsum(self.escaped.power)
        return (
            escaped,
            self.dropped,
            self.absorbed,
            math.fsum([escaped, self.dropped, self.absorbed]),
        )

    def __repr__(self):
        escaped, dropped, absorbed, _ = self.balance()
        return (
            f"RayTree({len(self)} segments, {len(self.escaped)} escaped carrying "
            f"{fmt(escaped)}, dropped {fmt(dropped)}, absorbed {fmt(absorbed)})"
        )

    def table(self, digits=4):
        """The segments as a text table (segments and objects counted from 1), then
        the power balance; numbers to `digits` decimals."""
        rows = [
            f"{'#':>4} {'parent':>6} {'depth':>5}  {'event':<8} {'power':>{digits + 3}}  "
            f"{'start':<30} {'direction':<30} {'end':<30} object"
        ]
        for k in range(len(self)):
            parent = "-" if self.parent[k] < 0 else str(self.parent[k] + 1)
            end = "escaped" if self.hit[k] < 0 else fmt(self.end[k], digits)
            obj = "-" if self.hit[k] < 0 else str(self.hit[k] + 1)
            rows.append(
                f"{k + 1:>4} {parent:>6} {self.depth[k]:>5}  {self.event[k]:<8} "
                f"{fmt(self.power[k], digits):>{digits + 3}}  {fmt(self.start[k], digits):<30} "
                f"{fmt(self.direction[k], digits):<30} {end:<30} {obj}"
            )
        escaped, dropped, absorbed, total = (fmt(x, digits) for x in self.balance())
        rows.append(f"power: escaped {escaped} + dropped {dropped} + absorbed {absorbed} = {total}")
        return "\n".join(rows)


def grow(scene, p0, v0, glass, min_power, max_depth):
    """The `RayTree` of the ray p0, v0 (checked, v0 unit) in `scene`; `glass` the
    ray's row of indices (M + 1,) (see `lesson.tracer.scene`)."""
    parts = {name: [] for name in ("start", "direction", "power", "depth", "parent", "event")}

    def add(start, direction, power, depth, parent, event):
        for name, x in zip(parts, (start, direction, power, depth, parent, event)):
            parts[name].append(x)

    add(p0[None], v0[None], np.ones(1), np.zeros(1, int), np.full(1, -1), np.full(1, SOURCE))
    ends, escaped, dropped, absorbed = [], [], [], []
    # The live branches, one per segment being traced, as the tracer's state.
    seg, total = np.zeros(1, int), 1
    o, d, power = p0[None], v0[None], np.ones(1)
    left = Left.start(o)  # where each branch's last event was, and what it left
    exclude = scene.spawn == "exclude"
    backed = np.zeros(1, dtype=p0.dtype)  # how far each branch's origin was backed up
    for depth in range(max_depth + 1):
        hit, obj, o, point, n_out, face = scene._step(o, d, left)
        if not hit.all():
            escaped.append((seg[~hit], d[~hit], power[~hit], left.p1[~hit]))
            seg, d, power, backed = seg[hit], d[hit], power[hit], backed[hit]
        if not len(seg):
            break
        ends.append((seg, point, obj))
        index = glass[obj]
        v1, event, n, split = scene._bend(d, n_out, index)
        # The power of the branch each ray takes on (v1): a mirror's
        # reflectivity, all of it on TIR, 1 - R where glass refracts ...
        kept = power.copy()
        mirror = ~np.isfinite(index)
        kept[mirror] = power[mirror] * scene._reflectivity[obj[mirror]]
        absorbed.append(power[mirror] - kept[mirror])
        at = np.flatnonzero(split)
        _, R = _fresnel(d[at], n_out[at], index[at])
        kept[at] = power[at] * (1 - R)
        # ... and, where glass splits the light, the reflected branch with R.
        row = np.concatenate([np.arange(len(seg)), at])
        child_v = np.concatenate([v1, reflect_unit(d[at], n[at])])
        child_event = np.concatenate([event, np.full(len(at), REFLECT, dtype=event.dtype)])
        child_power = np.concatenate([kept, power[at] * R])
        if depth == max_depth:
            dropped.append(child_power)
            break
        small = child_power < min_power
        dropped.append(child_power[small])
        # Children next to each other, under their parents' order, reflected first.
        order = np.lexsort((child_event, row))
        order = order[~small[order]]
        if not len(order):
            break
        if total + len(order) > MAX_SEGMENTS:
            raise _validate.InputError(
                f"the ray tree grew past {MAX_SEGMENTS} segments: raise min_power "
                f"(got {min_power}) or lower max_depth (got {max_depth})"
            )
        row, child_v, power = row[order], child_v[order], child_power[order]
        add(point[row], child_v, power, np.full(len(row), depth + 1), seg[row], child_event[order])
        backing = scene._backing(point[row], max_abs(o[row])) if exclude else None
        left = Left.after(obj[row], face[row], o[row], d[row], point[row], n_out[row], child_v,
                          backed[row], backing)  # fmt: skip
        o = scene._spawn(point[row], d[row], child_v, n[row], left.o1)
        backed = backing if exclude else backed[row]
        d, seg = child_v, total + np.arange(len(row))
        total += len(row)
    fields = {name: np.concatenate(x) for name, x in parts.items()}
    end = np.full((total, 3), np.nan, dtype=p0.dtype)
    hits = np.full(total, -1)
    for s, point, obj in ends:
        end[s], hits[s] = point, obj
    gone = [np.concatenate(x) for x in zip(*escaped)] if escaped else [
        np.empty(0, int), np.empty((0, 3), p0.dtype), np.empty(0), np.empty((0, 3), p0.dtype)
    ]  # fmt: skip
    first = np.argsort(gone[0], kind="stable")
    segments, directions, carried, points = (x[first] for x in gone)
    return RayTree(
        fields["start"],
        fields["direction"],
        fields["power"],
        fields["depth"],
        fields["parent"],
        np.array(SEGMENT_EVENTS)[fields["event"]],
        end,
        hits,
        Escaped(directions, carried, points, segments),
        math.fsum(np.concatenate(dropped)) if dropped else 0.0,
        math.fsum(np.concatenate(absorbed)) if absorbed else 0.0,
    )
