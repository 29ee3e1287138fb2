"""How many float32 operations a lavapipe compute pass does in a second: one invocation per
triangle of the 64-segment sphere (7 680), each running two independent vec4 multiply-add
chains of FLOPS operations in all, timed as ten dispatches against one in a submission:

    python tools/lavapipe_compute.py [FLOPS ...] [--invocations N]

docs/performance-log.md weighs the triangle set-up in float-float on the device with it.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import wgpu


def dispatch(flops: int, invocations: int = 7680):
    """A callable that submits ``n`` dispatches of the kernel and waits for them."""
    code = f"""
@group(0) @binding(0) var<storage, read> inp: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> outp: array<vec4<f32>>;
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {{
    let i = id.x;
    if (i >= {invocations}u) {{ return; }}
    var a = inp[4u * i];
    var b = inp[4u * i + 1u];
    let c = inp[4u * i + 2u];
    let d = inp[4u * i + 3u];
    for (var k = 0u; k < {flops // 16}u; k = k + 1u) {{  // 16 float32 operations a turn
        a = a * c + d;
        b = b * d + c;
    }}
    outp[i] = a + b;
}}
"""
    dev = wgpu.gpu.request_adapter_sync(power_preference="high-performance").request_device_sync()
    pipe = dev.create_compute_pipeline(layout="auto", compute={"module": dev.create_shader_module(code=code),
                                                               "entry_point": "main"})
    data = (np.random.default_rng(0).random((4 * invocations, 4)) * 0.5).astype(np.float32)
    inp = dev.create_buffer_with_data(data=data, usage=wgpu.BufferUsage.STORAGE)
    outp = dev.create_buffer(size=16 * invocations, usage=wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_SRC)
    group = dev.create_bind_group(layout=pipe.get_bind_group_layout(0), entries=[
        {"binding": 0, "resource": {"buffer": inp}}, {"binding": 1, "resource": {"buffer": outp}}])

    def run(n: int = 1) -> np.ndarray:
        enc = dev.create_command_encoder()
        for _ in range(n):
            cp = enc.begin_compute_pass()
            cp.set_pipeline(pipe)
            cp.set_bind_group(0, group)
            cp.dispatch_workgroups(-(-invocations // 64))
            cp.end()
        dev.queue.submit([enc.finish()])
        return np.frombuffer(dev.queue.read_buffer(outp), np.float32)

    return run


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("flops", nargs="*", type=int, default=[0, 2560, 10240, 40960])
    ap.add_argument("--invocations", type=int, default=7680)
    args = ap.parse_args()
    print(f"\n| float32 operations an invocation ({args.invocations}) | a dispatch | rate |\n|---|---|---|")
    for flops in args.flops:
        run = dispatch(flops, args.invocations)
        run()
        ts: dict[int, list[float]] = {1: [], 11: []}
        for _ in range(15):
            for n in ts:
                t = time.perf_counter()
                run(n)
                ts[n].append(time.perf_counter() - t)
        per = (statistics.median(ts[11]) - statistics.median(ts[1])) / 10
        print(f"| {flops} | {1e3 * per:.2f} ms | {args.invocations * flops / per / 1e9:.1f} Gflop/s |", flush=True)


if __name__ == "__main__":
    main()
