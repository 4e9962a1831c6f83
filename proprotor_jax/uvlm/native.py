"""Optional native CPU Biot-Savart kernel: build, load and register the XLA FFI targets.

The source is ``_biot_savart.cc`` next to this module, built on first use by
:func:`proprotor_jax.native_build.build_library` (system C++ compiler, ``-O3 -march=native``,
IEEE arithmetic, per-user cache keyed by source, flags, jaxlib version and CPU features).

Why: XLA's CPU code for the kernel's reverse pass (many per-pair cotangent arrays
materialized and reduced along both axes) runs 8-15x slower than its forward pass; the native
reverse pass is one fused sweep at about 1.6 forward sweeps (2.5 for three stacked cotangents).
See experiments/benchmarks/uvlm.py and experiments/benchmarks/biot_savart_kernel.py.

If no compiler is available or the build fails, :func:`available` returns False (the reason is
in :func:`unavailable_reason`) and kernel.py uses its pure-JAX implementation. The environment
variable ``PROPROTOR_JAX_NATIVE=0`` disables the native kernel; ``PROPROTOR_JAX_THREADS`` sets
its thread count (default: the CPUs this process may run on).
"""

from __future__ import annotations

from pathlib import Path

from ..native_build import NativeLibrary, num_threads

_SOURCE = Path(__file__).with_name("_biot_savart.cc")
FORWARD_TARGET = "proprotor_uvlm_biot_savart_fwd"
BACKWARD_TARGET = "proprotor_uvlm_biot_savart_bwd"

_LIBRARY = NativeLibrary(_SOURCE, "biot_savart", {FORWARD_TARGET: "ProprotorBiotSavartForward",
                                                    BACKWARD_TARGET: "ProprotorBiotSavartBackward"})


def available() -> bool:
    """True when the native kernel is built and registered (builds it on the first call)."""
    return _LIBRARY.available()


def unavailable_reason() -> str | None:
    return _LIBRARY.unavailable_reason()


__all__ = ["available", "unavailable_reason", "num_threads", "FORWARD_TARGET", "BACKWARD_TARGET"]
