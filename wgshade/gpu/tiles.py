"""Images larger than one render pass: the tile grid, the projection of a tile, and the host
memory an image needs."""

from __future__ import annotations

import numpy as np

from .. import limits

# Tiles of at most 4096² (256 MiB of rgba32float, as much again to read back): above that
# lavapipe ran out of memory at 16384² ("Not enough memory left").
MAX_TILE = 4096


def tile_grid(width: int, height: int, tile: int) -> list[tuple[int, int, int, int]] | None:
    """(x0, y0, width, height) of each tile in row order, or None when one pass will do."""
    if width <= tile and height <= tile:
        return None
    return [(x0, y0, min(tile, width - x0), min(tile, height - y0))
            for y0 in range(0, height, tile) for x0 in range(0, width, tile)]


def tile_matrix(width: int, height: int, x0: int, y0: int, tw: int, th: int) -> np.ndarray:
    """(4, 4) float64 T that maps the image's clip space to the tile's: the pixels [x0, x0 + tw)
    × [y0, y0 + th) (rows from the top) fill the tile's NDC square; z and w are untouched, so
    depth is the same in every tile."""
    t = np.eye(4)
    t[0, 0], t[0, 3] = width / tw, (width - 2.0 * x0) / tw - 1.0
    t[1, 1], t[1, 3] = height / th, 1.0 - (height - 2.0 * y0) / th
    return t


def check_image_memory(width: int, height: int, source: str = "<scene>") -> None:
    """A SceneError naming the size when the float32 image alone would not fit in memory."""
    limits.check_memory(width * height * 16, f"{width} × {height} needs its float32 image", key="render.width",
                        file=source)
