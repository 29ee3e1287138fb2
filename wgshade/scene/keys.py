"""Values set by key path, the paths error messages use: ``light[0].position``,
``object[1].material.shininess``, ``camera.eye``, ``render.width``."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from typing import Any

from ..errors import SceneError

_PART = re.compile(r"^([a-z_]+)(?:\[(\d+)\])?$")
_LISTS = {"light": "lights", "object": "objects"}  # a path's table -> the scene's field


def set_values(scene, values: Mapping[str, Any]):
    """A copy of ``scene`` (a dataclass tree) with each ``key path -> value`` of ``values`` set;
    nothing of ``scene`` changes. Values are not checked here (validation does that, at the
    same key paths).

    Raises
    ------
    SceneError
        A path that names no key of the scene (the keys it could name are listed).
    """
    if not isinstance(values, Mapping):
        raise SceneError(f"expected a mapping of key paths to values, got {type(values).__name__}",
                         file=scene.source)
    for key, value in values.items():
        scene = _set(scene, key, value)
    return scene


def _set(scene, key: str, value):
    parts = key.split(".") if isinstance(key, str) else []
    matches = [_PART.match(p) for p in parts]
    if len(parts) < 2 or not all(matches):
        raise SceneError("not a key path (table.key, light[i].key, object[i].key or object[i].material.key)",
                         key=str(key), file=scene.source)
    return _replace(scene, [(m.group(1), m.group(2)) for m in matches], key, value, scene.source)


def _replace(node, path: list[tuple[str, str | None]], key: str, value, source: str):
    (name, index), rest = path[0], path[1:]
    fields = {f.name for f in dataclasses.fields(node)} if dataclasses.is_dataclass(node) else set()
    if name in _LISTS and _LISTS[name] in fields:
        if index is None:
            raise SceneError(f"{name} takes an index: {name}[i]", key=key, file=source)
        name = _LISTS[name]
    elif index is not None or name in _LISTS.values():
        name = ""  # lights[0], light[0] below the top, camera[0]: no such key
    if name not in fields:
        known = sorted(f for f in fields if f not in _LISTS.values()) + \
            [f"{k}[i]" for k, v in _LISTS.items() if v in fields]
        raise SceneError(f"no such key (known here: {', '.join(known)})", key=key, file=source)
    current = getattr(node, name)
    if index is not None:
        items = list(current)
        i = int(index)
        if i >= len(items):
            raise SceneError(f"the scene has {len(items)} {path[0][0]}{'s' if len(items) != 1 else ''}", key=key,
                             file=source)
        items[i] = _replace(items[i], rest, key, value, source) if rest else value
        return dataclasses.replace(node, **{name: items})
    new = _replace(current, rest, key, value, source) if rest else value
    return dataclasses.replace(node, **{name: new})
