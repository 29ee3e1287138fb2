"""The renderer: the public face that wires one long-lived wgpu device to its parts.

- :mod:`~wgshade.gpu.pipelines`: shader modules, layouts and pipelines, one cache;
- :mod:`~wgshade.gpu.geometry`: objects' triangles and the camera's planes;
- :mod:`~wgshade.gpu.buffers`: uniforms, storage and bind groups reused frame to frame;
- :mod:`~wgshade.gpu.plan`: what to draw, made from a validated scene;
- :mod:`~wgshade.gpu.frames`: the pass, tiles, readback and sequences;
- :mod:`~wgshade.gpu.srgb8`: the device's 8-bit sRGB encoder.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import weakref

import numpy as np
import wgpu

from ..errors import DeviceError, ShaderError, UsageError
from ..limits import BoundedCache
from ..scene.animation import frame_scenes
from ..scene.model import Scene
from ..scene.validate import validate_scene
from ..shading.compose import builtin_shader_dir, compose, read_sources
from ..shading.features import PipelineKey, pipeline_keys
from .buffers import BufferSlots
from .device import describe_adapter, device_lost, open_device, spare_device, wgpu_cause
from .frames import FrameDrawer
from .geometry import GEOMETRY_CACHE_BYTES, GeometryStore
from .pipelines import PipelineCache
from .plan import FramePlan, Planner, pickled
from .tiles import MAX_TILE

PLANS = 8  # frame plans kept for scenes taken up again


class Renderer:
    """Renders scenes on one long-lived wgpu device.

    Pipelines are cached by their specialization (:class:`~wgshade.shading.features.PipelineKey`);
    rendering a scene again with other light or material values, camera or transforms only
    rewrites buffers.

    Parameters
    ----------
    shader_dir : str or os.PathLike, optional
        Folder with replacement WGSL files (default: the built-in ones).
    specialize : bool, optional
        False compiles every feature into every pipeline (a debug switch that shows what
        specialization saves; the images stay the same, see
        :func:`wgshade.shading.features.every_feature`).
    tile : int, optional
        Images wider or taller than this (default 4096, and never more than the device allows)
        are rendered in tiles of at most ``tile`` × ``tile`` pixels, each drawn with the
        viewport offset by its corner (past the device's largest viewport, with its own
        projection, :func:`wgshade.gpu.tiles.tile_matrix`) and the same interpolation set-up.
    cull : bool, optional
        True (default) draws only the front faces of an object whose back faces cannot be
        seen (:func:`wgshade.geometry.objects.back_faces_hidden`: a solid wholly beyond the
        near plane); the image is the same. A lone convex solid so drawn needs no depth test
        either, and gets none. False draws every face of every object, with the depth test (a
        debug switch; an object's own ``cull = false`` does it for that object). Either way,
        triangles the GPU cannot draw get no interpolation set-up and are not drawn;
        ``stats["triangles_left_out"]`` counts them.
    cache_bytes : int, optional
        The memory that objects' triangles not drawn in the current frame may keep for reuse
        (default 256 MiB: about forty spheres of 130 000 triangles; a service that renders
        ever new geometry holds at most that much of it). The frame in hand keeps its own
        triangles whatever the bound.

    Notes
    -----
    **Threads.** One renderer may be shared by any number of threads: :meth:`render`,
    :meth:`render_frames`, :meth:`prepare`, :func:`wgshade.check` and the testing assertions
    each hold the renderer's lock while they use the device, so renders run one at a time and
    give, bit for bit, the images of a single thread. A generator from :meth:`render_frames`
    takes the lock a frame at a time and may be advanced from any thread; renders of other
    threads may come between its frames.

    **Resources.** :meth:`close`, or leaving a ``with Renderer() as r:`` block, releases the
    device. A lost device is a :class:`~wgshade.DeviceError`; the next call makes a new one.
    """

    def __init__(self, *, shader_dir: str | os.PathLike | None = None, specialize: bool = True,
                 tile: int = MAX_TILE, cull: bool = True, cache_bytes: int = GEOMETRY_CACHE_BYTES):
        self.specialize, self.cull, self.cache_bytes, self._tile = specialize, cull, int(cache_bytes), int(tile)
        self.shader_dir = os.fspath(shader_dir) if shader_dir is not None else str(builtin_shader_dir())
        self.stats = {"shader_modules": 0, "pipelines": 0, "frames": 0, "set_ups": 0, "culled_draws": 0,
                      "clears_left_out": 0, "clears_narrowed": 0, "depth_tests_left_out": 0, "triangles_left_out": 0,
                      "devices_lost": 0, "plans": 0}
        self._lock = threading.RLock()
        self._closed = self._lost = False
        self._open(read_sources(self.shader_dir))

    def _open(self, sources: dict[str, str]) -> None:
        """A device and every part that holds its objects, made anew."""
        self.adapter, self.device = open_device()
        # a renderer collected without close() gives its device back too
        self._spare = weakref.finalize(self, spare_device, self.adapter, self.device)
        self.max_texture = int(self.device.limits["max-texture-dimension-2d"])
        # the largest pass: a texture the device takes, whose readback fits one buffer
        buffer_side = math.isqrt(int(self.device.limits["max-buffer-size"]) // 16) // 64 * 64
        self.tile = max(1, min(self._tile, self.max_texture, buffer_side))
        self.pipelines = PipelineCache(self.device, sources, self.shader_dir, self.stats)
        self.slots = BufferSlots(self.device)
        self.geometry = GeometryStore(self.device, self.stats, self.cache_bytes)
        self.frames = FrameDrawer(self.device, self.pipelines, self.slots, self.stats, self.max_texture)
        self.planner = Planner(self.pipelines, self.slots, self.geometry, self.frames.target_for,
                               specialize=self.specialize, cull=self.cull, tile=self.tile,
                               shares_viewport=self.frames.shares_viewport)
        self._last_frame: FramePlan | None = None  # the last scene's draws: an equal scene reuses them
        # the last few plans, by their validated scene's pickle: scenes taken up again (two that
        # differ in a light, in turn) write their uniforms again instead of being planned anew
        self._plans = BoundedCache(PLANS, self.cache_bytes, FramePlan.nbytes)

    @contextlib.contextmanager
    def _device(self):
        """Hold the lock for one use of the device: refused once closed; after a lost device, on
        a new one; a loss while in use is a DeviceError."""
        with self._lock:
            if self._closed:
                raise UsageError("this renderer is closed: make a new wgshade.Renderer()")
            if self._lost:
                self._open(self.pipelines.sources)
                self._lost = False
            try:
                yield
            except wgpu.GPUError as e:
                if not device_lost(e):
                    raise
                self._lost = True
                self._spare.detach()  # a lost device is no one's spare
                self.stats["devices_lost"] += 1
                raise DeviceError(f"the GPU device was lost ({wgpu_cause(str(e))}); the next call makes a new one") \
                    from None

    def close(self) -> None:
        """Release every buffer, texture and pipeline the renderer made, and its device (kept
        for the next renderer this process makes: wgpu-native does not give back all of a
        device's memory). Frames lent with ``copy=False`` stay readable; any later call raises
        :class:`~wgshade.UsageError`. Closing again does nothing."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            for part in (self.geometry, self.slots, self.frames, self.pipelines):
                part.clear()
            self._last_frame = None
            self._plans.clear()
            if self._lost:
                self.device.destroy()
            else:  # released: the next renderer may take it (device.open_device)
                self._spare()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def adapter_description(self) -> str:
        """The adapter in words: its name, driver and backend."""
        return describe_adapter(self.adapter)

    @property
    def sources(self) -> dict[str, str]:
        """The WGSL files in use, file name -> text."""
        return self.pipelines.sources

    # --- shaders and pipelines ------------------------------------------------------

    def wgsl(self, scene: Scene) -> dict[PipelineKey, str]:
        """The composed WGSL of each shader module the scene needs (validated first).

        Pipelines that differ only in the ``SHININESS`` override share a module.

        Returns
        -------
        dict of PipelineKey to str
        """
        s, f = self.planner.features(validate_scene(scene))
        modules = dict.fromkeys(k.module_key() for k in pipeline_keys(s, f))
        return {k: compose(k, self.sources, self.shader_dir).code for k in modules}

    def specialization(self, scene: Scene) -> list[str]:
        """Each pipeline of ``scene`` in words: shading, features and the constants it bakes in.

        Returns
        -------
        list of str
        """
        s, f = self.planner.features(validate_scene(scene))
        out = []
        for k in dict.fromkeys(pipeline_keys(s, f)):
            parts = [k.shading, *sorted(k.names() - {k.shading}), f"lights {'/'.join(map(str, f.counts))}"]
            if k.features.specular:
                parts.append(f"shininess {k.shininess:g}")
            out.append(" ".join(parts))
        return out

    def set_sources(self, sources: dict[str, str], *, folder: str | os.PathLike | None = None,
                    scene: Scene | None = None) -> bool:
        """Switch to other WGSL sources (file name -> text), e.g. after an edit.

        ``folder`` is where they come from, for error messages. With ``scene``, its pipelines
        are compiled from the new sources first: if one fails, the renderer keeps the sources
        and pipelines it had and the error is raised. The pipelines of the old sources are
        released.

        Returns
        -------
        changed : bool
            False when ``sources`` equal the current ones (nothing is recompiled).

        Raises
        ------
        ShaderError
            A pipeline of ``scene`` failed to compile from the new sources.
        """
        folder = os.fspath(folder) if folder is not None else self.shader_dir
        with self._device():
            if sources == self.sources:
                self.shader_dir = self.pipelines.shader_dir = folder
                return False
            saved = self.pipelines.use_sources(sources, folder), self.shader_dir
            self.shader_dir, self._last_frame = folder, None
            self._plans.clear()
            if scene is not None:
                try:
                    self.prepare(scene)
                except ShaderError:
                    self.pipelines.restore(saved[0])
                    self.shader_dir = saved[1]
                    raise
            return True

    def prepare(self, scene: Scene) -> int:
        """Compile the pipelines ``scene`` needs that are not cached yet.

        The objects' triangles are made and uploaded too: whether a pipeline culls back faces
        depends on them and on the camera.

        Returns
        -------
        int
            How many pipelines were compiled.
        """
        with self._device():
            before = self.stats["pipelines"]
            self.planner.prepare(validate_scene(scene))
            return self.stats["pipelines"] - before

    # --- rendering -------------------------------------------------------------------------

    def render(self, scene: Scene, *, srgb8: bool = False, copy: bool = True) -> np.ndarray:
        """Render ``scene``.

        Parameters
        ----------
        scene : Scene
            Validated here, unless it is the scene of the last render, unchanged.
        srgb8 : bool, optional
            Return the 8-bit sRGB image a PNG or GIF stores instead, encoded on the device
            from the same float32 frame (3 bytes a pixel read back instead of 16).
        copy : bool, optional
            False: return a read-only array over the memory the frame was read back into,
            with no copy on the host (the same values). The renderer keeps that memory for the
            array while it, or any view of it, is alive, and reuses it afterwards
            (:mod:`wgshade.gpu.readback`). A float frame whose rows are padded on the device
            (a width not a multiple of 16) is then not C-contiguous.

        Returns
        -------
        image : (H, W, 4) float32, or (H, W, 3) uint8 with ``srgb8``
            Linear RGBA, unclamped; row 0 is the top row; alpha is 1 where a surface covers the
            pixel centre and 0 elsewhere. With ``srgb8``: clamped sRGB, equal value for value
            to :func:`wgshade.output.srgb_encode` of the float image.

        Raises
        ------
        SceneError
            Invalid scene, or an image larger than the device allows.
        ShaderError
            The WGSL failed to compile.
        """
        with self._device():
            plan = self._last_frame
            if plan is None or not plan.still_valid(scene):
                v = validate_scene(scene)
                fingerprint = pickled(v)  # once: it finds a kept plan, or keys the new one
                plan = self._known_plan(fingerprint) or self._new_plan(v, fingerprint=fingerprint)
                plan.remember(scene)
            return self.frames.draw8(plan, copy) if srgb8 else self.frames.draw(plan, copy)

    def _new_plan(self, v: Scene, *, check_memory: bool = True, fingerprint: bytes | None = None) -> FramePlan:
        self._last_frame = None  # a failing scene leaves no plan behind
        plan = self.planner.plan(v, check_memory=check_memory)
        self.stats["plans"] += 1
        if fingerprint is not None:  # the validated scene's pickle, already made
            plan.fingerprints = (fingerprint,)
        plan.remember(None)
        if plan.fingerprints:
            self._plans.put(plan.fingerprints[0], plan)
        self._last_frame = plan
        return plan

    def _known_plan(self, fingerprint: bytes | None) -> FramePlan | None:
        """The plan made before from the validated values of this ``fingerprint`` (however the
        scene asked for wrote them: lists or tuples, ints for floats, NumPy scalars), its
        uniforms written again; None where there is none, or it went stale."""
        plan = self._plans.get(fingerprint) if fingerprint is not None else None
        if plan is None or not plan.rebind(self.slots):
            return None
        self._last_frame = plan
        return plan

    def render_frames(self, scene: Scene, frames: int | None = None, *, srgb8: bool = False, copy: bool = True):
        """Render the frames of ``scene``'s ``[animation]``, one after another.

        All frames are made and validated first (a bad frame raises before any is
        rendered); after the first, a frame only rewrites uniforms and vertices.

        Parameters
        ----------
        scene : Scene
            A scene with an ``animation``.
        frames : int, optional
            How many (default: the animation's own ``frames``).
        srgb8 : bool, optional
            Yield 8-bit sRGB frames, as :meth:`render` with ``srgb8``.
        copy : bool, optional
            False: yield read-only frames with no copy on the host, as :meth:`render` with
            ``copy``; each keeps its memory while it is alive.

        Yields
        ------
        image : (H, W, 4) float32, or (H, W, 3) uint8 with ``srgb8``
            As :meth:`render`, one per frame.
        """
        with self._device():  # a closed renderer says so before the scene is looked at
            pass
        steps = self._frames(frame_scenes(scene, frames), srgb8, copy)  # validated there: not again here
        try:
            while True:
                with self._device():  # a step at a time: other threads' renders may come between frames
                    frame = next(steps, None)
                if frame is None:
                    return
                yield frame
        finally:
            with self._lock:
                steps.close()

    def _frames(self, scenes: list[Scene], srgb8: bool, copy: bool):
        plan = self._new_plan(scenes[0])
        if plan.tiles is not None:  # tiles reuse one readback buffer: one frame at a time
            draw = self.frames.draw8 if srgb8 else self.frames.draw
            yield draw(plan, copy)
            for v in scenes[1:]:
                yield draw(self._new_plan(v, check_memory=False), copy)
            return
        yield from self.frames.sequence(plan, scenes[1:], lambda v: self._new_plan(v, check_memory=False), srgb8, copy)

    def encode_srgb8(self, image: np.ndarray) -> np.ndarray:
        """Any float32 linear image through the device's 8-bit sRGB encoder, as :meth:`render`
        with ``srgb8`` applies it to a frame (for checking it on chosen values).

        Parameters
        ----------
        image : (H, W, 4) float32

        Returns
        -------
        (H, W, 3) uint8
        """
        with self._device():
            return self.frames.encode_srgb8(image)
