"""The `wgshade` command line."""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import os
import signal
import sys
import threading
from collections import Counter

import numpy as np
import wgpu

from .demo import demo_scene
from .distributed import LocalRunner, Task, render_frames, runner_for
from .errors import SceneError, Terminated, UsageError, WgshadeError
from .gpu.device import cpu_flags, cpu_model, ensure_environment, fingerprint, wgpu_cause
from .gpu.renderer import Renderer
from .output import (
    check_output_path,
    check_sequence_memory,
    check_sequence_path,
    end_progress_line,
    progress_bar,
    sequence_wants_srgb8,
    write_image,
    write_sequence,
)
from .provenance import made_by, provenance, version_line
from .reference import reference
from .scene.animation import animation_of
from .scene.loading import load_scene, scene_from_dict
from .shading.compose import export_sources
from .verify import stability, sweep
from .verify.batch import check_batch, exit_code, run_batch
from .verify.compare import check
from .verify.inspect import inspect
from .watch.watcher import Watcher, check_args

LATER: dict[str, str] = {}  # commands of the contract not in this version


def _scene(path: str | None):
    return demo_scene() if path is None else load_scene(path)


def cmd_sweep(args) -> int:
    folder = os.path.abspath(args.output)
    parent = os.path.dirname(folder)
    if not os.path.isdir(parent):
        raise SceneError(f"folder {parent} does not exist", key="-o", file=args.output)
    cases = sweep.sweep_scene(args.scene)
    with _runner(args, "sweep") as runner:
        rows = sweep.run_sweep(cases, repeat=args.repeat, runner=runner)
    for path in sweep.write_outputs(rows, folder):
        print(path)
    return 0


def cmd_watch(args) -> int:
    check_args(args.scene, args.output, args.shaders)
    heat = os.path.splitext(args.output)[0] + ".diff.png" if args.heatmap else None
    watcher = Watcher(args.scene, args.output, shader_dir=args.shaders, heatmap=heat, serve=args.serve)
    try:
        watcher.start()
        print(f"adapter: {watcher._worker.adapter}", flush=True)
        folders, files = watcher.watched()
        if watcher.server is not None:
            print(f"serving {watcher.server.url} (127.0.0.1 only)", flush=True)
        print(f"watching {args.scene}" + (f" and the WGSL in {args.shaders}" if args.shaders else "")
              + "; Ctrl-C stops", flush=True)
        watcher.run()
    except (KeyboardInterrupt, Terminated):  # the worker and the page closed, then main's exit code (130, 143)
        watcher.close()
        print("stopped", flush=True)
        raise
    finally:
        watcher.close()
    print("stopped", flush=True)
    return 0


def cmd_stability(args) -> int:
    folder = None
    if args.output is not None:
        folder = os.path.abspath(args.output)
        if not os.path.isdir(os.path.dirname(folder)):
            raise SceneError(f"folder {os.path.dirname(folder)} does not exist", key="-o", file=args.output)
    if args.inputs < 1:
        raise UsageError(f"must be at least 1, got {args.inputs}", option="--inputs", command="stability")
    with _runner(args, "stability") as runner:
        print(f"running on {runner.where}")
        print(stability.HEADER, flush=True)
        results = stability.run_catalogue(inputs=args.inputs, runner=runner,
                                          progress=lambda r: print(stability.format_row(r), flush=True))
    failed = [r.name for r in results if not r.passed]
    if folder is not None:
        for path in stability.write_outputs(results, folder):
            print(path)
    print(f"{len(results)} cases: " + (f"{len(failed)} FAILED: {', '.join(failed)}" if failed else "all PASS"))
    return 1 if failed else 0


def cmd_shaders(args) -> int:
    if not args.export:
        raise UsageError("needs --export DIR", option="--export", command="shaders")
    try:
        for path in export_sources(args.export):
            print(path)
    except OSError as e:
        raise SceneError(f"cannot write there: {e.strerror or e}", key="--export", file=args.export) from None
    return 0


def cmd_render(args) -> int:
    if args.output is None and not args.print_wgsl:
        raise UsageError("needs -o OUT (.npy or .png) or --print-wgsl", option="-o", command="render")
    if args.frames is not None:
        return _render_frames(args)
    if args.workers is not None or args.scheduler is not None:
        option = "--workers" if args.workers is not None else "--scheduler"
        raise UsageError("is for a frame sequence (--frames) or a batch (wgshade batch)", option=option,
                         command="render")
    if args.output is not None:
        check_output_path(args.output)
        _check_depth(args)
    scene = _scene(args.scene)
    renderer = Renderer(shader_dir=args.shaders)
    if args.print_wgsl:
        for key, code in renderer.wgsl(scene).items():
            print(f"// ===== pipeline: shading={key.shading}, "
                  f"features={sorted(key.features.names())}")
            print(code)
    if args.output is not None:  # an 8-bit PNG is encoded on the device: 3 bytes a pixel back, not 16
        eight_bit = args.output.lower().endswith(".png") and args.depth == 8
        image = renderer.render(scene, srgb8=eight_bit, copy=False)  # only written: no host copy
        write_image(args.output, image, depth=args.depth, provenance=provenance(args.scene, scene, renderer))
    return 0


def _check_depth(args) -> None:
    if args.depth != 8 and not args.output.lower().endswith(".png"):
        raise UsageError(f"--depth {args.depth} is for PNG output, not {args.output}", option="--depth",
                         command="render")


def _runner(args, command: str):
    """This process, or the Dask cluster that ``--workers``/``--scheduler`` ask for."""
    return runner_for(workers=args.workers, scheduler=args.scheduler, shader_dir=getattr(args, "shaders", None),
                      command=command)


def _render_frames(args) -> int:
    if args.output is None:
        raise UsageError("--frames needs -o OUT (.png, .gif, .mp4 or .npy)", option="-o", command="render")
    check_sequence_path(args.output)
    _check_depth(args)
    scene = _scene(args.scene)
    animation = animation_of(scene)
    count = args.frames or animation.frames
    check_sequence_memory(args.output, count, scene.render.width, scene.render.height, file=scene.source)
    with _runner(args, "render") as runner:
        if isinstance(runner, LocalRunner):
            return _frames_here(args, scene, animation, count, runner.renderer)
        frames = render_frames(runner, scene, count, srgb8=sequence_wants_srgb8(args.output, args.depth))
        next_frame = next(frames)  # every frame validated before the first is rendered: nothing written before
        made = next(runner.imap([Task(made_by, (scene,))]))[1]
        paths = write_sequence(args.output, itertools.chain([next_frame], frames), count, fps=animation.fps,
                               progress=progress_bar, depth=args.depth, provenance=provenance(args.scene, **made))
        where = runner.where
    print(f"{count} frames -> {paths[0]}" + (f" … {paths[-1]}" if len(paths) > 1 else "") + f" (on {where})")
    return 0


def _frames_here(args, scene, animation, count: int, renderer) -> int:
    first = {}

    def images():  # render_frames validates every frame before it yields the first: nothing is written before
        eight_bit = sequence_wants_srgb8(args.output, args.depth)
        for i, image in enumerate(renderer.render_frames(scene, args.frames or None, srgb8=eight_bit, copy=False)):
            if i == 0:
                first["pipelines"] = renderer.stats["pipelines"]
            yield image

    made = provenance(args.scene, scene, renderer)
    paths = write_sequence(args.output, images(), count, fps=animation.fps, progress=progress_bar, depth=args.depth,
                           provenance=made)
    extra = renderer.stats["pipelines"] - first["pipelines"]
    print(f"{count} frames -> {paths[0]}" + (f" … {paths[-1]}" if len(paths) > 1 else "")
          + f" ({renderer.stats['pipelines']} pipelines, {extra} after the first frame)")
    return 0


def cmd_batch(args) -> int:
    check_batch(args.scenes, args.output, args.format)
    with _runner(args, "batch") as runner:
        print(f"running on {runner.where}", flush=True)
        rows = run_batch(args.scenes, args.output, fmt=args.format, check=args.check, runner=runner)
    counts = Counter(r.status for r in rows)
    print(f"{len(rows)} scenes: " + ", ".join(f"{n} {status}" for status, n in counts.items())
          + f" -> {os.path.join(args.output, 'batch.csv')}")
    for r in rows:
        if r.error:
            print(f"wgshade batch: {r.error}", file=sys.stderr)
    return exit_code(rows)


def cmd_reference(args) -> int:
    check_output_path(args.output)
    scene = _scene(args.scene)
    image = reference(scene, mode=args.mode)
    note = {"note": "the float64 reference rounded to float32; .npy keeps float64", "mode": args.mode}
    write_image(args.output, image, dtype=np.float64, provenance=provenance(args.scene, scene, **note))
    return 0


def cmd_check(args) -> int:
    scene = _scene(args.scene)
    renderer = Renderer(shader_dir=args.shaders)
    if not args.json:
        print(f"adapter: {renderer.adapter_description}")
    result = check(scene, renderer)
    if args.json:  # for CI dashboards: the figures and how they were made
        print(json.dumps({"scene": args.scene or "<demo>", "ok": result.ok, **dataclasses.asdict(result),
                          "fingerprint": fingerprint(renderer.adapter)}, indent=2))
    else:
        print(result.summary())
        print("PASS" if result.ok else "FAIL")
    return 0 if result.ok else 1


def cmd_inspect(args) -> int:
    found = inspect(_scene(args.scene), args.row, args.col, renderer=Renderer(shader_dir=args.shaders))
    if args.json:
        print(json.dumps({"row": found.row, "col": found.col, "gpu": found.gpu.tolist(),
                          "reference": found.reference.tolist(), "budget": found.budget.tolist(), "ratio": found.ratio,
                          "dont_care": found.dont_care, "covered": found.covered, "object": found.obj,
                          "triangle": found.tri, "terms": {k: np.asarray(v).tolist() for k, v in found.terms.items()},
                          "vectors": found.vectors}, indent=2))
    else:
        print("\n".join(found.lines()))
    return 0


DOCTOR_FIX = "sudo apt-get install -y mesa-vulkan-drivers libvulkan1"
ICD_FOLDERS = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")


def cmd_doctor(args) -> int:
    """What decides whether renders can be trusted here, then a verdict from a tiny check."""
    print(version_line())
    cpu = cpu_model()
    print(f"CPU: {cpu['vendor']} {cpu['model']}; flags: "
          f"{' '.join(f for f in ('sse4_1', 'avx', 'avx2', 'avx512f') if f in cpu_flags()) or '(none of note)'}")
    for name in ("XDG_RUNTIME_DIR", "LP_NATIVE_VECTOR_WIDTH", "GALLIUM_OVERRIDE_CPU_CAPS", "VK_DRIVER_FILES",
                 "VK_ICD_FILENAMES", "WGPUPY_WGPU_ADAPTER_NAME"):
        print(f"{name}: {os.environ.get(name, '(unset)')}")
    icds = [os.path.join(d, f) for d in ICD_FOLDERS if os.path.isdir(d) for f in sorted(os.listdir(d))]
    print("Vulkan ICD files: " + (", ".join(icds) if icds else "none"))
    ensure_environment()
    try:
        adapters = wgpu.gpu.enumerate_adapters_sync()
    except Exception as e:  # wgpu raises several kinds when no driver loads
        adapters = []
        print(f"adapters: none ({type(e).__name__}: {e})")
    for a in adapters:
        info = a.info
        print(f"adapter: {info.get('device', '?')} [{info.get('adapter_type', '?')}, {info.get('backend_type', '?')}] "
              f"{info.get('description', '')}")
    try:
        renderer = Renderer()
    except WgshadeError as e:
        print(f"verdict: FAIL: {e}\nfix: {DOCTOR_FIX}")
        return 1
    tiny = scene_from_dict({"render": {"width": 32, "height": 32},
                            "light": [{"type": "point", "position": [2, 2, 3]}],
                            "object": [{"shape": "sphere", "segments": 12, "shading": "phong",
                                        "material": {"specular": [1, 1, 1], "shininess": 20}}]}, source="<doctor>")
    result = check(tiny, renderer)
    print(f"check of a 32x32 Phong sphere on {renderer.adapter_description}: {result.summary()}")
    if result.ok:
        print("verdict: OK: renders here match the float64 reference within the derived budget")
        return 0
    print(f"verdict: FAIL: the GPU's image is over budget here\nfix: {DOCTOR_FIX}")
    return 1


class _Version(argparse.Action):
    """``--version``, its line made only when asked for."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_line())
        parser.exit()


def _cluster_options(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--workers", type=int, metavar="N",
                   help=f"run {what} on a local Dask cluster of N worker processes (wgshade[dask])")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help=f"run {what} on the Dask cluster whose scheduler is at ADDRESS (tcp://HOST:PORT)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wgshade", description="Headless WGSL shading proved against a NumPy reference.")
    p.add_argument("--version", action=_Version, nargs=0, help="print the wgshade, wgpu-py and wgpu-native versions")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render a scene (or the built-in demo) to .npy or .png")
    r.add_argument("scene", nargs="?", help="TOML scene file (default: the built-in demo)")
    r.add_argument("-o", "--output", help="OUT.npy (float32 linear RGBA) or OUT.png (sRGB 8-bit)")
    r.add_argument("--depth", type=int, choices=(8, 16), default=8, help="bits per channel of a PNG (8 or 16)")
    r.add_argument("--print-wgsl", action="store_true", help="print the WGSL each pipeline of the scene compiles")
    r.add_argument("--shaders", metavar="DIR", help="WGSL files to use instead of the built-in ones (see shaders --export)")
    r.add_argument("--frames", type=int, nargs="?", const=0, metavar="N",
                   help="render the scene's [animation] (N frames, default its own count) to OUT_0000.png …, "
                        "OUT.gif, OUT.mp4 or OUT.npy (N, H, W, 4)")
    _cluster_options(r, "a frame sequence's frames")
    r.set_defaults(fn=cmd_render)
    f = sub.add_parser("reference", help="the float64 NumPy reference image")
    f.add_argument("scene")
    f.add_argument("-o", "--output", required=True, help="OUT.npy (float64 linear RGBA) or OUT.png")
    f.add_argument("--mode", choices=("raster", "analytic"), default="raster")
    f.set_defaults(fn=cmd_reference)
    c = sub.add_parser("check", help="GPU against the raster reference, within the derived error budget")
    c.add_argument("scene", nargs="?", help="TOML scene file (default: the built-in demo)")
    c.add_argument("--shaders", metavar="DIR", help="WGSL files to use instead of the built-in ones")
    c.add_argument("--json", action="store_true", help="print the comparison and the fingerprint as JSON")
    c.set_defaults(fn=cmd_check)
    i = sub.add_parser("inspect", help="one pixel: GPU, reference, budget, and the terms and vectors that make it up")
    i.add_argument("scene", nargs="?", help="TOML scene file (default: the built-in demo)")
    i.add_argument("row", type=int, help="the pixel's row, 0 at the top")
    i.add_argument("col", type=int, help="its column")
    i.add_argument("--shaders", metavar="DIR", help="WGSL files to use instead of the built-in ones")
    i.add_argument("--json", action="store_true", help="print it as JSON")
    i.set_defaults(fn=cmd_inspect)
    d = sub.add_parser("doctor", help="what decides whether renders can be trusted here, and a verdict")
    d.set_defaults(fn=cmd_doctor)
    w = sub.add_parser("sweep", help="error against run time: each mode over a ladder of tessellations")
    w.add_argument("scene", nargs="?", help="TOML scene file (default: a sharp highlight on a sphere, and a torus)")
    w.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for sweep.csv, sweep.md, sweep.png")
    w.add_argument("--repeat", type=int, default=5, help="warm frames timed per row (median)")
    _cluster_options(w, "the rows")
    w.set_defaults(fn=cmd_sweep)
    v = sub.add_parser("watch", help="re-render on every save of the scene, its files or the WGSL; "
                                     "print the error against the reference")
    v.add_argument("scene")
    v.add_argument("-o", "--output", required=True, help="OUT.png (or .npy), replaced atomically")
    v.add_argument("--shaders", metavar="DIR", help="WGSL files to use and watch (see shaders --export)")
    v.add_argument("--serve", type=int, metavar="PORT", help="show the live image on http://127.0.0.1:PORT/")
    v.add_argument("--heatmap", action="store_true", help="also write OUT.diff.png: error / budget per pixel")
    v.set_defaults(fn=cmd_watch)
    t = sub.add_parser("stability", help="stiff and extreme cases against bounds from their conditioning; "
                                         "exit 1 when one fails")
    t.add_argument("-o", "--output", metavar="DIR", help="also write DIR/stability.csv and DIR/stability.md")
    t.add_argument("--inputs", type=int, default=10 ** 6, help="values per function case of the compute harness")
    t.add_argument("--shaders", metavar="DIR", help="WGSL files to use instead of the built-in ones")
    _cluster_options(t, "the cases and their batches")
    t.set_defaults(fn=cmd_stability)
    b = sub.add_parser("batch", help="render many scenes (and with --check compare each with the reference) into "
                                     "DIR/<scene>.<format>, one row per scene in DIR/batch.csv")
    b.add_argument("scenes", nargs="*", metavar="SCENES", help="TOML scene files")
    b.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for the images and batch.csv")
    b.add_argument("--format", default="png", help="png (8-bit sRGB), npy (float32 linear RGBA) or exr")
    b.add_argument("--check", action="store_true", help="also compare each render with the float64 reference")
    b.add_argument("--shaders", metavar="DIR", help="WGSL files to use instead of the built-in ones")
    _cluster_options(b, "the scenes")
    b.set_defaults(fn=cmd_batch)
    x = sub.add_parser("shaders", help="export the built-in WGSL sources, to edit and use with --shaders")
    x.add_argument("--export", metavar="DIR", help="folder to write the .wgsl files into")
    x.set_defaults(fn=cmd_shaders)
    for name, what in LATER.items():
        sub.add_parser(name, help=f"{what} (not in this version)", add_help=False).set_defaults(fn=None, later=what)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if getattr(args, "fn", None) is None:
        print(f"wgshade {args.command}: {args.later} is not available in this version", file=sys.stderr)
        return 2
    if extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    previous = _on_sigterm(_terminate)
    try:
        return args.fn(args)
    except WgshadeError as e:  # SceneError, ShaderError, DeviceError
        end_progress_line()
        print(f"wgshade: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        end_progress_line()
        print(f"wgshade {args.command}: interrupted (SIGINT); no partial file was left", file=sys.stderr)
        return 130
    except Terminated:
        end_progress_line()
        print(f"wgshade {args.command}: terminated (SIGTERM); no partial file was left", file=sys.stderr)
        return 143
    except Exception as e:  # a wgpu error nothing above turned into a fault of the input: exit 3
        if not _is_wgpu_error(e):
            raise

        raw = str(getattr(e, "message", None) or e).strip() or type(e).__name__
        print(f"wgshade: wgpu error ({type(e).__name__}): {wgpu_cause(raw)}", file=sys.stderr)
        return 3
    finally:
        _on_sigterm(previous)


def _terminate(signum, frame):
    raise Terminated()


def _on_sigterm(handler):
    """Set SIGTERM's handler (in the main thread only: elsewhere Python refuses); returns the one before."""
    if handler is None or threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, handler)


def _is_wgpu_error(e: BaseException) -> bool:
    """A wgpu.GPUError, or an exception raised from inside the wgpu package."""

    if isinstance(e, wgpu.GPUError):
        return True
    tb = e.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    return tb is not None and f"{os.sep}wgpu{os.sep}" in tb.tb_frame.f_code.co_filename


if __name__ == "__main__":
    sys.exit(main())
