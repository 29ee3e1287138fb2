"""Uniform and storage buffers reused from frame to frame, and the bind groups over them.

Each buffer is a named slot ("the frame's uniform of these features", "object 3's
material"...), grown to a power of two only when its data does not fit, and written only
when its bytes changed: every wgpu call costs about 10 µs on lavapipe. A bind group is kept
by the buffers it binds, so a slot that grows makes the groups over its old buffer unused.
"""

from __future__ import annotations

from collections.abc import Hashable

import numpy as np
import wgpu

from ..limits import BoundedCache
from ..shading.features import Binding
from .bindings import Slot, group_entries

SLOTS = 1 << 16  # buffers kept: two an object, and a few a frame
GROUPS = 1 << 16


class BufferSlots:
    """The named buffers and bind groups of one device.

    Parameters
    ----------
    device : wgpu.GPUDevice
    """

    def __init__(self, device: wgpu.GPUDevice):
        self.device = device
        self._buffers = BoundedCache(SLOTS)  # name -> (buffer, bytes it holds)
        self._groups = BoundedCache(GROUPS)  # (key, *buffers) -> bind group
        self.recording: list | None = None  # (name, bytes, usage, buffer) of each upload, while a plan is made

    def upload(self, name: Hashable, data: np.ndarray | bytes, usage) -> wgpu.GPUBuffer:
        """The slot ``name`` holding ``data``: made, or grown, where it does not fit."""
        content = data if isinstance(data, bytes) else data.tobytes()
        nbytes = max(len(content), 16)
        held = self._buffers.get(name)
        if held is None or held[0].size < nbytes:
            if held is not None:  # the groups over the buffer it replaces are stale
                self._groups.discard(lambda key, _g, old=held[0]: old in key)
            buf = self.device.create_buffer(size=1 << (nbytes - 1).bit_length(), usage=usage | wgpu.BufferUsage.COPY_DST)
            held = [buf, None]
            self._buffers.put(name, held)
        if held[1] != content:
            self.device.queue.write_buffer(held[0], 0, content)
            held[1] = content
        if self.recording is not None:
            self.recording.append((name, content, usage, held[0]))
        return held[0]

    def structs(self, name: Hashable, binding: Binding, rows: list[dict]) -> wgpu.GPUBuffer:
        """The slot ``name`` holding ``rows`` packed as ``binding`` declares them."""
        usage = wgpu.BufferUsage.UNIFORM if binding.space == "uniform" else wgpu.BufferUsage.STORAGE
        return self.upload(name, binding.struct.pack(rows), usage)

    def group(self, key: Hashable, layout: wgpu.GPUBindGroupLayout, group: tuple[Slot, ...],
              resources: tuple) -> wgpu.GPUBindGroup:
        """The bind group of ``resources`` in ``group``'s slots, made once per set of buffers."""
        gkey = (key, *resources)
        hit = self._groups.get(gkey)
        if hit is None:
            hit = self.device.create_bind_group(layout=layout, entries=group_entries(group, resources))
            self._groups.put(gkey, hit)
        return hit

    def clear(self) -> None:
        """Drop every buffer and group (:meth:`wgshade.Renderer.close`)."""
        for held in self._buffers.values():
            held[0].destroy()
        self._buffers.clear()
        self._groups.clear()

