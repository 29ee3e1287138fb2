"""The scene: its model (dataclasses), the field checks and validation that hold files and
Python-built scenes to one set of rules (``validate``), expressions (``expr``), and frame
sequences (``paths``, ``animation``).

Only the model is imported here: validation needs geometry (triangle estimates, mesh files),
which needs the model, so the package's import stays free of cycles.
"""

from .model import Animation, Camera, Light, Lighting, Material, Object, Path, RenderSettings, Scene

__all__ = ["Animation", "Camera", "Light", "Lighting", "Material", "Object", "Path", "RenderSettings", "Scene"]
