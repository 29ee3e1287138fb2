"""This project's shading, proved with wgshade.testing."""

import pathlib
import subprocess
import sys

import numpy as np
import pytest

from wgshade.testing import assert_matches_golden, assert_matches_reference, assert_wgsl_close, inputs, wgsl_function

HERE = pathlib.Path(__file__).parent.parent


@pytest.mark.parametrize("scene", ["sphere.toml", "torus.toml"])
def test_scenes_match_the_reference(wgshade_renderer, scene):
    assert_matches_reference(HERE / "scenes" / scene)


def test_wrapped_diffuse(wgshade_renderer):
    fn = wgsl_function(HERE / "shaders" / "wrap.wgsl", "wrapped_diffuse")
    n, l = inputs.nearly_opposite(20000, angle=0.6, rng=1)

    def reference(n, l):
        return np.maximum((np.einsum("...i,...i->...", n, l) + 0.3) / 1.3, 0.0)

    assert_wgsl_close(fn, reference, (n, l), ulp=4, atol=1e-7)


def test_torus_golden(wgshade_renderer):
    assert_matches_golden(HERE / "scenes" / "torus.toml", "torus", atol=1e-5, rtol=1e-5)


@pytest.mark.xfail(strict=True, reason="a deliberately wrong diffuse term: the check must catch it")
def test_a_wrong_shader_is_caught(wgshade_renderer, tmp_path):
    subprocess.run([sys.executable, "-m", "wgshade", "shaders", "--export", str(tmp_path)], check=True,
                   capture_output=True)
    lighting = tmp_path / "lighting.wgsl"
    lighting.write_text(lighting.read_text().replace("return c.diffuse * lambert(n, l);",
                                                     "return c.diffuse * lambert(n, l) * 1.002;"))
    assert_matches_reference(HERE / "scenes" / "sphere.toml", shaders=tmp_path)
