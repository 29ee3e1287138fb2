"""The 1e-5·(1 + |ref|) goal on a scene, and why wgshade interpolates with its own set-up.

    python tools/goal_analysis.py [SCENE]      # default docs/shapes.toml

1. The render: compared channels, how many miss the goal, the largest error / goal.
2. The raw interpolated normal of every Phong or Gouraud object, against the exact float64
   barycentric mix of the raster reference, two ways: lavapipe's own interpolation (a bare
   pipeline with an @interpolate(perspective) varying: plane equations anchored at the
   framebuffer origin) and wgshade's (the shipped Phong shader with the fragment returning
   the normal's anchored plane divided by the weights' sum). See docs/error-budget.md.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile

import numpy as np

HARDWARE = """
struct Frame { view_proj: mat4x4<f32> };
@group(0) @binding(0) var<uniform> frame: Frame;
struct Out { @builtin(position) clip: vec4<f32>, @location(0) @interpolate(perspective) normal: vec3<f32> };
@vertex fn vs_main(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> Out {
    var o: Out;
    o.clip = frame.view_proj * vec4<f32>(p, 1.0);
    o.normal = n;
    return o;
}
@fragment fn fs_main(i: Out) -> @location(0) vec4<f32> { return vec4<f32>(i.normal, 1.0); }
"""


def hardware_normals(device, mesh, vp: np.ndarray, width: int, height: int) -> np.ndarray:
    """(H, W, 4) float64: ``mesh``'s vertex normals interpolated by the rasterizer."""
    import wgpu

    module = device.create_shader_module(code=HARDWARE)
    vertices = device.create_buffer_with_data(
        data=np.c_[mesh.positions, mesh.normals].astype(np.float32), usage=wgpu.BufferUsage.VERTEX)
    indices = device.create_buffer_with_data(data=mesh.faces.astype(np.uint32).ravel(), usage=wgpu.BufferUsage.INDEX)
    uniform = device.create_buffer_with_data(data=np.ascontiguousarray(vp.T, np.float32), usage=wgpu.BufferUsage.UNIFORM)
    layout = device.create_bind_group_layout(entries=[
        {"binding": 0, "visibility": wgpu.ShaderStage.VERTEX, "buffer": {"type": "uniform"}}])
    group = device.create_bind_group(layout=layout, entries=[{"binding": 0, "resource": {"buffer": uniform}}])
    f3 = wgpu.VertexFormat.float32x3
    pipeline = device.create_render_pipeline(
        layout=device.create_pipeline_layout(bind_group_layouts=[layout]),
        vertex={"module": module, "entry_point": "vs_main", "buffers": [{"array_stride": 24, "attributes": [
            {"format": f3, "offset": 0, "shader_location": 0}, {"format": f3, "offset": 12, "shader_location": 1}]}]},
        primitive={"topology": "triangle-list", "cull_mode": "none"},
        depth_stencil={"format": "depth32float", "depth_write_enabled": True, "depth_compare": "less"},
        fragment={"module": module, "entry_point": "fs_main", "targets": [{"format": "rgba32float"}]})
    colour = device.create_texture(size=(width, height, 1), format="rgba32float",
                                   usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
    depth = device.create_texture(size=(width, height, 1), format="depth32float",
                                  usage=wgpu.TextureUsage.RENDER_ATTACHMENT)
    encoder = device.create_command_encoder()
    rp = encoder.begin_render_pass(
        color_attachments=[{"view": colour.create_view(), "load_op": "clear", "store_op": "store",
                            "clear_value": (0, 0, 0, 0)}],
        depth_stencil_attachment={"view": depth.create_view(), "depth_load_op": "clear", "depth_store_op": "store",
                                  "depth_clear_value": 1.0})
    rp.set_pipeline(pipeline)
    rp.set_bind_group(0, group)
    rp.set_vertex_buffer(0, vertices)
    rp.set_index_buffer(indices, wgpu.IndexFormat.uint32)
    rp.draw_indexed(mesh.faces.size)
    rp.end()
    device.queue.submit([encoder.finish()])
    raw = device.queue.read_texture({"texture": colour}, {"bytes_per_row": 16 * width, "rows_per_image": height},
                                    (width, height, 1))
    return np.frombuffer(raw, np.float32).reshape(height, width, 4).astype(np.float64)


def wgshade_normals(scene, folder: str) -> np.ndarray:
    """(H, W, 4) float64: the scene drawn Phong with the fragment returning the mixed normal."""
    import dataclasses

    import wgshade
    from wgshade.shading.compose import builtin_shader_dir

    for f in builtin_shader_dir().glob("*.wgsl"):
        shutil.copy(f, folder)
    path = os.path.join(folder, "fragment_lit.wgsl")
    text = open(path, encoding="utf-8").read()
    line = "return vec4<f32>(shade(P, n), 1.0);"
    assert line in text
    with open(path, "w", encoding="utf-8") as f:
        f.write(text.replace(line, "// #if constant_normals\n    return vec4<f32>(v.normal, 1.0);\n// #else\n"
                                   "// #if affine\n"
                                   "    return vec4<f32>(plane3_at(v.n_value, v.n_ddx, v.n_ddy, d), 1.0);\n"
                                   "// #else\n    return vec4<f32>(plane3_at(v.n_value, v.n_ddx, v.n_ddy, d) * r, 1.0);\n"
                                   "// #endif\n// #endif"))
    probe = dataclasses.replace(scene, objects=[dataclasses.replace(o, shading="phong") for o in scene.objects])
    return wgshade.Renderer(shader_dir=folder).render(probe).astype(np.float64)


def main() -> int:
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    import wgshade
    from wgshade.geometry.camera import render_space, view_projection
    from wgshade.geometry.objects import has_constant_normals
    from wgshade.reference.raster import raster_reference
    from wgshade.verify.compare import GOAL

    path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "docs", "shapes.toml")
    s = wgshade.validate_scene(wgshade.load_scene(path))
    renderer = wgshade.Renderer()
    gpu = renderer.render(s)
    res = raster_reference(s)
    fr = res.fragments
    both = (~fr.dont_care & (res.image[..., 3] == 1) & (gpu[..., 3] == 1))[..., None].repeat(3, axis=2)
    ratio = np.abs(gpu[..., :3] - res.image[..., :3]) / (GOAL * (1 + np.abs(res.image[..., :3])))
    print(f"{path}: {int(both.sum())} compared channels, {int((both & (ratio > 1)).sum())} over the goal, "
          f"largest error {float(ratio[both].max()):.2f} × goal")

    shifted = render_space(s)
    w, h = s.render.width, s.render.height
    vp = view_projection(shifted.camera, w, h)
    curved = [k for k, o in enumerate(s.objects) if o.shading != "flat" and not has_constant_normals(o)]
    if not curved:
        print("no object with interpolated normals")
        return 0
    with tempfile.TemporaryDirectory() as folder:
        own = wgshade_normals(s, folder)
    print("raw interpolated normal against the exact barycentric mix (max over components):")
    for name, image_of in (("lavapipe's interpolation", lambda k: hardware_normals(
                                renderer.device, res.meshes[k], vp, w, h)),
                           ("wgshade's anchored set-up", lambda k: own)):
        errs = []
        for k in curved:
            img = image_of(k)
            mesh = res.meshes[k]
            # alone, an object hides nothing behind it; compare where it is the reference's winner
            care = (fr.obj == k) & fr.covered & ~fr.dont_care & (img[..., 3] == 1)
            exact = np.einsum("ni,nic->nc", fr.bary[care], mesh.normals.astype(np.float64)[mesh.faces[fr.tri[care]]])
            errs.append(np.abs(img[care][:, :3] - exact).max(axis=1))
        e = np.concatenate(errs)
        print(f"  {name}: {e.size} pixels, max {e.max():.2g}, 99.9th percentile {np.quantile(e, 0.999):.2g}, "
              f"{int((e > 1e-5).sum())} over 1e-5")
    return 0


if __name__ == "__main__":
    sys.exit(main())
