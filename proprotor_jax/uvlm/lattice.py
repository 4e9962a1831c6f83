"""Vortex-ring lattices: rotor blades from a :class:`proprotor_jax.Rotor` and wings from sections.

Frames (docs/theory.md §1): the rotor frame has x along the rotation axis, the free stream
toward +x, rotation about -x, blade 1 along +y at t = 0. Blade k (0-based) sits at azimuth
psi_k = Omega t + 2 pi k / B measured in the sense of rotation from +y: its points are
R(psi_k) p with R(psi) the right-handed rotation by psi about -x (so +y turns toward -z).

Lattice layout (Katz & Plotkin §13.9, as PteraSoftware): panels (m chordwise x n spanwise) on
the camber surface (a rotor blade's mean camber lines when given, else flat); panel corner rows i = 0..m from the leading to the
trailing edge, columns j = 0..n along the span. Vortex ring (i, j) has its leading segment on
its panel's 1/4-chord line and its aft segment on the next panel's 1/4-chord line; the last
row's aft segment lies just behind the trailing edge, displaced along the local relative
flow by ``te_offset`` (a fraction 0.25 of the distance travelled in one step, as
PteraSoftware). Collocation points: panel 3/4-chord, mid-span. Ring corner order
(i,j) -> (i,j+1) -> (i+1,j+1) -> (i+1,j); the normal (diagonal cross product) then points to
the side that a positive ring circulation pushes the surface toward (lift / thrust side).

Rotor blades: one strip per rotor station; the strip edges are ``rotor.segment_edges()``
(hub, midpoints between stations, tip). Chord and twist at the edges are linear
interpolations between neighbouring stations (linear extrapolation to hub and tip). The blade's
1/4-chord line lies on the blade axis (the radial line); each section is wrapped onto the
cylinder of its radius (a helical chord line at the twist angle from the plane of rotation),
the leading edge ahead in the sense of rotation and toward -x, so that every chordwise point
sees the kinematic angle of attack its section sees (docs/theory.md, "Blade sections on
their cylinders").
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..airfoil import Polar, naca0012
from ..validation import as_concrete_array, check_count


class SurfaceGeometry(NamedTuple):
    """Lattice geometry of one or several surfaces (leading batch dims ``...``).

    ring_nodes: (..., m+1, n+1, 3) vortex-ring corners [m]; collocation: (..., m, n, 3);
    normals: (..., m, n, 3) unit; areas: (..., m, n) panel areas [m^2];
    trailing_edge: (..., n+1, 3) trailing-edge points of the surface [m].
    """

    ring_nodes: jnp.ndarray
    collocation: jnp.ndarray
    normals: jnp.ndarray
    areas: jnp.ndarray
    trailing_edge: jnp.ndarray


def surface_from_panel_nodes(panel_nodes, te_offset, span_weights=None) -> SurfaceGeometry:
    """Ring lattice from panel corners (..., m+1, n+1, 3) and the trailing-edge offset
    vectors (..., n+1, 3) [m] of the last ring row's aft segment.

    Collocation points lie at 3/4 of each panel's chord and, along the span, at the fraction
    ``span_weights`` (n,) of the way from a panel's first to its second spanwise edge
    (default 0.5, the midpoint)."""
    p = panel_nodes
    quarter = p[..., :-1, :, :] + 0.25 * (p[..., 1:, :, :] - p[..., :-1, :, :])
    te = p[..., -1:, :, :] + te_offset[..., None, :, :]
    ring = jnp.concatenate([quarter, te], axis=-3)
    three_q = p[..., :-1, :, :] + 0.75 * (p[..., 1:, :, :] - p[..., :-1, :, :])
    if span_weights is None:
        colloc = 0.5 * (three_q[..., :, :-1, :] + three_q[..., :, 1:, :])
    else:
        w = jnp.asarray(span_weights)[:, None]
        colloc = (1.0 - w) * three_q[..., :, :-1, :] + w * three_q[..., :, 1:, :]
    d1 = p[..., 1:, 1:, :] - p[..., :-1, :-1, :]
    d2 = p[..., :-1, 1:, :] - p[..., 1:, :-1, :]
    cr = jnp.cross(d1, d2)
    norm = jnp.linalg.norm(cr, axis=-1)
    return SurfaceGeometry(ring, colloc, cr / norm[..., None], 0.5 * norm, p[..., -1, :, :])


def ring_corners(ring_nodes):
    """(..., m, n, 4, 3) ring corners in circulation order from nodes (..., m+1, n+1, 3)."""
    a = ring_nodes[..., :-1, :-1, :]
    b = ring_nodes[..., :-1, 1:, :]
    c = ring_nodes[..., 1:, 1:, :]
    d = ring_nodes[..., 1:, :-1, :]
    return jnp.stack([a, b, c, d], axis=-2)


# ---- rotor kinematics -----------------------------------------------------------------------
def rotation_about_minus_x(psi):
    """(..., 3, 3) rotation by ``psi`` [rad] about -x (right-handed): +y turns toward -z."""
    c, s = jnp.cos(psi), jnp.sin(psi)
    one, zero = jnp.ones_like(c), jnp.zeros_like(c)
    return jnp.stack(
        [
            jnp.stack([one, zero, zero], -1),
            jnp.stack([zero, c, s], -1),
            jnp.stack([zero, -s, c], -1),
        ],
        -2,
    )


def rotor_body_velocity(points, omega):
    """Velocity [m/s] of rotor points (..., 3) turning at ``omega`` [rad/s] about -x."""
    # w x p with w = -omega x_hat: (0, omega p_z, -omega p_y)
    zero = jnp.zeros_like(points[..., 0])
    return jnp.stack([zero, omega * points[..., 2], -omega * points[..., 1]], -1)


class RotorStrips(NamedTuple):
    """The lattice's spanwise strips of a blade (its own discretization, which may differ from
    the rotor's stations).

    edges: (n+1,) strip edges [m], hub to tip; chord_edges, twist_edges: (n+1,) there [m, rad];
    radii: (n,) the strips' collocation radii [m]; chord, twist: (n,) there; widths: (n,) [m];
    station_weights: (n_stations, n) the fraction of strip k inside station segment i (a
    conservative remap: summing strip forces with these weights gives station forces).
    polar_index: (n,) static tuple, the station whose polar each strip uses (the nearest).
    """

    edges: jnp.ndarray
    chord_edges: jnp.ndarray
    twist_edges: jnp.ndarray
    radii: jnp.ndarray
    chord: jnp.ndarray
    twist: jnp.ndarray
    widths: jnp.ndarray
    station_weights: jnp.ndarray
    polar_index: tuple


def _station_interp(rotor, r):
    """Chord and twist at radii r: linear between stations, linear extrapolation outside."""
    radii = rotor.radii
    n = radii.shape[0]
    idx = jnp.clip(jnp.searchsorted(radii, r) - 1, 0, n - 2)
    w = (r - radii[idx]) / (radii[idx + 1] - radii[idx])
    return tuple(v[idx] + w * (v[idx + 1] - v[idx]) for v in (rotor.chord, rotor.twist))


def _span_map(t, spacing):
    """Span fraction (r - hub) / (tip - hub) of the spacing parameter t in [0, 1]."""
    if spacing == "cosine":
        return 0.5 * (1.0 - np.cos(np.pi * t))
    return np.sin(0.5 * np.pi * t)  # "tip_cosine": clustered at the tip only


def rotor_strips(rotor, num_strips: int | None = None, spacing: str = "stations") -> RotorStrips:
    """Spanwise strips of the lattice of ``rotor``.

    spacing "stations" (``num_strips`` None or the station count): one strip per station,
    edges at ``rotor.segment_edges()`` (hub, midpoints, tip), collocation at the stations.
    spacing "cosine": ``num_strips`` strips with edges at r = hub + (tip - hub)(1 - cos t)/2
    for equally spaced t in [0, pi] (fine at the hub and the tip, where the trailing vorticity
    concentrates) and collocation at the mid-t radii: the classical placement that makes a
    lattice converge fast in its spanwise panels (as ``Wing(spacing="cosine")``).
    Chord and twist come from the stations (linear, extrapolated to hub and tip).
    """
    n_st = rotor.radii.shape[0]
    if spacing == "stations":
        if num_strips not in (None, n_st):
            raise ValueError(f"num_strips: spacing 'stations' has one strip per station ({n_st}), got {num_strips}")
        edges, radii = rotor.segment_edges(), rotor.radii
        idx = np.clip(np.arange(n_st + 1) - 1, 0, n_st - 2)
        w = (edges - rotor.radii[idx]) / (rotor.radii[idx + 1] - rotor.radii[idx])
        chord_e = rotor.chord[idx] + w * (rotor.chord[idx + 1] - rotor.chord[idx])
        twist_e = rotor.twist[idx] + w * (rotor.twist[idx + 1] - rotor.twist[idx])
        return RotorStrips(edges, chord_e, twist_e, radii, rotor.chord, rotor.twist,
                           rotor.segment_lengths(), jnp.eye(n_st), tuple(range(n_st)))
    if spacing not in ("cosine", "tip_cosine"):
        raise ValueError(f"spacing must be 'stations', 'cosine' or 'tip_cosine', got {spacing!r}")
    check_count(num_strips, "num_strips", 2)
    hub, tip = rotor.hub_radius, rotor.tip_radius
    t = np.linspace(0.0, 1.0, num_strips + 1)
    t_mid = 0.5 * (t[1:] + t[:-1])
    edges = hub + (tip - hub) * jnp.asarray(_span_map(t, spacing))
    radii = hub + (tip - hub) * jnp.asarray(_span_map(t_mid, spacing))
    chord_e, twist_e = _station_interp(rotor, edges)
    chord, twist = _station_interp(rotor, radii)
    st_edges = rotor.segment_edges()
    lo = jnp.maximum(st_edges[:-1, None], edges[None, :-1])
    hi = jnp.minimum(st_edges[1:, None], edges[None, 1:])
    widths = jnp.diff(edges)
    weights = jnp.maximum(hi - lo, 0.0) / widths[None]
    nearest = tuple(range(num_strips))
    if not isinstance(rotor.polar, Polar):  # one polar per station: each strip takes the nearest
        values = [as_concrete_array(v, k) for v, k in ((rotor.radii, "radii"),
                                                       (rotor.hub_radius, "hub_radius"),
                                                       (rotor.tip_radius, "tip_radius"))]
        if any(v is None for v in values):
            raise ValueError("rotor.radii: cosine strips with per-station polars need concrete radii")
        st_np, hub_np, tip_np = values
        r_np = hub_np + (tip_np - hub_np) * _span_map(t_mid, spacing)
        nearest = tuple(int(np.argmin(np.abs(st_np - r))) for r in r_np)
    return RotorStrips(edges, chord_e, twist_e, radii, chord, twist, widths, weights, nearest)


def thin_airfoil_zero_lift_angle(camber):
    """Zero-lift angle [rad] (..., ) of mean camber lines ``camber`` (..., K): heights / chord
    at K equally spaced chord fractions, positive toward the suction side. Thin-airfoil
    theory: alpha_0 = -(1/pi) int_0^pi z'(x) (cos t - 1) dt with x = (1 - cos t) / 2 (negative
    for positive camber). Slopes by differences of the tabulated heights, midpoint rule in t."""
    camber = jnp.asarray(camber, dtype=jnp.float64)
    k = camber.shape[-1]
    x = np.linspace(0.0, 1.0, k)
    slope = jnp.diff(camber, axis=-1) / np.diff(x)
    t_edges = np.arccos(1.0 - 2.0 * x)  # t of each tabulated point
    dt = np.diff(t_edges)
    t_mid = 0.5 * (t_edges[1:] + t_edges[:-1])
    return -jnp.sum(slope * (np.cos(t_mid) - 1.0) * dt, axis=-1) / np.pi


def camber_at_edges(rotor, camber, strips: "RotorStrips"):
    """Station camber lines (n_stations, K) interpolated to the strip edges (n+1, K), linear
    in the radius between stations (extrapolated to hub and tip, as the chord)."""
    radii = rotor.radii
    n = radii.shape[0]
    idx = jnp.clip(jnp.searchsorted(radii, strips.edges) - 1, 0, n - 2)
    w = ((strips.edges - radii[idx]) / (radii[idx + 1] - radii[idx]))[:, None]
    camber = jnp.asarray(camber, dtype=jnp.float64)
    return camber[idx] + w * (camber[idx + 1] - camber[idx])


def camber_function(edge_camber):
    """chord fractions s (k,) -> camber heights (n+1, k) of tabulated edge camber lines
    (n+1, K) at K equally spaced fractions (linear in s)."""
    k = edge_camber.shape[-1]
    grid = np.linspace(0.0, 1.0, k)

    def at(s):
        s = np.asarray(s, dtype=np.float64)
        j = np.clip(np.searchsorted(grid, s, side="right") - 1, 0, k - 2)
        w = (s - grid[j]) / (grid[j + 1] - grid[j])
        return edge_camber[:, j] * (1.0 - w) + edge_camber[:, j + 1] * w

    return at


def blade_edge_sections(rotor, strips: RotorStrips | None = None):
    """(edges, chord, twist) at the strip edges [m, m, rad] (default: one strip per station)."""
    strips = rotor_strips(rotor) if strips is None else strips
    return strips.edges, strips.chord_edges, strips.twist_edges


def blade_points(rotor, chord_fractions, camber=None, strips: RotorStrips | None = None):
    """Points (k, n+1, 3) [m] of blade 1 at t = 0 at the chord fractions ``chord_fractions``
    (k,) (0 = leading edge, 1 = trailing edge) of every strip edge (rotor frame).

    Each section lies on the cylinder of its radius r (a helical chord line): the point at
    chordwise distance d = (s - 1/4) c from the quarter chord sits d sin(theta) downstream
    (+x) and d cos(theta) of arc behind the blade axis (toward +z, against the motion), i.e.
    at azimuth phi = d cos(theta) / r. A flat plate in the plane y = r instead would give a
    section whose chord leaves the cylinder and meets the rotational flow at an angle that
    changes along the chord by about c cos(theta) / r (a virtual camber of order one at the
    root of a wide blade). ``camber`` (n+1, k) optional: mean-camber height / chord at those
    points, toward the suction side (upstream, -x, for a propeller), added normal to the
    chord within the cylinder. Differentiable in the rotor's chord, twist and radii.
    """
    edges, chord_e, twist_e = blade_edge_sections(rotor, strips)
    s = jnp.asarray(chord_fractions, dtype=jnp.float64)
    d = (s[:, None] - 0.25) * chord_e[None]
    sin_t, cos_t = jnp.sin(twist_e)[None], jnp.cos(twist_e)[None]
    h = jnp.zeros_like(d) if camber is None else jnp.asarray(camber).T * chord_e[None]
    x = d * sin_t - h * cos_t
    phi = (d * cos_t + h * sin_t) / edges[None]
    r = jnp.broadcast_to(edges[None], d.shape)
    return jnp.stack([x, r * jnp.cos(phi), r * jnp.sin(phi)], -1)


def blade_panel_nodes(rotor, num_chord: int, camber=None, strips: RotorStrips | None = None):
    """Panel corners (num_chord+1, n+1, 3) [m] of blade 1 at t = 0 (rotor frame), on the
    sections' cylinders (:func:`blade_points`). Differentiable in ``rotor.chord``,
    ``rotor.twist`` and ``rotor.radii``.
    """
    return blade_points(rotor, np.linspace(0.0, 1.0, num_chord + 1), camber, strips)


def blade_surface(rotor, num_chord: int, te_offset, camber_fn=None,
                  strips: RotorStrips | None = None) -> SurfaceGeometry:
    """Ring lattice of blade 1 at t = 0 with every point on its section's cylinder.

    Same layout as :func:`surface_from_panel_nodes` (rings from panel 1/4 to the next panel's
    1/4 chord, collocation at panel 3/4 chord), but the 1/4- and 3/4-chord points are mapped
    onto the cylinders (:func:`blade_points`) instead of interpolated along straight panel
    edges. ``te_offset`` (n+1, 3): the last ring's aft-segment offset behind the trailing
    edge [m]. ``camber_fn`` (optional): chord fractions (k,) -> camber heights (n+1, k).
    """
    m = num_chord
    corners = np.linspace(0.0, 1.0, m + 1)
    quarter = corners[:-1] + 0.25 / m
    three_q = corners[:-1] + 0.75 / m

    def points(s):
        return blade_points(rotor, s, None if camber_fn is None else camber_fn(s), strips)

    p = points(corners)
    ring = jnp.concatenate([points(quarter), p[-1:] + te_offset[None]], axis=0)
    tq = points(three_q)
    # collocation at the strip's collocation radius: the 3/4-chord points of the two edges
    # blended at that radius's fraction of the strip, pushed back onto its cylinder
    e = strips.edges
    frac = ((strips.radii - e[:-1]) / (e[1:] - e[:-1]))[None, :, None]
    mid = (1.0 - frac) * tq[:, :-1] + frac * tq[:, 1:]
    scale = strips.radii[None] / jnp.hypot(mid[..., 1], mid[..., 2])
    colloc = jnp.stack([mid[..., 0], mid[..., 1] * scale, mid[..., 2] * scale], -1)
    d1 = p[1:, 1:, :] - p[:-1, :-1, :]
    d2 = p[:-1, 1:, :] - p[1:, :-1, :]
    cr = jnp.cross(d1, d2)
    norm = jnp.linalg.norm(cr, axis=-1)
    return SurfaceGeometry(ring, colloc, cr / norm[..., None], 0.5 * norm, p[-1])


def blade_strip_properties(rotor):
    """(radii, widths, chord) of the blade strips: the rotor's stations and segment lengths."""
    return rotor.radii, rotor.segment_lengths(), rotor.chord


# ---- wings ------------------------------------------------------------------------------------
class Wing(eqx.Module):
    """A lifting surface through spanwise sections (OpenVSP / AeroSandbox style).

    Args:
        leading_edges: (K, 3) section leading-edge points [m] in the rotor frame, K >= 2,
            ordered along the span. Internally the order is made +y-increasing so that the
            lattice normal points to +z (lift side).
        chords: (K,) streamwise section chords [m] > 0.
        incidences: (K,) section incidence [rad], nose-up positive (lift toward +z for the
            free stream toward +x); the section rotates about its leading edge, the chord line
            lies in the x-z plane: LE -> TE direction (cos i, 0, -sin i).
        num_span, num_chord: panels along the span (whole wing) and along the chord (static).
        spacing: "uniform" or "cosine" spanwise panel spacing (static). Cosine: the panel
            edges lie at s = (1 - cos theta) / 2 of the span for equally spaced theta.
        span_collocation: where the collocation points sit along the span (static):
            "mapped" (default) at the midpoint of each panel in the spacing's own parameter
            (theta for cosine spacing; the panel midpoint for uniform spacing), or
            "midpoint" at the panel midpoint. With cosine spacing "mapped" converges much
            faster: a flat AR-4 wing at 24 x 4 panels is within 0.1 % of the mesh limit
            where "midpoint" is 2.9 % high (tests/test_uvlm_wing.py); it is the
            spanwise collocation of the classical lifting-line / Lan quasi-vortex-lattice
            placement. "midpoint" is kept to compare with lattices that use it.
        polar: section polar for the viscous strip correction (default NACA 0012).
        symmetric: the sections describe one half of a wing mirrored about the plane y = 0
            (static): they lie on one side of it with an end section on it. The lattice, its
            wake and the loads are those of the modelled half; the mirror half enters as
            image vortices, so a run costs about half that of the full lattice. Lift and drag
            coefficients are the whole wing's (the half's forces over the half's area). Not
            with a rotor (the rotor's flow has no mirror symmetry).
    """

    leading_edges: jnp.ndarray
    chords: jnp.ndarray
    incidences: jnp.ndarray
    polar: Polar
    num_span: int = eqx.field(static=True)
    num_chord: int = eqx.field(static=True)
    spacing: str = eqx.field(static=True)
    span_collocation: str = eqx.field(static=True)
    #: node column on the mirror plane y = 0 of a symmetric wing (0 or num_span), else None
    mirror_column: int | None = eqx.field(static=True)

    def __init__(self, leading_edges, chords, incidences, num_span=16, num_chord=4,
                 spacing="uniform", polar=None, span_collocation="mapped", symmetric=False):
        for name, v in (("num_span", num_span), ("num_chord", num_chord)):
            check_count(v, name)
        if spacing not in ("uniform", "cosine"):
            raise ValueError(f"spacing must be 'uniform' or 'cosine', got {spacing!r}")
        if span_collocation not in ("mapped", "midpoint"):
            raise ValueError(f"span_collocation must be 'mapped' or 'midpoint', got {span_collocation!r}")
        le = jnp.asarray(leading_edges, dtype=jnp.float64)
        ch = jnp.asarray(chords, dtype=jnp.float64)
        inc = jnp.asarray(incidences, dtype=jnp.float64)
        if le.ndim != 2 or le.shape[1] != 3 or le.shape[0] < 2:
            raise ValueError(f"leading_edges must have shape (K, 3) with K >= 2, got {le.shape}")
        k = le.shape[0]
        if ch.shape != (k,):
            raise ValueError(f"chords must have shape ({k},), got {ch.shape}")
        if inc.shape != (k,):
            raise ValueError(f"incidences must have shape ({k},), got {inc.shape}")
        # checks and the +y ordering need concrete values: take them from the arguments
        # (constants stay concrete when a wing is built inside jit; jnp.asarray of them does not)
        le_np = as_concrete_array(leading_edges, "leading_edges")
        ch_np = as_concrete_array(chords, "chords")
        inc_np = as_concrete_array(incidences, "incidences")
        for name, v in (("leading_edges", le_np), ("chords", ch_np), ("incidences", inc_np)):
            if v is not None and not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be finite, got {v}")
        if ch_np is not None and not np.all(ch_np > 0):
            raise ValueError(f"chords must be > 0, got {ch_np}")
        if le_np is not None:
            seg = np.linalg.norm(np.diff(le_np[:, 1:], axis=0), axis=1)
            if not np.all(seg > 0):
                raise ValueError("leading_edges: consecutive sections must differ in (y, z)")
            if le_np[-1, 1] < le_np[0, 1]:
                le, ch, inc = le[::-1], ch[::-1], inc[::-1]
        self.mirror_column = None
        if symmetric:
            # the mirror plane's column is static: the sections must be concrete
            if le_np is None:
                raise ValueError("leading_edges: a symmetric wing needs concrete sections (not traced)")
            y = le_np[:, 1]
            tol = 1e-9 * max(float(np.max(np.abs(y))), 1e-300)
            if not (np.all(y >= -tol) or np.all(y <= tol)):
                raise ValueError("leading_edges: a symmetric wing must lie on one side of y = 0")
            y_sorted = y if y[-1] >= y[0] else y[::-1]  # the +y order used below
            if abs(y_sorted[0]) <= tol:
                self.mirror_column = 0
            elif abs(y_sorted[-1]) <= tol:
                self.mirror_column = int(num_span)
            else:
                raise ValueError("leading_edges: a symmetric wing needs an end section on y = 0 "
                                 f"(its end sections lie at y = {y_sorted[0]:.6g}, {y_sorted[-1]:.6g} m)")
        if inc_np is not None and not np.all(np.abs(inc_np) < np.pi / 2):
            raise ValueError(f"incidences must lie in (-pi/2, pi/2), got {inc_np}")
        self.leading_edges, self.chords, self.incidences = le, ch, inc
        self.num_span, self.num_chord, self.spacing = int(num_span), int(num_chord), spacing
        self.span_collocation = span_collocation
        self.polar = naca0012() if polar is None else polar
        if not isinstance(self.polar, Polar):
            raise ValueError(f"polar must be a proprotor_jax.Polar, got {type(self.polar)}")

    @classmethod
    def rectangle(cls, span, chord, incidence, tip_leading_edge=(0.0, 0.0, 0.0), side=-1,
                  num_span=16, num_chord=4, spacing="uniform", polar=None,
                  span_collocation="mapped", symmetric=False) -> "Wing":
        """A flat rectangular wing of ``span`` [m] and ``chord`` [m] at ``incidence`` [rad],
        with one tip's leading edge at ``tip_leading_edge`` and the rest of the span on the
        ``side`` (-1: -y, +1: +y). The study's case-6 wing: span 2 R, chord 0.919 R, 5 deg,
        tip_leading_edge (R/4, 0, 0), side -1."""
        if side not in (-1, 1):
            raise ValueError(f"side must be -1 or +1, got {side!r}")
        for name, v in (("span", span), ("chord", chord)):
            if not np.isfinite(float(v)) or float(v) <= 0:
                raise ValueError(f"{name} must be > 0, got {v!r}")
        tip = np.asarray(tip_leading_edge, dtype=np.float64)
        if tip.shape != (3,):
            raise ValueError(f"tip_leading_edge must be a 3-vector, got shape {tip.shape}")
        root = tip + np.array([0.0, side * float(span), 0.0])
        return cls(leading_edges=np.stack([tip, root]), chords=[chord, chord],
                   incidences=[incidence, incidence], num_span=num_span, num_chord=num_chord,
                   spacing=spacing, polar=polar, span_collocation=span_collocation,
                   symmetric=symmetric)

    @property
    def symmetric(self) -> bool:
        """Whether the sections are one half of a wing mirrored about y = 0."""
        return self.mirror_column is not None

    def _span_map(self, t):
        """Span fraction of the spacing parameter t in [0, 1]."""
        return 0.5 * (1.0 - np.cos(np.pi * t)) if self.spacing == "cosine" else t

    def _span_fractions(self):
        return self._span_map(np.linspace(0.0, 1.0, self.num_span + 1))

    def collocation_span_weights(self):
        """(num_span,) fraction of each panel's width at which its collocation points sit
        (numpy; see ``span_collocation``)."""
        if self.span_collocation == "midpoint":
            return np.full(self.num_span, 0.5)
        t = np.linspace(0.0, 1.0, self.num_span + 1)
        edges = self._span_map(t)
        mid = self._span_map(0.5 * (t[1:] + t[:-1]))
        return (mid - edges[:-1]) / (edges[1:] - edges[:-1])

    def _section_values(self):
        """Leading edge, chord, incidence at the spanwise panel edges (piecewise linear in
        the arc length of the leading-edge polyline's (y, z) projection)."""
        le = self.leading_edges
        seg = jnp.linalg.norm(jnp.diff(le[:, 1:], axis=0), axis=1)
        arc = jnp.concatenate([jnp.zeros(1), jnp.cumsum(seg)])
        s = jnp.asarray(self._span_fractions()) * arc[-1]
        interp = lambda v: jnp.interp(s, arc, v)  # noqa: E731
        le_e = jnp.stack([interp(le[:, d]) for d in range(3)], -1)
        return le_e, interp(self.chords), interp(self.incidences)

    def panel_nodes(self):
        """Panel corners (num_chord+1, num_span+1, 3) [m] in the rotor frame."""
        le_e, c_e, i_e = self._section_values()
        s = jnp.linspace(0.0, 1.0, self.num_chord + 1)
        direction = jnp.stack([jnp.cos(i_e), jnp.zeros_like(i_e), -jnp.sin(i_e)], -1)
        return le_e[None] + s[:, None, None] * (c_e[None, :, None] * direction[None])

    def strip_properties(self):
        """(widths (n,), chords (n,)) of the spanwise strips [m]."""
        le_e, c_e, _ = self._section_values()
        widths = jnp.linalg.norm(jnp.diff(le_e[:, 1:], axis=0), axis=1)
        return widths, 0.5 * (c_e[1:] + c_e[:-1])

    def planform_area(self):
        """Projected planform area S [m^2] (sum of strip width x mean chord)."""
        w, c = self.strip_properties()
        return jnp.sum(w * c)


__all__ = [
    "SurfaceGeometry",
    "surface_from_panel_nodes",
    "ring_corners",
    "rotation_about_minus_x",
    "rotor_body_velocity",
    "blade_panel_nodes",
    "blade_points",
    "blade_edge_sections",
    "RotorStrips",
    "rotor_strips",
    "thin_airfoil_zero_lift_angle",
    "camber_at_edges",
    "camber_function",
    "blade_surface",
    "blade_strip_properties",
    "Wing",
]
