"""The watcher's live page: the server on its own, then the page in a real headless chromium."""

from __future__ import annotations

import json
import os
import shutil
import socket
import threading
import urllib.error
import urllib.request

import imageio.v3 as iio
import numpy as np
import pytest

from conftest import IN_CI
from wgshade.errors import SceneError
from wgshade.serve import LiveServer, LiveState

from test_reload import SCENE
from test_watch import Running, _fill, save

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


def test_a_port_in_use_is_a_clear_error(server):
    with pytest.raises(SceneError) as e:
        LiveServer(LiveState(), server.port)
    assert e.value.key == "--serve" and f"127.0.0.1:{server.port}" in str(e.value)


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
