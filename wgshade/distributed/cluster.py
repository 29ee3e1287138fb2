"""Tasks on a Dask distributed cluster: a local one (``--workers N``) or one that runs
elsewhere (``--scheduler ADDRESS``). Each worker holds one long-lived Renderer, made by a
worker plugin when the worker starts (and again in a worker that replaces a lost one)."""

from __future__ import annotations

import math
import uuid
from collections.abc import Iterable, Iterator
from typing import Any

import dask
import numpy as np
from distributed import Client, LocalCluster, WorkerPlugin, as_completed, get_worker
from distributed.comm import parse_address
from distributed.comm.addressing import parse_host_port

from ..errors import UsageError
from ..gpu.renderer import Renderer
from ..shading.compose import read_sources
from .local import Task

PLUGIN = "wgshade-renderer"
SHARE_BYTES = 1 << 20  # arrays larger than this go to the cluster once, not once per task


class RendererPlugin(WorkerPlugin):
    """One Renderer per worker, for the worker's lifetime: its device and pipeline caches
    serve every task the worker runs."""

    def __init__(self, shader_dir: str | None = None):
        self.shader_dir = shader_dir
        self.renderer: Renderer | None = None

    def setup(self, worker) -> None:
        self.renderer = Renderer(shader_dir=self.shader_dir)

    def teardown(self, worker) -> None:
        self.renderer = None


def _call(fn, args: tuple):
    return fn(get_worker().plugins[PLUGIN].renderer, *args)


def assign(tasks: list[Task], workers: list[str]) -> list[str | None]:
    """A worker for each grouped task (None for the rest): each group in as few pieces as an
    even share of the tasks allows, the largest pieces first onto the least loaded worker."""
    where: list[str | None] = [None] * len(tasks)
    if len(workers) < 2:
        return where
    share = math.ceil(len(tasks) / len(workers))
    groups: dict = {}
    for i, t in enumerate(tasks):
        if t.group is not None:
            groups.setdefault(t.group, []).append(i)
    pieces = [ids[k:k + share] for ids in groups.values() for k in range(0, len(ids), share)]
    load = dict.fromkeys(workers, 0)
    for piece in sorted(pieces, key=len, reverse=True):
        w = min(load, key=load.get)
        load[w] += len(piece)
        for i in piece:
            where[i] = w
    return where


class DaskRunner:
    """Runs tasks on a Dask cluster, one Renderer per worker.

    Parameters
    ----------
    workers : int, optional
        Start a LocalCluster of this many worker processes (one thread each).
    scheduler : str, optional
        Or connect to the scheduler at this address (``tcp://HOST:PORT``). Scene and mesh
        paths must then be readable on every worker (a shared file system).
    shader_dir : str, optional
        WGSL files to use instead of the built-in ones (read on each worker).
    """

    def __init__(self, *, workers: int | None = None, scheduler: str | None = None, shader_dir: str | None = None,
                 command: str = ""):
        if shader_dir is not None:
            read_sources(shader_dir)  # a bad folder fails here, once, not on every worker
        self.cluster = None
        timeout = dask.config.get("distributed.comm.timeouts.connect")
        if scheduler is not None:
            try:  # a malformed address fails here: a Client that fails on it hangs when collected
                scheme, location = parse_address(scheduler)
                if scheme in ("tcp", "tls"):
                    parse_host_port(location)
            except ValueError as e:
                raise UsageError(f"not a scheduler address (tcp://HOST:PORT): {e}", option="--scheduler",
                                 command=command) from None
            try:
                self.client = Client(scheduler, timeout=timeout, set_as_default=False)
            except (OSError, TimeoutError, ValueError) as e:
                raise UsageError(f"cannot reach a Dask scheduler at {scheduler}: {e}", option="--scheduler",
                                 command=command) from None
            try:
                self.client.wait_for_workers(1, timeout=timeout)
            except (OSError, TimeoutError) as e:
                self.client.close()
                raise UsageError(f"the Dask scheduler at {scheduler} has no workers: {e}", option="--scheduler",
                                 command=command) from None
        else:
            self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                        dashboard_address=None)
            self.client = Client(self.cluster, set_as_default=False)
        try:
            self.client.register_plugin(RendererPlugin(shader_dir), name=PLUGIN)
        except BaseException:
            self.close()
            raise

    @property
    def workers(self) -> int:
        return len(self.client.scheduler_info()["workers"])

    @property
    def where(self) -> str:
        kind = "local Dask cluster" if self.cluster is not None else "Dask cluster"
        return f"{kind} at {self.client.scheduler.address}, {self.workers} workers"

    def imap(self, tasks: Iterable[Task], *, ordered: bool = True) -> Iterator[tuple[int, Any]]:
        """``(index, result)`` of every task: in order (``ordered``, with a few tasks in flight
        ahead, so results never pile up) or as each completes. A task lost with its worker
        runs again elsewhere; leaving early (an error, Ctrl-C) cancels what is left."""
        tasks = list(tasks)
        where = assign(tasks, sorted(self.client.scheduler_info()["workers"]))
        token = uuid.uuid4().hex[:12]
        shared: dict[int, Any] = {}

        def share(a):
            if isinstance(a, np.ndarray) and a.nbytes > SHARE_BYTES:
                if id(a) not in shared:
                    shared[id(a)] = (a, self.client.scatter(a, broadcast=False))
                return shared[id(a)][1]
            return a

        def submit(i: int):
            t = tasks[i]
            restrict = {"workers": [where[i]], "allow_other_workers": True} if where[i] else {}
            return self.client.submit(_call, t.fn, tuple(share(a) for a in t.args), pure=False,
                                      key=f"wgshade-{t.fn.__name__}-{token}-{i}", **restrict)

        pending: dict[int, Any] = {}
        try:
            if ordered:
                ahead = 2 * max(self.workers, 1) + 2
                submitted = 0
                for i in range(len(tasks)):
                    while submitted < min(len(tasks), i + ahead):
                        pending[submitted] = submit(submitted)
                        submitted += 1
                    result = pending[i].result()
                    del pending[i]
                    yield i, result
            else:
                pending = {i: submit(i) for i in range(len(tasks))}
                index = {f.key: i for i, f in pending.items()}
                for f in as_completed(list(pending.values()), loop=self.client.loop):
                    i = index[f.key]
                    result = f.result()
                    del pending[i]
                    yield i, result
        finally:
            if pending:
                self.client.cancel(list(pending.values()), force=True)

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
