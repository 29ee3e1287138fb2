"""The 8-bit sRGB output path (wgshade/gpu/srgb8.wgsl): what a PNG or GIF stores, encoded on
the device, equal on every pixel to the float path's float64 encoding (output.srgb_encode).

How it is exact. srgb_encode is monotonic in its float32 input, so its value at c is the
number of edges at or below c (output.srgb8_edges: edge k is the smallest float32 that
encodes to k + 1 or more). The device estimates the value with the sRGB curve in float32,
then compares c with the neighbouring edge, one step either way. That is enough if the
estimate floor(0.5 + 255 · s_f32) is within one step, i.e. |255 · s_f32 − 255 · s| < 0.5.
The WGSL accuracy rules bound it (pow(x, y) is exp2(y · log2 x); x in [0.0031308, 1]):
- log2 x: 2^-21 absolute on [0.5, 2], 3 ULP elsewhere; |log2 x| ≤ 8.33, so ≤ 3 · 2^-20;
- t = y · log2 x, with y = 1/2.4 rounded (2^-24 relative) and t rounded (2^-24 · 3.47):
  |Δt| ≤ 0.417 · 2.86e-6 + 3.47 · 2^-24 · 2 ≈ 1.6e-6;
- exp2 t for |t| ≤ 3.47: 3 + 2 · 3.47 ≈ 10 ULP (≤ 1.2e-6 relative), plus ln 2 · Δt (1.1e-6);
- 1.055 · p − 0.055: the constants and two roundings, 2.5e-7; so |Δs| ≤ 2.6e-6;
- 255 · s rounded in float32: 255 · 2^-24 = 1.5e-5.
In all 255 · 2.6e-6 + 1.5e-5 ≈ 6.8e-4 of a step, far inside one (the linear segment and the
branch point add less than 3e-5).
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import L, O, scene, shiny

import wgshade
from wgshade.output import srgb8_edges, srgb_encode


def boundary_values() -> np.ndarray:
    """3 000 float32 values around each of the 255 edges, then 11 special ones."""
    near = srgb8_edges()[:, None].astype(np.float64) * (1.0 + np.arange(-1500, 1500)[None, :] * 2.0 ** -23)
    special = np.array([np.nan, np.inf, -np.inf, -1.0, -0.0, 0.0, 1.0, 1.5, 1e30, 0.0031308, 1e-40], np.float32)
    return np.concatenate([near.astype(np.float32).ravel(), special])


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
