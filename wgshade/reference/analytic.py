"""The analytic reference: exact surfaces by ray casting, lit per pixel with exact normals.

This is the ground truth that tessellation and shading-mode errors are measured
against: the plane is exact, a sphere under any transform M (an ellipsoid) is
intersected exactly in object space, its normal M^-T·p renormalized, and a
torus by the real roots of its quartic, polished by Newton's method in float64,
its normal M^-T·∇F. Whatever an object's shading mode, it is lit per pixel here.
"""

from __future__ import annotations

import numpy as np

from ..errors import SceneError
from ..geometry.camera import pixel_centres_ndc, projection_matrix, view_matrix
from ..geometry.objects import model_matrix
from ..scene.expr import derivative, evaluate, parse
from ..scene.model import Scene
from .lighting import safe_normalize, shade


def camera_rays(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ray origins and unit directions (H·W, 3) through the pixel centres, and the
    view-space depth per unit of ray length (H·W,), for near/far clipping."""
    c, w, h = scene.camera, scene.render.width, scene.render.height
    x, y = (a.ravel() for a in pixel_centres_ndc(w, h))
    rot = view_matrix(c)[:3, :3]  # rows: right, up, back
    eye = np.asarray(c.eye, dtype=np.float64)
    aspect = w / h
    if c.fx is not None:  # intrinsics: each pixel centre back through the projection's rows
        p = projection_matrix(c, aspect, w, h)
        d_view = np.stack([(x + p[0, 2]) / p[0, 0], (y + p[1, 2]) / p[1, 1], -np.ones_like(x)], axis=1)
        d_view /= np.linalg.norm(d_view, axis=1, keepdims=True)
        origins = np.broadcast_to(eye, d_view.shape)
    elif c.projection == "perspective":
        t = np.tan(np.radians(c.fov_y) / 2.0)
        d_view = np.stack([x * t * aspect, y * t, -np.ones_like(x)], axis=1)
        d_view /= np.linalg.norm(d_view, axis=1, keepdims=True)
        origins = np.broadcast_to(eye, d_view.shape)
    else:
        half = c.height / 2.0
        o_view = np.stack([x * half * aspect, y * half, np.zeros_like(x)], axis=1)
        d_view = np.broadcast_to([0.0, 0.0, -1.0], o_view.shape)
        origins = eye + o_view @ rot
    return origins, d_view @ rot, -d_view[:, 2]


def _intersect(shape: str, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Ray parameters of the hits in object space: (N,) for a plane, (2, N) for a sphere; inf = none."""
    if shape == "plane":
        with np.errstate(divide="ignore", invalid="ignore"):
            th = -o[:, 2] / d[:, 2]
        p = o + th[:, None] * d
        hit = np.isfinite(th) & (np.abs(p[:, 0]) <= 1.0) & (np.abs(p[:, 1]) <= 1.0)
        return np.where(hit, th, np.inf)
    if shape == "sphere":
        a = np.einsum("ij,ij->i", d, d)
        b = np.einsum("ij,ij->i", o, d)
        c = np.einsum("ij,ij->i", o, o) - 1.0
        disc = b * b - a * c
        ok = disc >= 0
        sq = np.sqrt(np.where(ok, disc, 0.0))
        # numerically stable roots: q = −(b + sign(b)·√disc)
        q = -(b + np.copysign(sq, b))
        with np.errstate(divide="ignore", invalid="ignore"):
            r1, r2 = q / a, c / q
        return np.where(ok, np.stack([r1, r2]), np.inf)
    raise ValueError(shape)


def torus_roots(o: np.ndarray, d: np.ndarray, major: float, minor: float) -> np.ndarray:
    """Ray parameters (4, N) where o + t·d meets the torus (|p|² + R² − r²)² = 4R²(x² + y²)
    about the z axis; inf where a root is complex.

    The quartic's roots are the eigenvalues of its companion matrix (vectorized over
    rays), then polished by Newton steps on the quartic itself.
    """
    R2 = major * major
    a = np.einsum("ij,ij->i", d, d)
    b = 2.0 * np.einsum("ij,ij->i", o, d)
    c = np.einsum("ij,ij->i", o, o) + R2 - minor * minor
    coeffs = np.stack([a * a, 2.0 * a * b, b * b + 2.0 * a * c - 4.0 * R2 * (d[:, 0] ** 2 + d[:, 1] ** 2),
                       2.0 * b * c - 8.0 * R2 * (o[:, 0] * d[:, 0] + o[:, 1] * d[:, 1]),
                       c * c - 4.0 * R2 * (o[:, 0] ** 2 + o[:, 1] ** 2)], axis=1)
    out = np.full((4, len(o)), np.inf)
    # rays that miss the bounding sphere of radius R + r cannot hit
    bc = np.einsum("ij,ij->i", o, o) - (major + minor) ** 2
    near = (b * b / 4.0 - a * bc) >= 0
    if not near.any():
        return out
    k = coeffs[near] / coeffs[near, :1]
    companion = np.zeros((len(k), 4, 4))
    companion[:, 0, :] = -k[:, 1:]
    companion[:, [1, 2, 3], [0, 1, 2]] = 1.0
    roots = np.linalg.eigvals(companion)  # (n, 4) complex
    scale = 1.0 + np.abs(roots)
    real = np.abs(roots.imag) <= 1e-6 * scale
    t = roots.real.copy()
    for _ in range(3):  # Newton on the quartic, in float64
        p = (((k[:, :1] * t + k[:, 1:2]) * t + k[:, 2:3]) * t + k[:, 3:4]) * t + k[:, 4:5]
        dp = ((4.0 * k[:, :1] * t + 3.0 * k[:, 1:2]) * t + 2.0 * k[:, 2:3]) * t + k[:, 3:4]
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(dp != 0, p / dp, 0.0)
        t = t - np.where(np.isfinite(step), step, 0.0)
    out[:, near] = np.where(real, t, np.inf).T
    return out


def implicit_roots(obj, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Ray parameter (N,) of the first zero of f along o + t·d inside the bounds (inf: none).

    f is sampled at max(4·resolution, 256) points across the bounds box, the first sign
    change bracketed and bisected to float64 precision. Zeros closer together than the
    sampling step along a ray (grazing, thin features) can be missed: at silhouettes.
    """

    tree = parse(obj.f, ("x", "y", "z"))
    lo, hi = (np.asarray(b, dtype=np.float64) for b in obj.bounds)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - o) / d, (hi - o) / d
    t_in = np.nanmax(np.minimum(t1, t2), axis=1)
    t_out = np.nanmin(np.maximum(t1, t2), axis=1)
    out = np.full(len(o), np.inf)
    hit = (t_out > np.maximum(t_in, 0.0)) & np.isfinite(t_in) & np.isfinite(t_out)
    if not hit.any():
        return out
    idx = np.flatnonzero(hit)
    a, b = np.maximum(t_in[idx], 0.0), t_out[idx]
    n = max(4 * obj.resolution, 256)
    ts = a[:, None] + (b - a)[:, None] * np.linspace(0.0, 1.0, n)[None]

    def f_at(t, rows):
        p = o[rows, None, :] + t[..., None] * d[rows, None, :] if t.ndim == 2 else o[rows] + t[:, None] * d[rows]
        return evaluate(tree, {"x": p[..., 0], "y": p[..., 1], "z": p[..., 2]}) + np.zeros(t.shape)

    fs = f_at(ts, idx)
    change = (np.sign(fs[:, :-1]) != np.sign(fs[:, 1:])) & np.isfinite(fs[:, :-1]) & np.isfinite(fs[:, 1:])
    found = change.any(axis=1)
    k = np.argmax(change, axis=1)
    rows = idx[found]
    lo_t, hi_t = ts[found, k[found]], ts[found, k[found] + 1]
    f_lo = fs[found, k[found]]
    for _ in range(60):  # bisection to float64 precision
        mid = 0.5 * (lo_t + hi_t)
        f_mid = f_at(mid, rows)
        left = np.sign(f_mid) == np.sign(f_lo)
        lo_t, f_lo = np.where(left, mid, lo_t), np.where(left, f_mid, f_lo)
        hi_t = np.where(left, hi_t, mid)
    out[rows] = 0.5 * (lo_t + hi_t)
    return out


def implicit_gradient(obj, p: np.ndarray) -> np.ndarray:
    """∇f at points p (N, 3), from exact derivatives."""

    tree = parse(obj.f, ("x", "y", "z"))
    env = {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}
    return np.column_stack([evaluate(derivative(tree, k), env) + np.zeros(len(p)) for k in "xyz"])


def torus_gradient(p: np.ndarray, major: float, minor: float) -> np.ndarray:
    """∇F of F = (|p|² + R² − r²)² − 4R²(x² + y²): the outward normal direction, (N, 3)."""
    s = np.einsum("ij,ij->i", p, p) + major * major - minor * minor
    g = 4.0 * s[:, None] * p
    g[:, :2] -= 8.0 * major * major * p[:, :2]
    return g


def analytic_reference(scene: Scene) -> np.ndarray:
    """Float64 image (H, W, 4) of the exact surfaces of a validated scene.

    Objects without an exact form (meshes) are rejected: the raster reference
    covers them.
    """

    w, h = scene.render.width, scene.render.height
    origins, dirs, depth_per_t = camera_rays(scene)
    near, far = scene.camera.near, scene.camera.far
    best_t = np.full(len(dirs), np.inf)
    best_obj = np.full(len(dirs), -1)
    best_n = np.zeros_like(dirs)
    for k, obj in enumerate(scene.objects):
        if obj.shape not in ("plane", "sphere", "torus", "implicit"):
            raise SceneError(f"the analytic reference has no exact form for shape {obj.shape!r}",
                             key=f"object[{k}].shape", file=scene.source)
        m = model_matrix(obj.translate, obj.rotate, obj.scale)
        minv = np.linalg.inv(m)
        o_obj = origins @ minv[:3, :3].T + minv[:3, 3]
        d_obj = dirs @ minv[:3, :3].T
        if obj.shape == "plane":
            cand = _intersect("plane", o_obj, d_obj)[None]
        elif obj.shape == "torus":
            cand = torus_roots(o_obj, d_obj, obj.major, obj.minor)
        elif obj.shape == "implicit":
            cand = implicit_roots(obj, o_obj, d_obj)[None]
        else:
            cand = _intersect("sphere", o_obj, d_obj)
        # the nearest root inside the view volume (depth along the view axis in [near, far])
        depth = cand * depth_per_t[None]
        cand = np.where((depth >= near) & (depth <= far), cand, np.inf)
        t = cand.min(axis=0)
        closer = t < best_t
        if not closer.any():
            continue
        p_obj = o_obj[closer] + t[closer, None] * d_obj[closer]
        if obj.shape == "plane":
            n_obj = np.tile([0.0, 0.0, 1.0], (closer.sum(), 1))
        elif obj.shape == "torus":
            n_obj = torus_gradient(p_obj, obj.major, obj.minor)
        elif obj.shape == "implicit":
            n_obj = implicit_gradient(obj, p_obj)
        else:
            n_obj = p_obj
        best_n[closer] = safe_normalize(n_obj @ minv[:3, :3])  # (M^-T n) as a row vector
        best_t[closer] = t[closer]
        best_obj[closer] = k
    image = np.zeros((h * w, 4))
    image[:, :3] = scene.render.background
    for k, obj in enumerate(scene.objects):
        sel = best_obj == k
        if not sel.any():
            continue
        P = origins[sel] + best_t[sel, None] * dirs[sel]
        n = best_n[sel]
        if scene.lighting.two_sided:
            back = np.einsum("ij,ij->i", n, dirs[sel]) > 0
            n = np.where(back[:, None], -n, n)
        image[sel, :3] = shade(P, n, obj.material, scene)
        image[sel, 3] = 1.0
    return image.reshape(h, w, 4)
