"""The float64 NumPy reference: "raster" (the GPU's triangles) and "analytic" (exact surfaces)."""

from __future__ import annotations

import numpy as np

from ..errors import SceneError
from ..scene.model import Scene
from ..scene.validate import validate_scene
from .analytic import analytic_reference
from .raster import raster_reference

MODES = ("raster", "analytic")


def reference(scene: Scene, *, mode: str = "raster") -> np.ndarray:
    """Render ``scene`` in float64 NumPy.

    Parameters
    ----------
    scene : Scene
    mode : {"raster", "analytic"}
        "raster" rasterizes the same float32 triangles as the GPU; "analytic"
        ray-casts the exact plane and (transformed) sphere surfaces.

    Returns
    -------
    image : (H, W, 4) float64
        Same conventions as :meth:`wgshade.Renderer.render`.
    """
    if mode not in MODES:
        raise SceneError(f"mode must be one of {', '.join(map(repr, MODES))}, got {mode!r}", key="mode")
    s = validate_scene(scene)
    if mode == "raster":

        return raster_reference(s).image

    return analytic_reference(s)
