"""Tasks on a Dask distributed cluster: a local one (``--workers N``) or one that runs
elsewhere (``--scheduler ADDRESS``). Each worker holds one long-lived Renderer, made by a
worker plugin when the worker starts (and again in a worker that replaces a lost one)."""

from __future__ import annotations

import uuid
from collections.abc import Iterable, Iterator
from typing import Any

import dask
import numpy as np
from distributed import Client, LocalCluster, WorkerPlugin, as_completed, get_worker
from distributed.comm import parse_address
from distributed.comm.addressing import parse_host_port
from distributed.scheduler import KilledWorker

from ..errors import DeviceError, UsageError
from ..gpu.renderer import Renderer
from ..shading.compose import read_sources
from .tasks import Lost, Task

PLUGIN = "wgshade-renderer"
SHARE_BYTES = 1 << 20  # arrays larger than this go to the cluster once, not once per task
IN_FLIGHT = 2  # tasks a worker holds: one running, one ready to start as it finishes
STUCK_S = 1.0  # no result for this long: ask the scheduler whether a task waits for a worker that died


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
    worker = get_worker()
    return worker.address, fn(worker.plugins[PLUGIN].renderer, *args)


def _task_states(dask_scheduler, keys: list[str]) -> dict[str, str]:
    """On the scheduler: the state of each of ``keys`` it knows."""
    return {k: dask_scheduler.tasks[k].state for k in keys if k in dask_scheduler.tasks}


def worker_addresses(client: Client) -> list[str]:
    """Every worker's address now (some Dask releases list only 5 unless asked for all)."""
    try:
        info = client.scheduler_info(n_workers=-1)
    except TypeError:  # releases before the argument: they list all
        info = client.scheduler_info()
    return list(info["workers"])


class Dispatch:
    """Which task a worker gets next: one of a group it has run already (its pipelines are
    compiled there), else one of a group no worker has started, else one of the group with
    the most tasks left (a worker never idles while tasks remain). Within those, the lowest
    index, so ungrouped tasks (frames) go out in order."""

    def __init__(self, tasks: list[Task]):
        self.group_of = [t.group if t.group is not None else ("#", i) for i, t in enumerate(tasks)]
        self.left: dict = {}  # group -> remaining indices, in order
        for i, g in enumerate(self.group_of):
            self.left.setdefault(g, []).append(i)
        self.seen: dict[str, set] = {}  # worker -> the groups it has run (or been given)
        self.started: set = set()

    def ran(self, worker: str, i: int) -> None:
        """Task ``i`` ran on ``worker``: elsewhere than it was given to, if its worker was lost."""
        self.seen.setdefault(worker, set()).add(self.group_of[i])

    def __bool__(self) -> bool:
        return bool(self.left)

    def next_for(self, worker: str) -> int:
        mine = self.seen.setdefault(worker, set())
        own = [g for g in mine if g in self.left]
        fresh = [g for g in self.left if g not in self.started]
        if own:
            group = min(own, key=lambda g: self.left[g][0])
        elif fresh:
            group = min(fresh, key=lambda g: self.left[g][0])
        else:
            group = max(self.left, key=lambda g: (len(self.left[g]), -self.left[g][0]))
        mine.add(group)
        self.started.add(group)
        i = self.left[group].pop(0)
        if not self.left[group]:
            del self.left[group]
        return i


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
            # imap hands each worker its tasks as it finishes the last: the scheduler's own work
            # stealing would only move a task off the worker that has its pipelines. Its HTTP
            # routes go to a free port (None still takes 8787, and a second cluster warns).
            with dask.config.set({"distributed.scheduler.work-stealing": False}):
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                            dashboard_address=":0")
            self.client = Client(self.cluster, set_as_default=False)
        try:
            self.client.register_plugin(RendererPlugin(shader_dir), name=PLUGIN)
        except BaseException:
            self.close()
            raise

    @property
    def workers(self) -> int:
        return len(worker_addresses(self.client))

    @property
    def where(self) -> str:
        kind = "a local Dask cluster" if self.cluster is not None else "the Dask cluster"
        return f"{kind} at {self.client.scheduler.address}, {self.workers} workers"

    def imap(self, tasks: Iterable[Task], *, ordered: bool = True,
             keep_lost: bool = False) -> Iterator[tuple[int, Any]]:
        """``(index, result)`` of every task, in order (``ordered``) or as each completes.

        Each worker holds at most :data:`IN_FLIGHT` tasks, chosen by :class:`Dispatch` as it
        finishes one, so results never pile up and pipelines are reused where the balance
        allows. A task lost with its worker runs again elsewhere; one whose workers die each
        time (Dask's ``allowed-failures``) is a :class:`DeviceError`, or with ``keep_lost`` a
        :class:`Lost` result in its place. Leaving early (an error, Ctrl-C) cancels what is
        left.
        """
        tasks = list(tasks)
        token = uuid.uuid4().hex[:12]
        shared: dict[int, Any] = {}
        dispatch = Dispatch(tasks)
        running: dict[str, int] = {}  # worker -> its tasks in flight
        pending: dict[str, tuple] = {}  # future key -> (index, future, worker)
        # results gathered by the client's loop as each task ends, not by a result() call later:
        # a result left on a worker that then dies would make that call wait for ever
        done = as_completed(loop=self.client.loop, with_results=True, raise_errors=False)

        def share(a):
            if isinstance(a, np.ndarray) and a.nbytes > SHARE_BYTES:
                if id(a) not in shared:
                    shared[id(a)] = (a, self.client.scatter(a, broadcast=False))
                return shared[id(a)][1]
            return a

        def submit(i: int, w: str | None, again: int = 0) -> None:
            t = tasks[i]
            key = f"wgshade-{t.fn.__name__}-{token}-{i}" + (f"-again{again}" if again else "")
            where = {"workers": [w], "allow_other_workers": True} if w else {}  # elsewhere if w is lost
            f = self.client.submit(_call, t.fn, tuple(share(a) for a in t.args), pure=False, key=key, **where)
            running[w] = running.get(w, 0) + 1
            pending[f.key] = (i, f, w, again)
            done.add(f)

        def fill() -> None:
            for w in worker_addresses(self.client):
                while dispatch and running.get(w, 0) < IN_FLIGHT:
                    submit(dispatch.next_for(w), w)

        def unstick() -> None:
            """Tasks the scheduler holds as "no-worker" though workers are up: the worker they
            were given to died, and Dask gives a task loosely restricted to it to no new one
            (measured with distributed 2026.11: it waits for ever). Submitted again, anywhere."""
            if not worker_addresses(self.client):
                return
            states = self.client.run_on_scheduler(_task_states, keys=list(pending))
            for key, state in states.items():
                if state == "no-worker" and key in pending:
                    i, f, w, again = pending.pop(key)
                    running[w] -= 1
                    self.client.cancel([f])
                    submit(i, None, again + 1)

        def completions():
            while pending:
                with done.thread_condition:  # as_completed notifies it as each result comes in
                    if not done.has_ready():
                        done.thread_condition.wait(timeout=STUCK_S)
                if done.has_ready():
                    yield from done.next_batch(block=False)
                else:
                    unstick()

        ready: dict[int, Any] = {}
        following = 0
        try:
            fill()
            for f, outcome in completions():
                if f.key not in pending:  # a future given up on and submitted again (unstick)
                    continue
                i, _, w, _ = pending.pop(f.key)
                running[w] -= 1
                if f.status == "error":  # (type, exception, traceback)
                    outcome = outcome[1]
                if isinstance(outcome, KilledWorker):
                    reason = f"its worker died each time it ran ({outcome})"
                    if not keep_lost:
                        raise DeviceError(f"task {i} ({tasks[i].fn.__name__}): {reason}") from None
                    result = Lost(reason)
                elif isinstance(outcome, BaseException):
                    raise outcome
                else:
                    where, result = outcome
                    dispatch.ran(where, i)
                fill()
                if not ordered:
                    yield i, result
                    continue
                ready[i] = result
                while following in ready:
                    yield following, ready.pop(following)
                    following += 1
        finally:
            if pending:
                self.client.cancel([f for _, f, _, _ in pending.values()], force=True)

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
