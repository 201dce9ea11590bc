"""`python -m lesson report`: every method on every stiff case, error against run time.

For each case of `lesson.numerics.catalogue`, each method and each dtype (float64,
float32) the report measures

  err t     |t - t*| / |t*|, t* the exact root from `lesson.numerics.reference`
  err p     |p1 - p1*| / |p1*| for the hit point
  err v     |v1 - v1*| for the unit direction leaving the surface
  decision  whether hit/miss (or refraction/total internal reflection) is right
  cond      the conditioning limit: how far t* (or v1*) itself moves, relative,
            when the inputs move by one rounding unit of the dtype ("flips"
            when such a move changes the decision)

and, per kind of surface and method, the time per ray, vectorised over 1e6
rays (1e4 with --quick) and for one ray. A method whose error is near `cond`
is as good as the problem allows; an error far above it is the method's fault.

    python -m lesson report                # the table, under two minutes
    python -m lesson report --quick        # a few seconds
    python -m lesson report --out report/  # also report.md, results.json, error_vs_time.png
"""

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from .. import _validate, plane, refraction, sphere, triangle
from . import catalogue, reference
from ..tracer.scene import SPAWN, Scene

KINDS = {"sphere": sphere.METHODS, "triangle": triangle.METHODS, "plane": plane.METHODS,
         "refraction": refraction.METHODS}
DEFAULTS = {"sphere": "robust", "triangle": "watertight", "plane": "difference",
            "refraction": "vector", "spawn": "exclude"}
TEXTBOOK = {"sphere": "textbook", "triangle": "solve", "plane": "textbook",
            "refraction": "angles", "spawn": "t_min"}
DTYPES = (np.float64, np.float32)


# === One case, one method: the kernel's answer === #

def compute(case, method, dtype):
    """Run `method` on `case` in `dtype`: a dict with t, point, direction, hit (or tir)."""
    x = case.cast(dtype)
    with np.errstate(all="ignore"):
        if case.kind == "sphere":
            t = sphere.first_root(*sphere.sphere_roots(x["p0"], x["v0"], x["center"], x["r"],
                                                       method))
            hit = bool(np.isfinite(t))
            if not hit:
                return {"hit": False}
            point, normal = sphere.sphere_surface(x["p0"], x["v0"], t, x["center"], x["r"],
                                                  method)
        elif case.kind == "triangle":
            q1, q2, q3 = x["q1"], x["q2"], x["q3"]
            t = triangle.triangle_hits(x["p0"], x["v0"], q1, q2, q3, method)[0]
            hit = bool(np.isfinite(t))
            if not hit:
                return {"hit": False}
            point = x["p0"] + t * x["v0"]
            normal = np.cross(q2 - q1, q3 - q1)
        elif case.kind == "plane":
            t = plane.plane_t(x["p0"], x["v0"], x["a"], x["n"], method)
            hit = bool(np.isfinite(t))
            if not hit:
                return {"hit": False}
            point = x["p0"] + t * x["v0"]
            normal = x["n"]
        else:
            v0 = _validate.directions(x["v0"], "v0", dtype=dtype)
            n = _validate.directions(x["n"], "n", dtype=dtype)
            n = -n if v0 @ n > 0 else n
            v1, tir = refraction.snell(v0, n, x["eta"], method)
            return {"tir": bool(tir), "direction": v1}
        v = x["v0"] / np.sqrt(x["v0"] @ x["v0"])
        n_u = normal / np.sqrt(normal @ normal)
        direction = v - 2 * (v @ n_u) * n_u
    return {"hit": True, "t": t, "point": point, "direction": direction}


def exact(case, dtype):
    """The reference answer to `case` from its inputs rounded to `dtype`."""
    x = case.cast(dtype)
    if case.kind == "sphere":
        return reference.sphere(x["p0"], x["v0"], x["center"], x["r"])
    if case.kind == "triangle":
        return reference.triangle(x["p0"], x["v0"], x["q1"], x["q2"], x["q3"])
    if case.kind == "plane":
        return reference.plane(x["p0"], x["v0"], x["a"], x["n"])
    return reference.refraction(x["v0"], x["n"], x["eta"])


_SOLVERS = {"sphere": reference.sphere, "triangle": reference.triangle,
            "plane": reference.plane, "refraction": reference.refraction}


def measure(case, method, dtype, ref=None, cond=None):
    """Errors of `method` on `case` in `dtype` against the exact answer: a dict of floats."""
    ref = exact(case, dtype) if ref is None else ref
    got = compute(case, method, dtype)
    key = "tir" if case.kind == "refraction" else "hit"
    row = {"case": case.name, "kind": case.kind, "method": method,
           "dtype": np.dtype(dtype).name, "decision": got[key] == ref[key],
           "nan": any(not np.all(np.isfinite(v)) for k, v in got.items() if k != key
                      and k != "t")}
    if case.kind == "refraction":
        row["err_v"] = reference.relative_error(got["direction"], ref["direction"])
        row["unit"] = float(abs(np.linalg.norm(np.asarray(got["direction"], float)) - 1))
        row["err_t"] = row["err_p"] = None
    elif got["hit"] and ref["hit"]:
        row["err_t"] = reference.relative_error(got["t"], ref["t"])
        row["err_p"] = reference.relative_error(got["point"], ref["point"])
        row["err_v"] = reference.relative_error(got["direction"], ref["direction"])
    else:
        row["err_t"] = row["err_p"] = row["err_v"] = None
    if cond is not None:
        limits, row["flips"] = cond
        row["cond_t"], row["cond_v"] = limits.get("t"), limits.get("direction")
    return row


def conditioning(case, dtype):
    """({"t": limit, "direction": limit}, flips) of `case` in `dtype` (see
    `lesson.numerics.reference.condition`)."""
    value = ("direction",) if case.kind == "refraction" else ("t", "direction")
    return reference.condition(_SOLVERS[case.kind], case.cast(dtype), dtype, value)


# === Seams: rays aimed at shared edges and vertices === #

def leaks(seam, method, count, dtype=np.float64, seed=0):
    """How many of `count` rays aimed at `seam` pass through it, hitting no triangle."""
    p0, v0 = seam.rays(count, seed, dtype)
    tri = seam.triangles.astype(dtype)
    q1, q2, q3 = tri[:, 0], tri[:, 1], tri[:, 2]
    with np.errstate(all="ignore"):
        t = triangle.triangle_hits(p0[:, None], v0[:, None], q1, q2, q3, method)[0]
    return int(np.sum(~np.isfinite(t).any(axis=1))), len(p0)


# === Long paths === #

def check_path(case, spawn, dtype=np.float64, methods=None):
    """Trace a `PathCase` with `spawn`: a dict of what went right and wrong."""
    scene = Scene(case.objects, methods=methods, spawn=spawn)
    p0, v0 = case.p0.astype(dtype), case.v0.astype(dtype)
    paths = scene.trace_many(p0, v0, max_bounces=case.bounces)
    out = {"case": case.name, "spawn": spawn, "dtype": np.dtype(dtype).name,
           "rays": len(p0), "bounces": paths.count.tolist()}
    eps = float(np.finfo(dtype).eps)
    if case.name.startswith("mirror-sphere"):
        obj = case.objects[0]
        rel = paths.points - obj.center
        radius = np.linalg.norm(rel, axis=-1)
        out["lost"] = int(np.sum(paths.count < case.bounces))
        out["off_surface"] = float(np.nanmax(np.abs(radius - obj.r)) / obj.r / eps)
        # The angle to the normal at every bounce equals the first one.
        cos = np.abs(np.sum(paths.directions * rel, axis=-1)) / radius
        out["angle_drift"] = float(np.nanmax(np.abs(cos - cos[:, :1])))
        out["ok"] = out["lost"] == 0 and out["off_surface"] < 64
    elif case.name.startswith("parallel-mirrors"):
        alternate = np.arange(case.bounces) % 2
        right = np.all(paths.hits == (1 - alternate), axis=1)
        out["lost"] = int(np.sum(paths.count < case.bounces))
        out["wrong_order"] = int(np.sum(~right))
        out["ok"] = out["lost"] == 0 and out["wrong_order"] == 0
    elif case.name.startswith("corner-cube"):
        last = paths.directions[np.arange(len(p0)), np.maximum(paths.count - 1, 0)]
        v_unit = v0 / np.linalg.norm(v0, axis=1)[:, None]
        err = np.linalg.norm(last + v_unit, axis=1)
        out["not_returned"] = int(np.sum(~(err < 1e3 * eps)))
        out["max_return_error"] = float(np.nanmax(err))
        out["hits_per_ray"] = sorted(set(paths.count.tolist()))
        out["ok"] = out["not_returned"] == 0
    else:
        wrong, err = 0, 0.0
        for i in range(len(p0)):
            ref_pts, _, ref_hits = reference.trace(case.objects, case.p0[i], case.v0[i],
                                                   case.bounces)
            got = paths.path(i)
            if got.hits.tolist() != ref_hits:
                wrong += 1
                continue
            err = max([err] + [reference.relative_error(p, q) for p, q in zip(got.points,
                                                                             ref_pts)])
        out["wrong_paths"], out["max_err_p"] = wrong, err
        out["ok"] = wrong == 0
    del out["bounces"]
    return out


# === Time per ray === #

def _batch(case, dtype, n):
    x = case.cast(dtype)
    rng = np.random.default_rng(0)
    # n copies of the case's ray, each origin moved a little so that no two
    # rays are alike (the watertight kernel groups rays by direction).
    out = dict(x)
    key = "v0"
    jitter = (1 + 1e-3 * rng.uniform(-1, 1, size=(n, 3))).astype(dtype)
    out[key] = x[key] * jitter
    if case.kind != "refraction":
        out["p0"] = np.broadcast_to(x["p0"], (n, 3))
    return out


def time_method(case, method, dtype, n, repeat=3):
    """(seconds per ray over n rays at once, seconds for one ray), best of `repeat`."""
    big = _batch(case, dtype, n)
    one = case.cast(dtype)

    def kernel(x):
        if case.kind == "sphere":
            t = sphere.first_root(*sphere.sphere_roots(x["p0"], x["v0"], x["center"], x["r"],
                                                       method))
            return sphere.sphere_surface(x["p0"], x["v0"], np.where(np.isfinite(t), t, 0),
                                         x["center"], x["r"], method)
        if case.kind == "triangle":
            q1, q2, q3 = x["q1"], x["q2"], x["q3"]
            return triangle.triangle_hits(x["p0"], x["v0"], q1, q2, q3, method)
        if case.kind == "plane":
            return plane.plane_t(x["p0"], x["v0"], x["a"], x["n"], method)
        v0 = x["v0"] / np.sqrt(np.sum(x["v0"] ** 2, axis=-1, keepdims=True))
        n = x["n"] / np.sqrt(np.sum(x["n"] ** 2))
        return refraction.snell(v0, -n if np.all(v0 @ n > 0) else n, x["eta"], method)

    def best(x, loops):
        times = []
        with np.errstate(all="ignore"):
            for _ in range(repeat):
                start = time.perf_counter()
                for _ in range(loops):
                    kernel(x)
                times.append((time.perf_counter() - start) / loops)
        return min(times)

    return best(big, 1) / n, best(one, 200)


# === The whole report === #

MIN_RAYS = 100          # --rays: fewer is no timing (and 1-9 left `solve` with zero rays)
MAX_RAYS = 10_000_000   # --rays: more does not fit in memory (1e6 rays: ~0.5 GB at the peak)
OUTPUTS = ("report.md", "results.json", "error_vs_time.png")
NEEDS_MPMATH = 'the report needs mpmath: pip install "lesson[report]"'


def _rays(text):
    """--rays: an integer from MIN_RAYS to MAX_RAYS (an argparse type)."""
    import argparse

    try:
        value = int(text) if len(text) <= 40 else None
    except ValueError:
        value = None
    if value is None or not MIN_RAYS <= value <= MAX_RAYS:
        raise argparse.ArgumentTypeError(
            f"rays must be an integer from {MIN_RAYS} to {MAX_RAYS}, got {text[:40]!r}")
    return value


def add_arguments(parser):
    """The options of `python -m lesson report`."""
    parser.add_argument("--quick", action="store_true",
                        help="a small version (a few seconds): 1e4 rays for timing, "
                             "fewer seam and corner-cube rays")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="also write DIR/report.md, DIR/results.json, DIR/error_vs_time.png "
                             "(the plot needs matplotlib; without it, it is skipped with a note)")
    parser.add_argument("--rays", type=_rays, default=None,
                        help=f"rays per vectorised timing, {MIN_RAYS} to {MAX_RAYS:.0e} "
                             "(default 1e6, 1e4 with --quick)")


def _have(module):
    """Whether `module` can be imported (importlib.util.find_spec, looked up at call
    time; a finder that refuses it counts as absent)."""
    import importlib.util

    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def check_out(out):
    """--out DIR, checked before the run: DIR is created if need be and must
    take new files; raises InputError (one line) if not."""
    if out == "":
        raise _validate.InputError("--out: an empty directory name")
    path = Path(out)
    shown = repr(out)[1:-1] if not out.isprintable() else out
    if path.exists() and not path.is_dir():
        raise _validate.InputError(f"--out {shown}: exists and is not a directory")
    for parent in path.parents:
        if parent.exists() and not parent.is_dir():
            raise _validate.InputError(f"--out {shown}: {parent} is a file, not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise _validate.InputError(
            f"--out {shown}: cannot create the directory ({e.strerror or e})") from None
    except ValueError as e:
        raise _validate.InputError(f"--out {shown}: {e}") from None
    for name in OUTPUTS:
        target = path / name
        if target.exists() and not target.is_file():
            raise _validate.InputError(f"--out {shown}: {target} exists and is not a file")
        if target.exists() and not os.access(target, os.W_OK):
            raise _validate.InputError(f"--out {shown}: {target} is not writable")
    import tempfile

    try:
        with tempfile.TemporaryFile(dir=path, prefix=".lesson-report-"):
            pass
    except OSError as e:
        raise _validate.InputError(
            f"--out {shown}: cannot write there ({e.strerror or e})") from None
    return path


def run(args):
    """Run the report with the parsed `args`; prints the table, returns 0.

    Checked before anything is measured: mpmath is installed (else InputError
    `the report needs mpmath: pip install "lesson[report]"`), and --out.
    """
    if not _have("mpmath"):
        raise _validate.InputError(NEEDS_MPMATH)
    out = check_out(args.out) if args.out is not None else None
    plot_it = out is not None and _have("matplotlib")
    try:
        results = build(quick=args.quick, rays=args.rays, progress=sys.stderr)
    except ImportError as e:
        if getattr(e, "name", None) == "mpmath":
            raise _validate.InputError(NEEDS_MPMATH) from None
        raise
    text = render(results)
    from ..cli import output

    with output() as stdout:
        if stdout is not None:
            stdout.write(text + "\n")
    if out is not None:
        try:
            (out / "report.md").write_text(text + "\n", encoding="utf-8")
            (out / "results.json").write_text(
                json.dumps(_strict(results), indent=1, default=_json, allow_nan=False) + "\n",
                encoding="utf-8")
            written = [out / "report.md", out / "results.json"]
            if plot_it:
                plot(results, out / "error_vs_time.png")
                written.append(out / "error_vs_time.png")
        except OSError as e:
            raise _validate.InputError(
                f"--out {out}: cannot write ({e.strerror or e})") from None
        print(f"wrote {', '.join(map(str, written))}", file=sys.stderr)
        if not plot_it:
            print('note: error_vs_time.png skipped, it needs matplotlib: '
                  'pip install "lesson[plot]"', file=sys.stderr)
    return 0


def _strict(x):
    """`x` for strict JSON: a NaN or an infinity becomes the string "nan", "inf" or
    "-inf" (float() reads them back), never the NaN / Infinity tokens."""
    if isinstance(x, dict):
        return {k: _strict(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_strict(v) for v in x]
    if isinstance(x, (float, np.floating)) and not np.isfinite(x):
        return str(float(x))
    return x


def _json(x):
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    raise TypeError(type(x))


class _Progress:
    def __init__(self, stream, total):
        self.stream, self.total, self.done, self.start = stream, total, 0, time.perf_counter()

    def step(self, what):
        self.done += 1
        if self.stream is not None:
            bar = "#" * (30 * self.done // self.total)
            self.stream.write(f"\r[{bar:<30}] {self.done}/{self.total} "
                              f"{time.perf_counter() - self.start:5.1f}s {what:<28.28}")
            if self.done == self.total:
                self.stream.write("\n")
            self.stream.flush()


def build(quick=False, rays=None, progress=None):
    """Measure everything: a dict with "cases", "timing", "seams", "paths"."""
    n = rays or (10_000 if quick else 1_000_000)
    cases = catalogue.all_cases()
    seams = catalogue.SEAMS
    paths = catalogue.paths(quick=quick)
    seam_rays = 2_000 if quick else 20_000
    timed = {kind: next(c for c in cases if c.kind == kind) for kind in KINDS}
    steps = (len(cases) * len(DTYPES) + len(timed) * len(DTYPES) + len(seams)
             + len(paths) * len(SPAWN))
    bar = _Progress(progress, steps)
    rows = []
    for case in cases:
        for dtype in DTYPES:
            ref = exact(case, dtype)
            cond = conditioning(case, dtype)
            for method in KINDS[case.kind]:
                rows.append(measure(case, method, dtype, ref, cond))
            bar.step(f"{case.kind} {case.name}")
    timing = []
    for kind, case in timed.items():
        for dtype in DTYPES:
            for method in KINDS[kind]:
                m = n // 10 if (kind, method) == ("triangle", "solve") else n
                many, one = time_method(case, method, dtype, m, repeat=1 if quick else 3)
                timing.append({"kind": kind, "method": method, "dtype": np.dtype(dtype).name,
                               "per_ray": many, "one_ray": one, "rays": m})
            bar.step(f"timing {kind}")
    seam_rows = []
    for seam in seams:
        for method in triangle.METHODS:
            leaked, total = leaks(seam, method, seam_rays)
            seam_rows.append({"seam": seam.name, "method": method, "leaks": leaked,
                              "rays": total})
        bar.step(f"seam {seam.name}")
    path_rows = []
    for case in paths:
        for spawn in SPAWN:
            path_rows.append(check_path(case, spawn))
            bar.step(f"path {case.name} {spawn}")
    listing = [{"name": c.name, "kind": c.kind, "what": c.what, "why": c.why,
                "answer": c.answer} for c in cases]
    listing += [{"name": s.name, "kind": "seam", "what": s.what, "why": s.why,
                 "answer": "every ray hits: zero leaks"} for s in seams]
    listing += [{"name": p.name, "kind": "path", "what": p.what, "why": p.why,
                 "answer": p.answer} for p in paths]
    return {"quick": quick, "rays": n, "catalogue": listing, "cases": rows, "timing": timing,
            "seams": seam_rows, "paths": path_rows}


def _e(x):
    from ..numbers import fmt_error

    return fmt_error(x)


def render(results):
    """The report as Markdown text."""
    out = ["# Numerical robustness: error and time of every method", "",
           "err t, err p: relative error of t and of the hit point; err v: error of the unit "
           "direction leaving the surface; cond t, cond v: how far the exact t and direction "
           "move, relative, when the inputs move by one rounding unit; ok: the hit/miss (or "
           "refract/TIR) decision is right (flips: a move of one rounding unit changes the "
           "exact decision, so no method can be trusted with it). Error near cond is the best "
           "any method can do.", ""]
    out += ["## The catalogue", "", "| case | kind | what | why it is hard | exact answer |",
            "|---|---|---|---|---|"]
    out += ["| " + " | ".join(c[k].replace("|", "\\|") for k in
                              ("name", "kind", "what", "why", "answer")) + " |"
            for c in results.get("catalogue", [])]
    out += ["", "## Cases", "",
            "| case | kind | dtype | method | err t | cond t | err p | err v | cond v | ok | "
            "per ray | one ray |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    times = {(t["kind"], t["method"], t["dtype"]): t for t in results["timing"]}
    for r in results["cases"]:
        tm = times[r["kind"], r["method"], r["dtype"]]
        flips = " flips" if r.get("flips") else ""
        mark = "" if r["method"] != DEFAULTS[r["kind"]] else " *"
        out.append(f"| {r['case']} | {r['kind']} | {r['dtype']} | {r['method']}{mark} | "
                   f"{_e(r['err_t'])} | {_e(r.get('cond_t'))} | {_e(r['err_p'])} | "
                   f"{_e(r['err_v'])} | {_e(r.get('cond_v'))} | "
                   f"{'yes' if r['decision'] else 'NO'}{' NaN' if r['nan'] else ''}{flips} | "
                   f"{tm['per_ray'] * 1e9:.0f} ns | {tm['one_ray'] * 1e6:.0f} us |")
    out += ["", "\\* the default method. Times are per kind of surface and method (the "
            "first case of each kind), below.", "", "## Time per ray", "",
            f"Vectorised over {results['rays']:.0e} rays (1/10 as many for `solve`), and one "
            "ray through the same numpy code.", "",
            "| kind | method | dtype | per ray, vectorised | one ray |", "|---|---|---|---|---|"]
    for r in results["timing"]:
        out.append(f"| {r['kind']} | {r['method']} | {r['dtype']} | "
                   f"{r['per_ray'] * 1e9:.1f} ns | {r['one_ray'] * 1e6:.1f} us |")
    out += ["", "## Seams: rays through shared edges and vertices", "",
            "| seam | method | leaks | rays |", "|---|---|---|---|"]
    for r in results["seams"]:
        out.append(f"| {r['seam']} | {r['method']} | {r['leaks']} | {r['rays']} |")
    out += ["", "## Long paths (default intersection methods, float64)", "",
            "| case | spawn | ok | details |", "|---|---|---|---|"]
    for r in results["paths"]:
        details = ", ".join(f"{k}={_fmt_detail(v)}" for k, v in r.items()
                            if k not in ("case", "spawn", "ok", "dtype"))
        out.append(f"| {r['case']} | {r['spawn']} | {'yes' if r['ok'] else 'NO'} | {details} |")
    out += ["", "## Defaults against the textbook methods", ""] + summary(results)
    return "\n".join(out)


def _fmt_detail(v):
    return f"{v:.2g}" if isinstance(v, float) else str(v)


def summary(results):
    """Worst error per kind for the default and the textbook method, with times (Markdown)."""
    lines = ["worst err, well-cond.: over the well-conditioned cases (stable decision, "
             "cond < 1000 eps); worst err, all: over every case with a stable decision; "
             "err/cond: the worst error in units of max(cond, eps) (<= 1: as good as the "
             "problem allows). A wrong decision or a NaN counts as error 1.", "",
             "| kind | method | dtype | worst err, well-cond. | worst err, all | worst err/cond | "
             "wrong decisions | NaN | per ray (vectorised) | one ray |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for kind in KINDS:
        for role in (DEFAULTS, TEXTBOOK):
            method = role[kind]
            for dtype in ("float64", "float32"):
                rows = [r for r in results["cases"] if r["kind"] == kind
                        and r["method"] == method and r["dtype"] == dtype]
                stable = [r for r in rows if not r.get("flips")]
                worst = max((_worst(r) for r in stable if _well_conditioned(r)), default=None)
                worst_all = max((_worst(r) for r in stable), default=None)
                ratio = max((_ratio(r) for r in stable), default=None)
                wrong = sum(not r["decision"] for r in stable)
                nans = sum(r["nan"] for r in rows)
                tm = next(t for t in results["timing"] if t["kind"] == kind
                          and t["method"] == method and t["dtype"] == dtype)
                lines.append(f"| {kind} | {method} | {dtype} | {_e(worst)} | {_e(worst_all)} | "
                             f"{_ratio_text(ratio)} | "
                             f"{wrong}/{len(stable)} | {nans} | {tm['per_ray'] * 1e9:.1f} ns | "
                             f"{tm['one_ray'] * 1e6:.1f} us |")
    return lines


def _well_conditioned(r):
    eps = float(np.finfo(r["dtype"]).eps)
    conds = [c for c in (r.get("cond_t"), r.get("cond_v")) if c is not None and c == c]
    return not r.get("flips") and all(c < 1e3 * eps for c in conds)


def _ratio(r):
    """The row's worst error over its conditioning limit (never below one rounding unit)."""
    eps = float(np.finfo(r["dtype"]).eps)
    if not r["decision"] or r["nan"]:
        return float("inf")
    out = 0.0
    for err, cond in ((r["err_t"], r.get("cond_t")), (r["err_v"], r.get("cond_v"))):
        if err is not None:
            out = max(out, err / max(cond if cond == cond and cond is not None else 0, eps))
    return out


def _ratio_text(x):
    if x is None:
        return "-"
    return "wrong/NaN" if x == float("inf") else f"{x:.2g}"


def _worst(r):
    """The row's error as one number: 1 (100 %) for a wrong decision or a NaN."""
    if not r["decision"] or r["nan"]:
        return 1.0
    errs = [e for e in (r["err_t"], r["err_v"]) if e is not None]
    return min(max(errs, default=0.0), 1.0)


def plot(results, path):
    """error_vs_time.png: log-log worst error against time per ray, a panel per kind."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    unit = {"float64": np.finfo(np.float64).eps / 2, "float32": np.finfo(np.float32).eps / 2}
    for ax, kind in zip(axes.flat, KINDS):
        xs = []
        for k, method in enumerate(KINDS[kind]):
            for j, (dtype, marker) in enumerate((("float64", "o"), ("float32", "s"))):
                rows = [r for r in results["cases"] if r["kind"] == kind
                        and r["method"] == method and r["dtype"] == dtype
                        and _well_conditioned(r)]
                err = max((_worst(r) for r in rows), default=np.nan)
                tm = next(t for t in results["timing"] if t["kind"] == kind
                          and t["method"] == method and t["dtype"] == dtype)
                x, y = tm["per_ray"] * 1e9, max(err, unit[dtype] / 8)
                xs.append(x)
                ax.loglog(x, y, marker, color=f"C{k}", markersize=10, markeredgecolor="black")
                star = " *" if method == DEFAULTS[kind] else ""
                # Labels fan out to the right, one line per method and dtype,
                # so that points on top of each other stay readable.
                ax.annotate(f"{method}{star} ({dtype})", (x, y), textcoords="offset points",
                            xytext=(9, -6 - 11 * (2 * k + j) if y > 1e-3 else 2 + 11 * j),
                            fontsize=8, color=f"C{k}",
                            arrowprops={"arrowstyle": "-", "color": "0.7", "lw": 0.5})
        for dtype, ls in (("float64", "--"), ("float32", ":")):
            ax.axhline(unit[dtype], color="grey", lw=0.8, ls=ls)
            ax.text(min(xs) / 1.9, unit[dtype] * 2, f"{dtype} rounding unit", fontsize=7,
                    color="grey")
        ax.axhspan(0.5, 3, color="red", alpha=0.08)
        ax.text(min(xs) / 1.9, 1.3, "wrong hit/miss, TIR or NaN", fontsize=7, color="darkred")
        ax.set_xlim(min(xs) / 2, max(xs) * 6)
        ax.set_ylim(1e-18, 3)
        ax.set_title(kind, fontsize=12, pad=10)
        ax.set_xlabel("time per ray, vectorised over many rays (ns)")
        ax.set_ylabel("worst relative error")
        ax.grid(True, which="major", alpha=0.3)
    handles = [Line2D([], [], marker="o", ls="", color="grey", markeredgecolor="black",
                      label="float64"),
               Line2D([], [], marker="s", ls="", color="grey", markeredgecolor="black",
                      label="float32")]
    fig.legend(handles=handles, loc="upper right", fontsize=9)
    fig.suptitle("What robustness costs: worst error on the well-conditioned stiff cases "
                 "against time per ray\n(lower is more accurate, left is faster; * marks the "
                 "default method)", fontsize=11)
    fig.tight_layout(rect=(0, 0, 0.94, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)
