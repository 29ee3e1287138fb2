"""Scene builders and the GPU-against-reference assertion shared by the tests."""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass

import numpy as np

import wgshade
from wgshade.reference.budget import raster_budget
from wgshade.reference.raster import raster_reference
from wgshade.verify.compare import Comparison, compare_images

L, O, M = wgshade.Light, wgshade.Object, wgshade.Material

# A 40 × 32 sphere whose camera orbits while its light moves: 40 is not a multiple of 16, so
# the device pads its readback rows.
ANIMATED = """
[render]
width = 40
height = 32
[camera]
eye = [0, 1, 4]
[[light]]
type = "point"
position = [2, 2, 3]
[[object]]
shape = "sphere"
segments = 16
[object.material]
specular = [1, 1, 1]
shininess = 20
[animation]
frames = 6
fps = 12
[[animation.path]]
key = "camera.eye"
orbit = 360
[[animation.path]]
key = "light[0].position"
from = [2, 2, 3]
to = [-2, 2, 3]
"""


def scene(objects, lights, *, size=96, **sections) -> wgshade.Scene:
    return wgshade.Scene(render=wgshade.RenderSettings(width=size, height=size), objects=list(objects),
                         lights=list(lights), **sections)


def shiny(f=32.0, **kw) -> wgshade.Material:
    return M(specular=(0.9, 0.8, 0.7), shininess=f, **kw)


def assert_matches_reference(renderer, s, *, min_compared=0.3, goal=True) -> Comparison:
    """Render on the GPU, compare with the raster reference within the derived budget.

    ``min_compared``: the share of covered pixels that must be compared (not
    don't-care), so a test cannot pass by masking everything. ``goal``: also
    require the project goal |err| ≤ 1e-5·(1 + |ref|) on every compared pixel
    channel (see docs/error-budget.md).
    """
    v = wgshade.validate_scene(s)
    gpu = renderer.render(v)
    res = raster_reference(v)
    budget = raster_budget(v, res.meshes, res.fragments)
    c = compare_images(gpu, res.image, budget, res.fragments.dont_care)
    covered = int(res.fragments.covered.sum())
    compared_covered = int((res.fragments.covered & ~res.fragments.dont_care).sum())
    assert covered > 0, "the scene covers no pixel"
    assert compared_covered >= min_compared * covered, c.summary()
    assert np.isfinite(gpu).all()
    assert c.ok, c.summary()
    if goal:
        assert c.over_goal == 0, c.summary()
    return c


@dataclass
class Result:
    returncode: int
    stdout: str
    stderr: str


def run_cli(*args) -> Result:
    """``wgshade ARGS`` in-process, through the same main() the console script calls."""
    from wgshade.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as e:  # argparse's usage errors
            code = e.code
    return Result(code, out.getvalue(), err.getvalue())
