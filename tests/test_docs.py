"""The documentation is tested: every Python example in the README and on the site runs, the
README's command lines run, every public name is in the API reference with a numpydoc
docstring, and the README stays the short front door."""

from __future__ import annotations

import importlib.util
import inspect
import re
import shlex
import shutil
from pathlib import Path

import pytest
from helpers import run_cli
from test_cli import SCENE as CLI_SCENE

import wgshade
import wgshade.testing

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
SCENE = CLI_SCENE + """
[animation]
frames = 3
[[animation.path]]
key = "light[0].position"
orbit = 90
"""


def _blocks(page: Path, language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", page.read_text(encoding="utf-8"), re.S | re.M)


@pytest.fixture
def workspace(tmp_path, monkeypatch, shared_device):
    """The files the examples name: scene.toml, scenes/sphere.toml, a WGSL folder (my_wgsl,
    my-wgsl) and examples/ci-project's shaders/wrap.wgsl."""
    (tmp_path / "scenes").mkdir()
    for name in ("scene.toml", "scenes/sphere.toml", "s.toml"):
        (tmp_path / name).write_text(SCENE)
    for folder in ("my_wgsl", "my-wgsl"):
        assert run_cli("shaders", "--export", tmp_path / folder).returncode == 0
    shutil.copytree(ROOT / "examples/ci-project/shaders", tmp_path / "shaders")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _namespace(renderer) -> dict:
    """What an example on a page may take as given: a renderer, a scene, scene files."""
    import numpy as np

    return {"wgshade": wgshade, "np": np, "renderer": renderer, "scene": wgshade.load_scene("scene.toml"),
            "paths": ["scene.toml", "scenes/sphere.toml"]}


PYTHON_PAGES = [p for p in PAGES if _blocks(p, "python")]


@pytest.mark.parametrize("page", PYTHON_PAGES, ids=[p.name for p in PYTHON_PAGES])
def test_every_python_example_runs(page, workspace, renderer):
    """A page's examples run in turn in one namespace; a ``test_*`` function an example
    defines is called as pytest would, with the renderer fixture."""
    ns = _namespace(renderer)
    for block in _blocks(page, "python"):
        exec(compile(block, f"{page.name}: example", "exec"), ns)  # noqa: S102 (the documentation's own code)
        for name, fn in list(ns.items()):
            if name.startswith("test_") and callable(fn):
                fn(*[renderer for _ in inspect.signature(fn).parameters])
                del ns[name]


FAST = ("render", "reference", "check", "inspect", "shaders", "doctor", "--version")  # run here: the rest is slower


def _commands(page: Path) -> list[list[str]]:
    """The command lines of a page's shell examples that FAST names, as words; a line that
    shows a choice (``[--mode raster|analytic]``) or needs an extra not installed is left out."""
    out = []
    for block in _blocks(page, "sh"):
        for line in block.splitlines():
            words = shlex.split(line, comments=True)
            if words[:1] != ["wgshade"] or len(words) < 2 or words[1] not in FAST or "[" in line:
                continue
            if ".mp4" in line and importlib.util.find_spec("imageio_ffmpeg") is None:
                continue
            out.append(words[1:])
    return out


COMMAND_PAGES = [p for p in PAGES if _commands(p)]


@pytest.mark.parametrize("page", COMMAND_PAGES, ids=[p.name for p in COMMAND_PAGES])
def test_every_documented_command_line_runs(workspace, page):
    """In the examples' folder, with the scene files they name (docs/orbit.toml too)."""
    (workspace / "docs").mkdir(exist_ok=True)
    shutil.copy(ROOT / "docs" / "orbit.toml", workspace / "docs" / "orbit.toml")
    for words in _commands(page):
        if words[:2] == ["shaders", "--export"]:
            shutil.rmtree(workspace / words[2], ignore_errors=True)  # the page exports into a new folder
        r = run_cli(*words)
        assert r.returncode == 0, (words, r.stderr)


def test_the_readme_shows_command_lines_that_run():
    assert len(_commands(ROOT / "README.md")) >= 3


def _api_names() -> set[str]:
    text = (ROOT / "docs/api.md").read_text(encoding="utf-8")
    return set(re.findall(r"^::: (wgshade[\w.]*)$", text, re.M))


PUBLIC = [f"wgshade.{n}" for n in wgshade.__all__] + [f"wgshade.testing.{n}" for n in wgshade.testing.__all__]


def test_every_public_name_is_in_the_api_reference():
    assert sorted(set(PUBLIC) - _api_names()) == []


def _sections(doc: str) -> set[str]:
    return set(re.findall(r"^\s*(Parameters|Returns|Yields|Raises|Attributes|Notes)\n\s*-{3,}$", doc, re.M))


def _documented(name: str):
    """Faults of one public name's docstrings: missing, a dataclass's generated one, or a
    callable with arguments and no Parameters section (its methods too)."""
    obj = eval(name, {"wgshade": wgshade})  # noqa: S307 (a name from __all__)
    faults = []
    doc = inspect.getdoc(obj) or ""
    if not doc or doc.startswith(f"{getattr(obj, '__name__', '')}("):
        faults.append(f"{name}: no docstring")
    if inspect.isfunction(obj) and len(inspect.signature(obj).parameters) and "Parameters" not in _sections(doc):
        faults.append(f"{name}: no Parameters section")
    if inspect.isclass(obj) and not issubclass(obj, BaseException):
        for attr, member in vars(obj).items():
            if attr.startswith("_") or not inspect.isfunction(member):
                continue
            mdoc = inspect.getdoc(member) or ""
            if not mdoc:
                faults.append(f"{name}.{attr}: no docstring")
    return faults


@pytest.mark.parametrize("name", PUBLIC)
def test_every_public_name_has_a_numpydoc_docstring(name):
    assert _documented(name) == []


def test_the_readme_is_the_short_front_door():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.encode()) <= 12_000
    first_screen = "\n".join(text.splitlines()[:20])
    assert "bash tools/dev.sh render -o demo.png" in first_screen and "bash tools/dev.sh test" in first_screen
