"""Validation: scene files and Python-built scenes are held to one set of rules.

Every fault becomes a :class:`SceneError` naming the file, the dotted key and
what is wrong, so the command line can print it as one line and exit 2.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any

from ..errors import SceneError
from ..geometry.estimate import BYTES_PER_TRIANGLE, estimate_triangles
from ..geometry.meshes import LoadedMesh, load_mesh, memory_mesh, mesh_arrays, mesh_file_triangles
from ..geometry.mtl import obj_materials
from . import model
from .cameras import camera as _camera
from .fields import MAX_COLOUR, boolean, choice, colour, expression, given_keys, integer, number, value_range, vec3
from .model import Light, Lighting, Material, MeshArrays, Object, RenderSettings, Scene, ValidScene
from .paths import validate_animation

SHAPES = ("plane", "sphere", "torus", "parametric", "implicit", "mesh")


MAX_RESOLUTION = 256  # 256³ samples of f: about 130 MB a grid


_SHAPE_KEYS = {"torus": ("major", "minor"), "parametric": ("x", "y", "z", "u", "v"),
               "implicit": ("f", "bounds", "resolution"), "mesh": ("path", "normals", "materials", "group", "mesh")}


MAX_SUBDIVIDE = 6  # each round multiplies the triangles by 4


MAX_TRIANGLES = 1 << 30  # max_triangles itself: 32-bit vertex indices address 3 per triangle


SHADINGS = ("flat", "gouraud", "phong")


INTERPOLATIONS = ("perspective", "screen")


LIGHT_TYPES = ("point", "directional", "spot")


MESH_NORMALS = ("file", "smooth", "face")


MAX_SEGMENTS = 4096


# --- sections

def _render(r: RenderSettings) -> RenderSettings:
    return RenderSettings(
        width=integer(r.width, "width", lo=1, hi=1 << 16),
        height=integer(r.height, "height", lo=1, hi=1 << 16),
        background=colour(r.background, "background"),
        max_triangles=integer(r.max_triangles, "max_triangles", lo=1, hi=MAX_TRIANGLES),
    )


def _size_key(o: Object) -> str:
    """The key that sets an object's triangle count, for messages."""
    return {"plane": "segments", "sphere": "segments", "torus": "segments", "parametric": "segments",
            "implicit": "resolution", "mesh": "path"}[o.shape]


def _over(count: int, limit: int) -> str:
    def spaced(n: int) -> str:
        return f"{n:,}".replace(",", " ")

    return (f"about {spaced(count)} triangles, about {count * BYTES_PER_TRIANGLE / 1e9:.3g} GB to render and "
            f"check, over render.max_triangles = {spaced(limit)}")


def _check_triangles(o: Object, limit: int) -> int:
    """The object's estimated triangles; a SceneError naming the key that makes too many."""
    count = estimate_triangles(o)
    if count > limit:
        key = "subdivide" if o.subdivide and count // 4 ** o.subdivide <= limit else _size_key(o)
        raise SceneError(f"would make {_over(count, limit)}", key=key)
    return count


def _lighting(g: Lighting) -> Lighting:
    return Lighting(
        model=choice(g.model, "model", ("phong", "blinn")),
        viewer=choice(g.viewer, "viewer", ("local", "infinite")),
        global_ambient=colour(g.global_ambient, "global_ambient"),
        two_sided=boolean(g.two_sided, "two_sided"),
    )


def _light(l: Light) -> Light:
    kind = choice(l.type, "type", LIGHT_TYPES)
    position = direction = None
    if kind in ("point", "spot"):
        if l.position is None:
            raise SceneError(f"is required for a {kind} light", key="position")
        position = vec3(l.position, "position")
    elif l.position is not None:
        vec3(l.position, "position")
    if kind == "directional" and l.direction is None:
        raise SceneError("is required for a directional light", key="direction")
    if l.direction is not None or kind == "spot":
        direction = vec3((0.0, 0.0, -1.0) if l.direction is None else l.direction, "direction", nonzero=True)
    attenuation = vec3(l.attenuation, "attenuation", lo=0.0, bound=MAX_COLOUR)
    if not any(attenuation):
        raise SceneError("a0, a1 and a2 are all 0: the light would be infinitely bright", key="attenuation")
    cutoff = number(l.cutoff, "cutoff")
    if cutoff != 180.0 and not 0.0 < cutoff <= 90.0:
        raise SceneError(f"must be in (0, 90] or exactly 180, got {l.cutoff!r}", key="cutoff")
    return Light(
        type=kind, position=position, direction=direction,
        ambient=colour(l.ambient, "ambient"), diffuse=colour(l.diffuse, "diffuse"),
        specular=colour(l.specular, "specular"), attenuation=attenuation, cutoff=cutoff,
        exponent=number(l.exponent, "exponent", lo=0.0),
    )


def _material(m: Material) -> Material:
    if not isinstance(m, Material):
        raise SceneError(f"expected a Material, got {type(m).__name__}")
    return Material(
        ambient=colour(m.ambient, "ambient"), diffuse=colour(m.diffuse, "diffuse"),
        specular=colour(m.specular, "specular"), emission=colour(m.emission, "emission"),
        shininess=number(m.shininess, "shininess", lo=0.0),
    )


_DEFAULT_SEGMENTS = {"plane": 1, "sphere": 32, "torus": [48, 24], "parametric": [64, 32]}


def _pair(value: Any, key: str, lo: int, what: str) -> tuple[int, int]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise SceneError(f"expected {what}, got {value!r}", key=key)
    return tuple(integer(n, f"{key}[{i}]", lo=lo, hi=MAX_SEGMENTS) for i, n in enumerate(value))


def _segments(o: Object, shape: str):
    """``segments``: an integer for a plane or sphere, a pair for a torus or parametric surface
    (one number n means [n, max(n // 2, 3)] and [n, n]); none for meshes and implicit ones."""
    segments = o.segments
    if segments is None:
        segments = _DEFAULT_SEGMENTS.get(shape)
    elif shape in ("mesh", "implicit"):
        raise SceneError(f"does not apply to shape = {shape!r}"
                         + (" (use resolution)" if shape == "implicit" else ""), key="segments")
    one_number = isinstance(segments, (int, float)) and not isinstance(segments, bool)
    if shape == "torus":
        if one_number:
            n = integer(segments, "segments", lo=3, hi=MAX_SEGMENTS)
            segments = [n, max(n // 2, 3)]
        return _pair(segments, "segments", 3, "a number or [around the axis, around the tube]")
    if shape == "parametric":
        return _pair([segments, segments] if one_number else segments, "segments", 1, "[nu, nv]")
    if segments is None:
        return None
    return integer(segments, "segments", lo=3 if shape == "sphere" else 1, hi=MAX_SEGMENTS)


def _no_keys_of_other_shapes(o: Object, shape: str) -> None:
    for other, keys in _SHAPE_KEYS.items():
        if other != shape:
            for k in keys:
                if getattr(o, k) is not None:
                    raise SceneError(f"applies to shape = {other!r} only", key=k)


def _torus(o: Object) -> dict[str, Any]:
    major = number(1.0 if o.major is None else o.major, "major", lo=0.0, lo_open=True)
    minor = number(0.25 if o.minor is None else o.minor, "minor", lo=0.0, lo_open=True)
    if minor >= major:
        raise SceneError(f"must be less than major ({major:g}) for a ring torus, got {minor:g}", key="minor")
    return {"major": major, "minor": minor}


def _parametric(o: Object) -> dict[str, Any]:
    out: dict[str, Any] = {k: expression(getattr(o, k), k, ("u", "v")) for k in ("x", "y", "z")}
    out.update({k: value_range(getattr(o, k), k) for k in ("u", "v")})
    return out


def _implicit(o: Object) -> dict[str, Any]:
    f = expression(o.f, "f", ("x", "y", "z"))
    if o.bounds is None:
        raise SceneError("is required for shape = 'implicit'", key="bounds")
    try:
        lo_hi = list(o.bounds)
    except TypeError:
        lo_hi = []
    if isinstance(o.bounds, (str, bytes)) or len(lo_hi) != 2:
        raise SceneError(f"expected [[x0, y0, z0], [x1, y1, z1]], got {o.bounds!r}", key="bounds")
    lo, hi = vec3(lo_hi[0], "bounds[0]"), vec3(lo_hi[1], "bounds[1]")
    for axis, a, b in zip("xyz", lo, hi, strict=True):
        if not b > a:
            raise SceneError(f"the {axis} range is empty or inverted: [{a:g}, {b:g}]", key="bounds")
    resolution = integer(64 if o.resolution is None else o.resolution, "resolution", lo=2, hi=MAX_RESOLUTION)
    return {"f": f, "bounds": (lo, hi), "resolution": resolution}


# the keys of each shape beyond the common ones, checked
_SHAPE_FIELDS = {"torus": _torus, "parametric": _parametric, "implicit": _implicit}


def _scale(value: Any) -> tuple[float, float, float]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        s = number(value, "scale")
        scale = (s, s, s)
    else:
        scale = vec3(value, "scale")
    if any(abs(s) < 1e-30 for s in scale):
        raise SceneError(f"components must be non-zero (the normal matrix is singular), got {list(scale)}",
                         key="scale")
    return scale


def _mesh_file(o: Object, base_dir: str | None, subdivide: int, max_triangles: int) -> tuple[str, str, object]:
    """The mesh's absolute path (or its arrays, from memory) and normals; the file is counted
    (before it is parsed, where its format allows) and loaded here, so that a bad file is
    reported at load time."""
    if o.mesh is not None:
        return _mesh_memory(o, subdivide, max_triangles)
    if o.path is None:
        raise SceneError("is required for shape = 'mesh' (or mesh =, a mesh from memory)", key="path")
    if not isinstance(o.path, str) or not o.path:
        raise SceneError(f"expected a file path, got {o.path!r}", key="path")
    path = o.path if os.path.isabs(o.path) else os.path.join(base_dir or os.getcwd(), o.path)
    counted = mesh_file_triangles(path)
    if counted is not None and counted * 4 ** subdivide > max_triangles:
        raise SceneError(f"{o.path} would make {_over(counted * 4 ** subdivide, max_triangles)}",
                         key="subdivide" if subdivide and counted <= max_triangles else "path")
    mesh = load_mesh(path, key="path")
    normals = "file" if o.normals is None and mesh.has_file_normals else (o.normals or "smooth")
    normals = choice(normals, "normals", MESH_NORMALS)
    if normals == "file" and not mesh.has_file_normals:
        raise SceneError(f"is 'file' but {o.path} has no vertex normals", key="normals")
    if o.group is not None and o.group not in {n for n, _, _ in mesh.groups}:
        raise SceneError(f"{o.path} has no material group {o.group!r} "
                         f"(it has: {', '.join(sorted({n for n, _, _ in mesh.groups}))})", key="group")
    return path, normals, mesh


def _mesh_memory(o: Object, subdivide: int, max_triangles: int) -> tuple[MeshArrays, str, LoadedMesh]:
    """A mesh from memory: its arrays checked (:func:`mesh_arrays`), its normals as a file's."""
    if o.path is not None:
        raise SceneError("and path are both given: a mesh comes from memory or from a file, not both",
                         key="mesh")
    if o.group is not None:
        raise SceneError("applies to a mesh file (a material group of an OBJ), not to a mesh from memory", key="group")
    arrays = o.mesh if isinstance(o.mesh, MeshArrays) else mesh_arrays(o.mesh, key="mesh")
    if len(arrays.faces) * 4 ** subdivide > max_triangles:
        raise SceneError(f"would make {_over(len(arrays.faces) * 4 ** subdivide, max_triangles)}",
                         key="subdivide" if subdivide and len(arrays.faces) <= max_triangles else "mesh")
    normals = "file" if o.normals is None and arrays.normals is not None else (o.normals or "smooth")
    normals = choice(normals, "normals", MESH_NORMALS)
    if normals == "file" and arrays.normals is None:
        raise SceneError("is 'file' but the mesh was given without vertex normals", key="normals")
    return arrays, normals, memory_mesh(arrays)


def _object(o: Object, base_dir: str | None, max_triangles: int = RenderSettings.max_triangles) -> list[Object]:
    """One object, step by step: its shape and that shape's keys, the transform, the mesh
    file, the material; then its triangles against the budget. A mesh with materials = "file"
    becomes one object per material group of its file (each its own draw and specialization)."""
    shape = choice(o.shape, "shape", SHAPES)
    segments = _segments(o, shape)
    _no_keys_of_other_shapes(o, shape)
    extra = _SHAPE_FIELDS[shape](o) if shape in _SHAPE_FIELDS else {}
    subdivide = integer(o.subdivide, "subdivide", lo=0, hi=MAX_SUBDIVIDE)
    scale = _scale(o.scale)
    path, normals, mesh = _mesh_file(o, base_dir, subdivide, max_triangles) if shape == "mesh" else (None, None, None)
    arrays = path if isinstance(path, MeshArrays) else None
    path = None if arrays is not None else path
    groups = [(o.group, o.material)]
    if o.materials is not None:
        if shape != "mesh":
            raise SceneError("applies to shape = 'mesh' only", key="materials")
        groups = [(g, m) for g, m in _file_materials(o, path, mesh) if o.group in (None, g)]
    common = dict(shape=shape, shading=choice(o.shading, "shading", SHADINGS),
                  interpolation=choice(o.interpolation, "interpolation", INTERPOLATIONS), segments=segments,
                  translate=vec3(o.translate, "translate"), rotate=vec3(o.rotate, "rotate"), scale=scale, path=path,
                  normals=normals, subdivide=subdivide, materials=o.materials, cull=boolean(o.cull, "cull"), mesh=arrays,
                  **extra)
    out = []
    for group, material in groups:
        try:
            material = _material(material)
        except SceneError as e:
            raise e.within("material") from None
        out.append(Object(**common, material=material, group=group))
        _check_triangles(out[-1], max_triangles)
    return out


def validate_scene(scene: Scene) -> ValidScene:
    """Check every value of ``scene`` and return a canonical copy.

    A scene this returned, unchanged since, is returned as it is (:class:`ValidScene`).

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    ValidScene

    Raises
    ------
    SceneError
        Naming ``scene.source``, the dotted key and the fault.
    """
    if not isinstance(scene, Scene):
        raise SceneError(f"expected a wgshade.Scene, got {type(scene).__name__}")
    if type(scene) is ValidScene and scene.unchanged():
        return scene
    file = scene.source

    def section(prefix, fn, *args):
        try:
            return fn(*args)
        except SceneError as e:
            raise e.within(prefix, file) from None

    render = section("render", _render, scene.render)
    out = ValidScene(
        render=render,
        camera=section("camera", _camera, scene.camera),
        lighting=section("lighting", _lighting, scene.lighting),
        lights=[section(f"light[{i}]", _light, l) for i, l in enumerate(scene.lights)],
        objects=[part for i, o in enumerate(scene.objects)
                 for part in section(f"object[{i}]", _object, o, scene.base_dir, render.max_triangles)],
        source=file, base_dir=scene.base_dir,
    )
    total = sum(estimate_triangles(o) for o in out.objects)  # cached: each object's was just made
    if total > render.max_triangles:
        raise SceneError(f"the objects together would make {_over(total, render.max_triangles)}",
                         key="render.max_triangles", file=file)
    if scene.animation is not None:
        out.animation = section("animation", validate_animation, scene.animation, out)
    return out._seal()


def _file_materials(o: Object, path: str, mesh) -> list[tuple[str, Material]]:
    """materials = "file": (group, material) for each material group of the OBJ, the MTL's
    values under the object's own [object.material] keys."""
    if o.materials != "file":
        raise SceneError(f'must be "file", got {o.materials!r}', key="materials")
    if path is None:
        raise SceneError("materials = \"file\" reads Wavefront OBJ/MTL files: a mesh from memory has none",
                         key="materials")
    if not path.lower().endswith(".obj"):
        raise SceneError("materials = \"file\" reads Wavefront OBJ/MTL files", key="materials")
    library, _ = obj_materials(path)
    explicit = given_keys(o.material, Material())
    out = []
    for name in dict.fromkeys(n for n, _, _ in mesh.groups):
        if name not in library:
            raise SceneError(f"group {name!r} has no material in the file's mtllib", key="materials", file=path)
        m = library[name].material(Material())
        out.append((name, dataclasses.replace(m, **{k: getattr(o.material, k) for k in explicit})))
    return out


model.HOOKS.validate = validate_scene  # Scene.with_values validates through it
