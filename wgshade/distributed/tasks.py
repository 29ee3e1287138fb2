"""The module-level task functions the commands hand to a runner (Dask pickles them by
reference): each takes the worker's renderer first, as provenance.made_by does already."""

from __future__ import annotations

import numpy as np

from ..scene.model import Scene


def render(renderer, scene: Scene, srgb8: bool = False) -> np.ndarray:
    """One frame: (H, W, 4) float32, or (H, W, 3) uint8 sRGB, as :meth:`Renderer.render`."""
    return renderer.render(scene, srgb8=srgb8)

