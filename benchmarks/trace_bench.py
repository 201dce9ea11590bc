"""How fast the tracer is, numpy against numba, and how much memory trace_many takes.

    python benchmarks/trace_bench.py [--rays 100000] [--loop-rays 2000] [--memory-rays 1000000]

For each backend (numpy, and numba when it is installed; `Scene(backend=...)`)
prints rays per second of `Scene.trace_many` on the exercise-6 scene (three
mirror spheres, a bundle of rays around its aim, every bounce), of
first hits on the exercise-4 scene, of a Python loop calling `Scene.trace` once
per ray, and the time of one `trace` call on exercise 4 (its whole 4-bounce
path); then the ratios numba / numpy, all measured in this run, after checking
that the backends agree ray by ray. Each figure is the best of a few repeats,
the least noisy estimate on a shared machine. numba's threads follow its own
setting (NUMBA_NUM_THREADS); `--threads` sets it.

For numba, the Python around the compiled loop: the time of the first-hit
`trace_many` outside the kernel (the checks of the rays, the ragged arrays)
as a share of the kernel's, chunk by chunk as `trace_many` runs it, and the
speed-up of that `trace_many` on two threads over one (the serial part caps it).

Last, the memory of `trace_many` on `--memory-rays` rays of exercise 6 with 10
bounces, each backend in a fresh process: the peak resident set above the
process's baseline (the rays made and the tracer warmed up), and tracemalloc's
peak of the arrays allocated during the call.
"""

import argparse
import json
import subprocess
import sys
from importlib.resources import files

import numpy as np
from _timing import best_of

from lesson.tracer.scene import _numba_available
from lesson.tracer.scenefile import load_scene

EXAMPLES = files("lesson") / "examples"


def bundle(rays, seed=6):
    """Exercise 6's scene and `rays` rays around its aim."""
    scene, p0, v0, max_bounces = load_scene(EXAMPLES / "exercise6.json")
    rng = np.random.default_rng(seed)
    v0 = np.asarray(v0, float) / np.linalg.norm(v0)
    directions = v0 + 0.05 * rng.standard_normal((rays, 3))
    origins = np.broadcast_to(np.asarray(p0, float), directions.shape)
    return scene, origins, directions, max_bounces


def measure(backend, args):
    """{figure: value} of one backend."""
    scene, origins, directions, max_bounces = bundle(args.rays)
    scene = scene.using(backend)
    scene.trace_many(origins[:10], directions[:10], max_bounces)  # compile (or load) first
    out = {"paths": scene.trace_many(origins, directions, max_bounces)}
    t = best_of(args.repeats, lambda: scene.trace_many(origins, directions, max_bounces))
    out["many"] = args.rays / t
    m = args.loop_rays
    t = best_of(
        args.repeats,
        lambda: [scene.trace(o, d, max_bounces) for o, d in zip(origins[:m], directions[:m])],
    )
    out["loop"] = m / t
    scene4, p0, v0, max_bounces4 = load_scene(EXAMPLES / "exercise4.json")
    scene4 = scene4.using(backend)
    rng = np.random.default_rng(4)
    d4 = np.asarray(v0, float) + 0.3 * rng.standard_normal((args.rays, 3))
    o4 = np.broadcast_to(np.asarray(p0, float), d4.shape)
    scene4.trace_many(o4[:10], d4[:10], 1)
    out["first"] = args.rays / best_of(args.repeats, lambda: scene4.trace_many(o4, d4, 1))
    calls = 500
    runs = best_of(args.repeats, lambda: [scene4.trace(p0, v0, max_bounces4) for _ in range(calls)])
    out["one"] = runs / calls
    if backend == "numba":
        out.update(overhead(scene4, o4, d4, args.repeats))
    return out


def overhead(scene, o, d, repeats):
    """{"outside": the first-hit trace_many's time outside the kernel / the kernel's,
    "scaling": its time on one thread / on two} (the latter if numba has two)."""
    import numba

    from lesson.tracer import scene as scene_module

    before = numba.get_num_threads()
    oo, dd = scene._rays(o, d)
    glass = scene._glass_rows(None)
    size = scene_module.CHUNK_SLOTS  # trace_many's chunks of first hits

    def kernel():
        for a in range(0, len(oo), size):
            ids = np.arange(a, a + len(oo[a : a + size]), dtype=np.int64)
            scene._engine_run(oo[a : a + size], dd[a : a + size], 1, False, oo.dtype, glass,
                              ids, -1)  # fmt: skip

    out = {}
    try:
        times = {}
        for threads in (1, 2) if numba.config.NUMBA_NUM_THREADS >= 2 else (1,):
            numba.set_num_threads(threads)
            times[threads] = best_of(repeats, lambda: scene.trace_many(o, d, 1))
            if threads == 1:
                inside = best_of(repeats, kernel)
                out["outside"] = (times[1] - inside) / inside
        if 2 in times:
            out["scaling"] = times[1] / times[2]
    finally:
        numba.set_num_threads(before)
    return out


MEMORY = """
import json, resource, sys, time, tracemalloc
import numpy as np
sys.path.insert(0, {here!r})
from trace_bench import bundle
scene, origins, directions, _ = bundle({rays})
scene = scene.using({backend!r})
origins = np.ascontiguousarray(origins)
scene.trace_many(origins[:100], directions[:100], 10)
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
tracemalloc.start()
start = time.perf_counter()
paths = scene.trace_many(origins, directions, 10)
seconds = time.perf_counter() - start
traced = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({{"rss": (peak - base) / 1024, "traced": traced / 2**20, "seconds": seconds,
                  "events": int(paths.count.sum())}}))
"""


def memory(backend, rays):
    here = str(__import__("pathlib").Path(__file__).resolve().parent)
    code = MEMORY.format(here=here, rays=rays, backend=backend)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if proc.returncode:
        raise SystemExit(proc.stderr)
    return json.loads(proc.stdout.splitlines()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rays", type=int, default=100_000)
    parser.add_argument("--loop-rays", type=int, default=2_000)
    parser.add_argument("--memory-rays", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=None, help="numba's thread count")
    args = parser.parse_args()
    backends = ["numpy"] + (["numba"] if _numba_available() else [])
    if args.threads and "numba" in backends:
        import numba

        numba.set_num_threads(args.threads)
    results = {b: measure(b, args) for b in backends}
    # The backends must agree before their speeds are worth comparing.
    ref = results["numpy"]["paths"]
    for b in backends[1:]:
        got = results[b]["paths"]
        assert np.array_equal(got.count, ref.count) and np.array_equal(got.flat_hits, ref.flat_hits)
        np.testing.assert_allclose(got.flat_points, ref.flat_points, rtol=0, atol=1e-12)
    print(
        f"exercise 6 scene: 3 spheres, {args.rays} rays, mean {ref.count.mean():.2f} "
        f"bounces per ray (max {ref.count.max()})"
    )
    rows = (
        ("many", "exercise 6, trace_many, every bounce", "rays/s"),
        ("first", "exercise 4 scene, trace_many, first hit", "rays/s"),
        ("loop", "Python loop over trace (exercise 6)", "rays/s"),
        ("one", "exercise 4, one trace (4 bounces)", "us"),
    )
    print(
        f"  {'':44}"
        + "".join(f"{b:>14}" for b in backends)
        + ("   numba/numpy" * (len(backends) > 1))
    )
    for key, label, unit in rows:
        vals = [results[b][key] for b in backends]
        shown = [f"{v * 1e6:11.1f} us" if unit == "us" else f"{v:>11,.0f}/s" for v in vals]
        ratio = ""
        if len(vals) > 1:
            ratio = f"{vals[0] / vals[1] if unit == 'us' else vals[1] / vals[0]:12.1f} x"
        print(f"  {label:44}" + "".join(f"{s:>14}" for s in shown) + f"   {ratio}")
    if "outside" in results.get("numba", {}):
        numba_ = results["numba"]
        print(
            f"  numba, exercise 4 first hits: time outside the kernel "
            f"{100 * numba_['outside']:.0f} % of the kernel's (one thread)"
            + (f"; 2 threads / 1 thread {numba_['scaling']:.2f} x" if "scaling" in numba_ else "")
        )
    if args.memory_rays:
        print(
            f"trace_many, {args.memory_rays} rays of exercise 6, 10 bounces (fresh process each):"
        )
        for b in backends:
            m = memory(b, args.memory_rays)
            print(
                f"  {b:6} peak RSS above baseline {m['rss']:7.1f} MiB, tracemalloc peak "
                f"{m['traced']:7.1f} MiB, {m['events']} events, {m['seconds']:.2f} s"
            )


if __name__ == "__main__":
    main()
