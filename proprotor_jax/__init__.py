"""proprotor_jax: differentiable low-noise proprotor design in JAX.

Importing the package enables float64 in JAX (``jax_enable_x64``): every model here is
written and verified in double precision. It also turns on JAX's persistent compilation cache
in a per-user folder (:mod:`proprotor_jax.compilation_cache`; ``PROPROTOR_JAX_COMPILATION_CACHE=0``
to leave it off, ``PROPROTOR_JAX_COMPILATION_CACHE_DIR`` to relocate it).
"""

import jax

jax.config.update("jax_enable_x64", True)

from . import compilation_cache  # noqa: E402

compilation_cache.enable_default()

from . import constraints, spline  # noqa: E402
from .airfoil import Polar, naca0012  # noqa: E402
from .atmosphere import Atmosphere  # noqa: E402
from .geometry import (  # noqa: E402
    Design,
    Rotor,
    baseline_design,
    omega_to_rpm,
    rotor_from_design,
    rpm_to_omega,
)

__version__ = "0.1.0"

__all__ = [
    "Atmosphere",
    "Polar",
    "naca0012",
    "Design",
    "Rotor",
    "baseline_design",
    "rotor_from_design",
    "rpm_to_omega",
    "omega_to_rpm",
    "constraints",
    "spline",
]


def __getattr__(name):
    # Submodules with heavier imports load on first use (pj.bemt, pj.acoustics, pj.uvlm, ...)
    import importlib

    lazy = {
        "bemt": ".bemt",
        "acoustics": ".acoustics",
        "uvlm": ".uvlm",
    }
    if name in lazy:
        return importlib.import_module(lazy[name], __name__)
    if name in ("DesignProblem",):
        from .problem import DesignProblem

        return DesignProblem
    if name == "MultipointProblem":
        from .multipoint import MultipointProblem

        return MultipointProblem
    if name in ("MultipointSettings", "read_multipoint_config"):
        from . import multipoint_config

        return getattr(multipoint_config, name)
    if name in ("CaseSettings", "RotorConfig"):
        from . import settings

        return getattr(settings, name)
    if name in ("optimize", "SLSQP", "AugmentedLagrangian", "OptimizationProblem"):
        from . import optimizers

        return getattr(optimizers, name)
    raise AttributeError(f"module 'proprotor_jax' has no attribute {name!r}")
