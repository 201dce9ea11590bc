"""Scenes as JSON files, for the command line.

    {
      "objects": [
        {"type": "triangle", "q1": [1, 0, 0], "q2": [5, 2, 3], "q3": [3, 5, 3]},
        {"type": "sphere", "center": [0, 0, 0], "r": 1, "glass": 1.5},
        {"type": "plane", "point": [0, 0, -5], "normal": [0, 0, 1]}
      ],
      "ray": {"p0": [1, 0, -2], "v0": [1, 1, 5]},
      "max_bounces": 100,
      "methods": {"sphere": "robust", "triangle": "watertight"},
      "spawn": "exclude"
    }

"glass" (a sphere's refractive index, or the name of a material such as "water"
or "N-BK7": see `lesson.Material`; null: a mirror), "reflectivity" (the
fraction of the power a mirror reflects, default 1), "max_bounces",
"methods", "spawn" and "description" (a string) are optional. Every mistake
raises `SceneFileError`, one line naming the file and the field.

A mesh (`lesson.Mesh`, a mirror, or glass if it is a closed solid and has
"glass") is given inline or as a file:

    {"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": [[0, 1, 2]]}
    {"type": "mesh", "file": "octahedron.obj"}

"faces" are lists of three integer indices into "vertices" (from 0). "file"
(OBJ, STL, PLY or OFF, by its extension) is relative to the scene file's
directory, read up to `MAX_MESH_BYTES` (64 MiB: about 1e6 faces as OBJ
text, 1.3e6 as binary STL), and parsed by trimesh (the `mesh` extra; without
it, a one-line error naming the extra). A
scene read from standard input cannot name files.

What is accepted, and what is refused:

- Text: UTF-8, with or without a byte order mark, or UTF-16 / UTF-32 with a
  byte order mark (what PowerShell's `>` writes). Never the locale's encoding.
  Anything else ("binary junk") is refused as not UTF-8 or UTF-16 text.
- Size: at most `MAX_BYTES` (10 MiB); a larger file, or an endless stream such
  as /dev/zero, is refused after reading MAX_BYTES + 1 bytes. A FIFO nobody
  writes to is refused after `FIFO_WAIT` seconds. "-" reads standard input.
- Strict JSON: no NaN / Infinity tokens, no duplicate keys, nesting no deeper
  than Python's json can decode.
- Numbers: a JSON number (never a string such as "1", never true / false),
  finite as a float64: 1e400 and an integer hundreds of digits long are "too
  large". Points and vectors are lists of exactly three numbers.
- "max_bounces": an integer from 0 to `MAX_BOUNCES` (100000). A ray trapped
  between two mirrors bounces until then: at the limit that is about 3 s and
  200 MB of memory for `python -m lesson trace` with numba, 14 s and 130 MB
  with the numpy backend (measured, two parallel planes and a ray nearly at
  right angles; most of it the table of 100000 lines).
"""

import json
import math
import os
import select
import stat
import sys

import numpy as np

from .._validate import InputError
from .kinds import KINDS
from .scene import MAX_BOUNCES, Scene  # MAX_BOUNCES: in the file or on the command line

MAX_BYTES = 10 * 2**20  # the largest scene file read, in bytes (10 MiB)
MAX_MESH_BYTES = 64 * 2**20  # ... and mesh file a scene names (64 MiB: some 1e6 faces)
# What read_bytes reads, and the name of its limit in this module.
_LIMITS = {"scene file": "MAX_BYTES", "mesh file": "MAX_MESH_BYTES"}
MAX_DIGITS = 400  # an integer longer than this is "too large" (float64 ends at 309)
FIFO_WAIT = 3.0  # seconds to wait for the first byte from a FIFO

# Per kind: its class, its required and its optional fields (see lesson.tracer.kinds).
FIELDS = {name: (cls, cls.fields, cls.optional) for name, cls in KINDS.items()}
TOP = {"objects", "ray", "max_bounces", "methods", "spawn", "description"}
_BOMS = (
    (b"\x00\x00\xfe\xff", "utf-32-be"),
    (b"\xff\xfe\x00\x00", "utf-32-le"),
    (b"\xef\xbb\xbf", "utf-8-sig"),
    (b"\xfe\xff", "utf-16-be"),
    (b"\xff\xfe", "utf-16-le"),
)


class SceneFileError(InputError):
    """A scene file that cannot be read: the message names the file and the field."""


def display_name(path):
    """`path` as text for a one-line message: control characters and
    undecodable bytes escaped, so a file name never breaks the line."""
    name = os.fsdecode(path) if isinstance(path, (str, bytes, os.PathLike)) else str(path)
    return name if name.isprintable() else repr(name)[1:-1]


def load_scene(path):
    """Read a scene file: returns (scene, p0, v0, max_bounces).

    `path` is a file name, "-" for standard input, or an importlib.resources
    Traversable.

    >>> from importlib.resources import files
    >>> scene, p0, v0, max_bounces = load_scene(files("lesson") / "examples" / "exercise4.json")
    >>> len(scene.objects), p0, v0, max_bounces
    (2, [1.0, 0.0, -2.0], [1.0, 1.0, 5.0], 100)
    """
    name = "<stdin>" if path == "-" else display_name(path)
    data = decode(read_bytes(path, name), name)
    base = None  # where a mesh's "file" is looked for: the scene file's directory
    if hasattr(path, "parent"):
        base = path.parent
    elif isinstance(path, (str, bytes, os.PathLike)) and path != "-":
        base = os.path.dirname(os.fsdecode(path))
    return parse_scene(data, name, base)


# === Bytes: at most MAX_BYTES of them === #


def read_bytes(path, name=None, what="scene file"):
    """The bytes of `path` ("-": standard input), refusing more than MAX_BYTES (a
    "mesh file": MAX_MESH_BYTES)."""
    name = display_name(path) if name is None else name
    try:
        if path == "-":
            stream = sys.stdin.buffer if sys.stdin is not None else None
            if stream is None:
                raise SceneFileError(f"{name}: there is no standard input to read")
            return _limited(stream.read, name, what)
        if not isinstance(path, (str, bytes, os.PathLike)):  # a Traversable
            with path.open("rb") as f:
                return _limited(f.read, name, what)
        return _read_file(path, name, what)
    except SceneFileError:
        raise
    except OSError as e:
        reason = e.strerror or str(e)
        raise SceneFileError(f"{name}: cannot read the {what} ({reason})") from None
    except ValueError as e:  # an embedded NUL byte in the name, and the like
        raise SceneFileError(f"{name}: cannot read the {what} ({e})") from None


def _read_file(path, name, what):
    if os.fspath(path) in ("", b""):
        raise SceneFileError(f"'': cannot read the {what} (an empty file name)")
    # O_NONBLOCK: opening a FIFO must not wait for a writer (it is cleared below).
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise SceneFileError(f"{name}: cannot read the {what} (it is a directory)")
        if stat.S_ISFIFO(mode) and hasattr(select, "poll"):
            poll = select.poll()
            poll.register(fd, select.POLLIN)
            if not poll.poll(int(FIFO_WAIT * 1000)):
                raise SceneFileError(
                    f"{name}: cannot read the {what} (a FIFO that nothing "
                    f"was written to in {FIFO_WAIT:g} s)"
                )
        if getattr(os, "O_NONBLOCK", 0):
            os.set_blocking(fd, True)
        with os.fdopen(fd, "rb", closefd=False) as f:
            return _limited(f.read, name, what)
    finally:
        os.close(fd)


def _limited(read, name, what):
    limit = globals()[_LIMITS[what]]  # (looked up now: tests lower it)
    chunks, size = [], 0
    while size <= limit:
        chunk = read(min(2**20, limit + 1 - size))
        if not chunk:
            break
        chunks.append(chunk)
        size += len(chunk)
    if size > limit:
        raise SceneFileError(
            f"{name}: larger than {limit // 2**20} MiB, the limit for a "
            f"{what} (lesson.tracer.scenefile.{_LIMITS[what]})"
        )
    return b"".join(chunks)


# === Text, then strict JSON === #


def decode(raw, name="scene"):
    """Scene-file bytes to Python data: text by its byte order mark (UTF-8
    without one), then strict JSON. Every failure is a SceneFileError."""
    encoding = next((enc for bom, enc in _BOMS if raw.startswith(bom)), "utf-8")
    try:
        text = raw.decode(encoding)
    except UnicodeDecodeError as e:
        raise SceneFileError(
            f"{name}: not UTF-8 or UTF-16 text (read as {encoding}: byte "
            f"0x{raw[e.start]:02x} at offset {e.start} is invalid)"
        ) from None
    if text.startswith("\ufeff"):  # utf-16-le / -be and utf-32 keep the mark
        text = text[1:]
    if not text.strip():
        raise SceneFileError(f"{name}: the file is empty")
    if "\x00" in text and encoding == "utf-8":
        raise SceneFileError(
            f"{name}: not UTF-8 or UTF-16 text (it holds NUL bytes; UTF-16 needs a byte order mark)"
        )
    try:
        return json.loads(
            text,
            parse_constant=_constant,
            parse_int=_int,
            parse_float=_float,
            object_pairs_hook=_object_pairs,
        )
    except json.JSONDecodeError as e:
        raise SceneFileError(
            f"{name}: not valid JSON ({e.msg} at line {e.lineno} column {e.colno})"
        ) from None
    except _Refused as e:
        raise SceneFileError(f"{name}: not valid JSON for a scene ({e})") from None
    except RecursionError:
        raise SceneFileError(f"{name}: not valid JSON for a scene (nested too deeply)") from None
    except ValueError as e:  # e.g. Python's limit on the digits of an integer
        raise SceneFileError(f"{name}: not valid JSON for a scene ({e})") from None


class _Refused(ValueError):
    pass


class _TooLarge(str):
    """A JSON number that does not fit a float64 (kept as its text)."""


class _NotFinite(str):
    """A NaN / Infinity token: Python's json reads them, strict JSON has none."""


def _constant(token):
    return _NotFinite(token)


def _int(text):
    if len(text) > MAX_DIGITS:
        return _TooLarge(f"an integer {len(text.lstrip('-'))} digits long")
    return int(text)


def _float(text):
    x = float(text)
    return x if math.isfinite(x) else _TooLarge(text[:20] + ("..." if len(text) > 20 else ""))


def _object_pairs(pairs):
    out = {}
    for key, value in pairs:
        if key in out:
            raise _Refused(f"the key {_short(key)} appears twice in one object")
        out[key] = value
    return out


# === Values: type checks before anything reaches the library === #


def _short(value, limit=60):
    """repr(value), cut to `limit` characters (and safe on deep nesting)."""
    try:
        text = repr(value)
    except (RecursionError, ValueError):
        text = f"a deeply nested {type(value).__name__}"
    return text if len(text) <= limit else text[: limit - 3] + "..."


_KIND = {bool: "a boolean", str: "a string", list: "a list", dict: "an object", type(None): "null"}


def _what(value):
    if isinstance(value, _TooLarge):
        return f"{value}, too large"
    if isinstance(value, _NotFinite):
        return f"{value} (not a JSON number: every number must be finite)"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    kind = _KIND.get(type(value))
    return _short(value) + (f" ({kind})" if kind else "")


def number(value, where):
    """A JSON number as a finite float: never a bool, a string or null."""
    if isinstance(value, _TooLarge):
        raise SceneFileError(f"{where} is too large: {value} (not finite as a float64)")
    if isinstance(value, _NotFinite):
        raise SceneFileError(f"{where} must be a finite number, got {_what(value)}")
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise SceneFileError(f"{where} must be a number, got {_what(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise SceneFileError(
            f"{where} is too large: {_short(value)} (not finite as a float64)"
        ) from None
    if not math.isfinite(x):
        raise SceneFileError(f"{where} must be finite, got {x!r}")
    return x


def vector(value, where):
    """[x, y, z]: a list of exactly three numbers, as floats."""
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        shape = f"a list of {len(value)}" if isinstance(value, (list, tuple)) else _what(value)
        raise SceneFileError(
            f"{where} must be a list of three numbers [x, y, z] (shape (3,)), got {shape}"
        )
    return [number(x, f"{where}[{k}]") for k, x in enumerate(value)]


def integer(value, where, low, high):
    """An integer (not a bool, not 10.0) from low to high."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise SceneFileError(f"{where} must be an integer from {low} to {high}, got {_what(value)}")
    if not low <= value <= high:
        raise SceneFileError(
            f"{where} must be an integer from {low} to {high}, got {_short(value)}"
        )
    return int(value)


def string(value, where, allowed=None):
    if not isinstance(value, str) or isinstance(value, (_NotFinite, _TooLarge)):
        raise SceneFileError(
            f"{where} must be a string"
            + (f", one of {list(allowed)}" if allowed else "")
            + f", got {_what(value)}"
        )
    return value


def parse_scene(data, name="scene", base=None):
    """Build (scene, p0, v0, max_bounces) from the decoded JSON `data`; a mesh's
    "file" is read relative to the directory `base` (None: no files)."""
    if not isinstance(data, dict):
        raise SceneFileError(
            f"{name}: the top level must be an object with 'objects' and 'ray', got {_what(data)}"
        )
    unknown = set(data) - TOP
    if unknown:
        raise SceneFileError(
            f"{name}: unknown field(s) {_short(sorted(unknown), 200)}; allowed: {sorted(TOP)}"
        )
    for key in ("objects", "ray"):
        if key not in data:
            raise SceneFileError(f"{name}: missing field '{key}'")
    if "description" in data:
        string(data["description"], f"{name}: 'description'")
    if not isinstance(data["objects"], list) or not data["objects"]:
        raise SceneFileError(
            f"{name}: 'objects' must be a non-empty list, got {_what(data['objects'])}"
        )
    objects = [
        _object(item, f"{name}: objects[{k}]", base) for k, item in enumerate(data["objects"])
    ]
    ray = data["ray"]
    if not isinstance(ray, dict) or set(ray) != {"p0", "v0"}:
        raise SceneFileError(
            f"{name}: 'ray' must be an object with exactly 'p0' and 'v0', got {_what(ray)}"
        )
    p0 = vector(ray["p0"], f"{name}: ray.p0")
    v0 = vector(ray["v0"], f"{name}: ray.v0")
    if not any(v0):
        raise SceneFileError(f"{name}: ray.v0 must not be zero, got {v0}")
    methods = data.get("methods")
    if methods is not None:
        if not isinstance(methods, dict):
            raise SceneFileError(
                f"{name}: 'methods' must be an object such as "
                f'{{"sphere": "robust"}}, got {_what(methods)}'
            )
        for kind, method in methods.items():
            if kind not in FIELDS:
                raise SceneFileError(
                    f"{name}: methods: unknown kind {_short(kind)}; the kinds are {sorted(FIELDS)}"
                )
            string(method, f"{name}: methods[{kind!r}]")
    spawn = string(data.get("spawn", "exclude"), f"{name}: 'spawn'")
    max_bounces = integer(data.get("max_bounces", 100), f"{name}: 'max_bounces'", 0, MAX_BOUNCES)
    try:
        scene = Scene(objects, methods=methods, spawn=spawn)
    except InputError as e:
        raise SceneFileError(f"{name}: {e}") from None
    return scene, p0, v0, max_bounces


def _object(item, where, base=None):
    if not isinstance(item, dict):
        raise SceneFileError(
            f"{where} must be an object with 'type' one of {sorted(FIELDS)}, got {_what(item)}"
        )
    kind = item.get("type")
    if not isinstance(kind, str) or kind not in FIELDS:
        got = "no 'type'" if "type" not in item else f"type {_what(kind)}"
        raise SceneFileError(f"{where} must have 'type' one of {sorted(FIELDS)}, got {got}")
    cls, required, optional = FIELDS[kind]
    given = set(item) - {"type"}
    missing = [f for f in required if f not in given]
    extra = given - set(required) - set(optional)
    if missing or extra:
        raise SceneFileError(
            f"{where} ({kind}) needs fields {list(required)}"
            + (f", may have {list(optional)}" if optional else "")
            + (f"; missing {missing}" if missing else "")
            + (f"; unknown {_short(sorted(extra), 200)}" if extra else "")
        )
    if cls.mesh_fields:
        return _mesh(item, where, base)
    args = {}
    for key in sorted(given):
        value = item[key]
        if key in cls.vectors:
            args[key] = vector(value, f"{where}.{key}")
        elif key in cls.nullable and value is None:
            args[key] = None
        elif key in cls.materials and isinstance(value, str):
            args[key] = value  # a material's name, looked up by the object (as_glass)
        else:
            args[key] = number(value, f"{where}.{key}")
    try:
        with np.errstate(all="ignore"):
            return cls(**args)
    except InputError as e:
        raise SceneFileError(f"{where}: {e}") from None


# === Meshes: inline arrays, or a file read with trimesh (the mesh extra) === #


def _mesh(item, where, base):
    from .kinds import Mesh

    given = set(item) - {"type"}
    # What it is made of, as for a sphere: a number, a material's name or null; and
    # how much a mirror reflects.
    looks = {}
    for key in ("glass", "reflectivity"):
        if key in given:
            given.remove(key)
            value = item[key]
            if key == "glass" and (value is None or isinstance(value, str)):
                looks[key] = value
            else:
                looks[key] = number(value, f"{where}.{key}")
    if given not in ({"vertices", "faces"}, {"file"}):
        raise SceneFileError(
            f"{where} (mesh) needs either 'vertices' and 'faces' or 'file' (and may have "
            f"'glass', 'reflectivity'), got {sorted(given)}"
        )
    if "file" in given:
        vertices, faces = _mesh_file(item["file"], where, base)
        where = f"{where}.file {display_name(item['file'])}"
    else:
        vertices = item["vertices"]
        if not isinstance(vertices, list) or not vertices:
            raise SceneFileError(
                f"{where}.vertices must be a non-empty list of [x, y, z], got {_what(vertices)}"
            )
        vertices = [vector(v, f"{where}.vertices[{k}]") for k, v in enumerate(vertices)]
        faces = item["faces"]
        if not isinstance(faces, list) or not faces:
            raise SceneFileError(
                f"{where}.faces must be a non-empty list of [i, j, k], got {_what(faces)}"
            )
        top = len(vertices) - 1
        for k, f in enumerate(faces):
            if not isinstance(f, list) or len(f) != 3:
                raise SceneFileError(
                    f"{where}.faces[{k}] must be a list of three vertex indices, got {_what(f)}"
                )
        faces = [
            [integer(i, f"{where}.faces[{k}][{m}]", 0, top) for m, i in enumerate(f)]
            for k, f in enumerate(faces)
        ]
    try:
        with np.errstate(all="ignore"):
            return Mesh(vertices, faces, **looks)
    except InputError as e:
        raise SceneFileError(f"{where}: {e}") from None


MESH_FORMATS = ("obj", "stl", "ply", "off")


def _plain_text(data, ext):
    """A text mesh file's bytes without its byte order mark, UTF-16 or -32 made
    UTF-8 (Notepad marks UTF-8 files, PowerShell writes UTF-16): trimesh would read
    the mark as part of the first line and drop that vertex without a word. Binary
    files (an STL's header, a PLY's body) are left as they are."""
    encoding = next((enc for bom, enc in _BOMS if data.startswith(bom)), None)
    if encoding is None:
        return data
    try:
        text = data.decode(encoding).lstrip("\ufeff")
    except UnicodeDecodeError:
        return data
    # (An STL or PLY may be binary, and its first bytes anything: only text is recoded.)
    if ext in ("stl", "ply") and not text.isascii():
        return data
    return text.encode("utf-8")


def _mesh_file(value, where, base):
    """(vertices, faces) of a mesh file named relative to the scene file."""
    string(value, f"{where}.file")
    ext = os.path.splitext(value)[1].lower().lstrip(".")
    if ext not in MESH_FORMATS:
        raise SceneFileError(
            f"{where}.file must name a mesh file ({', '.join(MESH_FORMATS)}), got {_short(value)}"
        )
    if base is None:
        raise SceneFileError(f"{where}.file: a scene read from standard input cannot name files")
    try:
        import trimesh
    except ImportError:
        raise SceneFileError(
            f"{where}.file: reading mesh files needs trimesh: pip install 'lesson[mesh]'"
        ) from None
    path = base / value if hasattr(base, "joinpath") else os.path.join(base, value)
    label = f"{where}.file {display_name(value)}"
    data = _plain_text(read_bytes(path, label, "mesh file"), ext)
    import io
    import logging

    logging.getLogger("trimesh").setLevel(logging.ERROR)
    try:
        mesh = trimesh.load(io.BytesIO(data), file_type=ext, force="mesh", process=False)
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.faces)
    except IndexError as e:  # (an OBJ face past the vertices: trimesh's own text counts from 0)
        if ext != "obj":
            raise SceneFileError(f"{label}: cannot read the mesh ({_short(str(e), 120)})") from None
        text = data.decode("utf-8", "replace") if isinstance(data, bytes) else data
        n = sum(1 for line in text.splitlines() if line.split()[:1] == ["v"])
        raise SceneFileError(
            f"{label}: a face refers to a vertex the file does not have (the file has {n} "
            "vertices, and OBJ faces count them from 1)"
        ) from None
    except Exception as e:  # trimesh raises many kinds on bad files
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise SceneFileError(f"{label}: cannot read the mesh ({_short(reason, 120)})") from None
    if vertices.ndim != 2 or len(vertices) == 0 or faces.ndim != 2 or len(faces) == 0:
        raise SceneFileError(f"{label}: the file holds no triangles")
    return vertices, faces
