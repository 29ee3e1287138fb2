"""Drawing a frame plan: the render pass, tiles, readback (copied or lent), 8-bit frames and
pipelined sequences."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
import wgpu

from ..errors import UsageError
from ..geometry.camera import product4
from ..output import srgb_encode
from ..scene.model import Scene
from .buffers import BufferSlots
from .pipelines import BACKGROUND_SLOTS, PipelineCache
from .plan import FramePlan
from .readback import copy_out, map_read
from .srgb8 import Srgb8Encoder, copy_out8
from .target import Target, make_target
from .tiles import tile_matrix


def _read_only(image: np.ndarray, copy: bool) -> np.ndarray:
    """A frame made on the host, read-only where ``copy`` is False, as lent frames are."""
    if not copy:
        image.flags.writeable = False
    return image


class FrameDrawer:
    """Draws plans into the one frame target of the current size and reads them back.

    Parameters
    ----------
    device : wgpu.GPUDevice
    pipelines : PipelineCache
    slots : BufferSlots
    stats : dict
        Counts ``frames``, ``clears_left_out``, ``clears_narrowed``, ``depth_tests_left_out``
        and ``culled_draws``.
    max_texture : int
        The device's largest texture side.
    """

    def __init__(self, device: wgpu.GPUDevice, pipelines: PipelineCache, slots: BufferSlots, stats: dict,
                 max_texture: int):
        self.device, self.pipelines, self.slots, self.stats = device, pipelines, slots, stats
        self.max_texture = max_texture
        self.srgb8 = Srgb8Encoder(device, pipelines, slots)
        self.target: Target | None = None

    def target_for(self, width: int, height: int) -> Target:
        """The target of that size: the current one, or a new one in its place."""
        if self.target is None or (self.target.width, self.target.height) != (width, height):
            # the old one is not destroyed: a kept plan may still draw into it
            self.target = make_target(self.device, width, height)
        return self.target

    def shares_viewport(self, w: int, h: int) -> bool:
        """Whether tiles of a ``w`` × ``h`` image are drawn through the whole image's viewport,
        offset (the corners land where one pass puts them), not with a projection each."""
        return max(w, h) <= self.max_texture

    # --- one frame ------------------------------------------------------------------------

    def draw(self, plan: FramePlan, copy: bool = True) -> np.ndarray:
        """The plan's (H, W, 4) float32 frame: one copy, or with ``copy`` False none (lent)."""
        self.stats["frames"] += 1
        if plan.tiles is None:
            return self._draw_pass(plan) if copy else self._lent_frame(plan, srgb8=False)
        return _read_only(self._draw_tiles(plan), copy)

    def draw8(self, plan: FramePlan, copy: bool = True) -> np.ndarray:
        """The frame as 8-bit sRGB (H, W, 3): encoded on the device, or for tiled frames on
        the host from the float frame (the same bytes either way)."""
        if plan.tiles is not None:
            return _read_only(srgb_encode(self.draw(plan)[..., :3]), copy)
        self.stats["frames"] += 1
        if not copy:
            return self._lent_frame(plan, srgb8=True)
        w, h = plan.size
        readback = self.srgb8.buffers(plan.target)[0]
        self.submit(plan, readback, srgb8=True)
        map_read(readback)
        return copy_out8(readback, w, h)

    def _draw_tiles(self, plan: FramePlan) -> np.ndarray:
        """The plan's frame, tile by tile, into a new (H, W, 4) array."""
        w, h = plan.size
        image = np.empty((h, w, 4), np.float32)
        frame = plan.frame
        # Where the device takes a viewport the image's size, each tile is that viewport offset
        # by the tile's corner: the vertices land on the same window coordinates as in one pass,
        # so the tiles are bit-identical to it. Larger images get a projection per tile instead.
        offset = self.shares_viewport(w, h)
        try:
            for x0, y0, tw, th in plan.tiles:
                if not offset:
                    tile_row = dict(frame.row, view_proj=product4(tile_matrix(w, h, x0, y0, tw, th), frame.view_proj).T)
                    self.device.queue.write_buffer(frame.buffer, 0, frame.struct.pack([tile_row]).tobytes())
                for d in plan.draws:
                    if d.planes is not None:  # the same set-up; its anchors in the tile's pixels (exact)
                        shifted = d.geometry.planes_data.copy()
                        shifted[:, :2] -= np.float32((x0, y0))
                        self.device.queue.write_buffer(d.planes, 0, shifted)
                viewport = (-x0, -y0, w, h) if offset else (0, 0, tw, th)
                self._draw_pass(plan, viewport, (tw, th), image[y0:y0 + th, x0:x0 + tw])
        finally:  # what the buffers held before, for the next frame
            if not offset:
                self.device.queue.write_buffer(frame.buffer, 0, frame.struct.pack([frame.row]).tobytes())
            for d in plan.draws:
                if d.planes is not None:
                    self.device.queue.write_buffer(d.planes, 0, d.geometry.planes_data)
        return image

    def _draw_pass(self, plan: FramePlan, viewport: tuple | None = None, size: tuple | None = None,
                   out: np.ndarray | None = None) -> np.ndarray:
        """One render pass with ``viewport`` (x, y, width, height), read back from the target's
        corner of ``size`` (width, height) into ``out``; by default all of the target, into a
        new array."""
        target = plan.target
        w, h = size or (target.width, target.height)
        self.submit(plan, target.readback, viewport, (w, h))
        map_read(target.readback)
        return copy_out(target.readback, target.row_bytes, w, h, out)

    def submit(self, plan: FramePlan, readback: wgpu.GPUBuffer, viewport: tuple | None = None,
               size: tuple | None = None, srgb8: bool = False) -> None:
        """Encode the plan's draws and the copy of the target's corner of ``size`` into
        ``readback`` (with ``srgb8``: the whole target encoded to 8-bit sRGB first), and
        submit them; the device works on them while the host goes on."""
        target = plan.target
        w, h = size or (target.width, target.height)
        if readback.map_state != "unmapped":  # wgpu-native would panic in the submit, and abort Python
            raise UsageError("a readback buffer is still mapped; a frame read back before was not released")
        encoder = self.device.create_command_encoder()
        bg = plan.background
        depth = {"view": target.depth_view, "depth_load_op": wgpu.LoadOp.clear,
                 "depth_store_op": wgpu.StoreOp.discard, "depth_clear_value": 1.0}
        self.stats["clears_left_out"] += not plan.clear
        self.stats["depth_tests_left_out"] += not plan.depth
        narrow = target.narrowed(bg) if plan.clear and viewport is None else None
        rp = encoder.begin_render_pass(  # lavapipe clears in a pass of its own: 1 ms of a 256² frame
            color_attachments=[{"view": target.colour_view,
                                "load_op": wgpu.LoadOp.clear if plan.clear and narrow is None else wgpu.LoadOp.load,
                                "store_op": wgpu.StoreOp.store, "clear_value": (bg[0], bg[1], bg[2], 0.0)}],
            depth_stencil_attachment=depth if plan.depth else None,
        )
        if narrow is not None:
            self.stats["clears_narrowed"] += 1
            self._draw_background(rp, target, narrow, bg, plan.depth)
        # what the target holds after this pass, for the next one's clear
        target.written, target.cleared = (plan.screen_box, bg) if plan.clear and viewport is None else (None, None)
        if viewport is not None:
            rp.set_viewport(*viewport, 0.0, 1.0)
            rp.set_scissor_rect(0, 0, w, h)
        rp.set_bind_group(0, plan.frame_group)
        for d in plan.draws:
            self.stats["culled_draws"] += d.culls
            d.encode(rp)
        rp.end()
        if srgb8:
            self.srgb8.encode(encoder, target, readback)
        else:
            encoder.copy_texture_to_buffer(
                {"texture": target.colour},
                {"buffer": readback, "offset": 0, "bytes_per_row": target.row_bytes, "rows_per_image": h},
                (w, h, 1))
        self.device.queue.submit([encoder.finish()])

    def _draw_background(self, rp, target: Target, box: tuple, bg: tuple, depth: bool) -> None:
        """Draw the background, (bg, 0) as the clear would write it, over ``box`` alone."""
        x0, y0, x1, y1 = box
        if x1 <= x0 or y1 <= y0:
            return
        pipeline, layout = self.pipelines.background(depth)
        colour = self.slots.upload(("background",), np.array([bg[0], bg[1], bg[2], 0.0], np.float32),
                                   wgpu.BufferUsage.UNIFORM)
        rp.set_pipeline(pipeline)
        rp.set_bind_group(0, self.slots.group("background", layout, BACKGROUND_SLOTS, (colour,)))
        rp.set_scissor_rect(x0, y0, x1 - x0, y1 - y0)
        rp.draw(3)
        rp.set_scissor_rect(0, 0, target.width, target.height)

    # --- frames lent without a copy -----------------------------------------------------------

    def _pool(self, target: Target, srgb8: bool):
        if srgb8:
            self.srgb8.buffers(target)
        return target.pool(self.device, srgb8)

    def _lend(self, target: Target, buffer: wgpu.GPUBuffer, w: int, h: int, srgb8: bool) -> np.ndarray:
        """The mapped ``buffer`` as a read-only frame, lent from the target's pool."""
        if srgb8:
            return self._pool(target, True).lend(buffer, (h, w, 3), (3 * w, 3, 1), np.uint8)
        return self._pool(target, False).lend(buffer, (h, w, 4), (target.row_bytes, 16, 4), np.float32)

    def _lent_frame(self, plan: FramePlan, *, srgb8: bool) -> np.ndarray:
        """Draw the plan into a buffer of the pool and lend it, with no copy on the host."""
        pool = self._pool(plan.target, srgb8)
        buffer = pool.acquire()
        try:
            self.submit(plan, buffer, srgb8=srgb8)
            map_read(buffer)
        except BaseException:
            if buffer.map_state == "unmapped":
                pool.release(buffer)
            raise
        return self._lend(plan.target, buffer, *plan.size, srgb8)

    # --- sequences --------------------------------------------------------------------------

    def sequence(self, plan: FramePlan, rest: list[Scene], next_plan: Callable[[Scene], FramePlan],
                 srgb8: bool = False, copy: bool = True) -> Iterator[np.ndarray]:
        """The frames of ``plan`` and of the scenes ``rest`` (planned by ``next_plan``), with two
        readback buffers in turn (or, not copied, one lent per frame): frame k+1 is set up on
        the host while the device draws frame k, and drawn while the host copies frame k out
        and the caller uses it. Queue order keeps it exact: frame k+1's uploads land after
        frame k's draws, and its draws after frame k's copy out of the shared target. The
        buffers are the sequence's own, from the target's pool, so a render between two of its
        frames (another thread's) reads back through others."""
        target = plan.target
        w, h = plan.size
        pool = self._pool(target, srgb8)
        ring = [pool.acquire()] if not copy else [pool.acquire(), pool.acquire()]
        owned = list(ring)  # given back at the end, unless lent
        self.stats["frames"] += 1
        self.submit(plan, ring[0], size=(w, h), srgb8=srgb8)
        mapped, pending = None, ring[0]
        try:
            for k in range(len(rest) + 1):
                following = next_plan(rest[k]) if k < len(rest) else None  # while k draws
                current = pending
                map_read(current)  # before k + 1 is submitted: the wait is for k alone
                mapped, pending = current, None
                if following is not None:
                    if copy:
                        pending = ring[(k + 1) % 2]
                    else:
                        pending = pool.acquire()
                        owned.append(pending)
                    self.stats["frames"] += 1
                    self.submit(following, pending, size=(w, h), srgb8=srgb8)
                mapped = None
                if not copy:
                    owned.remove(current)
                    yield self._lend(target, current, w, h, srgb8)
                else:  # in bands only after the last frame: before, the device draws the next
                    bands = following is None
                    yield copy_out8(current, w, h, bands=bands) if srgb8 else \
                        copy_out(current, target.row_bytes, w, h, bands=bands)
        finally:
            if mapped is not None:  # the caller stopped early: leave the buffers unmapped
                mapped.unmap()
            for buffer in owned:  # submitted, never lent, or the copies' ring
                if buffer.map_state == "mapped":
                    buffer.unmap()
                pool.release(buffer)

    def encode_srgb8(self, image: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8: any (H, W, 4) float32 linear image through the device's encoder."""
        h, w = image.shape[:2]
        target = self.target_for(w, h)
        target.written = None  # the image replaces what the frames left: the next frame clears all
        self.device.queue.write_texture({"texture": target.colour}, np.ascontiguousarray(image, np.float32),
                                        {"bytes_per_row": 16 * w, "rows_per_image": h}, (w, h, 1))
        readback = self.srgb8.buffers(target)[0]
        encoder = self.device.create_command_encoder()
        self.srgb8.encode(encoder, target, readback)
        self.device.queue.submit([encoder.finish()])
        map_read(readback)
        return copy_out8(readback, w, h)

    def clear(self) -> None:
        """Release the target (:meth:`wgshade.Renderer.close`)."""
        if self.target is not None:
            self.target.release()
            self.target = None
