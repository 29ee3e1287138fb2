"""What to draw: a frame plan made from a validated scene.

A plan lists the draws (pipeline, bind group, triangles and planes of each object), the
frame's bind group and whether the pass clears or tests depth. It is kept, so that
rendering an equal scene again skips validation, packing and uploads, each of which costs
host time on every frame.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import wgpu

from ..geometry.camera import render_space, view_projection
from ..geometry.objects import covers_image
from ..geometry.shapes import plane_corners
from ..scene.model import Object, Scene, fingerprint
from ..shading.features import (
    KINDS,
    Features,
    PipelineKey,
    colours_binding,
    every_feature,
    frame_bindings,
    frame_struct,
    light_bindings,
    material_bindings,
    material_struct,
    pipeline_keys,
    scene_features,
)
from .bindings import slots
from .buffers import BufferSlots
from .geometry import GeometryBuffers, GeometryStore
from .pipelines import PipelineCache
from .records import colour_row, light_row
from .tiles import check_image_memory, tile_grid

BOX_MARGIN = 2.0  # px: the GPU's float32 transform and snapping move a corner far less
REMEMBERED = 4  # scenes as given that a plan knows again by their pickle


@dataclass
class ObjectDraw:
    """One object with triangles, as the plan first lists it: before its pipeline is chosen."""

    index: int  # in the scene's objects
    obj: Object
    key: PipelineKey
    geometry: GeometryBuffers
    culls: bool  # its back faces are left out


@dataclass
class Draw:
    """One object's draw call, ready to encode into a render pass."""

    pipeline: wgpu.GPURenderPipeline
    group: wgpu.GPUBindGroup  # group 1: the material
    geometry: GeometryBuffers
    planes: wgpu.GPUBuffer | None  # the camera's interpolation planes (not for flat shading)
    culls: bool
    planes_for: tuple | None = None  # the set-up those planes hold (GeometryBuffers.planes_for)

    def encode(self, rp: wgpu.GPURenderPassEncoder) -> None:
        """Set its pipeline, group and buffers and draw (group 0, the frame's, is already set)."""
        gb = self.geometry
        rp.set_pipeline(self.pipeline)
        rp.set_bind_group(1, self.group)
        rp.set_vertex_buffer(0, gb.vertices)
        if self.planes is not None:
            rp.set_vertex_buffer(1, self.planes)
        if gb.indices is not None:
            indices, count = gb.drawn or (gb.indices, gb.count)
            rp.set_index_buffer(indices, wgpu.IndexFormat.uint32)
            rp.draw_indexed(count)
        else:
            rp.draw(gb.count)


@dataclass
class FrameUniform:
    """The frame's uniform buffer and what it holds, rewritten per tile under a projection each."""

    buffer: wgpu.GPUBuffer
    struct: object  # wgshade.shading.layout.Struct
    row: dict
    view_proj: np.ndarray  # (4, 4) float64


@dataclass
class FramePlan:
    """What drawing one validated scene needs."""

    scene: Scene  # validated
    mtimes: tuple
    target: object  # wgshade.gpu.target.Target
    depth: bool
    frame_group: wgpu.GPUBindGroup
    draws: list[Draw]
    background: tuple
    size: tuple = (0, 0)  # the image's (width, height)
    tiles: list | None = None  # (x0, y0, width, height) of each tile, or None for one pass
    frame: FrameUniform | None = None
    clear: bool = True  # False: the draws cover every pixel (a lone plane over the view)
    screen_box: tuple | None = None  # (x0, y0, x1, y1) holding every pixel drawn (screen_box); None: not known
    fingerprints: tuple | None = None  # the pickles it was made for (:meth:`remember`)
    uploads: list = dataclasses.field(default_factory=list)  # (slot, bytes, usage, buffer) it wrote

    def rebind(self, slots: BufferSlots) -> bool:
        """Write this plan's uniforms and storage into their slots again, after other plans
        wrote theirs (a cached plan taken up again): True where every slot is still the buffer
        its groups bind and every draw's planes are still its camera's; else the plan is stale."""
        for name, content, usage, buffer in self.uploads:
            if slots.upload(name, content, usage) is not buffer:
                return False
        try:
            if mesh_mtimes(self.scene) != self.mtimes:
                return False
        except OSError:
            return False
        return all(d.planes is None or (d.geometry.planes is d.planes and d.geometry.planes_for == d.planes_for)
                   for d in self.draws)

    def nbytes(self) -> int:
        """The memory it keeps alive: its objects' triangles."""
        return sum(gb.nbytes() for gb in {id(d.geometry): d.geometry for d in self.draws}.values())

    def remember(self, asked) -> None:
        """Take note of a scene this plan was asked for, as given, besides the validated one
        (the first fingerprint; the last few as given after it): the same scene asked for again
        finds the plan at the cost of a pickle. A Python-built scene's relative mesh paths
        start from the working directory, so that is noted too."""
        if self.fingerprints is None:
            self.fingerprints = tuple(p for p in (pickled(self.scene),) if p is not None)
        given = pickled(asked) if asked is not None else None
        if given is not None and self.fingerprints:
            self.fingerprints = (self.fingerprints[0], given + _here(), *self.fingerprints[1:REMEMBERED])

    def still_valid(self, scene: Scene) -> bool:
        """Whether ``scene`` would make this plan again: its pickle is one this plan was made
        for, or its values equal the validated scene's (:func:`same_values`), and no mesh file
        changed."""
        if self.fingerprints is None:
            self.remember(None)
        if self.fingerprints:  # the validated scene pickles: so must this one, to the same bytes
            given = pickled(scene)
            if given is None or (given not in self.fingerprints and given + _here() not in self.fingerprints):
                return False
        elif not same_values(scene, self.scene):
            return False
        try:
            return mesh_mtimes(self.scene) == self.mtimes
        except OSError:  # a mesh file went away: the full path reports it
            return False


def _here() -> bytes:
    return b"\0" + os.fsencode(os.getcwd())


def same_values(a, b) -> bool:
    """Equal values of equal types, all the way down (so True is not 1 and [1] is not (1,)):
    a scene that is the same as a validated one in this sense would validate to it."""
    if type(a) is not type(b) and not (isinstance(a, Scene) and isinstance(b, Scene)):
        return False
    if dataclasses.is_dataclass(a):
        return all(same_values(getattr(a, name), getattr(b, name)) for name in _field_names(type(b)))
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(same_values(x, y) for x, y in zip(a, b, strict=False))
    return a == b  # NaN is never equal: such a scene goes through validation, which rejects it


@lru_cache(maxsize=None)
def _field_names(cls) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


def pickled(scene) -> bytes | None:
    """``scene`` as bytes (:func:`wgshade.scene.model.fingerprint`), or None if it does not
    pickle. Equal bytes mean equal values of equal types all the way down, floats bit for bit
    (stricter than :func:`same_values` only for −0.0 against 0.0, which then validates again),
    at a fifth of its cost or less (36 against 120 µs for a plane and a light, 61 against
    690 µs with 16 lights)."""
    return fingerprint(scene)


def mesh_mtimes(scene: Scene) -> tuple:
    """(path, mtime) of every mesh file: an edited file is new geometry even in an equal scene."""
    return tuple((o.path, os.stat(o.path).st_mtime_ns) for o in scene.objects if o.path)


def near_first(objects: list[ObjectDraw], camera) -> list[ObjectDraw]:
    """The draws nearest first, by the depth along the view of each one's nearest bounding-box
    corner; ties keep the scene's order. With the depth test, a nearer object drawn first
    hides the fragments behind it before they are shaded. The image is the same wherever the
    reference cares: only surfaces of two objects at equal depths could come out the other
    way, and the reference does not care there."""
    eye = np.asarray(camera.eye, dtype=np.float64)
    forward = np.asarray(camera.target, dtype=np.float64) - eye
    forward /= np.linalg.norm(forward)

    def depth(d: ObjectDraw) -> float:
        corners = np.stack(np.meshgrid(*d.geometry.box().T, indexing="ij"), axis=-1).reshape(-1, 3)
        return float(((corners - eye) * forward).sum(axis=1).min())  # no BLAS: see setup._times

    return sorted(objects, key=depth)


def covers(objects: list[ObjectDraw], vp: np.ndarray, w: int, h: int) -> bool:
    """Whether the draws cover every pixel: one plane whose square covers the image
    (:func:`wgshade.geometry.objects.covers_image`)."""
    if len(objects) != 1 or objects[0].obj.shape != "plane":
        return False
    d = objects[0]
    return covers_image(d.geometry.positions[plane_corners(d.obj.segments)], vp, w, h)


def screen_box(objects: list[ObjectDraw], vp: np.ndarray, w: int, h: int) -> tuple | None:
    """(x0, y0, x1, y1), the pixels that hold every pixel centre the draws may cover: the box
    of their projected vertices, :data:`BOX_MARGIN` wider, in the image; None where a vertex
    is at or behind the eye (its triangles are clipped into new corners)."""
    x0 = y0 = np.inf
    x1 = y1 = -np.inf
    for d in objects:
        clip = d.geometry.clip(vp)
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


class Planner:
    """Makes frame plans from validated scenes, with the renderer's caches.

    Parameters
    ----------
    pipelines, slots, geometry
        The renderer's :class:`PipelineCache`, :class:`BufferSlots` and :class:`GeometryStore`.
    target_for : callable
        ``(width, height) -> Target``, the frame target of that size.
    specialize, cull : bool
        As :class:`wgshade.Renderer` takes them.
    tile : int
        The largest pass; images past it are drawn in tiles.
    shares_viewport : callable
        ``(width, height) -> bool``: whether tiles of such an image are drawn through its
        whole viewport, offset (and so may leave out the triangles beyond it).
    """

    def __init__(self, pipelines: PipelineCache, slots_: BufferSlots, geometry: GeometryStore, target_for, *,
                 specialize: bool, cull: bool, tile: int, shares_viewport):
        self.pipelines, self.slots, self.geometry, self.target_for = pipelines, slots_, geometry, target_for
        self.specialize, self.cull, self.tile, self.shares_viewport = specialize, cull, tile, shares_viewport

    def features(self, s: Scene) -> tuple[Scene, Features]:
        """The scene as drawn and its features: specialized, or every feature (debug)."""
        if self.specialize:
            return s, scene_features(s)
        return every_feature(s)

    def object_draws(self, s: Scene, keys: list[PipelineKey], vp: np.ndarray) -> list[tuple[ObjectDraw, object]]:
        """Each object with triangles and its pipeline, compiling what is missing: every shader
        module first, so that a shader's fault is reported before any object's."""
        for key in keys:
            self.pipelines.module(key)
        out = [ObjectDraw(i, obj, key, gb, self.cull and obj.cull and self.geometry.culls(gb, vp))
               for i, obj, key, gb in self.geometry.object_buffers(s, keys)]
        if len(out) == 1 and out[0].culls and out[0].geometry.convex:
            # one convex solid drawn alone, its back faces culled: no triangle can hide another
            out[0].key = dataclasses.replace(out[0].key, depth=False)
        return [(d, self.pipelines.pipeline(d.key, cull=d.culls)) for d in out]

    def prepare(self, v: Scene) -> None:
        """Compile the pipelines and upload the triangles of a validated scene."""
        s, f = self.features(render_space(v))
        self.object_draws(s, pipeline_keys(s, f), view_projection(s.camera, s.render.width, s.render.height))

    def frame_group(self, s: Scene, f: Features, vp: np.ndarray) -> tuple[wgpu.GPUBindGroup, FrameUniform]:
        st = frame_struct(f)
        row = {"view_proj": vp.T}
        if f.specular:
            eye, target = np.array(s.camera.eye), np.array(s.camera.target)
            if f.viewer == "local":
                row["eye"] = eye
            else:
                row["view_dir"] = (eye - target) / np.linalg.norm(eye - target)
        frame = self.slots.upload(("frame", f), st.pack([row]), wgpu.BufferUsage.UNIFORM)
        buffers = [frame]
        for kind, b in light_bindings(f).items():
            buffers.append(self.slots.structs(("lights", kind, f), b, [light_row(l, f) for l in s.lights if l.type == kind]))
        group = self.slots.group(("frame", f), self.pipelines.layouts(f)[0], slots(frame_bindings(f)), tuple(buffers))
        return group, FrameUniform(frame, st, row, vp)

    def material_group(self, index: int, obj: Object, s: Scene, f: Features) -> wgpu.GPUBindGroup:
        m = obj.material
        row = {"base": np.add(m.emission, np.multiply(m.ambient, s.lighting.global_ambient))}
        buffers = [self.slots.upload(("material", index, f), material_struct(f).pack([row]), wgpu.BufferUsage.UNIFORM)]
        colours = colours_binding(f)
        if colours is not None:
            ordered = [l for kind in KINDS for l in s.lights if l.type == kind]
            buffers.append(self.slots.structs(("colours", index, f), colours, [colour_row(m, l, f) for l in ordered]))
        return self.slots.group(("material", f), self.pipelines.layouts(f)[1], slots(material_bindings(f)),
                                tuple(buffers))

    def plan(self, v: Scene, *, check_memory: bool = True) -> FramePlan:
        """For a validated scene: compile what is missing, upload what changed, list the
        draws (and what was uploaded, to write again: :meth:`FramePlan.rebind`). A sequence's
        later frames, of the first one's size, skip the memory check."""
        self.slots.recording = []
        try:
            plan = self._plan(v, check_memory)
            plan.uploads = self.slots.recording
        finally:
            self.slots.recording = None
        return plan

    def _plan(self, v: Scene, check_memory: bool) -> FramePlan:
        s = render_space(v)
        w, h = s.render.width, s.render.height
        if check_memory:
            check_image_memory(w, h, s.source)
        tiles = tile_grid(w, h, self.tile)
        s, f = self.features(s)
        vp = view_projection(s.camera, w, h)
        objects = self.object_draws(s, pipeline_keys(s, f), vp)
        frame_group, frame = self.frame_group(s, f, vp)
        depth = any(d.key.depth for d, _ in objects)
        if depth and len(objects) > 1:
            order = near_first([d for d, _ in objects], s.camera)
            pipeline_of = {id(d): p for d, p in objects}
            objects = [(d, pipeline_of[id(d)]) for d in order]
        culled = {}  # objects of the same triangles share their set-up: back faces left out only if all cull them
        for d, _ in objects:
            culled[id(d.geometry)] = culled.get(id(d.geometry), True) and d.culls
        draws = []
        for d, pipeline in objects:
            planes = None
            if d.obj.shading != "flat":
                planes = self.geometry.planes(d.geometry, d.key, vp, w, h, linear=d.obj.interpolation == "screen",
                                              culled=culled[id(d.geometry)], leave_out=self.shares_viewport(w, h))
            draws.append(Draw(pipeline, self.material_group(d.index, d.obj, s, f), d.geometry, planes, d.culls,
                              d.geometry.planes_for if planes is not None else None))
        tw, th = (w, h) if tiles is None else (max(t[2] for t in tiles), max(t[3] for t in tiles))
        listed = [d for d, _ in objects]
        clear = depth or not covers(listed, vp, w, h)
        box = screen_box(listed, vp, w, h) if clear and tiles is None else None  # only a cleared pass keeps one
        return FramePlan(v, mesh_mtimes(v), self.target_for(tw, th), depth, frame_group, draws,
                         tuple(s.render.background), (w, h), tiles, frame, clear=clear, screen_box=box)
