"""The scene model: plain dataclasses mirroring the TOML tables of docs/scene-format.md.

Build scenes here in Python or load them with :func:`wgshade.load_scene`. Values
are checked (and converted to canonical tuples of floats) by
:func:`wgshade.validate.validate_scene`, which every renderer and the reference
call, so a scene built in code is held to the same rules as a scene file.
Defaults are the contract's, and otherwise OpenGL 1.x's.
"""

from __future__ import annotations

import copyreg
import io
import pickle
import sys
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Optional, Sequence, Union

import numpy as np

from ..errors import SceneError
from .keys import set_values

Vec3 = Sequence[float]
# What modules above the model lend its methods, set by them when they are imported (the model
# imports none of them): validation (scene/validate.py) for Scene.with_values, and a renderer
# (verify/preview.py) for Scene._repr_png_.
HOOKS = SimpleNamespace(validate=None, preview=None)


@dataclass
class RenderSettings:
    """The image: its size, background and the scene's triangle budget (``[render]``).

    Parameters
    ----------
    width, height : int
        Pixels, 1 to 65536.
    background : sequence of 3 float
        Linear RGB of pixels no surface covers.
    max_triangles : int
        The most triangles the objects may make together (wgshade's addition to the format).
    """

    width: int = 256
    height: int = 256
    background: Vec3 = (0.0, 0.0, 0.0)
    max_triangles: int = 4_000_000  # the scene's triangle budget (wgshade's addition to the contract)


@dataclass
class Camera:
    """The viewer (``[camera]``): a look-at view and a perspective or orthographic projection.

    Parameters
    ----------
    eye, target, up : sequence of 3 float
        World-space eye point, the point looked at, and the up direction.
    projection : {"perspective", "orthographic"}
    fov_y : float
        Vertical field of view in degrees (perspective).
    height : float
        Height of the view in world units (orthographic).
    near, far : float
        The clip planes' distances from the eye, 0 < near < far.
    fx, fy, cx, cy : float, optional
        Intrinsics in pixels, in place of ``fov_y``: the focal lengths and the principal
        point, as a vision library's K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] holds them.
    view : (4, 4) sequence of float, optional
        The world-to-camera matrix, a rigid transform, in place of ``eye``, ``target`` and
        ``up`` (validation derives those from it).
    convention : {"opencv", "opengl"}
        What ``view`` and ``cx``, ``cy`` mean. ``"opencv"``: the camera frame has x right,
        y down and z forward, and pixel (0, 0)'s centre is at (0, 0). ``"opengl"``: x right, y
        up, the camera looking down −z, and (0, 0) is the image's top-left corner (pyrender's
        IntrinsicsCamera). Either way rows count down from the top.
    """

    eye: Vec3 = (0.0, 0.0, 5.0)
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    projection: str = "perspective"  # or "orthographic"
    fov_y: float = 45.0  # degrees, perspective
    height: float = 2.0  # world units, orthographic
    near: float = 0.1
    far: float = 100.0
    fx: Optional[float] = None  # intrinsics in pixels, in place of fov_y
    fy: Optional[float] = None
    cx: Optional[float] = None
    cy: Optional[float] = None
    view: Optional[Sequence[Sequence[float]]] = None  # 4×4 world-to-camera, in place of eye, target and up
    convention: str = "opencv"  # or "opengl": what view and cx, cy mean

    @classmethod
    def from_intrinsics(cls, K, width: int, height: int, *, view=None, convention: str = "opencv",
                        near: float = 0.1, far: float = 100.0) -> Camera:
        """A perspective camera from a vision library's intrinsic matrix.

        Parameters
        ----------
        K : (3, 3) array_like
            ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` in pixels (no skew).
        width, height : int
            The image it is for: the principal point must lie within it.
        view : (4, 4) array_like, optional
            World to camera, in ``convention``'s camera frame (default: the camera at the
            origin looking along its forward axis).
        convention : {"opencv", "opengl"}
        near, far : float

        Returns
        -------
        Camera

        Raises
        ------
        SceneError
            K not of that form, or its principal point outside the image.
        """
        k = np.asarray(K, dtype=np.float64)
        if k.shape != (3, 3) or not np.isfinite(k).all() or k[0, 1] != 0 or k[1, 0] != 0 or \
                tuple(k[2]) != (0.0, 0.0, 1.0):
            raise SceneError(f"K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], got {k.tolist()}", key="camera.K")
        if not (0 <= k[0, 2] <= width and 0 <= k[1, 2] <= height):
            raise SceneError(f"the principal point ({k[0, 2]:g}, {k[1, 2]:g}) is outside the {width} × {height} image",
                             key="camera.K")
        if view is None:
            view = np.eye(4)
        return cls(fx=float(k[0, 0]), fy=float(k[1, 1]), cx=float(k[0, 2]), cy=float(k[1, 2]),
                   view=tuple(tuple(float(x) for x in r) for r in np.asarray(view, dtype=np.float64)),
                   convention=convention, near=near, far=far)


@dataclass
class Lighting:
    """Scene-wide lighting switches (``[lighting]``).

    Parameters
    ----------
    model : {"phong", "blinn"}
        The specular term: the mirror vector r·v, or the halfway vector n·h.
    viewer : {"local", "infinite"}
        The view vector from each point to the eye, or one constant direction.
    global_ambient : sequence of 3 float
        Ia of the ambient term every material reflects, ρa·Ia.
    two_sided : bool
        Light back faces with the normal flipped.
    """

    model: str = "phong"  # or "blinn"
    viewer: str = "local"  # or "infinite"
    global_ambient: Vec3 = (0.2, 0.2, 0.2)
    two_sided: bool = False


@dataclass
class Light:
    """A point, directional ("sun", w = 0) or spot light with its own RGB terms.

    ``direction`` is the way the light travels (directional) or the cone's
    axis (spot). ``cutoff`` is ψ0 in degrees, in (0, 90] or exactly 180.
    """

    type: str = "point"
    position: Optional[Vec3] = None
    direction: Optional[Vec3] = None
    ambient: Vec3 = (0.0, 0.0, 0.0)
    diffuse: Vec3 = (1.0, 1.0, 1.0)
    specular: Vec3 = (1.0, 1.0, 1.0)
    attenuation: Vec3 = (1.0, 0.0, 0.0)
    cutoff: float = 180.0
    exponent: float = 0.0


@dataclass
class Material:
    """A surface's reflectances (``[object.material]``): OpenGL 1.x's defaults.

    Parameters
    ----------
    ambient, diffuse, specular, emission : sequence of 3 float
        ρa, ρd, ρs and the emitted Ie, linear RGB.
    shininess : float
        The specular exponent f.
    """

    ambient: Vec3 = (0.2, 0.2, 0.2)
    diffuse: Vec3 = (0.8, 0.8, 0.8)
    specular: Vec3 = (0.0, 0.0, 0.0)
    shininess: float = 0.0
    emission: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True, eq=False)
class MeshArrays:
    """A mesh from memory, as validation keeps it: checked, float64 and read-only.

    Made by :func:`wgshade.validate_scene` from what ``Object.mesh`` was given (a
    ``trimesh.Trimesh``, or ``(vertices, faces)`` or ``(vertices, faces, vertex_normals)``).
    Two are equal when their arrays are: ``digest`` is a SHA-256 of their bytes.

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int64
        Counter-clockwise from the front, indices into ``vertices``.
    normals : (V, 3) float64 or None
        Unit vertex normals given with the mesh (``normals = "file"``).
    digest : str
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None
    digest: str

    def __eq__(self, other) -> bool:
        return isinstance(other, MeshArrays) and other.digest == self.digest

    def __hash__(self) -> int:
        return hash(self.digest)


@dataclass
class Object:
    """One shape with its transform M = T·Rz·Ry·Rx·S and its material.

    ``segments`` defaults per shape (plane 1, sphere 32, torus [48, 24]); a
    torus takes ``[around the axis, around the tube]`` or one number n for
    [n, max(n // 2, 3)]. ``major`` and ``minor`` are the torus radii.
    ``subdivide = k`` splits every triangle into four, k times, with normals
    at the new vertices averaged from their edge's ends and renormalized: more
    lighting samples on the same surface (the lecture's remedy for Gouraud on
    big polygons). ``path`` and ``normals`` apply to ``shape = "mesh"``; a
    relative ``path`` is resolved against the scene file's folder (the working
    directory for scenes built in Python). ``cull = False`` draws every face of a closed
    mesh too (see :func:`wgshade.geometry.objects.back_faces_hidden`). ``mesh``, in place of
    ``path``, is a mesh from memory: a ``trimesh.Trimesh``, or NumPy ``(vertices, faces)`` or
    ``(vertices, faces, vertex_normals)`` of shapes (V, 3), (F, 3) and (V, 3); ``normals``
    then means what it means for a file (``"file"``: the normals given).
    """

    shape: str = "sphere"
    shading: str = "phong"  # "flat" | "gouraud" | "phong"
    interpolation: str = "perspective"  # or "screen"
    segments: Optional[Union[int, Sequence[int]]] = None
    translate: Vec3 = (0.0, 0.0, 0.0)
    rotate: Vec3 = (0.0, 0.0, 0.0)
    scale: Union[float, Vec3] = (1.0, 1.0, 1.0)
    material: Material = field(default_factory=Material)
    path: Optional[str] = None
    normals: Optional[str] = None  # mesh: "file" | "smooth" | "face"
    major: Optional[float] = None  # torus: radius of the axis circle (default 1)
    minor: Optional[float] = None  # torus: radius of the tube (default 0.25)
    subdivide: int = 0
    x: Optional[str] = None  # parametric: P(u, v) = (x, y, z), expressions in u and v
    y: Optional[str] = None
    z: Optional[str] = None
    u: Optional[Sequence[float]] = None  # parametric: [u0, u1]
    v: Optional[Sequence[float]] = None  # parametric: [v0, v1]
    f: Optional[str] = None  # implicit: the surface f(x, y, z) = 0
    bounds: Optional[Sequence[Sequence[float]]] = None  # implicit: [[x0, y0, z0], [x1, y1, z1]]
    resolution: Optional[int] = None  # implicit: cells along the longest side (default 64)
    materials: Optional[str] = None  # mesh: "file" takes each face's material from the OBJ's MTL
    group: Optional[str] = None  # mesh: draw only this material group (usemtl name) of the file
    cull: bool = True  # False: draw every face, even where back faces cannot be seen
    mesh: object = None  # mesh from memory: trimesh.Trimesh or (vertices, faces[, normals]); validated, MeshArrays

    @classmethod
    def from_trimesh(cls, mesh, **keys) -> Object:
        """An object of ``shape = "mesh"`` drawing a ``trimesh.Trimesh`` from memory.

        Parameters
        ----------
        mesh : trimesh.Trimesh
            Its vertex normals, where it has them (set, or read from a file), are
            ``normals = "file"``.
        **keys
            Any other key of :class:`Object` (``material``, ``translate``, ``shading``…).

        Returns
        -------
        Object
        """
        return cls(shape="mesh", mesh=mesh, **keys)


@dataclass
class Path:
    """How one vec3 key of the scene changes over a frame sequence.

    ``key`` is a dotted key (``camera.eye``, ``light[0].position``, ``object[1].rotate``...).
    Either ``start`` and ``end`` (TOML ``from`` and ``to``): a straight line, ``end`` at the
    last frame; or ``orbit``: the key's own value turned about ``axis`` through ``centre`` by
    that many degrees over the sequence (frame i at i/N of it, so 360 loops seamlessly).
    """

    key: str = ""
    start: Optional[Vec3] = None
    end: Optional[Vec3] = None
    orbit: Optional[float] = None
    axis: Vec3 = (0.0, 1.0, 0.0)
    centre: Vec3 = (0.0, 0.0, 0.0)


@dataclass
class Animation:
    """A frame sequence: ``frames`` frames at ``fps``, each path applied to each frame."""

    frames: int = 24
    fps: float = 24.0
    paths: list[Path] = field(default_factory=list)


@dataclass
class Scene:
    """A whole scene: what the TOML file holds, and where it came from.

    Parameters
    ----------
    render : RenderSettings
    camera : Camera
    lighting : Lighting
    lights : list of Light
    objects : list of Object
    animation : Animation, optional
        A frame sequence (``render --frames``).
    source : str
        The file it came from, for error messages; ``"<scene>"`` when built in Python.
    base_dir : str, optional
        The folder relative mesh paths start from (default: the working directory).
    """

    render: RenderSettings = field(default_factory=RenderSettings)
    camera: Camera = field(default_factory=Camera)
    lighting: Lighting = field(default_factory=Lighting)
    lights: list[Light] = field(default_factory=list)
    objects: list[Object] = field(default_factory=list)
    animation: Optional[Animation] = None  # a frame sequence (render --frames)
    source: str = "<scene>"  # the file it came from, for error messages
    base_dir: Optional[str] = None  # folder that relative mesh paths start from

    def with_values(self, values: dict) -> ValidScene:
        """A new validated scene with the values at the given key paths, the paths error
        messages name; this scene does not change.

        Parameters
        ----------
        values : dict of str to value
            ``{"light[0].position": [1, 2, 3], "object[1].material.shininess": 20}``.

        Returns
        -------
        ValidScene

        Raises
        ------
        SceneError
            A path that names no key of the scene, or a value validation refuses, at its path.
        """
        return HOOKS.validate(set_values(self, values))

    def _repr_png_(self) -> bytes:
        """A preview for Jupyter: the scene rendered at most 256 pixels on its longer side, as
        8-bit sRGB PNG bytes, on a renderer kept for previews."""
        return HOOKS.preview(self)


def _by_digest(m: MeshArrays):
    return str, (m.digest,)  # a large mesh is not pickled every frame


def _by_bytes(a: np.ndarray):
    return tuple, ((a.dtype.str, a.shape, a.tobytes()),)


def _trimesh_values(mesh):
    """What validation reads of a Trimesh (mesh_arrays): its vertices, faces and given normals."""
    normals = mesh.vertex_normals if "vertex_normals" in mesh._cache else None
    return tuple, ((_by_bytes(np.asarray(mesh.vertices)), _by_bytes(np.asarray(mesh.faces)),
                    None if normals is None else _by_bytes(np.asarray(normals))),)


def fingerprint(scene) -> bytes | None:
    """``scene`` as bytes that are equal where its values and types are, all the way down, floats
    bit for bit: a pickle, with a mesh from memory by its digest and a user's arrays and Trimesh
    by their values; None where it does not pickle. The exceptions go through the pickler's
    dispatch table, looked up in C for other types only, so the rest pickles at C speed."""
    buffer = io.BytesIO()
    p = pickle.Pickler(buffer, protocol=5)
    table = dict(copyreg.dispatch_table)
    table[MeshArrays] = _by_digest
    table[np.ndarray] = _by_bytes
    trimesh = sys.modules.get("trimesh")
    if trimesh is not None:
        table[trimesh.Trimesh] = _trimesh_values
    p.dispatch_table = table
    try:
        p.dump(scene)
    except Exception:  # noqa: BLE001 (anything a user put into a scene)
        return None
    return buffer.getvalue()


class ValidScene(Scene):
    """A scene as :func:`wgshade.validate_scene` returns it: every value checked and in its
    canonical form (tuples of floats, absolute mesh paths, defaults filled in).

    Made only by validation. What takes one does not validate it again: validating it again
    costs one pickle, to see that nothing was changed in place since (a changed one is
    validated anew). A copy made with :func:`dataclasses.replace`, or one that comes back
    from a pickle (another process's), is validated again when it is next used.
    """

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_checked", None)  # bytes of this very state: a pickle leaves it out
        return state

    def unchanged(self) -> bool:
        """Whether the scene still holds what its validation checked."""
        checked = self.__dict__.get("_checked")
        if checked is None:
            return False
        return fingerprint(self) == checked

    def _seal(self) -> ValidScene:
        """Note what validation checked (called by :func:`wgshade.validate_scene` alone)."""
        self.__dict__["_checked"] = fingerprint(self)  # None: it does not pickle, validated each time
        return self
