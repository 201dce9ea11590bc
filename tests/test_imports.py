"""`import lesson` loads numpy and nothing heavier.

Each check runs in a fresh interpreter, since this test process has long since
imported sympy and the rest. A control shows the check can fail: calling a
derivation does import sympy.
"""

import json
import subprocess
import sys

import pytest

HEAVY = ("sympy", "matplotlib", "ipywidgets", "mpmath")


def loaded_after(code):
    """The top-level module names in sys.modules after running `code` in a new Python."""
    script = (
        code + "\nimport json, sys\n"
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    return set(json.loads(out.stdout.splitlines()[-1]))


def test_import_lesson_loads_numpy_only():
    loaded = loaded_after("import lesson")
    assert "numpy" in loaded and "lesson" in loaded
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_using_the_runtime_api_stays_light():
    # Tracing a scene with every kind of object, glass included, and the
    # Fresnel functions, need nothing beyond numpy either.
    loaded = loaded_after(
        "import lesson\n"
        "s = lesson.Scene([lesson.Sphere((0, 0, 0), 1, glass=1.5), lesson.Sphere((3, 0, 0), 1),\n"
        "                  lesson.Triangle((1, 0, 0), (5, 2, 3), (3, 5, 3)),\n"
        "                  lesson.Plane((0, 0, -4), (0, 0, 1))])\n"
        "s.trace((0.2, 0, -3), (0, 0.1, 1)); s.trace_many([(0.2, 0, -3)] * 4, (0, 0.1, 1))\n"
        "lesson.fresnel(0.5, 1, 1.5); lesson.schlick(0.5, 1, 1.5)\n"
        "lesson.refract((1, -1, 0), (0, 1, 0), 1, 1.5)\n"
        "import lesson.tracer.scenefile, lesson.cli"
    )
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_the_trace_command_does_not_load_sympy_or_plotting():
    loaded = loaded_after(
        "import contextlib, io\n"
        "from lesson.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['trace', 'exercise4']) == 0"
    )
    assert not loaded & {"sympy", "matplotlib", "ipywidgets"}, sorted(loaded)


def test_control_a_derivation_does_load_sympy():
    pytest.importorskip("sympy")
    loaded = loaded_after("import lesson.plane\nlesson.plane.derive_t()")
    assert "sympy" in loaded
