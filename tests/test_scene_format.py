"""docs/scene-format.md is the complete reference of the scene file: every key validation
accepts is listed there, and every key listed there is accepted."""

from __future__ import annotations

import dataclasses
import pathlib
import re

import pytest

import wgshade
from wgshade.scene.loading import loads_scene
from wgshade.scene.model import Animation, Camera, Light, Lighting, Material, Object, Path, RenderSettings

DOC = pathlib.Path(__file__).resolve().parent.parent / "docs" / "scene-format.md"
# the doc's table headings, the dataclass behind each, and the TOML name of a field where it differs
TABLES = {
    "[render]": (RenderSettings, {}),
    "[camera]": (Camera, {}),
    "[lighting]": (Lighting, {}),
    "[[light]]": (Light, {}),
    "[[object]]": (Object, {"material": None, "mesh": None}),  # mesh: from memory, in Python only
    "[object.material]": (Material, {}),
    "[animation]": (Animation, {"paths": None}),
    "[[animation.path]]": (Path, {"start": "from", "end": "to"}),
}
# a TOML snippet placing one key of a table, to see that the parser takes it
PLACE = {
    "[render]": "[render]\n{k} = {v}\n", "[camera]": "[camera]\n{k} = {v}\n", "[lighting]": "[lighting]\n{k} = {v}\n",
    "[[light]]": "[[light]]\n{k} = {v}\n", "[[object]]": "[[object]]\n{k} = {v}\n",
    "[object.material]": "[[object]]\n[object.material]\n{k} = {v}\n",
    "[animation]": "[[object]]\n[animation]\n{k} = {v}\n",
    "[[animation.path]]": "[[object]]\n[animation]\n[[animation.path]]\n{k} = {v}\n",
}


def documented() -> dict[str, list[str]]:
    """Heading -> the keys in the first column of its table."""
    out: dict[str, list[str]] = {}
    heading = None
    for line in DOC.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^#{2,3} `(\[.*\])`", line)
        if m:
            heading = m.group(1)
            out[heading] = []
            continue
        m = re.match(r"^\| `(\w+)` \|", line)
        if m and heading:
            out[heading].append(m.group(1))
    return out


def accepted(cls, renames: dict) -> set[str]:
    return {renames.get(f.name, f.name) for f in dataclasses.fields(cls)} - {None}


def test_every_table_is_documented():
    assert set(documented()) == set(TABLES)


@pytest.mark.parametrize("table", list(TABLES))
def test_the_documented_keys_are_the_accepted_keys(table):
    cls, renames = TABLES[table]
    keys = documented()[table]
    assert len(keys) == len(set(keys)), f"{table}: a key listed twice"
    assert set(keys) == accepted(cls, renames), table


@pytest.mark.parametrize("table", list(TABLES))
def test_every_documented_key_is_taken_by_the_parser(table, tmp_path):
    """Each key, set alone: whatever its fault may be, it is never "unknown key"; and a key
    the page does not list is."""
    for key in documented()[table] + ["not_a_key"]:
        text = PLACE[table].format(k=key, v='"x"' if key != "not_a_key" else "1")
        try:
            loads_scene(text, path=tmp_path / "s.toml")
            fault = ""
        except wgshade.SceneError as e:
            fault = e.fault
        if key == "not_a_key":
            assert fault.startswith("unknown key"), table
        else:
            assert not fault.startswith("unknown key"), (table, key, fault)


def test_the_documented_defaults_are_the_models():
    """The default column of the plain tables against the dataclasses' own defaults."""
    text = DOC.read_text(encoding="utf-8")
    for table, cls in (("[render]", RenderSettings), ("[camera]", Camera), ("[lighting]", Lighting),
                       ("[object.material]", Material)):
        section = text.split(f"`{table}`", 1)[1].split("\n## ", 1)[0]
        for f in dataclasses.fields(cls):
            row = re.search(rf"^\| `{f.name}` \| [^|]+ \| ([^|]+) \|", section, re.M)
            assert row, (table, f.name)
            shown = row.group(1).strip().replace(" ", "")
            value = f.default
            want = ("none" if value is None else str(list(value)) if isinstance(value, tuple) else
                    f'"{value}"' if isinstance(value, str) else str(value).lower() if isinstance(value, bool)
                    else f"{value:g}" if isinstance(value, float) else str(value)).replace(" ", "")
            want = re.sub(r"(\d)\.0(?=[],])", r"\1", want)
            assert shown == want, (table, f.name, shown, want)
