"""Optional native CPU Biot-Savart kernel: build, load and register the XLA FFI targets.

The source is ``_biot_savart.cc`` next to this module. On first use it is compiled with the
system C++ compiler (``CXX`` or g++ / c++, C++17, ``-O3 -march=native``, IEEE arithmetic: no
fast-math) against the XLA FFI headers shipped with jaxlib, into a per-user cache
(``$PROPROTOR_JAX_CACHE`` or ``$XDG_CACHE_HOME/proprotor_jax`` or ``~/.cache/proprotor_jax``), keyed
by a hash of the source, the flags, the jaxlib version and the CPU's feature flags (a cache
shared by different machines never loads a library built for another instruction set).

Why: XLA's CPU code for the kernel's reverse pass (many per-pair cotangent arrays
materialized and reduced along both axes) runs 8-15x slower than its forward pass; the native
reverse pass is one fused sweep at about 1.5 forward sweeps. See experiments/benchmarks/uvlm.py.

If no compiler is available or the build fails, :func:`available` returns False (the reason is
in :func:`unavailable_reason`) and kernel.py uses its pure-JAX implementation. The environment
variable ``PROPROTOR_JAX_NATIVE=0`` disables the native kernel; ``PROPROTOR_JAX_THREADS`` sets
its thread count (default: the CPUs this process may run on).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import jax

_SOURCE = Path(__file__).with_name("_biot_savart.cc")
_FLAGS = ["-O3", "-march=native", "-std=c++17", "-fPIC", "-shared", "-fopenmp-simd", "-fno-math-errno"]
FORWARD_TARGET = "proprotor_uvlm_biot_savart_fwd"
BACKWARD_TARGET = "proprotor_uvlm_biot_savart_bwd"

_lock = threading.Lock()
_state: dict = {}


def _cpu_key() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith(("flags", "Features")):
                    return line
    except OSError:
        pass
    import platform

    return platform.machine() + platform.processor()


def _cache_dir() -> Path:
    env = os.environ.get("PROPROTOR_JAX_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "proprotor_jax"


def _compiler():
    for cand in (os.environ.get("CXX"), "g++", "c++", "clang++"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    return None


def _build() -> Path:
    cxx = _compiler()
    if cxx is None:
        raise RuntimeError("no C++ compiler found (set CXX)")
    include = jax.ffi.include_dir()
    src = _SOURCE.read_bytes()
    import jaxlib

    key = hashlib.sha256(src + " ".join(_FLAGS).encode() + jaxlib.__version__.encode()
                         + _cpu_key().encode() + cxx.encode()).hexdigest()[:16]
    out = _cache_dir() / f"biot_savart_{key}.so"
    if out.exists():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    # build into a temporary file and rename: concurrent processes never see a partial library
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=out.parent)
    os.close(fd)
    cmd = [cxx, *_FLAGS, f"-I{include}", str(_SOURCE), "-o", tmp]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        os.unlink(tmp)
        raise RuntimeError(f"building the native kernel failed: {' '.join(cmd)}\n{res.stderr[-2000:]}")
    os.replace(tmp, out)
    return out


def _load():
    if os.environ.get("PROPROTOR_JAX_NATIVE", "1").strip().lower() in ("0", "false", "no", "off"):
        raise RuntimeError("disabled by PROPROTOR_JAX_NATIVE=0")
    if sys.byteorder != "little":
        raise RuntimeError("big-endian host")
    lib = ctypes.cdll.LoadLibrary(str(_build()))
    jax.ffi.register_ffi_target(FORWARD_TARGET, jax.ffi.pycapsule(lib.ProprotorBiotSavartForward), platform="cpu")
    jax.ffi.register_ffi_target(BACKWARD_TARGET, jax.ffi.pycapsule(lib.ProprotorBiotSavartBackward), platform="cpu")
    return lib


def available() -> bool:
    """True when the native kernel is built and registered (builds it on the first call)."""
    with _lock:
        if "ok" not in _state:
            try:
                _state["lib"] = _load()
                _state["ok"] = True
            except Exception as exc:  # noqa: BLE001 - any failure means: use the JAX kernel
                _state["ok"] = False
                _state["reason"] = f"{type(exc).__name__}: {exc}"
        return _state["ok"]


def unavailable_reason() -> str | None:
    available()
    return _state.get("reason")


def num_threads() -> int:
    env = os.environ.get("PROPROTOR_JAX_THREADS")
    if env:
        return max(1, int(env))
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


__all__ = ["available", "unavailable_reason", "num_threads", "FORWARD_TARGET", "BACKWARD_TARGET"]
