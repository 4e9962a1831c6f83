"""``pj.uvlm.simulate``: the unsteady vortex-lattice run of a rotor, a wing, or both.

A pure function of its array inputs (rotor chord/twist/radii, omega, v_inf, air, wing
geometry): jit-able and reverse-differentiable. Counts (revolutions, steps, panels, chunks) are
static Python integers. The time loop is ``lax.scan`` over :func:`step.make_step` (the scanned
input is the step index). The wake is preallocated: with the native kernel (default on CPU)
one capacity for the whole run, and the kernel is told at run time how many wake rows exist
(it skips the empty slots, so the all-pairs cost follows the real wake and one step body is
compiled); with the pure-JAX kernel, which pays for every slot, the capacity is preallocated per
*chunk* of steps (a few static sizes: the all-pairs free-wake cost grows with the square of the
wake size, and a chunk only pays for the rows it can hold), and wakes are padded between chunks.
Both give the same results (tests/test_uvlm_rotor.py).

Start-up (rotor): by default a prescribed helical wake of
``LatticeNumerics.initial_wake_revolutions`` (1) revolution is laid behind each blade at t = 0
(pitch from the free stream plus the momentum induced velocity of a first estimate of the
thrust), and the bound circulation at t = 0 is the steady solution with that wake (Kutta:
every initial wake ring carries its column's trailing-edge circulation). The run then starts
without the impulsive apparent-mass spike and the starting vortex already lies one revolution
downstream, so the last revolution is periodic. ``LatticeNumerics(initial_wake="none")`` gives
the classical impulsive start (used for the wing validation).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..airfoil import Polar, station_coefficients, station_max_lift
from ..atmosphere import Atmosphere
from ..geometry import Rotor
from ..performance import propulsive_efficiency
from ..validation import as_concrete_array, check_scalar, is_concrete
from .corrections import Corrections
from .kernel import induced_velocity, resolve_backend, ring_influence
from .lattice import (
    Wing,
    blade_panel_nodes,
    blade_points,
    blade_surface,
    camber_at_edges,
    camber_function,
    ring_corners,
    rotation_about_minus_x,
    rotor_body_velocity,
    rotor_strips,
    surface_from_panel_nodes,
    thin_airfoil_zero_lift_angle,
)
from .numerics import LatticeNumerics
from .step import RotorGroup, StepContext, WingGroup, influence_matrix, make_step
from .wake import (
    WakeState,
    core_law,
    flat_wake_nodes,
    grid_segment_strengths,
    grid_segments,
    helical_wake_nodes,
    pad_wake,
    truncate_wake,
)

X_HAT = np.array([1.0, 0.0, 0.0])  # NumPy: module constants must not become tracers
#: default initial wake core radius of rotor runs, per metre of tip radius
WAKE_CORE_PER_TIP_RADIUS = 0.002


class UVLMResult(eqx.Module):
    """Time histories of a UVLM run (rotor frame, SI units).

    Fields (N = number of steps):
        time: (N,) [s], t_n = n dt (loads at t_n).
        thrust, torque: (N,) rotor thrust [N] (toward -x) and shaft torque [N m] (> 0 opposes
            rotation), sum over blades; T = sum Np dr, Q = sum Tp r dr over the strips (midpoint
            rule with the rotor's segment lengths). Zeros without a rotor.
        Np, Tp: (N, B, n) per unit span, per blade, on the blade [N/m]; blade k at azimuth
            Omega t + 2 pi k / B from +y in the sense of rotation.
        rotor_cl: (N, S, n) strip lift coefficient of the stored blades (S = 1 when symmetric).
        rotor_cd: (N, S, n) strip section drag coefficient from the polar (zeros without the
            viscous correction).
        rotor_alpha: (N, S, n) strip effective angle of attack [rad], cl_inc / (2 pi) (the
            thin-airfoil inversion the viscous correction uses).
        rotor_gamma: (N, S, n) strip circulation [m^2/s]: the trailing-edge ring's, i.e. the
            whole bound circulation of the section.
        strip_radii: (n,) collocation radii [m] of the lattice strips (the rotor's stations
            with the default ``span_spacing``); empty without a rotor.
        wing_lift_coefficient, wing_drag_coefficient: (N,) L/(q S) with L along +z and D along
            +x, q = rho V^2 / 2, S the planform area. Zeros without a wing.
        wing_strip_force: (N, n_w, 3) [N] corrected strip forces on the wing.
        omega, v_inf: the operating point.
        snapshots: tuple of (step, [WakeState per group], [ring nodes per group]) at the
            requested ``snapshot_steps`` (state at the start of that step), for VTK export.
    """

    time: jnp.ndarray
    thrust: jnp.ndarray
    torque: jnp.ndarray
    Np: jnp.ndarray
    Tp: jnp.ndarray
    rotor_cl: jnp.ndarray
    rotor_cd: jnp.ndarray
    rotor_alpha: jnp.ndarray
    rotor_gamma: jnp.ndarray
    strip_radii: jnp.ndarray
    wing_lift_coefficient: jnp.ndarray
    wing_drag_coefficient: jnp.ndarray
    wing_strip_force: jnp.ndarray
    omega: jnp.ndarray
    v_inf: jnp.ndarray
    snapshots: tuple
    steps_per_revolution: int = eqx.field(static=True)
    num_blades: int = eqx.field(static=True)

    # ---- last-revolution statistics (what the design problem uses) ----
    def _last(self, x):
        s = self.steps_per_revolution
        if s <= 0:
            raise ValueError("last-revolution statistics need a rotor run")
        return x[-s:]

    @property
    def mean_thrust_last_revolution(self):
        return jnp.mean(self._last(self.thrust))

    @property
    def mean_torque_last_revolution(self):
        return jnp.mean(self._last(self.torque))

    @property
    def efficiency_last_revolution(self):
        """eta = T V / (Q Omega) from the last-revolution means (0 for T <= 0 or Q Omega <= 0;
        :func:`proprotor_jax.performance.propulsive_efficiency`)."""
        return propulsive_efficiency(self.mean_thrust_last_revolution,
                                     self.mean_torque_last_revolution, self.omega, self.v_inf)

    def last_revolution_loads(self):
        """(Np, Tp), each (steps_per_revolution, B, n): the periodic part for the acoustics."""
        return self._last(self.Np), self._last(self.Tp)

    def periodicity(self):
        """Relative periodicity measures of the thrust (NumPy floats):

        - ``blade_passage``: max |T(t + T_rev/B) - T(t)| / mean T over the last revolution, with
          T(t + T_rev/B) from periodic linear interpolation of the last revolution on the
          step grid when steps_per_revolution / B is not an integer (for an isolated rotor in
          axial flow this is its unsteadiness; the flow is steady in the blade frame);
        - ``revolution``: max |T(t) - T(t - T_rev)| / mean T, last vs previous revolution;
        - ``range``: (max - min) / mean of T over the last revolution.
        """
        s, b = self.steps_per_revolution, self.num_blades
        t = np.asarray(self.thrust)
        last = t[-s:]
        mean = abs(np.mean(last))
        shift = s / b
        idx = np.arange(s) + shift
        lo = np.floor(idx).astype(int)
        w = idx - lo
        shifted = (1 - w) * last[lo % s] + w * last[(lo + 1) % s]
        out = dict(blade_passage=float(np.max(np.abs(shifted - last)) / mean),
                   range=float((last.max() - last.min()) / mean))
        if t.shape[0] >= 2 * s:
            out["revolution"] = float(np.max(np.abs(last - t[-2 * s:-s])) / mean)
        return out


# ---- input checks (before any tracing) ---------------------------------------------------
def _check_wing_clear_of_rotor(wing: Wing, rotor: Rotor, num_chord):
    if not (is_concrete(wing) and is_concrete((rotor.radii, rotor.chord, rotor.twist))):
        return
    blade = np.asarray(blade_panel_nodes(rotor, num_chord))
    x_min, x_max = blade[..., 0].min(), blade[..., 0].max()
    nodes = np.asarray(wing.panel_nodes())
    rad = np.hypot(nodes[..., 1], nodes[..., 2])
    inside = (rad <= float(rotor.tip_radius)) & (nodes[..., 0] <= x_max) & (nodes[..., 0] >= x_min - 1e-12)
    if np.any(inside):
        raise ValueError(
            "wing: the wing lattice intersects the rotor's swept volume "
            f"(blade x range [{x_min:.4g}, {x_max:.4g}] m within radius {float(rotor.tip_radius):.4g} m)"
        )


def _strip_polar_functions(rotor: Rotor, strips):
    """(coefficients, max_lift) of the lattice strips: (alpha, re) (S, n) -> (cl, cd) and
    re -> cl_max, each strip with the polar of its nearest station."""
    if isinstance(rotor.polar, Polar):
        return (lambda alpha, re: rotor.polar(alpha, re)), (lambda re: rotor.polar.max_lift(re))
    polars = [rotor.polar[k] for k in strips.polar_index]

    def coefficients(alpha, re):  # strips on the last axis; the lookup wants them first
        cl, cd = station_coefficients(polars, jnp.moveaxis(alpha, -1, 0), jnp.moveaxis(re, -1, 0))
        return jnp.moveaxis(cl, 0, -1), jnp.moveaxis(cd, 0, -1)

    def max_lift(re):
        return jnp.moveaxis(station_max_lift(polars, jnp.moveaxis(re, -1, 0)), 0, -1)

    return coefficients, max_lift


def _loads_on_stations(rotor: Rotor, strips, np_strips, tp_strips):
    """Per-unit-span loads (N, B, n_stations) on the rotor's stations from those on the
    lattice strips (N, B, n): strip forces and torques are shared out by overlap
    (``strips.station_weights``), so thrust and torque sums are unchanged."""
    w = strips.station_weights
    force = jnp.einsum("ik,...k->...i", w, np_strips * strips.widths)
    torque = jnp.einsum("ik,...k->...i", w, tp_strips * strips.radii * strips.widths)
    widths = rotor.segment_lengths()
    return force / widths, torque / (rotor.radii * widths)


# ---- the initial (steady, prescribed-wake) solution ------------------------------------------
def _strip_influence(targets, normals, group, wake_nodes, num_rows, core2_rows):
    """Normal velocity at targets per unit circulation of each wake column (all of its first
    ``num_rows`` rings): (N, S*n). ``core2_rows``: (num_rows+1,) squared core per node row."""
    nodes = wake_nodes[:, : num_rows + 1]
    corners = ring_corners(nodes)  # (S, R, n, 4, 3)
    s, r, n = corners.shape[:3]
    c_front, c_back = core2_rows[:-1], core2_rows[1:]
    c_side = 0.5 * (c_front + c_back)
    ring_core = jnp.stack([c_front, c_side, c_back, c_side], -1)  # (R, 4)
    ring_core = jnp.broadcast_to(ring_core[None, :, None], (s, r, n, 4)).reshape(-1, 4)
    k = group.images.shape[0]
    allc = jnp.einsum("kij,rcj->krci", group.images, corners.reshape(-1, 4, 3)).reshape(-1, 4, 3)
    allcore = jnp.tile(ring_core, (k, 1))
    vel = ring_influence(targets, allc, allcore).reshape(targets.shape[0], k, s, r, n, 3)
    sign = jnp.asarray(group.orientations)  # mirrored rings turn the other way
    vel = jnp.einsum("nksrcd,k->nscd", vel, sign).reshape(targets.shape[0], s * n, 3)
    return jnp.einsum("nck,nk->nc", vel, normals)


def _steady_initial(groups, geoms, wakes0, num_rows, dt, core2_fn):
    """Bound strengths at t = 0 with a prescribed wake of ``num_rows`` rings whose columns carry
    their trailing-edge circulation. Returns per-group (S, m, n) strengths."""
    colls = [g_.collocation.reshape(-1, 3) for g_ in geoms]
    norms = [g_.normals.reshape(-1, 3) for g_ in geoms]
    targets, normals = jnp.concatenate(colls), jnp.concatenate(norms)
    blocks = [influence_matrix(targets, normals, g, geo) for g, geo in zip(groups, geoms)]
    a = jnp.concatenate(blocks, axis=1)
    rhs = jnp.concatenate([
        -jnp.sum(g.kinematic(geo.collocation, 0.0) * geo.normals, axis=-1).reshape(-1)
        for g, geo in zip(groups, geoms)])
    if num_rows > 0:
        ages = jnp.arange(num_rows + 1) * dt
        core2_rows = core2_fn(jnp.zeros_like(ages), ages)
        offset = 0
        for g, w in zip(groups, wakes0):
            infl = _strip_influence(targets, normals, g, w.nodes, num_rows, core2_rows)  # (N, S*n)
            s, m, n = g.num_stored, g.m, g.n
            te_idx = offset + (np.arange(s)[:, None] * m * n + (m - 1) * n + np.arange(n)[None]).reshape(-1)
            a = a.at[:, te_idx].add(infl)
            offset += s * m * n
    gam = jnp.linalg.solve(a, rhs)
    out, off = [], 0
    for g in groups:
        cnt = g.num_stored * g.m * g.n
        out.append(gam[off:off + cnt].reshape(g.num_stored, g.m, g.n))
        off += cnt
    return out


def _chunk_bounds(num_steps, num_chunks, snapshot_steps):
    cuts = {int(round(num_steps * (c + 1) / num_chunks)) for c in range(num_chunks)}
    cuts |= {int(s) for s in snapshot_steps if 0 < s < num_steps}
    cuts = sorted(c for c in cuts if 0 < c <= num_steps)
    if cuts[-1] != num_steps:
        cuts.append(num_steps)
    return cuts


def simulate(rotor: Rotor | None = None, wing: Wing | None = None, *, v_inf, omega=None,
             air: Atmosphere | None = None, incidence=0.0, plunge=None, camber=None,
             corrections: Corrections | None = None, numerics: LatticeNumerics | None = None,
             start_azimuth=0.0) -> UVLMResult:
    """Unsteady vortex-lattice simulation of a rotor, a wing, or a rotor with a wing.

    Compiled once per static configuration (counts, switches, shapes) and cached: a second
    call with the same configuration and array shapes reuses the compiled program, whatever
    the numeric values (v_inf, omega, incidence, geometry arrays, and the numeric fields of
    ``numerics``: dt, cores, offset).

    Args:
        rotor: :class:`proprotor_jax.Rotor` (flat chord-line blades, one strip per station,
            ``numerics.num_chord`` chordwise panels; precone must be 0).
        wing: :class:`Wing` (fixed in the rotor frame, or plunging with ``plunge``).
        v_inf: free-stream speed [m/s], along +x (the rotation axis) unless ``incidence``.
        omega: rotation rate [rad/s] (> 0; rotor runs only, where it is required).
        air: :class:`proprotor_jax.Atmosphere` (default ISA sea level).
        incidence: angle [rad] between the free stream and the rotation axis, the in-plane
            component toward +z: V (cos i, 0, sin i) (a propeller at angle of attack; the loads
            then vary with azimuth, and the B-fold symmetry is off). Default 0.
        plunge: ``(h0 [m], w [rad/s])``: the wing plunges as z = h0 sin(w t) (wing runs only).
        camber: optional (n_stations, K) mean camber lines of the rotor's sections: heights /
            chord at K >= 3 equally spaced chord fractions (leading to trailing edge), positive
            toward the suction side (upstream for a propeller); e.g. from
            :func:`proprotor_jax.io.rotor_tables.camber_line`. The blade lattice then lies on
            the camber surfaces (on the cylinders), and the viscous correction looks the
            polar up at the geometric angle cl / (2 pi) + alpha_0 (thin-airfoil zero-lift
            angle of each strip's camber line). None: flat sections.
        corrections: :class:`Corrections` (default: Prandtl-Glauert, viscous strip drag and the
            stall limiter all on; ``Corrections.none()`` for the potential-flow lattice).
        numerics: :class:`LatticeNumerics`, the discretization, wake model and regularization
            (run length: ``num_revolutions`` and ``steps_per_revolution`` for a rotor, with
            dt = 2 pi / (omega * steps_per_revolution); ``num_steps`` and ``dt`` for a wing
            alone). None: ``LatticeNumerics()``, the defaults.
        start_azimuth: azimuth [rad] of blade 1 at t = 0 (0: along +y).

    Returns:
        :class:`UVLMResult`. The loads Np, Tp are on the rotor's stations (shared out by
        overlap from the lattice strips); rotor_cl, rotor_cd, rotor_alpha, rotor_gamma are per
        strip (radii in ``strip_radii``).

    Raises ValueError (before tracing) for bad counts, ranges and geometry, and for numerical
    settings that do not fit the case (``num_steps``/``dt`` with a rotor, ``symmetry`` with a
    wing or at an incidence, a "helix" initial wake without a rotor, ...). The numerical
    settings are not keywords of this function: a former keyword such as ``num_chord=4``
    raises Python's TypeError (unexpected keyword argument); pass
    ``numerics=LatticeNumerics(num_chord=4)`` instead.
    """
    air, corrections, numerics = _checked_inputs(rotor, wing, air, corrections, numerics)
    _check_plunge(plunge, wing)
    if rotor is not None:
        num_steps, dt, symmetric, initial_wake = _rotor_run_length(rotor, wing, v_inf, omega, air, numerics)
    else:
        num_steps, dt, symmetric, initial_wake = _wing_run_length(v_inf, numerics)
    symmetric = _symmetric_at_incidence(incidence, rotor, numerics.symmetry, symmetric)
    _check_camber(camber, rotor)

    def dynamic(v):
        return None if v is None else jnp.asarray(v, dtype=jnp.float64)

    n = numerics
    numbers = dict(v_inf=v_inf, omega=omega, dt=dt, incidence=incidence, core_radius=n.core_radius,
                   bound_core_radius=n.bound_core_radius, bound_core_fraction=n.bound_core_fraction,
                   core_scale=n.core_scale, squire=n.squire, trailing_edge_offset=n.trailing_edge_offset,
                   convection_core_radius=n.convection_core_radius,
                   start_azimuth=start_azimuth,
                   plunge=None if plunge is None else (dynamic(plunge[0]), dynamic(plunge[1])))
    numbers = {k: (v if isinstance(v, tuple) or v is None else dynamic(v)) for k, v in numbers.items()}
    config = _RunConfig(num_steps=num_steps, steps_per_revolution=int(n.steps_per_revolution) if rotor is not None else 0,
                        num_chord=int(n.num_chord), free_wake=bool(n.free_wake),
                        axial_only=n.wake_velocity == "axial", initial_wake=initial_wake,
                        initial_wake_revolutions=float(n.initial_wake_revolutions), symmetric=symmetric,
                        wake_chunks=_num_wake_chunks(n.wake_chunks, num_steps),
                        max_wake_rows=None if n.max_wake_rows is None else int(n.max_wake_rows),
                        span_strips=None if n.span_strips is None else int(n.span_strips),
                        span_spacing=n.span_spacing, block=int(n.block),
                        snapshot_steps=tuple(int(k) for k in n.snapshot_steps),
                        checkpoint_steps=bool(n.checkpoint_steps))
    return _compiled_run(rotor, wing, air, corrections,
                         None if camber is None else jnp.asarray(camber, dtype=jnp.float64), numbers, config)


# ---- validation of simulate's inputs, per concern (before any tracing) -----------------------
def _checked_inputs(rotor, wing, air, corrections, numerics):
    """(air, corrections, numerics) with their defaults; ValueError for a missing surface or
    an argument of the wrong type."""
    if rotor is None and wing is None:
        raise ValueError("rotor and wing: give at least one of them")
    if rotor is not None and not isinstance(rotor, Rotor):
        raise ValueError(f"rotor must be a proprotor_jax.Rotor, got {type(rotor)}")
    if wing is not None and not isinstance(wing, Wing):
        raise ValueError(f"wing must be a proprotor_jax.uvlm.Wing, got {type(wing)}")
    air = Atmosphere() if air is None else air
    if not isinstance(air, Atmosphere):
        raise ValueError(f"air must be a proprotor_jax.Atmosphere, got {type(air)}")
    corrections = Corrections() if corrections is None else corrections
    if not isinstance(corrections, Corrections):
        raise ValueError(f"corrections must be a proprotor_jax.uvlm.Corrections, got {type(corrections)}")
    numerics = LatticeNumerics() if numerics is None else numerics
    if not isinstance(numerics, LatticeNumerics):
        raise ValueError(f"numerics must be a proprotor_jax.uvlm.LatticeNumerics, got {type(numerics)}")
    return air, corrections, numerics


def _check_plunge(plunge, wing):
    if plunge is None:
        return
    if wing is None:
        raise ValueError("plunge: needs a wing")
    if len(plunge) != 2:
        raise ValueError(f"plunge must be (amplitude [m], angular frequency [rad/s]), got {plunge!r}")
    check_scalar(plunge[1], "plunge frequency", lo=0.0, lo_open=False)
    check_scalar(plunge[0], "plunge amplitude")


def _rotor_run_length(rotor, wing, v_inf, omega, air, numerics: LatticeNumerics):
    """(num_steps, dt [s], symmetric, initial_wake) of a rotor run, after the checks of the
    operating point and of the numerics that need the rotor (and wing)."""
    if omega is None:
        raise ValueError("omega: a rotor run needs the rotation rate [rad/s]")
    check_scalar(omega, "omega", lo=0.0)
    check_scalar(v_inf, "v_inf", lo=0.0, lo_open=False)
    if numerics.num_steps is not None or numerics.dt is not None:
        raise ValueError("num_steps, dt: for a rotor run give num_revolutions and steps_per_revolution")
    p = as_concrete_array(rotor.precone, "precone")
    if p is not None and float(p) != 0.0:
        raise ValueError("rotor.precone: the UVLM lattice supports precone = 0 only")
    om, vv = as_concrete_array(omega, "omega"), as_concrete_array(v_inf, "v_inf")
    rt = as_concrete_array(rotor.tip_radius, "tip_radius")
    if om is not None and vv is not None and rt is not None:
        mtip = math.hypot(float(om) * float(rt), float(vv)) / float(np.asarray(air.speed_of_sound))
        if mtip >= 0.95:
            raise ValueError(f"omega, v_inf: helical tip Mach {mtip:.3f} >= 0.95 (subsonic lattice only)")
    steps_per_revolution = int(numerics.steps_per_revolution)
    num_steps = int(numerics.num_revolutions) * steps_per_revolution
    dt = 2.0 * jnp.pi / (jnp.asarray(omega, dtype=jnp.float64) * steps_per_revolution)
    if wing is not None:
        if numerics.symmetry:
            raise ValueError("symmetry: the B-fold rotor symmetry does not hold with a wing")
        if wing.symmetric:
            raise ValueError("wing: a symmetric (mirrored) wing cannot be combined with a rotor, "
                             "whose flow has no mirror symmetry")
        _check_wing_clear_of_rotor(wing, rotor, int(numerics.num_chord))
    symmetric = (wing is None) if numerics.symmetry is None else bool(numerics.symmetry)
    initial_wake = "helix" if numerics.initial_wake is None else numerics.initial_wake
    return num_steps, dt, symmetric, initial_wake


def _wing_run_length(v_inf, numerics: LatticeNumerics):
    """(num_steps, dt [s], symmetric (False), initial_wake) of a wing-alone run."""
    check_scalar(v_inf, "v_inf", lo=0.0)
    if numerics.num_steps is None or numerics.dt is None:
        raise ValueError("num_steps, dt: a wing-alone run needs both")
    initial_wake = "none" if numerics.initial_wake is None else numerics.initial_wake
    if initial_wake == "helix":
        raise ValueError("initial_wake: 'helix' needs a rotor")
    return int(numerics.num_steps), numerics.dt, False, initial_wake


def _symmetric_at_incidence(incidence, rotor, symmetry, symmetric):
    """Whether the run uses the B-fold symmetry, given the incidence [rad] (off when it is not
    a concrete 0; ValueError when ``symmetry`` asks for it then)."""
    check_scalar(incidence, "incidence", lo=-0.5 * np.pi, hi=0.5 * np.pi)
    inc = as_concrete_array(incidence, "incidence")
    oblique = inc is None or float(inc) != 0.0
    if rotor is not None and oblique:
        if symmetry:
            raise ValueError("symmetry: the B-fold rotor symmetry does not hold at a nonzero incidence")
        return False
    return symmetric


def _check_camber(camber, rotor):
    if camber is None:
        return
    if rotor is None:
        raise ValueError("camber: needs a rotor")
    if np.ndim(camber) != 2 or np.shape(camber)[0] != rotor.num_stations or np.shape(camber)[1] < 3:
        raise ValueError(f"camber must have shape (num_stations={rotor.num_stations}, K >= 3), "
                         f"got {np.shape(camber)}")
    cam = as_concrete_array(camber, "camber")
    if cam is not None and not (np.all(np.isfinite(cam)) and np.all(np.abs(cam) < 0.5)):
        raise ValueError("camber: heights / chord must be finite and below 0.5 in magnitude")


def _num_wake_chunks(wake_chunks, num_steps):
    if wake_chunks is None:
        # the native kernel skips the empty slots of the preallocated wake at run time, so one
        # capacity (one compiled step) costs no extra pairs; the JAX kernel pays for every slot
        wake_chunks = 1 if resolve_backend(None) == "native" else min(3, num_steps)
    return min(int(wake_chunks), num_steps)


@dataclasses.dataclass(frozen=True)
class _RunConfig:
    """The static part of a run (what changes the compiled program)."""

    num_steps: int
    steps_per_revolution: int
    num_chord: int
    free_wake: bool
    axial_only: bool
    initial_wake: str
    initial_wake_revolutions: float
    symmetric: bool
    wake_chunks: int
    max_wake_rows: int | None
    span_strips: int | None
    span_spacing: str
    block: int
    snapshot_steps: tuple
    checkpoint_steps: bool = False


class _Flow(NamedTuple):
    """The operating point of a traced run: arrays (omega None without a rotor)."""

    v_inf: jnp.ndarray  # [m/s]
    omega: jnp.ndarray | None  # [rad/s]
    dt: jnp.ndarray  # [s]
    freestream: jnp.ndarray  # (3,) [m/s]
    axial_inflow: jnp.ndarray  # [m/s], the free stream's x component


# ---- the run (traced) ------------------------------------------------------------------------
def _run(rotor, wing, air, corrections, camber, numbers, config: _RunConfig) -> UVLMResult:
    """The lattice run of :func:`simulate` (validated inputs; ``numbers`` holds the numeric
    scalars as arrays, ``config`` the static settings)."""
    v_inf, incidence = numbers["v_inf"], numbers["incidence"]
    omega = None if rotor is None else jnp.asarray(numbers["omega"], dtype=jnp.float64)
    flow = _Flow(v_inf, omega, numbers["dt"],
                 v_inf * jnp.stack([jnp.cos(incidence), jnp.zeros(()), jnp.sin(incidence)]),
                 v_inf * jnp.cos(incidence))
    core_radius = numbers["core_radius"]
    if core_radius is None:
        core_radius = (WAKE_CORE_PER_TIP_RADIUS * rotor.tip_radius if rotor is not None
                       else 0.03 * jnp.mean(wing.chords))
    core2_fn = core_law(core_radius, air.viscosity / air.density, numbers["squire"], numbers["core_scale"])

    groups, strips = [], None
    num_initial = 0
    if rotor is not None:
        span_strips = config.span_strips
        if config.span_spacing != "stations" and span_strips is None:
            span_strips = rotor.num_stations
        strips = rotor_strips(rotor, span_strips, config.span_spacing)
        groups.append(_rotor_group(rotor, strips, camber, flow, numbers, config, core_radius))
        if config.initial_wake == "helix":
            num_initial = int(round(config.initial_wake_revolutions * config.steps_per_revolution))
    if wing is not None:
        groups.append(_wing_group(wing, rotor, flow, numbers, core_radius))
    if config.max_wake_rows is not None:
        num_initial = min(num_initial, config.max_wake_rows)

    bounds = _chunk_bounds(config.num_steps, config.wake_chunks, config.snapshot_steps)
    geoms0 = [g.geometry(0.0) for g in groups]
    cap0 = _wake_capacity(num_initial, bounds[0], config.max_wake_rows)
    wakes0, gam0, induced_axial = _initial_state(rotor, air, strips, groups, geoms0, flow, cap0,
                                                 num_initial, core2_fn)

    # ---- constant blocks, factored once ----
    lus = []
    for g, geo in zip(groups, geoms0):
        a = influence_matrix(geo.collocation.reshape(-1, 3), geo.normals.reshape(-1, 3), g, geo)
        lus.append(jax.scipy.linalg.lu_factor(a))
    prescribed = [flow.freestream + (induced_axial * X_HAT if isinstance(g, RotorGroup) else 0.0)
                  for g in groups]
    convection = numbers["convection_core_radius"]
    convection_core2 = None if convection is None else (numbers["core_scale"] * convection) ** 2
    ctx = StepContext(groups, flow.dt, air, corrections, core2_fn, config.free_wake,
                      config.axial_only, prescribed, lus, config.block, convection_core2)
    out, snapshots = _march(ctx, geoms0, wakes0, gam0, bounds, num_initial, config)
    return _result(rotor, wing, air, strips, flow, out, snapshots, config)


def _bound_core2(numbers, core_radius, rotor, chords, num_panels):
    """Squared bound-segment core [m^2]: ``bound_core_radius``, else with a rotor
    ``bound_core_fraction`` x the chordwise panel length per strip, else the wake core."""
    core_scale = numbers["core_scale"]
    if numbers["bound_core_radius"] is not None:
        return (core_scale * jnp.asarray(numbers["bound_core_radius"], dtype=jnp.float64)) ** 2
    if rotor is None:
        return (core_scale * jnp.asarray(core_radius, dtype=jnp.float64)) ** 2
    return (core_scale * numbers["bound_core_fraction"] * chords / num_panels) ** 2


def _rotor_group(rotor, strips, camber, flow: _Flow, numbers, config: _RunConfig, core_radius) -> RotorGroup:
    """The blades' lattice group (reference blade at t = 0, strip polars, bound cores)."""
    num_chord = config.num_chord
    camber_fn, alpha_zero = None, 0.0
    if camber is not None:
        edge_camber = camber_at_edges(rotor, camber, strips)
        camber_fn = camber_function(edge_camber)
        alpha_zero = thin_airfoil_zero_lift_angle(0.5 * (edge_camber[1:] + edge_camber[:-1]))
    panel = blade_points(rotor, np.linspace(0.0, 1.0, num_chord + 1),
                         None if camber_fn is None else camber_fn(np.linspace(0.0, 1.0, num_chord + 1)),
                         strips)
    te = panel[-1]
    speed_te = jnp.linalg.norm(flow.freestream - rotor_body_velocity(te, flow.omega), axis=-1)
    # the last ring's aft leg continues the chord line (the direction the flow leaves a
    # sharp trailing edge), a fraction of the step's travel behind it: along the local
    # relative flow instead, it stands off the surface by the angle of attack and the
    # lattice goes unstable at large angles (blade sections at 60 deg and more)
    chord_dir = te - panel[-2]
    chord_dir = chord_dir / jnp.linalg.norm(chord_dir, axis=-1, keepdims=True)
    ref = blade_surface(rotor, num_chord,
                        numbers["trailing_edge_offset"] * flow.dt * speed_te[:, None] * chord_dir,
                        camber_fn, strips=strips)
    coeffs, max_lift = _strip_polar_functions(rotor, strips)
    group = RotorGroup(ref, rotor.num_blades, config.symmetric, flow.omega, flow.freestream,
                       (strips.radii, strips.widths, strips.chord), coeffs, max_lift,
                       numbers["start_azimuth"], alpha_zero)
    group.bound_core2 = _bound_core2(numbers, core_radius, rotor, strips.chord, num_chord)
    return group


def _wing_group(wing, rotor, flow: _Flow, numbers, core_radius) -> WingGroup:
    """The wing's lattice group (aft legs along the free stream, bound cores)."""
    panel = wing.panel_nodes()
    offset = numbers["trailing_edge_offset"] * flow.dt * jnp.broadcast_to(flow.freestream, panel[-1].shape)
    ref = surface_from_panel_nodes(panel, offset, wing.collocation_span_weights())
    group = WingGroup(ref, flow.freestream, wing.strip_properties(),
                      lambda a, r: wing.polar(a, r), lambda r: wing.polar.max_lift(r), numbers["plunge"],
                      wing.mirror_column)
    group.bound_core2 = _bound_core2(numbers, core_radius, rotor, wing.strip_properties()[1], wing.num_chord)
    return group


def _wake_capacity(num_initial, end, max_wake_rows):
    """Wake ring rows preallocated for the steps up to ``end``."""
    cap = num_initial + end
    return cap if max_wake_rows is None else min(cap, max_wake_rows)


def _initial_wakes(groups, geoms0, flow: _Flow, cap0, axial_extra):
    """Wake nodes at t = 0 with zero strengths: a helix behind each blade (axial speed: the
    free stream's plus ``axial_extra``), a flat sheet behind a wing; both drift with the
    in-plane part of the free stream."""
    out = []
    dt = flow.dt
    for g, geo in zip(groups, geoms0):
        te_line = geo.ring_nodes[:, -1]
        if isinstance(g, RotorGroup):
            nodes = jax.vmap(lambda tl, g=g: helical_wake_nodes(
                tl, 0.0, g.omega, flow.axial_inflow + axial_extra, dt, cap0, rotation_about_minus_x))(te_line)
        else:
            nodes = jax.vmap(lambda tl: flat_wake_nodes(tl, jnp.maximum(flow.v_inf, 1e-3), dt, cap0))(te_line)
        # the in-plane part of an oblique free stream carries the wake sideways
        drift = (jnp.arange(cap0 + 1) * dt)[:, None, None] * (flow.freestream * (1.0 - X_HAT))
        nodes = nodes + drift[None]
        out.append(WakeState(nodes, jnp.zeros((g.num_stored, cap0, g.n))))
    return out


def _momentum_induced_axial(rotor, air, strips, group, gam, flow: _Flow):
    """Momentum estimate [m/s] of the mean induced velocity from a first thrust estimate
    (Kutta-Joukowski with the blade speed: dT = rho Gamma Omega r dr per blade) of the bound
    strengths ``gam`` (S, m, n)."""
    gam_te = gam[:, -1, :]
    thrust = rotor.num_blades / group.num_stored * jnp.sum(
        air.density * gam_te * flow.omega * strips.radii * strips.widths)
    area = jnp.pi * rotor.tip_radius**2
    axial_inflow = flow.axial_inflow
    return 0.5 * (-axial_inflow + jnp.sqrt(
        axial_inflow**2 + 2.0 * jnp.maximum(thrust, 0.0) / (air.density * area)))


def _initial_state(rotor, air, strips, groups, geoms0, flow: _Flow, cap0, num_initial, core2_fn):
    """(wakes, bound strengths, induced axial velocity [m/s]) at t = 0: with ``num_initial``
    initial wake rows the steady solution with the prescribed wake (for a rotor, solved twice:
    the second helix is pitched by the momentum induced velocity of the first thrust), each
    initial row carrying its column's trailing-edge circulation; else empty wakes and zero
    strengths (impulsive start)."""
    induced_axial = jnp.zeros(())
    if num_initial == 0:
        return (_initial_wakes(groups, geoms0, flow, cap0, 0.0),
                [jnp.zeros((g.num_stored, g.m, g.n)) for g in groups], induced_axial)
    wakes0 = _initial_wakes(groups, geoms0, flow, cap0, 0.0)
    gam0 = _steady_initial(groups, geoms0, wakes0, num_initial, flow.dt, core2_fn)
    if rotor is not None:
        induced_axial = _momentum_induced_axial(rotor, air, strips, groups[0], gam0[0], flow)
        wakes0 = _initial_wakes(groups, geoms0, flow, cap0, induced_axial)
        gam0 = _steady_initial(groups, geoms0, wakes0, num_initial, flow.dt, core2_fn)
    wakes0 = [WakeState(w.nodes, w.gamma.at[:, :num_initial].set(
        jnp.broadcast_to(gm[:, -1, None, :], (g.num_stored, num_initial, g.n))))
        for g, w, gm in zip(groups, wakes0, gam0)]
    return wakes0, gam0, induced_axial


def _march(ctx: StepContext, geoms0, wakes0, gam0, bounds, num_initial, config: _RunConfig):
    """The time loop, chunk by chunk (one ``lax.scan`` per static wake capacity): the per-step
    outputs (dict of (num_steps, ...) arrays) and the snapshots."""
    groups = ctx.groups
    carry = (tuple(wakes0), tuple(gam0), jnp.zeros((), dtype=jnp.float64))
    outs, snapshots, start = [], [], 0
    snap = set(int(s) for s in config.snapshot_steps)
    if 0 in snap:
        snapshots.append((0, list(carry[0]), [geo.ring_nodes for geo in geoms0]))
    for end in bounds:
        cap = _wake_capacity(num_initial, end, config.max_wake_rows)
        wakes = tuple(pad_wake(w, cap - w.gamma.shape[1]) if cap > w.gamma.shape[1]
                      else truncate_wake(w, cap) for w in carry[0])
        carry = (wakes, carry[1], carry[2])
        step = make_step(ctx, [cap] * len(groups), num_initial)
        if config.checkpoint_steps:  # the reverse pass recomputes a step from its carry
            step = jax.checkpoint(step)
        carry, out = jax.lax.scan(step, carry, jnp.arange(start, end))
        outs.append(out)
        if end in snap:
            snapshots.append((end, list(carry[0]), [g.geometry(carry[2]).ring_nodes for g in groups]))
        start = end
    return jax.tree_util.tree_map(lambda *x: jnp.concatenate(x), *outs), snapshots


def _result(rotor, wing, air, strips, flow: _Flow, out, snapshots, config: _RunConfig) -> UVLMResult:
    """The :class:`UVLMResult` of the per-step outputs (zeros for an absent rotor or wing)."""
    n = config.num_steps
    time = jnp.arange(n) * flow.dt
    zeros = jnp.zeros(n)
    if rotor is not None:
        thrust, torque, rcl = out["thrust"], out["torque"], out["rotor_cl"]
        Np, Tp = _loads_on_stations(rotor, strips, out["Np"], out["Tp"])
        strip_radii = strips.radii
        rcd, ralpha, rgam = out["rotor_cd"], out["rotor_alpha"], out["rotor_gamma"]
        num_blades = rotor.num_blades
    else:
        thrust, torque = zeros, zeros
        Np = Tp = rcl = rcd = ralpha = rgam = jnp.zeros((n, 0, 0))
        strip_radii = jnp.zeros(0)
        num_blades = 0
    if wing is not None:
        q_s = 0.5 * air.density * flow.v_inf**2 * wing.planform_area()
        cl_w = out["wing_force"][:, 2] / q_s
        cd_w = out["wing_force"][:, 0] / q_s
        wsf = out["wing_strip_force"]
    else:
        cl_w = cd_w = zeros
        wsf = jnp.zeros((n, 0, 3))
    return UVLMResult(time=time, thrust=thrust, torque=torque, Np=Np, Tp=Tp, rotor_cl=rcl,
                      rotor_cd=rcd, rotor_alpha=ralpha, rotor_gamma=rgam, strip_radii=strip_radii,
                      wing_lift_coefficient=cl_w, wing_drag_coefficient=cd_w, wing_strip_force=wsf,
                      omega=jnp.asarray(flow.omega if flow.omega is not None else 0.0, dtype=jnp.float64),
                      v_inf=flow.v_inf, snapshots=tuple(snapshots),
                      steps_per_revolution=config.steps_per_revolution, num_blades=num_blades)


#: :func:`_run` compiled once per static configuration and argument shapes (equinox caches
#: the compiled programs: the public :func:`simulate` then costs a compilation once)
_compiled_run = eqx.filter_jit(_run)


# ---- steady lattice (validation of the steady limit) ----------------------------------------
def steady_wing(wing: Wing, v_inf, air: Atmosphere | None = None, bound_core_radius=None,
                wake_length=None):
    """Steady ring-vortex lattice of a wing with a flat wake along +x (free stream).

    The wake is one ring row per column from the trailing-edge line to ``wake_length``
    (default 1000 spans) downstream carrying the column's trailing-edge circulation (Kutta),
    i.e. the classical horseshoe lattice with the trailing legs along the free stream. The
    last bound ring's aft segment sits 1/4 panel chord behind the trailing edge (K&P).
    Loads: Kutta-Joukowski with the local total velocity on the bound segments.

    Returns dict(lift_coefficient, induced_drag_coefficient, strip_cl (n,), gamma (m, n)).
    """
    air = Atmosphere() if air is None else air
    check_scalar(v_inf, "v_inf", lo=0.0)
    panel = wing.panel_nodes()
    te_vec = 0.25 * (panel[-1] - panel[-2])
    ref = surface_from_panel_nodes(panel, te_vec, wing.collocation_span_weights())
    if bound_core_radius is None:
        bound_core_radius = 1e-6 * jnp.mean(wing.chords)
    core2 = jnp.asarray(bound_core_radius) ** 2
    widths, chords = wing.strip_properties()
    group = WingGroup(ref, jnp.asarray(v_inf, dtype=jnp.float64) * X_HAT, (widths, chords), None, None,
                      mirror_column=wing.mirror_column)
    group.bound_core2 = core2
    geo = group.geometry(0.0)
    span = jnp.max(panel[..., 1]) - jnp.min(panel[..., 1])
    if wing.symmetric:
        span = 2.0 * span  # the whole wing's: the default wake is that of the full lattice
    length = 1000.0 * span if wake_length is None else wake_length
    te_line = geo.ring_nodes[0, -1]
    wake_nodes = jnp.stack([te_line, te_line + length * X_HAT])[None]
    targets = geo.collocation.reshape(-1, 3)
    normals = geo.normals.reshape(-1, 3)
    a = influence_matrix(targets, normals, group, geo)
    infl = _strip_influence(targets, normals, group, wake_nodes, 1, jnp.full((2,), core2))
    m, n = group.m, group.n
    a = a.at[:, (m - 1) * n + np.arange(n)].add(infl)
    rhs = -jnp.sum(group.kinematic(geo.collocation, 0.0) * geo.normals, axis=-1).reshape(-1)
    gam = jnp.linalg.solve(a, rhs).reshape(1, m, n)
    bound = grid_segments(geo.ring_nodes, gam)
    wake = grid_segments(wake_nodes, gam[:, -1:, :])
    from .kernel import Segments  # local: keeps the module's import list about the time march

    segs = group.with_images(Segments.concatenate([
        Segments(bound.a, bound.b, bound.gamma, jnp.full_like(bound.gamma, core2)),
        Segments(wake.a, wake.b, wake.gamma, jnp.full_like(wake.gamma, core2))]))
    from .step import segment_midpoints

    sm, sv, cm, cv = segment_midpoints(geo.ring_nodes)
    sm, sv = sm[:, :-1], sv[:, :-1]  # steady: the trailing-edge line carries no net vorticity
    v_s = v_inf * X_HAT + induced_velocity(sm.reshape(-1, 3), segs).reshape(sm.shape)
    v_c = v_inf * X_HAT + induced_velocity(cm.reshape(-1, 3), segs).reshape(cm.shape)
    g_span, g_chord = grid_segment_strengths(gam)
    g_span = g_span[:, :-1]
    if wing.mirror_column is not None:
        g_chord = g_chord.at[..., wing.mirror_column].set(0.0)  # legs on the plane cancel their images
    f = (air.density * g_span[..., None] * jnp.cross(v_s, sv)).sum(axis=(0, 1, 2)) + \
        (air.density * g_chord[..., None] * jnp.cross(v_c, cv)).sum(axis=(0, 1, 2))
    q_s = 0.5 * air.density * v_inf**2 * wing.planform_area()
    strip_cl = 2.0 * gam[0, -1] / (v_inf * chords)
    return dict(lift_coefficient=f[2] / q_s, induced_drag_coefficient=f[0] / q_s,
                strip_cl=strip_cl, gamma=gam[0])


__all__ = ["simulate", "steady_wing", "UVLMResult"]
