"""Compact Farassat 1A tonal noise (thickness and loading), differentiable end to end.

Modules: ``sources`` (kinematics, blade frame -> fluid-at-rest frame), ``advanced_time``
(observers, closed-form reception time), ``f1a`` (kernels), ``combine`` (common observer grid),
``metrics`` (OASPL, spectra, harmonics, A-weighting, 1/3 octaves), ``rotor`` (the rotor-level
entry points in the problem's frame). See docs/theory.md §5.

Broadband airfoil self-noise (Brooks-Pope-Marcolini, NASA RP-1218): ``broadband`` (the
section model, :func:`bpm_spectrum`) over ``bpm_boundary_layer``, ``bpm_shapes`` and
``bpm_mechanisms``; ``rotor_broadband`` (every blade section a moving BPM source, averaged over
a revolution); ``total_noise`` (tonal + broadband in 1/3-octave bands, OASPL, dBA);
``noise_maps`` (hemisphere and ground-grid maps).
"""

from . import (
    bpm_boundary_layer,
    bpm_mechanisms,
    bpm_shapes,
    broadband,
    noise_maps,
    rotor_broadband,
    total_noise,
)
from .advanced_time import ConstantVelocityObserver, StationaryObserver, doppler_factor
from .broadband import BPMOptions, BPMSpectrum, TipVortex, bpm_spectrum
from .combine import combine, common_observer_times, interpolate_sources, window_margin
from .f1a import f1a, f1a_kernel
from .metrics import (
    P_REF,
    a_weighting,
    band_mean_squares,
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
from .noise_maps import NoiseMap, ground_grid_observers, hemisphere_observers, noise_map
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
from .rotor_broadband import (
    BladeSections,
    RotorBroadband,
    RotorBroadbandOptions,
    bemt_rotor_broadband,
    bemt_sections,
    lattice_sections,
    rotor_broadband_noise,
)
from .sources import (
    SourceElements,
    finite_difference_derivative,
    fluid_loads_from_blade_loads,
    fourier_weights,
    periodic_akima,
    rotor_source_elements,
)
from .total_noise import TotalNoise, bemt_total_noise, combine_tonal_broadband, lattice_total_noise

__all__ = [
    "P_REF",
    "BPMOptions",
    "BPMSpectrum",
    "BladeSections",
    "ConstantVelocityObserver",
    "NoiseHistory",
    "NoiseMap",
    "RotorBroadband",
    "RotorBroadbandOptions",
    "SourceElements",
    "StationaryObserver",
    "TipVortex",
    "TotalNoise",
    "a_weighting",
    "band_mean_squares",
    "bemt_rotor_broadband",
    "bemt_sections",
    "bemt_total_noise",
    "bpm_boundary_layer",
    "bpm_mechanisms",
    "bpm_shapes",
    "bpm_spectrum",
    "broadband",
    "combine",
    "combine_tonal_broadband",
    "common_observer_times",
    "directivity",
    "doppler_factor",
    "f1a",
    "f1a_kernel",
    "finite_difference_derivative",
    "fluid_loads_from_blade_loads",
    "fourier_weights",
    "ground_grid_observers",
    "harmonic_spl",
    "hemisphere_observers",
    "interpolate_sources",
    "lattice_sections",
    "lattice_total_noise",
    "mean_square",
    "noise_map",
    "noise_maps",
    "oaspl",
    "oaspl_a_weighted",
    "oaspl_components",
    "observer_arc",
    "periodic_akima",
    "resample_periodic_loads",
    "rotor_broadband",
    "rotor_broadband_noise",
    "rotor_oaspl",
    "rotor_source_elements",
    "spectrum",
    "spl_spectrum",
    "steady_rotor_noise",
    "third_octave_bands",
    "third_octave_centres",
    "total_noise",
    "unsteady_rotor_noise",
    "unsteady_rotor_oaspl",
    "window_margin",
]
