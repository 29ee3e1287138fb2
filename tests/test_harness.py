"""The WGSL lighting functions, one by one on the GPU, against the NumPy reference functions and
the error bounds the budget assumes for them (sampled and adversarial inputs)."""

from __future__ import annotations

import numpy as np

from wgshade.harness import evaluate_wgsl
from wgshade.reference import lighting as ref
from wgshade.reference.budget import DOT_ERR, EPS, NORMALIZE_ERR, ROUND, pow_rel_err

RNG = np.random.default_rng(42)


def _units(n):
    v = RNG.normal(size=(n, 3))
    return (v / np.linalg.norm(v, axis=1, keepdims=True)).astype(np.float32).astype(np.float64)


def test_pow_guarded_within_the_budgets_bound(renderer):
    x = np.concatenate([RNG.uniform(0, 1, 20000), 1 - np.logspace(-7, -1, 2000), [0.0, 1.0, 0.5, 1e-30],
                        -RNG.uniform(0, 1, 100)]).astype(np.float32).astype(np.float64)
    for f in (0.0, 1.0, 2.5, 32.0, 128.0, 1000.0):
        got = evaluate_wgsl(renderer, "pow_guarded", x, np.full_like(x, f)).astype(np.float64)
        want = ref.pow_guarded(x, f)
        assert np.isfinite(got).all()
        if f == 0.0:
            assert (got == 1.0).all()  # x^0 = 1, 0^0 and negative x included
            continue
        assert (got[x <= 0] == 0).all()
        pos = x > 0
        bound = want[pos] * pow_rel_err(x[pos], f) + 2.0 ** -126
        assert (np.abs(got[pos] - want[pos]) <= bound).all(), f


def test_lambert_and_reflect(renderer):
    n, l = _units(20000), _units(20000)
    got = evaluate_wgsl(renderer, "lambert", n, l).astype(np.float64)
    assert (np.abs(got - ref.lambert(n, l)) <= DOT_ERR).all()
    r = evaluate_wgsl(renderer, "reflect_dir", n, l).astype(np.float64)
    assert np.abs(r - ref.reflect_dir(n, l)).max() <= 2 * DOT_ERR + 3 * EPS


def test_safe_normalize_is_finite_at_zero_and_accurate(renderer):
    v = np.concatenate([RNG.normal(size=(20000, 3)) * np.logspace(-15, 15, 20000)[:, None],
                        np.zeros((4, 3)), [[1e-20, 0, 0], [0, 3e-38, 0]]]).astype(np.float32).astype(np.float64)
    got = evaluate_wgsl(renderer, "safe_normalize", v).astype(np.float64)
    assert np.isfinite(got).all() and (got[20000:20004] == 0).all()
    want = ref.safe_normalize(v)
    unit = np.linalg.norm(v, axis=1) > 1e-14
    assert np.abs(got[unit] - want[unit]).max() <= NORMALIZE_ERR


def test_attenuation_and_spot(renderer):
    a = np.abs(RNG.normal(size=(20000, 3))) + [[0.0, 0.0, 0.0]]
    a[:100] = 0.0
    a[:100, 0] = 1e-30  # a0 tiny, d = 0 below: the ATT_MIN clamp
    d = RNG.uniform(0, 100, 20000)
    d[:100] = 0.0
    a, d = a.astype(np.float32).astype(np.float64), d.astype(np.float32).astype(np.float64)
    got = evaluate_wgsl(renderer, "attenuation", a, d).astype(np.float64)
    want = ref.attenuation(a.T, d)
    assert np.isfinite(got).all()
    assert (np.abs(got - want) <= want * (2.5 * EPS + 6 * ROUND)).all()
    l, axis = _units(20000), _units(20000)
    cosc = np.full(20000, np.float64(np.float32(np.cos(np.radians(40)))))
    got = evaluate_wgsl(renderer, "spot_factor", l, axis, cosc, np.full(20000, 8.0)).astype(np.float64)
    want = ref.spot_factor(l, axis, cosc[0], 8.0)
    cos_psi = np.einsum("ij,ij->i", -l, axis)
    clear = np.abs(cos_psi - cosc) > 2 * DOT_ERR  # off the cone's edge
    rel = pow_rel_err(np.maximum(cos_psi, 1e-30), 8.0) + 8.0 * DOT_ERR / np.maximum(cos_psi, 1e-30)
    assert (np.abs(got - want)[clear] <= (want * rel + 2.0 ** -126)[clear]).all()
