"""SIGINT and SIGTERM while wgshade writes: no partial file, exit 130 or 143, one line.

Each case runs the real command in a process of its own, waits until it has written
something (so the signal comes mid-way), signals it and looks at what is left."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from test_batch import write_scenes
from test_watch import _parent

SIGNALS = {"SIGINT": (signal.SIGINT, 130, "interrupted (SIGINT)"), "SIGTERM": (signal.SIGTERM, 143, "terminated (SIGTERM)")}
LONG = """
[render]
width = 160
height = 120
[[light]]
type = "point"
position = [1, 2, 3]
[[object]]
shape = "sphere"
segments = 48
[animation]
frames = 400
[[animation.path]]
key = "camera.eye"
orbit = 360
"""


def _start(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "wgshade", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))


def _wait_for(proc: subprocess.Popen, ready, what: str, limit: float = 120.0) -> None:
    deadline = time.monotonic() + limit
    while not ready():
        assert proc.poll() is None, (what, proc.communicate())
        assert time.monotonic() < deadline, f"{what}: not within {limit} s"
        time.sleep(0.02)


def _ended(proc: subprocess.Popen, name: str, command: str) -> str:
    number, code, said = SIGNALS[name]
    proc.send_signal(number)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, (proc.returncode, err[-2000:])
    lines = err.strip().splitlines()
    assert lines[-1] == f"wgshade {command}: {said}; no partial file was left", err[-2000:]
    assert "Traceback" not in err + out
    return out


def _temporaries(folder) -> list[str]:
    return [f for f in os.listdir(folder) if f.startswith(".wgshade-")]


@pytest.mark.parametrize("name", SIGNALS)
@pytest.mark.parametrize("output", ["f.png", "f.npy"])
def test_a_signal_during_render_frames_leaves_whole_files_only(tmp_path, name, output):
    """Numbered PNGs: those written are whole; one .npy: nothing at all (it is written frame by
    frame into a temporary file, removed)."""
    scene = tmp_path / "s.toml"
    scene.write_text(LONG)
    out = tmp_path / "out"
    out.mkdir()
    proc = _start("render", scene, "--frames", "-o", out / output)
    if output.endswith(".png"):
        _wait_for(proc, lambda: any(f.startswith("f_") for f in os.listdir(out)), "a first frame")
    else:
        _wait_for(proc, lambda: any(os.path.getsize(out / f) > 1 << 20 for f in _temporaries(out)), "1 MB of frames")
    _ended(proc, name, "render")
    assert _temporaries(out) == []
    if output.endswith(".npy"):
        assert os.listdir(out) == []
    else:
        import imageio.v3 as iio

        frames = sorted(os.listdir(out))
        assert 1 <= len(frames) < 400
        for f in frames:
            assert iio.imread(out / f).shape == (120, 160, 3)  # each one whole


@pytest.mark.parametrize("name", SIGNALS)
def test_a_signal_during_a_batch_leaves_no_table_and_no_partial_file(tmp_path, name):
    paths = write_scenes(tmp_path, 40)
    out = tmp_path / "out"
    proc = _start("batch", *paths, "-o", out, "--check")
    _wait_for(proc, lambda: out.exists() and any(f.endswith(".png") and not f.startswith(".") for f in os.listdir(out)),
              "a first image")
    _ended(proc, name, "batch")
    left = os.listdir(out)
    assert "batch.csv" not in left and _temporaries(out) == [] and 1 <= len(left) < 40


def test_sigterm_stops_the_watcher_and_its_worker(tmp_path):
    """As Ctrl-C does (tests/test_watch.py), but from a service manager: exit 143."""
    scene = tmp_path / "s.toml"
    scene.write_text(LONG.split("[animation]")[0])
    proc = _start("watch", scene, "-o", tmp_path / "out.png")
    _wait_for(proc, lambda: (tmp_path / "out.png").exists(), "the first render")
    children = [p for p in os.listdir("/proc") if p.isdigit() and _parent(p) == proc.pid]
    out = _ended(proc, "SIGTERM", "watch")
    assert out.strip().endswith("stopped")
    assert not any(os.path.exists(f"/proc/{p}") and _parent(p) == proc.pid for p in children)
    assert sorted(os.listdir(tmp_path)) == ["out.png", "s.toml"]

