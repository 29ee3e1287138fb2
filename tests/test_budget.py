"""The comparison can fail: deliberate shader defects exceed the derived budget; coverage
of shared edges has no gaps and no double coverage; lavapipe's interpolation follows the
budget's model."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import wgpu
from helpers import L, O, scene, shiny

import wgshade
from wgshade.reference.budget import pow_rel_err, raster_budget
from wgshade.reference.raster import raster_reference
from wgshade.shading.compose import builtin_shader_dir
from wgshade.verify.compare import compare_images

# (file, exact text, replacement[, shininess]): each a small, plausible shader bug. A whole
# shininess takes pow_whole, any other pow (lighting.wgsl's specular_power).
DEFECTS = [
    ("lighting.wgsl", "return 2.0 * dot(n, l) * n - l;", "return 2.0 * dot(n, l) * n - 1.0001 * l;"),
    ("lighting.wgsl", "return pow(x, f);", "return pow(x, f * 1.001);", 30.5),
    ("lighting.wgsl", "            y = y * b;", "            y = y * b * 1.0001;"),
    ("lighting.wgsl", "return max(dot(n, l), 0.0);", "return max(dot(n, l), 0.0) * 1.0001;"),
    ("lighting.wgsl", "return 1.0 / max(a.x + a.y * d + a.z * d * d, ATT_MIN);",
     "return 1.0 / max(a.x + a.y * d + a.z * d * d + 1e-4, ATT_MIN);"),
    ("fragment_lit.wgsl", "var n = safe_normalize(plane3_at(v.n_value, v.n_ddx, v.n_ddy, d));",
     "var n = plane3_at(v.n_value, v.n_ddx, v.n_ddy, d) * r;"),
    ("interpolate.wgsl", "return plane.x + plane.y * d.x + plane.z * d.y;",
     "return plane.x + plane.y * d.x * 1.001 + plane.z * d.y;"),
    ("interpolate.wgsl", "return value + ddx * d.x + ddy * d.y;", "return value + ddx * d.x + ddy * d.y * 1.001;"),
    ("fragment_lit.wgsl", "let d = in.clip.xy - v.anchor;", "let d = in.clip.xy - v.anchor + vec2<f32>(0.001, 0.0);"),
    ("lights.wgsl", "var c = material.base;", "var c = material.base * 1.0001;"),
]


@pytest.mark.parametrize("defect", DEFECTS, ids=lambda d: d[2][:40])
def test_budget_catches_small_shader_defects(renderer, tmp_path, defect):
    name, old, new, *shininess = defect
    for f in builtin_shader_dir().glob("*.wgsl"):
        shutil.copy(f, tmp_path)
    text = (tmp_path / name).read_text()
    assert old in text
    (tmp_path / name).write_text(text.replace(old, new))
    broken = wgshade.Renderer(shader_dir=tmp_path)
    s = wgshade.validate_scene(scene(
        [O(shape="sphere", segments=16, scale=1.2, material=shiny(*shininess or [30]))],
        [L(type="point", position=(1, 2, 2), attenuation=(1, 0.1, 0.05))], size=64))
    res = raster_reference(s)
    budget = raster_budget(s, res.meshes, res.fragments)
    good = compare_images(renderer.render(s), res.image, budget, res.fragments.dont_care)
    bad = compare_images(broken.render(s), res.image, budget, res.fragments.dont_care)
    assert good.ok, good.summary()
    assert bad.over_budget > 0, bad.summary()


def test_budget_is_tight_enough_to_matter(renderer):
    """The budget is a few times the observed error, not orders of magnitude above it."""
    s = wgshade.validate_scene(scene([O(shape="sphere", segments=24, material=shiny(16))],
                                     [L(type="point", position=(1, 2, 3))], size=96))
    res = raster_reference(s)
    budget = raster_budget(s, res.meshes, res.fragments)
    c = compare_images(renderer.render(s), res.image, budget, res.fragments.dont_care)
    assert c.ok and c.max_budget_ratio > 0.02, c.summary()
    care = ~res.fragments.dont_care & res.fragments.covered
    assert np.median(budget[care]) < 1e-4


def test_pow_error_bound_grows_with_shininess():
    x = np.array([0.99])
    assert pow_rel_err(x, 0.0)[0] == 0
    assert pow_rel_err(x, 1000.0)[0] > 10 * pow_rel_err(x, 10.0)[0]


def _count_fragments(renderer, positions, faces, size):
    """Fragments per pixel of a triangle soup, counted with a storage-buffer atomic."""
    device = renderer.device
    code = f"""
@group(0) @binding(0) var<storage, read_write> counts: array<atomic<u32>>;
@vertex fn vs(@location(0) p: vec3<f32>) -> @builtin(position) vec4<f32> {{ return vec4<f32>(p.xy, 0.5, 1.0); }}
@fragment fn fs(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {{
    atomicAdd(&counts[u32(pos.y) * {size}u + u32(pos.x)], 1u);
    return vec4<f32>(1.0);
}}"""
    module = device.create_shader_module(code=code)
    pipe = device.create_render_pipeline(
        layout="auto",
        vertex={"module": module, "entry_point": "vs",
                "buffers": [{"array_stride": 12,
                             "attributes": [{"format": "float32x3", "offset": 0, "shader_location": 0}]}]},
        primitive={"topology": "triangle-list", "cull_mode": "none"},
        fragment={"module": module, "entry_point": "fs", "targets": [{"format": "rgba8unorm"}]})
    counts = device.create_buffer(size=4 * size * size, usage=wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_SRC)
    tex = device.create_texture(size=(size, size, 1), format="rgba8unorm", usage=wgpu.TextureUsage.RENDER_ATTACHMENT)
    vb = device.create_buffer_with_data(data=positions.astype(np.float32), usage=wgpu.BufferUsage.VERTEX)
    ib = device.create_buffer_with_data(data=faces.astype(np.uint32), usage=wgpu.BufferUsage.INDEX)
    group = device.create_bind_group(layout=pipe.get_bind_group_layout(0),
                                     entries=[{"binding": 0, "resource": {"buffer": counts}}])
    enc = device.create_command_encoder()
    rp = enc.begin_render_pass(color_attachments=[{"view": tex.create_view(), "load_op": "clear", "store_op": "store",
                                                   "clear_value": (0, 0, 0, 0)}])
    rp.set_pipeline(pipe)
    rp.set_bind_group(0, group)
    rp.set_vertex_buffer(0, vb)
    rp.set_index_buffer(ib, "uint32")
    rp.draw_indexed(faces.size)
    rp.end()
    device.queue.submit([enc.finish()])
    return np.frombuffer(device.queue.read_buffer(counts), np.uint32).reshape(size, size)


def test_shared_edges_no_gaps_no_double_coverage(renderer):
    """A fan and a jittered grid covering the whole viewport: every pixel exactly once,
    including centres that lie exactly on shared edges."""
    size = 64
    rng = np.random.default_rng(5)
    n = 9
    t = np.linspace(-1.0, 1.0, n)
    x, y = np.meshgrid(t, t)
    inner = (np.abs(x) < 1) & (np.abs(y) < 1)
    x = np.where(inner, x + rng.uniform(-0.05, 0.05, x.shape), x)
    y = np.where(inner, y + rng.uniform(-0.05, 0.05, y.shape), y)
    x[4, 4], y[4, 4] = 1.0 / size, -1.0 / size  # a vertex exactly on a pixel centre
    positions = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    faces = np.concatenate([np.column_stack([a, a + 1, a + n + 1]), np.column_stack([a, a + n + 1, a + n])])
    counts = _count_fragments(renderer, positions, faces, size)
    assert (counts == 1).all(), np.argwhere(counts != 1)[:10]


PROBES = {  # the interpolated normal itself, in place of the colour
    "phong": ("fragment_lit.wgsl", "return vec4<f32>(shade(P, n), 1.0);",
              "// #if affine\n    return vec4<f32>(plane3_at(v.n_value, v.n_ddx, v.n_ddy, d), 1.0);\n// #else\n"
              "    return vec4<f32>(plane3_at(v.n_value, v.n_ddx, v.n_ddy, d) * r, 1.0);\n// #endif"),
    "gouraud": ("vertex_lit.wgsl", "v.c0 = shade(in.position, n0);\n    v.c1 = shade(in.p1, n1);\n"
                "    v.c2 = shade(in.p2, n2);", "v.c0 = in.n0;\n    v.c1 = in.n1;\n    v.c2 = in.n2;"),
}


@pytest.mark.parametrize("shading", ["phong", "gouraud"])
@pytest.mark.parametrize("interpolation", ["perspective", "screen"])
def test_interpolation_follows_the_budgets_model(renderer, tmp_path, shading, interpolation):
    """The interpolated normal the fragment stage sees (the host's anchored planes: Phong's
    attribute planes over the weights' sum, Gouraud's weights mixing vertex values) is within
    the budget's bound of the exact barycentric mix, on a sphere with slivers at its
    silhouette, at 160² and 512²; and the bound is not slack by orders of magnitude, so the
    test would notice a model that stopped describing the shader."""
    from wgshade.reference.budget import attribute_err, interp_err

    for f in builtin_shader_dir().glob("*.wgsl"):
        shutil.copy(f, tmp_path)
    name, line, probe_line = PROBES[shading]
    text = (tmp_path / name).read_text()
    assert line in text
    (tmp_path / name).write_text(text.replace(line, probe_line))
    probe = wgshade.Renderer(shader_dir=tmp_path)
    affine = interpolation == "screen"
    model = (lambda *a: attribute_err(*a, affine=affine)) if shading == "phong" else interp_err
    worst = 0.0
    for size in (160, 512):
        s = wgshade.validate_scene(scene([O(shape="sphere", segments=32, shading=shading, interpolation=interpolation)],
                                         [L(position=(1, 2, 3))], size=size))
        gpu = probe.render(s)[..., :3].astype(np.float64)
        res = raster_reference(s)
        fr, mesh = res.fragments, res.meshes[0]
        care = fr.covered & ~fr.dont_care
        rows, cols = np.nonzero(care)
        nv = mesh.normals.astype(np.float64)[mesh.faces[fr.tri[care]]]
        exact = np.einsum("ni,nic->nc", fr.bary[care], nv)
        err = np.abs(gpu[care] - exact)
        xy = np.stack([cols + 0.5, rows + 0.5], axis=1)
        frag = {k: getattr(fr, k)[care] for k in ("plane", "plane_grad", "clip_w", "linear", "anchor")}
        bound = model(nv, frag, xy)
        assert (err <= bound).all(), (err / bound).max()
        # the per-triangle slopes (frag["tri"], as raster_budget passes it) give the same bound
        assert np.array_equal(model(nv, {**frag, "tri": fr.tri[care]}, xy), bound)
        worst = max(worst, float((err / bound).max()))
    assert worst > 0.1, worst  # observed 0.32–0.61
