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


def values_case(size: int = 512, repeat: int = 10, rounds: int = 7) -> dict[str, list[float]]:
    """A 64-segment sphere under two lights at ``size``²: one scene rendered again and again,
    against two scenes that differ in a light's position and colour (``Scene.with_values``)
    in turn; per frame, lent (``copy=False``), each image checked against its scene's alone."""
    r = wgshade.Renderer()
    a = wgshade.validate_scene(wgshade.Scene(
        render=wgshade.RenderSettings(width=size, height=size),
        objects=[wgshade.Object(shape="sphere", segments=64,
                                material=wgshade.Material(specular=(1, 1, 1), shininess=20))],
        lights=[wgshade.Light(position=(1, 2, 3), diffuse=(0.9, 0.8, 0.7)), wgshade.Light(position=(-2, 1, 3))]))
    b = a.with_values({"light[0].position": [-1, 2, 3], "light[0].diffuse": [0.2, 0.9, 0.3]})
    alone = {id(a): np.array(r.render(a)), id(b): np.array(r.render(b))}
    ways = {"one scene, again": lambda i: a, "two scenes of other light values, in turn": lambda i: a if i % 2 else b}
    out: dict[str, list[float]] = {name: [] for name in ways}
    for _ in range(rounds):
        for name, which in ways.items():
            t0 = time.perf_counter()
            for i in range(repeat):
                r.render(which(i), copy=False)
            out[name].append((time.perf_counter() - t0) / repeat)
            assert all(np.array_equal(r.render(s), alone[id(s)]) for s in (a, b))
    r.close()
    return out


def print_values(size: int = 512, rounds: int = 7) -> None:
    t = values_case(size, rounds=rounds)
    base = statistics.median(t["one scene, again"])
    print(f"\n| a 64-segment sphere, 2 lights, {size}², per frame | median (min–max) | against one scene |\n|---|---|---|")
    for name, ts in t.items():
        m = statistics.median(ts)
        print(f"| {name} | {1e3 * m:.2f} ms ({1e3 * min(ts):.2f}–{1e3 * max(ts):.2f}) | {m / base:.2f}× |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objects", type=int, default=200)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    print_values(args.size, args.rounds)
    t = times(args.objects, args.size, args.repeat, args.rounds)
    base = statistics.median(next(iter(t.values())))
    print(f"| {args.objects} spheres at {args.size}², per frame | median (min–max) | against the twin |\n|---|---|---|")
    for name, ts in t.items():
        m = statistics.median(ts)
        print(f"| {name} | {1e3 * m:.1f} ms ({1e3 * min(ts):.1f}–{1e3 * max(ts):.1f}) | {m / base:.2f}× |")


if __name__ == "__main__":
    main()
