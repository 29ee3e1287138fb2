"""Specialization: what a scene's shaders need, and nothing more.

:func:`scene_features` reads a validated scene and returns the features its
pipelines are compiled with; :func:`pipeline_key` adds the stage and the
interpolation of one object. The number of lights of each kind is part of the
specialization (constant loop bounds run much faster on lavapipe); everything
else (positions, colours, materials, camera, transforms) is uniform data, so
changing it reuses the cached pipelines.

The uniform and storage structs are declared here once, as field lists that
depend on the features, and turned into both WGSL and NumPy by
:mod:`wgshade.layout`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from .layout import Struct
from .scene import Scene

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


@dataclass(frozen=True)
class PipelineKey:
    features: Features
    shading: str  # "flat" | "gouraud" | "phong"
    interpolation: str  # "perspective" | "screen"
    depth: bool = True  # a depth test; a lone plane cannot occlude itself and needs none

    def names(self) -> set[str]:
        return self.features.names() | {self.shading}

    @property
    def stage_file(self) -> str:
        return "fragment_lit.wgsl" if self.shading == "phong" else "vertex_lit.wgsl"

    @property
    def wgsl_interpolation(self) -> str:
        if self.shading == "flat":
            return "flat"
        return "perspective" if self.interpolation == "perspective" else "linear"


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


def pipeline_keys(scene: Scene) -> list[PipelineKey]:
    """One key per object, in object order."""
    features = scene_features(scene)
    depth = needs_depth(scene)
    return [PipelineKey(features, o.shading, o.interpolation, depth) for o in scene.objects]


def needs_depth(scene: Scene) -> bool:
    """Whether anything can hide anything: not for a single plane (flat, drawn once)."""
    return not (len(scene.objects) == 1 and scene.objects[0].shape == "plane")


# --- the structs, declared once -------------------------------------------------------

def _colour_fields(f: Features) -> list[tuple[str, str]]:
    fields = []
    if f.ambient:
        fields.append(("ambient", V3))
    fields.append(("diffuse", V3))
    if f.specular:
        fields.append(("specular", V3))
    return fields


@lru_cache(maxsize=None)
def frame_struct(f: Features) -> Struct:
    fields = [("view_proj", "mat4x4<f32>"), ("global_ambient", V3)]
    if f.specular:
        fields.append(("eye", V3) if f.viewer == "local" else ("view_dir", V3))
    return Struct("Frame", tuple(fields))


@lru_cache(maxsize=None)
def material_struct(f: Features) -> Struct:
    fields = [("emission", V3), ("ambient", V3), ("diffuse", V3)]
    if f.specular:
        fields += [("specular", V3), ("shininess", "f32")]
    return Struct("Material", tuple(fields))


@lru_cache(maxsize=None)
def point_struct(f: Features) -> Struct:
    fields = [("position", V3), *_colour_fields(f)]
    if f.attenuation:
        fields.append(("attenuation", V3))
    return Struct("PointLight", tuple(fields))


@lru_cache(maxsize=None)
def directional_struct(f: Features) -> Struct:
    return Struct("DirectionalLight", (("to_light", V3), *_colour_fields(f)))


@lru_cache(maxsize=None)
def spot_struct(f: Features) -> Struct:
    fields = [("position", V3), *_colour_fields(f)]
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


# binding slots of group 0: frame, then one storage array per light kind present
LIGHT_BINDINGS = (("point", 1, "point_lights", point_struct),
                  ("directional", 2, "directional_lights", directional_struct),
                  ("spot", 3, "spot_lights", spot_struct))


def light_term_args(f: Features) -> str:
    """The light's fields handed to ``light_terms`` (mirrors its specialized signature)."""
    return ", ".join(f"L.{name}" for name, _ in _colour_fields(f))


def prologue(f: Features) -> str:
    """Generated WGSL: the structs and the resource declarations of these features."""
    parts = [frame_struct(f).wgsl(), material_struct(f).wgsl(), surface_struct(f).wgsl()]
    decls = ["@group(0) @binding(0) var<uniform> frame: Frame;",
             "@group(1) @binding(0) var<uniform> material: Material;"]
    for kind, binding, var, struct in LIGHT_BINDINGS:
        if getattr(f, kind):
            parts.append(struct(f).wgsl())
            decls.append(f"@group(0) @binding({binding}) var<storage, read> {var}: array<{struct(f).name}>;")
    return "\n\n".join(parts) + "\n\n" + "\n".join(decls) + "\n"
