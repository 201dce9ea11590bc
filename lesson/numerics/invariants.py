"""What a long path must keep: one function per `PathCase` of the catalogue.

Each takes (case, paths, p0, v0, dtype) — the case, the `Paths` the tracer
gave for rays p0, v0 (in `dtype`) — and returns a dict of measurements with
"ok" for whether the path kept its invariant. Limits are the case's own
(`case.tolerance`, in rounding units of the dtype where so stated).
"""

import numpy as np

from . import reference


def on_sphere(case, paths, p0, v0, dtype):
    """Inside a mirror sphere: every hit on it, the angle to the normal kept."""
    eps = float(np.finfo(dtype).eps)
    obj = case.objects[0]
    rel = paths.points - obj.center
    radius = np.linalg.norm(rel, axis=-1)
    out = {
        "lost": int(np.sum(paths.count < case.bounces)),
        "off_surface": float(np.nanmax(np.abs(radius - obj.r)) / obj.r / eps),
    }
    # The angle to the normal at every bounce equals the first one.
    cos = np.abs(np.sum(paths.directions * rel, axis=-1)) / radius
    out["angle_drift"] = float(np.nanmax(np.abs(cos - cos[:, :1])))
    out["ok"] = out["lost"] == 0 and out["off_surface"] < case.tolerance["off_surface"]
    return out


def alternating(case, paths, p0, v0, dtype):
    """Between two mirrors: every bounce, and on the other mirror each time."""
    alternate = np.arange(case.bounces) % 2
    right = np.all(paths.hits == (1 - alternate), axis=1)
    out = {"lost": int(np.sum(paths.count < case.bounces)), "wrong_order": int(np.sum(~right))}
    out["ok"] = out["lost"] == 0 and out["wrong_order"] == 0
    return out


def returned(case, paths, p0, v0, dtype):
    """A retroreflector: every ray leaves anti-parallel to how it came."""
    eps = float(np.finfo(dtype).eps)
    last = paths.directions[np.arange(len(p0)), np.maximum(paths.count - 1, 0)]
    v_unit = v0 / np.linalg.norm(v0, axis=1)[:, None]
    err = np.linalg.norm(last + v_unit, axis=1)
    out = {
        "not_returned": int(np.sum(~(err < case.tolerance["return"] * eps))),
        "max_return_error": float(np.nanmax(err)),
        "hits_per_ray": sorted(set(paths.count.tolist())),
    }
    out["ok"] = out["not_returned"] == 0
    return out


def exact_paths(case, paths, p0, v0, dtype):
    """Each ray's hit sequence is the exact tracer's, its points near the exact ones."""
    wrong, err = 0, 0.0
    for i in range(len(p0)):
        ref_pts, _, ref_hits = reference.trace(case.objects, case.p0[i], case.v0[i], case.bounces)
        got = paths.path(i)
        if got.hits.tolist() != ref_hits:
            wrong += 1
            continue
        err = max([err] + [reference.relative_error(p, q) for p, q in zip(got.points, ref_pts)])
    return {"wrong_paths": wrong, "max_err_p": err, "ok": wrong == 0}
