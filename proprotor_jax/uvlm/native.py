"""Optional native CPU Biot-Savart kernel: build, load and register the XLA FFI targets.

The source is ``_biot_savart.cc`` next to this module, built on first use by
:func:`proprotor_jax.native_build.build_library` (system C++ compiler, ``-O3 -march=native``,
IEEE arithmetic, per-user cache keyed by source, flags, jaxlib version and CPU features).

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
import os
import sys
import threading
from pathlib import Path

import jax

from ..native_build import build_library, native_disabled, num_threads

_SOURCE = Path(__file__).with_name("_biot_savart.cc")
FORWARD_TARGET = "proprotor_uvlm_biot_savart_fwd"
BACKWARD_TARGET = "proprotor_uvlm_biot_savart_bwd"

_lock = threading.Lock()
_state: dict = {}


def _load():
    if native_disabled():
        raise RuntimeError("disabled by PROPROTOR_JAX_NATIVE=0")
    if sys.byteorder != "little":
        raise RuntimeError("big-endian host")
    lib = ctypes.cdll.LoadLibrary(str(build_library(_SOURCE, "biot_savart")))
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


__all__ = ["available", "unavailable_reason", "num_threads", "FORWARD_TARGET", "BACKWARD_TARGET"]
