"""The render API's host work: a scene built in Python against its twin loaded from TOML.

    python tools/bench_api.py [--objects 200] [--size 512] [--repeat 10] [--rounds 5]

200 small spheres, a light, at 512². Three ways to ask for the same frame again and again:
the scene validated once (what a TOML file's ``load_scene`` returns), the same Python-built
scene object (its values written as people write them: one tuple shared by two fields, ints
for floats, a float for a uniform scale), and a new Python-built scene each frame, written
the same way. Alternating in blocks in one process; medians per frame, and each image checked
against the validated twin's.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

import wgshade


def python_scene(n: int, size: int) -> wgshade.Scene:
    grey = (0.5, 0.5, 0.5)  # shared by diffuse and specular: pickles unlike two tuples
    side = int(np.ceil(np.sqrt(n)))
    objects = [wgshade.Object(shape="sphere", segments=8, scale=0.08, translate=[(i % side) / side * 4 - 2,
                                                                                (i // side) / side * 4 - 2, 0],
                              material=wgshade.Material(diffuse=grey, specular=grey, shininess=10))
               for i in range(n)]
    return wgshade.Scene(render=wgshade.RenderSettings(width=size, height=size), objects=objects,
                         lights=[wgshade.Light(position=[1, 2, 3])])


def times(objects: int, size: int, repeat: int, rounds: int) -> dict[str, list[float]]:
    r = wgshade.Renderer()
    same = python_scene(objects, size)
    twin = wgshade.validate_scene(python_scene(objects, size))
    truth = r.render(twin)
    turn = [0]

    def written_otherwise():  # every other frame the vectors as lists, not tuples: other bytes
        turn[0] += 1
        s = python_scene(objects, size)
        if turn[0] % 2:
            for o in s.objects:
                o.translate, o.scale = list(o.translate), [o.scale] * 3
        return s

    ways = {"validated twin (as load_scene returns it)": lambda: twin,
            "the same Python-built scene": lambda: same,
            "a new Python-built scene each frame": lambda: python_scene(objects, size),
            "a new one each frame, written another way each time": written_otherwise}
    for make in ways.values():
        assert np.array_equal(r.render(make()), truth)
    out: dict[str, list[float]] = {name: [] for name in ways}
    for _ in range(rounds):
        for name, make in ways.items():
            scenes = [make() for _ in range(repeat)]  # made before the clock: the user's own work
            t0 = time.perf_counter()
            for s in scenes:
                r.render(s, copy=False)
            out[name].append((time.perf_counter() - t0) / repeat)
    r.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objects", type=int, default=200)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    t = times(args.objects, args.size, args.repeat, args.rounds)
    base = statistics.median(next(iter(t.values())))
    print(f"| {args.objects} spheres at {args.size}², per frame | median (min–max) | against the twin |\n|---|---|---|")
    for name, ts in t.items():
        m = statistics.median(ts)
        print(f"| {name} | {1e3 * m:.1f} ms ({1e3 * min(ts):.1f}–{1e3 * max(ts):.1f}) | {m / base:.2f}× |")


if __name__ == "__main__":
    main()
