"""Frames handed out without a host copy: read-only arrays over mapped readback buffers.

A frame read back into a mapped buffer is normally copied into a NumPy array and the buffer
unmapped for the next frame (lavapipe: about 2.7 ms for 16 MB at 1024², on top of the
device's own copy out of the texture). Instead, a :class:`ReadbackPool` lends a buffer per
frame and wraps its mapped memory in an array whose base is a :class:`_Lease`. The buffer
stays mapped while the array, or any view of it, is alive: only when the lease is
collected does the buffer go back, and the renderer unmaps it before reusing it, in its own
thread. So the memory an array refers to is never unmapped under it.
"""

from __future__ import annotations

import collections

import numpy as np
import wgpu

from ..limits import THREADS, threaded_map

_READ = ["READ_NOSYNC"]  # until wgpu-py refuses it (then MapMode.READ)


def map_read(buffer: wgpu.GPUBuffer) -> None:
    """Map for reading a buffer that a copy already submitted has written.

    wgpu-py's map for READ first submits an empty command buffer, for data written through
    a mapping and read back with no submission between (wgpu-native#305); lavapipe takes
    about 0.2 ms to handle one. Every buffer read back here was last written by a submitted
    copy, so the map uses "READ_NOSYNC", the mode of wgpu-py's own ``queue.read_buffer``,
    which leaves the empty submission out (``tests/test_readback.py`` checks that it is
    taken). A wgpu-py that refuses the mode gets READ.
    """
    try:
        buffer.map_sync(_READ[0])
    except (ValueError, KeyError, TypeError):
        if _READ[0] == wgpu.MapMode.READ:
            raise
        _READ[0] = wgpu.MapMode.READ
        buffer.map_sync(_READ[0])


BAND_BYTES = 1 << 21  # a frame copied in bands of at least 2 MiB: a smaller one costs more to hand over


def copy_rows(rows: np.ndarray, out: np.ndarray | None = None, *, bands: bool = True) -> np.ndarray:
    """A frame's rows (H, ...) copied out of mapped memory into ``out`` (default: a new array).

    With ``bands``, for a frame copied while the device is idle, the rows go in bands across
    the host's threads (:func:`wgshade.limits.threaded_map`): one thread fills a new array's
    pages, the kernel's zeroing included, at about two thirds of the speed of two (3.4
    against 2.1 ms for 16 MB, 1024² float32 RGBA). Not while the device draws the next frame
    of a sequence: there the threads take the CPU from lavapipe's (measured: 0.91× at 512²).
    """
    if out is None:
        out = np.empty(rows.shape, rows.dtype)
    n = max(1, min(THREADS, rows.nbytes // BAND_BYTES, rows.shape[0])) if bands else 1
    bounds = np.linspace(0, rows.shape[0], n + 1).astype(int)
    threaded_map(lambda b: np.copyto(out[bounds[b]:bounds[b + 1]], rows[bounds[b]:bounds[b + 1]]), range(n))
    return out


def copy_out(readback: wgpu.GPUBuffer, row_bytes: int, w: int, h: int, out: np.ndarray | None = None, *,
             bands: bool = True) -> np.ndarray:
    """(h, w, 4) float32: the mapped float ``readback``, rows ``row_bytes`` apart, into ``out``
    (default: a new array) in one copy (:func:`copy_rows`, in bands where the device is idle);
    unmaps it."""
    try:
        mapped = np.frombuffer(readback.read_mapped(copy=False), dtype=np.float32)
        rows = mapped[: h * row_bytes // 4].reshape(h, row_bytes // 4)[:, : 4 * w].reshape(h, w, 4)
        out = copy_rows(rows, out, bands=bands)
    finally:
        readback.unmap()
    return out


class _Lease:
    """A mapped buffer's memory as an array interface; gives the buffer back when collected."""

    def __init__(self, pool: ReadbackPool, buffer: wgpu.GPUBuffer, shape: tuple, strides: tuple, typestr: str):
        self._pool, self._buffer = pool, buffer
        self._view = buffer.read_mapped(copy=False)  # read-only; valid until the buffer is unmapped
        address = np.frombuffer(self._view, np.uint8).ctypes.data
        self.__array_interface__ = {"shape": shape, "strides": strides, "typestr": typestr,
                                    "data": (address, True), "version": 3}

    def __del__(self):
        self._pool.returned.append(self._buffer)  # thread-safe: any thread may collect a lease


class ReadbackPool:
    """Readback buffers of one size, lent per frame and reused once their frame is gone.

    Parameters
    ----------
    device : wgpu.GPUDevice
    size : int
        Bytes per buffer.
    """

    KEEP = 3  # free buffers kept for reuse: a sequence has three in use at most

    def __init__(self, device: wgpu.GPUDevice, size: int):
        self.device, self.size = device, size
        self.free: list[wgpu.GPUBuffer] = []
        self.returned: collections.deque = collections.deque()  # leased buffers whose arrays are gone
        self.made = 0

    def acquire(self) -> wgpu.GPUBuffer:
        """An unmapped buffer: one given back (unmapped here), or a new one. Of the buffers
        given back, at most :attr:`KEEP` are kept free; the others are destroyed, so frames
        a caller kept and then dropped do not hold their memory on."""
        while self.returned:
            buffer = self.returned.popleft()
            if len(self.free) < self.KEEP:
                buffer.unmap()
                self.free.append(buffer)
            else:
                buffer.destroy()
        if self.free:
            return self.free.pop()
        self.made += 1
        return self.device.create_buffer(size=self.size, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)

    def release(self, buffer: wgpu.GPUBuffer) -> None:
        """Take back an unmapped buffer that was acquired but not lent (a frame not handed out)."""
        self.free.append(buffer)

    def lend(self, buffer: wgpu.GPUBuffer, shape: tuple, strides: tuple, dtype: type) -> np.ndarray:
        """A read-only array of ``shape`` and byte ``strides`` over the mapped ``buffer``,
        which comes back to the pool when the array and every view of it are gone."""
        return np.asarray(_Lease(self, buffer, shape, strides, np.dtype(dtype).str))
