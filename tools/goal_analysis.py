"""Where the GPU misses the 1e-5·(1 + |ref|) goal: is it the float32 vertex transform, or the
rasterizer's interpolation?

    python tools/goal_analysis.py [SCENE]      # default docs/shapes.toml

For every compared channel that misses the goal, it prints the GPU's error and how far the
float64 raster reference moves when its clip coordinates are computed as the GPU's vertex stage
computes them, in float32 (the view-projection matrix and the product rounded to float32). If
that shift is well under the goal, no float32 pipeline is bound to miss there: the miss comes
from how lavapipe interpolates (plane equations anchored at the framebuffer origin, see
docs/error-budget.md), which other interpolation (e.g. anchored per tile) could avoid.
"""

from __future__ import annotations

import importlib
import os
import sys

import numpy as np


def main() -> int:
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    import wgshade
    from wgshade.compare import GOAL

    raster = importlib.import_module("wgshade.reference.raster")
    path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "docs", "shapes.toml")
    s = wgshade.validate_scene(wgshade.load_scene(path))
    gpu = wgshade.Renderer().render(s)
    exact = raster.raster_reference(s)

    shifted = raster.render_space(s)
    vp32 = raster.view_projection(shifted.camera, s.render.width, s.render.height).astype(np.float32)
    clips32 = [(np.c_[m.positions.astype(np.float32), np.ones(len(m.positions), np.float32)] @ vp32.T)
               .astype(np.float64) for m in exact.meshes]
    real = raster.rasterize
    raster.rasterize = lambda clips, *a, **k: real(clips32, *a, **k)
    try:
        f32 = raster.raster_reference(s)
    finally:
        raster.rasterize = real

    both = (~exact.fragments.dont_care & (exact.image[..., 3] == 1) & (gpu[..., 3] == 1)
            & (f32.image[..., 3] == 1))[..., None].repeat(3, axis=2)
    goal = GOAL * (1 + np.abs(exact.image[..., :3]))
    err = np.abs(gpu[..., :3] - exact.image[..., :3]) / goal
    shift = np.abs(f32.image[..., :3] - exact.image[..., :3]) / goal
    miss = both & (err > 1)
    print(f"{path}: {int(both.sum())} compared channels, {int(miss.sum())} over the goal")
    for e, d in sorted(zip(err[miss], shift[miss]), reverse=True):
        print(f"  GPU error {e:5.2f} × goal; the float32 vertex transform alone moves the reference {d:5.2f} × goal")
    print(f"largest shift from the float32 transform on any compared channel: {float(shift[both].max()):.2f} × goal")
    return 0


if __name__ == "__main__":
    sys.exit(main())
