"""The compiled engine compiled ahead of a class: `python -m lesson compile`.

numba compiles each entry point of the engine the first time a process calls
it, and keeps the machine code on disk (`cache=True`). So only the very first
process after an install waits, at each entry point it reaches: on the course's
machine 20-28 s at its first `Scene.trace`, most of that again at a first float32 ray,
8-14 s at a first `trace_many` of each dtype and 13-16 s at a first `first_hits`,
8 s at a mesh in the numpy backend and 5-8 s at a mesh of 4096 faces or more (about
two minutes in all: 110 s with numba's cache empty, `NUMBA_CACHE_DIR=$(mktemp -d)
python -m lesson compile`), where a later process loads all of them in 1-2 s. `compile_all()` makes that
first process a command that an instructor runs once, after installing, as the
user the notebooks will run as (numba's cache sits beside the package's sources, or in
that user's cache folder where those cannot be written; NUMBA_CACHE_DIR
chooses another).

It traces tiny scenes that reach every entry point with each type it is
called with: one ray and many, float64 and float32, both backends (the numpy
backend calls the compiled mesh searches), a mesh large enough for the
compiled BVH build. tests/test_precompile.py runs the rest of the course's
kinds of call after it and checks that none needs anything more compiled.

    python -m lesson compile     # prints each step's time, and the cache's folder
"""

import time

import numpy as np

from .engine.triangle import COMPILED


def compile_all(say=None):
    """Compile (or load from numba's cache) every entry point of the engine:
    [(what, seconds)], each step told to `say(what, seconds)` as it ends.
    Nothing to do without numba (or with LESSON_NUMBA=0): []."""
    if not COMPILED:
        return []
    done = []
    for what, step in _steps():
        start = time.perf_counter()
        step()
        done.append((what, time.perf_counter() - start))
        if say is not None:
            say(*done[-1])
    return done


def cache_folder():
    """Where numba keeps the tracer's machine code (None without numba)."""
    if not COMPILED:
        return None
    from .engine.tracer import _trace_rays64

    return _trace_rays64.stats.cache_path


def _steps():
    from .. import Mesh, Plane, Scene, Sphere, Triangle
    from .engine.bvh import BUILD_COMPILED
    from .scene import SPAWN

    # Every kind, mirror and glass, and a mesh of one face (searched by brute force).
    octahedron = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])
    faces = [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [1, 0, 5], [2, 1, 5], [3, 2, 5], [0, 3, 5]]
    objects = [
        Plane([0, 0, -4], [0, 0, 1]),
        Sphere([3, 0, 0], 1),
        Sphere([-3, 0, 0], 1, glass=1.5),
        Triangle([0, 3, -1], [1, 3, 1], [-1, 3, 1]),
        Mesh(octahedron, faces, glass=1.5),
        Mesh(octahedron[:3] + [0, 0, 3], [[0, 1, 2]]),
    ]
    rng = np.random.default_rng(0)
    o, d = 6 * rng.normal(size=(32, 3)), rng.normal(size=(32, 3))
    d -= 0.2 * o
    # The last ray meets the glass octahedron at its lowest vertex: a seam, whose faces the
    # numpy backend hands to the compiled `seams.silhouette`.
    o[-1], d[-1] = [0.1, 0.05, -3.0], [-0.1, -0.05, 2.0]

    def rays(dtype):
        return o.astype(dtype), d.astype(dtype)

    def one_ray(dtype):
        def step():
            scene = Scene(objects, backend="numba")
            p0, v0 = rays(dtype)
            scene.trace(p0[0], v0[0], 10)

        return step

    def many_rays(dtype, backend="numba"):
        def step():
            p0, v0 = rays(dtype)
            for spawn in SPAWN:  # (under "t_min" the mesh searches take a t_min)
                scene = Scene(objects, backend=backend, spawn=spawn)
                scene.trace_many(p0, v0, 10)
                scene.trace_many(p0, v0, 10, keep="last", fresnel="sample", seed=1)
            scene.first_hits(p0, v0)

        return step

    def big_mesh():
        q = rng.uniform(-1, 1, size=(BUILD_COMPILED, 1, 3)) + 0.1 * rng.normal(
            size=(BUILD_COMPILED, 3, 3)
        )
        mesh = Mesh(q.reshape(-1, 3), np.arange(3 * BUILD_COMPILED).reshape(-1, 3))
        mesh.bvh(np.float64)

    return [
        ("one ray, float64", one_ray(np.float64)),
        ("one ray, float32", one_ray(np.float32)),
        ("many rays, float64", many_rays(np.float64)),
        ("many rays, float32", many_rays(np.float32)),
        ("meshes in the numpy backend, float64", many_rays(np.float64, "numpy")),
        ("meshes in the numpy backend, float32", many_rays(np.float32, "numpy")),
        (f"the BVH of a mesh of {BUILD_COMPILED} faces", big_mesh),
    ]
