"""The renderer: one long-lived wgpu device, pipelines cached by specialization, a frame plan
per scene, and float32 readback."""

from __future__ import annotations

import dataclasses
import math
import os
import pickle
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import wgpu

from ..errors import SceneError, ShaderError
from ..geometry.camera import product4, render_space, view_projection
from ..geometry.objects import Mesh, back_faces_hidden, covers_image, geometry_key, object_mesh
from ..geometry.shapes import plane_corners
from ..limits import BoundedCache
from ..output import SRGB8_BUCKET_SHIFT, srgb8_buckets, srgb8_edges, srgb_encode
from ..scene.animation import frame_scenes
from ..scene.model import Object, Scene
from ..scene.validate import validate_scene
from ..shading.compose import builtin_shader_dir, compose, read_sources
from ..shading.features import (
    KINDS,
    Binding,
    Features,
    PipelineKey,
    colours_binding,
    every_feature,
    frame_struct,
    light_bindings,
    material_struct,
    pipeline_keys,
    scene_features,
    vertex_layout,
)
from .device import describe_adapter, request_adapter, shader_error, wgpu_cause
from .readback import ReadbackPool, copy_rows, map_read
from .records import colour_row, flat_corners, light_row, record_planes, records
from .setup import TriangleLines
from .tiles import MAX_TILE, check_image_memory, tile_grid, tile_matrix

COLOUR_FORMAT = wgpu.TextureFormat.rgba32float
SRGB8_WGSL = (Path(__file__).parent / "srgb8.wgsl").read_text(encoding="utf-8")
BACKGROUND_WGSL = (Path(__file__).parent / "background.wgsl").read_text(encoding="utf-8")
NARROW_CLEAR = 0.5  # the background is drawn over the pixels last written where they are less of the image
DEPTH_FORMAT = wgpu.TextureFormat.depth32float
GEOMETRY_CACHE = 64  # objects' triangles kept for reuse: at most this many ...
GEOMETRY_CACHE_BYTES = 1 << 30  # ... and this much memory besides the newest (limits.BoundedCache)


@dataclass
class _Target:
    width: int
    height: int
    colour: wgpu.GPUTexture
    colour_view: wgpu.GPUTextureView
    depth_view: wgpu.GPUTextureView
    readback: wgpu.GPUBuffer
    row_bytes: int
    spare: wgpu.GPUBuffer | None = None  # a second readback buffer, for frame sequences
    packed: wgpu.GPUBuffer | None = None  # the 8-bit sRGB frame, written by encode_srgb8
    encode_group: wgpu.GPUBindGroup | None = None
    readback8: tuple = ()  # two readback buffers for 8-bit frames
    lent: ReadbackPool | None = None  # readback buffers lent to float frames (``copy=False``)
    lent8: ReadbackPool | None = None  # and to 8-bit ones
    # (x0, y0, x1, y1): the pixels that may differ from ``cleared``, the background of the last
    # clear (every other pixel holds it); None: not known, the next frame clears all
    written: tuple | None = None
    cleared: tuple | None = None


def same_values(a, b) -> bool:
    """Equal values of equal types, all the way down (so True is not 1 and [1] is not (1,)):
    a scene that is the same as a validated one in this sense would validate to it."""
    if type(a) is not type(b):
        return False
    if dataclasses.is_dataclass(a):
        return all(same_values(getattr(a, name), getattr(b, name)) for name in _field_names(type(a)))
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(same_values(x, y) for x, y in zip(a, b, strict=False))
    return a == b  # NaN is never equal: such a scene goes through validation, which rejects it


@lru_cache(maxsize=None)
def _field_names(cls) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


def _pickled(scene) -> bytes | None:
    """``scene`` as pickle bytes, or None if it does not pickle. Equal bytes mean equal values
    of equal types all the way down, floats bit for bit (stricter than :func:`same_values`
    only for −0.0 against 0.0, which then validates again), at a fifth of its cost or less
    (36 against 120 µs for a plane and a light, 61 against 690 µs with 16 lights)."""
    try:
        return pickle.dumps(scene, protocol=5)
    except Exception:  # noqa: BLE001 (anything a user put into a scene)
        return None


def _read_only(image: np.ndarray, copy: bool) -> np.ndarray:
    """A frame made on the host, read-only where ``copy`` is False, as lent frames are."""
    if not copy:
        image.flags.writeable = False
    return image


def _mesh_mtimes(scene: Scene) -> tuple:
    """(path, mtime) of every mesh file: an edited file is new geometry even in an equal scene."""
    return tuple((o.path, os.stat(o.path).st_mtime_ns) for o in scene.objects if o.path)


@dataclass
class _FramePlan:
    """What drawing one validated scene needs, kept so that rendering an equal scene again
    skips validation, packing and uploads (each costs host time on every frame)."""

    scene: Scene  # validated
    mtimes: tuple
    target: "_Target"
    depth: bool
    frame_group: wgpu.GPUBindGroup
    draws: list
    background: tuple
    size: tuple = (0, 0)  # the image's (width, height)
    tiles: list | None = None  # (x0, y0, width, height) of each tile, or None for one pass
    frame: tuple | None = None  # (buffer, struct, row, view-projection) to rewrite per tile
    clear: bool = True  # False: the draws cover every pixel (a lone plane over the view)
    screen_box: tuple | None = None  # (x0, y0, x1, y1) holding every pixel drawn (_screen_box); None: not known
    fingerprint: bytes | None | bool = False  # the validated scene pickled (None: it does not pickle)

    def still_valid(self, scene: Scene) -> bool:
        if self.fingerprint is False:  # made when first asked: the plan's scene is wgshade's own copy
            self.fingerprint = _pickled(self.scene)
        if self.fingerprint is not None:  # equal bytes: equal values of equal types (:func:`same_values`)
            if _pickled(scene) != self.fingerprint:
                return False
        elif not same_values(scene, self.scene):
            return False
        try:
            return _mesh_mtimes(self.scene) == self.mtimes
        except OSError:  # a mesh file went away: the full path reports it
            return False


@dataclass
class _GeometryBuffers:
    """One object's triangles as drawn: vertex records and, unless flat, an index buffer
    whose first index of each triangle is that triangle's own record (see :func:`records`)."""

    vertices: wgpu.GPUBuffer
    indices: wgpu.GPUBuffer | None
    count: int  # indices (or, flat, vertices) to draw
    positions: np.ndarray  # (N, 3) float32 vertices, normals and (F, 3) triangles, for the set-up
    normals: np.ndarray
    faces: np.ndarray
    shading: str
    constant_normals: bool
    n_records: int = 0
    planes: wgpu.GPUBuffer | None = None  # the weight planes of the last camera set up
    planes_for: tuple | None = None  # (view-projection bytes, width, height, linear, affine, culled) set up for
    planes_data: np.ndarray | None = None  # what ``planes`` holds: tiles shift its anchors
    index_data: np.ndarray | None = None  # (F, 3) uint32: what ``indices`` holds
    kept_buffer: wgpu.GPUBuffer | None = None  # the indices of the triangles a set-up kept (Renderer._kept_indices)
    drawn: tuple | None = None  # (index buffer, count) to draw after the last set-up; None: ``indices``
    lines: TriangleLines | None = None  # what of the set-up does not depend on the camera
    positions64: np.ndarray | None = None  # (3, N) float64 copy of the positions, for each camera's clip coordinates
    solid: bool = False  # the mesh encloses a solid (geometry.objects.encloses_solid)
    convex: bool = False  # and a convex one (geometry.objects.convex_solid)
    bounds: np.ndarray | None = None  # (2, 3) float64: the positions' smallest and largest corner, once needed
    cull_for: tuple = (b"", False)  # (view-projection bytes, back faces hidden) last decided
    clip_for: tuple = (b"", None)  # (view-projection bytes, (N, 4) float64 clip coordinates) last worked out
    drawn_in: int = 0  # the frame (Renderer._frames_planned) that last drew it

    def __post_init__(self):
        if self.positions64 is None:
            self.positions64 = np.ascontiguousarray(self.positions.T, dtype=np.float64)

    def nbytes(self) -> int:
        """The memory it holds: its host arrays and its device buffers (lavapipe's are host
        memory too)."""
        lines = () if self.lines is None else (self.lines.corners, self.lines.lines, self.lines.values)
        arrays = (self.positions, self.normals, self.faces, self.positions64, self.index_data, self.planes_data,
                  self.clip_for[1], *lines)
        buffers = (self.vertices, self.indices, self.planes, self.kept_buffer)
        return sum(a.nbytes for a in arrays if a is not None) + sum(b.size for b in buffers if b is not None)

    def clip(self, vp: np.ndarray) -> np.ndarray:
        """(N, 4) float64: the vertices in clip space under ``vp``, worked out once per camera
        for the culling decision and the set-up."""
        key = vp.tobytes()
        if self.clip_for[0] != key:
            clip = (np.einsum("rc,cv->rv", vp[:, :3], self.positions64) + vp[:, 3:]).T  # no BLAS: see setup._times
            clip.flags.writeable = False  # shared by both
            self.clip_for = (key, clip)
        return self.clip_for[1]


def _near_first(objects: list[tuple], camera) -> list[tuple]:
    """The draws (as :meth:`Renderer._object_draws` lists them) nearest first, by the depth along
    the view of each one's nearest bounding-box corner; ties keep the scene's order. With the
    depth test, a nearer object drawn first hides the fragments behind it before they are
    shaded. The image is the same wherever the reference cares: only surfaces of two objects
    at equal depths could come out the other way, and the reference does not care there."""
    eye = np.asarray(camera.eye, dtype=np.float64)
    forward = np.asarray(camera.target, dtype=np.float64) - eye
    forward /= np.linalg.norm(forward)

    def depth(draw) -> float:
        gb = draw[3]
        if gb.bounds is None:
            gb.bounds = np.stack([gb.positions64.min(axis=1), gb.positions64.max(axis=1)])  # (2, 3)
        corners = np.stack(np.meshgrid(*gb.bounds.T, indexing="ij"), axis=-1).reshape(-1, 3)
        return float(((corners - eye) * forward).sum(axis=1).min())  # no BLAS: see setup._times

    return sorted(objects, key=depth)


def _covers(objects: list[tuple], vp: np.ndarray, w: int, h: int) -> bool:
    """Whether the draws cover every pixel: one plane whose square covers the image
    (:func:`wgshade.geometry.objects.covers_image`)."""
    if len(objects) != 1 or objects[0][1].shape != "plane":
        return False
    _, obj, _, gb, _, _ = objects[0]
    return covers_image(gb.positions[plane_corners(obj.segments)], vp, w, h)


BOX_MARGIN = 2.0  # px: the GPU's float32 transform and snapping move a corner far less


def _screen_box(objects: list[tuple], vp: np.ndarray, w: int, h: int) -> tuple | None:
    """(x0, y0, x1, y1), the pixels that hold every pixel centre the draws may cover: the box
    of their projected vertices, :data:`BOX_MARGIN` wider, in the image; None where a vertex
    is at or behind the eye (its triangles are clipped into new corners)."""
    x0 = y0 = np.inf
    x1 = y1 = -np.inf
    for _, _, _, gb, _, _ in objects:
        clip = gb.clip(vp)
        if not len(clip):
            continue
        cw = clip[:, 3]
        if not cw.min() > 0.0:
            return None
        sx, sy = clip[:, 0] / cw, clip[:, 1] / cw
        x0, x1 = min(x0, (sx.min() + 1.0) * (w / 2.0)), max(x1, (sx.max() + 1.0) * (w / 2.0))
        y0, y1 = min(y0, (1.0 - sy.max()) * (h / 2.0)), max(y1, (1.0 - sy.min()) * (h / 2.0))
    if x0 == np.inf:
        return 0, 0, 0, 0
    if not all(map(math.isfinite, (x0, x1, y0, y1))):
        return None
    m = BOX_MARGIN
    return (int(min(max(math.floor(x0 - m), 0), w)), int(min(max(math.floor(y0 - m), 0), h)),
            int(min(max(math.ceil(x1 + m), 0), w)), int(min(max(math.ceil(y1 + m), 0), h)))


class Renderer:
    """Renders scenes on one long-lived wgpu device.

    Pipelines are cached by their specialization (:class:`PipelineKey`);
    rendering a scene again with other light or material values, camera or
    transforms only rewrites buffers.

    Parameters
    ----------
    shader_dir : str, optional
        Folder with replacement WGSL files (default: the built-in ones).
    specialize : bool, optional
        False compiles every feature into every pipeline (a debug switch that shows what
        specialization saves; the images stay the same, see :func:`specialize.every_feature`).
    tile : int, optional
        Images wider or taller than this (default 4096, and never more than the device allows)
        are rendered in tiles of at most ``tile`` × ``tile`` pixels, each drawn with the
        viewport offset by its corner (past the device's largest viewport, with its own
        projection, :func:`tile_matrix`) and the same interpolation set-up.
    cull : bool, optional
        True (default) draws only the front faces of an object whose back faces cannot be
        seen (:func:`wgshade.geometry.objects.back_faces_hidden`: a solid wholly beyond the
        near plane); the image is the same. A lone convex solid so drawn
        (:func:`wgshade.geometry.objects.convex_solid`) needs no depth test either, and gets
        none. False draws every face of every object, with the depth test (a debug switch; an
        object's own ``cull = false`` does it for that object). Either way, triangles the GPU
        cannot draw (sure back faces where they are culled, triangles beyond the image) get no
        interpolation set-up (:func:`wgshade.gpu.setup.may_be_drawn`) and are not drawn;
        ``stats["triangles_left_out"]`` counts them.
    """

    def __init__(self, *, shader_dir: str | os.PathLike | None = None, specialize: bool = True,
                 tile: int = MAX_TILE, cull: bool = True):
        self.specialize = specialize
        self.cull = cull
        self.adapter = request_adapter()
        self.device = self.adapter.request_device_sync(required_limits={})
        self.max_texture = int(self.device.limits["max-texture-dimension-2d"])
        # the largest pass: a texture the device takes, whose readback fits one buffer
        buffer_side = math.isqrt(int(self.device.limits["max-buffer-size"]) // 16) // 64 * 64
        self.tile = max(1, min(int(tile), self.max_texture, buffer_side))
        self.shader_dir = os.fspath(shader_dir) if shader_dir is not None else str(builtin_shader_dir())
        self.sources = read_sources(self.shader_dir)
        self.stats = {"shader_modules": 0, "pipelines": 0, "frames": 0, "set_ups": 0, "culled_draws": 0,
                      "clears_left_out": 0, "clears_narrowed": 0, "depth_tests_left_out": 0, "triangles_left_out": 0}
        self._pipelines: dict[tuple[PipelineKey, bool], wgpu.GPURenderPipeline] = {}
        self._modules: dict[PipelineKey, wgpu.GPUShaderModule] = {}
        self._layouts: dict[Features, tuple] = {}
        self._frames_planned = 0
        # objects' triangles kept for reuse, never those the frame in hand draws
        self._geometry = BoundedCache(GEOMETRY_CACHE, GEOMETRY_CACHE_BYTES, _GeometryBuffers.nbytes,
                                      keep=lambda gb: gb.drawn_in == self._frames_planned)
        self._background_pipelines: tuple | None = None  # (bind group layout, {depth: pipeline}), made when first needed
        self._storage: dict[tuple, wgpu.GPUBuffer] = {}  # reusable buffer slots by name
        self._uploaded: dict[tuple, bytes] = {}  # what each slot holds
        self._groups: dict[tuple, wgpu.GPUBindGroup] = {}  # keyed by the buffer objects they bind
        self._target: _Target | None = None
        self._last_frame: _FramePlan | None = None  # the last scene's draws: an equal scene reuses them
        self._srgb8: tuple | None = None  # the 8-bit encoder: bind group layout, pipeline, edges, buckets

    @property
    def adapter_description(self) -> str:
        return describe_adapter(self.adapter)

    # --- shaders and pipelines ------------------------------------------------------

    def wgsl(self, scene: Scene) -> dict[PipelineKey, str]:
        """The composed WGSL of each shader module the scene needs (validated first).

        Pipelines that differ only in the ``SHININESS`` override share a module.
        """
        s, f = self._plan(validate_scene(scene))
        modules = dict.fromkeys(k.module_key() for k in pipeline_keys(s, f))
        return {k: compose(k, self.sources, self.shader_dir).code for k in modules}

    def specialization(self, scene: Scene) -> list[str]:
        """Each pipeline of ``scene`` in words: shading, features and the constants it bakes in."""
        s, f = self._plan(validate_scene(scene))
        out = []
        for k in dict.fromkeys(pipeline_keys(s, f)):
            parts = [k.shading, *sorted(k.names() - {k.shading}), f"lights {'/'.join(map(str, f.counts))}"]
            if k.features.specular:
                parts.append(f"shininess {k.shininess:g}")
            out.append(" ".join(parts))
        return out

    def _plan(self, s: Scene) -> tuple[Scene, Features]:
        """The scene as drawn and its features: specialized, or every feature (debug)."""
        if self.specialize:
            return s, scene_features(s)
        return every_feature(s)

    def set_sources(self, sources: dict[str, str], *, folder: str | os.PathLike | None = None,
                    scene: Scene | None = None) -> bool:
        """Switch to other WGSL sources (file name -> text), e.g. after an edit.

        ``folder`` is where they come from, for error messages.

        With ``scene``, its pipelines are compiled from the new sources first: if one
        fails, the renderer keeps the sources and pipelines it had and the error is
        raised. The pipelines of the old sources are released.

        Returns
        -------
        changed : bool
            False when ``sources`` equal the current ones (nothing is recompiled).

        Raises
        ------
        ShaderError
            A pipeline of ``scene`` failed to compile from the new sources.
        """
        folder = os.fspath(folder) if folder is not None else self.shader_dir
        if sources == self.sources:
            self.shader_dir = folder
            return False
        saved = self.sources, self.shader_dir, self._modules, self._pipelines
        self.sources, self.shader_dir, self._modules, self._pipelines = dict(sources), folder, {}, {}
        self._last_frame = None
        if scene is not None:
            try:
                self.prepare(scene)
            except ShaderError:
                self.sources, self.shader_dir, self._modules, self._pipelines = saved
                raise
        return True

    def prepare(self, scene: Scene) -> int:
        """Compile the pipelines ``scene`` needs that are not cached yet; returns how many.

        The objects' triangles are made and uploaded too: whether a pipeline culls back
        faces depends on them and on the camera."""
        before = self.stats["pipelines"]
        s = render_space(validate_scene(scene))
        s, f = self._plan(s)
        vp = view_projection(s.camera, s.render.width, s.render.height)
        self._object_draws(s, pipeline_keys(s, f), vp)
        return self.stats["pipelines"] - before

    def _object_draws(self, s: Scene, keys: list[PipelineKey], vp: np.ndarray) -> list[tuple]:
        """(index, object, key, geometry buffers, pipeline, culls) of each object with
        triangles, compiling what is missing: every shader module first, so that a shader's
        fault is reported before any object's."""
        for key in keys:
            self._module(key)
        self._frames_planned += 1
        out = []
        for i, (obj, key) in enumerate(zip(s.objects, keys, strict=False)):
            try:
                gb = self._geometry_buffers(obj, key)
            except SceneError as e:
                raise e.within(f"object[{i}]", s.source) from None
            if gb.count:
                out.append((i, obj, key, gb, obj.cull and self._culls(gb, vp)))
        if len(out) == 1 and out[0][4] and out[0][3].convex:
            # one convex solid drawn alone, its back faces culled: no triangle can hide another
            out[0] = (*out[0][:2], dataclasses.replace(out[0][2], depth=False), *out[0][3:])
        return [(i, obj, key, gb, self._pipeline(key, cull=cull), cull) for i, obj, key, gb, cull in out]

    def _culls(self, gb: "_GeometryBuffers", vp: np.ndarray) -> bool:
        """Whether the geometry's back faces are left out for this camera (decided again only
        when it moved): :func:`wgshade.geometry.objects.back_faces_hidden`."""
        if not self.cull:
            return False
        if gb.cull_for[0] != vp.tobytes():
            mesh = Mesh(gb.positions64.T, gb.normals, gb.faces, gb.solid)  # the same values, converted once
            gb.cull_for = (vp.tobytes(), back_faces_hidden(mesh, vp, clip=gb.clip(vp)))
        return gb.cull_for[1]

    def _bind_layouts(self, f: Features):
        if f not in self._layouts:
            vis = wgpu.ShaderStage.VERTEX | wgpu.ShaderStage.FRAGMENT

            def entry(binding: int, space: str) -> dict:
                kind = wgpu.BufferBindingType.uniform if space == "uniform" else wgpu.BufferBindingType.read_only_storage
                return {"binding": binding, "visibility": vis, "buffer": {"type": kind}}

            frame = self.device.create_bind_group_layout(
                entries=[entry(0, "uniform")] + [entry(b.binding, b.space) for b in light_bindings(f).values()])
            colours = colours_binding(f)
            material = self.device.create_bind_group_layout(
                entries=[entry(0, "uniform")] + ([entry(1, colours.space)] if colours else []))
            layout = self.device.create_pipeline_layout(bind_group_layouts=[frame, material])
            self._layouts[f] = (frame, material, layout)
        return self._layouts[f]

    def _module(self, key: PipelineKey) -> wgpu.GPUShaderModule:
        module = self._modules.get(key.module_key())
        if module is None:
            composed = compose(key, self.sources, self.shader_dir)
            label = key.stage_file
            try:
                module = self.device.create_shader_module(label=label, code=composed.code)
            except wgpu.GPUError as e:
                raise shader_error(composed, label, e, self.shader_dir) from None
            self._modules[key.module_key()] = module
            self.stats["shader_modules"] += 1
        return module

    def _pipeline(self, key: PipelineKey, *, cull: bool = False) -> wgpu.GPURenderPipeline:
        """The render pipeline of ``key``; with ``cull``, drawing front faces only."""
        if (key, cull) in self._pipelines:
            return self._pipelines[key, cull]
        module = self._module(key)
        constants = {"SHININESS": key.shininess} if key.features.specular else {}
        try:
            pipeline = self._create_render_pipeline(key, module, constants, vertex_layout(key).buffers(), cull)
        except wgpu.GPUError as e:  # e.g. an edited shader lost an entry point or changed a binding
            raw = str(getattr(e, "message", None) or e).strip()
            path = os.path.join(self.shader_dir, key.stage_file)
            raise ShaderError(f"{path}: error: {wgpu_cause(raw)}", path=path, raw=raw) from None
        self.stats["pipelines"] += 1
        self._pipelines[key, cull] = pipeline
        return pipeline

    def _create_render_pipeline(self, key: PipelineKey, module, constants: dict, buffers: list,
                                cull: bool = False) -> wgpu.GPURenderPipeline:
        # front faces wind counter-clockwise (geometry.objects.object_mesh keeps them so)
        return self.device.create_render_pipeline(
            layout=self._bind_layouts(key.features)[2],
            vertex={"module": module, "entry_point": "vs_main", "constants": constants, "buffers": buffers},
            primitive={"topology": wgpu.PrimitiveTopology.triangle_list, "front_face": wgpu.FrontFace.ccw,
                       "cull_mode": wgpu.CullMode.back if cull else wgpu.CullMode.none},
            depth_stencil={"format": DEPTH_FORMAT, "depth_write_enabled": True,
                           "depth_compare": wgpu.CompareFunction.less} if key.depth else None,
            multisample={"count": 1},
            fragment={"module": module, "entry_point": "fs_main", "constants": constants,
                      "targets": [{"format": COLOUR_FORMAT}]},
        )

    # --- data ---------------------------------------------------------------------------

    def _array_buffer(self, name, binding: Binding, rows: list[dict]) -> wgpu.GPUBuffer:
        usage = wgpu.BufferUsage.UNIFORM if binding.space == "uniform" else wgpu.BufferUsage.STORAGE
        return self._buffer(name, binding.struct.pack(rows), usage)

    def _buffer(self, name, data: np.ndarray, usage) -> wgpu.GPUBuffer:
        """A reusable buffer slot, grown (to a power of two) only when ``data`` does not fit."""
        nbytes = max(data.nbytes, 16)
        buf = self._storage.get(name)
        if buf is None or buf.size < nbytes:
            if buf is not None:  # bind groups holding the buffer it replaces are stale
                self._groups = {k: g for k, g in self._groups.items() if buf not in k}
            buf = self.device.create_buffer(size=1 << (nbytes - 1).bit_length(), usage=usage | wgpu.BufferUsage.COPY_DST)
            self._storage[name] = buf
            self._uploaded.pop(name, None)
        content = data.tobytes()
        if self._uploaded.get(name) != content:  # each wgpu call costs ~10 µs: skip unchanged uploads
            self.device.queue.write_buffer(buf, 0, content)
            self._uploaded[name] = content
        return buf

    def _geometry_buffers(self, obj: Object, pipeline: PipelineKey) -> _GeometryBuffers:
        # the planes buffer depends on the interpolation; flat shading has none
        constant_normals = pipeline.constant_normals
        key = (*geometry_key(obj), obj.shading, constant_normals, obj.interpolation if obj.shading != "flat" else None)
        gb = self._geometry.get(key)
        if gb is not None:
            gb.drawn_in = self._frames_planned
            return gb
        mesh = object_mesh(obj)
        usage = wgpu.BufferUsage.VERTEX
        if obj.shading == "flat":
            corners = flat_corners(mesh, pipeline)
            gb = _GeometryBuffers(self.device.create_buffer_with_data(data=corners, usage=usage), None,
                                  len(corners), mesh.positions, mesh.normals, mesh.faces, "flat", False)
        else:
            data, index = records(mesh, pipeline)
            gb = _GeometryBuffers(self.device.create_buffer_with_data(data=data, usage=usage),
                                  self.device.create_buffer_with_data(data=index, usage=wgpu.BufferUsage.INDEX),
                                  index.size, mesh.positions, mesh.normals, mesh.faces, obj.shading, constant_normals,
                                  len(data), index_data=index)
        gb.solid, gb.convex = mesh.solid, mesh.convex
        gb.drawn_in = self._frames_planned
        # an object that moves every frame gets new triangles every frame: kept by count
        # alone, 64 of a large mesh's took tens of GB
        self._geometry.put(key, gb)
        return gb

    def _planes(self, gb: _GeometryBuffers, pipeline: PipelineKey, vp: np.ndarray, w: int, h: int,
                linear: bool, culled: bool) -> wgpu.GPUBuffer:
        """The geometry's interpolation planes for this camera: set up again only when it moved.
        Triangles the GPU cannot draw get none (:func:`records.record_planes`) and are not
        drawn either (:meth:`_kept_indices`); ``culled``: the pipeline culls back faces."""
        key = (vp.tobytes(), w, h, linear, pipeline.affine, culled)
        if gb.planes_for != key:
            # a projection per tile would round the corners otherwise
            data, kept = record_planes(gb, pipeline, vp, w, h, linear=linear, culled=culled,
                                       leave_out=self._tiles_share_viewport(w, h))
            if gb.planes is None or gb.planes.size != data.nbytes:
                gb.planes = self.device.create_buffer(size=max(data.nbytes, 16),
                                                      usage=wgpu.BufferUsage.VERTEX | wgpu.BufferUsage.COPY_DST)
            self.device.queue.write_buffer(gb.planes, 0, data)
            gb.drawn = self._kept_indices(gb, kept)
            gb.planes_for, gb.planes_data = key, data
            self.stats["set_ups"] += 1
        return gb.planes

    def _kept_indices(self, gb: _GeometryBuffers, kept: np.ndarray | None) -> tuple | None:
        """An index buffer of only the triangles ``kept``, in their order, and its count (None:
        every triangle is kept). lavapipe then neither shades the vertices of the others nor
        bins them (0.95–1.00× the time of the sphere's frames: docs/performance.md), and the
        image is the same: the GPU drew no fragment of them."""
        if kept is None:
            return None
        self.stats["triangles_left_out"] += len(gb.index_data) - len(kept)
        index = gb.index_data.take(kept, axis=0)
        if gb.kept_buffer is None:
            gb.kept_buffer = self.device.create_buffer(size=max(gb.index_data.nbytes, 16),
                                                       usage=wgpu.BufferUsage.INDEX | wgpu.BufferUsage.COPY_DST)
        if index.size:
            self.device.queue.write_buffer(gb.kept_buffer, 0, index)
        return gb.kept_buffer, index.size

    def _frame_bind_group(self, s: Scene, f: Features, vp: np.ndarray) -> tuple[wgpu.GPUBindGroup, tuple]:
        st = frame_struct(f)
        row = {"view_proj": vp.T}
        if f.specular:
            eye, target = np.array(s.camera.eye), np.array(s.camera.target)
            if f.viewer == "local":
                row["eye"] = eye
            else:
                row["view_dir"] = (eye - target) / np.linalg.norm(eye - target)
        frame = self._buffer(("frame", f), st.pack([row]), wgpu.BufferUsage.UNIFORM)
        entries = [{"binding": 0, "resource": {"buffer": frame}}]
        for kind, b in light_bindings(f).items():
            buf = self._array_buffer(("lights", kind, f), b, [light_row(l, f) for l in s.lights if l.type == kind])
            entries.append({"binding": b.binding, "resource": {"buffer": buf}})
        gkey = (f, *(e["resource"]["buffer"] for e in entries))
        if gkey not in self._groups:
            self._groups[gkey] = self.device.create_bind_group(layout=self._bind_layouts(f)[0], entries=entries)
        return self._groups[gkey], (frame, st, row, vp)

    def _material_group(self, index: int, obj: Object, s: Scene, f: Features) -> wgpu.GPUBindGroup:
        m = obj.material
        row = {"base": np.add(m.emission, np.multiply(m.ambient, s.lighting.global_ambient))}
        buf = self._buffer(("material", index, f), material_struct(f).pack([row]), wgpu.BufferUsage.UNIFORM)
        entries = [{"binding": 0, "resource": {"buffer": buf}}]
        colours = colours_binding(f)
        if colours is not None:
            ordered = [l for kind in KINDS for l in s.lights if l.type == kind]
            cbuf = self._array_buffer(("colours", index, f), colours, [colour_row(m, l, f) for l in ordered])
            entries.append({"binding": 1, "resource": {"buffer": cbuf}})
        gkey = ("material", f, *(e["resource"]["buffer"] for e in entries))
        if gkey not in self._groups:
            self._groups[gkey] = self.device.create_bind_group(layout=self._bind_layouts(f)[1], entries=entries)
        return self._groups[gkey]

    def _target_for(self, width: int, height: int) -> _Target:
        t = self._target
        if t is not None and (t.width, t.height) == (width, height):
            return t
        colour = self.device.create_texture(size=(width, height, 1), format=COLOUR_FORMAT,
                                            usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC
                                            | wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.COPY_DST)
        depth = self.device.create_texture(size=(width, height, 1), format=DEPTH_FORMAT,
                                           usage=wgpu.TextureUsage.RENDER_ATTACHMENT)
        row_bytes = -(-16 * width // 256) * 256
        readback = self.device.create_buffer(size=row_bytes * height,
                                             usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)
        self._target = _Target(width, height, colour, colour.create_view(), depth.create_view(), readback, row_bytes)
        return self._target

    # --- rendering -------------------------------------------------------------------------

    def render(self, scene: Scene, *, srgb8: bool = False, copy: bool = True) -> np.ndarray:
        """Render ``scene``.

        Parameters
        ----------
        srgb8 : bool, optional
            Return the 8-bit sRGB image a PNG or GIF stores instead, encoded on the device
            from the same float32 frame (3 bytes a pixel read back instead of 16, no host arithmetic).
        copy : bool, optional
            False: return a read-only array over the memory the frame was read back into,
            with no copy on the host (the same values). The renderer keeps that memory for the
            array while it, or any view of it, is alive, and reuses it afterwards
            (:mod:`wgshade.gpu.readback`). A float frame whose rows are padded on the device
            (a width not a multiple of 16) is then not C-contiguous.

        Returns
        -------
        image : (H, W, 4) float32, or (H, W, 3) uint8 with ``srgb8``
            Linear RGBA, unclamped; row 0 is the top row; alpha is 1 where a
            surface covers the pixel centre and 0 elsewhere. With ``srgb8``: clamped sRGB,
            equal value for value to :func:`wgshade.output.srgb_encode` of the float image
            (the device counts the float32 edges of :func:`wgshade.output.srgb8_buckets`).

        Raises
        ------
        SceneError
            Invalid scene, or an image larger than the device allows.
        ShaderError
            The WGSL failed to compile.
        """
        plan = self._last_frame
        if plan is None or not plan.still_valid(scene):
            plan = self._new_plan(validate_scene(scene))
        if srgb8:
            return self._draw8(plan, copy)
        return self._draw(plan, copy)

    def _new_plan(self, v: Scene, *, check_memory: bool = True) -> "_FramePlan":
        self._last_frame = None  # a failing scene leaves no plan behind
        self._last_frame = self._frame_plan(v, check_memory)
        return self._last_frame

    def _frame_plan(self, v: Scene, check_memory: bool = True) -> "_FramePlan":
        """For a validated scene: compile what is missing, upload what changed, list the
        draws. A sequence's later frames, of the first one's size, skip the memory check."""
        s = render_space(v)
        w, h = s.render.width, s.render.height
        if check_memory:
            check_image_memory(w, h, s.source)
        tiles = tile_grid(w, h, self.tile)
        s, f = self._plan(s)
        keys = pipeline_keys(s, f)
        vp = view_projection(s.camera, w, h)
        objects = self._object_draws(s, keys, vp)
        frame_group, frame = self._frame_bind_group(s, f, vp)
        draws = []
        depth = any(key.depth for _, _, key, *_ in objects)
        if depth and len(objects) > 1:
            objects = _near_first(objects, s.camera)
        culled = {}  # objects of the same triangles share their set-up: back faces left out only if all cull them
        for _, _, _, gb, _, cull in objects:
            culled[id(gb)] = culled.get(id(gb), True) and cull
        for i, obj, key, gb, pipeline, cull in objects:
            planes = None
            if obj.shading != "flat":
                planes = self._planes(gb, key, vp, w, h, obj.interpolation == "screen", culled[id(gb)])
            draws.append((pipeline, self._material_group(i, obj, s, f), gb, planes, cull))
        tw, th = (w, h) if tiles is None else (max(t[2] for t in tiles), max(t[3] for t in tiles))
        clear = depth or not _covers(objects, vp, w, h)
        box = _screen_box(objects, vp, w, h) if clear and tiles is None else None  # only a cleared pass keeps one
        return _FramePlan(v, _mesh_mtimes(v), self._target_for(tw, th), depth, frame_group, draws,
                          tuple(s.render.background), (w, h), tiles, frame, clear=clear, screen_box=box)

    def _draw8(self, plan: "_FramePlan", copy: bool = True) -> np.ndarray:
        """The frame as 8-bit sRGB (H, W, 3): encoded on the device, or for tiled frames on
        the host from the float frame (the same bytes either way)."""
        if plan.tiles is not None:
            return _read_only(srgb_encode(self._draw(plan)[..., :3]), copy)
        self.stats["frames"] += 1
        if not copy:
            return self._lent_frame(plan, srgb8=True)
        w, h = plan.size
        readback = self._encoder(plan.target)[0]
        self._submit(plan, readback, srgb8=True)
        map_read(readback)
        return self._copy_out8(readback, w, h)

    def _pool(self, target: _Target, srgb8: bool) -> ReadbackPool:
        """The target's pool of readback buffers to lend (made when first needed)."""
        if srgb8:
            self._encoder(target)
            if target.lent8 is None:
                target.lent8 = ReadbackPool(self.device, target.packed.size)
            return target.lent8
        if target.lent is None:
            target.lent = ReadbackPool(self.device, target.readback.size)
        return target.lent

    def _lend(self, target: _Target, buffer: wgpu.GPUBuffer, w: int, h: int, srgb8: bool) -> np.ndarray:
        """The mapped ``buffer`` as a read-only frame, lent from the target's pool."""
        if srgb8:
            return self._pool(target, True).lend(buffer, (h, w, 3), (3 * w, 3, 1), np.uint8)
        return self._pool(target, False).lend(buffer, (h, w, 4), (target.row_bytes, 16, 4), np.float32)

    def _lent_frame(self, plan: "_FramePlan", *, srgb8: bool) -> np.ndarray:
        """Draw the plan into a buffer of the pool and lend it, with no copy on the host."""
        pool = self._pool(plan.target, srgb8)
        buffer = pool.acquire()
        try:
            self._submit(plan, buffer, srgb8=srgb8)
            map_read(buffer)
        except BaseException:
            if buffer.map_state == "unmapped":
                pool.release(buffer)
            raise
        return self._lend(plan.target, buffer, *plan.size, srgb8)

    def _encoder(self, target: _Target) -> tuple:
        """The 8-bit readback buffers of ``target`` (made when first needed), with the
        compute pipeline of wgshade/gpu/srgb8.wgsl and its bind group."""
        if self._srgb8 is None:
            module = self.device.create_shader_module(code=SRGB8_WGSL)
            layout = self.device.create_bind_group_layout(entries=[
                {"binding": 0, "visibility": wgpu.ShaderStage.COMPUTE,
                 "texture": {"sample_type": wgpu.TextureSampleType.unfilterable_float}},
                {"binding": 1, "visibility": wgpu.ShaderStage.COMPUTE,
                 "buffer": {"type": wgpu.BufferBindingType.storage}},
                {"binding": 2, "visibility": wgpu.ShaderStage.COMPUTE,
                 "buffer": {"type": wgpu.BufferBindingType.read_only_storage}},
                {"binding": 3, "visibility": wgpu.ShaderStage.COMPUTE,
                 "buffer": {"type": wgpu.BufferBindingType.read_only_storage}}])
            pipeline = self.device.create_compute_pipeline(
                layout=self.device.create_pipeline_layout(bind_group_layouts=[layout]),
                compute={"module": module, "entry_point": "encode_srgb8",
                         "constants": {"BUCKET_SHIFT": SRGB8_BUCKET_SHIFT}})
            edges = np.append(srgb8_edges(), np.float32(np.inf))  # the last: no edge above
            counts = srgb8_buckets()
            words = np.zeros(-(-len(counts) // 4) * 4, np.uint8)
            words[: len(counts)] = counts
            self._srgb8 = (layout, pipeline,
                           self.device.create_buffer_with_data(data=edges, usage=wgpu.BufferUsage.STORAGE),
                           self.device.create_buffer_with_data(data=words.view(np.uint32), usage=wgpu.BufferUsage.STORAGE))
        if target.packed is None:
            size = 12 * -(-target.width * target.height // 4)  # three words for each four pixels
            target.packed = self.device.create_buffer(size=size, usage=wgpu.BufferUsage.STORAGE
                                                      | wgpu.BufferUsage.COPY_SRC)
            target.encode_group = self.device.create_bind_group(layout=self._srgb8[0], entries=[
                {"binding": 0, "resource": target.colour_view},
                {"binding": 1, "resource": {"buffer": target.packed}},
                {"binding": 2, "resource": {"buffer": self._srgb8[2]}},
                {"binding": 3, "resource": {"buffer": self._srgb8[3]}}])
            target.readback8 = tuple(self.device.create_buffer(
                size=size, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ) for _ in range(2))
        return target.readback8

    def encode_srgb8(self, image: np.ndarray) -> np.ndarray:
        """Any (H, W, 4) float32 linear image through the device's 8-bit sRGB encoder, as
        :meth:`render` with ``srgb8`` applies it to a frame (for checking it on chosen values).

        Returns
        -------
        (H, W, 3) uint8
        """
        h, w = image.shape[:2]
        target = self._target_for(w, h)
        target.written = None  # the image replaces what the frames left: the next frame clears all
        self.device.queue.write_texture({"texture": target.colour}, np.ascontiguousarray(image, np.float32),
                                        {"bytes_per_row": 16 * w, "rows_per_image": h}, (w, h, 1))
        readback = self._encoder(target)[0]
        encoder = self.device.create_command_encoder()
        self._encode_pass(encoder, target, readback)
        self.device.queue.submit([encoder.finish()])
        map_read(readback)
        return self._copy_out8(readback, w, h)

    def _encode_pass(self, encoder, target: _Target, readback: wgpu.GPUBuffer) -> None:
        cp = encoder.begin_compute_pass()
        cp.set_pipeline(self._srgb8[1])
        cp.set_bind_group(0, target.encode_group)
        groups = -(-target.width * target.height // 256)  # 64 invocations of four pixels each
        across = min(groups, 65535)  # the least maxComputeWorkgroupsPerDimension
        cp.dispatch_workgroups(across, -(-groups // across))
        cp.end()
        encoder.copy_buffer_to_buffer(target.packed, 0, readback, 0, target.packed.size)

    @staticmethod
    def _copy_out8(readback: wgpu.GPUBuffer, w: int, h: int, *, bands: bool = True) -> np.ndarray:
        """The mapped 8-bit ``readback`` copied out (:func:`readback.copy_rows`); unmaps it."""
        try:
            mapped = np.frombuffer(readback.read_mapped(copy=False), dtype=np.uint8)
            return copy_rows(mapped[: 3 * w * h].reshape(h, w, 3), bands=bands)  # packed RGB rows (srgb8.wgsl)
        finally:
            readback.unmap()

    def _draw(self, plan: "_FramePlan", copy: bool = True) -> np.ndarray:
        """Encode the plan's draws, submit, and read the image back (one copy, or with
        ``copy`` False none: lent)."""
        self.stats["frames"] += 1
        if plan.tiles is None:
            return self._draw_pass(plan) if copy else self._lent_frame(plan, srgb8=False)
        return _read_only(self._draw_tiles(plan), copy)

    def _tiles_share_viewport(self, w: int, h: int) -> bool:
        """Whether tiles of a ``w`` × ``h`` image are drawn through the whole image's viewport,
        offset (the corners land where one pass puts them), not with a projection each."""
        return max(w, h) <= self.max_texture

    def _draw_tiles(self, plan: "_FramePlan") -> np.ndarray:
        """The plan's frame, tile by tile, into a new (H, W, 4) array."""
        w, h = plan.size
        image = np.empty((h, w, 4), np.float32)
        buffer, st, row, vp = plan.frame
        # Where the device takes a viewport the image's size, each tile is that viewport offset
        # by the tile's corner: the vertices land on the same window coordinates as in one pass,
        # so the tiles are bit-identical to it. Larger images get a projection per tile instead.
        offset = self._tiles_share_viewport(w, h)
        try:
            for x0, y0, tw, th in plan.tiles:
                if not offset:
                    tile_row = dict(row, view_proj=product4(tile_matrix(w, h, x0, y0, tw, th), vp).T)
                    self.device.queue.write_buffer(buffer, 0, st.pack([tile_row]).tobytes())
                for _, _, gb, planes, _ in plan.draws:
                    if planes is not None:  # the same set-up; its anchors in the tile's pixels (exact)
                        shifted = gb.planes_data.copy()
                        shifted[:, :2] -= np.float32((x0, y0))
                        self.device.queue.write_buffer(planes, 0, shifted)
                viewport = (-x0, -y0, w, h) if offset else (0, 0, tw, th)
                self._draw_pass(plan, viewport, (tw, th), image[y0:y0 + th, x0:x0 + tw])
        finally:  # what the buffers held before, for the next frame
            if not offset:
                self.device.queue.write_buffer(buffer, 0, st.pack([row]).tobytes())
            for _, _, gb, planes, _ in plan.draws:
                if planes is not None:
                    self.device.queue.write_buffer(planes, 0, gb.planes_data)
        return image

    def _draw_pass(self, plan: "_FramePlan", viewport: tuple | None = None, size: tuple | None = None,
                   out: np.ndarray | None = None) -> np.ndarray:
        """One render pass with ``viewport`` (x, y, width, height), read back from the target's
        corner of ``size`` (width, height) into ``out``; by default all of the target, into a
        new array."""
        target = plan.target
        w, h = size or (target.width, target.height)
        self._submit(plan, target.readback, viewport, (w, h))
        map_read(target.readback)
        return self._copy_out(target, target.readback, w, h, out)

    def _submit(self, plan: "_FramePlan", readback: wgpu.GPUBuffer, viewport: tuple | None = None,
                size: tuple | None = None, srgb8: bool = False) -> None:
        """Encode the plan's draws and the copy of the target's corner of ``size`` into
        ``readback`` (with ``srgb8``: the whole target encoded to 8-bit sRGB first), and
        submit them; the device works on them while the host goes on."""
        target = plan.target
        w, h = size or (target.width, target.height)
        encoder = self.device.create_command_encoder()
        bg = plan.background
        depth = {"view": target.depth_view, "depth_load_op": wgpu.LoadOp.clear,
                 "depth_store_op": wgpu.StoreOp.discard, "depth_clear_value": 1.0}
        self.stats["clears_left_out"] += not plan.clear
        self.stats["depth_tests_left_out"] += not plan.depth
        narrow = self._narrow_clear(plan) if plan.clear and viewport is None else None
        rp = encoder.begin_render_pass(  # lavapipe clears in a pass of its own: 1 ms of a 256² frame
            color_attachments=[{"view": target.colour_view,
                                "load_op": wgpu.LoadOp.clear if plan.clear and narrow is None else wgpu.LoadOp.load,
                                "store_op": wgpu.StoreOp.store, "clear_value": (bg[0], bg[1], bg[2], 0.0)}],
            depth_stencil_attachment=depth if plan.depth else None,
        )
        if narrow is not None:
            self.stats["clears_narrowed"] += 1
            x0, y0, x1, y1 = narrow
            if x1 > x0 and y1 > y0:
                pipeline, group = self._background(bg, plan.depth)
                rp.set_pipeline(pipeline)
                rp.set_bind_group(0, group)
                rp.set_scissor_rect(x0, y0, x1 - x0, y1 - y0)
                rp.draw(3)
                rp.set_scissor_rect(0, 0, target.width, target.height)
        # what the target holds after this pass, for the next one's clear
        target.written, target.cleared = (plan.screen_box, bg) if plan.clear and viewport is None else (None, None)
        if viewport is not None:
            rp.set_viewport(*viewport, 0.0, 1.0)
            rp.set_scissor_rect(0, 0, w, h)
        rp.set_bind_group(0, plan.frame_group)
        for pipeline, group, gb, planes, cull in plan.draws:
            self.stats["culled_draws"] += cull
            rp.set_pipeline(pipeline)
            rp.set_bind_group(1, group)
            rp.set_vertex_buffer(0, gb.vertices)
            if planes is not None:
                rp.set_vertex_buffer(1, planes)
            if gb.indices is not None:
                indices, count = gb.drawn or (gb.indices, gb.count)
                rp.set_index_buffer(indices, wgpu.IndexFormat.uint32)
                rp.draw_indexed(count)
            else:
                rp.draw(gb.count)
        rp.end()
        if srgb8:
            self._encode_pass(encoder, target, readback)
        else:
            encoder.copy_texture_to_buffer(
                {"texture": target.colour},
                {"buffer": readback, "offset": 0, "bytes_per_row": target.row_bytes, "rows_per_image": h},
                (w, h, 1))
        self.device.queue.submit([encoder.finish()])

    def _narrow_clear(self, plan: "_FramePlan") -> tuple | None:
        """The pixels to draw the background over instead of clearing the whole target: those
        the frames since its last clear may have written (:attr:`_Target.written`), where the
        background is the same and they are less than :data:`NARROW_CLEAR` of the target; None:
        clear it all. lavapipe's clear writes every pixel in a pass of its own (2.6 ms of a
        15 ms frame of the sphere at 1024²), and a lone object often covers a small part."""
        target = plan.target
        rect = target.written
        if rect is None or target.cleared != plan.background:
            return None
        x0, y0, x1, y1 = rect
        if max(x1 - x0, 0) * max(y1 - y0, 0) > NARROW_CLEAR * target.width * target.height:
            return None
        return rect

    def _background(self, bg: tuple, depth: bool) -> tuple:
        """The pipeline that draws the background (wgshade/gpu/background.wgsl), for a pass with
        or without a depth attachment, and the bind group of its colour, (bg, 0) as the clear
        would write it."""
        if self._background_pipelines is None:
            module = self.device.create_shader_module(code=BACKGROUND_WGSL)
            layout = self.device.create_bind_group_layout(entries=[
                {"binding": 0, "visibility": wgpu.ShaderStage.FRAGMENT, "buffer": {"type": wgpu.BufferBindingType.uniform}}])
            pipeline_layout = self.device.create_pipeline_layout(bind_group_layouts=[layout])
            self._background_pipelines = layout, {d: self.device.create_render_pipeline(
                layout=pipeline_layout, primitive={"topology": wgpu.PrimitiveTopology.triangle_list},
                vertex={"module": module, "entry_point": "vs_background", "buffers": []},
                depth_stencil={"format": DEPTH_FORMAT, "depth_write_enabled": False,
                               "depth_compare": wgpu.CompareFunction.always} if d else None,
                fragment={"module": module, "entry_point": "fs_background", "targets": [{"format": COLOUR_FORMAT}]})
                for d in (False, True)}
        layout, pipelines = self._background_pipelines
        buf = self._buffer(("background",), np.array([bg[0], bg[1], bg[2], 0.0], np.float32), wgpu.BufferUsage.UNIFORM)
        gkey = ("background", buf)
        if gkey not in self._groups:
            self._groups[gkey] = self.device.create_bind_group(layout=layout, entries=[
                {"binding": 0, "resource": {"buffer": buf}}])
        return pipelines[depth], self._groups[gkey]

    @staticmethod
    def _copy_out(target: _Target, readback: wgpu.GPUBuffer, w: int, h: int,
                  out: np.ndarray | None = None, *, bands: bool = True) -> np.ndarray:
        """The mapped ``readback`` into ``out`` (default: a new array) in one copy
        (:func:`readback.copy_rows`, in bands where the device is idle); unmaps it."""
        try:
            mapped = np.frombuffer(readback.read_mapped(copy=False), dtype=np.float32)
            rows = mapped[: h * target.row_bytes // 4].reshape(h, target.row_bytes // 4)[:, : 4 * w].reshape(h, w, 4)
            out = copy_rows(rows, out, bands=bands)
        finally:
            readback.unmap()
        return out

    def render_frames(self, scene: Scene, frames: int | None = None, *, srgb8: bool = False, copy: bool = True):
        """Render the frames of ``scene``'s ``[animation]``, one after another.

        All frames are made and validated first (a bad frame raises before any is
        rendered); after the first, a frame only rewrites uniforms and vertices.

        Parameters
        ----------
        frames : int, optional
            How many (default: the animation's own ``frames``).
        srgb8 : bool, optional
            Yield 8-bit sRGB frames, as :meth:`render` with ``srgb8``.
        copy : bool, optional
            False: yield read-only frames with no copy on the host, as :meth:`render` with
            ``copy``; each keeps its memory while it is alive.

        Yields
        ------
        image : (H, W, 4) float32, or (H, W, 3) uint8 with ``srgb8``
            As :meth:`render`, one per frame.
        """
        scenes = frame_scenes(scene, frames)  # validated there: not again here
        plan = self._new_plan(scenes[0])
        if plan.tiles is not None:  # tiles reuse one readback buffer: one frame at a time
            draw = self._draw8 if srgb8 else self._draw
            yield draw(plan, copy)
            for v in scenes[1:]:
                yield draw(self._new_plan(v, check_memory=False), copy)
            return
        yield from self._pipelined(plan, scenes[1:], srgb8, copy)

    def _pipelined(self, plan: "_FramePlan", rest: list[Scene], srgb8: bool = False, copy: bool = True):
        """Frames with two readback buffers in turn (or, not copied, one lent per frame):
        frame k+1 is set up on the host while the device draws frame k, and drawn while the
        host copies frame k out and the caller uses it. Queue order keeps it exact: frame
        k+1's uploads land after frame k's draws, and its draws after frame k's copy out of
        the shared target."""
        target = plan.target
        w, h = plan.size
        if not copy:
            pool = self._pool(target, srgb8)
            ring = [pool.acquire()]
        elif srgb8:
            ring = self._encoder(target)
        else:
            if target.spare is None:
                target.spare = self.device.create_buffer(size=target.readback.size,
                                                         usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)
            ring = (target.readback, target.spare)
        self.stats["frames"] += 1
        self._submit(plan, ring[0], size=(w, h), srgb8=srgb8)
        mapped, pending = None, ring[0]
        try:
            for k in range(len(rest) + 1):
                following = self._new_plan(rest[k], check_memory=False) if k < len(rest) else None  # while k draws
                current = pending
                map_read(current)  # before k + 1 is submitted: the wait is for k alone
                mapped, pending = current, None
                if following is not None:
                    pending = ring[(k + 1) % 2] if copy else pool.acquire()
                    self.stats["frames"] += 1
                    self._submit(following, pending, size=(w, h), srgb8=srgb8)
                mapped = None
                if not copy:
                    yield self._lend(target, current, w, h, srgb8)
                else:  # in bands only after the last frame: before, the device draws the next
                    bands = following is None
                    yield self._copy_out8(current, w, h, bands=bands) if srgb8 else \
                        self._copy_out(target, current, w, h, bands=bands)
        finally:
            if mapped is not None:  # the caller stopped early: leave the buffers unmapped
                mapped.unmap()
            if not copy and pending is not None:  # submitted, never lent
                pool.release(pending)
