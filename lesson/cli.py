"""The command line: `python -m lesson trace SCENE.json`, `render`, `report` and `compile`.

    python -m lesson trace examples/exercise4.json            # the table, 4 decimals
    python -m lesson trace examples/exercise4.json --json     # machine-readable
    python -m lesson trace exercise6                          # a scene shipped with lesson
    python -m lesson trace - < scene.json                     # the scene on standard input
    python -m lesson trace exercise6 --fresnel sample --seed 1   # Fresnel's dice at glass
    python -m lesson tree scene.json --wavelength 486.13      # the ray tree and its power
    python -m lesson render exercise6 --out picture.png       # a picture of the scene
    python -m lesson report --quick                           # error against run time
    python -m lesson compile                                  # numba's first compile, once

Bad input (a malformed scene file, a zero direction, an option out of range)
is one line on stderr naming the file or the option, and exit status 2; see
`lesson.tracer.scenefile` for what a scene file may hold (at most 10 MiB, max_bounces
at most 100000). `--digits` is 0 to 17, `--max-bounces` 0 to 100000, `--wavelength`
a number of nm > 0 (for glass given as a material), `--fresnel` refract (the
default) or sample (reflect at glass with Fresnel's probability), `--seed` 0 to
2**63 - 1. The table and the JSON give per event the angles (cosines in the
JSON, null where there is none), Fresnel's R and the power carried.

`tree` prints the ray tree of the scene's ray (`Scene.trace_tree`: both branches
at every glass surface), one segment a line, and where the power went;
`--min-power` is a number in (0, 1], `--max-depth` 0 to 1000.

`render` writes a PNG (it needs matplotlib: `pip install "lesson[plot]"`);
`--size WxH` is 1 to 4096 each way, `--camera` six numbers (the eye, then the
point looked at), `--samples` 1 to 16 (k x k rays per pixel); all checked, and
--out too, before anything is rendered.

The report needs mpmath; without it, it says so in one line,
`error: the report needs mpmath: pip install "lesson[report]"`, exit status 2.
Its `--out DIR` is checked before the run starts; without matplotlib the plot
is skipped with a note.

`compile` compiles the numba engine (`lesson.tracer.precompile`), which a
fresh install otherwise does bit by bit at its first traces (about a minute in
all on the course's machine): run it once after installing, as the user who
will run the notebooks. It prints each step's time and where numba keeps the
code; without numba, that there is nothing to compile.

Exit status: 0 done, 2 bad input (or an internal error: one line that says it
is a bug in lesson; LESSON_DEBUG=1 shows the traceback), 130 interrupted
(Ctrl-C: the line `interrupted`), 141 the reader of stdout went away
(`| head -1`: a quiet exit, like a program killed by SIGPIPE).
"""

import argparse
import contextlib
import json
import math
import os
import re
import sys
from importlib.resources import files
from pathlib import Path

from ._validate import InputError

MAX_DIGITS = 17  # decimals in the table: float64 needs at most 17 significant digits
MAX_DEPTH = 1000  # tree --max-depth: past it the power left is below any min_power
FRESNEL = (
    "refract",
    "sample",
)  # as lesson.tracer.scene.FRESNEL (not imported: the CLI loads lazily)
LIGHT = ("cos_i", "cos_t", "R", "power")  # a Path's per-event light, in the JSON
SHIPPED = ("exercise4", "exercise6")


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error: `prog: error: message (see --help)`, exit 2."""

    def error(self, message):
        _say(f"{self.prog}: error: {message} (see {self.prog} --help)")
        raise SystemExit(2)


def bounded_int(low, high, what):
    """An argparse type: an integer from low to high, named `what` in the error."""

    def parse(text):
        try:
            if len(text) > 40:
                raise ValueError
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{what} must be an integer from {low} to {high}, got {text[:40]!r}"
            ) from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"{what} must be an integer from {low} to {high}, got {value}"
            )
        return value

    parse.__name__ = what
    return parse


def build_parser():
    """The argument parser of `python -m lesson`."""
    from .tracer.scene import FRESNEL
    from .tracer.scenefile import MAX_BOUNCES

    parser = _Parser(prog="python -m lesson", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    trace = sub.add_parser("trace", help="trace the ray of a scene file and print its bounces")
    trace.add_argument(
        "scene",
        help="a scene JSON file, the name of a shipped example "
        f"({', '.join(SHIPPED)}), or - for standard input",
    )
    trace.add_argument("--json", action="store_true", help="print JSON instead of a table")
    trace.add_argument(
        "--digits",
        type=bounded_int(0, MAX_DIGITS, "digits"),
        default=4,
        help=f"decimals in the table, 0 to {MAX_DIGITS} (default 4)",
    )
    trace.add_argument(
        "--max-bounces",
        type=bounded_int(0, MAX_BOUNCES, "max_bounces"),
        default=None,
        help=f"override the scene's max_bounces (0 to {MAX_BOUNCES})",
    )
    light_arguments(trace)
    trace.add_argument(
        "--fresnel",
        choices=FRESNEL,
        default="refract",
        help="at glass: refract unless totally reflected (default), or sample: reflect "
        "with Fresnel's probability R",
    )
    trace.add_argument(
        "--seed",
        type=bounded_int(0, 2**63 - 1, "seed"),
        default=None,
        help="the seed of --fresnel sample, 0 to 2**63 - 1 (default: a new one each run)",
    )
    tree_arguments(
        sub.add_parser("tree", help="the ray tree of a scene file's ray, with its power")
    )
    report = sub.add_parser("report", help="error against run time of every method")
    report_arguments(report)
    render_arguments(sub.add_parser("render", help="render a picture of a scene file as a PNG"))
    sub.add_parser("compile", help="compile the numba engine now, rather than at the first trace")
    return parser


def main(argv=None):
    """Run the command line on `argv` (default sys.argv[1:]); returns the exit status.

    Errors in the arguments raise SystemExit(2) after one line on stderr, as
    argparse does.
    """
    state = {}
    try:
        return _run(argv, state)
    except Exception as e:  # a last resort: one line, but say that it is a bug
        if os.environ.get("LESSON_DEBUG"):
            raise
        scene = getattr(state.get("args"), "scene", None)
        where = f"{_display(scene)}: " if scene is not None else ""
        _say(
            f"error: {where}internal error ({type(e).__name__}: {_one_line(e)}); this is a bug "
            "in lesson, please report it (LESSON_DEBUG=1 shows the traceback)"
        )
        return 2


def _run(argv, state):
    try:
        args = state["args"] = build_parser().parse_args(argv)
        if args.command == "trace":
            return _trace(args)
        if args.command == "tree":
            return _tree(args)
        if args.command == "render":
            return run_render(args)
        if args.command == "compile":
            return _compile()
        return run_report(args)
    except InputError as e:
        _say(f"error: {e}")
        return 2
    except BrokenPipeError:
        _quiet_stdout()
        return 141
    except KeyboardInterrupt:
        _say("interrupted")
        return 130
    except MemoryError:
        _say("error: out of memory")
        return 2


@contextlib.contextmanager
def output():
    """Around writing to stdout: an OSError other than a broken pipe (a full
    disk, a terminal gone) becomes InputError("cannot write the output ...")."""
    try:
        yield sys.stdout
        if sys.stdout is not None:
            sys.stdout.flush()
    except BrokenPipeError:
        raise
    except OSError as e:
        _quiet_stdout()
        raise InputError(f"cannot write the output ({e.strerror or e})") from None


def _trace(args):
    import numpy as np

    from .tracer.scenefile import SceneFileError, load_scene

    path = _scene_path(args.scene)
    name = _display(path)
    scene, p0, v0, max_bounces = load_scene(path)
    if args.max_bounces is not None:
        max_bounces = args.max_bounces
    if max_bounces * len(scene.objects) > 10**6 and sys.stderr is not None and sys.stderr.isatty():
        _say(
            f"tracing up to {max_bounces} bounces among {len(scene.objects)} objects "
            "(Ctrl-C stops) ..."
        )
    try:
        with np.errstate(all="ignore"):
            result = scene.trace(
                p0, v0, max_bounces, wavelength=args.wavelength, fresnel=args.fresnel,
                seed=args.seed,
            )  # fmt: skip
    except SceneFileError:
        raise
    except InputError as e:
        raise SceneFileError(f"{name}: {e}") from None
    finite = np.all(np.isfinite(result.points), axis=1) & np.all(
        np.isfinite(result.directions), axis=1
    )
    if not finite.all():
        k = int(np.flatnonzero(~finite)[0])
        raise SceneFileError(
            f"{name}: the trace overflowed float64 at event {k + 1} (are the "
            "coordinates too large?)"
        )
    with output() as out:
        if out is None:
            return 0
        if args.json:
            _write_json(out, result)
        else:
            out.write(f"{len(result)} bounce(s); object k is the k-th in the file\n")
            out.write(result.table(args.digits) + "\n")
    return 0


def _compile():
    from .tracer.precompile import cache_folder, compile_all

    with output() as out:

        def say(what, seconds):
            if out is not None:
                out.write(f"{what}: {seconds:.1f} s\n")
                out.flush()

        steps = compile_all(say)
        if out is None:
            return 0
        if not steps:
            out.write("numba is not installed (or LESSON_NUMBA=0): nothing to compile\n")
        else:
            total = sum(seconds for _, seconds in steps)
            out.write(f"done in {total:.1f} s; numba keeps the code in {cache_folder()}\n")
    return 0


def _write_json(out, result):
    """The path as strict JSON (allow_nan=False), written event by event."""
    from .tracer.scene import LIGHT

    def dumps(x):
        return json.dumps(x, allow_nan=False)

    out.write("{\n")
    out.write(f'  "p0": {dumps(result.p0.tolist())},\n')
    out.write(f'  "v0": {dumps(result.v0.tolist())},\n')
    out.write(f'  "bounces": {len(result)},\n')
    out.write('  "events": [')
    light = zip(result.cos_i, result.cos_t, result.R, result.power)
    for k, (p, v, j, e, values) in enumerate(
        zip(result.points, result.directions, result.hits, result.events, light)
    ):
        event = {"index": int(j), "event": e, "point": p.tolist(), "direction": v.tolist()}
        # The light at the event; NaN (no refracted ray, say) is null.
        for key, x in zip(LIGHT, values):
            event[key] = float(x) if math.isfinite(x) else None
        out.write(("," if k else "") + "\n    " + dumps(event))
    out.write("\n  ]\n}\n" if len(result) else "]\n}\n")


def wavelength_nm(text):
    """--wavelength (an argparse type): a finite number of nm > 0."""
    try:
        value = float(text) if len(text) <= 40 else math.nan
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(
            f"wavelength must be a number of nm > 0, got {text[:40]!r}"
        )
    return value


def light_arguments(parser):
    """--wavelength, shared by trace and tree."""
    parser.add_argument(
        "--wavelength",
        type=wavelength_nm,
        default=None,
        metavar="NM",
        help="the wavelength in nm, for glass given as a material (default 587.56)",
    )


def tree_arguments(parser):
    """The options of `python -m lesson tree`."""
    parser.add_argument(
        "scene",
        help="a scene JSON file, the name of a shipped example "
        f"({', '.join(SHIPPED)}), or - for standard input",
    )
    parser.add_argument(
        "--digits",
        type=bounded_int(0, MAX_DIGITS, "digits"),
        default=4,
        help=f"decimals in the table, 0 to {MAX_DIGITS} (default 4)",
    )
    light_arguments(parser)
    parser.add_argument(
        "--min-power",
        type=_min_power,
        default=1e-6,
        help="cut off branches carrying less than this, in (0, 1] (default 1e-6)",
    )
    parser.add_argument(
        "--max-depth",
        type=bounded_int(0, MAX_DEPTH, "max_depth"),
        default=32,
        help=f"cut off branches after this many events, 0 to {MAX_DEPTH} (default 32)",
    )


def _min_power(text):
    """--min-power (an argparse type): a number in (0, 1]."""
    try:
        value = float(text) if len(text) <= 40 else math.nan
    except ValueError:
        value = math.nan
    if not 0 < value <= 1:
        raise argparse.ArgumentTypeError(f"min_power must be a number in (0, 1], got {text[:40]!r}")
    return value


def _tree(args):
    import numpy as np

    from .tracer.scenefile import SceneFileError, load_scene

    path = _scene_path(args.scene)
    name = _display(path)
    scene, p0, v0, _ = load_scene(path)
    try:
        with np.errstate(all="ignore"):
            tree = scene.trace_tree(p0, v0, args.min_power, args.max_depth, args.wavelength)
    except SceneFileError:
        raise
    except InputError as e:
        raise SceneFileError(f"{name}: {e}") from None
    if not (np.all(np.isfinite(tree.start)) and np.all(np.isfinite(tree.direction))):
        raise SceneFileError(
            f"{name}: the trace overflowed float64 (are the coordinates too large?)"
        )
    with output() as out:
        if out is not None:
            out.write(f"{len(tree)} segment(s); object k is the k-th in the file\n")
            out.write(tree.table(args.digits) + "\n")
    return 0


def _scene_path(scene):
    """The file to read: `scene` itself, or a shipped example by its name."""
    if scene == "-":
        return scene
    if re.fullmatch(r"[A-Za-z0-9_-]+", scene):
        try:
            exists = os.path.lexists(scene)
        except (OSError, ValueError):
            exists = True
        try:
            shipped = files("lesson") / "examples" / f"{scene}.json"
            if not exists and shipped.is_file():
                return shipped
        except (OSError, ValueError):  # a name too long for the file system
            pass
    return scene


def _display(scene):
    from .tracer.scenefile import display_name

    return "<stdin>" if scene == "-" else display_name(scene)


def _one_line(e):
    text = " ".join(str(e).split())
    return text if len(text) <= 200 else text[:197] + "..."


def _say(line):
    """One line on stderr (if there is a stderr)."""
    stream = sys.stderr
    if stream is None:
        return
    try:
        stream.write(line + "\n")
        stream.flush()
    except (OSError, ValueError):
        pass


def _quiet_stdout():
    """After a broken pipe: point stdout at /dev/null so that the interpreter's
    last flush cannot raise again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


# === python -m lesson report: its options, --out and the files it writes === #

MIN_RAYS = 100  # --rays: fewer is no timing (and 1-9 left `solve` with zero rays)
MAX_RAYS = 10_000_000  # --rays: more does not fit in memory (1e6 rays: ~0.5 GB at the peak)
OUTPUTS = ("report.md", "results.json", "error_vs_time.png")
NEEDS_MPMATH = 'the report needs mpmath: pip install "lesson[report]"'


def _rays(text):
    """--rays: an integer from MIN_RAYS to MAX_RAYS (an argparse type)."""
    try:
        value = int(text) if len(text) <= 40 else None
    except ValueError:
        value = None
    if value is None or not MIN_RAYS <= value <= MAX_RAYS:
        raise argparse.ArgumentTypeError(
            f"rays must be an integer from {MIN_RAYS} to {MAX_RAYS}, got {text[:40]!r}"
        )
    return value


def report_arguments(parser):
    """The options of `python -m lesson report`."""
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a small version (a few seconds): 1e4 rays for timing, "
        "fewer seam and corner-cube rays",
    )
    parser.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="also write DIR/report.md, DIR/results.json, DIR/error_vs_time.png "
        "(the plot needs matplotlib; without it, it is skipped with a note)",
    )
    parser.add_argument(
        "--rays",
        type=_rays,
        default=None,
        help=f"rays per vectorised timing, {MIN_RAYS} to {MAX_RAYS:.0e} "
        "(default 1e6, 1e4 with --quick)",
    )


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
        raise InputError("--out: an empty directory name")
    path = Path(out)
    shown = repr(out)[1:-1] if not out.isprintable() else out
    if path.exists() and not path.is_dir():
        raise InputError(f"--out {shown}: exists and is not a directory")
    for parent in path.parents:
        if parent.exists() and not parent.is_dir():
            raise InputError(f"--out {shown}: {parent} is a file, not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(
            f"--out {shown}: cannot create the directory ({e.strerror or e})"
        ) from None
    except ValueError as e:
        raise InputError(f"--out {shown}: {e}") from None
    for name in OUTPUTS:
        target = path / name
        if target.exists() and not target.is_file():
            raise InputError(f"--out {shown}: {target} exists and is not a file")
        if target.exists() and not os.access(target, os.W_OK):
            raise InputError(f"--out {shown}: {target} is not writable")
    import tempfile

    try:
        with tempfile.TemporaryFile(dir=path, prefix=".lesson-report-"):
            pass
    except OSError as e:
        raise InputError(f"--out {shown}: cannot write there ({e.strerror or e})") from None
    return path


def run_report(args):
    """Run the report with the parsed `args`; prints the table, returns 0.

    Checked before anything is measured: mpmath is installed (else InputError
    `the report needs mpmath: pip install "lesson[report]"`), and --out.
    """
    if not _have("mpmath"):
        raise InputError(NEEDS_MPMATH)
    out = check_out(args.out) if args.out is not None else None
    plot_it = out is not None and _have("matplotlib")
    from .numerics import report, tables

    try:
        results = report.build(quick=args.quick, rays=args.rays, progress=sys.stderr)
    except ImportError as e:
        if getattr(e, "name", None) == "mpmath":
            raise InputError(NEEDS_MPMATH) from None
        raise
    text = tables.render(results)
    with output() as stdout:
        if stdout is not None:
            stdout.write(text + "\n")
    if out is not None:
        try:
            (out / "report.md").write_text(text + "\n", encoding="utf-8")
            (out / "results.json").write_text(
                json.dumps(_strict(results), indent=1, default=_json, allow_nan=False) + "\n",
                encoding="utf-8",
            )
            written = [out / "report.md", out / "results.json"]
            if plot_it:
                tables.plot(results, out / "error_vs_time.png")
                written.append(out / "error_vs_time.png")
        except OSError as e:
            raise InputError(f"--out {out}: cannot write ({e.strerror or e})") from None
        print(f"wrote {', '.join(map(str, written))}", file=sys.stderr)
        if not plot_it:
            print(
                'note: error_vs_time.png skipped, it needs matplotlib: pip install "lesson[plot]"',
                file=sys.stderr,
            )
    return 0


def _strict(x):
    """`x` for strict JSON: a NaN or an infinity becomes the string "nan", "inf" or
    "-inf" (float() reads them back), never the NaN / Infinity tokens."""
    import numpy as np

    if isinstance(x, dict):
        return {k: _strict(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_strict(v) for v in x]
    if isinstance(x, (float, np.floating)) and not np.isfinite(x):
        return str(float(x))
    return x


def _json(x):
    import numpy as np

    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    raise TypeError(type(x))


# === python -m lesson render: a picture of a scene file === #

NEEDS_MATPLOTLIB = 'render needs matplotlib to write the PNG: pip install "lesson[plot]"'


def _image_size(text):
    """--size WxH (an argparse type): two integers from 1 to MAX_SIZE."""
    from .tracer.camera import MAX_SIZE

    match = re.fullmatch(r"\s*(\d{1,9})\s*[xX]\s*(\d{1,9})\s*", text) if len(text) <= 40 else None
    if not match or not all(1 <= int(g) <= MAX_SIZE for g in match.groups()):
        raise argparse.ArgumentTypeError(
            f"size must be WIDTHxHEIGHT, each an integer from 1 to {MAX_SIZE}, got {text[:40]!r}"
        )
    return int(match.group(1)), int(match.group(2))


def _camera_text(text):
    """--camera ex,ey,ez,lx,ly,lz (an argparse type): the eye, then the point looked at."""
    import math

    parts = text.split(",") if len(text) <= 400 else []
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 6 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            "camera must be six finite numbers ex,ey,ez,lx,ly,lz (the eye, then the point "
            f"looked at), got {text[:40]!r}"
        )
    if values[:3] == values[3:]:
        raise argparse.ArgumentTypeError(
            f"camera: the eye and the point looked at are the same, {text[:40]!r}"
        )
    return values[:3], values[3:]


def render_arguments(parser):
    """The options of `python -m lesson render`."""
    from .tracer.camera import MAX_SAMPLES
    from .tracer.scenefile import MAX_BOUNCES

    parser.add_argument(
        "scene",
        help="a scene JSON file, the name of a shipped example "
        f"({', '.join(SHIPPED)}), or - for standard input",
    )
    parser.add_argument("--out", metavar="PNG", required=True, help="the PNG file to write")
    parser.add_argument(
        "--size",
        type=_image_size,
        default=(640, 480),
        help="WIDTHxHEIGHT in pixels (default 640x480)",
    )
    parser.add_argument(
        "--camera",
        type=_camera_text,
        default=None,
        metavar="EX,EY,EZ,LX,LY,LZ",
        help="the eye and the point it looks at (default: a view that frames the scene)",
    )
    parser.add_argument(
        "--samples",
        type=bounded_int(1, MAX_SAMPLES, "samples"),
        default=2,
        help=f"k: k x k rays per pixel, 1 to {MAX_SAMPLES} (default 2)",
    )
    parser.add_argument(
        "--max-bounces",
        type=bounded_int(0, MAX_BOUNCES, "max_bounces"),
        default=None,
        help="events per ray (default: the scene's max_bounces, at most 16)",
    )


def check_png_out(out):
    """--out FILE, checked before rendering: a writable file path (not a
    directory, its folder existing); raises InputError (one line) if not."""
    shown = repr(out)[1:-1] if not out.isprintable() else out
    if out == "":
        raise InputError("--out: an empty file name")
    path = Path(out)
    try:
        if path.is_dir():
            raise InputError(f"--out {shown}: is a directory, not a file")
        for parent in path.parents:
            if parent.exists() and not parent.is_dir():
                raise InputError(f"--out {shown}: {parent} is a file, not a directory")
        folder = path.parent
        if not folder.is_dir():
            raise InputError(f"--out {shown}: the folder {folder} does not exist")
        if path.exists() and not os.access(path, os.W_OK):
            raise InputError(f"--out {shown}: is not writable")
        if not os.access(folder, os.W_OK):
            raise InputError(f"--out {shown}: cannot write in {folder}")
    except InputError:
        raise
    except (OSError, ValueError) as e:
        raise InputError(f"--out {shown}: {getattr(e, 'strerror', None) or e}") from None
    return path


def run_render(args):
    """Render the scene file to the PNG --out; returns 0. Everything is checked first."""
    if not _have("matplotlib"):
        raise InputError(NEEDS_MATPLOTLIB)
    out = check_png_out(args.out)
    from .tracer.camera import Camera
    from .tracer.render import DEFAULT_BOUNCES, render
    from .tracer.scenefile import SceneFileError, load_scene

    path = _scene_path(args.scene)
    name = _display(path)
    scene, _, _, max_bounces = load_scene(path)
    if args.max_bounces is not None:
        max_bounces = args.max_bounces
    else:
        max_bounces = min(max_bounces, DEFAULT_BOUNCES)
    width, height = args.size
    try:
        if args.camera is None:
            camera = Camera.framing(scene, width=width, height=height)
        else:
            camera = Camera(*args.camera, width=width, height=height)
    except InputError as e:
        raise InputError(f"--camera: {e}") from None
    try:
        image = render(scene, camera, samples=args.samples, max_bounces=max_bounces)
    except SceneFileError:
        raise
    except InputError as e:
        raise SceneFileError(f"{name}: {e}") from None
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    try:
        plt.imsave(out, image, format="png")
    except OSError as e:
        raise InputError(f"--out {args.out}: cannot write ({e.strerror or e})") from None
    print(f"wrote {out} ({width}x{height}, {args.samples}x{args.samples} samples)", file=sys.stderr)
    return 0
