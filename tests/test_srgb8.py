"""The 8-bit sRGB output path (wgshade/gpu/srgb8.wgsl): what a PNG or GIF stores, encoded on
the device, checked on every pixel against the float path's float64 encoding.

The rule. The float path writes round(255 · s(v)), s the sRGB curve of the float32 pixel v
in float64. The device computes s in float32 and pack4x8unorm rounds floor(0.5 + 255 · s).
Bound on |255 · s_f32 − 255 · s(v)| from the WGSL accuracy rules (pow(x, y) is
exp2(y · log2 x); x in [0.0031308, 1]):
- log2 x: 2^-21 absolute on [0.5, 2], 3 ULP elsewhere; |log2 x| ≤ 8.33, so ≤ 3 · 2^-20;
- t = y · log2 x with y = 1/2.4 rounded (2^-24 relative) and t rounded (2^-24 · 3.47):
  |Δt| ≤ 0.417 · 2.86e-6 + 3.47 · 2^-24 · 2 ≈ 1.6e-6;
- exp2 t, |t| ≤ 3.47: 3 + 2 · 3.47 ≈ 10 ULP (≤ 1.2e-6 relative), and ln 2 · Δt (1.1e-6);
- 1.055 · p − 0.055: the constants and two roundings, 2.5e-7; so |Δs| ≤ 2.6e-6;
- 255 · s rounded in float32: 255 · 2^-24 = 1.5e-5.
In all 255 · 2.6e-6 + 1.5e-5 ≈ 6.8e-4 of a step (the linear segment and the branch point add
less than 3e-5): TAU = 1e-3. So every 8-bit value is within 0.5 + TAU steps of 255 · s(v),
and differs from the float path's only where 255 · s(v) lies within TAU of a rounding boundary.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import L, O, scene, shiny

import wgshade
from wgshade.output import srgb_encode

TAU = 1e-3


def srgb64(v: np.ndarray) -> np.ndarray:
    """255 · s(v) in float64, as output.srgb_encode computes it before rounding."""
    c = np.clip(np.nan_to_num(v.astype(np.float64)), 0.0, 1.0)
    return 255.0 * np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)


def assert_within_rule(q: np.ndarray, linear: np.ndarray) -> int:
    """Every pixel of ``q`` (uint8) against the float image ``linear``; returns how many
    differ from the float path (all at rounding boundaries)."""
    x = srgb64(linear[..., :3])
    assert q.shape == x.shape and q.dtype == np.uint8
    assert np.abs(q - x).max() <= 0.5 + TAU
    differ = q != srgb_encode(linear[..., :3])
    assert (np.abs(np.abs(x - np.floor(x)) - 0.5)[differ] <= TAU).all()
    assert (np.abs(q.astype(int) - srgb_encode(linear[..., :3]).astype(int)) <= 1).all()
    return int(differ.sum())


def test_the_encoder_on_values_at_every_rounding_boundary(renderer):
    """3 000 float32 values around each of the 255 boundaries, NaN, ±Inf, negatives and
    values above 1, through the device's encoder."""
    k = np.arange(255)
    s = (k + 0.5) / 255.0
    edge = np.where(s <= 0.04045, s / 12.92, ((s + 0.055) / 1.055) ** 2.4).astype(np.float32)
    near = edge[:, None] * (1.0 + np.arange(-1500, 1500)[None, :] * 2.0 ** -23)
    special = np.array([np.nan, np.inf, -np.inf, -1.0, -0.0, 0.0, 1.0, 1.5, 1e30, 0.0031308, 1e-40], np.float32)
    values = np.concatenate([near.ravel(), special]).astype(np.float32)
    side = 896  # 802 816 pixels, three values each
    flat = np.resize(values, side * side * 3).reshape(side, side, 3)
    image = np.concatenate([flat, np.ones((side, side, 1), np.float32)], axis=2)
    differ = assert_within_rule(renderer.encode_srgb8(image), image)
    assert 0 < differ < 0.01 * flat.size  # boundaries were hit, and only there do the two differ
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
    assert_within_rule(q, linear)
    assert len(np.unique(q)) > 10  # a real image: many levels, not a flat colour


def test_frame_sequences_and_tiles_in_8_bit(renderer, monkeypatch):
    from test_animation import MOVING, _load

    s = _load(MOVING)
    floats = list(renderer.render_frames(s))
    eights = list(renderer.render_frames(s, srgb8=True))
    assert len(eights) == len(floats)
    for q, f in zip(eights, floats, strict=True):
        assert_within_rule(q, f)
    assert np.array_equal(eights[2], renderer.render(wgshade.frame_scenes(s)[2], srgb8=True))
    monkeypatch.setattr(renderer, "tile", 16)  # tiled frames: encoded on the host, exactly the float path's
    for q, f in zip(renderer.render_frames(s, srgb8=True), floats, strict=True):
        assert np.array_equal(q, srgb_encode(f[..., :3]))
