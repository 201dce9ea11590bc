"""The exercise sheet's scenes and numbers, typed once: for the checks, panels, figures and tests.

Exercises 1-3 take one surface each (the plane and the sphere through the
origin, the triangle `TRIANGLE`), exercise 4 the two mirror triangles
`TRIANGLES` and the ray `P0`, `V0`, exercise 5 the unit glass sphere, and
exercise 6 the three mirror spheres of `examples/exercise6.json`.
`PUBLISHED_POINTS` and `PUBLISHED_DIRECTIONS` are the answer printed under
exercise 4, to 4 decimals: what the tests compare with, never what lesson
computes.

>>> [int(k) + 1 for k in triangles_path().hits]
[1, 2, 1, 2]
"""

from importlib.resources import files

import numpy as np

# Exercise 4, as the sheet gives it (also examples/exercise4.json); exercise 3 uses its first triangle.
TRIANGLES = (((1, 0, 0), (5, 2, 3), (3, 5, 3)), ((2, 1, 0), (7, 1, 2), (5, 5, 3)))
TRIANGLE = TRIANGLES[0]
P0, V0 = (1, 0, -2), (1, 1, 5)

# The answer printed under exercise 4: the four hit points and the directions leaving them.
PUBLISHED_POINTS = (
    (1.4923, 0.4923, 0.4615),
    (2.5123, 1.2545, 0.3194),
    (3.1136, 1.4635, 1.7377),
    (4.9030, 2.4066, 1.7942),
)
PUBLISHED_DIRECTIONS = (
    (0.7961, 0.5949, -0.1109),
    (0.3868, 0.1344, 0.9123),
    (0.8843, 0.4661, 0.0279),
    (0.5698, 0.1123, 0.8140),
)
PUBLISHED_TRIANGLES = (1, 2, 1, 2)

# Exercise 5: a unit sphere of glass about the origin, the ray coming in along +x.
GLASS_CENTER, GLASS_R, GLASS_START_X = (0, 0, 0), 1.0, -3.0


def triangles_scene():
    """Exercise 4's two mirror triangles as a `Scene`."""
    from .scene import Scene
    from .surfaces import Triangle

    return Scene([Triangle(*q) for q in TRIANGLES])


def triangles_path():
    """Exercise 4's path: its ray traced among its two triangles."""
    return triangles_scene().trace(P0, V0)


def glass_rays(impact):
    """Exercise 5's p0 and v0: from (-3, impact, 0) along +x."""
    return np.array([GLASS_START_X, float(impact), 0.0]), np.array([1.0, 0.0, 0.0])


def glass_scene(index):
    """Exercise 5's unit sphere of refractive index `index` (1 outside) as a `Scene`."""
    from .scene import Scene
    from .surfaces import Sphere

    return Scene([Sphere(GLASS_CENTER, GLASS_R, glass=index)])


def glass_path(index, impact):
    """Exercise 5's ray through the glass sphere: its first two events (in, out or reflected)."""
    return glass_scene(index).trace(*glass_rays(impact), max_bounces=2)


def spheres_scene():
    """Exercise 6's scene file, examples/exercise6.json: (scene, p0, v0, max_bounces)."""
    from .scenefile import load_scene

    return load_scene(files("lesson") / "examples" / "exercise6.json")
