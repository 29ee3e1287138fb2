"""The watcher's live page: the server on its own, then the page in a real headless chromium."""

from __future__ import annotations

import json
import os
import socket
import threading
import time
import urllib.error
import urllib.request

import imageio.v3 as iio
import numpy as np
import pytest
from conftest import IN_CI
from test_reload import SCENE
from test_watch import Running, _fill, save

from wgshade.errors import UsageError
from wgshade.watch.serve import LiveServer, LiveState

CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


@pytest.fixture
def server():
    state = LiveState()
    srv = LiveServer(state, 0)
    yield srv
    srv.close()


def _get(url: str) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, b""


def test_the_server_listens_on_loopback_only(server):
    assert server.httpd.server_address[0] == "127.0.0.1"
    assert server.url == f"http://127.0.0.1:{server.port}/"



def _raw_get(port: int, path: str, host: str) -> tuple[int, socket.socket]:
    """GET with a chosen Host header; the status and the open socket (the body unread)."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=5)
    sock.sendall(f"GET {path} HTTP/1.1\r\nHost: {host}\r\n\r\n".encode())
    head = b""
    while b"\r\n" not in head:
        chunk = sock.recv(1)
        if not chunk:
            break
        head += chunk
    return int(head.split()[1]) if head else 0, sock


@pytest.mark.parametrize("path", ["/", "/image.png", "/events"])
def test_only_loopback_host_names_are_answered(server, path):
    """DNS rebinding: a page on evil.example that rebinds its name to 127.0.0.1 would send
    Host: evil.example:PORT and could read the renders and the status."""
    port = server.port
    for host, want in ((f"evil.example:{port}", 403), (f"127.0.0.1:{port + 1}", 403), ("127.0.0.1", 403),
                       ("", 403), (f"localhost:{port}", None), (f"127.0.0.1:{port}", None)):
        status, sock = _raw_get(port, path, host)
        sock.close()
        if want is None:
            assert status != 403, host
        else:
            assert status == want, (host, status)


def test_event_streams_are_capped_and_the_page_still_works(server):
    from wgshade.watch.serve import MAX_STREAMS

    open_streams = [_raw_get(server.port, "/events", f"127.0.0.1:{server.port}") for _ in range(MAX_STREAMS)]
    try:
        assert [status for status, _ in open_streams] == [200] * MAX_STREAMS
        status, extra = _raw_get(server.port, "/events", f"127.0.0.1:{server.port}")
        extra.close()
        assert status == 503  # the page's EventSource retries later
        assert _get(server.url)[0] == 200  # the page itself is still served
        open_streams.pop()[1].close()  # one page goes away: its slot frees once the server notices
        server.state.update(status="wake the streams")  # a write to the closed socket ends its thread
        deadline = time.monotonic() + 5
        while True:
            status, again = _raw_get(server.port, "/events", f"127.0.0.1:{server.port}")
            open_streams.append((status, again))
            if status == 200 or time.monotonic() > deadline:
                break
            open_streams.pop()[1].close()
            server.state.update(status="again")
        assert status == 200
    finally:
        for _, sock in open_streams:
            sock.close()


def test_connections_are_capped(server):
    """Idle connections beyond the cap are closed at once instead of each holding a thread."""
    from wgshade.watch.serve import MAX_CONNECTIONS

    idle = [socket.create_connection(("127.0.0.1", server.port), timeout=5) for _ in range(MAX_CONNECTIONS)]
    try:
        deadline = time.monotonic() + 5
        while server.httpd.slots._value > 0 and time.monotonic() < deadline:  # the server accepts them
            time.sleep(0.01)
        assert server.httpd.slots._value == 0
        extra = socket.create_connection(("127.0.0.1", server.port), timeout=5)
        assert extra.recv(1) == b""  # closed without an answer
        extra.close()
    finally:
        for sock in idle:
            sock.close()
    deadline = time.monotonic() + 15  # their threads end when the sockets close (or time out)
    while _get(server.url)[0] != 200 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _get(server.url)[0] == 200

def test_page_images_and_events(server):
    status, page = _get(server.url)
    assert status == 200 and b"new EventSource(\"/events\")" in page
    assert _get(server.url + "image.png")[0] == 404  # nothing rendered yet
    png = iio.imwrite("<bytes>", np.full((4, 4, 3), 7, np.uint8), extension=".png")
    server.state.update(status="first", error="", png=png, heatmap=png)
    assert _get(server.url + "image.png?seq=1") == (200, png)
    with urllib.request.urlopen(server.url + "events", timeout=5) as r:
        assert r.headers["Content-Type"] == "text/event-stream"
        line = r.readline()
        assert line.startswith(b"data: ")
        assert json.loads(line[6:]) == {"seq": 1, "image_seq": 1, "status": "first", "error": ""}
        threading.Timer(0.1, server.state.update, kwargs={"error": "x.wgsl:3:1: error: boom"}).start()
        assert r.readline() == b"\n"
        event = json.loads(r.readline()[6:])
        assert event["error"] == "x.wgsl:3:1: error: boom" and event["image_seq"] == 1 and event["seq"] == 2


def test_a_page_that_goes_away_mid_answer_prints_nothing(server, capsys):
    """A reload or a closed tab resets the connection while the server writes: not a fault,
    so no traceback in the watcher's terminal (seen in the suite's own run before). Other
    errors still show."""
    for gone in (ConnectionResetError(104, "Connection reset by peer"), BrokenPipeError(32, "Broken pipe")):
        try:
            raise gone
        except OSError:
            server.httpd.handle_error(None, ("127.0.0.1", 1))
    assert capsys.readouterr().err == ""
    try:
        raise ValueError("a real fault")
    except ValueError:
        server.httpd.handle_error(None, ("127.0.0.1", 1))
    assert "ValueError: a real fault" in capsys.readouterr().err


def test_a_port_in_use_is_a_clear_error(server):
    with pytest.raises(UsageError) as e:
        LiveServer(LiveState(), server.port)
    assert e.value.option == "--serve" and f"127.0.0.1:{server.port}" in str(e.value)
    assert str(e.value).startswith("watch --serve: cannot listen on")


# --- a real browser -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    if not (os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER)):
        msg = "chromium and chromium-driver are not installed (bash tools/dev.sh test installs them)"
        if IN_CI:
            pytest.fail(msg, pytrace=False)
        pytest.skip(msg)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    # the background-networking flags keep chromium off a network this machine does not have
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync", "--disable-quic",
                f"--user-data-dir={tmp_path_factory.mktemp('chromium')}"):
        opts.add_argument(arg)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    yield driver
    driver.quit()


PIXEL_JS = """
const img = document.getElementById(arguments[0]);
if (!img.complete || img.naturalWidth === 0) return null;
const c = document.createElement("canvas");
c.width = img.naturalWidth; c.height = img.naturalHeight;
const g = c.getContext("2d");
g.drawImage(img, 0, 0);
return [img.dataset.seq || "", Array.from(g.getImageData(0, 0, c.width, c.height).data)];
"""


def _shown(driver, out_png, seq: int) -> bool:
    """The page's image is render number ``seq`` and equals OUT pixel for pixel."""
    got = driver.execute_script(PIXEL_JS, "image")
    if got is None or got[0] != str(seq):
        return False
    rgba = np.array(got[1], np.uint8).reshape(*iio.imread(out_png).shape[:2], 4)
    return np.array_equal(rgba[..., :3], iio.imread(out_png)[..., :3])


def test_the_page_follows_saves_and_shows_errors(browser, tmp_path):
    from selenium.webdriver.support.ui import WebDriverWait

    folder = _fill(tmp_path)
    with Running(folder, serve=0) as run:
        out = folder / "out.png"
        browser.get(run.watcher.server.url)
        wait = WebDriverWait(browser, 20, poll_frequency=0.05)
        wait.until(lambda d: _shown(d, out, 1))
        browser.execute_script("window.stayed = 'same page';")
        first = out.read_bytes()

        run.lines.mark()
        save(folder / "s.toml", SCENE.replace("diffuse = [0.8, 0.3, 0.2]", "diffuse = [0.2, 0.3, 0.8]"))
        run.lines.wait(1)
        assert out.read_bytes() != first
        wait.until(lambda d: _shown(d, out, 2))
        status = browser.find_element("id", "status").text
        assert status.startswith("s.toml:") and "(ok)" in status
        assert browser.execute_script(PIXEL_JS, "heatmap") is not None

        lighting = folder / "sh" / "lighting.wgsl"
        good = lighting.read_text()
        save(lighting, good.replace("return max(dot(n, l), 0.0);", "return max(dot(n, l), 0.0)"))
        wait.until(lambda d: d.find_element("id", "error").is_displayed())
        shown = browser.find_element("id", "error").text
        assert shown.startswith(f"{lighting}:") and ": error: " in shown
        assert _shown(browser, out, 2)  # the last good image stays under the overlay

        save(lighting, good)
        wait.until(lambda d: not d.find_element("id", "error").is_displayed())
        wait.until(lambda d: _shown(d, out, 3))
        assert browser.execute_script("return window.stayed;") == "same page"  # never reloaded
