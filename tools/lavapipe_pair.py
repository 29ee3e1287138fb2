"""A minimal pair: the same frame pieces on Mesa's two CPU drivers, lavapipe (Vulkan, through
bare wgpu-py) and llvmpipe (OpenGL, through moderngl), in one process, at one size:

    python tools/lavapipe_pair.py [SIZE] [--repeat N]

Each step is timed to completion (Vulkan: a 16-byte buffer read after the submit; OpenGL:
glFinish), on a float32 RGBA target with a fragment shader that writes a constant:
- an empty pass; a clear only; a full-screen draw over the old contents; clear + draw;
- clear + draw + readback to NumPy.
The differences between the rows are what each step costs; docs/performance-log.md reads them.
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
import gl_peer  # noqa: E402  (tools/gl_peer.py)

QUAD = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
WGSL = """
@vertex fn vs(@location(0) p: vec3<f32>) -> @builtin(position) vec4<f32> { return vec4<f32>(p.xy, 0.5, 1.0); }
@fragment fn fs() -> @location(0) vec4<f32> { return vec4<f32>(0.25, 0.5, 0.75, 1.0); }
"""
GL_VS = "#version 330\nin vec3 p;\nvoid main() { gl_Position = vec4(p.xy, 0.0, 1.0); }\n"
GL_FS = "#version 330\nout vec4 c;\nvoid main() { c = vec4(0.25, 0.5, 0.75, 1.0); }\n"
STEPS = ("empty pass", "clear", "draw", "clear + draw", "clear + draw + readback")


def vulkan_steps(size: int) -> dict:
    dev = wgpu.gpu.request_adapter_sync(power_preference="high-performance").request_device_sync()
    mod = dev.create_shader_module(code=WGSL)
    pipe = dev.create_render_pipeline(
        layout="auto", primitive={"topology": "triangle-list"},
        vertex={"module": mod, "entry_point": "vs", "buffers": [
            {"array_stride": 12, "attributes": [{"format": "float32x3", "offset": 0, "shader_location": 0}]}]},
        fragment={"module": mod, "entry_point": "fs", "targets": [{"format": "rgba32float"}]})
    vbuf = dev.create_buffer_with_data(data=QUAD, usage=wgpu.BufferUsage.VERTEX)
    tex = dev.create_texture(size=(size, size, 1), format="rgba32float",
                             usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
    view = tex.create_view()
    row = -(-16 * size // 256) * 256
    rb = dev.create_buffer(size=row * size, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)
    sync = dev.create_buffer(size=16, usage=wgpu.BufferUsage.COPY_SRC)

    def step(load: str, draw: bool, readback: bool = False):
        def run():
            enc = dev.create_command_encoder()
            rp = enc.begin_render_pass(color_attachments=[{"view": view, "load_op": load, "store_op": "store",
                                                           "clear_value": (0, 0, 0, 0)}])
            if draw:
                rp.set_pipeline(pipe)
                rp.set_vertex_buffer(0, vbuf)
                rp.draw(6)
            rp.end()
            if not readback:
                dev.queue.submit([enc.finish()])
                dev.queue.read_buffer(sync)
                return None
            return bare.submit_and_read(dev, enc, tex, rb, size, row)
        return run

    return dict(zip(STEPS, (step("load", False), step("clear", False), step("load", True), step("clear", True),
                            step("clear", True, True)), strict=True))


def opengl_steps(size: int) -> dict:
    ctx = gl_peer.context()
    prog = ctx.program(vertex_shader=GL_VS, fragment_shader=GL_FS)
    vao = ctx.vertex_array(prog, [(ctx.buffer(QUAD.tobytes()), "3f", "p")])
    fbo = ctx.framebuffer(color_attachments=[ctx.renderbuffer((size, size), 4, dtype="f4")])

    def step(clear: bool, draw: bool, readback: bool = False):
        def run():
            ctx.__enter__()
            fbo.use()
            if clear:
                fbo.clear(0.0, 0.0, 0.0, 0.0)
            if draw:
                vao.render()
            if readback:
                return np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(size, size, 4)[::-1]
            ctx.finish()
            return None
        return run

    return dict(zip(STEPS, (step(False, False), step(True, False), step(False, True), step(True, True),
                            step(True, True, True)), strict=True))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("size", type=int, nargs="?", default=1024)
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    vk, gl = vulkan_steps(args.size), opengl_steps(args.size)
    assert np.array_equal(vk[STEPS[-1]](), gl[STEPS[-1]]()), "the two drivers must make the same image"
    times = {(api, s): [] for api in ("vk", "gl") for s in STEPS}
    for _ in range(args.rounds):  # alternating blocks: the machine's drift falls on both alike
        for s in STEPS:
            for api, fns in (("vk", vk), ("gl", gl)):
                fns[s]()
                for _ in range(args.repeat):
                    t = time.perf_counter()
                    fns[s]()
                    times[api, s].append(time.perf_counter() - t)
    print(f"| {args.size}², float32 RGBA, constant fragment | lavapipe (wgpu-py) | llvmpipe (moderngl) | ratio |")
    print("|---|---|---|---|")
    for s in STEPS:
        a, b = (1e3 * statistics.median(times[api, s]) for api in ("vk", "gl"))
        print(f"| {s} | {a:.2f} ms | {b:.2f} ms | {a / b:.2f} |")


if __name__ == "__main__":
    main()
