"""Objects' triangles on the device: vertex records, index buffers and each camera's
interpolation planes, kept for reuse in one bounded cache.

An object's triangles depend on its shape, transform and shading, not on the camera, so an
object drawn again (the same scene re-rendered, or another frame where only the light moved)
uploads nothing. The planes depend on the camera and are set up again only when it moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import wgpu

from ..errors import SceneError
from ..geometry.objects import Mesh, back_faces_hidden, geometry_key, object_mesh
from ..limits import BoundedCache
from ..scene.model import Object
from ..shading.features import PipelineKey
from .records import flat_corners, record_planes, records
from .setup import TriangleLines

GEOMETRY_CACHE = 64  # objects' triangles kept for reuse: at most this many ...
GEOMETRY_CACHE_BYTES = 1 << 28  # ... and this much memory besides the newest (limits.BoundedCache)


@dataclass
class GeometryBuffers:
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
    kept_buffer: wgpu.GPUBuffer | None = None  # the indices of the triangles a set-up kept (GeometryStore._kept)
    drawn: tuple | None = None  # (index buffer, count) to draw after the last set-up; None: ``indices``
    lines: TriangleLines | None = None  # what of the set-up does not depend on the camera
    positions64: np.ndarray | None = None  # (3, N) float64 copy of the positions, for each camera's clip coordinates
    solid: bool = False  # the mesh encloses a solid (geometry.objects.encloses_solid)
    convex: bool = False  # and a convex one (geometry.objects.convex_solid)
    bounds: np.ndarray | None = None  # (2, 3) float64: the positions' smallest and largest corner, once needed
    cull_for: tuple = (b"", False)  # (view-projection bytes, back faces hidden) last decided
    clip_for: tuple = (b"", None)  # (view-projection bytes, (N, 4) float64 clip coordinates) last worked out
    drawn_in: int = 0  # the frame (GeometryStore.frame) that last drew it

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

    def box(self) -> np.ndarray:
        """(2, 3) float64: the smallest and largest corner of the positions."""
        if self.bounds is None:
            self.bounds = np.stack([self.positions64.min(axis=1), self.positions64.max(axis=1)])
        return self.bounds

    def release(self) -> None:
        """Free its device buffers now rather than when it is collected."""
        for b in (self.vertices, self.indices, self.planes, self.kept_buffer):
            if b is not None:
                b.destroy()


class GeometryStore:
    """The objects' triangles of one device, kept by shape, transform and shading.

    Parameters
    ----------
    device : wgpu.GPUDevice
    stats : dict
        Counts ``set_ups`` and ``triangles_left_out``.
    cache_bytes : int
        The memory the triangles not drawn in the frame in hand may hold.
    """

    def __init__(self, device: wgpu.GPUDevice, stats: dict, cache_bytes: int = GEOMETRY_CACHE_BYTES):
        self.device, self.stats = device, stats
        self.frame = 0  # the frame being planned: its triangles are never dropped
        self.cache = BoundedCache(GEOMETRY_CACHE, cache_bytes, GeometryBuffers.nbytes,
                                  keep=lambda gb: gb.drawn_in == self.frame)

    def buffers(self, obj: Object, pipeline: PipelineKey) -> GeometryBuffers:
        """The triangles of ``obj`` as ``pipeline`` draws them, made and uploaded if new."""
        # the planes buffer depends on the interpolation; flat shading has none
        constant_normals = pipeline.constant_normals
        key = (*geometry_key(obj), obj.shading, constant_normals, obj.interpolation if obj.shading != "flat" else None)
        gb = self.cache.get(key)
        if gb is None:
            gb = self._upload(object_mesh(obj), obj.shading, pipeline)
            # an object that moves every frame gets new triangles every frame: kept by count
            # alone, 64 of a large mesh's took tens of GB
            gb.drawn_in = self.frame
            self.cache.put(key, gb)
        gb.drawn_in = self.frame
        return gb

    def _upload(self, mesh: Mesh, shading: str, pipeline: PipelineKey) -> GeometryBuffers:
        usage = wgpu.BufferUsage.VERTEX
        if shading == "flat":
            corners = flat_corners(mesh, pipeline)
            gb = GeometryBuffers(self.device.create_buffer_with_data(data=corners, usage=usage), None,
                                 len(corners), mesh.positions, mesh.normals, mesh.faces, "flat", False)
        else:
            data, index = records(mesh, pipeline)
            gb = GeometryBuffers(self.device.create_buffer_with_data(data=data, usage=usage),
                                 self.device.create_buffer_with_data(data=index, usage=wgpu.BufferUsage.INDEX),
                                 index.size, mesh.positions, mesh.normals, mesh.faces, shading,
                                 pipeline.constant_normals, len(data), index_data=index)
        gb.solid, gb.convex = mesh.solid, mesh.convex
        return gb

    def object_buffers(self, s, keys: list[PipelineKey]) -> list[tuple[int, Object, PipelineKey, GeometryBuffers]]:
        """(index, object, key, triangles) of each object of ``s`` that has triangles, in a new
        frame: a fault in an object's shape names it."""
        self.frame += 1
        out = []
        for i, (obj, key) in enumerate(zip(s.objects, keys, strict=True)):
            try:
                gb = self.buffers(obj, key)
            except SceneError as e:
                raise e.within(f"object[{i}]", s.source) from None
            if gb.count:
                out.append((i, obj, key, gb))
        return out

    @staticmethod
    def culls(gb: GeometryBuffers, vp: np.ndarray) -> bool:
        """Whether the geometry's back faces can be left out for this camera (decided again only
        when it moved): :func:`wgshade.geometry.objects.back_faces_hidden`."""
        if gb.cull_for[0] != vp.tobytes():
            mesh = Mesh(gb.positions64.T, gb.normals, gb.faces, gb.solid)  # the same values, converted once
            gb.cull_for = (vp.tobytes(), back_faces_hidden(mesh, vp, clip=gb.clip(vp)))
        return gb.cull_for[1]

    def planes(self, gb: GeometryBuffers, pipeline: PipelineKey, vp: np.ndarray, w: int, h: int, *,
               linear: bool, culled: bool, leave_out: bool) -> wgpu.GPUBuffer:
        """The geometry's interpolation planes for this camera: set up again only when it moved.
        Triangles the GPU cannot draw get none (:func:`records.record_planes`, where
        ``leave_out``) and are not drawn either (:meth:`_kept`); ``culled``: the pipeline culls
        back faces."""
        key = (vp.tobytes(), w, h, linear, pipeline.affine, culled)
        if gb.planes_for != key:
            data, kept = record_planes(gb, pipeline, vp, w, h, linear=linear, culled=culled, leave_out=leave_out)
            if gb.planes is None or gb.planes.size != data.nbytes:
                gb.planes = self.device.create_buffer(size=max(data.nbytes, 16),
                                                      usage=wgpu.BufferUsage.VERTEX | wgpu.BufferUsage.COPY_DST)
            self.device.queue.write_buffer(gb.planes, 0, data)
            gb.drawn = self._kept(gb, kept)
            gb.planes_for, gb.planes_data = key, data
            self.stats["set_ups"] += 1
        return gb.planes

    def _kept(self, gb: GeometryBuffers, kept: np.ndarray | None) -> tuple | None:
        """An index buffer of only the triangles ``kept``, in their order, and its count (None:
        every triangle is kept). lavapipe then neither shades the vertices of the others nor
        bins them (0.95–1.00× the time of the sphere's frames: docs/performance-log.md), and the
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

    def clear(self) -> None:
        """Release every object's triangles (:meth:`wgshade.Renderer.close`)."""
        for gb in self.cache.values():
            gb.release()
        self.cache.clear()
