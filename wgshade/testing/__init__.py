"""``wgshade.testing``: prove your own shading in your own CI.

A pytest plugin (enabled by installing wgshade, ``-p no:wgshade`` disables it) with the
session fixture ``wgshade_renderer`` and the option ``--wgshade-artifacts DIR``, and
:func:`assert_matches_reference`, which renders a scene and compares it with wgshade's float64
reference within the derived error budget::

    from wgshade.testing import assert_matches_reference

    def test_my_lighting(wgshade_renderer):
        assert_matches_reference("scenes/sphere.toml", shaders="my_wgsl", renderer=None)
"""

from . import inputs
from .asserts import assert_matches_golden, assert_matches_reference, golden_path, pixel_terms
from .wgsl import assert_wgsl_close, ulp32, wgsl_function

__all__ = ["assert_matches_golden", "assert_matches_reference", "assert_wgsl_close", "golden_path", "inputs",
           "pixel_terms", "ulp32", "wgsl_function"]
