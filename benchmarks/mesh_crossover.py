"""Where a mesh's BVH starts to pay: rays/s against face count, BVH vs brute force.

    PYTHONPATH=$PWD python benchmarks/mesh_crossover.py [--rays 2000]

Random triangle soups in the unit cube, random rays through it, first hit
only, watertight. Prints, per face count: the compiled (numba) brute force
and BVH, and without numba the numpy chunked brute force and the BVH run as
Python. `lesson.tracer.kinds.mesh.BVH_MIN_FACES` (compiled) and
`BVH_MIN_FACES_PYTHON` (numpy) are set from this table.
"""

import argparse

import numpy as np
from _timing import best_of

from lesson.tracer.engine import bvh
from lesson.tracer.engine import triangle as scalar
from lesson.tracer.kinds.mesh import Mesh


def rate(fn, n, repeat=3):
    return n / best_of(repeat, fn) / 1e6


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rays", type=int, default=2000)
    ap.add_argument("--faces", default="2,4,8,16,32,64,128,256,1024")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    n = args.rays
    o = rng.uniform(-2, 2, size=(n, 3))
    d = rng.uniform(-1, 1, size=(n, 3)) - 0.4 * o
    tm, skip = np.full(n, np.inf), np.full(n, -1)
    print(f"compiled: {scalar.COMPILED}; Mrays/s, {n} rays, first hit, watertight")
    print(f"{'faces':>6} {'nb brute':>9} {'nb bvh':>9} {'np brute':>9} {'py bvh':>9}")
    for f in (int(x) for x in args.faces.split(",")):
        c = rng.uniform(-1, 1, size=(f, 1, 3))
        q = c + 0.3 * f ** (-1 / 3) * rng.normal(size=(f, 3, 3))
        q1, q2, q3 = (np.ascontiguousarray(q[:, k]) for k in range(3))
        tree = bvh.build(q1, q2, q3)
        mesh = Mesh(q.reshape(-1, 3), np.arange(3 * f).reshape(-1, 3))
        row = [f]
        if scalar.COMPILED:
            row.append(rate(lambda: bvh.brute_many(q1, q2, q3, 2, o, d, tm, skip), n))  # noqa: B023
            row.append(rate(lambda: bvh.nearest_many(*tree.flat, 2, o, d, tm, skip), n))  # noqa: B023
            py = bvh.nearest_many.py_func
        else:
            row += [np.nan, np.nan]
            py = bvh.nearest_many
        row.append(rate(lambda: mesh._brute_numpy(o, d, "watertight", skip, tm), n))  # noqa: B023
        m = max(50, n // 20)
        # Best of two: the first call of the plain-Python kernels pays for warming up.
        row.append(rate(lambda: py(*tree.flat, 2, o[:m], d[:m], tm[:m], skip[:m]), m, 2))  # noqa: B023
        print(f"{row[0]:>6} " + " ".join(f"{x:>9.3f}" for x in row[1:]))


if __name__ == "__main__":
    main()
