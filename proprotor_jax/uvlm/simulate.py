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

Start-up (rotor): by default a prescribed helical wake of ``initial_wake_revolutions`` (1)
revolution is laid behind each blade at t = 0 (pitch from the free stream plus the momentum
induced velocity of a first estimate of the thrust), and the bound circulation at t = 0 is
the steady solution with that wake (Kutta: every initial wake ring carries its column's
trailing-edge circulation). The run then starts without the impulsive apparent-mass spike
and the starting vortex already lies one revolution downstream, so the last revolution is
periodic. ``initial_wake="none"`` gives the classical impulsive start (used for the wing
validation).
"""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..airfoil import Polar
from ..atmosphere import Atmosphere
from ..geometry import Rotor
from ..performance import propulsive_efficiency
from ..validation import as_concrete_array, check_count, is_concrete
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
def _check_scalar(value, name, lo=None, lo_open=True, hi=None):
    arr = as_concrete_array(value, name)
    if arr is None:
        return
    if arr.size != 1 or not np.isfinite(arr).all():
        raise ValueError(f"{name} must be a finite scalar, got {value!r}")
    v = float(arr)
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ValueError(f"{name} must be {'>' if lo_open else '>='} {lo}, got {v}")
    if hi is not None and v > hi:
        raise ValueError(f"{name} must be <= {hi}, got {v}")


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

    def coefficients(alpha, re):
        out = [p(alpha[..., k], re[..., k]) for k, p in enumerate(polars)]
        return jnp.stack([o[0] for o in out], -1), jnp.stack([o[1] for o in out], -1)

    def max_lift(re):
        return jnp.stack([p.max_lift(re[..., k]) for k, p in enumerate(polars)], -1)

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


def simulate(rotor: Rotor | None = None, wing: Wing | None = None, *, v_inf, air: Atmosphere | None = None,
             omega=None, num_revolutions: int = 3, steps_per_revolution: int = 20,
             num_steps: int | None = None, dt=None, num_chord: int = 4,
             corrections: Corrections | None = None, free_wake: bool = True,
             wake_velocity: str = "full", initial_wake: str | None = None,
             initial_wake_revolutions: float = 1.0, core_radius=None, bound_core_radius=None,
             bound_core_fraction: float = 0.01, core_scale: float = 1.0, squire: float = 1e-4, trailing_edge_offset: float = 0.25, symmetry: bool | None = None,
             wake_chunks: int | None = None, max_wake_rows: int | None = None, plunge=None,
             span_strips: int | None = None, span_spacing: str = "stations", camber=None,
             start_azimuth: float = 0.0, incidence=0.0, block: int = 64,
             snapshot_steps=()) -> UVLMResult:
    """Unsteady vortex-lattice simulation of a rotor, a wing, or a rotor with a wing.

    Compiled once per static configuration (counts, switches, shapes) and cached: a second
    call with the same configuration and array shapes reuses the compiled program, whatever
    the numeric values (v_inf, omega, dt, cores, incidence, geometry arrays).

    Args:
        rotor: :class:`proprotor_jax.Rotor` (flat chord-line blades, one strip per station,
            ``num_chord`` chordwise panels; precone must be 0).
        wing: :class:`Wing` (fixed in the rotor frame; ``plunge=(h0 [m], w [rad/s])`` makes it
            plunge as z = h0 sin(w t)).
        v_inf: free-stream speed [m/s], along +x (the rotation axis) unless ``incidence``.
        incidence: angle [rad] between the free stream and the rotation axis, the in-plane
            component toward +z: V (cos i, 0, sin i) (a propeller at angle of attack; the loads
            then vary with azimuth, and the B-fold symmetry is off). Default 0.
        air: :class:`proprotor_jax.Atmosphere` (default ISA sea level).
        omega: rotation rate [rad/s] (rotor runs).
        num_revolutions, steps_per_revolution: rotor run length; dt = 2 pi / (omega * spr).
        num_steps, dt: run length and step [s] for a wing alone.
        corrections: :class:`Corrections` (default: Prandtl-Glauert, viscous strip drag and the
            stall limiter all on; ``Corrections.none()`` for the potential-flow lattice).
        free_wake: convect the wake with the induced velocity (False: with the free stream, or
            for a rotor with the free stream plus the initial momentum estimate, a rigid helix).
        wake_velocity: "full" or "axial" (keep only the x component of the induced velocity in
            the convection, VSPAERO's robust rotor option).
        initial_wake: "helix" (rotor default: prescribed initial wake, see module docs) or
            "none" (impulsive start; wing-alone default).
        initial_wake_revolutions: length of the initial wake (rotor revolutions).
        core_radius: initial core radius rc0 [m] of wake segments, a physical length. Default
            with a rotor: ``WAKE_CORE_PER_TIP_RADIUS`` (0.002) x the tip radius, the same for
            every design of a rotor (a core tied to the design's chord would let an
            optimizer buy thrust through the core model: docs/theory.md). Default for a wing
            alone: 0.03 x its mean chord (as PteraSoftware; keep it well below the chordwise
            panel length when refining a wing, experiments/theodorsen_discretization.py uses
            1e-4 c).
        bound_core_radius: core radius [m] of every bound segment (influence matrix, loads and
            their induced velocity at wake nodes). Default with a rotor: ``bound_core_fraction``
            x the local chordwise panel length of each strip (a numerical regularization far
            below the half panel that separates a collocation point from its ring's legs);
            for a wing alone: core_radius.
        bound_core_fraction: see ``bound_core_radius`` (default 0.01).
        core_scale: multiplies every core radius, bound and wake, including the core growth
            (1; the core-convergence study divides the cores by 3).
        squire: Squire's parameter a1 in rc^2 = rc0^2 + 4 * wake.LAMB_OSEEN (nu + a1 |Gamma|) age.
        trailing_edge_offset: the last ring's aft segment lies this fraction of the step's
            travel behind the trailing edge (0.25 as PteraSoftware; K&P use 0.2-0.3).
        symmetry: use the B-fold symmetry of an isolated rotor (default: when there is no wing).
        wake_chunks: number of static wake capacities (default 1 with the native kernel, which
            skips the empty wake slots at run time; 3 with the JAX kernel, fewer for short runs).
        max_wake_rows: keep at most this many wake ring rows per surface (oldest dropped).
        camber: optional (n_stations, K) mean camber lines of the rotor's sections: heights /
            chord at K >= 3 equally spaced chord fractions (leading to trailing edge), positive
            toward the suction side (upstream for a propeller); e.g. from
            :func:`proprotor_jax.io.rotor_tables.camber_line`. The blade lattice then lies on
            the camber surfaces (on the cylinders), and the viscous correction looks the
            polar up at the geometric angle cl / (2 pi) + alpha_0 (thin-airfoil zero-lift
            angle of each strip's camber line). None: flat sections.
        span_strips, span_spacing: the blade lattice's spanwise strips (static): "stations"
            (default: one strip per rotor station), or "cosine" / "tip_cosine" with
            ``span_strips`` strips (default: as many as stations) clustered at hub and tip /
            at the tip only (:func:`.lattice.rotor_strips`). The clustered strips converge
            faster in thrust at moderate counts but not in energy: on wide-root blades the
            narrow hub strips under long chordwise panels break the energy balance (an
            inviscid efficiency above the actuator disk at 48 cosine strips; docs/theory.md),
            so they are kept for studies only. The loads Np, Tp are returned on the rotor's
            stations either way (shared out by overlap); rotor_cl, rotor_cd, rotor_alpha,
            rotor_gamma are per strip (radii in ``strip_radii``).
        start_azimuth: azimuth [rad] of blade 1 at t = 0 (0: along +y).
        block: target block size of the Biot-Savart kernel.
        snapshot_steps: static step indices at which to keep the wake (for :mod:`.vtk`).

    Returns:
        :class:`UVLMResult`.

    Raises ValueError (before tracing) for bad counts, ranges and geometry.
    """
    # ---- validation ----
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
    num_chord = check_count(num_chord, "num_chord")
    block = check_count(block, "block")
    if wake_velocity not in ("full", "axial"):
        raise ValueError(f"wake_velocity must be 'full' or 'axial', got {wake_velocity!r}")
    _check_scalar(squire, "squire", lo=0.0, lo_open=False, hi=1.0)
    _check_scalar(trailing_edge_offset, "trailing_edge_offset", lo=0.0, hi=1.0)
    _check_scalar(bound_core_fraction, "bound_core_fraction", lo=0.0, hi=0.5)
    _check_scalar(core_scale, "core_scale", lo=0.0, hi=100.0)
    if core_radius is not None:
        _check_scalar(core_radius, "core_radius", lo=0.0)
    if bound_core_radius is not None:
        _check_scalar(bound_core_radius, "bound_core_radius", lo=0.0)
    if not (isinstance(initial_wake_revolutions, (int, float, np.floating, np.integer))
            and np.isfinite(initial_wake_revolutions) and initial_wake_revolutions >= 0):
        raise ValueError(f"initial_wake_revolutions must be a finite number >= 0, got {initial_wake_revolutions!r}")
    if max_wake_rows is not None:
        max_wake_rows = check_count(max_wake_rows, "max_wake_rows")
    if plunge is not None:
        if wing is None:
            raise ValueError("plunge: needs a wing")
        if len(plunge) != 2:
            raise ValueError(f"plunge must be (amplitude [m], angular frequency [rad/s]), got {plunge!r}")
        _check_scalar(plunge[1], "plunge frequency", lo=0.0, lo_open=False)
        _check_scalar(plunge[0], "plunge amplitude")
    if rotor is not None:
        if omega is None:
            raise ValueError("omega: a rotor run needs the rotation rate [rad/s]")
        _check_scalar(omega, "omega", lo=0.0)
        _check_scalar(v_inf, "v_inf", lo=0.0, lo_open=False)
        num_revolutions = check_count(num_revolutions, "num_revolutions")
        steps_per_revolution = check_count(steps_per_revolution, "steps_per_revolution", 3)
        if num_steps is not None or dt is not None:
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
        num_steps = num_revolutions * steps_per_revolution
        dt = 2.0 * jnp.pi / (jnp.asarray(omega, dtype=jnp.float64) * steps_per_revolution)
        if wing is not None:
            if symmetry:
                raise ValueError("symmetry: the B-fold rotor symmetry does not hold with a wing")
            if wing.symmetric:
                raise ValueError("wing: a symmetric (mirrored) wing cannot be combined with a rotor, "
                                 "whose flow has no mirror symmetry")
            _check_wing_clear_of_rotor(wing, rotor, num_chord)
        symmetric = (wing is None) if symmetry is None else bool(symmetry)
        initial_wake = "helix" if initial_wake is None else initial_wake
    else:
        _check_scalar(v_inf, "v_inf", lo=0.0)
        if num_steps is None or dt is None:
            raise ValueError("num_steps, dt: a wing-alone run needs both")
        num_steps = check_count(num_steps, "num_steps")
        _check_scalar(dt, "dt", lo=0.0)
        steps_per_revolution = 0
        symmetric = False
        initial_wake = "none" if initial_wake is None else initial_wake
    _check_scalar(incidence, "incidence", lo=-0.5 * np.pi, hi=0.5 * np.pi)
    inc = as_concrete_array(incidence, "incidence")
    oblique = inc is None or float(inc) != 0.0
    if rotor is not None and oblique:
        if symmetry:
            raise ValueError("symmetry: the B-fold rotor symmetry does not hold at a nonzero incidence")
        symmetric = False
    if span_spacing not in ("stations", "cosine", "tip_cosine"):
        raise ValueError(f"span_spacing must be 'stations', 'cosine' or 'tip_cosine', got {span_spacing!r}")
    if span_strips is not None:
        span_strips = check_count(span_strips, "span_strips", 2)
    if camber is not None:
        if rotor is None:
            raise ValueError("camber: needs a rotor")
        if np.ndim(camber) != 2 or np.shape(camber)[0] != rotor.num_stations or np.shape(camber)[1] < 3:
            raise ValueError(f"camber must have shape (num_stations={rotor.num_stations}, K >= 3), "
                             f"got {np.shape(camber)}")
        cam = as_concrete_array(camber, "camber")
        if cam is not None and not (np.all(np.isfinite(cam)) and np.all(np.abs(cam) < 0.5)):
            raise ValueError("camber: heights / chord must be finite and below 0.5 in magnitude")
    if initial_wake not in ("helix", "none"):
        raise ValueError(f"initial_wake must be 'helix' or 'none', got {initial_wake!r}")
    for s in snapshot_steps:
        check_count(s, "snapshot_steps entry", 0)
    if wake_chunks is None:
        # the native kernel skips the empty slots of the preallocated wake at run time, so one
        # capacity (one compiled step) costs no extra pairs; the JAX kernel pays for every slot
        wake_chunks = 1 if resolve_backend(None) == "native" else min(3, num_steps)
    else:
        wake_chunks = check_count(wake_chunks, "wake_chunks")
    wake_chunks = min(wake_chunks, num_steps)

    def dynamic(v):
        return None if v is None else jnp.asarray(v, dtype=jnp.float64)

    numbers = dict(v_inf=v_inf, omega=omega, dt=dt, incidence=incidence, core_radius=core_radius,
                   bound_core_radius=bound_core_radius, bound_core_fraction=bound_core_fraction,
                   core_scale=core_scale, squire=squire, trailing_edge_offset=trailing_edge_offset,
                   start_azimuth=start_azimuth,
                   plunge=None if plunge is None else (dynamic(plunge[0]), dynamic(plunge[1])))
    numbers = {k: (v if isinstance(v, tuple) or v is None else dynamic(v)) for k, v in numbers.items()}
    config = _RunConfig(num_steps=num_steps, steps_per_revolution=steps_per_revolution, num_chord=num_chord,
                        free_wake=bool(free_wake), axial_only=wake_velocity == "axial",
                        initial_wake=initial_wake, initial_wake_revolutions=float(initial_wake_revolutions),
                        symmetric=symmetric, wake_chunks=wake_chunks, max_wake_rows=max_wake_rows,
                        span_strips=span_strips, span_spacing=span_spacing, block=block,
                        snapshot_steps=tuple(int(k) for k in snapshot_steps))
    return _compiled_run(rotor, wing, air, corrections,
                         None if camber is None else jnp.asarray(camber, dtype=jnp.float64), numbers, config)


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


def _run(rotor, wing, air, corrections, camber, numbers, config: _RunConfig) -> UVLMResult:
    """The lattice run of :func:`simulate` (validated inputs; ``numbers`` holds the numeric
    scalars as arrays, ``config`` the static settings)."""
    v_inf, omega, dt = numbers["v_inf"], numbers["omega"], numbers["dt"]
    core_radius, bound_core_radius = numbers["core_radius"], numbers["bound_core_radius"]
    bound_core_fraction, core_scale = numbers["bound_core_fraction"], numbers["core_scale"]
    squire, trailing_edge_offset = numbers["squire"], numbers["trailing_edge_offset"]
    start_azimuth, plunge, incidence = numbers["start_azimuth"], numbers["plunge"], numbers["incidence"]
    num_steps, steps_per_revolution, num_chord = config.num_steps, config.steps_per_revolution, config.num_chord
    free_wake, initial_wake, symmetric = config.free_wake, config.initial_wake, config.symmetric
    initial_wake_revolutions, wake_chunks = config.initial_wake_revolutions, config.wake_chunks
    max_wake_rows, span_strips, span_spacing = config.max_wake_rows, config.span_strips, config.span_spacing
    block, snapshot_steps = config.block, config.snapshot_steps
    freestream = v_inf * jnp.stack([jnp.cos(incidence), jnp.zeros(()), jnp.sin(incidence)])
    axial_inflow = v_inf * jnp.cos(incidence)
    nu = air.viscosity / air.density
    if core_radius is None:
        core_radius = (WAKE_CORE_PER_TIP_RADIUS * rotor.tip_radius if rotor is not None
                       else 0.03 * jnp.mean(wing.chords))
    core2_fn = core_law(core_radius, nu, squire, core_scale)

    def bound_core2(chords, num_panels):
        if bound_core_radius is not None:
            return (core_scale * jnp.asarray(bound_core_radius, dtype=jnp.float64)) ** 2
        if rotor is None:
            return (core_scale * jnp.asarray(core_radius, dtype=jnp.float64)) ** 2
        return (core_scale * bound_core_fraction * chords / num_panels) ** 2

    # ---- groups ----
    groups = []
    num_initial = 0
    if rotor is not None:
        omega = jnp.asarray(omega, dtype=jnp.float64)
        if span_spacing != "stations" and span_strips is None:
            span_strips = rotor.num_stations
        strips = rotor_strips(rotor, span_strips, span_spacing)
        camber_fn, alpha_zero = None, 0.0
        if camber is not None:
            edge_camber = camber_at_edges(rotor, camber, strips)
            camber_fn = camber_function(edge_camber)
            alpha_zero = thin_airfoil_zero_lift_angle(0.5 * (edge_camber[1:] + edge_camber[:-1]))
        panel = blade_points(rotor, np.linspace(0.0, 1.0, num_chord + 1),
                             None if camber_fn is None else camber_fn(np.linspace(0.0, 1.0, num_chord + 1)),
                             strips)
        te = panel[-1]
        speed_te = jnp.linalg.norm(freestream - rotor_body_velocity(te, omega), axis=-1)
        # the last ring's aft leg continues the chord line (the direction the flow leaves a
        # sharp trailing edge), a fraction of the step's travel behind it: along the local
        # relative flow instead, it stands off the surface by the angle of attack and the
        # lattice goes unstable at large angles (blade sections at 60 deg and more)
        chord_dir = te - panel[-2]
        chord_dir = chord_dir / jnp.linalg.norm(chord_dir, axis=-1, keepdims=True)
        ref = blade_surface(rotor, num_chord, trailing_edge_offset * dt * speed_te[:, None] * chord_dir,
                            camber_fn, strips=strips)
        coeffs, max_lift = _strip_polar_functions(rotor, strips)
        groups.append(RotorGroup(ref, rotor.num_blades, symmetric, omega, freestream,
                                 (strips.radii, strips.widths, strips.chord), coeffs, max_lift,
                                 start_azimuth, alpha_zero))
        groups[-1].bound_core2 = bound_core2(strips.chord, num_chord)
        if initial_wake == "helix":
            num_initial = int(round(initial_wake_revolutions * steps_per_revolution))
    if wing is not None:
        panel = wing.panel_nodes()
        offset = trailing_edge_offset * dt * jnp.broadcast_to(freestream, panel[-1].shape)
        ref = surface_from_panel_nodes(panel, offset, wing.collocation_span_weights())
        groups.append(WingGroup(ref, freestream, wing.strip_properties(),
                                lambda a, r: wing.polar(a, r), lambda r: wing.polar.max_lift(r), plunge,
                                wing.mirror_column))
        groups[-1].bound_core2 = bound_core2(wing.strip_properties()[1], wing.num_chord)
        if rotor is None and initial_wake == "helix":
            raise ValueError("initial_wake: 'helix' needs a rotor")
    if max_wake_rows is not None:
        num_initial = min(num_initial, max_wake_rows)

    bounds = _chunk_bounds(num_steps, wake_chunks, snapshot_steps)

    def capacity(end):
        cap = num_initial + end
        return cap if max_wake_rows is None else min(cap, max_wake_rows)

    # ---- initial wake geometry and strengths ----
    geoms0 = [g.geometry(0.0) for g in groups]
    cap0 = capacity(bounds[0])

    def initial_wakes(axial_extra):
        out = []
        for g, geo in zip(groups, geoms0):
            te_line = geo.ring_nodes[:, -1]
            if g.kind == "rotor":
                nodes = jax.vmap(lambda tl, g=g: helical_wake_nodes(
                    tl, 0.0, g.omega, axial_inflow + axial_extra, dt, cap0, rotation_about_minus_x))(te_line)
                # the in-plane part of an oblique free stream carries the helix sideways
                drift = (jnp.arange(cap0 + 1) * dt)[:, None, None] * (freestream * (1.0 - X_HAT))
                nodes = nodes + drift[None]
            else:
                nodes = jax.vmap(lambda tl: flat_wake_nodes(tl, jnp.maximum(v_inf, 1e-3), dt, cap0))(te_line)
                drift = (jnp.arange(cap0 + 1) * dt)[:, None, None] * (freestream * (1.0 - X_HAT))
                nodes = nodes + drift[None]
            out.append(WakeState(nodes, jnp.zeros((g.num_stored, cap0, g.n))))
        return out

    induced_axial = jnp.zeros(())
    if num_initial > 0:
        wakes0 = initial_wakes(0.0)
        gam0 = _steady_initial(groups, geoms0, wakes0, num_initial, dt, core2_fn)
        if rotor is not None:
            # momentum estimate of the mean induced velocity from a first thrust estimate
            # (Kutta-Joukowski with the blade speed: dT = rho Gamma Omega r dr per blade)
            g = groups[0]
            gam_te = gam0[0][:, -1, :]
            thrust = rotor.num_blades / g.num_stored * jnp.sum(
                air.density * gam_te * omega * strips.radii * strips.widths)
            area = jnp.pi * rotor.tip_radius**2
            induced_axial = 0.5 * (-axial_inflow + jnp.sqrt(
                axial_inflow**2 + 2.0 * jnp.maximum(thrust, 0.0) / (air.density * area)))
            wakes0 = initial_wakes(induced_axial)
            gam0 = _steady_initial(groups, geoms0, wakes0, num_initial, dt, core2_fn)
        wakes0 = [WakeState(w.nodes, w.gamma.at[:, :num_initial].set(
            jnp.broadcast_to(gm[:, -1, None, :], (g.num_stored, num_initial, g.n))))
            for g, w, gm in zip(groups, wakes0, gam0)]
    else:
        wakes0 = initial_wakes(0.0)
        gam0 = [jnp.zeros((g.num_stored, g.m, g.n)) for g in groups]

    # ---- constant blocks, factored once ----
    lus = []
    for g, geo in zip(groups, geoms0):
        a = influence_matrix(geo.collocation.reshape(-1, 3), geo.normals.reshape(-1, 3), g, geo)
        lus.append(jax.scipy.linalg.lu_factor(a))
    prescribed = [freestream + (induced_axial * X_HAT if g.kind == "rotor" else 0.0) for g in groups]
    ctx = StepContext(groups, dt, air, corrections, core2_fn, free_wake,
                      config.axial_only, prescribed, lus, block)

    # ---- march, chunk by chunk ----
    carry = (tuple(wakes0), tuple(gam0), jnp.zeros((), dtype=jnp.float64))
    outs, snapshots, start = [], [], 0
    snap = set(int(s) for s in snapshot_steps)
    if 0 in snap:
        snapshots.append((0, list(carry[0]), [geo.ring_nodes for geo in geoms0]))
    for end in bounds:
        cap = capacity(end)
        wakes = tuple(pad_wake(w, cap - w.gamma.shape[1]) if cap > w.gamma.shape[1]
                      else truncate_wake(w, cap) for w in carry[0])
        carry = (wakes, carry[1], carry[2])
        step = make_step(ctx, [cap] * len(groups), num_initial)
        carry, out = jax.lax.scan(step, carry, jnp.arange(start, end))
        outs.append(out)
        if end in snap:
            snapshots.append((end, list(carry[0]), [g.geometry(carry[2]).ring_nodes for g in groups]))
        start = end
    out = jax.tree_util.tree_map(lambda *x: jnp.concatenate(x), *outs)

    n = num_steps
    time = jnp.arange(n) * dt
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
        q_s = 0.5 * air.density * v_inf**2 * wing.planform_area()
        cl_w = out["wing_force"][:, 2] / q_s
        cd_w = out["wing_force"][:, 0] / q_s
        wsf = out["wing_strip_force"]
    else:
        cl_w = cd_w = zeros
        wsf = jnp.zeros((n, 0, 3))
    return UVLMResult(time=time, thrust=thrust, torque=torque, Np=Np, Tp=Tp, rotor_cl=rcl,
                      rotor_cd=rcd, rotor_alpha=ralpha, rotor_gamma=rgam, strip_radii=strip_radii,
                      wing_lift_coefficient=cl_w, wing_drag_coefficient=cd_w, wing_strip_force=wsf,
                      omega=jnp.asarray(omega if omega is not None else 0.0, dtype=jnp.float64),
                      v_inf=v_inf, snapshots=tuple(snapshots),
                      steps_per_revolution=steps_per_revolution, num_blades=num_blades)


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
    _check_scalar(v_inf, "v_inf", lo=0.0)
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
