"""Ray optics with code: rays meeting planes, spheres and triangles, mirrors and glass.

Importing `lesson` loads numpy and nothing heavier: the sympy derivations
(`lesson.plane.derive_t`, ...) import sympy when they are called, and the
plotting and widget helpers live in modules of their own.

>>> import lesson
>>> lesson.intersect_plane([0, 0, 2], [0, 0, -1], [0, 0, 1]).point.tolist()
[0.0, 0.0, 0.0]
"""

from ._validate import InputError, RangeError
from .hit import Hit
from .material import Material
from .plane import intersect_plane
from .reflectance import fresnel, schlick
from .reflection import reflect
from .refraction import refract
from .sphere import intersect_sphere
from .tracer.camera import Camera
from .tracer.render import render
from .tracer.scene import Hits, Path, Paths, Scene
from .tracer.shapes import faceted_sphere, prism
from .tracer.surfaces import Mesh, Plane, Sphere, Triangle
from .tracer.tree import RayTree
from .triangle import intersect_triangle

__all__ = [
    "Camera",
    "Hit",
    "Hits",
    "InputError",
    "Material",
    "Mesh",
    "RangeError",
    "RayTree",
    "Path",
    "Paths",
    "Plane",
    "Scene",
    "Sphere",
    "Triangle",
    "faceted_sphere",
    "fresnel",
    "intersect_plane",
    "intersect_sphere",
    "intersect_triangle",
    "prism",
    "reflect",
    "refract",
    "render",
    "schlick",
]
__version__ = "0.1.0"
