"""The refraction cases: Snell's law at one interface, a list of their own.

Refraction is not a kind of surface: a case here is a direction v0, a normal n
and the ratio of indices eta, and the question is refraction or total internal
reflection, and the direction. `RefractionCase` carries what the report needs
to measure it (the methods of `lesson.refraction`, the kernel, its exact twin),
as a kind of surface does for a `lesson.numerics.catalogue.Case`.
"""

from dataclasses import dataclass, field

import numpy as np

from .. import _validate, refraction
from . import reference

CRITICAL = float(np.arcsin(1 / 1.5))  # glass (1.5) to air


@dataclass(frozen=True)
class RefractionCase:
    """One stiff refraction case: inputs v0, n, eta; `hit` is the exact decision
    "refracts" (False: total internal reflection)."""

    name: str
    what: str
    why: str
    answer: str
    inputs: dict = field(repr=False)
    hit: bool = True

    kind = "refraction"  # the report's label for these cases
    METHODS, default, textbook, slow = refraction.METHODS, "vector", "angles", ()
    decision, values, compared = "tir", ("direction",), ("direction",)
    # The kernel itself returns the unit direction, so its length is checked:
    # within unit_tolerance * eps of 1; errors within max(cond, tolerance * eps).
    unit_direction, tolerance, unit_tolerance = True, 8, 4
    exact_case = staticmethod(reference.refraction)

    @property
    def subject(self):
        return type(self)

    def cast(self, dtype):
        """The inputs as arrays of `dtype`."""
        return {k: np.asarray(v, dtype=dtype) for k, v in self.inputs.items()}

    def line(self):
        """what | why it is hard | the exact answer."""
        return f"{self.name:<22} {self.what} | {self.why} | {self.answer}"

    @staticmethod
    def answer_of(x, method):
        """The kernel's answer to inputs `x`: tir and the direction v1."""
        v0 = _validate.directions(x["v0"], "v0", dtype=x["v0"].dtype)
        n = _validate.directions(x["n"], "n", dtype=x["v0"].dtype)
        n = -n if v0 @ n > 0 else n
        v1, tir = refraction.snell(v0, n, x["eta"], method)
        return {"tir": bool(tir), "direction": v1}

    @staticmethod
    def case_kernel(x, method):
        v0 = x["v0"] / np.sqrt(np.sum(x["v0"] ** 2, axis=-1, keepdims=True))
        n = x["n"] / np.sqrt(np.sum(x["n"] ** 2))
        return refraction.snell(v0, -n if np.all(v0 @ n > 0) else n, x["eta"], method)


def refraction_cases():
    """The refraction cases (built with mpmath, so not at import time)."""
    return _refraction_cases()


def _rotation(seed):
    """A fixed rotation into general position (no axis-aligned coordinates)."""
    rng = np.random.default_rng(seed)
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _angle_ray(theta, rot):
    # Unit v0 at angle theta to the normal n = rot @ (0, 1, 0), coming down onto it.
    import mpmath

    mpmath.mp.dps = 40
    s, c = mpmath.sin(mpmath.mpf(theta)), mpmath.cos(mpmath.mpf(theta))
    v0 = rot @ np.array([float(s), -float(c), 0.0])
    return v0, rot @ np.array([0.0, 1.0, 0.0])


def _refraction_cases():
    rot = _rotation(5)
    out = []
    for sign, side in ((-1, "below"), (1, "above")):
        for delta in (1e-6, 1e-12):
            v0, n = _angle_ray(_critical_mp() + sign * delta, rot)
            out.append(
                RefractionCase(
                    f"critical{sign * delta:+.0e}",
                    f"glass to air, {delta:g} rad {side} the critical angle",
                    "sin2_t = eta^2 sin^2 theta_i is within ~1e-6 / 1e-12 of 1: cos_t = sqrt(1 - sin2_t) "
                    "is ill-conditioned and one rounding can flip the TIR decision",
                    "total internal reflection"
                    if sign > 0
                    else f"refracts, cos_t = {np.sqrt(2 * delta * 1.5 * np.cos(CRITICAL) * 1.5 * np.sin(CRITICAL)):.3g}",
                    {"v0": v0, "n": n, "eta": 1.5},
                    hit=sign < 0,
                )
            )
    v0, n = _angle_ray(1e-9, rot)
    out.append(
        RefractionCase(
            "near-normal",
            "air into glass 1e-9 rad from the normal",
            "cos_i rounds to 1, so acos gives theta_i = 0 and the angle route's "
            "v_t / sin theta_i is 0 / 0",
            "refracts, theta_t = 6.67e-10 rad",
            {"v0": v0, "n": n, "eta": 1 / 1.5},
        )
    )
    out.append(
        RefractionCase(
            "normal",
            "air into glass exactly along the normal",
            "v_t = 0 and sin theta_i = 0: the angle route divides 0 by 0",
            "refracts straight on, v1 = v0",
            {"v0": -rot @ [0.0, 1.0, 0.0], "n": rot @ [0.0, 1.0, 0.0], "eta": 1 / 1.5},
        )
    )
    v0, n = _angle_ray(np.pi / 2 - 1e-9, rot)
    out.append(
        RefractionCase(
            "grazing",
            "air into glass 1e-9 rad from grazing",
            "cos_i ~ 1e-9 carries the whole answer's normal part",
            "refracts near the critical angle, theta_t = 0.7297 rad",
            {"v0": v0, "n": n, "eta": 1 / 1.5},
        )
    )
    v0, n = _angle_ray(0.7, rot)
    out.append(
        RefractionCase(
            "non-unit",
            "glass to air at 0.7 rad, |v0| = 1e-4, |n| = 1e4",
            "the kernel needs unit vectors; 1e-4 and 1e4 must be normalised first",
            "refracts (0.7 rad < critical 0.7297 rad), |v1| = 1",
            {"v0": 1e-4 * v0, "n": 1e4 * n, "eta": 1.5},
        )
    )
    return out


def _critical_mp():
    import mpmath

    mpmath.mp.dps = 40
    return mpmath.asin(mpmath.mpf(1) / mpmath.mpf(1.5))
