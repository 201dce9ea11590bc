"""The object-index buffer against Mitsuba 3: which object each pixel sees first.

    python benchmarks/render_mitsuba.py [--size 320x240]

For the exercise 4 and 6 scenes and exercise 5's glass sphere, the framing
camera's pixel-centre rays (`Camera.rays()`) go to `lesson.render(...,
buffers=True)` and to Mitsuba's `ray_intersect` (the llvm variant, float32;
`pip install mitsuba`). Mitsuba gets one scene per object and the first hit is
the object with the smallest t, so no shape ids need mapping. Prints the share
of equal pixels (the issue asks for >= 99.5 %) and whether every differing
pixel lies on a silhouette (a neighbour of another index in lesson's buffer).
"""

import argparse

import numpy as np

from lesson import Camera, render
from lesson.tracer import exercises


def mitsuba_t(mi, obj, o, d):
    """t of the first hit of each ray with one object (inf on a miss)."""
    if obj.kind == "sphere":
        shape = {"type": "sphere", "center": obj.center.tolist(), "radius": float(obj.r)}
    elif obj.kind == "triangle":
        mesh = mi.Mesh("tri", vertex_count=3, face_count=1)
        params = mi.traverse(mesh)
        params["vertex_positions"] = mi.Float(
            np.concatenate([obj.q1, obj.q2, obj.q3]).astype(np.float32)
        )
        params["faces"] = mi.UInt32(np.array([0, 1, 2], dtype=np.uint32))
        params.update()
        shape = mesh
    else:
        raise ValueError(f"no Mitsuba twin for {obj.kind}")
    scene = mi.load_dict({"type": "scene", "s": shape})
    ray = mi.Ray3f(mi.Point3f(*o.T.astype(np.float32)), mi.Vector3f(*d.T.astype(np.float32)))
    si = scene.ray_intersect(ray)
    return np.array(si.t, dtype=np.float64)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--size", default="320x240")
    args = parser.parse_args()
    width, height = (int(x) for x in args.size.split("x"))
    import mitsuba as mi

    try:
        mi.set_variant("llvm_ad_rgb")
    except Exception:  # no libLLVM: one ray at a time
        mi.set_variant("scalar_rgb")
    print(f"Mitsuba {mi.__version__} ({mi.variant()}), {width}x{height} pixel-centre rays")
    scenes = {
        "exercise4": exercises.triangles_scene(),
        "exercise5 (glass)": exercises.glass_scene(1.5),
        "exercise6": exercises.spheres_scene()[0],
    }
    for name, scene in scenes.items():
        camera = Camera.framing(scene, width=width, height=height)
        _, index, _ = render(scene, camera, buffers=True)
        o, d = camera.rays()
        t = np.stack([mitsuba_t(mi, obj, o, d) for obj in scene.objects], axis=1)
        theirs = np.where(np.isfinite(t).any(axis=1), np.argmin(t, axis=1), -1)
        theirs = theirs.reshape(camera.shape)
        same = index == theirs
        padded = np.pad(index, 1, mode="edge")
        edge = np.zeros_like(same)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                edge |= padded[1 + dy : 1 + dy + height, 1 + dx : 1 + dx + width] != index
        on_edge = bool(np.all(edge[~same]))
        print(
            f"{name:<18} {100 * same.mean():8.3f} % equal, {int((~same).sum())} differ"
            f"{' (all on silhouettes)' if on_edge else ' (NOT all on silhouettes)'}"
        )


if __name__ == "__main__":
    main()
