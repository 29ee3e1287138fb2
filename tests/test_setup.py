"""The host's triangle set-up (wgshade/gpu/setup.py): its weight planes must reproduce the raster
reference's barycentrics, which the reference computes independently (M⁻¹ per pixel)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import L, O, scene

import wgshade
from wgshade.gpu.setup import anchors, weight_planes
from wgshade.reference.raster import rasterize

W, H = 48, 40


def _triangles(rng, n: int) -> np.ndarray:
    """(n, 3, 4) clip-space triangles: ordinary, slivers, and some crossing the eye plane."""
    clip = rng.uniform(-1.2, 1.2, (n, 3, 4))
    clip[..., 3] = rng.uniform(0.5, 3.0, (n, 3))
    clip[..., 2] = 0.5 * clip[..., 3]
    sliver = rng.random(n) < 0.3  # the third vertex near the first edge
    mid = 0.5 * (clip[:, 0] + clip[:, 1])
    clip[sliver, 2] = mid[sliver] + 1e-3 * rng.normal(size=(sliver.sum(), 4))
    behind = rng.random(n) < 0.15
    clip[behind, 0, 3] = -0.5
    return clip


def _covering(seed: int, linear: bool):
    """(clip, fragments, rows, columns) of each of 60 random triangles that covers a pixel centre."""
    for clip in _triangles(np.random.default_rng(seed), 60):
        frags = rasterize([clip], [np.array([[0, 1, 2]])], [linear], W, H)
        rows, cols = np.nonzero(frags.covered)
        if len(rows):
            yield clip, frags, rows, cols


def _evaluate(planes: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(P, 3) weights of one triangle's planes (11,) at pixel centres xy (P, 2), in float64."""
    d = xy - planes[:2]
    p = planes[2:].reshape(3, 3)
    lam = p[:, 0] + np.outer(d[:, 0], p[:, 1]) + np.outer(d[:, 1], p[:, 2])
    return lam / lam.sum(axis=1, keepdims=True)


@pytest.mark.parametrize("linear", [False, True])
def test_planes_reproduce_the_references_barycentrics(linear):
    checked = 0
    for clip, frags, rows, cols in _covering(7, linear):
        xy = np.stack([cols + 0.5, rows + 0.5], axis=1)
        planes = weight_planes(clip[None], W, H, linear=linear)[0]
        np.testing.assert_allclose(_evaluate(planes, xy), frags.bary[rows, cols], rtol=0, atol=1e-9)
        checked += len(rows)
    assert checked > 1000


def test_planes_are_scaled_to_one_and_anchored_on_half_pixels():
    rng = np.random.default_rng(3)
    clip = _triangles(rng, 200)
    planes = weight_planes(clip, W, H)
    assert planes.shape == (200, 11) and np.isfinite(planes).all()
    np.testing.assert_array_equal(np.abs(planes[:, 2:]).max(axis=1), 1.0)
    a = anchors(clip, W, H)
    np.testing.assert_array_equal(planes[:, :2], a)
    assert (a * 2 == np.round(a * 2)).all()  # q − anchor is exact in float32
    assert ((a >= 0) & (a <= [W, H])).all()
    behind = (clip[..., 3] <= 0).any(axis=1)
    np.testing.assert_array_equal(a[behind], [[W / 2, H / 2]] * int(behind.sum()))
    front = ~behind
    centroid = np.stack([((clip[front, :, 0] / clip[front, :, 3] + 1) * W / 2).mean(1),
                         ((1 - clip[front, :, 1] / clip[front, :, 3]) * H / 2).mean(1)], axis=1)
    inside = ((centroid > 1) & (centroid < [W - 1, H - 1])).all(axis=1)
    assert (np.abs(a[front][inside] - centroid[inside]) <= 0.5).all()


def test_degenerate_triangles_get_equal_weights():
    clip = np.array([[[0, 0, 0, 1], [1, 1, 0, 1], [2, 2, 0, 1]],  # collinear
                     [[0.5, 0.5, 0, 1]] * 3,  # a point
                     # two vertices equal on screen, apart in depth (a sphere's pole seen from the side)
                     [[0.64845542, 0.10270525, 0.05078727, 1], [0.62440523, 0.20288155, 0.05078727, 1],
                      [0.64845542, 0.10270525, 0.04731083, 1]]], dtype=float)
    planes = weight_planes(clip, W, H)
    for p in planes:
        np.testing.assert_array_equal(_evaluate(p, np.array([[3.5, 7.5]])), [[1 / 3] * 3])


def test_planes_are_set_up_again_only_when_the_camera_moves(renderer):
    s = wgshade.validate_scene(scene([O(shape="sphere", segments=12)], [L(position=(1, 2, 3))], size=32))
    renderer.render(s)
    before = renderer.stats["set_ups"]
    lit = wgshade.validate_scene(scene([O(shape="sphere", segments=12)], [L(position=(-1, 2, 3))], size=32))
    renderer.render(lit)
    assert renderer.stats["set_ups"] == before
    moved = wgshade.validate_scene(scene([O(shape="sphere", segments=12)], [L(position=(1, 2, 3))], size=32,
                                         camera=wgshade.Camera(eye=(0.3, 0.2, 4.0))))
    renderer.render(moved)
    assert renderer.stats["set_ups"] == before + 1


def test_two_objects_of_one_mesh_keep_their_own_interpolation(renderer):
    """Perspective-correct and screen-linear copies of one sphere share no weight planes
    (one buffer rewritten for both would draw one of them with the other's weights)."""
    objs = [O(shape="sphere", segments=12, interpolation=i) for i in ("perspective", "screen")]
    renderer.render(scene(objs, [L(position=(1, 2, 3))], size=32))
    (_, _, _, first), (_, _, _, second) = renderer._last_frame.draws
    assert first is not None and second is not None and first is not second


@pytest.mark.parametrize("linear", [False, True])
def test_attribute_planes_over_the_sum_interpolate_and_the_sum_is_positive(linear):
    """Phong's form: (Σ a_i·l_i)(q) / (Σ l_i)(q) is the reference's barycentric mix, and the
    sum is positive on every covered pixel, whichever way the triangle faces (the fragment
    normalizes the normal's numerator without dividing)."""
    from wgshade.gpu.setup import attribute_planes, denominator_plane

    rng = np.random.default_rng(11)
    checked = 0
    for clip, frags, rows, cols in _covering(11, linear):
        values = rng.normal(size=(1, 3, 3))
        planes = weight_planes(clip[None], W, H, linear=linear)
        num, den = attribute_planes(planes, values)[0], denominator_plane(planes)[0]
        d = np.stack([cols + 0.5, rows + 0.5], axis=1) - planes[0, :2]
        s = den[0] + d @ den[1:]
        assert (s > 0).all()
        got = (num[0] + np.outer(d[:, 0], num[1]) + np.outer(d[:, 1], num[2])) / s[:, None]
        np.testing.assert_allclose(got, np.einsum("pi,ic->pc", frags.bary[rows, cols], values[0]), rtol=0, atol=1e-9)
        checked += len(rows)
    assert checked > 1000
