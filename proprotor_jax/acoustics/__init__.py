"""Compact Farassat 1A tonal noise (thickness and loading), differentiable end to end.

Modules: ``sources`` (kinematics, blade frame -> fluid-at-rest frame), ``advanced_time``
(observers, closed-form reception time), ``f1a`` (kernels), ``combine`` (common observer grid),
``metrics`` (OASPL, spectra, harmonics, A-weighting, 1/3 octaves), ``rotor`` (the rotor-level
entry points in the problem's frame). See docs/physics.md §3.
"""

from .advanced_time import ConstantVelocityObserver, StationaryObserver, doppler_factor
from .combine import combine, common_observer_times, interpolate_sources, ks_max, window_margin
from .f1a import f1a, f1a_kernel
from .metrics import (
    P_REF,
    a_weighting,
    harmonic_spl,
    mean_square,
    oaspl,
    oaspl_a_weighted,
    oaspl_components,
    spectrum,
    spl_spectrum,
    third_octave_bands,
    third_octave_centres,
)
from .rotor import (
    NoiseHistory,
    directivity,
    observer_arc,
    resample_periodic_loads,
    rotor_oaspl,
    steady_rotor_noise,
    unsteady_rotor_noise,
    unsteady_rotor_oaspl,
)
from .sources import (
    SourceElements,
    finite_difference_derivative,
    fluid_loads_from_blade_loads,
    fourier_weights,
    periodic_akima,
    rotor_source_elements,
)

__all__ = [
    "StationaryObserver", "ConstantVelocityObserver", "doppler_factor",
    "combine", "common_observer_times", "interpolate_sources", "ks_max", "window_margin",
    "f1a", "f1a_kernel",
    "P_REF", "a_weighting", "harmonic_spl", "mean_square", "oaspl", "oaspl_a_weighted",
    "oaspl_components", "spectrum", "spl_spectrum", "third_octave_bands", "third_octave_centres",
    "NoiseHistory", "directivity", "observer_arc", "resample_periodic_loads", "rotor_oaspl",
    "steady_rotor_noise", "unsteady_rotor_noise", "unsteady_rotor_oaspl",
    "SourceElements", "finite_difference_derivative", "fluid_loads_from_blade_loads",
    "fourier_weights", "periodic_akima", "rotor_source_elements",
]
