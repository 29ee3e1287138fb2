"""The built-in shapes and their normals: plane, UV sphere, torus, parametric surfaces (∂P/∂u ×
∂P/∂v) and implicit ones (∇F, polygonized by marching cubes), and midpoint subdivision.

Everything here is float64 in object space."""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import SceneError
from ..scene.expr import derivative, evaluate, parse
from ..scene.model import Object


def plane(segments: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The square [−1, 1]² at z = 0, normal +z, as segments² quads of two triangles."""
    t = np.linspace(-1.0, 1.0, segments + 1)
    x, y = np.meshgrid(t, t)  # row = y index
    vertices = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    normals = np.tile([0.0, 0.0, 1.0], (len(vertices), 1))
    i, j = np.meshgrid(np.arange(segments), np.arange(segments), indexing="ij")
    a = (i * (segments + 1) + j).ravel()  # lower-left corner of each quad
    b, c, d = a + 1, a + segments + 2, a + segments + 1
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return vertices, normals, faces


def plane_corners(segments: int) -> np.ndarray:
    """(4,) indices of :func:`plane`'s corners (−1, −1), (1, −1), (1, 1), (−1, 1), in turn
    round the square (subdivision appends vertices, so they stay)."""
    s = segments + 1
    return np.array([0, s - 1, s * s - 1, s * (s - 1)])


def sphere(segments: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """trimesh's UV sphere, ``segments`` around and ``segments // 2`` (at least 3) from pole to pole."""
    import trimesh  # noqa: PLC0415 (heavy, 0.3 s: imported where first needed)

    # trimesh returns no triangles for 2 rows, which segments 3-5 used to ask for
    m = trimesh.creation.uv_sphere(radius=1.0, count=[max(segments // 2, 3), segments])
    vertices = np.asarray(m.vertices, dtype=np.float64)
    normals = vertices / np.linalg.norm(vertices, axis=1, keepdims=True)  # exact sphere normals
    return vertices, normals, np.asarray(m.faces, dtype=np.int64)


def torus(major: float, minor: float, around: int, tube: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The torus about the z axis, P(u, v) = ((R + r cos v) cos u, (R + r cos v) sin u, r sin v),
    with its exact normals (cos v cos u, cos v sin u, sin v); ``around`` × ``tube`` quads."""
    u = np.linspace(0.0, 2.0 * np.pi, around, endpoint=False)
    v = np.linspace(0.0, 2.0 * np.pi, tube, endpoint=False)
    uu, vv = (a.ravel() for a in np.meshgrid(u, v, indexing="ij"))  # vertex (i, j) at i * tube + j
    normals = np.column_stack([np.cos(vv) * np.cos(uu), np.cos(vv) * np.sin(uu), np.sin(vv)])
    ring = major + minor * np.cos(vv)
    vertices = np.column_stack([ring * np.cos(uu), ring * np.sin(uu), minor * np.sin(vv)])
    i, j = (a.ravel() for a in np.meshgrid(np.arange(around), np.arange(tube), indexing="ij"))
    a = i * tube + j
    b = ((i + 1) % around) * tube + j
    c = ((i + 1) % around) * tube + (j + 1) % tube
    d = i * tube + (j + 1) % tube
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])  # outward: u then v
    return vertices, normals, faces


def unit(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (N, 3) normalized; a zero (or non-finite) row stays zero, never NaN."""
    v = np.where(np.isfinite(v), v, 0.0)
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(length > 1e-300, v / np.where(length > 1e-300, length, 1.0), 0.0)


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Cross products of the triangles' edges (F, 3), unnormalized (their length is twice the area)."""
    tri = vertices[faces]
    return np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])


def _unit_with_fallback(normals: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals; where a normal is zero, the area-weighted mean of its triangles' normals."""
    normals = np.where(np.isfinite(normals), normals, 0.0)
    zero = np.linalg.norm(normals, axis=1) <= 1e-300
    if zero.any():
        acc = np.zeros_like(vertices)
        fn = face_normals(vertices, faces)
        for k in range(3):
            np.add.at(acc, faces[:, k], fn)
        normals = np.where(zero[:, None], acc, normals)
    return unit(normals)


def _finite(values: np.ndarray, key: str, where) -> np.ndarray:
    """``values`` if all finite; else a SceneError at ``key`` saying ``where(index)`` it is not."""
    bad = ~np.isfinite(values)
    if bad.any():
        raise SceneError(f"is not finite at {where(np.argmax(bad))}", key=key)
    return values


def parametric(obj: Object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """P(u, v) on a (nu + 1) × (nv + 1) grid, with normals m = ∂P/∂u × ∂P/∂v from exact
    derivatives of the expressions. Where m vanishes (a pole, a degenerate edge) the normal
    is its limit, taken one-sidedly towards the middle of the domain: m at (u ± δu, v ± δv),
    δ = 1e-7 of the range, normalized; where even that vanishes, the mean of the adjacent
    grid-quad normals; where that vanishes too, 0 (lit by the base colour only), never NaN.
    Triangles wind with m, so front faces are where m points."""

    nu, nv = obj.segments
    (u0, u1), (v0, v1) = obj.u, obj.v
    uu, vv = (a.ravel() for a in np.meshgrid(np.linspace(u0, u1, nu + 1), np.linspace(v0, v1, nv + 1),
                                             indexing="ij"))
    trees = {k: parse(getattr(obj, k), ("u", "v")) for k in "xyz"}
    du = [derivative(trees[k], "u") for k in "xyz"]
    dv = [derivative(trees[k], "v") for k in "xyz"]

    def at(u, v):
        env = {"u": u, "v": v}
        P = np.column_stack([np.broadcast_to(evaluate(trees[k], env), u.shape) for k in "xyz"])
        Pu = np.column_stack([np.broadcast_to(evaluate(d, env), u.shape) for d in du])
        Pv = np.column_stack([np.broadcast_to(evaluate(d, env), u.shape) for d in dv])
        return P, Pu, Pv

    def normal(Pu, Pv):
        # an infinite derivative (sqrt(u) at 0) makes inf·0 here: such normals are replaced below
        with np.errstate(invalid="ignore", over="ignore"):
            return np.cross(Pu, Pv)

    P, Pu, Pv = at(uu, vv)
    for i, k in enumerate("xyz"):  # before anything is derived from the positions
        _finite(P[:, i], k, lambda j: f"u = {uu[j]:g}, v = {vv[j]:g}")
    m = normal(Pu, Pv)
    with np.errstate(invalid="ignore", over="ignore"):  # inf·0 again: a degenerate normal
        scale = np.linalg.norm(Pu, axis=1) * np.linalg.norm(Pv, axis=1)
        length = np.linalg.norm(m, axis=1)
    degenerate = ~np.isfinite(length) | (length <= 1e-12 * np.maximum(scale, 1e-300)) | (length == 0)
    if degenerate.any():
        idx = np.flatnonzero(degenerate)
        cu, cv = (u0 + u1) / 2, (v0 + v1) / 2
        su = np.sign(cu - uu[idx]) * 1e-7 * abs(u1 - u0)
        sv = np.sign(cv - vv[idx]) * 1e-7 * abs(v1 - v0)
        m[idx] = normal(*at(uu[idx] + su, vv[idx] + sv)[1:])
    grid = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
    a, b = grid[:-1, :-1].ravel(), grid[1:, :-1].ravel()
    c, d = grid[1:, 1:].ravel(), grid[:-1, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    if (u1 - u0) * (v1 - v0) < 0:
        faces = faces[:, ::-1]
    return P, _unit_with_fallback(m, P, faces), faces


def implicit(obj: Object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The surface f = 0 inside ``bounds``, polygonized by scikit-image's marching cubes at
    ``resolution`` cells along the longest side. Vertex normals are ∇f (exact derivatives),
    normalized, towards increasing f; where ∇f vanishes, the mesh's own angle-weighted normal;
    triangles wind with the normals."""
    from skimage.measure import marching_cubes  # noqa: PLC0415 (heavy: imported where first needed)


    lo, hi = (np.asarray(b, dtype=np.float64) for b in obj.bounds)
    h = (hi - lo).max() / obj.resolution
    counts = np.maximum(np.ceil((hi - lo) / h).astype(int) + 1, 2)
    axes = [np.linspace(lo[k], hi[k], counts[k]) for k in range(3)]
    tree = parse(obj.f, ("x", "y", "z"))
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    values = np.broadcast_to(evaluate(tree, {"x": X, "y": Y, "z": Z}), X.shape)
    flat = values.ravel()
    _finite(flat, "f", lambda j: f"x = {X.ravel()[j]:g}, y = {Y.ravel()[j]:g}, z = {Z.ravel()[j]:g}")
    if not (flat.min() < 0.0 < flat.max()):
        raise SceneError(f"has no zero inside bounds: it ranges over [{flat.min():g}, {flat.max():g}] there "
                         f"(at resolution {obj.resolution})", key="f")
    spacing = tuple((hi - lo) / (counts - 1))
    with warnings.catch_warnings():
        # scikit-image 0.26 sets ndarray.shape, which NumPy 2.5 deprecates: 59 warnings a call
        # on Python 3.13. That message only; tests/test_geometry.py runs this under -W error.
        warnings.filterwarnings("ignore", message="Setting the shape on a NumPy array",
                                category=DeprecationWarning)
        verts, faces, _, _ = marching_cubes(np.ascontiguousarray(values), level=0.0, spacing=spacing)
    verts = verts + lo
    env = {"x": verts[:, 0], "y": verts[:, 1], "z": verts[:, 2]}
    g = np.column_stack([np.broadcast_to(evaluate(derivative(tree, k), env), (len(verts),)) for k in "xyz"])
    g = np.where(np.isfinite(g), g, 0.0)
    faces = np.asarray(faces, dtype=np.int64)
    if np.einsum("ij,ij->", face_normals(verts, faces), g[faces].sum(axis=1)) < 0:
        faces = faces[:, ::-1]  # wind with ∇f
    return verts, _unit_with_fallback(g, verts, faces), faces


def subdivide(vertices: np.ndarray, normals: np.ndarray, faces: np.ndarray,
              rounds: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``rounds`` of midpoint subdivision (trimesh's: shared edges get one midpoint, so no
    cracks); a new vertex's normal is the renormalized mean of its edge's two normals."""
    import trimesh  # noqa: PLC0415 (heavy: imported where first needed)

    for _ in range(rounds):
        vertices, faces, attrs = trimesh.remesh.subdivide(vertices, faces, vertex_attributes={"normal": normals})
        normals = unit(attrs["normal"])
    return vertices, normals, faces
