"""The comparison's counts on a synthetic image whose faults are placed by hand."""

from __future__ import annotations

import numpy as np

from wgshade.verify.compare import compare_images, pixel_verdicts


def test_failing_pixels_counts_each_kind_of_fault_once_per_pixel():
    ref = np.zeros((4, 4, 4))
    ref[..., :3] = 0.5
    ref[:2, ..., 3] = 1.0  # the top half covered, the bottom half the background (0.5 grey)
    budget = np.full((4, 4, 3), 1e-3)
    dont_care = np.zeros((4, 4), bool)
    gpu = ref.astype(np.float32)
    assert compare_images(gpu, ref, budget, dont_care).failing_pixels == 0
    gpu[0, 0, :3] += 0.01  # three channels over budget: one pixel
    gpu[0, 1, 3] = 0.0  # coverage mismatch
    gpu[1, 0, 2] = np.nan
    gpu[3, 3, 1] = 0.4  # a background that is not the clear colour
    gpu[1, 1, 0] += 0.5e-3  # within budget
    dont_care[1, 2] = True
    gpu[1, 2, :3] = 9.0  # not compared
    c = compare_images(gpu, ref, budget, dont_care)
    assert c.failing_pixels == 4 and c.over_budget == 3 + 1 + 1 and c.coverage_mismatches == 1
    bad = pixel_verdicts(gpu, ref, budget, dont_care)[1]
    assert sorted(zip(*np.nonzero(bad), strict=True)) == [(0, 0), (0, 1), (1, 0), (3, 3)]


def test_failing_pixels_agree_with_pixel_verdicts_on_random_faults():
    """compare_images counts its failing pixels from the gathered pixels, pixel_verdicts maps
    them over the whole image: the two must name the same pixels."""
    rng = np.random.default_rng(4)
    ref = np.zeros((64, 64, 4))
    ref[..., :3] = rng.uniform(0, 2, (64, 64, 3))
    ref[..., 3] = rng.random((64, 64)) < 0.7
    budget = rng.uniform(1e-7, 1e-5, (64, 64, 3))
    dont_care = rng.random((64, 64)) < 0.05
    gpu = ref.astype(np.float32)
    flat = gpu.reshape(-1, 4)
    k = rng.permutation(len(flat))[:800]
    flat[k[:200], 0] += 1e-4  # over budget (or a wrong background)
    flat[k[200:400], 3] = 1.0 - flat[k[200:400], 3]
    flat[k[400:600], 1] = np.nan
    flat[k[600:], 2] += rng.uniform(0, 2e-5, 200).astype(np.float32)  # some within budget
    c = compare_images(gpu, ref, budget, dont_care)
    bad = pixel_verdicts(gpu, ref, budget, dont_care)[1]
    assert 500 < c.failing_pixels == bad.sum()
