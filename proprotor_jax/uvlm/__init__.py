"""Unsteady vortex-lattice method with a free wake (rotor, wing, rotor + wing).

Public entry points: :func:`simulate` (the time-marching run, jit-able and reverse
differentiable), :class:`LatticeNumerics` (its numerical settings), :class:`Wing`,
:class:`Corrections`, :func:`steady_wing` (steady lattice for validation), and :mod:`.vtk`
(ParaView export, kept apart from the physics). Frames and signs: docs/theory.md §1-2; the
lattice conventions are in :mod:`.lattice`.
"""

from . import lattice as lattice  # submodules re-exported: pj.uvlm.lattice, pj.uvlm.native
from . import native as native
from .corrections import Corrections
from .lattice import Wing
from .numerics import LatticeNumerics
from .simulate import UVLMResult, simulate, steady_wing

__all__ = ["simulate", "steady_wing", "Wing", "Corrections", "LatticeNumerics", "UVLMResult"]
