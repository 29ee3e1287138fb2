"""The float64 reference: analytic closed forms, raster against analytic, the lighting functions."""

from __future__ import annotations

import numpy as np
from helpers import L, M, O, scene

import wgshade
from wgshade.reference import lighting as ref


def test_analytic_plane_closed_form():
    """Orthographic camera, plane facing it, directional light: every pixel is
    ρe + ρa·Ia_g + ρd·Id·cos θ + ρs·Is·max(r·v, 0)^f exactly."""
    d = np.array([0.0, -0.6, -0.8])
    light = L(type="directional", direction=tuple(d), diffuse=(0.9, 0.7, 0.5), specular=(0.5, 0.5, 0.5))
    mat = M(emission=(0.01, 0.02, 0.03), specular=(1, 1, 1), shininess=3.0)
    s = scene([O(shape="plane", scale=3.0, material=mat)], [light], size=16,
              camera=wgshade.Camera(projection="orthographic", height=2.0),
              lighting=wgshade.Lighting(viewer="infinite"))
    img = wgshade.reference(s, mode="analytic")
    l = -d  # unit already
    n = np.array([0.0, 0.0, 1.0])
    r = 2 * (n @ l) * n - l
    expected = (np.array([0.01, 0.02, 0.03]) + 0.2 * 0.2 + 0.8 * np.array([0.9, 0.7, 0.5]) * (n @ l)
                + 0.5 * max(r @ np.array([0, 0, 1.0]), 0) ** 3.0)
    assert np.allclose(img[..., :3], expected, rtol=1e-14, atol=0)
    assert (img[..., 3] == 1).all()


def test_analytic_sphere_matches_fine_tessellation():
    """The raster reference of an ellipsoid converges to the analytic one as segments grow."""
    base = dict(lights=[L(type="point", position=(2, 2, 3))], size=48)
    errs = []
    for seg in (16, 64):
        s = scene([O(shape="sphere", segments=seg, scale=(1, 0.6, 0.8), rotate=(10, 20, 30))], **base)
        a, r = wgshade.reference(s, mode="analytic"), wgshade.reference(s, mode="raster")
        both = (a[..., 3] == 1) & (r[..., 3] == 1)
        errs.append(np.abs(a - r)[both].max())
    assert errs[1] < errs[0] / 4


def test_analytic_sphere_silhouette_and_normals():
    """Unit sphere under an orthographic camera: covered pixels are those with x² + y² < 1,
    and the emission-free, ambient-free diffuse under a light along +z equals n_z = √(1 − x² − y²)."""
    size = 32
    s = scene([O(shape="sphere", material=M(ambient=(0, 0, 0), diffuse=(1, 1, 1)))],
              [L(type="directional", direction=(0, 0, -1))], size=size,
              camera=wgshade.Camera(projection="orthographic", height=2.0),
              lighting=wgshade.Lighting(global_ambient=(0, 0, 0)))
    img = wgshade.reference(s, mode="analytic")
    c = (2 * np.arange(size) + 1) / size - 1
    x, y = np.meshgrid(c, -c)
    rr = x * x + y * y
    assert np.array_equal(img[..., 3] == 1, rr <= 1)
    assert np.allclose(img[..., 0][rr <= 1], np.sqrt(1 - rr[rr <= 1]), atol=1e-12)


def test_pow_guarded_follows_the_contract():
    x = np.array([0.0, -0.5, 0.25, 1.0])
    assert ref.pow_guarded(x, 0.0).tolist() == [1.0, 1.0, 1.0, 1.0]  # x^0 = 1, 0^0 included
    assert ref.pow_guarded(x, 2.0).tolist() == [0.0, 0.0, 0.0625, 1.0]


def test_safe_normalize_of_zero_is_zero_not_nan():
    out = ref.safe_normalize(np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 4.0]]))
    assert np.isfinite(out).all() and out[0].tolist() == [0, 0, 0] and np.allclose(out[1], [0.6, 0, 0.8])


def test_reflect_and_specular_guard():
    n = np.array([[0.0, 0.0, 1.0]])
    l = np.array([[0.6, 0.0, 0.8]])
    assert np.allclose(ref.reflect_dir(n, l), [[-0.6, 0.0, 0.8]])
    m = M(specular=(1, 1, 1), shininess=1.0)
    c = ref.light_colours(m, L(position=(0, 0, 1)))
    behind = ref.specular_term(m, "phong", n, -l, np.array([[0.6, 0.0, -0.8]]), c)
    assert (behind == 0).all()  # n·l < 0: no specular, even where r·v > 0


def test_attenuation_and_spot():
    assert ref.attenuation(np.array([1.0, 0.5, 0.25]), np.array([2.0]))[0] == 1.0 / (1 + 1 + 1)
    axis = np.array([0.0, 0.0, -1.0])
    inside = np.array([[0.0, 0.0, 1.0]])  # the light is straight above: cos ψ = 1
    assert ref.spot_factor(inside, axis, np.cos(np.radians(30)), 5.0)[0] == 1.0
    outside = np.array([[np.sin(np.radians(40)), 0.0, np.cos(np.radians(40))]])
    assert ref.spot_factor(outside, axis, np.cos(np.radians(30)), 5.0)[0] == 0.0


def test_analytic_torus_closed_form():
    """Torus about z seen from +z by an orthographic camera, lit along −z: covered pixels are
    those with R − r < ρ < R + r, and the diffuse is n_z = √(1 − ((ρ − R)/r)²)."""
    R, r, size = 1.0, 0.4, 48
    s = scene([O(shape="torus", major=R, minor=r, material=M(ambient=(0, 0, 0), diffuse=(1, 1, 1)))],
              [L(type="directional", direction=(0, 0, -1))], size=size,
              camera=wgshade.Camera(projection="orthographic", height=3.0),
              lighting=wgshade.Lighting(global_ambient=(0, 0, 0)))
    img = wgshade.reference(s, mode="analytic")
    c = ((2 * np.arange(size) + 1) / size - 1) * 1.5
    x, y = np.meshgrid(c, -c)
    rho = np.hypot(x, y)
    inside = np.abs(rho - R) < r
    assert np.array_equal(img[..., 3] == 1, inside)
    expected = np.sqrt(1 - ((rho[inside] - R) / r) ** 2)
    assert np.allclose(img[..., 0][inside], expected, atol=1e-9)


def test_analytic_torus_converges_with_tessellation():
    base = dict(lights=[L(position=(2, 2, 3))], size=64)
    errs = []
    for seg in ([24, 12], [96, 48]):
        s = scene([O(shape="torus", segments=seg, rotate=(60, 0, 0))], **base)
        a, r = wgshade.reference(s, mode="analytic"), wgshade.reference(s, mode="raster")
        both = (a[..., 3] == 1) & (r[..., 3] == 1)
        errs.append(np.median(np.abs(a - r)[both]))
    assert errs[1] < errs[0] / 8  # second order: 4× the segments, ~16× less error


def _clips(s):
    from wgshade.geometry.camera import render_space, view_projection
    from wgshade.geometry.objects import object_meshes

    s = render_space(wgshade.validate_scene(s))
    vp = view_projection(s.camera, s.render.width, s.render.height)
    meshes = object_meshes(s)
    clips = [np.c_[m.positions.astype(np.float64), np.ones(len(m.positions))] @ vp.T for m in meshes]
    faces = [m.faces.astype(np.int64) for m in meshes]
    return clips, faces, [o.interpolation == "screen" and o.shading != "flat" for o in s.objects]


def test_the_rasterizer_gives_the_same_fragments_in_any_chunking():
    """Bit for bit, however the (triangle, pixel) pairs are split: the depth test's ties, the
    z-fighting marks across objects and a plane bigger than a chunk split into row bands."""
    import dataclasses

    from wgshade.reference.raster import rasterize

    s = scene([O(shape="plane", scale=3.0), O(shape="sphere", segments=24, shading="phong"),
               O(shape="plane", translate=(0, 0, 2.0 ** -20), rotate=(0, 0, 30), shading="gouraud")],
              [L(type="point", position=(1, 2, 3))], size=64)
    clips, faces, lin = _clips(s)
    whole = rasterize(clips, faces, lin, 64, 64, pairs_per_chunk=1 << 30)
    assert whole.dont_care.sum() > 100 and whole.covered.sum() > 2000
    for limit in (1, 50, 4096):
        part = rasterize(clips, faces, lin, 64, 64, pairs_per_chunk=limit)
        for f in dataclasses.fields(whole):
            assert np.array_equal(getattr(part, f.name), getattr(whole, f.name)), (limit, f.name)


def test_the_rasterizer_works_in_bounded_memory():
    """200 000 small triangles at 256²: all their (triangle, pixel) pairs at once took 1.06 GB
    (tracemalloc's peak); in chunks the peak is 0.13 GB (2^15 or 2^18 pairs alike)."""
    import tracemalloc

    from wgshade.reference.raster import rasterize

    s = scene([O(shape="sphere", segments=320)], [L(type="point", position=(1, 2, 3))], size=256)
    clips, faces, lin = _clips(s)
    assert sum(len(f) for f in faces) > 200_000
    tracemalloc.start()
    try:
        frags = rasterize(clips, faces, lin, 256, 256)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert frags.covered.sum() > 10_000
    assert peak < 250e6, peak  # 0.13 GB measured; all pairs at once: 1.06 GB


def test_the_reference_mirrors_the_wgsl_function_by_function():
    """reference/lighting.py claims to mirror wgsl/lighting.wgsl and wgsl/lights.wgsl one to
    one, same names, same order: every WGSL fn has its def, in the same order (a fn defined
    once per lighting model, under `#if ... model_X`, is `NAME_X` there); the reference's own helpers
    (e.g. the colour products the host forms) may sit between them."""
    import ast
    import re

    from wgshade.reference import lighting
    from wgshade.shading.compose import read_sources

    wgsl = []
    for name in ("lighting.wgsl", "lights.wgsl"):
        model = None
        for line in read_sources()[name].splitlines():
            m = re.match(r"\s*//\s*#if\b.*\bmodel_(\w+)", line)
            if m:
                model = m.group(1)
            elif re.match(r"\s*//\s*#endif", line):
                model = None
            f = re.match(r"fn (\w+)\(", line)
            if f:
                wgsl.append((f.group(1), model))
    names = [n for n, _ in wgsl]
    wgsl = [f"{n}_{model}" if names.count(n) > 1 else n for n, model in wgsl]  # one fn per model
    tree = ast.parse(open(lighting.__file__, encoding="utf-8").read())
    defs = [node.name for node in tree.body if isinstance(node, ast.FunctionDef)]
    assert len(wgsl) >= 15 and len(set(wgsl)) == len(wgsl)
    missing = [n for n in wgsl if n not in defs]
    assert not missing, f"WGSL functions without a reference mirror: {missing}"
    assert [d for d in defs if d in wgsl] == wgsl  # the same order


def test_the_rows_spans_keep_every_pair_inside_or_in_the_band():
    """The rasterizer visits, of each triangle's box, only the columns of each row where every
    lambda'_i may exceed −reach_i (raster._spans). On random triangles, slivers, edges within
    1e-9 of horizontal, triangles far larger than the image and triangles crossing the eye
    plane, the pairs inside or in the don't-care band are the same as over the whole boxes,
    and most of the others are gone."""
    from wgshade.reference.raster import _boxes, _pair_values, _spans, _triangles

    rng = np.random.default_rng(8)
    n = 400
    clip = rng.uniform(-1.3, 1.3, (n, 3, 4))
    clip[..., 3] = rng.uniform(0.5, 3.0, (n, 3))
    clip[..., 2] = rng.uniform(0.1, 0.9, (n, 3)) * clip[..., 3]
    sliver = rng.random(n) < 0.25
    clip[sliver, 2] = 0.5 * (clip[sliver, 0] + clip[sliver, 1]) + 1e-4 * rng.normal(size=(sliver.sum(), 4))
    flat_edge = rng.random(n) < 0.25  # vertices 0 and 1 at the same NDC y, within 1e-9
    ndc_y = clip[flat_edge, 0, 1] / clip[flat_edge, 0, 3]
    clip[flat_edge, 1, 1] = ndc_y * clip[flat_edge, 1, 3] * (1 + 1e-9 * rng.normal(size=flat_edge.sum()))
    big = rng.random(n) < 0.1  # reaching far past the image on every side
    clip[big, :, :2] *= 12.0
    clip[rng.random(n) < 0.1, 0, 3] = -0.7  # across the eye plane
    t, _ = _triangles(clip, 64, 48)
    boxes = _boxes(clip, 64, 48, 1 << 30)

    def kept(b, spans=True):
        v = _pair_values(t, b, 64, 48, spans=spans)
        sel = v.inside | v.band
        return set(zip(v.tri[sel].tolist(), v.pix[sel].tolist(), strict=True)), len(v.tri)

    whole, n_whole = kept(boxes, spans=False)
    spans, n_spans = kept(boxes)
    assert kept(_spans(t, boxes, 64, 48), spans=False) == (spans, n_spans)
    assert spans == whole and len(whole) > 20_000
    assert n_spans < 0.7 * n_whole, (n_spans, n_whole)


def test_the_reference_derives_the_anchors_the_set_up_uses():
    """Both sides need where a triangle's planes are anchored; each derives it, and the two
    agree bit for bit: random triangles, some crossing the eye plane, some far off the image,
    one at infinity, at odd and even sizes."""
    from wgshade.gpu.setup import anchors
    from wgshade.reference.raster import anchor_pixels

    rng = np.random.default_rng(7)
    clip = rng.normal(size=(5000, 3, 4)) * np.array([3.0, 3.0, 1.0, 1.0])
    clip[:, :, 3] = np.abs(clip[:, :, 3]) + 0.05
    clip[::7, 0, 3] *= -1.0  # a vertex behind the eye
    clip[::11, 1, 3] = 0.0  # one on the eye plane
    clip[3, 0, :] = [np.inf, 1.0, 0.5, 1.0]  # at infinity
    clip[::13] *= 1e6  # far off the image
    for width, height in ((64, 48), (1, 1), (1025, 333)):
        np.testing.assert_array_equal(anchor_pixels(clip, width, height), anchors(clip, width, height))


def test_the_budget_derives_which_interpolation_is_affine_as_the_shader_path_does():
    from wgshade.reference.budget import affine
    from wgshade.shading.features import affine_interpolation

    for projection in ("perspective", "orthographic"):
        for interpolation in ("perspective", "screen"):
            s = wgshade.validate_scene(scene([O(shape="sphere", interpolation=interpolation)], [L(position=(1, 1, 3))],
                                             camera=wgshade.Camera(projection=projection)))
            assert affine(s.objects[0], s) == affine_interpolation(s.objects[0], s)
