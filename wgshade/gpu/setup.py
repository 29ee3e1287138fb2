"""Triangle set-up on the host, in float64: the plane equations of the interpolation weights.

The GPU rasterizes the float32 triangles (coverage and depth) but does not interpolate
them: lavapipe's plane equations are anchored at the framebuffer origin and evaluated in
float32, so they err by about EPS·|gradient|·(x + y), which on a sliver far from the
origin exceeds 1e-5 (docs/error-budget.md). Instead, each triangle's interpolation
weights are set up here, once per camera: for each vertex i the homogeneous barycentric
lambda'_i, which is affine in the pixel position, as its value at an *anchor* next to the
triangle and its gradient per pixel. The fragment stage (``wgsl/interpolate.wgsl``)
evaluates them at its pixel centre relative to the anchor, a small and exact difference:
Gouraud normalizes the three weights and mixes its colours; Phong evaluates the planes of
its position and normal times the weights' sum (:func:`attribute_planes`) and divides by
the sum's plane.
"""

from __future__ import annotations

import numpy as np


def anchors(clip: np.ndarray, width: int, height: int) -> np.ndarray:
    """(T, 2) anchor of each triangle: the pixel centre under its screen centroid, kept
    inside the image; the image centre for a triangle with a vertex at or behind the eye.

    Pixel centres and the anchor are multiples of 1/2 below 2^22, so the fragment's
    q − anchor is exact in float32.

    Parameters
    ----------
    clip : (T, 3, 4) float64
        Clip-space vertices of each triangle.
    """
    x, y, w = np.ascontiguousarray(clip[..., [0, 1, 3]].transpose(2, 1, 0))  # (3 vertices, T) each
    in_front = (w > 0).all(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        cx = ((x / w).sum(axis=0) / 3.0 + 1.0) * (width / 2.0)
        cy = (1.0 - (y / w).sum(axis=0) / 3.0) * (height / 2.0)
    out = np.empty((len(clip), 2))
    out[:, 0] = np.where(in_front, np.clip(np.floor(np.nan_to_num(cx)) + 0.5, 0.5, width - 0.5), width / 2.0)
    out[:, 1] = np.where(in_front, np.clip(np.floor(np.nan_to_num(cy)) + 0.5, 0.5, height - 0.5), height / 2.0)
    return out


def weight_planes(clip: np.ndarray, width: int, height: int, *, linear: bool = False) -> np.ndarray:
    """The interpolation weights of each triangle as plane equations anchored near it.

    Row i of the adjugate of M = [x; y; w] (the vertices as columns) is c_j × c_k, so
    e_i = (c_j × c_k)·(x_ndc, y_ndc, 1) is det(M)·lambda'_i, affine in the pixel position.
    Perspective-correct weights are e_i / Σ e_j; screen-linear ones use e_i·w_i instead.
    Each triangle's three planes are divided by det(M) times a positive factor that makes
    their largest coefficient 1: the weights' ratios do not change, float32 neither
    overflows nor flushes, and Σ e_j is positive wherever the triangle is visible, front or
    back (so :func:`attribute_planes` give attributes times a positive factor).

    Parameters
    ----------
    clip : (T, 3, 4) float64
        Clip-space vertices of each triangle.
    linear : bool
        Screen-linear instead of perspective-correct weights.

    Returns
    -------
    planes : (T, 11) float64
        Anchor x and y in pixels, then for each vertex: the plane's value at the anchor and
        its derivatives along x and y (pixels; y down). A degenerate triangle gets equal
        weights.
    """
    x, y, w = np.ascontiguousarray(clip[..., [0, 1, 3]].transpose(2, 1, 0))  # (3 vertices, T) each
    j, k = [1, 2, 0], [2, 0, 1]
    ax = y[j] * w[k] - w[j] * y[k]  # row i of the adjugate: c_j × c_k
    ay = w[j] * x[k] - x[j] * w[k]
    aw = x[j] * y[k] - y[j] * x[k]
    det = x[0] * ax[0] + y[0] * ay[0] + w[0] * aw[0]
    if linear:
        ax, ay, aw = ax * w, ay * w, aw * w
    anchor = anchors(clip, width, height)
    nx = 2.0 * anchor[:, 0] / width - 1.0
    ny = 1.0 - 2.0 * anchor[:, 1] / height
    planes = np.empty((3, 3, len(clip)))  # (vertex, [value, ddx, ddy], T)
    planes[:, 0] = ax * nx + ay * ny + aw
    planes[:, 1] = ax * (2.0 / width)
    planes[:, 2] = ay * (-2.0 / height)
    flat = planes.reshape(9, len(clip))
    scale = np.abs(flat).max(axis=0)
    # degenerate: det is rounding noise (e.g. two vertices equal on screen; Σ e_j would be 0)
    n2 = x * x + y * y + w * w
    ok = np.isfinite(scale) & (scale > 0) & (det * det > 1e-24 * (n2[0] * n2[1] * n2[2]))
    flat /= np.where(ok, scale * np.sign(det), 1.0)
    if not ok.all():
        flat[:, ~ok] = np.array([1.0, 0.0, 0.0] * 3)[:, None]
    return np.concatenate([anchor, flat.T], axis=1)


def attribute_planes(planes: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The plane equations of per-vertex attributes times the weights' sum: Σ_i a_i·l_i.

    Phong's fragment evaluates these and the weights' sum (:func:`denominator_plane`) at
    q − anchor and divides, instead of evaluating three weights and mixing: fewer inputs
    per triangle and fewer operations per pixel.

    Parameters
    ----------
    planes : (T, 11) float64
        From :func:`weight_planes`.
    values : (T, 3, C) float64
        Each triangle's vertex values.

    Returns
    -------
    (T, 3, C) float64
        Per triangle: the value at the anchor, d/dx and d/dy, each a C-vector.
    """
    weights = planes[:, 2:].reshape(-1, 3, 3)  # (T, vertex, [value, ddx, ddy])
    return np.matmul(weights.transpose(0, 2, 1), values)


def denominator_plane(planes: np.ndarray) -> np.ndarray:
    """(T, 3) float64: the plane equation of the weights' sum Σ_i l_i (value, d/dx, d/dy)."""
    return planes[:, 2:5] + planes[:, 5:8] + planes[:, 8:11]
