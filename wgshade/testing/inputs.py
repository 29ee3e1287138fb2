"""Inputs that find the edge cases of a shading function: zeros of both signs, subnormals,
the largest values, values next to 1 (where x^f is worst conditioned), unit vectors, and
nearly parallel and nearly opposite pairs. Every generator returns float64 arrays that are
exact float32 values, so the GPU and the reference see the same inputs."""

from __future__ import annotations

import numpy as np

F32 = np.finfo(np.float32)


def _f32(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float32).astype(np.float64)


def special_floats() -> np.ndarray:
    """(K,): ±0, the smallest subnormal and normal, values next to 1, 0.5 and 2, the largest
    finite value, and a spread of magnitudes between."""
    one = np.float32(1.0)
    values = [0.0, -0.0, F32.smallest_subnormal, -F32.smallest_subnormal, F32.tiny, -F32.tiny,
              np.nextafter(one, np.float32(0)), one, np.nextafter(one, np.float32(2)), 0.5, 2.0, -1.0,
              F32.max, -F32.max, *np.logspace(-38, 38, 39)]
    return _f32(values)


def near_one(n: int, *, spread: float = 1e-3, rng=None) -> np.ndarray:
    """(n,): values in [1 − spread, 1], densest next to 1, and 1 itself: where x^f loses the
    most (its condition number is f)."""
    rng = np.random.default_rng(rng)
    return _f32(np.concatenate([[1.0], 1.0 - np.sort(rng.uniform(0, 1, n - 1) ** 3) * spread]))


def unit_vectors(n: int, *, rng=None) -> np.ndarray:
    """(n, 3): directions spread over the sphere, the axes among them, rounded to float32."""
    rng = np.random.default_rng(rng)
    v = np.concatenate([np.eye(3), -np.eye(3), rng.normal(size=(max(n - 6, 0), 3))])[:n]
    return _f32(v / np.linalg.norm(v, axis=1, keepdims=True))


def nearly_parallel(n: int, *, angle: float = 1e-3, rng=None) -> tuple[np.ndarray, np.ndarray]:
    """Two (n, 3) unit vector arrays whose pairs are at most ``angle`` radians apart (exactly
    parallel for the first)."""
    rng = np.random.default_rng(rng)
    a = unit_vectors(n, rng=rng)
    side = np.cross(a, unit_vectors(n, rng=rng))
    side /= np.maximum(np.linalg.norm(side, axis=1, keepdims=True), 1e-300)
    t = rng.uniform(0, angle, n)
    t[0] = 0.0
    b = np.cos(t)[:, None] * a + np.sin(t)[:, None] * side
    return a, _f32(b / np.linalg.norm(b, axis=1, keepdims=True))


def nearly_opposite(n: int, *, angle: float = 1e-3, rng=None) -> tuple[np.ndarray, np.ndarray]:
    """As :func:`nearly_parallel`, with the second vector of each pair reversed."""
    a, b = nearly_parallel(n, angle=angle, rng=rng)
    return a, -b
