"""Tasks, and the module-level task functions the commands hand to a runner (Dask pickles
them by reference): each takes the worker's renderer first, as provenance.made_by does
already."""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..scene.model import Scene


@dataclass(frozen=True)
class Task:
    """One unit of work: ``fn(renderer, *args)``.

    Parameters
    ----------
    fn : callable
        A module-level function (Dask pickles it by reference), called with the worker's
        renderer first.
    args : tuple
        Its other arguments (picklable).
    group : hashable, optional
        Tasks of one group need the same pipelines (their specialization): a cluster runs a
        group on as few workers as balance allows, so the pipelines compile once there.
    """

    fn: Callable[..., Any]
    args: tuple = ()
    group: Hashable = None


@dataclass(frozen=True)
class Lost:
    """A task whose worker died each time it ran it (Dask gave up on it): what a runner
    yields for it where the caller keeps going without it (``imap(..., keep_lost=True)``)."""

    reason: str


def render(renderer, scene: Scene, srgb8: bool = False) -> np.ndarray:
    """One frame: (H, W, 4) float32, or (H, W, 3) uint8 sRGB, as :meth:`Renderer.render`."""
    return renderer.render(scene, srgb8=srgb8)

