"""GPU against reference: the figures `wgshade check` prints and the tests assert."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..gpu.renderer import Renderer
from ..output import srgb_encode
from ..reference.budget import raster_budget
from ..reference.raster import raster_reference
from ..scene.model import Scene
from ..scene.validate import validate_scene

GOAL = 1e-5  # the project's goal: |GPU − ref| ≤ GOAL·(1 + |ref|) on compared pixels


@dataclass
class Comparison:
    """Per-pixel comparison of a GPU render with the raster reference.

    Attributes
    ----------
    compared : int
        Pixels compared (all but the don't-care ones near edges and depth ties).
    coverage_mismatches : int
        Compared pixels where the GPU's alpha differs from the reference's.
    over_budget : int
        Compared pixel channels whose error exceeds the derived budget.
    max_abs, rmse : float
        Of |GPU − ref| over the compared covered pixels' RGB.
    max_goal_ratio : float
        max |GPU − ref| / (GOAL · (1 + |ref|)): ≤ 1 meets the goal.
    max_budget_ratio : float
        max |GPU − ref| / budget: ≤ 1 is within the derived budget.
    over_goal : int
        Compared pixel channels that miss the goal (not a failure of the budget: see
        docs/error-budget.md; the tests require 0).
    over_attainable_goal : int
        Of those, the channels whose derived budget is itself within the goal, i.e. where
        float32 arithmetic could have met it: 0 means every miss is at an ill-conditioned
        pixel (shininess far above 128, the stability catalogue's stiff cases).
    failing_pixels : int
        Compared pixels that fail: a channel over its budget, a coverage mismatch, a value that is
        not finite, or a wrong background (:func:`pixel_verdicts`).
    """

    compared: int
    coverage_mismatches: int
    over_budget: int
    max_abs: float
    rmse: float
    max_goal_ratio: float
    max_budget_ratio: float
    over_goal: int = 0
    over_attainable_goal: int = 0
    failing_pixels: int = 0
    gpu_seconds: float = float("nan")
    reference_seconds: float = float("nan")

    @property
    def ok(self) -> bool:
        return self.coverage_mismatches == 0 and self.over_budget == 0

    def summary(self) -> str:
        """The figures on one line, ending in PASS or FAIL."""
        return (f"compared {self.compared} px: coverage mismatches {self.coverage_mismatches}, "
                f"over budget {self.over_budget}; max abs {self.max_abs:.3g}, rmse {self.rmse:.3g}, "
                f"max err/budget {self.max_budget_ratio:.3g}, max err/goal {self.max_goal_ratio:.3g} "
                f"({self.over_goal} channels over it, {self.over_attainable_goal} where attainable); "
                f"GPU {1e3 * self.gpu_seconds:.1f} ms, reference {1e3 * self.reference_seconds:.1f} ms")


def compare_images(gpu: np.ndarray, ref: np.ndarray, budget: np.ndarray, dont_care: np.ndarray,
                   **times) -> Comparison:
    """Compare float images (H, W, 4) with a budget (H, W, 3) off the ``dont_care`` (H, W) mask.

    The covered and the background pixels are gathered once, so that no full-image float64
    temporaries are made (at 1024² they took half of the comparison's 0.6 s). The failing
    pixels are :func:`pixel_verdicts`' (tested to agree)."""
    care = ~dont_care.ravel()
    g, r = gpu.reshape(-1, 4), ref.reshape(-1, 4)
    cover_mismatch = care & (g[:, 3] != r[:, 3])
    lit = np.flatnonzero(care & (r[:, 3] == 1.0) & (g[:, 3] == 1.0))
    err = np.abs(g[lit, :3].astype(np.float64) - r[lit, :3])
    ref_lit = r[lit, :3]
    bnd = budget.reshape(-1, 3)[lit]
    bg = np.flatnonzero(care & (r[:, 3] == 0.0))
    bg_err = np.abs(g[bg, :3].astype(np.float64) - r[bg, :3])  # the clear colour, rounded once
    bg_over = bg_err > 2.0 ** -24 * np.abs(r[bg, :3])
    over_lit = err > bnd
    not_finite = ~np.isfinite(g[:, :3]) & care[:, None]
    over = int(over_lit.sum() + bg_over.sum() + not_finite.sum())
    if err.size:
        max_abs, rmse = float(err.max()), float(np.sqrt(np.mean(err ** 2)))
        goal_tol = GOAL * (1.0 + np.abs(ref_lit))
        goal_ratio = err / goal_tol
        goal, over_goal = float(goal_ratio.max()), int((goal_ratio > 1.0).sum())
        over_attainable = int(((goal_ratio > 1.0) & (bnd <= goal_tol)).sum())
        ratio = float((err / bnd).max())
    else:
        max_abs = rmse = goal = ratio = 0.0
        over_goal = over_attainable = 0
    bad = cover_mismatch | not_finite.any(axis=1)
    bad[lit] |= (over_lit | np.isnan(err)).any(axis=1)
    bad[bg] |= bg_over.any(axis=1)  # where the GPU covers a background pixel, a mismatch already
    return Comparison(int(care.sum()), int(cover_mismatch.sum()), over, max_abs, rmse, goal, ratio, over_goal,
                      over_attainable, int(bad.sum()), **times)


def pixel_verdicts(gpu: np.ndarray, ref: np.ndarray, budget: np.ndarray,
                   dont_care: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel (H, W): the worst channel's error / budget (0 where not compared or not
    covered by both), and whether the pixel fails: over its budget, a coverage mismatch, a
    value that is not finite, or a background other than the clear colour rounded once."""
    care = ~dont_care
    ratio = np.zeros(dont_care.shape)
    both = care & (ref[..., 3] == 1.0) & (gpu[..., 3] == 1.0)
    err = np.abs(gpu[..., :3].astype(np.float64) - ref[..., :3])
    with np.errstate(divide="ignore", invalid="ignore"):
        per = np.where(budget > 0, err / budget, np.where(err > 0, np.inf, 0.0))
    ratio[both] = np.nan_to_num(per[both].max(axis=1), nan=np.inf, posinf=np.inf)
    bg = care & (ref[..., 3] == 0.0) & (gpu[..., 3] == 0.0)
    bg_bad = bg & (err > 2.0 ** -24 * np.abs(ref[..., :3])).any(axis=2)
    bad = care & ((ratio > 1.0) | (gpu[..., 3] != ref[..., 3]) | ~np.isfinite(gpu[..., :3]).all(axis=2) | bg_bad)
    return ratio, bad


def heatmap(ratio: np.ndarray, bad: np.ndarray, dont_care: np.ndarray) -> np.ndarray:
    """An (H, W, 3) uint8 picture of :func:`pixel_verdicts`.

    Black: exact. Blue to white: error / budget on a log scale from 1e-4 to 1, i.e. within
    budget. Red: a failing pixel. Dark grey: don't-care pixels.
    """
    t = np.clip((np.log10(np.maximum(ratio, 1e-30)) + 4.0) / 4.0, 0.0, 1.0)  # 1e-4 -> 0, 1 -> 1
    out = np.zeros(dont_care.shape + (3,))
    out[..., 0] = out[..., 1] = t ** 2
    out[..., 2] = np.where(t > 0, 0.35 + 0.65 * t, 0.0)
    out[bad] = (1.0, 0.0, 0.0)
    out[dont_care] = (0.15, 0.15, 0.15)
    return np.round(out * 255).astype(np.uint8)


def png_outside_budget(png: np.ndarray, ref: np.ndarray, budget: np.ndarray, dont_care: np.ndarray) -> int:
    """Compared pixel channels of an 8-bit sRGB PNG (H, W, 3) that no value within the
    budget of the reference could have quantized to.

    The PNG step (clamp, sRGB encode, round) is monotone, so a float within
    [ref − budget, ref + budget] must land in [q(ref − budget), q(ref + budget)]: the
    quantization error needs no tolerance of its own.
    """

    care = ~dont_care & (ref[..., 3] == 1.0)
    lo = srgb_encode(ref[..., :3] - budget)
    hi = srgb_encode(ref[..., :3] + budget)
    bad = (png < lo) | (png > hi)
    return int(bad[care].sum())


def check(scene: Scene, renderer=None) -> Comparison:
    """Render ``scene`` on the GPU and compare it with the raster reference.

    Every pixel is held to its derived error budget (docs/error-budget.md); pixels within the
    rasterization margin of an edge are don't-care.

    Parameters
    ----------
    scene : Scene
    renderer : Renderer, optional
        The device to render on (default: a new one).

    Returns
    -------
    Comparison
        The figures; ``Comparison.ok`` is the verdict.

    Raises
    ------
    SceneError
        An invalid scene.
    ShaderError
        The WGSL failed to compile.
    """
    return render_and_check(scene, renderer)[1]


def render_and_check(scene: Scene, renderer=None) -> tuple[np.ndarray, Comparison]:
    """As :func:`check`, also returning the GPU's (H, W, 4) float32 image it compared."""

    s = validate_scene(scene)
    renderer = renderer or Renderer()
    renderer.render(s)  # warm: pipelines and buffers
    t0 = time.perf_counter()
    gpu = renderer.render(s)
    t1 = time.perf_counter()
    result = raster_reference(s)
    budget = raster_budget(s, result.meshes, result.fragments)
    t2 = time.perf_counter()
    return gpu, compare_images(gpu, result.image, budget, result.fragments.dont_care,
                               gpu_seconds=t1 - t0, reference_seconds=t2 - t1)
