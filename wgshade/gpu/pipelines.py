"""Shader modules, layouts and pipelines behind one cache object.

The lit pipelines are keyed by their specialization (:class:`PipelineKey`, and whether they
cull back faces); the built-in passes, the background (``background.wgsl``) and the sRGB8
encoder (``srgb8.wgsl``), are made through the same cache and the same layout code, from
their own binding declarations (:mod:`wgshade.gpu.bindings`).
"""

from __future__ import annotations

import os
from pathlib import Path

import wgpu

from ..errors import ShaderError
from ..limits import BoundedCache
from ..output import SRGB8_BUCKET_SHIFT
from ..shading.compose import compose
from ..shading.features import Features, PipelineKey, frame_bindings, material_bindings, vertex_layout
from .bindings import Slot, layout_entries, slots
from .device import device_lost, shader_error, wgpu_cause

COLOUR_FORMAT = wgpu.TextureFormat.rgba32float
DEPTH_FORMAT = wgpu.TextureFormat.depth32float
_HERE = Path(__file__).parent
SRGB8_WGSL = (_HERE / "srgb8.wgsl").read_text(encoding="utf-8")
BACKGROUND_WGSL = (_HERE / "background.wgsl").read_text(encoding="utf-8")
# the built-in passes' bindings, as their WGSL files declare them
BACKGROUND_SLOTS = (Slot(0, "uniform"),)  # the background colour
SRGB8_SLOTS = (Slot(0, "texture"), Slot(1, "storage"), Slot(2, "read_only_storage"), Slot(3, "read_only_storage"))
LIT = wgpu.ShaderStage.VERTEX | wgpu.ShaderStage.FRAGMENT
CACHED = 1024  # modules, layouts and pipelines kept: far more than a session's specializations


class PipelineCache:
    """Every shader module, bind group layout and pipeline of one device, made when first
    asked for and kept (least recently used first out, past :data:`CACHED` of each).

    Parameters
    ----------
    device : wgpu.GPUDevice
    sources : dict of str to str
        The WGSL files (name -> text) the lit pipelines are composed from.
    shader_dir : str
        Where they came from, for error messages.
    stats : dict
        Counts ``shader_modules`` and ``pipelines`` compiled.
    """

    def __init__(self, device: wgpu.GPUDevice, sources: dict[str, str], shader_dir: str, stats: dict):
        self.device, self.sources, self.shader_dir, self.stats = device, dict(sources), shader_dir, stats
        self._modules = BoundedCache(CACHED)
        self._pipelines = BoundedCache(CACHED)
        self._layouts = BoundedCache(CACHED)  # shared by every set of sources

    def _cached(self, cache: BoundedCache, key, make):
        hit = cache.get(key)
        if hit is None:
            hit = make()
            cache.put(key, hit)
        return hit

    # --- the lit pipelines ----------------------------------------------------------------

    def use_sources(self, sources: dict[str, str], folder: str) -> tuple:
        """Switch to other WGSL sources; returns what :meth:`restore` takes to switch back.
        The modules and pipelines of the old sources are not used again."""
        saved = self.sources, self.shader_dir, self._modules, self._pipelines
        self.sources, self.shader_dir = dict(sources), folder
        self._modules, self._pipelines = BoundedCache(CACHED), BoundedCache(CACHED)
        return saved

    def restore(self, saved: tuple) -> None:
        self.sources, self.shader_dir, self._modules, self._pipelines = saved

    def layouts(self, f: Features) -> tuple:
        """(frame group layout, material group layout, pipeline layout) of features ``f``."""
        def make():
            frame = self.bind_layout(slots(frame_bindings(f)), LIT)
            material = self.bind_layout(slots(material_bindings(f)), LIT)
            return frame, material, self.device.create_pipeline_layout(bind_group_layouts=[frame, material])

        return self._cached(self._layouts, ("lit", f), make)

    def bind_layout(self, group: tuple[Slot, ...], visibility) -> wgpu.GPUBindGroupLayout:
        """The bind group layout of ``group``'s slots (one per distinct declaration)."""
        return self._cached(self._layouts, ("group", group, int(visibility)), lambda: self.device.create_bind_group_layout(
            entries=layout_entries(group, visibility)))

    def module(self, key: PipelineKey) -> wgpu.GPUShaderModule:
        """The shader module of ``key`` (shared by keys of one :meth:`PipelineKey.module_key`)."""
        def make():
            composed = compose(key, self.sources, self.shader_dir)
            try:
                module = self.device.create_shader_module(label=key.stage_file, code=composed.code)
            except wgpu.GPUError as e:
                if device_lost(e):  # not the shader's fault: the renderer says so (a DeviceError)
                    raise
                raise shader_error(composed, key.stage_file, e, self.shader_dir) from None
            self.stats["shader_modules"] += 1
            return module

        return self._cached(self._modules, key.module_key(), make)

    def pipeline(self, key: PipelineKey, *, cull: bool = False) -> wgpu.GPURenderPipeline:
        """The render pipeline of ``key``; with ``cull``, drawing front faces only."""
        def make():
            module = self.module(key)
            constants = {"SHININESS": key.shininess} if key.features.specular else {}
            try:
                pipeline = self._lit_pipeline(key, module, constants, cull)
            except wgpu.GPUError as e:  # e.g. an edited shader lost an entry point or changed a binding
                if device_lost(e):
                    raise
                raw = str(getattr(e, "message", None) or e).strip()
                path = os.path.join(self.shader_dir, key.stage_file)
                raise ShaderError(f"{path}: error: {wgpu_cause(raw)}", path=path, raw=raw) from None
            self.stats["pipelines"] += 1
            return pipeline

        return self._cached(self._pipelines, (key, cull), make)

    def _lit_pipeline(self, key: PipelineKey, module, constants: dict, cull: bool) -> wgpu.GPURenderPipeline:
        # front faces wind counter-clockwise (geometry.objects.object_mesh keeps them so)
        return self.device.create_render_pipeline(
            layout=self.layouts(key.features)[2],
            vertex={"module": module, "entry_point": "vs_main", "constants": constants,
                    "buffers": vertex_layout(key).buffers()},
            primitive={"topology": wgpu.PrimitiveTopology.triangle_list, "front_face": wgpu.FrontFace.ccw,
                       "cull_mode": wgpu.CullMode.back if cull else wgpu.CullMode.none},
            depth_stencil={"format": DEPTH_FORMAT, "depth_write_enabled": True,
                           "depth_compare": wgpu.CompareFunction.less} if key.depth else None,
            multisample={"count": 1},
            fragment={"module": module, "entry_point": "fs_main", "constants": constants,
                      "targets": [{"format": COLOUR_FORMAT}]},
        )

    # --- the built-in passes ----------------------------------------------------------------

    def _built_in(self, name: str, code: str) -> wgpu.GPUShaderModule:
        return self._cached(self._modules, name, lambda: self.device.create_shader_module(label=name, code=code))

    def background(self, depth: bool) -> tuple[wgpu.GPURenderPipeline, wgpu.GPUBindGroupLayout]:
        """The pipeline that draws the background over a scissored box, for a pass with or
        without a depth attachment (it neither tests nor writes depth), and its group's layout."""
        layout = self.bind_layout(BACKGROUND_SLOTS, wgpu.ShaderStage.FRAGMENT)

        def make():
            module = self._built_in("background.wgsl", BACKGROUND_WGSL)
            return self.device.create_render_pipeline(
                layout=self.device.create_pipeline_layout(bind_group_layouts=[layout]),
                primitive={"topology": wgpu.PrimitiveTopology.triangle_list},
                vertex={"module": module, "entry_point": "vs_background", "buffers": []},
                depth_stencil={"format": DEPTH_FORMAT, "depth_write_enabled": False,
                               "depth_compare": wgpu.CompareFunction.always} if depth else None,
                fragment={"module": module, "entry_point": "fs_background", "targets": [{"format": COLOUR_FORMAT}]})

        return self._cached(self._pipelines, ("background", depth), make), layout

    def srgb8(self) -> tuple[wgpu.GPUComputePipeline, wgpu.GPUBindGroupLayout]:
        """The compute pipeline of the device's 8-bit sRGB encoder, and its group's layout."""
        layout = self.bind_layout(SRGB8_SLOTS, wgpu.ShaderStage.COMPUTE)

        def make():
            module = self._built_in("srgb8.wgsl", SRGB8_WGSL)
            return self.device.create_compute_pipeline(
                layout=self.device.create_pipeline_layout(bind_group_layouts=[layout]),
                compute={"module": module, "entry_point": "encode_srgb8",
                         "constants": {"BUCKET_SHIFT": SRGB8_BUCKET_SHIFT}})

        return self._cached(self._pipelines, "srgb8", make), layout

    def clear(self) -> None:
        """Drop every module, layout and pipeline (:meth:`Renderer.close`)."""
        for cache in (self._modules, self._pipelines, self._layouts):
            cache.clear()


