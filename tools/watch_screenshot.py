"""Make docs/watch.png: the live page of `wgshade watch --serve` in headless chromium.

    python tools/watch_screenshot.py [docs/watch.png]

Needs Debian's chromium and chromium-driver (bash tools/dev.sh test installs them). The
scene: a Phong sphere with a sharp highlight, rendered with the built-in WGSL.
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading
import time

SCENE = """
[render]
width = 256
height = 256
[camera]
eye = [0, 0, 4]
[[light]]
type = "point"
position = [2, 2, 3]
[[object]]
shape = "sphere"
shading = "phong"
segments = 32
[object.material]
diffuse = [0.8, 0.3, 0.2]
specular = [1, 1, 1]
shininess = 40
"""


def main() -> int:
    target = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else "docs/watch.png")
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.support.ui import WebDriverWait

    from wgshade.shading.compose import read_sources
    from wgshade.watch.watcher import Watcher

    folder = tempfile.mkdtemp(prefix="wgshade-shot-")
    os.mkdir(os.path.join(folder, "sh"))
    for name, text in read_sources().items():
        with open(os.path.join(folder, "sh", name), "w") as f:
            f.write(text)
    with open(os.path.join(folder, "scene.toml"), "w") as f:
        f.write(SCENE)
    watcher = Watcher(os.path.join(folder, "scene.toml"), os.path.join(folder, "out.png"),
                      shader_dir=os.path.join(folder, "sh"), serve=0, echo=lambda t, e: print(t))
    stop = threading.Event()
    thread = threading.Thread(target=watcher.run, args=(stop,), daemon=True)
    thread.start()
    opts = webdriver.ChromeOptions()
    opts.binary_location = "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run", "--window-size=800,600",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                f"--user-data-dir={tempfile.mkdtemp()}"):
        opts.add_argument(arg)
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    try:
        while watcher.server is None or watcher.last is None:
            time.sleep(0.05)
        driver.get(watcher.server.url)
        WebDriverWait(driver, 20).until(lambda d: d.execute_script(
            "const i = document.getElementById('heatmap'); return i.complete && i.naturalWidth > 0;"))
        driver.save_screenshot(target)
    finally:
        driver.quit()
        stop.set()
        thread.join(10)
        watcher.close()
    print(target)
    return 0


if __name__ == "__main__":
    sys.exit(main())
