"""Where the lanes stop paying: first hits among separate triangles, with and without them.

    PYTHONPATH=$PWD python benchmarks/lanes_crossover.py [--rays 40000] [--triangles 2,4,...]
                                                         [--mesh] [--first-hits]

A scene of f separate watertight `Triangle`s (random, in the unit cube, as
`peers.py`'s soups), rays from a sphere around it towards random points in it,
`trace_many(..., max_bounces=1)` on one thread. Each row times the same call
with the first segment's tests in vector code (`engine.lanes`: every triangle
tested in full for all of a block's rays) and without them (the one-ray path:
each triangle's box first, skipped when it lies behind the nearest hit so far),
by setting `engine.tracer.LANES_MAX` above f or to 0; the two must give the
same answers, bit for bit, before they are timed. Rounds alternate, best of
each. `LANES_MAX` is set from this table: the lanes for up to that many
watertight triangles in a scene.

`--first-hits` times `Scene.first_hits` instead, and `--mesh` the same
triangles as one `lesson.Mesh` through `first_hits`: every face in the lanes
(brute force) against the search of its tree, one ray at a time. `first_hits`
takes a mesh of up to `LANES_MAX` faces through the lanes.
"""

import argparse

import numba
import numpy as np
from _timing import best_of
from peers import soup, soup_rays

import lesson
from lesson.tracer.engine import tracer


def scene_and_rays(f, n, mesh=False):
    """f random triangles in the unit cube (as Triangles, or one Mesh) and n rays at them:
    `peers.py`'s soups."""
    o, d = soup_rays(n)
    tris = soup(f)
    if mesh:
        objects = [lesson.Mesh(tris.reshape(-1, 3), np.arange(3 * f).reshape(-1, 3))]
    else:
        objects = [lesson.Triangle(*t) for t in tris]
    return lesson.Scene(objects, backend="numba"), o, d


def with_lanes_max(value, fn):
    def run():
        kept, tracer.LANES_MAX = tracer.LANES_MAX, value
        try:
            return fn()
        finally:
            tracer.LANES_MAX = kept

    return run


def row(f, n, rounds, mesh=False, first=False):
    scene, o, d = scene_and_rays(f, n, mesh)
    if first or mesh:
        call = lambda: scene.first_hits(o, d)  # noqa: E731
        names = ("t", "hits", "faces")
    else:
        call = lambda: scene.trace_many(o, d, max_bounces=1)  # noqa: E731
        names = ("count", "flat_hits", "flat_points", "flat_directions")
    on, off = with_lanes_max(10**9, call), with_lanes_max(0, call)
    a, b = on(), off()
    for name in names:
        x, y = getattr(a, name), getattr(b, name)
        assert np.array_equal(x.view(np.uint8), y.view(np.uint8)), (f, name)
    hit = float(np.mean(a.hits >= 0)) if first or mesh else float(a.count.mean())
    times = {"lanes": [], "one ray at a time": []}
    for r in range(rounds):
        for name, fn in (("lanes", on), ("one ray at a time", off))[:: 1 if r % 2 else -1]:
            times[name].append(best_of(3, fn))
    t_on, t_off = min(times["lanes"]), min(times["one ray at a time"])
    return t_on / n * 1e9, t_off / n * 1e9, hit


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rays", type=int, default=40_000)
    parser.add_argument("--triangles", default="2,4,8,16,24,32,64")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--mesh", action="store_true", help="one Mesh, by first_hits")
    parser.add_argument("--first-hits", action="store_true", help="Scene.first_hits")
    args = parser.parse_args(argv)
    if not tracer.COMPILED:
        raise SystemExit("numba is not installed (or LESSON_NUMBA=0): the lanes are compiled code")
    numba.set_num_threads(1)
    sizes = [int(x) for x in args.triangles.split(",")]
    what = "one Mesh" if args.mesh else "Triangles"
    call = "first_hits" if args.mesh or args.first_hits else "trace_many(max_bounces=1)"
    print(
        f"first hits ({what}, {call}), {args.rays} rays, one thread; LANES_MAX = {tracer.LANES_MAX}"
    )
    print(f"{'triangles':>9} {'lanes ns/ray':>13} {'without ns/ray':>15} {'ratio':>6} {'hit':>5}")
    for f in sizes:
        t_on, t_off, hit = row(f, args.rays, args.rounds, args.mesh, args.first_hits)
        print(f"{f:>9} {t_on:>13.1f} {t_off:>15.1f} {t_off / t_on:>6.2f} {hit:>5.2f}")
    print("ratio: time without the lanes / with them (above 1: the lanes are faster)")


if __name__ == "__main__":
    main()
