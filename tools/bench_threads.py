"""Threads against one thread: what serving renders from several threads gains or costs.

    python tools/bench_threads.py [--renders 96] [--rounds 5]     (also: tools/bench.py --only threads)

The same renders (scenes of other light values and sizes in turn, 256² and 512² spheres, so
each render validates and plans anew) are made by one thread, by 2 and 4 threads sharing one
renderer (its lock serializes the device), and by 2 threads with a renderer each; the
arrangements alternate in rounds in one process, and each image is checked against one
thread's. Medians of the rounds, as renders per second and as the ratio to one thread.
"""

from __future__ import annotations

import argparse
import os
import statistics
import threading
import time

import numpy as np

import wgshade


def scenes(count: int) -> list[wgshade.Scene]:
    out = []
    for k in range(count):
        a = 2 * np.pi * k / count
        size = 256 if k % 2 else 512
        out.append(wgshade.Scene(
            render=wgshade.RenderSettings(width=size, height=size),
            objects=[wgshade.Object(shape="sphere", segments=48,
                                    material=wgshade.Material(specular=(1, 1, 1), shininess=24))],
            lights=[wgshade.Light(position=(2 * np.cos(a), 1.5, 2 * np.sin(a) + 2))]))
    return out


def run(renderers: list, work: list, threads: int) -> tuple[float, list]:
    """Seconds for ``threads`` threads to render ``work`` between them (thread t takes every
    t-th scene, on renderer t mod len(renderers)), and the images in ``work``'s order."""
    images: list = [None] * len(work)

    def one(t: int) -> None:
        r = renderers[t % len(renderers)]
        for i in range(t, len(work), threads):
            images[i] = r.render(work[i])

    pool = [threading.Thread(target=one, args=(t,)) for t in range(threads)]
    t0 = time.perf_counter()
    for t in pool:
        t.start()
    for t in pool:
        t.join()
    return time.perf_counter() - t0, images


def threads_case(renders: int = 96, rounds: int = 5) -> dict[str, list[float]]:
    """Renders per second of each arrangement, a value per round."""
    work = scenes(renders)
    shared = wgshade.Renderer()
    own = [shared, wgshade.Renderer()]
    truth = [shared.render(s) for s in work]  # warm: pipelines compiled, targets made
    for s in work:
        own[1].render(s)
    arrangements = {"1 thread": ([shared], 1), "2 threads, one renderer": ([shared], 2),
                    "4 threads, one renderer": ([shared], 4), "2 threads, a renderer each": (own, 2)}
    out: dict[str, list[float]] = {name: [] for name in arrangements}
    for _ in range(rounds):
        for name, (renderers, threads) in arrangements.items():
            seconds, images = run(renderers, work, threads)
            assert all(np.array_equal(a, b) for a, b in zip(images, truth, strict=True)), name
            out[name].append(renders / seconds)
    for r in own:
        r.close()
    return out


def print_threads(renders: int = 96, rounds: int = 5) -> None:
    t = threads_case(renders, rounds)
    one = statistics.median(t["1 thread"])
    print(f"\n| {renders} renders (256² and 512² spheres, a new light each) | renders/s | against 1 thread |\n"
          "|---|---|---|")
    for name, rates in t.items():
        m = statistics.median(rates)
        print(f"| {name} | {m:.1f} ({min(rates):.1f}–{max(rates):.1f}) | {m / one:.2f}× |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--renders", type=int, default=96)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    print_threads(args.renders, args.rounds)


if __name__ == "__main__":
    main()
