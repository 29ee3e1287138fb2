"""wgshade: headless WGSL shading on lavapipe, proved against a float64 NumPy reference."""

from importlib import metadata as _metadata

from .errors import DeviceError, SceneError, ShaderError, UsageError, WgshadeError
from .gpu.renderer import Renderer
from .reference import reference
from .scene.animation import frame_scenes
from .scene.loading import load_scene, scene_from_dict
from .scene.model import Animation, Camera, Light, Lighting, Material, Object, Path, RenderSettings, Scene, ValidScene
from .scene.validate import validate_scene
from .verify.compare import Comparison, check
from .verify.inspect import Inspection, inspect
from .verify.preview import preview_png
from .watch.watcher import Watcher
from .writer import OutputError

try:
    __version__ = _metadata.version("wgshade")
except _metadata.PackageNotFoundError:  # a checkout that is not installed
    __version__ = "0+unknown"

__all__ = [
    "Animation", "Camera", "Path", "Light", "Lighting", "Material", "Object", "RenderSettings", "Scene", "ValidScene",
    "load_scene", "scene_from_dict", "validate_scene", "frame_scenes",
    "DeviceError", "OutputError", "SceneError", "ShaderError", "UsageError", "WgshadeError",
    "Renderer", "reference", "Comparison", "check", "Inspection", "inspect", "preview_png", "Watcher",
]
