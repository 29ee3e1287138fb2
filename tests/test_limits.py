"""Host resources (wgshade/limits.py): the threads that NumPy work is split across, and the
caches bounded in bytes as well as entries."""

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


def test_a_bounded_cache_drops_the_least_recently_used_past_either_bound():
    cache = limits.BoundedCache(3, 100, size=len)
    for key in "abc":
        cache.put(key, "x" * 10)
    assert cache.get("a") == "x" * 10  # now the most recent: "b" goes first
    cache.put("d", "x" * 10)
    assert "b" not in cache and len(cache) == 3 and all(k in cache for k in "acd")
    cache.put("e", "x" * 85)  # "c" goes for the count, then "a" for the bytes (10 + 10 + 85 > 100)
    assert [k for k in "acde" if k in cache] == ["d", "e"]
    cache.put("f", "x" * 500)  # past the bytes alone: kept, its caller is using it
    assert len(cache) == 1 and cache.get("f") == "x" * 500 and cache.get("e") is None
    cache.put("f", "y")  # a new value for a key replaces it
    assert cache.get("f") == "y" and len(cache) == 1
    cache.clear()
    assert len(cache) == 0 and cache.get("f") is None
