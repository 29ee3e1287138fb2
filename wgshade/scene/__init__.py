"""The scene: its model (dataclasses), the field checks and validation that hold files and
Python-built scenes to one set of rules, expressions, and frame sequences."""

from .animation import frame_scenes
from .model import Animation, Camera, Light, Lighting, Material, Object, Path, RenderSettings, Scene
from .validate import load_scene, loads_scene, scene_from_dict, validate_scene

__all__ = ["Animation", "Camera", "Light", "Lighting", "Material", "Object", "Path", "RenderSettings", "Scene",
           "frame_scenes", "load_scene", "loads_scene", "scene_from_dict", "validate_scene"]
