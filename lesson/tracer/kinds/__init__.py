"""The kinds of surface, registered once: the only place that lists them.

Each kind is a module of this package with one class (see `base.Surface` for
what a kind provides); `KINDS` maps a kind's name to its class, in the order
the numerics report shows them. Adding a kind (a disk, say) is a new module
here and one entry below.
"""

from .base import Surface
from .mesh import Mesh
from .plane import Plane
from .sphere import Sphere
from .triangle import Triangle

KINDS = {cls.kind: cls for cls in (Sphere, Triangle, Plane, Mesh)}

__all__ = ["KINDS", "Mesh", "Plane", "Sphere", "Surface", "Triangle"]
