"""The watcher, driven programmatically in a temporary folder: real files, real saves,
the real worker process."""

from __future__ import annotations

import os
import signal
import threading
import time

import imageio.v3 as iio
import numpy as np
import pytest
from helpers import run_cli
from test_reload import SCENE

from wgshade.output import srgb_encode
from wgshade.scene.loading import load_scene
from wgshade.shading.compose import read_sources
from wgshade.watch.watcher import Watcher

TIMEOUT = 20.0  # seconds a render may take to show up (worker start included)


class Lines:
    """The watcher's echo, with waiting."""

    def __init__(self):
        self.items: list[tuple[str, bool]] = []
        self._cond = threading.Condition()

    def __call__(self, text: str, error: bool) -> None:
        with self._cond:
            self.items.append((text, error))
            self._cond.notify_all()

    def wait(self, n: int, timeout: float = TIMEOUT) -> list[tuple[str, bool]]:
        """Wait until there are at least ``n`` lines after the mark; return those."""
        with self._cond:
            assert self._cond.wait_for(lambda: len(self.items) >= self.start + n, timeout), f"only {self.items}"
            return list(self.items[self.start:])

    def mark(self) -> "Lines":
        """Count lines from here on."""
        with self._cond:
            self.start = len(self.items)
        return self

    start = 0


def settle(watcher) -> None:
    """Wait until the watcher has looked at the inputs as they are now: two more refreshes than
    have completed (the first may have begun before the last save). It refreshes on every burst
    of events and every POLL_MS without one, so this waits for work done, not for a time."""
    assert watcher.wait_refreshes(watcher.refreshes + 2, TIMEOUT), "the watcher stopped refreshing"


def save(path, text: str) -> None:
    """Save the way editors do: write a temporary file, rename it over the original."""
    tmp = f"{path}.swp~"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def _fill(folder):
    (folder / "sh").mkdir(exist_ok=True)
    for name, text in read_sources().items():
        (folder / "sh" / name).write_text(text)
    (folder / "s.toml").write_text(SCENE)
    return folder


class Running:
    def __init__(self, folder, **kw):
        self.folder = folder
        self.lines = Lines()
        self.watcher = Watcher(str(folder / "s.toml"), str(folder / "out.png"), shader_dir=str(folder / "sh"),
                               echo=self.lines, **kw)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.watcher.run, args=(self.stop,), daemon=True)

    def __enter__(self):
        self.thread.start()
        self.lines.wait(1)
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join(10)
        self.watcher.close()
        assert not self.thread.is_alive()


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    """One watcher for the tests below (a worker start costs seconds); each test leaves
    the folder as it found it: SCENE and the built-in shaders."""
    folder = _fill(tmp_path_factory.mktemp("watch"))
    with Running(folder) as run:
        yield run


def _pristine(folder) -> bool:
    try:
        return (folder / "s.toml").read_text() == SCENE and \
            all((folder / "sh" / n).read_text() == t for n, t in read_sources().items())
    except OSError:
        return False


@pytest.fixture
def run(shared):
    shared.lines.mark()
    yield shared
    if not _pristine(shared.folder):
        shared.lines.mark()
        _fill(shared.folder)
        shared.lines.wait(1)


def _png_of(renderer, scene_path) -> np.ndarray:
    return srgb_encode(renderer.render(load_scene(scene_path))[..., :3])


def test_the_first_render(shared, renderer):
    text, err = shared.lines.items[0]
    assert not err and text.startswith("start:") and "(ok)" in text
    assert np.array_equal(iio.imread(shared.folder / "out.png"), _png_of(renderer, shared.folder / "s.toml"))


def test_edits_breaks_and_fixes(run, renderer):
    folder, lines, restarts = run.folder, run.lines, run.watcher.restarts
    # a scene edit, saved by rename
    save(folder / "s.toml", SCENE.replace("diffuse = [0.8, 0.3, 0.2]", "diffuse = [0.2, 0.3, 0.8]"))
    text, err = lines.wait(1)[0]
    assert not err and text.startswith("s.toml:") and "(ok)" in text
    assert np.array_equal(iio.imread(folder / "out.png"), _png_of(renderer, folder / "s.toml"))
    good = (folder / "out.png").read_bytes()

    # a broken shader: the error names the file and line, shows the line; the image stays
    lighting = folder / "sh" / "lighting.wgsl"
    fixed = lighting.read_text()
    save(lighting, fixed.replace("return max(dot(n, l), 0.0);", "return max(dot(n, l), 0.0)"))
    text, err = lines.wait(2)[1]
    first, code = text.splitlines()
    assert err and first.startswith(f"{lighting}:") and ": error: " in first
    assert code.strip()
    assert (folder / "out.png").read_bytes() == good

    # the fix, by atomic rename
    save(lighting, fixed)
    text, err = lines.wait(3)[2]
    assert not err and text.startswith("lighting.wgsl:")

    # saving the same text again is not a change
    save(folder / "s.toml", (folder / "s.toml").read_text())
    settle(run.watcher)
    assert len(lines.wait(3)) == 3

    # a deleted scene is an error that keeps the watcher alive; recreating it renders
    os.unlink(folder / "s.toml")
    text, err = lines.wait(4)[3]
    assert err and "cannot read the scene file" in text
    (folder / "s.toml").write_text(SCENE)
    text, err = lines.wait(5)[4]
    assert not err and "(ok)" in text
    assert np.array_equal(iio.imread(folder / "out.png"), _png_of(renderer, folder / "s.toml"))
    assert run.watcher.restarts == restarts  # none of this needed a new worker


def test_a_burst_of_saves_renders_once_or_twice_and_ends_at_the_last(run, renderer):
    for i in range(20):
        save(run.folder / "s.toml", SCENE.replace("position = [2, 2, 3]", f"position = [2, {2 + i / 10}, 3]"))
        time.sleep(0.005)
    settle(run.watcher)
    renders = run.lines.wait(1)
    assert 1 <= len(renders) <= 3, renders
    assert all(not err for _, err in renders)
    assert np.array_equal(iio.imread(run.folder / "out.png"), _png_of(renderer, run.folder / "s.toml"))


def test_an_empty_file_mid_save_is_not_compiled(run):
    lighting = run.folder / "sh" / "lighting.wgsl"
    text = lighting.read_text()
    with open(lighting, "w") as f:  # an editor that truncates, then writes
        f.flush()
        os.fsync(f.fileno())
        time.sleep(0.05)
        f.write(text.replace("fn diffuse_term", "// saved\nfn diffuse_term"))
    text2, err = run.lines.wait(1)[0]
    assert not err and text2.startswith("lighting.wgsl:"), text2
    settle(run.watcher)
    assert len(run.lines.wait(1)) == 1


def test_a_referenced_mesh_is_watched(run, renderer):
    import trimesh

    folder = run.folder
    (folder / "m").mkdir(exist_ok=True)
    trimesh.creation.icosphere(subdivisions=1).export(folder / "m" / "ball.obj")
    mesh_scene = SCENE.replace('shape = "sphere"', 'shape = "mesh"\npath = "m/ball.obj"\nnormals = "smooth"') \
        .replace("segments = 12\n", "")
    save(folder / "s.toml", mesh_scene)
    text, err = run.lines.wait(1)[0]
    assert not err, text
    trimesh.creation.icosphere(subdivisions=2).export(folder / "m" / "tmp.obj")
    os.replace(folder / "m" / "tmp.obj", folder / "m" / "ball.obj")
    text, err = run.lines.wait(2)[1]
    assert not err and text.startswith("ball.obj:")
    assert np.array_equal(iio.imread(folder / "out.png"), _png_of(renderer, folder / "s.toml"))


def always_crashing_worker(conn, out, heatmap):
    """A worker with no device that dies on every job: the watcher gives up on the job."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    conn.send(("ready", "no device (test)"))
    conn.recv()
    os.kill(os.getpid(), signal.SIGSEGV)


def test_a_worker_killed_by_a_fault_is_restarted_and_the_job_retried(run):
    """SIGSEGV, as a crash in the native layer would send: the next save finds the worker
    dead, starts a new one (a new device) and renders there."""
    worker = run.watcher._worker.process
    restarts = run.watcher.restarts
    os.kill(worker.pid, signal.SIGSEGV)
    worker.join(10)
    save(run.folder / "s.toml", SCENE.replace("shininess = 30", "shininess = 33"))
    lines = run.lines.wait(2)
    assert lines[0][1] and "SIGSEGV" in lines[0][0] and "restarting" in lines[0][0]
    assert not lines[1][1] and lines[1][0].startswith("s.toml:") and "(ok)" in lines[1][0]
    assert run.watcher.restarts == restarts + 1 and run.watcher._worker.process.pid != worker.pid


def test_a_job_that_crashes_the_worker_twice_is_given_up(tmp_path):
    folder = _fill(tmp_path)
    lines = Lines()
    watcher = Watcher(str(folder / "s.toml"), str(folder / "out.png"), echo=lines, worker=always_crashing_worker)
    try:
        assert watcher.refresh() is not None
        got = lines.wait(3)
        assert [e for _, e in got] == [True, True, True]
        assert "crashed twice on this input (SIGSEGV)" in got[2][0] and "last good image stays" in got[2][0]
        assert not (folder / "out.png").exists() and watcher.restarts == 2
    finally:
        watcher.close()


# --- the command line -------------------------------------------------------------------------

@pytest.mark.parametrize("case, fault", [
    ("no scene", "no such scene file"),
    ("bad out", "must end in .npy or .png"),
    ("no shader folder", "is not a folder"),
    ("shader file missing", "missing lighting.wgsl"),
    ("port in use", "cannot listen on 127.0.0.1:"),
])
def test_watch_usage_faults_exit_2_with_one_line(tmp_path, case, fault):
    import socket

    folder = _fill(tmp_path)
    args = [str(folder / "s.toml"), "-o", str(folder / "out.png")]
    if case == "no scene":
        args[0] = str(folder / "none.toml")
    elif case == "bad out":
        args[2] = str(folder / "out.jpg")
    elif case == "no shader folder":
        args += ["--shaders", str(folder / "nope")]
    elif case == "shader file missing":
        os.unlink(folder / "sh" / "lighting.wgsl")
        args += ["--shaders", str(folder / "sh")]
    blocker = socket.socket()
    blocker.bind(("127.0.0.1", 0))
    blocker.listen()
    if case == "port in use":
        args += ["--serve", str(blocker.getsockname()[1])]
    try:
        r = run_cli("watch", *args)
    finally:
        blocker.close()
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and fault in err[0], err
    assert not (folder / "out.png").exists() and not (folder / "out.jpg").exists()


def test_ctrl_c_stops_the_watcher_and_its_worker_cleanly(tmp_path):
    import subprocess
    import sys

    folder = _fill(tmp_path)
    p = subprocess.Popen([sys.executable, "-m", "wgshade", "watch", str(folder / "s.toml"), "-o",
                          str(folder / "out.png"), "--shaders", str(folder / "sh"), "--heatmap"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = []
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline:
        line = p.stdout.readline()
        seen.append(line)
        if "start:" in line:
            break
    assert "start:" in seen[-1], seen
    children = [pid for pid in os.listdir("/proc") if pid.isdigit() and _parent(pid) == p.pid]
    assert children, "the render worker runs in its own process"
    p.send_signal(signal.SIGINT)  # what Ctrl-C sends to the terminal's process group
    for pid in children:
        os.kill(int(pid), signal.SIGINT)
    out, err = p.communicate(timeout=15)
    assert p.returncode == 130, err
    assert out.strip().endswith("stopped") and "Traceback" not in err + out, err
    assert err.strip().splitlines()[-1] == "wgshade watch: interrupted (SIGINT); no partial file was left", err
    assert not any(os.path.exists(f"/proc/{pid}") and _parent(pid) == p.pid for pid in children)
    assert sorted(x.name for x in folder.iterdir()) == ["out.diff.png", "out.png", "s.toml", "sh"]  # no temp files


def _parent(pid) -> int:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return int(f.read().rsplit(")", 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return -1
