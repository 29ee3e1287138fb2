"""The GPU: the device and its environment, the triangle set-up (interpolation planes in
float64), vertex records, tiles, the renderer, and the compute harness for WGSL functions."""

from .renderer import Renderer

__all__ = ["Renderer"]
