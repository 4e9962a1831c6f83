"""``LatticeNumerics``: the numerical settings of a vortex-lattice run (:func:`.simulate`).

The discretization (run length, time step, panels, strips), the wake model switches and the
regularization (vortex cores, trailing-edge offset) of one run, as one validated, immutable
value: ``simulate(rotor, v_inf=..., omega=..., numerics=LatticeNumerics(num_chord=6))``.
The physics of the case (geometry, operating point, air, corrections) stays in
:func:`.simulate`'s own arguments.

Static and numeric fields: counts and switches change the compiled program (array shapes,
loop lengths, code paths) and are static fields; the time step and the core and offset
parameters are numbers that enter the arithmetic only, so a run with other values reuses the
compiled program (they may also be traced, e.g. differentiated). Checks that need a rotor or
a wing (a rotor run takes no ``num_steps``/``dt``, symmetry needs an isolated rotor in axial
flow, ...) are made by :func:`.simulate`.
"""

from __future__ import annotations

import equinox as eqx
import numpy as np

from ..validation import check_count, check_scalar

WAKE_VELOCITIES = ("full", "axial")
INITIAL_WAKES = ("helix", "none")
SPAN_SPACINGS = ("stations", "cosine", "tip_cosine")


def _check_choice(value, name, choices, allow_none=False):
    if allow_none and value is None:
        return
    if not isinstance(value, str) or value not in choices:
        names = [repr(c) for c in choices] + (["None"] if allow_none else [])
        options = ", ".join(names[:-1]) + " or " + names[-1]
        raise ValueError(f"{name} must be {options}, got {value!r}")


def _check_switch(value, name, allow_none=False):
    if allow_none and value is None:
        return
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False{' or None' if allow_none else ''}, got {value!r}")


def _as_tuple(value):
    """Snapshot steps as a (hashable) tuple; a non-iterable is left for the check."""
    try:
        return tuple(value)
    except TypeError:
        return value


class LatticeNumerics(eqx.Module):
    """Numerical settings of :func:`proprotor_jax.uvlm.simulate` (defaults: the shipped lattice).

    Run length and time step (rotor runs give revolutions, a wing alone gives steps and dt):
        num_revolutions: number of rotor revolutions (static int >= 1; default 3).
        steps_per_revolution: time steps per revolution (static int >= 3; default 20); the
            rotor's step is dt = 2 pi / (omega steps_per_revolution).
        num_steps: number of time steps of a wing-alone run (static int >= 1; required there,
            None for a rotor run).
        dt: time step [s] of a wing-alone run (numeric, > 0; required there, None for a rotor run).

    Lattice:
        num_chord: chordwise panels of each blade (static int >= 1; default 4). A wing's
            panels are set by its :class:`.Wing`.
        span_strips, span_spacing: the blade lattice's spanwise strips (static): span_spacing
            "stations" (default: one strip per rotor station), or "cosine" / "tip_cosine" with
            ``span_strips`` (int >= 2; default as many as stations) strips clustered at hub and
            tip / at the tip only (:func:`.lattice.rotor_strips`). The clustered strips converge
            faster in thrust at moderate counts but not in energy (on wide-root blades the
            narrow hub strips under long chordwise panels break the energy balance:
            docs/theory.md), so they are kept for studies.

    Wake:
        free_wake: convect the wake with the induced velocity (static bool; default True). False:
            with the free stream, or for a rotor with the free stream plus the initial momentum
            estimate, a rigid helix.
        wake_velocity: "full" (default) or "axial" (static; keep only the x component of the
            induced velocity in the convection, VSPAERO's robust rotor option).
        initial_wake: "helix" (prescribed initial helical wake, the default with a rotor: see
            :mod:`.simulate`), "none" (impulsive start, the default for a wing alone), or None
            (that default). Static.
        initial_wake_revolutions: length of the initial helix [rotor revolutions] (static
            float >= 0; default 1).
        max_wake_rows: keep at most this many wake ring rows per surface, the oldest dropped
            (static int >= 1; default None, the whole wake).

    Regularization (numeric: other values reuse the compiled program):
        core_radius: initial core radius rc0 [m] of the wake segments, a physical length (> 0).
            None (default): with a rotor ``simulate.WAKE_CORE_PER_TIP_RADIUS`` (0.002) x the tip
            radius, the same for every design of a rotor (a core tied to the design's chord
            would let an optimizer buy thrust through the core model: docs/theory.md); for a
            wing alone 0.03 x its mean chord (as PteraSoftware; keep it well below the chordwise
            panel length when refining a wing, experiments/theodorsen_discretization.py uses
            1e-4 c).
        bound_core_radius: core radius [m] of every bound segment (influence matrix, loads and
            their induced velocity at wake nodes; > 0). None (default): with a rotor
            ``bound_core_fraction`` x the local chordwise panel length of each strip (a
            numerical regularization far below the half panel that separates a collocation
            point from its ring's legs); for a wing alone the wake's core radius.
        bound_core_fraction: see ``bound_core_radius`` (in (0, 0.5]; default 0.01).
        convection_core_radius: smoothing radius [m] of the free wake's convection (> 0): where
            the wake nodes' velocities are evaluated, every segment's squared core (bound and
            wake) gets this radius squared added; the blade's boundary condition and loads keep
            the segments' own cores. None (default): the own cores everywhere. Explicit Euler
            convection of closely spaced trailing filaments with small cores (fine tip strips)
            is unstable: the run stays bounded but its response to the design becomes rough and
            its exact derivatives lose meaning (docs/studies.md, "The lattice mesh"); a
            smoothed convection field keeps the map from design to loads smooth while the loads
            still see the physical core.
        core_scale: multiplies every core radius, bound and wake, including the core growth
            (in (0, 100]; default 1; the core-convergence study divides the cores by 3).
        squire: Squire's parameter a1 [-] in rc^2 = rc0^2 + 4 * wake.LAMB_OSEEN (nu + a1 |Gamma|)
            age (in [0, 1]; default 1e-4).
        trailing_edge_offset: the last ring's aft segment lies this fraction of the step's
            travel behind the trailing edge (in (0, 1]; default 0.25 as PteraSoftware; K&P use
            0.2-0.3).

    Execution (static; results are the same up to rounding):
        symmetry: use the B-fold symmetry of an isolated rotor in axial flow (bool, or None
            (default): when there is no wing and the incidence is 0).
        wake_chunks: number of static wake capacities (int >= 1; None (default): 1 with the
            native kernel, which skips the empty wake slots at run time; 3 with the JAX kernel,
            fewer for short runs).
        block: target block size of the Biot-Savart kernel (int >= 1; default 64).
        snapshot_steps: step indices (ints >= 0; default none) at which the run keeps the wake
            (:attr:`.UVLMResult.snapshots`, for :mod:`.vtk`).
        checkpoint_steps: in a reverse pass (gradients), recompute each time step's
            intermediate arrays (influence blocks, factorizations, induced velocities) from the
            step's carry instead of keeping them from the forward pass (``jax.checkpoint`` of
            the scanned step): memory falls to the carry (wakes and circulations) per step plus
            one step's intermediates, for about one more forward pass of work in the gradient
            (bool; default False). The values are the same; gradients agree to rounding.

    Raises ValueError naming the field for a concrete value out of its range or of the wrong
    kind (traced numeric fields are not checked); an unknown field raises TypeError.
    """

    num_revolutions: int = eqx.field(default=3, static=True)
    steps_per_revolution: int = eqx.field(default=20, static=True)
    num_steps: int | None = eqx.field(default=None, static=True)
    dt: object = None
    num_chord: int = eqx.field(default=4, static=True)
    span_strips: int | None = eqx.field(default=None, static=True)
    span_spacing: str = eqx.field(default="stations", static=True)
    free_wake: bool = eqx.field(default=True, static=True)
    wake_velocity: str = eqx.field(default="full", static=True)
    initial_wake: str | None = eqx.field(default=None, static=True)
    initial_wake_revolutions: float = eqx.field(default=1.0, static=True)
    max_wake_rows: int | None = eqx.field(default=None, static=True)
    core_radius: object = None
    bound_core_radius: object = None
    bound_core_fraction: object = 0.01
    convection_core_radius: object = None
    core_scale: object = 1.0
    squire: object = 1e-4
    trailing_edge_offset: object = 0.25
    symmetry: bool | None = eqx.field(default=None, static=True)
    wake_chunks: int | None = eqx.field(default=None, static=True)
    block: int = eqx.field(default=64, static=True)
    snapshot_steps: tuple = eqx.field(default=(), static=True, converter=_as_tuple)
    checkpoint_steps: bool = eqx.field(default=False, static=True)

    def __check_init__(self):
        self._check_counts()
        self._check_switches()
        self._check_regularization()

    def _check_counts(self):
        check_count(self.num_revolutions, "num_revolutions")
        check_count(self.steps_per_revolution, "steps_per_revolution", 3)
        if self.num_steps is not None:
            check_count(self.num_steps, "num_steps")
        if self.dt is not None:
            check_scalar(self.dt, "dt", lo=0.0)
        check_count(self.num_chord, "num_chord")
        if self.span_strips is not None:
            check_count(self.span_strips, "span_strips", 2)
        if self.max_wake_rows is not None:
            check_count(self.max_wake_rows, "max_wake_rows")
        if self.wake_chunks is not None:
            check_count(self.wake_chunks, "wake_chunks")
        check_count(self.block, "block")
        if not isinstance(self.snapshot_steps, tuple):
            raise ValueError(f"snapshot_steps must be a sequence of step indices, got {self.snapshot_steps!r}")
        for s in self.snapshot_steps:
            check_count(s, "snapshot_steps entry", 0)
        r = self.initial_wake_revolutions
        if not (isinstance(r, (int, float, np.floating, np.integer)) and not isinstance(r, bool)
                and np.isfinite(r) and r >= 0):
            raise ValueError(f"initial_wake_revolutions must be a finite number >= 0, got {r!r}")

    def _check_switches(self):
        _check_choice(self.span_spacing, "span_spacing", SPAN_SPACINGS)
        _check_choice(self.wake_velocity, "wake_velocity", WAKE_VELOCITIES)
        _check_choice(self.initial_wake, "initial_wake", INITIAL_WAKES, allow_none=True)
        _check_switch(self.free_wake, "free_wake")
        _check_switch(self.symmetry, "symmetry", allow_none=True)
        _check_switch(self.checkpoint_steps, "checkpoint_steps")

    def _check_regularization(self):
        if self.core_radius is not None:
            check_scalar(self.core_radius, "core_radius", lo=0.0)
        if self.bound_core_radius is not None:
            check_scalar(self.bound_core_radius, "bound_core_radius", lo=0.0)
        check_scalar(self.bound_core_fraction, "bound_core_fraction", lo=0.0, hi=0.5)
        if self.convection_core_radius is not None:
            check_scalar(self.convection_core_radius, "convection_core_radius", lo=0.0)
        check_scalar(self.core_scale, "core_scale", lo=0.0, hi=100.0)
        check_scalar(self.squire, "squire", lo=0.0, lo_open=False, hi=1.0)
        check_scalar(self.trailing_edge_offset, "trailing_edge_offset", lo=0.0, hi=1.0)


__all__ = ["LatticeNumerics"]
