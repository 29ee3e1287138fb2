"""``wgshade.testing``: prove your own shading in your own CI.

A pytest plugin (enabled by installing wgshade, ``-p no:wgshade`` disables it) with the
session fixture ``wgshade_renderer`` and the option ``--wgshade-artifacts DIR``, and
:func:`assert_matches_reference`, which renders a scene and compares it with wgshade's float64
reference within the derived error budget::

    from wgshade.testing import assert_matches_reference

    def test_my_lighting(wgshade_renderer):
        assert_matches_reference("scenes/sphere.toml", shaders="my_wgsl", renderer=None)
"""

from .asserts import assert_matches_golden, assert_matches_reference, golden_path, pixel_terms

__all__ = ["assert_matches_golden", "assert_matches_reference", "golden_path", "pixel_terms"]
