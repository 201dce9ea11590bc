"""The surfaces a scene is built from: `Plane`, `Sphere`, `Triangle` and `Mesh`.

Each one checks its own parameters when it is made and intersects a single ray
with `.intersect(p0, v0)`, returning a `Hit` or None exactly as the functions
`intersect_plane`, `intersect_sphere` and `intersect_triangle` do. Mirrors by
default; a sphere made with `glass=1.5` refracts instead (index 1.5 inside,
1 outside). Each is a kind of `lesson.tracer.kinds`, registered in its `KINDS`.
"""

from .kinds import KINDS, Mesh, Plane, Sphere, Surface, Triangle

__all__ = ["KINDS", "Mesh", "Plane", "Sphere", "Surface", "Triangle"]
