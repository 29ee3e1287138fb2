"""Batches, frame sequences, sweeps and the stability catalogue on Dask: a LocalCluster of
two worker processes, and a real `dask scheduler` with two `dask worker` processes. Results
are bit-identical to this process's, a killed worker is survived, and faults are one line."""

from __future__ import annotations

import copy
import dataclasses
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import dask
import numpy as np
import pytest
from helpers import run_cli
from test_batch import SCENE, read_csv, write_scenes

from wgshade.distributed import LocalRunner, render_frames
from wgshade.distributed.cluster import PLUGIN, DaskRunner, Dispatch
from wgshade.distributed.local import Task
from wgshade.scene.loading import load_scene
from wgshade.verify import stability, sweep
from wgshade.verify.batch import run_batch

pytestmark = pytest.mark.usefixtures("renderer")  # no adapter: skipped (failed under CI=true)


def quiet(*args):
    pass


@pytest.fixture(scope="module")
def cluster():
    with DaskRunner(workers=2) as runner:
        yield runner


def pipelines(runner) -> int:
    return sum(runner.client.run(_pipelines).values())


def _pipelines(dask_worker) -> int:
    return dask_worker.plugins[PLUGIN].renderer.stats["pipelines"]


def kill_a_worker(runner) -> int:
    """SIGKILL one worker process (its nanny starts another); returns its pid."""
    pid = sorted(runner.client.run(os.getpid).values())[0]
    os.kill(pid, signal.SIGKILL)
    return pid


def without_seconds(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


def shiny_scenes(folder, count: int, shininess: float) -> list[str]:
    """Scenes whose shininess no other test uses: their pipelines are new to the workers."""
    paths = write_scenes(folder, count)
    for p in paths:
        Path(p).write_text(Path(p).read_text() + f"[object.material]\nshininess = {shininess}\n")
    return paths


def test_a_worker_keeps_to_its_groups_until_they_run_out():
    tasks = [Task(quiet, group=g) for g in "aabbbbcc"] + [Task(quiet), Task(quiet)]
    d = Dispatch(tasks)
    order = [(w, d.next_for(w)) for w in ("w1", "w2", "w1", "w2", "w1", "w2", "w1", "w2", "w1", "w2")]
    assert not d
    assert order == [("w1", 0), ("w2", 2),  # a new group each
                     ("w1", 1), ("w2", 3),  # their own groups
                     ("w1", 6),             # a ran out: a group nobody has started (c)
                     ("w2", 4), ("w1", 7), ("w2", 5),
                     ("w1", 8), ("w2", 9)]  # the ungrouped tasks last here, in order
    steal = Dispatch([Task(quiet, group="a")] * 4 + [Task(quiet, group="b")])
    assert [steal.next_for(w) for w in ("w1", "w2", "w2", "w1", "w1")] == [0, 4, 1, 2, 3]  # b done: w2 helps with a


def test_batch_on_two_workers_is_bit_identical_to_this_process(shared_device, cluster, tmp_path):
    paths = shiny_scenes(tmp_path, 4, shininess=37.0)  # two specializations, two scenes each
    here = run_batch(paths, str(tmp_path / "here"), fmt="npy", check=True, progress=quiet)
    before = pipelines(cluster)
    there = run_batch(paths, str(tmp_path / "there"), fmt="npy", check=True, runner=cluster, progress=quiet)
    assert [r.status for r in there] == ["pass"] * 4
    for p in paths:
        name = f"{Path(p).stem}.npy"
        assert np.array_equal(np.load(tmp_path / "here" / name), np.load(tmp_path / "there" / name))
    assert without_seconds(read_csv(tmp_path / "here" / "batch.csv")) == \
        without_seconds(read_csv(tmp_path / "there" / "batch.csv"))
    assert [dataclasses.replace(r, seconds=0) for r in here] == [dataclasses.replace(r, seconds=0) for r in there]
    assert pipelines(cluster) - before == 2  # each specialization compiled on one worker only


def test_bad_scenes_are_rows_on_the_cluster_too(shared_device, cluster, tmp_path):
    """Read here (a bad file) or found on a worker (a surface with no zero): rows, not the end."""
    paths = write_scenes(tmp_path, 2)
    bad = tmp_path / "bad.toml"
    bad.write_text("[render]\nwidth = -3\n")
    empty = tmp_path / "empty.toml"
    empty.write_text(SCENE.format(z=3.0, shading="phong").replace(
        'shape = "sphere"', 'shape = "implicit"\nf = "x*x + y*y + z*z + 1"\nbounds = [[-1, -1, -1], [1, 1, 1]]'))
    rows = run_batch([paths[0], str(bad), str(empty), paths[1]], str(tmp_path / "out"), check=True, runner=cluster,
                     progress=quiet)
    assert [r.status for r in rows] == ["pass", "bad-input", "bad-input", "pass"]
    assert "render.width" in rows[1].error and "object[0].f: has no zero inside bounds" in rows[2].error
    assert sorted(os.listdir(tmp_path / "out")) == ["batch.csv", "s0.png", "s1.png"]


def test_a_killed_worker_is_survived_every_scene_once(shared_device, cluster, tmp_path):
    paths = shiny_scenes(tmp_path, 8, shininess=41.0)
    run_batch(paths, str(tmp_path / "here"), fmt="npy", check=True, progress=quiet)
    pids = set(cluster.client.run(os.getpid).values())
    killed = []

    def kill_once(done, total, label=""):
        if done >= 1 and not killed:
            assert done < total  # scenes were still to come
            killed.append(kill_a_worker(cluster))

    rows = run_batch(paths, str(tmp_path / "there"), fmt="npy", check=True, runner=cluster, progress=kill_once)
    assert killed and [r.scene for r in rows] == paths and [r.status for r in rows] == ["pass"] * 8
    table = read_csv(tmp_path / "there" / "batch.csv")
    assert sorted(t["scene"] for t in table) == sorted(paths)  # each exactly once
    for p in paths:
        name = f"{Path(p).stem}.npy"
        assert np.array_equal(np.load(tmp_path / "here" / name), np.load(tmp_path / "there" / name))
    cluster.client.wait_for_workers(2, timeout=60)
    assert set(cluster.client.run(os.getpid).values()) != pids  # a new worker took the killed one's place


def test_frames_come_in_order_bit_identical_even_when_a_worker_dies(shared_device, cluster, tmp_path):
    p = tmp_path / "orbit.toml"
    p.write_text(SCENE.format(z=3.0, shading="phong")
                 + '[animation]\nframes = 8\n[[animation.path]]\nkey = "camera.eye"\norbit = 120\n')
    scene = load_scene(str(p))
    here = list(LocalRunner(renderer=shared_device).renderer.render_frames(scene))
    there = []
    for image in render_frames(cluster, scene):
        there.append(image)
        if len(there) == 2:
            kill_a_worker(cluster)
    assert len(there) == 8 and all(np.array_equal(a, b) for a, b in zip(here, there, strict=True))
    assert not all(np.array_equal(here[0], h) for h in here[1:])  # the camera moved
    cluster.client.wait_for_workers(2, timeout=60)
    eight = list(render_frames(cluster, scene, srgb8=True))  # 8-bit frames, encoded on the workers
    assert all(np.array_equal(a, b) for a, b in zip(shared_device.render_frames(scene, srgb8=True), eight,
                                                    strict=True))


def test_sweep_rows_are_the_same_apart_from_times(shared_device, cluster):
    cases = sweep.default_cases()
    for s in cases.values():
        s.render = dataclasses.replace(s.render, width=64, height=64)
    kw = dict(ladder=(8, 16), subdivide=(1,), repeat=1, progress=quiet)
    here = sweep.run_sweep(copy.deepcopy(cases), renderer=shared_device, **kw)
    there = sweep.run_sweep(copy.deepcopy(cases), runner=cluster, **kw)
    assert len(here) == 18
    assert [dataclasses.replace(r, time_ms=0) for r in here] == [dataclasses.replace(r, time_ms=0) for r in there]


def test_stability_results_are_the_same_apart_from_times(shared_device, cluster, monkeypatch):
    monkeypatch.setattr(stability, "FUNCTION_BATCH", 1000)  # 3 batches a function case
    here = stability.run_catalogue(shared_device, inputs=3000)
    there = stability.run_catalogue(inputs=3000, runner=cluster)
    assert len(here) == len(stability.RENDER_CASES) + len(stability.FUNCTION_CASES)
    assert [dataclasses.replace(r, seconds=0) for r in here] == [dataclasses.replace(r, seconds=0) for r in there]
    assert all(r.passed for r in there)


def test_an_unreachable_scheduler_exits_2_with_one_line(tmp_path):
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    paths = write_scenes(tmp_path, 1)
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        r = run_cli("batch", *paths, "-o", tmp_path / "out", "--scheduler", f"tcp://127.0.0.1:{port}")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert r.stderr.startswith(f"wgshade: batch --scheduler: cannot reach a Dask scheduler at tcp://127.0.0.1:{port}")
    assert not (tmp_path / "out").exists()


@pytest.fixture
def real_cluster(tmp_path):
    """`dask scheduler` and two `dask worker` processes on 127.0.0.1, as a user starts them."""
    dask_cli = str(Path(sys.executable).parent / "dask")
    info = tmp_path / "scheduler.json"
    quiet_out = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs = [subprocess.Popen([dask_cli, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(info)], **quiet_out)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([dask_cli, "worker", "--scheduler-file", str(info), "--nthreads", "1",
                                           "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"], **quiet_out))
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        from distributed import Client

        with Client(scheduler_file=str(info), timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
            yield client.scheduler.address
    finally:  # the workers first: with the scheduler gone they would wait out their timeouts
        for group in (procs[1:], procs[:1]):
            for p in group:
                p.terminate()
            for p in group:
                p.wait(timeout=30)


def test_a_real_scheduler_and_two_workers_give_the_same_results(shared_device, real_cluster, tmp_path):
    paths = write_scenes(tmp_path, 4)
    here = run_cli("batch", *paths, "-o", tmp_path / "here", "--format", "npy", "--check")
    there = run_cli("batch", *paths, "-o", tmp_path / "there", "--format", "npy", "--check",
                    "--scheduler", real_cluster)
    assert here.returncode == there.returncode == 0, there.stderr
    assert f"Dask cluster at {real_cluster}, 2 workers" in there.stdout
    for p in paths:
        name = f"{Path(p).stem}.npy"
        assert np.array_equal(np.load(tmp_path / "here" / name), np.load(tmp_path / "there" / name))
    assert without_seconds(read_csv(tmp_path / "here" / "batch.csv")) == \
        without_seconds(read_csv(tmp_path / "there" / "batch.csv"))


def test_ctrl_c_cancels_and_leaves_no_partial_file(tmp_path):
    paths = write_scenes(tmp_path, 24)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "wgshade", "batch", *paths, "-o", str(out), "--check",
                             "--workers", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 120
    while not (out.exists() and any(f.endswith(".png") and not f.startswith(".") for f in os.listdir(out))):
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    left = os.listdir(out)
    assert "batch.csv" not in left and not [f for f in left if f.startswith(".wgshade-")]
    assert 1 <= len(left) < 24  # cancelled: not every scene ran


def _dies_on_the_third(renderer, v, check, fmt):
    """scene_task, but a worker that runs the third scene dies (SIGKILL) every time."""
    from wgshade.verify import batch

    if v.source.endswith("s2.toml"):
        os.kill(os.getpid(), signal.SIGKILL)
    return batch.scene_task(renderer, v, check, fmt)


def test_a_scene_whose_worker_dies_each_time_is_reported_and_the_batch_completes(shared_device, tmp_path,
                                                                                monkeypatch):
    """Dask gives up on a task after its workers die ``allowed-failures`` times: that scene is a
    ``lost`` row of batch.csv (exit 3) and nothing hangs. Dask counts every task a dying worker
    held, so a scene queued beside it may be lost with it; each other scene is rendered or
    lost, never missing."""
    import threading

    from wgshade.verify import batch

    paths = write_scenes(tmp_path, 5)
    monkeypatch.setattr(batch, "scene_task", _dies_on_the_third)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}), DaskRunner(workers=2) as runner:
        rows = []
        t = threading.Thread(target=lambda: rows.extend(run_batch(paths, str(tmp_path / "out"), runner=runner,
                                                                  progress=quiet)))
        t.start()
        t.join(timeout=180)
        assert not t.is_alive(), "the batch hung"
    statuses = [r.status for r in rows]
    assert len(rows) == 5 and statuses[2] == "lost" and set(statuses) <= {"rendered", "lost"}
    assert statuses.count("rendered") >= 2, statuses
    assert all("its worker died each time it ran" in r.error for r in rows if r.status == "lost")
    assert batch.exit_code(rows) == 3
    table = read_csv(tmp_path / "out" / "batch.csv")
    assert [t["status"] for t in table] == statuses
    assert sorted(os.listdir(tmp_path / "out")) == sorted(["batch.csv"] + [f"s{i}.png" for i, s in enumerate(statuses)
                                                                          if s == "rendered"])


def test_a_scene_with_a_mesh_from_memory_goes_to_the_workers(shared_device, cluster):
    """Its arrays travel in the pickled scene: the frames are this process's, bit for bit."""
    import trimesh

    import wgshade

    m = trimesh.creation.icosphere(subdivisions=2)
    s = wgshade.validate_scene(wgshade.Scene(
        render=wgshade.RenderSettings(width=48, height=48),
        objects=[wgshade.Object.from_trimesh(m, material=wgshade.Material(specular=(1, 1, 1), shininess=12))],
        lights=[wgshade.Light(position=(1.0, 2.0, 3.0))],
        animation=wgshade.Animation(frames=3, paths=[wgshade.Path(key="light[0].position", orbit=90.0)])))
    here = list(LocalRunner(renderer=shared_device).renderer.render_frames(s))
    there = list(render_frames(cluster, s))
    assert len(there) == 3 and all(np.array_equal(a, b) for a, b in zip(here, there, strict=True))
