#!/usr/bin/env bash
# Run examples/ci-project as a user's CI would: a fresh virtual environment, wgshade installed
# from this checkout with pip (not editable), then pytest inside the example's folder.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
work="$(mktemp -d "${TMPDIR:-/tmp}/wgshade-example-XXXXXX")"
trap 'rm -rf "$work"' EXIT
python3 -m venv "$work/venv"
"$work/venv/bin/python" -m pip install -q "$root" pytest >&2
cp -r "$root/examples/ci-project" "$work/project"
cd "$work/project"
exec "$work/venv/bin/python" -m pytest -q -p no:cacheprovider
