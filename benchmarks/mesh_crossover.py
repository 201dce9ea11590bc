"""Where a mesh's BVH starts to pay: rays/s against face count, BVH vs brute force.

    PYTHONPATH=$PWD python benchmarks/mesh_crossover.py [--rays 2000]

Random triangle soups in the unit cube, rays from random points around it aimed
at a random point of a random face (so that each has a hit), watertight.
Prints, per face count, in Mrays/s: with numba, the compiled brute force and
BVH; without numba, the numpy chunked brute force and the BVH's searches run
as plain Python: the first hit (`bvh.nearest_many`) and the face at a known t
(`bvh.faces_at_many`, what the numpy backend asks for each hit). The plain
Python columns come from a child process with LESSON_NUMBA=0, so that the
search and the kernels it calls are all Python, as for a user without numba.
`lesson.tracer.kinds.mesh.BVH_MIN_FACES` (compiled) and `BVH_MIN_FACES_PYTHON`
(without numba) are set from this table.
"""

import argparse
import json
import os
import subprocess
import sys

import numpy as np
from _timing import best_of

from lesson.tracer.engine import bvh
from lesson.tracer.engine import triangle as scalar
from lesson.tracer.kinds.mesh import Mesh

WATERTIGHT = scalar.METHOD_IDS["watertight"]


def rate(fn, n, repeat=3):
    return n / best_of(repeat, fn) / 1e6


def soup(f, n):
    """f random faces and n rays aimed at them, the same in every process."""
    rng = np.random.default_rng(f)
    c = rng.uniform(-1, 1, size=(f, 1, 3))
    q = c + 0.3 * f ** (-1 / 3) * rng.normal(size=(f, 3, 3))
    o = rng.uniform(-2, 2, size=(n, 3))
    w = rng.dirichlet([1, 1, 1], size=n)  # a random point of a random face
    d = np.einsum("nk,nkc->nc", w, q[rng.integers(0, f, n)]) - o
    return o, d, q


def compiled_row(f, n):
    """The compiled brute force and BVH, first hit."""
    o, d, q = soup(f, n)
    q1, q2, q3 = (np.ascontiguousarray(q[:, k]) for k in range(3))
    tree = bvh.build(q1, q2, q3).flat
    tm, skip = np.full(n, np.inf), np.full(n, -1)
    return [
        rate(lambda: bvh.brute_many(q1, q2, q3, WATERTIGHT, o, d, tm, skip), n),
        rate(lambda: bvh.nearest_many(*tree, WATERTIGHT, o, d, tm, skip), n),
    ]


def python_row(f, n):
    """Without numba: numpy's brute force (first hit, all n rays: it works in
    chunks), and the BVH's first hit and face at t as Python (a twentieth of the
    rays, at least 50)."""
    assert not scalar.COMPILED, "run with LESSON_NUMBA=0"
    o, d, q = soup(f, n)
    mesh = Mesh(q.reshape(-1, 3), np.arange(3 * f).reshape(-1, 3))
    tm, skip = np.full(n, np.inf), np.full(n, -1)
    brute = rate(lambda: mesh._brute_numpy(o, d, "watertight", skip, tm), n)
    tree = mesh._flat(np.float64)
    m = max(50, n // 20)
    o, d, tm, skip = o[:m], d[:m], tm[:m], skip[:m]
    t = bvh.nearest_many(*tree, WATERTIGHT, o, d, tm, skip)[0]
    # Best of two: the first call of the Python kernels pays for warming up.
    return [
        brute,
        rate(lambda: bvh.nearest_many(*tree, WATERTIGHT, o, d, tm, skip), m, 2),
        rate(lambda: bvh.faces_at_many(*tree, WATERTIGHT, o, d, t), m, 2),
    ]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rays", type=int, default=2000)
    ap.add_argument("--faces", default="2,4,8,16,32,64,128,256,512,1024")
    ap.add_argument("--python-rows", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    faces = [int(x) for x in args.faces.split(",")]
    if args.python_rows:  # the child: its rows as JSON
        print(json.dumps([python_row(f, args.rays) for f in faces]))
        return
    if scalar.COMPILED:
        child = subprocess.run(
            [sys.executable, __file__, "--python-rows", "--rays", str(args.rays),
             "--faces", args.faces],  # fmt: skip
            env={**os.environ, "LESSON_NUMBA": "0"}, capture_output=True, text=True, check=True,
        )  # fmt: skip
        python_rows = json.loads(child.stdout)
    else:
        python_rows = [python_row(f, args.rays) for f in faces]
    print(f"numba: {scalar.COMPILED}; Mrays/s, {args.rays} rays aimed at random soups, watertight")
    head = ["nb brute", "nb bvh", "np brute", "py first", "py at t"]
    print(f"{'faces':>6} " + " ".join(f"{h:>9}" for h in head))
    for f, py in zip(faces, python_rows):
        row = (compiled_row(f, args.rays) if scalar.COMPILED else [np.nan, np.nan]) + py
        print(f"{f:>6} " + " ".join(f"{x:>9.4f}" for x in row))


if __name__ == "__main__":
    main()
