#!/usr/bin/env bash
# Set up what is missing, then run wgshade or the test suite.
#   bash tools/dev.sh render -o demo.png     # any wgshade command line
#   bash tools/dev.sh test [pytest args]     # the whole suite, then the rendering tests on
#                                            # llvmpipe's 128-bit path
#                                            # and builds the documentation site (mkdocs --strict)
# Installs Debian's Vulkan loader and lavapipe (libvulkan1, mesa-vulkan-drivers), for
# `test` also chromium and chromium-driver, Mesa's EGL and OpenGL (libegl1,
# libgl1-mesa-dri), and a virtual environment in .venv with the
# package and its test dependencies; when all of that is in place it installs nothing.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"

pkgs=(libvulkan1 mesa-vulkan-drivers)
# the suite also drives the watcher's live page in a real headless browser, and checks the
# OpenGL peer of tools/bench.py (moderngl on Mesa's llvmpipe, through EGL)
[ "${1:-}" = "test" ] && pkgs+=(chromium chromium-driver libegl1 libgl1-mesa-dri)
need_pkgs=()
for pkg in "${pkgs[@]}"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "ok installed" || need_pkgs+=("$pkg")
done
# Debian's own python3 needs python3-venv (ensurepip) to make a virtual environment
if [ ! -x "$venv/bin/python" ] && ! python3 -c "import ensurepip, venv" 2>/dev/null; then
    need_pkgs+=("python3-venv")
fi
if [ ${#need_pkgs[@]} -gt 0 ]; then
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    echo "installing ${need_pkgs[*]}" >&2
    $sudo apt-get update -qq >&2
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${need_pkgs[@]}" >&2
fi

# the venv is (re)installed when pyproject.toml changes
stamp="$venv/.wgshade-stamp"
want="$(sha256sum "$root/pyproject.toml" | cut -d' ' -f1)"
if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
    echo "setting up $venv" >&2
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install -q -e "$root[test]" >&2
    echo "$want" > "$stamp"
fi

# lavapipe is the GPU here; Mesa's WSI layer wants a runtime dir even when headless
if [ -z "${XDG_RUNTIME_DIR:-}" ]; then
    export XDG_RUNTIME_DIR="/tmp/wgshade-runtime-$(id -u)"
    mkdir -p -m 700 "$XDG_RUNTIME_DIR"
fi
cmd="${1:-}"
[ $# -gt 0 ] && shift
# The GPU tests that render, once more on llvmpipe's 128-bit path (LP_NATIVE_VECTOR_WIDTH=128;
# on a CPU with AVX wgshade runs it with the code of a CPU without, see docs/where-it-runs.md).
other_paths=(tests/test_render.py tests/test_animation.py tests/test_budget.py tests/test_setup.py
             tests/test_stability.py tests/test_tools.py tests/test_portability.py)
case "$cmd" in
    test)
        cd "$root"
        [ $# -gt 0 ] && exec "$venv/bin/python" -m pytest "$@"
        "$venv/bin/ruff" check .  # pyproject.toml's rule set, on the whole tree
        "$venv/bin/python" -m pytest -n 2  # two processes, each with its own device (pytest-xdist)
        echo "--- the documentation site: mkdocs build --strict" >&2
        NO_MKDOCS_2_WARNING=1 "$venv/bin/mkdocs" build --strict --quiet --site-dir "$(mktemp -d)"
        echo "--- examples/ci-project, as a user's CI runs it" >&2
        bash "$root/tools/example_ci.sh"
        echo "--- again with LP_NATIVE_VECTOR_WIDTH=128" >&2
        exec env LP_NATIVE_VECTOR_WIDTH=128 "$venv/bin/python" -m pytest -n 2 -q -p no:cacheprovider "${other_paths[@]}"
        ;;
    "") echo "usage: bash tools/dev.sh test | render|reference|check ... (wgshade's commands)" >&2; exit 2 ;;
    *) exec "$venv/bin/wgshade" "$cmd" "$@" ;;
esac
