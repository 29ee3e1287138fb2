"""The reference's threads change no bit: parts of the pixels and chunks ahead, in order."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from helpers import L, O, scene, shiny

import wgshade
from wgshade.reference import parts
from wgshade.reference.budget import raster_budget
from wgshade.reference.raster import raster_reference


def test_by_parts_puts_the_parts_back_in_order():
    x = np.random.default_rng(1).normal(size=(100_000, 3))
    seen = []

    def fn(p):
        seen.append((p.start, p.stop, threading.get_ident()))
        return np.sin(x[p]) * x[p].sum(axis=1, keepdims=True)

    whole = fn(slice(0, len(x)))
    seen.clear()
    split = parts.by_parts(fn, len(x), threads=4)
    assert np.array_equal(split, whole)
    assert sorted(seen)[0][0] == 0 and sorted(seen)[-1][1] == len(x) and len(seen) == 4
    assert all(a[1] == b[0] for a, b in zip(sorted(seen), sorted(seen)[1:], strict=False))  # consecutive, no overlap
    seen.clear()
    parts.by_parts(fn, parts.MIN_PART, threads=4)  # too small to split
    assert len(seen) == 1


def test_ahead_keeps_the_order_and_a_bounded_number_waiting():
    running, most = [0], [0]
    lock = threading.Lock()

    def fn(i):
        with lock:
            running[0] += 1
            most[0] = max(most[0], running[0])
        time.sleep(0.002 * (i % 3))  # out of order finishing
        with lock:
            running[0] -= 1
        return i * i

    got = []
    for v in parts.ahead(fn, range(40), threads=3):
        got.append(v)
        time.sleep(0.001)
    assert got == [i * i for i in range(40)]
    assert most[0] <= 3
    with pytest.raises(ZeroDivisionError):
        list(parts.ahead(lambda i: 1 // (i - 5), range(10), threads=2))


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_the_reference_is_the_same_in_one_thread_and_in_several(monkeypatch, shading):
    """Fragments, image and budget, bit for bit, on enough pixels for several parts."""
    torus = O(shape="torus", segments=(40, 20), minor=0.5, scale=1.4, rotate=(60, 0, 0), shading=shading,
              material=shiny(20))
    s = wgshade.validate_scene(scene([torus],
                                     [L(type="point", position=(2, 2, 3)), L(type="directional", direction=(0, -1, -1))],
                                     size=320, lighting=wgshade.Lighting(two_sided=True)))

    def run():
        res = raster_reference(s)
        return res, raster_budget(s, res.meshes, res.fragments)

    monkeypatch.setattr(parts, "THREADS", 4)
    (many, many_budget) = run()
    assert int(many.fragments.covered.sum()) >= 2 * parts.MIN_PART  # split into parts
    monkeypatch.setattr(parts, "THREADS", 1)
    (one, one_budget) = run()
    assert np.array_equal(many.image, one.image)
    assert np.array_equal(many_budget, one_budget)
    for name in ("covered", "dont_care", "obj", "tri", "bary", "plane", "plane_grad", "anchor"):
        assert np.array_equal(getattr(many.fragments, name), getattr(one.fragments, name)), name
