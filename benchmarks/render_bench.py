"""How fast the renderer is: re-renders per second of exercise 6, as the orbit panel does them.

    python benchmarks/render_bench.py [--repeats 3]

One re-render is `lesson.render` of the exercise-6 scene (three mirror spheres)
from the framing camera plus PNG encoding into memory
(`lesson.course.pictures.png_bytes`, what the orbit panel sends), the work of
one slider move in the orbit panel. The time of the PNG encoding alone is shown
against matplotlib's imsave (the panel's earlier encoder). Prints the rate
at 320x240 (the issue's target: >= 10 per second with the compiled backend),
against image size and bounce limit, and the numpy / numba ratio when `Scene`
takes `backend=` (detected; skipped otherwise). Each figure is the best of a
few repeats, the least noisy estimate on a shared machine.
"""

import argparse
import inspect
import io

from _timing import best_of
from matplotlib import image as mimage

from lesson import Camera, Scene, render
from lesson.course.pictures import png_bytes
from lesson.tracer import exercises


def rerender(scene, camera, max_bounces):
    return png_bytes(render(scene, camera, max_bounces=max_bounces))


def imsave_png(image):
    buf = io.BytesIO()
    mimage.imsave(buf, image, format="png")
    return buf.getvalue()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    scene = exercises.spheres_scene()[0]
    backends = ["numpy"]
    if "backend" in inspect.signature(Scene).parameters:
        backends.append("numba")
    print("exercise 6, one ray a pixel, render + PNG encoding; re-renders per second")
    print(f"{'backend':<8} {'size':>9} {'bounces':>8} {'per s':>8} {'ms':>8}")
    rates = {}
    for backend in backends:
        s = scene if backend == "numpy" else Scene(scene.objects, backend=backend)
        for (w, h), bounces in [
            ((160, 120), 16),
            ((320, 240), 16),
            ((640, 480), 16),
            ((320, 240), 1),
            ((320, 240), 4),
            ((320, 240), 64),
        ]:
            camera = Camera.framing(s, width=w, height=h)
            rerender(s, camera, bounces)  # warm up (compiles the numba kernels)
            t = best_of(args.repeats, lambda s=s, c=camera, b=bounces: rerender(s, c, b))
            rates[backend, w, h, bounces] = 1 / t
            print(f"{backend:<8} {f'{w}x{h}':>9} {bounces:>8} {1 / t:>8.2f} {1e3 * t:>8.1f}")
    image = render(scene, Camera.framing(scene, width=320, height=240))
    for name, encode in (("png_bytes", png_bytes), ("matplotlib imsave", imsave_png)):
        t = best_of(args.repeats, lambda e=encode: e(image))
        print(f"PNG encoding of 320x240 with {name}: {1e3 * t:.1f} ms")
    if len(backends) > 1:
        ratio = rates["numba", 320, 240, 16] / rates["numpy", 320, 240, 16]
        print(f"numba / numpy at 320x240, 16 bounces: {ratio:.1f}x")
    else:
        print("Scene takes no backend= here: the compiled backend is not measured")


if __name__ == "__main__":
    main()
