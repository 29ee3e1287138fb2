"""Soak: N minutes of mixed work on one renderer from several threads, as a service would run it.

    python tools/soak.py [--minutes 10] [--threads 4] [--every 30] [--json OUT] [--plot PNG]
    python tools/soak.py --replot OUT.json --plot PNG     # the plot of a run saved before

Each thread loops over a mix: scenes of other values (a light moved, another colour), other
sizes, other shapes and shading modes, 8-bit and lent (``copy=False``) frames, a short frame
sequence, and a check against the reference. Every render of a scene is compared with the
first render of that same scene (bit for bit). It prints, every ``--every`` seconds, the
renders so far, renders per second and resident memory, and at the end every error and
mismatch: memory should be flat after the warm-up, and both lists empty.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import threading
import time

import numpy as np

import wgshade


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def _scene(kind: int, k: int) -> wgshade.Scene:
    """One of a few dozen scenes: shape, shading, size and light values vary with kind and k."""
    shapes = [("sphere", "phong"), ("sphere", "gouraud"), ("torus", "phong"), ("plane", "flat")]
    shape, shading = shapes[kind % len(shapes)]
    size = (64, 128, 256)[k % 3]
    angle = 2 * np.pi * (k % 8) / 8
    return wgshade.Scene(
        render=wgshade.RenderSettings(width=size, height=size),
        objects=[wgshade.Object(shape=shape, shading=shading, segments=24 if shape == "sphere" else None,
                                scale=2.0 if shape == "plane" else (1.0, 1.0, 1.0),
                                material=wgshade.Material(specular=(0.8, 0.8, 0.8), shininess=16 + kind))],
        lights=[wgshade.Light(position=(2 * np.cos(angle), 1.5, 2 * np.sin(angle) + 2),
                              diffuse=(0.9, 0.8 - 0.05 * (k % 4), 0.7))])


def _sequence(k: int) -> wgshade.Scene:
    s = _scene(k, k)
    s.animation = wgshade.Animation(frames=4, paths=[wgshade.Path(key="light[0].position", orbit=90.0)])
    return s


class Soak:
    def __init__(self, renderer: wgshade.Renderer):
        self.renderer = renderer
        self.first: dict[tuple, np.ndarray] = {}
        self.lock = threading.Lock()
        self.renders = 0
        self.errors: list[str] = []
        self.mismatches: list[str] = []

    def _same(self, key: tuple, image: np.ndarray) -> None:
        with self.lock:
            self.renders += 1
            first = self.first.setdefault(key, np.array(image))
        if not np.array_equal(first, image):
            with self.lock:
                self.mismatches.append(f"{key}: differs from its first render")

    def step(self, rng: random.Random) -> None:
        kind, k = rng.randrange(4), rng.randrange(24)
        what = rng.random()
        r = self.renderer
        if what < 0.55:
            self._same(("float", kind, k), r.render(_scene(kind, k)))
        elif what < 0.7:
            self._same(("srgb8", kind, k), r.render(_scene(kind, k), srgb8=True))
        elif what < 0.85:
            image = r.render(_scene(kind, k), copy=False)
            self._same(("float", kind, k), image)
            del image
        elif what < 0.95:
            for i, image in enumerate(r.render_frames(_sequence(k))):
                self._same(("frame", k, i), image)
        else:
            c = wgshade.check(_scene(kind, k), r)
            with self.lock:
                self.renders += 2
            if not c.ok:
                with self.lock:
                    self.mismatches.append(f"check of {(kind, k)}: {c.summary()}")

    def run(self, seconds: float, threads: int, every: float) -> dict:
        stop = time.monotonic() + seconds

        def work(seed: int) -> None:
            rng = random.Random(seed)
            while time.monotonic() < stop:
                try:
                    self.step(rng)
                except Exception as e:  # noqa: BLE001 (every error is the soak's finding)
                    with self.lock:
                        self.errors.append(f"{type(e).__name__}: {e}")

        pool = [threading.Thread(target=work, args=(seed,), daemon=True) for seed in range(threads)]
        start = time.monotonic()
        for t in pool:
            t.start()
        samples = []
        last = (start, 0)
        while any(t.is_alive() for t in pool):
            time.sleep(min(every, max(0.0, stop - time.monotonic()) + 0.1))
            now, done = time.monotonic(), self.renders
            samples.append({"seconds": round(now - start, 1), "renders": done,
                            "renders_per_s": round((done - last[1]) / max(now - last[0], 1e-9), 1),
                            "rss_mb": round(rss_mb(), 1)})
            last = (now, done)
            print(f"{samples[-1]['seconds']:7.1f} s  {done:7d} renders  {samples[-1]['renders_per_s']:6.1f}/s  "
                  f"RSS {samples[-1]['rss_mb']:7.1f} MB", flush=True)
        later = [s["rss_mb"] for s in samples[len(samples) // 4:]] or [rss_mb()]
        return {"threads": threads, "seconds": round(time.monotonic() - start, 1), "renders": self.renders,
                "renders_per_s": round(self.renders / (time.monotonic() - start), 1),
                "rss_after_warmup_mb": {"min": min(later), "median": statistics.median(later), "max": max(later)},
                "errors": self.errors, "mismatches": self.mismatches, "samples": samples}


def plot(result: dict, path: str) -> None:
    """Resident memory and renders per second over the run, one above the other."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = [s["seconds"] / 60 for s in result["samples"]]
    fig, (mem, rate) = plt.subplots(2, 1, figsize=(7, 4.2), sharex=True)
    mem.plot(t, [s["rss_mb"] for s in result["samples"]], marker=".")
    mem.set_ylabel("resident MB")
    mem.set_ylim(0, 1.2 * max(s["rss_mb"] for s in result["samples"]))
    rate.plot(t, [s["renders_per_s"] for s in result["samples"]], marker=".", color="tab:green")
    rate.set_ylabel("renders / s")
    rate.set_ylim(0, None)
    rate.set_xlabel("minutes")
    fig.suptitle(f"{result['renders']} renders from {result['threads']} threads on one renderer: "
                 f"{len(result['errors'])} errors, {len(result['mismatches'])} mismatches", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--threads", type=int, default=4)
    ap.add_argument("--every", type=float, default=30.0, help="seconds between the samples printed")
    ap.add_argument("--json", help="write the figures here")
    ap.add_argument("--plot", help="and their plot here (PNG)")
    ap.add_argument("--replot", metavar="JSON", help="only plot a run saved with --json")
    args = ap.parse_args()
    if args.replot:
        with open(args.replot) as f:
            plot(json.load(f), args.plot)
        return
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    with wgshade.Renderer() as renderer:
        result = Soak(renderer).run(60 * args.minutes, args.threads, args.every)
    print(f"{result['renders']} renders in {result['seconds']} s from {args.threads} threads: "
          f"{result['renders_per_s']} a second; RSS after the first quarter {result['rss_after_warmup_mb']} MB; "
          f"{len(result['errors'])} errors, {len(result['mismatches'])} mismatches")
    for line in result["errors"][:20] + result["mismatches"][:20]:
        print("  " + line)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    if args.plot:
        plot(result, args.plot)


if __name__ == "__main__":
    main()
