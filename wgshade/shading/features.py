"""Specialization: what a scene's shaders need, and nothing more.

:func:`scene_features` reads a validated scene and returns the features its
pipelines are compiled with; :func:`pipeline_keys` adds each object's shading,
depth test, normals and shininess. The number of lights of each kind is part of the
specialization (constant loop bounds run much faster on lavapipe), and so is an
object's shininess, as a pipeline constant (a new pipeline, not a new shader
module); everything else (positions, colours, camera, transforms) is uniform
data, so changing it reuses the cached pipelines. So, mostly, is an object's
interpolation, perspective-correct or screen-linear: it lives in the host's
triangle set-up (:mod:`wgshade.setup`); only Phong where it is affine
(:func:`affine_interpolation`) compiles without the per-pixel division.

The uniform and storage structs are declared here once, as field lists that
depend on the features, and turned into both WGSL and NumPy by
:mod:`wgshade.layout`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

from ..geometry.objects import has_constant_normals
from ..scene.model import Light, Scene
from .layout import FlatValues, Struct, VertexLayout

V3 = "vec3<f32>"


@dataclass(frozen=True)
class Features:
    """Scene-wide switches; each names the WGSL blocks it keeps (``// #if NAME``)."""

    point: bool = False
    directional: bool = False
    spot: bool = False
    attenuation: bool = False  # some point or spot light has attenuation other than [1, 0, 0]
    ambient: bool = False  # some light has a non-zero ambient term
    specular: bool = False  # some material and some light have a non-zero specular term
    model: str = "phong"  # "phong" | "blinn"; matters only with specular
    viewer: str = "local"  # "local" | "infinite"; matters only with specular
    two_sided: bool = False
    counts: tuple[int, int, int] = (0, 0, 0)  # point, directional and spot lights

    def names(self) -> set[str]:
        """The preprocessor names that are true."""
        out = {k for k in ("point", "directional", "spot", "attenuation", "ambient", "specular", "two_sided")
               if getattr(self, k)}
        if self.specular:
            out |= {f"model_{self.model}", f"viewer_{self.viewer}"}
        return out


# Every name a `// #if` may test: a condition on anything else is a typo, and an error.
PREPROCESSOR_NAMES = frozenset({
    "point", "directional", "spot", "attenuation", "ambient", "specular", "two_sided",
    "model_phong", "model_blinn", "viewer_local", "viewer_infinite",
    "flat", "gouraud", "phong", "constant_normals", "affine",
})


@dataclass(frozen=True)
class PipelineKey:
    features: Features
    shading: str  # "flat" | "gouraud" | "phong"
    depth: bool = True  # a depth test; a lone plane, or a lone convex solid culled, needs none
    constant_normals: bool = False  # phong: every triangle's vertex normals are equal, passed flat
    affine: bool = False  # phong: the weights' sum is constant (affine_interpolation): no division per pixel
    shininess: float = 0.0  # the WGSL override SHININESS (with specular): one pipeline, not one module, per value

    def module_key(self) -> "PipelineKey":
        """The key of the shader module: pipelines that differ only in shininess or the depth
        test share it."""
        return dataclasses.replace(self, shininess=0.0, depth=True)

    def names(self) -> set[str]:
        return (self.features.names() | {self.shading} | ({"constant_normals"} if self.constant_normals else set())
                | ({"affine"} if self.affine else set()))

    @property
    def stage_file(self) -> str:
        return "fragment_lit.wgsl" if self.shading == "phong" else "vertex_lit.wgsl"



def scene_features(scene: Scene) -> Features:
    """The features of a validated scene."""
    kinds = {l.type for l in scene.lights}
    specular = any(any(o.material.specular) for o in scene.objects) and any(any(l.specular) for l in scene.lights)
    return Features(
        point="point" in kinds,
        directional="directional" in kinds,
        spot="spot" in kinds,
        attenuation=any(tuple(l.attenuation) != (1.0, 0.0, 0.0) for l in scene.lights if l.type != "directional"),
        ambient=any(any(l.ambient) for l in scene.lights),
        specular=specular,
        model=scene.lighting.model if specular else "phong",
        viewer=scene.lighting.viewer if specular else "local",
        two_sided=scene.lighting.two_sided,
        counts=tuple(sum(l.type == k for l in scene.lights) for k in ("point", "directional", "spot")),
    )


def pipeline_keys(scene: Scene, features: Features | None = None) -> list[PipelineKey]:
    """One key per object, in object order (``features``: the scene's, if already known)."""
    features = features or scene_features(scene)
    depth = needs_depth(scene)
    return [PipelineKey(features, o.shading, depth,
                        o.shading == "phong" and has_constant_normals(o),
                        o.shading == "phong" and affine_interpolation(o, scene),
                        o.material.shininess if features.specular else 0.0) for o in scene.objects]


def affine_interpolation(obj, scene: Scene) -> bool:
    """Whether ``obj``'s interpolation is affine in the pixel position: screen-linear, or
    perspective-correct under an orthographic camera (every vertex has w = 1 exactly). Then
    the weights' sum is constant over a triangle, and the host divides by it once."""
    return obj.interpolation == "screen" or scene.camera.projection == "orthographic"


def needs_depth(scene: Scene) -> bool:
    """Whether anything can hide anything: not for a single plane (flat, drawn once)."""
    return not (len(scene.objects) == 1 and scene.objects[0].shape == "plane")


# --- the structs, declared once -------------------------------------------------------
# Like OpenGL implementations, the products of material and light colours (ρa·Ia, ρd·Id,
# ρs·Is) and the constant part Ie + ρa·Ia_global are formed once per render on the host,
# per object; the shader only scales them. Light structs carry geometry only.

# WebGPU's guaranteed maximum uniform binding size: larger light arrays go to storage.
UNIFORM_LIMIT = 65536


@lru_cache(maxsize=None)
def frame_struct(f: Features) -> Struct:
    fields = [("view_proj", "mat4x4<f32>")]
    if f.specular:
        fields.append(("eye", V3) if f.viewer == "local" else ("view_dir", V3))
    return Struct("Frame", tuple(fields))


@lru_cache(maxsize=None)
def material_struct(f: Features) -> Struct:
    return Struct("Material", (("base", V3),))  # Ie + ρa·Ia_global; the shininess is a pipeline constant


@lru_cache(maxsize=None)
def light_colours_struct(f: Features) -> Struct:
    """One object's colour products with one light."""
    fields = []
    if f.ambient:
        fields.append(("ambient", V3))  # ρa·Ia
    fields.append(("diffuse", V3))  # ρd·Id
    if f.specular:
        fields.append(("specular", V3))  # ρs·Is
    return Struct("LightColours", tuple(fields))


@lru_cache(maxsize=None)
def point_struct(f: Features) -> Struct:
    fields = [("position", V3)]
    if f.attenuation:
        fields.append(("attenuation", V3))
    return Struct("PointLight", tuple(fields))


@lru_cache(maxsize=None)
def directional_struct(f: Features) -> Struct:
    return Struct("DirectionalLight", (("to_light", V3),))


@lru_cache(maxsize=None)
def spot_struct(f: Features) -> Struct:
    fields = [("position", V3)]
    if f.attenuation:
        fields.append(("attenuation", V3))
    fields += [("axis", V3), ("cos_cutoff", "f32"), ("exponent", "f32")]
    return Struct("SpotLight", tuple(fields))


@lru_cache(maxsize=None)
def surface_struct(f: Features) -> Struct:
    fields = [("position", V3), ("normal", V3)]
    if f.specular:
        fields.append(("to_viewer", V3))
    return Struct("Surface", tuple(fields))


@dataclass(frozen=True)
class Binding:
    """One struct, or array of structs, bound to the shaders: where it sits and in which
    address space. The one declaration of a resource: the WGSL (:meth:`wgsl`), and the GPU's
    bind group layout and bind group entries (:mod:`wgshade.gpu.bindings`), come from it."""

    group: int
    binding: int
    var: str
    struct: Struct
    count: int | None = None  # None: one struct, not an array

    @property
    def space(self) -> str:
        """``"uniform"`` (fixed-size array, faster on lavapipe) when it fits, else ``"storage"``."""
        if self.count is None:
            return "uniform"
        return "uniform" if self.struct.size * self.count <= UNIFORM_LIMIT else "storage"

    def wgsl(self) -> str:
        at = f"@group({self.group}) @binding({self.binding})"
        if self.count is None:
            return f"{at} var<uniform> {self.var}: {self.struct.name};"
        if self.space == "uniform":
            return f"{at} var<uniform> {self.var}: array<{self.struct.name}, {self.count}>;"
        return f"{at} var<storage, read> {self.var}: array<{self.struct.name}>;"


KINDS = ("point", "directional", "spot")
_LIGHT_STRUCTS = {"point": point_struct, "directional": directional_struct, "spot": spot_struct}


@lru_cache(maxsize=None)
def light_bindings(f: Features) -> dict[str, Binding]:
    """Group 0, bindings 1–3: the lights of each kind present."""
    return {kind: Binding(0, 1 + i, f"{kind}_lights", _LIGHT_STRUCTS[kind](f), n)
            for i, (kind, n) in enumerate(zip(KINDS, f.counts, strict=False)) if n}


@lru_cache(maxsize=None)
def colours_binding(f: Features) -> Binding | None:
    """Group 1, binding 1: the object's colour products, lights in point, directional, spot order."""
    total = sum(f.counts)
    return Binding(1, 1, "light_colours", light_colours_struct(f), total) if total else None


# --- vertex inputs ---------------------------------------------------------------------------

V3, V2 = "vec3<f32>", "vec2<f32>"


def vertex_layout(key: PipelineKey) -> VertexLayout:
    """The vertex inputs of a pipeline, declared once: the WGSL ``VertexIn`` struct and the
    wgpu buffer layouts come from here, and :mod:`wgshade.gpu.records` fills the columns in
    this order.

    Flat: one buffer of triangle corners (position, face normal, centroid). Gouraud and Phong:
    the records of each triangle's first vertex, which carry the triangle (buffer 0), and the
    camera's interpolation planes beside them (buffer 1, rewritten when the camera moves):
    the anchor pixel, then per weight or attribute a plane (value, d/dx, d/dy).
    """
    if key.shading == "flat":
        return VertexLayout(((("position", V3), ("normal", V3), ("centroid", V3)),))
    if key.shading == "gouraud":
        static = (("position", V3), ("p1", V3), ("p2", V3), ("n0", V3), ("n1", V3), ("n2", V3))
        camera = (("anchor", V2), ("w0", V3), ("w1", V3), ("w2", V3))
        return VertexLayout((static, camera))
    static = (("position", V3),) + ((("normal", V3),) if key.constant_normals else ())
    camera = ((("anchor", V2),) + (() if key.affine else (("sum", V3),))
              + (("p_value", V3), ("p_ddx", V3), ("p_ddy", V3))
              + (() if key.constant_normals else (("n_value", V3), ("n_ddx", V3), ("n_ddy", V3))))
    return VertexLayout((static, camera))


def flat_values(key: PipelineKey) -> FlatValues:
    """What the vertex stage passes flat to the fragment stage, declared once: the WGSL
    ``Flat`` and ``VertexOut`` structs and their packing come from here (:class:`FlatValues`).

    Flat: the lit colour (and the back's). Gouraud: the anchor, the three weight planes and
    the three lit corners (and their backs). Phong: the camera's planes of its vertex layout,
    with the constant normal, normalized, in place of the normal's planes.
    """
    two_sided = key.features.two_sided
    if key.shading == "flat":
        return FlatValues((("colour", V3),) + ((("back_colour", V3),) if two_sided else ()))
    if key.shading == "gouraud":
        return FlatValues((("anchor", V2), ("w0", V3), ("w1", V3), ("w2", V3), ("c0", V3), ("c1", V3), ("c2", V3))
                          + ((("back0", V3), ("back1", V3), ("back2", V3)) if two_sided else ()))
    camera = vertex_layout(key).groups[1]
    return FlatValues(camera + ((("normal", V3),) if key.constant_normals else ()))


@lru_cache(maxsize=None)
def frame_bindings(f: Features) -> tuple[Binding, ...]:
    """Group 0, set once per frame: the frame's uniform, then the lights of each kind present."""
    return (Binding(0, 0, "frame", frame_struct(f)), *light_bindings(f).values())


@lru_cache(maxsize=None)
def material_bindings(f: Features) -> tuple[Binding, ...]:
    """Group 1, set per object: the material's uniform, then its colour products with the lights."""
    colours = colours_binding(f)
    return (Binding(1, 0, "material", material_struct(f)),) + ((colours,) if colours is not None else ())


def prologue(f: Features) -> str:
    """Generated WGSL: the structs and the resource declarations of these features."""
    parts = [frame_struct(f).wgsl(), material_struct(f).wgsl(), surface_struct(f).wgsl(),
             light_colours_struct(f).wgsl()]
    parts += [b.struct.wgsl() for b in light_bindings(f).values()]
    decls = [b.wgsl() for b in (*frame_bindings(f), *material_bindings(f))]
    return "\n\n".join(parts) + "\n\n" + "\n".join(decls) + "\n"


# --- the debug switch: every feature ------------------------------------------------------

def every_feature(scene: Scene) -> tuple[Scene, Features]:
    """The scene and features of an unspecialized pipeline, for measuring what
    specialization saves (``Renderer(specialize=False)``).

    Every term is compiled (ambient, specular, attenuation) and every kind of light: a kind
    the scene lacks gets one light whose colours are all 0. Each added term adds an exact
    +0.0 or multiplies by an exact 1.0 (attenuation [1, 0, 0]), so the image does not change.
    Light counts stay compile-time constants, and the specular model, the viewer and
    two-sided lighting stay the scene's: they choose between formulas, not whether to
    evaluate one.
    """

    dark = dict(ambient=(0.0, 0.0, 0.0), diffuse=(0.0, 0.0, 0.0), specular=(0.0, 0.0, 0.0))
    extra = []
    kinds = {l.type for l in scene.lights}
    if "point" not in kinds:
        extra.append(Light(type="point", position=(0.0, 0.0, 1.0), **dark))
    if "directional" not in kinds:
        extra.append(Light(type="directional", direction=(0.0, 0.0, -1.0), **dark))
    if "spot" not in kinds:
        extra.append(Light(type="spot", position=(0.0, 0.0, 1.0), direction=(0.0, 0.0, -1.0), cutoff=90.0, **dark))
    s = dataclasses.replace(scene, lights=[*scene.lights, *extra])
    f = dataclasses.replace(scene_features(s), ambient=True, attenuation=True, specular=True,
                            model=scene.lighting.model, viewer=scene.lighting.viewer)
    return s, f
