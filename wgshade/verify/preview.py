"""Previews: a scene as a small PNG (``Scene._repr_png_``, what Jupyter shows for a scene)."""

from __future__ import annotations

import threading

from ..gpu.renderer import Renderer
from ..output import png8
from ..scene import model
from ..scene.validate import validate_scene

PREVIEW_SIDE = 256  # the longer side of a preview, in pixels
_renderer: list[Renderer] = []
_lock = threading.Lock()


def preview_png(scene) -> bytes:
    """``scene`` rendered at most :data:`PREVIEW_SIDE` pixels on its longer side (its aspect
    kept), as 8-bit sRGB PNG bytes, on one renderer kept for previews.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    bytes
        A PNG.

    Raises
    ------
    SceneError
        An invalid scene.
    """
    v = validate_scene(scene)
    w, h = v.render.width, v.render.height
    if max(w, h) > PREVIEW_SIDE:
        k = PREVIEW_SIDE / max(w, h)
        v = v.with_values({"render.width": max(1, round(w * k)), "render.height": max(1, round(h * k))})
    with _lock:
        if not _renderer:
            _renderer.append(Renderer())
        renderer = _renderer[0]
    return png8(renderer.render(v, srgb8=True))


model.HOOKS.preview = preview_png  # Scene._repr_png_ renders through it
