"""The ``[animation]`` table's paths: which keys they may move, and their validation against
the scene they move (wgshade/scene/animation.py turns them into frames)."""

from __future__ import annotations

import re

from ..errors import SceneError
from .fields import integer, number, vec3
from .model import Animation, Path, Scene

MAX_FRAMES = 100_000
# key patterns a path may move, and the attribute they name
_KEYS = {
    "camera": ("eye", "target", "up"),
    "light": ("position", "direction", "ambient", "diffuse", "specular"),
    "object": ("translate", "rotate", "scale"),
}
_KEY = re.compile(r"^(camera|light\[(\d+)\]|object\[(\d+)\])\.(\w+)$")


def parse_key(key, scene: Scene, where: str) -> tuple[str, int | None, str]:
    """(table, index or None, attribute) of a path's key such as ``light[1].position``; a
    SceneError at ``where`` for a key a path cannot move."""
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
    if not isinstance(a, Animation):
        raise SceneError(f"expected a table, got {type(a).__name__}")
    frames = integer(a.frames, "frames", lo=1, hi=MAX_FRAMES)
    fps = number(a.fps, "fps", lo=1e-3)
    if not isinstance(a.paths, list):
        raise SceneError("expected an array of tables ([[animation.path]])", key="path")
    paths = []
    for i, p in enumerate(a.paths):
        where = f"path[{i}]"
        if not isinstance(p, Path):
            raise SceneError(f"expected a table, got {type(p).__name__}", key=where)
        parse_key(p.key, scene, f"{where}.key")
        line = p.start is not None or p.end is not None
        if line == (p.orbit is not None):
            raise SceneError("give either from and to, or orbit", key=where)
        if line:
            if p.start is None or p.end is None:
                raise SceneError("needs both from and to", key=f"{where}.{'from' if p.start is None else 'to'}")
            paths.append(Path(p.key, start=vec3(p.start, f"{where}.from"), end=vec3(p.end, f"{where}.to")))
        else:
            paths.append(Path(p.key, orbit=number(p.orbit, f"{where}.orbit"),
                              axis=vec3(p.axis, f"{where}.axis", nonzero=True), centre=vec3(p.centre, f"{where}.centre")))
    return Animation(frames=frames, fps=fps, paths=paths)
