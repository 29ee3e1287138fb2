"""Can the fragments write the frame straight into memory the host maps, and skip the copy
out of the target? Bare wgpu-py, a full-view triangle whose fragment shader computes a
colour from its position:

    python tools/lavapipe_storage.py [SIZE ...] [--rounds N]

- into an rgba32float target, copied into a mapped buffer (`copy_texture_to_buffer`), as
  wgshade draws;
- into a storage buffer that is itself mapped for reading (wgpu-native's
  `mappable-primary-buffers`, which lavapipe has), beside an 8-bit target nothing is
  written to (a pass needs one): no copy on the device at all.

Both make the same image (checked), then are timed in alternating blocks, each frame read
into a new array. Only a pass with no depth test could take the second way (two fragments of
one pixel would race); docs/performance.md reads the figures.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import wgpu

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

    def read(buffer, rows: int) -> np.ndarray:
        buffer.map_sync(wgpu.MapMode.READ)
        frame = np.frombuffer(buffer.read_mapped(copy=False), np.float32).reshape(size, rows // 4)[:, :4 * size]
        out = frame.reshape(size, size, 4).copy()
        buffer.unmap()
        return out

    def through_target() -> np.ndarray:
        draw(target.create_view(), into_target, then=lambda enc: enc.copy_texture_to_buffer(
            {"texture": target}, {"buffer": readback, "bytes_per_row": row, "rows_per_image": size}, (size, size, 1)))
        return read(readback, row)

    def into_mapped_buffer() -> np.ndarray:
        draw(unused.create_view(), into_buffer, group)
        return read(image, 16 * size)

    return {"target, copied into a mapped buffer": through_target,
            "storage buffer, mapped itself": into_mapped_buffer}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("sizes", nargs="*", type=int, default=[256, 1024, 2048])
    ap.add_argument("--rounds", type=int, default=8)
    args = ap.parse_args()
    for size in args.sizes:
        frames = ways(size)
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
