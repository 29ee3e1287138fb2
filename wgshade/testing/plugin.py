"""The pytest plugin (entry point ``pytest11: wgshade``): the ``wgshade_renderer`` fixture,
``--wgshade-artifacts DIR``, and a missing adapter that fails under ``CI=true`` and skips
elsewhere. Under pytest-xdist each worker is its own process with its own device."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from ..errors import DeviceError
from . import asserts


def pytest_addoption(parser):
    group = parser.getgroup("wgshade")
    group.addoption("--wgshade-artifacts", metavar="DIR", default=None,
                    help="where failing wgshade assertions write the render, the reference and the heatmap "
                         "(default: wgshade-artifacts under pytest's basetemp)")
    group.addoption("--wgshade-update", action="store_true", default=False,
                    help="rewrite the goldens of assert_matches_golden from this run")


@pytest.fixture(scope="session", autouse=True)
def _wgshade_artifact_root(request, tmp_path_factory):
    root = request.config.getoption("--wgshade-artifacts")
    asserts.ARTIFACT_ROOT = Path(root).resolve() if root else tmp_path_factory.getbasetemp() / "wgshade-artifacts"
    asserts.UPDATE_GOLDENS = bool(request.config.getoption("--wgshade-update"))
    yield


@pytest.fixture(autouse=True)
def _wgshade_current_test(request):
    """Goldens live next to the running test's file."""
    asserts.CURRENT_TEST = Path(str(request.node.path))
    yield
    asserts.CURRENT_TEST = None


def _in_ci() -> bool:
    return os.environ.get("CI", "").lower() in ("1", "true", "yes")


@pytest.fixture(scope="session")
def wgshade_renderer():
    """This process's :class:`wgshade.Renderer` (one device, pipelines cached): the one
    :func:`wgshade.testing.assert_matches_reference` uses by default. Without a WebGPU adapter
    the test skips, or fails under ``CI=true``, with the fix."""
    try:
        return asserts.renderer_for(None)
    except DeviceError as e:
        if _in_ci():
            pytest.fail(f"CI=true but {e}", pytrace=False)
        pytest.skip(str(e))
