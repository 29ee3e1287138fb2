"""Wavefront MTL: the one common format whose materials are the lecture's model (Ka, Kd, Ks,
Ke, Ns, illum), read as floats (trimesh keeps them as 8-bit colours and drops Ke and illum)."""

from __future__ import annotations

import functools
import math
import os
import sys
from dataclasses import dataclass

from ..errors import FileError
from ..scene.fields import MAX_COLOUR
from ..scene.model import Material

_COLOURS = {"Ka": "ambient", "Kd": "diffuse", "Ks": "specular", "Ke": "emission"}
_MAPS = ("map_", "bump", "disp", "decal", "refl")


@dataclass(frozen=True)
class MtlMaterial:
    """One ``newmtl``: the keys it gives (material field -> value) and its illum model."""

    name: str
    values: dict
    illum: int

    def material(self, base: Material) -> Material:
        """``base`` (the OpenGL defaults, or the object's) with this material's keys, then its
        illum: 0 is the colour Kd unlit (emission Kd, nothing else), 1 has no specular."""
        kw = {f: getattr(base, f) for f in ("ambient", "diffuse", "specular", "emission", "shininess")}
        kw.update(self.values)
        if self.illum == 0:
            kw.update(emission=kw["diffuse"], ambient=(0.0, 0.0, 0.0), diffuse=(0.0, 0.0, 0.0),
                      specular=(0.0, 0.0, 0.0))
        elif self.illum == 1:
            kw["specular"] = (0.0, 0.0, 0.0)
        return Material(**kw)


def _numbers(parts: list[str], n: int, where: str, key: str) -> list[float]:
    if len(parts) != n:
        raise FileError(f"expected {n} number{'s' if n > 1 else ''}, got {' '.join(parts)!r}", key=key, file=where)
    try:
        out = [float(p) for p in parts]
    except ValueError:
        raise FileError(f"not a number in {' '.join(parts)!r}", key=key, file=where) from None
    if not all(math.isfinite(x) for x in out):
        raise FileError(f"must be finite, got {' '.join(parts)!r}", key=key, file=where)
    return out


def parse_mtl(path: str) -> dict[str, MtlMaterial]:
    """The materials of an MTL file by name. Faults are SceneErrors naming ``FILE:LINE`` and
    the key; a texture map or an illum other than 0, 1 and 2 (taken as 2) is a one-line note
    on stderr, once per file (and version of it): the parse is cached by path, size and
    modification time, as the scene is validated more than once."""
    try:
        st = os.stat(path)
    except OSError as e:
        raise FileError(f"cannot read {path}: {e.strerror or e}", key="mtllib") from None
    return dict(_parse_mtl_cached(os.path.abspath(path), st.st_mtime_ns, st.st_size, path))


@functools.lru_cache(maxsize=32)
def _parse_mtl_cached(abspath: str, mtime_ns: int, size: int, path: str) -> dict[str, MtlMaterial]:
    try:
        with open(abspath, encoding="utf-8", errors="replace") as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise FileError(f"cannot read {path}: {e.strerror or e}", key="mtllib") from None
    out: dict[str, MtlMaterial] = {}
    name, values, illum, maps, notes = None, {}, 2, False, []

    def close():
        if name is not None:
            out[name] = MtlMaterial(name, dict(values), illum)

    for number, raw in enumerate(lines, start=1):
        parts = raw.split("#", 1)[0].split()
        if not parts:
            continue
        key, rest, where = parts[0], parts[1:], f"{path}:{number}"
        if key == "newmtl":
            close()
            name, values, illum = " ".join(rest), {}, 2
        elif name is None:
            continue
        elif key in _COLOURS:  # "Kd r g b", or "Kd r" for a grey
            rgb = _numbers(rest, 1 if len(rest) == 1 else 3, where, key)
            rgb = rgb * 3 if len(rgb) == 1 else rgb
            if max(abs(x) for x in rgb) > MAX_COLOUR:
                raise FileError(f"components must be within ±{MAX_COLOUR:g}, got {rgb}", key=key, file=where)
            values[_COLOURS[key]] = tuple(rgb)
        elif key == "Ns":
            (ns,) = _numbers(rest, 1, where, key)
            if ns < 0:
                raise FileError(f"must be ≥ 0, got {ns:g}", key=key, file=where)
            values["shininess"] = ns
        elif key == "illum":
            (value,) = _numbers(rest, 1, where, key)
            illum = int(value) if value in (0, 1, 2) else 2
            if value not in (0, 1, 2):
                notes.append(f"wgshade: note: {where}: illum {rest[0]} is treated as 2 (the full Phong model)")
        elif key.startswith(_MAPS):
            maps = True
    close()
    if maps:
        notes.append(f"wgshade: note: {path}: texture maps are not used (only Ka, Kd, Ks, Ke, Ns and illum)")
    for line in notes:
        print(line, file=sys.stderr)
    return out


def obj_materials(path: str) -> tuple[dict[str, MtlMaterial], list[tuple[str, int]]]:
    """An OBJ file's materials: every ``mtllib`` read (relative to the OBJ), and the ``usemtl``
    names with their line numbers. A missing library or a name none of them defines is a
    SceneError at the OBJ's line."""
    st = os.stat(path)
    libraries, used = _obj_directives(os.path.abspath(path), st.st_mtime_ns, st.st_size)
    materials: dict[str, MtlMaterial] = {}
    for lib, number in libraries:
        lib_path = os.path.join(os.path.dirname(path), lib)
        if not os.path.isfile(lib_path):
            raise FileError(f"{lib} not found (looked in {os.path.dirname(path) or '.'})", key="mtllib",
                            file=f"{path}:{number}")
        materials.update(parse_mtl(lib_path))
    for name, number in used:
        if name not in materials:
            raise FileError(f"material {name!r} is in no mtllib of the file "
                             f"(they define: {', '.join(sorted(materials)) or 'none'})", key="usemtl",
                             file=f"{path}:{number}")
    if not used:
        raise FileError("the file has no usemtl: materials = \"file\" needs one", key="materials", file=path)
    return materials, list(used)


@functools.lru_cache(maxsize=32)
def _obj_directives(path: str, mtime_ns: int, size: int) -> tuple[tuple, tuple]:
    """An OBJ's (mtllib name, line) and (usemtl name, line) entries: one read per version of
    the file, however often the scene is validated."""
    libraries, used = [], []
    with open(path, encoding="utf-8", errors="replace") as f:
        for number, raw in enumerate(f, start=1):
            parts = raw.split("#", 1)[0].split()
            if parts and parts[0] == "mtllib":
                libraries.extend((lib, number) for lib in parts[1:])
            elif parts and parts[0] == "usemtl":
                used.append((" ".join(parts[1:]), number))
    return tuple(libraries), tuple(used)
