"""Host resources (wgshade/limits.py): the threads that NumPy work is split across."""

from __future__ import annotations

import os
import time

import pytest

from wgshade import limits


def test_threaded_map_keeps_the_order_and_raises_an_items_error(monkeypatch):
    monkeypatch.setattr(limits, "THREADS", 3)
    assert limits.threaded_map(lambda x: x * x, range(20)) == [x * x for x in range(20)]
    assert limits.threaded_map(lambda x: -x, [5]) == [-5]

    def fails_at_7(x):
        if x == 7:
            raise ValueError("item 7")
        return x

    with pytest.raises(ValueError, match="item 7"):
        limits.threaded_map(fails_at_7, range(10))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork here")
# Python 3.12+ warns of a fork with threads running: forking with the pool's threads is the point
@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded, use of fork:DeprecationWarning")
def test_a_forked_child_gets_threads_of_its_own(monkeypatch):
    """A child forked after the pool was made inherits it without its threads: a map on it
    would wait forever, so the child makes its own pool."""
    monkeypatch.setattr(limits, "THREADS", 2)
    assert limits.threaded_map(lambda x: x + 1, [1, 2]) == [2, 3]  # the pool exists now
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: report and leave at once, whatever happens
        try:
            os.write(write, bytes(limits.threaded_map(lambda x: x + 1, [1, 2, 3])))
        finally:
            os._exit(0)
    os.close(write)
    deadline = time.monotonic() + 20
    while os.waitpid(pid, os.WNOHANG) == (0, 0):
        if time.monotonic() > deadline:
            os.kill(pid, 9)
            os.waitpid(pid, 0)
            pytest.fail("the forked child's threaded_map did not finish")
        time.sleep(0.01)
    assert os.read(read, 16) == bytes([2, 3, 4])
    os.close(read)
