"""Frames lent without a host copy (``copy=False``, wgshade/gpu/readback.py): the same values
as copied frames, read-only, and their memory never reused while an array refers to it; and
the host copy itself, in bands of rows across threads."""

from __future__ import annotations

import gc
import threading

import numpy as np
import pytest
from helpers import ANIMATED

from wgshade.gpu import readback
from wgshade.gpu.readback import ReadbackPool, copy_rows
from wgshade.scene.animation import frame_scenes
from wgshade.scene.loading import loads_scene

PHONG = ANIMATED.replace("segments = 16", 'segments = 16\nshading = "phong"')


def _scene(width=48):
    return loads_scene(PHONG.replace("width = 40", f"width = {width}").encode(), path="/x/lent.toml")


def _pool(renderer, srgb8=False) -> ReadbackPool:
    return renderer.frames.target.lent8 if srgb8 else renderer.frames.target.lent


@pytest.mark.parametrize("srgb8", [False, True])
@pytest.mark.parametrize("width", [48, 37])  # 37: rows padded to 256 bytes on the device, 48 not
def test_lent_frames_equal_copied_ones_and_are_read_only(renderer, srgb8, width):
    s = _scene(width)
    copied = [renderer.render(f, srgb8=srgb8) for f in frame_scenes(s)]
    lent = renderer.render(frame_scenes(s)[2], srgb8=srgb8, copy=False)
    assert lent.shape == copied[2].shape and lent.dtype == copied[2].dtype
    assert np.array_equal(lent, copied[2]) and not lent.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        lent[0, 0, 0] = 0
    frames = list(renderer.render_frames(s, srgb8=srgb8, copy=False))
    assert all(np.array_equal(a, b) for a, b in zip(copied, frames, strict=True))
    assert all(not f.flags.writeable for f in frames)


def test_a_lent_frame_keeps_its_memory_while_it_or_a_view_lives(renderer):
    """Frames rendered after a lent one, lent and dropped or kept, never write into it: its
    buffer comes back to the pool only once the array and its views are gone."""
    s = _scene()
    frames = frame_scenes(s)
    expected = [renderer.render(f) for f in frames]
    first = renderer.render(frames[0], copy=False)
    corner = first[4:20, 8:30]  # a view outlives the array it came from
    kept = renderer.render(frames[1], copy=False)
    pool = _pool(renderer)
    made = pool.made
    del first
    for _ in range(3):
        for f in frames[2:]:
            renderer.render(f, copy=False)  # dropped at once: its buffer comes back
        for _image in renderer.render_frames(s, copy=False):  # three alive at most: k, k + 1, k + 2
            pass
    assert np.array_equal(corner, expected[0][4:20, 8:30]) and np.array_equal(kept, expected[1])
    assert pool.made - made <= 3, "dropped frames' buffers are reused"
    del corner
    gc.collect()
    for f in frames:
        renderer.render(f, copy=False)
    assert pool.made - made <= 3 and np.array_equal(kept, expected[1])


def test_frames_kept_and_dropped_do_not_hold_their_memory_on(renderer):
    s = _scene()
    kept = list(renderer.render_frames(s, copy=False))  # six buffers lent at once
    pool = _pool(renderer)
    assert pool.made >= len(kept)
    del kept
    frame = renderer.render(frame_scenes(s)[1], copy=False)
    assert len(pool.free) <= ReadbackPool.KEEP - 1 and not pool.returned  # the rest destroyed
    assert np.array_equal(frame, renderer.render(frame_scenes(s)[1]))


def test_a_frame_dropped_in_another_thread_comes_back(renderer):
    s = _scene()
    frames = frame_scenes(s)
    lent = [renderer.render(f, copy=False) for f in frames[:2]]
    pool = _pool(renderer)
    holder = {"frame": lent.pop()}
    t = threading.Thread(target=holder.clear)
    t.start()
    t.join()
    assert len(pool.returned) == 1
    again = renderer.render(frames[3], copy=False)  # unmapped here, in the renderer's thread, and reused
    assert not pool.returned and np.array_equal(again, renderer.render(frames[3]))
    assert np.array_equal(lent[0], renderer.render(frames[0]))


def test_a_sequence_stopped_early_leaves_its_buffers_reusable(renderer):
    s = _scene()
    frames = frame_scenes(s)
    images = renderer.render_frames(s, copy=False)
    first = next(images)
    images.close()  # frame 2 was submitted into a buffer that is never lent
    pool = _pool(renderer)
    assert all(b.map_state == "unmapped" for b in pool.free)
    assert np.array_equal(first, renderer.render(frames[0]))
    del first
    assert np.array_equal(renderer.render(frames[4], copy=False), renderer.render(frames[4]))


def test_tiled_frames_are_read_only_copies(renderer, monkeypatch):
    s = _scene()
    frames = frame_scenes(s)
    whole = [renderer.render(f) for f in frames]
    monkeypatch.setattr(renderer, "tile", 16)
    for srgb8 in (False, True):
        for a, b in zip(frames, renderer.render_frames(s, srgb8=srgb8, copy=False), strict=True):
            assert not b.flags.writeable
            assert np.array_equal(renderer.render(a, srgb8=srgb8), b)
    assert np.array_equal(renderer.render(frames[1], copy=False), whole[1])


def _bands_everywhere(monkeypatch, threads=4):
    """Every copy split into as many bands as it has rows, up to ``threads``, each its own task."""
    monkeypatch.setattr(readback, "BAND_BYTES", 1)
    monkeypatch.setattr(readback, "THREADS", threads)
    monkeypatch.setattr("wgshade.limits.THREADS", threads)


@pytest.mark.parametrize("rows", [1, 2, 7, 64])
def test_rows_copied_in_bands_are_the_rows(monkeypatch, rows):
    """copy_rows from a strided view (the device's padded rows), into a new array and into a
    given one: every row once, in its place, whatever the number of bands."""
    _bands_everywhere(monkeypatch)
    padded = np.random.default_rng(rows).random((rows, 13, 4), np.float32)
    view = padded[:, :11]
    np.testing.assert_array_equal(copy_rows(view), view)
    into = np.full((rows, 11, 4), np.nan, np.float32)
    assert copy_rows(view, into) is into
    np.testing.assert_array_equal(into, view)
    np.testing.assert_array_equal(copy_rows(view, bands=False), view)


@pytest.mark.parametrize("srgb8", [False, True])
def test_frames_copied_in_bands_equal_the_lent_memory(renderer, monkeypatch, srgb8):
    """A single frame is copied in bands of rows across the host's threads; a sequence only
    after its last frame. Both equal the mapped memory itself (a lent frame), float and 8-bit,
    with rows padded on the device."""
    s = _scene(37)
    _bands_everywhere(monkeypatch)
    lent = np.array(renderer.render(frame_scenes(s)[1], srgb8=srgb8, copy=False))
    np.testing.assert_array_equal(renderer.render(frame_scenes(s)[1], srgb8=srgb8), lent)
    frames = list(renderer.render_frames(s, srgb8=srgb8))
    np.testing.assert_array_equal(frames[1], lent)
    np.testing.assert_array_equal(frames[-1], renderer.render(frame_scenes(s)[-1], srgb8=srgb8, copy=False))


def test_a_copy_is_read_back_without_an_empty_submission(renderer, monkeypatch):
    """map_read takes wgpu-py's READ_NOSYNC (no empty submission first) and still sees what
    the submitted copy wrote; a plain READ map would submit once more."""
    import wgpu

    device = renderer.device
    data = np.arange(4096, dtype=np.uint32)
    src = device.create_buffer_with_data(data=data, usage=wgpu.BufferUsage.COPY_SRC)
    dst = device.create_buffer(size=data.nbytes, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)
    encoder = device.create_command_encoder()
    encoder.copy_buffer_to_buffer(src, 0, dst, 0, data.nbytes)
    device.queue.submit([encoder.finish()])
    submits = []
    real_submit = type(device.queue).submit
    monkeypatch.setattr(type(device.queue), "submit", lambda q, buffers: (submits.append(len(buffers)),
                                                                         real_submit(q, buffers)))
    readback.map_read(dst)
    try:
        assert np.array_equal(np.frombuffer(dst.read_mapped(), np.uint32), data)
    finally:
        dst.unmap()
    assert submits == [] and readback._READ == ["READ_NOSYNC"]
    dst.map_sync(wgpu.MapMode.READ)  # what it leaves out
    dst.unmap()
    assert submits == [1]
