"""The compute harness itself: it evaluates the shipped WGSL functions element-wise, on any
count of inputs. Their accuracy on sampled and adversarial inputs, against the reference
functions and the budget's bounds, is tests/test_stability.py's (the function cases)."""

from __future__ import annotations

import numpy as np
import pytest

from wgshade.gpu.harness import FUNCTIONS, evaluate_wgsl
from wgshade.reference import lighting as ref


def test_exact_values_come_back_exactly(renderer):
    e = np.eye(3)
    assert evaluate_wgsl(renderer, "lambert", e, e).tolist() == [1.0, 1.0, 1.0]
    assert evaluate_wgsl(renderer, "lambert", e, -e).tolist() == [0.0, 0.0, 0.0]
    assert evaluate_wgsl(renderer, "reflect_dir", e, e).tolist() == e.tolist()
    assert evaluate_wgsl(renderer, "pow_guarded", np.array([0.0, 2.0, -1.0]), np.array([0.0, 3.0, 2.0])).tolist() \
        == [1.0, 8.0, 0.0]


@pytest.mark.parametrize("n", [1, 63, 65, 64 * 1024 + 7])  # partial workgroups; a second row of the dispatch
def test_every_element_is_evaluated_in_order(renderer, n):
    x = np.linspace(0.25, 4.0, n)
    along_x = np.c_[np.ones(n), np.zeros(n), np.zeros(n)]
    got = evaluate_wgsl(renderer, "lambert", np.c_[x, np.zeros(n), np.zeros(n)], along_x)  # x·1 + 0 + 0: exact
    assert np.array_equal(got, x.astype(np.float32))
    v = np.c_[x, 2 * x, -x]
    assert np.allclose(evaluate_wgsl(renderer, "safe_normalize", v), ref.safe_normalize(v), atol=1e-6)


def test_arguments_are_checked():
    with pytest.raises(TypeError, match="2 arguments"):
        evaluate_wgsl(None, "lambert", np.zeros((1, 3)))
    assert set(FUNCTIONS) >= {"pow_guarded", "lambert", "safe_normalize", "reflect_dir", "attenuation", "spot_factor"}


def test_inputs_are_chunked_to_the_device_and_give_the_same_values(renderer):
    n = 1000
    v = np.random.default_rng(3).normal(size=(n, 3))
    whole = evaluate_wgsl(renderer, "safe_normalize", v)
    for chunk in (1, 63, 64, 999):
        assert np.array_equal(evaluate_wgsl(renderer, "safe_normalize", v, max_elements=chunk), whole)


def test_more_inputs_than_one_storage_binding_holds(renderer):
    """`wgshade stability --inputs 10000000` bound 160 MB, over lavapipe's 128 MiB
    max_storage_buffer_binding_size, and ended in a traceback."""
    n = int(renderer.device.limits["max-storage-buffer-binding-size"]) // 16 + 7
    x = np.arange(n, dtype=np.float32)
    zeros = np.zeros(n, np.float32)
    got = evaluate_wgsl(renderer, "lambert", np.c_[x, zeros, zeros], np.c_[np.ones(n, np.float32), zeros, zeros])
    assert got.shape == (n,) and np.array_equal(got, x)  # x·1 + 0 + 0 is exact; order kept
