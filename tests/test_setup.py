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
    first, second = (d.planes for d in renderer._last_frame.draws)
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


# --- the line form a moving camera uses (setup.camera_planes) --------------------------------

U = np.finfo(np.float64).eps / 2


def _mesh(rng, n: int):
    """(positions (3n, 3) float32, faces (n, 3)): ordinary triangles, slivers, degenerate ones
    and some behind the eye of :data:`EYE_CAMERA`."""
    pos = rng.uniform(-1.0, 1.0, (n, 3, 3)) + [0.0, 0.0, -3.0]
    sliver = rng.random(n) < 0.3
    pos[sliver, 2] = 0.5 * (pos[sliver, 0] + pos[sliver, 1]) + 1e-3 * rng.normal(size=(sliver.sum(), 3))
    pos[:3, 2] = pos[:3, 1]  # degenerate: two corners equal
    behind = rng.random(n) < 0.15
    pos[behind, 0, 2] = 1.0
    return pos.reshape(-1, 3).astype(np.float32), np.arange(3 * n).reshape(n, 3)


def _vp(eye=(0.3, -0.2, 0.5), target=(0.0, 0.1, -3.0)):
    from wgshade.geometry.camera import view_projection

    return view_projection(wgshade.Camera(eye=eye, target=target, near=0.05, far=1e6, fov_y=50), W, H)


@pytest.mark.parametrize("linear", [False, True])
def test_the_line_form_equals_the_clip_space_definitions(linear):
    """camera_planes gives weight_planes, denominator_plane and attribute_planes. Both are
    float64 and agree to about 1e-14 here; 1e-12 (of the largest coefficient, 1) is 1/60000 of
    float32's step at 1, so the uploaded planes differ by one rounding at most."""
    from wgshade.gpu.setup import attribute_planes, camera_planes, denominator_plane, triangle_lines

    rng = np.random.default_rng(21)
    pos, faces = _mesh(rng, 400)
    values = rng.normal(size=(len(pos), 6))
    vp = _vp()
    clip = pos.astype(np.float64) @ vp[:, :3].T + vp[:, 3]
    want = weight_planes(clip[faces], W, H, linear=linear)
    got = camera_planes(triangle_lines(pos, faces, values), clip, vp, W, H, linear=linear)
    np.testing.assert_array_equal(got.anchor.T, want[:, :2])
    np.testing.assert_allclose(got.weights.reshape(9, -1).T, want[:, 2:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.total.T, denominator_plane(want), rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.attributes.transpose(2, 0, 1), attribute_planes(want, values[faces]),
                               rtol=0, atol=1e-12 * np.abs(values).max())
    np.testing.assert_array_equal(got.weights[:, :, :3], np.array([[1.0, 0.0, 0.0]] * 3)[..., None].repeat(3, 2))


@pytest.mark.parametrize("threads", [1, 4])
@pytest.mark.parametrize("shading", ["phong", "gouraud"])
def test_a_mesh_set_up_in_parts_gets_the_same_bits_as_in_one(renderer, monkeypatch, shading, threads):
    """record_planes sets up PART triangles at a time, in limits.THREADS threads. Each triangle's
    planes are its own, so parts of 7 triangles (none a divisor of the mesh's 880), one
    thread or four, give the same float32 records, bit for bit, as the whole mesh at once."""
    import wgshade.gpu.records as records
    from wgshade.geometry.camera import view_projection
    from wgshade.shading.features import pipeline_keys, vertex_layout

    s = scene([O(shape="torus", segments=(22, 20), shading=shading)], [L(position=(1, 2, 3))], size=48)
    renderer.render(s)
    gb = next(g for g in renderer.geometry.cache.values() if g.shading == shading and len(g.faces) == 880)
    (key,) = pipeline_keys(wgshade.validate_scene(s))
    vp = view_projection(s.camera, W, H)
    whole, _ = records.record_planes(gb, key, vp, W, H, linear=False, leave_out=False)
    monkeypatch.setattr(records, "PART", 7)
    monkeypatch.setattr("wgshade.limits.THREADS", threads)
    parts, _ = records.record_planes(gb, key, vp, W, H, linear=False, leave_out=False)
    np.testing.assert_array_equal(parts, whole)
    anchor = vertex_layout(key).columns(1)["anchor"]
    assert (whole[: len(gb.faces), anchor] >= 0.5).all()  # every triangle's row was written: anchors are pixel centres


def _exact_planes(pos, face, vp, anchor) -> np.ndarray:
    """(9,) the weight planes of one triangle in exact rational arithmetic, from the float32
    corners and the float64 matrix as given, normalized as weight_planes does."""
    from fractions import Fraction

    p = [[Fraction(float(v)) for v in pos[i]] + [Fraction(1)] for i in face]
    rows = [[Fraction(float(v)) for v in vp[r]] for r in (0, 1, 3)]
    c = [[sum(a * b for a, b in zip(row, q, strict=True)) for row in rows] for q in p]  # x, y, w
    planes = []
    for i, (j, k) in enumerate(([1, 2], [2, 0], [0, 1])):
        a = [c[j][1] * c[k][2] - c[j][2] * c[k][1], c[j][2] * c[k][0] - c[j][0] * c[k][2],
             c[j][0] * c[k][1] - c[j][1] * c[k][0]]
        if i == 0:
            det = sum(c[0][m] * a[m] for m in range(3))
        nx, ny = 2 * Fraction(anchor[0]) / W - 1, 1 - 2 * Fraction(anchor[1]) / H
        planes += [a[0] * nx + a[1] * ny + a[2], a[0] * Fraction(2, W), a[1] * Fraction(-2, H)]
    scale = max(abs(v) for v in planes) * (1 if det > 0 else -1)
    return np.array([float(v / scale) for v in planes])


def test_the_line_form_is_exact_to_rounding_on_small_triangles_far_out():
    """Triangles 1e-2 across, 1e3 from the eye. The line form's error, against exact rational
    arithmetic, stays within its rounding bound: each adjugate coefficient is a sum of six
    products G·L, with G's minors rounded twice, L once, the product once and the sum five
    times (≤ 9u of Σ|G||L|), then evaluated at the anchor (≤ 4u more) and divided by the
    scale (1u): 16u of the planes' magnitude sums over their scale. Observed: ≤ 6.5u. The
    clip-space form rounds each clip vertex at |c| ~ 1e3 before c_j × c_k cancels it, and
    errs about 1e4 times more."""
    from wgshade.geometry.camera import view_projection
    from wgshade.gpu.setup import _PAIRS, camera_planes, clip_minors, triangle_lines

    rng = np.random.default_rng(5)
    n = 30
    centres = np.stack([rng.uniform(-300, 300, n), rng.uniform(-300, 300, n), rng.uniform(-1200, -800, n)], axis=1)
    pos = (centres[:, None] + 1e-2 * rng.normal(size=(n, 3, 3))).reshape(-1, 3).astype(np.float32)
    faces = np.arange(3 * n).reshape(n, 3)
    vp = view_projection(wgshade.Camera(eye=(0, 0, 0), target=(0, 0, -1), near=0.01, far=1e6, fov_y=45), W, H)
    clip = pos.astype(np.float64) @ vp[:, :3].T + vp[:, 3]
    lines = triangle_lines(pos, faces)
    got = camera_planes(lines, clip, vp, W, H)
    # the bound: magnitude sums carried through the same steps, over the planes' scale
    rx, ry, rw = vp[0], vp[1], vp[3]
    g_abs = np.array([[abs(r[a] * s[b]) + abs(r[b] * s[a]) for a, b in _PAIRS] for r, s in ((ry, rw), (rw, rx), (rx, ry))])
    m = (g_abs @ np.abs(lines.lines)).reshape(3, 3, n)
    nx, ny = 2.0 * got.anchor[0] / W - 1.0, 1.0 - 2.0 * got.anchor[1] / H
    adjugate = (clip_minors(vp) @ lines.lines).reshape(3, 3, n)
    raw = np.stack([adjugate[0] * nx + adjugate[1] * ny + adjugate[2], adjugate[0] * 2 / W, adjugate[1] * 2 / H])
    magnitude = np.maximum(m[0] * np.abs(nx) + m[1] * np.abs(ny) + m[2], np.maximum(m[0], m[1]) * 2 / min(W, H))
    bound = 16 * U * magnitude.max(axis=0) / np.abs(raw).max(axis=(0, 1))
    clip_form = weight_planes(clip[faces], W, H)
    line_err, clip_err = np.zeros(n), np.zeros(n)
    for t in range(n):
        exact = _exact_planes(pos, faces[t], vp, got.anchor[:, t])
        line_err[t] = np.abs(got.weights[..., t].ravel() - exact).max()
        clip_err[t] = np.abs(clip_form[t, 2:] - exact).max()
    assert (line_err <= bound).all(), (line_err / bound).max()
    assert clip_err.max() > 1000 * line_err.max()


# --- triangles the GPU cannot draw get no set-up --------------------------------------------

def _gpu_pixels(pos: np.ndarray, vp: np.ndarray, width: int, height: int) -> np.ndarray:
    """(N, 2) the corners in pixels (y up, from the centre) as the vertex stage and the
    viewport transform form them: fl32(vp)·p in float32, then x/w and the scale in float32."""
    vp32, p = vp.astype(np.float32), pos.astype(np.float32)
    c = [((vp32[r, 0] * p[:, 0] + vp32[r, 1] * p[:, 1]) + vp32[r, 2] * p[:, 2]) + vp32[r, 3] for r in (0, 1, 3)]
    return np.stack([c[0] / c[2] * np.float32(width / 2), c[1] / c[2] * np.float32(height / 2)], axis=1)


@pytest.mark.parametrize("case", ["near", "far out", "wide"])
def test_the_corner_slack_bounds_where_float32_puts_the_corners(case):
    """corner_slack's float part (all of it but the subpixel snap) holds the float32 corners
    to the float64 ones, and is not loose by more than 30 times (observed: 7–11 times; an
    object 1e4 out, seen from 1e4 out, has corners 0.24 px off)."""
    from wgshade.geometry.camera import view_projection
    from wgshade.gpu.setup import SNAP, camera_vertices, corner_slack

    rng = np.random.default_rng(11)
    offset = {"near": 0.0, "far out": 1e4, "wide": 0.0}[case]
    pos = (rng.uniform(-1, 1, (4000, 3)) * (30.0 if case == "wide" else 1.0) + offset).astype(np.float32)
    eye = np.array([offset + 0.7, offset + 0.4, offset + (120.0 if case == "wide" else 4.0)])
    vp = view_projection(wgshade.Camera(eye=tuple(eye), target=(offset,) * 3, near=0.5, far=1e3), 640, 480)
    p64 = pos.astype(np.float64)
    clip = np.einsum("rc,vc->vr", vp[:, :3], p64) + vp[:, 3]
    camera = camera_vertices(clip, vp)
    slack = corner_slack(camera, np.abs(p64).max(axis=0), vp, 640, 480)
    exact = np.stack([camera.sx * 320, camera.sy * 240], axis=1)
    err = np.abs(_gpu_pixels(pos, vp, 640, 480) - exact).max()
    assert (slack - SNAP) / 30 < err <= slack - SNAP


def _camera_of(pixels: np.ndarray, width: int, height: int, w: float = 1.0):
    """CameraVertices whose corners lie at ``pixels`` (N, 2), y up from the image centre."""
    from wgshade.gpu.setup import CameraVertices

    sx, sy = pixels[:, 0] / (width / 2), pixels[:, 1] / (height / 2)
    n = len(pixels)
    return CameraVertices(sx * w, sy * w, np.full(n, w), np.ones(n), sx, sy, np.zeros((3, 6)))


def test_sure_back_faces_and_triangles_beyond_the_image_are_left_out():
    """With the corners free to move by 1/16 px, a back face 10 px long and 1 px high stays a
    back face: left out where back faces are culled. One 0.1 px high may turn: kept, as is
    every front face, and a back face that may be clipped (a corner outside the image, or
    beyond the far plane). A triangle 0.1 px beyond the last pixel centre is left out,
    0.03 px beyond or with a corner inside is kept: on every side of the image. Nothing is
    left out with a vertex behind the eye."""
    from wgshade.gpu.setup import may_be_drawn, outcodes

    size = 64
    last = size / 2 - 0.5  # the last pixel centre, from the image centre
    corners = np.array([[0, 0], [10, 0], [5, 1], [5, -1], [5, -0.1],
                        [last + 0.1, 0], [last + 5, 3], [last + 4, -2], [last + 0.03, 1], [last - 1, 2],
                        [size / 2 + 1, 0], [5, -3]])
    z = np.full(len(corners), 0.5)
    z[11] = 1.5  # beyond the far plane (w = 1)
    tris = np.array([[0, 1, 2],  # a front face
                     [0, 2, 1], [0, 1, 3],  # back faces 1 px high: sure
                     [0, 1, 4],  # 0.1 px high: may turn
                     [5, 7, 6], [8, 7, 6], [9, 7, 6],  # front faces beyond the right edge, or not quite
                     [0, 2, 10], [0, 1, 11]]).T  # sure back faces that may be clipped
    for quarter in range(4):  # turned about the image centre: beyond the top, left and bottom edges
        c, s_ = np.cos(quarter * np.pi / 2), np.sin(quarter * np.pi / 2)
        camera = _camera_of(corners @ np.array([[c, s_], [-s_, c]]), size, size)
        codes = outcodes(camera, z, size, size, 1 / 16)
        np.testing.assert_array_equal(codes != 0, [False] * 5 + [True] * 3 + [False] * 2 + [True] * 2)
        culled = may_be_drawn(camera, tris, size, size, 1 / 16, culled=True, codes=codes)
        np.testing.assert_array_equal(culled, [True, False, False, True, False, True, True, True, True])
        drawn = may_be_drawn(camera, tris, size, size, 1 / 16, culled=False, codes=codes)
        np.testing.assert_array_equal(drawn, [True, True, True, True, False, True, True, True, True])
    assert may_be_drawn(camera, tris[:, :4], size, size, 1 / 16, culled=False, codes=codes) is None  # all drawn
    assert outcodes(camera, z, size, size, np.inf) is None
    assert may_be_drawn(camera, tris, size, size, np.inf, culled=True, codes=None) is None
