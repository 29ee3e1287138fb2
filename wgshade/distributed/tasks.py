"""The module-level task functions the commands hand to a runner (Dask pickles them by
reference): each takes the worker's renderer first."""

from __future__ import annotations

import numpy as np

from ..provenance import made_by
from ..scene.model import Scene


def render(renderer, scene: Scene, srgb8: bool = False) -> np.ndarray:
    """One frame: (H, W, 4) float32, or (H, W, 3) uint8 sRGB, as :meth:`Renderer.render`."""
    return renderer.render(scene, srgb8=srgb8)


def made_by_worker(renderer, scene: Scene) -> dict[str, str]:
    """The adapter, driver and pipelines a worker renders ``scene`` with (an EXR's provenance)."""
    return made_by(renderer, scene)
