"""Scene files: TOML (or a mapping shaped like it) built into the scene model and validated."""

from __future__ import annotations

import dataclasses
import os
import tomllib
from typing import Any

from ..errors import SceneError
from .model import Animation, Camera, Light, Lighting, Material, Object, Path, RenderSettings, Scene
from .validate import validate_scene

_TABLES = {"render": RenderSettings, "camera": Camera, "lighting": Lighting}


_ARRAYS = {"light": Light, "object": Object}


def _build(cls, table: Any, key: str):
    if not isinstance(table, dict):
        raise SceneError(f"expected a table, got {type(table).__name__}", key=key)
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs = dict(table)
    if cls is Object:
        if "mesh" in kwargs:
            raise SceneError("a mesh from memory is given in Python (Object(mesh=...)); a scene file names a "
                             "mesh file with path", key=f"{key}.mesh")
        material = kwargs.pop("material", {})
        kwargs["material"] = _build(Material, material, f"{key}.material")
    for k in kwargs:
        if k not in names:
            known = ", ".join(sorted(names))
            raise SceneError(f"unknown key (known: {known})", key=f"{key}.{k}")
    built = cls(**kwargs)
    if cls in (Material, Camera):  # the keys the file sets: a material's override a mesh file's own; a
        built._explicit = frozenset(kwargs)  # camera's fov_y with fx, or eye with view, contradict
    return built


def _build_animation(table: Any) -> Animation:
    """The [animation] table; a path's TOML ``from`` and ``to`` are Path.start and Path.end."""
    if not isinstance(table, dict):
        raise SceneError(f"expected a table, got {type(table).__name__}", key="animation")
    kwargs = dict(table)
    paths = kwargs.pop("path", [])
    for k in kwargs:
        if k not in ("frames", "fps"):
            raise SceneError("unknown key (known: fps, frames, path)", key=f"animation.{k}")
    if not isinstance(paths, list):
        raise SceneError("expected an array of tables ([[animation.path]])", key="animation.path")
    built = []
    for i, p in enumerate(paths):
        if not isinstance(p, dict):
            raise SceneError(f"expected a table, got {type(p).__name__}", key=f"animation.path[{i}]")
        p = dict(p)
        for toml_key, field_name in (("from", "start"), ("to", "end")):
            if toml_key in p:
                p[field_name] = p.pop(toml_key)
        for k in p:
            if k not in ("key", "start", "end", "orbit", "axis", "centre"):
                raise SceneError("unknown key (known: axis, centre, from, key, orbit, to)", key=f"animation.path[{i}].{k}")
        built.append(Path(**p))
    return Animation(**kwargs, paths=built)


def scene_from_dict(data: dict, *, source: str = "<scene>", base_dir: str | None = None) -> Scene:
    """Build and validate a scene from a mapping shaped like the TOML file.

    Parameters
    ----------
    data : dict
        Tables as the TOML file has them: ``{"render": {...}, "light": [{...}], ...}``.
    source : str, optional
        Where it came from, for error messages.
    base_dir : str, optional
        The folder relative mesh paths start from.

    Returns
    -------
    ValidScene

    Raises
    ------
    SceneError
        An unknown table or key, or any invalid value.
    """
    try:
        for k in data:
            if k not in _TABLES and k not in _ARRAYS and k != "animation":
                raise SceneError(f"unknown table (known: {', '.join([*_TABLES, *_ARRAYS, 'animation'])})", key=k)
        parts: dict[str, Any] = {k: _build(cls, data[k], k) for k, cls in _TABLES.items() if k in data}
        if "animation" in data:
            parts["animation"] = _build_animation(data["animation"])
        for k, cls in _ARRAYS.items():
            items = data.get(k, [])
            if not isinstance(items, list):
                raise SceneError(f"expected an array of tables ([[{k}]]), got {type(items).__name__}", key=k)
            parts[k + "s"] = [_build(cls, t, f"{k}[{i}]") for i, t in enumerate(items)]
    except SceneError as e:
        raise e.within("", source) from None
    return validate_scene(Scene(**parts, source=source, base_dir=base_dir))


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and validate a TOML scene file (see docs/scene-format.md).

    Parameters
    ----------
    path : str or os.PathLike
        The file; relative mesh paths in it start from its folder.

    Returns
    -------
    ValidScene

    Raises
    ------
    SceneError
        For an unreadable file, a TOML syntax error or any invalid value.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise SceneError(f"cannot read the scene file: {e.strerror or e}", file=path) from None
    return loads_scene(data, path=path)


def loads_scene(data: bytes | str, *, path: str | os.PathLike) -> Scene:
    """Validate the text of a scene file that lives at ``path`` (relative mesh paths resolve
    against its folder), e.g. a snapshot the watcher took.

    Raises
    ------
    SceneError
        For a TOML syntax error or any invalid value.
    """
    path = os.fspath(path)
    try:
        text = data.decode("utf-8") if isinstance(data, bytes) else data
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"TOML syntax error: {e}", file=path) from None
    except UnicodeDecodeError as e:
        raise SceneError(f"not UTF-8 text: {e.reason}", file=path) from None
    return scene_from_dict(table, source=path, base_dir=os.path.dirname(os.path.abspath(path)))
