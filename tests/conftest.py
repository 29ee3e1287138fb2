"""GPU tests probe the adapter once. Under CI=true they must run on lavapipe: a missing
adapter fails the run instead of skipping it."""

from __future__ import annotations

import os

import pytest

pytest_plugins = ["pytester"]  # tests/test_testing.py runs users' test files

IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")
if IN_CI:
    os.environ.setdefault("WGPUPY_WGPU_ADAPTER_NAME", "llvmpipe")
os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")

_probe: dict = {}


def _renderer():
    if "renderer" not in _probe:
        from wgshade import Renderer
        try:
            _probe["renderer"] = Renderer()
        except Exception as e:  # DeviceError, or wgpu's own for a missing driver
            _probe["renderer"] = None
            _probe["error"] = f"{type(e).__name__}: {e}"
    return _probe["renderer"]


def pytest_report_header(config):
    r = _renderer()
    if r is None:
        return f"wgshade adapter: NONE ({_probe['error']})"
    return f"wgshade adapter: {r.adapter_description}"


@pytest.fixture(scope="session")
def renderer():
    r = _renderer()
    if r is None:
        if IN_CI:
            pytest.fail(f"CI=true but no WebGPU adapter: {_probe['error']}", pytrace=False)
        pytest.skip(f"no WebGPU adapter: {_probe['error']}")
    return r


@pytest.fixture
def shared_device(renderer, monkeypatch):
    """Commands run in-process get the session's renderer where they would create one
    without --shaders (a new device costs about a second)."""
    import wgshade.cli
    import wgshade.distributed.local
    import wgshade.gpu.renderer
    import wgshade.verify.compare
    import wgshade.watch.reload

    real = wgshade.gpu.renderer.Renderer

    def make(*, shader_dir=None):
        return renderer if shader_dir is None else real(shader_dir=shader_dir)

    for module in (wgshade.gpu.renderer, wgshade.cli, wgshade.verify.compare, wgshade.distributed.local,
                   wgshade.watch.reload):
        monkeypatch.setattr(module, "Renderer", make)
    return renderer
