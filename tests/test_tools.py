"""The benchmark's baselines must compute what wgshade computes, or its ratios mean nothing:
tools/bench.py checks each case's image against wgshade's before timing; here every case runs
once, tiny, so a baseline that drifts fails the suite (nothing here is timed)."""

from __future__ import annotations

import importlib
import pathlib
import sys

import numpy as np
import pytest

TOOLS = pathlib.Path(__file__).resolve().parent.parent / "tools"


def _tool(name: str):
    """tools/NAME.py as a module (it imports its neighbours, so tools/ is on the path meanwhile)."""
    sys.path.insert(0, str(TOOLS))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(TOOLS))


@pytest.fixture(scope="module")
def bench(renderer):
    sys.path.insert(0, str(TOOLS))
    try:
        mod = importlib.import_module("bench")
        mod._RENDERER[:] = [renderer]  # the session's device for wgshade's side
        yield mod
    finally:
        sys.path.remove(str(TOOLS))


def test_every_baseline_gives_wgshades_image(bench):
    ws, bs = bench.warm(32, 1, 1)  # plane, one light
    assert len(ws) == len(bs) == 1
    for text in (bench.SPHERE3.format(size=32), bench.LIGHTS16.format(size=32)):
        t = bench.mesh_case(text, 1, 1)  # raises if the images differ
        assert len(t["bare"]) == 1
    for camera in (False, True):  # raises if the last frames differ
        t = bench.sequence_case(3, 1, camera=camera)
        assert len(t["wgshade"]) == len(t["bare"]) == 1
    assert set(bench.readback_share(32, 1, 1)) == {"with readback", "render only"}


def test_the_peers_cull_back_faces_where_wgshade_does(bench, renderer):
    """The same work: a closed sphere's back faces are culled by wgshade and by the peers, a
    plane's by none of them; the full-view plane is drawn without a clear by all of them."""
    import tomllib

    import wgshade

    sphere, plane = (wgshade.scene_from_dict(tomllib.loads(t.format(size=32))) for t in (bench.SPHERE3, bench.PLANE))
    for s, culls in ((sphere, True), (plane, False)):
        before = renderer.stats["culled_draws"]
        renderer.render(s)
        assert renderer.stats["culled_draws"] - before == culls
        assert bench.peer_culls(s) is culls
        assert bench.renders_with_clear(renderer, s) is culls  # the full-view plane needs no clear
    cases = bench.culling_case([32], 1, 1, frames=2)  # raises unless culled and uncut images are equal
    assert len(cases) == 3 and all(len(t["culled"]) == len(t["every face"]) > 0 for _, t in cases)


def test_the_peers_narrow_their_clear_where_wgshade_does_and_draw_the_same(bench, renderer):
    """The same work: where no depth is tested, wgshade and both peers clear only the box the
    last frame drew; frame after frame, a peer narrowing gives the images of it clearing all,
    bit for bit (the bare pipeline over a moving camera), and wgshade's within the mesh
    tolerance."""
    import tomllib

    import wgshade
    from wgshade.geometry.camera import view_projection
    from wgshade.scene.animation import frame_scenes

    bare = _tool("bare")
    orbit = wgshade.scene_from_dict(tomllib.loads(bench.CAMERA_SEQUENCE.replace("512", "64")))
    frames = frame_scenes(orbit, 6)
    assert not bench.peer_tests_depth(frames[0])
    _, *inputs = bench.peer_inputs(frames[0])
    narrowed, clearing = (bare.make_mesh_frame(*inputs, depth=False, cull=True, narrowed=n) for n in (True, False))
    renderer.frames.target = None  # a 64² target another test left with a small box would narrow the first frame too
    before = renderer.stats["clears_narrowed"]
    ours = list(renderer.render_frames(orbit, 6))
    assert renderer.stats["clears_narrowed"] - before == 5  # every frame but the first
    for f, image in zip(frames, ours, strict=True):
        vp = view_projection(f.camera, 64, 64)
        narrowed[2](vp, f.camera.eye)
        clearing[2](vp, f.camera.eye)
        a, b = narrowed[0](), clearing[0]()
        assert np.array_equal(a.view(np.uint32), b.view(np.uint32))
        assert np.abs(a - image).max() <= bench.MESH_TOL
    gl = bench.gl_for(frames[0])  # moderngl, its camera fixed: the first frame clears all, the rest the box
    first = gl()
    assert all(np.array_equal(first, gl()) for _ in range(2)) and np.abs(first - ours[0]).max() <= bench.MESH_TOL


def test_the_reference_cases_scene_is_the_4608_triangle_torus(bench):
    """The `--only reference` case derives its scene from docs/orbit.toml: the issue's torus."""
    import tomllib

    import wgshade
    from wgshade.geometry.objects import object_mesh

    s = wgshade.validate_scene(wgshade.scene_from_dict(tomllib.loads(bench.torus_check_scene())))
    assert (s.render.width, s.render.height, s.objects[0].shading) == (1024, 1024, "phong")
    assert len(object_mesh(s.objects[0]).faces) == 4608 and s.animation is None


def test_the_baseline_check_can_fail(bench):
    import numpy as np

    with pytest.raises(AssertionError, match="same image"):
        bench._same(np.zeros((2, 2, 4)), np.full((2, 2, 4), 1e-3), "x")


def test_the_opengl_peer_gives_wgshades_image(bench):
    """moderngl on llvmpipe (the [bench] extra; tools/dev.sh installs Mesa's EGL and GL for the
    suite): the plane and the Phong and Gouraud spheres, each checked against wgshade."""
    cases = bench.gl_cases([32], 1, 1, sphere=48)  # raises if an image differs
    assert [len(t["moderngl"]) for _, t in cases] == [1, 1, 1]


def test_the_gouraud_variants_edit_the_shaders_they_name(bench):
    """Each variant's edits apply to the built-in WGSL and change the image (gouraud_costs
    asserts both), and the sphere moved out of view draws nothing."""
    t = bench.gouraud_costs(1, repeat=1, size=32)
    assert len(t) == 2 + len(bench.GOURAUD_VARIANTS) and all(len(ts) == 1 for ts in t.values())


def test_the_storage_probe_draws_one_frame_both_ways():
    import numpy as np

    probe = _tool("lavapipe_storage")
    first, second = (way() for way in probe.ways(32).values())
    assert first.shape == (32, 32, 4) and np.array_equal(first, second) and np.ptp(first[..., 0]) > 0.1
    flat, loaded = (way() for way in probe.triangle_data(32).values())
    assert np.array_equal(flat, loaded) and (flat[..., 3] != 0).sum() > 100


def test_the_overlap_probe_draws_what_it_times():
    overlap = _tool("lavapipe_overlap")
    assert [way() for way in overlap.frames(32).values()] == [1, 2, 2]


def test_the_compute_probe_computes_its_chains():
    import numpy as np

    probe = _tool("lavapipe_compute")
    out = probe.dispatch(32, invocations=64)()  # two turns of a = a·c + d, b = b·d + c
    assert out.shape == (256,) and np.isfinite(out).all() and not np.allclose(out, probe.dispatch(0, invocations=64)())


def test_the_minimal_pair_makes_one_image_on_both_drivers():
    import numpy as np

    pair = _tool("lavapipe_pair")
    vk, gl = pair.vulkan_steps(32), pair.opengl_steps(32)
    last = pair.STEPS[-1]
    assert np.array_equal(vk[last](), gl[last]())
    assert all(vk[s]() is None and gl[s]() is None for s in pair.STEPS[:-1])


def test_the_threads_case_renders_one_threads_images_in_every_arrangement():
    """tools/bench_threads.py times what it checks: each arrangement's images are one
    thread's (the case asserts it), over a small run."""
    bench_threads = _tool("bench_threads")
    rates = bench_threads.threads_case(renders=8, rounds=1)
    assert sorted(rates) == sorted(["1 thread", "2 threads, one renderer", "4 threads, one renderer",
                                    "2 threads, a renderer each"])
    assert all(len(r) == 1 and r[0] > 0 for r in rates.values())


def test_the_soak_counts_renders_and_finds_no_error_in_a_short_run(renderer):
    result = _tool("soak").Soak(renderer).run(3.0, threads=2, every=1.0)
    assert result["renders"] > 10 and result["errors"] == [] and result["mismatches"] == []
    assert result["samples"] and all(s["rss_mb"] > 0 for s in result["samples"])


def test_the_values_case_times_the_images_it_checks():
    bench_api = _tool("bench_api")
    t = bench_api.values_case(size=64, repeat=2, rounds=1)  # asserts each image against its scene's alone
    assert sorted(t) == ["one scene, again", "two scenes of other light values, in turn"]
