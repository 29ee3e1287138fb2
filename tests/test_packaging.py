"""The wheel carries the WGSL and every subpackage, so a plain `pip install .` renders."""

from __future__ import annotations

import pathlib
import subprocess
import sys
import zipfile

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_wheel_contains_wgsl_and_subpackages(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                    "-w", str(tmp_path), str(ROOT)], check=True, capture_output=True)
    wheel = next(tmp_path.glob("wgshade-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    for f in (ROOT / "wgsl").glob("*.wgsl"):
        assert f"wgshade/shading/wgsl/{f.name}" in names
    for py in (ROOT / "wgshade").rglob("*.py"):
        assert py.relative_to(ROOT).as_posix() in names
