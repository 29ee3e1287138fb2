"""One renderer, many threads: renders, sequences, checks and the testing assertions from any
number of threads give a single thread's images bit for bit, and nothing reaches a panic in
wgpu-native. The cases that could abort the interpreter run in a process of their own."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import threading

import numpy as np
import pytest
from helpers import L, M, O, scene

import wgshade

SPHERE = dict(size=256)


def _scenes() -> list:
    """Scenes of one pipeline and of several: values, sizes and shading differ."""
    lit = M(specular=(1, 1, 1), shininess=20)
    return [scene([O(shape="sphere", material=lit)], [L(position=(1.0, 2.0, 3.0))], **SPHERE),
            scene([O(shape="sphere", material=lit)], [L(position=(-1.0, 2.0, 3.0), diffuse=(0.9, 0.2, 0.1))], **SPHERE),
            scene([O(shape="torus", shading="gouraud")], [L(type="directional", direction=(0, -1, -1))], size=96),
            scene([O(shape="plane", shading="flat", scale=2.0)], [L(position=(0.0, 0.0, 2.0))], size=128)]


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, PYTHONPATH=os.path.dirname(__file__)))


def test_four_threads_sharing_a_renderer_render_bit_for_bit_without_an_abort():
    """The issue's case, in a process of its own (an abort would take the test process): four
    threads, 15 renders each of a 256² sphere, in turn with other scenes."""
    r = _run("""
        import threading, numpy as np, wgshade
        from test_threads import _scenes
        scenes = _scenes()
        r = wgshade.Renderer()
        alone = [r.render(s) for s in scenes]
        bad, errors = [], []
        def work(k):
            try:
                for i in range(15):
                    j = (i + k) % len(scenes)
                    image = r.render(scenes[j], copy=bool(i % 3))
                    if not np.array_equal(image, alone[j]):
                        bad.append((k, i))
            except BaseException as e:
                errors.append(repr(e))
        threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
        [t.start() for t in threads]
        [t.join() for t in threads]
        print("bad", bad, "errors", errors)
        assert not bad and not errors
    """)
    assert r.returncode == 0, (r.returncode, r.stdout, r.stderr[-3000:])


def test_a_sequence_advanced_from_other_threads_between_their_renders(renderer):
    """A render_frames generator made in one thread and advanced in others, with renders of
    other scenes between its frames: the frames of a single thread, copied and lent."""
    s = wgshade.validate_scene(scene([O(shape="sphere", segments=24, material=M(specular=(1, 1, 1), shininess=8))],
                                     [L(position=(1.0, 2.0, 3.0))], size=96))
    import dataclasses

    s = wgshade.validate_scene(dataclasses.replace(s, animation=wgshade.Animation(
        frames=6, paths=[wgshade.Path(key="light[0].position", orbit=180.0)])))
    other = _scenes()[2]
    for copy in (True, False):
        alone = [np.array(f) for f in renderer.render_frames(s, copy=copy)]
        other_alone = renderer.render(other)
        frames = renderer.render_frames(s, copy=copy)
        got, others = [], []

        def step(frames=frames, got=got, others=others):
            got.append(np.array(next(frames)))
            others.append(renderer.render(other))

        for _ in range(6):
            t = threading.Thread(target=step)
            t.start()
            t.join()
        frames.close()
        assert all(np.array_equal(a, b) for a, b in zip(got, alone, strict=True))
        assert all(np.array_equal(o, other_alone) for o in others)


def test_checks_and_assertions_from_threads_agree_with_one_thread(renderer):
    from wgshade.testing import assert_matches_reference

    scenes = _scenes()[1:]
    alone = [wgshade.check(s, renderer).summary().split(";")[0] for s in scenes]
    got, errors = {}, []

    def work(k):
        try:
            got[k] = wgshade.check(scenes[k], renderer).summary().split(";")[0]
            assert_matches_reference(scenes[k], renderer=renderer)
        except BaseException as e:  # noqa: BLE001 (reported below)
            errors.append(repr(e))

    threads = [threading.Thread(target=work, args=(k,)) for k in range(len(scenes))]
    [t.start() for t in threads]
    [t.join() for t in threads]
    assert errors == [] and [got[k] for k in range(len(scenes))] == alone


def test_a_closed_renderer_refuses_and_its_lent_frames_stay_readable():
    s = _scenes()[3]
    with wgshade.Renderer() as r:
        lent = r.render(s, copy=False)
        copied = r.render(s)
    assert np.array_equal(lent, copied)
    with pytest.raises(wgshade.UsageError, match="closed"):
        r.render(s)
    with pytest.raises(wgshade.UsageError, match="closed"):
        next(r.render_frames(s))
    r.close()  # again: nothing


def test_a_lost_device_is_a_device_error_and_the_next_render_makes_a_new_one():
    s = _scenes()[3]
    r = wgshade.Renderer()
    before = r.render(s)
    r.device.destroy()  # as a driver reset would leave it
    with pytest.raises(wgshade.DeviceError, match="lost"):
        r.render(_scenes()[2])
    assert np.array_equal(r.render(s), before) and r.stats["devices_lost"] == 1
    r.close()


def test_a_mapped_readback_buffer_is_refused_before_the_submit_that_would_panic(renderer):
    """wgpu-native panics (and aborts Python) on a submit that copies into a mapped buffer;
    the frame drawer checks first."""
    from wgshade.gpu.readback import map_read

    s = _scenes()[3]
    renderer.render(s)
    target = renderer.frames.target
    map_read(target.readback)
    try:
        with pytest.raises(wgshade.UsageError, match="mapped"):
            renderer.render(s)
    finally:
        target.readback.unmap()
    assert np.array_equal(renderer.render(s), renderer.render(s))


def test_renderers_made_and_closed_do_not_hold_memory():
    """200 renderers made, used and closed: resident memory grows by at most 20 MB (measured
    after 20 to warm the allocator, in a process of its own)."""
    r = _run("""
        import gc, os, wgshade
        from test_threads import _scenes
        s = _scenes()[3]
        def rss():
            with open("/proc/self/statm") as f:
                return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
        def one():
            with wgshade.Renderer() as r:
                r.render(s)
        for _ in range(20):
            one()
        gc.collect()
        base = rss()
        for _ in range(200):
            one()
        gc.collect()
        print((rss() - base) / 1e6)
    """)
    assert r.returncode == 0, r.stderr[-3000:]
    assert float(r.stdout.split()[-1]) <= 20.0, r.stdout
