"""Save-to-PNG latency of `wgshade watch` (the issue's goal: median under 0.5 s at 256²).

    python tools/bench_watch.py [--size 256] [--saves 15]

A watcher (its real worker process, watchfiles, debounce) runs on a temporary folder.
Each save writes a temporary file and renames it over the original, as editors do; the
latency is the time from that rename to the new OUT.png being in place, for three kinds
of save: a scene edit (new uniforms), a scene edit that needs a new pipeline (shininess is
a WGSL override constant) and a shader edit (a new module and pipeline). The reference
and its comparison run after the PNG is written; their time is reported separately.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import threading
import time

SCENE = """
[render]
width = {size}
height = {size}
[camera]
eye = [0, 0, 4]
[[light]]
type = "point"
position = [{x}, 2, 3]
[[object]]
shape = "sphere"
shading = "phong"
segments = 32
[object.material]
diffuse = [0.8, 0.3, 0.2]
specular = [1, 1, 1]
shininess = {f}
"""


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=256)
    p.add_argument("--saves", type=int, default=15, help="saves of each kind")
    args = p.parse_args()
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    from wgshade.shading.compose import read_sources
    from wgshade.watch.watcher import Watcher

    folder = tempfile.mkdtemp(prefix="wgshade-bench-watch-")
    shaders = os.path.join(folder, "sh")
    os.mkdir(shaders)
    builtin = read_sources()
    for name, text in builtin.items():
        with open(os.path.join(shaders, name), "w") as f:
            f.write(text)
    scene, out = os.path.join(folder, "s.toml"), os.path.join(folder, "out.png")

    def save(path: str, text: str) -> float:
        with open(path + ".tmp", "w") as f:
            f.write(text)
        t = time.perf_counter()
        os.replace(path + ".tmp", path)
        return t

    save(scene, SCENE.format(size=args.size, x=2.0, f=30))
    lines: list[str] = []
    done = threading.Condition()

    def echo(text: str, error: bool) -> None:
        with done:
            lines.append(text)
            done.notify_all()

    watcher = Watcher(scene, out, shader_dir=shaders, echo=echo)
    stop = threading.Event()
    thread = threading.Thread(target=watcher.run, args=(stop,), daemon=True)
    thread.start()
    with done:
        done.wait_for(lambda: lines, 60)
    time.sleep(1.0)  # let the watch start

    def one(kind: str, i: int) -> tuple[float, float]:
        """(save-to-PNG, save-to-status-line) in seconds."""
        before = os.stat(out).st_ino
        n = len(lines)
        if kind == "uniforms":
            t0 = save(scene, SCENE.format(size=args.size, x=2.0 + 0.01 * (i + 1), f=30))
        elif kind == "pipeline":
            t0 = save(scene, SCENE.format(size=args.size, x=2.0, f=31 + i))
        else:
            text = builtin["lighting.wgsl"].replace("fn diffuse_term", f"// edit {i}\nfn diffuse_term")
            t0 = save(os.path.join(shaders, "lighting.wgsl"), text)
        while os.stat(out).st_ino == before:
            time.sleep(0.0005)
        t1 = time.perf_counter()
        with done:
            done.wait_for(lambda: len(lines) > n, 30)
        t2 = time.perf_counter()
        time.sleep(0.05)
        return t1 - t0, t2 - t0

    print(f"save-to-PNG latency of wgshade watch, {args.size}x{args.size} 32-segment Phong sphere, "
          f"{args.saves} saves each (medians [min, max], ms):")
    print("| save | save to PNG | save to status line (reference included) |")
    print("|---|---|---|")
    for kind in ("uniforms", "pipeline", "shader"):
        got = [one(kind, i) for i in range(args.saves)]
        png = sorted(1e3 * g[0] for g in got)
        status = sorted(1e3 * g[1] for g in got)
        print(f"| {kind} | {statistics.median(png):.0f} [{png[0]:.0f}, {png[-1]:.0f}] | "
              f"{statistics.median(status):.0f} [{status[0]:.0f}, {status[-1]:.0f}] |")
    print("last status line:", lines[-1])
    stop.set()
    thread.join(10)
    watcher.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
