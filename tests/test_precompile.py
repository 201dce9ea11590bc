"""`python -m lesson compile`: after it, nothing a class runs compiles anything more."""

import json
import os
import subprocess
import sys

import pytest

from lesson.tracer.engine.triangle import COMPILED

# After `compile_all`, the calls of a course (every kind, both backends, every
# spawn rule, one ray and many, first hits, float32 and float64, chunks, sampled Fresnel with
# a wavelength per ray, ray trees, a render, a mesh big enough for the compiled
# build and searched by both backends) must find every entry point compiled for
# the types they call it with: no dispatcher may gain a signature.
AFTER = r"""
import json, sys
import numpy as np
from numba.core.dispatcher import Dispatcher
from lesson import Mesh, Plane, Scene, Sphere, Triangle
from lesson.tracer import shapes
from lesson.tracer.camera import Camera
from lesson.tracer.precompile import compile_all
from lesson.tracer.render import render


def signatures():
    found = {}
    for module in list(sys.modules.values()):
        if getattr(module, "__name__", "").startswith("lesson"):
            for x in vars(module).values():
                if isinstance(x, Dispatcher):
                    name = f"{x.py_func.__module__}.{x.py_func.__name__}"
                    found[name] = sorted(map(str, x.signatures))
    return found


steps = compile_all()
before = signatures()
rng = np.random.default_rng(1)
t = np.linspace(0, 2 * np.pi, 7)[:-1]
ring = np.column_stack([np.cos(t), np.sin(t), np.zeros(6)])
cone = np.vstack([ring, [[0, 0, 1.5], [0, 0, -1.5]]])
faces = [[i, (i + 1) % 6, 6] for i in range(6)] + [[(i + 1) % 6, i, 7] for i in range(6)]
soup = rng.uniform(-1, 1, (4200, 3, 3))
for backend in ("numba", "numpy"):
    objects = [
        Plane([0, 0, -3], [0, 0.1, 1]), Sphere([2, 0, 0], 0.5), Sphere([-2, 0, 0], 0.7, glass="water"),
        Triangle([0, 2, 0], [1, 2, 0], [0, 2, 1]), Mesh(cone, faces, glass=1.5),
        Mesh(cone[:3] + 4, [[0, 1, 2]]), shapes.prism(origin=(0, -3, 0), glass="N-BK7"),
    ]
    for spawn in ("exclude", "offset", "t_min"):
        scene = Scene(objects, backend=backend, spawn=spawn)
        for dtype in (np.float64, np.float32):
            o = (4 * rng.normal(size=(40, 3))).astype(dtype)
            d = (rng.normal(size=(40, 3)) - 0.2 * o).astype(dtype)
            scene.trace(o[0], d[0], 30)
            scene.trace(o[1], d[1], 30, fresnel="sample", seed=3, wavelength=450)
            scene.trace_many(o, d, 30)
            scene.first_hits(o, d)
            scene.first_hits(o[0], d.tolist())
            scene.trace_many(o[0], d, 12, keep="last", fresnel="sample", seed=5,
                             wavelength=rng.uniform(400, 700, 40))
            for _ in scene.trace_chunks(o, d, 30, chunk=16):
                pass
    big = Scene([Mesh(soup.reshape(-1, 3), np.arange(3 * len(soup)).reshape(-1, 3))], backend=backend)
    big.trace_many(3 * rng.normal(size=(20, 3)), rng.normal(size=(20, 3)), 3)
    big.first_hits(3 * rng.normal(size=(20, 3)), rng.normal(size=(20, 3)))
render(Scene([Sphere([0, 0, 0], 1), Plane([0, 0, -1], [0, 0, 1])]),
       Camera([0, -5, 1], [0, 0, 0], width=8, height=6))
Scene([Sphere([0, 0, 0], 1, glass=1.5)]).trace_tree([0, 0, -5], [0, 0, 1])
after = signatures()
new = {k: sorted(set(v) - set(before.get(k, []))) for k, v in after.items()}
print(json.dumps({"steps": [w for w, _ in steps], "entry_points": len(before),
                  "new": {k: v for k, v in new.items() if v}}))
"""


@pytest.mark.skipif(not COMPILED, reason="numba is not installed (or LESSON_NUMBA=0)")
def test_after_compile_a_course_compiles_nothing_more(tmp_path):
    script = tmp_path / "after.py"
    script.write_text(AFTER)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         env=os.environ, timeout=900)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    result = json.loads(out.stdout.splitlines()[-1])
    assert len(result["steps"]) >= 5
    assert result["entry_points"] >= 10  # the tracers, the checks, the gather, the BVH's
    assert result["new"] == {}, f"compiled after `compile`: {result['new']}"


def test_the_command_says_what_it_did():
    out = subprocess.run([sys.executable, "-m", "lesson", "compile"], capture_output=True,
                         text=True, env=os.environ, timeout=900)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    lines = out.stdout.splitlines()
    if COMPILED:
        assert lines[0].startswith("one ray, float64: ") and lines[0].endswith(" s")
        assert lines[-1].startswith("done in ") and "numba keeps the code in" in lines[-1]
    else:
        assert lines == ["numba is not installed (or LESSON_NUMBA=0): nothing to compile"]
