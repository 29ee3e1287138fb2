"""The raster reference: the GPU's own float32 triangles, rasterized in float64.

Step by step, as the GPU does it: project the vertices, find the pixel centres
each triangle covers (homogeneous barycentrics, so triangles crossing the eye
plane are handled), keep the nearest, interpolate perspective-correct or
screen-linear, and light per face, per vertex or per pixel as the object's
shading says. Vectorized over (triangle, pixel) pairs: no loop per pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.camera import render_space, view_projection
from ..geometry.objects import object_meshes
from ..limits import check_memory
from ..scene.model import Scene
from .modes import shade_pixels
from .parts import ahead

# Pixel centres closer than this to a triangle edge are don't-care (in pixels).
# lavapipe snaps vertices to 1/256 pixel, moving an edge by at most √2/512 px; the
# float32 vertex transform moves it by far less at the sizes allowed. The near and far clip
# lines count as edges. See docs/error-budget.md.
EDGE_MARGIN_PX = 1.0 / 128.0
# Surfaces whose NDC depths differ by less than this at a pixel are don't-care (z-fighting).
DEPTH_MARGIN = 2.0 ** -16


@dataclass
class Fragments:
    """The visible fragment of every pixel.

    Attributes
    ----------
    covered : (H, W) bool
        A triangle covers the pixel centre.
    dont_care : (H, W) bool
        Within EDGE_MARGIN_PX of a visible edge or DEPTH_MARGIN of another surface.
    obj, tri : (H, W) int
        Object index and triangle index (within the object) of the winner, −1 if none.
    bary : (H, W, 3) float64
        Interpolation weights of the winner (perspective-correct or screen-linear,
        as the object's interpolation says).
    front : (H, W) bool
        The winner is seen from its front (counter-clockwise on screen).
    plane : (H, W, 3) float64
        The winner's homogeneous barycentrics lambda' at the pixel centre: lambda'_i is
        affine in the pixel position, Σ lambda'_i = 1/w, and lambda'_i·w_i are the
        screen-linear weights.
    plane_grad : (H, W, 3, 2) float64
        Their gradient, d/dx and d/dy per pixel.
    clip_w : (H, W, 3) float64
        The winner's vertex clip w.
    linear : (H, W) bool
        The winner is interpolated screen-linearly.
    anchor : (H, W, 2) float64
        Where the GPU's triangle set-up anchors the winner's weight planes
        (:func:`anchor_pixels`), in pixels.
    The last five feed the interpolation error of docs/error-budget.md.
    """

    covered: np.ndarray
    dont_care: np.ndarray
    obj: np.ndarray
    tri: np.ndarray
    bary: np.ndarray
    front: np.ndarray
    plane: np.ndarray
    plane_grad: np.ndarray
    clip_w: np.ndarray
    linear: np.ndarray
    anchor: np.ndarray


# (triangle, pixel) pairs of the boxes handled at once (of which the rows' spans keep about a
# third), about 0.5 KB each while they are processed: the reference works in bounded memory at
# any triangle count and image size (the per-pixel arrays, and a few inside and edge pairs per
# pixel for the don't-care marks, remain). The Phong torus at 1024², in fresh processes taken
# in turn: 1.1–1.7 s at 2^15 and 2^16, 1.2–1.7 s at 2^18 (medians 1.28, 1.30, 1.63): smaller
# temporaries stay in cache and are reused instead of faulted in anew.
PAIRS_PER_CHUNK = 1 << 16
# Host memory of the reference and its budget per pixel: `wgshade check` of a Phong sphere at
# 2048² peaked at 1.78 GB RSS, about 420 bytes a pixel.
REFERENCE_BYTES_PER_PIXEL = 500


def _boxes(clip_tri: np.ndarray, width: int, height: int, limit: int) -> np.ndarray:
    """(B, 5) int64 rows (triangle, i0, i1, j0, j1): the pixel centres in each triangle's
    screen bounding box (grown by twice the don't-care margin), split into row bands of at
    most ``limit`` pixels, in triangle order."""
    w = clip_tri[..., 3]
    all_front = (w > 0).all(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc = clip_tri[..., :2] / w[..., None]
    col = (ndc[..., 0] + 1.0) * width / 2.0  # pixel-space x, centres at j + 0.5
    row = (1.0 - ndc[..., 1]) * height / 2.0
    # the pixels whose centre (j + 0.5) lies within the margin of the box: only they can be
    # inside or in the don't-care band (twice the band's width, for the rounding of the box)
    m = 2.0 * EDGE_MARGIN_PX
    j0 = np.where(all_front, np.ceil(col.min(1) - m - 0.5), 0).clip(0, width).astype(np.int64)
    j1 = np.where(all_front, np.floor(col.max(1) + m - 0.5) + 1, width).clip(0, width).astype(np.int64)
    i0 = np.where(all_front, np.ceil(row.min(1) - m - 0.5), 0).clip(0, height).astype(np.int64)
    i1 = np.where(all_front, np.floor(row.max(1) + m - 0.5) + 1, height).clip(0, height).astype(np.int64)
    nj = j1 - j0
    band = np.maximum(limit // np.maximum(nj, 1), 1)  # rows per band
    bands = np.maximum(-(-(i1 - i0) // band), 1)
    tri = np.repeat(np.arange(len(clip_tri)), bands)
    k = np.arange(bands.sum()) - np.repeat(np.cumsum(bands) - bands, bands)
    start = np.repeat(i0, bands) + k * np.repeat(band, bands)
    stop = np.minimum(start + np.repeat(band, bands), np.repeat(i1, bands))
    return np.stack([tri, start, np.maximum(stop, start), np.repeat(j0, bands), np.repeat(j1, bands)], axis=1)


# Boxes at least this many columns wide are cut into rows' spans (raster._spans); narrower ones
# gain little, and on a 1.3 M-triangle icosphere at 1024² cutting every box made its reference
# 6.8 s against 5.4 s.
SPAN_MIN_COLUMNS = 8


def _spans(t: "_Triangles", boxes: np.ndarray, width: int, height: int) -> np.ndarray:
    """``boxes``, those of SPAN_MIN_COLUMNS or more cut to one row each and each row to the
    columns where the pixel centres may be inside the triangle or in its don't-care band:
    where every lambda'_i exceeds −reach_i (both need that). The pairs left out are neither,
    so the result is the same; the boxes keep their order.

    Along a row lambda'_i is α_i·j + β_i for column j. The bound is loosened by a rounding
    allowance (16u of the terms' magnitudes, four times what either way of evaluating lambda'
    can round) and then by a whole column each side, so that no pair that the exact test
    keeps is lost; a row whose bound is not finite keeps its whole box."""
    _, i0, i1, j0, j1 = boxes.T
    wide = j1 - j0 >= SPAN_MIN_COLUMNS
    box, rows, _ = _lines(i0, np.where(wide, i1, i0 + 1))  # a wide box's rows, a narrow box once
    out = boxes[box]
    cut = np.flatnonzero(wide[box])
    out[cut, 1] = rows[cut]
    out[cut, 2] = rows[cut] + 1
    tri, row = out[cut, 0], out[cut, 1]
    m = t.minv[tri]  # (R, 3, 3)
    yn = 1.0 - (2.0 * row + 1.0) / height
    alpha = m[:, :, 0] * (2.0 / width)
    beta = m[:, :, 0] * (1.0 / width - 1.0) + m[:, :, 1] * yn[:, None] + m[:, :, 2]
    slack = EDGE_MARGIN_PX * t.edge_norm[tri, :3] + 16 * np.finfo(float).eps / 2 * np.abs(m).sum(axis=2)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        q = -(slack + beta) / alpha  # α·j + β > −slack: j > q where α > 0, j < q where α < 0
        lo = np.where(alpha > 0, q, np.where((alpha == 0) & (beta <= -slack), np.inf, -np.inf)).max(axis=1)
        hi = np.where(alpha < 0, q, np.inf).min(axis=1)
        start = np.floor(lo) - 1.0
        stop = np.ceil(hi) + 2.0
    finite = (np.isfinite(alpha) & np.isfinite(beta) & np.isfinite(slack)).all(axis=1)
    lo_col, hi_col = out[cut, 3], out[cut, 4]
    out[cut, 3] = np.where(finite, np.clip(start, lo_col, hi_col), lo_col)
    out[cut, 4] = np.where(finite, np.clip(stop, lo_col, hi_col), hi_col)
    return out[out[:, 4] > out[:, 3]]


def _chunks(boxes: np.ndarray, limit: int):
    """Consecutive runs of ``boxes`` of at most ``limit`` pixels (a larger box alone)."""
    counts = (boxes[:, 2] - boxes[:, 1]) * (boxes[:, 4] - boxes[:, 3])
    ends = np.cumsum(counts)
    start = 0
    while start < len(boxes):
        base = ends[start] - counts[start]
        stop = max(int(np.searchsorted(ends, base + limit, side="right")), start + 1)
        yield boxes[start:stop]
        start = stop


def _pairs(boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(box, row within the box, column within the box) of every pixel centre in ``boxes``."""
    _, i0, i1, j0, j1 = boxes.T
    nj = j1 - j0
    counts = nj * (i1 - i0)
    box = np.repeat(np.arange(len(boxes)), counts)
    local = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    njr = np.maximum(nj[box], 1)
    return box, local // njr, local % njr


def _lines(start: np.ndarray, stop: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For boxes spanning ``start``..``stop`` along one axis: (box, coordinate) of every line,
    and where each box's lines begin in that list."""
    n = stop - start
    first = np.cumsum(n) - n
    box = np.repeat(np.arange(len(n)), n)
    return box, start[box] + np.arange(n.sum()) - first[box], first


@dataclass
class _Triangles:
    """Per triangle, what every pair of it needs."""

    clip: np.ndarray  # (F, 3, 4) clip-space vertices
    minv: np.ndarray  # (F, 3, 3): lambda' = minv (x, y, 1)
    usable: np.ndarray  # (F,) a non-singular M
    lgrad: np.ndarray  # (F, 3, 2) d lambda'_i / d(x, y) per pixel
    edge_norm: np.ndarray  # (F, 5) |gradient| of the three edges and the near and far clip lines


def _triangles(clip_tri: np.ndarray, width: int, height: int) -> tuple[_Triangles, np.ndarray]:
    # M = [X; Y; W] per triangle; lambda' = M^-1 (x, y, 1) gives homogeneous barycentrics.
    m = clip_tri[..., [0, 1, 3]].transpose(0, 2, 1)
    det = np.linalg.det(m) if len(m) else np.zeros(0)
    usable = np.abs(det) > 1e-300
    minv = np.zeros_like(m)
    minv[usable] = np.linalg.inv(m[usable])
    lgrad = np.stack([minv[:, :, 0] * (2.0 / width), -minv[:, :, 1] * (2.0 / height)], axis=-1)  # (F, 3, 2)
    zc, wc = clip_tri[..., 2], clip_tri[..., 3]
    edge_grads = np.concatenate([lgrad, np.einsum("fik,fi->fk", lgrad, zc)[:, None],
                                 np.einsum("fik,fi->fk", lgrad, wc - zc)[:, None]], axis=1)
    edge_norm = np.linalg.norm(edge_grads, axis=2)
    return _Triangles(clip_tri, minv, usable, lgrad, edge_norm), det


@dataclass
class _PairValues:
    """Per (triangle, pixel) pair of one chunk."""

    tri: np.ndarray
    pix: np.ndarray
    lam: np.ndarray  # (P, 3) homogeneous barycentrics
    total: np.ndarray  # Σ lambda' = 1/w
    z: np.ndarray  # NDC depth
    inside: np.ndarray  # covers the centre, within the depth range
    band: np.ndarray  # within EDGE_MARGIN_PX of an edge or clip line


def _pair_values(t: _Triangles, boxes: np.ndarray, width: int, height: int, *, band: bool = True,
                 spans: bool = True) -> _PairValues:
    """Barycentrics, depth, coverage and (with ``band``) the don't-care band of the pairs in
    ``boxes`` that may be inside or in the band (all of them without ``spans``)."""
    boxes = boxes[t.usable[boxes[:, 0]] & (boxes[:, 2] > boxes[:, 1]) & (boxes[:, 4] > boxes[:, 3])]
    if spans:
        boxes = _spans(t, boxes, width, height)  # at most as many rows as the chunk has pairs
    tri_of, i0, i1, j0, j1 = boxes.T
    # lambda' = M⁻¹(x, y, 1), evaluated as (m_x·x + m_1) + m_y·y: the first part is the same
    # down a box's column, the second along its row
    col_box, col, col_first = _lines(j0, j1)
    row_box, row, row_first = _lines(i0, i1)
    x = (2.0 * col + 1.0) / width - 1.0
    y = 1.0 - (2.0 * row + 1.0) / height
    m = t.minv[tri_of]
    along_col = m[col_box, :, 0] * x[:, None] + m[col_box, :, 2]
    along_row = m[row_box, :, 1] * y[:, None]
    box, r, c = _pairs(boxes)
    lam = along_col[col_first[box] + c] + along_row[row_first[box] + r]
    tri = tri_of[box]
    total = lam.sum(1)
    zc, wc = t.clip[:, :, 2][tri], t.clip[:, :, 3][tri]
    z = (lam * zc).sum(1)  # NDC depth (lambda' is normalized to W = 1)
    with np.errstate(invalid="ignore"):  # NaN where total is 0: compared false below
        in_depth = (z >= 0.0) & (z <= 1.0) & (total > 0)
    inside = (lam > 0).all(1) & in_depth
    near_edge = None
    if band:
        # Each lambda'_i, and the clip-space z and z − w, are affine in the pixel position:
        # their zero lines are the triangle's edges on screen and the near and far clip
        # lines, also for triangles that cross the eye plane. Value / |gradient| is the
        # distance in pixels; it is compared with the margin, a power of two, as
        # value against margin·|gradient| (the same result, without a division).
        reach = EDGE_MARGIN_PX * t.edge_norm[tri]
        clip_lines = np.stack([z, (lam * (wc - zc)).sum(1)], axis=1)
        # |value| < reach for one, given value > −reach for all, is value < reach for one
        near_edge = ((lam > -reach[:, :3]).all(1) & (clip_lines > -reach[:, 3:]).all(1) & (total > 0)
                     & ((lam < reach[:, :3]).any(1) | (clip_lines < reach[:, 3:]).any(1)))
    return _PairValues(tri, (i0[box] + r) * width + j0[box] + c, lam, total, z, inside, near_edge)


@dataclass
class _Winners:
    tri: np.ndarray  # (H·W,) global triangle index, −1 where none
    lam: np.ndarray  # (H·W, 3) its homogeneous barycentrics, 0 where none
    bary: np.ndarray  # (H·W, 3) its interpolation weights
    dont_care: np.ndarray  # (H·W,) bool


def _visible(t: _Triangles, chunks: list, obj_of: np.ndarray, linear_of: np.ndarray, width: int,
             height: int) -> _Winners:
    """The depth test, in one pass over the chunks: the visible pair of each pixel (the nearest
    inside pair, the last of equal depths in triangle order) and its weights, perspective-correct
    or screen-linear. Don't-care, once every pixel's depth is known: an edge not hidden behind
    the winner within EDGE_MARGIN_PX, or another object's surface within DEPTH_MARGIN of the
    winner (z-fighting); the inside and band pairs are kept for that (a few per pixel)."""
    n_pix = width * height
    w = _Winners(np.full(n_pix, -1), np.zeros((n_pix, 3)), np.zeros((n_pix, 3)), np.zeros(n_pix, bool))
    best_z = np.full(n_pix, np.inf)
    chunk_z = np.full(n_pix, np.inf)
    inside, band = [], []
    for v in ahead(lambda chunk: _pair_values(t, chunk, width, height), chunks):  # the next chunks in threads
        ins = np.flatnonzero(v.inside)
        inside.append((v.pix[ins], v.z[ins], obj_of[v.tri[ins]]))
        edge = np.flatnonzero(v.band)
        band.append((v.pix[edge], v.z[edge]))
        # this chunk's nearest pair per pixel; it wins where it is not behind the nearest so far
        np.minimum.at(chunk_z, v.pix[ins], v.z[ins])
        cand = ins[v.z[ins] == chunk_z[v.pix[ins]]]
        take = cand[v.z[cand] <= best_z[v.pix[cand]]]  # fancy assignment: the last of equals wins
        chunk_z[v.pix[ins]] = np.inf
        pix, tri, lam = v.pix[take], v.tri[take], v.lam[take]
        best_z[pix] = v.z[take]
        w.tri[pix] = tri
        w.lam[pix] = lam
        with np.errstate(divide="ignore", invalid="ignore"):
            w.bary[pix] = np.where(linear_of[tri][:, None], lam * t.clip[tri][..., 3], lam / v.total[take][:, None])
    covered = w.tri >= 0
    wobj = np.where(covered, obj_of[np.maximum(w.tri, 0)] if len(obj_of) else -1, -1)
    for pix, z in band:
        w.dont_care[pix[z <= best_z[pix] + DEPTH_MARGIN]] = True
    for pix, z, obj in inside:
        close = (z <= best_z[pix] + DEPTH_MARGIN) & (obj != wobj[pix])
        w.dont_care[pix[close]] = True
    w.bary[~covered] = 0.0
    return w


def _payload(w: _Winners, t: _Triangles, det: np.ndarray, obj_of, first, linear_of, width: int,
             height: int) -> Fragments:
    """What the shading and the budget read of each pixel's winner, as (H, W, ...) arrays."""
    n_pix, shape = width * height, (height, width)
    covered = w.tri >= 0
    tw = w.tri[covered]

    def per_pixel(values, fill, dtype=None):
        shape_of, dtype = (n_pix,) + np.shape(values)[1:], dtype or np.asarray(values).dtype
        # zeros come from the allocator already zeroed: only the covered pixels are written
        out = np.zeros(shape_of, dtype) if fill == 0 else np.full(shape_of, fill, dtype)
        out[covered] = values
        return out.reshape(shape + out.shape[1:])

    # the budget needs the winner's plane equations (lambda' and its gradient, vertex w) and
    # where the GPU's set-up anchors them
    return Fragments(
        covered=covered.reshape(shape), dont_care=w.dont_care.reshape(shape),
        obj=per_pixel(obj_of[tw], -1), tri=per_pixel(tw - first[obj_of[tw]], -1),
        bary=w.bary.reshape(shape + (3,)), front=per_pixel(det[tw] > 0, False),
        plane=w.lam.reshape(shape + (3,)), plane_grad=per_pixel(t.lgrad[tw], 0.0),
        clip_w=per_pixel(t.clip[:, :, 3][tw], 0.0), linear=per_pixel(linear_of[tw], False),
        anchor=per_pixel(anchor_pixels(t.clip, width, height)[tw], 0.0))


def anchor_pixels(clip: np.ndarray, width: int, height: int) -> np.ndarray:
    """(T, 2) float64: where the GPU's set-up anchors each triangle's planes, derived here
    from its definition (docs/error-budget.md), not taken from the GPU path: the pixel centre
    under the triangle's screen centroid, kept inside the image; the image's centre for a
    triangle with a vertex at or behind the eye. A centroid that is not a number (a vertex
    at infinity) goes to the first pixel. tests/test_reference.py holds it to the set-up's.

    Parameters
    ----------
    clip : (T, 3, 4) float64
        Each triangle's vertices in clip space.
    """
    w = clip[..., 3]
    in_front = (w > 0).all(axis=1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        x, y = clip[..., 0] / w, clip[..., 1] / w  # (T, 3) normalized device coordinates
        centre = ((x[:, 0] + x[:, 1] + x[:, 2]) / 3.0 + 1.0) * (width / 2.0), \
                 (1.0 - (y[:, 0] + y[:, 1] + y[:, 2]) / 3.0) * (height / 2.0)
    out = np.empty((len(clip), 2))
    for axis, (c, size) in enumerate(zip(centre, (width, height), strict=True)):
        pixel = np.where(np.isnan(c), 0.5, np.minimum(np.maximum(np.floor(c) + 0.5, 0.5), size - 0.5))
        out[:, axis] = np.where(in_front, pixel, size / 2.0)
    return out


def rasterize(clips: list[np.ndarray], faces: list[np.ndarray], screen_linear: list[bool],
              width: int, height: int, *, pairs_per_chunk: int = PAIRS_PER_CHUNK) -> Fragments:
    """Coverage, depth test and interpolation weights for several objects' triangles.

    Step by step: the triangles' barycentric set-up, the pixel boxes they may cover, the depth
    test over the (triangle, pixel) pairs with the winners' weights and the don't-care marks,
    and each pixel's payload. The pairs are processed once, in chunks of at most
    ``pairs_per_chunk`` (bounded memory; the result does not depend on it).

    Parameters
    ----------
    clips : list of (N_k, 4) float64
        Clip-space vertices per object.
    faces : list of (F_k, 3) int
        Triangles per object.
    screen_linear : list of bool
        Per object: interpolate linearly in screen space instead of perspective-correct.
    """
    clip_tri = np.concatenate([c[f] for c, f in zip(clips, faces, strict=True)]) if clips else np.zeros((0, 3, 4))
    obj_of = np.concatenate([np.full(len(f), k) for k, f in enumerate(faces)]) if faces else np.zeros(0, int)
    first = np.cumsum([0] + [len(f) for f in faces])
    linear_of = np.asarray(screen_linear, dtype=bool)[obj_of] if len(obj_of) else np.zeros(0, bool)
    t, det = _triangles(clip_tri, width, height)
    chunks = _chunks(_boxes(clip_tri, width, height, pairs_per_chunk), pairs_per_chunk)
    winners = _visible(t, chunks, obj_of, linear_of, width, height)
    return _payload(winners, t, det, obj_of, first, linear_of, width, height)


@dataclass
class RasterResult:
    image: np.ndarray  # (H, W, 4) float64
    fragments: Fragments
    meshes: list  # the float32 geometry.Mesh of each object


def raster_reference(scene: Scene) -> RasterResult:
    """Float64 image (H, W, 4) of a validated scene, with its fragments and meshes.

    It draws the scene in render space (:func:`wgshade.camera.render_space`), as the GPU does.
    """
    scene = render_space(scene)
    w, h = scene.render.width, scene.render.height
    check_memory(w * h * REFERENCE_BYTES_PER_PIXEL, f"{w} × {h} needs its float64 reference and budget",
                 key="render.width", file=scene.source)
    vp = view_projection(scene.camera, w, h)
    meshes = object_meshes(scene)
    clips = [np.c_[m.positions.astype(np.float64), np.ones(len(m.positions))] @ vp.T for m in meshes]
    frags = rasterize(clips, [m.faces.astype(np.int64) for m in meshes],
                      [o.interpolation == "screen" and o.shading != "flat" for o in scene.objects], w, h)
    image = np.zeros((h, w, 4))
    image[..., :3] = scene.render.background
    for k, (obj, mesh) in enumerate(zip(scene.objects, meshes, strict=True)):
        sel = frags.obj == k
        if not sel.any():
            continue
        tri, b = frags.tri[sel], frags.bary[sel]
        back = (~frags.front[sel] if scene.lighting.two_sided else np.zeros(len(tri), bool))[:, None]
        image[sel, :3] = shade_pixels(obj.shading, mesh, tri, b, back, obj.material, scene)
        image[sel, 3] = 1.0
    return RasterResult(image, frags, meshes)
