"""Minimal reproducer: llvmpipe corrupts its heap at 128-bit vectors on an AVX-512 CPU.

    LP_NATIVE_VECTOR_WIDTH=128 python docs/repro/llvmpipe_128_avx512.py
        -> "malloc(): invalid size (unsorted)", exit 134 (Mesa 22.3.6, LLVM 15, AVX-512 host)
    LP_NATIVE_VECTOR_WIDTH=128 GALLIUM_OVERRIDE_CPU_CAPS=avx python docs/repro/llvmpipe_128_avx512.py
        -> "ok" (128-bit vectors without AVX-512 code)
    python docs/repro/llvmpipe_128_avx512.py
        -> "ok" (the default width)

Bare wgpu-py, no wgshade: wgshade's composed Gouraud shader for one point light (`wgshade
render --print-wgsl`, comments stripped) drawing the 18 triangles of a 3×3 grid, indexed, with
its two vertex buffers. It is fragile in the way a code-generation fault is: drawing the same
triangles non-indexed, or inlining `shade`, or dropping the `safe_normalize` of the vertex
normals, each makes the crash go away; disabling AVX-512 code generation removes it for every
variant tried, the bare meshes of tools/bare.py included. See docs/where-it-runs.md.
"""

import numpy as np
import wgpu

CODE = """
struct Frame {
    view_proj: mat4x4<f32>,
};
struct Material {
    base: vec3<f32>,
};
struct Surface {
    position: vec3<f32>,
    normal: vec3<f32>,
};
struct LightColours {
    diffuse: vec3<f32>,
};
struct PointLight {
    position: vec3<f32>,
};
@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> material: Material;
@group(0) @binding(1) var<uniform> point_lights: array<PointLight, 1>;
@group(1) @binding(1) var<uniform> light_colours: array<LightColours, 1>;
const ATT_MIN: f32 = 8.6736174e-19;
const LEN2_MIN: f32 = 1e-30;
fn safe_normalize(x: vec3<f32>) -> vec3<f32> {
    return x * inverseSqrt(max(dot(x, x), LEN2_MIN));
}
fn lambert(n: vec3<f32>, l: vec3<f32>) -> f32 {
    return max(dot(n, l), 0.0);
}
fn diffuse_term(n: vec3<f32>, l: vec3<f32>, c: LightColours) -> vec3<f32> {
    return c.diffuse * lambert(n, l);
}
fn light_terms(s: Surface, l: vec3<f32>, c: LightColours) -> vec3<f32> {
    return diffuse_term(s.normal, l, c);
}
fn point_light(L: PointLight, c: LightColours, s: Surface) -> vec3<f32> {
    let to_light = L.position - s.position;
    let l = safe_normalize(to_light);
    let t = light_terms(s, l, c);
    return t;
}
fn shade(P: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    var s: Surface;
    s.position = P;
    s.normal = n;
    var c = material.base;
    for (var i = 0u; i < 1u; i++) {
        c += point_light(point_lights[i], light_colours[i], s);
    }
    return c;
}
fn plane_at(plane: vec3<f32>, d: vec2<f32>) -> f32 {
    return plane.x + plane.y * d.x + plane.z * d.y;
}
fn plane_weights(q: vec2<f32>, anchor: vec2<f32>, w0: vec3<f32>, w1: vec3<f32>, w2: vec3<f32>) -> vec3<f32> {
    let d = q - anchor;
    let l = vec3<f32>(plane_at(w0, d), plane_at(w1, d), plane_at(w2, d));
    return l * (1.0 / (l.x + l.y + l.z));
}
fn mix3(b: vec3<f32>, a0: vec3<f32>, a1: vec3<f32>, a2: vec3<f32>) -> vec3<f32> {
    return b.x * a0 + b.y * a1 + b.z * a2;
}
struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(2) p1: vec3<f32>,
    @location(3) p2: vec3<f32>,
    @location(4) n0: vec3<f32>,
    @location(5) n1: vec3<f32>,
    @location(6) n2: vec3<f32>,
    @location(7) anchor: vec2<f32>,
    @location(8) w0: vec3<f32>,
    @location(9) w1: vec3<f32>,
    @location(10) w2: vec3<f32>,
}
struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) anchor: vec2<f32>,
    @location(1) @interpolate(flat) w0: vec3<f32>,
    @location(2) @interpolate(flat) w1: vec3<f32>,
    @location(3) @interpolate(flat) w2: vec3<f32>,
    @location(4) @interpolate(flat) c0: vec3<f32>,
    @location(5) @interpolate(flat) c1: vec3<f32>,
    @location(6) @interpolate(flat) c2: vec3<f32>,
}
@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(in.position, 1.0);
    out.anchor = in.anchor;
    out.w0 = in.w0;
    out.w1 = in.w1;
    out.w2 = in.w2;
    let n0 = safe_normalize(in.n0);
    let n1 = safe_normalize(in.n1);
    let n2 = safe_normalize(in.n2);
    out.c0 = shade(in.position, n0);
    out.c1 = shade(in.p1, n1);
    out.c2 = shade(in.p2, n2);
    return out;
}
@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let b = plane_weights(in.clip.xy, in.anchor, in.w0, in.w1, in.w2);
    return vec4<f32>(mix3(b, in.c0, in.c1, in.c2), 1.0);
}
"""

# wgshade's records for a 3×3 grid: record t < 18 is triangle t's first corner
INDICES = [[0, 1, 4], [1, 2, 5], [2, 18, 19], [3, 4, 7], [4, 5, 8], [5, 19, 20], [6, 7, 22], [7, 8, 23],
           [8, 20, 24], [9, 4, 3], [10, 5, 4], [11, 19, 5], [12, 7, 6], [13, 8, 7], [14, 20, 8],
           [15, 22, 21], [16, 23, 22], [17, 24, 23]]


def buffers():
    t = np.linspace(-1, 1, 4)
    grid = np.array([(x, y, 0.0) for y in t for x in t])  # vertex i*4+j
    a = np.array([i * 4 + j for i in range(3) for j in range(3)])
    faces = np.concatenate([np.stack([a, a + 1, a + 5], 1), np.stack([a, a + 5, a + 4], 1)])
    indices = np.array(INDICES, np.uint32)
    static = np.zeros((25, 18), np.float32)  # position, p1, p2, n0, n1, n2
    static[:18, :9] = grid[faces].reshape(18, 9)
    static[:18, 9:] = np.tile([0, 0, 1], 3 * 18).reshape(18, 9)
    for t_, (_, b, c) in enumerate(INDICES):  # the extra records carry only a position
        for r, v in ((b, faces[t_, 1]), (c, faces[t_, 2])):
            if r >= 18:
                static[r, :3] = grid[v]
    camera = np.zeros((25, 11), np.float32)  # anchor, w0, w1, w2: any values will do
    camera[:, 2] = 1.0
    return static, camera, indices


def main(size: int = 64) -> None:
    dev = wgpu.gpu.request_adapter_sync().request_device_sync()
    mod = dev.create_shader_module(code=CODE)

    def layout(entries):
        offsets = np.cumsum([0] + [4 * n for _, n in entries])
        return {"array_stride": int(offsets[-1]), "attributes": [
            {"format": f"float32x{n}", "offset": int(o), "shader_location": loc} for (loc, n), o in zip(entries, offsets)]}

    pipe = dev.create_render_pipeline(
        layout="auto",
        vertex={"module": mod, "entry_point": "vs_main", "buffers": [
            layout([(0, 3), (2, 3), (3, 3), (4, 3), (5, 3), (6, 3)]), layout([(7, 2), (8, 3), (9, 3), (10, 3)])]},
        primitive={"topology": "triangle-list"},
        fragment={"module": mod, "entry_point": "fs_main", "targets": [{"format": "rgba32float"}]})
    static, camera, indices = buffers()
    def uniform(*values):
        return {"buffer": dev.create_buffer_with_data(data=np.array(values, np.float32), usage="UNIFORM")}

    vp = np.diag([0.9, 0.9, 1.0, 1.0]).ravel()
    groups = [dev.create_bind_group(layout=pipe.get_bind_group_layout(g), entries=[
        {"binding": 0, "resource": uniform(*first)}, {"binding": 1, "resource": uniform(*second)}])
        for g, first, second in ((0, vp, (2, 2, 3, 0)), (1, (0.2, 0.2, 0.2, 0), (0.8, 0.8, 0.8, 0)))]
    tex = dev.create_texture(size=(size, size, 1), format="rgba32float", usage="RENDER_ATTACHMENT|COPY_SRC")
    enc = dev.create_command_encoder()
    rp = enc.begin_render_pass(color_attachments=[{"view": tex.create_view(), "load_op": "clear",
                                                   "store_op": "store", "clear_value": (0, 0, 0, 0)}])
    rp.set_pipeline(pipe)
    rp.set_bind_group(0, groups[0])
    rp.set_bind_group(1, groups[1])
    rp.set_vertex_buffer(0, dev.create_buffer_with_data(data=static, usage="VERTEX"))
    rp.set_vertex_buffer(1, dev.create_buffer_with_data(data=camera, usage="VERTEX"))
    rp.set_index_buffer(dev.create_buffer_with_data(data=indices, usage="INDEX"), "uint32")
    rp.draw_indexed(indices.size)
    rp.end()
    dev.queue.submit([enc.finish()])
    image = dev.queue.read_texture({"texture": tex}, {"bytes_per_row": 16 * size, "rows_per_image": size},
                                   (size, size, 1))
    print("ok", float(np.frombuffer(image, np.float32)[3::4].mean()))


if __name__ == "__main__":
    main()
