"""The wgpu device and its surroundings: the environment lavapipe reads before Vulkan loads,
the adapter, and wgpu's errors turned into ``FILE:LINE:COL: error: MESSAGE``."""

from __future__ import annotations

import logging
import os
import re
import tempfile
import threading
from functools import lru_cache

import wgpu

from ..errors import DeviceError, ShaderError
from ..shading.compose import Composed


def ensure_environment() -> dict[str, str]:
    """Settle the environment lavapipe reads when Vulkan loads (call before the first adapter).

    - ``XDG_RUNTIME_DIR``: Mesa's window-system layer looks for it even headless and prints
      ``error: XDG_RUNTIME_DIR is invalid or not set`` otherwise; where it is unset or not a
      folder, a private one is made (0700, in the temporary folder).
    - ``LP_NATIVE_VECTOR_WIDTH=128`` on a CPU with AVX: llvmpipe then emits AVX code for
      128-bit vectors and corrupts its heap on indexed meshes (even a bare wgpu-py pipeline;
      with AVX-512 on Mesa 22.3, with AVX2 too on Mesa 25.0; docs/where-it-runs.md). The CPUs
      whose own path is 128 bits have no AVX: ``GALLIUM_OVERRIDE_CPU_CAPS=sse4.1`` gives their
      code, which renders on both. A value the user set is left alone.

    Returns
    -------
    changed : dict
        The variables set, by name.
    """
    changed = {}
    current = os.environ.get("XDG_RUNTIME_DIR", "")
    if not (current and os.path.isdir(current)):
        folder = os.path.join(tempfile.gettempdir(), f"wgshade-runtime-{os.getuid()}")
        try:
            os.makedirs(folder, mode=0o700, exist_ok=True)
            changed["XDG_RUNTIME_DIR"] = folder
        except OSError:  # only Mesa's warning is at stake: render anyway
            pass
    width = os.environ.get("LP_NATIVE_VECTOR_WIDTH", "").strip()
    if width.isdigit() and int(width) < 256 and "GALLIUM_OVERRIDE_CPU_CAPS" not in os.environ \
            and "avx" in cpu_flags():
        changed["GALLIUM_OVERRIDE_CPU_CAPS"] = "sse4.1"
    os.environ.update(changed)
    return changed


class _BenignDownlevel(logging.Filter):
    """wgpu warns, in two log records, that the adapter lacks f16 arithmetic in shaders
    (lavapipe without AVX: SHADER_F16_IN_F32 only). wgshade uses no f16, so that warning alone
    says nothing to its users; a warning about any other missing capability still shows."""

    def __init__(self):
        super().__init__()
        self._dropping = False

    def filter(self, record: logging.LogRecord) -> bool:
        text = record.getMessage()
        if text.startswith("Missing downlevel flags: DownlevelFlags(SHADER_F16_IN_F32)"):
            self._dropping = True
            return False
        if self._dropping and text.startswith("DownlevelCapabilities {"):
            self._dropping = False
            return False
        self._dropping = False
        return True


_DOWNLEVEL_FILTER = _BenignDownlevel()


@lru_cache(maxsize=1)
def cpu_flags() -> frozenset[str]:
    """The CPU's feature flags as Linux reports them (empty where /proc/cpuinfo is absent)."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("flags"):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


def request_adapter() -> wgpu.GPUAdapter:
    """The adapter wgpu picks (``WGPUPY_WGPU_ADAPTER_NAME=llvmpipe`` pins lavapipe).

    Raises
    ------
    DeviceError
        When there is none, with the fix (install the Vulkan loader and lavapipe).
    """
    ensure_environment()
    logger = logging.getLogger("wgpu")
    if _DOWNLEVEL_FILTER not in logger.filters:
        logger.addFilter(_DOWNLEVEL_FILTER)
    try:
        adapter = wgpu.gpu.request_adapter_sync(power_preference="high-performance")
    except Exception as e:  # wgpu raises RuntimeError/ValueError here
        raise DeviceError(
            f"no WebGPU adapter ({e}); install the Vulkan loader and Mesa's lavapipe: "
            "apt-get install libvulkan1 mesa-vulkan-drivers") from None
    if adapter is None:
        raise DeviceError("no WebGPU adapter; apt-get install libvulkan1 mesa-vulkan-drivers")
    return adapter


# Devices of renderers closed or collected, for the next renderer: wgpu-native keeps 0.3 to
# 1.3 MB of every device it makes (measured on lavapipe, destroyed or not), so a service that
# makes a renderer per request would grow without bound. A device comes back only with
# nothing of its old renderer left on it (Renderer.close releases it all).
_SPARE: list[tuple[wgpu.GPUAdapter, wgpu.GPUDevice]] = []
_SPARE_LOCK = threading.Lock()
SPARE_DEVICES = 2


def open_device() -> tuple[wgpu.GPUAdapter, wgpu.GPUDevice]:
    """An adapter and a device of its: a spare one (:func:`spare_device`), else new ones.

    Raises
    ------
    DeviceError
        No adapter (:func:`request_adapter`).
    """
    with _SPARE_LOCK:
        if _SPARE:
            return _SPARE.pop()
    adapter = request_adapter()
    return adapter, adapter.request_device_sync(required_limits={})


def spare_device(adapter: wgpu.GPUAdapter, device: wgpu.GPUDevice) -> None:
    """Keep a device that nothing uses any more for the next :func:`open_device`."""
    with _SPARE_LOCK:
        if len(_SPARE) < SPARE_DEVICES:
            _SPARE.append((adapter, device))
            return
    device.destroy()


def describe_adapter(adapter: wgpu.GPUAdapter) -> str:
    info = adapter.info
    return f"{info.get('device', '?')} [{info.get('adapter_type', '?')}, {info.get('backend_type', '?')}] " \
           f"{info.get('description', '')}".strip()


_WGSL_LOCATION = re.compile(r"wgsl:(\d+):(\d+)")


def shader_error(composed: Composed, label: str, exc: Exception, folder: str | os.PathLike = "") -> ShaderError:
    """Turn a wgpu validation error into ``FILE:LINE:COL: error: MESSAGE`` (the file in ``folder``)."""
    raw = str(getattr(exc, "message", None) or exc)
    # naga's own line ("Shader 'x' parsing error: ...") says what is wrong; wgpu's wrapper does not
    naga = re.search(r"Shader '[^']*' [\w ]*error:\s*(.+)", raw)
    first = naga.group(1).strip() if naga else next((l.strip() for l in raw.splitlines() if l.strip()), raw.strip())
    m = _WGSL_LOCATION.search(raw)
    if not m:
        path = os.path.join(folder, label) if folder else label
        return ShaderError(f"{path}: error: {wgpu_cause(raw) if not naga else first}", path=path, raw=raw)
    line, col = int(m.group(1)), int(m.group(2))
    name, src_line = composed.locate(line)
    path = os.path.join(folder, name) if folder and name.endswith(".wgsl") else name
    code = composed.code.splitlines()
    code_line = code[line - 1] if line <= len(code) else ""
    message = f"{path}:{src_line}:{col}: error: {first}\n    {code_line.strip()}"
    return ShaderError(message, path=path, line=src_line, col=col, raw=raw)


def device_lost(e: BaseException) -> bool:
    """Whether a wgpu error says the device is lost (wgpu-native: "Parent device is lost")."""
    return "device is lost" in str(getattr(e, "message", None) or e).lower()


def wgpu_cause(raw: str) -> str:
    """The innermost cause of a wgpu error chain ("Validation Error / Caused by: / In X / ...")
    first, then the rest of the chain: the raw text, on one line."""
    lines = [l.strip() for l in raw.splitlines() if l.strip() and l.strip() not in ("Caused by:",)]
    if len(lines) <= 1:
        return lines[0] if lines else raw.strip()
    return f"{lines[-1]} ({'; '.join(lines[:-1])})"


def cpu_model() -> dict[str, str]:
    """The CPU's vendor and model name as Linux reports them (empty where unknown)."""
    out: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                key, _, value = line.partition(":")
                key = key.strip()
                if key in ("vendor_id", "model name") and key not in out:
                    out[key] = value.strip()
                if len(out) == 2:
                    break
    except OSError:
        pass
    return {"vendor": out.get("vendor_id", ""), "model": out.get("model name", "")}


def fingerprint(adapter: wgpu.GPUAdapter) -> dict[str, str]:
    """What decides whether two renders can be bit-identical: the adapter and its driver (for
    lavapipe the Mesa and LLVM versions and llvmpipe's vector width), the CPU it JITs for,
    the variables that change llvmpipe's code, and the versions of wgshade and wgpu."""
    from importlib.metadata import PackageNotFoundError, version  # noqa: PLC0415 (only when asked)

    from wgpu.backends.wgpu_native import __version__ as native  # noqa: PLC0415 (the cffi set-up: 0.2 s)

    info = adapter.info
    width = re.search(r"(\d+) bits", info.get("device", ""))
    try:
        own = version("wgshade")
    except PackageNotFoundError:
        own = "0+unknown"
    flags, cpu = cpu_flags(), cpu_model()
    return {
        "adapter": info.get("device", ""), "backend": info.get("backend_type", ""),
        "driver": info.get("description", ""), "vector_width": width.group(1) if width else "",
        "cpu_vendor": cpu["vendor"], "cpu_model": cpu["model"],
        "cpu_flags": " ".join(f for f in ("sse4_1", "avx", "avx2", "avx512f") if f in flags),
        "LP_NATIVE_VECTOR_WIDTH": os.environ.get("LP_NATIVE_VECTOR_WIDTH", ""),
        "GALLIUM_OVERRIDE_CPU_CAPS": os.environ.get("GALLIUM_OVERRIDE_CPU_CAPS", ""),
        "wgshade": own, "wgpu_py": wgpu.__version__, "wgpu_native": native,
    }
