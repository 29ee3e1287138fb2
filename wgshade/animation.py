"""Frame sequences: a scene's ``[animation]`` paths turned into one scene per frame.

Paths move vec3 keys only (camera, light positions, directions and colours, object
transforms), never what specializes a pipeline, so every frame after the first reuses
the first frame's pipelines and only rewrites uniforms (and, for moving objects, vertices).
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np

from .errors import SceneError
from .scene import Animation, Path, Scene

MAX_FRAMES = 100_000
# key patterns a path may move, and the attribute they name
_KEYS = {
    "camera": ("eye", "target", "up"),
    "light": ("position", "direction", "ambient", "diffuse", "specular"),
    "object": ("translate", "rotate", "scale"),
}
_KEY = re.compile(r"^(camera|light\[(\d+)\]|object\[(\d+)\])\.(\w+)$")


def _parse_key(key, scene: Scene, where: str) -> tuple[str, int | None, str]:
    m = _KEY.match(key) if isinstance(key, str) else None
    if not m:
        raise SceneError("expected camera.KEY, light[i].KEY or object[i].KEY "
                         f"(KEY one of {', '.join(sorted({k for v in _KEYS.values() for k in v}))}), got {key!r}",
                         key=where)
    table = m.group(1).split("[")[0]
    index = m.group(2) or m.group(3)
    attr = m.group(4)
    if attr not in _KEYS[table]:
        raise SceneError(f"{table} paths move {', '.join(_KEYS[table])}, not {attr!r}", key=where)
    if index is not None:
        count = len(scene.lights if table == "light" else scene.objects)
        if int(index) >= count:
            raise SceneError(f"the scene has {count} {table}{'s' if count != 1 else ''}", key=where)
        return table, int(index), attr
    return table, None, attr


def validate_animation(a: Animation, scene: Scene) -> Animation:
    """Check an animation against the (validated) scene it moves; keys named under ``animation``."""
    from .validate import _integer, _number, _vec3

    if not isinstance(a, Animation):
        raise SceneError(f"expected a table, got {type(a).__name__}")
    frames = _integer(a.frames, "frames", lo=1, hi=MAX_FRAMES)
    fps = _number(a.fps, "fps", lo=1e-3)
    if not isinstance(a.paths, list):
        raise SceneError("expected an array of tables ([[animation.path]])", key="path")
    paths = []
    for i, p in enumerate(a.paths):
        where = f"path[{i}]"
        if not isinstance(p, Path):
            raise SceneError(f"expected a table, got {type(p).__name__}", key=where)
        _parse_key(p.key, scene, f"{where}.key")
        line = p.start is not None or p.end is not None
        if line == (p.orbit is not None):
            raise SceneError("give either from and to, or orbit", key=where)
        if line:
            if p.start is None or p.end is None:
                raise SceneError("needs both from and to", key=f"{where}.{'from' if p.start is None else 'to'}")
            paths.append(Path(p.key, start=_vec3(p.start, f"{where}.from"), end=_vec3(p.end, f"{where}.to")))
        else:
            paths.append(Path(p.key, orbit=_number(p.orbit, f"{where}.orbit"),
                              axis=_vec3(p.axis, f"{where}.axis", nonzero=True), centre=_vec3(p.centre, f"{where}.centre")))
    return Animation(frames=frames, fps=fps, paths=paths)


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
    return tuple(float(s + t * (e - s)) for s, e in zip(p.start, p.end))


def _apply(scene: Scene, p: Path, i: int, n: int) -> Scene:
    table, index, attr = _parse_key(p.key, scene, "")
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
    from .validate import validate_scene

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
