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
