"""The course's sympy symbols, named as the numpy code names its variables.

`symbols()` builds them once (sympy is imported on the first call, never when
`lesson` is imported) and returns a namespace. Vectors are 3 x 1 sympy
Matrices of real components `<name>_x, <name>_y, <name>_z`.

=============  ==============================  ===================================
attribute      sympy                           numpy code
=============  ==============================  ===================================
p0, v0         the ray's start and direction   `p0`, `v0` everywhere
n              the surface normal              `n` (plane, reflection, refraction)
a              a point of the plane            `a` in `plane.plane_t`
center, r      the sphere (r > 0)              `center`, `r` in `sphere`
f              f = p0 - center, as symbols     `f` in `sphere._frame`
q1, q2, q3     the triangle's corners          `q1`, `q2`, `q3` in `triangle`
e1, e2         e1 = q2 - q1, e2 = q3 - q1      `e1`, `e2` in `triangle`
t              the distance along the ray      `t`
t1, t2, t3     roots, or the triangle's        `t1`, `t2`, `t3`
               (t1, t2, t3)
cos_i, cos_t   cosines of incidence and        `cos_i`, `cos_t` in `refraction`,
               refraction (>= 0)               `reflectance`
eta            eta = n1 / n2 (> 0)             `eta` in `refraction.snell`
n1, n2         the indices left and entered    `n1`, `n2`
cos            Schlick's cosine (>= 0)         `cos` in `reflectance.schlick`
=============  ==============================  ===================================

`f`, `e1` and `e2` are vectors of symbols of their own (`f_x`, ...): a
derivation writes its steps with them, and `definitions` maps each component
to its meaning (`f_x -> p0_x - center_x`), so that `Derivation.value` can turn
a step into an expression in the inputs of the numpy function alone.

>>> S = symbols()
>>> S.f.T, S.definitions[S.f[0]]
(Matrix([[f_x, f_y, f_z]]), -center_x + p0_x)
"""

import functools
from types import SimpleNamespace


def vector(name, **assumptions):
    """The 3 x 1 sympy Matrix of symbols name_x, name_y, name_z (real unless told)."""
    import sympy as sp

    assumptions = assumptions or {"real": True}
    return sp.Matrix(sp.symbols(f"{name}_x {name}_y {name}_z", **assumptions))


@functools.cache
def symbols():
    """The namespace of the course's symbols (see the module docstring), built once."""
    import sympy as sp

    S = SimpleNamespace()
    for name in ("p0", "v0", "n", "a", "center", "f", "q1", "q2", "q3", "e1", "e2"):
        setattr(S, name, vector(name))
    S.t, S.t1, S.t2, S.t3 = sp.symbols("t t1 t2 t3", real=True)
    S.r = sp.Symbol("r", positive=True)
    S.cos_i, S.cos_t, S.cos = sp.symbols("cos_i cos_t cos", nonnegative=True)
    S.eta, S.n1, S.n2 = sp.symbols("eta n1 n2", positive=True)
    S.definitions = {}
    for vec, meaning in ((S.f, S.p0 - S.center), (S.e1, S.q2 - S.q1), (S.e2, S.q3 - S.q1)):
        S.definitions.update(zip(vec, meaning))
    return S
