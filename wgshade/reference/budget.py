"""The error budget: how far the GPU may be from the raster reference, per pixel and channel.

A first-order forward error analysis of the shader under the WGSL accuracy
rules, evaluated with the reference's own float64 intermediates. Every
constant below is derived in docs/error-budget.md; in short, with
EPS = 2^-23 (one ULP at 1.0):

- + − × are correctly rounded: EPS/2 relative each;
- x/y is 2.5 ULP, inverseSqrt 2 ULP, so normalize() is within NORMALIZE_ERR;
- pow(x, y) = exp2(y·log2 x): log2 is within 2^-21 absolute on [0.5, 2]
  (3 ULP elsewhere), exp2 within 3 + 2|y·log2 x| ULP; the specular factor's x^f for a
  whole f below 256 is raised by repeated squaring instead, within γ(f − 1);
- interpolation: plane equations set up in float64 on the host, rounded to float32
  and evaluated at dx, dy pixels from an anchor next to the triangle, each within
  PLANE_ERR · (|p_anchor| + |px·dx| + |py·dy|). Gouraud normalizes three weight planes
  and mixes its colours (:func:`interp_err`); Phong divides its attributes' planes by
  the weights' sum (:func:`attribute_err`);
- lavapipe flushes subnormals: an absolute floor of 2^-126 per term.

Where a discontinuity of the model (specular guard n·l = 0, spot cone edge)
lies within the input error of a pixel, the whole jump is allowed there.
"""

from __future__ import annotations

import numpy as np

from ..geometry.camera import render_space
from ..geometry.objects import flat_attributes, has_constant_normals
from ..scene.model import Light, Material, Scene
from .lighting import attenuation, dot, raised_whole, reflect_dir, safe_normalize, shade, spot_cos_cutoff
from .parts import by_parts

EPS = 2.0 ** -23
ROUND = EPS / 2  # one correctly rounded operation
NORMALIZE_ERR = 4 * EPS  # dot (1.5 EPS) → inverseSqrt (2 ULP, halved by the sqrt: 0.75 + 2) → × (0.5)
DOT_ERR = 1.5 * EPS  # dot of unit vectors: 3 products, 2 sums
PLANE_ERR = 2 * EPS  # per weight plane: 3 coefficients rounded once (EPS/2), 2 products and 2 sums (1.5 EPS)
MIX_ERR = 4.5 * EPS  # per mixed attribute: the weight (a reciprocal, 2.5 ULP, and a product), 3 products and 2 sums
LOG2_ABS = 2.0 ** -21
FLUSH = 2.0 ** -126


def pow_rel_err(x: np.ndarray, f: float) -> np.ndarray:
    """Relative error bound of WGSL pow(x, f) = exp2(f·log2 x) for 0 < x."""
    if f == 0.0:
        return np.zeros_like(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        lg = np.abs(np.log2(np.maximum(x, 1e-300)))
    log_err = np.where((x >= 0.5) & (x <= 2.0), LOG2_ABS, 3 * EPS * lg)
    arg_err = f * log_err + ROUND * f * lg
    return np.log(2.0) * arg_err + (3.0 + 2.0 * f * lg) * EPS


def whole_rel_err(e: int) -> float:
    """Relative error bound of pow_whole(x, e): each rounding of a product holding x^(2^k) is
    carried into the result 2^k times, and the roundings counted so add up to e − 1, so
    the result is x^e·Π(1 + δ_i), within γ(e − 1) = (e − 1)u / (1 − (e − 1)u), u = EPS/2."""
    n = (e - 1) * ROUND
    return n / (1.0 - n)


def specular_rel_err(x: np.ndarray, f: float) -> np.ndarray:
    """Relative error bound of specular_power(x, f) for 0 < x: pow_whole's for a whole f in
    [1, 256), else pow's."""
    if raised_whole(f):
        return np.full(np.shape(x), whole_rel_err(int(f)))
    return pow_rel_err(x, f)


def pow_err(x: np.ndarray, f: float, dx: np.ndarray, value: np.ndarray | None = None, *,
            rel=pow_rel_err) -> np.ndarray:
    """Absolute error bound of pow_guarded(x, f) (or, with ``rel`` = :func:`specular_rel_err`,
    of specular_power) given an input error dx (x ≥ 0); ``value``, where the caller has it,
    is that power in float64."""
    if f == 0.0:
        return np.zeros_like(x)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if value is None:
            value = np.where(x > 0, np.power(np.maximum(x, 0.0), f), 0.0)
        hi = np.power(np.maximum(x + dx, 0.0), f)  # f·x^(f−1)·dx, exact for f ≤ 1 too
    return np.maximum(hi - value, 0.0) + value * rel(x, f)


def light_budget(L: Light, m: Material, scene: Scene, P, n, dP, dn):
    """Contribution and its error bound of one light at points P with normals n.

    ``dP`` (N,) and ``dn`` (N,) bound the errors of the GPU's P and unit n.
    Returns ``(|contribution| (N, 3), bound (N, 3))``.
    """
    f = m.shininess
    ambient = np.asarray(m.ambient) * np.asarray(L.ambient)
    rd_id = np.abs(np.asarray(m.diffuse) * np.asarray(L.diffuse))
    rs_is = np.abs(np.asarray(m.specular) * np.asarray(L.specular))
    if L.type == "directional":
        d_ = np.asarray(L.direction, float)
        l = np.broadcast_to(-d_ / np.linalg.norm(d_), P.shape)
        dl = np.full(len(P), 2 * ROUND)  # the normalized direction, rounded to float32
        dist = None
    else:
        to_light = np.asarray(L.position) - P
        dist = np.sqrt(dot(to_light, to_light))
        l = safe_normalize(to_light)
        # position errors of P and the float32 light position, plus the subtraction
        rel = (dP + ROUND * np.linalg.norm(L.position)) / np.maximum(dist, 1e-300)
        dl = np.minimum(rel, 2.0) + NORMALIZE_ERR + ROUND
    eye, target = np.asarray(scene.camera.eye), np.asarray(scene.camera.target)
    if scene.lighting.viewer == "local":
        to_eye = eye - P
        v = safe_normalize(to_eye)
        dv = np.minimum((dP + ROUND * np.linalg.norm(eye)) / np.maximum(np.linalg.norm(to_eye, axis=1), 1e-300),
                        2.0) + NORMALIZE_ERR + ROUND
    else:
        v = np.broadcast_to((eye - target) / np.linalg.norm(eye - target), P.shape)
        dv = np.full(len(P), 2 * ROUND)
    nl = dot(n, l)
    dnl = dn + dl + DOT_ERR
    lam = np.maximum(nl, 0.0)
    diffuse = rd_id * lam[:, None]
    # ρd·Id is formed in float64 on the host and rounded once on upload; then one product
    b_diffuse = rd_id * dnl[:, None] + diffuse * 2 * ROUND
    if scene.lighting.model == "phong":
        x = np.maximum(dot(reflect_dir(n, l), v), 0.0)
        dx = 2 * dnl + 2 * dn + dl + dv + 3 * DOT_ERR  # r = 2(n·l)n − l, then r·v
    else:
        h_raw = l + v
        hl = np.linalg.norm(h_raw, axis=1)
        x = np.maximum(dot(n, h_raw / np.maximum(hl, 1e-300)[:, None]), 0.0)
        dx = dn + np.minimum((dl + dv) / np.maximum(hl, 1e-300), 2.0) + NORMALIZE_ERR + DOT_ERR
    lit = nl > 0
    S_near = np.where(x > 0, np.power(np.maximum(x, 0.0), f), 0.0) if f else np.ones_like(x)  # unguarded by n·l
    S = np.where(lit, S_near, 0.0)
    dS = np.where(lit, pow_err(x, f, dx, S_near, rel=specular_rel_err), 0.0)
    specular = rs_is * S[:, None]
    b_specular = rs_is * dS[:, None] + specular * 2 * ROUND
    # the guard n·l > 0 may flip within the error of n·l: allow the whole jump
    unsure = np.abs(nl) <= dnl
    b_specular = np.where(unsure[:, None], np.maximum(b_specular, rs_is * (S_near + dS)[:, None]), b_specular)
    bracket = np.abs(ambient) + diffuse + specular
    b_bracket = np.abs(ambient) * ROUND + b_diffuse + b_specular + bracket * 2 * ROUND
    factor = np.ones(len(P))
    b_factor_rel = np.zeros(len(P))
    if dist is not None:
        a = np.asarray(L.attenuation)
        att = attenuation(a, dist)
        den = a[0] + a[1] * dist + a[2] * dist * dist
        ddist = dP + ROUND * np.linalg.norm(L.position) + 5 * EPS * dist
        b_factor_rel += ((a[1] + 2 * a[2] * dist) * ddist + 3 * ROUND * den) / np.maximum(den, 1e-300) + 2.5 * EPS
        factor = factor * att
    b_abs_jump = np.zeros(len(P))
    if L.type == "spot":
        axis = np.asarray(L.direction, float)
        axis = axis / np.linalg.norm(axis)
        cos_cutoff, p = spot_cos_cutoff(L)
        cos_psi = dot(-l, axis)
        dcos = dl + 2 * ROUND + DOT_ERR
        inside = cos_psi > cos_cutoff
        sp = np.where(inside, np.power(np.maximum(cos_psi, 0.0), p) if p else 1.0, 0.0)
        dsp = np.where(inside, pow_err(np.maximum(cos_psi, 0.0), p, dcos), 0.0)
        b_factor_rel += np.where(sp > 0, dsp / np.maximum(sp, 1e-300), 0.0) + ROUND
        # the cone's edge within the error of cos ψ: allow the whole jump
        edge = np.abs(cos_psi - cos_cutoff) <= dcos + ROUND * abs(cos_cutoff)
        near = np.power(np.maximum(cos_psi, 0.0), p) if p else np.ones_like(cos_psi)
        b_abs_jump = np.where(edge, (near + dsp) * factor, 0.0)
        factor = factor * sp
    contribution = bracket * factor[:, None]
    bound = (b_bracket * factor[:, None] + contribution * (b_factor_rel[:, None] + 2 * ROUND)
             + bracket * b_abs_jump[:, None] + FLUSH)
    return contribution, bound


def shade_budget(P, n, m: Material, scene: Scene, dP, dn):
    """(|I| summed term by term (N, 3), error bound (N, 3)) of shade(P, n)."""
    base = np.abs(np.asarray(m.emission)) + np.abs(np.asarray(m.ambient) * np.asarray(scene.lighting.global_ambient))
    total = np.broadcast_to(base, P.shape).copy()
    bound = np.broadcast_to(base * ROUND + FLUSH, P.shape).copy()  # host-formed, rounded once
    for L in scene.lights:
        c, b = light_budget(L, m, scene, P, n, dP, dn)
        total += c
        bound += b
    # the running sum: one rounding per addition, each at most |partial sum|
    bound += total * (len(scene.lights) + 1) * ROUND
    return total, bound


def _by_triangle(tri: np.ndarray | None, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(the first pixel of each triangle seen, each pixel's index into those) for the
    pixels' triangle indices ``tri`` (N,); without them, each pixel its own triangle."""
    if tri is None:
        return np.arange(n), np.arange(n)
    first = np.full(tri.max(initial=-1) + 1, -1)
    first[tri[::-1]] = np.arange(len(tri))[::-1]  # the last write, the first pixel, wins
    seen = np.flatnonzero(first >= 0)
    slot = np.zeros(len(first), np.int64)
    slot[seen] = np.arange(len(seen))
    return first[seen], slot[tri]


def _weights(frag: dict, xy: np.ndarray):
    """The pixels' weights l_i (N, 3) as the GPU's planes have them (lambda'_i, or
    lambda'_i·w_i screen-linear; up to a scale that cancels); their gradients per triangle
    (T, 3, 2), the same at every pixel of one, with a pixel of each (T,) and the pixels' index
    into them (N,); and the offsets xy − anchor (N, 2) the fragment evaluates them at.
    ``frag["tri"]``, where given, names each pixel's triangle."""
    lam, linear = frag["plane"], frag["linear"]
    weights = np.where(linear[:, None], lam * frag["clip_w"], lam)
    rep, slot = _by_triangle(frag.get("tri"), len(lam))
    grad, clip_w = frag["plane_grad"][rep], frag["clip_w"][rep]
    wgrad = np.where(linear[rep][:, None, None], grad * clip_w[..., None], grad)
    return weights, wgrad, rep, slot, xy - frag["anchor"]


def _plane_magnitude(value: np.ndarray, slope: np.ndarray, d: np.ndarray) -> np.ndarray:
    """|p(anchor)| + |px·dx| + |py·dy| of planes whose value at offset ``d`` (N, 2) from the
    anchor is ``value`` (N, C), with gradients ``slope`` (N, C, 2). Returns (N, C)."""
    at_anchor = value - np.einsum("nck,nk->nc", slope, d)
    return np.abs(at_anchor) + np.einsum("nck,nk->nc", np.abs(slope), np.abs(d))


def interp_err(values: np.ndarray, frag: dict, xy: np.ndarray) -> np.ndarray:
    """Error bound of Gouraud's interpolation of per-vertex ``values`` (N, 3 vertices, C).

    ``frag`` holds the pixels' ``plane`` (N, 3), ``plane_grad`` (N, 3, 2), ``clip_w``
    (N, 3), ``linear`` (N,) and ``anchor`` (N, 2) from the rasterizer; ``xy`` (N, 2) are
    the pixel centres. The fragment evaluates each weight's plane l_i at xy − anchor
    (exact), normalizes b_i = l_i / Σ l_j and mixes A = Σ b_i·a_i (wgsl/interpolate.wgsl).
    To first order an error e_i of l_i moves A by e_i·(a_i − A)/Σ l_j, the rounding of the
    sum moves all b_i by the same factor, and the reciprocal and the mix add MIX_ERR of
    Σ |b_i·a_i|. The scale of the planes cancels, so the reference's lambda' serve.
    Returns (N, C).
    """
    weights, wgrad, _, slot, d = _weights(frag, xy)
    magnitude = _plane_magnitude(weights, wgrad[slot], d)  # (N, 3)
    total = weights.sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        b = weights / total[:, None]
        a = np.einsum("nv,nvc->nc", b, values)
        planes = np.einsum("nv,nvc->nc", PLANE_ERR * magnitude, np.abs(values - a[:, None, :]))
        sum_err = EPS * np.abs(weights).sum(axis=1)[:, None] * np.abs(a)
        err = (planes + sum_err) / np.abs(total)[:, None] + MIX_ERR * np.einsum("nv,nvc->nc", np.abs(b), np.abs(values))
    return np.nan_to_num(err, nan=np.inf)


def attribute_err(values: np.ndarray, frag: dict, xy: np.ndarray, *, divided: bool = True,
                  affine: bool = False) -> np.ndarray:
    """Error bound of Phong's interpolation of per-vertex ``values`` (N, 3 vertices, C):
    the host's plane of Σ a_i·l_i evaluated at xy − anchor, times 1 / (the plane of Σ l_i).

    Each plane is within PLANE_ERR of its magnitude |value at the anchor| + |∂x·dx| + |∂y·dy|;
    the reciprocal and its product add 3 EPS. ``divided=False``: the numerator alone, in
    units of the attribute (the normal, whose direction the sum does not change).
    ``affine``: the sum is constant and the host divided by it in float64 (the plane's own
    rounding covers it), so the fragment's plane is the attribute itself.
    Arguments as :func:`interp_err`; ``values`` are the same at every pixel of a triangle.
    Returns (N, C).
    """
    weights, wgrad, rep, slot, d = _weights(frag, xy)
    num = np.einsum("nv,nvc->nc", weights, values)
    slope = np.einsum("nvk,nvc->nck", wgrad, values[rep])[slot]  # per triangle
    num_m = _plane_magnitude(num, slope, d)
    total = weights.sum(axis=1)
    sum_m = _plane_magnitude(total[:, None], wgrad.sum(axis=1)[slot][:, None], d)[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        a = num / total[:, None]
        err = PLANE_ERR * num_m / np.abs(total)[:, None]
        if divided and not affine:
            err = err + np.abs(a) * (PLANE_ERR * sum_m / np.abs(total) + 3 * EPS)[:, None]
    return np.nan_to_num(err, nan=np.inf)


# --- one pair of functions per shading mode, as the reference's (modes.SHADE) -------------
# The first of each pair does the mode's once-per-vertex or per-face share; the second, per
# pixel, takes what it returned, the winning triangle and weights of each pixel, whether the
# pixel sees the back, the rasterizer's plane data and the pixel centres, and returns the
# (N, 3) bound.

def flat_budget_faces(obj, mesh, scene, behind: bool) -> tuple:
    """Each face's centroid and unit normal, in float64."""
    centroid, normal = (a.astype(np.float64) for a in flat_attributes(mesh))
    return centroid, safe_normalize(normal), obj.material, scene


def flat_budget(faces, tri, b, back, frag, xy) -> np.ndarray:
    """The face's colour, lit at its centroid: the lighting's own error, the normal normalized."""
    centroid, nn, material, scene = faces
    zeros = np.zeros(len(tri))
    return shade_budget(centroid[tri], np.where(back, -nn[tri], nn[tri]), material, scene, zeros,
                        zeros + NORMALIZE_ERR)[1]


def gouraud_budget_vertices(obj, mesh, scene, behind: bool) -> tuple:
    """Each vertex's bound and colour, lit with n (and −n with two-sided lighting)."""
    m, two_sided = obj.material, scene.lighting.two_sided
    P = mesh.positions.astype(np.float64)
    n = safe_normalize(mesh.normals.astype(np.float64))
    zeros = np.zeros(len(P))
    bnd_f = shade_budget(P, n, m, scene, zeros, zeros + NORMALIZE_ERR)[1]
    bnd_b = shade_budget(P, -n, m, scene, zeros, zeros + NORMALIZE_ERR)[1] if two_sided else bnd_f
    ref_f = shade(P, n, m, scene)
    ref_b = shade(P, -n, m, scene) if two_sided else ref_f
    return mesh.faces, bnd_f, bnd_b, ref_f, ref_b


def gouraud_budget(vertices, tri, b, back, frag, xy) -> np.ndarray:
    """The vertices' bounds mixed with |weights|, plus the interpolation of their colours."""
    faces, bnd_f, bnd_b, ref_f, ref_b = vertices
    idx = faces[tri]
    bnd = np.where(back, np.einsum("ni,nic->nc", np.abs(b), bnd_b[idx]), np.einsum("ni,nic->nc", np.abs(b), bnd_f[idx]))
    colours = np.where(back[..., None], ref_b[idx], ref_f[idx])
    return bnd + interp_err(colours, frag, xy)


def affine(obj, scene: Scene) -> bool:
    """Whether the weights' sum is constant over each of ``obj``'s triangles, so that the GPU
    divides by it once on the host and not per pixel: where the interpolation is affine in
    the pixel position, screen-linear or, under an orthographic camera, every vertex's w = 1.
    Derived here from that definition; tests/test_budget.py holds it to the shader path's."""
    return obj.interpolation == "screen" or scene.camera.projection == "orthographic"


def phong_budget_vertices(obj, mesh, scene, behind: bool) -> tuple:
    """What Phong interpolates, in float64, and how (affine, constant normals)."""
    return (mesh.faces, mesh.positions.astype(np.float64), mesh.normals.astype(np.float64), obj.material, scene,
            affine(obj, scene), has_constant_normals(obj))


def phong_budget(vertices, tri, b, back, frag, xy) -> np.ndarray:
    """The lighting's error at the pixel, fed the interpolated position's and normal's."""
    faces, positions, normals, material, scene, affine, constant_normals = vertices
    idx = faces[tri]
    Pv = positions[idx]
    nv = normals[idx]
    P = np.einsum("ni,nic->nc", b, Pv)
    n_raw = np.einsum("ni,nic->nc", b, nv)
    n_len = np.linalg.norm(n_raw, axis=1)
    n = safe_normalize(n_raw)
    n = np.where(back, -n, n)
    dP = np.linalg.norm(attribute_err(Pv, frag, xy, affine=affine), axis=1)
    if constant_normals:  # passed flat: the vertex normal itself
        dn = np.full(len(tri), NORMALIZE_ERR)
    else:
        dn = np.minimum(np.linalg.norm(attribute_err(nv, frag, xy, divided=False), axis=1)
                        / np.maximum(n_len, 1e-300), 2.0) + NORMALIZE_ERR
    return shade_budget(P, n, material, scene, dP, dn)[1]


BUDGET = {"flat": (flat_budget_faces, flat_budget), "gouraud": (gouraud_budget_vertices, gouraud_budget),
          "phong": (phong_budget_vertices, phong_budget)}


def raster_budget(scene: Scene, meshes, frags) -> np.ndarray:
    """(H, W, 3) error bound of the GPU against the raster reference."""
    scene = render_space(scene)  # the coordinates the GPU rounds to float32
    h, w = frags.covered.shape
    out = np.zeros((h, w, 3))
    for k, (obj, mesh) in enumerate(zip(scene.objects, meshes, strict=True)):
        sel = frags.obj == k
        if not sel.any():
            continue
        tri, b = frags.tri[sel], frags.bary[sel]
        rows, cols = np.nonzero(sel)
        xy = np.stack([cols + 0.5, rows + 0.5], axis=1)
        frag = {name: getattr(frags, name)[sel] for name in ("plane", "plane_grad", "clip_w", "linear", "anchor", "tri")}
        back = (~frags.front[sel] if scene.lighting.two_sided else np.zeros(len(tri), bool))[:, None]
        out[sel] = _in_parts(BUDGET[obj.shading], obj, mesh, tri, b, back, frag, xy, scene)
    return out


def _in_parts(bound, obj, mesh, tri, b, back, frag, xy, scene) -> np.ndarray:
    """The mode's once-per-mesh stage, then its pixels' bounds in consecutive parts, in
    threads (:func:`parts.by_parts`): each pixel's bound depends on that pixel alone, so the
    result is the same."""
    per_mesh, per_pixel = bound
    done = per_mesh(obj, mesh, scene, bool(back.any()))
    return by_parts(lambda p: per_pixel(done, tri[p], b[p], back[p], {k: v[p] for k, v in frag.items()}, xy[p]),
                    len(tri))
