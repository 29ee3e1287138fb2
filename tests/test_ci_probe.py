"""Under CI=true a missing adapter fails the GPU tests instead of skipping them."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

TESTS = pathlib.Path(__file__).resolve().parent


def _run_gpu_test(env_extra: dict) -> subprocess.CompletedProcess:
    env = dict(os.environ, **env_extra)
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           str(TESTS / "test_render.py::test_background_and_alpha")],
                          capture_output=True, text=True, env=env, cwd=TESTS.parent)


def test_ci_without_adapter_fails_not_skips():
    r = _run_gpu_test({"CI": "true", "WGPUPY_WGPU_ADAPTER_NAME": "no-such-adapter"})
    assert r.returncode != 0, r.stdout
    assert "no WebGPU adapter" in r.stdout and "skipped" not in r.stdout.splitlines()[-1]


def test_without_ci_a_missing_adapter_skips():
    r = _run_gpu_test({"CI": "", "WGPUPY_WGPU_ADAPTER_NAME": "no-such-adapter"})
    assert r.returncode == 0 and "skipped" in r.stdout.splitlines()[-1], r.stdout
