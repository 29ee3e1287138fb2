"""One reload cycle, in-process: snapshots, fault locations, the session's compile-render-compare."""

from __future__ import annotations

import gc
import os
import threading
import time

import pytest
import wgpu

from wgshade.errors import SceneError
from wgshade.shading.compose import read_sources
from wgshade.watch.reload import (
    ReloadSession,
    locate_key,
    read_stable,
    referenced_files,
    scene_fault,
    take_snapshot,
    what_changed,
)

SCENE = """\
[render]
width = 48
height = 48

[camera]
eye = [0, 0, 4]
target = [0, 0, 0]

[[light]]
type = "point"
position = [2, 2, 3]

[[light]]
type = "directional"
direction = [0, 0, -1]
diffuse = [0.2, 0.2, 0.2]

[[object]]
shape = "sphere"
shading = "phong"
segments = 12
[object.material]
diffuse = [0.8, 0.3, 0.2]
specular = [1, 1, 1]
shininess = 30
"""


# --- inputs ------------------------------------------------------------------------------

def test_read_stable_waits_out_an_empty_file_mid_save(tmp_path):
    p = tmp_path / "a.wgsl"
    p.write_bytes(b"")

    def finish():
        time.sleep(0.04)
        p.write_bytes(b"fn f() {}\n")

    t = threading.Thread(target=finish)
    t.start()
    assert read_stable(str(p)) == b"fn f() {}\n"
    t.join()


def test_read_stable_returns_a_file_that_stays_empty(tmp_path):
    p = tmp_path / "a.wgsl"
    p.write_bytes(b"")
    assert read_stable(str(p), tries=2, wait=0.001) == b""
    with pytest.raises(OSError):
        read_stable(str(tmp_path / "gone.wgsl"))


def test_referenced_files_resolve_against_the_scene_folder(tmp_path):
    text = b'[[object]]\nshape = "mesh"\npath = "m/bunny.obj"\n[[object]]\nshape = "sphere"\n'
    assert referenced_files(str(tmp_path / "s.toml"), text) == [str(tmp_path / "m" / "bunny.obj")]
    assert referenced_files(str(tmp_path / "s.toml"), b"[[object]\n") == []  # broken TOML: nothing new


def test_snapshot_digests_tell_what_changed(tmp_path):
    (tmp_path / "s.toml").write_text(SCENE)
    a = take_snapshot(str(tmp_path / "s.toml"))
    assert what_changed(None, a.digests()) == ["start"]
    assert what_changed(a.digests(), take_snapshot(str(tmp_path / "s.toml")).digests()) == []
    (tmp_path / "s.toml").write_text(SCENE.replace("shininess = 30", "shininess = 31"))
    assert what_changed(a.digests(), take_snapshot(str(tmp_path / "s.toml")).digests()) == ["s.toml"]
    os.unlink(tmp_path / "s.toml")
    gone = take_snapshot(str(tmp_path / "s.toml"))
    assert gone.scene is None and "cannot read the scene file" in gone.fault


# --- locating faults --------------------------------------------------------------------

def _line_of(text: str, needle: str, nth: int = 0) -> int:
    return [i for i, l in enumerate(text.splitlines(), 1) if needle in l][nth]


@pytest.mark.parametrize("key, needle, nth", [
    ("render.width", "width = 48", 0),
    ("light[1].direction", "direction =", 0),
    ("light[0].position", "position =", 0),
    ("object[0].material.shininess", "shininess", 0),
    ("object[0].segments", "segments", 0),
    ("light[1]", "[[light]]", 1),  # a fault of the table itself: its header
    ("light[1].cutoff", "[[light]]", 1),  # a key that is absent: its table's header
])
def test_locate_key_finds_the_line(key, needle, nth):
    line, col = locate_key(SCENE, key)
    assert line == _line_of(SCENE, needle, nth)
    assert col >= 1


def test_locate_key_handles_dotted_and_inline_keys():
    text = '[[object]]\nshape = "sphere"\nmaterial.shininess = 5\n[[object]]\nmaterial = { shininess = -1 }\n'
    assert locate_key(text, "object[0].material.shininess") == (3, 1)
    assert locate_key(text, "object[1].material.shininess") == (5, 1)  # the inline table's line


def test_scene_fault_names_file_line_column_and_shows_the_line():
    err = SceneError("must be ≥ 0, got -1", key="object[0].material.shininess", file="/x/s.toml")
    text = SCENE.replace("shininess = 30", "shininess = -1").encode()
    first, code = scene_fault(err, text).splitlines()
    assert first == f"/x/s.toml:{_line_of(SCENE, 'shininess')}:1: error: object[0].material.shininess: must be ≥ 0, got -1"
    assert code.strip() == "shininess = -1"


def test_scene_fault_takes_tomls_own_position():
    from wgshade.scene.loading import loads_scene

    text = b'[render]\nwidth = 48\nheight = = 3\n'
    with pytest.raises(SceneError) as e:
        loads_scene(text, path="/x/s.toml")
    assert scene_fault(e.value, text).startswith("/x/s.toml:3:")


def test_scene_fault_without_a_location_keeps_the_raw_fault():
    assert scene_fault(SceneError("cannot read the scene file: gone", file="/x/s.toml"), None) == \
        "/x/s.toml: error: cannot read the scene file: gone"


# --- the session ----------------------------------------------------------------------------

@pytest.fixture
def session(renderer, tmp_path):
    """A session on the shared device; the built-in sources are restored afterwards."""
    builtin = dict(renderer.sources), renderer.shader_dir
    (tmp_path / "sh").mkdir()
    for name, text in read_sources().items():
        (tmp_path / "sh" / name).write_text(text)
    (tmp_path / "s.toml").write_text(SCENE)
    yield ReloadSession(out=str(tmp_path / "out.png"), heatmap=str(tmp_path / "out.diff.png"), renderer=renderer)
    renderer.set_sources(builtin[0], folder=builtin[1])


def _snap(tmp_path):
    return take_snapshot(str(tmp_path / "s.toml"), str(tmp_path / "sh"))


def _edit(path, old, new):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


def test_a_cycle_writes_the_image_and_reports_its_error(session, tmp_path):
    o = session.cycle(_snap(tmp_path), ["start"])
    assert o.ok, o.line
    assert (tmp_path / "out.png").read_bytes() == o.png
    assert (tmp_path / "out.diff.png").read_bytes() == o.heatmap
    f = o.figures
    assert f["over_budget"] == 0 and f["coverage_mismatches"] == 0 and f["compared"] > 0
    assert 0 < f["max_abs"] < 1e-3 and "exact_max_abs" in f  # a sphere has an exact surface
    for part in ("start:", "compile", "render", "48x48 -> out.png", "max abs", "rmse", "over budget 0.000% (ok)"):
        assert part in o.line


def test_a_broken_shader_keeps_the_last_good_image_and_pipeline(session, renderer, tmp_path):
    assert session.cycle(_snap(tmp_path), ["start"]).ok
    good = (tmp_path / "out.png").read_bytes()
    lighting = tmp_path / "sh" / "lighting.wgsl"
    _edit(lighting, "return max(dot(n, l), 0.0);", "return max(dot(n, l), 0.0)")
    o = session.cycle(_snap(tmp_path), ["lighting.wgsl"])
    assert not o.ok
    first, code = o.line.splitlines()
    line = _line_of(lighting.read_text(), "return max(dot(n, l), 0.0)")
    assert first.startswith(f"{lighting}:") and ": error: " in first
    assert int(first.split(":")[1]) in (line, line + 1)  # naga points at the line or the next token
    assert code.strip()
    assert (tmp_path / "out.png").read_bytes() == good
    assert renderer.sources["lighting.wgsl"] == read_sources()["lighting.wgsl"]  # the good sources stay
    # an edit of the scene alone still renders, with the last good shaders
    _edit(tmp_path / "s.toml", "shininess = 30", "shininess = 31")
    snap = _snap(tmp_path)
    snap.shaders = dict(renderer.sources)
    assert session.cycle(snap, ["s.toml"]).ok


def test_a_shader_without_its_entry_point_is_an_error_not_a_crash(session, tmp_path):
    _edit(tmp_path / "sh" / "fragment_lit.wgsl", "fn fs_main(", "fn fs_other(")
    o = session.cycle(_snap(tmp_path), ["fragment_lit.wgsl"])
    assert not o.ok
    # no location in wgpu's text: the raw chain, its innermost cause first
    assert o.line.startswith(f"{tmp_path / 'sh' / 'fragment_lit.wgsl'}: error: Unable to find entry point 'fs_main'")
    assert "wgpuDeviceCreateRenderPipeline" in o.line and "\n" not in o.line


def test_wgpu_cause_reads_the_chain():
    from wgshade.gpu.device import wgpu_cause

    assert wgpu_cause("Validation Error\n\nCaused by:\n  In f\n    inner") == "inner (Validation Error; In f)"
    assert wgpu_cause("just this") == "just this"


def test_a_wrong_shader_edit_shows_as_over_budget(session, tmp_path):
    _edit(tmp_path / "sh" / "lighting.wgsl", "return c.diffuse * lambert(n, l);", "return 0.9 * c.diffuse * lambert(n, l);")
    o = session.cycle(_snap(tmp_path), ["lighting.wgsl"])
    assert o.ok and o.figures["over_budget"] > 0 and "OVER BUDGET" in o.line
    f = o.figures  # a share of pixels: between the channel share and 3 times it
    assert f["over_budget"] / (3 * f["compared"]) <= f["over_budget_share"] <= min(1.0, f["over_budget"] / f["compared"])
    import imageio.v3 as iio
    red = (iio.imread(o.heatmap) == (255, 0, 0)).all(axis=2).sum()  # the heatmap paints exactly those pixels red
    assert red == round(f["over_budget_share"] * f["compared"]) > 0


def test_a_shader_edit_reuses_the_scenes_reference(session, tmp_path):
    assert session.cycle(_snap(tmp_path), ["start"]).ok
    ref = session._reference
    _edit(tmp_path / "sh" / "lighting.wgsl", "fn diffuse_term", "// edited\nfn diffuse_term")
    o = session.cycle(_snap(tmp_path), ["lighting.wgsl"])
    assert o.ok and o.figures["pipelines_compiled"] == 1
    assert session._reference is ref
    _edit(tmp_path / "s.toml", "shininess = 30", "shininess = 40")
    assert session.cycle(_snap(tmp_path), ["s.toml"]).ok
    assert session._reference is not ref


def test_scene_faults_are_located(session, tmp_path):
    _edit(tmp_path / "s.toml", "segments = 12", "segments = 0")
    o = session.cycle(_snap(tmp_path), ["s.toml"])
    assert not o.ok
    assert o.line.startswith(f"{tmp_path / 's.toml'}:{_line_of(SCENE, 'segments')}:1: error: object[0].segments: ")


def _rss_kib() -> int:
    with open("/proc/self/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS:"))


def test_200_reload_cycles_leave_object_counts_and_memory_flat(session, tmp_path):
    """Shader edits (a new module and pipeline each), scene edits and broken shaders, 200 in all.

    After a warm-up, every wgpu object count must be back where it was (a leaked
    module, pipeline, buffer or bind group shows there), and the resident memory may
    not grow by 16 MiB over 160 cycles, i.e. ~100 KiB a cycle (measured: about 3 MiB
    of allocator noise here, flat over 1200 cycles of each kind).
    """
    lighting = tmp_path / "sh" / "lighting.wgsl"
    base = lighting.read_text()
    scene = (tmp_path / "s.toml")

    def cycle(i: int) -> None:
        kind = i % 4
        if kind == 0:  # a shader edit that compiles
            lighting.write_text(base.replace("fn diffuse_term", f"// edit {i}\nfn diffuse_term"))
        elif kind == 1:  # a scene edit: new uniforms, same pipeline
            scene.write_text(SCENE.replace("position = [2, 2, 3]", f"position = [2, {2 + i / 100}, 3]"))
        elif kind == 2:  # a broken shader
            lighting.write_text(base.replace("return max(dot(n, l), 0.0);", f"return max(dot(n, l), 0.0) // {i}"))
        else:  # the shader fixed, and a scene edit that needs another pipeline (shininess is an override)
            lighting.write_text(base)
            scene.write_text(SCENE.replace("shininess = 30", f"shininess = {30 + i}"))
        o = session.cycle(_snap(tmp_path), [str(i)])
        assert o.ok == (kind != 2), o.line

    def counts() -> dict:
        gc.collect()
        return {k: v["count"] for k, v in wgpu.diagnostics.object_counts.get_dict().items()}

    for i in range(40):
        cycle(i)
    before, rss0 = counts(), _rss_kib()
    for i in range(40, 200):
        cycle(i)
    after, rss1 = counts(), _rss_kib()
    assert after == before
    assert rss1 - rss0 < 16 * 1024, f"resident memory grew by {(rss1 - rss0) / 1024:.1f} MiB over 160 cycles"


def test_an_objs_mtl_libraries_are_watched_where_its_materials_are_used(tmp_path):
    (tmp_path / "m.obj").write_text("mtllib a.mtl b.mtl\nv 0 0 0\n")
    text = b'[[object]]\nshape = "mesh"\npath = "m.obj"\nmaterials = "file"\n'
    assert referenced_files(str(tmp_path / "s.toml"), text) == [str(tmp_path / n) for n in ("m.obj", "a.mtl", "b.mtl")]
    plain = text.replace(b'materials = "file"\n', b"")
    assert referenced_files(str(tmp_path / "s.toml"), plain) == [str(tmp_path / "m.obj")]
