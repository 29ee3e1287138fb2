"""What an output file records about how it was made (an EXR's ``wgshade:*`` header)."""

from __future__ import annotations

import hashlib
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import wgpu

from .demo import DEMO_TOML
from .gpu.device import fingerprint


def version_line() -> str:
    """``wgshade 0.1.0 (wgpu-py 0.32.0, wgpu-native 29.0.1.1)``."""
    # the native backend's cffi set-up costs 0.2 s: only for --version, not every --help
    from wgpu.backends.wgpu_native import __version__ as native  # noqa: PLC0415

    try:
        own = version("wgshade")
    except PackageNotFoundError:  # run from a checkout that is not installed
        own = "(not installed)"
    return f"wgshade {own} (wgpu-py {wgpu.__version__}, wgpu-native {native})"


def made_by(renderer, scene) -> dict[str, str]:
    """The adapter, driver and vector width ``renderer`` runs on, and each pipeline of ``scene``."""
    made = fingerprint(renderer.adapter)
    return {"adapter": made["adapter"], "driver": made["driver"], "vector_width": made["vector_width"],
            "specialization": "; ".join(renderer.specialization(scene))}


def provenance(path: str | None, scene=None, renderer=None, **more) -> dict[str, str]:
    """The wgshade version, a hash of the scene file (``None``: the built-in demo), with a
    renderer where it was made (:func:`made_by`), and ``more``."""
    text = Path(path).read_bytes() if path else DEMO_TOML.encode()
    out = {"version": version_line(), "scene": path or "<demo>", "scene_sha256": hashlib.sha256(text).hexdigest()}
    if renderer is not None:
        out.update(made_by(renderer, scene))
    out.update(more)
    return out
