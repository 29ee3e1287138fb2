"""A frame sequence on any runner, the frames yielded in order."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from ..scene.animation import frame_scenes
from ..scene.model import Scene
from . import tasks
from .local import LocalRunner, Task


def render_frames(runner, scene: Scene, frames: int | None = None, *, srgb8: bool = False) -> Iterator[np.ndarray]:
    """The frames of ``scene``'s ``[animation]`` (``frames`` of them, default its own count),
    each (H, W, 4) float32, or with ``srgb8`` (H, W, 3) uint8 sRGB, as :meth:`Renderer.render`,
    in order.

    Every frame is validated before the first is rendered. In this process the frames run
    one after another on one renderer; on a cluster, a few at a time across the workers (a
    frame lost with its worker runs again), bit-identical either way.
    """
    if isinstance(runner, LocalRunner):
        yield from runner.renderer.render_frames(scene, frames, srgb8=srgb8)
        return
    work = [Task(tasks.render, (f, srgb8)) for f in frame_scenes(scene, frames)]
    for _, image in runner.imap(work, ordered=True):
        yield image
