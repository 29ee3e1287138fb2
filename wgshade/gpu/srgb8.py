"""The device's 8-bit sRGB encoder: a compute pass over the float32 frame (``srgb8.wgsl``)
that packs the bytes a PNG or GIF stores, so 3 bytes a pixel are read back instead of 16."""

from __future__ import annotations

import numpy as np
import wgpu

from ..output import srgb8_buckets, srgb8_edges
from .bindings import group_entries
from .buffers import BufferSlots
from .pipelines import SRGB8_SLOTS, PipelineCache
from .readback import copy_rows
from .target import Target


class Srgb8Encoder:
    """Encodes a target's float32 frame to packed 8-bit sRGB rows on the device.

    Parameters
    ----------
    device : wgpu.GPUDevice
    pipelines : PipelineCache
        Where its compute pipeline is made.
    slots : BufferSlots
        Where its tables live: the float32 edges between codes and the bucket counts
        (:func:`wgshade.output.srgb8_edges`, :func:`wgshade.output.srgb8_buckets`).
    """

    def __init__(self, device: wgpu.GPUDevice, pipelines: PipelineCache, slots: BufferSlots):
        self.device, self.pipelines, self.slots = device, pipelines, slots

    def _tables(self) -> tuple[wgpu.GPUBuffer, wgpu.GPUBuffer]:
        edges = np.append(srgb8_edges(), np.float32(np.inf))  # the last: no edge above
        counts = srgb8_buckets()
        words = np.zeros(-(-len(counts) // 4) * 4, np.uint8)
        words[: len(counts)] = counts
        return (self.slots.upload(("srgb8", "edges"), edges, wgpu.BufferUsage.STORAGE),
                self.slots.upload(("srgb8", "buckets"), words.view(np.uint32), wgpu.BufferUsage.STORAGE))

    def buffers(self, target: Target) -> tuple[wgpu.GPUBuffer, wgpu.GPUBuffer]:
        """The two 8-bit readback buffers of ``target``, with its packed frame and the
        encoder's bind group over it (made when first needed)."""
        if target.packed is None:
            _, layout = self.pipelines.srgb8()
            size = 12 * -(-target.width * target.height // 4)  # three words for each four pixels
            target.packed = self.device.create_buffer(size=size, usage=wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_SRC)
            resources = (target.colour_view, target.packed, *self._tables())
            target.encode_group = self.device.create_bind_group(layout=layout, entries=group_entries(SRGB8_SLOTS, resources))
            target.readback8 = tuple(self.device.create_buffer(
                size=size, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ) for _ in range(2))
        return target.readback8

    def encode(self, encoder: wgpu.GPUCommandEncoder, target: Target, readback: wgpu.GPUBuffer) -> None:
        """Encode the pass over ``target``'s frame and the copy of its bytes into ``readback``."""
        self.buffers(target)
        pipeline, _ = self.pipelines.srgb8()
        cp = encoder.begin_compute_pass()
        cp.set_pipeline(pipeline)
        cp.set_bind_group(0, target.encode_group)
        groups = -(-target.width * target.height // 256)  # 64 invocations of four pixels each
        across = min(groups, 65535)  # the least maxComputeWorkgroupsPerDimension
        cp.dispatch_workgroups(across, -(-groups // across))
        cp.end()
        encoder.copy_buffer_to_buffer(target.packed, 0, readback, 0, target.packed.size)


def copy_out8(readback: wgpu.GPUBuffer, w: int, h: int, *, bands: bool = True) -> np.ndarray:
    """(h, w, 3) uint8: the mapped 8-bit ``readback`` copied out (:func:`readback.copy_rows`);
    unmaps it."""
    try:
        mapped = np.frombuffer(readback.read_mapped(copy=False), dtype=np.uint8)
        return copy_rows(mapped[: 3 * w * h].reshape(h, w, 3), bands=bands)  # packed RGB rows (srgb8.wgsl)
    finally:
        readback.unmap()

