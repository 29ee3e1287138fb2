"""The frame target: the colour and depth textures a pass draws into, the buffers it is read
back through, and what the frames before left in it."""

from __future__ import annotations

from dataclasses import dataclass

import wgpu

from .pipelines import COLOUR_FORMAT, DEPTH_FORMAT
from .readback import ReadbackPool

NARROW_CLEAR = 0.5  # the background is drawn over the pixels last written where they are less of the image


@dataclass
class Target:
    """One size of frame, and its readback buffers."""

    width: int
    height: int
    colour: wgpu.GPUTexture
    colour_view: wgpu.GPUTextureView
    depth_view: wgpu.GPUTextureView
    readback: wgpu.GPUBuffer
    row_bytes: int
    packed: wgpu.GPUBuffer | None = None  # the 8-bit sRGB frame, written by the encoder (srgb8.py)
    encode_group: wgpu.GPUBindGroup | None = None
    readback8: tuple = ()  # two readback buffers for 8-bit frames
    lent: ReadbackPool | None = None  # readback buffers lent to float frames (``copy=False``)
    lent8: ReadbackPool | None = None  # and to 8-bit ones
    # (x0, y0, x1, y1): the pixels that may differ from ``cleared``, the background of the last
    # clear (every other pixel holds it); None: not known, the next frame clears all
    written: tuple | None = None
    cleared: tuple | None = None

    def pool(self, device: wgpu.GPUDevice, srgb8: bool) -> ReadbackPool:
        """The pool of readback buffers to lend frames in (made when first needed); for 8-bit
        frames the encoder's buffers must exist first."""
        if srgb8:
            if self.lent8 is None:
                self.lent8 = ReadbackPool(device, self.packed.size)
            return self.lent8
        if self.lent is None:
            self.lent = ReadbackPool(device, self.readback.size)
        return self.lent

    def narrowed(self, background: tuple) -> tuple | None:
        """The pixels to draw the background over instead of clearing the whole target: those
        the frames since its last clear may have written (:attr:`written`), where the
        background is the same and they are less than :data:`NARROW_CLEAR` of the target; None:
        clear it all. lavapipe's clear writes every pixel in a pass of its own (2.6 ms of a
        15 ms frame of the sphere at 1024²), and a lone object often covers a small part."""
        rect = self.written
        if rect is None or self.cleared != background:
            return None
        x0, y0, x1, y1 = rect
        if max(x1 - x0, 0) * max(y1 - y0, 0) > NARROW_CLEAR * self.width * self.height:
            return None
        return rect

    def release(self) -> None:
        """Free its textures and buffers now (:meth:`wgshade.Renderer.close`)."""
        self.colour.destroy()
        for b in (self.readback, self.packed, *self.readback8):
            if b is not None:
                b.destroy()


def make_target(device: wgpu.GPUDevice, width: int, height: int) -> Target:
    """A new target of ``width`` × ``height`` pixels."""
    colour = device.create_texture(size=(width, height, 1), format=COLOUR_FORMAT,
                                   usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC
                                   | wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.COPY_DST)
    depth = device.create_texture(size=(width, height, 1), format=DEPTH_FORMAT, usage=wgpu.TextureUsage.RENDER_ATTACHMENT)
    row_bytes = -(-16 * width // 256) * 256
    readback = device.create_buffer(size=row_bytes * height, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)
    return Target(width, height, colour, colour.create_view(), depth.create_view(), readback, row_bytes)
