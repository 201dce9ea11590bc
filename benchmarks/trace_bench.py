"""How fast the tracer is: trace_many against a Python loop over trace.

    python benchmarks/trace_bench.py [--rays 100000] [--loop-rays 2000]

Prints rays per second of `Scene.trace_many` on the exercise-6 scene (three
mirror spheres, a bundle of rays around its aim), of a Python loop calling
`Scene.trace` once per ray, and their ratio, all measured in this run; then
the time of one `trace` call on exercise 4. The loop is timed on a subset
(`--loop-rays`) and the two are checked to agree ray by ray on that subset.
Each figure is the best of a few repeats, which is the least noisy estimate on
a shared machine.
"""

import argparse
import time
from importlib.resources import files

import numpy as np

from lesson.tracer.scenefile import load_scene


def best_of(repeats, fn):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rays", type=int, default=100_000)
    parser.add_argument("--loop-rays", type=int, default=2_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    examples = files("lesson") / "examples"

    scene, p0, v0, max_bounces = load_scene(examples / "exercise6.json")
    rng = np.random.default_rng(6)
    v0 = np.asarray(v0, float) / np.linalg.norm(v0)
    directions = v0 + 0.05 * rng.standard_normal((args.rays, 3))
    origins = np.broadcast_to(np.asarray(p0, float), directions.shape)

    paths = scene.trace_many(origins, directions, max_bounces)
    t_many = best_of(args.repeats, lambda: scene.trace_many(origins, directions, max_bounces))
    m = args.loop_rays
    t_loop = best_of(
        args.repeats,
        lambda: [scene.trace(o, d, max_bounces) for o, d in zip(origins[:m], directions[:m])],
    )
    # The two must agree before their speeds are worth comparing.
    for i in range(m):
        one = scene.trace(origins[i], directions[i], max_bounces)
        assert np.array_equal(one.hits, paths.hits[i, : paths.count[i]]), i
        np.testing.assert_allclose(one.points, paths.points[i, : paths.count[i]], atol=1e-12)

    many_rate, loop_rate = args.rays / t_many, m / t_loop
    print(
        f"exercise 6 scene: {len(scene.objects)} spheres, {args.rays} rays, "
        f"mean {paths.count.mean():.2f} bounces per ray (max {paths.count.max()})"
    )
    print(f"  trace_many            {many_rate:12,.0f} rays/s   ({t_many:.3f} s)")
    print(f"  loop over trace       {loop_rate:12,.0f} rays/s   ({t_loop:.3f} s for {m} rays)")
    print(f"  ratio                 {many_rate / loop_rate:12.1f} x")

    scene4, p0, v0, max_bounces = load_scene(examples / "exercise4.json")
    calls = 500
    t_one = (
        best_of(args.repeats, lambda: [scene4.trace(p0, v0, max_bounces) for _ in range(calls)])
        / calls
    )
    bounces = len(scene4.trace(p0, v0, max_bounces))
    print(f"exercise 4: one trace call ({bounces} bounces) {t_one * 1e6:10.1f} us")


if __name__ == "__main__":
    main()
