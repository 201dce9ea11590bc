"""lesson against the tools a user would pick instead, on the same rays.

    python benchmarks/peers.py [--quick] [--rounds 5] [--out DIR] [--only lesson,embree,...]

Implementations (each one thread unless said):

- lesson: every backend this checkout has (`Scene(..., backend="numpy")`,
  `"numba"`, found by looking at `Scene`'s signature and trying it), numba at
  `numba.set_num_threads(1)`, plus the numba backend at 2 threads on the
  large workloads;
- Embree 4 through embreex (float32, triangles only): `scene.run(..., output=1)`;
- Mitsuba 3 (float32): `scalar_rgb` for one ray, `llvm_ad_rgb` for arrays of
  rays, with `drjit.set_thread_count(1)`;
- a plain Python loop (Moller-Trumbore in Python floats) for exercise 4's one ray.

Workloads: exercise 4's one ray, its whole path (time per path); the
exercise-4 scene, first hits of 1e2 ... 1e6 rays (the 1e6 point is the table's
row; the rest is the cost growth in rays); exercise 6 (three mirror spheres),
1e5 rays, every bounce; random triangle soups of 2 ... 1e4 triangles, first
hits (the cost growth in triangles). lesson uses `lesson.Mesh` for the soups
when it exists, else a Scene of Triangles traced in chunks so that memory stays
bounded (brute force holds rays x triangles at once).

Fair play: the same rays for everyone (converted to float32 inside the timed
call for the float32 peers: a user pays that too); hit decisions compared
before speeds (rays hit by one and missed by the other, printed). A float32
peer sees the rays and the scene rounded to float32, which moves a ray grazing
an edge to the other side of it: each disagreeing ray is traced again by
lesson on those rounded inputs, and if lesson then decides as the peer did the
disagreement is "explained_by_float32". More than 0.01 % of the rays
disagreeing otherwise is a failed check, printed as FAILED. Rounds are
interleaved, the order reversed each round, the median kept. A peer that is missing (not installed, or Mitsuba's llvm variant without
libLLVM) is a "not installed" column. Ratios are lesson's rate / the peer's
rate: above 1 lesson is faster. Compare ratios within one run; this machine is
shared and its absolute times wander.

The peak memory of `trace_many` (exercise 6, 1e6 rays, 10 bounces) is measured
in a subprocess per backend: the peak resident size after tracing (VmHWM, Linux's
ru_maxrss of this process alone) minus the same after the imports, the scene,
the rays and a warm-up call.

`--out DIR` writes peers.json (every raw number) and peers.png (log-log cost
growth, with matplotlib). `--quick`: fewer rays and rounds (well under a
minute). The numbers belong here, never in a timed test.

numpy's huge pages are off here (NUMPY_MADVISE_HUGEPAGE=0 unless set): where
transparent huge pages are "madvise" with direct compaction, as on the
machine these figures were taken on, a fault in a fresh 2 MiB page of a large
numpy array stalled for up to 0.3 s at random, most with two threads faulting
at once; that noise was larger than the differences measured. It applies to
every implementation's numpy arrays (the rays, the float32 copies, lesson's
answers); `NUMPY_MADVISE_HUGEPAGE=1 python benchmarks/peers.py` keeps them.
"""

import argparse
import inspect
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from importlib.resources import files

os.environ.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")  # before numpy: see the docstring

import numpy as np  # noqa: E402

FAMILIES = ("lesson", "embree", "mitsuba", "python")
MAX_BOUNCES = 100  # exercise 4 and 6's own limit
FAIL_FRACTION = 1e-4  # more hit decisions than this disagreeing: a failed check
EMBREE_EPS = 1e-5  # Embree's bounce loop: the new origin is moved this far along v1
PAIRS = 2**19  # lesson without Mesh: rays x triangles per trace_many call on soups


# ============================ sizes ============================ #


def sizes(args):
    if args.smoke:  # the test: a few seconds, every code path
        return dict(
            rounds=1, one_ray_calls=5, ray_counts=[100, 1000], spheres_rays=300,
            soups=[2, 16], soup_rays=(200, 100, 2e3), memory_rays=1000,
        )  # fmt: skip
    if args.quick:
        return dict(
            rounds=args.rounds or 3, one_ray_calls=50, ray_counts=[100, 1000, 10_000, 100_000],
            spheres_rays=10_000, soups=[2, 16, 128, 1024], soup_rays=(5000, 1000, 1e6),
            memory_rays=100_000,
        )  # fmt: skip
    return dict(
        rounds=args.rounds or 5, one_ray_calls=200,
        ray_counts=[100, 1000, 10_000, 100_000, 1_000_000], spheres_rays=100_000,
        soups=[2, 16, 128, 1024, 10_000], soup_rays=(100_000, 1000, 1e7),
        memory_rays=1_000_000,
    )  # fmt: skip


def soup_ray_count(f, most, least, pairs):
    """Fewer rays for bigger soups, so that brute force finishes: about `pairs` ray-triangle pairs."""
    return int(min(most, max(least, pairs / f)))


# ============================ scenes and rays ============================ #


def exercise(name):
    """A scene file's geometry as plain data: (triangles (F, 3, 3), spheres [(c, r)], p0, v0)."""
    data = json.loads((files("lesson") / "examples" / name).read_text())
    tris = [(o["q1"], o["q2"], o["q3"]) for o in data["objects"] if o["type"] == "triangle"]
    spheres = [(o["center"], o["r"]) for o in data["objects"] if o["type"] == "sphere"]
    ray = data["ray"]
    return np.array(tris, float).reshape(-1, 3, 3), spheres, ray["p0"], ray["v0"]


def exercise4_rays(n, seed=4):
    """Rays about exercise 4's: origins scattered round p0, directions round v0 (half hit)."""
    _, _, p0, v0 = exercise("exercise4.json")
    rng = np.random.default_rng(seed)
    v0 = np.asarray(v0, float) / np.linalg.norm(v0)
    o = np.asarray(p0, float) + 0.5 * rng.standard_normal((n, 3))
    d = v0 + 0.2 * rng.standard_normal((n, 3))
    return o, d / np.linalg.norm(d, axis=1)[:, None]


def exercise6_rays(n, seed=6):
    """Exercise 6's bundle: its p0, directions round its v0 (as benchmarks/trace_bench.py)."""
    _, _, p0, v0 = exercise("exercise6.json")
    rng = np.random.default_rng(seed)
    v0 = np.asarray(v0, float) / np.linalg.norm(v0)
    d = v0 + 0.05 * rng.standard_normal((n, 3))
    return np.tile(np.asarray(p0, float), (n, 1)), d / np.linalg.norm(d, axis=1)[:, None]


def soup(f, seed=0):
    """f random triangles in the unit cube, edges ~ 1/sqrt(f) (the total area stays put)."""
    rng = np.random.default_rng(seed + f)
    centers = rng.random((f, 1, 3))
    return centers + (0.7 / math.sqrt(f)) * rng.standard_normal((f, 3, 3))


def soup_rays(n, seed=1):
    """From a sphere of radius 2 about the cube's centre towards random points in it."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, 3))
    o = 0.5 + 2 * u / np.linalg.norm(u, axis=1)[:, None]
    d = rng.random((n, 3)) - o
    return o, d / np.linalg.norm(d, axis=1)[:, None]


# ============================ lesson ============================ #


def lesson_backends():
    """The backends this checkout's Scene offers: ([names], {name: reason it failed})."""
    import lesson

    if "backend" not in inspect.signature(lesson.Scene).parameters:
        return [None], {}  # today's Scene: numpy, no keyword
    found, failed = [], {}
    for b in ("numpy", "numba"):
        try:
            scene = lesson.Scene([lesson.Sphere([0, 0, 0], 1)], backend=b)
            scene.trace([0, 0, 3], [0, 0, -1])
            scene.trace_many(np.array([[0.0, 0, 3]]), np.array([[0.0, 0, -1]]), max_bounces=1)
            found.append(b)
        except Exception as e:  # numba missing, or the backend broken: a column saying so
            failed[b] = f"{type(e).__name__}: {e}"[:80]
    return found, failed


def sci(n):
    """1000000 -> "1e6", 20000 -> "2e4"."""
    m, e = f"{n:.0e}".split("e")
    return f"{m}e{int(e)}"


def label(backend):
    return f"lesson {backend or 'numpy'}"


def lesson_scene(objects, backend):
    import lesson

    kw = {} if backend is None else {"backend": backend}
    return lesson.Scene(objects, **kw)


def lesson_triangles(tris):
    import lesson

    return [lesson.Triangle(*q) for q in tris.tolist()]


def lesson_spheres(spheres):
    import lesson

    return [lesson.Sphere(c, r) for c, r in spheres]


def set_numba_threads(k):
    import numba

    numba.set_num_threads(k)


def with_threads(fn, k):
    def run(*a):
        set_numba_threads(k)
        try:
            return fn(*a)
        finally:
            set_numba_threads(1)

    return run


def lesson_first_hit_fn(tris, backend, n_rays, soup=False):
    """lesson's first-hit call on the triangles: one lesson.Mesh for a soup when lesson
    has it, else a Scene of Triangles (a soup traced in chunks of PAIRS ray-triangle pairs,
    as brute force holds rays x triangles at once)."""
    import lesson

    if soup and hasattr(lesson, "Mesh"):
        verts = tris.reshape(-1, 3)
        faces = np.arange(len(verts)).reshape(-1, 3)
        return lesson_first_hit(lesson_scene([lesson.Mesh(verts, faces)], backend))
    one = lesson_first_hit(lesson_scene(lesson_triangles(tris), backend))
    if not soup or len(tris) * n_rays <= PAIRS:
        return one
    chunk = max(1, PAIRS // len(tris))

    def run(o, d):
        return np.concatenate(
            [one(o[i : i + chunk], d[i : i + chunk]) for i in range(0, len(o), chunk)]
        )

    return run


def lesson_first_hit(scene):
    """Which rays hit: `Scene.first_hits` (t, object and face, as Embree's call gives),
    or where a version of lesson has none, the first event of `trace_many`."""
    if hasattr(scene, "first_hits"):
        return lambda o, d: scene.first_hits(o, d).hits >= 0
    return lambda o, d: scene.trace_many(o, d, max_bounces=1).count > 0


# ============================ Embree ============================ #


def embree_scene(tris):
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    scene = rtcore_scene.EmbreeScene()
    f = len(tris)
    TriangleMesh(
        scene=scene,
        vertices=np.ascontiguousarray(tris.reshape(-1, 3), dtype=np.float32),
        indices=np.arange(3 * f, dtype=np.int32).reshape(f, 3),
    )
    return scene


def embree_first_hit(scene):
    def run(o, d):
        res = scene.run(o.astype(np.float32), d.astype(np.float32), output=1)
        return res["primID"] >= 0

    return run


def embree_path(scene, p0, v0):
    """Exercise 4's bounce loop: one run(..., output=1) per segment, an epsilon offset."""
    o = np.array([p0], np.float32)
    d = np.array([v0], np.float64)
    d = (d / np.linalg.norm(d)).astype(np.float32)
    points, prims = [], []
    for _ in range(MAX_BOUNCES):
        res = scene.run(o, d, output=1)
        prim = int(res["primID"][0])
        if prim < 0:
            break
        p = o + res["tfar"][0] * d
        n = res["Ng"][0] / np.linalg.norm(res["Ng"][0])
        d = d - 2 * np.dot(d[0], n) * n
        o = (p + EMBREE_EPS * d).astype(np.float32)
        d = d.astype(np.float32)
        points.append(p[0])
        prims.append(prim)
    return np.array(points), prims


# ============================ Mitsuba ============================ #


def mitsuba_setup():
    """(mitsuba, drjit, {variant: None or why it does not run}), one thread."""
    import drjit as dr
    import mitsuba as mi

    dr.set_thread_count(1)
    status = {}
    for variant in ("scalar_rgb", "llvm_ad_rgb"):
        try:
            mi.set_variant(variant)
            scene = mi.load_dict({"type": "scene", "s": {"type": "sphere"}})
            ray = mi.Ray3f(mi.Point3f(0, 0, 3), mi.Vector3f(0, 0, -1))
            dr.eval(scene.ray_intersect(ray).t)
            status[variant] = None
        except Exception as e:  # no libLLVM: the llvm variant refuses
            status[variant] = f"{type(e).__name__}: {e}".splitlines()[0][:80]
    return mi, dr, status


def mitsuba_mesh_scene(mi, variant, tris):
    mi.set_variant(variant)
    f = len(tris)
    mesh = mi.Mesh("soup", vertex_count=3 * f, face_count=f)
    params = mi.traverse(mesh)
    verts = np.ascontiguousarray(tris.reshape(-1), dtype=np.float32)
    params["vertex_positions"] = type(params["vertex_positions"])(verts)
    params["faces"] = type(params["faces"])(np.arange(3 * f, dtype=np.uint32))
    params.update()
    return mi.load_dict({"type": "scene", "mesh": mesh})


def mitsuba_sphere_scene(mi, spheres):
    mi.set_variant("llvm_ad_rgb")
    d = {"type": "scene"}
    for k, (c, r) in enumerate(spheres):
        d[f"s{k}"] = {"type": "sphere", "center": list(map(float, c)), "radius": float(r)}
    return mi.load_dict(d)


def mitsuba_rays(mi, o, d):
    def col(a, i):
        return mi.Float(np.ascontiguousarray(a[:, i], dtype=np.float32))

    return mi.Ray3f(
        mi.Point3f(col(o, 0), col(o, 1), col(o, 2)), mi.Vector3f(col(d, 0), col(d, 1), col(d, 2))
    )


def mitsuba_first_hit(mi, dr, scene):
    def run(o, d):
        mi.set_variant("llvm_ad_rgb")
        si = scene.ray_intersect(mitsuba_rays(mi, o, d))
        dr.eval(si.t, si.n, si.prim_index)
        t = si.t.numpy()
        si.n.numpy(), si.prim_index.numpy()
        return np.isfinite(t)

    return run


def mitsuba_every_bounce(mi, dr, scene):
    """A wavefront: intersect, reflect, spawn_ray, keep the rays that hit; bounces per ray."""

    def run(o, d):
        mi.set_variant("llvm_ad_rgb")
        ray = mitsuba_rays(mi, o, d)
        ids = dr.arange(mi.UInt32, len(o))
        count = dr.zeros(mi.UInt32, len(o))
        for _ in range(MAX_BOUNCES):
            si = scene.ray_intersect(ray)
            keep = dr.compress(si.is_valid())
            if dr.width(keep) == 0:
                break
            n = si.n
            v1 = ray.d - 2 * dr.dot(ray.d, n) * n
            ray = dr.gather(mi.Ray3f, si.spawn_ray(v1), keep)
            ids = dr.gather(mi.UInt32, ids, keep)
            dr.scatter_add(count, mi.UInt32(1), ids)
            dr.eval(ray, ids, count)
        return count.numpy().astype(int)

    return run


def mitsuba_path(mi, dr, scene, p0, v0):
    """Exercise 4 in scalar_rgb: ray_intersect + spawn_ray per bounce."""
    ray = mi.Ray3f(mi.Point3f(*map(float, p0)), dr.normalize(mi.Vector3f(*map(float, v0))))
    points, prims = [], []
    for _ in range(MAX_BOUNCES):
        si = scene.ray_intersect(ray)
        if not si.is_valid():
            break
        n = si.n
        points.append(si.p)
        prims.append(si.prim_index)
        ray = si.spawn_ray(ray.d - 2 * dr.dot(ray.d, n) * n)
    return np.array([[p[0], p[1], p[2]] for p in points]), [int(k) for k in prims]


# ============================ plain Python ============================ #


def python_path(tris, p0, v0):
    """Exercise 4 in Python floats: Moller-Trumbore over every triangle, the one just left skipped."""
    tris = [[tuple(map(float, q)) for q in t] for t in tris]
    normals = []
    for a, b, c in tris:
        e1 = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
        e2 = (c[0] - a[0], c[1] - a[1], c[2] - a[2])
        n = (
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        )
        ln = math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
        normals.append((a, e1, e2, (n[0] / ln, n[1] / ln, n[2] / ln)))
    ox, oy, oz = map(float, p0)
    ln = math.sqrt(sum(float(x) ** 2 for x in v0))
    dx, dy, dz = (float(x) / ln for x in v0)
    last, points, prims = -1, [], []
    for _ in range(MAX_BOUNCES):
        best, k_best = math.inf, -1
        for k, (a, e1, e2, _n) in enumerate(normals):
            if k == last:
                continue
            px, py, pz = dy * e2[2] - dz * e2[1], dz * e2[0] - dx * e2[2], dx * e2[1] - dy * e2[0]
            det = e1[0] * px + e1[1] * py + e1[2] * pz
            if det == 0.0:
                continue
            inv = 1.0 / det
            sx, sy, sz = ox - a[0], oy - a[1], oz - a[2]
            u = (sx * px + sy * py + sz * pz) * inv
            if u < 0.0 or u > 1.0:
                continue
            qx, qy, qz = sy * e1[2] - sz * e1[1], sz * e1[0] - sx * e1[2], sx * e1[1] - sy * e1[0]
            v = (dx * qx + dy * qy + dz * qz) * inv
            if v < 0.0 or u + v > 1.0:
                continue
            t = (e2[0] * qx + e2[1] * qy + e2[2] * qz) * inv
            if 0.0 < t < best:
                best, k_best = t, k
        if k_best < 0:
            break
        ox, oy, oz = ox + best * dx, oy + best * dy, oz + best * dz
        nx, ny, nz = normals[k_best][3]
        dn = 2 * (dx * nx + dy * ny + dz * nz)
        dx, dy, dz = dx - dn * nx, dy - dn * ny, dz - dn * nz
        last = k_best
        points.append((ox, oy, oz))
        prims.append(k_best)
    return np.array(points), prims


# ============================ timing ============================ #


def interleaved(impls, rounds, calls=1, args=()):
    """{name: median seconds per call fn(*args)}, {name: [each round]}: rounds alternate in order."""
    names = list(impls)
    times = {name: [] for name in names}
    for r in range(rounds):
        for name in names if r % 2 == 0 else names[::-1]:
            fn = impls[name]
            start = time.perf_counter()
            for _ in range(calls):
                fn(*args)
            times[name].append((time.perf_counter() - start) / calls)
    return {name: statistics.median(ts) for name, ts in times.items()}, times


def agreement(ref, other):
    """Hit decisions of lesson (ref) and a peer (other), boolean arrays of the same rays."""
    only_ref = int(np.sum(ref & ~other))
    only_other = int(np.sum(~ref & other))
    n = len(ref)
    return {
        "rays": n,
        "hit_by_lesson_only": only_ref,
        "hit_by_peer_only": only_other,
        "ok": (only_ref + only_other) <= FAIL_FRACTION * n,
    }


def agreement_text(name, peer, a):
    beyond = " beyond float32 rounding" if "explained_by_float32" in a else ""
    verdict = "ok" if a["ok"] else f"FAILED (more than {FAIL_FRACTION:.2%} disagree{beyond})"
    extra = "".join(f", {k} {v}" for k, v in a.items() if k not in _AGREE_KEYS)
    return (
        f"    agree {name} vs {peer}: {a['rays']} rays, hit by {name} only {a['hit_by_lesson_only']}, "
        f"by {peer} only {a['hit_by_peer_only']}{extra}: {verdict}"
    )


_AGREE_KEYS = ("rays", "hit_by_lesson_only", "hit_by_peer_only", "ok")


# ============================ the benchmark ============================ #


class Bench:
    def __init__(self, args):
        self.args = args
        self.size = sizes(args)
        self.only = set(args.only.split(",")) if args.only else set(FAMILIES)
        unknown = self.only - set(FAMILIES)
        if unknown:
            raise SystemExit(f"--only: unknown {sorted(unknown)}; choose from {FAMILIES}")
        self.results = {"machine": machine(), "sizes": self.size, "workloads": {}}
        self.missing = {}  # column -> why it has no numbers
        self.rows = []  # (workload, unit, {column: value})
        self.failed_checks = []

        self.backends, failed = lesson_backends() if "lesson" in self.only else ([], {})
        for b, why in failed.items():
            self.missing[label(b)] = why
        self.numba = "numba" in self.backends
        if self.numba:
            set_numba_threads(1)

        self.embree = False
        if "embree" in self.only:
            try:
                import embreex  # noqa: F401

                self.embree = True
            except ImportError:
                self.missing["Embree"] = "not installed (pip install embreex)"

        self.mi = self.dr = None
        self.mitsuba = {}
        if "mitsuba" in self.only:
            try:
                self.mi, self.dr, self.mitsuba = mitsuba_setup()
            except ImportError:
                self.missing["Mitsuba"] = "not installed (pip install mitsuba)"
            for variant, why in self.mitsuba.items():
                if why:
                    self.missing["Mitsuba"] = f"not installed: {variant}: {why}"
        if self.mi is not None and self.mitsuba.get("llvm_ad_rgb"):
            print("  (llvm_ad_rgb needs libLLVM: e.g. apt-get install libllvm15)")

    def has_mitsuba(self, variant):
        return self.mi is not None and self.mitsuba.get(variant, "absent") is None

    def record(self, workload, unit, values, raw, extra=None):
        self.rows.append((workload, unit, values))
        self.results["workloads"][workload] = {
            "unit": unit,
            "median": values,
            "rounds": raw,
            **(extra or {}),
        }

    def check(self, workload, name, peer, a):
        print(agreement_text(name, peer, a))
        if not a["ok"]:
            self.failed_checks.append(f"{workload}: {name} vs {peer}")
        return a

    # --- exercise 4, one ray, its whole path --- #

    def one_ray(self):
        tris, _, p0, v0 = exercise("exercise4.json")
        impls, paths = {}, {}
        for b in self.backends:
            scene = lesson_scene(lesson_triangles(tris), b)
            impls[label(b)] = lambda scene=scene: scene.trace(p0, v0)
            path = scene.trace(p0, v0)
            paths[label(b)] = (path.points, path.hits.tolist())
        if self.embree:
            es = embree_scene(tris)
            impls["Embree"] = lambda: embree_path(es, p0, v0)
            paths["Embree"] = embree_path(es, p0, v0)
        if self.has_mitsuba("scalar_rgb"):
            mi, dr = self.mi, self.dr
            ms = mitsuba_mesh_scene(mi, "scalar_rgb", tris)
            impls["Mitsuba"] = lambda: mitsuba_path(mi, dr, ms, p0, v0)
            paths["Mitsuba"] = mitsuba_path(mi, dr, ms, p0, v0)
        if "python" in self.only:
            impls["Python loop"] = lambda: python_path(tris, p0, v0)
            paths["Python loop"] = python_path(tris, p0, v0)
        if not impls:
            return
        print("exercise 4, one ray, its whole path:")
        ref = paths.get(label(self.backends[0])) if self.backends else None
        deviation = {}
        for name, (points, prims) in paths.items():
            line = f"    {name:<16} {len(prims)} bounces off {[k + 1 for k in prims]}"
            if ref is not None and name != label(self.backends[0]):
                same = prims == ref[1]
                if same:
                    deviation[name] = float(np.max(np.abs(points - ref[0])))
                    line += f", largest deviation from lesson {deviation[name]:.1e}"
                else:
                    line += ", a different path from lesson's"
                    self.failed_checks.append(f"exercise 4 path: {name}")
            print(line)
        if self.mi is not None:
            self.mi.set_variant("scalar_rgb")
        median, raw = interleaved(impls, self.size["rounds"], self.size["one_ray_calls"])
        self.record(
            "exercise 4, one ray, whole path (Mitsuba: scalar_rgb)",
            "us",
            {k: v * 1e6 for k, v in median.items()},
            raw,
            {"deviation": deviation},
        )

    # --- first hits on a triangle scene: the ray sweep and the soups --- #

    def first_hit_impls(self, tris, n_rays, soup=False, threads=False):
        """{column: fn(o, d) -> hit or not}, and {lesson column: the same on the scene
        rounded to float32} (to tell the peers' float32 rounding from a real disagreement)."""
        impls, rounded = {}, {}
        tris32 = tris.astype(np.float32).astype(float)
        for b in self.backends:
            impls[label(b)] = fn = lesson_first_hit_fn(tris, b, n_rays, soup)
            rounded[label(b)] = lesson_first_hit_fn(tris32, b, n_rays, soup)
            if threads and b == "numba":
                impls["lesson numba 2 threads"] = with_threads(fn, 2)
        if self.embree:
            impls["Embree"] = embree_first_hit(embree_scene(tris))
        if self.has_mitsuba("llvm_ad_rgb"):
            scene = mitsuba_mesh_scene(self.mi, "llvm_ad_rgb", tris)
            impls["Mitsuba"] = mitsuba_first_hit(self.mi, self.dr, scene)
        return impls, rounded

    def compare_hits(self, workload, impls, o, d, rounded, hits=None):
        """Hit decisions of lesson against every other implementation (the call is also the
        warm-up). A disagreement is explained by float32 when lesson, given the rays and the
        scene rounded to float32 as the peer sees them, decides as the peer does."""
        if hits is None:
            hits = {name: np.asarray(fn(o, d), bool) for name, fn in impls.items()}
        o32, d32 = (x.astype(np.float32).astype(float) for x in (o, d))
        checks = {}
        for name in [n for n in hits if n.startswith("lesson") and n in rounded]:
            for peer in hits:
                if peer == name or (peer.startswith("lesson") and peer < name):
                    continue
                a = agreement(hits[name], hits[peer])
                if not peer.startswith("lesson"):
                    idx = np.flatnonzero(hits[name] != hits[peer])
                    if len(idx):
                        again = np.asarray(rounded[name](o32[idx], d32[idx]), bool)
                        a["explained_by_float32"] = int(np.sum(again == hits[peer][idx]))
                    else:
                        a["explained_by_float32"] = 0
                    unexplained = len(idx) - a["explained_by_float32"]
                    a["ok"] = unexplained <= FAIL_FRACTION * a["rays"]
                checks[f"{name} vs {peer}"] = self.check(workload, name, peer, a)
        frac = {name: float(h.mean()) for name, h in hits.items()}
        return checks, frac

    def ray_sweep(self):
        tris, _, _, _ = exercise("exercise4.json")
        sweep = {}
        for n in self.size["ray_counts"]:
            o, d = exercise4_rays(n)
            largest = n == self.size["ray_counts"][-1]
            impls, rounded = self.first_hit_impls(tris, n, threads=largest)
            if not impls:
                return
            workload = f"exercise 4 scene, {sci(n)} rays, first hit"
            print(f"{workload}:")
            checks, frac = self.compare_hits(workload, impls, o, d, rounded)
            calls = max(1, int(2e4 // n))
            median, raw = interleaved(impls, self.size["rounds"], calls, (o, d))
            print(f"    hit fraction {frac}")
            sweep[n] = median
            if largest:
                self.record(
                    workload,
                    "Mrays/s",
                    {k: n / v / 1e6 for k, v in median.items()},
                    raw,
                    {"agreement": checks, "hit_fraction": frac},
                )
        self.results["cost_in_rays"] = {
            "workload": "exercise 4 scene, first hit",
            "seconds_per_call": {str(n): m for n, m in sweep.items()},
        }

    def soups(self):
        most, least, pairs = self.size["soup_rays"]
        growth = {}
        for f in self.size["soups"]:
            tris = soup(f)
            n = soup_ray_count(f, most, least, pairs)
            o, d = soup_rays(n)
            impls, rounded = self.first_hit_impls(tris, n, soup=True)
            if not impls:
                return
            workload = f"triangle soup, {f} triangles, {n} rays, first hit"
            print(f"{workload}:")
            checks, frac = self.compare_hits(workload, impls, o, d, rounded)
            print(f"    hit fraction {frac}")
            median, raw = interleaved(impls, self.size["rounds"], args=(o, d))
            growth[f] = {k: v / n for k, v in median.items()}
            self.record(
                f"triangle soup, {f} triangles, first hit",
                "Mrays/s",
                {k: n / v / 1e6 for k, v in median.items()},
                raw,
                {"rays": n, "agreement": checks, "hit_fraction": frac},
            )
        self.results["cost_in_triangles"] = {
            "workload": "random triangle soups, first hit",
            "seconds_per_ray": {str(f): g for f, g in growth.items()},
        }

    # --- exercise 6, every bounce --- #

    def spheres(self):
        _, spheres, _, _ = exercise("exercise6.json")
        n = self.size["spheres_rays"]
        o, d = exercise6_rays(n)
        impls = {}
        for b in self.backends:
            scene = lesson_scene(lesson_spheres(spheres), b)

            def fn(o, d, scene=scene):
                return scene.trace_many(o, d, max_bounces=MAX_BOUNCES).count

            impls[label(b)] = fn
            if b == "numba":
                impls["lesson numba 2 threads"] = with_threads(fn, 2)
        if self.has_mitsuba("llvm_ad_rgb"):
            scene = mitsuba_sphere_scene(self.mi, spheres)
            impls["Mitsuba"] = mitsuba_every_bounce(self.mi, self.dr, scene)
        if not impls:
            return
        workload = f"exercise 6, {sci(n)} rays, every bounce"
        print(f"{workload}:")
        counts = {name: np.asarray(fn(o, d)) for name, fn in impls.items()}
        checks = {}
        for name in [k for k in counts if k.startswith("lesson") and "threads" not in k]:
            for peer, c in counts.items():
                if peer == name or (peer.startswith("lesson") and peer < name):
                    continue
                a = agreement(counts[name] > 0, c > 0)
                a["different_bounce_count"] = int(np.sum(counts[name] != c))
                checks[f"{name} vs {peer}"] = self.check(workload, name, peer, a)
        ref = next(iter(counts.values()))
        print(f"    bounces per ray: mean {ref.mean():.2f}, max {ref.max()}")
        median, raw = interleaved(impls, self.size["rounds"], args=(o, d))
        self.record(
            workload,
            "Mrays/s",
            {k: n / v / 1e6 for k, v in median.items()},
            raw,
            {"agreement": checks, "mean_bounces": float(ref.mean())},
        )

    # --- memory of trace_many, in a subprocess per backend --- #

    def memory(self):
        n = self.size["memory_rays"]
        out = {}
        for b in self.backends:
            cmd = [sys.executable, os.path.abspath(__file__), "--memory-child", str(n)]
            if b is not None:
                cmd += ["--backend", b]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                out[label(b)] = {"error": proc.stderr.strip().splitlines()[-1:]}
                print(f"memory {label(b)}: failed: {out[label(b)]['error']}")
                continue
            out[label(b)] = json.loads(proc.stdout.strip().splitlines()[-1])
            m = out[label(b)]
            print(
                f"memory: {label(b)} trace_many, exercise 6, {sci(n)} rays, 10 bounces: "
                f"{m['peak_mib']:.0f} MiB above the baseline ({m['baseline_mib']:.0f} MiB), "
                f"mean {m['mean_bounces']:.2f} bounces"
            )
        self.results["memory"] = {"rays": n, "max_bounces": 10, **out}

    # --- the table --- #

    def columns(self):
        cols = []
        for _, _, values in self.rows:
            for k in values:
                if k not in cols:
                    cols.append(k)
        for k in self.missing:
            if k not in cols:
                cols.append(k)
        order = ["lesson", "Embree", "Mitsuba", "Python"]
        return sorted(cols, key=lambda c: next(i for i, p in enumerate(order) if c.startswith(p)))

    def table(self):
        cols = self.columns()
        lessons = [c for c in cols if c.startswith("lesson") and "threads" not in c]
        peers = [c for c in cols if c.startswith(("Embree", "Mitsuba"))]
        ratio_cols = [(lc, pc) for lc in lessons for pc in peers]
        head = ["workload", "unit", *cols, *(f"{lc} / {pc}" for lc, pc in ratio_cols)]
        if "lesson numba 2 threads" in cols:
            head.append("numba 2 threads / 1")
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for workload, unit, values in self.rows:
            cells = [workload, unit]
            for c in cols:
                if c in values:
                    cells.append(num(values[c]))
                elif c in self.missing and self.missing[c] and "not installed" in self.missing[c]:
                    cells.append("not installed")
                else:
                    cells.append("–")
            for lc, pc in ratio_cols:
                rate = (lambda v: 1 / v) if unit == "us" else (lambda v: v)
                if lc in values and pc in values:
                    cells.append(num(rate(values[lc]) / rate(values[pc])))
                else:
                    cells.append("–")
            if "lesson numba 2 threads" in cols:
                two, one = values.get("lesson numba 2 threads"), values.get("lesson numba")
                cells.append(f"{two / one:.2f}" if two and one else "–")
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)


def num(v):
    """A table's number: 3 significant digits, no exponent above 1."""
    return f"{v:.0f}" if v >= 100 else f"{v:.3g}"


def machine():
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpus": os.cpu_count(),
        "platform": platform.platform(),
        "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "numpy_madvise_hugepage": os.environ["NUMPY_MADVISE_HUGEPAGE"],
    }


def versions():
    out = {}
    for mod in ("numba", "embreex", "mitsuba", "drjit"):
        try:
            out[mod] = __import__(mod).__version__
        except Exception:
            pass
    return out


def plot(results, out):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("  (no matplotlib: the plot is skipped; pip install -e '.[bench]')")
        return None
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    rays = results.get("cost_in_rays", {}).get("seconds_per_call", {})
    tris = results.get("cost_in_triangles", {}).get("seconds_per_ray", {})
    for ax, data, xlabel, ylabel, title in (
        (axes[0], rays, "rays", "seconds per call", "exercise 4 scene, first hit"),
        (axes[1], tris, "triangles", "seconds per ray", "random triangle soups, first hit"),
    ):
        names = sorted({k for v in data.values() for k in v})
        for name in names:
            xs = [int(x) for x in data if name in data[x]]
            ax.loglog(xs, [data[str(x)][name] for x in xs], "o-", label=name)
        ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("lesson and its peers, one thread each (benchmarks/peers.py)")
    fig.tight_layout()
    path = os.path.join(out, "peers.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def peak_rss_mib():
    """This process's peak resident memory, MiB: VmHWM, which starts afresh at exec
    (ru_maxrss does not on Linux: a child inherits its parent's), else ru_maxrss."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    kib = 1024 if sys.platform == "darwin" else 1  # ru_maxrss: bytes on macOS, KiB elsewhere
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / kib / 1024


def memory_child(n, backend):
    """Peak memory of trace_many above the process's baseline, printed as JSON."""
    _, spheres, _, _ = exercise("exercise6.json")
    scene = lesson_scene(lesson_spheres(spheres), backend)
    o, d = exercise6_rays(n)
    scene.trace_many(o[:100], d[:100], max_bounces=10)  # compile, if it compiles
    base = peak_rss_mib()
    paths = scene.trace_many(o, d, max_bounces=10)
    peak = peak_rss_mib()
    print(
        json.dumps(
            {
                "baseline_mib": base,
                "peak_mib": peak - base,
                "mean_bounces": float(np.mean(paths.count)),
            }
        )
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer rays and rounds")
    parser.add_argument("--smoke", action="store_true", help="tiny sizes, one round (the test)")
    parser.add_argument("--rounds", type=int, help="rounds per workload (default 5, quick 3)")
    parser.add_argument("--out", help="write peers.json and peers.png here")
    parser.add_argument("--only", help=f"comma-separated, from {','.join(FAMILIES)}")
    parser.add_argument("--memory-child", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--backend", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.memory_child:
        return memory_child(args.memory_child, args.backend)

    bench = Bench(args)
    s = bench.size
    print(
        f"lesson backends {[label(b) for b in bench.backends]}, peers {versions()}, "
        f"one thread each, {s['rounds']} rounds, median; "
        f"load average {bench.results['machine']['load_average']}"
    )
    for col, why in bench.missing.items():
        print(f"  {col}: {why}")
    bench.one_ray()
    bench.ray_sweep()
    bench.spheres()
    bench.soups()
    if bench.backends:
        bench.memory()
    if bench.embree and any(r[0].startswith("exercise 6") for r in bench.rows):
        print("  Embree: no spheres in embreex, so no exercise-6 figure")
    table = bench.table()
    print()
    print(table)
    print(
        "\nRatios: lesson's rate / the peer's (above 1: lesson faster). One thread each"
        + (", numba 2 threads where said." if bench.numba else ".")
    )
    bench.results["table"] = table
    bench.results["failed_checks"] = bench.failed_checks
    bench.results["missing"] = bench.missing
    bench.results["versions"] = versions()
    if bench.failed_checks:
        print("\nFAILED agreement checks (speeds of these are not comparable):")
        for f in bench.failed_checks:
            print(f"  {f}")
    else:
        print("\nEvery hit-decision check passed.")
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, "peers.json"), "w") as fh:
            json.dump(bench.results, fh, indent=1, default=str)
        png = plot(bench.results, args.out)
        print(f"wrote {os.path.join(args.out, 'peers.json')}" + (f" and {png}" if png else ""))
    return bench.results


if __name__ == "__main__":
    main()
