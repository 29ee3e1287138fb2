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

:func:`weight_planes` and :func:`attribute_planes` are the definitions, from clip space.
A camera move sets up the same planes from what does not depend on the camera
(:class:`TriangleLines`): each edge as a line in Plücker coordinates, so that the adjugate
is one matrix product per camera (the Cauchy–Binet formula). That is faster and no less
accurate; tests/test_setup.py holds the two forms to each other. What is per vertex is worked
out once per camera (:class:`CameraVertices`), and the triangles are set up a part at a time
(:func:`part_planes`), with the same bits as all at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_J, _K = [1, 2, 0], [2, 0, 1]  # the edge opposite vertex i runs from vertex j to vertex k
_PAIRS = [(0, 1), (0, 2), (1, 2), (0, 3), (1, 3), (2, 3)]  # Plücker coordinates of 4-vectors


def _anchors(in_front: np.ndarray, sx: np.ndarray, sy: np.ndarray, width: int, height: int) -> np.ndarray:
    """(2, T) anchors from whether each triangle is in front of the eye (T,) and its corners'
    x/w and y/w (3 vertices, T), as :func:`anchors` defines them."""
    with np.errstate(invalid="ignore", over="ignore"):
        centroid = ((sx.sum(axis=0) / 3.0 + 1.0) * (width / 2.0), (1.0 - sy.sum(axis=0) / 3.0) * (height / 2.0))
    out = np.empty((2, in_front.shape[0]))
    for axis, (c, size) in enumerate(zip(centroid, (width, height), strict=True)):
        # fmax and fmin take a NaN centroid (a vertex at infinity) to the first pixel
        out[axis] = np.where(in_front, np.fmin(np.fmax(np.floor(c) + 0.5, 0.5), size - 0.5), size / 2.0)
    return out


def _projected(x: np.ndarray, y: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x/w and y/w, whatever the shape (a vertex at or behind the eye gives Inf or NaN)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return x / w, y / w


def _columns(clip: np.ndarray) -> np.ndarray:
    """(3, 3, T): x, y and w of each triangle's vertices, as (coordinate, vertex, triangle)."""
    return np.ascontiguousarray(clip[..., [0, 1, 3]].transpose(2, 1, 0))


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
    x, y, w = _columns(clip)
    return _anchors((w > 0).all(axis=0), *_projected(x, y, w), width, height).T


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
    x, y, w = _columns(clip)  # (3 vertices, T) each
    adjugate = (y[_J] * w[_K] - w[_J] * y[_K],  # row i of the adjugate: c_j × c_k
                w[_J] * x[_K] - x[_J] * w[_K],
                x[_J] * y[_K] - y[_J] * x[_K])
    det = x[0] * adjugate[0][0] + y[0] * adjugate[1][0] + w[0] * adjugate[2][0]
    n2 = x * x + y * y + w * w
    anchor = _anchors((w > 0).all(axis=0), *_projected(x, y, w), width, height)
    planes = _scaled_planes(adjugate, det, n2[0] * n2[1] * n2[2], anchor, w if linear else None, width, height)
    return np.concatenate([anchor, planes.reshape(9, -1)]).T


def _scaled_planes(adjugate: tuple, det: np.ndarray, n2: np.ndarray, anchor: np.ndarray, w: np.ndarray | None,
                   width: int, height: int) -> np.ndarray:
    """:func:`weight_planes` (vertex, [value, ddx, ddy], T) from the adjugate's rows (ax, ay,
    aw; each (3 vertices, T)), det(M) and the product of the corners' |c|² (T each), the
    anchors (2, T) and, for screen-linear weights, the corners' w (3 vertices, T)."""
    ax, ay, aw = adjugate
    if w is not None:
        ax, ay, aw = ax * w, ay * w, aw * w
    nx = 2.0 * anchor[0] / width - 1.0
    ny = 1.0 - 2.0 * anchor[1] / height
    planes = np.empty((3, 3, det.shape[0]))  # (vertex, [value, ddx, ddy], T)
    value = np.multiply(ax, nx, out=planes[:, 0])
    value += ay * ny
    value += aw
    np.multiply(ax, 2.0 / width, out=planes[:, 1])
    np.multiply(ay, -2.0 / height, out=planes[:, 2])
    flat = planes.reshape(9, det.shape[0])
    scale = np.abs(flat).max(axis=0)
    # degenerate: det is rounding noise (e.g. two vertices equal on screen; Σ e_j would be 0)
    ok = np.isfinite(scale) & (scale > 0) & (det * det > 1e-24 * n2)
    flat /= np.where(ok, scale * np.sign(det), 1.0)
    if not ok.all():
        flat[:, ~ok] = np.array([1.0, 0.0, 0.0] * 3)[:, None]
    return planes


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


# --- the same planes for a moving camera -------------------------------------------------


@dataclass
class TriangleLines:
    """What of a mesh's set-up does not depend on the camera.

    With p̃ = (p, 1), c = A·p̃ for the clip matrix's rows x, y, w (A, 3×4), and the edge
    opposite vertex i as the line L_i = p̃_j ∧ p̃_k (6 Plücker coordinates), the Cauchy–Binet
    formula gives the adjugate's row c_j × c_k = G(A)·L_i, where G holds A's 2×2 minors
    (:func:`clip_minors`).

    The lines keep what the clip-space form loses: the products of float32 coordinates are
    exact in float64, so each coordinate is rounded once, and the edge vectors p_j − p_k are
    exact; the clip-space form rounds every c first and then cancels it in c_j × c_k.

    Attributes
    ----------
    corners : (3, T) intp
        The vertex indices, vertex-major.
    lines : (6, 3T) float64
        Column v·T + t: L of the edge opposite vertex v of triangle t.
    values : (3, C, T) float32 or None
        The attributes at each vertex of each triangle, as the GPU has them (exact in the
        float64 products they enter; half the memory of float64).
    extent : (3,) float64
        The largest |coordinate| of the vertices along each axis (:func:`corner_slack`).
    """

    corners: np.ndarray
    lines: np.ndarray
    values: np.ndarray | None = None
    extent: np.ndarray | None = None


def triangle_lines(positions: np.ndarray, faces: np.ndarray, values: np.ndarray | None = None) -> TriangleLines:
    """The camera-independent part of the set-up (:class:`TriangleLines`).

    Parameters
    ----------
    positions : (N, 3) float32
        Vertices, as the GPU draws them.
    faces : (T, 3) int
    values : (N, C) float32, optional
        Per-vertex attributes whose planes Phong interpolates (positions and normals).
    """
    corners = np.ascontiguousarray(np.asarray(faces, dtype=np.intp).T)
    p = np.ascontiguousarray(positions.T, dtype=np.float64).take(corners, axis=1)  # (coordinate, vertex, T)
    pj, pk = p[:, _J], p[:, _K]
    lines = np.empty((6, *p.shape[1:]))  # (6, vertex, T)
    for row, (a, b) in enumerate(_PAIRS[:3]):
        np.multiply(pj[a], pk[b], out=lines[row])
        lines[row] -= pj[b] * pk[a]
    np.subtract(pj, pk, out=lines[3:])  # the pairs with w, which is 1: exact differences
    per_corner = None if values is None else np.ascontiguousarray(
        np.ascontiguousarray(values.T).take(corners, axis=1).transpose(1, 0, 2))  # C-ordered: parts are taken from it
    extent = np.abs(positions).max(axis=0, initial=0.0).astype(np.float64)
    return TriangleLines(corners, lines.reshape(6, -1), per_corner, extent)


def clip_minors(vp: np.ndarray) -> np.ndarray:
    """(3, 6) float64: G(A) for the view-projection ``vp`` (4×4): row r holds the 2×2 minors
    of the two rows of A whose product gives the adjugate's component r (ax from y and w,
    ay from w and x, aw from x and y), over the column pairs of :data:`_PAIRS`."""
    rx, ry, rw = vp[0], vp[1], vp[3]
    return np.array([[r[a] * s[b] - r[b] * s[a] for a, b in _PAIRS] for r, s in ((ry, rw), (rw, rx), (rx, ry))])


@dataclass
class CameraPlanes:
    """One camera's set-up of a mesh, component-major (the triangle last).

    Attributes
    ----------
    anchor : (2, T) float64
    weights : (3, 3, T) float64
        Per vertex, its weight's plane: value at the anchor, d/dx, d/dy (:func:`weight_planes`).
    total : (3, T) float64
        The plane of the weights' sum (:func:`denominator_plane`).
    attributes : (3, C, T) float64 or None
        The planes of the attributes times the weights' sum (:func:`attribute_planes`).
    """

    anchor: np.ndarray
    weights: np.ndarray
    total: np.ndarray
    attributes: np.ndarray | None


@dataclass
class CameraVertices:
    """What of one camera's set-up is per vertex, worked out once for every part of a mesh.

    Attributes
    ----------
    x, y, w : (N,) float64
        The clip coordinates.
    n2 : (N,) float64
        x² + y² + w².
    sx, sy : (N,) float64
        x/w and y/w.
    minors : (3, 6) float64
        :func:`clip_minors` of the view-projection.
    """

    x: np.ndarray
    y: np.ndarray
    w: np.ndarray
    n2: np.ndarray
    sx: np.ndarray
    sy: np.ndarray
    minors: np.ndarray


def camera_vertices(clip: np.ndarray, vp: np.ndarray) -> CameraVertices:
    """:class:`CameraVertices` from the clip-space vertices (N, 4) and the view-projection
    (4×4) that gave them."""
    x, y, w = clip.T[[0, 1, 3]]
    return CameraVertices(x, y, w, x * x + y * y + w * w, *_projected(x, y, w), clip_minors(vp))


SNAP = 1.0 / 16.0  # px: Vulkan's least subpixel precision (4 bits) moves a snapped corner by less
_U = 2.0 ** -24  # float32's unit roundoff


def corner_slack(camera: CameraVertices, extent: np.ndarray, vp: np.ndarray, width: int, height: int) -> float:
    """How far, in pixels along x or y, the GPU may put any corner of a mesh from where the
    float64 set-up puts it (inf unless every vertex is in front of the eye).

    The vertex stage forms fl32(vp)·p in float32: each clip coordinate c_r is off by at most
    5u·S_r, S_r = Σ_c |vp_rc|·|p_c| + |vp_r3| (u for the matrix's rounding, γ4 ≈ 4u for the
    sum of four products), and S_r is at most that sum over the mesh's ``extent``. Then
    x/w is off by (δx + |x/w|·δw)/w, plus u·|x/w| for the division, which times W/2 is
    pixels; the viewport transform and the rasterizer's float steps add a few u of the
    pixel coordinate (4u·(|x/w| + 2)·W/2 is taken); snapping to the subpixel grid adds
    :data:`SNAP`.

    Parameters
    ----------
    extent : (3,) float64
        The largest |coordinate| of the mesh's vertices along each axis.
    """
    w_min = camera.w.min(initial=np.inf)
    if not w_min > 0.0:
        return np.inf
    s = np.einsum("rc,c->r", np.abs(vp[[0, 1, 3], :3]), extent) + np.abs(vp[[0, 1, 3], 3])
    worst = 0.0
    for ndc, s_r, size in ((camera.sx, s[0], width), (camera.sy, s[1], height)):
        top = np.abs(ndc).max(initial=0.0)
        off = 5.0 * _U * (s_r + top * s[2]) / w_min + _U * top + 4.0 * _U * (top + 2.0)
        worst = max(worst, off * size / 2.0)
    return SNAP + worst


CLIPPED = 16  # the outcode bit of a vertex that may be clipped: not inside the view volume


def outcodes(camera: CameraVertices, z: np.ndarray, width: int, height: int, slack: float) -> np.ndarray | None:
    """(N,) uint8: one bit for each edge of the image that a vertex lies beyond by more than
    ``slack`` pixels (1, 2, 4, 8: right, left, top, bottom), and :data:`CLIPPED` for a vertex
    not strictly inside the view volume (|x|, |y| < w, 0 < z < w); None where no vertex has
    a bit, or where a vertex is at or behind the eye (an infinite slack).

    Pixel centres lie within 1 − 1/W of the image's centre in NDC, and a corner moves by at
    most 2·slack/W, so a triangle whose three corners share an edge's bit covers no pixel
    centre however the GPU rounds them (:func:`may_be_drawn`).

    Parameters
    ----------
    z : (N,) float64
        The clip-space z of the vertices.
    """
    if not np.isfinite(slack):
        return None
    codes = np.zeros(camera.sx.shape, np.uint8)
    bit = 1
    for ndc, size in ((camera.sx, width), (camera.sy, height)):
        edge = 1.0 - (1.0 - 2.0 * slack) / size
        for beyond in (ndc > edge, ndc < -edge):
            codes[beyond] |= bit
            bit <<= 1
    inside = (np.abs(camera.sx) < 1.0) & (np.abs(camera.sy) < 1.0) & (z > 0.0) & (z < camera.w)
    codes[~inside] |= CLIPPED
    return codes if codes.any() else None


def may_be_drawn(camera: CameraVertices, corners: np.ndarray, width: int, height: int, slack: float, *,
                 culled: bool, codes: np.ndarray | None) -> np.ndarray | None:
    """(T,) bool: the triangles that the GPU may draw a fragment of; the others need no
    set-up. None where that is every triangle.

    A triangle is left out when its three corners lie beyond the same edge of the image
    (``codes``, from :func:`outcodes`), or when it is a sure back face of a pipeline that
    culls them (``culled``) and no corner of it may be clipped (a clipped piece is a new
    polygon, whose corners the GPU works out in float32; Vulkan lets it take its facing from
    that piece).

    Back faces: with the edges a = c1 − c0 and b = c2 − c0 in pixels (y up), twice the
    signed area a × b is positive seen from the front, as det(M) is. Moving each corner by
    up to ``slack`` pixels along x and y (:func:`corner_slack`) moves it by at most
    2·slack·(|a|₁ + |b|₁) + 8·slack²; the GPU's own float32 products and difference add
    at most 4u·(|a_x·b_y| + |a_y·b_x|). A triangle is left out only when its area lies
    below minus all that. Nothing is left out unless every vertex is in front of the eye
    (a finite slack).

    Parameters
    ----------
    corners : (3, T) int
        The vertex indices, vertex-major.
    """
    if not np.isfinite(slack):
        return None
    keep = None
    if codes is not None:
        c = codes.take(corners)
        keep = (c[0] & c[1] & c[2] & ~np.uint8(CLIPPED)) == 0
    if culled:
        front = _may_face_front(camera, corners, width, height, slack)
        if codes is not None:
            front |= ((c[0] | c[1] | c[2]) & CLIPPED) != 0
        keep = front if keep is None else keep & front
    return None if keep is None or keep.all() else keep


def _may_face_front(camera: CameraVertices, corners: np.ndarray, width: int, height: int,
                    slack: float) -> np.ndarray:
    """(T,) bool: not a sure back face (:func:`may_be_drawn`)."""
    x, y = camera.sx.take(corners), camera.sy.take(corners)  # (vertex, T), NDC
    ax, ay, bx, by = x[1] - x[0], y[1] - y[0], x[2] - x[0], y[2] - y[0]
    p, q = ax * by, ay * bx
    # all of it over (W/2)·(H/2), a pixel's area in NDC
    hw, hh = width / 2.0, height / 2.0
    margin = np.abs(ax) + np.abs(bx)
    margin *= 2.0 * slack / hh
    margin += (np.abs(ay) + np.abs(by)) * (2.0 * slack / hw) + 8.0 * slack * slack / (hw * hh)
    margin += 4.0 * _U * (np.abs(p) + np.abs(q))
    with np.errstate(invalid="ignore"):
        return ~(p - q < -margin)


def camera_planes(lines: TriangleLines, clip: np.ndarray, vp: np.ndarray, width: int, height: int, *,
                  linear: bool = False) -> CameraPlanes:
    """:func:`weight_planes`, :func:`denominator_plane` and :func:`attribute_planes` from the
    lines, for one camera.

    Parameters
    ----------
    lines : TriangleLines
    clip : (N, 4) float64
        The clip-space vertices, ``positions·vp[:, :3]ᵀ + vp[:, 3]``.
    vp : (4, 4) float64
        The view-projection that gave ``clip``.
    linear : bool
        Screen-linear weights.
    """
    return part_planes(lines, camera_vertices(clip, vp), width, height, linear=linear)


def part_planes(lines: TriangleLines, camera: CameraVertices, width: int, height: int, *, linear: bool = False,
                part: slice = slice(None)) -> CameraPlanes:
    """:func:`camera_planes` of the triangles ``part`` (a slice of them, component-major
    like :class:`CameraPlanes`): each triangle's planes are its own, so a mesh set up in parts
    gets the same bits as in one, and its temporaries stay small (:data:`PART`)."""
    corners = _columns_of(lines.corners, part)
    first = corners[0]
    adjugate = _times(camera.minors, _columns_of(lines.lines.reshape(6, 3, -1), part))  # (component, vertex, T)
    det = camera.x.take(first) * adjugate[0][0] + camera.y.take(first) * adjugate[1][0] \
        + camera.w.take(first) * adjugate[2][0]
    squares = camera.n2.take(corners)
    anchor = _anchors((camera.w > 0).take(corners).all(axis=0), camera.sx.take(corners), camera.sy.take(corners),
                      width, height)
    weights = _scaled_planes(tuple(adjugate), det, squares[0] * squares[1] * squares[2], anchor,
                             camera.w.take(corners) if linear else None, width, height)
    values = None if lines.values is None else _columns_of(lines.values, part)
    attributes = None if values is None else np.einsum("irt,ict->rct", weights, values)
    return CameraPlanes(anchor, weights, weights.sum(axis=0), attributes)


def _columns_of(a: np.ndarray, part: slice | np.ndarray) -> np.ndarray:
    """``a[..., part]``, C-ordered (indexing by a list of triangles: einsum 13× slower)."""
    return a[..., part] if isinstance(part, slice) else a.take(part, axis=-1)


def _times(g: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """g @ rows without BLAS: its threads would spin beside lavapipe's rasterizer threads
    while the previous frame draws (measured: 1.9× instead of 1.4× the bare pipeline per
    frame of an orbit), and its kernels round differently from one CPU to the next."""
    return np.einsum("rl,l...->r...", g, rows)
