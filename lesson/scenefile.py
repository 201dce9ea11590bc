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

"glass" (a sphere's refractive index), "max_bounces", "methods" and "spawn"
are optional. Every mistake raises `SceneFileError`, naming the file and the
field.
"""

import json
from pathlib import Path

import numpy as np

from . import _validate
from ._validate import InputError
from .scene import Scene
from .surfaces import Plane, Sphere, Triangle

FIELDS = {
    "plane": (Plane, ("point", "normal"), ()),
    "sphere": (Sphere, ("center", "r"), ("glass",)),
    "triangle": (Triangle, ("q1", "q2", "q3"), ()),
}
TOP = {"objects", "ray", "max_bounces", "methods", "spawn", "description"}


class SceneFileError(InputError):
    """A scene file that cannot be read: the message names the file and the field."""


def load_scene(path):
    """Read a scene file: returns (scene, p0, v0, max_bounces).

    >>> from importlib.resources import files
    >>> scene, p0, v0, max_bounces = load_scene(files("lesson") / "examples" / "exercise4.json")
    >>> len(scene.objects), p0, v0, max_bounces
    (2, [1, 0, -2], [1, 1, 5], 100)
    """
    name = str(path)
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise SceneFileError(f"{name}: cannot read the scene file ({e.strerror})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise SceneFileError(f"{name}: not valid JSON ({e.msg} at line {e.lineno})") from None
    return parse_scene(data, name)


def parse_scene(data, name="scene"):
    """Build (scene, p0, v0, max_bounces) from the decoded JSON `data`."""
    if not isinstance(data, dict):
        raise SceneFileError(f"{name}: the top level must be an object with 'objects' and 'ray'")
    unknown = set(data) - TOP
    if unknown:
        raise SceneFileError(f"{name}: unknown field(s) {sorted(unknown)}; allowed: {sorted(TOP)}")
    for key in ("objects", "ray"):
        if key not in data:
            raise SceneFileError(f"{name}: missing field '{key}'")
    if not isinstance(data["objects"], list) or not data["objects"]:
        raise SceneFileError(f"{name}: 'objects' must be a non-empty list")
    objects = [_object(item, f"{name}: objects[{k}]") for k, item in enumerate(data["objects"])]
    ray = data["ray"]
    if not isinstance(ray, dict) or set(ray) != {"p0", "v0"}:
        raise SceneFileError(f"{name}: 'ray' must be an object with exactly 'p0' and 'v0'")
    if data.get("methods") is not None and not isinstance(data["methods"], dict):
        raise SceneFileError(f"{name}: 'methods' must be an object such as "
                             f"{{\"sphere\": \"robust\"}}, got {data['methods']!r}")
    try:
        scene = Scene(objects, methods=data.get("methods"), spawn=data.get("spawn", "exclude"))
    except (InputError, AttributeError, TypeError) as e:
        raise SceneFileError(f"{name}: {e}") from None
    max_bounces = data.get("max_bounces", 100)
    if isinstance(max_bounces, bool) or not isinstance(max_bounces, int) or max_bounces < 0:
        raise SceneFileError(f"{name}: 'max_bounces' must be an integer >= 0, got {max_bounces!r}")
    try:
        p0 = _validate.vectors(ray["p0"], "ray.p0")
        _validate.directions(ray["v0"], "ray.v0")
        if p0.shape != (3,) or np.shape(ray["v0"]) != (3,):
            raise InputError("ray.p0 and ray.v0 must each be one point [x, y, z]")
    except InputError as e:
        raise SceneFileError(f"{name}: {e}") from None
    return scene, ray["p0"], ray["v0"], max_bounces


def _object(item, where):
    if not isinstance(item, dict) or item.get("type") not in FIELDS:
        raise SceneFileError(f"{where} must be an object with 'type' one of {sorted(FIELDS)}")
    cls, required, optional = FIELDS[item["type"]]
    given = set(item) - {"type"}
    missing = [f for f in required if f not in given]
    extra = given - set(required) - set(optional)
    if missing or extra:
        raise SceneFileError(
            f"{where} ({item['type']}) needs fields {list(required)}"
            + (f", may have {list(optional)}" if optional else "")
            + (f"; missing {missing}" if missing else "")
            + (f"; unknown {sorted(extra)}" if extra else ""))
    try:
        return cls(**{k: item[k] for k in given})
    except InputError as e:
        raise SceneFileError(f"{where}: {e}") from None
