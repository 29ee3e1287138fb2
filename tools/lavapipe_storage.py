"""Can the fragments write the frame straight into memory the host maps, and skip the copy
out of the target? Bare wgpu-py, a full-view triangle whose fragment shader computes a
colour from its position:

    python tools/lavapipe_storage.py [SIZE ...] [--rounds N] [--triangles]

- into an rgba32float target, copied into a mapped buffer (`copy_texture_to_buffer`), as
  wgshade draws;
- into a storage buffer that is itself mapped for reading (wgpu-native's
  `mappable-primary-buffers`, which lavapipe has), beside an 8-bit target nothing is
  written to (a pass needs one): no copy on the device at all.

And what a triangle's flat data costs read the other way (`--triangles`): the 64-segment
sphere of tools/bench.py, back faces culled, with 24 floats per triangle that each fragment
evaluates as two planes and divides:

- passed flat from the provoking vertex, as wgshade passes its interpolation planes;
- loaded from a storage buffer by `@builtin(primitive_index)` (lavapipe has the feature), so
  that no vertex carries them.

Each pair makes the same image (checked), then is timed in alternating blocks, each frame
read into a new array. Only a pass with no depth test could write its frame the second way
(two fragments of one pixel would race); docs/performance-log.md reads the figures.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np
import wgpu

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bare  # noqa: E402  (tools/bare.py)
import bench  # noqa: E402  (tools/bench.py)

VERTEX = """
@vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let p = array<vec2<f32>, 3>(vec2(-1.0, -1.0), vec2(3.0, -1.0), vec2(-1.0, 3.0));
    return vec4<f32>(p[i], 0.5, 1.0);
}
fn colour(q: vec4<f32>) -> vec4<f32> {
    let c = sin(q.x * 0.01) * cos(q.y * 0.013);
    return vec4<f32>(c, c * 0.5, 1.0 - c, 1.0);
}
"""


def ways(size: int) -> dict:
    """The two ways, each a callable returning the (size, size, 4) frame it drew."""
    dev = wgpu.gpu.request_adapter_sync(power_preference="high-performance").request_device_sync(
        required_features=["mappable-primary-buffers"])
    row = -(-16 * size // 256) * 256
    target = dev.create_texture(size=(size, size, 1), format="rgba32float",
                                usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
    readback = dev.create_buffer(size=row * size, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)
    module = dev.create_shader_module(code=VERTEX + "@fragment fn fs(@builtin(position) q: vec4<f32>) "
                                      "-> @location(0) vec4<f32> { return colour(q); }")
    into_target = dev.create_render_pipeline(
        layout="auto", vertex={"module": module, "entry_point": "vs"}, primitive={"topology": "triangle-list"},
        fragment={"module": module, "entry_point": "fs", "targets": [{"format": "rgba32float"}]})
    unused = dev.create_texture(size=(size, size, 1), format="r8unorm", usage=wgpu.TextureUsage.RENDER_ATTACHMENT)
    image = dev.create_buffer(size=16 * size * size, usage=wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.MAP_READ)
    module = dev.create_shader_module(code=VERTEX + f"""
@group(0) @binding(0) var<storage, read_write> image: array<vec4<f32>>;
@fragment fn fs(@builtin(position) q: vec4<f32>) -> @location(0) vec4<f32> {{
    image[u32(q.y) * {size}u + u32(q.x)] = colour(q);
    return vec4<f32>(0.0);
}}""")
    into_buffer = dev.create_render_pipeline(
        layout="auto", vertex={"module": module, "entry_point": "vs"}, primitive={"topology": "triangle-list"},
        fragment={"module": module, "entry_point": "fs", "targets": [{"format": "r8unorm", "write_mask": 0}]})
    group = dev.create_bind_group(layout=into_buffer.get_bind_group_layout(0),
                                  entries=[{"binding": 0, "resource": {"buffer": image}}])

    def draw(view, pipeline, bind=None, then=None):
        enc = dev.create_command_encoder()
        rp = enc.begin_render_pass(color_attachments=[{"view": view, "load_op": "load", "store_op": "store"}])
        rp.set_pipeline(pipeline)
        if bind is not None:
            rp.set_bind_group(0, bind)
        rp.draw(3)
        rp.end()
        if then is not None:
            then(enc)
        dev.queue.submit([enc.finish()])

    def through_target() -> np.ndarray:
        draw(target.create_view(), into_target, then=lambda enc: enc.copy_texture_to_buffer(
            {"texture": target}, {"buffer": readback, "bytes_per_row": row, "rows_per_image": size}, (size, size, 1)))
        return bare.read_frame(readback, size, row)

    def into_mapped_buffer() -> np.ndarray:
        draw(unused.create_view(), into_buffer, group)
        return bare.read_frame(image, size, 16 * size)

    return {"target, copied into a mapped buffer": through_target,
            "storage buffer, mapped itself": into_mapped_buffer}


def triangle_data(size: int) -> dict:
    """The two ways to give each fragment its triangle's 24 floats, each a callable returning
    the (size, size, 4) frame it drew."""
    import tomllib  # noqa: PLC0415

    import wgshade  # noqa: PLC0415

    scene = wgshade.validate_scene(wgshade.scene_from_dict(tomllib.loads(bench.SPHERE3.format(size=size))))
    _, _, positions, _, faces, vp, *_ = bench.peer_inputs(scene)
    faces = np.asarray(faces, np.uint32)
    corners = np.asarray(positions, np.float32)[faces.ravel()]  # (3T, 3): no vertex shared
    planes = np.random.default_rng(1).random((len(faces), 24), dtype=np.float32)
    dev = wgpu.gpu.request_adapter_sync(power_preference="high-performance").request_device_sync(
        required_features=["primitive-index"])
    head = "struct U { vp: mat4x4<f32> };\n@group(0) @binding(0) var<uniform> u: U;\n"
    evaluate = ("let x = p[0] + p[1] * q.x + p[2] * q.y;\n    let y = p[3] + p[4] * q.x + p[5] * q.y;\n"
                "    return x / y;")
    outputs = ", ".join(f"@location({i}) @interpolate(flat) p{i}: vec4<f32>" for i in range(6))
    flat = head + f"""
struct VO {{ @builtin(position) clip: vec4<f32>, {outputs} }};
@vertex fn vs(@location(0) pos: vec3<f32>, {", ".join(f"@location({i + 1}) p{i}: vec4<f32>" for i in range(6))}) -> VO {{
    return VO(u.vp * vec4<f32>(pos, 1.0), {", ".join(f"p{i}" for i in range(6))});
}}
@fragment fn fs(v: VO) -> @location(0) vec4<f32> {{
    let q = v.clip.xy;
    let p = array<vec4<f32>, 6>({", ".join(f"v.p{i}" for i in range(6))});
    {evaluate}
}}"""
    loaded = "enable primitive_index;\n" + head + f"""
@group(0) @binding(1) var<storage, read> planes: array<vec4<f32>>;
@vertex fn vs(@location(0) pos: vec3<f32>) -> @builtin(position) vec4<f32> {{ return u.vp * vec4<f32>(pos, 1.0); }}
@fragment fn fs(@builtin(position) clip: vec4<f32>, @builtin(primitive_index) i: u32) -> @location(0) vec4<f32> {{
    let q = clip.xy;
    let p = array<vec4<f32>, 6>({", ".join(f"planes[6u * i + {k}u]" for k in range(6))});
    {evaluate}
}}"""
    row = -(-16 * size // 256) * 256
    target = dev.create_texture(size=(size, size, 1), format="rgba32float",
                                usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
    readback = dev.create_buffer(size=row * size, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)
    uniforms = dev.create_buffer_with_data(data=np.ascontiguousarray(np.asarray(vp, np.float32).T),
                                           usage=wgpu.BufferUsage.UNIFORM)

    def way(code: str, vertices: np.ndarray, storage: np.ndarray | None):
        module = dev.create_shader_module(code=code)
        attributes = [{"format": "float32x3", "offset": 0, "shader_location": 0}] + [
            {"format": "float32x4", "offset": 12 + 16 * i, "shader_location": 1 + i}
            for i in range((vertices.shape[1] - 3) // 4)]
        pipeline = dev.create_render_pipeline(
            layout="auto", vertex={"module": module, "entry_point": "vs",
                                   "buffers": [{"array_stride": 4 * vertices.shape[1], "attributes": attributes}]},
            primitive={"topology": "triangle-list", "cull_mode": "back"},
            fragment={"module": module, "entry_point": "fs", "targets": [{"format": "rgba32float"}]})
        entries = [{"binding": 0, "resource": {"buffer": uniforms}}]
        if storage is not None:
            entries.append({"binding": 1, "resource": {"buffer": dev.create_buffer_with_data(
                data=storage, usage=wgpu.BufferUsage.STORAGE)}})
        group = dev.create_bind_group(layout=pipeline.get_bind_group_layout(0), entries=entries)
        buffer = dev.create_buffer_with_data(data=np.ascontiguousarray(vertices), usage=wgpu.BufferUsage.VERTEX)

        def frame() -> np.ndarray:
            enc = dev.create_command_encoder()
            rp = enc.begin_render_pass(color_attachments=[{"view": target.create_view(), "load_op": "clear",
                                                           "store_op": "store", "clear_value": (0, 0, 0, 0)}])
            rp.set_pipeline(pipeline)
            rp.set_bind_group(0, group)
            rp.set_vertex_buffer(0, buffer)
            rp.draw(len(vertices))
            rp.end()
            return bare.submit_and_read(dev, enc, target, readback, size, row)
        return frame

    return {"24 floats flat from the provoking vertex": way(flat, np.concatenate(
                [corners, np.repeat(planes, 3, axis=0)], axis=1), None),
            "24 floats loaded by primitive_index": way(loaded, corners, planes)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("sizes", nargs="*", type=int, default=[256, 1024, 2048])
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--triangles", action="store_true", help="the triangles' data instead of the frame's")
    args = ap.parse_args()
    for size in args.sizes:
        frames = triangle_data(size) if args.triangles else ways(size)
        first, second = (way() for way in frames.values())
        assert np.array_equal(first, second), "the two ways drew different frames"
        times: dict[str, list[float]] = {k: [] for k in frames}
        for _ in range(args.rounds):  # alternating blocks of five frames
            for name, way in frames.items():
                way()
                t = time.perf_counter()
                for _ in range(5):
                    way()
                times[name].append((time.perf_counter() - t) / 5)
        print(f"\n| {size}², per frame | median (min–max) |\n|---|---|")
        for name, ts in times.items():
            print(f"| {name} | {1e3 * statistics.median(ts):.2f} ms ({1e3 * min(ts):.2f}–{1e3 * max(ts):.2f}) |")


if __name__ == "__main__":
    main()
