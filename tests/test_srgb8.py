"""The 8-bit sRGB output path (wgshade/gpu/srgb8.wgsl): what a PNG or GIF stores, encoded on
the device, equal on every pixel to the float path's float64 encoding (output.srgb_encode).

How it is exact. srgb_encode is monotonic in its float32 input, so its value at c is the
number of edges at or below c (output.srgb8_edges: edge k is the smallest float32 that
encodes to k + 1 or more). The device takes c's bucket (the top 18 bits of its bit pattern),
reads how many edges lie below the bucket (output.srgb8_buckets), and compares c with the next
edge. One comparison is enough because no bucket holds two edges: a bucket is 2^14 ULPs, at
most 2^-9 relative to its values, and the edges are at least 0.9 % apart relative to theirs. Comparing
float32 values is exact, so the device's value is srgb_encode's, for every float32 input.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import L, O, scene, shiny

import wgshade
from wgshade.output import SRGB8_BUCKET_SHIFT, srgb8_buckets, srgb8_edges, srgb_encode


def boundary_values() -> np.ndarray:
    """3 000 float32 values around each of the 255 edges, then 11 special ones."""
    near = srgb8_edges()[:, None].astype(np.float64) * (1.0 + np.arange(-1500, 1500)[None, :] * 2.0 ** -23)
    special = np.array([np.nan, np.inf, -np.inf, -1.0, -0.0, 0.0, 1.0, 1.5, 1e30, 0.0031308, 1e-40], np.float32)
    return np.concatenate([near.astype(np.float32).ravel(), special])


def test_every_bucket_holds_at_most_one_edge_and_counts_those_below():
    e = srgb8_edges()
    counts = srgb8_buckets()
    assert SRGB8_BUCKET_SHIFT == 14  # the docstring's figures
    one = int(np.float32(1.0).view(np.uint32))
    assert len(counts) == (one >> 14) + 1 and counts[0] == 0 and counts[-1] == 255  # 1.0: past every edge
    lows = (np.arange(len(counts), dtype=np.uint64) << 14).astype(np.uint32).view(np.float32)
    assert (counts == np.searchsorted(e, lows, side="right")).all()
    highs = (np.arange(len(counts), dtype=np.uint64) << 14 | 0x3FFF).astype(np.uint32).view(np.float32)
    assert (np.searchsorted(e, highs, side="right") - counts <= 1).all()
    assert np.diff(np.log(e.astype(np.float64))).min() > 2.0 ** -9  # why: edges wider apart than buckets


def test_the_edges_are_where_the_float_path_steps():
    e = srgb8_edges()
    assert e.dtype == np.float32 and e.shape == (255,) and (np.diff(e) > 0).all()
    below = np.nextafter(e, np.float32(-1.0))
    assert (srgb_encode(e) == np.arange(1, 256)).all() and (srgb_encode(below) == np.arange(255)).all()
    v = np.sort(boundary_values()[:-11])  # the host encoding is monotonic where it steps
    assert (np.diff(srgb_encode(v).astype(int)) >= 0).all()


def test_the_encoder_on_values_at_every_rounding_boundary(renderer):
    """The device's encoder on values around every edge, NaN, ±Inf, negatives and values
    above 1: every byte equals srgb_encode's."""
    values = boundary_values()
    side = 896  # 802 816 pixels, three values each
    flat = np.resize(values, side * side * 3).reshape(side, side, 3)
    image = np.concatenate([flat, np.ones((side, side, 1), np.float32)], axis=2)
    assert np.array_equal(renderer.encode_srgb8(image), srgb_encode(flat))
    special = values[-11:]
    few = np.ones((1, len(special), 4), np.float32)
    few[0, :, :3] = special[:, None]
    got = renderer.encode_srgb8(few)[0, :, 0]
    assert list(got[:6]) == [0, 255, 0, 0, 0, 0] and list(got[6:9]) == [255, 255, 255]  # NaN 0, Inf 255, clamped


@pytest.mark.parametrize("width, height", [(1, 1), (3, 1), (1, 5), (37, 5), (64, 3)])
def test_the_packed_rgb_rows_of_any_size(renderer, width, height):
    """Four pixels an invocation, packed across rows: sizes whose pixels are not a multiple
    of four, single rows and columns, every pixel in its place."""
    rng = np.random.default_rng(width * 100 + height)
    image = rng.uniform(-0.1, 1.1, (height, width, 4)).astype(np.float32)
    assert np.array_equal(renderer.encode_srgb8(image), srgb_encode(image[..., :3]))


def test_the_encoder_on_a_dense_sweep_of_float32_values(renderer):
    """Every 85th float32 bit pattern from 0 to 1 (12.5 M values): the arithmetic estimate
    decides almost all of them, the edges the rest; every byte equals srgb_encode's."""
    bits = np.arange(0, int(np.float32(1.0).view(np.uint32)) + 1, 85, dtype=np.uint32)
    side = 2048
    flat = np.resize(bits.view(np.float32), side * side * 3).reshape(side, side, 3)
    image = np.concatenate([flat, np.ones((side, side, 1), np.float32)], axis=2)
    assert np.array_equal(renderer.encode_srgb8(image), srgb_encode(flat))


@pytest.mark.parametrize("name, build", [
    ("phong, 3 lights", lambda: scene([O(shape="sphere", segments=32, material=shiny(40))],
                                      [L(type="point", position=(2, 2, 3)), L(type="point", position=(-3, 1, 2)),
                                       L(type="directional", direction=(0, -1, -1), diffuse=(0.3, 0.3, 0.6))],
                                      size=128)),
    ("gouraud torus, spot", lambda: scene([O(shape="torus", major=1.0, minor=0.4, rotate=(40, 0, 0),
                                             shading="gouraud", material=shiny(20))],
                                          [L(type="spot", position=(0, 0, 4), direction=(0, 0, -1), cutoff=30,
                                             exponent=4, specular=(2, 2, 2))], size=96)),
    ("flat, over-bright, a background", lambda: wgshade.Scene(
        render=wgshade.RenderSettings(width=80, height=80, background=(0.2, 0.4, 0.6)),
        objects=[O(shape="sphere", segments=12, shading="flat", material=shiny(8))],
        lights=[L(type="point", position=(1, 1, 3), diffuse=(3, 3, 3))])),
])
def test_every_pixel_of_a_render_follows_the_rule(renderer, name, build):
    s = wgshade.validate_scene(build())
    linear = renderer.render(s)
    q = renderer.render(s, srgb8=True)
    assert q.shape == linear.shape[:2] + (3,) and q.dtype == np.uint8
    assert np.array_equal(q, srgb_encode(linear[..., :3]))
    assert len(np.unique(q)) > 10  # a real image: many levels, not a flat colour


def test_frame_sequences_and_tiles_in_8_bit(renderer, monkeypatch):
    from test_animation import MOVING, _load

    s = _load(MOVING)
    floats = list(renderer.render_frames(s))
    eights = list(renderer.render_frames(s, srgb8=True))
    assert len(eights) == len(floats)
    for q, f in zip(eights, floats, strict=True):
        assert np.array_equal(q, srgb_encode(f[..., :3]))
    assert np.array_equal(eights[2], renderer.render(wgshade.frame_scenes(s)[2], srgb8=True))
    monkeypatch.setattr(renderer, "tile", 16)  # tiled frames: encoded on the host, exactly the float path's
    for q, f in zip(renderer.render_frames(s, srgb8=True), floats, strict=True):
        assert np.array_equal(q, srgb_encode(f[..., :3]))
