"""Frame sequences: a scene's ``[animation]`` paths turned into one scene per frame.

Paths move vec3 keys only (camera, light positions, directions and colours, object
transforms), never what specializes a pipeline, so every frame after the first reuses
the first frame's pipelines and only rewrites uniforms (and, for moving objects, vertices).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import SceneError
from .model import Animation, Path, Scene
from .paths import MAX_FRAMES, parse_key
from .validate import validate_scene


def _rotate(v, axis, centre, degrees: float) -> tuple[float, float, float]:
    """``v`` turned about ``axis`` through ``centre`` (Rodrigues), in float64."""
    k = np.asarray(axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    c = np.asarray(centre, dtype=np.float64)
    x = np.asarray(v, dtype=np.float64) - c
    a = math.radians(degrees)
    r = x * math.cos(a) + np.cross(k, x) * math.sin(a) + k * np.dot(k, x) * (1 - math.cos(a))
    return tuple(float(t) for t in r + c)


def _value(p: Path, base, i: int, n: int):
    if p.orbit is not None:
        return _rotate(base, p.axis, p.centre, p.orbit * i / n)
    t = i / (n - 1) if n > 1 else 0.0
    return tuple(float(s + t * (e - s)) for s, e in zip(p.start, p.end, strict=False))


def _apply(scene: Scene, p: Path, i: int, n: int) -> Scene:
    table, index, attr = parse_key(p.key, scene, "")
    if table == "camera":
        cam = scene.camera
        return dataclasses.replace(scene, camera=dataclasses.replace(cam, **{attr: _value(p, getattr(cam, attr), i, n)}))
    items = list(scene.lights if table == "light" else scene.objects)
    item = items[index]
    base = getattr(item, attr)
    if base is None:
        raise SceneError(f"the {table} has no {attr} to move", key=p.key)
    if attr == "scale" and np.ndim(base) == 0:
        base = (base,) * 3
    items[index] = dataclasses.replace(item, **{attr: _value(p, base, i, n)})
    return dataclasses.replace(scene, **{"lights" if table == "light" else "objects": items})


def animation_of(scene: Scene) -> Animation:
    """The scene's animation; a SceneError when it has none."""
    if scene.animation is None:
        raise SceneError("the scene has no [animation] table to make frames from", key="animation", file=scene.source)
    return scene.animation


def frame_scenes(scene: Scene, frames: int | None = None) -> list[Scene]:
    """One validated scene per frame of ``scene``'s animation.

    Parameters
    ----------
    frames : int, optional
        How many (default: the animation's ``frames``).

    Raises
    ------
    SceneError
        No ``[animation]``, or a frame that is not a valid scene (say, eye = target
        on the way), named ``animation: frame N: KEY``.
    """
    s = validate_scene(scene)
    n = animation_of(s).frames if frames is None else frames
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_FRAMES:
        raise SceneError(f"frames must be an integer in [1, {MAX_FRAMES}], got {n!r}", key="--frames", file=s.source)
    out = []
    for i in range(n):
        f = s
        try:
            for p in s.animation.paths:
                f = _apply(f, p, i, n)
            out.append(validate_scene(dataclasses.replace(f, animation=None)))
        except SceneError as e:
            raise SceneError(f"frame {i}: {e.key}: {e.fault}", key="animation", file=s.source) from None
    return out
