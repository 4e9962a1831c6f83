"""Blade element momentum theory (CCBlade.jl v1.0 formulation), differentiable in JAX.

Public entry points: :func:`solve` (uniform axial inflow), :func:`solve_inflow` (any per-station
inflow, e.g. :func:`windturbine_inflow`), :class:`BEMTSolution`, :func:`integrate_loads`,
:func:`windturbine_coefficients`, and the corrections (:class:`SkinFriction`,
:func:`prandtl_glauert`). Theory and conventions: docs/theory.md §1, §2 and §4 and the module
docstrings of ``residual`` (equations), ``root`` (bracketing, refinement, implicit
derivatives) and ``solver`` (integration, coefficients).
"""

from .corrections import (
    SkinFriction,
    laminar_skin_friction,
    prandtl_glauert,
    skin_friction,
    turbulent_skin_friction,
)
from .inflow import simple_inflow, windturbine_inflow
from .solver import BEMTSolution, integrate_loads, solve, solve_inflow, windturbine_coefficients

__all__ = [
    "BEMTSolution",
    "solve",
    "solve_inflow",
    "integrate_loads",
    "windturbine_coefficients",
    "simple_inflow",
    "windturbine_inflow",
    "SkinFriction",
    "laminar_skin_friction",
    "turbulent_skin_friction",
    "prandtl_glauert",
    "skin_friction",
]
