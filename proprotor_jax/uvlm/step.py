"""Surface groups (rotor, wing) and the pure UVLM time step used inside ``lax.scan``.

A *group* is a set of identical lattices that move together: the rotor's blades (rigid
rotation about -x) or a wing (fixed, optionally plunging). Each group stores S surfaces and
may add K rotated *images* of its sources: for an isolated rotor in axial flow only blade 1 is
stored (S = 1) and the other blades' bound rings and wakes are its images rotated by
2 pi k / B (the flow is B-periodic: docs/theory.md), which divides the wake work by B.

One step at time t_n (Katz & Plotkin §13.9):
  1. surfaces at t_n (the wake's row 0 already sits on their trailing-edge line);
  2. right-hand side: kinematic + wake-induced normal velocity at the collocation points;
  3. solve for the bound ring strengths (constant blocks factored once outside the loop;
     rotor-wing coupling blocks per step by a Schur complement);
  4. loads: Kutta-Joukowski on every bound segment (the 1/4-chord lines and the chordwise legs,
     the latter cut at the trailing edge) with the local total velocity, plus the unsteady term
     rho dGamma/dt A n; the rotor torque is the moment of each of these forces about the axis;
     strip corrections (corrections.py);
  5. convect the wake nodes with the local velocity (free stream + everything induced;
     explicit Euler), push the wake back one row and shed the trailing-edge rings.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .corrections import apply_strip_corrections
from .kernel import Segments, induced_velocity, ring_influence
from .lattice import SurfaceGeometry, ring_corners, rotation_about_minus_x, rotor_body_velocity
from .wake import (
    grid_segment_strengths,
    grid_segments,
    grid_segments_by_row,
    shed_and_convect,
    wake_prefix_length,
)

X_HAT = np.array([1.0, 0.0, 0.0])  # NumPy: module constants must not become tracers


def _rotate(rot, x):
    """Apply rotations (S, 3, 3) to points/vectors x (S, ..., 3)."""
    s = x.shape
    return jnp.einsum("sij,snj->sni", rot, x.reshape(s[0], -1, 3)).reshape(s)


class Group:
    """Common interface; concrete groups below. Arrays may be tracers (closed over)."""

    num_stored: int
    images: jnp.ndarray  # (K, 3, 3) orthogonal maps of the stored sources (identity first)
    orientations: tuple  # (K,) det of each image: +1 rotation, -1 reflection (flips circulation)
    mirror_column = None  # node column on a mirror plane (symmetric wings), whose legs carry no load
    ref: SurfaceGeometry  # reference lattice (S, ...)
    m: int
    n: int

    def pose(self, t):  # -> (rot (S,3,3), shift (S,3))
        raise NotImplementedError

    def body_velocity(self, points, t):
        raise NotImplementedError

    def load_outputs(self, t, force, strip_moment, info, gam):
        """The step's outputs of the group (dict of arrays) from its corrected strip forces
        ``force`` (S, n, 3) [N], inviscid strip x-moments ``strip_moment`` (S, n) [N m], the
        correction's ``info`` and the bound strengths ``gam`` (S, m, n) at time ``t``."""
        raise NotImplementedError

    def geometry(self, t) -> SurfaceGeometry:
        rot, shift = self.pose(t)
        sh = shift[:, None, None, :]
        return SurfaceGeometry(
            _rotate(rot, self.ref.ring_nodes) + sh,
            _rotate(rot, self.ref.collocation) + sh,
            _rotate(rot, self.ref.normals),
            self.ref.areas,
            _rotate(rot, self.ref.trailing_edge) + shift[:, None, :],
        )

    def kinematic(self, points, t):
        """Uninduced velocity of the air relative to the surface at ``points`` (S, ..., 3)."""
        return self.freestream - self.body_velocity(points, t)

    #: squared bound-segment core [m^2]: a scalar, or (n,) per spanwise strip
    bound_core2 = 0.0

    def ring_core2(self):
        """(S*m*n,) squared core of every stored bound ring (all four legs alike)."""
        c = jnp.broadcast_to(jnp.asarray(self.bound_core2, dtype=jnp.float64), (self.num_stored, self.m, self.n))
        return c.reshape(-1)

    def bound_segment_core2(self):
        """Squared cores of the net bound segments in :func:`grid_segments` order: spanwise
        rows (S, m+1, n) take their strip's core, chordwise columns (S, m, n+1) the mean of the
        two strips they separate (the end columns their one strip's)."""
        c = jnp.broadcast_to(jnp.asarray(self.bound_core2, dtype=jnp.float64), (self.n,))
        col = jnp.concatenate([c[:1], 0.5 * (c[1:] + c[:-1]), c[-1:]])
        span = jnp.broadcast_to(c, (self.num_stored, self.m + 1, self.n))
        chord = jnp.broadcast_to(col, (self.num_stored, self.m, self.n + 1))
        return jnp.concatenate([span.reshape(-1), chord.reshape(-1)])

    def with_images(self, segs: Segments) -> Segments:
        if self.images.shape[0] == 1:
            return segs
        return Segments.concatenate([segs.rotated(r, o) for r, o in zip(self.images, self.orientations)])


class RotorGroup(Group):
    """Rotor blades: ``ref`` is the lattice of each stored blade at t = 0."""

    #: Every bound leg that carries circulation is loaded (Kutta-Joukowski with the local
    #: velocity), the chordwise legs too: they carry the trailing vorticity bound on the
    #: blade, and leaving them unloaded leaves the cross-flow that they see unpaid for (an
    #: induced-power deficit). The shaft torque is the moment of each leg's force.
    chordwise_leg_forces = True
    #: The last ring's aft leg continues the chord line behind the trailing edge (simulate.py),
    #: so the legs' part behind the edge is fixed to the blade and not aligned with the flow:
    #: it is bound vorticity and carries load (leaving it out costs 5-8 % of the induced power
    #: in the energy budget, tests/test_liftingline.py).
    trailing_offset_is_bound = True

    def __init__(self, ref_blade: SurfaceGeometry, num_blades, symmetric, omega, freestream, strips,
                 coefficients, max_lift, start_azimuth=0.0, alpha_zero_lift=0.0):
        self.num_blades = num_blades
        self.symmetric = symmetric
        self.num_stored = 1 if symmetric else num_blades
        self.omega, self.freestream = omega, freestream
        base = start_azimuth + 2.0 * jnp.pi * jnp.arange(self.num_stored) / num_blades
        self.base_azimuth = base
        rot0 = rotation_about_minus_x(base)
        self.ref = SurfaceGeometry(
            _rotate(rot0, jnp.broadcast_to(ref_blade.ring_nodes, (self.num_stored,) + ref_blade.ring_nodes.shape)),
            _rotate(rot0, jnp.broadcast_to(ref_blade.collocation, (self.num_stored,) + ref_blade.collocation.shape)),
            _rotate(rot0, jnp.broadcast_to(ref_blade.normals, (self.num_stored,) + ref_blade.normals.shape)),
            jnp.broadcast_to(ref_blade.areas, (self.num_stored,) + ref_blade.areas.shape),
            _rotate(rot0, jnp.broadcast_to(ref_blade.trailing_edge, (self.num_stored,) + ref_blade.trailing_edge.shape)),
        )
        self.m, self.n = ref_blade.areas.shape
        if symmetric:
            self.images = rotation_about_minus_x(2.0 * jnp.pi * jnp.arange(num_blades) / num_blades)
        else:
            self.images = jnp.eye(3)[None]
        self.orientations = (1.0,) * self.images.shape[0]
        self.radii, self.widths, self.chords = strips
        self.coefficients, self.max_lift = coefficients, max_lift
        self.alpha_zero_lift = alpha_zero_lift
        axis = jnp.stack([jnp.zeros_like(self.radii), self.radii, jnp.zeros_like(self.radii)], -1)
        # the station points on the blade axes (1/4-chord line), where the viscous drag acts
        self.ref_strip_points = _rotate(rot0, jnp.broadcast_to(axis, (self.num_stored,) + axis.shape))

    def strip_points(self, t):
        """(S, n, 3) station points on the 1/4-chord lines at time t [m]."""
        rot, _ = self.pose(t)
        return _rotate(rot, self.ref_strip_points)

    def pose(self, t):
        rot = rotation_about_minus_x(self.omega * t * jnp.ones(self.num_stored))
        return rot, jnp.zeros((self.num_stored, 3))

    def body_velocity(self, points, t):
        return rotor_body_velocity(points, self.omega)

    def load_outputs(self, t, force, strip_moment, info, gam):
        """Np, Tp (B, n) per unit span [N/m], thrust [N], torque [N m] (> 0 opposes the
        rotation about -x: the x-moment of the loads), and per stored blade and strip
        rotor_cl, rotor_cd, rotor_alpha [rad], rotor_gamma [m^2/s]."""
        torque_strip = info["inviscid_scale"] * strip_moment + _x_moment(
            self.strip_points(t), info["viscous_force"])
        np_ = -force[..., 0] / self.widths
        tp_ = torque_strip / (self.radii * self.widths)  # equivalent in-plane load at r
        if self.symmetric:
            np_ = jnp.broadcast_to(np_, (self.num_blades, self.n))
            tp_ = jnp.broadcast_to(tp_, (self.num_blades, self.n))
        return {"Np": np_, "Tp": tp_, "thrust": jnp.sum(np_ * self.widths),
                "torque": jnp.sum(tp_ * self.radii * self.widths),
                "rotor_cl": info["cl"], "rotor_cd": info["cd"], "rotor_alpha": info["alpha"],
                "rotor_gamma": gam[:, -1, :]}


class WingGroup(Group):
    """A wing, fixed in the rotor frame or plunging z(t) = h0 sin(w t) (positive up)."""

    #: Wings keep the forces on all bound legs, as PteraSoftware (the reference of the wing tests).
    chordwise_leg_forces = True
    #: a wing's last ring ends along the free stream behind the trailing edge: that part of
    #: its chordwise legs belongs to the force-free wake
    trailing_offset_is_bound = False

    def __init__(self, ref_wing: SurfaceGeometry, freestream, strips, coefficients, max_lift,
                 plunge=None, mirror_column=None):
        self.num_stored = 1
        self.freestream = freestream
        self.ref = jax.tree_util.tree_map(lambda x: x[None], ref_wing)
        self.m, self.n = ref_wing.areas.shape
        # a symmetric wing: its mirror image about y = 0 is the second image; mirror_column
        # is the index of its chordwise node column on the plane (0 or n)
        self.mirror_column = mirror_column
        if mirror_column is None:
            self.images, self.orientations = jnp.eye(3)[None], (1.0,)
        else:
            self.images = jnp.stack([jnp.eye(3), jnp.diag(jnp.array([1.0, -1.0, 1.0]))])
            self.orientations = (1.0, -1.0)
        self.widths, self.chords = strips
        self.coefficients, self.max_lift = coefficients, max_lift
        self.plunge = plunge
        self.alpha_zero_lift = 0.0

    def pose(self, t):
        rot = jnp.eye(3)[None]
        if self.plunge is None:
            return rot, jnp.zeros((1, 3))
        h0, w = self.plunge
        return rot, jnp.array([0.0, 0.0, 1.0])[None] * (h0 * jnp.sin(w * t))

    def body_velocity(self, points, t):
        if self.plunge is None:
            return jnp.zeros_like(points)
        h0, w = self.plunge
        return jnp.zeros_like(points) + jnp.array([0.0, 0.0, 1.0]) * (h0 * w * jnp.cos(w * t))

    def load_outputs(self, t, force, strip_moment, info, gam):
        """wing_force (3,) [N] (sum over strips), wing_strip_force (n, 3) [N], wing_strip_cl (n,)."""
        return {"wing_force": force.sum(axis=(0, 1)), "wing_strip_force": force[0],
                "wing_strip_cl": info["cl"][0]}


# ---- influence matrices ---------------------------------------------------------------------
def influence_matrix(targets, normals, group: Group, geom: SurfaceGeometry):
    """Normal velocity at ``targets`` (N, 3) along ``normals`` (N, 3) per unit strength of each
    of the group's stored rings (images summed, the group's bound cores): (N, S*m*n)."""
    corners = ring_corners(geom.ring_nodes).reshape(-1, 4, 3)
    k = group.images.shape[0]
    allc = jnp.einsum("kij,rcj->krci", group.images, corners).reshape(-1, 4, 3)
    vel = ring_influence(targets, allc, jnp.tile(group.ring_core2(), k))  # (N, K*R, 3)
    # a mirrored ring turns the other way (see Segments.rotated)
    sign = jnp.asarray(group.orientations)
    vel = jnp.einsum("nkrd,k->nrd", vel.reshape(targets.shape[0], k, -1, 3), sign)
    return jnp.einsum("nrk,nk->nr", vel, normals)


def segment_midpoints(ring_nodes, trailing_edge=None):
    """Midpoints and vectors of the bound segments used for loads: spanwise rows 0..m
    (S, m+1, n, 3) and chordwise columns (S, m, n+1, 3).

    With ``trailing_edge`` (S, n+1, 3) the last row's chordwise legs are cut where they pass
    the trailing edge: their part behind it (the trailing-edge offset, up to a chord long on a
    rotor at 20 steps per revolution) belongs to the force-free wake. The cut is taken along
    the leg itself (at the projection of the trailing-edge point onto it), so that the load
    point stays on the leg's line, where the leg induces nothing; a point off the line, at
    a fraction of a millimetre from it, would see the leg's near field and make the loads
    depend on the bound core radius."""
    span_a, span_b = ring_nodes[..., :, :-1, :], ring_nodes[..., :, 1:, :]
    ch_a, ch_b = ring_nodes[..., :-1, :, :], ring_nodes[..., 1:, :, :]
    ch_v = ch_b - ch_a
    if trailing_edge is not None:
        a_last, v_last = ch_a[..., -1, :, :], ch_v[..., -1, :, :]
        frac = jnp.sum((trailing_edge - a_last) * v_last, -1) / jnp.sum(v_last * v_last, -1)
        ch_v = jnp.concatenate([ch_v[..., :-1, :, :], (frac[..., None] * v_last)[..., None, :, :]], axis=-3)
    return (0.5 * (span_a + span_b), span_b - span_a, ch_a + 0.5 * ch_v, ch_v)


class StepContext:
    """Everything the step needs that is fixed during the run (closed over by the scan)."""

    def __init__(self, groups, dt, air, corrections, core2_fn,
                 free_wake, axial_only, prescribed_speeds, const_lu, block, convection_core2=None):
        self.groups = groups
        self.dt = dt
        self.air = air
        self.corrections = corrections
        self.core2_fn = core2_fn
        self.free_wake = free_wake
        self.axial_only = axial_only
        self.prescribed_speeds = prescribed_speeds
        self.const_lu = const_lu  # per group LU of its own (constant) block
        self.block = block
        # squared smoothing radius added to every core where the wake nodes' velocities are
        # evaluated (LatticeNumerics.convection_core_radius), or None
        self.convection_core2 = convection_core2


def _flat(x):
    return x.reshape(-1, 3)


def _solve(ctx: StepContext, geoms, rhs):
    """Bound strengths per group from the right-hand sides (per group, flat)."""
    lus = ctx.const_lu
    if len(ctx.groups) == 1:
        return [jax.scipy.linalg.lu_solve(lus[0], rhs[0])]
    g0, g1 = ctx.groups
    c0, n0 = _flat(geoms[0].collocation), _flat(geoms[0].normals)
    c1, n1 = _flat(geoms[1].collocation), _flat(geoms[1].normals)
    a01 = influence_matrix(c0, n0, g1, geoms[1])  # group-1 rings on group-0 points
    a10 = influence_matrix(c1, n1, g0, geoms[0])
    x = jax.scipy.linalg.lu_solve(lus[0], jnp.concatenate([a01, rhs[0][:, None]], axis=1))
    a00_inv_a01, a00_inv_b0 = x[:, :-1], x[:, -1]
    a11 = jax.scipy.linalg.lu_solve(lus[1], jnp.eye(c1.shape[0]))  # A11^-1 (small)
    # Schur complement on group 1, written with A11^-1 to reuse its constant factorization.
    schur = jnp.eye(c1.shape[0]) - a11 @ (a10 @ a00_inv_a01)
    gamma1 = jnp.linalg.solve(schur, a11 @ (rhs[1] - a10 @ a00_inv_b0))
    gamma0 = a00_inv_b0 - a00_inv_a01 @ gamma1
    return [gamma0, gamma1]


def _x_moment(points, forces):
    """x component of points x forces, (..., 3) -> (...)."""
    return points[..., 1] * forces[..., 2] - points[..., 2] * forces[..., 1]


def _inviscid_strip_loads(g: Group, air, dt, geo, gam, gam_prev, sm, sv, cm, cv, vel_s, vel_c):
    """Inviscid force (S, n, 3) [N] and x-moment (S, n) [N m] of each strip.

    Kutta-Joukowski rho Gamma (V x dl) on every bound leg with the local total velocity at
    its midpoint (spanwise legs, and the chordwise legs when ``g.chordwise_leg_forces``: a
    chordwise leg on a strip edge gives half its load to each neighbouring strip), plus the
    unsteady term rho dGamma/dt A n at the collocation points. The trailing-edge line carries
    the bound aft segment (-Gamma_TE) plus the front segment of wake row 0 (+Gamma_TE of the
    previous step), as PteraSoftware 5.1.
    """
    g_span, g_chord = grid_segment_strengths(gam)
    g_span = g_span.at[:, -1].add(gam_prev[:, -1])
    f_s = air.density * g_span[..., None] * jnp.cross(vel_s, sv)
    strip, moment = f_s.sum(axis=1), _x_moment(sm, f_s).sum(axis=1)
    if g.chordwise_leg_forces:
        f_c = air.density * g_chord[..., None] * jnp.cross(vel_c, cv)
        fc_col, mc_col = f_c.sum(axis=1), _x_moment(cm, f_c).sum(axis=1)  # (S, n+1, ...)
        if g.mirror_column is not None:
            # the legs on the symmetry plane and their images cancel (net strength 0)
            fc_col = fc_col.at[:, g.mirror_column].set(0.0)
            mc_col = mc_col.at[:, g.mirror_column].set(0.0)
        strip = strip + _columns_to_strips(fc_col)
        moment = moment + _columns_to_strips(mc_col)
    unsteady = air.density * ((gam - gam_prev) / dt * geo.areas)[..., None] * geo.normals
    strip = strip + unsteady.sum(axis=1)
    moment = moment + _x_moment(geo.collocation, unsteady).sum(axis=1)
    return strip, moment


def _columns_to_strips(col):
    """(S, n+1, ...) per node column -> (S, n, ...) per strip: half of each column to each
    neighbouring strip, the end columns wholly to the end strips."""
    strips = 0.5 * (col[:, :-1] + col[:, 1:])
    return strips.at[:, 0].add(0.5 * col[:, 0]).at[:, -1].add(0.5 * col[:, -1])


def _wake_segments(groups, wakes, core2_fn, row_ages):
    """The wake segments of every group (images included), in group order."""
    parts = []
    for g, w, ages in zip(groups, wakes, row_ages):
        parts.append(g.with_images(grid_segments_by_row(w.nodes, w.gamma, core2_fn, ages)))
    return Segments.concatenate(parts)


def _wake_segment_ranges(groups, capacities, active, offset):
    """[start, length] of the live prefix of every (group, image, surface) wake grid."""
    rows, off = [], offset
    for g, cap, act in zip(groups, capacities, active):
        per = (cap + 1) * (2 * g.n + 1)
        live = wake_prefix_length(act, g.n)
        for _ in range(g.images.shape[0] * g.num_stored):
            rows.append(jnp.stack([jnp.asarray(off, jnp.int64), live.astype(jnp.int64)]))
            off += per
    return jnp.stack(rows)


def _wake_node_ranges(groups, capacities, active, offset):
    """[start, length] of the live node rows 0..active of every stored wake surface."""
    rows, off = [], offset
    for g, cap, act in zip(groups, capacities, active):
        per = cap * (g.n + 1)
        live = jnp.minimum(act + 1, cap) * (g.n + 1)
        for _ in range(g.num_stored):
            rows.append(jnp.stack([jnp.asarray(off, jnp.int64), live.astype(jnp.int64)]))
            off += per
    return jnp.stack(rows)


def _bound_segments(groups, geoms, gammas):
    """The bound segments of every group with their bound cores (images included)."""
    parts = []
    for g, geo, gam in zip(groups, geoms, gammas):
        s = grid_segments(geo.ring_nodes, gam)
        s = Segments(s.a, s.b, s.gamma, g.bound_segment_core2())
        parts.append(g.with_images(s))
    return Segments.concatenate(parts)


def _split(values, shapes):
    """Flat (sum of prod(shape[:-1]), 3) values cut into arrays of the given shapes."""
    out, off = [], 0
    for shp in shapes:
        cnt = math.prod(shp[:-1])
        out.append(values[off:off + cnt].reshape(shp))
        off += cnt
    return out


def _wake_induced_rhs(ctx: StepContext, geoms, mids, wsegs, wranges, t):
    """Step 2: the right-hand side per group (flat) from the kinematic and wake-induced normal
    velocity at the collocation points, and the wake-induced velocity (S, n, 3) per group at
    one point per strip (the first row's 1/4-chord midpoints: the effective inflow of the strip
    corrections)."""
    shapes = []
    for geo, (sm, _, _, _) in zip(geoms, mids):
        shapes += [geo.collocation.shape, sm[:, 0].shape]
    targets = jnp.concatenate([_flat(x) for geo, (sm, _, _, _) in zip(geoms, mids)
                               for x in (geo.collocation, sm[:, 0])])
    p1 = _split(induced_velocity(targets, wsegs, ctx.block, segment_ranges=wranges), shapes)
    rhs = []
    for gi, (g, geo) in enumerate(zip(ctx.groups, geoms)):
        v = g.kinematic(geo.collocation, t) + p1[2 * gi]
        rhs.append(-jnp.sum(v * geo.normals, axis=-1).reshape(-1))
    return rhs, p1[1::2]


def _total_induced(ctx: StepContext, geoms, mids, gammas, wakes, wsegs, capacities, active):
    """Steps 4-5: one kernel call for the total induced velocity (bound and wake) at the load
    points and, with a free wake, at the wake nodes. Returns per group the velocities at its
    spanwise and chordwise leg midpoints, then (free wake) per group at its wake nodes."""
    groups = ctx.groups
    bsegs = _bound_segments(groups, geoms, gammas)
    shapes, targets = [], []
    for sm, _, cm, _ in mids:
        shapes += [sm.shape, cm.shape]
        targets += [_flat(sm), _flat(cm)]
    num_bound_targets = sum(x.shape[0] for x in targets)
    if ctx.free_wake:
        for w in wakes:
            shapes.append(w.nodes[:, :-1].shape)
            targets.append(_flat(w.nodes[:, :-1]))
    segs = Segments.concatenate([bsegs, wsegs])
    sranges = jnp.concatenate([jnp.array([[0, bsegs.size]], dtype=jnp.int64),
                               _wake_segment_ranges(groups, capacities, active, bsegs.size)])
    if ctx.free_wake and ctx.convection_core2 is not None:
        # two calls: the load points see the segments' own cores, the wake nodes a smoothed field
        bound_targets = jnp.concatenate(targets[:len(mids) * 2])
        node_targets = jnp.concatenate(targets[len(mids) * 2:])
        at_loads = induced_velocity(bound_targets, segs, ctx.block, segment_ranges=sranges)
        smoothed = Segments(segs.a, segs.b, segs.gamma, segs.core2 + ctx.convection_core2)
        at_nodes = induced_velocity(node_targets, smoothed, ctx.block,
                                    target_ranges=_wake_node_ranges(groups, capacities, active, 0),
                                    segment_ranges=sranges)
        return _split(jnp.concatenate([at_loads, at_nodes]), shapes)
    tranges = jnp.array([[0, num_bound_targets]], dtype=jnp.int64)
    if ctx.free_wake:
        tranges = jnp.concatenate([tranges, _wake_node_ranges(groups, capacities, active, num_bound_targets)])
    return _split(induced_velocity(jnp.concatenate(targets), segs,
                                   ctx.block, target_ranges=tranges, segment_ranges=sranges), shapes)


def _group_loads(ctx: StepContext, g: Group, geo, mid, gam, gam_prev, v_s, v_c, wake_inflow, t):
    """Step 4 for one group: inviscid strip loads with the total velocities ``v_s``, ``v_c``
    induced at its leg midpoints, strip corrections, and the group's outputs
    (:meth:`Group.load_outputs`)."""
    sm, sv, cm, cv = mid
    kin_s, kin_c = g.kinematic(sm, t), g.kinematic(cm, t)
    strip, strip_moment = _inviscid_strip_loads(g, ctx.air, ctx.dt, geo, gam, gam_prev, sm, sv, cm, cv,
                                                kin_s + v_s, kin_c + v_c)
    span_dir = geo.ring_nodes[:, 0, 1:] - geo.ring_nodes[:, 0, :-1]
    span_dir = span_dir / jnp.linalg.norm(span_dir, axis=-1, keepdims=True)
    v_kin_strip = kin_s[:, 0]
    v_eff_strip = kin_s[:, 0] + wake_inflow
    force, info = apply_strip_corrections(
        ctx.corrections, strip, gam[:, -1, :], v_kin_strip, v_eff_strip, span_dir,
        g.chords, g.widths, ctx.air, g.coefficients, g.max_lift, g.alpha_zero_lift)
    return g.load_outputs(t, force, strip_moment, info, gam)


def _shed_wakes(ctx: StepContext, wakes, node_velocities, gammas, t):
    """Step 5: convect the wake nodes (velocities at t_n: ``node_velocities`` per group with a
    free wake, the prescribed speeds otherwise), push the wakes back one row and shed the
    trailing-edge rings of ``gammas``."""
    new_wakes = []
    for gi, (g, w) in enumerate(zip(ctx.groups, wakes)):
        shp = w.nodes[:, :-1].shape
        if ctx.free_wake:
            induced = node_velocities[gi]
            if ctx.axial_only:
                induced = induced * X_HAT
            vel = g.freestream + induced
        else:
            vel = jnp.broadcast_to(ctx.prescribed_speeds[gi], shp)
        te_next = g.geometry(t + ctx.dt).ring_nodes[:, -1]
        new_wakes.append(shed_and_convect(w, vel, ctx.dt, te_next, gammas[gi][:, -1, :]))
    return new_wakes


def make_step(ctx: StepContext, capacities, num_initial=0):
    """The scan body for wakes of the given ring capacities (static per group).

    carry = (wakes: tuple of WakeState, gamma_prev: tuple of (S, m, n), t); the scanned input
    is the step index n (int), output per step: dict of loads. At step n a wake holds
    min(num_initial + n, capacity) shed ring rows; the kernel is told which wake segments and
    nodes exist so far (``target_ranges``/``segment_ranges``) and the native kernel skips the
    empty preallocated slots (exact: they carry zero circulation and reach no result).
    """
    groups, dt = ctx.groups, ctx.dt
    row_ages = [jnp.arange(c + 1) * dt for c in capacities]

    def step(carry, index):
        wakes, gamma_prev, t = carry
        active = [jnp.minimum(num_initial + index, cap) for cap in capacities]
        # 1. surfaces at t_n
        geoms = [g.geometry(t) for g in groups]
        mids = [segment_midpoints(geo.ring_nodes, None if g.trailing_offset_is_bound else geo.trailing_edge)
                for g, geo in zip(groups, geoms)]
        wsegs = _wake_segments(groups, wakes, ctx.core2_fn, row_ages)
        wranges = _wake_segment_ranges(groups, capacities, active, 0)
        # 2. right-hand side; 3. solve
        rhs, wake_inflow = _wake_induced_rhs(ctx, geoms, mids, wsegs, wranges, t)
        gam_flat = _solve(ctx, geoms, rhs)
        gammas = [gf.reshape(g.num_stored, g.m, g.n) for g, gf in zip(groups, gam_flat)]
        # 4. loads, 5. convection and shedding (one kernel call for both)
        vel = _total_induced(ctx, geoms, mids, gammas, wakes, wsegs, capacities, active)
        out = {}
        for gi, (g, geo, mid, gam, gp) in enumerate(zip(groups, geoms, mids, gammas, gamma_prev)):
            out.update(_group_loads(ctx, g, geo, mid, gam, gp, vel[2 * gi], vel[2 * gi + 1], wake_inflow[gi], t))
        new_wakes = _shed_wakes(ctx, wakes, vel[2 * len(groups):], gammas, t)
        return (tuple(new_wakes), tuple(gammas), t + dt), out

    return step


__all__ = ["Group", "RotorGroup", "WingGroup", "StepContext", "make_step", "influence_matrix",
           "segment_midpoints"]
