"""Does lavapipe overlap one render pass with the next? Bare wgpu-py, the 64-segment sphere
with 3 point lights of tools/bench.py (back faces culled), two float32 targets:

    python tools/lavapipe_overlap.py [SIZE] [--rounds N]

- one frame per submission (draw, copy out), waited for;
- two frames in one submission, each drawn and copied in turn;
- two frames in one submission, both drawn before either is copied.

Each is timed to completion (a 16-byte buffer read after the submit), per frame. If the
device set up or binned one pass while it shaded the one before, two frames would take less
than twice one; docs/performance-log.md reads the figures.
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
import bench  # noqa: E402


def frames(size: int) -> dict:
    """The three ways to draw, each a callable returning the frames it drew (after a wait)."""
    import tomllib  # noqa: PLC0415

    import wgshade  # noqa: PLC0415

    scene = wgshade.scene_from_dict(tomllib.loads(bench.SPHERE3.format(size=size)))
    _, size, positions, normals, faces, vp, eye, base, lights, shininess = bench.peer_inputs(scene)
    dev = wgpu.gpu.request_adapter_sync(power_preference="high-performance").request_device_sync()
    code = bare.MESH_CODE.replace("{n}", str(len(lights))).replace("{f:.1f}", f"{float(shininess):.1f}")
    mod = dev.create_shader_module(code=code)
    attributes = [{"format": "float32x3", "offset": 12 * i, "shader_location": i} for i in range(2)]
    pipe = dev.create_render_pipeline(
        layout="auto",
        vertex={"module": mod, "entry_point": "vs", "buffers": [{"array_stride": 24, "attributes": attributes}]},
        primitive={"topology": "triangle-list", "cull_mode": "back"},
        depth_stencil={"format": "depth32float", "depth_write_enabled": True, "depth_compare": "less"},
        fragment={"module": mod, "entry_point": "fs", "targets": [{"format": "rgba32float"}]})
    uniforms = np.zeros(24, np.float32)
    uniforms[:16], uniforms[16:19], uniforms[20:23] = np.asarray(vp, np.float32).T.ravel(), eye, base
    light_rows = np.zeros((len(lights), 12), np.float32)
    for i, (position, diffuse, specular) in enumerate(lights):
        light_rows[i, 0:3], light_rows[i, 4:7], light_rows[i, 8:11] = position, diffuse, specular
    group = dev.create_bind_group(layout=pipe.get_bind_group_layout(0), entries=[
        {"binding": i, "resource": {"buffer": dev.create_buffer_with_data(data=d, usage=wgpu.BufferUsage.UNIFORM)}}
        for i, d in enumerate((uniforms, light_rows))])
    vertices = dev.create_buffer_with_data(data=np.concatenate([positions, normals], 1).astype(np.float32),
                                           usage=wgpu.BufferUsage.VERTEX)
    indices = dev.create_buffer_with_data(data=np.asarray(faces, np.uint32).ravel(), usage=wgpu.BufferUsage.INDEX)
    row = -(-16 * size // 256) * 256
    targets = []
    for _ in range(2):
        colour = dev.create_texture(size=(size, size, 1), format="rgba32float",
                                    usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
        depth = dev.create_texture(size=(size, size, 1), format="depth32float", usage=wgpu.TextureUsage.RENDER_ATTACHMENT)
        readback = dev.create_buffer(size=row * size, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)
        targets.append((colour, depth.create_view(), readback))
    sync = dev.create_buffer(size=16, usage=wgpu.BufferUsage.COPY_SRC)

    def draw(enc, target):
        colour, depth, _ = target
        rp = enc.begin_render_pass(
            color_attachments=[{"view": colour.create_view(), "load_op": "clear", "store_op": "store",
                                "clear_value": (0, 0, 0, 0)}],
            depth_stencil_attachment={"view": depth, "depth_load_op": "clear", "depth_store_op": "discard",
                                      "depth_clear_value": 1.0})
        rp.set_pipeline(pipe)
        rp.set_bind_group(0, group)
        rp.set_vertex_buffer(0, vertices)
        rp.set_index_buffer(indices, "uint32")
        rp.draw_indexed(int(np.asarray(faces).size))
        rp.end()

    def copy(enc, target):
        enc.copy_texture_to_buffer({"texture": target[0]}, {"buffer": target[2], "bytes_per_row": row,
                                                            "rows_per_image": size}, (size, size, 1))

    def run(steps) -> int:
        enc = dev.create_command_encoder()
        for step, target in steps:
            step(enc, targets[target])
        dev.queue.submit([enc.finish()])
        dev.queue.read_buffer(sync)
        return sum(step is draw for step, _ in steps)

    return {"one frame a submission": lambda: run([(draw, 0), (copy, 0)]),
            "two, each drawn and copied in turn": lambda: run([(draw, 0), (copy, 0), (draw, 1), (copy, 1)]),
            "two, both drawn before either is copied": lambda: run([(draw, 0), (draw, 1), (copy, 0), (copy, 1)])}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("size", nargs="?", type=int, default=512)
    ap.add_argument("--rounds", type=int, default=8)
    args = ap.parse_args()
    ways = frames(args.size)
    per_frame: dict[str, list[float]] = {k: [] for k in ways}
    for _ in range(args.rounds):  # alternating blocks of six submissions
        for name, way in ways.items():
            way()
            t, n = time.perf_counter(), 0
            for _ in range(6):
                n += way()
            per_frame[name].append((time.perf_counter() - t) / n)
    print(f"\n| {args.size}², per frame | median (min–max) |\n|---|---|")
    for name, ts in per_frame.items():
        print(f"| {name} | {1e3 * statistics.median(ts):.2f} ms ({1e3 * min(ts):.2f}–{1e3 * max(ts):.2f}) |")


if __name__ == "__main__":
    main()
